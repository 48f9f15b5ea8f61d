//! Atomic writes: write to a temporary file in the target directory, then rename.

use crate::FormatError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `path` atomically: `fill` writes into a temporary file created in the same
/// directory, which is flushed and renamed over `path` only if `fill` succeeds. On any error
/// the temporary file is removed and `path` is left untouched; a reader sees the old file
/// or the whole new one, never a part.
///
/// The file is not forced to the disk (no fsync), as OpenSim, NumPy and most tools write
/// theirs: after a power failure the operating system may not have stored it yet. Callers
/// that need the data durable at return use [`write_atomic_synced`] (waiting for the disk
/// cost `kinecon process` ≈ 0.03 s of its ≈ 0.25 s on the project machine).
///
/// This does not know which files are inputs of the run: callers that must not overwrite an
/// input call [`ensure_not_input`] first (or use [`write_atomic_guarded`]).
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<(), FormatError>
where
    F: FnOnce(&mut (dyn Write + Send)) -> Result<(), FormatError>,
{
    write_atomic_with(path, false, fill)
}

/// [`write_atomic`], the file synced to the disk (fsync) before the rename.
pub fn write_atomic_synced<F>(path: &Path, fill: F) -> Result<(), FormatError>
where
    F: FnOnce(&mut (dyn Write + Send)) -> Result<(), FormatError>,
{
    write_atomic_with(path, true, fill)
}

fn write_atomic_with<F>(path: &Path, durable: bool, fill: F) -> Result<(), FormatError>
where
    F: FnOnce(&mut (dyn Write + Send)) -> Result<(), FormatError>,
{
    let mut file = AtomicFile::create(path)?;
    fill(file.writer())?;
    file.commit(durable)
}

/// A file written in parts (a table one block of rows at a time) and put in place whole, as
/// [`write_atomic`] puts a file written at once: the parts go into a temporary file created
/// beside `path`, renamed over it by [`AtomicFile::commit`]; dropped without a commit (an
/// error, a panic), the temporary file is removed and `path` is left as it was.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    tmp: tempfile::TempPath,
    w: std::io::BufWriter<std::fs::File>,
}

impl AtomicFile {
    /// The temporary file beside `path` (not checked against inputs: see
    /// [`AtomicFile::create_guarded`]).
    pub fn create(path: &Path) -> Result<AtomicFile, FormatError> {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = tempfile::Builder::new()
            .prefix(".kinecon-")
            .suffix(".tmp")
            .tempfile_in(&dir)
            .map_err(|e| FormatError::io(path, "cannot create a temporary file beside", e))?;
        let (file, tmp) = tmp.into_parts();
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            w: std::io::BufWriter::new(file),
        })
    }

    /// [`AtomicFile::create`] after [`ensure_not_input`]`(path, inputs)`.
    pub fn create_guarded(path: &Path, inputs: &[&Path]) -> Result<AtomicFile, FormatError> {
        ensure_not_input(path, inputs)?;
        AtomicFile::create(path)
    }

    /// The file it becomes.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where the parts are written (buffered).
    pub fn writer(&mut self) -> &mut (dyn Write + Send) {
        &mut self.w
    }

    /// Flushes the parts (synced to the disk when `durable`) and renames the temporary file
    /// over the target.
    pub fn commit(self, durable: bool) -> Result<(), FormatError> {
        let AtomicFile { path, tmp, w } = self;
        let path = path.as_path();
        let file = w
            .into_inner()
            .map_err(|e| FormatError::io(path, "cannot write", e.into_error()))?;
        if durable {
            file.sync_all()
                .map_err(|e| FormatError::io(path, "cannot write", e))?;
        }
        // The temporary file is created private (0600); an output gets ordinary permissions
        // (0644 before the umask-free rename), or those of the file it replaces.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(path)
                .map(|m| m.permissions().mode() & 0o777)
                .unwrap_or(0o644);
            file.set_permissions(std::fs::Permissions::from_mode(mode))
                .map_err(|e| FormatError::io(path, "cannot set the permissions of", e))?;
        }
        drop(file);
        tmp.persist(path)
            .map_err(|e| FormatError::io(path, "cannot rename the temporary file to", e.error))?;
        Ok(())
    }
}

/// [`write_atomic`] after [`ensure_not_input`]`(path, inputs)`.
pub fn write_atomic_guarded<F>(path: &Path, inputs: &[&Path], fill: F) -> Result<(), FormatError>
where
    F: FnOnce(&mut (dyn Write + Send)) -> Result<(), FormatError>,
{
    ensure_not_input(path, inputs)?;
    write_atomic(path, fill)
}

/// Fails with [`FormatError::WouldOverwriteInput`] if `output` names the same file as one of
/// `inputs` (compared after resolving `.`/`..` and symbolic links; an output that does not
/// exist yet is compared through its canonical parent directory).
pub fn ensure_not_input(output: &Path, inputs: &[&Path]) -> Result<(), FormatError> {
    let out = resolve(output);
    for input in inputs {
        if resolve(input) == out {
            return Err(FormatError::WouldOverwriteInput {
                path: output.to_path_buf(),
            });
        }
    }
    Ok(())
}

fn resolve(p: &Path) -> PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    let parent = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    match (parent.canonicalize(), p.file_name()) {
        (Ok(d), Some(f)) => d.join(f),
        _ => p.to_path_buf(),
    }
}
