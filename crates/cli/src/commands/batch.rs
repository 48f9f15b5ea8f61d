//! `kinecon batch`: a database of trials from a CSV manifest, trials in parallel.
//!
//! The manifest has a header and one row per trial. Columns:
//! * `name` — the trial's output folder under `--out` (letters, digits, `-`, `_`, `.`; unique);
//! * `markers` — the marker file (.trc or .c3d);
//! * `model` — the subject's model file, **or** `template` with `static` (a static trial)
//!   or `from_trial` (`true`: calibrate from the walk itself), with `mass`, `height`, `sex`
//!   as `kinecon calibrate` takes them: the trial's folder is then `kinecon gait`'s layout
//!   (`model.json` and one folder for the trial);
//! * optional `forces`, `external_loads`, `mass`, and any option of `kinecon process` by its
//!   name (`cutoff_hz` or `cutoff-hz`, `sequence`, `settings`, `baseline`, `no_plots`, …; a
//!   flag takes `true`/`false`, a repeatable option (`subject`, `platform_bodies`) its values
//!   separated by `;`); an empty cell is "not given".
//!
//! Relative paths are relative to the manifest's folder. Every row is checked (columns,
//! names, files, options as `kinecon process` parses them) before any trial runs; an unknown
//! column is an error naming it. Trials run in parallel (`--jobs`, default: one per core) on
//! one rayon pool, so a trial's own parallel loops share the cores when trials are fewer than
//! cores. A trial that fails is recorded with its message and the others go on; `summary.csv`
//! has a row per trial. A trial whose folder is already a complete set from an earlier run
//! is skipped (`--force` redoes it).

use anyhow::{bail, Context};
use clap::Parser;
use indicatif::ProgressBar;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `kinecon batch`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The manifest: CSV with a header, one row per trial (columns in `kinecon batch --help`'s
    /// module docs and docs/BATCH.md).
    #[arg(long)]
    pub manifest: PathBuf,
    /// Output folder: one folder per trial and summary.csv.
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// Trials processed at once (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Redo trials whose output folders are already complete.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// Columns that are the manifest's own (not `process` options).
const OWN: [&str; 9] = [
    "name",
    "markers",
    "model",
    "template",
    "static",
    "from_trial",
    "height",
    "sex",
    "subject",
];

/// `process` options whose value is a path (resolved against the manifest's folder).
const PATH_OPTIONS: [&str; 4] = ["forces", "external_loads", "settings", "truth"];

/// Options given several times on a command line: `;`-separated in one cell
/// (`subject`: `leg_length=0.92;knee_width=0.105`).
const REPEATED: [&str; 2] = ["subject", "platform_bodies"];

/// `process` options that are flags.
const FLAGS: [&str; 1] = ["no_plots"];

/// `process` options a manifest may not set (the batch sets them).
const RESERVED: [&str; 2] = ["out", "quiet"];

/// One manifest row, checked.
struct Row {
    /// 1-based line in the manifest (the header is line 1).
    line: usize,
    name: String,
    job: Job,
}

/// What a row runs.
enum Job {
    /// `kinecon process` with these arguments.
    Process(Box<super::process::Args>),
    /// `kinecon gait` (calibrate + process) with these arguments.
    Gait(Box<super::gait::Args>),
}

/// `kinecon gait`'s arguments, parsed as its command line is.
#[derive(Parser)]
struct GaitLine {
    #[command(flatten)]
    args: super::gait::Args,
}

/// The manifest's rows as column → cell (empty cells dropped), with their lines.
fn read_manifest(path: &Path) -> anyhow::Result<Vec<(usize, BTreeMap<String, String>)>> {
    let file = path.display();
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("{file}: cannot read the manifest"))?;
    let header: Vec<String> = rdr
        .headers()
        .with_context(|| format!("{file}: line 1: no header"))?
        .iter()
        .map(|h| h.trim_start_matches('\u{feff}').replace('-', "_"))
        .collect();
    let mut seen = std::collections::BTreeSet::new();
    for h in &header {
        if !seen.insert(h) {
            bail!("{file}: line 1: the column {h} appears twice");
        }
    }
    for required in ["name", "markers"] {
        if !header.iter().any(|h| h == required) {
            bail!(
                "{file}: line 1: no `{required}` column (the header has: {})",
                header.join(", ")
            );
        }
    }
    let mut rows = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let line = k + 2;
        let rec = rec.with_context(|| format!("{file}: line {line}"))?;
        let cells: BTreeMap<String, String> = header
            .iter()
            .zip(rec.iter())
            .filter(|(_, v)| !v.is_empty())
            .map(|(h, v)| (h.clone(), v.to_string()))
            .collect();
        if !cells.is_empty() {
            rows.push((line, cells));
        }
    }
    if rows.is_empty() {
        bail!("{file}: no trials (a header and no rows)");
    }
    Ok(rows)
}

/// A trial name that is one safe folder name.
fn check_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name != "."
        && name != ".."
        && name != "summary.csv"
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "name `{name}`: one folder name of letters, digits, `-`, `_` and `.` (not starting with `.`)"
        ))
    }
}

