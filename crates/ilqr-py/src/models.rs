//! The paper's models (crate `biomech-models`) as Python classes, and the
//! settings of its three problems as built by the Rust problem builders.
//!
//! Model parameters are keyword arguments named as the Rust parameter
//! fields, read, shown and listed through the `FIELDS` tables of
//! `biomech-models` (`PendulumParams`, `ArmParams`, `MuscleParams`,
//! `TensionParams`); any not given keeps its `docs/models.md` default (see
//! `params`).

use std::sync::Arc;

use biomech_models::{
    ArmParams, BiomechError, Integrator, MuscleArm, MuscleArmReach, MuscleParams, Param, Pendulum,
    PendulumParams, PendulumSwingUp, TensionParams, TorqueArm, TorqueArmReach, MUSCLES,
};
use ilqr_core::{ContinuousDynamics, Discretized, Dynamics, Problem, QuadraticCost};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::pyclass_init::PyClassInitializer;
use pyo3::types::{PyBytes, PyDict, PyString, PyTuple};
use pyo3::PyClass;

use crate::classes::SharedContinuous;
use crate::convert::{core_err, real, shaped, vector, CoreResultExt};

pub(crate) fn bio_err(e: BiomechError) -> PyErr {
    match e {
        BiomechError::Core(e) => core_err(e),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn unexpected(model: &str, key: &str) -> PyErr {
    PyTypeError::new_err(format!(
        "{model}() got an unexpected keyword argument {key:?}; see {model}().params for the parameters"
    ))
}

/// Sets the parameter `key` of `p` if `table` has it (a number or an array
/// of the parameter's shape); `false` if it has not.
fn set_param<P>(table: &[Param<P>], p: &mut P, key: &str, v: &Bound<'_, PyAny>) -> PyResult<bool> {
    let Some(field) = table.iter().find(|f| f.name() == key) else {
        return Ok(false);
    };
    let values = if field.shape().is_empty() {
        vec![real(v, key)?]
    } else {
        shaped(v, key, field.shape())?
    };
    field.set(p, &values).map_err(bio_err)?;
    Ok(true)
}

/// Sets every keyword of `params`, each from the first table that has it.
fn set_params(
    model: &str,
    params: Option<&Bound<'_, PyDict>>,
    mut set: impl FnMut(&str, &Bound<'_, PyAny>) -> PyResult<bool>,
) -> PyResult<()> {
    for (k, v) in params.into_iter().flat_map(|d| d.iter()) {
        let key: String = k.extract()?;
        if !set(&key, &v)? {
            return Err(unexpected(model, &key));
        }
    }
    Ok(())
}

/// Adds the parameters of `table` to `d`: a number as a float, a vector
/// as a list, an array of more dimensions as a numpy array.
fn put_params<P>(d: &Bound<'_, PyDict>, table: &[Param<P>], p: &P) -> PyResult<()> {
    let py = d.py();
    for field in table {
        let values = field.get(p);
        match (field.shape(), values.as_slice()) {
            ([], [x]) => d.set_item(field.name(), *x)?,
            ([_], _) => d.set_item(field.name(), values)?,
            (shape, _) => {
                d.set_item(field.name(), PyArray1::from_vec(py, values).reshape(shape)?)?
            }
        }
    }
    Ok(())
}

/// `(copyreg.__newobj_ex__, (type(obj), (), params))`: pickle rebuilds a
/// model by calling its class with the parameters as keywords.
fn reduce<'py>(
    obj: &Bound<'py, PyAny>,
    params: Bound<'py, PyDict>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
    let py = obj.py();
    let newobj = py.import("copyreg")?.getattr("__newobj_ex__")?;
    let args = (obj.get_type(), PyTuple::empty(py), params).into_pyobject(py)?;
    Ok((newobj, args))
}

fn repr_of(name: &str, d: &Bound<'_, PyDict>) -> PyResult<String> {
    let parts: PyResult<Vec<String>> = d
        .iter()
        .map(|(k, v)| Ok(format!("{}={}", k.str()?, v.repr()?)))
        .collect();
    Ok(format!("{name}({})", parts?.join(", ")))
}

/// The model `new(p)` of the parameters `p` of one table, each keyword of
/// `params` setting one of them (the others keep their defaults).
fn from_table<P: Default, M>(
    class: &str,
    params: Option<&Bound<'_, PyDict>>,
    table: &[Param<P>],
    new: impl FnOnce(P) -> Result<M, BiomechError>,
) -> PyResult<M> {
    let mut p = P::default();
    set_params(class, params, |key, v| set_param(table, &mut p, key, v))?;
    new(p).map_err(bio_err)
}

/// A model of `biomech-models` with its parameters as keywords.
pub(crate) trait ParamModel: Sized {
    /// The number of positions (for semi-implicit Euler).
    const NQ: usize;
    /// The model of the keywords `params` (each a parameter of its
    /// `FIELDS` tables; any not given keeps its default) of the class
    /// `class`.
    fn from_params(class: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self>;
    /// Adds its parameters to `d`.
    fn put_params(&self, d: &Bound<'_, PyDict>) -> PyResult<()>;
}

impl ParamModel for Pendulum {
    const NQ: usize = 1;
    fn from_params(class: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        from_table(class, params, &PendulumParams::FIELDS, Pendulum::new)
    }
    fn put_params(&self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        put_params(d, &PendulumParams::FIELDS, self.params())
    }
}

impl ParamModel for TorqueArm {
    const NQ: usize = 2;
    fn from_params(class: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        from_table(class, params, &ArmParams::FIELDS, TorqueArm::new)
    }
    fn put_params(&self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        put_params(d, &ArmParams::FIELDS, self.params())
    }
}

impl ParamModel for MuscleArm {
    const NQ: usize = 2;
    fn from_params(class: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let (mut arm, mut muscles) = (ArmParams::default(), MuscleParams::default());
        set_params(class, params, |key, v| {
            Ok(set_param(&ArmParams::FIELDS, &mut arm, key, v)?
                || set_param(&MuscleParams::FIELDS, &mut muscles, key, v)?
                || set_param(&TensionParams::FIELDS, &mut muscles.tension, key, v)?)
        })?;
        MuscleArm::new(arm, muscles).map_err(bio_err)
    }
    fn put_params(&self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        let muscles = self.muscle_params();
        put_params(d, &ArmParams::FIELDS, self.arm_params())?;
        put_params(d, &MuscleParams::FIELDS, muscles)?;
        put_params(d, &TensionParams::FIELDS, &muscles.tension)
    }
}

/// `ẋ = f(x, u)` of `model` at one point, for Python (`x` (n,), `u` (m,)).
fn derivative_at<'py, D: ContinuousDynamics + ?Sized>(
    py: Python<'py>,
    model: &D,
    x: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (n, m) = (model.state_dim(), model.control_dim());
    let (x, u) = (vector(x, "x", Some(n))?, vector(u, "u", Some(m))?);
    let mut xdot = vec![0.0; n];
    model
        .derivative(&x, &u, &mut xdot)
        .map_err(ilqr_core::Error::from)
        .py()?;
    Ok(PyArray1::from_vec(py, xdot))
}

/// The Jacobians `∂f/∂x` (n, n) and `∂f/∂u` (n, m) of `model` at one point
/// (the model's exact ones), for Python.
#[allow(clippy::type_complexity)]
fn jacobians_at<'py, D: ContinuousDynamics + ?Sized>(
    py: Python<'py>,
    model: &D,
    x: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
    let (n, m) = (model.state_dim(), model.control_dim());
    let (x, u) = (vector(x, "x", Some(n))?, vector(u, "u", Some(m))?);
    let (mut fx, mut fu) = (vec![0.0; n * n], vec![0.0; n * m]);
    model
        .jacobians(&x, &u, &mut fx, &mut fu)
        .map_err(ilqr_core::Error::from)
        .py()?;
    Ok((
        PyArray1::from_vec(py, fx).reshape([n, n])?,
        PyArray1::from_vec(py, fu).reshape([n, m])?,
    ))
}

/// The hand position (x, y) of a planar chain at joint angles `q` (one per
/// segment), from its forward kinematics: the end of the last segment.
fn hand_at<'py>(
    py: Python<'py>,
    chain: &biomech_models::chain::ChainParams,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = vector(q, "q", Some(chain.segment_count()))?;
    let points = chain.forward_kinematics(&q);
    let hand = points.last().copied().unwrap_or([0.0, 0.0]);
    Ok(PyArray1::from_vec(py, hand.to_vec()))
}

/// The 2-link arms' link geometry.
trait ArmModel {
    fn arm(&self) -> &ArmParams;
}

impl ArmModel for TorqueArm {
    fn arm(&self) -> &ArmParams {
        self.params()
    }
}

impl ArmModel for MuscleArm {
    fn arm(&self) -> &ArmParams {
        self.arm_params()
    }
}

/// The Python class of a [`ParamModel`]: built from keywords, showing and
/// pickling its parameters. (pyo3 classes cannot be generic: one macro
/// writes the three.)
macro_rules! model_class {
    ($(#[$doc:meta])* $class:ident = $name:literal, $model:ty $(, $arm:ident)?) => {
        $(#[$doc])*
        #[pyclass(frozen, name = $name, module = "ilqr._ilqr")]
        pub struct $class {
            pub(crate) model: Arc<$model>,
        }

        impl From<Arc<$model>> for $class {
            fn from(model: Arc<$model>) -> Self {
                Self { model }
            }
        }

        impl $class {
            /// The model as continuous dynamics, with its number of positions.
            fn continuous(&self) -> (SharedContinuous, usize) {
                (self.model.clone(), <$model as ParamModel>::NQ)
            }
        }

        #[pymethods]
        impl $class {
            #[new]
            #[pyo3(signature = (**params))]
            fn new(params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
                Ok(Self {
                    model: Arc::new(<$model as ParamModel>::from_params($name, params)?),
                })
            }
            /// The parameters, as a dict.
            #[getter]
            fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                let d = PyDict::new(py);
                self.model.put_params(&d)?;
                Ok(d)
            }
            /// State dimension n.
            #[getter]
            fn state_dim(&self) -> usize {
                ContinuousDynamics::state_dim(&*self.model)
            }
            /// Control dimension m.
            #[getter]
            fn control_dim(&self) -> usize {
                ContinuousDynamics::control_dim(&*self.model)
            }
            /// Pickling: rebuilt from its parameters (`copyreg.__newobj_ex__(cls,
            /// (), params)`, that is the class called with the parameters as
            /// keywords).
            fn __reduce__<'py>(
                slf: &Bound<'py, Self>,
            ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
                reduce(slf.as_any(), slf.get().params(slf.py())?)
            }
            fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
                repr_of($name, &self.params(py)?)
            }
            /// `ẋ = f(x, u)` at one state `x` (n,) and control `u` (m,).
            fn derivative<'py>(
                &self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
                u: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                derivative_at(py, &*self.model, x, u)
            }
            /// The exact Jacobians `(∂f/∂x (n, n), ∂f/∂u (n, m))` at `x`, `u`.
            #[allow(clippy::type_complexity)]
            fn jacobians<'py>(
                &self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
                u: &Bound<'py, PyAny>,
            ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
                jacobians_at(py, &*self.model, x, u)
            }
            $(
            /// The hand position (x, y) at the joint angles `q` (2,):
            /// shoulder at the origin, angles as in the state.
            fn hand_position<'py>(
                &self,
                py: Python<'py>,
                q: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let q = vector(q, "q", Some(2))?;
                let hand = <$model as $arm>::arm(&self.model)
                    .forward_kinematics([q[0], q[1]])
                    .hand;
                Ok(PyArray1::from_vec(py, hand.to_vec()))
            }
            )?
        }
    };
}

