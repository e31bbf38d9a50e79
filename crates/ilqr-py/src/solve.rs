//! `solve`, `rollout` and `total_cost` of an `ilqr.Problem`: convert the
//! problem ([`crate::problem`]), run the core without the GIL, convert the
//! result ([`crate::result`]).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use ilqr_core::{
    constrained, IterationRecord, Observer, ObserverAction, Options, PrintObserver, Solution,
    Solver,
};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::constraints::{add_result, split_options};
use crate::convert::{shaped, CoreResultExt};
use crate::options::solver_options;
use crate::problem::{controls, convert, Start};
use crate::result::{record_dict, solution_dict};
use crate::type_name;

/// Prints the verbose log and calls the user's callback, each time
/// attaching to the interpreter briefly, and for a solve on the main
/// thread checks for Ctrl-C. A Python error stops the solve (for a batch's
/// job, every job: it sets the batch's `stop` flag) and is kept in `error`
/// to be raised afterwards (a batch keeps its first job's).
pub(crate) struct PyObserver<'a> {
    pub callback: Option<&'a Py<PyAny>>,
    pub verbose: Verbose,
    /// A batch's job: its index, which prefixes the log's lines and is the
    /// `job` entry of the callback's records, and the batch's stop flag.
    pub job: Option<(usize, &'a AtomicBool)>,
    pub error: &'a Mutex<Option<(usize, PyErr)>>,
}

/// What the log prints: nothing, the default schedule of
/// [`PrintObserver::shows`], or every k-th iteration.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Verbose {
    Off,
    Every(Option<usize>),
}

impl Verbose {
    /// `verbose`: False or 0 (off), True (the default schedule) or a
    /// whole number k ≥ 1 (every k-th iteration).
    pub(crate) fn parse(obj: &Bound<'_, PyAny>) -> PyResult<Self> {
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
pub(crate) fn print_flushed(py: Python<'_>, line: String) -> PyResult<()> {
    let kwargs = PyDict::new(py);
    kwargs.set_item("flush", true)?;
    py.import("builtins")?
        .getattr("print")?
        .call((line,), Some(&kwargs))?;
    Ok(())
}

impl PyObserver<'_> {
    /// `line`, prefixed by the job of a batch.
    fn print(&self, py: Python<'_>, line: String) -> PyResult<()> {
        match self.job {
            Some((i, _)) => print_flushed(py, format!("job {i}: {line}")),
            None => print_flushed(py, line),
        }
    }

    fn observe_py(&self, py: Python<'_>, r: &IterationRecord) -> PyResult<ObserverAction> {
        if self.job.is_none() {
            py.check_signals()?;
        }
        if let Verbose::Every(every) = self.verbose {
            // a batch's log shows each job's summary, and its iterations
            // only when asked for every k-th
            if self.job.is_none() || every.is_some() {
                if r.iteration == 1 {
                    self.print(py, PrintObserver::header())?;
                }
                if PrintObserver::shows(r.iteration, every) {
                    self.print(py, PrintObserver::line(r))?;
                }
            }
        }
        if let Some(cb) = self.callback {
            let record = record_dict(py, r)?;
            if let Some((i, _)) = self.job {
                record.set_item("job", i)?;
            }
            if cb.bind(py).call1((record,))?.is_truthy()? {
                return Ok(ObserverAction::Stop);
            }
        }
        Ok(ObserverAction::Continue)
    }

    /// Keeps `e` if it is the first error (by job order), and stops the
    /// batch.
    fn keep(&self, e: PyErr) {
        let i = self.job.map_or(0, |(i, stop)| {
            stop.store(true, Ordering::Relaxed);
            i
        });
        if let Ok(mut kept) = self.error.lock() {
            if kept.as_ref().is_none_or(|(j, _)| i < *j) {
                *kept = Some((i, e));
            }
        }
    }
}

impl Observer for PyObserver<'_> {
    fn observe(&mut self, r: &IterationRecord) -> ObserverAction {
        if let Some((_, stop)) = self.job {
            if stop.load(Ordering::Relaxed) {
                return ObserverAction::Stop;
            }
            if self.callback.is_none() && matches!(self.verbose, Verbose::Off) {
                return ObserverAction::Continue;
            }
        }
        match Python::attach(|py| self.observe_py(py, r)) {
            Ok(action) => action,
            Err(e) => {
                self.keep(e);
                ObserverAction::Stop
            }
        }
    }

