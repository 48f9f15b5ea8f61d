//! An output folder is one consistent set (issue 23 §1): a refused run leaves the previous
//! set byte for byte, a successful one leaves no file of the previous set, a second run on
//! the same `--out` is refused while one runs (a lock naming the holder's pid; a stale lock
//! removed), leftovers of a killed run are removed and reported, an input inside `--out` or
//! a folder that is no kinecon set is refused.
//!
//! Inputs: the shared four-DOF benchmark (read-only, outside every `--out`), and for the
//! concurrency test a longer synthetic trial of the same mechanism (`kinecon synth`).

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::{bench, model_path};

const MARKER: &str = ".kinecon-set.json";

fn kinecon() -> Command {
    Command::new(env!("CARGO_BIN_EXE_kinecon"))
}

/// `kinecon process` of the shared benchmark into `out`, with `extra` options (quiet).
fn process(out: &Path, extra: &[&str]) -> Output {
    let mut c = common::process_bench(out, extra);
    c.arg("--quiet");
    c.output().expect("run kinecon")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "kinecon failed: {}", stderr(o));
}

/// Every file under `dir` (relative path with `/`) and its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).expect("list") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).expect("under root");
                let rel: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().to_string())
                    .collect();
                out.insert(rel.join("/"), std::fs::read(&p).expect("read"));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The names in `parent` kinecon keeps beside `name` (locks, staging folders).
fn beside(parent: &Path, name: &str) -> Vec<String> {
    let prefix = format!(".{name}.kinecon-");
    let mut v: Vec<String> = std::fs::read_dir(parent)
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(&prefix))
        .collect();
    v.sort();
    v
}

/// The files the marker of the set `dir` lists.
fn marker_files(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join(MARKER)).expect("the set's marker");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let mut f: Vec<String> = v["files"]
        .as_array()
        .expect("files")
        .iter()
        .map(|x| x.as_str().expect("name").to_string())
        .collect();
    f.sort();
    f
}

/// The marker lists exactly the files present (the marker itself aside).
fn assert_one_set(dir: &Path) {
    let present: Vec<String> = snapshot(dir).into_keys().filter(|f| f != MARKER).collect();
    assert_eq!(marker_files(dir), present, "{}", dir.display());
}

/// The pid of a process that has exited.
fn dead_pid() -> u32 {
    let mut c = Command::new("true").spawn().expect("spawn true");
    let pid = c.id();
    c.wait().expect("wait");
    pid
}

#[test]
fn a_previous_set_survives_a_run_refused_after_it_started() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    ok(&process(&out, &["--no-plots"]));
    let before = snapshot(&out);
    // the settings of the previous report, with another cutoff: the new run would replace
    // the report it reads its settings from (the old code wrote every table first)
    let settings = out.join("report.json");
    let o = process(
        &out,
        &[
            "--no-plots",
            "--cutoff-hz",
            "8",
            "--settings",
            settings.to_str().expect("utf-8"),
        ],
    );
    assert!(snapshot(&out) == before, "the previous set changed");
    assert!(!o.status.success(), "the run should be refused");
    let e = stderr(&o);
    assert!(e.contains("report.json") && e.contains("inside"), "{e}");
    assert_eq!(beside(dir.path(), "out"), Vec::<String>::new());
    // refused while reading, after the set began (a --truth folder without the truth):
    // the staging folder and the lock are gone, the previous set unchanged
    let empty = dir.path().join("no_truth");
    std::fs::create_dir(&empty).expect("mkdir");
    let o = process(&out, &["--truth", empty.to_str().expect("utf-8")]);
    assert!(!o.status.success(), "a missing truth must be refused");
    assert!(stderr(&o).contains("no_truth"), "{}", stderr(&o));
    assert!(snapshot(&out) == before, "the previous set changed");
    assert_eq!(beside(dir.path(), "out"), Vec::<String>::new());
}

