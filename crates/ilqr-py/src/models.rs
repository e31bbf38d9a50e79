//! The paper's models (crate `biomech-models`) as Python classes, and the
//! settings of its three problems as built by the Rust problem builders.
//!
//! Model parameters are keyword arguments named as the Rust parameter
//! fields; any not given keeps its `MODELS.md` default (see `params`).

use std::str::FromStr;
use std::sync::Arc;

use biomech_models::{
    ArmParams, BiomechError, Integrator, MomentArm, MuscleArm, MuscleArmReach, MuscleParams,
    Pendulum, PendulumParams, PendulumSwingUp, TorqueArm, TorqueArmReach, MUSCLES,
};
use ilqr_core::{Cost, Dynamics, Method, Options, Problem, QuadraticCost, Solver};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::classes::SharedContinuous;
use crate::convert::{core_err, shaped, CoreResultExt};
use crate::solve::solution_dict;
use crate::type_name;

fn bio_err(e: BiomechError) -> PyErr {
    match e {
        BiomechError::Core(e) => core_err(e),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn float(v: &Bound<'_, PyAny>, what: &str) -> PyResult<f64> {
    v.extract().map_err(|_| {
        PyTypeError::new_err(format!("{what}: expected a number, got {}", type_name(v)))
    })
}

fn fixed<const K: usize>(v: &Bound<'_, PyAny>, what: &str, shape: &[usize]) -> PyResult<[f64; K]> {
    let data = shaped(v, what, shape)?;
    data.try_into()
        .map_err(|_| PyValueError::new_err(format!("{what}: expected {K} values")))
}

fn unexpected(model: &str, key: &str) -> PyErr {
    PyTypeError::new_err(format!(
        "{model}() got an unexpected keyword argument {key:?}; see {model}().params for the parameters"
    ))
}

fn set_pendulum(p: &mut PendulumParams, key: &str, v: &Bound<'_, PyAny>) -> PyResult<bool> {
    match key {
        "mass" => p.mass = float(v, key)?,
        "length" => p.length = float(v, key)?,
        "gravity" => p.gravity = float(v, key)?,
        "friction" => p.friction = float(v, key)?,
        _ => return Ok(false),
    }
    Ok(true)
}

fn pendulum_dict<'py>(py: Python<'py>, p: &PendulumParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("mass", p.mass)?;
    d.set_item("length", p.length)?;
    d.set_item("gravity", p.gravity)?;
    d.set_item("friction", p.friction)?;
    Ok(d)
}

fn set_arm(p: &mut ArmParams, key: &str, v: &Bound<'_, PyAny>) -> PyResult<bool> {
    match key {
        "mass" => p.mass = fixed(v, key, &[2])?,
        "length" => p.length = fixed(v, key, &[2])?,
        "com" => p.com = fixed(v, key, &[2])?,
        "inertia" => p.inertia = fixed(v, key, &[2])?,
        "friction" => p.friction = fixed(v, key, &[2, 2])?,
        _ => return Ok(false),
    }
    Ok(true)
}

fn arm_dict<'py>(py: Python<'py>, p: &ArmParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("mass", p.mass.to_vec())?;
    d.set_item("length", p.length.to_vec())?;
    d.set_item("com", p.com.to_vec())?;
    d.set_item("inertia", p.inertia.to_vec())?;
    d.set_item(
        "friction",
        PyArray1::from_slice(py, &p.friction).reshape([2, 2])?,
    )?;
    Ok(d)
}

