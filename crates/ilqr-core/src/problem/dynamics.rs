//! The system.
//!
//! A discrete system `x[k+1] = f(x[k], u[k], k)` (eq. 1 of Li & Todorov 2004)
//! implements [`Dynamics`]. A continuous-time system `ẋ = F(x, u)` implements
//! [`ContinuousDynamics`] and becomes a [`Dynamics`] through one of the
//! discretizers of [`crate::problem::integrators`].
//!
//! # Layout
//! Every matrix crossing this interface is a dense **row-major** `&[f64]`:
//! entry `(i, j)` of an `r × c` matrix is at `i * c + j`. So the Jacobian
//! `A = ∂f/∂x` (n × n) has `a[i * n + j] = ∂f_i/∂x_j`, `B = ∂f/∂u` (n × m) has
//! `b[i * m + j] = ∂f_i/∂u_j`, and a mixed second derivative block `∂²/∂u∂x`
//! (m × n) has entry `(i, j) = ∂²/∂u_i∂x_j`.

use crate::error::{ModelError, ModelResult};
use crate::problem::finite_diff;
use crate::problem::scheme::Scheme;

/// The feedback law of a forward pass, for a model that rolls out a whole
/// horizon in one call ([`Dynamics::closed_loop_rollout`]): from `x0`,
/// `u[k] = clamp(ū[k] + α k[k] + K[k] (x[k] − x̄[k]))` (eq. 16 of Li &
/// Todorov 2004 with the step α of the line search), then
/// `x[k+1] = f(x[k], u[k], first + k)`, for k = 0 … N − 1. The clamp is
/// the solver's: a value within 4 ε (relative) of a finite bound is put
/// on it.
#[derive(Debug, Clone, Copy)]
pub struct ClosedLoop<'a> {
    /// Index of the first step (a receding horizon's time; 0 otherwise).
    pub first: usize,
    /// Initial state, n.
    pub x0: &'a [f64],
    /// Nominal states x̄, (N + 1) · n.
    pub xs: &'a [f64],
    /// Nominal controls ū, N · m.
    pub us: &'a [f64],
    /// Feedforward terms k, N · m.
    pub feedforward: &'a [f64],
    /// Feedback gains K, N · m · n (each step's m × n, row-major).
    pub gains: &'a [f64],
    /// Step length α.
    pub alpha: f64,
    /// The control bounds `(lower, upper)`, m each, if any bound is finite.
    pub bounds: Option<(&'a [f64], &'a [f64])>,
}

/// Second-derivative blocks of a scalar function of `(x, u)`, written by the
/// derivative methods: `xx` (n × n), `ux` (m × n, entry `(i, j)` is
/// `∂²/∂u_i∂x_j`) and `uu` (m × m), all row-major.
#[derive(Debug)]
pub struct Hessians<'a> {
    /// `∂²/∂x²`, n × n.
    pub xx: &'a mut [f64],
    /// `∂²/∂u∂x`, m × n.
    pub ux: &'a mut [f64],
    /// `∂²/∂u²`, m × m.
    pub uu: &'a mut [f64],
}

/// A discrete-time system `x[k+1] = f(x[k], u[k], k)` (eq. 1).
///
/// Only [`state_dim`](Dynamics::state_dim), [`control_dim`](Dynamics::control_dim)
/// and [`step`](Dynamics::step) are required; the Jacobians (eq. 3) default to
/// central finite differences and the second derivatives (needed by DDP) to
/// finite differences of the Jacobians. Override them with exact ones for
/// speed and accuracy.
///
/// ```
/// use ilqr_core::{Dynamics, ModelResult};
///
/// /// x[k+1] = 0.9 x[k] + u[k]
/// struct Decay;
/// impl Dynamics for Decay {
///     fn state_dim(&self) -> usize { 1 }
///     fn control_dim(&self) -> usize { 1 }
///     fn step(&self, x: &[f64], u: &[f64], _k: usize, x_next: &mut [f64]) -> ModelResult<()> {
///         x_next[0] = 0.9 * x[0] + u[0];
///         Ok(())
///     }
/// }
///
/// let (mut a, mut b) = ([0.0], [0.0]);
/// Decay.jacobians(&[2.0], &[0.5], 0, &mut a, &mut b).unwrap();
/// assert!((a[0] - 0.9).abs() < 1e-8 && (b[0] - 1.0).abs() < 1e-8);
/// ```
pub trait Dynamics {
    /// Dimension n of the state.
    fn state_dim(&self) -> usize;
    /// Dimension m of the control.
    fn control_dim(&self) -> usize;

