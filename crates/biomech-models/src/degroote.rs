//! The smooth Hill-type muscle curves of De Groote, Kinney, Rao & Fregly
//! (2016), *Evaluation of Direct Collocation Optimal Control Problem
//! Formulations for Solving the Muscle Redundancy Problem*, Annals of
//! Biomedical Engineering 44(10), supplementary material — the curves that
//! current gradient-based biomechanics uses (OpenSim Moco's
//! `DeGrooteFregly2016Muscle`, OpenCap, the `3dpredictsim` simulations).
//!
//! In normalized units — fiber length `l̃ = l / l_opt`, fiber velocity
//! `ṽ = v / v_max ∈ [−1, 1]` (**shortening is `ṽ < 0`**), tendon length
//! `l̃_T = l_T / l_slack` — with `asinh(x) = ln(x + √(x² + 1))`:
//!
//! - active force–length `f_L(l̃) = Σᵢ b1i exp(−½ (l̃ − b2i)² / (b3i + b4i l̃)²)`,
//!   `i = 1, 2, 3`;
//! - passive force–length `f_PE(l̃) = (exp(kPE (l̃ − 1) / e0) − 1) / (exp(kPE) − 1)`;
//! - force–velocity `f_V(ṽ) = d1 asinh(d2 ṽ + d3) + d4`, with inverse
//!   `ṽ = (sinh((f_V − d4) / d1) − d3) / d2`;
//! - tendon force–length `f_T(l̃_T) = c1 exp(kT (l̃_T − c2)) − c3`, with
//!   inverse `l̃_T = c2 + ln((f_T + c3) / c1) / kT`.
//!
//! Every curve comes with its exact first and second derivatives.
//!
//! # Sources of the constants
//!
//! The defaults ([`DeGrooteCurves::default`]) are the rounded constants
//! printed in the paper's supplement, as they are used by the code of the
//! authors' group and by others who cite the paper, checked against:
//!
//! - `opensim-org/opensim-core`, `OpenSim/Actuators/DeGrooteFregly2016Muscle.h`
//!   (its comments quote the supplement's values where it departs from them,
//!   see [`DeGrooteCurves::opensim`]);
//! - `antoinefalisse/3dpredictsim`, `MuscleModel/FiberVelocity_TendonForce_tendon.m`
//!   (tendon curve `c1 = 0.2`, `c2 = 0.995`, `c3 = 0.25` through its inverse
//!   `ln(5 (f_T + 0.25)) / kT + 0.995`);
//! - `MaartenAfschrift/MetabolicEnergy_Simulation`,
//!   `MetabolicEnergy/Holt2014/get_force_length_velocity_holt.m` (the form of
//!   the Gaussian-like terms, the third term `b13 = 0.1`, `b23 = 1`,
//!   `b33 = ½ √½`, `b43 = 0`, `e0 = 0.6`, `kPE = 4`, and the force–velocity
//!   form);
//! - the rounded `b1i`, `b2i`, `b3i`, `b4i` and `d1 … d4` as printed here
//!   recur unchanged in several further public implementations that cite the
//!   supplement, and OpenSim's unrounded values round to them (except `d1`,
//!   `d4`, which OpenSim refits).
//!
//! Two misprints of the supplement, both noted in OpenSim's source, are
//! corrected here: the denominator of the Gaussian-like terms is squared
//! (`(b3i + b4i l̃)²`; several public implementations copy the unsquared
//! misprint), and the inverse force–velocity curve subtracts `d3` before
//! dividing by `d2`.
//!
//! ```
//! use biomech_models::DeGrooteCurves;
//! let c = DeGrooteCurves::default();
//! c.validate()?;
//! assert!((c.active_force_length(1.0) - 1.0).abs() < 2e-3); // peak ≈ 1 at l_opt
//! assert_eq!(c.passive_force_length(1.0), 0.0);
//! assert!((c.force_velocity(0.0) - 1.0).abs() < 3e-3); // isometric
//! assert!(c.force_velocity(-1.0).abs() < 2e-2); // shortening at v_max
//! # Ok::<(), biomech_models::BiomechError>(())
//! ```

use crate::error::{positive, BiomechError};
use crate::params::{number, Param};