model_class! {
    /// The inverted pendulum of eq. (33–34), θ from upright; keywords `mass`,
    /// `length`, `gravity`, `friction` (defaults 1, 1, 9.8, 0.01); 2 states,
    /// 1 control.
    PyPendulum = "Pendulum", Pendulum
}

model_class! {
    /// The torque-controlled 2-link arm of eq. (20–27); keywords `mass`,
    /// `length`, `com`, `inertia` (pairs) and `friction` (2 × 2); 4 states,
    /// 2 controls.
    PyTorqueArm = "TorqueArm", TorqueArm, ArmModel
}

model_class! {
    /// The 2-link arm with 6 muscles of eq. (30–31): the `TorqueArm` keywords
    /// plus the muscle parameters and the tension-curve constants (see
    /// `ilqr.models`; names and values: `MuscleArm().params`); 10 states,
    /// 6 controls.
    PyMuscleArm = "MuscleArm", MuscleArm, ArmModel
}

/// The model classes as continuous dynamics with their number of positions.
/// A planar chain of 1–3 segments, torque- or muscle-driven, from a model
/// file's JSON text (`biomech_models::model_file`; see `ilqr.models.from_file`).
#[pyclass(frozen, name = "ChainModel", module = "ilqr._ilqr")]
pub struct PyChainModel {
    pub(crate) model: Arc<biomech_models::Model>,
    /// The JSON text it was built from (for pickling).
    json: String,
    name: Option<String>,
    muscles: Vec<String>,
}

