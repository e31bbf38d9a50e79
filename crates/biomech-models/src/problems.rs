//! The paper's three optimal control problems, with every number the paper
//! leaves open fixed (the repository's `docs/models.md` lists them all with
//! their sources), as settings structs with plain public fields: change any
//! field, then call `problem()`.

use ilqr_core::{Bounds, Discretized, Integrator, Problem, QuadraticCost};

use crate::arm::{ArmParams, TorqueArm};
use crate::error::{finite, non_negative, positive, BiomechError};
use crate::muscle::{MuscleArm, MuscleParams, MUSCLES};
use crate::pendulum::{Pendulum, PendulumParams};

fn check_common(dt: f64, horizon: usize, r: f64) -> Result<(), BiomechError> {
    positive("dt", dt)?;
    positive("r", r)?;
    if horizon == 0 {
        return Err(BiomechError::InvalidParameter {
            what: "horizon",
            reason: "must be at least 1 step".into(),
        });
    }
    Ok(())
}

/// The pendulum swing-up of section 3.3 (eq. 35), with the defaults of the
/// repository's `docs/models.md` (section 1).
///
/// Cost `½ (w1 x1(T)² + w2 x2(T)²) + ½ Σ dt r u²` around `target`, control
/// unbounded.
///
/// **Assumptions** (not in the paper): `dt = 0.01` s with explicit Euler,
/// `T = 2` s (`horizon = 200`), start hanging straight down at rest
/// `x0 = (π, 0)` (the paper's S2). Fig. 2C's other starts are
/// [`PendulumSwingUp::start_grid`] over `θ ∈ [−π, π]`, `θ̇ ∈ [−4, 4]`
/// (also an assumption).
///
/// ```
/// use biomech_models::PendulumSwingUp;
/// let setup = PendulumSwingUp::default();
/// let problem = setup.problem()?;
/// let rollout = problem.rollout(&setup.initial_controls())?;
/// assert!((rollout.cost - std::f64::consts::PI.powi(2) / 2.0).abs() < 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PendulumSwingUp {
    /// Physical parameters (paper values).
    pub params: PendulumParams,
    /// Time step (s), default 0.01 **\[assumed\]**.
    pub dt: f64,
    /// Number of steps N, default 200 (T = 2 s) **\[assumed\]**.
    pub horizon: usize,
    /// Initial state, default `(π, 0)` (hanging down at rest) **\[assumed\]**.
    pub x0: [f64; 2],
    /// Goal state, default `(0, 0)` (upright at rest).
    pub target: [f64; 2],
    /// Terminal weights on `(θ, θ̇)`, default `(1, 1)` (eq. 35).
    pub terminal_weights: [f64; 2],
    /// Control weight `r`, default 1e-5 (eq. 35).
    pub r: f64,
    /// Discretization, default explicit Euler **\[assumed\]**.
    pub integrator: Integrator,
    /// Constant initial control (N m), default 0 (the paper's "u_k = 0").
    pub initial_control: f64,
}

impl Default for PendulumSwingUp {
    fn default() -> Self {
        Self {
            params: PendulumParams::default(),
            dt: 0.01,
            horizon: 200,
            x0: [std::f64::consts::PI, 0.0],
            target: [0.0, 0.0],
            terminal_weights: [1.0, 1.0],
            r: 1e-5,
            integrator: Integrator::Euler,
            initial_control: 0.0,
        }
    }
}

/// The pendulum problem type.
pub type PendulumProblem = Problem<Discretized<Pendulum>, QuadraticCost>;
/// The torque-arm problem type.
pub type TorqueArmProblem = Problem<Discretized<TorqueArm>, QuadraticCost>;
/// The muscle-arm problem type.
pub type MuscleArmProblem = Problem<Discretized<MuscleArm>, QuadraticCost>;

