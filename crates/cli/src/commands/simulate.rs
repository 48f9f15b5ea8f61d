//! `kinecon simulate`: forward dynamics of a model driven by joint torques and external
//! forces (crate `driven`, docs/DRIVEN.md): the index-1 equations of motion integrated by
//! RK4 with coordinate projection and/or Baumgarte stabilisation.
//!
//! Inputs: the model, the torques in the layout of `truth_loads.csv` (`time` and one
//! `<joint>_tau` column per revolute joint; `<joint>_tau_x _y _z` for a spherical joint,
//! global components), the external forces as OpenSim external-loads columns
//! (`<name>_vx _vy _vz`, `<name>_px _py _pz`, optional `<name>_torque_x _y _z`, names from
//! the model file's `forces`), and optionally the initial state as the first row of a file
//! in the layout of `truth_natural.csv` (default: the reference configuration at rest).
//!
//! Outputs in `--out`: `kinematics.csv` (truth_natural.csv layout), `joints.csv`
//! (truth_joints.csv layout: time, q1…, qd1…, qdd1…) and `report.json` (settings, drift,
//! timing).

use anyhow::{bail, Context};
use driven::{SimulationSettings, Stabilization, TorqueInterpolation, TorqueSeries};
use invdyn::ExternalForceSeries;
use natcoord::{Model, NB};
use std::path::{Path, PathBuf};

/// Stabilisation choices on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum StabArg {
    /// Coordinate projection after each step.
    Projection,
    /// Baumgarte stabilisation (--alpha, --beta).
    Baumgarte,
    /// Both.
    Both,
    /// None (the drift is only measured).
    None,
}

/// Torque interpolation on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum InterpArg {
    /// Linear between samples.
    Linear,
    /// Not-a-knot cubic spline.
    Cubic,
}

/// Arguments of `kinecon simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model file (JSON).
    #[arg(long)]
    pub model: PathBuf,
    /// Joint torques, CSV in the truth_loads.csv layout (time, `<joint>_tau` columns).
    #[arg(long)]
    pub torques: PathBuf,
    /// External forces, OpenSim MOT/STO (external-loads columns); none if omitted.
    #[arg(long)]
    pub forces: Option<PathBuf>,
    /// Output directory (created if needed).
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// Initial state: the first row of a CSV in the truth_natural.csv layout
    /// (default: the model's reference configuration at rest).
    #[arg(long)]
    pub initial: Option<PathBuf>,
    /// Integration step, s.
    #[arg(long, default_value_t = 0.0025)]
    pub dt: f64,
    /// End time, s (default: the last torque sample).
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Drift control.
    #[arg(long, value_enum, default_value_t = StabArg::Projection)]
    pub stabilization: StabArg,
    /// Baumgarte α, 1/s.
    #[arg(long, default_value_t = driven::DEFAULT_BAUMGARTE_ALPHA)]
    pub alpha: f64,
    /// Baumgarte β, 1/s.
    #[arg(long, default_value_t = driven::DEFAULT_BAUMGARTE_BETA)]
    pub beta: f64,
    /// Torque interpolation between samples.
    #[arg(long, value_enum, default_value_t = InterpArg::Linear)]
    pub torque_interpolation: InterpArg,
    /// Write every N-th step (default: the torque file's sampling interval when it is a
    /// multiple of the step, else every step).
    #[arg(long)]
    pub record_every: Option<usize>,
}

