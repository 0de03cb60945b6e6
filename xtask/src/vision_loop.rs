//! The paper task with the loop closed on pixels (spec 5.2): `scenarios/paper.toml`
//! (geometric camera) against the same task through the image pipeline, and where the
//! paper's claims stop holding as the target shrinks, the sensor gets noisier or coarser
//! and the exposure longer. Part of `cargo xtask vision`.

use crate::write_figure;
use figures::{Figure, Legend, Line, Panel, Stroke, colors};
use scenario::Scenario;
use sim::{Recorder, StepRecord, Summary};
use std::fmt::Write as _;
use std::path::Path;

/// Everything one closed-loop run gives the study.
struct LoopRun {
    summary: Summary,
    /// Max over the run of max(|Δy1|, |Δy2|) after t_f (the claims' quantity), px.
    final_error: f64,
    /// |y_meas − y_true| at each frame instant (t, px).
    feature_error: Vec<(f64, f64)>,
    /// ‖e‖ = ‖y − y_d‖ over time, decimated (t, px).
    tracking_error: Vec<(f64, f64)>,
}

struct Collect {
    feature_error: Vec<(f64, f64)>,
    tracking_error: Vec<(f64, f64)>,
    k: u64,
}

impl Recorder for Collect {
    fn record(&mut self, s: &StepRecord) -> std::io::Result<()> {
        if s.new_frame {
            let d = (s.y[0] - s.y_true[0]).hypot(s.y[1] - s.y_true[1]);
            self.feature_error.push((s.t, d));
        }
        if self.k.is_multiple_of(10) {
            self.tracking_error.push((s.t, s.e[0].hypot(s.e[1])));
        }
        self.k += 1;
        Ok(())
    }
}

fn run(text: &str, set: &[String]) -> Result<LoopRun, String> {
    let sc = Scenario::from_toml_with(text, set).map_err(|e| format!("{set:?}: {e}"))?;
    let mut rec = Collect {
        feature_error: vec![],
        tracking_error: vec![],
        k: 0,
    };
    let outcome = scenario::run(&sc, &mut rec);
    let s = outcome.summary;
    Ok(LoopRun {
        final_error: s.final_abs_error[0].max(s.final_abs_error[1]),
        summary: s,
        feature_error: rec.feature_error,
        tracking_error: rec.tracking_error,
    })
}

fn scenario_text(name: &str) -> Result<String, String> {
    let path = crate::reproduce::workspace_root()
        .join("scenarios")
        .join(name);
    std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))
}

/// One swept quantity of the image pipeline, from `scenarios/paper-image.toml`.
struct Sweep {
    label: &'static str,
    /// x values as shown, and the overrides of each.
    points: Vec<(f64, Vec<String>)>,
}

fn sweeps() -> Vec<Sweep> {
    let set = |p: &str, v: f64| vec![format!("{p}={v}")];
    vec![
        Sweep {
            label: "target radius r_t (mm)",
            points: [1.8, 2.0, 2.5, 3.0, 4.0, 5.0, 7.5, 10.0, 20.0, 40.0]
                .iter()
                .map(|&mm| (mm, set("target.radius", mm * 1e-3)))
                .collect(),
        },
        Sweep {
            label: "read noise σ_r (grey levels)",
            points: [
                0.0, 2.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 100.0,
            ]
            .iter()
            .map(|&s| (s, set("image.read_noise", s)))
            .collect(),
        },
        Sweep {
            label: "bits per pixel",
            points: [1u32, 2, 3, 4, 6, 8, 12]
                .iter()
                .map(|&b| {
                    let full = f64::from((1u32 << b) - 1);
                    // the same scene at every depth: levels and noise scaled to full scale
                    let scale = full / 255.0;
                    (
                        f64::from(b),
                        vec![
                            format!("image.bits={b}"),
                            format!("target.level={}", (220.0 * scale).round()),
                            format!("target.background={}", (30.0 * scale).round()),
                            format!("image.read_noise={}", 2.0 * scale),
                            format!("image.gain={}", 20.0 / scale),
                        ],
                    )
                })
                .collect(),
        },
        Sweep {
            label: "exposure T_e (ms)",
            points: [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0]
                .iter()
                .map(|&ms| {
                    let mut s = set("image.exposure", ms * 1e-3);
                    // the streak's soft rim counted by the intensity weights
                    s.push(format!("image.halo={}", 2 + (ms * 0.05).ceil() as u32));
                    (ms, s)
                })
                .collect(),
        },
    ]
}

