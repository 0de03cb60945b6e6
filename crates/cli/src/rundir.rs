//! A run directory as `amca run --out DIR` writes it: `run.csv` (read by header names),
//! `summary.json` and, when present, `scenario.toml` (the resolved scenario; without it
//! the defaults of an empty scenario are assumed). Shared by `plot`, `compare` and `view`.

use crate::Failure;
use figures::Table;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Largest `run.csv` read (a 10 s run at 1 kHz is about 4 MB).
pub const MAX_CSV_BYTES: u64 = 1 << 30;
/// Largest `summary.json` / `scenario.toml` read.
const MAX_SMALL_BYTES: u64 = 16 << 20;

/// What the figures and the viewer need from the run's scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Meta {
    /// Whether `scenario.toml` was found (else: defaults).
    pub from_file: bool,
    /// V_max, V.
    pub v_max: f64,
    /// Link lengths l1, l2 (l2 to the target), m.
    pub lengths: [f64; 2],
    /// α_λ, px/m.
    pub alpha_lambda: f64,
    /// Camera rotation φ, rad.
    pub phi: f64,
    /// Where the optical axis meets the plane, m.
    pub optical_center: [f64; 2],
    /// Image centre (u0, v0), px.
    pub principal_point: [f64; 2],
    /// Sensor size, px.
    pub resolution: [u32; 2],
    /// Camera frame rate, Hz.
    pub frame_rate: f64,
    /// The target y_f, px.
    pub target: [f64; 2],
    /// t_f of the quintic, s.
    pub t_f: f64,
    /// Simulated duration asked for, s.
    pub duration: f64,
    /// Radius of the target disc on the end effector, m (spec 5.1).
    pub target_radius: f64,
}

impl Meta {
    /// Reads the values from a resolved scenario file and its validated scenario (the one
    /// place that knows `scenario::Scenario`'s shape).
    fn from_scenario(f: &scenario::ScenarioFile, sc: &scenario::Scenario, from_file: bool) -> Self {
        let cam = &f.camera;
        let geometry = sc.geometry();
        let target = sc.target();
        Self {
            from_file,
            v_max: sc.v_max(),
            lengths: [geometry.l1, geometry.l2],
            alpha_lambda: cam.alpha_lambda(),
            phi: cam.phi,
            optical_center: cam.optical_center,
            principal_point: cam.principal_point,
            resolution: cam.resolution,
            frame_rate: sc.frame_rate(),
            target: [target[0], target[1]],
            t_f: sc.t_f(),
            duration: sc.duration(),
            target_radius: f.target.radius,
        }
    }

    /// Parses and validates scenario text (`""`: the defaults).
    fn from_toml(text: &str, from_file: bool) -> Result<Self, scenario::ScenarioError> {
        let f = scenario::ScenarioFile::from_toml_with(text, &[])?;
        let sc = scenario::Scenario::build(&f)?;
        Ok(Self::from_scenario(&f, &sc, from_file))
    }
}

/// One run directory, loaded.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The folder.
    pub dir: PathBuf,
    /// Its label in legends (the folder's name, made unique among the runs shown).
    pub label: String,
    /// `run.csv`.
    pub table: Table,
    /// `summary.json`, as written (fields read by name).
    pub summary: Value,
    /// From `scenario.toml` or the defaults.
    pub meta: Meta,
}

fn read_bounded(path: &Path, max: u64) -> Result<String, Failure> {
    let len = std::fs::metadata(path)
        .map_err(|e| Failure::input(format!("cannot read {}: {e}", path.display())))?
        .len();
    if len > max {
        return Err(Failure::input(format!(
            "{}: {len} bytes, more than the {max} this command reads",
            path.display()
        )));
    }
    std::fs::read_to_string(path)
        .map_err(|e| Failure::input(format!("cannot read {}: {e}", path.display())))
}

