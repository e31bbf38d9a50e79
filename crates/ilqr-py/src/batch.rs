//! `solve_many` and `random_initial_controls`: the core's batches
//! (`ilqr_core::batch`) for Python. The whole batch runs without the GIL on
//! rayon's threads while the calling thread waits, checking for Ctrl-C.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use ilqr_core::{random_initial_controls as core_random, solve_batch, Batch, Job, ObserverAction};
use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{optional_real, real, CoreResultExt};
use crate::options::options;
use crate::problem::{build_problem, CoreProblem, Start};
use crate::result::solution_dict;
use crate::type_name;

/// How often the waiting thread checks for Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// A problem's arguments as `Problem._batch_args()` gives them: the eight
/// of `solve` (dynamics, objective, x0, horizon, dt, integrator, bounds,
/// noise) and the constant initial control.
fn problem_from_tuple<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    index: usize,
) -> PyResult<(CoreProblem, Option<Bound<'py, PyAny>>)> {
    let t = t.cast::<PyTuple>().map_err(|_| {
        PyTypeError::new_err(format!(
            "problems[{index}]: expected a tuple of a problem's arguments, got {}",
            type_name(t)
        ))
    })?;
    if t.len() != 9 {
        return Err(PyTypeError::new_err(format!(
            "problems[{index}]: expected 9 arguments, got {}",
            t.len()
        )));
    }
    let dt = t.get_item(4)?;
    let dt = optional_real(Some(&dt), "dt")?;
    let integrator = t.get_item(5)?;
    let integrator: Option<String> = integrator.extract()?;
    let bounds = t.get_item(6)?;
    let noise = t.get_item(7)?;
    let problem = build_problem(
        py,
        &t.get_item(0)?,
        &t.get_item(1)?,
        &t.get_item(2)?,
        &t.get_item(3)?,
        dt,
        integrator.as_deref(),
        Some(&bounds),
        Some(&noise),
    )?;
    Ok((problem, Some(t.get_item(8)?)))
}

/// `e` with its message prefixed by `what`: a TypeError stays one, any
/// other error is a ValueError.
fn prefixed(py: Python<'_>, e: PyErr, what: &str) -> PyErr {
    let message = format!("{what}: {}", e.value(py));
    if e.is_instance_of::<PyTypeError>(py) {
        PyTypeError::new_err(message)
    } else {
        PyValueError::new_err(message)
    }
}

