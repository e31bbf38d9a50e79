//! Receding-horizon control (model-predictive control, MPC): re-solve the
//! optimal control problem from every measured state, warm-started from the
//! previous plan shifted by the steps that have passed, and apply the first
//! control.
//!
//! At the plant's step `t` in the measured state `x`, [`Mpc::step`]
//!
//! 1. shifts the last plan (states, controls, gains) by the `s` steps since
//!    it was made: knot `k` takes knot `k + s`, the vacated tail repeats the
//!    last state and gain and takes the [`Fill`] controls;
//! 2. re-solves over the window of steps `t .. t + H` from `x`, starting
//!    from the closed-loop rollout `u = ū + K (x − x̄)` of the shifted plan
//!    (a [warm start](crate::WarmStart) keeping the gains and μ), with at
//!    most [`MpcOptions::solver`]`.max_iter` iterations (one by default)
//!    and at most [`MpcOptions::max_time`] seconds;
//! 3. returns the plan's first control.
//!
//! The models are called at the absolute steps `t + k` of the window's
//! steps `k`, so time-varying dynamics and costs (a tracking reference of
//! [`QuadraticCost`](crate::QuadraticCost) over N steps, held at its end)
//! see the plant's time. The window is the rest of the problem's horizon
//! with [`Horizon::Shrinking`] (`H = N − t`: a movement that must end at
//! N, like the paper's reaches), or N steps ahead with
//! [`Horizon::Receding`] (regulation, tracking). Between re-solves
//! ([`MpcOptions::resolve_every`] > 1) the plan's feedback law
//! `u = ū[s] + K[s] (x − x̄[s])` gives the control.
//!
//! The first step solves from scratch with [`MpcOptions::initial`] (and
//! sizes the calling thread's scratch buffers of the finite-difference
//! derivative defaults); every later step on that thread allocates nothing
//! (ILQR, DDP and iLQG; the other methods rebuild their buffers when a
//! shrinking window changes length).
//!
//! # A bad measurement
//!
//! The control returned is always finite and within the bounds. A state
//! that is not finite (NaN, ±∞) is an error and leaves the controller as
//! it was. A finite state from which the plan's rollout overflows (a
//! sensor glitch of 1e200, a velocity that makes the dynamics blow up) is
//! no error: the warm start's plan is not finite, so the step solves from
//! scratch from that state as the first step does ([`StepInfo::cold_start`];
//! with [`MpcOptions::initial`], capped by [`MpcOptions::max_time`]); if that
//! plan is not finite either, the step returns the last plan's control at
//! this step (on the first step the initial control), clamped into the
//! bounds, with status [`Status::NonFinite`], and forgets the plan
//! ([`Mpc::plan`] is `None`): the next step solves from scratch, so the
//! controller recovers by itself once the states are good again. Between
//! re-solves, a feedback control `ū + K (x − x̄)` that overflows is
//! replaced by the plan's `ū`.

use std::time::Instant;

use crate::driver::Log;
use crate::error::{check_finite, check_len, Error, ModelResult};
use crate::options::Options;
use crate::problem::{Cost, Dynamics, Problem};
use crate::simulate::Policy;
use crate::solution::{IterationRecord, Observer, ObserverAction, Status};
use crate::solver::{Init, Solver, WarmStart};

/// The window an [`Mpc`] plans over at step `t` of a problem of N steps.
///
/// ```
/// use ilqr_core::mpc::Horizon;
/// assert_eq!(Horizon::default(), Horizon::Shrinking);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Horizon {
    /// Steps `t .. N`: the rest of a movement with a fixed end (steps
    /// `t ≥ N` are an error). With no disturbance and converged re-solves
    /// the closed loop is the open-loop optimum (Bellman's principle).
    #[default]
    Shrinking,
    /// Steps `t .. t + N`: a window of fixed length that moves with time.
    Receding,
}

