//! The backward pass of ILQR and its relatives: the LQ subproblem of the
//! linearisation (eq. 4) solved by [`crate::lq`]'s Riccati recursion, with
//! the terms each method adds at every knot — DDP's second-order dynamics
//! terms ([`SecondOrderTerms`]), iLQG's noise terms
//! ([`NoiseTerms`](crate::stages::noise::NoiseTerms)) — the control bounds
//! as a box around the nominal controls, and Levenberg–Marquardt
//! regularisation of `Q_uu`.

use crate::counted::Counted;
use crate::error::{Error, ModelResult};
use crate::lq::riccati::{backward_pass_with, KnotTerms, Next};
use crate::lq::{ExpectedReduction, QFunction};
use crate::problem::{Cost, Dynamics, Hessians};
use crate::stages::linearize::linearize;
use crate::stages::noise::NoiseTerms;
use crate::stages::regularization::Regularization;
use crate::workspace::{Dims, SecondOrder, Workspace};

pub(crate) use crate::lq::Failure as BackwardFailure;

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
    /// Add iLQG's noise terms from `ws.noise`
    /// ([`NoiseTerms`](crate::stages::noise::NoiseTerms)).
    pub noise: bool,
}

/// DDP's terms of the Q-function at one knot: the dynamics' second
/// derivatives contracted with `V_x` of the next step, `Q_xx += V_x · f_xx`,
/// `Q_ux += V_x · f_ux`, `Q_uu += V_x · f_uu`, at the nominal `xs`, `us`.
pub(crate) struct SecondOrderTerms<'a, 'p, D, C> {
    p: &'a Counted<'p, D, C>,
    dims: Dims,
    xs: &'a [f64],
    us: &'a [f64],
    out: &'a mut SecondOrder,
}

impl<D: Dynamics, C: Cost> KnotTerms for SecondOrderTerms<'_, '_, D, C> {
    #[inline(always)]
    fn active(&self) -> bool {
        true
    }

    #[inline(always)]
    fn add(&mut self, k: usize, next: Next<'_>, q: &mut QFunction) -> ModelResult<()> {
        let Dims { n, m, .. } = self.dims;
        let out = &mut *self.out;
        self.p.second_derivatives(
            &self.xs[k * n..(k + 1) * n],
            &self.us[k * m..(k + 1) * m],
            k,
            next.vx,
            Hessians {
                xx: &mut out.fxx,
                ux: &mut out.fux,
                uu: &mut out.fuu,
            },
        )?;
        for (q, f) in q.qxx.iter_mut().zip(&out.fxx) {
            *q += f;
        }
        for (q, f) in q.qux.iter_mut().zip(&out.fux) {
            *q += f;
        }
        for (q, f) in q.quu.iter_mut().zip(&out.fuu) {
            *q += f;
        }
        Ok(())
    }
}

/// Runs the backward pass over the linearisation in `ws`, writing the
/// policy `ws.policy` and its value function `ws.value`: the LQ subproblem
/// with the noise terms, then the second-order terms, as `cfg` asks.
pub(crate) fn backward_pass<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    ws: &mut Workspace,
    cfg: BackwardConfig,
) -> Result<ExpectedReduction, BackwardFailure> {
    let Workspace {
        dims,
        traj,
        lin,
        policy,
        value,
        riccati,
        bounds,
        second,
        noise,
        ..
    } = ws;
    let control_box = if cfg.use_bounds {
        bounds.around(&traj.us)
    } else {
        None
    };
    // the Gauss–Newton expansion takes the cost's Gauss–Newton terminal
    // Hessian where it has one, swapped in for the pass and back after it
    let swap = cfg.expansion == Expansion::GaussNewton && lin.has_terminal_gauss_newton;
    let terminal = dims.horizon * dims.n * dims.n;
    if swap {
        lin.lxx[terminal..].swap_with_slice(&mut lin.terminal_gauss_newton);
    }
    let lq = lin.lq(*dims, control_box);
    let noise_terms = (cfg.noise && noise.p > 0).then(|| NoiseTerms::new(*dims, noise));
    let second_terms = (cfg.expansion == Expansion::SecondOrder).then(|| SecondOrderTerms {
        p,
        dims: *dims,
        xs: &traj.xs,
        us: &traj.us,
        out: second,
    });
    let mut terms = (noise_terms, second_terms);
    let result = backward_pass_with(&lq, cfg.mu, riccati, policy, value, &mut terms);
    if swap {
        lin.lxx[terminal..].swap_with_slice(&mut lin.terminal_gauss_newton);
    }
    result
}

/// What [`regularized_backward_pass`] found.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Regularized {
    /// Gains for every step, and their predicted reduction.
    Done(ExpectedReduction),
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
            Err(BackwardFailure::NotPositiveDefinite { .. }) => {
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
    linearize(p, ws.dims, &ws.traj, &mut ws.lin)?;
    ws.policy.feedforward.fill(0.0);
    let mut reg = Regularization::from_options(opts);
    reg.relative_to_control_cost(ws.lin.control_scale);
    if !matches!(
        regularized_backward_pass(p, ws, &mut reg, Expansion::GaussNewton, false)?,
        Regularized::Done(_)
    ) {
        ws.policy.clear();
    }
    Ok(())
}

