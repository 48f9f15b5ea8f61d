//! `process(model, markers, forces=None, **settings)`: one trial through the method, as
//! `kinecon process` runs it (`cli::options` maps the keywords, which are the command's
//! option names, onto the settings and the load options for both), the tables in the
//! layouts of the command's CSV files.

use crate::kinecon_error;
use crate::markers::Markers;
use crate::model::Model;
use anyhow::Context;
use cli::options::{LoadArgs, SettingsOptions};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::conversion::FromPyObjectOwned;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use std::path::PathBuf;

/// The keywords of `process`: the options of `kinecon process` that choose the settings, the
/// external loads and the anatomical outputs (the command's own file options — `--out`,
/// `--truth`, `--trim-s`, `--quiet`, `--no-plots` — have no counterpart).
pub const KEYWORDS: [&str; 17] = [
    "settings",
    "cutoff_hz",
    "order",
    "metric",
    "parameters",
    "sequence",
    "method",
    "max_gap_frames",
    "end_blend_s",
    "end_blend_weight",
    "external_loads",
    "assign_platforms",
    "platform_bodies",
    "baseline",
    "load_threshold",
    "moments_in",
    "mass",
];

/// The keywords, parsed: what `kinecon process` gets from its options.
#[derive(Default)]
struct Options {
    settings: SettingsOptions,
    loads: LoadArgs,
    moments_in: Option<gait::MomentFrame>,
    mass: Option<f64>,
}

/// `value` as `T`, a `TypeError` naming the keyword otherwise.
fn typed<'py, T: FromPyObjectOwned<'py>>(
    key: &str,
    value: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<T> {
    value.extract::<T>().map_err(|_| {
        PyTypeError::new_err(format!(
            "process(): {key} must be {what}, got {}",
            value
                .repr()
                .map_or_else(|_| "?".to_string(), |r| r.to_string())
        ))
    })
}

/// A text option parsed by the command's own parser; its message as a `KineconError`.
fn parsed<T>(
    key: &str,
    value: &Bound<'_, PyAny>,
    parse: fn(&str) -> Result<T, String>,
) -> PyResult<T> {
    // numbers (cutoff_hz=6.0) are given to the parser as the command line would
    let text = match value.cast::<PyString>() {
        Ok(s) => s.to_string(),
        Err(_) if value.extract::<f64>().is_ok() => value.str()?.to_string(),
        Err(_) => {
            return Err(PyTypeError::new_err(format!(
                "process(): {key} must be a str"
            )))
        }
    };
    parse(&text).map_err(|e| kinecon_error(anyhow::anyhow!("{key}={text:?}: {e}")))
}

/// `platform_bodies`: a list of body names or one comma-separated string.
fn body_names(value: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(s.to_string().split(',').map(str::to_string).collect());
    }
    typed(
        "platform_bodies",
        value,
        "a list of body names or a comma-separated str",
    )
}

/// Sets the option `key` from `value` (None: not given).
fn set_option(o: &mut Options, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
    use cli::options as p;
    let (s, l) = (&mut o.settings, &mut o.loads);
    match key {
        "settings" => s.settings = Some(typed(key, value, "a path")?),
        "cutoff_hz" => s.cutoff_hz = Some(parsed(key, value, p::parse_cutoff)?),
        "order" => s.order = Some(typed(key, value, "an int ≥ 0")?),
        "metric" => s.metric = Some(parsed(key, value, p::parse_metric)?),
        "parameters" => s.parameters = Some(parsed(key, value, p::parse_parameters)?),
        "sequence" => s.sequence = Some(parsed(key, value, p::parse_sequence)?),
        "method" => s.method = Some(parsed(key, value, p::parse_sequence)?),
        "max_gap_frames" => s.max_gap_frames = Some(typed(key, value, "an int ≥ 0")?),
        "end_blend_s" => s.end_blend_s = Some(typed(key, value, "a number of seconds")?),
        "end_blend_weight" => s.end_blend_weight = Some(typed(key, value, "a number")?),
        "external_loads" => l.external_loads = Some(typed(key, value, "a path")?),
        "assign_platforms" => {
            let how: String = typed(key, value, "the str \"nearest\"")?;
            if how != "nearest" {
                return Err(kinecon_error(anyhow::anyhow!(
                    "assign_platforms={how:?}: the only way is \"nearest\""
                )));
            }
            l.assign_nearest = true;
        }
        "platform_bodies" => l.platform_bodies = body_names(value)?,
        "baseline" => l.baseline = Some(typed(key, value, "a str")?),
        "load_threshold" => l.load_threshold = typed(key, value, "a number of newtons")?,
        "moments_in" => o.moments_in = Some(parsed(key, value, p::parse_moment_frame)?),
        "mass" => o.mass = Some(typed(key, value, "a number of kg")?),
        _ => {
            return Err(PyTypeError::new_err(format!(
            "process() got an unexpected keyword argument '{key}'; the settings keywords are: {}",
            KEYWORDS.join(", ")
        )))
        }
    }
    Ok(())
}

