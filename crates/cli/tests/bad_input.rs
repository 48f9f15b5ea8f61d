//! Bad input to `kinecon process`: a clear error (file, line, what is missing), a non-zero
//! exit and never a panic; gaps filled or flagged; inputs never modified.

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

mod common;
use common::{bench, model_path};

/// `kinecon process` with the given files (None = the shared defaults).
fn process(
    model_p: &Path,
    markers: &Path,
    forces: Option<&Path>,
    out: &Path,
    extra: &[&str],
) -> assert_cmd::assert::Assert {
    let mut c = Command::cargo_bin("kinecon").expect("binary");
    c.arg("process")
        .arg("--model")
        .arg(model_p)
        .arg("--markers")
        .arg(markers)
        .arg("--out")
        .arg(out);
    if let Some(f) = forces {
        c.arg("--forces").arg(f);
    }
    c.args(extra).assert()
}

fn fails_cleanly(a: assert_cmd::assert::Assert) -> assert_cmd::assert::Assert {
    a.failure()
        .code(1)
        .stderr(predicate::str::starts_with("error:"))
        .stderr(predicate::str::contains("panicked").not())
}

fn noisy() -> PathBuf {
    bench("markers_noisy_3mm.trc")
}

#[test]
fn missing_files_are_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let nope = dir.path().join("no_such_markers.trc");
    fails_cleanly(process(&model_path(), &nope, None, &out, &[]))
        .stderr(predicate::str::contains("no_such_markers.trc"));
    let nope = dir.path().join("no_such_model.json");
    fails_cleanly(process(&nope, &noisy(), None, &out, &[]))
        .stderr(predicate::str::contains("no_such_model.json"));
    let nope = dir.path().join("no_such_forces.mot");
    fails_cleanly(process(&model_path(), &noisy(), Some(&nope), &out, &[]))
        .stderr(predicate::str::contains("no_such_forces.mot"));
    let nope = dir.path().join("no_such_settings.json");
    fails_cleanly(process(
        &model_path(),
        &noisy(),
        None,
        &out,
        &["--settings", nope.to_str().expect("utf-8")],
    ))
    .stderr(predicate::str::contains("no_such_settings.json"));
    let nope = dir.path().join("no_truth_here");
    fails_cleanly(process(
        &model_path(),
        &noisy(),
        None,
        &out,
        &["--truth", nope.to_str().expect("utf-8")],
    ))
    .stderr(predicate::str::contains("no_truth_here"));
    let wrong = dir.path().join("markers.xyz");
    std::fs::write(&wrong, "x").expect("write");
    fails_cleanly(process(&model_path(), &wrong, None, &out, &[]))
        .stderr(predicate::str::contains("markers.xyz"));
}

#[test]
fn malformed_trc_field_names_file_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(noisy()).expect("trc");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // The data row of frame 20.
    let idx = lines
        .iter()
        .position(|l| l.starts_with("20\t"))
        .expect("frame 20");
    let mut fields: Vec<String> = lines[idx].split('\t').map(String::from).collect();
    fields[5] = "12.3abc".into();
    lines[idx] = fields.join("\t");
    let bad = dir.path().join("bad_field.trc");
    std::fs::write(&bad, lines.join("\n") + "\n").expect("write");
    fails_cleanly(process(
        &model_path(),
        &bad,
        None,
        &dir.path().join("out"),
        &[],
    ))
    .stderr(predicate::str::contains("bad_field.trc"))
    .stderr(predicate::str::contains(format!("line {}", idx + 1)))
    .stderr(predicate::str::contains("12.3abc"));
}

#[test]
fn malformed_mot_field_names_file_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(bench("external_forces.mot")).expect("mot");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let idx = lines.len() - 3;
    let mut fields: Vec<String> = lines[idx].split('\t').map(String::from).collect();
    fields[2] = "oops".into();
    lines[idx] = fields.join("\t");
    let bad = dir.path().join("bad_forces.mot");
    std::fs::write(&bad, lines.join("\n") + "\n").expect("write");
    fails_cleanly(process(
        &model_path(),
        &noisy(),
        Some(&bad),
        &dir.path().join("out"),
        &[],
    ))
    .stderr(predicate::str::contains("bad_forces.mot"))
    .stderr(predicate::str::contains(format!("line {}", idx + 1)));
}

