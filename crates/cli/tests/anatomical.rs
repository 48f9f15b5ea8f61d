//! Issue 22 §3: joint angles and moments in the joint coordinate system from `kinecon
//! process`, on the real trial subject01_walk1 with the shipped subject01 template, against
//! OpenSim 4.6's `ik.mot` and `id.sto` (../shared/reference/opensim_gait: a reference, not a
//! truth — its model, gait2392, has its own hip centres and segment frames, so angles are
//! compared in shape and offset, moments in N·m/kg over right stance), and the tables'
//! internal consistency: N·m = N·m/kg × mass, and the knee's power equals its moment times
//! its angle rate (a central difference of joint_angles.csv).

mod common;

use common::{kinecon, read_csv, shared};
use std::path::{Path, PathBuf};

const MASS: f64 = 72.6;

fn data(name: &str) -> PathBuf {
    shared()
        .join("data/real/opensim-models_Gait2392")
        .join(name)
}

/// Calibrates the subject01 template and processes the walk into `dir` with `extra` args.
fn process(dir: &Path, extra: &[&str]) {
    let model = dir.join("subject01.json");
    kinecon()
        .args(["calibrate", "--template"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/subject01/template.json"))
        .arg("--static")
        .arg(data("subject01_static.trc"))
        .args(["--mass", "72.6", "--out"])
        .arg(&model)
        .assert()
        .success();
    kinecon()
        .args(["process", "--quiet", "--no-plots", "--model"])
        .arg(&model)
        .arg("--markers")
        .arg(data("subject01_walk1.trc"))
        .arg("--forces")
        .arg(data("subject01_walk1_grf.mot"))
        .args(extra)
        .arg("--out")
        .arg(dir.join("out"))
        .assert()
        .success();
}

fn column(t: &(Vec<String>, Vec<Vec<f64>>), name: &str) -> Vec<f64> {
    let j =
        t.0.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no column {name}"));
    t.1.iter().map(|r| r[j]).collect()
}

fn interp(t: &[f64], y: &[f64], x: f64) -> f64 {
    let k = t.partition_point(|&s| s <= x).clamp(1, t.len() - 1);
    let w = (x - t[k - 1]) / (t[k] - t[k - 1]);
    y[k - 1] * (1.0 - w) + y[k] * w
}

fn opensim(name: &str) -> formats::Table {
    formats::mot::read(shared().join("reference/opensim_gait").join(name)).expect("OpenSim file")
}

/// Mean, standard deviation and correlation of a − b.
fn compare(a: &[f64], b: &[f64]) -> (f64, f64, f64) {
    let n = a.len() as f64;
    let mean = |x: &[f64]| x.iter().sum::<f64>() / n;
    let (ma, mb) = (mean(a), mean(b));
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let md = mean(&d);
    let sd = (d.iter().map(|x| (x - md).powi(2)).sum::<f64>() / n).sqrt();
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    (md, sd, cov / (va * vb).sqrt())
}

#[test]
fn subject01_angles_and_moments_read_as_opensims() {
    let tmp = tempfile::tempdir().expect("tempdir");
    process(tmp.path(), &[]);
    let out = tmp.path().join("out");
    let angles = read_csv(&out.join("joint_angles.csv"));
    let moments = read_csv(&out.join("joint_moments.csv"));
    let time = column(&angles, "time");
    // the columns the issue names: flexion only for the revolute knees and ankles
    for c in [
        "hip_r_flexion",
        "hip_r_adduction",
        "hip_r_rotation",
        "knee_r_flexion",
        "ankle_r_flexion",
        "pelvis_tilt",
    ] {
        assert!(
            angles.0.iter().any(|h| h == c),
            "joint_angles.csv lacks {c}"
        );
    }
    assert!(!angles.0.iter().any(|h| h == "knee_r_adduction"));
    // knee flexion (positive) against OpenSim's knee_angle_r (flexion negative), at its rows:
    // the same curve (r ≥ 0.99, the difference's SD ≤ 2°) up to the frames' zero (≤ 6°)
    let ik = opensim("ik.mot");
    let t_ik = ik.column("time").expect("time");
    for side in ["r", "l"] {
        let ours = column(&angles, &format!("knee_{side}_flexion"));
        let theirs: Vec<f64> = ik
            .column(&format!("knee_angle_{side}"))
            .expect("knee angle")
            .iter()
            .map(|x| -x)
            .collect();
        let at: Vec<f64> = t_ik.iter().map(|&t| interp(&time, &ours, t)).collect();
        let (md, sd, r) = compare(&at, &theirs);
        eprintln!("knee_{side}_flexion − OpenSim: mean {md:.2}°, SD {sd:.2}°, r {r:.4}");
        assert!(
            r > 0.99 && sd < 2.5 && md.abs() < 6.0,
            "knee_{side}: {md} {sd} {r}"
        );
    }
    // sagittal moments over right stance 1 (0.620–1.404 s), N·m/kg: extensor (hip, knee) and
    // plantarflexor (ankle) positive here; OpenSim's generalised forces are positive in the
    // coordinate's sense (hip flexion, knee extension, ankle dorsiflexion)
    let id = opensim("id.sto");
    let t_id = id.column("time").expect("time");
    let mt = column(&moments, "time");
    for (ours, theirs, sign, bound) in [
        ("hip_r_flexion", "hip_flexion_r_moment", -1.0, 0.30),
        ("hip_r_adduction", "hip_adduction_r_moment", -1.0, 0.15),
        ("knee_r_flexion", "knee_angle_r_moment", 1.0, 0.10),
        ("ankle_r_flexion", "ankle_angle_r_moment", -1.0, 0.05),
    ] {
        let m = column(&moments, ours);
        let os = id.column(theirs).expect(theirs);
        let (a, b): (Vec<f64>, Vec<f64>) = t_id
            .iter()
            .zip(os)
            .filter(|(t, _)| (0.620..=1.404).contains(*t))
            .map(|(&t, &y)| (interp(&mt, &m, t), sign * y / MASS))
            .unzip();
        let rms =
            (a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
        let (_, _, r) = compare(&a, &b);
        eprintln!("{ours}: RMS vs OpenSim {rms:.3} N·m/kg, r {r:.3}");
        assert!(rms < bound && r > 0.9, "{ours}: RMS {rms}, r {r}");
    }
    // the stance ankle moment is plantarflexor, peaking at 1.3–1.8 N·m/kg (Winter 2009)
    let ankle = column(&moments, "ankle_r_flexion");
    let peak = ankle.iter().cloned().fold(f64::MIN, f64::max);
    assert!((1.3..1.8).contains(&peak), "ankle peak {peak}");
    pelvis_residual_as_opensims(&out, &id);
}

/// The pelvis residual force (the ground–pelvis joint's reaction: what the measured ground
/// reactions leave unexplained), RMS of its magnitude over OpenSim's whole ID span
/// (0.492–2.492 s, its 126 rows), against OpenSim's own (`pelvis_t{x,y,z}_force` of id.sto,
/// ground axes; 43.2 N, 6.1 % of body weight, as the reference's README states): issue 21 §7
/// asks that kinecon's not exceed it (measured: 41.7 N over the 120 frames in the span).
fn pelvis_residual_as_opensims(out: &Path, id: &formats::Table) {
    let rms = |v: &[[f64; 3]]| {
        (v.iter()
            .map(|f| f.iter().map(|x| x * x).sum::<f64>())
            .sum::<f64>()
            / v.len() as f64)
            .sqrt()
    };
    let t_id = id.column("time").expect("time");
    let comp = |c: &str| id.column(&format!("pelvis_t{c}_force")).expect(c);
    let (x, y, z) = (comp("x"), comp("y"), comp("z"));
    let theirs: Vec<[f64; 3]> = (0..t_id.len()).map(|k| [x[k], y[k], z[k]]).collect();
    let span = (t_id[0] - 1e-9)..=(t_id[t_id.len() - 1] + 1e-9);
    let loads = read_csv(&out.join("joint_loads.csv"));
    let t = column(&loads, "time");
    let f: Vec<Vec<f64>> = ["x", "y", "z"]
        .map(|c| column(&loads, &format!("ground_pelvis_F{c}")))
        .to_vec();
    let ours: Vec<[f64; 3]> = (0..t.len())
        .filter(|&k| span.contains(&t[k]) && f[0][k].is_finite())
        .map(|k| [f[0][k], f[1][k], f[2][k]])
        .collect();
    assert!(ours.len() >= 115, "{} frames in OpenSim's span", ours.len());
    let (a, b) = (rms(&ours), rms(&theirs));
    let weight = MASS * 9.80665;
    eprintln!(
        "pelvis residual RMS |F|: kinecon {a:.1} N ({:.1} % BW), OpenSim {b:.1} N ({:.1} % BW)",
        100.0 * a / weight,
        100.0 * b / weight
    );
    assert!(a <= b, "kinecon {a} N, OpenSim {b} N");
}

#[test]
fn the_tables_agree_with_each_other_and_the_options_are_honoured() {
    let tmp = tempfile::tempdir().expect("tempdir");
    process(tmp.path(), &["--mass", "80"]);
    let out = tmp.path().join("out");
    let per_kg = read_csv(&out.join("joint_moments.csv"));
    let nm = read_csv(&out.join("joint_moments_Nm.csv"));
    let powers = read_csv(&out.join("joint_powers.csv"));
    let angles = read_csv(&out.join("joint_angles.csv"));
    assert_eq!(per_kg.0, nm.0);
    // --mass 80 divides the N·m values
    let values = |t: &(Vec<String>, Vec<Vec<f64>>)| -> Vec<f64> {
        t.1.iter().flat_map(|r| r[1..].to_vec()).collect()
    };
    for (a, b) in values(&per_kg).iter().zip(&values(&nm)) {
        assert!(
            (a * 80.0 - b).abs() <= 1e-9 * (1.0 + b.abs()),
            "{a} × 80 vs {b}"
        );
    }
    // the knee's power = −m θ̇ (m: extensor moment, θ: flexion, rad/s) — a revolute joint's
    // whole relative motion is its flexion — by a central difference of the angles
    let t = column(&angles, "time");
    let th = column(&angles, "knee_r_flexion");
    let m = column(&nm, "knee_r_flexion");
    let p = column(&powers, "knee_r_power_W");
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for k in 1..t.len() - 1 {
        let rate = (th[k + 1] - th[k - 1]).to_radians() / (t[k + 1] - t[k - 1]);
        worst = worst.max((p[k] + m[k] * rate).abs());
        scale = scale.max(p[k].abs());
    }
    assert!(
        worst < 0.03 * scale,
        "knee power vs moment × rate: {worst} W of {scale} W"
    );
    // W/kg = W / 80
    let pk = column(&powers, "knee_r_power");
    assert!(pk
        .iter()
        .zip(&p)
        .all(|(a, b)| (a * 80.0 - b).abs() <= 1e-9 * (1.0 + b.abs())));
    // report.json records what was done
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("report"))
            .expect("json");
    assert_eq!(report["anatomical"]["written"], true);
    assert_eq!(report["anatomical"]["mass_kg"], 80.0);
    assert_eq!(report["anatomical"]["moments_in"], "jcs");
}

#[test]
fn a_model_without_anatomical_frames_writes_none_and_refuses_their_options() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let model = common::model_path();
    let markers = common::bench("markers_noisy_3mm.trc");
    let run = |extra: &[&str], out: &str| {
        let mut c = kinecon();
        c.args(["process", "--quiet", "--no-plots", "--model"])
            .arg(&model)
            .arg("--markers")
            .arg(&markers)
            .args(extra)
            .arg("--out")
            .arg(tmp.path().join(out));
        c.assert()
    };
    run(&[], "plain").success();
    assert!(!tmp.path().join("plain/joint_angles.csv").exists());
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("plain/report.json")).expect("report"),
    )
    .expect("json");
    assert_eq!(report["anatomical"]["written"], false);
    for extra in [&["--mass", "70"][..], &["--moments-in", "distal"][..]] {
        let a = run(extra, "opt").failure();
        let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
        assert!(err.contains("anatomical frames"), "{err}");
    }
    let a = run(&["--moments-in", "sideways"], "bad").failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("jcs, proximal, distal or global"), "{err}");
}

