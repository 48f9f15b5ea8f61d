//! Marker files: `read_trc`, `read_c3d`, `read_markers` → [`Markers`] (the file as
//! `pipeline::read_markers_with` reads it for `kinecon process`).

use crate::kinecon_error;
use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A marker trial as read from a TRC or C3D file: positions in metres (numpy), labels, rate
/// and, for a C3D, its force platforms (at the analog rate, offsets removed as asked).
#[pyclass(module = "kinecon", frozen)]
pub struct Markers {
    pub(crate) file: Arc<pipeline::MarkerFile>,
}

impl Markers {
    fn trial(&self) -> &formats::MarkerTrial {
        &self.file.trial
    }

    /// The file this trial was read from.
    pub(crate) fn path(&self) -> &Path {
        &self.file.path
    }
}

/// A column of a force table (empty when absent).
fn column<'a>(t: &'a formats::Table, name: &str) -> &'a [f64] {
    t.column(name).unwrap_or(&[])
}

/// Three columns `<g><a>x`, `y`, `z` as an n × 3 array, or None when one is absent.
fn xyz<'py>(
    py: Python<'py>,
    t: &formats::Table,
    prefix: &str,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    let cols: Vec<&[f64]> = ["x", "y", "z"]
        .iter()
        .map(|a| column(t, &format!("{prefix}{a}")))
        .collect();
    let n = t.n_rows();
    if cols.iter().any(|c| c.len() != n) {
        return Ok(None);
    }
    let flat: Vec<f64> = (0..n)
        .flat_map(|i| cols.iter().map(move |c| c[i]))
        .collect();
    Ok(Some(
        PyArray1::from_vec(py, flat).reshape([n, 3])?.into_any(),
    ))
}

#[pymethods]
impl Markers {
    /// Marker positions, frames × markers × 3, metres (NaN where a marker is missing).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let t = self.trial();
        let f = t.units.to_metres();
        let flat: Vec<f64> = t
            .positions
            .iter()
            .flat_map(|p| p.map(|v| if v.is_finite() { v * f } else { f64::NAN }))
            .collect();
        PyArray1::from_vec(py, flat).reshape([t.n_frames, t.n_markers(), 3])
    }

    /// Marker labels, in file order.
    #[getter]
    fn labels(&self) -> Vec<String> {
        self.trial().labels.clone()
    }

    /// Sampling rate, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.trial().rate_hz
    }

    /// Time of each frame, s (from the frame number and the rate: frame 1 at 0 s).
    #[getter]
    fn time<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let t = self.trial();
        PyArray1::from_vec(py, (0..t.n_frames).map(|k| t.time(k)).collect())
    }

    /// The unit of the file's positions (`mm` or `m`; `positions` are in metres).
    #[getter]
    fn units(&self) -> &'static str {
        self.trial().units.as_str()
    }

    /// Number of the first frame as the file counts.
    #[getter]
    fn first_frame(&self) -> usize {
        self.trial().first_frame
    }

    /// Number of frames.
    #[getter]
    fn n_frames(&self) -> usize {
        self.trial().n_frames
    }

    /// The file read.
    #[getter(path)]
    fn path_str(&self) -> String {
        self.file.path.display().to_string()
    }

    /// `trc` or `c3d`.
    #[getter]
    fn format(&self) -> &'static str {
        match self.file.format {
            pipeline::MarkerFormat::Trc => "trc",
            pipeline::MarkerFormat::C3d => "c3d",
        }
    }

    /// Time of the force-platform samples, s (None without platforms).
    #[getter]
    fn platform_time<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let t = self.file.platforms.as_ref()?;
        Some(PyArray1::from_vec(py, t.time()?.to_vec()))
    }

    /// The C3D's force platforms, one dict each: `name` (`fp<k>`, the force names a model's
    /// `forces` list uses), `force` (N, samples × 3), `point` (centre of pressure, m),
    /// `torque` (free moment, N·m), at `platform_time`; ground frame. Empty for a TRC.
    #[getter]
    fn platforms<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let Some(t) = &self.file.platforms else {
            return Ok(Vec::new());
        };
        let mut out = Vec::new();
        for g in pipeline::table_groups(t) {
            let d = PyDict::new(py);
            d.set_item("name", &g)?;
            d.set_item("force", xyz(py, t, &format!("{g}_v"))?)?;
            d.set_item("point", xyz(py, t, &format!("{g}_p"))?)?;
            d.set_item("torque", xyz(py, t, &format!("{g}_torque_"))?)?;
            out.push(d);
        }
        Ok(out)
    }

    /// Each platform's offset as measured and whether it was removed (JSON text, the
    /// `platform_offsets` of report.json).
    #[getter]
    fn platform_offsets_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.file.offsets).map_err(kinecon_error)
    }

    fn __len__(&self) -> usize {
        self.trial().n_frames
    }

    fn __repr__(&self) -> String {
        let t = self.trial();
        format!(
            "Markers({} frames × {} markers at {} Hz, {} → m, {} force platform(s), {:?})",
            t.n_frames,
            t.n_markers(),
            t.rate_hz,
            t.units,
            self.file
                .platforms
                .as_ref()
                .map_or(0, |p| pipeline::table_groups(p).len()),
            self.file.path.display().to_string()
        )
    }
}

