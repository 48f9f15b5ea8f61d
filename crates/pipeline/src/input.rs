//! A trial mapped onto a model: markers and external forces from files or tables, in the
//! model's order and units.
//!
//! * Markers: TRC or C3D ([`read_markers`]); units from the file, converted to metres; time
//!   rebuilt from the frame number and the rate; the model's markers picked by name
//!   ([`MarkerTrialExt::to_model_order`], an error lists every marker the model needs and the
//!   file lacks; [`TrialInput::from_markers`] builds the pipeline's input from them).
//! * External forces: OpenSim external-loads column groups `<name>_vx _vy _vz`,
//!   `<name>_px _py _pz`, optional `<name>_torque_x _y _z` (or OpenSim's `ground_torque_*`
//!   for `ground_force`), from a MOT/STO file ([`read_forces`]) or the force platforms of a
//!   C3D (`fp<k>`, offsets removed: [`LoadOptions::baseline`]), onto bodies by the model
//!   file's `forces[]` ([`ExternalForcesExt::from_table`]), an OpenSim ExternalLoads file,
//!   or per contact to the nearest segment ([`ExternalForcesExt::from_platforms_nearest`];
//!   `crate::loads`), each mapping recorded ([`ForceRecord`]) and every input without
//!   effect an error or a warning ([`LoadedTrial::warnings`]).
//! * Both at once: [`load_trial`], [`load_trial_with`]. The way back: [`markers_of`] (the model's markers of a
//!   kinematics, as a TRC trial).

use crate::loads::{self, ForceRecord, LoadOptions};
use crate::{InputError, TrialInput};
use invdyn::ExternalForceSeries;
use natcoord::Model;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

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
    /// The offset of each platform, where it was measured and whether it was removed.
    pub offsets: Vec<formats::c3d::PlateOffset>,
}

/// The lower-case extension of `path` (empty without one).
fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Reads a TRC or C3D marker file (by extension), a C3D's platforms with the default
/// options of [`LoadOptions`] (each plate's offset found and removed).
pub fn read_markers(path: &Path) -> Result<MarkerFile, InputError> {
    read_markers_with(path, &LoadOptions::default().platform_options())
}

/// Reads a TRC or C3D marker file (by extension), a C3D's platforms with `opts` (a baseline
/// window outside the trial is an error).
pub fn read_markers_with(
    path: &Path,
    opts: &formats::PlatformOptions,
) -> Result<MarkerFile, InputError> {
    match extension(path).as_str() {
        "trc" => {
            let trial = formats::trc::read(path).map_err(InputError::Markers)?;
            Ok(MarkerFile {
                path: path.to_path_buf(),
                format: MarkerFormat::Trc,
                trial,
                platforms: None,
                offsets: Vec::new(),
            })
        }
        "c3d" => {
            let c3d = formats::c3d::read(path).map_err(InputError::Markers)?;
            let (platforms, offsets) = if c3d.platforms.is_empty() {
                (None, Vec::new())
            } else {
                let file = path.display().to_string();
                let (t, o) =
                    formats::c3d::forces_table(&c3d, opts, &file).map_err(InputError::Markers)?;
                (Some(t), o)
            };
            Ok(MarkerFile {
                path: path.to_path_buf(),
                format: MarkerFormat::C3d,
                trial: c3d.markers,
                platforms,
                offsets,
            })
        }
        _ => Err(InputError::UnsupportedMarkerFile {
            file: path.display().to_string(),
        }),
    }
}

/// A marker trial onto a model's markers.
pub trait MarkerTrialExt {
    /// The model's markers, frame-major in model order, in metres (NaN = gap). Fails with
    /// the list of the markers the model needs and the trial lacks; `file` names the trial
    /// in errors.
    fn to_model_order(&self, model: &Model, file: &str) -> Result<Vec<[f64; 3]>, InputError>;

    /// Markers of the trial that the model does not use.
    fn unused_markers(&self, model: &Model) -> Vec<String>;
}

