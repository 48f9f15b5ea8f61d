//! One λ for several signals: the maximiser of their joint likelihood.
//!
//! Signals observed together (the joint coordinates of one trial) are modelled with one
//! ratio λ = q/r — the same equivalent cutoff, as a lab applies one cutoff to all channels —
//! and each its own noise variance r_c. The signals being independent given λ, the joint
//! log-likelihood is the sum of the concentrated ones,
//!
//! ```text
//! −2 log L(λ) = Σ_c −2 log L_c(λ),
//! ```
//!
//! each term the prediction-error decomposition of one signal's Kalman filter (r_c
//! concentrated out, the diffuse innovations left out), and log₁₀ λ is found by the same grid
//! and Brent's method as one signal's ([`super::search`]). With one signal the objective is
//! that signal's, and so is its optimum.
//!
//! Signals of one length without a missing sample (the usual case) get the same objective,
//! bit for bit, from [`SharedLanes`]: at each λ the covariance recursion once and the
//! signals' data halves in SIMD lanes; the others from each signal's own pass.

use super::kalman::neg2_log_likelihood;
use super::result::{normalise, trivial, Trivial};
use super::search::search;
use super::SplineSettings;
use crate::smooth_lanes::shared::SharedLanes;
use rayon::prelude::*;

/// log₁₀ λ (λ in s^(1−2m)) shared by `signals` (step `dt`, s): `settings.log_lambda` if
/// given, else the maximiser of the signals' joint likelihood over
/// `settings.log_lambda_range`. Signals [`smooth_spline`](super::smooth_spline) settles
/// without a search (fewer than 5 finite samples, constant) take no part; `None` when no
/// signal is left, `dt` is not positive or the order is not supported.
pub fn shared_log_lambda(signals: &[&[f64]], dt: f64, settings: &SplineSettings) -> Option<f64> {
    if !settings.order_supported() || !(dt > 0.0) {
        return None;
    }
    if let Some(v) = settings.log_lambda {
        return Some(v);
    }
    let k = settings.search_step(dt);
    if k > 1 {
        // on every k-th sample, carried back at the same half-power frequency
        let dec: Vec<Vec<f64>> = signals
            .iter()
            .map(|y| y.iter().step_by(k).copied().collect())
            .collect();
        let refs: Vec<&[f64]> = dec.iter().map(|y| &y[..]).collect();
        return shared_log_lambda(&refs, dt * k as f64, &settings.for_decimated())
            .map(|v| v - (k as f64).log10());
    }
    let ys: Vec<Vec<f64>> = signals
        .iter()
        .filter(|y| matches!(trivial(y, dt), Trivial::Smooth))
        .filter_map(|y| normalise(y).map(|(v, _, _)| v))
        .collect();
    if ys.is_empty() {
        return None;
    }
    let [lo, hi] = settings.log_lambda_range;
    Some(match settings.order {
        3 => search_d::<3>(&ys, dt, lo, hi),
        4 => search_d::<4>(&ys, dt, lo, hi),
        5 => search_d::<5>(&ys, dt, lo, hi),
        6 => search_d::<6>(&ys, dt, lo, hi),
        _ => search_d::<7>(&ys, dt, lo, hi),
    })
}

/// The search over [lo, hi] of the normalised signals `ys` with the objective of order D:
/// in lanes where the signals allow ([`SharedLanes`]), otherwise signal by signal — the
/// same values either way.
fn search_d<const D: usize>(ys: &[Vec<f64>], dt: f64, lo: f64, hi: f64) -> f64 {
    match SharedLanes::<D>::new(ys, dt) {
        Some(lanes) => search(
            &|ll: f64, _| lanes.neg2_log_likelihood(10f64.powf(ll)),
            lo,
            hi,
        ),
        None => search(&objective::<D>(ys, dt), lo, hi),
    }
}

