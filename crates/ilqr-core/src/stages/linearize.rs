//! Derivatives along the nominal trajectory — the linearisation of eq. (3)
//! and the cost's quadratic expansion — and the gradient of the total cost
//! with respect to the control sequence by the adjoint (costate) recursion.

use crate::counted::Counted;
use crate::error::ModelResult;
use crate::linalg;
use crate::problem::{Cost, Dynamics, Hessians};
use crate::workspace::{Adjoint, ControlBounds, Dims, Linearization, Trajectory};

/// Fills `A[k]`, `B[k]` (eq. 3) — in one [`Dynamics::jacobians_along`]
/// call for all knots — and the cost derivatives at every knot of the
/// nominal trajectory (the running cost's in one
/// [`Cost::running_derivatives_along`] call) `traj.xs`, `traj.us` into `lin`; the first
/// linearisation of a solve also fixes its control scale
/// ([`control_cost_scale`]).
pub(crate) fn linearize<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    dims: Dims,
    traj: &Trajectory,
    lin: &mut Linearization,
) -> ModelResult<()> {
    let Dims {
        n,
        m,
        horizon: knots,
    } = dims;
    let (xs, us) = (&traj.xs, &traj.us);
    // one call for all knots: a model may vectorize it or split it over threads
    p.jacobians_along(
        &xs[..knots * n],
        &us[..knots * m],
        &mut lin.a[..knots * n * n],
        &mut lin.b[..knots * n * m],
    )?;
    // likewise the running cost's derivatives
    p.running_derivatives_along(
        &xs[..knots * n],
        &us[..knots * m],
        &mut lin.lx[..knots * n],
        &mut lin.lu[..knots * m],
        Hessians {
            xx: &mut lin.lxx[..knots * n * n],
            ux: &mut lin.lux[..knots * m * n],
            uu: &mut lin.luu[..knots * m * m],
        },
    )?;
    p.terminal_derivatives(
        &xs[knots * n..],
        &mut lin.lx[knots * n..],
        &mut lin.lxx[knots * n * n..],
    )?;
    // if the solve asked for it; a non-finite one falls back on the exact
    lin.has_terminal_gauss_newton = lin.gauss_newton_wanted
        && p.terminal_gauss_newton_hessian(&xs[knots * n..], &mut lin.terminal_gauss_newton)?
        && crate::linalg::all_finite(&lin.terminal_gauss_newton);
    if lin.control_scale.is_nan() {
        lin.control_scale = control_cost_scale(dims, lin);
    }
    Ok(())
}

/// The scale of the control cost in the linearisation `lin`: the mean
/// diagonal of `l_uu` over the knots, or 1 if that is not positive (no
/// control cost). It has the units of cost per control squared and scales
/// with the cost, so that the regularisation μ measured against it is
/// scale-free.
pub(crate) fn control_cost_scale(dims: Dims, lin: &Linearization) -> f64 {
    let (m, horizon) = (dims.m, dims.horizon);
    let mut sum = 0.0;
    for luu in lin.luu.chunks_exact(m * m).take(horizon) {
        sum += (0..m).map(|i| luu[i * m + i]).sum::<f64>();
    }
    let mean = sum / (m * horizon).max(1) as f64;
    if mean.is_finite() && mean > 0.0 {
        mean
    } else {
        1.0
    }
}

/// The adjoint recursion along the linearisation `lin`: `λ_N = φ_x`,
/// `g_k = l_u + B_kᵀ λ_{k+1}`, `λ_k = l_x + A_kᵀ λ_{k+1}`; writes the
/// gradient `g` of the total cost with respect to every control to
/// `adj.grad` and shows each costate `λ_k`, k = N … 1, to `costate(k, λ_k)`.
pub(crate) fn adjoint(
    dims: Dims,
    lin: &Linearization,
    adj: &mut Adjoint,
    mut costate: impl FnMut(usize, &[f64]),
) {
    let Dims {
        n,
        m,
        horizon: knots,
    } = dims;
    adj.costate.copy_from_slice(&lin.lx[knots * n..]);
    for k in (0..knots).rev() {
        costate(k + 1, &adj.costate);
        let g = &mut adj.grad[k * m..(k + 1) * m];
        g.copy_from_slice(&lin.lu[k * m..(k + 1) * m]);
        linalg::add_matvec_t(g, &lin.b[k * n * m..(k + 1) * n * m], &adj.costate, n, m);
        adj.costate_prev
            .copy_from_slice(&lin.lx[k * n..(k + 1) * n]);
        linalg::add_matvec_t(
            &mut adj.costate_prev,
            &lin.a[k * n * n..(k + 1) * n * n],
            &adj.costate,
            n,
            n,
        );
        std::mem::swap(&mut adj.costate, &mut adj.costate_prev);
    }
}

/// Distance to a bound below which a control counts as on it, relative to
/// `max(1, |bound|)` ([`projected_norm`]).
pub(crate) const ON_BOUND: f64 = 1e-8;

/// The first-order criticality measure of bound-constrained minimisation:
/// the ∞-norm of the gradient `grad` at the controls `us`, each component
/// the gradient pushes toward a bound of `bounds` discounted by
/// `min(1, d / δ)`, `d` its distance to that bound and
/// `δ = ON_BOUND · max(1, |bound|)`: a component on its bound and pushed
/// outward (blocked, `is_blocked`) counts 0, one within δ of it a fraction,
/// every other one in full. It vanishes exactly at a KKT point and is linear
/// in the gradient, so that it scales with the cost and nothing else (the
/// projected step `‖P(u − g) − u‖∞` compares a gradient with a distance,
/// quantities of different units). NaN if a component is NaN.
pub(crate) fn projected_norm(grad: &[f64], us: &[f64], bounds: &ControlBounds) -> f64 {
    let (lower, upper) = (&bounds.lower, &bounds.upper);
    let m = lower.len();
    let mut norm = 0.0f64;
    for (i, (&g, &u)) in grad.iter().zip(us).enumerate() {
        let j = i % m;
        if g.is_nan() {
            return f64::NAN;
        }
        let bound = if g > 0.0 { lower[j] } else { upper[j] };
        let share = if bound.is_finite() {
            let room = (u - bound).abs();
            (room / (ON_BOUND * bound.abs().max(1.0))).min(1.0)
        } else {
            1.0
        };
        norm = norm.max(g.abs() * share);
    }
    norm
}
