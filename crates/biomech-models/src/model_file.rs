//! Musculoskeletal models from data: a JSON model file describing a planar
//! chain of 1–3 segments and, optionally, its Hill-type muscles, loaded
//! into a [`PlanarChain`] (torque-driven) or a [`MuscleChain`].
//!
//! # Schema (SI units; angles in radians)
//!
//! ```text
//! {
//!   "name": "...",                              optional
//!   "segments": [                               1 to 3, proximal first
//!     { "mass": kg, "length": m, "com": m,      com: from the proximal joint
//!       "inertia": kg m² }                      about the proximal joint
//!   ],
//!   "viscosity": [[N m s/rad, ...], ...],       k × k, optional (default 0)
//!   "joint_range": [[lower, upper], ...],       k pairs (rad); the muscles'
//!                                               length mapping reads them
//!   "muscles": [                                optional: none = torque-driven
//!     { "name": "...",
//!       "moment_arms": [                        the joints it spans, each
//!         { "joint": j, "a": m, "b": m, "c": 1/rad }     r = a + b cos(c θ_j)
//!       | { "joint": j, "polynomial": [p0, p1, ...] } ], r = Σ_q p_q θ_j^q (≤ 6)
//!       "max_force": N,                         or "pcsa": cm² (× specific_tension)
//!       "length_at_min": L0, "length_at_max": L0         at the joint ranges' ends
//!       | "optimal_fiber_length": m, "tendon_slack_length": m,
//!         "length_at_zero": m }                 muscle–tendon length at θ = 0
//!                                               (rigid tendon, TendonGeometry)
//!   ],
//!   "specific_tension": N/cm²,                  optional, default 31.8 (the paper's)
//!   "curves": "paper" | "degroote",             optional, default "paper"
//!   "tension": { "af": ..., ... },              "paper" only, optional: the curve
//!                                               constants (TensionParams), each
//!                                               optional, default the paper's
//!   "max_velocity": L0/s,                       "degroote" only, default 10
//!                                               (De Groote et al. 2016's constants,
//!                                               rigid tendon)
//!   "t_act": s, "t_deact": s                    optional, default 0.050, 0.066
//! }
//! ```
//!
//! Unknown fields are errors (a misspelt field is not silently ignored);
//! every error names the field (and the muscle or segment).
//!
//! ```
//! use biomech_models::model_file::{Model, ModelFile};
//! let elbow = r#"{
//!   "segments": [{"mass": 1.0, "length": 0.33, "com": 0.16, "inertia": 0.045}],
//!   "joint_range": [[0.0, 2.5]],
//!   "muscles": [
//!     {"name": "flexor", "moment_arms": [{"joint": 0, "a": 0.02}],
//!      "max_force": 500, "length_at_min": 1.2, "length_at_max": 0.7},
//!     {"name": "extensor", "moment_arms": [{"joint": 0, "a": -0.02}],
//!      "max_force": 400, "length_at_min": 0.7, "length_at_max": 1.2}
//!   ]
//! }"#;
//! let model = ModelFile::from_json(elbow)?.build()?;
//! assert!(matches!(model, Model::Muscles(_)));
//! assert_eq!(model.dims(), (4, 2)); // (θ, θ̇, a1, a2), two neural inputs
//! assert!(ModelFile::from_json(r#"{"segments": [{"mass": 1}]}"#).is_err()); // missing fields
//! # Ok::<(), biomech_models::BiomechError>(())
//! ```

use std::path::Path;

use ilqr_core::{ContinuousDynamics, Hessians, ModelResult};
use serde::Deserialize;

use crate::chain::{ChainParams, PlanarChain, Segment};
use crate::degroote::DeGrooteCurves;
use crate::error::BiomechError;
use crate::muscle::{MomentArm, TensionParams};
use crate::muscle_chain::{
    Arm, Curves, MuscleChain, MuscleChainParams, MuscleSpec, TendonGeometry,
};

/// A model file as read (see the [module docs](self) for the schema).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// The model's name.
    #[serde(default)]
    pub name: Option<String>,
    /// The segments, proximal first.
    pub segments: Vec<SegmentFile>,
    /// Joint viscosity, k × k (default zero).
    #[serde(default)]
    pub viscosity: Option<Vec<Vec<f64>>>,
    /// Joint ranges `[lower, upper]` (rad), one per joint.
    pub joint_range: Vec<[f64; 2]>,
    /// The muscles (none: a torque-driven chain).
    #[serde(default)]
    pub muscles: Vec<MuscleFile>,
    /// Force per unit PCSA (N/cm²) for muscles given by `pcsa`.
    #[serde(default)]
    pub specific_tension: Option<f64>,
    /// The tension curves: `"paper"` (default) or `"degroote"`.
    #[serde(default)]
    pub curves: Option<CurvesName>,
    /// The paper's tension-curve constants (each default the paper's).
    #[serde(default)]
    pub tension: Option<TensionFile>,
    /// De Groote curves: the maximal shortening velocity (L0/s), default 10.
    #[serde(default)]
    pub max_velocity: Option<f64>,
    /// Activation time constant (s), default 0.050.
    #[serde(default)]
    pub t_act: Option<f64>,
    /// Deactivation time constant (s), default 0.066.
    #[serde(default)]
    pub t_deact: Option<f64>,
}

