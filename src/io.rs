//! Files in and out, safe against hostile input: bounded reads and all-or-nothing output.
//!
//! * [`read_text`] reads a scene or tableau file: only a regular file (never a FIFO, a device
//!   such as `/dev/zero`, or a directory, checked before opening so nothing blocks), at most
//!   [`MAX_INPUT_BYTES`], valid UTF-8.
//! * [`Output`] collects a run's files in a private staging folder (a unique name, so concurrent
//!   runs never collide) and moves them into place only when the whole run succeeded
//!   ([`Output::commit`]); a run that fails, or is dropped, leaves the destination unchanged and
//!   no temporary file behind. A commit that fails half-way puts the replaced files back.
//!
//! ```
//! let dir = tempfile::tempdir().unwrap();
//! let mut out = stepwise::io::Output::new();
//! out.add(&dir.path().join("a.txt"), b"one").unwrap();
//! out.add(&dir.path().join("sub/b.txt"), b"two").unwrap();
//! assert!(!dir.path().join("a.txt").exists()); // nothing is visible before the commit
//! out.commit().unwrap();
//! assert_eq!(std::fs::read(dir.path().join("sub/b.txt")).unwrap(), b"two");
//! ```

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The largest scene or tableau file read, in bytes (4 MiB): far above any real scene or a
/// 400-stage tableau, far below what would exhaust memory.
pub const MAX_INPUT_BYTES: u64 = 4 << 20;

/// A file that could not be read or written, naming the path.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct IoError {
    /// The path as given.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl IoError {
    fn new(path: &Path, message: impl std::fmt::Display) -> Self {
        IoError {
            path: path.display().to_string(),
            message: message.to_string(),
        }
    }
}

/// Read a text file of at most [`MAX_INPUT_BYTES`]. FIFOs, devices, sockets and directories are
/// refused from their metadata before the file is opened, so reading never blocks and
/// `/dev/zero` or `/dev/urandom` cost nothing.
pub fn read_text(path: &Path) -> Result<String, IoError> {
    read_text_limited(path, MAX_INPUT_BYTES)
}

