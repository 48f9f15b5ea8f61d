//! Several frames at once, one per SIMD lane: the sparse solver's arithmetic on
//! `[f64; LANES]` values.
//!
//! Every frame of a trial has the same constraint structure, so the symbolic analysis of
//! [`SparseSymbolic`] (Jacobian plan, row order, envelope, G pair lists) can drive
//! [`LANES`] frames at the same time: every scalar of [`SparseSolver`](crate::SparseSolver)
//! becomes a `[f64; LANES]`, and the compiler turns the innermost lane loop into vector
//! instructions. What bounds the one-frame solver — short loops (3-blocks, envelope rows of
//! 1–15) whose dependency chains leave the core idle — is shared by the lanes: each loop
//! iteration now carries `LANES` independent chains. Some loops are ordered differently from
//! the one-frame solver's (the update x ← x − Yᵀλ body by body, G from precomputed lists of
//! 3-dots, one component of a Jacobian 3-block at a time) so that sums stay in registers;
//! sums that go to memory are taken through locals, since the compiler must otherwise
//! assume that two workspace vectors overlap and go lane by lane.
//!
//! Everything is evaluated from the plan, so the lanes need no per-lane callbacks into the
//! model: every constraint is a quadratic C(q) = a(q)·b(q) − c with a, b linear in q, whose
//! gradient row J(q) is affine in q. Hence, exactly (METHOD.md eq. 3–5):
//!
//! ```text
//! C(q)   = C(0) + ½ (J(q) + J(0)) q          (the mid-point rule is exact for a quadratic)
//! Q_d(q̇) = −q̇ᵀ H q̇ = −(J(q̇) − J(0)) q̇        (H the constant Hessian of C)
//! ```
//!
//! with J(0) the plan's constant parts. The Newton iteration, the chord corrections and the
//! statuses follow [`project_position_frame_with`](crate::project_position_frame_with)
//! lane by lane: a lane that has converged (or failed) is frozen — its correction is masked
//! to zero — while the others go on. Lanes are independent in the arithmetic, so a NaN in one
//! frame never reaches another. Results equal the one-frame solver's to rounding (the sums
//! run in another order), not bit for bit; they never depend on the thread count.

use crate::metric::Metric;
use crate::project::{
    already_consistent, consistent_report, linear_report, FrameReport, FrameStatus, RatesReport,
};
use crate::settings::{ProjectionSettings, RateTolerances};
use crate::solver::SparseSymbolic;
use natcoord::{Constraints, Model, NB};

/// Frames per batch (one per lane).
pub const LANES: usize = 16;

type V = [f64; LANES];
const ZERO: V = [0.0; LANES];

/// Which lane vector a product or correction works on.
#[derive(Clone, Copy)]
enum Vector {
    /// Positions q.
    Q,
    /// Velocities q̇.
    Qd,
    /// Accelerations q̈.
    Qdd,
}

/// Per-thread buffers of the lane solver (one batch of [`LANES`] frames).
#[derive(Clone)]
pub struct LaneWorkspace {
    sym: SparseSymbolic,
    n: usize,
    m: usize,
    /// C(0) in the banded row order.
    c0: Vec<f64>,
    /// Banded row of each Jacobian-plan target, and the coordinate its 3-block multiplies.
    tgt_row: Vec<usize>,
    tgt_coord: Vec<usize>,
    /// Start of each row of the packed envelope of G / L.
    env_ptr: Vec<usize>,
    /// The row–body pairs of each body (`body_ptr[b]..body_ptr[b + 1]`) as (pair, banded
    /// row), rows ascending: the update x ← x − Yᵀλ body by body.
    body_ptr: Vec<usize>,
    body_pairs: Vec<(usize, usize)>,
    /// The 3-dots of each entry of G: for a general metric and for one with diagonal K_b.
    g_dots: [GDots; 2],
    /// Whether row i's envelope has places that are no entry of G (zero-filled before the
    /// entries are written; elsewhere every place is written).
    g_gaps: Vec<bool>,
    jv: Vec<V>,
    y: Vec<V>,
    g: Vec<V>,
    gdiag: Vec<V>,
    dinv: Vec<V>,
    rhs: Vec<V>,
    rhs_saved: Vec<V>,
    qd_rhs: Vec<V>,
    q: Vec<V>,
    q_prev: Vec<V>,
    q_chord: Vec<V>,
    xd: Vec<V>,
    xdd: Vec<V>,
}

