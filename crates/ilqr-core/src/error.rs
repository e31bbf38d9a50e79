//! Typed errors of the library.

use std::fmt;

/// An error raised by user code: a [`Dynamics`](crate::Dynamics), a
/// [`ContinuousDynamics`](crate::ContinuousDynamics) or a [`Cost`](crate::Cost)
/// implementation that could not evaluate itself.
///
/// It carries the original error unchanged so that a caller (for example a
/// Python binding) can recover it with [`ModelError::downcast`].
///
/// ```
/// use ilqr_core::ModelError;
/// let e = ModelError::msg("link length must be positive");
/// assert_eq!(e.to_string(), "link length must be positive");
/// ```
pub struct ModelError(Box<dyn std::error::Error + Send + Sync + 'static>);

impl ModelError {
    /// Wraps any error.
    pub fn new(err: impl Into<Box<dyn std::error::Error + Send + Sync + 'static>>) -> Self {
        Self(err.into())
    }

    /// An error made of a message.
    pub fn msg(message: impl fmt::Display) -> Self {
        Self(message.to_string().into())
    }

    /// Recovers the wrapped error if it has type `E`, or gives `self` back.
    pub fn downcast<E: std::error::Error + Send + Sync + 'static>(self) -> Result<E, Self> {
        self.0.downcast::<E>().map(|b| *b).map_err(Self)
    }

    /// The wrapped error.
    pub fn inner(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        &*self.0
    }
}

impl fmt::Debug for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.0, f)
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

impl std::error::Error for ModelError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// Result of a user model evaluation.
pub type ModelResult<T> = Result<T, ModelError>;

/// Every error the library returns.
///
/// Input errors name the argument (`what`) and say what was wrong with it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An argument has the wrong length or shape.
    #[error("{what}: expected length {expected}, got {got}")]
    Dimension {
        /// The argument.
        what: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// An argument holds NaN or an infinite value.
    #[error("{what}: entry {index} is not finite ({value})")]
    NonFinite {
        /// The argument.
        what: &'static str,
        /// Flat index of the first offending entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A lower bound exceeds its upper bound.
    #[error("bounds: lower[{index}] = {lower} is greater than upper[{index}] = {upper}")]
    BoundsInverted {
        /// Control component.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// The horizon is zero.
    #[error("horizon: must be at least 1 step, got 0")]
    ZeroHorizon,
    /// A weight matrix lacks the definiteness it needs.
    #[error("{what}: {reason}")]
    Definiteness {
        /// The matrix.
        what: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// Any other invalid argument or option.
    #[error("{what}: {reason}")]
    Invalid {
        /// The argument or option.
        what: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// User code (dynamics or cost) returned an error; it is passed on unchanged.
    #[error("model evaluation failed: {0}")]
    Model(#[source] ModelError),
}

impl From<ModelError> for Error {
    fn from(e: ModelError) -> Self {
        Error::Model(e)
    }
}

/// Checks that `v` has length `expected`.
pub(crate) fn check_len(what: &'static str, v: &[f64], expected: usize) -> Result<(), Error> {
    if v.len() != expected {
        return Err(Error::Dimension {
            what,
            expected,
            got: v.len(),
        });
    }
    Ok(())
}

/// Checks that every entry of `v` is finite.
pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<(), Error> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Error::NonFinite {
            what,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}
