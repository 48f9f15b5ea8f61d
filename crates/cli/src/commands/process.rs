//! `kinecon process`: one marker trial through the whole method — markers → measured
//! coordinates → gap filling → smoothing → parameters → position projection →
//! differentiation → velocity and acceleration projection → inverse dynamics — and, on the
//! same data, the filtered-only baseline (`pipeline::process`, the method as a library; this
//! command reads the inputs, calls it, and writes the outputs and the report).
//!
//! Writes into `--out DIR`: `markers_corrected.trc`, `kinematics.csv` (layout of
//! `truth_natural.csv`), `joint_loads.csv` (layout of `truth_loads.csv`),
//! `filtered_only/kinematics.csv`, `filtered_only/joint_loads.csv`, `report.json`
//! (`cli::report`) and `plots/*.svg` (`cli::plots`); with a model whose bodies carry
//! anatomical frames also `joint_angles.csv`, `joint_moments.csv`, `joint_moments_Nm.csv`,
//! `joint_powers.csv` and, cut at the gait events, `gait_cycles.csv` and the gait panels
//! (`cli::anatomical`). The folder is written as one set (`cli::output_set`: every check
//! first, a lock, a staging folder put in place of `--out` once every file is written); no
//! input may lie inside it. The kinematics, loads and corrected markers are written block by
//! block as `pipeline::process_streamed` hands them over (`cli::block_out`), so that a long
//! trial keeps only its per-frame record in memory.
//!
//! (The file is just over 1,000 lines: the command's clap arguments with their help texts,
//! about 150 lines, sit beside the run they configure, and the report's assembly beside the
//! writers whose files it lists.)
//!
//! Settings: `ProcessSettings::default()`, or the file given by `--settings`, then the
//! options given on the command line on top (`--cutoff-hz`/`--order` select the Butterworth
//! smoother and, unless `--sequence` says otherwise, the paper's filter-then-project order).

