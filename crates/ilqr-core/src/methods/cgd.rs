//! CGD: nonlinear conjugate gradient on the whole control sequence, the
//! gradient coming from the adjoint (costate) recursion of the Maximum
//! Principle — `λ_N = φ_x`, `λ_k = l_x + A_kᵀ λ_{k+1}`,
//! `g_k = l_u + B_kᵀ λ_{k+1}` — as in the paper's second baseline.
//!
//! Directions are Polak–Ribière+ with automatic restarts (β < 0, a
//! non-descent direction, or a change of the active set); the step meets
//! the strong Wolfe conditions (Nocedal & Wright, Algorithms 3.5–3.6).
//! Bounds are handled by projection: the search runs along the projected
//! path `P(u + α d)` and blocked components (at a bound with the gradient
//! pointing out) are removed from the gradient and the direction.

use crate::driver::{Algorithm, Context, Direction, End, Step};
use crate::error::{Error, ModelResult};
use crate::linalg::dot;
use crate::problem::bounds::{clamp_controls, is_blocked};
use crate::problem::{Cost, Dynamics};
use crate::solution::Status;
use crate::stages::backward_pass::feedback_gains;
use crate::stages::forward_pass::rollout;
use crate::stages::linearize::projected_norm;
use crate::workspace::Workspace;

/// Sufficient-decrease and curvature constants of the strong Wolfe test.
const C1: f64 = 1e-4;
const C2: f64 = 0.1;
const MAX_EXPAND: usize = 40;
const MAX_ZOOM: usize = 40;

/// CGD's own buffers — the current iterate, the direction, two gradients
/// and the blocked set: n + 5 m values per knot, sized for the horizon —
/// and the state of its iteration.
pub(crate) struct Cgd {
    /// The current iterate (`ws.traj` holds line-search trials).
    xs_current: Vec<f64>,
    us_current: Vec<f64>,
    /// Search direction, projected gradient at the current iterate and at
    /// the previous one, and which components are blocked at a bound.
    dir: Vec<f64>,
    grad_current: Vec<f64>,
    grad_previous: Vec<f64>,
    blocked: Vec<bool>,
    gradient_norm: f64,
    /// Slope `φ'(0)` along the direction.
    slope: f64,
    /// Step and slope of the last line search, for the next first trial.
    previous_step: Option<(f64, f64)>,
    steepest: bool,
}

impl Cgd {
    pub(crate) fn new(ws: &Workspace) -> Result<Self, Error> {
        let d = ws.dims;
        super::check_memory(ws, d.n + 5 * d.m)?;
        let len = d.horizon * d.m;
        Ok(Self {
            xs_current: vec![0.0; (d.horizon + 1) * d.n],
            us_current: vec![0.0; len],
            dir: vec![0.0; len],
            grad_current: vec![0.0; len],
            grad_previous: vec![0.0; len],
            blocked: vec![false; len],
            gradient_norm: f64::NAN,
            slope: 0.0,
            previous_step: None,
            steepest: true,
        })
    }

    /// Evaluation of `φ(α) = J(P(u_current + α d))` and its derivative,
    /// leaving the trial trajectory and gradient in `ws.traj` and
    /// `ws.adjoint`.
    fn trial<D: Dynamics, C: Cost>(
        &self,
        cx: &mut Context<'_, '_, D, C>,
        alpha: f64,
    ) -> ModelResult<(f64, f64)> {
        let ws = &mut *cx.ws;
        let (traj, bounds) = (&mut ws.traj, &ws.bounds);
        for ((u, c), d) in traj.us.iter_mut().zip(&self.us_current).zip(&self.dir) {
            *u = c + alpha * d;
        }
        if bounds.bounded {
            clamp_controls(&bounds.lower, &bounds.upper, &mut traj.us);
        }
        let phi = rollout(cx.p, &mut traj.us, &mut traj.xs)?;
        if !phi.is_finite() {
            return Ok((phi, f64::NAN));
        }
        cx.linearize()?;
        let ws = &*cx.ws;
        let (m, b, grad) = (ws.dims.m, &ws.bounds, &ws.adjoint.grad);
        let mut dphi = 0.0;
        for i in 0..grad.len() {
            let j = i % m;
            let v = self.us_current[i] + alpha * self.dir[i];
            if !b.bounded || (v > b.lower[j] && v < b.upper[j]) {
                dphi += grad[i] * self.dir[i];
            }
        }
        Ok((phi, dphi))
    }
}

