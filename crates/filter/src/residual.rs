//! Winter's residual analysis: choose a cutoff per signal.
//!
//! For a trial cutoff `f`, the residual is the RMS difference between the raw and the
//! filtered signal,
//!
//! ```text
//! R(f) = sqrt( (1/N) Σ (x_i − x̂_i(f))² ).
//! ```
//!
//! Above the signal's bandwidth only noise is removed, and for broadband noise `R(f)` falls
//! almost linearly with `f`. A straight line `R ≈ a + b·f` is fitted by least squares to the
//! residuals over a *noise band* (by default 10 %–25 % of the sampling rate, i.e. 20 %–50 % of
//! Nyquist; choose it above the signal's bandwidth). Its intercept `a` estimates the RMS of the
//! noise. The chosen cutoff is the lowest `f` where the residual curve comes down to `a`:
//! below it, the filter starts removing signal as well as noise (Winter, *Biomechanics and
//! Motor Control of Human Movement*, §3.4.4.3). The crossing is bracketed on a grid of trial
//! cutoffs and refined by bisection.
//!
//! The trial filters are the ones that will be applied (same order, padding, Winter
//! correction), so the chosen cutoff is consistent with its use.

use serde::{Deserialize, Serialize};

use crate::butter::{butter_lowpass, winter_corrected_cutoff};
use crate::error::{FilterError, Result};
use crate::filtfilt::{filtfilt_into, PadType};

/// Options of [`residual_analysis`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ResidualOptions {
    /// Design order of the trial filters.
    pub order: usize,
    /// Padding of the trial filters.
    pub padtype: PadType,
    /// Padding length (None: SciPy's default).
    pub padlen: Option<usize>,
    /// Apply Winter's double-pass correction to the trial filters.
    pub winter_correction: bool,
    /// Lowest trial cutoff, as a fraction of the sampling rate.
    pub min_fraction: f64,
    /// Noise band for the line fit, as fractions of the sampling rate `(lo, hi)`, `hi < 0.5`.
    pub noise_band: (f64, f64),
    /// Number of trial cutoffs on the grid from `min_fraction` to `noise_band.1`.
    pub grid_points: usize,
}

impl Default for ResidualOptions {
    fn default() -> Self {
        ResidualOptions {
            order: 4,
            padtype: PadType::Odd,
            padlen: None,
            winter_correction: false,
            min_fraction: 0.0025,
            noise_band: (0.10, 0.25),
            grid_points: 100,
        }
    }
}

/// Result of a residual analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResidualAnalysis {
    /// Trial cutoffs of the grid, Hz.
    pub cutoffs_hz: Vec<f64>,
    /// Residual RMS at each trial cutoff.
    pub residuals: Vec<f64>,
    /// Intercept of the noise-band line (estimated noise RMS).
    pub noise_rms: f64,
    /// Slope of the noise-band line (per Hz).
    pub slope: f64,
    /// The chosen cutoff, Hz.
    pub cutoff_hz: f64,
    /// True if the residual never rose above the intercept within the grid (signal with no
    /// distinguishable noise or bandwidth below the lowest trial cutoff): the cutoff is then
    /// the grid's end that was reached.
    pub clamped: bool,
}

/// Winter's residual analysis of `signal` sampled at `rate_hz` (see the module docs).
///
/// The signal must be complete (no NaN) and longer than the padding.
pub fn residual_analysis(
    signal: &[f64],
    rate_hz: f64,
    opts: &ResidualOptions,
) -> Result<ResidualAnalysis> {
    check_options(rate_hz, opts)?;
    let mut trial = Trial {
        signal,
        rate_hz,
        opts,
        buf: Vec::with_capacity(signal.len()),
    };
    let m = opts.grid_points;
    let (lo, hi) = opts.noise_band;
    let f_min = opts.min_fraction * rate_hz;
    let f_max = hi * rate_hz;
    let cutoffs: Vec<f64> = (0..m)
        .map(|i| f_min + (f_max - f_min) * i as f64 / (m - 1) as f64)
        .collect();
    let residuals: Vec<f64> = cutoffs
        .iter()
        .map(|&fc| trial.residual(fc))
        .collect::<Result<_>>()?;
    let (slope, noise_rms) = noise_line(&cutoffs, &residuals, lo * rate_hz);

    // Lowest grid cutoff from which the residual stays at or below the intercept: scan down
    // from the top of the grid until the residual exceeds the intercept.
    let above = |r: f64| r > noise_rms;
    let mut j = m - 1;
    while j > 0 && !above(residuals[j - 1]) {
        j -= 1;
    }
    let (cutoff_hz, clamped) = if j == 0 || above(residuals[j]) {
        // Either residuals never exceed the intercept (cutoff: lowest trial) or the residual
        // at the top of the grid already exceeds it (cutoff: highest trial).
        let cutoff_hz = if j == 0 { cutoffs[0] } else { cutoffs[m - 1] };
        (cutoff_hz, true)
    } else {
        // Bisection on [cutoffs[j-1] (above), cutoffs[j] (not above)].
        let (mut a, mut b) = (cutoffs[j - 1], cutoffs[j]);
        for _ in 0..40 {
            let mid = 0.5 * (a + b);
            if above(trial.residual(mid)?) {
                a = mid;
            } else {
                b = mid;
            }
            if b - a < 1e-6 * rate_hz {
                break;
            }
        }
        (0.5 * (a + b), false)
    };
    Ok(ResidualAnalysis {
        cutoffs_hz: cutoffs,
        residuals,
        noise_rms,
        slope,
        cutoff_hz,
        clamped,
    })
}

