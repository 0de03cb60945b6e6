//! # amca-python: the `amca` Python package's native module (`amca._amca`)
//!
//! PyO3 + numpy bindings of the workspace: `run` simulates a scenario with the GIL
//! released and hands every `run.csv` column to numpy as a `Vec<f64>` moved into the
//! array (no per-element copy); `model` evaluates the arm model at one state; `sweep`
//! runs a sweep file in parallel. The Python-facing API (the `Run` class, argument
//! handling, docstrings) lives in `python/amca/__init__.py`; this module is its engine and
//! is not meant to be imported directly.
//!
//! The core crates do not depend on PyO3: this crate is the only one that links Python.
//!
//! ```text
//! >>> import amca
//! >>> run = amca.run("scenarios/paper.toml")
//! >>> run["e1"][-1], run.summary["status"]
//! ```

use nalgebra::Vector2;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use scenario::{Scenario, ScenarioFile};
use sim::{Recorder, StepRecord};
use std::io;
use std::path::{Path, PathBuf};

mod servo;

pyo3::create_exception!(
    amca,
    ScenarioError,
    PyValueError,
    "A scenario (or sweep) that cannot be loaded: unreadable, not TOML, an unknown key, or \
     values out of range. The message names every invalid TOML path, as the CLI does; \
     `issues` is the list of (path, reason) pairs when values are out of range."
);

/// Converts a sim scenario error into `amca.ScenarioError`, with `issues` set.
fn scenario_error(py: Python<'_>, e: &scenario::ScenarioError) -> PyErr {
    let err = ScenarioError::new_err(e.to_string());
    let issues: Vec<(String, String)> = match e {
        scenario::ScenarioError::Invalid(list) => list
            .iter()
            .map(|i| (i.path.clone(), i.reason.clone()))
            .collect(),
        _ => Vec::new(),
    };
    if let Err(set) = err.value(py).setattr("issues", issues) {
        return set;
    }
    err
}

/// A Python value (None excluded) as a TOML value: bool, int, float, str, sequences,
/// dicts, and anything with `tolist()` (numpy arrays and scalars). Nested at most
/// `scenario::input::MAX_NESTING` deep, as a scenario file is (a deeper value, or a
/// `tolist()` that never ends, is an error, not a stack overflow).
fn to_toml(v: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<toml::Value> {
    use toml::Value;
    if depth > scenario::input::MAX_NESTING {
        return Err(ScenarioError::new_err(format!(
            "{path}: nested deeper than {} levels",
            scenario::input::MAX_NESTING
        )));
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        let i: i64 = v.extract().map_err(|_| {
            ScenarioError::new_err(format!("{path}: integer out of the 64-bit range"))
        })?;
        return Ok(Value::Integer(i));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(v.extract()?));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(Value::String(s.extract::<String>()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(Value::Table(to_table(d, path, depth + 1)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            out.push(to_toml(&item?, &format!("{path}[{i}]"), depth + 1)?);
        }
        return Ok(Value::Array(out));
    }
    if v.hasattr("tolist")? {
        let plain = v.call_method0("tolist")?;
        if !plain.is(v) {
            return to_toml(&plain, path, depth + 1);
        }
    }
    Err(ScenarioError::new_err(format!(
        "{path}: cannot be written as TOML (a {})",
        v.get_type().name()?
    )))
}

/// A Python dict (string keys) as a TOML table.
fn to_table(d: &Bound<'_, PyDict>, path: &str, depth: usize) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k
            .extract()
            .map_err(|_| ScenarioError::new_err(format!("{path}: keys must be strings")))?;
        let sub = if path.is_empty() {
            key.clone()
        } else {
            format!("{path}.{key}")
        };
        if v.is_none() {
            continue; // None = the default
        }
        t.insert(key, to_toml(&v, &sub, depth)?);
    }
    Ok(t)
}

/// `overrides` as `--set` strings: a dict TOML path → value (a str is taken verbatim as
/// the `--set` text, anything else is written as a TOML literal), or a sequence of
/// `"path=value"` strings.
fn override_specs(overrides: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(o) = overrides else {
        return Ok(Vec::new());
    };
    if o.is_none() {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    if let Ok(d) = o.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let path: String = k
                .extract()
                .map_err(|_| ScenarioError::new_err("overrides: keys must be TOML paths (str)"))?;
            let value = match v.cast::<PyString>() {
                Ok(s) => s.extract::<String>()?,
                Err(_) => to_toml(&v, &path, 0)?.to_string(),
            };
            out.push(format!("{path}={value}"));
        }
        return Ok(out);
    }
    if o.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(
            "overrides: expected a dict of TOML path -> value or a list of \"path=value\" strings",
        ));
    }
    for item in o.try_iter()? {
        out.push(item?.extract().map_err(|_| {
            PyTypeError::new_err("overrides: a sequence must hold \"path=value\" strings")
        })?);
    }
    Ok(out)
}

