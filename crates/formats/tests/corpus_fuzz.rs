//! Corpus run: random byte mutations (flips, truncations, deletions, insertions, repeated
//! blocks) of the real files, fed to every parser; 200 cases a target, `PROPTEST_CASES=N`
//! to run longer (fuzz/README.md).
//! Each parser must return `Ok` or `Err` — never panic, never hang, never allocate without
//! bound (a failure here is a proptest failure with the shrunk mutation printed).

// Test code may unwrap (clippy.toml covers the #[test] functions, not these helpers).
#![allow(clippy::unwrap_used)]

mod common;
use common::*;
use proptest::prelude::*;

use testkit::mutate::{apply, cases, Op};

/// A mutation of this format (its syntax bytes, blocks repeated up to 512 bytes).
fn op() -> impl Strategy<Value = Op> {
    testkit::mutate::op(b"\t\n-.9e=,\xff\x00", 512)
}

fn load(rel: &str) -> Vec<u8> {
    std::fs::read(real(rel)).unwrap()
}

/// Writes the mutated bytes to a temp file and runs `read` on it (this also covers the
/// UTF-8 check and the error path that names the file).
fn via_file<T>(
    bytes: &[u8],
    ext: &str,
    read: fn(&std::path::Path) -> Result<T, formats::FormatError>,
) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(format!("m.{ext}"));
    std::fs::write(&p, bytes).unwrap();
    if let Err(e) = read(&p) {
        let msg = e.to_string();
        assert!(msg.contains("m."), "error does not name the file: {msg}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, .. ProptestConfig::default() })]

    #[test]
    fn trc_mutations(ops in proptest::collection::vec(op(), 1..6), which in 0usize..2) {
        let src = if which == 0 { load("opensim-models_Gait2392/subject01_walk1.trc") } else { std::fs::read(bench("markers_noisy_3mm.trc")).unwrap() };
        via_file(&apply(src, &ops), "trc", |p| formats::trc::read(p));
    }

    #[test]
    fn mot_mutations(ops in proptest::collection::vec(op(), 1..6), which in 0usize..3) {
        let src = match which {
            0 => load("opensim-models_Gait2392/subject01_walk1_grf.mot"),
            1 => load("opensim-models_Gait2392/opensim/inputs/reference/subject01_walk1_ik.mot"),
            _ => std::fs::read(bench("external_forces.mot")).unwrap(),
        };
        via_file(&apply(src, &ops), "mot", |p| formats::mot::read(p));
    }

    #[test]
    fn csv_mutations(ops in proptest::collection::vec(op(), 1..6), which in 0usize..2) {
        let src = std::fs::read(bench(if which == 0 { "truth_joints.csv" } else { "truth_loads.csv" })).unwrap();
        via_file(&apply(src, &ops), "csv", |p| formats::csv::read(p));
    }

    #[test]
    fn c3d_mutations(ops in proptest::collection::vec(op(), 1..6), which in 0usize..3) {
        let src = load(C3D_FILES[which]);
        let m = apply(src, &ops);
        // the checks before the decoder catch what would make it panic (the panic is caught
        // as a last resort, and reported as the decoder's failure)
        if let Err(e) = formats::c3d::parse(&m, "mutated.c3d") {
            let e = e.to_string();
            prop_assert!(e.contains("mutated.c3d"), "{}", e);
            prop_assert!(!e.contains("decoder (c3dio) failed"), "{}", e);
        }
    }
}

#[test]
fn c3d_every_truncation_of_the_header_and_parameters_is_an_error() {
    let src = load("BTKData/Gait.c3d");
    for len in (0..6000).step_by(7).chain([src.len() - 600, src.len() / 2]) {
        let r = formats::c3d::parse(&src[..len], "cut.c3d");
        assert!(r.is_err(), "truncated at {len} accepted");
    }
}

#[test]
fn c3d_wrong_magic_and_absurd_counts_are_errors() {
    let src = load("ezc3d-testFiles/Qualisys.c3d");
    let mut b = src.clone();
    b[1] = 0x51;
    let e = formats::c3d::parse(&b, "x.c3d").unwrap_err().to_string();
    assert!(e.contains("x.c3d") && e.contains("magic"), "{e}");
    // header: 65535 points
    let mut b = src.clone();
    b[2] = 0xFF;
    b[3] = 0xFF;
    assert!(formats::c3d::parse(&b, "x.c3d").is_err());
    // header: last frame 65535
    let mut b = src.clone();
    b[8] = 0xFF;
    b[9] = 0xFF;
    assert!(formats::c3d::parse(&b, "x.c3d").is_err());
    // header: first frame after last frame
    let mut b = src;
    b[6] = 0xFF;
    b[7] = 0xFF;
    assert!(formats::c3d::parse(&b, "x.c3d").is_err());
}

#[test]
fn text_readers_reject_non_utf8_and_name_file_and_line() {
    let mut b = load("opensim-models_Gait2392/subject01_walk1.trc");
    // a Latin-1 byte inside the first marker name (line 4)
    let pos = b.windows(6).position(|w| w == b"R.ASIS").unwrap();
    b[pos] = 0xE9;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("latin1.trc");
    std::fs::write(&p, &b).unwrap();
    let e = formats::trc::read(&p).unwrap_err().to_string();
    assert!(
        e.contains("latin1.trc") && e.contains("line 4") && e.contains("UTF-8"),
        "{e}"
    );
}

#[test]
fn missing_files_are_named() {
    for e in [
        formats::trc::read("/nonexistent/a.trc")
            .map(|_| ())
            .unwrap_err(),
        formats::mot::read("/nonexistent/a.mot")
            .map(|_| ())
            .unwrap_err(),
        formats::csv::read("/nonexistent/a.csv")
            .map(|_| ())
            .unwrap_err(),
        formats::c3d::read("/nonexistent/a.c3d")
            .map(|_| ())
            .unwrap_err(),
    ] {
        assert!(e.to_string().contains("/nonexistent/a."), "{e}");
    }
}

#[test]
fn text_errors_give_line_and_column() {
    let t = std::fs::read_to_string(real("opensim-models_Gait2392/subject01_walk1.trc")).unwrap();
    let mut lines: Vec<String> = t.lines().map(String::from).collect();
    // line 9 is the third data row (header 5 lines + blank line 6)
    let mut f: Vec<String> = lines[8].split('\t').map(String::from).collect();
    f[3] = "abc".into(); // R.ASIS Y
    lines[8] = f.join("\t");
    let e = formats::trc::parse(&lines.join("\n"), "w.trc")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("w.trc") && e.contains("line 9") && e.contains("R.ASIS Y"),
        "{e}"
    );
    // dropping the last rows: NumFrames mismatch
    let cut: String = t.lines().take(100).collect::<Vec<_>>().join("\n");
    let e = formats::trc::parse(&cut, "cut.trc")
        .unwrap_err()
        .to_string();
    assert!(e.contains("NumFrames"), "{e}");
    let m =
        std::fs::read_to_string(real("opensim-models_Gait2392/subject01_walk1_grf.mot")).unwrap();
    let cut: String = m.lines().take(500).collect::<Vec<_>>().join("\n");
    let e = formats::mot::parse(&cut, "cut.mot")
        .unwrap_err()
        .to_string();
    assert!(e.contains("cut.mot") && e.contains("nRows"), "{e}");
    let e = formats::csv::parse("time,a\n0,1\n1,x\n", "c.csv")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("c.csv") && e.contains("line 3") && e.contains("column a"),
        "{e}"
    );
    let e = formats::csv::parse("time,a\n0,1\n1\n", "c.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 3"), "{e}");
}
