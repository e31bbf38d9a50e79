//! Python bindings of `ilqr`: the compiled module `ilqr._ilqr`, re-exported by
//! the pure-Python package `ilqr` (`python/ilqr/`).
//!
//! This crate only converts and maps errors; every number is computed by
//! `ilqr-core` and `biomech-models`.
//!
//! # Rules
//! - **Arrays.** Every array argument goes through the `convert` module: anything
//!   numpy can turn into float64 is accepted (lists, other dtypes,
//!   transposed or strided views). It is read in logical (C) order through
//!   an ndarray view, never through `as_slice`, so column-major inputs are
//!   not misread. Shapes are checked here, values (NaN, bounds, definiteness)
//!   by the core, and both name the argument.
//! - **Errors.** A core `Error::Model` wrapping a `PyErr` (raised by a Python
//!   callable) is re-raised unchanged; every other core error becomes a
//!   `ValueError`, bad types a `TypeError`. Nothing here panics on user data.
//! - **The GIL.** Every solve and rollout runs inside `Python::detach`, so other
//!   Python threads run meanwhile. Python callables attach for the duration
//!   of one call. After every iteration the observer attaches briefly to
//!   check for signals (Ctrl-C), to print the verbose line and to call the
//!   user's callback; a pending `KeyboardInterrupt` stops the solve and is
//!   raised.
//! - **Problems.** Every function of a problem takes the `ilqr.Problem`
//!   itself and converts it in one place, `problem::convert`, reading its
//!   attributes as they are at the call.
//! - **Defaults** are the core's: an argument that is None (or missing)
//!   takes the core's default (`Options::default()`,
//!   `MpcOptions::default()`, `SimulationOptions::default()`), and the
//!   tables below show them to Python.
//! - **Classes** are frozen: a problem's parts are immutable values shared
//!   by `Arc`, so several threads may solve with them at once.

mod batch;
mod callables;
mod classes;
mod compiled;
mod constraints;
mod convert;
mod models;
mod mpc;
mod noise;
mod options;
mod problem;
mod reach;
mod result;
mod sensitivity;
mod simulate;
mod solve;
mod stepped;
mod testing;

use pyo3::prelude::*;

/// The compiled part of the `ilqr` package.
#[pymodule]
mod _ilqr {
    use pyo3::prelude::*;

    #[pymodule_export]
    use crate::batch::{random_initial_controls, solve_many};
    #[pymodule_export]
    use crate::classes::{
        PyContinuousDynamics, PyCost, PyDiscreteDynamics, PyLinearDynamics, PyQuadraticCost,
    };
    #[pymodule_export]
    use crate::compiled::{PyCompiledContinuous, PyCompiledCost, PyCompiledDiscrete};
    #[pymodule_export]
    use crate::constraints::{PyConstraint, PyHandConstraint, PyLinearConstraint, PyStateBounds};
    #[pymodule_export]
    use crate::models::{paper_problem, PyChainModel, PyMuscleArm, PyPendulum, PyTorqueArm};
    #[pymodule_export]
    use crate::mpc::{simulate_mpc, PyMpc};
    #[pymodule_export]
    use crate::noise::{PyAdditiveNoise, PyNoise, PySignalDependentNoise};
    #[pymodule_export]
    use crate::reach::{chain_reach, PyHandCost};
    #[pymodule_export]
    use crate::sensitivity::{jvp, parameter_shapes, vjp};
    #[pymodule_export]
    use crate::simulate::simulate;
    #[pymodule_export]
    use crate::solve::{check_problem, rollout, solve, total_cost};

    /// Helpers for the package's tests (not part of the API): `reference_solve`.
    #[pymodule]
    #[pyo3(module = "ilqr._ilqr")]
    mod _testing {
        #[pymodule_export]
        use crate::testing::reference_solve;
    }

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        m.add("build_profile", super::build_profile())?;
        super::add_tables(m)
    }
}

/// The core's tables as tuples of names, so that Python lists exactly what
/// the core accepts and returns: `METHODS` (`Method::ALL`), `STATUSES`
/// (`Status::ALL`), `OPTIONS` (`Options::names`: `max_iter` and the
/// keyword options of `solve`; their defaults, as floats, in the dict
/// `OPTION_DEFAULTS`), `INTEGRATORS` (`Integrator::ALL`), `RECORD_FIELDS`
/// (`IterationRecord::FIELD_NAMES`, the keys of a callback record and of
/// the trace) and `MPC_DEFAULTS` (`MpcOptions::default()` under the names
/// of `ilqr.MPC`'s arguments).
fn add_tables(m: &Bound<'_, PyModule>) -> PyResult<()> {
    use ilqr_core::{Integrator, IterationRecord, Method, Options, Status};
    use pyo3::types::{PyDict, PyTuple};

    let py = m.py();
    m.add("METHODS", PyTuple::new(py, Method::ALL.map(Method::name))?)?;
    m.add("STATUSES", PyTuple::new(py, Status::ALL.map(Status::name))?)?;
    m.add(
        "OPTIONS",
        PyTuple::new(py, Options::names().collect::<Vec<_>>())?,
    )?;
    let defaults = PyDict::new(py);
    let o = Options::default();
    for name in Options::names() {
        if let Some(v) = o.get(name) {
            defaults.set_item(name, v)?;
        }
    }
    m.add("OPTION_DEFAULTS", defaults)?;
    m.add(
        "INTEGRATORS",
        PyTuple::new(py, Integrator::ALL.map(Integrator::name))?,
    )?;
    m.add(
        "RECORD_FIELDS",
        PyTuple::new(py, IterationRecord::FIELD_NAMES)?,
    )?;
    m.add("MPC_DEFAULTS", crate::mpc::defaults_dict(py)?)?;
    Ok(())
}

/// `"debug"` or `"release"`, so a user can tell a slow debug build.
fn build_profile() -> &'static str {
    if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    }
}

/// Python's name of an object's type, for error messages.
pub(crate) fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}