/// Loads a scenario from a path (str or os.PathLike), TOML text or a dict, with overrides;
/// returns the resolved file (every default filled in) and the validated scenario.
pub(crate) fn load_scenario(
    py: Python<'_>,
    scenario: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyAny>>,
) -> PyResult<(ScenarioFile, Scenario)> {
    let set = override_specs(overrides)?;
    let from_text = |text: &str| -> Result<(ScenarioFile, Scenario), scenario::ScenarioError> {
        let file = ScenarioFile::from_toml_with(text, &set)?;
        let sc = Scenario::build(&file)?;
        Ok((file, sc))
    };
    let result = match scenario {
        None => from_text(""),
        Some(s) if s.is_none() => from_text(""),
        Some(s) => {
            if let Ok(d) = s.cast::<PyDict>() {
                // Read as a table, not as text: its problems are named by path, with no
                // "line 1" of a text the user never wrote.
                let table = to_table(d, "", 0)?;
                ScenarioFile::from_table_with(table, &set).and_then(|file| {
                    let sc = Scenario::build(&file)?;
                    Ok((file, sc))
                })
            } else if let Ok(text) = s.cast::<PyString>() {
                let text: String = text.extract()?;
                if looks_like_path(&text) {
                    Scenario::load_file(Path::new(&text), &set)
                } else {
                    from_text(&text)
                }
            } else if let Ok(path) = s.extract::<PathBuf>() {
                Scenario::load_file(&path, &set)
            } else {
                return Err(PyTypeError::new_err(format!(
                    "scenario: expected a path, TOML text or a dict, got a {}",
                    s.get_type().name()?
                )));
            }
        }
    };
    result.map_err(|e| scenario_error(py, &e))
}

/// A string names a file (rather than holding TOML) when it is one line, names an
/// existing file or directory (a directory is then reported as such, with the run's
/// scenario.toml when it has one), or ends in `.toml` (then a missing file is reported as
/// such).
fn looks_like_path(text: &str) -> bool {
    let one_line = !text.contains('\n');
    one_line
        && !text.trim().is_empty()
        && (Path::new(text).exists() || text.trim_end().ends_with(".toml"))
}

/// Records every `decimation`-th step straight into one `Vec<f64>` per `run.csv` column
/// (the columns of [`sim::RUN_COLUMNS`]; flags as 0.0/1.0, an empty cell as NaN).
struct Columns {
    columns: Vec<(String, &'static sim::RunColumn, usize)>,
    cols: Vec<Vec<f64>>,
    decimation: u64,
    seen: u64,
}

impl Columns {
    fn new(n_theta: usize, decimation: u32, capacity: usize) -> Self {
        let columns = sim::run_columns(n_theta);
        Self {
            cols: (0..columns.len())
                .map(|_| Vec::with_capacity(capacity))
                .collect(),
            columns,
            decimation: u64::from(decimation.max(1)),
            seen: 0,
        }
    }
}

impl Recorder for Columns {
    #[inline]
    fn record(&mut self, s: &StepRecord) -> io::Result<()> {
        if self.seen.is_multiple_of(self.decimation) {
            for ((_, c, i), out) in self.columns.iter().zip(&mut self.cols) {
                out.push((c.value)(s, *i).unwrap_or(f64::NAN));
            }
        }
        self.seen += 1;
        Ok(())
    }
}

/// What [`run`] returns: column names, one array per column, the summary as JSON, the
/// failure message of a diverged run and the resolved scenario (for `Run.to_mcap`).
type RunParts<'py> = (
    Vec<String>,
    Vec<Bound<'py, PyArray1<f64>>>,
    String,
    Option<String>,
    String,
);

