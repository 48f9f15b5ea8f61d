//! `kinecon inspect`: what a user checks first in a C3D, TRC, MOT/STO or CSV file.

use anyhow::bail;
use formats::c3d::{self, PlatformOptions};
use formats::MarkerTrial;
use std::fmt::Write as _;
use std::io::Read as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

macro_rules! w {
    ($o:expr) => {{ let _ = writeln!($o); }};
    ($o:expr, $($t:tt)*) => {{ let _ = writeln!($o, $($t)*); }};
}
macro_rules! wn {
    ($o:expr, $($t:tt)*) => {{ let _ = write!($o, $($t)*); }};
}

/// Arguments of `kinecon inspect`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The file to inspect (.c3d, .trc, .mot, .sto or .csv).
    pub file: PathBuf,
}

#[derive(Debug, PartialEq)]
enum Kind {
    C3d,
    Trc,
    Mot,
    Csv,
}

fn kind_of(path: &Path) -> anyhow::Result<Kind> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    Ok(match ext.as_str() {
        "c3d" => Kind::C3d,
        "trc" => Kind::Trc,
        "mot" | "sto" => Kind::Mot,
        "csv" => Kind::Csv,
        _ => {
            // Sniff the first bytes (4 KiB at most: the path may be a device or a pipe).
            let mut head = Vec::with_capacity(4096);
            std::fs::File::open(path)
                .and_then(|f| std::io::Read::take(f, 4096).read_to_end(&mut head))
                .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", esc_path(path)))?;
            let head = &head[..];
            if head.len() > 1 && head[1] == 0x50 {
                Kind::C3d
            } else if head.starts_with(b"PathFileType") {
                Kind::Trc
            } else if head
                .windows(9)
                .any(|w| w.eq_ignore_ascii_case(b"endheader"))
            {
                Kind::Mot
            } else {
                bail!(
                    "{}: unknown file type (expected .c3d, .trc, .mot, .sto or .csv)",
                    esc_path(path)
                )
            }
        }
    })
}