#[test]
fn forces_without_the_model_force_columns_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(bench("external_forces.mot")).expect("mot");
    let renamed = text.replace("tip_", "toe_");
    let bad = dir.path().join("other_forces.mot");
    std::fs::write(&bad, renamed).expect("write");
    fails_cleanly(process(
        &model_path(),
        &noisy(),
        Some(&bad),
        &dir.path().join("out"),
        &[],
    ))
    .stderr(predicate::str::contains("other_forces.mot"))
    .stderr(predicate::str::contains("tip_vx"));
}

#[test]
fn missing_markers_are_listed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let t = formats::trc::read(noisy()).expect("trc");
    // Drop TIP and B4_V.
    let keep: Vec<usize> = (0..t.n_markers())
        .filter(|&m| t.labels[m] != "TIP" && t.labels[m] != "B4_V")
        .collect();
    let cut = formats::MarkerTrial {
        labels: keep.iter().map(|&m| t.labels[m].clone()).collect(),
        positions: (0..t.n_frames)
            .flat_map(|k| keep.iter().map(move |&m| (k, m)))
            .map(|(k, m)| t.get(k, m))
            .collect(),
        ..t.clone()
    };
    let p = dir.path().join("eleven.trc");
    formats::trc::write(&p, &cut).expect("write");
    fails_cleanly(process(
        &model_path(),
        &p,
        None,
        &dir.path().join("out"),
        &[],
    ))
    .stderr(predicate::str::contains("eleven.trc"))
    .stderr(predicate::str::contains("TIP, B4_V"));
}

#[test]
fn invalid_model_json_names_file_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(model_path()).expect("model");
    // A syntax error on line 5.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[4] = "    { \"name\": \"B1\" ,, ".into();
    let bad = dir.path().join("broken_model.json");
    std::fs::write(&bad, lines.join("\n")).expect("write");
    fails_cleanly(process(&bad, &noisy(), None, &dir.path().join("out"), &[]))
        .stderr(predicate::str::contains("broken_model.json"))
        .stderr(predicate::str::contains("line 5"));
    // Well-formed JSON, but a joint names an unknown body.
    let bad2 = dir.path().join("unknown_body.json");
    std::fs::write(
        &bad2,
        text.replace("\"child\": \"B3\"", "\"child\": \"B9\""),
    )
    .expect("write");
    fails_cleanly(process(&bad2, &noisy(), None, &dir.path().join("out"), &[]))
        .stderr(predicate::str::contains("unknown_body.json"))
        .stderr(predicate::str::contains("B9"));
}

#[test]
fn invalid_settings_name_file_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = dir.path().join("settings.json");
    std::fs::write(&s, "{\n  \"sequence\": \"sideways\"\n}\n").expect("write");
    fails_cleanly(process(
        &model_path(),
        &noisy(),
        None,
        &dir.path().join("out"),
        &["--settings", s.to_str().expect("utf-8")],
    ))
    .stderr(predicate::str::contains("settings.json"))
    .stderr(predicate::str::contains("line 2"));
    std::fs::write(&s, "{\"sequense\": \"project_then_smooth\"}").expect("write");
    fails_cleanly(process(
        &model_path(),
        &noisy(),
        None,
        &dir.path().join("out"),
        &["--settings", s.to_str().expect("utf-8")],
    ))
    .stderr(predicate::str::contains("unknown setting(s) sequense"));
    // Out-of-range values.
    fails_cleanly(process(
        &model_path(),
        &noisy(),
        None,
        &dir.path().join("out"),
        &["--order", "12"],
    ))
    .stderr(predicate::str::contains("invalid settings"));
    // (a negative number needs `=`: `--end-blend-s -0.1` is a usage error of its own)
    for (arg, says) in [
        (
            "--end-blend-weight=1.5",
            "end_blend_weight must be between 0 and 1",
        ),
        ("--end-blend-s=-0.1", "end_blend_s must be a finite number"),
    ] {
        fails_cleanly(process(
            &model_path(),
            &noisy(),
            None,
            &dir.path().join("out"),
            &[arg],
        ))
        .stderr(predicate::str::contains(says));
    }
}

