//! Helpers shared by the CLI integration tests: the binary; where the shared references are,
//! the example model and CSV reading are testkit's.
#![allow(dead_code, unused_imports)]

use assert_cmd::Command;

pub use testkit::{
    bench, example_model_path as model_path, model, read_csv as read_csv_strict,
    read_csv_with_gaps as read_csv, shared,
};

/// The `kinecon` binary under test.
pub fn kinecon() -> Command {
    Command::cargo_bin("kinecon").expect("kinecon binary")
}

/// `kinecon process` of the shared four-DOF benchmark (σ = 3 mm markers, the tip force)
/// into `out`, with `extra` options, ready to run.
pub fn process_bench(out: &std::path::Path, extra: &[&str]) -> Command {
    let mut c = kinecon();
    c.arg("process")
        .arg("--model")
        .arg(model_path())
        .arg("--markers")
        .arg(bench("markers_noisy_3mm.trc"))
        .arg("--forces")
        .arg(bench("external_forces.mot"))
        .arg("--out")
        .arg(out)
        .args(extra);
    c
}

pub mod gait;
pub mod trials;
