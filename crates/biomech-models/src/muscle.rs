//! The 2-link arm driven by 6 muscle groups (section 3.2, eq. 30–31).
//!
//! Muscle groups, in this order everywhere (index 0–5): elbow flexors (EF),
//! elbow extensors (EE), shoulder flexors (SF), shoulder extensors (SE),
//! biarticulate flexors (BF), biarticulate extensors (BE).

use ilqr_core::{ContinuousDynamics, Hessians, ModelResult};

use crate::arm::{ArmCore, ArmParams};
use crate::error::{check_len, finite, negative, non_negative, positive, BiomechError};
use crate::fastmath;
use crate::params::{array, number, Param};

/// Number of muscle groups.
pub const MUSCLES: usize = 6;

/// A moment arm `r(θ) = a + b cos(c θ)` (m) of one muscle at one joint;
/// positive = flexor. A constant arm has `b = 0`.
///
/// ```
/// use biomech_models::MomentArm;
/// let r = MomentArm { a: 0.030, b: -0.011, c: 1.9 };
/// assert!((r.value(0.0) - 0.019).abs() < 1e-15);
/// // the excursion is the integral of the arm: a θ + (b / c) sin(c θ)
/// assert!((r.excursion(1.0) - (0.030 - 0.011 / 1.9 * 1.9f64.sin())).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentArm {
    /// Constant part `a` (m).
    pub a: f64,
    /// Amplitude `b` of the cosine part (m).
    pub b: f64,
    /// Angular frequency `c` of the cosine part (1/rad).
    pub c: f64,
}

impl MomentArm {
    /// A constant moment arm.
    ///
    /// ```
    /// use biomech_models::MomentArm;
    /// assert_eq!(MomentArm::constant(-0.019).value(2.0), -0.019);
    /// ```
    pub const fn constant(a: f64) -> Self {
        Self { a, b: 0.0, c: 0.0 }
    }
    /// `r(θ) = a + b cos(c θ)`.
    pub fn value(&self, theta: f64) -> f64 {
        self.a + self.b * (self.c * theta).cos()
    }
    /// `dr/dθ = −b c sin(c θ)`.
    ///
    /// ```
    /// use biomech_models::MomentArm;
    /// assert_eq!(MomentArm::constant(0.04).slope(1.0), 0.0);
    /// ```
    pub fn slope(&self, theta: f64) -> f64 {
        -self.b * self.c * (self.c * theta).sin()
    }
    /// The integral `∫₀^θ r = a θ + (b / c) sin(c θ)` (`(a + b) θ` if
    /// `c = 0`), in metres.
    pub fn excursion(&self, theta: f64) -> f64 {
        if self.c == 0.0 {
            (self.a + self.b) * theta
        } else {
            self.a * theta + self.b / self.c * (self.c * theta).sin()
        }
    }
}

/// Constants of the tension curves (Brown, Cheng & Loeb 1999 "Virtual
/// Muscle", as written in the paper):
///
/// - `T(a, l, v) = A(a, l) (FL(l) FV(l, v) + FP(l))`;
/// - `A = 1 − exp(−(a / (af Nf))^Nf)`, `Nf = nf0 + nf1 (1/l − 1)`;
/// - `FL = exp(−|(l^β − 1) / ω|^ρ)`;
/// - `FV = (vmax − v) / (vmax + (cv0 + cv1 l) v)` for `v ≤ 0` (shortening),
///   `FV = (bv − (av0 + av1 l + av2 l²) v) / (bv + v)` for `v > 0`;
/// - `FP = fp_scale · exp(fp_offset − fp_slope · l)` (inside the `A`
///   bracket, as the paper writes it).
///
/// Lengths are in units of `L0`, velocities in `L0/s`. Defaults are the
/// paper's numbers.
///
/// ```
/// use biomech_models::TensionParams;
/// let t = TensionParams::default();
/// assert!((t.fv(1.0, -1.0) - 0.514).abs() < 5e-4);
/// assert!((t.fv(1.0, 1.0) - 1.358).abs() < 5e-4);
/// assert_eq!(t.fv(0.8, 0.0), 1.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionParams {
    /// `af` of `A(a, l)`, default 0.56.
    pub af: f64,
    /// `nf0` of `Nf(l)`, default 2.11.
    pub nf0: f64,
    /// `nf1` of `Nf(l)`, default 4.16.
    pub nf1: f64,
    /// Exponent `β` of `FL`, default 1.93.
    pub fl_beta: f64,
    /// Width `ω` of `FL`, default 1.03.
    pub fl_omega: f64,
    /// Exponent `ρ` of `FL`, default 1.87.
    pub fl_rho: f64,
    /// `vmax` of the shortening `FV`, default −5.72.
    pub vmax: f64,
    /// `cv0` of the shortening `FV`, default 1.38.
    pub cv0: f64,
    /// `cv1` of the shortening `FV`, default 2.09.
    pub cv1: f64,
    /// `bv` of the lengthening `FV`, default 0.62.
    pub bv: f64,
    /// `av0` of the lengthening `FV`, default −3.12.
    pub av0: f64,
    /// `av1` of the lengthening `FV`, default 4.21.
    pub av1: f64,
    /// `av2` of the lengthening `FV`, default −2.67.
    pub av2: f64,
    /// Scale of `FP`, default −0.02.
    pub fp_scale: f64,
    /// Offset of `FP`'s exponent, default 13.8.
    pub fp_offset: f64,
    /// Slope of `FP`'s exponent, default 18.7.
    pub fp_slope: f64,
}

