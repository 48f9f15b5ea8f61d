//! The physical formulation (eq. 24–27) for several frames at once, one per SIMD lane.
//!
//! Every frame of a trial has the same structure — the constraint pattern, the body-by-body
//! elimination order of [`TreePlan`], the driver blocks — so the arithmetic of the one-frame
//! solver (`frame::frame_into`) runs on `[f64; LANES]` values: C(q), the nonzero 3-blocks
//! of C_q, Q_d, the driver rows, the 12 × 12 LU of every body (partial pivoting chosen lane
//! by lane) and the residuals. The generalised forces Q_e − M q̈ (each frame has its own loads)
//! and the joint loads (eq. 25–27, from the multipliers) stay frame by frame. A lane whose
//! frame the one-frame function might not solve — a non-finite input, a load or basis that
//! fails, a pivot below the singular tolerance — is recomputed by that function, so the
//! statuses are its own. Every sum runs in that function's order, so solved frames get its
//! values bit for bit; the one exception is the sign of a zero: the lanes skip a zero term
//! only where every lane has it (an LU row whose multiplier is zero in all lanes, C_q's
//! structural zeros), the one-frame code wherever it meets one.

// the lane loops index several arrays by the lane (the shape the compiler vectorises)
#![allow(clippy::needless_range_loop)]

use crate::frame::{frame_into, joint_loads, FrameInput, FrameWorkspace};
use crate::plan::{System, TreePlan};
use crate::results::{FrameOut, FramesOut};
use crate::{generalised_forces, AppliedLoad, DynStatus, FrameResiduals, InverseDynamics};
use natcoord::{JointKind, Model, NB};

/// Frames per batch (one per lane).
pub(crate) const LANES: usize = 8;
type V = [f64; LANES];
const ZERO: V = [0.0; LANES];

/// One term of a constraint's gradient row: `values[e..e + 3] += coef · other(q)`, where
/// other is b(q) for a term of a and a(q) for a term of b (`natcoord::Model::jacobian_sparse`).
#[derive(Clone, Copy, Debug)]
struct JacTerm {
    coef: f64,
    /// Value index of the 3-block the term adds to (3 × its pattern entry).
    e: usize,
    from_a: bool,
}

/// What the lanes need beyond the model and its tree plan: the gradient terms with their
/// value blocks resolved.
#[derive(Clone, Debug)]
pub(crate) struct LanePlan {
    terms_ptr: Vec<usize>,
    terms: Vec<JacTerm>,
}

impl LanePlan {
    /// `None` for models the lanes do not cover (a universal joint): those run frame by
    /// frame. Only for a model with a [`TreePlan`] (the lanes run its elimination).
    pub(crate) fn new(model: &Model) -> Option<LanePlan> {
        if model
            .joints()
            .iter()
            .any(|j| j.kind == JointKind::Universal)
        {
            return None;
        }
        let pat = model.pattern();
        let mut terms_ptr = vec![0];
        let mut terms = Vec::new();
        for (r, con) in model.constraints().iter().enumerate() {
            let (lo, hi) = (pat.row_ptr[r], pat.row_ptr[r + 1]);
            for (list, from_a) in [(con.sp.a.terms(), true), (con.sp.b.terms(), false)] {
                for t in list {
                    let e = lo + pat.blocks[lo..hi].iter().position(|&s| s == t.start)?;
                    terms.push(JacTerm {
                        coef: t.coef,
                        e: 3 * e,
                        from_a,
                    });
                }
            }
            terms_ptr.push(terms.len());
        }
        Some(LanePlan { terms_ptr, terms })
    }
}

/// Where driver row `d`'s block of its joint's child (`side` 0) or parent (`side` 1) lies in
/// the lanes' compact driver storage (two blocks of NB a driver row: G is nonzero only on the
/// joint's two bodies).
#[inline(always)]
fn drv_slot(d: usize, side: usize) -> usize {
    (2 * d + side) * NB
}

/// Per-thread buffers of one batch.
#[derive(Clone, Debug)]
pub(crate) struct LaneWorkspace {
    q: Vec<V>,
    qd: Vec<V>,
    qdd: Vec<V>,
    c: Vec<V>,
    jv: Vec<V>,
    drv: Vec<V>,
    rhs: Vec<V>,
    x: Vec<V>,
    res: Vec<V>,
    /// The one-frame workspace: its generalised-force buffers, and the fallback.
    scalar: FrameWorkspace,
    mu: Vec<f64>,
}