impl MarkerTrialExt for formats::MarkerTrial {
    fn to_model_order(&self, model: &Model, file: &str) -> Result<Vec<[f64; 3]>, InputError> {
        let trial = self;
        trial.check(file).map_err(InputError::Markers)?;
        ambiguous_markers(trial, model, file)?;
        let mut idx = Vec::with_capacity(model.markers().len());
        let mut missing = Vec::new();
        for m in model.markers() {
            match trial.marker_index(&m.name) {
                Some(i) => idx.push(i),
                None => missing.push(m.name.clone()),
            }
        }
        if !missing.is_empty() {
            return Err(InputError::MissingMarkers {
                file: file.to_string(),
                missing,
                available: trial.labels.clone(),
            });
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

    fn unused_markers(&self, model: &Model) -> Vec<String> {
        self.labels
            .iter()
            .filter(|l| {
                !model
                    .markers()
                    .iter()
                    .any(|m| m.name == **l || m.name.eq_ignore_ascii_case(l))
            })
            .cloned()
            .collect()
    }
}

/// Refuses a model marker that names two or more of the trial's markers (one label twice in
/// the file, exactly or up to case) when the model does not tell them apart with `LABEL#k`
/// (then the plain label is the first, on purpose).
fn ambiguous_markers(
    trial: &formats::MarkerTrial,
    model: &Model,
    file: &str,
) -> Result<(), InputError> {
    for m in model.markers() {
        let exact: Vec<usize> = (0..trial.labels.len())
            .filter(|&i| trial.labels[i] == m.name)
            .collect();
        let same = if exact.is_empty() {
            (0..trial.labels.len())
                .filter(|&i| trial.labels[i].eq_ignore_ascii_case(&m.name))
                .collect()
        } else {
            exact
        };
        if same.len() < 2 {
            continue;
        }
        let told_apart = model.markers().iter().any(|o| {
            o.name.rsplit_once('#').is_some_and(|(l, k)| {
                l.eq_ignore_ascii_case(&m.name) && k.parse::<usize>().is_ok_and(|k| k >= 2)
            })
        });
        if !told_apart {
            return Err(InputError::AmbiguousMarker {
                file: file.to_string(),
                marker: m.name.clone(),
                columns: same
                    .iter()
                    .map(|&i| format!("#{} `{}`", i + 1, trial.labels[i]))
                    .collect(),
            });
        }
    }
    Ok(())
}

impl TrialInput {
    /// The pipeline's input from a marker trial: the model's markers in model order and in
    /// metres ([`MarkerTrialExt::to_model_order`]), time rebuilt from the frame number and the
    /// rate, no external forces (add them with [`TrialInput::with_forces`]). `file` names the
    /// trial in errors.
    pub fn from_markers(
        model: &Model,
        trial: &formats::MarkerTrial,
        file: &str,
    ) -> Result<TrialInput, InputError> {
        Ok(TrialInput {
            rate_hz: trial.rate_hz,
            time: (0..trial.n_frames).map(|k| trial.time(k)).collect(),
            markers: trial.to_model_order(model, file)?,
            forces: Vec::new(),
        })
    }

    /// The same input with these external forces.
    pub fn with_forces(self, forces: Vec<ExternalForceSeries>) -> TrialInput {
        TrialInput { forces, ..self }
    }
}

/// An external-loads table onto a model's forces.
pub trait ExternalForcesExt: Sized {
    /// The model's external forces from an external-loads table: for each name of the model
    /// file's `forces[]`, the columns `<name>_vx _vy _vz` and `<name>_px _py _pz` (required)
    /// and the free moment (optional: `<name>_torque_x _y _z`, or OpenSim's `ground_torque_*`
    /// for `ground_force`), time from the `time` column. Fails naming
    /// `file` and every missing column.
    fn from_table(
        model: &Model,
        table: &formats::Table,
        file: &str,
    ) -> Result<Vec<Self>, InputError>;

    /// Force groups assigned automatically (a C3D's platforms `fp<k>`, or any table's
    /// groups): each contact (loaded interval, vertical force ≥ 20 N) goes whole to the
    /// candidate body whose segment is nearest (horizontally, in the plane normal to
    /// gravity) to the centre of pressure for most of its samples, in the marker frames
    /// nearest in time. One series per (group, body) that receives a contact, named
    /// `<group>:<body>`, zero force elsewhere. `candidates` empty = the default candidates
    /// ([`crate::default_candidates`]). `markers` is frames × model markers (m, NaN =
    /// missing) at the times `marker_time`. [`load_trial_with`] also records the contacts.
    fn from_platforms_nearest(
        model: &Model,
        table: &formats::Table,
        markers: &[[f64; 3]],
        marker_time: &[f64],
        candidates: &[usize],
        file: &str,
    ) -> Result<Vec<Self>, InputError>;
}

/// The `time` column of an external-loads table.
fn table_time(table: &formats::Table, file: &str) -> Result<Vec<f64>, InputError> {
    table
        .time()
        .map(|t| t.to_vec())
        .ok_or_else(|| InputError::NoTime {
            file: file.to_string(),
        })
}

/// The `time` column of a force table, finite and strictly increasing.
fn checked_time(table: &formats::Table, file: &str) -> Result<Vec<f64>, InputError> {
    let time = table_time(table, file)?;
    for (i, w) in time.windows(2).enumerate() {
        if !(w[0].is_finite() && w[1].is_finite() && w[1] > w[0]) {
            return Err(InputError::TimeNotIncreasing {
                file: file.to_string(),
                row: i + 1,
                before: w[0],
                after: w[1],
            });
        }
    }
    Ok(time)
}

impl ExternalForcesExt for ExternalForceSeries {
    fn from_table(
        model: &Model,
        table: &formats::Table,
        file: &str,
    ) -> Result<Vec<Self>, InputError> {
        let time = checked_time(table, file)?;
        Ok(loads::by_model(model, table, &time, file)?.0)
    }

    fn from_platforms_nearest(
        model: &Model,
        table: &formats::Table,
        markers: &[[f64; 3]],
        marker_time: &[f64],
        candidates: &[usize],
        file: &str,
    ) -> Result<Vec<Self>, InputError> {
        let time = checked_time(table, file)?;
        let groups = named_groups(table, file)?;
        let candidates = if candidates.is_empty() {
            loads::default_candidates(model)
        } else {
            candidates.to_vec()
        };
        let mut segments = loads::Segments::new(model, markers, marker_time, candidates);
        let threshold = LoadOptions::default().threshold_n;
        Ok(loads::assign_contacts(model, &groups, &time, &mut segments, threshold, file).series)
    }
}

/// Every force group of a table ([`loads::table_groups`]) with its columns.
fn named_groups<'t>(
    table: &'t formats::Table,
    file: &str,
) -> Result<Vec<loads::Group<'t>>, InputError> {
    let mut out = Vec::new();
    for name in loads::table_groups(table) {
        if let Ok(g) = loads::Group::named(table, &name, file)? {
            out.push(g);
        }
    }
    Ok(out)
}

