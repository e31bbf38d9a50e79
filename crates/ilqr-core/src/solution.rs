//! What a solve returns: trajectories, gains, status, history and counts.

use crate::options::Method;

/// Why a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Status {
    /// Converged: an accepted step (or the one the backward pass predicts)
    /// changed the cost by at most `cost_tol` relative, at a point where the
    /// projected gradient is at most `cost_grad_tol` times its reference.
    ConvergedCost,
    /// Converged: the projected gradient is at most `grad_tol` times its
    /// reference (its value at the start), or exactly zero.
    ConvergedGradient,
    /// The iteration limit was reached.
    MaxIterations,
    /// No step reduced the cost even at the largest regularisation.
    NoDescent,
    /// `Q_uu` was not positive definite and the method has no regularisation
    /// to fix it (the paper's variant), or ODE's Newton matrix is singular.
    Diverged,
    /// A rollout, the cost or a derivative turned non-finite (NaN or ±∞)
    /// and could not be recovered; the best finite iterate found is returned.
    NonFinite,
    /// The observer asked to stop.
    Stopped,
    /// Not converged: the cost stopped changing (by at most `cost_tol`
    /// relative) while the projected gradient is still above `cost_grad_tol`
    /// times its reference — the method cannot make progress here, but this
    /// is not a verified minimum.
    Stalled,
    /// The cost decreases without bound (a trial reached −∞, or the cost
    /// fell below −1e150): the problem has no minimum.
    Unbounded,
    /// The wall-clock limit `max_time` was reached.
    TimeLimit,
    /// The projected gradient is exactly zero, but the cost's true Hessian
    /// in the free controls (DDP's second-order expansion) is not positive
    /// semi-definite: a saddle or a maximum (a pendulum at rest hanging
    /// down, a symmetric start), not a minimum.
    StationaryPoint,
    /// A constrained solve ([`constrained::solve`](crate::constrained::solve))
    /// ended with a constraint violated by more than `constraint_tol`: the
    /// constraints may not be satisfiable.
    Infeasible,
}

impl Status {
    /// Every status.
    pub const ALL: [Status; 12] = [
        Status::ConvergedCost,
        Status::ConvergedGradient,
        Status::MaxIterations,
        Status::NoDescent,
        Status::Diverged,
        Status::NonFinite,
        Status::Stopped,
        Status::Stalled,
        Status::Unbounded,
        Status::TimeLimit,
        Status::StationaryPoint,
        Status::Infeasible,
    ];

    /// A short name: `"converged_cost"`, `"converged_gradient"`,
    /// `"max_iterations"`, `"no_descent"`, `"diverged"`, `"non_finite"`,
    /// `"stopped"`, `"stalled"`, `"unbounded"`, `"time_limit"`,
    /// `"stationary_point"`, `"infeasible"` (the Python `status` field).
    ///
    /// ```
    /// use ilqr_core::Status;
    /// for s in Status::ALL {
    ///     assert_eq!(s.name().parse::<Status>().unwrap(), s);
    /// }
    /// ```
    pub fn name(self) -> &'static str {
        match self {
            Status::ConvergedCost => "converged_cost",
            Status::ConvergedGradient => "converged_gradient",
            Status::MaxIterations => "max_iterations",
            Status::NoDescent => "no_descent",
            Status::Diverged => "diverged",
            Status::NonFinite => "non_finite",
            Status::Stopped => "stopped",
            Status::Stalled => "stalled",
            Status::Unbounded => "unbounded",
            Status::TimeLimit => "time_limit",
            Status::StationaryPoint => "stationary_point",
            Status::Infeasible => "infeasible",
        }
    }

    /// Whether a convergence test was met.
    pub fn is_converged(self) -> bool {
        matches!(self, Status::ConvergedCost | Status::ConvergedGradient)
    }
    /// A one-line explanation.
    pub fn message(self) -> &'static str {
        match self {
            Status::ConvergedCost => "converged: relative cost change below cost_tol",
            Status::ConvergedGradient => "converged: projected gradient below grad_tol",
            Status::MaxIterations => "stopped: iteration limit reached",
            Status::NoDescent => "stopped: no descent step found at the largest regularisation",
            Status::Diverged => {
                "diverged: the paper's ILQR met a Q_uu not positive definite (it has no \
                 regularisation), or ODE's Newton matrix is singular"
            }
            Status::NonFinite => "stopped: the rollout, the cost or a derivative became non-finite",
            Status::Stopped => "stopped by the observer",
            Status::Stalled => {
                "stalled: the cost stopped changing but the projected gradient is not small"
            }
            Status::Unbounded => "diverged: the cost decreases without bound",
            Status::TimeLimit => "stopped: time limit max_time reached",
            Status::StationaryPoint => {
                "stopped at a stationary point that is not a minimum: the gradient is zero but the \
                 cost curves down along some controls (a saddle or a maximum); start from other \
                 controls"
            }
            Status::Infeasible => {
                "stopped: the constraints are violated by more than constraint_tol (they may be \
                 infeasible)"
            }
        }
    }
}

