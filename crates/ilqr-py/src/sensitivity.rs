//! `vjp` and `jvp`: the core's sensitivities ([`ilqr_core::sensitivity`])
//! of a problem at a solve's result, with the problem's parameters by
//! name: `x0`, the `QuadraticCost`'s `cost.Q`, `cost.R`, `cost.Qf`,
//! `cost.x_target` (or `cost.x_ref`, `cost.u_ref`), the `HandCost`'s
//! `cost.target`, `cost.hand_weight`, `cost.terminal_velocity_weight`,
//! `cost.r`, `cost.lengths` (exact), the `LinearDynamics`' `dynamics.A`,
//! `dynamics.B`, `dynamics.c`, the parameter tables of a built-in pendulum,
//! torque arm or muscle arm (`dynamics.mass`, `dynamics.moment_arms`, ...)
//! and the physical parameters of a chain model from a model file
//! (`dynamics.mass`, `dynamics.inertia`, `dynamics.max_force`, ..., named as
//! the file names them; `biomech_models::sensitivity::chain_parameters`),
//! and the `params` of `DiscreteDynamics`/`ContinuousDynamics` callables
//! (`dynamics.params`, `f(x, u, params)`), the models' and the callables'
//! by central differences of the rebuilt dynamics. Other parts (cost
//! callables, compiled models) contribute no parameters.

use std::str::FromStr;

use biomech_models::sensitivity::{chain_parameters, muscle_arm_parameters, table_parameters};
use biomech_models::{ArmParams, Integrator, MuscleArm, Pendulum, PendulumParams, TorqueArm};
use ilqr_core::sensitivity::{Block, FiniteDifferences, Parameters, Sensitivity};
use ilqr_core::{Dynamics, Error, ModelError, Status};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::classes::{PyContinuousDynamics, PyDiscreteDynamics, PyLinearDynamics, PyQuadraticCost};
use crate::convert::{optional_real, shaped, vector, CoreResultExt};
use crate::models::{PyChainModel, PyMuscleArm, PyPendulum, PyTorqueArm};
use crate::problem::{convert, core_dynamics, integrator_name, CoreProblem};
use crate::reach::PyHandCost;

