//! Test helpers: locate and read the shared references (`../shared` beside the checkout).
#![allow(dead_code)]

use std::path::PathBuf;

pub fn shared() -> PathBuf {
    std::env::var_os("KINECON_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared"))
}

pub fn model() -> natcoord::Model {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/four_dof/model.json");
    natcoord::Model::from_file(p).expect("example model")
}

/// A comma-separated table with one header row.
pub fn read_csv(path: PathBuf) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut rdr = csv::Reader::from_path(&path).expect("open csv");
    let header = rdr
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let rows = rdr
        .records()
        .map(|r| {
            r.expect("row")
                .iter()
                .map(|x| x.parse().expect("float"))
                .collect()
        })
        .collect();
    (header, rows)
}

/// One frame of a truth table: (time, q, qd, qdd).
pub type TruthFrame = (f64, Vec<f64>, Vec<f64>, Vec<f64>);

/// truth_natural.csv rows split into (time, q, qd, qdd), 48 each.
pub fn truth_natural() -> Vec<TruthFrame> {
    let (h, rows) = read_csv(shared().join("bench/four_dof/truth_natural.csv"));
    assert_eq!(h.len(), 145);
    rows.into_iter()
        .map(|r| {
            let mut q = Vec::new();
            let mut qd = Vec::new();
            let mut qdd = Vec::new();
            for b in 0..4 {
                let o = 1 + 36 * b;
                q.extend_from_slice(&r[o..o + 12]);
                qd.extend_from_slice(&r[o + 12..o + 24]);
                qdd.extend_from_slice(&r[o + 24..o + 36]);
            }
            (r[0], q, qd, qdd)
        })
        .collect()
}

/// A seeded source of uniform numbers in [−0.5, 0.5) (xorshift64; reproducible test data
/// without a dependency).
pub fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed;
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}