use anyhow::{bail, Context};
use cli::accuracy::{compare, Comparison, Truth};
use filter::Cutoff;
use indicatif::ProgressBar;
use natcoord::Model;
use pipeline::{LoadedTrial, MarkerTrialExt, Outcome, ParameterSource, ProcessSettings, Sequence};
use projection::MetricKind;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Arguments of `kinecon process`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The model file (JSON, docs/MODEL_FORMAT.md).
    #[arg(long)]
    pub model: PathBuf,
    /// The marker trajectories: .trc (units from the header) or .c3d (its force platforms
    /// are the external forces `fp<k>` unless --forces is given).
    #[arg(long)]
    pub markers: PathBuf,
    /// External forces, OpenSim external-loads MOT/STO: columns `<name>_vx _vy _vz`,
    /// `<name>_px _py _pz` (optional free moment `<name>_torque_x _y _z`, or OpenSim's
    /// `ground_torque_*` for `ground_force`) for each name of the model's `forces` list,
    /// or as --external-loads or --assign-platforms say. A column group no force uses, and
    /// trial frames outside the file's time span, are warned about.
    #[arg(long)]
    pub forces: Option<PathBuf>,
    /// OpenSim ExternalLoads XML: each ExternalForce's force, point and torque columns
    /// applied to its `applied_to_body` (a body of the model; forces and points expressed in
    /// ground), instead of the model's `forces` list. Without --forces, its `<datafile>`
    /// (beside the XML) is the force file.
    #[arg(long = "external-loads", conflicts_with = "assign_platforms")]
    pub external_loads: Option<PathBuf>,
    /// Butterworth cutoff, Hz, or `auto` (Winter's residual analysis per coordinate).
    /// Selects the Butterworth smoother and the paper's filter-then-project sequence.
    #[arg(long = "cutoff-hz", value_parser = parse_cutoff)]
    pub cutoff_hz: Option<Cutoff>,
    /// Butterworth design order (1–8, SciPy's `butter`; the double pass doubles it).
    /// Selects the Butterworth smoother like --cutoff-hz.
    #[arg(long)]
    pub order: Option<usize>,
    /// Metric of the position, velocity and acceleration projections.
    #[arg(long, value_parser = parse_metric)]
    pub metric: Option<MetricKind>,
    /// A JSON file with a full ProcessSettings (every field optional; the `settings` object
    /// of a report.json works). Command-line options override it.
    #[arg(long)]
    pub settings: Option<PathBuf>,
    /// Constants of the rigid-body and joint equations: from the model file, or estimated
    /// from the trial (eq. 9).
    #[arg(long, value_parser = parse_parameters)]
    pub parameters: Option<ParameterSource>,
    /// Order of operations: joint_angles (default: inverse kinematics, joint angles
    /// smoothed, model driven through them), project_then_smooth (inverse kinematics, then
    /// the natural coordinates smoothed and projected), filter_then_project (the paper),
    /// driven (Silva–Ambrósio through the driven crate's Newton analysis).
    #[arg(long, value_parser = parse_sequence)]
    pub sequence: Option<Sequence>,
    /// `nearest`: each contact (loaded interval) of every column group of the force file
    /// (--forces) or of every C3D force platform goes to the candidate body whose segment
    /// is nearest (horizontally) to the centre of pressure, instead of the model's `forces`
    /// names; the assignment is printed and recorded in report.json, and a contact that
    /// lands on two feet at once is flagged. An error without forces to assign.
    #[arg(long = "assign-platforms", value_parser = ["nearest"])]
    pub assign_platforms: Option<String>,
    /// With --assign-platforms: the candidate bodies (comma separated, e.g. the feet);
    /// default the bodies of the model's `forces` list, else those no joint hangs from.
    #[arg(
        long = "platform-bodies",
        value_delimiter = ',',
        requires = "assign_platforms"
    )]
    pub platform_bodies: Vec<String>,
    /// C3D force platforms' offset: `auto` (default: each plate's quietest unloaded
    /// stretch, removed when it reads off zero), `none`, `zero` (FORCE_PLATFORM:ZERO; an
    /// error when it names no frames) or `FIRST:LAST` point frames (1-based, inclusive;
    /// outside the trial: an error). "Loaded" is decided on the offset-free vertical force.
    /// Given with a force file (no platforms used): an error.
    #[arg(long)]
    pub baseline: Option<String>,
    /// Vertical force, N, from which a platform or a force group counts as loaded (C3D
    /// centres of pressure, contacts of --assign-platforms).
    #[arg(long = "load-threshold", default_value_t = pipeline::LoadOptions::default().threshold_n)]
    pub load_threshold: f64,
    /// Alias of --sequence: `--method driven` runs the Silva–Ambrósio method.
    #[arg(long, value_parser = parse_sequence, conflicts_with = "sequence")]
    pub method: Option<Sequence>,
    /// Longest marker gap (frames) filled by a spline; longer gaps leave their frames empty
    /// and flagged (default 10).
    #[arg(long)]
    pub max_gap_frames: Option<usize>,
    /// joint_angles sequence: seconds at each trial end over which the result is blended
    /// with the spline of the inverse-kinematics natural coordinates (default 0.1; 0: off).
    #[arg(long = "end-blend-s")]
    pub end_blend_s: Option<f64>,
    /// Weight (0–1) of the natural-coordinate estimate at the trial's very ends in that blend
    /// (default 0.5).
    #[arg(long = "end-blend-weight")]
    pub end_blend_weight: Option<f64>,
    /// A directory with truth_natural.csv and truth_loads.csv: compare and plot against it.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Seconds left out at each end for the "interior" accuracy figures.
    #[arg(long, default_value_t = 0.1)]
    pub trim_s: f64,
    /// Output directory (created if needed).
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// No progress bars.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Do not write the plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Where joint moments are resolved in joint_moments.csv: jcs (default: orthogonal
    /// projection on each axis of the joint coordinate system), proximal or distal (the
    /// segment's anatomical z, x, y axes), global (the progression frame's). Needs a model
    /// with anatomical frames.
    #[arg(long = "moments-in", value_parser = parse_moment_frame)]
    pub moments_in: Option<gait::MomentFrame>,
    /// Body mass for the per-kg moments and powers, kg (default: the model's total mass).
    #[arg(long)]
    pub mass: Option<f64>,
}

use cli::options::{
    parse_cutoff, parse_metric, parse_moment_frame, parse_parameters, parse_sequence,
};

impl Args {
    /// The options that choose the settings (`cli::options`, shared with the Python module).
    pub fn settings_options(&self) -> cli::options::SettingsOptions {
        cli::options::SettingsOptions {
            settings: self.settings.clone(),
            cutoff_hz: self.cutoff_hz,
            order: self.order,
            metric: self.metric.clone(),
            parameters: self.parameters,
            sequence: self.sequence,
            method: self.method,
            max_gap_frames: self.max_gap_frames,
            end_blend_s: self.end_blend_s,
            end_blend_weight: self.end_blend_weight,
        }
    }

    /// The options that choose how the external loads are read (`cli::options`).
    pub fn load_args(&self) -> cli::options::LoadArgs {
        cli::options::LoadArgs {
            forces: self.forces.clone(),
            external_loads: self.external_loads.clone(),
            assign_nearest: self.assign_platforms.is_some(),
            platform_bodies: self.platform_bodies.clone(),
            baseline: self.baseline.clone(),
            load_threshold: self.load_threshold,
        }
    }
}

/// The settings of this run and where each override came from
/// ([`cli::options::resolve_settings`]).
pub fn resolve_settings(args: &Args) -> anyhow::Result<(ProcessSettings, Vec<String>)> {
    cli::options::resolve_settings(&args.settings_options())
}