#[pymethods]
impl PyChainModel {
    /// The model of a model file's JSON text, or of its bytes (UTF-8, a
    /// byte-order mark skipped); errors name the field.
    #[staticmethod]
    fn from_json(text: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text: String = if let Ok(s) = text.cast::<PyString>() {
            s.to_cow()?.into_owned()
        } else if let Ok(b) = text.cast::<PyBytes>() {
            biomech_models::ModelFile::decode(b.as_bytes())
                .map_err(bio_err)?
                .to_owned()
        } else {
            return Err(PyTypeError::new_err(format!(
                "text: expected a str or bytes, got {}",
                text.get_type().name()?
            )));
        };
        let file = biomech_models::ModelFile::from_json(&text).map_err(bio_err)?;
        let model = file.build().map_err(bio_err)?;
        Ok(Self {
            model: Arc::new(model),
            json: text,
            name: file.name.clone(),
            muscles: file.muscles.iter().map(|m| m.name.clone()).collect(),
        })
    }
    /// State dimension: 2 per joint, plus one activation per muscle.
    #[getter]
    fn state_dim(&self) -> usize {
        ilqr_core::ContinuousDynamics::state_dim(&*self.model)
    }
    /// Control dimension: the joint torques, or one neural input per muscle.
    #[getter]
    fn control_dim(&self) -> usize {
        ilqr_core::ContinuousDynamics::control_dim(&*self.model)
    }
    /// Number of joints (segments).
    #[getter]
    fn joints(&self) -> usize {
        self.model.joints()
    }
    /// The segment lengths (m), proximal first.
    #[getter]
    fn lengths(&self) -> Vec<f64> {
        self.model.lengths()
    }
    /// The muscles' names, in state and control order (empty: torque-driven).
    #[getter]
    fn muscles(&self) -> Vec<String> {
        self.muscles.clone()
    }
    /// The file's name field.
    #[getter]
    fn name(&self) -> Option<String> {
        self.name.clone()
    }
    /// `ẋ = f(x, u)` at one state `x` (n,) and control `u` (m,).
    fn derivative<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        derivative_at(py, &*self.model, x, u)
    }
    /// The exact Jacobians `(∂f/∂x (n, n), ∂f/∂u (n, m))` at `x`, `u`.
    #[allow(clippy::type_complexity)]
    fn jacobians<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        jacobians_at(py, &*self.model, x, u)
    }
    /// The hand position (x, y), the end of the last segment, at the joint
    /// angles `q` (one per joint): shoulder at the origin.
    fn hand_position<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let chain = match &*self.model {
            biomech_models::Model::Torques(c) => c.params(),
            biomech_models::Model::Muscles(m) => &m.params().chain,
        };
        hand_at(py, chain, q)
    }
    /// Pickling: rebuilt from its JSON text.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let build = slf.get_type().getattr("from_json")?;
        Ok((build, PyTuple::new(slf.py(), [slf.get().json.as_str()])?))
    }
    fn __repr__(&self) -> String {
        format!(
            "ChainModel(name={:?}, joints={}, muscles={:?})",
            self.name.as_deref().unwrap_or(""),
            self.model.joints(),
            self.muscles
        )
    }
}

