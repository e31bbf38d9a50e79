//! # ilqr
//!
//! Umbrella crate: re-exports [`ilqr_core`] (the solvers) and
//! [`biomech_models`] (the paper's systems), and hosts the workspace's
//! examples and benches.
//!
//! ```
//! use ilqr::core::Options;
//! assert_eq!(Options::default().max_iter, 200);
//! ```
#![warn(missing_docs)]

pub mod bench_problems;
pub use biomech_models as models;
pub use ilqr_core as core;

/// The README's Rust example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