/// Reads a MOT/STO (or CSV, by extension) force table.
fn read_table(path: &Path) -> Result<formats::Table, InputError> {
    match extension(path).as_str() {
        "csv" => formats::csv::read(path),
        _ => formats::mot::read(path),
    }
    .map_err(InputError::Forces)
}

/// The warning for a force file that does not cover the trial: the frames of `trial_time`
/// outside the span of the `forces` read from `file` get no external force (as
/// [`load_trial_with`] warns for `kinecon process`). None when they all are covered, or
/// when there are no forces.
pub fn forces_coverage_warning(
    forces: &[ExternalForceSeries],
    trial_time: &[f64],
    file: &str,
) -> Option<String> {
    crate::loads::uncovered_frames_warning(&forces.first()?.time, trial_time, file)
}

/// Reads a MOT/STO (or CSV) external-loads file and maps it to the model's forces.
pub fn read_forces(model: &Model, path: &Path) -> Result<Vec<ExternalForceSeries>, InputError> {
    ExternalForceSeries::from_table(model, &read_table(path)?, &path.display().to_string())
}

/// A trial read from files, ready for [`crate::process`].
#[derive(Debug)]
pub struct LoadedTrial {
    /// The pipeline input.
    pub input: TrialInput,
    /// The marker file as read.
    pub markers: MarkerFile,
    /// Where the external forces come from (`none`, the MOT path, or `c3d force platforms`).
    pub forces_source: String,
    /// Which columns went to which body, and why (model file, ExternalLoads, automatic).
    pub forces: Vec<ForceRecord>,
    /// Notes for the user (unused markers, forces taken as zero, offsets removed, ...).
    pub notes: Vec<String>,
    /// Inputs or options that have no effect, or only part of theirs (force groups matching
    /// no force, a force file shorter than the trial, a contact on two feet, ...).
    pub warnings: Vec<String>,
}