/// The constants of the De Groote et al. (2016) curves (see the [module
/// docs](self) for the formulas and sources). Defaults are the values printed
/// in the paper's supplement; [`DeGrooteCurves::opensim`] gives OpenSim Moco's
/// refitted ones.
///
/// ```
/// use biomech_models::DeGrooteCurves;
/// let c = DeGrooteCurves::default();
/// assert_eq!((c.b11, c.k_pe, c.d2, c.k_t), (0.815, 4.0, -8.149, 35.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeGrooteCurves {
    /// Height `b11` of the first Gaussian-like term of `f_L`, default 0.815.
    pub b11: f64,
    /// Centre `b21` of the first term of `f_L`, default 1.055.
    pub b21: f64,
    /// Constant width `b31` of the first term of `f_L`, default 0.162.
    pub b31: f64,
    /// Length-proportional width `b41` of the first term of `f_L`, default 0.063.
    pub b41: f64,
    /// Height `b12` of the second term of `f_L`, default 0.433.
    pub b12: f64,
    /// Centre `b22` of the second term of `f_L`, default 0.717.
    pub b22: f64,
    /// Constant width `b32` of the second term of `f_L`, default −0.030.
    pub b32: f64,
    /// Length-proportional width `b42` of the second term of `f_L`, default 0.200.
    pub b42: f64,
    /// Height `b13` of the third term of `f_L`, default 0.100.
    pub b13: f64,
    /// Centre `b23` of the third term of `f_L`, default 1.000.
    pub b23: f64,
    /// Constant width `b33` of the third term of `f_L`, default 0.354
    /// (`½ √½` rounded).
    pub b33: f64,
    /// Length-proportional width `b43` of the third term of `f_L`, default 0.0.
    pub b43: f64,
    /// Exponential shape factor `kPE` of `f_PE`, default 4.0.
    pub k_pe: f64,
    /// Passive fiber strain `e0` at which `f_PE = 1`, default 0.6.
    pub e0: f64,
    /// Scale `d1` of `f_V`, default −0.318.
    pub d1: f64,
    /// Velocity gain `d2` of `f_V`, default −8.149.
    pub d2: f64,
    /// Offset `d3` of the argument of `f_V`, default −0.374.
    pub d3: f64,
    /// Offset `d4` of `f_V`, default 0.886.
    pub d4: f64,
    /// Scale `c1` of `f_T`, default 0.200.
    pub c1: f64,
    /// Length offset `c2` of `f_T`, default 0.995.
    pub c2: f64,
    /// Force offset `c3` of `f_T` (`f_T → −c3` as `l̃_T → −∞`), default 0.250.
    pub c3: f64,
    /// Tendon stiffness `kT` of `f_T`, default 35.
    pub k_t: f64,
}

// d1 = −0.318 is the published constant, not an approximation of −1/π.
#[allow(clippy::approx_constant)]
impl Default for DeGrooteCurves {
    fn default() -> Self {
        Self {
            b11: 0.815,
            b21: 1.055,
            b31: 0.162,
            b41: 0.063,
            b12: 0.433,
            b22: 0.717,
            b32: -0.030,
            b42: 0.200,
            b13: 0.100,
            b23: 1.000,
            b33: 0.354,
            b43: 0.0,
            k_pe: 4.0,
            e0: 0.6,
            d1: -0.318,
            d2: -8.149,
            d3: -0.374,
            d4: 0.886,
            c1: 0.200,
            c2: 0.995,
            c3: 0.250,
            k_t: 35.0,
        }
    }
}

/// `(g, g', g'')` of one Gaussian-like term `g(l) = b1 exp(−½ u²)`,
/// `u = (l − b2) / w`, `w = b3 + b4 l`: with `k = b3 + b2 b4`,
/// `u' = k / w²`, `u'' = −2 b4 k / w³`, `g' = −g u u'`,
/// `g'' = g ((u u')² − u'² − u u'')`.
#[inline]
fn gaussian_like(l: f64, b1: f64, b2: f64, b3: f64, b4: f64) -> (f64, f64, f64) {
    let inv_w = 1.0 / (b3 + b4 * l);
    let u = (l - b2) * inv_w;
    let du = (b3 + b2 * b4) * inv_w * inv_w;
    let ddu = -2.0 * b4 * du * inv_w;
    let g = b1 * (-0.5 * u * u).exp();
    let uu = u * du;
    (g, -g * uu, g * (uu * uu - du * du - u * ddu))
}

/// Checks that `v` is finite.
fn finite(what: &'static str, v: f64) -> Result<(), BiomechError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(BiomechError::InvalidParameter {
            what,
            reason: format!("must be finite, got {v}"),
        })
    }
}

