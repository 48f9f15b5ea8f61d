//! `kinecon filter`: zero-phase Butterworth low-pass filtering of a CSV table or a TRC trial.
//!
//! * CSV: the first column must be `time` (it sets the sampling rate and is kept as is); every
//!   other column is filtered. The header row is kept.
//! * TRC: every marker coordinate is filtered; the sampling rate is the file's `DataRate`; the
//!   header (rates, units, labels, first frame) is kept.
//!
//! Filtering is `filter::filter_channels_parallel` with the given settings (SciPy's `butter` +
//! `filtfilt` semantics, gaps handled per docs/FILTER.md). The output is written whole (temporary
//! file + rename) and never over the input. A summary goes to standard error; `--report` writes
//! the resolved settings, per-channel cutoffs and gap reports as JSON.

use anyhow::{bail, Context};
use filter::{filter_channels_parallel, ChannelOutput, Cutoff, FilterError, FilterSettings};
use filter::{PadType, SplineKind};
use std::path::{Path, PathBuf};

/// Arguments of `kinecon filter`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Input file: .csv (first column `time`) or .trc.
    #[arg(long)]
    pub input: PathBuf,
    /// Cutoff frequency in Hz, or `auto` for Winter's residual analysis per channel.
    #[arg(long = "cutoff-hz", value_parser = parse_cutoff)]
    pub cutoff_hz: Cutoff,
    /// Butterworth design order as in SciPy's `butter` (1–8); the double pass doubles it.
    #[arg(long, default_value_t = 4)]
    pub order: usize,
    /// Padding: odd (SciPy's default), even, constant or none.
    #[arg(long, default_value = "odd", value_parser = parse_padtype)]
    pub padtype: PadType,
    /// Padding length in frames (default: SciPy's 3·(order+1)).
    #[arg(long)]
    pub padlen: Option<usize>,
    /// Apply Winter's correction so the double pass is −3 dB at the cutoff.
    #[arg(long)]
    pub winter_correction: bool,
    /// Longest gap (frames) filled by spline interpolation; longer gaps split the channel.
    #[arg(long, default_value_t = 10)]
    pub max_gap_frames: usize,
    /// Spline for short gaps: not-a-knot or natural.
    #[arg(long, default_value = "not-a-knot", value_parser = parse_spline)]
    pub gap_spline: SplineKind,
    /// Output file (same format as the input; must differ from it).
    #[arg(long)]
    pub out: PathBuf,
    /// Optional JSON report: resolved settings, per-channel cutoffs and gaps.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

fn parse_cutoff(s: &str) -> Result<Cutoff, String> {
    s.parse::<Cutoff>().map_err(|e| e.to_string())
}

fn parse_padtype(s: &str) -> Result<PadType, String> {
    s.parse::<PadType>().map_err(|e| e.to_string())
}

fn parse_spline(s: &str) -> Result<SplineKind, String> {
    match s.to_ascii_lowercase().as_str() {
        "not-a-knot" | "not_a_knot" | "notaknot" => Ok(SplineKind::NotAKnot),
        "natural" => Ok(SplineKind::Natural),
        other => Err(format!("expected not-a-knot or natural, got `{other}`")),
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Csv,
    Trc,
}

fn kind_of(path: &Path) -> anyhow::Result<Kind> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "csv" => Ok(Kind::Csv),
        "trc" => Ok(Kind::Trc),
        _ => bail!(
            "{}: unsupported file type (expected .csv or .trc)",
            path.display()
        ),
    }
}

