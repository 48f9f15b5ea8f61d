//! `kinecon filter` end to end, checked against SciPy's filtfilt vectors
//! (`shared/reference/filter/filtfilt_vectors.json`).

use predicates::prelude::*;
use serde_json::Value;
use std::path::Path;

mod common;
use common::{kinecon, shared as shared_dir};
use testkit::floats;

fn case(name: &str) -> Value {
    let path = shared_dir().join("reference/filter/filtfilt_vectors.json");
    let text = std::fs::read_to_string(&path).expect("reference vectors");
    let v: Value = serde_json::from_str(&text).expect("json");
    v["cases"]
        .as_array()
        .expect("cases")
        .iter()
        .find(|c| c["name"] == name)
        .cloned()
        .unwrap_or_else(|| panic!("no case {name}"))
}

fn write_csv(path: &Path, rate: f64, cols: &[(&str, Vec<f64>)]) {
    let mut s = String::from("time");
    for (name, _) in cols {
        s.push(',');
        s.push_str(name);
    }
    s.push('\n');
    for i in 0..cols[0].1.len() {
        s.push_str(&format!("{}", i as f64 / rate));
        for (_, c) in cols {
            s.push_str(&format!(",{:?}", c[i]));
        }
        s.push('\n');
    }
    std::fs::write(path, s).expect("write csv");
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut rdr = csv::Reader::from_path(path).expect("open output");
    let headers: Vec<String> = rdr
        .headers()
        .expect("headers")
        .iter()
        .map(String::from)
        .collect();
    let mut cols = vec![Vec::new(); headers.len()];
    for rec in rdr.records() {
        let rec = rec.expect("record");
        for (j, f) in rec.iter().enumerate() {
            cols[j].push(f.trim().parse::<f64>().unwrap_or(f64::NAN));
        }
    }
    (headers, cols)
}

fn assert_close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let scale = want.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for (i, (g, w)) in got.iter().zip(want.iter()).enumerate() {
        assert!(
            (g - w).abs() <= 1e-10 * scale,
            "{what}[{i}]: {g} vs SciPy {w}"
        );
    }
}

#[test]
fn csv_is_filtered_like_scipy_and_header_kept() {
    let c = case("order4_6hz_100hz");
    let input = floats(&c["input"]);
    let want = floats(&c["output"]);
    let neg: Vec<f64> = input.iter().map(|v| -3.0 * v).collect();
    let dir = tempfile::tempdir().expect("tmp");
    let inp = dir.path().join("in.csv");
    let out = dir.path().join("out.csv");
    let report = dir.path().join("report.json");
    write_csv(
        &inp,
        100.0,
        &[("hip.x", input.clone()), ("knee_angle", neg)],
    );
    kinecon()
        .args(["filter", "--input"])
        .arg(&inp)
        .args(["--cutoff-hz", "6", "--out"])
        .arg(&out)
        .arg("--report")
        .arg(&report)
        .assert()
        .success();
    let (headers, cols) = read_csv(&out);
    assert_eq!(headers, vec!["time", "hip.x", "knee_angle"]);
    for (i, t) in cols[0].iter().enumerate() {
        assert!((t - i as f64 / 100.0).abs() < 1e-12, "time kept");
    }
    assert_close(&cols[1], &want, "hip.x");
    let want_neg: Vec<f64> = want.iter().map(|v| -3.0 * v).collect();
    assert_close(&cols[2], &want_neg, "knee_angle");
    let rep: Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("json");
    assert_eq!(rep["settings"]["order"], 4);
    assert_eq!(rep["settings"]["padtype"], "odd");
    assert!((rep["rate_hz"].as_f64().expect("rate") - 100.0).abs() < 1e-9);
}

#[test]
fn csv_padtype_and_order_options_match_scipy() {
    let c = case("order2_12hz_200hz_even_pad");
    let dir = tempfile::tempdir().expect("tmp");
    let inp = dir.path().join("in.csv");
    let out = dir.path().join("out.csv");
    write_csv(&inp, 200.0, &[("s", floats(&c["input"]))]);
    kinecon()
        .args(["filter", "--input"])
        .arg(&inp)
        .args([
            "--cutoff-hz",
            "12",
            "--order",
            "2",
            "--padtype",
            "even",
            "--out",
        ])
        .arg(&out)
        .assert()
        .success();
    let (_, cols) = read_csv(&out);
    assert_close(&cols[1], &floats(&c["output"]), "even pad");
}