impl std::str::FromStr for Status {
    type Err = crate::Error;
    /// Parses a [`Status::name`].
    fn from_str(s: &str) -> Result<Self, crate::Error> {
        Status::ALL
            .into_iter()
            .find(|st| st.name() == s)
            .ok_or_else(|| crate::Error::Invalid {
                what: "status",
                reason: format!(
                    "unknown status {s:?}; expected one of {}",
                    crate::error::quoted_list(Status::ALL.iter().map(|st| st.name()))
                ),
            })
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.message())
    }
}

/// The function of the problem whose value was not finite (NaN, +∞, or a
/// point outside its domain) where a solve ended [`Status::NonFinite`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum NonFiniteSource {
    /// The dynamics' next state `f(x[k], u[k])`.
    Dynamics,
    /// The running cost `ℓ(x[k], u[k], k)`.
    RunningCost,
    /// The terminal cost `h(x[N])`.
    TerminalCost,
    /// The dynamics' Jacobians `A[k]`, `B[k]`.
    Jacobian,
    /// The running cost's derivatives (gradient or Hessian) at knot k.
    RunningCostDerivatives,
    /// The terminal cost's derivatives (gradient or Hessian).
    TerminalCostDerivatives,
}

/// Where a solve that ended [`Status::NonFinite`] met its first non-finite
/// value: which function and at which knot, found at the returned iterate
/// (its rollout, then its derivatives) or else at the rejected trial that
/// ended the solve.
///
/// ```
/// use ilqr_core::{NonFiniteAt, NonFiniteSource};
/// let at = NonFiniteAt { source: NonFiniteSource::Jacobian, knot: 12 };
/// assert_eq!(at.to_string(), "the dynamics' Jacobian at knot 12");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NonFiniteAt {
    /// The function.
    pub source: NonFiniteSource,
    /// The knot k (N for the terminal cost).
    pub knot: usize,
}

impl std::fmt::Display for NonFiniteAt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let k = self.knot;
        match self.source {
            NonFiniteSource::Dynamics => write!(f, "the dynamics at knot {k}"),
            NonFiniteSource::RunningCost => write!(f, "the running cost at knot {k}"),
            NonFiniteSource::TerminalCost => write!(f, "the terminal cost (knot {k})"),
            NonFiniteSource::Jacobian => write!(f, "the dynamics' Jacobian at knot {k}"),
            NonFiniteSource::RunningCostDerivatives => {
                write!(f, "the running cost's derivatives at knot {k}")
            }
            NonFiniteSource::TerminalCostDerivatives => {
                write!(f, "the terminal cost's derivatives (knot {k})")
            }
        }
    }
}

/// One row of the per-iteration trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationRecord {
    /// Iteration number, from 1.
    pub iteration: usize,
    /// The method's objective after the iteration (of the accepted
    /// trajectory): its cost, or iLQG's expected cost with noise (the entry
    /// of [`Solution::cost_history`]).
    pub cost: f64,
    /// Reduction the backward pass predicted for the step taken (or for a
    /// full step if none was accepted).
    pub expected_reduction: f64,
    /// Actual cost reduction (0 if the step was rejected).
    pub actual_reduction: f64,
    /// Regularisation μ used by the backward pass.
    pub regularization: f64,
    /// Line-search step α accepted (0 if rejected).
    pub step: f64,
    /// Whether the step was accepted.
    pub accepted: bool,
    /// Infinity norm of the projected gradient of the total cost with
    /// respect to the controls, at the iteration's nominal trajectory.
    pub gradient_norm: f64,
    /// Seconds spent evaluating derivatives along the trajectory.
    pub time_derivatives: f64,
    /// Seconds in the backward pass (including regularisation retries).
    pub time_backward: f64,
    /// Seconds in the forward pass and line search.
    pub time_forward: f64,
}

/// The value of one field of an [`IterationRecord`], as
/// [`IterationRecord::fields`] lists them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Field {
    /// A count (the iteration number).
    Count(usize),
    /// A real number.
    Real(f64),
    /// A yes/no.
    Flag(bool),
}

