//! Reaches of models from data (`biomech_models::reach`): the settings of a
//! `ChainReach` as the Rust builder makes them (`chain_reach`, behind
//! `ilqr.problems.chain_reach`), and its hand-position cost as the class
//! `HandCost`.

use std::str::FromStr;

use biomech_models::reach::{
    ChainReach, HandCost, ReachCost, Target, DEFAULT_HAND_WEIGHT, DEFAULT_R,
};
use ilqr_core::{ContinuousDynamics, Integrator};
use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::classes::PyQuadraticCost;
use crate::convert::{count, optional_real, real, vector, CoreResultExt};
use crate::models::{bio_err, set_bounds, PyChainModel};
use crate::problem::integrator_name;
use crate::type_name;

/// The hand-position cost of a reach (the Rust `biomech_models::reach::HandCost`):
/// `½ w_h |p(θ(T)) − p*|² + ½ w_v |θ̇(T)|²` terminal and `dt · ½ r |u|²` per
/// step, `p(θ) = Σ_q l_q (cos φ_q, sin φ_q)` (`φ_q = θ_1 + … + θ_q`, shoulder
/// at the origin) the end of a chain of segments of `lengths`, in states
/// `(θ (k), θ̇ (k), …)` of dimension `state_dim`; exact derivatives.
///
/// `hand_weight`, `terminal_velocity_weight` and `r` default to `ChainReach`'s
/// (100, 0, 1e-4); `dt=None` takes the problem's time step.
#[pyclass(frozen, name = "HandCost", module = "ilqr._ilqr")]
pub struct PyHandCost {
    /// The time step it keeps (None: the problem's).
    pub(crate) dt: Option<f64>,
    /// The core cost, with running weight `dt` (1 if None), validated.
    core: HandCost,
}

impl PyHandCost {
    /// The core cost with running weight `dt`.
    pub(crate) fn build(&self, dt: f64) -> PyResult<HandCost> {
        let c = &self.core;
        if c.dt() == dt {
            return Ok(c.clone());
        }
        HandCost::new(
            c.lengths().to_vec(),
            c.target(),
            c.hand_weight(),
            c.terminal_velocity_weight(),
            c.r(),
            dt,
            c.state_dim(),
        )
        .map_err(bio_err)
    }
}

/// An optional argument, None as missing.
fn given<'a, 'py>(obj: Option<&'a Bound<'py, PyAny>>) -> Option<&'a Bound<'py, PyAny>> {
    obj.filter(|o| !o.is_none())
}

/// `obj` as a real number named `what`, or `default` if missing or None.
fn real_or(obj: Option<&Bound<'_, PyAny>>, what: &str, default: f64) -> PyResult<f64> {
    Ok(optional_real(obj, what)?.unwrap_or(default))
}

/// A 2-vector of finite numbers.
pub(crate) fn point(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 2]> {
    let v = vector(obj, what, Some(2))?;
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what}: must be finite, got {x}"
        )));
    }
    Ok([v[0], v[1]])
}

#[pymethods]
impl PyHandCost {
    #[new]
    #[pyo3(signature = (lengths, target, state_dim, hand_weight=None, terminal_velocity_weight=None,
                        r=None, dt=None))]
    fn new(
        lengths: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        state_dim: &Bound<'_, PyAny>,
        hand_weight: Option<&Bound<'_, PyAny>>,
        terminal_velocity_weight: Option<&Bound<'_, PyAny>>,
        r: Option<&Bound<'_, PyAny>>,
        dt: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let lengths = vector(lengths, "lengths", None)?;
        let target = point(target, "target")?;
        let state_dim = count(state_dim, "state_dim")?;
        let hand_weight = real_or(hand_weight, "hand_weight", DEFAULT_HAND_WEIGHT)?;
        let velocity = real_or(terminal_velocity_weight, "terminal_velocity_weight", 0.0)?;
        let r = real_or(r, "r", DEFAULT_R)?;
        let dt = optional_real(dt, "dt")?;
        let core = HandCost::new(
            lengths,
            target,
            hand_weight,
            velocity,
            r,
            dt.unwrap_or(1.0),
            state_dim,
        )
        .map_err(bio_err)?;
        Ok(Self { dt, core })
    }

    /// Pickling: the class and `(lengths, target, state_dim, hand_weight,
    /// terminal_velocity_weight, r, dt)`.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let (py, h) = (slf.py(), slf.get());
        let c = &h.core;
        let args = (
            c.lengths().to_vec(),
            c.target().to_vec(),
            c.state_dim(),
            c.hand_weight(),
            c.terminal_velocity_weight(),
            c.r(),
            h.dt,
        );
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
    }

    /// Segment lengths l (k,), proximal first.
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.core.lengths())
    }
    /// Hand target p* (2,).
    #[getter]
    fn target<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.core.target())
    }
    /// Weight w_h of the hand term.
    #[getter]
    fn hand_weight(&self) -> f64 {
        self.core.hand_weight()
    }
    /// Terminal weight w_v on the joint velocities.
    #[getter]
    fn terminal_velocity_weight(&self) -> f64 {
        self.core.terminal_velocity_weight()
    }
    /// Control weight r.
    #[getter]
    fn r(&self) -> f64 {
        self.core.r()
    }
    /// Time step weighting the running part, or None (the problem's).
    #[getter]
    fn dt(&self) -> Option<f64> {
        self.dt
    }
    /// Number of joints k (segments).
    #[getter]
    fn joints(&self) -> usize {
        self.core.lengths().len()
    }
    /// State dimension n.
    #[getter]
    pub(crate) fn state_dim(&self) -> usize {
        self.core.state_dim()
    }
    fn __repr__(&self) -> String {
        let c = &self.core;
        let dt = self
            .dt
            .map(|d| format!("{d:?}"))
            .unwrap_or_else(|| "None".into());
        format!(
            "HandCost(lengths={:?}, target={:?}, state_dim={}, hand_weight={:?}, \
             terminal_velocity_weight={:?}, r={:?}, dt={dt})",
            c.lengths(),
            c.target(),
            c.state_dim(),
            c.hand_weight(),
            c.terminal_velocity_weight(),
            c.r(),
        )
    }
}

