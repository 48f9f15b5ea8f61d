//! `kinecon process` on the shared four-DOF benchmark (σ = 3 mm markers, tip force) against
//! its independent truth, plus the output layouts, settings and unit handling.
//!
//! Accuracy thresholds: measured with the default settings on 2026-12-12 (interior frames,
//! first and last 0.1 s left out): positions 2.35e-3, velocities 1.80e-2, accelerations
//! 0.465, reaction forces 0.514 N, torques 0.150 N·m, max |C| 7.4e-3; all frames: forces
//! 1.90 N, torques 0.68 N·m. The limits below leave a margin of about 1.5–2×.

use assert_cmd::Command;
use invdyn::ExternalForceSeries;
use pipeline::ExternalForcesExt;
use predicates::prelude::*;
use serde_json::Value;
use std::path::Path;

mod common;
use common::{bench, model_path, read_csv};

fn process(out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    common::process_bench(out, extra).assert()
}

fn report(out: &Path) -> Value {
    let text = std::fs::read_to_string(out.join("report.json")).expect("report.json");
    serde_json::from_str(&text).expect("json")
}

fn f(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{path:?} is not a number: {x}"))
}

#[test]
fn shared_benchmark_accuracy_against_truth() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path();
    let truth = bench("");
    process(out, &["--truth", truth.to_str().expect("utf-8 path")])
        .success()
        .stdout(predicate::str::contains("interior frames"))
        .stdout(predicate::str::contains("all frames"));
    let r = report(out);
    let a = &r["accuracy"];
    let ci = &a["corrected_interior"];
    let fi = &a["filtered_interior"];
    let ca = &a["corrected_all"];
    let fa = &a["filtered_all"];
    eprintln!(
        "accuracy: {}",
        serde_json::to_string_pretty(a).expect("json")
    );
    assert_eq!(ci["frames"], 181);
    assert_eq!(ca["frames"], 201);
    // Absolute limits (measured figures with margin).
    let limits = [
        ("position_rms", 5e-3),
        ("velocity_rms", 4e-2),
        ("acceleration_rms", 1.0),
        ("force_mean", 1.0),
        ("torque_mean", 0.3),
        ("max_constraint", 1.5e-2),
    ];
    for (k, lim) in limits {
        let v = f(ci, &[k]);
        assert!(v < lim, "corrected interior {k} = {v} ≥ {lim}");
    }
    assert!(f(ca, &["force_mean"]) < 3.0);
    assert!(f(ca, &["torque_mean"]) < 1.2);
    // Corrected beats filtered-only on every figure, interior and all frames.
    for (c, fo, what) in [(ci, fi, "interior"), (ca, fa, "all")] {
        for (k, _) in limits {
            let (vc, vf) = (f(c, &[k]), f(fo, &[k]));
            assert!(vc < vf, "{what} {k}: corrected {vc} ≥ filtered-only {vf}");
        }
    }
    // Every frame projected and solved.
    assert_eq!(r["summary"]["position_converged"], 201);
    assert_eq!(r["summary"]["dynamics_solved"], 201);
    assert!(f(&r, &["summary", "position_max_violation_after"]) < 1e-9);
}

/// frames.csv: one row a frame, frame 7 converged with its iterations and a small
/// equation-of-motion residual.
fn check_frames_csv(out: &std::path::Path) {
    let text = std::fs::read_to_string(out.join("frames.csv")).expect("frames.csv");
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let col = |name: &str| header.iter().position(|h| h == name).expect(name);
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.expect("row")).collect();
    assert_eq!(rows.len(), 201);
    assert_eq!(&rows[7][col("frame")], "7");
    assert_eq!(&rows[7][col("position_status")], "0", "0 = converged");
    assert!(rows[7][col("position_iterations")].parse::<u64>().is_ok());
    let eom: f64 = rows[7][col("dynamics_eom_residual")]
        .parse()
        .expect("residual");
    assert!(eom.is_finite() && eom < 1e-6, "{eom}");
}

