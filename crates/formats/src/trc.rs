//! TRC marker files (OpenSim 4 dialect): [`read`], [`parse`], [`write()`].
//!
//! Layout (tab separated):
//!
//! ```text
//! PathFileType  4  (X/Y/Z)  <file name>
//! DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame OrigNumFrames
//! 60.00    60.00      151       41         mm    60.00        1                  151
//! Frame#  Time  M1 <tab><tab> M2 ...
//!               X1 Y1 Z1 X2 Y2 Z2 ...
//! <blank line, optional>
//! 1  0.000  x y z  x y z ...
//! ```
//!
//! The `Time` column is ignored (writers round it); time is rebuilt from `Frame#` and
//! `DataRate` (see [`MarkerTrial::time`]). A gap is an empty field or `NaN`; rows that end
//! early (trailing empty fields stripped by an editor) are padded with gaps. Units `mm`,
//! `m` (and `cm`, converted to mm) are taken from the header. The number of data rows must
//! equal `NumFrames`, so a truncated file is an error. A leading UTF-8 byte-order mark is
//! skipped.

use crate::{FormatError, MarkerTrial, Units};
use rayon::prelude::*;
use std::path::Path;

/// Reads a TRC file.
pub fn read(path: impl AsRef<Path>) -> Result<MarkerTrial, FormatError> {
    let path = path.as_ref();
    let text = crate::error::read_text(path)?;
    parse(&text, &path.display().to_string())
}

fn split_fields(line: &str) -> Vec<&str> {
    let line = line.trim_end_matches(['\r', '\n']);
    if line.contains('\t') {
        line.split('\t').map(str::trim).collect()
    } else {
        line.split_whitespace().collect()
    }
}

/// Parses TRC text; `source` names it in errors.
pub fn parse(text: &str, source: &str) -> Result<MarkerTrial, FormatError> {
    // a UTF-8 byte-order mark (Windows editors write one) is not part of the first line
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines: Vec<&str> = text.lines().collect();
    let header = Header::parse(&lines, source)?;
    let n_frames = header.n_frames;
    // Data rows: everything after line 5 that is not blank, parsed in parallel (blocks of
    // rows); the errors are then taken in line order, as a serial reader would meet them.
    let data: Vec<(usize, &str)> = lines
        .iter()
        .enumerate()
        .skip(5)
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| (i + 1, *l))
        .collect();
    // rows beyond NumFrames are an error at the first of them (after the rows before it)
    let considered = &data[..data.len().min(n_frames)];
    let rows = Rows {
        source,
        header: &header,
    };
    let (mut positions, blocks) = rows.parse_blocks(considered);
    let first_frame = rows.check_in_order(blocks, considered)?;
    positions.truncate(considered.len() * header.n_markers);
    if let Some(&(lineno, _)) = data.get(n_frames) {
        return Err(FormatError::text(
            source,
            lineno,
            format!("more data rows than NumFrames = {n_frames}"),
        ));
    }
    if considered.len() != n_frames {
        return Err(FormatError::text(
            source,
            lines.len().max(1),
            format!(
                "{} data rows but NumFrames = {n_frames} (truncated file?)",
                considered.len()
            ),
        ));
    }
    Ok(MarkerTrial {
        rate_hz: header.rate_hz,
        units: header.units,
        labels: header.labels,
        first_frame: first_frame.unwrap_or(1),
        n_frames,
        positions,
    })
}

/// What the five header lines of a TRC file say.
struct Header {
    rate_hz: f64,
    n_frames: usize,
    n_markers: usize,
    units: Units,
    /// Factor from the file's length unit to `units` (10 for cm to mm, else 1).
    factor: f64,
    labels: Vec<String>,
}

