//! The shipped Plug-in Gait template (models/plugin_gait/template.json) on BTK's Gait.c3d
//! (Motion Analysis, 100 Hz, no static trial): `kinecon calibrate --from-trial` with the
//! subject measurements taken from the file's own markers (the file has no PROCESSING
//! group), then `kinecon process` end to end with the file's two TYPE-4 plates, checked
//! against facts of the file: the joint-centre distances its medial and lateral markers
//! give, which foot loads which plate, and a walking knee's flexion range.

// Test code may unwrap (clippy.toml covers the #[test] functions, not these helpers).
#![allow(clippy::unwrap_used)]

use predicates::prelude::*;
use std::path::PathBuf;

mod common;
use common::trials::{column, dist, marker_at as at, mean, mid, over_frames, V3};
use common::{kinecon, shared};

/// Gait.c3d records no body mass; an adult's 70 kg is assumed (the check is that the model
/// carries exactly the mass it is given).
const MASS: f64 = 70.0;
/// Plug-in Gait's default marker diameter (the file does not record its markers' size).
const MARKER_DIAMETER: f64 = 0.014;

fn gait() -> PathBuf {
    shared().join("data/real/BTKData/Gait.c3d")
}

fn template() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/plugin_gait/template.json")
}

/// The file's indices (../shared/data/real/README.md §4): ASIS, lateral and medial knee and
/// ankle markers, toe, per side.
struct Side {
    asis: usize,
    knee: usize,
    knee_med: usize,
    ankle: usize,
    ankle_med: usize,
    toe: usize,
}

const RIGHT: Side = Side {
    asis: 7,
    knee: 11,
    knee_med: 22,
    ankle: 13,
    ankle_med: 23,
    toe: 15,
};
const LEFT: Side = Side {
    asis: 8,
    knee: 17,
    knee_med: 24,
    ankle: 19,
    ankle_med: 25,
    toe: 21,
};

/// The measurements from the file's markers: knee and ankle widths = the mean distance
/// between the lateral and medial marker centres less one marker diameter; leg length =
/// the longest ASIS–medial-malleolus distance of the trial (the leg straight).
fn measurements(t: &formats::MarkerTrial) -> Vec<String> {
    let mut out = vec![format!("marker_diameter={MARKER_DIAMETER}")];
    for (s, side) in [("r", RIGHT), ("l", LEFT)] {
        let kw = mean(&over_frames(t, &[side.knee, side.knee_med], |p| {
            dist(p[0], p[1])
        }));
        let aw = mean(&over_frames(t, &[side.ankle, side.ankle_med], |p| {
            dist(p[0], p[1])
        }));
        let leg = over_frames(t, &[side.asis, side.ankle_med], |p| dist(p[0], p[1]))
            .into_iter()
            .fold(0.0, f64::max);
        out.push(format!("knee_width_{s}={}", kw - MARKER_DIAMETER));
        out.push(format!("ankle_width_{s}={}", aw - MARKER_DIAMETER));
        out.push(format!("leg_length_{s}={leg}"));
    }
    out
}

