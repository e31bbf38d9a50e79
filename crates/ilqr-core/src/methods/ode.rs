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

use crate::counted::Counted;
use crate::driver::{Algorithm, Context, Direction, End, Step};
use crate::error::{outside_domain, Error, ModelResult};
use crate::linalg;
use crate::linalg::banded::BandedMatrix;
use crate::lq::box_qp::{box_qp, BoxQp};
use crate::problem::bounds::clamp_controls;
use crate::problem::{Cost, Dynamics, Hessians};
use crate::solution::Status;
use crate::stages::backward_pass::feedback_gains;
use crate::stages::forward_pass::rollout;
use crate::stages::linearize::adjoint;
use crate::stages::regularization::{Regularization, Schedule};
use crate::workspace::{ControlBounds, Dims, Workspace};

/// Newton steps of the pointwise minimisation of the Hamiltonian.
const MAX_INNER: usize = 30;
/// Smallest damping factor of the Newton step.
const MIN_STEP: f64 = 1.0 / 1024.0;

/// The boundary-value solve's buffers, made once per solver.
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
    blocks: Blocks,
    point: Point,
    jac: BandedMatrix,
}

/// Per-knot results of a residual evaluation, for the Newton matrix.
struct Blocks {
    /// Controls `u_k` of the unknowns, N m.
    u: Vec<f64>,
    /// `A_k`, `B_k`, `H_xx`, `H_ux`, `∂u/∂x_k`, `∂u/∂λ_{k+1}` per knot.
    a: Vec<f64>,
    b: Vec<f64>,
    hxx: Vec<f64>,
    hux: Vec<f64>,
    dux: Vec<f64>,
    dul: Vec<f64>,
    /// Terminal Hessian `φ_xx`.
    phixx: Vec<f64>,
}

/// One knot's derivatives of the cost and of `λ'ᵀ f`, `H_u`, `H_uu`, and
/// the box QP of the Hamiltonian's minimisation.
struct Point {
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
    huu_reg: Vec<f64>,
    x_next: Vec<f64>,
    du_lo: Vec<f64>,
    du_hi: Vec<f64>,
    zero_m: Vec<f64>,
    qp: BoxQp,
    rhs: Vec<f64>,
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
            blocks: Blocks {
                u: z(horizon * m),
                a: z(horizon * n * n),
                b: z(horizon * n * m),
                hxx: z(horizon * n * n),
                hux: z(horizon * m * n),
                dux: z(horizon * m * n),
                dul: z(horizon * m * n),
                phixx: z(n * n),
            },
            point: Point {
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
                huu_reg: z(m * m),
                x_next: z(n),
                du_lo: z(m),
                du_hi: z(m),
                zero_m: z(m),
                qp: BoxQp::new(m),
                rhs: z(m),
            },
            jac: BandedMatrix::new(size, 3 * n - 1, 3 * n - 1),
        }
    }

    /// The residual norm of the iterate's unknowns `y` (or of the trial's
    /// `y_trial`) into `res` (or `res_trial`), updating the controls
    /// (warm-started) and the blocks; +∞ where the unknowns leave the
    /// model's domain or a Hamiltonian cannot be minimised.
    fn evaluate<D: Dynamics, C: Cost>(
        &mut self,
        p: &Counted<'_, D, C>,
        bounds: &ControlBounds,
        trial: bool,
    ) -> ModelResult<f64> {
        let (y, res) = if trial {
            (&self.y_trial, &mut self.res_trial)
        } else {
            (&self.y, &mut self.res)
        };
        let dims = Dims {
            n: self.n,
            m: self.m,
            horizon: self.horizon,
        };
        let r = residual(p, &mut self.blocks, &mut self.point, dims, bounds, y, res);
        Ok(outside_domain(r)?.unwrap_or(f64::INFINITY))
    }
}

/// Column of `x_k` among the unknowns.
fn xcol(n: usize, k: usize) -> usize {
    2 * n * (k - 1)
}
/// Column of `λ_k` among the unknowns.
fn lcol(n: usize, k: usize) -> usize {
    2 * n * (k - 1) + n
}

