//! The statistics of summary.md, computed from the runs.csv records (so a merge, which
//! reads them back, computes exactly what the sweep did).

use super::plan::{
    Axis, EXACT_QUANTILES_UP_TO, MAX_GROUPS, RANDOM_BINS, RunRow, Sweep, TABLE_EXACT_BUDGET,
};
use crate::runs_csv::{self, Cell, FIGURES};
use std::fmt::Write as _;
use toml::Value;

/// Log-histogram bins per decade.
const BINS_PER_DECADE: f64 = 40.0;
/// The histogram covers [10^LOG_MIN, 10^LOG_MAX).
const LOG_MIN: f64 = -6.0;
const LOG_MAX: f64 = 6.0;
const BINS: usize = ((LOG_MAX - LOG_MIN) * BINS_PER_DECADE) as usize + 2;

/// Mean and quantiles of a non-negative figure: exact (every value kept) or estimated from
/// a log histogram (40 bins per decade: within ±3 %), fixed at creation.
#[derive(Debug, Clone)]
struct Quantiles {
    n: u64,
    sum: f64,
    min: f64,
    max: f64,
    exact: Option<Vec<f64>>,
    histogram: Vec<u64>,
}

impl Quantiles {
    fn new(exact: bool) -> Self {
        Self::with_capacity(exact, 0)
    }

    fn with_capacity(exact: bool, capacity: u64) -> Self {
        Self {
            n: 0,
            sum: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            exact: exact.then(|| Vec::with_capacity(capacity as usize)),
            histogram: if exact { Vec::new() } else { vec![0; BINS] },
        }
    }

    fn add(&mut self, x: f64) {
        if !x.is_finite() {
            return;
        }
        self.n += 1;
        self.sum += x;
        self.min = self.min.min(x);
        self.max = self.max.max(x);
        match &mut self.exact {
            Some(v) => v.push(x),
            None => {
                let k = if x <= 0.0 {
                    0
                } else {
                    ((x.log10() - LOG_MIN) * BINS_PER_DECADE + 1.0).clamp(0.0, (BINS - 1) as f64)
                        as usize
                };
                self.histogram[k] += 1;
            }
        }
    }

    fn mean(&self) -> Option<f64> {
        (self.n > 0).then(|| self.sum / self.n as f64)
    }

    /// Sorts the exact values (once, before the quantiles are read).
    fn finish(&mut self) {
        if let Some(v) = &mut self.exact {
            v.sort_unstable_by(f64::total_cmp);
        }
    }

    /// How many values are below `x` (bins whose upper edge is ≤ x, for a histogram).
    fn count_below(&self, x: f64) -> u64 {
        if let Some(v) = &self.exact {
            return v.partition_point(|e| *e < x) as u64;
        }
        let edge = |k: usize| 10f64.powf(LOG_MIN + k as f64 / BINS_PER_DECADE);
        self.histogram
            .iter()
            .enumerate()
            .take_while(|(k, _)| *k + 1 < BINS && edge(*k) <= x)
            .map(|(_, n)| n)
            .sum()
    }

    /// The p-quantile: exact by linear interpolation between order statistics (numpy's
    /// default), or the geometric middle of the histogram bin holding it.
    fn quantile(&self, p: f64) -> Option<f64> {
        if self.n == 0 {
            return None;
        }
        if let Some(v) = &self.exact {
            let h = (v.len() - 1) as f64 * p;
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(v.len() - 1);
            return Some(v[lo] + (h - lo as f64) * (v[hi] - v[lo]));
        }
        let target = ((p * self.n as f64).ceil() as u64).clamp(1, self.n);
        let mut seen = 0;
        for (k, c) in self.histogram.iter().enumerate() {
            seen += c;
            if seen >= target {
                let mid = if k == 0 {
                    self.min
                } else {
                    10f64.powf(LOG_MIN + (k as f64 - 0.5) / BINS_PER_DECADE)
                };
                return Some(mid.clamp(self.min, self.max));
            }
        }
        Some(self.max)
    }
}