#[test]
fn gait_c3d_calibrates_from_the_walk_and_processes_end_to_end() {
    let c3d = formats::c3d::read(gait()).unwrap();
    let t = &c3d.markers;
    let dir = tempfile::tempdir().unwrap();
    let model_path = dir.path().join("gait.json");
    let mut cmd = kinecon();
    cmd.args(["calibrate", "--template"])
        .arg(template())
        .arg("--from-trial")
        .arg(gait())
        .args(["--mass", &MASS.to_string(), "--out"])
        .arg(&model_path);
    for m in measurements(t) {
        cmd.args(["--subject", &m]);
    }
    cmd.assert().success().stdout(
        predicate::str::contains("frames averaged")
            .and(predicate::str::contains("total mass 70.000 kg"))
            .and(predicate::str::contains("RKNE#2")),
    );
    let model = natcoord::Model::from_file(&model_path).unwrap();
    let total: f64 = model.bodies().iter().map(|b| b.inertia.mass).sum();
    assert!((total - MASS).abs() < 1e-9, "total mass {total}");
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model_path).unwrap()).unwrap();
    let body = |n: &str| {
        let b = file["bodies"]
            .as_array()
            .unwrap()
            .iter()
            .find(|b| b["name"] == n)
            .unwrap();
        let v = |k: &str| -> V3 { [0, 1, 2].map(|d| b[k][d].as_f64().unwrap()) };
        dist(v("ri"), v("rj"))
    };
    // the chord's knee and ankle centres are the lateral markers moved δ = half the
    // lateral–medial distance inwards: the shank and foot lengths are those of the
    // epicondyle and malleolus midpoints in the file, within 15 mm
    for (s, side) in [("r", RIGHT), ("l", LEFT)] {
        let shank = mean(&over_frames(
            t,
            &[side.knee, side.knee_med, side.ankle, side.ankle_med],
            |p| dist(mid(p[0], p[1]), mid(p[2], p[3])),
        ));
        let foot = mean(&over_frames(
            t,
            &[side.ankle, side.ankle_med, side.toe],
            |p| dist(mid(p[0], p[1]), p[2]),
        ));
        let (ls, lf) = (body(&format!("tibia_{s}")), body(&format!("calcn_{s}")));
        eprintln!("tibia_{s} {ls:.4} m (midpoints {shank:.4}), calcn_{s} {lf:.4} m (midpoint to toe {foot:.4})");
        assert!((ls - shank).abs() < 0.03, "tibia_{s} {ls} vs {shank}");
        assert!((lf - foot).abs() < 0.03, "calcn_{s} {lf} vs {foot}");
    }
    // which foot loads which plate: at each plate's peak, the nearer heel (README §4: plate
    // 1 the left foot, plate 2 the right), as the template maps fp1 → calcn_l, fp2 → calcn_r
    let opts = formats::PlatformOptions::default();
    for (k, near, far) in [(0, 20usize, 14usize), (1, 14, 20)] {
        let d = c3d.platform_data(k, &opts).unwrap();
        let s = d.peak_sample().unwrap();
        let f = s / c3d.samples_per_frame;
        let cop = d.cop[s];
        let horiz = |i: usize| {
            let p = at(t, i, f).unwrap();
            ((p[0] - cop[0]).powi(2) + (p[1] - cop[1]).powi(2)).sqrt()
        };
        assert!(horiz(near) < horiz(far), "plate {}", k + 1);
    }
    // process end to end with the file's plates, by the default method (the frames before the
    // subject enters the volume and after it leaves are flagged, the rest is the trial)
    let out = dir.path().join("walk");
    kinecon()
        .args(["process", "--quiet", "--no-plots", "--model"])
        .arg(&model_path)
        .arg("--markers")
        .arg(gait())
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    // a recorded trial of good markers: the outlier screening (issue 23) removes nothing
    assert_eq!(report["outliers"]["samples"], 0, "{}", report["outliers"]);
    assert_eq!(
        report["settings"]["sequence"], "joint_angles",
        "the default ran"
    );
    let sm = &report["summary"];
    let n = |k: &str| sm[k].as_u64().unwrap();
    let fitted = n("frames") - n("flagged_frames");
    // every frame it can fit (the subject is in the volume in frames 137–322) converged and solved
    assert!(fitted >= 186, "{fitted} frames fitted");
    assert_eq!(n("position_converged"), fitted);
    assert_eq!(n("dynamics_solved"), fitted);
    let forces = report["inputs"]["forces"]["series"].as_array().unwrap();
    let on = |name: &str| forces.iter().find(|s| s["name"] == name).unwrap()["body"].clone();
    assert_eq!(on("fp1"), "calcn_l");
    assert_eq!(on("fp2"), "calcn_r");
    // the knee flexion (angle between the femur's and the tibia's r_j − r_i) of a walk: near
    // straight at heel strike, 50–75° in swing
    let mut rdr = csv::Reader::from_path(out.join("kinematics.csv")).unwrap();
    let h: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    for s in ["r", "l"] {
        let ix = |b: &str, p: &str| {
            [0, 1, 2].map(|d| column(&h, &format!("{b}_{s}_{p}_{}", ["x", "y", "z"][d])))
        };
        let (fi, fj, ti, tj) = (
            ix("femur", "ri"),
            ix("femur", "rj"),
            ix("tibia", "ri"),
            ix("tibia", "rj"),
        );
        let mut angles = Vec::new();
        let mut rdr = csv::Reader::from_path(out.join("kinematics.csv")).unwrap();
        for r in rdr.records() {
            let r = r.unwrap();
            let g = |c: [usize; 3]| -> V3 { c.map(|i| r[i].parse::<f64>().unwrap_or(f64::NAN)) };
            let (a, b) = (g(fj), g(fi));
            let (c, d) = (g(tj), g(ti));
            let u: V3 = [0, 1, 2].map(|k| a[k] - b[k]);
            let v: V3 = [0, 1, 2].map(|k| c[k] - d[k]);
            let cos = (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / (dist(a, b) * dist(c, d));
            if cos.is_finite() {
                angles.push(cos.clamp(-1.0, 1.0).acos().to_degrees());
            }
        }
        assert_eq!(angles.len() as u64, fitted);
        let (lo, hi) = angles
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &a| (l.min(a), h.max(a)));
        assert!(
            lo < 10.0 && (50.0..75.0).contains(&hi),
            "knee_{s}: {lo}–{hi}°"
        );
    }
}

#[test]
fn without_processing_the_mass_and_every_measurement_must_be_given() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("gait.json");
    let base = || {
        let mut c = kinecon();
        c.args(["calibrate", "--template"])
            .arg(template())
            .arg("--from-trial")
            .arg(gait())
            .arg("--out")
            .arg(&out);
        c
    };
    // Gait.c3d has no PROCESSING:Bodymass
    base()
        .assert()
        .failure()
        .stderr(predicate::str::contains("--mass").and(predicate::str::contains("Bodymass")));
    // a measurement nobody gives is named with the point that needs it
    base()
        .args(["--mass", "70", "--subject", "marker_diameter=0.014"])
        .assert()
        .failure()
        .stderr(
            predicate::str::contains("`leg_length_r`").and(predicate::str::contains("points.hip_")),
        );
    assert!(!out.exists());
}
