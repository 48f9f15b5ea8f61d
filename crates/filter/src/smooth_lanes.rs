//! The smoothing spline of many signals at once: the maximum-likelihood searches of up to
//! [`LANES`] signals of the same length run in lockstep, their Kalman filter passes
//! ([`crate::smooth`]) one lane per signal, so the covariance recursion — most of a pass's
//! arithmetic until the steady state — runs on SIMD vectors across signals.
//!
//! Every lane performs exactly the operations of the one-signal filter, in the same order
//! (element-wise across lanes, no fused multiply-add), and its search takes the same grid
//! points and Brent steps (its Brent search driven point by point): [`smooth_splines`] returns
//! what [`smooth_spline`](crate::smooth_spline) returns for each signal, bit for bit. Lanes
//! whose pass was pruned or whose search has converged are masked out; the covariance work
//! of a step is skipped once every remaining lane is in the steady state. For signals
//! without a missing sample the covariance half of a pass depends on λ and the length only:
//! it is computed once per λ ([`GainTable`], 8 values of λ at a time) and shared, and the
//! final smoothing pass of every λ comes from one [`SmootherPlan`], applied to up to 8
//! signals of one length at a time in lanes (each lane its own plan).

// the lane loops index several arrays by the lane (the shape the compiler vectorises)
#![allow(clippy::needless_range_loop)]

use crate::smooth::{
    beyond_prune, finish, grid_point, log_likelihood, log_product_flush, log_product_push, model,
    noise_sd, normalise, predict, prior, propagate, smoothed_from, smoothed_from_lane,
    smoother_gain, steady_by, steady_reached, trivial, unscaled, update_covariance, Brent,
    Smoothed, SplineSettings, Trivial, GRID_STEPS, M, PRUNE_CHECK, SEARCH_TOL, STEADY_CHECK,
};
use rayon::prelude::*;
use std::sync::{Mutex, OnceLock};

/// Signals per lane group.
pub const LANES: usize = 8;

/// A D × D matrix per lane: `v[i][j][l]`.
type ML<const D: usize> = [[[f64; LANES]; D]; D];

/// P⁺ = F P Fᵀ + Q per lane, the operations of [`crate::smooth::propagate`] in its order.
#[inline(always)]
fn propagate_lanes<const D: usize>(f: &M<D>, p: &ML<D>, q: &ML<D>) -> ML<D> {
    let mut a = [[[0.0; LANES]; D]; D];
    for i in 0..D {
        for j in 0..D {
            let mut s = [0.0; LANES];
            for k in i..D {
                for l in 0..LANES {
                    s[l] += f[i][k] * p[k][j][l];
                }
            }
            a[i][j] = s;
        }
    }
    let mut b = [[[0.0; LANES]; D]; D];
    for i in 0..D {
        for j in i..D {
            let mut s = q[i][j];
            for k in j..D {
                for l in 0..LANES {
                    s[l] += a[i][k][l] * f[j][k];
                }
            }
            b[i][j] = s;
            b[j][i] = s;
        }
    }
    b
}

/// F (the same for every λ) and Q per lane for the values of λ `lambda`, and the diffuse prior
/// in every lane ([`crate::smooth`]'s `model` and `prior`).
#[inline(always)]
fn lane_model<const D: usize>(
    h: f64,
    lambda: &[f64; LANES],
) -> (M<D>, ML<D>, [[f64; LANES]; D], ML<D>) {
    let (f, _) = model::<D>(h, lambda[0]);
    let mut q: ML<D> = [[[0.0; LANES]; D]; D];
    for (l, &lam) in lambda.iter().enumerate() {
        let (_, ql) = model::<D>(h, lam);
        for i in 0..D {
            for j in 0..D {
                q[i][j][l] = ql[i][j];
            }
        }
    }
    let (x0, p0) = prior::<D>();
    let mut x = [[0.0; LANES]; D];
    let mut p: ML<D> = [[[0.0; LANES]; D]; D];
    for i in 0..D {
        x[i] = [x0[i]; LANES];
        for j in 0..D {
            p[i][j] = [p0[i][j]; LANES];
        }
    }
    (f, q, x, p)
}

/// x_k|k−1 = F x_k−1|k−1 in every lane (the one-signal filter's operations, in its order).
#[inline(always)]
fn predict_lanes<const D: usize>(f: &M<D>, x: &[[f64; LANES]; D]) -> [[f64; LANES]; D] {
    let mut xp = [[0.0; LANES]; D];
    for i in 0..D {
        for j in i..D {
            for l in 0..LANES {
                xp[i][l] += f[i][j] * x[j][l];
            }
        }
    }
    xp
}

/// One step of the steady state in every lane: prediction, innovation e = y − x₀, update
/// with the constant gains `g`, Σ e² into `acc`.
#[inline(always)]
fn steady_step_lanes<const D: usize>(
    f: &M<D>,
    g: &[[f64; LANES]; D],
    x: &mut [[f64; LANES]; D],
    y: &[f64; LANES],
    acc: &mut [f64; LANES],
) {
    let xp = predict_lanes(f, x);
    let mut e = [0.0; LANES];
    for l in 0..LANES {
        e[l] = y[l] - xp[0][l];
    }
    for i in 0..D {
        for l in 0..LANES {
            x[i][l] = xp[i][l] + g[i][l] * e[l];
        }
    }
    for l in 0..LANES {
        acc[l] += e[l] * e[l];
    }
}

/// The innovation variances S = P₀₀ + 1 and gains g = P e₀ / S of every lane
/// ([`crate::smooth`]'s `update_covariance`, before the covariance update).
#[inline(always)]
fn gains_lanes<const D: usize>(p: &ML<D>) -> ([f64; LANES], [[f64; LANES]; D]) {
    let mut sv = [0.0; LANES];
    for l in 0..LANES {
        sv[l] = p[0][0][l] + 1.0;
    }
    let mut g = [[0.0; LANES]; D];
    for i in 0..D {
        for l in 0..LANES {
            g[i][l] = p[i][0][l] / sv[l];
        }
    }
    (sv, g)
}

fn lane_matrix<const D: usize>(m: &ML<D>, l: usize) -> M<D> {
    let mut out = [[0.0; D]; D];
    for i in 0..D {
        for j in 0..D {
            out[i][j] = m[i][j][l];
        }
    }
    out
}