fn status(s: &Summary) -> String {
    match (&s.failure_cause, &s.failure) {
        (Some(c), Some(why)) => {
            // "at t = 0.0610 s frame 2: the target's area changed …": keep the tracker's words
            let why = why.split_once(": ").map_or(why.as_str(), |(_, w)| w);
            format!(
                "stopped at {:.3} s, {}: {why}",
                s.simulated_time,
                c.as_str()
            )
        }
        (Some(c), None) => format!("stopped at {:.3} s, {}", s.simulated_time, c.as_str()),
        _ => s.status.to_string(),
    }
}

/// Whether the claims hold, and why not.
fn claims(r: &LoopRun) -> String {
    let s = &r.summary;
    if s.claims_hold() {
        "yes".into()
    } else if !s.is_ok() {
        "**no** (stopped)".into()
    } else if s.saturated_fraction > 0.0 {
        format!(
            "**no** (saturated {:.2} % of the time)",
            100.0 * s.saturated_fraction
        )
    } else {
        format!("**no** (final {:.3} px)", r.final_error)
    }
}

/// The claims' quantity of a finished run; a dash for one that stopped.
fn final_error(r: &LoopRun) -> String {
    if r.summary.is_ok() {
        format!("{:.4}", r.final_error)
    } else {
        "—".into()
    }
}

fn feature_stats(r: &LoopRun) -> (f64, f64) {
    let n = r.feature_error.len().max(1) as f64;
    let rms = (r.feature_error.iter().map(|p| p.1 * p.1).sum::<f64>() / n).sqrt();
    let max = r.feature_error.iter().map(|p| p.1).fold(0.0, f64::max);
    (rms, max)
}

