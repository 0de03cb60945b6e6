//! `cargo xtask tuning`: validates the discrete-time margins of the `tuning` crate against
//! simulation and measures how often the paper's gains and the tuned gains work on a seeded
//! family of arms and camera rates; writes `docs/tuning.md` and its figures.

use crate::write_figure;
use figures::{Figure, Legend, Line, Panel, Stroke, colors};
use rand::Rng;
use scenario::Scenario;
use sim::{Criterion, Verdict};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The derivation half of docs/tuning.md (hand-written); the results are appended.
const DERIVATION: &str = include_str!("tuning_derivation.md");

/// Arms in the family study.
pub const FAMILY: usize = 600;
/// Seed of the family study.
pub const SEED: u64 = 18;

/// `--set` overrides writing `g` into a scenario.
pub fn gains_overrides(g: &tuning::Gains) -> Vec<String> {
    vec![
        format!("gains.k_p=[{}, {}]", g.k_p[0], g.k_p[1]),
        format!("gains.lambda_y=[{}, {}]", g.lambda_y[0], g.lambda_y[1]),
        format!("gains.gamma={}", g.gamma),
        format!("gains.k_gamma=[{}, {}]", g.k_gamma[0], g.k_gamma[1]),
        format!("gains.k_beta=[{}, {}]", g.k_beta[0], g.k_beta[1]),
        format!("gains.k={}", g.k),
    ]
}

/// One simulated point: the margins predicted and the verdict observed.
#[derive(Debug, Clone)]
pub struct Point {
    /// The swept value.
    pub value: f64,
    /// The margins of the scenario.
    pub margins: tuning::Margins,
    /// The verdict of its run (a run stopped by a blow-up fails `finished`).
    pub verdict: Verdict,
}

impl Point {
    /// "The loop works": reached, no saturation, no chatter, finished.
    pub fn works(&self) -> bool {
        works(&self.verdict)
    }
}

/// The resolved file and the scenario of the default task with `overrides`.
pub fn scenario(overrides: &[String]) -> Result<(scenario::ScenarioFile, Scenario), String> {
    let file = scenario::ScenarioFile::from_toml_with("", overrides).map_err(|e| e.to_string())?;
    let sc = Scenario::build(&file).map_err(|e| e.to_string())?;
    Ok((file, sc))
}

fn simulate(overrides: &[String]) -> Result<(tuning::Margins, Verdict), String> {
    let (_, sc) = scenario(overrides)?;
    let m = tuning::margins(&sc.design()).map_err(|e| e.to_string())?;
    let outcome = scenario::run(&sc, &mut ());
    Ok((m, outcome.summary.verdict))
}

/// A margin sweep: for each value, the base overrides plus `vary(value)`.
struct Sweep {
    id: &'static str,
    /// Which margin the x axis shows.
    margin: fn(&tuning::Margins) -> f64,
    margin_name: &'static str,
    limit: f64,
    safe: f64,
    /// Curves: (label, base overrides, values, vary).
    curves: Vec<(String, Vec<String>, Vec<f64>)>,
    vary: fn(f64) -> Vec<String>,
    what: &'static str,
}

fn geometric(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .collect()
}

