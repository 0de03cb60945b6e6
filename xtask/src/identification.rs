//! `cargo xtask identification`: docs/identification.md — the way from a log of your arm to
//! a tuned scenario, and a study of how well `amca identify` and `amca calibrate` do on
//! seeded noisy runs of the paper task (the numbers of issue #22's targets).

use crate::write_figure;
use figures::{Figure, Legend, Line, Panel, Stroke, colors};
use identify::camera::{CameraOptions, FramePairs};
use identify::{Log, Options, Refinement};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Encoder counts per turn of the study's logs.
const COUNTS_PER_TURN: f64 = 262_144.0;
/// Pixel noise of the study's runs, px (σ).
const PIXEL_SIGMA: f64 = 0.1;

/// The identification methods the study compares: least squares and its refinements.
const METHODS: [Refinement; 3] = [
    Refinement::None,
    Refinement::InstrumentalVariables,
    Refinement::OutputError,
];

/// What the study calls each method.
fn method_name(m: Refinement) -> &'static str {
    match m {
        Refinement::None => "least squares",
        Refinement::InstrumentalVariables => "instrumental variables",
        Refinement::OutputError => "output error",
    }
}

/// A path the arm's logs follow: the scenario file and the overrides that make it.
struct StudyPath {
    /// Its name in tables and file names.
    name: &'static str,
    /// What it is, as the page says it.
    what: &'static str,
    /// The scenario, from the workspace root.
    scenario: &'static str,
    /// Overrides on top of it (beyond the seed and the noise).
    overrides: &'static [&'static str],
    /// `Some(duration)`: the scenario's path replaced by `amca excite`'s design for
    /// `duration` s (default options), as a user would run it.
    excite: Option<f64>,
    /// Seed k runs arm k of the tuning study's family (`tuning::arm`) with its tuned gains
    /// (`amca tune`) instead of the scenario's arm; an arm that cannot be tuned or excited
    /// is skipped and counted.
    family: bool,
}

/// Arms of the tuning family per seed (`--seeds 200`: the tuning study's 600 arms).
const FAMILY_ARMS_PER_SEED: usize = 3;

/// The paths of the study; each is identified from the same seeds by every method.
const PATHS: [StudyPath; 3] = [
    StudyPath {
        name: "quintic",
        what: "`scenarios/paper.toml` (10 s, the quintic move)",
        scenario: "scenarios/paper.toml",
        overrides: &[],
        excite: None,
        family: false,
    },
    StudyPath {
        name: "excite",
        what: "`amca excite scenarios/paper.toml --duration 60` (60 s of the designed Fourier path, default options)",
        scenario: "scenarios/paper.toml",
        overrides: &[],
        excite: Some(60.0),
        family: false,
    },
    StudyPath {
        name: "family",
        what: "arms of the tuning family (`cargo xtask tuning`'s: masses and inertias × 0.05…20, \
               lengths 0.2–0.6 m, camera 15–120 Hz), seed k arm k, each with its `amca tune` \
               gains and its own `amca excite --duration 60` path",
        scenario: "scenarios/paper.toml",
        overrides: &[],
        excite: Some(60.0),
        family: true,
    },
];

/// The scenario text a study path runs: the file (with `overrides`), or `excite`'s design
/// from it.
fn path_text(text: &str, path: &StudyPath, overrides: &[String]) -> Result<String, String> {
    let Some(duration) = path.excite else {
        return Ok(text.to_string());
    };
    let file =
        scenario::ScenarioFile::from_toml_with(text, overrides).map_err(|e| e.to_string())?;
    let opts = scenario::excite::ExciteOptions {
        duration,
        ..Default::default()
    };
    let e = scenario::excite::excite(&file, &opts).map_err(|e| format!("{}: {e}", path.name))?;
    if !path.family {
        eprintln!("identification: {}: {}", path.name, e.summary(duration));
    }
    Ok(e.scenario_text(path.scenario, duration))
}

