//! iLQG (Todorov & Li 2005): ILQR planning for the problem's noise. It
//! wraps [`Ilqr`]: the backward pass adds the linearised noise's terms
//! (`Q_u += Σᵢ Cᵢᵀ S cᵢ`, `Q_uu += Σᵢ Cᵢᵀ S Cᵢ`, [`crate::stages::noise`]),
//! and the objective of the line search and of the stopping rule is the
//! expected cost of the noisy closed loop — the cost plus `½ Σᵢ cᵢᵀ S cᵢ`
//! per step.
//!
//! **The objective does not depend on μ.** `S` is the value Hessian of the
//! *unregularised* Gauss–Newton backward pass at the nominal
//! ([`objective_pass`]): the expected cost of the linearised closed loop
//! under the nominal's own unregularised gains, a function of the nominal
//! alone. μ changes only the step (the regularised pass's feedforward and
//! gains of the line search). A step stands only if that expected cost at
//! the new nominal fell, which makes the objective monotone; the returned
//! gains are the unregularised ones whose expected cost is reported. (If
//! `Q_uu` is indefinite without regularisation — a non-convex cost — `S`
//! at that nominal is the regularised pass's.) Without noise it is ILQR
//! exactly.

use crate::driver::{Algorithm, Context, Direction, End, Step};
use crate::error::Error;
use crate::methods::ilqr::Ilqr;
use crate::problem::{Cost, Dynamics};
use crate::solution::Status;
use crate::stages::backward_pass::{objective_pass, BackwardConfig, Expansion};
use crate::stages::forward_pass::SearchParts;
use crate::stages::linearize::projected_norm;
use crate::stages::noise::{linearize_noise, noise_gradient, noise_merit};
use crate::workspace::{Trajectory, Workspace};

/// iLQG: [`Ilqr`] with the noise's terms and the expected cost. Its only
/// buffers are the shared workspace's (its noise part).
pub(crate) struct Ilqg {
    ilqr: Ilqr,
    /// The nominal's own cost `J` (the objective adds the noise's share).
    deterministic: f64,
    /// The direction its step computed at the new nominal (with the μ the
    /// next iteration starts with), which that iteration takes as is.
    pending: Option<Direction>,
    /// Whether the last direction computed the objective (its backward
    /// pass succeeded), so that the objective pass can run at the nominal.
    objective_ok: bool,
}

impl Ilqg {
    pub(crate) fn new() -> Self {
        Self {
            ilqr: Ilqr::new(Expansion::GaussNewton),
            deterministic: f64::NAN,
            pending: None,
            objective_ok: false,
        }
    }
}

/// Whether the problem has noise to plan for.
fn noisy<D: Dynamics, C: Cost>(cx: &Context<'_, '_, D, C>) -> bool {
    cx.p.noise.is_some()
}

impl Ilqg {
    /// The objective's backward pass ([`objective_pass`]) at the linearised
    /// nominal, after the regularised pass of this iteration succeeded:
    /// nothing to do if that pass was the unregularised Gauss–Newton one.
    /// With `keep_policy` the regularised pass's policy (the step) stays in
    /// the workspace, else the objective pass's gains replace it.
    fn objective<D: Dynamics, C: Cost>(
        &mut self,
        cx: &mut Context<'_, '_, D, C>,
        keep_policy: bool,
    ) -> Result<bool, Error> {
        let fallback = BackwardConfig {
            mu: self.ilqr.reg.added(),
            expansion: self.ilqr.current,
            use_bounds: true,
            noise: true,
        };
        if fallback.mu == 0.0 && fallback.expansion == Expansion::GaussNewton {
            return Ok(true);
        }
        objective_pass(cx.p, cx.ws, keep_policy, fallback)
    }
}

impl<D: Dynamics, C: Cost> Algorithm<D, C> for Ilqg {
    fn start(
        &mut self,
        cx: &mut Context<'_, '_, D, C>,
        cost: f64,
        keep_regularization: bool,
    ) -> Result<f64, Error> {
        self.deterministic = cost;
        self.pending = None;
        Algorithm::<D, C>::start(&mut self.ilqr, cx, cost, keep_regularization)
    }