/// `--<option>` (and its value) for one cell; paths resolved against `base`.
fn push_option(
    line: &mut Vec<OsString>,
    key: &str,
    value: &str,
    base: &Path,
) -> Result<(), String> {
    if RESERVED.contains(&key) {
        return Err(format!("the column {key} is set by the batch itself"));
    }
    let flag = format!("--{}", key.replace('_', "-"));
    if FLAGS.contains(&key) {
        match value.to_ascii_lowercase().as_str() {
            "true" | "1" | "yes" => line.push(flag.into()),
            "false" | "0" | "no" => {}
            _ => return Err(format!("{key}: `{value}` is not true or false")),
        }
        return Ok(());
    }
    if REPEATED.contains(&key) {
        for item in value.split(';').map(str::trim).filter(|v| !v.is_empty()) {
            line.extend([flag.clone().into(), item.into()]);
        }
        return Ok(());
    }
    line.push(flag.into());
    if PATH_OPTIONS.contains(&key) || key == "markers" || key == "model" {
        line.push(base.join(value).into());
    } else {
        line.push(value.into());
    }
    Ok(())
}

/// The long options of `kinecon process`, as manifest columns (`cutoff_hz`).
fn process_options() -> Vec<String> {
    use clap::CommandFactory;
    super::process::ProcessLine::command()
        .get_arguments()
        .filter_map(|a| a.get_long().map(|l| l.replace('-', "_")))
        .collect()
}

/// The `process` job of a row with a `model`.
fn process_job(
    cells: &BTreeMap<String, String>,
    known: &[String],
    base: &Path,
    out: &Path,
) -> Result<Job, String> {
    let mut line: Vec<OsString> = vec!["process".into()];
    for (k, v) in cells {
        if !OWN.contains(&k.as_str()) && !known.contains(k) {
            return Err(format!(
                "the column {k} is neither a manifest column ({}) nor an option of `kinecon process` ({})",
                OWN.join(", "),
                known.join(", ")
            ));
        }
        match k.as_str() {
            "name" => {}
            "markers" | "model" => push_option(&mut line, k, v, base)?,
            own if OWN.contains(&own) => {
                return Err(format!("the column {k} is for rows with a template"))
            }
            _ => push_option(&mut line, k, v, base)?,
        }
    }
    line.extend(["--quiet".into(), "--out".into(), out.into()]);
    super::process::ProcessLine::try_parse_from(line)
        .map(|p| Job::Process(Box::new(p.args)))
        .map_err(|e| clap_message(&e))
}

/// The `gait` job of a row with a `template`.
fn gait_job(cells: &BTreeMap<String, String>, base: &Path, out: &Path) -> Result<Job, String> {
    let mut line: Vec<OsString> = vec!["gait".into()];
    for (k, v) in cells {
        match k.as_str() {
            "name" => {}
            "template" | "static" => {
                line.extend([format!("--{k}").into(), base.join(v).into()]);
            }
            "markers" => line.extend(["--trial".into(), base.join(v).into()]),
            "from_trial" => match v.to_ascii_lowercase().as_str() {
                "true" | "1" | "yes" => line.push("--from-trial".into()),
                "false" | "0" | "no" => {}
                _ => return Err(format!("from_trial: `{v}` is not true or false")),
            },
            "forces" | "external_loads" => {
                line.extend([format!("--{}", k.replace('_', "-")).into(), base.join(v).into()]);
            }
            "mass" | "height" | "sex" | "subject" | "moments_in" | "no_plots" => {
                push_option(&mut line, k, v, base)?
            }
            other => {
                return Err(format!(
                    "the column {other} is not taken by rows with a template (they run `kinecon gait`: template, static or from_trial, markers, forces, external_loads, mass, height, sex, subject, moments_in, no_plots)"
                ))
            }
        }
    }
    line.extend(["--quiet".into(), "--out".into(), out.into()]);
    GaitLine::try_parse_from(line)
        .map(|p| Job::Gait(Box::new(p.args)))
        .map_err(|e| clap_message(&e))
}

/// clap's error without its usage lines.
fn clap_message(e: &clap::Error) -> String {
    let s = e.to_string();
    s.lines()
        .next()
        .unwrap_or("")
        .trim_start_matches("error: ")
        .to_string()
}

/// Every row checked into a job, or the first problem with its line.
fn rows(args: &Args) -> anyhow::Result<Vec<Row>> {
    let base = args
        .manifest
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let file = args.manifest.display();
    let mut names = std::collections::BTreeSet::new();
    let known = process_options();
    let mut out = Vec::new();
    for (line, cells) in read_manifest(&args.manifest)? {
        let at = |m: String| anyhow::anyhow!("{file}: line {line}: {m}");
        let name = cells
            .get("name")
            .cloned()
            .ok_or_else(|| at("no name".into()))?;
        check_name(&name).map_err(at)?;
        if !names.insert(name.clone()) {
            return Err(at(format!("the name {name} is used twice")));
        }
        let dir = args.out.join(&name);
        let job = match (cells.contains_key("model"), cells.contains_key("template")) {
            (true, false) => process_job(&cells, &known, &base, &dir),
            (false, true) => gait_job(&cells, &base, &dir),
            (true, true) => Err("give model or template, not both".into()),
            (false, false) => Err("no model (or template) for this trial".into()),
        }
        .map_err(at)?;
        out.push(Row { line, name, job });
    }
    Ok(out)
}