/// Defines `$name`, which runs `$generic` in an AVX2 build where the CPU has it (chosen at
/// run time, `$avx`) and otherwise in the baseline build (SSE2 on x86-64). The two builds
/// give bit-identical results: every operation is element-wise across lanes and nothing is
/// fused (Rust never contracts `a * b + c`), so only the vector width differs.
macro_rules! avx2_dispatch {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident / $avx:ident => $generic:ident ($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty
    ) => {
        $(#[$meta])*
        $vis fn $name<const D: usize>($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            if avx2_available() {
                #[allow(unsafe_code)]
                // SAFETY: the AVX2 build only requires the CPU feature AVX2, which
                // `avx2_available` has just detected at run time. Its body is safe Rust.
                unsafe {
                    return $avx::<D>($($arg),*);
                }
            }
            $generic::<D>($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $avx<const D: usize>($($arg: $ty),*) -> $ret {
            $generic::<D>($($arg),*)
        }
    };
}

/// Whether the AVX2 build of the lane filter can run here (checked once, cached by std).
/// Both builds give bit-identical results: every operation is element-wise across lanes
/// and no multiply-add is fused, so only the vector width differs.
#[cfg(target_arch = "x86_64")]
fn avx2_available() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

avx2_dispatch! {
    /// [`kalman_lanes_generic`] in its AVX2 build where the CPU has it, otherwise baseline.
    fn kalman_lanes / kalman_lanes_avx2 => kalman_lanes_generic(
        y: &[[f64; LANES]],
        n_final: [f64; LANES],
        live: [bool; LANES],
        h: f64,
        lambda: [f64; LANES],
        prune: [f64; LANES]
    ) -> [f64; LANES]
}

/// −2 log L of [`crate::smooth`]'s `kalman` (r = 1, σ² concentrated out, no store) for
/// every lane with `live[l]`: lane l filters `y[l]` with λ = `lambda[l]`, pruned by
/// `prune[l]`. Lanes not live, pruned or failed give +∞. All `y[l]` have the same length.
#[inline(always)]
fn kalman_lanes_generic<const D: usize>(
    y: &[[f64; LANES]],
    n_final: [f64; LANES],
    mut live: [bool; LANES],
    h: f64,
    lambda: [f64; LANES],
    prune: [f64; LANES],
) -> [f64; LANES] {
    let mut out = [f64::INFINITY; LANES];
    let (f, q, mut x, mut p) = lane_model::<D>(h, &lambda);
    let mut sum_e2 = [0.0f64; LANES];
    let mut sum_logs = [0.0f64; LANES];
    let mut prod_s = [1.0f64; LANES];
    let mut used = [0usize; LANES];
    let mut seen = [0usize; LANES];
    let mut steady = [false; LANES];
    let mut st_g = [[0.0f64; LANES]; D];
    let mut st_s = [0.0f64; LANES];
    let mut steady_e2 = [0.0f64; LANES];
    let mut steady_steps = [0usize; LANES];
    let mut last_pp: [Option<M<D>>; LANES] = [None; LANES];
    // Σ e²/S and Σ ln S of lane l's steady run, added to its sums (the run then ends)
    macro_rules! flush {
        ($l:expr) => {
            let l = $l;
            if steady[l] {
                sum_e2[l] += steady_e2[l] / st_s[l];
                sum_logs[l] += steady_steps[l] as f64 * st_s[l].ln();
            }
            steady_e2[l] = 0.0;
            steady_steps[l] = 0;
        };
    }
    // The prune test after step k (every PRUNE_CHECK steps, with the Σ ln S fold first):
    // a lane whose lower bound exceeds its `prune` drops out; none left ends the pass.
    macro_rules! prune_test {
        ($k:expr) => {
            if $k % PRUNE_CHECK == PRUNE_CHECK - 1 {
                for l in 0..LANES {
                    log_product_flush(&mut prod_s[l], &mut sum_logs[l]);
                }
                for l in 0..LANES {
                    if !(live[l] && prune[l].is_finite() && n_final[l] >= 2.0) {
                        continue;
                    }
                    let (e2, logs) = if steady[l] {
                        (
                            sum_e2[l] + steady_e2[l] / st_s[l],
                            sum_logs[l] + steady_steps[l] as f64 * st_s[l].ln(),
                        )
                    } else {
                        (sum_e2[l], sum_logs[l])
                    };
                    if beyond_prune(n_final[l], e2, logs, prune[l]) {
                        live[l] = false; // out[l] stays +∞
                    }
                }
                if !live.contains(&true) {
                    return out;
                }
            }
        };
    }
    let n = y.len();
    let mut k = 0;
    while k < n {
        let cov = (0..LANES).any(|l| live[l] && !steady[l]);
        if !cov && k > 0 {
            // Every live lane in the steady state: a tight run of constant-gain steps up to
            // the next prune test or missing sample, the state kept in registers. Lanes not
            // live are updated too (their values are never read).
            let end = (((k / PRUNE_CHECK) + 1) * PRUNE_CHECK).min(n);
            let mut xv = x;
            let mut acc = steady_e2;
            let mut kk = k;
            while kk < end {
                let yk = &y[kk];
                if !(0..LANES).all(|l| !live[l] || yk[l].is_finite()) {
                    break;
                }
                steady_step_lanes(&f, &st_g, &mut xv, yk, &mut acc);
                kk += 1;
            }
            if kk > k {
                x = xv;
                steady_e2 = acc;
                for l in 0..LANES {
                    if live[l] {
                        seen[l] += kk - k;
                        steady_steps[l] += kk - k;
                        used[l] += kk - k;
                    }
                }
                k = kk;
                prune_test!(k - 1);
                continue;
            }
            // step k has a missing sample: the general step below
        }
        let yk = &y[k];
        if k > 0 {
            x = predict_lanes(&f, &x);
            if cov {
                let pn = propagate_lanes(&f, &p, &q);
                for i in 0..D {
                    for j in 0..D {
                        for l in 0..LANES {
                            if !steady[l] {
                                p[i][j][l] = pn[i][j][l];
                            }
                        }
                    }
                }
            }
        }
        // lanes that take this sample, and their innovations
        let mut fin = [false; LANES];
        let mut e = [0.0; LANES];
        for l in 0..LANES {
            fin[l] = live[l] & yk[l].is_finite();
            e[l] = yk[l] - x[0][l];
        }
        if !cov {
            // every live lane in the steady state: constant gain, element-wise across lanes
            for i in 0..D {
                for l in 0..LANES {
                    let u = x[i][l] + st_g[i][l] * e[l];
                    x[i][l] = if fin[l] { u } else { x[i][l] };
                }
            }
            for l in 0..LANES {
                let e2 = steady_e2[l] + e[l] * e[l];
                steady_e2[l] = if fin[l] { e2 } else { steady_e2[l] };
                seen[l] += fin[l] as usize;
                steady_steps[l] += fin[l] as usize;
                used[l] += fin[l] as usize;
            }
        } else {
            // gains and updated covariances of the lanes not in the steady state
            let (sv_c, g_c) = gains_lanes(&p);
            let mut pu: ML<D> = [[[0.0; LANES]; D]; D];
            for i in 0..D {
                for j in i..D {
                    for l in 0..LANES {
                        let a = p[i][j][l] - g_c[i][l] * p[0][j][l];
                        pu[i][j][l] = a;
                        pu[j][i][l] = a;
                    }
                }
            }
            let mut sv = [0.0; LANES];
            for l in 0..LANES {
                sv[l] = if steady[l] { st_s[l] } else { sv_c[l] };
            }
            for i in 0..D {
                for l in 0..LANES {
                    let g = if steady[l] { st_g[i][l] } else { g_c[i][l] };
                    let u = x[i][l] + g * e[l];
                    x[i][l] = if fin[l] { u } else { x[i][l] };
                }
            }
            // the predicted covariances of the lanes whose steady-state test is due
            let mut pp_now: [Option<M<D>>; LANES] = [None; LANES];
            let mut take = [false; LANES];
            for l in 0..LANES {
                take[l] = fin[l] && !steady[l];
                if take[l] && seen[l] % STEADY_CHECK == 0 {
                    pp_now[l] = Some(lane_matrix(&p, l));
                }
            }
            for i in 0..D {
                for j in 0..D {
                    for l in 0..LANES {
                        p[i][j][l] = if take[l] { pu[i][j][l] } else { p[i][j][l] };
                    }
                }
            }
            for l in 0..LANES {
                if !fin[l] {
                    continue;
                }
                if let Some(now) = pp_now[l] {
                    // steady-state test (every STEADY_CHECK steps, as the one-signal filter)
                    if let Some(prev) = &last_pp[l] {
                        if steady_reached(seen[l], &now, prev) {
                            steady[l] = true;
                            for i in 0..D {
                                st_g[i][l] = g_c[i][l];
                            }
                            st_s[l] = sv[l];
                        }
                    }
                    last_pp[l] = Some(now);
                }
                seen[l] += 1;
                if seen[l] > D {
                    if steady[l] {
                        steady_e2[l] += e[l] * e[l];
                        steady_steps[l] += 1;
                    } else {
                        sum_e2[l] += e[l] * e[l] / sv[l];
                        log_product_push(&mut prod_s[l], &mut sum_logs[l], sv[l]);
                    }
                    used[l] += 1;
                }
            }
        }
        // a missing sample ends a lane's steady state
        for l in 0..LANES {
            if live[l] != fin[l] {
                flush!(l);
                steady[l] = false;
                last_pp[l] = None;
            }
        }
        prune_test!(k);
        k += 1;
    }
    for l in 0..LANES {
        if !live[l] {
            continue;
        }
        log_product_flush(&mut prod_s[l], &mut sum_logs[l]);
        flush!(l);
        if let Some((v, _)) = log_likelihood(used[l], sum_e2[l], sum_logs[l]) {
            out[l] = v;
        }
    }
    out
}

/// The data-independent half of a filter pass over `n` samples none of which is missing:
/// the covariance recursion of [`crate::smooth`]'s `kalman` (prior, propagation, update,
/// steady-state test, Σ ln S), which depends on λ and n only. Computed once, it serves every
/// signal filtered with that λ — the grid of the likelihood search is the same for all
/// signals, and signals whose optimum is the smallest λ (no steady state in sight) take the
/// same Brent steps — and a pass is then the data half only.
pub(crate) struct GainTable<const D: usize> {
    /// Gain and innovation variance of every step before the steady state.
    g: Vec<[f64; D]>,
    s: Vec<f64>,
    /// First step of the steady state (`n`: none) and its gain and innovation variance.
    onset: usize,
    g_st: [f64; D],
    s_st: f64,
    /// Σ ln S of the transient steps used, after the fold of each prune test (index
    /// k / PRUNE_CHECK) and after the final fold.
    logs_at: Vec<f64>,
    logs_end: f64,
    /// With [`GainTable::with_covariances`]: the predicted and filtered covariances of every
    /// step up to the steady state's first (included), for the RTS pass.
    cov: Vec<(M<D>, M<D>)>,
}

impl<const D: usize> GainTable<D> {
    /// One table, one λ (the reference for [`gain_tables`]).
    #[cfg(test)]
    pub(crate) fn new(n: usize, h: f64, lambda: f64) -> GainTable<D> {
        GainTable::build(n, h, lambda, false)
    }

    /// [`GainTable::new`] keeping the covariances (for a [`SmootherPlan`]).
    pub(crate) fn with_covariances(n: usize, h: f64, lambda: f64) -> GainTable<D> {
        GainTable::build(n, h, lambda, true)
    }

    fn build(n: usize, h: f64, lambda: f64, keep: bool) -> GainTable<D> {
        let mut t = GainTable::empty(n);
        let (_, p) = prior::<D>();
        t.run(n, h, lambda, keep, 0, (p, None, 0.0, 1.0));
        t
    }

    fn empty(n: usize) -> GainTable<D> {
        // most transients end within a few hundred steps; longer ones grow the vectors
        let cap = n.min(512);
        GainTable {
            g: Vec::with_capacity(cap),
            s: Vec::with_capacity(cap),
            onset: n,
            g_st: [0.0; D],
            s_st: 0.0,
            logs_at: Vec::with_capacity(n / PRUNE_CHECK + 1),
            logs_end: 0.0,
            cov: Vec::new(),
        }
    }

    /// The recursion from step `k0` on, in the state before that step: (the filtered
    /// covariance of step k0 − 1, the predicted covariance of the last steady-state test,
    /// Σ ln S, the running product of S); then the final fold.
    fn run(
        &mut self,
        n: usize,
        h: f64,
        lambda: f64,
        keep: bool,
        k0: usize,
        state: (M<D>, Option<M<D>>, f64, f64),
    ) {
        let t = self;
        let (f, q) = model::<D>(h, lambda);
        let (mut p, mut last_pp, mut sum_logs, mut prod_s) = state;
        for k in k0..n {
            if t.onset == n {
                if k > 0 {
                    p = propagate(&f, &p, &q);
                }
                let pp_now = p;
                let (g, sv) = update_covariance(&mut p);
                let seen = k; // no missing sample: k samples seen before this one
                if seen % STEADY_CHECK == 0 {
                    if let Some(prev) = last_pp {
                        if steady_reached(seen, &pp_now, &prev) {
                            t.onset = k;
                            t.g_st = g;
                            t.s_st = sv;
                        }
                    }
                    last_pp = Some(pp_now);
                }
                if keep {
                    t.cov.push((pp_now, p));
                }
                if t.onset == n {
                    t.g.push(g);
                    t.s.push(sv);
                    if k >= D {
                        log_product_push(&mut prod_s, &mut sum_logs, sv);
                    }
                }
            }
            if k % PRUNE_CHECK == PRUNE_CHECK - 1 {
                log_product_flush(&mut prod_s, &mut sum_logs);
                t.logs_at.push(sum_logs);
            }
            if t.onset < n && prod_s == 1.0 {
                // steady and folded: every later test sees this sum (ln 1 = 0 is all a later
                // fold would add)
                t.logs_at.resize(n / PRUNE_CHECK, sum_logs);
                break;
            }
        }
        log_product_flush(&mut prod_s, &mut sum_logs);
        t.logs_end = sum_logs;
    }
}

avx2_dispatch! {
    /// [`GainTable::new`] for up to [`LANES`] values of λ at once: the covariance recursions run
    /// in SIMD lanes (the operations of [`GainTable::build`], element-wise across lanes, so the
    /// tables are the same bit for bit), each lane's bookkeeping (gains, steady-state test,
    /// Σ ln S) per lane, until every lane is steady or the signal ends.
    pub(crate) fn gain_tables / gain_tables_avx2 => gain_tables_generic(
        n: usize,
        h: f64,
        lambdas: &[f64]
    ) -> Vec<GainTable<D>>
}

#[inline(always)]
fn gain_tables_generic<const D: usize>(n: usize, h: f64, lambdas: &[f64]) -> Vec<GainTable<D>> {
    let k_used = lambdas.len();
    assert!((1..=LANES).contains(&k_used), "1 to {LANES} tables at once");
    let lam: [f64; LANES] = std::array::from_fn(|l| lambdas[l.min(k_used - 1)]);
    let (f, q, _, mut p) = lane_model::<D>(h, &lam);
    let mut tables: Vec<GainTable<D>> = (0..LANES).map(|_| GainTable::empty(n)).collect();
    let mut sum_logs = [0.0f64; LANES];
    let mut prod_s = [1.0f64; LANES];
    let mut last_pp: ML<D> = [[[0.0; LANES]; D]; D];
    let mut have_last = false;
    let mut done = [false; LANES]; // steady and folded: nothing left to record
    for l in k_used..LANES {
        done[l] = true;
    }
    let mut resumed = [false; LANES]; // lanes completed by the scalar recursion
    for k in 0..n {
        if done.iter().all(|&d| d) {
            break;
        }
        let active: [bool; LANES] = std::array::from_fn(|l| l < k_used && tables[l].onset == n);
        if active.iter().filter(|&&a| a).count() <= 2 {
            // one or two transients left (the smallest λ run longest): the rest of each lane
            // in the scalar recursion, from this step's state, rather than 8-wide vectors
            for l in 0..LANES {
                if done[l] {
                    continue;
                }
                let pl = lane_matrix(&p, l);
                let last = have_last.then(|| lane_matrix(&last_pp, l));
                tables[l].run(n, h, lam[l], false, k, (pl, last, sum_logs[l], prod_s[l]));
                resumed[l] = true;
            }
            break;
        }
        if k > 0 {
            p = propagate_lanes(&f, &p, &q);
        }
        let pp_now = p;
        let (sv, g) = gains_lanes(&p);
        let row0 = p[0];
        for i in 0..D {
            for j in i..D {
                for l in 0..LANES {
                    let a = p[i][j][l] - g[i][l] * row0[j][l];
                    p[i][j][l] = a;
                    p[j][i][l] = a;
                }
            }
        }
        let seen = k;
        let mut steady_now = [false; LANES];
        if seen % STEADY_CHECK == 0 {
            if have_last {
                let mut scale = [0.0f64; LANES];
                let mut diff = [0.0f64; LANES];
                for i in 0..D {
                    for j in 0..D {
                        for l in 0..LANES {
                            scale[l] = scale[l].max(pp_now[i][j][l].abs());
                            diff[l] = diff[l].max((pp_now[i][j][l] - last_pp[i][j][l]).abs());
                        }
                    }
                }
                for l in 0..LANES {
                    steady_now[l] = steady_by::<D>(seen, diff[l], scale[l]);
                }
            }
            last_pp = pp_now;
            have_last = true;
        }
        for l in 0..LANES {
            if !active[l] {
                continue;
            }
            let t = &mut tables[l];
            let gl: [f64; D] = std::array::from_fn(|i| g[i][l]);
            if steady_now[l] {
                t.onset = k;
                t.g_st = gl;
                t.s_st = sv[l];
            } else {
                t.g.push(gl);
                t.s.push(sv[l]);
                if k >= D {
                    log_product_push(&mut prod_s[l], &mut sum_logs[l], sv[l]);
                }
            }
        }
        for l in 0..LANES {
            if done[l] {
                continue;
            }
            let t = &mut tables[l];
            if k % PRUNE_CHECK == PRUNE_CHECK - 1 {
                log_product_flush(&mut prod_s[l], &mut sum_logs[l]);
                t.logs_at.push(sum_logs[l]);
            }
            if t.onset < n && prod_s[l] == 1.0 {
                t.logs_at.resize(n / PRUNE_CHECK, sum_logs[l]);
                done[l] = true;
            }
        }
    }
    for l in 0..LANES {
        if !resumed[l] {
            log_product_flush(&mut prod_s[l], &mut sum_logs[l]);
            tables[l].logs_end = sum_logs[l];
        }
    }
    tables.truncate(k_used);
    tables
}

/// The data-independent half of the final smoothing pass (forward filter with its moments,
/// then Rauch–Tung–Striebel) over `n` samples none of which is missing: the filter's
/// [`GainTable`] and the smoother gains C_k = P_k|k Fᵀ P_k+1|k⁻¹ of [`crate::smooth`]'s
/// `rts` (one per step before the steady state, then the steady one). Signals smoothed
/// with the same λ share it (e.g. all those whose optimum is the search's smallest λ).
pub(crate) struct SmootherPlan<const D: usize> {
    gains: GainTable<D>,
    c: Vec<M<D>>,
    c_st: M<D>,
}

impl<const D: usize> SmootherPlan<D> {
    /// `None` where the RTS pass of [`crate::smooth`] fails (a singular predicted covariance).
    pub(crate) fn new(n: usize, h: f64, lambda: f64) -> Option<SmootherPlan<D>> {
        let gains = GainTable::<D>::with_covariances(n, h, lambda);
        let (f, _) = model::<D>(h, lambda);
        let onset = gains.onset;
        let cov = &gains.cov;
        let mut c = Vec::with_capacity(onset.min(n.saturating_sub(1)));
        for k in 0..onset.min(n.saturating_sub(1)) {
            c.push(smoother_gain(&cov[k].1, &cov[k + 1].0, &f)?);
        }
        let c_st = if onset < n.saturating_sub(1) {
            smoother_gain(&cov[onset].1, &cov[onset].0, &f)?
        } else {
            [[0.0; D]; D]
        };
        Some(SmootherPlan { gains, c, c_st })
    }

    /// The smoothed scaled states of the normalised, complete signal `y` and σ̂² — what
    /// `kalman` with a store and `rts` give, bit for bit. Only the filtered states are kept
    /// (n × D values): the backward pass recomputes each prediction F x_k|k with the forward
    /// pass's operations and overwrites the filtered states with the smoothed ones.
    pub(crate) fn apply(&self, y: &[f64], h: f64) -> Option<(Vec<[f64; D]>, f64)> {
        let n = y.len();
        let t = &self.gains;
        let (f, _) = model::<D>(h, 1.0);
        let (mut x, _) = prior::<D>();
        let mut xs = vec![[0.0; D]; n];
        let (mut sum_e2, mut steady_e2) = (0.0f64, 0.0f64);
        for (k, &yk) in y.iter().enumerate() {
            if k > 0 {
                x = predict(&f, &x);
            }
            let e = yk - x[0];
            if k < t.onset {
                let g = &t.g[k];
                for i in 0..D {
                    x[i] += g[i] * e;
                }
                if k >= D {
                    sum_e2 += e * e / t.s[k];
                }
            } else {
                for i in 0..D {
                    x[i] += t.g_st[i] * e;
                }
                steady_e2 += e * e;
            }
            xs[k] = x;
        }
        if t.onset < n {
            sum_e2 += steady_e2 / t.s_st;
        }
        let (_, sigma2) = log_likelihood(n.saturating_sub(D), sum_e2, 0.0)?;
        // xs[k] holds x_k|k until step k of this loop makes it the smoothed state
        for k in (0..n.saturating_sub(1)).rev() {
            let c = if k < t.onset { &self.c[k] } else { &self.c_st };
            let xf = xs[k];
            let xp = predict(&f, &xf);
            let mut d = [0.0; D];
            for i in 0..D {
                d[i] = xs[k + 1][i] - xp[i];
            }
            for i in 0..D {
                let mut acc = xf[i];
                for j in 0..D {
                    acc += c[i][j] * d[j];
                }
                xs[k][i] = acc;
            }
        }
        Some((xs, sigma2))
    }
}

avx2_dispatch! {
    /// [`apply_plans_generic`] in its AVX2 build where the CPU has it, otherwise baseline.
    fn apply_plans / apply_plans_avx2 => apply_plans_generic(
        y: &[[f64; LANES]],
        h: f64,
        plans: [&SmootherPlan<D>; LANES],
        xs: &mut Vec<[[f64; LANES]; D]>
    ) -> [Option<f64>; LANES]
}

/// [`SmootherPlan::apply`] of [`LANES`] complete signals of one length at once, each lane
/// with its own plan: the same smoothed scaled states (into `xs`, its former content
/// dropped: `xs[k][i][l]`) and σ̂² (`None` where `apply` gives `None`), bit for bit — the
/// same operations in the same order, lane by lane. The steps before every lane's steady
/// state go lane by lane; after it, in vectors.
#[inline(always)]
fn apply_plans_generic<const D: usize>(
    y: &[[f64; LANES]],
    h: f64,
    plans: [&SmootherPlan<D>; LANES],
    xs: &mut Vec<[[f64; LANES]; D]>,
) -> [Option<f64>; LANES] {
    let n = y.len();
    let (f, _) = model::<D>(h, 1.0);
    let onset: [usize; LANES] = std::array::from_fn(|l| plans[l].gains.onset);
    let steady_from = onset.iter().copied().max().unwrap_or(0);
    let mut g_st = [[0.0; LANES]; D];
    let mut c_st = [[[0.0; LANES]; D]; D];
    for (l, p) in plans.iter().enumerate() {
        for i in 0..D {
            g_st[i][l] = p.gains.g_st[i];
            for j in 0..D {
                c_st[i][j][l] = p.c_st[i][j];
            }
        }
    }
    let (x0, _) = prior::<D>();
    let mut x = [[0.0; LANES]; D];
    for i in 0..D {
        x[i] = [x0[i]; LANES];
    }
    xs.clear();
    xs.reserve(n);
    let (mut sum_e2, mut steady_e2) = ([0.0f64; LANES], [0.0f64; LANES]);
    for (k, yk) in y.iter().enumerate() {
        if k > 0 && k >= steady_from {
            steady_step_lanes(&f, &g_st, &mut x, yk, &mut steady_e2);
        } else {
            if k > 0 {
                x = predict_lanes(&f, &x);
            }
            for l in 0..LANES {
                let e = yk[l] - x[0][l];
                let t = &plans[l].gains;
                if k < onset[l] {
                    for i in 0..D {
                        x[i][l] += t.g[k][i] * e;
                    }
                    if k >= D {
                        sum_e2[l] += e * e / t.s[k];
                    }
                } else {
                    for i in 0..D {
                        x[i][l] += t.g_st[i] * e;
                    }
                    steady_e2[l] += e * e;
                }
            }
        }
        xs.push(x);
    }
    let sigma2: [Option<f64>; LANES] = std::array::from_fn(|l| {
        let t = &plans[l].gains;
        let mut e2 = sum_e2[l];
        if t.onset < n {
            e2 += steady_e2[l] / t.s_st;
        }
        log_likelihood(n.saturating_sub(D), e2, 0.0).map(|v| v.1)
    });
    // RTS, xs[k] holding x_k|k until this step makes it the smoothed state
    for k in (0..n.saturating_sub(1)).rev() {
        let xf = xs[k];
        let xp = predict_lanes(&f, &xf);
        let mut d = [[0.0; LANES]; D];
        for i in 0..D {
            for l in 0..LANES {
                d[i][l] = xs[k + 1][i][l] - xp[i][l];
            }
        }
        let mut acc = xf;
        if k >= steady_from {
            for i in 0..D {
                for j in 0..D {
                    for l in 0..LANES {
                        acc[i][l] += c_st[i][j][l] * d[j][l];
                    }
                }
            }
        } else {
            for (l, p) in plans.iter().enumerate() {
                let c = if k < onset[l] { &p.c[k] } else { &p.c_st };
                for i in 0..D {
                    for j in 0..D {
                        acc[i][l] += c[i][j] * d[j][l];
                    }
                }
            }
        }
        xs[k] = acc;
    }
    sigma2
}

avx2_dispatch! {
    /// [`kalman_tabled_generic`] in its AVX2 build where the CPU has it, otherwise baseline.
    fn kalman_tabled / kalman_tabled_avx2 => kalman_tabled_generic(
        y: &[[f64; LANES]],
        live: [bool; LANES],
        h: f64,
        tables: [&GainTable<D>; LANES],
        prune: [f64; LANES]
    ) -> [f64; LANES]
}

/// [`kalman_lanes_generic`] for lanes without a missing sample, the covariance half read
/// from each lane's [`GainTable`] (built for that lane's λ and `y.len()` samples): the
/// same −2 log L, bit for bit, from the data half alone.
#[inline(always)]
fn kalman_tabled_generic<const D: usize>(
    y: &[[f64; LANES]],
    mut live: [bool; LANES],
    h: f64,
    tables: [&GainTable<D>; LANES],
    prune: [f64; LANES],
) -> [f64; LANES] {
    let n = y.len();
    let mut out = [f64::INFINITY; LANES];
    let (f, _) = model::<D>(h, 1.0);
    let n_final = n.saturating_sub(D) as f64;
    let onset: [usize; LANES] = std::array::from_fn(|l| tables[l].onset);
    let mut g_st = [[0.0; LANES]; D];
    let mut s_st = [0.0; LANES];
    for l in 0..LANES {
        for i in 0..D {
            g_st[i][l] = tables[l].g_st[i];
        }
        s_st[l] = tables[l].s_st;
    }
    let (x0, _) = prior::<D>();
    let mut x = [[0.0; LANES]; D];
    for i in 0..D {
        x[i] = [x0[i]; LANES];
    }
    let mut sum_e2 = [0.0f64; LANES];
    let mut steady_e2 = [0.0f64; LANES];
    macro_rules! prune_test {
        ($k:expr) => {
            let k = $k;
            if k % PRUNE_CHECK == PRUNE_CHECK - 1 {
                for l in 0..LANES {
                    if !(live[l] && prune[l].is_finite() && n_final >= 2.0) {
                        continue;
                    }
                    let logs = tables[l].logs_at[k / PRUNE_CHECK];
                    let (e2, logs) = if k >= onset[l] {
                        (
                            sum_e2[l] + steady_e2[l] / s_st[l],
                            logs + (k + 1 - onset[l]) as f64 * s_st[l].ln(),
                        )
                    } else {
                        (sum_e2[l], logs)
                    };
                    if beyond_prune(n_final, e2, logs, prune[l]) {
                        live[l] = false; // out[l] stays +∞
                    }
                }
                if !live.contains(&true) {
                    return out;
                }
            }
        };
    }
    let mut k = 0;
    while k < n {
        let steady = (0..LANES).all(|l| !live[l] || k >= onset[l]);
        if steady && k > 0 {
            // every live lane in the steady state: constant gains up to the next prune test
            let end = (((k / PRUNE_CHECK) + 1) * PRUNE_CHECK).min(n);
            let mut xv = x;
            let mut acc = steady_e2;
            for yk in &y[k..end] {
                steady_step_lanes(&f, &g_st, &mut xv, yk, &mut acc);
            }
            x = xv;
            steady_e2 = acc;
            k = end;
            prune_test!(k - 1);
            continue;
        }
        if k > 0 {
            x = predict_lanes(&f, &x);
        }
        let yk = &y[k];
        for l in 0..LANES {
            let e = yk[l] - x[0][l];
            let t = tables[l];
            let (g, in_transient) = if k < onset[l] {
                (&t.g[k], true)
            } else {
                (&t.g_st, false)
            };
            for i in 0..D {
                x[i][l] += g[i] * e;
            }
            if k >= D && live[l] {
                if in_transient {
                    sum_e2[l] += e * e / t.s[k];
                } else {
                    steady_e2[l] += e * e;
                }
            }
        }
        prune_test!(k);
        k += 1;
    }
    for l in 0..LANES {
        if !live[l] {
            continue;
        }
        let t = tables[l];
        let mut sum_logs = t.logs_end;
        if onset[l] < n {
            sum_e2[l] += steady_e2[l] / s_st[l];
            sum_logs += (n - onset[l]) as f64 * s_st[l].ln();
        }
        if let Some((v, _)) = log_likelihood(n.saturating_sub(D), sum_e2[l], sum_logs) {
            out[l] = v;
        }
    }
    out
}

/// Lane inputs of a group of at most [`LANES`] equally long signals: the samples
/// interleaved (`y[k][l]`, sample k of lane l; unused lanes hold NaN, i.e. no data), the
/// number of innovations each pass uses, and which lanes hold a signal.
#[allow(clippy::type_complexity)]
fn lanes_of<const D: usize>(ys: &[&[f64]]) -> (Vec<[f64; LANES]>, [f64; LANES], [bool; LANES]) {
    assert!(
        (1..=LANES).contains(&ys.len()),
        "1 to {LANES} signals a group"
    );
    let n = ys[0].len();
    let mut y = vec![[f64::NAN; LANES]; n];
    let mut n_final = [0.0; LANES];
    let mut active = [false; LANES];
    for (l, s) in ys.iter().enumerate() {
        for (yk, v) in y.iter_mut().zip(s.iter()) {
            yk[l] = *v;
        }
        n_final[l] = s.iter().filter(|v| v.is_finite()).count().saturating_sub(D) as f64;
        active[l] = true;
    }
    (y, n_final, active)
}

/// The grid stage of [`crate::smooth`]'s `search` for up to [`LANES`] signals at once: the
/// best grid point (log₁₀ λ, −2 log L) of each, every pass pruned lane by lane by that
/// lane's best value so far.
fn grid_lanes<const D: usize>(
    ys: &[&[f64]],
    h: f64,
    lo: f64,
    hi: f64,
    tables: Option<&[GainTable<D>]>,
) -> Vec<(f64, f64)> {
    let (y, n_final, active) = lanes_of::<D>(ys);
    let mut best = [(hi, f64::INFINITY); LANES];
    for i in (0..=GRID_STEPS).rev() {
        let ll = grid_point(lo, hi, i);
        let prune = std::array::from_fn(|l| best[l].1);
        let v = match tables {
            Some(t) => kalman_tabled::<D>(&y, active, h, [&t[i]; LANES], prune),
            None => kalman_lanes::<D>(&y, n_final, active, h, [10f64.powf(ll); LANES], prune),
        };
        for l in 0..ys.len() {
            if v[l] < best[l].1 {
                best[l] = (ll, v[l]);
            }
        }
    }
    best[..ys.len()].to_vec()
}

/// The [`GainTable`]s of the grid points of the search (index i: log₁₀ λ = lo + (hi − lo)
/// i / GRID_STEPS) for signals of `n` samples without a missing one.
fn grid_tables<const D: usize>(n: usize, h: f64, lo: f64, hi: f64) -> Vec<GainTable<D>> {
    let lambdas: Vec<f64> = (0..=GRID_STEPS)
        .map(|i| 10f64.powf(grid_point(lo, hi, i)))
        .collect();
    lambdas
        .par_chunks(LANES)
        .flat_map_iter(|c| gain_tables::<D>(n, h, c))
        .collect()
}

/// The Brent stage of [`crate::smooth`]'s `search` for up to [`LANES`] signals at once, each
/// from its best grid point `best[l]`: every lane takes its own Brent steps, the passes of
/// one step of all lanes run together, and a lane that has converged is masked out.
fn brent_lanes<const D: usize>(
    ys: &[&[f64]],
    best: &[(f64, f64)],
    h: f64,
    lo: f64,
    hi: f64,
    complete: bool,
) -> Vec<f64> {
    let (y, n_final, _) = lanes_of::<D>(ys);
    let w = (hi - lo) / GRID_STEPS as f64;
    let mut searches: Vec<Brent> = best
        .iter()
        .map(|&b| Brent::new((b.0 - w).max(lo), (b.0 + w).min(hi), b, SEARCH_TOL))
        .collect();
    loop {
        let mut live = [false; LANES];
        let mut lambda = [1.0; LANES];
        for (l, s) in searches.iter_mut().enumerate() {
            if let Some(u) = s.next_point() {
                live[l] = true;
                lambda[l] = 10f64.powf(u);
            }
        }
        let Some(first) = (0..LANES).find(|&l| live[l]) else {
            break;
        };
        // lanes without a point filter with a live lane's λ (their results are not used)
        for l in 0..LANES {
            if !live[l] {
                lambda[l] = lambda[first];
            }
        }
        let v = if complete {
            // no missing sample: one gain table per distinct λ of this step
            let mut distinct: Vec<f64> = Vec::with_capacity(LANES);
            for &lam in &lambda {
                if !distinct.contains(&lam) {
                    distinct.push(lam);
                }
            }
            let tables: Vec<(f64, GainTable<D>)> = distinct
                .iter()
                .copied()
                .zip(gain_tables::<D>(y.len(), h, &distinct))
                .collect();
            let pick = |l: usize| {
                let t = tables.iter().find(|t| t.0 == lambda[l]);
                &t.expect("a table for every λ of the step").1
            };
            let refs: [&GainTable<D>; LANES] = std::array::from_fn(pick);
            kalman_tabled::<D>(&y, live, h, refs, [f64::INFINITY; LANES])
        } else {
            kalman_lanes::<D>(&y, n_final, live, h, lambda, [f64::INFINITY; LANES])
        };
        for (l, s) in searches.iter_mut().enumerate() {
            if live[l] {
                s.tell(v[l]);
            }
        }
    }
    searches.iter().map(|s| s.x).collect()
}

/// A normalised signal waiting for its search: (index in the caller's list, y, y0, scale).
type Pending = (usize, Vec<f64>, f64, f64);

/// Groups of at most [`LANES`] consecutive entries of `items` of the same `class`.
fn groups_by<T, C: PartialEq>(items: &[T], class: impl Fn(T) -> C) -> Vec<&[T]>
where
    T: Copy,
{
    let mut groups = Vec::new();
    let mut rest = items;
    while let Some(&first) = rest.first() {
        let c = class(first);
        let same = rest
            .iter()
            .take(LANES)
            .take_while(|&&p| class(p) == c)
            .count();
        let (g, r) = rest.split_at(same);
        groups.push(g);
        rest = r;
    }
    groups
}

fn smooth_splines_d<const D: usize>(
    signals: &(impl Signals + ?Sized),
    dt: f64,
    settings: &SplineSettings,
    sink: &impl Sink,
) {
    // the signals that need the search, normalised, in order of length
    let mut pending: Vec<Pending> = Vec::new();
    let mut buf = Vec::new();
    for i in 0..signals.count() {
        let s = signals.get(i, &mut buf);
        match trivial(s, dt) {
            Trivial::Done(r) => sink.put(i, r),
            Trivial::Smooth => match normalise(s) {
                Some((y, y0, scale)) => pending.push((i, y, y0, scale)),
                None => sink.put(i, None),
            },
        }
    }
    // complete signals (no missing sample) apart: their passes read shared gain tables
    let complete: Vec<bool> = pending
        .iter()
        .map(|p| p.1.iter().all(|v| v.is_finite()))
        .collect();
    let class = |k: usize| (pending[k].1.len(), complete[k]);
    let [lo, hi] = settings.log_lambda_range;
    // (pending entry, log₁₀ λ)
    let chosen: Vec<(usize, f64)> = match settings.log_lambda {
        Some(v) => (0..pending.len()).map(|k| (k, v)).collect(),
        None => {
            let mut idx: Vec<usize> = (0..pending.len()).collect();
            idx.sort_by_key(|&k| class(k));
            // the grid tables of every length that has complete signals
            let mut lengths: Vec<usize> = idx
                .iter()
                .filter(|&&k| complete[k])
                .map(|&k| pending[k].1.len())
                .collect();
            lengths.dedup();
            let tables: Vec<(usize, Vec<GainTable<D>>)> = lengths
                .par_iter()
                .map(|&n| (n, grid_tables::<D>(n, dt, lo, hi)))
                .collect();
            let tables_of = |k: usize| {
                let n = pending[k].1.len();
                complete[k]
                    .then(|| tables.iter().find(|t| t.0 == n).map(|t| t.1.as_slice()))
                    .flatten()
            };
            // 1. the grid, 4 signals a group
            let mut best = vec![(0.0, 0.0); pending.len()];
            let found: Vec<(usize, (f64, f64))> = groups_by(&idx, class)
                .par_iter()
                .flat_map_iter(|g| {
                    let ys: Vec<&[f64]> = g.iter().map(|&k| pending[k].1.as_slice()).collect();
                    let b = grid_lanes::<D>(&ys, dt, lo, hi, tables_of(g[0]));
                    g.iter().copied().zip(b).collect::<Vec<_>>()
                })
                .collect();
            for (k, b) in found {
                best[k] = b;
            }
            // 2. Brent, the signals regrouped by their best grid point: signals whose
            // searches start alike take alike steps, and their passes alike time (a signal
            // whose optimum is the smallest λ has no steady state to reach), so few lanes
            // wait for others
            let mut order = idx;
            order.sort_by(|&a, &b| {
                class(a)
                    .cmp(&class(b))
                    .then(best[a].0.total_cmp(&best[b].0))
            });
            groups_by(&order, class)
                .par_iter()
                .flat_map_iter(|g| {
                    let ys: Vec<&[f64]> = g.iter().map(|&k| pending[k].1.as_slice()).collect();
                    let bs: Vec<(f64, f64)> = g.iter().map(|&k| best[k]).collect();
                    let lls = brent_lanes::<D>(&ys, &bs, dt, lo, hi, complete[g[0]]);
                    g.iter().copied().zip(lls).collect::<Vec<_>>()
                })
                .collect()
        }
    };
    // 3. the final passes: complete signals through a plan (shared by those of the same
    // length and λ), the others through the one-signal pass
    let used_ll = |ll: f64| ll - settings.smoothing_factor.log10();
    let mut finals = chosen;
    finals.sort_by(|a, b| {
        class(a.0)
            .cmp(&class(b.0))
            .then(used_ll(a.1).total_cmp(&used_ll(b.1)))
    });
    // complete signals in groups of one length (their runs of one λ consecutive), each group
    // with the plans of its own λ only, so that few plans are alive at a time
    let planned: Vec<usize> = finals
        .iter()
        .map(|f| f.0)
        .filter(|&k| complete[k])
        .collect();
    let ll_of: std::collections::HashMap<usize, f64> = finals.iter().copied().collect();
    // buffers of the lanes' smoothed states, reused from group to group (of any length)
    let states: Mutex<Vec<Vec<[[f64; LANES]; D]>>> = Mutex::new(Vec::new());
    groups_by(&planned, |k| pending[k].1.len())
        .par_iter()
        .for_each(|g| {
            let n = pending[g[0]].1.len();
            // one plan per distinct λ of the group, in the group's (λ-sorted) order
            let mut plans: Vec<(u64, Option<SmootherPlan<D>>)> = Vec::new();
            let mut which = Vec::with_capacity(g.len());
            for &k in g.iter() {
                let ll = used_ll(ll_of[&k]);
                if plans.last().is_none_or(|p| p.0 != ll.to_bits()) {
                    plans.push((ll.to_bits(), SmootherPlan::<D>::new(n, dt, 10f64.powf(ll))));
                }
                which.push(plans.len() - 1);
            }
            let all_planned = plans.iter().all(|p| p.1.is_some());
            // lanes for groups that fill at least half of them
            if !all_planned || 2 * g.len() < LANES {
                for (&k, &w) in g.iter().zip(&which) {
                    let (i, y, y0, scale) = &pending[k];
                    let ll = used_ll(ll_of[&k]);
                    let r = plans[w]
                        .1
                        .as_ref()
                        .and_then(|p| p.apply(y, dt))
                        .map(|(xs, s2)| smoothed_from(&xs, s2, *y0, *scale, dt, ll));
                    sink.put(*i, r);
                }
                return;
            }
            let ys: Vec<&[f64]> = g.iter().map(|&k| pending[k].1.as_slice()).collect();
            let (mut y, _, _) = lanes_of::<D>(&ys);
            // lanes beyond the group repeat its first signal (their results are unused)
            for yk in &mut y {
                for l in g.len()..LANES {
                    yk[l] = yk[0];
                }
            }
            let lane_plans: [&SmootherPlan<D>; LANES] = std::array::from_fn(|l| {
                let w = which[l.min(g.len() - 1)];
                plans[w].1.as_ref().expect("every plan of the group exists")
            });
            // the states' buffer of an earlier group if one is free (n × D × LANES values)
            let mut xs = states
                .lock()
                .ok()
                .and_then(|mut p| p.pop())
                .unwrap_or_default();
            let sigma2 = apply_plans::<D>(&y, dt, lane_plans, &mut xs);
            for (l, &k) in g.iter().enumerate() {
                let (i, _, y0, scale) = &pending[k];
                let log_lambda = used_ll(ll_of[&k]);
                match sigma2[l] {
                    Some(sigma2) => {
                        let u = Unscale {
                            sigma2,
                            y0: *y0,
                            scale: *scale,
                            dt,
                            log_lambda,
                        };
                        sink.put_lane(*i, &xs, l, &u)
                    }
                    None => sink.put(*i, None),
                }
            }
            if let Ok(mut p) = states.lock() {
                p.push(xs);
            }
        });
    // signals with a missing sample: the one-signal pass
    finals
        .par_iter()
        .filter(|f| !complete[f.0])
        .for_each(|&(k, ll0)| {
            let (i, y, y0, scale) = &pending[k];
            sink.put(*i, finish::<D>(y, *y0, *scale, dt, ll0, settings));
        });
}

/// The signals [`smooth_splines_d`] smooths: `count` of them, signal i as `get(i, buf)`.
trait Signals: Sync {
    fn count(&self) -> usize;
    /// Signal i, borrowed, or copied into `buf` (its former content dropped).
    fn get<'a>(&'a self, i: usize, buf: &'a mut Vec<f64>) -> &'a [f64];
}

impl Signals for [&[f64]] {
    fn count(&self) -> usize {
        self.len()
    }

    fn get<'a>(&'a self, i: usize, _: &'a mut Vec<f64>) -> &'a [f64] {
        self[i]
    }
}

/// The columns of frame-major tables (`width` columns each) as signals: column c of table
/// b is signal b·width + c.
struct TableColumns<'a> {
    tables: &'a [&'a [f64]],
    width: usize,
}

impl Signals for TableColumns<'_> {
    fn count(&self) -> usize {
        self.tables.len() * self.width
    }

    fn get<'a>(&'a self, i: usize, buf: &'a mut Vec<f64>) -> &'a [f64] {
        let (t, c) = (self.tables[i / self.width], i % self.width);
        buf.clear();
        buf.extend(t.iter().skip(c).step_by(self.width));
        buf
    }
}

