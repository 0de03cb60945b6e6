//! A scenario as the tuning crate's [`tuning::Design`]: the margins' and the tuning rules'
//! view of a validated scenario (`amca check`, `amca tune`, `cargo xtask tuning`). The
//! adapter lives here, on the scenario's side, so that `tuning` depends on the math
//! crates only.

use crate::laws::Mode;
use crate::scenario::Scenario;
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
