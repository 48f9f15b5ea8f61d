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
//!
//! The corrected chain of each order is in `sequences.rs`.

use crate::outcome::{Kinematics, MarkerGaps, Outcome, ParameterReport, Streamed, TrialInput};
use crate::progress::{Laps, Observer, Silent, Stage};
use crate::sequences::{corrected_chain, Corrected, TrialContext};
use crate::settings::{ParameterSource, ProcessSettings, Sequence};
use crate::smoothing::{coordinate_names, smooth_all};
use crate::stream::{Block, BlockSink};
use crate::{ChannelSmoothing, PipelineError};
use invdyn::{ExternalForceSeries, TrialDynamics};
use natcoord::{BodyFit, JointChain, MarkerMap, Model};
use projection::{FrameReport, RatesReport};
use rayon::prelude::*;
use std::borrow::Cow;

/// Runs the whole method on one trial, exactly as `kinecon process` does: the corrected
/// kinematics and loads, and beside them the filtered-only baseline.
pub fn process(
    model: &Model,
    input: &TrialInput,
    settings: &ProcessSettings,
) -> Result<Outcome, PipelineError> {
    process_with(model, input, settings, &Silent)
}

/// [`process`], telling `observer` of each [`Stage`] as it ends (from the worker threads).
pub fn process_with(
    model: &Model,
    input: &TrialInput,
    settings: &ProcessSettings,
    observer: &dyn Observer,
) -> Result<Outcome, PipelineError> {
    let mut all = Collector::default();
    let s = process_streamed(model, input, settings, observer, &mut all)?;
    Ok(all.into_outcome(s))
}

/// A [`BlockSink`] that joins the blocks of a trial into whole-trial arrays, the
/// [`Outcome`] of [`process_with`] (the first block's are taken as they are: a trial
/// processed whole is not copied).
#[derive(Debug, Default)]
pub struct Collector {
    corrected: Kinematics,
    baseline: Kinematics,
    ik_reports: Vec<FrameReport>,
    position_reports: Vec<FrameReport>,
    rate_reports: Vec<RatesReport>,
    loads: TrialDynamics,
    baseline_loads: TrialDynamics,
}

impl Collector {
    /// A collector with room for the reports and the loads of `frames` frames (they then
    /// grow once, not by doubling; the kinematics grow as they come).
    pub fn with_capacity(frames: usize) -> Collector {
        let mut c = Collector {
            ik_reports: Vec::with_capacity(frames),
            position_reports: Vec::with_capacity(frames),
            rate_reports: Vec::with_capacity(frames),
            ..Collector::default()
        };
        c.loads.reserve(frames);
        c.baseline_loads.reserve(frames);
        c
    }

    /// Frames collected so far.
    pub fn frames(&self) -> usize {
        self.loads.len()
    }

    /// The trial's [`Outcome`]: the blocks collected and the rest of `s`.
    pub fn into_outcome(self, s: Streamed) -> Outcome {
        let Collector {
            corrected,
            baseline,
            ik_reports,
            position_reports,
            rate_reports,
            loads,
            baseline_loads,
        } = self;
        Outcome {
            settings: s.settings,
            time: s.time,
            measured: s.measured,
            corrected,
            baseline,
            model: s.model,
            parameters: s.parameters,
            ik_reports,
            position_reports,
            rate_reports,
            loads,
            baseline_loads,
            gaps: s.gaps,
            outliers: s.outliers,
            flagged_frames: s.flagged_frames,
            smoothing: s.smoothing,
            timings: s.timings,
            estimated_markers: s.estimated_markers,
        }
    }
}

impl BlockSink for Collector {
    fn block(&mut self, b: Block<'_>) -> Result<(), String> {
        for (all, part) in [
            (&mut self.corrected, b.corrected),
            (&mut self.baseline, b.baseline),
        ] {
            for (x, y) in [
                (&mut all.q, part.q),
                (&mut all.qd, part.qd),
                (&mut all.qdd, part.qdd),
            ] {
                if x.is_empty() {
                    *x = y;
                } else {
                    x.extend(y);
                }
            }
        }
        self.ik_reports.extend_from_slice(b.ik_reports);
        self.position_reports.extend(b.position_reports);
        self.rate_reports.extend(b.rate_reports);
        self.loads.append(b.loads);
        self.baseline_loads.append(b.baseline_loads);
        Ok(())
    }
}

