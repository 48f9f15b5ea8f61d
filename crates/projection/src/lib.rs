//! # projection — making measured natural coordinates satisfy the model exactly
//!
//! Filtered, marker-derived coordinates q_m of a frame violate the model's constraints
//! C(q) = 0 (rigid-body and joint equations, `natcoord`). This crate projects them, frame by
//! frame, onto the constraint manifold at the position, velocity and acceleration level.
//! Equation numbers refer to `docs/METHOD.md` (drafted in `docs/PROJECTION.md`).
//!
//! With a symmetric positive definite metric W (see [`MetricKind`]) and
//! G(q) = C_q W⁻¹ C_qᵀ:
//!
//! * **Positions** (eq. 20), Newton–Raphson from q⁰ = q_m, each step the W-minimal-norm
//!   correction:
//!   q^{k+1} = q^k − W⁻¹C_qᵀ G⁻¹ C(q^k), until max|C| < ε (default 10⁻¹⁰) or
//!   `max_iterations` (default 20). W = I is the paper's Moore–Penrose step
//!   Δq = −C_q⁺ C. After each Newton step up to `chord_steps` (default 2; 0 = the paper's
//!   plain iteration) chord corrections reuse the same factorisation on the new residual.
//! * **Velocities** (eq. 21): q̇* = q̇ − W⁻¹C_qᵀ G⁻¹ C_q q̇, so that C_q q̇* = 0.
//! * **Accelerations** (eq. 22): q̈* = q̈ − W⁻¹C_qᵀ G⁻¹ (C_q q̈ − Q_d(q, q̇*)), so that
//!   C_q q̈* = Q_d, with Q_d = −(dC_q/dt) q̇ (natcoord eq. 5).
//!
//! The rate corrections are exact (one linear solve each, sharing one factorisation of G at
//! the projected q: [`project_rates`]). Each is the W-orthogonal projection of the given rate
//! onto the affine set of admissible rates. A frame whose rates already satisfy both
//! equations to [`RateTolerances::consistent`] (max|C_q q̇| and max|C_q q̈ − Q_d| ≤ 10⁻¹²
//! by default: rounding level) is left as it is, with 0 iterations and nothing factored —
//! as a position already within ε takes no Newton step. The position iteration is the paper's: each
//! step is W-orthogonal to the tangent space at its starting point, so the total correction
//! q* − q_m is W-orthogonal to the tangent space at q* up to terms of second order in
//! |q* − q_m| (the closest point of the manifold is reached only to that order).
//!
//! Every frame gets a [`FrameReport`]: [`FrameStatus`] `converged`, `max_iterations`,
//! `rank_deficient` (a Cholesky pivot d_i of G below `rank_tolerance`·G_ii) or `non_finite`,
//! with the iteration count and max|C| before and after. A bad frame never stops the others
//! and is never reported as converged.
//!
//! The linear algebra is behind the [`Solver`] trait: [`DenseSolver`] (faer: dense product
//! and in-place Cholesky, any [`natcoord::Constraints`]) and [`SparseSolver`] (a
//! [`natcoord::Model`]: block-sparse C_q, body-block W⁻¹, G banded after a row permutation,
//! hand-written envelope Cholesky; the default). The batch functions of a model
//! ([`project_positions`], [`project_rates`]) run the sparse solver's arithmetic on
//! [`LANES`] frames at a time in SIMD lanes ([`lanes`], with C(q) = C(0) + ½(J(q) + J(0))q and
//! Q_d = −(J(q̇) − J(0))q̇ from the constant-Hessian Jacobian plan), in parallel with rayon,
//! one [`LaneWorkspace`] per task, no allocation per frame; results are bit-identical
//! whatever the number of threads, and equal the one-frame solver's to rounding.
//!
//! ```
//! use projection::{Metric, ProjectionSettings, Workspace, FrameStatus};
//! let model = natcoord::Model::from_json_str(
//!     include_str!("../../../examples/four_dof/model.json"), "four_dof")?;
//! let settings = ProjectionSettings::default();
//! let metric = Metric::new(&model, &settings.metric).expect("metric");
//! let mut q = model.reference_q();
//! q[0] += 1e-3; // move B1.r_i off the ground joint
//! let mut ws = Workspace::new(&model);
//! let rep = projection::project_position_frame(&model, &metric, &settings, &mut q, &mut ws);
//! assert_eq!(rep.status, FrameStatus::Converged);
//! assert!(rep.max_violation_after < 1e-10);
//! # Ok::<(), natcoord::ModelError>(())
//! ```

// `!(a > b)` is deliberate: it is true for NaN. Index loops are the clearest form of the
// triangular kernels.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod error;
pub mod lanes;
pub mod metric;
pub mod project;
pub mod settings;
pub mod solver;

pub use error::ProjectionError;
pub use lanes::{
    project_position_lanes, project_position_lanes_baseline, project_rates_lanes,
    project_rates_lanes_baseline, LaneWorkspace, LANES,
};
pub use metric::Metric;
pub use project::{
    project_acceleration_frame, project_acceleration_frame_with, project_accelerations,
    project_position_frame, project_position_frame_with, project_positions,
    project_positions_serial, project_rates, project_rates_frame, project_rates_frame_with,
    project_velocities, project_velocity_frame, project_velocity_frame_with, try_project_positions,
    try_project_rates, FrameReport, FrameStatus, RatesReport, FRAMES_PER_TASK,
};
pub use settings::{
    MetricKind, ProjectionSettings, RateTolerances, DEFAULT_CHORD_STEPS, DEFAULT_ELL,
    DEFAULT_MARKER_REGULARIZATION, DEFAULT_MAX_ITERATIONS, DEFAULT_RANK_TOLERANCE,
    DEFAULT_RATE_TOLERANCE, DEFAULT_TOLERANCE,
};
pub use solver::{DenseSolver, Solver, SparseSolver, SparseSymbolic, Workspace};
