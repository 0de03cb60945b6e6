//! # records: the one way this workspace writes files
//!
//! Output folders written safely: one writer at a time, files committed together; and
//! single files written atomically. The writers of the workspace go through here (a run's
//! folder, a sweep's shard and merge, a render, `amca drive`, the reproduction; `tune`,
//! `track`, `view`, the vision crate's images and the figures — the figures crate renders
//! SVG/PNG bytes, `amca plot` and xtask write them — through [`write_atomic`] /
//! [`write_atomic_with`]). A run writes `run.csv`, `summary.json` and `scenario.toml` into
//! its output folder through an [`OutputDir`]:
//!
//! - **one writer**: [`OutputDir::lock`] takes an exclusive lock on `<dir>/.amca.lock`
//!   (an OS file lock, released when the process ends, also when it is killed); a second
//!   writer fails at once with [`OutputError::Locked`];
//! - **unique temporaries**: every file is first written to a temporary created
//!   exclusively (`O_EXCL`, a random name `.amca-<name>.<random>.tmp`) in the folder
//!   itself, so a symlink planted at any name is never followed, and it is removed on
//!   every error path (dropped unless committed); temporaries left by a killed writer are
//!   removed by the next one, under the lock;
//! - **committed together**: [`OutputDir::commit`] removes the marker
//!   [`MARKER_FILE`] (`complete.json`), renames every temporary into place, then writes
//!   the marker last. It lists each file with its size. **Readers check the marker**
//!   ([`read_complete`]): a folder without it, or whose files differ in size from what
//!   it lists, holds an interrupted or concurrent write.
//! - **only files are replaced**: a name that is a folder, a device node, a FIFO or a
//!   socket is refused before any file is renamed (`--out /dev/full` is an error, not a
//!   device replaced by a file); a symlink is replaced itself, never followed (lock and
//!   resumed partial files are opened with `O_NOFOLLOW`).
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("amca-doc-{}", std::process::id()));
//! let out = records::OutputDir::lock(&dir).unwrap();
//! let mut a = out.create("a.txt").unwrap();
//! std::io::Write::write_all(&mut a, b"hello").unwrap();
//! out.commit(vec![a]).unwrap();
//! assert_eq!(records::read_complete(&dir).unwrap(), vec![("a.txt".to_string(), 5)]);
//! # drop(out); std::fs::remove_dir_all(&dir).unwrap();
//! ```

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// The lock file of an output folder.
pub const LOCK_FILE: &str = ".amca.lock";
/// The marker written last by [`OutputDir::commit`]: the committed files and sizes.
pub const MARKER_FILE: &str = "complete.json";
/// Prefix of every temporary file.
const TMP_PREFIX: &str = ".amca-";
/// Suffix of every temporary file.
const TMP_SUFFIX: &str = ".tmp";

/// A new temporary `.amca-<name>.<random>.tmp` in `dir`, created exclusively, readable
/// like a file made by `File::create` (0o666 less the umask; tempfile's default is 0o600).
fn new_temp(dir: &Path, name: &str) -> io::Result<tempfile::NamedTempFile> {
    let prefix = format!("{TMP_PREFIX}{name}.");
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(TMP_SUFFIX);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
}

/// Why an output folder could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// Another process holds the folder's lock.
    #[error(
        "{} is being written by another amca process (it holds the lock {}); wait for it or choose another --out",
        dir.display(), dir.join(LOCK_FILE).display()
    )]
    Locked {
        /// The folder.
        dir: PathBuf,
    },
    /// A file could not be created, written or renamed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
}

/// An output folder held exclusively by this process until dropped.
#[derive(Debug)]
pub struct OutputDir {
    dir: PathBuf,
    _lock: File,
}

/// A file being written into an [`OutputDir`]: a unique temporary, removed if dropped
/// before [`OutputDir::commit`].
#[derive(Debug)]
pub struct StagedFile {
    name: String,
    out: BufWriter<tempfile::NamedTempFile>,
}

/// `Write` for a file type that writes through its field `out`.
macro_rules! write_through_out {
    ($file:ty) => {
        impl Write for $file {
            #[inline]
            fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
                self.out.write(buf)
            }
            #[inline]
            fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
                self.out.write_all(buf)
            }
            fn flush(&mut self) -> io::Result<()> {
                self.out.flush()
            }
        }
    };
}

write_through_out!(StagedFile);

impl StagedFile {
    /// The final name in the folder.
    pub fn name(&self) -> &str {
        &self.name
    }
}