/// Reads markers (TRC/C3D) and, if given, the external forces (MOT; else a C3D's
/// platforms: by the model's `fp<k>` force names, or with `assign_nearest` given, each
/// contact to the nearest of those bodies, the default candidates when empty), and builds
/// the pipeline input: [`load_trial_with`] with these options and the defaults otherwise.
pub fn load_trial(
    model: &Model,
    markers: &Path,
    forces: Option<&Path>,
    assign_nearest: Option<&[usize]>,
) -> Result<LoadedTrial, InputError> {
    let opts = LoadOptions {
        forces: forces.map(Path::to_path_buf),
        assign: assign_nearest.map(<[usize]>::to_vec),
        ..LoadOptions::default()
    };
    load_trial_with(model, markers, &opts)
}

/// Reads markers (TRC/C3D) and the external forces as `opts` says, and builds the pipeline
/// input. The force table is the force file (`opts.forces`, or the `<datafile>` of
/// `opts.external_loads` beside it), else a C3D's platforms (offsets removed per
/// `opts.baseline`). Its column groups go to bodies by the ExternalLoads file, by automatic
/// assignment (`opts.assign`), or by the model file's `forces[]`; every input without effect
/// is an error or a warning ([`LoadedTrial::warnings`]): automatic assignment or a baseline
/// with nothing to apply it to is an error; groups matching no force, a force file shorter
/// than the trial, the model's `forces[]` overridden, unused platforms are warnings.
pub fn load_trial_with(
    model: &Model,
    markers: &Path,
    opts: &LoadOptions,
) -> Result<LoadedTrial, InputError> {
    opts.validate()?;
    let xml = match &opts.external_loads {
        Some(p) => Some((
            formats::external_loads::read(p).map_err(InputError::ExternalLoads)?,
            p.display().to_string(),
        )),
        None => None,
    };
    let mut warnings = Vec::new();
    let force_file = force_file(opts, xml.as_ref().map(|x| &x.0), &mut warnings)?;
    // the marker and the force files read side by side (a marker error is reported first)
    let platform_opts = opts.platform_options();
    let (mf, table) = rayon::join(
        || read_markers_with(markers, &platform_opts),
        || force_file.as_deref().map(read_table),
    );
    let mf = mf?;
    let trial = &mf.trial;
    let input = TrialInput::from_markers(model, trial, &markers.display().to_string())?;
    let mut notes = Vec::new();
    let unused = trial.unused_markers(model);
    if !unused.is_empty() {
        notes.push(format!(
            "{} marker(s) of {} not in the model, ignored: {}",
            unused.len(),
            markers.display(),
            unused.join(", ")
        ));
    }
    check_options(opts, markers, force_file.as_deref(), &mf)?;
    let (table, file) = match (table, &mf.platforms, &force_file) {
        (Some(t), platforms, Some(p)) => {
            if platforms.is_some() {
                warnings.push(format!(
                    "{}: the C3D's force platforms are not used: the forces come from {}",
                    markers.display(),
                    p.display()
                ));
            }
            (t?, p.display().to_string())
        }
        (None, Some(t), _) => {
            platform_notes(&mf.offsets, &mut notes, &mut warnings);
            (
                t.clone(),
                format!("{} (force platforms)", markers.display()),
            )
        }
        _ => {
            let series = no_forces(model, &mut notes);
            return Ok(LoadedTrial {
                input: input.with_forces(series),
                markers: mf,
                forces_source: "none".to_string(),
                forces: Vec::new(),
                notes,
                warnings,
            });
        }
    };
    let time = checked_time(&table, &file)?;
    let (series, records, by) = map_groups(
        model,
        &table,
        &time,
        &input,
        opts,
        (xml.as_ref(), &file),
        &mut warnings,
    )?;
    loads::coverage_warnings(
        &table,
        &records,
        (&time, &input.time),
        (&file, &by),
        &mut warnings,
    );
    Ok(LoadedTrial {
        input: input.with_forces(series),
        markers: mf,
        forces_source: file,
        forces: records,
        notes,
        warnings,
    })
}