/// `u ← argmin_{lo ≤ u ≤ hi} H_k(x, u, λ')` by projected Newton steps from
/// `u`, leaving the derivatives at the final `u` in `pt`, `a`, `b` (and in
/// `pt.qp` its free set and the Cholesky factor of `H_uu` on it); false if
/// `H_uu` cannot be regularised to positive definite.
#[allow(clippy::too_many_arguments)]
fn minimize_hamiltonian<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    pt: &mut Point,
    bounds: &ControlBounds,
    k: usize,
    x: &[f64],
    lam_next: &[f64],
    u: &mut [f64],
    a: &mut [f64],
    b: &mut [f64],
) -> ModelResult<bool> {
    let (n, m) = (x.len(), u.len());
    clamp_controls(&bounds.lower, &bounds.upper, u);
    let mut last_step = f64::INFINITY;
    for inner in 1.. {
        p.jacobians(x, u, k, a, b)?;
        let hess = Hessians {
            xx: &mut pt.lxx,
            ux: &mut pt.lux,
            uu: &mut pt.luu,
        };
        p.running_derivatives(x, u, k, &mut pt.lx, &mut pt.lu, hess)?;
        let hess = Hessians {
            xx: &mut pt.fxx,
            ux: &mut pt.fux,
            uu: &mut pt.fuu,
        };
        p.second_derivatives(x, u, k, lam_next, hess)?;
        pt.hu.copy_from_slice(&pt.lu);
        linalg::add_matvec_t(&mut pt.hu, b, lam_next, n, m);
        for i in 0..m * m {
            pt.huu[i] = pt.luu[i] + pt.fuu[i];
        }
        for i in 0..m {
            pt.du_lo[i] = bounds.lower[i] - u[i];
            pt.du_hi[i] = bounds.upper[i] - u[i];
        }
        // the Newton step of H in u on the box, with H_uu + μI
        let scale = pt.huu.iter().fold(1e-12f64, |s, v| s.max(v.abs()));
        let mut reg =
            Regularization::new(0.0, 1e-8 * scale, 1e10 * scale, 2.0, Schedule::Geometric);
        loop {
            pt.huu_reg.copy_from_slice(&pt.huu);
            for i in 0..m {
                pt.huu_reg[i * m + i] += reg.mu;
            }
            let hu = &pt.hu;
            if box_qp(
                &mut pt.qp,
                &pt.huu_reg,
                hu,
                &pt.du_lo,
                &pt.du_hi,
                &pt.zero_m,
            )
            .is_ok()
            {
                break;
            }
            if !reg.increase() {
                return Ok(false);
            }
        }
        let step = pt.qp.x.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        let size = u.iter().fold(1.0f64, |s, v| s.max(v.abs()));
        // converged, or no longer converging (Newton steps that stop
        // shrinking: the derivatives' own noise, finite differences say)
        if step <= 1e-13 * size || inner >= MAX_INNER || (inner > 3 && step >= 0.5 * last_step) {
            break;
        }
        last_step = step;
        for i in 0..m {
            u[i] += pt.qp.x[i];
        }
        clamp_controls(&bounds.lower, &bounds.upper, u);
    }
    Ok(true)
}

