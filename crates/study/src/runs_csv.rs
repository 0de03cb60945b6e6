//! The schema of a sweep's `runs.csv`, defined once: one [`Figure`] per column after the
//! run index and the varied values, with its kind, unit, meaning and how it is computed
//! from a run's [`Summary`].
//!
//! Everything that writes or reads `runs.csv` derives from [`FIGURES`]: the sweep's
//! writer ([`crate::sweep::Sweep::cells`]), its statistics (`summary.md`, by name), the
//! Python package's `amca.sweep` rows, the viewer's list of result columns and
//! `amca sweep --help`. A new column is one entry here.
//!
//! ```
//! let names: Vec<&str> = study::runs_csv::FIGURES.iter().map(|f| f.name).collect();
//! assert_eq!(names[0], "status");
//! assert!(names.contains(&"verdict") && names.contains(&"verdict_failed"));
//! ```

use sim::Summary;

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
}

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
    },
    Figure {
        name: "failure_time",
        kind: Kind::Number,
        unit: "s",
        what: "when it stopped",
        of: |s| opt(s.failure_time),
        invalid: empty,
    },
    Figure {
        name: "max_e1",
        kind: Kind::Number,
        unit: "px",
        what: "max_t |e_1|",
        of: |s| Cell::Number(s.max_abs_error[0]),
        invalid: empty,
    },
    Figure {
        name: "max_e2",
        kind: Kind::Number,
        unit: "px",
        what: "max_t |e_2|",
        of: |s| Cell::Number(s.max_abs_error[1]),
        invalid: empty,
    },
    Figure {
        name: "final_e1",
        kind: Kind::Number,
        unit: "px",
        what: "|e_1| at the last step",
        of: |s| Cell::Number(s.final_abs_error[0]),
        invalid: empty,
    },
    Figure {
        name: "final_e2",
        kind: Kind::Number,
        unit: "px",
        what: "|e_2| at the last step",
        of: |s| Cell::Number(s.final_abs_error[1]),
        invalid: empty,
    },
    Figure {
        name: "rms_e",
        kind: Kind::Number,
        unit: "px",
        what: "RMS over the run of ‖e‖",
        of: |s| Cell::Number(s.rms_error),
        invalid: empty,
    },
    Figure {
        name: "settling_time",
        kind: Kind::Number,
        unit: "s",
        what: "the settling time (summary.json verdict.settling_time): after it ‖y_true − y_f‖ ≤ verdict.tolerance until the end (empty: never)",
        of: |s| opt(s.verdict.settling_time),
        invalid: empty,
    },
    Figure {
        name: "max_u1",
        kind: Kind::Number,
        unit: "V",
        what: "max_t |u_1|",
        of: |s| Cell::Number(s.max_abs_volts[0]),
        invalid: empty,
    },
    Figure {
        name: "max_u2",
        kind: Kind::Number,
        unit: "V",
        what: "max_t |u_2|",
        of: |s| Cell::Number(s.max_abs_volts[1]),
        invalid: empty,
    },
    Figure {
        name: "saturated_fraction",
        kind: Kind::Number,
        unit: "",
        what: "fraction of steps with an axis saturated",
        of: |s| Cell::Number(s.saturated_fraction),
        invalid: empty,
    },
    Figure {
        name: "final_position_e1",
        kind: Kind::Number,
        unit: "px",
        what: "|y_true,1 − y_f,1| at the end",
        of: |s| Cell::Number(s.final_position_error[0]),
        invalid: empty,
    },
    Figure {
        name: "final_position_e2",
        kind: Kind::Number,
        unit: "px",
        what: "|y_true,2 − y_f,2| at the end",
        of: |s| Cell::Number(s.final_position_error[1]),
        invalid: empty,
    },
    Figure {
        name: "claims_hold",
        kind: Kind::Bool,
        unit: "",
        what: "the paper's claims check (Summary::claims_hold): finished, final max |e| < 1 px, never saturated",
        of: |s| Cell::Bool(s.claims_hold()),
        invalid: |_| Cell::Bool(false),
    },
    Figure {
        name: "verdict",
        kind: Kind::Text,
        unit: "",
        what: "the task verdict (summary.json verdict): pass or fail",
        of: |s| Cell::Text(if s.verdict.pass { "pass" } else { "fail" }.into()),
        invalid: |_| Cell::Text("fail".into()),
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
