//! A [`PlanarChain`] driven by any set of Hill-type muscles given as data —
//! the paper's 6-muscle arm (section 3.2, eq. 30–31) generalised to other
//! joints, muscles and moment arms — with exact Jacobians.
//!
//! Muscle `i` spans one or more joints `j` with moment arms `r_ij(θ_j)`
//! ([`Arm`]: the paper's `a + b cos(c θ_j)` or a polynomial `Σ_q p_q θ_j^q`;
//! positive = flexor). Its
//! normalised length maps its excursion `L_i(θ) = Σ_j ∫₀^θj r_ij` linearly
//! onto its operating range over the chain's joint ranges, as the paper's
//! arm does: `l_i = length_at_min_i + k_i (L_i(θ) − L_i(θ_min))` with
//! `k_i = (length_at_max_i − length_at_min_i) / (L_i(θ_max) − L_i(θ_min))`,
//! `θ_min`, `θ_max` the lower and upper ends of every joint's range; its
//! normalised velocity is `v_i = k_i Σ_j r_ij θ̇_j`. Its force is
//! `F_i = F_max,i T(a_i, l_i, v_i)` with the model's [`Curves`] — the
//! paper's tension curves ([`TensionParams`]) or De Groote et al.'s (2016)
//! smooth ones ([`DeGrooteCurves`]) — the joint torques
//! `τ_j = Σ_i r_ij F_i` drive the chain, and the activations follow
//! eq. (30) with the model's time constants.

// Index loops mirror the sums over muscles and joints they implement.
#![allow(clippy::needless_range_loop)]

use ilqr_core::{ContinuousDynamics, Hessians, ModelResult};

use crate::chain::{ChainParams, PlanarChain, MAX_SEGMENTS};
use crate::degroote::DeGrooteCurves;
use crate::error::{finite, non_negative, num, positive, quoted, BiomechError};
use crate::muscle::MuscleArm;
use crate::muscle::{
    muscle_second_derivatives, MomentArm, MuscleParams, TensionConsts, TensionParams, Tensions,
    MUSCLES,
};
use crate::ArmParams;

/// The most coefficients of a polynomial moment arm (degree 5).
pub const MAX_POLYNOMIAL: usize = 6;

/// A muscle's moment arm at one joint (m; positive = flexor) as a function
/// of that joint's angle θ (rad).
///
/// ```
/// use biomech_models::muscle_chain::Arm;
/// use biomech_models::MomentArm;
/// let paper = Arm::from(MomentArm { a: 0.030, b: -0.011, c: 1.9 });
/// assert!((paper.value(0.0) - 0.019).abs() < 1e-15);
/// // r = 0.02 + 0.01 θ − 0.004 θ²: its slope and its integral from 0
/// let fitted = Arm::Polynomial(vec![0.02, 0.01, -0.004]);
/// assert!((fitted.value(1.0) - 0.026).abs() < 1e-15);
/// assert!((fitted.slope(1.0) - 0.002).abs() < 1e-15);
/// assert!((fitted.excursion(1.0) - (0.02 + 0.005 - 0.004 / 3.0)).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum Arm {
    /// The paper's `a + b cos(c θ)`.
    Cosine(MomentArm),
    /// `Σ_q p_q θ^q` with the coefficients `p_0, p_1, …` (m/rad^q), at most
    /// [`MAX_POLYNOMIAL`] of them: the form moment arms fitted to
    /// cadaver or musculoskeletal-model data are usually given in.
    Polynomial(Vec<f64>),
}

impl From<MomentArm> for Arm {
    fn from(r: MomentArm) -> Self {
        Arm::Cosine(r)
    }
}

impl Arm {
    /// `r(θ)` (m).
    pub fn value(&self, theta: f64) -> f64 {
        match self {
            Arm::Cosine(r) => r.value(theta),
            Arm::Polynomial(p) => p.iter().rev().fold(0.0, |acc, c| acc * theta + c),
        }
    }
    /// `dr/dθ` (m/rad).
    pub fn slope(&self, theta: f64) -> f64 {
        match self {
            Arm::Cosine(r) => r.slope(theta),
            Arm::Polynomial(p) => (1..p.len())
                .rev()
                .fold(0.0, |acc, q| acc * theta + q as f64 * p[q]),
        }
    }
    /// The excursion `∫₀^θ r` (m).
    pub fn excursion(&self, theta: f64) -> f64 {
        match self {
            Arm::Cosine(r) => r.excursion(theta),
            Arm::Polynomial(p) => {
                theta
                    * (0..p.len())
                        .rev()
                        .fold(0.0, |acc, q| acc * theta + p[q] / (q + 1) as f64)
            }
        }
    }
    /// Every coefficient finite, and at most [`MAX_POLYNOMIAL`] of a
    /// polynomial (at least one).
    fn check(&self) -> Result<(), String> {
        match self {
            Arm::Cosine(r) if ![r.a, r.b, r.c].iter().all(|v| v.is_finite()) => {
                Err(format!("is not finite: {r:?}"))
            }
            Arm::Polynomial(p) if p.is_empty() || p.len() > MAX_POLYNOMIAL => Err(format!(
                "a polynomial needs 1 to {MAX_POLYNOMIAL} coefficients, got {}",
                p.len()
            )),
            Arm::Polynomial(p) if !p.iter().all(|v| v.is_finite()) => {
                Err(format!("is not finite: {p:?}"))
            }
            _ => Ok(()),
        }
    }
}