/// How lane results go back to signal units ([`crate::smooth::unscaled`]).
struct Unscale {
    sigma2: f64,
    y0: f64,
    scale: f64,
    dt: f64,
    log_lambda: f64,
}

/// Where [`smooth_splines_d`] puts each signal's result (from any thread, once a signal).
trait Sink: Sync {
    /// Signal i's result (`None` where [`smooth_spline`](crate::smooth_spline) gives `None`).
    fn put(&self, i: usize, r: Option<Smoothed>);
    /// Signal i's result as lane `l` of the smoothed scaled states `xs` (`xs[k][j][l]`).
    fn put_lane<const D: usize>(&self, i: usize, xs: &[[[f64; LANES]; D]], l: usize, u: &Unscale);
}

/// [`Sink`] of [`smooth_splines`]: one [`Smoothed`] a signal.
struct Results(Vec<OnceLock<Option<Smoothed>>>);

impl Sink for Results {
    fn put(&self, i: usize, r: Option<Smoothed>) {
        let _ = self.0[i].set(r);
    }

    fn put_lane<const D: usize>(&self, i: usize, xs: &[[[f64; LANES]; D]], l: usize, u: &Unscale) {
        let r = smoothed_from_lane(xs, l, u.sigma2, u.y0, u.scale, u.dt, u.log_lambda);
        let _ = self.0[i].set(Some(r));
    }
}

