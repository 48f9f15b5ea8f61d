//! Zero-lag Butterworth low-pass filtering of motion-capture signals, giving exactly what
//! SciPy (`butter` + `filtfilt`) and MATLAB give, plus gap handling, Winter's residual analysis
//! for choosing a cutoff, and numerical differentiation. The crate stands alone (it does not
//! depend on the model crates).
//!
//! # Design: bilinear transform ([`butter_lowpass`])
//!
//! The analog Butterworth prototype of order `N` has poles
//! `p_k = −exp(iπ(2k − N + 1)/(2N))`, `k = 0…N−1`, and no finite zeros. With the pre-warped
//! cutoff `w = tan(π f_c / f_s)` the bilinear transform `s = (1 − z⁻¹)/(1 + z⁻¹)` (scaled so that
//! the analog cutoff is `w`) maps each pole to
//!
//! ```text
//! z_k = (1 + w p_k) / (1 − w p_k),      all N zeros at z = −1,
//! H(z) = k · (1 + z⁻¹)ᴺ / Π (1 − z_k z⁻¹),      k = wᴺ / Re Π (1 − w p_k)   (H(1) = 1),
//! |H(e^{iωT})|² = 1 / (1 + (tan(ωT/2) / w)^{2N}).
//! ```
//!
//! [`Butterworth::ba`] returns `b = k·binom(N, j)` and `a = Π(1 − z_k z⁻¹)`, the same `b, a` as
//! `scipy.signal.butter(N, f_c, fs=f_s)`.
//!
//! # Execution: cascade of second-order sections
//!
//! For high orders and low cutoffs the polynomial `a(z)` is badly conditioned, so filtering
//! runs on [`Butterworth::sos`]: one section per conjugate pole pair (plus a first-order
//! section for odd `N`), each with unity DC gain,
//!
//! ```text
//! H(z) = Π_s g_s (1 + 2z⁻¹ + z⁻²) / (1 + a1_s z⁻¹ + a2_s z⁻²),   a1 = −2 Re z_k, a2 = |z_k|²,
//! g_s = (1 + a1 + a2)/4,
//! ```
//!
//! each in transposed direct form II: `y = b0 x + z0`, `z0 ← b1 x − a1 y + z1`,
//! `z1 ← b2 x − a2 y`.
//!
//! # filtfilt ([`filtfilt()`]) — SciPy semantics
//!
//! The signal is extended by `padlen` samples at each end (default `3 · max(len(a), len(b)) =
//! 3(N+1)`; SciPy requires `len > padlen`): `odd` `2x₀ − x_{padlen…1}` (default), `even`
//! `x_{padlen…1}`, `constant` `x₀`, or `none` (no extension). It is filtered forwards from
//! the state `zi · ext₀`, then backwards from `zi · y_last`, and the padding is cut off. `zi` is
//! SciPy's `lfilter_zi`: the steady state for a unit step, the solution of
//! `(I − Aᵀ) zi = b[1:] − a[1:] b₀` (`A` the companion matrix of `a`); for one section with
//! DC gain `G`, `zi = (G − b0, b2 − a2 G)`, and section `s` of the cascade gets it scaled by the
//! DC gain of the sections before it ([`sosfilt_zi`]). Matching SciPy is checked case by case
//! against its vectors (`shared/reference/filter/filtfilt_vectors.json`).
//!
//! # Effective order and the −3 dB point
//!
//! `order` is SciPy's *design* order `N`. Running the filter forwards and backwards cancels the
//! phase and squares the magnitude: the result behaves like an order-`2N` filter, and the
//! −3 dB point of the double pass is *below* the design cutoff, at
//! `f = (f_s/π) · atan(C · tan(π f_c/f_s))` with `C = (√2 − 1)^{1/(2N)}` (0.802 for `N = 2`,
//! 0.896 for `N = 4`): a 6 Hz, order-4 design at 100 Hz has its double-pass −3 dB point at
//! ≈ 5.4 Hz.
//!
//! # Winter's correction ([`winter_corrected_cutoff`], opt-in)
//!
//! To put the double pass's −3 dB point at the requested `f_c`, design at
//!
//! ```text
//! C = (2^{1/n_passes} − 1)^{1/(2N)},       f_design = (f_s/π) · atan( tan(π f_c/f_s) / C ).
//! ```
//!
//! Enable with [`FilterSettings::winter_correction`]; off by default so that results equal
//! SciPy's and MATLAB's plain `filtfilt`.
//!
//! # Residual analysis ([`residual_analysis`])
//!
//! Winter's method: the residual `R(f) = √(mean (x − x̂_f)²)` is computed over a grid of
//! cutoffs, a line is fitted to it over a noise band (default 10–25 % of `f_s`), and the
//! cutoff is where `R` comes down to the line's intercept (the noise RMS estimate).
//!
//! # Gaps ([`filter_channel_with_gaps`])
//!
//! NaN runs of at most `max_gap_frames` (default 10) interior frames are filled with a cubic
//! spline (not-a-knot or natural) before filtering and reported; longer gaps split the channel
//! into segments filtered separately and stay NaN; edge gaps are not extrapolated.
//!
//! # Differentiation ([`derivative`])
//!
//! Central differences `(x₊₁ − x₋₁)/2h`, `(x₊₁ − 2x₀ + x₋₁)/h²` with second-order one-sided
//! end stencils `(−3x₀ + 4x₁ − x₂)/2h`, `(2x₀ − 5x₁ + 4x₂ − x₃)/h²`; five-point stencils
//! `(−x₊₂ + 8x₊₁ − 8x₋₁ + x₋₂)/12h`, `(−x₊₂ + 16x₊₁ − 30x₀ + 16x₋₁ − x₋₂)/12h²` with
//! fourth-order one-sided ends; and Savitzky–Golay derivatives. See [`diff`].
//!
//! # Smoothing splines ([`smooth_spline`], [`smooth_splines`])
//!
//! The spline of degree 2m − 1 minimising Σ (y − f)² + (r/q) ∫ (f⁽ᵐ⁾)² as a Kalman /
//! Rauch–Tung–Striebel smoother of an m-fold integrated white noise, λ = q/r chosen per
//! signal by maximum likelihood (see [`smooth`]). [`smooth_splines`] gives the same results
//! for many signals, bit for bit, faster: the searches of 8 signals run in lockstep, one SIMD
//! lane each, and the data-independent half of a pass — the covariance recursion, gains
//! `g_k = P_k e₀ / S_k`, `S_k = e₀ᵀ P_k e₀ + 1` and Σ ln S_k, which depend on λ and the number
//! of samples only — is computed once per λ and shared (see [`smooth_lanes`]).
//! [`smooth_table_columns`] smooths the columns of frame-major tables the same way and
//! writes the results straight into tables of the same shape.
//!
//! # Example
//!
//! ```
//! use filter::{butter_lowpass, filtfilt, PadType};
//! let f = butter_lowpass(4, 6.0, 100.0)?;
//! let x: Vec<f64> = (0..200).map(|i| (i as f64 * 0.05).sin()).collect();
//! let y = filtfilt(&f, &x, PadType::Odd, None)?;
//! assert_eq!(y.len(), x.len());
//! # Ok::<(), filter::FilterError>(())
//! ```

pub mod butter;
pub mod diff;
pub mod error;
pub mod filtfilt;
pub mod gaps;
pub mod residual;
pub mod settings;
pub mod smooth;
pub mod smooth_lanes;

pub use butter::{butter_lowpass, winter_corrected_cutoff, Butterworth, Sos};
pub use diff::{derivative, Method};
pub use error::{FilterError, Result};
pub use filtfilt::{
    filtfilt, filtfilt_into, filtfilt_lanes_into, lfilter_zi, sosfilt_zi, PadType, LANES,
};
pub use gaps::{filter_channel_with_gaps, GapFiltered, GapPolicy, GapReport, SplineKind};
pub use residual::{residual_analysis, ResidualAnalysis, ResidualOptions};
pub use settings::{filter_channels_parallel, ChannelOutput, Cutoff, FilterSettings};
pub use smooth::{shared_log_lambda, smooth_spline, Smoothed, SplineSettings};
pub use smooth_lanes::{
    smooth_splines, smooth_table_columns, spline_fits, ChannelFit, SmoothedTable,
};
