//! Shared test helpers: a seeded generator, test systems, and an
//! independent dense reference for linear-quadratic problems.
#![allow(dead_code)]

use ilqr_core::{
    Bounds, ContinuousDynamics, Dynamics, Hessians, LinearDynamics, ModelResult, Problem,
    QuadraticCost,
};
use nalgebra::{DMatrix, DVector};

/// SplitMix64: small, seeded, reproducible.
pub struct Rng(u64);
impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn vec(&mut self, len: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..len).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// A random symmetric PSD matrix `MᵀM · scale + shift I` (row-major).
pub fn random_psd(rng: &mut Rng, n: usize, scale: f64, shift: f64) -> Vec<f64> {
    let m = DMatrix::from_row_slice(n, n, &rng.vec(n * n, -1.0, 1.0));
    let s = m.transpose() * &m * scale + DMatrix::identity(n, n) * shift;
    row_major(&s)
}

pub fn row_major(a: &DMatrix<f64>) -> Vec<f64> {
    let mut v = Vec::with_capacity(a.nrows() * a.ncols());
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            v.push(a[(i, j)]);
        }
    }
    v
}

/// A linear-quadratic problem in plain matrices, for an independent dense
/// solve: `x[k+1] = A[k] x[k] + B[k] u[k]`,
/// `J = Σ dt ½[(x−x*)ᵀQ(x−x*) + uᵀRu] + ½ (x_N−x*)ᵀQf(x_N−x*)`.
pub struct Lq {
    pub n: usize,
    pub m: usize,
    pub horizon: usize,
    pub a: Vec<DMatrix<f64>>,
    pub b: Vec<DMatrix<f64>>,
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    pub qf: DMatrix<f64>,
    pub target: DVector<f64>,
    pub x0: DVector<f64>,
    pub dt: f64,
}

/// The condensed QP `J(u) = ½ uᵀ H u + gᵀ u + const` of an [`Lq`], with
/// the affine map `x = h + G u` of stacked states.
pub struct Condensed {
    pub h_mat: DMatrix<f64>,
    pub g_vec: DVector<f64>,
    pub big_g: DMatrix<f64>,
    pub h_off: DVector<f64>,
}

impl Lq {
    pub fn condense(&self) -> Condensed {
        let (n, m, big_n) = (self.n, self.m, self.horizon);
        let mut big_g = DMatrix::zeros((big_n + 1) * n, big_n * m);
        let mut h_off = DVector::zeros((big_n + 1) * n);
        h_off.rows_mut(0, n).copy_from(&self.x0);
        for k in 0..big_n {
            let gk = big_g.rows(k * n, n).into_owned();
            let next = &self.a[k] * gk;
            big_g.rows_mut((k + 1) * n, n).copy_from(&next);
            big_g
                .view_mut(((k + 1) * n, k * m), (n, m))
                .copy_from(&self.b[k]);
            let hk = h_off.rows(k * n, n).into_owned();
            h_off.rows_mut((k + 1) * n, n).copy_from(&(&self.a[k] * hk));
        }
        // W = blockdiag(dt Q, ..., dt Q, Qf); R̄ = blockdiag(dt R)
        let mut wg = DMatrix::zeros((big_n + 1) * n, big_n * m);
        let mut wr = DVector::zeros((big_n + 1) * n);
        for k in 0..=big_n {
            let w = if k < big_n {
                &self.q * self.dt
            } else {
                self.qf.clone()
            };
            let gk = big_g.rows(k * n, n).into_owned();
            wg.rows_mut(k * n, n).copy_from(&(&w * gk));
            let res = h_off.rows(k * n, n).into_owned() - &self.target;
            wr.rows_mut(k * n, n).copy_from(&(&w * res));
        }
        let mut h_mat = big_g.transpose() * &wg;
        for k in 0..big_n {
            let mut blk = h_mat.view_mut((k * m, k * m), (m, m));
            blk += &self.r * self.dt;
        }
        let g_vec = big_g.transpose() * wr;
        Condensed {
            h_mat,
            g_vec,
            big_g,
            h_off,
        }
    }
}

/// A nonlinear test system with hand-written first and second derivatives:
/// ẋ0 = x1, ẋ1 = sin(x0) x2 + u0 x1, ẋ2 = −x2³ + cos(u1) x0 + u0 u1.
pub struct Wobbly {
    pub exact: bool,
}

