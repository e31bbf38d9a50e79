//! Typed errors of the models.

use std::borrow::Cow;

use ilqr_core::ModelError;

/// Every error this crate returns.
///
/// Model evaluation errors (a muscle stretched to a length where the tension
/// curves are undefined) reach the solver as an [`ilqr_core::ModelError`]
/// that wraps this type; recover it with [`ModelError::downcast`].
///
/// ```
/// use biomech_models::BiomechError;
/// let e = BiomechError::NonPositiveLength { muscle: 2, length: -0.1 };
/// assert!(e.to_string().contains("muscle 2"));
/// ```
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BiomechError {
    /// A parameter or setting is out of its valid range.
    #[error("{what}: {reason}")]
    InvalidParameter {
        /// The parameter.
        what: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A state vector has the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    Dimension {
        /// The argument.
        what: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// A muscle's normalised length is zero or negative (the joint angles are
    /// far outside the joint range), where the tension curves are undefined.
    #[error(
        "muscle {muscle}: normalised length l = {length} L0 is not positive \
         (joint angles far outside the joint range); the tension T(a, l, v) is undefined"
    )]
    NonPositiveLength {
        /// Muscle index (0-based, in the order EF, EE, SF, SE, BF, BE).
        muscle: usize,
        /// Its normalised length.
        length: f64,
    },
    /// A muscle is stretched so far that the activation-frequency exponent
    /// `Nf(l) = nf0 + nf1 (1/l − 1)` is not positive and `A(a, l)` is
    /// undefined for `a > 0`.
    #[error(
        "muscle {muscle}: normalised length l = {length} L0 gives Nf(l) = {nf} <= 0; \
         the activation curve A(a, l) is undefined there"
    )]
    ExponentOutOfRange {
        /// Muscle index (0-based).
        muscle: usize,
        /// Its normalised length.
        length: f64,
        /// The value of `Nf(l)`.
        nf: f64,
    },
    /// An error of the core library (building a discretizer, cost or problem).
    #[error(transparent)]
    Core(#[from] ilqr_core::Error),
}

impl From<BiomechError> for ModelError {
    /// Lengths outside the tension curves' domain become domain errors, which
    /// solvers step back from; every other error ends the solve.
    fn from(e: BiomechError) -> Self {
        match e {
            BiomechError::NonPositiveLength { .. } | BiomechError::ExponentOutOfRange { .. } => {
                ModelError::domain(e)
            }
            other => ModelError::new(other),
        }
    }
}

/// The most characters of a value, key or name that an error message quotes.
pub(crate) const QUOTE_CHARS: usize = 40;

/// `s`, cut to [`QUOTE_CHARS`] characters (`…` marks a cut).
pub(crate) fn cut(s: &str) -> Cow<'_, str> {
    match s.char_indices().nth(QUOTE_CHARS) {
        Some((end, _)) => Cow::Owned(format!("{}…", &s[..end])),
        None => Cow::Borrowed(s),
    }
}

/// `s` cut to [`QUOTE_CHARS`] characters, quoted and escaped: `"flexor"`.
pub(crate) fn quoted(s: &str) -> String {
    match s.char_indices().nth(QUOTE_CHARS) {
        Some((end, _)) => format!("{:?}…", &s[..end]),
        None => format!("{s:?}"),
    }
}

/// A number as an error message shows it: short (`1e308`, `-95.4`, `NaN`),
/// never the 309 digits that `Display` gives `1e308`.
pub(crate) fn num(v: f64) -> String {
    format!("{v:?}")
}

/// A computed number as an error message shows it: to 6 significant
/// digits (`-1.64e19`, `0.123457`).
pub(crate) fn approx(v: f64) -> String {
    match format!("{v:.5e}").parse::<f64>() {
        Ok(r) if v.is_finite() => num(r),
        _ => num(v),
    }
}

/// Checks that `v` is finite and positive.
pub(crate) fn positive(what: &'static str, v: f64) -> Result<(), BiomechError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(BiomechError::InvalidParameter {
            what,
            reason: format!("must be positive and finite, got {}", num(v)),
        })
    }
}

/// Checks that `v` is finite and negative.
pub(crate) fn negative(what: &'static str, v: f64) -> Result<(), BiomechError> {
    if v.is_finite() && v < 0.0 {
        Ok(())
    } else {
        Err(BiomechError::InvalidParameter {
            what,
            reason: format!("must be negative and finite, got {}", num(v)),
        })
    }
}

/// Checks that `v` is finite and non-negative.
pub(crate) fn non_negative(what: &'static str, v: f64) -> Result<(), BiomechError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(BiomechError::InvalidParameter {
            what,
            reason: format!("must be non-negative and finite, got {}", num(v)),
        })
    }
}

/// Checks that every entry of `v` is finite.
pub(crate) fn finite(what: &'static str, v: &[f64]) -> Result<(), BiomechError> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(BiomechError::InvalidParameter {
            what,
            reason: format!("must be finite, got {}", num(*x)),
        }),
        None => Ok(()),
    }
}

/// Checks the length of a slice.
pub(crate) fn check_len(
    what: &'static str,
    v: &[f64],
    expected: usize,
) -> Result<(), BiomechError> {
    if v.len() == expected {
        Ok(())
    } else {
        Err(BiomechError::Dimension {
            what,
            expected,
            got: v.len(),
        })
    }
}