impl LaneWorkspace {
    pub(crate) fn new(model: &Model) -> LaneWorkspace {
        let (n, m, nd) = (model.n_coords(), model.n_constraints(), model.n_drivers());
        let nv = 3 * model.pattern().n_entries();
        LaneWorkspace {
            q: vec![ZERO; n],
            qd: vec![ZERO; n],
            qdd: vec![ZERO; n],
            c: vec![ZERO; m],
            jv: vec![ZERO; nv],
            drv: vec![ZERO; 2 * nd * NB],
            rhs: vec![ZERO; n],
            x: vec![ZERO; m + nd],
            res: vec![ZERO; n],
            scalar: FrameWorkspace::new(model),
            mu: vec![0.0; nd],
        }
    }
}

/// a(x) of a linear 3-vector expression at the lanes of x (`Vec3Expr::eval` lane by lane).
#[inline(always)]
fn expr_lanes(e: &natcoord::Vec3Expr, x: &[V], with_constant: bool) -> [V; 3] {
    let mut v = if with_constant {
        [
            [e.constant[0]; LANES],
            [e.constant[1]; LANES],
            [e.constant[2]; LANES],
        ]
    } else {
        [ZERO; 3]
    };
    for t in e.terms() {
        for d in 0..3 {
            for l in 0..LANES {
                v[d][l] += t.coef * x[t.start + d][l];
            }
        }
    }
    v
}

#[inline(always)]
fn dot_lanes(a: &[V; 3], b: &[V; 3]) -> V {
    std::array::from_fn(|l| a[0][l] * b[0][l] + a[1][l] * b[1][l] + a[2][l] * b[2][l])
}

/// `natcoord::body::couple_generalised_force` lane by lane: the U and V blocks (the others
/// are zero) of the couple t on the body whose coordinates are `qb` (12 lane vectors).
#[inline(always)]
fn couple_lanes(qb: &[V], t: &[V; 3], ok: &mut [bool; LANES]) -> ([V; 3], [V; 3]) {
    let mut fu = [ZERO; 3];
    let mut fv = [ZERO; 3];
    for l in 0..LANES {
        let u = [qb[6][l], qb[7][l], qb[8][l]];
        let v = [qb[9][l], qb[10][l], qb[11][l]];
        let Some(y) = natcoord::body::couple_vector(&u, &v, &[t[0][l], t[1][l], t[2][l]]) else {
            ok[l] = false;
            continue;
        };
        let (gu, gv) = (natcoord::expr::cross(&y, &u), natcoord::expr::cross(&y, &v));
        for d in 0..3 {
            fu[d][l] = gu[d];
            fv[d][l] = gv[d];
        }
    }
    (fu, fv)
}

/// The driver rows G of every lane (`natcoord::Model::driver_rows`), into `drv` in the lanes'
/// compact layout ([`drv_slot`]: a driver row's two body blocks, its joint's child then
/// parent, never an n-wide row; a joint to the ground leaves its parent block zero).
#[inline(always)]
fn driver_rows_lanes(model: &Model, q: &[V], drv: &mut [V], ok: &mut [bool; LANES]) {
    let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for joint in model.joints() {
        let mut dirs = [[ZERO; 3]; 3];
        let n_dirs = match joint.kind {
            JointKind::Revolute => {
                let Some(axis) = joint.axis.as_ref() else {
                    *ok = [false; LANES];
                    continue;
                };
                let w = expr_lanes(axis, q, true);
                let nn = dot_lanes(&w, &w);
                for l in 0..LANES {
                    let norm = nn[l].sqrt();
                    if norm > 0.0 {
                        for d in 0..3 {
                            dirs[0][d][l] = w[d][l] / norm;
                        }
                    } else {
                        ok[l] = false;
                    }
                }
                1
            }
            JointKind::Spherical | JointKind::Free => {
                for (k, a) in axes.iter().enumerate() {
                    for d in 0..3 {
                        dirs[k][d] = [a[d]; LANES];
                    }
                }
                3
            }
            JointKind::Universal => {
                *ok = [false; LANES];
                continue;
            }
        };
        // a free joint's first three rows are its unit forces, its couples rows 3–5
        let first_couple = if joint.kind == JointKind::Free {
            if !free_force_rows(joint, drv) {
                *ok = [false; LANES];
            }
            3
        } else {
            0
        };
        for (k, w) in dirs[..n_dirs].iter().enumerate() {
            let d = joint.driver_offset + first_couple + k;
            let c = joint.child;
            let (fu, fv) = couple_lanes(&q[NB * c..NB * c + NB], w, ok);
            let dst = &mut drv[drv_slot(d, 0)..drv_slot(d, 0) + NB];
            dst[..6].fill(ZERO);
            dst[6..9].copy_from_slice(&fu);
            dst[9..12].copy_from_slice(&fv);
            if let Some(p) = joint.parent {
                let mw: [V; 3] = std::array::from_fn(|d| std::array::from_fn(|l| -w[d][l]));
                let (fu, fv) = couple_lanes(&q[NB * p..NB * p + NB], &mw, ok);
                let dst = &mut drv[drv_slot(d, 1)..drv_slot(d, 1) + NB];
                dst[..6].fill(ZERO);
                dst[6..9].copy_from_slice(&fu);
                dst[9..12].copy_from_slice(&fv);
            }
        }
    }
}

