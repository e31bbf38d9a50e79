//! Constraints on the hand of a planar chain (the arms and the model-file
//! chains): the hand `p(θ) = Σ_q l_q (cos φ_q, sin φ_q)`, `φ_q = θ_1 + … +
//! θ_q`, at a point, in a half-plane, outside or inside a circle, at the
//! chosen knots, with exact Jacobians (`∂p/∂θ`, the chain's kinematics).
//! The constraints of `ilqr_core::constrained` met by its augmented
//! Lagrangian.

use ilqr_core::constrained::{Constraint, ConstraintKind, Knots};
use ilqr_core::{ModelError, ModelResult};

use crate::error::positive;
use crate::reach::{check_chain, hand_jacobian, hand_position};
use crate::BiomechError;

/// Where a [`HandConstraint`] keeps the hand (positions in m, shoulder at
/// the origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandRegion {
    /// At the point `p*`: `p − p* = 0` (an equality, 2 components).
    At([f64; 2]),
    /// In the half-plane `n · p ≤ b` (a table's surface below the hand is
    /// `n = (0, −1)`, `b = −height`): `n̂ · p − b / |n| ≤ 0` with the unit
    /// normal `n̂`, so that the violation is a distance in m.
    HalfPlane {
        /// The outward normal `n` (non-zero).
        normal: [f64; 2],
        /// The offset `b`.
        offset: f64,
    },
    /// Outside the circle of `center` and `radius` (an obstacle):
    /// `radius − |p − center| ≤ 0`.
    Outside {
        /// The centre (m).
        center: [f64; 2],
        /// The radius (m, positive).
        radius: f64,
    },
    /// Inside the circle of `center` and `radius` (a workspace):
    /// `|p − center| − radius ≤ 0`.
    Inside {
        /// The centre (m).
        center: [f64; 2],
        /// The radius (m, positive).
        radius: f64,
    },
}

/// The hand of a chain of segments `lengths` in a [`HandRegion`] at the
/// knots `knots`, for states whose first `lengths.len()` entries are the
/// joint angles (the arms' and the model-file chains' layout: θ, θ̇, then
/// activations).
///
/// ```
/// use biomech_models::hand::{HandConstraint, HandRegion};
/// use ilqr_core::constrained::{Constraint, Knots};
/// // the paper arm's segments; θ = (0, π/2): the hand at (0.30, 0.33)
/// let at = HandConstraint::new(vec![0.3, 0.33], HandRegion::At([0.3, 0.33]), Knots::Terminal, 4)?;
/// let mut c = [1.0; 2];
/// at.value(&[0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0], &[], 0, &mut c)?;
/// assert!(c[0].abs() < 1e-15 && c[1].abs() < 1e-15);
/// // a table at y = 0.1 under the hand: y ≥ 0.1 on the whole path
/// let table = HandRegion::HalfPlane { normal: [0.0, -1.0], offset: -0.1 };
/// let above = HandConstraint::new(vec![0.3, 0.33], table, Knots::Path, 4)?;
/// let mut g = [0.0];
/// above.value(&[0.0, 0.0, 0.0, 0.0], &[0.0, 0.0], 0, &mut g)?; // hand at (0.63, 0)
/// assert!((g[0] - 0.1).abs() < 1e-15); // 0.1 m below the table's surface
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct HandConstraint {
    lengths: Vec<f64>,
    region: HandRegion,
    knots: Knots,
    n: usize,
}

