//! `cargo xtask studies`: baselines against AMCA, robustness sweeps, a Monte Carlo; writes
//! `docs/baselines.md`, `docs/robustness.md` and their figures under `docs/figures/`.

use crate::write_figure;
use figures::{Figure, Legend, Line, Panel, Stroke, colors, thin};
use scenario::Scenario;
use sim::{Series, StepRecord, Summary};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use study::sweep::{RunRow, Sweep, SweepStats, run_sweep};

/// A controller under study: a name and the overrides that select it (from
/// `xtask/contenders.toml`).
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contender {
    /// Display name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// `--set` overrides.
    pub set: Vec<String>,
    /// Whether it knows the true θ (an oracle, not a deployable baseline).
    #[serde(default)]
    pub oracle: bool,
    /// Robustness axes on whose figure it is drawn as an extra contender.
    #[serde(default)]
    pub robustness: Vec<String>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ContenderFile {
    contender: Vec<Contender>,
}

/// The controllers of the baseline study, in `xtask/contenders.toml` order (AMCA first).
pub fn contenders() -> &'static [Contender] {
    static LIST: std::sync::OnceLock<Vec<Contender>> = std::sync::OnceLock::new();
    LIST.get_or_init(|| {
        toml::from_str::<ContenderFile>(include_str!("../contenders.toml"))
            .map(|f| f.contender)
            .unwrap_or_else(|e| panic!("xtask/contenders.toml is invalid: {e}"))
    })
}

/// The contender called `name`.
fn contender(name: &str) -> Result<&'static Contender, String> {
    contenders()
        .iter()
        .find(|c| c.name == name)
        .ok_or_else(|| format!("xtask/contenders.toml has no contender {name:?}"))
}

/// One robustness axis.
#[derive(Debug, Clone)]
pub struct Axis {
    /// File stem of its figure.
    pub id: &'static str,
    /// What varies.
    pub title: &'static str,
    /// TOML paths set to each value.
    pub paths: &'static [&'static str],
    /// The values (in the scenario's units).
    pub values: Vec<f64>,
    /// Display scale (value × scale is shown) and unit.
    pub shown: (f64, &'static str),
    /// Whether the values are integers.
    pub integer: bool,
}

/// The robustness axes of issue 8.
pub fn axes() -> Vec<Axis> {
    let deg = std::f64::consts::PI / 180.0;
    vec![
        Axis {
            id: "phi",
            title: "camera rotation error φ̂ − φ",
            paths: &["calibration.phi_error"],
            values: (-10..=10).map(|k| f64::from(2 * k) * deg).collect(),
            shown: (1.0 / deg, "°"),
            integer: false,
        },
        Axis {
            id: "alpha",
            title: "scale error α̂_λ/α_λ − 1",
            paths: &["calibration.alpha_lambda_error"],
            values: (-6..=6).map(|k| f64::from(k) * 0.05).collect(),
            shown: (100.0, "%"),
            integer: false,
        },
        Axis {
            id: "noise",
            title: "pixel noise σ",
            paths: &["noise.pixel_sigma"],
            values: (0..=10).map(|k| f64::from(k) * 0.1).collect(),
            shown: (1.0, "px"),
            integer: false,
        },
        Axis {
            id: "latency",
            title: "camera latency",
            paths: &["rates.latency_frames"],
            values: vec![0.0, 1.0, 2.0, 3.0],
            shown: (1.0, "frames"),
            integer: true,
        },
        Axis {
            id: "rate",
            title: "camera rate",
            paths: &["camera.frame_rate"],
            values: vec![
                10.0, 15.0, 20.0, 25.0, 33.0, 40.0, 50.0, 60.0, 80.0, 100.0, 120.0,
            ],
            shown: (1.0, "Hz"),
            integer: false,
        },
        Axis {
            id: "coulomb",
            title: "unmodelled Coulomb friction F_c (both joints)",
            paths: &["disturbance.coulomb[0]", "disturbance.coulomb[1]"],
            values: (0..=12).map(|k| f64::from(k) * 0.25).collect(),
            shown: (1.0, "N·m"),
            integer: false,
        },
        Axis {
            id: "payload",
            title: "payload at the end-effector",
            paths: &["robot.payload"],
            values: (0..=8).map(|k| f64::from(k) * 0.25).collect(),
            shown: (1.0, "kg"),
            integer: false,
        },
    ]
}

