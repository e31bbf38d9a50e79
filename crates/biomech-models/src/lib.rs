//! # biomech-models
//!
//! The paper's systems for [`ilqr_core`]. (Filled in by the models issue.)
#![warn(missing_docs)]
