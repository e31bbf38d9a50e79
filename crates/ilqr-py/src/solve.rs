//! `solve`, `rollout` and `total_cost`: build a core problem from its
//! Python parts, run the core without the GIL, convert the result.

use std::str::FromStr;

use ilqr_core::{
    Bounds, Cost, Dynamics, Field, Integrator, IterationRecord, Method, Observer, ObserverAction,
    Options, PrintObserver, Problem, Solution, Solver,
};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyString};

use crate::classes::{
    PyContinuousDynamics, PyCost, PyDiscreteDynamics, PyLinearDynamics, PyQuadraticCost,
    SharedContinuous, SharedDynamics,
};
use crate::convert::{
    count, dense, fmt_shape, optional_real, real, shaped, vector, vector_or_scalar, CoreResultExt,
};
use crate::noise::shared_noise;
use crate::reach::PyHandCost;
use crate::type_name;

/// The core problem every Python problem becomes.
pub(crate) type CoreProblem = Problem<Box<dyn Dynamics + Send + Sync>, Box<dyn Cost + Send + Sync>>;

/// A problem's dynamics before discretisation.
pub(crate) enum Kind {
    Discrete(SharedDynamics),
    /// A continuous system and its number of positions (for semi-implicit Euler).
    Continuous(SharedContinuous, Option<usize>),
}

fn dynamics_kind(obj: &Bound<'_, PyAny>) -> PyResult<Kind> {
    if let Ok(d) = obj.cast::<PyLinearDynamics>() {
        return Ok(Kind::Discrete(d.get().inner.clone()));
    }
    if let Ok(d) = obj.cast::<PyDiscreteDynamics>() {
        return Ok(Kind::Discrete(d.get().inner.clone()));
    }
    if let Some((model, nq)) = crate::models::continuous(obj) {
        return Ok(Kind::Continuous(model, Some(nq)));
    }
    if let Ok(d) = obj.cast::<PyContinuousDynamics>() {
        let d = d.get();
        return Ok(Kind::Continuous(d.inner.clone(), d.nq()));
    }
    Err(PyTypeError::new_err(format!(
        "dynamics: expected LinearDynamics, DiscreteDynamics, ContinuousDynamics or a model \
         from ilqr.models, got {}",
        type_name(obj)
    )))
}

/// Discretizes continuous dynamics by the integrator named `integrator`
/// (default explicit Euler), parsed and built by the core's [`Integrator`].
fn discretize(
    sys: SharedContinuous,
    nq: Option<usize>,
    dt: Option<f64>,
    integrator: Option<&str>,
) -> PyResult<Box<dyn Dynamics + Send + Sync>> {
    let dt = dt.ok_or_else(|| {
        PyValueError::new_err("dt: continuous-time dynamics need a time step dt, got None")
    })?;
    let integrator = match integrator {
        Some(name) => Integrator::from_str(name).py()?,
        None => Integrator::default(),
    };
    // only semi-implicit Euler reads the number of positions
    let nq = match (integrator, nq) {
        (_, Some(nq)) => nq,
        (Integrator::SemiImplicitEuler, None) => {
            return Err(PyValueError::new_err(format!(
                "integrator: {:?} needs the number of positions; pass nq= to ContinuousDynamics",
                integrator.name()
            )))
        }
        (_, None) => 0,
    };
    Ok(Box::new(integrator.discretize(sys, dt, nq).py()?))
}

fn bound_side(obj: &Bound<'_, PyAny>, what: &str, m: usize, inf: f64) -> PyResult<Vec<f64>> {
    if obj.is_none() {
        Ok(vec![inf; m])
    } else {
        vector_or_scalar(obj, what, m)
    }
}

