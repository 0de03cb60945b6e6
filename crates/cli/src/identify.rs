//! `amca identify LOG...`: the arm's base parameters from its logs (crate `identify`).

use crate::Failure;
use identify::{Columns, Form, Friction, Identified, Log, Options, Refinement, Validation};
use std::path::{Path, PathBuf};

/// Arguments of `amca identify`.
#[derive(clap::Args)]
pub struct IdentifyArgs {
    /// Logs (CSV with a header): run.csv as `amca run` and `amca drive` write it, or any
    /// CSV with t, q1, q2, u1, u2 columns (see --columns); stacked into one estimate. Every
    /// sample is needed (record.decimation = 1) and u is the volts applied from a row's t to
    /// the next's.
    #[arg(required = true, value_name = "LOG")]
    logs: Vec<PathBuf>,
    /// The scenario whose believed amplifier gains K̂_a turn volts into torques (torque
    /// form). Default: the reference scenario's.
    #[arg(long, value_name = "SCENARIO")]
    scenario: Option<PathBuf>,
    /// torque: θ (8 base parameters) with τ = K̂_a V; voltage: θ_v (11, each row θ/k_ai),
    /// no gain needed.
    #[arg(long, value_enum, default_value = "torque")]
    form: FormArg,
    /// viscous: the friction is d_i q̇_i (θ7, θ8); coulomb: plus F_ci tanh(q̇_i / ε) with
    /// ε = 0.01 rad/s, θ of 10 (θ1…θ8, Fc1, Fc2: the two-link-coulomb controller model's
    /// parameters, its θ̂). Torque form only; the log must move each joint faster than ε.
    #[arg(long, value_enum, default_value = "viscous")]
    friction: FrictionArg,
    /// The zero-phase low-pass filter's cutoff for q, q̇, q̈ and the command, Hz.
    #[arg(long, value_name = "HZ", default_value_t = identify::DEFAULT_CUTOFF_HZ)]
    cutoff: f64,
    /// After least squares: iv (instrumental variables, IDIM-IV: the regressor evaluated on
    /// the model's simulation as instruments, iterated), oe (output error: the simulated
    /// joint angles fitted to the measured ones by Levenberg–Marquardt, each horizon's
    /// initial state fitted too) or none (the weighted least-squares θ). Both simulate the
    /// model open loop under the logged commands over short horizons started from the
    /// filtered measured state, against the bias that the encoders' noise (differentiated
    /// twice, and fed back by the controller) puts into least squares. iv is the default:
    /// a few simulations and linear solves, and the simulation serves only as instruments;
    /// docs/identification.md compares the three (oe had the lower p95 on the paper task).
    #[arg(long, value_enum, default_value = "iv")]
    refine: RefineArg,
    /// The refinement's simulation horizon, s: short enough that the open-loop arm stays
    /// near the log (an arm under gravity is unstable), long enough that inertia shows.
    #[arg(long, value_name = "S", default_value_t = identify::refine::DEFAULT_HORIZON_S)]
    horizon: f64,
    /// The refinement's cap on iterations (IV: simulations; oe: Levenberg–Marquardt steps).
    #[arg(long, value_name = "N", default_value_t = identify::refine::DEFAULT_MAX_ITERATIONS)]
    max_iterations: usize,
    /// Column names when they are not run.csv's: --columns t=time,q1=pos1,q2=pos2,u1=v1,u2=v2.
    #[arg(long, value_name = "NAME=COLUMN,...")]
    columns: Vec<String>,
    /// A held-out log: how well the identified model predicts its torques (or volts).
    #[arg(long, value_name = "LOG")]
    validate: Vec<PathBuf>,
    /// Write a scenario whose `[robot]` is the identified arm (`theta = [...]`, with the
    /// link lengths and the rest of the scenario from --scenario, or the reference), ready
    /// for `amca tune`. Torque form, viscous friction, controller.model = "two-link" only:
    /// the voltage form's θ_v holds θ only up to the amplifier gains (spec §8), and the
    /// simulated arm has no Coulomb friction to take Fc1, Fc2.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Print the result as JSON (form, friction, parameters, theta, theta_std, condition_number,
    /// residual_rms, ..., refine, refinement with theta_ls and iterations).
    #[arg(long)]
    json: bool,
}

