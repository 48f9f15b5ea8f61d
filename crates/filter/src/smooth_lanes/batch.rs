//! The smoothing of a batch of signals ([`smooth_splines_d`]), in four stages: the signals
//! settled without a search and the normalisation of the others; the grid of every search,
//! in groups of up to [`LANES`] signals of one length (complete signals, without a missing
//! sample, apart: their passes read shared gain tables); Brent's method, the signals
//! regrouped by their best grid point; the final passes, complete signals through
//! [`SmootherPlan`]s (in lanes where a group fills half of them), the others through the
//! one-signal pass.

use super::plans::{apply_plans, SmootherPlan};
use super::search::{brent_lanes, grid_lanes, grid_tables, groups_by, lanes_of, Pending};
use super::sink::ChannelFit;
use super::sink::{Signals, Sink};
use super::tables::GainTable;
use super::LANES;
use crate::smooth::kalman::{finish, sigma2_of};
use crate::smooth::result::{noise_sd, normalise, smoothed_from, trivial, Trivial, Unscale};
use crate::smooth::SplineSettings;
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

/// Smooths every signal of `signals` with the spline of order D, each result into `sink`.
pub(super) fn smooth_splines_d<const D: usize>(
    signals: &(impl Signals + ?Sized),
    dt: f64,
    settings: &SplineSettings,
    sink: &impl Sink,
) {
    let batch = Batch::<D>::new(signals, dt, settings, sink);
    // (pending entry, log₁₀ λ)
    let chosen: Vec<(usize, f64)> = match settings.log_lambda {
        Some(v) => (0..batch.pending.len()).map(|k| (k, v)).collect(),
        None => batch.search(),
    };
    batch.finals(chosen, sink);
}

/// The fit (log₁₀ λ after the smoothing factor, noise level) the final passes of
/// [`smooth_splines_d`] would give every signal, without running them: `None` where it gives
/// `None`, log₁₀ λ = +∞ and no noise for a constant signal. The noise comes from one filter
/// pass with that λ that stores nothing per sample.
pub(super) fn fits_d<const D: usize>(
    signals: &(impl Signals + ?Sized),
    dt: f64,
    settings: &SplineSettings,
) -> Vec<Option<ChannelFit>> {
    let out = Chosen((0..signals.count()).map(|_| OnceLock::new()).collect());
    let batch = Batch::<D>::new(signals, dt, settings, &out);
    let chosen: Vec<(usize, f64)> = match settings.log_lambda {
        Some(v) => (0..batch.pending.len()).map(|k| (k, v)).collect(),
        None => batch.search(),
    };
    chosen.par_iter().for_each(|&(k, ll)| {
        let (i, y, _, scale) = &batch.pending[k];
        let used = batch.used_ll(ll);
        let fit = sigma2_of::<D>(y, dt, used).map(|s2| ChannelFit {
            log_lambda: used,
            noise_sd: noise_sd(*scale, s2),
        });
        let _ = out.0[*i].set(fit);
    });
    out.0
        .into_iter()
        .map(|c| c.into_inner().flatten())
        .collect()
}

/// [`Sink`] of [`fits_d`]: the fits of the signals settled without a search.
struct Chosen(Vec<OnceLock<Option<ChannelFit>>>);

impl Sink for Chosen {
    fn put(&self, i: usize, r: Option<crate::smooth::Smoothed>) {
        let _ = self.0[i].set(r.map(|s| ChannelFit {
            log_lambda: s.log_lambda,
            noise_sd: s.noise_sd,
        }));
    }

    fn put_lane<const D: usize>(&self, _: usize, _: &[[[f64; LANES]; D]], _: usize, _: &Unscale) {
        // only final passes put lanes, and fits_d runs none
    }
}

/// The signals of a batch that need the search, and what every stage needs of them.
struct Batch<'s, const D: usize> {
    /// The signals that need the search, normalised (in the caller's order).
    pending: Vec<Pending>,
    /// Whether each has no missing sample.
    complete: Vec<bool>,
    dt: f64,
    settings: &'s SplineSettings,
}