/// Everything a run produced.
#[derive(Debug)]
pub struct Processed {
    /// The pipeline's result: whole, or for a trial processed in blocks whose results were
    /// not kept (`cli::block_out`) its per-frame record only — `corrected` and `baseline`
    /// empty, `loads` and `baseline_loads` with statuses and residuals but no joint loads.
    pub outcome: Outcome,
    /// RMS over the frames of the free joints' residual force, N (`None`: no free joint).
    pub free_residual_rms: Option<f64>,
    /// With `--truth`: the comparison.
    pub comparison: Option<Comparison>,
    /// Files written.
    pub outputs: Vec<PathBuf>,
    /// Notes for the user.
    pub notes: Vec<String>,
    /// Inputs or options without effect (or with part of theirs).
    pub warnings: Vec<String>,
    /// Which force columns went to which body, and why, one line each.
    pub forces: Vec<String>,
    /// Rate and frame count, units of the marker file.
    pub header: String,
    /// Wall time of the command's phases, s: `read_model`, `read_trial` (and `read_truth`),
    /// `processing`, `write_outputs` (and `plots`, written beside the tables), `report`.
    pub timings: Vec<(String, f64)>,
}

/// The line of the summary with the wall time of each phase.
fn wall_times(timings: &[(String, f64)]) -> String {
    let of = |names: &[&str]| -> f64 {
        timings
            .iter()
            .filter(|(n, _)| names.contains(&n.as_str()))
            .map(|(_, t)| t)
            .sum()
    };
    format!(
        "wall time: reading {:.3} s, processing {:.3} s, writing {:.3} s, report {:.3} s",
        of(&["read_model", "read_trial", "read_truth"]),
        of(&["processing"]),
        of(&["write_outputs"]),
        of(&["report"]),
    )
}

struct Progress {
    bar: ProgressBar,
}

impl Progress {
    fn new(quiet: bool, stages: u64) -> Progress {
        let bar = cli::progress::bar(
            stages,
            "{spinner} [{elapsed_precise}] {bar:24} {pos}/{len} {msg}",
            quiet,
        );
        if cli::progress::visible(quiet) {
            bar.enable_steady_tick(Duration::from_millis(120));
        }
        Progress { bar }
    }
    fn stage(&self, msg: &str) {
        self.bar.set_message(msg.to_string());
    }
    fn done(&self) {
        self.bar.inc(1);
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// The method's stages on the bar's message as each one ends.
impl pipeline::Observer for Progress {
    fn stage_done(&self, stage: pipeline::Stage, _seconds: f64) {
        self.bar
            .set_message(format!("processing: {} done", stage.description()));
    }
}

/// Runs `f` on a rayon worker (the calling output thread waits): the memory it allocates
/// then comes from the workers' heaps, which hold the processing's freed buffers, instead of
/// a new thread's fresh heap (fewer pages touched for the first time).
fn on_pool<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::scope(|_| f())
}

fn timed<T>(
    timings: &mut Vec<(String, f64)>,
    name: &str,
    f: impl FnOnce() -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    let t = Instant::now();
    let r = f()?;
    timings.push((name.to_string(), t.elapsed().as_secs_f64()));
    Ok(r)
}

/// The input files of a run (what the outputs must never replace).
pub fn input_paths(args: &Args) -> Vec<PathBuf> {
    let mut input_paths: Vec<PathBuf> = vec![args.model.clone(), args.markers.clone()];
    input_paths.extend(args.forces.iter().cloned());
    input_paths.extend(args.external_loads.iter().cloned());
    input_paths.extend(args.settings.iter().cloned());
    if let Some(d) = &args.truth {
        input_paths.push(d.join("truth_natural.csv"));
        input_paths.push(d.join("truth_loads.csv"));
    }
    input_paths
}

/// Where a run inside an output set ([`cli::output_set::OutputSet`]) writes: a path under
/// `target` (the set's folder as named in the report and on screen) is written, or read,
/// at the same place under `staging` (where the set is being written).
#[derive(Debug, Clone)]
pub struct Place {
    /// The staging folder of the set.
    pub staging: PathBuf,
    /// The set's folder, as named.
    pub target: PathBuf,
    /// Whether inputs may lie inside the set (written into it by the same run: `demo`'s
    /// inputs, `gait`'s model); otherwise every input is read where it is named.
    pub inputs_in_set: bool,
}

impl Place {
    /// The place of a set being written.
    pub fn of(set: &cli::output_set::OutputSet) -> Place {
        Place {
            staging: set.dir().to_path_buf(),
            target: set.target().to_path_buf(),
            inputs_in_set: true,
        }
    }

    /// Where `named` (a path under the set's folder) is in the staging folder.
    pub fn actual(&self, named: &Path) -> PathBuf {
        match named.strip_prefix(&self.target) {
            Ok(rel) if rel.as_os_str().is_empty() => self.staging.clone(),
            Ok(rel) => self.staging.join(rel),
            Err(_) => named.to_path_buf(),
        }
    }

    /// The name of `staged` (a path in the staging folder) once the set is committed.
    pub fn named(&self, staged: &Path) -> PathBuf {
        cli::output_set::publish(staged, &self.staging, &self.target)
    }

