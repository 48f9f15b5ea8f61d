//! The method in blocks of frames ([`crate::process_streamed`]): what a trial keeps whole is its
//! markers, its measured coordinates (eq. 19), the inverse kinematics' reports and the
//! joint coordinates; their smoothing, the filtered-only and corrected kinematics, their projections
//! (eqs. 20–22) and inverse dynamics (eq. 24) are computed one block of
//! [`crate::ProcessSettings::block_frames`] frames at a time and handed to a [`BlockSink`] (which
//! writes them), so memory grows with the trial only by those whole-trial arrays — not by its
//! outputs.
//!
//! **Which trials stream.** The default order (`joint_angles`) with the spline smoother on a
//! trial longer than one block. Shorter trials, the Butterworth smoother and the other
//! orders are processed whole (as [`crate::process`] always did) and handed over as one
//! block: the same sink serves both.
//!
//! **Smoothing in blocks.** With λ fixed, the smoothing spline of order m is a linear,
//! time-invariant smoother whose weights decay as exp(−α |t − t′|) with
//! α = ω_c sin(π / 2m), ω_c = (λ / Δt)^{1/(2m)} — the slowest-decaying pole of its gain
//! 1 / (1 + (ω/ω_c)^{2m}) (docs/FILTER.md). So λ of every measured coordinate is found by
//! the likelihood search on the whole trial (as the whole-trial smoothing finds it; the joint
//! coordinates' one shared λ likewise), and each
//! block is then smoothed over itself and [`OVERLAP_DECAYS`] / α seconds of data on each side:
//! the data left out weigh less than e^{−36} ≈ 2·10⁻¹⁶ of the data used, below round-off
//! (`tests/streaming.rs` checks blocks against the whole trial). The search needs no memory
//! per sample beyond the coordinate's copy (`filter::spline_log_lambdas`), a block's
//! smoothing (block + 2 × overlap) × the filter's moments: neither grows with the trial.

use crate::outcome::{ChannelSmoothing, Kinematics};
use crate::progress::{Laps, Stage};
use crate::sequences::{drive_rows, prepare_joint_angles, TrialContext};
use crate::settings::Smoother;
use crate::smoothing::interleave;
use crate::PipelineError;
use invdyn::{ExternalForceSeries, InverseDynamics, TrialDynamics};
use projection::{FrameReport, Projector, RatesReport};
use rayon::prelude::*;
use std::time::Instant;

/// The overlap smoothed beside a block, in decay lengths 1/α of the spline's weights
/// (e^{−36} ≈ 2·10⁻¹⁶).
pub const OVERLAP_DECAYS: f64 = 36.0;

/// Consecutive frames of a trial's results, handed to a [`BlockSink`] in order: frames
/// `start..start + len()`. Kinematics are frames × n (the model's coordinates), the reports
/// and loads one per frame.
#[derive(Debug)]
pub struct Block<'a> {
    /// The trial's index of the block's first frame.
    pub start: usize,
    /// The model with the constants used (its markers placed).
    pub model: &'a natcoord::Model,
    /// Frame times, s.
    pub time: &'a [f64],
    /// The corrected kinematics (eqs. 20–22).
    pub corrected: Kinematics,
    /// The filtered-only kinematics (the same smoothing, no projection).
    pub baseline: Kinematics,
    /// The inverse-kinematics projection of each frame (empty for the orders without it).
    pub ik_reports: &'a [FrameReport],
    /// The final position projection of each frame.
    pub position_reports: Vec<FrameReport>,
    /// The rate projections of each frame.
    pub rate_reports: Vec<RatesReport>,
    /// Inverse dynamics on the corrected kinematics.
    pub loads: TrialDynamics,
    /// Inverse dynamics on the filtered-only kinematics.
    pub baseline_loads: TrialDynamics,
}

impl Block<'_> {
    /// Frames in the block.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// No frames.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}

