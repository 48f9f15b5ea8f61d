//! Property tests: write -> read gives back what was written (TRC, MOT, CSV).

use formats::{csv, mot, trc, MarkerTrial, Table, Units};
use proptest::prelude::*;

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -1e4f64..1e4,
        1 => Just(0.0),
        1 => any::<i32>().prop_map(|i| i as f64 / 1000.0),
    ]
}

fn trial() -> impl Strategy<Value = MarkerTrial> {
    (
        1usize..6,
        0usize..12,
        1usize..2000,
        prop_oneof![Just(Units::Mm), Just(Units::M)],
        1.0f64..2000.0,
    )
        .prop_flat_map(|(m, n, first, units, rate)| {
            let labels = proptest::collection::vec("[A-Za-z][A-Za-z0-9_.]{0,8}", m);
            let pos = proptest::collection::vec(
                prop_oneof![9 => [coord(), coord(), coord()], 1 => Just([f64::NAN; 3])],
                m * n,
            );
            (labels, pos).prop_map(move |(labels, positions)| MarkerTrial {
                rate_hz: rate,
                units,
                labels,
                first_frame: first,
                n_frames: n,
                positions,
            })
        })
}

fn same_positions(a: &[[f64; 3]], b: &[[f64; 3]]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(p, q)| (0..3).all(|i| (p[i].is_nan() && q[i].is_nan()) || p[i] == q[i]))
}

fn table(with_header: bool) -> impl Strategy<Value = Table> {
    (1usize..6, 0usize..15).prop_flat_map(move |(c, n)| {
        let labels = proptest::collection::vec("[A-Za-z_][A-Za-z0-9_.]{0,10}", c);
        let cols = proptest::collection::vec(
            proptest::collection::vec(
                prop_oneof![9 => any::<f64>().prop_filter("finite", |v| v.is_finite()), 1 => Just(f64::NAN)],
                n,
            ),
            c,
        );
        let header = if with_header {
            proptest::collection::vec(("[a-zA-Z][a-zA-Z0-9_]{0,8}", "[a-zA-Z0-9_.]{1,8}"), 0..4).boxed()
        } else {
            Just(Vec::new()).boxed()
        };
        let deg = if with_header {
            proptest::option::of(any::<bool>()).boxed()
        } else {
            Just(None).boxed()
        };
        (labels, cols, header, deg).prop_map(|(labels, columns, header, in_degrees)| {
            let header = header
                .into_iter()
                .filter(|(k, _): &(String, String)| {
                    !["version", "nrows", "ncolumns", "indegrees", "datarows", "datacolumns", "endheader"]
                        .contains(&k.to_ascii_lowercase().as_str())
                })
                .collect();
            Table { labels, columns, header, in_degrees }
        })
    })
}

fn same_table(a: &Table, b: &Table) -> bool {
    a.labels == b.labels
        && a.columns.len() == b.columns.len()
        && a.columns.iter().zip(&b.columns).all(|(x, y)| {
            x.len() == y.len()
                && x.iter()
                    .zip(y)
                    .all(|(p, q)| (p.is_nan() && q.is_nan()) || p == q)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn trc_write_then_read(t in trial()) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.trc");
        trc::write(&p, &t).unwrap();
        let back = trc::read(&p).unwrap();
        prop_assert_eq!(&back.labels, &t.labels);
        prop_assert_eq!(back.units, t.units);
        prop_assert_eq!(back.rate_hz, t.rate_hz);
        prop_assert_eq!(back.n_frames, t.n_frames);
        if t.n_frames > 0 {
            prop_assert_eq!(back.first_frame, t.first_frame);
        }
        prop_assert!(same_positions(&back.positions, &t.positions));
        // and through the in-memory parser
        let text = trc::to_string(&t, "t.trc").unwrap();
        prop_assert!(same_positions(&trc::parse(&text, "t.trc").unwrap().positions, &t.positions));
    }

    /// A TRC written in blocks of frames (`TrcWriter`) is the file written whole, byte for
    /// byte; a writer that got fewer frames than its header declares refuses to commit and
    /// leaves nothing at the path.
    #[test]
    fn trc_written_in_blocks_is_the_file_written_whole(t in trial(), cut in 1usize..7) {
        let dir = tempfile::tempdir().unwrap();
        let (whole, parts) = (dir.path().join("whole.trc"), dir.path().join("parts.trc"));
        trc::write(&whole, &t).unwrap();
        let m = t.labels.len();
        let mut w = trc::TrcWriter::create(&parts, &t, &[]).unwrap();
        let step = t.n_frames.div_ceil(cut).max(1);
        for start in (0..t.n_frames).step_by(step) {
            let end = (start + step).min(t.n_frames);
            let block = MarkerTrial {
                first_frame: t.first_frame + start,
                n_frames: end - start,
                positions: t.positions[start * m..end * m].to_vec(),
                ..t.clone()
            };
            w.append(&block).unwrap();
        }
        w.commit().unwrap();
        // the header names the file: compare past the first line
        let body = |p: &std::path::Path| {
            let s = std::fs::read_to_string(p).unwrap();
            s.split_once('\n').map(|(_, b)| b.to_string()).unwrap()
        };
        prop_assert_eq!(body(&whole), body(&parts));
        if t.n_frames > 1 {
            let short = dir.path().join("short.trc");
            let mut w = trc::TrcWriter::create(&short, &t, &[]).unwrap();
            let one = MarkerTrial { n_frames: 1, positions: t.positions[..m].to_vec(), ..t.clone() };
            w.append(&one).unwrap();
            let e = w.commit().unwrap_err().to_string();
            prop_assert!(e.contains("1 frames written, the header declares"), "{}", e);
            prop_assert!(!short.exists());
            prop_assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "no temporary file left");
        }
    }

    #[test]
    fn mot_write_then_read(t in table(true)) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.mot");
        mot::write(&p, &t).unwrap();
        let back = mot::read(&p).unwrap();
        prop_assert!(same_table(&back, &t), "{:?} vs {:?}", back, t);
        prop_assert_eq!(back.in_degrees, t.in_degrees);
        let expected: Vec<(String, String)> = std::iter::once(("version".to_string(), "1".to_string()))
            .chain(t.header.iter().cloned())
            .collect();
        prop_assert_eq!(back.header, expected);
    }

    #[test]
    fn csv_write_then_read(t in table(false)) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        csv::write(&p, &t).unwrap();
        let back = csv::read(&p).unwrap();
        prop_assert!(same_table(&back, &t), "{:?} vs {:?}", back, t);
    }
}
