//! `kinecon convert` and `kinecon inspect` on the real trials; outputs read back and checked
//! against the ezc3d reference values and the files' documented content.

// Test code may unwrap (clippy.toml covers the #[test] functions, not these helpers).
#![allow(clippy::unwrap_used)]

use predicates::prelude::*;
use std::path::PathBuf;

mod common;
use common::{kinecon, shared};

fn real(rel: &str) -> PathBuf {
    shared().join("data/real").join(rel)
}

fn reference() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(real("reference_values.json")).unwrap()).unwrap()
}

/// Checks the forces MOT against ezc3d's force and COP at each platform's peak sample.
fn check_forces(mot: &formats::Table, rel: &str) {
    let r = reference();
    for fp in r["files"][rel]["force_platforms"].as_array().unwrap() {
        let k = fp["index"].as_u64().unwrap() as usize + 1;
        let i = fp["peak_sample"].as_u64().unwrap() as usize;
        for (a, ax) in ["x", "y", "z"].iter().enumerate() {
            let f = mot.column(&format!("fp{k}_v{ax}")).unwrap()[i];
            let e = fp["force_at_peak"][a].as_f64().unwrap();
            assert!((f - e).abs() < 1e-3, "{rel} fp{k} v{ax}: {f} vs {e}");
            let p = mot.column(&format!("fp{k}_p{ax}")).unwrap()[i];
            let e = fp["cop_at_peak"][a].as_f64().unwrap() / 1000.0;
            assert!((p - e).abs() < 1e-5, "{rel} fp{k} p{ax}: {p} vs {e}");
        }
        assert!(mot.column(&format!("fp{k}_torque_z")).unwrap()[i].is_finite());
    }
}

#[test]
fn convert_walking2() {
    let dir = tempfile::tempdir().unwrap();
    kinecon()
        .args(["convert"])
        .arg(real("opensim-core/walking2.c3d"))
        .arg("--out")
        .arg(dir.path())
        .assert()
        .success()
        .stdout(predicate::str::contains("walking2.trc"));
    let t = formats::trc::read(dir.path().join("walking2.trc")).unwrap();
    assert_eq!((t.n_frames, t.labels.len(), t.rate_hz), (1249, 44, 250.0));
    assert_eq!(t.units, formats::Units::Mm);
    // README: RTH1 valid for frames 206-1078 (0-based), gaps written as empty fields.
    let j = t.marker_index("RTH1").unwrap();
    assert!(
        !t.is_present(205, j)
            && t.is_present(206, j)
            && t.is_present(1078, j)
            && !t.is_present(1079, j)
    );
    // ezc3d sample at frame 624
    let e = &reference()["files"]["opensim-core/walking2.c3d"]["marker_samples_frame_index_0based"]
        ["624"]["1:RFHD"];
    let p = t.get(624, 1);
    for a in 0..3 {
        assert!((p[a] - e[a].as_f64().unwrap()).abs() < 1e-3);
    }
    let text = std::fs::read_to_string(dir.path().join("walking2.trc")).unwrap();
    assert!(
        text.lines().nth(10).unwrap().contains("\t\t\t"),
        "gaps as empty fields"
    );

    let m = formats::mot::read(dir.path().join("walking2_forces.mot")).unwrap();
    assert_eq!(m.n_rows(), 1249 * 8);
    assert_eq!(m.labels.len(), 1 + 2 * 9);
    assert_eq!(
        &m.labels[1..10],
        [
            "fp1_vx",
            "fp1_vy",
            "fp1_vz",
            "fp1_px",
            "fp1_py",
            "fp1_pz",
            "fp1_torque_x",
            "fp1_torque_y",
            "fp1_torque_z"
        ]
    );
    let time = m.time().unwrap();
    assert!((time[1] - time[0] - 1.0 / 2000.0).abs() < 1e-12);
    check_forces(&m, "opensim-core/walking2.c3d");
}