/// The keywords given (None values count as not given; an unknown one is a `TypeError`).
fn options(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Options> {
    let mut o = Options::default();
    for (k, v) in kwargs.into_iter().flat_map(|d| d.iter()) {
        let key: String = k.extract()?;
        // None is "not given", for a keyword that exists
        if !(v.is_none() && KEYWORDS.contains(&key.as_str())) {
            set_option(&mut o, &key, &v)?;
        }
    }
    Ok(o)
}

/// A table: column names and frames × columns values, row-major.
struct Table {
    columns: Vec<String>,
    values: Vec<f64>,
}

impl Table {
    /// `rows` rows of `columns`, row k from `fill(k, push)`.
    fn build(
        columns: Vec<String>,
        rows: usize,
        mut fill: impl FnMut(usize, &mut Vec<f64>),
    ) -> Table {
        let mut values = Vec::with_capacity(rows * columns.len());
        for k in 0..rows {
            fill(k, &mut values);
        }
        Table { columns, values }
    }

    /// The kinematics in the layout of `kinematics.csv` (`natcoord::natural_csv_header`:
    /// time, then per body its q, q̇ and q̈).
    fn kinematics(model: &natcoord::Model, time: &[f64], kin: &pipeline::Kinematics) -> Table {
        let n = model.n_coords();
        Table::build(natcoord::natural_csv_header(model), time.len(), |k, v| {
            v.push(time[k]);
            for b in 0..n / natcoord::NB {
                let r = k * n + natcoord::NB * b..k * n + natcoord::NB * (b + 1);
                v.extend(&kin.q[r.clone()]);
                v.extend(&kin.qd[r.clone()]);
                v.extend(&kin.qdd[r]);
            }
        })
    }

    /// The joint loads in the layout of `joint_loads.csv` (`invdyn::loads_header`; a frame
    /// not solved as NaN).
    fn loads(model: &natcoord::Model, time: &[f64], d: &invdyn::TrialDynamics) -> Table {
        let header = invdyn::loads_header(model);
        let width = header.len() - 1;
        Table::build(header, time.len().min(d.len()), |k, v| {
            v.push(time[k]);
            match d.frame(k) {
                Some(fd) if fd.status == invdyn::DynStatus::Solved => {
                    invdyn::for_each_load(model, fd, |x| v.push(x))
                }
                _ => v.extend(std::iter::repeat_n(f64::NAN, width)),
            }
        })
    }

    /// A gait table with `time` first (the layout of `joint_angles.csv` and the others);
    /// `extra` appended column-wise, its names with `suffix` (`joint_powers.csv`).
    fn gait(time: &[f64], t: &gait::Table, extra: Option<(&gait::Table, &str)>) -> Table {
        let mut columns = vec!["time".to_string()];
        columns.extend(t.columns.iter().cloned());
        if let Some((e, suffix)) = extra {
            columns.extend(e.columns.iter().map(|c| format!("{c}{suffix}")));
        }
        Table::build(columns, time.len(), |k, v| {
            v.push(time[k]);
            v.extend(t.row(k));
            if let Some((e, _)) = extra {
                v.extend(e.row(k));
            }
        })
    }

    /// The per-frame status in the layout of `frames.csv` (`cli::report::frames_row`).
    fn frames(o: &pipeline::Outcome) -> Table {
        Table::build(cli::report::frames_header(), o.time.len(), |k, v| {
            cli::report::frames_row(o, k, |x| v.push(x))
        })
    }

    /// `(columns, values)` for Python: a list of str and a frames × columns float64 array.
    fn into_py(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let rows = self
            .values
            .len()
            .checked_div(self.columns.len())
            .unwrap_or(0);
        let array = PyArray1::from_vec(py, self.values).reshape([rows, self.columns.len()])?;
        let columns = PyList::new(py, self.columns)?;
        Ok((columns, array).into_pyobject(py)?.into_any().unbind())
    }
}

/// What one call computed, before it becomes Python objects.
struct Computed {
    time: Vec<f64>,
    tables: Vec<(&'static str, Table)>,
    anatomical: Result<Vec<(&'static str, Table)>, String>,
    json: String,
}

/// Reads the trial, runs the method and the anatomical analysis, as `kinecon process`
/// does, and lays the results out as its files (the GIL is not held here).
fn compute(
    model: &natcoord::Model,
    markers: &std::path::Path,
    o: &Options,
) -> anyhow::Result<Computed> {
    let (settings, origin) = cli::options::resolve_settings(&o.settings)?;
    let opts = cli::options::load_options(&o.loads, model, markers)?;
    let loaded = pipeline::load_trial_with(model, markers, &opts).map_err(cli::io::flat)?;
    let outcome = pipeline::process(model, &loaded.input, &settings)
        .map_err(cli::io::flat)
        .with_context(|| format!("processing {}", markers.display()))?;
    let anatomical = cli::anatomical::tables(&outcome.model, &outcome, o.moments_in, o.mass)?;
    let t = &outcome.time;
    let tables = vec![
        (
            "kinematics",
            Table::kinematics(model, t, &outcome.corrected),
        ),
        (
            "joint_loads",
            Table::loads(&outcome.model, t, &outcome.loads),
        ),
        (
            "filtered_only_kinematics",
            Table::kinematics(model, t, &outcome.baseline),
        ),
        (
            "filtered_only_joint_loads",
            Table::loads(&outcome.model, t, &outcome.baseline_loads),
        ),
        ("status", Table::frames(&outcome)),
    ];
    let anatomical_json =
        cli::anatomical::report_json(&anatomical, o.moments_in.unwrap_or_default());
    let anatomical = anatomical.map(|g| {
        vec![
            ("joint_angles", Table::gait(t, &g.angles, None)),
            ("joint_moments", Table::gait(t, &g.moments_per_kg, None)),
            ("joint_moments_Nm", Table::gait(t, &g.moments_nm, None)),
            (
                "joint_powers",
                Table::gait(t, &g.powers_per_kg, Some((&g.powers_w, "_W"))),
            ),
        ]
    });
    let json = serde_json::json!({
        "summary": cli::report::summary_json(&outcome),
        "settings": outcome.settings,
        "settings_origin": origin,
        "gaps": outcome.gaps,
        "flagged_frames": outcome.flagged_frames,
        "outliers": outcome.outliers,
        "notes": loaded.notes,
        "warnings": loaded.warnings,
        "forces": loaded.forces,
        "forces_source": loaded.forces_source,
        "anatomical": anatomical_json,
    });
    Ok(Computed {
        time: outcome.time.clone(),
        tables,
        anatomical,
        json: serde_json::to_string(&json)?,
    })
}

/// Processes one trial: `markers` is a path (TRC or C3D) or a `Markers` read from one (the
/// file is read as `kinecon process --markers` reads it, so that the platform options
/// apply); `forces` a MOT/STO external-loads file (None: a C3D's platforms, or none).
/// Keywords: the settings of `kinecon process` by its option names (`KEYWORDS`). Returns a
/// dict of `(columns, values)` tables, `time`, and `json` (the report's summary, settings,
/// notes and warnings); the `kinecon` package wraps it as a `Result`.
#[pyfunction]
#[pyo3(signature = (model, markers, forces=None, **settings))]
pub fn process<'py>(
    py: Python<'py>,
    model: &Bound<'py, Model>,
    markers: &Bound<'py, PyAny>,
    forces: Option<PathBuf>,
    settings: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut o = options(settings)?;
    o.loads.forces = forces;
    let path: PathBuf = match markers.cast::<Markers>() {
        Ok(m) => m.get().path().to_path_buf(),
        Err(_) => typed("markers", markers, "a path or a kinecon.Markers")?,
    };
    let model = model.get().model.clone();
    let c = py
        .detach(|| compute(&model, &path, &o))
        .map_err(kinecon_error)?;
    let out = PyDict::new(py);
    out.set_item("time", PyArray1::from_vec(py, c.time))?;
    for (name, t) in c.tables {
        out.set_item(name, t.into_py(py)?)?;
    }
    match c.anatomical {
        Ok(tables) => {
            for (name, t) in tables {
                out.set_item(name, t.into_py(py)?)?;
            }
            out.set_item("anatomical_reason", py.None())?;
        }
        Err(why) => out.set_item("anatomical_reason", why)?,
    }
    out.set_item("json", c.json)?;
    Ok(out)
}
