//! The linear algebra of one projection step behind the [`Solver`] trait, and the per-thread
//! [`Workspace`].
//!
//! Every step of the method needs, at a configuration q, the factorisation of
//! G = C_q W⁻¹ C_qᵀ (m × m, symmetric positive definite when C_q has full row rank) and then
//! corrections x ← x − W⁻¹C_qᵀ G⁻¹ r for one or more right-hand sides r (METHOD.md
//! eq. 20–22). Two implementations:
//!
//! * [`DenseSolver`] — any [`Constraints`]: dense C_q, Y = W⁻¹C_qᵀ block by block, G = C_q Y
//!   by a faer product and faer's in-place Cholesky. The reference implementation.
//! * [`SparseSolver`] — a [`Model`]: C_q from its block-sparse rows
//!   ([`Model::jacobian_sparse`]), W⁻¹ applied per body block (12 multiplications per
//!   3-block for the Kronecker metrics), G formed only where two rows share a body, rows
//!   permuted once so that G is banded (rows ordered by the bodies they touch), and a
//!   hand-written envelope (skyline) Cholesky in place. No allocation per frame.
//!
//! A [`Workspace`] holds every buffer of one thread; create it with [`Solver::workspace`]
//! (or [`Workspace::new`] for the default sparse solver of a model) and reuse it for every
//! frame of that thread. Results never depend on what the workspace held before.

use crate::metric::Metric;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::{Accum, MatMut, MatRef, Par};
use natcoord::{Constraints, Model, NB};

/// Per-thread buffers of the projection (sized for one model or constraint set).
pub struct Workspace {
    pub(crate) n: usize,
    pub(crate) m: usize,
    /// Right-hand side / multipliers (m).
    pub(crate) rhs: Vec<f64>,
    /// Second m-vector (Q_d).
    pub(crate) tmp_m: Vec<f64>,
    /// Third m-vector (solver scratch).
    pub(crate) z: Vec<f64>,
    /// Previous iterate (n).
    pub(crate) q_prev: Vec<f64>,
    /// Iterate before a chord step (n).
    pub(crate) q_chord: Vec<f64>,
    /// Dense Jacobian (m × n, row-major) — dense solver.
    pub(crate) jac: Vec<f64>,
    /// Block-sparse Jacobian values — sparse solver.
    pub(crate) jvals: Vec<f64>,
    /// Y = (W⁻¹C_qᵀ)ᵀ: row r is W⁻¹ times row r of C_q (m × n, row-major).
    pub(crate) y: Vec<f64>,
    /// G and, after factorisation, its Cholesky factor in the lower triangle (m × m).
    pub(crate) g: Vec<f64>,
    /// Diagonal of G before factorisation (m).
    pub(crate) gdiag: Vec<f64>,
    /// faer scratch (dense solver).
    pub(crate) stack: Option<MemBuffer>,
    /// Symbolic analysis of the sparse solver.
    pub(crate) sym: Option<SparseSymbolic>,
}

impl Workspace {
    /// A workspace for the default solver of a model ([`SparseSolver`]).
    pub fn new(model: &Model) -> Workspace {
        Solver::<Model>::workspace(&SparseSolver, model)
    }

    fn with_dims(n: usize, m: usize) -> Workspace {
        Workspace {
            n,
            m,
            rhs: vec![0.0; m],
            tmp_m: vec![0.0; m],
            z: vec![0.0; m],
            q_prev: vec![0.0; n],
            q_chord: vec![0.0; n],
            jac: Vec::new(),
            jvals: Vec::new(),
            y: vec![0.0; m * n],
            g: vec![0.0; m * m],
            gdiag: vec![0.0; m],
            stack: None,
            sym: None,
        }
    }

    /// Number of coordinates n this workspace is sized for.
    pub fn n_coords(&self) -> usize {
        self.n
    }

    /// Number of constraint rows m this workspace is sized for.
    pub fn n_constraints(&self) -> usize {
        self.m
    }
}

/// The linear algebra of a projection step. `factor` evaluates and factors
/// G = C_q W⁻¹ C_qᵀ at q; `jacobian_mul` and `correct` then reuse that factorisation for
/// any number of right-hand sides (the position step, q̇ and q̈ of the same frame).
pub trait Solver<C: Constraints + ?Sized>: Sync {
    /// A workspace sized (and symbolically analysed) for `c`.
    fn workspace(&self, c: &C) -> Workspace;

    /// Evaluates C_q at q and factors G = C_q W⁻¹ C_qᵀ into `ws`. Returns false when G is
    /// numerically singular: a pivot d_i ≤ `rank_tolerance` · G_ii, or not finite.
    fn factor(
        &self,
        c: &C,
        metric: &Metric,
        q: &[f64],
        rank_tolerance: f64,
        ws: &mut Workspace,
    ) -> bool;

