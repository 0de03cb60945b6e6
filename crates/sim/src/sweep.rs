//! Sweeps: many runs of one base scenario with values varied by TOML path, in parallel,
//! deterministic for a seed whatever the number of threads, processes or machines,
//! streaming one row per run.
//!
//! A sweep file:
//!
//! ```toml
//! base = "../scenarios/paper.toml"   # relative to this file; omit for the defaults
//! seed = 1                           # draws of run i come from stream i of this seed
//! samples = 1                        # random draws per grid point
//! set = ["record.decimation=10"]     # overrides applied to every run
//! max_runs = 1000000000              # refuse sweeps larger than this (the default)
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
//! `normal`); the last axis varies fastest, variants slowest. Variants see common random
//! numbers: the draws and the scenario seed depend on the run's position j within its
//! variant, not on the variant — random axes come from stream j of `seed`, and unless the
//! sweep varies `seed` the scenario seed is `seed + j`. So two controllers in one sweep face
//! the same noise and the same draws, and run i is the same whichever process runs it.
//!
//! A path that names an array (`gains.k_p`) takes either whole arrays
//! (`values = [[3, 3], [5, 8]]`) or scalars, which apply to every element
//! (`values = [3, 5]` means `[3, 3]` and `[5, 5]`; a `range` or a draw likewise); its
//! values get one `runs.csv` column per element, `gains.k_p[0]`, `gains.k_p[1]`.
//!
//! A sweep is split into shards ([`Shard`]: K of N, contiguous blocks of run indices) run
//! by [`run_to_dir`] anywhere, each writing `runs.csv`, `summary.md` and a
//! `manifest.json` ([`Manifest`]); [`merge_dirs`] checks the manifests and writes exactly
//! what the unsharded sweep writes.
//!
//! ```
//! use sim::sweep::{Sweep, run_sweep, SweepOptions};
//! let text = "set = [\"task.duration=0.1\"]\n[[vary]]\npath = \"gains.k_p\"\nvalues = [3, 5]\n";
//! let sweep = Sweep::from_texts(text, "", &SweepOptions::default()).unwrap();
//! assert_eq!(sweep.len(), 2);
//! assert_eq!(sweep.columns()[1], "gains.k_p[0]");
//! let mut n = 0;
//! run_sweep(&sweep, 1, |_| { n += 1; Ok(()) }).unwrap();
//! assert_eq!(n, 2);
//! ```

use crate::{Scenario, ScenarioError, Summary, run};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Uniform};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, BufRead, BufReader, Read, Seek, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Value;

/// The largest sweep accepted unless `max_runs` (file) or [`SweepOptions::max_runs`] says
/// otherwise, in runs.
pub const DEFAULT_MAX_RUNS: u64 = 1_000_000_000;

/// Up to this many finished runs, `summary.md` gives exact quantiles (a `Vec<f64>` of the
/// final errors, 8 MB at most); beyond, estimates from a log histogram.
pub const EXACT_QUANTILES_UP_TO: u64 = 1_000_000;

/// The per-value tables keep exact figures while they hold at most this many values in all
/// (2 MB); beyond, their medians come from log histograms.
const TABLE_EXACT_BUDGET: u64 = 250_000;

/// Most values a `[[vary]]` entry may list (the file is read whole).
pub const MAX_LISTED_VALUES: usize = 1_000_000;

/// Most values of one `values` list built into a scenario when the sweep is loaded.
const CHECKED_VALUES: u64 = 256;

/// Runs processed per parallel batch per thread; memory is bounded by this, not by the
/// sweep's size.
const BATCH_PER_THREAD: usize = 64;

/// Largest number of rows of a per-value table in `summary.md`: longer axes are grouped
/// into contiguous blocks of values.
const MAX_GROUPS: u64 = 32;

/// Bins of a random axis in the per-value tables.
const RANDOM_BINS: usize = 5;

/// The columns of `runs.csv` after the run index and the varied values.
pub const FIGURE_COLUMNS: [&str; 15] = [
    "status",
    "failure_cause",
    "failure_time",
    "max_e1",
    "max_e2",
    "final_e1",
    "final_e2",
    "rms_e",
    "settling_1px",
    "max_u1",
    "max_u2",
    "saturated_fraction",
    "final_position_e1",
    "final_position_e2",
    "claims_hold",
];

/// One `[[vary]]` entry as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VaryFile {
    /// The scenario value's TOML path.
    pub path: String,
    /// A list of values (for an array path: arrays, or scalars applied to every element).
    pub values: Option<Vec<Value>>,
    /// `[start, stop, count]`, inclusive, evenly spaced; generated by index, never stored.
    pub range: Option<(f64, f64, u64)>,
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
    pub samples: u64,
    /// Overrides for every run.
    #[serde(default)]
    pub set: Vec<String>,
    /// The largest number of runs accepted (default [`DEFAULT_MAX_RUNS`]).
    pub max_runs: Option<u64>,
    /// Named variants.
    #[serde(default)]
    pub variant: Vec<VariantFile>,
    /// Varied values.
    #[serde(default)]
    pub vary: Vec<VaryFile>,
}

