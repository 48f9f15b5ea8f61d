//! An output folder written as one consistent set (docs/ARCHITECTURE.md, "Output sets").
//!
//! A command that writes a folder (`process`, `invdyn`, `synth`, `simulate`, `convert`,
//! `demo`, `gait`) writes it through an [`OutputSet`]:
//!
//! 1. [`OutputSet::begin`] checks the target before anything is written: it is not a regular
//!    file, it is none of the inputs and holds none of them (the folder is replaced as a
//!    whole), and, when it exists and is not empty, it is a kinecon set (it holds the marker
//!    file [`MARKER`]) — a user's folder is never deleted. It then takes the lock
//!    `<parent>/.<name>.kinecon-lock` (the holder's pid and start time), removes the
//!    leftovers of killed runs (staging folders of this target, `.kinecon-*.tmp` files in
//!    it) with a note on standard error, and creates a fresh staging folder
//!    `<parent>/.<name>.kinecon-staging-<pid>`.
//! 2. The command writes every file into the staging folder ([`OutputSet::path`]).
//! 3. [`OutputSet::commit`] writes the marker (command, time, files), syncs every file and
//!    the folders to the disk, and puts the staging folder in place of the target; the
//!    previous set is removed after. On Linux the two folders are exchanged in one step
//!    (`renameat2(RENAME_EXCHANGE)`), so a reader sees the old set or the new one, never a
//!    mixture and never no set. Elsewhere (or on a file system without the exchange) the
//!    old set is renamed aside (`.<name>.kinecon-old-<pid>`) and the new one renamed in: in
//!    the instant between the two renames the target does not exist.
//!
//! Dropped without a commit (an error, a refusal), the set removes its staging folder and
//! releases the lock: the target is left exactly as it was.
//!
//! A lock is stale when its pid no longer runs (Linux: no `/proc/<pid>`; other Unix systems:
//! `kill -0 <pid>` fails). Where neither is available every lock counts as live, and the
//! error names the lock file to remove by hand.

use anyhow::{bail, Context};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The marker file a committed set holds at its root: the command, the time and the files.
pub const MARKER: &str = ".kinecon-set.json";

/// An output folder being written as one set: see the [module documentation](self).
#[derive(Debug)]
pub struct OutputSet {
    /// The target folder, as given.
    target: PathBuf,
    /// The target folder, absolute (symbolic links of an existing one resolved).
    target_abs: PathBuf,
    /// The staging folder the files are written into.
    staging: PathBuf,
    /// The lock file.
    lock: PathBuf,
    /// The command writing the set.
    command: String,
    /// When the run started, seconds since 1970 (UTC).
    started: u64,
    /// Set once the staging folder is in place.
    committed: bool,
}

impl OutputSet {
    /// Checks `out` against the `inputs`, takes the lock, removes leftovers of killed runs
    /// and creates a fresh staging folder. Nothing is written into `out` before
    /// [`OutputSet::commit`].
    pub fn begin(command: &str, out: &Path, inputs: &[&Path]) -> anyhow::Result<OutputSet> {
        let target_abs = absolute_target(out)?;
        check_inputs(out, &target_abs, inputs)?;
        let (parent, name) = split(&target_abs)?;
        let lock = parent.join(format!(".{name}.kinecon-lock"));
        let started = unix_now();
        take_lock(&lock, &target_abs, started)?;
        let set = OutputSet {
            target: out.to_path_buf(),
            staging: parent.join(format!(".{name}.kinecon-staging-{}", std::process::id())),
            target_abs,
            lock,
            command: command.to_string(),
            started,
            committed: false,
        };
        // the lock is ours from here: `Drop` releases it on every error below
        set.remove_leftovers(&parent, &name)?;
        check_replaceable(out, &set.target_abs)?;
        std::fs::create_dir(&set.staging).with_context(|| {
            format!("cannot create the staging folder {}", set.staging.display())
        })?;
        Ok(set)
    }

    /// The staging folder the set is written into.
    pub fn dir(&self) -> &Path {
        &self.staging
    }

