//! Errors of the model layer.

use std::path::PathBuf;

/// Errors when reading or building a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The model file could not be read.
    #[error("cannot read model file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The JSON is malformed or does not fit the model schema.
    #[error("{file}: line {line}, column {column}: {message}")]
    Json {
        /// File name (or `<string>`).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What serde said.
        message: String,
    },
    /// The model is well-formed JSON but not a valid mechanism.
    #[error("{file}: {path}{}: {message}", line.map(|l| format!(" (line {l})")).unwrap_or_default())]
    Invalid {
        /// File name (or `<string>`).
        file: String,
        /// JSON path of the offending item, e.g. `joints[2].parent`.
        path: String,
        /// 1-based line where it could be located.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
}