fn one() -> u64 {
    1
}

/// Options given outside the sweep file (the command line).
#[derive(Debug, Clone, Default)]
pub struct SweepOptions {
    /// Overrides of the base applied after the file's `set` (as `amca run --set`).
    pub set: Vec<String>,
    /// Overrides the file's `max_runs`.
    pub max_runs: Option<u64>,
}

/// How one axis varies.
#[derive(Debug, Clone, PartialEq)]
pub enum Axis {
    /// Listed values (already expanded to whole arrays for an array path).
    Values(Vec<Value>),
    /// `count` evenly spaced values from `start` to `stop` inclusive, generated by index.
    Range {
        /// First value.
        start: f64,
        /// Last value.
        stop: f64,
        /// Number of values (≥ 1).
        count: u64,
        /// Whether the scenario field is an integer (values are then written as integers
        /// when whole).
        integer: bool,
    },
    /// Uniform draws on [low, high).
    Uniform(Uniform<f64>, f64, f64),
    /// Normal draws (mean, std).
    Normal(Normal<f64>, f64, f64),
}

impl Axis {
    /// Number of grid values (1 for a random axis).
    fn count(&self) -> u64 {
        match self {
            Axis::Values(v) => v.len() as u64,
            Axis::Range { count, .. } => *count,
            _ => 1,
        }
    }

    fn is_grid(&self) -> bool {
        matches!(self, Axis::Values(_) | Axis::Range { .. })
    }
}

/// One varied value: its path, how it varies, and its width (`Some(n)` when the path names
/// an array of n values: n columns in `runs.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct VariedAxis {
    /// The scenario value's TOML path.
    pub path: String,
    /// How it varies.
    pub axis: Axis,
    /// Elements of the array it names, if it names one.
    pub width: Option<usize>,
}

impl VariedAxis {
    /// The `k`-th grid value (`k < count`), before widening.
    fn grid_value(&self, k: u64) -> Value {
        match &self.axis {
            Axis::Values(v) => v[k as usize].clone(),
            Axis::Range {
                start,
                stop,
                count,
                integer,
            } => {
                let x = if *count == 1 {
                    *start
                } else {
                    start + (stop - start) * k as f64 / (*count - 1) as f64
                };
                self.widen(number(x, *integer))
            }
            _ => Value::Float(0.0),
        }
    }

    /// A scalar repeated to the width, for an array path.
    fn widen(&self, v: Value) -> Value {
        match (self.width, v) {
            (Some(n), v @ (Value::Float(_) | Value::Integer(_))) => Value::Array(vec![v; n]),
            (_, v) => v,
        }
    }
}

/// A validated sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    text: String,
    base_text: String,
    cli_set: Vec<String>,
    seed: u64,
    samples: u64,
    /// File `set` then the command line's.
    set: Vec<String>,
    variants: Vec<VariantFile>,
    axes: Vec<VariedAxis>,
    varies_seed: bool,
    len: u64,
    per_variant: u64,
    max_runs: u64,
    hash: String,
}

