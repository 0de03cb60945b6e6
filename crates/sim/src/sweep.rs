//! Sweeps: many runs of one base scenario with values varied by TOML path, in parallel,
//! deterministic for a seed whatever the number of threads, streaming one row per run.
//!
//! A sweep file:
//!
//! ```toml
//! base = "../scenarios/paper.toml"   # relative to this file; omit for the defaults
//! seed = 1                           # draws of run i come from stream i of this seed
//! samples = 1                        # random draws per grid point
//! set = ["record.decimation=10"]     # overrides applied to every run
//!
//! [[variant]]                        # a named axis of override sets (optional)
//! name = "amca"
//! set = []
//!
//! [[vary]]
//! path = "calibration.phi_error"
//! values = [-0.1, 0.0, 0.1]          # or range = [start, stop, count]
//!                                    # or uniform = [low, high], normal = [mean, std]
//! ```
//!
//! The runs are the Cartesian product of the variants and the grid axes (`values`,
//! `range`), each repeated `samples` times with fresh draws of the random axes (`uniform`,
//! `normal`). Variants see common random numbers: the draws and the scenario seed depend
//! on the run's position j within its variant, not on the variant — random axes come from
//! stream j of `seed`, and unless the sweep varies `seed` the scenario seed is `seed + j`.
//! So two controllers in one sweep face the same noise and the same draws.

use crate::{Scenario, ScenarioError, Summary, run};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Uniform};
use rayon::prelude::*;
use serde::Deserialize;
use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use toml::Value;

/// One `[[vary]]` entry as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VaryFile {
    /// The scenario value's TOML path.
    pub path: String,
    /// A list of values.
    pub values: Option<Vec<Value>>,
    /// `[start, stop, count]`, inclusive, evenly spaced.
    pub range: Option<(f64, f64, u32)>,
    /// `[low, high]`: uniform draws.
    pub uniform: Option<(f64, f64)>,
    /// `[mean, std]`: normal draws.
    pub normal: Option<(f64, f64)>,
}

/// One `[[variant]]`: a named set of overrides.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantFile {
    /// Its name in `runs.csv`.
    pub name: String,
    /// Overrides, `path=value`.
    #[serde(default)]
    pub set: Vec<String>,
}

/// A sweep file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The base scenario, relative to the sweep file.
    pub base: Option<PathBuf>,
    /// Seed of the random axes.
    #[serde(default)]
    pub seed: u64,
    /// Draws per grid point.
    #[serde(default = "one")]
    pub samples: u32,
    /// Overrides for every run.
    #[serde(default)]
    pub set: Vec<String>,
    /// Named variants.
    #[serde(default)]
    pub variant: Vec<VariantFile>,
    /// Varied values.
    #[serde(default)]
    pub vary: Vec<VaryFile>,
}

fn one() -> u32 {
    1
}

/// How one axis varies.
#[derive(Debug, Clone, PartialEq)]
pub enum Axis {
    /// Grid values.
    Grid(Vec<Value>),
    /// Uniform draws on [low, high).
    Uniform(f64, f64),
    /// Normal draws.
    Normal(f64, f64),
}

/// A validated sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Text of the base scenario.
    pub base_text: String,
    /// Seed.
    pub seed: u64,
    /// Draws per grid point.
    pub samples: u32,
    /// Overrides for every run.
    pub set: Vec<String>,
    /// Variants (at least one, possibly unnamed and empty).
    pub variants: Vec<VariantFile>,
    /// (path, axis) in file order.
    pub axes: Vec<(String, Axis)>,
    varies_seed: bool,
}

/// The largest sweep accepted, in runs.
pub const MAX_RUNS: u64 = 10_000_000;

/// Runs processed per parallel batch per thread; memory is bounded by this, not by the
/// sweep's size.
const BATCH_PER_THREAD: usize = 64;

