//! The settings of the method ([`ProcessSettings`]: one source for every default, which
//! `kinecon process` uses as they are) and its choices: the order of operations
//! ([`Sequence`]), the smoother ([`Smoother`]) and the source of the constraint constants
//! ([`ParameterSource`]).

use crate::PipelineError;
use filter::{Cutoff, FilterSettings, SplineSettings};
use invdyn::InvDynSettings;
use projection::{MetricKind, ProjectionSettings};
use serde::{Deserialize, Serialize};

/// Which order of operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sequence {
    /// The paper: smooth, then project.
    FilterThenProject,
    /// Inverse kinematics (marker-metric projection) first, then smooth, then project.
    ProjectThenSmooth,
    /// Inverse kinematics first, then the joint coordinates are smoothed and the model is
    /// driven through them (natcoord's `JointChain`: trees of revolute, universal,
    /// spherical and free joints rooted at ground; consistent by construction), then
    /// projected onto the manifold of the parameters used. Another model, or a trial beyond
    /// a rotation chart, is a [`PipelineError::Sequence`](crate::PipelineError::Sequence).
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
    /// Smoothing spline (Kalman/RTS), smoothing chosen by maximum likelihood; positions,
    /// rates and accelerations come from the spline itself. `shared_lambda` (the default
    /// here) gives the **joint coordinates** of the `joint_angles` and `driven` sequences one
    /// λ, the maximiser of their joint likelihood (docs/ACCURACY.md: better than a λ per
    /// coordinate on the 36 synthetic four-DOF trials and on the human trial); natural
    /// coordinates (the filtered-only baseline, the end blend, `project_then_smooth`,
    /// `filter_then_project`) are always smoothed each with its own λ, where a shared one
    /// measured worse.
    Spline(SplineSettings),
}

impl Smoother {
    /// The smoother for natural coordinates: each coordinate its own λ (the spline's
    /// `shared_lambda` off; the Butterworth filter as it is).
    pub(crate) fn per_coordinate(&self) -> Smoother {
        match self {
            Smoother::Spline(s) => Smoother::Spline(SplineSettings {
                shared_lambda: false,
                ..s.clone()
            }),
            b => b.clone(),
        }
    }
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
    /// Gross-outlier screening of the markers (`pipeline::outliers` docs).
    pub outliers: OutlierSettings,
    /// Frames per block of the streamed stages, at least [`MIN_BLOCK_FRAMES`] (default
    /// [`DEFAULT_BLOCK_FRAMES`]). A `joint_angles` trial with the spline smoother longer than
    /// this is processed in blocks after its whole-trial stages (`stream.rs`): memory then
    /// grows with the trial only by its markers, measured and joint coordinates; shorter
    /// trials, and the other sequences, are processed whole.
    pub block_frames: usize,
}

/// Gross outliers among the markers: in a frame, a marker whose distance to every marker
/// sharing a body with it is off that pair's median distance over the trial by more than
/// τ = max(`floor_m`, `mad_factor` · 1.4826 · MAD) becomes a gap (reported).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OutlierSettings {
    /// Screen the markers (default true).
    pub enabled: bool,
    /// Smallest threshold τ, m (default [`DEFAULT_OUTLIER_FLOOR_M`]).
    pub floor_m: f64,
    /// τ in robust standard deviations (1.4826 · MAD) of the pair's distance (default
    /// [`DEFAULT_OUTLIER_MAD_FACTOR`]).
    pub mad_factor: f64,
}

impl Default for OutlierSettings {
    fn default() -> Self {
        OutlierSettings {
            enabled: true,
            floor_m: DEFAULT_OUTLIER_FLOOR_M,
            mad_factor: DEFAULT_OUTLIER_MAD_FACTOR,
        }
    }
}

impl OutlierSettings {
    /// Checks the ranges: `floor_m` and `mad_factor` finite and positive.
    pub fn validate(&self) -> Result<(), PipelineError> {
        for (name, v) in [("floor_m", self.floor_m), ("mad_factor", self.mad_factor)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PipelineError::Settings(format!(
                    "outliers.{name} must be a finite number > 0, got {v}"
                )));
            }
        }
        Ok(())
    }
}

