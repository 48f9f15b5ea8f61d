//! `kinecon synth` against the independent shared truth of `shared/bench/four_dof`.

use predicates::prelude::*;
use std::path::Path;

mod common;
use common::{bench, kinecon, read_csv_strict as read_csv};

fn synth(out: &Path, extra: &[&str]) {
    kinecon()
        .arg("synth")
        .arg("--out")
        .arg(out)
        .args(extra)
        .assert()
        .success();
}

/// (header lines, rows) of a TRC file; rows are Frame#, Time, coordinates.
fn read_trc(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).expect("trc");
    let header = text.lines().take(5).map(String::from).collect();
    let rows = text
        .lines()
        .skip(5)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split('\t')
                .map(|x| x.trim().parse().expect("num"))
                .collect()
        })
        .collect();
    (header, rows)
}

/// (header lines up to `endheader` without the first (file name), labels, rows) of a MOT.
fn read_mot(path: &Path) -> (Vec<String>, Vec<String>, Vec<Vec<f64>>) {
    let m = testkit::read_mot_file(path);
    (m.header, m.labels, m.rows)
}

/// max |a − b| over all cells, checking shapes.
fn max_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    assert_eq!(a.len(), b.len(), "row count");
    let mut w = 0.0f64;
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.len(), y.len(), "column count");
        for (p, q) in x.iter().zip(y) {
            w = w.max((p - q).abs());
        }
    }
    w
}

#[test]
fn synth_without_noise_reproduces_the_shared_truth() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("out");
    synth(&out, &["--noise-mm", "0"]);

    for (name, tol) in [
        ("truth_natural.csv", 1e-10),
        ("truth_joints.csv", 1e-10),
        ("truth_loads.csv", 1e-6),
    ] {
        let (h, rows) = read_csv(&out.join(name));
        let (h0, rows0) = read_csv(&bench(name));
        assert_eq!(h, h0, "{name} header");
        let d = max_diff(&rows, &rows0);
        assert!(d <= tol, "{name}: max diff {d:e}");
    }

    let (h, rows) = read_trc(&out.join("markers_true.trc"));
    let (h0, rows0) = read_trc(&bench("markers_true.trc"));
    assert_eq!(h[1..], h0[1..], "TRC header");
    assert_eq!(
        h[0].split('\t').take(3).collect::<Vec<_>>(),
        ["PathFileType", "4", "(X/Y/Z)"]
    );
    let d = max_diff(&rows, &rows0);
    assert!(d <= 1e-6, "markers_true.trc: max diff {d:e} mm");
    // Without noise the noisy file is the true one (apart from the name on the first line).
    let body = |name: &str| {
        let t = std::fs::read_to_string(out.join(name)).expect("trc");
        t.split_once('\n').expect("lines").1.to_string()
    };
    assert_eq!(body("markers_noisy.trc"), body("markers_true.trc"));

    let (h, l, rows) = read_mot(&out.join("external_forces.mot"));
    let (h0, l0, rows0) = read_mot(&bench("external_forces.mot"));
    assert_eq!((h, l), (h0, l0), "MOT header and labels");
    let d = max_diff(&rows, &rows0);
    assert!(d <= 1e-12, "external_forces.mot: max diff {d:e}");
}

#[test]
fn same_seed_same_noise_and_noise_has_the_requested_sigma() {
    let dir = tempfile::tempdir().expect("tmp");
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    synth(&a, &[]);
    synth(&b, &["--seed", "20261212", "--noise-mm", "3"]);
    synth(&c, &["--seed", "1"]);
    let noisy = |d: &Path| std::fs::read(d.join("markers_noisy.trc")).expect("noisy");
    assert_eq!(noisy(&a), noisy(&b));
    assert_ne!(noisy(&a), noisy(&c));

    let (_, t) = read_trc(&a.join("markers_true.trc"));
    let (_, n) = read_trc(&a.join("markers_noisy.trc"));
    let mut d = Vec::new();
    for (rt, rn) in t.iter().zip(&n) {
        assert_eq!(rt[..2], rn[..2], "frame and time");
        d.extend(rt[2..].iter().zip(&rn[2..]).map(|(x, y)| y - x));
    }
    let k = d.len() as f64; // 201 × 13 × 3 = 7839
    assert_eq!(d.len(), 7839);
    let mean = d.iter().sum::<f64>() / k;
    let std = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k - 1.0)).sqrt();
    // 5 standard errors: σ/√k ≈ 0.034 mm for the mean, σ/√(2k) ≈ 0.024 mm for the std.
    assert!(mean.abs() < 5.0 * 3.0 / k.sqrt(), "mean {mean} mm");
    assert!(
        (std - 3.0).abs() < 5.0 * 3.0 / (2.0 * k).sqrt(),
        "std {std} mm"
    );
}

#[test]
fn motion_file_rate_and_duration_give_other_trials() {
    let dir = tempfile::tempdir().expect("tmp");
    let motion = dir.path().join("motion.json");
    std::fs::write(&motion, r#"{"amp_deg": [0, 0, 0, 0], "rate_hz": 25}"#).expect("write");
    let out = dir.path().join("out");
    synth(
        &out,
        &[
            "--motion",
            motion.to_str().expect("utf8"),
            "--duration",
            "1",
            "--noise-mm",
            "0",
        ],
    );
    let (h, rows) = read_trc(&out.join("markers_true.trc"));
    assert_eq!(
        h[2].split('\t').take(3).collect::<Vec<_>>(),
        ["25", "25", "26"]
    );
    assert_eq!(rows.len(), 26);
    let (_, j) = read_csv(&out.join("truth_joints.csv"));
    assert_eq!(j.len(), 26);
    // Pure ramp: the last frame is at t = 1 s with q = Δ of the SPEC motion (given in
    // truth.json) and zero rate.
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(bench("truth.json")).expect("json"))
            .expect("json");
    let last = &j[25];
    assert_eq!(last[0], 1.0);
    for k in 0..4 {
        let delta = truth["parameters"]["motion"]["delta_deg"][k]
            .as_f64()
            .expect("num");
        assert!((last[1 + k] - delta.to_radians()).abs() < 1e-12);
        assert!(last[5 + k].abs() < 1e-12);
    }
    // --rate overrides the motion file.
    let out2 = dir.path().join("out2");
    synth(
        &out2,
        &["--motion", motion.to_str().expect("utf8"), "--rate", "10"],
    );
    let (_, j) = read_csv(&out2.join("truth_natural.csv"));
    assert_eq!(j.len(), 21);
}

#[test]
fn bad_arguments_fail_with_a_message() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = dir.path().join("out");
    kinecon()
        .args(["synth", "--noise-mm", "-1", "--out"])
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains("noise"));
    kinecon()
        .args(["synth", "--rate", "0", "--out"])
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains("rate_hz"));
    let motion = dir.path().join("bad.json");
    std::fs::write(&motion, "{\n  \"amplitude\": [1, 2, 3, 4]\n}").expect("write");
    kinecon()
        .args(["synth", "--motion"])
        .arg(&motion)
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains("bad.json").and(predicate::str::contains("line 2")));
    kinecon()
        .args(["synth", "--motion", "/nonexistent/m.json", "--out"])
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains("cannot read motion file"));
    assert!(!out.exists(), "nothing is written on error");
}
