//! The entry points: [`solve`], and [`Solver`] for repeated solves of one
//! problem with one workspace.

use std::time::Instant;

use crate::cost::Cost;
use crate::driver::{Driver, Outcome};
use crate::dynamics::Dynamics;
use crate::error::Error;
use crate::options::{Method, Options};
use crate::problem::Problem;
use crate::solution::{IterationRecord, Observer, ObserverAction, Solution, Status};
use crate::workspace::Workspace;
use crate::{cgd, ilqr, ilqr_paper, ode};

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

/// A solver bound to one problem, owning a workspace sized for it, so
/// repeated solves (benchmarks, restarts, receding horizon) allocate
/// only their results.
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
#[derive(Debug)]
pub struct Solver<'p, D, C> {
    problem: &'p Problem<D, C>,
    ws: Workspace,
}

struct NoObserver;
impl Observer for NoObserver {
    fn observe(&mut self, _: &IterationRecord) -> ObserverAction {
        ObserverAction::Continue
    }
}

impl<'p, D: Dynamics, C: Cost> Solver<'p, D, C> {
    /// Validates `problem` and sizes the workspace.
    pub fn new(problem: &'p Problem<D, C>) -> Result<Self, Error> {
        problem.validate()?;
        let ws = Workspace::new(
            problem.state_dim(),
            problem.control_dim(),
            problem.horizon,
            problem.bounds.as_ref(),
        );
        Ok(Self { problem, ws })
    }

    /// Solves from `u_init` (zeros if `None`).
    pub fn solve(&mut self, u_init: Option<&[f64]>, options: &Options) -> Result<Solution, Error> {
        self.solve_with_observer(u_init, options, &mut NoObserver)
    }

    /// Solves from `u_init`, calling `observer` after every iteration.
    pub fn solve_with_observer(
        &mut self,
        u_init: Option<&[f64]>,
        options: &Options,
        observer: &mut dyn Observer,
    ) -> Result<Solution, Error> {
        let start = Instant::now();
        options.validate()?;
        let p = self.problem;
        let ws = &mut self.ws;
        match u_init {
            Some(u) => {
                p.check_controls(u)?;
                ws.us.copy_from_slice(u);
            }
            None => ws.us.fill(0.0),
        }
        crate::workspace::clamp_controls(&ws.lower, &ws.upper, &mut ws.us);
        ws.gains.fill(0.0);
        ws.ff.fill(0.0);
        let cost = p.rollout_into(&ws.us, &mut ws.xs)?;
        let mut drv = Driver::new(options, observer, cost);
        drv.evals.dynamics += p.horizon;
        drv.evals.cost += p.horizon + 1;
        let outcome = if !cost.is_finite() {
            Outcome {
                status: Status::NonFinite,
                cost,
                iterations: 0,
                gradient_norm: f64::NAN,
            }
        } else {
            match options.method {
                Method::Ilqr => ilqr::run(p, ws, &mut drv, cost, false)?,
                Method::Ddp => ilqr::run(p, ws, &mut drv, cost, true)?,
                Method::IlqrPaper => ilqr_paper::run(p, ws, &mut drv, cost)?,
                Method::Cgd => {
                    let out = cgd::run(p, ws, &mut drv, cost)?;
                    ilqr::feedback_gains(p, ws, &mut drv)?;
                    out
                }
                Method::Ode => {
                    let out = ode::run(p, ws, &mut drv)?;
                    ilqr::feedback_gains(p, ws, &mut drv)?;
                    out
                }
            }
        };
        Ok(Solution {
            method: options.method,
            n: ws.n,
            m: ws.m,
            horizon: ws.horizon,
            states: ws.xs.clone(),
            controls: ws.us.clone(),
            gains: ws.gains.clone(),
            feedforward: ws.ff.clone(),
            cost: outcome.cost,
            cost_history: drv.history,
            iterations: outcome.iterations,
            status: outcome.status,
            gradient_norm: outcome.gradient_norm,
            trace: drv.trace,
            evaluations: drv.evals,
            time: start.elapsed().as_secs_f64(),
        })
    }
}
