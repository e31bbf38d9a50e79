//! ILQR, and DDP, which adds second-order dynamics terms to the same
//! backward pass: linearise along the nominal (eq. 3), run the backward
//! pass (eq. 13–18) with adaptive regularisation, line-search the forward
//! pass on the nonlinear system, repeat. iLQG is ILQR with the problem's
//! noise in the backward pass and its expected cost as the objective
//! ([`crate::stages::noise`]).

use crate::driver::{Context, Direction, End, Step};
use crate::error::Error;
use crate::methods::Algorithm;
use crate::problem::counted::Counted;
use crate::problem::{Cost, Dynamics};
use crate::solution::Status;
use crate::stages::backward_pass::{regularized_backward_pass, Expansion, Expected, Regularized};
use crate::stages::forward_pass::line_search;
use crate::stages::noise::{linearize_noise, noise_gradient};
use crate::stages::regularization::Regularization;

/// ILQR (Gauss–Newton expansion, switching to the second-order one near a
/// minimum, [`Options::second_order_below`]) or DDP (second-order
/// expansion throughout).
///
/// [`Options::second_order_below`]: crate::Options::second_order_below
pub(crate) struct Ilqr {
    /// The expansion the solve starts with.
    expansion: Expansion,
    /// The expansion in use.
    current: Expansion,
    /// Whether the first step of the solve is still to be tested against
    /// `first_step_ratio`.
    test_first: bool,
    reg: Regularization,
    /// Whether the nominal moved since it was last linearised.
    stale: bool,
    gradient_norm: f64,
    expected: Expected,
    /// iLQG: plan for the problem's noise (if it has any).
    stochastic: bool,
    /// The nominal's own cost `J` (iLQG's objective adds the noise's share).
    deterministic: f64,
    /// iLQG: the direction its step computed at the new nominal (with the μ
    /// the next iteration starts with), which that iteration takes as is.
    pending: Option<Direction>,
}

impl Ilqr {
    pub(crate) fn new(expansion: Expansion, stochastic: bool) -> Self {
        Self {
            expansion,
            current: expansion,
            test_first: false,
            reg: Regularization::from_options(&crate::Options::default()),
            stale: true,
            gradient_norm: f64::NAN,
            expected: Expected { dv1: 0.0, dv2: 0.0 },
            stochastic,
            deterministic: f64::NAN,
            pending: None,
        }
    }

    /// The noise iLQG plans for: the problem's, if this is iLQG.
    fn noise<'a, D, C>(&self, cx: &Context<'a, '_, D, C>) -> Option<&'a dyn crate::problem::Noise> {
        let p: &'a Counted<'_, D, C> = cx.p;
        p.noise
            .as_ref()
            .filter(|_| self.stochastic)
            .map(|w| w as &dyn crate::problem::Noise)
    }
}

impl<D: Dynamics, C: Cost> Algorithm<D, C> for Ilqr {
    fn start(
        &mut self,
        cx: &mut Context<'_, '_, D, C>,
        cost: f64,
        keep_regularization: bool,
    ) -> Result<f64, Error> {
        let kept = self.reg.mu;
        self.reg = Regularization::from_options(cx.opts);
        if keep_regularization {
            self.reg.mu = kept;
        }
        self.current = self.expansion;
        // a fresh ILQR solve tests its first step (a warm start keeps μ)
        self.test_first = self.expansion == Expansion::GaussNewton && !keep_regularization;
        self.stale = true;
        self.deterministic = cost;
        self.pending = None;
        Ok(cost)
    }

