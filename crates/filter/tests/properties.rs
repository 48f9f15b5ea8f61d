//! Properties of filtfilt and the derivatives that hold for any input.

use filter::{butter_lowpass, derivative, filtfilt, Method, PadType};
use proptest::prelude::*;

fn padtypes() -> impl Strategy<Value = PadType> {
    prop_oneof![
        Just(PadType::Odd),
        Just(PadType::Even),
        Just(PadType::Constant),
        Just(PadType::None)
    ]
}

fn design() -> impl Strategy<Value = (usize, f64, f64)> {
    // order, cutoff as a fraction of the rate, rate
    (
        1usize..=8,
        0.01f64..0.4,
        prop_oneof![Just(60.0), Just(100.0), Just(250.0)],
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn constant_in_constant_out((order, frac, rate) in design(), c in -1e3f64..1e3,
                                n in 40usize..200, pt in padtypes()) {
        let f = butter_lowpass(order, frac * rate, rate).expect("valid");
        let y = filtfilt(&f, &vec![c; n], pt, None).expect("long enough");
        for v in y {
            prop_assert!((v - c).abs() <= 1e-9 * (1.0 + c.abs()));
        }
    }

    #[test]
    fn linear((order, frac, rate) in design(), pt in padtypes(),
              x in prop::collection::vec(-10.0f64..10.0, 60..120),
              alpha in -3.0f64..3.0, beta in -3.0f64..3.0) {
        let f = butter_lowpass(order, frac * rate, rate).expect("valid");
        let y: Vec<f64> = x.iter().enumerate().map(|(i, v)| (i as f64 * 0.1).sin() - v).collect();
        let combo: Vec<f64> = x.iter().zip(y.iter()).map(|(a, b)| alpha * a + beta * b).collect();
        let fx = filtfilt(&f, &x, pt, None).expect("ok");
        let fy = filtfilt(&f, &y, pt, None).expect("ok");
        let fc = filtfilt(&f, &combo, pt, None).expect("ok");
        for i in 0..x.len() {
            let want = alpha * fx[i] + beta * fy[i];
            prop_assert!((fc[i] - want).abs() <= 1e-8 * (1.0 + want.abs()) * 40.0);
        }
    }

    /// A symmetric pulse stays symmetric and peaks where it did: no phase lag. (Exact symmetry
    /// only holds once the filter's transients have died out before the ends, so the pulse is
    /// kept well away from them and the cutoff not too low; a causal filter would shift the
    /// peak by several frames.)
    #[test]
    fn zero_phase_on_symmetric_pulse(order in 1usize..=8, frac in 0.05f64..0.4,
                                     rate in prop_oneof![Just(60.0), Just(100.0), Just(250.0)],
                                     half in 200usize..400, width in 1.0f64..10.0) {
        let f = butter_lowpass(order, frac * rate, rate).expect("valid");
        let n = 2 * half + 1;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = (i as f64 - half as f64) / width;
                (-t * t).exp()
            })
            .collect();
        for pt in [PadType::Odd, PadType::Even, PadType::Constant] {
            let y = filtfilt(&f, &x, pt, None).expect("ok");
            for i in 0..n {
                prop_assert!((y[i] - y[n - 1 - i]).abs() <= 1e-5);
            }
            let peak = y
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.partial_cmp(b.1).expect("finite"))
                .map(|p| p.0)
                .expect("non-empty");
            prop_assert_eq!(peak, half);
        }
    }

    /// Derivatives of a straight line are exact everywhere (all methods, ends included).
    #[test]
    fn derivative_of_a_line_is_exact(a in -100.0f64..100.0, b in -100.0f64..100.0,
                                     dt in 0.001f64..0.1, n in 12usize..60) {
        let x: Vec<f64> = (0..n).map(|i| a + b * i as f64 * dt).collect();
        for m in [Method::Central, Method::FivePoint,
                  Method::SavitzkyGolay { window: 7, polyorder: 2 }] {
            let d1 = derivative(&x, dt, 1, m).expect("ok");
            let d2 = derivative(&x, dt, 2, m).expect("ok");
            let scale = (a.abs() + b.abs() * n as f64 * dt) / dt;
            for i in 0..n {
                prop_assert!((d1[i] - b).abs() <= 1e-9 * scale);
                prop_assert!(d2[i].abs() <= 1e-7 * scale / dt);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any pattern of gaps: no panic, output as long as the input, NaN exactly where the
    /// report says, finite samples never made NaN except in reported segments, short gaps filled.
    #[test]
    fn gaps_never_smear(mask in prop::collection::vec(prop::bool::weighted(0.15), 20..300),
                        max_gap in 0usize..15, order in 1usize..=8) {
        use filter::gaps::GapAction;
        use filter::{filter_channel_with_gaps, GapPolicy, SplineKind};
        let f = butter_lowpass(order, 8.0, 100.0).expect("valid");
        let x: Vec<f64> = mask
            .iter()
            .enumerate()
            .map(|(i, &m)| if m { f64::NAN } else { (i as f64 * 0.07).sin() })
            .collect();
        let policy = GapPolicy { max_gap_frames: max_gap, spline: SplineKind::NotAKnot };
        match filter_channel_with_gaps(&f, &x, PadType::Odd, None, &policy) {
            Ok(g) => {
                prop_assert_eq!(g.signal.len(), x.len());
                let nan = g.signal.iter().filter(|v| v.is_nan()).count();
                prop_assert_eq!(nan, g.report.nan_frames);
                for gap in &g.report.gaps {
                    let slice = &g.signal[gap.start..gap.start + gap.len];
                    match gap.action {
                        GapAction::Split | GapAction::Edge => {
                            prop_assert!(slice.iter().all(|v| v.is_nan()));
                        }
                        GapAction::Interpolated => prop_assert!(gap.len <= max_gap),
                    }
                }
                for seg in g.report.segments.iter().filter(|s| s.filtered) {
                    let slice = &g.signal[seg.start..seg.start + seg.len];
                    prop_assert!(slice.iter().all(|v| v.is_finite()));
                }
            }
            // Only a gap-free signal can fail, and only for being too short.
            Err(e) => {
                let too_short = matches!(e, filter::FilterError::SignalTooShort { .. });
                prop_assert!(too_short, "unexpected error {e}");
            }
        }
    }
}
