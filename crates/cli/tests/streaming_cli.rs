//! `kinecon process` of a trial longer than a block (`block_frames` in a settings file): the
//! tables are written block by block as the pipeline hands them over (`cli::block_out`), and
//! they are the tables of the same trial processed whole, byte for byte — the shared
//! four-DOF trial (201 frames) in blocks of 64, whose coordinates all need an overlap longer
//! than a block and are therefore smoothed whole, while the driven kinematics, projections
//! and inverse dynamics run block by block. The run says that it went in blocks; the
//! per-frame record (frames.csv, report.json) covers every frame.

use serde_json::Value;
use std::path::Path;

mod common;

fn process(out: &Path, settings: Option<&Path>) -> String {
    let mut c = common::process_bench(out, &["--no-plots"]);
    if let Some(s) = settings {
        c.arg("--settings").arg(s);
    }
    let o = c.assert().success().get_output().clone();
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn tables_written_in_blocks_are_the_tables_written_whole() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (whole, blocks) = (dir.path().join("whole"), dir.path().join("blocks"));
    let settings = dir.path().join("blocks.json");
    std::fs::write(&settings, r#"{"block_frames": 64}"#).expect("settings");
    let quiet = process(&whole, None);
    assert!(!quiet.contains("blocks of at most"), "{quiet}");
    let said = process(&blocks, Some(&settings));
    assert!(
        said.contains("the trial's 201 frames were processed in 4 blocks of at most 64"),
        "{said}"
    );
    for f in [
        "kinematics.csv",
        "joint_loads.csv",
        "filtered_only/kinematics.csv",
        "filtered_only/joint_loads.csv",
        "markers_corrected.trc",
        "frames.csv",
    ] {
        let (a, b) = (
            std::fs::read(whole.join(f)).expect("whole"),
            std::fs::read(blocks.join(f)).expect("blocks"),
        );
        assert!(a == b, "{f} differs between the whole trial and its blocks");
    }
    let report = |d: &Path| -> Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).expect("report"))
            .expect("json")
    };
    let (rw, rb) = (report(&whole), report(&blocks));
    assert_eq!(rb["settings"]["block_frames"], 64);
    assert_eq!(rw["summary"], rb["summary"]);
    assert_eq!(rw["frames"], rb["frames"]);
    assert_eq!(rb["frames"]["frame"].as_array().map(Vec::len), Some(201));
    // no temporary file of the block writers is left in the set
    let stray: Vec<_> = std::fs::read_dir(&blocks)
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
}
