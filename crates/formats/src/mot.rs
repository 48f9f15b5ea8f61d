//! OpenSim MOT and STO tables: [`read`], [`parse`], [`write()`].
//!
//! Layout:
//!
//! ```text
//! <name>                      (first line, unless it already is a key=value line)
//! version=1
//! nRows=1501
//! nColumns=19                 (counts the time column)
//! inDegrees=yes
//! <free text lines>           (kept in Table::header with an empty key)
//! endheader
//! time  col1  col2 ...        (tab separated)
//! 0     1.0   2.0  ...        (tab or blank separated; NaN allowed)
//! ```
//!
//! When `nRows`/`nColumns` are present they must match the data (a truncated file is an
//! error). A `time` column (any case) must be finite and strictly increasing: the error
//! names the two lines. Writers recompute them and write numbers in their shortest exact form.

use crate::{FormatError, Table};
use std::path::Path;

/// Reads a MOT or STO file.
pub fn read(path: impl AsRef<Path>) -> Result<Table, FormatError> {
    let path = path.as_ref();
    let text = crate::error::read_text(path)?;
    parse(&text, &path.display().to_string())
}

fn parse_bool(v: &str) -> Option<bool> {
    match v.trim().to_ascii_lowercase().as_str() {
        "yes" | "true" | "1" => Some(true),
        "no" | "false" | "0" => Some(false),
        _ => None,
    }
}

fn split_row(line: &str) -> Vec<&str> {
    let mut v = Vec::new();
    let r = split_row_into(line, &mut v);
    v[r].to_vec()
}

/// The fields of a row into `v` (reused); returns the range of `v` that holds them.
fn split_row_into<'a>(line: &'a str, v: &mut Vec<&'a str>) -> std::ops::Range<usize> {
    let line = line.trim_end_matches('\r');
    if line.contains('\t') {
        crate::fields::split_tabs_trimmed(line, v);
        // Leading/trailing tabs produce empty edge fields; inner empties stay (gaps).
        let start = v.iter().position(|s| !s.is_empty()).unwrap_or(v.len());
        let end = v
            .iter()
            .rposition(|s| !s.is_empty())
            .map_or(start, |e| e + 1);
        start..end
    } else {
        v.clear();
        v.extend(line.split_whitespace());
        0..v.len()
    }
}

/// Parses MOT/STO text; `source` names it in errors.
pub fn parse(text: &str, source: &str) -> Result<Table, FormatError> {
    let lines: Vec<&str> = text.lines().collect();
    let end = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("endheader"))
        .ok_or_else(|| {
            FormatError::text(
                source,
                lines.len().max(1),
                "no `endheader` line: not an OpenSim MOT/STO file",
            )
        })?;
    let head = Header::parse(&lines[..end], source)?;
    // Column labels: the first non-blank line after endheader.
    let mut idx = end + 1;
    while idx < lines.len() && lines[idx].trim().is_empty() {
        idx += 1;
    }
    let labels = column_labels(lines.get(idx).copied(), idx + 1, source)?;
    if let Some((nc, line)) = head.n_cols_decl {
        if nc != labels.len() {
            return Err(FormatError::text(
                source,
                line,
                format!("nColumns = {nc} but {} column labels", labels.len()),
            ));
        }
    }
    let columns = data_columns(&lines, idx + 1, &labels, source)?;
    if let Some((nr, line)) = head.n_rows_decl {
        if nr != columns[0].len() {
            return Err(FormatError::text(
                source,
                line,
                format!(
                    "nRows = {nr} but {} data rows (truncated file?)",
                    columns[0].len()
                ),
            ));
        }
    }
    Ok(Table {
        labels,
        columns,
        header: head.header,
        in_degrees: head.in_degrees,
    })
}

/// What the lines before `endheader` say.
struct Header {
    /// Free `key=value` pairs and text lines (empty key), in order.
    header: Vec<(String, String)>,
    in_degrees: Option<bool>,
    /// Declared `nRows` and `nColumns` with their line numbers.
    n_rows_decl: Option<(usize, usize)>,
    n_cols_decl: Option<(usize, usize)>,
}

impl Header {
    fn parse(lines: &[&str], source: &str) -> Result<Header, FormatError> {
        let mut h = Header {
            header: Vec::new(),
            in_degrees: None,
            n_rows_decl: None,
            n_cols_decl: None,
        };
        for (i, raw) in lines.iter().enumerate() {
            let line = raw.trim();
            if line.is_empty() {
                continue;
            }
            match line.split_once('=') {
                Some((k, v)) => h.key_value(k.trim(), v.trim(), i + 1, source)?,
                None if i == 0 => {} // the name line
                None => h.header.push((String::new(), line.to_string())),
            }
        }
        Ok(h)
    }

