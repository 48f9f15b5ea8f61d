//! Issue 23 (reliability): bad input refused with the file, line, marker or option named and
//! a non-zero exit, never a panic or a silent fallback; bounded reads and runs; terminals
//! kept safe from control characters in files.

use predicates::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Duration;

mod common;
use common::{bench, kinecon, model_path, shared};

fn real(rel: &str) -> PathBuf {
    shared().join("data/real").join(rel)
}

/// Fails with exit code 1, an `error:` line and no panic.
fn fails_cleanly(a: assert_cmd::assert::Assert) -> assert_cmd::assert::Assert {
    a.failure()
        .code(1)
        .stderr(predicate::str::starts_with("error:"))
        .stderr(predicate::str::contains("panicked").not())
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).expect("readable text")
}

fn write(p: &Path, text: &str) {
    std::fs::write(p, text).expect("write");
}

/// The bench TRC with one more marker, a copy of marker #1 under the same name (as a file
/// with one label twice): header count, names, axes and every row extended.
fn trc_with_marker_twice() -> (String, String) {
    let text = read(&bench("markers_noisy_3mm.trc"));
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let name = lines[3]
        .split('\t')
        .nth(2)
        .expect("first marker")
        .to_string();
    let mut v: Vec<String> = lines[2].split('\t').map(String::from).collect();
    let n: usize = v[3].parse().expect("NumMarkers");
    v[3] = (n + 1).to_string();
    lines[2] = v.join("\t");
    lines[3] = format!("{}\t{name}\t\t", lines[3].trim_end());
    lines[4] = format!("{}\tX{m}\tY{m}\tZ{m}", lines[4].trim_end(), m = n + 1);
    for l in lines.iter_mut().skip(5).filter(|l| !l.trim().is_empty()) {
        let f: Vec<&str> = l.split('\t').collect();
        *l = format!("{}\t{}\t{}\t{}", l.trim_end(), f[2], f[3], f[4]);
    }
    (lines.join("\n") + "\n", name)
}

#[test]
fn process_refuses_a_marker_name_given_twice_naming_both() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (text, name) = trc_with_marker_twice();
    let p = dir.path().join("twice.trc");
    write(&p, &text);
    let n = text
        .lines()
        .nth(2)
        .expect("line 3")
        .split('\t')
        .nth(3)
        .expect("n");
    let last: usize = n.parse().expect("count");
    fails_cleanly(
        kinecon()
            .arg("process")
            .arg("--model")
            .arg(model_path())
            .arg("--markers")
            .arg(&p)
            .arg("--out")
            .arg(dir.path().join("out"))
            .assert(),
    )
    .stderr(predicate::str::contains("twice.trc"))
    .stderr(predicate::str::contains(format!("#1 `{name}`")))
    .stderr(predicate::str::contains(format!("#{last} `{name}`")))
    .stderr(predicate::str::contains("neither is used"));
    assert!(!dir.path().join("out").exists());
}

/// The bench kinematics with the time of data row `row` (1-based) set to `t`: returns the
/// file and the line of that row.
fn kinematics_with_time(dir: &Path, row: usize, t: &str) -> (PathBuf, usize) {
    let text = read(&bench("truth_natural.csv"));
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let i = row; // line 1 is the header
    let rest = lines[i].split_once(',').expect("fields").1.to_string();
    lines[i] = format!("{t},{rest}");
    let p = dir.join("kin.csv");
    write(&p, &(lines.join("\n") + "\n"));
    (p, i + 1)
}

#[test]
fn invdyn_refuses_kinematics_whose_time_goes_back() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (kin, line) = kinematics_with_time(dir.path(), 50, "0.01");
    fails_cleanly(
        kinecon()
            .arg("invdyn")
            .arg("--model")
            .arg(model_path())
            .arg("--kinematics")
            .arg(&kin)
            .arg("--out")
            .arg(dir.path().join("out"))
            .assert(),
    )
    .stderr(predicate::str::contains(format!(
        "kin.csv, line {line}, column time"
    )))
    .stderr(predicate::str::contains(format!("on line {}", line - 1)));
}

