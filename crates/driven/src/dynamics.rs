//! Forward dynamics of a natural-coordinate model driven by joint torques: the index-1 form
//! of M q̈ + C_qᵀλ = Q_e + Q_drive, integrated by RK4, with coordinate projection and/or
//! Baumgarte stabilisation against drift.

use crate::angles::{angle_drivers, wrap_angle};
use crate::error::DrivenError;
use crate::linalg::Lu;
use filter::gaps::CubicSpline;
use filter::SplineKind;
use invdyn::{AppliedLoad, ExternalForceSeries};
use natcoord::{Constraints, Model};
use projection::{MetricKind, ProjectionSettings, Projector, SparseWorkspace};
use serde::{Deserialize, Serialize};

/// Default Baumgarte α (s⁻¹): critically damped with β = α.
pub const DEFAULT_BAUMGARTE_ALPHA: f64 = 10.0;
/// Default Baumgarte β (s⁻¹).
pub const DEFAULT_BAUMGARTE_BETA: f64 = 10.0;

/// How constraint drift is kept in check.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Stabilization {
    /// Nothing: the acceleration-level constraints alone (drift grows).
    None,
    /// Coordinate projection after each step: positions onto C(q) = 0 (Newton, METHOD
    /// eq. 20), then velocities onto C_q q̇ = 0 (eq. 21), in the metric of
    /// [`SimulationSettings::projection`]. The default.
    #[default]
    Projection,
    /// Baumgarte: C_q q̈ = Q_d − 2α Ċ − β² C, so that C̈ + 2αĊ + β²C = 0.
    Baumgarte {
        /// α, s⁻¹.
        alpha: f64,
        /// β, s⁻¹.
        beta: f64,
    },
    /// Baumgarte in the accelerations and projection after each step.
    Both {
        /// α, s⁻¹.
        alpha: f64,
        /// β, s⁻¹.
        beta: f64,
    },
}

impl Stabilization {
    /// Baumgarte with the default α = β = 10 s⁻¹.
    pub fn baumgarte() -> Self {
        Stabilization::Baumgarte {
            alpha: DEFAULT_BAUMGARTE_ALPHA,
            beta: DEFAULT_BAUMGARTE_BETA,
        }
    }

    /// Baumgarte (α = β = 10 s⁻¹) and projection.
    pub fn both() -> Self {
        Stabilization::Both {
            alpha: DEFAULT_BAUMGARTE_ALPHA,
            beta: DEFAULT_BAUMGARTE_BETA,
        }
    }

    /// The serde name.
    pub fn name(&self) -> &'static str {
        match self {
            Stabilization::None => "none",
            Stabilization::Projection => "projection",
            Stabilization::Baumgarte { .. } => "baumgarte",
            Stabilization::Both { .. } => "both",
        }
    }

    fn projects(&self) -> bool {
        matches!(self, Stabilization::Projection | Stabilization::Both { .. })
    }

    fn baumgarte_params(&self) -> Option<(f64, f64)> {
        match *self {
            Stabilization::Baumgarte { alpha, beta } | Stabilization::Both { alpha, beta } => {
                Some((alpha, beta))
            }
            _ => None,
        }
    }
}

/// How the sampled torques are evaluated between samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TorqueInterpolation {
    /// Linear between the two neighbouring samples (default).
    #[default]
    Linear,
    /// Not-a-knot cubic spline through the samples (`filter::gaps::CubicSpline`).
    Cubic,
}

/// Joint torques sampled in time: `values[k][d]` is the torque of driver row d
/// (`natcoord::Model::driver_rows` order: one per revolute joint, three per spherical) at
/// `time[k]`, exerted by the parent on the child, N·m.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TorqueSeries {
    /// Sample times, s, strictly increasing.
    pub time: Vec<f64>,
    /// Torques per sample.
    pub values: Vec<Vec<f64>>,
}

