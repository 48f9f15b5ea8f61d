//! Butterworth low-pass design by the bilinear transform, as `scipy.signal.butter`.
//!
//! The design follows SciPy step by step: analog prototype poles
//! `p_k = −exp(iπ(2k − N + 1)/(2N))`, pre-warping `Ω = 2·tan(π f_c / f_s)` (in units where
//! the bilinear transform is `s = 2 (1 − z⁻¹)/(1 + z⁻¹)`), bilinear mapping
//! `z_k = (1 + w p_k)/(1 − w p_k)` with `w = tan(π f_c / f_s)`, all `N` zeros at `z = −1`,
//! and the gain that makes the DC gain exactly 1. The filter is *executed* as a cascade of
//! second-order sections (one per conjugate pole pair, plus a first-order section for odd
//! orders), each normalised to unity DC gain, so high orders and very low cutoffs stay
//! well conditioned. [`Butterworth::ba`] multiplies the sections out to give the same
//! transfer-function coefficients as SciPy's `butter(N, fc, fs=fs)`.

use serde::{Deserialize, Serialize};

use crate::error::{FilterError, Result};

/// Highest supported design order.
pub const MAX_ORDER: usize = 8;

/// One second-order section `H(z) = (b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)`.
///
/// A first-order section has `b2 = a2 = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sos {
    /// Numerator coefficients `[b0, b1, b2]`.
    pub b: [f64; 3],
    /// Denominator coefficients `[1, a1, a2]` (the leading 1 is stored for clarity).
    pub a: [f64; 3],
}

impl Sos {
    /// DC gain `Σb / Σa` of the section.
    pub fn dc_gain(&self) -> f64 {
        (self.b[0] + self.b[1] + self.b[2]) / (self.a[0] + self.a[1] + self.a[2])
    }

    /// SciPy's `sos` row layout `[b0, b1, b2, a0, a1, a2]`.
    pub fn row(&self) -> [f64; 6] {
        [
            self.b[0], self.b[1], self.b[2], self.a[0], self.a[1], self.a[2],
        ]
    }
}

/// A designed digital Butterworth low-pass filter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Butterworth {
    order: usize,
    cutoff_hz: f64,
    rate_hz: f64,
    sections: Vec<Sos>,
    b: Vec<f64>,
    a: Vec<f64>,
}

impl Butterworth {
    /// The design order `N` (the double pass of `filtfilt` doubles it).
    pub fn order(&self) -> usize {
        self.order
    }

    /// The design cutoff (−3 dB point of a single pass), in Hz.
    pub fn cutoff_hz(&self) -> f64 {
        self.cutoff_hz
    }

    /// The sampling rate, in Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The transfer-function coefficients `(b, a)` with `a[0] = 1`, as `scipy.signal.butter`.
    ///
    /// Each has `order + 1` entries. For high orders at low cutoffs these polynomials are
    /// badly conditioned (which is why filtering runs on [`Butterworth::sos`]).
    pub fn ba(&self) -> (&[f64], &[f64]) {
        (&self.b, &self.a)
    }

    /// The second-order sections that are executed, first section first.
    ///
    /// Each section has unity DC gain; the product of the sections equals `b(z)/a(z)`.
    pub fn sos(&self) -> &[Sos] {
        &self.sections
    }

    /// Number of taps `max(len(a), len(b)) = order + 1`, which sets SciPy's default padlen.
    pub fn ntaps(&self) -> usize {
        self.order + 1
    }

    /// SciPy's default `filtfilt` padding length, `3 · max(len(a), len(b))`.
    pub fn default_padlen(&self) -> usize {
        3 * self.ntaps()
    }