/// One frame-major table of smoothed columns ([`smooth_table_columns`]): sample k of column
/// c at `k · width + c` in each array (NaN in a column whose smoothing gave `None`).
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothedTable {
    /// Smoothed values.
    pub value: Vec<f64>,
    /// First derivatives (per second).
    pub rate: Vec<f64>,
    /// Second derivatives (per second squared).
    pub accel: Vec<f64>,
}

/// The likelihood fit of one smoothed column ([`Smoothed::log_lambda`],
/// [`Smoothed::noise_sd`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelFit {
    /// log₁₀(q/r) used.
    pub log_lambda: f64,
    /// Estimated noise standard deviation √r (signal units).
    pub noise_sd: f64,
}

/// [`Sink`] of [`smooth_table_columns`]: each result written into its column of its table
/// (one table at a time under its lock), its fit kept.
struct Tables {
    width: usize,
    tables: Vec<Mutex<SmoothedTable>>,
    fits: Vec<OnceLock<Option<ChannelFit>>>,
}

impl Tables {
    /// Writes column i from `sample(k)` = (value, rate, accel) of sample k.
    fn write(&self, i: usize, n: usize, sample: impl Fn(usize) -> [f64; 3], fit: ChannelFit) {
        let (w, c) = (self.width, i % self.width);
        let mut guard = self.tables[i / w]
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let t = &mut *guard;
        debug_assert_eq!(
            n * w,
            t.value.len(),
            "a column's length is the table's rows"
        );
        for k in 0..n {
            let [v, r, a] = sample(k);
            t.value[k * w + c] = v;
            t.rate[k * w + c] = r;
            t.accel[k * w + c] = a;
        }
        drop(guard);
        let _ = self.fits[i].set(Some(fit));
    }
}