impl TorqueSeries {
    fn validate(&self, n_drivers: usize) -> Result<(), DrivenError> {
        let bad = |m: String| Err(DrivenError::Torques(m));
        if self.time.len() < 2 {
            return bad(format!(
                "{} samples; at least 2 are needed",
                self.time.len()
            ));
        }
        if self.values.len() != self.time.len() {
            return bad(format!(
                "{} times but {} torque rows",
                self.time.len(),
                self.values.len()
            ));
        }
        if !self.time.windows(2).all(|w| w[1] > w[0]) || !self.time.iter().all(|t| t.is_finite()) {
            return bad("times must be finite and strictly increasing".into());
        }
        for (k, row) in self.values.iter().enumerate() {
            if row.len() != n_drivers {
                return bad(format!(
                    "sample {k} has {} torques, the model {n_drivers} driver rows",
                    row.len()
                ));
            }
            if !row.iter().all(|x| x.is_finite()) {
                return bad(format!("sample {k} (t = {}) is not finite", self.time[k]));
            }
        }
        Ok(())
    }
}

enum TorqueInterp<'a> {
    Linear(&'a TorqueSeries),
    Cubic(Vec<CubicSpline>),
}

impl TorqueInterp<'_> {
    fn eval(&self, t: f64, out: &mut [f64]) {
        match self {
            TorqueInterp::Linear(s) => {
                let n = s.time.len();
                let k = s.time.partition_point(|&x| x <= t).clamp(1, n - 1) - 1;
                let w = ((t - s.time[k]) / (s.time[k + 1] - s.time[k])).clamp(0.0, 1.0);
                for (d, o) in out.iter_mut().enumerate() {
                    *o = s.values[k][d] + w * (s.values[k + 1][d] - s.values[k][d]);
                }
            }
            TorqueInterp::Cubic(sp) => {
                for (o, s) in out.iter_mut().zip(sp) {
                    *o = s.eval(t);
                }
            }
        }
    }
}

/// Settings of the forward dynamics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimulationSettings {
    /// Step, s (default 0.0025).
    pub dt: f64,
    /// Start time, s (default 0): the time of q0, q̇0.
    pub t_start: f64,
    /// End time, s (`None`: the last torque sample).
    pub t_end: Option<f64>,
    /// Drift control (default projection).
    pub stabilization: Stabilization,
    /// Settings of the coordinate projection (default: the mass metric W = M, the
    /// kinetic-energy norm; tolerance 1e-12).
    pub projection: ProjectionSettings,
    /// Torque interpolation between samples (default linear).
    pub torque_interpolation: TorqueInterpolation,
    /// Record every this many steps (and the last state) (default 1).
    pub record_every: usize,
    /// Relative pivot tolerance of the index-1 matrix (default 1e-14).
    pub pivot_tolerance: f64,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        SimulationSettings {
            dt: 0.0025,
            t_start: 0.0,
            t_end: None,
            stabilization: Stabilization::default(),
            projection: ProjectionSettings {
                metric: MetricKind::Mass,
                tolerance: 1e-12,
                ..ProjectionSettings::default()
            },
            torque_interpolation: TorqueInterpolation::default(),
            record_every: 1,
            pivot_tolerance: 1e-14,
        }
    }
}

impl SimulationSettings {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), DrivenError> {
        let inv = |field, message| Err(DrivenError::InvalidSetting { field, message });
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return inv("dt", format!("must be finite and > 0 (got {})", self.dt));
        }
        if !self.t_start.is_finite() {
            return inv("t_start", "must be finite".into());
        }
        if let Some(t) = self.t_end {
            if !(t.is_finite() && t > self.t_start) {
                return inv("t_end", format!("must be finite and > t_start (got {t})"));
            }
        }
        if let Some((alpha, beta)) = self.stabilization.baumgarte_params() {
            if !(alpha.is_finite() && alpha >= 0.0 && beta.is_finite() && beta >= 0.0) {
                return inv(
                    "stabilization",
                    format!("alpha and beta must be finite and ≥ 0 (got {alpha}, {beta})"),
                );
            }
        }
        if self.record_every == 0 {
            return inv("record_every", "must be at least 1".into());
        }
        if !(self.pivot_tolerance > 0.0 && self.pivot_tolerance < 1e-2) {
            return inv(
                "pivot_tolerance",
                format!("must be in (0, 1e-2) (got {})", self.pivot_tolerance),
            );
        }
        self.projection.validate()?;
        Ok(())
    }
}

