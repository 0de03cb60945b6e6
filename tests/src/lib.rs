//! Cross-crate integration tests of the AMCA workspace, and the small closed loop they
//! share: the controller of `amca` on the plant of `robot-model`, seen by the camera of
//! `camera-model`, following the path of `trajectory` — without the `sim` crate, so these
//! tests check the pieces against the theory independently of the simulator.

use amca::{Amca, Config, Controller, Measurement, Output, Signals, TorqueController};
use camera_model::Camera;
use nalgebra::{SVector, Vector2};
use robot_model::{PhysicalParams, Theta, TwoLinkArm, forward_dynamics, mass_matrix};
use trajectory::Quintic;

/// A closed loop with an ideal camera (a frame at every control instant), exact
/// calibration and torque applied exactly as commanded (no saturation).
pub struct IdealLoop {
    /// True plant parameters.
    pub theta: Theta,
    /// The camera (true = believed).
    pub camera: Camera,
    /// The controller.
    pub controller: TorqueController,
    /// The desired path.
    pub path: Quintic<2>,
    /// Joint state.
    pub q: Vector2<f64>,
    /// Joint velocity.
    pub qd: Vector2<f64>,
    /// Control period, s.
    pub h: f64,
    /// Steps taken.
    pub k: u64,
}

impl IdealLoop {
    /// The reference task with plant `params`, controller config `config` and θ̂(0).
    pub fn new(params: PhysicalParams, config: Config, theta_hat0: SVector<f64, 8>) -> Self {
        let camera = camera_model::CameraParams::default()
            .validate()
            .expect("default camera is valid");
        let q = Vector2::new(0.5, 1.3);
        let y0 = camera.project(&params.geometry().forward_kinematics(&q));
        let config = Config {
            camera: camera.scaling,
            ..config
        };
        Self {
            theta: params.base_parameters(),
            camera,
            controller: Controller::new(
                Amca::new(TwoLinkArm::new(params.geometry()), config, theta_hat0)
                    .expect("valid config"),
            ),
            path: Quintic::new(y0, y0 + Vector2::new(-50.0, 80.0), 3.0).expect("valid path"),
            q,
            qd: Vector2::zeros(),
            h: config.period,
            k: 0,
        }
    }

    /// One step: the controller at t_k, then RK4 (4 substeps) under the held torque.
    pub fn step(&mut self) -> Output<Signals<8>> {
        let t = self.k as f64 * self.h;
        let y = self.camera.project(
            &self
                .controller
                .law()
                .arm()
                .geometry
                .forward_kinematics(&self.q),
        );
        let m = Measurement {
            t,
            q: self.q,
            qd: self.qd,
            y,
            frame_time: t,
        };
        let out = self
            .controller
            .step(&m, &self.path.sample(t).into())
            .expect("no singularity on the task");
        let tau = out.signals.law;
        let theta = self.theta;
        let f = |q: &Vector2<f64>, qd: &Vector2<f64>| {
            forward_dynamics(&theta, q, qd, &tau).expect("physical parameters")
        };
        let dt = self.h / 4.0;
        for _ in 0..4 {
            let (q, qd) = (self.q, self.qd);
            let k1 = f(&q, &qd);
            let k2 = f(&(q + qd * (dt / 2.0)), &(qd + k1 * (dt / 2.0)));
            let qd2 = qd + k1 * (dt / 2.0);
            let k3 = f(&(q + qd2 * (dt / 2.0)), &(qd + k2 * (dt / 2.0)));
            let qd3 = qd + k2 * (dt / 2.0);
            let k4 = f(&(q + qd3 * dt), &(qd + k3 * dt));
            let qd4 = qd + k3 * dt;
            self.q += (qd + qd2 * 2.0 + qd3 * 2.0 + qd4) * (dt / 6.0);
            self.qd += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
        }
        self.k += 1;
        out
    }

    /// The Lyapunov function (44) at the instant `out` was computed:
    /// V = ½ s_rᵀ H(q) s_r + ½ θ̃ᵀ Γ⁻¹ θ̃, with q the state at that instant.
    pub fn lyapunov(&self, q: &Vector2<f64>, out: &Output<Signals<8>>) -> f64 {
        let sr = out.signals.s_r;
        let tt = out.signals.theta_hat - self.theta;
        0.5 * sr.dot(&(mass_matrix(&self.theta, q) * sr))
            + 0.5 * tt.norm_squared() / self.controller.law().config().gains.gamma
    }
}
