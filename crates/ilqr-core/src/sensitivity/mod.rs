//! Sensitivities: derivatives of the optimal movement `(x*, u*)` and of the
//! optimal cost `J*` with respect to the problem's parameters, at a
//! converged solution, by the implicit function theorem.
//!
//! # The mathematics
//! With costates `λ` (the adjoint pass, the gradient of the cost-to-go)
//!
//! ```text
//! λ_N = φ_x(x_N),   λ_k = l_x(x_k, u_k, k) + A_kᵀ λ_{k+1}                    (S1)
//! ```
//!
//! the optimum is a stationary point of the Lagrangian
//! `L = Σ_k l_k + φ + Σ_k λ_{k+1}ᵀ (f_k − x_{k+1}) + λ_0ᵀ (x0 − x_0)`:
//! `l_u + B_kᵀ λ_{k+1} = 0` in every free control. Differentiating these
//! conditions (the KKT system) in a parameter `p` gives a linear system
//! whose matrix is that of an LQ problem ([`crate::lq`]) with the
//! dynamics' Jacobians `A_k`, `B_k` and the full second-order expansion
//!
//! ```text
//! H_k = ∇²_z l_k + Σ_i λ_{k+1,i} ∇²_z f_{k,i},   z = (x, u),   H_N = φ_xx      (S2)
//! ```
//!
//! — DDP's expansion at the solution (its `Q_uu` must be positive
//! definite: a strict minimum). A derivative in direction `dp` (a JVP,
//! [`Sensitivity::jvp`]) is the solution of that LQ problem from
//! `δx_0 = ∂_p x0 · dp` with the affine terms `c_k = ∂_p f_k · dp` and the
//! linear terms
//!
//! ```text
//! (q_k, r_k) = ∂_p ∇_z l_k · dp + Σ_i λ_{k+1,i} ∂_p ∇_z f_{k,i} · dp,   q_N = ∂_p φ_x · dp   (S3)
//! ```
//!
//! and the optimal cost changes by (the envelope theorem)
//!
//! ```text
//! dJ* = Σ_k ∂_p l_k dp + ∂_p φ dp + Σ_k λ_{k+1}ᵀ c_k + λ_0ᵀ δx_0.             (S4)
//! ```
//!
//! The matrix being symmetric, a vector–Jacobian product (a VJP, the
//! adjoint, [`Sensitivity::vjp`]) for `x̄`, `ū` is one more solve of the
//! same LQ problem, with linear terms `x̄`, `ū` from `δx_0 = 0`: its
//! trajectory `(a_x, a_u)` and its costates
//! `ν_N = H_N a_N + x̄_N`, `ν_k = H_xx a_x + H_uxᵀ a_u + x̄_k + A_kᵀ ν_{k+1}`
//! give, with `w_k = ν_k + J̄ λ_k` for a weight `J̄` on the optimal cost,
//!
//! ```text
//! ⟨x̄, dx⟩ + ⟨ū, du⟩ + J̄ dJ* = w_0ᵀ δx_0 + Σ_k [ w_{k+1}ᵀ c_k + a_kᵀ (q_k, r_k) ] + a_Nᵀ q_N
//!                               + J̄ (Σ_k ∂_p l_k dp + ∂_p φ dp),            (S5)
//! ```
//!
//! so that the gradient with respect to `x0` is `w_0` and every other
//! parameter's follows from its partial derivatives ([`Parameters`]).
//!
//! # When the derivatives are valid
//! - The solution has converged ([`Status::is_converged`]); any other
//!   status is [`Error::NotConverged`].
//! - It is a strict local minimum: `Q_uu` of the expansion (S2) is positive
//!   definite in the free controls at every knot; otherwise
//!   [`Error::NotMinimum`].
//! - Controls at a bound are held there (δu = 0): the derivative of the
//!   problem in which the active set does not change. Where a small change
//!   of the parameters would release a control from its bound (or push a
//!   free one onto it) the solution is not differentiable, and the result is
//!   a one-sided derivative at best.
//!
//! ```
//! use ilqr_core::sensitivity::Sensitivity;
//! use ilqr_core::{solve, LinearDynamics, Options, Problem, QuadraticCost};
//! // x_{k+1} = x_k + u_k, ½ Σ u² + ½ x_2², from x_0 = 3: u* = −x_0 / 3
//! let dynamics = LinearDynamics::new(vec![1.0], vec![1.0], 1, 1)?;
//! let cost = QuadraticCost::new(vec![0.0], vec![1.0], vec![1.0], vec![0.0], 1.0)?;
//! let problem = Problem::new(dynamics, cost, vec![3.0], 2)?;
//! let solution = solve(&problem, None, &Options::default())?;
//! let sens = Sensitivity::new(&problem, &solution)?;
//! // d u*_0 / d x_0 = −1/3, and dJ*/dx_0 = x_0 / 3 = 1
//! let adjoint = sens.vjp(None, Some(&[1.0, 0.0]), 0.0)?;
//! assert!((adjoint.x0()[0] + 1.0 / 3.0).abs() < 1e-12);
//! let adjoint = sens.vjp(None, None, 1.0)?;
//! assert!((adjoint.x0()[0] - 1.0).abs() < 1e-12);
//! # Ok::<(), ilqr_core::Error>(())
//! ```

