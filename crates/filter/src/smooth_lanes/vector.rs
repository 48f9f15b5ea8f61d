//! The lane arithmetic: a D × D matrix per lane ([`ML`]), and the operations of
//! [`crate::smooth::state_space`] on [`LANES`] lanes at once, each element-wise across
//! lanes in the one-signal filter's order (so the compiler vectorises them and every lane
//! gets the one-signal filter's bits).

// the lane loops index several arrays by the lane (the shape the compiler vectorises)
#![allow(clippy::needless_range_loop)]

use super::LANES;
use crate::smooth::state_space::{model, prior, M};

/// A D × D matrix per lane: `v[i][j][l]`.
pub(super) type ML<const D: usize> = [[[f64; LANES]; D]; D];

/// P⁺ = F P Fᵀ + Q per lane, the operations of [`crate::smooth::state_space::propagate`] in its order.
#[inline(always)]
pub(super) fn propagate_lanes<const D: usize>(f: &M<D>, p: &ML<D>, q: &ML<D>) -> ML<D> {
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
pub(super) fn lane_model<const D: usize>(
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
pub(super) fn predict_lanes<const D: usize>(f: &M<D>, x: &[[f64; LANES]; D]) -> [[f64; LANES]; D] {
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
pub(super) fn steady_step_lanes<const D: usize>(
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
pub(super) fn gains_lanes<const D: usize>(p: &ML<D>) -> ([f64; LANES], [[f64; LANES]; D]) {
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

/// Lane `l` of a matrix per lane.
pub(super) fn lane_matrix<const D: usize>(m: &ML<D>, l: usize) -> M<D> {
    let mut out = [[0.0; D]; D];
    for i in 0..D {
        for j in 0..D {
            out[i][j] = m[i][j][l];
        }
    }
    out
}
