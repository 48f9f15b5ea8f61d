//! Lanes against the one-signal path, bit for bit, and the gain tables against their
//! one-λ reference and the recursion's limit.

use super::plans::SmootherPlan;
use super::tables::{gain_tables, GainTable};
use super::*;
use crate::smooth::state_space::{model, prior, propagate, update_covariance};
use crate::smooth::tests::normals;
use crate::smooth_spline;

fn signal(n: usize, seed: u64, freq: f64, noise: f64) -> Vec<f64> {
    let e = normals(n, seed);
    (0..n)
        .map(|k| {
            let t = k as f64 * 0.01;
            0.2 * (2.0 * std::f64::consts::PI * freq * t).sin() + 0.05 * t + noise * e[k]
        })
        .collect()
}

fn assert_same(a: &Option<Smoothed>, b: &Option<Smoothed>, what: &str) {
    match (a, b) {
        (None, None) => {}
        (Some(a), Some(b)) => {
            assert_eq!(a.log_lambda.to_bits(), b.log_lambda.to_bits(), "{what}: λ");
            assert_eq!(a.noise_sd.to_bits(), b.noise_sd.to_bits(), "{what}: σ");
            for (u, v) in [
                (&a.value, &b.value),
                (&a.rate, &b.rate),
                (&a.accel, &b.accel),
            ] {
                assert_eq!(u.len(), v.len());
                for (k, (x, y)) in u.iter().zip(v).enumerate() {
                    assert_eq!(x.to_bits(), y.to_bits(), "{what}: sample {k}: {x} vs {y}");
                }
            }
        }
        _ => panic!("{what}: one result is None, the other not"),
    }
}

#[test]
fn long_complete_signals_smoothed_in_lanes_give_what_one_at_a_time_gives_bit_for_bit() {
    // 11 long signals of one length (a full group of lanes and a partial one, each its
    // own λ, steady well before the end): the final pass runs in lanes
    let sig: Vec<Vec<f64>> = (0..11)
        .map(|i| {
            signal(
                6000,
                40 + i,
                0.4 + 0.2 * i as f64,
                1e-3 * (1 + i % 4) as f64,
            )
        })
        .collect();
    let refs: Vec<&[f64]> = sig.iter().map(|v| v.as_slice()).collect();
    let st = SplineSettings::default();
    let many = smooth_splines(&refs, 0.01, &st);
    for (i, y) in refs.iter().enumerate() {
        assert_same(
            &many[i],
            &smooth_spline(y, 0.01, &st),
            &format!("signal {i}"),
        );
    }
    let n = refs[0].len();
    let plan = SmootherPlan::<5>::new(
        n,
        0.01,
        10f64.powf(many[0].as_ref().expect("smoothed").log_lambda),
    )
    .expect("plan");
    assert!(plan.gains.onset < n, "a steady state is reached");
}

#[test]
fn many_signals_give_what_one_at_a_time_gives_bit_for_bit() {
    // mixed lengths, noise levels, gaps, a constant and a too-short signal, 14 signals
    // (groups of 4 and partial ones), m = 3 and 5
    let mut sig: Vec<Vec<f64>> = (0..8)
        .map(|i| signal(700, 11 + i, 0.5 + 0.3 * i as f64, 1e-3 * (1 + i % 3) as f64))
        .collect();
    for v in &mut sig[2][100..108] {
        *v = f64::NAN;
    }
    sig[5][0] = f64::NAN;
    sig.push(vec![0.7; 700]);
    sig.push(vec![1.0, f64::NAN, 2.0, 3.0]);
    sig.push(signal(333, 99, 1.1, 2e-3));
    sig.push(signal(333, 98, 0.7, 1e-4));
    // noise about a constant: the optimum is the smallest λ of the range, whose filter
    // has no steady state (the shared plan of the final pass without a steady part)
    for seed in [5, 6, 7] {
        sig.push(normals(3000, seed).iter().map(|e| 0.3 + 1e-3 * e).collect());
    }
    let refs: Vec<&[f64]> = sig.iter().map(|v| v.as_slice()).collect();
    for order in [3, 5] {
        let st = SplineSettings {
            order,
            ..Default::default()
        };
        let many = smooth_splines(&refs, 0.01, &st);
        assert_eq!(many.len(), refs.len());
        let lo = st.log_lambda_range[0];
        // (seeds 6 and 7 have it; the likelihood of seed 5 peaks inside the range)
        let at_lo = (11..14)
            .filter(|&i| many[i].as_ref().is_some_and(|r| r.log_lambda == lo))
            .count();
        assert!(
            at_lo >= 2,
            "order {order}: {at_lo} noise signals at the smallest λ"
        );
        for (i, s) in refs.iter().enumerate() {
            let one = smooth_spline(s, 0.01, &st);
            assert_same(&many[i], &one, &format!("order {order}, signal {i}"));
        }
    }
}

