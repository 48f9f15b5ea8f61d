//! `kinecon calibrate`: a subject's model file from a marker-set template and a static trial
//! (the `calibrate` crate does the work; this parses the arguments, writes the model and
//! prints what was computed).

use anyhow::{bail, Context};
use calibrate::{CalibrationReport, MarkerRole, Sex, Subject, Template, TrialAverage};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `kinecon calibrate`.
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("trial").required(true).args(["static_trial", "from_trial"])))]
pub struct Args {
    /// The marker-set template (JSON, docs/TEMPLATE_FORMAT.md), e.g.
    /// models/subject01/template.json.
    #[arg(long)]
    pub template: PathBuf,
    /// The static trial (.trc or .c3d): each marker's mean over the frames that have it.
    #[arg(long = "static")]
    pub static_trial: Option<PathBuf>,
    /// A motion trial (.trc or .c3d) to calibrate from instead of a static one: the
    /// template's segments averaged over the frames that have every marker it needs, placed
    /// in the frame whose segment lengths are nearest the means (docs/TEMPLATE_FORMAT.md).
    #[arg(long = "from-trial")]
    pub from_trial: Option<PathBuf>,
    /// Body mass, kg: the model's total mass (required unless the C3D's
    /// PROCESSING:Bodymass gives it; this wins over it).
    #[arg(long)]
    pub mass: Option<f64>,
    /// Body height, m (reported; wins over PROCESSING:Height).
    #[arg(long)]
    pub height: Option<f64>,
    /// Sex, for the anthropometric tables (male or female).
    #[arg(long, default_value = "male")]
    pub sex: Sex,
    /// A subject measurement the template needs, in metres (repeatable; wins over the C3D's
    /// PROCESSING group): --subject knee_width_r=0.105.
    #[arg(long = "subject", value_name = "NAME=METRES")]
    pub subject: Vec<String>,
    /// The model file to write (JSON, for `kinecon process --model`).
    #[arg(long)]
    pub out: PathBuf,
}

fn measurements(pairs: &[String]) -> anyhow::Result<BTreeMap<String, f64>> {
    let mut out = BTreeMap::new();
    for p in pairs {
        let Some((k, v)) = p.split_once('=') else {
            bail!("--subject {p}: expected NAME=METRES");
        };
        let x: f64 = v
            .trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("--subject {p}: `{v}` is not a number of metres"))?;
        if out.insert(k.trim().to_string(), x).is_some() {
            bail!("--subject {k}: given twice");
        }
    }
    Ok(out)
}

/// The subject from the arguments and, for a C3D trial, its PROCESSING group; the lines
/// saying where each value came from ([`cli::options::subject`]).
fn subject(args: &Args, trial: &Path) -> anyhow::Result<(Subject, Vec<String>)> {
    let given = cli::options::SubjectArgs {
        mass: args.mass,
        height: args.height,
        sex: args.sex,
        measurements: measurements(&args.subject)?,
    };
    cli::options::subject(&given, trial)
}

/// Runs `kinecon calibrate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let shown = args.out.clone();
    run_shown(args, &shown)
}

/// Runs `kinecon calibrate`, naming the model file `shown` on screen (`kinecon gait` writes
/// it into the staging folder of its set).
pub fn run_shown(args: Args, shown: &std::path::Path) -> anyhow::Result<()> {
    print!("{}", calibrate_to(&args, shown)?);
    Ok(())
}