impl Sweep {
    /// Reads and validates a sweep file; every problem is named with its path.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::load_with(path, &SweepOptions::default())
    }

    /// [`Sweep::load`] with command-line options.
    pub fn load_with(path: &Path, options: &SweepOptions) -> Result<Self, ScenarioError> {
        // bounded: at most MAX_FILE_BYTES are read, also from a pipe
        let text = crate::input::read_file(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::from_toml_with(&text, dir, options)
    }

    /// Parses and validates sweep text; `base` is resolved against `dir`.
    pub fn from_toml(text: &str, dir: &Path) -> Result<Self, ScenarioError> {
        Self::from_toml_with(text, dir, &SweepOptions::default())
    }

    /// [`Sweep::from_toml`] with command-line options.
    pub fn from_toml_with(
        text: &str,
        dir: &Path,
        options: &SweepOptions,
    ) -> Result<Self, ScenarioError> {
        let file = parse_file(text)?;
        let base_text = match &file.base {
            Some(b) => crate::input::read_file(&dir.join(b))?,
            None => String::new(),
        };
        Self::build(text, file, base_text, options)
    }

    /// Builds a sweep from its text and the text of its base scenario (as a manifest
    /// stores them); `base` in the text is not read.
    pub fn from_texts(
        text: &str,
        base_text: &str,
        options: &SweepOptions,
    ) -> Result<Self, ScenarioError> {
        let file = parse_file(text)?;
        Self::build(text, file, base_text.to_string(), options)
    }

    fn build(
        text: &str,
        file: SweepFile,
        base_text: String,
        options: &SweepOptions,
    ) -> Result<Self, ScenarioError> {
        let mut issues: Vec<crate::Issue> = Vec::new();
        if file.samples == 0 {
            issues.push(issue("samples".into(), "must be at least 1".into()));
        }
        let max_runs = options
            .max_runs
            .or(file.max_runs)
            .unwrap_or(DEFAULT_MAX_RUNS);
        let mut set = file.set.clone();
        set.extend(options.set.iter().cloned());
        // The base as every run starts from it, to know which paths name arrays or integers.
        let resolved = resolved_base(&base_text, &set);
        let vary_paths: Vec<&str> = file.vary.iter().map(|v| v.path.trim()).collect();
        let mut set_lists: Vec<(String, &[String])> =
            vec![("set".into(), &file.set), ("--set".into(), &options.set)];
        for (v, variant) in file.variant.iter().enumerate() {
            set_lists.push((format!("variant[{v}].set"), &variant.set));
        }
        for (at, sets) in set_lists {
            for (k, s) in sets.iter().enumerate() {
                let path = s.split_once('=').map_or(s.as_str(), |(p, _)| p).trim();
                if path == "seed" {
                    issues.push(issue(
                        format!("{at}[{k}]"),
                        format!(
                            "`{s}`: the scenario seed of a sweep's runs is the sweep's `seed` plus \
                             the run's position in its variant; set the sweep's `seed`, or vary `seed`"
                        )
                    ));
                }
                if let Some(i) = vary_paths.iter().position(|v| covers(v, path)) {
                    issues.push(issue(
                        format!("{at}[{k}]"),
                        format!(
                            "`{s}` cannot apply: vary[{i}] sets `{}` in every run",
                            vary_paths[i]
                        ),
                    ));
                }
            }
        }
        for (v, variant) in file.variant.iter().enumerate() {
            if variant.name.chars().any(char::is_control) {
                issues.push(issue(
                    format!("variant[{v}].name"),
                    "must not contain control characters".into(),
                ));
            }
            if file.variant[..v].iter().any(|w| w.name == variant.name) {
                issues.push(issue(
                    format!("variant[{v}].name"),
                    format!("`{}` is the name of an earlier variant", variant.name),
                ));
            }
        }
        let mut axes = Vec::new();
        for (i, v) in file.vary.iter().enumerate() {
            let at = format!("vary[{i}]");
            let path = v.path.trim().to_string();
            if vary_paths[..i]
                .iter()
                .any(|p| covers(p, &path) || covers(&path, p))
            {
                issues.push(issue(
                    format!("{at}.path"),
                    format!("`{path}` is already varied by an earlier entry"),
                ));
            }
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
                issues.push(issue(
                    at.clone(),
                    "give exactly one of values, range, uniform, normal".into(),
                ));
                continue;
            }
            let target = lookup(&resolved, &path);
            let integer = target.is_some_and(Value::is_integer);
            let default_width = target.and_then(Value::as_array).map(Vec::len);
            let axis = if let Some(vals) = &v.values {
                if vals.is_empty() {
                    issues.push(issue(format!("{at}.values"), "must not be empty".into()));
                }
                if vals.len() > MAX_LISTED_VALUES {
                    issues.push(issue(
                        format!("{at}.values"),
                        format!("more than {MAX_LISTED_VALUES} values; use range"),
                    ));
                }
                let lists: Vec<usize> = vals
                    .iter()
                    .filter_map(|x| x.as_array().map(Vec::len))
                    .collect();
                let width = match lists.first() {
                    Some(&w) => {
                        if let Some(k) = lists.iter().position(|l| *l != w) {
                            issues.push(issue(
                                format!("{at}.values"),
                                format!(
                                    "arrays of different lengths ({w} and {}); give all the same length, or scalars",
                                    lists[k]
                                ),
                            ));
                        }
                        Some(w)
                    }
                    None => default_width,
                };
                for (k, x) in vals.iter().enumerate() {
                    if let Value::String(s) = x
                        && s.chars().any(char::is_control)
                    {
                        issues.push(issue(
                            format!("{at}.values[{k}]"),
                            "must not contain control characters".into(),
                        ));
                    }
                }
                let axis = VariedAxis {
                    path: path.clone(),
                    axis: Axis::Values(Vec::new()),
                    width,
                };
                let vals = vals.iter().map(|x| axis.widen(x.clone())).collect();
                axes.push(VariedAxis {
                    axis: Axis::Values(vals),
                    ..axis
                });
                continue;
            } else if let Some((start, stop, count)) = v.range {
                if count == 0 || !start.is_finite() || !stop.is_finite() {
                    issues.push(issue(
                        format!("{at}.range"),
                        "needs finite start, stop and a count ≥ 1".into(),
                    ));
                } else if !(stop - start).is_finite() {
                    issues.push(issue(
                        format!("{at}.range"),
                        "stop − start overflows; give a narrower range".into(),
                    ));
                }
                Axis::Range {
                    start,
                    stop,
                    count: count.max(1),
                    integer,
                }
            } else if let Some((lo, hi)) = v.uniform {
                match uniform(lo, hi) {
                    Ok(d) => Axis::Uniform(d, lo, hi),
                    Err(reason) => {
                        issues.push(issue(format!("{at}.uniform"), reason));
                        continue;
                    }
                }
            } else if let Some((mean, std)) = v.normal {
                match normal(mean, std) {
                    Ok(d) => Axis::Normal(d, mean, std),
                    Err(reason) => {
                        issues.push(issue(format!("{at}.normal"), reason));
                        continue;
                    }
                }
            } else {
                continue;
            };
            axes.push(VariedAxis {
                path,
                axis,
                width: default_width,
            });
        }
        let variants = if file.variant.is_empty() {
            vec![VariantFile {
                name: String::new(),
                set: Vec::new(),
            }]
        } else {
            file.variant.clone()
        };
        // The run count, with checked arithmetic and bounded before anything is built.
        let factors: Vec<(String, u64)> = axes
            .iter()
            .filter(|a| a.axis.is_grid())
            .map(|a| (a.path.clone(), a.axis.count()))
            .chain([
                ("samples".to_string(), file.samples.max(1)),
                ("variants".to_string(), variants.len() as u64),
            ])
            .collect();
        let len = factors
            .iter()
            .try_fold(1u64, |acc, (_, n)| acc.checked_mul(*n));
        let len = match len {
            Some(n) if n <= max_runs => n,
            _ => {
                let product = factors
                    .iter()
                    .filter(|(_, n)| *n > 1)
                    .map(|(p, n)| format!("{n} ({p})"))
                    .collect::<Vec<_>>()
                    .join(" × ");
                let total = len.map_or("more than 2⁶⁴".to_string(), |n| n.to_string());
                issues.push(issue(
                    "vary".into(),
                    format!(
                        "{product} = {total} runs, more than the limit of {max_runs} \
                         (raise it with `max_runs` in the sweep file or --max-runs)"
                    ),
                ));
                0
            }
        };
        if !issues.is_empty() {
            return Err(ScenarioError::Invalid(issues));
        }
        let per_variant = len / variants.len() as u64;
        let sweep = Sweep {
            hash: content_hash(text, &base_text, &options.set),
            text: text.to_string(),
            base_text,
            cli_set: options.set.clone(),
            seed: file.seed,
            samples: file.samples.max(1),
            set,
            variants,
            varies_seed: axes.iter().any(|a| a.path == "seed"),
            axes,
            len,
            per_variant,
            max_runs,
        };
        sweep.check_runs()?;
        Ok(sweep)
    }

    /// Every run must make a valid scenario: check the first run of each variant and each
    /// listed value (and both ends of each range) in the first run, naming the culprit.
    fn check_runs(&self) -> Result<(), ScenarioError> {
        let mut issues = Vec::new();
        for v in 0..self.variants.len() {
            let i = v as u64 * self.per_variant;
            if let Err(e) = self.scenario(i) {
                issues.push(crate::Issue {
                    path: if self.variants[v].name.is_empty() {
                        "vary".into()
                    } else {
                        format!("variant {}", self.variants[v].name)
                    },
                    reason: format!("the first run is not a valid scenario: {e}"),
                });
            }
        }
        if issues.is_empty() {
            let (_, first) = self.point(0);
            for (a, axis) in self.axes.iter().enumerate() {
                let ks: Vec<u64> = match &axis.axis {
                    // Every listed value, up to CHECKED_VALUES evenly spread ones.
                    Axis::Values(v) if v.len() as u64 <= CHECKED_VALUES => {
                        (1..v.len() as u64).collect()
                    }
                    Axis::Values(v) => {
                        let n = v.len() as u64;
                        (1..=CHECKED_VALUES)
                            .map(|k| k * (n - 1) / CHECKED_VALUES)
                            .collect()
                    }
                    Axis::Range { count, .. } if *count > 1 => vec![count - 1],
                    _ => Vec::new(),
                };
                for k in ks {
                    let mut values = first.clone();
                    values[a] = axis.grid_value(k);
                    if let Err(e) = self.scenario_of(0, 0, &values) {
                        let at = match axis.axis {
                            Axis::Values(_) => format!("vary[{a}].values[{k}]"),
                            _ => format!("vary[{a}].range"),
                        };
                        issues.push(crate::Issue {
                            path: at,
                            reason: format!(
                                "`{} = {}` does not make a valid scenario: {e}",
                                axis.path, values[a]
                            ),
                        });
                        break;
                    }
                }
            }
        }
        if issues.is_empty() {
            Ok(())
        } else {
            Err(ScenarioError::Invalid(issues))
        }
    }

    /// Number of runs.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// Whether the sweep has no runs (never, once validated).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The varied axes, in file order.
    pub fn axes(&self) -> &[VariedAxis] {
        &self.axes
    }

    /// The variants (one unnamed when the file has none).
    pub fn variants(&self) -> &[VariantFile] {
        &self.variants
    }

    /// The seed of the random axes.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The text of the base scenario.
    pub fn base_text(&self) -> &str {
        &self.base_text
    }

    /// The limit on the number of runs in force.
    pub fn max_runs(&self) -> u64 {
        self.max_runs
    }

    /// The sweep's content hash: SHA-256 of the sweep text, the base scenario's text and
    /// the command line's `--set`, as `sha256:<hex>`. Shards of one sweep share it.
    pub fn hash(&self) -> &str {
        &self.hash
    }

    fn named_variants(&self) -> bool {
        self.variants.iter().any(|v| !v.name.is_empty())
    }

    /// The column names of the varied values: `variant` (if any are named), then each path
    /// (`path[k]` per element for an array path).
    pub fn varied_columns(&self) -> Vec<String> {
        let mut cols = Vec::new();
        if self.named_variants() {
            cols.push("variant".to_string());
        }
        for a in &self.axes {
            match a.width {
                Some(n) => cols.extend((0..n).map(|k| format!("{}[{k}]", a.path))),
                None => cols.push(a.path.clone()),
            }
        }
        cols
    }

    /// Every column of `runs.csv`.
    pub fn columns(&self) -> Vec<String> {
        let mut c = vec!["run".to_string()];
        c.extend(self.varied_columns());
        c.extend(FIGURE_COLUMNS.iter().map(|s| s.to_string()));
        c
    }

    /// The grid digit of each axis for run `i` (0 for random axes): last axis fastest.
    fn digits(&self, i: u64) -> Vec<u64> {
        let j = i % self.per_variant;
        let mut rest = j / self.samples;
        let mut digits = vec![0; self.axes.len()];
        for (a, axis) in self.axes.iter().enumerate().rev() {
            let n = axis.axis.count();
            digits[a] = rest % n;
            rest /= n;
        }
        digits
    }

    /// The variant and the values of run `i` (deterministic: grid by mixed radix, draws
    /// from stream j of the seed, j = the run's position within its variant).
    pub fn point(&self, i: u64) -> (usize, Vec<Value>) {
        let variant = (i / self.per_variant) as usize;
        let j = i % self.per_variant;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(j);
        let values = self
            .digits(i)
            .into_iter()
            .zip(&self.axes)
            .map(|(k, a)| match &a.axis {
                Axis::Uniform(d, ..) => a.widen(Value::Float(d.sample(&mut rng))),
                Axis::Normal(d, ..) => a.widen(Value::Float(d.sample(&mut rng))),
                _ => a.grid_value(k),
            })
            .collect();
        (variant, values)
    }

    /// The scenario of run `i`.
    pub fn scenario(&self, i: u64) -> Result<Scenario, ScenarioError> {
        let (variant, values) = self.point(i);
        self.scenario_of(i, variant, &values)
    }

    fn scenario_of(
        &self,
        i: u64,
        variant: usize,
        values: &[Value],
    ) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml_with(&self.base_text, &self.overrides(i, variant, values))
    }

    /// The overrides of run `i`: the sweep's `set`, the command line's, the variant's, the
    /// varied values, the scenario seed.
    fn overrides(&self, i: u64, variant: usize, values: &[Value]) -> Vec<String> {
        let mut overrides = self.set.clone();
        overrides.extend(self.variants[variant].set.iter().cloned());
        for (a, v) in self.axes.iter().zip(values) {
            overrides.push(format!("{}={v}", a.path));
        }
        if !self.varies_seed {
            let j = i % self.per_variant;
            overrides.push(format!(
                "seed={}",
                self.seed.wrapping_add(j) & (i64::MAX as u64)
            ));
        }
        overrides
    }

    /// The resolved scenario file of run `i` (every default filled in, the run's overrides
    /// applied), as `amca check` prints it.
    pub fn scenario_file(&self, i: u64) -> Result<crate::ScenarioFile, ScenarioError> {
        let (variant, values) = self.point(i);
        crate::ScenarioFile::from_toml_with(&self.base_text, &self.overrides(i, variant, &values))
    }

    /// Runs `i` and returns its row.
    pub fn run_one(&self, i: u64) -> RunRow {
        let (variant, values) = self.point(i);
        let result = self
            .scenario_of(i, variant, &values)
            .map(|sc| run(&sc, &mut ()).summary)
            .map_err(|e| e.to_string());
        RunRow {
            index: i,
            variant: self.variants[variant].name.clone(),
            values,
            result,
        }
    }

    /// The `runs.csv` fields of a row (one line: control characters in messages become
    /// spaces).
    pub fn record(&self, row: &RunRow) -> Vec<String> {
        let mut r = vec![row.index.to_string()];
        if self.named_variants() {
            r.push(row.variant.clone());
        }
        for (a, v) in self.axes.iter().zip(&row.values) {
            match (a.width, v) {
                (Some(n), Value::Array(xs)) => {
                    r.extend((0..n).map(|k| xs.get(k).map_or(String::new(), csv_value)))
                }
                (Some(n), other) => r.extend((0..n).map(|_| csv_value(other))),
                (None, v) => r.push(csv_value(v)),
            }
        }
        let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
        match &row.result {
            Ok(s) => r.extend([
                s.status.as_str().to_string(),
                s.failure_cause.map_or("", |c| c.as_str()).to_string(),
                opt(s.failure_time),
                s.max_abs_error[0].to_string(),
                s.max_abs_error[1].to_string(),
                s.final_abs_error[0].to_string(),
                s.final_abs_error[1].to_string(),
                s.rms_error.to_string(),
                opt(s.settling_time_1px),
                s.max_abs_volts[0].to_string(),
                s.max_abs_volts[1].to_string(),
                s.saturated_fraction.to_string(),
                s.final_position_error[0].to_string(),
                s.final_position_error[1].to_string(),
                row.claims_hold().to_string(),
            ]),
            Err(e) => {
                r.extend(["invalid".to_string(), one_line(e)]);
                r.extend((0..12).map(|_| String::new()));
                r.push("false".into());
            }
        }
        r
    }
}