/// A muscle's geometry as musculoskeletal models give it, with a rigid
/// tendon: the muscle–tendon length is `L_MT(θ) = length_at_zero − Σ_j
/// ∫₀^θj r_ij` (a flexor shortens as its joints flex), and the normalised
/// fibre length is `l = (L_MT − tendon_slack_length) / optimal_fiber_length`.
/// [`TendonGeometry::range`] turns it into the normalised lengths at the
/// joint ranges' ends that a [`MuscleSpec`] holds — the same linear map.
///
/// ```
/// use biomech_models::muscle_chain::{Arm, TendonGeometry};
/// let geometry = TendonGeometry {
///     optimal_fiber_length: 0.1,
///     tendon_slack_length: 0.2,
///     length_at_zero: 0.31,
/// };
/// // a constant 2 cm flexor arm over an elbow range of [0, 2.5] rad
/// let arms = [(0, Arm::Polynomial(vec![0.02]))];
/// let (at_min, at_max) = geometry.range(&arms, &[(0.0, 2.5)]);
/// assert!((at_min - 1.1).abs() < 1e-12 && (at_max - 0.6).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TendonGeometry {
    /// Optimal fibre length `L0` (m), positive.
    pub optimal_fiber_length: f64,
    /// Tendon slack length (m), non-negative.
    pub tendon_slack_length: f64,
    /// Muscle–tendon length with every joint at 0 rad (m).
    pub length_at_zero: f64,
}

impl TendonGeometry {
    /// The normalised fibre lengths `(length_at_min, length_at_max)` with
    /// every joint at the lower and at the upper end of its range.
    pub fn range(&self, arms: &[(usize, Arm)], joint_range: &[(f64, f64)]) -> (f64, f64) {
        let at = |upper: bool| {
            let excursion: f64 = arms
                .iter()
                .map(|(j, r)| {
                    let (lo, hi) = joint_range.get(*j).copied().unwrap_or((0.0, 0.0));
                    r.excursion(if upper { hi } else { lo })
                })
                .sum();
            (self.length_at_zero - excursion - self.tendon_slack_length) / self.optimal_fiber_length
        };
        (at(false), at(true))
    }

    /// Checks the three lengths (errors name the field).
    pub fn validate(&self) -> Result<(), BiomechError> {
        positive("muscle.optimal_fiber_length", self.optimal_fiber_length)?;
        non_negative("muscle.tendon_slack_length", self.tendon_slack_length)?;
        positive("muscle.length_at_zero", self.length_at_zero)
    }
}

/// One muscle of a [`MuscleChain`].
///
/// ```
/// use biomech_models::muscle_chain::{Arm, MuscleSpec};
/// use biomech_models::MomentArm;
/// // an elbow flexor: 2 cm of moment arm at joint 1
/// let biceps = MuscleSpec {
///     name: "biceps".into(),
///     moment_arms: vec![(1, MomentArm::constant(0.02).into())],
///     max_force: 600.0,
///     length_at_min: 1.2,
///     length_at_max: 0.7,
/// };
/// assert_eq!(biceps.moment_arms[0].0, 1);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleSpec {
    /// The muscle's name (for errors and plots).
    pub name: String,
    /// The joints it spans (chain joint indices, each at most once) and its
    /// moment arm at each.
    pub moment_arms: Vec<(usize, Arm)>,
    /// Maximal isometric force `F_max` (N), non-negative (PCSA × specific
    /// tension).
    pub max_force: f64,
    /// Normalised length (L0) with every joint at the lower end of its range.
    pub length_at_min: f64,
    /// Normalised length (L0) with every joint at the upper end of its range.
    pub length_at_max: f64,
}

/// A muscle model's tension curves `T(a, l, v)` (normalised length `l` in
/// L0, velocity `v` in L0/s, negative = shortening).
///
/// ```
/// use biomech_models::muscle_chain::Curves;
/// assert!(matches!(Curves::default(), Curves::Paper(_)));
/// let smooth = Curves::DeGroote { curves: Default::default(), max_velocity: 10.0 };
/// # let _ = smooth;
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Curves {
    /// The paper's (Brown, Cheng & Loeb's Virtual Muscle curves as the
    /// paper writes them): `T = A(a, l) (FL FV + FP)`.
    Paper(TensionParams),
    /// De Groote et al. (2016) with a rigid tendon **\[assumed\]** (the
    /// fibre takes the whole muscle length): `T = a f_L(l) f_V(v / v_max) +
    /// f_PE(l)`, `max_velocity` `v_max` in L0/s (10 is the usual value).
    DeGroote {
        /// The curves' constants.
        curves: DeGrooteCurves,
        /// Maximal shortening velocity `v_max` (L0/s), positive.
        max_velocity: f64,
    },
}

