//! Reading trials and external forces for the pipeline, and writing its tables.
//!
//! * Markers: TRC or C3D ([`read_markers`]); units from the file, converted to metres; time
//!   rebuilt from the frame number and the rate; the model's markers picked by name
//!   ([`map_markers`], an error lists every marker the model needs and the file lacks).
//! * External forces: OpenSim external-loads columns `<name>_vx _vy _vz`, `<name>_px _py _pz`,
//!   optional `<name>_torque_x _y _z`, matched to the model file's `forces[]` names
//!   ([`forces_from_table`]); from a MOT/STO file or from the force platforms of a C3D
//!   (`fp<k>` names).
//! * Tables in the layouts of `truth_natural.csv` and `truth_loads.csv`, written whole
//!   (temporary file + rename) with gaps (NaN) as empty fields ([`write_csv`]).

use crate::pipeline::{Kinematics, TrialInput};
use anyhow::{bail, Context};
use invdyn::{ExternalForceSeries, TrialDynamics};
use natcoord::Model;
use rayon::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};

/// An error's message alone: the readers' errors already name the file (and the line), and
/// repeat their cause in the message, so the chain is cut to print each fact once.
pub fn flat(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// Reads a model file (JSON); errors name the file and the line.
pub fn read_model(path: &Path) -> anyhow::Result<Model> {
    Model::from_file(path)
        .map_err(flat)
        .context("reading the model")
}

/// The kind of a marker file, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MarkerFormat {
    /// OpenSim TRC.
    Trc,
    /// C3D.
    C3d,
}

/// What a marker file gave: the trial (in the file's units) and, for a C3D with force
/// platforms, their external-loads table.
#[derive(Debug)]
pub struct MarkerFile {
    /// The file.
    pub path: PathBuf,
    /// Its format.
    pub format: MarkerFormat,
    /// Marker trajectories in the file's units.
    pub trial: formats::MarkerTrial,
    /// The C3D's force platforms as an external-loads table (`fp<k>_…` columns).
    pub platforms: Option<formats::Table>,
}

/// Reads a TRC or C3D marker file (by extension).
pub fn read_markers(path: &Path) -> anyhow::Result<MarkerFile> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "trc" => {
            let trial = formats::trc::read(path)
                .map_err(flat)
                .context("reading the markers")?;
            Ok(MarkerFile {
                path: path.to_path_buf(),
                format: MarkerFormat::Trc,
                trial,
                platforms: None,
            })
        }
        "c3d" => {
            let c3d = formats::c3d::read(path)
                .map_err(flat)
                .context("reading the markers")?;
            let platforms =
                (!c3d.platforms.is_empty()).then(|| formats::c3d::to_forces_table(&c3d));
            Ok(MarkerFile {
                path: path.to_path_buf(),
                format: MarkerFormat::C3d,
                trial: c3d.markers,
                platforms,
            })
        }
        _ => bail!(
            "{}: unsupported marker file (expected .trc or .c3d)",
            path.display()
        ),
    }
}

/// The model's markers, frame-major in model order, in metres (NaN = gap). Fails with the
/// list of the markers the model needs and the file lacks.
pub fn map_markers(
    model: &Model,
    trial: &formats::MarkerTrial,
    source: &Path,
) -> anyhow::Result<Vec<[f64; 3]>> {
    trial
        .check(&source.display().to_string())
        .map_err(flat)
        .context("reading the markers")?;
    let mut idx = Vec::with_capacity(model.markers.len());
    let mut missing = Vec::new();
    for m in &model.markers {
        match trial.marker_index(&m.name) {
            Some(i) => idx.push(i),
            None => missing.push(m.name.clone()),
        }
    }
    if !missing.is_empty() {
        bail!(
            "{}: {} marker(s) the model needs are not in the file: {} (the file has: {})",
            source.display(),
            missing.len(),
            missing.join(", "),
            trial.labels.join(", ")
        );
    }
    let f = trial.units.to_metres();
    let nm = trial.n_markers();
    let mut out = vec![[f64::NAN; 3]; trial.n_frames * idx.len()];
    if idx.is_empty() {
        return Ok(out);
    }
    // frames in parallel (a long trial is millions of coordinates)
    out.par_chunks_mut(idx.len())
        .enumerate()
        .for_each(|(k, row)| {
            for (o, &i) in row.iter_mut().zip(&idx) {
                let p = trial.positions[k * nm + i];
                if p.iter().all(|v| v.is_finite()) {
                    *o = [p[0] * f, p[1] * f, p[2] * f];
                }
            }
        });
    Ok(out)
}