/// Calibrates and writes the model file, returning what `kinecon calibrate` prints (the
/// model file named `shown`) instead of printing it.
pub fn calibrate_to(args: &Args, shown: &std::path::Path) -> anyhow::Result<String> {
    let template = Template::from_file(&args.template)?;
    let (trial_path, from_trial) = match (&args.static_trial, &args.from_trial) {
        (Some(p), None) => (p.clone(), false),
        (None, Some(p)) => (p.clone(), true),
        _ => bail!("give one of --static and --from-trial"),
    };
    let file = pipeline::read_markers(&trial_path).map_err(cli::io::flat)?;
    let (subject, sources) = subject(args, &trial_path)?;
    let context = || {
        format!(
            "calibrating {} on {}",
            args.template.display(),
            trial_path.display()
        )
    };
    let (c, average) = if from_trial {
        let t = calibrate::calibrate_from_trial(&template, &file.trial, &subject)
            .with_context(context)?;
        (t.calibration, Some(t.average))
    } else {
        let (pose, frames) = calibrate::static_pose(&file.trial);
        let c = calibrate::calibrate(&template, &pose, &frames, &subject).with_context(context)?;
        (c, None)
    };
    let json = serde_json::to_string_pretty(&c.model)?;
    formats::write_atomic_guarded(
        &args.out,
        &[&args.template, &trial_path],
        |w: &mut (dyn Write + Send)| {
            w.write_all(json.as_bytes())
                .and_then(|_| w.write_all(b"\n"))
                .map_err(|source| formats::FormatError::Io {
                    path: args.out.clone(),
                    action: "cannot write",
                    source,
                })
        },
    )?;
    let mut text = String::new();
    for s in &sources {
        text += &format!("{s}\n");
    }
    if let Some(a) = &average {
        text += &average_table(a);
    }
    let frames = average
        .as_ref()
        .map_or(file.trial.n_frames, |a| a.frames_averaged);
    text += &report_table(&c.report, frames);
    text += &format!(
        "kinecon calibrate: {} → {}\n",
        trial_path.display(),
        shown.display()
    );
    Ok(text)
}

/// The averaging of `--from-trial`: frames, reference frame, each segment's length and each
/// marker's distance to its segment's r_i with their spread.
fn average_table(a: &TrialAverage) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "from the motion trial: {} frames averaged (frames {}–{} have every marker the template needs); reference pose: frame {}",
        a.frames_averaged, a.window.0, a.window.1, a.reference_frame
    );
    let _ = writeln!(s, "segment        mean length (m)  SD (mm)");
    for g in &a.segments {
        let _ = writeln!(
            s,
            "{:<14} {:>15.4}  {:>7.2}",
            g.name,
            g.mean_length,
            g.sd_length * 1000.0
        );
    }
    let _ = writeln!(
        s,
        "marker        segment        distance to r_i (m)  SD (mm)  RMS in segment frame (mm)"
    );
    for m in &a.markers {
        let _ = writeln!(
            s,
            "{:<13} {:<14} {:>19.4}  {:>7.2}  {:>9.2}",
            m.name,
            m.segment,
            m.mean_distance,
            m.sd_distance * 1000.0,
            m.rms_local * 1000.0
        );
    }
    s.push('\n');
    s
}

/// The report as the tables a user checks: joint centres, segments, markers.
fn report_table(r: &CalibrationReport, static_frames: usize) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "joint centre            x (m)      y (m)      z (m)");
    for (n, p) in &r.joint_centres {
        let _ = writeln!(s, "{n:<20} {:>9.4}  {:>9.4}  {:>9.4}", p[0], p[1], p[2]);
    }
    let _ = writeln!(s, "\nsegment        length (m)  mass (kg)  inertia from");
    for g in &r.segments {
        let _ = writeln!(
            s,
            "{:<14} {:>9.4}  {:>9.3}  {}",
            g.name, g.length, g.mass, g.inertia_source
        );
    }
    let _ = writeln!(s, "total mass {:.3} kg", r.total_mass);
    let _ = writeln!(
        s,
        "\nmarker               role        frames (of {static_frames})"
    );
    for (n, role, f) in &r.markers {
        let role = match role {
            MarkerRole::Technical => "technical",
            MarkerRole::Anatomical => "anatomical",
        };
        let _ = writeln!(s, "{n:<20} {role:<11} {f}");
    }
    if !r.unused_markers.is_empty() {
        let _ = writeln!(
            s,
            "not used by the template: {}",
            r.unused_markers.join(", ")
        );
    }
    s
}
