//! The default method (`joint_angles`) on a model with a free pelvis, a spherical hip and a
//! revolute knee (`examples/leg`): a synthetic walk (synth's exact reference, 2 mm marker
//! noise) keeps the sequence, smooths every joint coordinate under its name, and its joint
//! torques stay within bounds of the exact reference loads (invdyn on the exact
//! kinematics). A model or a trial the joint chain cannot take is an error that says why,
//! never a fallback to another sequence.

use invdyn::TrialDynamics;
use natcoord::Model;
use pipeline::{process, Outcome, ProcessSettings, Sequence, TrialInput};
use synth::{CoordinateMotion, Reference};

/// The exact reference of a walk, its loads and the trial with σ = 2 mm marker noise.
fn walk_trial(model: &Model, walk: &CoordinateMotion) -> (Reference, TrialDynamics, TrialInput) {
    let r = synth::generate_from_coordinates(model, &walk.trajectory().expect("walk"), &walk.force)
        .expect("reference");
    let truth = synth::reference_loads(model, &r).expect("reference loads");
    let noisy = synth::add_noise(&r.markers, 0.002, 20261212).expect("noise");
    let input = TrialInput {
        rate_hz: walk.rate_hz,
        time: r.time().to_vec(),
        markers: noisy.concat(),
        forces: vec![r.force_series().expect("the foot's body")],
    };
    (r, truth, input)
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Per joint, the interior (0.1 s left out at each end) RMS of |τ − τ_ref| (the driving
/// torque vector; for the free pelvis the residual moment), N·m.
fn torque_errors(o: &Outcome, truth: &TrialDynamics) -> Vec<f64> {
    let frames = o.time.len();
    let trim = (0.1 * 100.0f64).round() as usize;
    (0..o.model.joints().len())
        .map(|j| {
            let e: Vec<f64> = (trim..frames - trim)
                .map(|k| {
                    let (a, b) = (
                        o.loads.frame(k).expect("frame"),
                        truth.frame(k).expect("truth"),
                    );
                    assert_eq!(a.status, invdyn::DynStatus::Solved, "frame {k}");
                    let d = (0..3).map(|c| a.joints[j].torque[c] - b.joints[j].torque[c]);
                    d.map(|x| x * x).sum::<f64>().sqrt()
                })
                .collect();
            rms(&e)
        })
        .collect()
}

#[test]
fn a_walk_keeps_joint_angles_smooths_every_joint_coordinate_and_stays_near_the_truth() {
    let model = synth::leg_model().expect("leg");
    let (_, truth, input) = walk_trial(&model, &CoordinateMotion::leg_walk());
    let default = process(&model, &input, &ProcessSettings::default()).expect("default method");
    assert_eq!(default.settings.sequence, Sequence::JointAngles);
    assert!(default.all_converged());
    // every coordinate of the chain was smoothed, under its name
    let smoothed: Vec<&str> = default
        .smoothing
        .iter()
        .map(|s| s.coordinate.as_str())
        .collect();
    assert_eq!(
        smoothed,
        [
            "pelvis_tx",
            "pelvis_ty",
            "pelvis_tz",
            "pelvis_rx",
            "pelvis_ry",
            "pelvis_rz",
            "hip_r_rx",
            "hip_r_ry",
            "hip_r_rz",
            "knee_r"
        ]
    );
    let pts = process(
        &model,
        &input,
        &ProcessSettings {
            sequence: Sequence::ProjectThenSmooth,
            ..ProcessSettings::default()
        },
    )
    .expect("project_then_smooth");
    let (a, b) = (torque_errors(&default, &truth), torque_errors(&pts, &truth));
    let names = ["pelvis (residual moment)", "hip_r", "knee_r"];
    // Bounds on the interior RMS error against the exact loads, N·m: measured 0.40, 0.34,
    // 0.046 (joint_angles) and 0.32, 0.31, 0.065 (project_then_smooth) at this seed; the
    // bounds are 1.5× the larger, so a broken chain or smoothing (errors of several N·m)
    // fails. That joint_angles beats project_then_smooth on spherical joints is issue 21's
    // open part, not claimed here.
    let bounds = [0.5, 0.5, 0.1];
    for (j, name) in names.iter().enumerate() {
        eprintln!(
            "interior RMS torque error, {name}: joint_angles {:.4} N·m, project_then_smooth {:.4} N·m",
            a[j], b[j]
        );
        assert!(a[j] < bounds[j], "{name}: joint_angles {} N·m", a[j]);
        assert!(b[j] < bounds[j], "{name}: project_then_smooth {} N·m", b[j]);
    }
}

#[test]
fn a_trial_beyond_the_chart_is_an_error_that_names_the_joint_and_frame() {
    // the pelvis turns 700° about the vertical: no chart centre keeps it within 3π/2
    let model = synth::leg_model().expect("leg");
    let mut walk = CoordinateMotion::leg_walk();
    walk.delta[5] = 700f64.to_radians();
    let (_, _, input) = walk_trial(&model, &walk);
    let e = process(&model, &input, &ProcessSettings::default())
        .expect_err("beyond the chart")
        .to_string();
    assert!(
        e.contains("the joint_angles sequence cannot run on this trial")
            && e.contains("joint pelvis")
            && e.contains("frame ")
            && e.contains("project_then_smooth"),
        "{e}"
    );
    // the sequence that smooths the natural coordinates takes it
    let settings = ProcessSettings {
        sequence: Sequence::ProjectThenSmooth,
        ..ProcessSettings::default()
    };
    let o = process(&model, &input, &settings).expect("project_then_smooth");
    assert!(o.smoothing.iter().any(|s| s.coordinate == "pelvis_ri_x"));
}

#[test]
fn a_model_outside_the_chain_is_an_error_that_names_the_body() {
    // the pelvis without its free joint floats: no joint coordinates can drive it
    let mut v: serde_json::Value = serde_json::from_str(synth::LEG_MODEL_JSON).expect("json");
    v["joints"].as_array_mut().expect("joints").remove(0);
    let model = Model::from_json_str(&v.to_string(), "floating").expect("model");
    let (_, _, input) = walk_trial(
        &synth::leg_model().expect("leg"),
        &CoordinateMotion::leg_walk(),
    );
    let mut settings = ProcessSettings::default();
    settings.invdyn.formulation = invdyn::Formulation::NullSpace;
    let e = process(&model, &input, &settings)
        .expect_err("no chain")
        .to_string();
    assert!(
        e.contains("the joint_angles sequence cannot run on this model")
            && e.contains("body pelvis is not the child of any joint"),
        "{e}"
    );
    // and the sequences that need no joint chain still refuse it: a floating pelvis joined
    // to the ground by no joint leaves every load undetermined (issue 23; it used to run
    // and solve no frame)
    settings.sequence = Sequence::ProjectThenSmooth;
    let e = process(&model, &input, &settings)
        .expect_err("off the ground")
        .to_string();
    assert!(
        e.contains("pelvis") && e.contains("no chain of joints"),
        "{e}"
    );
}
