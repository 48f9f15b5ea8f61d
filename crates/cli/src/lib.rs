//! # kinecon (library side of the `kinecon` binary)
//!
//! What the commands share around the method (which is the `pipeline` crate's: one trial —
//! markers → measured coordinates (eq. 19) → smoothing → parameters (eq. 9) → projection
//! (eqs. 20–22) → inverse dynamics (eq. 24) — beside the filtered-only baseline): the
//! writers of the tables ([`io`], and block by block as the method streams: [`block_out`]), [`accuracy`] against a known truth, the options that
//! choose the settings and the loads ([`options`], shared with the Python module), the human
//! gait benchmark's generation ([`gait_bench`], `bench/subject01_gait/SPEC.md`), the
//! [`report`], the [`plots`] and the gait panel ([`gait_plots`]).

pub mod accuracy;
pub mod anatomical;
pub mod block_out;
pub mod gait_bench;
pub mod gait_plots;
pub mod io;
pub mod options;
pub mod output_set;
pub mod plots;
pub mod progress;
pub mod report;