/// The free joint's force rows (`natcoord`'s `Free::driver_rows`, rows 0–2: a unit force
/// along x, y, z at the child's joint point, the same in every frame) into the child's block
/// of `drv`, each entry summed term by term in that function's order. False (the frames then
/// go to the one-frame solver) if a term of the joint point lies outside the child's block,
/// which the lanes' driver blocks do not hold (the model builder never makes one).
#[inline(always)]
fn free_force_rows(joint: &natcoord::Joint, drv: &mut [V]) -> bool {
    let o = NB * joint.child;
    let terms = joint.point_child.terms();
    if terms.iter().any(|t| t.start < o || t.start + 3 > o + NB) {
        return false;
    }
    let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for (d, e) in axes.iter().enumerate() {
        let s = drv_slot(joint.driver_offset + d, 0);
        let dst = &mut drv[s..s + NB];
        dst.fill(ZERO);
        for t in terms {
            for (i, ei) in e.iter().enumerate() {
                let v = t.coef * ei;
                for x in dst[t.start - o + i].iter_mut() {
                    *x += v;
                }
            }
        }
    }
    true
}

/// The tree elimination of [`TreePlan`] in lanes: Aᵀ x = rhs body by body, each body's
/// 12 × 12 LU with partial pivoting chosen lane by lane. `ok[l]` is cleared where a pivot is
/// not finite or at most `tol` times the largest entry of that lane's Aᵀ.
#[inline(always)]
fn tree_solve_lanes(
    plan: &TreePlan,
    sys: &System<'_, V>,
    tol: f64,
    x: &mut [V],
    ok: &mut [bool; LANES],
) {
    let scale = scale_lanes(sys, ok);
    for &b in &plan.order {
        let mut a = [[ZERO; NB]; NB];
        let mut r = [ZERO; NB];
        body_system_lanes(plan, sys, b, x, (&mut a, &mut r));
        let mut piv = [[0usize; LANES]; NB];
        let mut inv = [ZERO; NB];
        lu_lanes(&mut a, tol, &scale, ok, (&mut piv, &mut inv));
        lu_solve_lanes(&a, &piv, &inv, &mut r);
        for (j, &k) in plan.own[b].iter().enumerate() {
            x[k] = r[j];
        }
    }
}

/// The largest entry of each lane's Aᵀ (C_q's nonzero blocks and the drivers' body blocks);
/// clears `ok[l]` where it is zero or not finite.
#[inline(always)]
fn scale_lanes(sys: &System<'_, V>, ok: &mut [bool; LANES]) -> V {
    let (jv, drv) = (sys.jv, sys.drv);
    let mut scale = ZERO;
    let mut widen = |v: &V| {
        for l in 0..LANES {
            scale[l] = scale[l].max(v[l].abs());
        }
    };
    jv.iter().for_each(&mut widen);
    // every driver block (the compact layout holds nothing else; unused blocks are zero)
    drv.iter().for_each(&mut widen);
    for l in 0..LANES {
        if !scale[l].is_finite() || scale[l] == 0.0 {
            ok[l] = false;
        }
    }
    scale
}