impl Sweep {
    /// Reads and validates a sweep file; every problem is named with its path.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::from_toml(&text, dir)
    }

    /// Parses and validates sweep text; `base` is resolved against `dir`.
    pub fn from_toml(text: &str, dir: &Path) -> Result<Self, ScenarioError> {
        let file: SweepFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            message: e.to_string(),
        })?;
        let base_text = match &file.base {
            Some(b) => {
                let p = dir.join(b);
                std::fs::read_to_string(&p)
                    .map_err(|source| ScenarioError::Io { path: p, source })?
            }
            None => String::new(),
        };
        let mut issues = Vec::new();
        let mut push = |path: String, reason: String| issues.push(crate::Issue { path, reason });
        if file.samples == 0 {
            push("samples".into(), "must be at least 1".into());
        }
        let defaults = crate::overrides::default_table();
        let mut axes = Vec::new();
        for (i, v) in file.vary.iter().enumerate() {
            let at = format!("vary[{i}]");
            let given = [
                v.values.is_some(),
                v.range.is_some(),
                v.uniform.is_some(),
                v.normal.is_some(),
            ]
            .iter()
            .filter(|b| **b)
            .count();
            if given != 1 {
                push(
                    at.clone(),
                    "give exactly one of values, range, uniform, normal".into(),
                );
                continue;
            }
            let integer = lookup(&defaults, &v.path).is_some_and(|x| x.is_integer());
            let axis = if let Some(vals) = &v.values {
                if vals.is_empty() {
                    push(format!("{at}.values"), "must not be empty".into());
                }
                Axis::Grid(vals.clone())
            } else if let Some((a, b, n)) = v.range {
                if n == 0 || !a.is_finite() || !b.is_finite() {
                    push(
                        format!("{at}.range"),
                        "needs finite start, stop and a count ≥ 1".into(),
                    );
                }
                let vals = (0..n)
                    .map(|k| {
                        let x = if n == 1 {
                            a
                        } else {
                            a + (b - a) * f64::from(k) / f64::from(n - 1)
                        };
                        number(x, integer)
                    })
                    .collect();
                Axis::Grid(vals)
            } else if let Some((lo, hi)) = v.uniform {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    push(format!("{at}.uniform"), "needs finite low < high".into());
                }
                Axis::Uniform(lo, hi)
            } else if let Some((mean, std)) = v.normal {
                if !(mean.is_finite() && std.is_finite() && std >= 0.0) {
                    push(
                        format!("{at}.normal"),
                        "needs a finite mean and std ≥ 0".into(),
                    );
                }
                Axis::Normal(mean, std)
            } else {
                continue;
            };
            axes.push((v.path.clone(), axis));
        }
        let variants = if file.variant.is_empty() {
            vec![VariantFile {
                name: String::new(),
                set: Vec::new(),
            }]
        } else {
            file.variant.clone()
        };
        let sweep = Sweep {
            base_text,
            seed: file.seed,
            samples: file.samples.max(1),
            set: file.set.clone(),
            variants,
            varies_seed: axes.iter().any(|(p, _)| p == "seed"),
            axes,
        };
        if sweep.len() > MAX_RUNS {
            push(
                "vary".into(),
                format!("{} runs is more than {MAX_RUNS}", sweep.len()),
            );
        }
        // Every run must make a valid scenario; check the first of each variant (and so
        // every path), naming the axis whose value broke it.
        let mut first_runs = Vec::new();
        if !sweep.is_empty() {
            for v in 0..sweep.variants.len() {
                let i = v as u64 * (sweep.len() / sweep.variants.len() as u64);
                if let Err(e) = sweep.scenario(i) {
                    first_runs.push((
                        if sweep.variants[v].name.is_empty() {
                            "vary".into()
                        } else {
                            format!("variant {}", sweep.variants[v].name)
                        },
                        format!("the first run is not a valid scenario: {e}"),
                    ));
                }
            }
        }
        for (path, reason) in first_runs {
            push(path, reason);
        }
        if !issues.is_empty() {
            return Err(ScenarioError::Invalid(issues));
        }
        Ok(sweep)
    }

    /// Number of runs.
    pub fn len(&self) -> u64 {
        let grid: u64 = self
            .axes
            .iter()
            .map(|(_, a)| match a {
                Axis::Grid(v) => v.len() as u64,
                _ => 1,
            })
            .product();
        grid * u64::from(self.samples) * self.variants.len() as u64
    }

    /// Whether the sweep has no runs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The column names of the varied values: `variant` (if any are named), then each path.
    pub fn varied_columns(&self) -> Vec<String> {
        let mut cols = Vec::new();
        if self.variants.iter().any(|v| !v.name.is_empty()) {
            cols.push("variant".to_string());
        }
        cols.extend(self.axes.iter().map(|(p, _)| p.clone()));
        cols
    }

    /// Runs per variant.
    fn per_variant(&self) -> u64 {
        self.len() / self.variants.len() as u64
    }

    /// The variant and the values of run `i` (deterministic: grid by mixed radix, draws
    /// from stream j of the seed, j = the run's position within its variant).
    pub fn point(&self, i: u64) -> (usize, Vec<Value>) {
        let per_variant = self.per_variant();
        let variant = (i / per_variant) as usize;
        let j = i % per_variant;
        let mut rest = j / u64::from(self.samples);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(j);
        let mut values = Vec::with_capacity(self.axes.len());
        for (_, axis) in self.axes.iter().rev() {
            values.push(match axis {
                Axis::Grid(v) => {
                    let n = v.len() as u64;
                    let k = (rest % n) as usize;
                    rest /= n;
                    v[k].clone()
                }
                _ => Value::Float(0.0),
            });
        }
        values.reverse();
        for ((_, axis), value) in self.axes.iter().zip(values.iter_mut()) {
            match axis {
                Axis::Uniform(lo, hi) => {
                    *value =
                        Value::Float(Uniform::new(*lo, *hi).map_or(*lo, |d| d.sample(&mut rng)))
                }
                Axis::Normal(m, s) => {
                    *value = Value::Float(Normal::new(*m, *s).map_or(*m, |d| d.sample(&mut rng)))
                }
                Axis::Grid(_) => {}
            }
        }
        (variant, values)
    }

    /// The scenario of run `i`.
    pub fn scenario(&self, i: u64) -> Result<Scenario, ScenarioError> {
        let (variant, values) = self.point(i);
        let mut overrides = self.set.clone();
        overrides.extend(self.variants[variant].set.iter().cloned());
        for ((path, _), v) in self.axes.iter().zip(&values) {
            overrides.push(format!("{path}={v}"));
        }
        if !self.varies_seed {
            let j = i % self.per_variant();
            overrides.push(format!(
                "seed={}",
                self.seed.wrapping_add(j) & (i64::MAX as u64)
            ));
        }
        Scenario::from_toml_with(&self.base_text, &overrides)
    }
}