/// Checks that `v` is finite and not zero.
fn non_zero(what: &'static str, v: f64) -> Result<(), BiomechError> {
    if v.is_finite() && v != 0.0 {
        Ok(())
    } else {
        Err(BiomechError::InvalidParameter {
            what,
            reason: format!("must be non-zero and finite, got {v}"),
        })
    }
}

impl DeGrooteCurves {
    /// The constants of OpenSim Moco's `DeGrooteFregly2016Muscle`
    /// (`opensim-org/opensim-core`, `OpenSim/Actuators/DeGrooteFregly2016Muscle.h`),
    /// which departs from the supplement's printed values so that the curves
    /// pass through their landmarks:
    ///
    /// - `b11 … b43` unrounded, from the authors' code at
    ///   <https://simtk.org/projects/optcntrlmuscle> (`b11` adjusted so that
    ///   `f_L(1) = 1`; `b33 = ½ √½`);
    /// - `d1 = −0.3211346127989808`, `d4 = 0.8825327733249912` (solved so that
    ///   `f_V(−1) = 0` and `f_V(0) = 1`);
    /// - `c2 = 1`, `c3 = 0.2` (so that `f_T(1) = 0`), and
    ///   `kT = ln((1 + c3) / c1) / 0.049 ≈ 36.57` from OpenSim's default
    ///   tendon strain 0.049 at `f_T = 1`.
    ///
    /// The passive curve keeps the paper's form (`kPE = 4`, `e0 = 0.6`):
    /// OpenSim further shifts it to be zero at `l̃ = 0.2` instead of `l̃ = 1`,
    /// which this form does not model.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::opensim();
    /// assert!((c.active_force_length(1.0) - 1.0).abs() < 1e-9);
    /// assert!(c.force_velocity(-1.0).abs() < 1e-15);
    /// assert!((c.force_velocity(0.0) - 1.0).abs() < 1e-15);
    /// assert_eq!(c.tendon_force_length(1.0), 0.0);
    /// ```
    pub fn opensim() -> Self {
        let (c1, c2, c3) = (0.200, 1.0, 0.200);
        Self {
            b11: 0.8150671134243542,
            b21: 1.055033428970575,
            b31: 0.162384573599574,
            b41: 0.063303448465465,
            b12: 0.433004984392647,
            b22: 0.716775413397760,
            b32: -0.029947116970696,
            b42: 0.200356847296188,
            b13: 0.1,
            b23: 1.0,
            b33: 0.5 * 0.5f64.sqrt(),
            b43: 0.0,
            k_pe: 4.0,
            e0: 0.6,
            d1: -0.3211346127989808,
            d2: -8.149,
            d3: -0.374,
            d4: 0.8825327733249912,
            c1,
            c2,
            c3,
            k_t: ((1.0 + c3) / c1).ln() / (1.049 - c2),
        }
    }

    /// Every constant by name, in the order of the fields (see [`Param`]):
    /// each a number.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let mut c = DeGrooteCurves::default();
    /// assert_eq!(DeGrooteCurves::FIELDS.len(), 22);
    /// let kt = DeGrooteCurves::FIELDS.iter().find(|f| f.name() == "k_t").unwrap();
    /// assert_eq!(kt.get(&c), vec![35.0]);
    /// kt.set(&mut c, &[20.0])?;
    /// assert_eq!(c.k_t, 20.0);
    /// # Ok::<(), biomech_models::BiomechError>(())
    /// ```
    pub const FIELDS: [Param<DeGrooteCurves>; 22] = [
        number!(b11),
        number!(b21),
        number!(b31),
        number!(b41),
        number!(b12),
        number!(b22),
        number!(b32),
        number!(b42),
        number!(b13),
        number!(b23),
        number!(b33),
        number!(b43),
        number!(k_pe),
        number!(e0),
        number!(d1),
        number!(d2),
        number!(d3),
        number!(d4),
        number!(c1),
        number!(c2),
        number!(c3),
        number!(k_t),
    ];

