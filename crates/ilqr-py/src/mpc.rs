//! `MPC`: the core's receding-horizon controller (`ilqr_core::mpc::Mpc`)
//! as a Python class, and `simulate_mpc`, its closed loop on a plant by the
//! core's `simulate_policy`.

use std::sync::{Arc, Mutex, MutexGuard, TryLockError};
use std::thread::ThreadId;
use std::time::Instant;

use ilqr_core::mpc::{Fill, Horizon, Mpc, MpcOptions};
use ilqr_core::{simulate_policy, ModelError, Options, Policy};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::convert::{count, optional_real, vector, vector_or_scalar, CoreResultExt};
use crate::options::solver_options;
use crate::problem::{convert, Start};
use crate::simulate::{noise_free, simulation_dict, simulation_options};

type CoreMpc =
    Mpc<Box<dyn ilqr_core::Dynamics + Send + Sync>, Box<dyn ilqr_core::Cost + Send + Sync>>;

/// A receding-horizon controller for an `ilqr.Problem` (see `ilqr.MPC`).
#[pyclass(frozen, name = "MPC", module = "ilqr._ilqr")]
pub struct PyMpc {
    inner: Mutex<CoreMpc>,
    /// The thread holding `inner`, while one does: a call from the same
    /// thread is a `fill` callback calling its own controller.
    holder: Mutex<Option<ThreadId>>,
    n: usize,
    m: usize,
}

/// The controller, locked by the calling thread (see [`PyMpc::lock`]).
struct Locked<'a> {
    guard: MutexGuard<'a, CoreMpc>,
    holder: &'a Mutex<Option<ThreadId>>,
}

impl std::ops::Deref for Locked<'_> {
    type Target = CoreMpc;
    fn deref(&self) -> &CoreMpc {
        &self.guard
    }
}

impl std::ops::DerefMut for Locked<'_> {
    fn deref_mut(&mut self) -> &mut CoreMpc {
        &mut self.guard
    }
}

impl Drop for Locked<'_> {
    fn drop(&mut self) {
        // cleared while the controller is still locked (the guard is
        // dropped after this)
        *holder_of(self.holder) = None;
    }
}

/// The holder's slot (held only to read or write it: never poisoned by a
/// panic in between).
fn holder_of(holder: &Mutex<Option<ThreadId>>) -> MutexGuard<'_, Option<ThreadId>> {
    holder.lock().unwrap_or_else(|p| p.into_inner())
}

impl PyMpc {
    /// The controller, unless it is in use: by another thread (stepping
    /// it), or by this one — a `fill` callback, which runs inside `step`,
    /// calling its own controller.
    fn lock(&self) -> PyResult<Locked<'_>> {
        let guard = match self.inner.try_lock() {
            Ok(guard) => guard,
            // a panic cannot happen inside (no unwrap on user input); the
            // controller's state is still consistent
            Err(TryLockError::Poisoned(p)) => p.into_inner(),
            Err(TryLockError::WouldBlock) => {
                let me = std::thread::current().id();
                return Err(PyRuntimeError::new_err(
                    if *holder_of(&self.holder) == Some(me) {
                        "MPC: the fill callback may not call its own controller (it runs \
                         inside that controller's step; read what it needs from its \
                         arguments x and t)"
                    } else {
                        "MPC: the controller is in use by another thread"
                    },
                ));
            }
        };
        *holder_of(&self.holder) = Some(std::thread::current().id());
        Ok(Locked {
            guard,
            holder: &self.holder,
        })
    }
}

/// The names of the windows (the core's [`Horizon`]s).
const WINDOWS: [(&str, Horizon); 2] = [
    ("shrinking", Horizon::Shrinking),
    ("receding", Horizon::Receding),
];

/// The names of the fills a string may give (the core's [`Fill`]s that
/// are not a control or a callable).
const NAMED_FILLS: [(&str, Fill); 2] = [("repeat", Fill::RepeatLast), ("zero", Fill::Zero)];

fn window_name(horizon: Horizon) -> &'static str {
    WINDOWS
        .iter()
        .find(|(_, h)| *h == horizon)
        .map_or("?", |(name, _)| name)
}

fn fill_name(fill: &Fill) -> Option<&'static str> {
    NAMED_FILLS
        .iter()
        .find(|(_, f)| std::mem::discriminant(f) == std::mem::discriminant(fill))
        .map(|(name, _)| *name)
}