fn sweeps() -> Vec<Sweep> {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    vec![
        Sweep {
            id: "rho-h",
            margin: |m| m.rho_h.value,
            margin_name: "ρ_h (predicted, worst over the task)",
            limit: 2.0,
            safe: tuning::RHO_H_SAFE,
            curves: vec![
                (
                    "paper arm, h = 1 ms".into(),
                    vec![],
                    geometric(2.0, 10.0, 25),
                ),
                (
                    "paper arm, h = 5 ms".into(),
                    s(&["rates.control_period=0.005"]),
                    geometric(0.4, 2.0, 25),
                ),
                (
                    "masses and inertias × 0.2, h = 1 ms".into(),
                    s(&[
                        "robot.m1=1.0",
                        "robot.m2=0.64",
                        "robot.i1=0.009",
                        "robot.i2=0.007",
                        "robot.jm1=0.06",
                        "robot.jm2=0.03",
                    ]),
                    geometric(0.4, 2.0, 25),
                ),
            ],
            vary: |k| vec![format!("gains.k_p=[{k}, {k}]")],
            what: "K_p",
        },
        Sweep {
            id: "rho-y",
            margin: |m| m.rho_y.value,
            margin_name: "ρ_y (predicted)",
            limit: 1.0,
            safe: tuning::RHO_CAMERA_SAFE,
            curves: vec![
                ("33 Hz".into(), vec![], geometric(5.0, 90.0, 25)),
                (
                    "15 Hz".into(),
                    s(&["camera.frame_rate=15"]),
                    geometric(2.0, 40.0, 25),
                ),
                (
                    "33 Hz, 1 frame latency".into(),
                    s(&["rates.latency_frames=1"]),
                    geometric(2.0, 40.0, 25),
                ),
            ],
            vary: |l| {
                vec![
                    format!("gains.lambda_y=[{l}, {l}]"),
                    // Keep the σ term's weight against the position term (tuning rule 4).
                    format!("gains.k_gamma=[{0}, {0}]", 0.09 * l / 5.0),
                ]
            },
            what: "Λ_y (K_γ scaled with it)",
        },
        Sweep {
            id: "rho-a",
            margin: |m| m.rho_a.value,
            margin_name: "ρ_a (predicted, worst over the task)",
            limit: 1.0,
            safe: tuning::RHO_CAMERA_SAFE,
            curves: vec![
                ("33 Hz".into(), vec![], geometric(300.0, 1e5, 25)),
                (
                    "15 Hz".into(),
                    s(&["camera.frame_rate=15"]),
                    geometric(300.0, 1e5, 25),
                ),
                (
                    "100 Hz, K_p = 5".into(),
                    s(&["camera.frame_rate=100", "gains.k_p=[5, 5]"]),
                    geometric(300.0, 3e5, 25),
                ),
            ],
            vary: |g| vec![format!("gains.gamma={g}")],
            what: "Γ",
        },
        Sweep {
            id: "rho-sigma",
            margin: |m| m.rho_sigma.value,
            margin_name: "ρ_σ (predicted)",
            limit: 1.0,
            safe: tuning::RHO_CAMERA_SAFE,
            curves: vec![
                ("33 Hz".into(), vec![], geometric(0.5, 5000.0, 25)),
                (
                    "15 Hz".into(),
                    s(&["camera.frame_rate=15"]),
                    geometric(0.5, 5000.0, 25),
                ),
            ],
            vary: |b| vec![format!("gains.k_beta=[{b}, {b}]")],
            what: "K_β",
        },
    ]
}

/// Where a curve stops working: the index of the first point from which every later point
/// fails (None when the last point works).
fn first_failure(points: &[Point]) -> Option<usize> {
    match points.iter().rposition(Point::works) {
        Some(i) if i + 1 < points.len() => Some(i + 1),
        Some(_) => None,
        None => Some(0),
    }
}

fn run_sweep(jobs: usize, sw: &Sweep) -> Result<Vec<Vec<Point>>, String> {
    let mut out = Vec::new();
    for (_, base, values) in &sw.curves {
        let pts = study::engine::run_all(values.len() as u64, jobs, |k| {
            let v = values[k as usize];
            let mut o = base.clone();
            o.extend((sw.vary)(v));
            let (margins, verdict) = simulate(&o)?;
            Ok(Point {
                value: v,
                margins,
                verdict,
            })
        })
        .map_err(|e| e.to_string())?;
        out.push(pts.into_iter().collect::<Result<Vec<Point>, String>>()?);
    }
    Ok(out)
}

