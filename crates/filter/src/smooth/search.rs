//! The likelihood search over log₁₀ λ: a coarse grid of [`GRID_STEPS`] + 1 points, each
//! pass pruned by the best value so far, then Brent's method in the two grid cells around
//! the best point, to [`SEARCH_TOL`]. [`Brent`] is the method as a resumable state machine,
//! so that the lane searches ([`crate::smooth_lanes`]) take exactly the same steps.

/// Tolerance of the likelihood search in log₁₀ λ (a factor 10^0.005 ≈ 1.2 % in λ).
pub(crate) const SEARCH_TOL: f64 = 0.005;

/// Cells of the coarse grid of [`search`] (GRID_STEPS + 1 points).
pub(crate) const GRID_STEPS: usize = 8;

/// Point i of the coarse grid of [`search`] over [lo, hi] (log₁₀ λ).
#[inline(always)]
pub(crate) fn grid_point(lo: f64, hi: f64, i: usize) -> f64 {
    lo + (hi - lo) * i as f64 / GRID_STEPS as f64
}

/// Minimises `objective` over [lo, hi]: a coarse grid of 9 points, then Brent's method
/// (parabolic interpolation, golden-section steps where a parabola is not trusted) in the
/// two grid cells around the best point, to [`SEARCH_TOL`]. An objective value that is not
/// finite (a failed filter pass) only ever triggers golden-section steps.
pub(crate) fn search(objective: &dyn Fn(f64, f64) -> f64, lo: f64, hi: f64) -> f64 {
    let mut best = (hi, f64::INFINITY);
    // From the largest λ down, each pass pruned by the best value so far (`kalman`): the
    // smallest λ, whose filter transient lasts longest, rarely run to the end. Only the best
    // grid point matters, and pruning never changes which one it is.
    for i in (0..=GRID_STEPS).rev() {
        let ll = grid_point(lo, hi, i);
        let v = objective(ll, best.1);
        if v < best.1 {
            best = (ll, v);
        }
    }
    let w = (hi - lo) / GRID_STEPS as f64;
    let (a, b) = ((best.0 - w).max(lo), (best.0 + w).min(hi));
    let exact = |ll: f64| objective(ll, f64::INFINITY);
    brent(&exact, a, b, best, SEARCH_TOL)
}

/// Brent's minimisation (R. P. Brent, *Algorithms for Minimization without Derivatives*,
/// 1973, ch. 5) on [a, b] starting from the known point `start` = (x, f(x)) inside it.
fn brent(objective: &dyn Fn(f64) -> f64, a: f64, b: f64, start: (f64, f64), tol: f64) -> f64 {
    let mut m = Brent::new(a, b, start, tol);
    while let Some(u) = m.next_point() {
        m.tell(objective(u));
    }
    m.x
}

/// Brent's method as a resumable state machine: [`Brent::next_point`] gives the point to
/// evaluate next (`None` once converged, the minimiser then in `x`), [`Brent::tell`] takes
/// its value. Driving it point by point is what lets several searches run in lockstep
/// ([`crate::smooth_lanes`]) and still take exactly the steps of [`brent`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Brent {
    a: f64,
    b: f64,
    pub(crate) x: f64,
    fx: f64,
    w: f64,
    fw: f64,
    v: f64,
    fv: f64,
    d: f64,
    e: f64,
    tol: f64,
    iterations: usize,
    u: f64,
}

impl Brent {
    pub(crate) fn new(a: f64, b: f64, start: (f64, f64), tol: f64) -> Brent {
        let (x, fx) = start;
        Brent {
            a,
            b,
            x,
            fx,
            w: x,
            fw: fx,
            v: x,
            fv: fx,
            d: 0.0,
            e: 0.0,
            tol,
            iterations: 0,
            u: x,
        }
    }

    /// The next point to evaluate, or `None` when the search has converged (at most 100
    /// evaluations).
    pub(crate) fn next_point(&mut self) -> Option<f64> {
        if self.iterations >= 100 {
            return None;
        }
        let cgold = 0.5 * (3.0 - 5f64.sqrt());
        let (a, b, x) = (self.a, self.b, self.x);
        let xm = 0.5 * (a + b);
        let tol1 = self.tol + 1e-12 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            return None;
        }
        let (fx, w, fw, v, fv) = (self.fx, self.w, self.fw, self.v, self.fv);
        let mut golden = true;
        if self.e.abs() > tol1 && fx.is_finite() && fw.is_finite() && fv.is_finite() {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            let etemp = self.e;
            if p.abs() < (0.5 * q * etemp).abs() && p > q * (a - x) && p < q * (b - x) {
                self.e = self.d;
                self.d = p / q;
                let u = x + self.d;
                if u - a < tol2 || b - u < tol2 {
                    self.d = tol1.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            self.e = if x >= xm { a - x } else { b - x };
            self.d = cgold * self.e;
        }
        let d = self.d;
        self.u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        Some(self.u)
    }

    /// The objective's value at the point [`Brent::next_point`] gave last.
    pub(crate) fn tell(&mut self, fu: f64) {
        let u = self.u;
        self.iterations += 1;
        if fu <= self.fx {
            if u >= self.x {
                self.a = self.x;
            } else {
                self.b = self.x;
            }
            (self.v, self.fv) = (self.w, self.fw);
            (self.w, self.fw) = (self.x, self.fx);
            (self.x, self.fx) = (u, fu);
        } else {
            if u < self.x {
                self.a = u;
            } else {
                self.b = u;
            }
            if fu <= self.fw || self.w == self.x {
                (self.v, self.fv) = (self.w, self.fw);
                (self.w, self.fw) = (u, fu);
            } else if fu <= self.fv || self.v == self.x || self.v == self.w {
                (self.v, self.fv) = (u, fu);
            }
        }
    }
}