/// The tension curves a model file names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CurvesName {
    /// The paper's (Virtual Muscle) curves.
    Paper,
    /// De Groote et al. (2016), rigid tendon.
    Degroote,
}

/// One segment of a model file.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentFile {
    /// kg.
    pub mass: f64,
    /// m.
    pub length: f64,
    /// m from the proximal joint.
    pub com: f64,
    /// kg m² about the proximal joint.
    pub inertia: f64,
}

/// One muscle of a model file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleFile {
    /// Its name.
    pub name: String,
    /// Its moment arms, one per joint spanned.
    pub moment_arms: Vec<MomentArmFile>,
    /// Maximal isometric force (N); or give `pcsa`.
    #[serde(default)]
    pub max_force: Option<f64>,
    /// Physiological cross-sectional area (cm²), times the model's
    /// `specific_tension`.
    #[serde(default)]
    pub pcsa: Option<f64>,
    /// Normalised length at the lower ends of the joint ranges (L0).
    #[serde(default)]
    pub length_at_min: Option<f64>,
    /// Normalised length at the upper ends of the joint ranges (L0).
    #[serde(default)]
    pub length_at_max: Option<f64>,
    /// Or the geometry ([`TendonGeometry`]): optimal fibre length (m).
    #[serde(default)]
    pub optimal_fiber_length: Option<f64>,
    /// Tendon slack length (m).
    #[serde(default)]
    pub tendon_slack_length: Option<f64>,
    /// Muscle–tendon length with every joint at 0 rad (m).
    #[serde(default)]
    pub length_at_zero: Option<f64>,
}

/// A moment arm of a model file: `a + b cos(c θ_joint)` (m), or the
/// coefficients of a polynomial in θ_joint.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MomentArmFile {
    /// The joint (0-based).
    pub joint: usize,
    /// m.
    #[serde(default)]
    pub a: Option<f64>,
    /// m (default 0: a constant arm).
    #[serde(default)]
    pub b: Option<f64>,
    /// 1/rad (default 0).
    #[serde(default)]
    pub c: Option<f64>,
    /// `[p_0, p_1, …]` of `Σ_q p_q θ^q` (m/rad^q), instead of `a`, `b`, `c`.
    #[serde(default)]
    pub polynomial: Option<Vec<f64>>,
}

impl MomentArmFile {
    fn arm(&self) -> Result<Arm, String> {
        match (&self.polynomial, self.a) {
            (Some(p), None) if self.b.is_none() && self.c.is_none() => {
                Ok(Arm::Polynomial(p.clone()))
            }
            (None, Some(a)) => Ok(Arm::Cosine(MomentArm {
                a,
                b: self.b.unwrap_or(0.0),
                c: self.c.unwrap_or(0.0),
            })),
            (None, None) => Err(format!(
                "the moment arm at joint {} needs \"a\" (with optional \"b\", \"c\") or \
                 \"polynomial\"",
                self.joint
            )),
            _ => Err(format!(
                "the moment arm at joint {} gives both \"polynomial\" and \"a\"/\"b\"/\"c\"",
                self.joint
            )),
        }
    }
}

/// The tension constants of a model file, each optional (the paper's by
/// default); see [`TensionParams`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct TensionFile {
    pub af: Option<f64>,
    pub nf0: Option<f64>,
    pub nf1: Option<f64>,
    pub fl_beta: Option<f64>,
    pub fl_omega: Option<f64>,
    pub fl_rho: Option<f64>,
    pub vmax: Option<f64>,
    pub cv0: Option<f64>,
    pub cv1: Option<f64>,
    pub bv: Option<f64>,
    pub av0: Option<f64>,
    pub av1: Option<f64>,
    pub av2: Option<f64>,
    pub fp_scale: Option<f64>,
    pub fp_offset: Option<f64>,
    pub fp_slope: Option<f64>,
}