mod parameters;

pub use parameters::{Block, FiniteDifferences, Parameters};

use crate::error::{check_finite, check_len, Error};
use crate::linalg;
use crate::lq::riccati::backward_pass_with;
use crate::lq::rollout::rollout_into;
use crate::lq::{Failure, Lq, Policy, ValueFunction, Workspace};
use crate::problem::{Cost, Dynamics, Hessians, Problem};
use crate::solution::{Solution, Status};

/// The linearisation and the exact second-order expansion (S2) of a
/// problem at a converged solution, from which [`Sensitivity::vjp`] and
/// [`Sensitivity::jvp`] compute derivatives of the solution by one LQ solve
/// each. Built by [`Sensitivity::new`], which checks that the solution is a
/// strict minimum.
#[derive(Debug, Clone)]
pub struct Sensitivity {
    n: usize,
    m: usize,
    horizon: usize,
    states: Vec<f64>,
    controls: Vec<f64>,
    /// `λ_0..=λ_N` (S1), (N + 1) · n.
    costates: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    /// `H_xx` of (S2) for k ≤ N.
    hxx: Vec<f64>,
    hux: Vec<f64>,
    huu: Vec<f64>,
    /// Whether each control (N · m) is held at its bound; `None` if none is.
    /// A held control is decoupled from the LQ problem (its column of `B_k`,
    /// its rows of `H_ux`, `H_uu` and its linear term zero, its diagonal of
    /// `H_uu` one), so that its optimal change is exactly zero.
    held: Option<Vec<bool>>,
}

/// What [`Sensitivity::vjp`] returns: the adjoint LQ solution `(a_x, a_u)`
/// and the weighted costates `w = ν + J̄ λ` of (S5), from which
/// [`Parameters::vjp`] forms gradients; the gradient with respect to `x0`
/// is [`Adjoint::x0`].
#[derive(Debug, Clone)]
pub struct Adjoint {
    /// `a_x`, (N + 1) · n.
    pub dx: Vec<f64>,
    /// `a_u`, N · m.
    pub du: Vec<f64>,
    /// `w_k = ν_k + J̄ λ_k`, (N + 1) · n.
    pub costates: Vec<f64>,
    /// The weight `J̄` on the optimal cost.
    pub cost_bar: f64,
    /// The state dimension n.
    n: usize,
}

impl Adjoint {
    /// The gradient with respect to the initial state, `w_0` (S5).
    pub fn x0(&self) -> &[f64] {
        &self.costates[..self.n]
    }
}

