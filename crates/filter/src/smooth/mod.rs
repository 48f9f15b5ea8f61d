//! Smoothing splines (quintic and of higher degree) as a Kalman / Rauch–Tung–Striebel
//! smoother, the smoothing parameter chosen by maximum likelihood.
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
//! concentrated out, the first three — diffuse — innovations left out), by a grid and Brent's
//! method over log₁₀ λ. Missing samples (NaN) are skipped by the filter (no update), so gaps
//! are bridged by the prior and reported by the caller. `smoothing_factor` (> 1 smooths more)
//! divides the chosen λ; the default 1 keeps the likelihood optimum.
//!
//! `order` m generalises the prior to an m-fold integral of white noise (state
//! [f, f′, …, f⁽ᵐ⁻¹⁾], the spline of degree 2m − 1 minimising Σ(y − f)² + (r/q)∫(f⁽ᵐ⁾)²):
//! m = 3 is the quintic spline above; kinecon's pipeline uses m = 5, which measured best for
//! accelerations of smooth human-like motions, trial ends included (docs/ACCURACY.md).

//!
//! # Where the parts live
//!
//! - `state_space`: the model F, Q, the prior, prediction, covariance propagation and
//!   update, the RTS gain;
//! - `kalman`: the filter pass and its likelihood (with the steady-state shortcut and the
//!   pruning bound), the RTS pass, the final smoothing;
//! - `search`: the grid and Brent's method over log₁₀ λ;
//! - `result`: normalisation, the trivial signals, the result in signal units.
//!
//! [`crate::smooth_lanes`] runs the same steps for many signals at once, bit for bit.

use serde::{Deserialize, Serialize};

pub(crate) mod kalman;
pub(crate) mod result;
pub(crate) mod search;
mod shared;
pub(crate) mod state_space;

use kalman::{finish, neg2_log_likelihood};
use result::{normalise, trivial, Trivial};
use search::search;
pub use shared::shared_log_lambda;

/// Settings of the smoothing spline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SplineSettings {
    /// Order m of the penalty ∫ (f⁽ᵐ⁾)², dimensionless: the spline has degree 2m − 1 and
    /// the filter's state [f, f′, …, f⁽ᵐ⁻¹⁾] has m components. From
    /// [`SplineSettings::MIN_ORDER`] = 3 (the quintic spline, the default here; the state
    /// must hold f″) to [`SplineSettings::MAX_ORDER`] = 7 (degree 13); kinecon's `process`
    /// uses 5.
    pub order: usize,
    /// Search interval of log₁₀ λ, λ = q/r in s^(1−2m) (q: spectral density of the m-th
    /// derivative's white noise, in signal units² s^(1−2m); r: noise variance, in signal
    /// units²), default [−4, 40].
    pub log_lambda_range: [f64; 2],
    /// Fixed log₁₀ λ (λ in s^(1−2m)) instead of the likelihood search (`None`: search).
    pub log_lambda: Option<f64>,
    /// Extra smoothing, dimensionless: λ is divided by `smoothing_factor` after the search
    /// (default 1; > 1 smooths more).
    pub smoothing_factor: f64,
    /// Signals smoothed together ([`smooth_splines`](crate::smooth_splines), one table of
    /// [`smooth_table_columns`](crate::smooth_table_columns)) share one λ, the maximiser of
    /// their joint likelihood Σ_c log L_c(λ), each signal with its own noise variance
    /// concentrated out ([`shared_log_lambda`]); `false` (the default): each signal its own
    /// likelihood optimum. One signal alone gets the same λ either way.
    pub shared_lambda: bool,
    /// Highest rate of the likelihood search, Hz (`None`, the default: the signal's own
    /// rate). A signal sampled faster is searched on every k-th sample, k = ⌈rate /
    /// `search_rate_hz`⌉, and the λ found carried back to the full rate at the same
    /// half-power frequency (log₁₀ λ − log₁₀ k; [`SplineSettings::half_power_hz`]), then
    /// smoothed at the full rate: marker error correlated over several frames (skin and
    /// cluster motion) is taken for motion by a white-noise likelihood on densely sampled
    /// trials (docs/ACCURACY.md, "Correlated marker noise at high rates").
    pub search_rate_hz: Option<f64>,
}

