//! The cost
//! `J = φ(x[N]) + Σ_k l(x[k], u[k], k)` (eq. 2 in its general form).

use crate::error::{check_finite, Error, ModelResult};
use crate::linalg;
use crate::problem::dynamics::Hessians;
use crate::problem::finite_diff;

/// A running cost `l(x, u, k)` and a terminal cost `φ(x)`.
///
/// Only the values are required; gradients and Hessians default to central
/// finite differences. Matrices are row-major (see [`crate::problem::dynamics`]).
///
/// ```
/// use ilqr_core::{Cost, Hessians, ModelResult};
/// struct Energy;
/// impl Cost for Energy {
///     fn running(&self, _x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
///         Ok(0.5 * u[0] * u[0])
///     }
///     fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
///         Ok(0.5 * x[0] * x[0])
///     }
/// }
/// let (mut lx, mut lu) = ([0.0], [0.0]);
/// let (mut lxx, mut lux, mut luu) = ([0.0], [0.0], [0.0]);
/// Energy
///     .running_derivatives(&[1.0], &[2.0], 0, &mut lx, &mut lu,
///         Hessians { xx: &mut lxx, ux: &mut lux, uu: &mut luu })
///     .unwrap();
/// assert!((lu[0] - 2.0).abs() < 1e-8 && (luu[0] - 1.0).abs() < 1e-6);
/// ```
pub trait Cost {
    /// The running cost `l(x, u, k)` of step `k` (including any `dt` weight).
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64>;
    /// The terminal cost `φ(x[N])`.
    fn terminal(&self, x: &[f64]) -> ModelResult<f64>;

    /// Gradients `lx` (n), `lu` (m) and Hessians (`l_xx`, `l_ux`, `l_uu`) of the
    /// running cost. Default: finite differences of [`running`](Cost::running).
    fn running_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        finite_diff::gradient_hessian(x, u, |x, u| self.running(x, u, k), lx, lu, hess)
    }

    /// Gradient `vx` (n) and Hessian `vxx` (n × n) of the terminal cost.
    /// Default: finite differences of [`terminal`](Cost::terminal).
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        let hess = Hessians {
            xx: vxx,
            ux: &mut [],
            uu: &mut [],
        };
        finite_diff::gradient_hessian(x, &[], |x, _| self.terminal(x), vx, &mut [], hess)
    }
}

macro_rules! forward_cost {
    ($($ptr:ty),*) => {$(
        impl<T: Cost + ?Sized> Cost for $ptr {
            fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
                (**self).running(x, u, k)
            }
            fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
                (**self).terminal(x)
            }
            fn running_derivatives(
                &self,
                x: &[f64],
                u: &[f64],
                k: usize,
                lx: &mut [f64],
                lu: &mut [f64],
                hess: Hessians<'_>,
            ) -> ModelResult<()> {
                (**self).running_derivatives(x, u, k, lx, lu, hess)
            }
            fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
                (**self).terminal_derivatives(x, vx, vxx)
            }
        }
    )*};
}
forward_cost!(&T, Box<T>, std::sync::Arc<T>);

/// The quadratic cost of eq. (2)/(29)/(32)/(35), with the running part
/// weighted by `dt` (the integral becomes a dt-weighted sum):
///
/// `J = ½ (x[N] − x*)ᵀ Q_f (x[N] − x*) + Σ_k dt · ½ [(x[k] − x*)ᵀ Q (x[k] − x*) + u[k]ᵀ R u[k]]`.
///
/// `Q` and `Q_f` must be symmetric positive semi-definite (a terminal weight
/// on a subset of the state is a `Q_f` with zero rows and columns), `R`
/// symmetric positive definite. Matrices are row-major.
///
/// ```
/// use ilqr_core::{Cost, QuadraticCost};
/// // torque arm (eq. 29): posture error at T, r = 1e-4 on torques, dt = 0.01
/// let cost = QuadraticCost::diagonal(
///     &[0.0; 4], &[1e-4, 1e-4], &[1.0, 1.0, 0.0, 0.0], &[1.0, 1.5, 0.0, 0.0], 0.01,
/// ).unwrap();
/// assert!((cost.terminal(&[0.0, 0.0, 5.0, 5.0]).unwrap() - 0.5 * (1.0 + 2.25)).abs() < 1e-15);
/// assert!(QuadraticCost::diagonal(&[0.0], &[0.0], &[1.0], &[0.0], 0.01).is_err());
/// ```
#[derive(Debug, Clone)]
pub struct QuadraticCost {
    n: usize,
    m: usize,
    q: Vec<f64>,
    r: Vec<f64>,
    qf: Vec<f64>,
    x_target: Vec<f64>,
    dt: f64,
    /// Whether `q`, `r`, `qf` are diagonal: the values and gradients then
    /// take O(n) instead of O(n²) (the same numbers: only zeros are skipped).
    diagonal: [bool; 3],
}