#[test]
fn a_run_over_a_previous_set_leaves_no_file_of_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    ok(&process(&out, &[]));
    assert!(out.join("plots").is_dir(), "the first run writes plots");
    ok(&process(&out, &["--no-plots"]));
    assert!(!out.join("plots").exists(), "plots of the earlier run left");
    assert_one_set(&out);
    // and the set is the files the run names in its report
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("report"))
            .expect("json");
    let mut named: Vec<String> = r["outputs"]
        .as_array()
        .expect("outputs")
        .iter()
        .map(|p| {
            Path::new(p.as_str().expect("path"))
                .strip_prefix(&out)
                .expect("under --out")
                .to_string_lossy()
                .to_string()
        })
        .collect();
    named.sort();
    assert_eq!(named, marker_files(&out));
    assert_eq!(beside(dir.path(), "out"), Vec::<String>::new());
}

#[test]
fn a_live_lock_refuses_a_run_and_a_stale_one_is_removed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let lock = dir.path().join(".out.kinecon-lock");
    // this test's own process: alive
    let me = std::process::id();
    std::fs::write(&lock, format!("{me} 0 1970-01-01T00:00:00Z\n")).expect("lock");
    let o = process(&out, &["--no-plots"]);
    assert!(!o.status.success(), "a live lock must refuse the run");
    let e = stderr(&o);
    assert!(
        e.contains(&format!("pid {me}")) && e.contains("another kinecon run"),
        "{e}"
    );
    assert!(!out.exists(), "nothing written");
    assert!(lock.exists(), "the holder's lock is kept");

    // a lock that names no pid is not taken over: the error names the file
    std::fs::write(&lock, "not a pid\n").expect("lock");
    let o = process(&out, &["--no-plots"]);
    assert!(
        !o.status.success(),
        "an unreadable lock must refuse the run"
    );
    let e = stderr(&o);
    assert!(
        e.contains(&lock.display().to_string()) && e.contains("names no process id"),
        "{e}"
    );
    assert!(!out.exists(), "nothing written");

    let dead = dead_pid();
    std::fs::write(&lock, format!("{dead} 0 1970-01-01T00:00:00Z\n")).expect("lock");
    let o = process(&out, &["--no-plots"]);
    ok(&o);
    let e = stderr(&o);
    assert!(
        e.contains("stale lock") && e.contains(&format!("pid {dead}")),
        "{e}"
    );
    assert!(!lock.exists(), "the lock is released");
    assert_one_set(&out);
}

#[test]
fn leftovers_of_a_killed_run_are_removed_and_reported() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    ok(&process(&out, &["--no-plots"]));
    let dead = dead_pid();
    let staging = dir.path().join(format!(".out.kinecon-staging-{dead}"));
    std::fs::create_dir_all(staging.join("filtered_only")).expect("staging");
    std::fs::write(staging.join("filtered_only/kinematics.csv"), "time\n0\n").expect("write");
    let tmps = [
        out.join(".kinecon-x.tmp"),
        out.join("filtered_only/.kinecon-y.tmp"),
        // a lock being created when the run was killed
        dir.path().join(".out.kinecon-lock-new-abc123.tmp"),
    ];
    for t in &tmps {
        std::fs::write(t, "partial").expect("write");
    }
    let o = process(&out, &["--no-plots"]);
    ok(&o);
    let e = stderr(&o);
    for p in std::iter::once(&staging).chain(&tmps) {
        assert!(
            e.contains(&p.display().to_string()),
            "not reported: {p:?}\n{e}"
        );
        assert!(!p.exists(), "not removed: {p:?}");
    }
    assert_eq!(beside(dir.path(), "out"), Vec::<String>::new());
    assert_one_set(&out);
}

