//! ILQR exactly as section 2 of Li & Todorov (2004) writes it.
//!
//! Each iteration solves the LQR problem of eq. (4) on the linearisation
//! (3): the backward recursion (13)–(18) gives `δu_k = −K δx_k − K_v v_{k+1}
//! − K_u u_k` (12), applied along the linearised closed-loop system (19)
//! from `δx_0 = 0`; the new nominal trajectory is then the open-loop rollout
//! of `u + δu` on the nonlinear system. No regularisation and no line
//! search: a step may increase the cost, and the iteration may diverge. The
//! best iterate seen is returned.

use crate::driver::{Algorithm, Context, Direction, End, Step};
use crate::error::{Error, ModelResult};
use crate::lq::rollout::rollout_into;
use crate::lq::{ControlBox, ExpectedReduction};
use crate::problem::{Cost, Dynamics};
use crate::solution::Status;
use crate::stages::backward_pass::{backward_pass, BackwardConfig, BackwardFailure, Expansion};
use crate::stages::forward_pass::rollout;
use crate::workspace::Workspace;

/// The paper's backward pass: no regularisation, bounds ignored (the
/// update is clipped instead).
const PAPER: BackwardConfig = BackwardConfig {
    mu: 0.0,
    expansion: Expansion::GaussNewton,
    use_bounds: false,
    noise: false,
};

/// The paper's ILQR, keeping the best iterate seen: its own buffers are
/// the best trajectory and the deviations `δx`, `δu` of the linearised
/// update, 2 (n + m) values per knot, sized for the horizon.
pub(crate) struct IlqrPaper {
    xs_best: Vec<f64>,
    us_best: Vec<f64>,
    best: f64,
    dxs: Vec<f64>,
    dus: Vec<f64>,
    expected: ExpectedReduction,
}

impl IlqrPaper {
    pub(crate) fn new(ws: &Workspace) -> Result<Self, Error> {
        let d = ws.dims;
        super::check_memory(ws, 2 * (d.n + d.m))?;
        let (states, controls) = ((d.horizon + 1) * d.n, d.horizon * d.m);
        Ok(Self {
            xs_best: vec![0.0; states],
            us_best: vec![0.0; controls],
            best: f64::INFINITY,
            dxs: vec![0.0; states],
            dus: vec![0.0; controls],
            expected: ExpectedReduction::default(),
        })
    }
}

/// `u_new = u + δu` with `δu = k + K δx` and `δx` propagated on the
/// linearised system, `δx ← A δx + B δu` (eq. 19), `u_new` clipped to the
/// bounds — the rollout of the LQ subproblem's policy ([`crate::lq`]) —
/// then the open-loop rollout of `u_new` into `ws.traj`'s candidate.
/// Returns the new cost (+∞ if non-finite).
fn linearized_update<D: Dynamics, C: Cost>(
    cx: &mut Context<'_, '_, D, C>,
    dxs: &mut [f64],
    dus: &mut [f64],
) -> ModelResult<f64> {
    let ws = &mut *cx.ws;
    let traj = &mut ws.traj;
    let bounds = ControlBox {
        lower: &ws.bounds.lower,
        upper: &ws.bounds.upper,
        offset: Some(&traj.us),
    };
    let lq = ws.lin.lq(ws.dims, Some(bounds));
    // from δx_0 = 0
    ws.dx.fill(0.0);
    rollout_into(
        &lq,
        &ws.policy,
        1.0,
        &ws.dx,
        dxs,
        dus,
        Some(&mut traj.us_new),
    );
    rollout(cx.p, &mut traj.us_new, &mut traj.xs_new)
}

impl<D: Dynamics, C: Cost> Algorithm<D, C> for IlqrPaper {
    fn start(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64, _: bool) -> Result<f64, Error> {
        self.xs_best.copy_from_slice(&cx.ws.traj.xs);
        self.us_best.copy_from_slice(&cx.ws.traj.us);
        self.best = cost;
        Ok(cost)
    }

    /// Linearisation and the unregularised backward pass; `Q_uu` not
    /// positive definite ends the solve as diverged.
    fn direction(&mut self, cx: &mut Context<'_, '_, D, C>, _: f64) -> Result<Direction, Error> {
        let mut dir = Direction::at(cx.linearize()?);
        match backward_pass(cx.p, cx.ws, PAPER) {
            Ok(e) => self.expected = e,
            Err(BackwardFailure::Model(e)) => return Err(e.into()),
            Err(BackwardFailure::NotPositiveDefinite { .. }) => {
                dir.failure = Some(Status::Diverged)
            }
            Err(BackwardFailure::NonFinite) => dir.failure = Some(Status::NonFinite),
        }
        Ok(dir)
    }

    /// The full step of eq. (19), whatever it does to the cost.
    fn step(&mut self, cx: &mut Context<'_, '_, D, C>, _: f64) -> Result<Step, Error> {
        let new_cost = linearized_update(cx, &mut self.dxs, &mut self.dus)?;
        let expected = self.expected.reduction(1.0);
        if !new_cost.is_finite() {
            let failure = if new_cost == f64::NEG_INFINITY {
                Status::Unbounded
            } else {
                Status::NonFinite
            };
            let mut step = Step::rejected(new_cost, expected, Some(failure));
            step.alpha = 1.0;
            return Ok(step);
        }
        let traj = &mut cx.ws.traj;
        traj.accept();
        if new_cost < self.best {
            self.best = new_cost;
            self.xs_best.copy_from_slice(&traj.xs);
            self.us_best.copy_from_slice(&traj.us);
        }
        Ok(Step::accepted(new_cost, 1.0, expected))
    }

    /// The best iterate seen, with its own gains and gradient.
    fn finish(&mut self, cx: &mut Context<'_, '_, D, C>, mut end: End) -> Result<End, Error> {
        if self.best < end.cost || end.status == Status::Stopped {
            cx.ws.traj.xs.copy_from_slice(&self.xs_best);
            cx.ws.traj.us.copy_from_slice(&self.us_best);
            end.cost = self.best;
            end.gradient_norm = cx.linearize()?;
            if backward_pass(cx.p, cx.ws, PAPER).is_err() {
                cx.ws.policy.clear();
            }
        }
        Ok(end)
    }
}
