//! Equality and inequality constraints on states and controls, by an
//! augmented Lagrangian around the unconstrained solver (the outer loop of
//! ALTRO, Howell, Jackson & Manchester 2019).
//!
//! Each outer iteration solves the problem with the cost augmented by the
//! constraints' penalties ([`augmented`]), warm-started from the previous
//! controls, then updates the multipliers `λ ← μ` (`λ + ρ c` for an
//! equality, `max(0, λ + ρ g)` for an inequality) and, where the violation
//! is above `constraint_tol` and did not fall to a quarter of the previous
//! one, multiplies the penalty weight ρ by `penalty_factor`. It ends converged when the inner solve
//! converged and the largest violation is at most `constraint_tol`
//! (absolute, in the constraints' units); [`Status::Infeasible`] when the
//! violation stays above it after `max_outer` outer iterations or with ρ at
//! `penalty_max`. Box bounds on the controls stay the inner solver's exact
//! box-QP.
//!
//! At a converged end the KKT conditions hold to the inner solver's
//! tolerance with the returned multipliers: the inner problem's stationarity
//! is `∇J + Σ Jᵀ μ = 0` along the dynamics, and `μ` is what the multipliers
//! are set to.
//!
//! ```
//! use std::sync::Arc;
//! use ilqr_core::constrained::{self, AlOptions, Constraint, Linear};
//! use ilqr_core::{LinearDynamics, Options, Problem, QuadraticCost};
//! // a double integrator that must end at rest at 1, with a cost that does not ask for it
//! let dynamics = LinearDynamics::new(vec![1.0, 0.1, 0.0, 1.0], vec![0.0, 0.1], 2, 1).unwrap();
//! let cost = QuadraticCost::diagonal(&[0.0, 0.0], &[1.0], &[0.0, 0.0], &[0.0, 0.0], 1.0).unwrap();
//! let problem = Problem::new(dynamics, cost, vec![0.0, 0.0], 30).unwrap();
//! let end: Arc<dyn Constraint> = Arc::new(Linear::terminal_state(&[1.0, 0.0], None).unwrap());
//! let sol = constrained::solve(&problem, &[end], None, &Options::default(), &AlOptions::default())
//!     .unwrap();
//! assert!(sol.solution.status.is_converged());
//! assert!(sol.violation <= 1e-8);
//! let x_end = sol.solution.final_state();
//! assert!((x_end[0] - 1.0).abs() <= 1e-8 && x_end[1].abs() <= 1e-8);
//! ```

pub mod augmented;
pub mod constraint;

use std::sync::Arc;
use std::time::Instant;

pub use constraint::{finite_differences, Constraint, ConstraintKind, Knots, Linear, StateBounds};

use crate::error::Error;
use crate::options::Options;
use crate::problem::{Cost, Dynamics, Problem};
use crate::solution::{IterationRecord, Observer, ObserverAction, Solution, Status};
use crate::solver::Solver;
use augmented::{weight, Augmented, Multipliers};

/// Options of the augmented-Lagrangian outer loop (the inner solves take
/// the [`Options`]).
#[derive(Debug, Clone, PartialEq)]
pub struct AlOptions {
    /// The largest violation accepted at the end, absolute (default 1e-8).
    pub constraint_tol: f64,
    /// The initial penalty weight ρ (default 1).
    pub penalty_init: f64,
    /// What ρ is multiplied by when the violation did not fall to a quarter
    /// (default 10).
    pub penalty_factor: f64,
    /// The largest ρ (default 1e10).
    pub penalty_max: f64,
    /// The largest number of outer iterations (default 30).
    pub max_outer: usize,
}

impl Default for AlOptions {
    fn default() -> Self {
        Self {
            constraint_tol: 1e-8,
            penalty_init: 1.0,
            penalty_factor: 10.0,
            penalty_max: 1e10,
            max_outer: 30,
        }
    }
}

