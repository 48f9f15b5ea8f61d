//! The state-space model of the smoothing spline and its small dense algebra: the m-fold
//! integrated white noise in scaled state units ([`model`], [`prior`]), the prediction
//! x_k|k−1 = F x_k−1|k−1 ([`predict`]), the covariance propagation P⁺ = F P Fᵀ + Q
//! ([`propagate`]), the measurement update ([`update_covariance`]) and the
//! Rauch–Tung–Striebel gain C = P_k|k Fᵀ P_k+1|k⁻¹ ([`smoother_gain`]). D = m is the state
//! dimension; every matrix is a `[[f64; D]; D]` on the stack.

// the factorisation and the triangular solves address rows and columns by index
#![allow(clippy::needless_range_loop)]

/// A D × D matrix, row-major: `m[i][j]`.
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

#[cfg(test)]
mod tests {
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
}