#[test]
fn too_few_frames_says_how_many_are_needed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let t = formats::trc::read(noisy()).expect("trc");
    let short = |frames: usize| {
        let p = dir.path().join(format!("short{frames}.trc"));
        let s = formats::MarkerTrial {
            n_frames: frames,
            positions: t.positions[..frames * t.n_markers()].to_vec(),
            ..t.clone()
        };
        formats::trc::write(&p, &s).expect("write");
        p
    };
    // Butterworth order 4 with SciPy's padding needs 3·(4+1)+1 = 16 frames.
    let p = short(12);
    fails_cleanly(process(
        &model_path(),
        &p,
        None,
        &dir.path().join("out"),
        &["--cutoff-hz", "6"],
    ))
    .stderr(predicate::str::contains("short12.trc"))
    .stderr(predicate::str::contains("12 frames; 16 are needed"));
    // The default smoother needs fewer, but not 3.
    let p = short(3);
    fails_cleanly(process(
        &model_path(),
        &p,
        None,
        &dir.path().join("out"),
        &[],
    ))
    .stderr(predicate::str::contains("3 frames;"))
    .stderr(predicate::str::contains("are needed"));
}

fn report(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("report"))
        .expect("json")
}

/// `p` written again to `p2` with `NaN` in the fields of marker `tip` at frames 52 and 53
/// (instead of empty fields).
fn write_nan_gap(p: &Path, p2: &Path, tip: usize) {
    let text = std::fs::read_to_string(p).expect("read");
    let idx_line = |lines: &[String], frame: usize| {
        lines
            .iter()
            .position(|l| l.starts_with(&format!("{frame}\t")))
            .expect("row")
    };
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for frame in [52usize, 53] {
        let i = idx_line(&lines, frame);
        let mut f: Vec<String> = lines[i].split('\t').map(String::from).collect();
        for c in 0..3 {
            f[2 + 3 * tip + c] = "NaN".into();
        }
        lines[i] = f.join("\t");
    }
    std::fs::write(p2, lines.join("\n") + "\n").expect("write");
}

