//! The backward pass: the Riccati-like recursion of eq. (13)–(18),
//! generalised to any cost through its quadratic expansion (Gauss–Newton),
//! optionally with DDP's second-order dynamics terms, Levenberg–Marquardt
//! regularisation of `Q_uu` and a box QP for bounded controls.
//!
//! With `V_x`, `V_xx` the value function's expansion at step k + 1
//! (`S_{k+1}` and `v_{k+1}` of eq. 11):
//!
//! ```text
//! Q_x  = l_x  + Aᵀ V_x          Q_u  = l_u  + Bᵀ V_x
//! Q_xx = l_xx + Aᵀ V_xx A       Q_uu = l_uu + Bᵀ V_xx B    Q_ux = l_ux + Bᵀ V_xx A
//! k = −(Q_uu + μI)⁻¹ Q_u        K = −(Q_uu + μI)⁻¹ Q_ux     (eq. 12–15)
//! V_x  = Q_x  + Kᵀ Q_uu k + Kᵀ Q_u + Q_uxᵀ k                (eq. 17)
//! V_xx = Q_xx + Kᵀ Q_uu K + Kᵀ Q_ux + Q_uxᵀ K                (eq. 16)
//! ```
//!
//! For a quadratic cost (eq. 2) and μ = 0 this is exactly the paper's
//! recursion: `K` of eq. (13), and `k = −K_v v_{k+1} − K_u u_k`.

use crate::backward_fixed::backward_pass_fixed;
use crate::box_qp::box_qp;
use crate::cost::Cost;
use crate::dynamics::{Dynamics, Hessians};
use crate::error::ModelError;
use crate::finite_diff::symmetrize;
use crate::linalg;
use crate::problem::Problem;
use crate::solution::Evaluations;
use crate::workspace::Workspace;

/// The predicted cost change of a step α is `α dv1 + α² dv2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Expected {
    pub dv1: f64,
    pub dv2: f64,
}

impl Expected {
    /// Predicted cost *reduction* for step α (positive for descent).
    pub(crate) fn reduction(self, alpha: f64) -> f64 {
        -(alpha * self.dv1 + alpha * alpha * self.dv2)
    }
}

/// Why the backward pass failed.
#[derive(Debug)]
pub(crate) enum BackwardFailure {
    /// `Q_uu + μI` is not positive definite at this step.
    NotPositiveDefinite,
    /// User dynamics failed (DDP's second derivatives).
    Model(ModelError),
}

/// What the backward pass includes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BackwardConfig {
    /// Regularisation μ added to the diagonal of `Q_uu`.
    pub mu: f64,
    /// Add DDP's second-order dynamics terms.
    pub second_order: bool,
    /// Respect the control bounds through the box QP.
    pub use_bounds: bool,
}

