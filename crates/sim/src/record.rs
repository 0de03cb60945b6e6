//! What the loop records: one [`StepRecord`] per control step (θ̂ of any length,
//! [`ThetaHat`]), run.csv's columns ([`RUN_COLUMNS`], the one schema), and the recorders
//! that keep or write the records ([`Series`], [`CsvRecorder`]).

use std::io::{self, Write};

/// Parameters a [`ThetaHat`] holds without allocating (the arm models here have 8 to 11).
pub const INLINE_THETA: usize = 12;

/// θ̂ of one step, of any length: inline up to [`INLINE_THETA`] values (no allocation),
/// on the heap beyond.
#[derive(Clone)]
pub struct ThetaHat(ThetaRepr);

/// Equal when the values are (whatever a shorter [`ThetaHat::set`] left in the inline
/// buffer beyond them).
impl PartialEq for ThetaHat {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

#[derive(Clone)]
enum ThetaRepr {
    Inline([f64; INLINE_THETA], usize),
    Heap(Vec<f64>),
}

impl ThetaHat {
    /// A copy of `values`.
    #[inline]
    pub fn from_slice(values: &[f64]) -> Self {
        if values.len() <= INLINE_THETA {
            let mut a = [0.0; INLINE_THETA];
            a[..values.len()].copy_from_slice(values);
            ThetaHat(ThetaRepr::Inline(a, values.len()))
        } else {
            ThetaHat(ThetaRepr::Heap(values.to_vec()))
        }
    }

    /// Sets the values to `values` (in place when they fit inline: no allocation).
    #[inline]
    pub fn set(&mut self, values: &[f64]) {
        match &mut self.0 {
            ThetaRepr::Inline(a, n) if values.len() <= INLINE_THETA => {
                a[..values.len()].copy_from_slice(values);
                *n = values.len();
            }
            ThetaRepr::Heap(v) => {
                v.clear();
                v.extend_from_slice(values);
            }
            _ => *self = Self::from_slice(values),
        }
    }

    /// The values.
    #[inline]
    pub fn as_slice(&self) -> &[f64] {
        match &self.0 {
            ThetaRepr::Inline(a, n) => &a[..*n],
            ThetaRepr::Heap(v) => v,
        }
    }
}

impl Default for ThetaHat {
    fn default() -> Self {
        ThetaHat(ThetaRepr::Inline([0.0; INLINE_THETA], 0))
    }
}

impl std::fmt::Debug for ThetaHat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.as_slice().fmt(f)
    }
}

impl std::ops::Deref for ThetaHat {
    type Target = [f64];
    #[inline]
    fn deref(&self) -> &[f64] {
        self.as_slice()
    }
}

/// Everything recorded at one control instant t_k (before the plant moves on).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepRecord {
    /// t_k, s.
    pub t: f64,
    /// True joint positions, rad.
    pub q: [f64; 2],
    /// True joint velocities, rad/s.
    pub qd: [f64; 2],
    /// The image feature the controller received (held frame), px.
    pub y: [f64; 2],
    /// The true projection of f_R(q(t_k)), px.
    pub y_true: [f64; 2],
    /// y_d(t_k), px.
    pub y_d: [f64; 2],
    /// e = y − y_d of the received frame, px.
    pub e: [f64; 2],
    /// Commanded volts after saturation, V.
    pub u: [f64; 2],
    /// Whether each axis saturated.
    pub saturated: [bool; 2],
    /// The torque applied to the plant at t_k (amplifier plus disturbances), N·m.
    pub tau: [f64; 2],
    /// θ̂ used by this step's command (every parameter of the law).
    pub theta_hat: ThetaHat,
    /// Whether a new frame arrived at this instant.
    pub new_frame: bool,
    /// The Lyapunov function V = ½ s_rᵀ H s_r + ½ θ̃ᵀ Γ⁻¹ θ̃ of spec (44) with the true H
    /// and θ, J (None where the law has none: the baselines, voltage mode, no adaptation).
    pub lyapunov: Option<f64>,
}

impl StepRecord {
    /// A record whose truth columns (y_true, τ) are NaN and the rest zero or empty: the
    /// base of a robot's records (`amca drive`), where the truth is not seen.
    pub fn without_truth() -> Self {
        Self {
            y_true: [f64::NAN; 2],
            tau: [f64::NAN; 2],
            ..Self::default()
        }
    }