/// Minimiser of the cubic through two points with slopes, safeguarded to
/// the inner 80% of the interval (bisection when it is not defined).
fn interpolate(a0: f64, f0: f64, g0: f64, a1: f64, f1: f64, g1: f64) -> f64 {
    let (lo, hi) = (a0.min(a1), a0.max(a1));
    let w = hi - lo;
    let mid = 0.5 * (lo + hi);
    if ![f0, g0, f1, g1].iter().all(|v| v.is_finite()) {
        return mid;
    }
    let d1 = g0 + g1 - 3.0 * (f0 - f1) / (a0 - a1);
    let disc = d1 * d1 - g0 * g1;
    if disc < 0.0 {
        return mid;
    }
    let d2 = (a1 - a0).signum() * disc.sqrt();
    let denom = g1 - g0 + 2.0 * d2;
    if denom == 0.0 {
        return mid;
    }
    let a = a1 - (a1 - a0) * (g1 + d2 - d1) / denom;
    if a.is_finite() {
        a.clamp(lo + 0.1 * w, hi - 0.1 * w)
    } else {
        mid
    }
}

/// A point of the line search: step, value, slope.
#[derive(Debug, Clone, Copy)]
struct Pt {
    a: f64,
    f: f64,
    g: f64,
}

impl Cgd {
    /// Strong Wolfe line search from `α_init` along `self.dir` from the
    /// current iterate (cost `phi0`, slope `dphi0`). On success the accepted
    /// trial is left in `ws` and its step and cost are returned.
    fn strong_wolfe<D: Dynamics, C: Cost>(
        &self,
        cx: &mut Context<'_, '_, D, C>,
        phi0: f64,
        dphi0: f64,
        alpha_init: f64,
    ) -> ModelResult<Option<(f64, f64)>> {
        let zero = Pt {
            a: 0.0,
            f: phi0,
            g: dphi0,
        };
        let armijo = |pt: Pt| pt.f <= phi0 + C1 * pt.a * dphi0;
        let mut prev = zero;
        let mut a = alpha_init;
        let mut last = f64::NAN; // step of the trial currently in ws
        let mut bracket = None;
        for i in 0..MAX_EXPAND {
            let (f, g) = self.trial(cx, a)?;
            if f == f64::NEG_INFINITY {
                return Ok(Some((a, f)));
            }
            last = a;
            let cur = Pt { a, f, g };
            if !armijo(cur) || (i > 0 && cur.f >= prev.f) {
                bracket = Some((prev, cur));
                break;
            }
            if cur.g.abs() <= -C2 * dphi0 {
                return Ok(Some((a, f)));
            }
            if cur.g >= 0.0 {
                bracket = Some((cur, prev));
                break;
            }
            prev = cur;
            a *= 4.0;
        }
        let mut best = prev; // best point meeting sufficient decrease
        if let Some((mut lo, mut hi)) = bracket {
            for _ in 0..MAX_ZOOM {
                if (hi.a - lo.a).abs() <= 1e-14 * lo.a.abs().max(hi.a.abs()) {
                    break;
                }
                let a = interpolate(lo.a, lo.f, lo.g, hi.a, hi.f, hi.g);
                let (f, g) = self.trial(cx, a)?;
                last = a;
                let cur = Pt { a, f, g };
                if !armijo(cur) || cur.f >= lo.f {
                    hi = cur;
                } else {
                    if cur.g.abs() <= -C2 * dphi0 {
                        return Ok(Some((a, f)));
                    }
                    if cur.g * (hi.a - lo.a) >= 0.0 {
                        hi = lo;
                    }
                    lo = cur;
                }
            }
            best = lo;
        }
        if best.a > 0.0 && best.f < phi0 {
            // settle for sufficient decrease without the curvature condition
            if best.a != last {
                self.trial(cx, best.a)?;
            }
            return Ok(Some((best.a, best.f)));
        }
        Ok(None)
    }

    /// Takes the gradient `ws.adjoint.grad` at the new current iterate as
    /// `grad_current` and projects it: blocked components are zeroed and
    /// flagged. Returns whether the blocked set changed.
    fn project_gradient(&mut self, ws: &Workspace) -> bool {
        let (m, b) = (ws.dims.m, &ws.bounds);
        let mut changed = false;
        self.grad_current.copy_from_slice(&ws.adjoint.grad);
        for i in 0..self.grad_current.len() {
            let j = i % m;
            let (u, g) = (self.us_current[i], self.grad_current[i]);
            let blocked = is_blocked(u, b.lower[j], b.upper[j], g);
            changed |= blocked != self.blocked[i];
            self.blocked[i] = blocked;
            if blocked {
                self.grad_current[i] = 0.0;
            }
        }
        self.gradient_norm = projected_norm(&self.grad_current, &self.us_current, b);
        changed
    }

