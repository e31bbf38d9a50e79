//! Problem definition, part 3: control bounds, the one clamp and the one
//! active-set test every stage uses.

use crate::error::{check_len, Error};

/// Per-component control box `lower ≤ u ≤ upper`, the same at every step.
/// Either side may be infinite.
///
/// ```
/// use ilqr_core::Bounds;
/// let b = Bounds::new(vec![0.0; 6], vec![1.0; 6]).unwrap();
/// assert_eq!(b.lower(), &[0.0; 6]);
/// assert!(Bounds::new(vec![1.0], vec![0.0]).is_err());
/// assert!(Bounds::new(vec![f64::INFINITY], vec![f64::INFINITY]).is_err());
/// assert!(Bounds::new(vec![1e300], vec![f64::INFINITY]).is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// The largest finite bound: a control of magnitude above about 1.3e154
/// has a square that overflows, so a larger finite bound can only be
/// meant as "none".
const MAX_BOUND: f64 = 1e150;

impl Bounds {
    /// A box from lower and upper bounds of equal length: `lower[i] ≤
    /// upper[i]`, no NaN, `lower` never +∞ and `upper` never −∞ (no control
    /// would satisfy them), finite bounds within ±1e150; `−∞` / `+∞` mean
    /// no bound.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, Error> {
        check_len("bounds.upper", &upper, lower.len())?;
        for (what, v) in [("bounds.lower", &lower), ("bounds.upper", &upper)] {
            if let Some(index) = v.iter().position(|x| x.is_nan()) {
                return Err(Error::NonFinite {
                    what,
                    index,
                    value: f64::NAN,
                });
            }
        }
        for (what, v, empty) in [
            ("bounds.lower", &lower, f64::INFINITY),
            ("bounds.upper", &upper, f64::NEG_INFINITY),
        ] {
            if let Some(index) = v.iter().position(|&x| x == empty) {
                return Err(Error::Invalid {
                    what,
                    reason: format!(
                        "entry {index} is {empty}: no control satisfies it (use {} for no bound)",
                        -empty
                    ),
                });
            }
            if let Some(index) = v.iter().position(|x| x.is_finite() && x.abs() > MAX_BOUND) {
                return Err(Error::Invalid {
                    what,
                    reason: format!(
                        "entry {index} = {:e}: a finite bound must lie within ±{MAX_BOUND:e} \
                         (beyond that a control's square overflows; use ±inf for no bound)",
                        v[index]
                    ),
                });
            }
        }
        for (index, (&lo, &hi)) in lower.iter().zip(&upper).enumerate() {
            if lo > hi {
                return Err(Error::BoundsInverted {
                    index,
                    lower: lo,
                    upper: hi,
                });
            }
        }
        Ok(Self { lower, upper })
    }
    /// Lower bounds.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }
    /// Upper bounds.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }
    /// Clamps `u` — one control, or a flat sequence of them — into the box
    /// in place.
    ///
    /// ```
    /// use ilqr_core::Bounds;
    /// let b = Bounds::new(vec![0.0], vec![1.0]).unwrap();
    /// let mut us = [-1.0, 0.5, 2.0];
    /// b.clamp(&mut us);
    /// assert_eq!(us, [0.0, 0.5, 1.0]);
    /// ```
    pub fn clamp(&self, u: &mut [f64]) {
        clamp_controls(&self.lower, &self.upper, u);
    }
}

/// Clamps one control, or a flat sequence of them, into `[lower, upper]`
/// (the bounds of one control). A free function so that stages can clamp a
/// workspace buffer while borrowing the workspace's bounds.
pub(crate) fn clamp_controls(lower: &[f64], upper: &[f64], us: &mut [f64]) {
    for u in us.chunks_mut(lower.len()) {
        for ((v, lo), hi) in u.iter_mut().zip(lower).zip(upper) {
            *v = v.clamp(*lo, *hi);
        }
    }
}

/// The active-set test: a component at value `v` in `[lo, hi]` is
/// *blocked* when it sits on a bound and the gradient `g` pushes it outward.
/// Blocked components are held fixed by the box QP, left out of the
/// projected gradient, and dropped from CGD's direction and ODE's
/// sensitivities.
pub(crate) fn is_blocked(v: f64, lo: f64, hi: f64, g: f64) -> bool {
    (v <= lo && g > 0.0) || (v >= hi && g < 0.0)
}