impl IterationRecord {
    /// The names of the fields, in the order of [`IterationRecord::fields`].
    pub const FIELD_NAMES: [&'static str; 11] = [
        "iteration",
        "cost",
        "expected_reduction",
        "actual_reduction",
        "regularization",
        "step",
        "accepted",
        "gradient_norm",
        "time_derivatives",
        "time_backward",
        "time_forward",
    ];

    /// Every field by name (the names of [`IterationRecord::FIELD_NAMES`]):
    /// what the bindings turn into a dict or a table.
    ///
    /// ```
    /// use ilqr_core::{Field, IterationRecord};
    /// let r = IterationRecord { iteration: 3, cost: 1.5, expected_reduction: 0.1,
    ///     actual_reduction: 0.1, regularization: 0.0, step: 1.0, accepted: true,
    ///     gradient_norm: 1e-3, time_derivatives: 0.0, time_backward: 0.0,
    ///     time_forward: 0.0 };
    /// let f = r.fields();
    /// assert_eq!(f[0], ("iteration", Field::Count(3)));
    /// assert_eq!(f[6], ("accepted", Field::Flag(true)));
    /// ```
    pub fn fields(&self) -> [(&'static str, Field); 11] {
        let n = Self::FIELD_NAMES;
        [
            (n[0], Field::Count(self.iteration)),
            (n[1], Field::Real(self.cost)),
            (n[2], Field::Real(self.expected_reduction)),
            (n[3], Field::Real(self.actual_reduction)),
            (n[4], Field::Real(self.regularization)),
            (n[5], Field::Real(self.step)),
            (n[6], Field::Flag(self.accepted)),
            (n[7], Field::Real(self.gradient_norm)),
            (n[8], Field::Real(self.time_derivatives)),
            (n[9], Field::Real(self.time_backward)),
            (n[10], Field::Real(self.time_forward)),
        ]
    }
}

/// Counts of model evaluations during a solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Evaluations {
    /// Calls of [`Dynamics::step`](crate::Dynamics::step).
    pub dynamics: usize,
    /// Calls of [`Dynamics::jacobians`](crate::Dynamics::jacobians).
    pub jacobians: usize,
    /// Calls of [`Dynamics::second_derivatives`](crate::Dynamics::second_derivatives).
    pub second_derivatives: usize,
    /// Calls of the running or terminal cost.
    pub cost: usize,
    /// Calls of the cost derivative methods.
    pub cost_derivatives: usize,
}

/// The result of a solve.
///
/// Trajectories are flat and row-major: `x[k]` is `states[k*n..(k+1)*n]`,
/// `u[k]` is `controls[k*m..(k+1)*m]`, `K[k]` (m × n, row-major) is
/// `gains[k*m*n..(k+1)*m*n]`, `k[k]` is `feedforward[k*m..(k+1)*m]`. The
/// locally optimal feedback law around the solution is
/// `u = u[k] + K[k] (x − x[k])`; `feedforward` is the last backward pass's
/// open-loop correction (≈ 0 at convergence).
#[derive(Debug, Clone)]
pub struct Solution {
    /// Method used.
    pub method: Method,
    /// State dimension n.
    pub n: usize,
    /// Control dimension m.
    pub m: usize,
    /// Horizon N.
    pub horizon: usize,
    /// `x[0..=N]`, `(N + 1) · n` values.
    pub states: Vec<f64>,
    /// `u[0..N]`, `N · m` values.
    pub controls: Vec<f64>,
    /// Feedback gains `K[0..N]`, `N · m · n` values.
    pub gains: Vec<f64>,
    /// Feedforward terms `k[0..N]`, `N · m` values.
    pub feedforward: Vec<f64>,
    /// Final total cost (of the returned trajectory, without noise).
    pub cost: f64,
    /// The expected cost of the noisy closed loop under the returned gains,
    /// for [`Method::Ilqg`]: the cost plus the linearised noise's share,
    /// `½ Σ_k Σᵢ cᵢᵀ S_{k+1} cᵢ`, with `S` the value Hessians of the
    /// unregularised Gauss–Newton backward pass at the returned nominal,
    /// whose gains are the returned ones — the expected cost of the
    /// linearised system under the returned policy, which does not depend on
    /// the regularisation. With [`Options::noise_samples`] > 0 it is
    /// instead the mean cost of that many fresh simulated trials of the
    /// returned policy. How it was computed, with its standard error if it
    /// has one: [`Solution::expected_cost_estimate`]. `None` for the
    /// deterministic methods.
    ///
    /// [`Options::noise_samples`]: crate::Options::noise_samples
    pub expected_cost: Option<f64>,
    /// How [`Solution::expected_cost`] was computed (`None` with it).
    pub expected_cost_estimate: Option<ExpectedCost>,
    /// The method's objective before the first iteration and after each
    /// one: the cost, or for [`Method::Ilqg`] with noise its expected cost
    /// (as [`Solution::expected_cost`], at each iterate); never rises from
    /// one entry to the next for the monotone methods (ILQR, DDP, iLQG).
    pub cost_history: Vec<f64>,
    /// The deterministic cost (the total cost of the nominal trajectory)
    /// beside each entry of [`Solution::cost_history`]: the same numbers for
    /// the deterministic methods, iLQG's cost without the noise's share.
    pub deterministic_cost_history: Vec<f64>,
    /// Number of iterations.
    pub iterations: usize,
    /// Why the solve ended.
    pub status: Status,
    /// For [`Status::NonFinite`], where the first non-finite value was met
    /// (`None` for every other status, or if it could not be found again).
    pub non_finite: Option<NonFiniteAt>,
    /// Infinity norm of the projected gradient at the returned controls.
    pub gradient_norm: f64,
    /// Per-iteration trace.
    pub trace: Vec<IterationRecord>,
    /// Model evaluation counts.
    pub evaluations: Evaluations,
    /// Wall-clock seconds of the whole solve.
    pub time: f64,
}

