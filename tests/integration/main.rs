//! The workspace's integration tests (the paper's problems, the models,
//! the commands), in one test binary: one link and one instantiation of the
//! solver's generic code instead of one per file (the allocation-counting
//! test keeps its own binary: it installs a global allocator). Run one
//! file's tests with a filter, e.g.
//! `cargo test --release --test integration convergence::`.

mod convergence;
mod method_lists;
mod models_from_data_properties;
mod mpc_models;
mod paper_methods;
mod parallel_derivatives;
mod simulate_models;
mod table1_command;
