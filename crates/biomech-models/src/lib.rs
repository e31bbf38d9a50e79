//! # biomech-models
//!
//! The three systems of Li & Todorov, *Iterative Linear Quadratic Regulator
//! Design for Nonlinear Biological Movement Systems* (ICINCO 2004), section
//! 3, for [`ilqr_core`]:
//!
//! - [`Pendulum`]: the inverted pendulum (eq. 33–34);
//! - [`TorqueArm`]: the torque-controlled 2-link arm in the horizontal plane
//!   (eq. 20–27);
//! - [`MuscleArm`]: the same arm driven by 6 muscle groups with
//!   length-velocity-tension curves and activation dynamics (eq. 30–31).
//!
//! Each is a [`ContinuousDynamics`](ilqr_core::ContinuousDynamics) with exact,
//! hand-derived Jacobians. Parameters are plain data structs whose defaults
//! are the paper's values; values that the paper does not give are marked
//! **\[assumed\]** in their docs, and each is a public field with that value
//! as its default; each struct lists its parameters by name in a table of
//! [`Param`]s (`FIELDS`). The repository's `docs/models.md` lists every number with
//! its source.
//!
//! The problems of the paper, with everything the paper leaves open fixed
//! (time step, discretizer, cost, start, horizon, bounds, initial controls),
//! are built by [`PendulumSwingUp`], [`TorqueArmReach`] and
//! [`MuscleArmReach`].
//!
//! ```
//! use biomech_models::TorqueArmReach;
//! use ilqr_core::{solve, Options};
//!
//! let setup = TorqueArmReach::default();
//! let problem = setup.problem()?;
//! let sol = solve(&problem, Some(&setup.initial_controls()), &Options::default())?;
//! assert!(sol.status.is_converged());
//! let x = sol.final_state();
//! assert!((x[0] - 1.0).abs() < 1e-2 && (x[1] - 1.5).abs() < 1e-2);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod arm;
pub mod chain;
pub mod degroote;
pub mod error;
mod fastmath;
pub mod hand;
pub mod model_file;
pub mod muscle;
pub mod muscle_chain;
pub mod params;
pub mod pendulum;
pub mod problems;
pub mod reach;
pub mod sensitivity;

pub use arm::{ArmParams, ArmPosition, TorqueArm};
pub use degroote::DeGrooteCurves;
pub use error::BiomechError;
/// How the problems are discretized (defined in `ilqr-core`, re-exported here).
pub use ilqr_core::{Discretized, Integrator};
pub use model_file::{load, Model, ModelFile};
pub use muscle::{
    MomentArm, MuscleArm, MuscleParams, MuscleState, TensionDerivatives, TensionParams, MUSCLES,
};
pub use params::Param;
pub use pendulum::{Pendulum, PendulumParams};
pub use problems::{
    MuscleArmProblem, MuscleArmReach, PendulumProblem, PendulumSwingUp, TorqueArmProblem,
    TorqueArmReach,
};

/// The README's example runs as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
