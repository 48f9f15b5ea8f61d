//! The per-frame solve (eqs. 24–27, or 28–32): the kinematic residuals, the right-hand side
//! Q_e − M q̈, the multipliers from the tree elimination, the dense LU or the null-space
//! split, the residual of the equations of motion and the joint loads — on the buffers of a
//! caller-owned [`FrameWorkspace`], so that a loop over frames allocates nothing.

use crate::nullspace::{self, DenseSystem, Split};
use crate::plan::System;
use crate::results::{FrameOut, JointLoads};
use crate::{dense, AppliedLoad, DynStatus, Formulation, FrameResiduals, InverseDynamics};
use natcoord::{Constraints, JointKind, Model, NB};

/// The buffers of the one-frame solver, for one thread ([`InverseDynamics::workspace`]).
/// Only sizes tie it to a model: any workspace made for a model with the same numbers of
/// coordinates, constraint rows and drivers will do.
#[derive(Clone, Debug)]
pub struct FrameWorkspace {
    n: usize,
    m: usize,
    nd: usize,
    pub(crate) jac: Vec<f64>,
    pub(crate) drv: Vec<f64>,
    a: Vec<f64>,
    piv: Vec<usize>,
    pub(crate) rhs: Vec<f64>,
    pub(crate) tmp: Vec<f64>,
    pub(crate) qe: Vec<f64>,
    c: Vec<f64>,
    /// C_q's nonzero 3-blocks (`natcoord::JacobianPattern` order). The tree elimination and
    /// the residuals read them directly; the dense and null-space solvers get them scattered
    /// into `jac`, whose other entries stay zero (O(nonzeros), not O(m n)).
    pub(crate) jvals: Vec<f64>,
    /// The drivers' multipliers μ.
    mu: Vec<f64>,
}

impl FrameWorkspace {
    /// Buffers sized for `model`.
    pub(crate) fn new(model: &Model) -> Self {
        let n = model.n_coords();
        let m = model.n_constraints();
        let nd = model.n_drivers();
        let k = m + nd;
        FrameWorkspace {
            n,
            m,
            nd,
            // the one-frame solver's dense buffers are allocated at its first frame
            // (`dense_buffers`): a tree solved in lanes never touches them, and a large
            // model then reserves no m × n arrays it does not use
            jac: Vec::new(),
            drv: Vec::new(),
            a: Vec::new(),
            piv: vec![0; n],
            rhs: vec![0.0; n],
            tmp: vec![0.0; n.max(k)],
            qe: vec![0.0; n],
            c: vec![0.0; m],
            jvals: vec![0.0; 3 * model.pattern().n_entries()],
            mu: vec![0.0; nd],
        }
    }

    /// The one-frame solver's dense buffers (C_q, G and the system, row-major), allocated
    /// at the first frame that needs them.
    fn dense_buffers(&mut self) {
        let (n, m, nd) = (self.n, self.m, self.nd);
        if self.a.is_empty() && n > 0 {
            self.jac = vec![0.0; m * n];
            self.drv = vec![0.0; nd * n];
            self.a = vec![0.0; (m + nd).max(n) * n];
        }
    }

    /// (coordinates, constraint rows, drivers) the buffers are sized for.
    pub(crate) fn dims(&self) -> (usize, usize, usize) {
        (self.n, self.m, self.nd)
    }
}

/// One frame's inputs: q, q̇, q̈ (n entries each) and its applied loads.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FrameInput<'a> {
    pub(crate) q: &'a [f64],
    pub(crate) qd: &'a [f64],
    pub(crate) qdd: &'a [f64],
    pub(crate) loads: &'a [AppliedLoad],
}

