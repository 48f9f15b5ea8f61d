//! `kinecon convert`: C3D → TRC (all markers) + OpenSim external-loads MOT (force platforms).

use anyhow::bail;
use formats::c3d::{self, Baseline, PlatformOptions};
use std::path::{Path, PathBuf};

/// Arguments of `kinecon convert`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The C3D file to convert.
    pub input: PathBuf,
    /// Output directory (created if needed). Writes `<stem>.trc` and, when the file has
    /// force platforms, `<stem>_forces.mot`.
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// Vertical force (N) below which a plate counts as unloaded: COP, force and free
    /// moment are written as 0 there.
    #[arg(long, default_value_t = 20.0)]
    pub threshold: f64,
    /// Subtract the mean of an unloaded window from each plate's channels:
    /// `FIRST:LAST` point frames (1-based, inclusive, counted from the first frame of the
    /// file; outside the trial: an error), `zero` to use FORCE_PLATFORM:ZERO (an error when
    /// it names no frames), `auto` for each plate's quietest unloaded stretch (removed when
    /// it reads off zero), or `none`. Default: none.
    #[arg(long)]
    pub baseline: Option<String>,
}

pub use cli::options::parse_baseline;

/// Labels made unique for the TRC: a repeated label gets `_2`, `_3`, ... (the C3D
/// description of each renamed point is printed).
pub(crate) fn unique_labels(labels: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(labels.len());
    for l in labels {
        let base = l.replace(['\t', '\n', '\r'], " ").trim().to_string();
        let mut name = base.clone();
        let mut k = 1;
        while out.contains(&name) {
            k += 1;
            name = format!("{base}_{k}");
        }
        out.push(name);
    }
    out
}

/// Runs the conversion.
pub fn run(args: Args) -> anyhow::Result<()> {
    let input = args.input.as_path();
    let ext = input
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if ext != "c3d" {
        bail!(
            "{}: `kinecon convert` reads C3D files (.c3d)",
            input.display()
        );
    }
    if !(args.threshold.is_finite() && args.threshold >= 0.0) {
        bail!("--threshold must be a non-negative number");
    }
    // the TRC and the MOT are one set
    let set = cli::output_set::OutputSet::begin("convert", &args.out, &[input])?;
    let trial = c3d::read(input)?;
    // the force table first: a bad --baseline is refused before anything is written
    let forces = forces_of(&args, &trial)?;
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "trial".into());

    let mut markers = trial.markers.clone();
    markers.labels = unique_labels(&markers.labels);
    let trc_path = set.path(format!("{stem}.trc"));
    write_guarded(&trc_path, input, |p| formats::trc::write(p, &markers))?;
    let mut lines = Vec::new();
    lines.push(format!(
        "{}: {} markers, {} frames at {} Hz, {}",
        set.published(&trc_path).display(),
        markers.labels.len(),
        markers.n_frames,
        markers.rate_hz,
        markers.units
    ));
    for (i, (new, old)) in markers.labels.iter().zip(&trial.markers.labels).enumerate() {
        if new != old {
            lines.push(format!(
                "  point {} `{old}` ({}) written as `{new}` (duplicated label)",
                i + 1,
                trial.descriptions.get(i).map_or("", |s| s.as_str())
            ));
        }
    }

    if let Some((table, offsets)) = forces {
        let mot_path = set.path(format!("{stem}_forces.mot"));
        write_guarded(&mot_path, input, |p| formats::mot::write(p, &table))?;
        lines.push(format!(
            "{}: {} platform(s), {} samples at {} Hz (threshold {} N)",
            set.published(&mot_path).display(),
            trial.platforms.len(),
            table.n_rows(),
            trial.analog_rate_hz,
            args.threshold
        ));
        for o in offsets.iter().filter(|o| o.how != "none") {
            lines.push(format!("  {}", offset_line(o)));
        }
    } else if args.baseline.is_some() {
        lines.push("note: no force platforms; --baseline ignored".to_string());
    }
    for (k, t) in &trial.skipped_platforms {
        lines.push(format!(
            "note: force platform {k} has TYPE {t}; only TYPE 2 and 4 are converted"
        ));
    }
    set.commit()?;
    for l in lines {
        println!("{l}");
    }
    Ok(())
}

/// The external-loads table of the C3D's force platforms (None without platforms) and each
/// plate's offset, with `--threshold` and `--baseline` (a window outside the trial is an
/// error).
fn forces_of(
    args: &Args,
    trial: &c3d::C3dTrial,
) -> anyhow::Result<Option<(formats::Table, Vec<c3d::PlateOffset>)>> {
    if trial.platforms.is_empty() {
        return Ok(None);
    }
    let baseline = match &args.baseline {
        Some(s) => parse_baseline(s, trial.samples_per_frame)?,
        None => Baseline::None,
    };
    let opts = PlatformOptions {
        threshold_n: args.threshold,
        baseline,
    };
    let file = args.input.display().to_string();
    Ok(Some(c3d::forces_table(trial, &opts, &file)?))
}

/// One line on a plate's offset: where it was measured and what was removed.
pub fn offset_line(o: &c3d::PlateOffset) -> String {
    let Some((a, b)) = o.window_s else {
        return format!(
            "fp{}: no unloaded stretch found ({}): no offset removed",
            o.platform, o.how
        );
    };
    format!(
        "fp{}: unloaded reading {:.2} ± {:.2} N (plate Fz, {} window {a:.3}–{b:.3} s){}",
        o.platform,
        o.fz_mean,
        o.fz_sd,
        o.how,
        if o.removed {
            ", removed"
        } else {
            ": on zero, nothing removed"
        }
    )
}

fn write_guarded(
    out: &Path,
    input: &Path,
    write: impl FnOnce(&Path) -> Result<(), formats::FormatError>,
) -> anyhow::Result<()> {
    formats::ensure_not_input(out, &[input])?;
    write(out)?;
    Ok(())
}
