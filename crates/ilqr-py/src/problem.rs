//! The one conversion of an `ilqr.Problem` into the core problem
//! ([`convert`]), and the controls a solve starts from ([`Start`]).
//!
//! `ilqr.Problem` is a plain Python class whose attributes users change
//! between solves; every function that takes a problem reads its attributes
//! here, when it is called, and checks each one, naming it.

use std::str::FromStr;
use std::sync::Arc;

use ilqr_core::constrained::Constraint;

use ilqr_core::{Bounds, Cost, Dynamics, Integrator, Problem};
use pyo3::exceptions::{PyAttributeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyString};

use crate::classes::{
    PyContinuousDynamics, PyCost, PyDiscreteDynamics, PyLinearDynamics, PyQuadraticCost,
    SharedDynamics,
};
use crate::compiled::{PyCompiledContinuous, PyCompiledCost, PyCompiledDiscrete};
use crate::constraints::core_constraints;
use crate::convert::{
    count, dense, fmt_shape, optional_real, vector, vector_or_scalar, CoreResultExt,
};
use crate::noise::shared_noise;
use crate::reach::PyHandCost;
use crate::stepped::{ContinuousModel, Stepped};
use crate::type_name;

/// The core problem every Python problem becomes.
pub(crate) type CoreProblem = Problem<Box<dyn Dynamics + Send + Sync>, Box<dyn Cost + Send + Sync>>;

/// An `ilqr.Problem` converted: the core problem, and the problem's
/// `initial_control` as given, read (by [`Start::parse`]) only by the calls
/// that start a solve from it.
pub(crate) struct Converted<'py> {
    pub core: CoreProblem,
    pub initial_control: Bound<'py, PyAny>,
    /// The problem's `constraints` (empty for None).
    pub constraints: Vec<Arc<dyn Constraint>>,
}

impl Converted<'_> {
    /// The problem for `caller`, which does not support constraints yet:
    /// an error naming `constraints` if it has any.
    pub(crate) fn unconstrained(self, caller: &str) -> PyResult<Self> {
        if self.constraints.is_empty() {
            Ok(self)
        } else {
            Err(PyValueError::new_err(format!(
                "constraints: {caller} does not support constraints yet; ilqr.solve does"
            )))
        }
    }
}

/// The attribute `name` of the problem `obj`; an object without it is not
/// a problem (a `TypeError` naming `problem`).
fn attribute<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    obj.getattr(name).map_err(|e| {
        if e.is_instance_of::<PyAttributeError>(obj.py()) {
            PyTypeError::new_err(format!(
                "problem: expected ilqr.Problem, got {} (it has no attribute {name:?})",
                type_name(obj)
            ))
        } else {
            e
        }
    })
}

/// Converts an `ilqr.Problem` (its attributes `dynamics`, `objective`,
/// `x0`, `horizon`, `dt`, `integrator`, `bounds`, `noise`,
/// `initial_control` and `constraints` as they are now) into the core
/// problem and its constraints. Every error names the attribute.
pub(crate) fn convert<'py>(problem: &Bound<'py, PyAny>) -> PyResult<Converted<'py>> {
    let get = |name| attribute(problem, name);
    let integrator = integrator_name(&get("integrator")?)?;
    let dt = optional_real(Some(&get("dt")?), "dt")?;
    let core = build(
        &get("dynamics")?,
        &get("objective")?,
        &get("x0")?,
        &get("horizon")?,
        dt,
        integrator.as_deref(),
        &get("bounds")?,
        &get("noise")?,
    )?;
    let constraints =
        core_constraints(&get("constraints")?, (core.state_dim(), core.control_dim()))?;
    Ok(Converted {
        core,
        initial_control: get("initial_control")?,
        constraints,
    })
}

/// An integrator's name, or `None` for None; another type is a `TypeError`
/// naming `integrator`. (The name itself is checked by the core's
/// [`Integrator::from_str`].)
pub(crate) fn integrator_name(obj: &Bound<'_, PyAny>) -> PyResult<Option<String>> {
    if obj.is_none() {
        return Ok(None);
    }
    let name = obj.cast::<PyString>().map_err(|_| {
        PyTypeError::new_err(format!(
            "integrator: expected a name (one of ilqr._ilqr.INTEGRATORS), got {}",
            type_name(obj)
        ))
    })?;
    Ok(Some(name.extract()?))
}