/// Markers of the file that the model does not use.
pub fn unused_markers(model: &Model, trial: &formats::MarkerTrial) -> Vec<String> {
    trial
        .labels
        .iter()
        .filter(|l| {
            !model
                .markers
                .iter()
                .any(|m| m.name == **l || m.name.eq_ignore_ascii_case(l))
        })
        .cloned()
        .collect()
}

/// The model's external forces from an external-loads table: for each name of the model
/// file's `forces[]`, the columns `<name>_vx _vy _vz` and `<name>_px _py _pz` (required) and
/// `<name>_torque_x _y _z` (optional), time from the `time` column. Fails naming the file
/// and every missing column.
pub fn forces_from_table(
    model: &Model,
    table: &formats::Table,
    source: &str,
) -> anyhow::Result<Vec<ExternalForceSeries>> {
    let time = table
        .time()
        .with_context(|| format!("{source}: no `time` column"))?
        .to_vec();
    for (i, w) in time.windows(2).enumerate() {
        if !(w[0].is_finite() && w[1].is_finite() && w[1] > w[0]) {
            bail!(
                "{source}: the time column must be finite and strictly increasing (rows {} and {}: {} then {})",
                i + 1,
                i + 2,
                w[0],
                w[1]
            );
        }
    }
    let mut out = Vec::new();
    let mut missing = Vec::new();
    for f in &model.forces {
        let get = |s: &str| table.column(&format!("{}_{s}", f.name));
        let need = ["vx", "vy", "vz", "px", "py", "pz"];
        let lacking: Vec<String> = need
            .iter()
            .filter(|s| get(s).is_none())
            .map(|s| format!("{}_{s}", f.name))
            .collect();
        if !lacking.is_empty() {
            missing.extend(lacking);
            continue;
        }
        let col = |s: &str| get(s).map(|c| c.to_vec()).unwrap_or_default();
        let (vx, vy, vz) = (col("vx"), col("vy"), col("vz"));
        let (px, py, pz) = (col("px"), col("py"), col("pz"));
        let tq: Vec<Option<&[f64]>> = ["torque_x", "torque_y", "torque_z"]
            .iter()
            .map(|s| get(s))
            .collect();
        let torque = match (tq[0], tq[1], tq[2]) {
            (Some(x), Some(y), Some(z)) => (0..time.len()).map(|k| [x[k], y[k], z[k]]).collect(),
            (None, None, None) => Vec::new(),
            _ => bail!(
                "{source}: force `{}` has only some of {0}_torque_x, {0}_torque_y, {0}_torque_z",
                f.name
            ),
        };
        out.push(ExternalForceSeries {
            name: f.name.clone(),
            body: f.body,
            time: time.clone(),
            force: (0..time.len()).map(|k| [vx[k], vy[k], vz[k]]).collect(),
            point: (0..time.len()).map(|k| [px[k], py[k], pz[k]]).collect(),
            torque,
        });
    }
    if !missing.is_empty() {
        bail!(
            "{source}: no columns for the model's external force(s): missing {} (the file has: {})",
            missing.join(", "),
            table.labels.join(", ")
        );
    }
    Ok(out)
}