/// How one row of a per-value table is chosen.
#[derive(Debug, Clone)]
enum Grouping {
    Variant,
    /// Grid axis `axis` with `count` values in `groups` contiguous blocks.
    Grid {
        axis: usize,
        count: u64,
        groups: u64,
    },
    /// Random axis `axis`, read from column `column`, binned at `edges`.
    Random {
        column: usize,
        edges: Vec<f64>,
    },
}

#[derive(Debug, Clone)]
struct Group {
    label: String,
    runs: u64,
    finished: u64,
    claims_hold: u64,
    verdict_pass: u64,
    final_error: Quantiles,
    rms: Quantiles,
    max_volts: Quantiles,
    settling: Quantiles,
}

impl Group {
    fn new(label: String, exact: bool) -> Self {
        Self {
            label,
            runs: 0,
            finished: 0,
            claims_hold: 0,
            verdict_pass: 0,
            final_error: Quantiles::new(exact),
            rms: Quantiles::new(exact),
            max_volts: Quantiles::new(exact),
            settling: Quantiles::new(exact),
        }
    }
}

#[derive(Debug, Clone)]
struct ValueTable {
    title: String,
    grouping: Grouping,
    groups: Vec<Group>,
}

/// The figures of one `runs.csv` record.
struct Figures {
    status: String,
    cause: String,
    final_error: f64,
    rms: f64,
    max_volts: f64,
    settling: Option<f64>,
    claims_hold: bool,
    verdict_pass: bool,
}

/// Streaming statistics of a sweep for `summary.md`: counts, causes, quantiles of the final
/// error (exact up to [`EXACT_QUANTILES_UP_TO`] runs), and a table per varied value. Fed
/// the `runs.csv` records in index order, so that a merge computes the same text.
#[derive(Debug, Clone)]
pub struct SweepStats {
    /// Runs seen.
    pub runs: u64,
    /// Runs that finished.
    pub ok: u64,
    /// Runs in which the claims hold.
    pub claims_hold: u64,
    /// Runs whose task verdict passes.
    pub verdict_pass: u64,
    /// (cause, count) of failures, in order of first appearance.
    pub causes: Vec<(String, u64)>,
    /// Largest final error of a finished run.
    pub worst: f64,
    first_figure: usize,
    final_error: Quantiles,
    tables: Vec<ValueTable>,
    finished: bool,
}

impl SweepStats {
    /// Empty statistics for `sweep` (its size decides exact or estimated quantiles).
    pub fn new(sweep: &Sweep) -> Self {
        Self::for_runs(sweep, sweep.len())
    }