/// Takes the blocks of [`crate::process_streamed`], in order of their frames. An error stops the
/// processing (reported as [`PipelineError::Sink`] with the block's frames).
pub trait BlockSink {
    /// The next block.
    fn block(&mut self, block: Block<'_>) -> Result<(), String>;
}

/// Seconds per stage summed over the blocks, told to the observer once each at the end.
struct StageSums(Vec<(Stage, f64)>);

impl StageSums {
    fn add(&mut self, stage: Stage, since: &mut Instant) {
        let s = since.elapsed().as_secs_f64();
        *since = Instant::now();
        match self.0.iter_mut().find(|(st, _)| *st == stage) {
            Some((_, t)) => *t += s,
            None => self.0.push((stage, s)),
        }
    }
}

/// The joint coordinates' smoothing report and the stage timings (name, seconds).
pub(crate) type Tail = (Vec<ChannelSmoothing>, Vec<(String, f64)>);

/// The filtered-only and corrected branches of a `joint_angles` trial in blocks (see the
/// module's docs), each block handed to `sink`. Returns the joint coordinates' smoothing
/// report and the stage timings.
pub(crate) fn stream_tail(
    cx: &TrialContext,
    sink: &mut dyn BlockSink,
) -> Result<Tail, PipelineError> {
    let settings = cx.settings;
    // the measured coordinates each with its own λ, the joint coordinates as set
    let (Smoother::Spline(spline), Smoother::Spline(angle_spline)) =
        (settings.smoother.per_coordinate(), &settings.smoother)
    else {
        return Err(PipelineError::Settings(
            "blocks are smoothed with the spline smoother".into(),
        ));
    };
    let n = cx.model.n_coords();
    let frames = cx.time.len();
    let mut laps = Laps::new(cx.observer);
    let base = BlockSpline::fit(cx.measured, n, cx.dt, &spline, cx.names)?;
    laps.lap(Stage::SmoothingMeasured);
    let mut prep = prepare_joint_angles(cx, &mut laps)?;
    prep.ik_q = Vec::new(); // the IK positions were needed for the chain and the ends only
    let names = prep.chain.coordinate_names().to_vec();
    let angles = BlockSpline::fit(&prep.coords, prep.nx, cx.dt, angle_spline, &names)?;
    laps.lap(Stage::SmoothingAngles);
    let projector = Projector::new(cx.model_used, &settings.projection)?;
    let id = InverseDynamics::new(cx.model_used, &settings.invdyn)?;
    let mut sums = StageSums(Vec::new());
    for start in (0..frames).step_by(settings.block_frames) {
        let end = (start + settings.block_frames).min(frames);
        let mut clock = Instant::now();
        let loads_here = ExternalForceSeries::resample(cx.forces, &cx.time[start..end]);
        let mut baseline = base.block(cx.measured, start, end);
        empty_flagged(cx.flagged, start, end, n, &mut baseline);
        sums.add(Stage::SmoothingMeasured, &mut clock);
        let baseline_loads = id.solve(&baseline.q, &baseline.qd, &baseline.qdd, &loads_here)?;
        sums.add(Stage::InverseDynamicsFilteredOnly, &mut clock);
        let rows = (end - start) * n;
        let mut k = Kinematics {
            q: vec![0.0; rows],
            qd: vec![0.0; rows],
            qdd: vec![0.0; rows],
        };
        let sm = angles.block(&prep.coords, start, end);
        drive_rows(cx, &prep, &sm, start, &mut k);
        let position_reports = projector.positions(&mut k.q)?;
        sums.add(Stage::DrivenKinematics, &mut clock);
        empty_flagged(cx.flagged, start, end, n, &mut k);
        let rate_reports = projector.rates(&k.q, &mut k.qd, &mut k.qdd)?;
        sums.add(Stage::RateProjection, &mut clock);
        let loads = id.solve(&k.q, &k.qd, &k.qdd, &loads_here)?;
        sums.add(Stage::InverseDynamics, &mut clock);
        let block = Block {
            start,
            model: cx.model_used,
            time: &cx.time[start..end],
            corrected: k,
            baseline,
            ik_reports: &prep.ik_reports[start..end],
            position_reports,
            rate_reports,
            loads,
            baseline_loads,
        };
        sink.block(block).map_err(|message| PipelineError::Sink {
            first: start,
            last: end - 1,
            message,
        })?;
    }
    let mut timings = laps.timings;
    for (stage, s) in sums.0 {
        cx.observer.stage_done(stage, s);
        match timings.iter_mut().find(|(name, _)| name == stage.name()) {
            Some((_, t)) => *t += s,
            None => timings.push((stage.name().to_string(), s)),
        }
    }
    Ok((angles.info, timings))
}

/// The flagged frames (sorted trial indices) among `start..end` emptied (NaN) in `k`, whose
/// rows are those frames (the whole trial: `0..frames`).
pub(crate) fn empty_flagged(
    flagged: &[usize],
    start: usize,
    end: usize,
    n: usize,
    k: &mut Kinematics,
) {
    let from = flagged.partition_point(|&f| f < start);
    for &f in flagged[from..].iter().take_while(|&&f| f < end) {
        let r = (f - start) * n..(f - start + 1) * n;
        for a in [&mut k.q, &mut k.qd, &mut k.qdd] {
            a[r.clone()].fill(f64::NAN);
        }
    }
}

/// The smoothing of every measured coordinate, fitted on the whole trial and evaluated block
/// by block (see the module's docs).
struct BlockSpline {
    /// Per coordinate: how it is smoothed in a block.
    channels: Vec<Channel>,
    /// Per coordinate: its λ and noise level, as the whole-trial smoothing reports them.
    info: Vec<ChannelSmoothing>,
    /// The spline's settings (order).
    settings: filter::SplineSettings,
    dt: f64,
}

/// One coordinate of a [`BlockSpline`].
enum Channel {
    /// A constant coordinate over its finite span (no smoothing: the value, zero rates).
    Constant {
        /// The trial's frames of its finite span.
        span: (usize, usize),
        /// Its value.
        value: f64,
    },
    /// Smoothed per block with log₁₀ λ fixed, over `overlap` frames beside the block (within
    /// the coordinate's finite span).
    Blocks {
        log_lambda: f64,
        overlap: usize,
        span: (usize, usize),
    },
}

impl BlockSpline {
    /// λ and noise level of each coordinate of `table` (frames × n) by the likelihood search
    /// over its finite span (`filter::spline_fits`: the search alone, without the
    /// smoothing's memory per sample), `LANES` coordinates at a time (all at once when they
    /// share one λ); a coordinate the spline cannot smooth is the error the whole-trial
    /// smoothing gives.
    fn fit(
        table: &[f64],
        n: usize,
        dt: f64,
        spline: &filter::SplineSettings,
        names: &[String],
    ) -> Result<BlockSpline, PipelineError> {
        let frames = table.len() / n.max(1);
        let m = spline.order;
        let decay = (std::f64::consts::PI / (2 * m) as f64).sin();
        let group_size = if spline.shared_lambda {
            n.max(1)
        } else {
            filter::smooth_lanes::LANES
        };
        let (mut channels, mut info) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for group in (0..n).collect::<Vec<_>>().chunks(group_size) {
            let cols: Vec<((usize, usize), Vec<f64>)> = group
                .par_iter()
                .map(|&c| {
                    let span = crate::smoothing::column_span(table, n, c);
                    let col = (span.0..span.1).map(|f| table[f * n + c]).collect();
                    (span, col)
                })
                .collect();
            let refs: Vec<&[f64]> = cols.iter().map(|(_, c)| &c[..]).collect();
            let fits = filter::spline_fits(&refs, dt, spline);
            for ((&c, (span, col)), fit) in group.iter().zip(&cols).zip(fits) {
                let fit =
                    fit.ok_or_else(|| crate::smoothing::too_short(&names[c], frames, *span))?;
                info.push(ChannelSmoothing {
                    coordinate: names[c].clone(),
                    value: fit.log_lambda,
                    noise_sd: Some(fit.noise_sd),
                });
                let omega = filter::SplineSettings::half_power_hz(m, fit.log_lambda, dt)
                    .map(|f| f * std::f64::consts::TAU);
                channels.push(match omega {
                    Some(w) => Channel::Blocks {
                        log_lambda: fit.log_lambda,
                        overlap: (OVERLAP_DECAYS / (w * decay) / dt).ceil() as usize,
                        span: *span,
                    },
                    // +∞: a constant coordinate
                    None => Channel::Constant {
                        span: *span,
                        value: col
                            .iter()
                            .copied()
                            .find(|v| v.is_finite())
                            .unwrap_or(f64::NAN),
                    },
                });
            }
        }
        Ok(BlockSpline {
            channels,
            info,
            settings: spline.clone(),
            dt,
        })
    }

