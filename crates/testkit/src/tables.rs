//! Comma-separated tables with one header row, and the four-DOF truth tables.

use std::path::Path;

/// A table: its header (column names) and its rows of numbers.
pub type Table = (Vec<String>, Vec<Vec<f64>>);

/// One frame of a truth table: (time, positions, rates, accelerations).
pub type TruthFrame = (f64, Vec<f64>, Vec<f64>, Vec<f64>);

/// A comma-separated table with one header row; every field must be a number.
pub fn read_csv(path: &Path) -> Table {
    read_rows(path, |f, row, col| {
        f.parse().unwrap_or_else(|e| {
            panic!(
                "{}: data row {row}, column {col}: {f:?}: {e}",
                path.display()
            )
        })
    })
}

/// Like [`read_csv`], but a field that is not a number (an empty one: a gap) reads as NaN.
pub fn read_csv_with_gaps(path: &Path) -> Table {
    read_rows(path, |f, _, _| f.parse::<f64>().unwrap_or(f64::NAN))
}

/// [`read_csv`] of a file of the four-DOF benchmark ([`crate::bench()`]).
pub fn read_bench_csv(name: &str) -> Table {
    read_csv(&crate::bench(name))
}

/// The header and the rows of `path`, each field through `field(text, data row, column)`
/// (data rows count from 1).
fn read_rows(path: &Path, field: impl Fn(&str, usize, usize) -> f64) -> Table {
    let fail = |e: csv::Error| -> ! { panic!("{}: {e}", path.display()) };
    let mut rdr = csv::Reader::from_path(path).unwrap_or_else(|e| fail(e));
    let header = rdr
        .headers()
        .unwrap_or_else(|e| fail(e))
        .iter()
        .map(String::from)
        .collect();
    let rows = rdr
        .records()
        .enumerate()
        .map(|(k, r)| {
            let r = r.unwrap_or_else(|e| fail(e));
            r.iter()
                .enumerate()
                .map(|(c, f)| field(f, k + 1, c))
                .collect()
        })
        .collect();
    (header, rows)
}

/// `truth_natural.csv`: per frame the time and q, q̇, q̈ of the 48 natural coordinates
/// (4 bodies × [r_i, r_j, u, v], eq. 1 of docs/METHOD.md), from the table's columns
/// time, then per body 12 q, 12 q̇, 12 q̈.
pub fn truth_natural() -> Vec<TruthFrame> {
    const PER_BODY: usize = 36;
    let (h, rows) = read_bench_csv("truth_natural.csv");
    assert_eq!(h.len(), 1 + 4 * PER_BODY, "truth_natural.csv: 145 columns");
    rows.into_iter()
        .map(|r| {
            let mut q = Vec::new();
            let mut qd = Vec::new();
            let mut qdd = Vec::new();
            for b in 0..4 {
                let o = 1 + PER_BODY * b;
                q.extend_from_slice(&r[o..o + 12]);
                qd.extend_from_slice(&r[o + 12..o + 24]);
                qdd.extend_from_slice(&r[o + 24..o + 36]);
            }
            (r[0], q, qd, qdd)
        })
        .collect()
}

/// `truth_joints.csv`: per frame the time and θ, θ̇, θ̈ of the 4 joints (columns time,
/// q1–q4, qd1–qd4, qdd1–qdd4).
pub fn truth_joints() -> Vec<TruthFrame> {
    let (h, rows) = read_bench_csv("truth_joints.csv");
    assert_eq!(h[1], "q1", "truth_joints.csv: q1 after time");
    rows.into_iter()
        .map(|r| (r[0], r[1..5].to_vec(), r[5..9].to_vec(), r[9..13].to_vec()))
        .collect()
}

/// The driving torques of `truth_loads.csv` (its `<joint>_tau` columns) of the named joints,
/// in the order given: (time, per frame one torque per joint).
pub fn truth_torques<S: AsRef<str>>(joints: &[S]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let (h, rows) = read_bench_csv("truth_loads.csv");
    let cols: Vec<usize> = joints
        .iter()
        .map(|j| {
            let name = format!("{}_tau", j.as_ref());
            h.iter()
                .position(|c| *c == name)
                .unwrap_or_else(|| panic!("truth_loads.csv: no column {name}"))
        })
        .collect();
    let time = rows.iter().map(|r| r[0]).collect();
    let values = rows
        .iter()
        .map(|r| cols.iter().map(|&c| r[c]).collect())
        .collect();
    (time, values)
}
