//! Reaching with any model from data ([`Model`]: a planar chain, torque- or
//! muscle-driven): the paper's reach cost (eq. 29/32) with the target given
//! as joint angles or as a hand position through the chain's kinematics.
//!
//! The cost is `½ Σ_j (θ_j(T) − θ*_j)² + ½ w_v Σ_j θ̇_j(T)² + Σ_k dt · ½ r |u_k|²`
//! for a joint-angle target, and `½ w_h |p(θ(T)) − p*|² + ½ w_v Σ θ̇_j(T)² + …`
//! for a hand target, `p(θ) = Σ_q l_q (cos φ_q, sin φ_q)` the end of the
//! last segment (shoulder at the origin, `φ_q = Σ_{j ≤ q} θ_j`).

// Index loops mirror the sums over segments they implement.
#![allow(clippy::needless_range_loop)]

use ilqr_core::{
    Bounds, Cost, Discretized, Hessians, Integrator, ModelResult, Problem, QuadraticCost,
};

use crate::error::{finite, non_negative, BiomechError};
use crate::model_file::Model;

/// [`ChainReach`]'s default control weight `r` (the paper's).
pub const DEFAULT_R: f64 = 1e-4;
/// [`ChainReach`]'s default hand weight `w_h` (1/m²): a 1 cm miss costs as
/// much as a 0.1 rad one with a joint-angle target.
pub const DEFAULT_HAND_WEIGHT: f64 = 100.0;

/// Where a [`ChainReach`] goes.
///
/// ```
/// use biomech_models::reach::Target;
/// let hand = Target::Hand([0.1, 0.5]);
/// # let _ = hand;
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// Joint angles θ* (rad), one per joint.
    Angles(Vec<f64>),
    /// A hand position p* (m), shoulder at the origin.
    Hand([f64; 2]),
}

/// A reach of a model from data: start at rest at `theta0` (activations
/// zero), reach `target` at `T = horizon · dt`.
///
/// ```
/// use biomech_models::reach::{ChainReach, Target};
/// let elbow = biomech_models::ModelFile::from_json(r#"{
///   "segments": [{"mass": 1.0, "length": 0.33, "com": 0.16, "inertia": 0.045}],
///   "joint_range": [[0.0, 3.0]]}"#)?.build()?;
/// let setup = ChainReach::new(elbow, vec![0.5], Target::Angles(vec![1.5]));
/// let problem = setup.problem()?;
/// let sol = ilqr_core::solve(&problem, Some(&setup.initial_controls()), &Default::default())?;
/// assert!((sol.final_state()[0] - 1.5).abs() < 1e-3);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct ChainReach {
    /// The model.
    pub model: Model,
    /// Start angles (rad), one per joint; at rest, activations zero.
    pub theta0: Vec<f64>,
    /// The target.
    pub target: Target,
    /// Time step (s), default 0.01.
    pub dt: f64,
    /// Number of steps, default 50 (T = 0.5 s).
    pub horizon: usize,
    /// Control weight `r`, default 1e-4 (the paper's).
    pub r: f64,
    /// Weight `w_h` of a hand target (1/m²), default 100 (a 1 cm miss
    /// costs as much as a 0.1 rad one with a joint-angle target).
    pub hand_weight: f64,
    /// Terminal weight on the joint velocities, default 0.
    pub terminal_velocity_weight: f64,
    /// Discretization, default explicit Euler.
    pub integrator: Integrator,
    /// Constant initial control: 0.1 for muscles (the paper's poor initial
    /// control), 0 for torques.
    pub initial_control: f64,
}

/// The terminal cost of a reach: joint angles against θ* (quadratic), or
/// the hand against p*; plus the running control cost and the terminal
/// velocity term.
#[derive(Debug, Clone)]
pub enum ReachCost {
    /// A joint-angle target: the quadratic cost.
    Angles(QuadraticCost),
    /// A hand target.
    Hand(HandCost),
}

/// `½ w_h |p(θ(T)) − p*|² + ½ w_v |θ̇(T)|²` terminal, `dt ½ r |u|²` running,
/// with exact derivatives (the Hessian of the hand term includes its
/// second-order part).
#[derive(Debug, Clone)]
pub struct HandCost {
    lengths: Vec<f64>,
    target: [f64; 2],
    hand_weight: f64,
    velocity_weight: f64,
    r: f64,
    dt: f64,
    n: usize,
}

