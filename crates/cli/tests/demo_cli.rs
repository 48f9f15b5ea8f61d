//! `kinecon demo`: the built-in reference end to end; the corrected results must beat the
//! filtered-only ones, and `process` rerun on the demo's inputs must give the same figures.

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;
use std::path::Path;

fn report(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("report"))
        .expect("json")
}

#[test]
fn demo_runs_end_to_end_and_corrected_beats_filtered_only() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("demo");
    let assert = Command::cargo_bin("kinecon")
        .expect("binary")
        .args(["demo", "--out"])
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("interior frames"))
        .stdout(predicate::str::contains("all frames"))
        .stdout(predicate::str::contains("reaction forces"))
        .stdout(predicate::str::contains("joint torques"))
        .stdout(predicate::str::contains("max constraint violation"))
        .stdout(predicate::str::contains(
            "corrected beats filtered-only on every figure: interior yes, all frames yes",
        ));
    let stdout = String::from_utf8_lossy(&assert.get_output().stdout).into_owned();
    eprintln!("{stdout}");

    for f in [
        "input/model.json",
        "input/markers_noisy.trc",
        "input/markers_true.trc",
        "input/external_forces.mot",
        "input/truth_natural.csv",
        "input/truth_loads.csv",
        "input/truth_joints.csv",
        "markers_corrected.trc",
        "kinematics.csv",
        "joint_loads.csv",
        "filtered_only/kinematics.csv",
        "filtered_only/joint_loads.csv",
        "report.json",
        "plots/trajectories.svg",
        "plots/segment_lengths.svg",
        "plots/reaction_forces.svg",
        "plots/joint_torques.svg",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let r = report(&out);
    let a = &r["accuracy"];
    for set in ["interior", "all"] {
        let c = &a[format!("corrected_{set}")];
        let f = &a[format!("filtered_{set}")];
        for k in [
            "position_rms",
            "velocity_rms",
            "acceleration_rms",
            "force_mean",
            "torque_mean",
            "max_constraint",
        ] {
            let (vc, vf) = (c[k].as_f64().expect(k), f[k].as_f64().expect(k));
            assert!(vc < vf, "{set} {k}: corrected {vc} ≥ filtered-only {vf}");
        }
    }

    // The user can rerun `process` on the demo's inputs and gets the same figures.
    let rerun = out.join("rerun");
    let input = out.join("input");
    Command::cargo_bin("kinecon")
        .expect("binary")
        .arg("process")
        .arg("--model")
        .arg(input.join("model.json"))
        .arg("--markers")
        .arg(input.join("markers_noisy.trc"))
        .arg("--forces")
        .arg(input.join("external_forces.mot"))
        .arg("--truth")
        .arg(&input)
        .arg("--out")
        .arg(&rerun)
        .assert()
        .success();
    assert_eq!(report(&rerun)["accuracy"], r["accuracy"]);
}

#[test]
fn demo_is_deterministic() {
    let dir = tempfile::tempdir().expect("tempdir");
    for name in ["a", "b"] {
        Command::cargo_bin("kinecon")
            .expect("binary")
            .args(["demo", "--quiet", "--out"])
            .arg(dir.path().join(name))
            .assert()
            .success();
    }
    let k = |n: &str| std::fs::read(dir.path().join(n).join("joint_loads.csv")).expect("read");
    assert_eq!(k("a"), k("b"));
}
