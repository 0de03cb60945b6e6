//! Shards, manifests, output folders, merge.

use super::check::{Problems, RowCheck};
use super::execute::{csv_header, csv_line, csv_reader, csv_writer, run_range};
use super::plan::{Sweep, SweepOptions};
use super::stats::SweepStats;
use crate::engine::{BATCH_PER_THREAD, threads};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fs::File;
use std::io::{self, BufRead, BufReader, Read, Seek, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Shard K of N (1 ≤ K ≤ N): the contiguous block of run indices
/// `⌊(K−1)·n/N⌋ .. ⌊K·n/N⌋` of a sweep of n runs (empty when N > n for some K).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// K, from 1.
    pub k: u64,
    /// N.
    pub n: u64,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Parses `K/N`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected K/N, e.g. 3/8"))?;
        let k: u64 = k
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: K is not a whole number"))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: N is not a whole number"))?;
        if n == 0 || k == 0 || k > n {
            return Err(format!("`{s}`: need 1 ≤ K ≤ N"));
        }
        Ok(Shard { k, n })
    }

    /// Its run indices in a sweep of `total` runs.
    pub fn range(&self, total: u64) -> Range<u64> {
        let at = |k: u64| ((u128::from(k) * u128::from(total)) / u128::from(self.n)) as u64;
        at(self.k - 1)..at(self.k)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// The format tag of the manifests written: `/2` adds [`Manifest::runs_sha256`] to `/1`.
pub const MANIFEST_FORMAT: &str = "amca-sweep-shard/2";

/// The format tag of manifests written before `runs_sha256`: still read, and merged on
/// the check of their rows alone.
pub const MANIFEST_FORMAT_V1: &str = "amca-sweep-shard/1";

/// What a sweep writes next to its rows in `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// `sim` version that wrote it.
    pub software: String,
    /// [`Sweep::hash`].
    pub sweep_hash: String,
    /// Title of `summary.md` (the sweep file's path as given).
    pub title: String,
    /// K.
    pub shard: u64,
    /// N.
    pub shards: u64,
    /// Runs of the whole sweep.
    pub runs_total: u64,
    /// First run index of the shard.
    pub first_run: u64,
    /// One past its last run index.
    pub end_run: u64,
    /// Runs written to `runs.csv`.
    pub done: u64,
    /// Whether the shard finished (`runs.csv` and `summary.md` are in place).
    pub complete: bool,
    /// SHA-256 of `runs.csv` as the shard (or merge) wrote it, `sha256:<hex>`: in every
    /// complete manifest of format [`MANIFEST_FORMAT`]; absent while the shard runs and in
    /// [`MANIFEST_FORMAT_V1`] manifests. `amca merge` refuses a `runs.csv` that differs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs_sha256: Option<String>,
    /// The sweep text.
    pub sweep_text: String,
    /// The base scenario's text.
    pub base_text: String,
    /// The command line's `--set`.
    pub set: Vec<String>,
}

impl Manifest {
    fn new(sweep: &Sweep, title: &str, shard: Shard) -> Self {
        let r = shard.range(sweep.len());
        Self {
            format: MANIFEST_FORMAT.into(),
            software: software(),
            sweep_hash: sweep.hash.clone(),
            title: title.into(),
            shard: shard.k,
            shards: shard.n,
            runs_total: sweep.len(),
            first_run: r.start,
            end_run: r.end,
            done: 0,
            complete: false,
            runs_sha256: None,
            sweep_text: sweep.text.clone(),
            base_text: sweep.base_text.clone(),
            set: sweep.cli_set.clone(),
        }
    }

    fn runs(&self) -> u64 {
        self.end_run.saturating_sub(self.first_run)
    }

