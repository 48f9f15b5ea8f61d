//! # kinecon (library side of the `kinecon` binary)
//!
//! The end-to-end pipeline composing the crates (docs/ARCHITECTURE.md): [`pipeline`] runs
//! one trial — markers → measured coordinates (eq. 19) → smoothing → parameters (eq. 9) →
//! projection (eqs. 20–22) → inverse dynamics (eq. 24) — beside the filtered-only baseline;
//! [`accuracy`] compares results with a known truth.

pub mod accuracy;
pub mod io;
pub mod pipeline;
pub mod plots;
pub mod report;

pub use pipeline::{process_trial, Outcome, ProcessSettings, TrialInput};