/// Torques of every driver row from a table in the truth_loads.csv layout, read from
/// `file` (`lines`: the file's line of each data row): a missing column, fewer than two rows
/// or a torque that is not a finite number is an error naming the file (and the line and
/// column).
pub fn torques_from_table(
    model: &Model,
    t: &formats::Table,
    file: &str,
    lines: &[usize],
) -> anyhow::Result<TorqueSeries> {
    let time = t
        .time()
        .with_context(|| format!("{file}: the torque file has no time column"))?
        .to_vec();
    if time.len() < 2 {
        bail!(
            "{file}: {} data row(s); the torques need at least 2 samples",
            time.len()
        );
    }
    let mut cols: Vec<(String, &[f64])> = Vec::new();
    for j in model.joints() {
        // one column per driver row (a free joint: residual force then moment, as
        // `invdyn::loads_header` writes them)
        for c in j.kind.driver_labels() {
            let nm = format!("{}_{c}", j.name);
            let col = t
                .column(&nm)
                .with_context(|| format!("{file}: the torque file has no column {nm}"))?;
            cols.push((nm, col));
        }
    }
    for (nm, c) in &cols {
        if let Some(k) = c.iter().position(|v| !v.is_finite()) {
            let line = lines
                .get(k)
                .map_or(String::new(), |l| format!(", line {l}"));
            bail!(
                "{file}{line}, column {nm}: torque {} is not a finite number (an empty field?)",
                c[k]
            );
        }
    }
    let values = (0..time.len())
        .map(|k| cols.iter().map(|(_, c)| c[k]).collect())
        .collect();
    Ok(TorqueSeries { time, values })
}

/// External force series of the model's `forces` from an external-loads table.
pub fn forces_from_table(
    model: &Model,
    t: &formats::Table,
    file: &str,
) -> anyhow::Result<Vec<ExternalForceSeries>> {
    let time = t
        .time()
        .with_context(|| format!("{file}: the force file has no time column"))?
        .to_vec();
    let mut out = Vec::new();
    for f in model.forces() {
        let col3 = |s: [&str; 3]| -> Option<Vec<[f64; 3]>> {
            let c: Vec<&[f64]> = s
                .iter()
                .map(|x| t.column(&format!("{}_{x}", f.name)))
                .collect::<Option<_>>()?;
            Some(
                (0..time.len())
                    .map(|k| [c[0][k], c[1][k], c[2][k]])
                    .collect(),
            )
        };
        let force = col3(["vx", "vy", "vz"]);
        let point = col3(["px", "py", "pz"]);
        let (force, point) = match (force, point) {
            (Some(f), Some(p)) => (f, p),
            (None, None) => continue,
            _ => bail!(
                "{file}: force {}: the file must have both {0}_vx/_vy/_vz and {0}_px/_py/_pz",
                f.name
            ),
        };
        out.push(ExternalForceSeries {
            name: f.name.clone(),
            body: f.body,
            time: time.clone(),
            force,
            point,
            torque: col3(["torque_x", "torque_y", "torque_z"]).unwrap_or_default(),
        });
    }
    Ok(out)
}

/// (q, q̇) from the first row of a table in the truth_natural.csv layout.
pub fn initial_from_table(
    model: &Model,
    t: &formats::Table,
    file: &str,
) -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
    if t.n_rows() == 0 {
        bail!("{file}: the initial-state file has no row");
    }
    let mut q = Vec::with_capacity(model.n_coords());
    let mut qd = Vec::with_capacity(model.n_coords());
    for b in model.bodies() {
        for (suffix, out) in [("", &mut q), ("_d", &mut qd)] {
            for c in natcoord::COORD_NAMES {
                let nm = format!("{}_{c}{suffix}", b.name);
                out.push(
                    t.column(&nm).with_context(|| {
                        format!("{file}: the initial-state file has no column {nm}")
                    })?[0],
                );
            }
        }
    }
    Ok((q, qd))
}

fn write_table(path: &Path, labels: Vec<String>, rows: &[Vec<f64>]) -> anyhow::Result<()> {
    let columns = (0..labels.len())
        .map(|c| rows.iter().map(|r| r[c]).collect())
        .collect();
    let table = formats::Table::new(labels, columns)?;
    formats::csv::write(path, &table).with_context(|| format!("writing {}", path.display()))
}

