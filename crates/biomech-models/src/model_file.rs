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
//! every error names the field the file gives as its path in the file
//! (`segments[0].mass`, `muscles[1].moment_arms[0].joint`, with the muscle's
//! name), quotes at most a few dozen characters of any value and prints
//! numbers short; NaN and infinities (which JSON does not have, but Python's
//! `json` writes) are errors naming their field, and a syntax error or text
//! that is not UTF-8 gives its line and column. A UTF-8 byte-order mark is
//! skipped.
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

use crate::chain::{ChainParams, PlanarChain, Segment, MAX_SEGMENTS};
use crate::degroote::DeGrooteCurves;
use crate::error::{approx, num, quoted, BiomechError};
use crate::muscle::{MomentArm, TensionParams};
use crate::muscle_chain::{
    Arm, Curves, MuscleChain, MuscleChainParams, MuscleSpec, TendonGeometry, MAX_POLYNOMIAL,
};

mod json;

/// A model file as read (see the [module docs](self) for the schema).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFile {
    /// The model's name.
    pub name: Option<String>,
    /// The segments, proximal first.
    pub segments: Vec<SegmentFile>,
    /// Joint viscosity, k × k (default zero).
    pub viscosity: Option<Vec<Vec<f64>>>,
    /// Joint ranges `[lower, upper]` (rad), one per joint.
    pub joint_range: Vec<[f64; 2]>,
    /// The muscles (none: a torque-driven chain).
    pub muscles: Vec<MuscleFile>,
    /// Force per unit PCSA (N/cm²) for muscles given by `pcsa`.
    pub specific_tension: Option<f64>,
    /// The tension curves: `"paper"` (default) or `"degroote"`.
    pub curves: Option<CurvesName>,
    /// The paper's tension-curve constants (each default the paper's).
    pub tension: Option<TensionFile>,
    /// De Groote curves: the maximal shortening velocity (L0/s), default 10.
    pub max_velocity: Option<f64>,
    /// Activation time constant (s), default 0.050.
    pub t_act: Option<f64>,
    /// Deactivation time constant (s), default 0.066.
    pub t_deact: Option<f64>,
}

/// The tension curves a model file names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CurvesName {
    /// The paper's (Virtual Muscle) curves.
    Paper,
    /// De Groote et al. (2016), rigid tendon.
    Degroote,
}

/// One segment of a model file.
#[derive(Debug, Clone, Copy, PartialEq)]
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
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleFile {
    /// Its name.
    pub name: String,
    /// Its moment arms, one per joint spanned.
    pub moment_arms: Vec<MomentArmFile>,
    /// Maximal isometric force (N); or give `pcsa`.
    pub max_force: Option<f64>,
    /// Physiological cross-sectional area (cm²), times the model's
    /// `specific_tension`.
    pub pcsa: Option<f64>,
    /// Normalised length at the lower ends of the joint ranges (L0).
    pub length_at_min: Option<f64>,
    /// Normalised length at the upper ends of the joint ranges (L0).
    pub length_at_max: Option<f64>,
    /// Or the geometry ([`TendonGeometry`]): optimal fibre length (m).
    pub optimal_fiber_length: Option<f64>,
    /// Tendon slack length (m).
    pub tendon_slack_length: Option<f64>,
    /// Muscle–tendon length with every joint at 0 rad (m).
    pub length_at_zero: Option<f64>,
}

