//! The 2-link arm of section 3.1 (eq. 20–27), moving in the horizontal
//! plane, and its torque-controlled form.

use ilqr_core::{ContinuousDynamics, Hessians, ModelResult};

use crate::error::{check_len, finite, non_negative, positive, BiomechError};
use crate::params::{array, Param};

/// Inertial and friction parameters of the 2-link arm (section 3.1; all
/// values from the paper). Index 0 is the upper arm (shoulder joint),
/// index 1 the forearm (elbow joint).
///
/// The dynamics use `a1 = I1 + I2 + m2 l1²`, `a2 = m2 l1 s2`, `a3 = I2`
/// (eq. 24–26), so `mass[0]` and `com[0]` enter only through `inertia[0]`
/// (the moment of inertia of link 1 about the shoulder); they are kept for
/// completeness and kinematics.
///
/// `friction` is the joint friction matrix `B` (eq. 23), row-major;
/// setting it to zero gives the frictionless arm that other libraries model.
///
/// ```
/// use biomech_models::ArmParams;
/// let p = ArmParams::default();
/// assert!((p.a2() - 1.0 * 0.30 * 0.16).abs() < 1e-15);
/// let frictionless = ArmParams { friction: [0.0; 4], ..ArmParams::default() };
/// assert!(frictionless.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmParams {
    /// Link masses `m` (kg), default (1.4, 1.0).
    pub mass: [f64; 2],
    /// Link lengths `l` (m), default (0.30, 0.33).
    pub length: [f64; 2],
    /// Distance from each joint to its link's centre of mass `s` (m),
    /// default (0.11, 0.16).
    pub com: [f64; 2],
    /// Moments of inertia `I` (kg m²), default (0.025, 0.045).
    pub inertia: [f64; 2],
    /// Joint friction `B` (N m s/rad), row-major 2 × 2, default
    /// `[[0.05, 0.025], [0.025, 0.05]]`.
    pub friction: [f64; 4],
}

impl Default for ArmParams {
    fn default() -> Self {
        Self {
            mass: [1.4, 1.0],
            length: [0.30, 0.33],
            com: [0.11, 0.16],
            inertia: [0.025, 0.045],
            friction: [0.05, 0.025, 0.025, 0.05],
        }
    }
}

/// Positions of the elbow and the hand in the horizontal plane (m), with
/// the shoulder at the origin and `θ = 0` pointing along the x axis.
///
/// ```
/// use biomech_models::ArmParams;
/// let fk = ArmParams::default().forward_kinematics([0.0, 0.0]);
/// assert!((fk.hand[0] - 0.63).abs() < 1e-12 && fk.hand[1].abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPosition {
    /// Elbow position (x, y).
    pub elbow: [f64; 2],
    /// Hand (end of link 2) position (x, y).
    pub hand: [f64; 2],
}

impl ArmParams {
    /// Every parameter by name, in the order of the fields (see [`Param`]);
    /// `friction` has shape `[2, 2]`, the others `[2]`.
    ///
    /// ```
    /// use biomech_models::ArmParams;
    /// let mut p = ArmParams::default();
    /// let friction = ArmParams::FIELDS.iter().find(|f| f.name() == "friction").unwrap();
    /// assert_eq!(friction.shape(), [2, 2]);
    /// friction.set(&mut p, &[0.0; 4])?;
    /// assert_eq!(p.friction, [0.0; 4]);
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub const FIELDS: [Param<ArmParams>; 5] = [
        array!(mass, [2]),
        array!(length, [2]),
        array!(com, [2]),
        array!(inertia, [2]),
        array!(friction, [2, 2]),
    ];

    /// `a1 = I1 + I2 + m2 l1²` (eq. 24).
    pub fn a1(&self) -> f64 {
        self.inertia[0] + self.inertia[1] + self.mass[1] * self.length[0] * self.length[0]
    }
    /// `a2 = m2 l1 s2` (eq. 25).
    pub fn a2(&self) -> f64 {
        self.mass[1] * self.length[0] * self.com[1]
    }
    /// `a3 = I2` (eq. 26).
    pub fn a3(&self) -> f64 {
        self.inertia[1]
    }

