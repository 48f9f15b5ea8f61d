//! [`SparseSolver`]: a model's block-sparse C_q, the banded envelope Cholesky of G.

use super::symbolic::SparseSymbolic;
use super::{check_metric_size, FrameBuffers, Sealed, Solver};
use crate::error::ProjectionError;
use crate::metric::Metric;
use natcoord::{Model, NB};
use std::sync::Arc;

/// Sparse/banded solver for a [`Model`] with a body-block metric ([`Metric::new`]): C_q by
/// the constant-Hessian plan of the model's [`SparseSymbolic`] analysis, Y = W⁻¹C_qᵀ per
/// body block (12 multiplications per 3-block for the Kronecker metrics), G formed only
/// where two rows share a body, in an order that makes it banded, and factored by a
/// hand-written envelope Cholesky in place. No allocation per frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct SparseSolver;

impl Sealed for SparseSolver {}

/// Per-thread buffers of [`SparseSolver`], with the model's symbolic analysis (shared by
/// the clones of a workspace).
#[derive(Clone, Debug)]
pub struct SparseWorkspace {
    frame: FrameBuffers,
    sym: Arc<SparseSymbolic>,
    /// C_q as one 12-vector per (row, body) pair of the symbolic analysis.
    jvals: Vec<f64>,
    /// Y = (W⁻¹C_qᵀ)ᵀ, one 12-vector per (row, body) pair.
    y: Vec<f64>,
    /// G in the banded order and, after factorisation, its Cholesky factor: the lower
    /// triangle's envelope row by row (skyline storage), row i holding columns
    /// `first[i]..=i` from `row_start[i]` — the envelope's entries only, never m × m.
    g: Vec<f64>,
    /// Where each row of the envelope starts in `g` (m + 1 entries).
    row_start: Vec<usize>,
    /// Diagonal of G before factorisation (m).
    gdiag: Vec<f64>,
    /// 1 / L_ii of the factor (m).
    dinv: Vec<f64>,
    /// The right-hand side in the banded order during the solves (m).
    z: Vec<f64>,
}

impl SparseWorkspace {
    /// A workspace for `model` with its symbolic analysis `sym`.
    pub(crate) fn with_symbolic(model: &Model, sym: SparseSymbolic) -> SparseWorkspace {
        let (n, m) = (model.n_coords(), model.n_constraints());
        let np = sym.n_pairs();
        let mut row_start = Vec::with_capacity(m + 1);
        row_start.push(0);
        for i in 0..m {
            row_start.push(row_start[i] + i + 1 - sym.first[i]);
        }
        SparseWorkspace {
            frame: FrameBuffers::new(n, m),
            sym: Arc::new(sym),
            jvals: vec![0.0; NB * np],
            y: vec![0.0; NB * np],
            g: vec![0.0; row_start[m]],
            row_start,
            gdiag: vec![0.0; m],
            dinv: vec![0.0; m],
            z: vec![0.0; m],
        }
    }

    /// Number of coordinates n this workspace is sized for.
    pub fn n_coords(&self) -> usize {
        self.frame.n
    }

    /// Number of constraint rows m this workspace is sized for.
    pub fn n_constraints(&self) -> usize {
        self.frame.m
    }

    /// The symbolic analysis of the model (row order, envelope, flop counts).
    pub fn symbolic(&self) -> &SparseSymbolic {
        &self.sym
    }
}

/// 12-dot product with four independent accumulators (vectorisable, short dependency chain).
#[inline(always)]
fn dot12(a: &[f64], b: &[f64]) -> f64 {
    let (a, b) = (&a[..NB], &b[..NB]);
    let mut s = [0.0f64; 4];
    for k in 0..3 {
        for l in 0..4 {
            s[l] += a[4 * k + l] * b[4 * k + l];
        }
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// Dot product of two equal-length slices with four accumulators.
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let mut s = [0.0f64; 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            s[l] += x[l] * y[l];
        }
    }
    let mut t = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        t += x * y;
    }
    (s[0] + s[1]) + (s[2] + s[3]) + t
}

