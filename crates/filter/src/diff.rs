//! Derivatives of uniformly sampled signals.
//!
//! With `h = dt`:
//!
//! | method | interior | end frames |
//! |---|---|---|
//! | [`Method::Central`] (2nd order) | `x' = (x₊₁ − x₋₁)/2h`, `x'' = (x₊₁ − 2x₀ + x₋₁)/h²` | `x'₀ = (−3x₀ + 4x₁ − x₂)/2h`, `x''₀ = (2x₀ − 5x₁ + 4x₂ − x₃)/h²` (mirrored at the last frame) |
//! | [`Method::FivePoint`] (4th order) | `x' = (−x₊₂ + 8x₊₁ − 8x₋₁ + x₋₂)/12h`, `x'' = (−x₊₂ + 16x₊₁ − 30x₀ + 16x₋₁ − x₋₂)/12h²` | 4th-order one-sided: `x'₀ = (−25x₀ + 48x₁ − 36x₂ + 16x₃ − 3x₄)/12h`, `x'₁ = (−3x₀ − 10x₁ + 18x₂ − 6x₃ + x₄)/12h`, `x''₀ = (45x₀ − 154x₁ + 214x₂ − 156x₃ + 61x₄ − 10x₅)/12h²`, `x''₁ = (10x₀ − 15x₁ − 4x₂ + 14x₃ − 6x₄ + x₅)/12h²` |
//! | [`Method::SavitzkyGolay`] | derivative of the least-squares polynomial of degree `polyorder` over a centred window | the polynomial fitted to the first/last full window, evaluated at the end frame (SciPy's `savgol_filter(mode="interp")`) |
//!
//! Every end frame therefore has a derivative of the same order of accuracy as the interior
//! (no dropped or copied frames). Central and five-point differences are exact for polynomials
//! of degree ≤ 2 and ≤ 4 respectively; Savitzky–Golay is exact for degree ≤ `polyorder` and also
//! smooths.

use serde::{Deserialize, Serialize};

use crate::error::{FilterError, Result};

/// A differentiation method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Three-point central differences, second-order one-sided at the ends.
    #[default]
    Central,
    /// Five-point central differences, fourth-order one-sided at the ends.
    FivePoint,
    /// Savitzky–Golay: derivative of a local least-squares polynomial.
    SavitzkyGolay {
        /// Odd window length (≥ 3, > polyorder).
        window: usize,
        /// Polynomial degree (≥ derivative order, ≤ 10).
        polyorder: usize,
    },
}