#[test]
fn outputs_have_the_truth_layouts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path();
    process(out, &[])
        .success()
        .stdout(predicate::str::contains("sequence:"))
        .stdout(predicate::str::contains("smoother:"))
        .stdout(predicate::str::contains("metric:"))
        .stdout(predicate::str::contains("parameters:"));

    let (h_truth, _) = read_csv(&bench("truth_natural.csv"));
    let (h_loads_truth, _) = read_csv(&bench("truth_loads.csv"));
    for sub in ["", "filtered_only"] {
        let d = out.join(sub);
        let (h, rows) = read_csv(&d.join("kinematics.csv"));
        assert_eq!(h, h_truth, "{sub}/kinematics.csv header");
        assert_eq!(rows.len(), 201);
        assert!(rows.iter().flatten().all(|x| x.is_finite()));
        assert!(
            (rows[100][0] - 1.0).abs() < 1e-12,
            "time rebuilt from frame and rate"
        );
        let (h, rows) = read_csv(&d.join("joint_loads.csv"));
        assert_eq!(&h[..h_loads_truth.len()], &h_loads_truth[..]);
        assert_eq!(rows.len(), 201);
    }
    let trc = formats::trc::read(out.join("markers_corrected.trc")).expect("corrected TRC");
    assert_eq!(trc.n_frames, 201);
    assert_eq!(trc.units, formats::Units::Mm);
    assert_eq!(trc.labels.len(), 13);
    assert_eq!(trc.labels[4], "TIP");
    for name in [
        "trajectories",
        "segment_lengths",
        "reaction_forces",
        "joint_torques",
    ] {
        let svg =
            std::fs::read_to_string(out.join("plots").join(format!("{name}.svg"))).expect("plot");
        assert!(svg.starts_with("<svg"), "{name}.svg");
        assert!(svg.contains("corrected") && svg.contains("filtered only"));
    }
    let r = report(out);
    for key in [
        "kinecon",
        "inputs",
        "settings",
        "settings_origin",
        "resolved",
        "parameters",
        "gaps",
        "summary",
        "problem_frames",
        "frames",
        "smoothing",
        "timings_s",
        "outputs",
    ] {
        assert!(!r[key].is_null(), "report.json lacks {key}");
    }
    assert!(r["accuracy"].is_null());
    // every frame converged: no problem frames; the per-frame record, column by column
    assert_eq!(r["problem_frames"].as_array().map(|a| a.len()), Some(0));
    let fr = &r["frames"];
    assert_eq!(fr["frame"].as_array().map(|a| a.len()), Some(201));
    assert_eq!(fr["position"]["status"][7], "converged");
    assert!(fr["position"]["iterations"][7].as_u64().is_some());
    assert!(fr["ik"]["after"][7].as_f64().is_some_and(|v| v < 1e-10));
    assert!(fr["dynamics"]["equations_of_motion"][7]
        .as_f64()
        .is_some_and(|v| v < 1e-6));
    assert_eq!(fr["dynamics_filtered_only"]["status"][7], "solved");
    // and the same in frames.csv
    check_frames_csv(out);
    assert_eq!(
        r["parameters"]["lengths"].as_array().map(|a| a.len()),
        Some(4)
    );
    assert_eq!(r["inputs"]["forces"]["series"][0]["name"], "tip");
    assert_eq!(r["inputs"]["markers"]["units"], "mm");
    let stages: Vec<&str> = r["timings_s"]
        .as_array()
        .expect("timings")
        .iter()
        .filter_map(|t| t["stage"].as_str())
        .collect();
    assert!(stages.contains(&"inverse_dynamics") && stages.contains(&"write_outputs"));
}

