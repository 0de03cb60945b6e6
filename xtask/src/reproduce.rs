//! `cargo xtask reproduce`: rerun the paper's simulation study, redraw figures 2–9 from the
//! recorded runs and check each of the paper's claims with a number.

use crate::write_figure;
use figures::{Figure, RunSeries, overview, paper_figures};
use scenario::Scenario;
use sim::{CsvRecorder, Series, StepRecord, Summary};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of the task.
#[derive(Debug, Clone)]
pub struct Options {
    /// Where the report, the figures (under `figures/`) and the runs go.
    pub out: PathBuf,
    /// The report's file name (`report.md`, or `reproduction.md` for the docs).
    pub report_name: String,
    /// Also write each run's `run.csv` and `summary.json` (under `runs/`).
    pub write_runs: bool,
    /// Print progress lines.
    pub verbose: bool,
}

impl Options {
    /// Defaults for a folder: `report.md`, runs written.
    pub fn new(out: PathBuf) -> Self {
        Self {
            out,
            report_name: "report.md".into(),
            write_runs: true,
            verbose: false,
        }
    }
}

/// One checked claim of the paper.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// Short identifier (C1 …).
    pub id: &'static str,
    /// The paper's words.
    pub claim: &'static str,
    /// What is measured.
    pub measure: String,
    /// The number.
    pub value: f64,
    /// Unit of the number.
    pub unit: &'static str,
    /// The threshold, as text (`< 1`).
    pub threshold: String,
    /// Whether it holds.
    pub pass: bool,
}

/// A run of one scenario with its full series.
pub struct Run {
    /// Short name (`paper`, `ideal-camera`).
    pub name: &'static str,
    /// Scenario file, relative to the workspace.
    pub file: &'static str,
    /// The scenario.
    pub scenario: Scenario,
    /// The scenario file resolved (every default filled in), for the parameter table.
    pub resolved: scenario::ScenarioFile,
    /// Every control step.
    pub rows: Vec<StepRecord>,
    /// Its figures of merit.
    pub summary: Summary,
}

/// What the task produced.
pub struct Reproduction {
    /// The two runs.
    pub runs: Vec<Run>,
    /// The claims, checked.
    pub claims: Vec<Claim>,
    /// Files written, relative to the output folder.
    pub files: Vec<PathBuf>,
}

/// The figures `reproduce` draws (file stems), each as SVG and PNG under `figures/`.
pub const FIGURES: [&str; 9] = [
    "fig2-y1",
    "fig3-y2",
    "fig4-error-y1",
    "fig5-error-y2",
    "fig6-voltage-v1",
    "fig7-voltage-v2",
    "fig8-parameters",
    "fig9-image-path",
    "fig0-overview",
];

/// The scenario files `reproduce` runs (relative to the workspace root) and their names.
pub const SCENARIOS: [(&str, &str); 2] = [
    ("paper", "scenarios/paper.toml"),
    ("ideal-camera", "scenarios/ideal-camera.toml"),
];

/// The workspace root (xtask lives one level below it).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

fn run_scenario(name: &'static str, file: &'static str, opts: &Options) -> Result<Run, String> {
    let path = workspace_root().join(file);
    let (resolved, scenario) =
        Scenario::load_file(&path, &[]).map_err(|e| format!("{file}: {e}"))?;
    let mut series = Series::new(1, scenario.steps() as usize);
    let outcome = scenario::run(&scenario, &mut series);
    if let Some(e) = outcome.error {
        return Err(format!("{file}: the simulation failed: {e}"));
    }
    if opts.verbose {
        println!(
            "  ran {file}: {} steps ({:.1} s simulated) in {:.1} ms",
            outcome.summary.steps,
            outcome.summary.simulated_time,
            outcome.summary.wall_time * 1e3
        );
    }
    Ok(Run {
        name,
        file,
        scenario,
        resolved,
        rows: series.rows,
        summary: outcome.summary,
    })
}