impl HandConstraint {
    /// The hand of the chain of segments `lengths` (1 to 3, each positive)
    /// in `region` at `knots`, for states of dimension `state_dim` (at least
    /// the angles and velocities). The region's numbers must be finite, a
    /// half-plane's normal non-zero, a circle's radius positive; an error
    /// names the argument.
    pub fn new(
        lengths: Vec<f64>,
        region: HandRegion,
        knots: Knots,
        state_dim: usize,
    ) -> Result<Self, BiomechError> {
        check_chain(&lengths, state_dim)?;
        let finite = |what: &'static str, v: &[f64]| -> Result<(), BiomechError> {
            match v.iter().find(|v| !v.is_finite()) {
                None => Ok(()),
                Some(v) => Err(BiomechError::InvalidParameter {
                    what,
                    reason: format!("must be finite, got {v}"),
                }),
            }
        };
        let region = match region {
            HandRegion::At(p) => {
                finite("target", &p)?;
                region
            }
            HandRegion::HalfPlane { normal, offset } => {
                finite("normal", &normal)?;
                finite("offset", &[offset])?;
                let norm = normal[0].hypot(normal[1]);
                if norm == 0.0 {
                    return Err(BiomechError::InvalidParameter {
                        what: "normal",
                        reason: "must be non-zero, got (0, 0)".into(),
                    });
                }
                HandRegion::HalfPlane {
                    normal: [normal[0] / norm, normal[1] / norm],
                    offset: offset / norm,
                }
            }
            HandRegion::Outside { center, radius } | HandRegion::Inside { center, radius } => {
                finite("center", &center)?;
                positive("radius", radius)?;
                region
            }
        };
        Ok(Self {
            lengths,
            region,
            knots,
            n: state_dim,
        })
    }

    /// The region, a half-plane's normal made unit (and its offset divided
    /// by the normal's length).
    pub fn region(&self) -> HandRegion {
        self.region
    }

    /// The segment lengths (m).
    pub fn lengths(&self) -> &[f64] {
        &self.lengths
    }

    /// The state dimension.
    pub fn state_dim(&self) -> usize {
        self.n
    }

    fn angles<'a>(&self, x: &'a [f64]) -> ModelResult<&'a [f64]> {
        if x.len() != self.n {
            return Err(ModelError::new(BiomechError::Dimension {
                what: "x",
                expected: self.n,
                got: x.len(),
            }));
        }
        Ok(&x[..self.lengths.len()])
    }
}

/// `p − c` and its length.
fn offset_from(p: [f64; 2], c: [f64; 2]) -> ([f64; 2], f64) {
    let d = [p[0] - c[0], p[1] - c[1]];
    (d, d[0].hypot(d[1]))
}

impl Constraint for HandConstraint {
    fn dim(&self) -> usize {
        match self.region {
            HandRegion::At(_) => 2,
            _ => 1,
        }
    }

    fn kind(&self) -> ConstraintKind {
        match self.region {
            HandRegion::At(_) => ConstraintKind::Equality,
            _ => ConstraintKind::Inequality,
        }
    }

    fn knots(&self) -> Knots {
        self.knots
    }

    fn value(&self, x: &[f64], _u: &[f64], _k: usize, out: &mut [f64]) -> ModelResult<()> {
        let (p, _) = hand_position(&self.lengths, self.angles(x)?);
        match self.region {
            HandRegion::At(t) => {
                out[0] = p[0] - t[0];
                out[1] = p[1] - t[1];
            }
            HandRegion::HalfPlane { normal, offset } => {
                out[0] = normal[0] * p[0] + normal[1] * p[1] - offset;
            }
            HandRegion::Outside { center, radius } => out[0] = radius - offset_from(p, center).1,
            HandRegion::Inside { center, radius } => out[0] = offset_from(p, center).1 - radius,
        }
        Ok(())
    }

    /// Exact: the rows `∂c/∂θ` from the chain's Jacobian `∂p/∂θ`, zero in
    /// the other states and the controls. (At the centre of a circle, where
    /// the distance has no gradient, the row is zero.)
    fn jacobians(
        &self,
        x: &[f64],
        _u: &[f64],
        _k: usize,
        cx: &mut [f64],
        cu: &mut [f64],
    ) -> ModelResult<()> {
        let (p, jac, _) = hand_jacobian(&self.lengths, self.angles(x)?);
        cx.fill(0.0);
        cu.fill(0.0);
        let n = self.n;
        // the row of the scalar constraint w · p (the circle's, the plane's)
        let mut scalar_row = |w: [f64; 2]| {
            for (j, col) in jac.iter().take(self.lengths.len()).enumerate() {
                cx[j] = w[0] * col[0] + w[1] * col[1];
            }
        };
        match self.region {
            HandRegion::At(_) => {
                for (j, col) in jac.iter().take(self.lengths.len()).enumerate() {
                    cx[j] = col[0];
                    cx[n + j] = col[1];
                }
            }
            HandRegion::HalfPlane { normal, .. } => scalar_row(normal),
            HandRegion::Outside { center, .. } | HandRegion::Inside { center, .. } => {
                let (d, r) = offset_from(p, center);
                if r > 0.0 {
                    let s = if matches!(self.region, HandRegion::Outside { .. }) {
                        -1.0
                    } else {
                        1.0
                    };
                    scalar_row([s * d[0] / r, s * d[1] / r]);
                }
            }
        }
        Ok(())
    }

    fn name(&self) -> String {
        match self.region {
            HandRegion::At(_) => "hand at a point",
            HandRegion::HalfPlane { .. } => "hand in a half-plane",
            HandRegion::Outside { .. } => "hand outside a circle",
            HandRegion::Inside { .. } => "hand inside a circle",
        }
        .into()
    }
}
