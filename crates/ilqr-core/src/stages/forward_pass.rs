//! Forward passes on the nonlinear system: the open-loop [`rollout`], the
//! closed-loop [`forward_pass`] around the nominal, and the backtracking
//! [`line_search`] over it.

use crate::error::{outside_domain, ModelResult};
use crate::linalg;
use crate::options::Options;
use crate::problem::bounds::clamp_controls_onto;
use crate::problem::counted::Counted;
use crate::problem::Noise;
use crate::problem::{Cost, Dynamics};
use crate::stages::backward_pass::Expected;
use crate::stages::noise::noise_merit;
use crate::workspace::Workspace;

/// Simulates the system from `x0` under a control law into `xs`
/// (`(N + 1) · n`) and `us` (`N · m`): at step k, `law(k, x[k], u[k])` may
/// write the control `u[k]` (it holds the old value). Returns the total
/// cost: −∞ if it fell without bound, +∞ if the trajectory or the cost
/// turned otherwise non-finite or left the model's domain (stopping there).
pub(crate) fn simulate<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    xs: &mut [f64],
    us: &mut [f64],
    mut law: impl FnMut(usize, &[f64], &mut [f64]),
) -> ModelResult<f64> {
    let (n, m) = (p.state_dim(), p.control_dim());
    xs[..n].copy_from_slice(p.x0);
    let mut cost = 0.0;
    for k in 0..p.horizon {
        let (head, tail) = xs.split_at_mut((k + 1) * n);
        let x = &head[k * n..];
        let u = &mut us[k * m..(k + 1) * m];
        law(k, x, u);
        let Some(l) = outside_domain(p.running(x, u, k))? else {
            return Ok(f64::INFINITY);
        };
        cost += l;
        if outside_domain(p.step(x, u, k, &mut tail[..n]))?.is_none()
            || tail[..n].iter().any(|v| !v.is_finite())
        {
            return Ok(f64::INFINITY);
        }
    }
    let Some(phi) = outside_domain(p.terminal(&xs[p.horizon * n..]))? else {
        return Ok(f64::INFINITY);
    };
    cost += phi;
    Ok(if cost.is_finite() || cost == f64::NEG_INFINITY {
        cost
    } else {
        f64::INFINITY
    })
}

/// The open-loop rollout of the controls `us` into `xs` ([`simulate`] with
/// the controls as they are).
pub(crate) fn rollout<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    us: &mut [f64],
    xs: &mut [f64],
) -> ModelResult<f64> {
    simulate(p, xs, us, |_, _, _| {})
}

/// Rolls out `u = ū + α k + K (x − x̄)` (clamped to the bounds,
/// [`clamp_controls_onto`]) on the
/// nonlinear system into `ws.xs_new`, `ws.us_new` ([`simulate`]); returns
/// the total cost, or +∞ if the trajectory turned non-finite.
pub(crate) fn forward_pass<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    ws: &mut Workspace,
    alpha: f64,
) -> ModelResult<f64> {
    let (n, m) = (ws.n, ws.m);
    let Workspace {
        xs,
        us,
        xs_new,
        us_new,
        gains,
        ff,
        dx,
        lower,
        upper,
        bounded,
        ..
    } = ws;
    simulate(p, xs_new, us_new, |k, x, u| {
        for i in 0..n {
            dx[i] = x[i] - xs[k * n + i];
        }
        for i in 0..m {
            u[i] = us[k * m + i] + alpha * ff[k * m + i];
        }
        linalg::add_matvec(u, &gains[k * m * n..(k + 1) * m * n], dx, m, n);
        if *bounded {
            clamp_controls_onto(lower, upper, u);
        }
    })
}

/// Outcome of [`line_search`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct LineSearch {
    /// Accepted step α, if any.
    pub alpha: Option<f64>,
    /// Whether a trial's cost was −∞ (the problem is unbounded below).
    pub unbounded: bool,
    /// Cost of the accepted candidate (in `ws.xs_new`, `ws.us_new`): its
    /// merit when the search measures one (iLQG's expected cost).
    pub cost: f64,
    /// The accepted candidate's own cost `J` (= `cost` without a merit).
    pub deterministic: f64,
    /// Predicted reduction of the accepted (or the full) step.
    pub expected: f64,
}

/// Backtracking line search over α = 1, ρ, ρ², … ≥ α_min, accepting the
/// first step whose actual reduction is positive and at least
/// `accept_ratio` times the predicted one. With `noise` it measures iLQG's
/// merit, the cost plus the noise's share of the expected cost
/// ([`noise_merit`]).
pub(crate) fn line_search<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    ws: &mut Workspace,
    cost: f64,
    expected: Expected,
    opts: &Options,
    noise: Option<&dyn Noise>,
) -> ModelResult<LineSearch> {
    let mut alpha = 1.0;
    while alpha >= opts.alpha_min {
        let deterministic = forward_pass(p, ws, alpha)?;
        let new_cost = match noise {
            Some(w) if deterministic.is_finite() => deterministic + noise_merit(w, ws, true)?,
            _ => deterministic,
        };
        if new_cost == f64::NEG_INFINITY {
            return Ok(LineSearch {
                alpha: None,
                unbounded: true,
                cost,
                deterministic: cost,
                expected: expected.reduction(alpha),
            });
        }
        let predicted = expected.reduction(alpha);
        let actual = cost - new_cost;
        if new_cost.is_finite() && actual > 0.0 && actual >= opts.accept_ratio * predicted {
            return Ok(LineSearch {
                alpha: Some(alpha),
                unbounded: false,
                cost: new_cost,
                deterministic,
                expected: predicted,
            });
        }
        alpha *= opts.alpha_factor;
    }
    Ok(LineSearch {
        alpha: None,
        unbounded: false,
        cost,
        deterministic: cost,
        expected: expected.reduction(1.0),
    })
}