/// Constraint drift of a simulation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct DriftReport {
    /// max|C(q0)| and max|C_q q̇0| of the initial state as given.
    pub initial_position: f64,
    /// See `initial_position`.
    pub initial_velocity: f64,
    /// Largest max|C| of the integrator's state after a step, before any projection.
    pub max_position_before_projection: f64,
    /// Largest max|C_q q̇| after a step, before any projection.
    pub max_velocity_before_projection: f64,
    /// Largest max|C| of the state carried on (after projection, if any), over all steps.
    pub max_position: f64,
    /// Largest max|C_q q̇| of the state carried on.
    pub max_velocity: f64,
    /// max|C| at the end.
    pub final_position: f64,
    /// max|C_q q̇| at the end.
    pub final_velocity: f64,
    /// Steps whose position projection did not converge.
    pub projection_failures: usize,
    /// Newton iterations of the position projections, in total.
    pub projection_iterations: usize,
}

/// The result of [`simulate_with`]. Arrays are frame-major and flat over the recorded
/// frames: `q[k * n ..]`; joint angles `joint_angles[k * nr ..]` for the nr revolute joints.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulation {
    /// n.
    pub n_coords: usize,
    /// Number of revolute joints with an angle (nr).
    pub n_angles: usize,
    /// Recorded times, s.
    pub time: Vec<f64>,
    /// Positions.
    pub q: Vec<f64>,
    /// Velocities.
    pub qd: Vec<f64>,
    /// Accelerations (from the index-1 system at the recorded state).
    pub qdd: Vec<f64>,
    /// Joint angles θ(q), unwrapped over the trajectory.
    pub joint_angles: Vec<f64>,
    /// θ̇ = θ_q q̇.
    pub joint_rates: Vec<f64>,
    /// θ̈ = θ_q q̈ + q̇ᵀ∇²θ q̇.
    pub joint_accels: Vec<f64>,
    /// max|C| per recorded frame.
    pub position_drift: Vec<f64>,
    /// max|C_q q̇| per recorded frame.
    pub velocity_drift: Vec<f64>,
    /// Drift summary.
    pub drift: DriftReport,
    /// Steps taken.
    pub steps: usize,
    /// The settings used (with `t_end` resolved).
    pub settings: SimulationSettings,
}

impl Simulation {
    /// Number of recorded frames.
    pub fn n_frames(&self) -> usize {
        self.time.len()
    }

    /// Joint angles at time t, linearly interpolated between recorded frames (exact at
    /// recorded times); `None` outside the recorded span.
    pub fn angles_at(&self, t: f64) -> Option<Vec<f64>> {
        let n = self.time.len();
        let nr = self.n_angles;
        let eps = 1e-9 * self.settings.dt;
        if n == 0 || t < self.time[0] - eps || t > self.time[n - 1] + eps {
            return None;
        }
        if n == 1 {
            return Some(self.joint_angles[..nr].to_vec());
        }
        let k = self.time.partition_point(|&x| x <= t).clamp(1, n - 1) - 1;
        let w = ((t - self.time[k]) / (self.time[k + 1] - self.time[k])).clamp(0.0, 1.0);
        let a = &self.joint_angles[k * nr..(k + 1) * nr];
        let b = &self.joint_angles[(k + 1) * nr..(k + 2) * nr];
        Some(a.iter().zip(b).map(|(x, y)| x + w * (y - x)).collect())
    }

    /// Joint-angle errors against a reference (`reference[k]` the angles at `time[k]`),
    /// over the reference samples inside the recorded span.
    pub fn angle_errors(&self, time: &[f64], reference: &[Vec<f64>]) -> AngleErrors {
        let nr = self.n_angles;
        let mut sum2 = 0.0;
        let mut count = 0usize;
        let mut max = 0.0f64;
        let mut per_joint_max = vec![0.0f64; nr];
        let mut at_end = vec![f64::NAN; nr];
        let mut end_time = f64::NAN;
        for (t, r) in time.iter().zip(reference) {
            if let Some(a) = self.angles_at(*t) {
                for j in 0..nr {
                    let e = (a[j] - r[j]).abs();
                    sum2 += e * e;
                    count += 1;
                    max = max.max(e);
                    per_joint_max[j] = per_joint_max[j].max(e);
                    at_end[j] = e;
                }
                end_time = *t;
            }
        }
        AngleErrors {
            rms: (sum2 / count.max(1) as f64).sqrt(),
            max,
            per_joint_max,
            at_end,
            end_time,
            samples: count / nr.max(1),
        }
    }
}