/// Body b's 12 × 12 matrix (its own columns of Aᵀ) and right-hand side, rhs minus the known
/// columns times their solved multipliers `x` (column by column in increasing order).
#[inline(always)]
fn body_system_lanes(
    plan: &TreePlan,
    sys: &System<'_, V>,
    b: usize,
    x: &[V],
    (a, r): (&mut [[V; NB]; NB], &mut [V; NB]),
) {
    let System {
        m, jv, drv, rhs, ..
    } = *sys;
    let o = NB * b;
    let g = &plan.gather[b];
    r.copy_from_slice(&rhs[o..o + NB]);
    for e in &g.known {
        let xk = x[e.col];
        for d in 0..3 {
            for l in 0..LANES {
                r[e.row + d][l] -= jv[e.src + d][l] * xk[l];
            }
        }
    }
    for &d in &g.known_drivers {
        let xk = x[m + d];
        // a child joint's driver: body b is its parent
        let s = drv_slot(d, 1);
        for (ri, gv) in r.iter_mut().zip(&drv[s..s + NB]) {
            for l in 0..LANES {
                ri[l] -= gv[l] * xk[l];
            }
        }
    }
    for e in &g.own {
        for d in 0..3 {
            a[e.row + d][e.col] = jv[e.src + d];
        }
    }
    for &(j, d) in &g.own_drivers {
        // b's own joint's driver: b is its child
        let s = drv_slot(d, 0);
        for (row, gv) in a.iter_mut().zip(&drv[s..s + NB]) {
            row[j] = *gv;
        }
    }
}

/// PA = LU in place, lane by lane (as `dense::lu_factor_scaled_fixed`): the row
/// permutations and the reciprocals of the pivots. Clears `ok[l]` where a pivot is not
/// finite or at most `tol · scale[l]`.
#[inline(always)]
fn lu_lanes(
    a: &mut [[V; NB]; NB],
    tol: f64,
    scale: &V,
    ok: &mut [bool; LANES],
    (piv, inv): (&mut [[usize; LANES]; NB], &mut [V; NB]),
) {
    for k in 0..NB {
        let mut p = [k; LANES];
        let mut best: V = std::array::from_fn(|l| a[k][k][l].abs());
        for (rr, row) in a.iter().enumerate().skip(k + 1) {
            for l in 0..LANES {
                // branch-free: the first largest |entry| of the column, as the scalar
                // search takes it
                let v = row[k][l].abs();
                let gt = v > best[l];
                best[l] = if gt { v } else { best[l] };
                p[l] = if gt { rr } else { p[l] };
            }
        }
        for l in 0..LANES {
            if !(best[l] > tol * scale[l]) || !best[l].is_finite() {
                ok[l] = false;
            }
        }
        // the row exchange: whole lane vectors where every lane pivots on the same row
        // (consecutive frames mostly do), lane by lane otherwise
        if p.iter().all(|&r| r == p[0]) {
            a.swap(k, p[0]);
        } else {
            for l in 0..LANES {
                if p[l] != k {
                    for c in 0..NB {
                        let t = a[k][c][l];
                        a[k][c][l] = a[p[l]][c][l];
                        a[p[l]][c][l] = t;
                    }
                }
            }
        }
        piv[k] = p;
        let dk: V = std::array::from_fn(|l| 1.0 / a[k][k][l]);
        inv[k] = dk;
        let (top, bottom) = a.split_at_mut(k + 1);
        let krow = &top[k];
        for row in bottom.iter_mut() {
            let f: V = std::array::from_fn(|l| row[k][l] * dk[l]);
            // a zero multiplier in every lane leaves the row as it is (the bodies'
            // matrices are sparse, alike in every frame)
            if f == ZERO {
                row[k] = ZERO;
                continue;
            }
            row[k] = f;
            for c in k + 1..NB {
                for l in 0..LANES {
                    row[c][l] -= f[l] * krow[c][l];
                }
            }
        }
    }
}

