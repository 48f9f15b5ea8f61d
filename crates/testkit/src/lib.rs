//! Test support of the kinecon workspace: one place for what the tests, examples and
//! benchmarks of several crates share. Used only as a `[dev-dependencies]` entry (and as a
//! normal dependency of the dev-only `kinecon-benches`); never published.
//!
//! - **Where things are:** [`shared()`] is the shared reference folder, `$KINECON_SHARED` or
//!   else `../shared` beside the checkout; [`bench()`] a file of its four-DOF benchmark
//!   (`shared/bench/four_dof`); [`example_model_path`], [`model_json`] and [`model`] the
//!   benchmark's model `examples/four_dof/model.json`.
//! - **Readers of the references** (the independent truth the tests check against):
//!   [`read_csv`] (every field a number) and [`read_csv_with_gaps`] (empty fields are NaN);
//!   the truth tables [`truth_natural`] (t, q, q̇, q̈ of the 48 natural coordinates, eq. 1 of
//!   docs/METHOD.md), [`truth_joints`] (t, θ, θ̇, θ̈ of the 4 joints), the driving torques
//!   of `truth_loads.csv` ([`truth_torques`]) and the point force of `external_forces.mot`
//!   ([`truth_point_force`]), model-free: the caller names the joints or the force; the
//!   benchmark's TRC ([`read_trc_mm`], [`read_trc_m`]) and MOT ([`read_mot`],
//!   [`read_mot_file`]); the number arrays of the JSON reference vectors ([`floats`]).
//! - **Seeded test data:** [`uniform`], one reproducible generator without a dependency;
//!   the fuzz targets' byte mutations ([`mutate`]).
//!
//! The helpers panic, naming the file (and line or column), when a reference is missing or
//! malformed: in a test that is the failure to report, and the references are not user data.
//! The readers parse the files exactly as the helpers they replace did, so every test reads
//! the same numbers, bit for bit.
//!
//! # Why testkit depends on natcoord
//! [`model`] returns the benchmark's `natcoord::Model`, which five crates' tests load. Cargo
//! accepts the dev-dependency cycle natcoord → (dev) testkit → natcoord, and the types line
//! up in natcoord's **integration tests** (`crates/natcoord/tests`): they link the one
//! natcoord library that testkit links. They would not in natcoord's unit tests
//! (`#[cfg(test)]` in `crates/natcoord/src`), which are a second natcoord crate: those must
//! not take a `Model` from testkit. The model-specific helpers of one crate (noisy measured
//! coordinates and null spaces of projection's tests, the torque and force series of
//! driven's) stay in that crate's `tests/common`, so testkit needs no other kinecon crate.

use std::path::{Path, PathBuf};

pub mod mutate;
mod random;
mod tables;
mod text;

pub use random::uniform;
pub use tables::{
    read_bench_csv, read_csv, read_csv_with_gaps, truth_joints, truth_natural, truth_torques,
    Table, TruthFrame,
};
pub use text::{
    floats, read_mot, read_mot_file, read_trc_m, read_trc_mm, truth_point_force, Mot, PointForce,
};

/// The shared references: `$KINECON_SHARED` if set, else `../shared` beside the checkout.
pub fn shared() -> PathBuf {
    std::env::var_os("KINECON_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("../shared"))
}

/// A file of the four-DOF benchmark (`shared/bench/four_dof/<name>`).
pub fn bench(name: &str) -> PathBuf {
    shared().join("bench/four_dof").join(name)
}

/// The benchmark's model file, `examples/four_dof/model.json`.
pub fn example_model_path() -> PathBuf {
    workspace_root().join("examples/four_dof/model.json")
}

/// The text of [`example_model_path`].
pub fn model_json() -> String {
    let p = example_model_path();
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The benchmark's model (see the crate docs for natcoord's own tests).
pub fn model() -> natcoord::Model {
    natcoord::Model::from_file(example_model_path()).unwrap_or_else(|e| panic!("{e}"))
}

/// The workspace root (this crate is `crates/testkit`).
fn workspace_root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}