    /// Reads `dir/manifest.json`.
    pub fn read(dir: &Path) -> Result<Self, SweepError> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            SweepError::Input(format!(
                "{}: cannot read {MANIFEST} ({e}); is it the output of `amca sweep`?",
                dir.display()
            ))
        })?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| {
            SweepError::Input(format!("{}: not a sweep manifest: {e}", path.display()))
        })?;
        if m.format != MANIFEST_FORMAT && m.format != MANIFEST_FORMAT_V1 {
            return Err(SweepError::Input(format!(
                "{}: format `{}`, expected `{MANIFEST_FORMAT}` (or `{MANIFEST_FORMAT_V1}`)",
                path.display(),
                m.format
            )));
        }
        Ok(m)
    }

    /// The manifest as written (pretty JSON and a newline).
    fn json(&self) -> String {
        // A struct of strings and numbers always serialises.
        let json = serde_json::to_string_pretty(self).unwrap_or_default();
        format!("{json}\n")
    }

    fn write(&self, dir: &Path) -> Result<(), SweepError> {
        let path = dir.join(MANIFEST);
        records::write_atomic(&path, self.json().as_bytes()).map_err(|e| SweepError::io(path, e))
    }
}

/// The software version written to manifests.
pub fn software() -> String {
    format!("amca-sim {}", env!("CARGO_PKG_VERSION"))
}

/// A SHA-256 digest as written in manifests: `sha256:<hex>`.
fn hex(digest: Sha256) -> String {
    use std::fmt::Write as _;
    let mut hex = String::from("sha256:");
    for b in digest.finalize() {
        let _ = write!(hex, "{b:02x}");
    }
    hex
}

/// The SHA-256 of a file's bytes, `sha256:<hex>` (as [`Manifest::runs_sha256`]).
pub fn file_sha256(path: &Path) -> io::Result<String> {
    let mut r = Hashing::new(File::open(path)?);
    io::copy(&mut r, &mut io::sink())?;
    Ok(hex(r.hash))
}

/// A reader or writer that hashes every byte passing through it.
struct Hashing<T> {
    inner: T,
    hash: Sha256,
}

impl<T> Hashing<T> {
    fn new(inner: T) -> Self {
        Self {
            inner,
            hash: Sha256::new(),
        }
    }
}

impl<R: Read> Read for Hashing<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// The manifest's file name.
pub const MANIFEST: &str = "manifest.json";
/// The rows' file name.
pub const RUNS: &str = "runs.csv";
/// The rows being written (append-only, complete lines; renamed to `runs.csv` at the end).
pub const PARTIAL: &str = "runs.csv.partial";
/// The summary's file name.
pub const SUMMARY: &str = "summary.md";
/// The lock file held while a process writes the folder (the one lock of every output
/// folder, [`records::LOCK_FILE`]).
pub const LOCK: &str = records::LOCK_FILE;

/// Why a sweep, a shard or a merge could not be done.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// Bad input: inconsistent shards, a partial output of another sweep, bad rows.
    #[error("{0}")]
    Input(String),
    /// Another process holds the output folder (the message is records').
    #[error("{}", records::OutputError::Locked { dir: dir.clone() })]
    Locked {
        /// The folder.
        dir: PathBuf,
    },
    /// A file could not be read or written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The error.
        #[source]
        source: io::Error,
    },
}

impl SweepError {
    fn io(path: PathBuf, source: io::Error) -> Self {
        SweepError::Io { path, source }
    }
}

impl From<records::OutputError> for SweepError {
    fn from(e: records::OutputError) -> Self {
        match e {
            records::OutputError::Locked { dir } => SweepError::Locked { dir },
            records::OutputError::Io { path, source } => SweepError::io(path, source),
            other => SweepError::io(PathBuf::new(), io::Error::other(other.to_string())),
        }
    }
}

/// What [`run_to_dir`] did.
#[derive(Debug, Clone)]
pub struct ShardOutcome {
    /// The statistics of the shard's runs.
    pub stats: SweepStats,
    /// Runs found already written (by `--resume`).
    pub resumed: u64,
    /// Runs run now.
    pub ran: u64,
    /// The manifest written.
    pub manifest: Manifest,
}

/// Options of [`run_to_dir`].
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads (see [`threads`]).
    pub jobs: usize,
    /// Which runs.
    pub shard: Shard,
    /// Keep the runs a previous, interrupted process wrote to this folder.
    pub resume: bool,
    /// Title of `summary.md`.
    pub title: String,
}

