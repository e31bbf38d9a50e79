//! numpy ⇄ Rust conversion and error mapping.

use ilqr_core::Error;
use numpy::{
    AllowTypeChange, PyArrayDescrMethods, PyArrayLikeDyn, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyOverflowError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyFloat, PyInt};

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

/// The numpy dtype kinds accepted for real arguments: floats, signed and
/// unsigned integers, and objects (converted element by element, so an
/// object that is not a real number still fails).
const REAL_KINDS: &[u8] = b"fiuO";

/// What a numpy dtype kind is called in an error message.
fn kind_name(kind: u8) -> &'static str {
    match kind {
        b'c' => "complex",
        b'b' => "boolean",
        b'U' | b'S' => "string",
        b'M' | b'm' => "datetime",
        _ => "non-numeric",
    }
}

/// Converts anything numpy turns into float64, in any layout, except
/// complex, boolean, string and other non-real data: those raise a
/// `TypeError` naming `what` (numpy itself would drop an imaginary part with
/// only a `ComplexWarning`, and read `True` as 1).
pub(crate) fn dense(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Dense> {
    if obj.is_none() {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected an array of real numbers, got None"
        )));
    }
    // a numpy array as given; anything else through `numpy.asarray` so that
    // its dtype can be checked before it is cast
    let owned;
    let obj = if obj.cast::<PyUntypedArray>().is_ok() {
        obj
    } else {
        owned = obj
            .py()
            .import("numpy")?
            .getattr("asarray")?
            .call1((obj,))
            .map_err(|e: PyErr| {
                PyTypeError::new_err(format!(
                    "{what}: expected an array of real numbers, got {}: {e}",
                    type_name(obj)
                ))
            })?;
        &owned
    };
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        let kind = a.dtype().kind();
        if !REAL_KINDS.contains(&kind) {
            return Err(PyTypeError::new_err(format!(
                "{what}: expected real numbers, got {} data (dtype {})",
                kind_name(kind),
                a.dtype().str()?
            )));
        }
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

/// A real number: a float, an int, or a 0-d array of real numbers (not a
/// bool, not complex).
pub(crate) fn real(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<f64> {
    if let Ok(f) = obj.cast::<PyFloat>() {
        return Ok(f.value());
    }
    if obj.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected a number, got bool"
        )));
    }
    if obj.is_instance_of::<PyComplex>() {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected a real number, got complex"
        )));
    }
    if obj.is_instance_of::<PyInt>() {
        return obj.extract::<f64>().map_err(|_| {
            PyOverflowError::new_err(format!("{what}: the integer is too large for a float"))
        });
    }
    let d = dense(obj, what).map_err(|e| {
        if e.is_instance_of::<PyTypeError>(obj.py()) && obj.cast::<PyUntypedArray>().is_err() {
            PyTypeError::new_err(format!("{what}: expected a number, got {}", type_name(obj)))
        } else {
            e
        }
    })?;
    match d.data.as_slice() {
        [x] if d.shape.is_empty() => Ok(*x),
        _ => Err(PyTypeError::new_err(format!(
            "{what}: expected a number, got an array of shape {}",
            fmt_shape(&d.shape)
        ))),
    }
}

/// [`real`], or `None` for a missing argument or `None`.
pub(crate) fn optional_real(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<f64>> {
    obj.filter(|o| !o.is_none())
        .map(|o| real(o, what))
        .transpose()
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

/// A non-negative integer argument: a Python or numpy integer, not a bool.
pub(crate) fn count(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<usize> {
    if obj.is_instance_of::<PyBool>() || type_name(obj) == "bool" || type_name(obj) == "bool_" {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected an integer, got bool (a bool is not a count)"
        )));
    }
    // `operator.index` accepts exactly the integer types (int, numpy integers)
    let index = obj
        .py()
        .import("operator")?
        .getattr("index")?
        .call1((obj,))
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "{what}: expected an integer, got {}",
                type_name(obj)
            ))
        })?;
    let index = index.cast::<PyInt>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{what}: expected an integer, got {}",
            type_name(obj)
        ))
    })?;
    if index.lt(0)? {
        return Err(PyValueError::new_err(format!(
            "{what}: must be non-negative, got {index}"
        )));
    }
    index.extract::<usize>().map_err(|_| {
        PyValueError::new_err(format!(
            "{what}: {index} is too large (at most {})",
            usize::MAX
        ))
    })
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