    /// `ws.rhs` ← C_q x, with the C_q of the last `factor`.
    fn jacobian_mul(&self, ws: &mut Workspace, x: &[f64]);

    /// x ← x − W⁻¹C_qᵀ G⁻¹ r with r = `ws.rhs` (overwritten by λ = G⁻¹ r), using the last
    /// `factor`.
    fn correct(&self, ws: &mut Workspace, x: &mut [f64]);
}

/// Dense reference solver: works for any [`Constraints`] and any [`Metric`].
#[derive(Clone, Copy, Debug, Default)]
pub struct DenseSolver;

fn check_dims(c_n: usize, c_m: usize, metric: &Metric, ws: &Workspace) {
    assert!(
        ws.n == c_n && ws.m == c_m && metric.n_coords() == c_n,
        "projection: workspace ({}×{}) / metric ({}) do not match the constraints ({}×{})",
        ws.m,
        ws.n,
        metric.n_coords(),
        c_m,
        c_n
    );
}

impl<C: Constraints + ?Sized> Solver<C> for DenseSolver {
    fn workspace(&self, c: &C) -> Workspace {
        let (n, m) = (c.n_coords(), c.n_constraints());
        let mut ws = Workspace::with_dims(n, m);
        ws.jac = vec![0.0; m * n];
        let req = llt::factor::cholesky_in_place_scratch::<f64>(m, Par::Seq, Default::default())
            .or(llt::solve::solve_in_place_scratch::<f64>(m, 1, Par::Seq));
        ws.stack = Some(MemBuffer::new(req));
        ws
    }

    fn factor(
        &self,
        c: &C,
        metric: &Metric,
        q: &[f64],
        rank_tolerance: f64,
        ws: &mut Workspace,
    ) -> bool {
        let (n, m) = (c.n_coords(), c.n_constraints());
        check_dims(n, m, metric, ws);
        c.jacobian(q, &mut ws.jac);
        for r in 0..m {
            metric.apply_winv(&ws.jac[r * n..(r + 1) * n], &mut ws.y[r * n..(r + 1) * n]);
        }
        {
            let jm = MatRef::from_row_major_slice(&ws.jac, m, n);
            let ym = MatRef::from_row_major_slice(&ws.y, m, n);
            let gm = MatMut::from_row_major_slice_mut(&mut ws.g, m, m);
            faer::linalg::matmul::matmul(gm, Accum::Replace, jm, ym.transpose(), 1.0, Par::Seq);
        }
        for i in 0..m {
            ws.gdiag[i] = ws.g[i * m + i];
            if !(ws.gdiag[i] > 0.0 && ws.gdiag[i].is_finite()) {
                return false;
            }
        }
        let Some(buf) = ws.stack.as_mut() else {
            panic!("projection: workspace not created by DenseSolver::workspace");
        };
        let gm = MatMut::from_row_major_slice_mut(&mut ws.g, m, m);
        let res = llt::factor::cholesky_in_place(
            gm,
            Default::default(),
            Par::Seq,
            MemStack::new(buf),
            Default::default(),
        );
        if res.is_err() {
            return false;
        }
        (0..m).all(|i| {
            let l = ws.g[i * m + i];
            l.is_finite() && l * l > rank_tolerance * ws.gdiag[i]
        })
    }

    fn jacobian_mul(&self, ws: &mut Workspace, x: &[f64]) {
        let n = ws.n;
        for (r, o) in ws.rhs.iter_mut().enumerate() {
            *o = ws.jac[r * n..(r + 1) * n]
                .iter()
                .zip(x)
                .map(|(a, b)| a * b)
                .sum();
        }
    }

    fn correct(&self, ws: &mut Workspace, x: &mut [f64]) {
        let (n, m) = (ws.n, ws.m);
        let Some(buf) = ws.stack.as_mut() else {
            panic!("projection: workspace not created by DenseSolver::workspace");
        };
        {
            let l = MatRef::from_row_major_slice(&ws.g, m, m);
            let rhs = MatMut::from_column_major_slice_mut(&mut ws.rhs, m, 1);
            llt::solve::solve_in_place(l, rhs, Par::Seq, MemStack::new(buf));
        }
        for r in 0..m {
            let lam = ws.rhs[r];
            for (xi, yi) in x[..n].iter_mut().zip(&ws.y[r * n..(r + 1) * n]) {
                *xi -= lam * yi;
            }
        }
    }
}