impl PendulumSwingUp {
    /// Builds the problem (dynamics with its discretizer and `dt`, cost,
    /// `x0`, horizon; no bounds).
    pub fn problem(&self) -> Result<PendulumProblem, BiomechError> {
        check_common(self.dt, self.horizon, self.r)?;
        finite("x0", &self.x0)?;
        let sys = Pendulum::new(self.params)?;
        let dynamics = self.integrator.discretize(sys, self.dt, 1)?;
        let cost = QuadraticCost::diagonal(
            &[0.0, 0.0],
            &[self.r],
            &self.terminal_weights,
            &self.target,
            self.dt,
        )?;
        Ok(Problem::new(
            dynamics,
            cost,
            self.x0.to_vec(),
            self.horizon,
        )?)
    }

    /// The default initial control sequence (`horizon` values).
    pub fn initial_controls(&self) -> Vec<f64> {
        vec![self.initial_control; self.horizon]
    }

    /// A `rows × cols` grid of starting states over `θ ∈ [−π, π]`,
    /// `θ̇ ∈ [−4, 4]` rad/s **\[assumed\]** (Fig. 2C), row by row in `θ̇`.
    ///
    /// ```
    /// use biomech_models::PendulumSwingUp;
    /// let g = PendulumSwingUp::start_grid(3, 5);
    /// assert_eq!(g.len(), 15);
    /// assert_eq!(g[0], [-std::f64::consts::PI, -4.0]);
    /// ```
    pub fn start_grid(rows: usize, cols: usize) -> Vec<[f64; 2]> {
        let lin = |i: usize, n: usize, lo: f64, hi: f64| {
            if n <= 1 {
                0.5 * (lo + hi)
            } else {
                lo + (hi - lo) * i as f64 / (n - 1) as f64
            }
        };
        let pi = std::f64::consts::PI;
        let mut out = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                out.push([lin(c, cols, -pi, pi), lin(r, rows, -4.0, 4.0)]);
            }
        }
        out
    }
}

/// The torque-controlled arm reach of section 3.1 (eq. 29), with the
/// defaults of the repository's `docs/models.md` (section 2): cost
/// `½ |θ(T) − θ*|² + ½ w_v |θ̇(T)|² + ½ Σ dt r τᵀτ`, torques unbounded.
///
/// **Assumptions** (not in the paper): `dt = 0.01` s with explicit Euler,
/// `T = 0.5` s (`horizon = 50`), start at rest at `θ0 = (0.2, 0.5)` rad.
/// The terminal velocity weight `w_v` is an extension, default 0 (the
/// paper's cost).
///
/// ```
/// use biomech_models::TorqueArmReach;
/// let setup = TorqueArmReach::default();
/// let rollout = setup.problem()?.rollout(&setup.initial_controls())?;
/// assert!((rollout.cost - 0.82).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueArmReach {
    /// Arm parameters (paper values).
    pub arm: ArmParams,
    /// Time step (s), default 0.01 **\[assumed\]**.
    pub dt: f64,
    /// Number of steps N, default 50 (T = 0.5 s) **\[assumed\]**.
    pub horizon: usize,
    /// Initial state, default `(0.2, 0.5, 0, 0)` **\[assumed\]**.
    pub x0: [f64; 4],
    /// Target posture `θ*`, default `(1, 1.5)` rad (the paper's Fig. 2).
    pub target: [f64; 2],
    /// Control weight `r`, default 1e-4 (eq. 29).
    pub r: f64,
    /// Terminal weight on the joint velocities, default 0 (not in the paper).
    pub terminal_velocity_weight: f64,
    /// Discretization, default explicit Euler **\[assumed\]**.
    pub integrator: Integrator,
    /// Constant initial torques (N m), default `(0, 0)`.
    pub initial_control: [f64; 2],
}

impl Default for TorqueArmReach {
    fn default() -> Self {
        Self {
            arm: ArmParams::default(),
            dt: 0.01,
            horizon: 50,
            x0: [0.2, 0.5, 0.0, 0.0],
            target: [1.0, 1.5],
            r: 1e-4,
            terminal_velocity_weight: 0.0,
            integrator: Integrator::Euler,
            initial_control: [0.0, 0.0],
        }
    }
}

