//! The loop every method runs in: one stopping rule, the iteration records
//! and their stage timers, the cost history and the observer — all in this
//! file, so that a method's own file holds only its mathematics (the
//! executor of argmin, the `solve` of Crocoddyl's solver base).
//!
//! Each iteration is two calls into the method ([`Algorithm`], the
//! protocol every method implements, defined here beside the loop that
//! calls it):
//!
//! 1. `direction` — at the current iterate: derivatives if they are stale,
//!    then the search direction (ILQR's backward pass, CGD's conjugate
//!    direction, ODE's Newton system), reporting the projected gradient
//!    norm and, if the method has one, the reduction it predicts;
//! 2. the [`StoppingRule`] decides whether to stop here;
//! 3. `step` — the line search along the direction, moving to the new
//!    iterate if a step is accepted;
//!
//! then the record of the iteration goes to the trace and the observer.

use std::time::Instant;

use crate::counted::Counted;
use crate::error::{Error, ModelResult};
use crate::options::Options;
use crate::problem::{Cost, Dynamics};
use crate::solution::{IterationRecord, Observer, ObserverAction, Status};
use crate::stages::backward_pass::second_order_condition;
use crate::stages::linearize::{adjoint, linearize, projected_norm};
use crate::workspace::Workspace;

/// One method: its part of every iteration. [`run`] calls `start` once,
/// then `direction` and `step` until its stopping rule ends the loop, then
/// `finish`.
pub(crate) trait Algorithm<D: Dynamics, C: Cost> {
    /// Prepares to iterate from the nominal trajectory in `cx.ws` (rolled
    /// out, of cost `cost`); keeps the regularisation of the previous solve
    /// if asked. Returns the cost of the iterate it starts from.
    fn start(
        &mut self,
        cx: &mut Context<'_, '_, D, C>,
        cost: f64,
        keep_regularization: bool,
    ) -> Result<f64, Error>;

    /// The search direction at the current iterate (of cost `cost`),
    /// computing the derivatives first if they are stale.
    fn direction(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64) -> Result<Direction, Error>;

    /// A step along the last direction from the current iterate (of cost
    /// `cost`), moving to the new iterate if one is accepted.
    fn step(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64) -> Result<Step, Error>;

    /// Leaves the iterate to return in `cx.ws` with its derivatives and
    /// feedback gains; returns its cost and gradient norm (`end` as the loop
    /// left them).
    fn finish(&mut self, cx: &mut Context<'_, '_, D, C>, end: End) -> Result<End, Error>;

    /// Whether the method's own buffers are sized for the horizon (so that
    /// the solver rebuilds it when the horizon changes): true unless the
    /// method keeps only per-solve state in the shared workspace.
    fn sized_for_horizon(&self) -> bool {
        true
    }
}

/// A boxed method.
pub(crate) type Boxed<D, C> = Box<dyn Algorithm<D, C> + Send>;

/// What a method works with: the counted problem, the shared workspace,
/// the options, and the clock of the derivative stage.
pub(crate) struct Context<'a, 'p, D, C> {
    /// The problem, every call counted.
    pub p: &'a Counted<'p, D, C>,
    /// The shared buffers; `xs`, `us` hold the current iterate.
    pub ws: &'a mut Workspace,
    /// The options of this solve.
    pub opts: &'a Options,
    /// The stopping rule's gradient reference, once it has one.
    pub gradient_reference: Option<f64>,
    /// Seconds spent in [`Context::linearize`] since the last record.
    derivative_time: f64,
}

impl<'a, 'p, D: Dynamics, C: Cost> Context<'a, 'p, D, C> {
    pub(crate) fn new(p: &'a Counted<'p, D, C>, ws: &'a mut Workspace, opts: &'a Options) -> Self {
        Self {
            p,
            ws,
            opts,
            gradient_reference: None,
            derivative_time: 0.0,
        }
    }