impl ContinuousDynamics for Wobbly {
    fn state_dim(&self) -> usize {
        3
    }
    fn control_dim(&self) -> usize {
        2
    }
    fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
        xd[0] = x[1];
        xd[1] = x[0].sin() * x[2] + u[0] * x[1];
        xd[2] = -x[2].powi(3) + u[1].cos() * x[0] + u[0] * u[1];
        Ok(())
    }
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        if !self.exact {
            return ilqr_core::ContinuousDynamics::jacobians(&WobblyFd, x, u, fx, fu);
        }
        fx.copy_from_slice(&[
            0.0,
            1.0,
            0.0,
            x[0].cos() * x[2],
            u[0],
            x[0].sin(),
            u[1].cos(),
            0.0,
            -3.0 * x[2] * x[2],
        ]);
        fu.copy_from_slice(&[0.0, 0.0, x[1], 0.0, u[1], -u[1].sin() * x[0] + u[0]]);
        Ok(())
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        if !self.exact {
            return WobblyFd.second_derivatives(x, u, w, out);
        }
        // xx: F1: ∂²/∂x0² = −sin(x0) x2, ∂²/∂x0∂x2 = cos(x0); F2: ∂²/∂x2² = −6 x2
        out.xx.fill(0.0);
        out.xx[0] = -w[1] * x[0].sin() * x[2];
        out.xx[2] = w[1] * x[0].cos();
        out.xx[6] = w[1] * x[0].cos();
        out.xx[8] = -6.0 * w[2] * x[2];
        // ux (2 × 3): F1: ∂²/∂u0∂x1 = 1; F2: ∂²/∂u1∂x0 = −sin(u1)
        out.ux.fill(0.0);
        out.ux[1] = w[1];
        out.ux[3] = -w[2] * u[1].sin();
        // uu: F2: ∂²/∂u1² = −cos(u1) x0, ∂²/∂u0∂u1 = 1
        out.uu[0] = 0.0;
        out.uu[1] = w[2];
        out.uu[2] = w[2];
        out.uu[3] = -w[2] * u[1].cos() * x[0];
        Ok(())
    }
}

/// The same system with only `derivative`: every derivative by the
/// finite-difference defaults.
pub struct WobblyFd;
impl ContinuousDynamics for WobblyFd {
    fn state_dim(&self) -> usize {
        3
    }
    fn control_dim(&self) -> usize {
        2
    }
    fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
        Wobbly { exact: true }.derivative(x, u, xd)
    }
}

/// The paper's pendulum (eq. 33–34), m = l = 1, g = 9.8, μ = 0.01, with
/// θ from upright; derivatives by finite differences.
#[derive(Clone, Debug)]
pub struct Pendulum;
impl ContinuousDynamics for Pendulum {
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
        xd[0] = x[1];
        xd[1] = 9.8 * x[0].sin() - 0.01 * x[1] + u[0];
        Ok(())
    }
}

/// Max-norm of the difference relative to `max(1, |b|∞)`.
pub fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1.0f64, |s, v| s.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |s, (x, y)| s.max((x - y).abs()))
        / scale
}

/// A random linear-quadratic problem: a stable-ish `A` near 0.9 I, random
/// `B`, PSD `Q`, PD `R`, `Q_f`, random target and start.
pub fn random_lq(rng: &mut Rng, n: usize, m: usize, horizon: usize, time_varying: bool) -> Lq {
    let mut a = Vec::new();
    let mut b = Vec::new();
    let base = DMatrix::from_row_slice(n, n, &rng.vec(n * n, -1.0, 1.0))
        * (0.3 / (n as f64).sqrt())
        + DMatrix::identity(n, n) * 0.9;
    let base_b = DMatrix::from_row_slice(n, m, &rng.vec(n * m, -1.0, 1.0));
    for _ in 0..horizon {
        if time_varying {
            a.push(&base + DMatrix::from_row_slice(n, n, &rng.vec(n * n, -0.05, 0.05)));
            b.push(&base_b + DMatrix::from_row_slice(n, m, &rng.vec(n * m, -0.2, 0.2)));
        } else {
            a.push(base.clone());
            b.push(base_b.clone());
        }
    }
    Lq {
        n,
        m,
        horizon,
        a,
        b,
        q: DMatrix::from_row_slice(n, n, &random_psd(rng, n, 0.5, 0.0)),
        r: DMatrix::from_row_slice(m, m, &random_psd(rng, m, 0.1, 0.05)),
        qf: DMatrix::from_row_slice(n, n, &random_psd(rng, n, 1.0, 0.1)),
        target: DVector::from_vec(rng.vec(n, -1.0, 1.0)),
        x0: DVector::from_vec(rng.vec(n, -1.0, 1.0)),
        dt: 0.1,
    }
}