/// The 3-dot products c · y that make up each entry of G, in the order of the symbolic
/// analysis' pair lists (pairs, then 3-blocks ascending): entry e of the G plan sums
/// `jv[c..c + 3] · y[y..y + 3]` over `(c, y)` in `dots[ptr[e]..ptr[e + 1]]`.
#[derive(Clone)]
struct GDots {
    ptr: Vec<usize>,
    dots: Vec<(usize, usize)>,
}

impl GDots {
    /// For every K_b diagonal (`diag`) only the 3-blocks both pairs have are summed;
    /// otherwise the sparser factor's (Y's blocks are then dense).
    fn new(sym: &SparseSymbolic, diag: bool) -> GDots {
        let mut ptr = vec![0];
        let mut dots = Vec::new();
        for e in 0..sym.g_col.len() {
            for &(pa, pb) in &sym.g_pp[sym.g_pp_ptr[e]..sym.g_pp_ptr[e + 1]] {
                let mut bits = sym.pair_mask[pa];
                if diag {
                    bits &= sym.pair_mask[pb];
                }
                while bits != 0 {
                    let o = 3 * bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    dots.push((NB * pa + o, NB * pb + o));
                }
            }
            ptr.push(dots.len());
        }
        GDots { ptr, dots }
    }
}

impl LaneWorkspace {
    /// A lane workspace for `model` (symbolic analysis included).
    pub fn new(model: &Model) -> LaneWorkspace {
        let sym = SparseSymbolic::new(model);
        let (n, m) = (model.n_coords(), model.n_constraints());
        let mut c_at_zero = vec![0.0; m];
        model.eval(&vec![0.0; n], &mut c_at_zero);
        let c0: Vec<f64> = sym.perm.iter().map(|&r| c_at_zero[r]).collect();
        let mut tgt_row = vec![0; sym.tgt_off.len()];
        let mut tgt_coord = vec![0; sym.tgt_off.len()];
        for i in 0..m {
            for p in sym.pair_ptr[i]..sym.pair_ptr[i + 1] {
                for (t, &o) in sym.tgt_off.iter().enumerate() {
                    if o / NB == p {
                        tgt_row[t] = i;
                        tgt_coord[t] = NB * sym.pair_body[p] + o % NB;
                    }
                }
            }
        }
        let mut env_ptr = Vec::with_capacity(m + 1);
        let mut len = 0;
        for i in 0..m {
            env_ptr.push(len);
            len += i + 1 - sym.first[i];
        }
        env_ptr.push(len);
        let mut by_body = vec![Vec::new(); n / NB];
        for i in 0..m {
            for p in sym.pair_ptr[i]..sym.pair_ptr[i + 1] {
                by_body[sym.pair_body[p]].push((p, i));
            }
        }
        let mut body_ptr = vec![0];
        for b in &by_body {
            body_ptr.push(body_ptr.last().copied().unwrap_or(0) + b.len());
        }
        let body_pairs = by_body.concat();
        let g_gaps = (0..m)
            .map(|i| {
                let mut cols: Vec<usize> = sym.g_col[sym.g_ptr[i]..sym.g_ptr[i + 1]].to_vec();
                cols.sort_unstable();
                cols.dedup();
                cols != (sym.first[i]..=i).collect::<Vec<_>>()
            })
            .collect();
        let np = sym.n_pairs();
        LaneWorkspace {
            n,
            m,
            c0,
            tgt_row,
            tgt_coord,
            env_ptr,
            body_ptr,
            body_pairs,
            g_dots: [GDots::new(&sym, false), GDots::new(&sym, true)],
            g_gaps,
            jv: vec![ZERO; NB * np],
            y: vec![ZERO; NB * np],
            g: vec![ZERO; len],
            gdiag: vec![ZERO; m],
            dinv: vec![ZERO; m],
            rhs: vec![ZERO; m],
            rhs_saved: vec![ZERO; m],
            qd_rhs: vec![ZERO; m],
            q: vec![ZERO; n],
            q_prev: vec![ZERO; n],
            q_chord: vec![ZERO; n],
            xd: vec![ZERO; n],
            xdd: vec![ZERO; n],
            sym,
        }
    }

    /// Number of coordinates n.
    pub fn n_coords(&self) -> usize {
        self.n
    }
}

/// acc ← acc − a·b lane by lane (a separate multiply and subtract, never fused).
#[inline(always)]
fn mul_sub(acc: &mut V, a: &V, b: &V) {
    for l in 0..LANES {
        acc[l] -= a[l] * b[l];
    }
}

