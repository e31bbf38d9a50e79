//! `solve`, `rollout` and `total_cost` of an `ilqr.Problem`: convert the
//! problem ([`crate::problem`]), run the core without the GIL, convert the
//! result ([`crate::result`]).

use ilqr_core::{IterationRecord, Observer, ObserverAction, Options, PrintObserver, Solver};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{shaped, CoreResultExt};
use crate::options::solver_options;
use crate::problem::{controls, convert, Start};
use crate::result::{record_dict, solution_dict};
use crate::type_name;

/// Checks for Ctrl-C, prints the verbose log and calls the user's callback,
/// each time attaching to the interpreter briefly. A Python error stops the
/// solve and is kept to be raised afterwards.
struct PyObserver {
    callback: Option<Py<PyAny>>,
    verbose: Verbose,
    error: Option<PyErr>,
}

/// What the log prints: nothing, the default schedule of
/// [`PrintObserver::shows`], or every k-th iteration.
#[derive(Debug, Clone, Copy)]
enum Verbose {
    Off,
    Every(Option<usize>),
}

impl Verbose {
    /// `verbose`: False or 0 (off), True (the default schedule) or a
    /// whole number k ≥ 1 (every k-th iteration).
    fn parse(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(b) = obj.cast::<pyo3::types::PyBool>() {
            return Ok(if b.is_true() {
                Verbose::Every(None)
            } else {
                Verbose::Off
            });
        }
        match obj.extract::<i64>() {
            Ok(0) => Ok(Verbose::Off),
            Ok(k) if k > 0 => Ok(Verbose::Every(Some(k as usize))),
            _ => Err(PyTypeError::new_err(format!(
                "verbose: expected True, False or a whole number k >= 1 (every k-th \
                 iteration), got {}",
                obj.repr()?
            ))),
        }
    }
}

/// Python's `print(line, flush=True)`.
fn print_flushed(py: Python<'_>, line: String) -> PyResult<()> {
    let kwargs = PyDict::new(py);
    kwargs.set_item("flush", true)?;
    py.import("builtins")?
        .getattr("print")?
        .call((line,), Some(&kwargs))?;
    Ok(())
}

impl PyObserver {
    fn observe_py(&self, py: Python<'_>, r: &IterationRecord) -> PyResult<ObserverAction> {
        py.check_signals()?;
        if let Verbose::Every(every) = self.verbose {
            if r.iteration == 1 {
                print_flushed(py, PrintObserver::header())?;
            }
            if PrintObserver::shows(r.iteration, every) {
                print_flushed(py, PrintObserver::line(r))?;
            }
        }
        if let Some(cb) = &self.callback {
            if cb.bind(py).call1((record_dict(py, r)?,))?.is_truthy()? {
                return Ok(ObserverAction::Stop);
            }
        }
        Ok(ObserverAction::Continue)
    }
}

impl Observer for PyObserver {
    fn observe(&mut self, r: &IterationRecord) -> ObserverAction {
        match Python::attach(|py| self.observe_py(py, r)) {
            Ok(action) => action,
            Err(e) => {
                self.error = Some(e);
                ObserverAction::Stop
            }
        }
    }
}

/// Solves `problem` (an `ilqr.Problem`); returns the result as a dict
/// (wrapped by `ilqr.OptimizeResult` on the Python side).
#[pyfunction]
#[pyo3(signature = (problem, u_init=None, method="ilqr", max_iter=None, tol=None, callback=None,
                    verbose=None, options=None))]
#[allow(clippy::too_many_arguments)]
pub fn solve<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    u_init: Option<&Bound<'py, PyAny>>,
    method: &str,
    max_iter: Option<&Bound<'py, PyAny>>,
    tol: Option<&Bound<'py, PyAny>>,
    callback: Option<&Bound<'py, PyAny>>,
    verbose: Option<&Bound<'py, PyAny>>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let verbose = verbose.map_or(Ok(Verbose::Off), Verbose::parse)?;
    let problem = convert(problem)?;
    let start = Start::parse(&problem, u_init)?;
    let opts = solver_options("solve", Options::default(), method, max_iter, tol, options)?;
    let callback = match callback {
        Some(cb) if !cb.is_none() => {
            if !cb.is_callable() {
                return Err(PyTypeError::new_err(format!(
                    "callback: expected a callable, got {}",
                    type_name(cb)
                )));
            }
            Some(cb.clone().unbind())
        }
        _ => None,
    };
    let mut observer = PyObserver {
        callback,
        verbose,
        error: None,
    };
    let problem = problem.core;
    let result = py.detach(|| {
        let mut solver = Solver::new(&problem)?;
        let u0 = start.controls(problem.horizon);
        solver.solve_with_observer(u0.as_deref(), &opts, &mut observer)
    });
    if let Some(e) = observer.error.take() {
        return Err(e);
    }
    let result = result.py()?;
    if let Verbose::Every(_) = verbose {
        print_flushed(py, PrintObserver::summary(&result))?;
    }
    solution_dict(py, &result)
}

/// Simulates the controls `u` open loop from the problem's `x0`; returns
/// the states (N + 1, n) and the total cost.
#[pyfunction]
pub fn rollout<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, f64)> {
    let problem = convert(problem)?.core;
    let (big_n, n, m) = (problem.horizon, problem.state_dim(), problem.control_dim());
    let us = controls(u, "u", big_n, m)?;
    let r = py.detach(|| problem.rollout(&us)).py()?;
    Ok((
        PyArray1::from_vec(py, r.states).reshape([big_n + 1, n])?,
        r.cost,
    ))
}

/// Checks every setting of the problem as a solve would (the conversion and
/// its `initial_control`); raises the solve's error naming the setting.
/// `ilqr.Problem` calls it at construction and on each assignment.
#[pyfunction]
pub fn check_problem(problem: &Bound<'_, PyAny>) -> PyResult<()> {
    let converted = convert(problem)?;
    Start::parse(&converted, None)?;
    Ok(())
}

/// The problem's total cost of states `x` (N + 1, n) and controls `u` (N, m).
#[pyfunction]
pub fn total_cost<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    x: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
) -> PyResult<f64> {
    let problem = convert(problem)?.core;
    let (big_n, n, m) = (problem.horizon, problem.state_dim(), problem.control_dim());
    let xs = shaped(x, "x", &[big_n + 1, n])?;
    let us = controls(u, "u", big_n, m)?;
    py.detach(|| problem.total_cost(&xs, &us)).py()
}