/// Runs the closed-loop studies; returns the Markdown section and writes its figures
/// into `fig_dir`.
pub fn section(fig_dir: &Path) -> Result<String, String> {
    let paper = scenario_text("paper.toml")?;
    let image = scenario_text("paper-image.toml")?;
    let cases: Vec<(&str, &str, Vec<String>)> = vec![
        ("geometric camera (paper.toml)", paper.as_str(), vec![]),
        (
            "image, 1 cm disc, ideal sensor",
            paper.as_str(),
            vec!["camera.pipeline=\"image\"".into()],
        ),
        ("image, paper-image.toml", image.as_str(), vec![]),
    ];
    let runs: Vec<LoopRun> = study::engine::run_all(cases.len() as u64, 0, |i| {
        let (_, text, set) = &cases[i as usize];
        run(text, set)
    })
    .map_err(|e| e.to_string())?
    .into_iter()
    .collect::<Result<_, _>>()?;

    let mut md = String::from("## The paper task with the loop closed on pixels\n\n");
    md += "`scenarios/paper-image.toml` is the reference task (`scenarios/paper.toml`) with \
           `camera.pipeline = \"image\"`: every 33 Hz frame is rendered from the true arm — a 2 cm \
           disc (ρ = α_λ r_t = 11.4 px), 8 bits, shot noise (g_e = 20 e⁻ per grey level) and read \
           noise (σ_r = 2), a 5 ms exposure — and the controller gets the centroid the tracker \
           finds in it (intensity weights). *Claims hold* is the one definition used everywhere \
           (`sim::Summary::claims_hold`): the run finished, max |Δy| at the end is below 1 px and the \
           amplifiers never saturated.\n\n";
    md += "| camera | status | final max \\|Δy\\| (px) | RMS \\|e\\| (px) | settling time (s) | \\|y_meas − y\\| at frames: RMS / max (px) | claims hold |\n|---|---|---|---|---|---|---|\n";
    for ((name, _, _), r) in cases.iter().zip(&runs) {
        let (rms, max) = feature_stats(r);
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {:.4} | {} | {:.4} / {:.4} | {} |",
            status(&r.summary),
            final_error(r),
            r.summary.rms_error,
            r.summary
                .verdict
                .settling_time
                .map_or("never".into(), |t| format!("{t:.3}")),
            rms,
            max,
            claims(r)
        );
    }
    md += "\n";
    // geometric's feature error is 0 by construction: show the two image runs
    let colours = [colors::BLACK, colors::BLUE, colors::VERMILLION];
    let mut top = Panel::new(
        "tracking error ‖e‖ = ‖y − y_d‖ of the paper task",
        "time t (s)",
        "‖e‖ (px)",
    );
    top.log_y = true;
    top.x_range = Some((0.0, 10.0));
    top.hlines = vec![(1.0, "1 px".into())];
    let mut bottom = Panel::new(
        "what the tracker adds: ‖y_meas − y‖ at each frame",
        "time t (s)",
        "‖y_meas − y‖ (px)",
    );
    bottom.x_range = Some((0.0, 10.0));
    for (k, ((name, _, _), r)) in cases.iter().zip(&runs).enumerate() {
        top.lines.push(Line::new(
            *name,
            r.tracking_error
                .iter()
                .map(|&(t, e)| (t, e.max(1e-4)))
                .collect(),
            colours[k],
            if k == 0 {
                Stroke::Dashed
            } else {
                Stroke::Solid
            },
            if k == 0 { 2 } else { 1 },
        ));
        if k > 0 {
            bottom.lines.push(Line::new(
                *name,
                r.feature_error.clone(),
                colours[k],
                Stroke::Solid,
                1,
            ));
        }
    }
    write_figure(
        &Figure {
            name: "vision-loop".into(),
            size: (1000, 800),
            panels: vec![top, bottom],
        },
        fig_dir,
    )?;
    md += "![the paper task through the image pipeline](figures/vision-loop.svg)\n\n\
           *Top: ‖e‖ on a log scale for the three cameras; bottom: the centroid's error at each frame \
           for the two image runs (the 5 ms exposure acts as a 2.5 ms delay, spec 5.3, so the error \
           follows the image speed during the move). ([PNG](figures/vision-loop.png))*\n\n";

    // Where the claims stop.
    let sweeps = sweeps();
    let results: Vec<Vec<LoopRun>> = sweeps
        .iter()
        .map(|sw| {
            study::engine::run_all(sw.points.len() as u64, 0, |i| {
                run(&image, &sw.points[i as usize].1)
            })
            .map_err(|e| e.to_string())?
            .into_iter()
            .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<_, _>>()?;
    let holds = |k: usize| -> Vec<(f64, bool)> {
        sweeps[k]
            .points
            .iter()
            .zip(&results[k])
            .map(|((x, _), r)| (*x, r.summary.claims_hold()))
            .collect()
    };
    let smallest_ok = holds(0)
        .iter()
        .filter(|p| p.1)
        .map(|p| p.0)
        .fold(f64::INFINITY, f64::min);
    let noise_ok = holds(1)
        .iter()
        .take_while(|p| p.1)
        .map(|p| p.0)
        .fold(0.0, f64::max);
    let noise_fail = holds(1).iter().find(|p| !p.1).map(|p| p.0);
    let bits_ok = holds(2)
        .iter()
        .filter(|p| p.1)
        .map(|p| p.0)
        .fold(f64::INFINITY, f64::min);
    let exposure_ok = holds(3)
        .iter()
        .take_while(|p| p.1)
        .map(|p| p.0)
        .fold(0.0, f64::max);
    let (rms_g, _) = feature_stats(&runs[2]);
    // the centroid's error once the arm is at rest (after t_f + 1 s)
    let rest: Vec<f64> = runs[2]
        .feature_error
        .iter()
        .filter(|p| p.0 >= 4.0)
        .map(|p| p.1)
        .collect();
    let rest_rms = (rest.iter().map(|e| e * e).sum::<f64>() / rest.len().max(1) as f64).sqrt();
    let image_sc = Scenario::from_toml(&image).map_err(|e| e.to_string())?;
    let alpha_lambda = image_sc.camera().scaling.alpha_lambda;
    let period_ms = 1e3 / image_sc.frame_rate();
    let file = scenario::ScenarioFile::from_toml_with(&image, &[]).map_err(|e| e.to_string())?;
    let contrast = (file.target.level - file.target.background).abs();
    let shape_tolerance = file.image.shape_tolerance;
    // why the first noise level past the limit fails, in the words of the tables
    let noise_why = noise_fail.and_then(|x| {
        sweeps[1]
            .points
            .iter()
            .zip(&results[1])
            .find(|((v, _), _)| *v == x)
            .map(|(_, r)| {
                let c = claims(r);
                let c = c.trim_start_matches("**no** ");
                c.trim_start_matches('(').trim_end_matches(')').to_string()
            })
    });
    // what stopped the smallest targets
    let small_why = sweeps[0]
        .points
        .iter()
        .zip(&results[0])
        .find(|(_, r)| !r.summary.is_ok())
        .and_then(|(_, r)| r.summary.failure.clone())
        .map(|f| f.split_once(": ").map_or(f.clone(), |(_, w)| w.to_string()));
    let _ = write!(
        md,
        "Findings:\n\n\
         - The claims hold through the image pipeline: final max |Δy| {:.4} px against {:.4} px with the \
         geometric camera. At rest (t ≥ 4 s) the centroid's error is {rest_rms:.4} px RMS, so the final \
         error is the controller's, not the camera's; during the move the centroid lags by the \
         exposure's T_e/2 (RMS {rms_g:.4} px over all frames).\n\
         - Target size: the claims hold down to r_t = {smallest_ok} mm (ρ = {:.1} px). Smaller discs \
         cover so few pixels that noise and motion change their shape from frame to frame{} and \
         the run stops as target-lost; raise `image.shape_tolerance` (here {shape_tolerance}) and \
         `image.area_tolerance` for tiny targets.\n\
         - Read noise: up to σ_r = {noise_ok} grey levels (contrast |I_t − I_b| = {contrast}){}.\n\
         - Bit depth: down to {bits_ok} bit per pixel the claims hold (the scene scaled to the full \
         range; a 1-bit frame is the thresholded disc, and the intensity centroid becomes the binary one).\n\
         - Exposure: the claims hold up to T_e = {exposure_ok} ms (the frame period is {period_ms:.1} ms): \
         the exposure adds a delay of T_e/2, which this loop tolerates.\n\n",
        runs[2].final_error,
        runs[0].final_error,
        smallest_ok * 1e-3 * alpha_lambda,
        small_why.map_or(String::new(), |w| format!(" — at the smallest, {w} —")),
        match (noise_fail, noise_why) {
            (Some(x), Some(why)) => format!("; at σ_r = {x} the claims fail: {why}"),
            _ => String::new(),
        }
    );
    md += "### Where the claims stop\n\n\
           One quantity of `paper-image.toml` varied at a time (the exposure sweep also sets \
           `image.halo = 2 + ⌈T_e / 20 ms⌉`, the rule of thumb below for the task's ≤ 100 px/s, so \
           its 5 ms row differs a little from paper-image.toml, whose 0.5 px streak needs only \
           the default ring: more rings only add noise). \
           The final max |Δy| is the claims' quantity (below 1 px to hold); a run the tracker cannot \
           finish stops with `target-lost` and its time.\n\n";
    let mut panels = vec![];
    for (sw, rs) in sweeps.iter().zip(&results) {
        let _ = writeln!(
            md,
            "| {} | status | final max \\|Δy\\| (px) | \\|y_meas − y\\| RMS / max (px) | claims hold |\n|---|---|---|---|---|",
            sw.label
        );
        for ((x, _), r) in sw.points.iter().zip(rs) {
            let (rms, max) = feature_stats(r);
            let _ = writeln!(
                md,
                "| {x} | {} | {} | {:.4} / {:.4} | {} |",
                status(&r.summary),
                final_error(r),
                rms,
                max,
                claims(r)
            );
        }
        md += "\n";
        let stopped: Vec<String> = sw
            .points
            .iter()
            .zip(rs)
            .filter(|(_, r)| !r.summary.is_ok())
            .map(|((x, _), _)| x.to_string())
            .collect();
        let mut p = Panel::new(
            format!(
                "errors against {}{}",
                sw.label,
                if stopped.is_empty() {
                    String::new()
                } else {
                    format!(": target lost at {}", stopped.join(", "))
                }
            ),
            sw.label,
            "px (log scale)",
        );
        p.log_y = true;
        p.legend = Legend::Outside;
        p.hlines = vec![(1.0, "claims: 1 px".into())];
        let pts = |pick: &dyn Fn(&LoopRun) -> Option<f64>| -> Vec<(f64, f64)> {
            sw.points
                .iter()
                .zip(rs)
                .filter_map(|((x, _), r)| pick(r).map(|v| (*x, v.max(1e-4))))
                .collect()
        };
        p.lines.push(Line::new(
            "final max |Δy|",
            pts(&|r| r.summary.is_ok().then_some(r.final_error)),
            colors::BLUE,
            Stroke::Solid,
            2,
        ));
        p.lines.push(Line::new(
            "centroid error, max",
            pts(&|r| r.summary.is_ok().then(|| feature_stats(r).1)),
            colors::GREEN,
            Stroke::Dashed,
            1,
        ));
        panels.push(p);
    }
    write_figure(
        &Figure {
            name: "vision-loop-limits".into(),
            size: (1000, 1400),
            panels,
        },
        fig_dir,
    )?;
    md += "![where the claims stop](figures/vision-loop-limits.svg)\n\n\
           *Final max |Δy| (solid) and the centroid's worst error over the run (dashed) of the \
           finished runs, log scale; the grey line is the claims' 1 px; runs that lost the target are \
           named in the captions and the tables. ([PNG](figures/vision-loop-limits.png))*\n\n";
    Ok(md)
}