/// Runs the backward pass over the linearisation in `ws`, writing the gains
/// `ws.gains`, `ws.ff`.
pub(crate) fn backward_pass<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    cfg: BackwardConfig,
    evals: &mut Evaluations,
) -> Result<Expected, BackwardFailure> {
    let (n, m, big_n) = (ws.n, ws.m, ws.horizon);
    let boxed = cfg.use_bounds && ws.bounded;
    if !boxed && !cfg.second_order {
        // fixed-size fast paths for the smallest systems (pendulum, arm)
        match (n, m) {
            (2, 1) => return backward_pass_fixed::<2, 1>(ws, cfg.mu),
            (4, 2) => return backward_pass_fixed::<4, 2>(ws, cfg.mu),
            _ => {}
        }
    }
    ws.vx.copy_from_slice(&ws.lx[big_n * n..]);
    ws.vxx.copy_from_slice(&ws.lxx[big_n * n * n..]);
    let mut exp = Expected { dv1: 0.0, dv2: 0.0 };
    for k in (0..big_n).rev() {
        let a = &ws.a[k * n * n..(k + 1) * n * n];
        let b = &ws.b[k * n * m..(k + 1) * n * m];
        // Q_x, Q_u
        ws.qx.copy_from_slice(&ws.lx[k * n..(k + 1) * n]);
        linalg::add_matvec_t(&mut ws.qx, a, &ws.vx, n, n);
        ws.qu.copy_from_slice(&ws.lu[k * m..(k + 1) * m]);
        linalg::add_matvec_t(&mut ws.qu, b, &ws.vx, n, m);
        // Q_xx, Q_ux, Q_uu
        linalg::matmul(&mut ws.va, &ws.vxx, a, n, n, n);
        linalg::matmul(&mut ws.vb, &ws.vxx, b, n, n, m);
        ws.qxx.copy_from_slice(&ws.lxx[k * n * n..(k + 1) * n * n]);
        linalg::add_matmul_tn(&mut ws.qxx, a, &ws.va, n, n, n);
        ws.qux.copy_from_slice(&ws.lux[k * m * n..(k + 1) * m * n]);
        linalg::add_matmul_tn(&mut ws.qux, b, &ws.va, n, m, n);
        ws.quu.copy_from_slice(&ws.luu[k * m * m..(k + 1) * m * m]);
        linalg::add_matmul_tn(&mut ws.quu, b, &ws.vb, n, m, m);
        if cfg.second_order {
            // DDP: + V_x · f_xx, V_x · f_ux, V_x · f_uu
            p.dynamics
                .second_derivatives(
                    &ws.xs[k * n..(k + 1) * n],
                    &ws.us[k * m..(k + 1) * m],
                    k,
                    &ws.vx,
                    Hessians {
                        xx: &mut ws.fxx,
                        ux: &mut ws.fux,
                        uu: &mut ws.fuu,
                    },
                )
                .map_err(BackwardFailure::Model)?;
            evals.second_derivatives += 1;
            for (q, f) in ws.qxx.iter_mut().zip(&ws.fxx) {
                *q += f;
            }
            for (q, f) in ws.qux.iter_mut().zip(&ws.fux) {
                *q += f;
            }
            for (q, f) in ws.quu.iter_mut().zip(&ws.fuu) {
                *q += f;
            }
        }
        symmetrize(&mut ws.quu, m);
        ws.quu_reg.copy_from_slice(&ws.quu);
        for i in 0..m {
            ws.quu_reg[i * m + i] += cfg.mu;
        }
        let kk = &mut ws.ff[k * m..(k + 1) * m];
        let gain = &mut ws.gains[k * m * n..(k + 1) * m * n];
        if boxed {
            let u = &ws.us[k * m..(k + 1) * m];
            for i in 0..m {
                ws.du_lo[i] = ws.lower[i] - u[i];
                ws.du_hi[i] = ws.upper[i] - u[i];
            }
            // warm start from the previous iteration's feedforward
            ws.tm.copy_from_slice(kk);
            box_qp(
                &mut ws.box_qp,
                &ws.quu_reg,
                &ws.qu,
                &ws.du_lo,
                &ws.du_hi,
                &ws.tm,
            )
            .map_err(|_| BackwardFailure::NotPositiveDefinite)?;
            kk.copy_from_slice(&ws.box_qp.x);
            // K: free rows −H_ff⁻¹ Q_ux,f; clamped rows 0
            gain.fill(0.0);
            let qp = &ws.box_qp;
            let nf = qp.n_free;
            for a_ in 0..nf {
                let i = qp.free_idx[a_];
                for (w, q) in ws.wmn[a_ * n..(a_ + 1) * n]
                    .iter_mut()
                    .zip(&ws.qux[i * n..(i + 1) * n])
                {
                    *w = -q;
                }
            }
            linalg::cholesky_solve_rows(&qp.chol[..nf * nf], nf, &mut ws.wmn[..nf * n], n);
            for a_ in 0..nf {
                let i = qp.free_idx[a_];
                gain[i * n..(i + 1) * n].copy_from_slice(&ws.wmn[a_ * n..(a_ + 1) * n]);
            }
        } else {
            linalg::cholesky(&mut ws.quu_reg, m)
                .map_err(|_| BackwardFailure::NotPositiveDefinite)?;
            for i in 0..m {
                kk[i] = -ws.qu[i];
            }
            linalg::cholesky_solve(&ws.quu_reg, m, kk);
            for (g, q) in gain.iter_mut().zip(&ws.qux) {
                *g = -q;
            }
            linalg::cholesky_solve_rows(&ws.quu_reg, m, gain, n);
        }
        // expected reduction terms
        let kk = &ws.ff[k * m..(k + 1) * m];
        let gain = &ws.gains[k * m * n..(k + 1) * m * n];
        // tm = Q_uu k
        ws.tm.fill(0.0);
        linalg::add_matvec(&mut ws.tm, &ws.quu, kk, m, m);
        exp.dv1 += linalg::dot(kk, &ws.qu);
        exp.dv2 += 0.5 * linalg::dot(kk, &ws.tm);
        // V_x = Q_x + Kᵀ (Q_uu k + Q_u) + Q_uxᵀ k
        for i in 0..m {
            ws.tm[i] += ws.qu[i];
        }
        ws.vx.copy_from_slice(&ws.qx);
        linalg::add_matvec_t(&mut ws.vx, gain, &ws.tm, m, n);
        linalg::add_matvec_t(&mut ws.vx, &ws.qux, kk, m, n);
        // V_xx = Q_xx + Kᵀ (Q_uu K + Q_ux) + Q_uxᵀ K
        linalg::matmul(&mut ws.wmn, &ws.quu, gain, m, m, n);
        for (w, q) in ws.wmn.iter_mut().zip(&ws.qux) {
            *w += q;
        }
        ws.vxx.copy_from_slice(&ws.qxx);
        linalg::add_matmul_tn(&mut ws.vxx, gain, &ws.wmn, m, n, n);
        linalg::add_matmul_tn(&mut ws.vxx, &ws.qux, gain, m, n, n);
        symmetrize(&mut ws.vxx, n);
    }
    Ok(exp)
}
