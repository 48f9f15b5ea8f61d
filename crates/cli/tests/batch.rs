//! Issue 24 §2: `kinecon batch --manifest trials.csv --out DIR`. Three synthetic four-DOF
//! trials (`kinecon synth`, three noise seeds) and one broken row: the good trials' folders
//! are exactly what `kinecon process` writes for them alone, the broken one is recorded with
//! its message while the others go on, summary.csv holds a row per trial (frame counts as the
//! TRC headers state them), a re-run skips the complete sets and redoes an incomplete one,
//! and a bad manifest is refused before any trial runs, naming its line and column. A row
//! with a template runs `kinecon gait` (subject01: calibrate + process).

#![allow(clippy::unwrap_used)]

mod common;

use common::{kinecon, shared};
use std::path::{Path, PathBuf};

fn synth(dir: &Path, seed: u32) -> PathBuf {
    let d = dir.join(format!("t{seed}"));
    kinecon()
        .args([
            "synth",
            "--noise-mm",
            "3",
            "--seed",
            &seed.to_string(),
            "--out",
        ])
        .arg(&d)
        .assert()
        .success();
    d
}

fn summary(out: &Path) -> Vec<Vec<String>> {
    let mut rdr = csv::Reader::from_path(out.join("summary.csv")).unwrap();
    let h: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        h,
        [
            "name",
            "status",
            "frames",
            "position_converged",
            "dynamics_solved",
            "flagged_frames",
            "residual_rms_n",
            "wall_s",
            "message"
        ]
    );
    rdr.records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect()
}

/// NumFrames of a TRC header (its third line, third field).
fn trc_frames(p: &Path) -> String {
    let text = std::fs::read_to_string(p).unwrap();
    text.lines()
        .nth(2)
        .unwrap()
        .split('\t')
        .nth(2)
        .unwrap()
        .to_string()
}

#[test]
fn a_manifest_of_trials_runs_as_kinecon_process_runs_each() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    for s in [1, 2, 3] {
        synth(dir, s);
    }
    std::fs::copy(common::model_path(), dir.join("model.json")).unwrap();
    // relative paths, relative to the manifest's folder; a settings override (order) by
    // its CLI name; row c's force file does not exist
    std::fs::write(
        dir.join("trials.csv"),
        "name,model,markers,forces,cutoff-hz,no_plots\n\
         a,model.json,t1/markers_noisy.trc,t1/external_forces.mot,,true\n\
         b,model.json,t2/markers_noisy.trc,t2/external_forces.mot,6,true\n\
         c,model.json,t3/markers_noisy.trc,t3/missing.mot,,true\n\
         d,model.json,t3/markers_noisy.trc,t3/external_forces.mot,,true\n",
    )
    .unwrap();
    let out = dir.join("out");
    let run = kinecon()
        .args(["batch", "--jobs", "2", "--manifest"])
        .arg(dir.join("trials.csv"))
        .arg("--out")
        .arg(&out)
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&run.get_output().stderr).to_string();
    assert!(err.contains("1 of 4 trials failed"), "{err}");
    let rows = summary(&out);
    let status: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r[0].as_str(), r[1].as_str()))
        .collect();
    assert_eq!(
        status,
        [("a", "ok"), ("b", "ok"), ("c", "failed"), ("d", "ok")]
    );
    assert!(rows[2][8].contains("missing.mot"), "{:?}", rows[2]);
    for (r, t) in rows.iter().zip(["t1", "t2", "t3", "t3"]) {
        if r[1] == "ok" {
            let frames = trc_frames(&dir.join(t).join("markers_noisy.trc"));
            assert_eq!((&r[2], &r[3], &r[4]), (&frames, &frames, &frames), "{r:?}");
        }
    }
    // each good trial's folder is what `kinecon process` alone writes for it
    for (name, t, extra) in [("a", "t1", None), ("b", "t2", Some("6"))] {
        let alone = dir.join(format!("alone_{name}"));
        let mut cmd = kinecon();
        cmd.args(["process", "--quiet", "--no-plots", "--model"])
            .arg(dir.join("model.json"))
            .arg("--markers")
            .arg(dir.join(t).join("markers_noisy.trc"))
            .arg("--forces")
            .arg(dir.join(t).join("external_forces.mot"));
        if let Some(c) = extra {
            cmd.args(["--cutoff-hz", c]);
        }
        cmd.arg("--out").arg(&alone).assert().success();
        for f in ["joint_loads.csv", "kinematics.csv"] {
            let (x, y) = (
                std::fs::read(out.join(name).join(f)).unwrap(),
                std::fs::read(alone.join(f)).unwrap(),
            );
            assert!(x == y, "{name}/{f} differs from `kinecon process`'s");
        }
    }
    // a re-run skips the complete sets; a set made incomplete (its marker gone) is redone
    std::fs::remove_file(out.join("b").join(".kinecon-set.json")).unwrap();
    std::fs::remove_dir_all(out.join("b")).unwrap();
    kinecon()
        .args(["batch", "--quiet", "--manifest"])
        .arg(dir.join("trials.csv"))
        .arg("--out")
        .arg(&out)
        .assert()
        .failure();
    let again: Vec<(String, String)> = summary(&out)
        .into_iter()
        .map(|r| (r[0].clone(), r[1].clone()))
        .collect();
    let want = [
        ("a", "skipped"),
        ("b", "ok"),
        ("c", "failed"),
        ("d", "skipped"),
    ];
    assert_eq!(
        again,
        want.map(|(a, b)| (a.to_string(), b.to_string())).to_vec()
    );
}

