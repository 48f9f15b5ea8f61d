//! # pipeline — the kinecon method as a library
//!
//! Motion-capture markers made kinematically consistent with a rigid-body model in natural
//! coordinates, then inverse dynamics: what `kinecon process` does, callable without the
//! command line (no CLI, plotting or progress crate here; the library prints nothing). Its
//! defaults ([`ProcessSettings::default`]) are the CLI's: one source. Equation numbers refer
//! to `docs/METHOD.md`.
//!
//! ## The flow of the default method (`Sequence::JointAngles`)
//!
//! 1. **Markers onto the model** ([`load_trial`], [`TrialInput::from_markers`],
//!    [`ExternalForcesExt::from_table`]): the model's markers by name, in metres, time
//!    rebuilt from the frame number and the rate; external forces by the model's force names.
//! 2. **Screening and gaps**: a trial whose marker distances are off the model's by a unit
//!    is refused; gross outliers (a marker far from every other marker of its body) become
//!    gaps, reported (`outliers.rs`); runs of at most `max_gap_frames` missing samples filled by a cubic spline;
//!    longer gaps leave their frames empty and flagged.
//! 3. **Measured coordinates** per body from its markers, by least squares (eq. 19):
//!    q_b = argmin Σ_k |m_k − n(c_k) ⊗ q_b|².
//! 4. **Parameters**: the constants of the constraint equations from the model file, or
//!    averaged over the trial (eq. 9, `ParameterSource::Estimated`).
//! 5. **Inverse kinematics**: every frame projected onto the constraint manifold C(q) = 0 in
//!    the marker metric W (eq. 20), Δq = −W⁻¹C_qᵀ(C_q W⁻¹C_qᵀ)⁻¹ C(q), iterated.
//! 6. **Joint angles** of the consistent frames smoothed by the maximum-likelihood smoothing
//!    spline of order m = 5 ([`DEFAULT_SPLINE_ORDER`]); the model driven through them
//!    (positions, rates and accelerations consistent by construction); over the first and
//!    last 0.1 s averaged with the spline of the natural coordinates (raised cosine, weight
//!    0.5 at the ends); positions projected again (eq. 20).
//! 7. **Rates projected** (eqs. 21–22): q̇* = q̇ − W⁻¹C_qᵀ(C_qW⁻¹C_qᵀ)⁻¹ C_q q̇ and
//!    q̈* = q̈ − W⁻¹C_qᵀ(C_qW⁻¹C_qᵀ)⁻¹ (C_q q̈ − Q_d(q, q̇*)).
//! 8. **Inverse dynamics** with one driver per joint rotation (eq. 24):
//!    [C_q; G]ᵀ [λ; μ] = Q_e − M q̈, every multiplier a joint reaction (eq. 25) or torque
//!    (eq. 26).
//!
//! Beside it, on the same data, the **filtered-only baseline**: the measured coordinates
//! smoothed and their inverse dynamics, no projection. The other orders of operations
//! ([`Sequence`]): `filter_then_project` (the paper: smooth, project, differentiate,
//! [`ProcessSettings::paper`]), `project_then_smooth` and `driven` (Silva–Ambrósio).
//!
//! ## Example
//!
//! A trial standing still in the model's reference pose, through the default method:
//!
//! ```
//! use pipeline::{process, ProcessSettings, TrialInput};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/four_dof/model.json");
//! let model = natcoord::Model::from_file(std::path::Path::new(path))?;
//! let mut pose = vec![[0.0; 3]; model.markers().len()];
//! model.marker_positions(&model.reference_q(), &mut pose);
//! let input = TrialInput {
//!     rate_hz: 100.0,
//!     time: (0..50).map(|k| k as f64 / 100.0).collect(),
//!     markers: pose.repeat(50), // frames × model markers, m
//!     forces: Vec::new(),
//! };
//! let outcome = process(&model, &input, &ProcessSettings::default())?;
//! assert!(outcome.all_converged());
//! let torque = outcome.loads.frame(25).map(|f| f.joints[0].torque[0]);
//! assert!(torque.is_some_and(f64::is_finite));
//! # Ok(())
//! # }
//! ```
//!
//! From files, [`load_trial`] reads a TRC or C3D and a MOT of external forces into a
//! [`TrialInput`]; `crates/pipeline/tests/downstream.rs` runs the shared benchmark so.

mod budget;
mod error;
mod input;
mod loads;
mod outcome;
mod outliers;
mod process;
mod progress;
mod sequences;
mod settings;
mod smoothing;
mod stream;

pub use budget::{
    available_bytes, check_bytes, check_frames, check_frames_with, check_marker_file,
    declared_frames, process_bytes, BudgetError, BYTES_PER_COORDINATE, BYTES_PER_FRAME_BASE,
    BYTES_PER_MARKER, MAX_FRAMES, MEMORY_LIMIT_VAR, SAFETY_FACTOR, STREAMED_BYTES_PER_COORDINATE,
    STREAMED_BYTES_PER_FRAME_BASE, STREAMED_BYTES_PER_MARKER,
};
pub use error::{InputError, PipelineError};
pub use input::{
    forces_coverage_warning, load_trial, load_trial_with, markers_of, read_forces, read_markers,
    read_markers_with, ExternalForcesExt, LoadedTrial, MarkerFile, MarkerFormat, MarkerTrialExt,
};
pub use loads::{
    default_candidates, table_groups, AssignedBy, Contact, ForceRecord, LoadOptions, TWO_FEET_SHARE,
};
pub use outcome::{
    ChannelSmoothing, Kinematics, MarkerGaps, Outcome, ParameterReport, Streamed, TrialInput,
};
pub use outliers::{MarkerOutliers, TEMPORAL_RATIO, UNIT_CHECK_MIN_DISTANCE_M, UNIT_RATIO_LIMIT};
pub use process::{process, process_streamed, process_with, Collector};
pub use progress::{Observer, Stage};
pub use settings::{
    OutlierSettings, ParameterSource, ProcessSettings, Sequence, Smoother, DEFAULT_BLOCK_FRAMES,
    DEFAULT_END_BLEND_S, DEFAULT_END_BLEND_WEIGHT, DEFAULT_MAX_GAP_FRAMES, DEFAULT_OUTLIER_FLOOR_M,
    DEFAULT_OUTLIER_MAD_FACTOR, DEFAULT_SPLINE_ORDER, END_SEGMENT_S, MIN_BLOCK_FRAMES,
};
pub use stream::{Block, BlockSink, OVERLAP_DECAYS};
