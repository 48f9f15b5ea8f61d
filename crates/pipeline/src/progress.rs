//! Progress of a run: the stages of the method, told to an [`Observer`] as each one ends
//! (the library prints nothing; `kinecon process` shows them on its progress bar), and the
//! stage timings of [`crate::Outcome::timings`], which take their names from the same
//! [`Stage`].

use std::time::Instant;

/// A stage of the method. The two branches (filtered-only and corrected) run side by side,
/// so their stages may be reported interleaved, from two threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Stage {
    /// Short marker gaps filled by a cubic spline.
    Gaps,
    /// The measured natural coordinates from the markers (eq. 19).
    MeasuredCoordinates,
    /// The constants of the constraint equations (model file or eq. 9).
    Parameters,
    /// The filtered-only baseline: the measured coordinates smoothed.
    SmoothingMeasured,
    /// The filtered-only baseline's inverse dynamics (eq. 24).
    InverseDynamicsFilteredOnly,
    /// Inverse kinematics: the measured coordinates projected in the marker metric (eq. 20).
    InverseKinematics,
    /// The consistent natural coordinates smoothed (`project_then_smooth`).
    SmoothingConsistent,
    /// The joint angles smoothed (`joint_angles`).
    SmoothingAngles,
    /// The model driven through the smoothed joint angles (`joint_angles`, `driven`).
    DrivenKinematics,
    /// The position projection (eq. 20).
    PositionProjection,
    /// Differentiation of the corrected positions (the paper's order with Butterworth).
    Differentiation,
    /// The velocity and acceleration projections (eqs. 21–22).
    RateProjection,
    /// Inverse dynamics on the corrected kinematics (eq. 24).
    InverseDynamics,
}

impl Stage {
    /// The stage's name in [`crate::Outcome::timings`] (and in report.json).
    pub fn name(self) -> &'static str {
        match self {
            Stage::Gaps => "gaps",
            Stage::MeasuredCoordinates => "measured_coordinates",
            Stage::Parameters => "parameters",
            Stage::SmoothingMeasured => "smoothing_measured",
            Stage::InverseDynamicsFilteredOnly => "inverse_dynamics_filtered_only",
            Stage::InverseKinematics => "ik_projection",
            Stage::SmoothingConsistent => "smoothing_consistent",
            Stage::SmoothingAngles => "smoothing_angles",
            Stage::DrivenKinematics => "driven_kinematics",
            Stage::PositionProjection => "position_projection",
            Stage::Differentiation => "differentiation",
            Stage::RateProjection => "rate_projection",
            Stage::InverseDynamics => "inverse_dynamics",
        }
    }

    /// A few words for a progress display.
    pub fn description(self) -> &'static str {
        match self {
            Stage::Gaps => "gap filling",
            Stage::MeasuredCoordinates => "measured coordinates",
            Stage::Parameters => "parameters",
            Stage::SmoothingMeasured => "smoothing (filtered-only)",
            Stage::InverseDynamicsFilteredOnly => "inverse dynamics (filtered-only)",
            Stage::InverseKinematics => "inverse kinematics",
            Stage::SmoothingConsistent => "smoothing",
            Stage::SmoothingAngles => "joint-angle smoothing",
            Stage::DrivenKinematics => "driven kinematics",
            Stage::PositionProjection => "position projection",
            Stage::Differentiation => "differentiation",
            Stage::RateProjection => "rate projection",
            Stage::InverseDynamics => "inverse dynamics",
        }
    }
}

/// Told of each stage as it ends, with its duration in seconds. Called from the worker
/// threads (hence `Sync`); any `Fn(Stage, f64) + Sync` closure is one.
pub trait Observer: Sync {
    /// `stage` has just ended after `seconds`.
    fn stage_done(&self, stage: Stage, seconds: f64);
}

impl<F: Fn(Stage, f64) + Sync> Observer for F {
    fn stage_done(&self, stage: Stage, seconds: f64) {
        self(stage, seconds)
    }
}

/// The observer of [`crate::process`]: nothing.
pub(crate) struct Silent;

impl Observer for Silent {
    fn stage_done(&self, _: Stage, _: f64) {}
}

/// A stopwatch of one branch: each lap is a stage's duration since the previous lap (or
/// the last [`Laps::restart`]), recorded and told to the observer.
pub(crate) struct Laps<'a> {
    clock: Instant,
    /// (stage name, seconds) in the order of the laps.
    pub(crate) timings: Vec<(String, f64)>,
    observer: &'a dyn Observer,
}

impl<'a> Laps<'a> {
    /// Starts the clock.
    pub(crate) fn new(observer: &'a dyn Observer) -> Self {
        Laps {
            clock: Instant::now(),
            timings: Vec::new(),
            observer,
        }
    }

    /// Ends `stage` now and starts the clock for the next.
    pub(crate) fn lap(&mut self, stage: Stage) {
        let s = self.clock.elapsed().as_secs_f64();
        self.timings.push((stage.name().to_string(), s));
        self.observer.stage_done(stage, s);
        self.clock = Instant::now();
    }

    /// Starts the clock again (what happened since the last lap is not timed).
    pub(crate) fn restart(&mut self) {
        self.clock = Instant::now();
    }
}
