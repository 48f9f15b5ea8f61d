//! The crate's two error types: [`InputError`] for reading a trial and mapping it onto a
//! model (each names the file, and the line, marker or column concerned), [`PipelineError`]
//! for processing it.

/// Errors of the pipeline (each names what went wrong).
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The markers' distances on the model's bodies are not the model's: a misstated unit
    /// (a factor near 10, 100, 1000) or a model that is not this subject's.
    #[error("{}", scale_message(*ratio, *pairs))]
    MarkerScale {
        /// Median over the pairs of the trial's median distance over the model's.
        ratio: f64,
        /// Marker pairs on one body compared.
        pairs: usize,
    },
    /// Settings out of range.
    #[error("invalid settings: {0}")]
    Settings(String),
    /// The trial is too short for the chosen smoothing.
    #[error("the trial has {frames} frames; {needed} are needed ({why})")]
    TooShort {
        /// Frames in the trial.
        frames: usize,
        /// Frames needed.
        needed: usize,
        /// Why.
        why: String,
    },
    /// A filtering error.
    #[error("filtering {what}: {source}")]
    Filter {
        /// Which signal.
        what: String,
        /// Cause.
        source: filter::FilterError,
    },
    /// A projection error.
    #[error("projection: {0}")]
    Projection(#[from] projection::ProjectionError),
    /// An inverse-dynamics error.
    #[error("inverse dynamics: {0}")]
    InvDyn(#[from] invdyn::InvDynError),
    /// The consumer of the streamed blocks ([`crate::BlockSink`]) refused a block (e.g. an
    /// output file could not be written).
    #[error("frames {first}–{last}: {message}")]
    Sink {
        /// First frame of the block.
        first: usize,
        /// Last frame of the block.
        last: usize,
        /// The consumer's message.
        message: String,
    },
    /// The chosen sequence cannot run on this model or trial (never a silent fallback to
    /// another sequence).
    #[error("the {sequence} sequence cannot run on {what}: {why}; choose another sequence (ProcessSettings::sequence, `kinecon process --sequence`): project_then_smooth smooths the natural coordinates and runs on every model")]
    Sequence {
        /// The sequence's name.
        sequence: &'static str,
        /// `this model` or `this trial`.
        what: &'static str,
        /// Why (the joint chain's error: the joint, the body, the frame).
        why: String,
    },
}

/// Errors of reading a trial and mapping it onto a model: each names the file (or the
/// in-memory source given), and the line (where the reader gives it), the marker or the
/// force column concerned.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The marker file could not be read or is malformed (the reader's error names the
    /// file and the line).
    #[error("reading the markers: {0}")]
    Markers(formats::FormatError),
    /// The external-loads file could not be read or is malformed (names the file and line).
    #[error("reading the external forces: {0}")]
    Forces(formats::FormatError),
    /// The marker file's extension is neither `.trc` nor `.c3d`.
    #[error("{file}: unsupported marker file (expected .trc or .c3d)")]
    UnsupportedMarkerFile {
        /// The file.
        file: String,
    },
    /// Markers the model needs are not in the file.
    #[error(
        "{file}: {} marker(s) the model needs are not in the file: {} (the file has: {})",
        missing.len(),
        missing.join(", "),
        available.join(", ")
    )]
    MissingMarkers {
        /// The file.
        file: String,
        /// The model's markers the file lacks.
        missing: Vec<String>,
        /// The file's markers.
        available: Vec<String>,
    },
    /// A marker the model needs is the name of two or more markers of the file (neither is
    /// used: which one is meant is not known).
    #[error(
        "{file}: the model's marker `{marker}` names {} markers of the file: {} (in file order); neither is used: rename them in the file, or name them `{marker}#1`, `{marker}#2`, ... in the model",
        columns.len(),
        columns.join(" and ")
    )]
    AmbiguousMarker {
        /// The file.
        file: String,
        /// The model's marker.
        marker: String,
        /// The file's markers of that name (`#k` and the label; k 1-based, in file order).
        columns: Vec<String>,
    },
    /// An external-loads table without a `time` column.
    #[error("{file}: no `time` column")]
    NoTime {
        /// The file.
        file: String,
    },
    /// Times not finite or not strictly increasing (`row` is the 1-based data row).
    #[error(
        "{file}: the time column must be finite and strictly increasing (rows {row} and {}: {before} then {after})",
        row + 1
    )]
    TimeNotIncreasing {
        /// The file.
        file: String,
        /// 1-based data row of the first of the two times.
        row: usize,
        /// The time of that row, s.
        before: f64,
        /// The time of the next row, s.
        after: f64,
    },
    /// Columns of the model's external forces are missing from the table.
    #[error(
        "{file}: no columns for the model's external force(s): missing {} (the file has: {})",
        missing.join(", "),
        available.join(", ")
    )]
    MissingForceColumns {
        /// The file.
        file: String,
        /// The missing columns (`<name>_vx`, ...).
        missing: Vec<String>,
        /// The table's columns.
        available: Vec<String>,
    },
    /// Force platforms were to be assigned to the nearest body, but there are no forces to
    /// assign (no force file, and the marker file has no force platforms).
    #[error(
        "{markers}: force platforms were to be assigned to the nearest body (--assign-platforms), \
         but {why}; the option applies to a force file's column groups or a C3D's FORCE_PLATFORM group"
    )]
    AssignWithoutPlatforms {
        /// The marker file.
        markers: String,
        /// Why there is nothing to assign.
        why: String,
    },
    /// A platform baseline was asked for, but the forces do not come from a C3D's platforms.
    #[error("{markers}: a force-platform baseline (--baseline) was given, but {why}; it applies to a C3D's FORCE_PLATFORM group")]
    BaselineWithoutPlatforms {
        /// The marker file.
        markers: String,
        /// Where the forces come from instead.
        why: String,
    },
    /// Options that contradict each other or are out of range.
    #[error("external loads: {why}")]
    Options {
        /// What is wrong.
        why: String,
    },
    /// The ExternalLoads file could not be read or is malformed (names the file and line).
    #[error("reading the external loads: {0}")]
    ExternalLoads(formats::FormatError),
    /// The ExternalLoads file names no force file and none was given.
    #[error("{file}: the external loads name no <datafile>; give the force file (--forces)")]
    NoForceFile {
        /// The XML file.
        file: String,
    },
    /// An ExternalForce is applied to a body the model does not have.
    #[error(
        "{file}, line {line}: ExternalForce `{force}` is applied to body `{body}`, which the model does not have (its bodies: {})",
        bodies.join(", ")
    )]
    UnknownBody {
        /// The XML file.
        file: String,
        /// The line of the `<ExternalForce>`.
        line: usize,
        /// Its name.
        force: String,
        /// Its `applied_to_body`.
        body: String,
        /// The model's bodies.
        bodies: Vec<String>,
    },
    /// A force has some of its free-moment columns but not all three.
    #[error("{file}: force `{force}` has only some of {force}_torque_x, {force}_torque_y, {force}_torque_z")]
    PartialTorque {
        /// The file.
        file: String,
        /// The force's name.
        force: String,
    },
    /// A force-platform column is missing (`fp<k>_<component>`).
    #[error("{file}: no column {column}")]
    MissingColumn {
        /// The file.
        file: String,
        /// The column.
        column: String,
    },
}

