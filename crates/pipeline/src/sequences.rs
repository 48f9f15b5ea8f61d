//! The corrected chain of [`crate::process`], one function per [`Sequence`]: consistent
//! positions (eq. 20), then the rate projections (eqs. 21–22) and inverse dynamics (eq. 24)
//! common to every order.

use crate::outcome::{ChannelSmoothing, Kinematics};
use crate::progress::{Laps, Observer, Stage};
use crate::settings::{ProcessSettings, Sequence, Smoother, END_SEGMENT_S};
use crate::smoothing::{columns, derivatives, slices, smooth_all, smooth_blocks};
use crate::PipelineError;
use invdyn::TrialDynamics;
use natcoord::{JointChain, Model};
use projection::{FrameReport, ProjectionSettings, Projector, RatesReport};
use rayon::prelude::*;

/// What both branches of one trial share: the models, the settings, the measured
/// coordinates and the applied loads.
pub(crate) struct TrialContext<'a> {
    /// The model with every marker placed.
    pub(crate) model: &'a Model,
    /// Its joint chain (the `joint_angles` sequence; `None` for the others).
    pub(crate) chain: Option<&'a JointChain>,
    /// The same model with the constraint constants used (`settings.parameters`).
    pub(crate) model_used: &'a Model,
    /// The settings.
    pub(crate) settings: &'a ProcessSettings,
    /// The measured coordinates (eq. 19), frames × n.
    pub(crate) measured: &'a [f64],
    /// Frames without enough markers for every body (left empty).
    pub(crate) flagged: &'a [usize],
    /// The external loads resampled at the frames (empty when the trial streams: each block
    /// resamples `forces` at its `time`).
    pub(crate) loads_per_frame: &'a [Vec<invdyn::AppliedLoad>],
    /// The external loads as given.
    pub(crate) forces: &'a [invdyn::ExternalForceSeries],
    /// Frame times, s.
    pub(crate) time: &'a [f64],
    /// Sampling interval, s.
    pub(crate) dt: f64,
    /// Sampling rate, Hz.
    pub(crate) rate_hz: f64,
    /// The coordinate names (`B2_u_x`, ...), n of them.
    pub(crate) names: &'a [String],
    /// Told of each stage as it ends.
    pub(crate) observer: &'a dyn Observer,
}

/// What the corrected chain gives, with its stage timings.
pub(crate) struct Corrected {
    pub(crate) kin: Kinematics,
    pub(crate) smoothing: Vec<ChannelSmoothing>,
    pub(crate) ik_reports: Vec<FrameReport>,
    pub(crate) position_reports: Vec<FrameReport>,
    pub(crate) rate_reports: Vec<RatesReport>,
    pub(crate) loads: TrialDynamics,
    pub(crate) timings: Vec<(String, f64)>,
}

/// Consistent positions (and the rates to be projected) of one sequence, with their reports.
struct Consistent {
    kin: Kinematics,
    smoothing: Vec<ChannelSmoothing>,
    ik_reports: Vec<FrameReport>,
    position_reports: Vec<FrameReport>,
}

/// The corrected chain for `cx.settings.sequence`: consistent kinematics (eqs. 20–22) and
/// their inverse dynamics. `start` is the smoothed baseline and its report, which the
/// paper's order (`filter_then_project`) projects; the other orders start from the measured
/// coordinates.
pub(crate) fn corrected_chain(
    cx: &TrialContext,
    start: Option<(&Kinematics, &[ChannelSmoothing])>,
) -> Result<Corrected, PipelineError> {
    let (model_used, settings) = (cx.model_used, cx.settings);
    let n = cx.model.n_coords();
    let mut laps = Laps::new(cx.observer);
    let projector = Projector::new(model_used, &settings.projection)?;
    let Consistent {
        kin: mut corrected,
        smoothing,
        ik_reports,
        position_reports,
    } = match settings.sequence {
        Sequence::FilterThenProject => filter_then_project(cx, &projector, start, &mut laps)?,
        Sequence::ProjectThenSmooth => project_then_smooth(cx, &projector, &mut laps)?,
        Sequence::Driven => silva_ambrosio(cx, &projector, &mut laps)?,
        Sequence::JointAngles => joint_angles(cx, &projector, &mut laps)?,
    };
    // Frames without enough markers stay empty.
    crate::stream::empty_flagged(cx.flagged, 0, cx.time.len(), n, &mut corrected);
    let rate_reports = projector.rates(&corrected.q, &mut corrected.qd, &mut corrected.qdd)?;
    laps.lap(Stage::RateProjection);

    let loads = invdyn::InverseDynamics::new(model_used, &settings.invdyn)?.solve(
        &corrected.q,
        &corrected.qd,
        &corrected.qdd,
        cx.loads_per_frame,
    )?;
    laps.lap(Stage::InverseDynamics);
    Ok(Corrected {
        kin: corrected,
        smoothing,
        ik_reports,
        position_reports,
        rate_reports,
        loads,
        timings: laps.timings,
    })
}

