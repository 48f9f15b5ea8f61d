//! The shipped IOR/CAST template (models/ior_cast/template.json) on ezc3d's Qualisys.c3d
//! (Qualisys, 200 Hz, 340 frames, no gaps, two AMTI plates, no static trial): `kinecon
//! calibrate --from-trial`, then `kinecon process` end to end with the file's plates, checked
//! against facts of the file (../shared/data/real/README.md §2): the epicondyle and malleolus
//! midpoint distances, which foot loads which plate, the stance phases against the file's
//! EVENT group, the body weight the plates measure, and a walking knee's flexion range.

// Test code may unwrap (clippy.toml covers the #[test] functions, not these helpers).
#![allow(clippy::unwrap_used)]

use predicates::prelude::*;
use std::path::PathBuf;

mod common;
use common::trials::{column, dist, marker_at, mean, mid, V3};
use common::{kinecon, shared};

const G: f64 = 9.81;
/// The first frame of the file is C3D frame 704 at 200 Hz (README §2): t = 3.52 s.
const T0: f64 = 3.52;
/// The file's EVENT group (README §2, read with ezc3d; kinecon does not read EVENT), s from
/// the start of the capture: left heel strike, left toe off, right heel strike, right toe off.
const LHS: f64 = 3.590;
const LTO: f64 = 4.160;
const RHS: f64 = 4.050;
const RTO: f64 = 4.650;
const NEXT_LHS: f64 = 4.535;

fn qualisys() -> PathBuf {
    shared().join("data/real/ezc3d-testFiles/Qualisys.c3d")
}

fn template() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/ior_cast/template.json")
}

/// A marker of the file at a frame, m (the file has no gaps).
fn at(t: &formats::MarkerTrial, name: &str, f: usize) -> V3 {
    marker_at(t, t.marker_index(name).unwrap(), f).expect("the file has no gaps")
}

/// The body mass the plates measure: over the step from right heel strike to the next left
/// heel strike both feet are on the plates (the left until its toe off on plate 1, the right
/// on plate 2), and over a step of steady walking the mean vertical ground reaction is the
/// body weight (the vertical velocity of the centre of mass repeats step to step).
fn mass_from_plates(c3d: &formats::c3d::C3dTrial) -> f64 {
    let opts = formats::PlatformOptions::default();
    let (p1, p2) = (
        c3d.platform_data(0, &opts).unwrap(),
        c3d.platform_data(1, &opts).unwrap(),
    );
    let sample = |t: f64| ((t - T0) * p1.rate_hz).round() as usize;
    let fz: Vec<f64> = (sample(RHS)..sample(NEXT_LHS))
        .map(|s| p1.force[s][2] + p2.force[s][2])
        .collect();
    mean(&fz) / G
}

/// First and last time a plate is loaded (above the reader's 20 N threshold), s.
fn stance(d: &formats::c3d::PlatformData) -> (f64, f64) {
    let first = d.loaded.iter().position(|&l| l).unwrap();
    let last = d.loaded.iter().rposition(|&l| l).unwrap();
    let t = |s: usize| d.start_time + s as f64 / d.rate_hz;
    (t(first), t(last))
}

