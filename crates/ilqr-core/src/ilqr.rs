//! ILQR (and DDP, which adds second-order dynamics terms to the same
//! backward pass): linearise along the nominal, run the backward pass with
//! adaptive regularisation, line-search the forward pass on the nonlinear
//! system, repeat.

use std::time::Instant;

use crate::backward_pass::{backward_pass, BackwardConfig, BackwardFailure, Expected};
use crate::cost::Cost;
use crate::derivatives::{adjoint_gradient, linearize};
use crate::driver::{Driver, Outcome, Regularization};
use crate::dynamics::Dynamics;
use crate::error::Error;
use crate::forward_pass::line_search;
use crate::problem::Problem;
use crate::solution::{Evaluations, IterationRecord, ObserverAction, Status};
use crate::workspace::Workspace;

/// Backward pass with regularisation retries: raises μ until `Q_uu + μI`
/// is positive definite; `None` once μ exceeds its maximum.
pub(crate) fn regularized_backward_pass<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    reg: &mut Regularization,
    second_order: bool,
    evals: &mut Evaluations,
) -> Result<Option<Expected>, Error> {
    loop {
        let cfg = BackwardConfig {
            mu: reg.mu,
            second_order,
            use_bounds: true,
        };
        match backward_pass(p, ws, cfg, evals) {
            Ok(e) => return Ok(Some(e)),
            Err(BackwardFailure::Model(e)) => return Err(e.into()),
            Err(BackwardFailure::NotPositiveDefinite) => {
                if !reg.increase() {
                    return Ok(None);
                }
            }
        }
    }
}

/// Runs ILQR (`second_order = false`) or DDP from the nominal trajectory
/// in `ws` (already rolled out, with cost `cost`).
pub(crate) fn run<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    drv: &mut Driver<'_>,
    mut cost: f64,
    second_order: bool,
) -> Result<Outcome, Error> {
    let opts = drv.opts;
    let mut reg = Regularization::new(opts);
    let mut need_linearize = true;
    let mut pending: Option<Status> = None;
    let mut iterations = 0;
    let mut gnorm = f64::NAN;
    let mut t_deriv = 0.0;
    let status = loop {
        if need_linearize {
            let t = Instant::now();
            linearize(p, ws, &mut drv.evals)?;
            gnorm = adjoint_gradient(ws);
            t_deriv = t.elapsed().as_secs_f64();
            need_linearize = false;
        }
        let stop = drv.stop_test(pending.take(), gnorm, true, iterations);
        // the backward pass also runs on the final trajectory, so that the
        // returned gains belong to it
        let t = Instant::now();
        let expected = regularized_backward_pass(p, ws, &mut reg, second_order, &mut drv.evals)?;
        let t_back = t.elapsed().as_secs_f64();
        let mu_used = reg.mu;
        let Some(expected) = expected else {
            break stop.unwrap_or(Status::NoDescent);
        };
        if let Some(s) = stop {
            break s;
        }
        if expected.reduction(1.0) <= opts.cost_tol * cost.abs() {
            break Status::ConvergedCost;
        }
        iterations += 1;
        let t = Instant::now();
        let step = line_search(p, ws, cost, expected, opts, &mut drv.evals)?;
        let t_fwd = t.elapsed().as_secs_f64();
        let mut give_up = false;
        let actual = match step.alpha {
            Some(_) => {
                std::mem::swap(&mut ws.xs, &mut ws.xs_new);
                std::mem::swap(&mut ws.us, &mut ws.us_new);
                let actual = cost - step.cost;
                if actual <= opts.cost_tol * cost.abs() {
                    pending = Some(Status::ConvergedCost);
                }
                cost = step.cost;
                reg.decrease();
                need_linearize = true;
                actual
            }
            None => {
                give_up = !reg.increase();
                0.0
            }
        };
        let rec = IterationRecord {
            iteration: iterations,
            cost,
            expected_reduction: step.expected,
            actual_reduction: actual,
            regularization: mu_used,
            step: step.alpha.unwrap_or(0.0),
            accepted: step.alpha.is_some(),
            gradient_norm: gnorm,
            time_derivatives: t_deriv,
            time_backward: t_back,
            time_forward: t_fwd,
        };
        t_deriv = 0.0;
        if give_up {
            drv.record(rec);
            break Status::NoDescent;
        }
        if drv.record(rec) == ObserverAction::Stop {
            if need_linearize {
                linearize(p, ws, &mut drv.evals)?;
                gnorm = adjoint_gradient(ws);
                regularized_backward_pass(p, ws, &mut reg, second_order, &mut drv.evals)?;
            }
            break Status::Stopped;
        }
    };
    Ok(Outcome {
        status,
        cost,
        iterations,
        gradient_norm: gnorm,
    })
}

/// Feedback gains for methods that produce none (CGD, ODE): one ILQR
/// backward pass at the returned trajectory (zeros if it cannot be
/// regularised).
pub(crate) fn feedback_gains<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    drv: &mut Driver<'_>,
) -> Result<(), Error> {
    linearize(p, ws, &mut drv.evals)?;
    ws.ff.fill(0.0);
    let mut reg = Regularization::new(drv.opts);
    if regularized_backward_pass(p, ws, &mut reg, false, &mut drv.evals)?.is_none() {
        ws.gains.fill(0.0);
        ws.ff.fill(0.0);
    }
    Ok(())
}
