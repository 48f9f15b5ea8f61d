//! `report.json` of `kinecon process` / `kinecon demo`, the resolved-settings summary and
//! the accuracy tables printed on standard output.
//!
//! report.json (one object):
//!
//! | key | content |
//! |---|---|
//! | `kinecon` | version, command |
//! | `inputs` | model, markers (format, units, rate, frames, first frame, unused markers), forces, truth |
//! | `settings` | the full resolved [`ProcessSettings`] (loadable again with `--settings`) |
//! | `settings_origin` | which command-line options overrode the defaults / the settings file |
//! | `resolved` | sequence, smoother (cutoffs chosen per coordinate, or spline smoothing), metrics, parameter source |
//! | `parameters` | source, segment lengths, every constraint constant |
//! | `gaps` | max gap length, per marker frames filled / left empty, flagged frames |
//! | `summary` | counts of converged frames, iterations, largest residuals |
//! | `frames` | per frame: time, flagged, IK / position / velocity / acceleration projection reports (status, iterations, violation before/after), inverse-dynamics status and residuals (corrected and filtered-only) |
//! | `smoothing` | per coordinate: cutoff (Hz) or log₁₀ λ and noise sd |
//! | `timings_s` | seconds per stage (pipeline stages, reading, writing, plots) |
//! | `outputs` | the files written |
//! | `accuracy` | with a truth: the comparison (corrected / filtered-only × all / interior) |
//!
//! Non-finite numbers are written as `null`.

use crate::accuracy::{Comparison, ErrorSet};
use pipeline::{Outcome, ProcessSettings, Smoother};
use projection::{FrameReport, FrameStatus, MetricKind};
use serde_json::{json, Value};

/// A metric in words, e.g. `markers (regularization 0.0001)`.
pub fn metric_text(m: &MetricKind) -> String {
    match m {
        MetricKind::Identity => "identity (Moore-Penrose)".into(),
        MetricKind::Markers { regularization } => {
            format!("markers (regularization {regularization})")
        }
        MetricKind::Mass => "mass".into(),
        MetricKind::Unit { ell } => format!("unit (ell {ell} m)"),
        MetricKind::Diagonal { weights } => format!("diagonal ({} bodies)", weights.len()),
    }
}

fn sorted_finite(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut x: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    x.sort_by(|a, b| a.total_cmp(b));
    x
}

fn stats(x: &[f64]) -> Value {
    if x.is_empty() {
        return Value::Null;
    }
    json!({"min": x[0], "median": x[x.len() / 2], "max": x[x.len() - 1]})
}

/// The spline's half-power frequencies (Hz, sorted) for the chosen log₁₀ λ
/// (`filter::SplineSettings::half_power_hz`, docs/FILTER.md), the trial's frame step as Δt.
fn half_powers(o: &Outcome, order: usize) -> Vec<f64> {
    let dt = match o.time.as_slice() {
        [a, b, ..] => b - a,
        _ => return Vec::new(),
    };
    sorted_finite(
        o.smoothing
            .iter()
            .filter_map(|c| filter::SplineSettings::half_power_hz(order, c.value, dt)),
    )
}

/// The smoother in words, with what was chosen from the data.
pub fn smoother_text(o: &Outcome) -> String {
    let values = sorted_finite(o.smoothing.iter().map(|c| c.value));
    let range = |unit: &str| {
        if values.is_empty() {
            String::from("n/a")
        } else {
            format!(
                "{:.3}–{:.3}{unit} (median {:.3})",
                values[0],
                values[values.len() - 1],
                values[values.len() / 2]
            )
        }
    };
    match &o.settings.smoother {
        Smoother::Butterworth { filter, derivative } => {
            let cut = match filter.cutoff {
                filter::Cutoff::Hz(f) => format!("{f} Hz"),
                filter::Cutoff::Auto => format!("auto (residual analysis) → {}", range(" Hz")),
            };
            format!(
                "Butterworth order {} (zero-phase), cutoff {cut}, padding {:?}, derivatives {:?}",
                filter.order, filter.padtype, derivative
            )
        }
        Smoother::Spline(s) => format!(
            "smoothing spline of degree {} (penalty on the {}th derivative), maximum-likelihood λ ÷ {} {}{}, log10 λ {}, half-power frequency {}",
            2 * s.order - 1,
            s.order,
            s.smoothing_factor,
            if s.shared_lambda {
                "shared by the joint coordinates (natural coordinates: per signal)"
            } else {
                "per signal"
            },
            search_note(s, o),
            range(""),
            match half_powers(o, s.order).as_slice() {
                [] => String::from("n/a"),
                h => format!("{:.1}–{:.1} Hz (median {:.1})", h[0], h[h.len() - 1], h[h.len() / 2]),
            }
        ),
    }
}