    /// Magnitude `|H(e^{iω})|` of a single pass at frequency `f_hz`.
    pub fn magnitude(&self, f_hz: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * f_hz / self.rate_hz;
        // z^{-1} = e^{-iw}
        let zi = C::new(w.cos(), -w.sin());
        let mut h = C::new(1.0, 0.0);
        for s in &self.sections {
            let num = C::new(s.b[0], 0.0) + zi * s.b[1] + zi * zi * s.b[2];
            let den = C::new(s.a[0], 0.0) + zi * s.a[1] + zi * zi * s.a[2];
            h = h * num / den;
        }
        h.abs()
    }
}

/// Design a Butterworth low-pass filter of `order` (1–8) with cutoff `cutoff_hz` at sampling
/// rate `rate_hz`: the same filter as `scipy.signal.butter(order, cutoff_hz, fs=rate_hz)`.
///
/// The cutoff is the −3 dB point of one pass. Errors if the order is outside 1–8, the rate is
/// not positive, or the cutoff is not strictly between 0 and `rate_hz / 2`.
pub fn butter_lowpass(order: usize, cutoff_hz: f64, rate_hz: f64) -> Result<Butterworth> {
    if order == 0 || order > MAX_ORDER {
        return Err(FilterError::InvalidOrder(order));
    }
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(FilterError::InvalidRate(rate_hz));
    }
    let nyquist_hz = rate_hz / 2.0;
    if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < nyquist_hz) {
        return Err(FilterError::InvalidCutoff {
            cutoff_hz,
            rate_hz,
            nyquist_hz,
        });
    }

    let n = order;
    // Pre-warped analog cutoff (divided by 2·fs): w = tan(π fc / fs).
    let w = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();

    // Analog prototype poles, as scipy.signal.buttap: −exp(iπ m / (2N)), m = −N+1, −N+3, …, N−1.
    let poles: Vec<C> = (0..n)
        .map(|k| {
            let m = -(n as f64) + 1.0 + 2.0 * k as f64;
            let theta = std::f64::consts::PI * m / (2.0 * n as f64);
            C::new(-theta.cos(), -theta.sin())
        })
        .collect();

    // Bilinear transform of the scaled poles and the overall gain k = wᴺ / Π(1 − w p).
    let mut gain_den = C::new(1.0, 0.0);
    let mut zpoles = Vec::with_capacity(n);
    for &p in &poles {
        let wp = p * w;
        let one = C::new(1.0, 0.0);
        zpoles.push((one + wp) / (one - wp));
        gain_den = gain_den * (one - wp);
    }
    let k = w.powi(n as i32) / gain_den.re;

    // Sections: conjugate pairs (upper half-plane representatives), plus the real pole if N odd.
    // Poles farthest from the unit circle first (as scipy.signal.zpk2sos orders them).
    let mut pairs: Vec<C> = zpoles.iter().copied().filter(|p| p.im > 1e-300).collect();
    pairs.sort_by(|x, y| {
        let dx = 1.0 - x.abs();
        let dy = 1.0 - y.abs();
        dy.partial_cmp(&dx).unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut sections = Vec::with_capacity(n.div_ceil(2));
    if n % 2 == 1 {
        // The real pole: the middle prototype pole is exactly −1, mapped to (1 − w)/(1 + w).
        let pr = (1.0 - w) / (1.0 + w);
        let a1 = -pr;
        let g = (1.0 + a1) / 2.0;
        sections.push(Sos {
            b: [g, g, 0.0],
            a: [1.0, a1, 0.0],
        });
    }
    for p in pairs {
        let a1 = -2.0 * p.re;
        let a2 = p.re * p.re + p.im * p.im;
        let g = (1.0 + a1 + a2) / 4.0;
        sections.push(Sos {
            b: [g, 2.0 * g, g],
            a: [1.0, a1, a2],
        });
    }

    // Transfer function: b = k · (1 + z⁻¹)ᴺ (binomial coefficients), a = Π sections' a.
    let mut b = vec![0.0; n + 1];
    let mut binom = 1.0_f64;
    for (i, bi) in b.iter_mut().enumerate() {
        *bi = k * binom;
        binom = binom * (n - i) as f64 / (i + 1) as f64;
    }
    let mut a = vec![1.0];
    for s in &sections {
        let len = if s.a[2] == 0.0 { 2 } else { 3 };
        a = poly_mul(&a, &s.a[..len]);
    }

    Ok(Butterworth {
        order,
        cutoff_hz,
        rate_hz,
        sections,
        b,
        a,
    })
}

/// Winter's correction of the cutoff for a double (zero-lag) pass.
///
/// Running an order-`N` Butterworth forwards and backwards squares its magnitude response,
/// so the −3 dB point of the double pass lies *below* the design cutoff. Winter's correction
/// designs the filter at a higher cutoff so that the double pass has its −3 dB point at the
/// requested `cutoff_hz`:
///
/// ```text
/// C = (2^(1/passes) − 1)^(1/(2N))            (C = 0.802 for N = 2, two passes)
/// f_design = (f_s / π) · atan( tan(π f_c / f_s) / C )
/// ```
///
/// The `tan`/`atan` pair applies the correction on the pre-warped axis of the bilinear
/// transform, so the corrected double pass is −3 dB at `cutoff_hz` exactly (not just
/// approximately for `f_c ≪ f_s`).
pub fn winter_corrected_cutoff(
    cutoff_hz: f64,
    rate_hz: f64,
    order: usize,
    passes: u32,
) -> Result<f64> {
    if order == 0 || order > MAX_ORDER {
        return Err(FilterError::InvalidOrder(order));
    }
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(FilterError::InvalidRate(rate_hz));
    }
    if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < rate_hz / 2.0) {
        return Err(FilterError::InvalidCutoff {
            cutoff_hz,
            rate_hz,
            nyquist_hz: rate_hz / 2.0,
        });
    }
    if passes == 0 {
        return Err(FilterError::InvalidSetting {
            field: "passes",
            reason: "must be at least 1".into(),
        });
    }
    let c = winter_factor(order, passes);
    let pi = std::f64::consts::PI;
    Ok(rate_hz / pi * ((pi * cutoff_hz / rate_hz).tan() / c).atan())
}