/// Derivative of order `order` (1 or 2) of `signal` sampled every `dt` seconds.
///
/// The output has the same length as the input. Errors for an order other than 1 or 2, a
/// non-positive `dt`, or a signal shorter than the stencil (Central: 3 samples for the first
/// derivative, 4 for the second; FivePoint: 5 and 6; Savitzky–Golay: the window).
pub fn derivative(signal: &[f64], dt: f64, order: usize, method: Method) -> Result<Vec<f64>> {
    if order != 1 && order != 2 {
        return Err(FilterError::InvalidDerivativeOrder(order));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(FilterError::InvalidStep(dt));
    }
    let n = signal.len();
    let need = |method: &'static str, needed: usize| {
        if n < needed {
            Err(FilterError::TooShortForStencil {
                method,
                needed,
                len: n,
            })
        } else {
            Ok(())
        }
    };
    let x = signal;
    let mut d = vec![0.0; n];
    match (method, order) {
        (Method::Central, 1) => {
            need("central first derivative", 3)?;
            let s = 1.0 / (2.0 * dt);
            for i in 1..n - 1 {
                d[i] = (x[i + 1] - x[i - 1]) * s;
            }
            d[0] = (-3.0 * x[0] + 4.0 * x[1] - x[2]) * s;
            d[n - 1] = (3.0 * x[n - 1] - 4.0 * x[n - 2] + x[n - 3]) * s;
        }
        (Method::Central, _) => {
            need("central second derivative", 4)?;
            let s = 1.0 / (dt * dt);
            for i in 1..n - 1 {
                d[i] = (x[i + 1] - 2.0 * x[i] + x[i - 1]) * s;
            }
            d[0] = (2.0 * x[0] - 5.0 * x[1] + 4.0 * x[2] - x[3]) * s;
            d[n - 1] = (2.0 * x[n - 1] - 5.0 * x[n - 2] + 4.0 * x[n - 3] - x[n - 4]) * s;
        }
        (Method::FivePoint, 1) => {
            need("five-point first derivative", 5)?;
            let s = 1.0 / (12.0 * dt);
            for i in 2..n - 2 {
                d[i] = (-x[i + 2] + 8.0 * x[i + 1] - 8.0 * x[i - 1] + x[i - 2]) * s;
            }
            let e0 = [-25.0, 48.0, -36.0, 16.0, -3.0];
            let e1 = [-3.0, -10.0, 18.0, -6.0, 1.0];
            d[0] = dot(&e0, &x[..5]) * s;
            d[1] = dot(&e1, &x[..5]) * s;
            // Mirror: reversed samples, odd derivative changes sign.
            d[n - 1] = -dot_rev(&e0, &x[n - 5..]) * s;
            d[n - 2] = -dot_rev(&e1, &x[n - 5..]) * s;
        }
        (Method::FivePoint, _) => {
            need("five-point second derivative", 6)?;
            let s = 1.0 / (12.0 * dt * dt);
            for i in 2..n - 2 {
                d[i] = (-x[i + 2] + 16.0 * x[i + 1] - 30.0 * x[i] + 16.0 * x[i - 1] - x[i - 2]) * s;
            }
            let e0 = [45.0, -154.0, 214.0, -156.0, 61.0, -10.0];
            let e1 = [10.0, -15.0, -4.0, 14.0, -6.0, 1.0];
            d[0] = dot(&e0, &x[..6]) * s;
            d[1] = dot(&e1, &x[..6]) * s;
            d[n - 1] = dot_rev(&e0, &x[n - 6..]) * s;
            d[n - 2] = dot_rev(&e1, &x[n - 6..]) * s;
        }
        (Method::SavitzkyGolay { window, polyorder }, _) => {
            if window < 3 || window % 2 == 0 || polyorder >= window || polyorder < order {
                return Err(FilterError::InvalidSavitzkyGolay { window, polyorder });
            }
            if polyorder > 10 {
                return Err(FilterError::InvalidSavitzkyGolay { window, polyorder });
            }
            need("Savitzky–Golay", window)?;
            let half = window / 2;
            let scale = 1.0 / dt.powi(order as i32);
            let centre = savgol_weights(window, polyorder, order, half)
                .ok_or(FilterError::InvalidSavitzkyGolay { window, polyorder })?;
            for i in half..n - half {
                d[i] = dot(&centre, &x[i - half..i + half + 1]) * scale;
            }
            for p in 0..half {
                let w = savgol_weights(window, polyorder, order, p)
                    .ok_or(FilterError::InvalidSavitzkyGolay { window, polyorder })?;
                d[p] = dot(&w, &x[..window]) * scale;
                let q = window - 1 - p;
                let w = savgol_weights(window, polyorder, order, q)
                    .ok_or(FilterError::InvalidSavitzkyGolay { window, polyorder })?;
                d[n - window + q] = dot(&w, &x[n - window..]) * scale;
            }
        }
    }
    Ok(d)
}

fn dot(c: &[f64], x: &[f64]) -> f64 {
    c.iter().zip(x.iter()).map(|(a, b)| a * b).sum()
}

/// `Σ c_k x[len−1−k]`.
fn dot_rev(c: &[f64], x: &[f64]) -> f64 {
    c.iter().zip(x.iter().rev()).map(|(a, b)| a * b).sum()
}

