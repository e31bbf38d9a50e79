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

use crate::error::{Error, ModelError};
use crate::linalg;
use crate::problem::counted::Counted;
use crate::problem::finite_diff::symmetrize;
use crate::problem::{Cost, Dynamics, Hessians};
use crate::stages::backward_fixed::backward_pass_fixed;
use crate::stages::box_qp::box_qp;
use crate::stages::regularization::Regularization;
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
    /// The Q-function's expansion is not finite (NaN or infinite
    /// derivatives).
    NonFinite,
    /// User dynamics failed (DDP's second derivatives).
    Model(ModelError),
}

/// Which expansion of the dynamics the Q-function uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Expansion {
    /// First order (Gauss–Newton): ILQR.
    GaussNewton,
    /// Second order, adding `V_x · f_xx`, `V_x · f_ux`, `V_x · f_uu`: DDP.
    SecondOrder,
}

/// What the backward pass includes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BackwardConfig {
    /// Regularisation μ added to the diagonal of `Q_uu`.
    pub mu: f64,
    /// The dynamics' expansion.
    pub expansion: Expansion,
    /// Respect the control bounds through the box QP (else ignore them).
    pub use_bounds: bool,
    /// Add iLQG's noise terms from `ws.noise` ([`super::noise`]): `Q_u +=
    /// Σᵢ Cᵢᵀ V_xx cᵢ`, `Q_uu += Σᵢ Cᵢᵀ V_xx Cᵢ`, and their expected cost
    /// `½ Σᵢ cᵢᵀ V_xx cᵢ` into `ws.noise.cost`.
    pub noise: bool,
}

