//! The entry points: [`solve`], and [`Solver`] for repeated solves of one
//! problem with one workspace — restarts, warm starts from a previous
//! solution, receding horizon.

use std::time::Instant;

use crate::counted::Counted;
use crate::driver::{run, Boxed, Context, End, Log, Warm};
use crate::error::{check_finite, check_len, Error};
use crate::methods::build;
use crate::options::{Method, Options};
use crate::problem::bounds::clamp_controls;
use crate::problem::{Cost, Dynamics, Problem};
use crate::solution::{IterationRecord, NonFiniteAt, Observer, ObserverAction, Solution, Status};
use crate::stages::backward_pass::feedback_gains;
use crate::stages::forward_pass::{first_non_finite, forward_pass, rollout};
use crate::workspace::{Dims, Workspace};

/// Solves `problem` from the initial controls `u_init` (`N · m`, flat; zeros
/// if `None`; clamped into the bounds) with `options`.
///
/// ```
/// use ilqr_core::{solve, ContinuousDynamics, Euler, ModelResult, Options, Problem, QuadraticCost};
///
/// /// The paper's inverted pendulum (eq. 33–34), θ measured from upright.
/// struct Pendulum;
/// impl ContinuousDynamics for Pendulum {
///     fn state_dim(&self) -> usize { 2 }
///     fn control_dim(&self) -> usize { 1 }
///     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
///         xd[0] = x[1];
///         xd[1] = 9.8 * x[0].sin() - 0.01 * x[1] + u[0];
///         Ok(())
///     }
/// }
/// let dt = 0.01;
/// let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1e-5], &[1.0, 1.0], &[0.0, 0.0], dt).unwrap();
/// let problem = Problem::new(Euler::new(Pendulum, dt).unwrap(), cost,
///                            vec![std::f64::consts::PI, 0.0], 200).unwrap();
/// let sol = solve(&problem, None, &Options::default()).unwrap();
/// assert!(sol.status.is_converged());
/// assert!(sol.final_state()[0].abs() < 1e-2);
/// ```
pub fn solve<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    u_init: Option<&[f64]>,
    options: &Options,
) -> Result<Solution, Error> {
    Solver::new(problem)?.solve(u_init, options)
}

/// What a warm start ([`Solver::solve_from`]) keeps of the solver's
/// previous solve.
///
/// ```
/// use ilqr_core::WarmStart;
/// let keep_all = WarmStart { gains: true, regularization: true };
/// assert_eq!(WarmStart::default(), WarmStart { gains: false, regularization: false });
/// # let _ = keep_all;
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WarmStart {
    /// Start from the closed-loop rollout `u = ū + K (x − x̄)` with the
    /// feedback gains `K` (and feedforward, which warm-starts the box QP) of
    /// the previous solve, instead of the open-loop rollout of `ū`.
    pub gains: bool,
    /// Start the regularisation μ where the previous solve of the same
    /// method ended, instead of at `mu_init`.
    pub regularization: bool,
}

/// A solver that owns its problem and a workspace sized for it, so that
/// repeated solves — benchmarks, restarts, warm starts, receding horizon —
/// allocate only their results.
///
/// Build it from a problem (taking it) or from `&problem` (borrowing its
/// dynamics and cost). Its initial state can be changed between solves
/// ([`Solver::set_initial_state`]), and a solve can start from a previous
/// solution ([`Solver::solve_from`]).
///
/// ```
/// use ilqr_core::{ContinuousDynamics, Euler, ModelResult, ObserverAction, Options, Problem,
///                 QuadraticCost, Solver, IterationRecord};
/// struct DoubleIntegrator;
/// impl ContinuousDynamics for DoubleIntegrator {
///     fn state_dim(&self) -> usize { 2 }
///     fn control_dim(&self) -> usize { 1 }
///     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
///         xd[0] = x[1];
///         xd[1] = u[0];
///         Ok(())
///     }
/// }
/// let cost = QuadraticCost::diagonal(&[0.0; 2], &[0.1], &[1.0; 2], &[1.0, 0.0], 0.1).unwrap();
/// let problem = Problem::new(Euler::new(DoubleIntegrator, 0.1).unwrap(), cost, vec![0.0; 2], 30).unwrap();
/// let mut solver = Solver::new(&problem).unwrap();
/// let mut seen = 0;
/// let sol = solver
///     .solve_with_observer(None, &Options::default(), &mut |_: &IterationRecord| {
///         seen += 1;
///         ObserverAction::Continue
///     })
///     .unwrap();
/// assert_eq!(seen, sol.iterations);
/// assert_eq!(sol.iterations, 1); // linear-quadratic: one iteration
/// ```
pub struct Solver<D, C> {
    problem: Problem<D, C>,
    ws: Workspace,
    /// Each method's state, made on its first solve.
    methods: Vec<(Method, Boxed<D, C>)>,
    /// The gradient reference of the last solve, which a warm start keeps.
    gradient_reference: Option<f64>,
    /// The absolute step of the problem's step 0 (see [`Solver::set_window`]).
    time: usize,
    /// The largest horizon the workspace has been sized for.
    capacity: usize,
}