/// Solves every job `(problem index, u_init or None)` of `jobs` over
/// `problems` (tuples of `Problem._batch_args()`) in parallel on `threads`
/// threads (None: rayon's global pool, one per core); returns the solution
/// dicts in the order of the jobs. Ctrl-C stops every running solve within
/// an iteration and raises KeyboardInterrupt.
#[pyfunction]
#[pyo3(signature = (problems, jobs, method="ilqr", max_iter=None, tol=None, options=None,
                    threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn solve_many<'py>(
    py: Python<'py>,
    problems: Vec<Bound<'py, PyAny>>,
    jobs: Vec<(usize, Option<Bound<'py, PyAny>>)>,
    method: &str,
    max_iter: Option<&Bound<'py, PyAny>>,
    tol: Option<&Bound<'py, PyAny>>,
    options: Option<&Bound<'py, PyDict>>,
    threads: Option<&Bound<'py, PyAny>>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let opts = self::options(method, max_iter, tol, options)?;
    let threads = crate::simulate::threads_arg(threads)?;
    let built = problems
        .iter()
        .enumerate()
        .map(|(i, t)| problem_from_tuple(py, t, i))
        .collect::<PyResult<Vec<_>>>()?;
    let starts = jobs
        .iter()
        .enumerate()
        .map(|(i, (p, u))| {
            let (problem, constant) = built.get(*p).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "jobs[{i}]: problem index {p} out of range ({} problems)",
                    built.len()
                ))
            })?;
            Start::parse(problem, u.as_ref(), constant.as_ref())
                .map_err(|e| prefixed(py, e, &format!("u_inits[{i}]")))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let problems: Vec<CoreProblem> = built.into_iter().map(|(p, _)| p).collect();
    let indices: Vec<usize> = jobs.iter().map(|(p, _)| *p).collect();

    let stop = AtomicBool::new(false);
    let mut interrupt: Option<PyErr> = None;
    let outcome = py.detach(|| {
        let run = || -> Result<Batch, ilqr_core::Error> {
            // each problem's horizon accepted (its memory check) before a
            // constant initial control is repeated over it
            for p in &problems {
                ilqr_core::Solver::new(p)?;
            }
            let controls: Vec<Option<Vec<f64>>> = starts
                .into_iter()
                .zip(&indices)
                .map(|(s, &p)| s.controls(problems[p].horizon))
                .collect();
            let jobs: Vec<Job<'_, _, _>> = indices
                .iter()
                .zip(&controls)
                .map(|(&p, u)| Job {
                    problem: &problems[p],
                    u_init: u.as_deref(),
                })
                .collect();
            let stop = &stop;
            let observe = |_| {
                move |_: &_| {
                    if stop.load(Ordering::Relaxed) {
                        ObserverAction::Stop
                    } else {
                        ObserverAction::Continue
                    }
                }
            };
            match threads {
                None => solve_batch(&jobs, &opts, observe),
                Some(k) => rayon::ThreadPoolBuilder::new()
                    .num_threads(k)
                    .build()
                    .map_err(|e| ilqr_core::Error::Invalid {
                        what: "threads",
                        reason: format!("could not start {k} threads: {e}"),
                    })?
                    .install(|| solve_batch(&jobs, &opts, observe)),
            }
        };
        std::thread::scope(|s| {
            let (done, finished) = mpsc::channel();
            let worker = s.spawn(move || {
                let r = run();
                let _ = done.send(());
                r
            });
            // wait, checking for Ctrl-C (only the main thread sees signals)
            while let Err(mpsc::RecvTimeoutError::Timeout) = finished.recv_timeout(SIGNAL_POLL) {
                if interrupt.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        interrupt = Some(e);
                        stop.store(true, Ordering::Relaxed);
                    }
                }
            }
            worker.join()
        })
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    let batch = outcome
        .map_err(|_| PyRuntimeError::new_err("solve_many: a solve panicked"))?
        .py()?;
    batch
        .solutions
        .iter()
        .map(|s| solution_dict(py, s))
        .collect()
}

/// `count` seeded random initial control sequences (count, N, m) for the
/// problem of the eight leading arguments: uniform within its bounds, or
/// within `range = (lo, hi)`; sequence i from seed + i.
#[pyfunction]
#[pyo3(signature = (dynamics, objective, x0, horizon, dt=None, integrator=None, bounds=None,
                    noise=None, count=None, seed=None, range=None))]
#[allow(clippy::too_many_arguments)]
pub fn random_initial_controls<'py>(
    py: Python<'py>,
    dynamics: &Bound<'py, PyAny>,
    objective: &Bound<'py, PyAny>,
    x0: &Bound<'py, PyAny>,
    horizon: &Bound<'py, PyAny>,
    dt: Option<&Bound<'py, PyAny>>,
    integrator: Option<&str>,
    bounds: Option<&Bound<'py, PyAny>>,
    noise: Option<&Bound<'py, PyAny>>,
    count: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    range: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let dt = optional_real(dt, "dt")?;
    let problem = build_problem(
        py, dynamics, objective, x0, horizon, dt, integrator, bounds, noise,
    )?;
    let count = match count {
        Some(c) => crate::convert::count(c, "count")?,
        None => return Err(PyTypeError::new_err("count: missing (how many sequences)")),
    };
    let seed = match seed.filter(|s| !s.is_none()) {
        None => 0,
        Some(s) => {
            let s = crate::convert::count(s, "seed")?;
            u64::try_from(s).map_err(|_| PyValueError::new_err("seed: must be below 2**64"))?
        }
    };
    let range = match range.filter(|r| !r.is_none()) {
        None => None,
        Some(r) => {
            let (lo, hi): (Bound<'py, PyAny>, Bound<'py, PyAny>) = r.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "range: expected a pair (lo, hi), got {}",
                    type_name(r)
                ))
            })?;
            Some((real(&lo, "range[0]")?, real(&hi, "range[1]")?))
        }
    };
    let (big_n, m) = (problem.horizon, problem.control_dim());
    let starts = py
        .detach(|| core_random(&problem, count, seed, range))
        .py()?;
    let flat: Vec<f64> = starts.into_iter().flatten().collect();
    PyArray1::from_vec(py, flat).reshape([count, big_n, m])
}
