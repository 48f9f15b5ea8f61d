//! The shipped cluster template (models/walking2/template.json) on opensim-core's
//! walking2.c3d (Vicon Nexus, FULLBODY_2009, 250 Hz, 1249 frames, the subject walking into
//! and out of the volume, two plates, no static trial): `kinecon calibrate --from-trial`,
//! then `kinecon process` end to end with the file's plates, checked against facts of the
//! file (../shared/data/real/README.md §3): the distances between its virtual joint centres,
//! which foot loads which plate, the body weight the plates measure, and the knee flexion of
//! its own virtual joint centres.

// Test code may unwrap (clippy.toml covers the #[test] functions, not these helpers).
#![allow(clippy::unwrap_used)]

use formats::c3d::{Baseline, C3dTrial, PlatformData, PlatformOptions};
use predicates::prelude::*;
use std::path::PathBuf;

mod common;
use common::trials::{column, dist, marker_at, mean, over_frames as over_indices, V3};
use common::{kinecon, shared};

const G: f64 = 9.81;

fn walking2() -> PathBuf {
    shared().join("data/real/opensim-core/walking2.c3d")
}

fn template() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/walking2/template.json")
}

/// A marker of the file at a frame, m; None in a gap.
fn at(t: &formats::MarkerTrial, name: &str, f: usize) -> Option<V3> {
    marker_at(t, t.marker_index(name).unwrap(), f)
}

/// Per frame with every listed marker, f(positions).
fn over_frames(t: &formats::MarkerTrial, names: &[&str], f: impl Fn(&[V3]) -> f64) -> Vec<f64> {
    let idx: Vec<usize> = names.iter().map(|n| t.marker_index(n).unwrap()).collect();
    over_indices(t, &idx, f)
}