/// The force file: `opts.forces`, else the ExternalLoads' `<datafile>` (relative to the
/// XML's folder); a `<datafile>` other than the force file given is a warning.
fn force_file(
    opts: &LoadOptions,
    xml: Option<&formats::external_loads::ExternalLoads>,
    warnings: &mut Vec<String>,
) -> Result<Option<PathBuf>, InputError> {
    let (Some(x), Some(xp)) = (xml, &opts.external_loads) else {
        return Ok(opts.forces.clone());
    };
    match (&opts.forces, &x.datafile) {
        (Some(f), Some(d)) => {
            if f.file_name() != Path::new(d).file_name() {
                warnings.push(format!(
                    "{}: its <datafile> {d} is not used: the forces come from {}",
                    xp.display(),
                    f.display()
                ));
            }
            Ok(Some(f.clone()))
        }
        (Some(f), None) => Ok(Some(f.clone())),
        (None, Some(d)) => Ok(Some(xp.parent().unwrap_or(Path::new("")).join(d))),
        (None, None) => Err(InputError::NoForceFile {
            file: xp.display().to_string(),
        }),
    }
}

/// Automatic assignment and a baseline need something to act on.
fn check_options(
    opts: &LoadOptions,
    markers: &Path,
    force_file: Option<&Path>,
    mf: &MarkerFile,
) -> Result<(), InputError> {
    if opts.assign.is_some() && force_file.is_none() && mf.platforms.is_none() {
        return Err(InputError::AssignWithoutPlatforms {
            markers: markers.display().to_string(),
            why: "the marker file has no force platforms and no force file is given".into(),
        });
    }
    if opts.baseline.is_some() && (force_file.is_some() || mf.platforms.is_none()) {
        return Err(InputError::BaselineWithoutPlatforms {
            markers: markers.display().to_string(),
            why: match force_file {
                Some(p) => format!("the forces come from {}", p.display()),
                None => "the marker file has no force platforms".to_string(),
            },
        });
    }
    Ok(())
}

/// The notes and warnings on the platforms' offsets.
fn platform_notes(
    offsets: &[formats::c3d::PlateOffset],
    notes: &mut Vec<String>,
    warnings: &mut Vec<String>,
) {
    for o in offsets {
        match (o.how, o.window_s) {
            ("none", _) => {}
            (how, None) => warnings.push(format!(
                "force platform fp{}: no unloaded stretch found ({how}: every window reads \
                 {} N or more): its offset is not removed",
                o.platform,
                formats::c3d::UNLOADED_MAX_N
            )),
            (how, Some((a, b))) => notes.push(format!(
                "force platform fp{}: unloaded reading {:.2} ± {:.2} N (plate Fz, {how} \
                 window {a:.3}–{b:.3} s){}",
                o.platform,
                o.fz_mean,
                o.fz_sd,
                if o.removed {
                    ": offset removed"
                } else {
                    ": on zero, nothing removed"
                }
            )),
        }
    }
}

/// The series and records of the table's groups (by the ExternalLoads file, automatically,
/// or by the model file) and what mapped them (for the warnings).
fn map_groups(
    model: &Model,
    table: &formats::Table,
    time: &[f64],
    input: &TrialInput,
    opts: &LoadOptions,
    (xml, file): (
        Option<&(formats::external_loads::ExternalLoads, String)>,
        &str,
    ),
    warnings: &mut Vec<String>,
) -> Result<(Vec<ExternalForceSeries>, Vec<ForceRecord>, String), InputError> {
    let model_forces: Vec<&str> = model.forces().iter().map(|f| f.name.as_str()).collect();
    let overridden = |how: &str| {
        format!(
            "the model's forces[] ({}) are not used: {how} decides which body each force acts on",
            model_forces.join(", ")
        )
    };
    if let Some((x, xf)) = xml {
        if !model_forces.is_empty() {
            warnings.push(overridden(&format!("the external loads {xf}")));
        }
        let (s, r) = loads::by_external_loads(model, table, time, (x, xf), file, warnings)?;
        return Ok((s, r, format!("the external loads {xf}")));
    }
    if let Some(c) = &opts.assign {
        if !model_forces.is_empty() {
            warnings.push(overridden("automatic assignment (--assign-platforms)"));
        }
        let candidates = if c.is_empty() {
            loads::default_candidates(model)
        } else {
            c.clone()
        };
        let groups = named_groups(table, file)?;
        let mut segments = loads::Segments::new(model, &input.markers, &input.time, candidates);
        let a = loads::assign_contacts(model, &groups, time, &mut segments, opts.threshold_n, file);
        warnings.extend(a.warnings);
        return Ok((a.series, a.records, "the automatic assignment".into()));
    }
    let (s, r) = loads::by_model(model, table, time, file)?;
    Ok((
        s,
        r,
        format!("the model file (forces[]: {})", model_forces.join(", ")),
    ))
}