    /// Checks that every constant is finite (an error names the first that is
    /// not, as `degroote.<field>`), that `e0`, `c1` and `kT` are positive
    /// (the passive curve is defined, the tendon curve increasing with a
    /// defined inverse) and that `kPE`, `d1` and `d2` are not zero (the
    /// passive curve and the force–velocity inverse are defined).
    ///
    /// ```
    /// use biomech_models::{BiomechError, DeGrooteCurves};
    /// let c = DeGrooteCurves { d3: f64::NAN, ..DeGrooteCurves::default() };
    /// match c.validate() {
    ///     Err(BiomechError::InvalidParameter { what, .. }) => assert_eq!(what, "degroote.d3"),
    ///     other => panic!("{other:?}"),
    /// }
    /// ```
    pub fn validate(&self) -> Result<(), BiomechError> {
        macro_rules! each_finite {
            ($($field:ident),*) => {
                $(finite(concat!("degroote.", stringify!($field)), self.$field)?;)*
            };
        }
        each_finite!(
            b11, b21, b31, b41, b12, b22, b32, b42, b13, b23, b33, b43, k_pe, e0, d1, d2, d3, d4,
            c1, c2, c3, k_t
        );
        positive("degroote.e0", self.e0)?;
        positive("degroote.c1", self.c1)?;
        positive("degroote.k_t", self.k_t)?;
        non_zero("degroote.k_pe", self.k_pe)?;
        non_zero("degroote.d1", self.d1)?;
        non_zero("degroote.d2", self.d2)
    }

    /// `(f_L, f_L', f_L'')` at normalized fiber length `l`.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let (f, df, ddf) = DeGrooteCurves::opensim().active_force_length_derivatives(1.0);
    /// assert!((f - 1.0).abs() < 1e-9 && df > 0.0 && ddf < 0.0); // the peak is just past l = 1
    /// ```
    pub fn active_force_length_derivatives(&self, l: f64) -> (f64, f64, f64) {
        let t1 = gaussian_like(l, self.b11, self.b21, self.b31, self.b41);
        let t2 = gaussian_like(l, self.b12, self.b22, self.b32, self.b42);
        let t3 = gaussian_like(l, self.b13, self.b23, self.b33, self.b43);
        (t1.0 + t2.0 + t3.0, t1.1 + t2.1 + t3.1, t1.2 + t2.2 + t3.2)
    }

    /// Active force–length curve `f_L(l)` at normalized fiber length `l`.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// assert!(c.active_force_length(0.5) < c.active_force_length(1.0));
    /// assert!(c.active_force_length(1.5) < c.active_force_length(1.0));
    /// ```
    pub fn active_force_length(&self, l: f64) -> f64 {
        self.active_force_length_derivatives(l).0
    }

    /// `df_L/dl` at normalized fiber length `l`.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// assert!(c.active_force_length_derivative(0.8) > 0.0);
    /// assert!(c.active_force_length_derivative(1.2) < 0.0);
    /// ```
    pub fn active_force_length_derivative(&self, l: f64) -> f64 {
        self.active_force_length_derivatives(l).1
    }

    /// `(f_PE, f_PE', f_PE'')` at normalized fiber length `l`.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// let (f, df, ddf) = c.passive_force_length_derivatives(1.0);
    /// assert_eq!(f, 0.0);
    /// assert!(df > 0.0 && ddf > 0.0);
    /// ```
    pub fn passive_force_length_derivatives(&self, l: f64) -> (f64, f64, f64) {
        let s = self.k_pe / self.e0;
        let inv_den = 1.0 / self.k_pe.exp_m1();
        let x = s * (l - 1.0);
        let e = x.exp() * inv_den;
        (x.exp_m1() * inv_den, s * e, s * s * e)
    }

    /// Passive force–length curve `f_PE(l)`: 0 at `l = 1`, 1 at `l = 1 + e0`
    /// (negative below `l = 1`, as published).
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// assert!((c.passive_force_length(1.6) - 1.0).abs() < 1e-14);
    /// assert!(c.passive_force_length(0.9) < 0.0);
    /// ```
    pub fn passive_force_length(&self, l: f64) -> f64 {
        self.passive_force_length_derivatives(l).0
    }

    /// `df_PE/dl` at normalized fiber length `l`.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// // kPE / (e0 (exp(kPE) − 1)) at l = 1
    /// let expected = 4.0 / (0.6 * (4.0f64.exp() - 1.0));
    /// assert!((c.passive_force_length_derivative(1.0) - expected).abs() < 1e-15);
    /// ```
    pub fn passive_force_length_derivative(&self, l: f64) -> f64 {
        self.passive_force_length_derivatives(l).1
    }

    /// `(f_V, f_V', f_V'')` at normalized fiber velocity `v`; with
    /// `x = d2 v + d3`: `f_V' = d1 d2 / √(x² + 1)`,
    /// `f_V'' = −d1 d2² x / (x² + 1)^{3/2}`.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let (f, df, _) = DeGrooteCurves::default().force_velocity_derivatives(0.0);
    /// assert!((f - 1.0).abs() < 3e-3 && df > 0.0);
    /// ```
    pub fn force_velocity_derivatives(&self, v: f64) -> (f64, f64, f64) {
        let x = self.d2 * v + self.d3;
        let r = 1.0 / (x * x + 1.0).sqrt();
        let df = self.d1 * self.d2 * r;
        (self.d1 * x.asinh() + self.d4, df, -df * self.d2 * x * r * r)
    }