/// The bench forces MOT cut to its first `keep` data rows (nRows made to agree).
fn forces_cut(dir: &Path, keep: usize) -> (PathBuf, f64) {
    let text = read(&bench("external_forces.mot"));
    let lines: Vec<&str> = text.lines().collect();
    let end = lines
        .iter()
        .position(|l| l.trim() == "endheader")
        .expect("endheader");
    let mut out: Vec<String> = lines[..end + 2 + keep]
        .iter()
        .map(|l| l.to_string())
        .collect();
    for l in out.iter_mut() {
        if l.starts_with("nRows=") {
            *l = format!("nRows={keep}");
        }
    }
    let last: f64 = out[out.len() - 1]
        .split('\t')
        .next()
        .and_then(|t| t.parse().ok())
        .expect("time");
    let p = dir.join("short.mot");
    write(&p, &(out.join("\n") + "\n"));
    (p, last)
}

#[test]
fn invdyn_warns_when_the_forces_end_before_the_kinematics() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (forces, last) = forces_cut(dir.path(), 120);
    // the frames after the forces' last time, counted from the kinematics file itself
    let kin = read(&bench("truth_natural.csv"));
    let times: Vec<f64> = kin
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').next()?.parse().ok())
        .collect();
    let uncovered = times.iter().filter(|&&t| t > last + 1e-9).count();
    assert!(uncovered > 0);
    kinecon()
        .arg("invdyn")
        .arg("--model")
        .arg(model_path())
        .arg("--kinematics")
        .arg(bench("truth_natural.csv"))
        .arg("--forces")
        .arg(&forces)
        .arg("--out")
        .arg(dir.path().join("out"))
        .assert()
        .success()
        .stderr(predicate::str::contains("warning:"))
        .stderr(predicate::str::contains("short.mot"))
        .stderr(predicate::str::contains(format!(
            "{uncovered} of its {} frames",
            times.len()
        )))
        .stderr(predicate::str::contains("get no external force"));
}

#[test]
fn a_force_file_time_error_names_the_file_lines() {
    // data rows 80 and 81 of the bench MOT are its lines 87 and 88 (6 header lines, labels)
    let dir = tempfile::tempdir().expect("tempdir");
    let text = read(&bench("external_forces.mot"));
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let label_line = lines
        .iter()
        .position(|l| l.starts_with("time"))
        .expect("labels");
    let (row80, row81) = (label_line + 80, label_line + 81);
    let t80 = lines[row80].split('\t').next().expect("t").to_string();
    let rest = lines[row81].split_once('\t').expect("fields").1.to_string();
    lines[row81] = format!("{t80}\t{rest}");
    let p = dir.path().join("back.mot");
    write(&p, &(lines.join("\n") + "\n"));
    fails_cleanly(
        kinecon()
            .arg("process")
            .arg("--model")
            .arg(model_path())
            .arg("--markers")
            .arg(bench("markers_noisy_3mm.trc"))
            .arg("--forces")
            .arg(&p)
            .arg("--out")
            .arg(dir.path().join("out"))
            .assert(),
    )
    .stderr(predicate::str::contains(format!(
        "back.mot, line {}, column time",
        row81 + 1
    )))
    .stderr(predicate::str::contains(format!("on line {}", row80 + 1)));
}

#[test]
fn convert_with_a_baseline_outside_the_trial_writes_nothing() {
    // Gait.c3d has 487 frames
    for window in ["2000:3000", "1:99999999999"] {
        let dir = tempfile::tempdir().expect("tempdir");
        fails_cleanly(
            kinecon()
                .arg("convert")
                .arg(real("BTKData/Gait.c3d"))
                .arg("--baseline")
                .arg(window)
                .arg("--out")
                .arg(dir.path())
                .assert(),
        )
        .stderr(predicate::str::contains("Gait.c3d"))
        .stderr(predicate::str::contains("487 frames"));
        assert!(
            std::fs::read_dir(dir.path()).expect("dir").next().is_none(),
            "--baseline {window}: files were written"
        );
    }
}