    /// The target folder, as given to [`OutputSet::begin`].
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// `rel` inside the staging folder.
    pub fn path(&self, rel: impl AsRef<Path>) -> PathBuf {
        self.staging.join(rel)
    }

    /// Where a file written at `staged` (inside the staging folder) is once committed,
    /// named through the target as given; other paths are returned as they are.
    pub fn published(&self, staged: &Path) -> PathBuf {
        publish(staged, &self.staging, &self.target)
    }

    /// Writes the marker, syncs the set to the disk and puts it in place of the target
    /// (the previous set removed), then releases the lock.
    pub fn commit(mut self) -> anyhow::Result<()> {
        let files = list_files(&self.staging)?;
        self.write_marker(&files)?;
        for f in &files {
            sync_path(&self.staging.join(f))?;
        }
        sync_dirs(&self.staging)?;
        self.swap_in()?;
        self.committed = true;
        if let Some(parent) = self.target_abs.parent() {
            // best effort: the rename is durable once the parent is on the disk
            let _ = sync_path(parent);
        }
        Ok(())
    }

    fn write_marker(&self, files: &[String]) -> anyhow::Result<()> {
        let marker = serde_json::json!({
            "kinecon": {"version": env!("CARGO_PKG_VERSION"), "command": self.command},
            "started_unix_s": self.started,
            "started_utc": utc(self.started),
            "committed_utc": utc(unix_now()),
            "files": files,
        });
        let text = serde_json::to_string_pretty(&marker)? + "\n";
        let p = self.staging.join(MARKER);
        let mut f =
            std::fs::File::create(&p).with_context(|| format!("cannot create {}", p.display()))?;
        f.write_all(text.as_bytes())
            .and_then(|_| f.sync_all())
            .with_context(|| format!("cannot write {}", p.display()))
    }

    /// Staging in place of the target; the previous set (if any) removed.
    fn swap_in(&self) -> anyhow::Result<()> {
        let (staging, target) = (&self.staging, &self.target_abs);
        let exists = std::fs::symlink_metadata(target).is_ok();
        if !exists {
            return std::fs::rename(staging, target).with_context(|| {
                format!(
                    "cannot rename {} to {}",
                    staging.display(),
                    target.display()
                )
            });
        }
        if exchange(staging, target)? {
            // the previous set is now at the staging path
            if let Err(e) = std::fs::remove_dir_all(staging) {
                eprintln!(
                    "note: the previous set, now {}, could not be removed: {e}",
                    staging.display()
                );
            }
            return Ok(());
        }
        let (parent, name) = split(target)?;
        let old = parent.join(format!(".{name}.kinecon-old-{}", std::process::id()));
        std::fs::rename(target, &old).with_context(|| {
            format!("cannot rename the previous set {} aside", target.display())
        })?;
        if let Err(e) = std::fs::rename(staging, target) {
            // put the previous set back
            let _ = std::fs::rename(&old, target);
            return Err(e).with_context(|| {
                format!(
                    "cannot rename {} to {}",
                    staging.display(),
                    target.display()
                )
            });
        }
        if let Err(e) = std::fs::remove_dir_all(&old) {
            eprintln!(
                "note: the previous set, now {}, could not be removed: {e}",
                old.display()
            );
        }
        Ok(())
    }

    /// Removes the staging and previous-set folders of killed runs on this target, and
    /// `.kinecon-*.tmp` files left in it, each with a note.
    fn remove_leftovers(&self, parent: &Path, name: &str) -> anyhow::Result<()> {
        let prefixes = [
            format!(".{name}.kinecon-staging-"),
            format!(".{name}.kinecon-old-"),
            format!(".{name}.kinecon-lock.stale-"),
            format!(".{name}.kinecon-lock-new-"),
        ];
        let entries = std::fs::read_dir(parent)
            .with_context(|| format!("cannot list {}", parent.display()))?;
        for e in entries.flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            if prefixes.iter().any(|p| n.starts_with(p.as_str())) {
                let p = e.path();
                remove_any(&p)?;
                eprintln!(
                    "note: removed {}, left by a kinecon run that did not finish",
                    p.display()
                );
            }
        }
        if self.target_abs.is_dir() {
            for p in tmp_files(&self.target_abs)? {
                remove_any(&p)?;
                eprintln!(
                    "note: removed {}, a temporary file left by a kinecon run that did not finish",
                    p.display()
                );
            }
        }
        Ok(())
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
        let _ = std::fs::remove_file(&self.lock);
    }
}