/// Runs `kinecon simulate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let inputs: Vec<&Path> = [Some(&args.model), Some(&args.torques)]
        .into_iter()
        .chain([args.forces.as_ref(), args.initial.as_ref()])
        .flatten()
        .map(|p| p.as_path())
        .collect();
    let set = cli::output_set::OutputSet::begin("simulate", &args.out, &inputs)?;
    let model = cli::io::read_model(&args.model)?;
    if model.bodies().len() > driven::MAX_SIMULATED_BODIES {
        bail!(
            "{}: the model has {} bodies, more than the {} the forward dynamics supports \
             (driven::MAX_SIMULATED_BODIES: its dense solver's time grows with the cube of the \
             coordinates)",
            args.model.display(),
            model.bodies().len(),
            driven::MAX_SIMULATED_BODIES
        );
    }
    let (tt, lines) = formats::csv::read_with_lines(&args.torques)
        .map_err(cli::io::flat)
        .context("reading the torques")?;
    let torques_file = args.torques.display().to_string();
    let torques = torques_from_table(&model, &tt, &torques_file, &lines)?;
    check_steps(&args, &torques.time)?;
    let forces = match &args.forces {
        Some(p) => {
            let t = formats::mot::read(p).with_context(|| format!("reading {}", p.display()))?;
            forces_from_table(&model, &t, &p.display().to_string())?
        }
        None => Vec::new(),
    };
    let (q0, qd0) = match &args.initial {
        Some(p) => {
            let t = formats::csv::read(p).with_context(|| format!("reading {}", p.display()))?;
            initial_from_table(&model, &t, &p.display().to_string())?
        }
        None => (model.reference_q(), vec![0.0; model.n_coords()]),
    };
    let settings = simulation_settings(&args, &torques.time);
    let stabilization = settings.stabilization;
    let clock = std::time::Instant::now();
    let sim = simulate_with_progress(&model, (&torques, &forces), (&q0, &qd0), &settings)
        .with_context(|| {
            format!(
                "simulating {} with the torques of {torques_file}",
                args.model.display()
            )
        })?;
    let seconds = clock.elapsed().as_secs_f64();

    write_tables(set.dir(), &model, &sim)?;
    let angle_joints: Vec<&str> = driven::angle_drivers(&model)
        .iter()
        .map(|d| model.joints()[d.joint].name.as_str())
        .collect();
    let report = serde_json::json!({
        "model": model.name(),
        "torques": args.torques.display().to_string(),
        "forces": args.forces.as_ref().map(|p| p.display().to_string()),
        "initial": args.initial.as_ref().map(|p| p.display().to_string()),
        "integrator": "rk4",
        "settings": sim.settings,
        "steps": sim.steps,
        "frames_written": sim.n_frames(),
        "joint_angle_columns": angle_joints,
        "drift": sim.drift,
        "wall_seconds": seconds,
    });
    let text = serde_json::to_string_pretty(&report)?;
    let p = set.path("report.json");
    formats::write_atomic(&p, |w| {
        w.write_all(text.as_bytes())
            .map_err(|source| formats::FormatError::Io {
                path: p.clone(),
                action: "cannot write",
                source,
            })
    })?;
    set.commit()?;
    println!(
        "kinecon simulate: {} steps of {} s to t = {} s ({}), max|C| {:.1e}, max|C_q q̇| {:.1e} → {}",
        sim.steps,
        settings.dt,
        sim.time.last().copied().unwrap_or(f64::NAN),
        stabilization.name(),
        sim.drift.max_position,
        sim.drift.max_velocity,
        args.out.display()
    );
    Ok(())
}

/// Refuses, before anything runs, a `--dt` that makes more than [`driven::MAX_STEPS`] steps
/// over the span simulated (the torques' first time to `--t-end` or their last time).
fn check_steps(args: &Args, time: &[f64]) -> anyhow::Result<()> {
    let (Some(&t0), Some(&t1)) = (time.first(), time.last()) else {
        return Ok(());
    };
    let t_end = args.t_end.unwrap_or(t1);
    let span = t_end - t0;
    if !(args.dt > 0.0 && args.dt.is_finite() && span > 0.0) {
        return Ok(()); // the settings' own checks name these
    }
    let steps = driven::step_count(span, args.dt);
    if !(steps <= driven::MAX_STEPS as f64) {
        bail!(
            "--dt {} s over the {span} s simulated ({t0} s to {t_end} s) makes {steps:.3e} steps, more than the {} allowed (driven::MAX_STEPS): raise --dt or lower --t-end",
            args.dt,
            driven::MAX_STEPS
        );
    }
    Ok(())
}

/// Steps from which a run shows its progress on stderr (when stderr is a terminal).
const PROGRESS_FROM_STEPS: usize = 100_000;