impl RunDir {
    /// Loads `dir`: run.csv and summary.json are required, scenario.toml optional.
    pub fn load(dir: &Path) -> Result<Self, Failure> {
        if !dir.is_dir() {
            return Err(Failure::input(format!(
                "{} is not a directory (expected a run folder written by `amca run --out DIR`)",
                dir.display()
            )));
        }
        if !dir.join("run.csv").exists() && dir.join("runs.csv").exists() {
            return Err(Failure::input(format!(
                "{} is a sweep folder (runs.csv, one row per run), not a run folder: `amca view {}` shows a sweep; `amca plot` draws run folders (`amca run --out DIR`)",
                dir.display(),
                dir.display()
            )));
        }
        // A folder `amca run` wrote has its marker: say so when the files are not the ones
        // it wrote (edited since, or a write interrupted), and read them as they are.
        if dir.join(records::MARKER_FILE).is_file() {
            if let Err(e) = records::read_complete(dir) {
                eprintln!("warning: {}: {e}; reading it as it is", dir.display());
            }
        } else {
            eprintln!(
                "warning: {} has no {}: not written by `amca run`, or its writing was interrupted; reading it as it is",
                dir.display(),
                records::MARKER_FILE
            );
        }
        let csv_path = dir.join("run.csv");
        let table = Table::parse(&read_bounded(&csv_path, MAX_CSV_BYTES)?)
            .map_err(|e| Failure::input(format!("{}: {e}", csv_path.display())))?;
        for col in ["t", "q1", "q2", "yd1", "yd2", "e1", "e2", "u1", "u2"] {
            table
                .require(col)
                .map_err(|e| Failure::input(format!("{}: {e}", csv_path.display())))?;
        }
        let sum_path = dir.join("summary.json");
        let summary: Value = serde_json::from_str(&read_bounded(&sum_path, MAX_SMALL_BYTES)?)
            .map_err(|e| Failure::input(format!("{}: {e}", sum_path.display())))?;
        if !summary.is_object() {
            return Err(Failure::input(format!(
                "{}: expected a JSON object",
                sum_path.display()
            )));
        }
        let sc_path = dir.join("scenario.toml");
        let meta = if sc_path.is_file() {
            let text = read_bounded(&sc_path, MAX_SMALL_BYTES)?;
            Meta::from_toml(&text, true)
                .map_err(|e| Failure::input(format!("{}: {e}", sc_path.display())))?
        } else {
            Meta::from_toml("", false).map_err(Failure::input)?
        };
        let label = dir
            .canonicalize()
            .ok()
            .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| dir.display().to_string());
        Ok(Self {
            dir: dir.to_path_buf(),
            label,
            table,
            summary,
            meta,
        })
    }

    /// The task verdict of summary.json (None when absent or of another layout).
    pub fn verdict(&self) -> Option<sim::Verdict> {
        serde_json::from_value(self.summary.get("verdict")?.clone()).ok()
    }

    /// A number of summary.json by key (NaN when absent or not a number).
    pub fn num(&self, key: &str) -> f64 {
        self.summary
            .get(key)
            .and_then(Value::as_f64)
            .unwrap_or(f64::NAN)
    }

    /// Element `i` of a numeric array of summary.json (NaN when absent).
    pub fn num_at(&self, key: &str, i: usize) -> f64 {
        self.summary
            .get(key)
            .and_then(|v| v.get(i))
            .and_then(Value::as_f64)
            .unwrap_or(f64::NAN)
    }

    /// A numeric array of summary.json (empty when absent).
    pub fn vec(&self, key: &str) -> Vec<f64> {
        self.summary
            .get(key)
            .and_then(Value::as_array)
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default()
    }

    /// A text field of summary.json (empty when absent).
    pub fn text(&self, key: &str) -> String {
        match self.summary.get(key) {
            Some(Value::String(s)) => s.clone(),
            Some(Value::Null) | None => String::new(),
            Some(other) => other.to_string(),
        }
    }

    /// The simulated duration: summary.json's, else the last t.
    pub fn duration(&self) -> f64 {
        let d = self.num("simulated_time");
        if d.is_finite() && d > 0.0 {
            d
        } else {
            self.table
                .col("t")
                .and_then(|t| t.last().copied())
                .unwrap_or(0.0)
        }
    }

    /// The run as the figure module reads it.
    pub fn series(&self) -> Result<figures::RunSeries, Failure> {
        figures::RunSeries::from_table(
            &self.table,
            self.label.clone(),
            self.meta.v_max,
            self.vec("true_theta"),
            Some(self.duration()),
        )
        .map_err(|e| Failure::input(format!("{}: {e}", self.dir.join("run.csv").display())))
    }
}

/// Loads several runs and makes their labels unique (a folder name shared by two runs gets
/// its parent's name in front, then a number).
pub fn load_all(dirs: &[PathBuf]) -> Result<Vec<RunDir>, Failure> {
    let mut runs = dirs
        .iter()
        .map(|d| RunDir::load(d))
        .collect::<Result<Vec<_>, _>>()?;
    for k in 0..runs.len() {
        if runs.iter().filter(|r| r.label == runs[k].label).count() > 1 {
            let parent = runs[k]
                .dir
                .canonicalize()
                .ok()
                .and_then(|d| {
                    d.parent()
                        .and_then(|p| p.file_name())
                        .map(|n| n.to_string_lossy().into_owned())
                })
                .unwrap_or_default();
            if !parent.is_empty() {
                runs[k].label = format!("{parent}/{}", runs[k].label);
            }
        }
    }
    for k in 0..runs.len() {
        let same = (0..k).filter(|&j| runs[j].label == runs[k].label).count();
        if same > 0 {
            runs[k].label = format!("{} ({})", runs[k].label, same + 1);
        }
    }
    Ok(runs)
}

/// A failure to write output (exit code 4).
pub fn output_failure(e: impl Into<Box<dyn std::error::Error>>) -> Failure {
    Failure::output(e)
}

/// Whether `dir` holds anything. records' own files (the lock, temporaries) start with a
/// dot and do not count: a folder holding only them was never committed to.
pub fn occupied(dir: &Path) -> bool {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .any(|e| !e.file_name().to_string_lossy().starts_with('.'))
        })
        .unwrap_or(false)
}

/// Where a run goes: `--out DIR` (an existing folder that holds anything is replaced only
/// with `--force`), or without `--out` a new folder `runs/<scenario>-<n>` (the first free
/// n, claimed by creating it, so two runs at once never share one).
pub fn output_folder(out: Option<&Path>, force: bool, scenario: &Path) -> Result<PathBuf, Failure> {
    if let Some(dir) = out {
        if occupied(dir) && !force {
            return Err(Failure::input(format!(
                "{} exists and is not empty: pass --force to replace its run, or choose another --out (without --out each run gets a new folder under runs/)",
                dir.display()
            )));
        }
        return Ok(dir.to_path_buf());
    }
    let stem = scenario
        .file_stem()
        .map_or_else(|| "run".to_string(), |s| s.to_string_lossy().into_owned());
    let parent = Path::new("runs");
    std::fs::create_dir_all(parent)
        .map_err(|e| Failure::output(format!("cannot create {}: {e}", parent.display())))?;
    for n in 1..=1_000_000u32 {
        let dir = parent.join(format!("{stem}-{n}"));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => {
                return Err(Failure::output(format!(
                    "cannot create {}: {e}",
                    dir.display()
                )));
            }
        }
    }
    Err(Failure::output(format!(
        "{}: a million runs of {stem} already; pass --out",
        parent.display()
    )))
}