/// Builds the core problem from its Python parts.
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_problem<'py>(
    py: Python<'py>,
    dynamics: &Bound<'py, PyAny>,
    objective: &Bound<'py, PyAny>,
    x0: &Bound<'py, PyAny>,
    horizon: &Bound<'py, PyAny>,
    dt: Option<f64>,
    integrator: Option<&str>,
    bounds: Option<&Bound<'py, PyAny>>,
    noise: Option<&Bound<'py, PyAny>>,
) -> PyResult<CoreProblem> {
    // the number of steps of time-varying linear dynamics
    let steps = dynamics
        .cast::<PyLinearDynamics>()
        .ok()
        .and_then(|d| d.get().time_varying_steps);
    let dynamics: Box<dyn Dynamics + Send + Sync> = match dynamics_kind(dynamics)? {
        Kind::Discrete(d) => {
            if let Some(i) = integrator {
                return Err(PyValueError::new_err(format!(
                    "integrator: discrete-time dynamics are not integrated, got integrator={i:?}"
                )));
            }
            Box::new(d)
        }
        Kind::Continuous(c, nq) => discretize(c, nq, dt, integrator)?,
    };
    let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
    // the number of steps of a tracking reference
    let mut reference_steps = None;
    let cost: Box<dyn Cost + Send + Sync> = if let Ok(q) = objective.cast::<PyQuadraticCost>() {
        let q = q.get();
        if (q.n, q.m) != (n, m) {
            return Err(PyValueError::new_err(format!(
                "objective: the QuadraticCost is for n = {}, m = {}, but the dynamics have n = {n}, m = {m}",
                q.n, q.m
            )));
        }
        let cost = q.build(q.dt.or(dt).unwrap_or(1.0))?;
        reference_steps = cost.reference_steps();
        Box::new(cost)
    } else if let Ok(h) = objective.cast::<PyHandCost>() {
        let h = h.get();
        if h.state_dim() != n {
            return Err(PyValueError::new_err(format!(
                "objective: the HandCost is for n = {}, but the dynamics have n = {n}",
                h.state_dim()
            )));
        }
        Box::new(h.build(h.dt.or(dt).unwrap_or(1.0))?)
    } else if let Ok(c) = objective.cast::<PyCost>() {
        Box::new(c.get().inner.clone_ref(py))
    } else {
        return Err(PyTypeError::new_err(format!(
            "objective: expected QuadraticCost, HandCost or Cost, got {}",
            type_name(objective)
        )));
    };
    let x0 = vector(x0, "x0", Some(n))?;
    let horizon = count(horizon, "horizon")?;
    if let Some(steps) = steps {
        if steps != horizon {
            return Err(PyValueError::new_err(format!(
                "dynamics: the time-varying LinearDynamics has {steps} steps but horizon = \
                 {horizon}; the number of steps (the first axis of A, B and c) must equal the horizon"
            )));
        }
    }
    if let Some(steps) = reference_steps {
        if steps != horizon {
            return Err(PyValueError::new_err(format!(
                "objective: the QuadraticCost's reference x_ref has L = {steps} steps ({} rows) \
                 but horizon = {horizon}; x_ref must have horizon + 1 rows and u_ref horizon \
                 (shift_reference keeps L)",
                steps + 1
            )));
        }
    }
    let problem = Problem::new(dynamics, cost, x0, horizon).py()?;
    let problem = match noise.filter(|w| !w.is_none()) {
        None => problem,
        Some(w) => problem.with_shared_noise(shared_noise(w)?).py()?,
    };
    match bounds {
        None => Ok(problem),
        Some(b) if b.is_none() => Ok(problem),
        Some(b) => {
            let pair = |b: &Bound<'py, PyAny>| -> Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
                // any indexable of length 2 (tuple, list, array), not a string
                // or a mapping
                if b.is_instance_of::<PyString>()
                    || b.is_instance_of::<PyBytes>()
                    || b.is_instance_of::<PyDict>()
                    || b.len().ok()? != 2
                {
                    return None;
                }
                Some((b.get_item(0).ok()?, b.get_item(1).ok()?))
            };
            let (lo, hi) = pair(b).ok_or_else(|| {
                PyTypeError::new_err(format!(
                    "bounds: expected a pair (lower, upper) (a sequence of length 2), got {}",
                    type_name(b)
                ))
            })?;
            let lower = bound_side(&lo, "bounds.lower", m, f64::NEG_INFINITY)?;
            let upper = bound_side(&hi, "bounds.upper", m, f64::INFINITY)?;
            problem.with_bounds(Bounds::new(lower, upper).py()?).py()
        }
    }
}

