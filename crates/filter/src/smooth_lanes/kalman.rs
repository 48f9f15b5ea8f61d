//! The likelihood passes of the lane searches: [`kalman_lanes`], the one-signal filter pass
//! ([`crate::smooth::kalman`]) of up to [`LANES`] signals with a λ each, and
//! [`kalman_tabled`], the same for signals without a missing sample, whose covariance half
//! is read from [`GainTable`]s. Both give each lane's −2 log L of the one-signal pass, bit
//! for bit.

// the lane loops index several arrays by the lane (the shape the compiler vectorises)
#![allow(clippy::needless_range_loop)]

use super::tables::GainTable;
use super::vector::{
    gains_lanes, lane_matrix, lane_model, predict_lanes, propagate_lanes, steady_step_lanes, ML,
};
use super::LANES;
use crate::smooth::kalman::{
    beyond_prune, log_likelihood, log_product_flush, log_product_push, steady_reached, PRUNE_CHECK,
    STEADY_CHECK,
};
use crate::smooth::state_space::{model, prior, M};

avx2_dispatch! {
    /// [`kalman_lanes_generic`] in its AVX2 build where the CPU has it, otherwise baseline.
    pub(super) fn kalman_lanes / kalman_lanes_avx2 => kalman_lanes_generic(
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
    live: [bool; LANES],
    h: f64,
    lambda: [f64; LANES],
    prune: [f64; LANES],
) -> [f64; LANES] {
    let (f, q, x, p) = lane_model::<D>(h, &lambda);
    let mut pass = LanePass::<D>::new(x, p, live);
    let n = y.len();
    let mut k = 0;
    while k < n {
        let cov = (0..LANES).any(|l| pass.live[l] && !pass.steady[l]);
        if !cov && k > 0 {
            let end = pass.steady_run(&f, y, k);
            if end > k {
                k = end;
                if pass.prune_test(k - 1, &n_final, &prune) {
                    return [f64::INFINITY; LANES];
                }
                continue;
            }
            // step k has a missing sample: the general step below
        }
        pass.step(&f, &q, &y[k], k, cov);
        if pass.prune_test(k, &n_final, &prune) {
            return [f64::INFINITY; LANES];
        }
        k += 1;
    }
    pass.finish()
}

/// The running state of [`kalman_lanes_generic`]: per lane, what the one-signal pass of
/// [`crate::smooth::kalman`] holds (`steady[l]` with the held gain `st_g[·][l]` and
/// innovation variance `st_s[l]` instead of an `Option`).
struct LanePass<const D: usize> {
    x: [[f64; LANES]; D],
    p: ML<D>,
    /// Lanes still filtering (not pruned, holding a signal).
    live: [bool; LANES],
    sum_e2: [f64; LANES],
    sum_logs: [f64; LANES],
    prod_s: [f64; LANES],
    used: [usize; LANES],
    seen: [usize; LANES],
    steady: [bool; LANES],
    st_g: [[f64; LANES]; D],
    st_s: [f64; LANES],
    steady_e2: [f64; LANES],
    steady_steps: [usize; LANES],
    last_pp: [Option<M<D>>; LANES],
}

impl<const D: usize> LanePass<D> {
    #[inline(always)]
    fn new(x: [[f64; LANES]; D], p: ML<D>, live: [bool; LANES]) -> LanePass<D> {
        LanePass {
            x,
            p,
            live,
            sum_e2: [0.0; LANES],
            sum_logs: [0.0; LANES],
            prod_s: [1.0; LANES],
            used: [0; LANES],
            seen: [0; LANES],
            steady: [false; LANES],
            st_g: [[0.0; LANES]; D],
            st_s: [0.0; LANES],
            steady_e2: [0.0; LANES],
            steady_steps: [0; LANES],
            last_pp: [None; LANES],
        }
    }

    /// Every live lane in the steady state: a tight run of constant-gain steps from step `k`
    /// up to the next prune test or missing sample, the state kept in registers. Lanes not
    /// live are updated too (their values are never read). Returns the step after the run
    /// (`k` if step k has a missing sample).
    #[inline(always)]
    fn steady_run(&mut self, f: &M<D>, y: &[[f64; LANES]], k: usize) -> usize {
        let end = (((k / PRUNE_CHECK) + 1) * PRUNE_CHECK).min(y.len());
        let live = self.live;
        let g = self.st_g;
        let mut xv = self.x;
        let mut acc = self.steady_e2;
        let mut kk = k;
        while kk < end {
            let yk = &y[kk];
            if !(0..LANES).all(|l| !live[l] || yk[l].is_finite()) {
                break;
            }
            steady_step_lanes(f, &g, &mut xv, yk, &mut acc);
            kk += 1;
        }
        if kk > k {
            self.x = xv;
            self.steady_e2 = acc;
            for l in 0..LANES {
                if live[l] {
                    self.seen[l] += kk - k;
                    self.steady_steps[l] += kk - k;
                    self.used[l] += kk - k;
                }
            }
        }
        kk
    }

    /// One step in every lane: the time update (the covariances of the lanes not in the
    /// steady state propagated when `cov`), the measurement update of the lanes whose
    /// sample `yk[l]` is finite, and the end of the steady state of those whose is not.
    #[inline(always)]
    fn step(&mut self, f: &M<D>, q: &ML<D>, yk: &[f64; LANES], k: usize, cov: bool) {
        if k > 0 {
            self.x = predict_lanes(f, &self.x);
            if cov {
                let pn = propagate_lanes(f, &self.p, q);
                for i in 0..D {
                    for j in 0..D {
                        for l in 0..LANES {
                            if !self.steady[l] {
                                self.p[i][j][l] = pn[i][j][l];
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
            fin[l] = self.live[l] & yk[l].is_finite();
            e[l] = yk[l] - self.x[0][l];
        }
        if cov {
            self.update_transient(&fin, &e);
        } else {
            self.update_steady(&fin, &e);
        }
        // a missing sample ends a lane's steady state
        for l in 0..LANES {
            if self.live[l] != fin[l] {
                self.flush(l);
                self.steady[l] = false;
                self.last_pp[l] = None;
            }
        }
    }

    /// The measurement update when every live lane is in the steady state: constant gain,
    /// element-wise across lanes.
    #[inline(always)]
    fn update_steady(&mut self, fin: &[bool; LANES], e: &[f64; LANES]) {
        for i in 0..D {
            for l in 0..LANES {
                let u = self.x[i][l] + self.st_g[i][l] * e[l];
                self.x[i][l] = if fin[l] { u } else { self.x[i][l] };
            }
        }
        for l in 0..LANES {
            let e2 = self.steady_e2[l] + e[l] * e[l];
            self.steady_e2[l] = if fin[l] { e2 } else { self.steady_e2[l] };
            self.seen[l] += fin[l] as usize;
            self.steady_steps[l] += fin[l] as usize;
            self.used[l] += fin[l] as usize;
        }
    }

    /// The measurement update when some live lane is not in the steady state: the gains and
    /// updated covariances of the lanes outside it (the held ones inside), the state update,
    /// then lane by lane the steady-state test and the likelihood terms.
    #[inline(always)]
    fn update_transient(&mut self, fin: &[bool; LANES], e: &[f64; LANES]) {
        let (sv_c, g_c) = gains_lanes(&self.p);
        let mut pu: ML<D> = [[[0.0; LANES]; D]; D];
        for i in 0..D {
            for j in i..D {
                for l in 0..LANES {
                    let a = self.p[i][j][l] - g_c[i][l] * self.p[0][j][l];
                    pu[i][j][l] = a;
                    pu[j][i][l] = a;
                }
            }
        }
        let mut sv = [0.0; LANES];
        for l in 0..LANES {
            sv[l] = if self.steady[l] {
                self.st_s[l]
            } else {
                sv_c[l]
            };
        }
        for i in 0..D {
            for l in 0..LANES {
                let g = if self.steady[l] {
                    self.st_g[i][l]
                } else {
                    g_c[i][l]
                };
                let u = self.x[i][l] + g * e[l];
                self.x[i][l] = if fin[l] { u } else { self.x[i][l] };
            }
        }
        // the predicted covariances of the lanes whose steady-state test is due
        let mut pp_now: [Option<M<D>>; LANES] = [None; LANES];
        let mut take = [false; LANES];
        for l in 0..LANES {
            take[l] = fin[l] && !self.steady[l];
            if take[l] && self.seen[l] % STEADY_CHECK == 0 {
                pp_now[l] = Some(lane_matrix(&self.p, l));
            }
        }
        for i in 0..D {
            for j in 0..D {
                for l in 0..LANES {
                    self.p[i][j][l] = if take[l] {
                        pu[i][j][l]
                    } else {
                        self.p[i][j][l]
                    };
                }
            }
        }
        for l in 0..LANES {
            if fin[l] {
                self.account(l, e[l], sv[l], pp_now[l], &g_c);
            }
        }
    }

    /// Lane l's bookkeeping after the update with the innovation `e` of variance `sv`: the
    /// steady-state test where `pp_now` is due (every [`STEADY_CHECK`] samples, as the
    /// one-signal filter; `g_c` the gains of this step), then the likelihood terms.
    #[inline(always)]
    fn account(
        &mut self,
        l: usize,
        e: f64,
        sv: f64,
        pp_now: Option<M<D>>,
        g_c: &[[f64; LANES]; D],
    ) {
        if let Some(now) = pp_now {
            if let Some(prev) = &self.last_pp[l] {
                if steady_reached(self.seen[l], &now, prev) {
                    self.steady[l] = true;
                    for i in 0..D {
                        self.st_g[i][l] = g_c[i][l];
                    }
                    self.st_s[l] = sv;
                }
            }
            self.last_pp[l] = Some(now);
        }
        self.seen[l] += 1;
        if self.seen[l] > D {
            if self.steady[l] {
                self.steady_e2[l] += e * e;
                self.steady_steps[l] += 1;
            } else {
                self.sum_e2[l] += e * e / sv;
                log_product_push(&mut self.prod_s[l], &mut self.sum_logs[l], sv);
            }
            self.used[l] += 1;
        }
    }

    /// Σ e²/S and Σ ln S of lane l's steady run, added to its sums (the run then ends).
    #[inline(always)]
    fn flush(&mut self, l: usize) {
        if self.steady[l] {
            self.sum_e2[l] += self.steady_e2[l] / self.st_s[l];
            self.sum_logs[l] += self.steady_steps[l] as f64 * self.st_s[l].ln();
        }
        self.steady_e2[l] = 0.0;
        self.steady_steps[l] = 0;
    }

    /// The prune test after step k (every [`PRUNE_CHECK`] steps, with the Σ ln S fold
    /// first): a lane whose lower bound exceeds its `prune` drops out. Whether none is left
    /// (the pass ends, every lane +∞).
    #[inline(always)]
    fn prune_test(&mut self, k: usize, n_final: &[f64; LANES], prune: &[f64; LANES]) -> bool {
        if k % PRUNE_CHECK != PRUNE_CHECK - 1 {
            return false;
        }
        for l in 0..LANES {
            log_product_flush(&mut self.prod_s[l], &mut self.sum_logs[l]);
        }
        for l in 0..LANES {
            if !(self.live[l] && prune[l].is_finite() && n_final[l] >= 2.0) {
                continue;
            }
            let (e2, logs) = if self.steady[l] {
                (
                    self.sum_e2[l] + self.steady_e2[l] / self.st_s[l],
                    self.sum_logs[l] + self.steady_steps[l] as f64 * self.st_s[l].ln(),
                )
            } else {
                (self.sum_e2[l], self.sum_logs[l])
            };
            if beyond_prune(n_final[l], e2, logs, prune[l]) {
                self.live[l] = false; // its result stays +∞
            }
        }
        !self.live.contains(&true)
    }

    /// −2 log L of every live lane (+∞ for the others and for failed passes).
    #[inline(always)]
    fn finish(mut self) -> [f64; LANES] {
        let mut out = [f64::INFINITY; LANES];
        for l in 0..LANES {
            if !self.live[l] {
                continue;
            }
            log_product_flush(&mut self.prod_s[l], &mut self.sum_logs[l]);
            self.flush(l);
            if let Some((v, _)) = log_likelihood(self.used[l], self.sum_e2[l], self.sum_logs[l]) {
                out[l] = v;
            }
        }
        out
    }
}

avx2_dispatch! {
    /// [`kalman_tabled_generic`] in its AVX2 build where the CPU has it, otherwise baseline.
    pub(super) fn kalman_tabled / kalman_tabled_avx2 => kalman_tabled_generic(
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
    live: [bool; LANES],
    h: f64,
    tables: [&GainTable<D>; LANES],
    prune: [f64; LANES],
) -> [f64; LANES] {
    let n = y.len();
    let (f, _) = model::<D>(h, 1.0);
    let mut pass = TabledPass::new(tables, live, n);
    let mut k = 0;
    while k < n {
        let steady = (0..LANES).all(|l| !pass.live[l] || k >= pass.onset[l]);
        if steady && k > 0 {
            // every live lane in the steady state: constant gains up to the next prune test
            let end = (((k / PRUNE_CHECK) + 1) * PRUNE_CHECK).min(n);
            pass.steady_run(&f, &y[k..end]);
            k = end;
            if pass.prune_test(k - 1, &prune) {
                return [f64::INFINITY; LANES];
            }
            continue;
        }
        pass.step(&f, &y[k], k);
        if pass.prune_test(k, &prune) {
            return [f64::INFINITY; LANES];
        }
        k += 1;
    }
    pass.finish()
}

/// The running state of [`kalman_tabled_generic`] and each lane's table.
struct TabledPass<'t, const D: usize> {
    tables: [&'t GainTable<D>; LANES],
    /// Samples of the signals and innovations each pass uses (the same in every lane).
    n: usize,
    n_final: f64,
    /// Each lane's steady-state onset, held gain and innovation variance (from its table).
    onset: [usize; LANES],
    g_st: [[f64; LANES]; D],
    s_st: [f64; LANES],
    x: [[f64; LANES]; D],
    live: [bool; LANES],
    /// Σ e²/S of the transient and Σ e² of the steady steps.
    sum_e2: [f64; LANES],
    steady_e2: [f64; LANES],
}

impl<'t, const D: usize> TabledPass<'t, D> {
    #[inline(always)]
    fn new(tables: [&'t GainTable<D>; LANES], live: [bool; LANES], n: usize) -> Self {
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
        TabledPass {
            tables,
            n,
            n_final: n.saturating_sub(D) as f64,
            onset,
            g_st,
            s_st,
            x,
            live,
            sum_e2: [0.0; LANES],
            steady_e2: [0.0; LANES],
        }
    }

    /// The constant-gain steps of the samples `ys`, every live lane in the steady state.
    #[inline(always)]
    fn steady_run(&mut self, f: &M<D>, ys: &[[f64; LANES]]) {
        let g = self.g_st;
        let mut xv = self.x;
        let mut acc = self.steady_e2;
        for yk in ys {
            steady_step_lanes(f, &g, &mut xv, yk, &mut acc);
        }
        self.x = xv;
        self.steady_e2 = acc;
    }

    /// Step k in every lane, lane by lane: the tabled gain of the transient or the held one.
    #[inline(always)]
    fn step(&mut self, f: &M<D>, yk: &[f64; LANES], k: usize) {
        if k > 0 {
            self.x = predict_lanes(f, &self.x);
        }
        for l in 0..LANES {
            let e = yk[l] - self.x[0][l];
            let t = self.tables[l];
            let (g, in_transient) = if k < self.onset[l] {
                (&t.g[k], true)
            } else {
                (&t.g_st, false)
            };
            for i in 0..D {
                self.x[i][l] += g[i] * e;
            }
            if k >= D && self.live[l] {
                if in_transient {
                    self.sum_e2[l] += e * e / t.s[k];
                } else {
                    self.steady_e2[l] += e * e;
                }
            }
        }
    }

    /// The prune test after step k (every [`PRUNE_CHECK`] steps; Σ ln S from the tables):
    /// a lane whose lower bound exceeds its `prune` drops out. Whether none is left.
    #[inline(always)]
    fn prune_test(&mut self, k: usize, prune: &[f64; LANES]) -> bool {
        if k % PRUNE_CHECK != PRUNE_CHECK - 1 {
            return false;
        }
        for l in 0..LANES {
            if !(self.live[l] && prune[l].is_finite() && self.n_final >= 2.0) {
                continue;
            }
            let logs = self.tables[l].logs_at[k / PRUNE_CHECK];
            let (e2, logs) = if k >= self.onset[l] {
                (
                    self.sum_e2[l] + self.steady_e2[l] / self.s_st[l],
                    logs + (k + 1 - self.onset[l]) as f64 * self.s_st[l].ln(),
                )
            } else {
                (self.sum_e2[l], logs)
            };
            if beyond_prune(self.n_final, e2, logs, prune[l]) {
                self.live[l] = false; // its result stays +∞
            }
        }
        !self.live.contains(&true)
    }

    /// −2 log L of every live lane (+∞ for the others and for failed passes).
    #[inline(always)]
    fn finish(mut self) -> [f64; LANES] {
        let n = self.n;
        let mut out = [f64::INFINITY; LANES];
        for l in 0..LANES {
            if !self.live[l] {
                continue;
            }
            let t = self.tables[l];
            let mut sum_logs = t.logs_end;
            if self.onset[l] < n {
                self.sum_e2[l] += self.steady_e2[l] / self.s_st[l];
                sum_logs += (n - self.onset[l]) as f64 * self.s_st[l].ln();
            }
            if let Some((v, _)) = log_likelihood(n.saturating_sub(D), self.sum_e2[l], sum_logs) {
                out[l] = v;
            }
        }
        out
    }
}
