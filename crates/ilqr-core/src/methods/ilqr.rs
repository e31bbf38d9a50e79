//! ILQR, and DDP, which adds second-order dynamics terms to the same
//! backward pass: linearise along the nominal (eq. 3), solve the LQ
//! subproblem by the backward pass (eq. 13–18, [`crate::lq`]) with adaptive
//! regularisation, line-search the forward pass on the nonlinear system,
//! repeat. (iLQG wraps it: [`super::ilqg`].)

use crate::counted::Counted;
use crate::driver::{Algorithm, Context, Direction, End, Step};
use crate::error::Error;
use crate::lq::ExpectedReduction;
use crate::options::Options;
use crate::problem::{Cost, Dynamics};
use crate::solution::Status;
use crate::stages::backward_pass::{
    backward_pass, regularized_backward_pass, BackwardConfig, BackwardFailure, Expansion,
    Regularized,
};
use crate::stages::forward_pass::{line_search, LineSearch, Merit, SearchParts};
use crate::stages::regularization::Regularization;

/// ILQR (Gauss–Newton expansion, switching to the second-order one near a
/// minimum, [`Options::second_order_below`]) or DDP (second-order
/// expansion throughout). Its only buffers are the shared workspace's.
///
/// [`Options::second_order_below`]: crate::Options::second_order_below
pub(crate) struct Ilqr {
    /// The expansion the solve starts with.
    expansion: Expansion,
    /// The expansion in use.
    pub(super) current: Expansion,
    /// The expansion of the last backward pass that succeeded: `current`,
    /// or Gauss–Newton where ILQR's second-order tail was not convex.
    pub(super) used: Expansion,
    /// Whether the first step of the solve is still to be tested against
    /// `first_step_ratio`.
    test_first: bool,
    pub(super) reg: Regularization,
    /// Whether the nominal moved since it was last linearised.
    pub(super) stale: bool,
    pub(super) gradient_norm: f64,
    expected: ExpectedReduction,
}

impl Ilqr {
    pub(crate) fn new(expansion: Expansion) -> Self {
        Self {
            expansion,
            current: expansion,
            used: expansion,
            test_first: false,
            reg: Regularization::from_options(&crate::Options::default()),
            stale: true,
            gradient_norm: f64::NAN,
            expected: ExpectedReduction::default(),
        }
    }

    /// Linearises the nominal if it moved since its last linearisation;
    /// returns whether it did.
    pub(super) fn linearize_if_stale<D: Dynamics, C: Cost>(
        &mut self,
        cx: &mut Context<'_, '_, D, C>,
    ) -> Result<bool, Error> {
        if !self.stale {
            return Ok(false);
        }
        self.gradient_norm = cx.linearize()?;
        self.stale = false;
        Ok(true)
    }

    /// The regularised backward pass at the linearised nominal (with
    /// iLQG's noise terms if `noise`), whose gains belong to the current
    /// nominal even when the solve stops here. The Gauss–Newton expansion
    /// turns second-order once the gradient is below `second_order_below`
    /// of its reference.
    pub(super) fn backward<D: Dynamics, C: Cost>(
        &mut self,
        cx: &mut Context<'_, '_, D, C>,
        noise: bool,
    ) -> Result<Direction, Error> {
        // the solve's scale, fixed by its first linearisation
        self.reg.relative_to_control_cost(cx.ws.lin.control_scale);
        // near a minimum, but not at one (where the solve stops and the
        // second derivatives would be wasted)
        let (switch, done) = (cx.opts.second_order_below, cx.opts.grad_tol);
        if let Some(g_ref) = cx.gradient_reference {
            let g = self.gradient_norm;
            if g <= switch * g_ref && g > done * g_ref {
                self.current = Expansion::SecondOrder;
            }
        }
        let expected = if self.current != self.expansion {
            // ILQR's second-order tail, where Newton's model is convex at
            // the current μ; elsewhere (a saddle, a ridge) Gauss–Newton's,
            // which is, and whose regularisation the schedule keeps
            let cfg = BackwardConfig {
                mu: self.reg.added(),
                expansion: Expansion::SecondOrder,
                use_bounds: true,
                noise,
            };
            match backward_pass(cx.p, cx.ws, cfg) {
                Ok(e) => {
                    self.used = Expansion::SecondOrder;
                    Regularized::Done(e)
                }
                Err(BackwardFailure::Model(e)) => return Err(e.into()),
                Err(_) => {
                    self.used = Expansion::GaussNewton;
                    regularized_backward_pass(cx.p, cx.ws, &mut self.reg, self.used, noise)?
                }
            }
        } else {
            self.used = self.current;
            regularized_backward_pass(cx.p, cx.ws, &mut self.reg, self.current, noise)?
        };
        let mut dir = Direction::at(self.gradient_norm);
        dir.regularization = self.reg.mu;
        match expected {
            Regularized::Done(e) => {
                self.expected = e;
                dir.predicted = Some(e.reduction(1.0));
            }
            Regularized::Indefinite => dir.failure = Some(Status::NoDescent),
            Regularized::NonFinite => dir.failure = Some(Status::NonFinite),
        }
        Ok(dir)
    }