impl Default for TensionParams {
    fn default() -> Self {
        Self {
            af: 0.56,
            nf0: 2.11,
            nf1: 4.16,
            fl_beta: 1.93,
            fl_omega: 1.03,
            fl_rho: 1.87,
            vmax: -5.72,
            cv0: 1.38,
            cv1: 2.09,
            bv: 0.62,
            av0: -3.12,
            av1: 4.21,
            av2: -2.67,
            fp_scale: -0.02,
            fp_offset: 13.8,
            fp_slope: 18.7,
        }
    }
}

/// Value and partial derivatives of the unitless tension `T(a, l, v)`.
///
/// ```
/// use biomech_models::TensionParams;
/// let d = TensionParams::default().tension_derivatives(0.0, 1.0, 0.0)?;
/// assert_eq!((d.t, d.t_a, d.t_l, d.t_v), (0.0, 0.0, 0.0, 0.0));
/// # Ok::<(), biomech_models::BiomechError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionDerivatives {
    /// `T`.
    pub t: f64,
    /// `∂T/∂a`.
    pub t_a: f64,
    /// `∂T/∂l`.
    pub t_l: f64,
    /// `∂T/∂v`.
    pub t_v: f64,
}

impl TensionParams {
    /// Every constant by name, in the order of the fields (see [`Param`]):
    /// each a number. The bindings take, show and list the constants
    /// through this table.
    ///
    /// ```
    /// use biomech_models::TensionParams;
    /// let mut t = TensionParams::default();
    /// assert_eq!(TensionParams::FIELDS.len(), 16);
    /// let vmax = TensionParams::FIELDS.iter().find(|f| f.name() == "vmax").unwrap();
    /// assert_eq!(vmax.get(&t), vec![-5.72]);
    /// vmax.set(&mut t, &[-6.0])?;
    /// assert_eq!(t.vmax, -6.0);
    /// assert!(vmax.set(&mut t, &[1.0, 2.0]).is_err()); // one value
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub const FIELDS: [Param<TensionParams>; 16] = [
        number!(af),
        number!(nf0),
        number!(nf1),
        number!(fl_beta),
        number!(fl_omega),
        number!(fl_rho),
        number!(vmax),
        number!(cv0),
        number!(cv1),
        number!(bv),
        number!(av0),
        number!(av1),
        number!(av2),
        number!(fp_scale),
        number!(fp_offset),
        number!(fp_slope),
    ];

    /// Checks that every constant is finite and `af`, `fl_omega`, `bv` are
    /// positive and `vmax` negative.
    pub fn validate(&self) -> Result<(), BiomechError> {
        finite(
            "tension",
            &[
                self.nf0,
                self.nf1,
                self.fl_beta,
                self.fl_rho,
                self.cv0,
                self.cv1,
                self.av0,
                self.av1,
                self.av2,
                self.fp_scale,
                self.fp_offset,
                self.fp_slope,
            ],
        )?;
        positive("tension.af", self.af)?;
        positive("tension.fl_omega", self.fl_omega)?;
        positive("tension.bv", self.bv)?;
        positive("tension.fl_rho", self.fl_rho)?;
        negative("tension.vmax", self.vmax)
    }

    /// `Nf(l) = nf0 + nf1 (1/l − 1)`.
    ///
    /// ```
    /// use biomech_models::TensionParams;
    /// assert_eq!(TensionParams::default().nf(1.0), 2.11);
    /// ```
    pub fn nf(&self, l: f64) -> f64 {
        self.nf0 + self.nf1 * (1.0 / l - 1.0)
    }

    /// Force-length curve `FL(l)`.
    ///
    /// ```
    /// use biomech_models::TensionParams;
    /// assert_eq!(TensionParams::default().fl(1.0), 1.0);
    /// ```
    pub fn fl(&self, l: f64) -> f64 {
        (-((l.powf(self.fl_beta) - 1.0) / self.fl_omega)
            .abs()
            .powf(self.fl_rho))
        .exp()
    }

    /// Force-velocity curve `FV(l, v)` (continuous at `v = 0`, where it is 1;
    /// its slope jumps there).
    pub fn fv(&self, l: f64, v: f64) -> f64 {
        self.fv_derivatives(l, v).0
    }

    /// Passive curve `FP(l)`.
    ///
    /// ```
    /// use biomech_models::TensionParams;
    /// assert!(TensionParams::default().fp(1.0) < 0.0);
    /// ```
    pub fn fp(&self, l: f64) -> f64 {
        self.fp_scale * (self.fp_offset - self.fp_slope * l).exp()
    }

    /// `(FV, ∂FV/∂l, ∂FV/∂v)`; at `v = 0` the shortening branch is used.
    /// Both branches are written as selects of their parts (one division),
    /// so that a loop over muscles has no branch.
    #[inline(always)]
    fn fv_derivatives(&self, l: f64, v: f64) -> (f64, f64, f64) {
        let short = v <= 0.0;
        // shortening: (vmax − v) / (vmax + c v), c = cv0 + cv1 l
        let c = self.cv0 + self.cv1 * l;
        // lengthening: (bv − d v) / (bv + v), d = av0 + av1 l + av2 l²
        let d = self.av0 + self.av1 * l + self.av2 * l * l;
        let num = if short {
            self.vmax - v
        } else {
            self.bv - d * v
        };
        let den = if short {
            self.vmax + c * v
        } else {
            self.bv + v
        };
        let inv = 1.0 / den;
        let fv = num * inv;
        // ∂/∂l: −num cv1 v / den² resp. −(av1 + 2 av2 l) v / den
        let fv_l = if short {
            -num * self.cv1 * v * inv * inv
        } else {
            -(self.av1 + 2.0 * self.av2 * l) * v * inv
        };
        // ∂/∂v: (−den − num c) / den² resp. (−d den − num) / den²
        let fv_v = if short {
            (-den - num * c) * inv * inv
        } else {
            (-d * den - num) * inv * inv
        };
        (fv, fv_l, fv_v)
    }

