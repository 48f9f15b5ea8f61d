//! Zero-phase forward–backward filtering with SciPy's `filtfilt` semantics (`method="pad"`).
//!
//! 1. The signal `x` (length `n`) is extended by `edge` samples at each end, where
//!    `edge = padlen` (default `3 · max(len(a), len(b))`, 0 for [`PadType::None`]):
//!    * `odd`:      `2 x[0] − x[edge..1]`, x, `2 x[n−1] − x[n−2..n−1−edge]` (point reflection),
//!    * `even`:     `x[edge..1]`, x, `x[n−2..n−1−edge]` (mirror, end sample not repeated),
//!    * `constant`: `x[0]` repeated, x, `x[n−1]` repeated.
//!
//!    SciPy requires `n > edge`; so does this crate ([`FilterError::SignalTooShort`]).
//! 2. The extended signal is filtered forwards from the initial state `zi · ext[0]`, where `zi`
//!    is the steady-state of a unit step (SciPy's `lfilter_zi` / `sosfilt_zi`), then backwards
//!    from `zi · y[last]`.
//! 3. The `edge` padded samples are removed at each end.
//!
//! Filtering runs on the second-order sections in transposed direct form II; the steady state
//! of the cascade is the same physical state as SciPy's `lfilter_zi` for `(b, a)`, so results
//! agree with `scipy.signal.filtfilt(b, a, x)` to rounding.

use serde::{Deserialize, Serialize};

use crate::butter::{Butterworth, Sos};
use crate::error::{FilterError, Result};

/// How `filtfilt` extends the signal at its ends (SciPy's `padtype`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PadType {
    /// Point reflection about the end sample (SciPy's default).
    #[default]
    Odd,
    /// Mirror reflection about the end sample.
    Even,
    /// Repeat the end sample.
    Constant,
    /// No padding (`padtype=None` in SciPy); `padlen` is ignored.
    None,
}

impl PadType {
    /// The name used by SciPy and the CLI (`odd`, `even`, `constant`, `none`).
    pub fn as_str(self) -> &'static str {
        match self {
            PadType::Odd => "odd",
            PadType::Even => "even",
            PadType::Constant => "constant",
            PadType::None => "none",
        }
    }
}

impl std::fmt::Display for PadType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for PadType {
    type Err = FilterError;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "odd" => Ok(PadType::Odd),
            "even" => Ok(PadType::Even),
            "constant" => Ok(PadType::Constant),
            "none" => Ok(PadType::None),
            other => Err(FilterError::InvalidSetting {
                field: "padtype",
                reason: format!("expected odd, even, constant or none, got `{other}`"),
            }),
        }
    }
}

/// The padding length `filtfilt` will use: 0 for [`PadType::None`], else `padlen` or SciPy's
/// default `3 · max(len(a), len(b))`.
pub fn effective_padlen(filter: &Butterworth, padtype: PadType, padlen: Option<usize>) -> usize {
    match padtype {
        PadType::None => 0,
        _ => padlen.unwrap_or_else(|| filter.default_padlen()),
    }
}

/// Minimum number of frames `filtfilt` accepts with these settings (`padlen + 1`).
pub fn min_frames(filter: &Butterworth, padtype: PadType, padlen: Option<usize>) -> usize {
    effective_padlen(filter, padtype, padlen) + 1
}

/// Zero-phase filtering of `x`, identical to `scipy.signal.filtfilt(b, a, x, padtype=…,
/// padlen=…)` for the filter's `(b, a)`.
///
/// Errors if `x` has a non-finite sample or is not longer than the padding.
pub fn filtfilt(
    filter: &Butterworth,
    x: &[f64],
    padtype: PadType,
    padlen: Option<usize>,
) -> Result<Vec<f64>> {
    let mut out = Vec::new();
    filtfilt_into(filter, x, padtype, padlen, &mut out)?;
    Ok(out)
}

