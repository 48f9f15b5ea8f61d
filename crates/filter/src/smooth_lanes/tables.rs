//! The data-independent half of the filter passes over signals without a missing sample:
//! the covariance recursion (gains, innovation variances, steady-state onset, Σ ln S) of a
//! λ and a length, computed once ([`GainTable`], up to [`LANES`] values of λ at a time in
//! [`gain_tables`]) and shared by every signal filtered with that λ.

// the lane loops index several arrays by the lane (the shape the compiler vectorises)
#![allow(clippy::needless_range_loop)]

use super::vector::{gains_lanes, lane_matrix, lane_model, propagate_lanes, ML};
use super::LANES;
use crate::smooth::kalman::{
    log_product_flush, log_product_push, steady_by, steady_reached, PRUNE_CHECK, STEADY_CHECK,
};
use crate::smooth::state_space::{model, prior, propagate, update_covariance, M};

/// The data-independent half of a filter pass over `n` samples none of which is missing:
/// the covariance recursion of [`crate::smooth`]'s `kalman` (prior, propagation, update,
/// steady-state test, Σ ln S), which depends on λ and n only. Computed once, it serves every
/// signal filtered with that λ — the grid of the likelihood search is the same for all
/// signals, and signals whose optimum is the smallest λ (no steady state in sight) take the
/// same Brent steps — and a pass is then the data half only.
pub(crate) struct GainTable<const D: usize> {
    /// Gain and innovation variance of every step before the steady state.
    pub(super) g: Vec<[f64; D]>,
    pub(super) s: Vec<f64>,
    /// First step of the steady state (`n`: none) and its gain and innovation variance.
    pub(super) onset: usize,
    pub(super) g_st: [f64; D],
    pub(super) s_st: f64,
    /// Σ ln S of the transient steps used, after the fold of each prune test (index
    /// k / PRUNE_CHECK) and after the final fold.
    pub(super) logs_at: Vec<f64>,
    pub(super) logs_end: f64,
    /// With [`GainTable::with_covariances`]: the predicted and filtered covariances of every
    /// step up to the steady state's first (included), for the RTS pass.
    pub(super) cov: Vec<(M<D>, M<D>)>,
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
    let (f, q, _, p) = lane_model::<D>(h, &lam);
    let mut r = LaneRecursion::<D>::new(n, k_used, p);
    for k in 0..n {
        if r.done.iter().all(|&d| d) {
            break;
        }
        let active: [bool; LANES] = std::array::from_fn(|l| l < k_used && r.tables[l].onset == n);
        if active.iter().filter(|&&a| a).count() <= 2 {
            // one or two transients left (the smallest λ run longest): the rest of each lane
            // in the scalar recursion, from this step's state, rather than 8-wide vectors
            r.resume_scalar(n, h, &lam, k);
            break;
        }
        if k > 0 {
            r.p = propagate_lanes(&f, &r.p, &q);
        }
        r.step(n, k, &active);
    }
    r.finish(k_used)
}

/// The state of [`gain_tables_generic`]: the covariance of every lane, each lane's table
/// and Σ ln S (as `sum_logs + ln prod_s`), the predicted covariance of the last
/// steady-state test.
struct LaneRecursion<const D: usize> {
    p: ML<D>,
    tables: Vec<GainTable<D>>,
    sum_logs: [f64; LANES],
    prod_s: [f64; LANES],
    last_pp: ML<D>,
    have_last: bool,
    /// Lanes steady and folded: nothing left to record.
    done: [bool; LANES],
    /// Lanes completed by the scalar recursion.
    resumed: [bool; LANES],
}

impl<const D: usize> LaneRecursion<D> {
    #[inline(always)]
    fn new(n: usize, k_used: usize, p: ML<D>) -> LaneRecursion<D> {
        let mut done = [false; LANES];
        for l in k_used..LANES {
            done[l] = true;
        }
        LaneRecursion {
            p,
            tables: (0..LANES).map(|_| GainTable::empty(n)).collect(),
            sum_logs: [0.0; LANES],
            prod_s: [1.0; LANES],
            last_pp: [[[0.0; LANES]; D]; D],
            have_last: false,
            done,
            resumed: [false; LANES],
        }
    }