/// Joint-angle errors of a simulation against a reference.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AngleErrors {
    /// RMS over all joints and samples, rad.
    pub rms: f64,
    /// Largest absolute error, rad.
    pub max: f64,
    /// Largest absolute error per joint, rad.
    pub per_joint_max: Vec<f64>,
    /// Absolute error per joint at the last compared sample, rad.
    pub at_end: Vec<f64>,
    /// Time of the last compared sample, s.
    pub end_time: f64,
    /// Number of compared samples.
    pub samples: usize,
}

/// Buffers and the constant parts of the index-1 system.
struct Index1<'a> {
    model: &'a Model,
    forces: &'a [ExternalForceSeries],
    torques: TorqueInterp<'a>,
    baumgarte: Option<(f64, f64)>,
    pivot_tolerance: f64,
    n: usize,
    m: usize,
    nd: usize,
    mass: Vec<f64>,
    lu: Lu,
    jac: Vec<f64>,
    g: Vec<f64>,
    c: Vec<f64>,
    qd_rhs: Vec<f64>,
    tau: Vec<f64>,
    rhs: Vec<f64>,
    loads: Vec<AppliedLoad>,
}

impl<'a> Index1<'a> {
    /// The system of `model` with its torques interpolated as `settings` says.
    fn new(
        model: &'a Model,
        forces: &'a [ExternalForceSeries],
        torques: &'a TorqueSeries,
        settings: &SimulationSettings,
    ) -> Index1<'a> {
        let (n, m, nd) = (model.n_coords(), model.n_constraints(), model.n_drivers());
        let interp = match settings.torque_interpolation {
            TorqueInterpolation::Linear => TorqueInterp::Linear(torques),
            TorqueInterpolation::Cubic => TorqueInterp::Cubic(
                (0..nd)
                    .map(|d| {
                        let y: Vec<f64> = torques.values.iter().map(|r| r[d]).collect();
                        CubicSpline::new(&torques.time, &y, SplineKind::NotAKnot)
                    })
                    .collect(),
            ),
        };
        let mut mass = vec![0.0; n * n];
        model.mass_matrix_dense(&mut mass);
        Index1 {
            model,
            forces,
            torques: interp,
            baumgarte: settings.stabilization.baumgarte_params(),
            pivot_tolerance: settings.pivot_tolerance,
            n,
            m,
            nd,
            mass,
            lu: Lu::new(n + m),
            jac: vec![0.0; m * n],
            g: vec![0.0; nd * n],
            c: vec![0.0; m],
            qd_rhs: vec![0.0; m],
            tau: vec![0.0; nd],
            rhs: vec![0.0; n + m],
            loads: Vec::new(),
        }
    }

    /// q̈ of [[M, C_qᵀ], [C_q, 0]] [q̈; λ] = [Q_e + Gᵀτ; Q_d − 2αC_q q̇ − β²C] into `qdd`.
    /// Returns false when the matrix is singular or a generalised force is undefined.
    fn accel(&mut self, t: f64, q: &[f64], qd: &[f64], qdd: &mut [f64]) -> bool {
        let (n, m, nd) = (self.n, self.m, self.nd);
        let k = n + m;
        self.model.jacobian(q, &mut self.jac);
        {
            let a = self.lu.matrix_mut();
            a.fill(0.0);
            for i in 0..n {
                a[i * k..i * k + n].copy_from_slice(&self.mass[i * n..(i + 1) * n]);
            }
            for r in 0..m {
                let row = &self.jac[r * n..(r + 1) * n];
                a[(n + r) * k..(n + r) * k + n].copy_from_slice(row);
                for (i, v) in row.iter().enumerate() {
                    a[i * k + n + r] = *v;
                }
            }
        }
        if !self.lu.factor(self.pivot_tolerance) {
            return false;
        }
        // Top: Q_e + Σ_d τ_d G_dᵀ.
        self.loads.clear();
        self.loads
            .extend(self.forces.iter().filter_map(|s| s.at(t)));
        let mut ok = invdyn::generalised_forces(self.model, q, &self.loads, &mut self.rhs[..n]);
        ok &= self.model.driver_rows(q, &mut self.g);
        self.torques.eval(t, &mut self.tau);
        for d in 0..nd {
            let tau = self.tau[d];
            for (r, gv) in self.rhs[..n].iter_mut().zip(&self.g[d * n..(d + 1) * n]) {
                *r += tau * gv;
            }
        }
        // Bottom: Q_d (− 2αĊ − β²C).
        self.model.qd_rhs(q, qd, &mut self.qd_rhs);
        if let Some((alpha, beta)) = self.baumgarte {
            self.model.eval(q, &mut self.c);
            for r in 0..m {
                let cd: f64 = self.jac[r * n..(r + 1) * n]
                    .iter()
                    .zip(qd)
                    .map(|(a, b)| a * b)
                    .sum();
                self.qd_rhs[r] -= 2.0 * alpha * cd + beta * beta * self.c[r];
            }
        }
        self.rhs[n..].copy_from_slice(&self.qd_rhs);
        self.lu.solve(&mut self.rhs);
        qdd.copy_from_slice(&self.rhs[..n]);
        ok && qdd.iter().all(|x| x.is_finite())
    }
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(
        0.0f64,
        |m, v| if v.is_nan() { f64::NAN } else { m.max(v.abs()) },
    )
}