/// The controls a shifted plan takes in its vacated tail.
///
/// ```
/// use ilqr_core::mpc::Fill;
/// let hold = Fill::Constant(vec![0.1; 6]); // a baseline muscle excitation
/// assert!(matches!(Fill::default(), Fill::RepeatLast));
/// # let _ = hold;
/// ```
#[derive(Clone, Default)]
pub enum Fill {
    /// The plan's last control, repeated.
    #[default]
    RepeatLast,
    /// Zeros (clamped into the bounds by the rollout).
    Zero,
    /// A constant control (m values).
    Constant(Vec<f64>),
    /// A user policy `f(x, t, u)`: the control `u` (m) in the plan's last
    /// state `x` at the absolute step `t` of the first vacated knot. Its
    /// error ends the step with it (as a model error); a non-finite control
    /// is an error naming `fill`.
    Policy(FillPolicy),
}

/// A [`Fill::Policy`]: `f(x, t, u)` writes the control `u`.
pub type FillPolicy =
    std::sync::Arc<dyn Fn(&[f64], usize, &mut [f64]) -> ModelResult<()> + Send + Sync>;

impl std::fmt::Debug for Fill {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::RepeatLast => f.write_str("RepeatLast"),
            Self::Zero => f.write_str("Zero"),
            Self::Constant(u) => f.debug_tuple("Constant").field(u).finish(),
            Self::Policy(_) => f.write_str("Policy(..)"),
        }
    }
}

/// How an [`Mpc`] re-solves.
///
/// ```
/// use ilqr_core::mpc::MpcOptions;
/// let o = MpcOptions::default();
/// assert_eq!((o.solver.max_iter, o.resolve_every, o.max_time), (1, 1, None));
/// assert_eq!(o.solver.second_order_below, 0.0); // Gauss–Newton warm steps
/// assert!(o.warm.gains && o.warm.regularization);
/// ```
#[derive(Debug, Clone)]
pub struct MpcOptions {
    /// Options of every re-solve after the first; `max_iter` is the cap on
    /// iterations per step (default: [`Options::default`] with
    /// `max_iter = 1` and `second_order_below = 0`: Gauss–Newton steps.
    /// Near convergence ILQR's default switch to the dynamics' second-order
    /// terms made a warm step 3–10× slower — on the kicked muscle-arm reach
    /// 1.2–1.5 ms instead of 0.15 ms for the step that converges — for the
    /// same closed-loop cost).
    pub solver: Options,
    /// Options of the first solve, from scratch (default
    /// [`Options::default`]: to convergence). Use the same method as
    /// `solver` so that the warm start keeps its regularisation.
    pub initial: Options,
    /// The controls (`N · m`) the first solve starts from; zeros if `None`.
    pub initial_controls: Option<Vec<f64>>,
    /// A cap on wall-clock seconds per re-solve: the solve stops after the
    /// iteration that passes it (status [`Status::Stopped`]). `None`: only
    /// the iteration cap.
    pub max_time: Option<f64>,
    /// The window (default [`Horizon::Shrinking`]).
    pub horizon: Horizon,
    /// Re-solve every this many steps (≥ 1, default 1); in between the
    /// plan's feedback law gives the control.
    pub resolve_every: usize,
    /// What a re-solve keeps of the previous one (default: gains and μ).
    pub warm: WarmStart,
    /// The controls of the shifted plan's tail (default repeat the last).
    pub fill: Fill,
}

impl Default for MpcOptions {
    fn default() -> Self {
        Self {
            solver: Options {
                max_iter: 1,
                second_order_below: 0.0,
                ..Options::default()
            },
            initial: Options::default(),
            initial_controls: None,
            max_time: None,
            horizon: Horizon::Shrinking,
            resolve_every: 1,
            warm: WarmStart {
                gains: true,
                regularization: true,
            },
            fill: Fill::RepeatLast,
        }
    }
}

impl MpcOptions {
    /// Checks the options against a problem of `n` states, `m` controls
    /// and `horizon` steps.
    fn validate(&self, m: usize, horizon: usize) -> Result<(), Error> {
        self.solver.validate()?;
        self.initial.validate()?;
        if let Some(u) = &self.initial_controls {
            check_len("initial_controls", u, horizon.saturating_mul(m))?;
            check_finite("initial_controls", u)?;
        }
        if let Some(t) = self.max_time {
            if t.is_nan() || t <= 0.0 {
                return Err(Error::Invalid {
                    what: "max_time",
                    reason: format!("must be positive (seconds) or None, got {t}"),
                });
            }
        }
        if self.resolve_every == 0 {
            return Err(Error::Invalid {
                what: "resolve_every",
                reason: "must be at least 1, got 0".into(),
            });
        }
        if let Fill::Constant(u) = &self.fill {
            check_len("fill", u, m)?;
            check_finite("fill", u)?;
        }
        Ok(())
    }
}