    fn finished(&mut self, solution: &Solution) {
        if let Verbose::Every(_) = self.verbose {
            if let Err(e) = Python::attach(|py| self.print(py, PrintObserver::summary(solution))) {
                self.keep(e);
            }
        }
    }
}

/// `callback`: None, or a callable (else TypeError).
pub(crate) fn callback_arg(callback: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Py<PyAny>>> {
    match callback {
        Some(cb) if !cb.is_none() => {
            if !cb.is_callable() {
                return Err(PyTypeError::new_err(format!(
                    "callback: expected a callable, got {}",
                    type_name(cb)
                )));
            }
            Ok(Some(cb.clone().unbind()))
        }
        _ => Ok(None),
    }
}

/// The error a solve's observer kept, if any.
pub(crate) fn kept_error(error: Mutex<Option<(usize, PyErr)>>) -> Option<PyErr> {
    error.into_inner().ok().flatten().map(|(_, e)| e)
}

/// Solves `problem` (an `ilqr.Problem`); returns the result as a dict
/// (wrapped by `ilqr.OptimizeResult` on the Python side).
#[pyfunction]
#[pyo3(signature = (problem, u_init=None, method="ilqr", max_iter=None, tol=None, callback=None,
                    verbose=None, options=None, x_init=None))]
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
    x_init: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let verbose = verbose.map_or(Ok(Verbose::Off), Verbose::parse)?;
    let mut problem = convert(problem)?;
    let start = Start::parse(&problem, u_init)?;
    let guess = match x_init.filter(|x| !x.is_none()) {
        Some(x) => {
            let core = &problem.core;
            Some(shaped(x, "x_init", &[core.horizon + 1, core.state_dim()])?)
        }
        None => None,
    };
    let constraints = std::mem::take(&mut problem.constraints);
    let (al, options) = split_options(options, !constraints.is_empty())?;
    if !constraints.is_empty() && guess.is_some() {
        return Err(PyValueError::new_err(
            "x_init: a guess of the states is not supported with constraints yet; pass u_init",
        ));
    }
    let opts = solver_options(
        "solve",
        Options::default(),
        method,
        max_iter,
        tol,
        options.as_ref(),
    )?;
    let callback = callback_arg(callback)?;
    let error = Mutex::new(None);
    let mut observer = PyObserver {
        callback: callback.as_ref(),
        verbose,
        job: None,
        error: &error,
    };
    let problem = problem.core;
    let result = py.detach(|| {
        let u0 = start.controls(problem.horizon);
        if !constraints.is_empty() {
            let c = constrained::solve_with_observer(
                &problem,
                &constraints,
                u0.as_deref(),
                &opts,
                &al,
                &mut observer,
            )?;
            return Ok((c.solution.clone(), Some(c)));
        }
        let mut solver = Solver::new(&problem)?;
        match &guess {
            Some(xs) => solver.solve_from_guess(xs, u0.as_deref(), &opts, &mut observer),
            None => solver.solve_with_observer(u0.as_deref(), &opts, &mut observer),
        }
        .map(|s| (s, None))
    });
    if let Some(e) = kept_error(error) {
        return Err(e);
    }
    let (result, constrained) = result.py()?;
    let d = solution_dict(py, &result)?;
    add_result(py, &d, constrained.as_ref(), &constraints)?;
    Ok(d)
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