    /// Linearises the dynamics and expands the cost along the nominal
    /// `ws.traj` (eq. 3), then the adjoint gradient; returns the projected
    /// gradient norm, NaN if any derivative is not finite. Timed as the
    /// iteration's derivatives.
    pub(crate) fn linearize(&mut self) -> ModelResult<f64> {
        let t = Instant::now();
        let ws = &mut *self.ws;
        linearize(self.p, ws.dims, &ws.traj, &mut ws.lin)?;
        let gnorm = if ws.lin.finite() {
            adjoint(ws.dims, &ws.lin, &mut ws.adjoint, |_, _| {});
            projected_norm(&ws.adjoint.grad, &ws.traj.us, &ws.bounds)
        } else {
            // no gradient exists here: every consumer of it sees NaN
            ws.adjoint.grad.fill(f64::NAN);
            f64::NAN
        };
        self.derivative_time += t.elapsed().as_secs_f64();
        Ok(gnorm)
    }

    /// Runs `phase`, returning its result and its wall time without the
    /// derivative time inside it.
    fn timed<T>(&mut self, phase: impl FnOnce(&mut Self) -> T) -> (T, f64) {
        let d0 = self.derivative_time;
        let t = Instant::now();
        let out = phase(self);
        let wall = t.elapsed().as_secs_f64();
        (out, (wall - (self.derivative_time - d0)).max(0.0))
    }
}

/// What a method's `direction` found at the current iterate.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Direction {
    /// Infinity norm of the projected gradient at the current iterate (NaN
    /// if a derivative there is not finite).
    pub gradient_norm: f64,
    /// The cost reduction a full step is predicted to bring, for methods
    /// with a model the stopping rule may trust (ILQR, DDP).
    pub predicted: Option<f64>,
    /// The regularisation μ the direction was computed with.
    pub regularization: f64,
    /// Why no direction exists, if none does.
    pub failure: Option<Status>,
    /// The current iterate's objective, for a method whose objective the
    /// direction computes (iLQG's expected cost, whose noise share needs
    /// the backward pass): the cost the step and the stopping rule then
    /// start from, and the first entry of the cost history.
    pub cost: Option<f64>,
}

impl Direction {
    /// A direction at an iterate with projected gradient norm `gradient_norm`.
    pub(crate) fn at(gradient_norm: f64) -> Self {
        Self {
            gradient_norm,
            predicted: None,
            regularization: 0.0,
            failure: None,
            cost: None,
        }
    }
}

/// What a method's `step` did.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Step {
    /// Whether the iterate moved.
    pub accepted: bool,
    /// Cost after the step (the unchanged cost if rejected, +∞ if the
    /// step's trajectory was not finite).
    pub cost: f64,
    /// Step length α taken (0 if none).
    pub alpha: f64,
    /// Reduction predicted for the step taken (NaN if the method has no
    /// prediction).
    pub expected_reduction: f64,
    /// Why the method cannot go on after this step, if it cannot.
    pub failure: Option<Status>,
    /// Whether the stopping rule's cost-change test applies to this step:
    /// true for methods whose steps are chosen by the cost; ODE's damped
    /// Newton steps are chosen by the boundary-value residual, and a damped
    /// one can leave the controls, and so the cost, unchanged far from the
    /// optimum (it counts only at full steps).
    pub cost_test: bool,
    /// The deterministic cost `J` of the iterate after the step (= `cost`
    /// but for iLQG, whose `cost` is its expected cost).
    pub deterministic: f64,
}

impl Step {
    /// An accepted step of length `alpha` to cost `cost`.
    pub(crate) fn accepted(cost: f64, alpha: f64, expected_reduction: f64) -> Self {
        Self {
            accepted: true,
            cost,
            alpha,
            expected_reduction,
            failure: None,
            cost_test: true,
            deterministic: cost,
        }
    }
    /// A rejected step: the iterate (of cost `cost`) stays.
    pub(crate) fn rejected(cost: f64, expected_reduction: f64, failure: Option<Status>) -> Self {
        Self {
            accepted: false,
            cost,
            alpha: 0.0,
            expected_reduction,
            failure,
            cost_test: false,
            deterministic: cost,
        }
    }
}

/// Where the loop ended: the returned iterate's cost and gradient norm.
#[derive(Debug, Clone, Copy)]
pub(crate) struct End {
    /// Why the solve ended.
    pub status: Status,
    /// Cost of the returned iterate.
    pub cost: f64,
    /// Projected gradient norm at the returned iterate.
    pub gradient_norm: f64,
    /// Its expected cost under noise, for the method that plans for it
    /// (iLQG; `cost` is then the deterministic cost).
    pub expected_cost: Option<f64>,
    /// How it was computed.
    pub expected_cost_estimate: Option<crate::solution::ExpectedCost>,
}

