//! The whole method on one trial: markers → measured coordinates → smoothing → parameters →
//! projection (positions, velocities, accelerations) → inverse dynamics, and beside it the
//! filtered-only baseline (the same smoothing, no projection).
//!
//! Four orders of operations are available (docs/ACCURACY.md compares them):
//! * `joint_angles` (the default) — project the raw measured coordinates in the marker
//!   metric (inverse kinematics in natural coordinates, eq. 20), smooth the joint angles of
//!   the consistent frames (maximum-likelihood spline), drive the model through them; over
//!   the first and last `end_blend_s` (0.1 s) average the result with the spline of the
//!   natural coordinates (weight `end_blend_weight` = 0.5 at the ends, raised cosine);
//!   project positions and rates (eqs. 20–22);
//! * `filter_then_project` — the paper: smooth the measured coordinates, estimate the
//!   parameters, project every frame (eq. 20), differentiate the corrected positions, project
//!   the rates (eqs. 21–22);
//! * `project_then_smooth` — first project the raw measured coordinates in the marker metric
//!   (inverse kinematics in natural coordinates: the markers move least), then smooth the
//!   consistent coordinates, then project positions and rates again;
//! * `driven` — Silva and Ambrósio: the joint angles smoothed and the model driven through
//!   them by the `driven` crate's Newton analysis.

use filter::{Cutoff, FilterSettings, SplineSettings};
use invdyn::{ExternalForceSeries, InvDynSettings, TrialDynamics};
use natcoord::{BodyFit, MarkerMap, Model};
use projection::{FrameReport, FrameStatus, Metric, MetricKind, ProjectionSettings, RatesReport};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Errors of the pipeline (each names what went wrong).
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// Settings out of range.
    #[error("invalid settings: {0}")]
    Settings(String),
    /// The trial is too short for the chosen smoothing.
    #[error("the trial has {frames} frames; {needed} are needed ({why})")]
    TooShort {
        /// Frames in the trial.
        frames: usize,
        /// Frames needed.
        needed: usize,
        /// Why.
        why: String,
    },
    /// A filtering error.
    #[error("filtering {what}: {source}")]
    Filter {
        /// Which signal.
        what: String,
        /// Cause.
        source: filter::FilterError,
    },
    /// A projection error.
    #[error("projection: {0}")]
    Projection(#[from] projection::ProjectionError),
    /// An inverse-dynamics error.
    #[error("inverse dynamics: {0}")]
    InvDyn(#[from] invdyn::InvDynError),
}

/// Which order of operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sequence {
    /// The paper: smooth, then project.
    FilterThenProject,
    /// Inverse kinematics (marker-metric projection) first, then smooth, then project.
    ProjectThenSmooth,
    /// Inverse kinematics first, then the joint angles are smoothed and the model is driven
    /// through them (consistent by construction; revolute trees only), then projected onto
    /// the manifold of the parameters used.
    JointAngles,
    /// The Silva–Ambrósio method through the `driven` crate: inverse kinematics, joint
    /// angles smoothed by the spline, then the driven kinematic analysis (Newton with the
    /// square Jacobian of constraints + angle drivers, eq. 14 of the paper) frame by frame.
    /// Revolute joints only; works for closed loops too.
    Driven,
}

/// How the coordinates are smoothed (and differentiated).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Smoother {
    /// Zero-phase Butterworth (SciPy's filtfilt), then finite differences.
    Butterworth {
        /// Filter settings (cutoff, order, padding).
        filter: FilterSettings,
        /// Differentiation stencil.
        derivative: filter::Method,
    },
    /// Quintic smoothing spline (Kalman/RTS), smoothing chosen by maximum likelihood per
    /// coordinate; positions, rates and accelerations come from the spline itself.
    Spline(SplineSettings),
}

/// Where the constants of the rigid-body and joint equations come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ParameterSource {
    /// The model file's reference configuration (as OpenSim uses its scaled model).
    Model,
    /// Averaged over the trial's measured coordinates (the paper, eq. 9).
    Estimated,
}

/// Every setting of `process`, written resolved into report.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ProcessSettings {
    /// Order of operations.
    pub sequence: Sequence,
    /// Smoothing of the coordinates (also used by the filtered-only baseline).
    pub smoother: Smoother,
    /// Source of the constraint constants.
    pub parameters: ParameterSource,
    /// Metric of the inverse-kinematics projection (`project_then_smooth` only).
    pub ik_metric: MetricKind,
    /// The final position projection and the rate projections.
    pub projection: ProjectionSettings,
    /// Longest marker gap (frames) filled by a cubic spline before anything else; longer
    /// gaps leave their frames empty and flagged (default 10).
    pub max_gap_frames: usize,
    /// Inverse dynamics.
    pub invdyn: InvDynSettings,
    /// `joint_angles` sequence: over the first and last `end_blend_s` seconds the result is
    /// blended with the spline of the inverse-kinematics natural coordinates, then projected
    /// (0: off). The weight of the latter is `end_blend_weight` at the trial's ends and falls
    /// to 0 at `end_blend_s` (raised cosine).
    pub end_blend_s: f64,
    /// Weight of the natural-coordinate estimate at the trial's ends, 0–1 (default 0.5: the
    /// mean of the two estimates).
    pub end_blend_weight: f64,
}

