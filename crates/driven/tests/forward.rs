//! Forward dynamics of the benchmark driven by its true torques from its initial state,
//! against truth_joints.csv; drift with and without stabilisation; step convergence.

mod common;

use common::*;
use driven::{SimulationSettings, Stabilization, TorqueInterpolation};

fn initial() -> (Vec<f64>, Vec<f64>) {
    let nat = truth_natural();
    (nat[0].1.clone(), nat[0].2.clone())
}

fn truth_angles() -> (Vec<f64>, Vec<Vec<f64>>) {
    let j = truth_joints();
    (
        j.iter().map(|r| r.0).collect(),
        j.iter().map(|r| r.1.clone()).collect(),
    )
}

fn run(
    torques: &driven::TorqueSeries,
    forces: &[invdyn::ExternalForceSeries],
    dt: f64,
    stabilization: Stabilization,
    interp: TorqueInterpolation,
) -> driven::Simulation {
    let model = model();
    let (q0, qd0) = initial();
    let s = SimulationSettings {
        dt,
        t_end: Some(2.0),
        stabilization,
        torque_interpolation: interp,
        ..Default::default()
    };
    driven::simulate_with(&model, torques, forces, &q0, &qd0, &s).expect("simulation")
}

#[test]
fn shared_torques_with_projection_follow_truth() {
    let model = model();
    let (t, q) = truth_angles();
    let (tq, f) = (truth_torques(&model), truth_forces(&model));
    let lin = run(
        &tq,
        &f,
        0.0025,
        Stabilization::Projection,
        TorqueInterpolation::Linear,
    );
    let e = lin.angle_errors(&t, &q);
    println!(
        "linear torques, dt 0.0025: rms {:.3e} max {:.3e} at 2 s {:?}",
        e.rms, e.max, e.at_end
    );
    assert_eq!(e.samples, 201);
    assert!((e.end_time - 2.0).abs() < 1e-12);
    // Measured: max 5.26e-2 rad, RMS 6.6e-3 rad (the linear interpolation of the 100 Hz
    // torque samples dominates; docs/DRIVEN.md).
    assert!(e.max < 0.08 && e.rms < 0.01, "{e:?}");
    assert!(
        lin.drift.max_position < 1e-10 && lin.drift.max_velocity < 1e-12,
        "{:?}",
        lin.drift
    );
    let cub = run(
        &tq,
        &f,
        0.0025,
        Stabilization::Projection,
        TorqueInterpolation::Cubic,
    );
    let e = cub.angle_errors(&t, &q);
    println!(
        "cubic torques, dt 0.0025: rms {:.3e} max {:.3e}",
        e.rms, e.max
    );
    // Measured: max 4.1e-3 rad, RMS 9.9e-4 rad.
    assert!(e.max < 6e-3 && e.rms < 1.5e-3, "{e:?}");
}

/// Inputs from synth's exact kinematics at `rate` (torques by invdyn: a forward-vs-inverse
/// consistency check, not an independent truth).
fn fine_inputs(rate: f64) -> (driven::TorqueSeries, Vec<invdyn::ExternalForceSeries>) {
    let model = model();
    let motion = synth::Motion {
        rate_hz: rate,
        ..synth::Motion::default()
    };
    let r = synth::generate(&model, &motion).expect("reference");
    let d = synth::reference_loads(&model, &r).expect("loads");
    let torques = driven::TorqueSeries {
        time: r.time().to_vec(),
        values: d
            .iter()
            .map(|f| f.joints.iter().map(|j| j.torque[0]).collect())
            .collect(),
    };
    let body = r.force.body.expect("tip force body");
    let forces = vec![invdyn::ExternalForceSeries {
        name: r.force.name.clone(),
        body,
        time: r.time().to_vec(),
        force: r.force.force.clone(),
        point: r.force.point.clone(),
        torque: Vec::new(),
    }];
    (torques, forces)
}

#[test]
fn error_shrinks_with_the_step() {
    // 1600 Hz inputs: every RK4 stage time of the steps below falls on a sample, so the
    // error against truth_joints is the integration error alone.
    let (tq, f) = fine_inputs(1600.0);
    let (t, q) = truth_angles();
    let errs: Vec<f64> = [0.01, 0.005, 0.0025]
        .iter()
        .map(|&dt| {
            let s = run(
                &tq,
                &f,
                dt,
                Stabilization::Projection,
                TorqueInterpolation::Cubic,
            );
            s.angle_errors(&t, &q).max
        })
        .collect();
    println!("max angle error at dt 0.01, 0.005, 0.0025: {errs:?}");
    // Measured 2.78e-5, 1.76e-6, 1.10e-7 (ratios ≈ 16: fourth order).
    assert!(errs[0] < 5e-5, "{errs:?}");
    assert!(
        errs[1] < errs[0] / 8.0 && errs[2] < errs[1] / 8.0,
        "{errs:?}"
    );
}

#[test]
fn drift_with_and_without_stabilisation() {
    let model = model();
    let (tq, f) = (truth_torques(&model), truth_forces(&model));
    let lin = TorqueInterpolation::Linear;
    let none = run(&tq, &f, 0.01, Stabilization::None, lin);
    let baum = run(&tq, &f, 0.01, Stabilization::baumgarte(), lin);
    let proj = run(&tq, &f, 0.01, Stabilization::Projection, lin);
    let both = run(&tq, &f, 0.01, Stabilization::both(), lin);
    for (name, s) in [
        ("none", &none),
        ("baumgarte", &baum),
        ("projection", &proj),
        ("both", &both),
    ] {
        println!("{name}: {:?}", s.drift);
    }
    // Measured at dt = 0.01: none 1.3e-4 / 1.3e-4, Baumgarte 1.3e-6 / 4.0e-5,
    // projection carried 5.6e-14 / 1.8e-15 (per step before projection 2.2e-7 / 3.1e-6).
    assert!(none.drift.max_position > 1e-5 && none.drift.max_velocity > 1e-5);
    assert!(baum.drift.max_position < none.drift.max_position / 20.0);
    assert!(baum.drift.max_velocity < none.drift.max_velocity / 2.0);
    for s in [&proj, &both] {
        assert!(
            s.drift.max_position < 1e-12 && s.drift.max_velocity < 1e-13,
            "{:?}",
            s.drift
        );
        assert!(s.drift.max_position_before_projection > s.drift.max_position);
        assert_eq!(s.drift.projection_failures, 0);
    }
    // Without projection the drift grows over the trial: the last frame's violation is
    // the largest order of magnitude.
    let last = *none.position_drift.last().expect("frames");
    assert!(last > 0.1 * none.drift.max_position);
    assert_eq!(
        none.drift.max_position_before_projection,
        none.drift.max_position
    );
}

#[test]
fn bad_inputs_are_typed_errors() {
    let model = model();
    let (q0, qd0) = initial();
    let tq = truth_torques(&model);
    let s = SimulationSettings {
        t_end: Some(3.0),
        ..Default::default()
    };
    let e = driven::simulate_with(&model, &tq, &[], &q0, &qd0, &s).expect_err("span");
    assert!(matches!(e, driven::DrivenError::Torques(_)), "{e}");
    let e = driven::simulate_with(&model, &tq, &[], &q0[..10], &qd0, &Default::default())
        .expect_err("shape");
    assert!(matches!(e, driven::DrivenError::Shape { .. }), "{e}");
    let mut short = tq.clone();
    short.values[3].pop();
    let e = driven::simulate_with(&model, &short, &[], &q0, &qd0, &Default::default())
        .expect_err("columns");
    assert!(e.to_string().contains("sample 3"), "{e}");
}