#[test]
fn cutoff_and_order_select_butterworth_and_the_paper_sequence() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path();
    process(
        out,
        &[
            "--cutoff-hz",
            "6",
            "--order",
            "4",
            "--metric",
            "identity",
            "--parameters",
            "model",
            "--quiet",
        ],
    )
    .success()
    .stdout(predicate::str::contains("Butterworth order 4"))
    .stdout(predicate::str::contains("6 Hz"))
    .stdout(predicate::str::contains("filter_then_project"))
    .stdout(predicate::str::contains("identity"));
    let r = report(out);
    assert_eq!(r["settings"]["smoother"]["kind"], "butterworth");
    assert_eq!(r["settings"]["sequence"], "filter_then_project");
    assert_eq!(r["settings"]["projection"]["metric"]["kind"], "identity");
    assert_eq!(r["settings"]["parameters"], "model");
    assert_eq!(r["parameters"]["source"], "model");
    assert_eq!(
        f(&r, &["resolved", "smoother", "cutoff_hz_chosen", "median"]),
        6.0
    );

    // An explicit sequence wins over the paper's default.
    let out2 = dir.path().join("b");
    process(
        &out2,
        &["--cutoff-hz", "auto", "--sequence", "project_then_smooth"],
    )
    .success();
    let r2 = report(&out2);
    assert_eq!(r2["settings"]["sequence"], "project_then_smooth");
    assert_eq!(r2["resolved"]["smoother"]["cutoff_requested"], "auto");
    assert!(f(&r2, &["resolved", "smoother", "cutoff_hz_chosen", "max"]) > 0.0);

    // Without the options: the library defaults.
    let out3 = dir.path().join("c");
    process(&out3, &[]).success();
    let defaults = serde_json::to_value(pipeline::ProcessSettings::default()).expect("json");
    assert_eq!(report(&out3)["settings"], defaults);
}

#[test]
fn settings_file_reproduces_a_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let a = dir.path().join("a");
    process(&a, &["--cutoff-hz", "8", "--metric", "unit"]).success();
    let ra = report(&a);
    // The report itself, or just its settings object, can be given back.
    let settings = dir.path().join("settings.json");
    std::fs::write(
        &settings,
        serde_json::to_string_pretty(&ra["settings"]).expect("json"),
    )
    .expect("write");
    for (name, file) in [("b", settings.clone()), ("c", a.join("report.json"))] {
        let b = dir.path().join(name);
        process(&b, &["--settings", file.to_str().expect("utf-8")]).success();
        let rb = report(&b);
        assert_eq!(rb["settings"], ra["settings"], "{name}");
        let (_, ka) = read_csv(&a.join("kinematics.csv"));
        let (_, kb) = read_csv(&b.join("kinematics.csv"));
        assert_eq!(ka, kb, "{name}");
    }
    // A partial file: the rest are defaults; command-line options override it.
    std::fs::write(&settings, r#"{"parameters": "model"}"#).expect("write");
    let d = dir.path().join("d");
    process(
        &d,
        &[
            "--settings",
            settings.to_str().expect("utf-8"),
            "--metric",
            "mass",
        ],
    )
    .success();
    let rd = report(&d);
    assert_eq!(rd["settings"]["parameters"], "model");
    assert_eq!(rd["settings"]["projection"]["metric"]["kind"], "mass");
    assert_eq!(
        rd["settings"]["smoother"],
        serde_json::to_value(pipeline::ProcessSettings::default()).expect("json")["smoother"]
    );
}

#[test]
fn marker_units_are_read_from_the_header() {
    // The same trial in metres gives the same kinematics.
    let dir = tempfile::tempdir().expect("tempdir");
    let trial = formats::trc::read(bench("markers_noisy_3mm.trc")).expect("trc");
    let m = trial.in_metres();
    let trc_m = dir.path().join("markers_m.trc");
    formats::trc::write(&trc_m, &m).expect("write");
    let a = dir.path().join("mm");
    let b = dir.path().join("m");
    process(&a, &[]).success();
    Command::cargo_bin("kinecon")
        .expect("binary")
        .arg("process")
        .arg("--model")
        .arg(model_path())
        .arg("--markers")
        .arg(&trc_m)
        .arg("--forces")
        .arg(bench("external_forces.mot"))
        .arg("--out")
        .arg(&b)
        .assert()
        .success()
        .stdout(predicate::str::contains("units m → m"));
    let (_, ka) = read_csv(&a.join("kinematics.csv"));
    let (_, kb) = read_csv(&b.join("kinematics.csv"));
    let worst = ka
        .iter()
        .flatten()
        .zip(kb.iter().flatten())
        .map(|(x, y)| (x - y).abs() / x.abs().max(1.0))
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "mm vs m: {worst}");
    // The corrected markers keep the input's units.
    let t = formats::trc::read(b.join("markers_corrected.trc")).expect("trc");
    assert_eq!(t.units, formats::Units::M);
}

