//! Frame-by-frame projection: positions (Newton, eq. 20), velocities (eq. 21) and
//! accelerations (eq. 22), single frame and parallel over frames.

use crate::error::ProjectionError;
use crate::lanes::{project_position_lanes, project_rates_lanes, LaneWorkspace, LANES};
use crate::metric::Metric;
use crate::settings::{ProjectionSettings, RateTolerances, DEFAULT_RANK_TOLERANCE};
use crate::solver::{Solver, SparseSolver, Workspace};
use natcoord::{Constraints, Model};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Outcome of one frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameStatus {
    /// The constraints hold: max|C| < tolerance (positions), or the rate constraints were
    /// solved exactly (velocities, accelerations).
    Converged,
    /// The position iteration stopped at `max_iterations` with max|C| ≥ tolerance; the
    /// frame holds the last iterate.
    MaxIterations,
    /// C_q W⁻¹ C_qᵀ was numerically singular (see `ProjectionSettings::rank_tolerance`);
    /// the frame holds the last iterate before the singular step (rates: left unchanged).
    RankDeficient,
    /// The input (or an iterate) was not finite; the frame holds the last finite
    /// iterate, or the input if the input itself was not finite.
    NonFinite,
}

/// Report of one frame. For positions the violations are max|C(q)|, for velocities
/// max|C_q q̇|, for accelerations max|C_q q̈ − Q_d|; NaN where they could not be computed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameReport {
    /// Outcome.
    pub status: FrameStatus,
    /// Newton steps taken (positions; 1 for a rate projection that was applied, else 0).
    pub iterations: usize,
    /// Violation of the input.
    pub max_violation_before: f64,
    /// Violation of the output.
    pub max_violation_after: f64,
}

impl FrameReport {
    /// True when the frame converged.
    pub fn is_ok(&self) -> bool {
        self.status == FrameStatus::Converged
    }

    pub(crate) fn bad(status: FrameStatus, before: f64) -> FrameReport {
        FrameReport {
            status,
            iterations: 0,
            max_violation_before: before,
            max_violation_after: before,
        }
    }
}

/// Reports of the combined rate projection of one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RatesReport {
    /// Velocity projection (eq. 21).
    pub velocity: FrameReport,
    /// Acceleration projection (eq. 22).
    pub acceleration: FrameReport,
}

#[inline]
fn max_abs(x: &[f64]) -> f64 {
    // NaN-propagating maximum of |x|.
    let mut m = 0.0f64;
    for v in x {
        let a = v.abs();
        if a > m || a.is_nan() {
            m = a;
            if a.is_nan() {
                return f64::NAN;
            }
        }
    }
    m
}

#[inline]
fn all_finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}

/// Newton projection of one frame onto C(q) = 0 for any constraint set and solver
/// (METHOD.md eq. 20): q ← q − W⁻¹C_qᵀ(C_qW⁻¹C_qᵀ)⁻¹C(q) until max|C| < tolerance.
/// `settings.metric` is not read here (the metric is `metric`). Allocation-free.
pub fn project_position_frame_with<C, S>(
    c: &C,
    solver: &S,
    metric: &Metric,
    settings: &ProjectionSettings,
    q: &mut [f64],
    ws: &mut Workspace,
) -> FrameReport
where
    C: Constraints + ?Sized,
    S: Solver<C> + ?Sized,
{
    let n = c.n_coords();
    let q = &mut q[..n];
    if !all_finite(q) {
        return FrameReport::bad(FrameStatus::NonFinite, f64::NAN);
    }
    c.eval(q, &mut ws.rhs);
    let before = max_abs(&ws.rhs);
    if !before.is_finite() {
        return FrameReport::bad(FrameStatus::NonFinite, before);
    }
    let mut viol = before;
    let mut iterations = 0;
    let status = loop {
        if viol < settings.tolerance {
            break FrameStatus::Converged;
        }
        if iterations >= settings.max_iterations {
            break FrameStatus::MaxIterations;
        }
        if !solver.factor(c, metric, q, settings.rank_tolerance, ws) {
            break FrameStatus::RankDeficient;
        }
        ws.q_prev.copy_from_slice(q);
        // rhs still holds C(q)
        solver.correct(ws, q);
        iterations += 1;
        c.eval(q, &mut ws.rhs);
        let mut v = max_abs(&ws.rhs);
        // Chord (simplified-Newton) corrections with the same factorisation: C is exactly
        // quadratic, so each removes most of the quadratic remainder ½ΔqᵀHΔq left by the
        // Newton step. A chord step that does not reduce max|C| is undone.
        for _ in 0..settings.chord_steps {
            if !(v >= settings.tolerance) || !all_finite(q) {
                break;
            }
            ws.q_chord.copy_from_slice(q);
            ws.tmp_m.copy_from_slice(&ws.rhs);
            solver.correct(ws, q);
            c.eval(q, &mut ws.rhs);
            let vn = max_abs(&ws.rhs);
            if vn < v {
                v = vn;
            } else {
                q.copy_from_slice(&ws.q_chord);
                ws.rhs.copy_from_slice(&ws.tmp_m);
                break;
            }
        }
        if !v.is_finite() || !all_finite(q) {
            q.copy_from_slice(&ws.q_prev);
            c.eval(q, &mut ws.rhs);
            break FrameStatus::NonFinite;
        }
        viol = v;
    };
    FrameReport {
        status,
        iterations,
        max_violation_before: before,
        max_violation_after: viol,
    }
}

