//! Memory and frame budget of a run, checked before the trial is read whole and before any
//! output is written (docs/PERFORMANCE.md, "Long trials"): a trial of more than
//! [`MAX_FRAMES`] frames, or one whose estimated memory ([`process_bytes`]) exceeds what the
//! machine has available ([`available_bytes`]), is refused with both numbers named instead
//! of aborting midway on an allocation.

use natcoord::Model;
use std::path::Path;

/// Most frames `process` accepts (5·10⁶: 13.9 h at 100 Hz). Longer trials are refused up
/// front, whatever the machine's memory.
pub const MAX_FRAMES: usize = 5_000_000;

/// Bytes per frame and natural coordinate a run holds at its peak: the measured, smoothed,
/// corrected and filtered-only coordinates, rates and accelerations, the smoothing's and the
/// projections' scratch and the two inverse dynamics' results (heaptrack of a four-DOF run:
/// 112 B + 28 B per coordinate).
pub const BYTES_PER_COORDINATE: u64 = 140;

/// Bytes per frame and model marker: the file's markers, the model-ordered ones and the
/// corrected ones (3 × 24 B).
pub const BYTES_PER_MARKER: u64 = 72;

/// Bytes per frame whatever the model: the report's per-frame columns, flags, times.
pub const BYTES_PER_FRAME_BASE: u64 = 1_100;

/// Bytes per frame and natural coordinate of a trial processed in blocks
/// ([`crate::process_streamed`]): the measured and the inverse-kinematics coordinates, whole.
pub const STREAMED_BYTES_PER_COORDINATE: u64 = 16;

/// Bytes per frame and model marker of a trial processed in blocks: the file's markers
/// (while it is read) and the model-ordered ones (2 × 24 B).
pub const STREAMED_BYTES_PER_MARKER: u64 = 48;

/// Bytes per frame whatever the model, processed in blocks: the per-frame record (the
/// projections' reports, the inverse dynamics' statuses and residuals), times, flags and the
/// joint coordinates.
pub const STREAMED_BYTES_PER_FRAME_BASE: u64 = 300;

/// Factor on the sum above (allocator slack, vectors grown by doubling).
pub const SAFETY_FACTOR: f64 = 1.25;

/// Environment variable: a memory budget, bytes (suffix `K`, `M` or `G` allowed), used
/// instead of the machine's available memory when it is smaller (a shared machine).
pub const MEMORY_LIMIT_VAR: &str = "KINECON_MEMORY_LIMIT";

/// Why a run is refused up front.
#[derive(Debug, thiserror::Error)]
pub enum BudgetError {
    /// More frames than [`MAX_FRAMES`].
    #[error(
        "{file}: the trial has {frames} frames, more than the {max} kinecon processes \
         (pipeline::MAX_FRAMES); processing would need about {} GB; split the trial",
        gb(*needed)
    )]
    TooManyFrames {
        /// The trial's file.
        file: String,
        /// Its frames.
        frames: usize,
        /// The cap.
        max: usize,
        /// Estimated bytes.
        needed: u64,
    },
    /// The estimated memory exceeds the available memory.
    #[error(
        "{file}: the trial has {frames} frames; {what} needs about {} GB, {} GB are available ({source_of}); split the trial",
        gb(*needed),
        gb(*available)
    )]
    NotEnoughMemory {
        /// The trial's file (or output).
        file: String,
        /// Its frames.
        frames: usize,
        /// `processing` or what else needs the memory.
        what: String,
        /// Estimated bytes.
        needed: u64,
        /// Available bytes.
        available: u64,
        /// Where the available figure comes from.
        source_of: String,
    },
    /// The memory-limit variable does not parse.
    #[error("{MEMORY_LIMIT_VAR}={value}: not a number of bytes (e.g. 2G, 512M)")]
    BadLimit {
        /// Its value.
        value: String,
    },
}

/// Bytes in GB with one decimal (two below 1 GB).
fn gb(bytes: u64) -> String {
    let g = bytes as f64 / 1e9;
    if g < 1.0 {
        format!("{g:.2}")
    } else {
        format!("{g:.1}")
    }
}