/// Component d of 3-block t of the Jacobian plan at the lanes of x:
/// `base + scale · Σ α x[s + d]` (base the constant part and scale 1 for J(x), scale ½ for
/// ½(J(q) + J(0)); base 0 for J(x) − J(0)). One component at a time keeps the sum in
/// registers.
#[inline(always)]
fn plan_entry(sym: &SparseSymbolic, t: usize, d: usize, x: &[V], base: f64, scale: f64) -> V {
    let mut v = [base; LANES];
    for e in sym.tgt_ptr[t]..sym.tgt_ptr[t + 1] {
        let (a, xs) = (scale * sym.term_coef[e], &x[sym.term_src[e] + d]);
        for l in 0..LANES {
            v[l] += a * xs[l];
        }
    }
    v
}

/// Loads `k ≤ LANES` frames (frame-major, n each) into lanes; missing lanes repeat frame 0.
#[inline(always)]
fn load(dst: &mut [V], src: &[f64], n: usize, k: usize) {
    for (i, d) in dst.iter_mut().enumerate().take(n) {
        for l in 0..LANES {
            d[l] = src[(if l < k { l } else { 0 }) * n + i];
        }
    }
}

#[inline(always)]
fn store_lane(src: &[V], dst: &mut [f64], l: usize) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = s[l];
    }
}

/// Per lane, whether every entry of x is finite (all lanes at once, in vector instructions).
#[inline(always)]
fn finite_lanes(x: &[V]) -> [bool; LANES] {
    let mut fin = [true; LANES];
    for v in x {
        for l in 0..LANES {
            fin[l] &= v[l].is_finite();
        }
    }
    fin
}

/// Per lane, the NaN-propagating max |x| (all lanes at once, in vector instructions).
#[inline(always)]
fn max_abs_lanes(x: &[V]) -> V {
    let mut m = ZERO;
    let mut nan = [false; LANES];
    for v in x {
        for l in 0..LANES {
            let a = v[l].abs();
            nan[l] |= a.is_nan();
            m[l] = if a > m[l] { a } else { m[l] };
        }
    }
    for l in 0..LANES {
        if nan[l] {
            m[l] = f64::NAN;
        }
    }
    m
}

impl LaneWorkspace {
    /// The Jacobian plan evaluated at the lanes of `self.q` into `self.jv` (all 3-blocks).
    #[inline(always)]
    fn jacobian_at_q(&mut self) {
        let sym = &self.sym;
        for t in 0..sym.tgt_off.len() {
            let o = sym.tgt_off[t];
            for d in 0..3 {
                self.jv[o + d] = plan_entry(sym, t, d, &self.q, sym.tgt_const[t][d], 1.0);
            }
        }
    }

    /// rhs ← C(q) (banded order) by the mid-point rule, without touching `jv`.
    #[inline(always)]
    fn eval_c(&mut self) {
        let sym = &self.sym;
        for (r, c) in self.rhs.iter_mut().zip(&self.c0) {
            *r = [*c; LANES];
        }
        let q = &self.q;
        for t in 0..sym.tgt_off.len() {
            // ½(J(q) + J(0)) for this 3-block = k + ½ Σ α q_s
            let c = self.tgt_coord[t];
            let r = &mut self.rhs[self.tgt_row[t]];
            // summed in a local and stored once: written through `r` directly, the
            // compiler would have to assume that r and q overlap and go lane by lane
            let mut acc = *r;
            for d in 0..3 {
                let vd = plan_entry(sym, t, d, q, sym.tgt_const[t][d], 0.5);
                let qc = &q[c + d];
                for l in 0..LANES {
                    acc[l] += vd[l] * qc[l];
                }
            }
            *r = acc;
        }
    }

    /// qd_rhs ← Q_d(q̇) = −(J(q̇) − J(0)) q̇ for q̇ in `self.xd` (banded order).
    #[inline(always)]
    fn eval_qd(&mut self) {
        let sym = &self.sym;
        self.qd_rhs.fill(ZERO);
        let x = &self.xd;
        for t in 0..sym.tgt_off.len() {
            let c = self.tgt_coord[t];
            let r = &mut self.qd_rhs[self.tgt_row[t]];
            // through a local (see `eval_c`)
            let mut acc = *r;
            for d in 0..3 {
                let vd = plan_entry(sym, t, d, x, 0.0, 1.0);
                mul_sub(&mut acc, &vd, &x[c + d]);
            }
            *r = acc;
        }
    }

    /// C_q and Y = W⁻¹C_qᵀ at the lanes of `self.q`, G in the envelope, its Cholesky
    /// factor in place. Returns, per lane, whether G was numerically regular.
    #[inline(always)]
    fn factor(&mut self, metric: &Metric, rank_tolerance: f64) -> [bool; LANES] {
        self.jacobian_at_q();
        self.factor_jacobian(metric, rank_tolerance)
    }