impl Default for SplineSettings {
    fn default() -> Self {
        SplineSettings {
            order: 3,
            log_lambda_range: [-4.0, 40.0],
            log_lambda: None,
            smoothing_factor: 1.0,
            shared_lambda: false,
            search_rate_hz: None,
        }
    }
}

impl SplineSettings {
    /// The smallest order accepted: the filter's state must hold the acceleration f″.
    pub const MIN_ORDER: usize = 3;
    /// The largest order accepted (the orders the filter is built for, 3 to 7).
    pub const MAX_ORDER: usize = 7;

    /// The decimation of the likelihood search for samples `dt` s apart: k = ⌈1 / (dt ·
    /// `search_rate_hz`)⌉ (1: the search at the signal's rate).
    pub fn search_step(&self, dt: f64) -> usize {
        match self.search_rate_hz {
            Some(r) if r > 0.0 && dt > 0.0 && dt * r < 1.0 => {
                // (a rate within 1e-9 of a multiple of the search rate is that multiple)
                ((1.0 / (dt * r)) - 1e-9).ceil().max(1.0) as usize
            }
            _ => 1,
        }
    }

    /// These settings for the search on every k-th sample ([`Self::search_step`]): no
    /// further decimation.
    pub(crate) fn for_decimated(&self) -> SplineSettings {
        SplineSettings {
            search_rate_hz: None,
            ..self.clone()
        }
    }

    /// Whether `order` is one the filter is built for.
    pub(crate) fn order_supported(&self) -> bool {
        (Self::MIN_ORDER..=Self::MAX_ORDER).contains(&self.order)
    }

    /// The half-power frequency f_c (Hz) of the smoother of order m = `order` with log₁₀ λ =
    /// `log_lambda` on samples `dt` seconds apart: away from the trial's ends and well below
    /// the Nyquist frequency the spline is the Wiener filter of an m-fold integral of white
    /// noise (spectral density q/ω^(2m)) observed in white noise of variance r (density r Δt),
    /// whose gain is 1 / (1 + (ω/ω_c)^(2m)), ½ at ω_c = (λ/Δt)^(1/(2m)), f_c = ω_c / 2π — the
    /// Butterworth-like cutoff a lab can compare with its own (docs/FILTER.md). `None` for a
    /// non-finite λ (a constant signal) or a non-positive `dt`.
    pub fn half_power_hz(order: usize, log_lambda: f64, dt: f64) -> Option<f64> {
        if !(log_lambda.is_finite() && dt > 0.0 && order > 0) {
            return None;
        }
        let log_omega = (log_lambda - dt.log10()) / (2 * order) as f64;
        Some(10f64.powf(log_omega) / std::f64::consts::TAU)
    }

    /// Checks the ranges: `order` from [`Self::MIN_ORDER`] to [`Self::MAX_ORDER`], an
    /// increasing finite `log_lambda_range`, a finite `log_lambda` if given, a finite
    /// positive `smoothing_factor`.
    pub fn validate(&self) -> Result<(), String> {
        let [a, b] = self.log_lambda_range;
        if !(a.is_finite() && b.is_finite() && a < b) {
            return Err(format!(
                "log_lambda_range must be increasing, got [{a}, {b}]"
            ));
        }
        if let Some(v) = self.log_lambda {
            if !v.is_finite() {
                return Err(format!("log_lambda must be finite, got {v}"));
            }
        }
        if let Some(r) = self.search_rate_hz {
            if !(r.is_finite() && r > 0.0) {
                return Err(format!(
                    "search_rate_hz must be a positive number of Hz, got {r}"
                ));
            }
        }
        if !(self.smoothing_factor.is_finite() && self.smoothing_factor > 0.0) {
            return Err(format!(
                "smoothing_factor must be positive, got {}",
                self.smoothing_factor
            ));
        }
        if !self.order_supported() {
            return Err(format!(
                "spline order must be {} to {} (the penalty's derivative m; the spline has \
                 degree 2m − 1), got {}",
                Self::MIN_ORDER,
                Self::MAX_ORDER,
                self.order
            ));
        }
        Ok(())
    }
}

/// The result of smoothing one signal.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Smoothed {
    /// Smoothed positions (signal units).
    #[serde(skip)]
    pub value: Vec<f64>,
    /// First derivative (signal units per second).
    #[serde(skip)]
    pub rate: Vec<f64>,
    /// Second derivative (signal units per second squared).
    #[serde(skip)]
    pub accel: Vec<f64>,
    /// log₁₀ λ used (λ in s^(1−2m); +∞ for a constant signal).
    pub log_lambda: f64,
    /// Estimated noise standard deviation √r (signal units).
    pub noise_sd: f64,
}