/// What a solve ends with besides the iterate it leaves in the workspace.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Outcome {
    pub end: End,
    /// Where a [`Status::NonFinite`] came from, if found again.
    pub non_finite: Option<NonFiniteAt>,
    pub iterations: usize,
    pub evaluations: crate::solution::Evaluations,
}

impl<D, C> std::fmt::Debug for Solver<D, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let d = self.ws.dims;
        f.debug_struct("Solver")
            .field("n", &d.n)
            .field("m", &d.m)
            .field("horizon", &d.horizon)
            .field("x0", &self.problem.x0)
            .finish_non_exhaustive()
    }
}

struct NoObserver;
impl Observer for NoObserver {
    fn observe(&mut self, _: &IterationRecord) -> ObserverAction {
        ObserverAction::Continue
    }
}

/// Where a solve starts.
pub(crate) enum Init<'a> {
    /// Controls (zeros if `None`), rolled out open loop.
    Controls(Option<&'a [f64]>),
    /// A previous trajectory, and what to keep.
    Warm(&'a [f64], &'a [f64], WarmStart),
    /// The trajectory (and gains) already in the workspace, for example
    /// the last solution shifted by [`Solver::shift`].
    InPlace(WarmStart),
    /// A guess of the states (and the controls, zeros if `None`), tracked
    /// from `x0` by the feedback of the guess's own linearisation.
    Guess(&'a [f64], Option<&'a [f64]>),
}

impl<D: Dynamics, C: Cost> Solver<D, C> {
    /// Validates `problem` and sizes the workspace.
    pub fn new(problem: impl Into<Problem<D, C>>) -> Result<Self, Error> {
        let problem = problem.into();
        problem.validate()?;
        let ws = Workspace::new(
            problem.state_dim(),
            problem.control_dim(),
            problem.horizon,
            problem.bounds.as_ref(),
            problem.noise.as_ref().map_or(0, |w| w.channels()),
        )?;
        let capacity = problem.horizon;
        Ok(Self {
            problem,
            ws,
            methods: Vec::new(),
            gradient_reference: None,
            time: 0,
            capacity,
        })
    }

    /// Makes the next solves cover the steps `time .. time + horizon` of
    /// the problem's time (the models are called at `time + k` for step
    /// `k`), with the horizon set to `horizon` (≥ 1): a receding-horizon
    /// controller's window. Within the largest horizon so far nothing is
    /// allocated; a method whose own buffers depend on the horizon
    /// (`Algorithm::sized_for_horizon`: not ILQR, DDP or iLQG) is rebuilt on
    /// its next solve after a change.
    pub(crate) fn set_window(&mut self, time: usize, horizon: usize) -> Result<(), Error> {
        if horizon == 0 {
            return Err(Error::ZeroHorizon);
        }
        if horizon != self.ws.dims.horizon {
            if horizon > self.capacity {
                let Dims { n, m, .. } = self.ws.dims;
                let p = self.ws.noise.p;
                crate::memory::check(Workspace::floats(n, m, horizon, p), horizon, n, m)?;
                self.capacity = horizon;
            }
            self.ws.set_horizon(horizon);
            self.problem.horizon = horizon;
            self.methods
                .retain(|(_, method)| !method.sized_for_horizon());
        }
        self.time = time;
        Ok(())
    }

