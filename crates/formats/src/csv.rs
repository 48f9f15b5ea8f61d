//! CSV tables: one header row, comma separated, `time` (usually) first: [`read`], [`parse`],
//! [`write()`]. Empty fields and `NaN` read as NaN; NaN is written as `NaN`.

use crate::{FormatError, Table};
use std::path::Path;

/// Reads a CSV table.
pub fn read(path: impl AsRef<Path>) -> Result<Table, FormatError> {
    let path = path.as_ref();
    let text = crate::error::read_text(path)?;
    parse(&text, &path.display().to_string())
}

fn csv_err(source: &str, e: &::csv::Error) -> FormatError {
    let line = e.position().map_or(1, |p| p.line() as usize);
    match e.kind() {
        ::csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => FormatError::text(
            source,
            line,
            format!("{len} fields, expected {expected_len}"),
        ),
        _ => FormatError::text(source, line, e.to_string()),
    }
}

/// Parses CSV text; `source` names it in errors.
pub fn parse(text: &str, source: &str) -> Result<Table, FormatError> {
    let mut rdr = ::csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .trim(::csv::Trim::All)
        .from_reader(text.as_bytes());
    let labels: Vec<String> = rdr
        .headers()
        .map_err(|e| csv_err(source, &e))?
        .iter()
        .map(|s| s.to_string())
        .collect();
    if labels.is_empty() || labels.iter().all(|l| l.is_empty()) {
        return Err(FormatError::text(source, 1, "no header row"));
    }
    if let Some(i) = labels.iter().position(|l| l.is_empty()) {
        return Err(FormatError::text_col(
            source,
            1,
            format!("#{}", i + 1),
            "empty column label",
        ));
    }
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); labels.len()];
    let mut rec = ::csv::StringRecord::new();
    loop {
        match rdr.read_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(csv_err(source, &e)),
        }
        let line = rec.position().map_or(0, |p| p.line() as usize);
        if rec.len() == 1 && rec.get(0).is_some_and(str::is_empty) && labels.len() > 1 {
            continue; // blank line
        }
        for (c, f) in rec.iter().enumerate() {
            let v = if f.is_empty() {
                f64::NAN
            } else {
                crate::number::parse_f64(f).map_err(|_| {
                    FormatError::text_col(
                        source,
                        line,
                        labels[c].clone(),
                        format!("`{f}` is not a number"),
                    )
                })?
            };
            columns[c].push(v);
        }
    }
    Ok(Table {
        labels,
        columns,
        header: Vec::new(),
        in_degrees: None,
    })
}

/// Writes `table` as CSV (atomically). The MOT header and `in_degrees` are not written.
pub fn write(path: impl AsRef<Path>, table: &Table) -> Result<(), FormatError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let bytes = to_bytes(table, &name)?;
    crate::write_atomic(path, |w| {
        w.write_all(&bytes)
            .map_err(|e| FormatError::io(path, "cannot write", e))
    })
}

/// The CSV bytes of `table`.
pub fn to_bytes(table: &Table, name: &str) -> Result<Vec<u8>, FormatError> {
    table.check(name)?;
    if let Some(l) = table
        .labels
        .iter()
        .find(|l| l.is_empty() || l.trim() != l.as_str())
    {
        return Err(FormatError::invalid(
            name,
            format!("column label `{l}` is empty or blank-padded"),
        ));
    }
    let mut w = ::csv::Writer::from_writer(Vec::new());
    let io = |e: ::csv::Error| FormatError::invalid(name, e.to_string());
    w.write_record(&table.labels).map_err(io)?;
    for r in 0..table.n_rows() {
        w.write_record(table.columns.iter().map(|c| crate::trc::fmt_num(c[r])))
            .map_err(io)?;
    }
    w.into_inner()
        .map_err(|e| FormatError::invalid(name, e.to_string()))
}