/// max|C(q)| and max|C_q q̇|.
pub fn constraint_drift(model: &Model, q: &[f64], qd: &[f64]) -> (f64, f64) {
    let (n, m) = (model.n_coords(), model.n_constraints());
    let mut c = vec![0.0; m];
    model.eval(q, &mut c);
    let mut jac = vec![0.0; m * n];
    model.jacobian(q, &mut jac);
    let v = (0..m)
        .map(|r| {
            jac[r * n..(r + 1) * n]
                .iter()
                .zip(qd)
                .map(|(a, b)| a * b)
                .sum::<f64>()
        })
        .collect::<Vec<_>>();
    (max_abs(&c), max_abs(&v))
}

/// Forward dynamics of the natural-coordinate model driven by joint torques and external
/// forces, from (q0, q̇0) at `settings.t_start`:
///
/// [[M, C_qᵀ], [C_q, 0]] [q̈; λ] = [Q_e + Σ_d τ_d G_dᵀ; Q_d (− 2αĊ − β²C)]
///
/// (G the driver rows, eq. 17; τ positive on the child, negative on the parent), integrated
/// by the classical fourth-order Runge–Kutta method on (q, q̇) with the torques interpolated
/// between samples and the external forces by [`ExternalForceSeries::at`]; after each step
/// the stabilisation of `settings.stabilization`. When it projects, the initial state is
/// projected too. At most [`MAX_STEPS`] steps (an error beyond, before any is taken).
pub fn simulate_with(
    model: &Model,
    torques: &TorqueSeries,
    forces: &[ExternalForceSeries],
    q0: &[f64],
    qd0: &[f64],
    settings: &SimulationSettings,
) -> Result<Simulation, DrivenError> {
    simulate_observed(model, torques, forces, q0, qd0, settings, &mut |_, _| {})
}

/// Most steps [`simulate_with`] takes: 10⁷ (at the default step of 2.5 ms, about seven hours
/// of motion; a minute or more of computing for the smallest models). A longer run is
/// refused before it starts, naming the step and the span.
pub const MAX_STEPS: usize = 10_000_000;

/// The number of steps of `dt` over `span` seconds, as [`simulate_with`] takes them
/// (at least 1; a non-finite or huge count comes back as is, as an f64).
pub fn step_count(span: f64, dt: f64) -> f64 {
    ((span / dt) - 1e-9).ceil().max(1.0)
}