    /// [`LaneWorkspace::factor`] with the C_q already evaluated (`jacobian_at_q`).
    #[inline(always)]
    fn factor_jacobian(&mut self, metric: &Metric, rank_tolerance: f64) -> [bool; LANES] {
        let diag = self.form_y(metric);
        self.form_g(diag);
        self.cholesky(rank_tolerance)
    }

    /// Y = W⁻¹C_qᵀ per (row, body) pair; returns whether every K_b is diagonal.
    #[inline(always)]
    fn form_y(&mut self, metric: &Metric) -> bool {
        let sym = &self.sym;
        let mut diag = true;
        for (p, &b) in sym.pair_body.iter().enumerate() {
            let cp = &self.jv[NB * p..NB * p + NB];
            let yp = &mut self.y[NB * p..NB * p + NB];
            if metric.is_identity() {
                yp.copy_from_slice(cp);
            } else if let Some(k) = metric.kron_inverse(b) {
                let kdiag = (0..4).all(|a| (0..4).all(|c| a == c || k[4 * a + c] == 0.0));
                if kdiag {
                    for a in 0..4 {
                        let kaa = k[5 * a];
                        for d in 0..3 {
                            // built in a local, so the compiler need not fear that y and
                            // C_q overlap (it would then go lane by lane)
                            let mut v = cp[3 * a + d];
                            for x in v.iter_mut() {
                                *x *= kaa;
                            }
                            yp[3 * a + d] = v;
                        }
                    }
                } else {
                    diag = false;
                    // each y entry summed in registers over the pair's nonzero 3-blocks β
                    // (ascending, as C_q's blocks), written once
                    let mask = sym.pair_mask[p];
                    for a in 0..4 {
                        for d in 0..3 {
                            let mut acc = ZERO;
                            let mut bits = mask;
                            while bits != 0 {
                                let beta = bits.trailing_zeros() as usize;
                                bits &= bits - 1;
                                let kab = k[4 * a + beta];
                                if kab != 0.0 {
                                    let c = &cp[3 * beta + d];
                                    for l in 0..LANES {
                                        acc[l] += kab * c[l];
                                    }
                                }
                            }
                            yp[3 * a + d] = acc;
                        }
                    }
                }
            } else {
                diag = false;
                let blk = metric.winv_block(b);
                for (i, yi) in yp.iter_mut().enumerate() {
                    let mut acc = ZERO;
                    for (j, cj) in cp.iter().enumerate() {
                        let w = blk[i * NB + j];
                        for l in 0..LANES {
                            acc[l] += w * cj[l];
                        }
                    }
                    *yi = acc;
                }
            }
        }
        diag
    }

    /// G = C_q Y in the packed envelope (only the bodies' shared 3-blocks when `diag`).
    #[inline(always)]
    fn form_g(&mut self, diag: bool) {
        let sym = &self.sym;
        let dots = &self.g_dots[usize::from(diag)];
        for i in 0..self.m {
            let base = self.env_ptr[i];
            let fi = sym.first[i];
            if self.g_gaps[i] {
                self.g[base..self.env_ptr[i + 1]].fill(ZERO);
            }
            for e in sym.g_ptr[i]..sym.g_ptr[i + 1] {
                let mut acc = ZERO;
                for &(oc, oy) in &dots.dots[dots.ptr[e]..dots.ptr[e + 1]] {
                    for d in 0..3 {
                        let (c, y) = (&self.jv[oc + d], &self.y[oy + d]);
                        for l in 0..LANES {
                            acc[l] += c[l] * y[l];
                        }
                    }
                }
                self.g[base + sym.g_col[e] - fi] = acc;
            }
            self.gdiag[i] = self.g[base + i - fi];
        }
    }

