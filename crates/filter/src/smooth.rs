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

use serde::{Deserialize, Serialize};

/// Settings of the smoothing spline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SplineSettings {
    /// Order m of the penalty ∫ (f⁽ᵐ⁾)²: 3 (quintic spline, default) or 4 (septic).
    pub order: usize,
    /// Search interval of log₁₀(q/r) in SI units (q: spectral density of the m-th
    /// derivative's white noise, r: noise variance), default [−4, 40].
    pub log_lambda_range: [f64; 2],
    /// Fixed log₁₀(q/r) instead of the likelihood search (`None`: search).
    pub log_lambda: Option<f64>,
    /// Extra smoothing: λ is divided by `smoothing_factor` after the search (default 1).
    pub smoothing_factor: f64,
}

impl Default for SplineSettings {
    fn default() -> Self {
        SplineSettings {
            order: 3,
            log_lambda_range: [-4.0, 40.0],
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
        if !(3..=7).contains(&self.order) {
            return Err(format!("order must be 3 to 7, got {}", self.order));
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

pub(crate) type M<const D: usize> = [[f64; D]; D];

/// P⁺ = F P Fᵀ + Q for the upper-triangular F of [`model`] and a symmetric P: A = F P skips
/// F's zeros, and only the upper triangle of A Fᵀ is formed (then mirrored), 110 instead of
/// 250 multiply-adds for m = 5 — the covariance recursion is most of the filter's cost
/// until the steady state.
#[inline(always)]
pub(crate) fn propagate<const D: usize>(f: &M<D>, p: &M<D>, q: &M<D>) -> M<D> {
    let a = upper_mul(f, p);
    let mut b = [[0.0; D]; D];
    for i in 0..D {
        for j in i..D {
            let mut s = q[i][j];
            for k in j..D {
                s += a[i][k] * f[j][k];
            }
            b[i][j] = s;
            b[j][i] = s;
        }
    }
    b
}

/// F P for an upper-triangular F (its zeros skipped).
#[inline(always)]
fn upper_mul<const D: usize>(f: &M<D>, p: &M<D>) -> M<D> {
    let mut a = [[0.0; D]; D];
    for i in 0..D {
        for j in 0..D {
            let mut s = 0.0;
            for k in i..D {
                s += f[i][k] * p[k][j];
            }
            a[i][j] = s;
        }
    }
    a
}

pub(crate) fn transpose<const D: usize>(a: &M<D>) -> M<D> {
    let mut t = [[0.0; D]; D];
    for i in 0..D {
        for j in 0..D {
            t[i][j] = a[j][i];
        }
    }
    t
}

/// The Rauch–Tung–Striebel gain C = P_k|k Fᵀ P_k+1|k⁻¹ from the filtered covariance `pf`,
/// the predicted one `pp` (= F pf Fᵀ + Q, symmetric positive definite) and the model's
/// upper-triangular F: with both covariances symmetric, C = Xᵀ for X = pp⁻¹ (F pf), which a
/// Cholesky factorisation of pp and two triangular solves give in about half the operations
/// of an explicit inverse and two products (and with the backward stability of Cholesky on a
/// positive definite matrix). `None` where pp is not numerically positive definite.
pub(crate) fn smoother_gain<const D: usize>(pf: &M<D>, pp: &M<D>, f: &M<D>) -> Option<M<D>> {
    // B = F pf, overwritten by X below
    let mut x = upper_mul(f, pf);
    // pp = L Lᵀ (lower triangle of `l`, reciprocal pivots in `d`)
    let mut l = [[0.0; D]; D];
    let mut d = [0.0; D];
    for i in 0..D {
        for j in 0..=i {
            let mut s = pp[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if !(s > 0.0 && s.is_finite()) {
                    return None;
                }
                l[i][i] = s.sqrt();
                d[i] = 1.0 / l[i][i];
            } else {
                l[i][j] = s * d[j];
            }
        }
    }
    // L Y = B, then Lᵀ X = Y, every column of B at once
    for i in 0..D {
        for k in 0..i {
            let lik = l[i][k];
            for j in 0..D {
                x[i][j] -= lik * x[k][j];
            }
        }
        for j in 0..D {
            x[i][j] *= d[i];
        }
    }
    for i in (0..D).rev() {
        for k in i + 1..D {
            let lki = l[k][i];
            for j in 0..D {
                x[i][j] -= lki * x[k][j];
            }
        }
        for j in 0..D {
            x[i][j] *= d[i];
        }
    }
    let c = transpose(&x);
    c.iter().flatten().all(|v| v.is_finite()).then_some(c)
}

fn factorial(k: usize) -> f64 {
    (1..=k).map(|x| x as f64).product()
}

/// The m-fold integrated white-noise model in scaled state units x̃_i = hⁱ f⁽ⁱ⁾ (all
/// components of the same magnitude, so the diffuse prior loses no precision):
/// F̃_ij = 1/(j − i)! (j ≥ i), Q̃_ij = q h^{2m−1} / ((2m − 1 − i − j)(m − 1 − i)!(m − 1 − j)!).
pub(crate) fn model<const D: usize>(h: f64, lambda: f64) -> (M<D>, M<D>) {
    let mut f = [[0.0; D]; D];
    let mut q = [[0.0; D]; D];
    let s = lambda * h.powi(2 * D as i32 - 1);
    for i in 0..D {
        for j in 0..D {
            if j >= i {
                f[i][j] = 1.0 / factorial(j - i);
            }
            let e = 2 * D - 1 - i - j;
            q[i][j] = s / (e as f64 * factorial(D - 1 - i) * factorial(D - 1 - j));
        }
    }
    (f, q)
}

/// Diffuse prior for data normalised to unit range ([`smooth_d`]): zero mean and variance
/// κ = 10⁴ times the filter's unit observation variance in every scaled component. The
/// prior then weighs 10⁻⁴ of one observation (the posterior is the spline to that
/// precision), and the first updates lose no significant digits (a κ of 10⁸ or more does:
/// the classic diffuse-Kalman cancellation, measured as a rate error of 0.17 at the first
/// sample of a quadratic).
pub(crate) fn prior<const D: usize>() -> ([f64; D], M<D>) {
    let k = 1e4;
    let mut p = [[0.0; D]; D];
    for (i, row) in p.iter_mut().enumerate() {
        row[i] = k;
    }
    ([0.0; D], p)
}

/// The filter's moments for the RTS pass: per step the predicted and filtered states, and
/// an index into `cov`, the (predicted, filtered) covariance pairs. In the steady state the
/// pair repeats, so its index does: the table holds only the transients (a few hundred
/// pairs instead of one per sample, which for 6001 samples and m = 5 saves ≈ 2.4 MB of
/// fresh memory per channel).
struct Store<const D: usize> {
    xp: Vec<[f64; D]>,
    xf: Vec<[f64; D]>,
    idx: Vec<u32>,
    cov: Vec<(M<D>, M<D>)>,
}

impl<const D: usize> Store<D> {
    fn new(n: usize) -> Store<D> {
        Store {
            xp: vec![[0.0; D]; n],
            xf: vec![[0.0; D]; n],
            idx: vec![0; n],
            cov: Vec::new(),
        }
    }
}

/// Steps between two tests of the pruning bound of a likelihood pass.
pub(crate) const PRUNE_CHECK: usize = 64;

/// Steps between two tests for the steady state of the Riccati recursion.
pub(crate) const STEADY_CHECK: usize = 8;

/// Relative change of the predicted covariance, over [`STEADY_CHECK`] steps, below which the
/// Riccati recursion counts as steady ([`steady_reached`]): from there on the gain and the
/// innovation variance are held. 10⁻¹⁰ leaves the held gains within 2·10⁻⁸ of the
/// recursion's limit where it converges slowest (order 5, λ = 10³) and within 10⁻¹⁰ from
/// λ = 10¹⁰ on (test `the_held_steady_gain_is_the_limit_of_the_recursion`), far below what
/// the likelihood search resolves (λ to [`SEARCH_TOL`], a factor 10^0.005). A tighter test
/// only lengthens the transients, whose covariance arithmetic dominates the search: 10⁻¹³,
/// the value until session 12, cost 4 % more instructions over `kinecon process`
/// (docs/PERFORMANCE.md).
pub(crate) const STEADY_TOL: f64 = 1e-10;

/// x_k|k−1 = F x_k−1|k−1 for the upper-triangular F of [`model`].
#[inline(always)]
pub(crate) fn predict<const D: usize>(f: &M<D>, x: &[f64; D]) -> [f64; D] {
    let mut xp = [0.0; D];
    for i in 0..D {
        for j in i..D {
            xp[i] += f[i][j] * x[j];
        }
    }
    xp
}

/// −2 log L and σ̂² from the sums of a pass over `used` innovations: σ̂² = Σ e²/S / n,
/// −2 log L = n ln σ̂² + Σ ln S; `None` for fewer than 2 innovations or a σ̂² that is not
/// finite (a failed pass).
#[inline(always)]
pub(crate) fn log_likelihood(used: usize, sum_e2: f64, sum_logs: f64) -> Option<(f64, f64)> {
    if used < 2 {
        return None;
    }
    let n = used as f64;
    let sigma2 = sum_e2 / n;
    if !sigma2.is_finite() {
        return None;
    }
    Some((n * sigma2.max(1e-300).ln() + sum_logs, sigma2))
}

/// Whether a pass can stop: the lower bound n ln(e2 / n) + logs of its final −2 log L, from
/// the partial sums `e2` (Σ e²/S) and `logs` (Σ ln S) and the final number of innovations
/// `n_final`, exceeds `prune` (see [`kalman`]).
#[inline(always)]
pub(crate) fn beyond_prune(n_final: f64, e2: f64, logs: f64, prune: f64) -> bool {
    let bound = n_final * (e2 / n_final).max(1e-300).ln() + logs;
    bound > prune + 1e-9 * prune.abs()
}

/// Point i of the coarse grid of [`search`] over [lo, hi] (log₁₀ λ).
#[inline(always)]
pub(crate) fn grid_point(lo: f64, hi: f64, i: usize) -> f64 {
    lo + (hi - lo) * i as f64 / GRID_STEPS as f64
}

/// The measurement update of the covariance (observation of x₀ with unit variance): the
/// innovation variance S = P₀₀ + 1, the gain g = P e₀ / S, and P ← P − g P₀ᵀ, formed in
/// the upper triangle and mirrored (kept symmetric). Returns (g, S).
#[inline(always)]
pub(crate) fn update_covariance<const D: usize>(p: &mut M<D>) -> ([f64; D], f64) {
    let sv = p[0][0] + 1.0;
    let mut g = [0.0; D];
    for i in 0..D {
        g[i] = p[i][0] / sv;
    }
    let row0 = p[0];
    for i in 0..D {
        for j in i..D {
            let a = p[i][j] - g[i] * row0[j];
            p[i][j] = a;
            p[j][i] = a;
        }
    }
    (g, sv)
}

/// The steady-state test of the Riccati recursion, made every [`STEADY_CHECK`] steps: after
/// the first 2D samples, the predicted covariance `now` differs from `prev` (that of the
/// last test) by at most [`STEADY_TOL`] of its largest entry.
#[inline(always)]
pub(crate) fn steady_reached<const D: usize>(seen: usize, now: &M<D>, prev: &M<D>) -> bool {
    let scale = now.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = now
        .iter()
        .flatten()
        .zip(prev.iter().flatten())
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    steady_by::<D>(seen, diff, scale)
}

/// The criterion of [`steady_reached`] from the largest change `diff` of the predicted
/// covariance since the last test and its largest entry `scale` (the lane recursions
/// compute both per lane).
#[inline(always)]
pub(crate) fn steady_by<const D: usize>(seen: usize, diff: f64, scale: f64) -> bool {
    seen > 2 * D && diff <= STEADY_TOL * scale
}

/// Adds ln `s` (s ≥ 1, an innovation variance) to the running sum of logarithms held as
/// `sum + ln prod`: one multiplication per step instead of a logarithm, which is most of a
/// lane's work in the filter's transient ([`crate::smooth_lanes`]). The product is folded
/// into the sum before it could overflow (relative rounding ≤ 64 ulps per fold).
#[inline(always)]
pub(crate) fn log_product_push(prod: &mut f64, sum: &mut f64, s: f64) {
    if *prod >= 1e150 || s >= 1e150 {
        log_product_flush(prod, sum);
    }
    *prod *= s;
}

/// Folds the product of [`log_product_push`] into the sum.
#[inline(always)]
pub(crate) fn log_product_flush(prod: &mut f64, sum: &mut f64) {
    *sum += prod.ln();
    *prod = 1.0;
}

/// Kalman filter pass with r = 1; returns −2 log L (σ² concentrated out, the first D —
/// diffuse — innovations left out) and σ̂², storing the moments when `store` is given.
///
/// `prune`: the pass stops early, returning −2 log L = +∞, as soon as a lower bound of its
/// final value exceeds `prune` (+∞: never). With n the final number of innovations used,
/// −2 log L = n ln(Σ e²/S / n) + Σ ln S, and both sums only grow (S = P₀₀ + 1 ≥ 1), so the
/// value computed from the partial sums is a lower bound: a pass that cannot beat the best
/// value of a search is cut short, and the search's result is unchanged.
fn kalman<const D: usize>(
    y: &[f64],
    h: f64,
    lambda: f64,
    prune: f64,
    mut store: Option<&mut Store<D>>,
) -> Option<(f64, f64)> {
    let n_final = y.iter().filter(|v| v.is_finite()).count().saturating_sub(D) as f64;
    let (f, q) = model::<D>(h, lambda);
    let (mut x, mut p) = prior::<D>();
    let mut sum_e2 = 0.0;
    let mut sum_logs = 0.0;
    // Σ ln S accumulated as ln Π S: a product per step, a logarithm per PRUNE_CHECK steps
    let mut prod_s = 1.0f64;
    let mut used = 0usize;
    let mut seen = 0usize;
    // Once the Riccati recursion has converged (uniform sampling, no missing sample), the
    // predicted covariance, the gain and the innovation variance stay constant: the
    // covariance arithmetic is skipped until a missing sample breaks the steady state.
    let mut steady: Option<(M<D>, [f64; D], f64, M<D>)> = None; // (pp, gain, S, pf)
    let (mut steady_e2, mut steady_steps) = (0.0f64, 0usize);
    // Adds the steady-state run's Σ e²/S and Σ ln S, with S the constant of that run.
    let flush = |st: &Option<(M<D>, [f64; D], f64, M<D>)>,
                 e2: &mut f64,
                 k: &mut usize,
                 sum_e2: &mut f64,
                 sum_logs: &mut f64| {
        if let Some((_, _, sv, _)) = st {
            *sum_e2 += *e2 / sv;
            *sum_logs += *k as f64 * sv.ln();
        }
        *e2 = 0.0;
        *k = 0;
    };
    let mut last_pp: Option<M<D>> = None;
    let mut steady_idx = 0u32;
    for (k, &yk) in y.iter().enumerate() {
        if k > 0 {
            x = predict(&f, &x);
            if steady.is_none() {
                p = propagate(&f, &p, &q);
            }
        }
        let steady_at_start = steady.is_some();
        // the predicted covariance of this step (kept only for the RTS pass)
        let mut pp_k = [[0.0; D]; D];
        if let Some(s) = store.as_deref_mut() {
            s.xp[k] = x;
            if !steady_at_start {
                pp_k = p;
            } else if let Some((pp, ..)) = &steady {
                pp_k = *pp;
            }
        }
        if yk.is_finite() {
            let e = yk - x[0];
            let sv;
            if let Some((_, g, s_st, _)) = &steady {
                // steady state: the covariance `p` is not maintained (see the NaN branch)
                sv = *s_st;
                for i in 0..D {
                    x[i] += g[i] * e;
                }
            } else {
                let pp_now = p;
                let g;
                (g, sv) = update_covariance(&mut p);
                for i in 0..D {
                    x[i] += g[i] * e;
                }
                // Steady-state test every STEADY_CHECK steps against the predicted covariance
                // of the last test (a change ≤ STEADY_TOL of the scale over that many steps).
                if seen % STEADY_CHECK == 0 {
                    if let Some(prev) = last_pp {
                        if steady_reached(seen, &pp_now, &prev) {
                            steady = Some((pp_now, g, sv, p));
                        }
                    }
                    last_pp = Some(pp_now);
                }
            }
            seen += 1;
            if seen > D {
                if steady.is_some() {
                    // constant S: its logarithm is added once per step at the end
                    steady_e2 += e * e;
                    steady_steps += 1;
                } else {
                    sum_e2 += e * e / sv;
                    log_product_push(&mut prod_s, &mut sum_logs, sv);
                }
                used += 1;
            }
        } else {
            flush(
                &steady,
                &mut steady_e2,
                &mut steady_steps,
                &mut sum_e2,
                &mut sum_logs,
            );
            steady = None;
            last_pp = None;
        }
        if let Some(s) = store.as_deref_mut() {
            s.xf[k] = x;
            if steady_at_start && steady.is_some() {
                // the steady pair, stored at the step the steady state began
                s.idx[k] = steady_idx;
            } else {
                s.cov.push((pp_k, p));
                s.idx[k] = (s.cov.len() - 1) as u32;
                if steady.is_some() {
                    steady_idx = s.idx[k];
                }
            }
        }
        if k % PRUNE_CHECK == PRUNE_CHECK - 1 {
            log_product_flush(&mut prod_s, &mut sum_logs);
        }
        if prune.is_finite() && k % PRUNE_CHECK == PRUNE_CHECK - 1 && n_final >= 2.0 {
            let (e2, logs) = match &steady {
                Some((_, _, sv, _)) => (
                    sum_e2 + steady_e2 / sv,
                    sum_logs + steady_steps as f64 * sv.ln(),
                ),
                None => (sum_e2, sum_logs),
            };
            if beyond_prune(n_final, e2, logs, prune) {
                return Some((f64::INFINITY, f64::NAN));
            }
        }
    }
    log_product_flush(&mut prod_s, &mut sum_logs);
    flush(
        &steady,
        &mut steady_e2,
        &mut steady_steps,
        &mut sum_e2,
        &mut sum_logs,
    );
    log_likelihood(used, sum_e2, sum_logs)
}

/// RTS backward pass: smoothed scaled states.
fn rts<const D: usize>(s: &Store<D>, h: f64, lambda: f64) -> Option<Vec<[f64; D]>> {
    let n = s.xf.len();
    let (f, _) = model::<D>(h, lambda);
    let mut xs = s.xf.clone();
    let mut c = [[0.0; D]; D];
    for k in (0..n.saturating_sub(1)).rev() {
        // In the filter's steady state the covariances are exact copies: the smoother gain
        // C = P_k|k Fᵀ P_k+1|k⁻¹ is then the previous step's.
        let same = k + 2 < n && s.idx[k] == s.idx[k + 1] && s.idx[k + 1] == s.idx[k + 2];
        if !same {
            c = smoother_gain(
                &s.cov[s.idx[k] as usize].1,
                &s.cov[s.idx[k + 1] as usize].0,
                &f,
            )?;
        }
        let mut d = [0.0; D];
        for i in 0..D {
            d[i] = xs[k + 1][i] - s.xp[k + 1][i];
        }
        for i in 0..D {
            let mut acc = s.xf[k][i];
            for j in 0..D {
                acc += c[i][j] * d[j];
            }
            xs[k][i] = acc;
        }
    }
    Some(xs)
}

/// Tolerance of the likelihood search in log₁₀ λ (a factor 10^0.005 ≈ 1.2 % in λ).
pub(crate) const SEARCH_TOL: f64 = 0.005;

/// Cells of the coarse grid of [`search`] (GRID_STEPS + 1 points).
pub(crate) const GRID_STEPS: usize = 8;

/// Minimises `objective` over [lo, hi]: a coarse grid of 9 points, then Brent's method
/// (parabolic interpolation, golden-section steps where a parabola is not trusted) in the
/// two grid cells around the best point, to [`SEARCH_TOL`]. An objective value that is not
/// finite (a failed filter pass) only ever triggers golden-section steps.
fn search(objective: &dyn Fn(f64, f64) -> f64, lo: f64, hi: f64) -> f64 {
    let mut best = (hi, f64::INFINITY);
    // From the largest λ down, each pass pruned by the best value so far (`kalman`): the
    // smallest λ, whose filter transient lasts longest, rarely run to the end. Only the best
    // grid point matters, and pruning never changes which one it is.
    for i in (0..=GRID_STEPS).rev() {
        let ll = grid_point(lo, hi, i);
        let v = objective(ll, best.1);
        if v < best.1 {
            best = (ll, v);
        }
    }
    let w = (hi - lo) / GRID_STEPS as f64;
    let (a, b) = ((best.0 - w).max(lo), (best.0 + w).min(hi));
    let exact = |ll: f64| objective(ll, f64::INFINITY);
    brent(&exact, a, b, best, SEARCH_TOL)
}

/// Brent's minimisation (R. P. Brent, *Algorithms for Minimization without Derivatives*,
/// 1973, ch. 5) on [a, b] starting from the known point `start` = (x, f(x)) inside it.
fn brent(objective: &dyn Fn(f64) -> f64, a: f64, b: f64, start: (f64, f64), tol: f64) -> f64 {
    let mut m = Brent::new(a, b, start, tol);
    while let Some(u) = m.next_point() {
        m.tell(objective(u));
    }
    m.x
}

/// Brent's method as a resumable state machine: [`Brent::next_point`] gives the point to
/// evaluate next (`None` once converged, the minimiser then in `x`), [`Brent::tell`] takes
/// its value. Driving it point by point is what lets several searches run in lockstep
/// ([`crate::smooth_lanes`]) and still take exactly the steps of [`brent`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Brent {
    a: f64,
    b: f64,
    pub(crate) x: f64,
    fx: f64,
    w: f64,
    fw: f64,
    v: f64,
    fv: f64,
    d: f64,
    e: f64,
    tol: f64,
    iterations: usize,
    u: f64,
}

impl Brent {
    pub(crate) fn new(a: f64, b: f64, start: (f64, f64), tol: f64) -> Brent {
        let (x, fx) = start;
        Brent {
            a,
            b,
            x,
            fx,
            w: x,
            fw: fx,
            v: x,
            fv: fx,
            d: 0.0,
            e: 0.0,
            tol,
            iterations: 0,
            u: x,
        }
    }

    /// The next point to evaluate, or `None` when the search has converged (at most 100
    /// evaluations).
    pub(crate) fn next_point(&mut self) -> Option<f64> {
        if self.iterations >= 100 {
            return None;
        }
        let cgold = 0.5 * (3.0 - 5f64.sqrt());
        let (a, b, x) = (self.a, self.b, self.x);
        let xm = 0.5 * (a + b);
        let tol1 = self.tol + 1e-12 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            return None;
        }
        let (fx, w, fw, v, fv) = (self.fx, self.w, self.fw, self.v, self.fv);
        let mut golden = true;
        if self.e.abs() > tol1 && fx.is_finite() && fw.is_finite() && fv.is_finite() {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            let etemp = self.e;
            if p.abs() < (0.5 * q * etemp).abs() && p > q * (a - x) && p < q * (b - x) {
                self.e = self.d;
                self.d = p / q;
                let u = x + self.d;
                if u - a < tol2 || b - u < tol2 {
                    self.d = tol1.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            self.e = if x >= xm { a - x } else { b - x };
            self.d = cgold * self.e;
        }
        let d = self.d;
        self.u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        Some(self.u)
    }

    /// The objective's value at the point [`Brent::next_point`] gave last.
    pub(crate) fn tell(&mut self, fu: f64) {
        let u = self.u;
        self.iterations += 1;
        if fu <= self.fx {
            if u >= self.x {
                self.a = self.x;
            } else {
                self.b = self.x;
            }
            (self.v, self.fv) = (self.w, self.fw);
            (self.w, self.fw) = (self.x, self.fx);
            (self.x, self.fx) = (u, fu);
        } else {
            if u < self.x {
                self.a = u;
            } else {
                self.b = u;
            }
            if fu <= self.fw || self.w == self.x {
                (self.v, self.fv) = (self.w, self.fw);
                (self.w, self.fw) = (u, fu);
            } else if fu <= self.fv || self.v == self.x || self.v == self.w {
                (self.v, self.fv) = (u, fu);
            }
        }
    }
}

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

/// The smoothing of a normalised signal `y` with log₁₀ λ found (or given): the final
/// filter pass with its moments stored, the RTS pass, and the result in signal units.
pub(crate) fn finish<const D: usize>(
    y: &[f64],
    y0: f64,
    scale: f64,
    dt: f64,
    log_lambda: f64,
    settings: &SplineSettings,
) -> Option<Smoothed> {
    let used_ll = log_lambda - settings.smoothing_factor.log10();
    let lambda = 10f64.powf(used_ll);
    let mut store = Store::<D>::new(y.len());
    let (_, sigma2) = kalman::<D>(y, dt, lambda, f64::INFINITY, Some(&mut store))?;
    let xs = rts(&store, dt, lambda)?;
    Some(smoothed_from(&xs, sigma2, y0, scale, dt, used_ll))
}

/// The result in signal units from the smoothed scaled states `xs` and σ̂² of the
/// normalised signal (see [`normalise`]).
pub(crate) fn smoothed_from<const D: usize>(
    xs: &[[f64; D]],
    sigma2: f64,
    y0: f64,
    scale: f64,
    dt: f64,
    log_lambda: f64,
) -> Smoothed {
    smoothed_by(xs.len(), |k, i| xs[k][i], sigma2, y0, scale, dt, log_lambda)
}

/// [`smoothed_from`] of lane `l` of states kept lane by lane (`xs[k][i][l]`).
pub(crate) fn smoothed_from_lane<const D: usize, const L: usize>(
    xs: &[[[f64; L]; D]],
    l: usize,
    sigma2: f64,
    y0: f64,
    scale: f64,
    dt: f64,
    log_lambda: f64,
) -> Smoothed {
    smoothed_by(
        xs.len(),
        |k, i| xs[k][i][l],
        sigma2,
        y0,
        scale,
        dt,
        log_lambda,
    )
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
fn smoothed_by(
    n: usize,
    x: impl Fn(usize, usize) -> f64,
    sigma2: f64,
    y0: f64,
    scale: f64,
    dt: f64,
    log_lambda: f64,
) -> Smoothed {
    let (mut value, mut rate, mut accel) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for k in 0..n {
        let [v, r, a] = unscaled([x(k, 0), x(k, 1), x(k, 2)], y0, scale, dt);
        value.push(v);
        rate.push(r);
        accel.push(a);
    }
    Smoothed {
        value,
        rate,
        accel,
        log_lambda,
        noise_sd: noise_sd(scale, sigma2),
    }
}

/// What [`trivial`] found for a signal.
pub(crate) enum Trivial {
    /// Nothing to smooth: this is the result.
    Done(Option<Smoothed>),
    /// The signal needs the likelihood search.
    Smooth,
}

/// The cases [`smooth_spline`] settles without a filter pass: `Done(None)` for a signal with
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

fn smooth_d<const D: usize>(y_raw: &[f64], dt: f64, settings: &SplineSettings) -> Option<Smoothed> {
    let (y, y0, scale) = normalise(y_raw)?;
    let y = y.as_slice();
    let log_lambda = match settings.log_lambda {
        Some(v) => v,
        None => {
            let obj = |ll: f64, prune: f64| {
                kalman::<D>(y, dt, 10f64.powf(ll), prune, None).map_or(f64::INFINITY, |v| v.0)
            };
            search(
                &obj,
                settings.log_lambda_range[0],
                settings.log_lambda_range[1],
            )
        }
    };
    finish::<D>(y, y0, scale, dt, log_lambda, settings)
}

/// Smooths one uniformly sampled signal (step `dt`, s) with the smoothing spline of
/// `settings.order`, returning positions, first and second derivatives. NaN samples are
/// treated as missing. Returns `None` when fewer than 5 finite samples exist.
///
/// Many signals at once: [`smooth_splines`](crate::smooth_splines) gives the same results
/// bit for bit, faster.
pub fn smooth_spline(y: &[f64], dt: f64, settings: &SplineSettings) -> Option<Smoothed> {
    if let Trivial::Done(r) = trivial(y, dt) {
        return r;
    }
    match settings.order {
        4 => smooth_d::<4>(y, dt, settings),
        5 => smooth_d::<5>(y, dt, settings),
        6 => smooth_d::<6>(y, dt, settings),
        7 => smooth_d::<7>(y, dt, settings),
        _ => smooth_d::<3>(y, dt, settings),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn the_smoother_gain_solves_its_defining_equation() {
        // C P_k+1|k = P_k|k Fᵀ along the filter's covariance recursion (diffuse start to the
        // steady state), orders 3 and 5, λ from the search's smallest to no smoothing: the
        // residual at the rounding level of a backward-stable solve
        fn check<const D: usize>(lambda: f64, steps: usize) {
            let (f, q) = model::<D>(0.01, lambda);
            let (_, mut p) = prior::<D>();
            update_covariance(&mut p);
            for k in 1..steps {
                let pp = propagate(&f, &p, &q);
                let c = smoother_gain(&p, &pp, &f).expect("positive definite");
                let norm = |m: &M<D>| m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
                let mut worst = 0.0f64;
                for i in 0..D {
                    for j in 0..D {
                        let cp: f64 = (0..D).map(|m| c[i][m] * pp[m][j]).sum();
                        let pft: f64 = (0..D).map(|m| p[i][m] * f[j][m]).sum();
                        worst = worst.max((cp - pft).abs());
                    }
                }
                let scale = D as f64 * norm(&c) * norm(&pp);
                assert!(
                    worst <= 1e-12 * scale,
                    "D {D}, λ {lambda}, step {k}: residual {worst:e} of {scale:e}"
                );
                p = pp;
                update_covariance(&mut p);
            }
        }
        for lambda in [1e-2, 1e3, 1e9, 1e12, 1e20] {
            check::<3>(lambda, 400);
            check::<5>(lambda, 400);
        }
        // the search's smallest λ (the optimum of a coordinate that does not move), whose
        // transient lasts a whole trial
        check::<3>(1e-4, 6001);
        check::<5>(1e-4, 6001);
        // not positive definite: no gain
        let (f, _) = model::<3>(0.01, 1.0);
        let indefinite = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(smoother_gain(&indefinite, &indefinite, &f).is_none());
    }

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
}