    /// Writes `f(x, u, k)` into `x_next` (length n).
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()>;

    /// Writes `A = ∂f/∂x` (n × n) into `a` and `B = ∂f/∂u` (n × m) into `b`,
    /// row-major (eq. 3). Default: central finite differences with a
    /// per-component step `ε^(1/3) · max(1, |z_j|)`.
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        finite_diff::jacobians(
            self.state_dim(),
            x,
            u,
            |x, u, out| self.step(x, u, k, out),
            a,
            b,
        )
    }

    /// Writes the Jacobians (eq. 3) of the consecutive knots `first`,
    /// `first + 1`, … at the states `xs` and controls `us` (K knots, flat:
    /// `xs` holds K · n values, `us` K · m) into `a` (K · n · n) and `b`
    /// (K · n · m), knot after knot, each block as
    /// [`jacobians`](Dynamics::jacobians) writes it.
    ///
    /// The linearisation calls this once per iteration for all N knots.
    /// Override it when one call for all knots is cheaper than N calls (a
    /// model behind an interpreter, a vectorized library) or to split the
    /// knots over threads ([`Parallel`](crate::Parallel)); it must give what
    /// `jacobians` gives knot by knot. Each call counts as K Jacobian
    /// evaluations in [`Evaluations`](crate::Evaluations). Default: that
    /// loop, stopping at the first error. Slices of inconsistent lengths are
    /// an error.
    ///
    /// ```
    /// use ilqr_core::{Dynamics, ModelResult};
    /// /// x[k+1] = x[k] + x[k]² u[k]
    /// struct Quad;
    /// impl Dynamics for Quad {
    ///     fn state_dim(&self) -> usize { 1 }
    ///     fn control_dim(&self) -> usize { 1 }
    ///     fn step(&self, x: &[f64], u: &[f64], _k: usize, next: &mut [f64]) -> ModelResult<()> {
    ///         next[0] = x[0] + x[0] * x[0] * u[0];
    ///         Ok(())
    ///     }
    ///     fn jacobians(&self, x: &[f64], u: &[f64], _k: usize, a: &mut [f64], b: &mut [f64]) -> ModelResult<()> {
    ///         a[0] = 1.0 + 2.0 * x[0] * u[0];
    ///         b[0] = x[0] * x[0];
    ///         Ok(())
    ///     }
    /// }
    /// let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
    /// Quad.jacobians_along(0, &[1.0, 2.0, 3.0], &[0.5, 0.0, 1.0], &mut a, &mut b)?;
    /// assert_eq!((a, b), ([2.0, 1.0, 7.0], [1.0, 4.0, 9.0]));
    /// # Ok::<(), ilqr_core::ModelError>(())
    /// ```
    fn jacobians_along(
        &self,
        first: usize,
        xs: &[f64],
        us: &[f64],
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        let (n, m) = (self.state_dim(), self.control_dim());
        let knots = check_along(n, m, xs, us, a, b)?;
        for k in 0..knots {
            self.jacobians(
                &xs[k * n..(k + 1) * n],
                &us[k * m..(k + 1) * m],
                first + k,
                &mut a[k * n * n..(k + 1) * n * n],
                &mut b[k * n * m..(k + 1) * n * m],
            )?;
        }
        Ok(())
    }

    /// Writes the second derivatives of `w · f(x, u, k)` (the dynamics
    /// contracted with a vector `w` of length n): `Σ_i w_i ∂²f_i/∂x²`,
    /// `Σ_i w_i ∂²f_i/∂u∂x` and `Σ_i w_i ∂²f_i/∂u²`. This is what DDP adds to
    /// its backward pass. Default: central differences of
    /// [`jacobians`](Dynamics::jacobians).
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        finite_diff::contracted_second_derivatives(
            self.state_dim(),
            x,
            u,
            w,
            |x, u, a, b| self.jacobians(x, u, k, a, b),
            out,
        )
    }

    /// Rolls out the closed loop `law` over the whole horizon in one call:
    /// writes the states, (N + 1) · n from `law.x0`, into `xs` and the
    /// controls applied, N · m, into `us`, and returns `true`; or returns
    /// `false` (the default), and the solver steps the model knot by knot
    /// with [`step`](Dynamics::step). For models whose every call costs a
    /// fixed overhead (a JAX function's dispatch): one call per line-search
    /// trial instead of N. It must agree with stepping the law through
    /// `step`; a non-finite state or control ends the trial as there.
    ///
    /// ```
    /// use ilqr_core::{ClosedLoop, Dynamics, ModelResult};
    /// struct Shift; // x[k+1] = x[k] + u[k]
    /// impl Dynamics for Shift {
    ///     fn state_dim(&self) -> usize { 1 }
    ///     fn control_dim(&self) -> usize { 1 }
    ///     fn step(&self, x: &[f64], u: &[f64], _k: usize, next: &mut [f64]) -> ModelResult<()> {
    ///         next[0] = x[0] + u[0];
    ///         Ok(())
    ///     }
    /// }
    /// let law = ClosedLoop {
    ///     first: 0, x0: &[0.0], xs: &[0.0; 3], us: &[0.0; 2], feedforward: &[1.0; 2],
    ///     gains: &[0.0; 2], alpha: 0.5, bounds: None,
    /// };
    /// let (mut xs, mut us) = ([0.0; 3], [0.0; 2]);
    /// assert!(!Shift.closed_loop_rollout(&law, &mut xs, &mut us)?); // steps instead
    /// # Ok::<(), ilqr_core::ModelError>(())
    /// ```
    fn closed_loop_rollout(
        &self,
        law: &ClosedLoop<'_>,
        xs: &mut [f64],
        us: &mut [f64],
    ) -> ModelResult<bool> {
        let _ = (law, xs, us);
        Ok(false)
    }
}