impl Default for Curves {
    fn default() -> Self {
        Curves::Paper(TensionParams::default())
    }
}

/// The chain, its muscles, the tension curves and the activation dynamics.
///
/// ```
/// use biomech_models::muscle_chain::MuscleChainParams;
/// use biomech_models::{ArmParams, MuscleParams};
/// let paper = MuscleChainParams::from_paper(&ArmParams::default(), &MuscleParams::default());
/// assert_eq!(paper.muscles.len(), 6);
/// assert_eq!(paper.muscles[0].name, "EF");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleChainParams {
    /// The skeleton; its joint ranges define the length mapping.
    pub chain: ChainParams,
    /// The muscles (at least one).
    pub muscles: Vec<MuscleSpec>,
    /// The tension curves (the paper's by default).
    pub curves: Curves,
    /// Activation time constant `t_act` (s).
    pub t_act: f64,
    /// Deactivation time constant `t_deact` (s).
    pub t_deact: f64,
}

impl MuscleChainParams {
    /// The paper's 6-muscle arm as data: its two segments, the joint ranges
    /// of its length mapping (`joint_min`, `joint_max`), its six muscle
    /// groups (EF, EE, SF, SE, BF, BE) with `F_max = specific_tension ·
    /// PCSA`, and its curves and time constants.
    pub fn from_paper(arm: &ArmParams, muscles: &MuscleParams) -> Self {
        let mut chain = ChainParams::from_arm(arm);
        chain.joint_range = (0..2)
            .map(|j| (muscles.joint_min[j], muscles.joint_max[j]))
            .collect();
        let names = ["EF", "EE", "SF", "SE", "BF", "BE"];
        let specs = (0..MUSCLES)
            .map(|i| MuscleSpec {
                name: names[i].into(),
                // a joint whose arm is identically zero is not spanned
                moment_arms: (0..2)
                    .filter(|&j| {
                        let r = muscles.moment_arms[i][j];
                        r.a != 0.0 || r.b != 0.0
                    })
                    .map(|j| (j, muscles.moment_arms[i][j].into()))
                    .collect(),
                max_force: muscles.specific_tension * muscles.pcsa[i],
                length_at_min: muscles.length_at_min[i],
                length_at_max: muscles.length_at_max[i],
            })
            .collect();
        Self {
            chain,
            muscles: specs,
            curves: Curves::Paper(muscles.tension),
            t_act: muscles.t_act,
            t_deact: muscles.t_deact,
        }
    }

    /// Excursion `L_i(θ)` (m) of muscle `i`.
    fn excursion(&self, i: usize, theta: &[f64]) -> f64 {
        self.muscles[i]
            .moment_arms
            .iter()
            .map(|(j, r)| r.excursion(theta[*j]))
            .sum()
    }

    /// Checks the chain, every muscle (errors name the muscle and the
    /// field), the curves and the time constants.
    pub fn validate(&self) -> Result<(), BiomechError> {
        self.chain.validate()?;
        let k = self.chain.segment_count();
        if self.muscles.is_empty() {
            return Err(BiomechError::InvalidParameter {
                what: "muscles",
                reason: "a muscle-driven chain needs at least one muscle".into(),
            });
        }
        let (lo, hi): (Vec<f64>, Vec<f64>) = self.chain.joint_range.iter().copied().unzip();
        for (i, m) in self.muscles.iter().enumerate() {
            let bad = |what: &'static str, reason: String| {
                Err(BiomechError::InvalidParameter {
                    what,
                    reason: format!("muscle {i} ({}): {reason}", quoted(&m.name)),
                })
            };
            if m.moment_arms.is_empty() {
                return bad("muscle.moment_arms", "spans no joint".into());
            }
            for (n, (j, r)) in m.moment_arms.iter().enumerate() {
                if *j >= k {
                    return bad(
                        "muscle.moment_arms",
                        format!("joint {j} does not exist: the chain has joints 0..{k}"),
                    );
                }
                if m.moment_arms[..n].iter().any(|(other, _)| other == j) {
                    return bad("muscle.moment_arms", format!("joint {j} is listed twice"));
                }
                if let Err(reason) = r.check() {
                    return bad(
                        "muscle.moment_arms",
                        format!("the moment arm at joint {j} {reason}"),
                    );
                }
            }
            let named = |e: BiomechError| match e {
                BiomechError::InvalidParameter { what, reason } => BiomechError::InvalidParameter {
                    what,
                    reason: format!("muscle {i} ({}): {reason}", quoted(&m.name)),
                },
                other => other,
            };
            non_negative("muscle.max_force", m.max_force).map_err(named)?;
            positive("muscle.length_at_min", m.length_at_min).map_err(named)?;
            positive("muscle.length_at_max", m.length_at_max).map_err(named)?;
            let (e_lo, e_hi) = (self.excursion(i, &lo), self.excursion(i, &hi));
            let span = e_hi - e_lo;
            if span == 0.0 || !span.is_finite() {
                return bad(
                    "muscle.moment_arms",
                    format!(
                        "its excursion over the joint ranges is {} m: its length cannot be \
                         mapped onto its operating range",
                        num(span)
                    ),
                );
            }
            // the length map l = offset + scale · excursion (MuscleChain::general)
            let scale = (m.length_at_max - m.length_at_min) / span;
            if !scale.is_finite() || !(m.length_at_min - scale * e_lo).is_finite() {
                return bad(
                    "muscle.length_at_max",
                    format!(
                        "{} L0 from length_at_min {} over an excursion of {} m: the length map's \
                         slope is not finite",
                        num(m.length_at_max),
                        num(m.length_at_min),
                        num(span)
                    ),
                );
            }
        }
        finite("t_act", &[self.t_act])?;
        positive("t_act", self.t_act)?;
        positive("t_deact", self.t_deact)?;
        match &self.curves {
            Curves::Paper(t) => t.validate(),
            Curves::DeGroote {
                curves,
                max_velocity,
            } => {
                positive("max_velocity", *max_velocity)?;
                curves.validate()
            }
        }
    }
}

