//! The likelihood searches of up to [`LANES`] signals of one length in lockstep: the grid
//! ([`grid_lanes`], with shared [`GainTable`]s for complete signals, [`grid_tables`]) and
//! Brent's method, each lane its own steps ([`brent_lanes`]); the grouping of signals into
//! lanes ([`groups_by`], [`lanes_of`]).

use super::kalman::{kalman_lanes, kalman_tabled};
use super::tables::{gain_tables, GainTable};
use super::LANES;
use crate::smooth::search::{grid_point, Brent, GRID_STEPS, SEARCH_TOL};
use rayon::prelude::*;

/// Lane inputs of a group of at most [`LANES`] equally long signals: the samples
/// interleaved (`y[k][l]`, sample k of lane l; unused lanes hold NaN, i.e. no data), the
/// number of innovations each pass uses, and which lanes hold a signal.
#[allow(clippy::type_complexity)]
pub(super) fn lanes_of<const D: usize>(
    ys: &[&[f64]],
) -> (Vec<[f64; LANES]>, [f64; LANES], [bool; LANES]) {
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
pub(super) fn grid_lanes<const D: usize>(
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
pub(super) fn grid_tables<const D: usize>(n: usize, h: f64, lo: f64, hi: f64) -> Vec<GainTable<D>> {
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
pub(super) fn brent_lanes<const D: usize>(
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
pub(super) type Pending = (usize, Vec<f64>, f64, f64);

/// Groups of at most [`LANES`] consecutive entries of `items` of the same `class`.
pub(super) fn groups_by<T, C: PartialEq>(items: &[T], class: impl Fn(T) -> C) -> Vec<&[T]>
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
