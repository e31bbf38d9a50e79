//! `simulate`: the core's closed-loop Monte-Carlo simulation
//! (`ilqr_core::simulate`) for Python, without the GIL, on rayon's threads.

use ilqr_core::{
    simulate as core_simulate, Cost, Dynamics, Problem, Simulation, SimulationOptions,
};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{count, shaped, CoreResultExt};
use crate::options::{seed as seed_arg, Threads};
use crate::problem::{controls, convert, CoreProblem};

/// The options of a simulation of `horizon` steps of `n` states from the
/// Python arguments: `trials` (`default_trials` if None), `seed` (the
/// core's default if None) and `perturbation` (None or (horizon, n));
/// closed loop.
pub(crate) fn simulation_options(
    trials: Option<&Bound<'_, PyAny>>,
    seed: Option<&Bound<'_, PyAny>>,
    perturbation: Option<&Bound<'_, PyAny>>,
    horizon: usize,
    n: usize,
    default_trials: usize,
) -> PyResult<SimulationOptions> {
    let perturbation = perturbation
        .filter(|d| !d.is_none())
        .map(|d| shaped(d, "perturbation", &[horizon, n]))
        .transpose()?;
    let trials = match trials.filter(|t| !t.is_none()) {
        None => default_trials,
        Some(t) => count(t, "trials")?,
    };
    let defaults = SimulationOptions::default();
    Ok(SimulationOptions {
        trials,
        seed: seed_arg(seed, defaults.seed)?,
        open_loop: false,
        perturbation,
    })
}

/// Simulates `trials` noisy trials of `problem` (an `ilqr.Problem`) under
/// `u = u[k] + K[k] (x - x[k])` around the nominal `x` (N + 1, n), `u`
/// (N, m) with gains `K` (N, m, n); returns a dict of the trials (`x`,
/// `u`, `cost`, `mean_cost`, `cost_sem`) and the noise-free run
/// (`nominal_x`, `nominal_u`, `nominal_cost`: the same law and
/// perturbation without noise). `trials` None is the core's default
/// (`SimulationOptions::default()`, 100).
#[pyfunction]
#[pyo3(signature = (problem, x, u, K, trials=None, seed=None, open_loop=false, perturbation=None,
                    threads=None))]
#[allow(clippy::too_many_arguments, non_snake_case)]
pub fn simulate<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    x: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
    K: &Bound<'py, PyAny>,
    trials: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    open_loop: bool,
    perturbation: Option<&Bound<'py, PyAny>>,
    threads: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let problem = convert(problem)?.core;
    let (big_n, n, m) = (problem.horizon, problem.state_dim(), problem.control_dim());
    let xs = shaped(x, "x", &[big_n + 1, n])?;
    let us = controls(u, "u", big_n, m)?;
    let gains = shaped(K, "K", &[big_n, m, n])?;
    // named as the arguments are here (the core names them states,
    // controls, gains)
    for (what, values) in [("x", &xs), ("u", &us), ("K", &gains)] {
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(ilqr_core::Error::NonFinite {
                what,
                index,
                value: values[index],
            })
            .py();
        }
    }
    let default_trials = SimulationOptions::default().trials;
    let mut options = simulation_options(trials, seed, perturbation, big_n, n, default_trials)?;
    options.open_loop = open_loop;
    let threads = Threads::parse(threads)?;
    let (sim, nominal) = py
        .detach(|| {
            threads.install(|| {
                let sim = core_simulate(&problem, &xs, &us, &gains, &options)?;
                let (quiet, once) = noise_free(&problem, &options);
                let nominal = core_simulate(&quiet, &xs, &us, &gains, &once)?;
                Ok((sim, nominal))
            })
        })
        .py()?;
    simulation_dict(py, sim, nominal)
}

/// A [`CoreProblem`] borrowed.
pub(crate) type CoreProblemRef<'a> =
    Problem<&'a Box<dyn Dynamics + Send + Sync>, &'a Box<dyn Cost + Send + Sync>>;

/// The noise-free run of a simulation: the same problem without its noise,
/// one trial of the same options.
pub(crate) fn noise_free<'a>(
    problem: &'a CoreProblem,
    options: &SimulationOptions,
) -> (CoreProblemRef<'a>, SimulationOptions) {
    let mut quiet = Problem::from(problem);
    quiet.noise = None;
    let once = SimulationOptions {
        trials: 1,
        ..options.clone()
    };
    (quiet, once)
}

pub(crate) fn simulation_dict<'py>(
    py: Python<'py>,
    sim: Simulation,
    nominal: Simulation,
) -> PyResult<Bound<'py, PyDict>> {
    let (t, n, m, big_n) = (sim.trials, sim.n, sim.m, sim.horizon);
    let d = PyDict::new(py);
    d.set_item("mean_cost", sim.mean_cost())?;
    d.set_item("cost_sem", sim.cost_std_error())?;
    d.set_item(
        "x",
        PyArray1::from_vec(py, sim.states).reshape([t, big_n + 1, n])?,
    )?;
    d.set_item(
        "u",
        PyArray1::from_vec(py, sim.controls).reshape([t, big_n, m])?,
    )?;
    d.set_item("cost", PyArray1::from_vec(py, sim.costs))?;
    d.set_item(
        "nominal_cost",
        nominal.costs.first().copied().unwrap_or(f64::NAN),
    )?;
    d.set_item(
        "nominal_x",
        PyArray1::from_vec(py, nominal.states).reshape([big_n + 1, n])?,
    )?;
    d.set_item(
        "nominal_u",
        PyArray1::from_vec(py, nominal.controls).reshape([big_n, m])?,
    )?;
    Ok(d)
}
