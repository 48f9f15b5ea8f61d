//! Quintic smoothing spline as a Kalman / Rauch–Tung–Striebel smoother, its smoothing
//! parameter chosen by maximum likelihood.
//!
//! The signal is modelled as a triple integral of white noise (a "constant-jerk" prior),
//! observed with white noise of variance r:
//!
//! ```text
//! x = [p, ṗ, p̈],   x_{k+1} = F x_k + w_k,   y_k = p_k + e_k,
//! F = [[1, h, h²/2], [0, 1, h], [0, 0, 1]],
//! Q = q [[h⁵/20, h⁴/8, h³/6], [h⁴/8, h³/3, h²/2], [h³/6, h²/2, h]],   E e² = r.
//! ```
//!
//! With a diffuse prior on the initial state, the smoothed mean E[x_k | y_1..N] is the
//! quintic smoothing spline minimising Σ (y_k − f(t_k))² + (r/q) ∫ (f‴)² dt (Wahba; Woltring's
//! GCVSPL computes the same spline family), and it delivers the first and second derivatives
//! with the positions, continuous, with no padding or start-up transient at the trial ends:
//! the ends simply get the larger posterior variance the data imply.
//!
//! The ratio λ = q/r is chosen per signal by maximising the marginal likelihood of the data
//! (the prediction-error decomposition of the Kalman filter, the noise variance r
//! concentrated out, the first three — diffuse — innovations left out), by a golden-section
//! search over log₁₀ λ. Missing samples (NaN) are skipped by the filter (no update), so gaps
//! are bridged by the prior and reported by the caller. A `bias` factor (≥ 1 smooths more)
//! scales the chosen λ down: the likelihood optimum is tuned to the positions, and
//! accelerations benefit from a little more smoothing (docs/ACCURACY.md).

use serde::{Deserialize, Serialize};

type M3 = [[f64; 3]; 3];

/// Settings of the smoothing spline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SplineSettings {
    /// Search interval of log₁₀(q/r) in SI units (q: jerk noise spectral density, r: noise
    /// variance), default [−4, 16].
    pub log_lambda_range: [f64; 2],
    /// Fixed log₁₀(q/r) instead of the likelihood search (`None`: search).
    pub log_lambda: Option<f64>,
    /// Extra smoothing: λ is divided by `smoothing_factor` after the search (default 1).
    pub smoothing_factor: f64,
}

impl Default for SplineSettings {
    fn default() -> Self {
        SplineSettings {
            log_lambda_range: [-4.0, 16.0],
            log_lambda: None,
            smoothing_factor: 1.0,
        }
    }
}

impl SplineSettings {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), String> {
        let [a, b] = self.log_lambda_range;
        if !(a.is_finite() && b.is_finite() && a < b) {
            return Err(format!(
                "log_lambda_range must be increasing, got [{a}, {b}]"
            ));
        }
        if !(self.smoothing_factor.is_finite() && self.smoothing_factor > 0.0) {
            return Err(format!(
                "smoothing_factor must be positive, got {}",
                self.smoothing_factor
            ));
        }
        Ok(())
    }
}

/// The result of smoothing one signal.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Smoothed {
    /// Smoothed positions.
    #[serde(skip)]
    pub value: Vec<f64>,
    /// First derivative.
    #[serde(skip)]
    pub rate: Vec<f64>,
    /// Second derivative.
    #[serde(skip)]
    pub accel: Vec<f64>,
    /// log₁₀(q/r) used.
    pub log_lambda: f64,
    /// Estimated noise standard deviation √r (signal units).
    pub noise_sd: f64,
}

fn mat_mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

fn transpose(a: &M3) -> M3 {
    let mut t = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = a[j][i];
        }
    }
    t
}