    /// θ̂ as a slice.
    #[inline]
    pub fn theta(&self) -> &[f64] {
        self.theta_hat.as_slice()
    }
}

/// Receives every step of a run.
pub trait Recorder {
    /// Called once per control step, in order.
    fn record(&mut self, step: &StepRecord) -> io::Result<()>;
}

/// Records nothing.
impl Recorder for () {
    #[inline]
    fn record(&mut self, _: &StepRecord) -> io::Result<()> {
        Ok(())
    }
}

/// Keeps every `decimation`-th step in memory.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// The kept steps.
    pub rows: Vec<StepRecord>,
    decimation: u64,
    seen: u64,
}

impl Series {
    /// Keeps every `decimation`-th step (1 = all); reserves room for `capacity` rows.
    pub fn new(decimation: u32, capacity: usize) -> Self {
        Self {
            rows: Vec::with_capacity(capacity),
            decimation: u64::from(decimation.max(1)),
            seen: 0,
        }
    }
}

impl Recorder for Series {
    #[inline]
    fn record(&mut self, step: &StepRecord) -> io::Result<()> {
        if self.seen.is_multiple_of(self.decimation) {
            self.rows.push(step.clone());
        }
        self.seen += 1;
        Ok(())
    }
}

/// A recorder lent out (to record into a caller's recorder beside one's own).
impl<R: Recorder + ?Sized> Recorder for &mut R {
    #[inline]
    fn record(&mut self, step: &StepRecord) -> io::Result<()> {
        (**self).record(step)
    }
}

/// Both recorders at once.
impl<A: Recorder, B: Recorder> Recorder for (A, B) {
    fn record(&mut self, step: &StepRecord) -> io::Result<()> {
        self.0.record(step)?;
        self.1.record(step)
    }
}

/// How many columns one field of `run.csv` spans.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Span {
    /// One column, named as the field.
    One,
    /// One per axis: `name1`, `name2`.
    Axes,
    /// One per estimated parameter: `name1` … `nameN`, N = the law's parameter count.
    Theta,
}

/// One field of `run.csv`: its name, span, unit, meaning and value.
pub struct RunColumn {
    /// The column name, or the stem of numbered columns (`q` → `q1`, `q2`).
    pub name: &'static str,
    /// How many columns it spans.
    pub span: Span,
    /// The unit, as the README's table writes it.
    pub unit: &'static str,
    /// What it is.
    pub what: &'static str,
    /// Element `i` of a step (flags are 0.0 or 1.0); None: empty in this run.
    pub value: fn(&StepRecord, usize) -> Option<f64>,
    /// Written as `0`/`1`.
    pub flag: bool,
}

impl std::fmt::Debug for RunColumn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunColumn")
            .field("name", &self.name)
            .finish()
    }
}

const fn col(
    name: &'static str,
    span: Span,
    unit: &'static str,
    what: &'static str,
    value: fn(&StepRecord, usize) -> Option<f64>,
) -> RunColumn {
    RunColumn {
        name,
        span,
        unit,
        what,
        value,
        flag: false,
    }
}

const fn flag(
    name: &'static str,
    span: Span,
    what: &'static str,
    value: fn(&StepRecord, usize) -> Option<f64>,
) -> RunColumn {
    RunColumn {
        name,
        span,
        unit: "0/1",
        what,
        value,
        flag: true,
    }
}

fn bit(b: bool) -> Option<f64> {
    Some(if b { 1.0 } else { 0.0 })
}

