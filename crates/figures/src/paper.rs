//! The paper's figure set (figs. 2–9: y and y_d, Δy, V with ±V_max, θ̂ with the true θ,
//! the image path) for one or several recorded runs, overlaid with a legend per run.

use crate::plot::{Figure, Legend, Line, Panel, Stroke, colors, thin};
use crate::table::{Table, TableError};
use plotters::style::RGBColor;

/// One recorded run, by column: what the paper's figures draw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunSeries {
    /// Legend label of the run (`33 Hz camera`, a folder name).
    pub label: String,
    /// t_k, s.
    pub t: Vec<f64>,
    /// The true projection y(t_k), px.
    pub y: [Vec<f64>; 2],
    /// y_d(t_k), px.
    pub y_d: [Vec<f64>; 2],
    /// Δy = y − y_d of the received frame, px.
    pub e: [Vec<f64>; 2],
    /// Commanded volts, V.
    pub u: [Vec<f64>; 2],
    /// θ̂_i(t_k), one vector per parameter.
    pub theta_hat: Vec<Vec<f64>>,
    /// The true θ in the controller's parameterisation (empty if unknown).
    pub true_theta: Vec<f64>,
    /// The amplifier's limit V_max, V.
    pub v_max: f64,
    /// The simulated duration, s (the time axes run from 0 to it).
    pub duration: f64,
}

impl RunSeries {
    /// Reads the columns of a `run.csv` table by header name: `t`, `yt1`/`yt2` (the true
    /// projection; `y1`/`y2`, the received frame, if absent), `yd1`, `yd2`, `e1`, `e2`,
    /// `u1`, `u2` and `theta1…thetaN`. Other columns are ignored.
    pub fn from_table(
        table: &Table,
        label: impl Into<String>,
        v_max: f64,
        true_theta: Vec<f64>,
        duration: Option<f64>,
    ) -> Result<Self, TableError> {
        let get = |n: &str| table.require(n).map(<[f64]>::to_vec);
        let y_of = |a: &str, b: &str| match table.col(a) {
            Some(c) => Ok(c.to_vec()),
            None => get(b),
        };
        let t = get("t")?;
        let mut theta_hat = Vec::new();
        while let Some(c) = table.col(&format!("theta{}", theta_hat.len() + 1)) {
            theta_hat.push(c.to_vec());
        }
        let last_t = t.last().copied().unwrap_or(0.0);
        Ok(Self {
            label: label.into(),
            y: [y_of("yt1", "y1")?, y_of("yt2", "y2")?],
            y_d: [get("yd1")?, get("yd2")?],
            e: [get("e1")?, get("e2")?],
            u: [get("u1")?, get("u2")?],
            theta_hat,
            true_theta,
            v_max,
            duration: duration
                .filter(|d| d.is_finite() && *d > 0.0)
                .unwrap_or(last_t),
            t,
        })
    }

    /// (t, v) pairs of a column, thinned for drawing.
    fn series(&self, v: &[f64]) -> Vec<(f64, f64)> {
        let pts: Vec<(f64, f64)> = self.t.iter().copied().zip(v.iter().copied()).collect();
        thin(&pts, 3000)
    }

    /// The image path (y1, y2), every step-th point (and the last).
    fn path(&self, y: &[Vec<f64>; 2]) -> Vec<(f64, f64)> {
        let n = y[0].len().min(y[1].len());
        let step = n.div_ceil(2000).max(1);
        let mut pts: Vec<(f64, f64)> = (0..n).step_by(step).map(|k| (y[0][k], y[1][k])).collect();
        if n > 0 && !(n - 1).is_multiple_of(step) {
            pts.push((y[0][n - 1], y[1][n - 1]));
        }
        pts
    }
}

/// The colour of run `k` of `n`.
fn run_color(k: usize, n: usize) -> RGBColor {
    colors::pick(k, n)
}

/// Width of run `k` of `n` in time plots: the first run (and a run alone) 2 px in every
/// figure, the others 1 px and drawn on top.
fn run_width(k: usize, n: usize) -> u32 {
    if k == 0 || n == 1 { 2 } else { 1 }
}