/// Runs a scenario (GIL released). Returns (columns, arrays, summary JSON, error or None).
#[pyfunction]
#[pyo3(signature = (scenario=None, overrides=None))]
fn run<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    overrides: Option<&Bound<'py, PyAny>>,
) -> PyResult<RunParts<'py>> {
    let (file, sc) = load_scenario(py, scenario, overrides)?;
    let resolved = scenario::resolved::to_commented_toml(&file);
    let n_theta = sc.n_theta();
    let decimation = sc.decimation();
    // The rows are held in memory: bounded as the CLI bounds run.csv (the same limit in
    // bytes, here 8 per value), before anything is allocated.
    let rows = sc.steps() / u64::from(decimation.max(1)) + 1;
    let columns = sim::run_columns(n_theta).len() as u64;
    let bytes = rows.saturating_mul(columns).saturating_mul(8);
    let limit = study::output::MAX_OUTPUT_BYTES;
    if bytes > limit {
        let fits = (limit / (columns * 8).max(1)).max(1);
        return Err(PyValueError::new_err(format!(
            "the run would hold {rows} rows × {columns} columns ({:.1} GB) in memory; the limit is {:.1} GB: record fewer rows with record.decimation={}",
            bytes as f64 / 1e9,
            limit as f64 / 1e9,
            sc.steps().div_ceil(fits).max(u64::from(decimation) + 1)
        )));
    }
    let capacity = usize::try_from(rows).unwrap_or(0);
    let (names, cols, outcome) = py.detach(|| {
        let mut rec = Columns::new(n_theta, decimation, capacity);
        let outcome = scenario::run(&sc, &mut rec);
        let names: Vec<String> = rec.columns.into_iter().map(|c| c.0).collect();
        (names, rec.cols, outcome)
    });
    let arrays = cols.into_iter().map(|c| c.into_pyarray(py)).collect();
    let summary = serde_json::to_string(&sc.summary_json(&outcome.summary))
        .map_err(|e| PyValueError::new_err(format!("summary: {e}")))?;
    Ok((
        names,
        arrays,
        summary,
        outcome.error.map(|e| e.to_string()),
        resolved,
    ))
}

/// `Run.to_mcap`: the run's columns (run.csv's, in its order; NaN = an empty cell) as the
/// MCAP log `amca run --mcap` writes (crate mcap-log; no frames), atomically at `path`.
#[pyfunction]
fn write_mcap(
    py: Python<'_>,
    path: PathBuf,
    names: Vec<String>,
    arrays: Vec<numpy::PyReadonlyArray1<'_, f64>>,
    summary: &str,
    scenario_toml: &str,
) -> PyResult<()> {
    let sc = Scenario::from_toml(scenario_toml).map_err(|e| scenario_error(py, &e))?;
    mcap_log::check_columns(&names, sc.n_theta())
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let columns: Vec<&[f64]> = arrays
        .iter()
        .map(|a| a.as_slice())
        .collect::<Result<_, _>>()
        .map_err(|e| PyValueError::new_err(format!("a column is not contiguous: {e}")))?;
    let rows = columns.first().map_or(0, |c| c.len());
    if columns.len() != names.len() || columns.iter().any(|c| c.len() != rows) {
        return Err(PyValueError::new_err(
            "one array per column name, all of the same length",
        ));
    }
    let summary: serde_json::Value = serde_json::from_str(summary)
        .map_err(|e| PyValueError::new_err(format!("summary: {e}")))?;
    let source = mcap_log::Source {
        producer: "amca.Run.to_mcap",
        scenario_toml,
        geometry: sc.geometry(),
        n_theta: sc.n_theta(),
        truth: true,
        images: false,
    };
    py.detach(|| {
        let mut log = mcap_log::McapLog::create(&path, &source)?;
        let mut row = vec![None; columns.len()];
        for r in 0..rows {
            for (cell, column) in row.iter_mut().zip(&columns) {
                *cell = Some(column[r]).filter(|x| !x.is_nan());
            }
            log.row(&row)?;
        }
        log.commit(&summary)
    })
    .map_err(|e: mcap_log::McapLogError| {
        PyOSError::new_err(format!("cannot write {}: {e}", path.display()))
    })
}