    /// The line search over `parts` (measuring `merit` too if given) and
    /// what follows:
    /// μ shrinks after an accepted step (ILQR: by the ratio of its actual to
    /// its predicted reduction, [`Options::mu_ratio_decrease`]; DDP: by
    /// Tassa's factor) and grows after a rejected one, until it exceeds its
    /// maximum. The first step of a fresh ILQR solve is
    /// also rejected (and μ raised) if its actual reduction is below
    /// `first_step_ratio` of the predicted one.
    pub(super) fn step_with<D: Dynamics, C: Cost>(
        &mut self,
        p: &Counted<'_, D, C>,
        opts: &Options,
        parts: SearchParts<'_>,
        cost: f64,
        merit: Option<Merit<'_>>,
    ) -> Result<(Step, LineSearch), Error> {
        let SearchParts {
            traj,
            policy,
            bounds,
            dx,
        } = parts;
        let parts = SearchParts {
            traj: &mut *traj,
            policy,
            bounds,
            dx,
        };
        let search = line_search(p, parts, cost, self.expected, opts, merit)?;
        if std::mem::take(&mut self.test_first) && search.alpha.is_some() {
            let ratio = (cost - search.cost) / search.expected;
            if ratio < opts.first_step_ratio {
                // repeat the iteration with a larger μ; at μ's maximum the
                // test gives way and the line search's step is taken (it
                // found a descent step: the solve must not end "no descent")
                let reg = self.reg;
                if self.reg.increase() {
                    return Ok((Step::rejected(cost, search.expected, None), search));
                }
                self.reg = reg;
            }
        }
        let step = match search.alpha {
            Some(alpha) => {
                traj.accept();
                if self.expansion == Expansion::GaussNewton && opts.mu_ratio_decrease == 1.0 {
                    self.reg
                        .decrease_by_ratio((cost - search.cost) / search.expected);
                } else {
                    self.reg.decrease();
                }
                self.stale = true;
                Step::accepted(search.cost, alpha, search.expected)
            }
            None if search.unbounded => {
                Step::rejected(cost, search.expected, Some(Status::Unbounded))
            }
            None => {
                let failure = (!self.reg.increase()).then_some(Status::NoDescent);
                Step::rejected(cost, search.expected, failure)
            }
        };
        Ok((step, search))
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
        self.used = self.expansion;
        // a fresh ILQR solve tests its first step (a warm start keeps μ)
        self.test_first = self.expansion == Expansion::GaussNewton && !keep_regularization;
        self.stale = true;
        Ok(cost)
    }

    /// Linearisation (if the nominal moved) and the regularised backward
    /// pass.
    fn direction(&mut self, cx: &mut Context<'_, '_, D, C>, _: f64) -> Result<Direction, Error> {
        self.linearize_if_stale(cx)?;
        self.backward(cx, false)
    }

    /// The line search ([`Ilqr::step_with`]).
    fn step(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64) -> Result<Step, Error> {
        let ws = &mut *cx.ws;
        let parts = SearchParts {
            traj: &mut ws.traj,
            policy: &ws.policy,
            bounds: &ws.bounds,
            dx: &mut ws.dx,
        };
        Ok(self.step_with(cx.p, cx.opts, parts, cost, None)?.0)
    }

    /// Gains and gradient of the final nominal, if it moved after its last
    /// backward pass (an observer stopped the solve).
    fn finish(&mut self, cx: &mut Context<'_, '_, D, C>, mut end: End) -> Result<End, Error> {
        if self.stale {
            let dir = Algorithm::<D, C>::direction(self, cx, end.cost)?;
            end.gradient_norm = dir.gradient_norm;
        }
        Ok(end)
    }

    /// Nothing of its own is sized for the horizon.
    fn sized_for_horizon(&self) -> bool {
        false
    }
}