    /// Checks that masses, lengths and inertias are positive, friction
    /// finite, and the mass matrix positive definite at every elbow angle
    /// (`a1 − a3 > 2 a2` suffices, and holds for any physical arm).
    pub fn validate(&self) -> Result<(), BiomechError> {
        for i in 0..2 {
            positive("arm.mass", self.mass[i])?;
            positive("arm.length", self.length[i])?;
            non_negative("arm.com", self.com[i])?;
            positive("arm.inertia", self.inertia[i])?;
        }
        finite("arm.friction", &self.friction)?;
        let (a1, a2, a3) = (self.a1(), self.a2(), self.a3());
        // det M = a3 (a1 - a3) - a2² cos² θ2 > 0 for all θ2
        if a3 * (a1 - a3) - a2 * a2 <= 0.0 {
            return Err(BiomechError::InvalidParameter {
                what: "arm",
                reason: format!(
                    "mass matrix is singular at some elbow angle: a3 (a1 - a3) = {} <= a2² = {}",
                    a3 * (a1 - a3),
                    a2 * a2
                ),
            });
        }
        Ok(())
    }

    /// The mass matrix `M(θ)` of eq. (21), row-major 2 × 2. It depends on
    /// the elbow angle only.
    ///
    /// ```
    /// use biomech_models::ArmParams;
    /// let m = ArmParams::default().mass_matrix([0.3, 1.0]);
    /// assert_eq!(m[1], m[2]);
    /// ```
    pub fn mass_matrix(&self, theta: [f64; 2]) -> [f64; 4] {
        let (a1, a2, a3) = (self.a1(), self.a2(), self.a3());
        let c = theta[1].cos();
        [a1 + 2.0 * a2 * c, a3 + a2 * c, a3 + a2 * c, a3]
    }

    /// Centripetal and Coriolis forces `C(θ, θ̇)` of eq. (22).
    ///
    /// ```
    /// use biomech_models::ArmParams;
    /// assert_eq!(ArmParams::default().coriolis([0.0, 1.0], [0.0, 0.0]), [0.0, 0.0]);
    /// ```
    pub fn coriolis(&self, theta: [f64; 2], theta_dot: [f64; 2]) -> [f64; 2] {
        let s = self.a2() * theta[1].sin();
        let (w1, w2) = (theta_dot[0], theta_dot[1]);
        [-w2 * (2.0 * w1 + w2) * s, w1 * w1 * s]
    }

    /// Kinetic energy `½ θ̇ᵀ M(θ) θ̇` (J) of a state `(θ1, θ2, θ̇1, θ̇2, …)`
    /// (only the first four entries are read).
    ///
    /// ```
    /// use biomech_models::ArmParams;
    /// let p = ArmParams::default();
    /// assert!((p.kinetic_energy(&[0.0, 0.0, 0.0, 1.0])? - 0.5 * p.a3()).abs() < 1e-15);
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub fn kinetic_energy(&self, x: &[f64]) -> Result<f64, BiomechError> {
        if x.len() < 4 {
            return Err(BiomechError::Dimension {
                what: "x",
                expected: 4,
                got: x.len(),
            });
        }
        let m = self.mass_matrix([x[0], x[1]]);
        let (w1, w2) = (x[2], x[3]);
        Ok(0.5 * (m[0] * w1 * w1 + 2.0 * m[1] * w1 * w2 + m[3] * w2 * w2))
    }

    /// Elbow and hand positions at joint angles `θ` (forward kinematics).
    pub fn forward_kinematics(&self, theta: [f64; 2]) -> ArmPosition {
        let [l1, l2] = self.length;
        let elbow = [l1 * theta[0].cos(), l1 * theta[0].sin()];
        let t12 = theta[0] + theta[1];
        ArmPosition {
            elbow,
            hand: [elbow[0] + l2 * t12.cos(), elbow[1] + l2 * t12.sin()],
        }
    }