/// Arm `k` of the tuning family with its tuned gains, as overrides of the reference task
/// (the arm is tuned on the quintic task, as `amca tune` does).
fn family_overrides(k: usize) -> Result<Vec<String>, String> {
    let mut o = crate::tuning::arm(k).overrides;
    let (_, sc) = crate::tuning::scenario(&o)?;
    let d = sc.design();
    let m = tuning::margins(&d).map_err(|e| e.to_string())?;
    if !m.feasibility.is_feasible() {
        return Err(format!(
            "infeasible: the amplifiers cannot move the arm along the task (required / available torque {:.2})",
            m.feasibility.ratio()
        ));
    }
    let gains = tuning::tune(&d).map_err(|e| format!("not tunable: {e}"))?;
    o.extend(crate::tuning::gains_overrides(&gains));
    Ok(o)
}

/// Seed `k` of a path: its scenario text, then `one`.
fn seed_result(base: &str, excited: &str, path: &StudyPath, k: usize) -> Result<Seed, String> {
    if !path.family {
        return one(excited, path, k);
    }
    let o = family_overrides(k)?;
    let text =
        path_text(base, path, &o).map_err(|e| format!("no excitation within the limits ({e})"))?;
    one(&text, path, k).map_err(|e| format!("not identified ({e})"))
}

/// `seed_result` over the seeds, on every core (each seed is independent; the order is
/// kept).
fn all_seeds(
    base: &str,
    excited: &str,
    path: &StudyPath,
    seeds: usize,
) -> Vec<Result<Seed, String>> {
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(seeds.max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut slots: Vec<Option<Result<Seed, String>>> = (0..seeds).map(|_| None).collect();
    let got = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    if k >= seeds {
                        break;
                    }
                    let r = seed_result(base, excited, path, k);
                    got.lock().unwrap_or_else(|e| e.into_inner()).push((k, r));
                    let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                    if n.is_multiple_of(20) || n == seeds {
                        eprintln!("identification: {}: {n}/{seeds} seeds", path.name);
                    }
                }
            });
        }
    });
    for (k, r) in got.into_inner().unwrap_or_else(|e| e.into_inner()) {
        slots[k] = Some(r);
    }
    slots
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err("a seed was not run".into())))
        .collect()
}

/// One seed's results.
struct Seed {
    /// |θ̂_i − θ_i| / |θ_i| of the identified θ, per method (in the order of [`METHODS`]).
    theta_rel: [Vec<f64>; 3],
    /// Iterations of each method (0 for least squares).
    iterations: [usize; 3],
    /// Whether each method converged (least squares always).
    converged: [bool; 3],
    /// The same of the adaptive θ̂ at the end of the run.
    adaptive_rel: Vec<f64>,
    condition: f64,
    alpha_lambda_rel: f64,
    phi_deg: f64,
    optical_center_mm: f64,
}

fn quantile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let k = ((v.len() - 1) as f64 * p).round() as usize;
    v[k]
}

