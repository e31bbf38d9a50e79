//! The problem as the stages see it: the user's dynamics and cost behind one
//! wrapper that counts every call, so that no stage counts by hand.

use std::cell::Cell;

use crate::error::ModelResult;
use crate::problem::{Cost, Dynamics, Hessians, Problem};
use crate::solution::Evaluations;

/// Borrowed dynamics, cost, initial state and horizon; every model call
/// through it is counted in [`Counted::evaluations`].
pub(crate) struct Counted<'p, D, C> {
    dynamics: &'p D,
    cost: &'p C,
    /// The initial state `x[0]`.
    pub x0: &'p [f64],
    /// The number of steps N.
    pub horizon: usize,
    counts: Cell<Evaluations>,
}

impl<'p, D: Dynamics, C: Cost> Counted<'p, D, C> {
    pub(crate) fn new(problem: &'p Problem<D, C>) -> Self {
        Self {
            dynamics: &problem.dynamics,
            cost: &problem.cost,
            x0: &problem.x0,
            horizon: problem.horizon,
            counts: Cell::new(Evaluations::default()),
        }
    }

    /// Calls made so far.
    pub(crate) fn evaluations(&self) -> Evaluations {
        self.counts.get()
    }

    fn count(&self, f: impl FnOnce(&mut Evaluations)) {
        let mut e = self.counts.get();
        f(&mut e);
        self.counts.set(e);
    }

    pub(crate) fn state_dim(&self) -> usize {
        self.dynamics.state_dim()
    }
    pub(crate) fn control_dim(&self) -> usize {
        self.dynamics.control_dim()
    }

    /// [`Dynamics::step`].
    pub(crate) fn step(&self, x: &[f64], u: &[f64], k: usize, next: &mut [f64]) -> ModelResult<()> {
        self.count(|e| e.dynamics += 1);
        self.dynamics.step(x, u, k, next)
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
        self.count(|e| e.jacobians += 1);
        self.dynamics.jacobians(x, u, k, a, b)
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
        self.count(|e| e.second_derivatives += 1);
        self.dynamics.second_derivatives(x, u, k, w, out)
    }
    /// [`Cost::running`].
    pub(crate) fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        self.count(|e| e.cost += 1);
        self.cost.running(x, u, k)
    }
    /// [`Cost::terminal`].
    pub(crate) fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        self.count(|e| e.cost += 1);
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
        self.count(|e| e.cost_derivatives += 1);
        self.cost.running_derivatives(x, u, k, lx, lu, hess)
    }
    /// [`Cost::terminal_derivatives`].
    pub(crate) fn terminal_derivatives(
        &self,
        x: &[f64],
        vx: &mut [f64],
        vxx: &mut [f64],
    ) -> ModelResult<()> {
        self.count(|e| e.cost_derivatives += 1);
        self.cost.terminal_derivatives(x, vx, vxx)
    }
}