impl HandCost {
    /// The cost `½ w_h |p(θ(T)) − p*|² + ½ w_v |θ̇(T)|²` terminal,
    /// `dt ½ r |u|²` running, of a chain of segments of `lengths` (1 to
    /// [`MAX_SEGMENTS`](crate::chain::MAX_SEGMENTS), proximal first, each
    /// positive) in states of dimension `state_dim` (θ, θ̇ first, then
    /// anything else, e.g. activations: at least `2 · lengths.len()`).
    ///
    /// `target` must be finite, `hand_weight`, `r` and `dt` positive and
    /// finite, `terminal_velocity_weight` non-negative and finite; an error
    /// names the argument.
    ///
    /// ```
    /// use biomech_models::reach::HandCost;
    /// use ilqr_core::Cost;
    /// let cost = HandCost::new(vec![0.3, 0.33], [0.3, 0.33], 100.0, 0.0, 1e-4, 0.01, 4)?;
    /// // θ = (0, π/2): the hand at (0.3, 0.33), on the target
    /// assert!(cost.terminal(&[0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0])? < 1e-20);
    /// assert!(HandCost::new(vec![0.3, 0.33], [0.3, 0.33], 100.0, 0.0, 1e-4, 0.01, 3).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(
        lengths: Vec<f64>,
        target: [f64; 2],
        hand_weight: f64,
        terminal_velocity_weight: f64,
        r: f64,
        dt: f64,
        state_dim: usize,
    ) -> Result<Self, BiomechError> {
        check_chain(&lengths, state_dim)?;
        finite("target", &target)?;
        crate::error::positive("hand_weight", hand_weight)?;
        non_negative("terminal_velocity_weight", terminal_velocity_weight)?;
        crate::error::positive("r", r)?;
        crate::error::positive("dt", dt)?;
        Ok(Self {
            lengths,
            target,
            hand_weight,
            velocity_weight: terminal_velocity_weight,
            r,
            dt,
            n: state_dim,
        })
    }

    /// The segment lengths (m), proximal first.
    pub fn lengths(&self) -> &[f64] {
        &self.lengths
    }
    /// The hand target p* (m).
    pub fn target(&self) -> [f64; 2] {
        self.target
    }
    /// The weight `w_h` of the hand term.
    pub fn hand_weight(&self) -> f64 {
        self.hand_weight
    }
    /// The terminal weight `w_v` on the joint velocities.
    pub fn terminal_velocity_weight(&self) -> f64 {
        self.velocity_weight
    }
    /// The control weight `r`.
    pub fn r(&self) -> f64 {
        self.r
    }
    /// The time step weighting the running cost.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// The state dimension.
    pub fn state_dim(&self) -> usize {
        self.n
    }

    /// The hand position and the absolute segment angles at joint angles θ.
    fn hand(&self, theta: &[f64]) -> ([f64; 2], [f64; crate::chain::MAX_SEGMENTS]) {
        hand_position(&self.lengths, theta)
    }

    /// The hand position, its Jacobian `∂p/∂θ_j = Σ_{q ≥ j} l_q (−sin φ_q,
    /// cos φ_q)` (row j) and the absolute segment angles at joint angles θ.
    #[allow(clippy::type_complexity)]
    pub(crate) fn hand_jacobian(
        &self,
        theta: &[f64],
    ) -> (
        [f64; 2],
        [[f64; 2]; crate::chain::MAX_SEGMENTS],
        [f64; crate::chain::MAX_SEGMENTS],
    ) {
        hand_jacobian(&self.lengths, theta)
    }
}

/// Checks a chain's segment `lengths` (1 to
/// [`MAX_SEGMENTS`](crate::chain::MAX_SEGMENTS), each positive and finite)
/// and that states of dimension `state_dim` hold its angles and velocities.
pub(crate) fn check_chain(lengths: &[f64], state_dim: usize) -> Result<(), BiomechError> {
    let k = lengths.len();
    if k == 0 || k > crate::chain::MAX_SEGMENTS {
        return Err(BiomechError::InvalidParameter {
            what: "lengths",
            reason: format!(
                "a chain has 1 to {} segments, got {k}",
                crate::chain::MAX_SEGMENTS
            ),
        });
    }
    for &l in lengths {
        crate::error::positive("lengths", l)?;
    }
    if state_dim < 2 * k {
        return Err(BiomechError::InvalidParameter {
            what: "state_dim",
            reason: format!(
                "must be at least {} (the angles and velocities of {k} joints), got {state_dim}",
                2 * k
            ),
        });
    }
    Ok(())
}

