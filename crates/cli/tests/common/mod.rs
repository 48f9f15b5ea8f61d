//! Helpers shared by the CLI integration tests: where the shared references are, the
//! example model, the binary, and CSV reading.
#![allow(dead_code)]

use assert_cmd::Command;
use std::path::{Path, PathBuf};

/// The shared references (`../shared` beside the checkout, or `$KINECON_SHARED`).
pub fn shared() -> PathBuf {
    std::env::var_os("KINECON_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared"))
}

/// A file of the four-DOF benchmark.
pub fn bench(name: &str) -> PathBuf {
    shared().join("bench/four_dof").join(name)
}

/// `examples/four_dof/model.json`.
pub fn model_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/four_dof/model.json")
}

/// The `kinecon` binary under test.
pub fn kinecon() -> Command {
    Command::cargo_bin("kinecon").expect("kinecon binary")
}

fn read_rows(path: &Path, field: impl Fn(&str) -> f64) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut rdr = csv::Reader::from_path(path).expect("open csv");
    let header = rdr
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let rows = rdr
        .records()
        .map(|r| r.expect("row").iter().map(&field).collect())
        .collect();
    (header, rows)
}

/// A comma-separated table (one header row), row-major; empty fields (gaps) read as NaN.
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    read_rows(path, |f| f.parse::<f64>().unwrap_or(f64::NAN))
}

/// Like [`read_csv`], but every field must be a number.
pub fn read_csv_strict(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    read_rows(path, |f| f.parse().expect("float"))
}
