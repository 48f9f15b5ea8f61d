//! Errors of the projection crate (settings and metric construction; per-frame problems are
//! reported as a [`FrameStatus`](crate::FrameStatus), never as an error).

use thiserror::Error;

/// What can go wrong before any frame is projected.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ProjectionError {
    /// A setting is out of range.
    #[error("invalid projection setting `{field}`: {message}")]
    InvalidSetting {
        /// The setting (e.g. `tolerance`, `metric.ell`).
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The metric cannot be built for this model.
    #[error("metric `{metric}`: {message}")]
    Metric {
        /// The metric kind name.
        metric: &'static str,
        /// What is wrong.
        message: String,
    },
    /// Array lengths do not match the model (frames × n expected).
    #[error("dimension mismatch: {0}")]
    Dimension(String),
}