impl Header {
    /// Lines 1–5: `PathFileType`, the header keys and values, `Frame#`/`Time`/marker names,
    /// the axis line.
    fn parse(lines: &[&str], source: &str) -> Result<Header, FormatError> {
        let need = |i: usize, what: &str| -> Result<&str, FormatError> {
            lines.get(i).copied().ok_or_else(|| {
                FormatError::text(source, i + 1, format!("file ends before the {what} line"))
            })
        };
        let l1 = need(0, "PathFileType")?;
        if !l1.trim_start().starts_with("PathFileType") {
            return Err(FormatError::text(
                source,
                1,
                "not a TRC file: the first line does not start with PathFileType",
            ));
        }
        let keys = split_fields(need(1, "header keys")?);
        let vals = split_fields(need(2, "header values")?);
        let values = HeaderValues {
            keys: &keys,
            vals: &vals,
            source,
        };
        let rate_hz = values.number("DataRate")?;
        if rate_hz <= 0.0 {
            return Err(FormatError::text_col(
                source,
                3,
                "DataRate",
                format!("rate {rate_hz} is not positive"),
            ));
        }
        let n_frames = values.count("NumFrames")?;
        let n_markers = values.count("NumMarkers")?;
        let (units, factor) = values.units()?;
        let labels = marker_labels(need(3, "Frame#/Time/marker names")?, source, n_markers)?;
        need(4, "X1 Y1 Z1")?;
        Ok(Header {
            rate_hz,
            n_frames,
            n_markers,
            units,
            factor,
            labels,
        })
    }
}

/// The header keys (line 2) and their values (line 3).
struct HeaderValues<'h> {
    keys: &'h [&'h str],
    vals: &'h [&'h str],
    source: &'h str,
}

impl HeaderValues<'_> {
    /// The non-empty value of `key` (case-insensitive).
    fn get(&self, key: &str) -> Option<&str> {
        self.keys
            .iter()
            .position(|k| k.eq_ignore_ascii_case(key))
            .and_then(|i| self.vals.get(i).copied())
            .filter(|v| !v.is_empty())
    }

    /// The finite number of `key`.
    fn number(&self, key: &str) -> Result<f64, FormatError> {
        let source = self.source;
        let v = self.get(key).ok_or_else(|| {
            FormatError::text_col(source, 3, key, "missing header value".to_string())
        })?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| FormatError::text_col(source, 3, key, format!("`{v}` is not a number")))
    }

    /// The count of `key` (a whole number from 0 to 10⁹).
    fn count(&self, key: &str) -> Result<usize, FormatError> {
        let v = self.number(key)?;
        if v < 0.0 || v.fract() != 0.0 || v > 1e9 {
            return Err(FormatError::text_col(
                self.source,
                3,
                key,
                format!("`{v}` is not a count"),
            ));
        }
        Ok(v as usize)
    }

    /// `Units` and the factor to the unit kept.
    fn units(&self) -> Result<(Units, f64), FormatError> {
        let source = self.source;
        let units_str = self
            .get("Units")
            .ok_or_else(|| FormatError::text_col(source, 3, "Units", "missing header value"))?;
        Units::parse_with_factor(units_str).ok_or_else(|| {
            FormatError::text_col(
                source,
                3,
                "Units",
                format!("unknown length unit `{units_str}` (mm, cm or m expected)"),
            )
        })
    }
}

/// The marker names of line 4 (after `Frame#` and `Time`), `n_markers` of them.
fn marker_labels(l4: &str, source: &str, n_markers: usize) -> Result<Vec<String>, FormatError> {
    let f4 = split_fields(l4);
    if f4.len() < 2 || !f4[0].eq_ignore_ascii_case("Frame#") || !f4[1].eq_ignore_ascii_case("Time")
    {
        return Err(FormatError::text(
            source,
            4,
            "expected `Frame#` and `Time` then the marker names",
        ));
    }
    let labels: Vec<String> = f4[2..]
        .iter()
        .filter(|s| !s.is_empty())
        .map(|s| s.to_string())
        .collect();
    if labels.len() != n_markers {
        return Err(FormatError::text(
            source,
            4,
            format!("{} marker names but NumMarkers = {n_markers}", labels.len()),
        ));
    }
    Ok(labels)
}

/// Rows parsed per parallel task.
const ROWS_PER_TASK: usize = 128;

/// The reader of the data rows of a file with this header.
struct Rows<'h> {
    source: &'h str,
    header: &'h Header,
}

