//! Settings: defaults, validation, serde names.

use projection::*;

#[test]
fn defaults_and_validation() {
    let s = ProjectionSettings::default();
    assert_eq!(s.tolerance, 1e-10);
    assert_eq!(s.max_iterations, 20);
    assert_eq!(
        s.metric,
        MetricKind::Markers {
            regularization: DEFAULT_MARKER_REGULARIZATION
        }
    );
    assert!(s.validate().is_ok());
    for bad in [
        ProjectionSettings {
            tolerance: 0.0,
            ..s.clone()
        },
        ProjectionSettings {
            tolerance: f64::NAN,
            ..s.clone()
        },
        ProjectionSettings {
            max_iterations: 0,
            ..s.clone()
        },
        ProjectionSettings {
            rank_tolerance: 1.0,
            ..s.clone()
        },
        ProjectionSettings {
            metric: MetricKind::Unit { ell: 0.0 },
            ..s.clone()
        },
        ProjectionSettings {
            metric: MetricKind::Markers {
                regularization: -1.0,
            },
            ..s.clone()
        },
        ProjectionSettings {
            metric: MetricKind::Diagonal {
                weights: vec![[-1.0; 12]],
            },
            ..s.clone()
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
}

#[test]
fn serde_names_and_defaults() {
    let s: ProjectionSettings = serde_json::from_str("{}").expect("empty is the default");
    assert_eq!(s, ProjectionSettings::default());
    let s: ProjectionSettings =
        serde_json::from_str(r#"{"metric": {"kind": "identity"}, "max_iterations": 5}"#)
            .expect("json");
    assert_eq!(s.metric, MetricKind::Identity);
    assert_eq!(s.max_iterations, 5);
    assert_eq!(s.tolerance, 1e-10);
    for (text, kind) in [
        (
            r#"{"kind": "markers"}"#,
            MetricKind::Markers {
                regularization: DEFAULT_MARKER_REGULARIZATION,
            },
        ),
        (
            r#"{"kind": "markers", "regularization": 0.01}"#,
            MetricKind::Markers {
                regularization: 0.01,
            },
        ),
        (r#"{"kind": "mass"}"#, MetricKind::Mass),
        (r#"{"kind": "unit"}"#, MetricKind::Unit { ell: 0.1 }),
        (
            r#"{"kind": "unit", "ell": 0.25}"#,
            MetricKind::Unit { ell: 0.25 },
        ),
    ] {
        let k: MetricKind = serde_json::from_str(text).expect(text);
        assert_eq!(k, kind);
        let back: MetricKind =
            serde_json::from_str(&serde_json::to_string(&k).expect("ser")).expect("de");
        assert_eq!(back, k);
    }
    let d: MetricKind = serde_json::from_str(
        r#"{"kind": "diagonal", "weights": [[1,1,1,1,1,1,0.01,0.01,0.01,0.01,0.01,0.01]]}"#,
    )
    .expect("diagonal");
    assert!(matches!(d, MetricKind::Diagonal { ref weights } if weights.len() == 1));
    assert!(serde_json::from_str::<ProjectionSettings>(r#"{"tolerence": 1e-9}"#).is_err());
    assert!(serde_json::from_str::<MetricKind>(r#"{"kind": "euclid"}"#).is_err());
    assert_eq!(
        serde_json::to_string(&FrameStatus::RankDeficient).expect("ser"),
        "\"rank_deficient\""
    );
    assert_eq!(
        serde_json::to_string(&FrameStatus::MaxIterations).expect("ser"),
        "\"max_iterations\""
    );
    assert_eq!(
        serde_json::to_string(&FrameStatus::NonFinite).expect("ser"),
        "\"non_finite\""
    );
    assert_eq!(
        serde_json::to_string(&FrameStatus::Converged).expect("ser"),
        "\"converged\""
    );
}