/// The residual of the unknowns `y` into `res`; see [`Bvp::evaluate`].
fn residual<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    blk: &mut Blocks,
    pt: &mut Point,
    dims: Dims,
    bounds: &ControlBounds,
    y: &[f64],
    res: &mut [f64],
) -> ModelResult<f64> {
    let Dims {
        n,
        m,
        horizon: knots,
    } = dims;
    for k in 0..knots {
        let x: &[f64] = if k == 0 {
            p.x0
        } else {
            &y[xcol(n, k)..xcol(n, k) + n]
        };
        let lam_next = &y[lcol(n, k + 1)..lcol(n, k + 1) + n];
        let u = &mut blk.u[k * m..(k + 1) * m];
        let a = &mut blk.a[k * n * n..(k + 1) * n * n];
        let b = &mut blk.b[k * n * m..(k + 1) * n * m];
        if !minimize_hamiltonian(p, pt, bounds, k, x, lam_next, u, a, b)? {
            return Ok(f64::INFINITY);
        }
        // residual of the state equation: x_{k+1} − f(x_k, u_k)
        p.step(x, u, k, &mut pt.x_next)?;
        let xn = &y[xcol(n, k + 1)..xcol(n, k + 1) + n];
        let r = 2 * n * k;
        for i in 0..n {
            res[r + i] = xn[i] - pt.x_next[i];
        }
        // residual of the costate equation: λ_k − l_x − A_kᵀ λ_{k+1}
        if k >= 1 {
            let r = 2 * n * k - n;
            let lam = &y[lcol(n, k)..lcol(n, k) + n];
            for i in 0..n {
                res[r + i] = lam[i] - pt.lx[i];
            }
            for l in 0..n {
                for i in 0..n {
                    res[r + i] -= a[l * n + i] * lam_next[l];
                }
            }
        }
        // Hessian blocks and sensitivities of u_k
        let hxx = &mut blk.hxx[k * n * n..(k + 1) * n * n];
        for i in 0..n * n {
            hxx[i] = pt.lxx[i] + pt.fxx[i];
        }
        let hux = &mut blk.hux[k * m * n..(k + 1) * m * n];
        for i in 0..m * n {
            hux[i] = pt.lux[i] + pt.fux[i];
        }
        let dux = &mut blk.dux[k * m * n..(k + 1) * m * n];
        let dul = &mut blk.dul[k * m * n..(k + 1) * m * n];
        dux.fill(0.0);
        dul.fill(0.0);
        // on the box QP's free set F (H_uu,FF factored in qp.chol):
        // ∂u_F/∂x = −H_uu,FF⁻¹ H_ux,F ; ∂u_F/∂λ' = −H_uu,FF⁻¹ B_Fᵀ
        let qp = &pt.qp;
        let nf = qp.n_free;
        let chol = &qp.chol[..nf * nf];
        for j in 0..n {
            for r in 0..nf {
                pt.rhs[r] = hux[qp.free_idx[r] * n + j];
            }
            linalg::cholesky_solve(chol, nf, &mut pt.rhs[..nf]);
            for r in 0..nf {
                dux[qp.free_idx[r] * n + j] = -pt.rhs[r];
            }
            for r in 0..nf {
                pt.rhs[r] = b[j * m + qp.free_idx[r]];
            }
            linalg::cholesky_solve(chol, nf, &mut pt.rhs[..nf]);
            for r in 0..nf {
                dul[qp.free_idx[r] * n + j] = -pt.rhs[r];
            }
        }
    }
    // terminal condition: λ_N − φ_x(x_N)
    let xn = &y[xcol(n, knots)..xcol(n, knots) + n];
    p.terminal_derivatives(xn, &mut pt.lx, &mut blk.phixx)?;
    let r = 2 * n * knots - n;
    for i in 0..n {
        res[r + i] = y[lcol(n, knots) + i] - pt.lx[i];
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

/// Assembles and factors the Newton matrix at the blocks in `bvp`, with
/// the costates in the units of the states (see [`costate_scale`]).
fn assemble(bvp: &mut Bvp) -> Result<(), crate::linalg::banded::Singular> {
    let (n, m, knots) = (bvp.n, bvp.m, bvp.horizon);
    let (jac, blk) = (&mut bvp.jac, &bvp.blocks);
    jac.clear();
    // the largest entries of the costate equations in the states' columns
    // and of the state equations in the costates' columns
    let (mut costate_x, mut state_lambda) = (0.0f64, 0.0f64);
    for k in 0..knots {
        let a = &blk.a[k * n * n..(k + 1) * n * n];
        let b = &blk.b[k * n * m..(k + 1) * n * m];
        let hxx = &blk.hxx[k * n * n..(k + 1) * n * n];
        let hux = &blk.hux[k * m * n..(k + 1) * m * n];
        let dux = &blk.dux[k * m * n..(k + 1) * m * n];
        let dul = &blk.dul[k * m * n..(k + 1) * m * n];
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
                state_lambda = state_lambda.max(bdl.abs());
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
                    let v = hxx[i * n + j] + hdx;
                    jac.add(r + i, xcol(n, k) + j, -v);
                    costate_x = costate_x.max(v.abs());
                    jac.add(r + i, lcol(n, k + 1) + j, -(a[j * n + i] + hdl));
                }
            }
        }
    }
    let r = 2 * n * knots - n;
    for i in 0..n {
        jac.add(r + i, lcol(n, knots) + i, 1.0);
        for j in 0..n {
            let v = blk.phixx[i * n + j];
            jac.add(r + i, xcol(n, knots) + j, -v);
            costate_x = costate_x.max(v.abs());
        }
    }
    let c = costate_scale(costate_x, state_lambda);
    for k in 1..=knots {
        // the costates' rows (λ_k's equation, k = 1..N, at λ_k's column)
        // and columns
        for i in lcol(n, k)..lcol(n, k) + n {
            jac.set_scaling(i, 1.0 / c, c);
        }
    }
    jac.factor()
}