fn one(text: &str, path: &StudyPath, seed: usize) -> Result<Seed, String> {
    let resolution = 2.0 * std::f64::consts::PI / COUNTS_PER_TURN;
    let mut overrides = vec![
        format!("seed={seed}"),
        format!("noise.pixel_sigma={PIXEL_SIGMA}"),
        format!("noise.encoder_resolution={resolution}"),
    ];
    overrides.extend(path.overrides.iter().map(|s| s.to_string()));
    let sc = scenario::Scenario::from_toml_with(text, &overrides).map_err(|e| e.to_string())?;
    let mut series = sim::Series::new(1, sc.steps() as usize);
    let outcome = scenario::run(&sc, &mut series);
    if let Some(e) = outcome.error {
        return Err(format!("{} seed {seed}: {e}", path.name));
    }
    let rows = &series.rows;
    // The log as the arm's own encoders would give it.
    let enc = |v: f64| (v / resolution).round() * resolution;
    let log = Log {
        name: format!("{} seed {seed}", path.name),
        t: rows.iter().map(|r| r.t).collect(),
        q: [0, 1].map(|i| rows.iter().map(|r| enc(r.q[i])).collect()),
        u: [0, 1].map(|i| rows.iter().map(|r| r.u[i]).collect()),
        step: sc.period(),
        theta_end: None,
    };
    let truth = sc.theta();
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    let mut theta_rel: [Vec<f64>; 3] = Default::default();
    let mut iterations = [0; 3];
    let mut converged = [true; 3];
    let mut condition = f64::NAN;
    for (m, method) in METHODS.iter().enumerate() {
        let opts = Options {
            k_a: sc.controller_config().k_a_hat,
            refine: *method,
            ..Options::default()
        };
        let got = identify::identify(std::slice::from_ref(&log), &opts)
            .map_err(|e| format!("{}: {e}", log.name))?;
        if let Some(r) = &got.refinement {
            iterations[m] = r.iterations;
            converged[m] = r.converged;
        }
        theta_rel[m] = (0..8).map(|j| rel(got.theta[j], truth[j])).collect();
        condition = got.condition_number;
    }
    let last = rows.last().ok_or("no rows")?;
    let adaptive_rel = (0..8)
        .map(|j| rel(last.theta_hat.as_slice()[j], truth[j]))
        .collect();
    // The camera from the same log's frames.
    let lag = sc.latency_frames() as usize;
    let frames: Vec<usize> = (0..rows.len()).filter(|&k| rows[k].new_frame).collect();
    let mut pairs = FramePairs {
        name: log.name.clone(),
        q: Vec::new(),
        y: Vec::new(),
    };
    for j in lag..frames.len() {
        let r = &rows[frames[j - lag]];
        pairs.q.push([enc(r.q[0]), enc(r.q[1])]);
        pairs.y.push(rows[frames[j]].y);
    }
    let g = sc.geometry();
    let cam = sc.camera();
    let fit = identify::camera::calibrate(
        &[pairs],
        &CameraOptions {
            lengths: [g.l1, g.l2],
            principal_point: [cam.principal_point[0], cam.principal_point[1]],
            free_l2: false,
            distortion: false,
        },
    )
    .map_err(|e| e.to_string())?;
    let al = cam.scaling.alpha_lambda;
    let phi = cam.scaling.phi;
    let o = cam.optical_center;
    Ok(Seed {
        theta_rel,
        iterations,
        converged,
        adaptive_rel,
        condition,
        alpha_lambda_rel: rel(fit.alpha_lambda, al),
        phi_deg: (fit.phi - phi).abs().to_degrees(),
        optical_center_mm: 1e3
            * ((fit.optical_center[0] - o[0]).powi(2) + (fit.optical_center[1] - o[1]).powi(2))
                .sqrt(),
    })
}

const WORKFLOW: &str = "\
# Your own arm: identification and calibration

*Generated by `cargo xtask identification`; the mathematics is spec §8.*

A user of adaptive control does not know the arm's masses, inertias, friction or the
camera's pose — that is why they use it. `amca check` and `amca tune` need those numbers to
judge gains. This page is the way from logs of the arm to them, and how well it works.

## The way

```sh
# 1. A path that excites the arm's dynamics (the quintic move hardly does): a Fourier path
#    at rest at t = 0, within the sensor, half the joint-speed limit and 0.7 V_max, that
#    minimises the condition number of the stacked regressor through the nominal arm.
amca excite scenarios/paper.toml --duration 60 --out excite.toml
# 2. A log of the arm following it: `amca drive` on the real arm writes run.csv, as
#    `amca run` does in simulation; any CSV of t, q1, q2, u1, u2 at every control step
#    works too (`--columns t=time,q1=…`).
amca run excite.toml --out runs/excite
# 3. The camera: α_λ, φ and the optical centre from (q, y) at the frames (the scenario's
#    link lengths, principal point and latency are known); --out writes the scenario of
#    the task you want to do (here the paper's) with that camera. --distortion fits one
#    radial-distortion coefficient k1 too (reported; the scenario's camera has none).
amca calibrate runs/excite/run.csv --scenario scenarios/paper.toml --out calibrated.toml
# 4. The arm: θ from the same log (torque form, K̂_a from the scenario), each parameter with
#    its standard deviation, the condition number and a physical-consistency check;
#    least squares refined by instrumental variables (--refine iv, the default; oe, none).
#    --out writes the scenario with [robot] theta = [the identified θ].
amca identify runs/excite/run.csv --scenario calibrated.toml --out identified.toml
# 5. Gains for that arm and camera, judged on the identified arm; then run and drive.
amca tune identified.toml --out tuned.toml
amca run tuned.toml
amca drive tuned.toml --robot HOST:PORT --key link.key   # docs/deploy.md
```

