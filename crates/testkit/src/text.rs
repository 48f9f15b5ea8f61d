//! The benchmark's tab-separated TRC and MOT files, and the number arrays of JSON
//! reference vectors.

use std::path::Path;

/// The markers of a TRC frame, one `[x, y, z]` each.
type Frame = Vec<[f64; 3]>;

fn read_text(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A tab-separated number field of `path` at `line` (1-based).
fn number(path: &Path, line: usize, x: &str) -> f64 {
    x.trim()
        .parse()
        .unwrap_or_else(|e| panic!("{}: line {line}: {x:?}: {e}", path.display()))
}

/// A TRC of the four-DOF benchmark (tab separated, 5 header lines, millimetres): the time
/// of each frame and its markers, in millimetres.
pub fn read_trc_mm(name: &str) -> (Vec<f64>, Vec<Frame>) {
    let path = crate::bench(name);
    let text = read_text(&path);
    let mut time = Vec::new();
    let mut frames = Vec::new();
    for (k, l) in text.lines().enumerate().skip(5) {
        if l.trim().is_empty() {
            continue;
        }
        // Frame#, Time, then x, y, z per marker
        let v: Vec<f64> = l
            .split('\t')
            .skip(1)
            .map(|x| number(&path, k + 1, x))
            .collect();
        time.push(v[0]);
        frames.push(v[1..].chunks(3).map(|c| [c[0], c[1], c[2]]).collect());
    }
    (time, frames)
}

/// The markers of [`read_trc_mm`], in metres (each coordinate / 1000).
pub fn read_trc_m(name: &str) -> Vec<Frame> {
    read_trc_mm(name)
        .1
        .into_iter()
        .map(|f| f.into_iter().map(|p| p.map(|x| x / 1000.0)).collect())
        .collect()
}

/// A MOT file (tab separated): its header, column labels and rows.
pub struct Mot {
    /// The header lines after the first (the file name) and before `endheader`.
    pub header: Vec<String>,
    /// The column labels (the line after `endheader`).
    pub labels: Vec<String>,
    /// The rows of numbers.
    pub rows: Vec<Vec<f64>>,
}

/// The MOT file at `path`.
pub fn read_mot_file(path: &Path) -> Mot {
    let text = read_text(path);
    let mut lines = text.lines().enumerate();
    lines.next();
    let header = lines
        .by_ref()
        .map(|(_, l)| l)
        .take_while(|l| l.trim() != "endheader")
        .map(String::from)
        .collect();
    let (_, labels) = lines
        .next()
        .unwrap_or_else(|| panic!("{}: no labels after endheader", path.display()));
    let labels = labels.split('\t').map(String::from).collect();
    let rows = lines
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(k, l)| l.split('\t').map(|x| number(path, k + 1, x)).collect())
        .collect();
    Mot {
        header,
        labels,
        rows,
    }
}

/// A MOT of the four-DOF benchmark ([`crate::bench()`]): (column labels, rows).
pub fn read_mot(name: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let m = read_mot_file(&crate::bench(name));
    (m.labels, m.rows)
}

/// The numbers of a JSON array (of a reference-vector file).
pub fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// A point force of `external_forces.mot`, per frame.
pub struct PointForce {
    /// Time of each frame (s).
    pub time: Vec<f64>,
    /// The force (N), columns `<name>_vx`, `_vy`, `_vz`.
    pub force: Vec<[f64; 3]>,
    /// Its point of application (m), columns `<name>_px`, `_py`, `_pz`.
    pub point: Vec<[f64; 3]>,
}

/// The point force `name` (e.g. `tip`) of the benchmark's `external_forces.mot`.
pub fn truth_point_force(name: &str) -> PointForce {
    let (labels, rows) = read_mot("external_forces.mot");
    let col = |s: &str| {
        let label = format!("{name}_{s}");
        labels
            .iter()
            .position(|l| *l == label)
            .unwrap_or_else(|| panic!("external_forces.mot: no column {label}"))
    };
    let xyz = |s: [&str; 3]| -> Vec<[f64; 3]> {
        let idx = s.map(col);
        rows.iter().map(|r| idx.map(|i| r[i])).collect()
    };
    PointForce {
        time: rows.iter().map(|r| r[0]).collect(),
        force: xyz(["vx", "vy", "vz"]),
        point: xyz(["px", "py", "pz"]),
    }
}