/// [`read_text`] with a byte limit of `limit`.
pub fn read_text_limited(path: &Path, limit: u64) -> Result<String, IoError> {
    let meta = std::fs::metadata(path).map_err(|e| IoError::new(path, e))?;
    check_regular(path, &meta, limit)?;
    let file = std::fs::File::open(path).map_err(|e| IoError::new(path, e))?;
    // The path may have been swapped between the two looks: check the opened file itself.
    let meta = file.metadata().map_err(|e| IoError::new(path, e))?;
    check_regular(path, &meta, limit)?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| IoError::new(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(IoError::new(path, too_large(limit)));
    }
    String::from_utf8(bytes).map_err(|e| {
        IoError::new(
            path,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

fn too_large(limit: u64) -> String {
    format!(
        "file is larger than the limit of {limit} bytes ({} MiB)",
        limit >> 20
    )
}

fn check_regular(path: &Path, meta: &std::fs::Metadata, limit: u64) -> Result<(), IoError> {
    let t = meta.file_type();
    if t.is_dir() {
        return Err(IoError::new(path, "is a directory, not a file"));
    }
    if !t.is_file() {
        return Err(IoError::new(
            path,
            "not a regular file (a FIFO, device or socket); give a file on disk",
        ));
    }
    if meta.len() > limit {
        return Err(IoError::new(path, too_large(limit)));
    }
    Ok(())
}

/// The folder a path's file lives in (`.` for a bare file name).
fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The nearest ancestor of `dir` (itself included) that exists.
fn existing_ancestor(dir: &Path) -> PathBuf {
    let mut d = dir.to_path_buf();
    loop {
        if d.exists() {
            return d;
        }
        match d.parent() {
            Some(p) if !p.as_os_str().is_empty() => d = p.to_path_buf(),
            _ => return PathBuf::from("."),
        }
    }
}

/// The name of every staging folder starts with this, then the pid of the run that made it and
/// a dash: `.stepwise-4711-AbC123`.
const STAGING_PREFIX: &str = ".stepwise-";

/// The pid in a staging folder's name (`.stepwise-4711-AbC123` → 4711).
fn staging_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix(STAGING_PREFIX)?;
    let (pid, tail) = rest.split_once('-')?;
    if tail.is_empty() || pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// Whether process `pid` is running, when this machine can tell (Linux's `/proc`); `None`
/// where it cannot.
fn process_alive(pid: u32) -> Option<bool> {
    if !Path::new("/proc/self").exists() {
        return None;
    }
    Some(Path::new(&format!("/proc/{pid}")).exists())
}

/// Remove the staging folders in `dir` that a run killed before it could clean up (SIGKILL,
/// Ctrl-C) left behind: folders named by [`STAGING_PREFIX`] with the pid of a process that is
/// no longer running, holding nothing but staged files (`N-name`, `N-name.old`). Anything else
/// — a live run's folder, a name not of that form, a folder with other content, a machine
/// without `/proc` — is left alone. Errors are ignored: cleaning is a courtesy, not the run.
fn remove_stale_staging(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let me = std::process::id();
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().and_then(staging_pid) else {
            continue;
        };
        if pid == me || process_alive(pid) != Some(false) {
            continue;
        }
        let path = e.path();
        // symlink_metadata: a symlink named like a staging folder is not followed
        if !std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir()) {
            continue;
        }
        let only_staged_files = std::fs::read_dir(&path).is_ok_and(|files| {
            files.flatten().all(|f| {
                let n = f.file_name();
                let n = n.to_string_lossy();
                let numbered = n
                    .split_once('-')
                    .is_some_and(|(k, _)| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()));
                numbered && f.file_type().is_ok_and(|t| t.is_file())
            })
        });
        if only_staged_files {
            let _ = std::fs::remove_dir_all(&path);
        }
    }
}

/// One file staged for a commit.
#[derive(Debug)]
struct Staged {
    dest: PathBuf,
    tmp: PathBuf,
}

/// A set of output files written all-or-nothing (see the [module docs](self)).
///
/// Files are staged in a hidden folder `.stepwise-PID-XXXXXX` (unique per run, named by the
/// process id) inside the nearest existing folder of each destination, so the final move is a
/// same-file-system rename. Dropping an `Output` without committing removes every staged file;
/// a run killed before it could (SIGKILL, Ctrl-C) leaves its folder, and the next run that
/// stages into the same folder removes it once that process is gone.
#[derive(Debug, Default)]
pub struct Output {
    staging: BTreeMap<PathBuf, tempfile::TempDir>,
    files: Vec<Staged>,
    next: usize,
}

impl Output {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of files staged.
    pub fn len(&self) -> usize {
        self.files.len()
    }

    /// True when nothing is staged.
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    /// The destinations staged so far, in order.
    pub fn destinations(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(|f| f.dest.as_path())
    }

    /// A staging path for `dest` (same file name and extension, for encoders that choose the
    /// format from it): write the file there, then [`commit`](Self::commit) moves it to `dest`.
    /// A destination given twice keeps the last file written.
    pub fn path_for(&mut self, dest: &Path) -> Result<PathBuf, IoError> {
        let name = dest
            .file_name()
            .ok_or_else(|| IoError::new(dest, "not a file name"))?;
        if let Ok(meta) = std::fs::metadata(dest)
            && meta.is_dir()
        {
            return Err(IoError::new(dest, "is a directory; give a file name"));
        }
        let dir = parent_of(dest);
        if let Ok(meta) = std::fs::metadata(&dir)
            && !meta.is_dir()
        {
            return Err(IoError::new(&dir, "is not a directory"));
        }
        let anchor = existing_ancestor(&dir);
        if !self.staging.contains_key(&anchor) {
            remove_stale_staging(&anchor);
            let t = tempfile::Builder::new()
                .prefix(&format!("{STAGING_PREFIX}{}-", std::process::id()))
                .tempdir_in(&anchor)
                .map_err(|e| {
                    // tempfile appends the staging folder's name: the folder given is enough.
                    let m = e.to_string();
                    let m = m.split(" at path ").next().unwrap_or(&m).to_string();
                    IoError::new(dest, format!("cannot write into {}: {m}", anchor.display()))
                })?;
            self.staging.insert(anchor.clone(), t);
        }
        let stage = self.staging[&anchor].path();
        self.files.retain(|f| f.dest != dest);
        let tmp = stage.join(format!("{}-{}", self.next, name.to_string_lossy()));
        self.next += 1;
        self.files.push(Staged {
            dest: dest.to_path_buf(),
            tmp: tmp.clone(),
        });
        Ok(tmp)
    }

    /// Stage `bytes` for `dest`.
    pub fn add(&mut self, dest: &Path, bytes: &[u8]) -> Result<(), IoError> {
        let tmp = self.path_for(dest)?;
        std::fs::write(&tmp, bytes).map_err(|e| IoError::new(dest, e))
    }

    /// Move every staged file into place: folders are created as needed, each file replaces its
    /// destination by an atomic rename. If any step fails, the files already moved are taken
    /// back (replaced files restored, new files and folders removed) and the error names the
    /// destination.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, IoError> {
        // Every check that can be made before anything changes.
        for f in &self.files {
            if !f.tmp.is_file() {
                return Err(IoError::new(&f.dest, "was never written"));
            }
            if std::fs::metadata(&f.dest).is_ok_and(|m| m.is_dir()) {
                return Err(IoError::new(&f.dest, "is a directory; give a file name"));
            }
        }
        let mut undo = Undo::default();
        for f in &self.files {
            if let Err(e) = undo.place(f) {
                undo.roll_back();
                return Err(e);
            }
        }
        let placed = self.files.drain(..).map(|f| f.dest).collect();
        Ok(placed)
    }
}