/// Weights `w` (in samples, before dividing by `dtᵒʳᵈᵉʳ`) such that `Σ w_j x_j` is the
/// `deriv`-th derivative at window position `pos` of the least-squares polynomial of degree
/// `polyorder` through the window's samples.
fn savgol_weights(window: usize, polyorder: usize, deriv: usize, pos: usize) -> Option<Vec<f64>> {
    // Abscissae scaled by `half` for conditioning: u_j = (j − pos)/s.
    let s = (window / 2).max(1) as f64;
    let p = polyorder + 1;
    let u: Vec<f64> = (0..window).map(|j| (j as f64 - pos as f64) / s).collect();
    // Normal matrix G = Aᵀ A, A_{jk} = u_j^k.
    let mut g = vec![vec![0.0; p]; p];
    for &uj in &u {
        let mut pw = vec![1.0; 2 * p - 1];
        for k in 1..2 * p - 1 {
            pw[k] = pw[k - 1] * uj;
        }
        for (r, row) in g.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v += pw[r + c];
            }
        }
    }
    // Solve G y = e_deriv; then w_j = deriv! · (A y)_j / s^deriv (G symmetric).
    let mut rhs = vec![0.0; p];
    rhs[deriv] = 1.0;
    let y = solve_dense(g, rhs)?;
    let fact: f64 = (1..=deriv).map(|k| k as f64).product();
    Some(
        u.iter()
            .map(|&uj| {
                let mut acc = 0.0;
                let mut pw = 1.0;
                for yk in &y {
                    acc += yk * pw;
                    pw *= uj;
                }
                acc * fact / s.powi(deriv as i32)
            })
            .collect(),
    )
}