fn sweep_section(sw: &Sweep, curves: &[Vec<Point>], fig_dir: &Path) -> Result<String, String> {
    let mut md = String::new();
    let mut chatter = Vec::new();
    let mut miss = Vec::new();
    let mut y_max: f64 = 1.0;
    for (i, ((label, _, _), pts)) in sw.curves.iter().zip(curves).enumerate() {
        let color = colors::CYCLE[i % colors::CYCLE.len()];
        let xs = |f: &dyn Fn(&Point) -> f64| -> Vec<(f64, f64)> {
            pts.iter()
                .map(|p| ((sw.margin)(&p.margins), f(p)))
                .collect()
        };
        let c = xs(&|p| {
            let h = p
                .verdict
                .check(Criterion::Chatter)
                .map_or(0.0, |c| c.threshold);
            if h > 0.0 {
                p.verdict.measured(Criterion::Chatter) / h * p.verdict.criteria.max_chatter_fraction
            } else {
                0.0
            }
        });
        let s = xs(&|p| p.verdict.measured(Criterion::Saturation));
        for (_, v) in c.iter().chain(&s) {
            y_max = y_max.max(*v);
        }
        chatter.push(Line {
            label: format!("{label}: ΔV sign changes per step"),
            points: c,
            color,
            stroke: Stroke::Solid,
            width: 2,
        });
        chatter.push(Line {
            label: format!("{label}: saturated fraction"),
            points: s,
            color,
            stroke: Stroke::Dashed,
            width: 2,
        });
        miss.push(Line {
            label: label.clone(),
            points: xs(&|p| {
                if p.works() { 1.0 } else { 0.0 }
            }),
            color,
            stroke: Stroke::Solid,
            width: 2,
        });
    }
    let vline = |x: f64, label: &str, color, top: f64| Line {
        label: label.into(),
        points: vec![(x, 0.0), (x, top)],
        color,
        stroke: Stroke::Dotted,
        width: 2,
    };
    chatter.push(vline(sw.limit, "theoretical limit", colors::BLACK, y_max));
    chatter.push(vline(sw.safe, "safe value", colors::GREY, y_max));
    miss.push(vline(sw.limit, "theoretical limit", colors::BLACK, 1.0));
    miss.push(vline(sw.safe, "safe value", colors::GREY, 1.0));
    let name = format!("tuning-{}", sw.id);
    write_figure(
        &Figure {
            name: name.clone(),
            size: (1000, 850),
            panels: vec![
                Panel {
                    caption: crate::subscripted(&format!(
                        "{} swept: chatter and saturation",
                        sw.what
                    )),
                    x_label: crate::subscripted(sw.margin_name),
                    y_label: "fraction of control steps".into(),
                    lines: chatter,
                    hlines: vec![(0.3, "chatter threshold 0.3".into())],
                    invert_y: false,
                    equal_aspect: false,
                    x_range: None,
                    log_y: false,
                    legend: Legend::default(),
                },
                Panel {
                    caption: "the loop works (reached, no saturation, no chatter) = 1".into(),
                    x_label: crate::subscripted(sw.margin_name),
                    y_label: "works (0/1)".into(),
                    lines: miss,
                    hlines: vec![],
                    invert_y: false,
                    equal_aspect: false,
                    x_range: None,
                    log_y: false,
                    legend: Legend::default(),
                },
            ],
        },
        fig_dir,
    )?;
    let _ = writeln!(
        md,
        "\n### {}: {} swept\n\n![{}](figures/{name}.svg)\n\n*Top: ΔV sign changes per control step (solid) and saturated fraction (dashed) against the predicted {}; dotted: the theoretical limit {} and the safe value {}. Bottom: 1 where the run's verdict is clean.* ([PNG](figures/{name}.png))\n\n| curve | {} range | predicted limit | last working | first failing (from there on) | there: ρ_v, failed criteria |\n|---|---|---|---|---|---|",
        sw.margin_name, sw.what, sw.id, sw.margin_name, sw.limit, sw.safe, sw.what
    );
    for ((label, _, values), pts) in sw.curves.iter().zip(curves) {
        let (first, last, why) = match first_failure(pts) {
            Some(i) => (
                format!("{:.3}", (sw.margin)(&pts[i].margins)),
                if i > 0 {
                    format!("{:.3}", (sw.margin)(&pts[i - 1].margins))
                } else {
                    "none".into()
                },
                format!(
                    "{:.2}, {}",
                    pts[i].margins.rho_v.value,
                    pts[i].verdict.failed_names(", ")
                ),
            ),
            None => ("none in range".into(), "all".into(), "-".into()),
        };
        let _ = writeln!(
            md,
            "| {label} | {}–{} | {} | {last} | {first} | {why} |",
            tuning::round_down(values[0], 3),
            tuning::round_down(values[values.len() - 1], 3),
            sw.limit
        );
    }
    Ok(md)
}

/// One arm of the family: the overrides that make it and its draw.
#[derive(Debug, Clone)]
pub struct Arm {
    /// `--set` overrides.
    pub overrides: Vec<String>,
    /// Camera rate, Hz.
    pub frame_rate: f64,
}