    /// Shifts the trajectory, gains and feedforward of the last solve
    /// `steps` knots earlier, in place, for a warm start `steps` steps
    /// later: knot `k` takes knot `k + steps`; the vacated tail repeats the
    /// last state, takes the controls `fill` (m values) and the last gain
    /// (feedforward 0). `steps` may exceed the horizon.
    pub(crate) fn shift(&mut self, steps: usize, fill: &[f64]) {
        let ws = &mut self.ws;
        let Dims {
            n,
            m,
            horizon: big_n,
        } = ws.dims;
        let s = steps.min(big_n);
        if s == 0 {
            return;
        }
        let (xs, us) = (&mut ws.traj.xs, &mut ws.traj.us);
        let (gains, ff) = (&mut ws.policy.gains, &mut ws.policy.feedforward);
        xs.copy_within(s * n.., 0);
        for k in big_n + 1 - s..=big_n {
            xs.copy_within((big_n - s) * n..(big_n - s + 1) * n, k * n);
        }
        let (kept, mn) = (big_n - s, m * n);
        us.copy_within(s * m.., 0);
        ff.copy_within(s * m.., 0);
        gains.copy_within(s * mn.., 0);
        for k in kept..big_n {
            us[k * m..(k + 1) * m].copy_from_slice(fill);
            ff[k * m..(k + 1) * m].fill(0.0);
            if k > 0 {
                gains.copy_within((k - 1) * mn..k * mn, k * mn);
            }
        }
    }

    /// The states `(N + 1) · n`, controls `N · m`, gains `N · m · n` and
    /// feedforward `N · m` the last solve left (its returned iterate).
    pub(crate) fn trajectory(&self) -> (&[f64], &[f64], &[f64], &[f64]) {
        let ws = &self.ws;
        (
            &ws.traj.xs,
            &ws.traj.us,
            &ws.policy.gains,
            &ws.policy.feedforward,
        )
    }

    /// The problem.
    pub fn problem(&self) -> &Problem<D, C> {
        &self.problem
    }

    /// Sets the initial state `x[0]` of the next solves (length n, finite).
    ///
    /// ```
    /// use ilqr_core::{LinearDynamics, Options, Problem, QuadraticCost, Solver};
    /// let sys = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1).unwrap();
    /// let cost = QuadraticCost::diagonal(&[0.0], &[1.0], &[1.0], &[0.0], 1.0).unwrap();
    /// let mut solver = Solver::new(Problem::new(sys, cost, vec![1.0], 5).unwrap()).unwrap();
    /// solver.set_initial_state(&[2.0]).unwrap();
    /// assert_eq!(solver.problem().x0, [2.0]);
    /// let sol = solver.solve(None, &Options::default()).unwrap();
    /// assert_eq!(sol.x(0), [2.0]);
    /// assert!(solver.set_initial_state(&[f64::NAN]).is_err());
    /// ```
    pub fn set_initial_state(&mut self, x0: &[f64]) -> Result<(), Error> {
        check_len("x0", x0, self.ws.dims.n)?;
        check_finite("x0", x0)?;
        self.problem.x0.copy_from_slice(x0);
        Ok(())
    }

    /// Solves from `u_init` (zeros if `None`).
    pub fn solve(&mut self, u_init: Option<&[f64]>, options: &Options) -> Result<Solution, Error> {
        self.run(Init::Controls(u_init), options, &mut NoObserver)
    }

    /// Solves from `u_init`, calling `observer` after every iteration.
    pub fn solve_with_observer(
        &mut self,
        u_init: Option<&[f64]>,
        options: &Options,
        observer: &mut dyn Observer,
    ) -> Result<Solution, Error> {
        self.run(Init::Controls(u_init), options, observer)
    }

    /// Solves from a previous trajectory: states `xs` (`(N + 1) · n`) and
    /// controls `us` (`N · m`), for example a previous [`Solution`] shifted
    /// by one step. The first nominal is the rollout from the solver's
    /// initial state of `u = ū + K (x − x̄)` (clamped into the bounds), with
    /// `K` the gains of the previous solve if `warm.gains`, else `K = 0`
    /// (the open-loop rollout of `us`; `xs` is then not used). With
    /// `warm.regularization` the previous solve's μ is kept.
    ///
    /// ```
    /// use ilqr_core::{LinearDynamics, Options, Problem, QuadraticCost, Solver, WarmStart};
    /// let sys = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1).unwrap();
    /// let cost = QuadraticCost::diagonal(&[1.0; 2], &[0.1], &[1.0; 2], &[1.0, 0.0], 0.1).unwrap();
    /// let mut solver = Solver::new(Problem::new(sys, cost, vec![0.0; 2], 20).unwrap()).unwrap();
    /// let first = solver.solve(None, &Options::default()).unwrap();
    /// // from the optimum, with its gains: nothing left to do
    /// let warm = WarmStart { gains: true, regularization: true };
    /// let again = solver.solve_from(&first.states, &first.controls, warm, &Options::default()).unwrap();
    /// assert!(again.iterations <= 1);
    /// assert!((again.cost - first.cost).abs() <= 1e-12 * first.cost);
    /// ```
    pub fn solve_from(
        &mut self,
        xs: &[f64],
        us: &[f64],
        warm: WarmStart,
        options: &Options,
    ) -> Result<Solution, Error> {
        self.run(Init::Warm(xs, us, warm), options, &mut NoObserver)
    }