/// Reads a MOT/STO (or CSV) external-loads file and maps it to the model's forces.
pub fn read_forces(model: &Model, path: &Path) -> anyhow::Result<Vec<ExternalForceSeries>> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let table = match ext.as_str() {
        "csv" => formats::csv::read(path),
        _ => formats::mot::read(path),
    }
    .map_err(flat)
    .context("reading the external forces")?;
    forces_from_table(model, &table, &path.display().to_string())
}

/// A trial read from files, ready for [`crate::pipeline::process_trial`].
#[derive(Debug)]
pub struct LoadedTrial {
    /// The pipeline input.
    pub input: TrialInput,
    /// The marker file as read.
    pub markers: MarkerFile,
    /// Where the external forces come from (`none`, the MOT path, or `c3d force platforms`).
    pub forces_source: String,
    /// Notes for the user (unused markers, forces taken as zero, ...).
    pub notes: Vec<String>,
}

/// Reads markers (TRC/C3D) and, if given, the external forces (MOT; else a C3D's
/// platforms), and builds the pipeline input.
pub fn load_trial(
    model: &Model,
    markers: &Path,
    forces: Option<&Path>,
    assign_nearest: Option<&[usize]>,
) -> anyhow::Result<LoadedTrial> {
    // the marker and the force files read side by side (a marker error is reported first)
    let (mf, forces_read) = rayon::join(
        || read_markers(markers),
        || forces.map(|p| read_forces(model, p)),
    );
    let mf = mf?;
    let trial = &mf.trial;
    let positions = map_markers(model, trial, markers)?;
    let mut notes = Vec::new();
    let unused = unused_markers(model, trial);
    if !unused.is_empty() {
        notes.push(format!(
            "{} marker(s) of {} not in the model, ignored: {}",
            unused.len(),
            markers.display(),
            unused.join(", ")
        ));
    }
    let marker_time: Vec<f64> = (0..trial.n_frames).map(|k| trial.time(k)).collect();
    let (series, forces_source) = match (forces, &mf.platforms) {
        (Some(p), _) => match forces_read {
            Some(r) => (r?, p.display().to_string()),
            None => (read_forces(model, p)?, p.display().to_string()),
        },
        (None, Some(t)) if assign_nearest.is_some() => {
            let src = format!(
                "{} (force platforms, assigned to the nearest body)",
                markers.display()
            );
            let s = assign_platforms_nearest(
                model,
                t,
                &positions,
                &marker_time,
                assign_nearest.unwrap_or(&[]),
                &src,
            )?;
            for x in &s {
                notes.push(format!(
                    "platform load {} applied to body {}",
                    x.name, model.bodies[x.body].name
                ));
            }
            (s, src)
        }
        (None, Some(t)) if !model.forces.is_empty() => (
            forces_from_table(
                model,
                t,
                &format!("{} (force platforms)", markers.display()),
            )?,
            format!("{} (force platforms)", markers.display()),
        ),
        _ => {
            if !model.forces.is_empty() {
                let names: Vec<&str> = model.forces.iter().map(|f| f.name.as_str()).collect();
                notes.push(format!(
                    "no external forces given: the model's force(s) {} are taken as zero",
                    names.join(", ")
                ));
            }
            (Vec::new(), "none".to_string())
        }
    };
    Ok(LoadedTrial {
        input: TrialInput {
            rate_hz: trial.rate_hz,
            time: marker_time,
            markers: positions,
            forces: series,
        },
        markers: mf,
        forces_source,
        notes,
    })
}

/// Writes a comma-separated table (one header row) whole, refusing to overwrite `inputs`.
/// Non-finite values are written as empty fields.
pub fn write_csv(
    path: &Path,
    header: &[String],
    rows: &[Vec<f64>],
    inputs: &[&Path],
) -> anyhow::Result<()> {
    write_csv_rows(path, header, rows.len(), inputs, |k, row| {
        row.extend(&rows[k])
    })
}