fn set_muscles(p: &mut MuscleParams, key: &str, v: &Bound<'_, PyAny>) -> PyResult<bool> {
    let t = &mut p.tension;
    match key {
        "moment_arms" => {
            let a: [f64; MUSCLES * 6] = fixed(v, key, &[MUSCLES, 2, 3])?;
            for (i, arms) in p.moment_arms.iter_mut().enumerate() {
                for (j, arm) in arms.iter_mut().enumerate() {
                    let o = (i * 2 + j) * 3;
                    *arm = MomentArm {
                        a: a[o],
                        b: a[o + 1],
                        c: a[o + 2],
                    };
                }
            }
        }
        "pcsa" => p.pcsa = fixed(v, key, &[MUSCLES])?,
        "specific_tension" => p.specific_tension = float(v, key)?,
        "length_at_min" => p.length_at_min = fixed(v, key, &[MUSCLES])?,
        "length_at_max" => p.length_at_max = fixed(v, key, &[MUSCLES])?,
        "joint_min" => p.joint_min = fixed(v, key, &[2])?,
        "joint_max" => p.joint_max = fixed(v, key, &[2])?,
        "t_act" => p.t_act = float(v, key)?,
        "t_deact" => p.t_deact = float(v, key)?,
        "af" => t.af = float(v, key)?,
        "nf0" => t.nf0 = float(v, key)?,
        "nf1" => t.nf1 = float(v, key)?,
        "fl_beta" => t.fl_beta = float(v, key)?,
        "fl_omega" => t.fl_omega = float(v, key)?,
        "fl_rho" => t.fl_rho = float(v, key)?,
        "vmax" => t.vmax = float(v, key)?,
        "cv0" => t.cv0 = float(v, key)?,
        "cv1" => t.cv1 = float(v, key)?,
        "bv" => t.bv = float(v, key)?,
        "av0" => t.av0 = float(v, key)?,
        "av1" => t.av1 = float(v, key)?,
        "av2" => t.av2 = float(v, key)?,
        "fp_scale" => t.fp_scale = float(v, key)?,
        "fp_offset" => t.fp_offset = float(v, key)?,
        "fp_slope" => t.fp_slope = float(v, key)?,
        _ => return Ok(false),
    }
    Ok(true)
}

fn muscle_dict<'py>(py: Python<'py>, d: &Bound<'py, PyDict>, p: &MuscleParams) -> PyResult<()> {
    let arms: Vec<f64> = p
        .moment_arms
        .iter()
        .flat_map(|m| m.iter().flat_map(|a| [a.a, a.b, a.c]))
        .collect();
    d.set_item(
        "moment_arms",
        PyArray1::from_vec(py, arms).reshape([MUSCLES, 2, 3])?,
    )?;
    d.set_item("pcsa", p.pcsa.to_vec())?;
    d.set_item("specific_tension", p.specific_tension)?;
    d.set_item("length_at_min", p.length_at_min.to_vec())?;
    d.set_item("length_at_max", p.length_at_max.to_vec())?;
    d.set_item("joint_min", p.joint_min.to_vec())?;
    d.set_item("joint_max", p.joint_max.to_vec())?;
    d.set_item("t_act", p.t_act)?;
    d.set_item("t_deact", p.t_deact)?;
    let t = &p.tension;
    for (k, v) in [
        ("af", t.af),
        ("nf0", t.nf0),
        ("nf1", t.nf1),
        ("fl_beta", t.fl_beta),
        ("fl_omega", t.fl_omega),
        ("fl_rho", t.fl_rho),
        ("vmax", t.vmax),
        ("cv0", t.cv0),
        ("cv1", t.cv1),
        ("bv", t.bv),
        ("av0", t.av0),
        ("av1", t.av1),
        ("av2", t.av2),
        ("fp_scale", t.fp_scale),
        ("fp_offset", t.fp_offset),
        ("fp_slope", t.fp_slope),
    ] {
        d.set_item(k, v)?;
    }
    Ok(())
}

fn repr_of(name: &str, d: &Bound<'_, PyDict>) -> PyResult<String> {
    let parts: PyResult<Vec<String>> = d
        .iter()
        .map(|(k, v)| Ok(format!("{}={}", k.str()?, v.repr()?)))
        .collect();
    Ok(format!("{name}({})", parts?.join(", ")))
}

/// The inverted pendulum of eq. (33–34), θ from upright; keywords `mass`,
/// `length`, `gravity`, `friction` (defaults 1, 1, 9.8, 0.01).
#[pyclass(frozen, name = "Pendulum", module = "ilqr._ilqr")]
pub struct PyPendulum {
    pub(crate) model: Arc<Pendulum>,
}