    /// [`SweepStats::new`] for a part of `expected` runs of the sweep (room reserved for
    /// them; the choice of exact or estimated quantiles still follows the whole sweep).
    pub fn for_runs(sweep: &Sweep, expected: u64) -> Self {
        let exact = sweep.len() <= EXACT_QUANTILES_UP_TO;
        let mut tables = Vec::new();
        if sweep.named_variants() {
            tables.push(ValueTable {
                title: "variant".into(),
                grouping: Grouping::Variant,
                groups: sweep
                    .variants
                    .iter()
                    .map(|v| Group::new(v.name.clone(), false))
                    .collect(),
            });
        }
        let mut column = 1 + usize::from(sweep.named_variants());
        for (a, axis) in sweep.axes.iter().enumerate() {
            let label = |k: u64| short(&axis.grid_value(k));
            let table = match &axis.axis {
                Axis::Values(_) | Axis::Range { .. } => {
                    let count = axis.axis.count();
                    let groups = count.min(MAX_GROUPS);
                    let mut g = Vec::new();
                    for b in 0..groups {
                        let (lo, hi) = block(b, groups, count);
                        let text = if hi - lo == 1 {
                            label(lo)
                        } else {
                            format!("{} … {}", label(lo), label(hi - 1))
                        };
                        g.push(Group::new(text, false));
                    }
                    (
                        Grouping::Grid {
                            axis: a,
                            count,
                            groups,
                        },
                        g,
                    )
                }
                Axis::Uniform(_, lo, hi) => {
                    let edges: Vec<f64> = (1..RANDOM_BINS)
                        .map(|k| lo + (hi - lo) * k as f64 / RANDOM_BINS as f64)
                        .collect();
                    let g = bin_labels(*lo, &edges, *hi);
                    (Grouping::Random { column, edges }, g)
                }
                Axis::Normal(_, m, s) => {
                    let edges: Vec<f64> =
                        [-1.5, -0.5, 0.5, 1.5].iter().map(|z| m + z * s).collect();
                    let g = bin_labels(f64::NEG_INFINITY, &edges, f64::INFINITY);
                    (Grouping::Random { column, edges }, g)
                }
            };
            tables.push(ValueTable {
                title: axis.path.clone(),
                grouping: table.0,
                groups: table.1,
            });
            column += axis.width.unwrap_or(1);
        }
        // Exact per-value figures only when all of them fit in the budget too.
        let per_run = 4 * tables.len() as u64;
        let exact_tables = sweep.len().saturating_mul(per_run) <= TABLE_EXACT_BUDGET;
        for t in &mut tables {
            for g in &mut t.groups {
                *g = Group::new(std::mem::take(&mut g.label), exact_tables);
            }
        }
        Self {
            runs: 0,
            ok: 0,
            claims_hold: 0,
            verdict_pass: 0,
            causes: Vec::new(),
            worst: 0.0,
            first_figure: column,
            final_error: Quantiles::with_capacity(exact, expected.min(EXACT_QUANTILES_UP_TO)),
            tables,
            finished: false,
        }
    }

    /// Adds one run from its `runs.csv` record; an error names what does not parse.
    pub fn add_record(&mut self, sweep: &Sweep, record: &[String]) -> Result<(), String> {
        if self.finished {
            return Err("the statistics are finished; no run can be added".into());
        }
        let fig = self.first_figure;
        if record.len() != fig + FIGURES.len() {
            return Err(format!(
                "{} fields, expected {}",
                record.len(),
                fig + FIGURES.len()
            ));
        }
        let index: u64 = record[0]
            .parse()
            .map_err(|_| format!("run index `{}` is not a number", record[0]))?;
        let text = |k: usize| record[fig + k].as_str();
        let num = |k: usize| -> Result<f64, String> {
            text(k)
                .parse::<f64>()
                .map_err(|_| format!("{} = `{}` is not a number", FIGURES[k].name, text(k)))
        };
        use runs_csv::position as at;
        let claims_hold = text(at("claims_hold")) == "true";
        let verdict_pass = text(at("verdict")) == "pass";
        let f = match text(at("status")) {
            runs_csv::INVALID => Figures {
                status: runs_csv::INVALID.into(),
                cause: "invalid-scenario".into(),
                final_error: f64::NAN,
                rms: f64::NAN,
                max_volts: f64::NAN,
                settling: None,
                claims_hold,
                verdict_pass,
            },
            status => Figures {
                status: status.to_string(),
                cause: text(at("failure_cause")).to_string(),
                final_error: num(at("final_e1"))?.max(num(at("final_e2"))?),
                rms: num(at("rms_e"))?,
                max_volts: num(at("max_u1"))?.max(num(at("max_u2"))?),
                settling: if text(at("settling_time")).is_empty() {
                    None
                } else {
                    Some(num(at("settling_time"))?)
                },
                claims_hold,
                verdict_pass,
            },
        };
        let finished = f.status == "ok";
        self.runs += 1;
        self.claims_hold += u64::from(f.claims_hold);
        self.verdict_pass += u64::from(f.verdict_pass);
        if finished {
            self.ok += 1;
            self.worst = self.worst.max(f.final_error);
            self.final_error.add(f.final_error);
        } else {
            let cause = if f.cause.is_empty() {
                "failed".to_string()
            } else {
                f.cause.clone()
            };
            match self.causes.iter_mut().find(|(c, _)| *c == cause) {
                Some((_, n)) => *n += 1,
                None => self.causes.push((cause, 1)),
            }
        }
        let digits = sweep.digits(index.min(sweep.len().saturating_sub(1)));
        for t in &mut self.tables {
            let g = match &t.grouping {
                Grouping::Variant => (index / sweep.per_variant) as usize,
                Grouping::Grid {
                    axis,
                    count,
                    groups,
                } => {
                    ((u128::from(digits[*axis]) * u128::from(*groups)) / u128::from(*count))
                        as usize
                }
                Grouping::Random { column, edges } => {
                    let x: f64 = record[*column]
                        .parse()
                        .map_err(|_| format!("`{}` is not a number", record[*column]))?;
                    edges.iter().take_while(|e| x >= **e).count()
                }
            };
            let Some(g) = t.groups.get_mut(g) else {
                continue;
            };
            g.runs += 1;
            g.claims_hold += u64::from(f.claims_hold);
            g.verdict_pass += u64::from(f.verdict_pass);
            if finished {
                g.finished += 1;
                g.final_error.add(f.final_error);
                g.rms.add(f.rms);
                g.max_volts.add(f.max_volts);
                if let Some(s) = f.settling {
                    g.settling.add(s);
                }
            }
        }
        Ok(())
    }

