//! One module per sub-command; each exposes `Args` (clap) and `run(Args) -> anyhow::Result<()>`.

pub mod batch;
pub mod calibrate;
pub mod convert;
pub mod demo;
pub mod filter;
pub mod gait;
pub mod inspect;
pub mod invdyn;
pub mod process;
pub mod simulate;
pub mod synth;