/// The settings of a reach of a model from data, as the Rust `ChainReach`
/// makes them (its defaults and its validation, errors naming the argument):
/// a dict of `dynamics` (the model), `objective` (a `QuadraticCost` for a
/// joint-angle `target`, a `HandCost` for a `hand` position; both with
/// `dt=None`, the problem's), `x0`, `horizon`, `dt`, `integrator`, `bounds`
/// and `initial_control`. Exactly one of `target` and `hand`; a setting
/// that is None keeps `ChainReach::new`'s default.
#[pyfunction]
#[pyo3(signature = (model, theta0, target=None, hand=None, dt=None, horizon=None, r=None,
                    hand_weight=None, terminal_velocity_weight=None, integrator=None,
                    initial_control=None))]
#[allow(clippy::too_many_arguments)]
pub fn chain_reach<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    theta0: &Bound<'py, PyAny>,
    target: Option<&Bound<'py, PyAny>>,
    hand: Option<&Bound<'py, PyAny>>,
    dt: Option<&Bound<'py, PyAny>>,
    horizon: Option<&Bound<'py, PyAny>>,
    r: Option<&Bound<'py, PyAny>>,
    hand_weight: Option<&Bound<'py, PyAny>>,
    terminal_velocity_weight: Option<&Bound<'py, PyAny>>,
    integrator: Option<&Bound<'py, PyAny>>,
    initial_control: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let chain = model.cast::<PyChainModel>().map_err(|_| {
        PyTypeError::new_err(format!(
            "model: expected a ChainModel (ilqr.models.from_file or from_dict), got {}",
            type_name(model)
        ))
    })?;
    let theta0 = vector(theta0, "theta0", None)?;
    let goal = match (given(target), given(hand)) {
        (Some(t), None) => Target::Angles(vector(t, "target", None)?),
        (None, Some(h)) => Target::Hand(point(h, "hand")?),
        (Some(_), Some(_)) => {
            return Err(PyTypeError::new_err(
                "target, hand: give exactly one of target (joint angles) and hand (a hand \
                 position), got both",
            ))
        }
        (None, None) => {
            return Err(PyTypeError::new_err(
                "target, hand: give exactly one of target (joint angles) and hand (a hand \
                 position), got neither",
            ))
        }
    };
    let mut setup = ChainReach::new((*chain.get().model).clone(), theta0, goal);
    setup.dt = real_or(dt, "dt", setup.dt)?;
    if let Some(h) = given(horizon) {
        setup.horizon = count(h, "horizon")?;
    }
    setup.r = real_or(r, "r", setup.r)?;
    setup.hand_weight = real_or(hand_weight, "hand_weight", setup.hand_weight)?;
    setup.terminal_velocity_weight = real_or(
        terminal_velocity_weight,
        "terminal_velocity_weight",
        setup.terminal_velocity_weight,
    )?;
    if let Some(name) = integrator.map(integrator_name).transpose()?.flatten() {
        setup.integrator = Integrator::from_str(&name).py()?;
    }
    if let Some(c) = given(initial_control) {
        let c = real(c, "initial_control")?;
        if !c.is_finite() {
            return Err(PyValueError::new_err(format!(
                "initial_control: must be finite, got {c}"
            )));
        }
        setup.initial_control = c;
    }
    let problem = setup.problem().map_err(bio_err)?;
    let objective = match &problem.cost {
        ReachCost::Angles(c) => {
            Bound::new(py, PyQuadraticCost::from_core(c.clone(), None))?.into_any()
        }
        ReachCost::Hand(c) => Bound::new(
            py,
            PyHandCost {
                dt: None,
                core: c.clone(),
            },
        )?
        .into_any(),
    };
    let m = setup.model.control_dim();
    let d = PyDict::new(py);
    d.set_item("dynamics", model)?;
    d.set_item("objective", objective)?;
    d.set_item("x0", PyArray1::from_slice(py, &problem.x0))?;
    d.set_item("horizon", problem.horizon)?;
    d.set_item("dt", setup.dt)?;
    d.set_item("integrator", setup.integrator.name())?;
    d.set_item(
        "initial_control",
        PyArray1::from_vec(py, vec![setup.initial_control; m]),
    )?;
    set_bounds(&d, problem.bounds.as_ref())?;
    Ok(d)
}