/// Runs shard `options.shard` of `sweep` into `dir` (locked while it runs): the rows are
/// appended to `runs.csv.partial` a batch at a time; at the end it becomes `runs.csv`,
/// committed with `summary.md` and the complete `manifest.json`, `complete.json` last. With
/// `resume`, the complete rows of an earlier partial file of the same sweep and shard are
/// kept (a torn last line is cut) and the shard goes on from there.
/// `progress(done, total)` after each batch.
pub fn run_to_dir(
    sweep: &Sweep,
    dir: &Path,
    options: &RunOptions,
    mut progress: impl FnMut(u64, u64),
) -> Result<ShardOutcome, SweepError> {
    let lock = records::OutputDir::lock(dir)?;
    let mut manifest = Manifest::new(sweep, &options.title, options.shard);
    let range = manifest.first_run..manifest.end_run;
    let mut stats = SweepStats::for_runs(sweep, range.end - range.start);
    let partial = dir.join(PARTIAL);
    let io_err = |e| SweepError::io(partial.clone(), e);
    let mut resumed = 0;
    // The hash of runs.csv, fed every byte of it: the rows kept, then those written.
    let mut hash = Sha256::new();
    if options.resume
        && let Ok(old) = Manifest::read(dir)
    {
        check_same(&old, &manifest, dir)?;
        if old.complete && dir.join(RUNS).exists() {
            // Done already: recount from the rows and rewrite nothing.
            let runs = dir.join(RUNS);
            let (rows, found) = read_rows(sweep, &runs, range.clone(), &mut stats, false)?;
            if let Some(recorded) = &old.runs_sha256
                && *recorded != hex(found)
            {
                return Err(SweepError::Input(format!(
                    "{}: --resume: the file is not the one the shard wrote (its SHA-256 is not \
                     the manifest's runs_sha256); remove the folder, choose another --out, or \
                     drop --resume to start afresh",
                    runs.display()
                )));
            }
            if rows == range.end - range.start {
                // Finished but not committed (written before shards committed complete.json,
                // or killed between the last rename and the marker): commit it now.
                if records::read_complete(dir).is_err() {
                    let summary =
                        lock.create_with(SUMMARY, stats.markdown(&options.title).as_bytes())?;
                    let manifest_file = lock.create_with(MANIFEST, old.json().as_bytes())?;
                    lock.commit_with(vec![summary, manifest_file], &[(RUNS, RUNS)])?;
                }
                progress(rows, rows);
                return Ok(ShardOutcome {
                    stats,
                    resumed: rows,
                    ran: 0,
                    manifest: old,
                });
            }
            stats = SweepStats::for_runs(sweep, range.end - range.start);
        } else if partial.exists() {
            (resumed, hash) = read_rows(sweep, &partial, range.clone(), &mut stats, true)?;
        }
    }
    let mut out = if resumed > 0 {
        Hashing {
            inner: records::open_partial(&partial, true).map_err(io_err)?,
            hash,
        }
    } else {
        manifest.write(dir)?;
        let mut f = Hashing::new(records::open_partial(&partial, false).map_err(io_err)?);
        writeln!(f, "{}", csv_header(sweep)).map_err(io_err)?;
        f
    };
    let total = range.end - range.start;
    progress(resumed, total);
    let mut done = resumed;
    {
        // Write a batch's rows at once, so a kill leaves complete lines but for the last.
        let mut buf = String::with_capacity(1 << 16);
        let mut pending = 0usize;
        let batch = BATCH_PER_THREAD * threads(options.jobs);
        run_range(
            sweep,
            range.start + resumed..range.end,
            options.jobs,
            |row| {
                let record = sweep.record(row);
                let _ = stats.add_record(sweep, &record);
                buf.push_str(&csv_line(&record));
                buf.push('\n');
                pending += 1;
                done += 1;
                if pending == batch || done == total {
                    out.write_all(buf.as_bytes())?;
                    buf.clear();
                    pending = 0;
                    progress(done, total);
                }
                Ok(())
            },
        )
        .map_err(io_err)?;
        out.write_all(buf.as_bytes()).map_err(io_err)?;
    }
    out.inner.sync_all().map_err(io_err)?;
    manifest.done = done;
    manifest.complete = true;
    manifest.runs_sha256 = Some(hex(out.hash));
    // runs.csv (the grown partial file), summary.md and manifest.json committed together,
    // complete.json last.
    let summary = lock.create_with(SUMMARY, stats.markdown(&options.title).as_bytes())?;
    let manifest_file = lock.create_with(MANIFEST, manifest.json().as_bytes())?;
    lock.commit_with(vec![summary, manifest_file], &[(PARTIAL, RUNS)])?;
    Ok(ShardOutcome {
        stats,
        resumed,
        ran: done - resumed,
        manifest,
    })
}