/// C_q at q by the constant-Hessian plan, as the row–body 12-vectors of the symbolic
/// analysis (the structurally zero slots were zeroed when the workspace was made).
fn sparse_jacobian(sym: &SparseSymbolic, q: &[f64], cv: &mut [f64]) {
    for t in 0..sym.tgt_off.len() {
        let mut v = sym.tgt_const[t];
        for k in sym.tgt_ptr[t]..sym.tgt_ptr[t + 1] {
            let (a, s) = (sym.term_coef[k], sym.term_src[k]);
            let x = &q[s..s + 3];
            v[0] += a * x[0];
            v[1] += a * x[1];
            v[2] += a * x[2];
        }
        let o = sym.tgt_off[t];
        cv[o..o + 3].copy_from_slice(&v);
    }
}

/// Y = W⁻¹ C_qᵀ per pair. Returns true when every W⁻¹ block maps each 3-block onto itself
/// (identity, diagonal K_b): then y has the sparsity of C_q.
fn form_y(sym: &SparseSymbolic, metric: &Metric, cv: &[f64], yv: &mut [f64]) -> bool {
    let mut diag = true;
    for (p, &b) in sym.pair_body.iter().enumerate() {
        let cp = &cv[NB * p..NB * p + NB];
        let yp = &mut yv[NB * p..NB * p + NB];
        if metric.is_identity() {
            yp.copy_from_slice(cp);
        } else if let Some(k) = metric.kron_inverse(b) {
            let kdiag = (0..4).all(|a| (0..4).all(|c| a == c || k[4 * a + c] == 0.0));
            if kdiag {
                for a in 0..4 {
                    let kaa = k[5 * a];
                    for d in 0..3 {
                        yp[3 * a + d] = kaa * cp[3 * a + d];
                    }
                }
            } else {
                diag = false;
                let mut acc = [0.0f64; NB];
                let mut bits = sym.pair_mask[p];
                while bits != 0 {
                    let beta = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let cb = [cp[3 * beta], cp[3 * beta + 1], cp[3 * beta + 2]];
                    for a in 0..4 {
                        let kab = k[4 * a + beta];
                        for d in 0..3 {
                            acc[3 * a + d] += kab * cb[d];
                        }
                    }
                }
                yp.copy_from_slice(&acc);
            }
        } else {
            diag = false;
            let blk = metric.winv_block(b);
            for (i, yi) in yp.iter_mut().enumerate() {
                *yi = dot12(&blk[i * NB..i * NB + NB], cp);
            }
        }
    }
    diag
}

impl SparseWorkspace {
    /// G in the banded order, only inside the envelope (only the 3-blocks both pairs have
    /// when `diag`); its diagonal into `gdiag`.
    fn form_g(&mut self, diag: bool) {
        let (sym, m) = (&*self.sym, self.frame.m);
        let (cv, yv) = (&self.jvals, &self.y);
        for i in 0..m {
            let fi = sym.first[i];
            let grow = &mut self.g[self.row_start[i]..self.row_start[i + 1]];
            grow.fill(0.0);
            for e in sym.g_ptr[i]..sym.g_ptr[i + 1] {
                let mut acc = 0.0;
                for &(pa, pb) in &sym.g_pp[sym.g_pp_ptr[e]..sym.g_pp_ptr[e + 1]] {
                    let mut bits = sym.pair_mask[pa];
                    if diag {
                        bits &= sym.pair_mask[pb];
                    }
                    let (ca, yb) = (&cv[NB * pa..NB * pa + NB], &yv[NB * pb..NB * pb + NB]);
                    while bits != 0 {
                        let o = 3 * bits.trailing_zeros() as usize;
                        bits &= bits - 1;
                        acc += ca[o] * yb[o] + ca[o + 1] * yb[o + 1] + ca[o + 2] * yb[o + 2];
                    }
                }
                grow[sym.g_col[e] - fi] = acc;
            }
            self.gdiag[i] = grow[i - fi];
        }
    }

    /// The envelope Cholesky G = L Lᵀ in place (row-oriented), 1/L_ii into `dinv`. False
    /// when a pivot d_i ≤ `rank_tolerance` · G_ii or is not finite.
    fn cholesky(&mut self, rank_tolerance: f64) -> bool {
        let (sym, m) = (&*self.sym, self.frame.m);
        let (dinv, rs) = (&mut self.dinv, &self.row_start);
        for i in 0..m {
            let fi = sym.first[i];
            // rows before i (done), row i: columns fi..=i
            let (done, rest) = self.g.split_at_mut(rs[i]);
            let gi = &mut rest[..rs[i + 1] - rs[i]];
            for j in fi..i {
                let (fj, k0) = (sym.first[j], fi.max(sym.first[j]));
                let gj = &done[rs[j]..rs[j + 1]];
                let s = gi[j - fi] - dot(&gi[k0 - fi..j - fi], &gj[k0 - fj..j - fj]);
                gi[j - fi] = s * dinv[j];
            }
            let d = gi[i - fi] - dot(&gi[..i - fi], &gi[..i - fi]);
            if !(d > rank_tolerance * self.gdiag[i]) || !d.is_finite() {
                return false;
            }
            let l = d.sqrt();
            gi[i - fi] = l;
            dinv[i] = 1.0 / l;
        }
        true
    }