fn issue(path: String, reason: String) -> crate::Issue {
    crate::Issue { path, reason }
}

fn parse_file(text: &str) -> Result<SweepFile, ScenarioError> {
    crate::input::check_text(text)?;
    // the same messages as a scenario's: with a line, or the path, clipped
    toml::from_str(text).map_err(crate::input::parse_error)
}

/// Whether setting `outer` overwrites everything `inner` sets (same path, or `outer` is a
/// table or array containing it).
fn covers(outer: &str, inner: &str) -> bool {
    inner == outer
        || inner
            .strip_prefix(outer)
            .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
}

fn uniform(lo: f64, hi: f64) -> Result<Uniform<f64>, String> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err("needs finite low < high".into());
    }
    if !(hi - lo).is_finite() {
        return Err(format!(
            "high − low = {hi:e} − {lo:e} overflows: every draw would be the same"
        ));
    }
    if hi - lo <= 64.0 * f64::EPSILON * lo.abs().max(hi.abs()) {
        return Err(format!(
            "[{lo:e}, {hi:e}) holds fewer than 64 floating-point values; give the value itself"
        ));
    }
    Uniform::new(lo, hi).map_err(|e| e.to_string())
}

fn normal(mean: f64, std: f64) -> Result<Normal<f64>, String> {
    if !(mean.is_finite() && std.is_finite() && std > 0.0) {
        return Err(
            "needs a finite mean and a finite std > 0 (for std = 0, use values = [mean])".into(),
        );
    }
    if !(mean.abs() + 40.0 * std).is_finite() {
        return Err("mean ± 40 std overflows: draws would be infinite".into());
    }
    if std <= 64.0 * f64::EPSILON * mean.abs() {
        return Err(format!(
            "std {std:e} is below the resolution of mean {mean:e}: every draw would be the same"
        ));
    }
    Normal::new(mean, std).map_err(|e| e.to_string())
}