/// The schema of `run.csv`, defined once: the header ([`csv_header`]), the writer
/// ([`CsvRecorder`], checked against it by a test), Python's `Run` columns, the README's
/// table and `amca run --help` ([`run_columns_help`]) all come from it. New fields are
/// only appended, so that readers by position keep working.
pub const RUN_COLUMNS: &[RunColumn] = &[
    col(
        "t",
        Span::One,
        "s",
        "time t_k of the control step",
        |s, _| Some(s.t),
    ),
    col("q", Span::Axes, "rad", "true joint positions", |s, i| {
        Some(s.q[i])
    }),
    col(
        "qd",
        Span::Axes,
        "rad/s",
        "true joint velocities",
        |s, i| Some(s.qd[i]),
    ),
    col(
        "y",
        Span::Axes,
        "px",
        "image feature of the received (held) frame, noise and latency included",
        |s, i| Some(s.y[i]),
    ),
    col(
        "yd",
        Span::Axes,
        "px",
        "desired feature y_d(t_k) (quintic from the first frame to y_f)",
        |s, i| Some(s.y_d[i]),
    ),
    col("e", Span::Axes, "px", "e = y − y_d", |s, i| Some(s.e[i])),
    col(
        "u",
        Span::Axes,
        "V",
        "commanded voltage after saturation",
        |s, i| Some(s.u[i]),
    ),
    col(
        "tau",
        Span::Axes,
        "N·m",
        "torque applied to the plant: K_a sat(u) plus disturbances",
        |s, i| Some(s.tau[i]),
    ),
    col(
        "theta",
        Span::Theta,
        "(per parameter)",
        "θ̂ used by this step's command; N = the arm model's parameter count (8; 11 in voltage mode or for two-link-general, 10 for two-link-coulomb); `amca check` names each with its unit",
        |s, i| s.theta().get(i).copied(),
    ),
    col(
        "yt",
        Span::Axes,
        "px",
        "true projection of the end effector at t_k (no noise, no latency)",
        |s, i| Some(s.y_true[i]),
    ),
    flag(
        "sat",
        Span::Axes,
        "whether axis i saturated at this step",
        |s, i| bit(s.saturated[i]),
    ),
    flag(
        "frame",
        Span::One,
        "whether a new camera frame arrived at this step",
        |s, _| bit(s.new_frame),
    ),
    col(
        "lyapunov",
        Span::One,
        "J",
        "V = ½ s_rᵀ H s_r + ½ θ̃ᵀ Γ⁻¹ θ̃ of spec (44), true H and θ; empty where the law has none (baselines, voltage mode, adaptation off)",
        |s, _| s.lyapunov,
    ),
];

/// The columns of `run.csv` for `n_theta` parameters, in file order: (name, field, element).
pub fn run_columns(n_theta: usize) -> Vec<(String, &'static RunColumn, usize)> {
    let mut out = Vec::new();
    for c in RUN_COLUMNS {
        match c.span {
            Span::One => out.push((c.name.to_string(), c, 0)),
            Span::Axes => out.extend((0..2).map(|i| (format!("{}{}", c.name, i + 1), c, i))),
            Span::Theta => out.extend((0..n_theta).map(|i| (format!("{}{}", c.name, i + 1), c, i))),
        }
    }
    out
}

/// The CSV header for `n_theta` parameters: the names of [`RUN_COLUMNS`] in order (`t,q1,
/// q2,…,theta1,…,thetaN,…`). Units: README, section "run.csv", or `amca run --help`.
pub fn csv_header(n_theta: usize) -> String {
    let names: Vec<String> = run_columns(n_theta).into_iter().map(|c| c.0).collect();
    names.join(",")
}

/// A column's names as the README and `--help` write them: `t`, `q1`, `q2`, `theta1` … `thetaN`.
fn display_names(c: &RunColumn) -> String {
    match c.span {
        Span::One => format!("`{}`", c.name),
        Span::Axes => format!("`{0}1`, `{0}2`", c.name),
        Span::Theta => format!("`{0}1` … `{0}N`", c.name),
    }
}

/// The README's table of the `run.csv` columns (checked by a test).
pub fn run_columns_markdown() -> String {
    let mut t = String::from("| column | unit | what |\n|---|---|---|\n");
    for c in RUN_COLUMNS {
        t += &format!("| {} | {} | {} |\n", display_names(c), c.unit, c.what);
    }
    t
}

/// The columns for `amca run --help`: one line per field.
pub fn run_columns_help() -> String {
    let mut t = String::from(
        "run.csv: one row per recorded control step (every record.decimation-th), columns:\n",
    );
    for c in RUN_COLUMNS {
        let names = display_names(c).replace("`, `", " ").replace('`', "");
        t += &format!("  {names:<20} {}, {}\n", c.what, c.unit);
    }
    t += "Numbers are in shortest round-trip form (parse back to the same f64).\n";
    t += "Files are committed together with complete.json written last; readers check it.";
    t
}

/// One row formatted from [`RUN_COLUMNS`] (the reference the fast writer is tested
/// against; without the newline).
pub fn csv_row_from_schema(s: &StepRecord) -> String {
    let mut row = Vec::new();
    for (_, c, i) in run_columns(s.theta().len()) {
        match (c.value)(s, i) {
            Some(x) if c.flag => row.push(if x != 0.0 { b'1' } else { b'0' }),
            Some(x) => crate::shortest::push(&mut row, x),
            None => {}
        }
        row.push(b',');
    }
    row.pop();
    String::from_utf8(row).unwrap_or_default()
}