    /// G's envelope Cholesky factor in place, row by row, with the reciprocal pivots in
    /// `dinv`; returns, per lane, whether G was numerically regular.
    #[inline(always)]
    fn cholesky(&mut self, rank_tolerance: f64) -> [bool; LANES] {
        let sym = &self.sym;
        let mut ok = [true; LANES];
        for i in 0..self.m {
            let fi = sym.first[i];
            let bi = self.env_ptr[i];
            for j in fi..i {
                let fj = sym.first[j];
                let bj = self.env_ptr[j];
                let k0 = fi.max(fj);
                let mut s = self.g[bi + j - fi];
                for k in k0..j {
                    let (a, b) = (self.g[bi + k - fi], self.g[bj + k - fj]);
                    mul_sub(&mut s, &a, &b);
                }
                let dj = self.dinv[j];
                for l in 0..LANES {
                    s[l] *= dj[l];
                }
                self.g[bi + j - fi] = s;
            }
            let mut d = self.g[bi + i - fi];
            for k in fi..i {
                let a = self.g[bi + k - fi];
                mul_sub(&mut d, &a, &a);
            }
            let gd = self.gdiag[i];
            // one simple loop per step, so each becomes vector instructions (vector square
            // roots and divisions instead of sixteen scalar ones)
            let mut good = [false; LANES];
            for l in 0..LANES {
                good[l] = d[l] > rank_tolerance * gd[l] && d[l].is_finite();
            }
            let mut li = ZERO;
            for l in 0..LANES {
                ok[l] &= good[l];
                // a failed lane continues on a harmless pivot; its result is not used
                li[l] = if good[l] { d[l] } else { 1.0 };
            }
            for v in li.iter_mut() {
                *v = v.sqrt();
            }
            let mut di = ZERO;
            for l in 0..LANES {
                di[l] = 1.0 / li[l];
            }
            self.g[bi + i - fi] = li;
            self.dinv[i] = di;
        }
        ok
    }

    /// rhs ← C_q x (banded order) for x = q̇ or q̈.
    #[inline(always)]
    fn jacobian_mul(&mut self, which: Vector) {
        let sym = &self.sym;
        let x = match which {
            Vector::Q => &self.q,
            Vector::Qd => &self.xd,
            Vector::Qdd => &self.xdd,
        };
        for i in 0..self.m {
            let mut acc = ZERO;
            for p in sym.pair_ptr[i]..sym.pair_ptr[i + 1] {
                let o = NB * sym.pair_body[p];
                for k in 0..NB {
                    let (c, xv) = (&self.jv[NB * p + k], &x[o + k]);
                    for l in 0..LANES {
                        acc[l] += c[l] * xv[l];
                    }
                }
            }
            self.rhs[i] = acc;
        }
    }

    /// x ← x − Yᵀ G⁻¹ rhs on the lanes in `mask` (the others get x − 0·y: unchanged up to
    /// the sign of a zero where y is finite; a lane whose y is not has been stored already);
    /// x = q, q̇ or q̈. The solves run in place: `rhs` is used up (it holds the masked λ
    /// afterwards).
    #[inline(always)]
    fn correct(&mut self, which: Vector, mask: [bool; LANES]) {
        let sym = &self.sym;
        let m = self.m;
        let z = &mut self.rhs;
        for i in 0..m {
            let fi = sym.first[i];
            let bi = self.env_ptr[i];
            let mut s = z[i];
            for k in fi..i {
                mul_sub(&mut s, &self.g[bi + k - fi], &z[k]);
            }
            let d = self.dinv[i];
            for l in 0..LANES {
                s[l] *= d[l];
            }
            z[i] = s;
        }
        for i in (0..m).rev() {
            let fi = sym.first[i];
            let bi = self.env_ptr[i];
            let d = self.dinv[i];
            let mut zi = z[i];
            for l in 0..LANES {
                zi[l] *= d[l];
            }
            z[i] = zi;
            for k in fi..i {
                let lk = self.g[bi + k - fi];
                mul_sub(&mut z[k], &lk, &zi);
            }
        }
        let x = match which {
            Vector::Q => &mut self.q,
            Vector::Qd => &mut self.xd,
            Vector::Qdd => &mut self.xdd,
        };
        // λ = z, zero on the frozen lanes
        for zi in z.iter_mut() {
            for l in 0..LANES {
                if !mask[l] {
                    zi[l] = 0.0;
                }
            }
        }
        // body by body, each coordinate summed in registers over the body's pairs in row
        // order (the order of a row-by-row update, so the same rounding), stored once
        for (b, w) in self.body_ptr.windows(2).enumerate() {
            let pairs = &self.body_pairs[w[0]..w[1]];
            for k in 0..NB {
                let xk = &mut x[NB * b + k];
                let mut acc = *xk;
                for &(p, i) in pairs {
                    mul_sub(&mut acc, &z[i], &self.y[NB * p + k]);
                }
                *xk = acc;
            }
        }
    }
}