impl Solution {
    /// The status's [`message`](Status::message), with where a
    /// [`Status::NonFinite`] came from when that is known.
    pub fn message(&self) -> String {
        match self.non_finite {
            Some(at) => format!("{}: {at}", self.status.message()),
            None => self.status.message().to_string(),
        }
    }

    /// State `x[k]`.
    pub fn x(&self, k: usize) -> &[f64] {
        &self.states[k * self.n..(k + 1) * self.n]
    }
    /// Control `u[k]`.
    pub fn u(&self, k: usize) -> &[f64] {
        &self.controls[k * self.m..(k + 1) * self.m]
    }
    /// Feedback gain `K[k]` (m × n, row-major).
    pub fn gain(&self, k: usize) -> &[f64] {
        let mn = self.m * self.n;
        &self.gains[k * mn..(k + 1) * mn]
    }
    /// The final state `x[N]`.
    pub fn final_state(&self) -> &[f64] {
        self.x(self.horizon)
    }
}

/// How a [`Solution::expected_cost`] was computed.
///
/// ```
/// use ilqr_core::ExpectedCost;
/// let e = ExpectedCost::Sampled { trials: 200, std_error: 1e-7 };
/// assert_eq!(e.name(), "sampled");
/// assert_eq!(e.std_error(), Some(1e-7));
/// assert_eq!(ExpectedCost::Linearized.std_error(), None);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum ExpectedCost {
    /// From the noise linearised along the nominal (iLQG's model): exact
    /// for linear dynamics, a quadratic cost and bounds that never bind;
    /// otherwise an approximation with no error bar, which can be off by
    /// orders of magnitude where the noise drives the loop away from the
    /// nominal or against the bounds — check it with
    /// [`simulate`](crate::simulate()).
    Linearized,
    /// The mean cost of `trials` simulated noisy closed-loop trials of the
    /// nonlinear system under the returned policy (drawn afresh, not those
    /// the solve optimised on), with the standard error of that mean.
    Sampled {
        /// The number of trials.
        trials: usize,
        /// The standard error of their mean cost (NaN if a trial failed).
        std_error: f64,
    },
}

impl ExpectedCost {
    /// `"linearized"` or `"sampled"`.
    pub fn name(&self) -> &'static str {
        match self {
            ExpectedCost::Linearized => "linearized",
            ExpectedCost::Sampled { .. } => "sampled",
        }
    }

    /// The standard error of the estimate, if it has one.
    pub fn std_error(&self) -> Option<f64> {
        match self {
            ExpectedCost::Linearized => None,
            ExpectedCost::Sampled { std_error, .. } => Some(*std_error),
        }
    }
}

/// What an observer tells the solver after an iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObserverAction {
    /// Go on.
    Continue,
    /// Stop now and return the current iterate with [`Status::Stopped`].
    Stop,
}