/// iLQG's objective pass: the Gauss–Newton backward pass with the noise
/// terms and **no** regularisation (μ = 0) at the nominal in `ws`, whose
/// value Hessians `S*` (left in `ws.value`) and noise share (`ws.noise.cost`)
/// define the expected cost of the nominal under its unregularised gains —
/// a function of the nominal alone, whatever μ the step was computed with.
/// With `keep_policy` the policy in `ws` (the regularised pass's step) is
/// kept in `ws.kept_policy` (sized at the first call) and restored;
/// otherwise the pass's own gains are left there. Returns false if
/// `Q_uu` is not positive definite (or not finite) without
/// regularisation — a non-convex cost —, after re-running the pass of
/// `fallback` (the regularised pass that succeeded), whose value function
/// and policy are then those in `ws`. The gains of the value function
/// left in `ws` (the unregularised ones, or the fallback's) are copied to
/// `gains_out` if given.
pub(crate) fn objective_pass<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    ws: &mut Workspace,
    keep_policy: bool,
    fallback: BackwardConfig,
    gains_out: Option<&mut [f64]>,
) -> Result<bool, Error> {
    if keep_policy {
        let kept = &mut ws.kept_policy;
        kept.clear();
        kept.extend_from_slice(&ws.policy.gains);
        kept.extend_from_slice(&ws.policy.feedforward);
    }
    let cfg = BackwardConfig {
        mu: 0.0,
        expansion: Expansion::GaussNewton,
        use_bounds: true,
        noise: true,
    };
    match backward_pass(p, ws, cfg) {
        Ok(_) => {
            if let Some(out) = gains_out {
                out.copy_from_slice(&ws.policy.gains);
            }
            if keep_policy {
                let g = ws.policy.gains.len();
                ws.policy.gains.copy_from_slice(&ws.kept_policy[..g]);
                ws.policy.feedforward.copy_from_slice(&ws.kept_policy[g..]);
            }
            Ok(true)
        }
        Err(BackwardFailure::Model(e)) => Err(e.into()),
        Err(BackwardFailure::NotPositiveDefinite { .. } | BackwardFailure::NonFinite) => {
            match backward_pass(p, ws, fallback) {
                Ok(_) => {
                    if let Some(out) = gains_out {
                        out.copy_from_slice(&ws.policy.gains);
                    }
                    Ok(false)
                }
                Err(BackwardFailure::Model(e)) => Err(e.into()),
                // the pass succeeded with these inputs a moment ago
                Err(_) => Ok(false),
            }
        }
    }
}

/// The regularisation of [`second_order_condition`], relative to the
/// control-cost scale: a Hessian whose free block has no eigenvalue below
/// `−1e-9` of that scale passes (positive semi-definite up to roundoff).
const SECOND_ORDER_TOL: f64 = 1e-9;

/// The second-order condition at a stationary point (the linearisation in
/// `ws` taken there): whether the Hessian of the total cost in the free
/// controls — the controls not held at a bound by the gradient — is
/// positive semi-definite. DDP's backward pass with the dynamics'
/// exact second-order terms eliminates the states knot by knot, so that
/// Hessian is positive definite exactly when every `Q_uu` of that pass is
/// (restricted to the free set by the box QP); it runs with μ = 1e-9 of the
/// control-cost scale and no noise terms. The policy in `ws` is kept (in
/// `ws.kept_policy`, sized at the first call) and restored; the value
/// function is overwritten.
pub(crate) fn second_order_condition<D: Dynamics, C: Cost>(
    p: &Counted<'_, D, C>,
    ws: &mut Workspace,
) -> Result<bool, Error> {
    let kept = &mut ws.kept_policy;
    kept.clear();
    kept.extend_from_slice(&ws.policy.gains);
    kept.extend_from_slice(&ws.policy.feedforward);
    let scale = ws.lin.control_scale;
    let cfg = BackwardConfig {
        mu: SECOND_ORDER_TOL * if scale.is_finite() { scale } else { 1.0 },
        expansion: Expansion::SecondOrder,
        use_bounds: true,
        noise: false,
    };
    let holds = match backward_pass(p, ws, cfg) {
        Ok(_) => Ok(true),
        Err(BackwardFailure::NotPositiveDefinite { .. } | BackwardFailure::NonFinite) => Ok(false),
        Err(BackwardFailure::Model(e)) => Err(e.into()),
    };
    let g = ws.policy.gains.len();
    ws.policy.gains.copy_from_slice(&ws.kept_policy[..g]);
    ws.policy.feedforward.copy_from_slice(&ws.kept_policy[g..]);
    holds
}