#[test]
fn convert_gait_type4_and_duplicated_labels() {
    let dir = tempfile::tempdir().unwrap();
    kinecon()
        .args(["convert"])
        .arg(real("BTKData/Gait.c3d"))
        .arg("-o")
        .arg(dir.path())
        .assert()
        .success()
        .stdout(predicate::str::contains("R.Knee.Medial"));
    let t = formats::trc::read(dir.path().join("Gait.trc")).unwrap();
    assert_eq!((t.n_frames, t.labels.len(), t.rate_hz), (487, 33, 100.0));
    // duplicated truncated labels get a suffix, in file order
    assert_eq!(t.labels[11], "RKNE");
    assert_eq!(t.labels[22], "RKNE_2");
    assert_eq!(t.labels[26], "RFOO");
    assert_eq!(t.labels[27], "RFOO_2");
    let mut uniq = t.labels.clone();
    uniq.sort();
    uniq.dedup();
    assert_eq!(uniq.len(), 33);
    let m = formats::mot::read(dir.path().join("Gait_forces.mot")).unwrap();
    assert_eq!(m.n_rows(), 4870);
    check_forces(&m, "BTKData/Gait.c3d");
}

#[test]
fn inspect_prints_rates_markers_and_platforms() {
    kinecon()
        .arg("inspect")
        .arg(real("ezc3d-testFiles/Qualisys.c3d"))
        .assert()
        .success()
        .stdout(
            predicate::str::contains("rate 200 Hz")
                .and(predicate::str::contains("340 frames"))
                .and(predicate::str::contains("55 markers"))
                .and(predicate::str::contains("R_FME"))
                .and(predicate::str::contains(
                    "analog: rate 2000 Hz, 69 channels",
                ))
                .and(predicate::str::contains("platform 2: TYPE 2"))
                .and(predicate::str::contains("peak vertical force 839.7 N")),
        );
    kinecon()
        .arg("inspect")
        .arg(real("opensim-models_Gait2392/subject01_walk1.trc"))
        .assert()
        .success()
        .stdout(
            predicate::str::contains("rate 60 Hz")
                .and(predicate::str::contains("151 frames"))
                .and(predicate::str::contains("Top.Head")),
        );
    kinecon()
        .arg("inspect")
        .arg(real("opensim-models_Gait2392/subject01_walk1_grf.mot"))
        .assert()
        .success()
        .stdout(
            predicate::str::contains("1501 rows, 19 columns")
                .and(predicate::str::contains("1_ground_torque_z")),
        );
}

#[test]
fn bad_files_fail_cleanly_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.c3d");
    let mut b = std::fs::read(real("BTKData/Gait.c3d")).unwrap();
    b.truncate(3000);
    std::fs::write(&bad, &b).unwrap();
    for cmd in ["inspect", "convert"] {
        let mut c = kinecon();
        c.arg(cmd).arg(&bad);
        if cmd == "convert" {
            c.arg("--out").arg(dir.path());
        }
        c.assert().failure().stderr(
            predicate::str::contains("broken.c3d").and(predicate::str::contains("panicked").not()),
        );
    }
    let junk = dir.path().join("junk.trc");
    std::fs::write(&junk, b"hello\n").unwrap();
    kinecon()
        .arg("inspect")
        .arg(&junk)
        .assert()
        .failure()
        .stderr(predicate::str::contains("junk.trc"));
    kinecon()
        .arg("inspect")
        .arg(dir.path().join("missing.mot"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("missing.mot"));
    assert!(!dir.path().join("broken.trc").exists());
}

#[test]
fn convert_refuses_to_overwrite_its_input() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("w.c3d");
    std::fs::copy(real("opensim-core/walking2.c3d"), &input).unwrap();
    // the output folder is replaced as a whole: the folder holding the input is refused
    kinecon()
        .arg("convert")
        .arg(&input)
        .arg("--out")
        .arg(dir.path())
        .assert()
        .failure()
        .stderr(predicate::str::contains("w.c3d"))
        .stderr(predicate::str::contains("inside"));
    // a folder holding other files (here a hard link of the input named like the output)
    // is no kinecon set: refused, nothing replaced
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::hard_link(&input, out.join("w.trc")).ok();
    kinecon()
        .arg("convert")
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains("w.trc"));
    assert_eq!(
        std::fs::read(&input).unwrap(),
        std::fs::read(real("opensim-core/walking2.c3d")).unwrap()
    );
    assert!(!dir.path().join("w.trc").exists());
}