    /// The unitless tension `T(a, l, v)`.
    ///
    /// ```
    /// use biomech_models::TensionParams;
    /// let t = TensionParams::default();
    /// assert!((t.tension(1.0, 1.0, 0.0)? - 0.505).abs() < 1e-3); // A(1, 1) ≈ 0.505
    /// assert!(t.tension(-1.0, 0.0, 0.0).is_err()); // l <= 0
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub fn tension(&self, a: f64, l: f64, v: f64) -> Result<f64, BiomechError> {
        Ok(self.eval(a, l, v)?.t)
    }

    /// `T` and its partial derivatives. Conventions where the formula has
    /// no derivative:
    ///
    /// - `a ≤ 0` gives `A = 0` with zero derivatives. At `a = 0` these are the
    ///   exact limits (`a^Nf` and `a^Nf ln a` → 0) whenever `Nf(l) > 1`, that
    ///   is `l < 1.36 L0` with the default constants — beyond every muscle's
    ///   operating range. (`a < 0` is outside the model: activations stay in
    ///   `[0, 1]` when the controls do.)
    /// - At `v = 0` the derivatives of the shortening branch of `FV` are
    ///   used.
    ///
    /// Errors: `l ≤ 0` ([`BiomechError::NonPositiveLength`]) and `Nf(l) ≤ 0`
    /// ([`BiomechError::ExponentOutOfRange`]), where `A` is undefined.
    pub fn tension_derivatives(
        &self,
        a: f64,
        l: f64,
        v: f64,
    ) -> Result<TensionDerivatives, BiomechError> {
        self.eval(a, l, v)
    }

    #[inline]
    pub(crate) fn eval(&self, a: f64, l: f64, v: f64) -> Result<TensionDerivatives, BiomechError> {
        TensionConsts::new(self).eval(a, l, v)
    }
}

/// [`TensionParams`] with the constants that the curves combine, computed
/// once (per model, or per call of the public [`TensionParams`] methods).
#[derive(Debug, Clone, Copy)]
pub(crate) struct TensionConsts {
    p: TensionParams,
    /// `1 / af`.
    inv_af: f64,
    /// `1 / ω`.
    inv_omega: f64,
    /// `ρ β / ω`, the constant factor of `∂FL/∂l`.
    fl_gain: f64,
}

impl TensionConsts {
    pub(crate) fn new(p: &TensionParams) -> Self {
        Self {
            p: *p,
            inv_af: 1.0 / p.af,
            inv_omega: 1.0 / p.fl_omega,
            fl_gain: p.fl_rho * p.fl_beta / p.fl_omega,
        }
    }

    /// `T` and, if `D`, its partial derivatives (else they are 0) of `L`
    /// muscles at once (lane `i` is muscle `i` in errors), with the
    /// conventions and errors of [`TensionParams::tension_derivatives`].
    /// Each step runs over all lanes, without branches, so that the
    /// compiler can run the lanes side by side.
    ///
    /// With `s = a / (af Nf)`, `p = s^Nf = exp(Nf ln s)`, `e = exp(−p)`:
    /// `A = 1 − e`, `∂A/∂a = e p Nf / a`, `∂A/∂l = e p (ln s − 1) dNf/dl`
    /// (`dNf/dl = −nf1 / l²`). With `q = (l^β − 1) / ω`, `l^β = exp(β ln l)`,
    /// `|q|^ρ = exp(ρ ln |q|)`: `FL = exp(−|q|^ρ)`,
    /// `∂FL/∂l = −FL ρ |q|^(ρ−1) sign(q) β l^(β−1) / ω`.
    /// `T = A (FL FV + FP)`: nine `exp`/`ln` per muscle.
    #[inline(always)]
    pub(crate) fn eval_all<const L: usize, const D: bool>(
        &self,
        a: &[f64; L],
        l: &[f64; L],
        v: &[f64; L],
    ) -> Result<Tensions<L>, BiomechError> {
        let p = &self.p;
        let mut inv_l = [0.0; L];
        let mut nf = [0.0; L];
        for i in 0..L {
            if l[i].is_nan() || l[i] <= 0.0 {
                return Err(BiomechError::NonPositiveLength {
                    muscle: i,
                    length: l[i],
                });
            }
            inv_l[i] = 1.0 / l[i];
            nf[i] = p.nf0 + p.nf1 * (inv_l[i] - 1.0);
            if nf[i].is_nan() || nf[i] <= 0.0 {
                return Err(BiomechError::ExponentOutOfRange {
                    muscle: i,
                    length: l[i],
                    nf: nf[i],
                });
            }
        }
        // lanes with a ≤ 0 (A = 0) compute with a = 1 and are masked below
        let on: [bool; L] = std::array::from_fn(|i| a[i] > 0.0);
        let a_on: [f64; L] = std::array::from_fn(|i| if on[i] { a[i] } else { 1.0 });
        let ln_s = fastmath::ln_all::<L>(std::array::from_fn(|i| a_on[i] * self.inv_af / nf[i]));
        let ln_l = fastmath::ln_all(*l);
        let pw = fastmath::exp_all::<L>(std::array::from_fn(|i| nf[i] * ln_s[i]));
        let lb = fastmath::exp_all::<L>(std::array::from_fn(|i| p.fl_beta * ln_l[i]));
        let fp_e = fastmath::exp_all::<L>(std::array::from_fn(|i| p.fp_offset - p.fp_slope * l[i]));
        let e = fastmath::exp_all::<L>(std::array::from_fn(|i| -pw[i]));
        // force-length: q and |q|^ρ (0 at q = 0)
        let q: [f64; L] = std::array::from_fn(|i| (lb[i] - 1.0) * self.inv_omega);
        let qa: [f64; L] = std::array::from_fn(|i| q[i].abs());
        let qa_on: [f64; L] = std::array::from_fn(|i| if qa[i] > 0.0 { qa[i] } else { 1.0 });
        let ln_qa = fastmath::ln_all(qa_on);
        let qr = fastmath::exp_all::<L>(std::array::from_fn(|i| p.fl_rho * ln_qa[i]));
        let qr: [f64; L] = std::array::from_fn(|i| if qa[i] > 0.0 { qr[i] } else { 0.0 });
        let fl = fastmath::exp_all::<L>(std::array::from_fn(|i| -qr[i]));
        let mut out = Tensions {
            t: [0.0; L],
            t_a: [0.0; L],
            t_l: [0.0; L],
            t_v: [0.0; L],
        };
        for i in 0..L {
            let act = if on[i] { 1.0 - e[i] } else { 0.0 };
            let fp = p.fp_scale * fp_e[i];
            let (fv, fv_l, fv_v) = p.fv_derivatives(l[i], v[i]);
            let g = fl[i] * fv + fp;
            out.t[i] = act * g;
            if D {
                let ep = if on[i] { e[i] * pw[i] } else { 0.0 };
                let act_a = ep * nf[i] / a_on[i];
                let act_l = ep * (ln_s[i] - 1.0) * (-p.nf1 * inv_l[i] * inv_l[i]);
                // |q|^(ρ−1) = |q|^ρ / |q|
                let qr1 = qr[i] / qa_on[i];
                let fl_l = -fl[i] * self.fl_gain * qr1 * q[i].signum() * lb[i] * inv_l[i];
                let fp_l = -p.fp_slope * fp;
                out.t_a[i] = act_a * g;
                out.t_l[i] = act_l * g + act * (fl_l * fv + fl[i] * fv_l + fp_l);
                out.t_v[i] = act * fl[i] * fv_v;
            }
        }
        Ok(out)
    }