    /// Forward kinematics along a flat trajectory of states of dimension
    /// `n ≥ 4` (for example [`ilqr_core::Solution::states`]).
    ///
    /// ```
    /// use biomech_models::ArmParams;
    /// let path = ArmParams::default().trajectory_kinematics(&[0.0; 8], 4)?;
    /// assert_eq!(path.len(), 2);
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub fn trajectory_kinematics(
        &self,
        states: &[f64],
        n: usize,
    ) -> Result<Vec<ArmPosition>, BiomechError> {
        if n < 4 || !states.len().is_multiple_of(n) {
            return Err(BiomechError::InvalidParameter {
                what: "states",
                reason: format!(
                    "must be a flat sequence of states of dimension n >= 4, got {} values with n = {n}",
                    states.len()
                ),
            });
        }
        Ok(states
            .chunks_exact(n)
            .map(|x| self.forward_kinematics([x[0], x[1]]))
            .collect())
    }
}

/// Shared arm mechanics: accelerations and their Jacobians, for the torque
/// arm and the muscle arm.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ArmCore {
    pub(crate) a1: f64,
    pub(crate) a2: f64,
    pub(crate) a3: f64,
    pub(crate) b: [f64; 4],
}

/// Intermediate quantities at one state.
pub(crate) struct ArmEval {
    /// `M⁻¹`, row-major.
    pub(crate) minv: [f64; 4],
    /// `θ̈`.
    pub(crate) acc: [f64; 2],
    /// `(sin θ2, cos θ2)`.
    pub(crate) sc2: (f64, f64),
}

impl ArmCore {
    pub(crate) fn new(p: &ArmParams) -> Self {
        Self {
            a1: p.a1(),
            a2: p.a2(),
            a3: p.a3(),
            b: p.friction,
        }
    }

    /// `θ̈ = M⁻¹ (τ − C − B θ̇)` (eq. 27).
    #[inline]
    pub(crate) fn eval(&self, x: &[f64], tau: [f64; 2]) -> ArmEval {
        let (s2, c2) = x[1].sin_cos();
        let (w1, w2) = (x[2], x[3]);
        let m11 = self.a1 + 2.0 * self.a2 * c2;
        let m12 = self.a3 + self.a2 * c2;
        let m22 = self.a3;
        let det = m11 * m22 - m12 * m12;
        let minv = [m22 / det, -m12 / det, -m12 / det, m11 / det];
        let s = self.a2 * s2;
        let h = [
            tau[0] + w2 * (2.0 * w1 + w2) * s - self.b[0] * w1 - self.b[1] * w2,
            tau[1] - w1 * w1 * s - self.b[2] * w1 - self.b[3] * w2,
        ];
        ArmEval {
            minv,
            acc: [
                minv[0] * h[0] + minv[1] * h[1],
                minv[2] * h[0] + minv[3] * h[1],
            ],
            sc2: (s2, c2),
        }
    }