impl Sink for Tables {
    fn put(&self, i: usize, r: Option<Smoothed>) {
        match r {
            Some(s) => {
                let fit = ChannelFit {
                    log_lambda: s.log_lambda,
                    noise_sd: s.noise_sd,
                };
                self.write(
                    i,
                    s.value.len(),
                    |k| [s.value[k], s.rate[k], s.accel[k]],
                    fit,
                )
            }
            None => {
                let _ = self.fits[i].set(None);
            }
        }
    }

    fn put_lane<const D: usize>(&self, i: usize, xs: &[[[f64; LANES]; D]], l: usize, u: &Unscale) {
        let fit = ChannelFit {
            log_lambda: u.log_lambda,
            noise_sd: noise_sd(u.scale, u.sigma2),
        };
        let sample = |k: usize| {
            let x = &xs[k];
            unscaled([x[0][l], x[1][l], x[2][l]], u.y0, u.scale, u.dt)
        };
        self.write(i, xs.len(), sample, fit)
    }
}

/// Smooths every signal of `signals` (step `dt`, s) as [`smooth_spline`](crate::smooth_spline)
/// does, with identical results, the likelihood searches of up to [`LANES`] signals of
/// the same length run together in SIMD lanes and the groups in parallel (rayon).
/// `result[i]` is `None` where `smooth_spline` gives `None`.
pub fn smooth_splines(
    signals: &[&[f64]],
    dt: f64,
    settings: &SplineSettings,
) -> Vec<Option<Smoothed>> {
    let out = Results((0..signals.len()).map(|_| OnceLock::new()).collect());
    smooth_by_order(signals, dt, settings, &out);
    out.0
        .into_iter()
        .map(|r| r.into_inner().flatten())
        .collect()
}

