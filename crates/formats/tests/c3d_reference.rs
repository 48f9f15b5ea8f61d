//! C3D reading checked against independent values read with ezc3d 1.7.2
//! (`shared/data/real/reference_values.json`) and against the files' documented content.

// Test code may unwrap (clippy.toml covers the #[test] functions, not these helpers).
#![allow(clippy::unwrap_used)]

mod common;
use common::*;
use formats::c3d::{self, Baseline, PlatformOptions};

fn arr3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().expect("array of 3");
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

#[test]
fn rates_counts_labels_and_marker_samples_match_ezc3d() {
    let reference = reference();
    for rel in C3D_FILES {
        let r = &reference["files"][rel];
        let t = c3d::read(real(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let m = &t.markers;
        assert_eq!(m.rate_hz, r["point_rate"].as_f64().unwrap(), "{rel} rate");
        assert_eq!(
            m.n_frames as u64,
            r["frames"].as_u64().unwrap(),
            "{rel} frames"
        );
        assert_eq!(
            m.labels.len() as u64,
            r["markers"].as_u64().unwrap(),
            "{rel} markers"
        );
        assert_eq!(
            m.units.as_str(),
            r["units"].as_str().unwrap(),
            "{rel} units"
        );
        assert_eq!(
            t.analog_rate_hz,
            r["analog_rate"].as_f64().unwrap(),
            "{rel} analog rate"
        );
        let first: Vec<&str> = r["first_labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(&m.labels[..first.len()], &first[..], "{rel} labels");
        for (frame, samples) in r["marker_samples_frame_index_0based"].as_object().unwrap() {
            let k: usize = frame.parse().unwrap();
            for (key, v) in samples.as_object().unwrap() {
                let (idx, name) = key.split_once(':').unwrap();
                let j: usize = idx.parse().unwrap();
                assert_eq!(m.labels[j], name);
                let p = m.get(k, j);
                if v.is_null() {
                    assert!(
                        p.iter().all(|x| x.is_nan()),
                        "{rel} frame {k} {name}: {p:?} should be a gap"
                    );
                } else {
                    let e = arr3(v);
                    for a in 0..3 {
                        assert!(
                            (p[a] - e[a]).abs() < 1e-3,
                            "{rel} frame {k} {name}: {p:?} vs {e:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn platform_corners_force_and_cop_at_peak_match_ezc3d() {
    let reference = reference();
    for rel in C3D_FILES {
        let r = &reference["files"][rel];
        let t = c3d::read(real(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let fps = r["force_platforms"].as_array().unwrap();
        assert_eq!(t.platforms.len(), fps.len(), "{rel} platforms");
        for fp in fps {
            let k = fp["index"].as_u64().unwrap() as usize;
            let p = &t.platforms[k];
            assert_eq!(p.kind as u64, fp["type"].as_u64().unwrap());
            assert_eq!(
                t.samples_per_frame as u64,
                fp["samples_per_frame"].as_u64().unwrap()
            );
            for (c, e) in p.corners.iter().zip(fp["corners"].as_array().unwrap()) {
                let e = arr3(e);
                for a in 0..3 {
                    assert!(
                        (c[a] - e[a]).abs() < 1e-3,
                        "{rel} fp{k} corner {c:?} vs {e:?}"
                    );
                }
            }
            // ezc3d applies no zeroing and no threshold.
            let opts = PlatformOptions {
                threshold_n: 0.0,
                baseline: Baseline::None,
            };
            let d = t.platform_data(k, &opts).unwrap();
            let peak = d.peak_sample().unwrap();
            assert_eq!(
                peak as u64,
                fp["peak_sample"].as_u64().unwrap(),
                "{rel} fp{k} peak sample"
            );
            let ef = arr3(&fp["force_at_peak"]);
            for a in 0..3 {
                assert!(
                    (d.force[peak][a] - ef[a]).abs() < 1e-3,
                    "{rel} fp{k} force {:?} vs {ef:?}",
                    d.force[peak]
                );
            }
            assert!((d.fz_plate[peak].abs() - fp["peak_abs_fz"].as_f64().unwrap()).abs() < 1e-3);
            let ec = arr3(&fp["cop_at_peak"]);
            for a in 0..3 {
                // reference in mm, ours in m
                assert!(
                    (d.cop[peak][a] * 1000.0 - ec[a]).abs() < 1e-2,
                    "{rel} fp{k} cop {:?} m vs {ec:?} mm",
                    d.cop[peak]
                );
            }
        }
    }
}
