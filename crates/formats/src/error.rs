//! The one error type of the crate.

use std::path::{Path, PathBuf};

/// Every failure of a reader or writer of this crate.
///
/// Each variant names the file. Text formats add the 1-based line (and the column or marker
/// when one is concerned); C3D errors add the byte offset or the parameter (`GROUP:NAME`).
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// The file could not be opened, read, created or renamed.
    #[error("{}: {action}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// What was being done (`cannot open`, `cannot write`, ...).
        action: &'static str,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// A text file (TRC, MOT/STO, CSV) is malformed at a given line.
    #[error("{file}, line {line}{}: {message}", column.as_ref().map(|c| format!(", column {c}")).unwrap_or_default())]
    Text {
        /// The file (or the in-memory source name).
        file: String,
        /// 1-based line number.
        line: usize,
        /// The column or marker concerned, if any.
        column: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// A C3D file is malformed.
    #[error("{file}: {location}: {message}")]
    C3d {
        /// The file.
        file: String,
        /// Where: `byte offset N`, `header`, or `parameter GROUP:NAME`.
        location: String,
        /// What is wrong.
        message: String,
    },
    /// The content is well-formed but unusable (inconsistent sizes, unsupported value, ...).
    #[error("{file}: {message}")]
    Invalid {
        /// The file (or a description of the data written).
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A writer was asked to replace one of the inputs of the same run.
    #[error("{}: refusing to overwrite an input file", path.display())]
    WouldOverwriteInput {
        /// The output path that is also an input.
        path: PathBuf,
    },
}

impl FormatError {
    pub(crate) fn io(path: &Path, action: &'static str, source: std::io::Error) -> Self {
        FormatError::Io {
            path: path.to_path_buf(),
            action,
            source,
        }
    }

    pub(crate) fn text(file: &str, line: usize, message: impl Into<String>) -> Self {
        FormatError::Text {
            file: file.to_string(),
            line,
            column: None,
            message: message.into(),
        }
    }

    pub(crate) fn text_col(
        file: &str,
        line: usize,
        column: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        FormatError::Text {
            file: file.to_string(),
            line,
            column: Some(column.into()),
            message: message.into(),
        }
    }

    pub(crate) fn c3d(file: &str, location: impl Into<String>, message: impl Into<String>) -> Self {
        FormatError::C3d {
            file: file.to_string(),
            location: location.into(),
            message: message.into(),
        }
    }

    pub(crate) fn invalid(file: &str, message: impl Into<String>) -> Self {
        FormatError::Invalid {
            file: file.to_string(),
            message: message.into(),
        }
    }
}

/// Reads a whole data file (TRC, MOT/STO, CSV: at most [`crate::MAX_DATA_FILE_BYTES`]),
/// naming the file on failure and refusing non-UTF-8 content (the error gives the line of
/// the first invalid byte).
pub(crate) fn read_text(path: &Path) -> Result<String, FormatError> {
    read_text_limited(
        path,
        crate::MAX_DATA_FILE_BYTES,
        "formats::MAX_DATA_FILE_BYTES",
    )
}

/// [`read_text`] with another size limit (`limit_name` names it in the message).
pub(crate) fn read_text_limited(
    path: &Path,
    limit: u64,
    limit_name: &str,
) -> Result<String, FormatError> {
    let bytes = crate::limits::read_limited(path, limit, limit_name)?;
    match String::from_utf8(bytes) {
        Ok(s) => Ok(s),
        Err(e) => {
            let upto = e.utf8_error().valid_up_to();
            let line = e.as_bytes()[..upto].iter().filter(|&&b| b == b'\n').count() + 1;
            Err(FormatError::text(
                &path.display().to_string(),
                line,
                format!("not valid UTF-8 text (byte offset {upto})"),
            ))
        }
    }
}
