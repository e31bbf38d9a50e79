//! CGD: nonlinear conjugate gradient on the whole control sequence, the
//! gradient coming from the adjoint (costate) recursion of the Maximum
//! Principle — `λ_N = φ_x`, `λ_k = l_x + A_kᵀ λ_{k+1}`,
//! `g_k = l_u + B_kᵀ λ_{k+1}` — as in the paper's second baseline.
//!
//! Directions are Polak–Ribière+ with automatic restarts (β < 0, a
//! non-descent direction, or a change of the active set); the step meets
//! the strong Wolfe conditions (Nocedal & Wright, Algorithms 3.5–3.6).
//! Bounds are handled by projection: the search runs along the projected
//! path `P(u + α d)` and blocked components (at a bound with the gradient
//! pointing out) are removed from the gradient and the direction.

use std::time::Instant;

use crate::cost::Cost;
use crate::derivatives::{adjoint_gradient, linearize};
use crate::driver::{Driver, Outcome};
use crate::dynamics::Dynamics;
use crate::error::{Error, ModelResult};
use crate::linalg::dot;
use crate::problem::Problem;
use crate::solution::{IterationRecord, ObserverAction, Status};
use crate::workspace::{clamp_controls, Workspace};

/// Sufficient-decrease and curvature constants of the strong Wolfe test.
const C1: f64 = 1e-4;
const C2: f64 = 0.1;
const MAX_EXPAND: usize = 40;
const MAX_ZOOM: usize = 40;

/// Evaluation of `φ(α) = J(P(u_cur + α d))` and its derivative, leaving
/// the trial trajectory and gradient in `ws.xs`, `ws.us`, `ws.grad`.
fn trial<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    drv: &mut Driver<'_>,
    alpha: f64,
) -> ModelResult<(f64, f64)> {
    let m = ws.m;
    for ((u, b), d) in ws.us.iter_mut().zip(&ws.us_best).zip(&ws.dir) {
        *u = b + alpha * d;
    }
    if ws.bounded {
        clamp_controls(&ws.lower, &ws.upper, &mut ws.us);
    }
    let phi = p.rollout_into(&ws.us, &mut ws.xs)?;
    drv.evals.dynamics += ws.horizon;
    drv.evals.cost += ws.horizon + 1;
    if !phi.is_finite() {
        return Ok((f64::INFINITY, f64::NAN));
    }
    linearize(p, ws, &mut drv.evals)?;
    adjoint_gradient(ws);
    let mut dphi = 0.0;
    for i in 0..ws.us.len() {
        let j = i % m;
        let v = ws.us_best[i] + alpha * ws.dir[i];
        if !ws.bounded || (v > ws.lower[j] && v < ws.upper[j]) {
            dphi += ws.grad[i] * ws.dir[i];
        }
    }
    Ok((phi, dphi))
}

/// Minimiser of the cubic through two points with slopes, safeguarded to
/// the inner 80% of the interval (bisection when it is not defined).
fn interpolate(a0: f64, f0: f64, g0: f64, a1: f64, f1: f64, g1: f64) -> f64 {
    let (lo, hi) = (a0.min(a1), a0.max(a1));
    let w = hi - lo;
    let mid = 0.5 * (lo + hi);
    if ![f0, g0, f1, g1].iter().all(|v| v.is_finite()) {
        return mid;
    }
    let d1 = g0 + g1 - 3.0 * (f0 - f1) / (a0 - a1);
    let disc = d1 * d1 - g0 * g1;
    if disc < 0.0 {
        return mid;
    }
    let d2 = (a1 - a0).signum() * disc.sqrt();
    let denom = g1 - g0 + 2.0 * d2;
    if denom == 0.0 {
        return mid;
    }
    let a = a1 - (a1 - a0) * (g1 + d2 - d1) / denom;
    if a.is_finite() {
        a.clamp(lo + 0.1 * w, hi - 0.1 * w)
    } else {
        mid
    }
}

/// A point of the line search: step, value, slope.
#[derive(Debug, Clone, Copy)]
struct Pt {
    a: f64,
    f: f64,
    g: f64,
}