/// The distinct references among the runs (a y_d drawn once when runs share it).
fn distinct<'a>(runs: &'a [RunSeries], f: impl Fn(&'a RunSeries) -> &'a [f64]) -> Vec<usize> {
    let mut keep: Vec<usize> = Vec::new();
    for (k, r) in runs.iter().enumerate() {
        let same = keep.iter().any(|&j| {
            let (a, b) = (f(&runs[j]), f(r));
            let (ta, tb) = (&runs[j].t, &r.t);
            a.len() == b.len()
                && ta == tb
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| (x - y).abs() <= 1e-9 * (1.0 + x.abs()))
        });
        if !same {
            keep.push(k);
        }
    }
    keep
}

fn time_panel(caption: String, y_label: String, duration: f64, lines: Vec<Line>) -> Panel {
    let mut p = Panel::new(caption, "time t (s)", y_label);
    p.lines = lines;
    if duration > 0.0 {
        p.x_range = Some((0.0, duration));
    }
    p
}

fn duration(runs: &[RunSeries]) -> f64 {
    runs.iter().map(|r| r.duration).fold(0.0, f64::max)
}

/// Figures 2–9 of the paper for the given runs (the first run's θ̂ in fig. 8 when only
/// one run is given, every run's otherwise, runs told apart by dashes). File stems:
/// `fig2-y1`, `fig3-y2`, `fig4-error-y1`, `fig5-error-y2`, `fig6-voltage-v1`,
/// `fig7-voltage-v2`, `fig8-parameters`, `fig9-image-path`.
pub fn paper_figures(runs: &[RunSeries]) -> Vec<Figure> {
    let n = runs.len();
    let size = (1100, 600);
    let dur = duration(runs);
    let mut figs = Vec::new();
    for (axis, name, sym) in [(0usize, "fig2-y1", "y1"), (1, "fig3-y2", "y2")] {
        let mut lines: Vec<Line> = runs
            .iter()
            .enumerate()
            .map(|(k, r)| {
                Line::new(
                    format!("{sym}, {}", r.label),
                    r.series(&r.y[axis]),
                    run_color(k, n),
                    Stroke::Solid,
                    run_width(k, n),
                )
            })
            .collect();
        let refs = distinct(runs, |r| &r.y_d[axis]);
        for &k in &refs {
            let r = &runs[k];
            let (label, color) = if refs.len() == 1 {
                (format!("{sym}_{{d}}, desired"), colors::BLACK)
            } else {
                (format!("{sym}_{{d}}, {}", r.label), run_color(k, n))
            };
            lines.push(Line::new(
                label,
                r.series(&r.y_d[axis]),
                color,
                Stroke::Dashed,
                2,
            ));
        }
        figs.push(Figure {
            name: name.into(),
            size,
            panels: vec![time_panel(
                format!(
                    "Fig. {}: image coordinate {sym}, actual and desired",
                    axis + 2
                ),
                format!("{sym} (px)"),
                dur,
                lines,
            )],
        });
    }
    for (axis, name, sym) in [
        (0usize, "fig4-error-y1", "Δy1"),
        (1, "fig5-error-y2", "Δy2"),
    ] {
        let lines = runs
            .iter()
            .enumerate()
            .map(|(k, r)| {
                Line::new(
                    format!("{sym}, {}", r.label),
                    r.series(&r.e[axis]),
                    run_color(k, n),
                    Stroke::Solid,
                    run_width(k, n),
                )
            })
            .collect();
        figs.push(Figure {
            name: name.into(),
            size,
            panels: vec![time_panel(
                format!(
                    "Fig. {}: tracking error {sym} = y − y_{{d}} of the received frame",
                    axis + 4
                ),
                format!("{sym} (px)"),
                dur,
                lines,
            )],
        });
    }
    for (axis, name) in [(0usize, "fig6-voltage-v1"), (1, "fig7-voltage-v2")] {
        let lines = runs
            .iter()
            .enumerate()
            .map(|(k, r)| {
                Line::new(
                    format!("V{}, {}", axis + 1, r.label),
                    r.series(&r.u[axis]),
                    run_color(k, n),
                    Stroke::Solid,
                    // With several runs all thin: a rippling command would hide the others.
                    if n == 1 { run_width(k, n) } else { 1 },
                )
            })
            .collect();
        let mut panel = time_panel(
            format!(
                "Fig. {}: output voltage V{} (joint {})",
                axis + 6,
                axis + 1,
                axis + 2
            ),
            format!("V{} (V)", axis + 1),
            dur,
            lines,
        );
        let mut limits: Vec<f64> = runs
            .iter()
            .map(|r| r.v_max)
            .filter(|v| v.is_finite())
            .collect();
        limits.sort_by(f64::total_cmp);
        limits.dedup();
        for v in limits {
            panel.hlines.push((v, format!("±V_{{max}} = {v} V")));
            panel.hlines.push((-v, String::new()));
        }
        figs.push(Figure {
            name: name.into(),
            size,
            panels: vec![panel],
        });
    }
    figs.push(parameters(runs));
    figs.push(image_path(runs));
    figs
}