/// The whole method on one trial with its per-frame results handed to `sink` in blocks of
/// frames, in order ([`Block`]; `stream.rs` says which trials are cut into blocks and how the
/// blocks are smoothed): what [`process_with`] does, without keeping the outputs — a trial's
/// memory is then its inputs, its measured and joint coordinates and what `sink` keeps.
/// Returns everything else of the [`Outcome`].
pub fn process_streamed(
    model: &Model,
    input: &TrialInput,
    settings: &ProcessSettings,
    observer: &dyn Observer,
    sink: &mut dyn BlockSink,
) -> Result<Streamed, PipelineError> {
    settings.validate()?;
    let chain = chain_for(model, settings)?;
    let mut laps = Laps::new(observer);
    check_input(model, input, settings)?;
    let n = model.n_coords();

    // 1. Screening (units, gross outliers as gaps), then gaps: short runs filled per marker.
    let frames = input.time.len();
    let (screened, outliers) =
        crate::outliers::screen_markers(model, &input.markers, frames, &settings.outliers)?;
    let raw = screened.as_deref().unwrap_or(&input.markers);
    let (markers, gaps) = fill_gaps(model, raw, frames, settings.max_gap_frames);
    laps.lap(Stage::Gaps);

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
    let (measured, flagged) = measured_coordinates(model, &markers, frames);
    drop(markers);
    drop(screened);
    laps.lap(Stage::MeasuredCoordinates);

    // 3. Parameters.
    let names = coordinate_names(model);
    let (model_used, parameters) = parameters_for(model, &measured, n, settings.parameters);
    laps.lap(Stage::Parameters);

    // 4–6. The filtered-only baseline (smoothing, then inverse dynamics) and the corrected
    // chain: whole (side by side, `branches`) or in blocks (`stream.rs`).
    let streamed = settings.streams(frames);
    let loads_per_frame = if streamed {
        Vec::new()
    } else {
        ExternalForceSeries::resample(&input.forces, &input.time)
    };
    let cx = TrialContext {
        model,
        chain: chain.as_ref(),
        model_used: &model_used,
        settings,
        measured: &measured,
        flagged: &flagged,
        loads_per_frame: &loads_per_frame,
        forces: &input.forces,
        time: &input.time,
        dt: 1.0 / input.rate_hz,
        rate_hz: input.rate_hz,
        names: &names,
        observer,
    };
    let mut timings = laps.timings;
    let (smoothing, blocks) = if streamed {
        let (smoothing, t) = crate::stream::stream_tail(&cx, sink)?;
        timings.extend(t);
        (smoothing, frames.div_ceil(settings.block_frames))
    } else {
        (whole_tail(&cx, sink, &mut timings)?, 1)
    };
    Ok(Streamed {
        settings: settings.clone(),
        time: input.time.clone(),
        measured,
        model: model_used,
        parameters,
        gaps,
        outliers,
        flagged_frames: flagged,
        smoothing,
        timings,
        estimated_markers,
        blocks,
    })
}

/// Both branches on the whole trial, handed to `sink` as one block; returns the corrected
/// chain's smoothing report (the stage timings appended to `timings`).
fn whole_tail(
    cx: &TrialContext,
    sink: &mut dyn BlockSink,
    timings: &mut Vec<(String, f64)>,
) -> Result<Vec<ChannelSmoothing>, PipelineError> {
    let (base, corr) = branches(cx)?;
    timings.extend(base.timings);
    timings.extend(corr.timings);
    let frames = cx.time.len();
    let block = Block {
        start: 0,
        model: cx.model_used,
        time: cx.time,
        corrected: corr.kin,
        baseline: base.kin,
        ik_reports: &corr.ik_reports,
        position_reports: corr.position_reports,
        rate_reports: corr.rate_reports,
        loads: corr.loads,
        baseline_loads: base.loads,
    };
    sink.block(block).map_err(|message| PipelineError::Sink {
        first: 0,
        last: frames.saturating_sub(1),
        message,
    })?;
    Ok(corr.smoothing)
}

/// The filtered-only baseline and the corrected chain: side by side, except in the paper's
/// order, which projects the smoothed baseline.
fn branches(cx: &TrialContext) -> Result<(Branch, Corrected), PipelineError> {
    if cx.settings.sequence == Sequence::FilterThenProject {
        let base = baseline_branch(cx)?;
        let Some(kept) = base.kept.as_ref() else {
            return Err(PipelineError::Settings(
                "the filter_then_project order projects the smoothed baseline".into(),
            ));
        };
        let corr = corrected_chain(cx, Some((kept, &base.info)))?;
        Ok((base, corr))
    } else {
        let (b, c) = rayon::join(|| baseline_branch(cx), || corrected_chain(cx, None));
        Ok((b?, c?))
    }
}

/// The model's joint chain when the sequence needs it (`joint_angles`: a tree of
/// revolute, universal, spherical and free joints rooted at ground); a model it cannot take
/// is an error that says why.
fn chain_for(
    model: &Model,
    settings: &ProcessSettings,
) -> Result<Option<JointChain>, PipelineError> {
    if settings.sequence != Sequence::JointAngles {
        return Ok(None);
    }
    JointChain::new(model)
        .map(Some)
        .map_err(|e| PipelineError::Sequence {
            sequence: "joint_angles",
            what: "this model",
            why: e.to_string(),
        })
}