/// A continuous-time system `ẋ = F(x, u)`, such as eq. (27)/(28) of the arm.
///
/// Turn it into a [`Dynamics`] with [`Euler`](crate::Euler),
/// [`Rk4`](crate::Rk4) or [`SemiImplicitEuler`](crate::SemiImplicitEuler).
/// Derivative defaults are finite differences, as for [`Dynamics`].
///
/// ```
/// use ilqr_core::{ContinuousDynamics, Dynamics, Euler, ModelResult};
///
/// /// A double integrator: q̈ = u.
/// struct DoubleIntegrator;
/// impl ContinuousDynamics for DoubleIntegrator {
///     fn state_dim(&self) -> usize { 2 }
///     fn control_dim(&self) -> usize { 1 }
///     fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
///         xdot[0] = x[1];
///         xdot[1] = u[0];
///         Ok(())
///     }
/// }
///
/// let sys = Euler::new(DoubleIntegrator, 0.1).unwrap();
/// let mut next = [0.0; 2];
/// sys.step(&[1.0, 2.0], &[3.0], 0, &mut next).unwrap();
/// assert!((next[0] - 1.2).abs() < 1e-12 && (next[1] - 2.3).abs() < 1e-12);
/// ```
pub trait ContinuousDynamics {
    /// Dimension n of the state.
    fn state_dim(&self) -> usize;
    /// Dimension m of the control.
    fn control_dim(&self) -> usize;

    /// Writes `F(x, u)` into `xdot` (length n).
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()>;