    /// [`TensionConsts::eval_all`] of one muscle.
    pub(crate) fn eval(&self, a: f64, l: f64, v: f64) -> Result<TensionDerivatives, BiomechError> {
        let t = self.eval_all::<1, true>(&[a], &[l], &[v])?;
        Ok(TensionDerivatives {
            t: t.t[0],
            t_a: t.t_a[0],
            t_l: t.t_l[0],
            t_v: t.t_v[0],
        })
    }
}

/// `T` and its partial derivatives of several muscles, lane by lane.
pub(crate) struct Tensions<const L: usize> {
    pub(crate) t: [f64; L],
    pub(crate) t_a: [f64; L],
    pub(crate) t_l: [f64; L],
    pub(crate) t_v: [f64; L],
}

/// Muscle data of the 6-muscle arm: geometry, strength, operating ranges,
/// tension curves and activation dynamics. Defaults are the paper's values
/// where it gives them (the repository's `docs/models.md`, section 3, lists
/// each with its source).
///
/// **Assumptions** (not in the paper):
/// - the moment-arm constants `(a, b, c)` are the fit by Van Wouwe, Ting &
///   De Groote (2022, PLoS Comput Biol 18(6): e1009338) to the Todorov & Li
///   moment-arm figure — **\[assumed, best available\]**;
/// - muscle lengths map the excursion `L_i(θ) = Σ_j ∫ r_ij` linearly onto
///   the paper's operating ranges, assuming both joints span `[0, π]`
///   (`joint_min`, `joint_max`) **\[assumed\]**: `l_i = length_at_min_i +
///   k_i (L_i(θ) − L_i(joint_min))`, `k_i = (length_at_max_i −
///   length_at_min_i) / (L_i(joint_max) − L_i(joint_min))`.
///
/// ```
/// use biomech_models::MuscleParams;
/// let p = MuscleParams::default();
/// let k = p.length_scales()?;
/// assert!((k[0] + 5.2063).abs() < 1e-4);
/// # Ok::<(), biomech_models::BiomechError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MuscleParams {
    /// Moment arms `[muscle][joint]` (joint 0 shoulder, 1 elbow), in metres
    /// **\[assumed\]** (see the type docs).
    pub moment_arms: [[MomentArm; 2]; MUSCLES],
    /// Physiological cross-sectional areas (cm²), default
    /// (18, 14, 22, 12, 5, 10) (paper).
    pub pcsa: [f64; MUSCLES],
    /// Force per unit PCSA (N/cm²), default 31.8 (paper).
    pub specific_tension: f64,
    /// Normalised muscle length (L0) at `θ = joint_min`, default
    /// (1.1, 0.8, 1.2, 0.7, 1.1, 0.85) (the paper's operating ranges; which
    /// end of each range is at `θ = 0` follows from flexor/extensor).
    pub length_at_min: [f64; MUSCLES],
    /// Normalised muscle length (L0) at `θ = joint_max`, default
    /// (0.6, 1.25, 0.7, 1.1, 0.6, 1.2).
    pub length_at_max: [f64; MUSCLES],
    /// Lower end of the joint range used for the length mapping (rad),
    /// default (0, 0) **\[assumed\]**.
    pub joint_min: [f64; 2],
    /// Upper end of the joint range used for the length mapping (rad),
    /// default (π, π) **\[assumed\]**.
    pub joint_max: [f64; 2],
    /// Tension curve constants (paper).
    pub tension: TensionParams,
    /// Activation time constant `t_act` (s), default 0.050 (paper).
    pub t_act: f64,
    /// Deactivation time constant `t_deact` (s), default 0.066 (paper).
    pub t_deact: f64,
}