/// Groups of parameters drawn on one scale: (caption, unit label, indices).
fn parameter_groups(run: &RunSeries) -> Vec<(String, Vec<usize>)> {
    let p = run.theta_hat.len();
    if p == 8 {
        return vec![
            ("gravity parameters θ5, θ6 (N·m)".into(), vec![4, 5]),
            (
                "inertia θ1–θ4 (kg·m²) and friction θ7, θ8 (N·m·s/rad)".into(),
                vec![0, 1, 2, 3, 6, 7],
            ),
        ];
    }
    // Otherwise: split by magnitude, the large ones (≥ 10 % of the largest) on top.
    let mag = |j: usize| {
        let est = run.theta_hat[j]
            .iter()
            .map(|v| v.abs())
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        est.max(run.true_theta.get(j).map_or(0.0, |v| v.abs()))
    };
    let top = (0..p).map(mag).fold(0.0, f64::max);
    let (big, small): (Vec<usize>, Vec<usize>) = (0..p).partition(|&j| mag(j) >= 0.1 * top);
    let mut g = vec![("the largest parameters".to_string(), big)];
    if !small.is_empty() {
        g.push(("the smaller parameters".to_string(), small));
    }
    g
}

/// Fig. 8: θ̂ against time, true values dotted; colour = parameter, dashes = run.
fn parameters(runs: &[RunSeries]) -> Figure {
    let dur = duration(runs);
    let Some(first) = runs.first() else {
        return Figure {
            name: "fig8-parameters".into(),
            size: (1100, 900),
            panels: vec![],
        };
    };
    let groups = parameter_groups(first);
    // With several runs the legend names each run's stroke.
    let who = if runs.len() == 1 {
        format!(" ({})", first.label)
    } else {
        String::new()
    };
    let strokes = [Stroke::Solid, Stroke::Dashed, Stroke::Dotted];
    let several = runs.len() > 1;
    let mut panels = Vec::new();
    for (g, (caption, idx)) in groups.iter().enumerate() {
        let mut lines = Vec::new();
        for &j in idx {
            let color = colors::pick(j, first.theta_hat.len());
            for (k, r) in runs.iter().enumerate() {
                let Some(est) = r.theta_hat.get(j) else {
                    continue;
                };
                // With several runs the legend says colour = parameter and stroke = run
                // once (below), not once per line: 3 runs × 6 parameters ran off the page.
                let label = if several {
                    String::new()
                } else {
                    format!("θ{} estimate", j + 1)
                };
                lines.push(Line::new(
                    label,
                    r.series(est),
                    color,
                    strokes[k % strokes.len()],
                    2,
                ));
            }
            // Each run's own true value (runs of different arms differ), once per value.
            let mut drawn: Vec<f64> = Vec::new();
            for r in runs {
                let Some(&v) = r.true_theta.get(j) else {
                    continue;
                };
                if drawn
                    .iter()
                    .any(|d| (d - v).abs() <= 1e-12 * (1.0 + v.abs()))
                {
                    continue;
                }
                drawn.push(v);
                let label = if several {
                    String::new()
                } else {
                    format!("θ{} true", j + 1)
                };
                lines.push(Line::new(
                    label,
                    vec![(0.0, v), (dur, v)],
                    color,
                    Stroke::Dotted,
                    1,
                ));
            }
            if several {
                lines.push(Line::new(
                    format!("θ{}", j + 1),
                    Vec::new(),
                    color,
                    Stroke::Solid,
                    2,
                ));
            }
        }
        if several {
            for (k, r) in runs.iter().enumerate() {
                lines.push(Line::new(
                    format!("estimate, {}", r.label),
                    Vec::new(),
                    colors::BLACK,
                    strokes[k % strokes.len()],
                    2,
                ));
            }
            lines.push(Line::new(
                "true value (each run's)",
                Vec::new(),
                colors::BLACK,
                Stroke::Dotted,
                1,
            ));
        }
        let mut p = time_panel(
            if g == 0 {
                format!("Fig. 8: parameter estimates{who}: {caption}")
            } else {
                caption.clone()
            },
            "estimate of θ_{i}".into(),
            dur,
            lines,
        );
        p.legend = Legend::Outside;
        panels.push(p);
    }
    Figure {
        name: "fig8-parameters".into(),
        size: (1100, 900),
        panels,
    }
}

