//! The integration tests of ilqr-core, in one test binary: one link and one
//! instantiation of the solver's generic code instead of one per file
//! (the allocation-counting tests keep their own binary: they install a
//! global allocator). Run one file's tests with a filter, e.g.
//! `cargo test --release -p ilqr-core --test integration architecture::`.

#[path = "../common/mod.rs"]
mod common;

mod architecture;
mod baselines;
mod batch;
mod closed_loop;
mod constrained;
mod cost_derivatives;
mod derivatives;
mod domain;
mod errors;
mod fuzz;
mod ilqg;
mod lq;
mod lq_solver;
mod methods;
mod mpc;
mod noise;
mod pendulum;
mod robustness;
mod sensitivity;
mod simulate;
mod stationary;
mod time_limit;
mod tracking;
mod warm_start;