/// ", searched on every k-th frame (k at the trial's rate; `search_rate_hz`)" when the search
/// was decimated, else nothing.
fn search_note(s: &filter::SplineSettings, o: &Outcome) -> String {
    let dt = match o.time.as_slice() {
        [a, b, ..] => b - a,
        _ => return String::new(),
    };
    match (s.search_step(dt), s.search_rate_hz) {
        (k, Some(r)) if k > 1 => format!(
            ", searched on every {} frame ({:.0} Hz; search_rate_hz {r} Hz) and carried back at the same half-power frequency",
            ordinal(k),
            1.0 / (dt * k as f64)
        ),
        _ => String::new(),
    }
}

/// 2nd, 3rd, 4th, ...
fn ordinal(k: usize) -> String {
    match k % 10 {
        2 if k % 100 != 12 => format!("{k}nd"),
        3 if k % 100 != 13 => format!("{k}rd"),
        1 if k % 100 != 11 => format!("{k}st"),
        _ => format!("{k}th"),
    }
}

/// The resolved settings as printed on stdout (one line each).
pub fn settings_lines(o: &Outcome) -> Vec<String> {
    let s = &o.settings;
    let mut v = vec![
        format!("sequence: {}", sequence_name(s)),
        format!("smoother: {}", smoother_text(o)),
        format!("metric: {}", metric_text(&s.projection.metric)),
    ];
    if s.sequence != pipeline::Sequence::FilterThenProject {
        v.push(format!("IK metric: {}", metric_text(&s.ik_metric)));
    }
    if s.sequence == pipeline::Sequence::JointAngles {
        v.push(if s.end_blend_s > 0.0 {
            format!(
                "trial ends: blended with the natural-coordinate spline over {} s (its weight {} at the ends)",
                s.end_blend_s, s.end_blend_weight
            )
        } else {
            "trial ends: no blend".into()
        });
    }
    let lengths: Vec<String> = o
        .parameters
        .lengths
        .iter()
        .map(|(b, l)| format!("{b} {l:.5} m"))
        .collect();
    v.push(format!(
        "parameters: {} (segment lengths {})",
        match o.parameters.source {
            pipeline::ParameterSource::Model => "model file",
            pipeline::ParameterSource::Estimated => "estimated from the trial (eq. 9)",
        },
        lengths.join(", ")
    ));
    v.push(format!(
        "max gap filled: {} frames; inverse dynamics: {:?}",
        s.max_gap_frames, s.invdyn.formulation
    ));
    v
}

/// The serde name of the settings' sequence (e.g. `filter_then_project`).
pub fn sequence_name(s: &ProcessSettings) -> String {
    match serde_json::to_value(s.sequence) {
        Ok(Value::String(v)) => v,
        _ => format!("{:?}", s.sequence),
    }
}

