//! ODE: the Maximum Principle as a two-point boundary-value problem, the
//! paper's first baseline (there solved by Matlab's `bvp4c`).
//!
//! The unknowns are the states `x_1..x_N` and costates `λ_1..λ_N` on the
//! problem's own time grid. With the discrete Hamiltonian
//! `H_k(x, u, λ') = l(x, u, k) + λ'ᵀ f(x, u, k)`, the controls are
//! eliminated pointwise, `u_k = argmin_{lo ≤ u ≤ hi} H_k(x_k, u, λ_{k+1})`
//! (a closed form `u = clip(−R⁻¹ B_kᵀ λ_{k+1})` when `f` is affine in `u` and
//! the cost quadratic; a small bounded Newton solve otherwise), and the
//! boundary-value problem is
//!
//! ```text
//! x_{k+1} = f(x_k, u_k)                   (state equation,   x_0 given)
//! λ_k     = l_x(x_k, u_k) + A_kᵀ λ_{k+1}  (costate equation, λ_N = φ_x(x_N))
//! ```
//!
//! For explicit Euler this is exactly the symplectic-Euler collocation of
//! the continuous state–costate ODEs `ẋ = F`, `λ̇ = −∂H/∂x`; for other
//! discretizers it is their discrete Maximum Principle, so the solution is
//! the same optimum every other method converges to. All boundary
//! conditions and collocation equations are solved together by a damped
//! Newton method on the block-banded system (like `bvp4c`'s global
//! Newton), with the sensitivities of `u_k` from the implicit function
//! theorem. The controls are then evaluated on the discrete cost like
//! every other method's.

use std::time::Instant;

use crate::banded::BandedMatrix;
use crate::box_qp::{box_qp, BoxQp};
use crate::cost::Cost;
use crate::derivatives::{adjoint_gradient, linearize};
use crate::driver::{Driver, Outcome};
use crate::dynamics::{Dynamics, Hessians};
use crate::error::{Error, ModelResult};
use crate::linalg;
use crate::problem::Problem;
use crate::solution::{IterationRecord, ObserverAction, Status};
use crate::workspace::{clamp_controls, Workspace};

const MAX_INNER: usize = 30;
const MIN_STEP: f64 = 1.0 / 1024.0;

/// Buffers of the boundary-value solve (allocated once per solve).
struct Bvp {
    n: usize,
    m: usize,
    horizon: usize,
    /// Unknowns: `x_k` at `2n(k−1)`, `λ_k` at `2n(k−1) + n`, k = 1..N.
    y: Vec<f64>,
    y_trial: Vec<f64>,
    res: Vec<f64>,
    res_trial: Vec<f64>,
    /// Newton step and simplified Newton step.
    delta: Vec<f64>,
    simplified: Vec<f64>,
    /// Controls of the current unknowns, N m.
    u: Vec<f64>,
    /// Per step: `A_k`, `B_k`, `H_xx`, `H_ux`, `∂u/∂x_k`, `∂u/∂λ_{k+1}`.
    a: Vec<f64>,
    b: Vec<f64>,
    hxx: Vec<f64>,
    hux: Vec<f64>,
    dux: Vec<f64>,
    dul: Vec<f64>,
    /// Terminal Hessian `φ_xx`.
    phixx: Vec<f64>,
    // scratch
    lx: Vec<f64>,
    lu: Vec<f64>,
    lxx: Vec<f64>,
    lux: Vec<f64>,
    luu: Vec<f64>,
    fxx: Vec<f64>,
    fux: Vec<f64>,
    fuu: Vec<f64>,
    hu: Vec<f64>,
    huu: Vec<f64>,
    fx_next: Vec<f64>,
    du_lo: Vec<f64>,
    du_hi: Vec<f64>,
    zero_m: Vec<f64>,
    qp: BoxQp,
    chol: Vec<f64>,
    free_idx: Vec<usize>,
    rhs: Vec<f64>,
    jac: BandedMatrix,
}

impl Bvp {
    fn new(n: usize, m: usize, horizon: usize) -> Self {
        let z = |len: usize| vec![0.0; len];
        let size = 2 * n * horizon;
        Self {
            n,
            m,
            horizon,
            y: z(size),
            y_trial: z(size),
            res: z(size),
            res_trial: z(size),
            delta: z(size),
            simplified: z(size),
            u: z(horizon * m),
            a: z(horizon * n * n),
            b: z(horizon * n * m),
            hxx: z(horizon * n * n),
            hux: z(horizon * m * n),
            dux: z(horizon * m * n),
            dul: z(horizon * m * n),
            phixx: z(n * n),
            lx: z(n),
            lu: z(m),
            lxx: z(n * n),
            lux: z(m * n),
            luu: z(m * m),
            fxx: z(n * n),
            fux: z(m * n),
            fuu: z(m * m),
            hu: z(m),
            huu: z(m * m),
            fx_next: z(n),
            du_lo: z(m),
            du_hi: z(m),
            zero_m: z(m),
            qp: BoxQp::new(m),
            chol: z(m * m),
            free_idx: vec![0; m],
            rhs: z(m),
            jac: BandedMatrix::new(size, 3 * n - 1, 3 * n - 1),
        }
    }
}

