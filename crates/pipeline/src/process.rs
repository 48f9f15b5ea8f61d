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

use crate::outcome::{Kinematics, MarkerGaps, Outcome, ParameterReport, TrialInput};
use crate::progress::{Laps, Observer, Silent, Stage};
use crate::sequences::{corrected_chain, Corrected, TrialContext};
use crate::settings::{ParameterSource, ProcessSettings, Sequence};
use crate::smoothing::{coordinate_names, smooth_all};
use crate::{ChannelSmoothing, PipelineError};
use invdyn::{ExternalForceSeries, TrialDynamics};
use natcoord::{BodyFit, JointChain, MarkerMap, Model};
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
    laps.lap(Stage::MeasuredCoordinates);

    // 3. Parameters.
    let names = coordinate_names(model);
    let (model_used, parameters) = parameters_for(model, &measured, n, settings.parameters);
    laps.lap(Stage::Parameters);

    // 4–6. The filtered-only baseline (smoothing, then inverse dynamics) and the corrected
    // chain are independent (except in the paper's order, which projects the baseline):
    // they run side by side, each stage parallel inside, so the serial parts of one branch
    // overlap with the other. Each branch times its own stages.
    let loads_per_frame = ExternalForceSeries::resample(&input.forces, &input.time);
    let cx = TrialContext {
        model,
        chain: chain.as_ref(),
        model_used: &model_used,
        settings,
        measured: &measured,
        flagged: &flagged,
        loads_per_frame: &loads_per_frame,
        dt: 1.0 / input.rate_hz,
        rate_hz: input.rate_hz,
        names: &names,
        observer,
    };
    let (base, corr) = branches(&cx)?;
    let mut timings = laps.timings;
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
    Ok(Outcome {
        settings: settings.clone(),
        time: input.time.clone(),
        measured,
        corrected,
        baseline: base.kin,
        model: model_used,
        parameters,
        ik_reports,
        position_reports,
        rate_reports,
        loads,
        baseline_loads: base.loads,
        gaps,
        outliers,
        flagged_frames: flagged,
        smoothing,
        timings,
        estimated_markers,
    })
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
    for &k in cx.flagged {
        for a in [&mut baseline.q, &mut baseline.qd, &mut baseline.qdd] {
            a[k * n..(k + 1) * n].fill(f64::NAN);
        }
    }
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
