//! The smoothing's input and output in signal units: the normalisation of a signal for the
//! filter (y → (y − y₀)/scale, [`normalise`]), the signals settled without a filter pass
//! ([`trivial`]), and the smoothed scaled states x̃_i = hⁱ f⁽ⁱ⁾ back in signal units
//! ([`unscaled`], [`smoothed_from`]).

use super::Smoothed;

/// A signal normalised for the filter: (y − y0) / scale, y0 its first finite sample and
/// scale its largest deviation from y0, so the diffuse prior is the same relative to any
/// data. `None` if the signal has no finite sample or no spread.
pub(crate) fn normalise(y_raw: &[f64]) -> Option<(Vec<f64>, f64, f64)> {
    let y0 = y_raw.iter().copied().find(|v| v.is_finite())?;
    let scale = y_raw
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max((v - y0).abs()));
    if !(scale > 0.0) {
        return None;
    }
    Some((y_raw.iter().map(|v| (v - y0) / scale).collect(), y0, scale))
}

/// How smoothed scaled states go back to signal units: σ̂² of the normalised signal, its
/// normalisation (`y0`, `scale`, see [`normalise`]), the step `dt` (s) and the log₁₀ λ used.
pub(crate) struct Unscale {
    pub(crate) sigma2: f64,
    pub(crate) y0: f64,
    pub(crate) scale: f64,
    pub(crate) dt: f64,
    pub(crate) log_lambda: f64,
}

/// The result in signal units from the smoothed scaled states `xs` of the normalised
/// signal.
pub(crate) fn smoothed_from<const D: usize>(xs: &[[f64; D]], u: &Unscale) -> Smoothed {
    smoothed_by(xs.len(), |k, i| xs[k][i], u)
}

/// [`smoothed_from`] of lane `l` of states kept lane by lane (`xs[k][i][l]`).
pub(crate) fn smoothed_from_lane<const D: usize, const L: usize>(
    xs: &[[[f64; L]; D]],
    l: usize,
    u: &Unscale,
) -> Smoothed {
    smoothed_by(xs.len(), |k, i| xs[k][i][l], u)
}

/// Value, rate and acceleration in signal units of a smoothed scaled state whose first three
/// entries are `x`: y₀ + scale·x₀, scale·x₁/dt, scale·x₂/dt² (the normalisation of
/// [`normalise`] undone).
#[inline(always)]
pub(crate) fn unscaled(x: [f64; 3], y0: f64, scale: f64, dt: f64) -> [f64; 3] {
    [
        y0 + scale * x[0],
        scale * x[1] / dt,
        scale * x[2] / (dt * dt),
    ]
}

/// The noise standard deviation in signal units from σ̂² of the normalised signal.
#[inline(always)]
pub(crate) fn noise_sd(scale: f64, sigma2: f64) -> f64 {
    scale * sigma2.sqrt()
}

/// Value, rate and acceleration of n smoothed scaled states, state i of step k being `x(k, i)`.
fn smoothed_by(n: usize, x: impl Fn(usize, usize) -> f64, u: &Unscale) -> Smoothed {
    let (mut value, mut rate, mut accel) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for k in 0..n {
        let [v, r, a] = unscaled([x(k, 0), x(k, 1), x(k, 2)], u.y0, u.scale, u.dt);
        value.push(v);
        rate.push(r);
        accel.push(a);
    }
    Smoothed {
        value,
        rate,
        accel,
        log_lambda: u.log_lambda,
        noise_sd: noise_sd(u.scale, u.sigma2),
    }
}

/// What [`trivial`] found for a signal.
pub(crate) enum Trivial {
    /// Nothing to smooth: this is the result.
    Done(Option<Smoothed>),
    /// The signal needs the likelihood search.
    Smooth,
}

/// The cases [`smooth_spline`](super::smooth_spline) settles without a filter pass: `Done(None)` for a signal with
/// fewer than 5 finite samples or a step that is not positive, the constant result for one
/// whose finite samples are all equal.
pub(crate) fn trivial(y: &[f64], dt: f64) -> Trivial {
    let n = y.len();
    if y.iter().filter(|v| v.is_finite()).count() < 5 || !(dt > 0.0) {
        return Trivial::Done(None);
    }
    // A constant signal needs no smoothing (and has no likelihood optimum).
    let first = y.iter().copied().find(|v| v.is_finite()).unwrap_or(0.0);
    if y.iter().filter(|v| v.is_finite()).all(|v| *v == first) {
        return Trivial::Done(Some(Smoothed {
            value: vec![first; n],
            rate: vec![0.0; n],
            accel: vec![0.0; n],
            log_lambda: f64::INFINITY,
            noise_sd: 0.0,
        }));
    }
    Trivial::Smooth
}
