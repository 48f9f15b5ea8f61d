//! CSV tables: one header row, comma separated, `time` (usually) first: [`read`], [`parse`],
//! [`write()`]. Empty fields and `NaN` read as NaN; NaN is written as `NaN`. A `time`
//! column (any case) must be finite and strictly increasing: the error names the two lines.

use crate::{FormatError, Table};
use std::path::Path;

/// Reads a CSV table.
pub fn read(path: impl AsRef<Path>) -> Result<Table, FormatError> {
    let path = path.as_ref();
    let text = crate::error::read_text(path)?;
    parse(&text, &path.display().to_string())
}

/// The 1-based line of byte offset `byte` of `text` (the csv crate's own line numbers skip
/// blank lines).
fn line_at(text: &str, byte: u64) -> usize {
    let end = usize::try_from(byte).unwrap_or(usize::MAX).min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

fn csv_err(text: &str, source: &str, e: &::csv::Error) -> FormatError {
    let line = e.position().map_or(1, |p| line_at(text, p.byte()));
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

/// Reads a CSV table and the 1-based line of each data row (for messages about a row).
pub fn read_with_lines(path: impl AsRef<Path>) -> Result<(Table, Vec<usize>), FormatError> {
    let path = path.as_ref();
    let text = crate::error::read_text(path)?;
    parse_with_lines(&text, &path.display().to_string())
}

/// Parses CSV text; `source` names it in errors.
pub fn parse(text: &str, source: &str) -> Result<Table, FormatError> {
    parse_with_lines(text, source).map(|(t, _)| t)
}

/// [`parse`], with the 1-based line of each data row.
pub fn parse_with_lines(text: &str, source: &str) -> Result<(Table, Vec<usize>), FormatError> {
    let mut rdr = ::csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .trim(::csv::Trim::All)
        .from_reader(text.as_bytes());
    let labels: Vec<String> = rdr
        .headers()
        .map_err(|e| csv_err(text, source, &e))?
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
    let mut time = crate::table::TimeCheck::new(&labels, source);
    let mut lines = Vec::new();
    // (byte offset, its 1-based line)
    let mut counted = (0usize, 1usize);
    loop {
        match rdr.read_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(csv_err(text, source, &e)),
        }
        // lines counted from the last row's (blank lines included)
        let byte = rec
            .position()
            .map_or(0, |p| usize::try_from(p.byte()).unwrap_or(usize::MAX))
            .clamp(counted.0, text.len());
        counted.1 += text.as_bytes()[counted.0..byte]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        counted.0 = byte;
        // the record's position may be that of the blank lines before it
        while let Some(&b) = text.as_bytes().get(counted.0) {
            if b != b'\n' && b != b'\r' {
                break;
            }
            counted.1 += usize::from(b == b'\n');
            counted.0 += 1;
        }
        let line = counted.1;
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
        time.row(&columns, line)?;
        lines.push(line);
    }
    let table = Table {
        labels,
        columns,
        header: Vec::new(),
        in_degrees: None,
    };
    Ok((table, lines))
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
