//! Issue 23 §3: no silent wrong answers from the markers. On the four-DOF demo trial
//! (`kinecon demo` writes it with its truth):
//!
//! * one coordinate of one marker set to 1e10 mm used to give joint loads of ~1e9 N in frames
//!   reported as converged: the sample is now a gross outlier, treated as a gap, named with
//!   its frame in the summary and report.json, and the loads stay within the truth's range;
//! * a TRC whose header says m (or cm) while its numbers are millimetres, or mm while they are
//!   metres, used to be taken at its word: it is now refused, the message naming the factor
//!   and the unit it points to;
//! * a model twice or more the subject's size is refused too (no unit explains it).

#![allow(clippy::unwrap_used)]

mod common;

use common::{kinecon, read_csv};
use std::path::{Path, PathBuf};

/// Writes the demo's inputs into `dir` and returns the folder holding them.
fn demo_inputs(dir: &Path) -> PathBuf {
    let out = dir.join("demo");
    kinecon()
        .args(["demo", "--out"])
        .arg(&out)
        .assert()
        .success();
    out.join("input")
}

/// The TRC's lines, with `edit(header_fields, data_rows)` applied; written to `to`.
fn edit_trc(from: &Path, to: &Path, edit: impl FnOnce(&mut Vec<String>, &mut [Vec<String>])) {
    let text = std::fs::read_to_string(from).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut units: Vec<String> = lines[2].split('\t').map(String::from).collect();
    let mut rows: Vec<Vec<String>> = lines[6..]
        .iter()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split('\t').map(String::from).collect())
        .collect();
    edit(&mut units, &mut rows);
    let mut out: Vec<String> = lines[..6].iter().map(|s| s.to_string()).collect();
    out[2] = units.join("\t");
    out.extend(rows.iter().map(|r| r.join("\t")));
    std::fs::write(to, out.join("\n") + "\n").unwrap();
}

fn process(input: &Path, markers: &Path, out: &Path) -> assert_cmd::assert::Assert {
    kinecon()
        .args(["process", "--no-plots", "--model"])
        .arg(input.join("model.json"))
        .arg("--markers")
        .arg(markers)
        .arg("--forces")
        .arg(input.join("external_forces.mot"))
        .arg("--out")
        .arg(out)
        .assert()
}

/// The largest |value| over the load columns (time excluded, gaps skipped).
fn largest(path: &Path) -> f64 {
    let (_, rows) = read_csv(path);
    rows.iter()
        .flat_map(|r| r[1..].iter())
        .filter(|x| x.is_finite())
        .fold(0.0, |a: f64, &x| a.max(x.abs()))
}

#[test]
fn a_gross_outlier_is_a_gap_named_with_its_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let input = demo_inputs(tmp.path());
    let bad = tmp.path().join("outlier.trc");
    // frame 57 (1-based), marker J3 (the 3rd: columns 2 + 3·2), its X = 1e10 mm (with the
    // screening off: loads of 4.6e11 N, every frame "solved")
    edit_trc(&input.join("markers_noisy.trc"), &bad, |_, rows| {
        rows[56][2 + 3 * 2] = "1e10".into();
    });
    let out = tmp.path().join("out");
    let run = process(&input, &bad, &out).success();
    let stdout = String::from_utf8_lossy(&run.get_output().stdout).to_string();
    assert!(
        stdout.contains("outliers: 1 marker sample(s)") && stdout.contains("J3 frame(s) 57"),
        "{stdout}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let o = &report["outliers"]["markers"];
    assert_eq!(o.as_array().map(Vec::len), Some(1), "{o}");
    assert_eq!(o[0]["marker"], "J3");
    assert_eq!(o[0]["frames"], serde_json::json!([56]));
    // the gap was filled (one frame) and every frame solved, the loads within the truth's
    // range (the truth's largest |load| × 1.5: the clean run's own error is a few per cent)
    let sm = &report["summary"];
    assert_eq!(sm["dynamics_solved"], sm["frames"]);
    let (ours, truth) = (
        largest(&out.join("joint_loads.csv")),
        largest(&input.join("truth_loads.csv")),
    );
    assert!(ours < 1.5 * truth, "largest load {ours} (truth {truth})");
}

#[test]
fn a_misstated_unit_is_refused_naming_the_likely_one() {
    let tmp = tempfile::tempdir().unwrap();
    let input = demo_inputs(tmp.path());
    let noisy = input.join("markers_noisy.trc");
    // (header's unit, factor on the numbers, words the message must hold, the unit named)
    for (unit, scale, words, named) in [
        (
            "m",
            1.0,
            "a thousand times too large",
            "declares m; its numbers look like mm",
        ),
        // (the TRC reader turns cm into mm as it reads, so only the factor is named here)
        ("cm", 1.0, "ten times too large", ""),
        (
            "mm",
            0.001,
            "a thousand times too small",
            "declares mm; its numbers look like m",
        ),
        ("mm", 3.0, "no unit explains it", ""),
    ] {
        let bad = tmp.path().join(format!("units_{unit}_{scale}.trc"));
        edit_trc(&noisy, &bad, |h, rows| {
            h[4] = unit.into();
            for r in rows.iter_mut() {
                for x in r.iter_mut().skip(2) {
                    if let Ok(v) = x.parse::<f64>() {
                        *x = (v * scale).to_string();
                    }
                }
            }
        });
        let out = tmp.path().join(format!("out_{unit}_{scale}"));
        let run = process(&input, &bad, &out).failure();
        let err = String::from_utf8_lossy(&run.get_output().stderr).to_string();
        assert!(
            err.contains(words) && err.contains("marker pairs") && err.contains(named),
            "{unit} ×{scale}: {err}"
        );
        assert!(
            !out.exists(),
            "{unit} ×{scale}: an output folder was written"
        );
    }
}

#[test]
fn the_screening_finds_nothing_on_the_clean_trial_and_can_be_turned_off() {
    let tmp = tempfile::tempdir().unwrap();
    let input = demo_inputs(tmp.path());
    let out = tmp.path().join("clean");
    process(&input, &input.join("markers_noisy.trc"), &out).success();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["outliers"]["samples"], 0);
    assert_eq!(report["settings"]["outliers"]["enabled"], true);
    // off by the settings file: the 1e10 mm sample then reaches the loads (what the screening
    // prevents; the option is honoured, not ignored)
    let settings = tmp.path().join("settings.json");
    std::fs::write(&settings, r#"{"outliers": {"enabled": false}}"#).unwrap();
    let bad = tmp.path().join("outlier.trc");
    edit_trc(&input.join("markers_noisy.trc"), &bad, |_, rows| {
        rows[56][2 + 3 * 2] = "1e10".into();
    });
    let off = tmp.path().join("off");
    kinecon()
        .args(["process", "--no-plots", "--model"])
        .arg(input.join("model.json"))
        .arg("--markers")
        .arg(&bad)
        .arg("--forces")
        .arg(input.join("external_forces.mot"))
        .arg("--settings")
        .arg(&settings)
        .arg("--out")
        .arg(&off)
        .assert()
        .success();
    let truth = largest(&input.join("truth_loads.csv"));
    assert!(largest(&off.join("joint_loads.csv")) > 100.0 * truth);
}
