//! `amca compare RUN_A RUN_B...`: the figures of merit of several runs side by side, as
//! a text table or Markdown, with each run's difference to the first.

use crate::Failure;
use crate::rundir::{RunDir, load_all};
use std::path::PathBuf;

/// Arguments of `amca compare`.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// Run folders (the first is the reference for the differences).
    #[arg(required = true, num_args = 2.., value_name = "RUN_DIR")]
    runs: Vec<PathBuf>,
    /// Print a Markdown table instead of aligned text.
    #[arg(long)]
    markdown: bool,
}

/// One row: a name and how to read its value from a run.
struct Row {
    name: &'static str,
    unit: &'static str,
    value: fn(&RunDir) -> Option<f64>,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

const ROWS: &[Row] = &[
    Row {
        name: "simulated time",
        unit: "s",
        value: |r| finite(r.num("simulated_time")),
    },
    Row {
        name: "max |Δy1|",
        unit: "px",
        value: |r| finite(r.num_at("max_abs_error", 0)),
    },
    Row {
        name: "max |Δy2|",
        unit: "px",
        value: |r| finite(r.num_at("max_abs_error", 1)),
    },
    Row {
        name: "max |Δy1| after t_f",
        unit: "px",
        value: |r| finite(r.num_at("max_abs_error_after_tf", 0)),
    },
    Row {
        name: "max |Δy2| after t_f",
        unit: "px",
        value: |r| finite(r.num_at("max_abs_error_after_tf", 1)),
    },
    Row {
        name: "final |Δy1|",
        unit: "px",
        value: |r| finite(r.num_at("final_abs_error", 0)),
    },
    Row {
        name: "final |Δy2|",
        unit: "px",
        value: |r| finite(r.num_at("final_abs_error", 1)),
    },
    Row {
        name: "final |y1 − y_f1|",
        unit: "px",
        value: |r| finite(r.num_at("final_position_error", 0)),
    },
    Row {
        name: "final |y2 − y_f2|",
        unit: "px",
        value: |r| finite(r.num_at("final_position_error", 1)),
    },
    Row {
        name: "RMS ‖Δy‖",
        unit: "px",
        value: |r| finite(r.num("rms_error")),
    },
    Row {
        name: "settling time",
        unit: "s",
        value: |r| r.verdict().and_then(|v| v.settling_time),
    },
    Row {
        name: "max |V1|",
        unit: "V",
        value: |r| finite(r.num_at("max_abs_volts", 0)),
    },
    Row {
        name: "max |V2|",
        unit: "V",
        value: |r| finite(r.num_at("max_abs_volts", 1)),
    },
    Row {
        name: "time saturated",
        unit: "%",
        value: |r| finite(100.0 * r.num("saturated_fraction")),
    },
];

fn fmt(v: Option<f64>) -> String {
    match v {
        None => "—".into(),
        Some(v) if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) => format!("{v:.3e}"),
        Some(v) => format!("{v:.4}"),
    }
}

fn diff(a: Option<f64>, b: Option<f64>) -> String {
    match (a, b) {
        (Some(a), Some(b)) => {
            let d = b - a;
            let rel = if a != 0.0 {
                format!(" ({:+.1} %)", 100.0 * d / a.abs())
            } else {
                String::new()
            };
            let s = fmt(Some(d));
            format!("{}{s}{rel}", if d >= 0.0 { "+" } else { "" })
        }
        _ => "—".into(),
    }
}

