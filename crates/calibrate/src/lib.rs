//! # calibrate — a subject's model from a marker-set template and a static trial
//!
//! A template (docs/TEMPLATE_FORMAT.md) describes a marker set once: **points** as
//! expressions over marker names (a marker, a mean, an offset along an axis, the hip-joint
//! centre regression of Harrington et al. 2007, a point given in a frame of points and axes),
//! **axes** (point to point, the normal of a plane through three points, cross products),
//! **segments** in natural coordinates (r_i the proximal and r_j the distal point, u and v
//! unit axes; docs/METHOD.md eq. 1), the **joints** between them, the **markers** of each
//! segment (technical: tracked in motion trials, each with an optional weight w_k for the fit,
//! docs/METHOD.md eq. 19w; anatomical: static trial only) and the segments' **inertial
//! parameters** (de Leva 1996, or Dumas, Chèze & Verriest 2007 in the table's own segment
//! frame, scaled to the subject; one segment may take the remainder of the body mass).
//!
//! Calibration evaluates all of it on the static pose — each marker's mean over the frames
//! that have it ([`static_pose`]) — and writes a model file whose reference configuration is
//! that pose (every joint coordinate zero there), validated by natcoord:
//!
//! * segment b: r_i, r_j, u = â_u, v = â_v at the static pose;
//! * mass m_b = f_b M (f_b de Leva's fraction, M the subject's mass; the remainder segment
//!   M − Σ m_b), centre of mass p + c_b (d − p) between the table's endpoints p, d;
//! * inertia about the centre of mass, I_b = m_b R diag((r_s L)², (r_t L)², (r_l L)²) Rᵀ,
//!   R = [anteroposterior, mediolateral, longitudinal] axes, L = |d − p| (de Leva's radii of
//!   gyration r as fractions of the length);
//! * Dumas et al. (2007) segments: with the frame R = [x̂ ŷ ẑ] built from two template axes
//!   ([`frame_from_axes`]), S = diag(1, 1, −1) on the left side, L the table's length,
//!   c = o + R S c_% L and I_b = m_b L² R S K S Rᵀ, K = [[r_xx², r_xy², r_xz²], …] with a
//!   product printed "i" negative ([`dumas_2007`]);
//! * a `local` point: o + R at (R from two axes by the same rule);
//! * technical markers at their static positions on their segment, with their weights.
//!
//! Hip centres may also come from Davis et al. (1991) as Plug-in Gait computes it
//! ([`davis_1991`]: C = 0.115 L̄ − 15.3 mm, d = 0.1288 L − 48.56 mm, θ = 0.5, β = 0.314 rad,
//! x = C cos θ sin β − (d + r) cos β, y = −C cos θ cos β − (d + r) sin β, z = ±(W/2 − C sin θ))
//! or Bell et al. (1990) ([`bell_1990`]: (−0.19, −0.30, ±0.36) W), and knee and ankle centres
//! from Plug-in Gait's chord function ([`chord`]: |K − J| = δ, (K − J) ⊥ (P − J), J in the plane
//! of P, K and the wand; J = K + δ (cos φ e + sin φ m), cos φ = δ/|P − K|).
//!
//! Without a static trial, [`calibrate_from_trial`] averages the segments over a motion trial
//! (each marker's coordinates c = Rᵀ (m − r_i) in its segment's frame, and the lengths
//! |r_j − r_i|, averaged over the frames that have every marker), fits the averaged segments
//! onto the frame most like the average and calibrates that pose. [`from_processing`] maps a
//! C3D's PROCESSING group (mm, kg) onto the measurements (m).
//!
//! ```no_run
//! let template = calibrate::Template::from_file("models/subject01/template.json")?;
//! let trial = formats::trc::read("subject01_static.trc")?;
//! let (pose, frames) = calibrate::static_pose(&trial);
//! let subject = calibrate::Subject { mass_kg: 72.6, ..Default::default() };
//! let c = calibrate::calibrate(&template, &pose, &frames, &subject)?;
//! std::fs::write("subject01.json", serde_json::to_string_pretty(&c.model)?)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod calibration;
mod dumas;
mod error;
mod from_trial;
mod geometry;
mod local;
mod processing;
mod regressions;
mod tables;
mod template;

pub use calibration::{
    calibrate, static_pose, Calibration, CalibrationReport, MarkerRole, SegmentReport, Subject,
};
pub use dumas::{dumas_2007, dumas_2007_names, placed as dumas_2007_placed, DumasSegment};
pub use error::CalibrateError;
pub use from_trial::{
    calibrate_from_trial, MarkerSpread, SegmentSpread, TrialAverage, TrialCalibration,
};
pub use local::frame_from_axes;
pub use processing::{from_processing, ProcessingValues};
pub use regressions::{bell_1990, chord, davis_1991, ChordError};
pub use tables::{de_leva, harrington_2007, DeLevaSegment, Sex};
pub use template::{
    AxisDef, Between, Dumas2007Def, ForceDef, InertiaDef, JointDef, LengthDef, LocalDef, MarkerDef,
    PointDef, SegmentDef, Side, Template, VectorDef,
};

impl Template {
    /// Reads a template file (at most `formats::MAX_DOC_FILE_BYTES`); errors name the file,
    /// line and column.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Template, CalibrateError> {
        let path = path.as_ref();
        let text =
            natcoord::read_limited_text(path, formats::MAX_DOC_FILE_BYTES).map_err(|source| {
                CalibrateError::Io {
                    path: path.display().to_string(),
                    source,
                }
            })?;
        Template::from_json_str(&text, &path.display().to_string())
    }

    /// Parses a template; `source` names it in errors.
    pub fn from_json_str(text: &str, source: &str) -> Result<Template, CalibrateError> {
        let t: Template = serde_json::from_str(text).map_err(|e| CalibrateError::Json {
            file: source.to_string(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        t.check_weights(source)?;
        Ok(t)
    }

    /// Every marker weight finite and > 0; an error names `source`, the segment and the
    /// marker.
    pub fn check_weights(&self, source: &str) -> Result<(), CalibrateError> {
        for s in &self.segments {
            for m in &s.markers {
                if let Some(w) = m.weight() {
                    if !(w > 0.0 && w.is_finite()) {
                        return Err(CalibrateError::Template(format!(
                            "{source}: segments.{}.markers: the weight of marker {} must be finite and > 0, got {w}",
                            s.name,
                            m.name()
                        )));
                    }
                }
            }
        }
        Ok(())
    }
}