pub(crate) fn continuous(obj: &Bound<'_, PyAny>) -> Option<(SharedContinuous, usize)> {
    if let Ok(m) = obj.cast::<PyChainModel>() {
        let m = m.get();
        return Some((m.model.clone(), m.model.joints()));
    }
    if let Ok(m) = obj.cast::<PyPendulum>() {
        return Some(m.get().continuous());
    }
    if let Ok(m) = obj.cast::<PyTorqueArm>() {
        return Some(m.get().continuous());
    }
    if let Ok(m) = obj.cast::<PyMuscleArm>() {
        return Some(m.get().continuous());
    }
    None
}

/// The parts of a built Rust problem, for the Python problem helpers.
fn parts<'py, D: Dynamics>(
    py: Python<'py>,
    problem: &Problem<D, QuadraticCost>,
    model: Bound<'py, PyAny>,
    integrator: Integrator,
    initial_control: Vec<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let c = &problem.cost;
    let (n, m) = (c.state_dim(), c.control_dim());
    let d = PyDict::new(py);
    d.set_item("dynamics", model)?;
    d.set_item("Q", PyArray1::from_slice(py, c.q()).reshape([n, n])?)?;
    d.set_item("R", PyArray1::from_slice(py, c.r()).reshape([m, m])?)?;
    d.set_item("Qf", PyArray1::from_slice(py, c.qf()).reshape([n, n])?)?;
    d.set_item("x_target", PyArray1::from_slice(py, c.x_target()))?;
    d.set_item("dt", c.dt())?;
    d.set_item("x0", PyArray1::from_slice(py, &problem.x0))?;
    d.set_item("horizon", problem.horizon)?;
    d.set_item("integrator", integrator.name())?;
    d.set_item("initial_control", PyArray1::from_vec(py, initial_control))?;
    set_bounds(&d, problem.bounds.as_ref())?;
    Ok(d)
}

