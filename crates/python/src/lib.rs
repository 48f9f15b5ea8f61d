//! # kinecon-python — the `kinecon` Python module (PyO3, abi3 ≥ 3.9)
//!
//! The native part `kinecon._native` of the Python package `kinecon` (its pure-Python part,
//! `crates/python/kinecon/__init__.py`, wraps the tables and adds `to_pandas`). Everything
//! is the workspace's Rust code as `kinecon process` and `kinecon calibrate` call it:
//!
//! * [`markers`]: `read_trc`, `read_c3d`, `read_markers` → a `Markers` object (positions as
//!   numpy frames × markers × 3 in metres, labels, rate, the C3D's force platforms);
//! * [`model`]: `Model.from_file`, `calibrate(template, static, mass=…)`;
//! * [`process`]: `process(model, markers, forces=None, **settings)` with the command's
//!   option names (`cli::options` maps them, for both), the tables in the layouts of the
//!   command's CSV files.
//!
//! Errors are `kinecon.KineconError` with kinecon's message (the file, line, marker…);
//! an unknown keyword or a value of the wrong Python type is a `TypeError`. The GIL is
//! released while files are read and while the method runs (its rayon parallelism stays).

use pyo3::prelude::*;

pub mod markers;
pub mod model;
pub mod process;

pyo3::create_exception!(
    kinecon,
    KineconError,
    pyo3::exceptions::PyException,
    "An error of kinecon: a file it cannot read, a trial or model it refuses, settings out of range. The message is kinecon's own (the file, the line, the marker…)."
);

/// A kinecon error as a `KineconError`, its message as the command prints it: an
/// `anyhow::Error` with its chain of contexts (`{:#}`), a reader's error as its message alone
/// (which names the file and repeats its cause: `cli::io::flat`).
pub(crate) fn kinecon_error(e: impl std::fmt::Display) -> PyErr {
    KineconError::new_err(format!("{e:#}"))
}

/// The native module `kinecon._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("KineconError", m.py().get_type::<KineconError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<markers::Markers>()?;
    m.add_class::<model::Model>()?;
    m.add_function(wrap_pyfunction!(markers::read_trc, m)?)?;
    m.add_function(wrap_pyfunction!(markers::read_c3d, m)?)?;
    m.add_function(wrap_pyfunction!(markers::read_markers, m)?)?;
    m.add_function(wrap_pyfunction!(model::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(process::process, m)?)?;
    m.add("SETTINGS_KEYWORDS", process::KEYWORDS.to_vec())?;
    Ok(())
}