    /// `text` with the staging folder's name replaced by the set's.
    fn rename(&self, text: &str) -> String {
        text.replace(
            &self.staging.display().to_string(),
            &self.target.display().to_string(),
        )
    }
}

/// The arguments with every input read from where it is (see [`Place::actual`]).
fn read_args(args: &Args, place: &Place) -> Args {
    let mut a = args.clone();
    a.out = place.actual(&args.out);
    if !place.inputs_in_set {
        return a;
    }
    a.model = place.actual(&args.model);
    a.markers = place.actual(&args.markers);
    a.forces = args.forces.as_deref().map(|p| place.actual(p));
    a.external_loads = args.external_loads.as_deref().map(|p| place.actual(p));
    a.settings = args.settings.as_deref().map(|p| place.actual(p));
    a.truth = args.truth.as_deref().map(|p| place.actual(p));
    a
}

/// `kinecon process`'s arguments parsed as its command line is (what `gait` and `batch`
/// build for each trial: one parser, the command's own).
#[derive(clap::Parser)]
pub struct ProcessLine {
    /// The parsed arguments.
    #[command(flatten)]
    pub args: Args,
}

/// Runs `process` without printing: checks the inputs against `--out`, reads, processes,
/// and writes every output into `--out` as one set ([`cli::output_set::OutputSet`]).
pub fn execute(args: &Args) -> anyhow::Result<Processed> {
    let inputs = input_paths(args);
    let inputs: Vec<&Path> = inputs.iter().map(|p| p.as_path()).collect();
    let set = cli::output_set::OutputSet::begin("process", &args.out, &inputs)?;
    // no input lies inside the set (checked by `begin`): each is read where it is named
    let place = Place {
        inputs_in_set: false,
        ..Place::of(&set)
    };
    let p = execute_in(args, &place)?;
    set.commit()?;
    Ok(p)
}

/// Runs `process` into a set that is being written (no lock of its own): the outputs go to
/// `place.actual(args.out)`, the inputs under the set's folder are read from the staging
/// folder, and the report and the summary name every path as it will be once committed.
pub fn execute_in(args: &Args, place: &Place) -> anyhow::Result<Processed> {
    let progress = Progress::new(args.quiet, 5);
    let r = execute_inner(args, place, &progress);
    progress.finish();
    r
}

fn execute_inner(args: &Args, place: &Place, progress: &Progress) -> anyhow::Result<Processed> {
    // The worker threads start now, while the settings and the model are read, instead of
    // at the first parallel step (an error only means the pool exists already).
    let _ = rayon::ThreadPoolBuilder::new().build_global();
    if !(args.trim_s.is_finite() && args.trim_s >= 0.0) {
        bail!("--trim-s must be a finite number ≥ 0 (got {})", args.trim_s);
    }
    let rargs = read_args(args, place);
    let mut io_timings = Vec::new();
    progress.stage("reading inputs");
    let mut read = read_inputs(&rargs, &mut io_timings)?;
    read.notes = read.notes.iter().map(|n| place.rename(n)).collect();
    read.origin = read.origin.iter().map(|n| place.rename(n)).collect();
    progress.done();

    // Inputs the outputs must never replace.
    let input_paths = input_paths(&rargs);
    let inputs: Vec<&Path> = input_paths.iter().map(|p| p.as_path()).collect();

    progress.stage("processing: gaps, smoothing, projection, inverse dynamics");
    let t_process = Instant::now();
    let frames = read.loaded.input.time.len();
    // the whole trial's results are kept when the run needs them at the end (cli::block_out)
    let keep = if !read.settings.streams(frames) || needs_whole(args, &read.model) {
        cli::block_out::Keep::Whole
    } else {
        cli::block_out::Keep::Record {
            first_block: !args.no_plots,
        }
    };
    let mut tables = cli::block_out::BlockOutputs::create(
        &read.model,
        &read.loaded.markers.trial,
        frames,
        &rargs.out,
        &inputs,
        keep,
    )?;
    let streamed = pipeline::process_streamed(
        &read.model,
        &read.loaded.input,
        &read.settings,
        progress,
        &mut tables,
    )
    .map_err(|e| {
        let units = read.loaded.markers.trial.units.as_str();
        anyhow::anyhow!("{e}{}", likely_unit(&e, units))
    })
    .with_context(|| format!("processing {}", args.markers.display()))?;
    let blocks = streamed.blocks;
    let fin = tables.finish(streamed)?;
    // wall time of the whole processing (its stages overlap: the filtered-only branch runs
    // beside the corrected one), without the tables written as its blocks came
    io_timings.push((
        "processing".into(),
        t_process.elapsed().as_secs_f64() - fin.seconds,
    ));
    if !fin.whole {
        read.notes.push(format!(
            "the trial's {frames} frames were processed in {blocks} blocks of at most {} \
             (block_frames): the tables hold every frame{}",
            read.settings.block_frames,
            if args.no_plots {
                ""
            } else {
                ", the plots show the first block"
            }
        ));
    }
    let outcome = fin.outcome;
    // the anatomical angles and moments, before anything else is written
    let t_anat = Instant::now();
    let anatomical = cli::anatomical::tables(&outcome.model, &outcome, args.moments_in, args.mass)?;
    let cycles = match &anatomical {
        Ok(t) => cli::anatomical::cycles(
            &outcome.model,
            &read.loaded.input.forces,
            &outcome.corrected.q,
            &outcome.time,
            t,
        )?,
        Err(_) => Err("no joint angles or moments to cut into cycles".to_string()),
    };
    io_timings.push(("anatomical".into(), t_anat.elapsed().as_secs_f64()));
    progress.done();

    progress.stage("writing tables");
    let flag_reasons = cli::report::flagged_reasons(
        &read.model,
        &read.loaded.input.markers,
        &outcome.flagged_frames,
    );
    read.loaded.input.markers = Vec::new();
    let out = Outputs {
        args,
        read: &read,
        outcome: &outcome,
        plotted: fin.plotted.as_ref().unwrap_or(&outcome),
        inputs: &inputs,
        anatomical: &anatomical,
        cycles: &cycles,
        flag_reasons: &flag_reasons,
        dir: &rargs.out,
    };
    let mut written = out.write(&mut io_timings, fin.seconds)?;
    written.files.splice(0..0, fin.files);
    progress.done();

    progress.stage("report");
    let t_report = Instant::now();
    let mut outputs: Vec<PathBuf> = written.files.iter().map(|f| place.named(f)).collect();
    let report_path = rargs.out.join("report.json");
    outputs.push(place.named(&report_path));
    let mut report = out.report_json(written.comparison.as_ref(), &outputs, &io_timings);
    rename_strings(&mut report, place);
    // Pretty-printed, except the per-frame columns (last key), which stay on one line each
    // block so that long trials keep a small, readable file.
    let (head, end) = cli::report::pretty_around(&report, "frames")?;
    // the per-frame columns serialized straight into the file, after the rest
    let mut file =
        formats::AtomicFile::create_guarded(&report_path, &inputs).map_err(cli::io::flat)?;
    let w = file.writer();
    w.write_all(head.as_bytes())
        .map_err(anyhow::Error::from)
        .and_then(|_| cli::report::write_frames_columns(&outcome, w).map_err(anyhow::Error::from))
        .and_then(|_| w.write_all(end.as_bytes()).map_err(anyhow::Error::from))
        .with_context(|| format!("cannot write {}", report_path.display()))?;
    file.commit(false).map_err(cli::io::flat)?;
    io_timings.push(("report".into(), t_report.elapsed().as_secs_f64()));
    progress.done();

    Ok(Processed {
        outcome,
        free_residual_rms: fin.free_residual_rms,
        comparison: written.comparison,
        outputs,
        notes: read.notes,
        warnings: read
            .loaded
            .warnings
            .iter()
            .map(|w| place.rename(w))
            .collect(),
        forces: read
            .loaded
            .forces
            .iter()
            .map(|f| place.rename(&force_line(f)))
            .collect(),
        header: read.header,
        timings: io_timings,
    })
}

/// Whether a run needs the whole trial's results at the end (`cli::block_out`): `--truth`
/// (the comparison) or a model with anatomical frames (angles, moments, gait cycles).
fn needs_whole(args: &Args, model: &Model) -> bool {
    args.truth.is_some() || !gait::anatomy::anatomical_joints(model).is_empty()
}

/// Every string of `v` with the staging folder's name replaced by the set's (the report
/// names the files where they are once committed).
fn rename_strings(v: &mut serde_json::Value, place: &Place) {
    if place.staging == place.target {
        return;
    }
    match v {
        serde_json::Value::String(s) => {
            let r = place.rename(s);
            if r != *s {
                *s = r;
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|x| rename_strings(x, place)),
        serde_json::Value::Object(o) => o.values_mut().for_each(|x| rename_strings(x, place)),
        _ => {}
    }
}

/// What `process` read: the settings (and where each came from), the model, the trial and
/// the truth, with the notes for the user and the summary's header line.
struct Read {
    settings: ProcessSettings,
    origin: Vec<String>,
    model: Model,
    loaded: LoadedTrial,
    truth: Option<Truth>,
    notes: Vec<String>,
    header: String,
}

/// Reads the settings, the model, the trial (markers and forces) and the truth.
fn read_inputs(args: &Args, io_timings: &mut Vec<(String, f64)>) -> anyhow::Result<Read> {
    let (settings, origin) = resolve_settings(args)?;
    let model = timed(io_timings, "read_model", || {
        cli::io::read_model(&args.model)
    })?;
    let load_opts = cli::options::load_options(&args.load_args(), &model, &args.markers)?;
    // frames and memory checked from the marker file's header before it is read (TRC) ...
    // (in blocks when the run would keep only the per-frame record: see `execute_inner`)
    let block = settings
        .streaming_block()
        .filter(|_| !needs_whole(args, &model));
    pipeline::check_marker_file(&model, &args.markers, block).map_err(cli::io::flat)?;
    let mut loaded = timed(io_timings, "read_trial", || {
        pipeline::load_trial_with(&model, &args.markers, &load_opts).map_err(cli::io::flat)
    })?;
    // the model's markers are in `loaded.input` now: the file's copy of every marker's
    // positions is not needed again (its labels, units, rate and frames are)
    loaded.markers.trial.positions = Vec::new();
    // ... else (C3D) once it is read, before it is processed
    if pipeline::declared_frames(&args.markers).is_none() {
        let file = args.markers.display().to_string();
        pipeline::check_frames(&model, loaded.input.time.len(), &file, block)
            .map_err(cli::io::flat)?;
    }
    let truth = match &args.truth {
        Some(dir) => Some(timed(io_timings, "read_truth", || {
            Truth::read(dir, &model)
                .map_err(cli::io::flat)
                .with_context(|| format!("reading the truth in {}", dir.display()))
        })?),
        None => None,
    };
    let mut notes = loaded.notes.clone();
    if let Some(tr) = &truth {
        if tr.time.len() != loaded.input.time.len() {
            notes.push(format!(
                "the truth has {} frames, the trial {}: compared on the first {}",
                tr.time.len(),
                loaded.input.time.len(),
                tr.time.len().min(loaded.input.time.len())
            ));
        }
    }
    let trial = &loaded.markers.trial;
    let header = format!(
        "{} frames at {} Hz ({} s to {} s), {} of {} markers used, units {} → m",
        trial.n_frames,
        trial.rate_hz,
        trial.time(0),
        trial.time(trial.n_frames.saturating_sub(1)),
        model.markers().len(),
        trial.n_markers(),
        trial.units
    );
    Ok(Read {
        settings,
        origin,
        model,
        loaded,
        truth,
        notes,
        header,
    })
}

/// Everything the writers of one run share.
struct Outputs<'a> {
    args: &'a Args,
    read: &'a Read,
    outcome: &'a Outcome,
    /// What the plots show: the outcome, or the first block of a trial not kept whole.
    plotted: &'a Outcome,
    inputs: &'a [&'a Path],
    /// The anatomical tables, or why there are none.
    anatomical: &'a Result<gait::GaitTables, String>,
    /// The gait events and cycles, or why there are none.
    cycles: &'a Result<cli::anatomical::Cycles, String>,
    /// Why the flagged frames are flagged (runs of frames).
    flag_reasons: &'a [serde_json::Value],
    /// The folder the files are written into.
    dir: &'a Path,
}