/// Fig. 9: the path in the image, v growing downwards as on a screen. The first run is
/// drawn wide and light, the others dashed on top of it, the desired path dashed black.
fn image_path(runs: &[RunSeries]) -> Figure {
    let n = runs.len();
    let mut lines = Vec::new();
    for (k, r) in runs.iter().enumerate() {
        let (stroke, width) = if k == 0 {
            (Stroke::Solid, 5)
        } else {
            (Stroke::Dashed, 2)
        };
        let color = if k == 0 && n > 1 {
            colors::SKY
        } else {
            run_color(k, n)
        };
        lines.push(Line::new(
            format!("actual, {}", r.label),
            r.path(&r.y),
            color,
            stroke,
            width,
        ));
    }
    let refs = distinct(runs, |r| &r.y_d[0]);
    for &k in &refs {
        let r = &runs[k];
        // One reference: black. Several: each in its run's colour, as in figs. 2 and 3
        // (black for all made their legend entries look the same).
        let (label, color) = if refs.len() == 1 {
            ("desired".to_string(), colors::BLACK)
        } else {
            (format!("desired, {}", r.label), run_color(k, n))
        };
        // Below the other runs' dashes (inserted after the wide first run).
        lines.insert(
            1.min(lines.len()),
            Line::new(label, r.path(&r.y_d), color, Stroke::Dotted, 2),
        );
    }
    let mut p = Panel::new(
        "Fig. 9: path of the target in the image",
        "y1 = u (px)",
        "y2 = v (px), downwards",
    );
    p.lines = lines;
    p.invert_y = true;
    p.equal_aspect = true;
    Figure {
        name: "fig9-image-path".into(),
        size: (900, 800),
        panels: vec![p],
    }
}