/// Quoted names, for error messages: `"a", "b"`.
fn quoted<'a>(names: impl Iterator<Item = &'a str>) -> String {
    names
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn window_arg(window: Option<&str>, default: Horizon) -> PyResult<Horizon> {
    let Some(window) = window else {
        return Ok(default);
    };
    WINDOWS
        .iter()
        .find(|(name, _)| *name == window)
        .map(|(_, h)| *h)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "window: expected {}, got {window:?}",
                quoted(WINDOWS.iter().map(|(name, _)| *name))
            ))
        })
}

fn fill_arg(fill: Option<&Bound<'_, PyAny>>, m: usize, default: Fill) -> PyResult<Fill> {
    let Some(fill) = fill.filter(|f| !f.is_none()) else {
        return Ok(default);
    };
    if fill.is_instance_of::<PyString>() {
        let name = fill.extract::<String>()?;
        return NAMED_FILLS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, f)| f.clone())
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "fill: expected {}, a control (scalar or (m,)) or a callable \
                     fill(x, t) -> u, got {name:?}",
                    quoted(NAMED_FILLS.iter().map(|(n, _)| *n))
                ))
            });
    }
    if fill.is_callable() {
        // fill(x, t) -> u: the control in the plan's last state x at step t
        let f = fill.clone().unbind();
        return Ok(Fill::Policy(Arc::new(
            move |x: &[f64], t: usize, u: &mut [f64]| {
                Python::attach(|py| {
                    let r = f.bind(py).call1((PyArray1::from_slice(py, x), t))?;
                    u.copy_from_slice(&vector(&r, "fill", Some(u.len()))?);
                    Ok::<(), PyErr>(())
                })
                .map_err(ModelError::new)
            },
        )));
    }
    Ok(Fill::Constant(vector_or_scalar(fill, "fill", m)?))
}

/// The core's MPC defaults (`MpcOptions::default()`) under the names of
/// `ilqr.MPC`'s arguments: `max_iter` (per re-solve), `initial_max_iter`,
/// `max_time`, `window`, `resolve_every`, `fill`, `keep_gains`, and every
/// keyword option whose MPC default differs from `solve`'s
/// (`second_order_below`): the table `ilqr._ilqr.MPC_DEFAULTS`.
pub(crate) fn defaults_dict(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = MpcOptions::default();
    let t = PyDict::new(py);
    t.set_item("max_iter", d.solver.max_iter)?;
    t.set_item("initial_max_iter", d.initial.max_iter)?;
    t.set_item("max_time", d.max_time)?;
    t.set_item("window", window_name(d.horizon))?;
    t.set_item("resolve_every", d.resolve_every)?;
    t.set_item("fill", fill_name(&d.fill))?;
    t.set_item("keep_gains", d.warm.gains)?;
    let solve = Options::default();
    for name in Options::names().filter(|n| *n != "max_iter") {
        if let (Some(v), Some(s)) = (d.solver.get(name), solve.get(name)) {
            if v != s {
                t.set_item(name, v)?;
            }
        }
    }
    Ok(t)
}