/// [`smooth_splines`] of the columns of frame-major tables (`width` columns each; table b
/// has `tables[b].len() / width` rows), the results written straight into frame-major
/// tables of the same shape — no per-channel vectors of the results, no copy to interleave
/// them. Column c of table b gets what `smooth_splines` gives for that column, bit for bit
/// (NaN where it gives `None`); `fits[c]` of table b its λ and noise level (`None` there).
///
/// # Panics
/// If a table's length is not a multiple of `width` (`width` 0 with a non-empty table).
pub fn smooth_table_columns(
    tables: &[&[f64]],
    width: usize,
    dt: f64,
    settings: &SplineSettings,
) -> Vec<(SmoothedTable, Vec<Option<ChannelFit>>)> {
    assert!(
        tables.iter().all(|t| if width == 0 {
            t.is_empty()
        } else {
            t.len() % width == 0
        }),
        "every table holds whole rows of {width} columns"
    );
    let out = Tables {
        width,
        tables: tables
            .iter()
            .map(|t| {
                Mutex::new(SmoothedTable {
                    value: vec![f64::NAN; t.len()],
                    rate: vec![f64::NAN; t.len()],
                    accel: vec![f64::NAN; t.len()],
                })
            })
            .collect(),
        fits: (0..tables.len() * width).map(|_| OnceLock::new()).collect(),
    };
    smooth_by_order(&TableColumns { tables, width }, dt, settings, &out);
    let mut fits = out.fits.into_iter().map(|f| f.into_inner().flatten());
    out.tables
        .into_iter()
        .map(|t| {
            let t = t
                .into_inner()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            (t, fits.by_ref().take(width).collect())
        })
        .collect()
}

