//! `[task] path`: which desired path the task follows, its fields validated under their
//! TOML paths, the CSV of `path = "file"`, and the check of any path against the sensor,
//! the arm's reach, the joint-speed limit and V_max before the run.

use crate::report::Report;
use camera_model::Camera;
use nalgebra::Vector2;
use robot_model::{Geometry, ThetaGeneral};
use serde::{Deserialize, Serialize};
use std::path::Path as FsPath;
use trajectory::{
    Fourier, MAX_HARMONICS, MAX_WAYPOINTS, Path, PathSpec, Spline, TaskPath, Waypoints,
};

/// Margin on |sin q2| under which q(0), the target or a point of the path counts as
/// near-singular (≈ 2.9°).
pub const NEAR_SINGULAR_SIN_Q2: f64 = 0.05;

/// Whether a pixel is on the sensor.
pub(crate) type OnSensor<'a> = &'a dyn Fn(&Vector2<f64>) -> bool;

/// (q, q̇, q̈) of the arm at one sample of a path.
pub(crate) type JointMotion = (Vector2<f64>, Vector2<f64>, Vector2<f64>);

/// Which desired path `[task]` follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PathKind {
    /// The paper's quintic from y(0) to the target over `t_f` (spec 1.3).
    #[default]
    Quintic,
    /// `waypoints = [[t, u, v], …]`: quintic segments from y(0) stopping at each point.
    Waypoints,
    /// `[task.fourier]`: y_c + Σ a_k sin kωt + b_k cos kωt.
    Fourier,
    /// `file = "path.csv"`: a CSV `t,y1,y2` through which a C² spline passes.
    File,
}

impl PathKind {
    /// The name a scenario writes.
    pub fn as_str(self) -> &'static str {
        match self {
            PathKind::Quintic => "quintic",
            PathKind::Waypoints => "waypoints",
            PathKind::Fourier => "fourier",
            PathKind::File => "file",
        }
    }
}

/// `[task.fourier]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct FourierSection {
    /// The fundamental ω, rad/s.
    pub omega: f64,
    /// a_k (px) of sin kωt, k = 1, 2, …: one [u, v] per harmonic.
    pub sin: Vec<[f64; 2]>,
    /// b_k (px) of cos kωt: as many as `sin`.
    pub cos: Vec<[f64; 2]>,
    /// y_c, px. Without it the path passes y(0) at t = 0 (y_c = y(0) − Σ b_k).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub centre: Option<[f64; 2]>,
}

/// Most bytes of a path file (checked before it is read).
pub const MAX_PATH_FILE_BYTES: u64 = 64 << 20;
/// A step between rows longer than this many times the median step is a gap.
pub const GAP_FACTOR: f64 = 10.0;
/// Most problems of a path file listed (the count of the rest is given).
pub const MAX_LISTED: usize = 10;

/// The rows (t, y) of a path CSV with header `t,y1,y2`, or every problem found (each with
/// its row and line), at most [`MAX_LISTED`] listed. `inside` says whether a point is on the
/// sensor.
pub fn read_path_file(
    path: &FsPath,
    inside: &dyn Fn(&Vector2<f64>) -> bool,
) -> Result<Vec<(f64, Vector2<f64>)>, Vec<String>> {
    let shown = path.display();
    let meta = std::fs::metadata(path).map_err(|e| vec![format!("{shown}: {e}")])?;
    if meta.is_dir() {
        return Err(vec![format!("{shown} is a directory, not a CSV file")]);
    }
    if meta.len() > MAX_PATH_FILE_BYTES {
        return Err(vec![format!(
            "{shown}: {} bytes is more than the {MAX_PATH_FILE_BYTES} bytes (64 MiB) a path file may have",
            meta.len()
        )]);
    }
    let text = std::fs::read_to_string(path).map_err(|e| vec![format!("{shown}: {e}")])?;
    parse_path_csv(&text, inside)
        .map_err(|p| p.into_iter().map(|m| format!("{shown}: {m}")).collect())
}

