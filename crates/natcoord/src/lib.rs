//! # natcoord — rigid-body models in natural coordinates
//!
//! Each rigid body b is described by two basic points and two unit vectors,
//! q_b = [r_i, r_j, u, v] ∈ ℝ¹² (in this order, as the columns `Bk_ri_x … Bk_v_z` of the
//! benchmark's `truth_natural.csv`); the model's q stacks the bodies. Equation numbers refer
//! to `docs/METHOD.md`.
//!
//! * A body point with constant local coordinates c is
//!   r = r_i + c₁(r_j − r_i) + c₂u + c₃v = Σ_a n_a(c) q_b\[a\], n = (1 − c₁, c₁, c₂, c₃)  (eq. 2).
//! * Every constraint is a scalar product of two vectors linear in q, C = a(q)·b(q) − c
//!   (eq. 3): the six rigid-body equations per body (eq. 6), coincident points of a
//!   spherical, revolute or universal joint (eq. 7), a revolute axis at constant scalar
//!   products with two vectors of the other body and a universal joint's two axes at their
//!   reference angle, a_p·a_c = c (eq. 8), ground joints (constant vectors), and user scalar
//!   products. Each joint kind lives in its own file of `src/joint/` with its rows, driver
//!   rows, degrees of freedom and labels ([`JointKind::driver_labels`]).
//! * Jacobian C_q = Σ α_k bᵀ|_{s_k} + Σ β_l aᵀ|_{t_l} (eq. 4), block sparse and evaluated
//!   into caller buffers ([`Constraints`], [`Model::jacobian_sparse`]);
//!   Q_d = −(dC_q/dt) q̇ = −2 ȧ·ḃ, so that C_q q̈ = Q_d (eq. 5).
//! * The constant mass matrix M_b = M̄_b ⊗ I₃, M̄_b = ∫ n nᵀ dm (García de Jalón and Bayo),
//!   from mass, centre of mass and inertia tensor in the reference configuration (eq. 10–12).
//! * Generalised forces: gravity n(c̄) ⊗ m g (eq. 13), a point force n(c) ⊗ F with c
//!   re-expressed in the body basis of the current frame (eq. 14), a free moment (eq. 15).
//! * Driver rows: a unit couple about each joint's rotational degrees of freedom — revolute
//!   ŵ, universal â_p and â_c, spherical e_x, e_y, e_z — and the free joint's unit forces, so
//!   the inverse-dynamics Jacobian [C_q; G] is square and τ = −μ (eq. 17).
//! * The marker map (eq. 18), measured coordinates by least squares per body (eq. 19) and
//!   parameter estimation by averaging over frames (eq. 9).
//!
//! [`Model`] is immutable and `Clone + Send + Sync`: it is made only by its constructors
//! ([`Model::from_file`], [`Model::from_json_str`], [`Model::from_model_file`]) and by the
//! derivations that return a new model ([`Model::with_parameters`],
//! [`Model::with_estimated_markers`]); its parts are read through accessors
//! ([`Model::bodies`], [`Model::joints`], [`Model::constraints`], …), so the caches derived
//! from them (mass blocks, the Jacobian pattern, the driver count) cannot go stale. Solvers
//! keep their per-thread buffers apart.
//!
//! ```
//! let m = natcoord::Model::from_json_str(include_str!("../../../examples/four_dof/model.json"), "four_dof")?;
//! assert_eq!((m.n_coords(), m.n_constraints(), m.n_drivers()), (48, 44, 4));
//! # Ok::<(), natcoord::ModelError>(())
//! ```

pub mod body;
mod build;
pub mod chain;
pub mod constraints;
pub mod error;
pub mod expr;
pub mod file;
mod joint;
pub mod markers;
pub mod model;
pub mod params;

pub use body::{Body, Inertia, COORD_NAMES, NB};
pub use build::{MAX_BODIES, MAX_BODY_MASS_KG};
pub use chain::{ChainError, JointChain, NaturalOut};
pub use constraints::{Constraints, JacobianPattern};
pub use error::ModelError;
pub use expr::{ScalarProduct, Vec3Expr};
pub use file::{AnatomicalFile, JointKind, ModelFile};
pub use joint::Joint;
pub use markers::{BodyFit, MarkerMap};
pub use model::{
    read_limited_text, Constraint, ForceApplication, Marker, Model, Origin, MAX_MODEL_FILE_BYTES,
};
pub use params::{estimate_parameters, EstimatedParameters};

/// Column names of natural coordinates in the layout of `truth_natural.csv`:
/// `time`, then per body its 12 coordinates, then `_d`, then `_dd`.
pub fn natural_csv_header(model: &Model) -> Vec<String> {
    let mut h = vec!["time".to_string()];
    for b in model.bodies() {
        for suffix in ["", "_d", "_dd"] {
            for c in COORD_NAMES {
                h.push(format!("{}_{}{}", b.name, c, suffix));
            }
        }
    }
    h
}