pub fn to_problem(lq: &Lq) -> Problem<LinearDynamics, QuadraticCost> {
    let a: Vec<f64> = lq.a.iter().flat_map(row_major).collect();
    let b: Vec<f64> = lq.b.iter().flat_map(row_major).collect();
    let dynamics = LinearDynamics::new(a, b, lq.n, lq.m).unwrap();
    let cost = QuadraticCost::new(
        row_major(&lq.q),
        row_major(&lq.r),
        row_major(&lq.qf),
        lq.target.as_slice().to_vec(),
        lq.dt,
    )
    .unwrap();
    Problem::new(dynamics, cost, lq.x0.as_slice().to_vec(), lq.horizon).unwrap()
}

/// Gradient of the total cost by the adjoint recursion, written out here
/// independently of the library, for iterative refinement of the dense
/// solve (its residual is then as accurate as the recursion, not limited
/// by the conditioning of the condensed Hessian).
pub fn adjoint_residual(lq: &Lq, u: &DVector<f64>) -> (DVector<f64>, DVector<f64>) {
    let (n, m, big_n) = (lq.n, lq.m, lq.horizon);
    let mut xs = vec![lq.x0.clone()];
    for k in 0..big_n {
        let next = &lq.a[k] * &xs[k] + &lq.b[k] * u.rows(k * m, m);
        xs.push(next);
    }
    let mut g = DVector::zeros(big_n * m);
    let mut lam = &lq.qf * (&xs[big_n] - &lq.target);
    for k in (0..big_n).rev() {
        let gk = &lq.r * u.rows(k * m, m) * lq.dt + lq.b[k].transpose() * &lam;
        g.rows_mut(k * m, m).copy_from(&gk);
        lam = &lq.q * (&xs[k] - &lq.target) * lq.dt + lq.a[k].transpose() * &lam;
    }
    let mut x = DVector::zeros((big_n + 1) * n);
    for (k, xk) in xs.iter().enumerate() {
        x.rows_mut(k * n, n).copy_from(xk);
    }
    (x, g)
}

/// The unconstrained optimum of the condensed QP, `H u = −g`, by a dense
/// Cholesky solve with iterative refinement against the adjoint residual.
pub fn dense_reference(lq: &Lq) -> (Vec<f64>, Vec<f64>) {
    let c = lq.condense();
    let chol = c
        .h_mat
        .clone()
        .cholesky()
        .expect("reference Hessian is positive definite");
    let mut u = chol.solve(&(-&c.g_vec));
    for _ in 0..3 {
        let (_, g) = adjoint_residual(lq, &u);
        u -= chol.solve(&g);
    }
    let (x, g) = adjoint_residual(lq, &u);
    assert!(
        g.amax() < 1e-12 * c.g_vec.amax().max(1.0),
        "reference residual {:e}",
        g.amax()
    );
    (x.as_slice().to_vec(), u.as_slice().to_vec())
}

/// Accelerated projected gradient (FISTA with restarts) on the condensed
/// QP with a box, run to convergence: an independent reference.
pub fn box_qp_reference(h: &DMatrix<f64>, g: &DVector<f64>, lo: f64, hi: f64) -> Vec<f64> {
    let n = g.len();
    box_qp_reference_per_component(h, g, &vec![lo; n], &vec![hi; n])
}

/// The same with a box per component.
pub fn box_qp_reference_per_component(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    lo: &[f64],
    hi: &[f64],
) -> Vec<f64> {
    let lmax = h.clone().symmetric_eigenvalues().max();
    let step = 1.0 / lmax;
    let proj = |v: &DVector<f64>| DVector::from_fn(v.len(), |i, _| v[i].clamp(lo[i], hi[i]));
    let mut u = proj(&DVector::zeros(g.len()));
    let mut y = u.clone();
    let mut t = 1.0f64;
    let value = |v: &DVector<f64>| 0.5 * v.dot(&(h * v)) + g.dot(v);
    for _ in 0..400_000 {
        let u_new = proj(&(&y - (h * &y + g) * step));
        if value(&u_new) > value(&u) {
            // restart
            y = u.clone();
            t = 1.0;
            continue;
        }
        let t_new = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
        y = &u_new + (&u_new - &u) * ((t - 1.0) / t_new);
        let change = (&u_new - &u).amax();
        u = u_new;
        t = t_new;
        if change < 1e-15 {
            break;
        }
    }
    u.as_slice().to_vec()
}