/// What the writing phase gave: the comparison with the truth and the files written.
struct Written {
    comparison: Option<Comparison>,
    files: Vec<PathBuf>,
}

impl Outputs<'_> {
    /// Writes the per-frame record, the anatomical tables, the gait cycles and the plots,
    /// concurrently (each whole, through a temporary file and a rename; the kinematics,
    /// loads and corrected markers were written block by block, `tables_s` seconds).
    fn write(&self, io_timings: &mut Vec<(String, f64)>, tables_s: f64) -> anyhow::Result<Written> {
        let (out, outcome) = (self.dir, self.outcome);
        let t_write = Instant::now();
        let comparison = self
            .read
            .truth
            .as_ref()
            .map(|tr| compare(&self.read.model, outcome, tr, self.args.trim_s));
        // One thread per output: the formatting inside runs on the rayon pool, while a
        // thread that waits for its file to be written blocks no worker.
        let (frames, anat, plots) = std::thread::scope(|sc| {
            let frames = sc.spawn(|| self.write_frames());
            let plots = sc.spawn(|| self.write_plots());
            let anat = sc.spawn(|| {
                let mut files = match self.anatomical {
                    Ok(t) => cli::anatomical::write(out, &outcome.time, t, self.inputs)?,
                    Err(_) => Vec::new(),
                };
                if let Ok(c) = self.cycles {
                    files.push(cli::anatomical::write_cycles(out, c, self.inputs)?);
                    if !self.args.no_plots {
                        let plots = out.join("plots");
                        files.extend(cli::anatomical::write_panels(&plots, c, self.inputs)?);
                    }
                }
                Ok(files)
            });
            let join = |h: std::thread::ScopedJoinHandle<'_, anyhow::Result<Vec<PathBuf>>>| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("an output writer panicked")))
            };
            (
                join(frames),
                join(anat),
                plots
                    .join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("the plot writer panicked"))),
            )
        });
        let mut files = Vec::new();
        files.extend(frames?);
        files.extend(anat?);
        let (plot_files, plot_s) = plots?;
        io_timings.push((
            "write_outputs".into(),
            tables_s + t_write.elapsed().as_secs_f64(),
        ));
        if !self.args.no_plots {
            io_timings.push(("plots".into(), plot_s));
        }
        files.extend(plot_files);
        Ok(Written { comparison, files })
    }

    /// `frames.csv`: the per-frame report.
    fn write_frames(&self) -> anyhow::Result<Vec<PathBuf>> {
        let frames_path = self.dir.join("frames.csv");
        let header = cli::report::frames_header();
        cli::io::write_csv_rows(
            &frames_path,
            &header,
            self.outcome.time.len(),
            self.inputs,
            |k, row| cli::report::frames_row(self.outcome, k, |v| row.push(v)),
        )?;
        Ok(vec![frames_path])
    }

    /// The plots (none with `--no-plots`) and the seconds they took.
    fn write_plots(&self) -> anyhow::Result<(Vec<PathBuf>, f64)> {
        if self.args.no_plots {
            return Ok((Vec::new(), 0.0));
        }
        let t = Instant::now();
        let plot_dir = self.dir.join("plots");
        let files = on_pool(|| {
            cli::plots::write_plots(
                &plot_dir,
                &self.read.model,
                self.plotted,
                self.read.truth.as_ref(),
                self.inputs,
            )
        })?;
        Ok((files, t.elapsed().as_secs_f64()))
    }

    /// report.json without its per-frame columns (`frames`, written after it).
    fn report_json(
        &self,
        comparison: Option<&Comparison>,
        outputs: &[PathBuf],
        io_timings: &[(String, f64)],
    ) -> serde_json::Value {
        let (args, read, outcome) = (self.args, self.read, self.outcome);
        let (model, loaded) = (&read.model, &read.loaded);
        let trial = &loaded.markers.trial;
        let timings: Vec<serde_json::Value> = outcome
            .timings
            .iter()
            .chain(io_timings.iter())
            .map(|(s, t)| json!({"stage": s, "seconds": t}))
            .collect();
        let forces: Vec<serde_json::Value> = loaded
            .input
            .forces
            .iter()
            .map(|f| {
                json!({
                    "name": f.name,
                    "body": model.bodies().get(f.body).map(|b| b.name.clone()),
                    "samples": f.time.len(),
                    "free_moment": !f.torque.is_empty(),
                })
            })
            .collect();
        let gaps_filled: usize = outcome.gaps.iter().map(|g| g.filled_frames).sum();
        json!({
            "kinecon": {"version": env!("CARGO_PKG_VERSION"), "command": "process"},
            "inputs": {
                "model": args.model,
                "model_name": model.name(),
                "markers": {
                    "path": args.markers,
                    "format": loaded.markers.format,
                    "units": trial.units.as_str(),
                    "rate_hz": trial.rate_hz,
                    "frames": trial.n_frames,
                    "first_frame": trial.first_frame,
                    "markers_in_file": trial.n_markers(),
                    "markers_used": model.markers().iter().map(|m| m.name.clone()).collect::<Vec<_>>(),
                    "markers_unused": trial.unused_markers(model),
                },
                "forces": {
                    "source": loaded.forces_source,
                    "external_loads": args.external_loads,
                    "series": forces,
                    "assignment": loaded.forces,
                    "platform_offsets": loaded.markers.offsets,
                    "load_threshold_n": args.load_threshold,
                },
                "truth": args.truth,
                "trim_s": args.trim_s,
            },
            "settings": outcome.settings,
            "settings_origin": read.origin,
            "resolved": cli::report::resolved_json(outcome),
            "parameters": outcome.parameters,
            "estimated_markers": outcome
                .estimated_markers
                .iter()
                .map(|(name, c, frames)| serde_json::json!({"marker": name, "local": c, "frames": frames}))
                .collect::<Vec<_>>(),
            "gaps": {
                "max_gap_frames": outcome.settings.max_gap_frames,
                "frames_filled": gaps_filled,
                "markers": outcome.gaps,
                "flagged_frames": outcome.flagged_frames,
                "flagged_reasons": self.flag_reasons,
            },
            "outliers": {
                "settings": outcome.settings.outliers,
                "markers": outcome.outliers,
                "samples": outcome.outliers.iter().map(|o| o.frames.len()).sum::<usize>(),
            },
            "summary": cli::report::summary_json(outcome),
            "notes": read.notes,
            "warnings": loaded.warnings,
            "timings_s": timings,
            "outputs": outputs,
            "accuracy": comparison,
            "smoothing": outcome.smoothing,
            "problem_frames": cli::report::problem_frames_json(outcome),
            "anatomical": cli::anatomical::report_json(self.anatomical, args.moments_in.unwrap_or_default()),
            "gait_cycles": cli::anatomical::cycles_json(self.cycles),
        })
    }
}