/// The words of [`PipelineError::MarkerScale`]: the factor, and the unit it points to.
/// Whether `x` is `factor` within 30 % (a marker-distance ratio explained by a unit).
fn near_factor(x: f64, factor: f64) -> bool {
    (x / factor - 1.0).abs() < 0.3
}

impl PipelineError {
    /// For [`PipelineError::MarkerScale`]: the unit (`m`, `cm`, `mm`) the trial's numbers
    /// are likely in, given the unit its file declares — the unit whose factor explains the
    /// ratio by the same rule as the message; `None` for any other error, an unknown declared
    /// unit, or a ratio no unit explains.
    pub fn likely_unit(&self, declared: &str) -> Option<&'static str> {
        let PipelineError::MarkerScale { ratio, .. } = self else {
            return None;
        };
        let metres = |u: &str| match u {
            "m" => Some(1.0),
            "cm" => Some(0.01),
            "mm" => Some(0.001),
            _ => None,
        };
        let d = metres(declared)?;
        ["m", "cm", "mm"]
            .into_iter()
            .find(|u| *u != declared && metres(u).is_some_and(|s| near_factor(d / ratio / s, 1.0)))
    }
}

fn scale_message(ratio: f64, pairs: usize) -> String {
    let factor = if ratio >= 1.0 { ratio } else { 1.0 / ratio };
    let likely = [(10.0, "ten"), (100.0, "a hundred"), (1000.0, "a thousand")]
        .into_iter()
        .find(|(f, _)| near_factor(factor, *f));
    let what = match (likely, ratio >= 1.0) {
        (Some((_, w)), true) => format!(
            "the coordinates look {w} times too large for the units the file declares \
             (1000: millimetres read as metres; 100: centimetres as metres; 10: millimetres as \
             centimetres) — correct the file's units"
        ),
        (Some((_, w)), false) => format!(
            "the coordinates look {w} times too small for the units the file declares \
             (1000: metres read as millimetres; 100: metres as centimetres; 10: centimetres \
             as millimetres) — correct the file's units"
        ),
        (None, _) => "no unit explains it: is this the subject's model?".into(),
    };
    format!(
        "the markers' distances on the model's bodies are {ratio:.4}× the model's (median over \
         {pairs} marker pairs): {what}"
    )
}