impl<'s, const D: usize> Batch<'s, D> {
    /// The signals that need the search; the others' results go straight into `sink`.
    fn new(
        signals: &(impl Signals + ?Sized),
        dt: f64,
        settings: &'s SplineSettings,
        sink: &impl Sink,
    ) -> Batch<'s, D> {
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
        Batch {
            pending,
            complete,
            dt,
            settings,
        }
    }

    /// Pending entry k's class: signals of one class share lanes (same length, both
    /// complete or both not).
    fn class(&self, k: usize) -> (usize, bool) {
        (self.pending[k].1.len(), self.complete[k])
    }

    /// The log₁₀ λ of λ divided by the smoothing factor (what the final pass uses).
    fn used_ll(&self, ll: f64) -> f64 {
        ll - self.settings.smoothing_factor.log10()
    }

    /// The likelihood search of every pending signal: (pending entry, log₁₀ λ).
    fn search(&self) -> Vec<(usize, f64)> {
        let k = self.settings.search_step(self.dt);
        if k > 1 {
            // on every k-th sample (`search_rate_hz`), carried back at the same half-power
            // frequency, as the one-signal search does
            let pending: Vec<Pending> = self
                .pending
                .iter()
                .map(|(i, y, y0, s)| (*i, y.iter().step_by(k).copied().collect(), *y0, *s))
                .collect();
            let complete = pending
                .iter()
                .map(|p| p.1.iter().all(|v| v.is_finite()))
                .collect();
            let settings = self.settings.for_decimated();
            let sub = Batch::<D> {
                pending,
                complete,
                dt: self.dt * k as f64,
                settings: &settings,
            };
            let down = (k as f64).log10();
            return sub
                .search()
                .into_iter()
                .map(|(e, ll)| (e, ll - down))
                .collect();
        }
        let mut idx: Vec<usize> = (0..self.pending.len()).collect();
        idx.sort_by_key(|&k| self.class(k));
        let best = self.grid(&idx);
        self.brent(idx, &best)
    }

    /// Stage 1, the grid: the best grid point (log₁₀ λ, −2 log L) of every pending signal,
    /// `idx` the entries in order of class.
    fn grid(&self, idx: &[usize]) -> Vec<(f64, f64)> {
        let [lo, hi] = self.settings.log_lambda_range;
        let (pending, complete, dt) = (&self.pending, &self.complete, self.dt);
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
        let mut best = vec![(0.0, 0.0); pending.len()];
        let found: Vec<(usize, (f64, f64))> = groups_by(idx, |k| self.class(k))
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
        best
    }

    /// Stage 2, Brent, the signals regrouped by their best grid point `best`: signals whose
    /// searches start alike take alike steps, and their passes alike time (a signal whose
    /// optimum is the smallest λ has no steady state to reach), so few lanes wait for
    /// others.
    fn brent(&self, mut order: Vec<usize>, best: &[(f64, f64)]) -> Vec<(usize, f64)> {
        let [lo, hi] = self.settings.log_lambda_range;
        order.sort_by(|&a, &b| {
            self.class(a)
                .cmp(&self.class(b))
                .then(best[a].0.total_cmp(&best[b].0))
        });
        groups_by(&order, |k| self.class(k))
            .par_iter()
            .flat_map_iter(|g| {
                let ys: Vec<&[f64]> = g.iter().map(|&k| self.pending[k].1.as_slice()).collect();
                let bs: Vec<(f64, f64)> = g.iter().map(|&k| best[k]).collect();
                let lls = brent_lanes::<D>(&ys, &bs, self.dt, lo, hi, self.complete[g[0]]);
                g.iter().copied().zip(lls).collect::<Vec<_>>()
            })
            .collect()
    }

    /// Stage 3, the final passes with the `chosen` (pending entry, log₁₀ λ): complete
    /// signals through a plan (shared by those of the same length and λ), the others
    /// through the one-signal pass.
    fn finals(&self, mut finals: Vec<(usize, f64)>, sink: &impl Sink) {
        finals.sort_by(|a, b| {
            self.class(a.0)
                .cmp(&self.class(b.0))
                .then(self.used_ll(a.1).total_cmp(&self.used_ll(b.1)))
        });
        // complete signals in groups of one length (their runs of one λ consecutive), each
        // group with the plans of its own λ only, so that few plans are alive at a time
        let planned: Vec<usize> = finals
            .iter()
            .map(|f| f.0)
            .filter(|&k| self.complete[k])
            .collect();
        let ll_of: HashMap<usize, f64> = finals.iter().copied().collect();
        // buffers of the lanes' smoothed states, reused from group to group (of any length)
        let states: Mutex<Vec<Vec<[[f64; LANES]; D]>>> = Mutex::new(Vec::new());
        groups_by(&planned, |k| self.pending[k].1.len())
            .par_iter()
            .for_each(|g| self.planned_group(g, &ll_of, &states, sink));
        // signals with a missing sample: the one-signal pass
        finals
            .par_iter()
            .filter(|f| !self.complete[f.0])
            .for_each(|&(k, ll0)| {
                let (i, y, y0, scale) = &self.pending[k];
                sink.put(*i, finish::<D>(y, *y0, *scale, self.dt, ll0, self.settings));
            });
    }

    /// The final passes of a group `g` of complete signals of one length, sorted by λ
    /// (`ll_of`: each entry's log₁₀ λ before the smoothing factor): one plan per distinct
    /// λ, applied in lanes if the group fills at least half of them, else one signal at a
    /// time. `states` holds free buffers of lane states.
    fn planned_group(
        &self,
        g: &[usize],
        ll_of: &HashMap<usize, f64>,
        states: &Mutex<Vec<Vec<[[f64; LANES]; D]>>>,
        sink: &impl Sink,
    ) {
        let (dt, n) = (self.dt, self.pending[g[0]].1.len());
        // one plan per distinct λ of the group, in the group's (λ-sorted) order
        let mut plans: Vec<(u64, Option<SmootherPlan<D>>)> = Vec::new();
        let mut which = Vec::with_capacity(g.len());
        for &k in g.iter() {
            let ll = self.used_ll(ll_of[&k]);
            if plans.last().is_none_or(|p| p.0 != ll.to_bits()) {
                plans.push((ll.to_bits(), SmootherPlan::<D>::new(n, dt, 10f64.powf(ll))));
            }
            which.push(plans.len() - 1);
        }
        let lane_plans: Option<Vec<&SmootherPlan<D>>> =
            plans.iter().map(|p| p.1.as_ref()).collect();
        // lanes for groups that fill at least half of them
        let Some(lane_plans) = lane_plans.filter(|_| 2 * g.len() >= LANES) else {
            for (&k, &w) in g.iter().zip(&which) {
                let (i, y, y0, scale) = &self.pending[k];
                let r = plans[w]
                    .1
                    .as_ref()
                    .and_then(|p| p.apply(y, dt))
                    .map(|(xs, s2)| {
                        let u = Unscale {
                            sigma2: s2,
                            y0: *y0,
                            scale: *scale,
                            dt,
                            log_lambda: self.used_ll(ll_of[&k]),
                        };
                        smoothed_from(&xs, &u)
                    });
                sink.put(*i, r);
            }
            return;
        };
        let lane_plans: [&SmootherPlan<D>; LANES] =
            std::array::from_fn(|l| lane_plans[which[l.min(g.len() - 1)]]);
        self.apply_in_lanes(g, ll_of, lane_plans, states, sink);
    }

    /// [`apply_plans`] to the group `g` (at most [`LANES`] signals), lane l with
    /// `plans[l]`, and the results into `sink`.
    fn apply_in_lanes(
        &self,
        g: &[usize],
        ll_of: &HashMap<usize, f64>,
        plans: [&SmootherPlan<D>; LANES],
        states: &Mutex<Vec<Vec<[[f64; LANES]; D]>>>,
        sink: &impl Sink,
    ) {
        let ys: Vec<&[f64]> = g.iter().map(|&k| self.pending[k].1.as_slice()).collect();
        let (mut y, _, _) = lanes_of::<D>(&ys);
        // lanes beyond the group repeat its first signal (their results are unused)
        for yk in &mut y {
            for l in g.len()..LANES {
                yk[l] = yk[0];
            }
        }
        // the states' buffer of an earlier group if one is free (n × D × LANES values)
        let mut xs = states
            .lock()
            .ok()
            .and_then(|mut p| p.pop())
            .unwrap_or_default();
        let sigma2 = apply_plans::<D>(&y, self.dt, plans, &mut xs);
        // the smoothed lanes handed over together (a table sink writes them in one pass)
        let mut done = Vec::with_capacity(g.len());
        for (l, &k) in g.iter().enumerate() {
            let (i, _, y0, scale) = &self.pending[k];
            match sigma2[l] {
                Some(sigma2) => {
                    let u = Unscale {
                        sigma2,
                        y0: *y0,
                        scale: *scale,
                        dt: self.dt,
                        log_lambda: self.used_ll(ll_of[&k]),
                    };
                    done.push((*i, l, u));
                }
                None => sink.put(*i, None),
            }
        }
        sink.put_lanes(&xs, &done);
        if let Ok(mut p) = states.lock() {
            p.push(xs);
        }
    }
}