/// A 2-vector from a float sequence or array; a ValueError naming `what` otherwise.
fn pair(v: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector2<f64>> {
    let xs: Vec<f64> = v
        .extract()
        .or_else(|_| v.call_method0("tolist").and_then(|l| l.extract()))
        .map_err(|_| PyValueError::new_err(format!("{what}: expected two numbers")))?;
    if xs.len() != 2 {
        return Err(PyValueError::new_err(format!(
            "{what}: expected two numbers, got {}",
            xs.len()
        )));
    }
    if !xs.iter().all(|x| x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what}: expected finite numbers, got {xs:?}"
        )));
    }
    Ok(Vector2::new(xs[0], xs[1]))
}

/// A (R × C) matrix as a C-ordered numpy array, moved (not copied per element).
fn matrix<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &nalgebra::SMatrix<f64, R, C>,
) -> PyResult<Bound<'py, PyAny>> {
    let data: Vec<f64> = (0..R)
        .flat_map(|i| (0..C).map(move |j| m[(i, j)]))
        .collect();
    let a =
        Array2::from_shape_vec((R, C), data).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any())
}

/// The arm model at one state; a dict keyed as `amca model --json`.
#[pyfunction]
#[pyo3(signature = (q, qd, v=None, a=None, scenario=None))]
fn model<'py>(
    py: Python<'py>,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    v: Option<&Bound<'py, PyAny>>,
    a: Option<&Bound<'py, PyAny>>,
    scenario: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let q = pair(q, "q")?;
    let qd = pair(qd, "qd")?;
    let v = v
        .filter(|x| !x.is_none())
        .map(|x| pair(x, "v"))
        .transpose()?;
    let a = a
        .filter(|x| !x.is_none())
        .map(|x| pair(x, "a"))
        .transpose()?;
    let m = match scenario.filter(|s| !s.is_none()) {
        Some(s) => load_scenario(py, Some(s), None)?.1.model_at(q, qd, v, a),
        None => {
            robot_model::ModelAt::evaluate(&robot_model::PhysicalParams::default(), q, qd, v, a)
        }
    };
    let vec = |x: &[f64]| PyArray1::from_slice(py, x).into_any();
    let d = PyDict::new(py);
    d.set_item("q", vec(m.q.as_slice()))?;
    d.set_item("qd", vec(m.qd.as_slice()))?;
    d.set_item("v", vec(m.v.as_slice()))?;
    d.set_item("a", vec(m.a.as_slice()))?;
    d.set_item("H", matrix(py, &m.h)?)?;
    d.set_item("C", matrix(py, &m.c)?)?;
    d.set_item("g", vec(m.g.as_slice()))?;
    d.set_item("D", matrix(py, &m.d)?)?;
    d.set_item("Hdot", matrix(py, &m.h_dot)?)?;
    d.set_item("J", matrix(py, &m.j)?)?;
    d.set_item("theta", vec(m.theta()))?;
    let n = m.n_theta;
    let y: Vec<f64> = (0..2)
        .flat_map(|i| (0..n).map(move |k| (i, k)))
        .map(|(i, k)| m.y(i, k))
        .collect();
    let y = Array2::from_shape_vec((2, n), y).map_err(|e| PyValueError::new_err(e.to_string()))?;
    d.set_item("Y", y.into_pyarray(py).into_any())?;
    d.set_item("Y_theta", vec(m.y_theta.as_slice()))?;
    Ok(d)
}

