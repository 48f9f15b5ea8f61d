//! Runs too large for the machine or for the solvers are refused up front, naming the frames,
//! the memory or the limit, with nothing written (issue 23, §2): a trial of 10⁷ frames, a
//! trial whose memory exceeds the budget, `synth` of a trial the memory cannot hold, a model
//! of 10,000 bodies.

use std::path::{Path, PathBuf};
use std::time::Duration;

mod common;
use common::{kinecon, model_path};

/// A TRC of the four-DOF model's 13 markers whose header declares `declared` frames but
/// which holds 3 rows only (the refusal must come from the header, before the rows).
fn trc_declaring(dir: &Path, declared: usize) -> PathBuf {
    let model = natcoord::Model::from_file(model_path()).expect("example model");
    let names: Vec<&str> = model.markers().iter().map(|m| m.name.as_str()).collect();
    let mut t = String::from("PathFileType\t4\t(X/Y/Z)\tbig.trc\n");
    t += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
    t += &format!(
        "100\t100\t{declared}\t{}\tmm\t100\t1\t{declared}\n",
        names.len()
    );
    t += &format!("Frame#\tTime\t{}\n", names.join("\t\t\t"));
    let axes: Vec<String> = (1..=names.len())
        .map(|i| format!("X{i}\tY{i}\tZ{i}"))
        .collect();
    t += &format!("\t\t{}\n\n", axes.join("\t"));
    let mut pose = vec![[0.0; 3]; names.len()];
    model.marker_positions(&model.reference_q(), &mut pose);
    let xyz: Vec<String> = pose
        .iter()
        .flat_map(|p| p.map(|x| format!("{:.6}", x * 1000.0)))
        .collect();
    for k in 0..3 {
        t += &format!("{}\t{}\t{}\n", k + 1, k as f64 / 100.0, xyz.join("\t"));
    }
    let p = dir.join("big.trc");
    std::fs::write(&p, t).expect("write trc");
    p
}

fn process(markers: &Path, out: &Path) -> assert_cmd::Command {
    let mut c = kinecon();
    c.arg("process")
        .arg("--model")
        .arg(model_path())
        .arg("--markers")
        .arg(markers)
        .arg("--out")
        .arg(out)
        .arg("-q")
        .timeout(Duration::from_secs(120));
    c
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn ten_million_frames_are_refused_from_the_header_with_nothing_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let trc = trc_declaring(dir.path(), 10_000_000);
    let out = dir.path().join("out");
    let o = process(&trc, &out).output().expect("run");
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(
        e.contains("big.trc") && e.contains("10000000 frames") && e.contains("5000000"),
        "{e}"
    );
    assert!(
        e.contains("pipeline::MAX_FRAMES") && e.contains("GB"),
        "{e}"
    );
    assert!(!out.exists(), "nothing may be written");
}

#[test]
fn a_trial_beyond_the_memory_budget_is_refused_naming_both() {
    let dir = tempfile::tempdir().expect("tempdir");
    let trc = trc_declaring(dir.path(), 1_000_000);
    let out = dir.path().join("out");
    let o = process(&trc, &out)
        .env(pipeline::MEMORY_LIMIT_VAR, "1G")
        .output()
        .expect("run");
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    // 48 coordinates, 13 markers, in blocks of 32 768 frames (the default): 10⁶ · (16·48 +
    // 48·13 + 300) · 1.25 B + one block processed whole (32 768 · 10 945 B) = 2.47 GB; 1 GiB
    assert!(
        e.contains(
            "the trial has 1000000 frames; processing needs about 2.5 GB, 1.1 GB are available"
        ),
        "{e}"
    );
    assert!(e.contains(pipeline::MEMORY_LIMIT_VAR), "{e}");
    assert!(!out.exists(), "nothing may be written");
}

#[test]
fn a_bad_memory_budget_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let trc = trc_declaring(dir.path(), 3);
    let o = process(&trc, &dir.path().join("out"))
        .env(pipeline::MEMORY_LIMIT_VAR, "lots")
        .output()
        .expect("run");
    let e = stderr(&o);
    assert!(
        !o.status.success() && e.contains("KINECON_MEMORY_LIMIT=lots"),
        "{e}"
    );
}

#[test]
fn synth_beyond_the_memory_budget_writes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("trial");
    let o = kinecon()
        .args(["synth", "--duration", "10000", "--out"])
        .arg(&out)
        .env(pipeline::MEMORY_LIMIT_VAR, "1G")
        .timeout(Duration::from_secs(120))
        .output()
        .expect("run");
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    // 10⁶ + 1 frames at 10.5 KB
    assert!(
        e.contains("the trial has 1000001 frames; synth needs about 10.5 GB, 1.1 GB are available"),
        "{e}"
    );
    assert!(!out.exists(), "nothing may be written");
}