/// A double integrator pushed to a far target with `|u| ≤ 1`, active over
/// part of the horizon; the plain matrices and the bounded problem.
pub fn bounded_double_integrator() -> (Lq, Problem<LinearDynamics, QuadraticCost>) {
    // double integrator pushed to a far target: |u| <= 1 is active over part
    // of the horizon
    let dt = 0.1;
    let horizon = 40;
    let lq = Lq {
        n: 2,
        m: 1,
        horizon,
        a: vec![DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]); horizon],
        b: vec![DMatrix::from_row_slice(2, 1, &[0.0, dt]); horizon],
        q: DMatrix::zeros(2, 2),
        r: DMatrix::from_row_slice(1, 1, &[1.0]),
        qf: DMatrix::from_row_slice(2, 2, &[10.0, 0.0, 0.0, 10.0]),
        target: DVector::from_vec(vec![5.0, 0.0]),
        x0: DVector::from_vec(vec![0.0, 0.0]),
        dt,
    };
    let problem = to_problem(&lq)
        .with_bounds(Bounds::new(vec![-1.0], vec![1.0]).unwrap())
        .unwrap();
    (lq, problem)
}

/// Dynamics whose Jacobians hold a NaN: entry `entry` of `[A B]` (taken
/// modulo their size) at knot `knot` (every knot if `None`).
pub struct NanJacobian<D> {
    pub inner: D,
    pub knot: Option<usize>,
    pub entry: usize,
}

impl<D: Dynamics> Dynamics for NanJacobian<D> {
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.inner.control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, out: &mut [f64]) -> ModelResult<()> {
        self.inner.step(x, u, k, out)
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        self.inner.jacobians(x, u, k, a, b)?;
        if self.knot.is_none_or(|at| at == k) {
            let e = self.entry % (a.len() + b.len());
            if e < a.len() {
                a[e] = f64::NAN;
            } else {
                b[e - a.len()] = f64::NAN;
            }
        }
        Ok(())
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        self.inner.second_derivatives(x, u, k, w, out)
    }
}

/// The closed form for `x' = A x + B u + Σᵢ σᵢ B eᵢ uᵢ ξᵢ` (control noise
/// `u' = u (1 + σ ξ)`, i.e. `Cᵢ = σᵢ B eᵢ eᵢᵀ`) and the cost of `lq`:
/// `S_N = Q_f`, `H = dt R + Bᵀ S' B + Σᵢ Cᵢᵀ S' Cᵢ`, `L = −H⁻¹ Bᵀ S' A`,
/// `S = dt Q + Aᵀ S' A − Aᵀ S' B H⁻¹ Bᵀ S' A`. Returns `L` per step and
/// `W_k = Σᵢ Cᵢᵀ S_{k+1} Cᵢ`, the noise's control penalty.
pub fn closed_form(lq: &Lq, sigma: &[f64]) -> (Vec<DMatrix<f64>>, Vec<DMatrix<f64>>) {
    let (n, m, big_n) = (lq.n, lq.m, lq.horizon);
    let mut s = lq.qf.clone();
    let mut gains = vec![DMatrix::zeros(m, n); big_n];
    let mut penalty = vec![DMatrix::zeros(m, m); big_n];
    for k in (0..big_n).rev() {
        let (a, b) = (&lq.a[k], &lq.b[k]);
        let mut w = DMatrix::zeros(m, m);
        for (i, &sg) in sigma.iter().enumerate() {
            let mut c = DMatrix::zeros(n, m);
            c.set_column(i, &(b.column(i) * sg));
            w += c.transpose() * &s * &c;
        }
        let h = &lq.r * lq.dt + b.transpose() * &s * b + &w;
        let g = b.transpose() * &s * a;
        let h_inv = h.clone().try_inverse().unwrap();
        gains[k] = -&h_inv * &g;
        penalty[k] = w;
        s = &lq.q * lq.dt + a.transpose() * &s * a - g.transpose() * h_inv * g;
        s = (&s + s.transpose()) * 0.5;
    }
    (gains, penalty)
}

/// The optimal controls of the expected cost `J(u) + ½ Σ_k u_kᵀ W_k u_k`:
/// the condensed QP with the noise's penalty added, solved densely.
pub fn optimal_controls(lq: &Lq, penalty: &[DMatrix<f64>]) -> DVector<f64> {
    let c = lq.condense();
    let m = lq.m;
    let mut h = c.h_mat.clone();
    for (k, w) in penalty.iter().enumerate() {
        let mut blk = h.view_mut((k * m, k * m), (m, m));
        blk += w;
    }
    -h.lu().solve(&c.g_vec).unwrap()
}

/// iLQG's reference on `lq` with control noise `u' = u (1 + σ ξ)`: the
/// optimal controls, the gains (row-major, per step) and the noise's
/// control penalty `W_k` per step ([`closed_form`], [`optimal_controls`]).
pub fn multiplicative_noise_reference(
    lq: &Lq,
    sigma: &[f64],
) -> (DVector<f64>, Vec<f64>, Vec<DMatrix<f64>>) {
    let (gains, penalty) = closed_form(lq, sigma);
    let u = optimal_controls(lq, &penalty);
    (u, gains.iter().flat_map(row_major).collect(), penalty)
}