impl TensionFile {
    fn params(&self) -> TensionParams {
        let d = TensionParams::default();
        let or = |v: Option<f64>, default: f64| v.unwrap_or(default);
        TensionParams {
            af: or(self.af, d.af),
            nf0: or(self.nf0, d.nf0),
            nf1: or(self.nf1, d.nf1),
            fl_beta: or(self.fl_beta, d.fl_beta),
            fl_omega: or(self.fl_omega, d.fl_omega),
            fl_rho: or(self.fl_rho, d.fl_rho),
            vmax: or(self.vmax, d.vmax),
            cv0: or(self.cv0, d.cv0),
            cv1: or(self.cv1, d.cv1),
            bv: or(self.bv, d.bv),
            av0: or(self.av0, d.av0),
            av1: or(self.av1, d.av1),
            av2: or(self.av2, d.av2),
            fp_scale: or(self.fp_scale, d.fp_scale),
            fp_offset: or(self.fp_offset, d.fp_offset),
            fp_slope: or(self.fp_slope, d.fp_slope),
        }
    }
}

/// A model built from a file: torque-driven without muscles.
#[derive(Debug, Clone)]
pub enum Model {
    /// A torque-driven chain: state `(θ, θ̇)`, control the joint torques.
    Torques(Box<PlanarChain>),
    /// A muscle-driven chain: state `(θ, θ̇, a)`, control the neural inputs.
    Muscles(Box<MuscleChain>),
}

impl Model {
    /// `(state_dim, control_dim)`.
    pub fn dims(&self) -> (usize, usize) {
        (self.state_dim(), self.control_dim())
    }
    /// The number of joints (segments).
    pub fn joints(&self) -> usize {
        match self {
            Model::Torques(c) => c.params().segment_count(),
            Model::Muscles(m) => m.segments(),
        }
    }
}

impl ContinuousDynamics for Model {
    fn state_dim(&self) -> usize {
        match self {
            Model::Torques(c) => c.state_dim(),
            Model::Muscles(m) => m.state_dim(),
        }
    }
    fn control_dim(&self) -> usize {
        match self {
            Model::Torques(c) => c.control_dim(),
            Model::Muscles(m) => m.control_dim(),
        }
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        match self {
            Model::Torques(c) => c.derivative(x, u, xdot),
            Model::Muscles(m) => m.derivative(x, u, xdot),
        }
    }
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        match self {
            Model::Torques(c) => c.jacobians(x, u, fx, fu),
            Model::Muscles(m) => m.jacobians(x, u, fx, fu),
        }
    }
    fn jacobians_along(
        &self,
        xs: &[f64],
        us: &[f64],
        fx: &mut [f64],
        fu: &mut [f64],
    ) -> ModelResult<()> {
        match self {
            Model::Torques(c) => c.jacobians_along(xs, us, fx, fu),
            Model::Muscles(m) => m.jacobians_along(xs, us, fx, fu),
        }
    }
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        match self {
            Model::Torques(c) => c.second_derivatives(x, u, w, out),
            Model::Muscles(m) => m.second_derivatives(x, u, w, out),
        }
    }
}

fn file_error(reason: String) -> BiomechError {
    BiomechError::InvalidParameter {
        what: "model file",
        reason,
    }
}

impl ModelFile {
    /// Parses a model file's JSON text; errors name the field and line.
    pub fn from_json(text: &str) -> Result<Self, BiomechError> {
        serde_json::from_str(text).map_err(|e| file_error(e.to_string()))
    }