/// Gaussian elimination with partial pivoting; None if singular.
fn solve_dense(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for col in 0..n {
        let piv = (col..n).max_by(|&i, &j| {
            a[i][col]
                .abs()
                .partial_cmp(&a[j][col].abs())
                .unwrap_or(std::cmp::Ordering::Equal)
        })?;
        if a[piv][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for r in col + 1..n {
            let f = a[r][col] / a[col][col];
            let pivot_row = a[col].clone();
            for (v, p) in a[r][col..].iter_mut().zip(pivot_row[col..].iter()) {
                *v -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Polynomial `Σ c_k t^k` and its closed-form first and second derivatives.
    fn poly(c: &[f64], t: f64) -> (f64, f64, f64) {
        let mut v = 0.0;
        let mut d1 = 0.0;
        let mut d2 = 0.0;
        for (k, &ck) in c.iter().enumerate() {
            let k = k as i32;
            v += ck * t.powi(k);
            if k >= 1 {
                d1 += ck * k as f64 * t.powi(k - 1);
            }
            if k >= 2 {
                d2 += ck * (k * (k - 1)) as f64 * t.powi(k - 2);
            }
        }
        (v, d1, d2)
    }

    fn check_exact(method: Method, coeffs: &[f64], n: usize, dt: f64, tol: f64) {
        let t0 = -0.37;
        let x: Vec<f64> = (0..n).map(|i| poly(coeffs, t0 + i as f64 * dt).0).collect();
        for order in [1, 2] {
            let d = derivative(&x, dt, order, method).expect("ok");
            for (i, di) in d.iter().enumerate() {
                let (_, e1, e2) = poly(coeffs, t0 + i as f64 * dt);
                let e = if order == 1 { e1 } else { e2 };
                assert!(
                    (di - e).abs() < tol * (1.0 + e.abs()),
                    "{method:?} order {order} frame {i}/{n}: {di} vs {e}"
                );
            }
        }
    }

    #[test]
    fn central_is_exact_for_quadratics_including_ends() {
        check_exact(Method::Central, &[1.5, -2.0, 3.0], 12, 0.1, 1e-9);
        check_exact(Method::Central, &[1.5, -2.0, 3.0], 4, 0.01, 1e-7);
    }

    #[test]
    fn five_point_is_exact_for_quartics_including_ends() {
        check_exact(
            Method::FivePoint,
            &[1.0, 0.5, -2.0, 3.0, -1.25],
            15,
            0.05,
            1e-8,
        );
        check_exact(
            Method::FivePoint,
            &[1.0, 0.5, -2.0, 3.0, -1.25],
            6,
            0.1,
            1e-8,
        );
    }

    #[test]
    fn five_point_second_derivative_exact_for_quintics_at_ends() {
        // The one-sided six-point second-derivative stencils are exact to degree 5; the
        // interior five-point stencil to degree 5 as well (odd error term vanishes).
        let c = [0.2, -1.0, 0.5, 2.0, -0.7, 0.3];
        let dt = 0.1;
        let x: Vec<f64> = (0..20).map(|i| poly(&c, i as f64 * dt).0).collect();
        let d = derivative(&x, dt, 2, Method::FivePoint).expect("ok");
        for (i, di) in d.iter().enumerate() {
            let e = poly(&c, i as f64 * dt).2;
            assert!((di - e).abs() < 1e-7 * (1.0 + e.abs()), "frame {i}");
        }
    }

    #[test]
    fn savitzky_golay_is_exact_for_polynomials_of_its_degree() {
        let m = Method::SavitzkyGolay {
            window: 9,
            polyorder: 3,
        };
        check_exact(m, &[0.3, -1.0, 2.0, 0.8], 30, 0.02, 1e-7);
        let m = Method::SavitzkyGolay {
            window: 11,
            polyorder: 5,
        };
        check_exact(m, &[0.3, -1.0, 2.0, 0.8, -0.4, 0.1], 11, 0.1, 1e-6);
    }

    #[test]
    fn sine_derivatives_converge_at_the_expected_order_ends_included() {
        // x = sin(ωt + φ): x' = ω cos, x'' = −ω² sin (φ keeps the end derivatives non-zero).
        let w = 2.0 * std::f64::consts::PI * 2.0;
        let max_err = |method: Method, dt: f64, order: usize| {
            let n = (1.0 / dt).round() as usize + 1;
            let x: Vec<f64> = (0..n).map(|i| (w * i as f64 * dt + 0.3).sin()).collect();
            let d = derivative(&x, dt, order, method).expect("ok");
            d.iter()
                .enumerate()
                .map(|(i, v)| {
                    let t = i as f64 * dt;
                    let e = if order == 1 {
                        w * (w * t + 0.3).cos()
                    } else {
                        -w * w * (w * t + 0.3).sin()
                    };
                    (v - e).abs()
                })
                .fold(0.0, f64::max)
        };
        for order in [1, 2] {
            let r = max_err(Method::Central, 0.002, order) / max_err(Method::Central, 0.001, order);
            assert!(r > 3.5 && r < 4.5, "central order {order}: ratio {r}");
            let r =
                max_err(Method::FivePoint, 0.004, order) / max_err(Method::FivePoint, 0.002, order);
            // → 16 as h → 0 (approached from above: the one-sided h⁵ term is still visible).
            assert!(r > 14.0 && r < 19.0, "five-point order {order}: ratio {r}");
            assert!(max_err(Method::FivePoint, 0.005, order) < 1e-3 * w.powi(order as i32));
        }
    }

    #[test]
    fn rejects_bad_arguments() {
        let x = [0.0, 1.0, 2.0];
        assert!(matches!(
            derivative(&x, 0.1, 3, Method::Central),
            Err(FilterError::InvalidDerivativeOrder(3))
        ));
        assert!(matches!(
            derivative(&x, 0.0, 1, Method::Central),
            Err(FilterError::InvalidStep(_))
        ));
        assert!(matches!(
            derivative(&x, 0.1, 2, Method::Central),
            Err(FilterError::TooShortForStencil { needed: 4, .. })
        ));
        assert!(matches!(
            derivative(&x, 0.1, 1, Method::FivePoint),
            Err(FilterError::TooShortForStencil { needed: 5, .. })
        ));
        let sg = Method::SavitzkyGolay {
            window: 4,
            polyorder: 2,
        };
        assert!(matches!(
            derivative(&[0.0; 10], 0.1, 1, sg),
            Err(FilterError::InvalidSavitzkyGolay { .. })
        ));
    }
}
