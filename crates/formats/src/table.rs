//! Column tables (MOT/STO, CSV): [`Table`].

/// A table of numbers with named columns, stored column-major.
///
/// For MOT/STO and CSV files the first column is usually `time`. `header` keeps the MOT/STO
/// `key=value` lines (`version`, `nRows`, ... as read; writers recompute `nRows`/`nColumns`),
/// `in_degrees` the `inDegrees` key (`None` if absent).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Column names, in file order (including `time`).
    pub labels: Vec<String>,
    /// One vector per column, all of the same length.
    pub columns: Vec<Vec<f64>>,
    /// MOT/STO header `key=value` pairs, in file order (without `inDegrees`).
    pub header: Vec<(String, String)>,
    /// The MOT/STO `inDegrees` key, if present.
    pub in_degrees: Option<bool>,
}

impl Table {
    /// A table from labels and columns; fails if the counts or lengths disagree.
    pub fn new(labels: Vec<String>, columns: Vec<Vec<f64>>) -> Result<Table, crate::FormatError> {
        let t = Table {
            labels,
            columns,
            header: Vec::new(),
            in_degrees: None,
        };
        t.check("table")?;
        Ok(t)
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.len())
    }

    /// Number of columns.
    pub fn n_columns(&self) -> usize {
        self.labels.len()
    }

    /// The column called `name` (first match), if any.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.labels
            .iter()
            .position(|l| l == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// Index of the column called `name`.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == name)
    }

    /// The `time` column (case-insensitive name), if any.
    pub fn time(&self) -> Option<&[f64]> {
        self.labels
            .iter()
            .position(|l| l.eq_ignore_ascii_case("time"))
            .map(|i| self.columns[i].as_slice())
    }

    /// Row `i` as a vector (panics if out of range).
    pub fn row(&self, i: usize) -> Vec<f64> {
        self.columns.iter().map(|c| c[i]).collect()
    }

    /// Appends a column; fails if its length differs from the others.
    pub fn push_column(
        &mut self,
        label: impl Into<String>,
        values: Vec<f64>,
    ) -> Result<(), crate::FormatError> {
        let label = label.into();
        if !self.columns.is_empty() && values.len() != self.n_rows() {
            return Err(crate::FormatError::invalid(
                "table",
                format!(
                    "column {label} has {} rows, the table {}",
                    values.len(),
                    self.n_rows()
                ),
            ));
        }
        self.labels.push(label);
        self.columns.push(values);
        Ok(())
    }

    /// The value of header key `key` (exact match), if present.
    pub fn header_value(&self, key: &str) -> Option<&str> {
        self.header
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Checks that there is one column per label and that all columns have the same length.
    pub fn check(&self, what: &str) -> Result<(), crate::FormatError> {
        if self.labels.len() != self.columns.len() {
            return Err(crate::FormatError::invalid(
                what,
                format!(
                    "{} labels for {} columns",
                    self.labels.len(),
                    self.columns.len()
                ),
            ));
        }
        let n = self.n_rows();
        for (l, c) in self.labels.iter().zip(&self.columns) {
            if c.len() != n {
                return Err(crate::FormatError::invalid(
                    what,
                    format!("column {l} has {} rows, the first column {n}", c.len()),
                ));
            }
        }
        Ok(())
    }
}

/// The check of a text table's `time` column (the first column called `time`, any case)
/// while its rows are read: finite and strictly increasing, else an error naming the line
/// of the row and of the one before.
pub(crate) struct TimeCheck<'a> {
    /// The column index of `time` (None: no check).
    column: Option<usize>,
    source: &'a str,
    /// The time and line of the last row.
    last: Option<(f64, usize)>,
}

impl<'a> TimeCheck<'a> {
    pub(crate) fn new(labels: &[String], source: &'a str) -> TimeCheck<'a> {
        TimeCheck {
            column: labels.iter().position(|l| l.eq_ignore_ascii_case("time")),
            source,
            last: None,
        }
    }

    /// The row just pushed onto `columns`, read from line `line`.
    pub(crate) fn row(
        &mut self,
        columns: &[Vec<f64>],
        line: usize,
    ) -> Result<(), crate::FormatError> {
        let Some(c) = self.column else {
            return Ok(());
        };
        let Some(&t) = columns[c].last() else {
            return Ok(());
        };
        let label = "time";
        if !t.is_finite() {
            return Err(crate::FormatError::text_col(
                self.source,
                line,
                label,
                format!("time {t} is not a finite number (times must be finite and strictly increasing)"),
            ));
        }
        if let Some((before, at)) = self.last {
            if t <= before {
                return Err(crate::FormatError::text_col(
                    self.source,
                    line,
                    label,
                    format!(
                        "time {t} s does not come after {before} s on line {at} (times must be finite and strictly increasing)"
                    ),
                ));
            }
        }
        self.last = Some((t, line));
        Ok(())
    }
}