/// The `resolved` object of report.json.
pub fn resolved_json(o: &Outcome) -> Value {
    let s = &o.settings;
    let values = sorted_finite(o.smoothing.iter().map(|c| c.value));
    let smoother = match &s.smoother {
        Smoother::Butterworth { filter, derivative } => json!({
            "kind": "butterworth",
            "order": filter.order,
            "cutoff_requested": match filter.cutoff {
                filter::Cutoff::Hz(f) => json!(f),
                filter::Cutoff::Auto => json!("auto"),
            },
            "cutoff_hz_chosen": stats(&values),
            "derivative": derivative,
            "text": smoother_text(o),
        }),
        Smoother::Spline(sp) => json!({
            "kind": "spline",
            "smoothing_factor": sp.smoothing_factor,
            "log10_lambda_chosen": stats(&values),
            "half_power_hz": stats(&half_powers(o, sp.order)),
            "text": smoother_text(o),
        }),
    };
    json!({
        "sequence": sequence_name(s),
        "smoother": smoother,
        "metric": s.projection.metric.name(),
        "metric_text": metric_text(&s.projection.metric),
        "ik_metric": s.ik_metric.name(),
        "parameters": o.parameters.source,
        "max_gap_frames": s.max_gap_frames,
        "invdyn_formulation": s.invdyn.formulation,
    })
}

fn frame_report(r: Option<&FrameReport>) -> Value {
    match r {
        None => Value::Null,
        Some(r) => json!({
            "status": r.status,
            "iterations": r.iterations,
            "before": r.max_violation_before,
            "after": r.max_violation_after,
        }),
    }
}

/// One frame's entry (status, iterations, max|C| before/after of every stage).
fn frame_json(o: &Outcome, k: usize) -> Value {
    let dynamics = |d: &invdyn::TrialDynamics| match d.frame(k) {
        None => Value::Null,
        Some(fd) => json!({"status": fd.status, "residuals": fd.residuals}),
    };
    json!({
        "frame": k,
        "time": o.time[k],
        "flagged": o.flagged_frames.binary_search(&k).is_ok(),
        "ik": frame_report(o.ik_reports.get(k)),
        "position": frame_report(o.position_reports.get(k)),
        "velocity": frame_report(o.rate_reports.get(k).map(|r| &r.velocity)),
        "acceleration": frame_report(o.rate_reports.get(k).map(|r| &r.acceleration)),
        "dynamics": dynamics(&o.loads),
        "dynamics_filtered_only": dynamics(&o.baseline_loads),
    })
}

/// Whether frame k needs the user's attention: flagged (gap), or a stage that did not
/// converge / solve.
fn frame_has_problem(o: &Outcome, k: usize) -> bool {
    let bad = |r: Option<&FrameReport>| r.is_some_and(|r| r.status != FrameStatus::Converged);
    let unsolved = |d: &invdyn::TrialDynamics| {
        d.frame(k)
            .is_some_and(|f| f.status != invdyn::DynStatus::Solved)
    };
    o.flagged_frames.binary_search(&k).is_ok()
        || bad(o.ik_reports.get(k))
        || bad(o.position_reports.get(k))
        || bad(o.rate_reports.get(k).map(|r| &r.velocity))
        || bad(o.rate_reports.get(k).map(|r| &r.acceleration))
        || unsolved(&o.loads)
        || unsolved(&o.baseline_loads)
}

/// Per-frame entries of report.json for every frame with a problem (flagged, not converged,
/// not solved) — the record of every frame is [`frames_columns`] (and `frames.csv`,
/// [`frames_row`]).
pub fn problem_frames_json(o: &Outcome) -> Vec<Value> {
    (0..o.time.len())
        .filter(|&k| frame_has_problem(o, k))
        .map(|k| frame_json(o, k))
        .collect()
}

/// A column of the per-frame record serialized from a function of the frame (no vector of
/// the column is built).
struct Col<'a, T>(usize, &'a (dyn Fn(usize) -> T + Sync));

impl<T: serde::Serialize> serde::Serialize for Col<'_, T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq((0..self.0).map(self.1))
    }
}

/// Per-stage columns of the per-frame record (one entry per frame; `None` where the stage
/// did not run).
#[derive(serde::Serialize)]
struct StageColumns<'a> {
    status: Col<'a, Option<FrameStatus>>,
    iterations: Col<'a, Option<usize>>,
    before: Col<'a, f64>,
    after: Col<'a, f64>,
}

