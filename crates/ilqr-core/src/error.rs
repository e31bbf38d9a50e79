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
///
/// A *domain* error ([`ModelError::domain`]) says that the model is not
/// defined at the point asked for (a muscle length ≤ 0, say). Solvers treat
/// it like a non-finite result — the trial step is rejected and a smaller
/// one tried — instead of ending the solve; any other error ends the solve
/// and reaches the caller unchanged.
pub struct ModelError {
    inner: Box<dyn std::error::Error + Send + Sync + 'static>,
    domain: bool,
}

impl ModelError {
    /// Wraps any error; the solve that meets it ends with it.
    pub fn new(err: impl Into<Box<dyn std::error::Error + Send + Sync + 'static>>) -> Self {
        Self {
            inner: err.into(),
            domain: false,
        }
    }

    /// Wraps an error saying the model is undefined at this point, which a
    /// solver may step back from (see the type's docs).
    ///
    /// ```
    /// use ilqr_core::ModelError;
    /// assert!(ModelError::domain("muscle length must be positive").is_domain());
    /// assert!(!ModelError::msg("bad").is_domain());
    /// ```
    pub fn domain(err: impl Into<Box<dyn std::error::Error + Send + Sync + 'static>>) -> Self {
        Self {
            inner: err.into(),
            domain: true,
        }
    }

    /// An error made of a message.
    pub fn msg(message: impl fmt::Display) -> Self {
        Self::new(message.to_string())
    }

    /// Whether this is a domain error.
    pub fn is_domain(&self) -> bool {
        self.domain
    }

    /// Recovers the wrapped error if it has type `E`, or gives `self` back.
    pub fn downcast<E: std::error::Error + Send + Sync + 'static>(self) -> Result<E, Self> {
        let domain = self.domain;
        self.inner
            .downcast::<E>()
            .map(|b| *b)
            .map_err(|inner| Self { inner, domain })
    }

    /// The wrapped error.
    pub fn inner(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        &*self.inner
    }
}

/// Maps a domain error to `None` (the point is outside the model's domain)
/// and passes every other result through.
pub(crate) fn outside_domain<T>(r: ModelResult<T>) -> ModelResult<Option<T>> {
    match r {
        Ok(v) => Ok(Some(v)),
        Err(e) if e.is_domain() => Ok(None),
        Err(e) => Err(e),
    }
}

impl fmt::Debug for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.inner, f)
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.inner, f)
    }
}

impl std::error::Error for ModelError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.inner.source()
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
    /// Sensitivities ([`crate::sensitivity`]) asked of a solution whose
    /// status is not converged: its trajectory is not a minimum, so the
    /// implicit function theorem says nothing about it.
    #[error("sensitivities need a converged solution, but its status is {status:?} ({message})")]
    NotConverged {
        /// The solution's status, by its name (`Status::name`; parse it
        /// back with `str::parse`).
        status: &'static str,
        /// Its message (`Status::message`).
        message: &'static str,
    },
    /// Sensitivities asked of a solution that is not a strict local
    /// minimum: the Hessian `Q_uu` of the exact second-order expansion (the
    /// cost's Hessians plus the costates times the dynamics' second
    /// derivatives) in the free controls is not positive definite at a knot.
    #[error(
        "sensitivities need a strict local minimum, but Q_uu of the second-order expansion at \
         knot {knot} is not positive definite in the free controls"
    )]
    NotMinimum {
        /// The knot.
        knot: usize,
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

/// `"a", "b", "c"`: the names a parser accepts, for its error message.
pub(crate) fn quoted_list<'a>(names: impl Iterator<Item = &'a str>) -> String {
    names
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}