/// Symbolic analysis of a model's constraint rows for [`SparseSolver`] (constant per model).
#[derive(Clone, Debug)]
pub struct SparseSymbolic {
    /// Row pointers of the block entries (from `natcoord::JacobianPattern`).
    row_ptr: Vec<usize>,
    /// First column of each 3-block entry.
    blocks: Vec<usize>,
    /// Per row, the bodies it touches: `row_bodies[body_ptr[r]..body_ptr[r + 1]]`.
    body_ptr: Vec<usize>,
    row_bodies: Vec<usize>,
    /// perm[i] = original row at position i of the banded order.
    perm: Vec<usize>,
    /// first[i] = first column of the envelope of permuted row i of G (and of L).
    first: Vec<usize>,
    /// For permuted row i, the columns j (first[i] ≤ j ≤ i) where G is structurally
    /// nonzero: `nz[nz_ptr[i]..nz_ptr[i + 1]]`.
    nz_ptr: Vec<usize>,
    nz: Vec<usize>,
}

impl SparseSymbolic {
    /// Analyses the pattern of a model.
    pub fn new(model: &Model) -> SparseSymbolic {
        let pat = model.pattern();
        let m = model.n_constraints();
        let mut body_ptr = vec![0];
        let mut row_bodies = Vec::new();
        for r in 0..m {
            let mut bs: Vec<usize> = pat.blocks[pat.row_ptr[r]..pat.row_ptr[r + 1]]
                .iter()
                .map(|s| s / NB)
                .collect();
            bs.sort_unstable();
            bs.dedup();
            row_bodies.extend(bs);
            body_ptr.push(row_bodies.len());
        }
        let bodies = |r: usize| &row_bodies[body_ptr[r]..body_ptr[r + 1]];
        // Banded order: by the last body a row touches, then the first, then the row index.
        let mut perm: Vec<usize> = (0..m).collect();
        perm.sort_by_key(|&r| {
            let b = bodies(r);
            (
                b.last().copied().unwrap_or(0),
                b.first().copied().unwrap_or(0),
                r,
            )
        });
        let share = |r: usize, s: usize| bodies(r).iter().any(|b| bodies(s).contains(b));
        let mut first = vec![0; m];
        let mut nz_ptr = vec![0];
        let mut nz = Vec::new();
        for i in 0..m {
            let cols: Vec<usize> = (0..=i).filter(|&j| share(perm[i], perm[j])).collect();
            first[i] = cols.first().copied().unwrap_or(i);
            nz.extend(cols);
            nz_ptr.push(nz.len());
        }
        SparseSymbolic {
            row_ptr: pat.row_ptr.clone(),
            blocks: pat.blocks.clone(),
            body_ptr,
            row_bodies,
            perm,
            first,
            nz_ptr,
            nz,
        }
    }

    /// Number of stored entries of the envelope of L (a measure of the factorisation cost).
    pub fn envelope_size(&self) -> usize {
        self.first.iter().enumerate().map(|(i, f)| i + 1 - f).sum()
    }

    /// Largest half-bandwidth of the envelope.
    pub fn bandwidth(&self) -> usize {
        self.first
            .iter()
            .enumerate()
            .map(|(i, f)| i - f)
            .max()
            .unwrap_or(0)
    }
}

/// Sparse/banded solver for a [`Model`] with a body-block metric ([`Metric::new`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct SparseSolver;

impl Solver<Model> for SparseSolver {
    fn workspace(&self, c: &Model) -> Workspace {
        let (n, m) = (c.n_coords(), c.n_constraints());
        let mut ws = Workspace::with_dims(n, m);
        ws.jvals = vec![0.0; 3 * c.pattern().n_entries()];
        ws.sym = Some(SparseSymbolic::new(c));
        ws
    }

