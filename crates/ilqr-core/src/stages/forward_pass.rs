//! Forward passes on the nonlinear system: the open-loop [`rollout`], the
//! closed-loop [`forward_pass`] around the nominal, and the backtracking
//! [`line_search`] over it.

use crate::counted::Counted;
use crate::error::{outside_domain, ModelError, ModelResult};
use crate::linalg;
use crate::lq::{ExpectedReduction, Policy};
use crate::options::Options;
use crate::problem::bounds::clamp_controls_onto;
use crate::problem::{ClosedLoop, Cost, Dynamics};
use crate::solution::{NonFiniteAt, NonFiniteSource};
use crate::workspace::{ControlBounds, Trajectory};

/// Simulates the system from `x0` under a control law into `xs`
/// (`(N + 1) · n`) and `us` (`N · m`): at step k, `law(k, x[k], u[k])` may
/// write the control `u[k]` (it holds the old value). Returns the total
/// cost: −∞ if it fell without bound, +∞ if the trajectory or the cost
/// turned otherwise non-finite or left the model's domain (stopping there).
pub(crate) fn simulate<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    xs: &mut [f64],
    us: &mut [f64],
    law: impl FnMut(usize, &[f64], &mut [f64]),
) -> ModelResult<f64> {
    Ok(simulate_at(p, xs, us, Some(law))?.unwrap_or(f64::INFINITY))
}

/// A control law of [`simulate`] as a function pointer.
type Law = fn(usize, &[f64], &mut [f64]);

/// [`simulate`], with where it stopped: `Err` names the function and the
/// knot of the first value that was NaN, +∞ or outside the model's domain
/// (`Ok(+∞)` if only the sum overflowed). Without a `law` the trajectory
/// is already rolled out ([`crate::problem::Dynamics::closed_loop_rollout`]):
/// only its cost is summed and its states checked.
fn simulate_at<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    xs: &mut [f64],
    us: &mut [f64],
    mut law: Option<impl FnMut(usize, &[f64], &mut [f64])>,
) -> ModelResult<Result<f64, NonFiniteAt>> {
    let (n, m) = (p.state_dim(), p.control_dim());
    let at = |source, knot| Ok(Err(NonFiniteAt { source, knot }));
    let bad = |v: f64| v.is_nan() || v == f64::INFINITY;
    xs[..n].copy_from_slice(p.x0);
    if law.is_none() && linalg::all_finite(xs) {
        // rolled out in one call: its cost in one call too, if the cost
        // gives one (a non-finite one is looked for knot by knot)
        if let Some(total) = p.trajectory_cost(xs, us)? {
            if !bad(total) {
                return Ok(Ok(total));
            }
        }
    }
    let mut cost = 0.0;
    for k in 0..p.horizon {
        let (head, tail) = xs.split_at_mut((k + 1) * n);
        let x = &head[k * n..];
        let u = &mut us[k * m..(k + 1) * m];
        if let Some(law) = law.as_mut() {
            law(k, x, u);
        }
        match outside_domain(p.running(x, u, k))? {
            Some(l) if !bad(l) => cost += l,
            _ => return at(NonFiniteSource::RunningCost, k),
        }
        let stepped = match law {
            Some(_) => outside_domain(p.step(x, u, k, &mut tail[..n]))?.is_some(),
            None => true,
        };
        if !stepped || tail[..n].iter().any(|v| !v.is_finite()) {
            return at(NonFiniteSource::Dynamics, k);
        }
    }
    match outside_domain(p.terminal(&xs[p.horizon * n..]))? {
        Some(phi) if !bad(phi) => cost += phi,
        _ => return at(NonFiniteSource::TerminalCost, p.horizon),
    }
    Ok(Ok(if cost.is_finite() || cost == f64::NEG_INFINITY {
        cost
    } else {
        f64::INFINITY
    }))
}