fn check_same(old: &Manifest, new: &Manifest, dir: &Path) -> Result<(), SweepError> {
    if old.sweep_hash != new.sweep_hash {
        return Err(SweepError::Input(format!(
            "{}: --resume: the folder holds runs of another sweep ({}, this one is {}); \
             remove it, choose another --out, or drop --resume to start afresh",
            dir.display(),
            old.sweep_hash,
            new.sweep_hash
        )));
    }
    if (old.shard, old.shards) != (new.shard, new.shards) {
        return Err(SweepError::Input(format!(
            "{}: --resume: the folder holds shard {}/{}, not {}/{}",
            dir.display(),
            old.shard,
            old.shards,
            new.shard,
            new.shards
        )));
    }
    if old.software != new.software {
        return Err(SweepError::Input(format!(
            "{}: --resume: the folder was written by {}, this is {}",
            dir.display(),
            old.software,
            new.software
        )));
    }
    Ok(())
}

/// Reads the rows of `path` (header first) into `stats`, checking that they are the runs
/// `range.start, range.start + 1, …` in order, each as the writer gives it (every cell,
/// [`RowCheck`]); returns their count and the hash of the file. With `cut_torn`, an
/// incomplete last line (no newline: a kill mid-write) is cut off the file first.
fn read_rows(
    sweep: &Sweep,
    path: &Path,
    range: Range<u64>,
    stats: &mut SweepStats,
    cut_torn: bool,
) -> Result<(u64, Sha256), SweepError> {
    let bad = |what: String| SweepError::Input(format!("{}: {what}", path.display()));
    let io_err = |e| SweepError::io(path.to_path_buf(), e);
    if cut_torn {
        // Never cut through a planted symlink (records::open_partial refuses one too).
        if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(bad(
                "is a symbolic link; refusing to resume through it (remove it, or drop --resume)"
                    .into(),
            ));
        }
        let mut f = File::options()
            .read(true)
            .write(true)
            .open(path)
            .map_err(io_err)?;
        let len = f.metadata().map_err(io_err)?.len();
        // Find the last newline from the end, a block at a time.
        let mut end = len;
        let mut keep = 0;
        let mut block = vec![0u8; 1 << 16];
        while end > 0 {
            let start = end.saturating_sub(block.len() as u64);
            let n = (end - start) as usize;
            f.seek(io::SeekFrom::Start(start)).map_err(io_err)?;
            f.read_exact(&mut block[..n]).map_err(io_err)?;
            if let Some(p) = block[..n].iter().rposition(|b| *b == b'\n') {
                keep = start + p as u64 + 1;
                break;
            }
            end = start;
        }
        if keep < len {
            f.set_len(keep).map_err(io_err)?;
        }
        if keep == 0 {
            return Ok((0, Sha256::new())); // killed before the header was complete: start afresh
        }
    }
    let mut problems = Problems::default();
    let scanned = scan_rows(
        &RowCheck::new(sweep),
        &csv_header(sweep),
        path,
        range,
        &mut problems,
        |fields| {
            stats
                .add_record(sweep, fields)
                .map_err(|e| bad(format!("run {}: {e}", fields[0])))
        },
        io_err,
    )?;
    if !problems.is_empty() {
        return Err(SweepError::Input(problems.message(&format!(
            "{}: --resume: its rows are not as `amca sweep` wrote them (remove the folder, \
             choose another --out, or drop --resume to start afresh)",
            path.display()
        ))));
    }
    Ok((scanned.rows, scanned.hash))
}

/// What [`scan_rows`] read.
struct Scanned {
    /// Rows read in sequence (whether or not their cells passed).
    rows: u64,
    /// Whether the reading stopped before the end of the rows (a wrong header, a CSV error,
    /// a row out of sequence).
    stopped: bool,
    /// The hash of the whole file (read to its end in any case).
    hash: Sha256,
}