/// A problem's dynamics before discretisation.
enum Kind {
    Discrete(SharedDynamics),
    /// A continuous system and its number of positions (for semi-implicit Euler).
    Continuous(ContinuousModel, Option<usize>),
}

fn dynamics_kind(obj: &Bound<'_, PyAny>) -> PyResult<Kind> {
    if let Ok(d) = obj.cast::<PyLinearDynamics>() {
        return Ok(Kind::Discrete(d.get().inner.clone()));
    }
    if let Ok(d) = obj.cast::<PyDiscreteDynamics>() {
        return Ok(Kind::Discrete(d.get().inner.clone()));
    }
    if let Ok(d) = obj.cast::<PyCompiledDiscrete>() {
        return Ok(Kind::Discrete(d.get().inner.clone()));
    }
    if let Ok(d) = obj.cast::<PyCompiledContinuous>() {
        let d = d.get();
        return Ok(Kind::Continuous(d.model(), d.nq()));
    }
    if let Some((model, nq)) = crate::models::continuous(obj) {
        return Ok(Kind::Continuous(
            ContinuousModel::Invariant(model),
            Some(nq),
        ));
    }
    if let Ok(d) = obj.cast::<PyContinuousDynamics>() {
        let d = d.get();
        return Ok(Kind::Continuous(d.model(), d.nq()));
    }
    Err(PyTypeError::new_err(format!(
        "dynamics: expected LinearDynamics, DiscreteDynamics, ContinuousDynamics (or theirs \
         from ilqr.numba) or a model from ilqr.models, got {}",
        type_name(obj)
    )))
}

/// Discretizes continuous dynamics by the integrator named `integrator`
/// (default explicit Euler), parsed and built by the core's [`Integrator`].
fn discretize(
    sys: ContinuousModel,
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
    Ok(match sys {
        ContinuousModel::Invariant(sys) => Box::new(integrator.discretize(sys, dt, nq).py()?),
        ContinuousModel::Stepped(sys) => Box::new(Stepped::new(sys, integrator, dt, nq).py()?),
    })
}

/// The objective as a core cost for dynamics of `n` states and `m`
/// controls, with the number of steps of its tracking reference if it has
/// one.
fn objective(
    obj: &Bound<'_, PyAny>,
    (n, m): (usize, usize),
    dt: Option<f64>,
) -> PyResult<(Box<dyn Cost + Send + Sync>, Option<usize>)> {
    if let Ok(q) = obj.cast::<PyQuadraticCost>() {
        let q = q.get();
        if (q.n, q.m) != (n, m) {
            return Err(PyValueError::new_err(format!(
                "objective: the QuadraticCost is for n = {}, m = {}, but the dynamics have n = {n}, m = {m}",
                q.n, q.m
            )));
        }
        let cost = q.build(q.dt.or(dt).unwrap_or(1.0))?;
        let steps = cost.reference_steps();
        return Ok((Box::new(cost), steps));
    }
    if let Ok(h) = obj.cast::<PyHandCost>() {
        let h = h.get();
        if h.state_dim() != n {
            return Err(PyValueError::new_err(format!(
                "objective: the HandCost is for n = {}, but the dynamics have n = {n}",
                h.state_dim()
            )));
        }
        return Ok((Box::new(h.build(h.dt.or(dt).unwrap_or(1.0))?), None));
    }
    if let Ok(c) = obj.cast::<PyCost>() {
        return Ok((Box::new(c.get().build(obj.py(), n, m)), None));
    }
    if let Ok(c) = obj.cast::<PyCompiledCost>() {
        return Ok((Box::new(c.get().inner.clone()), None));
    }
    Err(PyTypeError::new_err(format!(
        "objective: expected QuadraticCost, HandCost or Cost (or ilqr.numba.Cost), got {}",
        type_name(obj)
    )))
}

