//! Marker trajectories, the applied force and the bundle of reference data of a motion.

use crate::error::SynthError;
use crate::kinematics::{check_joint_count, joint_trajectory, natural_from_joints, Trajectory};
use crate::motion::{Motion, TipForce};
use natcoord::{JointChain, Model};

/// The SPEC four-DOF mechanism (`examples/four_dof/model.json`), built in.
pub const FOUR_DOF_MODEL_JSON: &str = include_str!("../../../examples/four_dof/model.json");

/// The SPEC four-DOF mechanism as a [`Model`].
pub fn four_dof_model() -> Result<Model, SynthError> {
    Ok(Model::from_json_str(FOUR_DOF_MODEL_JSON, "four_dof")?)
}

/// A leg with a floating pelvis (`examples/leg/model.json`: free pelvis, spherical hip,
/// revolute knee), built in.
pub const LEG_MODEL_JSON: &str = include_str!("../../../examples/leg/model.json");

/// The leg model as a [`Model`] (driven by [`CoordinateMotion::leg_walk`](crate::CoordinateMotion::leg_walk)).
pub fn leg_model() -> Result<Model, SynthError> {
    Ok(Model::from_json_str(LEG_MODEL_JSON, "leg")?)
}

/// True marker positions per frame (`out[frame][marker]`, metres, model marker order)
/// from a natural-coordinate trajectory, by the model's marker map (eq. 18).
pub fn marker_trajectories(model: &Model, natural: &Trajectory) -> Vec<Vec<[f64; 3]>> {
    natural
        .q
        .iter()
        .map(|q| {
            let mut out = vec![[0.0; 3]; model.markers().len()];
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
    /// Index of the body it acts on: the model's `forces[]` entry of that name, else the
    /// body of the marker when the marker belongs to one body only; `None` otherwise.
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
    force_at_marker(model, &motion.force, time, markers)
}

/// The force `f` at the true position of its marker in each frame.
fn force_at_marker(
    model: &Model,
    f: &TipForce,
    time: &[f64],
    markers: &[Vec<[f64; 3]>],
) -> Result<AppliedForce, SynthError> {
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
                    model.markers().len()
                )))
            }
        }
    }
    Ok(AppliedForce {
        name: f.name.clone(),
        body: model
            .forces()
            .iter()
            .find(|x| x.name == f.name)
            .map(|x| x.body)
            .or(match model.markers()[m].attachments.as_slice() {
                [(b, _)] => Some(*b),
                _ => None,
            }),
        force: time.iter().map(|&t| f.at(t)).collect(),
        point,
    })
}

/// Everything a motion defines exactly: joint and natural trajectories, true markers and
/// the applied force.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Exact joint coordinates, rates and accelerations (natcoord's `JointChain` order).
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

    /// The applied force as an external-force series on its body, sampled at the
    /// reference's times (no free moment); `None` when it acts on no single body.
    pub fn force_series(&self) -> Option<invdyn::ExternalForceSeries> {
        Some(invdyn::ExternalForceSeries {
            name: self.force.name.clone(),
            body: self.force.body?,
            time: self.time().to_vec(),
            force: self.force.force.clone(),
            point: self.force.point.clone(),
            torque: Vec::new(),
        })
    }
}

/// Generates the exact reference data of `motion` on `model` (a tree of joints whose
/// coordinates are all angles, given by the motion in degrees).
pub fn generate(model: &Model, motion: &Motion) -> Result<Reference, SynthError> {
    motion.validate()?;
    let chain = JointChain::new(model)?;
    check_joint_count(&chain, motion)?;
    reference_of(model, &chain, joint_trajectory(motion)?, &motion.force)
}

/// The exact reference data of any model natcoord's [`JointChain`] takes (free, spherical
/// and revolute joints) driven through the joint coordinates `joints` (each frame
/// [`JointChain::n_joint_coords`] long, in its order and units: rad, and m for the
/// translations of free joints), with the force `force` at its marker.
pub fn generate_from_coordinates(
    model: &Model,
    joints: &Trajectory,
    force: &TipForce,
) -> Result<Reference, SynthError> {
    let chain = JointChain::new(model)?;
    let n = chain.n_joint_coords();
    let frames = joints.n_frames();
    if joints.q.len() != frames || joints.qd.len() != frames || joints.qdd.len() != frames {
        return Err(SynthError::Dimension(format!(
            "{frames} times but {}, {} and {} frames of coordinates, rates and accelerations",
            joints.q.len(),
            joints.qd.len(),
            joints.qdd.len()
        )));
    }
    for (k, ((x, xd), xdd)) in joints.q.iter().zip(&joints.qd).zip(&joints.qdd).enumerate() {
        if x.len() != n || xd.len() != n || xdd.len() != n {
            return Err(SynthError::Dimension(format!(
                "frame {k}: {n} joint coordinates expected (got {}, {}, {})",
                x.len(),
                xd.len(),
                xdd.len()
            )));
        }
        if !x.iter().chain(xd).chain(xdd).all(|v| v.is_finite()) {
            return Err(SynthError::InvalidMotion(format!(
                "frame {k}: a joint coordinate is not finite"
            )));
        }
    }
    reference_of(model, &chain, joints.clone(), force)
}