/// Reads a file with `pipeline::read_markers_with`, the GIL released.
fn read(py: Python<'_>, path: PathBuf, opts: formats::PlatformOptions) -> PyResult<Markers> {
    let file = py
        .detach(|| pipeline::read_markers_with(&path, &opts))
        .map_err(kinecon_error)?;
    Ok(Markers {
        file: Arc::new(file),
    })
}

/// True when `path` ends in `.<ext>` (any case).
fn has_extension(path: &Path, ext: &str) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

/// Reads an OpenSim TRC marker file (units from its header; positions returned in metres).
#[pyfunction]
pub fn read_trc(py: Python<'_>, path: PathBuf) -> PyResult<Markers> {
    if !has_extension(&path, "trc") {
        return Err(kinecon_error(anyhow::anyhow!(
            "{}: not a .trc file (read_markers reads a .trc or a .c3d by its extension)",
            path.display()
        )));
    }
    read(py, path, formats::PlatformOptions::default())
}

/// Reads a C3D file: its points (positions in metres) and its force platforms, each plate's
/// offset removed per `baseline` (`auto`: its quietest unloaded stretch, the default of
/// `kinecon process`; `none`; `zero`; `FIRST:LAST` point frames), centres of pressure from
/// `load_threshold` N of vertical force (the `kinecon process` options of the same names).
#[pyfunction]
#[pyo3(signature = (path, baseline=None, load_threshold=None))]
pub fn read_c3d(
    py: Python<'_>,
    path: PathBuf,
    baseline: Option<String>,
    load_threshold: Option<f64>,
) -> PyResult<Markers> {
    if !has_extension(&path, "c3d") {
        return Err(kinecon_error(anyhow::anyhow!(
            "{}: not a .c3d file",
            path.display()
        )));
    }
    let opts = py.detach(|| -> anyhow::Result<pipeline::LoadOptions> {
        let baseline = match &baseline {
            Some(s) => Some(cli::options::baseline_of(s, &path)?),
            None => None,
        };
        let defaults = pipeline::LoadOptions::default();
        Ok(pipeline::LoadOptions {
            baseline,
            threshold_n: load_threshold.unwrap_or(defaults.threshold_n),
            ..defaults
        })
    });
    let opts = opts.map_err(kinecon_error)?;
    opts.validate().map_err(kinecon_error)?;
    read(py, path, opts.platform_options())
}

/// Reads a TRC or a C3D marker file, by its extension (a C3D's platforms with the defaults
/// of `kinecon process`).
#[pyfunction]
pub fn read_markers(py: Python<'_>, path: PathBuf) -> PyResult<Markers> {
    read(
        py,
        path,
        pipeline::LoadOptions::default().platform_options(),
    )
}