/// The control bounds for `m` controls, or `None` for None, in one of three
/// forms: scipy's `Bounds` (any object with `lb` and `ub`); scipy's
/// sequence of m `(min, max)` pairs, one per control (None for an open
/// side), taken only for m ≠ 2, where it cannot be mistaken for the next
/// form; or the pair `(lower, upper)`, each side a scalar, an array (m,) or
/// None. For two controls a 2 × 2 input is `(lower, upper)`; where that
/// reading pins a control that the pair-per-control reading would leave a
/// range, it is an error saying so. A control pinned by `lower = upper` in
/// any form is warned about (a `UserWarning`).
fn bounds(obj: &Bound<'_, PyAny>, m: usize) -> PyResult<Option<Bounds>> {
    if obj.is_none() {
        return Ok(None);
    }
    let side = |obj: &Bound<'_, PyAny>, what: &str, inf: f64| {
        if obj.is_none() {
            return Ok(vec![inf; m]);
        }
        vector_or_scalar(obj, what, m).map_err(|e| {
            let py = obj.py();
            if e.is_instance_of::<PyValueError>(py) {
                PyValueError::new_err(format!(
                    "{} (bounds apply to the {m} control(s), not to the states)",
                    e.value(py)
                ))
            } else {
                e
            }
        })
    };
    let (lower, upper) = if obj.hasattr("lb")? && obj.hasattr("ub")? {
        let lower = side(&obj.getattr("lb")?, "bounds.lb", f64::NEG_INFINITY)?;
        (
            lower,
            side(&obj.getattr("ub")?, "bounds.ub", f64::INFINITY)?,
        )
    } else if let Some(per_control) = min_max_pairs(obj, m)? {
        per_control
    } else {
        let (lo, hi) = pair(obj).ok_or_else(|| {
            PyTypeError::new_err(format!(
                "bounds: expected (lower, upper), one (min, max) pair per control or \
                 scipy.optimize.Bounds, got {}",
                type_name(obj)
            ))
        })?;
        let lower = side(&lo, "bounds.lower", f64::NEG_INFINITY)?;
        let upper = side(&hi, "bounds.upper", f64::INFINITY)?;
        if m == 2 && pair(&lo).is_some() && pair(&hi).is_some() {
            check_two_by_two(&lower, &upper)?;
        }
        (lower, upper)
    };
    let pinned: Vec<usize> = (0..m)
        .filter(|&i| lower[i] == upper[i] && lower[i].is_finite())
        .collect();
    if !pinned.is_empty() {
        let msg = format!(
            "bounds: lower = upper pins control(s) {pinned:?} to {:?}; the solve will not \
             move them",
            pinned.iter().map(|&i| lower[i]).collect::<Vec<_>>()
        );
        let py = obj.py();
        PyErr::warn(
            py,
            &py.get_type::<pyo3::exceptions::PyUserWarning>(),
            &std::ffi::CString::new(msg).unwrap_or_default(),
            1,
        )?;
    }
    Ok(Some(Bounds::new(lower, upper).py()?))
}

/// `obj` as an indexable of length 2 (tuple, list, array), not a string or
/// a mapping.
fn pair<'py>(obj: &Bound<'py, PyAny>) -> Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    if obj.is_instance_of::<PyString>()
        || obj.is_instance_of::<PyBytes>()
        || obj.is_instance_of::<PyDict>()
        || obj.len().ok()? != 2
    {
        return None;
    }
    Some((obj.get_item(0).ok()?, obj.get_item(1).ok()?))
}

/// scipy's bounds form, one `(min, max)` pair per control (None for an open
/// side), if `obj` has it and m ≠ 2.
fn min_max_pairs(obj: &Bound<'_, PyAny>, m: usize) -> PyResult<Option<(Vec<f64>, Vec<f64>)>> {
    if m == 2
        || obj.is_instance_of::<PyString>()
        || obj.is_instance_of::<PyDict>()
        || obj.len().ok() != Some(m)
    {
        return Ok(None);
    }
    let mut pairs = Vec::with_capacity(m);
    for i in 0..m {
        match pair(&obj.get_item(i)?) {
            Some(p) => pairs.push(p),
            None => return Ok(None),
        }
    }
    let (mut lower, mut upper) = (Vec::with_capacity(m), Vec::with_capacity(m));
    for (i, (lo, hi)) in pairs.iter().enumerate() {
        let what = format!("bounds[{i}]");
        lower.push(optional_real(Some(lo), &what)?.unwrap_or(f64::NEG_INFINITY));
        upper.push(optional_real(Some(hi), &what)?.unwrap_or(f64::INFINITY));
    }
    Ok(Some((lower, upper)))
}