/// [`smooth_splines_d`] of the order of `settings`.
fn smooth_by_order(
    signals: &(impl Signals + ?Sized),
    dt: f64,
    settings: &SplineSettings,
    sink: &impl Sink,
) {
    match settings.order {
        4 => smooth_splines_d::<4>(signals, dt, settings, sink),
        5 => smooth_splines_d::<5>(signals, dt, settings, sink),
        6 => smooth_splines_d::<6>(signals, dt, settings, sink),
        7 => smooth_splines_d::<7>(signals, dt, settings, sink),
        _ => smooth_splines_d::<3>(signals, dt, settings, sink),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::smooth::tests::normals;
    use crate::smooth_spline;

    fn signal(n: usize, seed: u64, freq: f64, noise: f64) -> Vec<f64> {
        let e = normals(n, seed);
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                0.2 * (2.0 * std::f64::consts::PI * freq * t).sin() + 0.05 * t + noise * e[k]
            })
            .collect()
    }

    fn assert_same(a: &Option<Smoothed>, b: &Option<Smoothed>, what: &str) {
        match (a, b) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                assert_eq!(a.log_lambda.to_bits(), b.log_lambda.to_bits(), "{what}: λ");
                assert_eq!(a.noise_sd.to_bits(), b.noise_sd.to_bits(), "{what}: σ");
                for (u, v) in [
                    (&a.value, &b.value),
                    (&a.rate, &b.rate),
                    (&a.accel, &b.accel),
                ] {
                    assert_eq!(u.len(), v.len());
                    for (k, (x, y)) in u.iter().zip(v).enumerate() {
                        assert_eq!(x.to_bits(), y.to_bits(), "{what}: sample {k}: {x} vs {y}");
                    }
                }
            }
            _ => panic!("{what}: one result is None, the other not"),
        }
    }

    #[test]
    fn long_complete_signals_smoothed_in_lanes_give_what_one_at_a_time_gives_bit_for_bit() {
        // 11 long signals of one length (a full group of lanes and a partial one, each its
        // own λ, steady well before the end): the final pass runs in lanes
        let sig: Vec<Vec<f64>> = (0..11)
            .map(|i| {
                signal(
                    6000,
                    40 + i,
                    0.4 + 0.2 * i as f64,
                    1e-3 * (1 + i % 4) as f64,
                )
            })
            .collect();
        let refs: Vec<&[f64]> = sig.iter().map(|v| v.as_slice()).collect();
        let st = SplineSettings::default();
        let many = smooth_splines(&refs, 0.01, &st);
        for (i, y) in refs.iter().enumerate() {
            assert_same(
                &many[i],
                &smooth_spline(y, 0.01, &st),
                &format!("signal {i}"),
            );
        }
        let n = refs[0].len();
        let plan = SmootherPlan::<5>::new(
            n,
            0.01,
            10f64.powf(many[0].as_ref().expect("smoothed").log_lambda),
        )
        .expect("plan");
        assert!(plan.gains.onset < n, "a steady state is reached");
    }

    #[test]
    fn many_signals_give_what_one_at_a_time_gives_bit_for_bit() {
        // mixed lengths, noise levels, gaps, a constant and a too-short signal, 14 signals
        // (groups of 4 and partial ones), m = 3 and 5
        let mut sig: Vec<Vec<f64>> = (0..8)
            .map(|i| signal(700, 11 + i, 0.5 + 0.3 * i as f64, 1e-3 * (1 + i % 3) as f64))
            .collect();
        for v in &mut sig[2][100..108] {
            *v = f64::NAN;
        }
        sig[5][0] = f64::NAN;
        sig.push(vec![0.7; 700]);
        sig.push(vec![1.0, f64::NAN, 2.0, 3.0]);
        sig.push(signal(333, 99, 1.1, 2e-3));
        sig.push(signal(333, 98, 0.7, 1e-4));
        // noise about a constant: the optimum is the smallest λ of the range, whose filter
        // has no steady state (the shared plan of the final pass without a steady part)
        for seed in [5, 6, 7] {
            sig.push(normals(3000, seed).iter().map(|e| 0.3 + 1e-3 * e).collect());
        }
        let refs: Vec<&[f64]> = sig.iter().map(|v| v.as_slice()).collect();
        for order in [3, 5] {
            let st = SplineSettings {
                order,
                ..Default::default()
            };
            let many = smooth_splines(&refs, 0.01, &st);
            assert_eq!(many.len(), refs.len());
            let lo = st.log_lambda_range[0];
            // (seeds 6 and 7 have it; the likelihood of seed 5 peaks inside the range)
            let at_lo = (11..14)
                .filter(|&i| many[i].as_ref().is_some_and(|r| r.log_lambda == lo))
                .count();
            assert!(
                at_lo >= 2,
                "order {order}: {at_lo} noise signals at the smallest λ"
            );
            for (i, s) in refs.iter().enumerate() {
                let one = smooth_spline(s, 0.01, &st);
                assert_same(&many[i], &one, &format!("order {order}, signal {i}"));
            }
        }
    }

    #[test]
    fn tables_built_in_lanes_equal_tables_built_one_at_a_time() {
        // λ from no steady state in the signal to an immediate one, some repeated, 1 to 8 at once
        let lambdas = [1e-4, 1e3, 1e9, 1e12, 1e12, 1e20, 3.7e7, 1e40];
        for n in [40, 700, 3000] {
            for k in [1, 3, 8] {
                let many = gain_tables::<5>(n, 0.01, &lambdas[..k]);
                for (l, t) in many.iter().enumerate() {
                    let one = GainTable::<5>::new(n, 0.01, lambdas[l]);
                    let what = format!("n {n}, λ {}", lambdas[l]);
                    assert_eq!(t.onset, one.onset, "{what}: onset");
                    assert_eq!(t.g, one.g, "{what}: gains");
                    assert_eq!(t.s, one.s, "{what}: S");
                    assert_eq!(t.g_st, one.g_st, "{what}: steady gain");
                    assert_eq!(t.s_st.to_bits(), one.s_st.to_bits(), "{what}: steady S");
                    assert_eq!(t.logs_at, one.logs_at, "{what}: Σ ln S at the tests");
                    assert_eq!(t.logs_end.to_bits(), one.logs_end.to_bits(), "{what}");
                }
            }
        }
    }

    #[test]
    fn the_held_steady_gain_is_the_limit_of_the_recursion() {
        // the recursion run without the steady-state test, 20000 steps (its limit), against
        // the gain the table holds from its onset on, for D = 3 and 5 over the λ a search
        // meets: within 5e-8 (measured: 1.6e-8 at D = 5, λ = 1e3, where the recursion
        // converges slowest; 1e-10 and less from λ = 1e10 on)
        fn limit<const D: usize>(lambda: f64) -> ([f64; D], f64) {
            let (f, q) = model::<D>(0.01, lambda);
            let (_, mut p) = prior::<D>();
            let mut last = ([0.0; D], 0.0);
            for k in 0..20_000 {
                if k > 0 {
                    p = propagate(&f, &p, &q);
                }
                last = update_covariance(&mut p);
            }
            last
        }
        fn check<const D: usize>(lambda: f64) {
            let t = GainTable::<D>::new(20_000, 0.01, lambda);
            assert!(t.onset < 20_000, "D {D}, λ {lambda}: no steady state");
            let (g, s) = limit::<D>(lambda);
            let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
            assert!(
                rel(t.s_st, s) < 5e-8,
                "D {D}, λ {lambda}: S {} vs {s}",
                t.s_st
            );
            for i in 0..D {
                assert!(
                    rel(t.g_st[i], g[i]) < 5e-8,
                    "D {D}, λ {lambda}: gain {i} {} vs {}",
                    t.g_st[i],
                    g[i]
                );
            }
        }
        for lambda in [1e3, 1e7, 1e9, 1e10, 1e12, 1e15, 1e20] {
            check::<3>(lambda);
            check::<5>(lambda);
        }
    }

    #[test]
    fn a_fixed_lambda_skips_the_search_and_matches_too() {
        let sig: Vec<Vec<f64>> = (0..5).map(|i| signal(400, 3 + i, 1.0, 1e-3)).collect();
        let refs: Vec<&[f64]> = sig.iter().map(|v| v.as_slice()).collect();
        let st = SplineSettings {
            order: 5,
            log_lambda: Some(11.0),
            ..Default::default()
        };
        let many = smooth_splines(&refs, 0.01, &st);
        for (i, s) in refs.iter().enumerate() {
            assert_same(
                &many[i],
                &smooth_spline(s, 0.01, &st),
                &format!("signal {i}"),
            );
        }
    }

    #[test]
    fn table_columns_are_smoothed_into_their_tables_as_one_at_a_time_bit_for_bit() {
        // two tables of 9 columns: complete columns (lanes, several λ), one with a gap
        // (the one-signal pass), a constant one, one too short to smooth (None: NaN)
        let width = 9;
        let table = |rows: usize, seed: u64| -> Vec<f64> {
            let cols: Vec<Vec<f64>> = (0..width)
                .map(|c| match c {
                    6 => {
                        let mut y = signal(rows, seed + 6, 0.7, 2e-3);
                        y[rows / 3..rows / 3 + 7].fill(f64::NAN);
                        y
                    }
                    7 => vec![0.25; rows],
                    8 => (0..rows)
                        .map(|k| if k < 4 { k as f64 } else { f64::NAN })
                        .collect(),
                    _ => signal(
                        rows,
                        seed + c as u64,
                        0.3 + 0.25 * c as f64,
                        1e-3 * (1 + c % 3) as f64,
                    ),
                })
                .collect();
            (0..rows * width)
                .map(|e| cols[e % width][e / width])
                .collect()
        };
        let (a, b) = (table(3000, 70), table(400, 90));
        let st = SplineSettings::default();
        let out = smooth_table_columns(&[&a, &b], width, 0.01, &st);
        assert_eq!(out.len(), 2);
        for ((t, fits), input) in out.iter().zip([&a, &b]) {
            let rows = input.len() / width;
            assert_eq!(fits.len(), width);
            for c in 0..width {
                let col: Vec<f64> = (0..rows).map(|k| input[k * width + c]).collect();
                let want = smooth_spline(&col, 0.01, &st);
                let got = |v: &[f64]| -> Vec<u64> {
                    (0..rows).map(|k| v[k * width + c].to_bits()).collect()
                };
                match want {
                    Some(w) => {
                        let f = fits[c].expect("smoothed");
                        assert_eq!(f.log_lambda.to_bits(), w.log_lambda.to_bits(), "λ {c}");
                        assert_eq!(f.noise_sd.to_bits(), w.noise_sd.to_bits(), "σ {c}");
                        for (g, w) in [
                            (got(&t.value), &w.value),
                            (got(&t.rate), &w.rate),
                            (got(&t.accel), &w.accel),
                        ] {
                            let w: Vec<u64> = w.iter().map(|x| x.to_bits()).collect();
                            assert_eq!(g, w, "column {c} of a {rows}-row table");
                        }
                    }
                    None => {
                        assert_eq!(c, 8, "only the short column fails");
                        assert!(fits[c].is_none());
                        assert!((0..rows).all(|k| t.value[k * width + c].is_nan()));
                    }
                }
            }
        }
        assert!(smooth_table_columns(&[&[]], 0, 0.01, &st)[0].1.is_empty());
    }
}