/// Inverse-dynamics columns of the per-frame record.
#[derive(serde::Serialize)]
struct DynColumns<'a> {
    status: Col<'a, Option<invdyn::DynStatus>>,
    equations_of_motion: Col<'a, f64>,
    position: Col<'a, f64>,
    velocity: Col<'a, f64>,
    acceleration: Col<'a, f64>,
}

/// The stage's report of frame k.
type ReportOf<'a> = &'a (dyn Fn(usize) -> Option<&'a FrameReport> + Sync);

/// The columns of one projection stage, `get` giving a frame's report.
fn stage_json<'a>(
    w: &mut dyn std::io::Write,
    n: usize,
    get: ReportOf<'a>,
) -> serde_json::Result<()> {
    let status = |k: usize| get(k).map(|r| r.status);
    let iterations = |k: usize| get(k).map(|r| r.iterations);
    let before = |k: usize| get(k).map_or(f64::NAN, |r| r.max_violation_before);
    let after = |k: usize| get(k).map_or(f64::NAN, |r| r.max_violation_after);
    serde_json::to_writer(
        w,
        &StageColumns {
            status: Col(n, &status),
            iterations: Col(n, &iterations),
            before: Col(n, &before),
            after: Col(n, &after),
        },
    )
}

/// The columns of one inverse dynamics.
fn dyn_json(
    w: &mut dyn std::io::Write,
    n: usize,
    d: &invdyn::TrialDynamics,
) -> serde_json::Result<()> {
    let res = |k: usize, g: fn(&invdyn::FrameResiduals) -> f64| {
        d.frame(k).map_or(f64::NAN, |x| g(&x.residuals))
    };
    let status = |k: usize| d.frame(k).map(|x| x.status);
    let eom = |k: usize| res(k, |r| r.equations_of_motion);
    let position = |k: usize| res(k, |r| r.position);
    let velocity = |k: usize| res(k, |r| r.velocity);
    let acceleration = |k: usize| res(k, |r| r.acceleration);
    serde_json::to_writer(
        w,
        &DynColumns {
            status: Col(n, &status),
            equations_of_motion: Col(n, &eom),
            position: Col(n, &position),
            velocity: Col(n, &velocity),
            acceleration: Col(n, &acceleration),
        },
    )
}