fn inverse_spd(a: &M3) -> Option<M3> {
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    if !(det.is_finite()) || det == 0.0 {
        return None;
    }
    let d = 1.0 / det;
    Some([
        [
            (a[1][1] * a[2][2] - a[1][2] * a[2][1]) * d,
            (a[0][2] * a[2][1] - a[0][1] * a[2][2]) * d,
            (a[0][1] * a[1][2] - a[0][2] * a[1][1]) * d,
        ],
        [
            (a[1][2] * a[2][0] - a[1][0] * a[2][2]) * d,
            (a[0][0] * a[2][2] - a[0][2] * a[2][0]) * d,
            (a[0][2] * a[1][0] - a[0][0] * a[1][2]) * d,
        ],
        [
            (a[1][0] * a[2][1] - a[1][1] * a[2][0]) * d,
            (a[0][1] * a[2][0] - a[0][0] * a[2][1]) * d,
            (a[0][0] * a[1][1] - a[0][1] * a[1][0]) * d,
        ],
    ])
}

struct Model3 {
    f: M3,
    q: M3,
}

/// The model in scaled state units x̃ = [p, h ṗ, h² p̈] (all components of the same
/// magnitude, so the diffuse prior loses no precision): F̃ = [[1, 1, ½], [0, 1, 1], [0, 0, 1]],
/// Q̃ = q h⁵ [[1/20, 1/8, 1/6], [1/8, 1/3, 1/2], [1/6, 1/2, 1]].
fn model(h: f64, lambda: f64) -> Model3 {
    let f = [[1.0, 1.0, 0.5], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]];
    let s = lambda * h.powi(5);
    let q = [
        [s / 20.0, s / 8.0, s / 6.0],
        [s / 8.0, s / 3.0, s / 2.0],
        [s / 6.0, s / 2.0, s],
    ];
    Model3 { f, q }
}

/// Initial state and diffuse covariance: standard deviation 10 × the data's range in every
/// scaled component (for the acceleration 10·range/h², far wider than anything a signal
/// sampled at h can show). Wider priors only lose precision in the first updates (the
/// classic diffuse-Kalman cancellation): measured on a quadratic, sd 10³·range gives a
/// rate error of 0.17 at the first sample, 10·range 1e-7.
fn prior(y: &[f64]) -> ([f64; 3], M3) {
    let first = y.iter().copied().find(|v| v.is_finite()).unwrap_or(0.0);
    let scale = y
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max((v - first).abs()))
        .max(1e-3);
    let k = 1e2 * scale * scale;
    (
        [first, 0.0, 0.0],
        [[k, 0.0, 0.0], [0.0, k, 0.0], [0.0, 0.0, k]],
    )
}

/// Kalman filter pass with r = 1; returns −2 log L (σ² concentrated out) and the number of
/// innovations used, storing the filtered/predicted moments when `store` is given.
fn kalman(y: &[f64], h: f64, lambda: f64, mut store: Option<&mut Store>) -> Option<(f64, f64)> {
    let m = model(h, lambda);
    let ft = transpose(&m.f);
    let (mut x, mut p) = prior(y);
    let mut sum_e2 = 0.0;
    let mut sum_logs = 0.0;
    let mut used = 0usize;
    let mut seen = 0usize;
    for (k, &yk) in y.iter().enumerate() {
        if k > 0 {
            // predict
            let xp = [
                m.f[0][0] * x[0] + m.f[0][1] * x[1] + m.f[0][2] * x[2],
                m.f[1][1] * x[1] + m.f[1][2] * x[2],
                x[2],
            ];
            let fp = mat_mul(&m.f, &p);
            let mut pp = mat_mul(&fp, &ft);
            for i in 0..3 {
                for j in 0..3 {
                    pp[i][j] += m.q[i][j];
                }
            }
            x = xp;
            p = pp;
        }
        if let Some(s) = store.as_deref_mut() {
            s.xp[k] = x;
            s.pp[k] = p;
        }
        if yk.is_finite() {
            let s = p[0][0] + 1.0;
            let e = yk - x[0];
            let g = [p[0][0] / s, p[1][0] / s, p[2][0] / s];
            for i in 0..3 {
                x[i] += g[i] * e;
            }
            let row0 = p[0];
            for i in 0..3 {
                for j in 0..3 {
                    p[i][j] -= g[i] * row0[j];
                }
            }
            // symmetrise
            for i in 0..3 {
                for j in i + 1..3 {
                    let a = 0.5 * (p[i][j] + p[j][i]);
                    p[i][j] = a;
                    p[j][i] = a;
                }
            }
            seen += 1;
            if seen > 3 {
                sum_e2 += e * e / s;
                sum_logs += s.ln();
                used += 1;
            }
        }
        if let Some(s) = store.as_deref_mut() {
            s.xf[k] = x;
            s.pf[k] = p;
        }
    }
    if used < 2 {
        return None;
    }
    let n = used as f64;
    let sigma2 = sum_e2 / n;
    if !(sigma2.is_finite()) {
        return None;
    }
    let m2ll = n * sigma2.max(1e-300).ln() + sum_logs;
    Some((m2ll, sigma2))
}

