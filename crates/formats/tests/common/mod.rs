//! Shared helpers of the integration tests.
#![allow(dead_code, unused_imports)]

use std::path::PathBuf;

pub use testkit::{bench, shared};

/// A file under `shared/data/real/`.
pub fn real(rel: &str) -> PathBuf {
    shared().join("data/real").join(rel)
}

/// `reference_values.json` (values read with ezc3d).
pub fn reference() -> serde_json::Value {
    let p = real("reference_values.json");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).expect("reference_values.json parses")
}

/// The three C3D files with reference values.
pub const C3D_FILES: [&str; 3] = [
    "BTKData/Gait.c3d",
    "ezc3d-testFiles/Qualisys.c3d",
    "opensim-core/walking2.c3d",
];
