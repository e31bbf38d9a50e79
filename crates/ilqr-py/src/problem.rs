//! The conversion of a Python problem's parts into the core problem
//! ([`build_problem`]), and the controls a solve starts from ([`Start`]).

use std::str::FromStr;

use ilqr_core::{Bounds, Cost, Dynamics, Integrator, Problem};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyString};

use crate::classes::{
    PyContinuousDynamics, PyCost, PyDiscreteDynamics, PyLinearDynamics, PyQuadraticCost,
    SharedContinuous, SharedDynamics,
};
use crate::convert::{count, dense, fmt_shape, vector, vector_or_scalar, CoreResultExt};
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