fn xcol(n: usize, k: usize) -> usize {
    2 * n * (k - 1)
}
fn lcol(n: usize, k: usize) -> usize {
    2 * n * (k - 1) + n
}

/// Evaluates the residual norm of `bvp.y` (or `bvp.y_trial`); +∞ where the
/// unknowns leave the model's domain.
fn evaluate<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    bvp: &mut Bvp,
    ws: &Workspace,
    drv: &mut Driver<'_>,
    trial: bool,
) -> ModelResult<f64> {
    Ok(
        crate::error::outside_domain(evaluate_residual(p, bvp, ws, drv, trial))?
            .unwrap_or(f64::INFINITY),
    )
}

/// Evaluates the residual of the unknowns `y` (`bvp.y` or `bvp.y_trial`,
/// chosen by `trial`) into the matching residual buffer, updating the
/// controls (warm-started) and the derivative blocks for the Jacobian.
fn evaluate_residual<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    bvp: &mut Bvp,
    ws: &Workspace,
    drv: &mut Driver<'_>,
    trial: bool,
) -> ModelResult<f64> {
    let (n, m, big_n) = (bvp.n, bvp.m, bvp.horizon);
    let (y, res) = if trial {
        (&bvp.y_trial, &mut bvp.res_trial)
    } else {
        (&bvp.y, &mut bvp.res)
    };
    for k in 0..big_n {
        let x: &[f64] = if k == 0 {
            &p.x0
        } else {
            &y[xcol(n, k)..xcol(n, k) + n]
        };
        let lam_next = &y[lcol(n, k + 1)..lcol(n, k + 1) + n];
        let u = &mut bvp.u[k * m..(k + 1) * m];
        let a = &mut bvp.a[k * n * n..(k + 1) * n * n];
        let b = &mut bvp.b[k * n * m..(k + 1) * n * m];
        // u_k = argmin H_k(x_k, u, λ_{k+1}) by projected Newton steps
        if ws.bounded {
            clamp_controls(&ws.lower, &ws.upper, u);
        }
        let mut mu = 0.0;
        let mut inner = 0;
        loop {
            p.dynamics.jacobians(x, u, k, a, b)?;
            p.cost.running_derivatives(
                x,
                u,
                k,
                &mut bvp.lx,
                &mut bvp.lu,
                Hessians {
                    xx: &mut bvp.lxx,
                    ux: &mut bvp.lux,
                    uu: &mut bvp.luu,
                },
            )?;
            p.dynamics.second_derivatives(
                x,
                u,
                k,
                lam_next,
                Hessians {
                    xx: &mut bvp.fxx,
                    ux: &mut bvp.fux,
                    uu: &mut bvp.fuu,
                },
            )?;
            drv.evals.jacobians += 1;
            drv.evals.cost_derivatives += 1;
            drv.evals.second_derivatives += 1;
            bvp.hu.copy_from_slice(&bvp.lu);
            linalg::add_matvec_t(&mut bvp.hu, b, lam_next, n, m);
            for i in 0..m * m {
                bvp.huu[i] = bvp.luu[i] + bvp.fuu[i];
            }
            for i in 0..m {
                bvp.huu[i * m + i] += mu;
                bvp.du_lo[i] = ws.lower[i] - u[i];
                bvp.du_hi[i] = ws.upper[i] - u[i];
            }
            if box_qp(
                &mut bvp.qp,
                &bvp.huu,
                &bvp.hu,
                &bvp.du_lo,
                &bvp.du_hi,
                &bvp.zero_m,
            )
            .is_err()
            {
                let scale = bvp.huu.iter().fold(1e-12f64, |s, v| s.max(v.abs()));
                mu = (2.0 * mu).max(1e-8 * scale);
                continue;
            }
            for i in 0..m {
                bvp.huu[i * m + i] -= mu;
            }
            inner += 1;
            let step = bvp.qp.x.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let size = u.iter().fold(1.0f64, |s, v| s.max(v.abs()));
            if step <= 1e-13 * size || inner >= MAX_INNER {
                break;
            }
            for i in 0..m {
                u[i] += bvp.qp.x[i];
            }
            if ws.bounded {
                clamp_controls(&ws.lower, &ws.upper, u);
            }
            mu = 0.0;
        }
        // residual of the state equation: x_{k+1} − f(x_k, u_k)
        p.dynamics.step(x, u, k, &mut bvp.fx_next)?;
        drv.evals.dynamics += 1;
        let xn = &y[xcol(n, k + 1)..xcol(n, k + 1) + n];
        let r = 2 * n * k;
        for i in 0..n {
            res[r + i] = xn[i] - bvp.fx_next[i];
        }
        // residual of the costate equation: λ_k − l_x − A_kᵀ λ_{k+1}
        if k >= 1 {
            let r = 2 * n * k - n;
            let lam = &y[lcol(n, k)..lcol(n, k) + n];
            for i in 0..n {
                res[r + i] = lam[i] - bvp.lx[i];
            }
            for l in 0..n {
                for i in 0..n {
                    res[r + i] -= a[l * n + i] * lam_next[l];
                }
            }
        }
        // Hessian blocks and sensitivities of u_k
        let hxx = &mut bvp.hxx[k * n * n..(k + 1) * n * n];
        for i in 0..n * n {
            hxx[i] = bvp.lxx[i] + bvp.fxx[i];
        }
        let hux = &mut bvp.hux[k * m * n..(k + 1) * m * n];
        for i in 0..m * n {
            hux[i] = bvp.lux[i] + bvp.fux[i];
        }
        let dux = &mut bvp.dux[k * m * n..(k + 1) * m * n];
        let dul = &mut bvp.dul[k * m * n..(k + 1) * m * n];
        dux.fill(0.0);
        dul.fill(0.0);
        let mut nf = 0;
        for i in 0..m {
            let clamped = (u[i] <= ws.lower[i] && bvp.hu[i] >= 0.0)
                || (u[i] >= ws.upper[i] && bvp.hu[i] <= 0.0);
            if !clamped {
                bvp.free_idx[nf] = i;
                nf += 1;
            }
        }
        let mut reg = 0.0;
        loop {
            for r_ in 0..nf {
                for c in 0..nf {
                    bvp.chol[r_ * nf + c] = bvp.huu[bvp.free_idx[r_] * m + bvp.free_idx[c]];
                }
                bvp.chol[r_ * nf + r_] += reg;
            }
            if linalg::cholesky(&mut bvp.chol[..nf * nf], nf).is_ok() {
                break;
            }
            let scale = bvp.huu.iter().fold(1e-12f64, |s, v| s.max(v.abs()));
            reg = (2.0 * reg).max(1e-8 * scale);
        }
        // ∂u_F/∂x = −H_uu,FF⁻¹ H_ux,F ; ∂u_F/∂λ' = −H_uu,FF⁻¹ B_Fᵀ
        for j in 0..n {
            for r_ in 0..nf {
                bvp.rhs[r_] = hux[bvp.free_idx[r_] * n + j];
            }
            linalg::cholesky_solve(&bvp.chol[..nf * nf], nf, &mut bvp.rhs[..nf]);
            for r_ in 0..nf {
                dux[bvp.free_idx[r_] * n + j] = -bvp.rhs[r_];
            }
            for r_ in 0..nf {
                bvp.rhs[r_] = b[j * m + bvp.free_idx[r_]];
            }
            linalg::cholesky_solve(&bvp.chol[..nf * nf], nf, &mut bvp.rhs[..nf]);
            for r_ in 0..nf {
                dul[bvp.free_idx[r_] * n + j] = -bvp.rhs[r_];
            }
        }
    }
    // terminal condition: λ_N − φ_x(x_N)
    let xn = &y[xcol(n, big_n)..xcol(n, big_n) + n];
    p.cost
        .terminal_derivatives(xn, &mut bvp.lx, &mut bvp.phixx)?;
    drv.evals.cost_derivatives += 1;
    let r = 2 * n * big_n - n;
    for i in 0..n {
        res[r + i] = y[lcol(n, big_n) + i] - bvp.lx[i];
    }
    let norm2 = res.iter().map(|v| v * v).sum::<f64>();
    Ok(if norm2.is_finite() {
        norm2.sqrt()
    } else {
        f64::INFINITY
    })
}

fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Assembles and factors the Newton matrix at the blocks in `bvp`.
fn assemble(bvp: &mut Bvp) -> Result<(), crate::banded::Singular> {
    let (n, m, big_n) = (bvp.n, bvp.m, bvp.horizon);
    let jac = &mut bvp.jac;
    jac.clear();
    for k in 0..big_n {
        let a = &bvp.a[k * n * n..(k + 1) * n * n];
        let b = &bvp.b[k * n * m..(k + 1) * n * m];
        let hxx = &bvp.hxx[k * n * n..(k + 1) * n * n];
        let hux = &bvp.hux[k * m * n..(k + 1) * m * n];
        let dux = &bvp.dux[k * m * n..(k + 1) * m * n];
        let dul = &bvp.dul[k * m * n..(k + 1) * m * n];
        // R^x_k = x_{k+1} − f(x_k, u_k)
        let r = 2 * n * k;
        for i in 0..n {
            jac.add(r + i, xcol(n, k + 1) + i, 1.0);
            for j in 0..n {
                let mut bdl = 0.0;
                let mut bdx = 0.0;
                for l in 0..m {
                    bdl += b[i * m + l] * dul[l * n + j];
                    bdx += b[i * m + l] * dux[l * n + j];
                }
                jac.add(r + i, lcol(n, k + 1) + j, -bdl);
                if k >= 1 {
                    jac.add(r + i, xcol(n, k) + j, -(a[i * n + j] + bdx));
                }
            }
        }
        // R^λ_k = λ_k − H_x(x_k, u_k, λ_{k+1}), k ≥ 1
        if k >= 1 {
            let r = 2 * n * k - n;
            for i in 0..n {
                jac.add(r + i, lcol(n, k) + i, 1.0);
                for j in 0..n {
                    let mut hdx = 0.0;
                    let mut hdl = 0.0;
                    for l in 0..m {
                        hdx += hux[l * n + i] * dux[l * n + j];
                        hdl += hux[l * n + i] * dul[l * n + j];
                    }
                    jac.add(r + i, xcol(n, k) + j, -(hxx[i * n + j] + hdx));
                    jac.add(r + i, lcol(n, k + 1) + j, -(a[j * n + i] + hdl));
                }
            }
        }
    }
    let r = 2 * n * big_n - n;
    for i in 0..n {
        jac.add(r + i, lcol(n, big_n) + i, 1.0);
        for j in 0..n {
            jac.add(r + i, xcol(n, big_n) + j, -bvp.phixx[i * n + j]);
        }
    }
    jac.factor()
}