/// What a commit changed so far, to take it back.
#[derive(Default)]
struct Undo {
    created_dirs: Vec<PathBuf>,
    /// (destination, backup of the file it replaced, if any).
    placed: Vec<(PathBuf, Option<PathBuf>)>,
}

impl Undo {
    fn place(&mut self, f: &Staged) -> Result<(), IoError> {
        let dir = parent_of(&f.dest);
        if !dir.exists() {
            let mut missing = Vec::new();
            let mut d = dir.clone();
            while !d.exists() {
                missing.push(d.clone());
                match d.parent() {
                    Some(p) if !p.as_os_str().is_empty() => d = p.to_path_buf(),
                    _ => break,
                }
            }
            std::fs::create_dir_all(&dir).map_err(|e| IoError::new(&dir, e))?;
            self.created_dirs.extend(missing);
        }
        // A backup of the file being replaced, beside the staged file (a hard link, or a copy
        // where the file system has none); a file that vanished meanwhile needs none.
        let backup = if f.dest.is_file() {
            let mut name = f.tmp.file_name().unwrap_or_default().to_os_string();
            name.push(".old");
            let b = f.tmp.with_file_name(name);
            match std::fs::hard_link(&f.dest, &b)
                .or_else(|_| std::fs::copy(&f.dest, &b).map(|_| ()))
            {
                Ok(()) => Some(b),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
                Err(e) => return Err(IoError::new(&f.dest, e)),
            }
        } else {
            None
        };
        std::fs::rename(&f.tmp, &f.dest).map_err(|e| IoError::new(&f.dest, e))?;
        self.placed.push((f.dest.clone(), backup));
        Ok(())
    }

    fn roll_back(&mut self) {
        for (dest, backup) in self.placed.drain(..).rev() {
            match backup {
                Some(b) => {
                    let _ = std::fs::rename(&b, &dest);
                }
                None => {
                    let _ = std::fs::remove_file(&dest);
                }
            }
        }
        // Deepest first; only folders left empty are removed.
        for d in self.created_dirs.drain(..) {
            let _ = std::fs::remove_dir(&d);
        }
    }
}

/// A single output file's folder must exist (only a folder given as `--out` is created).
fn check_folder(dest: &Path) -> Result<(), IoError> {
    let dir = parent_of(dest);
    match std::fs::metadata(&dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(IoError::new(&dir, "is not a directory")),
        Err(e) => Err(IoError::new(
            dest,
            format!("cannot write into {}: {e}", dir.display()),
        )),
    }
}

/// Write one file all-or-nothing: a unique temporary file beside it, then a rename. Its folder
/// must exist.
pub fn write_file(dest: &Path, bytes: &[u8]) -> Result<(), IoError> {
    check_folder(dest)?;
    let mut out = Output::new();
    out.add(dest, bytes)?;
    out.commit().map(|_| ())
}