/// Like [`filtfilt`] but writes into `out` (cleared first), reusing its allocation.
///
/// `out` temporarily holds the padded signal, so its capacity grows to `len + 2·padlen`.
pub fn filtfilt_into(
    filter: &Butterworth,
    x: &[f64],
    padtype: PadType,
    padlen: Option<usize>,
    out: &mut Vec<f64>,
) -> Result<()> {
    out.clear();
    let edge = effective_padlen(filter, padtype, padlen);
    let n = x.len();
    if n <= edge {
        return Err(FilterError::SignalTooShort {
            len: n,
            padlen: edge,
            needed: edge + 1,
        });
    }
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Err(FilterError::NonFinite {
            index,
            value: x[index],
        });
    }
    extend(x, edge, padtype, out);
    let sections = filter.sos();
    let zi = sosfilt_zi(sections);
    let x0 = out[0];
    sosfilt_forward(sections, &zi, x0, out);
    let y0 = out[out.len() - 1];
    sosfilt_backward(sections, &zi, y0, out);
    if edge > 0 {
        out.truncate(edge + n);
        out.drain(..edge);
    }
    Ok(())
}

/// Number of channels [`filtfilt_lanes_into`] runs side by side.
pub const LANES: usize = 4;

/// [`filtfilt_into`] for [`LANES`] channels of equal length at once.
///
/// The recursions of independent channels are interleaved sample by sample, so the processor
/// overlaps their latency chains; results are identical to calling [`filtfilt_into`] on each
/// channel. Errors (first channel first) as [`filtfilt_into`], or if the lengths differ.
pub fn filtfilt_lanes_into(
    filter: &Butterworth,
    xs: [&[f64]; LANES],
    padtype: PadType,
    padlen: Option<usize>,
    outs: &mut [Vec<f64>; LANES],
) -> Result<()> {
    let n = xs[0].len();
    let edge = effective_padlen(filter, padtype, padlen);
    for x in &xs {
        if x.len() != n {
            return Err(FilterError::InvalidSetting {
                field: "channels",
                reason: format!("lanes must have equal lengths, got {} and {}", n, x.len()),
            });
        }
        if x.len() <= edge {
            return Err(FilterError::SignalTooShort {
                len: x.len(),
                padlen: edge,
                needed: edge + 1,
            });
        }
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(FilterError::NonFinite {
                index,
                value: x[index],
            });
        }
    }
    for (x, out) in xs.iter().zip(outs.iter_mut()) {
        out.clear();
        extend(x, edge, padtype, out);
    }
    let sections = filter.sos();
    let zi = sosfilt_zi(sections);
    let x0: [f64; LANES] = std::array::from_fn(|l| outs[l][0]);
    run_lanes(sections, &zi, x0, outs, false);
    let m = outs[0].len();
    let y0: [f64; LANES] = std::array::from_fn(|l| outs[l][m - 1]);
    run_lanes(sections, &zi, y0, outs, true);
    if edge > 0 {
        for out in outs.iter_mut() {
            out.truncate(edge + n);
            out.drain(..edge);
        }
    }
    Ok(())
}

fn run_lanes(
    sections: &[Sos],
    zi: &[[f64; 2]],
    scale: [f64; LANES],
    bufs: &mut [Vec<f64>; LANES],
    reverse: bool,
) {
    match sections.len() {
        1 => lanes_kernel::<1>(sections, zi, scale, bufs, reverse),
        2 => lanes_kernel::<2>(sections, zi, scale, bufs, reverse),
        3 => lanes_kernel::<3>(sections, zi, scale, bufs, reverse),
        4 => lanes_kernel::<4>(sections, zi, scale, bufs, reverse),
        _ => {
            for (buf, &s) in bufs.iter_mut().zip(scale.iter()) {
                if reverse {
                    generic(sections, zi, s, buf.iter_mut().rev());
                } else {
                    generic(sections, zi, s, buf.iter_mut());
                }
            }
        }
    }
}