A scenario may give the arm by its base parameters instead of masses and inertias:
`[robot] theta = [θ1, …, θ8]` (θ1 … θ11 for `controller.model = \"two-link-general\"`), with
`l1`, `l2` (and `g0`, `payload`) beside it; θ together with any of `lc1`, `lc2`, `b1`,
`b2`, `m1`, `m2`, `i1`, `i2`, `jm1`, `jm2`, `d1`, `d2` is an error naming both. A
`payload` adds its point mass at l2 to θ (θ1 += m (l1² + l2²), θ2 += m l1 l2, θ3 += m l2²,
θ5 += m l1 g0, θ6 += m l2 g0). θ that no arm has — H(q) not positive definite somewhere,
θ2² (θ2² + θ9² for the general arm) above (θ1 − θ3) θ3, a negative rotor inertia or friction — is refused
with the reason (`robot_model::consistency`). The voltage form's θ_v gives θ only up to
the amplifier gains, so `identify --out` needs the torque form (spec §8). `check`, `tune`,
`run` and `drive` take such a scenario as any other; `tune` and the margins judge the
quintic task only (an `excite` scenario is for the log, not for tuning).

## Least squares and its refinement against closed-loop bias

`amca identify` first solves the inverse dynamic model by weighted least squares (IDIM-LS):
τ_k = Y(q, q̇, q̈)_k θ with q̇, q̈ from the filtered encoders. The encoders' noise,
differentiated twice, is then *in the regressor*, and in closed loop the controller feeds
the same noise into the command: least squares is biased (errors in variables; the
inertias come out small). Two refinements start from the LS θ and use a simulation of the
identified model, which carries no measurement noise (crate `identify`, module `refine`):

- **Instrumental variables** (`--refine iv`, the default): IDIM-IV as in Janot,
  Vandanjon and Gautier, *A generic instrumental variable approach for industrial robot
  identification*, IEEE TCST 22(1), 2014 (BIRDy's `IDIM_IV_identification` implements it):
  the instruments are the regressor evaluated on the simulated trajectory and low-passed
  like the regressor; θ = (Zᵀ W A)⁻¹ Zᵀ W b with the least squares' joint weights; simulate
  again with the new θ until it moves by less than 10⁻⁶ (relative).
- **Output error** (`--refine oe`): θ minimises the weighted squared difference between the
  simulated and the measured joint angles, by Levenberg–Marquardt from the LS θ, each
  horizon's initial state fitted beside θ (multiple shooting: four more unknowns per
  horizon, eliminated in each step by a Schur complement).

The log carries no controller, so both simulate the model *open loop* under the logged
commands, on horizons of 0.2 s (`--horizon`) each started from the filtered measured state:
an arm under gravity is open-loop unstable, so a horizon must stay short. Their standard
deviations are clustered sandwich estimates, one cluster per horizon.

