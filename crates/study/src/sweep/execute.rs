//! Running a plan: runs in parallel batches, streamed out in index order as runs.csv rows.

use super::plan::{RunRow, Sweep};
use crate::engine::run_indexed;
use std::io::{self, Read, Write};
use std::ops::Range;

pub(super) fn csv_writer<W: Write>(w: W) -> csv::Writer<W> {
    csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .quote_style(csv::QuoteStyle::Necessary)
        .from_writer(w)
}

pub(super) fn csv_reader<R: Read>(r: R) -> csv::Reader<R> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(r)
}

/// The `runs.csv` header line (without the newline).
pub fn csv_header(sweep: &Sweep) -> String {
    csv_line(&sweep.columns())
}

/// One `runs.csv` row (without the newline).
pub fn csv_row(sweep: &Sweep, row: &RunRow) -> String {
    csv_line(&sweep.record(row))
}

pub(super) fn csv_line(fields: &[String]) -> String {
    let mut w = csv_writer(Vec::new());
    let _ = w.write_record(fields);
    let mut bytes = w.into_inner().unwrap_or_default();
    bytes.pop();
    String::from_utf8(bytes).unwrap_or_default()
}

/// Runs every run of `sweep` on `jobs` threads (see [`crate::engine::threads`]), calling `each` with the
/// rows in index order; memory stays bounded (batches of 64 runs per thread).
pub fn run_sweep(
    sweep: &Sweep,
    jobs: usize,
    each: impl FnMut(&RunRow) -> io::Result<()>,
) -> io::Result<()> {
    run_range(sweep, 0..sweep.len(), jobs, each)
}

/// [`run_sweep`] over the runs `range` only (through [`crate::engine::run_indexed`]).
pub fn run_range(
    sweep: &Sweep,
    range: Range<u64>,
    jobs: usize,
    mut each: impl FnMut(&RunRow) -> io::Result<()>,
) -> io::Result<()> {
    let end = range.end.min(sweep.len());
    run_indexed(
        range.start..end.max(range.start),
        jobs,
        |i| sweep.run_one(i),
        |_, r| each(&r),
    )
}