impl OutputDir {
    /// Creates `dir` if needed and locks it; fails at once if another process holds it.
    /// Removes temporaries a killed writer left behind.
    pub fn lock(dir: &Path) -> Result<Self, OutputError> {
        let io_at = |path: &Path| {
            let path = path.to_path_buf();
            move |source| OutputError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io_at(dir))?;
        let lock_path = dir.join(LOCK_FILE);
        // Never through a symlink planted at the lock's name.
        let lock = open_no_follow(
            std::fs::OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true),
            &lock_path,
        )
        .map_err(io_at(&lock_path))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(OutputError::Locked {
                    dir: dir.to_path_buf(),
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io_at(&lock_path)(e)),
        }
        let out = Self {
            dir: dir.to_path_buf(),
            _lock: lock,
        };
        out.remove_stale_temporaries();
        Ok(out)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    fn remove_stale_temporaries(&self) {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return;
        };
        for entry in entries.flatten() {
            let name = entry.file_name();
            let name = name.to_string_lossy();
            if name.starts_with(TMP_PREFIX) && name.ends_with(TMP_SUFFIX) {
                // Removes a file or a symlink itself, never what a symlink points to.
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }

    /// Starts writing `name` (a plain file name): an exclusively created temporary with a
    /// unique name in the folder.
    pub fn create(&self, name: &str) -> Result<StagedFile, OutputError> {
        let tmp = new_temp(&self.dir, name).map_err(|source| OutputError::Io {
            path: self.dir.join(name),
            source,
        })?;
        Ok(StagedFile {
            name: name.to_string(),
            out: BufWriter::with_capacity(1 << 16, tmp),
        })
    }

    /// Starts `name` with `bytes` as its whole content.
    pub fn create_with(&self, name: &str, bytes: &[u8]) -> Result<StagedFile, OutputError> {
        let mut f = self.create(name)?;
        f.write_all(bytes).map_err(|source| OutputError::Io {
            path: self.dir.join(name),
            source,
        })?;
        Ok(f)
    }

    /// Commits `files` together: flushes and syncs them, removes the marker, renames each
    /// into place (replacing a file or symlink of that name, never writing through it),
    /// then writes the marker listing them. On an error, the temporaries not yet renamed
    /// are removed and the marker is absent.
    pub fn commit(&self, files: Vec<StagedFile>) -> Result<(), OutputError> {
        self.commit_with(files, &[])
    }

    /// [`commit`](Self::commit), also renaming each grown file `(from, to)` of this folder
    /// into place with the others (a sweep shard's `runs.csv.partial` → `runs.csv`, opened
    /// with [`open_partial`]): synced, renamed after the staged files, listed in the
    /// marker.
    pub fn commit_with(
        &self,
        files: Vec<StagedFile>,
        grown: &[(&str, &str)],
    ) -> Result<(), OutputError> {
        let io_at = |name: &str| {
            let path = self.dir.join(name);
            move |source| OutputError::Io { path, source }
        };
        let mut ready = Vec::with_capacity(files.len());
        for f in files {
            let name = f.name;
            let tmp = f
                .out
                .into_inner()
                .map_err(|e| io_at(&name)(e.into_error()))?;
            tmp.as_file().sync_all().map_err(io_at(&name))?;
            let bytes = tmp.as_file().metadata().map_err(io_at(&name))?.len();
            ready.push((name, bytes, tmp));
        }
        match std::fs::remove_file(self.dir.join(MARKER_FILE)) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => return Err(io_at(MARKER_FILE)(e)),
            _ => {}
        }
        // After the marker is gone (the folder no longer claims success), before any file
        // is renamed: a name that is no file is refused.
        for (name, _, _) in &ready {
            refuse_special(&self.dir.join(name)).map_err(io_at(name))?;
        }
        let mut listed = Vec::with_capacity(ready.len() + grown.len());
        for (name, bytes, tmp) in ready {
            tmp.persist(self.dir.join(&name))
                .map_err(|e| io_at(&name)(e.error))?;
            listed.push(serde_json::json!({ "name": name, "bytes": bytes }));
        }
        for (from, to) in grown {
            let f = open_no_follow(File::options().read(true), &self.dir.join(from))
                .map_err(io_at(from))?;
            f.sync_all().map_err(io_at(from))?;
            let bytes = f.metadata().map_err(io_at(from))?.len();
            std::fs::rename(self.dir.join(from), self.dir.join(to)).map_err(io_at(to))?;
            listed.push(serde_json::json!({ "name": to, "bytes": bytes }));
        }
        let marker = serde_json::to_string_pretty(&serde_json::json!({ "files": listed }))
            .map_err(|e| io_at(MARKER_FILE)(io::Error::other(e)))?;
        let mut m = self.create(MARKER_FILE)?;
        m.write_all(format!("{marker}\n").as_bytes())
            .map_err(io_at(MARKER_FILE))?;
        let tmp = m
            .out
            .into_inner()
            .map_err(|e| io_at(MARKER_FILE)(e.into_error()))?;
        tmp.as_file().sync_all().map_err(io_at(MARKER_FILE))?;
        tmp.persist(self.dir.join(MARKER_FILE))
            .map_err(|e| io_at(MARKER_FILE)(e.error))?;
        // Make the renames durable (best effort: not every platform can sync a folder).
        if let Ok(d) = File::open(&self.dir) {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

/// The files of a complete output folder with their sizes, from its marker; an error if
/// the marker is missing or a file's size differs from it (an interrupted or concurrent
/// write).
pub fn read_complete(dir: &Path) -> io::Result<Vec<(String, u64)>> {
    let text = std::fs::read_to_string(dir.join(MARKER_FILE)).map_err(|e| {
        io::Error::new(
            e.kind(),
            format!(
                "{} has no {MARKER_FILE}: its output is incomplete ({e})",
                dir.display()
            ),
        )
    })?;
    let bad = |why: String| io::Error::new(io::ErrorKind::InvalidData, why);
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("{MARKER_FILE}: {e}")))?;
    let mut files = Vec::new();
    for f in v["files"].as_array().into_iter().flatten() {
        let (Some(name), Some(bytes)) = (f["name"].as_str(), f["bytes"].as_u64()) else {
            return Err(bad(format!("{MARKER_FILE}: malformed entry {f}")));
        };
        let actual = std::fs::metadata(dir.join(name))?.len();
        if actual != bytes {
            return Err(bad(format!(
                "{name} has {actual} bytes, {MARKER_FILE} says {bytes}: the folder was changed after it was written"
            )));
        }
        files.push((name.to_string(), bytes));
    }
    Ok(files)
}

/// Writes `bytes` to `path` atomically: a temporary created exclusively with a unique name
/// in the same folder (never following a symlink), synced, then renamed over `path`; the
/// temporary is removed on error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] streaming: `write` fills a buffered writer over the temporary, which is
/// then synced and renamed over `path`; nothing is left behind on an error.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    let mut out = AtomicFile::create(path)?;
    write(&mut out)?;
    out.commit()
}