/// One trial's line of summary.csv.
struct Outcome {
    name: String,
    status: &'static str,
    message: String,
    frames: Option<usize>,
    converged: Option<usize>,
    solved: Option<usize>,
    flagged: Option<usize>,
    residual_rms_n: Option<f64>,
    wall_s: f64,
}

/// The summary of one processed trial.
fn outcome_of(name: &str, p: &super::process::Processed, wall_s: f64) -> Outcome {
    let sm = cli::report::summary_json(&p.outcome);
    let n = |k: &str| sm[k].as_u64().map(|v| v as usize);
    Outcome {
        name: name.into(),
        status: "ok",
        message: String::new(),
        frames: n("frames"),
        converged: n("position_converged"),
        solved: n("dynamics_solved"),
        flagged: n("flagged_frames"),
        residual_rms_n: p.free_residual_rms,
        wall_s,
    }
}

/// Runs one row.
fn run_row(row: &Row) -> Outcome {
    let t = Instant::now();
    let result = match &row.job {
        Job::Process(a) => super::process::execute(a).map(|p| vec![p]),
        Job::Gait(a) => super::gait::execute(a, false),
    };
    let wall = t.elapsed().as_secs_f64();
    match result {
        Ok(ps) => match ps.last() {
            Some(p) => outcome_of(&row.name, p, wall),
            None => failed(&row.name, "no trial was processed".into(), wall),
        },
        Err(e) => failed(&row.name, format!("{e:#}"), wall),
    }
}

fn failed(name: &str, message: String, wall_s: f64) -> Outcome {
    Outcome {
        name: name.into(),
        status: "failed",
        message,
        frames: None,
        converged: None,
        solved: None,
        flagged: None,
        residual_rms_n: None,
        wall_s,
    }
}

/// Writes summary.csv (whole, temporary file + rename).
fn write_summary(path: &Path, rows: &[Outcome]) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let opt = |v: Option<usize>| v.map(|x| x.to_string()).unwrap_or_default();
    w.write_record([
        "name",
        "status",
        "frames",
        "position_converged",
        "dynamics_solved",
        "flagged_frames",
        "residual_rms_n",
        "wall_s",
        "message",
    ])?;
    for r in rows {
        w.write_record([
            r.name.clone(),
            r.status.into(),
            opt(r.frames),
            opt(r.converged),
            opt(r.solved),
            opt(r.flagged),
            r.residual_rms_n
                .map(|x| format!("{x:.3}"))
                .unwrap_or_default(),
            format!("{:.3}", r.wall_s),
            r.message.clone(),
        ])?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    let text = String::from_utf8(bytes)?;
    cli::io::write_text(path, &text, &[])
}

/// The progress bar over trials (hidden unless stderr is a terminal and not `--quiet`).
fn bar(n: usize, quiet: bool) -> ProgressBar {
    cli::progress::bar(
        n as u64,
        "[{elapsed_precise}] {bar:30} {pos}/{len} trials, about {eta} left {msg}",
        quiet,
    )
}

/// Runs `kinecon batch`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    let rows = rows(&args)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create the output directory {}", args.out.display()))?;
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("starting the worker threads")?;
    let t0 = Instant::now();
    let progress = bar(rows.len(), args.quiet);
    let outcomes: Vec<Outcome> = pool.install(|| {
        rows.par_iter()
            .map(|row| {
                let o = if !args.force && complete(&args.out.join(&row.name)) {
                    Outcome {
                        status: "skipped",
                        message: "complete from an earlier run (--force redoes it)".into(),
                        ..failed(&row.name, String::new(), 0.0)
                    }
                } else {
                    run_row(row)
                };
                progress.inc(1);
                if o.status == "failed" {
                    progress.println(format!(
                        "{} (line {}): failed: {}",
                        row.name, row.line, o.message
                    ));
                }
                o
            })
            .collect()
    });
    progress.finish_and_clear();
    let summary = args.out.join("summary.csv");
    write_summary(&summary, &outcomes)?;
    let count = |s: &str| outcomes.iter().filter(|o| o.status == s).count();
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "kinecon batch: {} trials in {wall:.1} s ({:.1} trials/min, {jobs} at once): {} ok, {} skipped, {} failed; {}",
        outcomes.len(),
        60.0 * (outcomes.len() - count("skipped")) as f64 / wall.max(1e-9),
        count("ok"),
        count("skipped"),
        count("failed"),
        summary.display()
    );
    if count("failed") > 0 {
        bail!(
            "{} of {} trials failed (their messages are in {})",
            count("failed"),
            outcomes.len(),
            summary.display()
        );
    }
    Ok(())
}

/// Whether `dir` holds a complete output set of an earlier run (its marker file is written
/// last, at the commit: [`cli::output_set::MARKER`]).
fn complete(dir: &Path) -> bool {
    dir.join(cli::output_set::MARKER).is_file()
}