    fn factor(
        &self,
        c: &Model,
        metric: &Metric,
        q: &[f64],
        rank_tolerance: f64,
        ws: &mut Workspace,
    ) -> bool {
        let (n, m) = (c.n_coords(), c.n_constraints());
        check_dims(n, m, metric, ws);
        assert!(
            metric.block_size() == NB,
            "projection: SparseSolver needs a body-block metric (Metric::new)"
        );
        let Some(sym) = ws.sym.as_ref() else {
            panic!("projection: workspace not created by SparseSolver::workspace");
        };
        c.jacobian_sparse(q, &mut ws.jvals);
        let vals = &ws.jvals;
        // ---- Y rows: y_r = W⁻¹ c_r on the bodies row r touches (zero elsewhere, always).
        for r in 0..m {
            let yr = &mut ws.y[r * n..(r + 1) * n];
            for &b in &sym.row_bodies[sym.body_ptr[r]..sym.body_ptr[r + 1]] {
                yr[NB * b..NB * b + NB].fill(0.0);
            }
            for e in sym.row_ptr[r]..sym.row_ptr[r + 1] {
                let s = sym.blocks[e];
                let v = [vals[3 * e], vals[3 * e + 1], vals[3 * e + 2]];
                let b = s / NB;
                let o = NB * b;
                let beta = (s - o) / 3;
                if metric.is_identity() {
                    for d in 0..3 {
                        yr[s + d] += v[d];
                    }
                } else if let Some(k) = metric.kron_inverse(b) {
                    for a in 0..4 {
                        let kab = k[4 * a + beta];
                        for d in 0..3 {
                            yr[o + 3 * a + d] += kab * v[d];
                        }
                    }
                } else {
                    let blk = metric.winv_block(b);
                    for i in 0..NB {
                        let row = &blk[i * NB + 3 * beta..i * NB + 3 * beta + 3];
                        yr[o + i] += row[0] * v[0] + row[1] * v[1] + row[2] * v[2];
                    }
                }
            }
        }
        // ---- G in the banded order, only inside the envelope.
        for i in 0..m {
            let r = sym.perm[i];
            let yr = &ws.y[r * n..(r + 1) * n];
            let grow = &mut ws.g[i * m..(i + 1) * m];
            grow[sym.first[i]..=i].fill(0.0);
            for &j in &sym.nz[sym.nz_ptr[i]..sym.nz_ptr[i + 1]] {
                let s = sym.perm[j];
                let mut acc = 0.0;
                for e in sym.row_ptr[s]..sym.row_ptr[s + 1] {
                    let c0 = sym.blocks[e];
                    acc += vals[3 * e] * yr[c0]
                        + vals[3 * e + 1] * yr[c0 + 1]
                        + vals[3 * e + 2] * yr[c0 + 2];
                }
                grow[j] = acc;
            }
            ws.gdiag[i] = grow[i];
        }
        // ---- envelope Cholesky in place (row-oriented), G = L Lᵀ.
        let g = &mut ws.g;
        for i in 0..m {
            let fi = sym.first[i];
            for j in fi..i {
                let fj = sym.first[j];
                let k0 = fi.max(fj);
                let mut s = g[i * m + j];
                for k in k0..j {
                    s -= g[i * m + k] * g[j * m + k];
                }
                g[i * m + j] = s / g[j * m + j];
            }
            let mut d = g[i * m + i];
            for k in fi..i {
                d -= g[i * m + k] * g[i * m + k];
            }
            if !(d > rank_tolerance * ws.gdiag[i]) || !d.is_finite() {
                return false;
            }
            g[i * m + i] = d.sqrt();
        }
        true
    }

    fn jacobian_mul(&self, ws: &mut Workspace, x: &[f64]) {
        let Some(sym) = ws.sym.as_ref() else {
            panic!("projection: workspace not created by SparseSolver::workspace");
        };
        let vals = &ws.jvals;
        for (r, o) in ws.rhs.iter_mut().enumerate() {
            let mut acc = 0.0;
            for e in sym.row_ptr[r]..sym.row_ptr[r + 1] {
                let c0 = sym.blocks[e];
                acc +=
                    vals[3 * e] * x[c0] + vals[3 * e + 1] * x[c0 + 1] + vals[3 * e + 2] * x[c0 + 2];
            }
            *o = acc;
        }
    }

    fn correct(&self, ws: &mut Workspace, x: &mut [f64]) {
        let (n, m) = (ws.n, ws.m);
        let Some(sym) = ws.sym.as_ref() else {
            panic!("projection: workspace not created by SparseSolver::workspace");
        };
        let g = &ws.g;
        let z = &mut ws.z;
        for i in 0..m {
            z[i] = ws.rhs[sym.perm[i]];
        }
        // L z' = z
        for i in 0..m {
            let mut s = z[i];
            for k in sym.first[i]..i {
                s -= g[i * m + k] * z[k];
            }
            z[i] = s / g[i * m + i];
        }
        // Lᵀ λ = z'
        for i in (0..m).rev() {
            let zi = z[i] / g[i * m + i];
            z[i] = zi;
            for k in sym.first[i]..i {
                z[k] -= g[i * m + k] * zi;
            }
        }
        for i in 0..m {
            ws.rhs[sym.perm[i]] = z[i];
        }
        for r in 0..m {
            let lam = ws.rhs[r];
            let yr = &ws.y[r * n..(r + 1) * n];
            for &b in &sym.row_bodies[sym.body_ptr[r]..sym.body_ptr[r + 1]] {
                for k in NB * b..NB * b + NB {
                    x[k] -= lam * yr[k];
                }
            }
        }
    }
}