impl TorqueArmReach {
    /// Builds the problem (no bounds).
    pub fn problem(&self) -> Result<TorqueArmProblem, BiomechError> {
        check_common(self.dt, self.horizon, self.r)?;
        finite("x0", &self.x0)?;
        finite("target", &self.target)?;
        non_negative("terminal_velocity_weight", self.terminal_velocity_weight)?;
        let sys = TorqueArm::new(self.arm)?;
        let dynamics = self.integrator.discretize(sys, self.dt, 2)?;
        let wv = self.terminal_velocity_weight;
        let cost = QuadraticCost::diagonal(
            &[0.0; 4],
            &[self.r, self.r],
            &[1.0, 1.0, wv, wv],
            &[self.target[0], self.target[1], 0.0, 0.0],
            self.dt,
        )?;
        Ok(Problem::new(
            dynamics,
            cost,
            self.x0.to_vec(),
            self.horizon,
        )?)
    }

    /// The default initial control sequence (`2 · horizon` values).
    pub fn initial_controls(&self) -> Vec<f64> {
        self.initial_control.repeat(self.horizon)
    }
}

/// The muscle-arm reach of section 3.2 (eq. 32), with the defaults of the
/// repository's `docs/models.md` (section 3.7): cost
/// `½ |θ(T) − θ*|² + ½ w_v |θ̇(T)|² + ½ Σ dt r uᵀu`, controls bounded in
/// `[u_min, u_max]^6`.
///
/// **Assumptions** (not in the paper): `dt = 0.01` s with explicit Euler,
/// `T = 0.5` s (`horizon = 50`), start at rest with zero activation at
/// `θ0 = (0.2, 0.5)` rad, controls bounded in `[0, 1]^6` (`A(a, l)` is
/// undefined for `a < 0`, and neural input is non-negative).
/// The terminal velocity weight `w_v` is an extension, default 0.
///
/// The default initial control is the paper's "poor initial control" of
/// Fig. 3, constant `u = 0.1`, not `u = 0`: from `a = 0` with `u = 0` the
/// activation curve `A(a, l)` is flat (`∂A/∂a = 0` at `a = 0`), so `u = 0`
/// is a stationary point where the gradient of the cost vanishes exactly
/// and no gradient-based method can leave it. Fig. 4/5's random starts are
/// [`MuscleArmReach::random_initial_controls`].
///
/// ```
/// use biomech_models::MuscleArmReach;
/// let setup = MuscleArmReach::default();
/// let rollout = setup.problem()?.rollout(&setup.initial_controls())?;
/// assert!((rollout.cost - 1.023968282).abs() < 1e-6);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleArmReach {
    /// Arm parameters (paper values).
    pub arm: ArmParams,
    /// Muscle parameters (see [`MuscleParams`] for its assumptions).
    pub muscles: MuscleParams,
    /// Time step (s), default 0.01 **\[assumed\]**.
    pub dt: f64,
    /// Number of steps N, default 50 (T = 0.5 s) **\[assumed\]**.
    pub horizon: usize,
    /// Initial state `(θ, θ̇, a)`, default `(0.2, 0.5, 0, 0, 0, …, 0)`
    /// **\[assumed\]**.
    pub x0: [f64; 10],
    /// Target posture `θ*`, default `(1, 1.5)` rad.
    pub target: [f64; 2],
    /// Control weight `r`, default 1e-4 (eq. 32).
    pub r: f64,
    /// Terminal weight on the joint velocities, default 0 (not in the paper).
    pub terminal_velocity_weight: f64,
    /// Lower control bound, default 0 **\[assumed\]**.
    pub u_min: f64,
    /// Upper control bound, default 1 **\[assumed\]**.
    pub u_max: f64,
    /// Discretization, default explicit Euler **\[assumed\]**.
    pub integrator: Integrator,
    /// Constant initial control, default 0.1 (Fig. 3's "poor initial
    /// control"; see the type docs for why not 0).
    pub initial_control: f64,
}

