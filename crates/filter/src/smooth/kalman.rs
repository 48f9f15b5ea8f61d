//! The Kalman filter pass of the smoothing spline (r = 1, the noise variance concentrated
//! out), its likelihood −2 log L = n ln σ̂² + Σ ln S_k (σ̂² = Σ e_k²/S_k / n, the first D —
//! diffuse — innovations left out), the steady-state shortcut of its Riccati recursion, the
//! pruning bound of the search, and the Rauch–Tung–Striebel pass of the final smoothing.

use super::result::{smoothed_from, Unscale};
use super::state_space::{model, predict, prior, propagate, smoother_gain, update_covariance, M};
use super::{Smoothed, SplineSettings};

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
    /// The index of the steady pair while the filter is in the steady state.
    steady_idx: u32,
}

impl<const D: usize> Store<D> {
    fn new(n: usize) -> Store<D> {
        Store {
            xp: vec![[0.0; D]; n],
            xf: vec![[0.0; D]; n],
            idx: vec![0; n],
            cov: Vec::new(),
            steady_idx: 0,
        }
    }

    /// Step k's filtered state and its (predicted `pp_k`, filtered) covariance pair: a new
    /// entry of the table, unless the step began and ended in the steady state (whose pair
    /// was stored at the step it began).
    fn record_filtered(&mut self, k: usize, pass: &Pass<D>, steady_at_start: bool, pp_k: M<D>) {
        self.xf[k] = pass.x;
        if steady_at_start && pass.steady.is_some() {
            self.idx[k] = self.steady_idx;
        } else {
            self.cov.push((pp_k, pass.p));
            self.idx[k] = (self.cov.len() - 1) as u32;
            if pass.steady.is_some() {
                self.steady_idx = self.idx[k];
            }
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
/// the likelihood search resolves (λ to [`SEARCH_TOL`](super::search::SEARCH_TOL), a factor 10^0.005). A tighter test
/// only lengthens the transients, whose covariance arithmetic dominates the search: 10⁻¹³,
/// the value until session 12, cost 4 % more instructions over `kinecon process`
/// (docs/PERFORMANCE.md).
pub(crate) const STEADY_TOL: f64 = 1e-10;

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

/// A steady state of the Riccati recursion, held until a missing sample: the predicted
/// covariance, the gain and the innovation variance of the step where it was detected.
#[derive(Clone, Copy)]
struct Steady<const D: usize> {
    pp: M<D>,
    g: [f64; D],
    s: f64,
}

/// The running state of one pass of [`kalman`].
struct Pass<const D: usize> {
    /// The state: predicted, then filtered, in each step.
    x: [f64; D],
    /// The covariance, not maintained in the steady state (see [`Pass::update`]).
    p: M<D>,
    /// Σ e²/S of the innovations used outside the steady runs.
    sum_e2: f64,
    /// Σ ln S, held as `sum_logs + ln prod_s` ([`log_product_push`]).
    sum_logs: f64,
    prod_s: f64,
    /// Innovations used (after the first D finite samples) and finite samples seen.
    used: usize,
    seen: usize,
    steady: Option<Steady<D>>,
    /// Σ e² and the number of innovations of the current steady run (S constant in it).
    steady_e2: f64,
    steady_steps: usize,
    /// The predicted covariance of the last steady-state test.
    last_pp: Option<M<D>>,
}

impl<const D: usize> Pass<D> {
    fn new() -> Pass<D> {
        let (x, p) = prior::<D>();
        Pass {
            x,
            p,
            sum_e2: 0.0,
            sum_logs: 0.0,
            prod_s: 1.0,
            used: 0,
            seen: 0,
            steady: None,
            steady_e2: 0.0,
            steady_steps: 0,
            last_pp: None,
        }
    }

    /// The time update: x ← F x, and P ← F P Fᵀ + Q outside the steady state.
    #[inline(always)]
    fn predict(&mut self, f: &M<D>, q: &M<D>) {
        self.x = predict(f, &self.x);
        if self.steady.is_none() {
            self.p = propagate(f, &self.p, q);
        }
    }

    /// The predicted covariance of this step (before [`Pass::update`]).
    fn predicted_cov(&self) -> M<D> {
        match &self.steady {
            Some(st) => st.pp,
            None => self.p,
        }
    }

    /// The measurement update with a finite sample `yk`: the innovation e = y − x₀, the
    /// held gain in the steady state (where the covariance is not maintained: a missing
    /// sample ends it), else the covariance update and every [`STEADY_CHECK`] samples the
    /// steady-state test; then the innovation's terms of −2 log L after the first D.
    #[inline(always)]
    fn update(&mut self, yk: f64) {
        let e = yk - self.x[0];
        let sv;
        if let Some(st) = &self.steady {
            sv = st.s;
            for (x, g) in self.x.iter_mut().zip(&st.g) {
                *x += g * e;
            }
        } else {
            let pp_now = self.p;
            let g;
            (g, sv) = update_covariance(&mut self.p);
            for (x, g) in self.x.iter_mut().zip(&g) {
                *x += g * e;
            }
            // Steady-state test every STEADY_CHECK steps against the predicted covariance
            // of the last test (a change ≤ STEADY_TOL of the scale over that many steps).
            if self.seen % STEADY_CHECK == 0 {
                if let Some(prev) = self.last_pp {
                    if steady_reached(self.seen, &pp_now, &prev) {
                        self.steady = Some(Steady {
                            pp: pp_now,
                            g,
                            s: sv,
                        });
                    }
                }
                self.last_pp = Some(pp_now);
            }
        }
        self.seen += 1;
        if self.seen > D {
            if self.steady.is_some() {
                // constant S: its logarithm is added once per step at the end of the run
                self.steady_e2 += e * e;
                self.steady_steps += 1;
            } else {
                self.sum_e2 += e * e / sv;
                log_product_push(&mut self.prod_s, &mut self.sum_logs, sv);
            }
            self.used += 1;
        }
    }

    /// A missing sample: no update, and the steady state (if any) ends.
    fn skip(&mut self) {
        self.flush_steady();
        self.steady = None;
        self.last_pp = None;
    }

    /// Adds the steady run's Σ e²/S and Σ ln S to the sums, with S the constant of that run.
    fn flush_steady(&mut self) {
        if let Some(st) = &self.steady {
            self.sum_e2 += self.steady_e2 / st.s;
            self.sum_logs += self.steady_steps as f64 * st.s.ln();
        }
        self.steady_e2 = 0.0;
        self.steady_steps = 0;
    }

    /// Whether the lower bound of the final −2 log L from the sums so far (the steady run's
    /// included) exceeds `prune` ([`beyond_prune`]).
    fn beyond(&self, n_final: f64, prune: f64) -> bool {
        let (e2, logs) = match &self.steady {
            Some(st) => (
                self.sum_e2 + self.steady_e2 / st.s,
                self.sum_logs + self.steady_steps as f64 * st.s.ln(),
            ),
            None => (self.sum_e2, self.sum_logs),
        };
        beyond_prune(n_final, e2, logs, prune)
    }

    /// −2 log L and σ̂² of the whole pass.
    fn finish(mut self) -> Option<(f64, f64)> {
        log_product_flush(&mut self.prod_s, &mut self.sum_logs);
        self.flush_steady();
        log_likelihood(self.used, self.sum_e2, self.sum_logs)
    }
}

/// Kalman filter pass with r = 1; returns −2 log L (σ² concentrated out, the first D —
/// diffuse — innovations left out) and σ̂², storing the moments when `store` is given.
///
/// `prune`: the pass stops early, returning −2 log L = +∞, as soon as a lower bound of its
/// final value exceeds `prune` (+∞: never). With n the final number of innovations used,
/// −2 log L = n ln(Σ e²/S / n) + Σ ln S, and both sums only grow (S = P₀₀ + 1 ≥ 1), so the
/// value computed from the partial sums is a lower bound: a pass that cannot beat the best
/// value of a search is cut short, and the search's result is unchanged.
///
/// Once the Riccati recursion has converged (uniform sampling, no missing sample), the
/// predicted covariance, the gain and the innovation variance stay constant: the covariance
/// arithmetic is skipped until a missing sample breaks the steady state.
fn kalman<const D: usize>(
    y: &[f64],
    h: f64,
    lambda: f64,
    prune: f64,
    mut store: Option<&mut Store<D>>,
) -> Option<(f64, f64)> {
    let n_final = y.iter().filter(|v| v.is_finite()).count().saturating_sub(D) as f64;
    let (f, q) = model::<D>(h, lambda);
    let mut pass = Pass::<D>::new();
    for (k, &yk) in y.iter().enumerate() {
        if k > 0 {
            pass.predict(&f, &q);
        }
        let steady_at_start = pass.steady.is_some();
        // the predicted moments of this step (kept only for the RTS pass)
        let pp_k = store.as_deref_mut().map(|s| {
            s.xp[k] = pass.x;
            pass.predicted_cov()
        });
        if yk.is_finite() {
            pass.update(yk);
        } else {
            pass.skip();
        }
        if let (Some(s), Some(pp_k)) = (store.as_deref_mut(), pp_k) {
            s.record_filtered(k, &pass, steady_at_start, pp_k);
        }
        if k % PRUNE_CHECK == PRUNE_CHECK - 1 {
            // Σ ln S accumulated as ln Π S: a product per step, a logarithm per test
            log_product_flush(&mut pass.prod_s, &mut pass.sum_logs);
            if prune.is_finite() && n_final >= 2.0 && pass.beyond(n_final, prune) {
                return Some((f64::INFINITY, f64::NAN));
            }
        }
    }
    pass.finish()
}

/// σ̂² of the normalised signal `y` from the filter pass with λ = 10^`used_ll` — what the
/// final smoothing ([`finish`]) estimates, without storing its moments (`None` when the
/// pass fails).
pub(crate) fn sigma2_of<const D: usize>(y: &[f64], h: f64, used_ll: f64) -> Option<f64> {
    kalman::<D>(y, h, 10f64.powf(used_ll), f64::INFINITY, None).map(|v| v.1)
}

/// −2 log L of a pass with λ, +∞ for a pruned or failed one: the objective of the search.
pub(crate) fn neg2_log_likelihood<const D: usize>(
    y: &[f64],
    h: f64,
    lambda: f64,
    prune: f64,
) -> f64 {
    kalman::<D>(y, h, lambda, prune, None).map_or(f64::INFINITY, |v| v.0)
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
    let u = Unscale {
        sigma2,
        y0,
        scale,
        dt,
        log_lambda: used_ll,
    };
    Some(smoothed_from(&xs, &u))
}
