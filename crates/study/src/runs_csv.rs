//! The schema of a sweep's `runs.csv`, defined once: one [`Figure`] per column after the
//! run index and the varied values, with its kind, unit, meaning and how it is computed
//! from a run's [`Summary`].
//!
//! Everything that writes or reads `runs.csv` derives from [`FIGURES`]: the sweep's
//! writer ([`crate::sweep::Sweep::cells`]), its statistics (`summary.md`, by name), the
//! check of rows read back ([`check`]: `amca merge`, `--resume`), the Python package's
//! `amca.sweep` rows, the viewer's list of result columns and `amca sweep --help`. A new
//! column is one entry here: how it is written ([`Figure::of`], [`Figure::invalid`]) and
//! how it reads back ([`Figure::read`]).
//!
//! ```
//! let names: Vec<&str> = study::runs_csv::FIGURES.iter().map(|f| f.name).collect();
//! assert_eq!(names[0], "status");
//! assert!(names.contains(&"verdict") && names.contains(&"verdict_failed"));
//! ```

use sim::{Criterion, FailureCause, RunStatus, Summary};

/// How a cell reads back (and what an empty cell means).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A whole number.
    Integer,
    /// A float in shortest round-trip form; empty when the run has none (NaN in Python).
    Number,
    /// Text; empty when absent (None in Python).
    Text,
    /// `true` or `false`.
    Bool,
    /// A TOML value as written in the sweep (a varied value).
    Value,
}

/// One cell of `runs.csv`, typed.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// Nothing (a number the run does not have, or text that is absent).
    Empty,
    /// A whole number.
    Integer(u64),
    /// A float.
    Number(f64),
    /// Text.
    Text(String),
    /// A flag.
    Bool(bool),
    /// A varied TOML value.
    Value(toml::Value),
}

impl Cell {
    /// The cell as written in `runs.csv` (before CSV quoting): floats as Rust's `{}`,
    /// text with control characters made spaces, so that a record is one line.
    pub fn to_csv(&self) -> String {
        match self {
            Cell::Empty => String::new(),
            Cell::Integer(i) => i.to_string(),
            Cell::Number(x) => x.to_string(),
            Cell::Text(s) => one_line(s),
            Cell::Bool(b) => b.to_string(),
            Cell::Value(toml::Value::String(s)) => one_line(s),
            Cell::Value(v) => v.to_string(),
        }
    }
}

fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// One column of `runs.csv` computed from a run.
pub struct Figure {
    /// The column name.
    pub name: &'static str,
    /// How it reads back.
    pub kind: Kind,
    /// Its unit (empty for text and flags).
    pub unit: &'static str,
    /// What it is.
    pub what: &'static str,
    /// Its value for a run that was simulated.
    pub of: fn(&Summary) -> Cell,
    /// Its value for a run whose scenario could not be built (the message given).
    pub invalid: fn(&str) -> Cell,
    /// Reads the cell of a simulated run back into a summary (the inverse of
    /// [`Figure::of`]), refusing what the writer cannot have written: a value not of its
    /// kind, out of its range, not finite where `of` writes a finite number, a name not of
    /// its enum. `None` for a figure derived from the others (`claims_hold`), which
    /// [`check`] recomputes instead.
    pub read: Option<Read>,
}

/// How a [`Figure`] reads a cell back into a summary (an error says what is wrong).
pub type Read = fn(&str, &mut Summary) -> Result<(), String>;

impl std::fmt::Debug for Figure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Figure").field("name", &self.name).finish()
    }
}

/// The `status` of a run whose scenario could not be built.
pub const INVALID: &str = "invalid";

fn empty(_: &str) -> Cell {
    Cell::Empty
}

fn opt(x: Option<f64>) -> Cell {
    x.map_or(Cell::Empty, Cell::Number)
}

fn number(x: &str) -> Result<f64, String> {
    x.parse::<f64>()
        .map_err(|_| format!("{} is not a number", shown(x)))
}

