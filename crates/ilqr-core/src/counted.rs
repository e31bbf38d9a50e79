//! The problem as the stages see it: the user's dynamics and cost behind one
//! wrapper that counts every call, so that no stage counts by hand.

use std::cell::Cell;

use crate::error::ModelResult;
use crate::problem::{ClosedLoop, Cost, Dynamics, Hessians, Problem};
use crate::solution::Evaluations;

/// Borrowed dynamics, cost, initial state and horizon; every model call
/// through it is counted in [`Counted::evaluations`], and made at the
/// absolute step `time + k` for the stages' step `k` (`time` is 0 except
/// in a receding-horizon controller, whose window starts at `time`).
pub(crate) struct Counted<'p, D, C> {
    dynamics: &'p D,
    cost: &'p C,
    /// The initial state `x[0]`.
    pub x0: &'p [f64],
    /// The number of steps N.
    pub horizon: usize,
    /// The problem's noise at the same absolute steps, if any (not
    /// counted: only iLQG and simulation call it).
    pub noise: Option<Timed<'p>>,
    /// The absolute step of the stages' step 0.
    time: usize,
    // one cell per counter: a call costs one load and one store
    dynamics_calls: Cell<usize>,
    jacobian_calls: Cell<usize>,
    second_calls: Cell<usize>,
    cost_calls: Cell<usize>,
    cost_derivative_calls: Cell<usize>,
}

fn bump(c: &Cell<usize>) {
    c.set(c.get() + 1);
}

impl<'p, D: Dynamics, C: Cost> Counted<'p, D, C> {
    pub(crate) fn new(problem: &'p Problem<D, C>) -> Self {
        Self::at(problem, 0)
    }

    /// The problem with its step 0 at the absolute step `time`.
    pub(crate) fn at(problem: &'p Problem<D, C>, time: usize) -> Self {
        Self {
            dynamics: &problem.dynamics,
            cost: &problem.cost,
            x0: &problem.x0,
            horizon: problem.horizon,
            noise: problem.noise.as_deref().map(|inner| Timed { inner, time }),
            time,
            dynamics_calls: Cell::new(0),
            jacobian_calls: Cell::new(0),
            second_calls: Cell::new(0),
            cost_calls: Cell::new(0),
            cost_derivative_calls: Cell::new(0),
        }
    }

    /// Calls made so far.
    pub(crate) fn evaluations(&self) -> Evaluations {
        Evaluations {
            dynamics: self.dynamics_calls.get(),
            jacobians: self.jacobian_calls.get(),
            second_derivatives: self.second_calls.get(),
            cost: self.cost_calls.get(),
            cost_derivatives: self.cost_derivative_calls.get(),
        }
    }

    pub(crate) fn state_dim(&self) -> usize {
        self.dynamics.state_dim()
    }
    pub(crate) fn control_dim(&self) -> usize {
        self.dynamics.control_dim()
    }