/// Solves with the factors of [`lu_lanes`] in place (as `dense::lu_solve_fixed`).
#[inline(always)]
fn lu_solve_lanes(a: &[[V; NB]; NB], piv: &[[usize; LANES]; NB], inv: &[V; NB], r: &mut [V; NB]) {
    for (k, p) in piv.iter().enumerate() {
        if p.iter().all(|&q| q == p[0]) {
            r.swap(k, p[0]);
            continue;
        }
        for l in 0..LANES {
            let t = r[k][l];
            r[k][l] = r[p[l]][l];
            r[p[l]][l] = t;
        }
    }
    for i in 0..NB {
        let mut s = r[i];
        for c in 0..i {
            for l in 0..LANES {
                s[l] -= a[i][c][l] * r[c][l];
            }
        }
        r[i] = s;
    }
    for i in (0..NB).rev() {
        let mut s = r[i];
        for c in i + 1..NB {
            for l in 0..LANES {
                s[l] -= a[i][c][l] * r[c][l];
            }
        }
        r[i] = std::array::from_fn(|l| s[l] * inv[i][l]);
    }
}

/// max |v| of lane l over `v`, as the one-frame `max_abs` folds it (`f64::max`, which
/// ignores NaN).
#[inline(always)]
fn lane_max(v: &[V], l: usize) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x[l].abs()))
}

/// One batch of at most [`LANES`] consecutive frames: their coordinates (frames × n, from
/// the batch's first frame) and `loads(k)`, the applied loads of its k-th frame, with the
/// analysis (`id`: model, settings, the tree plan `tree`) and the lanes' plan.
pub(crate) struct Batch<'a, F> {
    pub(crate) id: &'a InverseDynamics<'a>,
    pub(crate) tree: &'a TreePlan,
    pub(crate) plan: &'a LanePlan,
    pub(crate) q: &'a [f64],
    pub(crate) qd: &'a [f64],
    pub(crate) qdd: &'a [f64],
    pub(crate) loads: F,
}

impl<'a, F> Batch<'a, F>
where
    F: Fn(usize) -> &'a [AppliedLoad],
{
    /// Frame f's inputs.
    #[inline(always)]
    fn input(&self, f: usize) -> FrameInput<'a> {
        let n = self.id.model().n_coords();
        let r = f * n..(f + 1) * n;
        FrameInput {
            q: &self.q[r.clone()],
            qd: &self.qd[r.clone()],
            qdd: &self.qdd[r],
            loads: (self.loads)(f),
        }
    }

    /// Frame f by the one-frame solver (a frame the lanes leave to it).
    fn one_frame(&self, f: usize, fo: FrameOut<'_>, sw: &mut FrameWorkspace) {
        frame_into(self.id, &self.input(f), sw, fo);
    }
}