/// A chain of `n` bodies along x joined by revolute joints, three markers a body.
fn chain_json(n: usize) -> String {
    let mut bodies = Vec::new();
    let mut joints = Vec::new();
    let mut markers = Vec::new();
    for k in 0..n {
        let (x0, x1) = (0.1 * k as f64, 0.1 * (k + 1) as f64);
        bodies.push(serde_json::json!({
            "name": format!("B{k}"), "ri": [x0, 0, 0], "rj": [x1, 0, 0], "u": [0, 0, 1],
            "v": [0, 1, 0], "mass": 1.0, "com": [x0 + 0.05, 0, 0],
            "inertia": [[0.001, 0, 0], [0, 0.0013, 0], [0, 0, 0.0013]],
        }));
        let parent = if k == 0 {
            "ground".to_string()
        } else {
            format!("B{}", k - 1)
        };
        joints.push(serde_json::json!({
            "name": format!("J{k}"), "type": "revolute", "parent": parent,
            "child": format!("B{k}"), "point": [x0, 0, 0],
            "axis": {"body": format!("B{k}"), "vector": "u"},
        }));
        let on: Vec<String> = if k == 0 {
            vec!["B0".into()]
        } else {
            vec![format!("B{}", k - 1), format!("B{k}")]
        };
        markers.push(
            serde_json::json!({"name": format!("J{k}"), "bodies": on, "position": [x0, 0, 0]}),
        );
        markers.push(serde_json::json!({"name": format!("B{k}_U"), "bodies": [format!("B{k}")], "position": [x0 + 0.05, 0, 0.05]}));
        markers.push(serde_json::json!({"name": format!("B{k}_V"), "bodies": [format!("B{k}")], "position": [x0 + 0.05, 0.05, 0]}));
    }
    serde_json::json!({
        "name": format!("chain{n}"), "gravity": [0, 0, -9.81], "bodies": bodies,
        "joints": joints, "markers": markers, "forces": [],
    })
    .to_string()
}

#[test]
fn the_body_limit_is_exact() {
    assert!(natcoord::Model::from_json_str(&chain_json(natcoord::MAX_BODIES), "at").is_ok());
    let e = natcoord::Model::from_json_str(&chain_json(natcoord::MAX_BODIES + 1), "over")
        .expect_err("one body over the limit");
    let s = e.to_string();
    assert!(
        s.contains("1001 bodies") && s.contains("natcoord::MAX_BODIES"),
        "{s}"
    );
}

#[test]
fn a_model_of_ten_thousand_bodies_is_refused_at_load() {
    let dir = tempfile::tempdir().expect("tempdir");
    let model = dir.path().join("chain.json");
    std::fs::write(&model, chain_json(10_000)).expect("write model");
    let trc = trc_declaring(dir.path(), 3);
    let torques = dir.path().join("torques.csv");
    std::fs::write(&torques, "time,J0_tau\n0,0\n0.01,0\n").expect("write torques");
    let out = dir.path().join("out");
    let runs: [Vec<&std::ffi::OsStr>; 2] = [
        vec!["process".as_ref(), "--markers".as_ref(), trc.as_os_str()],
        vec![
            "simulate".as_ref(),
            "--torques".as_ref(),
            torques.as_os_str(),
        ],
    ];
    for args in runs {
        let o = kinecon()
            .args(&args)
            .arg("--model")
            .arg(&model)
            .arg("--out")
            .arg(&out)
            .timeout(Duration::from_secs(120))
            .output()
            .expect("run");
        let e = stderr(&o);
        assert!(!o.status.success(), "{e}");
        assert!(
            e.contains("chain.json")
                && e.contains("10000 bodies")
                && e.contains("natcoord::MAX_BODIES"),
            "{e}"
        );
        assert!(!out.exists(), "nothing may be written");
    }
}

#[test]
fn simulate_refuses_more_bodies_than_its_dense_solver_supports() {
    let dir = tempfile::tempdir().expect("tempdir");
    let n = driven::MAX_SIMULATED_BODIES + 1;
    let model = dir.path().join("chain.json");
    std::fs::write(&model, chain_json(n)).expect("write model");
    let torques = dir.path().join("torques.csv");
    std::fs::write(&torques, "time,J0_tau\n0,0\n0.01,0\n").expect("write torques");
    let out = dir.path().join("out");
    let o = kinecon()
        .args(["simulate", "--model"])
        .arg(&model)
        .arg("--torques")
        .arg(&torques)
        .arg("--out")
        .arg(&out)
        .timeout(Duration::from_secs(120))
        .output()
        .expect("run");
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(
        e.contains(&format!("{n} bodies")) && e.contains("driven::MAX_SIMULATED_BODIES"),
        "{e}"
    );
    assert!(!out.exists(), "nothing may be written");
}