    /// z ← G⁻¹ z by the two triangular solves with the factor, in the banded order.
    fn solve(&mut self) {
        let (sym, m) = (&*self.sym, self.frame.m);
        let (g, dinv, z, rs) = (&self.g, &self.dinv, &mut self.z, &self.row_start);
        // row i's entries left of the diagonal: columns first[i]..i
        let off = |i: usize| &g[rs[i]..rs[i + 1] - 1];
        // L z' = z
        for i in 0..m {
            let fi = sym.first[i];
            let s = z[i] - dot(off(i), &z[fi..i]);
            z[i] = s * dinv[i];
        }
        // Lᵀ λ = z'
        for i in (0..m).rev() {
            let fi = sym.first[i];
            let zi = z[i] * dinv[i];
            z[i] = zi;
            for (zk, lk) in z[fi..i].iter_mut().zip(off(i)) {
                *zk -= lk * zi;
            }
        }
    }
}

impl Solver<Model> for SparseSolver {
    type Workspace = SparseWorkspace;

    fn workspace(&self, c: &Model) -> SparseWorkspace {
        SparseWorkspace::with_symbolic(c, SparseSymbolic::new(c))
    }

    fn check_metric(&self, c: &Model, metric: &Metric) -> Result<(), ProjectionError> {
        check_metric_size(metric, c.n_coords())?;
        if metric.block_size() != NB {
            return Err(ProjectionError::Metric {
                metric: metric.name(),
                message: format!(
                    "the sparse solver needs one {NB}×{NB} block per body (Metric::new), \
                     not blocks of {}",
                    metric.block_size()
                ),
            });
        }
        Ok(())
    }

    fn check_workspace(&self, c: &Model, ws: &SparseWorkspace) -> Result<(), ProjectionError> {
        ws.frame.check(c.n_coords(), c.n_constraints(), "sparse")
    }

    fn buffers<'w>(&self, ws: &'w mut SparseWorkspace) -> &'w mut FrameBuffers {
        &mut ws.frame
    }

    fn jacobian(&self, _c: &Model, q: &[f64], ws: &mut SparseWorkspace) {
        sparse_jacobian(&ws.sym, &q[..ws.frame.n], &mut ws.jvals);
    }

    fn factor_jacobian(
        &self,
        metric: &Metric,
        rank_tolerance: f64,
        ws: &mut SparseWorkspace,
    ) -> bool {
        let diag = form_y(&ws.sym, metric, &ws.jvals, &mut ws.y);
        ws.form_g(diag);
        ws.cholesky(rank_tolerance)
    }

    fn jacobian_mul(&self, ws: &mut SparseWorkspace, x: &[f64]) {
        let sym = &*ws.sym;
        let cv = &ws.jvals;
        for i in 0..ws.frame.m {
            let mut acc = 0.0;
            for p in sym.pair_ptr[i]..sym.pair_ptr[i + 1] {
                let o = NB * sym.pair_body[p];
                acc += dot12(&cv[NB * p..NB * p + NB], &x[o..o + NB]);
            }
            ws.frame.rhs[sym.perm[i]] = acc;
        }
    }

    fn correct(&self, ws: &mut SparseWorkspace, x: &mut [f64]) {
        for (i, &r) in ws.sym.perm.iter().enumerate() {
            ws.z[i] = ws.frame.rhs[r];
        }
        ws.solve();
        // x ← x − Yᵀλ, λ back in model order in rhs
        let sym = &*ws.sym;
        let yv = &ws.y;
        for i in 0..ws.frame.m {
            let lam = ws.z[i];
            ws.frame.rhs[sym.perm[i]] = lam;
            for p in sym.pair_ptr[i]..sym.pair_ptr[i + 1] {
                let o = NB * sym.pair_body[p];
                for (xk, yk) in x[o..o + NB].iter_mut().zip(&yv[NB * p..NB * p + NB]) {
                    *xk -= lam * yk;
                }
            }
        }
    }
}