    /// Force–velocity curve `f_V(v)` at normalized fiber velocity
    /// `v = v_fiber / v_max`, **negative when shortening**: `f_V(0) ≈ 1`
    /// (isometric), `f_V(−1) ≈ 0` (shortening at maximal velocity),
    /// `f_V(1) ≈ 1.79` (lengthening). Increasing in `v` (`d1 d2 > 0`).
    /// `asinh` stands for `ln(x + √(x² + 1))`, which it equals without the
    /// cancellation for `x ≪ 0`.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// assert!(c.force_velocity(-0.5) < c.force_velocity(0.0));
    /// assert!((c.force_velocity(1.0) - 1.788).abs() < 1e-3);
    /// ```
    pub fn force_velocity(&self, v: f64) -> f64 {
        self.force_velocity_derivatives(v).0
    }

    /// `df_V/dv` at normalized fiber velocity `v`.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// assert!(c.force_velocity_derivative(-1.0) > 0.0);
    /// ```
    pub fn force_velocity_derivative(&self, v: f64) -> f64 {
        self.force_velocity_derivatives(v).1
    }

    /// The inverse of [`DeGrooteCurves::force_velocity`]: the normalized
    /// fiber velocity `v = (sinh((f − d4) / d1) − d3) / d2` at which
    /// `f_V(v) = f` (defined for every `f`).
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// let v = c.force_velocity_inverse(0.5);
    /// assert!((c.force_velocity(v) - 0.5).abs() < 1e-14 && v < 0.0);
    /// ```
    pub fn force_velocity_inverse(&self, f: f64) -> f64 {
        (((f - self.d4) / self.d1).sinh() - self.d3) / self.d2
    }

    /// `(f_T, f_T', f_T'')` at normalized tendon length `l_t`.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let (f, df, ddf) = DeGrooteCurves::default().tendon_force_length_derivatives(0.995);
    /// assert!((f + 0.05).abs() < 1e-15);
    /// assert!((df - 7.0).abs() < 1e-14 && (ddf - 245.0).abs() < 1e-12);
    /// ```
    pub fn tendon_force_length_derivatives(&self, l_t: f64) -> (f64, f64, f64) {
        let e = self.c1 * (self.k_t * (l_t - self.c2)).exp();
        (e - self.c3, self.k_t * e, self.k_t * self.k_t * e)
    }

    /// Tendon force–length curve `f_T(l_t)` at normalized tendon length
    /// `l_t = l_T / l_slack`. With the published constants it is slightly
    /// negative at `l_t = 1` (`0.2 e^{0.175} − 0.25 ≈ −0.0118`).
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// assert!((c.tendon_force_length(1.0) + 0.0118).abs() < 1e-4);
    /// ```
    pub fn tendon_force_length(&self, l_t: f64) -> f64 {
        self.tendon_force_length_derivatives(l_t).0
    }

    /// `df_T/dl_t` at normalized tendon length `l_t`.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// assert!(c.tendon_force_length_derivative(1.05) > c.tendon_force_length_derivative(1.0));
    /// ```
    pub fn tendon_force_length_derivative(&self, l_t: f64) -> f64 {
        self.tendon_force_length_derivatives(l_t).1
    }

    /// The inverse of [`DeGrooteCurves::tendon_force_length`]: the normalized
    /// tendon length `l_t = c2 + ln((f + c3) / c1) / kT` at which
    /// `f_T(l_t) = f`; NaN for `f < −c3` and `−∞` at `f = −c3`, below the
    /// curve's range.
    ///
    /// ```
    /// use biomech_models::DeGrooteCurves;
    /// let c = DeGrooteCurves::default();
    /// let l_t = c.tendon_force_length_inverse(1.0);
    /// assert!((c.tendon_force_length(l_t) - 1.0).abs() < 1e-14);
    /// assert!((l_t - 1.0).abs() < 0.05); // about 4.7 % strain at one force
    /// ```
    pub fn tendon_force_length_inverse(&self, f: f64) -> f64 {
        self.c2 + ((f + self.c3) / self.c1).ln() / self.k_t
    }
}
