//! ILQR exactly as section 2 of Li & Todorov (2004) writes it.
//!
//! Each iteration solves the LQR problem of eq. (4) on the linearisation
//! (3): the backward recursion (13)–(18) gives `δu_k = −K δx_k − K_v v_{k+1}
//! − K_u u_k` (12), applied along the linearised closed-loop system (19)
//! from `δx_0 = 0`; the new nominal trajectory is then the open-loop rollout
//! of `u + δu` on the nonlinear system. No regularisation and no line
//! search: a step may increase the cost, and the iteration may diverge. The
//! best iterate seen is returned.

use crate::driver::{Context, Direction, End, Step};
use crate::error::{Error, ModelResult};
use crate::linalg;
use crate::methods::Algorithm;
use crate::problem::bounds::clamp_controls;
use crate::problem::{Cost, Dynamics};
use crate::solution::Status;
use crate::stages::backward_pass::{
    backward_pass, BackwardConfig, BackwardFailure, Expansion, Expected,
};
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

/// The paper's ILQR, keeping the best iterate seen.
pub(crate) struct IlqrPaper {
    xs_best: Vec<f64>,
    us_best: Vec<f64>,
    best: f64,
    expected: Expected,
}

impl IlqrPaper {
    pub(crate) fn new(ws: &Workspace) -> Self {
        Self {
            xs_best: vec![0.0; ws.xs.len()],
            us_best: vec![0.0; ws.us.len()],
            best: f64::INFINITY,
            expected: Expected { dv1: 0.0, dv2: 0.0 },
        }
    }
}

/// `u_new = u + δu` with `δu = k + K δx` and `δx` propagated on the
/// linearised system, `δx ← A δx + B δu` (eq. 19), `u_new` clipped to the
/// bounds; then the open-loop rollout into `ws.xs_new`. Returns the new
/// cost (+∞ if non-finite).
fn linearized_update<D: Dynamics, C: Cost>(cx: &mut Context<'_, '_, D, C>) -> ModelResult<f64> {
    let ws = &mut *cx.ws;
    let (n, m) = (ws.n, ws.m);
    ws.dx.fill(0.0);
    for k in 0..ws.horizon {
        let u_new = &mut ws.us_new[k * m..(k + 1) * m];
        let u = &ws.us[k * m..(k + 1) * m];
        // δu = k + K δx, then the clipped control and its actual δu
        ws.tmp_m.copy_from_slice(&ws.ff[k * m..(k + 1) * m]);
        let gain = &ws.gains[k * m * n..(k + 1) * m * n];
        linalg::add_matvec(&mut ws.tmp_m, gain, &ws.dx, m, n);
        for i in 0..m {
            u_new[i] = u[i] + ws.tmp_m[i];
        }
        clamp_controls(&ws.lower, &ws.upper, u_new);
        for i in 0..m {
            ws.tmp_m[i] = u_new[i] - u[i];
        }
        // δx ← A δx + B δu
        ws.tmp_n.fill(0.0);
        linalg::add_matvec(
            &mut ws.tmp_n,
            &ws.a[k * n * n..(k + 1) * n * n],
            &ws.dx,
            n,
            n,
        );
        linalg::add_matvec(
            &mut ws.tmp_n,
            &ws.b[k * n * m..(k + 1) * n * m],
            &ws.tmp_m,
            n,
            m,
        );
        ws.dx.copy_from_slice(&ws.tmp_n);
    }
    rollout(cx.p, &mut ws.us_new, &mut ws.xs_new)
}

impl<D: Dynamics, C: Cost> Algorithm<D, C> for IlqrPaper {
    fn start(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64, _: bool) -> Result<f64, Error> {
        self.xs_best.copy_from_slice(&cx.ws.xs);
        self.us_best.copy_from_slice(&cx.ws.us);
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
            Err(BackwardFailure::NotPositiveDefinite) => dir.failure = Some(Status::Diverged),
            Err(BackwardFailure::NonFinite) => dir.failure = Some(Status::NonFinite),
        }
        Ok(dir)
    }

    /// The full step of eq. (19), whatever it does to the cost.
    fn step(&mut self, cx: &mut Context<'_, '_, D, C>, _: f64) -> Result<Step, Error> {
        let new_cost = linearized_update(cx)?;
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
        let ws = &mut *cx.ws;
        std::mem::swap(&mut ws.xs, &mut ws.xs_new);
        std::mem::swap(&mut ws.us, &mut ws.us_new);
        if new_cost < self.best {
            self.best = new_cost;
            self.xs_best.copy_from_slice(&ws.xs);
            self.us_best.copy_from_slice(&ws.us);
        }
        Ok(Step::accepted(new_cost, 1.0, expected))
    }

    /// The best iterate seen, with its own gains and gradient.
    fn finish(&mut self, cx: &mut Context<'_, '_, D, C>, mut end: End) -> Result<End, Error> {
        if self.best < end.cost || end.status == Status::Stopped {
            cx.ws.xs.copy_from_slice(&self.xs_best);
            cx.ws.us.copy_from_slice(&self.us_best);
            end.cost = self.best;
            end.gradient_norm = cx.linearize()?;
            if backward_pass(cx.p, cx.ws, PAPER).is_err() {
                cx.ws.gains.fill(0.0);
                cx.ws.ff.fill(0.0);
            }
        }
        Ok(end)
    }
}