/// Estimated peak bytes of `process` on `frames` frames of `model`. Processed whole:
/// frames × (140 B · coordinates + 72 B · markers + 1100 B) × 1.25. In blocks of
/// `block` frames (`Some(block)` when the run would stream a trial longer than a block and
/// keep only its per-frame record, [`crate::ProcessSettings::streaming_block`]) and
/// `frames > block`: frames × (16 B · coordinates + 48 B · markers + 300 B) × 1.25, plus
/// one block processed whole.
pub fn process_bytes(model: &Model, frames: usize, block: Option<usize>) -> u64 {
    let (n, nm) = (model.n_coords() as u64, model.markers().len() as u64);
    let whole = |frames: usize| {
        let per_frame = BYTES_PER_COORDINATE * n + BYTES_PER_MARKER * nm + BYTES_PER_FRAME_BASE;
        (per_frame as f64 * frames as f64 * SAFETY_FACTOR) as u64
    };
    match block {
        Some(b) if frames > b => {
            let per_frame = STREAMED_BYTES_PER_COORDINATE * n
                + STREAMED_BYTES_PER_MARKER * nm
                + STREAMED_BYTES_PER_FRAME_BASE;
            (per_frame as f64 * frames as f64 * SAFETY_FACTOR) as u64 + whole(b)
        }
        _ => whole(frames),
    }
}

/// The memory a run may use, bytes, and where the figure comes from: the smaller of
/// Linux's `MemAvailable` (/proc/meminfo) and [`MEMORY_LIMIT_VAR`]; `None` when neither is
/// known (no check then).
pub fn available_bytes() -> Result<Option<(u64, String)>, BudgetError> {
    let limit = match std::env::var(MEMORY_LIMIT_VAR) {
        Ok(v) => Some(parse_bytes(&v).ok_or(BudgetError::BadLimit { value: v })?),
        Err(_) => None,
    };
    let meminfo = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| mem_available(&t));
    Ok(match (meminfo, limit) {
        (Some(m), Some(l)) if l < m => Some((l, MEMORY_LIMIT_VAR.to_string())),
        (Some(m), _) => Some((m, "MemAvailable in /proc/meminfo".to_string())),
        (None, Some(l)) => Some((l, MEMORY_LIMIT_VAR.to_string())),
        (None, None) => None,
    })
}

/// `MemAvailable` of a /proc/meminfo text, bytes.
fn mem_available(text: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// `123`, `64K`, `512M`, `2G` (powers of 1024; decimals allowed) as bytes.
fn parse_bytes(s: &str) -> Option<u64> {
    let s = s.trim();
    let (num, mult) = match s.chars().last()?.to_ascii_uppercase() {
        'K' => (&s[..s.len() - 1], 1u64 << 10),
        'M' => (&s[..s.len() - 1], 1 << 20),
        'G' => (&s[..s.len() - 1], 1 << 30),
        _ => (s, 1),
    };
    let x: f64 = num.trim().parse().ok()?;
    (x.is_finite() && x >= 0.0).then_some((x * mult as f64) as u64)
}

/// Refuses `frames` frames of `model` (from `file`) when they are more than [`MAX_FRAMES`]
/// or need more memory than `available` (bytes and its source; `None`: not checked).
pub fn check_frames_with(
    model: &Model,
    frames: usize,
    file: &str,
    block: Option<usize>,
    available: Option<(u64, String)>,
) -> Result<(), BudgetError> {
    let needed = process_bytes(model, frames, block);
    if frames > MAX_FRAMES {
        return Err(BudgetError::TooManyFrames {
            file: file.to_string(),
            frames,
            max: MAX_FRAMES,
            needed,
        });
    }
    check_bytes(needed, frames, file, "processing", available)
}

/// Refuses a run needing `needed` bytes when `available` is less.
pub fn check_bytes(
    needed: u64,
    frames: usize,
    file: &str,
    what: &str,
    available: Option<(u64, String)>,
) -> Result<(), BudgetError> {
    match available {
        Some((available, source_of)) if needed > available => Err(BudgetError::NotEnoughMemory {
            file: file.to_string(),
            frames,
            what: what.to_string(),
            needed,
            available,
            source_of,
        }),
        _ => Ok(()),
    }
}

/// [`check_frames_with`] against the machine's available memory ([`available_bytes`]).
pub fn check_frames(
    model: &Model,
    frames: usize,
    file: &str,
    block: Option<usize>,
) -> Result<(), BudgetError> {
    check_frames_with(model, frames, file, block, available_bytes()?)
}

/// The frame count a marker file's header declares, read from its first lines without
/// reading the data (TRC: `NumFrames`); `None` for other formats or a header that does not
/// say (the reader then reports what is wrong).
pub fn declared_frames(path: &Path) -> Option<usize> {
    use std::io::BufRead;
    let is_trc = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("trc"));
    if !is_trc {
        return None;
    }
    let file = std::fs::File::open(path).ok()?;
    let mut lines = std::io::BufReader::new(file).lines();
    let _path_line = lines.next()?.ok()?;
    let keys = lines.next()?.ok()?;
    let values = lines.next()?.ok()?;
    let col = keys.split('\t').position(|k| k.trim() == "NumFrames")?;
    values.split('\t').nth(col)?.trim().parse().ok()
}

