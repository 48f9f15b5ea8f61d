//! Seeded Gaussian marker noise.

use synth::{add_noise, SynthError};

fn grid(frames: usize, markers: usize) -> Vec<Vec<[f64; 3]>> {
    (0..frames)
        .map(|k| {
            (0..markers)
                .map(|m| [k as f64, m as f64, -(k as f64) * 0.5])
                .collect()
        })
        .collect()
}

#[test]
fn same_seed_same_data_other_seed_other_data() {
    let base = grid(201, 13);
    let a = add_noise(&base, 0.003, 20261212).expect("noise");
    let b = add_noise(&base, 0.003, 20261212).expect("noise");
    let c = add_noise(&base, 0.003, 20261213).expect("noise");
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_ne!(a, base);
}

#[test]
fn sample_mean_and_std_match_sigma() {
    let sigma = 0.003;
    let base = grid(2000, 13);
    let noisy = add_noise(&base, sigma, 7).expect("noise");
    let mut d = Vec::new();
    for (fa, fb) in noisy.iter().zip(&base) {
        for (p, q) in fa.iter().zip(fb) {
            for k in 0..3 {
                d.push(p[k] - q[k]);
            }
        }
    }
    let n = d.len() as f64; // 78 000 draws
    let mean = d.iter().sum::<f64>() / n;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let std = var.sqrt();
    // Standard error of the mean σ/√n ≈ 1.07e-5 and of the std σ/√(2n) ≈ 7.6e-6: 5 SE.
    assert!(mean.abs() < 5.0 * sigma / n.sqrt(), "mean {mean:e}");
    assert!(
        (std - sigma).abs() < 5.0 * sigma / (2.0 * n).sqrt(),
        "std {std:e}"
    );
    // Independence of consecutive draws: lag-1 correlation within 5/√n.
    let cov: f64 = d
        .windows(2)
        .map(|w| (w[0] - mean) * (w[1] - mean))
        .sum::<f64>()
        / n;
    assert!(
        (cov / var).abs() < 5.0 / n.sqrt(),
        "lag-1 corr {}",
        cov / var
    );
    // Gaussian tails: about 0.27 % beyond 3σ.
    let beyond = d.iter().filter(|x| x.abs() > 3.0 * sigma).count() as f64 / n;
    assert!((beyond - 0.0027).abs() < 0.001, "beyond 3σ: {beyond}");
}

#[test]
fn zero_sigma_is_an_exact_copy_and_bad_sigma_is_an_error() {
    let base = grid(10, 3);
    assert_eq!(add_noise(&base, 0.0, 1).expect("noise"), base);
    for s in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            add_noise(&base, s, 1),
            Err(SynthError::InvalidNoise(_))
        ));
    }
}

#[test]
fn missing_markers_stay_missing() {
    let mut base = grid(5, 2);
    base[2][1] = [f64::NAN; 3];
    let noisy = add_noise(&base, 0.01, 3).expect("noise");
    assert!(noisy[2][1].iter().all(|x| x.is_nan()));
    assert!(noisy[2][0].iter().all(|x| x.is_finite()));
}
