//! What the backward pass writes — the [`Policy`] and its
//! [`ValueFunction`] — and what it returns: the [`ExpectedReduction`], or
//! why it stopped ([`Failure`]).

use crate::error::ModelError;
use crate::linalg;

/// The affine feedback policy `δu_k = k_k + K_k δx_k` of an LQ solve: gains
/// `K_k` (m × n, row-major) and feedforward `k_k` (m) for k < N.
///
/// ```
/// use ilqr_core::lq::Policy;
/// let p = Policy::new(2, 1, 10);
/// assert_eq!((p.gain(3).len(), p.feedforward(3).len()), (2, 1));
/// assert_eq!(p.gains().len(), 10 * 2);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Policy {
    n: usize,
    m: usize,
    horizon: usize,
    pub(crate) gains: Vec<f64>,
    pub(crate) feedforward: Vec<f64>,
}

impl Policy {
    /// A zero policy for `horizon` steps of `n` states and `m` controls.
    pub fn new(n: usize, m: usize, horizon: usize) -> Self {
        Self {
            n,
            m,
            horizon,
            gains: vec![0.0; horizon * m * n],
            feedforward: vec![0.0; horizon * m],
        }
    }

    /// The number of steps N.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// `K_k` (m × n, row-major).
    #[inline]
    pub fn gain(&self, k: usize) -> &[f64] {
        let mn = self.m * self.n;
        &self.gains[k * mn..(k + 1) * mn]
    }

    /// `k_k` (m).
    #[inline]
    pub fn feedforward(&self, k: usize) -> &[f64] {
        &self.feedforward[k * self.m..(k + 1) * self.m]
    }

    /// Every gain, knot after knot (N · m · n).
    #[inline]
    pub fn gains(&self) -> &[f64] {
        &self.gains
    }

    /// Every feedforward, knot after knot (N · m).
    #[inline]
    pub fn feedforwards(&self) -> &[f64] {
        &self.feedforward
    }

    /// Resizes for `horizon` steps (contents not kept; within the largest
    /// horizon so far nothing is allocated).
    pub(crate) fn set_horizon(&mut self, horizon: usize) {
        self.gains.resize(horizon * self.m * self.n, 0.0);
        self.feedforward.resize(horizon * self.m, 0.0);
        self.horizon = horizon;
    }

    /// Zeroes the gains and feedforward unless all are finite, so that a
    /// solve never returns a NaN feedback law.
    pub(crate) fn clear_non_finite(&mut self) {
        if !linalg::all_finite(&self.gains) || !linalg::all_finite(&self.feedforward) {
            self.clear();
        }
    }

    /// Zeroes the gains and feedforward.
    pub(crate) fn clear(&mut self) {
        self.gains.fill(0.0);
        self.feedforward.fill(0.0);
    }
}

/// The optimal cost-to-go of an LQ problem under its [`Policy`]:
/// `V_k(δx) = ½ δxᵀ V_k δx + v_kᵀ δx + w_k` for k ≤ N (`V_N`, `v_N` the
/// terminal weights, `w_N = 0`), the Hessians `V_k` row-major.
///
/// ```
/// use ilqr_core::lq::ValueFunction;
/// let v = ValueFunction::new(2, 10);
/// assert_eq!((v.hessian(10).len(), v.gradient(10).len()), (4, 2));
/// assert_eq!(v.value(0, &[1.0, 2.0]), 0.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ValueFunction {
    pub(crate) n: usize,
    horizon: usize,
    /// Every knot's value function, or (`false`, [`ValueFunction::latest`])
    /// only the two newest of the backward pass.
    every_knot: bool,
    pub(crate) hessians: Vec<f64>,
    pub(crate) gradients: Vec<f64>,
    pub(crate) constants: Vec<f64>,
}

impl ValueFunction {
    /// A zero value function for `horizon` steps of `n` states.
    pub fn new(n: usize, horizon: usize) -> Self {
        Self::with_slots(n, horizon, true)
    }

