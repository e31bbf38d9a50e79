//! `solve_many` and `random_initial_controls`: the core's batches
//! (`ilqr_core::batch`) for Python. The whole batch runs without the GIL on
//! rayon's threads while the calling thread waits, checking for Ctrl-C.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::{Duration, Instant};

use ilqr_core::batch::random_initial_controls_flat as core_random;
use ilqr_core::{solve_batch, Batch, Job, Options};
use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{real, CoreResultExt};
use crate::options::{seed as seed_arg, solver_options, Threads};
use crate::problem::{convert, CoreProblem, Start};
use crate::result::solution_dict;
use crate::solve::{callback_arg, kept_error, print_flushed, PyObserver, Verbose};
use crate::type_name;

/// How often the waiting thread checks for Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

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
/// `problems` (`ilqr.Problem`s) in parallel on `threads`
/// threads (None: rayon's global pool, one per core); returns the solution
/// dicts in the order of the jobs. Ctrl-C stops every running solve within
/// an iteration and raises KeyboardInterrupt.
#[pyfunction]
#[pyo3(signature = (problems, jobs, method="ilqr", max_iter=None, tol=None, options=None,
                    threads=None, callback=None, verbose=None))]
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
    callback: Option<&Bound<'py, PyAny>>,
    verbose: Option<&Bound<'py, PyAny>>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let verbose = verbose.map_or(Ok(Verbose::Off), Verbose::parse)?;
    let callback = callback_arg(callback)?;
    let opts = solver_options(
        "solve_many",
        Options::default(),
        method,
        max_iter,
        tol,
        options,
    )?;
    let threads = Threads::parse(threads)?;
    let built = problems
        .iter()
        .map(|p| convert(p)?.unconstrained("solve_many"))
        .collect::<PyResult<Vec<_>>>()?;
    let starts = jobs
        .iter()
        .enumerate()
        .map(|(i, (p, u))| {
            let problem = built.get(*p).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "jobs[{i}]: problem index {p} out of range ({} problems)",
                    built.len()
                ))
            })?;
            let named = |e| prefixed(py, e, &format!("u_inits[{i}]"));
            let start = Start::parse(problem, u.as_ref()).map_err(named)?;
            // checked here to be named u_inits[i] (the core's batch says "start i")
            if let Start::Controls(u) = &start {
                problem.core.check_controls(u).py().map_err(named)?;
            }
            Ok(start)
        })
        .collect::<PyResult<Vec<_>>>()?;
    let problems: Vec<CoreProblem> = built.into_iter().map(|p| p.core).collect();
    let indices: Vec<usize> = jobs.iter().map(|(p, _)| *p).collect();

    let stop = AtomicBool::new(false);
    let error = Mutex::new(None);
    let mut interrupt: Option<PyErr> = None;
    let started = Instant::now();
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
            let (stop, error, callback) = (&stop, &error, callback.as_ref());
            let observe = |i| PyObserver {
                callback,
                verbose,
                job: Some((i, stop)),
                error,
            };
            threads.install(|| solve_batch(&jobs, &opts, observe))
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
    if let Some(e) = kept_error(error) {
        return Err(e);
    }
    let batch = outcome
        .map_err(|_| PyRuntimeError::new_err("solve_many: a solve panicked"))?
        .py()?;
    if let Verbose::Every(_) = verbose {
        print_flushed(py, summary(&batch, started.elapsed().as_secs_f64()))?;
    }
    batch
        .solutions
        .iter()
        .map(|s| solution_dict(py, s))
        .collect()
}

/// The closing line of a batch's log: how many solves converged, the best
/// cost and its job, the wall time.
fn summary(batch: &Batch, seconds: f64) -> String {
    let converged = batch
        .solutions
        .iter()
        .filter(|s| s.status.is_converged())
        .count();
    let best = match batch.best() {
        Some(i) => format!("best cost {:.10e} (job {i})", batch.solutions[i].cost),
        None => "no finite cost".to_string(),
    };
    format!(
        "solve_many: {} solves, {converged} converged, {best}, {seconds:.3} s",
        batch.solutions.len()
    )
}

/// `count` seeded random initial control sequences (count, N, m) for
/// `problem` (an `ilqr.Problem`): uniform within its bounds, or within
/// `range = (lo, hi)`; sequence i from seed + i.
#[pyfunction]
#[pyo3(signature = (problem, count, seed=None, range=None))]
pub fn random_initial_controls<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    count: &Bound<'py, PyAny>,
    seed: Option<&Bound<'py, PyAny>>,
    range: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let problem = convert(problem)?.core;
    let count = crate::convert::count(count, "count")?;
    let seed = seed_arg(seed, 0)?;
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
    // one flat buffer, moved into numpy: the memory check counts all of it
    let flat = py
        .detach(|| core_random(&problem, count, seed, range))
        .py()?;
    PyArray1::from_vec(py, flat).reshape([count, big_n, m])
}