/// Checks the frames a marker file declares ([`declared_frames`]) before it is read.
pub fn check_marker_file(
    model: &Model,
    path: &Path,
    block: Option<usize>,
) -> Result<(), BudgetError> {
    match declared_frames(path) {
        Some(frames) => check_frames(model, frames, &path.display().to_string(), block),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn four_dof() -> Model {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../examples/four_dof/model.json"
        );
        Model::from_file(Path::new(path)).expect("the example model")
    }

    #[test]
    fn the_estimate_is_the_documented_formula() {
        let m = four_dof();
        // 48 coordinates, 13 markers: (140·48 + 72·13 + 1100) · 1.25 = 8756 · 1.25 = 10 945 B a frame
        assert_eq!((m.n_coords(), m.markers().len()), (48, 13));
        assert_eq!(process_bytes(&m, 1_000_000, None), 10_945_000_000);
        // in blocks of 32 768: (16·48 + 48·13 + 300) · 1.25 = 2115 B a frame, plus a block
        // processed whole (32 768 × 10 945 B)
        assert_eq!(
            process_bytes(&m, 1_000_000, Some(32_768)),
            2_115_000_000 + 358_645_760
        );
        // a trial no longer than a block is processed whole
        assert_eq!(
            process_bytes(&m, 30_000, Some(32_768)),
            process_bytes(&m, 30_000, None)
        );
    }

    #[test]
    fn refusals_name_frames_memory_and_cap() {
        let m = four_dof();
        let e = check_frames_with(
            &m,
            1_000_000,
            "t.trc",
            None,
            Some((2_000_000_000, "x".into())),
        )
        .expect_err("10.9 GB > 2 GB");
        let s = e.to_string();
        assert!(s.contains("t.trc") && s.contains("1000000 frames"), "{s}");
        assert!(s.contains("about 10.9 GB, 2.0 GB are available"), "{s}");
        assert!(check_frames_with(
            &m,
            1_000_000,
            "t.trc",
            None,
            Some((20_000_000_000, "x".into()))
        )
        .is_ok());
        assert!(check_frames_with(&m, 1_000_000, "t.trc", None, None).is_ok());
        // the same trial in blocks fits in 2.5 GB
        let blocks = Some((2_500_000_000, "x".into()));
        assert!(check_frames_with(&m, 1_000_000, "t.trc", Some(32_768), blocks).is_ok());
        let e = check_frames_with(&m, 10_000_000, "t.trc", Some(32_768), None).expect_err("cap");
        assert!(e.to_string().contains("pipeline::MAX_FRAMES"), "{e}");
    }

    #[test]
    fn meminfo_and_limits_parse() {
        let t = "MemTotal:       24683716 kB\nMemAvailable:   23427808 kB\n";
        assert_eq!(mem_available(t), Some(23_427_808 * 1024));
        assert_eq!(parse_bytes("2G"), Some(2 << 30));
        assert_eq!(parse_bytes("512m"), Some(512 << 20));
        assert_eq!(parse_bytes("1000"), Some(1000));
        assert_eq!(parse_bytes("lots"), None);
    }
}
