//! The cost
//! `J = φ(x[N]) + Σ_k l(x[k], u[k], k)` (eq. 2 in its general form).

use crate::error::{check_finite, Error, ModelError, ModelResult};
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

    /// The derivatives of [`running_derivatives`](Cost::running_derivatives)
    /// at K consecutive knots `first`, `first + 1`, …: the states `xs`
    /// (K · n values, flat) and controls `us` (K · m) into `lx` (K · n),
    /// `lu` (K · m) and the stacked blocks `hess.xx` (K · n · n), `hess.ux`
    /// (K · m · n) and `hess.uu` (K · m · m), knot after knot, each as
    /// `running_derivatives` writes it (n and m follow from the lengths:
    /// `hess.xx.len() / xs.len()` and `hess.uu.len() / us.len()`).
    ///
    /// The linearisation calls this once per iteration for all N knots.
    /// Override it when one call for all knots is cheaper than N calls (a
    /// cost behind an interpreter, a vectorized library;
    /// [`hessians_from_gradient_along`] gives the Hessians of such a cost
    /// from its gradient at every knot in one call); it must give what
    /// `running_derivatives` gives knot by knot. Each call counts as K cost
    /// derivative evaluations in [`Evaluations`](crate::Evaluations).
    /// Default: that loop, stopping at the first error. Slices of
    /// inconsistent lengths are an error.
    ///
    /// ```
    /// use ilqr_core::{Cost, Hessians, ModelResult};
    /// /// l(x, u, k) = k x² u
    /// struct Ramp;
    /// impl Cost for Ramp {
    ///     fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
    ///         Ok(k as f64 * x[0] * x[0] * u[0])
    ///     }
    ///     fn terminal(&self, _x: &[f64]) -> ModelResult<f64> {
    ///         Ok(0.0)
    ///     }
    /// }
    /// let (mut lx, mut lu) = ([0.0; 2], [0.0; 2]);
    /// let (mut xx, mut ux, mut uu) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    /// let hess = Hessians { xx: &mut xx, ux: &mut ux, uu: &mut uu };
    /// // knots 3 and 4 at x = 1, 2 and u = 1, 0.5
    /// Ramp.running_derivatives_along(3, &[1.0, 2.0], &[1.0, 0.5], &mut lx, &mut lu, hess)?;
    /// assert!((lu[0] - 3.0).abs() < 1e-8 && (lu[1] - 16.0).abs() < 1e-8);
    /// assert!((ux[1] - 16.0).abs() < 1e-5);
    /// # Ok::<(), ilqr_core::ModelError>(())
    /// ```
    fn running_derivatives_along(
        &self,
        first: usize,
        xs: &[f64],
        us: &[f64],
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        let (n, m, knots) = check_cost_along(xs, us, lx, lu, &hess)?;
        for k in 0..knots {
            self.running_derivatives(
                &xs[k * n..(k + 1) * n],
                &us[k * m..(k + 1) * m],
                first + k,
                &mut lx[k * n..(k + 1) * n],
                &mut lu[k * m..(k + 1) * m],
                Hessians {
                    xx: &mut hess.xx[k * n * n..(k + 1) * n * n],
                    ux: &mut hess.ux[k * m * n..(k + 1) * m * n],
                    uu: &mut hess.uu[k * m * m..(k + 1) * m * m],
                },
            )?;
        }
        Ok(())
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

    /// A positive semi-definite approximation of the terminal cost's
    /// Hessian for ILQR's Gauss–Newton expansion, written to `vxx`
    /// (n × n), returning `true`; or `false` (the default, `vxx` untouched)
    /// when the exact Hessian of
    /// [`terminal_derivatives`](Cost::terminal_derivatives) serves.
    ///
    /// A least-squares term `½ |r(x)|²` has the exact Hessian
    /// `JᵀJ + Σ rᵢ ∇²rᵢ`, indefinite away from `r = 0`; its Gauss–Newton
    /// part `JᵀJ` (`J = ∂r/∂x`) is what this method gives. Where the exact
    /// one is indefinite, ILQR must regularise `Q_uu` until it is positive
    /// definite, and the large μ that takes makes every step small: a hand
    /// target (`biomech_models::reach::HandCost`) is the case. ILQR's
    /// Gauss–Newton pass uses this approximation only with
    /// [`Options::gauss_newton_cost`](crate::Options::gauss_newton_cost)
    /// set to 1 (it cannot see negative curvature and can be drawn to a
    /// saddle); the exact Hessian stays the one of DDP's second-order
    /// expansion (and of ILQR's near a minimum), of the sensitivities and
    /// of the second-order optimality check.
    ///
    /// ```
    /// use ilqr_core::{Cost, ModelResult, Hessians};
    /// /// ½ (|x|² − 1)²: the residual r = |x|² − 1, J = 2xᵀ
    /// struct Ring;
    /// impl Cost for Ring {
    ///     fn running(&self, _: &[f64], _: &[f64], _: usize) -> ModelResult<f64> { Ok(0.0) }
    ///     fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
    ///         let r = x[0] * x[0] + x[1] * x[1] - 1.0;
    ///         Ok(0.5 * r * r)
    ///     }
    ///     fn terminal_gauss_newton_hessian(&self, x: &[f64], vxx: &mut [f64]) -> ModelResult<bool> {
    ///         for i in 0..2 {
    ///             for j in 0..2 {
    ///                 vxx[i * 2 + j] = 4.0 * x[i] * x[j];
    ///             }
    ///         }
    ///         Ok(true)
    ///     }
    /// }
    /// let mut h = [0.0; 4];
    /// assert!(Ring.terminal_gauss_newton_hessian(&[0.5, 0.0], &mut h)?);
    /// assert_eq!(h, [1.0, 0.0, 0.0, 0.0]);
    /// # Ok::<(), ilqr_core::ModelError>(())
    /// ```
    fn terminal_gauss_newton_hessian(&self, x: &[f64], vxx: &mut [f64]) -> ModelResult<bool> {
        let _ = (x, vxx);
        Ok(false)
    }

    /// The number of steps a time-varying cost is defined for, e.g. a
    /// tracking reference's L ([`QuadraticCost::with_reference`]);
    /// [`Problem::validate`](crate::Problem::validate) checks that it equals
    /// the horizon. Default: `None`, a cost defined for any horizon.
    ///
    /// ```
    /// use ilqr_core::{Cost, QuadraticCost};
    /// let cost = QuadraticCost::diagonal(&[1.0], &[1.0], &[1.0], &[0.0], 0.1).unwrap();
    /// assert_eq!(cost.steps(), None);
    /// let tracking = cost.with_reference(vec![0.0; 4], vec![0.0; 3]).unwrap();
    /// assert_eq!(tracking.steps(), Some(3));
    /// ```
    fn steps(&self) -> Option<usize> {
        None
    }

    /// The total cost `Σ_k running(x[k], u[k], first + k) + terminal(x[N])`
    /// of a whole trajectory (`xs` (N + 1) · n, `us` N · m) in one call, or
    /// `None` (the default) to be summed knot by knot. The solver asks for
    /// it after a closed loop rolled out in one call
    /// ([`Dynamics::closed_loop_rollout`](crate::Dynamics::closed_loop_rollout)),
    /// for models whose every call costs a fixed overhead (a JAX function);
    /// a value that is NaN or +∞ makes it sum knot by knot, to find where.
    ///
    /// ```
    /// use ilqr_core::{Cost, QuadraticCost};
    /// let cost = QuadraticCost::diagonal(&[1.0], &[1.0], &[1.0], &[0.0], 0.1).unwrap();
    /// assert_eq!(cost.trajectory_cost(0, &[1.0, 1.0], &[0.0])?, None);
    /// # Ok::<(), ilqr_core::ModelError>(())
    /// ```
    fn trajectory_cost(&self, first: usize, xs: &[f64], us: &[f64]) -> ModelResult<Option<f64>> {
        let _ = (first, xs, us);
        Ok(None)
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
            fn running_derivatives_along(
                &self,
                first: usize,
                xs: &[f64],
                us: &[f64],
                lx: &mut [f64],
                lu: &mut [f64],
                hess: Hessians<'_>,
            ) -> ModelResult<()> {
                (**self).running_derivatives_along(first, xs, us, lx, lu, hess)
            }
            fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
                (**self).terminal_derivatives(x, vx, vxx)
            }
            fn terminal_gauss_newton_hessian(&self, x: &[f64], vxx: &mut [f64]) -> ModelResult<bool> {
                (**self).terminal_gauss_newton_hessian(x, vxx)
            }
            fn steps(&self) -> Option<usize> {
                (**self).steps()
            }
            fn trajectory_cost(&self, first: usize, xs: &[f64], us: &[f64]) -> ModelResult<Option<f64>> {
                (**self).trajectory_cost(first, xs, us)
            }
        }
    )*};
}
forward_cost!(&T, Box<T>, std::sync::Arc<T>);