/// Q_e of one frame: gravity plus the applied loads (eqs. 13–15), into `out` (n entries).
/// False when a load is not finite, names a body the model does not have, or its point or
/// couple cannot be expressed on its body's coordinates (that load is left out).
pub fn generalised_forces(
    model: &Model,
    q: &[f64],
    loads: &[AppliedLoad],
    out: &mut [f64],
) -> bool {
    out.fill(0.0);
    model.add_gravity(out);
    let mut ok = true;
    for l in loads {
        if l.body >= model.bodies().len()
            || l.force
                .iter()
                .chain(&l.point)
                .chain(&l.torque)
                .any(|x| !x.is_finite())
        {
            ok = false;
            continue;
        }
        if l.force != [0.0; 3] {
            ok &= model.add_point_force(q, l.body, &l.point, &l.force, out);
        }
        if l.torque != [0.0; 3] {
            ok &= model.add_couple(q, l.body, &l.torque, out);
        }
    }
    ok
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Marks the frame failed with status `s`: every joint load and multiplier NaN.
fn fail(out: FrameOut<'_>, s: DynStatus) {
    let nan3 = [f64::NAN; 3];
    for j in out.joints.iter_mut() {
        *j = JointLoads {
            force: nan3,
            moment: nan3,
            torque: nan3,
        };
    }
    out.lambda.fill(f64::NAN);
    *out.status = s;
}

/// Inverse dynamics of one frame into `out` (sized for the model: one entry per joint, one
/// per constraint row), which is all it writes. The inputs' lengths are the caller's to
/// check ([`InverseDynamics::frame`], [`InverseDynamics::solve`]).
pub(crate) fn frame_into(
    id: &InverseDynamics<'_>,
    input: &FrameInput<'_>,
    ws: &mut FrameWorkspace,
    out: FrameOut<'_>,
) {
    let model = id.model();
    let FrameInput { q, qd, qdd, loads } = *input;
    let n = ws.n;
    ws.dense_buffers();
    debug_assert_eq!(out.joints.len(), model.joints().len());
    debug_assert_eq!(out.lambda.len(), ws.m);
    if q.iter().chain(qd).chain(qdd).any(|x| !x.is_finite()) {
        *out.residuals = FrameResiduals {
            equations_of_motion: f64::NAN,
            position: f64::NAN,
            velocity: f64::NAN,
            acceleration: f64::NAN,
        };
        fail(out, DynStatus::NonFinite);
        return;
    }
    let (pos, vel, acc) = kinematic_residuals(id, input, ws);
    // rhs = Q_e − M q̈
    let forces_ok = generalised_forces(model, q, loads, &mut ws.qe);
    model.mass_mul(qdd, &mut ws.tmp[..n]);
    for i in 0..n {
        ws.rhs[i] = ws.qe[i] - ws.tmp[i];
    }
    let drivers_ok = model.driver_rows(q, &mut ws.drv);
    let residuals = |eom| FrameResiduals {
        equations_of_motion: eom,
        position: pos,
        velocity: vel,
        acceleration: acc,
    };
    if !forces_ok || !drivers_ok || !solve_multipliers(id, ws, out.lambda) {
        *out.residuals = residuals(f64::NAN);
        fail(out, DynStatus::Singular);
        return;
    }
    *out.residuals = residuals(eom_residual(id, ws, out.lambda));
    joint_loads(model, q, |i| ws.jvals[i], out.lambda, &ws.mu, out.joints);
    *out.status = DynStatus::Solved;
}

/// max |C(q)|, max |C_q q̇|, max |C_q q̈ − Q_d| of the frame; leaves C_q's nonzero 3-blocks
/// in `ws.jvals` (and scattered into the dense `ws.jac` for the solvers that need it).
fn kinematic_residuals(
    id: &InverseDynamics<'_>,
    input: &FrameInput<'_>,
    ws: &mut FrameWorkspace,
) -> (f64, f64, f64) {
    let model = id.model();
    let FrameInput { q, qd, qdd, .. } = *input;
    let (n, m) = (ws.n, ws.m);
    model.eval(q, &mut ws.c);
    let pos = max_abs(&ws.c);
    let pat = model.pattern();
    model.jacobian_sparse(q, &mut ws.jvals);
    // C_q dense only for the solvers that need it (the tree elimination and everything
    // below read its nonzero 3-blocks)
    if id.tree().is_none() || id.settings().formulation == Formulation::NullSpace {
        for r in 0..m {
            for e in pat.row_ptr[r]..pat.row_ptr[r + 1] {
                let s = pat.blocks[e];
                ws.jac[r * n + s..r * n + s + 3].copy_from_slice(&ws.jvals[3 * e..3 * e + 3]);
            }
        }
    }
    model.qd_rhs(q, qd, &mut ws.c);
    let (mut vel, mut acc) = (0.0f64, 0.0f64);
    for r in 0..m {
        let (mut v, mut a) = (0.0, 0.0);
        // only the row's nonzero 3-blocks
        for e in pat.row_ptr[r]..pat.row_ptr[r + 1] {
            let s = pat.blocks[e];
            for (c, d) in ws.jvals[3 * e..3 * e + 3].iter().zip(s..s + 3) {
                v += c * qd[d];
                a += c * qdd[d];
            }
        }
        vel = vel.max(v.abs());
        acc = acc.max((a - ws.c[r]).abs());
    }
    (pos, vel, acc)
}

/// The multipliers λ (into `lambda`) and μ (into `ws.mu`) of the frame whose C_q, driver
/// rows and right-hand side are in `ws`: the tree elimination or the dense LU of eq. 24, or
/// the null-space split of eqs. 28–32 (which leaves F_f = B λ_f in `ws.qe`). False when
/// singular.
fn solve_multipliers(
    id: &InverseDynamics<'_>,
    ws: &mut FrameWorkspace,
    lambda: &mut [f64],
) -> bool {
    let settings = id.settings();
    let (n, m, nd) = (ws.n, ws.m, ws.nd);
    ws.mu.fill(0.0);
    match settings.formulation {
        Formulation::Physical => {
            let solved = if let Some(tree) = id.tree() {
                let sys = System {
                    n,
                    m,
                    jv: &ws.jvals,
                    drv: &ws.drv,
                    rhs: &ws.rhs,
                };
                tree.solve(&sys, settings.singular_tolerance, &mut ws.tmp[..n])
            } else {
                dense_solve(ws, settings.singular_tolerance)
            };
            if solved {
                lambda.copy_from_slice(&ws.tmp[..m]);
                ws.mu.copy_from_slice(&ws.tmp[m..m + nd]);
            }
            solved
        }
        Formulation::NullSpace => {
            let sys = DenseSystem {
                n,
                m,
                nd,
                jac: &ws.jac,
                drv: &ws.drv,
                rhs: &ws.rhs,
            };
            let split = Split {
                lambda,
                mu: &mut ws.mu,
                ff: &mut ws.qe,
            };
            nullspace::solve(settings, &sys, split)
        }
    }
}

/// The physical system of eq. 24 by the dense LU of Aᵀ, A = [C_q; G] (n × n): [λ; μ] into
/// `ws.tmp[..n]`. False when singular.
fn dense_solve(ws: &mut FrameWorkspace, tol: f64) -> bool {
    let (n, m, nd) = (ws.n, ws.m, ws.nd);
    // Aᵀ[i][r] = A[r][i]
    for r in 0..m {
        for i in 0..n {
            ws.a[i * n + r] = ws.jac[r * n + i];
        }
    }
    for d in 0..nd {
        for i in 0..n {
            ws.a[i * n + m + d] = ws.drv[d * n + i];
        }
    }
    if !dense::lu_factor(&mut ws.a, n, &mut ws.piv, tol) {
        return false;
    }
    ws.tmp[..n].copy_from_slice(&ws.rhs);
    dense::lu_solve(&ws.a, n, &ws.piv, &mut ws.tmp[..n]);
    true
}

/// max |r| of the residual of the equations of motion with the multipliers found:
/// r = Q_e − M q̈ − C_qᵀλ − Gᵀμ (physical), r = Q_e − M q̈ − C_qᵀλ − B λ_f (null space;
/// `ws.qe` then holds F_f = B λ_f).
fn eom_residual(id: &InverseDynamics<'_>, ws: &mut FrameWorkspace, lambda: &[f64]) -> f64 {
    let pat = id.model().pattern();
    let n = ws.n;
    let res = &mut ws.tmp[..n];
    res.copy_from_slice(&ws.rhs);
    for (r, &lam) in lambda.iter().enumerate() {
        for e in pat.row_ptr[r]..pat.row_ptr[r + 1] {
            let s = pat.blocks[e];
            for (x, c) in res[s..s + 3].iter_mut().zip(&ws.jvals[3 * e..3 * e + 3]) {
                *x -= c * lam;
            }
        }
    }
    if id.settings().formulation == Formulation::Physical {
        for &(d, o) in id.driver_blocks() {
            for (x, g) in res[o..o + NB]
                .iter_mut()
                .zip(&ws.drv[d * n + o..d * n + o + NB])
            {
                *x -= g * ws.mu[d];
            }
        }
    } else {
        for (x, f) in res.iter_mut().zip(&ws.qe) {
            *x -= f;
        }
    }
    max_abs(res)
}

/// The joint loads of one frame from its multipliers (eqs. 25–27): λ of the constraint rows,
/// μ of the drivers, `jval(i)` the i-th value of C_q's nonzero 3-blocks
/// (`natcoord::JacobianPattern` order) in configuration `q`.
pub(crate) fn joint_loads(
    model: &Model,
    q: &[f64],
    jval: impl Fn(usize) -> f64,
    lambda: &[f64],
    mu: &[f64],
    joints: &mut [JointLoads],
) {
    let pat = model.pattern();
    for (joint, jl) in model.joints().iter().zip(joints.iter_mut()) {
        if joint.kind == JointKind::Free {
            // residual force and moment (eq. 26 for the six drivers of a floating base)
            for d in 0..3 {
                jl.force[d] = -mu[joint.driver_offset + d];
                jl.torque[d] = -mu[joint.driver_offset + 3 + d];
            }
            jl.moment = [0.0; 3];
            continue;
        }
        for (d, &r) in joint.point_rows.iter().enumerate() {
            jl.force[d] = lambda[r];
        }
        let c = joint.child;
        let qc = &q[NB * c..NB * c + NB];
        // the child's share of the axis equations' constraint force −C_qᵀλ
        let mut gf = [0.0; 12];
        for &r in &joint.axis_rows {
            for e in pat.row_ptr[r]..pat.row_ptr[r + 1] {
                let s = pat.blocks[e];
                if s / NB == c {
                    for d in 0..3 {
                        gf[s - NB * c + d] -= jval(3 * e + d) * lambda[r];
                    }
                }
            }
        }
        let p = joint.point_child.eval(q);
        let (_, mom) = natcoord::body::resultant(qc, &gf, &p);
        jl.moment = mom;
        // the torques about the joint's rotational degrees of freedom (τ = −μ, eq. 26)
        jl.torque = [0.0; 3];
        for d in 0..joint.kind.torque_labels().len() {
            jl.torque[d] = -mu[joint.driver_offset + d];
        }
    }
}
