//! `kinecon synth`: a synthetic trial of the built-in four-DOF reference mechanism
//! (shared/bench/four_dof/SPEC.md) — noisy and true markers, the applied force and the exact
//! truth (joint angles, natural coordinates, joint loads) in the shared layouts.

use anyhow::{bail, Context};
use std::path::{Path, PathBuf};
use synth::{Motion, Reference};

/// Arguments of `kinecon synth`.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    /// The human gait benchmark instead of the four-DOF mechanism.
    #[command(subcommand)]
    pub command: Option<SynthCommand>,
    /// Output directory (created if needed). Writes markers_noisy.trc, markers_true.trc,
    /// external_forces.mot, truth_natural.csv, truth_loads.csv and truth_joints.csv.
    #[arg(long, short = 'o', required = true)]
    pub out: Option<PathBuf>,
    /// Standard deviation of the Gaussian marker noise, mm (0: the noisy file equals the true one).
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub noise_mm: f64,
    /// Seed of the noise (same seed, same data).
    #[arg(long, default_value_t = 20261212)]
    pub seed: u64,
    /// Sampling rate, Hz (default: the motion's, 100 for the SPEC motion).
    #[arg(long, allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Trial duration = duration of the ramp, s (default: the motion's, 2 for the SPEC motion).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// A JSON motion (fields `delta_deg`, `amp_deg`, `freq_hz`, `duration_s`, `rate_hz`,
    /// `force`; every field optional, defaults = the SPEC motion).
    #[arg(long)]
    pub motion: Option<PathBuf>,
}

/// Peak bytes a frame of the four-DOF trial needs in `synth` (measured 8.0–8.4 KB a frame
/// from 10⁴ to 2.5·10⁵ frames, docs/PERFORMANCE.md "Long trials", times 1.25).
pub const SYNTH_BYTES_PER_FRAME: u64 = 10_500;

/// Marker positions in mm rounded to 6 decimals (as the shared TRC files).
fn trial_mm(reference: &Reference, markers: &[Vec<[f64; 3]>], rate: f64) -> formats::MarkerTrial {
    let round6 = |x: f64| (x * 1e6).round() / 1e6;
    let positions = markers
        .iter()
        .flatten()
        .map(|p| [round6(p[0]), round6(p[1]), round6(p[2])])
        .collect();
    formats::MarkerTrial {
        rate_hz: rate,
        units: formats::Units::Mm,
        labels: reference.marker_names.clone(),
        first_frame: 1,
        n_frames: markers.len(),
        positions,
    }
}

/// Row-major rows to a column table.
fn table(labels: Vec<String>, rows: &[Vec<f64>]) -> anyhow::Result<formats::Table> {
    let columns = (0..labels.len())
        .map(|c| rows.iter().map(|r| r[c]).collect())
        .collect();
    Ok(formats::Table::new(labels, columns)?)
}

fn write_csv(path: &Path, labels: Vec<String>, rows: &[Vec<f64>]) -> anyhow::Result<()> {
    formats::csv::write(path, &table(labels, rows)?)
        .with_context(|| format!("writing {}", path.display()))
}

/// Runs `kinecon synth`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Some(SynthCommand::Gait(a)) => return run_gait(a),
        Some(SynthCommand::GaitFit(a)) => return run_gait_fit(a),
        None => {}
    }
    let Some(out) = args.out.clone() else {
        bail!("--out is required");
    };
    let inputs: Vec<&Path> = args.motion.iter().map(|p| p.as_path()).collect();
    let set = cli::output_set::OutputSet::begin("synth", &out, &inputs)?;
    let files = write_reference(&args, set.dir())?;
    set.commit()?;
    print_reference(&files, &out);
    Ok(())
}