    /// Solves from a guess of the movement: states `x_init`
    /// (`(N + 1) · n`, for example a recorded movement) and controls
    /// `u_init` (`N · m`, zeros if `None`). The first nominal is the guess
    /// tracked from the problem's `x0` by the feedback gains `K` of its own
    /// linearisation (one Gauss–Newton backward pass along the guess,
    /// regularised as the options say): `u = u_init + K (x − x_init)`,
    /// clamped into the bounds — a feasible trajectory near the guess even
    /// where the open-loop rollout of `u_init` runs away (an unstable
    /// system). If that rollout is not finite, the open-loop one is used.
    /// `x_init[0]` need not equal `x0`. The solve is then a fresh one from
    /// that nominal, watched by `observer`.
    ///
    /// ```
    /// use ilqr_core::{LinearDynamics, ObserverAction, Options, Problem, QuadraticCost, Solver};
    /// // an unstable system (x' = 1.5 x + u), driven to 0 from 1
    /// let sys = LinearDynamics::new(vec![1.5], vec![1.0], 1, 1).unwrap();
    /// let cost = QuadraticCost::diagonal(&[1.0], &[0.1], &[1.0], &[0.0], 1.0).unwrap();
    /// let mut solver = Solver::new(Problem::new(sys, cost, vec![1.0], 40).unwrap()).unwrap();
    /// // the guess: decay to 0; zero controls would run away to 1.5^40
    /// let guess: Vec<f64> = (0..=40).map(|k| 0.5f64.powi(k)).collect();
    /// let mut watch = |_: &_| ObserverAction::Continue;
    /// let sol = solver.solve_from_guess(&guess, None, &Options::default(), &mut watch).unwrap();
    /// assert!(sol.status.is_converged());
    /// assert!(sol.cost_history[0] < 10.0); // the tracked start, not 1.5^80
    /// ```
    pub fn solve_from_guess(
        &mut self,
        x_init: &[f64],
        u_init: Option<&[f64]>,
        options: &Options,
        observer: &mut dyn Observer,
    ) -> Result<Solution, Error> {
        self.run(Init::Guess(x_init, u_init), options, observer)
    }

    fn run(
        &mut self,
        init: Init<'_>,
        options: &Options,
        observer: &mut dyn Observer,
    ) -> Result<Solution, Error> {
        let start = Instant::now();
        let mut log = Log::new(options, f64::NAN);
        let outcome = self.iterate(init, options, observer, &mut log)?;
        let ws = &self.ws;
        let solution = Solution {
            method: options.method,
            n: ws.dims.n,
            m: ws.dims.m,
            horizon: ws.dims.horizon,
            states: ws.traj.xs.clone(),
            controls: ws.traj.us.clone(),
            gains: ws.policy.gains.clone(),
            feedforward: ws.policy.feedforward.clone(),
            cost: outcome.end.cost,
            expected_cost: outcome.end.expected_cost,
            expected_cost_estimate: outcome.end.expected_cost_estimate,
            cost_history: log.history,
            deterministic_cost_history: log.deterministic,
            iterations: outcome.iterations,
            status: outcome.end.status,
            non_finite: outcome.non_finite,
            gradient_norm: outcome.end.gradient_norm,
            trace: log.trace,
            evaluations: outcome.evaluations,
            time: start.elapsed().as_secs_f64(),
        };
        observer.finished(&solution);
        Ok(solution)
    }

