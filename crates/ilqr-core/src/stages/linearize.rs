//! Derivatives along the nominal trajectory — the linearisation of eq. (3)
//! and the cost's quadratic expansion — and the gradient of the total cost
//! with respect to the control sequence by the adjoint (costate) recursion.

use crate::error::ModelResult;
use crate::linalg;
use crate::problem::counted::Counted;
use crate::problem::{Cost, Dynamics, Hessians};
use crate::workspace::Workspace;

/// Fills `A[k]`, `B[k]` (eq. 3) — in one [`Dynamics::jacobians_along`]
/// call for all knots — and the cost derivatives at every knot of the
/// nominal trajectory `ws.xs`, `ws.us`; the first linearisation of a solve
/// also fixes its control scale ([`control_cost_scale`]).
pub(crate) fn linearize<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    ws: &mut Workspace,
) -> ModelResult<()> {
    let (n, m, knots) = (ws.n, ws.m, ws.horizon);
    // one call for all knots: a model may vectorize it or split it over threads
    p.jacobians_along(
        &ws.xs[..knots * n],
        &ws.us[..knots * m],
        &mut ws.a[..knots * n * n],
        &mut ws.b[..knots * n * m],
    )?;
    for k in 0..knots {
        p.running_derivatives(
            &ws.xs[k * n..(k + 1) * n],
            &ws.us[k * m..(k + 1) * m],
            k,
            &mut ws.lx[k * n..(k + 1) * n],
            &mut ws.lu[k * m..(k + 1) * m],
            Hessians {
                xx: &mut ws.lxx[k * n * n..(k + 1) * n * n],
                ux: &mut ws.lux[k * m * n..(k + 1) * m * n],
                uu: &mut ws.luu[k * m * m..(k + 1) * m * m],
            },
        )?;
    }
    p.terminal_derivatives(
        &ws.xs[knots * n..],
        &mut ws.lx[knots * n..],
        &mut ws.lxx[knots * n * n..],
    )?;
    if ws.control_scale.is_nan() {
        ws.control_scale = control_cost_scale(ws);
    }
    Ok(())
}

/// The scale of the control cost in the linearisation in `ws`: the mean
/// diagonal of `l_uu` over the knots, or 1 if that is not positive (no
/// control cost). It has the units of cost per control squared and scales
/// with the cost, so that the regularisation μ measured against it is
/// scale-free.
pub(crate) fn control_cost_scale(ws: &Workspace) -> f64 {
    let m = ws.m;
    let mut sum = 0.0;
    for luu in ws.luu.chunks_exact(m * m).take(ws.horizon) {
        sum += (0..m).map(|i| luu[i * m + i]).sum::<f64>();
    }
    let mean = sum / (m * ws.horizon).max(1) as f64;
    if mean.is_finite() && mean > 0.0 {
        mean
    } else {
        1.0
    }
}

/// Gradient of the total cost with respect to every control by the adjoint
/// recursion of the Maximum Principle ([`adjoint`]), written to `ws.grad`.
/// Returns the infinity norm of the gradient projected onto the bounds
/// ([`projected_norm`]).
pub(crate) fn adjoint_gradient(ws: &mut Workspace) -> f64 {
    adjoint(ws, |_, _| {});
    projected_norm(ws)
}

/// The adjoint recursion along the linearisation in `ws`: `λ_N = φ_x`,
/// `g_k = l_u + B_kᵀ λ_{k+1}`, `λ_k = l_x + A_kᵀ λ_{k+1}`; writes the
/// gradient `g` to `ws.grad` and shows each costate `λ_k`, k = N … 1, to
/// `costate(k, λ_k)`.
pub(crate) fn adjoint(ws: &mut Workspace, mut costate: impl FnMut(usize, &[f64])) {
    let (n, m, knots) = (ws.n, ws.m, ws.horizon);
    ws.costate.copy_from_slice(&ws.lx[knots * n..]);
    for k in (0..knots).rev() {
        costate(k + 1, &ws.costate);
        let g = &mut ws.grad[k * m..(k + 1) * m];
        g.copy_from_slice(&ws.lu[k * m..(k + 1) * m]);
        linalg::add_matvec_t(g, &ws.b[k * n * m..(k + 1) * n * m], &ws.costate, n, m);
        ws.costate_prev.copy_from_slice(&ws.lx[k * n..(k + 1) * n]);
        linalg::add_matvec_t(
            &mut ws.costate_prev,
            &ws.a[k * n * n..(k + 1) * n * n],
            &ws.costate,
            n,
            n,
        );
        std::mem::swap(&mut ws.costate, &mut ws.costate_prev);
    }
}

/// The projected gradient norm at `ws.us` ([`projected_norm_of`]).
pub(crate) fn projected_norm(ws: &Workspace) -> f64 {
    projected_norm_of(&ws.grad, &ws.us, ws)
}

/// Distance to a bound below which a control counts as on it, relative to
/// `max(1, |bound|)` ([`projected_norm_of`]).
pub(crate) const ON_BOUND: f64 = 1e-8;

/// The first-order criticality measure of bound-constrained minimisation:
/// the ∞-norm of the gradient `grad` at the controls `us`, each component
/// the gradient pushes toward a bound of `ws` discounted by
/// `min(1, d / δ)`, `d` its distance to that bound and
/// `δ = ON_BOUND · max(1, |bound|)`: a component on its bound and pushed
/// outward (blocked, `is_blocked`) counts 0, one within δ of it a fraction,
/// every other one in full. It vanishes exactly at a KKT point and is linear
/// in the gradient, so that it scales with the cost and nothing else (the
/// projected step `‖P(u − g) − u‖∞` compares a gradient with a distance,
/// quantities of different units). NaN if a component is NaN.
pub(crate) fn projected_norm_of(grad: &[f64], us: &[f64], ws: &Workspace) -> f64 {
    let (lower, upper) = (&ws.lower, &ws.upper);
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
