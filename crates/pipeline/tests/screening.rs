//! Properties of the marker screening (issue 23 §3, `outliers.rs`) on the four-DOF example
//! model, whose markers are moved rigidly (every frame a random rotation and translation of
//! the reference pose: the distances between markers of one body are the model's) with a
//! little noise:
//!
//! * one sample displaced by ≥ 0.3 m is found — that marker in that frame, nothing else;
//! * the trial scaled by 10, 100, 1000 or their inverses is refused with `MarkerScale`
//!   carrying the factor; scaled by 0.6–1.6 it is not.

use pipeline::{process, PipelineError, ProcessSettings, TrialInput};
use proptest::prelude::*;

type V3 = [f64; 3];

fn model() -> natcoord::Model {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/four_dof/model.json"
    );
    natcoord::Model::from_file(std::path::Path::new(path)).expect("example model")
}

/// The rotation exp([w]×) (Rodrigues).
fn rotation(w: V3) -> [V3; 3] {
    let t = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let k = if t > 0.0 {
        w.map(|x| x / t)
    } else {
        [1.0, 0.0, 0.0]
    };
    let (s, c) = t.sin_cos();
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            let kx = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
            let kk = k[i] * k[j] - if i == j { 1.0 } else { 0.0 };
            *x = if i == j { 1.0 } else { 0.0 } + s * kx[i][j] + (1.0 - c) * kk;
        }
    }
    r
}

/// `frames` rigid copies of the reference pose (smoothly varying rotation and translation),
/// noise of amplitude `noise` m (a deterministic pattern), scaled by `scale`.
fn trial(model: &natcoord::Model, frames: usize, noise: f64, scale: f64, phase: f64) -> TrialInput {
    let nm = model.markers().len();
    let mut pose = vec![[0.0; 3]; nm];
    model.marker_positions(&model.reference_q(), &mut pose);
    let mut markers = Vec::with_capacity(frames * nm);
    for k in 0..frames {
        let t = k as f64 / 100.0;
        let r = rotation([0.3 * (t + phase).sin(), 0.2 * t, 0.1 * (2.0 * t).cos()]);
        let d = [0.5 * t, 0.1 * (t + phase).sin(), 0.0];
        for (m, p) in pose.iter().enumerate() {
            let e = |a: usize| noise * ((k * 7 + m * 3 + a) as f64 * 1.7).sin();
            let x: V3 = [0, 1, 2]
                .map(|i| (r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + d[i] + e(i)) * scale);
            markers.push(x);
        }
    }
    TrialInput {
        rate_hz: 100.0,
        time: (0..frames).map(|k| k as f64 / 100.0).collect(),
        markers,
        forces: Vec::new(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn one_displaced_sample_is_found_and_nothing_else(
        frame in 0usize..60,
        marker in 0usize..13,
        dir in prop::array::uniform3(-1.0f64..1.0),
        size in 0.3f64..5.0,
        phase in 0.0f64..6.0,
    ) {
        let model = model();
        let nm = model.markers().len();
        prop_assume!(marker < nm);
        let norm = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
        prop_assume!(norm > 0.1);
        let mut input = trial(&model, 60, 0.002, 1.0, phase);
        let x = &mut input.markers[frame * nm + marker];
        for i in 0..3 {
            x[i] += size * dir[i] / norm;
        }
        let out = process(&model, &input, &ProcessSettings::default()).expect("processed");
        prop_assert_eq!(out.outliers.len(), 1, "{:?}", out.outliers);
        prop_assert_eq!(&out.outliers[0].marker, &model.markers()[marker].name);
        prop_assert_eq!(&out.outliers[0].frames, &vec![frame]);
    }

    #[test]
    fn a_scale_near_one_passes_and_a_unit_factor_is_refused(
        near in 0.6f64..1.6,
        unit in prop::sample::select(vec![10.0, 100.0, 1000.0, 0.1, 0.01, 0.001]),
        wobble in 0.9f64..1.1,
    ) {
        let model = model();
        let ok = process(&model, &trial(&model, 30, 0.001, near, 0.0), &ProcessSettings::default());
        prop_assert!(ok.is_ok(), "scale {}: {:?}", near, ok.err());
        let factor = unit * wobble;
        match process(&model, &trial(&model, 30, 0.001, factor, 0.0), &ProcessSettings::default()) {
            Err(PipelineError::MarkerScale { ratio, pairs }) => {
                prop_assert!((ratio / factor - 1.0).abs() < 0.01, "ratio {} for {}", ratio, factor);
                prop_assert!(pairs > 0);
            }
            other => prop_assert!(false, "scale {}: {:?}", factor, other.map(|_| ())),
        }
    }
}