/// A TOML value of a sweep point as a Python object.
fn from_toml<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    use toml::Value;
    Ok(match v {
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(f) => f.into_pyobject(py)?.into_any(),
        Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| from_toml(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, from_toml(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// One typed `runs.csv` cell as a Python object: an empty number is NaN, empty text None.
fn from_cell<'py>(
    py: Python<'py>,
    cell: &study::runs_csv::Cell,
    kind: Option<study::runs_csv::Kind>,
) -> PyResult<Bound<'py, PyAny>> {
    use study::runs_csv::{Cell, Kind};
    Ok(match cell {
        Cell::Empty if kind == Some(Kind::Number) => f64::NAN.into_pyobject(py)?.into_any(),
        Cell::Empty => py.None().into_bound(py),
        Cell::Integer(i) => i.into_pyobject(py)?.into_any(),
        Cell::Number(x) => x.into_pyobject(py)?.into_any(),
        // As runs.csv writes it (one line).
        Cell::Text(_) => cell.to_csv().into_pyobject(py)?.into_any(),
        Cell::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Cell::Value(v) => from_toml(py, v)?,
    })
}

/// Runs a sweep file (GIL released); one dict per run, keyed as the `runs.csv` columns
/// (the cells of `Sweep::cells`, zipped with `Sweep::columns`).
#[pyfunction]
#[pyo3(signature = (path, jobs=None))]
fn sweep<'py>(
    py: Python<'py>,
    path: PathBuf,
    jobs: Option<usize>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let sw = study::sweep::Sweep::load(&path).map_err(|e| scenario_error(py, &e))?;
    let columns = sw.columns();
    let first_figure = columns.len() - study::runs_csv::FIGURES.len();
    let rows = py.detach(|| {
        let mut rows = Vec::new();
        study::sweep::run_sweep(&sw, jobs.unwrap_or(0), |r| {
            rows.push(sw.cells(r));
            Ok(())
        })
        .map(|()| rows)
    });
    let rows = rows.map_err(|e| PyOSError::new_err(format!("sweep: {e}")))?;
    let mut out = Vec::with_capacity(rows.len());
    for cells in rows {
        let d = PyDict::new(py);
        for (k, (name, cell)) in columns.iter().zip(&cells).enumerate() {
            let kind = k
                .checked_sub(first_figure)
                .map(|f| study::runs_csv::FIGURES[f].kind);
            d.set_item(name, from_cell(py, cell, kind)?)?;
        }
        out.push(d);
    }
    Ok(out)
}

/// The scenario resolved with every default filled in (as `amca check` prints it), as a
/// dict of the scenario file's layout; its margins as JSON, or why it has none.
#[pyfunction]
#[pyo3(signature = (scenario=None, overrides=None))]
fn check<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    overrides: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyAny>, Option<String>, Option<String>)> {
    let (file, sc) = load_scenario(py, scenario, overrides)?;
    let table = toml::Table::try_from(&file)
        .map_err(|e| PyValueError::new_err(format!("the resolved scenario: {e}")))?;
    // The margins `amca check` prints (as JSON, scenario::margins_json), or why none.
    let (margins, why) = match sc.margins() {
        Ok(m) => (Some(scenario::margins_json(&m).to_string()), None),
        Err(why) => (None, Some(why)),
    };
    Ok((from_toml(py, &toml::Value::Table(table))?, margins, why))
}

/// `amca tune`: the tuned scenario resolved (a dict of the file's layout) and the margins
/// before and after as JSON; a ScenarioError when no gains meet every safe margin (the
/// message names each unmet one), as the CLI.
#[pyfunction]
#[pyo3(signature = (scenario=None, overrides=None))]
fn tune<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    overrides: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyAny>, String, String)> {
    let (file, _) = load_scenario(py, scenario, overrides)?;
    let t = py
        .detach(|| scenario::tune(&file))
        .map_err(|e| ScenarioError::new_err(e.to_string()))?;
    let table = toml::Table::try_from(&t.file)
        .map_err(|e| PyValueError::new_err(format!("the tuned scenario: {e}")))?;
    Ok((
        from_toml(py, &toml::Value::Table(table))?,
        scenario::margins_json(&t.before).to_string(),
        scenario::margins_json(&t.after).to_string(),
    ))
}