    /// Adds one run (as [`SweepStats::add_record`] of its record).
    pub fn add(&mut self, sweep: &Sweep, row: &RunRow) {
        let _ = self.add_record(sweep, &sweep.record(row));
    }

    /// The final error below which a fraction `p` of the finished runs lie (exact, or
    /// within ±3 % beyond [`EXACT_QUANTILES_UP_TO`] runs). Cheap after
    /// [`SweepStats::finish`]; before, it sorts a copy.
    pub fn percentile(&self, p: f64) -> f64 {
        self.sorted_final_error(|q| q.quantile(p)).unwrap_or(0.0)
    }

    /// The number of finished runs whose final max |Δy| is below `x` px (exact, or to
    /// the histogram's bin edges beyond [`EXACT_QUANTILES_UP_TO`] runs): a CDF. Cheap
    /// after [`SweepStats::finish`]; before, it sorts a copy.
    pub fn finished_below(&self, x: f64) -> u64 {
        self.sorted_final_error(|q| q.count_below(x))
    }

    fn sorted_final_error<T>(&self, f: impl FnOnce(&Quantiles) -> T) -> T {
        if self.finished || self.final_error.exact.is_none() {
            f(&self.final_error)
        } else {
            let mut q = self.final_error.clone();
            q.finish();
            f(&q)
        }
    }

    /// Sorts the exact stores once every run is in (the quantiles read them sorted); adding
    /// a run afterwards is an error.
    pub fn finish(&mut self) {
        if self.finished {
            return;
        }
        self.finished = true;
        self.final_error.finish();
        for t in &mut self.tables {
            for g in &mut t.groups {
                for q in [
                    &mut g.final_error,
                    &mut g.rms,
                    &mut g.max_volts,
                    &mut g.settling,
                ] {
                    q.finish();
                }
            }
        }
    }