/// Strong Wolfe line search from `α_init`. On success the accepted trial is
/// left in `ws` and its step and cost are returned.
fn strong_wolfe<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    drv: &mut Driver<'_>,
    phi0: f64,
    dphi0: f64,
    alpha_init: f64,
) -> ModelResult<Option<(f64, f64)>> {
    let zero = Pt {
        a: 0.0,
        f: phi0,
        g: dphi0,
    };
    let armijo = |pt: Pt| pt.f <= phi0 + C1 * pt.a * dphi0;
    let mut prev = zero;
    let mut a = alpha_init;
    let mut last = f64::NAN; // step of the trial currently in ws
    let mut bracket = None;
    for i in 0..MAX_EXPAND {
        let (f, g) = trial(p, ws, drv, a)?;
        last = a;
        let cur = Pt { a, f, g };
        if !armijo(cur) || (i > 0 && cur.f >= prev.f) {
            bracket = Some((prev, cur));
            break;
        }
        if cur.g.abs() <= -C2 * dphi0 {
            return Ok(Some((a, f)));
        }
        if cur.g >= 0.0 {
            bracket = Some((cur, prev));
            break;
        }
        prev = cur;
        a *= 4.0;
    }
    let mut best = prev; // best point meeting sufficient decrease
    if let Some((mut lo, mut hi)) = bracket {
        for _ in 0..MAX_ZOOM {
            if (hi.a - lo.a).abs() <= 1e-14 * lo.a.abs().max(hi.a.abs()) {
                break;
            }
            let a = interpolate(lo.a, lo.f, lo.g, hi.a, hi.f, hi.g);
            let (f, g) = trial(p, ws, drv, a)?;
            last = a;
            let cur = Pt { a, f, g };
            if !armijo(cur) || cur.f >= lo.f {
                hi = cur;
            } else {
                if cur.g.abs() <= -C2 * dphi0 {
                    return Ok(Some((a, f)));
                }
                if cur.g * (hi.a - lo.a) >= 0.0 {
                    hi = lo;
                }
                lo = cur;
            }
        }
        best = lo;
    }
    if best.a > 0.0 && best.f < phi0 {
        // settle for sufficient decrease without the curvature condition
        if best.a != last {
            trial(p, ws, drv, best.a)?;
        }
        return Ok(Some((best.a, best.f)));
    }
    Ok(None)
}

/// Projects the gradient `ws.grad_cur` at `ws.us_best`: blocked components
/// (at a bound, gradient pointing out) are zeroed and flagged. Returns
/// whether the blocked set changed and the projected infinity norm.
fn project_gradient(ws: &mut Workspace) -> (bool, f64) {
    let m = ws.m;
    let mut changed = false;
    let mut norm = 0.0f64;
    for i in 0..ws.grad_cur.len() {
        let j = i % m;
        let (u, g) = (ws.us_best[i], ws.grad_cur[i]);
        let blocked = (u <= ws.lower[j] && g > 0.0) || (u >= ws.upper[j] && g < 0.0);
        changed |= blocked != ws.blocked[i];
        ws.blocked[i] = blocked;
        if blocked {
            ws.grad_cur[i] = 0.0;
        } else {
            norm = norm.max(g.abs());
        }
    }
    (changed, norm)
}

