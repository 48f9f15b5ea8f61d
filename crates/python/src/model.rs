//! Models: [`Model`] (`Model.from_file`, a model file as `kinecon process --model` reads it)
//! and [`calibrate()`] (a subject's model from a template and a static trial, as
//! `kinecon calibrate` makes it).

use crate::kinecon_error;
use pyo3::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

/// A rigid-body model in natural coordinates (bodies, joints, markers), immutable.
#[pyclass(module = "kinecon", frozen)]
pub struct Model {
    pub(crate) model: Arc<natcoord::Model>,
    /// The model file's JSON text.
    json: String,
}

impl Model {
    /// A model from its JSON text (`source` names it in errors), the GIL released.
    fn from_json(py: Python<'_>, json: String, source: String) -> PyResult<Model> {
        let model = py
            .detach(|| natcoord::Model::from_json_str(&json, &source))
            .map_err(kinecon_error)?;
        Ok(Model {
            model: Arc::new(model),
            json,
        })
    }
}

#[pymethods]
impl Model {
    /// Reads and validates a model file (JSON, docs/MODEL_FORMAT.md); errors name the file
    /// and the line.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Model> {
        let text = py.detach(|| std::fs::read_to_string(&path)).map_err(|e| {
            kinecon_error(anyhow::anyhow!(
                "cannot read the model file {}: {e}",
                path.display()
            ))
        })?;
        Model::from_json(py, text, path.display().to_string())
    }

    /// Parses and validates a model from JSON text.
    #[staticmethod]
    fn from_json_text(py: Python<'_>, text: String) -> PyResult<Model> {
        Model::from_json(py, text, "<json text>".to_string())
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_string()
    }

    /// Body names, in model order.
    #[getter]
    fn bodies(&self) -> Vec<String> {
        self.model.bodies().iter().map(|b| b.name.clone()).collect()
    }

    /// Joint names, in model order.
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.model.joints().iter().map(|j| j.name.clone()).collect()
    }

    /// Marker names, in model order (the trial's markers are picked by these names).
    #[getter]
    fn markers(&self) -> Vec<String> {
        self.model
            .markers()
            .iter()
            .map(|m| m.name.clone())
            .collect()
    }

    /// Total mass, kg (sum of the bodies' masses).
    #[getter]
    fn mass(&self) -> f64 {
        self.model.bodies().iter().map(|b| b.inertia.mass).sum()
    }

    /// True when the bodies carry anatomical frames (joint angles and moments in the joint
    /// coordinate system are then computed by `process`).
    #[getter]
    fn has_anatomical_frames(&self) -> bool {
        !gait::anatomy::anatomical_joints(&self.model).is_empty()
    }

    /// The model file's JSON text.
    fn to_json(&self) -> String {
        self.json.clone()
    }

    /// Writes the model file (JSON) to `path`, whole (temporary file + rename).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| cli::io::write_text(&path, &self.json, &[]))
            .map_err(kinecon_error)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({:?}: {} bodies, {} joints, {} markers)",
            self.model.name(),
            self.model.bodies().len(),
            self.model.joints().len(),
            self.model.markers().len()
        )
    }
}

/// A subject's model from a marker-set template and a static trial, as `kinecon calibrate`
/// computes it: `mass` kg (required unless the C3D's PROCESSING:Bodymass gives it),
/// `height` m, `sex` (`male` or `female`), `measurements` (name → metres, e.g.
/// `{"knee_width_r": 0.105}`); `from_trial=True` calibrates from a motion trial instead
/// (`kinecon calibrate --from-trial`).
#[pyfunction]
#[pyo3(signature = (template, static_trial, mass=None, height=None, sex="male", measurements=None, from_trial=false))]
#[allow(clippy::too_many_arguments)]
pub fn calibrate(
    py: Python<'_>,
    template: PathBuf,
    static_trial: PathBuf,
    mass: Option<f64>,
    height: Option<f64>,
    sex: &str,
    measurements: Option<BTreeMap<String, f64>>,
    from_trial: bool,
) -> PyResult<Model> {
    let sex: ::calibrate::Sex = sex
        .parse()
        .map_err(|e: String| kinecon_error(anyhow::anyhow!("sex: {e}")))?;
    let given = cli::options::SubjectArgs {
        mass,
        height,
        sex,
        measurements: measurements.unwrap_or_default(),
    };
    let json = py
        .detach(|| -> anyhow::Result<String> {
            let t = ::calibrate::Template::from_file(&template)?;
            let file = pipeline::read_markers(&static_trial).map_err(cli::io::flat)?;
            let (subject, _sources) = cli::options::subject(&given, &static_trial)?;
            let context = || {
                format!(
                    "calibrating {} on {}",
                    template.display(),
                    static_trial.display()
                )
            };
            let c = if from_trial {
                use anyhow::Context;
                ::calibrate::calibrate_from_trial(&t, &file.trial, &subject)
                    .with_context(context)?
                    .calibration
            } else {
                use anyhow::Context;
                let (pose, frames) = ::calibrate::static_pose(&file.trial);
                ::calibrate::calibrate(&t, &pose, &frames, &subject).with_context(context)?
            };
            Ok(serde_json::to_string_pretty(&c.model)? + "\n")
        })
        .map_err(kinecon_error)?;
    Model::from_json(
        py,
        json,
        format!("the model calibrated from {}", static_trial.display()),
    )
}