#[test]
fn time_is_rebuilt_from_the_first_frame_number() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut trial = formats::trc::read(bench("markers_noisy_3mm.trc")).expect("trc");
    trial.first_frame = 11;
    let p = dir.path().join("late.trc");
    formats::trc::write(&p, &trial).expect("write");
    let out = dir.path().join("out");
    Command::cargo_bin("kinecon")
        .expect("binary")
        .arg("process")
        .arg("--model")
        .arg(model_path())
        .arg("--markers")
        .arg(&p)
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stderr(predicate::str::contains("taken as zero"));
    let (_, k) = read_csv(&out.join("kinematics.csv"));
    assert!((k[0][0] - 0.1).abs() < 1e-12, "first time {}", k[0][0]);
    let r = report(&out);
    assert_eq!(r["inputs"]["forces"]["source"], "none");
}

#[test]
fn c3d_markers_are_matched_by_name() {
    // A real C3D does not carry the four-DOF markers: the error lists what is missing.
    let c3d = bench("../../data/real/opensim-core/walking2.c3d");
    if !c3d.exists() {
        eprintln!("skipped: {} not found", c3d.display());
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    Command::cargo_bin("kinecon")
        .expect("binary")
        .arg("process")
        .arg("--model")
        .arg(model_path())
        .arg("--markers")
        .arg(&c3d)
        .arg("--out")
        .arg(dir.path())
        .assert()
        .failure()
        .stderr(predicate::str::contains("walking2.c3d"))
        .stderr(predicate::str::contains("TIP"))
        .stderr(predicate::str::contains("B4_V"))
        .stderr(predicate::str::contains("panicked").not());
}

#[test]
fn force_platform_columns_map_through_the_model_forces() {
    // A C3D's platforms come as `fp<k>_…` columns: a model force named `fp1` takes them.
    let text = std::fs::read_to_string(model_path())
        .expect("model")
        .replace("\"name\": \"tip\"", "\"name\": \"fp1\"");
    let m = natcoord::Model::from_json_str(&text, "fp_model").expect("model");
    let time = vec![0.0, 0.01, 0.02];
    let mut labels = vec!["time".to_string()];
    let mut columns = vec![time.clone()];
    for (s, v) in [
        ("vx", 1.0),
        ("vy", 2.0),
        ("vz", 3.0),
        ("px", 0.4),
        ("py", 0.0),
        ("pz", -0.85),
        ("torque_x", 0.0),
        ("torque_y", 0.0),
        ("torque_z", 0.5),
    ] {
        labels.push(format!("fp1_{s}"));
        columns.push(vec![v; 3]);
    }
    let table = formats::Table::new(labels, columns).expect("table");
    let series = ExternalForceSeries::from_table(&m, &table, "platforms").expect("forces");
    assert_eq!(series.len(), 1);
    assert_eq!(series[0].name, "fp1");
    assert_eq!(series[0].body, 3);
    assert_eq!(series[0].force[1], [1.0, 2.0, 3.0]);
    assert_eq!(series[0].torque[2], [0.0, 0.0, 0.5]);
    // The shared MOT has `tip_…` columns only: the error names the missing ones.
    let mot = formats::mot::read(bench("external_forces.mot")).expect("mot");
    let e = ExternalForceSeries::from_table(&m, &mot, "external_forces.mot")
        .expect_err("no fp1 columns");
    assert!(e.to_string().contains("fp1_vx"), "{e}");
}