fn scenario(extra: &[&str]) -> Result<Scenario, String> {
    let base = crate::reproduce::workspace_root().join("scenarios/paper.toml");
    Scenario::load(
        &base,
        &extra.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
    )
    .map_err(|e| e.to_string())
}

/// Figures of merit of one run, or its failure.
#[derive(Debug, Clone)]
pub struct Point {
    /// The summary.
    pub summary: Summary,
}

impl Point {
    fn final_err(&self) -> f64 {
        if self.summary.is_ok() {
            self.summary.final_abs_error[0].max(self.summary.final_abs_error[1])
        } else {
            f64::NAN
        }
    }
    fn max_v(&self) -> f64 {
        self.summary.max_abs_volts[0].max(self.summary.max_abs_volts[1])
    }
    fn holds(&self) -> bool {
        self.summary.claims_hold()
    }
}

fn fmt(v: f64) -> String {
    if v.is_nan() {
        "—".into()
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

fn with_unit(v: f64, unit: &str) -> String {
    if unit == "%" || unit == "°" {
        format!("{}{unit}", fmt(v))
    } else {
        format!("{} {unit}", fmt(v))
    }
}

fn err_norm(rows: &[StepRecord]) -> Vec<(f64, f64)> {
    thin(
        &rows
            .iter()
            .map(|r| (r.t, (r.e[0] * r.e[0] + r.e[1] * r.e[1]).sqrt()))
            .collect::<Vec<_>>(),
        2500,
    )
}

/// The baseline study: every contender on the reference task and with a 1 kg payload.
/// Returns the Markdown and the name of the best deployable baseline.
pub fn baselines(fig_dir: &Path) -> Result<(String, &'static Contender), String> {
    let mut md = String::from("# Baselines: AMCA against the classical alternatives\n\n");
    md += "Generated by `cargo xtask studies` from `scenarios/paper.toml` (the reference task: a (−50, +80) px move in 3 s, 33 Hz camera, \
           θ̂(0) = 0 for the adaptive laws). The robot's dynamic parameters are our assumptions (spec 3.2). Each controller is selectable \
           in a scenario with `controller.kind` (see the overrides column); `sweeps/baselines.toml` runs the same table with `amca sweep`.\n\n";
    md += "| controller | what it is | overrides |\n|---|---|---|\n";
    for c in contenders() {
        let _ = writeln!(
            md,
            "| `{}` | {} | `{}` |",
            c.name,
            c.description,
            if c.set.is_empty() {
                "—".to_string()
            } else {
                c.set.join(" ")
            }
        );
    }
    let mut best: Option<(&Contender, f64)> = None;
    let mut panels = Vec::new();
    for (payload, label) in [
        (0.0, "reference task"),
        (1.0, "with an unmodelled 1 kg payload"),
    ] {
        let _ = write!(
            md,
            "\n## {}\n\n| controller | max ‖Δy‖∞ (px) | final max \\|Δy\\| (px) | RMS ‖Δy‖ (px) | settling time (s) | max \\|V\\| (V) | saturated | claims hold |\n|---|---|---|---|---|---|---|---|\n",
            if payload == 0.0 {
                "Reference task".to_string()
            } else {
                "With a 1 kg payload (true plant only)".to_string()
            }
        );
        let mut lines = Vec::new();
        let mut sc_duration = 0.0f64;
        for (k, c) in contenders().iter().enumerate() {
            let mut set: Vec<&str> = c.set.iter().map(String::as_str).collect();
            let pl = format!("robot.payload={payload}");
            set.push(&pl);
            let sc = scenario(&set)?;
            let mut series = Series::new(1, sc.steps() as usize);
            let out = scenario::run(&sc, &mut series);
            let s = &out.summary;
            sc_duration = sc_duration.max(s.simulated_time);
            let p = Point { summary: s.clone() };
            let _ = writeln!(
                md,
                "| `{}` | {} | {} | {} | {} | {} | {:.1} % | {} |",
                c.name,
                fmt(s.max_abs_error[0].max(s.max_abs_error[1])),
                fmt(p.final_err()),
                fmt(s.rms_error),
                s.verdict
                    .settling_time
                    .map_or("never".into(), |t| format!("{t:.2}")),
                fmt(p.max_v()),
                100.0 * s.saturated_fraction,
                if p.holds() { "yes" } else { "**no**" }
            );
            if payload == 0.0
                && !c.oracle
                && !c.name.starts_with("amca")
                && best.is_none_or(|(_, r)| s.rms_error < r)
            {
                best = Some((c, s.rms_error));
            }
            lines.push(Line {
                label: c.name.to_string(),
                points: err_norm(&series.rows),
                color: colors::MANY[k % colors::MANY.len()],
                stroke: Stroke::Solid,
                width: if c.name == "amca" { 3 } else { 2 },
            });
        }
        // AMCA last, so it is drawn on top of the others.
        if let Some(k) = lines.iter().position(|l| l.label == "amca") {
            let amca = lines.remove(k);
            lines.push(amca);
        }
        let mut panel = Panel::new(
            format!("tracking error ‖Δy‖ (log scale), {label}"),
            "time t (s)",
            "‖Δy‖ (px)",
        );
        panel.lines = lines;
        panel.hlines = vec![(1.0, "1 px".into())];
        panel.log_y = true;
        panel.legend = Legend::Outside;
        panel.x_range = Some((0.0, sc_duration));
        panels.push(panel);
    }
    write_figure(
        &Figure {
            name: "baselines-error".into(),
            panels,
            size: (1100, 1000),
        },
        fig_dir,
    )?;
    let (best, best_rms) = best.ok_or("no baseline")?;
    md += "\n![Tracking error of every controller](figures/baselines-error.svg)\n\n*‖Δy(t)‖ of every controller, reference task (top) and with a 1 kg payload (bottom).* ([PNG](figures/baselines-error.png))\n\n";
    md += "## Reading the table\n\n";
    let _ = writeln!(
        md,
        "- The best deployable baseline on the reference task, by RMS error, is `{}` (RMS {:.3} px); `docs/robustness.md` pits it against AMCA.",
        best.name, best_rms
    );
    md += "- **Where AMCA loses.** Starting from θ̂(0) = 0, AMCA tracks worse during the move than a fixed law that already knows θ to within 30 %: \
           what AMCA buys is not knowing θ at all, and it pays for that in transient error. The oracle (`fixed-exact`) is best everywhere, as it should be.\n";
    md += "- `slotine-li` (no second-order sliding terms) tracks about as well as AMCA here but converges more slowly to the final point: the σ term of AMCA acts as an \
           integral of sign(s1) and removes the residual faster.\n";
    md += "- `pd-gravity` has no feedforward, so it lags the moving reference by many pixels, and with no integral action an unmodelled payload leaves a \
           steady error: it is the one controller for which the payload breaks the claims.\n";
    md += "- The options: feature prediction removes the voltage ripple of the 33 Hz camera (max |V| drops to the ideal-camera level); voltage mode with K_p \
           scaled to volts performs like torque mode. Voltage mode with the paper's K_p = 7 read literally in volts is 4× (joint 2) and 2.5× (joint 3) stiffer and \
           chatters into saturation (tested in `crates/scenario/tests/closed_loop.rs`).\n";
    Ok((md, best))
}

/// Runs one robustness axis for every contender: per value, a sweep whose variants are
/// the contenders and whose `set` gives every path of the axis that value. Returns the
/// points per contender, in value order.
fn sweep_axis(
    axis: &Axis,
    contenders: &[&Contender],
    jobs: usize,
) -> Result<Vec<Vec<Point>>, String> {
    let root = crate::reproduce::workspace_root();
    let variants: String = contenders
        .iter()
        .map(|c| {
            let set: Vec<String> = c.set.iter().map(|s| format!("{s:?}")).collect();
            format!(
                "[[variant]]\nname = {:?}\nset = [{}]\n",
                c.name,
                set.join(", ")
            )
        })
        .collect();
    let mut all: Vec<Vec<Point>> = vec![Vec::new(); contenders.len()];
    for v in &axis.values {
        let value = if axis.integer {
            format!("{}", *v as i64)
        } else {
            format!("{v:?}")
        };
        let set: Vec<String> = axis
            .paths
            .iter()
            .map(|p| format!("\"{p}={value}\""))
            .collect();
        let text = format!(
            "base = \"scenarios/paper.toml\"\nset = [{}]\n{variants}",
            set.join(", ")
        );
        let sweep = Sweep::from_toml(&text, &root).map_err(|e| format!("{}: {e}", axis.id))?;
        let mut rows: Vec<RunRow> = Vec::new();
        run_sweep(&sweep, jobs, |r| {
            rows.push(r.clone());
            Ok(())
        })
        .map_err(|e| e.to_string())?;
        for r in rows {
            let summary = r.result.map_err(|e| format!("{}: {e}", axis.id))?;
            all[r.index as usize].push(Point { summary });
        }
    }
    Ok(all)
}

/// The contiguous range of values around the nominal one where the claims hold, and the
/// first failing values on each side (None when it holds to the end of the grid).
fn boundary(values: &[f64], points: &[Point], nominal: f64) -> (Option<f64>, Option<f64>, bool) {
    let k0 = values
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - nominal).abs().total_cmp(&(b.1 - nominal).abs()))
        .map_or(0, |(k, _)| k);
    if !points[k0].holds() {
        return (None, None, false);
    }
    let below = (0..k0)
        .rev()
        .find(|&k| !points[k].holds())
        .map(|k| values[k]);
    let above = (k0 + 1..values.len())
        .find(|&k| !points[k].holds())
        .map(|k| values[k]);
    (below, above, true)
}