impl Rows<'_> {
    /// Every row of `considered` ((line number, line) pairs), in parallel blocks of
    /// [`ROWS_PER_TASK`]: the positions (one slot a row without markers, so that every block
    /// of rows has its chunk) and each row's result.
    fn parse_blocks(&self, considered: &[(usize, &str)]) -> (Vec<[f64; 3]>, Vec<Vec<RowResult>>) {
        let n_markers = self.header.n_markers;
        // each task writes its rows' positions in place (the zeroed buffer's pages are first
        // touched by the tasks, in parallel; a row with an error may leave its slots partly
        // written, and the whole trial is then an error)
        let per_row = n_markers.max(1);
        let mut positions: Vec<[f64; 3]> = vec![[0.0; 3]; considered.len() * per_row];
        let blocks: Vec<Vec<RowResult>> = considered
            .par_chunks(ROWS_PER_TASK)
            .zip(positions.par_chunks_mut(ROWS_PER_TASK * per_row))
            .map(|(rows, slots)| {
                let mut pos = Vec::with_capacity(n_markers);
                let mut fields = Vec::with_capacity(2 + 3 * n_markers);
                rows.iter()
                    .enumerate()
                    .map(|(r, &(lineno, line))| {
                        pos.clear();
                        let res = self.parse_row(lineno, line, &mut fields, &mut pos);
                        let at = r * per_row;
                        let k = pos.len().min(n_markers);
                        slots[at..at + k].copy_from_slice(&pos[..k]);
                        res
                    })
                    .collect()
            })
            .collect();
        (positions, blocks)
    }

    /// The rows' errors in line order, as a serial reader meets them (a jump of the frame
    /// numbers before an error found later in the same row); the first frame number.
    fn check_in_order(
        &self,
        blocks: Vec<Vec<RowResult>>,
        considered: &[(usize, &str)],
    ) -> Result<Option<usize>, FormatError> {
        let mut first_frame = None;
        let mut prev_frame: Option<usize> = None;
        for (res, rows) in blocks.into_iter().zip(considered.chunks(ROWS_PER_TASK)) {
            for (r, &(lineno, _)) in res.into_iter().zip(rows) {
                let frame = match r {
                    RowResult::Early(e) => return Err(e),
                    RowResult::Ok(f) | RowResult::Late(f, _) => f,
                };
                if let Some(p) = prev_frame {
                    if frame != p + 1 {
                        return Err(FormatError::text_col(
                            self.source,
                            lineno,
                            "Frame#",
                            format!("frame numbers jump from {p} to {frame}"),
                        ));
                    }
                } else {
                    first_frame = Some(frame);
                }
                prev_frame = Some(frame);
                if let RowResult::Late(_, e) = r {
                    return Err(e);
                }
            }
        }
        Ok(first_frame)
    }

    /// One data row (line `lineno`): its fields split into `fields`, its markers' positions
    /// pushed onto `out`.
    fn parse_row<'t>(
        &self,
        lineno: usize,
        line: &'t str,
        fields: &mut Vec<&'t str>,
        out: &mut Vec<[f64; 3]>,
    ) -> RowResult {
        let (source, n_markers) = (self.source, self.header.n_markers);
        crate::fields::split_tabs_trimmed(line.trim_end_matches('\r'), fields);
        if fields.len() == 1 {
            fields.clear();
            fields.extend(line.split_whitespace());
        }
        let fields = &fields[..];
        // Allow trailing empty fields only.
        if fields.len() > 2 + 3 * n_markers
            && fields[2 + 3 * n_markers..].iter().any(|f| !f.is_empty())
        {
            return RowResult::Early(FormatError::text(
                source,
                lineno,
                format!(
                    "{} fields, expected {} (Frame#, Time, 3 x {n_markers} markers)",
                    fields.len(),
                    2 + 3 * n_markers
                ),
            ));
        }
        let fr = fields[0];
        let Some(frame) = crate::number::parse_f64(fr)
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0 && v.fract() == 0.0 && *v < 1e12)
            .map(|v| v as usize)
        else {
            return RowResult::Early(FormatError::text_col(
                source,
                lineno,
                "Frame#",
                format!("`{fr}` is not a frame number"),
            ));
        };
        if fields.len() < 2 {
            return RowResult::Late(
                frame,
                FormatError::text_col(source, lineno, "Time", "missing"),
            );
        }
        for (m, label) in self.header.labels.iter().enumerate() {
            match self.marker(lineno, fields, m, label) {
                Ok(p) => out.push(p),
                Err(e) => return RowResult::Late(frame, e),
            }
        }
        RowResult::Ok(frame)
    }

    /// Marker m's position from its three fields (a gap if any is empty).
    fn marker(
        &self,
        lineno: usize,
        fields: &[&str],
        m: usize,
        label: &str,
    ) -> Result<[f64; 3], FormatError> {
        let mut p = [f64::NAN; 3];
        for (c, axis) in ["X", "Y", "Z"].iter().enumerate() {
            let f = fields.get(2 + 3 * m + c).copied().unwrap_or("");
            if f.is_empty() {
                continue;
            }
            let col = || format!("{label} {axis}");
            let Ok(v) = crate::number::parse_f64(f) else {
                return Err(FormatError::text_col(
                    self.source,
                    lineno,
                    col(),
                    format!("`{f}` is not a number"),
                ));
            };
            if v.is_infinite() {
                return Err(FormatError::text_col(
                    self.source,
                    lineno,
                    col(),
                    "infinite coordinate",
                ));
            }
            p[c] = v * self.header.factor;
        }
        // A marker is either present or not: a partly empty triplet is a gap.
        if p.iter().any(|v| v.is_nan()) {
            p = [f64::NAN; 3];
        }
        Ok(p)
    }
}