/// The one stopping rule of every method. Its tests, in order:
///
/// 1. **finite**: the derivatives at the current iterate are not all finite
///    (its projected gradient norm is NaN) → [`Status::NonFinite`];
/// 2. **cost**: the last accepted step changed the cost by at most
///    `cost_tol · |J|` (for steps with [`Step::cost_test`]) →
///    [`Status::ConvergedCost`] if the projected gradient is at most
///    `cost_grad_tol · g_ref` or the Newton decrement of test 7 is
///    negligible, else [`Status::Stalled`];
/// 3. **gradient**: the projected gradient's ∞-norm is at most
///    `grad_tol · g_ref` (or exactly 0) → [`Status::ConvergedGradient`];
/// 4. **iterations**: `max_iter` iterations done → [`Status::MaxIterations`];
/// 5. **failure**: the method found no direction → its status;
/// 6. **prediction**: the direction predicts a reduction of at most
///    `cost_tol · |J|` and the projected gradient is at most
///    `cost_grad_tol · g_ref` → [`Status::ConvergedCost`] (a small prediction
///    with a large gradient — a heavily regularised step — does not stop);
/// 7. **Newton decrement**: the direction predicts a reduction of at most
///    `cost_tol · |J|` with no regularisation (μ = 0): the model's own
///    estimate of what is left to gain, `½ gᵀ Q_uu⁻¹ g` summed over the
///    knots (DDP's exact, ILQR's Gauss–Newton), is negligible →
///    [`Status::ConvergedCost`], at any gradient — so a solve started at an
///    optimum stops there after 0 iterations, where the gradient tests,
///    relative to that start's own gradient, cannot pass.
///
/// `g_ref`, the gradient's reference, is its first value in the solve, or
/// for a warm start the larger of that and the reference of the solve it
/// continues. So a solve never reports convergence unless its projected
/// gradient has fallen by `grad_tol` (`cost_grad_tol` when the cost stops changing) from
/// where the problem started.
///
/// A converged status at a projected gradient of exactly zero (a start at a
/// point of symmetry: a pendulum hanging at rest, `−u² + u⁴` at `u = 0`)
/// must also pass the second-order condition at the returned iterate
/// ([`second_order_condition`]: the true Hessian in the free controls
/// positive semi-definite), else it becomes [`Status::StationaryPoint`] ([`run`]).
///
/// After a step, a cost at or below −1e150 ([`Status::Unbounded`]), the
/// method's failure and then the observer's stop end the loop ([`run`]); an
/// iteration that ends past `max_time` seconds after the start, if the rule
/// does not stop there, ends it with [`Status::TimeLimit`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct StoppingRule {
    cost_tol: f64,
    grad_tol: f64,
    cost_grad_tol: f64,
    max_iter: usize,
    /// The reference of the gradient tests.
    g_ref: Option<f64>,
    /// The projected gradient norm of the iterate where the Newton
    /// decrement test (test 7) stopped the loop, if it did.
    decrement_at: Option<f64>,
}

/// What the stopping rule looks at.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Progress {
    /// Iterations done.
    pub iterations: usize,
    /// Current cost.
    pub cost: f64,
    /// `(cost before, cost after)` of the last step, if it was accepted.
    pub last_change: Option<(f64, f64)>,
    /// The direction at the current iterate.
    pub direction: Direction,
}

impl StoppingRule {
    /// The rule of `opts`, with the gradient reference of a solve this one
    /// continues, if any.
    pub(crate) fn new(opts: &Options, reference: Option<f64>) -> Self {
        Self {
            cost_tol: opts.cost_tol,
            grad_tol: opts.grad_tol,
            cost_grad_tol: opts.cost_grad_tol,
            max_iter: opts.max_iter,
            g_ref: reference.filter(|g| g.is_finite()),
            decrement_at: None,
        }
    }

    /// The gradient reference in use (after the first check).
    pub(crate) fn reference(&self) -> Option<f64> {
        self.g_ref
    }