/// A moment arm at one joint as the evaluation reads it: from
/// `(s, co) = sin_cos(c θ)` of a shared wave (`(0, 1)` for slot 0, the
/// constant and polynomial arms), `r = a + b co`, `dr/dθ = dr s`, excursion
/// `ea θ + eb s`, as the hand-written arm's; plus a polynomial's terms of
/// degree ≥ 1 ([`PolyTerm`]). A joint the muscle does not span is all
/// zeros.
#[derive(Debug, Clone, Copy, Default)]
struct ArmTerm {
    a: f64,
    b: f64,
    c: f64,
    /// `−b c`.
    dr: f64,
    /// `a`, or `a + b` for a constant arm.
    ea: f64,
    /// `b / c`, or 0 for a constant arm.
    eb: f64,
    /// The shared wave: 0 for none, `1..` into the model's waves,
    /// `usize::MAX` past the stack table (evaluated on its own).
    slot: usize,
}

impl ArmTerm {
    fn new(arm: &Arm, waves: &mut Vec<(usize, f64)>, joint: usize) -> Self {
        let r = match arm {
            Arm::Cosine(r) => *r,
            // the polynomial's constant; its other terms are a PolyTerm's
            Arm::Polynomial(p) => MomentArm::constant(p[0]),
        };
        if r.c == 0.0 {
            return ArmTerm {
                a: r.a,
                b: r.b,
                ea: r.a + r.b,
                ..Default::default()
            };
        }
        let slot = match waves.iter().position(|w| *w == (joint, r.c)) {
            Some(s) => s + 1,
            None => {
                waves.push((joint, r.c));
                waves.len()
            }
        };
        ArmTerm {
            a: r.a,
            b: r.b,
            c: r.c,
            dr: -r.b * r.c,
            ea: r.a,
            eb: r.b / r.c,
            slot: if slot < WAVES { slot } else { usize::MAX },
        }
    }
}

/// A polynomial arm's terms of degree `q ≥ 1`, by Horner: `r = Σ p_q θ^q`,
/// `dr/dθ = Σ q p_q θ^(q−1)`, excursion `Σ p_q θ^(q+1) / (q + 1)`.
#[derive(Debug, Clone, Copy, Default)]
struct PolyTerm {
    /// `p_q` at index `q` (index 0 unused).
    p: [f64; MAX_POLYNOMIAL],
    /// `q p_q` at index `q − 1`.
    dp: [f64; MAX_POLYNOMIAL],
    /// `p_q / (q + 1)` at index `q − 1`.
    ep: [f64; MAX_POLYNOMIAL],
}

impl PolyTerm {
    fn new(arm: &Arm) -> Self {
        let mut t = PolyTerm::default();
        if let Arm::Polynomial(p) = arm {
            for q in 1..p.len() {
                t.p[q] = p[q];
                t.dp[q - 1] = q as f64 * p[q];
                t.ep[q - 1] = p[q] / (q + 1) as f64;
            }
        }
        t
    }

    /// `(r, dr/dθ, excursion)` of the terms of degree ≥ 1.
    #[inline(always)]
    fn eval(&self, theta: f64) -> (f64, f64, f64) {
        let (mut r, mut dr, mut e) = (0.0, 0.0, 0.0);
        for q in (1..MAX_POLYNOMIAL).rev() {
            r = r * theta + self.p[q];
            dr = dr * theta + self.dp[q - 1];
            e = e * theta + self.ep[q - 1];
        }
        (r * theta, dr, e * theta * theta)
    }
}