/// The state and control dimensions n, m and the number of knots K of the
/// slices of [`Cost::running_derivatives_along`], checking that `xs`
/// (K · n), `us` (K · m), `lx` (K · n), `lu` (K · m) and the blocks of
/// `hess` (K · n · n, K · m · n, K · m · m) agree; n and m follow from
/// `hess.xx.len() / xs.len()` and `hess.uu.len() / us.len()` (0 knots:
/// every slice empty).
pub(crate) fn check_cost_along(
    xs: &[f64],
    us: &[f64],
    lx: &[f64],
    lu: &[f64],
    hess: &Hessians<'_>,
) -> ModelResult<(usize, usize, usize)> {
    let lens = [xs.len(), us.len(), lx.len(), lu.len()];
    let blocks = [hess.xx.len(), hess.ux.len(), hess.uu.len()];
    if lens.iter().chain(&blocks).all(|&l| l == 0) {
        return Ok((0, 0, 0));
    }
    let n = hess.xx.len().checked_div(xs.len()).unwrap_or(0);
    let m = hess.uu.len().checked_div(us.len()).unwrap_or(0);
    let knots = xs.len().checked_div(n).unwrap_or(0);
    let fits = |len: usize, per: Option<usize>| per.and_then(|p| knots.checked_mul(p)) == Some(len);
    let consistent = n > 0
        && m > 0
        && fits(xs.len(), Some(n))
        && fits(us.len(), Some(m))
        && fits(lx.len(), Some(n))
        && fits(lu.len(), Some(m))
        && fits(hess.xx.len(), n.checked_mul(n))
        && fits(hess.ux.len(), m.checked_mul(n))
        && fits(hess.uu.len(), m.checked_mul(m));
    if consistent {
        Ok((n, m, knots))
    } else {
        Err(ModelError::msg(format!(
            "running_derivatives_along: slices of inconsistent lengths: xs {}, us {}, lx {}, \
             lu {}, hess.xx {}, hess.ux {}, hess.uu {}",
            lens[0], lens[1], lens[2], lens[3], blocks[0], blocks[1], blocks[2]
        )))
    }
}