/// Velocity correction with the factorisation already in `ws` (eq. 21).
fn velocity_step<C, S>(solver: &S, qd: &mut [f64], ws: &mut Workspace) -> FrameReport
where
    C: Constraints + ?Sized,
    S: Solver<C> + ?Sized,
{
    solver.jacobian_mul(ws, qd);
    let before = max_abs(&ws.rhs);
    solver.correct(ws, qd);
    solver.jacobian_mul(ws, qd);
    let after = max_abs(&ws.rhs);
    linear_report(before, after)
}

/// The report of a one-step (linear) rate projection.
pub(crate) fn linear_report(before: f64, after: f64) -> FrameReport {
    FrameReport {
        status: if after.is_finite() {
            FrameStatus::Converged
        } else {
            FrameStatus::NonFinite
        },
        iterations: 1,
        max_violation_before: before,
        max_violation_after: after,
    }
}

/// Subtracts Q_d (in `ws.tmp_m`) from the residual C_q q̈ in `ws.rhs`.
fn subtract_qd(ws: &mut Workspace) {
    for (r, qd_r) in ws.rhs.iter_mut().zip(&ws.tmp_m) {
        *r -= qd_r;
    }
}

/// Acceleration correction with the factorisation already in `ws` (eq. 22).
fn acceleration_step<C, S>(
    c: &C,
    solver: &S,
    q: &[f64],
    qd: &[f64],
    qdd: &mut [f64],
    ws: &mut Workspace,
) -> FrameReport
where
    C: Constraints + ?Sized,
    S: Solver<C> + ?Sized,
{
    c.qd_rhs(q, qd, &mut ws.tmp_m);
    solver.jacobian_mul(ws, qdd);
    subtract_qd(ws);
    let before = max_abs(&ws.rhs);
    solver.correct(ws, qdd);
    solver.jacobian_mul(ws, qdd);
    subtract_qd(ws);
    let after = max_abs(&ws.rhs);
    linear_report(before, after)
}

/// Factors at q for a rate projection; a report when that is impossible.
fn factor_for_rates<C, S>(
    c: &C,
    solver: &S,
    metric: &Metric,
    q: &[f64],
    rank_tolerance: f64,
    ws: &mut Workspace,
) -> Option<FrameReport>
where
    C: Constraints + ?Sized,
    S: Solver<C> + ?Sized,
{
    if !all_finite(q) {
        return Some(FrameReport::bad(FrameStatus::NonFinite, f64::NAN));
    }
    if !solver.factor(c, metric, q, rank_tolerance, ws) {
        return Some(FrameReport::bad(FrameStatus::RankDeficient, f64::NAN));
    }
    None
}