#[test]
fn trc_markers_are_filtered_like_scipy() {
    let c = case("order4_6hz_100hz");
    let input = floats(&c["input"]);
    let want = floats(&c["output"]);
    let n = input.len();
    let trial = formats::MarkerTrial {
        rate_hz: 100.0,
        units: formats::Units::Mm,
        labels: vec!["LASI".into(), "RASI".into()],
        first_frame: 1,
        n_frames: n,
        positions: (0..n)
            .flat_map(|f| {
                [
                    [input[f], 2.0 * input[f], 5.0],
                    [-input[f], 10.0, input[f] + 1.0],
                ]
            })
            .collect(),
    };
    let dir = tempfile::tempdir().expect("tmp");
    let inp = dir.path().join("walk.trc");
    let out = dir.path().join("walk_filtered.trc");
    formats::trc::write(&inp, &trial).expect("write trc");
    kinecon()
        .args(["filter", "--input"])
        .arg(&inp)
        .args(["--cutoff-hz", "6", "--out"])
        .arg(&out)
        .assert()
        .success();
    let got = formats::trc::read(&out).expect("read output");
    assert_eq!(got.labels, trial.labels);
    assert_eq!(got.rate_hz, 100.0);
    assert_eq!(got.units, trial.units);
    let coord =
        |m: usize, a: usize| -> Vec<f64> { (0..n).map(|f| got.positions[f * 2 + m][a]).collect() };
    let scaled = |k: f64, o: f64| -> Vec<f64> { want.iter().map(|v| k * v + o).collect() };
    assert_close(&coord(0, 0), &want, "LASI.X");
    assert_close(&coord(0, 1), &scaled(2.0, 0.0), "LASI.Y");
    assert_close(&coord(0, 2), &vec![5.0; n], "LASI.Z");
    assert_close(&coord(1, 0), &scaled(-1.0, 0.0), "RASI.X");
    assert_close(&coord(1, 2), &scaled(1.0, 1.0), "RASI.Z");
}

#[test]
fn refuses_to_overwrite_the_input() {
    let dir = tempfile::tempdir().expect("tmp");
    let inp = dir.path().join("in.csv");
    write_csv(&inp, 100.0, &[("a", vec![1.0; 50])]);
    let before = std::fs::read(&inp).expect("read");
    kinecon()
        .args(["filter", "--input"])
        .arg(&inp)
        .args(["--cutoff-hz", "6", "--out"])
        .arg(&inp)
        .assert()
        .failure();
    assert_eq!(std::fs::read(&inp).expect("read"), before);
}

#[test]
fn bad_input_fails_with_a_message_naming_file_and_line() {
    let dir = tempfile::tempdir().expect("tmp");
    let inp = dir.path().join("bad.csv");
    let out = dir.path().join("out.csv");
    std::fs::write(&inp, "time,a\n0,1\n0.01,2,3\n0.02,3\n").expect("write");
    kinecon()
        .args(["filter", "--input"])
        .arg(&inp)
        .args(["--cutoff-hz", "6", "--out"])
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains("bad.csv").and(predicate::str::contains("line 3")));
    assert!(!out.exists(), "no partial output");
}

#[test]
fn too_short_signal_says_how_many_frames_are_needed() {
    let dir = tempfile::tempdir().expect("tmp");
    let inp = dir.path().join("short.csv");
    let out = dir.path().join("out.csv");
    write_csv(&inp, 100.0, &[("a", vec![0.1, 0.2, 0.3, 0.2, 0.1, 0.0])]);
    kinecon()
        .args(["filter", "--input"])
        .arg(&inp)
        .args(["--cutoff-hz", "6", "--order", "2", "--out"])
        .arg(&out)
        .assert()
        .failure()
        .stderr(
            predicate::str::contains("column `a`")
                .and(predicate::str::contains("at least 10 frames")),
        );
}

#[test]
fn bad_arguments_are_rejected() {
    let dir = tempfile::tempdir().expect("tmp");
    let inp = dir.path().join("in.csv");
    let out = dir.path().join("out.csv");
    write_csv(&inp, 100.0, &[("a", vec![1.0; 50])]);
    for extra in [
        vec!["--cutoff-hz", "60"],
        vec!["--cutoff-hz", "six"],
        vec!["--cutoff-hz", "6", "--order", "9"],
        vec!["--cutoff-hz", "6", "--padtype", "zero"],
    ] {
        kinecon()
            .args(["filter", "--input"])
            .arg(&inp)
            .args(&extra)
            .arg("--out")
            .arg(&out)
            .assert()
            .failure();
    }
    // Nyquist named in the message.
    kinecon()
        .args(["filter", "--input"])
        .arg(&inp)
        .args(["--cutoff-hz", "60", "--out"])
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains("Nyquist"));
}

#[test]
fn auto_cutoff_runs_and_reports_per_channel() {
    let dir = tempfile::tempdir().expect("tmp");
    let inp = dir.path().join("in.csv");
    let out = dir.path().join("out.csv");
    let n = 1000;
    // 2 Hz sine plus a deterministic high-frequency "noise" pattern.
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / 100.0;
            (2.0 * std::f64::consts::PI * 2.0 * t).sin()
                + 0.01 * ((i * 7919 % 101) as f64 - 50.0) / 29.0
        })
        .collect();
    write_csv(&inp, 100.0, &[("a", x)]);
    kinecon()
        .args(["filter", "--input"])
        .arg(&inp)
        .args(["--cutoff-hz", "auto", "--out"])
        .arg(&out)
        .assert()
        .success()
        .stderr(predicate::str::contains("a: cutoff"));
    assert!(out.exists());
}