#[pymethods]
impl PyMpc {
    #[new]
    #[pyo3(signature = (problem, *, u_init=None, method="ilqr", max_iter=None, initial_max_iter=None,
                        max_time=None, window=None, resolve_every=None, fill=None, keep_gains=None,
                        options=None))]
    #[allow(clippy::too_many_arguments)]
    fn new<'py>(
        problem: &Bound<'py, PyAny>,
        u_init: Option<&Bound<'py, PyAny>>,
        method: &str,
        max_iter: Option<&Bound<'py, PyAny>>,
        initial_max_iter: Option<&Bound<'py, PyAny>>,
        max_time: Option<&Bound<'py, PyAny>>,
        window: Option<&str>,
        resolve_every: Option<&Bound<'py, PyAny>>,
        fill: Option<&Bound<'py, PyAny>>,
        keep_gains: Option<bool>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Self> {
        let problem = convert(problem)?.unconstrained("MPC")?;
        let initial_controls = Start::parse(&problem, u_init)?.controls(problem.core.horizon);
        let problem = problem.core;
        let (n, m) = (problem.state_dim(), problem.control_dim());
        // every setting not given is the core's default
        let d = MpcOptions::default();
        let solver = solver_options("MPC", d.solver, method, max_iter, None, options)?;
        let initial = solver_options("MPC", d.initial, method, initial_max_iter, None, options)?;
        let resolve_every = match resolve_every.filter(|v| !v.is_none()) {
            None => d.resolve_every,
            Some(r) => count(r, "resolve_every")?,
        };
        let mpc_options = MpcOptions {
            solver,
            initial,
            initial_controls,
            max_time: optional_real(max_time, "max_time")?.or(d.max_time),
            horizon: window_arg(window, d.horizon)?,
            resolve_every,
            warm: ilqr_core::WarmStart {
                gains: keep_gains.unwrap_or(d.warm.gains),
                ..d.warm
            },
            fill: fill_arg(fill, m, d.fill)?,
        };
        Ok(Self {
            inner: Mutex::new(Mpc::new(problem, mpc_options).py()?),
            holder: Mutex::new(None),
            n,
            m,
        })
    }

    /// The control (m,) to apply at the plant's step `t` in the measured
    /// state `x` (n,).
    fn step<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = vector(x, "x", Some(self.n))?;
        let t = count(t, "t")?;
        let mut inner = self.lock()?;
        let inner = &mut *inner;
        let u = py.detach(|| inner.step(&x, t).map(<[f64]>::to_vec)).py()?;
        Ok(PyArray1::from_vec(py, u))
    }

    /// Forgets the plan: the next step solves from scratch.
    fn reset(&self) -> PyResult<()> {
        self.lock()?.reset();
        Ok(())
    }

    /// The current plan as a dict (`t`, `x` (H + 1, n), `u` (H, m), `K`
    /// (H, m, n)), or None before the first step.
    #[getter]
    fn plan<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let inner = self.lock()?;
        let Some(plan) = inner.plan() else {
            return Ok(None);
        };
        let (n, m, h) = (self.n, self.m, plan.horizon);
        let d = PyDict::new(py);
        d.set_item("t", plan.t)?;
        d.set_item(
            "x",
            PyArray1::from_slice(py, plan.states).reshape([h + 1, n])?,
        )?;
        d.set_item(
            "u",
            PyArray1::from_slice(py, plan.controls).reshape([h, m])?,
        )?;
        d.set_item(
            "K",
            PyArray1::from_slice(py, plan.gains).reshape([h, m, n])?,
        )?;
        Ok(Some(d))
    }

    /// What the last step did, as a dict: `t`, `resolved`, `iterations`,
    /// `cost` (the plan's, over its window), `status`, `time` (seconds),
    /// `cold_start` (whether it solved from scratch).
    #[getter]
    fn last_step<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let inner = self.lock()?;
        let s = inner.last_step();
        let d = PyDict::new(py);
        d.set_item("t", s.t)?;
        d.set_item("resolved", s.resolved)?;
        d.set_item("iterations", s.iterations)?;
        d.set_item("cost", s.cost)?;
        d.set_item("status", s.status.name())?;
        d.set_item("time", s.time)?;
        d.set_item("cold_start", s.cold_start)?;
        Ok(d)
    }

    /// State dimension n.
    #[getter]
    fn state_dim(&self) -> usize {
        self.n
    }

    /// Control dimension m.
    #[getter]
    fn control_dim(&self) -> usize {
        self.m
    }

    fn __repr__(&self) -> PyResult<String> {
        let inner = self.lock()?;
        let o = inner.options();
        Ok(format!(
            "MPC(n={}, m={}, method={:?}, max_iter={}, window={:?}, resolve_every={})",
            self.n,
            self.m,
            o.solver.method.name(),
            o.solver.max_iter,
            window_name(o.horizon),
            o.resolve_every
        ))
    }
}

/// The MPC as a policy that records each step's time and iterations:
/// trial `t`'s step `k` at `t · N + k` (NaN and 0 for steps not taken).
struct Recording<'a> {
    mpc: &'a mut CoreMpc,
    horizon: usize,
    /// The current trial, `None` before the first.
    trial: Option<usize>,
    times: Vec<f64>,
    iterations: Vec<usize>,
    /// When Ctrl-C was last checked, and the KeyboardInterrupt (or other
    /// signal handler's error) that stopped the loop.
    checked: Instant,
    interrupt: Option<PyErr>,
}