/// No external forces; a note when the model names some (they are taken as zero).
fn no_forces(model: &Model, notes: &mut Vec<String>) -> Vec<ExternalForceSeries> {
    if !model.forces().is_empty() {
        let names: Vec<&str> = model.forces().iter().map(|f| f.name.as_str()).collect();
        notes.push(format!(
            "no external forces given: the model's force(s) {} are taken as zero",
            names.join(", ")
        ));
    }
    Vec::new()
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
    let nm = model.markers().len();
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
        labels: model.markers().iter().map(|m| m.name.clone()).collect(),
        first_frame,
        n_frames: frames,
        positions,
    }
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
    fn platform_contacts_go_to_the_body_nearest_the_centre_of_pressure() {
        let model = tests_model();
        // three frames of the reference pose; B1's segment near x = 0.2, B4's near x = 0.4
        let q = model.reference_q();
        let mut pos = vec![[0.0; 3]; model.markers().len()];
        model.marker_positions(&q, &mut pos);
        // B4 (vertical under x = 0.4) moved 0.5 m along y, so that its segment is apart
        let b4 = model.body_index("B4").expect("B4");
        for (p, m) in pos.iter_mut().zip(model.markers()) {
            if m.attachments.iter().all(|(b, _)| *b == b4) {
                p[1] += 0.5;
            }
        }
        let markers: Vec<[f64; 3]> = pos.iter().chain(&pos).chain(&pos).copied().collect();
        let t = vec![0.0, 0.01, 0.02];
        // two contacts, an unloaded sample between: the COP under B1 (x ≈ 0.2, y = 0), then
        // under B4 (x = 0.4, y = 0.5), far below
        let cols = vec![
            t.clone(),
            vec![0.0, 0.0, 1.0],
            vec![0.0, 0.0, 0.0],
            vec![30.0, 0.0, 40.0],
            vec![0.19, 0.0, 0.4],
            vec![0.0, 0.0, 0.5],
            vec![-2.0, 0.0, -2.0],
        ];
        let labels = [
            "time", "fp1_vx", "fp1_vy", "fp1_vz", "fp1_px", "fp1_py", "fp1_pz",
        ]
        .map(String::from)
        .to_vec();
        let table = formats::Table::new(labels, cols).expect("table");
        let b1 = model.body_index("B1").expect("B1");
        let s = ExternalForceSeries::from_platforms_nearest(
            &model,
            &table,
            &markers,
            &t,
            &[b1, b4],
            "test",
        )
        .expect("assign");
        assert_eq!(s.len(), 2);
        let to_b1 = s.iter().find(|x| x.body == b1).expect("B1 series");
        let to_b4 = s.iter().find(|x| x.body == b4).expect("B4 series");
        assert_eq!(to_b1.force, vec![[0.0, 0.0, 30.0], [0.0; 3], [0.0; 3]]);
        assert_eq!(to_b4.force, vec![[0.0; 3], [0.0; 3], [1.0, 0.0, 40.0]]);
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
        let mut want = vec![[0.0; 3]; model.markers().len()];
        model.marker_positions(&q0, &mut want);
        let meta = (100.0, 7, formats::Units::Mm);
        let nm = model.markers().len();
        for spare in [Vec::new(), vec![[5.0; 3]; 2], vec![[-1.0; 3]; 10 * nm]] {
            let t = markers_of(&model, &q, meta, spare);
            assert_eq!((t.n_frames, t.first_frame, t.rate_hz), (3, 7, 100.0));
            assert_eq!(t.positions.len(), 3 * nm);
            for (m, w) in want.iter().enumerate() {
                let mm = w.map(|v| v * (1.0 / formats::Units::Mm.to_metres()));
                assert_eq!(t.positions[m], mm, "frame 0, marker {m}");
                assert!(t.positions[nm + m].iter().all(|v| v.is_nan()), "the gap");
                assert_eq!(t.positions[2 * nm + m], mm, "frame 2, marker {m}");
            }
        }
    }
}
