//! ILQR exactly as section 2 of Li & Todorov (2004) writes it.
//!
//! Each iteration solves the LQR problem of eq. (4) on the linearisation
//! (3): the backward recursion (13)–(18) gives `δu_k = −K δx_k − K_v v_{k+1}
//! − K_u u_k` (12), applied along the linearised closed-loop system (19)
//! from `δx_0 = 0`; the new nominal trajectory is then the open-loop rollout
//! of `u + δu` on the nonlinear system. No regularisation and no line
//! search: a step may increase the cost, and the iteration may diverge. The
//! best iterate seen is returned.

use std::time::Instant;

use crate::backward_pass::{backward_pass, BackwardConfig, BackwardFailure};
use crate::cost::Cost;
use crate::derivatives::{adjoint_gradient, linearize};
use crate::driver::{Driver, Outcome};
use crate::dynamics::Dynamics;
use crate::error::{Error, ModelResult};
use crate::linalg;
use crate::problem::Problem;
use crate::solution::{IterationRecord, ObserverAction, Status};
use crate::workspace::Workspace;

/// `u_new = u + δu` with `δx` propagated on the linearised system (eq. 19),
/// clipped to the bounds; then the open-loop rollout into `ws.xs_new`.
/// Returns the new cost (+∞ if non-finite).
fn linearized_update<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    drv: &mut Driver<'_>,
) -> ModelResult<f64> {
    let (n, m, big_n) = (ws.n, ws.m, ws.horizon);
    ws.dx.fill(0.0);
    for k in 0..big_n {
        let u = &mut ws.us_new[k * m..(k + 1) * m];
        // δu = k + K δx
        ws.tm.copy_from_slice(&ws.ff[k * m..(k + 1) * m]);
        linalg::add_matvec(
            &mut ws.tm,
            &ws.gains[k * m * n..(k + 1) * m * n],
            &ws.dx,
            m,
            n,
        );
        for i in 0..m {
            let v = ws.us[k * m + i] + ws.tm[i];
            u[i] = if ws.bounded {
                v.clamp(ws.lower[i], ws.upper[i])
            } else {
                v
            };
            ws.tm[i] = u[i] - ws.us[k * m + i];
        }
        // δx ← A δx + B δu
        ws.lam.fill(0.0);
        linalg::add_matvec(&mut ws.lam, &ws.a[k * n * n..(k + 1) * n * n], &ws.dx, n, n);
        linalg::add_matvec(&mut ws.lam, &ws.b[k * n * m..(k + 1) * n * m], &ws.tm, n, m);
        ws.dx.copy_from_slice(&ws.lam);
    }
    let cost = p.rollout_into(&ws.us_new, &mut ws.xs_new)?;
    drv.evals.dynamics += big_n;
    drv.evals.cost += big_n + 1;
    Ok(cost)
}

/// Runs the paper's variant from the nominal trajectory in `ws`.
pub(crate) fn run<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    drv: &mut Driver<'_>,
    mut cost: f64,
) -> Result<Outcome, Error> {
    let opts = drv.opts;
    let cfg = BackwardConfig {
        mu: 0.0,
        second_order: false,
        use_bounds: false,
    };
    ws.xs_best.copy_from_slice(&ws.xs);
    ws.us_best.copy_from_slice(&ws.us);
    let mut best = cost;
    let mut iterations = 0;
    let mut pending: Option<Status> = None;
    let status = loop {
        let t = Instant::now();
        linearize(p, ws, &mut drv.evals)?;
        let gnorm = adjoint_gradient(ws);
        let t_deriv = t.elapsed().as_secs_f64();
        let stop = drv.stop_test(pending.take(), gnorm, true, iterations);
        let t = Instant::now();
        let expected = match backward_pass(p, ws, cfg, &mut drv.evals) {
            Ok(e) => e,
            Err(BackwardFailure::Model(e)) => return Err(e.into()),
            Err(BackwardFailure::NotPositiveDefinite) => break stop.unwrap_or(Status::Diverged),
        };
        let t_back = t.elapsed().as_secs_f64();
        if let Some(s) = stop {
            break s;
        }
        iterations += 1;
        let t = Instant::now();
        let new_cost = linearized_update(p, ws, drv)?;
        let t_fwd = t.elapsed().as_secs_f64();
        let finite = new_cost.is_finite();
        if finite {
            std::mem::swap(&mut ws.xs, &mut ws.xs_new);
            std::mem::swap(&mut ws.us, &mut ws.us_new);
            if (cost - new_cost).abs() <= opts.cost_tol * cost.abs() {
                pending = Some(Status::ConvergedCost);
            }
        }
        let rec = IterationRecord {
            iteration: iterations,
            cost: if finite { new_cost } else { f64::INFINITY },
            expected_reduction: expected.reduction(1.0),
            actual_reduction: cost - new_cost,
            regularization: 0.0,
            step: 1.0,
            accepted: finite,
            gradient_norm: gnorm,
            time_derivatives: t_deriv,
            time_backward: t_back,
            time_forward: t_fwd,
        };
        if finite {
            cost = new_cost;
            if cost < best {
                best = cost;
                ws.xs_best.copy_from_slice(&ws.xs);
                ws.us_best.copy_from_slice(&ws.us);
            }
        }
        let action = drv.record(rec);
        if !finite {
            break Status::NonFinite;
        }
        if action == ObserverAction::Stop {
            break Status::Stopped;
        }
    };
    // return the best iterate, with its own gains and gradient
    let mut gnorm = f64::NAN;
    if best < cost || status == Status::Stopped {
        ws.xs.copy_from_slice(&ws.xs_best);
        ws.us.copy_from_slice(&ws.us_best);
        cost = best;
        linearize(p, ws, &mut drv.evals)?;
        gnorm = adjoint_gradient(ws);
        if backward_pass(p, ws, cfg, &mut drv.evals).is_err() {
            ws.gains.fill(0.0);
            ws.ff.fill(0.0);
        }
    }
    if gnorm.is_nan() {
        gnorm = crate::derivatives::projected_norm(ws);
    }
    Ok(Outcome {
        status,
        cost,
        iterations,
        gradient_norm: gnorm,
    })
}