fn number(x: f64, integer: bool) -> Value {
    if integer && x.fract() == 0.0 && x.abs() < 9.0e15 {
        Value::Integer(x as i64)
    } else {
        Value::Float(x)
    }
}

fn lookup<'a>(table: &'a toml::Table, path: &str) -> Option<&'a Value> {
    let mut parts = path.split('.');
    let first = parts.next()?;
    let mut v = table.get(first.split('[').next()?)?;
    for p in parts {
        v = v.as_table()?.get(p.split('[').next()?)?;
    }
    Some(v)
}

/// One finished run of a sweep.
#[derive(Debug, Clone)]
pub struct RunRow {
    /// Run index.
    pub index: u64,
    /// Variant name.
    pub variant: String,
    /// The varied values, in axis order.
    pub values: Vec<Value>,
    /// The summary, or why the scenario could not be built.
    pub result: Result<Summary, String>,
}

impl RunRow {
    /// Whether the paper's claims hold in this run: it finished, final max |Δy| < 1 px and
    /// the amplifiers never saturated.
    pub fn claims_hold(&self) -> bool {
        self.result.as_ref().is_ok_and(Summary::claims_hold)
    }
}

/// The `runs.csv` header.
pub fn csv_header(sweep: &Sweep) -> String {
    let mut h = String::from("run");
    for c in sweep.varied_columns() {
        h.push(',');
        h.push_str(&c);
    }
    h.push_str(",status,failure_cause,failure_time,max_e1,max_e2,final_e1,final_e2,rms_e,settling_1px,max_u1,max_u2,saturated_fraction,final_position_e1,final_position_e2,claims_hold");
    h
}