/// One row of a table being formatted: values appended with [`RowWriter::push`] /
/// [`RowWriter::extend`] go straight into the block's text, comma-separated, as the
/// shortest round-trip decimal (NaN as an empty field).
pub struct RowWriter<'a> {
    buf: &'a mut String,
    first: bool,
}

impl RowWriter<'_> {
    /// Appends one value.
    #[inline]
    pub fn push(&mut self, v: f64) {
        if !self.first {
            self.buf.push(',');
        }
        self.first = false;
        formats::number::push_number(self.buf, v);
    }

    /// Appends values in order.
    #[inline]
    pub fn extend(&mut self, vs: &[f64]) {
        for &v in vs {
            self.push(v);
        }
    }
}

/// [`write_csv`] with row k produced by `fill(k, row)` (row empty on entry): blocks of rows
/// are generated and formatted in parallel (rayon) with the shortest round-trip decimal
/// (NaN as an empty field) and written in order, a few blocks at a time into reused
/// buffers ([`formats::blocks`]) — no table of rows and no string of the whole file.
pub fn write_csv_rows<F>(
    path: &Path,
    header: &[String],
    n_rows: usize,
    inputs: &[&Path],
    fill: F,
) -> anyhow::Result<()>
where
    F: Fn(usize, &mut RowWriter) + Sync,
{
    let head = header.join(",") + "\n";
    formats::write_atomic_guarded(path, inputs, |w: &mut (dyn Write + Send)| {
        let err = |e: std::io::Error| formats::FormatError::Invalid {
            file: path.display().to_string(),
            message: format!("cannot write: {e}"),
        };
        w.write_all(head.as_bytes()).map_err(err)?;
        formats::blocks::write_row_blocks(w, n_rows, |k, line| {
            fill(
                k,
                &mut RowWriter {
                    buf: line,
                    first: true,
                },
            );
            line.push('\n');
        })
        .map_err(err)
    })
    .map_err(flat)
}

/// Writes the kinematics table of `kin` (layout of `truth_natural.csv`,
/// [`natcoord::natural_csv_header`]) without building its rows first.
pub fn write_kinematics_csv(
    path: &Path,
    model: &Model,
    time: &[f64],
    kin: &Kinematics,
    inputs: &[&Path],
) -> anyhow::Result<()> {
    let n = model.n_coords();
    let header = natcoord::natural_csv_header(model);
    write_csv_rows(path, &header, time.len(), inputs, |k, row| {
        row.push(time[k]);
        for b in 0..n / natcoord::NB {
            let r = k * n + natcoord::NB * b..k * n + natcoord::NB * (b + 1);
            row.extend(&kin.q[r.clone()]);
            row.extend(&kin.qd[r.clone()]);
            row.extend(&kin.qdd[r]);
        }
    })
}

/// Writes a text file whole (temporary file + rename), refusing to overwrite `inputs`.
pub fn write_text(path: &Path, text: &str, inputs: &[&Path]) -> anyhow::Result<()> {
    write_text_parts(path, &[text], inputs)
}

/// [`write_text`] of the concatenation of `parts`, written one after the other (not joined
/// into one string first).
pub fn write_text_parts(path: &Path, parts: &[&str], inputs: &[&Path]) -> anyhow::Result<()> {
    formats::write_atomic_guarded(path, inputs, |w: &mut (dyn Write + Send)| {
        parts
            .iter()
            .try_for_each(|p| w.write_all(p.as_bytes()))
            .map_err(|e| formats::FormatError::Invalid {
                file: path.display().to_string(),
                message: format!("cannot write: {e}"),
            })
    })
    .map_err(flat)
}