#[test]
fn tables_built_in_lanes_equal_tables_built_one_at_a_time() {
    // λ from no steady state in the signal to an immediate one, some repeated, 1 to 8 at once
    let lambdas = [1e-4, 1e3, 1e9, 1e12, 1e12, 1e20, 3.7e7, 1e40];
    for n in [40, 700, 3000] {
        for k in [1, 3, 8] {
            let many = gain_tables::<5>(n, 0.01, &lambdas[..k]);
            for (l, t) in many.iter().enumerate() {
                let one = GainTable::<5>::new(n, 0.01, lambdas[l]);
                let what = format!("n {n}, λ {}", lambdas[l]);
                assert_eq!(t.onset, one.onset, "{what}: onset");
                assert_eq!(t.g, one.g, "{what}: gains");
                assert_eq!(t.s, one.s, "{what}: S");
                assert_eq!(t.g_st, one.g_st, "{what}: steady gain");
                assert_eq!(t.s_st.to_bits(), one.s_st.to_bits(), "{what}: steady S");
                assert_eq!(t.logs_at, one.logs_at, "{what}: Σ ln S at the tests");
                assert_eq!(t.logs_end.to_bits(), one.logs_end.to_bits(), "{what}");
            }
        }
    }
}

#[test]
fn the_held_steady_gain_is_the_limit_of_the_recursion() {
    // the recursion run without the steady-state test, 20000 steps (its limit), against
    // the gain the table holds from its onset on, for D = 3 and 5 over the λ a search
    // meets: within 5e-8 (measured: 1.6e-8 at D = 5, λ = 1e3, where the recursion
    // converges slowest; 1e-10 and less from λ = 1e10 on)
    fn limit<const D: usize>(lambda: f64) -> ([f64; D], f64) {
        let (f, q) = model::<D>(0.01, lambda);
        let (_, mut p) = prior::<D>();
        let mut last = ([0.0; D], 0.0);
        for k in 0..20_000 {
            if k > 0 {
                p = propagate(&f, &p, &q);
            }
            last = update_covariance(&mut p);
        }
        last
    }
    fn check<const D: usize>(lambda: f64) {
        let t = GainTable::<D>::new(20_000, 0.01, lambda);
        assert!(t.onset < 20_000, "D {D}, λ {lambda}: no steady state");
        let (g, s) = limit::<D>(lambda);
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
        assert!(
            rel(t.s_st, s) < 5e-8,
            "D {D}, λ {lambda}: S {} vs {s}",
            t.s_st
        );
        for (i, (&held, &limit)) in t.g_st.iter().zip(&g).enumerate() {
            assert!(
                rel(held, limit) < 5e-8,
                "D {D}, λ {lambda}: gain {i} {held} vs {limit}"
            );
        }
    }
    for lambda in [1e3, 1e7, 1e9, 1e10, 1e12, 1e15, 1e20] {
        check::<3>(lambda);
        check::<5>(lambda);
    }
}

#[test]
fn a_fixed_lambda_skips_the_search_and_matches_too() {
    let sig: Vec<Vec<f64>> = (0..5).map(|i| signal(400, 3 + i, 1.0, 1e-3)).collect();
    let refs: Vec<&[f64]> = sig.iter().map(|v| v.as_slice()).collect();
    let st = SplineSettings {
        order: 5,
        log_lambda: Some(11.0),
        ..Default::default()
    };
    let many = smooth_splines(&refs, 0.01, &st);
    for (i, s) in refs.iter().enumerate() {
        assert_same(
            &many[i],
            &smooth_spline(s, 0.01, &st),
            &format!("signal {i}"),
        );
    }
}