#[pymethods]
impl PyPendulum {
    #[new]
    #[pyo3(signature = (**params))]
    fn new(params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut p = PendulumParams::default();
        for (k, v) in params.into_iter().flat_map(|d| d.iter()) {
            let key: String = k.extract()?;
            if !set_pendulum(&mut p, &key, &v)? {
                return Err(unexpected("Pendulum", &key));
            }
        }
        Ok(Self {
            model: Arc::new(Pendulum::new(p).map_err(bio_err)?),
        })
    }
    /// The parameters, as a dict.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        pendulum_dict(py, self.model.params())
    }
    /// State dimension (2).
    #[getter]
    fn state_dim(&self) -> usize {
        2
    }
    /// Control dimension (1).
    #[getter]
    fn control_dim(&self) -> usize {
        1
    }
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        repr_of("Pendulum", &self.params(py)?)
    }
}

/// The torque-controlled 2-link arm of eq. (20–27); keywords `mass`,
/// `length`, `com`, `inertia` (pairs) and `friction` (2 × 2).
#[pyclass(frozen, name = "TorqueArm", module = "ilqr._ilqr")]
pub struct PyTorqueArm {
    pub(crate) model: Arc<TorqueArm>,
}

#[pymethods]
impl PyTorqueArm {
    #[new]
    #[pyo3(signature = (**params))]
    fn new(params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut p = ArmParams::default();
        for (k, v) in params.into_iter().flat_map(|d| d.iter()) {
            let key: String = k.extract()?;
            if !set_arm(&mut p, &key, &v)? {
                return Err(unexpected("TorqueArm", &key));
            }
        }
        Ok(Self {
            model: Arc::new(TorqueArm::new(p).map_err(bio_err)?),
        })
    }
    /// The parameters, as a dict.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        arm_dict(py, self.model.params())
    }
    /// State dimension (4).
    #[getter]
    fn state_dim(&self) -> usize {
        4
    }
    /// Control dimension (2).
    #[getter]
    fn control_dim(&self) -> usize {
        2
    }
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        repr_of("TorqueArm", &self.params(py)?)
    }
}

/// The 2-link arm with 6 muscles of eq. (30–31): the `TorqueArm` keywords
/// plus the muscle parameters (`moment_arms` (6, 2, 3) of `(a, b, c)`,
/// `pcsa`, `specific_tension`, `length_at_min`, `length_at_max`,
/// `joint_min`, `joint_max`, `t_act`, `t_deact`) and the tension-curve
/// constants (`af`, `nf0`, `nf1`, `fl_beta`, `fl_omega`, `fl_rho`, `vmax`,
/// `cv0`, `cv1`, `bv`, `av0`, `av1`, `av2`, `fp_scale`, `fp_offset`,
/// `fp_slope`).
#[pyclass(frozen, name = "MuscleArm", module = "ilqr._ilqr")]
pub struct PyMuscleArm {
    pub(crate) model: Arc<MuscleArm>,
}

#[pymethods]
impl PyMuscleArm {
    #[new]
    #[pyo3(signature = (**params))]
    fn new(params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let (mut arm, mut muscles) = (ArmParams::default(), MuscleParams::default());
        for (k, v) in params.into_iter().flat_map(|d| d.iter()) {
            let key: String = k.extract()?;
            if !set_arm(&mut arm, &key, &v)? && !set_muscles(&mut muscles, &key, &v)? {
                return Err(unexpected("MuscleArm", &key));
            }
        }
        Ok(Self {
            model: Arc::new(MuscleArm::new(arm, muscles).map_err(bio_err)?),
        })
    }
    /// The parameters, as a dict.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = arm_dict(py, self.model.arm_params())?;
        muscle_dict(py, &d, self.model.muscle_params())?;
        Ok(d)
    }
    /// State dimension (10).
    #[getter]
    fn state_dim(&self) -> usize {
        10
    }
    /// Control dimension (6).
    #[getter]
    fn control_dim(&self) -> usize {
        MUSCLES
    }
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        repr_of("MuscleArm", &self.params(py)?)
    }
}