/// The per-frame record of report.json, column by column (compact for long trials): for
/// every frame its number, time and flag; per stage (ik, position, velocity, acceleration)
/// status, iterations and max|C| before/after; per inverse dynamics (corrected,
/// filtered-only) status and residuals. Non-finite values are `null`. Written straight into
/// `w` as compact JSON, one column after the other, each serialized from the outcome (no
/// column and no text of the record is built).
pub fn write_frames_columns(o: &Outcome, w: &mut dyn std::io::Write) -> serde_json::Result<()> {
    let n = o.time.len();
    let frame = |k: usize| k;
    let flagged = |k: usize| o.flagged_frames.binary_search(&k).is_ok();
    let head = |w: &mut dyn std::io::Write, key: &str, first: bool| -> serde_json::Result<()> {
        let sep = if first { "{" } else { "," };
        write!(w, "{sep}\"{key}\":").map_err(serde_json::Error::io)
    };
    head(w, "frame", true)?;
    serde_json::to_writer(&mut *w, &Col(n, &frame))?;
    head(w, "time", false)?;
    serde_json::to_writer(&mut *w, &o.time)?;
    head(w, "flagged", false)?;
    serde_json::to_writer(&mut *w, &Col(n, &flagged))?;
    let ik = |k: usize| o.ik_reports.get(k);
    let position = |k: usize| o.position_reports.get(k);
    let velocity = |k: usize| o.rate_reports.get(k).map(|r| &r.velocity);
    let acceleration = |k: usize| o.rate_reports.get(k).map(|r| &r.acceleration);
    let stages: [(&str, ReportOf<'_>); 4] = [
        ("ik", &ik),
        ("position", &position),
        ("velocity", &velocity),
        ("acceleration", &acceleration),
    ];
    for (key, get) in stages {
        head(w, key, false)?;
        stage_json(w, n, get)?;
    }
    for (key, d) in [
        ("dynamics", &o.loads),
        ("dynamics_filtered_only", &o.baseline_loads),
    ] {
        head(w, key, false)?;
        dyn_json(w, n, d)?;
    }
    write!(w, "}}").map_err(serde_json::Error::io)
}

/// [`write_frames_columns`] as text.
pub fn frames_columns(o: &Outcome) -> serde_json::Result<String> {
    let mut out = Vec::new();
    write_frames_columns(o, &mut out)?;
    Ok(String::from_utf8(out).unwrap_or_default())
}

/// `report` (a JSON object) pretty-printed with `key: tail` appended as its last member,
/// `tail` being compact JSON text (one line), and a final newline.
pub fn pretty_with_compact(report: &Value, key: &str, tail: &str) -> serde_json::Result<String> {
    let (head, end) = pretty_around(report, key)?;
    Ok(head + tail + end)
}

/// The text of [`pretty_with_compact`] without its tail: what comes before the tail and what
/// comes after it, so that a long tail is written where it is, not copied into the text.
pub fn pretty_around(report: &Value, key: &str) -> serde_json::Result<(String, &'static str)> {
    let mut text = serde_json::to_string_pretty(report)?;
    let k = serde_json::to_string(key)?;
    match text.rfind('}') {
        Some(end) if report.as_object().is_some() => {
            text.truncate(end);
            let body = text.trim_end();
            let sep = if body.ends_with('{') { "" } else { "," };
            Ok((format!("{body}{sep}\n  {k}: "), "\n}\n"))
        }
        // only an object can take the member
        _ => Err(serde::ser::Error::custom(
            "the report is not a JSON object: no member can be appended",
        )),
    }
}

/// Header of `frames.csv`: one row per frame, the status of every stage as a code (see
/// [`status_code`]), iterations and max|C| before / after.
pub fn frames_header() -> Vec<String> {
    let mut h: Vec<String> = vec!["frame".into(), "time".into(), "flagged".into()];
    for st in ["ik", "position", "velocity", "acceleration"] {
        for f in ["status", "iterations", "before", "after"] {
            h.push(format!("{st}_{f}"));
        }
    }
    for d in ["dynamics", "filtered_only_dynamics"] {
        h.push(format!("{d}_status"));
        h.push(format!("{d}_eom_residual"));
    }
    h
}

/// Status codes of `frames.csv`: projection 0 converged, 1 max_iterations, 2 rank_deficient,
/// 3 non_finite; dynamics 0 solved, 1 singular, 2 non_finite; empty when the stage did not
/// run (e.g. no IK in the paper's sequence).
pub fn status_code(s: FrameStatus) -> f64 {
    match s {
        FrameStatus::Converged => 0.0,
        FrameStatus::MaxIterations => 1.0,
        FrameStatus::RankDeficient => 2.0,
        FrameStatus::NonFinite => 3.0,
    }
}

fn dyn_code(s: invdyn::DynStatus) -> f64 {
    match s {
        invdyn::DynStatus::Solved => 0.0,
        invdyn::DynStatus::Singular => 1.0,
        invdyn::DynStatus::NonFinite => 2.0,
    }
}

/// Row k of `frames.csv` ([`frames_header`]), value by value into `push`.
pub fn frames_row(o: &Outcome, k: usize, mut push: impl FnMut(f64)) {
    let rep = |r: Option<&FrameReport>| match r {
        Some(r) => [
            status_code(r.status),
            r.iterations as f64,
            r.max_violation_before,
            r.max_violation_after,
        ],
        None => [f64::NAN; 4],
    };
    let dynamics = |d: &invdyn::TrialDynamics| match d.frame(k) {
        Some(f) => [dyn_code(f.status), f.residuals.equations_of_motion],
        None => [f64::NAN; 2],
    };
    let flagged = f64::from(u8::from(o.flagged_frames.binary_search(&k).is_ok()));
    [k as f64, o.time[k], flagged]
        .into_iter()
        .chain(rep(o.ik_reports.get(k)))
        .chain(rep(o.position_reports.get(k)))
        .chain(rep(o.rate_reports.get(k).map(|r| &r.velocity)))
        .chain(rep(o.rate_reports.get(k).map(|r| &r.acceleration)))
        .chain(dynamics(&o.loads))
        .chain(dynamics(&o.baseline_loads))
        .for_each(&mut push);
}

fn max_of(v: impl Iterator<Item = f64>) -> f64 {
    v.filter(|x| x.is_finite()).fold(0.0, f64::max)
}

/// Counts and extremes over the frames.
pub fn summary_json(o: &Outcome) -> Value {
    let conv = |r: &[FrameReport]| {
        r.iter()
            .filter(|r| r.status == FrameStatus::Converged)
            .count()
    };
    let solved = |d: &invdyn::TrialDynamics| {
        d.statuses()
            .iter()
            .filter(|&&s| s == invdyn::DynStatus::Solved)
            .count()
    };
    json!({
        "frames": o.time.len(),
        "flagged_frames": o.flagged_frames.len(),
        "position_converged": conv(&o.position_reports),
        "position_max_iterations": o.position_reports.iter().map(|r| r.iterations).max().unwrap_or(0),
        "position_max_violation_before": max_of(o.position_reports.iter().map(|r| r.max_violation_before)),
        "position_max_violation_after": max_of(o.position_reports.iter().map(|r| r.max_violation_after)),
        "ik_converged": conv(&o.ik_reports),
        "ik_max_iterations": o.ik_reports.iter().map(|r| r.iterations).max().unwrap_or(0),
        "velocity_max_violation_after": max_of(o.rate_reports.iter().map(|r| r.velocity.max_violation_after)),
        "acceleration_max_violation_after": max_of(o.rate_reports.iter().map(|r| r.acceleration.max_violation_after)),
        "dynamics_solved": solved(&o.loads),
        "dynamics_max_eom_residual": max_of(o.loads.residuals().iter().map(|r| r.equations_of_motion)),
        "filtered_only_dynamics_solved": solved(&o.baseline_loads),
    })
}

/// One accuracy table (filtered-only vs corrected) for one frame selection.
pub fn accuracy_table(title: &str, filtered: &ErrorSet, corrected: &ErrorSet) -> String {
    let rows: [(&str, f64, f64); 6] = [
        (
            "positions (coordinates, m | 1)",
            filtered.position_rms,
            corrected.position_rms,
        ),
        (
            "velocities (1/s | m/s)",
            filtered.velocity_rms,
            corrected.velocity_rms,
        ),
        (
            "accelerations (1/s² | m/s²)",
            filtered.acceleration_rms,
            corrected.acceleration_rms,
        ),
        (
            "reaction forces |F| (N)",
            filtered.force_mean,
            corrected.force_mean,
        ),
        (
            "joint torques (N·m)",
            filtered.torque_mean,
            corrected.torque_mean,
        ),
        (
            "max constraint violation",
            filtered.max_constraint,
            corrected.max_constraint,
        ),
    ];
    let mut s = format!(
        "{title} ({} frames)\n  {:<32} {:>13} {:>13} {:>9}\n",
        corrected.frames, "RMS error", "filtered-only", "corrected", "ratio"
    );
    for (name, f, c) in rows {
        s += &format!(
            "  {name:<32} {:>13} {:>13} {:>9}\n",
            sci(f),
            sci(c),
            if f > 0.0 && c.is_finite() {
                format!("{:.3}", c / f)
            } else {
                "-".into()
            }
        );
    }
    s
}

fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.4e}")
    } else {
        "n/a".into()
    }
}

