//! `kinecon simulate`: the benchmark driven by its true torques (`truth_loads.csv`) and tip
//! force (`external_forces.mot`) from the first row of `truth_natural.csv` must follow
//! `truth_joints.csv`.

use predicates::prelude::*;
use std::path::Path;

mod common;
use common::{bench, kinecon, model_path, read_csv_strict as read_csv};

fn simulate(out: &Path, extra: &[&str]) {
    kinecon()
        .arg("simulate")
        .arg("--model")
        .arg(model_path())
        .arg("--torques")
        .arg(bench("truth_loads.csv"))
        .arg("--forces")
        .arg(bench("external_forces.mot"))
        .arg("--initial")
        .arg(bench("truth_natural.csv"))
        .arg("--out")
        .arg(out)
        .args(extra)
        .assert()
        .success()
        .stdout(predicate::str::contains("kinecon simulate"));
}

#[test]
fn benchmark_follows_truth_joints_with_projection() {
    let dir = tempfile::tempdir().expect("tempdir");
    simulate(dir.path(), &["--dt", "0.0025"]);
    let (h, rows) = read_csv(&dir.path().join("joints.csv"));
    let (th, truth) = read_csv(&bench("truth_joints.csv"));
    assert_eq!(h, th, "truth_joints.csv layout");
    // record_every defaults to the torque sampling interval: one row per truth row.
    assert_eq!(rows.len(), truth.len());
    let mut max = 0.0f64;
    for (r, t) in rows.iter().zip(&truth) {
        assert!((r[0] - t[0]).abs() < 1e-9, "time {} vs {}", r[0], t[0]);
        for j in 1..5 {
            max = max.max((r[j] - t[j]).abs());
        }
    }
    // Measured 5.26e-2 rad (linear interpolation of the 100 Hz torques dominates, see
    // docs/DRIVEN.md); bound with margin.
    assert!(max < 0.08, "max joint-angle error {max}");
    let (kh, krows) = read_csv(&dir.path().join("kinematics.csv"));
    let (nh, nat) = read_csv(&bench("truth_natural.csv"));
    assert_eq!(kh, nh, "truth_natural.csv layout");
    assert_eq!(krows.len(), nat.len());
    // The first row is the (projected) initial state: equal to the truth's.
    let d0 = krows[0][1..13]
        .iter()
        .zip(&nat[0][1..13])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(d0 < 1e-12, "initial state {d0}");
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("report.json")).expect("report"),
    )
    .expect("json");
    assert_eq!(report["settings"]["stabilization"]["kind"], "projection");
    assert_eq!(report["steps"], 800);
    let drift = report["drift"]["max_position"].as_f64().expect("drift");
    assert!(drift < 1e-10, "max|C| carried {drift}");
    assert!(
        report["drift"]["max_position_before_projection"]
            .as_f64()
            .expect("d")
            > 0.0
    );
}

#[test]
fn cubic_torques_and_baumgarte() {
    let dir = tempfile::tempdir().expect("tempdir");
    simulate(
        dir.path(),
        &[
            "--dt",
            "0.005",
            "--stabilization",
            "baumgarte",
            "--torque-interpolation",
            "cubic",
        ],
    );
    let (_, rows) = read_csv(&dir.path().join("joints.csv"));
    let (_, truth) = read_csv(&bench("truth_joints.csv"));
    let max = rows
        .iter()
        .zip(&truth)
        .flat_map(|(r, t)| (1..5).map(move |j| (r[j] - t[j]).abs()))
        .fold(0.0, f64::max);
    // Measured 4.1e-3 rad.
    assert!(max < 6e-3, "max joint-angle error {max}");
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("report.json")).expect("report"),
    )
    .expect("json");
    assert_eq!(report["settings"]["stabilization"]["kind"], "baumgarte");
    let drift = report["drift"]["max_position"].as_f64().expect("drift");
    assert!(drift > 0.0 && drift < 1e-6, "Baumgarte drift {drift}");
}

#[test]
fn missing_torque_column_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    kinecon()
        .arg("simulate")
        .arg("--model")
        .arg(model_path())
        .arg("--torques")
        .arg(bench("truth_joints.csv"))
        .arg("--out")
        .arg(dir.path())
        .assert()
        .failure()
        .stderr(predicate::str::contains("no column J1_tau"));
}