#[test]
fn an_input_inside_out_is_refused_and_nothing_changes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    ok(&process(&out, &["--no-plots"]));
    let trial = out.join("trial.trc");
    std::fs::copy(bench("markers_noisy_3mm.trc"), &trial).expect("copy");
    let before = snapshot(&out);
    let o = kinecon()
        .args(["process", "--quiet", "--no-plots", "--model"])
        .arg(model_path())
        .arg("--markers")
        .arg(&trial)
        .arg("--forces")
        .arg(bench("external_forces.mot"))
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run");
    assert!(!o.status.success(), "an input inside --out must be refused");
    let e = stderr(&o);
    assert!(e.contains("trial.trc") && e.contains("inside"), "{e}");
    assert!(snapshot(&out) == before, "the folder changed");
    assert_eq!(beside(dir.path(), "out"), Vec::<String>::new());
}

#[test]
fn a_folder_that_is_no_kinecon_set_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("mine");
    std::fs::create_dir(&out).expect("mkdir");
    std::fs::write(out.join("notes.txt"), "my notes").expect("write");
    let o = process(&out, &["--no-plots"]);
    assert!(!o.status.success(), "a user's folder must not be replaced");
    let e = stderr(&o);
    assert!(e.contains("notes.txt") && e.contains(MARKER), "{e}");
    let after = snapshot(&out);
    assert_eq!(after.keys().collect::<Vec<_>>(), vec!["notes.txt"]);
    assert_eq!(beside(dir.path(), "mine"), Vec::<String>::new());
    // an empty folder is fine
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).expect("mkdir");
    ok(&process(&empty, &["--no-plots"]));
    assert_one_set(&empty);
}

#[test]
fn two_runs_at_once_on_one_out_one_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    // a trial long enough (60 s at 100 Hz) for the two runs to overlap
    let trial = dir.path().join("trial");
    let o = kinecon()
        .args(["synth", "--duration", "60", "--out"])
        .arg(&trial)
        .output()
        .expect("synth");
    ok(&o);
    let out = dir.path().join("out");
    let spawn = || {
        kinecon()
            .args(["process", "--quiet", "--model"])
            .arg(model_path())
            .arg("--markers")
            .arg(trial.join("markers_noisy.trc"))
            .arg("--forces")
            .arg(trial.join("external_forces.mot"))
            .arg("--out")
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn")
    };
    let (a, b) = (spawn(), spawn());
    let runs: Vec<Output> = [a, b]
        .into_iter()
        .map(|c| c.wait_with_output().expect("wait"))
        .collect();
    let succeeded = runs.iter().filter(|o| o.status.success()).count();
    assert_eq!(
        succeeded,
        1,
        "exactly one run succeeds: {:?}",
        runs.iter().map(stderr).collect::<Vec<_>>()
    );
    let refused = runs
        .iter()
        .find(|o| !o.status.success())
        .expect("one refused");
    let e = stderr(refused);
    assert!(
        e.contains("another kinecon run") && e.contains("pid "),
        "{e}"
    );
    assert_one_set(&out);
    assert_eq!(beside(dir.path(), "out"), Vec::<String>::new());
}

#[test]
fn demo_is_one_set_with_its_inputs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("demo");
    let o = kinecon()
        .args(["demo", "--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("demo");
    ok(&o);
    assert_one_set(&out);
    let files = marker_files(&out);
    for f in ["input/model.json", "input/markers_noisy.trc", "report.json"] {
        assert!(
            files.iter().any(|x| x == f),
            "{f} not in the set: {files:?}"
        );
    }
    // the report names the inputs where they are once committed, not the staging folder
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("report"))
            .expect("json");
    let model = Path::new(r["inputs"]["model"].as_str().expect("model path"));
    assert_eq!(model, out.join("input/model.json"));
    for (f, bytes) in snapshot(&out) {
        let text = String::from_utf8_lossy(&bytes);
        assert!(
            !text.contains("kinecon-staging"),
            "{f} names the staging folder"
        );
    }
    assert!(!String::from_utf8_lossy(&o.stdout).contains("kinecon-staging"));
    assert_eq!(beside(dir.path(), "demo"), Vec::<String>::new());
}

