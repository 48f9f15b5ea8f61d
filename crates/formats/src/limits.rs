//! Size limits of the readers: every reader checks the file's size against its limit before
//! reading it whole, so that a wrong path (`/dev/zero`, a disk image) is refused at once
//! instead of filling the memory.

use crate::FormatError;
use std::io::Read;
use std::path::Path;

/// Largest C3D, TRC, MOT/STO or CSV file the readers accept: 4 GiB (a day of 100-marker
/// capture at 100 Hz as TRC text is about 2 GiB).
pub const MAX_DATA_FILE_BYTES: u64 = 4 << 30;

/// Largest JSON or XML file (model, template, settings, OpenSim ExternalLoads) the readers
/// accept: 64 MiB (the largest model or template is a few hundred KiB).
pub const MAX_DOC_FILE_BYTES: u64 = 64 << 20;

/// Largest content read from a file whose size is not known before reading (a device such
/// as `/dev/zero`, a pipe, a process substitution): 256 MiB, or the reader's own limit when
/// smaller. Such a file is read through a bounded reader and refused beyond it.
pub const MAX_STREAM_BYTES: u64 = 256 << 20;

/// The whole content of `path`, refused (naming the file and the limit) when it is larger
/// than `limit` bytes. A regular file's size is taken from its metadata before reading; any
/// other file (a device, a pipe) is read through a bounded reader and refused as soon as it
/// gives more than `limit` or [`MAX_STREAM_BYTES`] bytes, whichever is smaller.
/// `limit_name` names the constant in the message.
pub fn read_limited(path: &Path, limit: u64, limit_name: &str) -> Result<Vec<u8>, FormatError> {
    let file = std::fs::File::open(path).map_err(|e| FormatError::io(path, "cannot read", e))?;
    let meta = file
        .metadata()
        .map_err(|e| FormatError::io(path, "cannot read", e))?;
    let too_large = |what: String, limit: u64, limit_name: &str| {
        FormatError::invalid(
            &path.display().to_string(),
            format!(
                "{what}, more than the {} this reader accepts ({limit_name}); not read",
                human_bytes(limit)
            ),
        )
    };
    if meta.is_file() && meta.len() > limit {
        return Err(too_large(
            format!("the file is {} bytes", meta.len()),
            limit,
            limit_name,
        ));
    }
    let (limit, limit_name) = if !meta.is_file() && MAX_STREAM_BYTES < limit {
        (
            MAX_STREAM_BYTES,
            "formats::MAX_STREAM_BYTES, for a file of unknown size",
        )
    } else {
        (limit, limit_name)
    };
    let mut bytes = Vec::new();
    if meta.is_file() {
        bytes.reserve_exact(usize::try_from(meta.len()).unwrap_or(0));
    }
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| FormatError::io(path, "cannot read", e))?;
    if bytes.len() as u64 > limit {
        return Err(too_large(
            "the file gives more bytes".to_string(),
            limit,
            limit_name,
        ));
    }
    Ok(bytes)
}

/// `4 GiB`, `64 MiB`, or the byte count.
fn human_bytes(n: u64) -> String {
    if n >= 1 << 30 && n % (1 << 30) == 0 {
        format!("{} GiB", n >> 30)
    } else if n >= 1 << 20 && n % (1 << 20) == 0 {
        format!("{} MiB", n >> 20)
    } else {
        format!("{n} bytes")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_over_the_limit_is_refused_naming_file_and_limit() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("big.trc");
        std::fs::write(&p, vec![b'x'; 2048]).expect("write");
        let e = read_limited(&p, 1 << 10, "TEST_LIMIT")
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("big.trc") && e.contains("2048 bytes") && e.contains("TEST_LIMIT"),
            "{e}"
        );
        assert_eq!(
            read_limited(&p, 2048, "L").expect("at the limit").len(),
            2048
        );
    }

    #[cfg(unix)]
    #[test]
    fn an_endless_device_is_refused_after_the_limit() {
        let e = read_limited(Path::new("/dev/zero"), 1 << 20, "TEST_LIMIT")
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("/dev/zero") && e.contains("1 MiB") && e.contains("TEST_LIMIT"),
            "{e}"
        );
    }
}