impl Default for ProcessSettings {
    fn default() -> Self {
        ProcessSettings {
            sequence: Sequence::JointAngles,
            smoother: Smoother::Spline(SplineSettings {
                order: DEFAULT_SPLINE_ORDER,
                smoothing_factor: 1.0,
                ..SplineSettings::default()
            }),
            parameters: ParameterSource::Model,
            ik_metric: MetricKind::Markers {
                regularization: projection::DEFAULT_MARKER_REGULARIZATION,
            },
            projection: ProjectionSettings {
                metric: MetricKind::Markers {
                    regularization: projection::DEFAULT_MARKER_REGULARIZATION,
                },
                ..ProjectionSettings::default()
            },
            max_gap_frames: 10,
            invdyn: InvDynSettings::default(),
            end_blend_s: DEFAULT_END_BLEND_S,
            end_blend_weight: DEFAULT_END_BLEND_WEIGHT,
        }
    }
}

/// Default [`ProcessSettings::end_blend_s`], s: measured over 144 synthetic trials
/// (docs/ACCURACY.md, "The trial ends").
pub const DEFAULT_END_BLEND_S: f64 = 0.1;

/// Default [`ProcessSettings::end_blend_weight`] (docs/ACCURACY.md, "The trial ends").
pub const DEFAULT_END_BLEND_WEIGHT: f64 = 0.5;

/// Length of the end segments smoothed for the end blend ([`ProcessSettings::end_blend_s`]),
/// s (at least 10 × the blend).
pub const END_SEGMENT_S: f64 = 4.0;

/// Default order m of the smoothing spline's penalty ∫(f⁽ᵐ⁾)² (a spline of degree 2m − 1):
/// m = 5 measured best for joint loads (docs/ACCURACY.md).
pub const DEFAULT_SPLINE_ORDER: usize = 5;

