//! `kinecon gait`: a gait lab's whole job in one command — calibrate a template on the
//! subject (a static trial, or `--from-trial` the first walk), then process every trial with
//! that model into a folder of its own, with the gait outputs (joint angles, moments and
//! powers in the joint coordinate system).
//!
//! Layout of `--out DIR`: `DIR/model.json` (the subject's model, as `kinecon calibrate`
//! writes it) and `DIR/<trial>/` per trial (`<trial>` the trial file's name without its
//! extension; everything `kinecon process` writes). Every argument is checked before
//! anything is written; the whole of `DIR` (the model and every trial's folder) is one set
//! (`cli::output_set`): a trial that fails leaves the previous `DIR` as it was.

use anyhow::{bail, Context};
use clap::Parser;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// Arguments of `kinecon gait`.
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("calibration").required(true).args(["static_trial", "from_trial"])))]
pub struct Args {
    /// The marker-set template (docs/TEMPLATE_FORMAT.md), e.g. models/subject01/template.json.
    #[arg(long)]
    pub template: PathBuf,
    /// The subject's static trial (.trc or .c3d).
    #[arg(long = "static")]
    pub static_trial: Option<PathBuf>,
    /// Calibrate from the first --trial instead (marker sets with no static trial).
    #[arg(long = "from-trial")]
    pub from_trial: bool,
    /// A walking trial (.trc or .c3d); repeat for several trials of the subject.
    #[arg(long = "trial", required = true)]
    pub trials: Vec<PathBuf>,
    /// The trials' force files (OpenSim external-loads MOT), one per --trial in order; a C3D
    /// trial without one uses its force platforms.
    #[arg(long)]
    pub forces: Vec<PathBuf>,
    /// The trials' OpenSim ExternalLoads XML files (which force columns go to which body),
    /// one per --trial in order; without --forces, each XML's datafile is the force file.
    #[arg(long = "external-loads")]
    pub external_loads: Vec<PathBuf>,
    /// Body mass, kg (the model's total mass and the per-kg values).
    #[arg(long)]
    pub mass: Option<f64>,
    /// Body height, m.
    #[arg(long)]
    pub height: Option<f64>,
    /// Sex, for the anthropometric tables (male or female).
    #[arg(long, default_value = "male")]
    pub sex: calibrate::Sex,
    /// A subject measurement the template needs, in metres (repeatable).
    #[arg(long = "subject", value_name = "NAME=METRES")]
    pub subject: Vec<String>,
    /// Where joint moments are resolved: jcs (default), proximal, distal or global.
    #[arg(long = "moments-in")]
    pub moments_in: Option<String>,
    /// Output directory: model.json and one folder per trial.
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// No progress bars.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Do not write the plots.
    #[arg(long)]
    pub no_plots: bool,
}

/// The per-trial folder names, refused when two trials would share one.
fn trial_dirs(args: &Args) -> anyhow::Result<Vec<PathBuf>> {
    let mut names: Vec<String> = Vec::new();
    for t in &args.trials {
        let stem = t
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .filter(|s| !s.is_empty() && s != "model")
            .with_context(|| format!("--trial {}: no usable file name", t.display()))?;
        if names.contains(&stem) {
            bail!(
                "two trials are named {stem}: their folders under {} would collide",
                args.out.display()
            );
        }
        names.push(stem);
    }
    Ok(names.iter().map(|n| args.out.join(n)).collect())
}

/// The `process` arguments of trial `k`.
fn process_args(
    args: &Args,
    model: &Path,
    k: usize,
    out: &Path,
) -> anyhow::Result<super::process::Args> {
    let mut line: Vec<OsString> = vec!["process".into(), "--model".into(), model.into()];
    line.extend(["--markers".into(), args.trials[k].clone().into()]);
    if let Some(f) = args.forces.get(k) {
        line.extend(["--forces".into(), f.clone().into()]);
    }
    if let Some(x) = args.external_loads.get(k) {
        line.extend(["--external-loads".into(), x.clone().into()]);
    }
    if let Some(m) = args.mass {
        line.extend(["--mass".into(), m.to_string().into()]);
    }
    if let Some(m) = &args.moments_in {
        line.extend(["--moments-in".into(), m.into()]);
    }
    if args.quiet {
        line.push("--quiet".into());
    }
    if args.no_plots {
        line.push("--no-plots".into());
    }
    line.extend(["--out".into(), out.into()]);
    Ok(super::process::ProcessLine::try_parse_from(line)?.args)
}

/// Runs `kinecon gait`.
pub fn run(args: Args) -> anyhow::Result<()> {
    // the command ends here: the trials' arrays are left to the kernel (as `process` does)
    execute(&args, true).map(std::mem::forget)
}

/// Runs `kinecon gait` (printing what it prints when `show`), returning every trial's run.
pub fn execute(args: &Args, show: bool) -> anyhow::Result<Vec<super::process::Processed>> {
    if !args.forces.is_empty() && args.forces.len() != args.trials.len() {
        bail!(
            "{} --forces for {} --trial: give one force file per trial, in the trials' order",
            args.forces.len(),
            args.trials.len()
        );
    }
    for p in args
        .trials
        .iter()
        .chain(&args.forces)
        .chain(args.static_trial.iter())
        .chain([&args.template])
    {
        if !p.is_file() {
            bail!("{}: no such file", p.display());
        }
    }
    let dirs = trial_dirs(args)?;
    let model = args.out.join("model.json");
    // the process arguments of every trial, checked before anything is written
    let pargs: Vec<super::process::Args> = (0..args.trials.len())
        .map(|k| process_args(args, &model, k, &dirs[k]))
        .collect::<anyhow::Result<_>>()?;
    // the model and every trial's folder are one set
    let inputs: Vec<&Path> = args
        .trials
        .iter()
        .chain(&args.forces)
        .chain(&args.external_loads)
        .chain(args.static_trial.iter())
        .chain([&args.template])
        .map(|p| p.as_path())
        .collect();
    let set = cli::output_set::OutputSet::begin("gait", &args.out, &inputs)?;
    let place = super::process::Place::of(&set);
    let shown = super::calibrate::calibrate_to(
        &super::calibrate::Args {
            template: args.template.clone(),
            static_trial: args.static_trial.clone(),
            from_trial: args.from_trial.then(|| args.trials[0].clone()),
            mass: args.mass,
            height: args.height,
            sex: args.sex,
            subject: args.subject.clone(),
            out: place.actual(&model),
        },
        &model,
    )
    .context("calibration")?;
    if show {
        print!("{shown}");
    }
    let mut runs = Vec::with_capacity(pargs.len());
    for (k, p) in pargs.into_iter().enumerate() {
        let trial = args.trials[k].display().to_string();
        let r = super::process::execute_in(&p, &place).with_context(|| format!("trial {trial}"))?;
        if show {
            println!();
            super::process::print_summary(&r, &p);
        }
        runs.push(r);
    }
    set.commit()?;
    Ok(runs)
}