/// What parsing one data row found: its frame number, or an error met before the frame
/// number was known (`Early`) or after it (`Late`, with the frame number: a jump in the
/// frame numbers is reported first, as a serial reader would).
enum RowResult {
    Ok(usize),
    Early(FormatError),
    Late(usize, FormatError),
}

/// Writes `trial` as an OpenSim 4 TRC file (atomically; see [`crate::write_atomic`]).
/// Coordinates are written in the shortest form that reads back to the same `f64`; gaps as
/// empty fields; `Time` with 6 decimals from [`MarkerTrial::time`].
pub fn write(path: impl AsRef<Path>, trial: &MarkerTrial) -> Result<(), FormatError> {
    let path = path.as_ref();
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let header = header(trial, &name)?;
    crate::write_atomic(path, |w| {
        w.write_all(header.as_bytes())
            .and_then(|_| write_rows(w, trial))
            .map_err(|e| FormatError::io(path, "cannot write", e))
    })
}

/// The TRC text of `trial`; `name` goes on the first line.
pub fn to_string(trial: &MarkerTrial, name: &str) -> Result<String, FormatError> {
    let mut out = header(trial, name)?.into_bytes();
    write_rows(&mut out, trial).map_err(|e| FormatError::invalid(name, e.to_string()))?;
    String::from_utf8(out).map_err(|e| FormatError::invalid(name, e.to_string()))
}

/// The data rows, formatted in parallel blocks ([`crate::blocks`]).
fn write_rows(w: &mut (dyn std::io::Write + Send), trial: &MarkerTrial) -> std::io::Result<()> {
    let m = trial.labels.len();
    crate::blocks::write_row_blocks(w, trial.n_frames, |k, b| {
        use std::fmt::Write as _;
        let _ = write!(b, "{}\t{:.6}", trial.first_frame + k, trial.time(k));
        for j in 0..m {
            let p = trial.get(k, j);
            if p.iter().any(|v| v.is_nan()) {
                b.push_str("\t\t\t");
            } else {
                for v in p {
                    b.push('\t');
                    crate::number::push_number(b, v);
                }
            }
        }
        b.push('\n');
    })
}

/// The header lines of `trial` (checked: marker names that TRC can hold, no infinite
/// coordinate).
fn header(trial: &MarkerTrial, name: &str) -> Result<String, FormatError> {
    trial.check(name)?;
    check_finite(trial, name)?;
    header_text(trial, name)
}

/// No infinite coordinate in `trial` (NaN is a gap).
fn check_finite(trial: &MarkerTrial, name: &str) -> Result<(), FormatError> {
    if trial.positions.iter().flatten().any(|v| v.is_infinite()) {
        return Err(FormatError::invalid(name, "infinite coordinate"));
    }
    Ok(())
}