/// The run as the figure module reads it.
pub fn run_series(run: &Run, label: &str) -> RunSeries {
    let col = |f: &dyn Fn(&StepRecord) -> f64| run.rows.iter().map(f).collect::<Vec<_>>();
    let n_theta = run.rows.first().map_or(0, |r| r.theta().len());
    RunSeries {
        label: label.into(),
        t: col(&|r| r.t),
        y: [col(&|r| r.y_true[0]), col(&|r| r.y_true[1])],
        y_d: [col(&|r| r.y_d[0]), col(&|r| r.y_d[1])],
        e: [col(&|r| r.e[0]), col(&|r| r.e[1])],
        u: [col(&|r| r.u[0]), col(&|r| r.u[1])],
        theta_hat: (0..n_theta).map(|j| col(&|r| r.theta()[j])).collect(),
        true_theta: run.summary.true_theta.clone(),
        v_max: run.scenario.v_max(),
        duration: run.summary.simulated_time,
    }
}

/// Figures 2–9 (the figure module's paper set for the two runs) and the README overview.
fn figures(paper: &Run, ideal: &Run) -> Vec<Figure> {
    let p = run_series(paper, "33 Hz camera");
    let i = run_series(ideal, "ideal camera (1 kHz)");
    let mut figs = paper_figures(&[p.clone(), i]);
    figs.push(overview(
        &p,
        "fig0-overview",
        "AMCA on the reference task: y follows y_{d} (33 Hz camera)",
    ));
    figs
}

fn max_abs(rows: &[StepRecord], f: impl Fn(&StepRecord) -> f64) -> f64 {
    rows.iter().map(|r| f(r).abs()).fold(0.0, f64::max)
}

/// Mean |V(t_k) − V(t_{k−1})| over the run, both axes, V: the voltage ripple.
fn ripple(rows: &[StepRecord]) -> f64 {
    let n = rows.len().saturating_sub(1).max(1) as f64;
    rows.windows(2)
        .map(|w| (w[1].u[0] - w[0].u[0]).abs() + (w[1].u[1] - w[0].u[1]).abs())
        .sum::<f64>()
        / n
}

/// Checks the paper's claims on the two runs; every number comes from the recorded series
/// (or the summary computed from the same series).
pub fn claims(paper: &Run, ideal: &Run) -> Vec<Claim> {
    let s = &paper.summary;
    let si = &ideal.summary;
    let duration = s.simulated_time;
    let last_second: Vec<StepRecord> = paper
        .rows
        .iter()
        .filter(|r| r.t >= duration - 1.0 - 1e-9)
        .cloned()
        .collect();
    let tail = max_abs(&last_second, |r| r.e[0]).max(max_abs(&last_second, |r| r.e[1]));
    let peak = s.max_abs_error[0].max(s.max_abs_error[1]);
    let v_max = paper.scenario.v_max();
    let theta_inf = s.true_theta.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let theta_hat_peak = paper
        .rows
        .iter()
        .flat_map(|r| r.theta().iter().map(|v| v.abs()).collect::<Vec<_>>())
        .fold(0.0, f64::max);
    let fin = |x: &Summary| x.final_abs_error[0].max(x.final_abs_error[1]);
    let vpk = |x: &Summary| x.max_abs_volts[0].max(x.max_abs_volts[1]);
    let rms_ratio = s.rms_error / si.rms_error;
    let ripple_ratio = ripple(&paper.rows) / ripple(&ideal.rows);
    let mut c = vec![
        Claim {
            id: "C1",
            claim: "the final position is reached (33 Hz camera)",
            measure: "final max_i |Δy_i| at t = 10 s".into(),
            value: fin(s),
            unit: "px",
            threshold: "< 1".into(),
            pass: fin(s) < 1.0,
        },
        Claim {
            id: "C1'",
            claim: "the final position is reached (ideal camera)",
            measure: "final max_i |Δy_i| at t = 10 s".into(),
            value: fin(si),
            unit: "px",
            threshold: "< 1".into(),
            pass: fin(si) < 1.0,
        },
        Claim {
            id: "C2",
            claim: "the tracking errors stay bounded",
            measure: "max over the run of max_i |Δy_i|".into(),
            value: peak,
            unit: "px",
            threshold: "< 5 (ours)".into(),
            pass: peak < 5.0,
        },
        Claim {
            id: "C3",
            claim: "the tracking errors tend to zero",
            measure: "max |Δy_i| over the last second, as a fraction of the run's peak".into(),
            value: tail / peak,
            unit: "",
            threshold: "< 0.5, and the tail < 1 px".into(),
            pass: tail / peak < 0.5 && tail < 1.0,
        },
        Claim {
            id: "C4",
            claim: "the output voltage behaves well, without saturation (33 Hz camera)",
            measure: format!(
                "max |V_i| (V_max = {v_max} V); time saturated {:.2} %",
                100.0 * s.saturated_fraction
            ),
            value: vpk(s),
            unit: "V",
            threshold: format!("< {v_max}, 0 % saturated"),
            pass: vpk(s) < v_max && s.saturated_fraction == 0.0,
        },
        Claim {
            id: "C4'",
            claim: "no saturation (ideal camera)",
            measure: format!(
                "max |V_i|; time saturated {:.2} %",
                100.0 * si.saturated_fraction
            ),
            value: vpk(si),
            unit: "V",
            threshold: format!("< {v_max}, 0 % saturated"),
            pass: vpk(si) < v_max && si.saturated_fraction == 0.0,
        },
        Claim {
            id: "C5",
            claim: "the parameter estimates stay bounded",
            measure: "max over the run of ‖θ̂‖∞, relative to ‖θ‖∞".into(),
            value: theta_hat_peak / theta_inf,
            unit: "",
            threshold: "< 2 (ours)".into(),
            pass: theta_hat_peak.is_finite() && theta_hat_peak / theta_inf < 2.0,
        },
        Claim {
            id: "C6",
            claim: "the 33 Hz camera and the discretisation limit the achievable tracking",
            measure: "RMS ‖Δy‖, 33 Hz over ideal camera".into(),
            value: rms_ratio,
            unit: "×",
            threshold: "> 1".into(),
            pass: rms_ratio > 1.0,
        },
        Claim {
            id: "C6'",
            claim: "… and make the voltage ripple",
            measure: "mean |V(t_k) − V(t_{k−1})|, 33 Hz over ideal camera".into(),
            value: ripple_ratio,
            unit: "×",
            threshold: "> 1".into(),
            pass: ripple_ratio > 1.0,
        },
    ];
    c.shrink_to_fit();
    c
}