fn lanes_kernel<const S: usize>(
    sections: &[Sos],
    zi: &[[f64; 2]],
    scale: [f64; LANES],
    bufs: &mut [Vec<f64>; LANES],
    reverse: bool,
) {
    let mut c = [[0.0f64; 5]; S];
    let mut z0 = [[0.0f64; LANES]; S];
    let mut z1 = [[0.0f64; LANES]; S];
    for k in 0..S {
        let s = &sections[k];
        c[k] = [s.b[0], s.b[1], s.b[2], s.a[1], s.a[2]];
        for l in 0..LANES {
            z0[k][l] = zi[k][0] * scale[l];
            z1[k][l] = zi[k][1] * scale[l];
        }
    }
    let [b0, b1, b2, b3] = bufs;
    let n = b0.len();
    let (b1, b2, b3) = (&mut b1[..n], &mut b2[..n], &mut b3[..n]);
    let b0 = &mut b0[..n];
    for t in 0..n {
        let i = if reverse { n - 1 - t } else { t };
        let mut x = [b0[i], b1[i], b2[i], b3[i]];
        for k in 0..S {
            let [cb0, cb1, cb2, ca1, ca2] = c[k];
            for l in 0..LANES {
                let y = cb0 * x[l] + z0[k][l];
                z0[k][l] = cb1 * x[l] - ca1 * y + z1[k][l];
                z1[k][l] = cb2 * x[l] - ca2 * y;
                x[l] = y;
            }
        }
        b0[i] = x[0];
        b1[i] = x[1];
        b2[i] = x[2];
        b3[i] = x[3];
    }
}

/// Write the padded signal into `out` (SciPy's `odd_ext`, `even_ext`, `const_ext`).
fn extend(x: &[f64], edge: usize, padtype: PadType, out: &mut Vec<f64>) {
    let n = x.len();
    out.reserve(n + 2 * edge);
    if edge == 0 || padtype == PadType::None {
        out.extend_from_slice(x);
        return;
    }
    let (first, last) = (x[0], x[n - 1]);
    match padtype {
        PadType::Odd => {
            out.extend((1..=edge).rev().map(|i| 2.0 * first - x[i]));
            out.extend_from_slice(x);
            out.extend((1..=edge).map(|i| 2.0 * last - x[n - 1 - i]));
        }
        PadType::Even => {
            out.extend((1..=edge).rev().map(|i| x[i]));
            out.extend_from_slice(x);
            out.extend((1..=edge).map(|i| x[n - 1 - i]));
        }
        PadType::Constant => {
            out.extend(std::iter::repeat_n(first, edge));
            out.extend_from_slice(x);
            out.extend(std::iter::repeat_n(last, edge));
        }
        PadType::None => unreachable!("handled above"),
    }
}

/// Steady-state initial conditions of a cascade for a unit step (SciPy's `sosfilt_zi`):
/// section `s` gets `lfilter_zi(b_s, a_s)` scaled by the DC gain of the sections before it.
///
/// For a section in transposed direct form II with DC gain `G = Σb/Σa` the steady state is
/// `z0 = G − b0`, `z1 = b2 − a2·G`.
pub fn sosfilt_zi(sections: &[Sos]) -> Vec<[f64; 2]> {
    let mut scale = 1.0;
    sections
        .iter()
        .map(|s| {
            let g = s.dc_gain();
            let zi = [scale * (g - s.b[0]), scale * (s.b[2] - s.a[2] * g)];
            scale *= g;
            zi
        })
        .collect()
}

/// SciPy's `lfilter_zi(b, a)`: the state of `lfilter` (transposed direct form II) in steady
/// state for a unit step, the solution of `(I − Aᵀ) zi = b[1:] − a[1:]·b[0]` with `A` the
/// companion matrix of `a`.
///
/// `a` is normalised by `a[0]`; `a` and `b` are zero-padded to the same length. Errors if
/// `a[0]` is zero or the system is singular (a pole at z = 1).
pub fn lfilter_zi(b: &[f64], a: &[f64]) -> Result<Vec<f64>> {
    let bad = |reason: &str| FilterError::InvalidSetting {
        field: "a",
        reason: reason.into(),
    };
    let a0 = *a.first().ok_or_else(|| bad("empty denominator"))?;
    if a0 == 0.0 || !a0.is_finite() {
        return Err(bad("a[0] must be non-zero"));
    }
    let n = a.len().max(b.len());
    if n <= 1 {
        return Ok(Vec::new());
    }
    let mut aa = vec![0.0; n];
    let mut bb = vec![0.0; n];
    for (i, &v) in a.iter().enumerate() {
        aa[i] = v / a0;
    }
    for (i, &v) in b.iter().enumerate() {
        bb[i] = v / a0;
    }
    // In steady state with unit input and output G = Σb/Σa, the recurrence
    // z[i] = b[i+1] − a[i+1]·G + z[i+1] (z[n−1] = 0) gives z directly; this is the unique
    // solution of SciPy's linear system whenever Σa ≠ 0.
    let sa: f64 = aa.iter().sum();
    if sa == 0.0 {
        return Err(bad("the filter has a pole at z = 1 (sum of a is zero)"));
    }
    let g = bb.iter().sum::<f64>() / sa;
    let m = n - 1;
    let mut zi = vec![0.0; m];
    let mut acc = 0.0;
    for i in (0..m).rev() {
        acc += bb[i + 1] - aa[i + 1] * g;
        zi[i] = acc;
    }
    Ok(zi)
}