/// The terms of a JVP (S3, S4) for one tangent `dp`, summed over the
/// parameters ([`Parameters::jvp`] adds each one's): zeros from
/// [`Sensitivity::tangent_terms`].
#[derive(Debug, Clone, PartialEq)]
pub struct TangentTerms {
    /// `δx_0` (n).
    pub dx0: Vec<f64>,
    /// The affine terms `c_k = ∂_p f_k · dp`, N · n.
    pub c: Vec<f64>,
    /// The linear terms `q_k` of (S3), (N + 1) · n.
    pub q: Vec<f64>,
    /// The linear terms `r_k` of (S3), N · m.
    pub r: Vec<f64>,
    /// The explicit change of the cost `Σ_k ∂_p l_k dp + ∂_p φ dp` (S4).
    pub cost: f64,
}

/// What [`Sensitivity::jvp`] returns: the derivatives of the optimal states
/// `dx` ((N + 1) · n), controls `du` (N · m) and cost in the tangent's
/// direction.
#[derive(Debug, Clone)]
pub struct Tangent {
    /// `dx*`, (N + 1) · n.
    pub dx: Vec<f64>,
    /// `du*`, N · m.
    pub du: Vec<f64>,
    /// `dJ*` (S4).
    pub cost: f64,
}

impl Sensitivity {
    /// The expansion (S1, S2) of `problem` at `solution`: the Jacobians,
    /// the cost's derivatives and the dynamics' second derivatives
    /// contracted with the costates at every knot, and one backward pass to
    /// check that the solution is a strict minimum.
    ///
    /// Errors: [`Error::NotConverged`] for a solution whose status is not
    /// converged, [`Error::NotMinimum`] if `Q_uu` of the expansion is not
    /// positive definite in the free controls, [`Error::Invalid`] for a
    /// solution of another problem (other dimensions, another `x0`) or a
    /// non-finite expansion, and the model's errors.
    pub fn new<D: Dynamics, C: Cost>(
        problem: &Problem<D, C>,
        solution: &Solution,
    ) -> Result<Self, Error> {
        let (n, m, big_n) = (problem.state_dim(), problem.control_dim(), problem.horizon);
        if solution.status.is_converged()
            && (solution.n, solution.m, solution.horizon) != (n, m, big_n)
        {
            return Err(Error::Invalid {
                what: "solution",
                reason: format!(
                    "is of a problem of n = {}, m = {}, N = {}, not of this one (n = {n}, \
                     m = {m}, N = {big_n})",
                    solution.n, solution.m, solution.horizon
                ),
            });
        }
        Self::from_trajectory(
            problem,
            &solution.states,
            &solution.controls,
            solution.status,
        )
    }