#[test]
fn a_bad_manifest_is_refused_before_any_trial_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    synth(dir, 1);
    std::fs::copy(common::model_path(), dir.join("model.json")).unwrap();
    let good = "a,model.json,t1/markers_noisy.trc";
    for (text, words) in [
        (
            format!("name,model,markers,bogus\n{good},1\n"),
            "line 2: the column bogus is neither",
        ),
        (
            format!("name,model,markers\n{good}\n{good}\n"),
            "line 3: the name a is used twice",
        ),
        (
            format!("name,model,markers,cutoff_hz\n{good},abc\n"),
            "line 2: invalid value 'abc'",
        ),
        (
            "name,markers\na,t1/markers_noisy.trc\n".to_string(),
            "line 2: no model (or template)",
        ),
        (
            format!("name,model,markers\n../x,model.json,t1/markers_noisy.trc\n{good}\n"),
            "line 2: name `../x`",
        ),
        (
            format!("name,model,markers,out\n{good},elsewhere\n"),
            "line 2: the column out is set by the batch itself",
        ),
        (
            "model,markers\nmodel.json,t1/markers_noisy.trc\n".to_string(),
            "line 1: no `name` column",
        ),
    ] {
        let m = dir.join("m.csv");
        std::fs::write(&m, &text).unwrap();
        let out = dir.join("out");
        let run = kinecon()
            .args(["batch", "--manifest"])
            .arg(&m)
            .arg("--out")
            .arg(&out)
            .assert()
            .failure();
        let err = String::from_utf8_lossy(&run.get_output().stderr).to_string();
        assert!(
            err.contains(words) && err.contains("m.csv"),
            "{text}: {err}"
        );
        assert!(!out.exists(), "{text}: an output folder was made");
    }
}

#[test]
fn a_row_with_a_template_runs_kinecon_gait() {
    let tmp = tempfile::tempdir().unwrap();
    let g = shared().join("data/real/opensim-models_Gait2392");
    let template =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/subject01/template.json");
    let m = tmp.path().join("m.csv");
    std::fs::write(
        &m,
        format!(
            "name,template,static,markers,forces,mass,no_plots\ns01,{},{},{},{},72.6,true\n",
            template.display(),
            g.join("subject01_static.trc").display(),
            g.join("subject01_walk1.trc").display(),
            g.join("subject01_walk1_grf.mot").display()
        ),
    )
    .unwrap();
    let out = tmp.path().join("out");
    kinecon()
        .args(["batch", "--manifest"])
        .arg(&m)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    assert!(out.join("s01/model.json").is_file());
    assert!(out.join("s01/subject01_walk1/joint_moments.csv").is_file());
    let rows = summary(&out);
    assert_eq!((rows[0][0].as_str(), rows[0][1].as_str()), ("s01", "ok"));
    // the pelvis residual force, N: of the order of OpenSim's 41.9 N on this trial
    let residual: f64 = rows[0][6].parse().unwrap();
    assert!((10.0..80.0).contains(&residual), "{residual}");
}