/// Writes the joint-loads table of `d` (layout of `truth_loads.csv`, [`invdyn::loads_header`];
/// a frame not solved as empty fields) without building its rows first.
pub fn write_loads_csv(
    path: &Path,
    model: &Model,
    time: &[f64],
    d: &TrialDynamics,
    inputs: &[&Path],
) -> anyhow::Result<()> {
    let header = invdyn::loads_header(model);
    let width = header.len() - 1;
    let rows = time.len().min(d.len());
    write_csv_rows(path, &header, rows, inputs, |k, row| {
        row.push(time[k]);
        match d.frame(k) {
            Some(fd) if fd.status == invdyn::DynStatus::Solved => {
                invdyn::for_each_load(model, fd, |v| row.push(v));
            }
            _ => (0..width).for_each(|_| row.push(f64::NAN)),
        }
    })
}

/// Reads a kinematics table in the layout of `truth_natural.csv`: time and frames × n
/// coordinates, velocities and accelerations. Fails naming the file and missing columns.
pub fn read_kinematics(path: &Path, model: &Model) -> anyhow::Result<(Vec<f64>, Kinematics)> {
    let table = formats::csv::read(path)
        .map_err(flat)
        .context("reading the kinematics")?;
    let header = natcoord::natural_csv_header(model);
    let missing: Vec<&str> = header
        .iter()
        .filter(|h| table.column(h).is_none())
        .map(|h| h.as_str())
        .collect();
    if !missing.is_empty() {
        let shown: Vec<&str> = missing.iter().take(12).copied().collect();
        bail!(
            "{}: {} column(s) of the layout of truth_natural.csv are missing: {}{}",
            path.display(),
            missing.len(),
            shown.join(", "),
            if missing.len() > shown.len() {
                ", ..."
            } else {
                ""
            }
        );
    }
    let time = table.column("time").map(|c| c.to_vec()).unwrap_or_default();
    let frames = time.len();
    let n = model.n_coords();
    let mut kin = Kinematics {
        q: vec![0.0; frames * n],
        qd: vec![0.0; frames * n],
        qdd: vec![0.0; frames * n],
    };
    for b in 0..model.bodies.len() {
        for (s, arr) in [(0, &mut kin.q), (1, &mut kin.qd), (2, &mut kin.qdd)] {
            for c in 0..natcoord::NB {
                let name = &header[1 + 3 * natcoord::NB * b + natcoord::NB * s + c];
                let col = table.column(name).unwrap_or_default();
                for k in 0..frames {
                    arr[k * n + natcoord::NB * b + c] = col[k];
                }
            }
        }
    }
    Ok((time, kin))
}

/// Marker positions of a kinematics (frames × n) through the model's marker map, in the
/// given units, as a TRC trial with the given rate (Hz) and first frame number (frames with
/// non-finite coordinates are gaps). The positions are written into the memory of `spare`
/// (its content dropped), so that an array no longer needed serves again.
pub fn markers_of(
    model: &Model,
    q: &[f64],
    (rate_hz, first_frame, units): (f64, usize, formats::Units),
    spare: Vec<[f64; 3]>,
) -> formats::MarkerTrial {
    let n = model.n_coords();
    let nm = model.markers.len();
    let frames = q.len() / n.max(1);
    let scale = 1.0 / units.to_metres();
    let mut positions = spare;
    positions.clear();
    positions.resize(frames * nm, [f64::NAN; 3]);
    let mut buf = vec![[0.0; 3]; nm];
    for k in 0..frames {
        let qk = &q[k * n..(k + 1) * n];
        if !qk.iter().all(|x| x.is_finite()) {
            continue;
        }
        model.marker_positions(qk, &mut buf);
        for (m, p) in buf.iter().enumerate() {
            positions[k * nm + m] = [p[0] * scale, p[1] * scale, p[2] * scale];
        }
    }
    formats::MarkerTrial {
        rate_hz,
        units,
        labels: model.markers.iter().map(|m| m.name.clone()).collect(),
        first_frame,
        n_frames: frames,
        positions,
    }
}

