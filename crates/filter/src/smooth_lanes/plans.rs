//! The final smoothing pass of signals without a missing sample: its data-independent half
//! (the filter's [`GainTable`] and the Rauch–Tung–Striebel gains) as a [`SmootherPlan`] per
//! λ and length, applied to one signal ([`SmootherPlan::apply`]) or to [`LANES`] signals
//! at once, each lane its own plan ([`apply_plans`]).

// the lane loops index several arrays by the lane (the shape the compiler vectorises)
#![allow(clippy::needless_range_loop)]

use super::tables::GainTable;
use super::vector::{predict_lanes, steady_step_lanes};
use super::LANES;
use crate::smooth::kalman::log_likelihood;
use crate::smooth::state_space::{model, predict, prior, smoother_gain, M};

/// The data-independent half of the final smoothing pass (forward filter with its moments,
/// then Rauch–Tung–Striebel) over `n` samples none of which is missing: the filter's
/// [`GainTable`] and the smoother gains C_k = P_k|k Fᵀ P_k+1|k⁻¹ of [`crate::smooth`]'s
/// `rts` (one per step before the steady state, then the steady one). Signals smoothed
/// with the same λ share it (e.g. all those whose optimum is the search's smallest λ).
pub(crate) struct SmootherPlan<const D: usize> {
    pub(super) gains: GainTable<D>,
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
    pub(super) fn apply_plans / apply_plans_avx2 => apply_plans_generic(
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