    /// A solve from `init` that leaves its iterate in the workspace and its
    /// trace in `log` (cleared first; nothing is allocated while `log` has
    /// room for `options.max_iter` records).
    pub(crate) fn iterate(
        &mut self,
        init: Init<'_>,
        options: &Options,
        observer: &mut dyn Observer,
        log: &mut Log,
    ) -> Result<Outcome, Error> {
        options.validate()?;
        let p = Counted::at(&self.problem, self.time);
        let ws = &mut self.ws;
        // a warm start from given trajectories is one from the workspace
        // once they are copied in
        let init = match init {
            Init::Warm(xs, us, warm) => {
                check_len("xs", xs, ws.traj.xs.len())?;
                check_finite("xs", xs)?;
                check_len("us", us, ws.traj.us.len())?;
                check_finite("us", us)?;
                ws.traj.xs.copy_from_slice(xs);
                ws.traj.us.copy_from_slice(us);
                Init::InPlace(warm)
            }
            other => other,
        };
        let (cost, warm) = match init {
            Init::Controls(u_init) => {
                let traj = &mut ws.traj;
                match u_init {
                    Some(u) => {
                        self.problem.check_controls(u)?;
                        traj.us.copy_from_slice(u);
                    }
                    None => traj.us.fill(0.0),
                }
                clamp_controls(&ws.bounds.lower, &ws.bounds.upper, &mut traj.us);
                ws.policy.clear();
                (rollout(&p, &mut traj.us, &mut traj.xs)?, Warm::default())
            }
            Init::Guess(xs, u_init) => {
                check_len("x_init", xs, ws.traj.xs.len())?;
                check_finite("x_init", xs)?;
                let traj = &mut ws.traj;
                match u_init {
                    Some(u) => {
                        self.problem.check_controls(u)?;
                        traj.us.copy_from_slice(u);
                    }
                    None => traj.us.fill(0.0),
                }
                clamp_controls(&ws.bounds.lower, &ws.bounds.upper, &mut traj.us);
                traj.xs.copy_from_slice(xs);
                // the guess's own scale for its regularisation
                ws.lin.control_scale = f64::NAN;
                feedback_gains(&p, ws, options)?;
                let mut cost =
                    forward_pass(&p, &mut ws.traj, &ws.policy, &ws.bounds, &mut ws.dx, 0.0)?;
                if cost.is_finite() || cost == f64::NEG_INFINITY {
                    ws.traj.accept();
                } else {
                    cost = rollout(&p, &mut ws.traj.us, &mut ws.traj.xs)?;
                }
                ws.policy.clear();
                (cost, Warm::default())
            }
            Init::InPlace(warm) | Init::Warm(_, _, warm) => {
                if !warm.gains {
                    ws.policy.clear();
                }
                let cost = forward_pass(&p, &mut ws.traj, &ws.policy, &ws.bounds, &mut ws.dx, 0.0)?;
                ws.traj.accept();
                let carried = Warm {
                    regularization: warm.regularization,
                    gradient_reference: self.gradient_reference,
                };
                (cost, carried)
            }
        };
        log.reset(cost);
        let (end, iterations, reference) = if !cost.is_finite() {
            let status = if cost == f64::NEG_INFINITY {
                Status::Unbounded
            } else {
                Status::NonFinite
            };
            let end = End {
                status,
                cost,
                gradient_norm: f64::NAN,
                expected_cost: None,
                expected_cost_estimate: None,
            };
            (end, 0, None)
        } else {
            let at = match self.methods.iter().position(|(m, _)| *m == options.method) {
                Some(at) => at,
                None => {
                    self.methods
                        .push((options.method, build(options.method, ws)?));
                    self.methods.len() - 1
                }
            };
            let method = &mut *self.methods[at].1;
            let mut cx = Context::new(&p, ws, options);
            run(method, &mut cx, cost, warm, log, observer)?
        };
        self.gradient_reference = reference;
        let non_finite = if end.status == Status::NonFinite {
            locate_non_finite(&p, ws, cost.is_finite())?
        } else {
            None
        };
        Ok(Outcome {
            end,
            non_finite,
            iterations,
            evaluations: p.evaluations(),
        })
    }
}

/// Where a solve that ended [`Status::NonFinite`] met its non-finite value:
/// in the rollout of the returned iterate, else (if the loop `ran`) in its
/// derivatives, else in the rollout of the last trial. Evaluates the model
/// again along the returned iterate (counted), only on this path.
fn locate_non_finite<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    ws: &mut Workspace,
    ran: bool,
) -> Result<Option<NonFiniteAt>, Error> {
    let traj = &mut ws.traj;
    if let Some(at) = first_non_finite(p, &mut traj.us, &mut traj.xs_new)? {
        return Ok(Some(at));
    }
    if !ran {
        return Ok(None);
    }
    if let Some(at) = ws.lin.first_non_finite(ws.dims) {
        return Ok(Some(at));
    }
    Ok(first_non_finite(p, &mut traj.us_new, &mut traj.xs_new)?)
}