/// A part of the problem with parameters, and the prefix of their names.
type Part = (&'static str, Box<dyn Parameters + Send + Sync>);

/// The parts of a problem with parameters, and the names and shapes of all
/// its parameters (`x0` first).
struct Parts {
    parts: Vec<Part>,
    names: Vec<(String, Vec<usize>)>,
}

impl Parts {
    /// Adds `part` under `prefix`, its parameters named `prefix.block`.
    fn push(&mut self, prefix: &'static str, part: Box<dyn Parameters + Send + Sync>) {
        for block in part.blocks() {
            self.names
                .push((format!("{prefix}.{}", block.name), block.shape.clone()));
        }
        self.parts.push((prefix, part));
    }

    /// Adds the model parameters `table` (differenced) as `dynamics`, only
    /// the blocks `select` names when it is given.
    fn push_table<F, D>(
        &mut self,
        table: FiniteDifferences<F>,
        select: Option<&[String]>,
    ) -> PyResult<()>
    where
        F: Fn(&[f64]) -> Result<D, Error> + Send + Sync + 'static,
        D: Dynamics + 'static,
    {
        let Some(select) = select else {
            self.push("dynamics", Box::new(table));
            return Ok(());
        };
        for block in table.blocks() {
            self.names
                .push((format!("dynamics.{}", block.name), block.shape.clone()));
        }
        let local: Vec<&str> = select
            .iter()
            .filter_map(|name| name.strip_prefix("dynamics."))
            .filter(|name| table.blocks().iter().any(|b| b.name == *name))
            .collect();
        self.parts
            .push(("dynamics", Box::new(table.only(&local).py()?)));
        Ok(())
    }

    /// Checks that every name of `keys` is a parameter, naming the
    /// parameters otherwise.
    fn check(&self, what: &str, keys: &[String]) -> PyResult<()> {
        match keys
            .iter()
            .find(|k| !self.names.iter().any(|(n, _)| n == *k))
        {
            None => Ok(()),
            Some(key) => Err(PyValueError::new_err(format!(
                "{what}: {key:?} is not a parameter of this problem; its parameters are {}",
                self.names
                    .iter()
                    .map(|(name, _)| format!("{name:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
        }
    }
}

/// The parts of `problem` with parameters: its cost if a `QuadraticCost` or
/// a `HandCost`, its dynamics if a `LinearDynamics`, a built-in pendulum,
/// torque arm or muscle arm, or a chain model from a model file; a model's
/// parameters differenced in the blocks `select` names only, when it is
/// given.
fn parts(problem: &Bound<'_, PyAny>, n: usize, select: Option<&[String]>) -> PyResult<Parts> {
    let mut parts = Parts {
        parts: Vec::new(),
        names: vec![("x0".to_string(), vec![n])],
    };
    let objective = problem.getattr("objective")?;
    let dt = optional_real(Some(&problem.getattr("dt")?), "dt")?;
    if let Ok(q) = objective.cast::<PyQuadraticCost>() {
        let q = q.get();
        parts.push("cost", Box::new(q.build(q.dt.or(dt).unwrap_or(1.0))?));
    } else if let Ok(h) = objective.cast::<PyHandCost>() {
        // the running weight the problem's conversion gives it
        let h = h.get();
        parts.push("cost", Box::new(h.build(h.dt.or(dt).unwrap_or(1.0))?));
    }
    let dynamics = problem.getattr("dynamics")?;
    if let Ok(d) = dynamics.cast::<PyLinearDynamics>() {
        parts.push("dynamics", Box::new((*d.get().inner).clone()));
        return Ok(parts);
    }
    let integrator = || -> PyResult<(Integrator, f64)> {
        let integrator = match integrator_name(&problem.getattr("integrator")?)? {
            Some(name) => Integrator::from_str(&name).py()?,
            None => Integrator::default(),
        };
        let dt = dt.ok_or_else(|| PyValueError::new_err("dt: continuous dynamics need dt"))?;
        Ok((integrator, dt))
    };
    if let Ok(p) = dynamics.cast::<PyPendulum>() {
        let (integrator, dt) = integrator()?;
        let table = table_parameters(&PendulumParams::FIELDS, p.get().model.params(), move |p| {
            let model = Pendulum::new(*p).map_err(ModelError::from)?;
            integrator.discretize(model, dt, 1)
        })
        .py()?;
        parts.push_table(table, select)?;
    } else if let Ok(a) = dynamics.cast::<PyTorqueArm>() {
        let (integrator, dt) = integrator()?;
        let table = table_parameters(&ArmParams::FIELDS, a.get().model.params(), move |p| {
            let model = TorqueArm::new(*p).map_err(ModelError::from)?;
            integrator.discretize(model, dt, 2)
        })
        .py()?;
        parts.push_table(table, select)?;
    } else if let Ok(a) = dynamics.cast::<PyMuscleArm>() {
        let (integrator, dt) = integrator()?;
        let model = &a.get().model;
        let table =
            muscle_arm_parameters(model.arm_params(), model.muscle_params(), move |a, m| {
                let model = MuscleArm::new(*a, *m).map_err(ModelError::from)?;
                integrator.discretize(model, dt, 2)
            })
            .py()?;
        parts.push_table(table, select)?;
    } else if let Ok(c) = dynamics.cast::<PyChainModel>() {
        let (integrator, dt) = integrator()?;
        let model = &c.get().model;
        // discretised as the problem's conversion does: nq = the joints
        let joints = model.joints();
        let table = chain_parameters(model, move |m| integrator.discretize(m, dt, joints)).py()?;
        parts.push_table(table, select)?;
    } else if let Some(values) = callable_params(&dynamics)? {
        let exact = dynamics.getattr("param_derivatives")?;
        if exact.is_none() {
            let table = callable_parameters(problem, &dynamics, values, dt)?;
            parts.push_table(table, select)?;
        } else {
            // the step the derivatives differentiate: discrete, or the problem's integrator
            let (integrator, dt, nq) = match dynamics.cast::<PyContinuousDynamics>() {
                Ok(c) => {
                    let (integrator, dt) = integrator()?;
                    (integrator.name().to_string(), dt, c.get().nq().unwrap_or(0))
                }
                Err(_) => ("discrete".to_string(), dt.unwrap_or(1.0), 0),
            };
            let part = ExactCallable {
                derivatives: exact.unbind(),
                params: values,
                dt,
                integrator,
                nq,
            };
            parts.push("dynamics", Box::new(part));
        }
    }
    Ok(parts)
}

/// The parameter vector of callable dynamics (`DiscreteDynamics` or
/// `ContinuousDynamics` with `params`), if they have one.
fn callable_params(dynamics: &Bound<'_, PyAny>) -> PyResult<Option<Vec<f64>>> {
    let callable = dynamics.cast::<PyDiscreteDynamics>().is_ok()
        || dynamics.cast::<PyContinuousDynamics>().is_ok();
    if !callable {
        return Ok(None);
    }
    let params = dynamics.getattr("params")?;
    if params.is_none() {
        return Ok(None);
    }
    Ok(Some(vector(&params, "dynamics.params", None)?))
}

/// The parameters `params` of callable dynamics given with their exact
/// derivatives (`param_derivatives`, an object with `vjp` and `jvp` methods
/// of the discretised step, as `ilqr.jax` gives), called with every knot at
/// once and the problem's time step, integrator (`"discrete"` for discrete
/// dynamics) and number of positions.
struct ExactCallable {
    derivatives: Py<PyAny>,
    params: Vec<f64>,
    dt: f64,
    integrator: String,
    nq: usize,
}

impl ExactCallable {
    /// The knots' states, controls and the costates after each step, as
    /// (N, n), (N, m), (N, n) arrays.
    fn knots<'py>(
        py: Python<'py>,
        at: &Sensitivity,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (n, m, big_n) = (at.state_dim(), at.control_dim(), at.horizon());
        let (mut xs, mut us, mut lam) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..big_n {
            xs.extend_from_slice(at.x(k));
            us.extend_from_slice(at.u(k));
            lam.extend_from_slice(at.costate(k + 1));
        }
        Ok((
            array(py, &xs, &[big_n, n])?,
            array(py, &us, &[big_n, m])?,
            array(py, &lam, &[big_n, n])?,
        ))
    }

    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let kw = PyDict::new(py);
        kw.set_item("dt", self.dt)?;
        kw.set_item("integrator", &self.integrator)?;
        kw.set_item("nq", self.nq)?;
        Ok(kw)
    }
}

impl Parameters for ExactCallable {
    fn blocks(&self) -> Vec<Block> {
        vec![Block::new("params", &[self.params.len()])]
    }

    fn vjp(
        &self,
        at: &Sensitivity,
        adjoint: &ilqr_core::sensitivity::Adjoint,
        grad: &mut [f64],
    ) -> Result<(), Error> {
        let (n, m, big_n) = (at.state_dim(), at.control_dim(), at.horizon());
        Python::attach(|py| -> PyResult<()> {
            let (xs, us, lam) = Self::knots(py, at)?;
            let w = array(py, &adjoint.costates[n..(big_n + 1) * n], &[big_n, n])?;
            let ax = array(py, &adjoint.dx[..big_n * n], &[big_n, n])?;
            let au = array(py, &adjoint.du, &[big_n, m])?;
            let p = PyArray1::from_slice(py, &self.params);
            let r = self.derivatives.bind(py).call_method(
                "vjp",
                (xs, us, lam, w, ax, au, p),
                Some(&self.kwargs(py)?),
            )?;
            let g = vector(&r, "param_derivatives.vjp", Some(self.params.len()))?;
            for (a, b) in grad.iter_mut().zip(g) {
                *a += b;
            }
            Ok(())
        })
        .map_err(|e| Error::Model(ModelError::new(e)))
    }

    fn jvp(
        &self,
        at: &Sensitivity,
        dp: &[f64],
        terms: &mut ilqr_core::sensitivity::TangentTerms,
    ) -> Result<(), Error> {
        let (n, m, big_n) = (at.state_dim(), at.control_dim(), at.horizon());
        Python::attach(|py| -> PyResult<()> {
            let (xs, us, lam) = Self::knots(py, at)?;
            let p = PyArray1::from_slice(py, &self.params);
            let d = PyArray1::from_slice(py, dp);
            let r = self.derivatives.bind(py).call_method(
                "jvp",
                (xs, us, lam, p, d),
                Some(&self.kwargs(py)?),
            )?;
            let (c, q, u): (Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>) = r.extract()?;
            let c = shaped(&c, "param_derivatives.jvp: c", &[big_n, n])?;
            let q = shaped(&q, "param_derivatives.jvp: q", &[big_n, n])?;
            let u = shaped(&u, "param_derivatives.jvp: r", &[big_n, m])?;
            for (t, v) in terms.c.iter_mut().zip(&c) {
                *t += v;
            }
            for (t, v) in terms.q.iter_mut().zip(&q) {
                *t += v;
            }
            for (t, v) in terms.r.iter_mut().zip(&u) {
                *t += v;
            }
            Ok(())
        })
        .map_err(|e| Error::Model(ModelError::new(e)))
    }
}

/// The parameters `values` of callable dynamics, `dynamics.params`, by
/// central differences of the dynamics rebuilt with perturbed values (the
/// class called with the arguments it pickles with, the parameters
/// replaced) and discretised as the problem's conversion does.
// the builder's type is an opaque closure: no alias can name it
#[allow(clippy::type_complexity)]
fn callable_parameters(
    problem: &Bound<'_, PyAny>,
    dynamics: &Bound<'_, PyAny>,
    values: Vec<f64>,
    dt: Option<f64>,
) -> PyResult<FiniteDifferences<impl Fn(&[f64]) -> Result<Box<dyn Dynamics + Send + Sync>, Error>>>
{
    let integrator = integrator_name(&problem.getattr("integrator")?)?;
    let (class, args): (Py<PyAny>, Vec<Py<PyAny>>) =
        dynamics.call_method0("__reduce__")?.extract()?;
    let blocks = vec![Block::new("params", &[values.len()])];
    FiniteDifferences::new(blocks, values, move |p: &[f64]| {
        Python::attach(|py| -> PyResult<Box<dyn Dynamics + Send + Sync>> {
            let mut args: Vec<Bound<'_, PyAny>> = args.iter().map(|a| a.bind(py).clone()).collect();
            // params are the classes' argument before param_derivatives, the last
            let at = args.len().saturating_sub(2);
            if let Some(params) = args.get_mut(at) {
                *params = PyArray1::from_slice(py, p).into_any();
            }
            let rebuilt = class.bind(py).call1(PyTuple::new(py, args)?)?;
            core_dynamics(&rebuilt, dt, integrator.as_deref())
        })
        .map_err(|e| Error::Model(ModelError::new(e)))
    })
    .py()
}

/// The sensitivity of the converted problem at the result's `x`, `u`, `status`.
fn sensitivity(
    core: &CoreProblem,
    x: &Bound<'_, PyAny>,
    u: &Bound<'_, PyAny>,
    status: &str,
) -> PyResult<Sensitivity> {
    let (big_n, n, m) = (core.horizon, core.state_dim(), core.control_dim());
    let status = Status::from_str(status).py()?;
    let xs = shaped(x, "result.x", &[big_n + 1, n])?;
    let us = shaped(u, "result.u", &[big_n, m])?;
    Sensitivity::from_trajectory(core, &xs, &us, status).py()
}

/// An array of `values` in `shape`.
fn array<'py>(py: Python<'py>, values: &[f64], shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_slice(py, values)
        .reshape(shape.to_vec())?
        .into_any())
}

/// The gradients of `⟨x_bar, x*⟩ + ⟨u_bar, u*⟩ + cost_bar J*` with
/// respect to the problem's parameters at the result (`x`, `u`, `status`
/// of `ilqr.solve`'s result), by name; only those `params` names when it
/// is given.
#[pyfunction]
#[pyo3(signature = (problem, x, u, status, x_bar=None, u_bar=None, cost_bar=0.0, params=None))]
#[allow(clippy::too_many_arguments)]
pub fn vjp<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    x: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
    status: &str,
    x_bar: Option<&Bound<'py, PyAny>>,
    u_bar: Option<&Bound<'py, PyAny>>,
    cost_bar: f64,
    params: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    let core = convert(problem)?.core;
    let (big_n, n, m) = (core.horizon, core.state_dim(), core.control_dim());
    let sens = sensitivity(&core, x, u, status)?;
    let x_bar = x_bar
        .map(|v| shaped(v, "x_bar", &[big_n + 1, n]))
        .transpose()?;
    let u_bar = u_bar.map(|v| shaped(v, "u_bar", &[big_n, m])).transpose()?;
    let parts = parts(problem, n, params.as_deref())?;
    if let Some(params) = &params {
        parts.check("params", params)?;
    }
    let wanted = |name: &str| params.as_ref().is_none_or(|p| p.iter().any(|q| q == name));
    let (adjoint, grads) = py
        .detach(|| -> Result<_, Error> {
            let adjoint = sens.vjp(x_bar.as_deref(), u_bar.as_deref(), cost_bar)?;
            let grads = parts
                .parts
                .iter()
                .map(|(_, p)| sens.gradient(p.as_ref(), &adjoint))
                .collect::<Result<Vec<_>, _>>()?;
            Ok((adjoint, grads))
        })
        .py()?;
    let out = PyDict::new(py);
    if wanted("x0") {
        out.set_item("x0", array(py, adjoint.x0(), &[n])?)?;
    }
    for ((prefix, part), grad) in parts.parts.iter().zip(&grads) {
        let mut at = 0;
        for block in part.blocks() {
            let size = block.size();
            let name = format!("{prefix}.{}", block.name);
            if wanted(&name) {
                out.set_item(name, array(py, &grad[at..at + size], &block.shape)?)?;
            }
            at += size;
        }
    }
    Ok(out)
}

/// The derivatives `{"x": dx*, "u": du*, "cost": dJ*}` of the result in the
/// direction `tangents` (a dict of the parameters' names to changes of
/// their shapes; the others are zero).
#[pyfunction]
pub fn jvp<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    x: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
    status: &str,
    tangents: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let core = convert(problem)?.core;
    let (big_n, n, m) = (core.horizon, core.state_dim(), core.control_dim());
    let sens = sensitivity(&core, x, u, status)?;
    let keys = tangents
        .keys()
        .iter()
        .map(|k| k.extract::<String>())
        .collect::<Result<Vec<_>, _>>()
        .map_err(|_| PyTypeError::new_err("tangents: keys must be parameter names (str)"))?;
    let parts = parts(problem, n, None)?;
    parts.check("tangents", &keys)?;
    let mut dps: Vec<Vec<f64>> = Vec::new();
    for (prefix, part) in &parts.parts {
        let mut dp = Vec::new();
        for block in part.blocks() {
            let name = format!("{prefix}.{}", block.name);
            match tangents.get_item(&name)? {
                Some(v) => dp.extend(
                    shaped(&v, "tangents", &block.shape)
                        .map_err(|e| PyValueError::new_err(format!("tangents[{name:?}]: {e}")))?,
                ),
                None => dp.extend(std::iter::repeat_n(0.0, block.size())),
            }
        }
        dps.push(dp);
    }
    let dx0 = match tangents.get_item("x0")? {
        Some(v) => shaped(&v, "tangents[\"x0\"]", &[n])?,
        None => vec![0.0; n],
    };
    let t = py
        .detach(|| -> Result<_, Error> {
            let mut terms = sens.tangent_terms();
            terms.dx0 = dx0;
            for ((_, part), dp) in parts.parts.iter().zip(&dps) {
                part.jvp(&sens, dp, &mut terms)?;
            }
            sens.jvp(&terms)
        })
        .py()?;
    let out = PyDict::new(py);
    out.set_item("x", array(py, &t.dx, &[big_n + 1, n])?)?;
    out.set_item("u", array(py, &t.du, &[big_n, m])?)?;
    out.set_item("cost", t.cost)?;
    Ok(out)
}

/// The names and shapes of `problem`'s parameters, `x0` first.
#[pyfunction]
pub fn parameter_shapes(problem: &Bound<'_, PyAny>) -> PyResult<Vec<(String, Vec<usize>)>> {
    let n = convert(problem)?.core.state_dim();
    Ok(parts(problem, n, None)?.names)
}