    /// Frames `start..end` of every coordinate smoothed: (q, q̇, q̈), (end − start) × n each.
    fn block(&self, table: &[f64], start: usize, end: usize) -> Kinematics {
        let n = self.channels.len();
        let rows = end - start;
        let cols: Vec<[Vec<f64>; 3]> = self
            .channels
            .par_iter()
            .enumerate()
            .map(|(c, ch)| self.channel_block(ch, table, n, c, start, end))
            .collect();
        let part = |i: usize| -> Vec<&[f64]> { cols.iter().map(|c| &c[i][..]).collect() };
        Kinematics {
            q: interleave(&part(0), rows),
            qd: interleave(&part(1), rows),
            qdd: interleave(&part(2), rows),
        }
    }

    /// Coordinate `c` at frames `start..end` (NaN outside its finite span or where a window
    /// holds fewer than 5 samples).
    fn channel_block(
        &self,
        ch: &Channel,
        measured: &[f64],
        n: usize,
        c: usize,
        start: usize,
        end: usize,
    ) -> [Vec<f64>; 3] {
        let mut out = [0, 1, 2].map(|_| vec![f64::NAN; end - start]);
        match ch {
            Channel::Constant { span, value } => {
                let a = start.max(span.0);
                let b = end.min(span.1);
                for f in a..b.max(a) {
                    out[0][f - start] = *value;
                    out[1][f - start] = 0.0;
                    out[2][f - start] = 0.0;
                }
            }
            Channel::Blocks {
                log_lambda,
                overlap,
                span,
            } => {
                let w0 = start.saturating_sub(*overlap).max(span.0);
                let w1 = (end + overlap).min(span.1);
                if w0 >= w1 {
                    return out;
                }
                let y: Vec<f64> = (w0..w1).map(|f| measured[f * n + c]).collect();
                let fixed = filter::SplineSettings {
                    log_lambda: Some(*log_lambda),
                    smoothing_factor: 1.0,
                    shared_lambda: false,
                    ..self.settings.clone()
                };
                if let Some(sm) = filter::smooth_spline(&y, self.dt, &fixed) {
                    copy_rows(&[&sm.value, &sm.rate, &sm.accel], w0, start, &mut out);
                }
            }
        }
        out
    }
}

/// Copies the samples of `src` (trial frames from `first`) that fall in the block (trial
/// frames from `start`, `out[i].len()` of them) into it.
fn copy_rows(src: &[&[f64]; 3], first: usize, start: usize, out: &mut [Vec<f64>; 3]) {
    let len = out[0].len();
    let a = start.max(first);
    let b = (start + len).min(first + src[0].len());
    for (o, s) in out.iter_mut().zip(src).filter(|_| a < b) {
        o[a - start..b - start].copy_from_slice(&s[a - first..b - first]);
    }
}