    /// Every lane not done finished by [`GainTable::run`] from step k's state.
    fn resume_scalar(&mut self, n: usize, h: f64, lam: &[f64; LANES], k: usize) {
        for l in 0..LANES {
            if self.done[l] {
                continue;
            }
            let pl = lane_matrix(&self.p, l);
            let last = self.have_last.then(|| lane_matrix(&self.last_pp, l));
            let state = (pl, last, self.sum_logs[l], self.prod_s[l]);
            self.tables[l].run(n, h, lam[l], false, k, state);
            self.resumed[l] = true;
        }
    }

    /// Step k after the propagation: the gains and the covariance update of every lane, the
    /// steady-state test, the records of the `active` lanes, the folds of Σ ln S.
    #[inline(always)]
    fn step(&mut self, n: usize, k: usize, active: &[bool; LANES]) {
        let pp_now = self.p;
        let (sv, g) = gains_lanes(&self.p);
        let row0 = self.p[0];
        for i in 0..D {
            for j in i..D {
                for l in 0..LANES {
                    let a = self.p[i][j][l] - g[i][l] * row0[j][l];
                    self.p[i][j][l] = a;
                    self.p[j][i][l] = a;
                }
            }
        }
        let steady_now = self.steady_test(k, &pp_now);
        for l in 0..LANES {
            if !active[l] {
                continue;
            }
            let t = &mut self.tables[l];
            let gl: [f64; D] = std::array::from_fn(|i| g[i][l]);
            if steady_now[l] {
                t.onset = k;
                t.g_st = gl;
                t.s_st = sv[l];
            } else {
                t.g.push(gl);
                t.s.push(sv[l]);
                if k >= D {
                    log_product_push(&mut self.prod_s[l], &mut self.sum_logs[l], sv[l]);
                }
            }
        }
        self.fold(n, k);
    }

    /// The steady-state test of step k (every [`STEADY_CHECK`] steps, no sample missing:
    /// k samples seen before this one) against the last test's predicted covariance, lane
    /// by lane ([`steady_by`]).
    #[inline(always)]
    fn steady_test(&mut self, k: usize, pp_now: &ML<D>) -> [bool; LANES] {
        let seen = k;
        let mut steady_now = [false; LANES];
        if seen % STEADY_CHECK == 0 {
            if self.have_last {
                let mut scale = [0.0f64; LANES];
                let mut diff = [0.0f64; LANES];
                for i in 0..D {
                    for j in 0..D {
                        for l in 0..LANES {
                            let (now, last) = (pp_now[i][j][l], self.last_pp[i][j][l]);
                            scale[l] = scale[l].max(now.abs());
                            diff[l] = diff[l].max((now - last).abs());
                        }
                    }
                }
                for l in 0..LANES {
                    steady_now[l] = steady_by::<D>(seen, diff[l], scale[l]);
                }
            }
            self.last_pp = *pp_now;
            self.have_last = true;
        }
        steady_now
    }

    /// After step k: every [`PRUNE_CHECK`] steps the fold of Σ ln S, recorded; a lane
    /// steady and folded is done (every later test sees the same sum).
    #[inline(always)]
    fn fold(&mut self, n: usize, k: usize) {
        for l in 0..LANES {
            if self.done[l] {
                continue;
            }
            let t = &mut self.tables[l];
            if k % PRUNE_CHECK == PRUNE_CHECK - 1 {
                log_product_flush(&mut self.prod_s[l], &mut self.sum_logs[l]);
                t.logs_at.push(self.sum_logs[l]);
            }
            if t.onset < n && self.prod_s[l] == 1.0 {
                t.logs_at.resize(n / PRUNE_CHECK, self.sum_logs[l]);
                self.done[l] = true;
            }
        }
    }

    /// The final folds and the tables of the lanes used.
    fn finish(mut self, k_used: usize) -> Vec<GainTable<D>> {
        for l in 0..LANES {
            if !self.resumed[l] {
                log_product_flush(&mut self.prod_s[l], &mut self.sum_logs[l]);
                self.tables[l].logs_end = self.sum_logs[l];
            }
        }
        self.tables.truncate(k_used);
        self.tables
    }
}
