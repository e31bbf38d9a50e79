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

use crate::error::ModelResult;
use crate::problem::finite_diff;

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

    /// Second derivatives of `w · F(x, u)`; see
    /// [`Dynamics::second_derivatives`]. Default: central differences of
    /// [`jacobians`](ContinuousDynamics::jacobians).
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        finite_diff::contracted_second_derivatives(
            self.state_dim(),
            x,
            u,
            w,
            |x, u, a, b| self.jacobians(x, u, a, b),
            out,
        )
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
            fn second_derivatives(&self, x: &[f64], u: &[f64], k: usize, w: &[f64], out: Hessians<'_>) -> ModelResult<()> {
                (**self).second_derivatives(x, u, k, w, out)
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
            fn second_derivatives(&self, x: &[f64], u: &[f64], w: &[f64], out: Hessians<'_>) -> ModelResult<()> {
                (**self).second_derivatives(x, u, w, out)
            }
        }
    )*};
}
forward_dynamics!(&T, Box<T>, std::sync::Arc<T>);