    /// Writes rows 0–3 of `∂F/∂x` (row stride `n`) for the torque-free part:
    /// `∂θ̇/∂θ̇ = I` and `∂θ̈/∂(θ, θ̇)` holding `τ` fixed. Columns beyond 3 are
    /// left untouched (must be zeroed by the caller).
    #[inline]
    pub(crate) fn jacobian_rows(&self, x: &[f64], e: &ArmEval, fx: &mut [f64], n: usize) {
        let (s2, c2) = e.sc2;
        let (w1, w2) = (x[2], x[3]);
        for j in 0..4 {
            fx[j] = 0.0;
            fx[n + j] = 0.0;
        }
        fx[2] = 1.0;
        fx[n + 3] = 1.0;
        let mi = &e.minv;
        // ∂h/∂θ2 − (∂M/∂θ2) θ̈, with ∂M/∂θ2 = −a2 s2 [[2, 1], [1, 0]]
        let ac = self.a2 * c2;
        let as_ = self.a2 * s2;
        let dh = [
            w2 * (2.0 * w1 + w2) * ac + as_ * (2.0 * e.acc[0] + e.acc[1]),
            -w1 * w1 * ac + as_ * e.acc[0],
        ];
        // ∂h/∂θ̇ = −∂C/∂θ̇ − B
        let dh_dw = [
            2.0 * w2 * as_ - self.b[0],
            (2.0 * w1 + 2.0 * w2) * as_ - self.b[1],
            -2.0 * w1 * as_ - self.b[2],
            -self.b[3],
        ];
        for r in 0..2 {
            let row = &mut fx[(2 + r) * n..(2 + r) * n + 4];
            row[0] = 0.0;
            row[1] = mi[2 * r] * dh[0] + mi[2 * r + 1] * dh[1];
            row[2] = mi[2 * r] * dh_dw[0] + mi[2 * r + 1] * dh_dw[2];
            row[3] = mi[2 * r] * dh_dw[1] + mi[2 * r + 1] * dh_dw[3];
        }
    }
}

/// The torque-controlled 2-link arm: state `(θ1, θ2, θ̇1, θ̇2)`, control the
/// joint torques `τ` (N m), dynamics eq. (27). Jacobians are exact
/// (hand-derived); second derivatives use the core's finite differences of
/// the exact Jacobians.
///
/// ```
/// use biomech_models::{ArmParams, TorqueArm};
/// use ilqr_core::ContinuousDynamics;
/// let arm = TorqueArm::new(ArmParams::default())?;
/// let mut xd = [0.0; 4];
/// arm.derivative(&[0.2, 0.5, 0.0, 0.0], &[0.0, 0.0], &mut xd)?;
/// assert_eq!(xd, [0.0; 4]); // at rest without torque
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Copy)]
pub struct TorqueArm {
    params: ArmParams,
    core: ArmCore,
}

impl TorqueArm {
    /// A torque arm with validated parameters.
    pub fn new(params: ArmParams) -> Result<Self, BiomechError> {
        params.validate()?;
        Ok(Self {
            params,
            core: ArmCore::new(&params),
        })
    }
    /// The parameters.
    pub fn params(&self) -> &ArmParams {
        &self.params
    }
    /// Kinetic energy of a state (see [`ArmParams::kinetic_energy`]).
    ///
    /// ```
    /// use biomech_models::{ArmParams, TorqueArm};
    /// let arm = TorqueArm::new(ArmParams::default())?;
    /// assert_eq!(arm.kinetic_energy(&[0.0; 4])?, 0.0);
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub fn kinetic_energy(&self, x: &[f64]) -> Result<f64, BiomechError> {
        check_len("x", x, 4)?;
        self.params.kinetic_energy(x)
    }
}

impl ContinuousDynamics for TorqueArm {
    fn state_dim(&self) -> usize {
        4
    }
    fn control_dim(&self) -> usize {
        2
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        let e = self.core.eval(x, [u[0], u[1]]);
        xdot[0] = x[2];
        xdot[1] = x[3];
        xdot[2] = e.acc[0];
        xdot[3] = e.acc[1];
        Ok(())
    }
    /// Differences of the exact Jacobians along the states only: the
    /// torques enter linearly (`θ̈ = M⁻¹ (τ − …)`), so the second derivatives
    /// in them vanish, and the mixed ones come from the state directions.
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        ilqr_core::state_second_derivatives(self, x, u, w, out)
    }
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        let e = self.core.eval(x, [u[0], u[1]]);
        self.core.jacobian_rows(x, &e, fx, 4);
        fu[..4].fill(0.0);
        fu[4..8].copy_from_slice(&e.minv);
        Ok(())
    }
}