/// Whether the row-major k × k matrix `a` is diagonal.
fn is_diagonal(a: &[f64], k: usize) -> bool {
    (0..k).all(|i| (0..k).all(|j| i == j || a[i * k + j] == 0.0))
}

fn check_symmetric(what: &'static str, a: &[f64], n: usize) -> Result<(), Error> {
    check_finite(what, a)?;
    let scale = a.iter().fold(1.0f64, |s, v| s.max(v.abs()));
    for i in 0..n {
        for j in i + 1..n {
            if (a[i * n + j] - a[j * n + i]).abs() > 1e-12 * scale {
                return Err(Error::Definiteness {
                    what,
                    reason: format!(
                        "must be symmetric, but entry ({i}, {j}) = {} and ({j}, {i}) = {}",
                        a[i * n + j],
                        a[j * n + i]
                    ),
                });
            }
        }
    }
    Ok(())
}

pub(crate) fn check_psd(what: &'static str, a: &[f64], n: usize) -> Result<(), Error> {
    check_symmetric(what, a, n)?;
    if n == 0 {
        return Ok(());
    }
    let mat = nalgebra::DMatrix::from_row_slice(n, n, a);
    let eig = mat.symmetric_eigenvalues();
    let max = eig.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let min = eig.iter().fold(f64::INFINITY, |s, &v| s.min(v));
    if min < -1e-12 * max.max(1e-300) {
        return Err(Error::Definiteness {
            what,
            reason: format!("must be positive semi-definite, but has eigenvalue {min:e}"),
        });
    }
    Ok(())
}

fn check_pd(what: &'static str, a: &[f64], n: usize) -> Result<(), Error> {
    check_symmetric(what, a, n)?;
    let mut l = a.to_vec();
    if let Err(j) = linalg::cholesky(&mut l, n) {
        return Err(Error::Definiteness {
            what,
            reason: format!(
                "must be positive definite, but its Cholesky factorization fails at pivot {j}"
            ),
        });
    }
    Ok(())
}

fn isqrt_exact(what: &'static str, len: usize) -> Result<usize, Error> {
    let m = (len as f64).sqrt().round() as usize;
    if m * m != len {
        return Err(Error::Invalid {
            what,
            reason: format!("must be a square matrix in row-major order, but has {len} entries"),
        });
    }
    Ok(m)
}

impl QuadraticCost {
    /// A quadratic cost from full row-major matrices `q` (n × n), `r` (m × m),
    /// `qf` (n × n), the target `x_target` (n) and the time step `dt` (> 0)
    /// that weights the running part. `n` is `x_target.len()`; `m` is the side
    /// of `r`.
    pub fn new(
        q: Vec<f64>,
        r: Vec<f64>,
        qf: Vec<f64>,
        x_target: Vec<f64>,
        dt: f64,
    ) -> Result<Self, Error> {
        let n = x_target.len();
        check_finite("x_target", &x_target)?;
        crate::error::check_len("Q", &q, n * n)?;
        crate::error::check_len("Q_f", &qf, n * n)?;
        let m = isqrt_exact("R", r.len())?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::Invalid {
                what: "dt",
                reason: format!("time step must be positive and finite, got {dt}"),
            });
        }
        check_psd("Q", &q, n)?;
        check_psd("Q_f", &qf, n)?;
        check_pd("R", &r, m)?;
        let diagonal = [is_diagonal(&q, n), is_diagonal(&r, m), is_diagonal(&qf, n)];
        Ok(Self {
            n,
            m,
            q,
            r,
            qf,
            x_target,
            dt,
            diagonal,
        })
    }

    /// A quadratic cost with diagonal weights.
    pub fn diagonal(
        q: &[f64],
        r: &[f64],
        qf: &[f64],
        x_target: &[f64],
        dt: f64,
    ) -> Result<Self, Error> {
        let diag = |d: &[f64]| {
            let k = d.len();
            let mut a = vec![0.0; k * k];
            for (i, v) in d.iter().enumerate() {
                a[i * k + i] = *v;
            }
            a
        };
        crate::error::check_len("Q", q, x_target.len())?;
        crate::error::check_len("Q_f", qf, x_target.len())?;
        Self::new(diag(q), diag(r), diag(qf), x_target.to_vec(), dt)
    }

    /// State dimension n.
    pub fn state_dim(&self) -> usize {
        self.n
    }
    /// Control dimension m.
    pub fn control_dim(&self) -> usize {
        self.m
    }
    /// The running state weight `Q` (row-major).
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    /// The control weight `R` (row-major).
    pub fn r(&self) -> &[f64] {
        &self.r
    }
    /// The terminal weight `Q_f` (row-major).
    pub fn qf(&self) -> &[f64] {
        &self.qf
    }
    /// The target `x*`.
    pub fn x_target(&self) -> &[f64] {
        &self.x_target
    }
    /// The time step weighting the running part.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// `½ (x − x*)ᵀ W (x − x*)` and optionally its gradient `W (x − x*)`;
    /// `diagonal` says that `W` is.
    fn quad_state(&self, w: &[f64], diagonal: bool, x: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let n = self.n;
        let mut val = 0.0;
        let mut grad = grad;
        for i in 0..n {
            let di = x[i] - self.x_target[i];
            let wi = if diagonal {
                w[i * n + i] * di
            } else {
                let row = &w[i * n..(i + 1) * n];
                row.iter()
                    .zip(x)
                    .zip(&self.x_target)
                    .map(|((w, x), t)| w * (x - t))
                    .sum()
            };
            val += 0.5 * wi * di;
            if let Some(g) = grad.as_deref_mut() {
                g[i] = wi;
            }
        }
        val
    }

    /// `R u`, entry `i`.
    fn r_times(&self, u: &[f64], i: usize) -> f64 {
        let m = self.m;
        if self.diagonal[1] {
            self.r[i * m + i] * u[i]
        } else {
            linalg::dot(&self.r[i * m..(i + 1) * m], u)
        }
    }
}