/// SHA-256 over the length-prefixed texts.
fn content_hash(text: &str, base_text: &str, cli_set: &[String]) -> String {
    let mut h = Sha256::new();
    h.update(b"amca-sweep/1\0");
    let mut part = |bytes: &[u8]| {
        h.update((bytes.len() as u64).to_le_bytes());
        h.update(bytes);
    };
    part(text.as_bytes());
    part(base_text.as_bytes());
    for s in cli_set {
        part(s.as_bytes());
    }
    let digest = h.finalize();
    let mut hex = String::from("sha256:");
    for b in digest {
        let _ = write!(hex, "{b:02x}");
    }
    hex
}

fn resolved_base(base_text: &str, set: &[String]) -> toml::Table {
    let mut table = crate::overrides::default_table();
    if let Ok(user) = base_text.parse::<toml::Table>() {
        crate::overrides::merge(&mut table, user);
    }
    for s in set {
        let _ = crate::overrides::apply(&mut table, s);
    }
    table
}

fn number(x: f64, integer: bool) -> Value {
    if integer && x.fract() == 0.0 && x.abs() < 9.0e15 {
        Value::Integer(x as i64)
    } else {
        Value::Float(x)
    }
}

/// The value at a dotted path with optional `[i]` indices.
fn lookup<'a>(table: &'a toml::Table, path: &str) -> Option<&'a Value> {
    let mut current: Option<&Value> = None;
    for seg in path.split('.') {
        let (name, index) = match seg.split_once('[') {
            Some((n, rest)) => (n, rest.strip_suffix(']')?.parse::<usize>().ok()),
            None => (seg, None),
        };
        let t = match current {
            None => table,
            Some(v) => v.as_table()?,
        };
        let mut v = t.get(name)?;
        if let Some(k) = index {
            v = v.as_array()?.get(k)?;
        }
        current = Some(v);
    }
    current
}

