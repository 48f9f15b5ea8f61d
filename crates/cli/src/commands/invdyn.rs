//! `kinecon invdyn`: inverse dynamics (eq. 24, or the null-space formulation) from given
//! natural coordinates, velocities and accelerations in the layout of `truth_natural.csv`,
//! with optional external forces (OpenSim external-loads MOT).
//!
//! Writes `DIR/joint_loads.csv` (layout of `truth_loads.csv`: `invdyn::loads_header`) and
//! `DIR/residuals.csv`: per frame `solved` (1/0) and its `invdyn::FrameResiduals` —
//! equations of motion, positions |C|, velocities |C_q q̇|, accelerations |C_q q̈ − Q_d|.

use anyhow::{bail, Context};
use invdyn::{ExternalForceSeries, Formulation, InvDynSettings, NullSpaceMethod};
use std::path::{Path, PathBuf};

/// Arguments of `kinecon invdyn`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model file (JSON).
    #[arg(long)]
    pub model: PathBuf,
    /// Coordinates, velocities and accelerations (CSV in the layout of truth_natural.csv).
    #[arg(long)]
    pub kinematics: PathBuf,
    /// External forces (OpenSim external-loads MOT), matched to the model's `forces` names.
    #[arg(long)]
    pub forces: Option<PathBuf>,
    /// physical (default: reactions and torques from the square system with joint drivers)
    /// or null_space (the paper's split; torques only are physical).
    #[arg(long, default_value = "physical", value_parser = parse_formulation)]
    pub formulation: Formulation,
    /// Null-space basis for --formulation null_space: svd or qr.
    #[arg(long, default_value = "svd", value_parser = parse_null_space)]
    pub null_space: NullSpaceMethod,
    /// Output directory (created if needed).
    #[arg(long, short = 'o')]
    pub out: PathBuf,
}

fn parse_formulation(s: &str) -> Result<Formulation, String> {
    match s.trim().to_ascii_lowercase().replace('-', "_").as_str() {
        "physical" => Ok(Formulation::Physical),
        "null_space" | "nullspace" => Ok(Formulation::NullSpace),
        o => Err(format!("expected physical or null_space, got `{o}`")),
    }
}

fn parse_null_space(s: &str) -> Result<NullSpaceMethod, String> {
    serde_json::from_value(serde_json::Value::String(s.trim().to_ascii_lowercase()))
        .map_err(|_| format!("expected svd or qr, got `{s}`"))
}

/// Runs `kinecon invdyn`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut inputs: Vec<&Path> = vec![&args.model, &args.kinematics];
    if let Some(f) = &args.forces {
        inputs.push(f);
    }
    let set = cli::output_set::OutputSet::begin("invdyn", &args.out, &inputs)?;
    let model = cli::io::read_model(&args.model)?;
    let (time, kin) = cli::io::read_kinematics(&args.kinematics, &model)?;
    if time.is_empty() {
        bail!("{}: no data rows", args.kinematics.display());
    }
    let forces: Vec<ExternalForceSeries> = match &args.forces {
        Some(p) => pipeline::read_forces(&model, p).map_err(cli::io::flat)?,
        None => {
            if !model.forces().is_empty() {
                eprintln!(
                    "note: no --forces: the model's external force(s) {} are taken as zero",
                    model
                        .forces()
                        .iter()
                        .map(|f| f.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
            Vec::new()
        }
    };
    let settings = InvDynSettings {
        formulation: args.formulation,
        null_space: args.null_space,
        ..InvDynSettings::default()
    };
    if let Some(p) = &args.forces {
        if let Some(w) = pipeline::forces_coverage_warning(&forces, &time, &p.display().to_string())
        {
            eprintln!("warning: {w}");
        }
    }
    let loads = ExternalForceSeries::resample(&forces, &time);
    let dynamics = invdyn::InverseDynamics::new(&model, &settings)
        .and_then(|id| id.solve(&kin.q, &kin.qd, &kin.qdd, &loads))
        .with_context(|| format!("inverse dynamics of {}", args.kinematics.display()))?;

    let p_loads = set.path("joint_loads.csv");
    cli::io::write_loads_csv(&p_loads, &model, &time, &dynamics, &inputs)?;
    let p_res = set.path("residuals.csv");
    write_residuals(&p_res, &time, &dynamics, &inputs)?;
    let (p_loads, p_res) = (set.published(&p_loads), set.published(&p_res));
    set.commit()?;

    let solved = dynamics
        .statuses()
        .iter()
        .filter(|&&s| s == invdyn::DynStatus::Solved)
        .count();
    let max = |g: fn(&invdyn::FrameResiduals) -> f64| {
        dynamics
            .residuals()
            .iter()
            .map(g)
            .filter(|x| x.is_finite())
            .fold(0.0, f64::max)
    };
    println!(
        "kinecon invdyn: {} frames, {solved} solved ({:?} formulation), {} external force(s)",
        time.len(),
        args.formulation,
        forces.len()
    );
    println!(
        "  largest residuals: equations of motion {:.2e}, |C| {:.2e}, |C_q q̇| {:.2e}, |C_q q̈ − Q_d| {:.2e}",
        max(|r| r.equations_of_motion),
        max(|r| r.position),
        max(|r| r.velocity),
        max(|r| r.acceleration)
    );
    println!("  {}", p_loads.display());
    println!("  {}", p_res.display());
    Ok(())
}

/// `residuals.csv`: per frame, whether it was solved and its four residuals.
fn write_residuals(
    path: &Path,
    time: &[f64],
    dynamics: &invdyn::TrialDynamics,
    inputs: &[&Path],
) -> anyhow::Result<()> {
    let header: Vec<String> = [
        "time",
        "solved",
        "equations_of_motion",
        "position",
        "velocity",
        "acceleration",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows: Vec<Vec<f64>> = time
        .iter()
        .zip(dynamics)
        .map(|(&t, f)| {
            let r = &f.residuals;
            vec![
                t,
                if f.status == invdyn::DynStatus::Solved {
                    1.0
                } else {
                    0.0
                },
                r.equations_of_motion,
                r.position,
                r.velocity,
                r.acceleration,
            ]
        })
        .collect();
    cli::io::write_csv(path, &header, &rows, inputs)
}