/// Force platforms assigned automatically: every loaded sample of platform `fp<k>` goes to
/// the candidate body whose markers' mean is nearest (horizontally, in the plane normal to
/// gravity) to the centre of pressure in the marker frame nearest in time. One series per
/// (platform, body) that ever receives load, named `fp<k>:<body>`, zero force elsewhere.
/// `candidates` empty = every body. `markers` is frames × model markers (m, NaN = missing).
pub fn assign_platforms_nearest(
    model: &Model,
    table: &formats::Table,
    markers: &[[f64; 3]],
    marker_time: &[f64],
    candidates: &[usize],
    source: &str,
) -> anyhow::Result<Vec<ExternalForceSeries>> {
    let time = table
        .time()
        .with_context(|| format!("{source}: no `time` column"))?
        .to_vec();
    let nm = model.markers.len();
    let bodies: Vec<usize> = if candidates.is_empty() {
        (0..model.bodies.len()).collect()
    } else {
        candidates.to_vec()
    };
    let g = model.gravity;
    let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt().max(1e-12);
    let up = [-g[0] / gn, -g[1] / gn, -g[2] / gn];
    let horizontal = |a: [f64; 3], b: [f64; 3]| {
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let v = d[0] * up[0] + d[1] * up[1] + d[2] * up[2];
        let h = [d[0] - v * up[0], d[1] - v * up[1], d[2] - v * up[2]];
        (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt()
    };
    // the markers of each candidate body, once
    let body_markers: Vec<Vec<usize>> = bodies
        .iter()
        .map(|&b| {
            model
                .markers
                .iter()
                .enumerate()
                .filter(|(_, m)| m.attachments.iter().any(|(mb, _)| *mb == b))
                .map(|(i, _)| i)
                .collect()
        })
        .collect();
    let mut out = Vec::new();
    for k in 1.. {
        let name = format!("fp{k}");
        let Some(vx) = table.column(&format!("{name}_vx")) else {
            break;
        };
        let col = |s: &str| {
            table
                .column(&format!("{name}_{s}"))
                .map(|c| c.to_vec())
                .with_context(|| format!("{source}: no column {name}_{s}"))
        };
        let (vy, vz) = (col("vy")?, col("vz")?);
        let (px, py, pz) = (col("px")?, col("py")?, col("pz")?);
        let tq = ["torque_x", "torque_y", "torque_z"].map(|s| table.column(&format!("{name}_{s}")));
        let mut per_body: Vec<Option<ExternalForceSeries>> = vec![None; model.bodies.len()];
        for s in 0..time.len() {
            let f = [vx[s], vy[s], vz[s]];
            let p = [px[s], py[s], pz[s]];
            let loaded = f.iter().any(|x| *x != 0.0) && p.iter().all(|x| x.is_finite());
            if !loaded || marker_time.is_empty() {
                continue;
            }
            let fr = marker_time
                .partition_point(|&t| t < time[s])
                .min(marker_time.len() - 1);
            let row = &markers[fr * nm..(fr + 1) * nm];
            let mut best: Option<(usize, f64)> = None;
            for (&b, idx) in bodies.iter().zip(&body_markers) {
                let pts: Vec<[f64; 3]> = idx
                    .iter()
                    .map(|&i| row[i])
                    .filter(|x| x.iter().all(|v| v.is_finite()))
                    .collect();
                if pts.is_empty() {
                    continue;
                }
                let c = pts
                    .iter()
                    .fold([0.0; 3], |a, x| [a[0] + x[0], a[1] + x[1], a[2] + x[2]]);
                let k = pts.len() as f64;
                let d = horizontal([c[0] / k, c[1] / k, c[2] / k], p);
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((b, d));
                }
            }
            let Some((b, _)) = best else { continue };
            let ser = per_body[b].get_or_insert_with(|| ExternalForceSeries {
                name: format!("{name}:{}", model.bodies[b].name),
                body: b,
                time: time.clone(),
                force: vec![[0.0; 3]; time.len()],
                point: (0..time.len()).map(|i| [px[i], py[i], pz[i]]).collect(),
                torque: if tq.iter().all(|c| c.is_some()) {
                    vec![[0.0; 3]; time.len()]
                } else {
                    Vec::new()
                },
            });
            ser.force[s] = f;
            if let (Some(x), Some(y), Some(z)) = (tq[0], tq[1], tq[2]) {
                ser.torque[s] = [x[s], y[s], z[s]];
            }
        }
        out.extend(per_body.into_iter().flatten());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The four-DOF model of `examples/four_dof/model.json`.
    fn tests_model() -> Model {
        Model::from_json_str(
            include_str!("../../../examples/four_dof/model.json"),
            "four_dof",
        )
        .expect("model")
    }

    #[test]
    fn platform_loads_go_to_the_body_nearest_the_centre_of_pressure() {
        let model = tests_model();
        // two frames; B1's markers near x = 0.2, B4's near x = 0.4 (reference layout)
        let q = model.reference_q();
        let mut pos = vec![[0.0; 3]; model.markers.len()];
        model.marker_positions(&q, &mut pos);
        let markers: Vec<[f64; 3]> = pos.iter().chain(pos.iter()).copied().collect();
        let t = vec![0.0, 0.01];
        // COP under B1's markers (x ≈ 0.2) in sample 0, far under B4's (x ≈ 0.4, y ≈ 0) in 1
        let cols = vec![
            t.clone(),
            vec![0.0, 1.0],
            vec![0.0, 0.0],
            vec![10.0, 20.0],
            vec![0.19, 0.4],
            vec![0.0, 0.0],
            vec![-2.0, -2.0],
        ];
        let labels = [
            "time", "fp1_vx", "fp1_vy", "fp1_vz", "fp1_px", "fp1_py", "fp1_pz",
        ]
        .map(String::from)
        .to_vec();
        let table = formats::Table::new(labels, cols).expect("table");
        let b1 = model.body_index("B1").expect("B1");
        let b4 = model.body_index("B4").expect("B4");
        let s = assign_platforms_nearest(&model, &table, &markers, &t, &[b1, b4], "test")
            .expect("assign");
        assert_eq!(s.len(), 2);
        let to_b1 = s.iter().find(|x| x.body == b1).expect("B1 series");
        let to_b4 = s.iter().find(|x| x.body == b4).expect("B4 series");
        assert_eq!(to_b1.force, vec![[0.0, 0.0, 10.0], [0.0, 0.0, 0.0]]);
        assert_eq!(to_b4.force, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 20.0]]);
        assert_eq!(to_b1.name, "fp1:B1");
    }

    #[test]
    fn corrected_markers_do_not_depend_on_the_spare_array_they_are_written_into() {
        // three frames: the reference pose (markers in mm from the model's positions in m),
        // a frame with a NaN coordinate (a gap) and the pose again
        let model = tests_model();
        let q0 = model.reference_q();
        let n = q0.len();
        let mut q: Vec<f64> = q0.iter().chain(&q0).chain(&q0).copied().collect();
        q[n + 3] = f64::NAN;
        let mut want = vec![[0.0; 3]; model.markers.len()];
        model.marker_positions(&q0, &mut want);
        let meta = (100.0, 7, formats::Units::Mm);
        let nm = model.markers.len();
        for spare in [Vec::new(), vec![[5.0; 3]; 2], vec![[-1.0; 3]; 10 * nm]] {
            let t = markers_of(&model, &q, meta, spare);
            assert_eq!((t.n_frames, t.first_frame, t.rate_hz), (3, 7, 100.0));
            assert_eq!(t.positions.len(), 3 * nm);
            for m in 0..nm {
                let mm = want[m].map(|v| v * (1.0 / formats::Units::Mm.to_metres()));
                assert_eq!(t.positions[m], mm, "frame 0, marker {m}");
                assert!(t.positions[nm + m].iter().all(|v| v.is_nan()), "the gap");
                assert_eq!(t.positions[2 * nm + m], mm, "frame 2, marker {m}");
            }
        }
    }
}