fn csv_value(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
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

fn csv_writer<W: Write>(w: W) -> csv::Writer<W> {
    csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .quote_style(csv::QuoteStyle::Necessary)
        .from_writer(w)
}

fn csv_reader<R: Read>(r: R) -> csv::Reader<R> {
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

fn csv_line(fields: &[String]) -> String {
    let mut w = csv_writer(Vec::new());
    let _ = w.write_record(fields);
    let mut bytes = w.into_inner().unwrap_or_default();
    bytes.pop();
    String::from_utf8(bytes).unwrap_or_default()
}

/// The number of worker threads `jobs` asks for on this machine: 0 means every core the
/// process may use, and more than that is clamped to it.
pub fn threads(jobs: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if jobs == 0 { cores } else { jobs.min(cores) }
}

/// Runs every run of `sweep` on `jobs` threads (see [`threads`]), calling `each` with the
/// rows in index order; memory stays bounded (batches of 64 runs per thread).
pub fn run_sweep(
    sweep: &Sweep,
    jobs: usize,
    each: impl FnMut(&RunRow) -> io::Result<()>,
) -> io::Result<()> {
    run_range(sweep, 0..sweep.len(), jobs, each)
}

/// [`run_sweep`] over the runs `range` only.
pub fn run_range(
    sweep: &Sweep,
    range: Range<u64>,
    jobs: usize,
    mut each: impl FnMut(&RunRow) -> io::Result<()>,
) -> io::Result<()> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads(jobs))
        .build()
        .map_err(io::Error::other)?;
    let batch = (BATCH_PER_THREAD * pool.current_num_threads()) as u64;
    let end = range.end.min(sweep.len());
    let mut start = range.start;
    while start < end {
        let stop = start.saturating_add(batch).min(end);
        let rows: Vec<RunRow> = pool.install(|| {
            (start..stop)
                .into_par_iter()
                .map(|i| sweep.run_one(i))
                .collect()
        });
        for r in &rows {
            each(r)?;
        }
        start = stop;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Statistics for summary.md, computed from the runs.csv records (so a merge, which reads
// them back, computes exactly what the sweep did).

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
        if record.len() != fig + FIGURE_COLUMNS.len() {
            return Err(format!(
                "{} fields, expected {}",
                record.len(),
                fig + FIGURE_COLUMNS.len()
            ));
        }
        let index: u64 = record[0]
            .parse()
            .map_err(|_| format!("run index `{}` is not a number", record[0]))?;
        let num = |k: usize| -> Result<f64, String> {
            record[fig + k].parse::<f64>().map_err(|_| {
                format!(
                    "{} = `{}` is not a number",
                    FIGURE_COLUMNS[k],
                    record[fig + k]
                )
            })
        };
        let f = match record[fig].as_str() {
            "invalid" => Figures {
                status: "invalid".into(),
                cause: "invalid-scenario".into(),
                final_error: f64::NAN,
                rms: f64::NAN,
                max_volts: f64::NAN,
                settling: None,
                claims_hold: false,
            },
            status => Figures {
                status: status.to_string(),
                cause: record[fig + 1].clone(),
                final_error: num(5)?.max(num(6)?),
                rms: num(7)?,
                max_volts: num(9)?.max(num(10)?),
                settling: if record[fig + 8].is_empty() {
                    None
                } else {
                    Some(num(8)?)
                },
                claims_hold: record[fig + 14] == "true",
            },
        };
        let finished = f.status == "ok";
        self.runs += 1;
        self.claims_hold += u64::from(f.claims_hold);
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
                "| {} | runs | finished | claims hold | final max \\|Δy\\| mean (px) | median | RMS \\|e\\| mean (px) | median | max \\|u\\| mean (V) | settled to 1 px | settling median (s) |",
                t.title
            );
            let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
            for g in &t.groups {
                let o = |v: Option<f64>| v.map_or("–".to_string(), sig);
                let _ = writeln!(
                    md,
                    "| {} | {} | {:.1} % | {:.1} % | {} | {} | {} | {} | {} | {:.1} % | {} |",
                    g.label.replace('|', "\\|"),
                    g.runs,
                    pct(g.finished, g.runs),
                    pct(g.claims_hold, g.runs),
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
        other => csv_value(other),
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

// ---------------------------------------------------------------------------------------
// Shards, manifests, output folders, merge.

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

    fn write(&self, dir: &Path) -> Result<(), SweepError> {
        let json = serde_json::to_string_pretty(self).map_err(io::Error::other);
        let json = json.map_err(|e| SweepError::io(dir.join(MANIFEST), e))?;
        write_atomic(&dir.join(MANIFEST), format!("{json}\n").as_bytes())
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
/// The lock file held while a process writes the folder.
pub const LOCK: &str = ".lock";

/// Why a sweep, a shard or a merge could not be done.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// Bad input: inconsistent shards, a partial output of another sweep, bad rows.
    #[error("{0}")]
    Input(String),
    /// Another process holds the output folder.
    #[error(
        "{} is being written by another amca process (it holds the lock {}); wait for it or choose another --out",
        dir.display(),
        dir.join(LOCK).display()
    )]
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

/// Writes `bytes` to `path` atomically: a uniquely named temporary file in the same folder,
/// then rename.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut f = temp_in(dir).map_err(|e| SweepError::io(path.into(), e))?;
    f.write_all(bytes)
        .and_then(|()| f.flush())
        .map_err(|e| SweepError::io(path.into(), e))?;
    f.persist(path)
        .map_err(|e| SweepError::io(path.into(), e.error))?;
    Ok(())
}

/// A uniquely named temporary file in `dir`, readable by all as an ordinary output file
/// (tempfile's default is 0600).
fn temp_in(dir: &Path) -> io::Result<tempfile::NamedTempFile> {
    let f = tempfile::Builder::new()
        .prefix(".amca-")
        .suffix(".tmp")
        .tempfile_in(dir)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        f.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    Ok(f)
}

/// An exclusive lock on an output folder, held while it lives.
#[derive(Debug)]
pub struct DirLock {
    _file: File,
}

impl DirLock {
    /// Creates `dir` if needed and locks it; fails at once if another process holds it.
    pub fn acquire(dir: &Path) -> Result<Self, SweepError> {
        std::fs::create_dir_all(dir).map_err(|e| SweepError::io(dir.into(), e))?;
        let path = dir.join(LOCK);
        let file = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(|e| SweepError::io(path.clone(), e))?;
        match file.try_lock() {
            Ok(()) => Ok(Self { _file: file }),
            Err(std::fs::TryLockError::WouldBlock) => Err(SweepError::Locked { dir: dir.into() }),
            Err(std::fs::TryLockError::Error(e)) => Err(SweepError::io(path, e)),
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
/// appended to `runs.csv.partial` a batch at a time, renamed to `runs.csv` at the end;
/// then `summary.md` and `manifest.json` (complete) are written atomically. With
/// `resume`, the complete rows of an earlier partial file of the same sweep and shard are
/// kept (a torn last line is cut) and the shard goes on from there.
/// `progress(done, total)` after each batch.
pub fn run_to_dir(
    sweep: &Sweep,
    dir: &Path,
    options: &RunOptions,
    mut progress: impl FnMut(u64, u64),
) -> Result<ShardOutcome, SweepError> {
    let _lock = DirLock::acquire(dir)?;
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
        File::options()
            .append(true)
            .open(&partial)
            .map_err(io_err)?
    } else {
        manifest.write(dir)?;
        let mut f = File::create(&partial).map_err(io_err)?;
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
    std::fs::rename(&partial, dir.join(RUNS)).map_err(|e| SweepError::io(dir.join(RUNS), e))?;
    write_atomic(
        &dir.join(SUMMARY),
        stats.markdown(&options.title).as_bytes(),
    )?;
    manifest.done = done;
    manifest.complete = true;
    manifest.write(dir)?;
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
    let _lock = DirLock::acquire(out)?;
    let runs_path = out.join(RUNS);
    let io_out = |e| SweepError::io(runs_path.clone(), e);
    let tmp = temp_in(out).map_err(io_out)?;
    let mut w = csv_writer(io::BufWriter::with_capacity(1 << 16, tmp));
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
    let tmp = w
        .into_inner()
        .map_err(|e| io_out(io::Error::other(e.to_string())))?
        .into_inner()
        .map_err(|e| io_out(e.into_error()))?;
    tmp.persist(&runs_path).map_err(|e| io_out(e.error))?;
    write_atomic(&out.join(SUMMARY), stats.markdown(&title).as_bytes())?;
    let mut manifest = first.clone();
    manifest.title = title;
    manifest.shard = 1;
    manifest.shards = 1;
    manifest.first_run = 0;
    manifest.end_run = first.runs_total;
    manifest.done = first.runs_total;
    manifest.complete = true;
    manifest.write(out)?;
    Ok(MergeOutcome { stats, manifest })
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}