struct Store {
    xp: Vec<[f64; 3]>,
    pp: Vec<M3>,
    xf: Vec<[f64; 3]>,
    pf: Vec<M3>,
}

/// Smooths one uniformly sampled signal (step `dt`, s) with the quintic smoothing spline,
/// returning positions, first and second derivatives. NaN samples are treated as missing.
/// Returns `None` when fewer than 5 finite samples exist.
pub fn smooth_spline(y: &[f64], dt: f64, settings: &SplineSettings) -> Option<Smoothed> {
    let n = y.len();
    if y.iter().filter(|v| v.is_finite()).count() < 5 || !(dt > 0.0) {
        return None;
    }
    // A constant signal needs no smoothing (and has no likelihood optimum).
    let first = y.iter().copied().find(|v| v.is_finite()).unwrap_or(0.0);
    if y.iter().filter(|v| v.is_finite()).all(|v| *v == first) {
        return Some(Smoothed {
            value: y.iter().map(|_| first).collect(),
            rate: vec![0.0; n],
            accel: vec![0.0; n],
            log_lambda: f64::INFINITY,
            noise_sd: 0.0,
        });
    }
    let objective = |ll: f64| kalman(y, dt, 10f64.powf(ll), None).map_or(f64::INFINITY, |v| v.0);
    let log_lambda = match settings.log_lambda {
        Some(v) => v,
        None => {
            let [lo, hi] = settings.log_lambda_range;
            // coarse grid, then golden section around the best grid point
            let steps = 40;
            let mut best = (lo, f64::INFINITY);
            for i in 0..=steps {
                let ll = lo + (hi - lo) * i as f64 / steps as f64;
                let v = objective(ll);
                if v < best.1 {
                    best = (ll, v);
                }
            }
            let w = (hi - lo) / steps as f64;
            let (mut a, mut b) = ((best.0 - w).max(lo), (best.0 + w).min(hi));
            let g = 0.5 * (5f64.sqrt() - 1.0);
            let mut c = b - g * (b - a);
            let mut d = a + g * (b - a);
            let (mut fc, mut fd) = (objective(c), objective(d));
            for _ in 0..40 {
                if fc < fd {
                    b = d;
                    d = c;
                    fd = fc;
                    c = b - g * (b - a);
                    fc = objective(c);
                } else {
                    a = c;
                    c = d;
                    fc = fd;
                    d = a + g * (b - a);
                    fd = objective(d);
                }
            }
            0.5 * (a + b)
        }
    };
    let used_ll = log_lambda - settings.smoothing_factor.log10();
    let mut store = Store {
        xp: vec![[0.0; 3]; n],
        pp: vec![[[0.0; 3]; 3]; n],
        xf: vec![[0.0; 3]; n],
        pf: vec![[[0.0; 3]; 3]; n],
    };
    let (_, sigma2) = kalman(y, dt, 10f64.powf(used_ll), Some(&mut store))?;
    // RTS backward pass
    let m = model(dt, 10f64.powf(used_ll));
    let ft = transpose(&m.f);
    let mut xs = store.xf.clone();
    for k in (0..n - 1).rev() {
        let inv = inverse_spd(&store.pp[k + 1])?;
        let c = mat_mul(&mat_mul(&store.pf[k], &ft), &inv);
        let d = [
            xs[k + 1][0] - store.xp[k + 1][0],
            xs[k + 1][1] - store.xp[k + 1][1],
            xs[k + 1][2] - store.xp[k + 1][2],
        ];
        for i in 0..3 {
            xs[k][i] = store.xf[k][i] + c[i][0] * d[0] + c[i][1] * d[1] + c[i][2] * d[2];
        }
    }
    Some(Smoothed {
        value: xs.iter().map(|x| x[0]).collect(),
        rate: xs.iter().map(|x| x[1] / dt).collect(),
        accel: xs.iter().map(|x| x[2] / (dt * dt)).collect(),
        log_lambda: used_ll,
        noise_sd: sigma2.sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic standard normal numbers (Box–Muller on a 64-bit LCG), for tests.
    pub(super) fn normals(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut u = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| (-2.0 * u().ln()).sqrt() * (2.0 * std::f64::consts::PI * u()).cos())
            .collect()
    }

    #[test]
    fn reproduces_a_quadratic_exactly_without_noise_in_derivatives() {
        // A quadratic has f‴ = 0: the spline interpolates it whatever λ.
        let dt = 0.01;
        let y: Vec<f64> = (0..200)
            .map(|k| {
                let t = k as f64 * dt;
                1.0 + 2.0 * t - 3.0 * t * t
            })
            .collect();
        let s = smooth_spline(
            &y,
            dt,
            &SplineSettings {
                log_lambda: Some(2.0),
                ..Default::default()
            },
        )
        .expect("smoothed");
        for k in 0..200 {
            let t = k as f64 * dt;
            assert!((s.value[k] - y[k]).abs() < 2e-6);
            assert!(
                (s.rate[k] - (2.0 - 6.0 * t)).abs() < 1e-4,
                "rate at {k}: {}",
                s.rate[k] - (2.0 - 6.0 * t)
            );
            assert!(
                (s.accel[k] + 6.0).abs() < 1e-2,
                "accel at {k}: {}",
                s.accel[k]
            );
        }
    }

    #[test]
    fn recovers_a_noisy_sine_and_its_derivatives_and_the_noise_level() {
        let dt = 0.01;
        let w = 2.0 * std::f64::consts::PI * 1.5;
        let noise = normals(400, 7);
        let y: Vec<f64> = (0..400)
            .map(|k| (w * k as f64 * dt).sin() + 0.01 * noise[k])
            .collect();
        let s = smooth_spline(&y, dt, &SplineSettings::default()).expect("smoothed");
        assert!((s.noise_sd - 0.01).abs() < 0.002, "noise sd {}", s.noise_sd);
        let (mut ev, mut ea) = (0.0f64, 0.0f64);
        for k in 20..380 {
            let t = k as f64 * dt;
            ev = ev.max((s.rate[k] - w * (w * t).cos()).abs());
            ea = ea.max((s.accel[k] + w * w * (w * t).sin()).abs());
        }
        // |v| ≤ 9.4, |a| ≤ 89: the likelihood optimum fits positions; accelerations of a
        // pure sine want about 100 times the smoothing (measured: max error 15.7 → 2.6).
        assert!(ev < 0.5, "rate error {ev}");
        assert!(ea < 20.0, "accel error {ea}");
        let more = SplineSettings {
            smoothing_factor: 100.0,
            ..Default::default()
        };
        let s = smooth_spline(&y, dt, &more).expect("smoothed");
        let ea = (20..380)
            .map(|k| (s.accel[k] + w * w * (w * k as f64 * dt).sin()).abs())
            .fold(0.0f64, f64::max);
        assert!(ea < 6.0, "accel error with more smoothing {ea}");
    }

    #[test]
    fn missing_samples_are_bridged() {
        let dt = 0.01;
        let mut y: Vec<f64> = (0..200).map(|k| (k as f64 * dt).powi(2)).collect();
        for v in &mut y[90..100] {
            *v = f64::NAN;
        }
        let s = smooth_spline(
            &y,
            dt,
            &SplineSettings {
                log_lambda: Some(6.0),
                ..Default::default()
            },
        )
        .expect("smoothed");
        for k in 90..100 {
            assert!((s.value[k] - (k as f64 * dt).powi(2)).abs() < 1e-6);
        }
    }
}
