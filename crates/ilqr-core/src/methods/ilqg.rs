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
//!
//! **The sampled objective** ([`Options::noise_samples`] = S > 0): the
//! objective is instead the mean cost of S noisy closed-loop trials of the
//! nonlinear system on fixed draws ([`sampled_cost`]: `simulate`'s trials,
//! both clamps included) under the nominal with its unregularised gains —
//! what a Monte Carlo run of the returned policy measures, up to the
//! sampling. The directions and the line search stay the linearised
//! model's; a step stands only if the sampled cost under the new nominal's
//! own gains fell (one sampled evaluation per iteration: measured 2-3×
//! faster than a line search on the sampled cost, with the same policies
//! at σ ≤ 0.2 on the muscle arm). The reported expected cost is the mean of S fresh trials,
//! with its standard error. The stopping rule's gradient and prediction
//! are the linearised model's, so a converged status would not say that
//! the sampled objective is stationary: it becomes [`Status::Stalled`].
//!
//! [`Options::noise_samples`]: crate::Options::noise_samples

use crate::driver::{Algorithm, Context, Direction, End, Step};
use crate::error::Error;
use crate::methods::ilqr::Ilqr;
use crate::problem::{Cost, Dynamics, Noise};
use crate::solution::ExpectedCost;
use crate::solution::Status;
use crate::stages::backward_pass::{objective_pass, BackwardConfig, Expansion};
use crate::stages::forward_pass::SearchParts;
use crate::stages::linearize::projected_norm;
use crate::stages::noise::{
    linearize_noise, noise_gradient, noise_merit, sampled_cost, std_error, Samples,
};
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
    /// The sampled objective's draws and scratch (`count` 0: the
    /// linearised objective).
    samples: Samples,
}

impl Ilqg {
    pub(crate) fn new() -> Self {
        Self {
            ilqr: Ilqr::new(Expansion::GaussNewton),
            deterministic: f64::NAN,
            pending: None,
            objective_ok: false,
            samples: Samples::default(),
        }
    }
}

/// Mixed into [`NOISE_SAMPLE_SEED`](crate::NOISE_SAMPLE_SEED) for the
/// fresh trials of the sampled objective's final estimate.
const FRESH: u64 = 0x9E37_79B9_7F4A_7C15;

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
            expansion: self.ilqr.used,
            use_bounds: true,
            noise: true,
        };
        let sampled = self.samples.count > 0;
        if fallback.mu == 0.0 && fallback.expansion == Expansion::GaussNewton {
            if sampled {
                self.samples.gains.copy_from_slice(&cx.ws.policy.gains);
            }
            return Ok(true);
        }
        let out = sampled.then_some(&mut self.samples.gains[..]);
        objective_pass(cx.p, cx.ws, keep_policy, fallback, out)
    }

    /// The objective at the nominal in `cx.ws` (of cost `deterministic`)
    /// after [`Ilqg::objective`]: the linearised expected cost, or the
    /// sampled one under the objective's gains.
    fn value_at<D: Dynamics, C: Cost>(
        &mut self,
        cx: &mut Context<'_, '_, D, C>,
        deterministic: f64,
    ) -> Result<f64, Error> {
        let ws = &*cx.ws;
        match cx.p.noise {
            Some(noise) if self.samples.count > 0 => Ok(sampled_cost(
                cx.p,
                &noise,
                ws.dims,
                &ws.bounds,
                &ws.traj.xs,
                &ws.traj.us,
                &mut self.samples,
            )?),
            _ => Ok(deterministic + ws.noise.cost),
        }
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
        self.samples.count = 0;
        if let (Some(noise), true) = (cx.p.noise, cx.opts.noise_samples > 0) {
            let (count, dims, p) = (cx.opts.noise_samples, cx.ws.dims, noise.channels());
            crate::memory::check_values("noise_samples", Samples::floats(count, dims, p))?;
            self.samples
                .draw(count, dims, p, crate::options::NOISE_SAMPLE_SEED);
        }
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
            dir.cost = Some(self.value_at(cx, self.deterministic)?);
        }
        Ok(dir)
    }

    /// ILQR's line search on the linearised expected cost (the noise's
    /// share measured with the old nominal's `S`); an accepted step then
    /// stands only if the objective at the new nominal (the linearised
    /// expected cost with its own `S`, or the sampled cost under its own
    /// gains) fell below the old nominal's, and the new nominal's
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
            // the model's expected cost at the nominal (the objective, for
            // the linearised one) and the candidate's: its noise share with
            // the nominal's states, Jacobians and S
            let model = self.deterministic + nb.cost;
            let mut merit = |traj: &Trajectory, j: f64| {
                Ok(j + noise_merit(&noise, dims, &traj.xs, &traj.us_new, lin, value, nb)?)
            };
            let parts = SearchParts {
                traj,
                policy,
                bounds,
                dx,
            };
            self.ilqr
                .step_with(cx.p, cx.opts, parts, model, Some(&mut merit))?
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
        end.expected_cost_estimate = Some(ExpectedCost::Linearized);
        if let (Some(noise), true) = (cx.p.noise, self.samples.count > 0) {
            // fresh trials for the estimate (the solve's own are biased
            // low: it chose the policy on them), under the returned gains
            let ws = &*cx.ws;
            let (count, dims, p) = (self.samples.count, ws.dims, noise.channels());
            self.samples
                .draw(count, dims, p, crate::options::NOISE_SAMPLE_SEED ^ FRESH);
            self.samples.gains.copy_from_slice(&ws.policy.gains);
            let mean = sampled_cost(
                cx.p,
                &noise,
                dims,
                &ws.bounds,
                &ws.traj.xs,
                &ws.traj.us,
                &mut self.samples,
            )?;
            end.expected_cost = Some(mean);
            end.expected_cost_estimate = Some(ExpectedCost::Sampled {
                trials: count,
                std_error: std_error(&self.samples.costs),
            });
            // the stopping rule's tests are the linearised model's: they do
            // not show the sampled objective stationary
            if end.status.is_converged() {
                end.status = Status::Stalled;
            }
        }
        end.cost = self.deterministic;
        Ok(end)
    }

    /// Nothing of its own is sized for the horizon.
    fn sized_for_horizon(&self) -> bool {
        false
    }
}
