//! The forward pass on the nonlinear system and its backtracking line search.

use crate::backward_pass::Expected;
use crate::cost::Cost;
use crate::dynamics::Dynamics;
use crate::error::{outside_domain, ModelResult};
use crate::linalg;
use crate::options::Options;
use crate::problem::Problem;
use crate::solution::Evaluations;
use crate::workspace::{clamp_controls, Workspace};

/// Rolls out `u = ū + α k + K (x − x̄)` (clamped to the bounds) on the
/// nonlinear system into `ws.xs_new`, `ws.us_new`; returns the total cost,
/// or +∞ if the trajectory turned non-finite.
pub(crate) fn forward_pass<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    alpha: f64,
    evals: &mut Evaluations,
) -> ModelResult<f64> {
    let (n, m, big_n) = (ws.n, ws.m, ws.horizon);
    ws.xs_new[..n].copy_from_slice(&p.x0);
    let mut cost = 0.0;
    for k in 0..big_n {
        let x = &ws.xs_new[k * n..(k + 1) * n];
        for i in 0..n {
            ws.dx[i] = x[i] - ws.xs[k * n + i];
        }
        let u = &mut ws.us_new[k * m..(k + 1) * m];
        for i in 0..m {
            u[i] = ws.us[k * m + i] + alpha * ws.ff[k * m + i];
        }
        linalg::add_matvec(u, &ws.gains[k * m * n..(k + 1) * m * n], &ws.dx, m, n);
        if ws.bounded {
            clamp_controls(&ws.lower, &ws.upper, u);
        }
        let Some(l) = outside_domain(p.cost.running(x, u, k))? else {
            return Ok(f64::INFINITY);
        };
        cost += l;
        let (head, tail) = ws.xs_new.split_at_mut((k + 1) * n);
        let stepped = outside_domain(p.dynamics.step(&head[k * n..], u, k, &mut tail[..n]))?;
        evals.dynamics += 1;
        evals.cost += 1;
        if stepped.is_none() || tail[..n].iter().any(|v| !v.is_finite()) {
            return Ok(f64::INFINITY);
        }
    }
    let Some(phi) = outside_domain(p.cost.terminal(&ws.xs_new[big_n * n..]))? else {
        return Ok(f64::INFINITY);
    };
    cost += phi;
    evals.cost += 1;
    Ok(if cost.is_finite() {
        cost
    } else {
        f64::INFINITY
    })
}

/// Outcome of [`line_search`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepResult {
    /// Accepted step α, if any.
    pub alpha: Option<f64>,
    /// Cost of the accepted candidate (in `ws.xs_new`, `ws.us_new`).
    pub cost: f64,
    /// Predicted reduction of the accepted (or the full) step.
    pub expected: f64,
}

/// Backtracking line search over α = 1, ρ, ρ², … ≥ α_min, accepting the
/// first step whose actual reduction is positive and at least
/// `accept_ratio` times the predicted one.
pub(crate) fn line_search<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    cost: f64,
    expected: Expected,
    opts: &Options,
    evals: &mut Evaluations,
) -> ModelResult<StepResult> {
    let mut alpha = 1.0;
    while alpha >= opts.alpha_min {
        let new_cost = forward_pass(p, ws, alpha, evals)?;
        let predicted = expected.reduction(alpha);
        let actual = cost - new_cost;
        if new_cost.is_finite() && actual > 0.0 && actual >= opts.accept_ratio * predicted {
            return Ok(StepResult {
                alpha: Some(alpha),
                cost: new_cost,
                expected: predicted,
            });
        }
        alpha *= opts.alpha_factor;
    }
    Ok(StepResult {
        alpha: None,
        cost,
        expected: expected.reduction(1.0),
    })
}
