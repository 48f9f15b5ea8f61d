//! A bounds-checked walk of the C3D header and parameter section, done before c3dio sees
//! the bytes (c3dio indexes slices directly and can panic or allocate from header values)
//! and used for the parameters c3dio does not expose faithfully (CAL_MATRIX, CHANNEL > 255,
//! raw label bytes).

use crate::FormatError;
use std::collections::HashMap;

/// Byte order / float format of a C3D file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Proc {
    Intel,
    Dec,
    Mips,
}

impl Proc {
    pub(crate) fn u16(self, b: [u8; 2]) -> u16 {
        match self {
            Proc::Intel | Proc::Dec => u16::from_le_bytes(b),
            Proc::Mips => u16::from_be_bytes(b),
        }
    }
    pub(crate) fn i16(self, b: [u8; 2]) -> i16 {
        self.u16(b) as i16
    }
    pub(crate) fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Proc::Intel => f32::from_le_bytes(b),
            Proc::Mips => f32::from_be_bytes(b),
            Proc::Dec => {
                // VAX F-float: words swapped, exponent bias 2 higher than IEEE.
                if b == [0; 4] {
                    0.0
                } else {
                    f32::from_le_bytes([b[2], b[3], b[0], b[1].wrapping_sub(1)])
                }
            }
        }
    }
}

/// One parameter as stored.
#[derive(Debug, Clone)]
pub(crate) struct RawParam {
    pub kind: i8,
    pub dims: Vec<usize>,
    pub data: Vec<u8>,
    /// Byte offset of the parameter record in the file.
    #[allow(dead_code)]
    pub offset: usize,
}

/// Header fields and all parameters, keyed `GROUP:NAME` (upper case).
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    pub proc_: Proc,
    pub n_points: usize,
    pub analog_per_frame: usize,
    pub first_frame: usize,
    pub last_frame: usize,
    pub scale: f32,
    pub data_start: usize,
    pub analog_spf: usize,
    pub rate: f32,
    pub params: HashMap<String, RawParam>,
}

fn err(file: &str, loc: impl Into<String>, msg: impl Into<String>) -> FormatError {
    FormatError::c3d(file, loc, msg)
}

/// Parses the header and the parameter section with explicit bounds checks.
pub(crate) fn parse_layout(bytes: &[u8], file: &str) -> Result<Layout, FormatError> {
    let (ps, proc_) = parameter_block(bytes, file)?;
    let pstart = 512 * (ps - 1);
    let w = |i: usize| proc_.u16([bytes[2 * i], bytes[2 * i + 1]]);
    let n_points = w(1) as usize;
    let analog_per_frame = w(2) as usize;
    let first_frame = w(3) as usize;
    let last_frame = w(4) as usize;
    let scale = proc_.f32([bytes[12], bytes[13], bytes[14], bytes[15]]);
    let data_start = w(8) as usize;
    let analog_spf = w(9) as usize;
    let rate = proc_.f32([bytes[20], bytes[21], bytes[22], bytes[23]]);
    if data_start <= ps {
        return Err(err(
            file,
            "header word 9",
            format!("data section starts at block {data_start}, not after the parameters"),
        ));
    }
    let pend = 512 * (data_start - 1);
    if pend > bytes.len() {
        return Err(err(
            file,
            "header word 9",
            format!(
                "data section should start at byte {pend} but the file has {} bytes (truncated?)",
                bytes.len()
            ),
        ));
    }
    let section = Section {
        sec: &bytes[pstart..pend],
        pstart,
        proc_,
        file,
    };
    let params = section.parameters()?;
    Ok(Layout {
        proc_,
        n_points,
        analog_per_frame,
        first_frame,
        last_frame,
        scale,
        data_start,
        analog_spf,
        rate,
        params,
    })
}

/// The first checks of a C3D file: its length, the magic byte, the parameter section's
/// block (2) and the processor type there.
fn parameter_block(bytes: &[u8], file: &str) -> Result<(usize, Proc), FormatError> {
    if bytes.len() < 1024 {
        return Err(err(
            file,
            "header",
            format!(
                "file has {} bytes, less than a header and a parameter block (truncated or not C3D)",
                bytes.len()
            ),
        ));
    }
    if bytes[1] != 0x50 {
        return Err(err(
            file,
            "byte offset 1",
            format!("magic byte is 0x{:02x}, not 0x50: not a C3D file", bytes[1]),
        ));
    }
    let ps = bytes[0] as usize;
    if ps != 2 {
        return Err(err(
            file,
            "byte offset 0",
            format!("parameter section starts at block {ps}; only block 2 is supported"),
        ));
    }
    let pstart = 512 * (ps - 1);
    let proc_ = match bytes[pstart + 3] {
        0x54 => Proc::Intel,
        0x55 => Proc::Dec,
        0x56 => Proc::Mips,
        b => {
            return Err(err(
                file,
                format!("byte offset {}", pstart + 3),
                format!("unknown processor type 0x{b:02x} (0x54, 0x55 or 0x56 expected)"),
            ))
        }
    };
    Ok((ps, proc_))
}

/// The parameter section `sec`, starting at byte `pstart` of the file.
struct Section<'b> {
    sec: &'b [u8],
    pstart: usize,
    proc_: Proc,
    file: &'b str,
}

