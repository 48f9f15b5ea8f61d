//! `smooth_splines` (many signals at once, in SIMD lanes, with shared gain tables and plans)
//! gives what `smooth_spline` gives one signal at a time, bit for bit, for any mix of
//! signals: lengths, noise levels, slopes, missing runs, constants and repeated signals.

use filter::{smooth_spline, smooth_splines, Smoothed, SplineSettings};
use proptest::prelude::*;

/// One signal: a sum of a slope and a sine with deterministic noise (a 64-bit LCG), and
/// an optional run of missing samples.
#[derive(Clone, Debug)]
struct Spec {
    slope: f64,
    amp: f64,
    freq: f64,
    noise: f64,
    seed: u64,
    gap: Option<(usize, usize)>,
    constant: bool,
}

fn spec() -> impl Strategy<Value = Spec> {
    (
        -1.0f64..1.0,
        0.0f64..0.5,
        0.1f64..3.0,
        prop_oneof![Just(0.0), 1e-5f64..1e-2],
        any::<u64>(),
        prop::option::weighted(0.3, (0usize..200, 1usize..12)),
        prop::bool::weighted(0.1),
    )
        .prop_map(|(slope, amp, freq, noise, seed, gap, constant)| Spec {
            slope,
            amp,
            freq,
            noise,
            seed,
            gap,
            constant,
        })
}

fn signal(s: &Spec, n: usize) -> Vec<f64> {
    let mut state = s.seed | 1;
    let mut u = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut y: Vec<f64> = (0..n)
        .map(|k| {
            if s.constant {
                return 0.25;
            }
            let t = k as f64 * 0.01;
            s.slope * t + s.amp * (2.0 * std::f64::consts::PI * s.freq * t).sin() + s.noise * u()
        })
        .collect();
    if let Some((start, len)) = s.gap {
        for v in y.iter_mut().skip(start).take(len) {
            *v = f64::NAN;
        }
    }
    y
}

fn same(a: &Option<Smoothed>, b: &Option<Smoothed>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            a.log_lambda.to_bits() == b.log_lambda.to_bits()
                && a.noise_sd.to_bits() == b.noise_sd.to_bits()
                && bits(&a.value) == bits(&b.value)
                && bits(&a.rate) == bits(&b.rate)
                && bits(&a.accel) == bits(&b.accel)
        }
        _ => false,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn many_at_once_equal_one_at_a_time(
        specs in prop::collection::vec(spec(), 1..14),
        lengths in prop::collection::vec(prop_oneof![Just(60usize), Just(250), 20usize..300], 1..3),
        order in prop_oneof![Just(3usize), Just(5)],
        repeat in any::<bool>(),
    ) {
        // signals of one or two lengths; with `repeat`, the first signal again at the end
        let mut sig: Vec<Vec<f64>> = specs
            .iter()
            .enumerate()
            .map(|(i, s)| signal(s, lengths[i % lengths.len()]))
            .collect();
        if repeat {
            sig.push(sig[0].clone());
        }
        let refs: Vec<&[f64]> = sig.iter().map(|v| v.as_slice()).collect();
        let st = SplineSettings { order, ..Default::default() };
        let many = smooth_splines(&refs, 0.01, &st);
        prop_assert_eq!(many.len(), refs.len());
        for (i, y) in refs.iter().enumerate() {
            let one = smooth_spline(y, 0.01, &st);
            prop_assert!(same(&many[i], &one), "signal {} of {} (length {})", i, refs.len(), y.len());
        }
    }
}