fn smooth_d<const D: usize>(y_raw: &[f64], dt: f64, settings: &SplineSettings) -> Option<Smoothed> {
    let (y, y0, scale) = normalise(y_raw)?;
    let y = y.as_slice();
    let log_lambda = match settings.log_lambda {
        Some(v) => v,
        None => {
            // on every k-th sample (`search_rate_hz`), carried back at the same half-power
            // frequency
            let k = settings.search_step(dt);
            let dec: Vec<f64>;
            let ys = if k > 1 {
                dec = y.iter().step_by(k).copied().collect();
                &dec[..]
            } else {
                y
            };
            let h = dt * k as f64;
            let obj = |ll: f64, prune: f64| neg2_log_likelihood::<D>(ys, h, 10f64.powf(ll), prune);
            search(
                &obj,
                settings.log_lambda_range[0],
                settings.log_lambda_range[1],
            ) - (k as f64).log10()
        }
    };
    finish::<D>(y, y0, scale, dt, log_lambda, settings)
}

/// Smooths one uniformly sampled signal (step `dt`, s) with the smoothing spline of
/// `settings.order`, returning positions, first and second derivatives. NaN samples are
/// treated as missing. Returns `None` when fewer than 5 finite samples exist, `dt` is not
/// positive, or `settings.order` is outside [`SplineSettings::MIN_ORDER`] to
/// [`SplineSettings::MAX_ORDER`] ([`SplineSettings::validate`] says why).
///
/// Many signals at once: [`smooth_splines`](crate::smooth_splines) gives the same results
/// bit for bit, faster.
pub fn smooth_spline(y: &[f64], dt: f64, settings: &SplineSettings) -> Option<Smoothed> {
    if !settings.order_supported() {
        return None;
    }
    if let Trivial::Done(r) = trivial(y, dt) {
        return r;
    }
    match settings.order {
        3 => smooth_d::<3>(y, dt, settings),
        4 => smooth_d::<4>(y, dt, settings),
        5 => smooth_d::<5>(y, dt, settings),
        6 => smooth_d::<6>(y, dt, settings),
        7 => smooth_d::<7>(y, dt, settings),
        _ => None,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Deterministic standard normal numbers (Box–Muller on a 64-bit LCG), for tests.
    pub(crate) fn normals(n: usize, seed: u64) -> Vec<f64> {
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
        for (k, &yk) in y.iter().enumerate() {
            let t = k as f64 * dt;
            assert!((s.value[k] - yk).abs() < 2e-6);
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
    fn higher_orders_reproduce_polynomials_of_degree_below_m() {
        // m = 5 penalises f⁽⁵⁾: a quartic is in the null space and is reproduced with its
        // exact derivatives whatever λ (here heavy smoothing).
        let dt = 0.01;
        let f = |t: f64| 0.3 - t + 0.5 * t * t + 0.8 * t.powi(3) - 0.4 * t.powi(4);
        let d1 = |t: f64| -1.0 + t + 2.4 * t * t - 1.6 * t.powi(3);
        let d2 = |t: f64| 1.0 + 4.8 * t - 4.8 * t * t;
        let y: Vec<f64> = (0..150).map(|k| f(k as f64 * dt)).collect();
        for order in [4, 5] {
            let st = SplineSettings {
                order,
                log_lambda: Some(if order == 4 { 6.0 } else { 10.0 }),
                ..Default::default()
            };
            let s = smooth_spline(&y, dt, &st).expect("smoothed");
            for k in 0..150 {
                let t = k as f64 * dt;
                if order == 5 {
                    assert!(
                        (s.value[k] - f(t)).abs() < 1e-6,
                        "m5 value at {k}: {:e}",
                        s.value[k] - f(t)
                    );
                    assert!((s.rate[k] - d1(t)).abs() < 1e-3, "m5 rate at {k}");
                    assert!(
                        (s.accel[k] - d2(t)).abs() < 5e-2,
                        "m5 accel at {k}: {}",
                        s.accel[k] - d2(t)
                    );
                }
            }
        }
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

    /// A polynomial of degree `deg` and its first two derivatives (closed forms).
    fn polynomial(deg: usize) -> impl Fn(f64) -> [f64; 3] {
        let c = [0.3, -1.0, 0.5, 0.8, -0.4, 0.2, -0.1, 0.05];
        move |t: f64| {
            let mut v = [0.0; 3];
            for (j, &cj) in c.iter().enumerate().take(deg + 1) {
                let j_f = j as f64;
                v[0] += cj * t.powi(j as i32);
                if j >= 1 {
                    v[1] += cj * j_f * t.powi(j as i32 - 1);
                }
                if j >= 2 {
                    v[2] += cj * j_f * (j_f - 1.0) * t.powi(j as i32 - 2);
                }
            }
            v
        }
    }

    #[test]
    fn the_smallest_and_largest_orders_smooth_and_the_next_ones_are_refused() {
        let dt = 0.01;
        for order in [SplineSettings::MIN_ORDER, SplineSettings::MAX_ORDER] {
            let st = SplineSettings {
                order,
                ..Default::default()
            };
            assert_eq!(st.validate(), Ok(()), "order {order}");
            // a polynomial of degree m − 1 is in the null space of ∫ (f⁽ᵐ⁾)²: reproduced
            // with its derivatives under heavy smoothing (log λ = 5; measured errors ≤
            // 1.0e-6 in rate, 1.2e-5 in acceleration), while one of degree m, outside it,
            // is smoothed away (measured acceleration errors 0.63 at m = 3, 0.16 at m = 7: the
            // order is the one asked for)
            let fixed = SplineSettings {
                log_lambda: Some(5.0),
                ..st.clone()
            };
            let worst = |deg: usize| {
                let f = polynomial(deg);
                let y: Vec<f64> = (0..150).map(|k| f(k as f64 * dt)[0]).collect();
                let s = smooth_spline(&y, dt, &fixed).expect("smoothed");
                let mut e = [0.0f64; 3];
                for k in 0..150 {
                    let want = f(k as f64 * dt);
                    for (e, (got, want)) in e
                        .iter_mut()
                        .zip([s.value[k], s.rate[k], s.accel[k]].iter().zip(want))
                    {
                        *e = e.max((got - want).abs());
                    }
                }
                e
            };
            let [ev, er, ea] = worst(order - 1);
            assert!(
                ev < 1e-6 && er < 1e-5 && ea < 1e-4,
                "m {order}: {ev:e} {er:e} {ea:e}"
            );
            let [_, _, ea] = worst(order);
            assert!(ea > 1e-2, "m {order}: degree m reproduced too ({ea:e})");
            // a noisy sine with λ from the likelihood: the noise level recovered, the
            // positions within 3 noise standard deviations (measured ≤ 1.3 σ)
            let w = 2.0 * std::f64::consts::PI * 1.5;
            let noise = normals(400, 7);
            let y: Vec<f64> = (0..400)
                .map(|k| (w * k as f64 * dt).sin() + 0.01 * noise[k])
                .collect();
            let s = smooth_spline(&y, dt, &st).expect("smoothed");
            assert!(
                (s.noise_sd - 0.01).abs() < 0.002,
                "m {order}: σ {}",
                s.noise_sd
            );
            let ev = (0..400)
                .map(|k| (s.value[k] - (w * k as f64 * dt).sin()).abs())
                .fold(0.0f64, f64::max);
            assert!(ev < 0.03, "m {order}: value error {ev}");
            // and many signals at once give the same, bit for bit
            let many = crate::smooth_splines(&[&y, &y[..300]], dt, &st);
            assert_eq!(many[0], Some(s), "m {order}: lanes");
            assert_eq!(many[1], smooth_spline(&y[..300], dt, &st), "m {order}");
        }
        for order in [SplineSettings::MIN_ORDER - 1, SplineSettings::MAX_ORDER + 1] {
            let st = SplineSettings {
                order,
                ..Default::default()
            };
            let msg = st.validate().expect_err("refused");
            assert!(
                msg.contains("spline order must be 3 to 7")
                    && msg.contains(&format!("got {order}")),
                "{msg}"
            );
            // the smoothing itself refuses it too (no silent fallback to another order)
            let y: Vec<f64> = (0..50).map(|k| (k as f64 * 0.1).sin()).collect();
            assert_eq!(smooth_spline(&y, dt, &st), None, "order {order}");
            assert_eq!(crate::smooth_splines(&[&y], dt, &st), vec![None]);
        }
    }
}