/// [`driven::simulate_observed`] with a progress bar on stderr for a long run when stderr is
/// a terminal (updated every 1024 steps).
fn simulate_with_progress(
    model: &Model,
    (torques, forces): (&TorqueSeries, &[ExternalForceSeries]),
    (q0, qd0): (&[f64], &[f64]),
    settings: &SimulationSettings,
) -> Result<driven::Simulation, driven::DrivenError> {
    let mut bar: Option<indicatif::ProgressBar> = None;
    let visible = cli::progress::visible(false);
    let mut progress = |done: usize, all: usize| {
        if !visible || all < PROGRESS_FROM_STEPS || (done % 1024 != 0 && done != all) {
            return;
        }
        let b = bar.get_or_insert_with(|| {
            cli::progress::bar(
                all as u64,
                "simulate [{elapsed_precise}] {bar:24} {pos}/{len} steps, {eta} left",
                false,
            )
        });
        b.set_position(done as u64);
        if done == all {
            b.finish_and_clear();
        }
    };
    driven::simulate_observed(model, torques, forces, q0, qd0, settings, &mut progress)
}

/// The simulation settings of the arguments; frames are recorded at the torque table's
/// interval when it is a whole number of steps (unless `--record-every` says otherwise).
fn simulation_settings(args: &Args, time: &[f64]) -> SimulationSettings {
    let record_every = args.record_every.unwrap_or_else(|| {
        let h = time.get(1).zip(time.first()).map(|(b, a)| b - a);
        match h {
            Some(h) if h > 0.0 && args.dt > 0.0 => {
                let r = (h / args.dt).round();
                if r >= 1.0 && (r * args.dt - h).abs() < 1e-9 * h {
                    r as usize
                } else {
                    1
                }
            }
            _ => 1,
        }
    });
    let stabilization = match args.stabilization {
        StabArg::Projection => Stabilization::Projection,
        StabArg::None => Stabilization::None,
        StabArg::Baumgarte => Stabilization::Baumgarte {
            alpha: args.alpha,
            beta: args.beta,
        },
        StabArg::Both => Stabilization::Both {
            alpha: args.alpha,
            beta: args.beta,
        },
    };
    SimulationSettings {
        dt: args.dt,
        t_start: time.first().copied().unwrap_or(0.0),
        t_end: args.t_end,
        stabilization,
        torque_interpolation: match args.torque_interpolation {
            InterpArg::Linear => TorqueInterpolation::Linear,
            InterpArg::Cubic => TorqueInterpolation::Cubic,
        },
        record_every,
        ..SimulationSettings::default()
    }
}

/// `kinematics.csv` (layout of `truth_natural.csv`) and `joints.csv` (angles, rates and
/// accelerations of the angle drivers) of the simulation.
fn write_tables(out: &Path, model: &Model, sim: &driven::Simulation) -> anyhow::Result<()> {
    let n = model.n_coords();
    let rows: Vec<Vec<f64>> = (0..sim.n_frames())
        .map(|k| {
            let r = k * n..(k + 1) * n;
            let mut row = vec![sim.time[k]];
            for b in 0..model.bodies().len() {
                let o = r.start + NB * b;
                row.extend_from_slice(&sim.q[o..o + NB]);
                row.extend_from_slice(&sim.qd[o..o + NB]);
                row.extend_from_slice(&sim.qdd[o..o + NB]);
            }
            row
        })
        .collect();
    write_table(
        &out.join("kinematics.csv"),
        natcoord::natural_csv_header(model),
        &rows,
    )?;
    let na = sim.n_angles;
    let mut labels = vec!["time".to_string()];
    for prefix in ["q", "qd", "qdd"] {
        labels.extend((1..=na).map(|k| format!("{prefix}{k}")));
    }
    let rows: Vec<Vec<f64>> = (0..sim.n_frames())
        .map(|k| {
            let r = k * na..(k + 1) * na;
            [
                &[sim.time[k]][..],
                &sim.joint_angles[r.clone()],
                &sim.joint_rates[r.clone()],
                &sim.joint_accels[r],
            ]
            .concat()
        })
        .collect();
    write_table(&out.join("joints.csv"), labels, &rows)
}