/// Σ_c −2 log L_c at log₁₀ λ: the signals' filter passes in parallel, summed in signal order
/// (the same sum whatever the number of threads). The search's pruning bound applies to one
/// signal's pass, so it is not passed on.
fn objective<const D: usize>(ys: &[Vec<f64>], dt: f64) -> impl Fn(f64, f64) -> f64 + '_ {
    move |ll: f64, _prune: f64| {
        let lambda = 10f64.powf(ll);
        let terms: Vec<f64> = ys
            .par_iter()
            .map(|y| neg2_log_likelihood::<D>(y, dt, lambda, f64::INFINITY))
            .collect();
        terms.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::smooth::search::SEARCH_TOL;
    use crate::smooth::smooth_spline;
    use crate::smooth::tests::normals;
    use crate::{smooth_splines, smooth_table_columns};

    /// A sum of sines with white noise of standard deviation `sd`, 100 Hz.
    fn signal(n: usize, f: [f64; 2], a: [f64; 2], sd: f64, seed: u64) -> Vec<f64> {
        let e = normals(n, seed);
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                let w = 2.0 * std::f64::consts::PI;
                a[0] * (w * f[0] * t).sin() + a[1] * (w * f[1] * t).cos() + sd * e[k]
            })
            .collect()
    }

    fn settings(order: usize) -> SplineSettings {
        SplineSettings {
            order,
            ..SplineSettings::default()
        }
    }

    #[test]
    fn one_signal_shares_the_lambda_it_has_alone() {
        for order in 3..=7 {
            let y = signal(300, [0.7, 2.1], [1.0, 0.3], 0.01, 3 + order as u64);
            let alone = smooth_spline(&y, 0.01, &settings(order)).expect("smoothed");
            let shared = shared_log_lambda(&[&y], 0.01, &settings(order)).expect("shared");
            assert!(
                (shared - alone.log_lambda).abs() < 1e-12,
                "order {order}: {shared} vs {}",
                alone.log_lambda
            );
        }
    }

    #[test]
    fn the_shared_lambda_lies_between_the_signals_own_and_ignores_units() {
        // Two signals of different bandwidth and noise: the joint likelihood's maximiser
        // lies between the two maximisers (each profile unimodal here), and scaling a
        // signal (metres to millimetres, an offset) changes nothing.
        let cases = [
            ([0.5, 1.1], 0.002, [1.5, 3.5], 0.02),
            ([0.8, 1.9], 0.01, [0.3, 0.6], 0.001),
            ([2.0, 4.0], 0.005, [0.4, 0.9], 0.005),
        ];
        for (i, (fa, sa, fb, sb)) in cases.into_iter().enumerate() {
            let ya = signal(400, fa, [1.0, 0.5], sa, 10 + i as u64);
            let yb = signal(400, fb, [0.2, 0.1], sb, 20 + i as u64);
            let s = settings(5);
            let la = smooth_spline(&ya, 0.01, &s).expect("a").log_lambda;
            let lb = smooth_spline(&yb, 0.01, &s).expect("b").log_lambda;
            let both = shared_log_lambda(&[&ya, &yb], 0.01, &s).expect("shared");
            assert!((la - lb).abs() > 0.5, "case {i}: the two optima differ");
            let tol = 2.0 * SEARCH_TOL;
            assert!(
                la.min(lb) - tol <= both && both <= la.max(lb) + tol,
                "case {i}: shared {both} not between {la} and {lb}"
            );
            let yb_mm: Vec<f64> = yb.iter().map(|v| 1000.0 * v + 250.0).collect();
            let scaled = shared_log_lambda(&[&ya, &yb_mm], 0.01, &s).expect("scaled");
            assert!((scaled - both).abs() < 1e-6, "case {i}: {scaled} vs {both}");
        }
    }

    #[test]
    fn signals_smoothed_together_share_the_lambda_and_match_one_by_one() {
        let ys = [
            signal(250, [0.5, 1.1], [1.0, 0.5], 0.002, 1),
            signal(250, [1.5, 3.5], [0.2, 0.1], 0.02, 2),
            vec![0.25; 250],
            signal(250, [0.9, 2.2], [0.4, 0.4], 0.01, 3),
        ];
        let refs: Vec<&[f64]> = ys.iter().map(|y| &y[..]).collect();
        let s = SplineSettings {
            shared_lambda: true,
            ..settings(5)
        };
        let shared = shared_log_lambda(&refs, 0.01, &s).expect("shared");
        let fixed = SplineSettings {
            log_lambda: Some(shared),
            ..settings(5)
        };
        let together = smooth_splines(&refs, 0.01, &s);
        // the table form: the four signals as the columns of one frame-major table
        let table: Vec<f64> = (0..250)
            .flat_map(|k| ys.iter().map(move |y| y[k]))
            .collect();
        let (t, fits) = smooth_table_columns(&[&table], 4, 0.01, &s).remove(0);
        for (c, y) in ys.iter().enumerate() {
            let one = smooth_spline(y, 0.01, &fixed).expect("one");
            let got = together[c].as_ref().expect("together");
            assert_eq!(got, &one, "signal {c}");
            let fit = fits[c].as_ref().expect("fit");
            assert_eq!(fit.log_lambda, one.log_lambda, "column {c}");
            for k in 0..250 {
                assert_eq!(t.value[k * 4 + c], one.value[k], "column {c} frame {k}");
                assert_eq!(t.accel[k * 4 + c], one.accel[k], "column {c} frame {k}");
            }
            if c != 2 {
                assert_eq!(one.log_lambda, shared, "signal {c}");
            }
        }
    }

    #[test]
    fn a_table_with_nothing_to_share_is_smoothed_as_it_is() {
        // constant columns only: no λ to share, each column settled without a search
        let s = SplineSettings {
            shared_lambda: true,
            ..settings(5)
        };
        let table = vec![0.5; 3 * 40];
        let (t, fits) = smooth_table_columns(&[&table], 3, 0.01, &s).remove(0);
        assert!(t.value.iter().all(|&v| v == 0.5) && t.accel.iter().all(|&a| a == 0.0));
        assert!(fits.iter().all(|f| f.is_some()));
    }

    #[test]
    fn the_lane_objective_is_the_signal_by_signal_sum_bit_for_bit() {
        // 19 signals (two full lane groups and a partial one), complete: the lanes' joint
        // −2 log L equals the sum of the one-signal passes at every λ, and so does the search
        let ys: Vec<Vec<f64>> = (0..19)
            .map(|c| {
                let f = [0.4 + 0.1 * c as f64, 1.3 + 0.2 * c as f64];
                let y = signal(
                    700,
                    f,
                    [1.0, 0.4],
                    0.003 * (1 + c % 4) as f64,
                    40 + c as u64,
                );
                normalise(&y).expect("not constant").0
            })
            .collect();
        let lanes = SharedLanes::<5>::new(&ys, 0.01).expect("complete signals");
        let scalar = objective::<5>(&ys, 0.01);
        for ll in [-2.0, 1.0, 3.7, 6.0, 9.5, 14.0] {
            let a = lanes.neg2_log_likelihood(10f64.powf(ll));
            assert_eq!(
                a.to_bits(),
                scalar(ll, f64::INFINITY).to_bits(),
                "log λ {ll}"
            );
        }
        let [lo, hi] = SplineSettings::default().log_lambda_range;
        let by_lanes = search_d::<5>(&ys, 0.01, lo, hi);
        let one_by_one = search(&objective::<5>(&ys, 0.01), lo, hi);
        assert_eq!(by_lanes.to_bits(), one_by_one.to_bits());
        // a missing sample, or unequal lengths: the signals take their own passes
        let mut gap = ys.clone();
        gap[3][100] = f64::NAN;
        assert!(SharedLanes::<5>::new(&gap, 0.01).is_none());
        let mut short = ys.clone();
        short[7].pop();
        assert!(SharedLanes::<5>::new(&short, 0.01).is_none());
    }

    #[test]
    fn nothing_to_share_gives_none() {
        let s = settings(5);
        assert_eq!(shared_log_lambda(&[&[1.0; 50]], 0.01, &s), None);
        assert_eq!(shared_log_lambda(&[&[1.0, 2.0, 3.0]], 0.01, &s), None);
        assert_eq!(shared_log_lambda(&[], 0.01, &s), None);
        let y = signal(100, [1.0, 2.0], [1.0, 1.0], 0.01, 5);
        assert_eq!(shared_log_lambda(&[&y], 0.0, &s), None);
        assert_eq!(shared_log_lambda(&[&y], 0.01, &settings(9)), None);
    }
}