/// The scale `c` of the costates `λ = c λ̃` that makes the Newton system
/// independent of the cost's scale: λ = ∂J/∂x carries the cost's units, so
/// the costate equations' entries in the states' columns (`H_xx`, `φ_xx`)
/// grow with the cost and the state equations' entries in the costates'
/// columns (`B ∂u/∂λ'`, with `∂u/∂λ' = −H_uu⁻¹ Bᵀ`) shrink with it. `c` is
/// the power of two nearest their geometric mean, which balances the two
/// (a cost 1e12 times larger gives a `c` 1e12 times larger and the same
/// scaled matrix up to a factor of two); 1 if either block is zero (a
/// cost without state terms, every control on a bound) or not finite.
fn costate_scale(costate_x: f64, state_lambda: f64) -> f64 {
    let usable = |v: f64| v.is_finite() && v > 0.0;
    if !(usable(costate_x) && usable(state_lambda)) {
        return 1.0;
    }
    let e = ((costate_x.log2() - state_lambda.log2()) / 2.0).round();
    e.clamp(-1000.0, 1000.0).exp2()
}

/// The boundary-value method and its iterate.
pub(crate) struct Ode {
    bvp: Bvp,
    /// Controls of the accepted unknowns.
    u_current: Vec<f64>,
    /// The best controls seen (the initial ones or an accepted iterate's)
    /// and their cost: what the method returns.
    u_best: Vec<f64>,
    best: f64,
    /// Residual norm of the accepted unknowns.
    rnorm: f64,
    /// Projected gradient norm of the cost at `u_current`.
    gradient_norm: f64,
}

impl Ode {
    /// The boundary-value solve's buffers (about 20 n² + 12 n + 5 n m + m
    /// values per knot, sized for the horizon) and the iterate's controls.
    pub(crate) fn new(ws: &Workspace) -> Result<Self, Error> {
        let Dims { n, m, horizon } = ws.dims;
        super::check_memory(ws, 18 * n * n + 12 * n + 2 * n * n + 5 * n * m + m)?;
        Ok(Self {
            bvp: Bvp::new(n, m, horizon),
            u_current: vec![0.0; horizon * m],
            u_best: vec![0.0; horizon * m],
            best: f64::INFINITY,
            rnorm: f64::INFINITY,
            gradient_norm: f64::NAN,
        })
    }

    /// Rolls out the controls of the BVP iterate on the problem, linearises
    /// and returns the cost (and sets the projected gradient norm): the
    /// common stopping tests are taken on these.
    fn monitor<D: Dynamics, C: Cost>(
        &mut self,
        cx: &mut Context<'_, '_, D, C>,
    ) -> ModelResult<f64> {
        let traj = &mut cx.ws.traj;
        traj.us.copy_from_slice(&self.bvp.blocks.u);
        let cost = rollout(cx.p, &mut traj.us, &mut traj.xs)?;
        if cost.is_finite() {
            self.gradient_norm = cx.linearize()?;
        }
        Ok(cost)
    }
}

