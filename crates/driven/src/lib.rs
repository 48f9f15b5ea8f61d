//! # driven — kinematically driven systems, the Silva–Ambrósio method and forward dynamics
//!
//! The neighbours of kinecon's projection method, each useful on its own and each a check on
//! the others. "Paper eq." numbers refer to the paper kinecon implements; "METHOD eq."
//! numbers to `docs/METHOD.md`. Details and measured figures: `docs/DRIVEN.md`.
//!
//! ## Rheonomic constraints: angle drivers
//!
//! For each revolute joint k with axis w (`natcoord::Joint::axis`), a parent vector p and a
//! child vector c chosen among {r_j − r_i, u, v} (ground: e_x, e_y, e_z) as the most nearly
//! perpendicular to the axis in the reference configuration,
//!
//! ```text
//! θ_k(q) = atan2(ŵ·(p × c), p⊥·c⊥) − θ₀,   p⊥ = p − (ŵ·p)ŵ,  c⊥ = c − (ŵ·c)ŵ,
//! ```
//!
//! θ₀ its value in the reference configuration (θ = 0 there), positive by the right-hand rule
//! about the axis as written in the model file (the sense of SPEC's q_k). A driven system
//! adds Φ_k(q, t) = θ_k(q) − f_k(t) = 0 to the kinematic constraints C(q) = 0
//! (METHOD eqs. 6–8), so that with Φ = [C; θ − f] (paper eqs. 6–8 with time):
//!
//! ```text
//! Φ(q, t) = 0                                                   positions
//! Φ_q q̇ = −Φ_t = [0; ḟ]                                         velocities
//! Φ_q q̈ = −(Φ_q q̇)_q q̇ − 2Φ_qt q̇ − Φ_tt = [Q_d; f̈ − q̇ᵀ∇²θ q̇]      accelerations
//! ```
//!
//! with Q_d = −(dC_q/dt) q̇ = −2ȧ·ḃ of the scalar-product constraints (METHOD eq. 5). The
//! gradient θ_q and the quadratic term q̇ᵀ∇²θ q̇ are exact: θ is atan2 of two rational
//! functions of the nine components of (w, p, c), which are linear in q, and both are
//! obtained by second-order forward-mode differentiation ([`AngleDriver`]).
//!
//! ## Kinematic analysis (paper eq. 14)
//!
//! With one driver per degree of freedom the Jacobian Φ_q = [C_q; θ_q] is **square**
//! (48 × 48 for the benchmark) and the position problem is solved by Newton,
//!
//! ```text
//! Φ_q(q_i) Δq = −Φ(q_i, t),   q_{i+1} = q_i + Δq,   until max|Φ| < ε,
//! ```
//!
//! the driver residuals wrapped into (−π, π]; velocities and accelerations are the two
//! linear problems above, sharing the factorisation at the solution
//! ([`DrivenSystem::solve_frame`]).
//!
//! ## Silva and Ambrósio (2002)
//!
//! [`silva_ambrosio`]: joint angles θ(q_k) from the measured (projected) coordinates of every
//! frame, unwrapped; smoothed by the quintic smoothing spline of the `filter` crate (which
//! also gives θ̇ and θ̈); then the driven analysis frame by frame, warm-started from the
//! previous frame. Positions, velocities and accelerations satisfy C = 0, C_q q̇ = 0 and
//! C_q q̈ = Q_d by construction, ready for the same inverse dynamics (`invdyn`).
//!
//! ## Forward dynamics
//!
//! [`simulate_with`] integrates the equations of motion (METHOD eq. 23) with the driving
//! torques as generalised forces, Q_drive = Σ_k τ_k G_kᵀ (the driver rows of METHOD eq. 17:
//! τ on the child about the axis, −τ on the parent), in the index-1 form
//!
//! ```text
//! [ M    C_qᵀ ] [ q̈ ]   [ Q_e + Q_drive          ]
//! [ C_q  0    ] [ λ  ] = [ Q_d − 2αĊ − β²C        ]     (Ċ = C_q q̇; α = β = 0 without Baumgarte)
//! ```
//!
//! by the classical Runge–Kutta method (RK4) on (q, q̇). The constraints enter at the
//! acceleration level only, so C and C_q q̇ drift; [`Stabilization`] chooses the cure:
//! Baumgarte's C̈ + 2αĊ + β²C = 0, coordinate projection after each step (positions onto
//! C(q) = 0 by the Newton projection of the `projection` crate, METHOD eq. 20, then the
//! velocities, eq. 21, in the mass metric), both, or none.
//!
//! ## Example
//!
//! ```
//! let model = natcoord::Model::from_json_str(
//!     include_str!("../../../examples/four_dof/model.json"), "four_dof")?;
//! let sys = driven::DrivenSystem::new(&model)?;
//! let theta = [0.3, -0.2, 0.5, 0.1];
//! let (q, rep) = sys.solve_position(&theta, &model.reference_q());
//! assert!(rep.is_ok());
//! let back = driven::joint_angles(&model, &q);
//! assert!(back.iter().zip(theta).all(|(a, b)| (a - b).abs() < 1e-12));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod angles;
pub mod circle;
pub mod dynamics;
pub mod error;
pub mod kinematic;
mod linalg;
pub mod silva;

/// Most bodies `kinecon simulate` accepts: the forward dynamics assembles and factors dense
/// matrices of the coordinates (12 a body), so a step costs O(n³) — about a second at 100
/// bodies, 1,000 times that at 1,000 (docs/PERFORMANCE.md, "Large models").
pub const MAX_SIMULATED_BODIES: usize = 100;

pub use angles::{angle_drivers, joint_angles, AngleDriver};
pub use dynamics::{
    constraint_drift, simulate_observed, simulate_with, step_count, AngleErrors, DriftReport,
    Simulation, SimulationSettings, Stabilization, TorqueInterpolation, TorqueSeries,
    DEFAULT_BAUMGARTE_ALPHA, DEFAULT_BAUMGARTE_BETA, MAX_STEPS,
};
pub use error::DrivenError;
pub use kinematic::{
    DrivenSettings, DrivenSystem, FrameSolution, PositionReport, SolveStatus,
    DEFAULT_MAX_ITERATIONS, DEFAULT_PIVOT_TOLERANCE, DEFAULT_TOLERANCE,
};
pub use natcoord::chain::wrap_angle;
pub use silva::{silva_ambrosio, silva_ambrosio_with, AngleSmoothing, DrivenKinematics};