impl AlOptions {
    fn validate(&self) -> Result<(), Error> {
        let positive = [
            ("constraint_tol", self.constraint_tol),
            ("penalty_init", self.penalty_init),
            ("penalty_max", self.penalty_max),
        ];
        for (what, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Invalid {
                    what,
                    reason: format!("must be finite and > 0, got {v}"),
                });
            }
        }
        if !(self.penalty_factor.is_finite() && self.penalty_factor > 1.0) {
            return Err(Error::Invalid {
                what: "penalty_factor",
                reason: format!("must be finite and > 1, got {}", self.penalty_factor),
            });
        }
        if self.max_outer == 0 {
            return Err(Error::Invalid {
                what: "max_outer",
                reason: "must be at least 1".into(),
            });
        }
        Ok(())
    }
}

/// A constrained solve's result: the last inner solve's [`Solution`] (its
/// `cost` the problem's own objective, its `cost_history` that objective
/// after each outer iteration, its `iterations` the inner iterations of all
/// outer ones together, its `status` converged only if the constraints hold
/// to `constraint_tol`), the largest violation, the multipliers (laid out
/// as the constraints: N · p values for a path constraint, knot after
/// knot, p for a terminal one) and the penalty weights.
#[derive(Debug, Clone)]
pub struct ConstrainedSolution {
    /// The solution.
    pub solution: Solution,
    /// The largest violation at the returned controls: `|c|` of an
    /// equality, `max(0, g)` of an inequality.
    pub violation: f64,
    /// The multipliers of each constraint.
    pub multipliers: Vec<Vec<f64>>,
    /// The final penalty weight ρ of each constraint.
    pub penalties: Vec<f64>,
    /// The number of outer iterations.
    pub outer_iterations: usize,
}

/// The largest violation of `constraints` along the trajectory `states`,
/// `controls` of a problem with `n` states, `m` controls and `horizon` steps;
/// also sets `mu` (if given) to each constraint's next multipliers.
fn violation(
    constraints: &[Arc<dyn Constraint>],
    multipliers: &Multipliers,
    (n, m, horizon): (usize, usize, usize),
    states: &[f64],
    controls: &[f64],
    mut mu: Option<&mut Vec<Vec<f64>>>,
) -> Result<f64, Error> {
    let mut worst: f64 = 0.0;
    for (j, c) in constraints.iter().enumerate() {
        let p = c.dim();
        let mut v = vec![0.0; p];
        let knots: Vec<Option<usize>> = match c.knots() {
            Knots::Terminal => vec![None],
            knots => (0..horizon)
                .filter(|&k| knots.holds_at(k))
                .map(Some)
                .collect(),
        };
        for k in knots {
            let (x, u) = match k {
                Some(k) => (&states[k * n..(k + 1) * n], &controls[k * m..(k + 1) * m]),
                None => (&states[horizon * n..(horizon + 1) * n], &[][..]),
            };
            let knot = k.unwrap_or(0);
            c.value(x, u, knot, &mut v).map_err(Error::Model)?;
            let lambda = multipliers.at(j, knot, p);
            for r in 0..p {
                let bad = match c.kind() {
                    ConstraintKind::Equality => v[r].abs(),
                    ConstraintKind::Inequality => v[r].max(0.0),
                };
                // NaN is the worst violation
                worst = if bad.is_nan() {
                    f64::NAN
                } else {
                    worst.max(bad)
                };
                if let Some(mu) = mu.as_deref_mut() {
                    let offset = if lambda.len() == mu[j].len() {
                        0
                    } else {
                        knot * p
                    };
                    mu[j][offset + r] = weight(c.kind(), v[r], lambda[r], multipliers.rho[j]).0;
                }
            }
        }
    }
    Ok(worst)
}

/// Solves `problem` subject to `constraints` from the controls `u_init`
/// (zeros if `None`) by the augmented Lagrangian (see the module's docs),
/// each inner solve with `options` (its `max_time` the whole solve's).
///
/// A constrained problem with noise is solved for its nominal (the
/// deterministic methods' problem).
pub fn solve<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    constraints: &[Arc<dyn Constraint>],
    u_init: Option<&[f64]>,
    options: &Options,
    al: &AlOptions,
) -> Result<ConstrainedSolution, Error> {
    let mut quiet = |_: &IterationRecord| ObserverAction::Continue;
    solve_with_observer(problem, constraints, u_init, options, al, &mut quiet)
}