/// One line on a force series: its columns' group, the body, and what decided it.
fn force_line(r: &pipeline::ForceRecord) -> String {
    let why = match &r.assigned_by {
        pipeline::AssignedBy::ModelFile => "the model file's forces[]".to_string(),
        pipeline::AssignedBy::ExternalLoads { file, force, line } => {
            format!("ExternalForce `{force}` of {file}, line {line}")
        }
        pipeline::AssignedBy::Automatic { contacts } => {
            let c: Vec<String> = contacts
                .iter()
                .map(|c| {
                    format!(
                        "{:.3}–{:.3} s ({:.0} %{})",
                        c.start_s,
                        c.end_s,
                        100.0 * c.share,
                        c.two_feet
                            .as_ref()
                            .map(|o| format!(", also {o}: two feet?"))
                            .unwrap_or_default()
                    )
                })
                .collect();
            format!("nearest segment, contacts {}", c.join(", "))
        }
    };
    format!("{} → {} ({why})", r.group, r.body)
}

/// For a trial refused at the wrong scale, the unit its numbers are likely in, given the
/// unit the file declares (`m`, `cm`, `mm`); empty otherwise.
fn likely_unit(e: &pipeline::PipelineError, declared: &str) -> String {
    e.likely_unit(declared)
        .map(|u| format!(". The file declares {declared}; its numbers look like {u}"))
        .unwrap_or_default()
}

