//! Accuracy against a known truth (the layouts of `truth_natural.csv` and
//! `truth_loads.csv`): RMS errors of coordinates, rates, accelerations, joint torques and
//! reaction forces (|F − F_true|), over all frames and over the interior (the first and last
//! `trim_s` seconds left out), as `shared/reference/numpy_method/evaluate.py` defines them.
//!
//! Every joint kind is scored: its torque columns are `natcoord::JointKind::torque_labels`
//! (`<J>_tau` of a revolute joint, `<J>_tau_1 _tau_2` of a universal one, `<J>_tau_x _y _z`
//! of a spherical joint and the residual moment of a free one), the error the magnitude of
//! the difference |τ − τ_true| (the signed difference for one component). Frames are matched
//! to the truth's rows by time (to a millionth of the sampling interval), not by index:
//! frames with no truth row at their time are not compared.

use natcoord::{Constraints, Model};
use pipeline::{Kinematics, Outcome};
use serde::Serialize;
use std::path::Path;

/// The truth of a trial.
#[derive(Clone, Debug)]
pub struct Truth {
    /// Times.
    pub time: Vec<f64>,
    /// Exact kinematics, frames × n.
    pub kin: Kinematics,
    /// Per truth row, per joint: (F, τ), τ's components as the joint kind's torque labels
    /// (the rest 0).
    pub loads: Vec<Vec<([f64; 3], [f64; 3])>>,
}

/// Errors of one kinematics/loads set over one frame selection.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ErrorSet {
    /// RMS torque error per joint, N·m.
    pub torque_rms: Vec<f64>,
    /// RMS of |F − F_true| per joint, N.
    pub force_rms: Vec<f64>,
    /// Mean over joints of `torque_rms`.
    pub torque_mean: f64,
    /// Mean over joints of `force_rms`.
    pub force_mean: f64,
    /// RMS coordinate error (all 12 n coordinates), m or 1.
    pub position_rms: f64,
    /// RMS velocity error.
    pub velocity_rms: f64,
    /// RMS acceleration error.
    pub acceleration_rms: f64,
    /// Largest |C(q)| with the model's constants, over the selection.
    pub max_constraint: f64,
    /// Frames compared (finite on both sides).
    pub frames: usize,
}

/// Corrected and filtered-only errors, all frames and interior.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Comparison {
    /// Corrected, all frames.
    pub corrected_all: ErrorSet,
    /// Corrected, interior.
    pub corrected_interior: ErrorSet,
    /// Filtered-only, all frames.
    pub filtered_all: ErrorSet,
    /// Filtered-only, interior.
    pub filtered_interior: ErrorSet,
    /// Seconds left out at each end for "interior".
    pub trim_s: f64,
}

