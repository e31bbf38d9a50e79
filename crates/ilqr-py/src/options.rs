//! Keyword arguments shared by several functions: the solver [`Options`]
//! (`method`, `max_iter`, `tol` and the keyword options), `seed` and
//! `threads`.

use std::str::FromStr;

use ilqr_core::{Method, Options};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{count, real, CoreResultExt};

/// The solver options: `base` with `method`, then `max_iter`, `tol` (that
/// is `cost_tol`) and the keyword options `extra`, each set by name through
/// [`Options::set`] in this order. `base` is the core's default for the
/// solve at hand ([`Options::default`], or an MPC's
/// `MpcOptions::default().solver`). `caller` names the Python function in
/// the message about an unknown keyword.
pub(crate) fn solver_options(
    caller: &str,
    base: Options,
    method: &str,
    max_iter: Option<&Bound<'_, PyAny>>,
    tol: Option<&Bound<'_, PyAny>>,
    extra: Option<&Bound<'_, PyDict>>,
) -> PyResult<Options> {
    let mut o = Options {
        method: Method::from_str(method).py()?,
        ..base
    };
    if let Some(mi) = max_iter.filter(|v| !v.is_none()) {
        // an integer, as before; its range is checked by the core
        let n = count(mi, "max_iter")?;
        // the options are floats: beyond 2^53 a count would be rounded (and
        // reported rounded), so say here that it is too large
        // (the core takes 0 to 2^53 - 1)
        const MAX_EXACT: usize = (1 << 53) - 1;
        if n > MAX_EXACT {
            return Err(PyValueError::new_err(format!(
                "max_iter: {n} is too large (at most 2^53 - 1 = {MAX_EXACT})"
            )));
        }
        o.set("max_iter", n as f64).py()?;
    }
    if let Some(t) = tol.filter(|t| !t.is_none()) {
        if let Some(d) = extra {
            if d.contains("cost_tol")? {
                return Err(PyTypeError::new_err(
                    "tol and cost_tol are the same option (the relative cost-change \
                     tolerance); give only one of them",
                ));
            }
        }
        o.set("cost_tol", real(t, "tol")?).py()?;
    }
    for (key, value) in extra.into_iter().flat_map(|d| d.iter()) {
        let key: String = key.extract()?;
        if !Options::names().any(|n| n == key) {
            return Err(PyTypeError::new_err(format!(
                "{caller}() got an unexpected keyword argument {key:?}; the solver options are {}",
                Options::names().collect::<Vec<_>>().join(", ")
            )));
        }
        o.set(&key, real(&value, &key)?).py()?;
    }
    Ok(o)
}

/// `seed`: None for `default`, or an integer below 2^64.
pub(crate) fn seed(seed: Option<&Bound<'_, PyAny>>, default: u64) -> PyResult<u64> {
    match seed.filter(|s| !s.is_none()) {
        None => Ok(default),
        Some(s) => u64::try_from(count(s, "seed")?)
            .map_err(|_| PyValueError::new_err("seed: must be below 2**64")),
    }
}

/// `threads`: rayon's global pool (None, one thread per core) or a pool of
/// a given number of threads (at least 1, at most [`Threads::limit`]).
#[derive(Clone, Copy)]
pub(crate) struct Threads(Option<usize>);

impl Threads {
    /// The most threads a pool may have: 4 per core, at least 256. More
    /// only cost the time to start them (5,000 took 42 s for 50 trials),
    /// so more are rejected rather than capped silently.
    pub(crate) fn limit() -> usize {
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        cores.saturating_mul(4).max(256)
    }

    pub(crate) fn parse(threads: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        match threads.filter(|t| !t.is_none()) {
            None => Ok(Self(None)),
            Some(t) => match count(t, "threads")? {
                0 => Err(PyValueError::new_err(
                    "threads: must be at least 1 (or None for one per core), got 0",
                )),
                k if k > Self::limit() => Err(PyValueError::new_err(format!(
                    "threads: must be at most {} (4 per core, at least 256; None for one per \
                     core), got {k}",
                    Self::limit()
                ))),
                k => Ok(Self(Some(k))),
            },
        }
    }

    /// Runs `f` on the pool.
    pub(crate) fn install<T: Send>(
        self,
        f: impl FnOnce() -> Result<T, ilqr_core::Error> + Send,
    ) -> Result<T, ilqr_core::Error> {
        match self.0 {
            None => f(),
            Some(k) => rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .map_err(|e| ilqr_core::Error::Invalid {
                    what: "threads",
                    reason: format!("could not start {k} threads: {e}"),
                })?
                .install(f),
        }
    }
}