/// `--out`: the base scenario with `[robot] theta` the identified θ (masses and inertias
/// dropped, l1, l2, g0 and payload kept), checked to build before it is written
/// (atomically), with a comment naming the logs.
fn write_identified(
    path: &Path,
    base: &scenario::ScenarioFile,
    got: &Identified,
    logs: &[PathBuf],
) -> Result<(), Failure> {
    let mut f = base.clone();
    f.robot.theta = Some(got.theta.clone());
    scenario::Scenario::build(&f).map_err(|e| {
        Failure::input(format!(
            "the identified θ makes no valid scenario (amca identify prints why it is not a physical arm): {e}"
        ))
    })?;
    let text = format!(
        "# [robot] identified by `amca identify` from {} ({} samples, condition number {:.1}, residual RMS {:.3e} / {:.3e} N·m).\n{}",
        logs.iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        got.samples,
        got.condition_number,
        got.residual_rms[0],
        got.residual_rms[1],
        scenario::resolved::to_commented_toml(&f)
    );
    records::write_atomic(path, text.as_bytes())
        .map_err(|e| Failure::output(format!("cannot write {}: {e}", path.display())))
}

/// `--refine`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RefineArg {
    /// The weighted least-squares θ.
    None,
    /// Instrumental variables (IDIM-IV).
    Iv,
    /// Output error.
    Oe,
}

/// `--friction`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FrictionArg {
    /// d_i q̇_i.
    Viscous,
    /// d_i q̇_i + F_ci tanh(q̇_i / ε).
    Coulomb,
}

/// `--form`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormArg {
    /// τ = K̂_a V = Y θ.
    Torque,
    /// V = Y_v θ_v.
    Voltage,
}

/// A log file (its size bounded first: `Log::read`).
fn read_log(path: &Path, columns: &Columns) -> Result<Log, Failure> {
    Log::read(path, columns).map_err(Failure::input)
}

