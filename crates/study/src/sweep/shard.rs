//! Shards, manifests, output folders, merge.

use super::execute::{csv_header, csv_line, csv_reader, csv_writer, run_range};
use super::plan::{Sweep, SweepOptions};
use super::stats::SweepStats;
use crate::engine::{BATCH_PER_THREAD, threads};
use serde::{Deserialize, Serialize};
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

/// The format tag of a manifest.
pub const MANIFEST_FORMAT: &str = "amca-sweep-shard/1";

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
        if m.format != MANIFEST_FORMAT {
            return Err(SweepError::Input(format!(
                "{}: format `{}`, expected `{MANIFEST_FORMAT}`",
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
    if options.resume
        && let Ok(old) = Manifest::read(dir)
    {
        check_same(&old, &manifest, dir)?;
        if old.complete && dir.join(RUNS).exists() {
            // Done already: recount from the rows and rewrite nothing.
            let rows = read_rows(sweep, &dir.join(RUNS), range.clone(), &mut stats, false)?;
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
            resumed = read_rows(sweep, &partial, range.clone(), &mut stats, true)?;
        }
    }
    let mut out = if resumed > 0 {
        records::open_partial(&partial, true).map_err(io_err)?
    } else {
        manifest.write(dir)?;
        let mut f = records::open_partial(&partial, false).map_err(io_err)?;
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
    out.sync_all().map_err(io_err)?;
    drop(out);
    manifest.done = done;
    manifest.complete = true;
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
/// `range.start, range.start + 1, …` in order; returns their count. With `cut_torn`, an
/// incomplete last line (no newline: a kill mid-write) is cut off the file first.
fn read_rows(
    sweep: &Sweep,
    path: &Path,
    range: Range<u64>,
    stats: &mut SweepStats,
    cut_torn: bool,
) -> Result<u64, SweepError> {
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
            return Ok(0); // killed before the header was complete: start afresh
        }
    }
    let file = File::open(path).map_err(io_err)?;
    let mut lines = BufReader::with_capacity(1 << 16, file);
    let mut header = String::new();
    lines.read_line(&mut header).map_err(io_err)?;
    if header.trim_end_matches('\n') != csv_header(sweep) {
        return Err(bad(
            "its header is not this sweep's (the columns differ)".to_string()
        ));
    }
    let mut reader = csv_reader(lines);
    let mut record = csv::StringRecord::new();
    let mut fields: Vec<String> = Vec::new();
    let mut expected = range.start;
    while reader
        .read_record(&mut record)
        .map_err(|e| bad(format!("not CSV: {e}")))?
    {
        fields.clear();
        fields.extend(record.iter().map(str::to_string));
        let line = expected - range.start + 2;
        if fields.first().map(String::as_str) != Some(&expected.to_string()) {
            return Err(bad(format!(
                "line {line}: run {} where run {expected} was expected (rows missing, duplicated or out of order)",
                fields.first().map_or("", String::as_str)
            )));
        }
        if expected >= range.end {
            return Err(bad(format!(
                "line {line}: run {expected} is outside the shard's runs {}..{}",
                range.start, range.end
            )));
        }
        stats
            .add_record(sweep, &fields)
            .map_err(|e| bad(format!("line {line}: {e}")))?;
        expected += 1;
    }
    Ok(expected - range.start)
}

/// What [`merge_dirs`] did.
#[derive(Debug, Clone)]
pub struct MergeOutcome {
    /// The statistics of all runs.
    pub stats: SweepStats,
    /// The merged manifest (shard 1/1).
    pub manifest: Manifest,
}

/// Checks the manifests of the shard folders `inputs` (one sweep, every shard of N exactly
/// once, each complete) and writes into `out` the `runs.csv`, `summary.md` and
/// `manifest.json` the unsharded sweep writes, streaming the rows (memory flat).
pub fn merge_dirs(inputs: &[PathBuf], out: &Path) -> Result<MergeOutcome, SweepError> {
    let bad = |s: String| SweepError::Input(s);
    if inputs.is_empty() {
        return Err(bad("no shard folders given".into()));
    }
    let mut shards = Vec::new();
    for dir in inputs {
        let m = Manifest::read(dir)?;
        // A shard is committed (complete.json) and its files are the sizes it lists.
        if m.complete
            && let Err(e) = records::read_complete(dir)
        {
            return Err(bad(format!(
                "{}: the shard's files are not as committed ({e}); rerun it with --resume",
                dir.display()
            )));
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
    let lock = records::OutputDir::lock(out)?;
    let runs_path = out.join(RUNS);
    let io_out = |e| SweepError::io(runs_path.clone(), e);
    let staged = lock.create(RUNS)?;
    let mut w = csv_writer(staged);
    w.write_record(sweep.columns())
        .map_err(|e| io_out(e.into()))?;
    let mut stats = SweepStats::new(&sweep);
    for (m, dir) in &shards {
        let path = dir.join(RUNS);
        let bad_row = |what: String| SweepError::Input(format!("{}: {what}", path.display()));
        let file = File::open(&path).map_err(|e| bad_row(format!("cannot read: {e}")))?;
        let mut lines = BufReader::with_capacity(1 << 16, file);
        let mut header = String::new();
        lines
            .read_line(&mut header)
            .map_err(|e| bad_row(format!("cannot read: {e}")))?;
        if header.trim_end_matches('\n') != csv_header(&sweep) {
            return Err(bad_row("its header is not this sweep's".into()));
        }
        let mut reader = csv_reader(lines);
        let mut record = csv::StringRecord::new();
        let mut fields: Vec<String> = Vec::new();
        let mut expected = m.first_run;
        while reader
            .read_record(&mut record)
            .map_err(|e| bad_row(format!("not CSV: {e}")))?
        {
            fields.clear();
            fields.extend(record.iter().map(str::to_string));
            if expected >= m.end_run || fields.first() != Some(&expected.to_string()) {
                return Err(bad_row(format!(
                    "run {} where run {expected} was expected (shard {}/{} holds runs {}..{}; rows missing, duplicated or edited)",
                    fields.first().map_or("", String::as_str),
                    m.shard,
                    m.shards,
                    m.first_run,
                    m.end_run
                )));
            }
            stats
                .add_record(&sweep, &fields)
                .map_err(|e| bad_row(format!("run {expected}: {e}")))?;
            w.write_record(&fields).map_err(|e| io_out(e.into()))?;
            expected += 1;
        }
        if expected != m.end_run {
            return Err(bad_row(format!(
                "holds runs {}..{expected}, its manifest says {}..{}: rows are missing",
                m.first_run, m.first_run, m.end_run
            )));
        }
    }
    let runs = w
        .into_inner()
        .map_err(|e| io_out(io::Error::other(e.to_string())))?;
    let mut manifest = first.clone();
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
    Ok(MergeOutcome { stats, manifest })
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}