impl Default for MuscleArmReach {
    fn default() -> Self {
        let mut x0 = [0.0; 10];
        x0[0] = 0.2;
        x0[1] = 0.5;
        Self {
            arm: ArmParams::default(),
            muscles: MuscleParams::default(),
            dt: 0.01,
            horizon: 50,
            x0,
            target: [1.0, 1.5],
            r: 1e-4,
            terminal_velocity_weight: 0.0,
            u_min: 0.0,
            u_max: 1.0,
            integrator: Integrator::Euler,
            initial_control: 0.1,
        }
    }
}

impl MuscleArmReach {
    /// The muscle arm of these settings.
    ///
    /// ```
    /// use biomech_models::MuscleArmReach;
    /// let arm = MuscleArmReach::default().model()?;
    /// assert!((arm.length_scales()[5] + 1.8264).abs() < 1e-4);
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub fn model(&self) -> Result<MuscleArm, BiomechError> {
        MuscleArm::new(self.arm, self.muscles)
    }

    /// Builds the problem, with bounds `[u_min, u_max]^6`.
    pub fn problem(&self) -> Result<MuscleArmProblem, BiomechError> {
        check_common(self.dt, self.horizon, self.r)?;
        finite("x0", &self.x0)?;
        finite("target", &self.target)?;
        non_negative("terminal_velocity_weight", self.terminal_velocity_weight)?;
        let dynamics = self.integrator.discretize(self.model()?, self.dt, 2)?;
        let wv = self.terminal_velocity_weight;
        let mut qf = [0.0; 10];
        qf[..4].copy_from_slice(&[1.0, 1.0, wv, wv]);
        let mut xt = [0.0; 10];
        xt[..2].copy_from_slice(&self.target);
        let cost = QuadraticCost::diagonal(&[0.0; 10], &[self.r; MUSCLES], &qf, &xt, self.dt)?;
        let bounds = Bounds::new(vec![self.u_min; MUSCLES], vec![self.u_max; MUSCLES])?;
        Ok(Problem::new(dynamics, cost, self.x0.to_vec(), self.horizon)?.with_bounds(bounds)?)
    }

    /// The default initial control sequence (`6 · horizon` values, all
    /// `initial_control`).
    pub fn initial_controls(&self) -> Vec<f64> {
        vec![self.initial_control; MUSCLES * self.horizon]
    }

    /// Initial controls drawn i.i.d. uniform in `[u_min, u_max]` per muscle
    /// and time step from a generator seeded with `seed` (splitmix64), for
    /// the random starts of Fig. 4 and 5 **\[assumed\]**. The same seed gives
    /// the same sequence on every platform. It is sequence `i` of the core's
    /// [`random_initial_controls`](ilqr_core::random_initial_controls) for
    /// this problem drawn from `seed − i`.
    ///
    /// ```
    /// use biomech_models::MuscleArmReach;
    /// let s = MuscleArmReach::default();
    /// let u = s.random_initial_controls(7);
    /// assert_eq!(u.len(), 300);
    /// assert!(u.iter().all(|v| (0.0..=1.0).contains(v)));
    /// assert_eq!(u, s.random_initial_controls(7));
    /// let starts = ilqr_core::random_initial_controls(&s.problem()?, 3, 5, None)?;
    /// assert_eq!(starts[2], u);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn random_initial_controls(&self, seed: u64) -> Vec<f64> {
        random_controls(MUSCLES * self.horizon, self.u_min, self.u_max, seed)
    }
}

/// The random initial controls of the convergence benchmark and of
/// Figs. 4–5: `len` values i.i.d. uniform in `[lo, hi)`, splitmix64 seeded
/// with `seed` (the core's generator, re-exported).
pub use ilqr_core::batch::random_controls;