/// A TRC file written one block of frames at a time ([`TrcWriter::append`]) and put in place
/// whole ([`TrcWriter::commit`]; see [`crate::AtomicFile`]): the text [`write()`] gives the
/// blocks joined.
#[derive(Debug)]
pub struct TrcWriter {
    file: crate::AtomicFile,
    labels: Vec<String>,
    frames: usize,
    first_frame: usize,
    next_frame: usize,
    name: String,
}

impl TrcWriter {
    /// The header of `head` — its labels, rate, units, first frame and `n_frames` (the
    /// whole file's; its positions are not read) — into a temporary file beside `path`,
    /// refused when `path` is one of `inputs`.
    pub fn create(
        path: impl AsRef<Path>,
        head: &MarkerTrial,
        inputs: &[&Path],
    ) -> Result<TrcWriter, FormatError> {
        let path = path.as_ref();
        let name = path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let text = header_text(head, &name)?;
        let mut file = crate::AtomicFile::create_guarded(path, inputs)?;
        file.writer()
            .write_all(text.as_bytes())
            .map_err(|e| FormatError::io(path, "cannot write", e))?;
        Ok(TrcWriter {
            file,
            labels: head.labels.clone(),
            frames: head.n_frames,
            first_frame: head.first_frame,
            next_frame: head.first_frame,
            name,
        })
    }

    /// The rows of `block`: the next frames (its `first_frame` follows the last row written,
    /// its labels are the header's).
    pub fn append(&mut self, block: &MarkerTrial) -> Result<(), FormatError> {
        block.check(&self.name)?;
        check_finite(block, &self.name)?;
        if block.labels != self.labels || block.first_frame != self.next_frame {
            return Err(FormatError::invalid(
                &self.name,
                format!(
                    "a block of frames from {} with {} markers does not follow frame {} of \
                     the {} markers written",
                    block.first_frame,
                    block.labels.len(),
                    self.next_frame,
                    self.labels.len()
                ),
            ));
        }
        let path = self.file.path().to_path_buf();
        write_rows(self.file.writer(), block)
            .map_err(|e| FormatError::io(&path, "cannot write", e))?;
        self.next_frame += block.n_frames;
        Ok(())
    }

    /// Puts the file in place; refused when fewer or more frames were written than the
    /// header declares.
    pub fn commit(self) -> Result<(), FormatError> {
        let written = self.next_frame - self.first_frame;
        if written != self.frames {
            return Err(FormatError::invalid(
                &self.name,
                format!(
                    "{written} frames written, the header declares {}",
                    self.frames
                ),
            ));
        }
        self.file.commit(false)
    }
}

/// The header lines of `trial` from its labels, rate, units, first frame and frame count
/// (checked: a positive rate, marker names that TRC can hold).
fn header_text(trial: &MarkerTrial, name: &str) -> Result<String, FormatError> {
    if !(trial.rate_hz.is_finite() && trial.rate_hz > 0.0) {
        return Err(FormatError::invalid(
            name,
            format!("rate {} Hz is not a positive number", trial.rate_hz),
        ));
    }
    for l in &trial.labels {
        if l.is_empty() || l.contains(['\t', '\n', '\r']) || l.trim() != l {
            return Err(FormatError::invalid(
                name,
                format!("marker name `{l}` cannot be written to TRC (empty, blank-padded or has a tab/newline)"),
            ));
        }
    }
    let m = trial.labels.len();
    let n = trial.n_frames;
    let mut s = String::with_capacity(256 + 16 * m);
    use std::fmt::Write as _;
    let r = fmt_num(trial.rate_hz);
    let _ = writeln!(s, "PathFileType\t4\t(X/Y/Z)\t{name}");
    let _ = writeln!(
        s,
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames"
    );
    let _ = writeln!(
        s,
        "{r}\t{r}\t{n}\t{m}\t{}\t{r}\t{}\t{n}",
        trial.units.as_str(),
        trial.first_frame
    );
    s.push_str("Frame#\tTime");
    for l in &trial.labels {
        let _ = write!(s, "\t{l}\t\t");
    }
    s.push('\n');
    s.push('\t');
    for j in 1..=m {
        let _ = write!(s, "\tX{j}\tY{j}\tZ{j}");
    }
    s.push_str("\n\n");
    Ok(s)
}

