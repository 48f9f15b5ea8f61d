//! The defaults on densely sampled markers with correlated error (docs/ACCURACY.md,
//! "Correlated marker noise at high rates"): synth's four-DOF reference at 250 Hz over 10 s,
//! its exact markers plus 3 mm Gaussian noise, white or AR(1) with a 20 ms correlation time
//! (the same marginal standard deviation), against the exact reference loads. The defaults
//! search λ on every third frame (`search_rate_hz` = 100 Hz) and carry it back at the same
//! half-power frequency; they must beat the Butterworth pipeline at its best cutoff (4, 5 or
//! 6 Hz, built as `--cutoff-hz` builds it) by 0.7× on both noises, and the search at the full
//! rate must be at least 3× worse on the correlated noise (measured 2026-12-22: defaults
//! 0.110 N·m against 0.259 at 5 Hz and 0.702 searched at 250 Hz; white 0.033 against 0.210).

use invdyn::TrialDynamics;
use pipeline::{process, ProcessSettings, Smoother, TrialInput};

const RATE: f64 = 250.0;

struct Bench {
    model: natcoord::Model,
    truth: TrialDynamics,
    white: TrialInput,
    correlated: TrialInput,
}

fn bench() -> Bench {
    let model = synth::four_dof_model().expect("model");
    let motion = synth::Motion {
        duration_s: 10.0,
        rate_hz: RATE,
        ..synth::Motion::default()
    };
    let r = synth::generate(&model, &motion).expect("reference");
    let truth = synth::reference_loads(&model, &r).expect("truth");
    let sigma = 0.003;
    let white = synth::add_noise(&r.markers, sigma, 20261222).expect("noise");
    // AR(1): e_k = φ e_(k−1) + w_k, φ = exp(−Δt/τ), w of σ √(1 − φ²)
    let phi = (-1.0 / (RATE * 0.02)).exp();
    let zeros: Vec<Vec<[f64; 3]>> = r.markers.iter().map(|f| vec![[0.0; 3]; f.len()]).collect();
    let w = synth::add_noise(&zeros, sigma * (1.0 - phi * phi).sqrt(), 20261223).expect("noise");
    let first = synth::add_noise(&zeros[..1], sigma, 20261224).expect("noise");
    let mut e = first[0].clone();
    let correlated: Vec<Vec<[f64; 3]>> = r
        .markers
        .iter()
        .zip(&w)
        .enumerate()
        .map(|(k, (m, wk))| {
            if k > 0 {
                for (ej, wj) in e.iter_mut().zip(wk) {
                    for d in 0..3 {
                        ej[d] = phi * ej[d] + wj[d];
                    }
                }
            }
            m.iter()
                .zip(&e)
                .map(|(p, n)| [p[0] + n[0], p[1] + n[1], p[2] + n[2]])
                .collect()
        })
        .collect();
    let input =
        |markers: Vec<Vec<[f64; 3]>>| cli::accuracy::input_from_reference(&r, &markers, RATE);
    Bench {
        model,
        truth,
        white: input(white),
        correlated: input(correlated),
    }
}

/// Mean over the joints of the torque's RMS error, interior (0.1 s left out at each end).
fn torque_error(b: &Bench, input: &TrialInput, settings: &ProcessSettings) -> f64 {
    let o = process(&b.model, input, settings).expect("processed");
    let trim = (0.1 * RATE) as usize;
    let frames = o.time.len();
    let nj = b.model.joints().len();
    let mut sum = 0.0;
    for j in 0..nj {
        let mut s2 = 0.0;
        for k in trim..frames - trim {
            let (a, t) = (
                o.loads.frame(k).expect("frame"),
                b.truth.frame(k).expect("truth"),
            );
            assert_eq!(a.status, invdyn::DynStatus::Solved, "frame {k}");
            s2 += (a.joints[j].torque[0] - t.joints[j].torque[0]).powi(2);
        }
        sum += (s2 / (frames - 2 * trim) as f64).sqrt();
    }
    sum / nj as f64
}

fn cutoff(hz: f64) -> ProcessSettings {
    let o = cli::options::SettingsOptions {
        cutoff_hz: Some(filter::Cutoff::Hz(hz)),
        ..Default::default()
    };
    cli::options::resolve_settings(&o).expect("settings").0
}

#[test]
fn the_defaults_search_lambda_at_100_hz_and_beat_the_best_cutoff_on_correlated_noise() {
    let b = bench();
    let defaults = ProcessSettings::default();
    let at_full_rate = {
        let mut s = ProcessSettings::default();
        if let Smoother::Spline(sp) = &mut s.smoother {
            sp.search_rate_hz = None;
        }
        s
    };
    for (name, input) in [("white", &b.white), ("correlated", &b.correlated)] {
        let ours = torque_error(&b, input, &defaults);
        let best = [4.0, 5.0, 6.0]
            .map(|hz| torque_error(&b, input, &cutoff(hz)))
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        assert!(
            ours <= 0.7 * best,
            "{name}: defaults {ours:.4} N·m, best cutoff {best:.4} N·m"
        );
        if name == "correlated" {
            let full = torque_error(&b, input, &at_full_rate);
            assert!(
                full >= 3.0 * ours,
                "{name}: searched at 250 Hz {full:.4} N·m, at 100 Hz {ours:.4} N·m"
            );
        }
    }
}