fn csv_value(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// One `runs.csv` row.
pub fn csv_row(sweep: &Sweep, row: &RunRow) -> String {
    let mut r = row.index.to_string();
    if sweep.variants.iter().any(|v| !v.name.is_empty()) {
        r.push(',');
        r.push_str(&row.variant);
    }
    for v in &row.values {
        r.push(',');
        r.push_str(&csv_value(v).replace(',', ";"));
    }
    match &row.result {
        Ok(s) => {
            let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
            let _ = write!(
                r,
                ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                s.status,
                s.failure_cause.map_or("", |c| c.as_str()),
                opt(s.failure_time),
                s.max_abs_error[0],
                s.max_abs_error[1],
                s.final_abs_error[0],
                s.final_abs_error[1],
                s.rms_error,
                opt(s.settling_time_1px),
                s.max_abs_volts[0],
                s.max_abs_volts[1],
                s.saturated_fraction,
                s.final_position_error[0],
                s.final_position_error[1],
                row.claims_hold()
            );
        }
        Err(e) => {
            let _ = write!(
                r,
                ",invalid,{},,,,,,,,,,,,,false",
                e.replace([',', '\n'], ";")
            );
        }
    }
    r
}

/// Runs every run of `sweep` on `jobs` threads (0 = all cores), calling `each` with the
/// rows in index order; memory stays bounded (batches of 64 runs per thread).
pub fn run_sweep(
    sweep: &Sweep,
    jobs: usize,
    mut each: impl FnMut(&RunRow) -> io::Result<()>,
) -> io::Result<()> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(io::Error::other)?;
    let n = sweep.len();
    let batch = (BATCH_PER_THREAD * pool.current_num_threads()) as u64;
    let mut start = 0;
    while start < n {
        let end = (start + batch).min(n);
        let rows: Vec<RunRow> = pool.install(|| {
            (start..end)
                .into_par_iter()
                .map(|i| {
                    let (variant, values) = sweep.point(i);
                    let result = sweep
                        .scenario(i)
                        .map(|sc| run(&sc, &mut ()).summary)
                        .map_err(|e| e.to_string());
                    RunRow {
                        index: i,
                        variant: sweep.variants[variant].name.clone(),
                        values,
                        result,
                    }
                })
                .collect()
        });
        for r in &rows {
            each(r)?;
        }
        start = end;
    }
    Ok(())
}

/// Streaming statistics of a sweep for `summary.md`: counts, causes and a log-spaced
/// histogram of final errors (fixed size, whatever the number of runs).
#[derive(Debug, Clone)]
pub struct SweepStats {
    /// Runs seen.
    pub runs: u64,
    /// Runs that finished.
    pub ok: u64,
    /// Runs in which the claims hold.
    pub claims_hold: u64,
    /// (cause, count) of failures.
    pub causes: Vec<(String, u64)>,
    /// Histogram of final max |Δy| of finished runs: bin k covers [10^(k/20 − 4), 10^((k+1)/20 − 4)) px.
    pub histogram: [u64; 160],
    /// Largest final error of a finished run.
    pub worst: f64,
}

impl Default for SweepStats {
    fn default() -> Self {
        Self {
            runs: 0,
            ok: 0,
            claims_hold: 0,
            causes: Vec::new(),
            histogram: [0; 160],
            worst: 0.0,
        }
    }
}

