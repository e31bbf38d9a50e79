//! Test helpers: a small seeded generator and a high-order finite-difference
//! Jacobian check.
#![allow(dead_code)]

use ilqr_core::ContinuousDynamics;

/// splitmix64, uniform in [lo, hi).
pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Fourth-order central differences of `F` with step `h` (absolute),
/// returning (fx, fu) row-major.
pub fn fd_jacobians<S: ContinuousDynamics>(
    sys: &S,
    x: &[f64],
    u: &[f64],
    h: f64,
) -> (Vec<f64>, Vec<f64>) {
    let (n, m) = (sys.state_dim(), sys.control_dim());
    let eval = |x: &[f64], u: &[f64]| {
        let mut out = vec![0.0; n];
        sys.derivative(x, u, &mut out).unwrap();
        out
    };
    let mut fx = vec![0.0; n * n];
    let mut fu = vec![0.0; n * m];
    let d = |f: &dyn Fn(f64) -> Vec<f64>| {
        let (p1, m1, p2, m2) = (f(h), f(-h), f(2.0 * h), f(-2.0 * h));
        (0..n)
            .map(|i| (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * h))
            .collect::<Vec<_>>()
    };
    for j in 0..n {
        let col = d(&|s| {
            let mut xp = x.to_vec();
            xp[j] += s;
            eval(&xp, u)
        });
        for i in 0..n {
            fx[i * n + j] = col[i];
        }
    }
    for j in 0..m {
        let col = d(&|s| {
            let mut up = u.to_vec();
            up[j] += s;
            eval(x, &up)
        });
        for i in 0..n {
            fu[i * m + j] = col[i];
        }
    }
    (fx, fu)
}

/// Largest relative error between `exact` and `fd` (each entry relative to
/// the larger of its own size and 1e-3 of its row's largest entry).
pub fn max_rel_err(exact: &[f64], fd: &[f64], cols: usize) -> f64 {
    let mut worst = 0.0f64;
    for (re, rf) in exact.chunks(cols).zip(fd.chunks(cols)) {
        let row_max = re.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for (e, f) in re.iter().zip(rf) {
            assert!(e.is_finite(), "exact Jacobian entry is not finite: {e}");
            let scale = e.abs().max(1e-3 * row_max).max(1e-9);
            worst = worst.max((e - f).abs() / scale);
        }
    }
    worst
}

/// Checks exact vs FD Jacobians at (x, u), panicking with details.
pub fn check_jacobians<S: ContinuousDynamics>(sys: &S, x: &[f64], u: &[f64], h: f64, tol: f64) {
    let (n, m) = (sys.state_dim(), sys.control_dim());
    let mut fx = vec![f64::NAN; n * n];
    let mut fu = vec![f64::NAN; n * m];
    sys.jacobians(x, u, &mut fx, &mut fu).unwrap();
    let (gx, gu) = fd_jacobians(sys, x, u, h);
    let ex = max_rel_err(&fx, &gx, n);
    let eu = max_rel_err(&fu, &gu, m);
    assert!(
        ex < tol && eu < tol,
        "Jacobian mismatch at x = {x:?}, u = {u:?}: rel err fx {ex:e}, fu {eu:e}\nfx = {fx:?}\nfd = {gx:?}\nfu = {fu:?}\nfd = {gu:?}"
    );
}