/// Winter's factor `C = (2^(1/passes) − 1)^(1/(2N))`.
pub fn winter_factor(order: usize, passes: u32) -> f64 {
    (2f64.powf(1.0 / passes as f64) - 1.0).powf(1.0 / (2.0 * order as f64))
}

/// Frequency of the −3 dB point of the *double* pass of an uncorrected order-`N` design at
/// `cutoff_hz` (lower than `cutoff_hz`): `f = (f_s/π) · atan(C · tan(π f_c / f_s))`.
pub fn double_pass_minus3db_hz(cutoff_hz: f64, rate_hz: f64, order: usize) -> f64 {
    let pi = std::f64::consts::PI;
    let c = winter_factor(order, 2);
    rate_hz / pi * (c * (pi * cutoff_hz / rate_hz).tan()).atan()
}

fn poly_mul(p: &[f64], q: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; p.len() + q.len() - 1];
    for (i, &pi) in p.iter().enumerate() {
        for (j, &qj) in q.iter().enumerate() {
            r[i + j] += pi * qj;
        }
    }
    r
}

/// Minimal complex number for the design.
#[derive(Debug, Clone, Copy, PartialEq)]
struct C {
    re: f64,
    im: f64,
}

impl C {
    fn new(re: f64, im: f64) -> Self {
        C { re, im }
    }
    fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
}

impl std::ops::Add for C {
    type Output = C;
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
}

impl std::ops::Sub for C {
    type Output = C;
    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
}

impl std::ops::Mul for C {
    type Output = C;
    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}

impl std::ops::Mul<f64> for C {
    type Output = C;
    fn mul(self, s: f64) -> C {
        C::new(self.re * s, self.im * s)
    }
}