    /// Whether a converged `status` holds at an iterate of projected
    /// gradient norm `gnorm` — the returned one, which need not be the
    /// iterate the loop stopped at (methods without monotone descent return
    /// their best iterate).
    pub(crate) fn holds(&self, status: Status, gnorm: f64) -> bool {
        let tol = match status {
            Status::ConvergedGradient => self.grad_tol,
            Status::ConvergedCost if self.decrement_at == Some(gnorm) => return true,
            Status::ConvergedCost => self.cost_grad_tol,
            _ => return true,
        };
        match self.g_ref {
            Some(g_ref) => gnorm <= tol * g_ref || gnorm == 0.0,
            None => false,
        }
    }

    /// Whether to stop, and why.
    pub(crate) fn check(&mut self, at: &Progress) -> Option<Status> {
        let dir = &at.direction;
        let gnorm = dir.gradient_norm;
        if !gnorm.is_finite() {
            return Some(Status::NonFinite);
        }
        let g_ref = match self.g_ref {
            Some(g) if g >= gnorm || at.iterations > 0 => g,
            _ => *self.g_ref.insert(gnorm),
        };
        let stationary = |tol: f64| gnorm <= tol * g_ref || gnorm == 0.0;
        let small_change = |change: f64, cost: f64| change <= self.cost_tol * cost.abs();
        let loose = self.cost_grad_tol;
        // test 7's condition: the unregularised model's decrement is negligible
        let decrement = matches!(dir.predicted, Some(p) if small_change(p, at.cost))
            && dir.regularization == 0.0;
        if let Some((before, after)) = at.last_change {
            if small_change((before - after).abs(), before) {
                if stationary(loose) {
                    return Some(Status::ConvergedCost);
                }
                if decrement {
                    self.decrement_at = Some(gnorm);
                    return Some(Status::ConvergedCost);
                }
                return Some(Status::Stalled);
            }
        }
        if stationary(self.grad_tol) {
            return Some(Status::ConvergedGradient);
        }
        if at.iterations >= self.max_iter {
            return Some(Status::MaxIterations);
        }
        if let Some(failure) = dir.failure {
            return Some(failure);
        }
        match dir.predicted {
            Some(p) if small_change(p, at.cost) && stationary(loose) => Some(Status::ConvergedCost),
            // an unregularised model's predicted reduction is its Newton
            // decrement: a bound on what is left to gain, whatever the
            // gradient's size relative to the start's (a start at the
            // optimum, where that reference is the optimum's gradient)
            Some(_) if decrement => {
                self.decrement_at = Some(gnorm);
                Some(Status::ConvergedCost)
            }
            _ => None,
        }
    }
}

/// The trace and cost histories of a solve: the method's objective (the
/// cost, or iLQG's expected cost) and the deterministic cost `J` of the
/// iterate before the first iteration and after each.
pub(crate) struct Log {
    pub trace: Vec<IterationRecord>,
    pub history: Vec<f64>,
    pub deterministic: Vec<f64>,
}

impl Log {
    pub(crate) fn new(opts: &Options, initial_cost: f64) -> Self {
        let cap = opts.max_iter.min(10_000) + 1;
        let mut history = Vec::with_capacity(cap + 1);
        history.push(initial_cost);
        let mut deterministic = Vec::with_capacity(cap + 1);
        deterministic.push(initial_cost);
        Self {
            trace: Vec::with_capacity(cap),
            history,
            deterministic,
        }
    }

    /// Clears the log for a solve from `initial_cost`, keeping its memory.
    pub(crate) fn reset(&mut self, initial_cost: f64) {
        self.trace.clear();
        self.history.clear();
        self.history.push(initial_cost);
        self.deterministic.clear();
        self.deterministic.push(initial_cost);
    }
}

