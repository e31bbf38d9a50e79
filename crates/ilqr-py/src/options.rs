//! The solver [`Options`] from Python's keywords (`method`, `max_iter`,
//! `tol` and the keyword options).

use std::str::FromStr;

use ilqr_core::{Method, Options};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{count, real, CoreResultExt};

/// The solver options: `method`, then `max_iter`, `tol` (that is
/// `cost_tol`) and the keyword options, each set by name through
/// [`Options::set`] in this order.
pub(crate) fn options(
    method: &str,
    max_iter: Option<&Bound<'_, PyAny>>,
    tol: Option<&Bound<'_, PyAny>>,
    extra: Option<&Bound<'_, PyDict>>,
) -> PyResult<Options> {
    let mut o = Options {
        method: Method::from_str(method).py()?,
        ..Options::default()
    };
    if let Some(mi) = max_iter {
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
                "solve() got an unexpected keyword argument {key:?}; the solver options are {}",
                Options::names().collect::<Vec<_>>().join(", ")
            )));
        }
        o.set(&key, real(&value, &key)?).py()?;
    }
    Ok(o)
}
