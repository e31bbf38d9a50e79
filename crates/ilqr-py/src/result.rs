//! A solve's result for Python: the solution dict (wrapped by
//! `ilqr.OptimizeResult`), its trace, and the record a callback receives,
//! with the fields of the core's [`IterationRecord`].

use ilqr_core::{Field, IterationRecord, Solution};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// One iteration as a dict of every field of the core's record
/// ([`IterationRecord::fields`]): what `callback` receives.
pub(crate) fn record_dict<'py>(
    py: Python<'py>,
    r: &IterationRecord,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, value) in r.fields() {
        match value {
            Field::Count(n) => d.set_item(name, n)?,
            Field::Real(x) => d.set_item(name, x)?,
            Field::Flag(b) => d.set_item(name, b)?,
        }
    }
    Ok(d)
}

/// A column of the trace: counts as int64, reals as float64, flags as bool.
enum Column {
    Count(Vec<i64>),
    Real(Vec<f64>),
    Flag(Vec<bool>),
}

impl Column {
    fn new(kind: Field, len: usize) -> Self {
        match kind {
            Field::Count(_) => Column::Count(Vec::with_capacity(len)),
            Field::Real(_) => Column::Real(Vec::with_capacity(len)),
            Field::Flag(_) => Column::Flag(Vec::with_capacity(len)),
        }
    }

    fn push(&mut self, name: &str, value: Field) -> PyResult<()> {
        match (self, value) {
            (Column::Count(v), Field::Count(n)) => v.push(i64::try_from(n).unwrap_or(i64::MAX)),
            (Column::Real(v), Field::Real(x)) => v.push(x),
            (Column::Flag(v), Field::Flag(b)) => v.push(b),
            _ => {
                return Err(PyRuntimeError::new_err(format!(
                    "trace: field {name:?} changed its kind between iterations"
                )))
            }
        }
        Ok(())
    }

    fn into_array<'py>(self, py: Python<'py>) -> Bound<'py, PyAny> {
        match self {
            Column::Count(v) => PyArray1::from_vec(py, v).into_any(),
            Column::Real(v) => PyArray1::from_vec(py, v).into_any(),
            Column::Flag(v) => PyArray1::from_vec(py, v).into_any(),
        }
    }
}

/// The kind of every field, also for an empty trace. (`IterationRecord`
/// has no `Default`; the compiler checks this literal against the struct.)
const PROBE: IterationRecord = IterationRecord {
    iteration: 0,
    cost: 0.0,
    expected_reduction: 0.0,
    actual_reduction: 0.0,
    regularization: 0.0,
    step: 0.0,
    accepted: false,
    gradient_norm: 0.0,
    time_derivatives: 0.0,
    time_backward: 0.0,
    time_forward: 0.0,
};

/// The trace as a dict of one numpy array per field of the core's record,
/// with the keys of [`record_dict`].
fn trace_dict<'py>(py: Python<'py>, trace: &[IterationRecord]) -> PyResult<Bound<'py, PyDict>> {
    let mut columns = PROBE
        .fields()
        .map(|(name, kind)| (name, Column::new(kind, trace.len())));
    for r in trace {
        for ((name, column), (_, value)) in columns.iter_mut().zip(r.fields()) {
            column.push(name, value)?;
        }
    }
    let d = PyDict::new(py);
    for (name, column) in columns {
        d.set_item(name, column.into_array(py))?;
    }
    Ok(d)
}

pub(crate) fn solution_dict<'py>(py: Python<'py>, s: &Solution) -> PyResult<Bound<'py, PyDict>> {
    let (n, m, big_n) = (s.n, s.m, s.horizon);
    let d = PyDict::new(py);
    d.set_item(
        "x",
        PyArray1::from_slice(py, &s.states).reshape([big_n + 1, n])?,
    )?;
    d.set_item(
        "u",
        PyArray1::from_slice(py, &s.controls).reshape([big_n, m])?,
    )?;
    d.set_item(
        "K",
        PyArray1::from_slice(py, &s.gains).reshape([big_n, m, n])?,
    )?;
    d.set_item(
        "k",
        PyArray1::from_slice(py, &s.feedforward).reshape([big_n, m])?,
    )?;
    d.set_item("cost", s.cost)?;
    d.set_item("expected_cost", s.expected_cost)?;
    d.set_item(
        "expected_cost_estimate",
        s.expected_cost_estimate.map(|e| e.name()),
    )?;
    d.set_item(
        "expected_cost_std_error",
        s.expected_cost_estimate.and_then(|e| e.std_error()),
    )?;
    d.set_item("cost_history", PyArray1::from_slice(py, &s.cost_history))?;
    d.set_item(
        "deterministic_cost_history",
        PyArray1::from_slice(py, &s.deterministic_cost_history),
    )?;
    d.set_item("nit", s.iterations)?;
    d.set_item("success", s.status.is_converged())?;
    d.set_item("status", s.status.name())?;
    d.set_item("message", s.message())?;
    d.set_item("method", s.method.name())?;
    d.set_item("gradient_norm", s.gradient_norm)?;
    d.set_item("time", s.time)?;
    let e = &s.evaluations;
    d.set_item("nfev", e.dynamics)?;
    d.set_item("njev", e.jacobians)?;
    d.set_item("nhev", e.second_derivatives)?;
    let ev = PyDict::new(py);
    ev.set_item("dynamics", e.dynamics)?;
    ev.set_item("jacobians", e.jacobians)?;
    ev.set_item("second_derivatives", e.second_derivatives)?;
    ev.set_item("cost", e.cost)?;
    ev.set_item("cost_derivatives", e.cost_derivatives)?;
    d.set_item("evaluations", ev)?;
    d.set_item("trace", trace_dict(py, &s.trace)?)?;
    Ok(d)
}
