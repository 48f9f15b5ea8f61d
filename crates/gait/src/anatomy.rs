//! Which joints get anatomical angles and moments, with which names and signs.
//!
//! A joint is analysed when both its bodies have an anatomical frame (the model file's
//! `anatomical`, written by `kinecon calibrate` from a template's segment `frame`), or, for a
//! joint to the ground, when its child has one (the ground's frame is then the progression
//! frame, [`progression_frame`]). Its kind comes from its name as OpenSim users write it
//! (`hip*`, `knee*`, `ankle*`; anything else is generic), its side from the suffix `_r` / `_l`
//! of the joint's or the child's name (none: a central joint, never mirrored).
//!
//! **Angles** (degrees; eq. J1's α, β, γ times the signs s = (s₁, s₂, s₃)):
//!
//! | joint | flexion | adduction | rotation |
//! |---|---|---|---|
//! | hip | α (flexion +) | β (adduction +) | γ (internal +) |
//! | knee | −α (flexion +) | β (adduction/varus +) | γ (internal +) |
//! | ankle | α (dorsiflexion +) | β (inversion +) | γ (internal/adduction +) |
//! | other | α | β | γ |
//!
//! on the right; on the left s₂ and s₃ change sign, so that both sides read alike. A joint
//! to the ground (the pelvis) gives `<body>_tilt` = −α (anterior tilt +), `<body>_obliquity`
//! = −β (right side up +) and `<body>_rotation` = γ (turned to the left, the right side
//! forward, +) against the progression frame.
//!
//! **Moments** (net internal moments, the proximal segment on the distal one, N·m and N·m/kg):
//! m_k = −s_k n_k with n_k = M · e_k (eq. J3): each component is positive when it acts
//! against its angle's positive sense — hip and knee **extensor**, ankle **plantarflexor**,
//! hip, knee and ankle **abductor** (evertor at the ankle; equal to the external adduction
//! moment gait labs report as the "knee adduction moment") and **external rotator** moments
//! positive, on both sides. Powers P = M · (ω_D − ω_P) (W, W/kg; positive = generation)
//! need no sign convention.

use nalgebra::{Matrix3, Vector3};
use natcoord::{JointKind, Model};

/// A joint's anatomical kind (its sagittal sign convention).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anatomy {
    /// `hip*`.
    Hip,
    /// `knee*`.
    Knee,
    /// `ankle*`.
    Ankle,
    /// Any other joint between two segments (e.g. `lumbar`).
    Other,
    /// A joint to the ground (the pelvis against the progression frame).
    Ground,
}

/// The side of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointSide {
    /// `_r`.
    Right,
    /// `_l`.
    Left,
    /// Neither.
    Central,
}

/// One analysed joint.
#[derive(Clone, Debug)]
pub struct AnatomicalJoint {
    /// Index in the model's joints.
    pub joint: usize,
    /// The joint's name (column prefix).
    pub name: String,
    /// Proximal body (`None`: the ground).
    pub parent: Option<usize>,
    /// Distal body.
    pub child: usize,
    /// Kind (signs).
    pub anatomy: Anatomy,
    /// Side (mirroring).
    pub side: JointSide,
    /// The joint's degrees of freedom: how many of flexion, adduction, rotation it reports
    /// (revolute 1, universal 2, spherical and free 3).
    pub dof: usize,
}

impl AnatomicalJoint {
    /// The signs s of eq. J1's (α, β, γ) (module table).
    pub fn signs(&self) -> [f64; 3] {
        let mirror = if self.side == JointSide::Left {
            -1.0
        } else {
            1.0
        };
        match self.anatomy {
            Anatomy::Knee => [-1.0, mirror, mirror],
            Anatomy::Ground => [-1.0, -1.0, 1.0],
            _ => [1.0, mirror, mirror],
        }
    }

    /// The angle column names (`dof` of them).
    pub fn angle_names(&self) -> Vec<String> {
        let parts: [&str; 3] = match self.anatomy {
            Anatomy::Ground => ["tilt", "obliquity", "rotation"],
            _ => ["flexion", "adduction", "rotation"],
        };
        parts[..self.dof]
            .iter()
            .map(|p| format!("{}_{p}", self.name))
            .collect()
    }
}

/// The joints of `model` that can be analysed (module documentation), in model order.
pub fn anatomical_joints(model: &Model) -> Vec<AnatomicalJoint> {
    let has = |b: usize| model.bodies()[b].anatomical.is_some();
    model
        .joints()
        .iter()
        .enumerate()
        .filter(|(_, j)| has(j.child) && j.parent.is_none_or(has))
        .map(|(k, j)| {
            let child = &model.bodies()[j.child].name;
            let lower = j.name.to_ascii_lowercase();
            let anatomy = if j.parent.is_none() {
                Anatomy::Ground
            } else if lower.starts_with("hip") {
                Anatomy::Hip
            } else if lower.starts_with("knee") {
                Anatomy::Knee
            } else if lower.starts_with("ankle") {
                Anatomy::Ankle
            } else {
                Anatomy::Other
            };
            let side = match crate::Side::of_name(&j.name).or(crate::Side::of_name(child)) {
                Some(crate::Side::Right) => JointSide::Right,
                Some(crate::Side::Left) => JointSide::Left,
                None => JointSide::Central,
            };
            let dof = match j.kind {
                JointKind::Revolute => 1,
                JointKind::Universal => 2,
                _ => 3,
            };
            AnatomicalJoint {
                joint: k,
                name: if anatomy == Anatomy::Ground {
                    child.clone()
                } else {
                    j.name.clone()
                },
                parent: j.parent,
                child: j.child,
                anatomy,
                side,
                dof,
            }
        })
        .collect()
}

/// The progression frame [x̂ ŷ ẑ] that stands for the ground: ŷ opposite to gravity, x̂ the
/// mean over the frames of `forward` (e.g. the pelvis's anatomical x̂) made horizontal,
/// ẑ = x̂ × ŷ. `None` when gravity is zero or the mean forward direction is vertical.
pub fn progression_frame(gravity: [f64; 3], forward: &[Vector3<f64>]) -> Option<Matrix3<f64>> {
    let y = (-Vector3::from(gravity)).try_normalize(1e-12)?;
    let mean: Vector3<f64> = forward
        .iter()
        .filter(|f| f.iter().all(|v| v.is_finite()))
        .sum();
    let x = (mean - y * y.dot(&mean)).try_normalize(1e-9 * (1.0 + mean.norm()))?;
    Some(Matrix3::from_columns(&[x, y, x.cross(&y)]))
}