/// One file written atomically and streamed: a temporary created exclusively with a unique
/// name beside `path` (never following a symlink), renamed over `path` by
/// [`commit`](Self::commit) after a sync; dropped uncommitted (an error, a panic), it is
/// removed and `path` is untouched. [`write_atomic_with`] for a writer that a closure can
/// fill; this for one that lives across calls (`amca run --mcap`: the log grows with the
/// simulation).
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    out: BufWriter<tempfile::NamedTempFile>,
}

impl AtomicFile {
    /// Starts writing `path`; refuses a folder, device, FIFO or socket there at once.
    pub fn create(path: &Path) -> io::Result<Self> {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let name = path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        refuse_special(path)?;
        let tmp = new_temp(dir, &name)?;
        Ok(Self {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 16, tmp),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes, syncs and renames the temporary over the path.
    pub fn commit(self) -> io::Result<()> {
        refuse_special(&self.path)?;
        let tmp = self.out.into_inner().map_err(|e| e.into_error())?;
        tmp.as_file().sync_all()?;
        tmp.persist(&self.path).map_err(|e| e.error)?;
        Ok(())
    }
}

write_through_out!(AtomicFile);

/// A resumable file that grows in place (a sweep shard's `runs.csv.partial`): created
/// exclusively when fresh (whatever stood at `path`, a file or a planted symlink, is
/// removed first, never followed), or opened for appending with `resume` — refusing a
/// symlink. The caller renames it into place when complete.
pub fn open_partial(path: &Path, resume: bool) -> io::Result<File> {
    if resume {
        // The open itself refuses a symlink (no check-then-open window, O_NOFOLLOW); where
        // the platform has no such flag, a check first.
        #[cfg(not(unix))]
        if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{} is a symbolic link; refusing to open it", path.display()),
            ));
        }
        return open_no_follow(File::options().append(true), path);
    }
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != io::ErrorKind::NotFound => return Err(e),
        _ => {}
    }
    File::options().write(true).create_new(true).open(path)
}

/// Refuses to replace `path` when it is neither absent, a regular file nor a symbolic link
/// (which is replaced itself, never followed): a device node, a FIFO, a socket or a folder
/// given as an output file is an error, not replaced by a file.
fn refuse_special(path: &Path) -> io::Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_file() || m.file_type().is_symlink() => Ok(()),
        Ok(m) => {
            let what = if m.is_dir() {
                "a folder"
            } else {
                "not a regular file (a device, FIFO or socket)"
            };
            Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{} is {what}; refusing to replace it with a file",
                    path.display()
                ),
            ))
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