/// The outliers line of the summary (empty when there were none): each marker with its
/// first frames (1-based, as the files number them).
fn outliers_line(o: &pipeline::Outcome) -> String {
    if o.outliers.is_empty() {
        return String::new();
    }
    let total: usize = o.outliers.iter().map(|m| m.frames.len()).sum();
    let each: Vec<String> = o
        .outliers
        .iter()
        .map(|m| {
            let shown: Vec<String> = m
                .frames
                .iter()
                .take(5)
                .map(|k| (k + 1).to_string())
                .collect();
            let more = if m.frames.len() > 5 { ", …" } else { "" };
            format!("{} frame(s) {}{more}", m.marker, shown.join(", "))
        })
        .collect();
    format!(
        "outliers: {total} marker sample(s) far from every other marker of their body, treated as gaps: {} (report.json: outliers)\n",
        each.join("; ")
    )
}

/// The short summary printed on stdout.
pub fn summary(p: &Processed, out: &Path) -> String {
    let o = &p.outcome;
    let mut s = format!("kinecon process: {}\n", p.header);
    if !p.forces.is_empty() {
        s += "external forces:\n";
        for l in &p.forces {
            s += &format!("  {l}\n");
        }
    }
    s += "settings:\n";
    for l in cli::report::settings_lines(o) {
        s += &format!("  {l}\n");
    }
    let filled: usize = o.gaps.iter().map(|g| g.filled_frames).sum();
    let gappy = o.gaps.iter().filter(|g| g.filled_frames > 0).count();
    s += &format!(
        "gaps: {filled} marker frame(s) filled over {gappy} marker(s); {} frame(s) flagged (left empty)\n",
        o.flagged_frames.len()
    );
    s += &outliers_line(o);
    let sm = cli::report::summary_json(o);
    s += &format!(
        "projection: {}/{} frames converged (at most {} iterations), max |C| {:.2e} → {:.2e}\n",
        sm["position_converged"],
        sm["frames"],
        sm["position_max_iterations"],
        sm["position_max_violation_before"]
            .as_f64()
            .unwrap_or(f64::NAN),
        sm["position_max_violation_after"]
            .as_f64()
            .unwrap_or(f64::NAN),
    );
    s += &format!(
        "inverse dynamics: {}/{} frames solved (largest equation-of-motion residual {:.2e})\n",
        sm["dynamics_solved"],
        sm["frames"],
        sm["dynamics_max_eom_residual"].as_f64().unwrap_or(f64::NAN),
    );
    s += &format!("{}\n", wall_times(&p.timings));
    s += &format!(
        "wrote {} files into {} (report.json, frames.csv, kinematics.csv, joint_loads.csv, markers_corrected.trc, filtered_only/, plots/{})\n",
        p.outputs.len(),
        out.display(),
        if p.outputs.iter().any(|f| f.ends_with("joint_angles.csv")) {
            "; joint_angles.csv, joint_moments.csv, joint_moments_Nm.csv, joint_powers.csv, gait_cycles.csv when cut into cycles"
        } else {
            ""
        }
    );
    if let Some(c) = &p.comparison {
        s += "\n";
        s += &cli::report::accuracy_tables(c);
    }
    s
}

/// Prints a run's notes and warnings (stderr) and its summary (stdout).
pub fn print_summary(p: &Processed, args: &Args) {
    for n in &p.notes {
        eprintln!("note: {n}");
    }
    for w in &p.warnings {
        eprintln!("warning: {w}");
    }
    print!("{}", summary(p, &args.out));
}

/// Runs `kinecon process`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let p = execute(&args)?;
    print_run(p, &args);
    Ok(())
}

/// Prints a run's notes, warnings and summary.
pub fn print_run(p: Processed, args: &Args) {
    print_summary(&p, args);
    // The command ends here: the trial's arrays are left to the kernel, which reclaims them
    // with the process, instead of being freed one by one first.
    std::mem::forget(p);
}