/// [`read_path_file`] of text already read.
pub fn parse_path_csv(
    text: &str,
    inside: &dyn Fn(&Vector2<f64>) -> bool,
) -> Result<Vec<(f64, Vector2<f64>)>, Vec<String>> {
    let mut problems: Vec<String> = Vec::new();
    let mut more = 0usize;
    let mut problem = |problems: &mut Vec<String>, m: String| {
        if problems.len() < MAX_LISTED {
            problems.push(m);
        } else {
            more += 1;
        }
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    match lines.next() {
        Some((_, h)) if h.split(',').map(str::trim).eq(["t", "y1", "y2"]) => {}
        Some((n, h)) => {
            return Err(vec![format!(
                "line {n}: the header is `{h}`; a path file starts with `t,y1,y2` (s, px, px)"
            )]);
        }
        None => {
            return Err(vec![
                "is empty: a path file is `t,y1,y2` and at least two rows".into(),
            ]);
        }
    }
    let mut rows: Vec<(usize, usize, f64, Vector2<f64>)> = Vec::new();
    for (row, (line, l)) in lines.enumerate() {
        let row = row + 1;
        if rows.len() >= trajectory::MAX_SPLINE_POINTS {
            return Err(vec![format!(
                "more than {} rows: a path file holds at most that many",
                trajectory::MAX_SPLINE_POINTS
            )]);
        }
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        if cells.len() != 3 {
            problem(
                &mut problems,
                format!(
                    "row {row} (line {line}): {} values, expected 3 (t, y1, y2)",
                    cells.len()
                ),
            );
            continue;
        }
        let mut v = [0.0; 3];
        let mut ok = true;
        for (k, (cell, name)) in cells.iter().zip(["t", "y1", "y2"]).enumerate() {
            match cell.parse::<f64>() {
                Ok(x) if x.is_finite() => v[k] = x,
                Ok(_) | Err(_) if cell.is_empty() => {
                    problem(
                        &mut problems,
                        format!("row {row} (line {line}): {name} is missing"),
                    );
                    ok = false;
                }
                _ => {
                    problem(
                        &mut problems,
                        format!(
                            "row {row} (line {line}): {name} = `{cell}` is not a finite number"
                        ),
                    );
                    ok = false;
                }
            }
        }
        if !ok {
            continue;
        }
        let y = Vector2::new(v[1], v[2]);
        if !inside(&y) {
            problem(
                &mut problems,
                format!(
                    "row {row} (line {line}): ({}, {}) px is outside the sensor",
                    v[1], v[2]
                ),
            );
        }
        if let Some(&(_, _, t_prev, _)) = rows.last()
            && v[0] <= t_prev
        {
            problem(
                &mut problems,
                format!(
                    "row {row} (line {line}): t = {} s is not after the previous row's {t_prev} s (t must increase)",
                    v[0]
                ),
            );
            continue;
        }
        rows.push((row, line, v[0], y));
    }
    if rows.len() < 2 && problems.is_empty() {
        problem(
            &mut problems,
            format!("{} rows: a path needs at least two", rows.len()),
        );
    }
    if rows.first().is_some_and(|r| r.2 < 0.0) {
        problem(
            &mut problems,
            format!(
                "row {} (line {}): t = {} s: the path's times start at 0 or later",
                rows[0].0, rows[0].1, rows[0].2
            ),
        );
    }
    // Gaps: a step more than GAP_FACTOR times the median step.
    if rows.len() >= 3 {
        let mut steps: Vec<f64> = rows.windows(2).map(|w| w[1].2 - w[0].2).collect();
        steps.sort_by(f64::total_cmp);
        let median = steps[steps.len() / 2];
        for w in rows.windows(2) {
            let dt = w[1].2 - w[0].2;
            if dt > GAP_FACTOR * median {
                problem(
                    &mut problems,
                    format!(
                        "row {} (line {}): a gap of {dt} s after t = {} s, more than {GAP_FACTOR}× the median step {median} s",
                        w[1].0, w[1].1, w[0].2
                    ),
                );
            }
        }
    }
    if more > 0 {
        problems.push(format!("… and {more} more problems"));
    }
    if problems.is_empty() {
        Ok(rows.into_iter().map(|(_, _, t, y)| (t, y)).collect())
    } else {
        Err(problems)
    }
}

/// What `[task]` gives besides the quintic's fields, for [`build_spec`].
pub(crate) struct PathFields<'a> {
    pub kind: PathKind,
    pub waypoints: Option<&'a [[f64; 3]]>,
    pub fourier: Option<&'a FourierSection>,
    pub file: Option<&'a str>,
}