impl ProcessSettings {
    /// The paper's pipeline: Butterworth order 4 at `cutoff_hz`, filter then project, with
    /// the given metric, parameters estimated, central differences.
    pub fn paper(cutoff_hz: f64, metric: MetricKind) -> Self {
        ProcessSettings {
            sequence: Sequence::FilterThenProject,
            smoother: Smoother::Butterworth {
                filter: FilterSettings {
                    cutoff: Cutoff::Hz(cutoff_hz),
                    ..FilterSettings::default()
                },
                derivative: filter::Method::Central,
            },
            parameters: ParameterSource::Estimated,
            projection: ProjectionSettings {
                metric,
                ..ProjectionSettings::default()
            },
            end_blend_s: 0.0,
            ..ProcessSettings::default()
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), PipelineError> {
        let e = |m: String| PipelineError::Settings(m);
        match &self.smoother {
            Smoother::Butterworth { filter, .. } => {
                filter.validate().map_err(|x| e(x.to_string()))?
            }
            Smoother::Spline(s) => s.validate().map_err(e)?,
        }
        if !(0.0..=1.0).contains(&self.end_blend_weight) {
            return Err(e(format!(
                "end_blend_weight must be between 0 and 1, got {}",
                self.end_blend_weight
            )));
        }
        if !(self.end_blend_s.is_finite() && self.end_blend_s >= 0.0) {
            return Err(e(format!(
                "end_blend_s must be a finite number ≥ 0 s, got {}",
                self.end_blend_s
            )));
        }
        self.ik_metric.validate()?;
        self.projection.validate()?;
        self.invdyn.validate()?;
        Ok(())
    }
}

/// A trial as the pipeline needs it: model-ordered markers in metres.
#[derive(Clone, Debug)]
pub struct TrialInput {
    /// Sampling rate, Hz.
    pub rate_hz: f64,
    /// Time of each frame, s (rebuilt from the frame number and the rate).
    pub time: Vec<f64>,
    /// frames × model markers, metres, NaN = missing.
    pub markers: Vec<[f64; 3]>,
    /// External forces (already mapped to bodies).
    pub forces: Vec<ExternalForceSeries>,
}

/// Positions, velocities and accelerations, frames × n each.
#[derive(Clone, Debug, Default)]
pub struct Kinematics {
    /// q.
    pub q: Vec<f64>,
    /// q̇.
    pub qd: Vec<f64>,
    /// q̈.
    pub qdd: Vec<f64>,
}

/// What was done with the gaps of one marker.
#[derive(Clone, Debug, Serialize)]
pub struct MarkerGaps {
    /// Marker name.
    pub marker: String,
    /// Frames filled by the spline.
    pub filled_frames: usize,
    /// Frames left empty (gap too long, or at the trial ends).
    pub missing_frames: usize,
}

/// The estimated or model parameters.
#[derive(Clone, Debug, Serialize)]
pub struct ParameterReport {
    /// Where they come from.
    pub source: ParameterSource,
    /// Segment length |r_j − r_i| per body, m.
    pub lengths: Vec<(String, f64)>,
    /// Every constraint constant with its label.
    pub constants: Vec<(String, f64)>,
}

/// How one coordinate was smoothed.
#[derive(Clone, Debug, Serialize)]
pub struct ChannelSmoothing {
    /// Coordinate name, e.g. `B2_u_x`.
    pub coordinate: String,
    /// Spline: log₁₀ of the smoothing ratio used; Butterworth: the cutoff, Hz.
    pub value: f64,
    /// Spline: estimated noise standard deviation of the coordinate.
    pub noise_sd: Option<f64>,
}

/// Everything the pipeline produced.
#[derive(Debug)]
pub struct Outcome {
    /// The settings used.
    pub settings: ProcessSettings,
    /// Frame times.
    pub time: Vec<f64>,
    /// The raw measured coordinates (eq. 19).
    pub measured: Vec<f64>,
    /// Corrected kinematics.
    pub corrected: Kinematics,
    /// Filtered-only kinematics (same smoothing, no projection).
    pub baseline: Kinematics,
    /// The model with the constants used.
    pub model: Model,
    /// Parameters used.
    pub parameters: ParameterReport,
    /// Per-frame inverse-kinematics projection (`project_then_smooth`).
    pub ik_reports: Vec<FrameReport>,
    /// Per-frame final position projection.
    pub position_reports: Vec<FrameReport>,
    /// Per-frame rate projections.
    pub rate_reports: Vec<RatesReport>,
    /// Inverse dynamics on the corrected kinematics.
    pub loads: TrialDynamics,
    /// Inverse dynamics on the filtered-only kinematics.
    pub baseline_loads: TrialDynamics,
    /// Marker gaps.
    pub gaps: Vec<MarkerGaps>,
    /// Frames without enough markers for every body (left empty).
    pub flagged_frames: Vec<usize>,
    /// Smoothing per coordinate.
    pub smoothing: Vec<ChannelSmoothing>,
    /// Seconds per stage.
    pub timings: Vec<(String, f64)>,
    /// Markers placed from this trial (name, local coordinates, frames used), when the
    /// model file left them unplaced.
    pub estimated_markers: Vec<(String, [f64; 3], usize)>,
}

fn coordinate_names(model: &Model) -> Vec<String> {
    model
        .bodies
        .iter()
        .flat_map(|b| {
            natcoord::COORD_NAMES
                .iter()
                .map(move |c| format!("{}_{c}", b.name))
        })
        .collect()
}

/// Smooths every coordinate of `q` (frames × n): returns (q, q̇, q̈) and per-channel info.
fn smooth_all(
    q: &[f64],
    n: usize,
    dt: f64,
    rate: f64,
    smoother: &Smoother,
    names: &[String],
) -> Result<(Kinematics, Vec<ChannelSmoothing>), PipelineError> {
    let mut r = smooth_blocks(&[q], n, dt, rate, smoother, names)?;
    Ok(r.remove(0))
}

/// [`smooth_all`] of several blocks (each frames × n, each smoothed on its own) in one call:
/// the spline's searches then share their lanes, and blocks of one length the gain tables of
/// that length (each channel's result is the one [`smooth_all`] gives for its block alone).
fn smooth_blocks(
    blocks: &[&[f64]],
    n: usize,
    dt: f64,
    rate: f64,
    smoother: &Smoother,
    names: &[String],
) -> Result<Vec<(Kinematics, Vec<ChannelSmoothing>)>, PipelineError> {
    let mut outs = Vec::with_capacity(blocks.len());
    match smoother {
        Smoother::Spline(s) => {
            // the likelihood searches of `filter::smooth_lanes::LANES` channels at a time in
            // SIMD lanes, the groups in parallel, the results written into the tables
            for (b, (table, fits)) in filter::smooth_table_columns(blocks, n, dt, s)
                .into_iter()
                .enumerate()
            {
                let info = fits
                    .iter()
                    .enumerate()
                    .map(|(k, f)| match f {
                        Some(f) => Ok(ChannelSmoothing {
                            coordinate: names[k].clone(),
                            value: f.log_lambda,
                            noise_sd: Some(f.noise_sd),
                        }),
                        None => Err(PipelineError::TooShort {
                            frames: blocks[b].len() / n,
                            needed: 5,
                            why: format!("coordinate {} has fewer than 5 finite samples", names[k]),
                        }),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                let kin = Kinematics {
                    q: table.value,
                    qd: table.rate,
                    qdd: table.accel,
                };
                outs.push((kin, info));
            }
        }
        Smoother::Butterworth {
            filter: fs,
            derivative,
        } => {
            // channel k of block b is entry b·n + k; rows are w = n (at least 1, to chunk by)
            // wide
            let w = n.max(1);
            let channels: Vec<Vec<f64>> = blocks.iter().flat_map(|q| columns(q, n)).collect();
            // each block filtered on its own (a channel error names the block's channel)
            let mut filtered = Vec::with_capacity(channels.len());
            for block in channels.chunks(w) {
                filtered.extend(filter::filter_channels_parallel(block, rate, fs).map_err(
                    |e| PipelineError::Filter {
                        what: "coordinates".into(),
                        source: e,
                    },
                )?);
            }
            for (b, fo) in filtered.chunks(w).enumerate() {
                let frames = blocks[b].len() / w;
                let signals: Vec<&[f64]> = fo.iter().map(|o| &o.signal[..]).collect();
                let (qd, qdd) = derivatives(&signals, frames, dt, *derivative, names)?;
                let kin = Kinematics {
                    q: interleave(&signals, frames),
                    qd,
                    qdd,
                };
                let info = fo
                    .iter()
                    .enumerate()
                    .map(|(k, o)| ChannelSmoothing {
                        coordinate: names[k].clone(),
                        value: o.cutoff_hz.unwrap_or(f64::NAN),
                        noise_sd: None,
                    })
                    .collect();
                outs.push((kin, info));
            }
        }
    }
    Ok(outs)
}

/// The n columns of `a` (frames × n, row-major), read row by row.
fn columns(a: &[f64], n: usize) -> Vec<Vec<f64>> {
    let frames = a.len() / n.max(1);
    let mut cols: Vec<Vec<f64>> = (0..n).map(|_| Vec::with_capacity(frames)).collect();
    for row in a.chunks_exact(n.max(1)) {
        for (c, v) in cols.iter_mut().zip(row) {
            c.push(*v);
        }
    }
    cols
}

/// Columns (each `frames` long) interleaved into a frames × columns.len() array, the rows in
/// parallel (entries past a column's end stay NaN).
fn interleave(cols: &[&[f64]], frames: usize) -> Vec<f64> {
    let n = cols.len();
    let mut out = vec![0.0; frames * n];
    if n == 0 {
        return out;
    }
    const ROWS: usize = 256;
    out.par_chunks_mut(ROWS * n)
        .enumerate()
        .for_each(|(t, chunk)| {
            for (r, row) in chunk.chunks_exact_mut(n).enumerate() {
                let f = t * ROWS + r;
                for (x, c) in row.iter_mut().zip(cols) {
                    *x = c.get(f).copied().unwrap_or(f64::NAN);
                }
            }
        });
    out
}

/// First and second derivatives of the channels (channel k named `names[k]`, each `frames`
/// long), by [`deriv_nan`], interleaved into frames × channels arrays.
fn derivatives(
    channels: &[&[f64]],
    frames: usize,
    dt: f64,
    method: filter::Method,
    names: &[String],
) -> Result<(Vec<f64>, Vec<f64>), PipelineError> {
    assert_eq!(channels.len(), names.len(), "one name per channel");
    let (mut d1, mut d2) = (
        Vec::with_capacity(channels.len()),
        Vec::with_capacity(channels.len()),
    );
    for (x, name) in channels.iter().zip(names) {
        d1.push(deriv_nan(x, dt, 1, method, name)?);
        d2.push(deriv_nan(x, dt, 2, method, name)?);
    }
    Ok((
        interleave(&slices(&d1), frames),
        interleave(&slices(&d2), frames),
    ))
}

/// Each vector as a slice.
fn slices(v: &[Vec<f64>]) -> Vec<&[f64]> {
    v.iter().map(|x| &x[..]).collect()
}

/// Derivative of a signal that may hold NaN runs: each finite segment separately.
fn deriv_nan(
    x: &[f64],
    dt: f64,
    order: usize,
    method: filter::Method,
    name: &str,
) -> Result<Vec<f64>, PipelineError> {
    let mut out = vec![f64::NAN; x.len()];
    let mut k = 0;
    while k < x.len() {
        if !x[k].is_finite() {
            k += 1;
            continue;
        }
        let start = k;
        while k < x.len() && x[k].is_finite() {
            k += 1;
        }
        let seg = &x[start..k];
        match filter::derivative(seg, dt, order, method) {
            Ok(d) => out[start..k].copy_from_slice(&d),
            Err(filter::FilterError::TooShortForStencil { .. }) => {} // stays NaN
            Err(e) => {
                return Err(PipelineError::Filter {
                    what: format!("derivative of {name}"),
                    source: e,
                })
            }
        }
    }
    Ok(out)
}

/// The minimum number of frames the smoother needs.
pub fn min_frames(settings: &ProcessSettings, rate_hz: f64) -> usize {
    match &settings.smoother {
        Smoother::Spline(_) => 5,
        // what filtfilt itself requires; the padding does not depend on the cutoff, so an
        // `auto` cutoff is sized with a nominal one (a design error is reported by the
        // filtering itself)
        Smoother::Butterworth { filter: f, .. } => {
            let nominal = FilterSettings {
                cutoff: match f.cutoff {
                    Cutoff::Auto => Cutoff::Hz(rate_hz / 4.0),
                    c => c,
                },
                ..*f
            };
            nominal
                .design(rate_hz)
                .map(|bw| filter::filtfilt::min_frames(&bw, f.padtype, f.padlen))
                .unwrap_or(0)
        }
    }
}

/// Runs the whole pipeline on one trial.
pub fn process_trial(
    model: &Model,
    input: &TrialInput,
    settings: &ProcessSettings,
) -> Result<Outcome, PipelineError> {
    settings.validate()?;
    // Joint-angle smoothing needs a tree of revolute joints; other models fall back to
    // smoothing the natural coordinates (the resolved sequence is reported).
    let mut resolved = settings.clone();
    if resolved.sequence == Sequence::JointAngles && synth::ChainKinematics::new(model).is_err() {
        resolved.sequence = Sequence::ProjectThenSmooth;
    }
    let settings = &resolved;
    let mut timings = Vec::new();
    let mut clock = Instant::now();
    let mut lap = |name: &str, timings: &mut Vec<(String, f64)>| {
        timings.push((name.to_string(), clock.elapsed().as_secs_f64()));
        clock = Instant::now();
    };
    let n = model.n_coords();
    let nm = model.markers.len();
    let frames = input.time.len();
    if input.markers.len() != frames * nm {
        return Err(PipelineError::Settings(format!(
            "{} marker positions for {frames} frames × {nm} markers",
            input.markers.len()
        )));
    }
    let needed = min_frames(settings, input.rate_hz);
    if frames < needed {
        return Err(PipelineError::TooShort {
            frames,
            needed,
            why: "the smoothing needs at least this many".into(),
        });
    }
    let dt = 1.0 / input.rate_hz;

    // 1. Gaps: fill short runs per marker coordinate.
    let policy = filter::GapPolicy {
        max_gap_frames: settings.max_gap_frames,
        ..filter::GapPolicy::default()
    };
    let markers = &input.markers;
    // the markers in parallel; a marker without a missing sample is left as it is (and the
    // positions are not copied when no marker has one)
    let filled: Vec<(MarkerGaps, Option<[Vec<f64>; 3]>)> = (0..nm)
        .into_par_iter()
        .map(|m| {
            let mut gap = MarkerGaps {
                marker: model.markers[m].name.clone(),
                filled_frames: 0,
                missing_frames: 0,
            };
            let complete = (0..frames).all(|k| markers[k * nm + m].iter().all(|v| v.is_finite()));
            if complete {
                return (gap, None);
            }
            let chans = [0, 1, 2].map(|d| {
                let mut ch: Vec<f64> = (0..frames).map(|k| markers[k * nm + m][d]).collect();
                let rep = filter::gaps::fill_short_gaps(&mut ch, &policy);
                if d == 0 {
                    gap.filled_frames = rep.interpolated_frames;
                    gap.missing_frames = rep.nan_frames;
                }
                ch
            });
            (gap, Some(chans))
        })
        .collect();
    let mut markers = std::borrow::Cow::Borrowed(markers.as_slice());
    let mut gaps = Vec::with_capacity(nm);
    for (m, (gap, chans)) in filled.into_iter().enumerate() {
        if let Some(chans) = chans {
            let markers = markers.to_mut();
            for (d, ch) in chans.iter().enumerate() {
                for (k, v) in ch.iter().enumerate() {
                    markers[k * nm + m][d] = *v;
                }
            }
        }
        gaps.push(gap);
    }
    lap("gaps", &mut timings);

    // Markers the model file leaves unplaced: local coordinates from this trial (eq. 19b).
    let placed_model;
    let mut estimated_markers = Vec::new();
    let model = if model.has_unplaced_markers() {
        let (m, report) = model.with_estimated_markers(&markers);
        placed_model = m;
        estimated_markers = report;
        &placed_model
    } else {
        model
    };

    // 2. Measured coordinates (eq. 19).
    let map = MarkerMap::new(model);
    let mut measured = vec![0.0; frames * n];
    // frames in parallel (64 a task, one fit buffer a task); flagged = a body without fit
    let mut missing = vec![false; frames];
    measured
        .par_chunks_mut(n * 64)
        .zip(missing.par_chunks_mut(64))
        .enumerate()
        .for_each(|(t, (qc, mc))| {
            let mut fits = vec![BodyFit::Missing; model.bodies.len()];
            for (j, (qf, m)) in qc.chunks_mut(n).zip(mc.iter_mut()).enumerate() {
                let k = t * 64 + j;
                map.measured_coordinates(model, &markers[k * nm..(k + 1) * nm], qf, &mut fits);
                *m = fits.contains(&BodyFit::Missing);
            }
        });
    let flagged: Vec<usize> = (0..frames).filter(|&k| missing[k]).collect();
    lap("measured_coordinates", &mut timings);

    // 3. Parameters.
    let names = coordinate_names(model);
    let (model_used, parameters) = parameters_for(model, &measured, n, settings.parameters);
    lap("parameters", &mut timings);

    // 4–6. The filtered-only baseline (smoothing, then inverse dynamics) and the corrected
    // chain are independent (except in the paper's order, which projects the baseline):
    // they run side by side, each stage parallel inside, so the serial parts of one branch
    // overlap with the other. Each branch times its own stages.
    let loads_per_frame = ExternalForceSeries::resample(&input.forces, &input.time);
    let baseline_branch = || -> Result<Branch, PipelineError> {
        let mut timings = Vec::new();
        let clock = Instant::now();
        let (mut baseline, info) =
            smooth_all(&measured, n, dt, input.rate_hz, &settings.smoother, &names)?;
        timings.push((
            "smoothing_measured".to_string(),
            clock.elapsed().as_secs_f64(),
        ));
        let kept = (settings.sequence == Sequence::FilterThenProject).then(|| baseline.clone());
        for &k in &flagged {
            for a in [&mut baseline.q, &mut baseline.qd, &mut baseline.qdd] {
                a[k * n..(k + 1) * n].fill(f64::NAN);
            }
        }
        let clock = Instant::now();
        let loads = invdyn::inverse_dynamics(
            &model_used,
            &settings.invdyn,
            &baseline.q,
            &baseline.qd,
            &baseline.qdd,
            &loads_per_frame,
        )?;
        timings.push((
            "inverse_dynamics_filtered_only".to_string(),
            clock.elapsed().as_secs_f64(),
        ));
        Ok(Branch {
            kept,
            kin: baseline,
            info,
            loads,
            timings,
        })
    };
    let corrected_branch = |start: Option<(&Kinematics, &[ChannelSmoothing])>| {
        corrected_chain(
            model,
            &model_used,
            settings,
            &measured,
            &flagged,
            &loads_per_frame,
            (dt, input.rate_hz),
            &names,
            start,
        )
    };
    let (base, corr) = if settings.sequence == Sequence::FilterThenProject {
        let base = baseline_branch()?;
        let kept = base.kept.as_ref().expect("kept for the paper's order");
        let corr = corrected_branch(Some((kept, &base.info)))?;
        (base, corr)
    } else {
        let (b, c) = rayon::join(baseline_branch, || corrected_branch(None));
        (b?, c?)
    };
    timings.extend(base.timings);
    let Corrected {
        kin: corrected,
        smoothing,
        ik_reports,
        position_reports,
        rate_reports,
        loads,
        timings: corrected_timings,
    } = corr;
    timings.extend(corrected_timings);
    let baseline = base.kin;
    let baseline_loads = base.loads;
    Ok(Outcome {
        settings: settings.clone(),
        time: input.time.clone(),
        measured,
        corrected,
        baseline,
        model: model_used,
        parameters,
        ik_reports,
        position_reports,
        rate_reports,
        loads,
        baseline_loads,
        gaps,
        flagged_frames: flagged,
        smoothing,
        timings,
        estimated_markers,
    })
}

/// The baseline branch of [`process_trial`]: the smoothed measured coordinates before the
/// flagged frames are emptied (`kept`, only for the paper's order, which projects them), the
/// kinematics the dynamics used, the smoothing report, the loads and the stage timings.
struct Branch {
    kept: Option<Kinematics>,
    kin: Kinematics,
    info: Vec<ChannelSmoothing>,
    loads: TrialDynamics,
    timings: Vec<(String, f64)>,
}

/// What the corrected chain gives, with its stage timings.
struct Corrected {
    kin: Kinematics,
    smoothing: Vec<ChannelSmoothing>,
    ik_reports: Vec<FrameReport>,
    position_reports: Vec<FrameReport>,
    rate_reports: Vec<RatesReport>,
    loads: TrialDynamics,
    timings: Vec<(String, f64)>,
}

/// The corrected chain of [`process_trial`] for `settings.sequence`: consistent kinematics
/// (eqs. 20–22) and their inverse dynamics. `start` is the smoothed baseline and its report,
/// which the paper's order (`filter_then_project`) projects; the other orders start from
/// the measured coordinates.
#[allow(clippy::too_many_arguments)]
fn corrected_chain(
    model: &Model,
    model_used: &Model,
    settings: &ProcessSettings,
    measured: &[f64],
    flagged: &[usize],
    loads_per_frame: &[Vec<invdyn::AppliedLoad>],
    (dt, rate_hz): (f64, f64),
    names: &[String],
    start: Option<(&Kinematics, &[ChannelSmoothing])>,
) -> Result<Corrected, PipelineError> {
    let n = model.n_coords();
    let frames = measured.len() / n;
    let mut timings = Vec::new();
    let mut clock = Instant::now();
    let mut lap = |name: &str, timings: &mut Vec<(String, f64)>| {
        timings.push((name.to_string(), clock.elapsed().as_secs_f64()));
        clock = Instant::now();
    };
    let final_metric = Metric::new(model_used, &settings.projection.metric)?;
    let mut ik_reports = Vec::new();
    let (mut corrected, smoothing, position_reports) = match settings.sequence {
        Sequence::FilterThenProject => {
            let Some((baseline, baseline_info)) = start else {
                return Err(PipelineError::Settings(
                    "the filter_then_project order projects the smoothed baseline".into(),
                ));
            };
            let mut k = baseline.clone();
            let reports = projection::project_positions(
                model_used,
                &final_metric,
                &settings.projection,
                &mut k.q,
            );
            lap("position_projection", &mut timings);
            // The paper differentiates the corrected positions; the spline gives its own
            // rates and accelerations, which are projected as they are.
            if let Smoother::Butterworth { derivative, .. } = &settings.smoother {
                let cols = columns(&k.q, n);
                (k.qd, k.qdd) = derivatives(&slices(&cols), frames, dt, *derivative, names)?;
            }
            lap("differentiation", &mut timings);
            (k, baseline_info.to_vec(), reports)
        }
        Sequence::ProjectThenSmooth => {
            let q;
            (q, ik_reports) = inverse_kinematics(model_used, settings, measured)?;
            lap("ik_projection", &mut timings);
            let (mut k, info) = smooth_all(&q, n, dt, rate_hz, &settings.smoother, names)?;
            lap("smoothing_consistent", &mut timings);
            let reports = projection::project_positions(
                model_used,
                &final_metric,
                &settings.projection,
                &mut k.q,
            );
            lap("position_projection", &mut timings);
            (k, info, reports)
        }
        Sequence::Driven => {
            let q;
            (q, ik_reports) = inverse_kinematics(model_used, settings, measured)?;
            lap("ik_projection", &mut timings);
            let Smoother::Spline(spline) = &settings.smoother else {
                return Err(PipelineError::Settings(
                    "the driven sequence smooths the joint angles with the spline smoother".into(),
                ));
            };
            let dk = driven::silva_ambrosio(model_used, &q, dt, spline)
                .map_err(|e| PipelineError::Settings(format!("driven kinematics: {e}")))?;
            let info = dk
                .smoothing
                .iter()
                .map(|a| ChannelSmoothing {
                    coordinate: a.joint.clone(),
                    value: a.log_lambda,
                    noise_sd: Some(a.noise_sd),
                })
                .collect();
            let mut k = Kinematics {
                q: dk.q,
                qd: dk.qd,
                qdd: dk.qdd,
            };
            let reports = projection::project_positions(
                model_used,
                &final_metric,
                &settings.projection,
                &mut k.q,
            );
            lap("driven_kinematics", &mut timings);
            (k, info, reports)
        }
        Sequence::JointAngles => {
            let q;
            (q, ik_reports) = inverse_kinematics(model_used, settings, measured)?;
            lap("ik_projection", &mut timings);
            let chain = synth::ChainKinematics::new(model)
                .map_err(|e| PipelineError::Settings(format!("joint-angle smoothing: {e}")))?;
            let nj = model.joints.len();
            // every joint is revolute here (the chain recursion accepted the model)
            let angles: Vec<f64> = driven::joint_angle_trajectory(model, &q)
                .into_iter()
                .flatten()
                .collect();
            let angle_names: Vec<String> = model.joints.iter().map(|j| j.name.clone()).collect();
            let (sm, info) =
                smooth_all(&angles, nj, dt, rate_hz, &settings.smoother, &angle_names)?;
            lap("smoothing_angles", &mut timings);
            // the natural-coordinate spline of the IK result on the end segments only, both
            // in one call (one length: they share the gain tables), before the IK positions'
            // memory becomes the corrected positions
            let t_end = frames.saturating_sub(1) as f64 * dt;
            let tb = settings.end_blend_s;
            let ends = if tb > 0.0 && frames > 1 {
                let seg = (((END_SEGMENT_S.max(10.0 * tb)) / dt).ceil() as usize).min(frames);
                let part = |start: usize| &q[start * n..(start + seg) * n];
                let parts: Vec<&[f64]> = if seg == frames {
                    vec![part(0)]
                } else {
                    vec![part(0), part(frames - seg)]
                };
                let kn = smooth_blocks(&parts, n, dt, rate_hz, &settings.smoother, names)?;
                Some((seg, kn))
            } else {
                None
            };
            // (q's memory holds the IK positions, qd and qdd are zeroed, not filled: every
            // entry is written below, the frames in parallel, so the new pages are first
            // touched in parallel)
            let mut k = Kinematics {
                q,
                qd: vec![0.0; frames * n],
                qdd: vec![0.0; frames * n],
            };
            k.q.par_chunks_mut(n)
                .zip(k.qd.par_chunks_mut(n))
                .zip(k.qdd.par_chunks_mut(n))
                .enumerate()
                .for_each_init(
                    || chain.scratch(),
                    |scratch, (f, ((q, qd), qdd))| {
                        let r = f * nj..(f + 1) * nj;
                        let out = synth::NaturalOut {
                            q: &mut *q,
                            qd: &mut *qd,
                            qdd: &mut *qdd,
                        };
                        let (a, ad, add) = (&sm.q[r.clone()], &sm.qd[r.clone()], &sm.qdd[r]);
                        if chain.natural_into(a, ad, add, scratch, out).is_err() {
                            // natural_into fails only on lengths (the chain and n come from
                            // the same model, so never expected); such a frame stays empty
                            for x in [q, qd, qdd] {
                                x.fill(f64::NAN);
                            }
                        }
                    },
                );
            if let Some((seg, ends)) = ends {
                for (start, (kn, _)) in [0, frames - seg].into_iter().zip(ends) {
                    for g in 0..seg {
                        let f = start + g;
                        let t = f as f64 * dt;
                        let d = t.min(t_end - t);
                        if d >= tb {
                            continue;
                        }
                        let w = settings.end_blend_weight
                            * 0.5
                            * (1.0 + (std::f64::consts::PI * d / tb).cos());
                        for (a, b) in [
                            (&mut k.q, &kn.q),
                            (&mut k.qd, &kn.qd),
                            (&mut k.qdd, &kn.qdd),
                        ] {
                            for i in 0..n {
                                let (x, y) = (&mut a[f * n + i], b[g * n + i]);
                                if y.is_finite() && x.is_finite() {
                                    *x = w * y + (1.0 - w) * *x;
                                }
                            }
                        }
                    }
                }
            }
            let reports = projection::project_positions(
                model_used,
                &final_metric,
                &settings.projection,
                &mut k.q,
            );
            lap("driven_kinematics", &mut timings);
            (k, info, reports)
        }
    };
    // Frames without enough markers stay empty.
    for &k in flagged {
        for a in [&mut corrected.q, &mut corrected.qd, &mut corrected.qdd] {
            a[k * n..(k + 1) * n].fill(f64::NAN);
        }
    }
    let rate_reports = projection::project_rates(
        model_used,
        &final_metric,
        (&settings.projection).into(),
        &corrected.q,
        &mut corrected.qd,
        &mut corrected.qdd,
    );
    lap("rate_projection", &mut timings);

    let loads = invdyn::inverse_dynamics(
        model_used,
        &settings.invdyn,
        &corrected.q,
        &corrected.qd,
        &corrected.qdd,
        loads_per_frame,
    )?;
    lap("inverse_dynamics", &mut timings);
    Ok(Corrected {
        kin: corrected,
        smoothing,
        ik_reports,
        position_reports,
        rate_reports,
        loads,
        timings,
    })
}

/// Inverse kinematics in natural coordinates: every frame of the measured coordinates
/// projected onto the constraint manifold in `settings.ik_metric` (eq. 20), with the
/// position projection's tolerances. Returns the consistent frames and their reports.
fn inverse_kinematics(
    model: &Model,
    settings: &ProcessSettings,
    measured: &[f64],
) -> Result<(Vec<f64>, Vec<FrameReport>), PipelineError> {
    let metric = Metric::new(model, &settings.ik_metric)?;
    let ik_settings = ProjectionSettings {
        metric: settings.ik_metric.clone(),
        ..settings.projection.clone()
    };
    // copied in parallel (its pages first touched by both threads)
    let mut q = vec![0.0; measured.len()];
    q.par_chunks_mut(1 << 14)
        .zip(measured.par_chunks(1 << 14))
        .for_each(|(d, s)| d.copy_from_slice(s));
    let reports = projection::project_positions(model, &metric, &ik_settings, &mut q);
    Ok((q, reports))
}

/// The model with the constants from `source`, and their report.
fn parameters_for(
    model: &Model,
    measured: &[f64],
    n: usize,
    source: ParameterSource,
) -> (Model, ParameterReport) {
    let (m, lengths) = match source {
        ParameterSource::Model => (
            model.clone(),
            model
                .bodies
                .iter()
                .map(|b| b.reference_length())
                .collect::<Vec<_>>(),
        ),
        ParameterSource::Estimated => {
            let frames = measured
                .chunks(n)
                .filter(|r| r.iter().all(|x| x.is_finite()));
            let est = natcoord::estimate_parameters(model, frames);
            (model.with_parameters(&est.constants), est.lengths)
        }
    };
    let report = ParameterReport {
        source,
        lengths: m
            .bodies
            .iter()
            .zip(&lengths)
            .map(|(b, l)| (b.name.clone(), *l))
            .collect(),
        constants: m
            .constraints
            .iter()
            .map(|c| (c.label.clone(), c.sp.c))
            .collect(),
    };
    (m, report)
}

/// True when every frame of the corrected kinematics is on the manifold.
pub fn all_converged(o: &Outcome) -> bool {
    o.position_reports
        .iter()
        .all(|r| r.status == FrameStatus::Converged)
}