fn fmt_value(v: f64) -> String {
    if v.abs() >= 100.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.4}")
    }
}

/// The claims as a Markdown table.
pub fn claims_table(claims: &[Claim]) -> String {
    let mut t = String::from(
        "| | claim (paper) | measured | value | threshold | result |\n|---|---|---|---|---|---|\n",
    );
    for c in claims {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} {} | {} | **{}** |",
            c.id,
            c.claim.replace('|', "\\|"),
            c.measure.replace('|', "\\|"),
            fmt_value(c.value),
            c.unit,
            c.threshold,
            if c.pass { "PASS" } else { "FAIL" }
        );
    }
    t
}

fn summary_rows(runs: &[Run]) -> String {
    let mut t = String::from("| figure of merit | ");
    t += &runs
        .iter()
        .map(|r| format!("`{}`", r.file))
        .collect::<Vec<_>>()
        .join(" | ");
    t += " |\n|---|";
    t += &"---|".repeat(runs.len());
    t.push('\n');
    let pair = |v: [f64; 2]| format!("{:.4} / {:.4}", v[0], v[1]);
    type Row<'a> = (&'a str, Box<dyn Fn(&Summary) -> String>);
    let rows: Vec<Row> = vec![
        (
            "max \\|Δy\\| (px), axis 1 / 2",
            Box::new(move |s| pair(s.max_abs_error)),
        ),
        (
            "max \\|Δy\\| for t ≥ t_f (px)",
            Box::new(move |s| pair(s.max_abs_error_after_tf)),
        ),
        (
            "final \\|Δy\\| (px)",
            Box::new(move |s| pair(s.final_abs_error)),
        ),
        (
            "final \\|y − y_f\\| (px)",
            Box::new(move |s| pair(s.final_position_error)),
        ),
        ("RMS ‖Δy‖ (px)", Box::new(|s| format!("{:.4}", s.rms_error))),
        (
            "settling time (s)",
            Box::new(|s| {
                s.verdict
                    .settling_time
                    .map_or("never".into(), |t| format!("{t:.3}"))
            }),
        ),
        (
            "max \\|V\\| (V), axis 1 / 2",
            Box::new(move |s| pair(s.max_abs_volts)),
        ),
        (
            "time saturated",
            Box::new(|s| format!("{:.2} %", 100.0 * s.saturated_fraction)),
        ),
    ];
    for (name, f) in rows {
        let _ = writeln!(
            t,
            "| {name} | {} |",
            runs.iter()
                .map(|r| f(&r.summary))
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
    t
}

fn parameters_table(f: &scenario::ScenarioFile, sc: &Scenario) -> String {
    let g = &f.gains;
    let r = &f.robot.params;
    let mut t = String::from("| symbol | value | source |\n|---|---|---|\n");
    let rows: Vec<(String, String, &str)> = vec![
        ("k".into(), format!("{}", g.k), "paper"),
        ("K_γ".into(), format!("{} I", g.k_gamma[0]), "paper"),
        ("Λ_y".into(), format!("{} I", g.lambda_y[0]), "paper"),
        (
            "Γ".into(),
            format!("{} I", g.gamma),
            "paper (read from the scan's \"A, = 30I\")",
        ),
        ("K_p".into(), format!("{} I", g.k_p[0]), "paper"),
        ("K_β".into(), format!("{} I", g.k_beta[0]), "paper"),
        ("α".into(), format!("{} px/m", f.camera.alpha), "paper"),
        ("λ".into(), format!("{} m", f.camera.lambda), "paper"),
        (
            "camera rate".into(),
            format!("{} Hz", f.camera.frame_rate),
            "paper",
        ),
        (
            "l1, l2".into(),
            format!("{}, {} m", r.l1, r.l2),
            "ours (A465 kinematics)",
        ),
        (
            "lc1, lc2".into(),
            format!("{}, {} m", r.lc1, r.lc2),
            "ours (assumed)",
        ),
        (
            "m1, m2".into(),
            format!("{}, {} kg", r.m1, r.m2),
            "ours (assumed)",
        ),
        (
            "I1, I2".into(),
            format!("{}, {} kg·m²", r.i1, r.i2),
            "ours (assumed)",
        ),
        (
            "Jm1, Jm2".into(),
            format!("{}, {} kg·m²", r.jm1, r.jm2),
            "ours (assumed)",
        ),
        (
            "d1, d2".into(),
            format!("{}, {} N·m·s/rad", r.d1, r.d2),
            "ours (assumed)",
        ),
        (
            "K_a, V_max".into(),
            format!(
                "diag({}, {}) N·m/V, {} V",
                f.amplifier.k_a[0], f.amplifier.k_a[1], f.amplifier.v_max
            ),
            "ours (assumed)",
        ),
        (
            "Z, φ".into(),
            format!("{} m, {} rad", f.camera.z, f.camera.phi),
            "ours",
        ),
        (
            "O_C".into(),
            format!(
                "({}, {}) m",
                f.camera.optical_center[0], f.camera.optical_center[1]
            ),
            "ours",
        ),
        (
            "(u0, v0), sensor".into(),
            format!(
                "({}, {}) px, {}×{}",
                f.camera.principal_point[0],
                f.camera.principal_point[1],
                f.camera.resolution[0],
                f.camera.resolution[1]
            ),
            "ours",
        ),
        (
            "q(0), θ̂(0)".into(),
            format!("({}, {}) rad, 0", f.task.q0[0], f.task.q0[1]),
            "ours",
        ),
        (
            "y_f − y(0), t_f".into(),
            format!(
                "({}, {}) px, {} s",
                sc.target()[0] - sc.y0()[0],
                sc.target()[1] - sc.y0()[1],
                f.task.t_f
            ),
            "ours",
        ),
        (
            "h, plant".into(),
            format!(
                "{} s, RK4 × {}",
                f.rates.control_period, f.rates.plant_substeps
            ),
            "ours",
        ),
    ];
    for (s, v, src) in rows {
        let _ = writeln!(t, "| {s} | {v} | {src} |");
    }
    t
}

fn report(rep: &Reproduction, opts: &Options) -> String {
    let (paper, ideal) = (&rep.runs[0], &rep.runs[1]);
    let all_pass = rep.claims.iter().all(|c| c.pass);
    let fig = |name: &str, caption: &str| {
        format!("![{caption}](figures/{name}.svg)\n\n*{caption}* ([PNG](figures/{name}.png))\n\n")
    };
    let mut md = String::new();
    md += "# Reproduction of \"AMCA Adaptive Control for 2D Visual Servoing\"\n\n";
    md += &format!(
        "Generated by `cargo xtask reproduce{}` from `{}` and `{}`; every figure and number below is computed from those recorded runs. \
         Rerun the command to regenerate this file; it is deterministic.\n\n",
        if opts.report_name == "reproduction.md" {
            " --docs"
        } else {
            ""
        },
        paper.file,
        ideal.file
    );
    md += &format!(
        "**Result: {} of {} claims pass.**\n\n",
        rep.claims.iter().filter(|c| c.pass).count(),
        rep.claims.len()
    );
    md += "## The experiment\n\n";
    md += "The CRS A465's joints 2–3 as a planar arm in a vertical plane, seen by a fixed camera whose optical axis is perpendicular \
           to the plane. The arm starts at rest at q(0) with θ̂(0) = 0 (nothing known about its dynamics) and must move the \
           target in the image by (−50, +80) px along a quintic path in t_f = 3 s, then hold it; 10 s are simulated. The law runs \
           at 1 kHz; the camera delivers a frame every 1/33 s, held in between (`ideal-camera` samples at 1 kHz instead). \
           The camera model of the controller is exact here (robustness to calibration errors is a separate study).\n\n";
    md += "The paper publishes the gains and the camera constants but not the robot's dynamic parameters: the masses, inertias, friction \
           and amplifier gains below are **our assumptions** (spec section 3.2), so our curves can match the paper's in shape and \
           in the claims, not in every number.\n\n";
    md += &parameters_table(&paper.resolved, &paper.scenario);
    md += "\n## The paper's claims, checked\n\n";
    md += &claims_table(&rep.claims);
    md += &format!(
        "\nThresholds marked *ours* give a number to a qualitative claim (\"bounded\"). {}\n\n",
        if all_pass {
            "All claims hold."
        } else {
            "**Some claims fail; see the table.**"
        }
    );
    md += "## Figures\n\n";
    md += &fig(
        "fig2-y1",
        "Fig. 2: y1 actual (solid) and desired (dashed) against time",
    );
    md += &fig(
        "fig3-y2",
        "Fig. 3: y2 actual (solid) and desired (dashed) against time",
    );
    md += &fig("fig4-error-y1", "Fig. 4: tracking error Δy1 against time");
    md += &fig("fig5-error-y2", "Fig. 5: tracking error Δy2 against time");
    md += &fig(
        "fig6-voltage-v1",
        "Fig. 6: output voltage V1 with the ±V_max limits",
    );
    md += &fig(
        "fig7-voltage-v2",
        "Fig. 7: output voltage V2 with the ±V_max limits",
    );
    md += &fig(
        "fig8-parameters",
        "Fig. 8: parameter estimates θ̂ (solid) and the true θ (dotted)",
    );
    md += &fig(
        "fig9-image-path",
        "Fig. 9: path of the target in the image, v axis downwards as on a screen",
    );
    md += "## Figures of merit\n\n";
    md += &summary_rows(&rep.runs);
    md += "\n## Where this differs from the paper, and why\n\n";
    md += &format!(
        "- **Robot parameters are assumed.** The paper's A465 model is unpublished; with our values the arm needs up to {:.1} V \
           of the 10 V available, so \"no saturation\" is a property of this parameter set as much as of the law.\n",
        paper.summary.max_abs_volts[0].max(paper.summary.max_abs_volts[1])
    );
    md += &format!(
        "- **θ̂ does not converge to θ.** The task is a single point-to-point move: the regressor is not persistently exciting, \
           so the adaptive law only needs (and only finds) parameters that produce the right torque along this path. θ̂5, the \
           shoulder's gravity term, moves most and is still rising at t = 10 s ({:.2} of {:.2} N·m); the rest of the gravity torque \
           comes from the second-order sliding term, since s_y = s1 + K_γ σ and σ integrates sign(s1). The paper claims \
           boundedness of θ̂, not convergence, and that is what C5 checks.\n",
        paper.summary.final_theta_hat[4], paper.summary.true_theta[4]
    );
    md += &format!(
        "- **The 33 Hz camera makes the voltage ripple.** Between frames Δy is held while the encoders keep updating ẏ, so the command \
           steps at every frame; the mean step-to-step change of V is {:.1}× that of the ideal camera, and the RMS tracking error {:.2}×. \
           This is the effect the paper names (\"the discretisation … makes the sampling rate too large to tune the control \
           parameters better\").\n",
        claim_value(&rep.claims, "C6'"),
        claim_value(&rep.claims, "C6")
    );
    let coupled = workspace_root().join(paper.file);
    let continuous = Scenario::load(&coupled, &["rates.integrator=coupled-rk4".into()])
        .ok()
        .map(|sc| scenario::run(&sc, &mut ()).summary);
    if let Some(c) = continuous {
        md += &format!(
            "- **Part of the ripple is the 1 kHz law, not the camera.** Integrating plant and controller state together with the law \
               re-evaluated at every RK4 stage (`rates.integrator = \"coupled-rk4\"`, the continuous-time controller of the paper's analysis, \
               same 33 Hz camera) lowers the peak voltages from {:.2} / {:.2} V to {:.2} / {:.2} V, with the same final error ({:.4} / {:.4} px): \
               the encoder-velocity feedback at K_p = 7 is close to the stability limit of a 1 ms hold (see docs/robustness.md).\n",
            paper.summary.max_abs_volts[0],
            paper.summary.max_abs_volts[1],
            c.max_abs_volts[0],
            c.max_abs_volts[1],
            c.final_abs_error[0],
            c.final_abs_error[1]
        );
    }
    md += "- **Discrete-time law.** The law is evaluated at 1 kHz with σ and θ̂ advanced by explicit Euler, and the discontinuous \
           sign(s1) of (15) is kept as the paper writes it; the plant is integrated by RK4 under the held command (spec 2.2).\n";
    md
}

fn claim_value(claims: &[Claim], id: &str) -> f64 {
    claims
        .iter()
        .find(|c| c.id == id)
        .map_or(f64::NAN, |c| c.value)
}

/// Runs the reproduction: both scenarios, the figures, the report.
pub fn reproduce(opts: &Options) -> Result<Reproduction, String> {
    let out = &opts.out;
    let figdir = out.join("figures");
    std::fs::create_dir_all(&figdir)
        .map_err(|e| format!("cannot create {}: {e}", figdir.display()))?;
    if opts.verbose {
        println!("[1/4] running the scenarios");
    }
    let mut runs = Vec::new();
    for (name, file) in SCENARIOS {
        runs.push(run_scenario(name, file, opts)?);
    }
    let mut files = Vec::new();
    if opts.write_runs {
        if opts.verbose {
            println!("[2/4] writing runs/<name>/run.csv and summary.json");
        }
        for r in &runs {
            let dir = out.join("runs").join(r.name);
            // as `amca run` writes a folder: locked, committed together, complete.json last
            let folder = records::OutputDir::lock(&dir).map_err(|e| e.to_string())?;
            let mut rec = CsvRecorder::new(Vec::new(), r.scenario.n_theta(), 1);
            for row in &r.rows {
                sim::Recorder::record(&mut rec, row).map_err(|e| e.to_string())?;
            }
            let bytes = rec.finish().map_err(|e| e.to_string())?;
            let json = serde_json::to_string_pretty(&r.summary).map_err(|e| e.to_string())?;
            let staged = vec![
                folder
                    .create_with("run.csv", &bytes)
                    .map_err(|e| e.to_string())?,
                folder
                    .create_with("summary.json", format!("{json}\n").as_bytes())
                    .map_err(|e| e.to_string())?,
            ];
            folder.commit(staged).map_err(|e| e.to_string())?;
            files.push(PathBuf::from("runs").join(r.name).join("run.csv"));
            files.push(PathBuf::from("runs").join(r.name).join("summary.json"));
        }
    } else if opts.verbose {
        println!("[2/4] (runs not written)");
    }
    if opts.verbose {
        println!(
            "[3/4] drawing figures 2–9 (SVG and PNG) into {}",
            figdir.display()
        );
    }
    for fig in figures(&runs[0], &runs[1]) {
        write_figure(&fig, &figdir)?;
        files.push(PathBuf::from("figures").join(format!("{}.svg", fig.name)));
        files.push(PathBuf::from("figures").join(format!("{}.png", fig.name)));
    }
    let claims = claims(&runs[0], &runs[1]);
    let mut rep = Reproduction {
        runs,
        claims,
        files,
    };
    if opts.verbose {
        println!("[4/4] writing {}", out.join(&opts.report_name).display());
    }
    let md = report(&rep, opts);
    records::write_atomic(&out.join(&opts.report_name), md.as_bytes())
        .map_err(|e| e.to_string())?;
    rep.files.push(PathBuf::from(&opts.report_name));
    Ok(rep)
}