/// `amca identify`: θ from logs, as the CLI's `--json` (`identify::to_json`), as JSON text.
#[pyfunction]
#[pyo3(signature = (logs, scenario=None, form="torque", cutoff=identify::DEFAULT_CUTOFF_HZ, columns=None, validate=None, refine="iv", horizon=identify::refine::DEFAULT_HORIZON_S, max_iterations=identify::refine::DEFAULT_MAX_ITERATIONS, friction="viscous"))]
#[allow(clippy::too_many_arguments)]
fn identify_logs<'py>(
    py: Python<'py>,
    logs: Vec<PathBuf>,
    scenario: Option<&Bound<'py, PyAny>>,
    form: &str,
    cutoff: f64,
    columns: Option<Vec<String>>,
    validate: Option<Vec<PathBuf>>,
    refine: &str,
    horizon: f64,
    max_iterations: usize,
    friction: &str,
) -> PyResult<String> {
    let refine = identify::Refinement::parse(refine).map_err(PyValueError::new_err)?;
    let friction = identify::Friction::parse(friction).map_err(PyValueError::new_err)?;
    let form = match form {
        "torque" => identify::Form::Torque,
        "voltage" => identify::Form::Voltage,
        other => {
            return Err(PyValueError::new_err(format!(
                "form: `{other}` is not torque or voltage"
            )));
        }
    };
    let k_a = load_scenario(py, scenario, None)?
        .1
        .controller_config()
        .k_a_hat;
    let columns = identify::Columns::with(&columns.unwrap_or_default())
        .map_err(|e| PyValueError::new_err(e.replace("--columns", "columns")))?;
    let opts = identify::Options {
        form,
        friction,
        cutoff_hz: cutoff,
        k_a,
        refine,
        horizon_s: horizon,
        max_iterations,
    };
    let validate = validate.unwrap_or_default();
    let json = py.detach(|| -> Result<String, String> {
        let read = |p: &PathBuf| identify::Log::read(p, &columns).map_err(|e| e.to_string());
        let logs = logs.iter().map(read).collect::<Result<Vec<_>, _>>()?;
        let got = identify::identify(&logs, &opts).map_err(|e| e.to_string())?;
        let checks = validate
            .iter()
            .map(|p| {
                let l = read(p)?;
                identify::validate(&l, &opts, &got.theta, got.rate_hz).map_err(|e| e.to_string())
            })
            .collect::<Result<Vec<_>, _>>()?;
        let end = logs.iter().rev().find_map(|l| l.theta_end.clone());
        Ok(identify::to_json(&got, &opts, &checks, end.as_deref()).to_string())
    });
    json.map_err(|e| {
        PyValueError::new_err(
            e.replace("--cutoff", "cutoff")
                .replace("--horizon", "horizon")
                .replace("--max-iterations", "max_iterations")
                .replace(
                    "--friction coulomb needs --form torque",
                    "friction=\"coulomb\" needs form=\"torque\"",
                )
                .replace(
                    "name them with --columns t=…,q1=…,q2=…,u1=…,u2=…",
                    "name them with columns={\"t\": …, \"q1\": …, \"q2\": …, \"u1\": …, \"u2\": …}",
                ),
        )
    })
}

/// `amca calibrate`: the camera from (q, y) at the frames of logs, with the scenario's
/// link lengths, principal point and latency, as the CLI's `--json`, as JSON text.
#[pyfunction]
#[pyo3(signature = (logs, scenario=None, free_l2=false, distortion=false))]
fn calibrate_logs<'py>(
    py: Python<'py>,
    logs: Vec<PathBuf>,
    scenario: Option<&Bound<'py, PyAny>>,
    free_l2: bool,
    distortion: bool,
) -> PyResult<String> {
    use identify::camera::{CameraOptions, calibrate, read_frame_pairs};
    let (file, sc) = load_scenario(py, scenario, None)?;
    let g = sc.geometry();
    let latency = sc.latency_frames();
    let opts = CameraOptions {
        lengths: [g.l1, g.l2],
        principal_point: file.camera.params.principal_point,
        free_l2,
        distortion,
    };
    py.detach(|| -> Result<String, String> {
        let pairs = logs
            .iter()
            .map(|p| read_frame_pairs(p, latency).map_err(|e| e.to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        let fit = calibrate(&pairs, &opts).map_err(|e| e.to_string())?;
        Ok(identify::camera::to_json(&fit).to_string())
    })
    .map_err(PyValueError::new_err)
}

/// `amca excite`: the Fourier path that conditions the identification regressor best
/// within the limits (`scenario::excite`); the CLI's `--json` and the scenario file's text
/// that follows it (written to `out` atomically when given).
#[pyfunction]
#[pyo3(signature = (scenario=None, duration=60.0, harmonics=5, period=None, candidates=64, seed=1, out=None, overrides=None))]
#[allow(clippy::too_many_arguments)]
fn excite<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    duration: f64,
    harmonics: usize,
    period: Option<f64>,
    candidates: usize,
    seed: u64,
    out: Option<PathBuf>,
    overrides: Option<&Bound<'py, PyAny>>,
) -> PyResult<(String, String)> {
    let (file, _) = load_scenario(py, scenario, overrides)?;
    let opts = scenario::excite::ExciteOptions {
        duration,
        harmonics,
        period,
        candidates,
        seed,
    };
    let e = py
        .detach(|| scenario::excite::excite(&file, &opts))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let text = e.scenario_text("Python amca.excite", duration);
    if let Some(path) = &out {
        records::write_atomic(path, text.as_bytes())
            .map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))?;
    }
    Ok((e.to_json(duration).to_string(), text))
}