/// `staged` (inside `staging`) named through `target`; other paths as they are.
pub fn publish(staged: &Path, staging: &Path, target: &Path) -> PathBuf {
    match staged.strip_prefix(staging) {
        Ok(rel) if rel.as_os_str().is_empty() => target.to_path_buf(),
        Ok(rel) => target.join(rel),
        Err(_) => staged.to_path_buf(),
    }
}

/// The target, absolute: an existing folder through its canonical path, a new one through
/// its parent's (created if needed).
fn absolute_target(out: &Path) -> anyhow::Result<PathBuf> {
    if let Ok(m) = std::fs::metadata(out) {
        if !m.is_dir() {
            bail!(
                "--out {}: is a file, not a folder; give a folder for the outputs",
                out.display()
            );
        }
        return out
            .canonicalize()
            .with_context(|| format!("--out {}: cannot resolve the path", out.display()));
    }
    if std::fs::symlink_metadata(out).is_ok() {
        bail!(
            "--out {}: is a symbolic link to nothing; give a folder for the outputs",
            out.display()
        );
    }
    let name = out
        .file_name()
        .filter(|n| !n.is_empty())
        .with_context(|| format!("--out {}: not a folder name", out.display()))?;
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)
        .with_context(|| format!("cannot create the folder {}", parent.display()))?;
    let parent = parent
        .canonicalize()
        .with_context(|| format!("--out {}: cannot resolve the path", out.display()))?;
    Ok(parent.join(name))
}

/// The target's parent and its name.
fn split(target: &Path) -> anyhow::Result<(PathBuf, String)> {
    match (target.parent(), target.file_name()) {
        (Some(p), Some(n)) => Ok((p.to_path_buf(), n.to_string_lossy().to_string())),
        _ => bail!(
            "--out {}: the root folder cannot be an output folder",
            target.display()
        ),
    }
}

/// Refuses a target that is an input or holds one.
fn check_inputs(out: &Path, target: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    for input in inputs {
        let abs = input
            .canonicalize()
            .or_else(|_| std::path::absolute(input))
            .unwrap_or_else(|_| input.to_path_buf());
        if abs == target {
            bail!(
                "--out {}: is the input {}; refusing to replace an input",
                out.display(),
                input.display()
            );
        }
        if abs.starts_with(target) {
            bail!(
                "the input {} lies inside --out {}, which is replaced as a whole: refusing to \
                 overwrite an input; give another output folder",
                input.display(),
                out.display()
            );
        }
    }
    Ok(())
}

/// Refuses an existing non-empty target that is not a kinecon set.
fn check_replaceable(out: &Path, target: &Path) -> anyhow::Result<()> {
    let Ok(entries) = std::fs::read_dir(target) else {
        return Ok(());
    };
    let mut names: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    if names.is_empty() || names.iter().any(|n| n == MARKER) {
        return Ok(());
    }
    names.sort();
    let shown: Vec<&str> = names.iter().take(5).map(|s| s.as_str()).collect();
    bail!(
        "--out {}: the folder holds files no kinecon run wrote as a set ({}{}; no {MARKER}): \
         refusing to replace it; give a new or empty folder",
        out.display(),
        shown.join(", "),
        if names.len() > shown.len() {
            ", ..."
        } else {
            ""
        }
    )
}

