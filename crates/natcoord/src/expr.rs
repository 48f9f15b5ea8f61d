//! Linear vector expressions of the natural coordinates and the scalar-product constraint
//! (METHOD.md equations 3–5).
//!
//! Every vector the method uses — a basic point, a unit vector, a point difference
//! r_j − r_i, a point with local coordinates, a constant ground vector — is *linear* in q:
//! a(q) = Σ_k α_k q[s_k .. s_k+3] + a₀. Every constraint is a scalar product of two such
//! vectors minus a constant, C = a(q)·b(q) − c, so its gradient and its velocity-dependent
//! acceleration term have closed forms:
//!
//! * C_q = Σ_k α_k b(q)ᵀ at block s_k + Σ_l β_l a(q)ᵀ at block t_l   (eq. 4)
//! * Q_d = −(dC_q/dt) q̇ = −2 ȧ·ḃ                                        (eq. 5)

use serde::{Deserialize, Serialize};

/// Most terms a vector expression may hold (a point with local coordinates on one body has
/// four; a difference of two such points has eight).
pub const MAX_TERMS: usize = 8;

/// One term α · q[start .. start + 3] of a [`Vec3Expr`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Term {
    /// Index of the first of the three coordinates of the block in q.
    pub start: usize,
    /// Coefficient α.
    pub coef: f64,
}

/// A 3-vector linear in q: a(q) = Σ α_k q[s_k..s_k+3] + a₀. Fixed capacity, no allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec3Expr {
    terms: [Term; MAX_TERMS],
    len: usize,
    /// The constant part a₀ (e.g. a ground point or a fixed global direction).
    pub constant: [f64; 3],
}

impl Default for Vec3Expr {
    fn default() -> Self {
        Self::zero()
    }
}

impl Vec3Expr {
    /// The zero vector.
    pub const fn zero() -> Self {
        Vec3Expr {
            terms: [Term {
                start: 0,
                coef: 0.0,
            }; MAX_TERMS],
            len: 0,
            constant: [0.0; 3],
        }
    }

    /// A constant vector.
    pub fn constant(v: [f64; 3]) -> Self {
        let mut e = Self::zero();
        e.constant = v;
        e
    }

    /// The coordinate block starting at `start`.
    pub fn block(start: usize) -> Self {
        let mut e = Self::zero();
        e.push(start, 1.0);
        e
    }

    /// Adds α · q[start..start+3]; terms on the same block are merged, zero terms dropped.
    ///
    /// # Panics
    /// If more than [`MAX_TERMS`] distinct blocks are used (a programming error in the
    /// model builder, never reachable from user data: user points have at most 4 terms).
    pub fn push(&mut self, start: usize, coef: f64) {
        if coef == 0.0 {
            return;
        }
        for t in &mut self.terms[..self.len] {
            if t.start == start {
                t.coef += coef;
                return;
            }
        }
        assert!(self.len < MAX_TERMS, "Vec3Expr: too many terms");
        self.terms[self.len] = Term { start, coef };
        self.len += 1;
    }

    /// The terms.
    pub fn terms(&self) -> &[Term] {
        &self.terms[..self.len]
    }

    /// self + s·other.
    pub fn add_scaled(&self, other: &Vec3Expr, s: f64) -> Vec3Expr {
        let mut e = *self;
        for t in other.terms() {
            e.push(t.start, s * t.coef);
        }
        for d in 0..3 {
            e.constant[d] += s * other.constant[d];
        }
        e
    }

    /// a(q).
    #[inline]
    pub fn eval(&self, q: &[f64]) -> [f64; 3] {
        let mut v = self.constant;
        for t in self.terms() {
            v[0] += t.coef * q[t.start];
            v[1] += t.coef * q[t.start + 1];
            v[2] += t.coef * q[t.start + 2];
        }
        v
    }

    /// ȧ = Σ α_k q̇[s_k..] (the constant part has no rate).
    #[inline]
    pub fn eval_rate(&self, qdot: &[f64]) -> [f64; 3] {
        let mut v = [0.0; 3];
        for t in self.terms() {
            v[0] += t.coef * qdot[t.start];
            v[1] += t.coef * qdot[t.start + 1];
            v[2] += t.coef * qdot[t.start + 2];
        }
        v
    }
}

/// Dot product of two 3-vectors.
#[inline]
pub fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product of two 3-vectors.
#[inline]
pub fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean norm of a 3-vector.
#[inline]
pub fn norm(a: &[f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// a − b.
#[inline]
pub fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// What the constant c of a scalar-product constraint means, so that parameter estimation
/// (METHOD.md eq. 9) knows how to average it over a trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ParamKind {
    /// Fixed by definition (unit norm = 1, coincident points = 0, a fixed ground value).
    Fixed,
    /// c = L², the squared length of `a` (= `b`): estimated as the mean of |a| squared.
    SquaredLength,
    /// c = |a||b| cos φ: estimated as the mean cosine times the norms of a and b, each
    /// either 1 (unit vector) or the estimated length of a body ([`NormRef`]).
    Angle {
        /// How |a| is known.
        a_norm: NormRef,
        /// How |b| is known.
        b_norm: NormRef,
    },
}

/// How the norm of a vector expression is known for parameter estimation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum NormRef {
    /// A unit vector (or a constant unit ground direction).
    Unit,
    /// The segment r_j − r_i of body `body` (its length is itself estimated).
    BodyLength(usize),
}

/// C = a(q)·b(q) − c: the one form every constraint of the method takes (eq. 3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalarProduct {
    /// First vector.
    pub a: Vec3Expr,
    /// Second vector.
    pub b: Vec3Expr,
    /// The constant c.
    pub c: f64,
    /// How c is estimated from data.
    pub kind: ParamKind,
}

impl ScalarProduct {
    /// C(q).
    #[inline]
    pub fn eval(&self, q: &[f64]) -> f64 {
        dot(&self.a.eval(q), &self.b.eval(q)) - self.c
    }

    /// The raw scalar product a·b (without −c).
    #[inline]
    pub fn product(&self, q: &[f64]) -> f64 {
        dot(&self.a.eval(q), &self.b.eval(q))
    }

    /// Adds the gradient row ∂C/∂q into `row` (dense, length n; not zeroed here) (eq. 4).
    #[inline]
    pub fn add_gradient(&self, q: &[f64], row: &mut [f64]) {
        let av = self.a.eval(q);
        let bv = self.b.eval(q);
        for t in self.a.terms() {
            for d in 0..3 {
                row[t.start + d] += t.coef * bv[d];
            }
        }
        for t in self.b.terms() {
            for d in 0..3 {
                row[t.start + d] += t.coef * av[d];
            }
        }
    }

    /// Q_d = −(dC_q/dt) q̇ = −2 ȧ·ḃ (eq. 5).
    #[inline]
    pub fn qd_rhs(&self, qdot: &[f64]) -> f64 {
        -2.0 * dot(&self.a.eval_rate(qdot), &self.b.eval_rate(qdot))
    }

    /// The distinct coordinate blocks the gradient touches (for the sparsity pattern).
    pub fn blocks(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .a
            .terms()
            .iter()
            .chain(self.b.terms())
            .map(|t| t.start)
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }
}