/// `amca scenario --from-urdf` from Python: the scenario (TOML text) for the URDF's joints
/// J1, J2 and its `--json` (as a string).
#[pyfunction]
#[pyo3(signature = (urdf, joints, tip=None, lock=None, gravity=None, base=None, out=None))]
#[allow(clippy::too_many_arguments)]
fn from_urdf<'py>(
    py: Python<'py>,
    urdf: PathBuf,
    joints: (String, String),
    tip: Option<String>,
    lock: Option<Vec<(String, f64)>>,
    gravity: Option<[f64; 3]>,
    base: Option<&Bound<'py, PyAny>>,
    out: Option<PathBuf>,
) -> PyResult<(String, String)> {
    let text = urdf_arm::read(&urdf).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let base = match base.filter(|b| !b.is_none()) {
        Some(b) => load_scenario(py, Some(b), None)?.0,
        None => scenario::ScenarioFile::default(),
    };
    let opts = urdf_arm::Options {
        joints: [joints.0, joints.1],
        tip,
        locks: lock.unwrap_or_default(),
        gravity,
    };
    let imported = urdf_arm::import_scenario(&text, &opts, &base, "Python amca.from_urdf")
        .map_err(|e| PyValueError::new_err(format!("{}: {e}", urdf.display())))?;
    scenario::Scenario::from_toml(&imported.text)
        .map_err(|e| {
            PyValueError::new_err(format!(
                "{}: the imported arm makes no valid scenario: {e}",
                urdf.display()
            ))
        })?
        .dry_run()
        .map_err(|e| {
            PyValueError::new_err(format!(
                "{}: the imported scenario's first control step fails: {e}",
                urdf.display()
            ))
        })?;
    if let Some(path) = &out {
        records::write_atomic(path, imported.text.as_bytes())
            .map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))?;
    }
    Ok((imported.to_json().to_string(), imported.text))
}

/// For the performance comparison (docs/performance.md): the wall time, in seconds, of the
/// Rust in-memory run of a loaded scenario (`scenario::run` into `sim::Series`, every step
/// recorded, as the `sim` criterion bench), `repeats` times, GIL released.
#[pyfunction]
#[pyo3(signature = (scenario=None, overrides=None, repeats=1))]
fn _rust_run_seconds<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    overrides: Option<&Bound<'py, PyAny>>,
    repeats: usize,
) -> PyResult<Vec<f64>> {
    let sc = load_scenario(py, scenario, overrides)?.1;
    let capacity = usize::try_from(sc.steps()).unwrap_or(0);
    Ok(py.detach(|| {
        (0..repeats.min(10_000))
            .map(|_| {
                let start = std::time::Instant::now();
                let mut series = sim::Series::new(1, capacity);
                let out = scenario::run(&sc, &mut series);
                std::hint::black_box((series.rows.len(), out.summary.steps));
                start.elapsed().as_secs_f64()
            })
            .collect()
    }))
}

/// The native module `amca._amca`.
#[pymodule]
fn _amca(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("DEFAULT_SCENARIO_TOML", scenario::DEFAULT_SCENARIO_TOML)?;
    // The workspace's version (Cargo.toml), as the wheel's metadata has it.
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<servo::Controller>()?;
    m.add_class::<servo::Step>()?;
    m.add_class::<servo::Plant>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(write_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(model, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(tune, m)?)?;
    m.add_function(wrap_pyfunction!(identify_logs, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate_logs, m)?)?;
    m.add_function(wrap_pyfunction!(excite, m)?)?;
    m.add_function(wrap_pyfunction!(from_urdf, m)?)?;
    m.add_function(wrap_pyfunction!(_rust_run_seconds, m)?)?;
    Ok(())
}