/// [`simulate_with`], calling `progress(steps done, steps in all)` after each step.
pub fn simulate_observed(
    model: &Model,
    torques: &TorqueSeries,
    forces: &[ExternalForceSeries],
    q0: &[f64],
    qd0: &[f64],
    settings: &SimulationSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Simulation, DrivenError> {
    settings.validate()?;
    let (t_start, t_end) = check_inputs(model, torques, q0, qd0, settings)?;
    let steps = step_count(t_end - t_start, settings.dt);
    if !(steps <= MAX_STEPS as f64) {
        return Err(DrivenError::InvalidSetting {
            field: "dt",
            message: format!(
                "a step of {} s over the {} s from {t_start} s to {t_end} s makes {steps:.3e} steps, more than the {MAX_STEPS} allowed (driven::MAX_STEPS)",
                settings.dt,
                t_end - t_start
            ),
        });
    }
    let n = model.n_coords();
    let mut used = settings.clone();
    used.t_end = Some(t_end);
    let mut sys = Index1::new(model, forces, torques, settings);
    let projects = settings.stabilization.projects();
    let projector = Projector::new(model, &settings.projection)?;
    let frames = projector.frames();
    let mut pws = frames.workspace();
    let mut drift = DriftReport::default();
    let (p0, v0) = constraint_drift(model, q0, qd0);
    drift.initial_position = p0;
    drift.initial_velocity = v0;

    let mut q = q0.to_vec();
    let mut v = qd0.to_vec();
    // (errors only for lengths, which are the model's: checked above)
    let project = |q: &mut [f64],
                   v: &mut [f64],
                   ws: &mut SparseWorkspace,
                   d: &mut DriftReport|
     -> Result<(), projection::ProjectionError> {
        let rep = projection::project_position_frame(&frames, q, ws)?;
        d.projection_iterations += rep.iterations;
        if !rep.is_ok() {
            d.projection_failures += 1;
        }
        projection::project_velocity_frame(&frames, q, v, ws)?;
        Ok(())
    };
    if projects {
        project(&mut q, &mut v, &mut pws, &mut drift)?;
    }

    let n_steps = steps as usize;
    let mut rec = Recorder::new(model, n_steps, drift, used);
    let mut rk = Rk4::new(n);
    let mut t = t_start;
    for step in 0..n_steps {
        let t_next = if step + 1 == n_steps {
            t_end
        } else {
            t_start + (step + 1) as f64 * settings.dt
        };
        let record = step % settings.record_every == 0;
        rk.step(
            &mut sys,
            step,
            (t, t_next),
            (&mut q, &mut v),
            record.then_some(&mut rec),
        )?;
        t = t_next;
        if !q.iter().chain(&v).all(|x| x.is_finite()) {
            return Err(DrivenError::Diverged { step, time: t });
        }
        let (pc, vc) = constraint_drift(model, &q, &v);
        let d = &mut rec.sim.drift;
        d.max_position_before_projection = d.max_position_before_projection.max(pc);
        d.max_velocity_before_projection = d.max_velocity_before_projection.max(vc);
        let (pc, vc) = if projects {
            project(&mut q, &mut v, &mut pws, &mut rec.sim.drift)?;
            constraint_drift(model, &q, &v)
        } else {
            (pc, vc)
        };
        let d = &mut rec.sim.drift;
        d.max_position = d.max_position.max(pc);
        d.max_velocity = d.max_velocity.max(vc);
        progress(step + 1, n_steps);
    }
    if !sys.accel(t, &q, &v, &mut rk.a1) {
        return Err(singular(n_steps, t));
    }
    rec.record(t, &q, &v, &rk.a1);
    let mut sim = rec.sim;
    let (pc, vc) = constraint_drift(model, &q, &v);
    sim.drift.final_position = pc;
    sim.drift.final_velocity = vc;
    Ok(sim)
}

/// The initial state's lengths and values, the torques against the model, and the span of
/// the simulation inside the torques' time span: returns (t_start, t_end).
fn check_inputs(
    model: &Model,
    torques: &TorqueSeries,
    q0: &[f64],
    qd0: &[f64],
    settings: &SimulationSettings,
) -> Result<(f64, f64), DrivenError> {
    let n = model.n_coords();
    for (what, x) in [("q0", q0), ("qd0", qd0)] {
        if x.len() != n {
            return Err(DrivenError::Shape {
                what,
                expected: n,
                got: x.len(),
            });
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(DrivenError::InvalidSetting {
                field: what,
                message: "not finite".into(),
            });
        }
    }
    torques.validate(model.n_drivers())?;
    let (t0, t_last) = (torques.time[0], torques.time[torques.time.len() - 1]);
    let t_start = settings.t_start;
    let t_end = settings.t_end.unwrap_or(t_last);
    let eps = 1e-9 * settings.dt;
    if t_start < t0 - eps || t_end > t_last + eps || t_end <= t_start {
        return Err(DrivenError::Torques(format!(
            "the torques cover [{t0}, {t_last}] s, the simulation asks for [{t_start}, {t_end}] s"
        )));
    }
    Ok((t_start, t_end))
}

/// The index-1 matrix was singular at this step and time.
fn singular(step: usize, time: f64) -> DrivenError {
    DrivenError::Singular {
        what: "index-1 matrix [[M, C_qᵀ], [C_q, 0]]",
        index: step,
        time,
    }
}

/// The recorded samples of a simulation, with the joint angles continued from sample to
/// sample.
struct Recorder<'a> {
    model: &'a Model,
    drivers: Vec<crate::angles::AngleDriver>,
    prev_angles: Option<Vec<f64>>,
    sim: Simulation,
}

