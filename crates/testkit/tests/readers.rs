//! The readers against what the files must say independently of them: the SPEC geometry
//! (unit direction vectors, the 0.40 m first segment), the TRC's own header (frame count,
//! rate, units), the unit conversion, and hand-written tables.

use std::io::Write;

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[test]
fn truth_natural_has_201_frames_at_100_hz_of_unit_vectors_and_rigid_segments() {
    let frames = testkit::truth_natural();
    assert_eq!(frames.len(), 201);
    let mut worst = 0.0f64;
    for (k, (t, q, qd, qdd)) in frames.iter().enumerate() {
        assert!((t - 0.01 * k as f64).abs() < 1e-12, "frame {k}: t = {t}");
        assert_eq!((q.len(), qd.len(), qdd.len()), (48, 48, 48));
        for b in 0..4 {
            let x = &q[12 * b..12 * b + 12];
            // u and v are unit vectors; the 0.40 m segment r_i → r_j of B1 (SPEC.md)
            worst = worst.max((norm(&x[6..9]) - 1.0).abs());
            worst = worst.max((norm(&x[9..12]) - 1.0).abs());
        }
        let d: Vec<f64> = (0..3).map(|i| q[3 + i] - q[i]).collect();
        worst = worst.max((norm(&d) - 0.40).abs());
    }
    assert!(worst < 1e-9, "{worst:e}");
}

#[test]
fn truth_joints_start_at_the_reference_configuration_with_four_joints() {
    let j = testkit::truth_joints();
    assert_eq!(j.len(), 201);
    assert!(j
        .iter()
        .all(|f| f.1.len() == 4 && f.2.len() == 4 && f.3.len() == 4));
    assert_eq!(j[0].0, 0.0);
    // θ̇ is the rate of θ: central differences agree to the O(h²) of 100 Hz
    let k = 100;
    for i in 0..4 {
        let fd = (j[k + 1].1[i] - j[k - 1].1[i]) / 0.02;
        assert!(
            (fd - j[k].2[i]).abs() < 1e-2,
            "joint {i}: {fd} vs {}",
            j[k].2[i]
        );
    }
}

#[test]
fn trc_reader_agrees_with_the_trc_header_and_metres_are_millimetres_over_1000() {
    let header = std::fs::read_to_string(testkit::bench("markers_true.trc")).expect("trc");
    let values: Vec<&str> = header.lines().nth(2).expect("line 3").split('\t').collect();
    let (frames, markers): (usize, usize) = (
        values[2].parse().expect("NumFrames"),
        values[3].parse().expect("NumMarkers"),
    );
    assert_eq!(values[4], "mm");
    let (time, mm) = testkit::read_trc_mm("markers_true.trc");
    assert_eq!((time.len(), mm.len()), (frames, frames));
    assert!(mm.iter().all(|f| f.len() == markers));
    assert_eq!(time[1], 0.01);
    let m = testkit::read_trc_m("markers_true.trc");
    for (a, b) in m.iter().flatten().zip(mm.iter().flatten()) {
        for d in 0..3 {
            assert_eq!(a[d], b[d] / 1000.0);
        }
    }
    // J1 is the fixed ground point at the origin; J2 is 0.40 m from it in every frame
    for f in &m {
        assert_eq!(f[0], [0.0; 3]);
        assert!((norm(&f[1]) - 0.40).abs() < 1e-6);
    }
}

#[test]
fn mot_reader_splits_header_labels_and_rows() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("f.mot");
    let mut f = std::fs::File::create(&p).expect("create");
    write!(
        f,
        "f.mot\nversion=1\nnRows=2\nendheader\ntime\tx\n0.0\t1.5\n\n0.01\t-2\n"
    )
    .expect("write");
    let m = testkit::read_mot_file(&p);
    assert_eq!(m.header, ["version=1", "nRows=2"]);
    assert_eq!(m.labels, ["time", "x"]);
    assert_eq!(m.rows, [vec![0.0, 1.5], vec![0.01, -2.0]]);
    let (labels, rows) = testkit::read_mot("external_forces.mot");
    assert_eq!(labels[0], "time");
    assert_eq!(rows.len(), 201);
    assert!(rows.iter().all(|r| r.len() == labels.len()));
}

#[test]
fn csv_gaps_read_as_nan_and_the_strict_reader_names_the_bad_field() {
    let dir = tempfile::tempdir().expect("tmp");
    let p = dir.path().join("t.csv");
    std::fs::write(&p, "time,a\n0,1.25\n0.5,\n").expect("write");
    let (h, rows) = testkit::read_csv_with_gaps(&p);
    assert_eq!(h, ["time", "a"]);
    assert_eq!(rows[0], [0.0, 1.25]);
    assert!(rows[1][1].is_nan());
    let err = std::panic::catch_unwind(|| testkit::read_csv(&p)).expect_err("a gap");
    let msg = err.downcast_ref::<String>().expect("message");
    assert!(msg.contains("t.csv: data row 2, column 1"), "{msg}");
}

#[test]
fn the_example_model_is_the_four_dof_benchmark() {
    let m = testkit::model();
    assert_eq!((m.n_coords(), m.n_constraints()), (48, 44));
    assert!(testkit::model_json().contains("\"B4\""));
}

proptest::proptest! {
    #[test]
    fn uniform_stays_in_its_half_open_interval_and_is_reproducible(seed in 1u64..) {
        let (mut a, mut b) = (testkit::uniform(seed), testkit::uniform(seed));
        for _ in 0..64 {
            let x = a();
            proptest::prop_assert!((-0.5..0.5).contains(&x));
            proptest::prop_assert_eq!(x.to_bits(), b().to_bits());
        }
    }
}

#[test]
fn the_tip_force_acts_at_the_tip_marker_of_the_true_trc() {
    let tip = testkit::truth_point_force("tip");
    assert_eq!(
        (tip.time.len(), tip.force.len(), tip.point.len()),
        (201, 201, 201)
    );
    assert_eq!(tip.force[0], [0.0, 2.0, -5.0]);
    let markers = testkit::read_trc_m("markers_true.trc");
    let mut worst = 0.0f64;
    for (p, frame) in tip.point.iter().zip(&markers) {
        for d in 0..3 {
            worst = worst.max((p[d] - frame[4][d]).abs()); // TIP, the fifth marker
        }
    }
    assert!(worst < 1e-6, "{worst:e}");
}

#[test]
fn truth_torques_come_in_the_order_asked_and_an_unknown_joint_is_named() {
    let (t, fwd) = testkit::truth_torques(&["J1", "J2", "J3", "J4"]);
    let (_, rev) = testkit::truth_torques(&["J4", "J3", "J2", "J1"]);
    assert_eq!(t.len(), 201);
    for (a, b) in fwd.iter().zip(&rev) {
        let mut b = b.clone();
        b.reverse();
        assert_eq!(a, &b);
    }
    let err = std::panic::catch_unwind(|| testkit::truth_torques(&["J9"])).expect_err("J9");
    let msg = err.downcast_ref::<String>().expect("message");
    assert!(msg.contains("J9_tau"), "{msg}");
}