/// What the last [`Mpc::step`] did.
///
/// ```
/// use ilqr_core::mpc::StepInfo;
/// let info = StepInfo::default();
/// assert!(!info.resolved && info.iterations == 0 && info.cost.is_nan());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// The plant's step `t`.
    pub t: usize,
    /// Whether the step re-solved (else the feedback law gave the control).
    pub resolved: bool,
    /// Iterations of the re-solve (0 without one).
    pub iterations: usize,
    /// The plan's cost over its window (NaN before the first step).
    pub cost: f64,
    /// The re-solve's status ([`Status::MaxIterations`] is the normal end
    /// of a one-iteration step).
    pub status: Status,
    /// Wall-clock seconds of the whole step.
    pub time: f64,
    /// Whether the step solved from scratch: the first step, the first
    /// after a [reset](Mpc::reset) or a forgotten plan, or a step whose
    /// warm start's plan was not finite (see [a bad
    /// measurement](self#a-bad-measurement)).
    pub cold_start: bool,
}

impl Default for StepInfo {
    fn default() -> Self {
        Self {
            t: 0,
            resolved: false,
            iterations: 0,
            cost: f64::NAN,
            status: Status::Stopped,
            time: 0.0,
            cold_start: false,
        }
    }
}

/// An [`Mpc`]'s current plan over its window of `H` steps from step `t`.
///
/// ```
/// use ilqr_core::mpc::{Mpc, MpcOptions};
/// use ilqr_core::{LinearDynamics, Problem, QuadraticCost};
/// let sys = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1)?;
/// let cost = QuadraticCost::diagonal(&[1.0], &[1.0], &[1.0], &[0.0], 1.0)?;
/// let mut mpc = Mpc::new(Problem::new(sys, cost, vec![1.0], 10)?, MpcOptions::default())?;
/// assert!(mpc.plan().is_none());
/// mpc.step(&[1.0], 0)?;
/// mpc.step(&[0.5], 3)?;
/// let plan = mpc.plan().unwrap();
/// assert_eq!((plan.t, plan.horizon, plan.states.len()), (3, 7, 8)); // shrinking: 10 − 3
/// assert_eq!(plan.states[0], 0.5);
/// # Ok::<(), ilqr_core::Error>(())
/// ```
#[derive(Debug, Clone, Copy)]
pub struct Plan<'a> {
    /// The plant's step of the plan's first knot.
    pub t: usize,
    /// The window's length H.
    pub horizon: usize,
    /// States `x̄[0..=H]`, `(H + 1) · n` values.
    pub states: &'a [f64],
    /// Controls `ū[0..H]`, `H · m` values.
    pub controls: &'a [f64],
    /// Feedback gains `K[0..H]`, `H · m · n` values (`K[k]` row-major m × n).
    pub gains: &'a [f64],
}

/// A receding-horizon controller: see the [module docs](self).
///
/// ```
/// use ilqr_core::mpc::{Mpc, MpcOptions};
/// use ilqr_core::{solve, LinearDynamics, Options, Problem, QuadraticCost};
/// // a double integrator brought to x = (1, 0) in 30 steps
/// let sys = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1)?;
/// let cost = QuadraticCost::diagonal(&[0.0; 2], &[0.1], &[10.0; 2], &[1.0, 0.0], 0.1)?;
/// let problem = Problem::new(sys, cost, vec![0.0; 2], 30)?;
/// let optimum = solve(&problem, None, &Options::default())?;
/// let mut mpc = Mpc::new(problem.clone(), MpcOptions::default())?;
/// let mut x = problem.x0.clone();
/// for t in 0..30 {
///     let u = mpc.step(&x, t)?.to_vec();
///     assert!((u[0] - optimum.u(t)[0]).abs() < 1e-9); // the open-loop optimum
///     x = vec![x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]];
/// }
/// assert!(mpc.step(&[f64::NAN, 0.0], 5).is_err()); // named: x
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub struct Mpc<D, C> {
    solver: Solver<D, C>,
    options: MpcOptions,
    /// The problem's horizon N (the solver's changes with a shrinking window).
    horizon: usize,
    /// The log every re-solve reuses.
    log: Log,
    /// The step at which the current plan starts; `None` before the first
    /// solve (and after [`Mpc::reset`]).
    planned_at: Option<usize>,
    /// The control returned, the tail's fill, and the control returned if
    /// no plan from the measured state is finite (m each).
    u: Vec<f64>,
    fill: Vec<f64>,
    fallback: Vec<f64>,
    last: StepInfo,
}