/// The input's sizes agree with the model, and the trial is long enough for the smoothing.
fn check_input(
    model: &Model,
    input: &TrialInput,
    settings: &ProcessSettings,
) -> Result<(), PipelineError> {
    let nm = model.markers().len();
    let frames = input.time.len();
    if input.markers.len() != frames * nm {
        return Err(PipelineError::Settings(format!(
            "{} marker positions for {frames} frames × {nm} markers",
            input.markers.len()
        )));
    }
    let needed = settings.min_frames(input.rate_hz);
    if frames < needed {
        return Err(PipelineError::TooShort {
            frames,
            needed,
            why: "the smoothing needs at least this many".into(),
        });
    }
    Ok(())
}

/// Short gaps of every marker (`frames` × model markers, NaN = missing) filled by a cubic
/// spline, the markers in parallel; a marker without a missing sample is left as it is (and
/// the positions are not copied when no marker has one). Returns the positions and, per
/// marker, what was done.
fn fill_gaps<'m>(
    model: &Model,
    markers: &'m [[f64; 3]],
    frames: usize,
    max_gap_frames: usize,
) -> (Cow<'m, [[f64; 3]]>, Vec<MarkerGaps>) {
    let policy = filter::GapPolicy {
        max_gap_frames,
        ..filter::GapPolicy::default()
    };
    let nm = model.markers().len();
    let filled: Vec<(MarkerGaps, Option<[Vec<f64>; 3]>)> = (0..nm)
        .into_par_iter()
        .map(|m| {
            let mut gap = MarkerGaps {
                marker: model.markers()[m].name.clone(),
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
    let mut markers = Cow::Borrowed(markers);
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
    (markers, gaps)
}

/// The measured coordinates (eq. 19) of every frame (frames × n), the frames in parallel (64
/// a task, one fit buffer a task), and the flagged frames: those where a body has no fit.
fn measured_coordinates(
    model: &Model,
    markers: &[[f64; 3]],
    frames: usize,
) -> (Vec<f64>, Vec<usize>) {
    let n = model.n_coords();
    let nm = model.markers().len();
    let map = MarkerMap::new(model);
    let mut measured = vec![0.0; frames * n];
    let mut missing = vec![false; frames];
    measured
        .par_chunks_mut(n * 64)
        .zip(missing.par_chunks_mut(64))
        .enumerate()
        .for_each(|(t, (qc, mc))| {
            let mut fits = vec![BodyFit::Missing; model.bodies().len()];
            for (j, (qf, m)) in qc.chunks_mut(n).zip(mc.iter_mut()).enumerate() {
                let k = t * 64 + j;
                map.measured_coordinates(model, &markers[k * nm..(k + 1) * nm], qf, &mut fits);
                *m = fits.contains(&BodyFit::Missing);
            }
        });
    let flagged: Vec<usize> = (0..frames).filter(|&k| missing[k]).collect();
    (measured, flagged)
}

/// The baseline branch of [`process`]: the smoothed measured coordinates before the
/// flagged frames are emptied (`kept`, only for the paper's order, which projects them), the
/// kinematics the dynamics used, the smoothing report, the loads and the stage timings.
struct Branch {
    kept: Option<Kinematics>,
    kin: Kinematics,
    info: Vec<ChannelSmoothing>,
    loads: TrialDynamics,
    timings: Vec<(String, f64)>,
}

/// The filtered-only baseline: the measured coordinates smoothed (flagged frames emptied)
/// and their inverse dynamics, no projection.
fn baseline_branch(cx: &TrialContext) -> Result<Branch, PipelineError> {
    let settings = cx.settings;
    let n = cx.model.n_coords();
    let mut laps = Laps::new(cx.observer);
    let (mut baseline, info) = smooth_all(
        cx.measured,
        n,
        cx.dt,
        cx.rate_hz,
        &settings.smoother.per_coordinate(),
        cx.names,
    )?;
    laps.lap(Stage::SmoothingMeasured);
    let kept = (settings.sequence == Sequence::FilterThenProject).then(|| baseline.clone());
    crate::stream::empty_flagged(cx.flagged, 0, cx.time.len(), n, &mut baseline);
    laps.restart();
    let loads = invdyn::InverseDynamics::new(cx.model_used, &settings.invdyn)?.solve(
        &baseline.q,
        &baseline.qd,
        &baseline.qdd,
        cx.loads_per_frame,
    )?;
    laps.lap(Stage::InverseDynamicsFilteredOnly);
    Ok(Branch {
        kept,
        kin: baseline,
        info,
        loads,
        timings: laps.timings,
    })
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
                .bodies()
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
            .bodies()
            .iter()
            .zip(&lengths)
            .map(|(b, l)| (b.name.clone(), *l))
            .collect(),
        constants: m
            .constraints()
            .iter()
            .map(|c| (c.label.clone(), c.sp.c))
            .collect(),
    };
    (m, report)
}