    /// [`Sensitivity::new`] from a solution's states ((N + 1) · n), controls
    /// (N · m) and status, as a binding holds them.
    pub fn from_trajectory<D: Dynamics, C: Cost>(
        problem: &Problem<D, C>,
        states: &[f64],
        controls: &[f64],
        status: Status,
    ) -> Result<Self, Error> {
        if !status.is_converged() {
            return Err(Error::NotConverged {
                status: status.name(),
                message: status.message(),
            });
        }
        let (n, m, big_n) = (problem.state_dim(), problem.control_dim(), problem.horizon);
        check_len("solution.states", states, (big_n + 1) * n)?;
        check_len("solution.controls", controls, big_n * m)?;
        check_finite("solution.states", states)?;
        check_finite("solution.controls", controls)?;
        if states[..n] != problem.x0[..] {
            return Err(Error::Invalid {
                what: "solution",
                reason: format!(
                    "starts at x[0] = {:?}, but the problem's x0 is {:?}",
                    &states[..n],
                    problem.x0
                ),
            });
        }
        let (xs, us) = (&states[..big_n * n], controls);
        let mut a = vec![0.0; big_n * n * n];
        let mut b = vec![0.0; big_n * n * m];
        problem
            .dynamics
            .jacobians_along(0, xs, us, &mut a, &mut b)?;
        let mut lx = vec![0.0; big_n * n];
        let mut lu = vec![0.0; big_n * m];
        let mut hxx = vec![0.0; (big_n + 1) * n * n];
        let mut hux = vec![0.0; big_n * m * n];
        let mut huu = vec![0.0; big_n * m * m];
        problem.cost.running_derivatives_along(
            0,
            xs,
            us,
            &mut lx,
            &mut lu,
            Hessians {
                xx: &mut hxx[..big_n * n * n],
                ux: &mut hux,
                uu: &mut huu,
            },
        )?;
        let mut costates = vec![0.0; (big_n + 1) * n];
        problem.cost.terminal_derivatives(
            &states[big_n * n..],
            &mut costates[big_n * n..],
            &mut hxx[big_n * n * n..],
        )?;
        // (S1)
        for k in (0..big_n).rev() {
            let (head, tail) = costates.split_at_mut((k + 1) * n);
            let lambda = &mut head[k * n..];
            lambda.copy_from_slice(&lx[k * n..(k + 1) * n]);
            linalg::add_matvec_t(lambda, &a[k * n * n..(k + 1) * n * n], &tail[..n], n, n);
        }
        // (S2): the costates times the dynamics' second derivatives
        let (mut fxx, mut fux, mut fuu) = (vec![0.0; n * n], vec![0.0; m * n], vec![0.0; m * m]);
        for k in 0..big_n {
            problem.dynamics.second_derivatives(
                &xs[k * n..(k + 1) * n],
                &us[k * m..(k + 1) * m],
                k,
                &costates[(k + 1) * n..(k + 2) * n],
                Hessians {
                    xx: &mut fxx,
                    ux: &mut fux,
                    uu: &mut fuu,
                },
            )?;
            let add = |h: &mut [f64], f: &[f64]| h.iter_mut().zip(f).for_each(|(h, f)| *h += f);
            add(&mut hxx[k * n * n..(k + 1) * n * n], &fxx);
            add(&mut hux[k * m * n..(k + 1) * m * n], &fux);
            add(&mut huu[k * m * m..(k + 1) * m * m], &fuu);
        }
        for k in 0..=big_n {
            linalg::symmetrize(&mut hxx[k * n * n..(k + 1) * n * n], n);
        }
        for k in 0..big_n {
            linalg::symmetrize(&mut huu[k * m * m..(k + 1) * m * m], m);
        }
        for (what, v) in [
            ("sensitivity: the dynamics' Jacobians", &a),
            ("sensitivity: the dynamics' Jacobians", &b),
            ("sensitivity: the costates", &costates),
            ("sensitivity: the second-order expansion", &hxx),
            ("sensitivity: the second-order expansion", &hux),
            ("sensitivity: the second-order expansion", &huu),
        ] {
            if let Some(i) = v.iter().position(|v| !v.is_finite()) {
                return Err(Error::Invalid {
                    what,
                    reason: format!("entry {i} is not finite ({})", v[i]),
                });
            }
        }
        let held = problem
            .bounds
            .as_ref()
            .and_then(|bounds| held_controls(bounds.lower(), bounds.upper(), us, m));
        if let Some(held) = &held {
            for (j, _) in held.iter().enumerate().filter(|(_, &h)| h) {
                let (k, i) = (j / m, j % m);
                for r in 0..n {
                    b[k * n * m + r * m + i] = 0.0;
                }
                hux[k * m * n + i * n..k * m * n + (i + 1) * n].fill(0.0);
                let uu = &mut huu[k * m * m..(k + 1) * m * m];
                for l in 0..m {
                    uu[i * m + l] = 0.0;
                    uu[l * m + i] = 0.0;
                }
                uu[i * m + i] = 1.0;
            }
        }
        let sens = Self {
            n,
            m,
            horizon: big_n,
            states: states.to_vec(),
            controls: controls.to_vec(),
            costates,
            a,
            b,
            hxx,
            hux,
            huu,
            held,
        };
        // the strict-minimum check: one backward pass
        let zeros = (vec![0.0; (big_n + 1) * n], vec![0.0; big_n * m]);
        sens.lq_solve(&zeros.0, &zeros.1, None, &vec![0.0; n])?;
        Ok(sens)
    }