/// What [`write_reference`] wrote: the summary line and the files' names.
pub struct Written {
    /// `kinecon synth: ... → ` (the folder is appended when printed).
    pub line: String,
    /// The files, in the order printed.
    pub files: [&'static str; 6],
}

/// Prints what [`write_reference`] wrote, naming the files under `shown`.
pub fn print_reference(w: &Written, shown: &Path) {
    println!("{}{}", w.line, shown.display());
    for name in w.files {
        println!("  {}", shown.join(name).display());
    }
}

/// Generates the reference trial of `args` and writes its files into the folder `out`
/// (inside an output set being written: no set of its own).
pub fn write_reference(args: &Args, out: &Path) -> anyhow::Result<Written> {
    let mut motion = match &args.motion {
        Some(p) => Motion::from_file(p)?,
        None => Motion::default(),
    };
    if let Some(r) = args.rate {
        motion.rate_hz = r;
    }
    if let Some(d) = args.duration {
        motion.duration_s = d;
    }
    motion.validate()?;
    if !(args.noise_mm.is_finite() && args.noise_mm >= 0.0) {
        bail!(
            "--noise-mm must be a finite number ≥ 0 (got {})",
            args.noise_mm
        );
    }
    // refused up front, before anything is generated or written, when the machine has not
    // the memory the whole trial needs
    let frames = motion.n_frames();
    let needed = frames as u64 * SYNTH_BYTES_PER_FRAME;
    let available = pipeline::available_bytes().map_err(cli::io::flat)?;
    pipeline::check_bytes(
        needed,
        frames,
        &out.display().to_string(),
        "synth",
        available,
    )
    .map_err(cli::io::flat)?;
    let model = synth::four_dof_model()?;
    let reference = synth::generate(&model, &motion)?;
    let dynamics = synth::reference_loads(&model, &reference)?;

    // Markers, mm: noise drawn in mm, like the shared files.
    let true_mm: Vec<Vec<[f64; 3]>> = reference
        .markers
        .iter()
        .map(|f| f.iter().map(|p| p.map(|x| x * 1000.0)).collect())
        .collect();
    let noisy_mm = synth::add_noise(&true_mm, args.noise_mm, args.seed)?;

    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the output directory {}", out.display()))?;
    let path = |name: &str| out.join(name);
    let time = reference.time();

    for (name, m) in [
        ("markers_true.trc", &true_mm),
        ("markers_noisy.trc", &noisy_mm),
    ] {
        let p = path(name);
        formats::trc::write(&p, &trial_mm(&reference, m, motion.rate_hz))
            .with_context(|| format!("writing {}", p.display()))?;
    }

    write_forces_mot(&path("external_forces.mot"), &reference)?;
    write_truth(out, &model, &reference, &dynamics)?;

    Ok(Written {
        line: format!(
            "kinecon synth: {} frames at {} Hz ({} s), {} markers, noise σ = {} mm (seed {}) → ",
            time.len(),
            motion.rate_hz,
            motion.duration_s,
            reference.marker_names.len(),
            args.noise_mm,
            args.seed,
        ),
        files: [
            "markers_noisy.trc",
            "markers_true.trc",
            "external_forces.mot",
            "truth_natural.csv",
            "truth_loads.csv",
            "truth_joints.csv",
        ],
    })
}

/// The applied force in OpenSim's external-loads layout (force N, point m).
fn write_forces_mot(p: &Path, reference: &Reference) -> anyhow::Result<()> {
    let time = reference.time();
    // Applied force in OpenSim's external-loads layout (force N, point m).
    let f = &reference.force;
    let mut labels = vec!["time".to_string()];
    for s in ["vx", "vy", "vz", "px", "py", "pz"] {
        labels.push(format!("{}_{s}", f.name));
    }
    let rows: Vec<Vec<f64>> = (0..time.len())
        .map(|k| {
            let (v, p) = (f.force[k], f.point[k]);
            vec![time[k], v[0], v[1], v[2], p[0], p[1], p[2]]
        })
        .collect();
    let mut mot = table(labels, &rows)?;
    mot.in_degrees = Some(false);
    formats::mot::write(p, &mot).with_context(|| format!("writing {}", p.display()))
}

/// The truth tables: joint angles, natural coordinates and joint loads.
fn write_truth(
    out: &Path,
    model: &natcoord::Model,
    reference: &Reference,
    dynamics: &invdyn::TrialDynamics,
) -> anyhow::Result<()> {
    let path = |name: &str| out.join(name);
    let time = reference.time();
    let j = &reference.joints;
    let nj = model.joints().len();
    let mut labels = vec!["time".to_string()];
    for prefix in ["q", "qd", "qdd"] {
        labels.extend((1..=nj).map(|k| format!("{prefix}{k}")));
    }
    let rows: Vec<Vec<f64>> = (0..time.len())
        .map(|k| [&[time[k]][..], &j.q[k], &j.qd[k], &j.qdd[k]].concat())
        .collect();
    write_csv(&path("truth_joints.csv"), labels, &rows)?;

    let n = &reference.natural;
    let rows: Vec<Vec<f64>> = (0..time.len())
        .map(|k| synth::natural_row(time[k], &n.q[k], &n.qd[k], &n.qdd[k]))
        .collect();
    write_csv(
        &path("truth_natural.csv"),
        natcoord::natural_csv_header(model),
        &rows,
    )?;

    let (labels, rows) = synth::loads_table(model, time, dynamics);
    write_csv(&path("truth_loads.csv"), labels, &rows)
}

/// The human gait benchmark's commands (bench/subject01_gait/SPEC.md).
#[derive(clap::Subcommand, Debug)]
pub enum SynthCommand {
    /// Generate the gait benchmark from its generator.json, model and recorded ground reactions.
    Gait(GaitArgs),
    /// Fit a generator.json to a processed trial (kinecon process's kinematics.csv).
    GaitFit(GaitFitArgs),
}

/// Arguments of `kinecon synth gait`.
#[derive(clap::Args, Debug)]
pub struct GaitArgs {
    /// The model file (bench/subject01_gait/model.json).
    #[arg(long)]
    pub model: PathBuf,
    /// The generator (bench/subject01_gait/generator.json).
    #[arg(long)]
    pub spec: PathBuf,
    /// The recorded ground reactions (subject01_walk1_grf.mot).
    #[arg(long)]
    pub grf: PathBuf,
    /// Output directory (created if needed).
    #[arg(long, short = 'o')]
    pub out: PathBuf,
}

/// Arguments of `kinecon synth gait-fit`.
#[derive(clap::Args, Debug)]
pub struct GaitFitArgs {
    /// The model file the kinematics belong to.
    #[arg(long)]
    pub model: PathBuf,
    /// kinecon process's kinematics.csv (consistent natural coordinates).
    #[arg(long)]
    pub kinematics: PathBuf,
    /// Sampling rate of the kinematics, Hz.
    #[arg(long, default_value_t = 60.0)]
    pub rate: f64,
    /// Degree of the polynomial trend.
    #[arg(long, default_value_t = 3)]
    pub degree: usize,
    /// Number of Fourier harmonics (period: the trial; 15 reach 5.96 Hz over 2.517 s).
    #[arg(long, default_value_t = 15)]
    pub harmonics: usize,
    /// Marker noise, mm.
    #[arg(long, default_value_t = 2.0)]
    pub noise_mm: f64,
    /// Seed of the noise.
    #[arg(long, default_value_t = 20261222)]
    pub noise_seed: u64,
    /// Gait cycle of the soft-tissue artefact, s.
    #[arg(long, default_value_t = 1.235)]
    pub cycle_s: f64,
    /// Seed of the soft-tissue artefact.
    #[arg(long, default_value_t = 20261223)]
    pub artefact_seed: u64,
    /// The generator.json to write.
    #[arg(long, short = 'o')]
    pub out: PathBuf,
}

fn run_gait(a: GaitArgs) -> anyhow::Result<()> {
    let model = natcoord::Model::from_file(&a.model)
        .with_context(|| format!("reading the model {}", a.model.display()))?;
    let spec = cli::gait_bench::GaitSpec::from_file(&a.spec)?;
    let grf = formats::mot::read(&a.grf).with_context(|| format!("reading {}", a.grf.display()))?;
    for f in cli::gait_bench::BENCH_FILES {
        formats::ensure_not_input(&a.out.join(f), &[&a.model, &a.spec, &a.grf])?;
    }
    let bench = cli::gait_bench::generate(&model, &spec, &grf, &a.grf.display().to_string())?;
    cli::gait_bench::write(&a.out, &model, &bench, spec.motion.rate_hz)?;
    println!(
        "kinecon synth gait: {} frames at {} Hz, {} joint coordinates, {} markers → {}",
        bench.joints.n_frames(),
        spec.motion.rate_hz,
        bench.coordinate_names.len(),
        bench.marker_names.len(),
        a.out.display()
    );
    for f in cli::gait_bench::BENCH_FILES {
        println!("  {}", a.out.join(f).display());
    }
    Ok(())
}

fn run_gait_fit(a: GaitFitArgs) -> anyhow::Result<()> {
    let model = natcoord::Model::from_file(&a.model)
        .with_context(|| format!("reading the model {}", a.model.display()))?;
    let kin = formats::csv::read(&a.kinematics)
        .with_context(|| format!("reading {}", a.kinematics.display()))?;
    let settings = cli::gait_bench::FitSettings {
        degree: a.degree,
        harmonics: a.harmonics,
        noise_mm: a.noise_mm,
        noise_seed: a.noise_seed,
        cycle_s: a.cycle_s,
        artefact_seed: a.artefact_seed,
    };
    let spec = cli::gait_bench::fit_spec(
        &model,
        &kin,
        &a.kinematics.display().to_string(),
        a.rate,
        &settings,
    )?;
    let text = serde_json::to_string_pretty(&spec)?;
    formats::ensure_not_input(&a.out, &[&a.model, &a.kinematics])?;
    formats::write_atomic(&a.out, |w| {
        w.write_all(text.as_bytes())
            .map_err(|source| formats::FormatError::Io {
                path: a.out.clone(),
                action: "cannot write",
                source,
            })
    })?;
    println!(
        "kinecon synth gait-fit: {} → {}",
        a.kinematics.display(),
        a.out.display()
    );
    Ok(())
}