/// Opens `path` with `options`, refusing a symbolic link at `path` itself (`O_NOFOLLOW`):
/// the error then says so.
fn open_no_follow(options: &mut std::fs::OpenOptions, path: &Path) -> io::Result<File> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW);
    }
    options.open(path).map_err(|e| {
        let is_link = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
        if is_link {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{} is a symbolic link; refusing to open it ({e})",
                    path.display()
                ),
            )
        } else {
            e
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("records-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[cfg(unix)]
    #[test]
    fn no_writer_follows_a_planted_symlink() {
        let d = scratch("symlink");
        let victim = d.join("victim");
        std::fs::write(&victim, b"keep").unwrap();
        for (k, write) in [
            |p: &Path| write_atomic(p, b"new"),
            |p: &Path| write_atomic_with(p, |w| w.write_all(b"new")),
            |p: &Path| open_partial(p, false).and_then(|mut f| f.write_all(b"new")),
        ]
        .into_iter()
        .enumerate()
        {
            let link = d.join(format!("out{k}"));
            std::os::unix::fs::symlink(&victim, &link).unwrap();
            write(&link).unwrap();
            assert_eq!(std::fs::read(&victim).unwrap(), b"keep", "writer {k}");
            assert_eq!(std::fs::read(&link).unwrap(), b"new", "writer {k}");
            assert!(
                !std::fs::symlink_metadata(&link)
                    .unwrap()
                    .file_type()
                    .is_symlink()
            );
        }
        let link = d.join("resume");
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        assert!(open_partial(&link, true).is_err());
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        // A symlink planted at a folder's lock file is refused, not opened through.
        let folder = d.join("folder");
        std::fs::create_dir_all(&folder).unwrap();
        std::os::unix::fs::symlink(&victim, folder.join(LOCK_FILE)).unwrap();
        let Err(e) = OutputDir::lock(&folder) else {
            panic!("a symlinked lock file was opened")
        };
        let e = e.to_string();
        assert!(e.contains("symbolic link"), "{e}");
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_device_fifo_or_folder_is_never_replaced_by_a_file() {
        let d = scratch("special");
        let fifo = d.join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        let mut targets = vec![d.join("folder")];
        std::fs::create_dir_all(&targets[0]).unwrap();
        if made.is_ok_and(|s| s.success()) {
            targets.push(fifo);
        }
        for t in &targets {
            let e = write_atomic(t, b"x").expect_err("refused");
            assert!(e.to_string().contains("refusing to replace"), "{e}");
            let before = std::fs::symlink_metadata(t).unwrap().file_type();
            assert!(!before.is_file(), "{} was replaced", t.display());
        }
        let out = OutputDir::lock(&d).unwrap();
        let f = out.create_with("folder", b"x").unwrap();
        assert!(out.commit(vec![f]).is_err());
        assert!(d.join("folder").is_dir());
        assert!(
            read_complete(&d).is_err(),
            "no marker after a refused commit"
        );
        drop(out);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_grown_file_is_committed_with_the_others() {
        let d = scratch("grown");
        let out = OutputDir::lock(&d).unwrap();
        let mut f = open_partial(&d.join("rows.partial"), false).unwrap();
        f.write_all(b"a,b\n1,2\n").unwrap();
        drop(f);
        let summary = out.create_with("summary.md", b"# done\n").unwrap();
        out.commit_with(vec![summary], &[("rows.partial", "rows.csv")])
            .unwrap();
        assert!(!d.join("rows.partial").exists());
        assert_eq!(std::fs::read(d.join("rows.csv")).unwrap(), b"a,b\n1,2\n");
        let listed = read_complete(&d).unwrap();
        assert_eq!(
            listed,
            vec![("summary.md".to_string(), 7), ("rows.csv".to_string(), 8)]
        );
        drop(out);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn an_atomic_file_appears_only_when_committed() {
        let d = scratch("atomic");
        let p = d.join("log.mcap");
        std::fs::write(&p, b"old").unwrap();
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"half").unwrap();
        drop(f);
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(
            std::fs::read_dir(&d).unwrap().count(),
            1,
            "no temporary left"
        );
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"new").unwrap();
        f.commit().unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
        assert!(AtomicFile::create(&d).is_err(), "a folder is refused");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_failed_streaming_write_leaves_the_old_file_and_no_temporary() {
        let d = scratch("fail");
        let p = d.join("a.csv");
        std::fs::write(&p, b"old").unwrap();
        let e = write_atomic_with(&p, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("disk full"))
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