/// The table: header and rows of cells.
pub fn table(runs: &[RunDir]) -> (Vec<String>, Vec<Vec<String>>) {
    let mut header = vec!["figure of merit".to_string()];
    for (k, r) in runs.iter().enumerate() {
        header.push(r.label.clone());
        if k > 0 {
            header.push(format!("{} − {}", r.label, runs[0].label));
        }
    }
    let mut rows = Vec::new();
    let mut status = vec!["status".to_string()];
    for (k, r) in runs.iter().enumerate() {
        let s = r.text("status");
        let cause = r.text("failure_cause");
        status.push(if cause.is_empty() {
            s
        } else {
            format!("{s} ({cause})")
        });
        if k > 0 {
            status.push(String::new());
        }
    }
    rows.push(status);
    // The verdict, then each criterion's measured value (every criterion any run judged).
    let verdicts: Vec<Option<sim::Verdict>> = runs.iter().map(RunDir::verdict).collect();
    let mut verdict = vec!["verdict".to_string()];
    for (k, v) in verdicts.iter().enumerate() {
        verdict.push(match v {
            None => "—".into(),
            Some(v) if v.pass => "pass".into(),
            Some(v) => format!("fail ({})", v.failed_names(", ")),
        });
        if k > 0 {
            verdict.push(String::new());
        }
    }
    rows.push(verdict);
    let mut criteria: Vec<sim::Criterion> = Vec::new();
    for c in verdicts.iter().flatten().flat_map(|v| &v.checks) {
        if !criteria.contains(&c.criterion) {
            criteria.push(c.criterion);
        }
    }
    for c in criteria {
        let unit = if c.unit().is_empty() {
            String::new()
        } else {
            format!(" ({})", c.unit())
        };
        let mut cells = vec![format!("verdict {c}: {}{unit}", c.measures())];
        let value = |v: &Option<sim::Verdict>| {
            v.as_ref()
                .and_then(|v| v.check(c))
                .map(|k| (finite(k.measured), k.holds))
        };
        let base = value(&verdicts[0]).and_then(|x| x.0);
        for (k, v) in verdicts.iter().enumerate() {
            let x = value(v);
            cells.push(match x {
                Some((m, true)) => fmt(m),
                Some((m, false)) => format!("{} ✗", fmt(m)),
                None => "—".into(),
            });
            if k > 0 {
                cells.push(diff(base, x.and_then(|x| x.0)));
            }
        }
        rows.push(cells);
    }
    for row in ROWS {
        let mut cells = vec![format!("{} ({})", row.name, row.unit)];
        let base = (row.value)(&runs[0]);
        for (k, r) in runs.iter().enumerate() {
            let v = (row.value)(r);
            cells.push(fmt(v));
            if k > 0 {
                cells.push(diff(base, v));
            }
        }
        rows.push(cells);
    }
    // θ̂ at the end, one row per parameter.
    let n = runs
        .iter()
        .map(|r| r.vec("final_theta_hat").len())
        .max()
        .unwrap_or(0);
    for j in 0..n {
        let mut cells = vec![format!("final θ̂{}", j + 1)];
        let base = runs[0].vec("final_theta_hat").get(j).copied();
        for (k, r) in runs.iter().enumerate() {
            let v = r.vec("final_theta_hat").get(j).copied();
            cells.push(fmt(v));
            if k > 0 {
                cells.push(diff(base, v));
            }
        }
        rows.push(cells);
    }
    (header, rows)
}

/// Aligned text (columns padded by character count).
pub fn text(header: &[String], rows: &[Vec<String>]) -> String {
    let w: Vec<usize> = (0..header.len())
        .map(|c| {
            std::iter::once(header)
                .chain(rows.iter().map(Vec::as_slice))
                .map(|r| r.get(c).map_or(0, |s| s.chars().count()))
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |r: &[String]| {
        r.iter()
            .enumerate()
            .map(|(c, s)| {
                let pad = w[c].saturating_sub(s.chars().count());
                if c == 0 {
                    format!("{s}{}", " ".repeat(pad))
                } else {
                    format!("{}{s}", " ".repeat(pad))
                }
            })
            .collect::<Vec<_>>()
            .join("  ")
            .trim_end()
            .to_string()
    };
    let mut out = line(header) + "\n";
    for r in rows {
        out += &line(r);
        out.push('\n');
    }
    out
}

/// A Markdown table.
pub fn markdown(header: &[String], rows: &[Vec<String>]) -> String {
    let esc = |s: &String| s.replace('|', "\\|");
    let mut out = format!(
        "| {} |\n|{}\n",
        header.iter().map(esc).collect::<Vec<_>>().join(" | "),
        "---|".repeat(header.len())
    );
    for r in rows {
        out += &format!(
            "| {} |\n",
            r.iter().map(esc).collect::<Vec<_>>().join(" | ")
        );
    }
    out
}

/// Prints the comparison.
pub fn compare(args: &CompareArgs) -> Result<(), Failure> {
    let runs = load_all(&args.runs)?;
    let (h, rows) = table(&runs);
    if args.markdown {
        crate::out(&markdown(&h, &rows))?;
    } else {
        crate::out(&text(&h, &rows))?;
    }
    Ok(())
}