impl<D: Dynamics, C: Cost> Algorithm<D, C> for Ode {
    /// The initial guess: x from the rollout of the initial controls, and
    /// of two costate guesses the one with the smaller residual — the
    /// adjoint of that rollout (consistent with the cost's gradient there),
    /// or λ = 0 (the first Newton step then solves the LQ problem of the
    /// linearisation, as ILQR's first iteration does; with the paper's small
    /// r the adjoint guess can put u = argmin H far from anything
    /// reasonable). The iterate stays the initial controls until the first
    /// Newton step is accepted.
    fn start(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64, _: bool) -> Result<f64, Error> {
        let Dims {
            n, horizon: knots, ..
        } = cx.ws.dims;
        self.u_best.copy_from_slice(&cx.ws.traj.us);
        self.best = cost;
        self.u_current.copy_from_slice(&cx.ws.traj.us);
        self.gradient_norm = cx.linearize()?;
        let bvp = &mut self.bvp;
        let ws = &mut *cx.ws;
        for k in 1..=knots {
            bvp.y[xcol(n, k)..xcol(n, k) + n].copy_from_slice(&ws.traj.xs[k * n..(k + 1) * n]);
        }
        adjoint(ws.dims, &ws.lin, &mut ws.adjoint, |k, lam| {
            bvp.y[lcol(n, k)..lcol(n, k) + n].copy_from_slice(lam);
        });
        let (us, bounds) = (&ws.traj.us, &ws.bounds);
        bvp.blocks.u.copy_from_slice(us);
        let r_adjoint = bvp.evaluate(cx.p, bounds, false)?;
        bvp.y_trial.copy_from_slice(&bvp.y);
        for k in 1..=knots {
            bvp.y_trial[lcol(n, k)..lcol(n, k) + n].fill(0.0);
        }
        bvp.blocks.u.copy_from_slice(us);
        let r_zero = bvp.evaluate(cx.p, bounds, true)?;
        self.rnorm = if r_zero < r_adjoint {
            std::mem::swap(&mut bvp.y, &mut bvp.y_trial);
            std::mem::swap(&mut bvp.res, &mut bvp.res_trial);
            r_zero
        } else {
            bvp.blocks.u.copy_from_slice(us);
            bvp.evaluate(cx.p, bounds, false)?
        };
        Ok(cost)
    }

    /// The Newton step `δ = −J⁻¹ R` of the boundary-value system.
    fn direction(&mut self, _: &mut Context<'_, '_, D, C>, _: f64) -> Result<Direction, Error> {
        let mut dir = Direction::at(self.gradient_norm);
        let bvp = &mut self.bvp;
        if !self.rnorm.is_finite() {
            dir.failure = Some(Status::NonFinite);
        } else if assemble(bvp).is_err() {
            dir.failure = Some(Status::Diverged);
        } else {
            for (d, r) in bvp.delta.iter_mut().zip(&bvp.res) {
                *d = -r;
            }
            bvp.jac.solve(&mut bvp.delta);
        }
        Ok(dir)
    }

    /// Damped Newton with Deuflhard's natural monotonicity test: the
    /// simplified step `J⁻¹ R(y + α δ)` must shrink, which is invariant to
    /// the scaling of the equations and unknowns.
    fn step(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64) -> Result<Step, Error> {
        let bvp = &mut self.bvp;
        let step_norm = norm2(&bvp.delta);
        let mut alpha = 1.0;
        let mut accepted = None;
        while alpha >= MIN_STEP {
            for i in 0..bvp.y.len() {
                bvp.y_trial[i] = bvp.y[i] + alpha * bvp.delta[i];
            }
            let r = bvp.evaluate(cx.p, &cx.ws.bounds, true)?;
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
        let Some(r) = accepted else {
            bvp.blocks.u.copy_from_slice(&self.u_current);
            return Ok(Step::rejected(cost, 0.0, Some(Status::NoDescent)));
        };
        std::mem::swap(&mut bvp.y, &mut bvp.y_trial);
        std::mem::swap(&mut bvp.res, &mut bvp.res_trial);
        self.rnorm = r;
        let new_cost = self.monitor(cx)?;
        if new_cost == f64::NEG_INFINITY {
            return Ok(Step::rejected(cost, 0.0, Some(Status::Unbounded)));
        }
        if !new_cost.is_finite() {
            // the controls of the boundary-value iterate do not roll out
            return Ok(Step::rejected(cost, 0.0, Some(Status::NonFinite)));
        }
        self.u_current.copy_from_slice(&self.bvp.blocks.u);
        if new_cost < self.best {
            self.best = new_cost;
            self.u_best.copy_from_slice(&self.u_current);
        }
        let mut step = Step::accepted(new_cost, alpha, f64::NAN);
        step.cost_test = alpha == 1.0;
        Ok(step)
    }

    /// The best controls seen (the boundary-value iterates need not lower
    /// the cost), rolled out, with their gradient and feedback gains from
    /// one ILQR backward pass.
    fn finish(&mut self, cx: &mut Context<'_, '_, D, C>, end: End) -> Result<End, Error> {
        let traj = &mut cx.ws.traj;
        traj.us.copy_from_slice(&self.u_best);
        let cost = rollout(cx.p, &mut traj.us, &mut traj.xs)?;
        let gradient_norm = cx.linearize()?;
        feedback_gains(cx.p, cx.ws, cx.opts)?;
        Ok(End {
            cost,
            gradient_norm,
            ..end
        })
    }
}