/// The gradient `lx` (n), `lu` (m) and the Hessian blocks of a running cost
/// (or, with `u` empty, of a terminal cost: `lu`, `hess.ux` and `hess.uu`
/// empty too) from its exact gradient alone: `gradient(x, u, gx, gu)`
/// writes `∂l/∂x` into `gx` (n) and `∂l/∂u` into `gu` (m). It is called
/// once at `(x, u)`, and at the 2 (n + m) points `(x, u) ± h_j e_j`, whose
/// central differences, symmetrized, are the Hessian (steps
/// `ε^(1/3) · max(1, |z_j|)`, shrunk tenfold while a probe leaves the
/// cost's domain or is not finite, as the other finite differences do).
/// Allocates nothing after its first call on a thread.
///
/// ```
/// use ilqr_core::{hessians_from_gradient, Hessians, ModelResult};
/// // l(x, u) = x₀² u₀ + cos x₁
/// let gradient = |x: &[f64], u: &[f64], gx: &mut [f64], gu: &mut [f64]| -> ModelResult<()> {
///     gx[0] = 2.0 * x[0] * u[0];
///     gx[1] = -x[1].sin();
///     gu[0] = x[0] * x[0];
///     Ok(())
/// };
/// let (mut lx, mut lu) = ([0.0; 2], [0.0]);
/// let (mut xx, mut ux, mut uu) = ([0.0; 4], [0.0; 2], [0.0]);
/// let hess = Hessians { xx: &mut xx, ux: &mut ux, uu: &mut uu };
/// hessians_from_gradient(&[1.5, 0.3], &[2.0], gradient, &mut lx, &mut lu, hess)?;
/// assert_eq!(lu, [2.25]);
/// assert!((xx[0] - 4.0).abs() < 1e-9 && (xx[3] + 0.3f64.cos()).abs() < 1e-9);
/// assert!((ux[0] - 3.0).abs() < 1e-9 && ux[1].abs() < 1e-9 && uu[0].abs() < 1e-9);
/// # Ok::<(), ilqr_core::ModelError>(())
/// ```
pub fn hessians_from_gradient(
    x: &[f64],
    u: &[f64],
    gradient: impl FnMut(&[f64], &[f64], &mut [f64], &mut [f64]) -> ModelResult<()>,
    lx: &mut [f64],
    lu: &mut [f64],
    hess: Hessians<'_>,
) -> ModelResult<()> {
    finite_diff::hessians_from_gradient(x, u, gradient, lx, lu, hess)
}

/// [`hessians_from_gradient`] at K consecutive knots `first`, `first + 1`,
/// … at once, the layout of [`Cost::running_derivatives_along`] (states
/// `xs` K · n, controls `us` K · m), with the gradients at every knot and
/// at its 2 (n + m) perturbed points from one call `gradient_along(
/// first_knot, rows_per_knot, xs, us, gx, gu)`: the gradient at each row
/// of `xs` (rows × n) and `us` (rows × m) into `gx` (rows × n) and `gu`
/// (rows × m), row `r` being a point of knot `first_knot + r /
/// rows_per_knot`. Each knot's `rows_per_knot = 1 + 2 (n + m)` rows are the
/// knot itself, then `z ± h_j e_j` for each coordinate `j` of `z = (x, u)`,
/// `+` before `−`. So a cost behind an interpreter is called once per
/// linearisation (in chunks of at most 2²⁰ floats of rows).
///
/// The numbers are those of [`hessians_from_gradient`] knot by knot: a
/// knot whose rows are not all finite (or a call that reports leaving the
/// domain, [`ModelError::domain`](crate::ModelError::domain)) is done
/// again knot by knot, by calls of one row (`rows_per_knot = 1`) with
/// steps shrunk near the domain's edge. Allocates nothing after its first
/// call on a thread for the same sizes.
///
/// ```
/// use ilqr_core::{hessians_from_gradient_along, Hessians, ModelResult};
/// // l(x, u, k) = k x² u, its gradient at every row in one call
/// let mut calls = 0;
/// let gradient_along = |first: usize, per: usize, xs: &[f64], us: &[f64],
///                       gx: &mut [f64], gu: &mut [f64]| -> ModelResult<()> {
///     calls += 1;
///     for r in 0..xs.len() {
///         let k = (first + r / per) as f64;
///         gx[r] = 2.0 * k * xs[r] * us[r];
///         gu[r] = k * xs[r] * xs[r];
///     }
///     Ok(())
/// };
/// let (mut lx, mut lu) = ([0.0; 2], [0.0; 2]);
/// let (mut xx, mut ux, mut uu) = ([0.0; 2], [0.0; 2], [0.0; 2]);
/// let hess = Hessians { xx: &mut xx, ux: &mut ux, uu: &mut uu };
/// let (xs, us) = ([1.0, 2.0], [1.0, 0.5]);
/// hessians_from_gradient_along(3, &xs, &us, gradient_along, &mut lx, &mut lu, hess)?;
/// assert_eq!((lx, lu), ([6.0, 8.0], [3.0, 16.0]));
/// assert!((xx[0] - 6.0).abs() < 1e-9 && (ux[1] - 16.0).abs() < 1e-9);
/// assert_eq!(calls, 1);
/// # Ok::<(), ilqr_core::ModelError>(())
/// ```
pub fn hessians_from_gradient_along(
    first: usize,
    xs: &[f64],
    us: &[f64],
    gradient_along: impl FnMut(usize, usize, &[f64], &[f64], &mut [f64], &mut [f64]) -> ModelResult<()>,
    lx: &mut [f64],
    lu: &mut [f64],
    hess: Hessians<'_>,
) -> ModelResult<()> {
    let (n, m, _) = check_cost_along(xs, us, lx, lu, &hess)?;
    if xs.is_empty() {
        return Ok(());
    }
    finite_diff::hessians_from_gradient_along(first, (n, m), xs, us, gradient_along, lx, lu, hess)
}