/// The seeded family: masses and inertias × 0.05…20, link lengths 0.2–0.6 m, rotor
/// inertia 0–0.3 kg·m², friction × 0.1…10 (log-uniform where a scale), camera 15–120 Hz
/// (log-uniform).
pub fn arm(i: usize) -> Arm {
    let mut rng = sim::stream(SEED, i as u64);
    let mut log = |lo: f64, hi: f64| (rng.random_range(lo.ln()..hi.ln())).exp();
    let m1 = 5.0 * log(0.05, 20.0);
    let m2 = 3.2 * log(0.05, 20.0);
    let i1 = 0.045 * log(0.05, 20.0);
    let i2 = 0.035 * log(0.05, 20.0);
    let d1 = 1.8 * log(0.1, 10.0);
    let d2 = 1.2 * log(0.1, 10.0);
    let frame_rate = log(15.0, 120.0);
    let l1 = rng.random_range(0.2..0.6);
    let l2 = rng.random_range(0.2..0.6);
    let jm1 = rng.random_range(0.0..0.3);
    let jm2 = rng.random_range(0.0..0.3);
    let overrides = vec![
        format!("robot.m1={m1}"),
        format!("robot.m2={m2}"),
        format!("robot.i1={i1}"),
        format!("robot.i2={i2}"),
        format!("robot.d1={d1}"),
        format!("robot.d2={d2}"),
        format!("robot.l1={l1}"),
        format!("robot.l2={l2}"),
        format!("robot.lc1={}", 0.5 * l1),
        format!("robot.lc2={}", 0.5 * l2),
        format!("robot.jm1={jm1}"),
        format!("robot.jm2={jm2}"),
        format!("camera.frame_rate={frame_rate}"),
    ];
    Arm {
        overrides,
        frame_rate,
    }
}

/// The outcome of one arm.
#[derive(Debug, Clone)]
pub enum ArmResult {
    /// The scenario is invalid (target outside the sensor or the reach, …).
    Invalid(String),
    /// The amplifiers cannot move the arm along the task: required / available torque.
    Infeasible(f64),
    /// Both runs.
    Ran(Box<Ran>),
}

/// The two runs of a feasible arm.
#[derive(Debug, Clone)]
pub struct Ran {
    /// Margins with the paper's gains.
    before: tuning::Margins,
    /// Margins with the tuned gains.
    after: tuning::Margins,
    /// Verdict with the paper's gains.
    paper: Verdict,
    /// Verdict with the tuned gains.
    tuned: Verdict,
    /// Camera rate, Hz.
    frame_rate: f64,
}

/// The criteria of "the loop works" in this study: the verdict without `settled` and
/// `drift` (a run without steps fails `timing`, and so does not work either).
const WORKS: [Criterion; 5] = [
    Criterion::Reached,
    Criterion::Saturation,
    Criterion::Chatter,
    Criterion::Timing,
    Criterion::Finished,
];

fn works(v: &Verdict) -> bool {
    v.holds(&WORKS)
}

/// A ran arm: margins before and after, verdicts with the paper's and tuned gains, camera rate.
type Row<'a> = (
    &'a tuning::Margins,
    &'a tuning::Margins,
    &'a Verdict,
    &'a Verdict,
    f64,
);

/// Runs arm `i` with the paper's and the tuned gains.
pub fn family_member(i: usize) -> ArmResult {
    let a = arm(i);
    let (_, sc) = match scenario(&a.overrides) {
        Ok(x) => x,
        Err(e) => return ArmResult::Invalid(e),
    };
    let d = sc.design();
    let before = match tuning::margins(&d) {
        Ok(m) => m,
        Err(e) => return ArmResult::Invalid(e.to_string()),
    };
    if !before.feasibility.is_feasible() {
        return ArmResult::Infeasible(before.feasibility.ratio());
    }
    let gains = match tuning::tune(&d) {
        Ok(g) => g,
        Err(e) => return ArmResult::Invalid(e.to_string()),
    };
    let mut o = a.overrides.clone();
    o.extend(gains_overrides(&gains));
    let (_, tuned_sc) = match scenario(&o) {
        Ok(x) => x,
        Err(e) => return ArmResult::Invalid(e),
    };
    let after = match tuning::margins(&tuned_sc.design()) {
        Ok(m) => m,
        Err(e) => return ArmResult::Invalid(e.to_string()),
    };
    ArmResult::Ran(Box::new(Ran {
        before,
        after,
        paper: scenario::run(&sc, &mut ()).summary.verdict,
        tuned: scenario::run(&tuned_sc, &mut ()).summary.verdict,
        frame_rate: a.frame_rate,
    }))
}

