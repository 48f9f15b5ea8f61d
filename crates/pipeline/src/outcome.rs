//! What the method takes ([`TrialInput`]) and what it gives ([`Outcome`] and its parts).

use crate::settings::{ParameterSource, ProcessSettings};
use invdyn::{ExternalForceSeries, TrialDynamics};
use natcoord::Model;
use projection::{FrameReport, FrameStatus, RatesReport};
use serde::Serialize;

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
    /// Marker samples removed as gross outliers (then treated as gaps), per marker.
    pub outliers: Vec<crate::MarkerOutliers>,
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

/// What [`crate::process_streamed`] gives beside its blocks: everything of an [`Outcome`]
/// that is not one value per frame (the kinematics, reports and loads went to the sink).
#[derive(Debug)]
pub struct Streamed {
    /// The settings used.
    pub settings: ProcessSettings,
    /// Frame times.
    pub time: Vec<f64>,
    /// The raw measured coordinates (eq. 19), frames × n.
    pub measured: Vec<f64>,
    /// The model with the constants used.
    pub model: Model,
    /// Parameters used.
    pub parameters: ParameterReport,
    /// Marker gaps.
    pub gaps: Vec<MarkerGaps>,
    /// Marker samples removed as gross outliers (then treated as gaps), per marker.
    pub outliers: Vec<crate::MarkerOutliers>,
    /// Frames without enough markers for every body (left empty).
    pub flagged_frames: Vec<usize>,
    /// Smoothing per coordinate of the corrected chain.
    pub smoothing: Vec<ChannelSmoothing>,
    /// Seconds per stage.
    pub timings: Vec<(String, f64)>,
    /// Markers placed from this trial (name, local coordinates, frames used).
    pub estimated_markers: Vec<(String, [f64; 3], usize)>,
    /// Blocks handed to the sink (1: the trial was processed whole).
    pub blocks: usize,
}

impl Outcome {
    /// True when every frame of the corrected kinematics is on the manifold.
    pub fn all_converged(&self) -> bool {
        self.position_reports
            .iter()
            .all(|r| r.status == FrameStatus::Converged)
    }
}