/// [`LANES`] muscles (the last chunk padded with muscles of no force at
/// `l = 1`, `v = 0`) in a dense layout, every joint of a `K`-segment chain
/// for each, so that the evaluation runs fixed-size loops: their arms and
/// `l = offset + k L(θ)`, `F_max`.
#[derive(Debug, Clone)]
struct Chunk {
    terms: [[ArmTerm; MAX_SEGMENTS]; LANES],
    /// The polynomial terms, if any muscle of the chunk has one.
    poly: Option<Box<[[PolyTerm; MAX_SEGMENTS]; LANES]>>,
    k: [f64; LANES],
    offset: [f64; LANES],
    f0: [f64; LANES],
    /// The first muscle's index and the number of real muscles.
    first: usize,
    len: usize,
}

/// Distinct waves `(joint, c)` whose `sin_cos` one evaluation shares (slot
/// 0 is the constant arms'); more are evaluated per arm.
const WAVES: usize = 24;

/// The muscle-driven planar chain: state `(θ (k), θ̇ (k), a (p))` for k
/// segments and p muscles, control the neural inputs `u` (p). Jacobians
/// are exact: the chain's, with the torques' derivatives through `M⁻¹`.
///
/// ```
/// use biomech_models::muscle_chain::{MuscleChain, MuscleChainParams};
/// use biomech_models::{ArmParams, MuscleArm, MuscleParams};
/// use ilqr_core::ContinuousDynamics;
/// let (arm, muscles) = (ArmParams::default(), MuscleParams::default());
/// let chain = MuscleChain::new(MuscleChainParams::from_paper(&arm, &muscles))?;
/// let paper = MuscleArm::new(arm, muscles)?;
/// let mut x = [0.0; 10];
/// x[..4].copy_from_slice(&[0.4, 1.1, 0.3, -0.2]);
/// x[4..].copy_from_slice(&[0.1, 0.2, 0.3, 0.1, 0.05, 0.2]);
/// let u = [0.5; 6];
/// let (mut a, mut b) = ([0.0; 10], [0.0; 10]);
/// chain.derivative(&x, &u, &mut a)?;
/// paper.derivative(&x, &u, &mut b)?;
/// assert!(a.iter().zip(&b).all(|(p, q)| (p - q).abs() <= 1e-12 * q.abs().max(1.0)));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct MuscleChain {
    params: MuscleChainParams,
    skeleton: PlanarChain,
    /// The muscles, [`LANES`] at a time.
    chunks: Vec<Chunk>,
    tension: Tension,
    /// The distinct `(joint, c ≠ 0)` of the moment arms (at most
    /// `WAVES − 1`): one `sin_cos` each per evaluation.
    waves: Vec<(usize, f64)>,
    /// The model in the hand-written arm's layout — two segments, six
    /// muscles with `a + b cos(c θ)` arms, the paper's curves — which then
    /// evaluates it with its fixed-size kernel (see [`MuscleChain::new`]).
    paper: Option<Box<MuscleArm>>,
}

/// The curves with their per-model constants.
#[derive(Debug, Clone)]
enum Tension {
    Paper(TensionConsts),
    DeGroote(DeGrooteCurves, f64),
}

impl Tension {
    /// `T` and, if `D`, its derivatives of `LANES` muscles.
    fn eval<const D: bool>(
        &self,
        a: &[f64; LANES],
        l: &[f64; LANES],
        v: &[f64; LANES],
    ) -> Result<Tensions<LANES>, BiomechError> {
        match self {
            Tension::Paper(c) => c.eval_all::<LANES, D>(a, l, v),
            Tension::DeGroote(c, vmax) => {
                let mut out = Tensions {
                    t: [0.0; LANES],
                    t_a: [0.0; LANES],
                    t_l: [0.0; LANES],
                    t_v: [0.0; LANES],
                };
                for i in 0..LANES {
                    let (fl, fl_l, _) = c.active_force_length_derivatives(l[i]);
                    let (fpe, fpe_l, _) = c.passive_force_length_derivatives(l[i]);
                    let (fv, fv_v, _) = c.force_velocity_derivatives(v[i] / vmax);
                    out.t[i] = a[i] * fl * fv + fpe;
                    if D {
                        out.t_a[i] = fl * fv;
                        out.t_l[i] = a[i] * fl_l * fv + fpe_l;
                        out.t_v[i] = a[i] * fl * fv_v / vmax;
                    }
                }
                Ok(out)
            }
        }
    }
}

impl MuscleChain {
    /// The model from validated parameters. A model in the hand-written
    /// arm's layout (two segments, six muscles with `a + b cos(c θ)` moment
    /// arms, the paper's curves: the paper's arm and any variant of its
    /// numbers) is evaluated by [`MuscleArm`]'s fixed-size kernel, the same
    /// equations (measured on the paper's arm from its file: 1.01× the
    /// hand-written arm's solve time with the kernel, 1.04–1.05× with the
    /// general code); [`MuscleChain::general`] keeps the general code for
    /// every model, as [`PlanarChain::general`] does for the chain.
    pub fn new(params: MuscleChainParams) -> Result<Self, BiomechError> {
        let mut model = Self::general(params)?;
        model.paper = model.paper_arm().map(Box::new);
        Ok(model)
    }

