//! `kinecon invdyn` on the exact kinematics of the shared benchmark against the independent
//! engine's `truth_loads.csv`.

use assert_cmd::Command;
use predicates::prelude::*;

mod common;
use common::{bench, model_path, read_csv};

#[test]
fn invdyn_on_truth_kinematics_matches_truth_loads() {
    let dir = tempfile::tempdir().expect("tempdir");
    Command::cargo_bin("kinecon")
        .expect("binary")
        .args(["invdyn", "--model"])
        .arg(model_path())
        .arg("--kinematics")
        .arg(bench("truth_natural.csv"))
        .arg("--forces")
        .arg(bench("external_forces.mot"))
        .arg("--out")
        .arg(dir.path())
        .assert()
        .success()
        .stdout(predicate::str::contains("201 solved"));

    let (h_out, r_out) = read_csv(&dir.path().join("joint_loads.csv"));
    let (h_ref, r_ref) = read_csv(&bench("truth_loads.csv"));
    assert_eq!(r_out.len(), r_ref.len());
    // Same layout: the truth's columns first, in its order (then the reaction moments).
    assert_eq!(&h_out[..h_ref.len()], &h_ref[..]);
    let mut worst = (0.0f64, String::new());
    for (ro, rr) in r_out.iter().zip(&r_ref) {
        for (c, name) in h_ref.iter().enumerate() {
            let d = (ro[c] - rr[c]).abs();
            assert!(d.is_finite(), "{name}: non-finite");
            if d > worst.0 {
                worst = (d, name.clone());
            }
        }
    }
    assert!(
        worst.0 < 1e-6,
        "largest difference {} in {}",
        worst.0,
        worst.1
    );

    let (h_res, r_res) = read_csv(&dir.path().join("residuals.csv"));
    assert_eq!(
        h_res,
        [
            "time",
            "solved",
            "equations_of_motion",
            "position",
            "velocity",
            "acceleration"
        ]
    );
    assert_eq!(r_res.len(), 201);
    for r in &r_res {
        assert_eq!(r[1], 1.0);
        assert!(
            r[2] < 1e-9 && r[3] < 1e-9 && r[4] < 1e-9 && r[5] < 1e-8,
            "{r:?}"
        );
    }
}

#[test]
fn invdyn_null_space_torques_match() {
    let dir = tempfile::tempdir().expect("tempdir");
    Command::cargo_bin("kinecon")
        .expect("binary")
        .args(["invdyn", "--formulation", "null_space", "--model"])
        .arg(model_path())
        .arg("--kinematics")
        .arg(bench("truth_natural.csv"))
        .arg("--forces")
        .arg(bench("external_forces.mot"))
        .arg("--out")
        .arg(dir.path())
        .assert()
        .success();
    let (h_out, r_out) = read_csv(&dir.path().join("joint_loads.csv"));
    let (h_ref, r_ref) = read_csv(&bench("truth_loads.csv"));
    for (c, name) in h_ref
        .iter()
        .enumerate()
        .filter(|(_, n)| n.ends_with("_tau"))
    {
        let co = h_out.iter().position(|h| h == name).expect("column");
        for (ro, rr) in r_out.iter().zip(&r_ref) {
            assert!((ro[co] - rr[c]).abs() < 1e-6, "{name}");
        }
    }
}

#[test]
fn invdyn_missing_columns_are_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let k = dir.path().join("k.csv");
    std::fs::write(&k, "time,B1_ri_x\n0,0\n").expect("write");
    Command::cargo_bin("kinecon")
        .expect("binary")
        .args(["invdyn", "--model"])
        .arg(model_path())
        .arg("--kinematics")
        .arg(&k)
        .arg("--out")
        .arg(dir.path().join("out"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("k.csv"))
        .stderr(predicate::str::contains("B1_ri_y"))
        .stderr(predicate::str::contains("panicked").not());
}