/// A moment arm of a model file: `a + b cos(c θ_joint)` (m), or the
/// coefficients of a polynomial in θ_joint.
#[derive(Debug, Clone, PartialEq)]
pub struct MomentArmFile {
    /// The joint (0-based).
    pub joint: usize,
    /// m.
    pub a: Option<f64>,
    /// m (default 0: a constant arm).
    pub b: Option<f64>,
    /// 1/rad (default 0).
    pub c: Option<f64>,
    /// `[p_0, p_1, …]` of `Σ_q p_q θ^q` (m/rad^q), instead of `a`, `b`, `c`.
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
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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
    /// The constants [`TensionParams::validate`] checks, each given checked
    /// as `tension.NAME` (its other constants need only be finite).
    fn check(&self) -> Result<(), BiomechError> {
        let fields = [
            ("af", self.af),
            ("nf0", self.nf0),
            ("nf1", self.nf1),
            ("fl_beta", self.fl_beta),
            ("fl_omega", self.fl_omega),
            ("fl_rho", self.fl_rho),
            ("vmax", self.vmax),
            ("cv0", self.cv0),
            ("cv1", self.cv1),
            ("bv", self.bv),
            ("av0", self.av0),
            ("av1", self.av1),
            ("av2", self.av2),
            ("fp_scale", self.fp_scale),
            ("fp_offset", self.fp_offset),
            ("fp_slope", self.fp_slope),
        ];
        for (name, v) in fields {
            let Some(v) = v else { continue };
            let path = format!("tension.{name}");
            match name {
                "af" | "fl_omega" | "bv" | "fl_rho" => positive(&path, None, v)?,
                "vmax" => require(&path, None, v, v.is_finite() && v < 0.0, "negative")?,
                _ => finite(&path, None, v)?,
            }
        }
        Ok(())
    }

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
    /// The segment lengths (m), proximal first: what the hand's position
    /// `p(θ) = Σ_q l_q (cos φ_q, sin φ_q)` reads.
    pub fn lengths(&self) -> Vec<f64> {
        let segments = match self {
            Model::Torques(c) => &c.params().segments,
            Model::Muscles(c) => &c.params().chain.segments,
        };
        segments.iter().map(|s| s.length).collect()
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

/// The `what` of every error of a model file that is not one of the
/// [`ModelFile`]'s values: not UTF-8, not JSON, not readable.
const FILE: &str = "model file";

/// An error at `path` in the file (`muscles[1].pcsa`; empty for the whole
/// file), in the muscle named `muscle` if any.
fn at(path: &str, muscle: Option<&str>, reason: impl std::fmt::Display) -> BiomechError {
    let place = match (path.is_empty(), muscle) {
        (true, _) => String::new(),
        (false, None) => format!("{path}: "),
        (false, Some(m)) => format!("{path} (muscle {}): ", quoted(m)),
    };
    BiomechError::InvalidParameter {
        what: FILE,
        reason: format!("{place}{reason}"),
    }
}

/// `Ok` if `ok`, else the error at `path` that `v` must be `must`.
fn require(
    path: &str,
    muscle: Option<&str>,
    v: f64,
    ok: bool,
    must: &str,
) -> Result<(), BiomechError> {
    if ok {
        Ok(())
    } else {
        Err(at(path, muscle, format!("must be {must}, got {}", num(v))))
    }
}

fn positive(path: &str, muscle: Option<&str>, v: f64) -> Result<(), BiomechError> {
    require(path, muscle, v, v.is_finite() && v > 0.0, "positive")
}

fn non_negative(path: &str, muscle: Option<&str>, v: f64) -> Result<(), BiomechError> {
    require(path, muscle, v, v.is_finite() && v >= 0.0, "non-negative")
}

fn finite(path: &str, muscle: Option<&str>, v: f64) -> Result<(), BiomechError> {
    require(path, muscle, v, v.is_finite(), "finite")
}

impl ModelFile {
    /// Parses a model file's JSON text (a leading byte-order mark is
    /// skipped). Every error names the field as its path in the file
    /// (`segments[0].mass`, `muscles[1].moment_arms[0].joint`, with the
    /// muscle's name) and quotes at most a few dozen characters of a value;
    /// a syntax error gives its line and column. NaN and infinities (which
    /// JSON does not have, but Python's `json` writes) are errors naming
    /// their field.
    ///
    /// ```
    /// use biomech_models::ModelFile;
    /// let e = ModelFile::from_json(r#"{"segments": [{"mass": NaN}]}"#).unwrap_err();
    /// assert_eq!(
    ///     e.to_string(),
    ///     "model file: segments[0].mass: must be a finite number, got NaN (JSON has no NaN or infinity)"
    /// );
    /// ```
    pub fn from_json(text: &str) -> Result<Self, BiomechError> {
        json::parse(text)
    }

    /// Parses a model file's bytes: UTF-8 (an error gives the line and
    /// column of the first byte that is not), then as [`ModelFile::from_json`].
    pub fn from_slice(bytes: &[u8]) -> Result<Self, BiomechError> {
        Self::from_json(json::decode(bytes)?)
    }

    /// The text of a model file's bytes, as [`ModelFile::from_slice`] reads
    /// it: UTF-8, a leading byte-order mark skipped.
    pub fn decode(bytes: &[u8]) -> Result<&str, BiomechError> {
        json::decode(bytes)
    }

    /// Reads and parses the file at `path`; every error names the file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, BiomechError> {
        let path = path.as_ref();
        let in_file = |reason: String| BiomechError::InvalidParameter {
            what: FILE,
            reason: format!("{}: {reason}", path.display()),
        };
        let bytes =
            std::fs::read(path).map_err(|e| in_file(format!("cannot read the file: {e}")))?;
        Self::from_slice(&bytes).map_err(|e| match e {
            BiomechError::InvalidParameter { reason, .. } => in_file(reason),
            other => other,
        })
    }

    /// The chain's parameters (segments, viscosity, joint ranges); errors
    /// name the field as [`ModelFile::from_json`]'s do.
    pub fn chain(&self) -> Result<ChainParams, BiomechError> {
        let k = self.segments.len();
        if k == 0 || k > MAX_SEGMENTS {
            return Err(at(
                "segments",
                None,
                format!("a chain has 1 to {MAX_SEGMENTS} segments, got {k}"),
            ));
        }
        for (i, s) in self.segments.iter().enumerate() {
            let field = |f: &str| format!("segments[{i}].{f}");
            positive(&field("mass"), None, s.mass)?;
            positive(&field("length"), None, s.length)?;
            non_negative(&field("com"), None, s.com)?;
            positive(&field("inertia"), None, s.inertia)?;
            let at_com = s.mass * s.com * s.com;
            if s.inertia <= at_com {
                return Err(at(
                    &field("inertia"),
                    None,
                    format!(
                        "{} (about the proximal joint) must exceed mass · com² = {}: the \
                         inertia about the centre of mass must be positive",
                        num(s.inertia),
                        approx(at_com)
                    ),
                ));
            }
        }
        let viscosity = match &self.viscosity {
            None => vec![0.0; k * k],
            Some(rows) => {
                if rows.len() != k || rows.iter().any(|r| r.len() != k) {
                    let lengths: Vec<usize> = rows.iter().take(4).map(Vec::len).collect();
                    return Err(at(
                        "viscosity",
                        None,
                        format!(
                            "must be {k} rows of {k} values for {k} segments, got {} rows \
                             (of lengths {lengths:?}{})",
                            rows.len(),
                            if rows.len() > 4 { ", …" } else { "" }
                        ),
                    ));
                }
                for (r, row) in rows.iter().enumerate() {
                    for (c, v) in row.iter().enumerate() {
                        finite(&format!("viscosity[{r}][{c}]"), None, *v)?;
                    }
                }
                rows.concat()
            }
        };
        if self.joint_range.len() != k {
            return Err(at(
                "joint_range",
                None,
                format!(
                    "must be {k} pairs [lower, upper], one per segment, got {}",
                    self.joint_range.len()
                ),
            ));
        }
        for (j, &[lo, hi]) in self.joint_range.iter().enumerate() {
            let path = format!("joint_range[{j}]");
            finite(&format!("{path}[0]"), None, lo)?;
            finite(&format!("{path}[1]"), None, hi)?;
            if lo >= hi {
                return Err(at(
                    &path,
                    None,
                    format!(
                        "the lower end {} must be below the upper end {}",
                        num(lo),
                        num(hi)
                    ),
                ));
            }
        }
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

    /// Muscle `i`'s moment arms, checked.
    fn moment_arms(&self, i: usize, k: usize) -> Result<Vec<(usize, Arm)>, BiomechError> {
        let m = &self.muscles[i];
        let name = Some(m.name.as_str());
        if m.moment_arms.is_empty() {
            return Err(at(
                &format!("muscles[{i}].moment_arms"),
                name,
                "spans no joint: list at least one {\"joint\": j, ...}",
            ));
        }
        let mut arms = Vec::with_capacity(m.moment_arms.len());
        for (n, r) in m.moment_arms.iter().enumerate() {
            let path = format!("muscles[{i}].moment_arms[{n}]");
            let j = r.joint;
            if j >= k {
                return Err(at(
                    &format!("{path}.joint"),
                    name,
                    format!("joint {j} does not exist: the chain has joints 0..{k}"),
                ));
            }
            if m.moment_arms[..n].iter().any(|other| other.joint == j) {
                return Err(at(
                    &format!("{path}.joint"),
                    name,
                    format!("joint {j} is listed twice"),
                ));
            }
            let arm = r.arm().map_err(|e| at(&path, name, e))?;
            match &arm {
                Arm::Polynomial(p) if p.is_empty() || p.len() > MAX_POLYNOMIAL => {
                    return Err(at(
                        &format!("{path}.polynomial"),
                        name,
                        format!(
                            "a polynomial needs 1 to {MAX_POLYNOMIAL} coefficients, got {}",
                            p.len()
                        ),
                    ))
                }
                Arm::Polynomial(p) => {
                    for (q, v) in p.iter().enumerate() {
                        finite(&format!("{path}.polynomial[{q}]"), name, *v)?;
                    }
                }
                Arm::Cosine(c) => {
                    for (f, v) in [("a", c.a), ("b", c.b), ("c", c.c)] {
                        finite(&format!("{path}.{f}"), name, v)?;
                    }
                }
            }
            arms.push((j, arm));
        }
        Ok(arms)
    }

    /// Muscle `i`'s maximal force: `max_force`, or `pcsa` times the
    /// specific tension.
    fn max_force(&self, i: usize) -> Result<f64, BiomechError> {
        let m = &self.muscles[i];
        let name = Some(m.name.as_str());
        let field = |f: &str| format!("muscles[{i}].{f}");
        match (m.max_force, m.pcsa) {
            (Some(f), None) => {
                non_negative(&field("max_force"), name, f)?;
                Ok(f)
            }
            (None, Some(pcsa)) => {
                non_negative(&field("pcsa"), name, pcsa)?;
                let tension = self.specific_tension.unwrap_or(31.8);
                let force = pcsa * tension;
                if !force.is_finite() {
                    return Err(at(
                        &field("pcsa"),
                        name,
                        format!(
                            "{} cm² times the specific tension {} N/cm² is not a finite force",
                            num(pcsa),
                            num(tension)
                        ),
                    ));
                }
                Ok(force)
            }
            (f, _) => Err(at(
                &format!("muscles[{i}]"),
                name,
                format!(
                    "give exactly one of max_force and pcsa, got {}",
                    if f.is_some() { "both" } else { "neither" }
                ),
            )),
        }
    }

    /// Muscle `i`'s normalised lengths at the joint ranges' ends: as given,
    /// or from its tendon geometry.
    fn lengths(
        &self,
        i: usize,
        arms: &[(usize, Arm)],
        joint_range: &[(f64, f64)],
    ) -> Result<(f64, f64), BiomechError> {
        let m = &self.muscles[i];
        let name = Some(m.name.as_str());
        let field = |f: &str| format!("muscles[{i}].{f}");
        let geometry = (
            m.optimal_fiber_length,
            m.tendon_slack_length,
            m.length_at_zero,
        );
        match (m.length_at_min, m.length_at_max, geometry) {
            (Some(lo), Some(hi), (None, None, None)) => {
                positive(&field("length_at_min"), name, lo)?;
                positive(&field("length_at_max"), name, hi)?;
                Ok((lo, hi))
            }
            (None, None, (Some(l0), Some(slack), Some(at_zero))) => {
                positive(&field("optimal_fiber_length"), name, l0)?;
                non_negative(&field("tendon_slack_length"), name, slack)?;
                positive(&field("length_at_zero"), name, at_zero)?;
                let g = TendonGeometry {
                    optimal_fiber_length: l0,
                    tendon_slack_length: slack,
                    length_at_zero: at_zero,
                };
                let (lo, hi) = g.range(arms, joint_range);
                for (l, end) in [(lo, "lower"), (hi, "upper")] {
                    if !l.is_finite() {
                        return Err(at(
                            &field("optimal_fiber_length"),
                            name,
                            format!(
                                "{} m gives a fibre length of {} L0 with the joints at the \
                                 {end} ends of their ranges",
                                num(l0),
                                approx(l)
                            ),
                        ));
                    }
                    if l <= 0.0 {
                        // the muscle–tendon length there
                        let mt = slack + l * l0;
                        return Err(if mt > 0.0 {
                            at(
                                &field("tendon_slack_length"),
                                name,
                                format!(
                                    "{} m leaves no fibre with the joints at the {end} ends of \
                                     their ranges, where the muscle–tendon length is {} m",
                                    num(slack),
                                    approx(mt)
                                ),
                            )
                        } else {
                            at(
                                &field("length_at_zero"),
                                name,
                                format!(
                                    "{} m is too short: with the joints at the {end} ends of \
                                     their ranges the moment arms shorten the muscle–tendon \
                                     length to {} m",
                                    num(at_zero),
                                    approx(mt)
                                ),
                            )
                        });
                    }
                }
                Ok((lo, hi))
            }
            _ => Err(at(
                &format!("muscles[{i}]"),
                name,
                "give either length_at_min and length_at_max (L0), or optimal_fiber_length, \
                 tendon_slack_length and length_at_zero (m)",
            )),
        }
    }

    /// The muscle-driven model's parameters (an error without muscles);
    /// errors name the field as [`ModelFile::from_json`]'s do.
    pub fn muscle_chain(&self) -> Result<MuscleChainParams, BiomechError> {
        let chain = self.chain()?;
        let k = chain.segment_count();
        if self.muscles.is_empty() {
            return Err(at(
                "muscles",
                None,
                "a muscle-driven chain needs at least one muscle",
            ));
        }
        if let Some(t) = self.specific_tension {
            positive("specific_tension", None, t)?;
        }
        let (lo, hi): (Vec<f64>, Vec<f64>) = chain.joint_range.iter().copied().unzip();
        let mut muscles = Vec::with_capacity(self.muscles.len());
        for (i, m) in self.muscles.iter().enumerate() {
            let moment_arms = self.moment_arms(i, k)?;
            let max_force = self.max_force(i)?;
            let (length_at_min, length_at_max) =
                self.lengths(i, &moment_arms, &chain.joint_range)?;
            // the length map l = offset + scale · excursion (MuscleChain)
            let excursion = |theta: &[f64]| -> f64 {
                moment_arms
                    .iter()
                    .map(|(j, r)| r.excursion(theta[*j]))
                    .sum()
            };
            let (e_lo, e_hi) = (excursion(&lo), excursion(&hi));
            let span = e_hi - e_lo;
            let name = Some(m.name.as_str());
            // an excursion that overflows: over a joint range far too wide
            // for arms that are finite near 0 rad, or an arm's coefficients
            for (j, r) in &moment_arms {
                let (a, b) = chain.joint_range[*j];
                let bounded = |t: f64| r.excursion(t.clamp(-10.0, 10.0)).is_finite();
                if !(r.excursion(a).is_finite() && r.excursion(b).is_finite())
                    && bounded(a)
                    && bounded(b)
                {
                    return Err(at(
                        &format!("joint_range[{j}]"),
                        None,
                        format!(
                            "[{}, {}] rad is so wide that the excursion of muscle {i} ({}) \
                             over it is not finite",
                            num(a),
                            num(b),
                            quoted(&m.name)
                        ),
                    ));
                }
            }
            if span == 0.0 || !span.is_finite() {
                return Err(at(
                    &format!("muscles[{i}].moment_arms"),
                    name,
                    format!(
                        "the excursion over the joint ranges is {} m: the length cannot be \
                         mapped onto its operating range",
                        approx(span)
                    ),
                ));
            }
            let scale = (length_at_max - length_at_min) / span;
            if !scale.is_finite() || !(length_at_min - scale * e_lo).is_finite() {
                let field = if m.length_at_max.is_some() {
                    "length_at_max"
                } else {
                    "optimal_fiber_length"
                };
                return Err(at(
                    &format!("muscles[{i}].{field}"),
                    name,
                    format!(
                        "the normalised lengths {} and {} L0 over an excursion of {} m give a \
                         length map whose slope is not finite",
                        approx(length_at_min),
                        approx(length_at_max),
                        approx(span)
                    ),
                ));
            }
            muscles.push(MuscleSpec {
                name: m.name.clone(),
                moment_arms,
                max_force,
                length_at_min,
                length_at_max,
            });
        }
        let curves = match self.curves.unwrap_or(CurvesName::Paper) {
            CurvesName::Paper => {
                if self.max_velocity.is_some() {
                    return Err(at(
                        "max_velocity",
                        None,
                        "applies to \"curves\": \"degroote\" only",
                    ));
                }
                let tension = self.tension.unwrap_or_default();
                tension.check()?;
                Curves::Paper(tension.params())
            }
            CurvesName::Degroote => {
                if self.tension.is_some() {
                    return Err(at(
                        "tension",
                        None,
                        "the paper's curve constants do not apply to \"curves\": \"degroote\"",
                    ));
                }
                let max_velocity = self.max_velocity.unwrap_or(10.0);
                positive("max_velocity", None, max_velocity)?;
                Curves::DeGroote {
                    curves: DeGrooteCurves::default(),
                    max_velocity,
                }
            }
        };
        let (t_act, t_deact) = (self.t_act.unwrap_or(0.050), self.t_deact.unwrap_or(0.066));
        positive("t_act", None, t_act)?;
        positive("t_deact", None, t_deact)?;
        let params = MuscleChainParams {
            chain,
            muscles,
            curves,
            t_act,
            t_deact,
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
                    return Err(at(
                        what,
                        None,
                        "applies to muscles, but the file lists none",
                    ));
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