/// A control sequence of shape (N, m), or (N,) when m is 1, flattened.
pub(crate) fn controls(
    obj: &Bound<'_, PyAny>,
    what: &str,
    horizon: usize,
    m: usize,
) -> PyResult<Vec<f64>> {
    let d = dense(obj, what)?;
    match d.shape.as_slice() {
        [r, c] if *r == horizon && *c == m => Ok(d.data),
        [r] if *r == horizon && m == 1 => Ok(d.data),
        s => Err(PyValueError::new_err(format!(
            "{what}: expected shape ({horizon}, {m}), got shape {}",
            fmt_shape(s)
        ))),
    }
}

/// A solve's initial controls as given: `u_init` (N, m), else the
/// problem's constant `initial_control`, else none (the solver's zeros).
pub(crate) enum Start {
    Controls(Vec<f64>),
    Constant(Vec<f64>),
    Default,
}

impl Start {
    pub(crate) fn parse(
        problem: &CoreProblem,
        u_init: Option<&Bound<'_, PyAny>>,
        initial_control: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let m = problem.control_dim();
        if let Some(u) = u_init.filter(|u| !u.is_none()) {
            return Ok(Start::Controls(controls(u, "u_init", problem.horizon, m)?));
        }
        match initial_control {
            Some(c) if !c.is_none() => {
                let c = vector_or_scalar(c, "initial_control", m)?;
                if let Some(v) = c.iter().find(|v| !v.is_finite()) {
                    return Err(PyValueError::new_err(format!(
                        "initial_control: must be finite, got {v}"
                    )));
                }
                Ok(Start::Constant(c))
            }
            _ => Ok(Start::Default),
        }
    }

    /// The controls; a constant is repeated over the horizon, which only a
    /// solver that has accepted the horizon (its memory check) should ask.
    pub(crate) fn controls(self, horizon: usize) -> Option<Vec<f64>> {
        match self {
            Start::Controls(u) => Some(u),
            Start::Constant(c) => Some(c.repeat(horizon)),
            Start::Default => None,
        }
    }
}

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

/// Checks for Ctrl-C, prints the verbose log and calls the user's callback,
/// each time attaching to the interpreter briefly. A Python error stops the
/// solve and is kept to be raised afterwards.
struct PyObserver {
    callback: Option<Py<PyAny>>,
    verbose: bool,
    error: Option<PyErr>,
}

impl PyObserver {
    fn observe_py(&self, py: Python<'_>, r: &IterationRecord) -> PyResult<ObserverAction> {
        py.check_signals()?;
        if self.verbose {
            let print = py.import("builtins")?.getattr("print")?;
            if r.iteration == 1 {
                print.call1((PrintObserver::header(),))?;
            }
            print.call1((PrintObserver::line(r),))?;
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

/// One iteration as a dict of every field of the core's record
/// ([`IterationRecord::fields`]): what `callback` receives.
fn record_dict<'py>(py: Python<'py>, r: &IterationRecord) -> PyResult<Bound<'py, PyDict>> {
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
    d.set_item("cost_history", PyArray1::from_slice(py, &s.cost_history))?;
    d.set_item("nit", s.iterations)?;
    d.set_item("success", s.status.is_converged())?;
    d.set_item("status", s.status.name())?;
    d.set_item("message", s.status.message())?;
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

/// Solves a problem; returns the result as a dict (wrapped by
/// `ilqr.OptimizeResult` on the Python side).
#[pyfunction]
#[pyo3(signature = (dynamics, objective, x0, horizon, dt=None, integrator=None, bounds=None,
                    noise=None, u_init=None, method="ilqr", max_iter=None, tol=None, callback=None,
                    verbose=false, options=None, initial_control=None))]