/// Takes the lock file, removing a stale one (its pid no longer runs) with a note.
fn take_lock(lock: &Path, target: &Path, started: u64) -> anyhow::Result<()> {
    let me = std::process::id();
    let content = format!("{me} {started} {}\n", utc(started));
    let mut unreadable = None;
    for _ in 0..8 {
        if create_with(lock, &content)? {
            return Ok(());
        }
        let (pid, text) = read_lock(lock);
        let Some(pid) = pid else {
            // removed meanwhile, or (a file system without hard links) still being written
            unreadable = std::fs::symlink_metadata(lock).is_ok().then_some(text);
            std::thread::sleep(std::time::Duration::from_millis(25));
            continue;
        };
        unreadable = None;
        if pid != me && alive(pid) {
            let since = text.split_whitespace().nth(2).unwrap_or("?").to_string();
            bail!(
                "another kinecon run (pid {pid}, started {since}) is writing {}; its lock \
                 is {} (remove it only if no such run is going)",
                target.display(),
                lock.display()
            );
        }
        // stale: taken aside first, so that two runs cannot both remove a fresh lock
        let aside = lock.with_file_name(format!(
            "{}.stale-{me}",
            lock.file_name().unwrap_or_default().to_string_lossy()
        ));
        if std::fs::rename(lock, &aside).is_err() {
            continue;
        }
        let (again, _) = read_lock(&aside);
        if again != Some(pid) {
            // another run's fresh lock: put it back and look again
            let _ = std::fs::hard_link(&aside, lock);
            let _ = std::fs::remove_file(&aside);
            continue;
        }
        let _ = std::fs::remove_file(&aside);
        eprintln!(
            "note: removed the stale lock {} (pid {pid} no longer runs)",
            lock.display()
        );
    }
    if let Some(text) = unreadable {
        bail!(
            "the lock {} of {} names no process id (it holds {:?}): remove it if no kinecon \
             run is writing the folder",
            lock.display(),
            target.display(),
            text.chars().take(60).collect::<String>()
        );
    }
    bail!(
        "cannot take the lock {} of {} (it keeps changing: another kinecon run?)",
        lock.display(),
        target.display()
    )
}

/// Creates `path` holding `content` if it does not exist (the content is complete the
/// moment the file appears: written aside, then linked); false if it exists.
fn create_with(path: &Path, content: &str) -> anyhow::Result<bool> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    // `.NAME.kinecon-lock-new-*.tmp`: a leftover of this target's (`remove_leftovers`)
    let prefix = format!("{name}-new-");
    let mut tmp = tempfile::Builder::new()
        .prefix(&prefix)
        .suffix(".tmp")
        .tempfile_in(dir)
        .with_context(|| format!("cannot create the lock {}", path.display()))?;
    tmp.write_all(content.as_bytes())
        .with_context(|| format!("cannot write the lock {}", path.display()))?;
    match std::fs::hard_link(tmp.path(), path) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
        Err(_) => {
            // a file system without hard links: exclusive creation, then the content
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(path)
            {
                Ok(mut f) => {
                    f.write_all(content.as_bytes())
                        .with_context(|| format!("cannot write the lock {}", path.display()))?;
                    Ok(true)
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
                Err(e) => {
                    Err(e).with_context(|| format!("cannot create the lock {}", path.display()))
                }
            }
        }
    }
}

/// The pid a lock file names and its text (None: absent or unreadable).
fn read_lock(path: &Path) -> (Option<u32>, String) {
    match std::fs::read_to_string(path) {
        Ok(t) => (t.split_whitespace().next().and_then(|p| p.parse().ok()), t),
        Err(_) => (None, String::new()),
    }
}