/// Reads the `runs.csv` at `path`: its first line must be `header`, and its rows the runs
/// `range.start, range.start + 1, …` in order, each with every cell as the writer gives it
/// for its run index ([`RowCheck`]). What is wrong goes to `problems`, naming the line,
/// the run and the column; a wrong header, a CSV error or a row out of sequence ends the
/// reading (the rows after it cannot be placed). `each` gets every row that passed, in
/// order. `read_err` maps a failure to read the file.
fn scan_rows(
    check: &RowCheck<'_>,
    header: &str,
    path: &Path,
    range: Range<u64>,
    problems: &mut Problems,
    mut each: impl FnMut(&[String]) -> Result<(), SweepError>,
    read_err: impl Fn(io::Error) -> SweepError,
) -> Result<Scanned, SweepError> {
    let file = File::open(path).map_err(&read_err)?;
    let mut lines = BufReader::with_capacity(1 << 16, Hashing::new(file));
    let mut first = String::new();
    lines.read_line(&mut first).map_err(&read_err)?;
    let drain = |mut rest: BufReader<Hashing<File>>| -> Result<Sha256, SweepError> {
        io::copy(&mut rest, &mut io::sink()).map_err(&read_err)?;
        Ok(rest.into_inner().hash)
    };
    if first.trim_end_matches('\n') != header {
        problems.push(format!(
            "{}: line 1: its header is not this sweep's (the columns differ)",
            path.display()
        ));
        return Ok(Scanned {
            rows: 0,
            stopped: true,
            hash: drain(lines)?,
        });
    }
    let mut reader = csv_reader(lines);
    let mut record = csv::StringRecord::new();
    let mut fields: Vec<String> = Vec::new();
    let mut expected = range.start;
    let mut stopped = false;
    loop {
        match reader.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => {
                problems.push(format!("{}: not CSV: {e}", path.display()));
                stopped = true;
                break;
            }
        }
        // The csv reader counts lines from the one after the header.
        let line = record.position().map_or(0, csv::Position::line) + 1;
        fields.clear();
        fields.extend(record.iter().map(str::to_string));
        let run = fields.first().map_or("", String::as_str);
        if expected >= range.end || run != expected.to_string() {
            let what = if expected >= range.end {
                format!(
                    "run `{run}` after the last run the file holds ({}..{})",
                    range.start, range.end
                )
            } else {
                format!(
                    "run {run} where run {expected} was expected (the file holds runs {}..{} \
                     in order; rows missing, duplicated, out of order or edited)",
                    range.start, range.end
                )
            };
            problems.push(format!("{}: line {line}: {what}", path.display()));
            stopped = true;
            break;
        }
        if fields.len() != check.width() {
            let what = format!("{} fields, expected {}", fields.len(), check.width());
            problems.row(path, line, expected, &what);
        } else {
            let found = check.row(expected, &fields);
            if found.is_empty() {
                each(&fields)?;
            }
            for (column, what) in found {
                problems.cell(path, line, expected, column, &what);
            }
        }
        expected += 1;
    }
    Ok(Scanned {
        rows: expected - range.start,
        stopped,
        hash: drain(reader.into_inner())?,
    })
}

/// What [`merge_dirs`] did.
#[derive(Debug, Clone)]
pub struct MergeOutcome {
    /// The statistics of all runs.
    pub stats: SweepStats,
    /// The merged manifest (shard 1/1).
    pub manifest: Manifest,
    /// The shard folders whose manifest records no hash of their `runs.csv`
    /// ([`MANIFEST_FORMAT_V1`]): their rows were checked cell by cell, but an edit that
    /// keeps every cell one the writer could have written cannot be seen.
    pub unhashed: Vec<PathBuf>,
}