/// The robustness study.
pub fn robustness(fig_dir: &Path, best: &'static Contender, jobs: usize) -> Result<String, String> {
    let amca = contender("amca")?;
    let contenders = [amca, best, contender("amca+prediction")?];
    let mut md = String::from("# Robustness: when do the paper's claims stop holding?\n\n");
    let _ = write!(
        md,
        "Generated by `cargo xtask studies`. The paper shows one run with a perfect camera model; here AMCA and the best deployable baseline of \
         `docs/baselines.md` (`{}`: {}) face one imperfection at a time on the reference task (`scenarios/paper.toml`, 33 Hz camera). \
         The claims are the paper's: the final error is below 1 px and the amplifiers never saturate. Each cell is one 10 s run; \"—\" is a run \
         that diverged. The robot's dynamic parameters are our assumptions.\n\n",
        best.name, best.description
    );
    md += "AMCA with feature prediction between frames (`amca+prediction`, an option of ours, off in the paper) is the third column: it shows how much of \
           each boundary is the 33 Hz frame hold.\n\n";
    let _ = writeln!(
        md,
        "| imperfection | {} |\n|---|{}",
        contenders
            .iter()
            .map(|c| format!(
                "`{}`: claims hold for | `{}` fails first at",
                c.name, c.name
            ))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|---|".repeat(contenders.len())
    );
    let mut sections = String::new();
    let (mut points, mut baseline_smaller) = (0, 0);
    let mut amca_ahead: Vec<String> = Vec::new();
    // Per axis, per contender: where the claims first fail (for the narrative).
    let mut fails_at: Vec<(&'static str, Vec<String>)> = Vec::new();
    let mut over_1px: Vec<String> = Vec::new();
    for axis in axes() {
        // The table's contenders, then any drawn on this axis's figure only.
        let drawn: Vec<&Contender> = contenders
            .iter()
            .copied()
            .chain(
                crate::studies::contenders()
                    .iter()
                    .filter(|c| c.robustness.iter().any(|a| a == axis.id)),
            )
            .collect();
        let pts = sweep_axis(&axis, &drawn, jobs)?;
        let (scale, unit) = axis.shown;
        for k in 0..axis.values.len() {
            let (a, b) = (pts[0][k].final_err(), pts[1][k].final_err());
            points += 1;
            if b < a {
                baseline_smaller += 1;
            } else {
                amca_ahead.push(format!(
                    "{} = {}",
                    axis.title,
                    with_unit(axis.values[k] * scale, unit)
                ));
            }
            // NaN (a diverged run) counts as over 1 px.
            if pts
                .iter()
                .any(|p| p[k].final_err().is_nan() || p[k].final_err() >= 1.0)
            {
                over_1px.push(format!(
                    "{} = {}",
                    axis.title,
                    with_unit(axis.values[k] * scale, unit)
                ));
            }
        }
        let show = |v: f64| with_unit(v * scale, unit);
        let nominal = match axis.id {
            "rate" => 33.0,
            _ => 0.0,
        };
        let mut cells = Vec::new();
        for p in &pts[..contenders.len()] {
            let (lo, hi, ok) = boundary(&axis.values, p, nominal);
            let first = axis.values.first().copied().unwrap_or(0.0);
            let last = axis.values.last().copied().unwrap_or(0.0);
            if !ok {
                cells.push((
                    "not even at the nominal value".to_string(),
                    "nominal".to_string(),
                ));
                continue;
            }
            // The holding interval between the failing neighbours.
            let lo_ok = lo.map_or(first, |l| {
                axis.values[axis
                    .values
                    .iter()
                    .position(|v| *v == l)
                    .map_or(0, |i| i + 1)]
            });
            let hi_ok = hi.map_or(last, |h| {
                axis.values[axis
                    .values
                    .iter()
                    .position(|v| *v == h)
                    .map_or(0, |i| i.saturating_sub(1))]
            });
            let range = if (lo_ok - hi_ok).abs() < 1e-12 {
                show(lo_ok)
            } else {
                format!("{} … {}", show(lo_ok), show(hi_ok))
            };
            let fails = match (lo, hi) {
                (None, None) => "holds on the whole grid".to_string(),
                (Some(l), None) => show(l),
                (None, Some(h)) => show(h),
                (Some(l), Some(h)) => format!("{} and {}", show(l), show(h)),
            };
            cells.push((range, fails));
        }
        fails_at.push((axis.id, cells.iter().map(|c| c.1.clone()).collect()));
        let _ = writeln!(
            md,
            "| {} | {} |",
            axis.title,
            cells
                .iter()
                .map(|(a, b)| format!("{a} | {b}"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        // Figure: final error and max |V| against the value.
        let mk = |f: &dyn Fn(&Point) -> f64, p: &[Point]| -> Vec<(f64, f64)> {
            axis.values
                .iter()
                .zip(p)
                .map(|(v, pt)| (v * scale, f(pt)))
                .filter(|(_, y)| y.is_finite())
                .collect()
        };
        let x_label = format!("{} ({unit})", axis.title);
        let v_max = 10.0;
        // The first contender (AMCA) wide underneath, the others narrower on top and the
        // later ones dashed, so curves that coincide stay visible.
        let palette = [
            (colors::BLUE, 4, Stroke::Solid),
            (colors::VERMILLION, 2, Stroke::Solid),
            (colors::GREEN, 2, Stroke::Dashed),
            (colors::PURPLE, 2, Stroke::Dashed),
            (colors::ORANGE, 2, Stroke::Dotted),
        ];
        let lines_of = |f: &dyn Fn(&Point) -> f64| -> Vec<Line> {
            drawn
                .iter()
                .zip(&pts)
                .zip(palette)
                .map(|((c, p), (color, width, stroke))| Line {
                    label: c.name.clone(),
                    points: mk(f, p),
                    color,
                    stroke,
                    width,
                })
                .collect()
        };
        let err_lines = lines_of(&|p| p.final_err());
        let v_lines = lines_of(&|p| p.max_v());
        let panel = |caption: String, y: &str, lines: Vec<Line>, h: (f64, &str)| Panel {
            lines,
            hlines: vec![(h.0, h.1.into())],
            ..Panel::new(caption, x_label.clone(), y)
        };
        write_figure(
            &Figure {
                name: format!("robustness-{}", axis.id),
                size: (1000, 850),
                panels: vec![
                    panel(
                        format!("final max |Δy| against {}", axis.title),
                        "final max |Δy| (px)",
                        err_lines,
                        (1.0, "1 px"),
                    ),
                    panel(
                        "peak voltage".into(),
                        "max |V| (V)",
                        v_lines,
                        (v_max, "V_{max}"),
                    ),
                ],
            },
            fig_dir,
        )?;
        let _ = write!(
            sections,
            "\n## {}\n\n![{}](figures/robustness-{}.svg)\n\n| {} | {} |\n|---|{}\n",
            axis.title,
            axis.title,
            axis.id,
            unit,
            drawn
                .iter()
                .map(|c| format!(
                    "`{0}` final (px) | `{0}` max \\|V\\| (V) | `{0}` saturated",
                    c.name
                ))
                .collect::<Vec<_>>()
                .join(" | "),
            "---|---|---|".repeat(drawn.len())
        );
        for (k, v) in axis.values.iter().enumerate() {
            let mark = |p: &Point| if p.holds() { "" } else { " ✗" };
            let cells: Vec<String> = pts
                .iter()
                .map(|p| {
                    let p = &p[k];
                    format!(
                        "{}{} | {} | {:.1} %",
                        fmt(p.final_err()),
                        mark(p),
                        fmt(p.max_v()),
                        100.0 * p.summary.saturated_fraction
                    )
                })
                .collect();
            let _ = writeln!(sections, "| {} | {} |", fmt(v * scale), cells.join(" | "));
        }
    }
    md +=
        "\n✗ marks a run in which a claim fails (final error ≥ 1 px, saturation, or divergence).\n";
    // Two diagnostic runs behind the narrative: the α_λ-overestimate failure is the
    // discrete-time velocity loop, not the camera.
    let diag = |set: &[&str]| -> Result<f64, String> {
        let out = scenario::run(&scenario(set)?, &mut ());
        Ok(out.summary.max_abs_volts[0].max(out.summary.max_abs_volts[1]))
    };
    let v_2khz = diag(&[
        "calibration.alpha_lambda_error=0.3",
        "rates.control_period=0.0005",
        "camera.frame_rate=33",
    ])?;
    let v_kp5 = diag(&["calibration.alpha_lambda_error=0.3", "gains.k_p=[5, 5]"])?;
    md += "\n### What this says, plainly\n\n";
    let reached = if over_1px.is_empty() {
        "at every point of these grids".to_string()
    } else {
        format!(
            "at every point of these grids except {} (the noise on the last frame itself)",
            over_1px.join(", ")
        )
    };
    let _ = writeln!(
        md,
        "- **Saturation breaks the claims before the final error does.** The target is reached to under 1 px {reached}; what fails first \
           is \"no saturation\". Two mechanisms set the boundaries, and neither is specific to the adaptive law — both controllers share them:"
    );
    let fa = |id: &str, k: usize| {
        fails_at
            .iter()
            .find(|(a, _)| *a == id)
            .map_or_else(|| "?".to_string(), |(_, v)| v[k].clone())
    };
    let _ = writeln!(
        md,
        "  1. **The 33 Hz frame hold.** Between frames Δy is held while the encoders update ẏ, so the command steps at every frame; noise and slower \
           cameras enlarge those steps until they clip (AMCA fails first at {} of noise and at a {} camera). Feature prediction between frames removes \
           most of the ripple: with it {} and the noise limit moves to {}.",
        fa("noise", 0),
        fa("rate", 0),
        match fa("rate", 2).as_str() {
            "holds on the whole grid" =>
                "the claims hold at every camera rate of the 10–120 Hz grid".to_string(),
            other => format!("the claims first fail at a {other} camera"),
        },
        fa("noise", 2)
    );
    let _ = writeln!(
        md,
        "  2. **The 1 kHz velocity loop.** With K_p = 7 the encoder-velocity feedback K_DP = D + α_λ K_p JᵀJ is close to the stability limit of a \
           1 ms zero-order hold; the law's loop gain scales with the believed α̂_λ, so overestimating α_λ by {} or more makes the command oscillate \
           at 500 Hz (every other step) into saturation. Prediction does not help here; a faster loop or a lower gain does: at +30 % the peak is \
           {v_2khz:.1} V with h = 0.5 ms and {v_kp5:.1} V with K_p = 5 (V_max = 10 V). Underestimating α_λ, down to −30 %, is harmless.",
        fa("alpha", 0)
    );
    let whole: Vec<String> = axes()
        .iter()
        .filter(|a| (0..contenders.len()).all(|k| fa(a.id, k) == "holds on the whole grid"))
        .map(|a| {
            let (scale, unit) = a.shown;
            let last = a.values.last().copied().unwrap_or(0.0);
            format!("{} up to {}", a.title, with_unit(last * scale, unit))
        })
        .collect();
    if !whole.is_empty() {
        let _ = writeln!(
            md,
            "- **Robust where the paper is silent:** {} leave the claims intact for all three controllers (the whole grid).",
            whole.join("; ")
        );
    }
    let _ = writeln!(
        md,
        "- **Where AMCA loses.** `{}` has the same boundaries — they are set by the feedback and the sampling, which the two share — and a smaller \
           final error at {baseline_smaller} of the {points} points, with smaller transients, because it starts knowing θ to within 30 % while \
           AMCA starts from θ̂(0) = 0. AMCA is ahead only at {}. Its case is that it needs no model of the dynamics at all and keeps reaching the \
           target as the plant changes, without retuning; on this short task that shows in convergence, not in the boundaries.",
        best.name,
        if amca_ahead.is_empty() {
            "no point".to_string()
        } else {
            amca_ahead.join(", ")
        }
    );
    md += &sections;
    Ok(md)
}

/// The Monte Carlo study: sweeps/monte-carlo.toml for AMCA and the baseline.
pub fn monte_carlo(
    fig_dir: &Path,
    best: &'static Contender,
    jobs: usize,
) -> Result<String, String> {
    let root = crate::reproduce::workspace_root();
    let text =
        std::fs::read_to_string(root.join("sweeps/monte-carlo.toml")).map_err(|e| e.to_string())?;
    let mut md = String::from("\n## Monte Carlo over combined uncertainties\n\n");
    md += "`sweeps/monte-carlo.toml`: 1 000 runs, each with its own draws of the camera rotation error (σ = 3°), scale error (σ = 10 %), pixel noise \
           (0–0.5 px), payload (0–1.5 kg), Coulomb friction on each joint (0–1 N·m) and the believed amplifier gain of joint 2 (±15 %). \
           The same 1 000 draws and noise seeds for both controllers (common random numbers; `amca sweep sweeps/monte-carlo.toml` reruns the AMCA half).\n\n";
    md += "| controller | runs | finished | final < 1 px | claims hold (also no saturation) | median final (px) | 90 % | 99 % | worst |\n|---|---|---|---|---|---|---|---|---|\n";
    let mut lines = Vec::new();
    for (k, c) in [contender("amca")?, best].iter().enumerate() {
        let t = format!(
            "set = [{}]\n{}",
            c.set
                .iter()
                .map(|s| format!("{s:?}"))
                .collect::<Vec<_>>()
                .join(", "),
            text
        );
        let sweep = Sweep::from_toml(&t, &root.join("sweeps")).map_err(|e| e.to_string())?;
        let mut stats = SweepStats::new(&sweep);
        let mut under_1px = 0u64;
        run_sweep(&sweep, jobs, |r| {
            stats.add(&sweep, r);
            if r.result.as_ref().is_ok_and(|s| {
                s.is_ok()
                    && s.final_abs_error
                        .iter()
                        .all(|e| *e < sim::CLAIM_FINAL_ERROR_PX)
            }) {
                under_1px += 1;
            }
            Ok(())
        })
        .map_err(|e| e.to_string())?;
        let pct = |n: u64| 100.0 * n as f64 / stats.runs.max(1) as f64;
        let _ = writeln!(
            md,
            "| `{}` | {} | {:.1} % | {:.1} % | {:.1} % | {:.3} | {:.3} | {:.3} | {:.3} |",
            c.name,
            stats.runs,
            pct(stats.ok),
            pct(under_1px),
            pct(stats.claims_hold),
            stats.percentile(0.5),
            stats.percentile(0.9),
            stats.percentile(0.99),
            stats.worst
        );
        // Cumulative distribution of the final errors.
        let pts: Vec<(f64, f64)> = (0..160)
            .map(|b| 10f64.powf((b as f64 + 1.0) / 20.0 - 4.0))
            .filter(|x| (1e-3..=30.0).contains(x))
            .map(|x| {
                let below = stats.finished_below(x) as f64;
                (x.log10(), 100.0 * below / stats.runs.max(1) as f64)
            })
            .collect();
        lines.push(Line {
            label: c.name.clone(),
            points: pts,
            color: if k == 0 {
                colors::BLUE
            } else {
                colors::VERMILLION
            },
            stroke: Stroke::Solid,
            width: 3,
        });
    }
    write_figure(
        &Figure {
            name: "monte-carlo-cdf".into(),
            size: (1000, 600),
            panels: vec![Panel {
                lines,
                legend: Legend::LowerRight,
                ..Panel::new(
                    "Monte Carlo: share of runs with final max |Δy| below x",
                    "log10 of final max |Δy| (px)",
                    "runs (%)",
                )
            }],
        },
        fig_dir,
    )?;
    md += "\n![Monte Carlo distribution](figures/monte-carlo-cdf.svg)\n\n*Cumulative distribution of the final error (log scale; 0 = 1 px) over the 1 000 draws.* \
           Percentiles are exact (the final errors are kept, 8 bytes a run, up to 10⁶ runs; estimated from a log histogram beyond).\n";
    Ok(md)
}

/// Runs all studies into `docs/` (or `out`).
pub fn run(out: &Path, jobs: usize) -> Result<Vec<PathBuf>, String> {
    let fig_dir = out.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(|e| e.to_string())?;
    println!("[1/3] baselines");
    let (md, best) = baselines(&fig_dir)?;
    records::write_atomic(&out.join("baselines.md"), md.as_bytes()).map_err(|e| e.to_string())?;
    println!("[2/3] robustness sweeps (AMCA and {})", best.name);
    let mut rob = robustness(&fig_dir, best, jobs)?;
    println!("[3/3] Monte Carlo, 2 × 1 000 runs");
    rob += &monte_carlo(&fig_dir, best, jobs)?;
    records::write_atomic(&out.join("robustness.md"), rob.as_bytes()).map_err(|e| e.to_string())?;
    Ok(vec![out.join("baselines.md"), out.join("robustness.md")])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(final_err: f64, saturated: f64) -> Point {
        let mut summary: Summary = serde_json::from_str(
            r#"{"status":"ok","failure":null,"failure_cause":null,"failure_time":null,"steps":1,"simulated_time":1.0,
               "max_abs_error":[0,0],"final_abs_error":[0,0],"rms_error":0,"max_abs_error_after_tf":[0,0],
               "final_position_error":[0,0],"settling_time_1px":null,"max_abs_volts":[0,0],"saturated_fraction":0,
               "final_theta_hat":[],"true_theta":[],"wall_time":0}"#,
        )
        .unwrap();
        summary.final_abs_error = [final_err, 0.0];
        summary.saturated_fraction = saturated;
        Point { summary }
    }

    #[test]
    fn boundary_finds_the_first_failures_around_the_nominal_value() {
        let values = [-2.0, -1.0, 0.0, 1.0, 2.0, 3.0];
        let pts = [
            point(0.1, 0.2),
            point(0.1, 0.0),
            point(0.1, 0.0),
            point(0.2, 0.0),
            point(1.5, 0.0),
            point(0.1, 0.0),
        ];
        assert_eq!(boundary(&values, &pts, 0.0), (Some(-2.0), Some(2.0), true));
        let all_ok = [point(0.1, 0.0), point(0.1, 0.0)];
        assert_eq!(boundary(&[0.0, 1.0], &all_ok, 0.0), (None, None, true));
        assert_eq!(
            boundary(&[0.0, 1.0], &[point(2.0, 0.0), point(0.1, 0.0)], 0.0),
            (None, None, false)
        );
    }
}