    /// State dimension n.
    pub fn state_dim(&self) -> usize {
        self.n
    }
    /// Control dimension m.
    pub fn control_dim(&self) -> usize {
        self.m
    }
    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.horizon
    }
    /// The solution's state `x_k`.
    pub fn x(&self, k: usize) -> &[f64] {
        &self.states[k * self.n..(k + 1) * self.n]
    }
    /// The solution's control `u_k`.
    pub fn u(&self, k: usize) -> &[f64] {
        &self.controls[k * self.m..(k + 1) * self.m]
    }
    /// The costate `λ_k` (S1), k ≤ N.
    pub fn costate(&self, k: usize) -> &[f64] {
        &self.costates[k * self.n..(k + 1) * self.n]
    }
    /// Whether control `i` of knot `k` is held at its bound.
    pub fn is_held(&self, k: usize, i: usize) -> bool {
        self.held.as_ref().is_some_and(|h| h[k * self.m + i])
    }

    /// Zero terms of a JVP, to which [`Parameters::jvp`] adds.
    pub fn tangent_terms(&self) -> TangentTerms {
        let (n, m, big_n) = (self.n, self.m, self.horizon);
        TangentTerms {
            dx0: vec![0.0; n],
            c: vec![0.0; big_n * n],
            q: vec![0.0; (big_n + 1) * n],
            r: vec![0.0; big_n * m],
            cost: 0.0,
        }
    }

    /// The adjoint (S5) of the loss weights `x_bar` ((N + 1) · n, the
    /// gradient of a loss with respect to the optimal states), `u_bar`
    /// (N · m, with respect to the optimal controls; `None`: zeros) and
    /// `cost_bar` (with respect to the optimal cost): one LQ solve.
    /// [`Adjoint::x0`] is the gradient with respect to `x0`;
    /// [`Parameters::vjp`] gives every other parameter's.
    pub fn vjp(
        &self,
        x_bar: Option<&[f64]>,
        u_bar: Option<&[f64]>,
        cost_bar: f64,
    ) -> Result<Adjoint, Error> {
        let (n, m, big_n) = (self.n, self.m, self.horizon);
        let q = weights("x_bar", x_bar, (big_n + 1) * n)?;
        let r = weights("u_bar", u_bar, big_n * m)?;
        if !cost_bar.is_finite() {
            return Err(Error::NonFinite {
                what: "cost_bar",
                index: 0,
                value: cost_bar,
            });
        }
        let (dx, du) = self.lq_solve(&q, &r, None, &vec![0.0; n])?;
        let mut costates = self.lq_costates(&dx, &du, &q);
        for (w, l) in costates.iter_mut().zip(&self.costates) {
            *w += cost_bar * l;
        }
        Ok(Adjoint {
            dx,
            du,
            costates,
            cost_bar,
            n,
        })
    }

    /// The derivatives of the optimal trajectory and cost in the direction
    /// whose terms (S3) are `terms`: one LQ solve.
    pub fn jvp(&self, terms: &TangentTerms) -> Result<Tangent, Error> {
        let (n, m, big_n) = (self.n, self.m, self.horizon);
        for (what, v, len) in [
            ("terms.dx0", &terms.dx0, n),
            ("terms.c", &terms.c, big_n * n),
            ("terms.q", &terms.q, (big_n + 1) * n),
            ("terms.r", &terms.r, big_n * m),
        ] {
            check_len(what, v, len)?;
            check_finite(what, v)?;
        }
        if !terms.cost.is_finite() {
            return Err(Error::NonFinite {
                what: "terms.cost",
                index: 0,
                value: terms.cost,
            });
        }
        let (dx, du) = self.lq_solve(&terms.q, &terms.r, Some(&terms.c), &terms.dx0)?;
        // (S4)
        let mut cost = terms.cost + linalg::dot(self.costate(0), &terms.dx0);
        for k in 0..big_n {
            cost += linalg::dot(self.costate(k + 1), &terms.c[k * n..(k + 1) * n]);
        }
        Ok(Tangent { dx, du, cost })
    }

    /// The gradient `∂/∂p` of (S5) for the parameters `params`, one value
    /// per parameter (in the order of [`Parameters::blocks`]).
    pub fn gradient<P: Parameters + ?Sized>(
        &self,
        params: &P,
        adjoint: &Adjoint,
    ) -> Result<Vec<f64>, Error> {
        let mut grad = vec![0.0; parameters::count(&params.blocks())];
        params.vjp(self, adjoint, &mut grad)?;
        Ok(grad)
    }

    /// Solves the LQ problem of the expansion with linear terms `q`, `r`,
    /// affine terms `c` from `dx0`, the held controls fixed.
    fn lq_solve(
        &self,
        q: &[f64],
        r: &[f64],
        c: Option<&[f64]>,
        dx0: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), Error> {
        let (n, m, big_n) = (self.n, self.m, self.horizon);
        let r_free: Vec<f64>;
        let r = match &self.held {
            Some(held) => {
                r_free = r
                    .iter()
                    .zip(held)
                    .map(|(&r, &h)| if h { 0.0 } else { r })
                    .collect();
                &r_free[..]
            }
            None => r,
        };
        let mut lq = Lq::new(n, m, big_n, &self.a, &self.b, &self.hxx, &self.huu)
            .with_cross(&self.hux)
            .with_linear(Some(q), Some(r));
        if let Some(c) = c {
            lq = lq.with_affine(c);
        }
        lq.validate()?;
        let mut policy = Policy::new(n, m, big_n);
        let mut value = ValueFunction::latest(n, big_n);
        let mut ws = Workspace::new(n, m);
        backward_pass_with(&lq, 0.0, &mut ws, &mut policy, &mut value, &mut ()).map_err(
            |f| match f {
                Failure::NotPositiveDefinite { knot } => Error::NotMinimum { knot },
                Failure::NonFinite => Error::Invalid {
                    what: "sensitivity",
                    reason: "the LQ recursion of the expansion overflowed".into(),
                },
                Failure::Model(e) => Error::Model(e),
            },
        )?;
        let mut dx = vec![0.0; (big_n + 1) * n];
        let mut du = vec![0.0; big_n * m];
        rollout_into(&lq, &policy, 1.0, dx0, &mut dx, &mut du, None);
        Ok((dx, du))
    }

    /// The costates of an LQ solution `(dx, du)` with linear terms `q`:
    /// `ν_N = H_N dx_N + q_N`, `ν_k = H_xx dx_k + H_uxᵀ du_k + q_k + A_kᵀ ν_{k+1}`.
    fn lq_costates(&self, dx: &[f64], du: &[f64], q: &[f64]) -> Vec<f64> {
        let (n, m, big_n) = (self.n, self.m, self.horizon);
        let mut nu = q.to_vec();
        for k in (0..=big_n).rev() {
            let (head, tail) = nu.split_at_mut((k + 1) * n);
            let nu_k = &mut head[k * n..];
            linalg::add_matvec(
                nu_k,
                &self.hxx[k * n * n..(k + 1) * n * n],
                &dx[k * n..(k + 1) * n],
                n,
                n,
            );
            if k < big_n {
                linalg::add_matvec_t(
                    nu_k,
                    &self.hux[k * m * n..(k + 1) * m * n],
                    &du[k * m..(k + 1) * m],
                    m,
                    n,
                );
                linalg::add_matvec_t(nu_k, &self.a[k * n * n..(k + 1) * n * n], &tail[..n], n, n);
            }
        }
        nu
    }
}

/// Which controls `us` (N · m) are on a bound of the box `lower`, `upper`
/// (m each), to within rounding; `None` if none is.
fn held_controls(lower: &[f64], upper: &[f64], us: &[f64], m: usize) -> Option<Vec<bool>> {
    let on =
        |u: f64, b: f64| b.is_finite() && (u - b).abs() <= 4.0 * f64::EPSILON * b.abs().max(1.0);
    let held: Vec<bool> = us
        .iter()
        .enumerate()
        .map(|(j, &u)| on(u, lower[j % m]) || on(u, upper[j % m]))
        .collect();
    held.iter().any(|&h| h).then_some(held)
}

/// `v` checked to be `len` finite values, or zeros.
fn weights(what: &'static str, v: Option<&[f64]>, len: usize) -> Result<Vec<f64>, Error> {
    match v {
        Some(v) => {
            check_len(what, v, len)?;
            check_finite(what, v)?;
            Ok(v.to_vec())
        }
        None => Ok(vec![0.0; len]),
    }
}