/// Velocity projection of one frame (eq. 21): q̇ ← q̇ − W⁻¹C_qᵀ(C_qW⁻¹C_qᵀ)⁻¹C_q q̇, so
/// that C_q q̇ = 0 at q. On NonFinite / RankDeficient q̇ is left unchanged.
pub fn project_velocity_frame_with<C, S>(
    c: &C,
    solver: &S,
    metric: &Metric,
    rank_tolerance: f64,
    q: &[f64],
    qd: &mut [f64],
    ws: &mut Workspace,
) -> FrameReport
where
    C: Constraints + ?Sized,
    S: Solver<C> + ?Sized,
{
    let n = c.n_coords();
    let (q, qd) = (&q[..n], &mut qd[..n]);
    if !all_finite(qd) {
        return FrameReport::bad(FrameStatus::NonFinite, f64::NAN);
    }
    if let Some(r) = factor_for_rates(c, solver, metric, q, rank_tolerance, ws) {
        return r;
    }
    velocity_step::<C, S>(solver, qd, ws)
}

/// Acceleration projection of one frame (eq. 22):
/// q̈ ← q̈ − W⁻¹C_qᵀ(C_qW⁻¹C_qᵀ)⁻¹(C_q q̈ − Q_d(q, q̇)), so that C_q q̈ = Q_d. q̇ should
/// already satisfy C_q q̇ = 0. On NonFinite / RankDeficient q̈ is left unchanged.
#[allow(clippy::too_many_arguments)]
pub fn project_acceleration_frame_with<C, S>(
    c: &C,
    solver: &S,
    metric: &Metric,
    rank_tolerance: f64,
    q: &[f64],
    qd: &[f64],
    qdd: &mut [f64],
    ws: &mut Workspace,
) -> FrameReport
where
    C: Constraints + ?Sized,
    S: Solver<C> + ?Sized,
{
    let n = c.n_coords();
    let (q, qd, qdd) = (&q[..n], &qd[..n], &mut qdd[..n]);
    if !all_finite(qd) || !all_finite(qdd) {
        return FrameReport::bad(FrameStatus::NonFinite, f64::NAN);
    }
    if let Some(r) = factor_for_rates(c, solver, metric, q, rank_tolerance, ws) {
        return r;
    }
    acceleration_step(c, solver, q, qd, qdd, ws)
}

/// The report of a rate left as it is: already consistent to the rate tolerance.
pub(crate) fn consistent_report(residual: f64) -> FrameReport {
    FrameReport {
        status: FrameStatus::Converged,
        iterations: 0,
        max_violation_before: residual,
        max_violation_after: residual,
    }
}

/// Whether a frame's rates, with residuals max|C_q q̇| = `v` and max|C_q q̈ − Q_d| = `a`,
/// are left as they are (NaN residuals never are; a tolerance of 0 projects every frame, so
/// that even exactly consistent rates at a singular configuration are reported
/// `rank_deficient`).
#[inline]
pub(crate) fn already_consistent(v: f64, a: f64, tol: f64) -> bool {
    tol > 0.0 && v <= tol && a <= tol
}

/// Velocity then acceleration projection of one frame with one factorisation:
/// q̇* by eq. 21, then q̈* by eq. 22 with Q_d(q, q̇*). A frame whose rates already satisfy
/// both equations to `tol.consistent` is left as it is (0 iterations, nothing factored).
#[allow(clippy::too_many_arguments)]
pub fn project_rates_frame_with<C, S>(
    c: &C,
    solver: &S,
    metric: &Metric,
    tol: RateTolerances,
    q: &[f64],
    qd: &mut [f64],
    qdd: &mut [f64],
    ws: &mut Workspace,
) -> RatesReport
where
    C: Constraints + ?Sized,
    S: Solver<C> + ?Sized,
{
    let n = c.n_coords();
    let (q, qd, qdd) = (&q[..n], &mut qd[..n], &mut qdd[..n]);
    let bad = |r: FrameReport| RatesReport {
        velocity: r,
        acceleration: r,
    };
    if !all_finite(qd) || !all_finite(qdd) || !all_finite(q) {
        return bad(FrameReport::bad(FrameStatus::NonFinite, f64::NAN));
    }
    // the residuals of the given rates (C_q without G); the velocity residual stays in
    // `ws.rhs` for the correction
    solver.jacobian(c, q, ws);
    c.qd_rhs(q, qd, &mut ws.tmp_m);
    solver.jacobian_mul(ws, qdd);
    subtract_qd(ws);
    let a = max_abs(&ws.rhs);
    solver.jacobian_mul(ws, qd);
    let v = max_abs(&ws.rhs);
    if already_consistent(v, a, tol.consistent) {
        return RatesReport {
            velocity: consistent_report(v),
            acceleration: consistent_report(a),
        };
    }
    if !solver.factor_jacobian(c, metric, tol.rank, ws) {
        return bad(FrameReport::bad(FrameStatus::RankDeficient, f64::NAN));
    }
    // velocity (eq. 21), rhs = C_q q̇
    solver.correct(ws, qd);
    solver.jacobian_mul(ws, qd);
    let velocity = linear_report(v, max_abs(&ws.rhs));
    let acceleration = acceleration_step(c, solver, q, qd, qdd, ws);
    RatesReport {
        velocity,
        acceleration,
    }
}