/// Runs the backward pass over the linearisation in `ws`, writing the gains
/// `ws.gains`, `ws.ff`.
pub(crate) fn backward_pass<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    ws: &mut Workspace,
    cfg: BackwardConfig,
) -> Result<Expected, BackwardFailure> {
    let (n, m, knots) = (ws.n, ws.m, ws.horizon);
    let boxed = cfg.use_bounds && ws.bounded;
    let second_order = cfg.expansion == Expansion::SecondOrder;
    let noise = cfg.noise && ws.noise.p > 0;
    if !boxed && !second_order && !noise {
        // fixed-size fast paths for the smallest systems (pendulum, arm)
        match (n, m) {
            (2, 1) => return backward_pass_fixed::<2, 1>(ws, cfg.mu),
            (4, 2) => return backward_pass_fixed::<4, 2>(ws, cfg.mu),
            _ => {}
        }
    }
    ws.vx.copy_from_slice(&ws.lx[knots * n..]);
    ws.vxx.copy_from_slice(&ws.lxx[knots * n * n..]);
    let mut exp = Expected { dv1: 0.0, dv2: 0.0 };
    ws.noise.cost = 0.0;
    for k in (0..knots).rev() {
        let a = &ws.a[k * n * n..(k + 1) * n * n];
        let b = &ws.b[k * n * m..(k + 1) * n * m];
        // Q_x, Q_u
        ws.qx.copy_from_slice(&ws.lx[k * n..(k + 1) * n]);
        linalg::add_matvec_t(&mut ws.qx, a, &ws.vx, n, n);
        ws.qu.copy_from_slice(&ws.lu[k * m..(k + 1) * m]);
        linalg::add_matvec_t(&mut ws.qu, b, &ws.vx, n, m);
        // Q_xx, Q_ux, Q_uu
        linalg::matmul(&mut ws.vxx_a, &ws.vxx, a, n, n, n);
        linalg::matmul(&mut ws.vxx_b, &ws.vxx, b, n, n, m);
        ws.qxx.copy_from_slice(&ws.lxx[k * n * n..(k + 1) * n * n]);
        linalg::add_matmul_tn(&mut ws.qxx, a, &ws.vxx_a, n, n, n);
        ws.qux.copy_from_slice(&ws.lux[k * m * n..(k + 1) * m * n]);
        linalg::add_matmul_tn(&mut ws.qux, b, &ws.vxx_a, n, m, n);
        ws.quu.copy_from_slice(&ws.luu[k * m * m..(k + 1) * m * m]);
        linalg::add_matmul_tn(&mut ws.quu, b, &ws.vxx_b, n, m, m);
        if noise {
            // iLQG (Todorov & Li 2005): the noise's control-dependent terms
            // with S = V_xx of the next step, kept for the merit
            let nb = &mut ws.noise;
            let p = nb.p;
            nb.s_next[k * n * n..(k + 1) * n * n].copy_from_slice(&ws.vxx);
            for i in 0..p {
                let c = &nb.c[(k * p + i) * n..(k * p + i + 1) * n];
                let cu = &nb.cu[(k * p + i) * n * m..(k * p + i + 1) * n * m];
                nb.vc.fill(0.0);
                linalg::add_matvec(&mut nb.vc, &ws.vxx, c, n, n);
                nb.cost += 0.5 * linalg::dot(c, &nb.vc);
                linalg::add_matvec_t(&mut ws.qu, cu, &nb.vc, n, m);
                linalg::matmul(&mut nb.vcu, &ws.vxx, cu, n, n, m);
                linalg::add_matmul_tn(&mut ws.quu, cu, &nb.vcu, n, m, m);
            }
        }
        if second_order {
            // DDP: + V_x · f_xx, V_x · f_ux, V_x · f_uu
            p.second_derivatives(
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
        // a NaN in Q_uu would read as indefinite; elsewhere it reaches the
        // value function or the gains, checked once after the sweep
        if !linalg::all_finite(&ws.quu) {
            return Err(BackwardFailure::NonFinite);
        }
        symmetrize(&mut ws.quu, m);
        ws.quu_reg.copy_from_slice(&ws.quu);
        for i in 0..m {
            ws.quu_reg[i * m + i] += cfg.mu;
        }
        let ff = &mut ws.ff[k * m..(k + 1) * m];
        let gain = &mut ws.gains[k * m * n..(k + 1) * m * n];
        if boxed {
            let u = &ws.us[k * m..(k + 1) * m];
            for i in 0..m {
                ws.du_lo[i] = ws.lower[i] - u[i];
                ws.du_hi[i] = ws.upper[i] - u[i];
            }
            // warm start from the previous iteration's feedforward
            ws.tmp_m.copy_from_slice(ff);
            box_qp(
                &mut ws.box_qp,
                &ws.quu_reg,
                &ws.qu,
                &ws.du_lo,
                &ws.du_hi,
                &ws.tmp_m,
            )
            .map_err(|_| BackwardFailure::NotPositiveDefinite)?;
            ff.copy_from_slice(&ws.box_qp.x);
            // K: free rows −H_ff⁻¹ Q_ux,f; clamped rows 0
            gain.fill(0.0);
            let qp = &ws.box_qp;
            let nf = qp.n_free;
            for r in 0..nf {
                let i = qp.free_idx[r];
                for (w, q) in ws.tmp_mn[r * n..(r + 1) * n]
                    .iter_mut()
                    .zip(&ws.qux[i * n..(i + 1) * n])
                {
                    *w = -q;
                }
            }
            linalg::cholesky_solve_rows(&qp.chol[..nf * nf], nf, &mut ws.tmp_mn[..nf * n], n);
            for r in 0..nf {
                let i = qp.free_idx[r];
                gain[i * n..(i + 1) * n].copy_from_slice(&ws.tmp_mn[r * n..(r + 1) * n]);
            }
        } else {
            linalg::cholesky(&mut ws.quu_reg, m)
                .map_err(|_| BackwardFailure::NotPositiveDefinite)?;
            // [k K] = −(Q_uu + μI)⁻¹ [Q_u Q_ux] in one solve
            let w = n + 1;
            for i in 0..m {
                let row = &mut ws.rhs[i * w..(i + 1) * w];
                row[0] = -ws.qu[i];
                for (r, q) in row[1..].iter_mut().zip(&ws.qux[i * n..(i + 1) * n]) {
                    *r = -q;
                }
            }
            linalg::cholesky_solve_rows(&ws.quu_reg, m, &mut ws.rhs, w);
            for i in 0..m {
                ff[i] = ws.rhs[i * w];
                gain[i * n..(i + 1) * n].copy_from_slice(&ws.rhs[i * w + 1..(i + 1) * w]);
            }
        }
        // expected reduction terms
        let ff = &ws.ff[k * m..(k + 1) * m];
        let gain = &ws.gains[k * m * n..(k + 1) * m * n];
        // tmp_m = Q_uu k
        ws.tmp_m.fill(0.0);
        linalg::add_matvec(&mut ws.tmp_m, &ws.quu, ff, m, m);
        exp.dv1 += linalg::dot(ff, &ws.qu);
        exp.dv2 += 0.5 * linalg::dot(ff, &ws.tmp_m);
        // V_x = Q_x + Kᵀ (Q_uu k + Q_u) + Q_uxᵀ k
        for i in 0..m {
            ws.tmp_m[i] += ws.qu[i];
        }
        ws.vx.copy_from_slice(&ws.qx);
        linalg::add_matvec_t(&mut ws.vx, gain, &ws.tmp_m, m, n);
        linalg::add_matvec_t(&mut ws.vx, &ws.qux, ff, m, n);
        // V_xx = Q_xx + Kᵀ (Q_uu K + Q_ux) + Q_uxᵀ K
        linalg::matmul(&mut ws.tmp_mn, &ws.quu, gain, m, m, n);
        for (w, q) in ws.tmp_mn.iter_mut().zip(&ws.qux) {
            *w += q;
        }
        ws.vxx.copy_from_slice(&ws.qxx);
        linalg::add_matmul_tn(&mut ws.vxx, gain, &ws.tmp_mn, m, n, n);
        linalg::add_matmul_tn(&mut ws.vxx, &ws.qux, gain, m, n, n);
        symmetrize(&mut ws.vxx, n);
    }
    let finite = linalg::all_finite;
    if !(finite(&ws.vx) && finite(&ws.vxx) && finite(&ws.gains) && finite(&ws.ff)) {
        return Err(BackwardFailure::NonFinite);
    }
    Ok(exp)
}

/// What [`regularized_backward_pass`] found.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Regularized {
    /// Gains for every step, and their predicted reduction.
    Done(Expected),
    /// `Q_uu + μI` stayed indefinite up to the largest μ.
    Indefinite,
    /// The Q-function's expansion is not finite.
    NonFinite,
}

/// The backward pass with regularisation retries: raises μ until every
/// `Q_uu + μ s I` is positive definite (`s` the scale of
/// [`Regularization::added`]), or μ exceeds its maximum.
pub(crate) fn regularized_backward_pass<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    ws: &mut Workspace,
    reg: &mut Regularization,
    expansion: Expansion,
    noise: bool,
) -> Result<Regularized, Error> {
    loop {
        let cfg = BackwardConfig {
            mu: reg.added(),
            expansion,
            use_bounds: true,
            noise,
        };
        match backward_pass(p, ws, cfg) {
            Ok(e) => return Ok(Regularized::Done(e)),
            Err(BackwardFailure::Model(e)) => return Err(e.into()),
            Err(BackwardFailure::NonFinite) => return Ok(Regularized::NonFinite),
            Err(BackwardFailure::NotPositiveDefinite) => {
                if !reg.increase() {
                    return Ok(Regularized::Indefinite);
                }
            }
        }
    }
}

/// Feedback gains for methods that produce none (CGD, ODE): one ILQR
/// backward pass at the nominal in `ws` (zeros if it cannot be
/// regularised).
pub(crate) fn feedback_gains<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    ws: &mut Workspace,
    opts: &crate::options::Options,
) -> Result<(), Error> {
    crate::stages::linearize::linearize(p, ws)?;
    ws.ff.fill(0.0);
    let mut reg = Regularization::from_options(opts);
    reg.relative_to_control_cost(ws);
    if !matches!(
        regularized_backward_pass(p, ws, &mut reg, Expansion::GaussNewton, false)?,
        Regularized::Done(_)
    ) {
        ws.gains.fill(0.0);
        ws.ff.fill(0.0);
    }
    Ok(())
}