    /// A value function that keeps only the two newest knots of a backward
    /// pass (after one, `V_0` and `V_1`): for the methods that read no
    /// other, whose sweep then writes the same two cache-resident slots
    /// at every knot instead of `(N + 1) n²` values (measured 4 % of the
    /// backward pass at (n, m, N) = (50, 20, 100), BENCHMARKS.md).
    pub(crate) fn latest(n: usize, horizon: usize) -> Self {
        Self::with_slots(n, horizon, false)
    }

    fn with_slots(n: usize, horizon: usize, every_knot: bool) -> Self {
        let mut v = Self {
            n,
            horizon: 0,
            every_knot,
            hessians: Vec::new(),
            gradients: Vec::new(),
            constants: Vec::new(),
        };
        v.set_horizon(horizon);
        v
    }

    /// Whether every knot's values are kept (else the two newest).
    #[inline(always)]
    pub(crate) fn keeps_every_knot(&self) -> bool {
        self.every_knot
    }

    /// Where knot `k`'s values are stored: `k`, or with two slots `k mod 2`
    /// (branch-free: a mask of all ones or of one bit).
    #[inline(always)]
    pub(crate) fn slot(&self, k: usize) -> usize {
        k & if self.every_knot { usize::MAX } else { 1 }
    }

    /// `V_k` (n × n).
    #[inline]
    pub fn hessian(&self, k: usize) -> &[f64] {
        let (nn, s) = (self.n * self.n, self.slot(k));
        &self.hessians[s * nn..(s + 1) * nn]
    }

    /// `v_k` (n).
    #[inline]
    pub fn gradient(&self, k: usize) -> &[f64] {
        let s = self.slot(k);
        &self.gradients[s * self.n..(s + 1) * self.n]
    }

    /// `w_k`: the cost-to-go from `δx_k = 0`.
    #[inline]
    pub fn constant(&self, k: usize) -> f64 {
        self.constants[self.slot(k)]
    }

    /// `V_k(δx)`: the cost from knot `k` in the state deviation `dx` (n)
    /// under the policy (for bounded controls, while no bound becomes
    /// active or inactive).
    pub fn value(&self, k: usize, dx: &[f64]) -> f64 {
        let n = self.n;
        let h = self.hessian(k);
        let quad: f64 = (0..n)
            .map(|i| dx[i] * linalg::dot(&h[i * n..(i + 1) * n], dx))
            .sum();
        0.5 * quad + linalg::dot(self.gradient(k), dx) + self.constant(k)
    }

    /// The number of steps N.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Resizes for `horizon` steps (contents not kept).
    pub(crate) fn set_horizon(&mut self, horizon: usize) {
        let n = self.n;
        let slots = if self.every_knot { horizon + 1 } else { 2 };
        self.hessians.resize(slots * n * n, 0.0);
        self.gradients.resize(slots * n, 0.0);
        self.constants.resize(slots, 0.0);
        self.horizon = horizon;
    }
}

/// The cost change the policy predicts when its feedforward is scaled by
/// α (and δx_0 = 0, no affine term): `α dv1 + α² dv2`.
///
/// ```
/// use ilqr_core::lq::ExpectedReduction;
/// let e = ExpectedReduction { dv1: -2.0, dv2: 1.0 };
/// assert_eq!(e.reduction(1.0), 1.0);
/// assert_eq!(e.reduction(0.5), 0.75);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExpectedReduction {
    /// `Σ_k k_kᵀ Q_u`.
    pub dv1: f64,
    /// `Σ_k ½ k_kᵀ Q_uu k_k`.
    pub dv2: f64,
}

impl ExpectedReduction {
    /// The predicted cost *reduction* for step α (positive for descent).
    #[inline]
    pub fn reduction(self, alpha: f64) -> f64 {
        -(alpha * self.dv1 + alpha * alpha * self.dv2)
    }
}

/// Why the backward pass stopped.
#[derive(Debug)]
pub(crate) enum Failure {
    /// `Q_uu + μI` is not positive definite at this knot.
    NotPositiveDefinite {
        /// The knot.
        knot: usize,
    },
    /// The Q-function's expansion is not finite (NaN or infinite data).
    NonFinite,
    /// A method's terms failed (user dynamics in DDP's second derivatives).
    Model(ModelError),
}