/// Both accuracy tables: interior frames and all frames.
pub fn accuracy_tables(c: &Comparison) -> String {
    format!(
        "{}\n{}",
        accuracy_table(
            &format!(
                "Accuracy against the truth, interior frames (first and last {} s left out)",
                c.trim_s
            ),
            &c.filtered_interior,
            &c.corrected_interior
        ),
        accuracy_table(
            "Accuracy against the truth, all frames",
            &c.filtered_all,
            &c.corrected_all
        )
    )
}

/// Whether the corrected results beat the filtered-only ones on every figure of `c`'s
/// interior set: positions, velocities, accelerations, forces, torques, constraint.
pub fn corrected_beats_filtered(e_f: &ErrorSet, e_c: &ErrorSet) -> bool {
    e_c.position_rms < e_f.position_rms
        && e_c.velocity_rms < e_f.velocity_rms
        && e_c.acceleration_rms < e_f.acceleration_rms
        && e_c.force_mean < e_f.force_mean
        && e_c.torque_mean < e_f.torque_mean
        && e_c.max_constraint < e_f.max_constraint
}

/// Why each flagged frame is flagged, as runs of consecutive frames with one reason: the
/// bodies with fewer than three of their markers in the marker file at that frame (a
/// marker filled by the gap spline counts as present in the pipeline, so the file's count
/// is at most the fit's), e.g. `{"first": 0, "last": 422, "reason": "pelvis: 0 of 3
/// markers (RASI, LASI, RPSI missing)"}`. `markers` is frames × the model's markers.
pub fn flagged_reasons(
    model: &natcoord::Model,
    markers: &[[f64; 3]],
    flagged: &[usize],
) -> Vec<serde_json::Value> {
    let nm = model.markers().len();
    let reason = |k: usize| -> String {
        let row = &markers[k * nm..(k + 1) * nm];
        let mut parts = Vec::new();
        for (b, body) in model.bodies().iter().enumerate() {
            let on: Vec<usize> = (0..nm)
                .filter(|&m| model.markers()[m].attachments.iter().any(|(x, _)| *x == b))
                .collect();
            let missing: Vec<&str> = on
                .iter()
                .filter(|&&m| !row[m].iter().all(|v| v.is_finite()))
                .map(|&m| model.markers()[m].name.as_str())
                .collect();
            if on.len() - missing.len() < 3 {
                parts.push(format!(
                    "{}: {} of {} markers ({} missing)",
                    body.name,
                    on.len() - missing.len(),
                    on.len(),
                    missing.join(", ")
                ));
            }
        }
        if parts.is_empty() {
            "a body's markers do not determine it (collinear, or gaps the spline filled did not reach)".into()
        } else {
            parts.join("; ")
        }
    };
    let mut runs: Vec<(usize, usize, String)> = Vec::new();
    for &k in flagged.iter().filter(|&&k| (k + 1) * nm <= markers.len()) {
        let r = reason(k);
        match runs.last_mut() {
            Some((_, last, prev)) if *last + 1 == k && *prev == r => *last = k,
            _ => runs.push((k, k, r)),
        }
    }
    runs.into_iter()
        .map(|(first, last, reason)| serde_json::json!({"first": first, "last": last, "reason": reason}))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::pretty_with_compact;
    use serde_json::{json, Value};

    #[test]
    fn appends_a_compact_member_and_stays_valid_json() {
        let r = json!({"a": 1, "b": {"c": [1, 2]}});
        let v = json!({"x": [1.5, null, 3], "s": ["converged"]});
        let tail = serde_json::to_string(&v).expect("compact");
        let t = pretty_with_compact(&r, "frames", &tail).expect("text");
        let back: Value = serde_json::from_str(&t).expect("valid JSON");
        assert_eq!(back["a"], 1);
        assert_eq!(back["b"]["c"][1], 2);
        assert_eq!(back["frames"], v);
        assert!(t.ends_with("}\n"));
        let empty = pretty_with_compact(&json!({}), "frames", &tail).expect("text");
        assert_eq!(
            serde_json::from_str::<Value>(&empty).expect("valid")["frames"],
            v
        );
    }
}