/// How often the simulation loop checks for Ctrl-C (it attaches to the
/// interpreter for that, about a microsecond).
const SIGNAL_POLL: std::time::Duration = std::time::Duration::from_millis(20);

impl<'a> Recording<'a> {
    fn new(mpc: &'a mut CoreMpc, horizon: usize) -> Self {
        Self {
            mpc,
            horizon,
            trial: None,
            times: Vec::new(),
            iterations: Vec::new(),
            checked: Instant::now(),
            interrupt: None,
        }
    }

    /// The records of `trials` trials (those not run padded).
    fn into_records(mut self, trials: usize) -> (Vec<f64>, Vec<usize>) {
        self.times.resize(trials * self.horizon, f64::NAN);
        self.iterations.resize(trials * self.horizon, 0);
        (self.times, self.iterations)
    }
}

impl Policy for Recording<'_> {
    fn control(&mut self, x: &[f64], k: usize, u: &mut [f64]) -> Result<(), ilqr_core::Error> {
        let start = Instant::now();
        if start.duration_since(self.checked) >= SIGNAL_POLL {
            self.checked = start;
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                self.interrupt = Some(e);
                return Err(ilqr_core::Error::Invalid {
                    what: "simulate",
                    reason: "interrupted".into(),
                });
            }
        }
        u.copy_from_slice(self.mpc.step(x, k)?);
        let at = self.trial.unwrap_or(0) * self.horizon + k;
        self.times[at] = start.elapsed().as_secs_f64();
        self.iterations[at] = self.mpc.last_step().iterations;
        Ok(())
    }
    fn reset(&mut self) {
        let trial = self.trial.map_or(0, |t| t + 1);
        self.trial = Some(trial);
        // grown trial by trial: the simulation has checked the memory
        self.times.resize((trial + 1) * self.horizon, f64::NAN);
        self.iterations.resize((trial + 1) * self.horizon, 0);
        self.mpc.reset();
    }
}

/// Runs `trials` trials (default 1) of the plant `problem` (an
/// `ilqr.Problem`) under the controller `mpc` (reset before each), with the
/// plant's noise and an optional perturbation (N, n); returns `simulate`'s
/// dict plus `step_time` and `step_iterations` (trials, N) of the noisy
/// trials.
#[pyfunction]
#[pyo3(signature = (mpc, problem, trials=None, seed=None, perturbation=None))]
pub fn simulate_mpc<'py>(
    py: Python<'py>,
    mpc: &Bound<'py, PyMpc>,
    problem: &Bound<'py, PyAny>,
    trials: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    perturbation: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let plant = convert(problem)?.core;
    let (big_n, n, m) = (plant.horizon, plant.state_dim(), plant.control_dim());
    let controller = mpc.get();
    if (controller.n, controller.m) != (n, m) {
        return Err(PyValueError::new_err(format!(
            "mpc: the controller is for n = {}, m = {}, but the plant has n = {n}, m = {m}",
            controller.n, controller.m
        )));
    }
    let mut guard = controller.lock()?;
    let options = simulation_options(trials, seed, perturbation, big_n, n, 1)?;
    let trials = options.trials;
    let inner = &mut *guard;
    let mut interrupt = None;
    let outcome = py.detach(|| {
        let mut recording = Recording::new(inner, big_n);
        let sim = simulate_policy(&plant, &mut recording, &options);
        interrupt = recording.interrupt.take();
        let sim = sim?;
        let (times, iterations) = recording.into_records(trials);
        let (quiet, once) = noise_free(&plant, &options);
        let mut recording = Recording::new(inner, big_n);
        let nominal = simulate_policy(&quiet, &mut recording, &once);
        interrupt = recording.interrupt.take();
        Ok((sim, nominal?, times, iterations))
    });
    if let Some(e) = interrupt {
        // Ctrl-C: the controller is left mid-trial; start it afresh
        inner.reset();
        return Err(e);
    }
    let (sim, nominal, times, iterations) = outcome.py()?;
    let d = simulation_dict(py, sim, nominal)?;
    d.set_item(
        "step_time",
        PyArray1::from_vec(py, times).reshape([trials, big_n])?,
    )?;
    d.set_item(
        "step_iterations",
        PyArray1::from_vec(py, iterations).reshape([trials, big_n])?,
    )?;
    Ok(d)
}