    /// [`Dynamics::step`].
    pub(crate) fn step(&self, x: &[f64], u: &[f64], k: usize, next: &mut [f64]) -> ModelResult<()> {
        bump(&self.dynamics_calls);
        self.dynamics.step(x, u, self.time + k, next)
    }
    /// [`Dynamics::jacobians`].
    pub(crate) fn jacobians(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        bump(&self.jacobian_calls);
        self.dynamics.jacobians(x, u, self.time + k, a, b)
    }
    /// [`Dynamics::closed_loop_rollout`] at this problem's time (`law.first`
    /// is taken as 0), counting the N steps of a rollout done.
    pub(crate) fn closed_loop_rollout(
        &self,
        law: &ClosedLoop<'_>,
        xs: &mut [f64],
        us: &mut [f64],
    ) -> ModelResult<bool> {
        let law = ClosedLoop {
            first: self.time + law.first,
            ..*law
        };
        let done = self.dynamics.closed_loop_rollout(&law, xs, us)?;
        if done {
            self.dynamics_calls
                .set(self.dynamics_calls.get() + self.horizon);
        }
        Ok(done)
    }
    /// [`Dynamics::jacobians_along`] from the stages' knot 0 over the knots of `xs`
    /// (`xs.len() / n` of them), counted as that many Jacobian evaluations.
    pub(crate) fn jacobians_along(
        &self,
        xs: &[f64],
        us: &[f64],
        a: &mut [f64],
        b: &mut [f64],
    ) -> ModelResult<()> {
        let knots = xs.len().checked_div(self.state_dim()).unwrap_or(0);
        self.jacobian_calls.set(self.jacobian_calls.get() + knots);
        self.dynamics.jacobians_along(self.time, xs, us, a, b)
    }
    /// [`Dynamics::second_derivatives`].
    pub(crate) fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        bump(&self.second_calls);
        self.dynamics
            .second_derivatives(x, u, self.time + k, w, out)
    }
    /// [`Cost::running`].
    pub(crate) fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        bump(&self.cost_calls);
        self.cost.running(x, u, self.time + k)
    }
    /// [`Cost::trajectory_cost`] at this problem's time, counting the
    /// N + 1 terms of a total given.
    pub(crate) fn trajectory_cost(&self, xs: &[f64], us: &[f64]) -> ModelResult<Option<f64>> {
        let total = self.cost.trajectory_cost(self.time, xs, us)?;
        if total.is_some() {
            self.cost_calls
                .set(self.cost_calls.get() + self.horizon + 1);
        }
        Ok(total)
    }
    /// [`Cost::terminal`].
    pub(crate) fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        bump(&self.cost_calls);
        self.cost.terminal(x)
    }
    /// [`Cost::running_derivatives`].
    pub(crate) fn running_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        bump(&self.cost_derivative_calls);
        self.cost
            .running_derivatives(x, u, self.time + k, lx, lu, hess)
    }
    /// [`Cost::running_derivatives_along`] from the stages' knot 0 over the
    /// knots of `xs` (`xs.len() / n` of them), counted as that many cost
    /// derivative evaluations.
    pub(crate) fn running_derivatives_along(
        &self,
        xs: &[f64],
        us: &[f64],
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        let knots = xs.len().checked_div(self.state_dim()).unwrap_or(0);
        self.cost_derivative_calls
            .set(self.cost_derivative_calls.get() + knots);
        self.cost
            .running_derivatives_along(self.time, xs, us, lx, lu, hess)
    }
    /// [`Cost::terminal_derivatives`].
    pub(crate) fn terminal_derivatives(
        &self,
        x: &[f64],
        vx: &mut [f64],
        vxx: &mut [f64],
    ) -> ModelResult<()> {
        bump(&self.cost_derivative_calls);
        self.cost.terminal_derivatives(x, vx, vxx)
    }
    /// [`Cost::terminal_gauss_newton_hessian`] (not counted: a part of the
    /// terminal derivatives' evaluation).
    pub(crate) fn terminal_gauss_newton_hessian(
        &self,
        x: &[f64],
        vxx: &mut [f64],
    ) -> ModelResult<bool> {
        self.cost.terminal_gauss_newton_hessian(x, vxx)
    }
}

/// A noise model called at absolute steps: `time + k` for step `k`.
#[derive(Clone, Copy)]
pub(crate) struct Timed<'p> {
    inner: &'p dyn crate::problem::Noise,
    time: usize,
}

impl crate::problem::Noise for Timed<'_> {
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.inner.control_dim()
    }
    fn channels(&self) -> usize {
        self.inner.channels()
    }
    fn directions(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state: &mut [f64],
        control: &mut [f64],
    ) -> ModelResult<()> {
        self.inner.directions(x, u, self.time + k, state, control)
    }
    fn directions_du(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        state_du: &mut [f64],
        control_du: &mut [f64],
    ) -> ModelResult<()> {
        self.inner
            .directions_du(x, u, self.time + k, state_du, control_du)
    }
}