/// Whether the AVX2 + FMA build of the lane kernels can run here (checked once, cached by
/// std). The two builds give bit-identical results: every operation is element-wise across
/// lanes, and no multiply-add is fused (Rust never contracts `a * b + c` on its own), so only
/// the vector width differs.
#[cfg(target_arch = "x86_64")]
fn avx2_available() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// Whether the lane kernels run in their AVX2 build on this machine (x86-64 with AVX2 and
/// FMA); otherwise the baseline (SSE2 on x86-64) build runs.
pub fn uses_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        avx2_available()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines, for a lane kernel `$kernel` (`#[inline(always)]`, safe Rust), the public entry
/// `$public` — its AVX2 + FMA build `$avx` where the CPU has those features (detected at run
/// time), otherwise its baseline build — and `$baseline`, always the baseline build. The
/// builds give bit-identical results (see `avx2_available`). One copy in the source for
/// this crate's two kernels; `filter::smooth_lanes` has its own such macro,
/// `avx2_dispatch!` (AVX2 only, const-generic kernels), and `invdyn::lanes` writes its
/// single dispatch out (the crates share no lower crate to hold one copy).
macro_rules! lane_dispatch {
    (
        $(#[$public_meta:meta])*
        pub fn $public:ident;
        $(#[$baseline_meta:meta])*
        pub fn $baseline:ident;
        fn $avx:ident => $kernel:ident($($arg:ident: $ty:ty),* $(,)?)
    ) => {
        $(#[$public_meta])*
        #[allow(clippy::too_many_arguments)]
        pub fn $public($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            if avx2_available() {
                #[allow(unsafe_code)]
                // SAFETY: the AVX2 build only requires the CPU features AVX2 and FMA, which
                // `avx2_available` has just detected at run time. Its body is safe Rust.
                unsafe {
                    return $avx($($arg),*);
                }
            }
            $kernel($($arg),*)
        }

        $(#[$baseline_meta])*
        #[allow(clippy::too_many_arguments)]
        pub fn $baseline($($arg: $ty),*) {
            $kernel($($arg),*)
        }

        /// The kernel compiled for AVX2 + FMA (selected at run time).
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        #[allow(clippy::too_many_arguments)]
        fn $avx($($arg: $ty),*) {
            $kernel($($arg),*)
        }
    };
}

lane_dispatch! {
    /// Position projection of up to [`LANES`] frames at once (`q`: k frames × n, frame-major,
    /// k = `reports.len()` ≤ [`LANES`]); the same iteration, stopping rule and statuses as
    /// [`project_position_frame`](crate::project_position_frame), lane by lane.
    ///
    /// # Panics
    /// If `reports.len()` is 0 or more than [`LANES`], or `q` is shorter than k × n.
    pub fn project_position_lanes;
    /// [`project_position_lanes`] always in the baseline build (SSE2 on x86-64), whatever the
    /// CPU: for comparisons and tests of the run-time dispatch.
    pub fn project_position_lanes_baseline;
    fn position_lanes_avx2 => position_lanes(
        metric: &Metric,
        settings: &ProjectionSettings,
        q: &mut [f64],
        reports: &mut [FrameReport],
        ws: &mut LaneWorkspace,
    )
}

#[inline(always)]
fn position_lanes(
    metric: &Metric,
    settings: &ProjectionSettings,
    q: &mut [f64],
    reports: &mut [FrameReport],
    ws: &mut LaneWorkspace,
) {
    let n = ws.n;
    let k = reports.len();
    assert!(
        (1..=LANES).contains(&k) && q.len() >= k * n,
        "project_position_lanes: 1 to {LANES} frames of {n} coordinates expected"
    );
    load(&mut ws.q, q, n, k);
    let mut active = [false; LANES];
    let mut before = [f64::NAN; LANES];
    ws.eval_c();
    let (fin, mx) = (finite_lanes(&ws.q), max_abs_lanes(&ws.rhs));
    for l in 0..k {
        if !fin[l] {
            reports[l] = FrameReport::bad(FrameStatus::NonFinite, f64::NAN);
            continue;
        }
        before[l] = mx[l];
        if !before[l].is_finite() {
            reports[l] = FrameReport::bad(FrameStatus::NonFinite, before[l]);
            continue;
        }
        active[l] = true;
    }
    let mut viol = before;
    let mut iterations = [0usize; LANES];
    let finish = |l: usize, status: FrameStatus, it: usize, v: f64| FrameReport {
        status,
        iterations: it,
        max_violation_before: before[l],
        max_violation_after: v,
    };
    loop {
        for l in 0..k {
            if !active[l] {
                continue;
            }
            let status = if viol[l] < settings.tolerance {
                Some(FrameStatus::Converged)
            } else if iterations[l] >= settings.max_iterations {
                Some(FrameStatus::MaxIterations)
            } else {
                None
            };
            if let Some(s) = status {
                reports[l] = finish(l, s, iterations[l], viol[l]);
                store_lane(&ws.q, &mut q[l * n..(l + 1) * n], l);
                active[l] = false;
            }
        }
        if !active.iter().any(|&a| a) {
            break;
        }
        let ok = ws.factor(metric, settings.rank_tolerance);
        for l in 0..k {
            if active[l] && !ok[l] {
                reports[l] = finish(l, FrameStatus::RankDeficient, iterations[l], viol[l]);
                store_lane(&ws.q, &mut q[l * n..(l + 1) * n], l);
                active[l] = false;
            }
        }
        if !active.iter().any(|&a| a) {
            break;
        }
        ws.q_prev.copy_from_slice(&ws.q);
        // rhs holds C(q) of every lane
        ws.correct(Vector::Q, active);
        for l in 0..k {
            if active[l] {
                iterations[l] += 1;
            }
        }
        ws.eval_c();
        let mut v = [f64::NAN; LANES];
        let mx = max_abs_lanes(&ws.rhs);
        for l in 0..k {
            if active[l] {
                v[l] = mx[l];
            }
        }
        // chord corrections with the same factorisation; one that does not reduce max|C|
        // is undone and ends that lane's chords
        let mut chording = active;
        for _ in 0..settings.chord_steps {
            let fin = finite_lanes(&ws.q);
            for l in 0..k {
                if chording[l] && (!(v[l] >= settings.tolerance) || !fin[l]) {
                    chording[l] = false;
                }
            }
            if !chording.iter().any(|&c| c) {
                break;
            }
            ws.q_chord.copy_from_slice(&ws.q);
            ws.rhs_saved.copy_from_slice(&ws.rhs);
            ws.correct(Vector::Q, chording);
            ws.eval_c();
            let mx = max_abs_lanes(&ws.rhs);
            for l in 0..k {
                if !chording[l] {
                    continue;
                }
                let vn = mx[l];
                if vn < v[l] {
                    v[l] = vn;
                } else {
                    for (qi, qc) in ws.q.iter_mut().zip(&ws.q_chord) {
                        qi[l] = qc[l];
                    }
                    for (ri, rs) in ws.rhs.iter_mut().zip(&ws.rhs_saved) {
                        ri[l] = rs[l];
                    }
                    chording[l] = false;
                }
            }
        }
        let fin = finite_lanes(&ws.q);
        for l in 0..k {
            if !active[l] {
                continue;
            }
            if !v[l].is_finite() || !fin[l] {
                store_lane(&ws.q_prev, &mut q[l * n..(l + 1) * n], l);
                reports[l] = finish(l, FrameStatus::NonFinite, iterations[l], v[l]);
                active[l] = false;
            } else {
                viol[l] = v[l];
            }
        }
    }
}

lane_dispatch! {
    /// Velocity then acceleration projection (eq. 21, 22) of up to [`LANES`] frames at once,
    /// one factorisation per frame; the same results and statuses as
    /// [`project_rates_frame_with`](crate::project_rates_frame_with), lane by lane (frames
    /// already consistent to `tol.consistent` left as they are; nothing is factored when all
    /// of them are).
    ///
    /// # Panics
    /// If `reports.len()` is 0 or more than [`LANES`], or a slice is shorter than k × n.
    pub fn project_rates_lanes;
    /// [`project_rates_lanes`] always in the baseline build (see
    /// [`project_position_lanes_baseline`]).
    pub fn project_rates_lanes_baseline;
    fn rates_lanes_avx2 => rates_lanes(
        metric: &Metric,
        tol: RateTolerances,
        q: &[f64],
        qd: &mut [f64],
        qdd: &mut [f64],
        reports: &mut [RatesReport],
        ws: &mut LaneWorkspace,
    )
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rates_lanes(
    metric: &Metric,
    tol: RateTolerances,
    q: &[f64],
    qd: &mut [f64],
    qdd: &mut [f64],
    reports: &mut [RatesReport],
    ws: &mut LaneWorkspace,
) {
    let n = ws.n;
    let k = reports.len();
    assert!(
        (1..=LANES).contains(&k) && q.len() >= k * n && qd.len() >= k * n && qdd.len() >= k * n,
        "project_rates_lanes: 1 to {LANES} frames of {n} coordinates expected"
    );
    load(&mut ws.q, q, n, k);
    load(&mut ws.xd, qd, n, k);
    load(&mut ws.xdd, qdd, n, k);
    let mut valid = [false; LANES];
    let both = |r: FrameReport| RatesReport {
        velocity: r,
        acceleration: r,
    };
    let (fd, fdd, fq) = (
        finite_lanes(&ws.xd),
        finite_lanes(&ws.xdd),
        finite_lanes(&ws.q),
    );
    for l in 0..k {
        if !fd[l] || !fdd[l] || !fq[l] {
            reports[l] = both(FrameReport::bad(FrameStatus::NonFinite, f64::NAN));
        } else {
            valid[l] = true;
        }
    }
    if !valid.iter().any(|&v| v) {
        return;
    }
    // the residuals of the given rates (C_q without G): consistent lanes are left as they
    // are; the velocity residual stays in `rhs` for the correction
    ws.jacobian_at_q();
    ws.eval_qd();
    ws.jacobian_mul(Vector::Qdd);
    sub_qd(ws);
    let mut ab = max_abs_lanes(&ws.rhs);
    ws.jacobian_mul(Vector::Qd);
    let vb = max_abs_lanes(&ws.rhs);
    for l in 0..k {
        if valid[l] && already_consistent(vb[l], ab[l], tol.consistent) {
            reports[l] = RatesReport {
                velocity: consistent_report(vb[l]),
                acceleration: consistent_report(ab[l]),
            };
            valid[l] = false;
        }
    }
    if !valid.iter().any(|&v| v) {
        return;
    }
    let ok = ws.factor_jacobian(metric, tol.rank);
    for l in 0..k {
        if valid[l] && !ok[l] {
            reports[l] = both(FrameReport::bad(FrameStatus::RankDeficient, f64::NAN));
            valid[l] = false;
        }
    }
    if !valid.iter().any(|&v| v) {
        return;
    }
    // velocities (eq. 21): rhs = C_q q̇
    ws.correct(Vector::Qd, valid);
    ws.jacobian_mul(Vector::Qd);
    let mut vel = [None; LANES];
    let va = max_abs_lanes(&ws.rhs);
    for l in 0..k {
        if valid[l] {
            vel[l] = Some(linear_report(vb[l], va[l]));
        }
    }
    // accelerations (eq. 22) with Q_d(q, q̇*)
    ws.eval_qd();
    ws.jacobian_mul(Vector::Qdd);
    sub_qd(ws);
    ab = max_abs_lanes(&ws.rhs);
    ws.correct(Vector::Qdd, valid);
    ws.jacobian_mul(Vector::Qdd);
    sub_qd(ws);
    let aa = max_abs_lanes(&ws.rhs);
    for l in 0..k {
        if let Some(v) = vel[l] {
            reports[l] = RatesReport {
                velocity: v,
                acceleration: linear_report(ab[l], aa[l]),
            };
            store_lane(&ws.xd, &mut qd[l * n..(l + 1) * n], l);
            store_lane(&ws.xdd, &mut qdd[l * n..(l + 1) * n], l);
        }
    }
}

#[inline(always)]
fn sub_qd(ws: &mut LaneWorkspace) {
    for (r, d) in ws.rhs.iter_mut().zip(&ws.qd_rhs) {
        // through a local (see `eval_c`)
        let mut v = *r;
        for l in 0..LANES {
            v[l] -= d[l];
        }
        *r = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Model {
        let p = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../examples/four_dof/model.json"
        );
        natcoord::Model::from_file(p).expect("model")
    }

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn constraints_and_qd_from_the_plan_equal_the_models() {
        let model = model();
        let (n, m) = (model.n_coords(), model.n_constraints());
        let mut ws = LaneWorkspace::new(&model);
        let mut seed = 7u64;
        let q: Vec<f64> = (0..LANES * n).map(|_| lcg(&mut seed)).collect();
        let qd: Vec<f64> = (0..LANES * n).map(|_| 3.0 * lcg(&mut seed)).collect();
        load(&mut ws.q, &q, n, LANES);
        load(&mut ws.xd, &qd, n, LANES);
        ws.eval_c();
        ws.eval_qd();
        let mut c = vec![0.0; m];
        let mut d = vec![0.0; m];
        for l in 0..LANES {
            model.eval(&q[l * n..(l + 1) * n], &mut c);
            model.qd_rhs(&q[l * n..(l + 1) * n], &qd[l * n..(l + 1) * n], &mut d);
            for (i, &r) in ws.sym.perm.iter().enumerate() {
                assert!((ws.rhs[i][l] - c[r]).abs() < 1e-13, "C row {r}");
                assert!((ws.qd_rhs[i][l] - d[r]).abs() < 1e-12, "Q_d row {r}");
            }
        }
    }
}
