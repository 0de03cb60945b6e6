//! A log as identification reads it: time, the two joint angles and the two commands, from
//! a CSV with a header — `run.csv` as `amca run` and `amca drive` write it, or any CSV
//! whose columns are named with [`Columns`]. Nothing else of this project is needed (no
//! scenario beside it). θ̂ columns (`theta1` …), when present, give the adaptive estimate
//! at the end of the run.

use std::fmt;

/// Most rows of one log (10⁷: 2.8 h at 1 kHz); counted before anything is kept of a row
/// beyond it.
pub const MAX_ROWS: usize = 10_000_000;
/// Largest log file [`Log::read`] reads, bytes (2 GiB).
pub const MAX_LOG_BYTES: u64 = 2 << 30;
/// Fewest rows a log needs (the filter's edges are dropped from the regression).
pub const MIN_ROWS: usize = 200;

/// Which CSV column holds each signal (by header name).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Columns {
    /// Time, s.
    pub t: String,
    /// Joint angles q1, q2, rad.
    pub q: [String; 2],
    /// Commands u1, u2: volts applied (after saturation) from this row's t to the next's.
    pub u: [String; 2],
}

impl Default for Columns {
    /// run.csv's names: `t`, `q1`, `q2`, `u1`, `u2`.
    fn default() -> Self {
        Self {
            t: "t".into(),
            q: ["q1".into(), "q2".into()],
            u: ["u1".into(), "u2".into()],
        }
    }
}

impl Columns {
    /// run.csv's names with `name=column` replacements (`--columns t=time,q1=pos_1`).
    pub fn with(specs: &[String]) -> Result<Self, String> {
        let mut c = Self::default();
        for spec in specs.iter().flat_map(|s| s.split(',')) {
            let spec = spec.trim();
            if spec.is_empty() {
                continue;
            }
            let (name, column) = spec
                .split_once('=')
                .ok_or_else(|| format!("--columns `{spec}`: expected NAME=COLUMN"))?;
            let slot = match name.trim() {
                "t" => &mut c.t,
                "q1" => &mut c.q[0],
                "q2" => &mut c.q[1],
                "u1" => &mut c.u[0],
                "u2" => &mut c.u[1],
                other => {
                    return Err(format!(
                        "--columns `{spec}`: `{other}` is not one of t, q1, q2, u1, u2"
                    ));
                }
            };
            *slot = column.trim().to_string();
        }
        Ok(c)
    }

    fn all(&self) -> [&str; 5] {
        [&self.t, &self.q[0], &self.q[1], &self.u[0], &self.u[1]]
    }
}

/// A log, checked: at least [`MIN_ROWS`] rows, t strictly increasing at one step (no
/// gaps), every value finite.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// Its name in messages (the file's path).
    pub name: String,
    /// t, s.
    pub t: Vec<f64>,
    /// q1, q2, rad.
    pub q: [Vec<f64>; 2],
    /// u1, u2, V.
    pub u: [Vec<f64>; 2],
    /// The sample step, s (the median of the differences of t).
    pub step: f64,
    /// θ̂ at the last row (`theta1` … as run.csv has them), if the log has those columns.
    pub theta_end: Option<Vec<f64>>,
}