/// The README's overview of one run: y follows y_d, and the tracking error.
pub fn overview(run: &RunSeries, name: &str, caption: &str) -> Figure {
    let dur = run.duration;
    Figure {
        name: name.into(),
        size: (1100, 800),
        panels: vec![
            time_panel(
                caption.into(),
                "y (px)".into(),
                dur,
                vec![
                    Line::new("y1", run.series(&run.y[0]), colors::BLUE, Stroke::Solid, 2),
                    Line::new(
                        "y1_{d}",
                        run.series(&run.y_d[0]),
                        colors::BLUE,
                        Stroke::Dashed,
                        1,
                    ),
                    Line::new(
                        "y2",
                        run.series(&run.y[1]),
                        colors::VERMILLION,
                        Stroke::Solid,
                        2,
                    ),
                    Line::new(
                        "y2_{d}",
                        run.series(&run.y_d[1]),
                        colors::VERMILLION,
                        Stroke::Dashed,
                        1,
                    ),
                ],
            ),
            time_panel(
                "tracking error Δy".into(),
                "Δy (px)".into(),
                dur,
                vec![
                    Line::new(
                        "Δy1",
                        run.series(&run.e[0]),
                        colors::GREEN,
                        Stroke::Solid,
                        1,
                    ),
                    Line::new(
                        "Δy2",
                        run.series(&run.e[1]),
                        colors::PURPLE,
                        Stroke::Solid,
                        1,
                    ),
                ],
            ),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv(n: usize, shift: f64) -> String {
        let mut s = String::from("t,q1,q2,y1,y2,yd1,yd2,e1,e2,u1,u2,theta1,theta2,extra,yt1,yt2\n");
        for k in 0..n {
            let t = k as f64 * 0.01;
            s += &format!(
                "{t},0,0,{a},{b},{d},{b},0,0,{u},-{u},{t},{},9,{a},{b}\n",
                2.0 * t,
                a = 500.0 + shift + t,
                d = 500.0 + t,
                b = 400.0 - t,
                u = t.sin()
            );
        }
        s
    }

    fn run(label: &str, shift: f64) -> RunSeries {
        let t = Table::parse(&csv(500, shift)).unwrap();
        RunSeries::from_table(&t, label, 10.0, vec![1.0, 2.0], Some(5.0)).unwrap()
    }

    #[test]
    fn a_run_reads_its_columns_by_name() {
        let r = run("a", 0.0);
        assert_eq!(r.t.len(), 500);
        assert_eq!(r.theta_hat.len(), 2);
        assert_eq!(r.y[0][10], 500.1);
        assert_eq!(r.duration, 5.0);
        let bad = Table::parse("t,y1,y2\n0,1,2\n").unwrap();
        let e = RunSeries::from_table(&bad, "b", 10.0, vec![], None).unwrap_err();
        assert!(e.to_string().contains("`yd1`"), "{e}");
    }

    #[test]
    fn the_figure_set_has_a_series_per_run_and_one_shared_reference() {
        let runs = [run("a", 0.0), run("b", 3.0)];
        let figs = paper_figures(&runs);
        let names: Vec<&str> = figs.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "fig2-y1",
                "fig3-y2",
                "fig4-error-y1",
                "fig5-error-y2",
                "fig6-voltage-v1",
                "fig7-voltage-v2",
                "fig8-parameters",
                "fig9-image-path"
            ]
        );
        // fig2: two runs and one y_d (the same in both).
        assert_eq!(figs[0].panels[0].lines.len(), 3);
        // fig6: ±V_max once.
        assert_eq!(figs[4].panels[0].hlines.len(), 2);
        assert_eq!(figs[4].panels[0].x_range, Some((0.0, 5.0)));
        // fig8: 2 parameters × 2 runs + 2 true lines (the runs share them), split by
        // magnitude; the legend: a colour per parameter, a stroke per run, one for "true".
        let data: usize = figs[6]
            .panels
            .iter()
            .map(|p| p.lines.iter().filter(|l| !l.points.is_empty()).count())
            .sum();
        assert_eq!(data, 6);
        for p in &figs[6].panels {
            let legend: Vec<&str> = p
                .lines
                .iter()
                .filter(|l| !l.label.is_empty())
                .map(|l| l.label.as_str())
                .collect();
            let params = legend
                .iter()
                .filter(|l| l.chars().nth(1).is_some_and(|c| c.is_ascii_digit()))
                .count();
            assert_eq!(legend.len(), params + 2 + 1, "{legend:?}");
            assert!(
                legend.contains(&"estimate, a") && legend.contains(&"estimate, b"),
                "{legend:?}"
            );
        }
        // Runs of different arms: each run's true θ is drawn.
        let mut heavy = run("b", 3.0);
        heavy.true_theta = heavy.true_theta.iter().map(|v| 2.0 * v + 1.0).collect();
        let figs8 = paper_figures(&[run("a", 0.0), heavy]);
        let trues: usize = figs8[6]
            .panels
            .iter()
            .map(|p| {
                p.lines
                    .iter()
                    .filter(|l| l.points.len() == 2 && l.stroke == Stroke::Dotted)
                    .count()
            })
            .sum();
        assert_eq!(trues, 4, "2 parameters × 2 arms");
        // A different reference is drawn per run.
        let mut other = run("c", 0.0);
        other.y_d[0][3] += 1.0;
        let figs = paper_figures(&[run("a", 0.0), other]);
        assert_eq!(figs[0].panels[0].lines.len(), 4);
        // … and in fig. 9 each reference in its run's colour, not two black ones alike.
        let desired: Vec<_> = figs[7].panels[0]
            .lines
            .iter()
            .filter(|l| l.label.starts_with("desired"))
            .map(|l| l.color)
            .collect();
        assert_eq!(desired.len(), 2);
        assert_ne!(desired[0], desired[1]);
    }
}