// ---------------------------------------------------------------- model front end

/// One frame of position projection of a model with the sparse solver; `ws` from
/// [`Workspace::new`]`(model)`.
pub fn project_position_frame(
    model: &Model,
    metric: &Metric,
    settings: &ProjectionSettings,
    q: &mut [f64],
    ws: &mut Workspace,
) -> FrameReport {
    project_position_frame_with(model, &SparseSolver, metric, settings, q, ws)
}

/// One frame of velocity projection (eq. 21) with the default rank tolerance.
pub fn project_velocity_frame(
    model: &Model,
    metric: &Metric,
    q: &[f64],
    qd: &mut [f64],
    ws: &mut Workspace,
) -> FrameReport {
    project_velocity_frame_with(
        model,
        &SparseSolver,
        metric,
        DEFAULT_RANK_TOLERANCE,
        q,
        qd,
        ws,
    )
}

/// One frame of acceleration projection (eq. 22) with the default rank tolerance.
pub fn project_acceleration_frame(
    model: &Model,
    metric: &Metric,
    q: &[f64],
    qd: &[f64],
    qdd: &mut [f64],
    ws: &mut Workspace,
) -> FrameReport {
    project_acceleration_frame_with(
        model,
        &SparseSolver,
        metric,
        DEFAULT_RANK_TOLERANCE,
        q,
        qd,
        qdd,
        ws,
    )
}

/// One frame of velocity + acceleration projection sharing one factorisation, with the
/// default tolerances ([`RateTolerances::default`]).
pub fn project_rates_frame(
    model: &Model,
    metric: &Metric,
    q: &[f64],
    qd: &mut [f64],
    qdd: &mut [f64],
    ws: &mut Workspace,
) -> RatesReport {
    project_rates_frame_with(
        model,
        &SparseSolver,
        metric,
        RateTolerances::default(),
        q,
        qd,
        qdd,
        ws,
    )
}

/// Frames per parallel task: each task creates one workspace and loops serially.
pub const FRAMES_PER_TASK: usize = 64;

fn n_frames(len: usize, n: usize, what: &str) -> Result<usize, ProjectionError> {
    if n == 0 || len % n != 0 {
        return Err(ProjectionError::Dimension(format!(
            "{what}: length {len} is not a multiple of n = {n}"
        )));
    }
    Ok(len / n)
}

/// Position projection of every frame of `q` (frames × n, row-major), in parallel (rayon,
/// one [`LaneWorkspace`] per task of [`FRAMES_PER_TASK`] frames, [`LANES`] frames at a
/// time in SIMD lanes, see [`crate::lanes`]). The result does not depend on the number of
/// threads; it equals the one-frame solver's ([`try_project_positions`] with
/// [`SparseSolver`]) to rounding. A frame that does not converge keeps its status in the
/// report and never stops the others.
///
/// # Panics
/// If `q.len()` is not a multiple of n (use [`try_project_positions`] to get an error).
pub fn project_positions(
    model: &Model,
    metric: &Metric,
    settings: &ProjectionSettings,
    q: &mut [f64],
) -> Vec<FrameReport> {
    let n = model.n_coords();
    let frames = match n_frames(q.len(), n, "q") {
        Ok(f) => f,
        Err(e) => panic!("project_positions: {e}"),
    };
    let mut reports = vec![FrameReport::bad(FrameStatus::NonFinite, f64::NAN); frames];
    let proto = LaneWorkspace::new(model);
    q.par_chunks_mut(n * FRAMES_PER_TASK)
        .zip(reports.par_chunks_mut(FRAMES_PER_TASK))
        .for_each_init(
            || proto.clone(),
            |ws, (qc, rc)| {
                for (qb, rb) in qc.chunks_mut(n * LANES).zip(rc.chunks_mut(LANES)) {
                    project_position_lanes(metric, settings, qb, rb, ws);
                }
            },
        );
    reports
}

