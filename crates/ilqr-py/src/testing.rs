//! Helpers for the package's own tests, in the private submodule
//! `ilqr._ilqr._testing`: not part of the Python API (absent from the
//! public stubs and from `ilqr.__all__`).

use std::str::FromStr;

use biomech_models::{MuscleArmReach, PendulumSwingUp, TorqueArmReach};
use ilqr_core::{Cost, Dynamics, Method, Options, Problem, Solver};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::CoreResultExt;
use crate::models::bio_err;
use crate::result::solution_dict;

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
        _ => return Err(crate::models::unknown_problem(name)),
    };
    solution_dict(py, &sol)
}