    /// Writes `∂F/∂x` (n × n) into `fx` and `∂F/∂u` (n × m) into `fu`,
    /// row-major. Default: central finite differences.
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        finite_diff::jacobians(
            self.state_dim(),
            x,
            u,
            |x, u, out| self.derivative(x, u, out),
            fx,
            fu,
        )
    }

    /// `∂F/∂x` and `∂F/∂u` at K points at once: `xs` (K · n), `us` (K · m)
    /// into `fx` (K · n · n) and `fu` (K · n · m), point after point; see
    /// [`Dynamics::jacobians_along`]. [`Euler`](crate::Euler) and
    /// [`SemiImplicitEuler`](crate::SemiImplicitEuler) call it once per
    /// linearisation; [`Rk4`](crate::Rk4), whose stage points depend on
    /// the stages before, calls [`jacobians`](ContinuousDynamics::jacobians)
    /// point by point. Default: that loop.
    ///
    /// ```
    /// use ilqr_core::{ContinuousDynamics, ModelResult};
    /// struct Decay;
    /// impl ContinuousDynamics for Decay {
    ///     fn state_dim(&self) -> usize { 1 }
    ///     fn control_dim(&self) -> usize { 1 }
    ///     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
    ///         xd[0] = -x[0] + u[0];
    ///         Ok(())
    ///     }
    /// }
    /// let (mut fx, mut fu) = ([0.0; 2], [0.0; 2]);
    /// Decay.jacobians_along(&[1.0, 2.0], &[0.0, 0.0], &mut fx, &mut fu)?;
    /// assert!(fx.iter().all(|v| (v + 1.0).abs() < 1e-8));
    /// assert!(fu.iter().all(|v| (v - 1.0).abs() < 1e-8));
    /// # Ok::<(), ilqr_core::ModelError>(())
    /// ```
    fn jacobians_along(
        &self,
        xs: &[f64],
        us: &[f64],
        fx: &mut [f64],
        fu: &mut [f64],
    ) -> ModelResult<()> {
        let (n, m) = (self.state_dim(), self.control_dim());
        let knots = check_along(n, m, xs, us, fx, fu)?;
        for k in 0..knots {
            self.jacobians(
                &xs[k * n..(k + 1) * n],
                &us[k * m..(k + 1) * m],
                &mut fx[k * n * n..(k + 1) * n * n],
                &mut fu[k * n * m..(k + 1) * n * m],
            )?;
        }
        Ok(())
    }

    /// Second derivatives of `w · F(x, u)`; see
    /// [`Dynamics::second_derivatives`]. Default: central differences of
    /// the Jacobians at the 2 (n + m) perturbed points, all from one
    /// [`jacobians_along`](ContinuousDynamics::jacobians_along) call.
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        finite_diff::contracted_second_derivatives_along(
            self.state_dim(),
            x,
            u,
            w,
            |xs, us, a, b| self.jacobians_along(xs, us, a, b),
            out,
        )
    }

    /// [`Dynamics::closed_loop_rollout`] of the system discretized by
    /// `scheme`: `true` if it rolled out `law` into `xs` and `us` in one
    /// call, `false` (the default) to be stepped knot by knot by the
    /// integrator.
    fn closed_loop_rollout(
        &self,
        scheme: Scheme,
        law: &ClosedLoop<'_>,
        xs: &mut [f64],
        us: &mut [f64],
    ) -> ModelResult<bool> {
        let _ = (scheme, law, xs, us);
        Ok(false)
    }
}

/// Second derivatives of `w · F(x, u)` for a continuous-time model whose
/// rows weighted by `w` do not depend on the control through its second
/// derivatives (`∂²F_i/∂u² = 0`): central differences of the Jacobians
/// along the n states only — 2n perturbed points from one
/// [`jacobians_along`](ContinuousDynamics::jacobians_along) call where the
/// default [`second_derivatives`](ContinuousDynamics::second_derivatives)
/// takes 2 (n + m) — giving `Σ_i w_i ∂²F_i/∂x²` and `Σ_i w_i ∂²F_i/∂u∂x`,
/// with `∂²/∂u²` set to zero. `w` may be shorter than n: rows past it weigh
/// nothing, so a model can pass the rows that qualify and add the exact
/// second derivatives of the others itself (the muscle models of
/// `biomech-models` do so for their activation dynamics). Allocates nothing
/// after its first call on a thread.
///
/// ```
/// use ilqr_core::{state_second_derivatives, ContinuousDynamics, Hessians, ModelResult};
/// /// ẋ = (x₁ x₂, u): the first row does not depend on u
/// struct Product;
/// impl ContinuousDynamics for Product {
///     fn state_dim(&self) -> usize { 2 }
///     fn control_dim(&self) -> usize { 1 }
///     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
///         xd[0] = x[0] * x[1];
///         xd[1] = u[0];
///         Ok(())
///     }
/// }
/// let (mut xx, mut ux, mut uu) = ([0.0; 4], [0.0; 2], [0.0; 1]);
/// let out = Hessians { xx: &mut xx, ux: &mut ux, uu: &mut uu };
/// state_second_derivatives(&Product, &[1.0, 2.0], &[0.5], &[3.0], out)?;
/// // 3 · ∂²(x₁ x₂)/∂x²
/// assert!((xx[1] - 3.0).abs() < 1e-6 && (xx[2] - 3.0).abs() < 1e-6 && xx[0].abs() < 1e-6);
/// assert_eq!((ux, uu), ([0.0; 2], [0.0]));
/// # Ok::<(), ilqr_core::ModelError>(())
/// ```
pub fn state_second_derivatives<S: ContinuousDynamics + ?Sized>(
    sys: &S,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    out: Hessians<'_>,
) -> ModelResult<()> {
    finite_diff::second_derivatives_along(
        sys.state_dim(),
        x,
        u,
        w,
        x.len(),
        |xs, us, a, b| sys.jacobians_along(xs, us, a, b),
        out,
    )
}