#[allow(clippy::too_many_arguments)]
pub fn solve<'py>(
    py: Python<'py>,
    dynamics: &Bound<'py, PyAny>,
    objective: &Bound<'py, PyAny>,
    x0: &Bound<'py, PyAny>,
    horizon: &Bound<'py, PyAny>,
    dt: Option<&Bound<'py, PyAny>>,
    integrator: Option<&str>,
    bounds: Option<&Bound<'py, PyAny>>,
    noise: Option<&Bound<'py, PyAny>>,
    u_init: Option<&Bound<'py, PyAny>>,
    method: &str,
    max_iter: Option<&Bound<'py, PyAny>>,
    tol: Option<&Bound<'py, PyAny>>,
    callback: Option<&Bound<'py, PyAny>>,
    verbose: bool,
    options: Option<&Bound<'py, PyDict>>,
    initial_control: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let dt = optional_real(dt, "dt")?;
    let problem = build_problem(
        py, dynamics, objective, x0, horizon, dt, integrator, bounds, noise,
    )?;
    let start = Start::parse(&problem, u_init, initial_control)?;
    let opts = self::options(method, max_iter, tol, options)?;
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
    let result = py.detach(|| {
        let mut solver = Solver::new(&problem)?;
        let u0 = start.controls(problem.horizon);
        solver.solve_with_observer(u0.as_deref(), &opts, &mut observer)
    });
    if let Some(e) = observer.error.take() {
        return Err(e);
    }
    solution_dict(py, &result.py()?)
}

/// Simulates the controls `u` open loop; returns the states (N + 1, n) and
/// the total cost.
#[pyfunction]
#[pyo3(signature = (u, dynamics, objective, x0, horizon, dt=None, integrator=None, bounds=None,
                    noise=None))]
#[allow(clippy::too_many_arguments)]
pub fn rollout<'py>(
    py: Python<'py>,
    u: &Bound<'py, PyAny>,
    dynamics: &Bound<'py, PyAny>,
    objective: &Bound<'py, PyAny>,
    x0: &Bound<'py, PyAny>,
    horizon: &Bound<'py, PyAny>,
    dt: Option<&Bound<'py, PyAny>>,
    integrator: Option<&str>,
    bounds: Option<&Bound<'py, PyAny>>,
    noise: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, f64)> {
    let dt = optional_real(dt, "dt")?;
    let problem = build_problem(
        py, dynamics, objective, x0, horizon, dt, integrator, bounds, noise,
    )?;
    let (big_n, n, m) = (problem.horizon, problem.state_dim(), problem.control_dim());
    let us = controls(u, "u", big_n, m)?;
    let r = py.detach(|| problem.rollout(&us)).py()?;
    Ok((
        PyArray1::from_vec(py, r.states).reshape([big_n + 1, n])?,
        r.cost,
    ))
}

/// The total cost of states `x` (N + 1, n) and controls `u` (N, m).
#[pyfunction]
#[pyo3(signature = (x, u, dynamics, objective, x0, horizon, dt=None, integrator=None,
                    bounds=None, noise=None))]
#[allow(clippy::too_many_arguments)]
pub fn total_cost<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
    dynamics: &Bound<'py, PyAny>,
    objective: &Bound<'py, PyAny>,
    x0: &Bound<'py, PyAny>,
    horizon: &Bound<'py, PyAny>,
    dt: Option<&Bound<'py, PyAny>>,
    integrator: Option<&str>,
    bounds: Option<&Bound<'py, PyAny>>,
    noise: Option<&Bound<'py, PyAny>>,
) -> PyResult<f64> {
    let dt = optional_real(dt, "dt")?;
    let problem = build_problem(
        py, dynamics, objective, x0, horizon, dt, integrator, bounds, noise,
    )?;
    let (big_n, n, m) = (problem.horizon, problem.state_dim(), problem.control_dim());
    let xs = shaped(x, "x", &[big_n + 1, n])?;
    let us = controls(u, "u", big_n, m)?;
    py.detach(|| problem.total_cost(&xs, &us)).py()
}