fn pct(a: usize, b: usize) -> f64 {
    if b == 0 {
        0.0
    } else {
        100.0 * a as f64 / b as f64
    }
}

fn family_section(jobs: usize, fig_dir: &Path) -> Result<(String, f64), String> {
    let results: Vec<ArmResult> =
        study::engine::run_all(FAMILY as u64, jobs, |i| family_member(i as usize))
            .map_err(|e| e.to_string())?;
    let invalid = results
        .iter()
        .filter(|r| matches!(r, ArmResult::Invalid(_)))
        .count();
    let infeasible: Vec<f64> = results
        .iter()
        .filter_map(|r| match r {
            ArmResult::Infeasible(x) => Some(*x),
            _ => None,
        })
        .collect();
    let ran: Vec<Row> = results
        .iter()
        .filter_map(|r| match r {
            ArmResult::Ran(r) => Some((&r.before, &r.after, &r.paper, &r.tuned, r.frame_rate)),
            _ => None,
        })
        .collect();
    let n = ran.len();
    let paper_ok = ran.iter().filter(|r| works(r.2)).count();
    let tuned_ok = ran.iter().filter(|r| works(r.3)).count();
    let tuned_pass = ran.iter().filter(|r| r.3.pass).count();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## The family of arms\n\n{FAMILY} arms drawn with seed {SEED} (masses and inertias × 0.05…20 and friction × 0.1…10 of the paper's, log-uniform; link lengths 0.2–0.6 m with the centres of mass at mid-link; rotor inertias 0–0.3 kg·m²; camera 15–120 Hz log-uniform; the paper's amplifier, control period, gains and task). \
         {invalid} draws give an invalid scenario (the task leaves the sensor or the reach) and {} are infeasible: gravity and the path's peak torque exceed K_a V_max (`amca check` reports them, with the torque they need; median need {:.1} × the available torque). \
         The remaining **{n} feasible arms** each run twice, with the paper's gains and with the gains of `amca tune`:\n",
        infeasible.len(),
        median(&infeasible)
    );
    let _ = writeln!(
        md,
        "| gains | reached, no saturation, no chatter | share | full verdict passes |\n|---|---|---|---|\n| paper's | {paper_ok} / {n} | {:.1} % | {} |\n| tuned (`amca tune`) | {tuned_ok} / {n} | **{:.1} %** | {} ({:.1} %) |\n",
        pct(paper_ok, n),
        ran.iter().filter(|r| r.2.pass).count(),
        pct(tuned_ok, n),
        tuned_pass,
        pct(tuned_pass, n)
    );
    // Why the failures fail.
    let mut causes: std::collections::BTreeMap<&str, (usize, usize)> = Default::default();
    for r in &ran {
        for f in &r.2.failed {
            causes.entry(f.as_str()).or_default().0 += 1;
        }
        for f in &r.3.failed {
            causes.entry(f.as_str()).or_default().1 += 1;
        }
    }
    md += "| failed criterion | paper's gains | tuned gains |\n|---|---|---|\n";
    for (k, (a, b)) in &causes {
        let _ = writeln!(md, "| {k} | {a} | {b} |");
    }
    // Figure: the share that works, binned by camera rate and by ρ_h with the paper's gains.
    let binned = |key: &dyn Fn(&Row) -> f64, edges: &[f64], tuned: bool| -> Vec<(f64, f64)> {
        edges
            .windows(2)
            .filter_map(|w| {
                let inside: Vec<_> = ran
                    .iter()
                    .filter(|r| key(r) >= w[0] && key(r) < w[1])
                    .collect();
                if inside.is_empty() {
                    return None;
                }
                let ok = inside
                    .iter()
                    .filter(|r| works(if tuned { r.3 } else { r.2 }))
                    .count();
                Some((0.5 * (w[0] + w[1]), pct(ok, inside.len())))
            })
            .collect()
    };
    let rate_edges: Vec<f64> = (0..=8).map(|i| 15.0 * 8f64.powf(i as f64 / 8.0)).collect();
    let rho_edges: Vec<f64> = (0..=12).map(|i| -1.0 + 0.25 * i as f64).collect();
    let by_rate = |r: &Row| r.4;
    let by_rho = |r: &Row| r.0.rho_h.value.log10();
    let pair = |key: &dyn Fn(&Row) -> f64, edges: &[f64]| {
        vec![
            Line {
                label: "paper's gains".into(),
                points: binned(key, edges, false),
                color: colors::VERMILLION,
                stroke: Stroke::Dashed,
                width: 2,
            },
            Line {
                label: "tuned gains".into(),
                points: binned(key, edges, true),
                color: colors::BLUE,
                stroke: Stroke::Solid,
                width: 2,
            },
        ]
    };
    write_figure(
        &Figure {
            name: "tuning-family".into(),
            size: (1000, 850),
            panels: vec![
                Panel {
                    caption: "feasible arms whose run works, by camera rate".into(),
                    x_label: "camera rate (Hz), bin centre".into(),
                    y_label: "works (%)".into(),
                    lines: pair(&by_rate, &rate_edges),
                    hlines: vec![(95.0, "95 % goal".into())],
                    invert_y: false,
                    equal_aspect: false,
                    x_range: None,
                    log_y: false,
                    legend: Legend::Outside,
                },
                Panel {
                    caption: "feasible arms whose run works, by ρ_{h} of the paper's gains on them"
                        .into(),
                    x_label: "log10 ρ_{h} with the paper's gains, bin centre".into(),
                    y_label: "works (%)".into(),
                    lines: pair(&by_rho, &rho_edges),
                    hlines: vec![(95.0, "95 % goal".into())],
                    invert_y: false,
                    equal_aspect: false,
                    x_range: None,
                    log_y: false,
                    legend: Legend::Outside,
                },
            ],
        },
        fig_dir,
    )?;
    md += "\n![Family of arms](figures/tuning-family.svg)\n\n*Share of the feasible arms whose run works (reached, no saturation, no chatter), by camera rate (top) and by the ρ_h the paper's gains have on the arm (bottom; log10 ρ_h = 0.3 is the limit 2).* ([PNG](figures/tuning-family.png))\n";
    if tuned_ok < n {
        md += "\nThe tuned runs that still fail:\n\n| ρ_h | ρ_y | ρ_a | camera (Hz) | failed | final distance (px) | saturated |\n|---|---|---|---|---|---|---|\n";
        for r in ran.iter().filter(|r| !works(r.3)).take(20) {
            let _ = writeln!(
                md,
                "| {:.3} | {:.3} | {:.4} | {:.1} | {} | {:.3} | {:.1} % |",
                r.1.rho_h.value,
                r.1.rho_y.value,
                r.1.rho_a.value,
                r.4,
                r.3.failed_names(", "),
                r.3.measured(Criterion::Reached),
                100.0 * r.3.measured(Criterion::Saturation)
            );
        }
    }
    Ok((md, pct(tuned_ok, n)))
}

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// Runs the study into `out` (docs/tuning.md and docs/figures/tuning-*.{svg,png}).
pub fn run(out: &Path, jobs: usize) -> Result<Vec<PathBuf>, String> {
    let start = std::time::Instant::now();
    let fig_dir = out.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(|e| e.to_string())?;
    let mut md = String::from(DERIVATION);
    md += "\n# Validation (generated by `cargo xtask tuning`)\n\nEvery number below is computed by `xtask/src/tuning.rs`; rerun it to refresh this section.\n\n## The margins against simulation\n\nEach sweep varies one gain on the paper's task (10 s, the paper's arm unless stated) and runs the full simulation; the x axis is the margin `tuning::margins` predicts for that scenario, so a margin is right when the runs stop working where it crosses its limit.\n";
    for (i, sw) in sweeps().iter().enumerate() {
        println!("[{}/5] sweep {}", i + 1, sw.what);
        let curves = run_sweep(jobs, sw)?;
        md += &sweep_section(sw, &curves, &fig_dir)?;
    }
    println!("[5/5] family of {FAMILY} arms × 2 gain sets");
    let (family, share) = family_section(jobs, &fig_dir)?;
    md += &family;
    let _ = writeln!(
        md,
        "\nGoal of issue 18: ≥ 95 % of the feasible arms with tuned gains — measured **{share:.1} %**.\n\n(Study wall time {:.0} s on {} threads.)",
        start.elapsed().as_secs_f64(),
        study::engine::threads(jobs)
    );
    let path = out.join("tuning.md");
    records::write_atomic(&path, md.as_bytes()).map_err(|e| e.to_string())?;
    Ok(vec![path])
}
