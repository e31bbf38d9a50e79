//! # ilqr-core
//!
//! Iterative Linear Quadratic Regulator (ILQR) optimal control of nonlinear
//! systems, after Li & Todorov, *Iterative Linear Quadratic Regulator Design
//! for Nonlinear Biological Movement Systems* (ICINCO 2004), with the
//! refinements practice has added since (Levenberg–Marquardt regularisation,
//! line search, box-constrained controls by a projected-Newton QP).
//!
//! A problem is a [`Dynamics`] `x[k+1] = f(x[k], u[k], k)` (eq. 1) — or a
//! continuous [`ContinuousDynamics`] `ẋ = F(x, u)` discretised by [`Euler`],
//! [`Rk4`] or [`SemiImplicitEuler`] — a [`Cost`] (for example the
//! [`QuadraticCost`] of eq. 2), an initial state, a horizon and optional
//! [`Bounds`]. [`solve`] returns a [`Solution`] with the trajectory, the
//! feedback gains, the status and a per-iteration trace.
//!
//! Every iteration of ILQR, DDP, iLQG and the paper's ILQR solves the
//! linear-quadratic subproblem of its linearisation (eq. 4) with [`lq`],
//! which is public: a time-varying LQ problem and its Riccati solver, as
//! plain functions on caller-owned buffers.
//!
//! Vectors and matrices cross the public interface as plain `&[f64]`;
//! matrices are dense row-major (see [`problem::dynamics`]).
//!
//! ```
//! use ilqr_core::{solve, ContinuousDynamics, Euler, ModelResult, Options, Problem, QuadraticCost};
//!
//! struct DoubleIntegrator;
//! impl ContinuousDynamics for DoubleIntegrator {
//!     fn state_dim(&self) -> usize { 2 }
//!     fn control_dim(&self) -> usize { 1 }
//!     fn derivative(&self, x: &[f64], u: &[f64], xd: &mut [f64]) -> ModelResult<()> {
//!         xd[0] = x[1];
//!         xd[1] = u[0];
//!         Ok(())
//!     }
//! }
//! let dt = 0.05;
//! let cost = QuadraticCost::diagonal(&[0.0; 2], &[1e-3], &[1.0, 1.0], &[1.0, 0.0], dt)?;
//! let problem = Problem::new(Euler::new(DoubleIntegrator, dt)?, cost, vec![0.0, 0.0], 40)?;
//! let solution = solve(&problem, None, &Options::default())?;
//! assert!(solution.status.is_converged());
//! assert!((solution.final_state()[0] - 1.0).abs() < 1e-2);
//! # Ok::<(), ilqr_core::Error>(())
//! ```
#![warn(missing_docs)]
// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod batch;
pub mod constrained;
mod counted;
mod driver;
pub mod error;
mod evaluate;
mod linalg;
pub mod lq;
mod memory;
mod methods;
pub mod mpc;
pub mod options;
pub mod problem;
mod random;
mod scratch;
pub mod sensitivity;
pub mod simulate;
pub mod solution;
mod solver;
pub mod stages;
mod workspace;

pub use batch::{random_initial_controls, solve_batch, solve_many, Batch, Job};
pub use error::{Error, ModelError, ModelResult};
pub use mpc::{Mpc, MpcOptions};
pub use options::{Method, Options, NOISE_SAMPLE_SEED};
pub use problem::{
    hessians_from_gradient, hessians_from_gradient_along, state_second_derivatives, AdditiveNoise,
    BatchedDifferences, Bounds, ClosedLoop, ContinuousDynamics, Cost, Discretized, Dynamics, Euler,
    Hessians, Integrator, LinearDynamics, Noise, Parallel, Problem, QuadraticCost, Rk4, Rollout,
    Scheme, SemiImplicitEuler, SignalDependentNoise,
};
pub use simulate::{
    simulate, simulate_policy, simulate_solution, Policy, Simulation, SimulationOptions,
};
pub use solution::{
    Evaluations, ExpectedCost, Field, IterationRecord, NonFiniteAt, NonFiniteSource, Observer,
    ObserverAction, PrintObserver, Solution, Status,
};
pub use solver::{solve, Solver, WarmStart};