    /// Linearisation (if the nominal moved) and the regularised backward
    /// pass, whose gains belong to the current nominal even when the
    /// solve stops here. The Gauss–Newton expansion turns second-order
    /// once the gradient is below `second_order_below` of its reference.
    fn direction(&mut self, cx: &mut Context<'_, '_, D, C>, _: f64) -> Result<Direction, Error> {
        if let Some(dir) = self.pending.take() {
            return Ok(dir);
        }
        let noise = self.noise(cx);
        if self.stale {
            self.gradient_norm = cx.linearize()?;
            if let Some(w) = noise {
                if self.gradient_norm.is_finite() {
                    linearize_noise(w, cx.ws)?;
                }
                cx.ws.noise.grad_j.copy_from_slice(&cx.ws.grad);
            }
            self.stale = false;
        }
        // the solve's scale, fixed by its first linearisation
        self.reg.relative_to_control_cost(cx.ws);
        // near a minimum, but not at one (where the solve stops and the
        // second derivatives would be wasted)
        let (switch, done) = (cx.opts.second_order_below, cx.opts.grad_tol);
        if let Some(g_ref) = cx.gradient_reference {
            let g = self.gradient_norm;
            if g <= switch * g_ref && g > done * g_ref {
                self.current = Expansion::SecondOrder;
            }
        }
        let expected =
            regularized_backward_pass(cx.p, cx.ws, &mut self.reg, self.current, noise.is_some())?;
        let mut dir = Direction::at(self.gradient_norm);
        dir.regularization = self.reg.mu;
        match expected {
            Regularized::Done(e) => {
                self.expected = e;
                dir.predicted = Some(e.reduction(1.0));
                if noise.is_some() && self.gradient_norm.is_finite() {
                    // the objective with this backward pass's S: its value
                    // and gradient at the nominal
                    let grad_j = std::mem::take(&mut cx.ws.noise.grad_j);
                    noise_gradient(cx.ws, &grad_j);
                    cx.ws.noise.grad_j = grad_j;
                    dir.gradient_norm = crate::stages::linearize::projected_norm(cx.ws);
                    dir.cost = Some(self.deterministic + cx.ws.noise.cost);
                }
            }
            Regularized::Indefinite => dir.failure = Some(Status::NoDescent),
            Regularized::NonFinite => dir.failure = Some(Status::NonFinite),
        }
        Ok(dir)
    }

    /// The line search; μ shrinks after an accepted step and grows after a
    /// rejected one, until it exceeds its maximum. The first step of a fresh
    /// ILQR solve is also rejected (and μ raised) if its actual reduction is
    /// below `first_step_ratio` of the predicted one.
    fn step(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64) -> Result<Step, Error> {
        let search = line_search(cx.p, cx.ws, cost, self.expected, cx.opts, self.noise(cx))?;
        if std::mem::take(&mut self.test_first) && search.alpha.is_some() {
            let ratio = (cost - search.cost) / search.expected;
            if ratio < cx.opts.first_step_ratio {
                // repeat the iteration with a larger μ; at μ's maximum the
                // test gives way and the line search's step is taken (it
                // found a descent step: the solve must not end "no descent")
                let reg = self.reg;
                if self.reg.increase() {
                    return Ok(Step::rejected(cost, search.expected, None));
                }
                self.reg = reg;
            }
        }
        Ok(match search.alpha {
            Some(alpha) => {
                std::mem::swap(&mut cx.ws.xs, &mut cx.ws.xs_new);
                std::mem::swap(&mut cx.ws.us, &mut cx.ws.us_new);
                let (reg, deterministic) = (self.reg, self.deterministic);
                self.reg.decrease();
                self.stale = true;
                self.deterministic = search.deterministic;
                if self.noise(cx).is_some() {
                    // iLQG: the search measured the expected cost with the
                    // old nominal's S; the step stands only if the expected
                    // cost with the new nominal's own S fell too (which
                    // makes the expected cost monotone, and its direction,
                    // computed here, is the next iteration's)
                    let at_new = self.direction(cx, search.cost)?;
                    match at_new.cost {
                        Some(e) if e < cost => {
                            self.pending = Some(at_new);
                            return Ok(Step::accepted(e, alpha, search.expected));
                        }
                        _ => {
                            std::mem::swap(&mut cx.ws.xs, &mut cx.ws.xs_new);
                            std::mem::swap(&mut cx.ws.us, &mut cx.ws.us_new);
                            (self.reg, self.deterministic) = (reg, deterministic);
                            self.stale = true;
                            let failure = (!self.reg.increase()).then_some(Status::NoDescent);
                            return Ok(Step::rejected(cost, search.expected, failure));
                        }
                    }
                }
                Step::accepted(search.cost, alpha, search.expected)
            }
            None if search.unbounded => {
                Step::rejected(cost, search.expected, Some(Status::Unbounded))
            }
            None => {
                let failure = (!self.reg.increase()).then_some(Status::NoDescent);
                Step::rejected(cost, search.expected, failure)
            }
        })
    }

    /// Gains and gradient of the final nominal, if it moved after its last
    /// backward pass (an observer stopped the solve).
    fn finish(&mut self, cx: &mut Context<'_, '_, D, C>, mut end: End) -> Result<End, Error> {
        if self.stale {
            let dir = self.direction(cx, end.cost)?;
            end.gradient_norm = dir.gradient_norm;
            if let Some(c) = dir.cost {
                end.cost = c;
            }
        }
        if self.noise(cx).is_some() {
            // the objective was the expected cost; the cost is J's
            end.expected_cost = Some(end.cost);
            end.cost = self.deterministic;
        }
        Ok(end)
    }
}