/// [`solve`] with an observer that sees every inner iteration (and each
/// inner solve's end); stopping it ends the whole solve (status
/// [`Status::Stopped`]).
pub fn solve_with_observer<D: Dynamics, C: Cost>(
    problem: &Problem<D, C>,
    constraints: &[Arc<dyn Constraint>],
    u_init: Option<&[f64]>,
    options: &Options,
    al: &AlOptions,
    observer: &mut dyn Observer,
) -> Result<ConstrainedSolution, Error> {
    al.validate()?;
    let start = Instant::now();
    let (n, m, horizon) = (
        problem.dynamics.state_dim(),
        problem.dynamics.control_dim(),
        problem.horizon,
    );
    let mut multipliers = Multipliers::new(constraints, horizon, al.penalty_init);
    let mut next = multipliers.lambda.clone();
    let mut controls = match u_init {
        Some(u) => u.to_vec(),
        None => vec![0.0; horizon * m],
    };
    let mut history = Vec::new();
    let mut inner_iterations = 0;
    let mut previous = f64::INFINITY;
    let mut last: Option<(Solution, f64)> = None;
    let mut outer = 0;
    while outer < al.max_outer {
        outer += 1;
        let augmented = Problem {
            dynamics: &problem.dynamics,
            cost: Augmented {
                cost: &problem.cost,
                constraints,
                multipliers: &multipliers,
            },
            x0: problem.x0.clone(),
            horizon,
            bounds: problem.bounds.clone(),
            noise: None,
        };
        let mut inner = options.clone();
        inner.max_time = (options.max_time - start.elapsed().as_secs_f64()).max(f64::MIN_POSITIVE);
        let sol =
            Solver::new(&augmented)?.solve_with_observer(Some(&controls), &inner, observer)?;
        if history.is_empty() {
            history.push(problem.rollout(&controls)?.cost);
        }
        inner_iterations += sol.iterations;
        controls.clone_from(&sol.controls);
        let worst = violation(
            constraints,
            &multipliers,
            (n, m, horizon),
            &sol.states,
            &sol.controls,
            Some(&mut next),
        )?;
        history.push(problem.rollout(&controls)?.cost);
        // an inner solve that ran out of iterations or stalled may move on
        // with the next multipliers; any other failure ends the solve
        let inner_failed = !sol.status.is_converged()
            && !matches!(sol.status, Status::MaxIterations | Status::Stalled);
        let done = worst <= al.constraint_tol && sol.status.is_converged();
        last = Some((sol, worst));
        if done || inner_failed || worst.is_nan() {
            break;
        }
        let stuck = multipliers.rho.iter().all(|&r| r >= al.penalty_max);
        if stuck {
            break;
        }
        multipliers.lambda.clone_from(&next);
        // a larger penalty only where the constraints do not hold yet: once
        // they do, it would only make the inner problems stiffer (the muscle
        // arm's hand at rest: violation 1e-14, inner solves stalling at ρ
        // grown tenfold per outer iteration) while the multipliers converge
        if worst > al.constraint_tol && worst > 0.25 * previous {
            for r in &mut multipliers.rho {
                *r = (*r * al.penalty_factor).min(al.penalty_max);
            }
        }
        previous = worst;
    }
    let Some((mut solution, worst)) = last else {
        return Err(Error::Invalid {
            what: "max_outer",
            reason: "must be at least 1".into(),
        });
    };
    solution.cost = history.last().copied().unwrap_or(solution.cost);
    solution.cost_history = history;
    solution.iterations = inner_iterations;
    solution.time = start.elapsed().as_secs_f64();
    // converged only where the constraints hold; a failed inner solve keeps its status
    let met = worst <= al.constraint_tol; // false for NaN
    if !met
        && (solution.status.is_converged()
            || matches!(solution.status, Status::MaxIterations | Status::Stalled))
    {
        solution.status = Status::Infeasible;
    }
    Ok(ConstrainedSolution {
        solution,
        violation: worst,
        multipliers: next,
        penalties: multipliers.rho,
        outer_iterations: outer,
    })
}
