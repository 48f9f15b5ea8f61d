//! Test helpers: locate and read the shared references (`../shared` beside the checkout).
#![allow(dead_code)]

use std::path::PathBuf;

// shared(), model(), the CSV reader (and the truth_natural reader) are natcoord's test helpers
#[path = "../../../natcoord/tests/common/mod.rs"]
mod base;
#[allow(unused_imports)]
pub use base::{model, shared};

pub fn bench(name: &str) -> PathBuf {
    shared().join("bench/four_dof").join(name)
}

/// A comma-separated table of the benchmark directory with one header row.
pub fn read_csv(name: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    base::read_csv(bench(name))
}

/// Minimal reader of the benchmark's TRC (tab separated, 5 header lines, millimetres):
/// (time, markers per frame).
pub fn read_trc_mm(name: &str) -> (Vec<f64>, Vec<Vec<[f64; 3]>>) {
    let text = std::fs::read_to_string(bench(name)).expect("trc");
    let mut time = Vec::new();
    let mut frames = Vec::new();
    for l in text.lines().skip(5).filter(|l| !l.trim().is_empty()) {
        let v: Vec<f64> = l
            .split('\t')
            .skip(1)
            .map(|x| x.trim().parse().expect("num"))
            .collect();
        time.push(v[0]);
        frames.push(v[1..].chunks(3).map(|c| [c[0], c[1], c[2]]).collect());
    }
    (time, frames)
}

/// Minimal reader of the benchmark's MOT: (column labels, rows).
pub fn read_mot(name: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(bench(name)).expect("mot");
    let mut lines = text.lines().skip_while(|l| l.trim() != "endheader").skip(1);
    let labels = lines
        .next()
        .expect("labels")
        .split('\t')
        .map(String::from)
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split('\t')
                .map(|x| x.trim().parse().expect("num"))
                .collect()
        })
        .collect();
    (labels, rows)
}
