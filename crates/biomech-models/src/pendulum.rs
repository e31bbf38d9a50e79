//! The inverted pendulum of section 3.3 (eq. 33–34).

use ilqr_core::{ContinuousDynamics, Hessians, ModelResult};

use crate::error::{non_negative, positive, BiomechError};
use crate::params::{number, Param};

/// Physical parameters of the pendulum (section 3.3): `m = l = 1`,
/// `g = 9.8`, `mu = 0.01`, all from the paper.
///
/// ```
/// use biomech_models::PendulumParams;
/// let p = PendulumParams::default();
/// assert_eq!((p.mass, p.length, p.gravity, p.friction), (1.0, 1.0, 9.8, 0.01));
/// assert!(p.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PendulumParams {
    /// Bob mass `m` (kg), default 1.
    pub mass: f64,
    /// Rod length `l` (m), default 1.
    pub length: f64,
    /// Gravity `g` (m/s²), default 9.8.
    pub gravity: f64,
    /// Friction coefficient `mu` (N m s), default 0.01.
    pub friction: f64,
}

impl Default for PendulumParams {
    fn default() -> Self {
        Self {
            mass: 1.0,
            length: 1.0,
            gravity: 9.8,
            friction: 0.01,
        }
    }
}

impl PendulumParams {
    /// Every parameter by name, in the order of the fields (see
    /// [`Param`]).
    ///
    /// ```
    /// use biomech_models::PendulumParams;
    /// let names: Vec<_> = PendulumParams::FIELDS.iter().map(|f| f.name()).collect();
    /// assert_eq!(names, ["mass", "length", "gravity", "friction"]);
    /// ```
    pub const FIELDS: [Param<PendulumParams>; 4] = [
        number!(mass),
        number!(length),
        number!(gravity),
        number!(friction),
    ];

    /// Checks that mass and length are positive and gravity and friction
    /// non-negative.
    pub fn validate(&self) -> Result<(), BiomechError> {
        positive("pendulum.mass", self.mass)?;
        positive("pendulum.length", self.length)?;
        non_negative("pendulum.gravity", self.gravity)?;
        non_negative("pendulum.friction", self.friction)
    }
}

/// The inverted pendulum `ẋ1 = x2`,
/// `ẋ2 = (g/l) sin x1 − mu/(m l²) x2 + u/(m l²)` (eq. 33–34), with `x1 = θ`
/// measured from the upright position (so `θ = π` hangs down).
///
/// Jacobians and second derivatives are exact (hand-derived).
///
/// ```
/// use biomech_models::{Pendulum, PendulumParams};
/// use ilqr_core::ContinuousDynamics;
/// let p = Pendulum::new(PendulumParams::default())?;
/// let mut xd = [0.0; 2];
/// p.derivative(&[std::f64::consts::FRAC_PI_2, 0.0], &[1.0], &mut xd)?;
/// assert!((xd[1] - 10.8).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pendulum {
    params: PendulumParams,
}

impl Pendulum {
    /// A pendulum with validated parameters.
    pub fn new(params: PendulumParams) -> Result<Self, BiomechError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> &PendulumParams {
        &self.params
    }

    /// Linearisation `∂F/∂x` (row-major 2 × 2) at the equilibrium `(θ, 0)`
    /// with `u = 0`, for stability analysis.
    ///
    /// ```
    /// use biomech_models::{Pendulum, PendulumParams};
    /// let p = Pendulum::new(PendulumParams::default())?;
    /// let a = p.linearization(0.0);
    /// assert!((a[2] - 9.8).abs() < 1e-12); // upright: ∂ẋ2/∂x1 = g/l > 0
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn linearization(&self, theta: f64) -> [f64; 4] {
        let p = &self.params;
        let ml2 = p.mass * p.length * p.length;
        [
            0.0,
            1.0,
            p.gravity / p.length * theta.cos(),
            -p.friction / ml2,
        ]
    }
}

impl ContinuousDynamics for Pendulum {
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        1
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        let p = &self.params;
        let ml2 = p.mass * p.length * p.length;
        xdot[0] = x[1];
        xdot[1] = p.gravity / p.length * x[0].sin() - p.friction / ml2 * x[1] + u[0] / ml2;
        Ok(())
    }
    fn jacobians(&self, x: &[f64], _u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        let a = self.linearization(x[0]);
        fx.copy_from_slice(&a);
        let p = &self.params;
        fu[0] = 0.0;
        fu[1] = 1.0 / (p.mass * p.length * p.length);
        Ok(())
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        _u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        let p = &self.params;
        out.xx.fill(0.0);
        out.xx[0] = -w[1] * p.gravity / p.length * x[0].sin();
        out.ux.fill(0.0);
        out.uu.fill(0.0);
        Ok(())
    }
}