    /// The `summary.md` text.
    pub fn markdown(&mut self, title: &str) -> String {
        self.finish();
        let mut md = format!("# Sweep {title}\n\n");
        let pct = |n: u64, of: u64| 100.0 * n as f64 / of.max(1) as f64;
        let _ = writeln!(md, "| | runs | share |\n|---|---|---|");
        let _ = writeln!(md, "| all | {} | 100 % |", self.runs);
        let _ = writeln!(
            md,
            "| finished | {} | {:.1} % |",
            self.ok,
            pct(self.ok, self.runs)
        );
        let _ = writeln!(
            md,
            "| claims hold (final max \\|Δy\\| < 1 px, never saturated) | {} | {:.1} % |",
            self.claims_hold,
            pct(self.claims_hold, self.runs)
        );
        let _ = writeln!(
            md,
            "| verdict passes (summary.json verdict) | {} | {:.1} % |",
            self.verdict_pass,
            pct(self.verdict_pass, self.runs)
        );
        for (c, n) in &self.causes {
            let _ = writeln!(md, "| failed: {c} | {n} | {:.1} % |", pct(*n, self.runs));
        }
        let how = |q: &Quantiles| {
            if q.exact.is_some() {
                "exact"
            } else {
                "estimated from a log histogram, ±3 %"
            }
        };
        if let (Some(m), Some(q90), Some(q99)) = (
            self.final_error.quantile(0.5),
            self.final_error.quantile(0.9),
            self.final_error.quantile(0.99),
        ) {
            let _ = writeln!(
                md,
                "\nFinal max |Δy| of the finished runs (px, {}): median {}, 90 % {}, 99 % {}, worst {}.",
                how(&self.final_error),
                sig(m),
                sig(q90),
                sig(q99),
                sig(self.worst)
            );
        }
        for t in &self.tables {
            let how = t.groups.first().map_or("exact", |g| how(&g.final_error));
            let _ = writeln!(
                md,
                "\n## By {}\n\nFigures of the finished runs (medians {how}).\n",
                t.title
            );
            let _ = writeln!(
                md,
                "| {} | runs | finished | claims hold | verdict passes | final max \\|Δy\\| mean (px) | median | RMS \\|e\\| mean (px) | median | max \\|u\\| mean (V) | settled | settling time median (s) |",
                t.title
            );
            let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
            for g in &t.groups {
                let o = |v: Option<f64>| v.map_or("–".to_string(), sig);
                let _ = writeln!(
                    md,
                    "| {} | {} | {:.1} % | {:.1} % | {:.1} % | {} | {} | {} | {} | {} | {:.1} % | {} |",
                    g.label.replace('|', "\\|"),
                    g.runs,
                    pct(g.finished, g.runs),
                    pct(g.claims_hold, g.runs),
                    pct(g.verdict_pass, g.runs),
                    o(g.final_error.mean()),
                    o(g.final_error.quantile(0.5)),
                    o(g.rms.mean()),
                    o(g.rms.quantile(0.5)),
                    o(g.max_volts.mean()),
                    pct(g.settling.n, g.runs),
                    o(g.settling.quantile(0.5)),
                );
            }
        }
        md
    }
}

/// The `b`-th of `groups` contiguous blocks of `0..count`: the digits d with
/// ⌊d·groups/count⌋ = b.
fn block(b: u64, groups: u64, count: u64) -> (u64, u64) {
    let first = |b: u64| ((u128::from(b) * u128::from(count)).div_ceil(u128::from(groups))) as u64;
    (first(b), first(b + 1).min(count))
}

fn bin_labels(lo: f64, edges: &[f64], hi: f64) -> Vec<Group> {
    let mut bounds = vec![lo];
    bounds.extend_from_slice(edges);
    bounds.push(hi);
    bounds
        .windows(2)
        .map(|w| {
            let label = match (w[0].is_finite(), w[1].is_finite()) {
                (false, _) => format!("< {}", sig(w[1])),
                (_, false) => format!("≥ {}", sig(w[0])),
                _ => format!("[{}, {})", sig(w[0]), sig(w[1])),
            };
            Group::new(label, false)
        })
        .collect()
}

/// A value for a table label: floats to 6 significant digits.
fn short(v: &Value) -> String {
    let f = |x: f64| {
        format!("{x:.5e}")
            .parse::<f64>()
            .map_or(x.to_string(), |r| r.to_string())
    };
    match v {
        Value::Float(x) => f(*x),
        Value::Array(xs) => format!("[{}]", xs.iter().map(short).collect::<Vec<_>>().join(", ")),
        other => Cell::Value(other.clone()).to_csv(),
    }
}

/// Four significant digits, in a width that reads well in a table.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{x:.3e}");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    format!("{x:.decimals$}")
}