    /// Reads and parses the file at `path`.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, BiomechError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|e| file_error(format!("cannot read {}: {e}", path.display())))?;
        Self::from_json(&text).map_err(|e| match e {
            BiomechError::InvalidParameter { what, reason } => BiomechError::InvalidParameter {
                what,
                reason: format!("{}: {reason}", path.display()),
            },
            other => other,
        })
    }

    /// The chain's parameters (segments, viscosity, joint ranges).
    pub fn chain(&self) -> Result<ChainParams, BiomechError> {
        let k = self.segments.len();
        let viscosity = match &self.viscosity {
            None => vec![0.0; k * k],
            Some(rows) => {
                if rows.len() != k || rows.iter().any(|r| r.len() != k) {
                    return Err(BiomechError::InvalidParameter {
                        what: "viscosity",
                        reason: format!(
                            "must be {k} rows of {k} values for {k} segments, got rows of \
                             lengths {:?}",
                            rows.iter().map(Vec::len).collect::<Vec<_>>()
                        ),
                    });
                }
                rows.concat()
            }
        };
        let params = ChainParams {
            segments: self
                .segments
                .iter()
                .map(|s| Segment {
                    mass: s.mass,
                    length: s.length,
                    com: s.com,
                    inertia: s.inertia,
                })
                .collect(),
            viscosity,
            joint_range: self.joint_range.iter().map(|r| (r[0], r[1])).collect(),
        };
        params.validate()?;
        Ok(params)
    }

    /// The muscle-driven model's parameters (an error without muscles).
    pub fn muscle_chain(&self) -> Result<MuscleChainParams, BiomechError> {
        let chain = self.chain()?;
        let muscles = self
            .muscles
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let max_force = match (m.max_force, m.pcsa) {
                    (Some(f), None) => f,
                    (None, Some(pcsa)) => pcsa * self.specific_tension.unwrap_or(31.8),
                    (f, p) => {
                        return Err(BiomechError::InvalidParameter {
                            what: "muscle.max_force",
                            reason: format!(
                                "muscle {i} ({:?}): give exactly one of max_force and pcsa, \
                                 got max_force = {f:?}, pcsa = {p:?}",
                                m.name
                            ),
                        })
                    }
                };
                let named = |what: &'static str, reason: String| BiomechError::InvalidParameter {
                    what,
                    reason: format!("muscle {i} ({:?}): {reason}", m.name),
                };
                let moment_arms = m
                    .moment_arms
                    .iter()
                    .map(|r| {
                        Ok((
                            r.joint,
                            r.arm().map_err(|e| named("muscle.moment_arms", e))?,
                        ))
                    })
                    .collect::<Result<Vec<_>, BiomechError>>()?;
                let geometry = (
                    m.optimal_fiber_length,
                    m.tendon_slack_length,
                    m.length_at_zero,
                );
                let (length_at_min, length_at_max) =
                    match (m.length_at_min, m.length_at_max, geometry) {
                        (Some(lo), Some(hi), (None, None, None)) => (lo, hi),
                        (None, None, (Some(l0), Some(slack), Some(at_zero))) => {
                            let g = TendonGeometry {
                                optimal_fiber_length: l0,
                                tendon_slack_length: slack,
                                length_at_zero: at_zero,
                            };
                            g.validate().map_err(|e| match e {
                                BiomechError::InvalidParameter { what, reason } => {
                                    named(what, reason)
                                }
                                other => other,
                            })?;
                            g.range(&moment_arms, &chain.joint_range)
                        }
                        _ => {
                            return Err(named(
                                "muscle.length_at_min",
                                "give either length_at_min and length_at_max (L0), or \
                             optimal_fiber_length, tendon_slack_length and length_at_zero (m)"
                                    .into(),
                            ))
                        }
                    };
                Ok(MuscleSpec {
                    name: m.name.clone(),
                    moment_arms,
                    max_force,
                    length_at_min,
                    length_at_max,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let curves = match self.curves.unwrap_or(CurvesName::Paper) {
            CurvesName::Paper => {
                if self.max_velocity.is_some() {
                    return Err(BiomechError::InvalidParameter {
                        what: "max_velocity",
                        reason: "applies to \"curves\": \"degroote\" only".into(),
                    });
                }
                Curves::Paper(self.tension.unwrap_or_default().params())
            }
            CurvesName::Degroote => {
                if self.tension.is_some() {
                    return Err(BiomechError::InvalidParameter {
                        what: "tension",
                        reason: "the paper's curve constants do not apply to \"curves\": \
                                 \"degroote\""
                            .into(),
                    });
                }
                Curves::DeGroote {
                    curves: DeGrooteCurves::default(),
                    max_velocity: self.max_velocity.unwrap_or(10.0),
                }
            }
        };
        let params = MuscleChainParams {
            chain,
            muscles,
            curves,
            t_act: self.t_act.unwrap_or(0.050),
            t_deact: self.t_deact.unwrap_or(0.066),
        };
        params.validate()?;
        Ok(params)
    }

    /// The model: muscle-driven if the file lists muscles, else
    /// torque-driven.
    pub fn build(&self) -> Result<Model, BiomechError> {
        if self.muscles.is_empty() {
            for (what, given) in [
                ("specific_tension", self.specific_tension.is_some()),
                ("curves", self.curves.is_some()),
                ("tension", self.tension.is_some()),
                ("max_velocity", self.max_velocity.is_some()),
                ("t_act", self.t_act.is_some()),
                ("t_deact", self.t_deact.is_some()),
            ] {
                if given {
                    return Err(BiomechError::InvalidParameter {
                        what,
                        reason: "applies to muscles, but the file lists none".into(),
                    });
                }
            }
            Ok(Model::Torques(Box::new(PlanarChain::new(self.chain()?)?)))
        } else {
            Ok(Model::Muscles(Box::new(MuscleChain::new(
                self.muscle_chain()?,
            )?)))
        }
    }
}

/// Loads the model file at `path` (see the [module docs](self)).
///
/// ```no_run
/// let arm = biomech_models::load("models/paper_arm.json")?;
/// # Ok::<(), biomech_models::BiomechError>(())
/// ```
pub fn load(path: impl AsRef<Path>) -> Result<Model, BiomechError> {
    ModelFile::from_path(path)?.build()
}