impl<'a> Recorder<'a> {
    fn new(model: &'a Model, steps: usize, drift: DriftReport, used: SimulationSettings) -> Self {
        let drivers = angle_drivers(model);
        let sim = Simulation {
            n_coords: model.n_coords(),
            n_angles: drivers.len(),
            time: Vec::new(),
            q: Vec::new(),
            qd: Vec::new(),
            qdd: Vec::new(),
            joint_angles: Vec::new(),
            joint_rates: Vec::new(),
            joint_accels: Vec::new(),
            position_drift: Vec::new(),
            velocity_drift: Vec::new(),
            drift,
            steps,
            settings: used,
        };
        Recorder {
            model,
            drivers,
            prev_angles: None,
            sim,
        }
    }

    /// One sample: the state, its constraint drift and the joint angles, rates and
    /// accelerations.
    fn record(&mut self, t: f64, q: &[f64], v: &[f64], a: &[f64]) {
        let sim = &mut self.sim;
        let (pc, vc) = constraint_drift(self.model, q, v);
        sim.time.push(t);
        sim.q.extend_from_slice(q);
        sim.qd.extend_from_slice(v);
        sim.qdd.extend_from_slice(a);
        sim.position_drift.push(pc);
        sim.velocity_drift.push(vc);
        let mut ang = Vec::with_capacity(self.drivers.len());
        for (i, d) in self.drivers.iter().enumerate() {
            let raw = d.angle(q);
            let u = match &self.prev_angles {
                Some(p) => p[i] + wrap_angle(raw - p[i]),
                None => raw,
            };
            ang.push(u);
            let (r, acc) = d.rates(q, v, Some(a));
            sim.joint_rates.push(r);
            sim.joint_accels.push(acc);
        }
        sim.joint_angles.extend_from_slice(&ang);
        self.prev_angles = Some(ang);
    }
}

/// The stages of the classical fourth-order Runge–Kutta step on (q, q̇).
struct Rk4 {
    a1: Vec<f64>,
    stages: [[Vec<f64>; 3]; 3],
}

impl Rk4 {
    fn new(n: usize) -> Rk4 {
        let z = || [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        Rk4 {
            a1: vec![0.0; n],
            stages: [z(), z(), z()],
        }
    }

    /// One step from t to t_next of (q, v), recording the start of the step into `rec`.
    fn step(
        &mut self,
        sys: &mut Index1<'_>,
        step: usize,
        (t, t_next): (f64, f64),
        (q, v): (&mut [f64], &mut [f64]),
        rec: Option<&mut Recorder<'_>>,
    ) -> Result<(), DrivenError> {
        let h = t_next - t;
        let n = q.len();
        let a1 = &mut self.a1;
        if !sys.accel(t, q, v, a1) {
            return Err(singular(step, t));
        }
        if let Some(rec) = rec {
            rec.record(t, q, v, a1);
        }
        let [[q2, v2, a2], [q3, v3, a3], [q4, v4, a4]] = &mut self.stages;
        for i in 0..n {
            q2[i] = q[i] + 0.5 * h * v[i];
            v2[i] = v[i] + 0.5 * h * a1[i];
        }
        if !sys.accel(t + 0.5 * h, q2, v2, a2) {
            return Err(singular(step, t + 0.5 * h));
        }
        for i in 0..n {
            q3[i] = q[i] + 0.5 * h * v2[i];
            v3[i] = v[i] + 0.5 * h * a2[i];
        }
        if !sys.accel(t + 0.5 * h, q3, v3, a3) {
            return Err(singular(step, t + 0.5 * h));
        }
        for i in 0..n {
            q4[i] = q[i] + h * v3[i];
            v4[i] = v[i] + h * a3[i];
        }
        if !sys.accel(t_next, q4, v4, a4) {
            return Err(singular(step, t_next));
        }
        for i in 0..n {
            q[i] += h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            v[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
        Ok(())
    }
}
