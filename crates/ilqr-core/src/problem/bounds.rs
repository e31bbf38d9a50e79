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

/// [`clamp_controls`], and a control within rounding (4 ulps) of a bound
/// put on it: the forward pass's `ū + α k` for a component the box QP
/// stopped at the bound (`k = bound − ū`) rounds to either side of the
/// bound, and is meant to be on it.
pub(crate) fn clamp_controls_onto(lower: &[f64], upper: &[f64], us: &mut [f64]) {
    const ROUNDING: f64 = 4.0 * f64::EPSILON;
    for u in us.chunks_mut(lower.len()) {
        for ((v, &lo), &hi) in u.iter_mut().zip(lower).zip(upper) {
            // an infinite bound is never within rounding
            *v = if *v <= lo || (lo.is_finite() && *v - lo <= ROUNDING * lo.abs()) {
                lo
            } else if *v >= hi || (hi.is_finite() && hi - *v <= ROUNDING * hi.abs()) {
                hi
            } else {
                *v
            };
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamp_onto_puts_rounded_values_on_finite_bounds_only() {
        let (lo, hi) = ([-4.0, f64::NEG_INFINITY], [4.0, f64::INFINITY]);
        let below = -3.999_999_999_999_999_6; // one rounding off −4
        let mut u = [below, -1e300, 5.0, 1e300, 3.9, 0.0];
        clamp_controls_onto(&lo, &hi, &mut u);
        assert_eq!(u, [-4.0, -1e300, 4.0, 1e300, 3.9, 0.0]);
        let mut far = [-3.99, f64::NAN];
        clamp_controls_onto(&lo, &hi, &mut far);
        assert_eq!(far[0], -3.99);
        assert!(far[1].is_nan());
    }
}
