//! The check of `runs.csv` rows read back (by `amca merge` and `--resume`): every cell of
//! a row against what the writer gives for its run index — the variant and the varied
//! values by the sweep's plan ([`Sweep::point`]), the figures by the schema
//! ([`runs_csv::check`]) — and the bounded list of problems found.

use super::plan::Sweep;
use crate::runs_csv::{self, Cell, FIGURES};
use std::path::Path;

/// Most problems a refused merge or resume lists (the rest are counted).
pub const MAX_LISTED_PROBLEMS: usize = 20;

/// Checks rows of one sweep: the column names and the plan, computed once.
pub(super) struct RowCheck<'a> {
    sweep: &'a Sweep,
    columns: Vec<String>,
}

impl<'a> RowCheck<'a> {
    pub(super) fn new(sweep: &'a Sweep) -> Self {
        Self {
            sweep,
            columns: sweep.columns(),
        }
    }

    /// The number of fields of a row.
    pub(super) fn width(&self) -> usize {
        self.columns.len()
    }

    /// The problems of the fields of run `index`'s row (its field count and its run index
    /// are the caller's to check): `(column, what)` in column order.
    pub(super) fn row(&self, index: u64, fields: &[String]) -> Vec<(&str, String)> {
        let mut problems = Vec::new();
        if fields.len() != self.columns.len() {
            return problems;
        }
        let (variant, values) = self.sweep.point(index);
        let mut varied: Vec<Cell> = Vec::new();
        self.sweep
            .varied_cells(&self.sweep.variants[variant].name, &values, &mut varied);
        for (k, cell) in varied.iter().enumerate() {
            let expected = cell.to_csv();
            let got = &fields[1 + k];
            if *got != expected {
                problems.push((
                    self.columns[1 + k].as_str(),
                    format!("`{got}`, but the sweep's plan gives `{expected}` for run {index}"),
                ));
            }
        }
        let first = 1 + varied.len();
        let figures: Vec<&str> = fields[first..].iter().map(String::as_str).collect();
        for p in runs_csv::check(&figures) {
            problems.push((FIGURES[p.figure].name, p.what));
        }
        problems
    }
}

/// Problems found in the rows of one or more files: the first [`MAX_LISTED_PROBLEMS`]
/// kept, the rest counted.
#[derive(Debug, Default)]
pub(super) struct Problems {
    listed: Vec<String>,
    total: u64,
}

impl Problems {
    pub(super) fn push(&mut self, problem: String) {
        self.total += 1;
        if self.listed.len() < MAX_LISTED_PROBLEMS {
            self.listed.push(problem);
        }
    }

    /// A problem of the row at `line` (1-based, of `path`) of run `run`.
    pub(super) fn row(&mut self, path: &Path, line: u64, run: u64, what: &str) {
        self.push(format!(
            "{}: line {line} (run {run}): {what}",
            path.display()
        ));
    }

    /// A problem of one cell.
    pub(super) fn cell(&mut self, path: &Path, line: u64, run: u64, column: &str, what: &str) {
        self.push(format!(
            "{}: line {line} (run {run}), column `{column}`: {what}",
            path.display()
        ));
    }

    /// Where the problems of a file begin (for [`Problems::insert`]).
    pub(super) fn mark(&self) -> usize {
        self.listed.len()
    }

    /// A problem listed before those found since `mark` (a file's hash before its rows).
    pub(super) fn insert(&mut self, mark: usize, problem: String) {
        self.total += 1;
        if mark < MAX_LISTED_PROBLEMS {
            self.listed.insert(mark, problem);
            self.listed.truncate(MAX_LISTED_PROBLEMS);
        }
    }

    pub(super) fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// The problems as one message: a headline, then one problem a line.
    pub(super) fn message(&self, headline: &str) -> String {
        let mut m = format!(
            "{headline}: {} problem{}",
            self.total,
            if self.total == 1 { "" } else { "s" }
        );
        if self.total > self.listed.len() as u64 {
            m += &format!(", the first {}", self.listed.len());
        }
        for p in &self.listed {
            m += "\n  ";
            m += p;
        }
        if self.total > self.listed.len() as u64 {
            m += &format!("\n  … and {} more", self.total - self.listed.len() as u64);
        }
        m
    }
}