fn simulate(torques: &Path, out: &Path, extra: &[&str]) -> assert_cmd::assert::Assert {
    kinecon()
        .arg("simulate")
        .arg("--model")
        .arg(model_path())
        .arg("--torques")
        .arg(torques)
        .arg("--out")
        .arg(out)
        .args(extra)
        .timeout(Duration::from_secs(120))
        .assert()
}

#[test]
fn simulate_refuses_more_steps_than_the_cap_up_front() {
    let dir = tempfile::tempdir().expect("tempdir");
    // the torques span 0 to 2 s: 2e9 steps of 1e-9 s
    fails_cleanly(simulate(
        &bench("truth_loads.csv"),
        dir.path(),
        &["--dt", "1e-9"],
    ))
    .stderr(predicate::str::contains("--dt"))
    .stderr(predicate::str::contains("2.000e9 steps"))
    .stderr(predicate::str::contains("0 s to 2 s"))
    .stderr(predicate::str::contains("10000000"));
}

#[test]
fn simulate_torque_errors_name_the_file_line_and_column() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = read(&bench("truth_loads.csv"));
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let col = header.iter().position(|h| *h == "J2_tau").expect("J2_tau");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[11].split(',').map(String::from).collect();
    f[col] = String::new();
    lines[11] = f.join(",");
    let p = dir.path().join("gap.csv");
    write(&p, &(lines.join("\n") + "\n"));
    fails_cleanly(simulate(&p, &dir.path().join("o"), &[]))
        .stderr(predicate::str::contains("gap.csv, line 12, column J2_tau"));
    // a missing column names the torque file
    fails_cleanly(simulate(
        &bench("truth_joints.csv"),
        &dir.path().join("o"),
        &[],
    ))
    .stderr(predicate::str::contains(
        "truth_joints.csv: the torque file has no column J1_tau",
    ));
}

#[test]
fn simulate_errors_against_the_model_name_the_model_and_torque_files() {
    // the torques cover 0 to 2 s; the simulation is asked to run to 5 s
    let dir = tempfile::tempdir().expect("tempdir");
    fails_cleanly(simulate(
        &bench("truth_loads.csv"),
        dir.path(),
        &["--t-end", "5"],
    ))
    .stderr(predicate::str::contains("model.json"))
    .stderr(predicate::str::contains("the torques of"))
    .stderr(predicate::str::contains("truth_loads.csv"))
    .stderr(predicate::str::contains("[0, 2] s"));
}

#[test]
fn a_trc_with_a_byte_order_mark_is_inspected() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("bom.trc");
    write(
        &p,
        &format!("\u{feff}{}", read(&bench("markers_noisy_3mm.trc"))),
    );
    kinecon()
        .arg("inspect")
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("13 markers"));
}

#[test]
fn inspect_escapes_control_characters_of_labels() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = read(&bench("markers_noisy_3mm.trc"));
    let text = text.replacen("\tJ2\t", "\tJ\u{1b}[31m2\u{7}\t", 1);
    let p = dir.path().join("esc.trc");
    write(&p, &text);
    kinecon()
        .arg("inspect")
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("J\\x1b[31m2\\x07"))
        .stdout(predicate::str::contains("\u{1b}").not())
        .stdout(predicate::str::contains("\u{7}").not());
    // and in a C3D: a point label with ESC in it (Gait.c3d's `RKNE`)
    let mut b = std::fs::read(real("BTKData/Gait.c3d")).expect("c3d");
    let at = b.windows(4).position(|w| w == b"RKNE").expect("RKNE");
    b[at + 1] = 0x1b;
    let p = dir.path().join("esc.c3d");
    std::fs::write(&p, &b).expect("write");
    kinecon()
        .arg("inspect")
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("R\\x1bNE"))
        .stdout(predicate::str::contains("\u{1b}").not());
}