/// A magnitude the writer computes from recorded steps: finite and ≥ 0.
fn magnitude(x: &str) -> Result<f64, String> {
    match number(x)? {
        v if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("`{x}` is not a finite number ≥ 0")),
    }
}

/// A magnitude at the last step: [`magnitude`], or NaN when the run has no step (it
/// stopped before its first).
fn last_magnitude(x: &str) -> Result<f64, String> {
    match number(x)? {
        v if v.is_nan() || (v.is_finite() && v >= 0.0) => Ok(v),
        _ => Err(format!(
            "`{x}` is neither a finite number ≥ 0 nor NaN (no step)"
        )),
    }
}

/// A time of the run, s: finite and ≥ 0; empty when the run has none.
fn time(x: &str) -> Result<Option<f64>, String> {
    if x.is_empty() {
        return Ok(None);
    }
    match number(x)? {
        v if v.is_finite() && v >= 0.0 => Ok(Some(v)),
        _ => Err(format!("`{x}` is not a time (a finite number ≥ 0)")),
    }
}

fn names<T: Copy>(all: &[T], name: fn(T) -> &'static str) -> String {
    all.iter().map(|v| name(*v)).collect::<Vec<_>>().join(", ")
}

/// Every column after the run index and the varied values, in file order. New columns
/// are only appended, so readers by position keep working.
pub const FIGURES: &[Figure] = &[
    Figure {
        name: "status",
        kind: Kind::Text,
        unit: "",
        what: "ok (reached its duration), failed (stopped early) or invalid (the scenario could not be built)",
        of: |s| Cell::Text(s.status.as_str().into()),
        invalid: |_| Cell::Text(INVALID.into()),
        read: Some(|x, s| {
            s.status = RunStatus::parse(x).ok_or_else(|| {
                format!(
                    "{} is not a status (one of {}, {INVALID})",
                    shown(x),
                    names(&RunStatus::ALL, RunStatus::as_str)
                )
            })?;
            Ok(())
        }),
    },
    Figure {
        name: "failure_cause",
        kind: Kind::Text,
        unit: "",
        what: "why it stopped (summary.json failure_cause), or why the scenario is invalid",
        of: |s| {
            s.failure_cause
                .map_or(Cell::Empty, |c| Cell::Text(c.as_str().into()))
        },
        invalid: |msg| Cell::Text(msg.into()),
        read: Some(|x, s| {
            s.failure_cause = match x {
                "" => None,
                x => Some(FailureCause::parse(x).ok_or_else(|| {
                    format!(
                        "`{x}` is not a failure cause (one of {})",
                        names(&FailureCause::ALL, FailureCause::as_str)
                    )
                })?),
            };
            Ok(())
        }),
    },
    Figure {
        name: "failure_time",
        kind: Kind::Number,
        unit: "s",
        what: "when it stopped",
        of: |s| opt(s.failure_time),
        invalid: empty,
        read: Some(|x, s| {
            s.failure_time = time(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "max_e1",
        kind: Kind::Number,
        unit: "px",
        what: "max_t |e_1|",
        of: |s| Cell::Number(s.max_abs_error[0]),
        invalid: empty,
        read: Some(|x, s| {
            s.max_abs_error[0] = magnitude(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "max_e2",
        kind: Kind::Number,
        unit: "px",
        what: "max_t |e_2|",
        of: |s| Cell::Number(s.max_abs_error[1]),
        invalid: empty,
        read: Some(|x, s| {
            s.max_abs_error[1] = magnitude(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "final_e1",
        kind: Kind::Number,
        unit: "px",
        what: "|e_1| at the last step",
        of: |s| Cell::Number(s.final_abs_error[0]),
        invalid: empty,
        read: Some(|x, s| {
            s.final_abs_error[0] = last_magnitude(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "final_e2",
        kind: Kind::Number,
        unit: "px",
        what: "|e_2| at the last step",
        of: |s| Cell::Number(s.final_abs_error[1]),
        invalid: empty,
        read: Some(|x, s| {
            s.final_abs_error[1] = last_magnitude(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "rms_e",
        kind: Kind::Number,
        unit: "px",
        what: "RMS over the run of ‖e‖",
        of: |s| Cell::Number(s.rms_error),
        invalid: empty,
        read: Some(|x, s| {
            s.rms_error = magnitude(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "settling_time",
        kind: Kind::Number,
        unit: "s",
        what: "the settling time (summary.json verdict.settling_time): after it ‖y_true − y_f‖ ≤ verdict.tolerance until the end (empty: never)",
        of: |s| opt(s.verdict.settling_time),
        invalid: empty,
        read: Some(|x, s| {
            s.verdict.settling_time = time(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "max_u1",
        kind: Kind::Number,
        unit: "V",
        what: "max_t |u_1|",
        of: |s| Cell::Number(s.max_abs_volts[0]),
        invalid: empty,
        read: Some(|x, s| {
            s.max_abs_volts[0] = magnitude(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "max_u2",
        kind: Kind::Number,
        unit: "V",
        what: "max_t |u_2|",
        of: |s| Cell::Number(s.max_abs_volts[1]),
        invalid: empty,
        read: Some(|x, s| {
            s.max_abs_volts[1] = magnitude(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "saturated_fraction",
        kind: Kind::Number,
        unit: "",
        what: "fraction of steps with an axis saturated",
        of: |s| Cell::Number(s.saturated_fraction),
        invalid: empty,
        read: Some(|x, s| {
            s.saturated_fraction = match number(x)? {
                v if (0.0..=1.0).contains(&v) => v,
                _ => return Err(format!("`{x}` is not a fraction in [0, 1]")),
            };
            Ok(())
        }),
    },
    Figure {
        name: "final_position_e1",
        kind: Kind::Number,
        unit: "px",
        what: "|y_true,1 − y_f,1| at the end",
        of: |s| Cell::Number(s.final_position_error[0]),
        invalid: empty,
        read: Some(|x, s| {
            s.final_position_error[0] = last_magnitude(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "final_position_e2",
        kind: Kind::Number,
        unit: "px",
        what: "|y_true,2 − y_f,2| at the end",
        of: |s| Cell::Number(s.final_position_error[1]),
        invalid: empty,
        read: Some(|x, s| {
            s.final_position_error[1] = last_magnitude(x)?;
            Ok(())
        }),
    },
    Figure {
        name: "claims_hold",
        kind: Kind::Bool,
        unit: "",
        what: "the paper's claims check (Summary::claims_hold): finished, final max |e| < 1 px, never saturated",
        of: |s| Cell::Bool(s.claims_hold()),
        invalid: |_| Cell::Bool(false),
        // Derived: check() recomputes it with Summary::claims_hold.
        read: None,
    },
    Figure {
        name: "verdict",
        kind: Kind::Text,
        unit: "",
        what: "the task verdict (summary.json verdict): pass or fail",
        of: |s| Cell::Text(if s.verdict.pass { "pass" } else { "fail" }.into()),
        invalid: |_| Cell::Text("fail".into()),
        read: Some(|x, s| {
            s.verdict.pass = match x {
                "pass" => true,
                "fail" => false,
                x => return Err(format!("{} is not a verdict (pass or fail)", shown(x))),
            };
            Ok(())
        }),
    },
    Figure {
        name: "verdict_failed",
        kind: Kind::Text,
        unit: "",
        what: "the failed verdict criteria, `;`-separated (empty when it passes; `invalid` for an invalid run)",
        of: |s| match s.verdict.failed_names(";") {
            names if names.is_empty() => Cell::Empty,
            names => Cell::Text(names),
        },
        invalid: |_| Cell::Text(INVALID.into()),
        read: Some(|x, s| {
            s.verdict.failed.clear();
            if x.is_empty() {
                return Ok(());
            }
            let rank = |c: Criterion| Criterion::ALL.iter().position(|a| *a == c);
            for name in x.split(';') {
                let c = Criterion::parse(name).ok_or_else(|| {
                    format!(
                        "`{name}` is not a verdict criterion (one of {})",
                        names(&Criterion::ALL, Criterion::as_str)
                    )
                })?;
                // The verdict lists its failed criteria in the order it judges them, once.
                if let Some(last) = s.verdict.failed.last()
                    && rank(*last) >= rank(c)
                {
                    return Err(format!(
                        "`{x}`: the criteria are listed once each, in the order {}",
                        names(&Criterion::ALL, Criterion::as_str)
                    ));
                }
                s.verdict.failed.push(c);
            }
            Ok(())
        }),
    },
];

/// The position of the figure `name` in [`FIGURES`]; panics when it has none (a compile-time
/// error where it is evaluated in a `const`; the statistics' names are checked by a test
/// that runs every figure through them).
pub const fn position(name: &str) -> usize {
    let mut i = 0;
    while i < FIGURES.len() {
        if same(FIGURES[i].name.as_bytes(), name.as_bytes()) {
            return i;
        }
        i += 1;
    }
    panic!("no such runs.csv figure")
}

const fn same(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The figures of a run: its summary, or the message of why its scenario is invalid.
pub fn cells(result: &Result<Summary, String>) -> impl Iterator<Item = Cell> + '_ {
    FIGURES.iter().map(move |f| match result {
        Ok(s) => (f.of)(s),
        Err(msg) => (f.invalid)(msg),
    })
}

/// What is wrong with one cell of a `runs.csv` record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// The figure's position in [`FIGURES`].
    pub figure: usize,
    /// What is wrong: the value, quoted, and why.
    pub what: String,
}

/// A summary holding nothing, that [`Figure::read`] fills in.
fn blank_summary() -> Summary {
    Summary {
        status: RunStatus::Ok,
        failure: None,
        failure_cause: None,
        failure_time: None,
        steps: 0,
        simulated_time: 0.0,
        max_abs_error: [0.0; 2],
        final_abs_error: [0.0; 2],
        rms_error: 0.0,
        max_abs_error_after_tf: [0.0; 2],
        final_position_error: [0.0; 2],
        max_abs_volts: [0.0; 2],
        saturated_fraction: 0.0,
        final_theta_hat: Vec::new(),
        true_theta: Vec::new(),
        wall_time: 0.0,
        verdict: sim::Verdict::default(),
    }
}

/// Checks the figure cells of one `runs.csv` record (one per [`FIGURES`], as read back
/// from the file) against what [`cells`] can write; returns every problem, in column order.
///
/// - An invalid run (`status` = [`INVALID`]) must have exactly the cells
///   [`Figure::invalid`] gives for its message (the `failure_cause` cell).
/// - A simulated run's cells are read back ([`Figure::read`]: kinds, ranges, finiteness,
///   enum names) and written again by [`Figure::of`]: each cell must be the very text the
///   writer gives (numbers in shortest round-trip form, `1` not `1.0`), and a derived cell
///   (`claims_hold`, by [`Summary::claims_hold`]) what the row's other cells imply.
/// - What the simulator's summary guarantees between cells: a run that finished has no
///   `failure_cause` and no `failure_time` and one that stopped early has both
///   (`SummaryAccumulator::finish`); the verdict passes exactly when no criterion failed,
///   and its `finished` criterion fails exactly when the run stopped early
///   (`VerdictAccumulator::finish`).
///
/// ```
/// use study::runs_csv::{FIGURES, check, position};
/// let mut row = vec![""; FIGURES.len()];
/// row[position("status")] = "invalid";
/// row[position("failure_cause")] = "bad gains";
/// row[position("claims_hold")] = "false";
/// row[position("verdict")] = "fail";
/// row[position("verdict_failed")] = "invalid";
/// assert!(check(&row).is_empty());
/// row[position("claims_hold")] = "true";
/// assert_eq!(check(&row)[0].figure, position("claims_hold"));
/// ```
pub fn check(cells: &[&str]) -> Vec<Problem> {
    let mut problems = Vec::new();
    if cells.len() != FIGURES.len() {
        // The caller counts fields; this is only a guard.
        problems.push(Problem {
            figure: 0,
            what: format!("{} figure cells, expected {}", cells.len(), FIGURES.len()),
        });
        return problems;
    }
    let cell = |name: &str| cells[position(name)];
    let mut problem = |figure: usize, what: String| problems.push(Problem { figure, what });
    if cell("status") == INVALID {
        let message = cell("failure_cause");
        for (k, f) in FIGURES.iter().enumerate() {
            let expected = (f.invalid)(message).to_csv();
            if cells[k] != expected {
                problem(
                    k,
                    format!(
                        "{}: an invalid run has {}",
                        shown(cells[k]),
                        shown(&expected)
                    ),
                );
            }
        }
        return problems;
    }
    let mut summary = blank_summary();
    let mut unread = false;
    for (k, f) in FIGURES.iter().enumerate() {
        match f.read {
            Some(read) => {
                if let Err(e) = read(cells[k], &mut summary) {
                    problem(k, e);
                    unread = true;
                }
            }
            None if f.kind == Kind::Bool && !matches!(cells[k], "true" | "false") => {
                problem(
                    k,
                    format!("{} is not a flag (true or false)", shown(cells[k])),
                );
                unread = true;
            }
            None => {}
        }
    }
    if unread {
        // What the other cells imply cannot be told.
        return problems;
    }
    for (k, f) in FIGURES.iter().enumerate() {
        let expected = (f.of)(&summary).to_csv();
        if cells[k] != expected {
            problem(
                k,
                match f.read {
                    None => format!(
                        "{}, but the run's other cells give {} ({})",
                        shown(cells[k]),
                        shown(&expected),
                        f.what
                    ),
                    Some(_) => format!(
                        "{} is not as the writer writes it ({})",
                        shown(cells[k]),
                        shown(&expected)
                    ),
                },
            );
        }
    }
    let stopped_early = summary.status != RunStatus::Ok;
    if summary.failure_cause.is_some() != stopped_early {
        problem(
            position("failure_cause"),
            if stopped_early {
                format!("empty, but the run's status is `{}`", summary.status)
            } else {
                format!("`{}` for a run that finished", cell("failure_cause"))
            },
        );
    }
    if summary.failure_time.is_some() != stopped_early {
        problem(
            position("failure_time"),
            if stopped_early {
                format!("empty, but the run's status is `{}`", summary.status)
            } else {
                format!("`{}` for a run that finished", cell("failure_time"))
            },
        );
    }
    if summary.verdict.pass != summary.verdict.failed.is_empty() {
        problem(
            position("verdict"),
            format!(
                "{}, but the failed criteria (verdict_failed) are {}",
                shown(cell("verdict")),
                shown(cell("verdict_failed"))
            ),
        );
    }
    if summary.verdict.fails(Criterion::Finished) != stopped_early {
        problem(
            position("verdict_failed"),
            format!(
                "{}: the `finished` criterion fails exactly when the run stopped early, and its status is `{}`",
                shown(cell("verdict_failed")),
                summary.status
            ),
        );
    }
    problems
}

/// A cell's text for a message: quoted, or "empty".
fn shown(text: &str) -> String {
    if text.is_empty() {
        "empty".into()
    } else {
        format!("`{text}`")
    }
}

/// The column list for `--help`: the names, comma-separated, wrapped at `width`.
pub fn names_wrapped(width: usize) -> String {
    let mut out = String::new();
    let mut line = 0;
    for (k, f) in FIGURES.iter().enumerate() {
        let piece = if k + 1 < FIGURES.len() {
            format!("{}, ", f.name)
        } else {
            f.name.to_string()
        };
        if line + piece.len() > width && line > 0 {
            out.push('\n');
            line = 0;
        }
        line += piece.len();
        out.push_str(&piece);
    }
    out
}

/// The README's table of these columns (checked by a test).
pub fn markdown() -> String {
    let mut t = String::from("| column | unit | what |\n|---|---|---|\n");
    for f in FIGURES {
        let unit = if f.unit.is_empty() { "" } else { f.unit };
        t += &format!(
            "| `{}` | {unit} | {} |\n",
            f.name,
            f.what.replace('|', "\\|")
        );
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readme_table_is_this_one() {
        // Indented in a list item there.
        let readme: Vec<&str> = include_str!("../../../README.md")
            .lines()
            .map(str::trim_start)
            .collect();
        let readme = readme.join("\n");
        assert!(
            readme.contains(&markdown()),
            "README.md's runs.csv table differs from crates/study/src/runs_csv.rs; it should read:\n{}",
            markdown()
        );
    }

    #[test]
    fn names_are_unique_and_positions_find_them() {
        for (i, f) in FIGURES.iter().enumerate() {
            assert_eq!(position(f.name), i);
            assert!(!f.name.contains(',') && !f.name.is_empty());
        }
    }

    /// A run that finished, its claims holding, its verdict passed.
    fn finished() -> Summary {
        let mut s = blank_summary();
        s.max_abs_error = [3.5, 2.0];
        s.final_abs_error = [0.5, 0.25];
        s.rms_error = 1.25;
        s.max_abs_volts = [4.0, 1.0];
        s.final_position_error = [0.5, 0.125];
        s.verdict.pass = true;
        s.verdict.settling_time = Some(0.75);
        s
    }

    /// A run that stopped before its first step.
    fn failed_at_once() -> Summary {
        let mut s = blank_summary();
        s.status = RunStatus::Failed;
        s.failure_cause = Some(FailureCause::Controller);
        s.failure_time = Some(0.0);
        s.final_abs_error = [f64::NAN; 2];
        s.final_position_error = [f64::NAN; 2];
        s.verdict.failed = vec![Criterion::Timing, Criterion::Finished];
        s
    }

    fn row(s: &Summary) -> Vec<String> {
        cells(&Ok(s.clone())).map(|c| c.to_csv()).collect()
    }

    fn problems(row: &[String]) -> Vec<(&'static str, String)> {
        let cells: Vec<&str> = row.iter().map(String::as_str).collect();
        check(&cells)
            .into_iter()
            .map(|p| (FIGURES[p.figure].name, p.what))
            .collect()
    }

    #[test]
    fn what_the_writer_writes_passes() {
        let mut saturated = finished();
        saturated.saturated_fraction = 0.25;
        saturated.verdict.pass = false;
        saturated.verdict.failed = vec![Criterion::Saturation];
        for s in [finished(), failed_at_once(), saturated] {
            let r = row(&s);
            assert_eq!(problems(&r), [], "{r:?}");
        }
        assert_eq!(row(&finished())[position("claims_hold")], "true");
        let invalid: Vec<String> = cells(&Err("bad\tgains".into()))
            .map(|c| c.to_csv())
            .collect();
        assert_eq!(problems(&invalid), []);
    }

    #[test]
    fn every_cell_is_held_to_what_the_writer_can_write() {
        let cases: &[(&Summary, &str, &str, &str)] = &[
            (&finished(), "max_e1", "xyz", "`xyz` is not a number"),
            (&finished(), "max_e1", "", "empty is not a number"),
            (
                &finished(),
                "max_e2",
                "-1",
                "`-1` is not a finite number ≥ 0",
            ),
            (
                &finished(),
                "rms_e",
                "inf",
                "`inf` is not a finite number ≥ 0",
            ),
            (
                &finished(),
                "max_u1",
                "NaN",
                "`NaN` is not a finite number ≥ 0",
            ),
            (&finished(), "final_e1", "-0.5", "`-0.5` is neither"),
            (
                &finished(),
                "saturated_fraction",
                "2",
                "`2` is not a fraction",
            ),
            (&finished(), "settling_time", "-1", "`-1` is not a time"),
            (
                &finished(),
                "status",
                "exploded",
                "`exploded` is not a status",
            ),
            (&finished(), "status", "", "empty is not a status"),
            (&finished(), "claims_hold", "1", "`1` is not a flag"),
            (
                &finished(),
                "verdict",
                "passed",
                "`passed` is not a verdict",
            ),
            (
                &failed_at_once(),
                "failure_cause",
                "gremlins",
                "not a failure cause",
            ),
            (
                &failed_at_once(),
                "verdict_failed",
                "timing;nope",
                "`nope` is not a verdict criterion",
            ),
            (
                &failed_at_once(),
                "verdict_failed",
                "finished;timing",
                "in the order reached,",
            ),
            (
                &failed_at_once(),
                "verdict_failed",
                "timing;timing;finished",
                "listed once each",
            ),
            // Numbers in another form than the writer's.
            (
                &finished(),
                "rms_e",
                "1.250",
                "`1.250` is not as the writer writes it (`1.25`)",
            ),
            (
                &finished(),
                "max_u1",
                "4e0",
                "`4e0` is not as the writer writes it (`4`)",
            ),
            // What the other cells imply.
            (
                &finished(),
                "claims_hold",
                "false",
                "`false`, but the run's other cells give `true`",
            ),
            (
                &failed_at_once(),
                "claims_hold",
                "true",
                "`true`, but the run's other cells give `false`",
            ),
            (
                &finished(),
                "failure_cause",
                "plant",
                "`plant` for a run that finished",
            ),
            (
                &finished(),
                "failure_time",
                "0.5",
                "`0.5` for a run that finished",
            ),
            (
                &failed_at_once(),
                "failure_time",
                "",
                "empty, but the run's status is `failed`",
            ),
            (
                &finished(),
                "verdict",
                "fail",
                "`fail`, but the failed criteria (verdict_failed) are empty",
            ),
            (
                &failed_at_once(),
                "verdict_failed",
                "timing",
                "the `finished` criterion fails exactly when",
            ),
        ];
        for (s, column, value, what) in cases {
            let mut r = row(s);
            r[position(column)] = value.to_string();
            let found = problems(&r);
            assert!(
                found.iter().any(|(c, w)| c == column && w.contains(what)),
                "{column} = {value:?}: {found:?}"
            );
        }
        // An invalid run with a figure it cannot have.
        let mut invalid: Vec<String> = cells(&Err("bad".into())).map(|c| c.to_csv()).collect();
        invalid[position("rms_e")] = "0".into();
        invalid[position("verdict")] = "pass".into();
        assert_eq!(
            problems(&invalid),
            [
                ("rms_e", "`0`: an invalid run has empty".to_string()),
                ("verdict", "`pass`: an invalid run has `fail`".to_string())
            ]
        );
    }

    #[test]
    fn an_invalid_run_has_a_cell_per_figure_of_its_kind() {
        let cells: Vec<Cell> = cells(&Err("bad\nvalue".into())).collect();
        assert_eq!(cells.len(), FIGURES.len());
        assert_eq!(cells[0], Cell::Text(INVALID.into()));
        assert_eq!(cells[1].to_csv(), "bad value");
        for (c, f) in cells.iter().zip(FIGURES) {
            match (c, f.kind) {
                (Cell::Empty, Kind::Number | Kind::Text) => {}
                (Cell::Text(_), Kind::Text) | (Cell::Bool(_), Kind::Bool) => {}
                other => panic!("{}: {other:?}", f.name),
            }
        }
    }
}