impl SweepStats {
    /// Adds one run.
    pub fn add(&mut self, row: &RunRow) {
        self.runs += 1;
        if row.claims_hold() {
            self.claims_hold += 1;
        }
        let cause = match &row.result {
            Ok(s) if s.is_ok() => {
                self.ok += 1;
                let e = s.final_abs_error[0].max(s.final_abs_error[1]);
                self.worst = self.worst.max(e);
                let k = ((e.max(1e-300).log10() + 4.0) * 20.0)
                    .floor()
                    .clamp(0.0, 159.0) as usize;
                self.histogram[k] += 1;
                return;
            }
            Ok(s) => s.failure_cause.map_or("failed", |c| c.as_str()).to_string(),
            Err(_) => "invalid-scenario".into(),
        };
        match self.causes.iter_mut().find(|(c, _)| *c == cause) {
            Some((_, n)) => *n += 1,
            None => self.causes.push((cause, 1)),
        }
    }

    /// The final error below which a fraction `p` of the finished runs lie (upper edge of
    /// the histogram bin: within 12 %).
    pub fn percentile(&self, p: f64) -> f64 {
        let target = (p * self.ok as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (k, n) in self.histogram.iter().enumerate() {
            seen += n;
            if seen >= target {
                return 10f64.powf((k as f64 + 1.0) / 20.0 - 4.0).min(self.worst);
            }
        }
        self.worst
    }

    /// The `summary.md` text.
    pub fn markdown(&self, title: &str) -> String {
        let mut md = format!("# Sweep {title}\n\n");
        let pct = |n: u64| 100.0 * n as f64 / self.runs.max(1) as f64;
        let _ = writeln!(md, "| | runs | share |\n|---|---|---|");
        let _ = writeln!(md, "| all | {} | 100 % |", self.runs);
        let _ = writeln!(md, "| finished | {} | {:.1} % |", self.ok, pct(self.ok));
        let _ = writeln!(
            md,
            "| claims hold (final max \\|Δy\\| < 1 px, never saturated) | {} | {:.1} % |",
            self.claims_hold,
            pct(self.claims_hold)
        );
        for (c, n) in &self.causes {
            let _ = writeln!(md, "| failed: {c} | {n} | {:.1} % |", pct(*n));
        }
        if self.ok > 0 {
            let _ = writeln!(
                md,
                "\nFinal max |Δy| of the finished runs (px, from a log histogram, ±12 %): median {:.3}, 90 % {:.3}, 99 % {:.3}, worst {:.3}.",
                self.percentile(0.5),
                self.percentile(0.9),
                self.percentile(0.99),
                self.worst
            );
        }
        md
    }
}

/// Runs a sweep into `dir`: `runs.csv` streamed row by row (written to a temporary file,
/// renamed at the end) and `summary.md`. `progress(done, total)` after each batch.
pub fn run_sweep_to_dir(
    sweep: &Sweep,
    title: &str,
    jobs: usize,
    dir: &Path,
    mut progress: impl FnMut(u64, u64),
) -> io::Result<SweepStats> {
    std::fs::create_dir_all(dir)?;
    let tmp = dir.join("runs.csv.tmp");
    let mut out = io::BufWriter::new(std::fs::File::create(&tmp)?);
    writeln!(out, "{}", csv_header(sweep))?;
    let mut stats = SweepStats::default();
    let total = sweep.len();
    run_sweep(sweep, jobs, |row| {
        writeln!(out, "{}", csv_row(sweep, row))?;
        stats.add(row);
        progress(stats.runs, total);
        Ok(())
    })?;
    out.flush()?;
    drop(out);
    std::fs::rename(&tmp, dir.join("runs.csv"))?;
    crate::write_atomic(&dir.join("summary.md"), stats.markdown(title).as_bytes())?;
    Ok(stats)
}