/// Forward pass of the cascade in place, starting from `zi · x0`.
fn sosfilt_forward(sections: &[Sos], zi: &[[f64; 2]], x0: f64, buf: &mut [f64]) {
    run_cascade(sections, zi, x0, buf.iter_mut());
}

/// Backward pass (last sample first) in place, starting from `zi · y0`.
fn sosfilt_backward(sections: &[Sos], zi: &[[f64; 2]], y0: f64, buf: &mut [f64]) {
    run_cascade(sections, zi, y0, buf.iter_mut().rev());
}

/// Run the cascade over the samples yielded by `it`, dispatching to a kernel specialised for
/// the number of sections (orders 1–8 need 1–4 sections), so the coefficients and states stay
/// in registers.
fn run_cascade<'a, I>(sections: &[Sos], zi: &[[f64; 2]], scale: f64, it: I)
where
    I: Iterator<Item = &'a mut f64>,
{
    match sections.len() {
        1 => kernel::<1, I>(sections, zi, scale, it),
        2 => kernel::<2, I>(sections, zi, scale, it),
        3 => kernel::<3, I>(sections, zi, scale, it),
        4 => kernel::<4, I>(sections, zi, scale, it),
        _ => generic(sections, zi, scale, it),
    }
}

#[inline(always)]
fn kernel<'a, const S: usize, I>(sections: &[Sos], zi: &[[f64; 2]], scale: f64, it: I)
where
    I: Iterator<Item = &'a mut f64>,
{
    let mut c = [[0.0f64; 5]; S];
    let mut z = [[0.0f64; 2]; S];
    for k in 0..S {
        let s = &sections[k];
        c[k] = [s.b[0], s.b[1], s.b[2], s.a[1], s.a[2]];
        z[k] = [zi[k][0] * scale, zi[k][1] * scale];
    }
    for v in it {
        let mut x = *v;
        for k in 0..S {
            let [b0, b1, b2, a1, a2] = c[k];
            let y = b0 * x + z[k][0];
            z[k][0] = b1 * x - a1 * y + z[k][1];
            z[k][1] = b2 * x - a2 * y;
            x = y;
        }
        *v = x;
    }
}

