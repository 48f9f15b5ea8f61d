//! Reading a model and writing the method's tables (the trial itself is read and mapped onto
//! the model by the `pipeline` crate: `pipeline::load_trial`).
//!
//! * Tables in the layouts of `truth_natural.csv` and `truth_loads.csv`, written whole
//!   (temporary file + rename) with gaps (NaN) as empty fields ([`write_csv`]), and read back
//!   ([`read_kinematics`]).

use anyhow::{bail, Context};
use invdyn::TrialDynamics;
use natcoord::Model;
use pipeline::Kinematics;
use std::io::Write;
use std::path::Path;

/// An error's message alone: the readers' errors already name the file (and the line), and
/// repeat their cause in the message, so the chain is cut to print each fact once.
pub fn flat(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// Reads a model file (JSON); errors name the file and the line.
pub fn read_model(path: &Path) -> anyhow::Result<Model> {
    Model::from_file(path)
        .map_err(flat)
        .context("reading the model")
}

/// Writes a comma-separated table (one header row) whole, refusing to overwrite `inputs`.
/// Non-finite values are written as empty fields.
pub fn write_csv(
    path: &Path,
    header: &[String],
    rows: &[Vec<f64>],
    inputs: &[&Path],
) -> anyhow::Result<()> {
    write_csv_rows(path, header, rows.len(), inputs, |k, row| {
        row.extend(&rows[k])
    })
}

/// One row of a table being formatted: values appended with [`RowWriter::push`] /
/// [`RowWriter::extend`] go straight into the block's text, comma-separated, as the
/// shortest round-trip decimal (NaN as an empty field).
pub struct RowWriter<'a> {
    buf: &'a mut String,
    first: bool,
}

impl RowWriter<'_> {
    /// Appends one value.
    #[inline]
    pub fn push(&mut self, v: f64) {
        if !self.first {
            self.buf.push(',');
        }
        self.first = false;
        formats::number::push_number(self.buf, v);
    }

    /// Appends values in order.
    #[inline]
    pub fn extend(&mut self, vs: &[f64]) {
        for &v in vs {
            self.push(v);
        }
    }
}

/// [`write_csv`] with row k produced by `fill(k, row)` (row empty on entry): blocks of rows
/// are generated and formatted in parallel (rayon) with the shortest round-trip decimal
/// (NaN as an empty field) and written in order, a few blocks at a time into reused
/// buffers ([`formats::blocks`]) — no table of rows and no string of the whole file.
pub fn write_csv_rows<F>(
    path: &Path,
    header: &[String],
    n_rows: usize,
    inputs: &[&Path],
    fill: F,
) -> anyhow::Result<()>
where
    F: Fn(usize, &mut RowWriter) + Sync,
{
    let mut t = TableFile::create(path, header, inputs)?;
    t.append(n_rows, fill)?;
    t.commit()
}

/// A comma-separated table written one block of rows at a time ([`TableFile::append`]) and
/// put in place whole ([`TableFile::commit`], [`formats::AtomicFile`]): what
/// [`write_csv_rows`] writes, in parts.
pub struct TableFile {
    file: formats::AtomicFile,
}

impl TableFile {
    /// The header row into a temporary file beside `path` (refused when `path` is one of
    /// `inputs`).
    pub fn create(path: &Path, header: &[String], inputs: &[&Path]) -> anyhow::Result<Self> {
        let mut file = formats::AtomicFile::create_guarded(path, inputs).map_err(flat)?;
        let head = header.join(",") + "\n";
        file.writer()
            .write_all(head.as_bytes())
            .map_err(|e| write_error(path, e))?;
        Ok(TableFile { file })
    }

    /// `n_rows` more rows, row k (from 0 in this call) produced by `fill(k, row)` and
    /// formatted in parallel as [`write_csv_rows`] does.
    pub fn append<F>(&mut self, n_rows: usize, fill: F) -> anyhow::Result<()>
    where
        F: Fn(usize, &mut RowWriter) + Sync,
    {
        let path = self.file.path().to_path_buf();
        formats::blocks::write_row_blocks(self.file.writer(), n_rows, |k, line| {
            fill(
                k,
                &mut RowWriter {
                    buf: line,
                    first: true,
                },
            );
            line.push('\n');
        })
        .map_err(|e| write_error(&path, e))
    }

    /// Puts the table in place.
    pub fn commit(self) -> anyhow::Result<()> {
        self.file.commit(false).map_err(flat)
    }
}

fn write_error(path: &Path, e: std::io::Error) -> anyhow::Error {
    flat(formats::FormatError::Invalid {
        file: path.display().to_string(),
        message: format!("cannot write: {e}"),
    })
}

