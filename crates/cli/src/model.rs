//! `amca model`: the arm model at one state.

use crate::Failure;
use clap::Args;
use nalgebra::{Matrix2, Vector2};
use robot_model::PhysicalParams;
use serde_json::json;
use std::path::PathBuf;

#[derive(Args)]
pub struct ModelArgs {
    /// Joint positions q1,q2 (rad).
    #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
    q: Vector2<f64>,
    /// Joint velocities q̇1,q̇2 (rad/s).
    #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
    qd: Vector2<f64>,
    /// v of Y(q, q̇, v, a) (default q̇).
    #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
    v: Option<Vector2<f64>>,
    /// a of Y(q, q̇, v, a) (default 0).
    #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
    a: Option<Vector2<f64>>,
    /// Take the robot from this scenario (payload included) instead of the default.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Print JSON (matrices as arrays of rows).
    #[arg(long)]
    json: bool,
}

/// Parses `A,B` into two finite numbers; a one-line error otherwise.
fn parse_pair(s: &str) -> Result<Vector2<f64>, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        return Err(format!(
            "expected two comma-separated numbers, got {}",
            parts.len()
        ));
    }
    let mut v = Vector2::zeros();
    for (i, p) in parts.iter().enumerate() {
        let x: f64 = p.parse().map_err(|_| format!("`{p}` is not a number"))?;
        if !x.is_finite() {
            return Err(format!("`{p}` is not a finite number"));
        }
        v[i] = x;
    }
    Ok(v)
}

fn rows<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    (0..R)
        .map(|i| (0..C).map(|j| m[(i, j)]).collect())
        .collect()
}

pub fn model(args: &ModelArgs) -> Result<(), Failure> {
    let m = match &args.scenario {
        Some(path) => scenario::Scenario::load(path, &[])
            .map_err(Failure::input)?
            .model_at(args.q, args.qd, args.v, args.a),
        None => robot_model::ModelAt::evaluate(
            &PhysicalParams::default(),
            args.q,
            args.qd,
            args.v,
            args.a,
        ),
    };
    let n = m.n_theta;
    let theta = m.theta().to_vec();
    let y: Vec<Vec<f64>> = (0..2)
        .map(|i| (0..n).map(|k| m.y(i, k)).collect())
        .collect();
    let robot_model::ModelAt {
        q,
        qd,
        v,
        a,
        h,
        c,
        g,
        d,
        h_dot: hd,
        j,
        y_theta: yt,
        ..
    } = m;
    // Finite inputs can overflow (q̇ = 1e308 squares to inf): name the first quantity
    // that is not finite instead of printing inf or NaN.
    let quantities: [(&str, &[f64]); 8] = [
        ("H", h.as_slice()),
        ("C", c.as_slice()),
        ("g", g.as_slice()),
        ("D", d.as_slice()),
        ("Ḣ", hd.as_slice()),
        ("J", j.as_slice()),
        ("Y", m.y_general.as_slice()),
        ("Yθ", yt.as_slice()),
    ];
    if let Some((name, _)) = quantities
        .iter()
        .find(|(_, x)| x.iter().any(|v| !v.is_finite()))
    {
        return Err(Failure::input(format!(
            "{name} is not finite at q = ({:?}, {:?}), q̇ = ({:?}, {:?}), v = ({:?}, {:?}), a = ({:?}, {:?}): the inputs are too large",
            q[0], q[1], qd[0], qd[1], v[0], v[1], a[0], a[1]
        )));
    }
    if args.json {
        let value = json!({
            "q": [q[0], q[1]], "qd": [qd[0], qd[1]], "v": [v[0], v[1]], "a": [a[0], a[1]],
            "H": rows(&h), "C": rows(&c), "g": [g[0], g[1]], "D": rows(&d), "Hdot": rows(&hd),
            "J": rows(&j), "theta": theta, "Y": y,
            "Y_theta": [yt[0], yt[1]],
        });
        let text = serde_json::to_string_pretty(&value).map_err(Failure::input)?;
        return crate::out(&format!("{text}\n"));
    }
    let m2 = |name: &str, m: &Matrix2<f64>| {
        format!(
            "{name:<5} [{:>12.6} {:>12.6}]\n      [{:>12.6} {:>12.6}]",
            m[(0, 0)],
            m[(0, 1)],
            m[(1, 0)],
            m[(1, 1)]
        )
    };
    let mut lines = Vec::new();
    lines.push(format!(
        "q = ({}, {}) rad, q̇ = ({}, {}) rad/s, v = ({}, {}), a = ({}, {})",
        q[0], q[1], qd[0], qd[1], v[0], v[1], a[0], a[1]
    ));
    lines.push(m2("H", &h));
    lines.push(m2("C", &c));
    lines.push(m2("D", &d));
    lines.push(m2("Ḣ", &hd));
    lines.push(m2("J", &j));
    lines.push(format!("g     [{:>12.6} {:>12.6}]", g[0], g[1]));
    lines.push(format!("θ     {:?}", theta.as_slice()));
    for (i, yi) in y.iter().enumerate() {
        let row: Vec<String> = yi.iter().map(|v| format!("{v:>10.5}")).collect();
        lines.push(format!("Y[{}]  {}", i + 1, row.join(" ")));
    }
    lines.push(format!(
        "Yθ    [{:>12.6} {:>12.6}]  (= H a + C v + D v + g)",
        yt[0], yt[1]
    ));
    lines.push(String::new());
    crate::out(&lines.join("\n"))
}