/// Streams every `decimation`-th step as a CSV row: floats in shortest round-trip form,
/// byte-identical to `{}` ([`crate::shortest`]), flags as `0`/`1`; each row is built in
/// one reused buffer and written with one `write_all` (no allocation per step).
pub struct CsvRecorder<W: Write> {
    out: W,
    decimation: u64,
    seen: u64,
    header_written: bool,
    n_theta: usize,
    row: Vec<u8>,
}

impl<W: Write> CsvRecorder<W> {
    /// A recorder writing to `out`.
    pub fn new(out: W, n_theta: usize, decimation: u32) -> Self {
        Self {
            out,
            decimation: u64::from(decimation.max(1)),
            seen: 0,
            header_written: false,
            n_theta,
            row: Vec::with_capacity(1024),
        }
    }

    fn write_header(&mut self) -> io::Result<()> {
        self.header_written = true;
        writeln!(self.out, "{}", csv_header(self.n_theta))
    }

    /// Writes the header if no row came, flushes and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        if !self.header_written {
            self.write_header()?;
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Appends `x` and a comma.
#[inline]
fn field(row: &mut Vec<u8>, x: f64) {
    crate::shortest::push(row, x);
    row.push(b',');
}

impl<W: Write> Recorder for CsvRecorder<W> {
    fn record(&mut self, s: &StepRecord) -> io::Result<()> {
        if !self.header_written {
            self.write_header()?;
        }
        if self.seen.is_multiple_of(self.decimation) {
            let row = &mut self.row;
            row.clear();
            field(row, s.t);
            for pair in [s.q, s.qd, s.y, s.y_d, s.e, s.u, s.tau] {
                field(row, pair[0]);
                field(row, pair[1]);
            }
            for th in s.theta() {
                field(row, *th);
            }
            field(row, s.y_true[0]);
            field(row, s.y_true[1]);
            let flag = |b: bool| if b { b'1' } else { b'0' };
            row.extend_from_slice(&[
                flag(s.saturated[0]),
                b',',
                flag(s.saturated[1]),
                b',',
                flag(s.new_frame),
                b',',
            ]);
            if let Some(v) = s.lyapunov {
                crate::shortest::push(row, v);
            }
            row.push(b'\n');
            self.out.write_all(row)?;
        }
        self.seen += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(theta: &[f64]) -> StepRecord {
        StepRecord {
            t: 0.5,
            q: [0.1, 0.2],
            qd: [0.3, 0.4],
            y: [1.0, 2.0],
            y_true: [1.5, 2.5],
            y_d: [3.0, 4.0],
            e: [-2.0, -2.0],
            u: [0.25, -0.125],
            saturated: [true, false],
            tau: [5.0, 6.0],
            theta_hat: ThetaHat::from_slice(theta),
            new_frame: true,
            lyapunov: Some(0.75),
        }
    }

    #[test]
    fn a_record_holds_any_number_of_parameters_and_writes_them_all() {
        for n in [0, 8, 11, INLINE_THETA, INLINE_THETA + 1, 40] {
            let theta: Vec<f64> = (0..n).map(|i| i as f64 * 0.5 + 0.25).collect();
            let s = step(&theta);
            assert_eq!(s.theta(), &theta[..]);
            let mut rec = CsvRecorder::new(Vec::new(), n, 1);
            rec.record(&s).unwrap();
            let text = String::from_utf8(rec.finish().unwrap()).unwrap();
            let mut lines = text.lines();
            let header = lines.next().unwrap();
            let row = lines.next().unwrap();
            assert_eq!(header, csv_header(n));
            assert_eq!(header.split(',').count(), 21 + n, "{header}");
            assert_eq!(row.split(',').count(), 21 + n, "{row}");
            assert_eq!(row, csv_row_from_schema(&s));
            if n > 0 {
                assert!(header.contains(&format!(",theta{n},yt1")));
            }
        }
    }

    #[test]
    fn the_readme_table_is_the_schema() {
        let readme = include_str!("../../../README.md");
        assert!(
            readme.contains(&run_columns_markdown()),
            "README.md's run.csv table differs from RUN_COLUMNS (crates/sim/src/record.rs); it should read:\n{}",
            run_columns_markdown()
        );
    }
}
