//! `SplineSettings::half_power_hz` against the smoother itself: a sinusoid of frequency
//! r · f_c, smoothed with the λ that the formula maps to f_c, keeps 1 / (1 + r^(2m)) of its
//! amplitude away from the trial's ends (the Wiener filter's gain; ½ at f_c), measured by a
//! least-squares fit of sine and cosine over the middle half of the trial.

use filter::{smooth_spline, SplineSettings};
use proptest::prelude::*;
use std::f64::consts::TAU;

/// Amplitude of `y` at angular frequency `w` over the samples `range` (least squares on
/// sin, cos).
fn amplitude(y: &[f64], dt: f64, w: f64, range: std::ops::Range<usize>) -> f64 {
    let (mut ss, mut cc, mut sc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in range {
        let (s, c) = (w * k as f64 * dt).sin_cos();
        ss += s * s;
        cc += c * c;
        sc += s * c;
        ys += y[k] * s;
        yc += y[k] * c;
    }
    let det = ss * cc - sc * sc;
    let a = (ys * cc - yc * sc) / det;
    let b = (yc * ss - ys * sc) / det;
    a.hypot(b)
}

/// log₁₀ λ whose half-power frequency is `fc` (the inverse of the formula under test).
fn log_lambda_for(order: usize, fc: f64, dt: f64) -> f64 {
    (2 * order) as f64 * (TAU * fc).log10() + dt.log10()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]
    #[test]
    fn the_gain_at_r_times_the_half_power_frequency_is_the_wiener_filters(
        order in 3usize..=7,
        rate in 50.0f64..1000.0,
        fc_frac in 0.02f64..0.12,
        ratio in 0.6f64..1.6,
    ) {
        let dt = 1.0 / rate;
        let fc = fc_frac * rate;
        let ll = log_lambda_for(order, fc, dt);
        let back = SplineSettings::half_power_hz(order, ll, dt).unwrap();
        prop_assert!((back - fc).abs() < 1e-9 * fc);
        let f = ratio * fc;
        let n = ((60.0 / (f * dt)) as usize).max(800);
        let y: Vec<f64> = (0..n).map(|k| (TAU * f * k as f64 * dt + 0.3).sin()).collect();
        let settings = SplineSettings { order, log_lambda: Some(ll), ..Default::default() };
        let s = smooth_spline(&y, dt, &settings).unwrap();
        let gain = amplitude(&s.value, dt, TAU * f, n / 4..3 * n / 4);
        let want = 1.0 / (1.0 + ratio.powi(2 * order as i32));
        prop_assert!((gain - want).abs() < 0.02, "order {} rate {} fc {} ratio {}: gain {} want {}",
            order, rate, fc, ratio, gain, want);
    }
}

#[test]
fn half_power_is_undefined_for_a_constant_signal_or_no_step() {
    assert_eq!(SplineSettings::half_power_hz(5, f64::INFINITY, 0.01), None);
    assert_eq!(SplineSettings::half_power_hz(5, 10.0, 0.0), None);
}