/// [`project_positions`] for any constraint set and solver, checking the dimensions.
pub fn try_project_positions<C, S>(
    c: &C,
    solver: &S,
    metric: &Metric,
    settings: &ProjectionSettings,
    q: &mut [f64],
) -> Result<Vec<FrameReport>, ProjectionError>
where
    C: Constraints + ?Sized,
    S: Solver<C> + ?Sized,
{
    let n = c.n_coords();
    let frames = n_frames(q.len(), n, "q")?;
    let mut reports = vec![FrameReport::bad(FrameStatus::NonFinite, f64::NAN); frames];
    q.par_chunks_mut(n * FRAMES_PER_TASK)
        .zip(reports.par_chunks_mut(FRAMES_PER_TASK))
        .for_each_init(
            || solver.workspace(c),
            |ws, (qc, rc)| {
                for (qf, rep) in qc.chunks_mut(n).zip(rc.iter_mut()) {
                    *rep = project_position_frame_with(c, solver, metric, settings, qf, ws);
                }
            },
        );
    Ok(reports)
}

/// Serial [`try_project_positions`] (one workspace, the calling thread).
pub fn project_positions_serial<C, S>(
    c: &C,
    solver: &S,
    metric: &Metric,
    settings: &ProjectionSettings,
    q: &mut [f64],
) -> Result<Vec<FrameReport>, ProjectionError>
where
    C: Constraints + ?Sized,
    S: Solver<C> + ?Sized,
{
    let n = c.n_coords();
    n_frames(q.len(), n, "q")?;
    let mut ws = solver.workspace(c);
    Ok(q.chunks_mut(n)
        .map(|qf| project_position_frame_with(c, solver, metric, settings, qf, &mut ws))
        .collect())
}

fn check_same(a: usize, b: usize, what: &str) -> Result<(), ProjectionError> {
    if a != b {
        return Err(ProjectionError::Dimension(format!(
            "{what}: {b} values where {a} are expected"
        )));
    }
    Ok(())
}