/// Inverse dynamics of the `out.len() ≤ LANES` frames of `batch`, written into `out`; the
/// AVX2 build where the CPU has it (chosen at run time), otherwise the baseline build. Both
/// give bit-identical results: every operation is element-wise across lanes and no
/// multiply-add is fused, so only the vector width differs.
pub(crate) fn inverse_dynamics_lanes<'a, F>(
    batch: &Batch<'a, F>,
    ws: &mut LaneWorkspace,
    out: FramesOut<'_>,
) where
    F: Fn(usize) -> &'a [AppliedLoad],
{
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[allow(unsafe_code)]
        // SAFETY: the AVX2 build only requires the CPU feature AVX2, which has just been
        // detected at run time. Its body is safe Rust.
        unsafe {
            return lanes_avx2(batch, ws, out);
        }
    }
    lanes_generic(batch, ws, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn lanes_avx2<'a, F>(batch: &Batch<'a, F>, ws: &mut LaneWorkspace, out: FramesOut<'_>)
where
    F: Fn(usize) -> &'a [AppliedLoad],
{
    lanes_generic(batch, ws, out)
}

/// The kinematic residuals of every lane: max |C(q)|, max |C_q q̇|, max |C_q q̈ − Q_d|.
struct KinematicLanes {
    pos: V,
    vel: V,
    acc: V,
}

#[inline(always)]
fn lanes_generic<'a, F>(batch: &Batch<'a, F>, ws: &mut LaneWorkspace, mut out: FramesOut<'_>)
where
    F: Fn(usize) -> &'a [AppliedLoad],
{
    let model = batch.id.model();
    let k = out.len();
    let (n, m) = (model.n_coords(), model.n_constraints());
    // lanes in use, each with a finite frame; the others repeat the first such frame
    let mut ok = [false; LANES];
    for (l, okl) in ok.iter_mut().enumerate().take(k) {
        let f = batch.input(l);
        // (three slices apart: a chained iterator is not vectorised)
        *okl = [f.q, f.qd, f.qdd]
            .iter()
            .all(|s| s.iter().all(|v| v.is_finite()));
    }
    let Some(src_of_fill) = ok.iter().position(|&o| o) else {
        for f in 0..k {
            batch.one_frame(f, out.frame(f), &mut ws.scalar);
        }
        return;
    };
    for l in 0..LANES {
        let f = batch.input(if ok[l] { l } else { src_of_fill });
        for (i, ((a, b), c)) in f.q.iter().zip(f.qd).zip(f.qdd).enumerate() {
            ws.q[i][l] = *a;
            ws.qd[i][l] = *b;
            ws.qdd[i][l] = *c;
        }
    }
    // (the workspace's buffers as separate slices: a store through one cannot then change
    // where another points, so the lane loops are vectorised)
    let pos = constraints_lanes(model, batch.plan, (&ws.q, &ws.qd), &mut ws.jv, &mut ws.c);
    let (vel, acc) = rate_residuals_lanes(model, &ws.jv, &ws.c, (&ws.qd, &ws.qdd));
    rhs_lanes(batch, ws, k, &mut ok);
    driver_rows_lanes(model, &ws.q, &mut ws.drv, &mut ok);
    let sys = System {
        n,
        m,
        jv: &ws.jv,
        drv: &ws.drv,
        rhs: &ws.rhs,
    };
    let tol = batch.id.settings().singular_tolerance;
    tree_solve_lanes(batch.tree, &sys, tol, &mut ws.x, &mut ok);
    eom_residual_lanes(model, batch.tree, &sys, &ws.x, &mut ws.res);
    let kin = KinematicLanes { pos, vel, acc };
    for l in 0..k {
        let fo = out.frame(l);
        if ok[l] {
            write_lane(batch, ws, l, &kin, fo);
        } else {
            batch.one_frame(l, fo, &mut ws.scalar);
        }
    }
}

/// C(q), C_q's nonzero 3-blocks (into `jv`) and Q_d (into `c`) of every lane
/// (`Model::eval`, `jacobian_sparse`, `qd_rhs`); returns max |C(q)|.
#[inline(always)]
fn constraints_lanes(
    model: &Model,
    plan: &LanePlan,
    (q, qd): (&[V], &[V]),
    jv: &mut [V],
    c: &mut [V],
) -> V {
    let pat = model.pattern();
    let mut pos = ZERO;
    for (r, con) in model.constraints().iter().enumerate() {
        let av = expr_lanes(&con.sp.a, q, true);
        let bv = expr_lanes(&con.sp.b, q, true);
        let ab = dot_lanes(&av, &bv);
        for l in 0..LANES {
            pos[l] = pos[l].max((ab[l] - con.sp.c).abs());
        }
        jv[3 * pat.row_ptr[r]..3 * pat.row_ptr[r + 1]].fill(ZERO);
        for t in &plan.terms[plan.terms_ptr[r]..plan.terms_ptr[r + 1]] {
            let other = if t.from_a { &bv } else { &av };
            for (j, o) in jv[t.e..t.e + 3].iter_mut().zip(other) {
                for l in 0..LANES {
                    j[l] += t.coef * o[l];
                }
            }
        }
        let ar = expr_lanes(&con.sp.a, qd, false);
        let br = expr_lanes(&con.sp.b, qd, false);
        let qdr = dot_lanes(&ar, &br);
        c[r] = std::array::from_fn(|l| -2.0 * qdr[l]);
    }
    pos
}

/// The velocity and acceleration residuals max |C_q q̇|, max |C_q q̈ − Q_d| of every lane
/// (C_q's nonzero 3-blocks `jv`, Q_d in `c`).
#[inline(always)]
fn rate_residuals_lanes(model: &Model, jv: &[V], c: &[V], (qd, qdd): (&[V], &[V])) -> (V, V) {
    let pat = model.pattern();
    let (mut vel, mut acc) = (ZERO, ZERO);
    for (r, cr) in c.iter().enumerate() {
        let (mut v, mut a) = (ZERO, ZERO);
        for e in pat.row_ptr[r]..pat.row_ptr[r + 1] {
            let s = pat.blocks[e];
            for d in 0..3 {
                let (cq, xd, xdd) = (&jv[3 * e + d], &qd[s + d], &qdd[s + d]);
                for l in 0..LANES {
                    v[l] += cq[l] * xd[l];
                    a[l] += cq[l] * xdd[l];
                }
            }
        }
        for l in 0..LANES {
            vel[l] = vel[l].max(v[l].abs());
            acc[l] = acc[l].max((a[l] - cr[l]).abs());
        }
    }
    (vel, acc)
}

/// Q_e − M q̈ of the first `k` lanes into `ws.rhs`, frame by frame (each frame its own
/// loads); clears `ok[l]` where the loads fail.
#[inline(always)]
fn rhs_lanes<'a, F>(batch: &Batch<'a, F>, ws: &mut LaneWorkspace, k: usize, ok: &mut [bool; LANES])
where
    F: Fn(usize) -> &'a [AppliedLoad],
{
    let model = batch.id.model();
    let n = model.n_coords();
    for l in 0..k {
        if !ok[l] {
            continue;
        }
        let f = batch.input(l);
        let sw = &mut ws.scalar;
        if !generalised_forces(model, f.q, f.loads, &mut sw.qe) {
            ok[l] = false;
            continue;
        }
        model.mass_mul(f.qdd, &mut sw.tmp[..n]);
        for i in 0..n {
            ws.rhs[i][l] = sw.qe[i] - sw.tmp[i];
        }
    }
}

