//! Issue 23: size limits of the readers, the lines named by the time checks, a TRC's
//! byte-order mark, and C3D parameters the decoder would panic on.

// Test code may unwrap (clippy.toml covers the #[test] functions, not these helpers).
#![allow(clippy::unwrap_used)]

mod common;
use common::*;

#[test]
fn a_mot_whose_time_goes_back_names_the_file_lines() {
    let text =
        std::fs::read_to_string(real("opensim-models_Gait2392/subject01_walk1_grf.mot")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // data row 80 (after the header, the label line and 79 rows) gets the time of row 79
    let first = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("endheader"))
        .unwrap()
        + 2;
    let (r79, r80) = (first + 78, first + 79);
    let t79 = lines[r79].split_whitespace().next().unwrap().to_string();
    let rest: Vec<&str> = lines[r80].split('\t').skip(1).collect();
    lines[r80] = format!("{t79}\t{}", rest.join("\t"));
    let e = formats::mot::parse(&lines.join("\n"), "grf.mot")
        .unwrap_err()
        .to_string();
    // the file's lines, counted from 1 in the text (not data rows 79 and 80)
    let (l79, l80) = (r79 + 1, r80 + 1);
    assert!(
        e.contains("grf.mot")
            && e.contains(&format!("line {l80}"))
            && e.contains(&format!("on line {l79}"))
            && e.contains("column time"),
        "{e}"
    );
}

#[test]
fn a_csv_whose_time_goes_back_or_is_empty_names_the_line() {
    let text = "time,a\n0,1\n0.1,2\n\n0.05,3\n";
    let e = formats::csv::parse(text, "k.csv").unwrap_err().to_string();
    assert!(
        e.contains("k.csv, line 5, column time") && e.contains("0.1 s on line 3"),
        "{e}"
    );
    let e = formats::csv::parse("time,a\n0,1\n,2\n", "k.csv")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 3, column time") && e.contains("finite"),
        "{e}"
    );
    // the lines of the rows, for messages about a row
    let (t, lines) = formats::csv::parse_with_lines("time,a\n0,1\n\n1,2\n", "k.csv").unwrap();
    assert_eq!((t.n_rows(), lines), (2, vec![2, 4]));
}

#[test]
fn a_trc_with_a_byte_order_mark_is_read() {
    let text =
        std::fs::read_to_string(real("opensim-models_Gait2392/subject01_walk1.trc")).unwrap();
    let plain = formats::trc::parse(&text, "walk.trc").unwrap();
    let bom = formats::trc::parse(&format!("\u{feff}{text}"), "walk.trc").unwrap();
    assert_eq!(bom.labels, plain.labels);
    assert_eq!(bom.n_frames, plain.n_frames);
}

/// A file of `len` bytes that takes no room (sparse), named `name` in a temporary directory.
fn sparse(dir: &std::path::Path, name: &str, len: u64) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::File::create(&p).unwrap().set_len(len).unwrap();
    p
}

#[test]
fn files_over_the_limits_are_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let big = formats::MAX_DATA_FILE_BYTES + 1;
    for (name, e) in [
        (
            "big.trc",
            formats::trc::read(sparse(dir.path(), "big.trc", big)).map(|_| ()),
        ),
        (
            "big.mot",
            formats::mot::read(sparse(dir.path(), "big.mot", big)).map(|_| ()),
        ),
        (
            "big.csv",
            formats::csv::read(sparse(dir.path(), "big.csv", big)).map(|_| ()),
        ),
        (
            "big.c3d",
            formats::c3d::read(sparse(dir.path(), "big.c3d", big)).map(|_| ()),
        ),
    ] {
        let e = e.unwrap_err().to_string();
        assert!(
            e.contains(name) && e.contains("4 GiB") && e.contains("MAX_DATA_FILE_BYTES"),
            "{e}"
        );
    }
    let xml = sparse(dir.path(), "big.xml", formats::MAX_DOC_FILE_BYTES + 1);
    let e = formats::external_loads::read(&xml).unwrap_err().to_string();
    assert!(
        e.contains("big.xml") && e.contains("64 MiB") && e.contains("MAX_DOC_FILE_BYTES"),
        "{e}"
    );
}

#[cfg(unix)]
#[test]
fn an_endless_device_is_refused_at_the_stream_limit() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("zero.trc");
    std::os::unix::fs::symlink("/dev/zero", &p).unwrap();
    let e = formats::trc::read(&p).unwrap_err().to_string();
    assert!(
        e.contains("zero.trc") && e.contains("256 MiB") && e.contains("MAX_STREAM_BYTES"),
        "{e}"
    );
}

/// Byte offset of the value of the integer parameter `group:name` of a C3D (Intel) file.
fn int_parameter_offset(b: &[u8], group: &str, name: &str) -> usize {
    let start = 512 * (b[0] as usize - 1) + 4;
    let (mut i, mut gid) = (start, None);
    let mut params = Vec::new();
    loop {
        let nl = (b[i] as i8).unsigned_abs() as usize;
        if nl == 0 {
            break;
        }
        let id = b[i + 1] as i8;
        let nm = std::str::from_utf8(&b[i + 2..i + 2 + nl]).unwrap_or("");
        let next = i16::from_le_bytes([b[i + 2 + nl], b[i + 3 + nl]]) as usize;
        if id < 0 && nm == group {
            gid = Some(-id);
        } else if id > 0 && nm == name {
            let nd = b[i + 5 + nl] as usize;
            params.push((id, i + 6 + nl + nd));
        }
        if next == 0 {
            break;
        }
        i += 2 + nl + next;
    }
    let gid = gid.unwrap();
    params.iter().find(|(id, _)| *id == gid).unwrap().1
}

#[test]
fn event_counts_the_decoder_cannot_take_are_refused_by_name() {
    let src = std::fs::read(real("opensim-core/walking2.c3d")).unwrap();
    let at = int_parameter_offset(&src, "EVENT", "USED");
    assert_eq!(i16::from_le_bytes([src[at], src[at + 1]]), 0); // the file's own value
    for bad in [53i16, 1000, -1] {
        let mut b = src.clone();
        b[at..at + 2].copy_from_slice(&bad.to_le_bytes());
        let e = formats::c3d::parse(&b, "ev.c3d").unwrap_err().to_string();
        assert!(
            e.contains("ev.c3d")
                && e.contains("parameter EVENT:USED")
                && e.contains(&bad.to_string()),
            "{e}"
        );
    }
    // 52 is read
    let mut b = src;
    b[at..at + 2].copy_from_slice(&52i16.to_le_bytes());
    formats::c3d::parse(&b, "ev.c3d").unwrap();
}