/// Row k of the kinematics table of `kin` (time, then per body q, q̇, q̈;
/// [`natcoord::natural_csv_header`]).
pub fn kinematics_row(time: &[f64], kin: &Kinematics, n: usize, k: usize, row: &mut RowWriter) {
    row.push(time[k]);
    for b in 0..n / natcoord::NB {
        let r = k * n + natcoord::NB * b..k * n + natcoord::NB * (b + 1);
        row.extend(&kin.q[r.clone()]);
        row.extend(&kin.qd[r.clone()]);
        row.extend(&kin.qdd[r]);
    }
}

/// Row k of the joint-loads table of `d` (time, then every joint's loads,
/// [`invdyn::loads_header`]; a frame not solved as `width` empty fields).
pub fn loads_row(
    model: &Model,
    time: &[f64],
    d: &TrialDynamics,
    width: usize,
    k: usize,
    row: &mut RowWriter,
) {
    row.push(time[k]);
    match d.frame(k) {
        Some(fd) if fd.status == invdyn::DynStatus::Solved => {
            invdyn::for_each_load(model, fd, |v| row.push(v));
        }
        _ => (0..width).for_each(|_| row.push(f64::NAN)),
    }
}

/// Writes the kinematics table of `kin` (layout of `truth_natural.csv`,
/// [`natcoord::natural_csv_header`]) without building its rows first.
pub fn write_kinematics_csv(
    path: &Path,
    model: &Model,
    time: &[f64],
    kin: &Kinematics,
    inputs: &[&Path],
) -> anyhow::Result<()> {
    let n = model.n_coords();
    let header = natcoord::natural_csv_header(model);
    write_csv_rows(path, &header, time.len(), inputs, |k, row| {
        kinematics_row(time, kin, n, k, row)
    })
}

/// Writes a text file whole (temporary file + rename), refusing to overwrite `inputs`.
pub fn write_text(path: &Path, text: &str, inputs: &[&Path]) -> anyhow::Result<()> {
    write_text_parts(path, &[text], inputs)
}

/// [`write_text`] of the concatenation of `parts`, written one after the other (not joined
/// into one string first).
pub fn write_text_parts(path: &Path, parts: &[&str], inputs: &[&Path]) -> anyhow::Result<()> {
    formats::write_atomic_guarded(path, inputs, |w: &mut (dyn Write + Send)| {
        parts
            .iter()
            .try_for_each(|p| w.write_all(p.as_bytes()))
            .map_err(|e| formats::FormatError::Invalid {
                file: path.display().to_string(),
                message: format!("cannot write: {e}"),
            })
    })
    .map_err(flat)
}

/// Writes the joint-loads table of `d` (layout of `truth_loads.csv`, [`invdyn::loads_header`];
/// a frame not solved as empty fields) without building its rows first.
pub fn write_loads_csv(
    path: &Path,
    model: &Model,
    time: &[f64],
    d: &TrialDynamics,
    inputs: &[&Path],
) -> anyhow::Result<()> {
    let header = invdyn::loads_header(model);
    let width = header.len() - 1;
    let rows = time.len().min(d.len());
    write_csv_rows(path, &header, rows, inputs, |k, row| {
        loads_row(model, time, d, width, k, row)
    })
}

/// Reads a kinematics table in the layout of `truth_natural.csv`: time and frames × n
/// coordinates, velocities and accelerations. Fails naming the file and missing columns.
pub fn read_kinematics(path: &Path, model: &Model) -> anyhow::Result<(Vec<f64>, Kinematics)> {
    let table = formats::csv::read(path)
        .map_err(flat)
        .context("reading the kinematics")?;
    let header = natcoord::natural_csv_header(model);
    let missing: Vec<&str> = header
        .iter()
        .filter(|h| table.column(h).is_none())
        .map(|h| h.as_str())
        .collect();
    if !missing.is_empty() {
        let shown: Vec<&str> = missing.iter().take(12).copied().collect();
        bail!(
            "{}: {} column(s) of the layout of truth_natural.csv are missing: {}{}",
            path.display(),
            missing.len(),
            shown.join(", "),
            if missing.len() > shown.len() {
                ", ..."
            } else {
                ""
            }
        );
    }
    let time = table.column("time").map(|c| c.to_vec()).unwrap_or_default();
    let frames = time.len();
    let n = model.n_coords();
    let mut kin = Kinematics {
        q: vec![0.0; frames * n],
        qd: vec![0.0; frames * n],
        qdd: vec![0.0; frames * n],
    };
    for b in 0..model.bodies().len() {
        for (s, arr) in [(0, &mut kin.q), (1, &mut kin.qd), (2, &mut kin.qdd)] {
            for c in 0..natcoord::NB {
                let name = &header[1 + 3 * natcoord::NB * b + natcoord::NB * s + c];
                let col = table.column(name).unwrap_or_default();
                for k in 0..frames {
                    arr[k * n + natcoord::NB * b + c] = col[k];
                }
            }
        }
    }
    Ok((time, kin))
}
