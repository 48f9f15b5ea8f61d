//! `kinecon`: make motion-capture data kinematically consistent with a rigid-body model in
//! natural coordinates, then compute joint reaction forces and torques.
//!
//! Each sub-command lives in its own module under `commands/`.

use clap::{Parser, Subcommand};

mod commands;
use cli as _;

/// kinecon — kinematically consistent inverse dynamics in natural coordinates.
#[derive(Parser, Debug)]
#[command(name = "kinecon", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the built-in four-DOF reference at 3 mm noise end to end and print the accuracy table.
    Demo(commands::demo::Args),
    /// Write a synthetic trial (markers, forces, truth) of the built-in reference mechanism.
    Synth(commands::synth::Args),
    /// Process a marker trial: filter, project onto the model, inverse dynamics.
    Process(commands::process::Args),
    /// Inverse dynamics from given coordinates, velocities and accelerations.
    Invdyn(commands::invdyn::Args),
    /// Zero-phase Butterworth filtering of a CSV or TRC file.
    Filter(commands::filter::Args),
    /// Convert a C3D file to TRC (+ OpenSim external-loads MOT).
    Convert(commands::convert::Args),
    /// Print what a user checks first in a C3D, TRC or MOT file.
    Inspect(commands::inspect::Args),
    /// Forward dynamics of a model driven by joint torques.
    Simulate(commands::simulate::Args),
    /// A subject's model file from a marker-set template and a static trial.
    Calibrate(commands::calibrate::Args),
    /// Calibrate a template on the subject and process every walking trial with the gait
    /// outputs (joint angles, moments and powers), one folder per trial.
    Gait(commands::gait::Args),
    /// Process a database of trials from a CSV manifest, trials in parallel, with a
    /// summary.csv.
    Batch(commands::batch::Args),
}

/// glibc's allocator keeps what the program frees instead of handing it back to the kernel
/// between stages (trim threshold 1 GiB, allocations up to 32 MiB from the heap, 64 MiB of
/// headroom per growth of the main heap): a trial's arrays are allocated, freed and
/// allocated again stage after stage, and memory the kernel takes back costs a page fault a
/// page when it is touched again (`kinecon process` on a 6001-frame trial: 14.0 k → 12.4 k
/// faults; docs/PERFORMANCE.md, "Session 10"). The memory is the process's until it exits.
/// These settings take precedence over any `GLIBC_TUNABLES` of the same parameters.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn tune_allocator() {
    #[allow(unsafe_code)]
    // SAFETY: `mallopt` only sets glibc malloc parameters; it is called once, first thing in
    // `main`, before any other thread exists. A setting glibc refuses (return value 0)
    // leaves its default in place, which is harmless.
    unsafe {
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}

fn main() -> std::process::ExitCode {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    tune_allocator();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo(a) => commands::demo::run(a),
        Command::Synth(a) => commands::synth::run(a),
        Command::Process(a) => commands::process::run(a),
        Command::Invdyn(a) => commands::invdyn::run(a),
        Command::Filter(a) => commands::filter::run(a),
        Command::Convert(a) => commands::convert::run(a),
        Command::Inspect(a) => commands::inspect::run(a),
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Calibrate(a) => commands::calibrate::run(a),
        Command::Gait(a) => commands::gait::run(a),
        Command::Batch(a) => commands::batch::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // a label or a name from a file may hold control characters (ESC, BEL, ...)
            eprintln!(
                "error: {}",
                commands::inspect::esc_message(&format!("{e:#}"))
            );
            std::process::ExitCode::FAILURE
        }
    }
}