/// The hand position `p(θ) = Σ_q l_q (cos φ_q, sin φ_q)` of a chain of
/// segments `lengths` at joint angles θ, and the absolute segment angles
/// `φ_q = θ_1 + … + θ_q`.
pub(crate) fn hand_position(
    lengths: &[f64],
    theta: &[f64],
) -> ([f64; 2], [f64; crate::chain::MAX_SEGMENTS]) {
    let mut phi = [0.0; crate::chain::MAX_SEGMENTS];
    let (mut acc, mut p) = (0.0, [0.0, 0.0]);
    for (q, l) in lengths.iter().enumerate() {
        acc += theta[q];
        phi[q] = acc;
        p[0] += l * acc.cos();
        p[1] += l * acc.sin();
    }
    (p, phi)
}

/// The hand position, its Jacobian `∂p/∂θ_j = Σ_{q ≥ j} l_q (−sin φ_q,
/// cos φ_q)` (row j) and the absolute segment angles of a chain of segments
/// `lengths` at joint angles θ.
#[allow(clippy::type_complexity)]
pub(crate) fn hand_jacobian(
    lengths: &[f64],
    theta: &[f64],
) -> (
    [f64; 2],
    [[f64; 2]; crate::chain::MAX_SEGMENTS],
    [f64; crate::chain::MAX_SEGMENTS],
) {
    let k = lengths.len();
    let (p, phi) = hand_position(lengths, theta);
    let mut jac = [[0.0; 2]; crate::chain::MAX_SEGMENTS];
    for j in 0..k {
        for q in j..k {
            jac[j][0] -= lengths[q] * phi[q].sin();
            jac[j][1] += lengths[q] * phi[q].cos();
        }
    }
    (p, jac, phi)
}

impl Cost for HandCost {
    fn running(&self, _x: &[f64], u: &[f64], _k: usize) -> ModelResult<f64> {
        Ok(self.dt * 0.5 * self.r * u.iter().map(|v| v * v).sum::<f64>())
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        let k = self.lengths.len();
        let (p, _) = self.hand(&x[..k]);
        let (ex, ey) = (p[0] - self.target[0], p[1] - self.target[1]);
        let v2: f64 = x[k..2 * k].iter().map(|v| v * v).sum();
        Ok(0.5 * self.hand_weight * (ex * ex + ey * ey) + 0.5 * self.velocity_weight * v2)
    }
    fn running_derivatives(
        &self,
        _x: &[f64],
        u: &[f64],
        _k: usize,
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        let m = u.len();
        lx.fill(0.0);
        for (g, v) in lu.iter_mut().zip(u) {
            *g = self.dt * self.r * v;
        }
        hess.xx.fill(0.0);
        hess.ux.fill(0.0);
        hess.uu.fill(0.0);
        for i in 0..m {
            hess.uu[i * m + i] = self.dt * self.r;
        }
        Ok(())
    }
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        let (k, n) = (self.lengths.len(), self.n);
        let (p, jac, phi) = self.hand_jacobian(&x[..k]);
        let e = [p[0] - self.target[0], p[1] - self.target[1]];
        // ∂²p/∂θ_a∂θ_b = −Σ_{q ≥ max(a, b)} l_q (cos φ_q, sin φ_q)
        vx.fill(0.0);
        vxx.fill(0.0);
        let w = self.hand_weight;
        for a in 0..k {
            vx[a] = w * (jac[a][0] * e[0] + jac[a][1] * e[1]);
            for b in 0..k {
                let second: f64 = (a.max(b)..k)
                    .map(|q| -self.lengths[q] * (phi[q].cos() * e[0] + phi[q].sin() * e[1]))
                    .sum();
                vxx[a * n + b] = w * (jac[a][0] * jac[b][0] + jac[a][1] * jac[b][1] + second);
            }
        }
        for j in k..2 * k {
            vx[j] = self.velocity_weight * x[j];
            vxx[j * n + j] = self.velocity_weight;
        }
        Ok(())
    }
    /// The Gauss–Newton part of the terminal Hessian, `w_h JᵀJ` in the
    /// angles (J the hand's Jacobian) and `w_v I` in the velocities: the
    /// exact Hessian less the hand error times the hand's second
    /// derivatives, positive semi-definite.
    fn terminal_gauss_newton_hessian(&self, x: &[f64], vxx: &mut [f64]) -> ModelResult<bool> {
        let (k, n) = (self.lengths.len(), self.n);
        let (_, jac, _) = self.hand_jacobian(&x[..k]);
        vxx.fill(0.0);
        let w = self.hand_weight;
        for a in 0..k {
            for b in 0..k {
                vxx[a * n + b] = w * (jac[a][0] * jac[b][0] + jac[a][1] * jac[b][1]);
            }
        }
        for j in k..2 * k {
            vxx[j * n + j] = self.velocity_weight;
        }
        Ok(true)
    }
}