impl<'b> Section<'b> {
    /// `n` bytes at offset `a` of the section, an error past its end.
    fn get(&self, a: usize, n: usize) -> Result<&'b [u8], FormatError> {
        self.sec.get(a..a + n).ok_or_else(|| {
            err(
                self.file,
                format!("byte offset {}", self.pstart + a),
                "parameter record runs past the end of the parameter section",
            )
        })
    }

    /// Every parameter, keyed `GROUP:NAME`: the records from offset 4 on, each pointing to
    /// the next, until a record of zero name length or id, a zero or backward pointer, or
    /// the end of the section.
    fn parameters(&self) -> Result<HashMap<String, RawParam>, FormatError> {
        let mut groups: HashMap<i8, String> = HashMap::new();
        let mut pending: Vec<(i8, String, RawParam)> = Vec::new();
        let mut i = 4usize;
        let mut guard = 0usize;
        loop {
            guard += 1;
            if guard > 100_000 {
                return Err(err(self.file, "parameters", "too many parameter records"));
            }
            let Ok(h) = self.get(i, 2) else { break };
            let nlen = (h[0] as i8).unsigned_abs() as usize;
            let id = h[1] as i8;
            if nlen == 0 || id == 0 {
                break;
            }
            let name_bytes = self.get(i + 2, nlen)?;
            // Names are ASCII by the standard; vendors put blanks (and worse) in them.
            let name = String::from_utf8_lossy(name_bytes)
                .trim()
                .to_ascii_uppercase();
            let off_at = i + 2 + nlen;
            let off = self
                .proc_
                .u16(self.get(off_at, 2)?.try_into().unwrap_or([0, 0]))
                as usize;
            if id < 0 {
                groups.insert(-id, name);
            } else {
                let p = self.parameter(i, off_at + 2, &name)?;
                pending.push((id, name, p));
            }
            if off == 0 {
                break;
            }
            let next = off_at + off;
            if next <= i {
                break;
            }
            i = next;
        }
        let mut params = HashMap::new();
        for (gid, name, p) in pending {
            let g = groups.get(&gid).cloned().unwrap_or_else(|| gid.to_string());
            params.insert(format!("{g}:{name}"), p);
        }
        Ok(params)
    }

    /// The parameter `name` of the record at offset `i` whose body (type, dimensions, data)
    /// starts at offset `body`.
    fn parameter(&self, i: usize, body: usize, name: &str) -> Result<RawParam, FormatError> {
        let t = self.get(body, 2)?;
        let kind = t[0] as i8;
        let elem = match kind {
            -1 | 1 => 1usize,
            2 => 2,
            4 => 4,
            _ => {
                return Err(err(
                    self.file,
                    format!("parameter {name} (byte offset {})", self.pstart + body),
                    format!("unknown data type {kind}"),
                ))
            }
        };
        let nd = t[1] as usize;
        let dims: Vec<usize> = self
            .get(body + 2, nd)?
            .iter()
            .map(|&d| d as usize)
            .collect();
        let count = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
        let nbytes = count
            .and_then(|c| c.checked_mul(elem))
            .filter(|&n| n <= self.sec.len());
        let nbytes = nbytes.ok_or_else(|| {
            err(
                self.file,
                format!("parameter {name}"),
                format!("dimensions {dims:?} exceed the parameter section"),
            )
        })?;
        let data = self.get(body + 2 + nd, nbytes)?.to_vec();
        Ok(RawParam {
            kind,
            dims,
            data,
            offset: self.pstart + i,
        })
    }
}

impl Layout {
    pub(crate) fn get(&self, key: &str) -> Option<&RawParam> {
        self.params.get(key)
    }

    /// Numbers of an integer, byte or float parameter.
    pub(crate) fn numbers(&self, key: &str) -> Option<Vec<f64>> {
        let p = self.get(key)?;
        let pr = self.proc_;
        Some(match p.kind {
            1 => p.data.iter().map(|&b| b as f64).collect(),
            2 => p
                .data
                .chunks_exact(2)
                .map(|c| pr.i16([c[0], c[1]]) as f64)
                .collect(),
            4 => p
                .data
                .chunks_exact(4)
                .map(|c| pr.f32([c[0], c[1], c[2], c[3]]) as f64)
                .collect(),
            _ => return None,
        })
    }

    /// First number of a parameter; integers read as unsigned 16-bit when `unsigned`.
    pub(crate) fn number(&self, key: &str, unsigned: bool) -> Option<f64> {
        let p = self.get(key)?;
        if unsigned && p.kind == 2 && p.data.len() >= 2 {
            return Some(self.proc_.u16([p.data[0], p.data[1]]) as f64);
        }
        self.numbers(key)?.first().copied()
    }

    /// Strings of a character parameter (first dimension = string length), as raw bytes with
    /// trailing blanks/NULs removed.
    pub(crate) fn byte_strings(&self, key: &str) -> Option<Vec<Vec<u8>>> {
        let p = self.get(key)?;
        if p.kind != -1 {
            return None;
        }
        let trim = |s: &[u8]| -> Vec<u8> {
            let end = s
                .iter()
                .rposition(|&b| b != b' ' && b != 0)
                .map_or(0, |e| e + 1);
            let start = s[..end].iter().position(|&b| b != b' ').unwrap_or(end);
            s[start..end].to_vec()
        };
        match p.dims.len() {
            0 => Some(vec![trim(&p.data)]),
            1 => Some(vec![trim(&p.data)]),
            _ => {
                let len = p.dims[0];
                if len == 0 {
                    return Some(Vec::new());
                }
                Some(p.data.chunks(len).map(trim).collect())
            }
        }
    }
}