Instrumental variables is the default: an iteration is one simulation and one linear solve
(3–4 iterations below), it uses the simulation only as instruments (a simulation that
drifts from the log still gives instruments uncorrelated with the noise), and on the
closed-loop test log of `crates/identify/tests/refine.rs` (coarse encoders read by the
feedback, velocity included) it is the more accurate of the two. Output error needs
P + 5 simulations per step and a model whose open-loop simulation stays near the log; on
the quintic study below it has the lower p95, so `--refine oe` is worth running beside the
default on such a log. Neither removes the bias of torques the model lacks: on a simulated
arm with Coulomb friction F_c = (0.6, 0.3) N·m (`crates/identify/tests/coulomb.rs`) the
viscous-only IV fit is off by up to 57 % (θ2). `--friction coulomb` puts that term in the
model: θ of 10, θ1…θ8 then Fc1, Fc2 of F_ci tanh(q̇_i/ε) (ε = 0.01 rad/s; the
`two-link-coulomb` controller model's parameters, so θ can be its θ̂), simulated with that
term by both refinements (torque form only, not for `--out`, and each joint must move
faster than ε); on that arm IV gives F_c within 0.5 % and θ1…θ8 within 0.25 %.

## How well, on the paper task and on the excited path

";

/// Writes docs/identification.md and its figures; returns the files written.
pub fn run(out: &Path, seeds: usize) -> Result<Vec<PathBuf>, String> {
    let start = std::time::Instant::now();
    let root = crate::reproduce::workspace_root();
    let fig_dir = out.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(|e| e.to_string())?;
    let mut md = WORKFLOW.to_string();
    let mut written = Vec::new();
    for path in &PATHS {
        let base = std::fs::read_to_string(root.join(path.scenario))
            .map_err(|e| format!("{}: {e}", path.scenario))?;
        let excited = if path.family {
            String::new()
        } else {
            path_text(&base, path, &[])?
        };
        // The family: as many arms as the tuning study's (3 per seed: most are infeasible
        // or cannot be excited within the limits, and are counted).
        let n = if path.family {
            FAMILY_ARMS_PER_SEED * seeds
        } else {
            seeds
        };
        let mut results = Vec::new();
        let mut skipped = Vec::new();
        for (k, r) in all_seeds(&base, &excited, path, n).into_iter().enumerate() {
            match r {
                Ok(s) => results.push(s),
                Err(e) if path.family => {
                    eprintln!("identification: family: arm {k} skipped: {e}");
                    skipped.push((k, e));
                }
                Err(e) => return Err(e),
            }
        }
        written.push(section(&mut md, path, &results, &skipped, &fig_dir)?);
    }
    let _ = writeln!(
        md,
        "\n(Study wall time {:.0} s on {} threads: {} path{} × {seeds} seeds, the family's {} arms tried, each log identified by {} methods and calibrated.)",
        start.elapsed().as_secs_f64(),
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        PATHS.len(),
        if PATHS.len() == 1 { "" } else { "s" },
        FAMILY_ARMS_PER_SEED * seeds,
        METHODS.len()
    );
    let path = out.join("identification.md");
    records::write_atomic(&path, md.as_bytes()).map_err(|e| e.to_string())?;
    written.insert(0, path);
    Ok(written)
}

/// "(k skipped: …)" for the arms of the family that could not be studied, grouped by
/// reason (the text before its first colon or parenthesis).
fn skipped_text(skipped: &[(usize, String)]) -> String {
    if skipped.is_empty() {
        return String::new();
    }
    let mut why: std::collections::BTreeMap<String, usize> = Default::default();
    for (_, e) in skipped {
        let short: String = e
            .split([':', '('])
            .next()
            .unwrap_or(e)
            .trim()
            .chars()
            .take(80)
            .collect();
        *why.entry(short).or_default() += 1;
    }
    let parts: Vec<String> = why.iter().map(|(w, n)| format!("{n} {w}")).collect();
    format!(" ({} of them skipped: {})", skipped.len(), parts.join("; "))
}

/// One path's section of the page (its tables and figure); returns the figure's SVG.
fn section(
    md: &mut String,
    path: &StudyPath,
    results: &[Seed],
    skipped: &[(usize, String)],
    fig_dir: &Path,
) -> Result<PathBuf, String> {
    let seeds = results.len();
    if seeds < 2 {
        return Err(format!("{}: fewer than 2 seeds identified", path.name));
    }
    let names: Vec<&str> = robot_model::THETA_PARAMETERS
        .iter()
        .map(|p| p.name)
        .collect();
    let per = |f: &dyn Fn(&Seed) -> f64, p: f64| {
        let mut v: Vec<f64> = results.iter().map(f).collect();
        quantile(&mut v, p)
    };
    let _ = writeln!(
        md,
        "### Path: {}\n\n{seeds} runs of {}, seeds 0–{}{}, with \
         {PIXEL_SIGMA} px pixel noise; their logs hold q as encoders of 2¹⁸ counts per turn \
         (2.4·10⁻⁵ rad) and the commanded volts. Each log is identified alone (torque form, \
         20 Hz zero-phase filter) by each method and its frames calibrate the camera. The \
         adaptive θ̂ at the end of each run stands beside the identified θ: the law needs θ̂ \
         only to make the tracking work, so the two need not agree.\n",
        path.name,
        path.what,
        seeds + skipped.len() - 1,
        skipped_text(skipped),
    );
    // Per parameter and method: median and p95 of the relative error.
    let stats: Vec<Vec<(f64, f64)>> = (0..METHODS.len())
        .map(|m| {
            (0..8)
                .map(|j| {
                    (
                        per(&|s: &Seed| s.theta_rel[m][j], 0.5),
                        per(&|s: &Seed| s.theta_rel[m][j], 0.95),
                    )
                })
                .collect()
        })
        .collect();
    let adaptive: Vec<f64> = (0..8)
        .map(|j| per(&|s: &Seed| s.adaptive_rel[j], 0.5))
        .collect();
    md.push_str("| parameter | what |");
    for m in METHODS {
        let _ = write!(md, " {}: median \\|error\\| | p95 |", method_name(m));
    }
    md.push_str(" adaptive θ̂ at the end: median \\|error\\| |\n|---|---|");
    for _ in METHODS {
        md.push_str("---|---|");
    }
    md.push_str("---|\n");
    for (j, name) in names.iter().enumerate() {
        let _ = write!(md, "| {name} | {} |", robot_model::THETA_PARAMETERS[j].what);
        for st in &stats {
            let _ = write!(md, " {:.4} % | {:.4} % |", 100.0 * st[j].0, 100.0 * st[j].1);
        }
        let _ = writeln!(md, " {:.1} % |", 100.0 * adaptive[j]);
    }
    // Over all θ_i together, per method; and what each refinement took.
    let overall: Vec<(f64, f64)> = (0..METHODS.len())
        .map(|m| {
            let mut v: Vec<f64> = results
                .iter()
                .flat_map(|s| s.theta_rel[m].clone())
                .collect();
            (quantile(&mut v, 0.5), quantile(&mut v, 0.95))
        })
        .collect();
    let _ = writeln!(
        md,
        "\nCondition number of the stacked regressor: median {:.1}, p95 {:.1}.\n\n\
         | method | median relative error over θ | p95 | iterations: median | max | converged |\n\
         |---|---|---|---|---|---|",
        per(&|s: &Seed| s.condition, 0.5),
        per(&|s: &Seed| s.condition, 0.95),
    );
    for (m, method) in METHODS.iter().enumerate() {
        let mut it: Vec<f64> = results.iter().map(|s| s.iterations[m] as f64).collect();
        let conv = results.iter().filter(|s| s.converged[m]).count();
        let (med_it, max_it) = if *method == Refinement::None {
            ("—".to_string(), "—".to_string())
        } else {
            (
                format!("{:.0}", quantile(&mut it, 0.5)),
                format!("{:.0}", quantile(&mut it, 1.0)),
            )
        };
        let _ = writeln!(
            md,
            "| {}{} | {:.4} % | {:.4} % | {med_it} | {max_it} | {conv} of {seeds} |",
            method_name(*method),
            if *method == Options::default().refine {
                " (the default)"
            } else {
                ""
            },
            100.0 * overall[m].0,
            100.0 * overall[m].1,
        );
    }
    let pass = |ok: bool| if ok { "**PASS**" } else { "**FAIL**" };
    let d = METHODS
        .iter()
        .position(|m| *m == Options::default().refine)
        .unwrap_or(0);
    let _ = writeln!(
        md,
        "\n| target (issue #22) | measured ({}, the default) | |\n|---|---|---|\n\
         | median relative error over θ ≤ 1 % | {:.4} % | {} |\n\
         | p95 relative error over θ ≤ 3 % | {:.4} % | {} |",
        method_name(METHODS[d]),
        100.0 * overall[d].0,
        pass(overall[d].0 <= 0.01),
        100.0 * overall[d].1,
        pass(overall[d].1 <= 0.03),
    );
    let cal = [
        (
            "α_λ, relative",
            per(&|s: &Seed| s.alpha_lambda_rel, 0.5) * 100.0,
            per(&|s: &Seed| s.alpha_lambda_rel, 0.95) * 100.0,
            "%",
            0.05,
        ),
        (
            "φ",
            per(&|s: &Seed| s.phi_deg, 0.5),
            per(&|s: &Seed| s.phi_deg, 0.95),
            "°",
            0.02,
        ),
        (
            "O_C, distance",
            per(&|s: &Seed| s.optical_center_mm, 0.5),
            per(&|s: &Seed| s.optical_center_mm, 0.95),
            "mm",
            0.5,
        ),
    ];
    for (what, m, p, unit, target) in cal {
        let _ = writeln!(
            md,
            "| calibration: {what} within {target} {unit} (p95) | median {m:.4} {unit}, p95 {p:.4} {unit} | {} |",
            pass(p <= target)
        );
    }
    let colors = [colors::BLUE, colors::GREEN, colors::ORANGE];
    let points = |v: &mut dyn Iterator<Item = f64>| -> Vec<(f64, f64)> {
        v.enumerate()
            .map(|(j, x)| ((j + 1) as f64, 100.0 * x))
            .collect()
    };
    let mut lines = Vec::new();
    for (m, method) in METHODS.iter().enumerate() {
        lines.push(Line::new(
            format!("{}, median", method_name(*method)),
            points(&mut stats[m].iter().map(|s| s.0)),
            colors[m],
            Stroke::Solid,
            2,
        ));
        lines.push(Line::new(
            format!("{}, p95", method_name(*method)),
            points(&mut stats[m].iter().map(|s| s.1)),
            colors[m],
            Stroke::Dashed,
            2,
        ));
    }
    lines.push(Line::new(
        "adaptive estimate at the end, median",
        points(&mut adaptive.iter().copied()),
        colors::VERMILLION,
        Stroke::Dotted,
        2,
    ));
    let mut panel = Panel::new(
        format!(
            "relative error of each θ_i over {seeds} noisy runs of the {} path",
            path.name
        ),
        "parameter i of θ (1 … 8)",
        "|error| / |θ_i| (%)",
    );
    panel.lines = lines;
    panel.hlines = vec![(1.0, "1 %".into())];
    panel.log_y = true;
    panel.legend = Legend::Outside;
    let name = format!("identification-errors-{}", path.name);
    write_figure(
        &Figure {
            name: name.clone(),
            panels: vec![panel],
            size: (1100, 520),
        },
        fig_dir,
    )?;
    let _ = writeln!(
        md,
        "\n![Relative errors, {0} path](figures/{name}.svg)\n\n*Each method's relative error per \
         parameter (median solid, p95 dashed) against the adaptive θ̂ at the end of the same \
         runs (dotted; log scale).* ([PNG](figures/{name}.png))",
        path.name
    );
    // What the numbers say, as measured.
    let worst = |m: usize| {
        stats[m].iter().enumerate().fold(
            (0, 0.0f64),
            |(k, w), (j, s)| if s.1 > w { (j, s.1) } else { (k, w) },
        )
    };
    let (wl, wl_p) = worst(0);
    let (wd, wd_p) = worst(d);
    let best = (0..METHODS.len())
        .min_by(|&a, &b| overall[a].1.total_cmp(&overall[b].1))
        .unwrap_or(0);
    let _ = writeln!(
        md,
        "\nWith least squares the gravity and friction terms are well determined and the \
         inertias (θ1–θ4) are the weak ones, {} worst (p95 {:.2} %): {} With {} the worst is \
         {} (p95 {:.2} %); over all θ_i the p95 goes from {:.2} % (least squares) to {:.2} % \
         ({}) and {:.2} % ({}); the lowest p95 is {}'s. {} the p95 target is {} by the \
         default method.",
        names[wl],
        100.0 * wl_p,
        if path.excite.is_some() {
            "the encoders' quantisation, differentiated twice, still pulls them most, but \
             the designed path accelerates the arm far more than the quintic move, so it is a \
             small share of q̈."
        } else {
            "the move accelerates little, so the encoders' quantisation, differentiated twice, \
             is a large share of q̈ and pulls the inertias."
        },
        method_name(METHODS[d]),
        names[wd],
        100.0 * wd_p,
        100.0 * overall[0].1,
        100.0 * overall[1].1,
        method_name(METHODS[1]),
        100.0 * overall[2].1,
        method_name(METHODS[2]),
        method_name(METHODS[best]),
        if path.excite.is_some() {
            "This is the log the issue's targets are for (60 s, excited):"
        } else {
            "The issue's targets are for a 60 s excited log; on this path"
        },
        if overall[d].1 <= 0.03 {
            "met"
        } else {
            "missed"
        },
    );
    Ok(fig_dir.join(format!("{name}.svg")))
}