impl Cost for QuadraticCost {
    fn running(&self, x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
        let uru: f64 = (0..self.m).map(|i| u[i] * self.r_times(u, i)).sum();
        Ok(self.dt * (self.quad_state(&self.q, self.diagonal[0], x, None) + 0.5 * uru))
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        Ok(self.quad_state(&self.qf, self.diagonal[2], x, None))
    }
    fn running_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        _k: usize,
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        let (m, dt) = (self.m, self.dt);
        self.quad_state(&self.q, self.diagonal[0], x, Some(lx));
        lx.iter_mut().for_each(|v| *v *= dt);
        for i in 0..m {
            lu[i] = dt * self.r_times(u, i);
        }
        for (h, q) in hess.xx.iter_mut().zip(&self.q) {
            *h = dt * q;
        }
        for (h, r) in hess.uu.iter_mut().zip(&self.r) {
            *h = dt * r;
        }
        hess.ux.fill(0.0);
        Ok(())
    }
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        self.quad_state(&self.qf, self.diagonal[2], x, Some(vx));
        vxx.copy_from_slice(&self.qf);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The O(n) diagonal path gives bit for bit what the full products give.
    #[test]
    fn diagonal_weights_take_the_short_path_with_the_same_numbers() {
        let c = QuadraticCost::diagonal(
            &[1.0, 0.0, 2.5],
            &[0.1, 0.3],
            &[10.0, 3.0, 0.5],
            &[0.2, -1.0, 0.7],
            0.01,
        )
        .unwrap();
        assert_eq!(c.diagonal, [true, true, true]);
        let mut full = c.clone();
        full.diagonal = [false; 3];
        let (x, u) = ([0.3, 1.7, -2.2], [0.4, -0.9]);
        let derivs = |c: &QuadraticCost| {
            let (mut lx, mut lu) = ([0.0; 3], [0.0; 2]);
            let (mut xx, mut ux, mut uu) = ([0.0; 9], [0.0; 6], [0.0; 4]);
            let hess = Hessians {
                xx: &mut xx,
                ux: &mut ux,
                uu: &mut uu,
            };
            c.running_derivatives(&x, &u, 0, &mut lx, &mut lu, hess)
                .unwrap();
            let (mut vx, mut vxx) = ([0.0; 3], [0.0; 9]);
            c.terminal_derivatives(&x, &mut vx, &mut vxx).unwrap();
            let value = (c.running(&x, &u, 0).unwrap(), c.terminal(&x).unwrap());
            (value, lx, lu, xx, uu, vx, vxx)
        };
        assert_eq!(derivs(&c), derivs(&full));
        // ½ Σ q_i d_i² + ½ Σ r_i u_i², weighted by dt
        let expect = 0.01 * (0.5 * (0.01 + 2.5 * 2.9f64.powi(2)) + 0.5 * (0.1 * 0.16 + 0.3 * 0.81));
        assert!((derivs(&c).0 .0 - expect).abs() < 1e-15);
        // a full weight is not taken for a diagonal one
        let q = vec![1.0, 0.1, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 1.0];
        let dense = QuadraticCost::new(q.clone(), vec![1.0], q, vec![0.0; 3], 0.1).unwrap();
        assert_eq!(dense.diagonal, [false, true, false]);
    }
}
