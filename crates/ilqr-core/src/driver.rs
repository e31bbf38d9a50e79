//! What every method's loop shares: the options, evaluation counts, the
//! trace and cost history, the observer, and the gradient stopping test.

use crate::options::Options;
use crate::solution::{Evaluations, IterationRecord, Observer, ObserverAction, Status};

/// State shared by a method's iteration loop and the solver.
pub(crate) struct Driver<'o> {
    pub opts: &'o Options,
    pub evals: Evaluations,
    pub trace: Vec<IterationRecord>,
    pub history: Vec<f64>,
    pub observer: &'o mut dyn Observer,
    /// Projected-gradient norm at the initial controls.
    pub g0: Option<f64>,
}

/// How a method's loop ended.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Outcome {
    pub status: Status,
    pub cost: f64,
    pub iterations: usize,
    pub gradient_norm: f64,
}

impl<'o> Driver<'o> {
    pub(crate) fn new(
        opts: &'o Options,
        observer: &'o mut dyn Observer,
        initial_cost: f64,
    ) -> Self {
        let cap = opts.max_iter.min(10_000) + 1;
        let mut history = Vec::with_capacity(cap + 1);
        history.push(initial_cost);
        Self {
            opts,
            evals: Evaluations::default(),
            trace: Vec::with_capacity(cap),
            history,
            observer,
            g0: None,
        }
    }

    /// Records the projected gradient norm and says whether it meets the
    /// relative gradient test.
    pub(crate) fn gradient_converged(&mut self, gnorm: f64) -> bool {
        let g0 = *self.g0.get_or_insert(gnorm);
        gnorm <= self.opts.grad_tol * g0 || gnorm == 0.0
    }

    /// The stopping tests every method shares, in order: a convergence
    /// found by the previous step (`pending`), the gradient test (counted
    /// only when `test_gradient`; the first finite `gnorm` is recorded as the
    /// reference either way), the iteration limit.
    pub(crate) fn stop_test(
        &mut self,
        pending: Option<Status>,
        gnorm: f64,
        test_gradient: bool,
        iterations: usize,
    ) -> Option<Status> {
        let converged = gnorm.is_finite() && self.gradient_converged(gnorm);
        pending
            .or((test_gradient && converged).then_some(Status::ConvergedGradient))
            .or((iterations >= self.opts.max_iter).then_some(Status::MaxIterations))
    }

    /// A rejected iteration (no step found), for the trace.
    pub(crate) fn rejected(iteration: usize, cost: f64, gradient_norm: f64) -> IterationRecord {
        IterationRecord {
            iteration,
            cost,
            expected_reduction: 0.0,
            actual_reduction: 0.0,
            regularization: 0.0,
            step: 0.0,
            accepted: false,
            gradient_norm,
            time_derivatives: 0.0,
            time_backward: 0.0,
            time_forward: 0.0,
        }
    }

    /// Appends an iteration to the trace and history and asks the observer.
    pub(crate) fn record(&mut self, rec: IterationRecord) -> ObserverAction {
        self.history.push(rec.cost);
        self.trace.push(rec);
        self.observer.observe(&rec)
    }
}

/// Levenberg–Marquardt schedule of Tassa, Erez & Todorov (2012): μ grows
/// and shrinks geometrically with an accelerating factor δ.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Regularization {
    pub mu: f64,
    delta: f64,
    factor: f64,
    min: f64,
    max: f64,
}

impl Regularization {
    pub(crate) fn new(opts: &Options) -> Self {
        Self {
            mu: opts.mu_init,
            delta: 1.0,
            factor: opts.mu_factor,
            min: opts.mu_min,
            max: opts.mu_max,
        }
    }
    /// Increases μ; returns false once it exceeds its maximum.
    pub(crate) fn increase(&mut self) -> bool {
        self.delta = self.factor.max(self.delta * self.factor);
        self.mu = self.min.max(self.mu * self.delta);
        self.mu <= self.max
    }
    /// Decreases μ (to 0 below its minimum).
    pub(crate) fn decrease(&mut self) {
        self.delta = (1.0 / self.factor).min(self.delta / self.factor);
        self.mu *= self.delta;
        if self.mu < self.min {
            self.mu = 0.0;
        }
    }
}