    /// The header line `lineno`, `k=v`.
    fn key_value(
        &mut self,
        k: &str,
        v: &str,
        lineno: usize,
        source: &str,
    ) -> Result<(), FormatError> {
        let count = || -> Result<usize, FormatError> {
            v.parse::<usize>().map_err(|_| {
                FormatError::text_col(source, lineno, k, format!("`{v}` is not a count"))
            })
        };
        if k.eq_ignore_ascii_case("inDegrees") {
            self.in_degrees = Some(parse_bool(v).ok_or_else(|| {
                FormatError::text_col(source, lineno, "inDegrees", format!("`{v}` is not yes/no"))
            })?);
        } else if k.eq_ignore_ascii_case("nRows") || k.eq_ignore_ascii_case("datarows") {
            self.n_rows_decl = Some((count()?, lineno));
        } else if k.eq_ignore_ascii_case("nColumns") || k.eq_ignore_ascii_case("datacolumns") {
            self.n_cols_decl = Some((count()?, lineno));
        } else {
            self.header.push((k.to_string(), v.to_string()));
        }
        Ok(())
    }
}

/// The column labels of line `lineno` (`None`: the file ends before it).
fn column_labels(
    label_line: Option<&str>,
    lineno: usize,
    source: &str,
) -> Result<Vec<String>, FormatError> {
    let label_line = label_line
        .ok_or_else(|| FormatError::text(source, lineno, "file ends before the column labels"))?;
    let labels: Vec<String> = split_row(label_line)
        .iter()
        .map(|s| s.to_string())
        .collect();
    if labels.is_empty() || labels.iter().any(|l| l.is_empty()) {
        return Err(FormatError::text(source, lineno, "empty column label"));
    }
    Ok(labels)
}

/// The data rows from line index `first` on (blank lines skipped), one column a label; an
/// empty field is NaN.
fn data_columns(
    lines: &[&str],
    first: usize,
    labels: &[String],
    source: &str,
) -> Result<Vec<Vec<f64>>, FormatError> {
    let rows_hint = lines.len().saturating_sub(first);
    let mut columns: Vec<Vec<f64>> = vec![Vec::with_capacity(rows_hint); labels.len()];
    let mut buf = Vec::with_capacity(labels.len() + 2);
    let mut time = crate::table::TimeCheck::new(labels, source);
    for (i, line) in lines.iter().enumerate().skip(first) {
        if line.trim().is_empty() {
            continue;
        }
        let r = split_row_into(line, &mut buf);
        let fields = &buf[r];
        if fields.len() != labels.len() {
            return Err(FormatError::text(
                source,
                i + 1,
                format!("{} values, expected {}", fields.len(), labels.len()),
            ));
        }
        for (c, f) in fields.iter().enumerate() {
            let v = if f.is_empty() {
                f64::NAN
            } else {
                crate::number::parse_f64(f).map_err(|_| {
                    FormatError::text_col(
                        source,
                        i + 1,
                        labels[c].clone(),
                        format!("`{f}` is not a number"),
                    )
                })?
            };
            columns[c].push(v);
        }
        time.row(&columns, i + 1)?;
    }
    Ok(columns)
}

/// Writes `table` as an OpenSim MOT/STO file (atomically). The first line is the file name;
/// `version` comes from the header (default 1); `nRows`, `nColumns` are recomputed;
/// `inDegrees` is written when set.
pub fn write(path: impl AsRef<Path>, table: &Table) -> Result<(), FormatError> {
    let path = path.as_ref();
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let text = to_string(table, &name)?;
    crate::write_atomic(path, |w| {
        w.write_all(text.as_bytes())
            .map_err(|e| FormatError::io(path, "cannot write", e))
    })
}

/// The MOT/STO text of `table`; `name` goes on the first line.
pub fn to_string(table: &Table, name: &str) -> Result<String, FormatError> {
    table.check(name)?;
    for l in &table.labels {
        if l.is_empty() || l.contains(['\t', '\n', '\r', ' ']) {
            return Err(FormatError::invalid(
                name,
                format!("column label `{l}` cannot be written (empty or has a blank/tab/newline)"),
            ));
        }
    }
    for (k, v) in &table.header {
        if k.contains(['=', '\n', '\r'])
            || v.contains(['\n', '\r'])
            || (k.is_empty() && (v.contains('=') || v.trim().is_empty()))
            || v.trim().eq_ignore_ascii_case("endheader")
            || k.trim() != k
            || v.trim() != v
        {
            return Err(FormatError::invalid(
                name,
                format!("header entry `{k}={v}` cannot be written"),
            ));
        }
    }
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "{}", if name.is_empty() { "table" } else { name });
    let version = table.header_value("version").unwrap_or("1");
    let _ = writeln!(s, "version={version}");
    let _ = writeln!(s, "nRows={}", table.n_rows());
    let _ = writeln!(s, "nColumns={}", table.n_columns());
    if let Some(d) = table.in_degrees {
        let _ = writeln!(s, "inDegrees={}", if d { "yes" } else { "no" });
    }
    for (k, v) in &table.header {
        if k == "version" {
            continue;
        }
        if k.is_empty() {
            let _ = writeln!(s, "{v}");
        } else {
            let _ = writeln!(s, "{k}={v}");
        }
    }
    s.push_str("endheader\n");
    s.push_str(&table.labels.join("\t"));
    s.push('\n');
    for r in 0..table.n_rows() {
        for (c, col) in table.columns.iter().enumerate() {
            if c > 0 {
                s.push('\t');
            }
            crate::number::push_number_or_nan(&mut s, col[r]);
        }
        s.push('\n');
    }
    Ok(s)
}