impl<D, C> std::fmt::Debug for Mpc<D, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mpc")
            .field("solver", &self.solver)
            .field("options", &self.options)
            .field("planned_at", &self.planned_at)
            .field("last", &self.last)
            .finish_non_exhaustive()
    }
}

/// Stops a solve once it has run `limit` seconds.
struct Deadline {
    start: Instant,
    limit: Option<f64>,
}

impl Observer for Deadline {
    fn observe(&mut self, _: &IterationRecord) -> ObserverAction {
        match self.limit {
            Some(limit) if self.start.elapsed().as_secs_f64() >= limit => ObserverAction::Stop,
            _ => ObserverAction::Continue,
        }
    }
}

impl<D: Dynamics, C: Cost> Mpc<D, C> {
    /// A controller for `problem` (taken, or borrowed from `&problem`),
    /// after checking it and `options`.
    pub fn new(problem: impl Into<Problem<D, C>>, options: MpcOptions) -> Result<Self, Error> {
        let solver = Solver::new(problem)?;
        let (m, horizon) = (solver.problem().control_dim(), solver.problem().horizon);
        options.validate(m, horizon)?;
        let most = options.solver.max_iter.max(options.initial.max_iter);
        let log = Log::new(
            &Options {
                max_iter: most,
                ..Options::default()
            },
            f64::NAN,
        );
        Ok(Self {
            solver,
            options,
            horizon,
            log,
            planned_at: None,
            u: vec![0.0; m],
            fill: vec![0.0; m],
            fallback: vec![0.0; m],
            last: StepInfo::default(),
        })
    }

    /// The problem (its horizon is the current window's).
    pub fn problem(&self) -> &Problem<D, C> {
        self.solver.problem()
    }

    /// The options.
    pub fn options(&self) -> &MpcOptions {
        &self.options
    }

    /// What the last step did.
    pub fn last_step(&self) -> &StepInfo {
        &self.last
    }