/// The quadratic cost of eq. (2)/(29)/(32)/(35), with the running part
/// weighted by `dt` (the integral becomes a dt-weighted sum):
///
/// `J = ½ (x[N] − x*)ᵀ Q_f (x[N] − x*) + Σ_k dt · ½ [(x[k] − x*)ᵀ Q (x[k] − x*) + u[k]ᵀ R u[k]]`.
///
/// With a tracking reference of L steps ([`QuadraticCost::with_reference`]:
/// states `x_ref[0..=L]`, controls `u_ref[0..L]`) the constant target `x*`
/// is not used, and the cost is
///
/// `J = ½ (x[N] − x_ref[L])ᵀ Q_f (x[N] − x_ref[L]) + Σ_k dt · ½ [(x[k] − x_ref[j])ᵀ Q (x[k] − x_ref[j]) + (u[k] − u_ref[i])ᵀ R (u[k] − u_ref[i])]`
///
/// with `j = min(k, L)` and `i = min(k, L − 1)`: a step past the
/// reference's end holds its last row, and the terminal cost always uses the
/// last state row `x_ref[L]`. So a receding-horizon controller may ask for
/// absolute steps beyond L, and after [`QuadraticCost::shift_reference`] the
/// terminal row stays the reference's last.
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
    /// The tracking reference, if any.
    reference: Option<Reference>,
}

/// A per-step reference of L steps: `x` holds `(L + 1) · n` values (rows
/// `x_ref[0..=L]`), `u` holds `L · m` (rows `u_ref[0..L]`).
#[derive(Debug, Clone, PartialEq)]
struct Reference {
    x: Vec<f64>,
    u: Vec<f64>,
    steps: usize,
}

/// Moves the rows (of `width` values each) of `rows` `steps` earlier, in
/// place: row `j` becomes row `min(j + steps, last)`.
fn shift_rows(rows: &mut [f64], width: usize, steps: usize) {
    let count = rows.len() / width;
    if count == 0 {
        return;
    }
    let last = count - 1;
    let s = steps.min(last);
    if s == 0 {
        return;
    }
    rows.copy_within(s * width.., 0);
    // rows last − s + 1 ..= last − 1 are stale; row `last` still holds the last row
    for j in count - s..last {
        rows.copy_within(last * width.., j * width);
    }
}

/// The number of rows of `width` values in `v` (named `what`), at least `min`.
fn row_count(what: &'static str, v: &[f64], width: usize, min: usize) -> Result<usize, Error> {
    check_finite(what, v)?;
    if width == 0 || !v.len().is_multiple_of(width) || v.len() / width < min {
        return Err(Error::Invalid {
            what,
            reason: format!(
                "must hold at least {min} rows of {width} values (flat, row-major), \
                 but has {} values",
                v.len()
            ),
        });
    }
    Ok(v.len() / width)
}