/// A log that cannot be used: the file, and the row (1-based line of the file) or column
/// at fault.
#[derive(Debug, Clone, PartialEq)]
pub struct LogError {
    /// The log's name.
    pub file: String,
    /// The line of the file, 1-based (the header is line 1).
    pub row: Option<u64>,
    /// The column, by header name.
    pub column: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(r) = self.row {
            write!(f, ", row {r}")?;
        }
        if let Some(c) = &self.column {
            write!(f, ", column `{c}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for LogError {}

impl Log {
    /// Reads the CSV log at `path` (at most [`MAX_LOG_BYTES`], checked before it is held);
    /// a directory is named as one (with the run.csv inside, when there is one).
    pub fn read(path: &std::path::Path, columns: &Columns) -> Result<Self, LogError> {
        let bytes = read_bounded(path)?;
        Self::from_csv(&path.display().to_string(), &bytes, columns)
    }

    /// Reads a CSV log from `bytes`; `name` names it in messages.
    pub fn from_csv(name: &str, bytes: &[u8], columns: &Columns) -> Result<Self, LogError> {
        let names = columns.all();
        let (cols, theta_end, lines) = read_columns(
            name,
            bytes,
            &names,
            "name them with --columns t=…,q1=…,q2=…,u1=…,u2=…",
        )?;
        let [t, q1, q2, u1, u2]: [Vec<f64>; 5] = cols.try_into().map_err(|_| LogError {
            file: name.to_string(),
            row: None,
            column: None,
            message: "internal: column count".into(),
        })?;
        let step = check_time(name, &t, &lines, &columns.t)?;
        Ok(Self {
            name: name.to_string(),
            t,
            q: [q1, q2],
            u: [u1, u2],
            step,
            theta_end,
        })
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the log has no rows (never, once checked).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// The bytes of the log file at `path`, at most [`MAX_LOG_BYTES`] (checked before they are
/// held); a directory is named as one (with the run.csv inside, when there is one). The one
/// reader of log files (`amca identify`, `amca calibrate`, Python).
pub fn read_bounded(path: &std::path::Path) -> Result<Vec<u8>, LogError> {
    use std::io::Read;
    let err = |message: String| LogError {
        file: path.display().to_string(),
        row: None,
        column: None,
        message,
    };
    if path.is_dir() {
        let inside = path.join("run.csv");
        return Err(err(if inside.is_file() {
            format!("is a directory: its log is {}", inside.display())
        } else {
            "is a directory, not a log (CSV)".to_string()
        }));
    }
    let file = std::fs::File::open(path).map_err(|e| err(format!("cannot read it: {e}")))?;
    let mut bytes = Vec::new();
    file.take(MAX_LOG_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| err(format!("cannot read it: {e}")))?;
    if bytes.len() as u64 > MAX_LOG_BYTES {
        return Err(err(format!(
            "more than {MAX_LOG_BYTES} bytes (2 GiB): split the log"
        )));
    }
    Ok(bytes)
}

/// The columns read (in the order asked), θ̂ at the last row (if the log has it) and each
/// row's line in the file (a quoted field may span lines; blank lines are skipped).
pub type ReadColumns = (Vec<Vec<f64>>, Option<Vec<f64>>, Vec<u64>);

/// The columns `names` of a CSV (by header name; every value finite) and θ̂ at the last
/// row (`theta1` …, if the header has them); at most [`MAX_ROWS`] rows. `hint` ends the
/// message of a missing column (how to name it).
pub fn read_columns(
    name: &str,
    bytes: &[u8],
    names: &[&str],
    hint: &str,
) -> Result<ReadColumns, LogError> {
    let err = |row: Option<u64>, column: Option<&str>, message: String| LogError {
        file: name.to_string(),
        row,
        column: column.map(str::to_string),
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .from_reader(bytes);
    let header = reader
        .headers()
        .map_err(|e| err(Some(1), None, format!("cannot read the header: {e}")))?
        .clone();
    let index_of = |c: &str| header.iter().position(|h| h.trim() == c);
    let missing: Vec<&str> = names
        .iter()
        .copied()
        .filter(|c| index_of(c).is_none())
        .collect();
    if !missing.is_empty() {
        let have: Vec<&str> = header.iter().take(40).collect();
        return Err(err(
            Some(1),
            None,
            format!(
                "no column {} (the header has {}{}); {hint}",
                missing
                    .iter()
                    .map(|m| format!("`{m}`"))
                    .collect::<Vec<_>>()
                    .join(", "),
                have.join(", "),
                if header.len() > 40 { ", …" } else { "" }
            ),
        ));
    }
    let idx: Vec<usize> = names.iter().filter_map(|c| index_of(c)).collect();
    let theta_idx: Vec<usize> = (1..)
        .map_while(|k| index_of(&format!("theta{k}")))
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut lines: Vec<u64> = Vec::new();
    let mut theta_end = None;
    let mut record = csv::StringRecord::new();
    loop {
        match reader.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let row = e.position().map(|p| p.line());
                return Err(err(row, None, format!("not CSV: {e}")));
            }
        }
        let line = record.position().map_or(0, |p| p.line());
        lines.push(line);
        if cols[0].len() == MAX_ROWS {
            return Err(err(
                Some(line),
                None,
                format!("more than {MAX_ROWS} rows: split the log"),
            ));
        }
        for (k, &i) in idx.iter().enumerate() {
            let field = record.get(i).unwrap_or("").trim();
            let v: f64 = field.parse().map_err(|_| {
                err(
                    Some(line),
                    Some(names[k]),
                    format!(
                        "`{}` is not a number",
                        field.chars().take(40).collect::<String>()
                    ),
                )
            })?;
            if !v.is_finite() {
                return Err(err(
                    Some(line),
                    Some(names[k]),
                    format!("{v} is not a finite number"),
                ));
            }
            cols[k].push(v);
        }
        if !theta_idx.is_empty() {
            theta_end = theta_idx
                .iter()
                .map(|&i| record.get(i).and_then(|f| f.trim().parse::<f64>().ok()))
                .collect::<Option<Vec<f64>>>();
        }
    }
    let n = cols[0].len();
    if n < MIN_ROWS {
        return Err(err(
            None,
            None,
            format!("{n} rows: a log needs at least {MIN_ROWS} (the filter's edges are dropped)"),
        ));
    }
    Ok((cols, theta_end, lines))
}

/// Checks that `t` is strictly increasing at one step (no gaps); returns the step (the
/// median difference), s. `lines` are the rows' lines in the file, for messages.
pub fn check_time(name: &str, t: &[f64], lines: &[u64], column: &str) -> Result<f64, LogError> {
    let line = |k: usize| lines.get(k).copied().unwrap_or(k as u64 + 2);
    let err = |row: u64, message: String| LogError {
        file: name.to_string(),
        row: Some(row),
        column: Some(column.to_string()),
        message,
    };
    let n = t.len();
    for k in 1..n {
        if t[k] <= t[k - 1] {
            let what = if t[k] == t[k - 1] {
                "repeats"
            } else {
                "goes back from"
            };
            return Err(err(
                line(k),
                format!(
                    "t = {} {what} the previous row's t = {}: the log must be sorted by time, one row per sample",
                    t[k],
                    t[k - 1]
                ),
            ));
        }
    }
    if n < 2 {
        return Ok(f64::NAN);
    }
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let step = steps[steps.len() / 2];
    for k in 1..n {
        let d = t[k] - t[k - 1];
        if d > 1.5 * step || d < 0.5 * step {
            return Err(err(
                line(k),
                format!(
                    "a gap: t steps by {d} s here, the log by {step} s; identification needs every sample (run.csv with record.decimation = 1)"
                ),
            ));
        }
    }
    Ok(step)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log_text(rows: usize, f: impl Fn(usize) -> String) -> String {
        let mut s = String::from("t,q1,q2,u1,u2\n");
        for k in 0..rows {
            s += &f(k);
            s.push('\n');
        }
        s
    }

    fn read(text: &str) -> Result<Log, LogError> {
        Log::from_csv("log.csv", text.as_bytes(), &Columns::default())
    }

    #[test]
    fn a_good_log_reads_with_its_step() {
        let l = read(&log_text(300, |k| {
            format!("{},0.1,0.2,1,2", k as f64 * 1e-3)
        }))
        .unwrap();
        assert_eq!(l.len(), 300);
        assert!((l.step - 1e-3).abs() < 1e-15);
        assert_eq!(l.theta_end, None);
    }

    #[test]
    fn bad_logs_name_the_file_row_and_column() {
        let e = read("time,q1\n0,1\n").unwrap_err().to_string();
        assert!(
            e.starts_with("log.csv, row 1: no column `t`, `q2`, `u1`, `u2`"),
            "{e}"
        );
        assert!(e.contains("--columns"), "{e}");
        let e = read(&log_text(300, |k| {
            if k == 7 {
                "0.007,x,0,0,0".into()
            } else {
                format!("{},0,0,0,0", k as f64 * 1e-3)
            }
        }))
        .unwrap_err()
        .to_string();
        assert_eq!(e, "log.csv, row 9, column `q1`: `x` is not a number");
        let e = read(&log_text(300, |k| format!("{},NaN,0,0,0", k as f64 * 1e-3)))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("row 2, column `q1`: NaN is not a finite number"),
            "{e}"
        );
        let e = read(&log_text(300, |k| {
            let t = if k == 50 { 0.049 } else { k as f64 * 1e-3 };
            format!("{t},0,0,0,0")
        }))
        .unwrap_err()
        .to_string();
        assert!(e.contains("row 52, column `t`: t = 0.049 repeats"), "{e}");
        let e = read(&log_text(300, |k| {
            let t = if k >= 100 {
                k as f64 * 1e-3 + 0.01
            } else {
                k as f64 * 1e-3
            };
            format!("{t},0,0,0,0")
        }))
        .unwrap_err()
        .to_string();
        assert!(e.contains("row 102, column `t`: a gap"), "{e}");
        let e = read(&log_text(10, |k| format!("{k},0,0,0,0")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("10 rows: a log needs at least 200"), "{e}");
    }

    #[test]
    fn other_column_names_are_mapped() {
        let c = Columns::with(&["t=time, q1=a".into(), "q2=b,u1=c,u2=d".into()]).unwrap();
        let mut text = String::from("time,a,b,c,d\n");
        for k in 0..300 {
            text += &format!("{},0,0,0,0\n", k as f64 * 0.002);
        }
        let l = Log::from_csv("x", text.as_bytes(), &c).unwrap();
        assert!((l.step - 0.002).abs() < 1e-15);
        assert!(
            Columns::with(&["q3=a".into()])
                .unwrap_err()
                .contains("not one of")
        );
    }
}