    /// The current plan; `None` before the first step.
    pub fn plan(&self) -> Option<Plan<'_>> {
        let (states, controls, gains, _) = self.solver.trajectory();
        self.planned_at.map(|t| Plan {
            t,
            horizon: self.solver.problem().horizon,
            states,
            controls,
            gains,
        })
    }

    /// Forgets the plan: the next step solves from scratch again, as the
    /// first did (the memory is kept).
    pub fn reset(&mut self) {
        self.planned_at = None;
        self.last = StepInfo::default();
    }

    /// The control to apply at the plant's step `t` in the measured state
    /// `x` (n values, finite): see the [module docs](self). `t` must not
    /// decrease between steps (a smaller `t` needs [`Mpc::reset`]), and
    /// with [`Horizon::Shrinking`] must be below the problem's horizon.
    ///
    /// The control is always finite and within the bounds: a finite `x`
    /// from which no plan is finite is no error (see [a bad
    /// measurement](self#a-bad-measurement)).
    ///
    /// Errors: `x` of the wrong length or not finite, `t` out of range, an
    /// error or non-finite control of a [`Fill::Policy`] (the controller
    /// stays as it was); a model error of the re-solve,
    /// returned as the solver returns it (the controller is then
    /// [reset](Mpc::reset): the next step solves from scratch).
    pub fn step(&mut self, x: &[f64], t: usize) -> Result<&[f64], Error> {
        let start = Instant::now();
        check_len("x", x, self.solver.problem().state_dim())?;
        check_finite("x", x)?;
        if t.checked_add(self.horizon).is_none() {
            // the models are called at steps up to t + N
            return Err(Error::Invalid {
                what: "t",
                reason: format!(
                    "is too large for a window of {} steps, got {t}",
                    self.horizon
                ),
            });
        }
        if self.options.horizon == Horizon::Shrinking && t >= self.horizon {
            return Err(Error::Invalid {
                what: "t",
                reason: format!(
                    "must be below the horizon N = {} of a shrinking window, got {t}",
                    self.horizon
                ),
            });
        }
        if let Some(at) = self.planned_at {
            if t < at {
                return Err(Error::Invalid {
                    what: "t",
                    reason: format!(
                        "must not decrease: the plan starts at step {at}, got {t} (reset() to start over)"
                    ),
                });
            }
        }
        let elapsed = self.planned_at.map(|at| t - at);
        let window = match self.options.horizon {
            Horizon::Shrinking => self.horizon - t,
            Horizon::Receding => self.horizon,
        };
        let info = match elapsed {
            Some(s) if s % self.options.resolve_every != 0 && s < self.solver.problem().horizon => {
                self.feedback(x, s);
                StepInfo {
                    t,
                    resolved: false,
                    iterations: 0,
                    cost: self.last.cost,
                    status: self.last.status,
                    time: 0.0,
                    cold_start: false,
                }
            }
            Some(s) => {
                self.fill_controls(t + self.solver.problem().horizon - s)?;
                let fill = std::mem::take(&mut self.fill);
                self.solver.shift(s, &fill);
                self.fill = fill;
                // the last plan's control at this step
                let (_, us, _, _) = self.solver.trajectory();
                self.fallback.copy_from_slice(&us[..self.u.len()]);
                self.resolve(x, t, window, false)
                    .inspect_err(|_| self.reset())?
            }
            None => {
                // the derivative defaults' buffers, at their largest, on
                // this thread: later steps then never grow them
                let p = self.solver.problem();
                let channels = p.noise.as_ref().map_or(0, |w| w.channels());
                let len = crate::scratch::bound(p.state_dim(), p.control_dim(), channels);
                crate::scratch::reserve(4, len);
                // the initial control at this step
                let m = self.u.len();
                match initial_controls(self.options.initial_controls.as_deref(), m, t, 1) {
                    Some(u) => self.fallback.copy_from_slice(u),
                    None => self.fallback.fill(0.0),
                }
                self.resolve(x, t, window, true)
                    .inspect_err(|_| self.reset())?
            }
        };
        self.last = StepInfo {
            time: start.elapsed().as_secs_f64(),
            ..info
        };
        Ok(&self.u)
    }

    /// Re-solves over `window` steps from `t` in state `x` — the `first`
    /// solve from the initial controls, a later one from the shifted plan in
    /// the workspace, and from the initial controls again if that plan is
    /// not finite. With a finite plan, it starts at `t` and `self.u` is its
    /// first control; else the plan is forgotten and `self.u` is
    /// `self.fallback` clamped into the bounds.
    fn resolve(
        &mut self,
        x: &[f64],
        t: usize,
        window: usize,
        first: bool,
    ) -> Result<StepInfo, Error> {
        let m = self.u.len();
        // validated above: a window of at least one step, a finite x
        self.solver.set_window(t, window)?;
        self.solver.set_initial_state(x)?;
        let mut outcome = if first {
            self.solve_from_scratch(t, window, None)?
        } else {
            let mut deadline = Deadline {
                start: Instant::now(),
                limit: self.options.max_time,
            };
            let init = Init::InPlace(self.options.warm);
            self.solver
                .iterate(init, &self.options.solver, &mut deadline, &mut self.log)?
        };
        let mut cold_start = first;
        if !first && !self.plan_is_finite(outcome.end.cost) {
            // the rollout from x overflowed: a cold start, as the first
            // step's (the shifted plan is gone, but its first control is
            // in self.fallback)
            outcome = self.solve_from_scratch(t, window, self.options.max_time)?;
            cold_start = true;
        }
        if self.plan_is_finite(outcome.end.cost) {
            self.planned_at = Some(t);
            let (_, us, _, _) = self.solver.trajectory();
            self.u.copy_from_slice(&us[..m]);
        } else {
            // no finite plan from x: the next step solves from scratch
            self.planned_at = None;
            self.u.copy_from_slice(&self.fallback);
            if let Some(b) = &self.solver.problem().bounds {
                b.clamp(&mut self.u);
            }
        }
        Ok(StepInfo {
            t,
            resolved: true,
            iterations: outcome.iterations,
            cost: outcome.end.cost,
            status: outcome.end.status,
            time: 0.0,
            cold_start,
        })
    }

    /// A solve from the initial controls (zeros where they do not reach)
    /// with [`MpcOptions::initial`], stopped after `limit` seconds.
    fn solve_from_scratch(
        &mut self,
        t: usize,
        window: usize,
        limit: Option<f64>,
    ) -> Result<crate::solver::Outcome, Error> {
        let mut deadline = Deadline {
            start: Instant::now(),
            limit,
        };
        let Self {
            solver,
            options,
            log,
            u,
            ..
        } = self;
        let init = initial_controls(options.initial_controls.as_deref(), u.len(), t, window);
        solver.iterate(Init::Controls(init), &options.initial, &mut deadline, log)
    }

    /// Whether the plan in the workspace whose solve ended at `cost` is
    /// finite: its rollout (cost not +∞ or NaN: a rollout that overflows
    /// stops there, with the rest of the plan stale), states, controls and
    /// gains.
    fn plan_is_finite(&self, cost: f64) -> bool {
        let (xs, us, gains, _) = self.solver.trajectory();
        !(cost.is_nan() || cost == f64::INFINITY)
            && [xs, us, gains]
                .iter()
                .all(|v| v.iter().all(|x| x.is_finite()))
    }

    /// `self.u = clamp(ū[s] + K[s] (x − x̄[s]))` from the current plan.
    fn feedback(&mut self, x: &[f64], s: usize) {
        let (xs, us, gains, _) = self.solver.trajectory();
        let (n, m) = (x.len(), self.u.len());
        let x_bar = &xs[s * n..(s + 1) * n];
        let gain = &gains[s * m * n..(s + 1) * m * n];
        for (i, ui) in self.u.iter_mut().enumerate() {
            *ui = us[s * m + i]
                + gain[i * n..(i + 1) * n]
                    .iter()
                    .zip(x.iter().zip(x_bar))
                    .map(|(k, (xj, xbj))| k * (xj - xbj))
                    .sum::<f64>();
        }
        if self.u.iter().any(|v| !v.is_finite()) {
            // K (x − x̄) overflowed (a finite but huge x): the plan's ū
            self.u.copy_from_slice(&us[s * m..(s + 1) * m]);
        }
        if let Some(b) = &self.solver.problem().bounds {
            b.clamp(&mut self.u);
        }
    }

    /// The tail's controls of a shift whose first vacated knot is the
    /// absolute step `t_tail`, into `self.fill` (the plan is not touched).
    fn fill_controls(&mut self, t_tail: usize) -> Result<(), Error> {
        let (xs, us, _, _) = self.solver.trajectory();
        let m = self.fill.len();
        match &self.options.fill {
            Fill::RepeatLast => self.fill.copy_from_slice(&us[us.len() - m..]),
            Fill::Zero => self.fill.fill(0.0),
            Fill::Constant(u) => self.fill.copy_from_slice(u),
            Fill::Policy(f) => {
                let n = xs.len() / (us.len() / m + 1);
                f(&xs[xs.len() - n..], t_tail, &mut self.fill)?;
                check_finite("fill", &self.fill)?;
            }
        }
        Ok(())
    }
}

/// The initial controls `u` (m each) of `window` steps from step `t`, if
/// they reach that far (a shrinking window after a reset starts later:
/// their tail; none left past N).
fn initial_controls(u: Option<&[f64]>, m: usize, t: usize, window: usize) -> Option<&[f64]> {
    u?.get(t.checked_mul(m)?..)?.get(..window.checked_mul(m)?)
}

impl<D: Dynamics, C: Cost> Policy for Mpc<D, C> {
    /// [`Mpc::step`]'s control.
    fn control(&mut self, x: &[f64], k: usize, u: &mut [f64]) -> Result<(), Error> {
        u.copy_from_slice(self.step(x, k)?);
        Ok(())
    }
    /// [`Mpc::reset`].
    fn reset(&mut self) {
        Mpc::reset(self);
    }
}