/// Checks the manifests of the shard folders `inputs` (one sweep, every shard of N exactly
/// once, each complete) and writes into `out` the `runs.csv`, `summary.md` and
/// `manifest.json` the unsharded sweep writes, streaming the rows (memory flat).
///
/// Every row of every shard is checked before anything is committed: its run index in
/// sequence, its variant and varied values against the sweep's plan for that index, its
/// figures against runs.csv's schema ([`crate::runs_csv::check`]); and each `runs.csv`
/// against the SHA-256 its manifest records ([`Manifest::runs_sha256`]). The problems
/// found, up to [`MAX_LISTED_PROBLEMS`](super::MAX_LISTED_PROBLEMS) of them named by
/// file, line, run and column, make one [`SweepError::Input`].
pub fn merge_dirs(inputs: &[PathBuf], out: &Path) -> Result<MergeOutcome, SweepError> {
    let bad = |s: String| SweepError::Input(s);
    if inputs.is_empty() {
        return Err(bad("no shard folders given".into()));
    }
    let mut shards = Vec::new();
    // What is wrong with the shards' files: listed together once the set of shards holds.
    let mut problems = Problems::default();
    for dir in inputs {
        let m = Manifest::read(dir)?;
        // A shard is committed (complete.json) and its files are the sizes it lists.
        if m.complete
            && let Err(e) = records::read_complete(dir)
        {
            // Killed between its last rename and the marker, `--resume` commits it; changed
            // after the commit, it is to be rerun.
            let fix = if dir.join(records::MARKER_FILE).exists() {
                ""
            } else {
                "; finish it with --resume"
            };
            problems.push(format!(
                "{}: the shard's files are not as committed ({e}){fix}",
                dir.display()
            ));
        }
        shards.push((m, dir.clone()));
    }
    let (first, first_dir) = shards[0].clone();
    for (m, dir) in &shards {
        let name = |d: &Path| d.display().to_string();
        if m.sweep_hash != first.sweep_hash {
            return Err(bad(format!(
                "{} is a shard of another sweep than {} ({} vs {})",
                name(dir),
                name(&first_dir),
                m.sweep_hash,
                first.sweep_hash
            )));
        }
        if m.software != first.software {
            return Err(bad(format!(
                "{} was written by {}, {} by {}: rerun the shards with one version",
                name(dir),
                m.software,
                name(&first_dir),
                first.software
            )));
        }
        if m.shards != first.shards || m.runs_total != first.runs_total {
            return Err(bad(format!(
                "{} is shard {}/{} of {} runs, {} is shard {}/{} of {} runs: all shards must come from one split",
                name(dir),
                m.shard,
                m.shards,
                m.runs_total,
                name(&first_dir),
                first.shard,
                first.shards,
                first.runs_total
            )));
        }
        let expect = Shard {
            k: m.shard.max(1),
            n: m.shards.max(1),
        }
        .range(m.runs_total);
        if m.shard == 0 || m.shard > m.shards || (m.first_run..m.end_run) != expect {
            return Err(bad(format!(
                "{}: its manifest says shard {}/{} covers runs {}..{}, which is not that shard's block {}..{}",
                name(dir),
                m.shard,
                m.shards,
                m.first_run,
                m.end_run,
                expect.start,
                expect.end
            )));
        }
        if !m.complete || m.done != m.runs() {
            return Err(bad(format!(
                "{}: shard {}/{} is incomplete ({} of {} runs done); finish it with \
                 `amca sweep SWEEP --shard {}/{} --out {} --resume`",
                name(dir),
                m.shard,
                m.shards,
                m.done,
                m.runs(),
                m.shard,
                m.shards,
                name(dir)
            )));
        }
    }
    shards.sort_by_key(|(m, _)| m.shard);
    // The title of the summary is shard 1's, whatever the order of the arguments.
    let title = shards[0].0.title.clone();
    for w in shards.windows(2) {
        if w[0].0.shard == w[1].0.shard {
            return Err(bad(format!(
                "shard {}/{} is given twice: {} and {}",
                w[0].0.shard,
                w[0].0.shards,
                w[0].1.display(),
                w[1].1.display()
            )));
        }
    }
    let missing: Vec<String> = (1..=first.shards)
        .filter(|k| shards.binary_search_by_key(k, |(m, _)| m.shard).is_err())
        .take(20)
        .map(|k| {
            let r = Shard { k, n: first.shards }.range(first.runs_total);
            format!("{k}/{} (runs {}..{})", first.shards, r.start, r.end)
        })
        .collect();
    if !missing.is_empty() {
        let more = first.shards as usize - shards.len();
        return Err(bad(format!(
            "{more} shard{} missing: {}{}",
            if more == 1 { " is" } else { "s are" },
            missing.join(", "),
            if more > missing.len() { ", …" } else { "" }
        )));
    }
    let sweep = Sweep::from_texts(
        &first.sweep_text,
        &first.base_text,
        &SweepOptions {
            set: first.set.clone(),
            max_runs: Some(u64::MAX),
        },
    )
    .map_err(|e| {
        bad(format!(
            "{}: the sweep in its manifest: {e}",
            first_dir.display()
        ))
    })?;
    if sweep.hash != first.sweep_hash || sweep.len() != first.runs_total {
        return Err(bad(format!(
            "{}: the manifest's sweep text does not match its hash (edited by hand?)",
            first_dir.display()
        )));
    }
    for (_, dir) in &shards {
        if same_dir(dir, out) {
            return Err(bad(format!(
                "--out {} is one of the shard folders; merge into another folder",
                out.display()
            )));
        }
    }
    let mut unhashed = Vec::new();
    for (m, dir) in &shards {
        if m.runs_sha256.is_none() {
            if m.format == MANIFEST_FORMAT_V1 {
                unhashed.push(dir.clone());
            } else {
                problems.push(format!(
                    "{}: a complete manifest of format `{}` records runs_sha256, this one \
                     does not (edited?)",
                    dir.join(MANIFEST).display(),
                    m.format
                ));
            }
        }
    }
    let lock = records::OutputDir::lock(out)?;
    let runs_path = out.join(RUNS);
    let io_out = |e| SweepError::io(runs_path.clone(), e);
    let staged = lock.create(RUNS)?;
    let mut w = csv_writer(Hashing::new(staged));
    w.write_record(sweep.columns())
        .map_err(|e| io_out(e.into()))?;
    let mut stats = SweepStats::new(&sweep);
    let check = RowCheck::new(&sweep);
    let header = csv_header(&sweep);
    for (m, dir) in &shards {
        let path = dir.join(RUNS);
        let mark = problems.mark();
        let scanned = scan_rows(
            &check,
            &header,
            &path,
            m.first_run..m.end_run,
            &mut problems,
            |fields| {
                stats.add_record(&sweep, fields).map_err(|e| {
                    SweepError::Input(format!("{}: run {}: {e}", path.display(), fields[0]))
                })?;
                w.write_record(fields).map_err(|e| io_out(e.into()))
            },
            |e| SweepError::Input(format!("{}: cannot read: {e}", path.display())),
        )?;
        if !scanned.stopped && scanned.rows != m.runs() {
            problems.push(format!(
                "{}: holds runs {}..{}, its manifest says {}..{}: rows are missing",
                path.display(),
                m.first_run,
                m.first_run + scanned.rows,
                m.first_run,
                m.end_run
            ));
        }
        let found = hex(scanned.hash);
        if let Some(recorded) = &m.runs_sha256
            && *recorded != found
        {
            problems.insert(
                mark,
                format!(
                    "{}: not the file the shard wrote: its SHA-256 is {found}, its manifest \
                     records {recorded}",
                    path.display()
                ),
            );
        }
    }
    if !problems.is_empty() {
        // Nothing is committed: the staged runs.csv is removed with `w`.
        return Err(SweepError::Input(problems.message(
            "the shards are not as `amca sweep` wrote them (edited or damaged; rerun the \
             shards named with `amca sweep SWEEP --shard K/N --out DIR`)",
        )));
    }
    let hashed = w
        .into_inner()
        .map_err(|e| io_out(io::Error::other(e.to_string())))?;
    let runs = hashed.inner;
    let mut manifest = first.clone();
    manifest.format = MANIFEST_FORMAT.into();
    manifest.runs_sha256 = Some(hex(hashed.hash));
    manifest.title = title;
    manifest.shard = 1;
    manifest.shards = 1;
    manifest.first_run = 0;
    manifest.end_run = first.runs_total;
    manifest.done = first.runs_total;
    manifest.complete = true;
    // runs.csv, summary.md and manifest.json committed together, complete.json last.
    let summary = lock.create_with(SUMMARY, stats.markdown(&manifest.title).as_bytes())?;
    let manifest_file = lock.create_with(MANIFEST, manifest.json().as_bytes())?;
    lock.commit(vec![runs, summary, manifest_file])?;
    Ok(MergeOutcome {
        stats,
        manifest,
        unhashed,
    })
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}
