//! The integration tests of biomech-models, in one test binary: one link
//! and one instantiation of the solver's generic code instead of one per
//! file. Run one file's tests with a filter, e.g.
//! `cargo test --release -p biomech-models --test integration builders::`.

#[path = "../common/mod.rs"]
mod common;

mod builders;
mod chain;
mod chain_sensitivity;
mod check_values;
mod degroote;
mod dual_numbers;
mod fuzz;
mod hand_constraints;
mod ilqg;
mod jacobians;
mod model_file;
mod muscle_chain;
mod muscle_chain_dual;
mod physics;
mod reach;
mod sensitivity;
mod solve;
