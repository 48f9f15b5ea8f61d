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
}

fn main() -> std::process::ExitCode {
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
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