#[test]
fn gait_is_one_set_a_failing_trial_leaves_the_previous_one() {
    let data = common::shared().join("data/real/opensim-models_Gait2392");
    let template =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/subject01/template.json");
    if !data.join("subject01_walk1.trc").exists() {
        eprintln!("skipped: {} not found", data.display());
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("gait");
    let gait = |trials: &[&Path], mass: &str| {
        let mut c = kinecon();
        c.args(["gait", "--quiet", "--no-plots", "--template"])
            .arg(&template)
            .arg("--static")
            .arg(data.join("subject01_static.trc"));
        for t in trials {
            c.arg("--trial").arg(t);
            c.arg("--forces").arg(data.join("subject01_walk1_grf.mot"));
        }
        c.args(["--mass", mass, "--out"])
            .arg(&out)
            .output()
            .expect("gait")
    };
    let walk = data.join("subject01_walk1.trc");
    ok(&gait(&[&walk], "72.6"));
    let before = snapshot(&out);
    // a second trial without the template's markers (the four-DOF benchmark's): the run
    // fails after the model and the first trial are written into the staging folder
    let other = dir.path().join("other.trc");
    std::fs::copy(bench("markers_noisy_3mm.trc"), &other).expect("copy");
    let o = gait(&[&walk, &other], "80");
    assert!(!o.status.success(), "the second trial must fail");
    assert!(stderr(&o).contains("other.trc"), "{}", stderr(&o));
    assert!(snapshot(&out) == before, "the previous set changed");
    assert_eq!(beside(dir.path(), "gait"), Vec::<String>::new());
    // the model and every trial's folder are the one set
    assert_one_set(&out);
    assert!(marker_files(&out).iter().any(|f| f == "model.json"));
    assert!(marker_files(&out)
        .iter()
        .any(|f| f == "subject01_walk1/kinematics.csv"));
}

#[test]
fn synth_invdyn_simulate_and_convert_write_sets() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = |args: &[&std::ffi::OsStr]| {
        let o = kinecon().args(args).output().expect("run");
        ok(&o);
    };
    let p = |p: &Path| p.as_os_str().to_owned();
    let s = |s: &str| std::ffi::OsString::from(s);
    let synth = dir.path().join("synth");
    run(&[&s("synth"), &s("--out"), &p(&synth)]);
    let invdyn = dir.path().join("invdyn");
    run(&[
        &s("invdyn"),
        &s("--model"),
        &p(&model_path()),
        &s("--kinematics"),
        &p(&bench("truth_natural.csv")),
        &s("--forces"),
        &p(&bench("external_forces.mot")),
        &s("--out"),
        &p(&invdyn),
    ]);
    let simulate = dir.path().join("simulate");
    run(&[
        &s("simulate"),
        &s("--model"),
        &p(&model_path()),
        &s("--torques"),
        &p(&bench("truth_loads.csv")),
        &s("--forces"),
        &p(&bench("external_forces.mot")),
        &s("--initial"),
        &p(&bench("truth_natural.csv")),
        &s("--out"),
        &p(&simulate),
    ]);
    let mut sets = vec![(synth, "synth"), (invdyn, "invdyn"), (simulate, "simulate")];
    let c3d = common::shared().join("data/real/opensim-core/walking2.c3d");
    if c3d.exists() {
        let convert = dir.path().join("convert");
        run(&[&s("convert"), &p(&c3d), &s("--out"), &p(&convert)]);
        sets.push((convert, "convert"));
    }
    for (d, command) in &sets {
        assert_one_set(d);
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(MARKER)).expect("marker"))
                .expect("json");
        assert_eq!(m["kinecon"]["command"], *command);
        assert!(!marker_files(d).is_empty(), "{command}: an empty set");
    }
    assert_eq!(
        std::fs::read_dir(dir.path())
            .expect("list")
            .filter(|e| e
                .as_ref()
                .expect("entry")
                .file_name()
                .to_string_lossy()
                .starts_with('.'))
            .count(),
        0,
        "no lock or staging folder left"
    );
}