/// Runs `kinecon filter`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let settings = FilterSettings {
        cutoff: args.cutoff_hz,
        order: args.order,
        padtype: args.padtype,
        padlen: args.padlen,
        winter_correction: args.winter_correction,
        max_gap_frames: args.max_gap_frames,
        gap_spline: args.gap_spline,
    };
    settings.validate().context("invalid filter settings")?;
    let kind = kind_of(&args.input)?;
    if kind_of(&args.out)? != kind {
        bail!(
            "{}: output must have the same format as the input {}",
            args.out.display(),
            args.input.display()
        );
    }
    formats::ensure_not_input(&args.out, &[&args.input])?;
    if let Some(r) = &args.report {
        formats::ensure_not_input(r, &[&args.input])?;
    }
    let input = args.input.display().to_string();

    let (labels, outputs, rate) = match kind {
        Kind::Csv => {
            let mut table = formats::csv::read(&args.input)?;
            let rate = csv_rate(&table, &input)?;
            let channels = &table.columns[1..];
            let outputs = filter_channels_parallel(channels, rate, &settings)
                .map_err(|e| name_channel(e, &table.labels[1..], &input))?;
            for (col, out) in table.columns[1..].iter_mut().zip(outputs.iter()) {
                col.clone_from(&out.signal);
            }
            formats::csv::write(&args.out, &table)?;
            (table.labels[1..].to_vec(), outputs, rate)
        }
        Kind::Trc => {
            let mut trial = formats::trc::read(&args.input)?;
            let rate = trial.rate_hz;
            let nm = trial.n_markers();
            let nf = trial.n_frames;
            let mut labels = Vec::with_capacity(3 * nm);
            let mut channels = Vec::with_capacity(3 * nm);
            for m in 0..nm {
                for (axis, name) in ["X", "Y", "Z"].iter().enumerate() {
                    labels.push(format!("{}.{}", trial.labels[m], name));
                    channels.push(
                        (0..nf)
                            .map(|f| trial.positions[f * nm + m][axis])
                            .collect::<Vec<f64>>(),
                    );
                }
            }
            let outputs = filter_channels_parallel(&channels, rate, &settings)
                .map_err(|e| name_channel(e, &labels, &input))?;
            for m in 0..nm {
                for axis in 0..3 {
                    let sig = &outputs[3 * m + axis].signal;
                    for (f, &v) in sig.iter().enumerate().take(nf) {
                        trial.positions[f * nm + m][axis] = v;
                    }
                }
            }
            formats::trc::write(&args.out, &trial)?;
            (labels, outputs, rate)
        }
    };

    summarise(&labels, &outputs, rate, &settings, &args);
    if let Some(path) = &args.report {
        let report = serde_json::json!({
            "input": input,
            "output": args.out.display().to_string(),
            "rate_hz": rate,
            "settings": settings,
            "channels": labels.iter().zip(outputs.iter()).map(|(l, o)| serde_json::json!({
                "label": l,
                "cutoff_hz": o.cutoff_hz,
                "design_cutoff_hz": o.design_cutoff_hz,
                "gaps": o.gaps,
            })).collect::<Vec<_>>(),
        });
        let text = serde_json::to_string_pretty(&report)?;
        formats::write_atomic(path, |w| {
            w.write_all(text.as_bytes())
                .map_err(|source| formats::FormatError::Io {
                    path: path.clone(),
                    action: "cannot write",
                    source,
                })
        })?;
    }
    Ok(())
}

/// Sampling rate from the CSV's first column, which must be `time`, finite, increasing and
/// uniformly spaced.
fn csv_rate(table: &formats::Table, input: &str) -> anyhow::Result<f64> {
    match table.labels.first() {
        Some(l) if l.eq_ignore_ascii_case("time") => {}
        Some(l) => bail!("{input}: line 1: the first column must be `time`, found `{l}`"),
        None => bail!("{input}: line 1: no columns"),
    }
    if table.n_columns() < 2 {
        bail!("{input}: line 1: no columns to filter besides `time`");
    }
    let t = &table.columns[0];
    if t.len() < 2 {
        bail!("{input}: needs at least 2 rows to know the sampling rate");
    }
    // Data rows start at line 2.
    if let Some(i) = t.iter().position(|v| !v.is_finite()) {
        bail!("{input}: line {}: time is not a number", i + 2);
    }
    let n = t.len();
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    if dt.is_nan() || dt <= 0.0 {
        bail!("{input}: time must increase");
    }
    for i in 1..n {
        let step = t[i] - t[i - 1];
        if (step - dt).abs() > 1e-3 * dt + 1e-9 {
            bail!(
                "{input}: line {}: time step {step} differs from the mean step {dt}; \
                 filtering needs uniform sampling",
                i + 2
            );
        }
    }
    Ok(1.0 / dt)
}

fn name_channel(e: FilterError, labels: &[String], input: &str) -> anyhow::Error {
    match e {
        FilterError::Channel { index, source } => {
            let label = labels.get(index).map_or("?", |s| s.as_str());
            anyhow::anyhow!("{input}: column `{label}`: {source}")
        }
        other => anyhow::anyhow!("{input}: {other}"),
    }
}

fn summarise(
    labels: &[String],
    outputs: &[ChannelOutput],
    rate: f64,
    settings: &FilterSettings,
    args: &Args,
) {
    let cutoff = match settings.cutoff {
        Cutoff::Hz(f) => format!("{f} Hz"),
        Cutoff::Auto => "auto (residual analysis)".into(),
    };
    eprintln!(
        "filtered {} channels of {} at {rate} Hz: order {} (x2 passes), cutoff {cutoff}{}, padtype {} -> {}",
        outputs.len(),
        args.input.display(),
        settings.order,
        if settings.winter_correction {
            ", Winter-corrected"
        } else {
            ""
        },
        settings.padtype,
        args.out.display()
    );
    for (l, o) in labels.iter().zip(outputs.iter()) {
        let g = &o.gaps;
        let auto = matches!(settings.cutoff, Cutoff::Auto);
        if g.is_clean() && !auto {
            continue;
        }
        let mut parts = Vec::new();
        if auto {
            match o.cutoff_hz {
                Some(f) => parts.push(format!("cutoff {f:.2} Hz")),
                None => parts.push("no data".into()),
            }
        }
        if g.interpolated_frames > 0 {
            parts.push(format!("{} frames interpolated", g.interpolated_frames));
        }
        if g.nan_frames > 0 {
            parts.push(format!("{} frames left NaN", g.nan_frames));
        }
        let unfiltered = g.segments.iter().filter(|s| !s.filtered).count();
        if unfiltered > 0 {
            parts.push(format!("{unfiltered} segments too short to filter"));
        }
        if !parts.is_empty() {
            eprintln!("  {l}: {}", parts.join(", "));
        }
    }
}