/// Called after every iteration with its record; can stop the solve.
/// Any `FnMut(&IterationRecord) -> ObserverAction` is an observer.
///
/// ```
/// use ilqr_core::{IterationRecord, Observer, ObserverAction};
/// let mut costs = Vec::new();
/// let mut obs = |r: &IterationRecord| { costs.push(r.cost); ObserverAction::Continue };
/// # let _ = &mut obs as &mut dyn Observer;
/// ```
pub trait Observer {
    /// Sees one iteration.
    fn observe(&mut self, record: &IterationRecord) -> ObserverAction;

    /// Sees the solve's result once it has ended (after its last
    /// iteration's [`observe`](Observer::observe)); by default nothing. A
    /// log prints its summary here ([`PrintObserver::summary`]), a batch
    /// its job's line as each job ends.
    fn finished(&mut self, _solution: &Solution) {}
}

impl<F: FnMut(&IterationRecord) -> ObserverAction> Observer for F {
    fn observe(&mut self, record: &IterationRecord) -> ObserverAction {
        self(record)
    }
}

/// An observer that prints one line per iteration and a summary of the
/// result at the end (the `verbose` log).
#[derive(Debug, Default, Clone, Copy)]
pub struct PrintObserver;

impl PrintObserver {
    /// The header line matching [`PrintObserver::line`].
    pub fn header() -> String {
        format!(
            "{:>5} {:>16} {:>11} {:>11} {:>9} {:>8} {:>11}",
            "iter", "cost", "reduction", "expected", "mu", "step", "|grad|"
        )
    }
    /// One formatted row.
    pub fn line(r: &IterationRecord) -> String {
        format!(
            "{:>5} {:>16.10e} {:>11.3e} {:>11.3e} {:>9.2e} {:>8.4} {:>11.3e}",
            r.iteration,
            r.cost,
            r.actual_reduction,
            r.expected_reduction,
            r.regularization,
            r.step,
            r.gradient_norm
        )
    }
}

impl PrintObserver {
    /// Whether a log showing every `every`-th iteration shows iteration `i`
    /// (counted from 1); with `every = None`, the default for long solves,
    /// it shows iterations 1–10, then every 10th to 100, every 100th to
    /// 1 000, and so on: about ten lines per decade.
    ///
    /// ```
    /// use ilqr_core::PrintObserver;
    /// let shown: Vec<usize> = (1..=1000).filter(|&i| PrintObserver::shows(i, None)).collect();
    /// assert_eq!(shown.len(), 28);
    /// assert_eq!(&shown[8..12], &[9, 10, 20, 30]);
    /// assert!(PrintObserver::shows(1, Some(5)) && PrintObserver::shows(10, Some(5)));
    /// assert!(!PrintObserver::shows(7, Some(5)));
    /// ```
    pub fn shows(i: usize, every: Option<usize>) -> bool {
        match every {
            Some(k) => i == 1 || i.is_multiple_of(k.max(1)),
            None => {
                let mut step = 1;
                while i > 10 * step {
                    step *= 10;
                }
                i.is_multiple_of(step)
            }
        }
    }

    /// The closing line of a solve's log: method, status, iterations, cost,
    /// projected gradient, time and the model evaluation counts.
    ///
    /// ```
    /// use ilqr_core::{solve, LinearDynamics, Options, PrintObserver, Problem, QuadraticCost};
    /// let dynamics = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1)?;
    /// let cost = QuadraticCost::diagonal(&[1.0], &[1.0], &[1.0], &[0.0], 1.0)?;
    /// let sol = solve(&Problem::new(dynamics, cost, vec![1.0], 10)?, None, &Options::default())?;
    /// assert!(PrintObserver::summary(&sol).starts_with("ilqr: converged_"));
    /// # Ok::<(), ilqr_core::Error>(())
    /// ```
    pub fn summary(sol: &Solution) -> String {
        let e = &sol.evaluations;
        format!(
            "{}: {} after {} iterations ({}), cost {:.10e}, |grad| {:.3e}, {:.3} s; \
             evaluations: dynamics {}, jacobians {}, second derivatives {}, cost {}, \
             cost derivatives {}",
            sol.method,
            sol.status.name(),
            sol.iterations,
            sol.message(),
            sol.cost,
            sol.gradient_norm,
            sol.time,
            e.dynamics,
            e.jacobians,
            e.second_derivatives,
            e.cost,
            e.cost_derivatives
        )
    }
}

impl Observer for PrintObserver {
    fn observe(&mut self, record: &IterationRecord) -> ObserverAction {
        if record.iteration == 1 {
            println!("{}", Self::header());
        }
        println!("{}", Self::line(record));
        ObserverAction::Continue
    }

    fn finished(&mut self, solution: &Solution) {
        println!("{}", Self::summary(solution));
    }
}