    /// The model evaluated by the general code whatever its layout (a
    /// reference for tests).
    ///
    /// ```
    /// use biomech_models::muscle_chain::{MuscleChain, MuscleChainParams};
    /// use biomech_models::{ArmParams, MuscleParams};
    /// use ilqr_core::ContinuousDynamics;
    /// let p = MuscleChainParams::from_paper(&ArmParams::default(), &MuscleParams::default());
    /// let (fast, general) = (MuscleChain::new(p.clone())?, MuscleChain::general(p)?);
    /// let x = [0.4, 1.1, 0.3, -0.2, 0.1, 0.2, 0.3, 0.1, 0.05, 0.2];
    /// let (mut a, mut b) = ([0.0; 10], [0.0; 10]);
    /// fast.derivative(&x, &[0.5; 6], &mut a)?;
    /// general.derivative(&x, &[0.5; 6], &mut b)?;
    /// assert!(a.iter().zip(&b).all(|(p, q)| (p - q).abs() <= 1e-12 * q.abs().max(1.0)));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn general(params: MuscleChainParams) -> Result<Self, BiomechError> {
        params.validate()?;
        let skeleton = PlanarChain::new(params.chain.clone())?;
        let (lo, hi): (Vec<f64>, Vec<f64>) = params.chain.joint_range.iter().copied().unzip();
        let mut waves: Vec<(usize, f64)> = Vec::new();
        let chunks = (0..params.muscles.len())
            .step_by(LANES)
            .map(|first| {
                let len = LANES.min(params.muscles.len() - first);
                let mut chunk = Chunk {
                    terms: [[ArmTerm::default(); MAX_SEGMENTS]; LANES],
                    poly: None,
                    k: [0.0; LANES],
                    offset: [1.0; LANES],
                    f0: [0.0; LANES],
                    first,
                    len,
                };
                for lane in 0..len {
                    let i = first + lane;
                    let m = &params.muscles[i];
                    let (e_lo, e_hi) = (params.excursion(i, &lo), params.excursion(i, &hi));
                    let k = (m.length_at_max - m.length_at_min) / (e_hi - e_lo);
                    chunk.k[lane] = k;
                    chunk.offset[lane] = m.length_at_min - k * e_lo;
                    chunk.f0[lane] = m.max_force;
                    for (j, arm) in &m.moment_arms {
                        chunk.terms[lane][*j] = ArmTerm::new(arm, &mut waves, *j);
                        if matches!(arm, Arm::Polynomial(_)) {
                            chunk.poly.get_or_insert_with(Default::default)[lane][*j] =
                                PolyTerm::new(arm);
                        }
                    }
                }
                chunk
            })
            .collect();
        waves.truncate(WAVES - 1);
        let tension = match &params.curves {
            Curves::Paper(t) => Tension::Paper(TensionConsts::new(t)),
            Curves::DeGroote {
                curves,
                max_velocity,
            } => Tension::DeGroote(*curves, *max_velocity),
        };
        Ok(Self {
            params,
            skeleton,
            chunks,
            tension,
            waves,
            paper: None,
        })
    }

    /// The model as a [`MuscleArm`], if it has that arm's layout: two
    /// segments, six muscles with cosine arms, the paper's curves (forces
    /// as `specific_tension = 1` N/cm² times `pcsa = F_max`, exact).
    fn paper_arm(&self) -> Option<MuscleArm> {
        let p = &self.params;
        let Curves::Paper(tension) = p.curves else {
            return None;
        };
        if p.chain.segment_count() != 2 || p.muscles.len() != MUSCLES {
            return None;
        }
        let s = &p.chain.segments;
        let mut friction = [0.0; 4];
        friction.copy_from_slice(&p.chain.viscosity);
        let arm = ArmParams {
            mass: [s[0].mass, s[1].mass],
            length: [s[0].length, s[1].length],
            com: [s[0].com, s[1].com],
            inertia: [s[0].inertia, s[1].inertia],
            friction,
        };
        let mut muscles = MuscleParams {
            specific_tension: 1.0,
            joint_min: [p.chain.joint_range[0].0, p.chain.joint_range[1].0],
            joint_max: [p.chain.joint_range[0].1, p.chain.joint_range[1].1],
            tension,
            t_act: p.t_act,
            t_deact: p.t_deact,
            ..MuscleParams::default()
        };
        for (i, m) in p.muscles.iter().enumerate() {
            muscles.moment_arms[i] = [MomentArm::constant(0.0); 2];
            for (j, arm) in &m.moment_arms {
                let Arm::Cosine(r) = arm else {
                    return None;
                };
                muscles.moment_arms[i][*j] = *r;
            }
            muscles.pcsa[i] = m.max_force;
            muscles.length_at_min[i] = m.length_at_min;
            muscles.length_at_max[i] = m.length_at_max;
        }
        MuscleArm::new(arm, muscles).ok()
    }

    /// The parameters.
    pub fn params(&self) -> &MuscleChainParams {
        &self.params
    }

    /// The number of segments k.
    pub fn segments(&self) -> usize {
        self.params.chain.segment_count()
    }

    /// Normalised muscle lengths `l_i(θ)` (L0).
    ///
    /// ```
    /// use biomech_models::muscle_chain::{MuscleChain, MuscleChainParams};
    /// use biomech_models::{ArmParams, MuscleParams};
    /// let chain = MuscleChain::new(MuscleChainParams::from_paper(
    ///     &ArmParams::default(), &MuscleParams::default()))?;
    /// assert!((chain.lengths(&[0.0, 0.0])[3] - 0.7).abs() < 1e-12); // SE at θ_min
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub fn lengths(&self, theta: &[f64]) -> Vec<f64> {
        self.chunks
            .iter()
            .flat_map(|c| {
                (0..c.len).map(move |lane| {
                    c.offset[lane] + c.k[lane] * self.params.excursion(c.first + lane, theta)
                })
            })
            .collect()
    }

    /// `(ȧ, ∂ȧ/∂a, ∂ȧ/∂u)` of eq. (30) for one muscle.
    fn activation(&self, a: f64, u: f64) -> (f64, f64, f64) {
        crate::muscle::activation(self.params.t_act, self.params.t_deact, a, u)
    }

    /// One pass over the muscles in chunks of [`LANES`] (the tension curves
    /// run lane by lane, as the hand-written arm's six): the joint torques
    /// `τ_j = Σ_i r_ij F_i`, and if `D` their derivatives — `∂τ/∂(θ, θ̇)`
    /// into `dtau` (row j: `∂τ_j/∂θ`, then `∂τ_j/∂θ̇`) and, for muscle i,
    /// `∂τ/∂a_i` to `da(i, ·)`.
    ///
    /// `K` is the number of segments (a constant, so that the loops over
    /// joints are fixed-size).
    #[inline(always)]
    fn torques<const D: bool, const K: usize>(
        &self,
        x: &[f64],
        dtau: &mut [[f64; 2 * MAX_SEGMENTS]; MAX_SEGMENTS],
        mut da: impl FnMut(usize, &[f64; MAX_SEGMENTS]),
    ) -> Result<[f64; MAX_SEGMENTS], BiomechError> {
        let mut tau = [0.0; MAX_SEGMENTS];
        let mut trig = [(0.0, 1.0); WAVES];
        for (t, &(j, c)) in trig[1..].iter_mut().zip(&self.waves) {
            *t = (c * x[j]).sin_cos();
        }
        for chunk in &self.chunks {
            let (mut a, mut l, mut v) = ([0.0; LANES], [1.0; LANES], [0.0; LANES]);
            let mut r = [[0.0; K]; LANES];
            let mut slope = [[0.0; K]; LANES];
            let mut exc = [0.0; LANES];
            for lane in 0..LANES {
                for j in 0..K {
                    let p = &chunk.terms[lane][j];
                    let (s, co) = match trig.get(p.slot) {
                        Some(t) => *t,
                        None => (p.c * x[j]).sin_cos(),
                    };
                    r[lane][j] = p.a + p.b * co;
                    slope[lane][j] = p.dr * s;
                    exc[lane] += p.ea * x[j] + p.eb * s;
                }
            }
            if let Some(poly) = &chunk.poly {
                for lane in 0..LANES {
                    for j in 0..K {
                        let (pr, ps, pe) = poly[lane][j].eval(x[j]);
                        r[lane][j] += pr;
                        slope[lane][j] += ps;
                        exc[lane] += pe;
                    }
                }
            }
            for lane in 0..LANES {
                let vel: f64 = (0..K).map(|j| r[lane][j] * x[K + j]).sum();
                l[lane] = chunk.offset[lane] + chunk.k[lane] * exc[lane];
                v[lane] = chunk.k[lane] * vel;
                if lane < chunk.len {
                    a[lane] = x[2 * K + chunk.first + lane];
                }
            }
            let t = self.tension.eval::<D>(&a, &l, &v).map_err(|e| match e {
                BiomechError::NonPositiveLength { muscle, length } => {
                    BiomechError::NonPositiveLength {
                        muscle: chunk.first + muscle,
                        length,
                    }
                }
                BiomechError::ExponentOutOfRange { muscle, length, nf } => {
                    BiomechError::ExponentOutOfRange {
                        muscle: chunk.first + muscle,
                        length,
                        nf,
                    }
                }
                other => other,
            })?;
            for lane in 0..LANES {
                let force = chunk.f0[lane] * t.t[lane];
                for j in 0..K {
                    tau[j] += r[lane][j] * force;
                }
                if D {
                    let fk = chunk.f0[lane] * chunk.k[lane];
                    // ∂F_i/∂θ_j and ∂F_i/∂θ̇_j
                    let mut df = [0.0; 2 * MAX_SEGMENTS];
                    for j in 0..K {
                        let (rv, sl) = (r[lane][j], slope[lane][j]);
                        df[j] = fk * (t.t_l[lane] * rv + t.t_v[lane] * sl * x[K + j]);
                        df[K + j] = fk * t.t_v[lane] * rv;
                    }
                    let df_a = chunk.f0[lane] * t.t_a[lane];
                    let mut col = [0.0; MAX_SEGMENTS];
                    for j in 0..K {
                        let rv = r[lane][j];
                        for c in 0..2 * K {
                            dtau[j][c] += rv * df[c];
                        }
                        dtau[j][j] += slope[lane][j] * force;
                        col[j] = rv * df_a;
                    }
                    if lane < chunk.len {
                        da(chunk.first + lane, &col);
                    }
                }
            }
        }
        Ok(tau)
    }
}

