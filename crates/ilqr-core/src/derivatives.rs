//! Derivatives along the nominal trajectory (eq. 3 and the cost's quadratic
//! expansion), and the gradient of the total cost with respect to the
//! control sequence by the adjoint (costate) recursion.

use crate::cost::Cost;
use crate::dynamics::{Dynamics, Hessians};
use crate::error::ModelResult;
use crate::linalg;
use crate::problem::Problem;
use crate::solution::Evaluations;
use crate::workspace::Workspace;

/// Fills `A[k]`, `B[k]` and the cost derivatives at every knot of the
/// nominal trajectory `ws.xs`, `ws.us`.
pub(crate) fn linearize<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    evals: &mut Evaluations,
) -> ModelResult<()> {
    let (n, m, big_n) = (ws.n, ws.m, ws.horizon);
    for k in 0..big_n {
        let x = &ws.xs[k * n..(k + 1) * n];
        let u = &ws.us[k * m..(k + 1) * m];
        p.dynamics.jacobians(
            x,
            u,
            k,
            &mut ws.a[k * n * n..(k + 1) * n * n],
            &mut ws.b[k * n * m..(k + 1) * n * m],
        )?;
        p.cost.running_derivatives(
            x,
            u,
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
    p.cost.terminal_derivatives(
        &ws.xs[big_n * n..],
        &mut ws.lx[big_n * n..],
        &mut ws.lxx[big_n * n * n..],
    )?;
    evals.jacobians += big_n;
    evals.cost_derivatives += big_n + 1;
    Ok(())
}

/// Gradient of the total cost with respect to every control by the adjoint
/// recursion of the Maximum Principle, `λ_N = φ_x`,
/// `g_k = l_u + B_kᵀ λ_{k+1}`, `λ_k = l_x + A_kᵀ λ_{k+1}`, written to
/// `ws.grad`. Returns the infinity norm of the gradient projected onto the
/// bounds (components at a bound whose gradient points outward count 0).
pub(crate) fn adjoint_gradient(ws: &mut Workspace) -> f64 {
    let (n, m, big_n) = (ws.n, ws.m, ws.horizon);
    ws.lam.copy_from_slice(&ws.lx[big_n * n..]);
    for k in (0..big_n).rev() {
        let g = &mut ws.grad[k * m..(k + 1) * m];
        g.copy_from_slice(&ws.lu[k * m..(k + 1) * m]);
        linalg::add_matvec_t(g, &ws.b[k * n * m..(k + 1) * n * m], &ws.lam, n, m);
        ws.lam2.copy_from_slice(&ws.lx[k * n..(k + 1) * n]);
        linalg::add_matvec_t(
            &mut ws.lam2,
            &ws.a[k * n * n..(k + 1) * n * n],
            &ws.lam,
            n,
            n,
        );
        std::mem::swap(&mut ws.lam, &mut ws.lam2);
    }
    projected_norm(ws)
}

/// Infinity norm of `ws.grad` projected onto the bounds at `ws.us`.
pub(crate) fn projected_norm(ws: &Workspace) -> f64 {
    let m = ws.m;
    let mut norm = 0.0f64;
    for (i, (g, u)) in ws.grad.iter().zip(&ws.us).enumerate() {
        let j = i % m;
        let blocked = (*u <= ws.lower[j] && *g > 0.0) || (*u >= ws.upper[j] && *g < 0.0);
        if !blocked {
            norm = norm.max(g.abs());
        }
    }
    norm
}