#[test]
fn qualisys_c3d_calibrates_from_the_walk_and_processes_end_to_end() {
    let c3d = formats::c3d::read(qualisys()).unwrap();
    let t = &c3d.markers;
    assert!(
        (t.time(0) - T0).abs() < 1e-9,
        "first frame at {} s",
        t.time(0)
    );
    let mass = mass_from_plates(&c3d);
    eprintln!("body mass from the plates {mass:.2} kg");
    assert!((45.0..110.0).contains(&mass), "mass {mass}");
    let mass = (mass * 10.0).round() / 10.0;
    let dir = tempfile::tempdir().unwrap();
    let model_path = dir.path().join("qualisys.json");
    kinecon()
        .args(["calibrate", "--template"])
        .arg(template())
        .arg("--from-trial")
        .arg(qualisys())
        .args(["--mass", &mass.to_string(), "--out"])
        .arg(&model_path)
        .assert()
        .success()
        .stdout(
            predicate::str::contains("frames averaged")
                .and(predicate::str::contains(format!("total mass {mass:.3} kg")))
                .and(predicate::str::contains("L_FME"))
                .and(predicate::str::contains("anatomical")),
        );
    let model = natcoord::Model::from_file(&model_path).unwrap();
    let total: f64 = model.bodies().iter().map(|b| b.inertia.mass).sum();
    assert!((total - mass).abs() < 1e-9, "total mass {total}");
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model_path).unwrap()).unwrap();
    let length = |n: &str| {
        let b = file["bodies"]
            .as_array()
            .unwrap()
            .iter()
            .find(|b| b["name"] == n)
            .unwrap();
        let v = |k: &str| -> V3 { [0, 1, 2].map(|d| b[k][d].as_f64().unwrap()) };
        dist(v("ri"), v("rj"))
    };
    // the shank and foot lengths are the file's mean epicondyle-midpoint to malleolus-midpoint
    // and malleolus-midpoint to metatarsal-head-midpoint distances (soft tissue moves them by
    // a few mm: README §2 gives FLE–FME 109.9 ± 3.1 mm)
    for s in ["R", "L"] {
        let m = |n: &str, f: usize| at(t, &format!("{s}_{n}"), f);
        let frames = 0..t.n_frames;
        let shank: Vec<f64> = frames
            .clone()
            .map(|f| dist(mid(m("FLE", f), m("FME", f)), mid(m("FAL", f), m("TAM", f))))
            .collect();
        let foot: Vec<f64> = frames
            .map(|f| dist(mid(m("FAL", f), m("TAM", f)), mid(m("FM1", f), m("FM5", f))))
            .collect();
        let side = s.to_ascii_lowercase();
        let (ls, lf) = (
            length(&format!("tibia_{side}")),
            length(&format!("calcn_{side}")),
        );
        eprintln!(
            "tibia_{side} {ls:.4} m (markers {:.4}), calcn_{side} {lf:.4} m (markers {:.4})",
            mean(&shank),
            mean(&foot)
        );
        assert!((ls - mean(&shank)).abs() < 0.01, "tibia_{side} {ls}");
        assert!((lf - mean(&foot)).abs() < 0.01, "calcn_{side} {lf}");
    }
    // which foot loads which plate: at each plate's peak, the nearer heel (README §2: plate
    // 1 the left foot, plate 2 the right), as the template maps fp1 → calcn_l, fp2 → calcn_r;
    // and each plate's loaded span starts at that foot's heel strike and ends near its toe off
    let opts = formats::PlatformOptions::default();
    for (k, near, far, (hs, to)) in [
        (0, "L_FCC", "R_FCC", (LHS, LTO)),
        (1, "R_FCC", "L_FCC", (RHS, RTO)),
    ] {
        let d = c3d.platform_data(k, &opts).unwrap();
        let s = d.peak_sample().unwrap();
        let f = s / c3d.samples_per_frame;
        let cop = d.cop[s];
        let horiz = |n: &str| {
            let p = at(t, n, f);
            ((p[0] - cop[0]).powi(2) + (p[1] - cop[1]).powi(2)).sqrt()
        };
        assert!(horiz(near) < horiz(far), "plate {}", k + 1);
        let (on, off) = stance(&d);
        eprintln!(
            "plate {} loaded {on:.3}–{off:.3} s (events {hs}–{to})",
            k + 1
        );
        assert!((on - hs).abs() < 0.03, "plate {} on at {on} s", k + 1);
        assert!((off - to).abs() < 0.06, "plate {} off at {off} s", k + 1);
    }
    // process end to end with the file's plates, with the default sequence (joint_angles)
    let out = dir.path().join("walk");
    kinecon()
        .args(["process", "--quiet", "--no-plots", "--model"])
        .arg(&model_path)
        .arg("--markers")
        .arg(qualisys())
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    // a recorded trial of good markers: the outlier screening (issue 23) removes nothing
    assert_eq!(report["outliers"]["samples"], 0, "{}", report["outliers"]);
    let sm = &report["summary"];
    let n = |k: &str| sm[k].as_u64().unwrap();
    // no gaps: every one of the 340 frames is fitted, converged and solved
    assert_eq!(n("frames"), 340);
    assert_eq!(n("flagged_frames"), 0);
    assert_eq!(n("position_converged"), 340);
    assert_eq!(n("dynamics_solved"), 340);
    assert_eq!(report["settings"]["sequence"], "joint_angles");
    let forces = report["inputs"]["forces"]["series"].as_array().unwrap();
    let on = |name: &str| forces.iter().find(|s| s["name"] == name).unwrap()["body"].clone();
    assert_eq!(on("fp1"), "calcn_l");
    assert_eq!(on("fp2"), "calcn_r");
    // the knee flexion (angle between the femur's and the tibia's r_j − r_i) of a walk: near
    // straight at heel strike, 50–75° in swing
    let mut rdr = csv::Reader::from_path(out.join("kinematics.csv")).unwrap();
    let h: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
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
        let angles: Vec<f64> = rows
            .iter()
            .map(|r| {
                let g = |c: [usize; 3]| -> V3 { c.map(|i| r[i].parse::<f64>().unwrap()) };
                let u: V3 = [0, 1, 2].map(|k| g(fj)[k] - g(fi)[k]);
                let v: V3 = [0, 1, 2].map(|k| g(tj)[k] - g(ti)[k]);
                let cos = (u[0] * v[0] + u[1] * v[1] + u[2] * v[2])
                    / (dist(g(fj), g(fi)) * dist(g(tj), g(ti)));
                cos.clamp(-1.0, 1.0).acos().to_degrees()
            })
            .collect();
        let (lo, hi) = angles
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &a| (l.min(a), h.max(a)));
        eprintln!("knee_{s} flexion {lo:.1}–{hi:.1}°");
        assert!(
            lo < 10.0 && (50.0..75.0).contains(&hi),
            "knee_{s}: {lo}–{hi}°"
        );
    }
    // the sign convention (docs/TEMPLATE_FORMAT.md: axes to the subject's right, ankle
    // torque positive dorsiflexor): in walking the stance ankle moment is plantarflexor,
    // peaking at about 1.3–1.6 N·m/kg (Winter, Biomechanics and Motor Control of Human
    // Movement, 4th ed., 2009, ch. 5), and never a large dorsiflexor one
    let mut rdr = csv::Reader::from_path(out.join("joint_loads.csv")).unwrap();
    let h: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    for s in ["r", "l"] {
        let c = column(&h, &format!("ankle_{s}_tau"));
        let tau: Vec<f64> = rows
            .iter()
            .map(|r| r[c].parse::<f64>().unwrap() / mass)
            .collect();
        let (lo, hi) = tau
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &a| (l.min(a), h.max(a)));
        eprintln!("ankle_{s}_tau {lo:.2} to {hi:.2} N·m/kg");
        assert!(
            (-2.0..-1.0).contains(&lo) && hi < 0.3,
            "ankle_{s}: {lo} to {hi}"
        );
    }
}
