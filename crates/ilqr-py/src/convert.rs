//! numpy ⇄ Rust conversion and error mapping.

use ilqr_core::Error;
use numpy::{AllowTypeChange, PyArrayLikeDyn};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::type_name;

/// A dense array read in logical (row-major) order.
pub(crate) struct Dense {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

/// `(2, 3)`, `(2,)`, `()`.
pub(crate) fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [a] => format!("({a},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Converts anything numpy turns into float64, in any layout.
pub(crate) fn dense(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Dense> {
    if obj.is_none() {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected an array of real numbers, got None"
        )));
    }
    let arr: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj.extract().map_err(|e: PyErr| {
        PyTypeError::new_err(format!(
            "{what}: expected an array of real numbers, got {}: {e}",
            type_name(obj)
        ))
    })?;
    let view = arr.as_array();
    Ok(Dense {
        shape: view.shape().to_vec(),
        data: view.iter().copied().collect(),
    })
}

/// A 1-D array of length `len` (any length if `None`).
pub(crate) fn vector(obj: &Bound<'_, PyAny>, what: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    let d = dense(obj, what)?;
    match (d.shape.as_slice(), len) {
        ([l], Some(want)) if *l == want => Ok(d.data),
        ([_], None) => Ok(d.data),
        (s, Some(want)) => Err(PyValueError::new_err(format!(
            "{what}: expected shape ({want},), got shape {}",
            fmt_shape(s)
        ))),
        (s, None) => Err(PyValueError::new_err(format!(
            "{what}: expected a 1-D array, got shape {}",
            fmt_shape(s)
        ))),
    }
}

/// A 1-D array of length `len`, or a scalar repeated `len` times.
pub(crate) fn vector_or_scalar(
    obj: &Bound<'_, PyAny>,
    what: &str,
    len: usize,
) -> PyResult<Vec<f64>> {
    let d = dense(obj, what)?;
    match d.shape.as_slice() {
        [] => Ok(vec![d.data[0]; len]),
        [l] if *l == len => Ok(d.data),
        s => Err(PyValueError::new_err(format!(
            "{what}: expected a scalar or shape ({len},), got shape {}",
            fmt_shape(s)
        ))),
    }
}

/// An array of exactly `shape`.
pub(crate) fn shaped(obj: &Bound<'_, PyAny>, what: &str, shape: &[usize]) -> PyResult<Vec<f64>> {
    let d = dense(obj, what)?;
    if d.shape != shape {
        return Err(PyValueError::new_err(format!(
            "{what}: expected shape {}, got shape {}",
            fmt_shape(shape),
            fmt_shape(&d.shape)
        )));
    }
    Ok(d.data)
}

/// A non-negative integer argument.
pub(crate) fn count(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<usize> {
    let v: i64 = obj.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "{what}: expected an integer, got {}",
            type_name(obj)
        ))
    })?;
    usize::try_from(v)
        .map_err(|_| PyValueError::new_err(format!("{what}: must be non-negative, got {v}")))
}

/// Maps a core error: a Python exception raised in a callable comes back
/// unchanged, every other error is a `ValueError`.
pub(crate) fn core_err(e: Error) -> PyErr {
    match e {
        Error::Model(me) => match me.downcast::<PyErr>() {
            Ok(py_err) => py_err,
            Err(me) => PyRuntimeError::new_err(format!("model evaluation failed: {me}")),
        },
        other => PyValueError::new_err(other.to_string()),
    }
}

/// `Result<T, core::Error>` → `PyResult<T>`.
pub(crate) trait CoreResultExt<T> {
    fn py(self) -> PyResult<T>;
}

impl<T> CoreResultExt<T> for Result<T, Error> {
    fn py(self) -> PyResult<T> {
        self.map_err(core_err)
    }
}