impl Default for MuscleParams {
    fn default() -> Self {
        let z = MomentArm::constant(0.0);
        let flex = |a, b| MomentArm { a, b, c: 1.9 };
        let pi = std::f64::consts::PI;
        Self {
            moment_arms: [
                [z, flex(0.030, -0.011)],
                [z, MomentArm::constant(-0.019)],
                [flex(0.040, -0.008), z],
                [MomentArm::constant(-0.042), z],
                [flex(0.030, -0.011), flex(0.032, -0.010)],
                [MomentArm::constant(-0.039), MomentArm::constant(-0.022)],
            ],
            pcsa: [18.0, 14.0, 22.0, 12.0, 5.0, 10.0],
            specific_tension: 31.8,
            length_at_min: [1.1, 0.8, 1.2, 0.7, 1.1, 0.85],
            length_at_max: [0.6, 1.25, 0.7, 1.1, 0.6, 1.2],
            joint_min: [0.0, 0.0],
            joint_max: [pi, pi],
            tension: TensionParams::default(),
            t_act: 0.050,
            t_deact: 0.066,
        }
    }
}

impl MuscleParams {
    /// Every parameter by name except `tension` (whose constants are
    /// [`TensionParams::FIELDS`]), in the order of the fields (see
    /// [`Param`]). `moment_arms` has shape `[6, 2, 3]`: the `(a, b, c)` of
    /// each muscle at each joint.
    ///
    /// ```
    /// use biomech_models::MuscleParams;
    /// let p = MuscleParams::default();
    /// let arms = MuscleParams::FIELDS.iter().find(|f| f.name() == "moment_arms").unwrap();
    /// assert_eq!(arms.shape(), [6, 2, 3]);
    /// assert_eq!(arms.get(&p)[3..6], [0.030, -0.011, 1.9]); // EF at the elbow
    /// ```
    pub const FIELDS: [Param<MuscleParams>; 9] = [
        Param::new(
            "moment_arms",
            &[MUSCLES, 2, 3],
            |p| {
                p.moment_arms
                    .iter()
                    .flatten()
                    .flat_map(|r| [r.a, r.b, r.c])
                    .collect()
            },
            |p, v| {
                for (r, abc) in p.moment_arms.iter_mut().flatten().zip(v.chunks_exact(3)) {
                    if let [a, b, c] = *abc {
                        *r = MomentArm { a, b, c };
                    }
                }
            },
        ),
        array!(pcsa, [MUSCLES]),
        number!(specific_tension),
        array!(length_at_min, [MUSCLES]),
        array!(length_at_max, [MUSCLES]),
        array!(joint_min, [2]),
        array!(joint_max, [2]),
        number!(t_act),
        number!(t_deact),
    ];

    /// Total excursion `L_i(θ) = Σ_j ∫₀^θj r_ij` (m) of every muscle.
    ///
    /// ```
    /// use biomech_models::MuscleParams;
    /// assert_eq!(MuscleParams::default().excursions([0.0, 0.0]), [0.0; 6]);
    /// ```
    pub fn excursions(&self, theta: [f64; 2]) -> [f64; MUSCLES] {
        let mut out = [0.0; MUSCLES];
        for (o, arms) in out.iter_mut().zip(&self.moment_arms) {
            *o = arms[0].excursion(theta[0]) + arms[1].excursion(theta[1]);
        }
        out
    }

    /// The scales `k_i` (1/m) mapping excursion to normalised length.
    /// Fails if a muscle has the same excursion at both ends of the joint
    /// range.
    pub fn length_scales(&self) -> Result<[f64; MUSCLES], BiomechError> {
        let lo = self.excursions(self.joint_min);
        let hi = self.excursions(self.joint_max);
        let mut k = [0.0; MUSCLES];
        for i in 0..MUSCLES {
            let span = hi[i] - lo[i];
            k[i] = (self.length_at_max[i] - self.length_at_min[i]) / span;
            if !k[i].is_finite() {
                return Err(BiomechError::InvalidParameter {
                    what: "muscles.moment_arms",
                    reason: format!(
                        "muscle {i} has excursion {span} m over the joint range; \
                         its length cannot be mapped onto its operating range"
                    ),
                });
            }
        }
        Ok(k)
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), BiomechError> {
        for arms in &self.moment_arms {
            for r in arms {
                finite("muscles.moment_arms", &[r.a, r.b, r.c])?;
            }
        }
        for i in 0..MUSCLES {
            non_negative("muscles.pcsa", self.pcsa[i])?;
            positive("muscles.length_at_min", self.length_at_min[i])?;
            positive("muscles.length_at_max", self.length_at_max[i])?;
        }
        finite("muscles.joint_min", &self.joint_min)?;
        finite("muscles.joint_max", &self.joint_max)?;
        if self
            .joint_min
            .iter()
            .zip(&self.joint_max)
            .any(|(lo, hi)| lo >= hi)
        {
            return Err(BiomechError::InvalidParameter {
                what: "muscles.joint_min",
                reason: format!(
                    "must be less than joint_max in each joint, got joint_min = {:?}, joint_max = {:?}",
                    self.joint_min, self.joint_max
                ),
            });
        }
        non_negative("muscles.specific_tension", self.specific_tension)?;
        positive("muscles.t_act", self.t_act)?;
        positive("muscles.t_deact", self.t_deact)?;
        self.tension.validate()?;
        self.length_scales().map(|_| ())
    }
}