#[test]
fn table_columns_are_smoothed_into_their_tables_as_one_at_a_time_bit_for_bit() {
    // two tables of 9 columns: complete columns (lanes, several λ), one with a gap
    // (the one-signal pass), a constant one, one too short to smooth (None: NaN)
    let width = 9;
    let table = |rows: usize, seed: u64| -> Vec<f64> {
        let cols: Vec<Vec<f64>> = (0..width)
            .map(|c| match c {
                6 => {
                    let mut y = signal(rows, seed + 6, 0.7, 2e-3);
                    y[rows / 3..rows / 3 + 7].fill(f64::NAN);
                    y
                }
                7 => vec![0.25; rows],
                8 => (0..rows)
                    .map(|k| if k < 4 { k as f64 } else { f64::NAN })
                    .collect(),
                _ => signal(
                    rows,
                    seed + c as u64,
                    0.3 + 0.25 * c as f64,
                    1e-3 * (1 + c % 3) as f64,
                ),
            })
            .collect();
        (0..rows * width)
            .map(|e| cols[e % width][e / width])
            .collect()
    };
    let (a, b) = (table(3000, 70), table(400, 90));
    let st = SplineSettings::default();
    let out = smooth_table_columns(&[&a, &b], width, 0.01, &st);
    assert_eq!(out.len(), 2);
    for ((t, fits), input) in out.iter().zip([&a, &b]) {
        let rows = input.len() / width;
        assert_eq!(fits.len(), width);
        for c in 0..width {
            let col: Vec<f64> = (0..rows).map(|k| input[k * width + c]).collect();
            let want = smooth_spline(&col, 0.01, &st);
            let got =
                |v: &[f64]| -> Vec<u64> { (0..rows).map(|k| v[k * width + c].to_bits()).collect() };
            match want {
                Some(w) => {
                    let f = fits[c].expect("smoothed");
                    assert_eq!(f.log_lambda.to_bits(), w.log_lambda.to_bits(), "λ {c}");
                    assert_eq!(f.noise_sd.to_bits(), w.noise_sd.to_bits(), "σ {c}");
                    for (g, w) in [
                        (got(&t.value), &w.value),
                        (got(&t.rate), &w.rate),
                        (got(&t.accel), &w.accel),
                    ] {
                        let w: Vec<u64> = w.iter().map(|x| x.to_bits()).collect();
                        assert_eq!(g, w, "column {c} of a {rows}-row table");
                    }
                }
                None => {
                    assert_eq!(c, 8, "only the short column fails");
                    assert!(fits[c].is_none());
                    assert!((0..rows).all(|k| t.value[k * width + c].is_nan()));
                }
            }
        }
    }
    assert!(smooth_table_columns(&[&[]], 0, 0.01, &st)[0].1.is_empty());
}