#[cfg(unix)]
#[test]
fn inspect_of_an_endless_device_stops_at_a_bound() {
    fails_cleanly(
        kinecon()
            .arg("inspect")
            .arg("/dev/zero")
            .timeout(Duration::from_secs(60))
            .assert(),
    )
    .stderr(predicate::str::contains("/dev/zero"));
    // with a reader's extension: refused at the stream limit, naming it
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("zero.c3d");
    std::os::unix::fs::symlink("/dev/zero", &p).expect("symlink");
    fails_cleanly(
        kinecon()
            .arg("inspect")
            .arg(&p)
            .timeout(Duration::from_secs(60))
            .assert(),
    )
    .stderr(predicate::str::contains("zero.c3d"))
    .stderr(predicate::str::contains("MAX_STREAM_BYTES"));
}

#[test]
fn a_model_file_over_the_limit_is_refused_naming_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let m = dir.path().join("huge_model.json");
    std::fs::File::create(&m)
        .and_then(|f| f.set_len((64 << 20) + 1))
        .expect("sparse file");
    fails_cleanly(
        kinecon()
            .arg("invdyn")
            .arg("--model")
            .arg(&m)
            .arg("--kinematics")
            .arg(bench("truth_natural.csv"))
            .arg("--out")
            .arg(dir.path().join("o"))
            .assert(),
    )
    .stderr(predicate::str::contains("huge_model.json"))
    .stderr(predicate::str::contains("64 MiB"));
}

/// walking2.c3d with `EVENT:USED` = 53: c3dio 0.8 would index past the 512-byte header.
#[test]
fn a_c3d_event_count_the_decoder_cannot_take_is_refused_without_a_panic_message() {
    let mut b = std::fs::read(real("opensim-core/walking2.c3d")).expect("c3d");
    // EVENT:USED's value (an Intel file: little-endian), found by walking the parameters
    let at = event_used_offset(&b);
    assert_eq!(i16::from_le_bytes([b[at], b[at + 1]]), 0);
    b[at..at + 2].copy_from_slice(&53i16.to_le_bytes());
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("events.c3d");
    std::fs::write(&p, &b).expect("write");
    fails_cleanly(kinecon().arg("inspect").arg(&p).assert())
        .stderr(predicate::str::contains("events.c3d"))
        .stderr(predicate::str::contains("parameter EVENT:USED"))
        .stderr(predicate::str::contains("panicked at").not());
}

/// Byte offset of the value of `EVENT:USED` (C3D parameter records: name length, group
/// id — negative for a group —, name, offset to the next record, then type, dimensions and
/// data).
fn event_used_offset(b: &[u8]) -> usize {
    let mut i = 512 * (b[0] as usize - 1) + 4;
    let mut event_group = 0i8;
    let mut found = Vec::new();
    loop {
        let nl = (b[i] as i8).unsigned_abs() as usize;
        let id = b[i + 1] as i8;
        if nl == 0 {
            break;
        }
        let name = &b[i + 2..i + 2 + nl];
        let next = u16::from_le_bytes([b[i + 2 + nl], b[i + 3 + nl]]) as usize;
        if id < 0 && name == b"EVENT" {
            event_group = -id;
        } else if id > 0 && name == b"USED" {
            let dims = b[i + 5 + nl] as usize;
            found.push((id, i + 6 + nl + dims));
        }
        if next == 0 {
            break;
        }
        i += 2 + nl + next;
    }
    found
        .into_iter()
        .find(|(id, _)| *id == event_group)
        .expect("EVENT:USED")
        .1
}