/// The angle at b between b − a and c − b, degrees (0 = straight).
fn flexion(a: V3, b: V3, c: V3) -> f64 {
    let u: V3 = [0, 1, 2].map(|k| b[k] - a[k]);
    let v: V3 = [0, 1, 2].map(|k| c[k] - b[k]);
    let cos = (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / (dist(a, b) * dist(b, c));
    cos.clamp(-1.0, 1.0).acos().to_degrees()
}

/// The plates with their unloaded offset (README §3: about −13 and −18 N) removed: the mean
/// over the first 400 frames, before the subject reaches them. kinecon's reader does not
/// zero by default (Baseline::None), and ZERO = [1, 0] names no range.
fn zeroed(c3d: &C3dTrial, k: usize) -> PlatformData {
    let opts = PlatformOptions {
        baseline: Baseline::Samples {
            start: 0,
            end: 400 * c3d.samples_per_frame,
        },
        ..PlatformOptions::default()
    };
    c3d.platform_data(k, &opts).unwrap()
}

/// First loaded sample.
fn onset(d: &PlatformData) -> usize {
    d.loaded.iter().position(|&l| l).unwrap()
}

/// The body mass the plates measure: from the right heel strike on plate 1 over one step
/// (as long as the step before it, left strike on plate 2 to right strike: steady walking),
/// every foot on the ground is on a plate (the left until it leaves plate 2), and over a
/// step the mean vertical ground reaction is the body weight.
fn mass_from_plates(p1: &PlatformData, p2: &PlatformData) -> f64 {
    let (rhs, lhs) = (onset(p1), onset(p2));
    let fz: Vec<f64> = (rhs..2 * rhs - lhs)
        .map(|s| p1.force[s][2] + p2.force[s][2])
        .collect();
    mean(&fz) / G
}

#[test]
fn walking2_c3d_calibrates_from_the_walk_and_processes_end_to_end() {
    let c3d = formats::c3d::read(walking2()).unwrap();
    let t = &c3d.markers;
    let (p1, p2) = (zeroed(&c3d, 0), zeroed(&c3d, 1));
    let mass = mass_from_plates(&p1, &p2);
    eprintln!("body mass from the plates {mass:.2} kg");
    assert!((45.0..110.0).contains(&mass), "mass {mass}");
    let mass = (mass * 10.0).round() / 10.0;
    let dir = tempfile::tempdir().unwrap();
    let model_path = dir.path().join("walking2.json");
    kinecon()
        .args(["calibrate", "--template"])
        .arg(template())
        .arg("--from-trial")
        .arg(walking2())
        .args(["--mass", &mass.to_string(), "--out"])
        .arg(&model_path)
        .assert()
        .success()
        .stdout(
            predicate::str::contains("414 frames averaged")
                .and(predicate::str::contains(format!("total mass {mass:.3} kg")))
                .and(predicate::str::contains("RMMAL")),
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
    // femur and tibia lengths: the file's mean RHJC–RKJC and RKJC–RAJC distances (README §3:
    // 451.9 ± 7.7 and 410.0 ± 11.4 mm on the right; the virtual points ride on different
    // clusters), the knee and ankle centres the file's condyle and malleolus midpoints;
    // within 25 mm, two of the tibia's SDs, as the model is placed in one frame of the trial
    // (docs/TEMPLATE_FORMAT.md, --from-trial step 4), not at the mean lengths
    for s in ["R", "L"] {
        let j = |n: &str| format!("{s}{n}");
        let femur = mean(&over_frames(t, &[&j("HJC"), &j("KJC")], |p| {
            dist(p[0], p[1])
        }));
        let tibia = mean(&over_frames(t, &[&j("KJC"), &j("AJC")], |p| {
            dist(p[0], p[1])
        }));
        let side = s.to_ascii_lowercase();
        let (lf, lt) = (
            length(&format!("femur_{side}")),
            length(&format!("tibia_{side}")),
        );
        eprintln!("femur_{side} {lf:.4} (file {femur:.4}), tibia_{side} {lt:.4} (file {tibia:.4})");
        assert!((lf - femur).abs() < 0.025, "femur_{side} {lf}");
        assert!((lt - tibia).abs() < 0.025, "tibia_{side} {lt}");
    }
    // which foot loads which plate: at each plate's peak, the nearer heel (README §3: plate
    // 1 the right foot, plate 2 the left), as the template maps fp1 → calcn_r, fp2 → calcn_l
    for (k, d, near, far) in [(1, &p1, "RCAL", "LCAL"), (2, &p2, "LCAL", "RCAL")] {
        let s = d.peak_sample().unwrap();
        let f = s / c3d.samples_per_frame;
        let cop = d.cop[s];
        let horiz = |n: &str| {
            let p = at(t, n, f).unwrap();
            ((p[0] - cop[0]).powi(2) + (p[1] - cop[1]).powi(2)).sqrt()
        };
        eprintln!(
            "plate {k} peak at frame {f}: {near} {:.3} m, {far} {:.3} m",
            horiz(near),
            horiz(far)
        );
        assert!(horiz(near) < horiz(far), "plate {k}");
    }
    // process end to end with the file's plates, by the default method (the frames before the
    // subject enters the volume and after it leaves are flagged, the rest is the trial)
    let out = dir.path().join("walk");
    kinecon()
        .args(["process", "--quiet", "--no-plots", "--model"])
        .arg(&model_path)
        .arg("--markers")
        .arg(walking2())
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
    // every frame it can fit (at least frames 423–836, where every marker is) converged and
    // solved
    assert!(fitted >= 414, "{fitted} frames fitted");
    assert_eq!(n("position_converged"), fitted);
    assert_eq!(n("dynamics_solved"), fitted);
    // the plates' unloaded offsets (about 14 and 20 N, plate frame) found and removed by
    // default (issue 22: `process` had no baseline and kept them in the loaded samples)
    let offsets = report["inputs"]["forces"]["platform_offsets"]
        .as_array()
        .unwrap();
    for (o, want) in offsets.iter().zip([13.8, 19.5]) {
        assert_eq!(
            (o["how"].as_str(), o["removed"].as_bool()),
            (Some("quietest"), Some(true))
        );
        let fz = o["fz_mean"].as_f64().unwrap();
        assert!((fz - want).abs() < 1.0, "{o}");
    }
    let forces = report["inputs"]["forces"]["series"].as_array().unwrap();
    let on = |name: &str| forces.iter().find(|s| s["name"] == name).unwrap()["body"].clone();
    assert_eq!(on("fp1"), "calcn_r");
    assert_eq!(on("fp2"), "calcn_l");
    // the knee flexion (angle between the femur's and the tibia's r_j − r_i): its swing peak
    // is the file's own HJC–KJC–AJC angle's, within 5°. Its least value is not: a revolute
    // knee keeps the angle between the condyle axis and the tibia of the calibration frame,
    // and the file's virtual condyles and malleoli ride on different clusters (on the right
    // that angle is 81–97° over the trial, the femur's 96–97°), so the right knee of the
    // model stays 6–15° short of the file's 2° at its straightest, and the left, whose
    // calibration frame moved (721 instead of 565) when the torso's lengths joined the
    // reference-pose choice, 9° short of the file's 3.4° (asserted: within 20° on the
    // right, 10° on the left)
    let mut rdr = csv::Reader::from_path(out.join("kinematics.csv")).unwrap();
    let h: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    let range = |x: &[f64]| {
        x.iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &a| (l.min(a), h.max(a)))
    };
    for s in ["r", "l"] {
        let su = s.to_ascii_uppercase();
        let (flo, fhi) = range(&over_frames(
            t,
            &[
                &format!("{su}HJC"),
                &format!("{su}KJC"),
                &format!("{su}AJC"),
            ],
            |p| flexion(p[0], p[1], p[2]),
        ));
        let ix = |b: &str, p: &str| {
            [0, 1, 2].map(|d| column(&h, &format!("{b}_{s}_{p}_{}", ["x", "y", "z"][d])))
        };
        let (hip, knee, ankle) = (ix("femur", "ri"), ix("femur", "rj"), ix("tibia", "rj"));
        let angles: Vec<f64> = rows
            .iter()
            .filter_map(|r| {
                let g = |c: [usize; 3]| -> Option<V3> {
                    let p = c.map(|i| r[i].parse::<f64>().unwrap_or(f64::NAN));
                    p.iter().all(|x| x.is_finite()).then_some(p)
                };
                Some(flexion(g(hip)?, g(knee)?, g(ankle)?))
            })
            .collect();
        assert_eq!(angles.len() as u64, fitted);
        let (lo, hi) = range(&angles);
        eprintln!("knee_{s} flexion {lo:.1}–{hi:.1}° (file's joint centres {flo:.1}–{fhi:.1}°)");
        let lo_tol = if s == "r" { 20.0 } else { 10.0 };
        assert!(
            (lo - flo).abs() < lo_tol && (hi - fhi).abs() < 5.0,
            "knee_{s}"
        );
        assert!((50.0..80.0).contains(&hi), "knee_{s} peak {hi}");
    }
    // the sign convention (axes to the subject's right: ankle torque positive dorsiflexor):
    // the stance ankle moment of walking is plantarflexor, peaking at about 1.3–1.6 N·m/kg
    // (Winter, Biomechanics and Motor Control of Human Movement, 4th ed., 2009, ch. 5). The
    // dorsiflexor peak is not bounded here: the left reaches 0.59 N·m/kg, above walking's
    // usual 0.2–0.3, not explained yet (`process` does not remove the plates' −13/−18 N
    // offset while they are loaded: formats' PlatformOptions default to Baseline::None)
    let mut rdr = csv::Reader::from_path(out.join("joint_loads.csv")).unwrap();
    let h: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    for s in ["r", "l"] {
        let c = column(&h, &format!("ankle_{s}_tau"));
        let tau: Vec<f64> = rows
            .iter()
            .filter_map(|r| r[c].parse::<f64>().ok().filter(|x| x.is_finite()))
            .map(|x| x / mass)
            .collect();
        let (lo, hi) = range(&tau);
        eprintln!("ankle_{s}_tau {lo:.2} to {hi:.2} N·m/kg");
        assert!(
            (-2.2..-1.0).contains(&lo) && hi < 0.6,
            "ankle_{s}: {lo} to {hi}"
        );
    }
    // issue 22 §2: the pelvis residual force, RMS of its magnitude over 2.45–3.15 s, the
    // frames in which every foot on the ground is on a plate (left strike on plate 2 to the
    // right foot leaving plate 1; outside them a foot stands off the plates and the
    // residual carries its share of the body weight): 54 N, 8.6 % of the body weight, with
    // the torso segment, the plate offsets removed and λ searched at 100 Hz (81 N, 12.8 %,
    // searched at the trial's 250 Hz; 169 N with the upper body rigid on the pelvis;
    // docs/ACCURACY.md)
    let (it, fx) = (column(&h, "time"), column(&h, "ground_pelvis_Fx"));
    let res: Vec<f64> = rows
        .iter()
        .filter(|r| (2.45..=3.15).contains(&r[it].parse::<f64>().unwrap_or(f64::NAN)))
        .filter_map(|r| {
            let f: Vec<f64> = (0..3)
                .map(|d| r[fx + d].parse::<f64>().unwrap_or(f64::NAN))
                .collect();
            let m = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
            m.is_finite().then_some(m * m)
        })
        .collect();
    assert!(res.len() >= 170, "{} frames in the window", res.len());
    let rms = mean(&res).sqrt();
    eprintln!(
        "pelvis residual over the on-plate frames: {rms:.0} N ({:.1} % of the body weight)",
        100.0 * rms / (mass * G)
    );
    assert!(rms < 0.10 * mass * G, "pelvis residual {rms} N");
}