fn generic<'a, I>(sections: &[Sos], zi: &[[f64; 2]], scale: f64, it: I)
where
    I: Iterator<Item = &'a mut f64>,
{
    let mut z: Vec<[f64; 2]> = zi.iter().map(|r| [r[0] * scale, r[1] * scale]).collect();
    for v in it {
        let mut x = *v;
        for (s, zk) in sections.iter().zip(z.iter_mut()) {
            let y = s.b[0] * x + zk[0];
            zk[0] = s.b[1] * x - s.a[1] * y + zk[1];
            zk[1] = s.b[2] * x - s.a[2] * y;
            x = y;
        }
        *v = x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::butter::butter_lowpass;

    #[test]
    fn extension_matches_scipy_definitions() {
        let x = [1.0, 2.0, 4.0, 8.0, 16.0];
        let mut out = Vec::new();
        extend(&x, 2, PadType::Odd, &mut out);
        // scipy odd_ext([1,2,4,8,16], 2) = [-2, 0, 1, 2, 4, 8, 16, 24, 28]
        assert_eq!(out, vec![-2.0, 0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 24.0, 28.0]);
        out.clear();
        extend(&x, 2, PadType::Even, &mut out);
        assert_eq!(out, vec![4.0, 2.0, 1.0, 2.0, 4.0, 8.0, 16.0, 8.0, 4.0]);
        out.clear();
        extend(&x, 2, PadType::Constant, &mut out);
        assert_eq!(out, vec![1.0, 1.0, 1.0, 2.0, 4.0, 8.0, 16.0, 16.0, 16.0]);
    }

    #[test]
    fn too_short_signal_says_how_many_frames() {
        let f = butter_lowpass(2, 6.0, 100.0).expect("valid");
        let x = [0.0; 9];
        let e = filtfilt(&f, &x, PadType::Odd, None).expect_err("too short");
        assert_eq!(
            e,
            FilterError::SignalTooShort {
                len: 9,
                padlen: 9,
                needed: 10
            }
        );
        assert!(e.to_string().contains("at least 10 frames"));
        // Without padding, any non-empty signal works; empty does not.
        assert!(filtfilt(&f, &x, PadType::None, None).is_ok());
        assert!(filtfilt(&f, &[], PadType::None, None).is_err());
    }

    #[test]
    fn lanes_equal_single_channel_results() {
        for order in 1..=8 {
            let f = butter_lowpass(order, 7.0, 100.0).expect("valid");
            let xs: Vec<Vec<f64>> = (0..LANES)
                .map(|c| {
                    (0..300)
                        .map(|i| ((i * (c + 2)) as f64 * 0.01).sin())
                        .collect()
                })
                .collect();
            let mut outs: [Vec<f64>; LANES] = Default::default();
            let refs: [&[f64]; LANES] = std::array::from_fn(|l| xs[l].as_slice());
            for pt in [
                PadType::Odd,
                PadType::Even,
                PadType::Constant,
                PadType::None,
            ] {
                filtfilt_lanes_into(&f, refs, pt, None, &mut outs).expect("ok");
                for l in 0..LANES {
                    assert_eq!(outs[l], filtfilt(&f, &xs[l], pt, None).expect("ok"));
                }
            }
        }
    }

    #[test]
    fn non_finite_input_is_an_error() {
        let f = butter_lowpass(2, 6.0, 100.0).expect("valid");
        let mut x = vec![1.0; 50];
        x[17] = f64::NAN;
        assert!(matches!(
            filtfilt(&f, &x, PadType::Odd, None),
            Err(FilterError::NonFinite { index: 17, .. })
        ));
    }

    /// Definition of the steady state: starting lfilter from zi·c on a constant c gives
    /// the constant DC-gain response from the first sample on.
    #[test]
    fn lfilter_zi_is_the_step_steady_state() {
        let b = [0.2, 0.3, -0.1, 0.05];
        let a = [2.0, -0.5, 0.3];
        let zi = lfilter_zi(&b, &a).expect("valid");
        let n = 4;
        let mut aa = [0.0; 4];
        let mut bb = [0.0; 4];
        for i in 0..3 {
            aa[i] = a[i] / a[0];
        }
        for i in 0..4 {
            bb[i] = b[i] / a[0];
        }
        let g = bb.iter().sum::<f64>() / aa.iter().sum::<f64>();
        let c = 3.0;
        let mut z: Vec<f64> = zi.iter().map(|v| v * c).collect();
        for _ in 0..20 {
            // transposed direct form II, as scipy.signal.lfilter
            let y = bb[0] * c + z[0];
            for i in 0..n - 2 {
                z[i] = bb[i + 1] * c - aa[i + 1] * y + z[i + 1];
            }
            z[n - 2] = bb[n - 1] * c - aa[n - 1] * y;
            assert!((y - g * c).abs() < 1e-12);
        }
        // First-order closed form: y = x + 0.5 y⁻ settles at G = 2 with state z = G − b0 = 1.
        let zi2 = lfilter_zi(&[1.0], &[1.0, -0.5]).expect("valid");
        assert!((zi2[0] - 1.0).abs() < 1e-15);
    }
}