/// Errors for reading a truth directory.
#[derive(Debug, thiserror::Error)]
pub enum TruthError {
    /// A file could not be read.
    #[error(transparent)]
    Format(#[from] formats::FormatError),
    /// A column is missing.
    #[error("{file}: no column {column}")]
    Column {
        /// File.
        file: String,
        /// Column.
        column: String,
    },
}

impl Truth {
    /// Reads `truth_natural.csv` and `truth_loads.csv` from `dir`.
    pub fn read(dir: &Path, model: &Model) -> Result<Truth, TruthError> {
        let nat_path = dir.join("truth_natural.csv");
        let nat = formats::csv::read(&nat_path)?;
        let header = natcoord::natural_csv_header(model);
        let col = |t: &formats::Table, file: &Path, name: &str| -> Result<Vec<f64>, TruthError> {
            t.column(name)
                .map(|c| c.to_vec())
                .ok_or_else(|| TruthError::Column {
                    file: file.display().to_string(),
                    column: name.to_string(),
                })
        };
        let time = col(&nat, &nat_path, "time")?;
        let frames = time.len();
        let n = model.n_coords();
        let mut kin = Kinematics {
            q: vec![0.0; frames * n],
            qd: vec![0.0; frames * n],
            qdd: vec![0.0; frames * n],
        };
        for (b, _) in model.bodies().iter().enumerate() {
            for c in 0..12 {
                for (s, arr) in [(0, &mut kin.q), (1, &mut kin.qd), (2, &mut kin.qdd)] {
                    let name = &header[1 + 36 * b + 12 * s + c];
                    let v = col(&nat, &nat_path, name)?;
                    for k in 0..frames {
                        arr[k * n + 12 * b + c] = v[k];
                    }
                }
            }
        }
        let loads_path = dir.join("truth_loads.csv");
        let lt = formats::csv::read(&loads_path)?;
        let mut loads = vec![Vec::new(); frames];
        for j in model.joints() {
            let fx = col(&lt, &loads_path, &format!("{}_Fx", j.name))?;
            let fy = col(&lt, &loads_path, &format!("{}_Fy", j.name))?;
            let fz = col(&lt, &loads_path, &format!("{}_Fz", j.name))?;
            let taus = j
                .kind
                .torque_labels()
                .iter()
                .map(|l| col(&lt, &loads_path, &format!("{}_{l}", j.name)))
                .collect::<Result<Vec<_>, _>>()?;
            for k in 0..frames.min(fx.len()) {
                let mut tau = [0.0; 3];
                for (t, c) in tau.iter_mut().zip(&taus) {
                    *t = c[k];
                }
                loads[k].push(([fx[k], fy[k], fz[k]], tau));
            }
        }
        Ok(Truth { time, kin, loads })
    }
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// The signed difference of a one-component torque, else the magnitude of the difference.
fn torque_error(a: &[f64], b: &[f64]) -> f64 {
    match (a, b) {
        ([x], [y]) => x - y,
        _ => a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt(),
    }
}

/// The truth row at time `t` (to a millionth of the truth's sampling interval).
fn truth_row(truth: &Truth, t: Option<f64>) -> Option<usize> {
    let t = t?;
    let tt = &truth.time;
    let dt = if tt.len() > 1 { tt[1] - tt[0] } else { 1.0 };
    let k = tt.partition_point(|&x| x < t - 1e-6 * dt);
    (k < tt.len() && (tt[k] - t).abs() <= 1e-6 * dt).then_some(k)
}

/// Errors of `kin` and `loads` (frames at `time`) against `truth` over frames `sel`.
pub fn error_set(
    model: &Model,
    time: &[f64],
    kin: &Kinematics,
    loads: &invdyn::TrialDynamics,
    truth: &Truth,
    sel: std::ops::Range<usize>,
) -> ErrorSet {
    let n = model.n_coords();
    let nj = model.joints().len();
    let mut tau_e = vec![Vec::new(); nj];
    let mut f_e = vec![Vec::new(); nj];
    let (mut pe, mut ve, mut ae) = (Vec::new(), Vec::new(), Vec::new());
    let mut cmax = 0.0f64;
    let mut c = vec![0.0; model.n_constraints()];
    let mut frames = 0;
    for k in sel {
        let Some(row) = truth_row(truth, time.get(k).copied()) else {
            continue;
        };
        let (Some(fd), Some(tl)) = (loads.frame(k), truth.loads.get(row)) else {
            continue;
        };
        let q = &kin.q[k * n..(k + 1) * n];
        if !q.iter().all(|x| x.is_finite()) || fd.status != invdyn::DynStatus::Solved {
            continue;
        }
        frames += 1;
        for (j, (jl, (ft, tt))) in fd.joints.iter().zip(tl).enumerate() {
            let nt = model.joints()[j].kind.torque_labels().len();
            tau_e[j].push(torque_error(&jl.torque[..nt], &tt[..nt]));
            let d = [
                jl.force[0] - ft[0],
                jl.force[1] - ft[1],
                jl.force[2] - ft[2],
            ];
            f_e[j].push((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
        }
        for (i, &qi) in q.iter().enumerate() {
            pe.push(qi - truth.kin.q[row * n + i]);
            ve.push(kin.qd[k * n + i] - truth.kin.qd[row * n + i]);
            ae.push(kin.qdd[k * n + i] - truth.kin.qdd[row * n + i]);
        }
        model.eval(q, &mut c);
        cmax = c.iter().fold(cmax, |m, x| m.max(x.abs()));
    }
    let torque_rms: Vec<f64> = tau_e.iter().map(|v| rms(v)).collect();
    let force_rms: Vec<f64> = f_e.iter().map(|v| rms(v)).collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    ErrorSet {
        torque_mean: mean(&torque_rms),
        force_mean: mean(&force_rms),
        torque_rms,
        force_rms,
        position_rms: rms(&pe),
        velocity_rms: rms(&ve),
        acceleration_rms: rms(&ae),
        max_constraint: cmax,
        frames,
    }
}

/// Corrected vs filtered-only, all frames and interior. Constraint violations are measured
/// with the *model file's* constants (`model`), the truth's.
pub fn compare(model: &Model, outcome: &Outcome, truth: &Truth, trim_s: f64) -> Comparison {
    let frames = outcome.time.len();
    let rate = if frames > 1 {
        1.0 / (outcome.time[1] - outcome.time[0])
    } else {
        1.0
    };
    let trim = ((trim_s * rate).round() as usize).min(frames / 2);
    let all = 0..frames;
    let interior = trim..frames - trim;
    Comparison {
        corrected_all: error_set(
            model,
            &outcome.time,
            &outcome.corrected,
            &outcome.loads,
            truth,
            all.clone(),
        ),
        corrected_interior: error_set(
            model,
            &outcome.time,
            &outcome.corrected,
            &outcome.loads,
            truth,
            interior.clone(),
        ),
        filtered_all: error_set(
            model,
            &outcome.time,
            &outcome.baseline,
            &outcome.baseline_loads,
            truth,
            all,
        ),
        filtered_interior: error_set(
            model,
            &outcome.time,
            &outcome.baseline,
            &outcome.baseline_loads,
            truth,
            interior,
        ),
        trim_s,
    }
}

impl Truth {
    /// The truth of a synthetic reference (exact kinematics; loads from invdyn on them,
    /// which `synth`'s tests check against the independent engine's `truth_loads.csv`).
    pub fn from_reference(model: &Model, r: &synth::Reference) -> Result<Truth, synth::SynthError> {
        let dyns = synth::reference_loads(model, r)?;
        let flat = |v: &Vec<Vec<f64>>| v.iter().flatten().copied().collect::<Vec<f64>>();
        let loads = dyns
            .iter()
            .map(|fd| fd.joints.iter().map(|j| (j.force, j.torque)).collect())
            .collect();
        Ok(Truth {
            time: r.time().to_vec(),
            kin: Kinematics {
                q: flat(&r.natural.q),
                qd: flat(&r.natural.qd),
                qdd: flat(&r.natural.qdd),
            },
            loads,
        })
    }
}

/// A pipeline input from synthetic markers (`markers[frame][marker]`, m) and the
/// reference's applied force.
pub fn input_from_reference(
    r: &synth::Reference,
    markers: &[Vec<[f64; 3]>],
    rate_hz: f64,
) -> pipeline::TrialInput {
    pipeline::TrialInput {
        rate_hz,
        time: r.time().to_vec(),
        markers: markers.iter().flatten().copied().collect(),
        forces: r.force_series().into_iter().collect(),
    }
}