/// `d["bounds"]`: `(lower, upper)` arrays, or None when unbounded (as the
/// problem dicts of `paper_problem` and `chain_reach` give them).
pub(crate) fn set_bounds(
    d: &Bound<'_, PyDict>,
    bounds: Option<&ilqr_core::Bounds>,
) -> PyResult<()> {
    let py = d.py();
    match bounds {
        Some(b) => d.set_item(
            "bounds",
            (
                PyArray1::from_slice(py, b.lower()),
                PyArray1::from_slice(py, b.upper()),
            ),
        ),
        None => d.set_item("bounds", py.None()),
    }
}

/// The names of the paper's problems (those of `ilqr.problems`).
pub(crate) const PAPER_PROBLEMS: [&str; 3] =
    ["pendulum_swing_up", "torque_arm_reach", "muscle_arm_reach"];

/// The error for a name not in [`PAPER_PROBLEMS`].
pub(crate) fn unknown_problem(name: &str) -> PyErr {
    let known: Vec<String> = PAPER_PROBLEMS.iter().map(|n| format!("{n:?}")).collect();
    PyValueError::new_err(format!(
        "name: unknown problem {name:?}; expected one of {}",
        known.join(", ")
    ))
}

/// The settings of one of the paper's problems, with its model as the
/// Python class `C`.
fn paper<'py, M: Clone, C>(
    py: Python<'py>,
    problem: &Problem<Discretized<M>, QuadraticCost>,
    integrator: Integrator,
    initial_control: Vec<f64>,
) -> PyResult<Bound<'py, PyDict>>
where
    Discretized<M>: Dynamics,
    C: PyClass + From<Arc<M>> + Into<PyClassInitializer<C>>,
{
    let model = Bound::new(py, C::from(Arc::new(problem.dynamics.system().clone())))?;
    parts(py, problem, model.into_any(), integrator, initial_control)
}

/// The settings of one of the paper's problems, as the Rust builders
/// (`PendulumSwingUp`, `TorqueArmReach`, `MuscleArmReach`) make them.
#[pyfunction]
pub fn paper_problem<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    match name {
        "pendulum_swing_up" => {
            let s = PendulumSwingUp::default();
            let p = s.problem().map_err(bio_err)?;
            paper::<_, PyPendulum>(py, &p, s.integrator, vec![s.initial_control])
        }
        "torque_arm_reach" => {
            let s = TorqueArmReach::default();
            let p = s.problem().map_err(bio_err)?;
            paper::<_, PyTorqueArm>(py, &p, s.integrator, s.initial_control.to_vec())
        }
        "muscle_arm_reach" => {
            let s = MuscleArmReach::default();
            let p = s.problem().map_err(bio_err)?;
            paper::<_, PyMuscleArm>(py, &p, s.integrator, vec![s.initial_control; MUSCLES])
        }
        _ => Err(unknown_problem(name)),
    }
}