/// Runs `method` from the nominal trajectory in `cx.ws` (rolled out, of
/// cost `cost`) until the stopping rule, a failure or the observer ends
/// it; leaves the returned iterate and its gains in `cx.ws`.
pub(crate) fn run<D: Dynamics, C: Cost>(
    method: &mut dyn Algorithm<D, C>,
    cx: &mut Context<'_, '_, D, C>,
    cost: f64,
    warm: Warm,
    log: &mut Log,
    observer: &mut dyn Observer,
) -> Result<(End, usize, Option<f64>), Error> {
    let mut rule = StoppingRule::new(cx.opts, warm.gradient_reference);
    if warm.gradient_reference.is_none() {
        // a new solve: its first linearisation sets the scale
        cx.ws.lin.control_scale = f64::NAN;
    }
    cx.gradient_reference = rule.reference();
    cx.ws.lin.gauss_newton_wanted = cx.opts.gauss_newton_cost == 1.0;
    let started = Instant::now();
    let mut cost = method.start(cx, cost, warm.regularization)?;
    // the deterministic cost of the iterate (`cost` is the objective)
    let mut deterministic = cost;
    let mut iterations = 0;
    let mut last_change = None;
    let mut gradient_norm;
    let status = loop {
        let (direction, t_direction) = cx.timed(|cx| method.direction(cx, cost));
        let direction = direction?;
        gradient_norm = direction.gradient_norm;
        if let Some(c) = direction.cost {
            cost = c;
            if iterations == 0 {
                // the history is of the objective from its first entry
                if let Some(first) = log.history.first_mut() {
                    *first = c;
                }
            }
        }
        let progress = Progress {
            iterations,
            cost,
            last_change,
            direction,
        };
        let stop = rule.check(&progress);
        cx.gradient_reference = rule.reference();
        if let Some(status) = stop {
            break status;
        }
        // after the stopping rule, so that the iteration that crossed the
        // limit may still converge
        let max_time = cx.opts.max_time;
        if iterations > 0 && max_time.is_finite() && started.elapsed().as_secs_f64() >= max_time {
            break Status::TimeLimit;
        }
        iterations += 1;
        let (step, t_step) = cx.timed(|cx| method.step(cx, cost));
        let step = step?;
        let record = IterationRecord {
            iteration: iterations,
            cost: step.cost,
            expected_reduction: step.expected_reduction,
            actual_reduction: if step.accepted { cost - step.cost } else { 0.0 },
            regularization: direction.regularization,
            step: step.alpha,
            accepted: step.accepted,
            gradient_norm,
            time_derivatives: std::mem::take(&mut cx.derivative_time),
            time_backward: t_direction,
            time_forward: t_step,
        };
        if step.accepted {
            deterministic = step.deterministic;
        }
        log.history.push(record.cost);
        log.deterministic.push(deterministic);
        log.trace.push(record);
        let action = observer.observe(&record);
        last_change = (step.accepted && step.cost_test).then_some((cost, step.cost));
        if step.accepted {
            cost = step.cost;
        }
        if cost <= UNBOUNDED {
            break Status::Unbounded;
        }
        if let Some(failure) = step.failure {
            break failure;
        }
        if action == ObserverAction::Stop {
            break Status::Stopped;
        }
    };
    let end = End {
        status,
        cost,
        gradient_norm,
        expected_cost: None,
        expected_cost_estimate: None,
    };
    let mut end = method.finish(cx, end)?;
    // `finish` leaves the returned iterate's derivatives in the workspace
    if !cx.ws.lin.finite() && !matches!(end.status, Status::Stopped | Status::Unbounded) {
        end.status = Status::NonFinite;
    } else if !rule.holds(end.status, end.gradient_norm) {
        // the returned iterate is not the converged one
        end.status = Status::Stalled;
    } else if end.status.is_converged()
        && end.gradient_norm == 0.0
        && !second_order_condition(cx.p, cx.ws)?
    {
        // a zero gradient is a minimum only if the cost curves up
        end.status = Status::StationaryPoint;
    }
    cx.ws.policy.clear_non_finite();
    Ok((end, iterations, rule.reference()))
}

/// A cost this low means the problem has no minimum: the controls or
/// states that reach it have squares near overflow (≈ 1.3e154 squared), so
/// the next steps cannot be evaluated.
const UNBOUNDED: f64 = -1e150;

/// What a solve carries over from the previous one.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Warm {
    /// Keep the method's regularisation.
    pub regularization: bool,
    /// The gradient reference of the solve this one continues.
    pub gradient_reference: Option<f64>,
}