    /// ILQR's direction with the noise's terms, and the objective (the
    /// expected cost with this backward pass's `S`) with its gradient at
    /// the nominal.
    fn direction(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64) -> Result<Direction, Error> {
        if let Some(dir) = self.pending.take() {
            return Ok(dir);
        }
        let Some(noise) = cx.p.noise else {
            return self.ilqr.direction(cx, cost);
        };
        if self.ilqr.linearize_if_stale(cx)? {
            let ws = &mut *cx.ws;
            if self.ilqr.gradient_norm.is_finite() {
                linearize_noise(&noise, ws.dims, &ws.traj, &ws.lin, &mut ws.noise)?;
            }
            ws.noise.grad_j.copy_from_slice(&ws.adjoint.grad);
        }
        let mut dir = self.ilqr.backward(cx, true)?;
        self.objective_ok = false;
        if dir.failure.is_none() && self.ilqr.gradient_norm.is_finite() {
            self.objective(cx, true)?;
            self.objective_ok = true;
            let ws = &mut *cx.ws;
            noise_gradient(ws.dims, &ws.value, &mut ws.noise, &mut ws.adjoint.grad);
            dir.gradient_norm = projected_norm(&ws.adjoint.grad, &ws.traj.us, &ws.bounds);
            dir.cost = Some(self.deterministic + ws.noise.cost);
        }
        Ok(dir)
    }

    /// ILQR's line search on the expected cost (the noise's share measured
    /// with the old nominal's `S`); an accepted step then stands only if
    /// the objective at the new nominal (with its own `S`) fell too, whose
    /// direction, computed here, is the next iteration's.
    fn step(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64) -> Result<Step, Error> {
        let Some(noise) = cx.p.noise else {
            return self.ilqr.step(cx, cost);
        };
        let reg = self.ilqr.reg;
        let (step, search) = {
            let Workspace {
                dims,
                traj,
                lin,
                policy,
                value,
                bounds,
                noise: nb,
                dx,
                ..
            } = &mut *cx.ws;
            let (dims, lin, value) = (*dims, &*lin, &*value);
            // the expected cost's noise share of the candidate, with the
            // nominal's states, Jacobians and S
            let mut merit = |traj: &Trajectory| {
                noise_merit(&noise, dims, &traj.xs, &traj.us_new, lin, value, nb)
            };
            let parts = SearchParts {
                traj,
                policy,
                bounds,
                dx,
            };
            self.ilqr
                .step_with(cx.p, cx.opts, parts, cost, Some(&mut merit))?
        };
        if !step.accepted {
            return Ok(step);
        }
        let deterministic = std::mem::replace(&mut self.deterministic, search.deterministic);
        let at_new = Algorithm::<D, C>::direction(self, cx, search.cost)?;
        match at_new.cost {
            Some(e) if e < cost => {
                self.pending = Some(at_new);
                Ok(Step {
                    deterministic: search.deterministic,
                    ..Step::accepted(e, step.alpha, search.expected)
                })
            }
            _ => {
                cx.ws.traj.accept();
                self.ilqr.reg = reg;
                self.deterministic = deterministic;
                self.ilqr.stale = true;
                let failure = (!self.ilqr.reg.increase()).then_some(Status::NoDescent);
                Ok(Step::rejected(cost, search.expected, failure))
            }
        }
    }

    /// ILQR's finish; the objective was the expected cost, the cost is J's,
    /// and the gains returned are the objective pass's (unregularised)
    /// ones, whose expected cost it is.
    fn finish(&mut self, cx: &mut Context<'_, '_, D, C>, mut end: End) -> Result<End, Error> {
        if !noisy(cx) {
            return self.ilqr.finish(cx, end);
        }
        self.pending = None;
        let mut usable = !self.ilqr.stale && self.objective_ok;
        if self.ilqr.stale {
            let dir = Algorithm::<D, C>::direction(self, cx, end.cost)?;
            end.gradient_norm = dir.gradient_norm;
            if let Some(c) = dir.cost {
                end.cost = c;
            }
            usable = dir.cost.is_some();
        }
        if usable {
            self.objective(cx, false)?;
        }
        end.expected_cost = Some(end.cost);
        end.cost = self.deterministic;
        Ok(end)
    }

    /// Nothing of its own is sized for the horizon.
    fn sized_for_horizon(&self) -> bool {
        false
    }
}