/// For two controls a 2 × 2 bounds reads as `(lower, upper)`: an error where
/// that pins a control (or inverts one) and scipy's reading, one
/// `(min, max)` pair per control, would give every control a range.
fn check_two_by_two(lower: &[f64], upper: &[f64]) -> PyResult<()> {
    let open = |lo: &[f64], hi: &[f64]| (0..2).all(|i| lo[i] < hi[i]);
    let (per_lo, per_hi) = ([lower[0], upper[0]], [lower[1], upper[1]]);
    if !open(lower, upper) && open(&per_lo, &per_hi) {
        return Err(PyValueError::new_err(format!(
            "bounds: for 2 controls a 2 × 2 bounds is read as (lower, upper), here lower = \
             {lower:?} and upper = {upper:?}, which pins or inverts a control; for one \
             (min, max) pair per control (scipy's form: control 0 in [{}, {}], control 1 in \
             [{}, {}]) pass scipy.optimize.Bounds(lb, ub) or (lower, upper) = ({per_lo:?}, \
             {per_hi:?})",
            per_lo[0], per_hi[0], per_lo[1], per_hi[1]
        )));
    }
    Ok(())
}

/// The core (discrete) dynamics of a problem's `dynamics`: as they are if
/// discrete, else discretised by `integrator` (default explicit Euler) with
/// the time step `dt`.
pub(crate) fn core_dynamics(
    dynamics: &Bound<'_, PyAny>,
    dt: Option<f64>,
    integrator: Option<&str>,
) -> PyResult<Box<dyn Dynamics + Send + Sync>> {
    Ok(match dynamics_kind(dynamics)? {
        Kind::Discrete(d) => {
            if let Some(i) = integrator {
                return Err(PyValueError::new_err(format!(
                    "integrator: discrete-time dynamics are not integrated, got integrator={i:?}"
                )));
            }
            Box::new(d)
        }
        Kind::Continuous(c, nq) => discretize(c, nq, dt, integrator)?,
    })
}

/// Builds the core problem from the problem's attributes.
#[allow(clippy::too_many_arguments)]
fn build(
    dynamics: &Bound<'_, PyAny>,
    objective: &Bound<'_, PyAny>,
    x0: &Bound<'_, PyAny>,
    horizon: &Bound<'_, PyAny>,
    dt: Option<f64>,
    integrator: Option<&str>,
    bounds: &Bound<'_, PyAny>,
    noise: &Bound<'_, PyAny>,
) -> PyResult<CoreProblem> {
    // the number of steps of time-varying linear dynamics
    let steps = dynamics
        .cast::<PyLinearDynamics>()
        .ok()
        .and_then(|d| d.get().time_varying_steps);
    let dynamics = core_dynamics(dynamics, dt, integrator)?;
    let (n, m) = (dynamics.state_dim(), dynamics.control_dim());
    let (cost, reference_steps) = self::objective(objective, (n, m), dt)?;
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
    let problem = if noise.is_none() {
        problem
    } else {
        problem.with_shared_noise(shared_noise(noise)?).py()?
    };
    match self::bounds(bounds, m)? {
        None => Ok(problem),
        Some(b) => problem.with_bounds(b).py(),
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
        problem: &Converted<'_>,
        u_init: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let m = problem.core.control_dim();
        if let Some(u) = u_init.filter(|u| !u.is_none()) {
            return Ok(Start::Controls(controls(
                u,
                "u_init",
                problem.core.horizon,
                m,
            )?));
        }
        let c = &problem.initial_control;
        if c.is_none() {
            return Ok(Start::Default);
        }
        let c = vector_or_scalar(c, "initial_control", m)?;
        if let Some(v) = c.iter().find(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "initial_control: must be finite, got {v}"
            )));
        }
        Ok(Start::Constant(c))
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