/// The path `[task]` asks for (reported under `task.*` when invalid). `quintic` is the
/// quintic to `target` over `t_f`; `inside` says whether a pixel is on the sensor.
pub(crate) fn build_spec(
    p: &PathFields<'_>,
    quintic: (Vector2<f64>, f64),
    inside: Option<OnSensor<'_>>,
    rt: &mut Report<'_>,
) -> Option<PathSpec<2>> {
    let kind = p.kind;
    let name = kind.as_str();
    let mut misplaced = |key: &str, given: bool, wanted: PathKind| {
        if given && kind != wanted {
            rt.bad(
                key,
                format_args!(
                    "is for path = \"{}\", but this task's path is \"{name}\"",
                    wanted.as_str()
                ),
            );
        }
    };
    misplaced("waypoints", p.waypoints.is_some(), PathKind::Waypoints);
    misplaced("fourier", p.fourier.is_some(), PathKind::Fourier);
    misplaced("file", p.file.is_some(), PathKind::File);
    let required = |rt: &mut Report<'_>, key: &str| {
        rt.bad(key, format_args!("is required with path = \"{name}\""));
        None
    };
    match kind {
        PathKind::Quintic => Some(PathSpec::Quintic {
            target: quintic.0,
            t_f: quintic.1,
        }),
        PathKind::Waypoints => {
            let Some(rows) = p.waypoints else {
                return required(rt, "waypoints");
            };
            if rows.is_empty() || rows.len() > MAX_WAYPOINTS - 1 {
                rt.bad(
                    "waypoints",
                    format_args!(
                        "{} points: give 1 to {} points [t, u, v] (s, px, px)",
                        rows.len(),
                        MAX_WAYPOINTS - 1
                    ),
                );
                return None;
            }
            let mut ok = true;
            let mut points = vec![(0.0, Vector2::zeros())];
            for (i, r) in rows.iter().enumerate() {
                let prev = points.last().map_or(0.0, |p| p.0);
                if !r.iter().all(|v| v.is_finite()) {
                    rt.bad_at("waypoints", i, "must be finite numbers [t, u, v]");
                    ok = false;
                    continue;
                }
                if r[0] <= prev {
                    rt.bad_at(
                        "waypoints",
                        i,
                        format_args!(
                            "t = {} s must be after {} (the path starts at y(0) at t = 0 s)",
                            r[0],
                            if i == 0 {
                                "0 s".to_string()
                            } else {
                                format!("the previous point's {prev} s")
                            }
                        ),
                    );
                    ok = false;
                }
                let y = Vector2::new(r[1], r[2]);
                if inside.is_some_and(|f| !f(&y)) {
                    rt.bad_at(
                        "waypoints",
                        i,
                        format_args!("({}, {}) px is outside the sensor", r[1], r[2]),
                    );
                    ok = false;
                }
                points.push((r[0], y));
            }
            if !ok {
                return None;
            }
            match Waypoints::new(&points) {
                Ok(w) => Some(PathSpec::Waypoints(w)),
                Err(e) => {
                    rt.bad("waypoints", e);
                    None
                }
            }
        }
        PathKind::Fourier => {
            let Some(f) = p.fourier else {
                return required(rt, "fourier");
            };
            let mut rf = rt.section("fourier");
            let mut ok = rf.positive("omega", f.omega);
            if f.sin.len() != f.cos.len() {
                rf.bad(
                    "cos",
                    format_args!(
                        "{} harmonics, but sin has {}: give one [u, v] pair per harmonic in each",
                        f.cos.len(),
                        f.sin.len()
                    ),
                );
                ok = false;
            }
            if f.sin.is_empty() || f.sin.len() > MAX_HARMONICS {
                rf.bad(
                    "sin",
                    format_args!("{} harmonics: give 1 to {MAX_HARMONICS}", f.sin.len()),
                );
                ok = false;
            }
            for (key, rows) in [("sin", &f.sin), ("cos", &f.cos)] {
                for (i, r) in rows.iter().enumerate() {
                    if !r.iter().all(|v| v.is_finite()) {
                        rf.bad_at(key, i, "must be finite");
                        ok = false;
                    }
                }
            }
            if let Some(c) = f.centre {
                ok &= rf.finite_each("centre", &c);
            }
            if !ok {
                return None;
            }
            let coefficients: Vec<_> = f
                .sin
                .iter()
                .zip(&f.cos)
                .map(|(a, b)| (Vector2::from(*a), Vector2::from(*b)))
                .collect();
            let centre = f.centre.map_or(Vector2::zeros(), Vector2::from);
            match Fourier::new(centre, f.omega, &coefficients) {
                Ok(path) => Some(PathSpec::Fourier {
                    path,
                    anchored: f.centre.is_none(),
                }),
                Err(e) => {
                    rf.bad("omega", e);
                    None
                }
            }
        }
        PathKind::File => {
            let Some(file) = p.file else {
                return required(rt, "file");
            };
            let on_sensor = |y: &Vector2<f64>| inside.is_none_or(|f| f(y));
            match read_path_file(FsPath::new(file), &on_sensor) {
                Ok(points) => match Spline::new(&points) {
                    Ok(s) => Some(PathSpec::Spline(s)),
                    Err(e) => {
                        rt.bad("file", e);
                        None
                    }
                },
                Err(problems) => {
                    for m in problems {
                        rt.bad("file", m);
                    }
                    None
                }
            }
        }
    }
}