#[test]
fn gaps_are_filled_or_flagged_and_the_rest_is_processed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut t = formats::trc::read(noisy()).expect("trc");
    let nm = t.n_markers();
    let tip = t.marker_index("TIP").expect("TIP");
    let b2u = t.marker_index("B2_U").expect("B2_U");
    let b2v = t.marker_index("B2_V").expect("B2_V");
    // A short gap (6 frames) of TIP: filled.
    for k in 50..56 {
        t.positions[k * nm + tip] = [f64::NAN; 3];
    }
    // A long gap (31 frames) of two markers of B2: B2 has fewer than three markers left.
    for k in 100..131 {
        t.positions[k * nm + b2u] = [f64::NAN; 3];
        t.positions[k * nm + b2v] = [f64::NAN; 3];
    }
    let p = dir.path().join("gappy.trc");
    formats::trc::write(&p, &t).expect("write");
    // The same with `NaN` written out instead of empty fields for one marker.
    let p2 = dir.path().join("gappy_nan.trc");
    write_nan_gap(&p, &p2, tip);

    for (name, input) in [("empty", &p), ("nan", &p2)] {
        let out = dir.path().join(name);
        process(
            &model_path(),
            input,
            Some(&bench("external_forces.mot")),
            &out,
            &[],
        )
        .success()
        .stdout(predicate::str::contains("31 frame(s) flagged"));
        let r = report(&out);
        let gaps = r["gaps"]["markers"].as_array().expect("gaps");
        let g = |m: &str| {
            gaps.iter()
                .find(|g| g["marker"] == m)
                .unwrap_or_else(|| panic!("{m}"))
                .clone()
        };
        assert_eq!(g("TIP")["filled_frames"], 6, "{name}");
        assert_eq!(g("TIP")["missing_frames"], 0, "{name}");
        assert_eq!(g("B2_U")["missing_frames"], 31, "{name}");
        assert_eq!(r["gaps"]["max_gap_frames"], 10);
        let flagged: Vec<u64> = r["gaps"]["flagged_frames"]
            .as_array()
            .expect("flagged")
            .iter()
            .filter_map(|v| v.as_u64())
            .collect();
        assert_eq!(flagged, (100..131).collect::<Vec<u64>>(), "{name}");
        assert_eq!(r["frames"]["flagged"][110], true);
        assert_eq!(r["frames"]["flagged"][99], false);
        // flagged frames are listed among the problem frames, with their record
        let problems = r["problem_frames"].as_array().expect("problem frames");
        let f110 = problems
            .iter()
            .find(|f| f["frame"] == 110)
            .expect("frame 110");
        assert_eq!(f110["flagged"], true);
        let frames_csv = std::fs::read_to_string(out.join("frames.csv")).expect("frames.csv");
        let line110 = frames_csv.lines().nth(111).expect("row of frame 110");
        assert!(
            line110.starts_with("110,") && line110.split(',').nth(2) == Some("1"),
            "{line110}"
        );
        // Flagged frames are empty in the outputs, the others complete.
        for f in [
            "kinematics.csv",
            "joint_loads.csv",
            "filtered_only/kinematics.csv",
        ] {
            let text = std::fs::read_to_string(out.join(f)).expect("csv");
            let rows: Vec<&str> = text.lines().skip(1).collect();
            assert_eq!(rows.len(), 201);
            for (k, row) in rows.iter().enumerate() {
                let fields: Vec<&str> = row.split(',').collect();
                let empty = fields[1..].iter().all(|x| x.is_empty());
                let full = fields
                    .iter()
                    .all(|x| x.parse::<f64>().is_ok_and(|v| v.is_finite()));
                if (100..131).contains(&k) {
                    assert!(empty, "{name} {f} frame {k} should be empty: {row}");
                } else {
                    assert!(full, "{name} {f} frame {k} should be complete");
                }
            }
        }
        let trc = formats::trc::read(out.join("markers_corrected.trc")).expect("trc");
        assert!(!trc.is_present(110, 0) && trc.is_present(99, 0) && trc.is_present(131, 0));
    }

    // A longer maximum fills the long gap too.
    let out = dir.path().join("long");
    process(&model_path(), &p, None, &out, &["--max-gap-frames", "40"])
        .success()
        .stdout(predicate::str::contains("0 frame(s) flagged"));
    assert_eq!(report(&out)["gaps"]["max_gap_frames"], 40);
}

fn digest(p: &Path) -> Vec<u8> {
    std::fs::read(p).expect("read")
}

#[test]
fn inputs_are_never_modified_or_overwritten() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Inputs copied into the output directory itself: the folder is replaced as a whole,
    // so the run is refused before anything is written.
    let out = dir.path().join("run");
    std::fs::create_dir_all(&out).expect("mkdir");
    let m = out.join("model.json");
    std::fs::copy(model_path(), &m).expect("copy");
    let trc = out.join("markers.trc");
    std::fs::copy(noisy(), &trc).expect("copy");
    let mot = out.join("forces.mot");
    std::fs::copy(bench("external_forces.mot"), &mot).expect("copy");
    let before: Vec<Vec<u8>> = [&m, &trc, &mot].iter().map(|p| digest(p)).collect();
    fails_cleanly(process(&m, &trc, Some(&mot), &out, &[]))
        .stderr(predicate::str::contains("lies inside --out"))
        .stderr(predicate::str::contains("model.json"));
    let after: Vec<Vec<u8>> = [&m, &trc, &mot].iter().map(|p| digest(p)).collect();
    assert_eq!(before, after);
    assert!(!out.join("kinematics.csv").exists());

    // A model file that sits where report.json would go is refused, not replaced.
    let out2 = dir.path().join("run2");
    std::fs::create_dir_all(&out2).expect("mkdir");
    let m2 = out2.join("report.json");
    std::fs::copy(model_path(), &m2).expect("copy");
    let before = digest(&m2);
    fails_cleanly(process(&m2, &trc, None, &out2, &[]))
        .stderr(predicate::str::contains("refusing to overwrite an input"));
    assert_eq!(digest(&m2), before);
    // No temporary files are left behind.
    for e in std::fs::read_dir(&out2).expect("dir").flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".tmp"), "left {name}");
    }
}