/// Muscle quantities at one state of the muscle arm.
///
/// ```
/// use biomech_models::{ArmParams, MuscleArm, MuscleParams};
/// let arm = MuscleArm::new(ArmParams::default(), MuscleParams::default())?;
/// let mut x = [0.0; 10];
/// x[0] = 1.0;
/// x[1] = 1.5;
/// let s = arm.muscle_state(&x)?;
/// assert!((s.length[0] - 0.874).abs() < 1e-3);
/// assert_eq!(s.force, [0.0; 6]); // zero activation
/// # Ok::<(), biomech_models::BiomechError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MuscleState {
    /// Normalised lengths `l` (L0).
    pub length: [f64; MUSCLES],
    /// Normalised velocities `v` (L0/s; negative = shortening).
    pub velocity: [f64; MUSCLES],
    /// Activations `a`.
    pub activation: [f64; MUSCLES],
    /// Unitless tensions `T(a, l, v)`.
    pub tension: [f64; MUSCLES],
    /// Forces `F = specific_tension · PCSA · T` (N).
    pub force: [f64; MUSCLES],
    /// Moment arms `[muscle][joint]` (m).
    pub moment_arm: [[f64; 2]; MUSCLES],
    /// Joint torques `τ = M(θ) F` (N m).
    pub torque: [f64; 2],
}

/// The 2-link arm with 6 muscle actuators: state
/// `x = (θ1, θ2, θ̇1, θ̇2, a1..a6)` (10), control the neural inputs `u`
/// (6), dynamics eq. (27) with `τ = M(θ) T(a, l(θ), v(θ, θ̇))` (eq. 31) and
/// activation dynamics `ȧ = (u − a) / t(u, a)` (eq. 30),
/// `t = t_deact + u (t_act − t_deact)` if `u > a`, else `t_deact`.
///
/// Jacobians are exact and hand-derived (faster than forward-mode dual
/// numbers; see the crate README). At the switch `u = a` the deactivation
/// formula is the one evaluated (`u > a` is strict) and its derivative is
/// used; at `a = u = 0`, where every reach starts, both branches have the
/// same derivatives. See [`TensionParams::tension_derivatives`] for the
/// conventions at `a = 0` and `v = 0`. A state whose joint angles stretch a
/// muscle to `l ≤ 0` or `Nf(l) ≤ 0` is an error ([`BiomechError`]), passed
/// to the solver as a [`ilqr_core::ModelError`].
///
/// Second derivatives use the core's default (finite differences of these
/// exact Jacobians).
///
/// ```
/// use biomech_models::{ArmParams, MuscleArm, MuscleParams};
/// use ilqr_core::ContinuousDynamics;
/// let arm = MuscleArm::new(ArmParams::default(), MuscleParams::default())?;
/// let mut x = [0.0; 10];
/// x[0] = 0.2;
/// x[1] = 0.5;
/// let (mut fx, mut fu) = (vec![0.0; 100], vec![0.0; 60]);
/// arm.jacobians(&x, &[0.0; 6], &mut fx, &mut fu)?; // finite at a = 0
/// assert!(fx.iter().chain(&fu).all(|v| v.is_finite()));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Copy)]
pub struct MuscleArm {
    arm: ArmParams,
    muscles: MuscleParams,
    core: ArmCore,
    /// Length scales k_i.
    k: [f64; MUSCLES],
    /// length_at_min_i − k_i L_i(joint_min): l_i = offset_i + k_i L_i(θ).
    offset: [f64; MUSCLES],
    /// Maximal forces specific_tension · PCSA_i.
    f0: [f64; MUSCLES],
    /// f0_i k_i.
    f0k: [f64; MUSCLES],
    /// The tension curves' constants.
    tension: TensionConsts,
    /// Each moment arm's constants, `[muscle][joint]`.
    terms: [[ArmTerm; 2]; MUSCLES],
    /// The distinct `(joint, c)` with `c ≠ 0` among the moment arms: one
    /// `sin_cos(c θ_joint)` each per state. Slot 0 stands for the constant
    /// arms (`sin = 0`, `cos = 1`); slots `1..slots` are these.
    waves: [(usize, f64); 2 * MUSCLES + 1],
    /// Number of used slots of `waves` (at least 1).
    slots: usize,
}

/// A moment arm `a + b cos(c θ)` as evaluated from `(s, co) = sin_cos(c θ)`
/// (`(0, 1)` for a constant arm): `r = a + b co`, `dr/dθ = dr s`,
/// excursion `ea θ + eb s`.
#[derive(Debug, Clone, Copy)]
struct ArmTerm {
    a: f64,
    b: f64,
    /// `−b c`.
    dr: f64,
    /// `a`, or `a + b` for a constant arm.
    ea: f64,
    /// `b / c`, or 0 for a constant arm.
    eb: f64,
    /// Index into `MuscleArm::waves`.
    slot: usize,
}

/// Per-muscle intermediate values at one state.
struct Muscles {
    r: [[f64; 2]; MUSCLES],
    dr: [[f64; 2]; MUSCLES],
    t: Tensions<MUSCLES>,
    length: [f64; MUSCLES],
    velocity: [f64; MUSCLES],
    force: [f64; MUSCLES],
    torque: [f64; 2],
}

impl MuscleArm {
    /// The muscle arm from validated parameters.
    pub fn new(arm: ArmParams, muscles: MuscleParams) -> Result<Self, BiomechError> {
        arm.validate()?;
        muscles.validate()?;
        let k = muscles.length_scales()?;
        let lo = muscles.excursions(muscles.joint_min);
        let mut offset = [0.0; MUSCLES];
        let mut f0 = [0.0; MUSCLES];
        let mut f0k = [0.0; MUSCLES];
        let mut waves = [(0, 0.0); 2 * MUSCLES + 1];
        let mut slots = 1;
        let blank = ArmTerm {
            a: 0.0,
            b: 0.0,
            dr: 0.0,
            ea: 0.0,
            eb: 0.0,
            slot: 0,
        };
        let mut terms = [[blank; 2]; MUSCLES];
        for i in 0..MUSCLES {
            offset[i] = muscles.length_at_min[i] - k[i] * lo[i];
            f0[i] = muscles.specific_tension * muscles.pcsa[i];
            f0k[i] = f0[i] * k[i];
            for (j, r) in muscles.moment_arms[i].iter().enumerate() {
                terms[i][j] = if r.c == 0.0 {
                    ArmTerm {
                        a: r.a,
                        b: r.b,
                        dr: 0.0,
                        ea: r.a + r.b,
                        eb: 0.0,
                        slot: 0,
                    }
                } else {
                    let slot = match waves[1..slots].iter().position(|w| *w == (j, r.c)) {
                        Some(s) => s + 1,
                        None => {
                            waves[slots] = (j, r.c);
                            slots += 1;
                            slots - 1
                        }
                    };
                    ArmTerm {
                        a: r.a,
                        b: r.b,
                        dr: -r.b * r.c,
                        ea: r.a,
                        eb: r.b / r.c,
                        slot,
                    }
                };
            }
        }
        Ok(Self {
            arm,
            muscles,
            core: ArmCore::new(&arm),
            k,
            offset,
            f0,
            f0k,
            tension: TensionConsts::new(&muscles.tension),
            terms,
            waves,
            slots,
        })
    }