/// The end of a started path for the summary and the verdict: (where, when). The quintic
/// ends at its target at t_f; waypoints and a spline at their last point; a Fourier path,
/// which does not end, at y_d(`duration`) after one period.
pub fn path_end(path: &TaskPath<2>, duration: f64) -> (Vector2<f64>, f64) {
    match path {
        TaskPath::Fourier(f) => (f.sample(duration).position, f.duration()),
        p => {
            let t = p.duration();
            (p.sample(t).position, t)
        }
    }
}

/// What the arm must do to follow a path, through the true camera and arm.
pub(crate) struct Feasibility<'a> {
    pub camera: &'a Camera,
    pub geometry: Geometry,
    pub theta: ThetaGeneral,
    pub k_a: [f64; 2],
    pub v_max: f64,
    pub max_joint_speed: f64,
    pub q0: Vector2<f64>,
    pub duration: f64,
    pub near_singular: f64,
}

/// Problems (the run would fail) and warnings (it may saturate) of following `path` from
/// t = 0 to the run's end: off the sensor, out of reach or at the elbow singularity, a joint
/// faster than the limit (errors); a feedforward voltage H q̈ + C q̇ + D q̇ + g over K_a above
/// V_max (a warning: the law may still track with the amplifier saturated). Sampled every 10 ms,
/// or 20 times per period of a Fourier path's highest harmonic if that is finer, with 200
/// to 20 000 samples (a scenario is built for each run of a sweep: this stays a fraction of
/// a run's cost); each kind is named once, at its first instant.
pub(crate) fn check_path(path: &TaskPath<2>, c: &Feasibility<'_>) -> (Vec<String>, Vec<String>) {
    let mut step = 0.01f64;
    if let TaskPath::Fourier(f) = path {
        let highest = f.harmonics().max(1) as f64 * f.omega();
        step = step.min(2.0 * core::f64::consts::PI / highest / 20.0);
    }
    let samples = ((c.duration / step).ceil() as usize).clamp(200, 20_000);
    let (mut errors, mut warnings) = (Vec::new(), Vec::new());
    let elbow = c.q0[1].sin();
    let mut q1_near = c.q0[0];
    let (mut off, mut unreachable, mut fast) = (false, false, false);
    let mut peak_v = [0.0f64; 2];
    let mut peak_v_t = [0.0f64; 2];
    for i in 0..=samples {
        let t = c.duration * i as f64 / samples as f64;
        let s = path.sample(t);
        let y = s.position;
        if !c.camera.contains(&y) {
            if !off {
                errors.push(format!(
                    "y_d({t:.3} s) = ({:.1}, {:.1}) px is outside the sensor",
                    y[0], y[1]
                ));
                off = true;
            }
            continue;
        }
        let (q, qd, qdd) = match joint_motion(c.camera, &c.geometry, &s, elbow, q1_near) {
            Ok(m) => m,
            Err(Motion::Singular(q2)) => {
                if !unreachable {
                    errors.push(format!(
                        "y_d({t:.3} s) = ({:.1}, {:.1}) px puts the elbow at q2 = {q2:.4} rad, at or near its singularity (|sin q2| < {})",
                        y[0], y[1], c.near_singular
                    ));
                    unreachable = true;
                }
                continue;
            }
            Err(Motion::Unreachable(reason)) => {
                if !unreachable {
                    errors.push(format!(
                        "y_d({t:.3} s) = ({:.1}, {:.1}) px is out of the arm's reach: {reason}",
                        y[0], y[1]
                    ));
                    unreachable = true;
                }
                continue;
            }
        };
        q1_near = q[0];
        for j in 0..2 {
            if qd[j].abs() > c.max_joint_speed && !fast {
                errors.push(format!(
                    "following y_d needs |q̇{}| = {:.3} rad/s at t = {t:.3} s, beyond limits.max_joint_speed = {} rad/s",
                    j + 1,
                    qd[j].abs(),
                    c.max_joint_speed
                ));
                fast = true;
            }
        }
        let tau = robot_model::general_regressor(&q, &qd, &qd, &qdd) * c.theta;
        for j in 0..2 {
            let v = (tau[j] / c.k_a[j]).abs();
            if v > peak_v[j] {
                peak_v[j] = v;
                peak_v_t[j] = t;
            }
        }
    }
    for j in 0..2 {
        if peak_v[j] > c.v_max {
            warnings.push(format!(
                "following y_d needs |V{}| = {:.2} V at t = {:.3} s (H q̈ + C q̇ + D q̇ + g of the true arm over k_a), above amplifier.v_max = {} V: the amplifier will saturate",
                j + 1,
                peak_v[j],
                peak_v_t[j],
                c.v_max
            ));
        }
    }
    (errors, warnings)
}