/// `spline_fits` gives the λ and noise level `smooth_splines` reports, bit for bit (orders 3 and 5, a
/// smoothing factor, signals with gaps, a constant one and one too short), and a signal
/// smoothed with that λ fixed and no factor is the signal `smooth_splines` gives.
#[test]
fn the_lambdas_alone_are_the_ones_the_smoothing_uses() {
    let mut gappy = signal(700, 9, 1.3, 0.01);
    for v in &mut gappy[200..230] {
        *v = f64::NAN;
    }
    let sigs: Vec<Vec<f64>> = vec![
        signal(900, 1, 0.7, 0.004),
        signal(900, 2, 2.1, 0.02),
        gappy,
        vec![0.25; 300],
        vec![1.0, 2.0, f64::NAN, 3.0],
        signal(333, 5, 1.0, 0.0),
    ];
    let refs: Vec<&[f64]> = sigs.iter().map(|s| &s[..]).collect();
    for (order, factor, shared) in [
        (3, 1.0, false),
        (5, 1.0, false),
        (5, 4.0, false),
        (5, 1.0, true),
    ] {
        let s = SplineSettings {
            order,
            smoothing_factor: factor,
            shared_lambda: shared,
            ..SplineSettings::default()
        };
        let full = smooth_splines(&refs, 0.01, &s);
        let lls = spline_fits(&refs, 0.01, &s);
        for (k, (f, ll)) in full.iter().zip(&lls).enumerate() {
            assert_eq!(
                f.as_ref()
                    .map(|f| (f.log_lambda.to_bits(), f.noise_sd.to_bits())),
                ll.map(|c| (c.log_lambda.to_bits(), c.noise_sd.to_bits())),
                "order {order}, factor {factor}, shared {shared}, signal {k}"
            );
            if let (Some(f), Some(fit)) = (f, ll) {
                if fit.log_lambda.is_finite() {
                    let fixed = SplineSettings {
                        log_lambda: Some(fit.log_lambda),
                        smoothing_factor: 1.0,
                        ..s.clone()
                    };
                    let again = smooth_spline(refs[k], 0.01, &fixed);
                    assert_same(&again, &Some(f.clone()), &format!("signal {k} again"));
                }
            }
        }
    }
}

/// `search_rate_hz`: the likelihood search on every k-th sample (k = ⌈rate / search rate⌉),
/// its λ carried back at the same half-power frequency (log₁₀ λ − log₁₀ k): the one-signal
/// path gives the decimated signal's λ minus log₁₀ k, the lanes the same bit for bit, the
/// shared λ likewise; a rate at or below the search rate is searched as it is.
#[test]
fn a_search_rate_searches_every_kth_sample_at_the_same_half_power_frequency() {
    let s = SplineSettings {
        order: 5,
        search_rate_hz: Some(100.0),
        ..SplineSettings::default()
    };
    assert_eq!(
        [0.01, 0.004, 0.005, 1.0 / 120.0, 0.02].map(|dt| s.search_step(dt)),
        [1, 3, 2, 2, 1]
    );
    let (dt, k) = (0.004, 3usize);
    let sigs = [signal(2500, 11, 1.1, 0.01), signal(2500, 12, 0.6, 0.02)];
    let refs: Vec<&[f64]> = sigs.iter().map(|x| &x[..]).collect();
    let dec: Vec<Vec<f64>> = sigs
        .iter()
        .map(|x| x.iter().step_by(k).copied().collect())
        .collect();
    let dec_refs: Vec<&[f64]> = dec.iter().map(|x| &x[..]).collect();
    let plain = SplineSettings {
        search_rate_hz: None,
        ..s.clone()
    };
    let down = (k as f64).log10();
    let lanes = smooth_splines(&refs, dt, &s);
    for (c, y) in refs.iter().enumerate() {
        let full = smooth_spline(y, dt, &s).expect("smoothed");
        let d = smooth_spline(dec_refs[c], dt * k as f64, &plain).expect("decimated");
        assert_eq!(full.log_lambda.to_bits(), (d.log_lambda - down).to_bits());
        let (a, b) = (
            SplineSettings::half_power_hz(5, full.log_lambda, dt).expect("f_c"),
            SplineSettings::half_power_hz(5, d.log_lambda, dt * k as f64).expect("f_c"),
        );
        assert!((a / b - 1.0).abs() < 1e-12, "{a} Hz vs {b} Hz");
        assert_same(&lanes[c], &Some(full), &format!("signal {c}: lanes"));
    }
    let shared = SplineSettings {
        shared_lambda: true,
        ..s.clone()
    };
    let joint = crate::shared_log_lambda(&refs, dt, &shared).expect("shared");
    let joint_dec = crate::shared_log_lambda(&dec_refs, dt * k as f64, &plain).expect("shared");
    assert_eq!(joint.to_bits(), (joint_dec - down).to_bits());
    // at or below the search rate nothing changes
    let at_100 = SplineSettings {
        search_rate_hz: Some(100.0),
        ..plain.clone()
    };
    let y = &refs[0][..1000];
    assert_same(
        &smooth_spline(y, 0.01, &at_100),
        &smooth_spline(y, 0.01, &plain),
        "100 Hz",
    );
}