    /// The arm parameters.
    pub fn arm_params(&self) -> &ArmParams {
        &self.arm
    }
    /// The muscle parameters.
    pub fn muscle_params(&self) -> &MuscleParams {
        &self.muscles
    }
    /// The length scales `k_i` (1/m).
    pub fn length_scales(&self) -> [f64; MUSCLES] {
        self.k
    }

    /// Normalised muscle lengths `l_i(θ)` (L0).
    ///
    /// ```
    /// use biomech_models::{ArmParams, MuscleArm, MuscleParams};
    /// let arm = MuscleArm::new(ArmParams::default(), MuscleParams::default())?;
    /// let l = arm.lengths([0.0, 0.0]);
    /// assert!((l[3] - 0.7).abs() < 1e-12);
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub fn lengths(&self, theta: [f64; 2]) -> [f64; MUSCLES] {
        let e = self.muscles.excursions(theta);
        let mut l = [0.0; MUSCLES];
        for i in 0..MUSCLES {
            l[i] = self.offset[i] + self.k[i] * e[i];
        }
        l
    }

    /// The muscle quantities at `x`; the tension derivatives and `dr` only
    /// if `D` (else 0).
    #[inline(always)]
    fn muscles<const D: bool>(&self, x: &[f64]) -> Result<Muscles, BiomechError> {
        let mut r = [[0.0; 2]; MUSCLES];
        let mut dr = [[0.0; 2]; MUSCLES];
        let mut length = [0.0; MUSCLES];
        let mut velocity = [0.0; MUSCLES];
        let mut trig = [(0.0, 1.0); 2 * MUSCLES + 1];
        for (t, &(j, c)) in trig[1..self.slots].iter_mut().zip(&self.waves[1..]) {
            *t = (c * x[j]).sin_cos();
        }
        let mut act = [0.0; MUSCLES];
        for i in 0..MUSCLES {
            let mut exc = 0.0;
            let mut vel = 0.0;
            for j in 0..2 {
                let p = &self.terms[i][j];
                let (s, co) = trig[p.slot];
                let rij = p.a + p.b * co;
                r[i][j] = rij;
                if D {
                    dr[i][j] = p.dr * s;
                }
                exc += p.ea * x[j] + p.eb * s;
                vel += rij * x[2 + j];
            }
            length[i] = self.offset[i] + self.k[i] * exc;
            velocity[i] = self.k[i] * vel;
            act[i] = x[4 + i];
        }
        let t = self
            .tension
            .eval_all::<MUSCLES, D>(&act, &length, &velocity)?;
        let mut force = [0.0; MUSCLES];
        let mut torque = [0.0; 2];
        for i in 0..MUSCLES {
            force[i] = self.f0[i] * t.t[i];
            torque[0] += r[i][0] * force[i];
            torque[1] += r[i][1] * force[i];
        }
        Ok(Muscles {
            r,
            dr,
            t,
            length,
            velocity,
            force,
            torque,
        })
    }

    /// Muscle lengths, velocities, tensions, forces and torques at a state.
    pub fn muscle_state(&self, x: &[f64]) -> Result<MuscleState, BiomechError> {
        check_len("x", x, 10)?;
        let m = self.muscles::<false>(x)?;
        let mut activation = [0.0; MUSCLES];
        activation.copy_from_slice(&x[4..4 + MUSCLES]);
        Ok(MuscleState {
            length: m.length,
            velocity: m.velocity,
            activation,
            tension: m.t.t,
            force: m.force,
            moment_arm: m.r,
            torque: m.torque,
        })
    }

    /// [`MuscleArm::muscle_state`] along a flat trajectory of states (for
    /// example [`ilqr_core::Solution::states`]).
    ///
    /// ```
    /// use biomech_models::{ArmParams, MuscleArm, MuscleParams};
    /// let arm = MuscleArm::new(ArmParams::default(), MuscleParams::default())?;
    /// let traj = arm.muscle_trajectory(&[0.5; 30])?;
    /// assert_eq!(traj.len(), 3);
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub fn muscle_trajectory(&self, states: &[f64]) -> Result<Vec<MuscleState>, BiomechError> {
        if !states.len().is_multiple_of(10) {
            return Err(BiomechError::InvalidParameter {
                what: "states",
                reason: format!(
                    "must hold whole states of dimension 10, got {} values",
                    states.len()
                ),
            });
        }
        states
            .chunks_exact(10)
            .map(|x| self.muscle_state(x))
            .collect()
    }

    /// `(ȧ, ∂ȧ/∂a, ∂ȧ/∂u)` of eq. (30) for one muscle.
    #[inline]
    fn activation(&self, a: f64, u: f64) -> (f64, f64, f64) {
        activation(self.muscles.t_act, self.muscles.t_deact, a, u)
    }
}

