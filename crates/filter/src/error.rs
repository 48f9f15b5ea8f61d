//! The crate's error type.

use thiserror::Error;

/// Everything that can go wrong when designing a filter, filtering or differentiating.
///
/// Every variant carries the numbers needed to fix the call (how many frames are needed,
/// which sample is bad, which value is out of range).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FilterError {
    /// The design order is outside 1–8.
    #[error("filter order must be between 1 and 8, got {0}")]
    InvalidOrder(usize),
    /// The sampling rate is not a finite positive number.
    #[error("sampling rate must be a finite positive number of Hz, got {0}")]
    InvalidRate(f64),
    /// The cutoff is not strictly between 0 and the Nyquist frequency.
    #[error(
        "cutoff must be a finite frequency strictly between 0 and the Nyquist frequency \
         ({nyquist_hz} Hz at {rate_hz} Hz sampling), got {cutoff_hz} Hz"
    )]
    InvalidCutoff {
        /// The requested cutoff.
        cutoff_hz: f64,
        /// The sampling rate.
        rate_hz: f64,
        /// Half the sampling rate.
        nyquist_hz: f64,
    },
    /// The signal is too short for the requested padding (SciPy raises the same condition).
    #[error(
        "signal has {len} frames but filtfilt with padlen {padlen} needs at least {needed} frames \
         (use a shorter padlen, padtype none, or a longer recording)"
    )]
    SignalTooShort {
        /// Frames in the signal.
        len: usize,
        /// The padding length in use.
        padlen: usize,
        /// Minimum number of frames (`padlen + 1`).
        needed: usize,
    },
    /// A sample is NaN or infinite where a complete signal is required.
    #[error(
        "sample {index} is not finite ({value}); use filter_channel_with_gaps for signals with gaps"
    )]
    NonFinite {
        /// Index of the first non-finite sample.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The cutoff is `Auto` where a numeric cutoff is required.
    #[error(
        "cutoff is `auto`: run residual_analysis on the signal first to obtain a cutoff in Hz"
    )]
    AutoCutoffUnresolved,
    /// A derivative order other than 1 or 2 was requested.
    #[error("derivative order must be 1 or 2, got {0}")]
    InvalidDerivativeOrder(usize),
    /// The sampling interval is not a finite positive number.
    #[error("sampling interval dt must be a finite positive number of seconds, got {0}")]
    InvalidStep(f64),
    /// The signal is too short for the chosen differentiation stencil.
    #[error("{method} needs at least {needed} samples, got {len}")]
    TooShortForStencil {
        /// The stencil's name.
        method: &'static str,
        /// Minimum number of samples.
        needed: usize,
        /// Samples provided.
        len: usize,
    },
    /// Savitzky–Golay parameters are inconsistent.
    #[error(
        "Savitzky–Golay window must be odd, at least 3 and greater than polyorder \
         (polyorder ≥ derivative order, ≤ 10); got window {window}, polyorder {polyorder}"
    )]
    InvalidSavitzkyGolay {
        /// The window length.
        window: usize,
        /// The polynomial order.
        polyorder: usize,
    },
    /// A setting is invalid (the message says which and why).
    #[error("invalid filter setting `{field}`: {reason}")]
    InvalidSetting {
        /// The field's name.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// An error in one channel of a multi-channel call.
    #[error("channel {index}: {source}")]
    Channel {
        /// Zero-based channel index.
        index: usize,
        /// The channel's error.
        source: Box<FilterError>,
    },
}

/// `Result` with [`FilterError`].
pub type Result<T> = std::result::Result<T, FilterError>;