/// The rate and the options of [`residual_analysis`] checked.
fn check_options(rate_hz: f64, opts: &ResidualOptions) -> Result<()> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(FilterError::InvalidRate(rate_hz));
    }
    let (lo, hi) = opts.noise_band;
    if !(opts.min_fraction > 0.0 && opts.min_fraction < lo && lo < hi && hi < 0.5) {
        return Err(FilterError::InvalidSetting {
            field: "residual noise_band",
            reason: format!(
                "need 0 < min_fraction < lo < hi < 0.5, got min {} band ({lo}, {hi})",
                opts.min_fraction
            ),
        });
    }
    if opts.grid_points < 10 {
        return Err(FilterError::InvalidSetting {
            field: "residual grid_points",
            reason: format!("need at least 10, got {}", opts.grid_points),
        });
    }
    Ok(())
}

/// The trial filters of a residual analysis of `signal`.
struct Trial<'a> {
    signal: &'a [f64],
    rate_hz: f64,
    opts: &'a ResidualOptions,
    /// The filtered signal (reused).
    buf: Vec<f64>,
}

impl Trial<'_> {
    /// R(fc) = √(mean (x − x̂_fc)²) with the trial filter of cutoff `fc` (Hz).
    fn residual(&mut self, fc: f64) -> Result<f64> {
        let (opts, rate_hz, signal) = (self.opts, self.rate_hz, self.signal);
        let design = if opts.winter_correction {
            winter_corrected_cutoff(fc, rate_hz, opts.order, 2)?
        } else {
            fc
        };
        let f = butter_lowpass(opts.order, design, rate_hz)?;
        filtfilt_into(&f, signal, opts.padtype, opts.padlen, &mut self.buf)?;
        let ss: f64 = signal
            .iter()
            .zip(self.buf.iter())
            .map(|(x, y)| (x - y) * (x - y))
            .sum();
        Ok((ss / signal.len() as f64).sqrt())
    }
}

/// The least-squares line R ≈ a + b·f over the noise band (cutoffs from `band_lo_hz` on):
/// (slope b, intercept a, the noise RMS estimate).
fn noise_line(cutoffs: &[f64], residuals: &[f64], band_lo_hz: f64) -> (f64, f64) {
    let band: Vec<(f64, f64)> = cutoffs
        .iter()
        .zip(residuals.iter())
        .filter(|(f, _)| **f >= band_lo_hz - 1e-12)
        .map(|(f, r)| (*f, *r))
        .collect();
    let k = band.len() as f64;
    let mf = band.iter().map(|p| p.0).sum::<f64>() / k;
    let mr = band.iter().map(|p| p.1).sum::<f64>() / k;
    let sff: f64 = band.iter().map(|p| (p.0 - mf) * (p.0 - mf)).sum();
    let sfr: f64 = band.iter().map(|p| (p.0 - mf) * (p.1 - mr)).sum();
    let slope = if sff > 0.0 { sfr / sff } else { 0.0 };
    (slope, mr - slope * mf)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic standard normal samples (xorshift + Box–Muller), independent of the code
    /// under test.
    fn noise(n: usize, sigma: f64, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let u1 = next().max(1e-300);
                let u2 = next();
                sigma * (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
            })
            .collect()
    }

    fn band_limited(n: usize, rate: f64, freqs: &[f64]) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 / rate;
                freqs
                    .iter()
                    .enumerate()
                    .map(|(k, f)| {
                        (2.0 * std::f64::consts::PI * f * t + k as f64).sin() / (1.0 + k as f64)
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn picks_a_cutoff_just_above_the_signal_bandwidth() {
        let rate = 100.0;
        let n = 2000;
        for (freqs, lo, hi) in [
            (vec![0.5, 1.2, 2.0, 3.0], 3.0, 9.0),
            (vec![1.0, 3.0, 5.0, 7.0], 7.0, 14.0),
        ] {
            let clean = band_limited(n, rate, &freqs);
            let e = noise(n, 0.01, 0x9e3779b97f4a7c15);
            let x: Vec<f64> = clean.iter().zip(e.iter()).map(|(a, b)| a + b).collect();
            let r = residual_analysis(&x, rate, &ResidualOptions::default()).expect("ok");
            assert!(
                r.cutoff_hz > lo && r.cutoff_hz < hi,
                "bandwidth {:?}: chose {} Hz",
                freqs,
                r.cutoff_hz
            );
            // The intercept estimates the noise RMS (0.01) within 20 %.
            assert!((r.noise_rms - 0.01).abs() < 0.002, "noise {}", r.noise_rms);
            assert!(!r.clamped);
        }
    }

    #[test]
    fn wider_bandwidth_gives_higher_cutoff() {
        let rate = 200.0;
        let n = 3000;
        let e = noise(n, 0.02, 12345);
        let pick = |freqs: &[f64]| {
            let x: Vec<f64> = band_limited(n, rate, freqs)
                .iter()
                .zip(e.iter())
                .map(|(a, b)| a + b)
                .collect();
            residual_analysis(&x, rate, &ResidualOptions::default())
                .expect("ok")
                .cutoff_hz
        };
        let narrow = pick(&[1.0, 2.0]);
        let wide = pick(&[1.0, 2.0, 6.0, 10.0]);
        assert!(wide > narrow + 3.0, "narrow {narrow} wide {wide}");
    }

    #[test]
    fn rejects_bad_band() {
        let x = vec![0.0; 500];
        let o = ResidualOptions {
            noise_band: (0.3, 0.2),
            ..Default::default()
        };
        assert!(residual_analysis(&x, 100.0, &o).is_err());
    }
}