/// Shortest representation that parses back to the same value (`-0` written as `0`).
/// NaN is written as `NaN` (the MOT and CSV writers' missing value).
pub(crate) fn fmt_num(v: f64) -> String {
    let mut s = String::new();
    crate::number::push_number_or_nan(&mut s, v);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A TRC text of `rows` frames of one marker `M` (frame numbers from 1, 100 Hz, mm).
    fn text(rows: usize, num_frames: usize) -> Vec<String> {
        let mut t = vec![
            "PathFileType\t4\t(X/Y/Z)\tt.trc".to_string(),
            "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits".to_string(),
            format!("100\t100\t{num_frames}\t1\tmm"),
            "Frame#\tTime\tM".to_string(),
            "\t\tX1\tY1\tZ1".to_string(),
        ];
        for k in 0..rows {
            t.push(format!("{}\t{}\t{}\t2\t3", k + 1, k as f64 * 0.01, k));
        }
        t
    }

    fn error_of(lines: &[String]) -> String {
        parse(&lines.join("\n"), "t.trc")
            .expect_err("an error")
            .to_string()
    }

    #[test]
    fn rows_parse_in_parallel_blocks_and_read_back_in_order() {
        let t = parse(&text(1000, 1000).join("\n"), "t.trc").expect("parsed");
        assert_eq!(t.n_frames, 1000);
        assert_eq!(t.first_frame, 1);
        for (k, p) in t.positions.iter().enumerate() {
            assert_eq!(*p, [k as f64, 2.0, 3.0]); // in the file's units
        }
    }

    #[test]
    fn a_trial_without_markers_still_checks_every_frame_number() {
        let mut t = vec![
            "PathFileType\t4\t(X/Y/Z)\tt.trc".to_string(),
            "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits".to_string(),
            "100\t100\t300\t0\tmm".to_string(),
            "Frame#\tTime".to_string(),
            "\t".to_string(),
        ];
        for k in 0..300 {
            t.push(format!("{}\t{}", k + 1, k as f64 * 0.01));
        }
        let ok = parse(&t.join("\n"), "t.trc").expect("parsed");
        assert_eq!((ok.n_frames, ok.positions.len()), (300, 0));
        // a jump in the third block of rows
        t[5 + 290] = "999\t2.9".into();
        let e = error_of(&t);
        assert!(e.contains("from 290 to 999"), "{e}");
    }

    #[test]
    fn errors_come_in_line_order_across_blocks() {
        // a bad value on line 306 (row 301, the third block) and one on line 456
        let mut t = text(1000, 1000);
        t[305] = "301\t3\tx\t2\t3".into();
        t[455] = "451\t4.5\ty\t2\t3".into();
        let e = error_of(&t);
        assert!(
            e.contains("t.trc") && e.contains("306") && e.contains("`x`"),
            "{e}"
        );
        // a frame-number jump before a bad value in the same block is reported first
        let mut t = text(1000, 1000);
        t[200] = "999\t1.95\t5\t2\t3".into();
        t[201] = "197\t1.96\tz\t2\t3".into();
        let e = error_of(&t);
        assert!(
            e.contains("201") && e.contains("jump from 195 to 999"),
            "{e}"
        );
        // a row that names a jumped frame and holds a bad value: the jump comes first
        let mut t = text(300, 300);
        t[250] = "7\t2.45\tw\t2\t3".into();
        let e = error_of(&t);
        assert!(e.contains("251") && e.contains("jump"), "{e}");
    }

    #[test]
    fn rows_beyond_num_frames_and_missing_rows_are_named() {
        let e = error_of(&text(300, 200));
        assert!(
            e.contains("206") && e.contains("more data rows than NumFrames = 200"),
            "{e}"
        );
        // a malformed row before the extra ones is met first
        let mut t = text(300, 200);
        t[100] = "96\t0.95\tbad\t2\t3".into();
        let e = error_of(&t);
        assert!(e.contains("101") && e.contains("`bad`"), "{e}");
        let e = error_of(&text(150, 200));
        assert!(e.contains("150 data rows but NumFrames = 200"), "{e}");
    }
}