impl Cost for ReachCost {
    fn running(&self, x: &[f64], u: &[f64], k: usize) -> ModelResult<f64> {
        match self {
            ReachCost::Angles(c) => c.running(x, u, k),
            ReachCost::Hand(c) => c.running(x, u, k),
        }
    }
    fn terminal(&self, x: &[f64]) -> ModelResult<f64> {
        match self {
            ReachCost::Angles(c) => c.terminal(x),
            ReachCost::Hand(c) => c.terminal(x),
        }
    }
    fn running_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        k: usize,
        lx: &mut [f64],
        lu: &mut [f64],
        hess: Hessians<'_>,
    ) -> ModelResult<()> {
        match self {
            ReachCost::Angles(c) => c.running_derivatives(x, u, k, lx, lu, hess),
            ReachCost::Hand(c) => c.running_derivatives(x, u, k, lx, lu, hess),
        }
    }
    fn terminal_derivatives(&self, x: &[f64], vx: &mut [f64], vxx: &mut [f64]) -> ModelResult<()> {
        match self {
            ReachCost::Angles(c) => c.terminal_derivatives(x, vx, vxx),
            ReachCost::Hand(c) => c.terminal_derivatives(x, vx, vxx),
        }
    }
    fn terminal_gauss_newton_hessian(&self, x: &[f64], vxx: &mut [f64]) -> ModelResult<bool> {
        match self {
            ReachCost::Angles(_) => Ok(false),
            ReachCost::Hand(c) => c.terminal_gauss_newton_hessian(x, vxx),
        }
    }
}

/// A reach problem of a model from data.
pub type ChainReachProblem = Problem<Discretized<Model>, ReachCost>;

impl ChainReach {
    /// A reach with the defaults above.
    pub fn new(model: Model, theta0: Vec<f64>, target: Target) -> Self {
        let muscles = matches!(model, Model::Muscles(_));
        Self {
            model,
            theta0,
            target,
            dt: 0.01,
            horizon: 50,
            r: DEFAULT_R,
            hand_weight: DEFAULT_HAND_WEIGHT,
            terminal_velocity_weight: 0.0,
            integrator: Integrator::Euler,
            initial_control: if muscles { 0.1 } else { 0.0 },
        }
    }

    /// The initial control sequence (`horizon · m` values, all
    /// `initial_control`).
    pub fn initial_controls(&self) -> Vec<f64> {
        use ilqr_core::ContinuousDynamics;
        vec![self.initial_control; self.horizon * self.model.control_dim()]
    }

    /// Builds the problem: controls in `[0, 1]` for muscles, unbounded
    /// torques.
    pub fn problem(&self) -> Result<ChainReachProblem, BiomechError> {
        use ilqr_core::ContinuousDynamics;
        let (n, m, k) = (
            self.model.state_dim(),
            self.model.control_dim(),
            self.model.joints(),
        );
        crate::error::positive("dt", self.dt)?;
        crate::error::positive("r", self.r)?;
        non_negative("terminal_velocity_weight", self.terminal_velocity_weight)?;
        if self.horizon == 0 {
            return Err(BiomechError::InvalidParameter {
                what: "horizon",
                reason: "must be at least 1 step".into(),
            });
        }
        crate::error::check_len("theta0", &self.theta0, k)?;
        finite("theta0", &self.theta0)?;
        let cost = match &self.target {
            Target::Angles(target) => {
                crate::error::check_len("target", target, k)?;
                finite("target", target)?;
                let mut qf = vec![0.0; n];
                qf[..k].fill(1.0);
                qf[k..2 * k].fill(self.terminal_velocity_weight);
                let mut xt = vec![0.0; n];
                xt[..k].copy_from_slice(target);
                ReachCost::Angles(QuadraticCost::diagonal(
                    &vec![0.0; n],
                    &vec![self.r; m],
                    &qf,
                    &xt,
                    self.dt,
                )?)
            }
            Target::Hand(p) => {
                finite("target", p)?;
                crate::error::positive("hand_weight", self.hand_weight)?;
                ReachCost::Hand(HandCost::new(
                    self.model.lengths(),
                    *p,
                    self.hand_weight,
                    self.terminal_velocity_weight,
                    self.r,
                    self.dt,
                    n,
                )?)
            }
        };
        let mut x0 = vec![0.0; n];
        x0[..k].copy_from_slice(&self.theta0);
        let dynamics = self.integrator.discretize(self.model.clone(), self.dt, k)?;
        let problem = Problem::new(dynamics, cost, x0, self.horizon)?;
        Ok(if matches!(self.model, Model::Muscles(_)) {
            problem.with_bounds(Bounds::new(vec![0.0; m], vec![1.0; m])?)?
        } else {
            problem
        })
    }
}