/// The residual of the equations of motion r = Q_e − M q̈ − C_qᵀλ − Gᵀμ of every lane into
/// `res`, with the multipliers `x` = [λ; μ].
#[inline(always)]
fn eom_residual_lanes(model: &Model, tree: &TreePlan, sys: &System<'_, V>, x: &[V], res: &mut [V]) {
    let pat = model.pattern();
    let System {
        m, jv, drv, rhs, ..
    } = *sys;
    res.copy_from_slice(rhs);
    for r in 0..m {
        let lam = x[r];
        for e in pat.row_ptr[r]..pat.row_ptr[r + 1] {
            let s = pat.blocks[e];
            for (ri, c) in res[s..s + 3].iter_mut().zip(&jv[3 * e..3 * e + 3]) {
                for l in 0..LANES {
                    ri[l] -= c[l] * lam[l];
                }
            }
        }
    }
    // (`driver_blocks` lists each driver's child block, then its parent's)
    let mut prev = None;
    for &(d, o) in &tree.drv_blocks {
        let mu = x[m + d];
        let s = drv_slot(d, usize::from(prev == Some(d)));
        prev = Some(d);
        for (ri, g) in res[o..o + NB].iter_mut().zip(&drv[s..s + NB]) {
            for l in 0..LANES {
                ri[l] -= g[l] * mu[l];
            }
        }
    }
}

/// Writes lane l's solved frame: λ, the joint loads (eqs. 25–27), the residuals.
#[inline(always)]
fn write_lane<'a, F>(
    batch: &Batch<'a, F>,
    ws: &mut LaneWorkspace,
    l: usize,
    kin: &KinematicLanes,
    fo: FrameOut<'_>,
) where
    F: Fn(usize) -> &'a [AppliedLoad],
{
    let model = batch.id.model();
    let m = model.n_constraints();
    for (lam, x) in fo.lambda.iter_mut().zip(&ws.x[..m]) {
        *lam = x[l];
    }
    for (mu, x) in ws.mu.iter_mut().zip(&ws.x[m..]) {
        *mu = x[l];
    }
    let jv = &ws.jv;
    let q = batch.input(l).q;
    joint_loads(model, q, |i| jv[i][l], fo.lambda, &ws.mu, fo.joints);
    *fo.residuals = FrameResiduals {
        equations_of_motion: lane_max(&ws.res, l),
        position: kin.pos[l],
        velocity: kin.vel[l],
        acceleration: kin.acc[l],
    };
    *fo.status = DynStatus::Solved;
}