/// Check, before a long computation, that `dest` can be written: it is not a folder, its folder
/// exists and accepts a new file (a uniquely named probe folder, removed at once).
pub fn check_writable(dest: &Path) -> Result<(), IoError> {
    check_folder(dest)?;
    let mut out = Output::new();
    out.path_for(dest)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
        let mut v = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    v.push((p.clone(), Vec::new()));
                    stack.push(p);
                } else {
                    v.push((p.clone(), std::fs::read(&p).unwrap()));
                }
            }
        }
        v.sort();
        v
    }

    #[test]
    fn dropped_output_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("old.svg"), b"old").unwrap();
        let before = tree(dir.path());
        {
            let mut out = Output::new();
            out.add(&dir.path().join("old.svg"), b"new").unwrap();
            out.add(&dir.path().join("x/y.svg"), b"y").unwrap();
            assert!(
                dir.path().read_dir().unwrap().count() == 2,
                "the staging folder exists"
            );
        }
        assert_eq!(tree(dir.path()), before);
    }

    #[test]
    fn failed_commit_restores_replaced_files() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.svg"), b"old a").unwrap();
        std::fs::create_dir(dir.path().join("c.svg")).unwrap();
        let before = tree(dir.path());
        let mut out = Output::new();
        out.add(&dir.path().join("a.svg"), b"new a").unwrap();
        out.add(&dir.path().join("new/b.svg"), b"b").unwrap();
        // A folder appears where the last file must go after staging: the commit's own check
        // refuses before anything moves.
        let tmp = out.path_for(&dir.path().join("d.svg")).unwrap();
        std::fs::write(tmp, b"d").unwrap();
        std::fs::create_dir(dir.path().join("d.svg")).unwrap();
        let mut before_d = before.clone();
        before_d.push((dir.path().join("d.svg"), Vec::new()));
        before_d.sort();
        assert!(out.commit().is_err());
        assert_eq!(tree(dir.path()), before_d);
    }

    #[test]
    fn roll_back_undoes_moves_and_folders() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.svg"), b"old a").unwrap();
        let before = tree(dir.path());
        let mut out = Output::new();
        out.add(&dir.path().join("a.svg"), b"new a").unwrap();
        out.add(&dir.path().join("n/m/b.svg"), b"b").unwrap();
        let mut undo = Undo::default();
        for f in &out.files {
            undo.place(f).unwrap();
        }
        assert_eq!(std::fs::read(dir.path().join("a.svg")).unwrap(), b"new a");
        undo.roll_back();
        drop(out);
        assert_eq!(tree(dir.path()), before);
    }

    #[test]
    fn staging_folders_of_dead_runs_are_removed_by_the_next_run() {
        let dir = tempfile::tempdir().unwrap();
        // a process that has ended: its pid names a stale folder
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let stale = dir.path().join(format!(".stepwise-{dead}-AbC123"));
        std::fs::create_dir(&stale).unwrap();
        std::fs::write(stale.join("0-a.svg"), b"half").unwrap();
        std::fs::write(stale.join("1-b.svg.old"), b"backup").unwrap();
        // left alone: a live process's folder (pid 1 always runs), a dead one's holding a file
        // that is not a staged file, a name not of the staging form
        let live = dir.path().join(".stepwise-1-XyZ789");
        let foreign = dir.path().join(format!(".stepwise-{dead}-QqQ000"));
        let odd = dir.path().join(".stepwise-notapid");
        for d in [&live, &foreign, &odd] {
            std::fs::create_dir(d).unwrap();
            std::fs::write(d.join("0-a.svg"), b"x").unwrap();
        }
        std::fs::write(foreign.join("notes.txt"), b"mine").unwrap();
        assert_eq!(staging_pid(&format!(".stepwise-{dead}-AbC123")), Some(dead));
        assert_eq!(staging_pid(".stepwise-notapid"), None);
        assert_eq!(staging_pid(".stepwise-12-"), None);
        let mut out = Output::new();
        out.add(&dir.path().join("new.svg"), b"new").unwrap();
        out.commit().unwrap();
        assert!(!stale.exists(), "the dead run's folder is removed");
        for d in [&live, &foreign, &odd] {
            assert!(d.join("0-a.svg").is_file(), "{} kept", d.display());
        }
        assert_eq!(std::fs::read(dir.path().join("new.svg")).unwrap(), b"new");
    }

    #[test]
    fn refuses_devices_fifos_and_large_files() {
        let e = read_text(Path::new("/dev/zero")).unwrap_err();
        assert!(e.message.contains("not a regular file"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = read_text(dir.path()).unwrap_err();
        assert!(e.message.contains("directory"), "{e}");
        let big = dir.path().join("big.toml");
        std::fs::write(&big, vec![b'#'; 101]).unwrap();
        let e = read_text_limited(&big, 100).unwrap_err();
        assert!(
            e.message.contains("larger than the limit of 100 bytes"),
            "{e}"
        );
        std::fs::write(&big, vec![b'#'; 100]).unwrap();
        assert_eq!(read_text_limited(&big, 100).unwrap().len(), 100);
    }
}