/// Why a path point has no joint motion.
pub(crate) enum Motion {
    /// Out of the arm's reach (the reason).
    Unreachable(String),
    /// At or near the elbow singularity: q2, rad.
    Singular(f64),
}

/// The joint motion (q, q̇, q̈) that puts the feature at the path sample `s` through
/// `camera` and `geometry`: q by inverse kinematics on the elbow branch `elbow` (the sign
/// of sin q2) with q1 nearest `q1_near`, then q̇, q̈ by [`tuning::joint_rates`] ((5)). Points with |sin q2| < [`NEAR_SINGULAR_SIN_Q2`] are singular.
pub(crate) fn joint_motion(
    camera: &Camera,
    geometry: &Geometry,
    s: &trajectory::Sample<2>,
    elbow: f64,
    q1_near: f64,
) -> Result<JointMotion, Motion> {
    let q = tuning::inverse_kinematics(geometry, &camera.unproject(&s.position), elbow, q1_near)
        .map_err(Motion::Unreachable)?;
    if q[1].sin().abs() < NEAR_SINGULAR_SIN_Q2 {
        return Err(Motion::Singular(q[1]));
    }
    let (qd, qdd) = tuning::joint_rates(camera, geometry, &q, &s.velocity, &s.acceleration)
        .map_err(|_| Motion::Singular(q[1]))?;
    Ok((q, qd, qdd))
}