/// `filter_then_project`, the paper: the smoothed baseline projected (eq. 20); with the
/// Butterworth smoother the corrected positions differentiated.
fn filter_then_project(
    cx: &TrialContext,
    projector: &Projector<'_>,
    start: Option<(&Kinematics, &[ChannelSmoothing])>,
    laps: &mut Laps,
) -> Result<Consistent, PipelineError> {
    let settings = cx.settings;
    let n = cx.model.n_coords();
    let frames = cx.measured.len() / n;
    let Some((baseline, baseline_info)) = start else {
        return Err(PipelineError::Settings(
            "the filter_then_project order projects the smoothed baseline".into(),
        ));
    };
    let mut k = baseline.clone();
    let reports = projector.positions(&mut k.q)?;
    laps.lap(Stage::PositionProjection);
    // The paper differentiates the corrected positions; the spline gives its own
    // rates and accelerations, which are projected as they are.
    if let Smoother::Butterworth { derivative, .. } = &settings.smoother {
        let cols = columns(&k.q, n);
        (k.qd, k.qdd) = derivatives(&slices(&cols), frames, cx.dt, *derivative, cx.names)?;
    }
    laps.lap(Stage::Differentiation);
    Ok(Consistent {
        kin: k,
        smoothing: baseline_info.to_vec(),
        ik_reports: Vec::new(),
        position_reports: reports,
    })
}

/// `project_then_smooth`: inverse kinematics, the consistent coordinates smoothed, then
/// projected again (eq. 20).
fn project_then_smooth(
    cx: &TrialContext,
    projector: &Projector<'_>,
    laps: &mut Laps,
) -> Result<Consistent, PipelineError> {
    let (q, ik_reports) = inverse_kinematics(cx.model_used, cx.settings, cx.measured)?;
    laps.lap(Stage::InverseKinematics);
    smooth_consistent(cx, projector, &q, ik_reports, laps)
}

/// The consistent frames `q` (the inverse kinematics, with its reports) smoothed, then
/// projected again (eq. 20).
fn smooth_consistent(
    cx: &TrialContext,
    projector: &Projector<'_>,
    q: &[f64],
    ik_reports: Vec<FrameReport>,
    laps: &mut Laps,
) -> Result<Consistent, PipelineError> {
    let settings = cx.settings;
    let n = cx.model.n_coords();
    let smoother = settings.smoother.per_coordinate();
    let (mut k, info) = smooth_all(q, n, cx.dt, cx.rate_hz, &smoother, cx.names)?;
    laps.lap(Stage::SmoothingConsistent);
    let reports = projector.positions(&mut k.q)?;
    laps.lap(Stage::PositionProjection);
    Ok(Consistent {
        kin: k,
        smoothing: info,
        ik_reports,
        position_reports: reports,
    })
}

/// `driven`, Silva and Ambrósio: inverse kinematics, then the `driven` crate's analysis
/// through the smoothed joint angles (eq. 14 of the paper), then projected (eq. 20).
fn silva_ambrosio(
    cx: &TrialContext,
    projector: &Projector<'_>,
    laps: &mut Laps,
) -> Result<Consistent, PipelineError> {
    let settings = cx.settings;
    let (q, ik_reports) = inverse_kinematics(cx.model_used, settings, cx.measured)?;
    laps.lap(Stage::InverseKinematics);
    let Smoother::Spline(spline) = &settings.smoother else {
        return Err(PipelineError::Settings(
            "the driven sequence smooths the joint angles with the spline smoother".into(),
        ));
    };
    let dk = driven::silva_ambrosio(cx.model_used, &q, cx.dt, spline)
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
    let reports = projector.positions(&mut k.q)?;
    laps.lap(Stage::DrivenKinematics);
    Ok(Consistent {
        kin: k,
        smoothing: info,
        ik_reports,
        position_reports: reports,
    })
}

