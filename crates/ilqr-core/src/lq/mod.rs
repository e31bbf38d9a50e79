//! The time-varying linear-quadratic (LQ) problem and its solution by the
//! Riccati recursion: the subproblem every iteration of ILQR, DDP, iLQG and
//! the paper's ILQR solves (eq. 4 of Li & Todorov 2004), and a tool of its
//! own for LQ tracking and regulation problems.
//!
//! Over `N` steps of `n` states and `m` controls, minimise
//!
//! ```text
//! J = Σ_{k<N} [ ½ δx_kᵀ Q_k δx_k + δu_kᵀ S_k δx_k + ½ δu_kᵀ R_k δu_k + q_kᵀ δx_k + r_kᵀ δu_k ]
//!     + ½ δx_Nᵀ Q_N δx_N + q_Nᵀ δx_N
//! subject to  δx_{k+1} = A_k δx_k + B_k δu_k + c_k,   δx_0 given,
//!             lower ≤ offset_k + δu_k ≤ upper        (optional)
//! ```
//!
//! — in ILQR's terms the cost's quadratic expansion `l_xx`, `l_ux`, `l_uu`,
//! `l_x`, `l_u` (eq. 3) along a nominal trajectory, `δ` the deviations from
//! it, and the box the control bounds around the nominal controls (the
//! `offset`). [`Lq`] holds the problem as borrowed row-major slices.
//!
//! Two tiers, as in faer: [`solve`] allocates its result and does
//! everything; below it [`backward_pass`] (the Riccati recursion, eq.
//! 13–18, with a box QP per knot when the controls are bounded) and
//! [`rollout`] (the policy on the linear system) write into caller-owned
//! [`Policy`], [`ValueFunction`] and [`Workspace`], sized once, and
//! allocate nothing.
//!
//! ```
//! use ilqr_core::lq::{self, Lq};
//! // a double integrator, δx = (position, velocity), over 50 steps of 0.1 s,
//! // from rest at 1 to rest at 0: ½ |x_N|² + Σ ½ 0.01 u²
//! let (n, m, horizon, dt) = (2, 1, 50, 0.1);
//! let a = [1.0, dt, 0.0, 1.0].repeat(horizon);
//! let b = [0.0, dt].repeat(horizon);
//! let mut lxx = vec![0.0; (horizon + 1) * n * n];
//! lxx[horizon * n * n..].copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
//! let luu = vec![0.01; horizon];
//! let problem = Lq::new(n, m, horizon, &a, &b, &lxx, &luu);
//! let solution = lq::solve(&problem, &[1.0, 0.0])?;
//! let end = &solution.dx[horizon * n..];
//! assert!(end[0].abs() < 0.05 && end[1].abs() < 0.05);
//! // the value function predicts the optimal cost
//! assert!((solution.value.value(0, &[1.0, 0.0]) - solution.cost).abs() < 1e-12);
//! # Ok::<(), ilqr_core::Error>(())
//! ```

pub(crate) mod box_qp;
mod fixed;
mod problem;
pub(crate) mod riccati;
pub(crate) mod rollout;
mod solution;
mod workspace;

use crate::error::Error;

pub use problem::{ControlBox, Lq};
pub use riccati::backward_pass;
pub use rollout::rollout;
pub(crate) use solution::Failure;
pub use solution::{ExpectedReduction, Policy, ValueFunction};
pub(crate) use workspace::QFunction;
pub use workspace::Workspace;

/// What [`solve`] returns: the policy, its value function, the predicted
/// reduction, and the deviations `dx` ((N + 1) · n), `du` (N · m) of its
/// rollout from the given `δx_0`, with their cost.
#[derive(Debug, Clone)]
pub struct Solution {
    /// The optimal policy.
    pub policy: Policy,
    /// Its value function.
    pub value: ValueFunction,
    /// The reduction predicted from `δx_0 = 0`.
    pub expected: ExpectedReduction,
    /// The states of the rollout, knot after knot.
    pub dx: Vec<f64>,
    /// Its controls.
    pub du: Vec<f64>,
    /// Its cost `J`.
    pub cost: f64,
}

/// Solves the LQ problem from `δx_0 = dx0`: [`Lq::validate`],
/// [`backward_pass`] without regularisation, [`rollout`] and the cost.
/// Allocates its result; for repeated solves use the two stages with
/// buffers sized once.
///
/// A knot whose `R_k + B_kᵀ V_{k+1} B_k` (the Hessian of the cost-to-go in
/// `δu_k`) is not positive definite has no minimum: the error
/// [`Error::Definiteness`] names it.
///
/// ```
/// use ilqr_core::lq::{self, Lq};
/// // x_{k+1} = x_k + u_k, 2 steps, cost ½ Σ u² + ½ x_2², from x_0 = 3:
/// // the optimum spreads the move evenly, u = −1, −1, x_2 = 1
/// let p = Lq::new(1, 1, 2, &[1.0; 2], &[1.0; 2], &[0.0, 0.0, 1.0], &[1.0; 2]);
/// let s = lq::solve(&p, &[3.0])?;
/// assert!((s.du[0] + 1.0).abs() < 1e-14 && (s.du[1] + 1.0).abs() < 1e-14);
/// assert!((s.cost - 1.5).abs() < 1e-14);
/// # Ok::<(), ilqr_core::Error>(())
/// ```
pub fn solve(lq: &Lq<'_>, dx0: &[f64]) -> Result<Solution, Error> {
    lq.validate()?;
    let (n, m, big_n) = (lq.state_dim, lq.control_dim, lq.horizon);
    let mut policy = Policy::new(n, m, big_n);
    let mut value = ValueFunction::new(n, big_n);
    let mut ws = Workspace::new(n, m);
    let expected = backward_pass(lq, 0.0, &mut ws, &mut policy, &mut value)?;
    let mut dx = vec![0.0; (big_n + 1) * n];
    let mut du = vec![0.0; big_n * m];
    rollout(lq, &policy, 1.0, dx0, &mut dx, &mut du)?;
    let cost = lq.cost(&dx, &du)?;
    Ok(Solution {
        policy,
        value,
        expected,
        dx,
        du,
        cost,
    })
}