/// Muscles per run of the tension curves (the lanes of
/// `TensionConsts::eval_all`): six, as the paper's arm (measured before
/// the 2-link closed forms: the loaded paper arm's solve took 16.5 ms with 4
/// lanes, 13.6 ms with 6 and 14.1 ms with 8; the hand-written arm 9.1 ms).
const LANES: usize = 6;

impl ContinuousDynamics for MuscleChain {
    fn state_dim(&self) -> usize {
        2 * self.segments() + self.params.muscles.len()
    }
    fn control_dim(&self) -> usize {
        self.params.muscles.len()
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        if let Some(arm) = &self.paper {
            return arm.derivative(x, u, xdot);
        }
        let k = self.segments();
        let mut unused = [[0.0; 2 * MAX_SEGMENTS]; MAX_SEGMENTS];
        let none = |_: usize, _: &[f64; MAX_SEGMENTS]| {};
        let tau = match k {
            1 => self.torques::<false, 1>(x, &mut unused, none),
            2 => self.torques::<false, 2>(x, &mut unused, none),
            _ => self.torques::<false, 3>(x, &mut unused, none),
        }?;
        self.skeleton
            .derivative(&x[..2 * k], &tau[..k], &mut xdot[..2 * k])?;
        for i in 0..self.params.muscles.len() {
            xdot[2 * k + i] = self.activation(x[2 * k + i], u[i]).0;
        }
        Ok(())
    }