/// Runs the inspection.
pub fn run(args: Args) -> anyhow::Result<()> {
    let path = args.file.as_path();
    let mut o = String::new();
    match kind_of(path)? {
        Kind::C3d => inspect_c3d(path, &mut o)?,
        Kind::Trc => {
            let t = formats::trc::read(path)?;
            w!(o, "{}: TRC", esc_path(path));
            print_markers(&t, None, &mut o);
        }
        Kind::Mot => {
            let t = formats::mot::read(path)?;
            w!(o, "{}: OpenSim MOT/STO", esc_path(path));
            print_table(&t, &mut o);
        }
        Kind::Csv => {
            let t = formats::csv::read(path)?;
            w!(o, "{}: CSV", esc_path(path));
            print_table(&t, &mut o);
        }
    }
    // A closed pipe (`kinecon inspect f | head`) is not an error worth reporting.
    match std::io::stdout().write_all(o.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// `s` safe to print on a terminal: each control character (ESC, BEL, newline, tab, C1
/// codes, ...) written as its escape, `\x1b` (`\u{85}` style above U+007F).
pub(crate) fn esc(s: &str) -> String {
    if !s.chars().any(char::is_control) {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            c if c.is_control() && (c as u32) < 0x80 => {
                out.push_str(&format!("\\x{:02x}", c as u32));
            }
            c if c.is_control() => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    out
}

/// A message for the terminal (an error): [`esc`] but for its newlines and tabs, which are
/// the message's own layout.
pub(crate) fn esc_message(s: &str) -> String {
    s.split('\n')
        .map(|l| l.split('\t').map(esc).collect::<Vec<_>>().join("\t"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// A path, [`esc`]aped.
fn esc_path(p: &Path) -> String {
    esc(&p.display().to_string())
}

fn print_markers(t: &MarkerTrial, descriptions: Option<&[String]>, o: &mut String) {
    let n = t.n_frames;
    w!(
        o,
        "markers: rate {} Hz, {} frames ({}..{}), duration {:.3} s, units {}",
        t.rate_hz,
        n,
        t.first_frame,
        (t.first_frame + n).saturating_sub(1),
        n as f64 / t.rate_hz,
        t.units
    );
    let gaps = t.gap_summary();
    let complete = (0..n)
        .filter(|&k| (0..t.n_markers()).all(|j| t.is_present(k, j)))
        .count();
    w!(
        o,
        "{} markers; frames with every marker present: {complete}",
        t.n_markers()
    );
    w!(
        o,
        "  {:>4}  {:<16} {:>8} {:>5} {:>8}  description",
        "#",
        "label",
        "missing",
        "gaps",
        "longest"
    );
    for (j, g) in gaps.iter().enumerate() {
        let d = esc(descriptions
            .and_then(|d| d.get(j))
            .map_or("", |s| s.as_str()));
        w!(
            o,
            "  {:>4}  {:<16} {:>8} {:>5} {:>8}  {d}",
            j + 1,
            esc(&g.label),
            g.missing_frames,
            g.gaps,
            g.longest_gap
        );
    }
}

fn print_table(t: &formats::Table, o: &mut String) {
    let n = t.n_rows();
    wn!(o, "{} rows, {} columns", n, t.n_columns());
    if let Some(time) = t.time() {
        if n >= 2 {
            let (a, b) = (time[0], time[n - 1]);
            let rate = (n - 1) as f64 / (b - a);
            wn!(o, ", time {a} .. {b} s, about {rate:.3} Hz");
        }
    }
    w!(o);
    if let Some(d) = t.in_degrees {
        w!(o, "inDegrees: {}", if d { "yes" } else { "no" });
    }
    for (k, v) in &t.header {
        if k.is_empty() {
            w!(o, "  {}", esc(v));
        } else {
            w!(o, "  {}={}", esc(k), esc(v));
        }
    }
    w!(
        o,
        "  {:<28} {:>14} {:>14} {:>6}",
        "column",
        "min",
        "max",
        "NaN"
    );
    for (l, c) in t.labels.iter().zip(&t.columns) {
        let nan = c.iter().filter(|v| v.is_nan()).count();
        let (lo, hi) = c
            .iter()
            .filter(|v| !v.is_nan())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let l = esc(l);
        w!(o, "  {l:<28} {lo:>14.6} {hi:>14.6} {nan:>6}");
    }
}

fn inspect_c3d(path: &Path, o: &mut String) -> anyhow::Result<()> {
    let t = c3d::read(path)?;
    w!(o, "{}: C3D", esc_path(path));
    if !t.manufacturer.is_empty() {
        w!(o, "manufacturer: {}", esc(&t.manufacturer));
    }
    print_markers(&t.markers, Some(&t.descriptions), o);
    if t.analog.channels.is_empty() {
        w!(o, "analog: none");
    } else {
        w!(
            o,
            "analog: rate {} Hz, {} channels, {} samples per frame, {} samples",
            t.analog_rate_hz,
            t.analog.channels.len(),
            t.samples_per_frame,
            t.analog.n_samples
        );
    }
    w!(
        o,
        "force platforms: {} (ZERO = [{}, {}])",
        t.platforms.len() + t.skipped_platforms.len(),
        t.zero[0],
        t.zero[1]
    );
    for (k, p) in t.platforms.iter().enumerate() {
        let d = t.platform_data(k, &PlatformOptions::default());
        w!(
            o,
            "  platform {}: TYPE {}, channels {}",
            k + 1,
            p.kind,
            p.channels
                .iter()
                .map(|c| t
                    .analog
                    .labels
                    .get(*c)
                    .map(|l| esc(l))
                    .unwrap_or_else(|| (c + 1).to_string()))
                .collect::<Vec<_>>()
                .join(" ")
        );
        for (i, c) in p.corners.iter().enumerate() {
            w!(
                o,
                "    corner {}: ({:.1}, {:.1}, {:.1}) {}",
                i + 1,
                c[0],
                c[1],
                c[2],
                t.markers.units
            );
        }
        if let Some(d) = d {
            if let Some(i) = d.peak_sample() {
                let f = d.force[i];
                w!(o,
                    "    peak vertical force {:.1} N at t = {:.4} s (analog sample {i}); lab force ({:.1}, {:.1}, {:.1}) N",
                    d.fz_plate[i].abs(),
                    d.start_time + i as f64 / d.rate_hz,
                    f[0],
                    f[1],
                    f[2]
                );
            }
            let unloaded: Vec<f64> = d
                .force
                .iter()
                .zip(&d.loaded)
                .filter(|(_, l)| !**l)
                .map(|(f, _)| f[2])
                .collect();
            if !unloaded.is_empty() {
                w!(
                    o,
                    "    mean lab Fz while unloaded (|Fz| < 20 N, no zeroing): {:.1} N",
                    unloaded.iter().sum::<f64>() / unloaded.len() as f64
                );
            }
        }
    }
    for (k, ty) in &t.skipped_platforms {
        w!(o, "  platform {k}: TYPE {ty} (not supported; skipped)");
    }
    Ok(())
}