/// Default [`OutlierSettings::floor_m`], m: 5 cm, above the soft-tissue motion of a marker
/// against its segment's others in gait (1–3 cm), far below a ghost or swapped marker.
pub const DEFAULT_OUTLIER_FLOOR_M: f64 = 0.05;

/// Default [`OutlierSettings::mad_factor`]: 10 robust standard deviations.
pub const DEFAULT_OUTLIER_MAD_FACTOR: f64 = 10.0;

impl Default for ProcessSettings {
    fn default() -> Self {
        ProcessSettings {
            sequence: Sequence::JointAngles,
            smoother: Smoother::Spline(SplineSettings {
                order: DEFAULT_SPLINE_ORDER,
                smoothing_factor: 1.0,
                shared_lambda: true,
                search_rate_hz: Some(DEFAULT_SEARCH_RATE_HZ),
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
            max_gap_frames: DEFAULT_MAX_GAP_FRAMES,
            invdyn: InvDynSettings::default(),
            end_blend_s: DEFAULT_END_BLEND_S,
            end_blend_weight: DEFAULT_END_BLEND_WEIGHT,
            outliers: OutlierSettings::default(),
            block_frames: DEFAULT_BLOCK_FRAMES,
        }
    }
}

/// Default [`ProcessSettings::block_frames`]: 32,768 frames (5.5 min at 100 Hz), large enough
/// that the overlap each block smooths beside it (a few hundred frames) costs little and the
/// frames of a block keep both cores busy.
pub const DEFAULT_BLOCK_FRAMES: usize = 32_768;

/// Smallest [`ProcessSettings::block_frames`].
pub const MIN_BLOCK_FRAMES: usize = 64;

/// Default [`ProcessSettings::max_gap_frames`], frames.
pub const DEFAULT_MAX_GAP_FRAMES: usize = 10;

/// Default [`ProcessSettings::end_blend_s`], s: measured over 144 synthetic trials
/// (docs/ACCURACY.md, "The trial ends").
pub const DEFAULT_END_BLEND_S: f64 = 0.1;

/// Default [`ProcessSettings::end_blend_weight`] (docs/ACCURACY.md, "The trial ends").
pub const DEFAULT_END_BLEND_WEIGHT: f64 = 0.5;

/// Length of the end segments smoothed for the end blend ([`ProcessSettings::end_blend_s`]),
/// s (at least 10 × the blend).
pub const END_SEGMENT_S: f64 = 4.0;

/// Default [`filter::SplineSettings::search_rate_hz`], Hz: the spline's likelihood search of a
/// trial sampled faster than 100 Hz runs on every k-th frame (k = ⌈rate / 100⌉) and λ is
/// carried back at the same half-power frequency — marker error correlated over tens of ms
/// is otherwise taken for motion (docs/ACCURACY.md, "Correlated marker noise at high rates":
/// at 250 Hz the defaults' torque error 0.70 → 0.11 N·m). Trials at 100 Hz or less are
/// searched as they are.
pub const DEFAULT_SEARCH_RATE_HZ: f64 = 100.0;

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
        if self.block_frames < MIN_BLOCK_FRAMES {
            return Err(e(format!(
                "block_frames must be at least {MIN_BLOCK_FRAMES}, got {}",
                self.block_frames
            )));
        }
        self.outliers.validate()?;
        self.ik_metric.validate()?;
        self.projection.validate()?;
        self.invdyn.validate()?;
        Ok(())
    }

    /// Whether a trial of `frames` frames is processed in blocks ([`crate::process_streamed`]):
    /// the `joint_angles` sequence with the spline smoother, longer than `block_frames`.
    pub fn streams(&self, frames: usize) -> bool {
        self.streaming_block().is_some_and(|b| frames > b)
    }

    /// The block size when this sequence and smoother can run in blocks (`joint_angles`
    /// with the spline smoother), `None` otherwise.
    pub fn streaming_block(&self) -> Option<usize> {
        (self.sequence == Sequence::JointAngles && matches!(self.smoother, Smoother::Spline(_)))
            .then_some(self.block_frames)
    }

    /// The minimum number of frames the smoother needs at `rate_hz`.
    pub fn min_frames(&self, rate_hz: f64) -> usize {
        match &self.smoother {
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
}