    /// The skeleton rows by differences of the exact Jacobians along the
    /// states only, the activation rows exactly (as the hand-written arm's).
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        let t = (self.params.t_act, self.params.t_deact);
        muscle_second_derivatives(self, 2 * self.segments(), t, x, u, w, out)
    }

    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        if let Some(arm) = &self.paper {
            return arm.jacobians(x, u, fx, fu);
        }
        match self.segments() {
            1 => self.jacobians_of::<1>(x, u, fx, fu),
            2 => self.jacobians_of::<2>(x, u, fx, fu),
            _ => self.jacobians_of::<3>(x, u, fx, fu),
        }
    }
}

impl MuscleChain {
    /// [`ContinuousDynamics::jacobians`] for `K` segments.
    fn jacobians_of<const K: usize>(
        &self,
        x: &[f64],
        u: &[f64],
        fx: &mut [f64],
        fu: &mut [f64],
    ) -> ModelResult<()> {
        let p = self.params.muscles.len();
        let (n, ns) = (2 * K + p, 2 * K);
        fx[..n * n].fill(0.0);
        fu[..n * p].fill(0.0);
        // ∂τ/∂(θ, θ̇), and ∂τ/∂a_i parked in rows K.. of fx's column 2K + i
        // until M⁻¹ is known
        let mut dtau = [[0.0; 2 * MAX_SEGMENTS]; MAX_SEGMENTS];
        let tau = self.torques::<true, K>(x, &mut dtau, |i, col| {
            for j in 0..K {
                fx[(K + j) * n + ns + i] = col[j];
            }
        })?;
        // the chain's ∂(θ̇, θ̈)/∂(θ, θ̇) at these torques, and M⁻¹ = ∂θ̈/∂τ
        let minv = self.skeleton.state_jacobian(&x[..ns], &tau[..K], fx, n)?;
        for row in 0..K {
            let m = &minv[row * K..(row + 1) * K];
            let out = &mut fx[(K + row) * n..(K + row) * n + ns];
            for c in 0..ns {
                out[c] += (0..K).map(|j| m[j] * dtau[j][c]).sum::<f64>();
            }
        }
        // ∂θ̈/∂a_i = M⁻¹ ∂τ/∂a_i
        for i in 0..p {
            let mut g = [0.0; MAX_SEGMENTS];
            for j in 0..K {
                g[j] = fx[(K + j) * n + ns + i];
            }
            for row in 0..K {
                fx[(K + row) * n + ns + i] = (0..K).map(|j| minv[row * K + j] * g[j]).sum();
            }
            let (_, d_a, d_u) = self.activation(x[ns + i], u[i]);
            fx[(ns + i) * n + ns + i] = d_a;
            fu[(ns + i) * p + i] = d_u;
        }
        Ok(())
    }
}