/// `(ȧ, ∂ȧ/∂a, ∂ȧ/∂u)` of eq. (30): `ȧ = (u − a) / t(u, a)` with
/// `t = t_deact + u (t_act − t_deact)` while activating (`u > a`), else
/// `t_deact`.
#[inline]
pub(crate) fn activation(t_act: f64, t_deact: f64, a: f64, u: f64) -> (f64, f64, f64) {
    let (ta, td) = (t_act, t_deact);
    if u > a {
        let t = td + u * (ta - td);
        let adot = (u - a) / t;
        (adot, -1.0 / t, (t - (u - a) * (ta - td)) / (t * t))
    } else {
        ((u - a) / td, -1.0 / td, 1.0 / td)
    }
}

/// `(∂²ȧ/∂a∂u, ∂²ȧ/∂u²)` of eq. (30) (`∂²ȧ/∂a² = 0`): with `c = t_act −
/// t_deact`, `c / t²` and `−2c (t − (u − a) c) / t³` while activating, 0
/// while deactivating.
#[inline]
pub(crate) fn activation_second(t_act: f64, t_deact: f64, a: f64, u: f64) -> (f64, f64) {
    if u > a {
        let c = t_act - t_deact;
        let t = t_deact + u * c;
        (c / (t * t), -2.0 * c * (t - (u - a) * c) / (t * t * t))
    } else {
        (0.0, 0.0)
    }
}

/// Second derivatives of `w · F` for a muscle-driven model whose first
/// `ns` states are the skeleton's `(θ, θ̇)` (which do not depend on the
/// neural inputs) and whose other states are the activations driven one by
/// one by the controls (eq. 30): the skeleton rows by central differences
/// of the exact Jacobians along the states only
/// ([`ilqr_core::state_second_derivatives`]: 2n Jacobians instead of the
/// default's 2 (n + m)), the activation rows exactly.
pub(crate) fn muscle_second_derivatives<S: ContinuousDynamics + ?Sized>(
    sys: &S,
    ns: usize,
    (t_act, t_deact): (f64, f64),
    x: &[f64],
    u: &[f64],
    w: &[f64],
    out: Hessians<'_>,
) -> ModelResult<()> {
    let n = x.len();
    let Hessians { xx, ux, uu } = out;
    ilqr_core::state_second_derivatives(sys, x, u, &w[..ns], Hessians { xx, ux, uu })?;
    let p = u.len();
    for i in 0..p {
        let (au, uu_i) = activation_second(t_act, t_deact, x[ns + i], u[i]);
        ux[i * n + ns + i] += w[ns + i] * au;
        uu[i * p + i] += w[ns + i] * uu_i;
    }
    Ok(())
}

impl ContinuousDynamics for MuscleArm {
    fn state_dim(&self) -> usize {
        10
    }
    fn control_dim(&self) -> usize {
        MUSCLES
    }
    fn derivative(&self, x: &[f64], u: &[f64], xdot: &mut [f64]) -> ModelResult<()> {
        let m = self.muscles::<false>(x)?;
        let e = self.core.eval(x, m.torque);
        xdot[0] = x[2];
        xdot[1] = x[3];
        xdot[2] = e.acc[0];
        xdot[3] = e.acc[1];
        for i in 0..MUSCLES {
            xdot[4 + i] = self.activation(x[4 + i], u[i]).0;
        }
        Ok(())
    }

    /// The skeleton rows by differences of the exact Jacobians along the
    /// states only (their second derivatives in the neural inputs are 0),
    /// the activation rows exactly: 20 Jacobians where the default takes 32.
    fn second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        w: &[f64],
        out: Hessians<'_>,
    ) -> ModelResult<()> {
        let t = (self.muscles.t_act, self.muscles.t_deact);
        muscle_second_derivatives(self, 4, t, x, u, w, out)
    }

    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut [f64], fu: &mut [f64]) -> ModelResult<()> {
        const N: usize = 10;
        const M: usize = MUSCLES;
        let m = self.muscles::<true>(x)?;
        let e = self.core.eval(x, m.torque);
        fx.fill(0.0);
        fu.fill(0.0);
        self.core.jacobian_rows(x, &e, fx, N);
        // ∂τ/∂z for z = (θ1, θ2, θ̇1, θ̇2, a1..a6): 2 × 10
        let mut dtau = [[0.0; N]; 2];
        for i in 0..M {
            let (t_l, t_v) = (m.t.t_l[i], m.t.t_v[i]);
            let fk = self.f0k[i];
            // ∂F_i/∂θ_k and ∂F_i/∂θ̇_k
            let mut df = [0.0; 4];
            for kk in 0..2 {
                df[kk] = fk * (t_l * m.r[i][kk] + t_v * m.dr[i][kk] * x[2 + kk]);
                df[2 + kk] = fk * t_v * m.r[i][kk];
            }
            let df_a = self.f0[i] * m.t.t_a[i];
            for (j, row) in dtau.iter_mut().enumerate() {
                let rij = m.r[i][j];
                for (d, f) in row.iter_mut().zip(&df) {
                    *d += rij * f;
                }
                row[j] += m.dr[i][j] * m.force[i];
                row[4 + i] += rij * df_a;
            }
        }
        for r in 0..2 {
            let (m0, m1) = (e.minv[2 * r], e.minv[2 * r + 1]);
            let row = &mut fx[(2 + r) * N..(3 + r) * N];
            for c in 0..N {
                row[c] += m0 * dtau[0][c] + m1 * dtau[1][c];
            }
        }
        for i in 0..M {
            let (_, d_a, d_u) = self.activation(x[4 + i], u[i]);
            fx[(4 + i) * N + 4 + i] = d_a;
            fu[(4 + i) * M + i] = d_u;
        }
        Ok(())
    }
}