/// Runs `amca identify`.
pub fn identify(args: &IdentifyArgs) -> Result<(), Failure> {
    let columns = Columns::with(&args.columns).map_err(Failure::input)?;
    let (base, sc) = match &args.scenario {
        Some(path) => crate::load(path, &[])?,
        None => {
            let f = scenario::ScenarioFile::from_toml_with("", &[]).map_err(Failure::input)?;
            let sc = scenario::Scenario::build(&f).map_err(Failure::input)?;
            (f, sc)
        }
    };
    if args.out.is_some() {
        if args.form != FormArg::Torque {
            return Err(Failure::input(
                "--out needs --form torque: the voltage form's θ_v (each row θ/k_ai) gives θ only up to the amplifier gains, so it makes no [robot] theta (spec §8: know one gain, or a mass, to separate them)",
            ));
        }
        if args.friction == FrictionArg::Coulomb {
            return Err(Failure::input(
                "--out needs --friction viscous: [robot] theta holds the two-link arm's θ1…θ8, and the simulated arm has no Coulomb friction to give Fc1, Fc2 (identify with --friction coulomb for the two-link-coulomb model's θ̂, without --out)",
            ));
        }
        if base.controller.model != scenario::ArmModelKind::TwoLink {
            return Err(Failure::input(format!(
                "--out writes the two-link arm's θ1…θ8, but the scenario's controller.model is \"{}\": identify fits the two-link model",
                base.controller.model.name()
            )));
        }
    }
    let k_a = sc.controller_config().k_a_hat;
    let opts = Options {
        form: match args.form {
            FormArg::Torque => Form::Torque,
            FormArg::Voltage => Form::Voltage,
        },
        friction: match args.friction {
            FrictionArg::Viscous => Friction::Viscous,
            FrictionArg::Coulomb => Friction::Coulomb,
        },
        cutoff_hz: args.cutoff,
        k_a,
        refine: match args.refine {
            RefineArg::None => Refinement::None,
            RefineArg::Iv => Refinement::InstrumentalVariables,
            RefineArg::Oe => Refinement::OutputError,
        },
        horizon_s: args.horizon,
        max_iterations: args.max_iterations,
    };
    let logs = args
        .logs
        .iter()
        .map(|p| read_log(p, &columns))
        .collect::<Result<Vec<_>, _>>()?;
    let got = identify::identify(&logs, &opts).map_err(Failure::input)?;
    let validations = args
        .validate
        .iter()
        .map(|p| {
            let l = read_log(p, &columns)?;
            identify::validate(&l, &opts, &got.theta, got.rate_hz).map_err(Failure::input)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let theta_hat_end = logs.iter().rev().find_map(|l| l.theta_end.clone());
    if let Some(path) = &args.out {
        write_identified(path, &base, &got, &args.logs)?;
    }
    if args.json {
        let j = identify::to_json(&got, &opts, &validations, theta_hat_end.as_deref());
        return crate::out(&format!("{j:#}\n"));
    }
    crate::out(&table(&got, &opts, &validations, theta_hat_end.as_deref()))?;
    for w in &got.inconsistencies {
        eprintln!("warning: not a physical arm: {w}");
    }
    if let Some(note) = got.refinement.as_ref().and_then(|r| r.note.as_ref()) {
        eprintln!("warning: refinement {}: {note}", opts.refine.as_str());
    }
    Ok(())
}

fn table(
    got: &Identified,
    opts: &Options,
    validations: &[Validation],
    theta_hat_end: Option<&[f64]>,
) -> String {
    let unit = if got.form == Form::Torque {
        "N·m"
    } else {
        "V"
    };
    let mut t = format!(
        "{} form{} from {} samples at {:.1} Hz (zero-phase low-pass at {} Hz){}\n\n",
        got.form.as_str(),
        if got.friction == Friction::Coulomb {
            format!(
                " with Coulomb friction F_c tanh(q̇/ε), ε = {} rad/s,",
                robot_model::COULOMB_SIGN_WIDTH
            )
        } else {
            String::new()
        },
        got.samples,
        got.rate_hz,
        got.cutoff_hz,
        if got.form == Form::Torque {
            format!(", τ = K̂_a V with K̂_a = {:?} N·m/V", opts.k_a)
        } else {
            String::new()
        }
    );
    let end = theta_hat_end.filter(|e| e.len() == got.theta.len());
    let ls = got.refinement.as_ref().map(|r| &r.theta_ls);
    t += &format!(
        "{:<6} {:>12} {:>11} {:>8}  {:<10}{}{}  what\n",
        "",
        "value",
        "std",
        "std %",
        "unit",
        if ls.is_some() { "  least squares" } else { "" },
        if end.is_some() {
            "  θ̂ at end of log"
        } else {
            ""
        }
    );
    for (j, p) in opts.parameters().iter().enumerate() {
        let v = got.theta[j];
        let s = got.theta_std[j];
        let rel = if v != 0.0 {
            100.0 * s / v.abs()
        } else {
            f64::NAN
        };
        let hat = end.map_or(String::new(), |e| format!("  {:>16.6}", e[j]));
        let l = ls.map_or(String::new(), |l| format!("  {:>13.6}", l[j]));
        t += &format!(
            "{:<6} {:>12.6} {:>11.3e} {:>8.3}  {:<10}{l}{hat}  {}\n",
            p.name, v, s, rel, p.unit, p.what
        );
    }
    match &got.refinement {
        Some(r) => {
            t += &format!(
                "\nrefinement       {} from least squares: {} iteration{}{}, {} horizons of {:.3} s; simulated-angle RMS {:.2e}, {:.2e} rad (least squares) → {:.2e}, {:.2e} rad\n",
                match r.method {
                    Refinement::OutputError => "output error",
                    _ => "instrumental variables",
                },
                r.iterations,
                if r.iterations == 1 { "" } else { "s" },
                if r.converged {
                    " (converged)"
                } else {
                    " (not converged)"
                },
                r.horizons,
                r.horizon_s,
                r.fit_rms_rad[0][0],
                r.fit_rms_rad[0][1],
                r.fit_rms_rad[1][0],
                r.fit_rms_rad[1][1],
            );
        }
        None => t += "\nrefinement       none (weighted least squares)\n",
    }
    t += &format!(
        "condition number {:.2} (column-scaled stacked regressor)\nresidual RMS     {:.4} and {:.4} {unit} (joints 1, 2)\n",
        got.condition_number, got.residual_rms[0], got.residual_rms[1]
    );
    if let Some(r) = got.gain_ratio {
        t += &format!(
            "k_a2 / k_a1      {:.4}, {:.4}, {:.4} (from θ2, θ3, θ6 of each row; the voltage form fixes θ and K_a only up to one common scale: one known gain or mass separates them)\n",
            r[0], r[1], r[2]
        );
    }
    for v in validations {
        t += &format!(
            "validation       {}: residual RMS {:.4} and {:.4} {unit} of {:.4} and {:.4}, R² {:.4} and {:.4}\n",
            v.name,
            v.residual_rms[0],
            v.residual_rms[1],
            v.signal_rms[0],
            v.signal_rms[1],
            v.r2[0],
            v.r2[1]
        );
    }
    if end.is_some() {
        t += "(θ̂ need not equal θ: the adaptive law needs θ̂ only to make the tracking work)\n";
    }
    t
}

/// Arguments of `amca calibrate`.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// Logs with run.csv's t, q1, q2, y1, y2 and frame columns (frame = 1 at a capture).
    #[arg(required = true, value_name = "LOG")]
    logs: Vec<PathBuf>,
    /// The scenario that ran: its link lengths, principal point and camera latency are
    /// taken as known; with --out, the camera it writes starts from this one.
    #[arg(long, value_name = "SCENARIO")]
    scenario: PathBuf,
    /// Keep l1 and find l2 too (α_λ and the lengths trade a common scale: one must be known).
    #[arg(long)]
    free_l2: bool,
    /// Fit one radial-distortion coefficient k1 too: y = c + (1 + k1 r²)(ỹ − c) with ỹ the
    /// ideal projection and r = |ỹ − c| in px from the principal point c (k1 in px⁻²). Off
    /// by default; the scenario's camera (and --out) cannot carry k1, it is reported only.
    #[arg(long)]
    distortion: bool,
    /// Write the scenario with its [camera] replaced (z from α_λ with α and λ kept, φ,
    /// optical_center) here.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Print the result as JSON (alpha_lambda, phi, optical_center, offset, l2, k1, std,
    /// residual_rms_px, frames).
    #[arg(long)]
    json: bool,
}

/// Runs `amca calibrate`.
pub fn calibrate(args: &CalibrateArgs) -> Result<(), Failure> {
    use identify::camera::{CameraOptions, calibrate, read_frame_pairs};
    let (file, sc) = crate::load(&args.scenario, &[])?;
    let g = sc.geometry();
    let pairs = args
        .logs
        .iter()
        .map(|p| read_frame_pairs(p, sc.latency_frames()).map_err(Failure::input))
        .collect::<Result<Vec<_>, _>>()?;
    let cam = file.camera.params;
    let fit = calibrate(
        &pairs,
        &CameraOptions {
            lengths: [g.l1, g.l2],
            principal_point: cam.principal_point,
            free_l2: args.free_l2,
            distortion: args.distortion,
        },
    )
    .map_err(Failure::input)?;
    if let Some(path) = &args.out {
        let mut f = file.clone();
        let p = &mut f.camera.params;
        p.z = p.alpha * p.lambda / fit.alpha_lambda - p.lambda;
        p.phi = fit.phi;
        p.optical_center = fit.optical_center;
        if args.free_l2 {
            f.robot.params.l2 = fit.l2;
        }
        scenario::Scenario::build(&f).map_err(|e| {
            Failure::input(format!(
                "the calibrated camera makes no valid scenario: {e}"
            ))
        })?;
        let text = format!(
            "# Calibrated by `amca calibrate` from {} ({} frames, residual RMS {:.3} / {:.3} px).\n{}",
            args.logs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            fit.frames,
            fit.residual_rms_px[0],
            fit.residual_rms_px[1],
            scenario::resolved::to_commented_toml(&f)
        );
        records::write_atomic(path, text.as_bytes())
            .map_err(|e| Failure::output(format!("cannot write {}: {e}", path.display())))?;
    }
    if args.json {
        let j = identify::camera::to_json(&fit);
        return crate::out(&format!("{j:#}\n"));
    }
    let mut t = format!(
        "camera from {} frames (latency {} frames; l1 = {} m{}; principal point {:?} px)\n\n",
        fit.frames,
        sc.latency_frames(),
        g.l1,
        if args.free_l2 {
            ", l2 fitted"
        } else {
            ", l2 given"
        },
        cam.principal_point
    );
    t += &format!(
        "alpha_lambda     {:.4} ± {:.2e} px/m\nphi              {:.5}° ± {:.2e}°\noptical_center   ({:.5}, {:.5}) ± ({:.1e}, {:.1e}) m (through the principal point; the image determines the offset {:.3}, {:.3} px)\n",
        fit.alpha_lambda,
        fit.std[0],
        fit.phi.to_degrees(),
        fit.std[1].to_degrees(),
        fit.optical_center[0],
        fit.optical_center[1],
        fit.std[2],
        fit.std[3],
        fit.offset[0],
        fit.offset[1]
    );
    if args.free_l2 {
        t += &format!("l2               {:.5} ± {:.1e} m\n", fit.l2, fit.std[4]);
    }
    if let (Some(k1), Some(s)) = (fit.k1, fit.k1_std) {
        t += &format!(
            "k1               {k1:.4e} ± {s:.1e} px⁻² (radial distortion, r in px from the principal point; not written into a scenario)\n"
        );
    }
    t += &format!(
        "residual RMS     {:.4} and {:.4} px\n",
        fit.residual_rms_px[0], fit.residual_rms_px[1]
    );
    if let Some(p) = &args.out {
        t += &format!("wrote {}\n", p.display());
    }
    crate::out(&t)
}
