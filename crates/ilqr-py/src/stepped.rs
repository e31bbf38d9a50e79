//! Time-dependent continuous dynamics `ẋ = f(x, u, k)`, given by Python or
//! numba callables that take the step index `k`: within step `k` the
//! system is `f(·, ·, k)`, and the problem's integrator discretises that
//! step ([`Stepped`]), so RK4's stage points of a step all see its `k`.
//! (The core's `ContinuousDynamics` is time-invariant; its discrete
//! `Dynamics` take the step.)

use std::sync::Arc;

use ilqr_core::{
    ContinuousDynamics, Discretized, Dynamics, Error, Hessians, Integrator, ModelError, ModelResult,
};

/// Continuous dynamics whose `f` takes the step index.
pub(crate) trait StepContinuous: Send + Sync {
    /// Dimension n of the state.
    fn state_dim(&self) -> usize;
    /// Dimension m of the control.
    fn control_dim(&self) -> usize;
    /// `ẋ = f(x, u, k)` into `xdot`.
    fn derivative(&self, x: &[f64], u: &[f64], k: usize, xdot: &mut [f64]) -> ModelResult<()>;
    /// Whether [`jacobians`](Self::jacobians) is given (finite differences
    /// of `f` otherwise).
    fn has_jacobians(&self) -> bool;
    /// `∂f/∂x` (n × n) and `∂f/∂u` (n × m) at step `k`, row-major.
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) -> ModelResult<()>;
}

/// Shared time-dependent continuous dynamics.
pub(crate) type SharedStepped = Arc<dyn StepContinuous>;

/// The continuous dynamics of a Python problem: time-invariant, or
/// time-dependent.
pub(crate) enum ContinuousModel {
    Invariant(Arc<dyn ContinuousDynamics + Send + Sync>),
    Stepped(SharedStepped),
}

/// A [`StepContinuous`] at the step `k`: time-invariant dynamics.
struct AtStep<'a> {
    model: &'a dyn StepContinuous,
    k: usize,
}

/// [`AtStep`] without its Jacobians: the core's finite differences.
struct Values<'a, 'b>(&'b AtStep<'a>);

impl ContinuousDynamics for Values<'_, '_> {
    fn state_dim(&self) -> usize {
        self.0.model.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.0.model.control_dim()
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        self.0.derivative(x, u, xdot)
    }
}

impl ContinuousDynamics for AtStep<'_> {
    fn state_dim(&self) -> usize {
        self.model.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.model.control_dim()
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        self.model.derivative(x, u, self.k, xdot)
    }
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        if self.model.has_jacobians() {
            self.model.jacobians(x, u, self.k, fx, fu)
        } else {
            ContinuousDynamics::jacobians(&Values(self), x, u, fx, fu)
        }
    }
}

/// Time-dependent continuous dynamics discretised step by step: step `k`
/// is the integrator applied to `f(·, ·, k)`.
pub(crate) struct Stepped {
    model: SharedStepped,
    integrator: Integrator,
    dt: f64,
    nq: usize,
}

impl Stepped {
    /// `model` discretised by `integrator` with the time step `dt` (and
    /// `nq` positions, for semi-implicit Euler); checks them as the
    /// integrator does.
    pub fn new(
        model: SharedStepped,
        integrator: Integrator,
        dt: f64,
        nq: usize,
    ) -> Result<Self, Error> {
        let step = AtStep {
            model: &*model,
            k: 0,
        };
        integrator.discretize(step, dt, nq)?;
        Ok(Self {
            model,
            integrator,
            dt,
            nq,
        })
    }

    /// The discrete dynamics of step `k`.
    fn at(&self, k: usize) -> ModelResult<Discretized<AtStep<'_>>> {
        let step = AtStep {
            model: &*self.model,
            k,
        };
        self.integrator
            .discretize(step, self.dt, self.nq)
            .map_err(|e| ModelError::msg(e.to_string()))
    }
}

impl Dynamics for Stepped {
    fn state_dim(&self) -> usize {
        self.model.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.model.control_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], k: usize, x_next: &mut [f64]) -> ModelResult<()> {
        self.at(k)?.step(x, u, k, x_next)
    }
    fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        self.at(k)?.jacobians(x, u, k, a, b)
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        self.at(k)?.second_derivatives(x, u, k, w, out)
    }
}