/// Rolls out the controls of the BVP iterate on the problem, linearises and
/// returns the cost and projected gradient norm (the common stopping tests).
fn monitor<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    bvp: &Bvp,
    drv: &mut Driver<'_>,
) -> ModelResult<(f64, f64)> {
    ws.us.copy_from_slice(&bvp.u);
    let cost = p.rollout_into(&ws.us, &mut ws.xs)?;
    drv.evals.dynamics += ws.horizon;
    drv.evals.cost += ws.horizon + 1;
    if !cost.is_finite() {
        return Ok((f64::INFINITY, f64::NAN));
    }
    linearize(p, ws, &mut drv.evals)?;
    Ok((cost, adjoint_gradient(ws)))
}

/// Runs the boundary-value method from the nominal trajectory in `ws`
/// (the initial guess: its states, and costates from the adjoint
/// recursion).
pub(crate) fn run<D: Dynamics, C: Cost>(
    p: &Problem<D, C>,
    ws: &mut Workspace,
    drv: &mut Driver<'_>,
) -> Result<Outcome, Error> {
    let opts = drv.opts;
    let (n, m, big_n) = (ws.n, ws.m, ws.horizon);
    let mut bvp = Bvp::new(n, m, big_n);
    // Initial guess: x from the rollout of u_init, and of two costate
    // guesses the one with the smaller residual — the adjoint of that
    // rollout (consistent with the cost's gradient at u_init), or λ = 0 (the
    // first Newton step then solves the LQ problem of the linearisation, as
    // ILQR's first iteration does; with the paper's small r the adjoint
    // guess can put u = argmin H far from anything reasonable).
    let t = Instant::now();
    linearize(p, ws, &mut drv.evals)?;
    ws.lam.copy_from_slice(&ws.lx[big_n * n..]);
    for k in (1..=big_n).rev() {
        bvp.y[xcol(n, k)..xcol(n, k) + n].copy_from_slice(&ws.xs[k * n..(k + 1) * n]);
        bvp.y[lcol(n, k)..lcol(n, k) + n].copy_from_slice(&ws.lam);
        ws.lam2.copy_from_slice(&ws.lx[(k - 1) * n..k * n]);
        linalg::add_matvec_t(
            &mut ws.lam2,
            &ws.a[(k - 1) * n * n..k * n * n],
            &ws.lam,
            n,
            n,
        );
        std::mem::swap(&mut ws.lam, &mut ws.lam2);
    }
    bvp.u.copy_from_slice(&ws.us);
    let r_adjoint = evaluate(p, &mut bvp, ws, drv, false)?;
    bvp.y_trial.copy_from_slice(&bvp.y);
    for k in 1..=big_n {
        bvp.y_trial[lcol(n, k)..lcol(n, k) + n].fill(0.0);
    }
    bvp.u.copy_from_slice(&ws.us);
    let r_zero = evaluate(p, &mut bvp, ws, drv, true)?;
    let mut rnorm = if r_zero < r_adjoint {
        std::mem::swap(&mut bvp.y, &mut bvp.y_trial);
        std::mem::swap(&mut bvp.res, &mut bvp.res_trial);
        r_zero
    } else {
        bvp.u.copy_from_slice(&ws.us);
        evaluate(p, &mut bvp, ws, drv, false)?
    };
    let (mut cost, mut gnorm) = monitor(p, ws, &bvp, drv)?;
    let mut t_deriv = t.elapsed().as_secs_f64();

    ws.us_best.copy_from_slice(&bvp.u);
    let mut iterations = 0;
    let mut pending = None;
    let status = loop {
        // (the gradient test counts only once a Newton step was taken: the
        // initial controls u(x, λ = 0) may be a stationary point of the
        // cost while the boundary-value residual is not small)
        let stop = if rnorm.is_finite() {
            drv.stop_test(pending.take(), gnorm, iterations > 0, iterations)
        } else {
            Some(Status::NonFinite)
        };
        if let Some(s) = stop {
            break s;
        }
        iterations += 1;
        let t = Instant::now();
        if assemble(&mut bvp).is_err() {
            break Status::Diverged;
        }
        for (d, r) in bvp.delta.iter_mut().zip(&bvp.res) {
            *d = -r;
        }
        bvp.jac.solve(&mut bvp.delta);
        let t_back = t.elapsed().as_secs_f64();
        // damped Newton with Deuflhard's natural monotonicity test: the
        // simplified step J⁻¹ R(y + α δ) must shrink, which is invariant to
        // the scaling of the equations and unknowns
        let t = Instant::now();
        let step_norm = norm2(&bvp.delta);
        let mut alpha = 1.0;
        let mut accepted = None;
        while alpha >= MIN_STEP {
            for i in 0..bvp.y.len() {
                bvp.y_trial[i] = bvp.y[i] + alpha * bvp.delta[i];
            }
            let r = evaluate(p, &mut bvp, ws, drv, true)?;
            if r.is_finite() {
                bvp.simplified.copy_from_slice(&bvp.res_trial);
                bvp.jac.solve(&mut bvp.simplified);
                if norm2(&bvp.simplified) <= (1.0 - 0.25 * alpha) * step_norm {
                    accepted = Some(r);
                    break;
                }
            }
            alpha *= 0.5;
        }
        let t_fwd = t.elapsed().as_secs_f64();
        let Some(r) = accepted else {
            bvp.u.copy_from_slice(&ws.us_best);
            drv.record(IterationRecord {
                time_derivatives: t_deriv,
                time_backward: t_back,
                time_forward: t_fwd,
                ..Driver::rejected(iterations, cost, gnorm)
            });
            break Status::NoDescent;
        };
        std::mem::swap(&mut bvp.y, &mut bvp.y_trial);
        std::mem::swap(&mut bvp.res, &mut bvp.res_trial);
        rnorm = r;
        ws.us_best.copy_from_slice(&bvp.u);
        let t = Instant::now();
        let old_g = gnorm;
        let old_cost = cost;
        (cost, gnorm) = monitor(p, ws, &bvp, drv)?;
        t_deriv = t.elapsed().as_secs_f64();
        if alpha == 1.0 && (old_cost - cost).abs() <= opts.cost_tol * old_cost.abs() {
            pending = Some(Status::ConvergedCost);
        }
        let rec = IterationRecord {
            iteration: iterations,
            cost,
            expected_reduction: f64::NAN,
            actual_reduction: old_cost - cost,
            regularization: 0.0,
            step: alpha,
            accepted: true,
            gradient_norm: old_g,
            time_derivatives: t_deriv,
            time_backward: t_back,
            time_forward: t_fwd,
        };
        if drv.record(rec) == ObserverAction::Stop {
            break Status::Stopped;
        }
    };
    // the returned iterate: the accepted controls, rolled out
    ws.us.copy_from_slice(&ws.us_best);
    cost = p.rollout_into(&ws.us, &mut ws.xs)?;
    Ok(Outcome {
        status,
        cost,
        iterations,
        gradient_norm: gnorm,
    })
}