/// `joint_angles`, the default: inverse kinematics, every joint coordinate of the chain
/// smoothed (revolute angles, rotation vectors about the trial's chart centres, free
/// translations; METHOD §7), the model driven through them (consistent by construction,
/// eqs. 33–45), the ends blended with the spline of the natural coordinates, then projected
/// (eq. 20). A trial the chain cannot take (a rotation beyond its chart, a degenerate
/// body) is an error that names the joint or body and the frame.
fn joint_angles(
    cx: &TrialContext,
    projector: &Projector<'_>,
    laps: &mut Laps,
) -> Result<Consistent, PipelineError> {
    let n = cx.model.n_coords();
    let mut prep = prepare_joint_angles(cx, laps)?;
    let (sm, info) = smooth_all(
        &prep.coords,
        prep.nx,
        cx.dt,
        cx.rate_hz,
        &cx.settings.smoother,
        prep.chain.coordinate_names(),
    )?;
    laps.lap(Stage::SmoothingAngles);
    // (the IK positions' memory becomes the corrected positions; qd and qdd are zeroed,
    // not filled: every entry is written below, the frames in parallel, so the new pages
    // are first touched in parallel)
    let q = std::mem::take(&mut prep.ik_q);
    let frames = q.len() / n.max(1);
    let mut k = Kinematics {
        q,
        qd: vec![0.0; frames * n],
        qdd: vec![0.0; frames * n],
    };
    drive_rows(cx, &prep, &sm, 0, &mut k);
    let reports = projector.positions(&mut k.q)?;
    laps.lap(Stage::DrivenKinematics);
    Ok(Consistent {
        kin: k,
        smoothing: info,
        ik_reports: prep.ik_reports,
        position_reports: reports,
    })
}

/// What the `joint_angles` sequence computes on the whole trial before it smooths the joint
/// coordinates and drives the model: the inverse kinematics (positions and reports), the
/// chain with its charts centred, the trial's joint coordinates (frames × `nx`) and the
/// smoothed end segments of the end blend.
pub(crate) struct AnglesPrep {
    /// The inverse-kinematics positions, frames × n.
    pub(crate) ik_q: Vec<f64>,
    /// Their reports, one per frame.
    pub(crate) ik_reports: Vec<FrameReport>,
    /// The chain, its charts centred on the trial.
    pub(crate) chain: JointChain,
    /// The joint coordinates, frames × `nx`.
    pub(crate) coords: Vec<f64>,
    /// Joint coordinates per frame.
    pub(crate) nx: usize,
    ends: EndSegments,
}

/// The whole-trial part of `joint_angles` ([`AnglesPrep`]).
pub(crate) fn prepare_joint_angles(
    cx: &TrialContext,
    laps: &mut Laps,
) -> Result<AnglesPrep, PipelineError> {
    let (q, ik_reports) = inverse_kinematics(cx.model_used, cx.settings, cx.measured)?;
    laps.lap(Stage::InverseKinematics);
    let Some(chain) = cx.chain else {
        return Err(PipelineError::Settings(
            "the joint_angles sequence needs the model's joint chain".into(),
        ));
    };
    let (chain, coords) = trial_coordinates(chain, &q).map_err(|e| PipelineError::Sequence {
        sequence: "joint_angles",
        what: "this trial",
        why: e.to_string(),
    })?;
    let nx = chain.n_joint_coords();
    // the natural-coordinate spline of the IK result on the end segments only
    let ends = end_segments(cx, &q)?;
    Ok(AnglesPrep {
        ik_q: q,
        ik_reports,
        chain,
        coords,
        nx,
        ends,
    })
}

/// The chain driven through the smoothed joint coordinates `sm` (rows = the rows of `k`,
/// the trial's frames from `start`), positions, rates and accelerations written into `k`
/// (frames × n), blended with the end segments where they fall in the blend.
pub(crate) fn drive_rows(
    cx: &TrialContext,
    prep: &AnglesPrep,
    sm: &Kinematics,
    start: usize,
    k: &mut Kinematics,
) {
    let n = cx.model.n_coords();
    drive_chain(&prep.chain, sm, prep.nx, n, k);
    if let Some((span, seg, ends)) = &prep.ends {
        blend_ends(cx, *span, *seg, ends, start, k);
    }
}

/// The chain with its rotation charts centred on the consistent frames `q` (eq. 44; the
/// chain as it is without spherical or free joints) and the trial's joint coordinates,
/// continuous along it (eq. 43), frames × coordinates.
fn trial_coordinates(
    chain: &JointChain,
    q: &[f64],
) -> Result<(JointChain, Vec<f64>), natcoord::ChainError> {
    // (one pass over the body rotations for both: centred_on, then coordinate_trajectory)
    chain.clone().centred_trajectory(q)
}

/// The trial's finite span [a, b) (from the first to the last frame the inverse kinematics
/// gave: a subject walking into and out of the volume leaves frames before and after it
/// empty), the segment length in frames and the smoothed end segments (one when the segment
/// is the whole span); `None` when the end blend is off.
type EndSegments = Option<(
    (usize, usize),
    usize,
    Vec<(Kinematics, Vec<ChannelSmoothing>)>,
)>;