/// Runs CGD from the nominal trajectory in `ws` (rolled out, cost `cost`).
pub(crate) fn run<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    drv: &mut Driver<'_>,
    mut cost: f64,
) -> Result<Outcome, Error> {
    let opts = drv.opts;
    let t = Instant::now();
    linearize(p, ws, &mut drv.evals)?;
    adjoint_gradient(ws);
    let mut t_deriv = t.elapsed().as_secs_f64();
    ws.us_best.copy_from_slice(&ws.us);
    ws.xs_best.copy_from_slice(&ws.xs);
    ws.grad_cur.copy_from_slice(&ws.grad);
    ws.blocked.fill(false);
    let (_, mut gnorm) = project_gradient(ws);
    for (d, g) in ws.dir.iter_mut().zip(&ws.grad_cur) {
        *d = -g;
    }
    let mut iterations = 0;
    let mut pending = None;
    let mut prev_step: Option<(f64, f64)> = None; // (α, φ'(0)) of the last search
    let mut steepest = true;
    let status = loop {
        let stop = drv.stop_test(pending.take(), gnorm, true, iterations);
        if let Some(s) = stop {
            break s;
        }
        let mut dphi0 = dot(&ws.grad_cur, &ws.dir);
        if dphi0 >= 0.0 {
            for (d, g) in ws.dir.iter_mut().zip(&ws.grad_cur) {
                *d = -g;
            }
            steepest = true;
            dphi0 = dot(&ws.grad_cur, &ws.dir);
        }
        let dnorm = ws.dir.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        let alpha_init = match prev_step {
            Some((a, d0)) => (a * d0 / dphi0).clamp(1e-12, 1e12),
            None => 1.0 / dnorm,
        };
        iterations += 1;
        let t = Instant::now();
        let mut found = strong_wolfe(p, ws, drv, cost, dphi0, alpha_init)?;
        if found.is_none() && !steepest {
            // restart along the steepest descent direction
            for (d, g) in ws.dir.iter_mut().zip(&ws.grad_cur) {
                *d = -g;
            }
            dphi0 = dot(&ws.grad_cur, &ws.dir);
            let dnorm = ws.dir.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            found = strong_wolfe(p, ws, drv, cost, dphi0, 1.0 / dnorm)?;
        }
        let t_fwd = t.elapsed().as_secs_f64();
        let Some((alpha, new_cost)) = found else {
            // restore the current iterate in the nominal buffers
            ws.us.copy_from_slice(&ws.us_best);
            ws.xs.copy_from_slice(&ws.xs_best);
            drv.record(IterationRecord {
                time_derivatives: t_deriv,
                time_forward: t_fwd,
                ..Driver::rejected(iterations, cost, gnorm)
            });
            break Status::NoDescent;
        };
        prev_step = Some((alpha, dphi0));
        let actual = cost - new_cost;
        if actual <= opts.cost_tol * cost.abs() {
            pending = Some(Status::ConvergedCost);
        }
        cost = new_cost;
        // accept the trial left in ws; keep the old projected gradient
        ws.us_best.copy_from_slice(&ws.us);
        ws.xs_best.copy_from_slice(&ws.xs);
        std::mem::swap(&mut ws.grad_old, &mut ws.grad_cur);
        ws.grad_cur.copy_from_slice(&ws.grad);
        let (changed, norm) = project_gradient(ws);
        let old_gnorm = gnorm;
        gnorm = norm;
        // Polak–Ribière+ with restarts
        let gg_old = dot(&ws.grad_old, &ws.grad_old);
        let mut beta = 0.0;
        if !changed && gg_old > 0.0 {
            let num: f64 = ws
                .grad_cur
                .iter()
                .zip(&ws.grad_old)
                .map(|(g, o)| g * (g - o))
                .sum();
            beta = (num / gg_old).max(0.0);
        }
        steepest = beta == 0.0;
        for i in 0..ws.dir.len() {
            ws.dir[i] = if ws.blocked[i] {
                0.0
            } else {
                -ws.grad_cur[i] + beta * ws.dir[i]
            };
        }
        let rec = IterationRecord {
            iteration: iterations,
            cost,
            expected_reduction: -alpha * dphi0,
            actual_reduction: actual,
            regularization: 0.0,
            step: alpha,
            accepted: true,
            gradient_norm: old_gnorm,
            time_derivatives: t_deriv,
            time_backward: 0.0,
            time_forward: t_fwd,
        };
        t_deriv = 0.0;
        if drv.record(rec) == ObserverAction::Stop {
            break Status::Stopped;
        }
    };
    // the nominal buffers hold the current iterate and its derivatives
    ws.us.copy_from_slice(&ws.us_best);
    ws.xs.copy_from_slice(&ws.xs_best);
    Ok(Outcome {
        status,
        cost,
        iterations,
        gradient_norm: gnorm,
    })
}