/// Where the open-loop rollout of `us` (into `xs`) meets its first
/// non-finite value, if it does.
pub(crate) fn first_non_finite<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    us: &mut [f64],
    xs: &mut [f64],
) -> ModelResult<Option<NonFiniteAt>> {
    Ok(simulate_at(p, xs, us, Some(|_: usize, _: &[f64], _: &mut [f64]| {}))?.err())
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
/// [`clamp_controls_onto`]) on the nonlinear system from the nominal
/// `traj.xs`, `traj.us` into the candidate `traj.xs_new`, `traj.us_new`
/// ([`simulate`]), `dx` (n) holding `x − x̄`; returns the total cost, or +∞
/// if the trajectory turned non-finite.
pub(crate) fn forward_pass<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    traj: &mut Trajectory,
    policy: &Policy,
    bounds: &ControlBounds,
    dx: &mut [f64],
    alpha: f64,
) -> ModelResult<f64> {
    let (n, m) = (p.state_dim(), p.control_dim());
    let Trajectory {
        xs,
        us,
        xs_new,
        us_new,
    } = traj;
    let (gains, ff) = (&policy.gains, &policy.feedforward);
    let law = ClosedLoop {
        first: 0,
        x0: p.x0,
        xs,
        us,
        feedforward: ff,
        gains,
        alpha,
        bounds: bounds
            .bounded
            .then_some((&bounds.lower[..], &bounds.upper[..])),
    };
    if p.closed_loop_rollout(&law, xs_new, us_new)? {
        if let Some((lower, upper)) = law.bounds {
            check_within(lower, upper, us_new)?;
        }
        let rolled_out: Option<Law> = None;
        return Ok(simulate_at(p, xs_new, us_new, rolled_out)?.unwrap_or(f64::INFINITY));
    }
    simulate(p, xs_new, us_new, |k, x, u| {
        for i in 0..n {
            dx[i] = x[i] - xs[k * n + i];
        }
        for i in 0..m {
            u[i] = us[k * m + i] + alpha * ff[k * m + i];
        }
        linalg::add_matvec(u, &gains[k * m * n..(k + 1) * m * n], dx, m, n);
        if bounds.bounded {
            clamp_controls_onto(&bounds.lower, &bounds.upper, u);
        }
    })
}

/// That a rolled-out trial's finite controls (N · m) lie within the bounds
/// (m each): a rollout that did not clamp them is a model error, never a
/// solution outside its bounds (a NaN is left to the cost, which rejects
/// the trial).
fn check_within(lower: &[f64], upper: &[f64], us: &[f64]) -> ModelResult<()> {
    let m = lower.len();
    for (i, &v) in us.iter().enumerate() {
        let (lo, hi) = (lower[i % m], upper[i % m]);
        if v.is_finite() && !(lo <= v && v <= hi) {
            return Err(ModelError::msg(format!(
                "closed_loop_rollout: control {} at knot {} is {v}, outside its bounds \
                 [{lo}, {hi}] (a rollout must clamp the law onto the bounds)",
                i % m,
                i / m
            )));
        }
    }
    Ok(())
}

/// Outcome of [`line_search`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct LineSearch {
    /// Accepted step α, if any.
    pub alpha: Option<f64>,
    /// Whether a trial's cost was −∞ (the problem is unbounded below).
    pub unbounded: bool,
    /// Cost of the accepted candidate (in `traj.xs_new`, `traj.us_new`):
    /// its merit when the search measures one (iLQG's expected cost).
    pub cost: f64,
    /// The accepted candidate's own cost `J` (= `cost` without a merit).
    pub deterministic: f64,
    /// Predicted reduction of the accepted (or the full) step.
    pub expected: f64,
}

/// The parts of the workspace a line search works on: the trajectory
/// (whose candidate it writes), the policy, the bounds and a state
/// deviation (n).
pub(crate) struct SearchParts<'a> {
    pub traj: &'a mut Trajectory,
    pub policy: &'a Policy,
    pub bounds: &'a ControlBounds,
    pub dx: &'a mut [f64],
}

/// A merit of a candidate in place of its cost, from the trajectory whose
/// candidate it is and the candidate's cost (iLQG's expected cost,
/// [`crate::stages::noise`]).
pub(crate) type Merit<'a> = &'a mut dyn FnMut(&Trajectory, f64) -> ModelResult<f64>;

/// Backtracking line search over α = 1, ρ, ρ², … ≥ α_min, accepting the
/// first step whose actual reduction is positive and at least
/// `accept_ratio` times the predicted one. With a `merit` it measures the
/// merit instead of the cost (iLQG's expected cost).
pub(crate) fn line_search<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    parts: SearchParts<'_>,
    cost: f64,
    expected: ExpectedReduction,
    opts: &Options,
    mut merit: Option<Merit<'_>>,
) -> ModelResult<LineSearch> {
    let SearchParts {
        traj,
        policy,
        bounds,
        dx,
    } = parts;
    let mut alpha = 1.0;
    while alpha >= opts.alpha_min {
        let deterministic = forward_pass(p, traj, policy, bounds, dx, alpha)?;
        let new_cost = match merit.as_mut() {
            Some(merit) if deterministic.is_finite() => merit(traj, deterministic)?,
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