impl std::ops::Div for C {
    type Output = C;
    fn div(self, o: C) -> C {
        let d = o.re * o.re + o.im * o.im;
        C::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_arguments() {
        assert_eq!(
            butter_lowpass(0, 6.0, 100.0),
            Err(FilterError::InvalidOrder(0))
        );
        assert_eq!(
            butter_lowpass(9, 6.0, 100.0),
            Err(FilterError::InvalidOrder(9))
        );
        assert!(matches!(
            butter_lowpass(4, 50.0, 100.0),
            Err(FilterError::InvalidCutoff { .. })
        ));
        assert!(matches!(
            butter_lowpass(4, -1.0, 100.0),
            Err(FilterError::InvalidCutoff { .. })
        ));
        assert!(matches!(
            butter_lowpass(4, 6.0, 0.0),
            Err(FilterError::InvalidRate(_))
        ));
        assert!(matches!(
            butter_lowpass(4, f64::NAN, 100.0),
            Err(FilterError::InvalidCutoff { .. })
        ));
    }

    /// Closed form: the analog Butterworth response on the pre-warped axis,
    /// |H|² = 1 / (1 + (tan(πf/fs) / tan(πfc/fs))^(2N)).
    #[test]
    fn magnitude_is_the_prewarped_butterworth_response() {
        for order in 1..=MAX_ORDER {
            for &(fc, fs) in &[(6.0, 100.0), (0.5, 1000.0), (20.0, 60.0)] {
                let f = butter_lowpass(order, fc, fs).expect("valid design");
                for &frac in &[0.0, 0.1, 0.5, 0.9, 1.0, 1.3, 2.0] {
                    let freq: f64 = fc * frac;
                    if freq >= fs / 2.0 {
                        continue;
                    }
                    let pi = std::f64::consts::PI;
                    let r = (pi * freq / fs).tan() / (pi * fc / fs).tan();
                    let expected = 1.0 / (1.0 + r.powi(2 * order as i32)).sqrt();
                    let got = f.magnitude(freq);
                    assert!(
                        (got - expected).abs() < 1e-9,
                        "order {order} fc {fc} fs {fs} f {freq}: {got} vs {expected}"
                    );
                }
            }
        }
    }

    #[test]
    fn sections_have_unit_dc_gain_and_multiply_to_ba() {
        for order in 1..=MAX_ORDER {
            let f = butter_lowpass(order, 3.0, 200.0).expect("valid design");
            assert_eq!(f.sos().len(), order.div_ceil(2));
            for s in f.sos() {
                assert!((s.dc_gain() - 1.0).abs() < 1e-12);
            }
            let (b, a) = f.ba();
            assert_eq!(b.len(), order + 1);
            assert_eq!(a.len(), order + 1);
            assert_eq!(a[0], 1.0);
            let dc = b.iter().sum::<f64>() / a.iter().sum::<f64>();
            assert!((dc - 1.0).abs() < 1e-6, "order {order}: dc {dc}");
        }
    }

    #[test]
    fn winter_factor_for_second_order_is_0802() {
        assert!((winter_factor(2, 2) - 0.802).abs() < 5e-4);
    }

    #[test]
    fn winter_correction_puts_double_pass_minus_3db_at_the_request() {
        for order in 1..=MAX_ORDER {
            for &(fc, fs) in &[(6.0, 100.0), (10.0, 50.0), (1.0, 1000.0)] {
                let fd = winter_corrected_cutoff(fc, fs, order, 2).expect("valid");
                assert!(fd > fc && fd < fs / 2.0);
                let f = butter_lowpass(order, fd, fs).expect("valid design");
                // Double pass amplitude = |H|²; −3 dB means 1/√2.
                let m2 = f.magnitude(fc).powi(2);
                assert!(
                    (m2 - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9,
                    "order {order}: {m2}"
                );
                // And an uncorrected double pass is −3 dB lower down.
                let g = butter_lowpass(order, fc, fs).expect("valid design");
                let f3 = double_pass_minus3db_hz(fc, fs, order);
                assert!(f3 < fc);
                assert!((g.magnitude(f3).powi(2) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
            }
        }
    }
}
