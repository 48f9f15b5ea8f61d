//! Test helpers: the shared benchmark (`../shared` beside the checkout, or KINECON_SHARED).
#![allow(dead_code)]

use std::path::PathBuf;

// shared(), model(), the CSV reader (and the truth_natural reader) are natcoord's test helpers
#[path = "../../../natcoord/tests/common/mod.rs"]
mod base;
#[allow(unused_imports)]
pub use base::{model, shared, truth_natural, TruthFrame};

pub fn bench(name: &str) -> PathBuf {
    shared().join("bench/four_dof").join(name)
}

pub fn model_json() -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/four_dof/model.json");
    std::fs::read_to_string(p).expect("model json")
}

/// A comma-separated table of the benchmark directory with one header row.
pub fn read_csv(name: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    base::read_csv(bench(name))
}

/// truth_joints.csv: (time, q, qd, qdd) per frame, 4 each.
pub fn truth_joints() -> Vec<TruthFrame> {
    let (h, rows) = read_csv("truth_joints.csv");
    assert_eq!(h[1], "q1");
    rows.into_iter()
        .map(|r| (r[0], r[1..5].to_vec(), r[5..9].to_vec(), r[9..13].to_vec()))
        .collect()
}

/// The `Jk_tau` columns of truth_loads.csv as a torque series (model joint order).
pub fn truth_torques(model: &natcoord::Model) -> driven::TorqueSeries {
    let (h, rows) = read_csv("truth_loads.csv");
    let cols: Vec<usize> = model
        .joints
        .iter()
        .map(|j| {
            h.iter()
                .position(|c| *c == format!("{}_tau", j.name))
                .expect("tau column")
        })
        .collect();
    driven::TorqueSeries {
        time: rows.iter().map(|r| r[0]).collect(),
        values: rows
            .iter()
            .map(|r| cols.iter().map(|&c| r[c]).collect())
            .collect(),
    }
}

/// external_forces.mot read directly (tab separated after `endheader`), as the model's
/// force series.
pub fn truth_forces(model: &natcoord::Model) -> Vec<invdyn::ExternalForceSeries> {
    let text = std::fs::read_to_string(bench("external_forces.mot")).expect("mot");
    let mut lines = text.lines().skip_while(|l| l.trim() != "endheader").skip(1);
    let header: Vec<&str> = lines.next().expect("labels").split_whitespace().collect();
    let rows: Vec<Vec<f64>> = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split_whitespace()
                .map(|x| x.parse().expect("float"))
                .collect()
        })
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect("column");
    model
        .forces
        .iter()
        .map(|f| {
            let c3 = |s: [&str; 3]| -> Vec<[f64; 3]> {
                let idx = s.map(|x| col(&format!("{}_{x}", f.name)));
                rows.iter().map(|r| idx.map(|i| r[i])).collect()
            };
            invdyn::ExternalForceSeries {
                name: f.name.clone(),
                body: f.body,
                time: rows.iter().map(|r| r[0]).collect(),
                force: c3(["vx", "vy", "vz"]),
                point: c3(["px", "py", "pz"]),
                torque: Vec::new(),
            }
        })
        .collect()
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Deterministic standard normal numbers (xorshift64* + Box–Muller), no extra dependency.
pub struct Normal(u64);

impl Normal {
    pub fn new(seed: u64) -> Self {
        Normal(seed.max(1))
    }
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545F4914F6CDD1D);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn sample(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}
