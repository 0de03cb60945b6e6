//! A scenario as the tuning crate's [`tuning::Design`]: the margins' and the tuning rules'
//! view of a validated scenario (`amca check`, `amca tune`, `cargo xtask tuning`). The
//! adapter lives here, on the scenario's side, so that `tuning` depends on the math
//! crates only.

use crate::laws::Mode;
use crate::scenario::{Scenario, ScenarioFile};
use tuning::{Design, Output};

impl Scenario {
    /// The scenario's true arm, camera, amplifier, rates and task, and the controller's
    /// camera belief and gains.
    pub fn design(&self) -> Design {
        let sc = self;
        let cfg = sc.controller_config();
        Design {
            theta: *sc.theta(),
            geometry: sc.geometry(),
            camera: *sc.camera(),
            alpha_lambda_hat: cfg.camera.alpha_lambda,
            output: match sc.mode() {
                Mode::Torque => Output::Torque {
                    k_a_hat: cfg.k_a_hat,
                },
                Mode::Voltage => Output::Voltage,
            },
            k_a: [sc.k_a()[0], sc.k_a()[1]],
            v_max: sc.v_max(),
            gains: cfg.gains,
            period: sc.period(),
            frame_rate: sc.frame_rate(),
            latency_frames: sc.latency_frames(),
            q0: sc.q0(),
            y0: sc.y0(),
            target: sc.target(),
            t_f: sc.t_f(),
            duration: sc.duration(),
        }
    }
}

impl Scenario {
    /// The discrete-time margins of the scenario over its task (docs/tuning.md), or why
    /// there are none (they are those of the AMCA law).
    pub fn margins(&self) -> Result<tuning::Margins, String> {
        let kind = self.controller_kind();
        if !kind.traits().amca_margins {
            return Err(format!(
                "the margins are those of the AMCA law; this scenario runs {}",
                kind.as_str()
            ));
        }
        if self.tracking() {
            return Err(format!(
                "the margins are derived along the quintic task; path = \"{}\" is checked against the sensor, the reach, the joint-speed limit and V_max only",
                self.path_kind().as_str()
            ));
        }
        tuning::margins(&self.design()).map_err(|e| e.to_string())
    }
}

/// What [`tune`] proposes: the file with the tuned gains, and the margins before and after.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuned {
    /// The scenario file as given, its `[gains]` replaced.
    pub file: ScenarioFile,
    /// The scenario's margins with its own gains.
    pub before: tuning::Margins,
    /// The margins with the tuned gains: every one within its safe value.
    pub after: tuning::Margins,
}

/// Why [`tune`] proposes nothing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TuneError {
    /// The scenario has no margins (another law), or the rules cannot apply to it.
    #[error("{0}")]
    Cannot(String),
    /// The best gains found still leave these margins above their safe values.
    #[error(
        "no gains meet every safe margin for this arm, amplifier, control period and camera rate; nothing written. What is wrong with the best gains found:\n  {}\nChange the task (a slower path, a faster camera or control period, a larger V_max) and tune again; the margins are what `amca check` shows.",
        .0.join("\n  ")
    )]
    Infeasible(Vec<String>),
}

/// The tuning rules of docs/tuning.md applied to `file` (`amca tune`, Python's
/// `amca.tune`): the tuned file when every margin it reports is within its safe value,
/// [`TuneError::Infeasible`] otherwise — never gains its own margins warn about.
pub fn tune(file: &ScenarioFile) -> Result<Tuned, TuneError> {
    let cannot = |e: &dyn std::fmt::Display| TuneError::Cannot(e.to_string());
    let sc = Scenario::build(file).map_err(|e| cannot(&e))?;
    let before = sc.margins().map_err(|e| cannot(&e))?;
    let gains = tuning::tune(&sc.design()).map_err(|e| cannot(&e))?;
    let mut tuned = file.clone();
    tuned.gains = gains;
    let after = Scenario::build(&tuned)
        .map_err(|e| cannot(&e))?
        .margins()
        .map_err(|e| cannot(&e))?;
    let unmet = after.warnings();
    if !unmet.is_empty() {
        return Err(TuneError::Infeasible(unmet));
    }
    Ok(Tuned {
        file: tuned,
        before,
        after,
    })
}

/// The margins as JSON (Python's `amca.check(...).margins`, `amca.tune`): each ρ with its
/// `value` (the worst over the task), `at_tau`, `at_q0`, `safe`, `limit` and `is_safe`;
/// the feasibility, the voltages, the sag and the loop rates; `warnings` as `amca check`
/// prints them. Not a number is `null`.
pub fn margins_json(m: &tuning::Margins) -> serde_json::Value {
    let margin = |r: &tuning::Margin| {
        serde_json::json!({
            "value": r.value,
            "at_tau": r.at_tau,
            "at_q0": r.at_q0,
            "safe": r.safe,
            "limit": r.limit,
            "is_safe": r.is_safe(),
        })
    };
    let f = &m.feasibility;
    serde_json::json!({
        "rho_h": margin(&m.rho_h),
        "rho_y": margin(&m.rho_y),
        "rho_a": margin(&m.rho_a),
        "rho_sigma": margin(&m.rho_sigma),
        "rho_v": margin(&m.rho_v),
        "path_volts": m.path_volts,
        "kick_volts": m.kick_volts,
        "gravity_sag_px": m.gravity_sag,
        "residual_px": m.residual,
        "adaptation_rate_final": m.adaptation_rate_final,
        "omega_s": m.omega_s,
        "delay_frames": m.delay_frames,
        "feasibility": {
            "required_torque": f.required_torque,
            "available_torque": f.available_torque,
            "at_tau": f.at_tau,
            "ratio": f.ratio(),
            "is_feasible": f.is_feasible(),
        },
        "warnings": m.warnings(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_margins_json_holds_each_margin_and_the_warnings_check_prints() {
        let file = ScenarioFile::from_toml_with("", &["camera.frame_rate=20".into()]).unwrap();
        let m = Scenario::build(&file).unwrap().margins().unwrap();
        let j = margins_json(&m);
        assert_eq!(j["rho_y"]["value"], m.rho_y.value);
        assert_eq!(j["rho_v"]["is_safe"], m.rho_v.is_safe());
        assert_eq!(j["feasibility"]["ratio"], m.feasibility.ratio());
        let warnings: Vec<String> = serde_json::from_value(j["warnings"].clone()).unwrap();
        assert_eq!(warnings, m.warnings());
        assert!(!warnings.is_empty(), "a 20 Hz camera warns");
        // What tune proposes meets every margin.
        let t = tune(&file).unwrap();
        assert!(t.after.warnings().is_empty());
        assert_eq!(t.before, m);
        let tight = ScenarioFile::from_toml_with("", &["amplifier.v_max=0.5".into()]).unwrap();
        assert!(matches!(tune(&tight), Err(TuneError::Infeasible(w)) if !w.is_empty()));
    }
}