fn reference_of(
    model: &Model,
    chain: &JointChain,
    joints: Trajectory,
    force: &TipForce,
) -> Result<Reference, SynthError> {
    let natural = natural_from_joints(chain, &joints)?;
    let markers = marker_trajectories(model, &natural);
    let force = force_at_marker(model, force, &joints.time, &markers)?;
    Ok(Reference {
        joints,
        natural,
        marker_names: model.markers().iter().map(|m| m.name.clone()).collect(),
        markers,
        force,
    })
}

/// The reference joint loads of the exact data: `invdyn`'s inverse dynamics (its default,
/// physical formulation) on the exact natural coordinates, velocities and accelerations
/// with gravity and the applied force. Errors when a frame does not solve.
pub fn reference_loads(
    model: &Model,
    reference: &Reference,
) -> Result<invdyn::TrialDynamics, SynthError> {
    let body = reference.force.body.ok_or_else(|| {
        SynthError::InvalidMotion(format!(
            "cannot tell which body the force {:?} acts on (list it in the model's forces)",
            reference.force.name
        ))
    })?;
    let loads: Vec<Vec<invdyn::AppliedLoad>> = reference
        .force
        .force
        .iter()
        .zip(&reference.force.point)
        .map(|(f, p)| {
            vec![invdyn::AppliedLoad {
                body,
                force: *f,
                point: *p,
                torque: [0.0; 3],
            }]
        })
        .collect();
    reference_loads_applied(model, &reference.natural, &loads)
}

/// The reference joint loads of exact natural coordinates `natural` under gravity and the
/// loads `loads[frame]` (forces at points and free moments): `invdyn`'s inverse dynamics
/// (its default, physical formulation). Errors when a frame does not solve.
pub fn reference_loads_applied(
    model: &Model,
    natural: &Trajectory,
    loads: &[Vec<invdyn::AppliedLoad>],
) -> Result<invdyn::TrialDynamics, SynthError> {
    if loads.len() != natural.n_frames() {
        return Err(SynthError::Dimension(format!(
            "{} frames of loads for {} frames of kinematics",
            loads.len(),
            natural.n_frames()
        )));
    }
    let flat = |v: &[Vec<f64>]| v.concat();
    let dynamics = invdyn::InverseDynamics::new(model, &invdyn::InvDynSettings::default())?.solve(
        &flat(&natural.q),
        &flat(&natural.qd),
        &flat(&natural.qdd),
        loads,
    )?;
    if let Some((k, status)) = dynamics
        .statuses()
        .iter()
        .enumerate()
        .find(|(_, &s)| s != invdyn::DynStatus::Solved)
    {
        return Err(SynthError::InverseDynamicsFrame {
            frame: k,
            status: format!("{status:?}"),
        });
    }
    Ok(dynamics)
}

/// The joint loads as the table of `truth_loads.csv`: header `time`, per joint
/// `<J>_Fx <J>_Fy <J>_Fz <J>_tau`, and one row per frame (time first).
pub fn loads_table(
    model: &Model,
    time: &[f64],
    dynamics: &invdyn::TrialDynamics,
) -> (Vec<String>, Vec<Vec<f64>>) {
    // invdyn's layout puts the force/torque columns first, then the reaction moments.
    let width: usize = model
        .joints()
        .iter()
        .map(|j| 3 + j.kind.torque_labels().len())
        .sum();
    let mut header = invdyn::loads_header(model);
    header.truncate(1 + width);
    let rows = time
        .iter()
        .zip(dynamics)
        .map(|(&t, fd)| {
            let mut r = vec![t];
            r.extend(invdyn::loads_row(model, fd).into_iter().take(width));
            r
        })
        .collect();
    (header, rows)
}