/// The model classes as continuous dynamics with their number of positions.
pub(crate) fn continuous(obj: &Bound<'_, PyAny>) -> Option<(SharedContinuous, usize)> {
    if let Ok(m) = obj.cast::<PyPendulum>() {
        return Some((m.get().model.clone(), 1));
    }
    if let Ok(m) = obj.cast::<PyTorqueArm>() {
        return Some((m.get().model.clone(), 2));
    }
    if let Ok(m) = obj.cast::<PyMuscleArm>() {
        return Some((m.get().model.clone(), 2));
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
    match &problem.bounds {
        Some(b) => d.set_item(
            "bounds",
            (
                PyArray1::from_slice(py, b.lower()),
                PyArray1::from_slice(py, b.upper()),
            ),
        )?,
        None => d.set_item("bounds", py.None())?,
    }
    Ok(d)
}

/// The settings of one of the paper's problems, as the Rust builders
/// (`PendulumSwingUp`, `TorqueArmReach`, `MuscleArmReach`) make them.
#[pyfunction]
pub fn paper_problem<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    match name {
        "pendulum_swing_up" => {
            let s = PendulumSwingUp::default();
            let p = s.problem().map_err(bio_err)?;
            let model = Bound::new(
                py,
                PyPendulum {
                    model: Arc::new(*p.dynamics.system()),
                },
            )?;
            parts(
                py,
                &p,
                model.into_any(),
                s.integrator,
                vec![s.initial_control],
            )
        }
        "torque_arm_reach" => {
            let s = TorqueArmReach::default();
            let p = s.problem().map_err(bio_err)?;
            let model = Bound::new(
                py,
                PyTorqueArm {
                    model: Arc::new(*p.dynamics.system()),
                },
            )?;
            parts(
                py,
                &p,
                model.into_any(),
                s.integrator,
                s.initial_control.to_vec(),
            )
        }
        "muscle_arm_reach" => {
            let s = MuscleArmReach::default();
            let p = s.problem().map_err(bio_err)?;
            let model = Bound::new(
                py,
                PyMuscleArm {
                    model: Arc::new(*p.dynamics.system()),
                },
            )?;
            parts(
                py,
                &p,
                model.into_any(),
                s.integrator,
                vec![s.initial_control; MUSCLES],
            )
        }
        _ => Err(PyValueError::new_err(format!(
            "name: unknown problem {name:?}; expected \"pendulum_swing_up\", \
             \"torque_arm_reach\" or \"muscle_arm_reach\""
        ))),
    }
}

fn solve_native<D: Dynamics + Sync, C: Cost + Sync>(
    py: Python<'_>,
    p: &Problem<D, C>,
    u: &[f64],
    method: &str,
) -> PyResult<ilqr_core::Solution> {
    let opts = Options {
        method: Method::from_str(method).py()?,
        ..Options::default()
    };
    py.detach(|| Solver::new(p)?.solve(Some(u), &opts)).py()
}

/// Solves one of the paper's problems entirely in Rust, with the Rust
/// builder's problem and initial controls and default options: the reference
/// the Python path is tested against.
#[pyfunction]
#[pyo3(signature = (name, method="ilqr"))]
pub fn reference_solve<'py>(
    py: Python<'py>,
    name: &str,
    method: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let sol = match name {
        "pendulum_swing_up" => {
            let s = PendulumSwingUp::default();
            solve_native(
                py,
                &s.problem().map_err(bio_err)?,
                &s.initial_controls(),
                method,
            )?
        }
        "torque_arm_reach" => {
            let s = TorqueArmReach::default();
            solve_native(
                py,
                &s.problem().map_err(bio_err)?,
                &s.initial_controls(),
                method,
            )?
        }
        "muscle_arm_reach" => {
            let s = MuscleArmReach::default();
            solve_native(
                py,
                &s.problem().map_err(bio_err)?,
                &s.initial_controls(),
                method,
            )?
        }
        _ => {
            return Err(PyValueError::new_err(format!(
                "name: unknown problem {name:?}"
            )))
        }
    };
    solution_dict(py, &sol)
}