/// Whether the row-major k × k matrix `a` is diagonal.
pub(crate) fn is_diagonal(a: &[f64], k: usize) -> bool {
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

#[cfg(test)]
thread_local! {
    /// Dense definiteness checks (an eigendecomposition or a Cholesky
    /// factorization) on this thread, for the tests that a diagonal weight
    /// takes none.
    static DENSE_CHECKS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// Counts a dense definiteness check (tests only).
fn count_dense_check() {
    #[cfg(test)]
    DENSE_CHECKS.with(|c| c.set(c.get() + 1));
}

/// The dense definiteness checks on this thread so far (tests only).
#[cfg(test)]
pub(crate) fn dense_checks() -> usize {
    DENSE_CHECKS.with(|c| c.get())
}

/// The error of a symmetric matrix `what` whose least eigenvalue `min` is
/// negative beyond rounding against its largest magnitude `max`, if it is.
fn psd_verdict(what: &'static str, min: f64, max: f64) -> Result<(), Error> {
    if min < -1e-12 * max.max(1e-300) {
        return Err(Error::Definiteness {
            what,
            reason: format!("must be positive semi-definite, but has eigenvalue {min:e}"),
        });
    }
    Ok(())
}

/// Checks that the row-major `n × n` matrix `a` (named `what`) is finite,
/// symmetric and positive semi-definite: a diagonal one (`diagonal`, see
/// [`is_diagonal`]) in O(n) from its diagonal, any other by its
/// eigenvalues.
pub(crate) fn check_psd(
    what: &'static str,
    a: &[f64],
    n: usize,
    diagonal: bool,
) -> Result<(), Error> {
    if diagonal {
        check_finite(what, a)?;
        let d = (0..n).map(|i| a[i * n + i]);
        let max = d.clone().fold(0.0f64, |s, v| s.max(v.abs()));
        let min = d.fold(f64::INFINITY, f64::min);
        return if n == 0 {
            Ok(())
        } else {
            psd_verdict(what, min, max)
        };
    }
    check_symmetric(what, a, n)?;
    if n == 0 {
        return Ok(());
    }
    count_dense_check();
    let mat = nalgebra::DMatrix::from_row_slice(n, n, a);
    let eig = mat.symmetric_eigenvalues();
    let max = eig.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let min = eig.iter().fold(f64::INFINITY, |s, &v| s.min(v));
    psd_verdict(what, min, max)
}

/// The eigendecomposition of the finite, symmetric, positive semi-definite
/// row-major `n × n` matrix `a` (named `what`, not diagonal: a diagonal one
/// is its own), checked by the same rule as [`check_psd`] from the one
/// decomposition.
pub(crate) fn psd_eigen(
    what: &'static str,
    a: &[f64],
    n: usize,
) -> Result<nalgebra::linalg::SymmetricEigen<f64, nalgebra::Dyn>, Error> {
    check_symmetric(what, a, n)?;
    count_dense_check();
    let eig = nalgebra::DMatrix::from_row_slice(n, n, a).symmetric_eigen();
    let values = &eig.eigenvalues;
    let max = values.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let min = values.iter().fold(f64::INFINITY, |s, &v| s.min(v));
    psd_verdict(what, min, max)?;
    Ok(eig)
}

/// Checks that the row-major `n × n` matrix `a` (named `what`) is finite,
/// symmetric and positive definite: a diagonal one (`diagonal`) in O(n),
/// any other by a Cholesky factorization.
fn check_pd(what: &'static str, a: &[f64], n: usize, diagonal: bool) -> Result<(), Error> {
    if diagonal {
        check_finite(what, a)?;
        // the pivots of a diagonal's Cholesky factorization are its entries
        // (finite: no NaN)
        if let Some(j) = (0..n).find(|&j| a[j * n + j] <= 0.0) {
            return Err(Error::Definiteness {
                what,
                reason: format!(
                    "must be positive definite, but its Cholesky factorization fails at pivot {j}"
                ),
            });
        }
        return Ok(());
    }
    check_symmetric(what, a, n)?;
    count_dense_check();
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
        let diagonal = [is_diagonal(&q, n), is_diagonal(&r, m), is_diagonal(&qf, n)];
        check_psd("Q", &q, n, diagonal[0])?;
        check_psd("Q_f", &qf, n, diagonal[2])?;
        check_pd("R", &r, m, diagonal[1])?;
        Ok(Self {
            n,
            m,
            q,
            r,
            qf,
            x_target,
            dt,
            diagonal,
            reference: None,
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

    /// The same cost with the running part weighted by the time step `dt`
    /// (> 0) instead: the weights, target and reference as they are,
    /// checked once when the cost was made, not again.
    ///
    /// ```
    /// use ilqr_core::{Cost, QuadraticCost};
    /// let cost = QuadraticCost::diagonal(&[2.0], &[1.0], &[0.0], &[0.0], 1.0)?.with_dt(0.5)?;
    /// assert_eq!((cost.dt(), cost.running(&[1.0], &[0.0], 0)?), (0.5, 0.5));
    /// assert!(cost.with_dt(0.0).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn with_dt(mut self, dt: f64) -> Result<Self, Error> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::Invalid {
                what: "dt",
                reason: format!("time step must be positive and finite, got {dt}"),
            });
        }
        self.dt = dt;
        Ok(self)
    }

    /// The same cost tracking a per-step reference of L ≥ 1 steps: states
    /// `x_ref` (`(L + 1) · n` values, rows `x_ref[0..=L]`, flat row-major) and
    /// controls `u_ref` (`L · m` values, rows `u_ref[0..L]`). Step `k` is
    /// charged against `x_ref[min(k, L)]` and `u_ref[min(k, L − 1)]`, the
    /// terminal cost against `x_ref[L]` (see the type's docs); the target
    /// `x*` is then not used. A [`Problem`](crate::Problem) with this cost
    /// needs the horizon L ([`Cost::steps`]).
    ///
    /// ```
    /// use ilqr_core::{Cost, QuadraticCost};
    /// let cost = QuadraticCost::diagonal(&[2.0], &[1.0], &[4.0], &[0.0], 0.5)
    ///     .unwrap()
    ///     .with_reference(vec![1.0, 2.0, 3.0], vec![0.5, -0.5])
    ///     .unwrap();
    /// // step 1: dt · ½ [2 (2.5 − 2)² + 1 (0 + 0.5)²]
    /// assert_eq!(cost.running(&[2.5], &[0.0], 1).unwrap(), 0.5 * 0.5 * (2.0 * 0.25 + 0.25));
    /// // past the end, the last rows hold: x_ref[2] = 3, u_ref[1] = −0.5
    /// assert_eq!(cost.running(&[3.0], &[-0.5], 7).unwrap(), 0.0);
    /// assert_eq!(cost.terminal(&[3.0]).unwrap(), 0.0);
    /// // x_ref needs L + 1 rows for the L rows of u_ref
    /// assert!(QuadraticCost::diagonal(&[2.0], &[1.0], &[4.0], &[0.0], 0.5)
    ///     .unwrap()
    ///     .with_reference(vec![1.0, 2.0], vec![0.5, -0.5])
    ///     .is_err());
    /// ```
    pub fn with_reference(mut self, x_ref: Vec<f64>, u_ref: Vec<f64>) -> Result<Self, Error> {
        let x_rows = row_count("x_ref", &x_ref, self.n, 2)?;
        let u_rows = row_count("u_ref", &u_ref, self.m, 1)?;
        if x_rows != u_rows + 1 {
            return Err(Error::Invalid {
                what: "u_ref",
                reason: format!(
                    "has {u_rows} rows (L = {u_rows} steps) but x_ref has {x_rows} rows \
                     (L = {}): x_ref needs L + 1 rows and u_ref L",
                    x_rows - 1
                ),
            });
        }
        self.reference = Some(Reference {
            x: x_ref,
            u: u_ref,
            steps: u_rows,
        });
        Ok(self)
    }

    /// Removes the tracking reference: the cost is again the one of the
    /// constant target `x*`.
    ///
    /// ```
    /// use ilqr_core::QuadraticCost;
    /// let mut cost = QuadraticCost::diagonal(&[1.0], &[1.0], &[1.0], &[0.0], 0.1)
    ///     .unwrap()
    ///     .with_reference(vec![0.0; 3], vec![0.0; 2])
    ///     .unwrap();
    /// cost.clear_reference();
    /// assert!(cost.reference().is_none());
    /// ```
    pub fn clear_reference(&mut self) {
        self.reference = None;
    }

    /// The tracking reference `(x_ref, u_ref)`, flat row-major, if any.
    ///
    /// ```
    /// use ilqr_core::QuadraticCost;
    /// let cost = QuadraticCost::diagonal(&[1.0], &[1.0], &[1.0], &[0.0], 0.1).unwrap();
    /// assert!(cost.reference().is_none());
    /// let cost = cost.with_reference(vec![0.0, 1.0, 2.0], vec![3.0, 4.0]).unwrap();
    /// assert_eq!(cost.reference(), Some((&[0.0, 1.0, 2.0][..], &[3.0, 4.0][..])));
    /// ```
    pub fn reference(&self) -> Option<(&[f64], &[f64])> {
        self.reference.as_ref().map(|r| (&r.x[..], &r.u[..]))
    }

    /// The tracking reference `(x_ref, u_ref)`, writable in place (its
    /// length is fixed), for example to write new tail rows after
    /// [`QuadraticCost::shift_reference`]. The values written are not
    /// checked: keep them finite.
    ///
    /// ```
    /// use ilqr_core::QuadraticCost;
    /// let mut cost = QuadraticCost::diagonal(&[1.0], &[1.0], &[1.0], &[0.0], 0.1)
    ///     .unwrap()
    ///     .with_reference(vec![0.0, 1.0, 2.0], vec![3.0, 4.0])
    ///     .unwrap();
    /// cost.shift_reference(1);
    /// if let Some((x_ref, u_ref)) = cost.reference_mut() {
    ///     x_ref[2] = 5.0; // the new last row x_ref[L]
    ///     u_ref[1] = 6.0;
    /// }
    /// assert_eq!(cost.reference(), Some((&[1.0, 2.0, 5.0][..], &[4.0, 6.0][..])));
    /// ```
    pub fn reference_mut(&mut self) -> Option<(&mut [f64], &mut [f64])> {
        self.reference
            .as_mut()
            .map(|r| (&mut r.x[..], &mut r.u[..]))
    }

    /// The number of steps L of the tracking reference, if any.
    ///
    /// ```
    /// use ilqr_core::QuadraticCost;
    /// let cost = QuadraticCost::diagonal(&[1.0, 1.0], &[1.0], &[1.0, 1.0], &[0.0; 2], 0.1).unwrap();
    /// assert_eq!(cost.reference_steps(), None);
    /// let cost = cost.with_reference(vec![0.0; 2 * 6], vec![0.0; 5]).unwrap();
    /// assert_eq!(cost.reference_steps(), Some(5));
    /// ```
    pub fn reference_steps(&self) -> Option<usize> {
        self.reference.as_ref().map(|r| r.steps)
    }

    /// Shifts the tracking reference `steps` rows earlier, in place and
    /// without allocating: `x_ref[j] ← x_ref[min(j + steps, L)]` and
    /// `u_ref[i] ← u_ref[min(i + steps, L − 1)]`, so the last rows fill the
    /// vacated tail (what a step past the end would see anyway). Write new
    /// tail rows with [`QuadraticCost::reference_mut`]. Without a reference
    /// it does nothing.
    ///
    /// ```
    /// use ilqr_core::QuadraticCost;
    /// let mut cost = QuadraticCost::diagonal(&[1.0], &[1.0], &[1.0], &[0.0], 0.1)
    ///     .unwrap()
    ///     .with_reference(vec![0.0, 1.0, 2.0, 3.0], vec![10.0, 11.0, 12.0])
    ///     .unwrap();
    /// cost.shift_reference(2);
    /// assert_eq!(cost.reference(), Some((&[2.0, 3.0, 3.0, 3.0][..], &[12.0, 12.0, 12.0][..])));
    /// ```
    pub fn shift_reference(&mut self, steps: usize) {
        if let Some(r) = &mut self.reference {
            shift_rows(&mut r.x, self.n, steps);
            shift_rows(&mut r.u, self.m, steps);
        }
    }

    /// The state row that step `k` is charged against: `x_ref[min(k, L)]`,
    /// or `x*` without a reference (`k = usize::MAX` gives `x_ref[L]`).
    fn state_target(&self, k: usize) -> &[f64] {
        match &self.reference {
            Some(r) => {
                let j = k.min(r.steps);
                &r.x[j * self.n..(j + 1) * self.n]
            }
            None => &self.x_target,
        }
    }

    /// The control row that step `k` is charged against:
    /// `u_ref[min(k, L − 1)]`, or `None` (zero) without a reference.
    fn control_target(&self, k: usize) -> Option<&[f64]> {
        self.reference.as_ref().map(|r| {
            let i = k.min(r.steps - 1);
            &r.u[i * self.m..(i + 1) * self.m]
        })
    }

    /// `½ (x − t)ᵀ W (x − t)` and optionally its gradient `W (x − t)`;
    /// `diagonal` says that `W` is.
    fn quad_state(
        &self,
        w: &[f64],
        diagonal: bool,
        x: &[f64],
        target: &[f64],
        grad: Option<&mut [f64]>,
    ) -> f64 {
        let n = self.n;
        let mut val = 0.0;
        let mut grad = grad;
        for i in 0..n {
            let di = x[i] - target[i];
            let wi = if diagonal {
                w[i * n + i] * di
            } else {
                let row = &w[i * n..(i + 1) * n];
                row.iter()
                    .zip(x)
                    .zip(target)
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

    /// `R (u − t)`, entry `i`, with `t = 0` for `None`.
    fn r_times(&self, u: &[f64], target: Option<&[f64]>, i: usize) -> f64 {
        let m = self.m;
        let row = &self.r[i * m..(i + 1) * m];
        match target {
            None if self.diagonal[1] => row[i] * u[i],
            None => linalg::dot(row, u),
            Some(t) if self.diagonal[1] => row[i] * (u[i] - t[i]),
            Some(t) => row
                .iter()
                .zip(u)
                .zip(t)
                .map(|((r, u), t)| r * (u - t))
                .sum(),
        }
    }

    /// `(u − t)_i` with `t = 0` for `None`.
    fn control_error(u: &[f64], target: Option<&[f64]>, i: usize) -> f64 {
        match target {
            None => u[i],
            Some(t) => u[i] - t[i],
        }
    }
}

impl Cost for QuadraticCost {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        let ut = self.control_target(k);
        let uru: f64 = (0..self.m)
            .map(|i| Self::control_error(u, ut, i) * self.r_times(u, ut, i))
            .sum();
        let xt = self.state_target(k);
        Ok(self.dt * (self.quad_state(&self.q, self.diagonal[0], x, xt, None) + 0.5 * uru))
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        let xt = self.state_target(usize::MAX);
        Ok(self.quad_state(&self.qf, self.diagonal[2], x, xt, None))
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
        let (m, dt) = (self.m, self.dt);
        let xt = self.state_target(k);
        self.quad_state(&self.q, self.diagonal[0], x, xt, Some(lx));
        lx.iter_mut().for_each(|v| *v *= dt);
        let ut = self.control_target(k);
        for i in 0..m {
            lu[i] = dt * self.r_times(u, ut, i);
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
        let xt = self.state_target(usize::MAX);
        self.quad_state(&self.qf, self.diagonal[2], x, xt, Some(vx));
        vxx.copy_from_slice(&self.qf);
        Ok(())
    }
    fn steps(&self) -> Option<usize> {
        self.reference_steps()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_weights_are_checked_without_a_factorization() {
        let before = dense_checks();
        let cost = QuadraticCost::diagonal(&[0.0], &vec![1.0; 4000], &[1.0], &[0.0], 1.0).unwrap();
        let cost = cost.with_dt(0.01).unwrap();
        assert_eq!(dense_checks(), before, "a diagonal weight was factored");
        assert_eq!((cost.control_dim(), cost.dt()), (4000, 0.01));
        let big = QuadraticCost::diagonal(
            &vec![1.0; 4000],
            &[1.0],
            &vec![0.0; 4000],
            &vec![0.0; 4000],
            1.0,
        );
        assert!(big.is_ok());
        assert_eq!(dense_checks(), before);
        // the same verdicts as the dense checks: a zero or negative pivot of R,
        // a negative entry of Q
        for (r, pivot) in [
            (vec![1.0, 0.0], 1),
            (vec![2.0, -1.0, 3.0], 1),
            (vec![0.0], 0),
        ] {
            match QuadraticCost::diagonal(&[0.0], &r, &[1.0], &[0.0], 1.0) {
                Err(Error::Definiteness { what: "R", reason }) => {
                    assert!(reason.ends_with(&format!("pivot {pivot}")), "{reason}")
                }
                other => panic!("{other:?}"),
            }
        }
        match QuadraticCost::diagonal(&[1.0, -0.5], &[1.0], &[0.0; 2], &[0.0; 2], 1.0) {
            Err(Error::Definiteness { what: "Q", reason }) => {
                assert!(reason.contains("eigenvalue -5e-1"), "{reason}")
            }
            other => panic!("{other:?}"),
        }
        assert!(QuadraticCost::diagonal(&[1.0, -1e-14], &[1.0], &[0.0; 2], &[0.0; 2], 1.0).is_ok());
        // a dense weight once each
        let dense = QuadraticCost::new(
            vec![2.0, 1.0, 1.0, 2.0],
            vec![1.0],
            vec![0.0; 4],
            vec![0.0; 2],
            1.0,
        );
        assert!(dense.is_ok());
        assert_eq!(dense_checks(), before + 1);
    }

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

    /// With a tracking reference, too: the diagonal path and the full
    /// products agree bit for bit at steps inside and past the reference.
    #[test]
    fn diagonal_weights_with_a_reference_take_the_short_path_with_the_same_numbers() {
        let x_ref = vec![0.1, -0.4, 0.9, 1.2, 0.3, -0.8, -0.5, 2.0, 0.6];
        let u_ref = vec![0.25, -1.5, 0.75, 0.5];
        let c = QuadraticCost::diagonal(
            &[1.0, 0.0, 2.5],
            &[0.1, 0.3],
            &[10.0, 3.0, 0.5],
            &[0.2, -1.0, 0.7],
            0.01,
        )
        .unwrap()
        .with_reference(x_ref, u_ref)
        .unwrap();
        assert_eq!(c.diagonal, [true, true, true]);
        let mut full = c.clone();
        full.diagonal = [false; 3];
        let (x, u) = ([0.3, 1.7, -2.2], [0.4, -0.9]);
        let derivs = |c: &QuadraticCost, k: usize| {
            let (mut lx, mut lu) = ([0.0; 3], [0.0; 2]);
            let (mut xx, mut ux, mut uu) = ([0.0; 9], [0.0; 6], [0.0; 4]);
            let hess = Hessians {
                xx: &mut xx,
                ux: &mut ux,
                uu: &mut uu,
            };
            c.running_derivatives(&x, &u, k, &mut lx, &mut lu, hess)
                .unwrap();
            let (mut vx, mut vxx) = ([0.0; 3], [0.0; 9]);
            c.terminal_derivatives(&x, &mut vx, &mut vxx).unwrap();
            let value = (c.running(&x, &u, k).unwrap(), c.terminal(&x).unwrap());
            (value, lx, lu, xx, uu, vx, vxx)
        };
        for k in [0, 1, 2, 3, 50] {
            assert_eq!(derivs(&c, k), derivs(&full, k), "step {k}");
        }
        // step 1 is charged against x_ref[1] and u_ref[1]
        let d = [0.3 - 1.2, 1.7 - 0.3, -2.2 + 0.8];
        let e = [0.4 - 0.75, -0.9 - 0.5];
        let expect = 0.01
            * (0.5 * (d[0] * d[0] + 2.5 * d[2] * d[2])
                + 0.5 * (0.1 * e[0] * e[0] + 0.3 * e[1] * e[1]));
        assert!((derivs(&c, 1).0 .0 - expect).abs() < 1e-15);
        // past the end (k ≥ L = 2) both rows hold their last values, and
        // the terminal cost uses x_ref[L]
        assert_eq!(derivs(&c, 2), derivs(&c, 50));
        let t = [0.3 + 0.5, 1.7 - 2.0, -2.2 - 0.6];
        let expect = 0.5 * (10.0 * t[0] * t[0] + 3.0 * t[1] * t[1] + 0.5 * t[2] * t[2]);
        assert!((derivs(&c, 0).0 .1 - expect).abs() < 1e-14);
    }

    #[test]
    fn shift_rows_moves_rows_and_repeats_the_last() {
        let mut v = vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        shift_rows(&mut v, 2, 1);
        assert_eq!(v, [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 6.0, 7.0]);
        shift_rows(&mut v, 2, 2);
        assert_eq!(v, [6.0, 7.0, 6.0, 7.0, 6.0, 7.0, 6.0, 7.0]);
        let mut one = vec![1.0, 2.0];
        shift_rows(&mut one, 2, 5);
        assert_eq!(one, [1.0, 2.0]);
    }
}