/// The walk processed in blocks of 64 frames (`block_frames`): a model with anatomical
/// frames keeps the whole trial's results for its gait outputs, which are those of the walk
/// processed whole (the blocks' smoothing is the whole trial's to round-off).
#[test]
fn a_walk_processed_in_blocks_gives_the_same_gait_outputs() {
    let (whole, blocks) = (
        tempfile::tempdir().expect("tempdir"),
        tempfile::tempdir().expect("tempdir"),
    );
    let settings = blocks.path().join("blocks.json");
    std::fs::write(&settings, r#"{"block_frames": 64}"#).expect("settings");
    process(whole.path(), &[]);
    process(
        blocks.path(),
        &["--settings", settings.to_str().expect("utf-8 path")],
    );
    for (file, tol) in [
        ("joint_angles.csv", 1e-6),
        ("joint_moments.csv", 1e-6),
        ("joint_powers.csv", 1e-5),
        ("kinematics.csv", 1e-8),
    ] {
        let (a, b) = (
            read_csv(&whole.path().join("out").join(file)),
            read_csv(&blocks.path().join("out").join(file)),
        );
        assert_eq!(a.0, b.0, "{file}: columns");
        assert_eq!(a.1.len(), b.1.len(), "{file}: rows");
        let mut worst: f64 = 0.0;
        for (ra, rb) in a.1.iter().zip(&b.1) {
            for (x, y) in ra.iter().zip(rb) {
                assert_eq!(x.is_finite(), y.is_finite(), "{file}");
                if x.is_finite() {
                    worst = worst.max((x - y).abs());
                }
            }
        }
        assert!(worst <= tol, "{file}: blocks differ by {worst:e}");
    }
    let cycles = |d: &Path| std::fs::read_to_string(d.join("out/gait_cycles.csv")).is_ok();
    assert!(cycles(whole.path()) == cycles(blocks.path()));
}