/// The number of knots K of a batch of Jacobians, checking that `xs`
/// (K · n), `us` (K · m), `a` (K · n · n) and `b` (K · n · m) agree.
pub(crate) fn check_along(
    n: usize,
    m: usize,
    xs: &[f64],
    us: &[f64],
    a: &[f64],
    b: &[f64],
) -> ModelResult<usize> {
    let knots = xs.len().checked_div(n).unwrap_or(0);
    let fits = |len: usize, per: usize| knots.checked_mul(per) == Some(len);
    if fits(xs.len(), n)
        && fits(us.len(), m)
        && n.checked_mul(n).is_some_and(|nn| fits(a.len(), nn))
        && n.checked_mul(m).is_some_and(|nm| fits(b.len(), nm))
    {
        Ok(knots)
    } else {
        Err(ModelError::msg(format!(
            "jacobians_along: slices of inconsistent lengths for n = {n}, m = {m}: \
             xs {}, us {}, a {}, b {}",
            xs.len(),
            us.len(),
            a.len(),
            b.len()
        )))
    }
}

macro_rules! forward_dynamics {
    ($($ptr:ty),*) => {$(
        impl<T: Dynamics + ?Sized> Dynamics for $ptr {
            fn state_dim(&self) -> usize { (**self).state_dim() }
            fn control_dim(&self) -> usize { (**self).control_dim() }
            fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
                (**self).step(x, u, k, x_next)
            }
            fn jacobians(&self, x: &[f64], u: &[f64], k: usize, a: &mut [f64], b: &mut [f64]) -> ModelResult<()> {
                (**self).jacobians(x, u, k, a, b)
            }
            fn jacobians_along(&self, first: usize, xs: &[f64], us: &[f64], a: &mut [f64], b: &mut [f64]) -> ModelResult<()> {
                (**self).jacobians_along(first, xs, us, a, b)
            }
            fn second_derivatives(&self, x: &[f64], u: &[f64], k: usize, w: &[f64], out: Hessians<'_>) -> ModelResult<()> {
                (**self).second_derivatives(x, u, k, w, out)
            }
            fn closed_loop_rollout(&self, law: &ClosedLoop<'_>, xs: &mut [f64], us: &mut [f64]) -> ModelResult<bool> {
                (**self).closed_loop_rollout(law, xs, us)
            }
        }
        impl<T: ContinuousDynamics + ?Sized> ContinuousDynamics for $ptr {
            fn state_dim(&self) -> usize { (**self).state_dim() }
            fn control_dim(&self) -> usize { (**self).control_dim() }
            fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
                (**self).derivative(x, u, xdot)
            }
            fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
                (**self).jacobians(x, u, fx, fu)
            }
            fn jacobians_along(&self, xs: &[f64], us: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
                (**self).jacobians_along(xs, us, fx, fu)
            }
            fn second_derivatives(&self, x: &[f64], u: &[f64], w: &[f64], out: Hessians<'_>) -> ModelResult<()> {
                (**self).second_derivatives(x, u, w, out)
            }
            fn closed_loop_rollout(&self, scheme: Scheme, law: &ClosedLoop<'_>, xs: &mut [f64], us: &mut [f64]) -> ModelResult<bool> {
                (**self).closed_loop_rollout(scheme, law, xs, us)
            }
        }
    )*};
}
forward_dynamics!(&T, Box<T>, std::sync::Arc<T>);