/// Frames of a rate projection's inputs (q, q̇, q̈ of equal length, a multiple of n).
fn rate_frames(n: usize, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<usize, ProjectionError> {
    let frames = n_frames(q.len(), n, "q")?;
    check_same(q.len(), qd.len(), "qd")?;
    check_same(q.len(), qdd.len(), "qdd")?;
    Ok(frames)
}

/// One placeholder report a frame, overwritten by the projection.
fn rates_reports(frames: usize) -> Vec<RatesReport> {
    let bad = FrameReport::bad(FrameStatus::NonFinite, f64::NAN);
    vec![
        RatesReport {
            velocity: bad,
            acceleration: bad,
        };
        frames
    ]
}

/// Velocity projection of every frame (eq. 21), in parallel; `q` and `qd` frames × n.
///
/// # Panics
/// On mismatched lengths (see [`try_project_rates`] for the checked, generic form).
pub fn project_velocities(
    model: &Model,
    metric: &Metric,
    q: &[f64],
    qd: &mut [f64],
) -> Vec<FrameReport> {
    let n = model.n_coords();
    let mut run = || -> Result<Vec<FrameReport>, ProjectionError> {
        let frames = n_frames(q.len(), n, "q")?;
        check_same(q.len(), qd.len(), "qd")?;
        let mut reports = vec![FrameReport::bad(FrameStatus::NonFinite, f64::NAN); frames];
        qd.par_chunks_mut(n * FRAMES_PER_TASK)
            .zip(q.par_chunks(n * FRAMES_PER_TASK))
            .zip(reports.par_chunks_mut(FRAMES_PER_TASK))
            .for_each_init(
                || Workspace::new(model),
                |ws, ((vc, qc), rc)| {
                    for ((v, qf), rep) in vc.chunks_mut(n).zip(qc.chunks(n)).zip(rc.iter_mut()) {
                        *rep = project_velocity_frame(model, metric, qf, v, ws);
                    }
                },
            );
        Ok(reports)
    };
    match run() {
        Ok(r) => r,
        Err(e) => panic!("project_velocities: {e}"),
    }
}

/// Acceleration projection of every frame (eq. 22), in parallel; `qd` should already be
/// projected (C_q q̇ = 0).
///
/// # Panics
/// On mismatched lengths (see [`try_project_rates`]).
pub fn project_accelerations(
    model: &Model,
    metric: &Metric,
    q: &[f64],
    qd: &[f64],
    qdd: &mut [f64],
) -> Vec<FrameReport> {
    let n = model.n_coords();
    let mut run = || -> Result<Vec<FrameReport>, ProjectionError> {
        let frames = rate_frames(n, q, qd, qdd)?;
        let mut reports = vec![FrameReport::bad(FrameStatus::NonFinite, f64::NAN); frames];
        let t = n * FRAMES_PER_TASK;
        qdd.par_chunks_mut(t)
            .zip(q.par_chunks(t).zip(qd.par_chunks(t)))
            .zip(reports.par_chunks_mut(FRAMES_PER_TASK))
            .for_each_init(
                || Workspace::new(model),
                |ws, ((ac, (qc, vc)), rc)| {
                    for (((a, qf), v), rep) in ac
                        .chunks_mut(n)
                        .zip(qc.chunks(n))
                        .zip(vc.chunks(n))
                        .zip(rc.iter_mut())
                    {
                        *rep = project_acceleration_frame(model, metric, qf, v, a, ws);
                    }
                },
            );
        Ok(reports)
    };
    match run() {
        Ok(r) => r,
        Err(e) => panic!("project_accelerations: {e}"),
    }
}

/// Velocity then acceleration projection of every frame sharing one factorisation per
/// frame, in parallel, [`LANES`] frames at a time in SIMD lanes ([`crate::lanes`]). Frames
/// already consistent to `tol.consistent` are left as they are
/// ([`project_rates_frame_with`]).
///
/// # Panics
/// On mismatched lengths (see [`try_project_rates`]).
pub fn project_rates(
    model: &Model,
    metric: &Metric,
    tol: RateTolerances,
    q: &[f64],
    qd: &mut [f64],
    qdd: &mut [f64],
) -> Vec<RatesReport> {
    let n = model.n_coords();
    let frames = match rate_frames(n, q, qd, qdd) {
        Ok(f) => f,
        Err(e) => panic!("project_rates: {e}"),
    };
    let mut reports = rates_reports(frames);
    let proto = LaneWorkspace::new(model);
    let t = n * FRAMES_PER_TASK;
    qd.par_chunks_mut(t)
        .zip(qdd.par_chunks_mut(t))
        .zip(q.par_chunks(t))
        .zip(reports.par_chunks_mut(FRAMES_PER_TASK))
        .for_each_init(
            || proto.clone(),
            |ws, (((vc, ac), qc), rc)| {
                let b = n * LANES;
                for (((v, a), qf), rep) in vc
                    .chunks_mut(b)
                    .zip(ac.chunks_mut(b))
                    .zip(qc.chunks(b))
                    .zip(rc.chunks_mut(LANES))
                {
                    project_rates_lanes(metric, tol, qf, v, a, rep, ws);
                }
            },
        );
    reports
}

/// [`project_rates`] for any constraint set and solver, checking the dimensions.
pub fn try_project_rates<C, S>(
    c: &C,
    solver: &S,
    metric: &Metric,
    tol: RateTolerances,
    q: &[f64],
    qd: &mut [f64],
    qdd: &mut [f64],
) -> Result<Vec<RatesReport>, ProjectionError>
where
    C: Constraints + ?Sized,
    S: Solver<C> + ?Sized,
{
    let n = c.n_coords();
    let frames = rate_frames(n, q, qd, qdd)?;
    let mut reports = rates_reports(frames);
    let t = n * FRAMES_PER_TASK;
    qd.par_chunks_mut(t)
        .zip(qdd.par_chunks_mut(t))
        .zip(q.par_chunks(t))
        .zip(reports.par_chunks_mut(FRAMES_PER_TASK))
        .for_each_init(
            || solver.workspace(c),
            |ws, (((vc, ac), qc), rc)| {
                for (((v, a), qf), rep) in vc
                    .chunks_mut(n)
                    .zip(ac.chunks_mut(n))
                    .zip(qc.chunks(n))
                    .zip(rc.iter_mut())
                {
                    *rep = project_rates_frame_with(c, solver, metric, tol, qf, v, a, ws);
                }
            },
        );
    Ok(reports)
}
