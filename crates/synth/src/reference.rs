//! Marker trajectories, the applied force and the bundle of reference data of a motion.

use crate::error::SynthError;
use crate::kinematics::{
    check_joint_count, joint_trajectory, natural_from_joints, ChainKinematics, Trajectory,
};
use crate::motion::Motion;
use natcoord::Model;

/// The SPEC four-DOF mechanism (`examples/four_dof/model.json`), built in.
pub const FOUR_DOF_MODEL_JSON: &str = include_str!("../../../examples/four_dof/model.json");

/// The SPEC four-DOF mechanism as a [`Model`].
pub fn four_dof_model() -> Result<Model, SynthError> {
    Ok(Model::from_json_str(FOUR_DOF_MODEL_JSON, "four_dof")?)
}

/// True marker positions per frame (`out[frame][marker]`, metres, model marker order)
/// from a natural-coordinate trajectory, by the model's marker map (eq. 18).
pub fn marker_trajectories(model: &Model, natural: &Trajectory) -> Vec<Vec<[f64; 3]>> {
    natural
        .q
        .iter()
        .map(|q| {
            let mut out = vec![[0.0; 3]; model.markers.len()];
            model.marker_positions(q, &mut out);
            out
        })
        .collect()
}

/// The applied force of a motion at each frame: (force in N, point of application = the
/// true position of the motion's force marker in m), global frame.
#[derive(Clone, Debug, PartialEq)]
pub struct AppliedForce {
    /// Name (MOT column prefix, model force name).
    pub name: String,
    /// Index of the body it acts on in the model, when the model lists the force.
    pub body: Option<usize>,
    /// Force per frame, N.
    pub force: Vec<[f64; 3]>,
    /// Point of application per frame, m.
    pub point: Vec<[f64; 3]>,
}

/// The force of `motion` at the true position of its marker in each frame.
pub fn applied_force(
    model: &Model,
    motion: &Motion,
    time: &[f64],
    markers: &[Vec<[f64; 3]>],
) -> Result<AppliedForce, SynthError> {
    let f = &motion.force;
    let m = model.marker_index(&f.marker).ok_or_else(|| {
        SynthError::InvalidMotion(format!(
            "the model has no marker {:?} for the force",
            f.marker
        ))
    })?;
    if markers.len() != time.len() {
        return Err(SynthError::Dimension(format!(
            "{} frames of markers for {} times",
            markers.len(),
            time.len()
        )));
    }
    let mut point = Vec::with_capacity(time.len());
    for frame in markers {
        match frame.get(m) {
            Some(p) => point.push(*p),
            None => {
                return Err(SynthError::Dimension(format!(
                    "a frame has {} markers, the model {}",
                    frame.len(),
                    model.markers.len()
                )))
            }
        }
    }
    Ok(AppliedForce {
        name: f.name.clone(),
        body: model
            .forces
            .iter()
            .find(|x| x.name == f.name)
            .map(|x| x.body),
        force: time.iter().map(|&t| f.at(t)).collect(),
        point,
    })
}

/// Everything a motion defines exactly: joint and natural trajectories, true markers and
/// the applied force.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Exact joint angles, rates and accelerations.
    pub joints: Trajectory,
    /// Exact natural coordinates, velocities and accelerations.
    pub natural: Trajectory,
    /// Marker names, model order.
    pub marker_names: Vec<String>,
    /// True marker positions, `markers[frame][marker]`, m.
    pub markers: Vec<Vec<[f64; 3]>>,
    /// The applied force.
    pub force: AppliedForce,
}

impl Reference {
    /// Sample times, s.
    pub fn time(&self) -> &[f64] {
        &self.joints.time
    }
}

/// Generates the exact reference data of `motion` on `model`.
pub fn generate(model: &Model, motion: &Motion) -> Result<Reference, SynthError> {
    motion.validate()?;
    let kin = ChainKinematics::new(model)?;
    check_joint_count(&kin, motion)?;
    let joints = joint_trajectory(motion)?;
    let natural = natural_from_joints(&kin, &joints)?;
    let markers = marker_trajectories(model, &natural);
    let force = applied_force(model, motion, &joints.time, &markers)?;
    Ok(Reference {
        joints,
        natural,
        marker_names: model.markers.iter().map(|m| m.name.clone()).collect(),
        markers,
        force,
    })
}