/// Whether process `pid` runs.
fn alive(pid: u32) -> bool {
    #[cfg(target_os = "linux")]
    {
        Path::new("/proc").join(pid.to_string()).exists()
    }
    #[cfg(all(unix, not(target_os = "linux")))]
    {
        std::process::Command::new("kill")
            .args(["-0", &pid.to_string()])
            .stderr(std::process::Stdio::null())
            .status()
            .map(|s| s.success())
            .unwrap_or(true)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Exchanges two folders in one step; false where the system cannot (then nothing moved).
fn exchange(a: &Path, b: &Path) -> anyhow::Result<bool> {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        use std::os::unix::ffi::OsStrExt;
        let ca = std::ffi::CString::new(a.as_os_str().as_bytes())?;
        let cb = std::ffi::CString::new(b.as_os_str().as_bytes())?;
        #[allow(unsafe_code)]
        // SAFETY: both paths are NUL-terminated C strings that live across the call;
        // renameat2 only reads them.
        let r = unsafe {
            libc::renameat2(
                libc::AT_FDCWD,
                ca.as_ptr(),
                libc::AT_FDCWD,
                cb.as_ptr(),
                libc::RENAME_EXCHANGE,
            )
        };
        if r == 0 {
            return Ok(true);
        }
        let e = std::io::Error::last_os_error();
        match e.raw_os_error() {
            Some(libc::EINVAL) | Some(libc::ENOSYS) | Some(libc::ENOTSUP) => Ok(false),
            _ => Err(e)
                .with_context(|| format!("cannot exchange {} and {}", a.display(), b.display())),
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        let _ = (a, b);
        Ok(false)
    }
}

/// Every file under `dir`, as paths relative to it with `/`, sorted.
fn list_files(dir: &Path) -> anyhow::Result<Vec<String>> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) -> anyhow::Result<()> {
        let entries =
            std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))?;
        for e in entries {
            let e = e.with_context(|| format!("cannot list {}", dir.display()))?;
            let p = e.path();
            if e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
                walk(root, &p, out)?;
            } else if let Ok(rel) = p.strip_prefix(root) {
                let parts: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().to_string())
                    .collect();
                out.push(parts.join("/"));
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out)?;
    out.retain(|f| f != MARKER);
    out.sort();
    Ok(out)
}

/// `.kinecon-*.tmp` files anywhere under `dir`.
fn tmp_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            if e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
                stack.push(e.path());
            } else if n.starts_with(".kinecon-") && n.ends_with(".tmp") {
                out.push(e.path());
            }
        }
    }
    out.sort();
    Ok(out)
}

fn remove_any(p: &Path) -> anyhow::Result<()> {
    let r = if std::fs::symlink_metadata(p).is_ok_and(|m| m.is_dir()) {
        std::fs::remove_dir_all(p)
    } else {
        std::fs::remove_file(p)
    };
    r.with_context(|| format!("cannot remove the leftover {}", p.display()))
}

/// fsync of a file or a folder.
fn sync_path(p: &Path) -> anyhow::Result<()> {
    std::fs::File::open(p)
        .and_then(|f| f.sync_all())
        .with_context(|| format!("cannot sync {} to the disk", p.display()))
}

/// fsync of `dir` and every folder under it.
fn sync_dirs(dir: &Path) -> anyhow::Result<()> {
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))?;
    for e in entries.flatten() {
        if e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
            sync_dirs(&e.path())?;
        }
    }
    #[cfg(unix)]
    sync_path(dir)?;
    Ok(())
}

fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// `YYYY-MM-DDTHH:MM:SSZ` of seconds since 1970 (UTC; the civil-from-days algorithm).
pub fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_of_known_instants() {
        // 2000-03-01 00:00:00 UTC = 951868800 s; 1970-01-01; 2026-12-22 13:01:11 UTC
        assert_eq!(utc(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc(951_868_800), "2000-03-01T00:00:00Z");
        assert_eq!(utc(1_797_944_471), "2026-12-22T13:01:11Z");
    }

    #[test]
    fn publish_maps_staged_paths_only() {
        let s = Path::new("/a/.o.kinecon-staging-1");
        let t = Path::new("rel/o");
        assert_eq!(publish(&s.join("x/y.csv"), s, t), t.join("x/y.csv"));
        assert_eq!(publish(s, s, t), t.to_path_buf());
        assert_eq!(publish(Path::new("/b/z"), s, t), PathBuf::from("/b/z"));
    }
}