    /// Steepest descent: `d = −g`.
    fn restart(&mut self) {
        for (d, g) in self.dir.iter_mut().zip(&self.grad_current) {
            *d = -g;
        }
        self.steepest = true;
    }
}

impl<D: Dynamics, C: Cost> Algorithm<D, C> for Cgd {
    /// The gradient at the start, and steepest descent as the first
    /// direction.
    fn start(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64, _: bool) -> Result<f64, Error> {
        cx.linearize()?;
        self.us_current.copy_from_slice(&cx.ws.traj.us);
        self.xs_current.copy_from_slice(&cx.ws.traj.xs);
        self.blocked.fill(false);
        self.project_gradient(cx.ws);
        self.restart();
        self.previous_step = None;
        Ok(cost)
    }

    /// The conjugate direction made by the last step, or steepest descent if
    /// it does not descend.
    fn direction(&mut self, _: &mut Context<'_, '_, D, C>, _: f64) -> Result<Direction, Error> {
        self.slope = dot(&self.grad_current, &self.dir);
        if self.slope >= 0.0 {
            self.restart();
            self.slope = dot(&self.grad_current, &self.dir);
        }
        Ok(Direction::at(self.gradient_norm))
    }

    /// The strong Wolfe search (restarted along steepest descent if it
    /// fails on a conjugate direction), then the Polak–Ribière+ direction
    /// for the next iteration.
    fn step(&mut self, cx: &mut Context<'_, '_, D, C>, cost: f64) -> Result<Step, Error> {
        let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |s, x| s.max(x.abs()));
        let alpha_init = match self.previous_step {
            Some((a, d0)) => (a * d0 / self.slope).clamp(1e-12, 1e12),
            None => 1.0 / max_abs(&self.dir),
        };
        let mut found = self.strong_wolfe(cx, cost, self.slope, alpha_init)?;
        if found.is_none() && !self.steepest {
            self.restart();
            self.slope = dot(&self.grad_current, &self.dir);
            found = self.strong_wolfe(cx, cost, self.slope, 1.0 / max_abs(&self.dir))?;
        }
        let failure = match found {
            None => Some(Status::NoDescent),
            Some((_, f)) if f == f64::NEG_INFINITY => Some(Status::Unbounded),
            Some(_) => None,
        };
        let (Some((alpha, new_cost)), None) = (found, failure) else {
            // the nominal buffers hold the current iterate again
            cx.ws.traj.us.copy_from_slice(&self.us_current);
            cx.ws.traj.xs.copy_from_slice(&self.xs_current);
            return Ok(Step::rejected(cost, 0.0, failure));
        };
        self.previous_step = Some((alpha, self.slope));
        // accept the trial left in ws; keep the old projected gradient
        self.us_current.copy_from_slice(&cx.ws.traj.us);
        self.xs_current.copy_from_slice(&cx.ws.traj.xs);
        std::mem::swap(&mut self.grad_previous, &mut self.grad_current);
        let changed = self.project_gradient(cx.ws);
        // Polak–Ribière+ with restarts
        let gg_old = dot(&self.grad_previous, &self.grad_previous);
        let mut beta = 0.0;
        if !changed && gg_old > 0.0 {
            let num: f64 = self
                .grad_current
                .iter()
                .zip(&self.grad_previous)
                .map(|(g, o)| g * (g - o))
                .sum();
            beta = (num / gg_old).max(0.0);
        }
        self.steepest = beta == 0.0;
        for i in 0..self.dir.len() {
            self.dir[i] = if self.blocked[i] {
                0.0
            } else {
                -self.grad_current[i] + beta * self.dir[i]
            };
        }
        Ok(Step::accepted(new_cost, alpha, -alpha * self.slope))
    }

    /// The current iterate, with feedback gains from one ILQR backward pass.
    fn finish(&mut self, cx: &mut Context<'_, '_, D, C>, end: End) -> Result<End, Error> {
        cx.ws.traj.us.copy_from_slice(&self.us_current);
        cx.ws.traj.xs.copy_from_slice(&self.xs_current);
        feedback_gains(cx.p, cx.ws, cx.opts)?;
        Ok(End {
            gradient_norm: self.gradient_norm,
            ..end
        })
    }
}