/// The spline of the natural coordinates `q` (frames × n) on the first and last segments
/// of [`END_SEGMENT_S`] (at least 10 × `end_blend_s`) of the trial's finite span, both in one
/// call (one length: they share the gain tables).
fn end_segments(cx: &TrialContext, q: &[f64]) -> Result<EndSegments, PipelineError> {
    let n = cx.model.n_coords();
    let (a, b) = crate::smoothing::finite_span(q, n);
    let (dt, tb) = (cx.dt, cx.settings.end_blend_s);
    if !(tb > 0.0 && b > a + 1) {
        return Ok(None);
    }
    let seg = (((END_SEGMENT_S.max(10.0 * tb)) / dt).ceil() as usize).min(b - a);
    let part = |start: usize| &q[start * n..(start + seg) * n];
    let parts: Vec<&[f64]> = if seg == b - a {
        vec![part(a)]
    } else {
        vec![part(a), part(b - seg)]
    };
    let smoother = cx.settings.smoother.per_coordinate();
    let kn = smooth_blocks(&parts, n, dt, cx.rate_hz, &smoother, cx.names)?;
    Ok(Some(((a, b), seg, kn)))
}

/// The natural coordinates, rates and accelerations of the chain driven through the
/// smoothed joint coordinates `sm` (frames × nj each), written into `k` (frames × n), the
/// frames in parallel.
fn drive_chain(chain: &JointChain, sm: &Kinematics, nj: usize, n: usize, k: &mut Kinematics) {
    k.q.par_chunks_mut(n)
        .zip(k.qd.par_chunks_mut(n))
        .zip(k.qdd.par_chunks_mut(n))
        .enumerate()
        .for_each_init(
            || chain.scratch(),
            |scratch, (f, ((q, qd), qdd))| {
                let r = f * nj..(f + 1) * nj;
                let out = natcoord::NaturalOut {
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
}

/// Over the first and last `end_blend_s` the driven kinematics `k` (the trial's frames from
/// `first`) averaged with the natural-coordinate spline of the end segments (weight
/// `end_blend_weight` at the trial's ends, falling to 0 as a raised cosine).
fn blend_ends(
    cx: &TrialContext,
    (a, b): (usize, usize),
    seg: usize,
    ends: &[(Kinematics, Vec<ChannelSmoothing>)],
    first: usize,
    k: &mut Kinematics,
) {
    let n = cx.model.n_coords();
    let rows = first..first + k.q.len() / n.max(1);
    let (dt, tb) = (cx.dt, cx.settings.end_blend_s);
    // times from the finite span's start: the distance d to its nearer end
    let t_end = (b - 1 - a) as f64 * dt;
    for (start, (kn, _)) in [a, b - seg].into_iter().zip(ends) {
        for g in 0..seg {
            let f = start + g;
            if !rows.contains(&f) {
                continue;
            }
            let t = (f - a) as f64 * dt;
            let d = t.min(t_end - t);
            if d >= tb {
                continue;
            }
            let w =
                cx.settings.end_blend_weight * 0.5 * (1.0 + (std::f64::consts::PI * d / tb).cos());
            for (a, b) in [
                (&mut k.q, &kn.q),
                (&mut k.qd, &kn.qd),
                (&mut k.qdd, &kn.qdd),
            ] {
                for i in 0..n {
                    let (x, y) = (&mut a[(f - first) * n + i], b[g * n + i]);
                    if y.is_finite() && x.is_finite() {
                        *x = w * y + (1.0 - w) * *x;
                    }
                }
            }
        }
    }
}

/// Inverse kinematics in natural coordinates: every frame of the measured coordinates
/// projected onto the constraint manifold in `settings.ik_metric` (eq. 20), with the
/// position projection's tolerances. Returns the consistent frames and their reports.
fn inverse_kinematics(
    model: &Model,
    settings: &ProcessSettings,
    measured: &[f64],
) -> Result<(Vec<f64>, Vec<FrameReport>), PipelineError> {
    let ik_settings = ProjectionSettings {
        metric: settings.ik_metric.clone(),
        ..settings.projection.clone()
    };
    // copied in parallel (its pages first touched by both threads)
    let mut q = vec![0.0; measured.len()];
    q.par_chunks_mut(1 << 14)
        .zip(measured.par_chunks(1 << 14))
        .for_each(|(d, s)| d.copy_from_slice(s));
    let reports = Projector::new(model, &ik_settings)?.positions(&mut q)?;
    Ok((q, reports))
}
