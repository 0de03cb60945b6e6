//! # tuning: discrete-time margins and gain rules for the AMCA visual servo
//!
//! Pure math over the arm ([`robot_model`]), the camera ([`camera_model`]) and the law's
//! gains ([`amca::Gains`]): no simulation. A [`Design`] describes one loop — the arm's θ,
//! the amplifier, the controller's camera belief, the control period h, the camera rate,
//! the task — and [`margins`] evaluates, over the task (sampled along the image path from
//! y(0) to y_f, each point mapped to joint space by the camera's unproject and the two-link
//! inverse kinematics with the elbow branch of q(0)):
//!
//! | margin | formula | unstable at | warned above |
//! |---|---|---|---|
//! | ρ_h, control period (spec §6) | h · max_eig \|μ\|²/Re μ, μ ∈ eig(H⁻¹ K_DP) | 2 | 1.5 |
//! | ρ_y, camera hold | Λ_y T / a(d) | 1 | 0.5 |
//! | ρ_a, adaptation vs camera | r_a T / a(d), r_a = γ λ_max(K_DP⁻¹ B Y Yᵀ) | 1 | 0.5 |
//! | ρ_σ, sliding terms vs camera | K_γ K_β T / a(d) | 1 | 0.5 |
//! | feasibility | max_path \|τ_i\| / (k_a,i V_max) | 1 | 1 |
//!
//! with K_DP = D + α̂_λ B K_p JᵀJ (B = K_a K̂_a⁻¹ in torque mode, K_a in voltage mode),
//! T = 1/f_cam, d = L + 1/(ω_s T) the effective delay in frames (latency L plus the inner
//! loop's lag, ω_s = min Re μ), and a(d) = 2 sin(π / (2 (2d + 1))) the critical gain of
//! x⁺ = x − a x₋d. `docs/tuning.md` derives each one and validates it against simulation.
//!
//! [`tune`] proposes gains from the same quantities.
//!
//! ## Example
//!
//! ```
//! use tuning::{Design, margins, tune};
//! let paper = Design::paper();
//! let m = margins(&paper).unwrap();
//! assert!((m.rho_h.at_q0 - 1.86).abs() < 0.01);           // spec §6
//! assert!(m.rho_h.value < m.rho_h.limit);
//! let gains = tune(&paper).unwrap();
//! assert!((gains.k_p[0] / 7.0 - 1.0).abs() < 0.25);       // the paper's arm keeps ~ its K_p
//! ```

pub use amca::Gains;

use camera_model::Camera;
use nalgebra::{Matrix2, Vector2};
use robot_model::{Geometry, Theta};
use std::fmt;

/// The controller's output stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Output {
    /// The law computes τ; V = K̂_a⁻¹ τ with the controller's amplifier belief.
    Torque {
        /// K̂_a, N·m/V.
        k_a_hat: [f64; 2],
    },
    /// The law computes volts (K_p in volts per px/s of Jᵀ R s_y).
    Voltage,
}

/// Everything the margins depend on: one arm, amplifier, camera, gains, rates and task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Design {
    /// The arm's base parameters θ (the design model: the true arm in a simulation).
    pub theta: Theta,
    /// Link lengths.
    pub geometry: Geometry,
    /// The true camera (for the task's inverse kinematics).
    pub camera: Camera,
    /// The controller's α̂_λ, px/m (the law's feedback is scaled by its belief).
    pub alpha_lambda_hat: f64,
    /// The output stage.
    pub output: Output,
    /// True amplifier gains K_a, N·m/V.
    pub k_a: [f64; 2],
    /// Amplifier input limit, V.
    pub v_max: f64,
    /// The law's gains.
    pub gains: Gains,
    /// Control period h, s.
    pub period: f64,
    /// Camera frame rate, Hz.
    pub frame_rate: f64,
    /// Camera latency, frames.
    pub latency_frames: u32,
    /// q(0), rad.
    pub q0: Vector2<f64>,
    /// y(0), px.
    pub y0: Vector2<f64>,
    /// y_f, px.
    pub target: Vector2<f64>,
    /// Duration of the quintic path, s.
    pub t_f: f64,
    /// Duration of the run, s (the time the adaptation has to remove the gravity sag).
    pub duration: f64,
}

impl Design {
    /// The reference design of the spec (sections 3.1–3.2): the paper's arm, gains, 1 kHz,
    /// 33 Hz, the reference task.
    pub fn paper() -> Self {
        let p = robot_model::PhysicalParams::default();
        let camera = camera_model::CameraParams::default()
            .validate()
            .unwrap_or_else(|_| unreachable!("the default camera is valid"));
        let q0 = Vector2::new(0.5, 1.3);
        let geometry = p.geometry();
        let y0 = camera.project(&geometry.forward_kinematics(&q0));
        Self {
            theta: p.base_parameters(),
            geometry,
            camera,
            alpha_lambda_hat: camera.scaling.alpha_lambda,
            output: Output::Torque {
                k_a_hat: [4.0, 2.5],
            },
            k_a: [4.0, 2.5],
            v_max: 10.0,
            gains: Gains::default(),
            period: 1e-3,
            frame_rate: 33.0,
            latency_frames: 0,
            q0,
            y0,
            target: y0 + Vector2::new(-50.0, 80.0),
            t_f: 3.0,
            duration: 10.0,
        }
    }

    /// B: the factor from the law's output to the joint torque, per joint (K_a K̂_a⁻¹ in
    /// torque mode, K_a in voltage mode).
    pub fn output_gain(&self) -> Vector2<f64> {
        match self.output {
            Output::Torque { k_a_hat } => {
                Vector2::new(self.k_a[0] / k_a_hat[0], self.k_a[1] / k_a_hat[1])
            }
            Output::Voltage => Vector2::from(self.k_a),
        }
    }

    /// The camera's frame period T = 1/f_cam, never shorter than h, s.
    pub fn frame_period(&self) -> f64 {
        (1.0 / self.frame_rate).max(self.period)
    }
}

/// Why the margins cannot be evaluated.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A point of the task is out of the arm's reach or at a singularity.
    Unreachable {
        /// The image point, px.
        y: [f64; 2],
        /// Why.
        reason: String,
    },
    /// A value the margins need is not positive and finite.
    Invalid {
        /// Its name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Unreachable { y, reason } => write!(
                f,
                "the task point ({:.1}, {:.1}) px cannot be reached: {reason}",
                y[0], y[1]
            ),
            Error::Invalid { name, value } => {
                write!(f, "{name} = {value}: must be positive and finite")
            }
        }
    }
}

impl std::error::Error for Error {}

/// One sample of the task: the image path point and its joint-space counterpart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskPoint {
    /// Path parameter t / t_f ∈ [0, 1].
    pub tau: f64,
    /// y_d, px.
    pub y: Vector2<f64>,
    /// q, rad (inverse kinematics, elbow branch of q(0)).
    pub q: Vector2<f64>,
    /// q̇ along the path, rad/s.
    pub qd: Vector2<f64>,
    /// q̈ along the path, rad/s².
    pub qdd: Vector2<f64>,
}

/// Number of samples of the task (path parameter 0, 1/24, …, 1).
pub const TASK_SAMPLES: usize = 25;

/// The two-link inverse kinematics of a point x (m) on the elbow branch `elbow` (the sign of
/// sin q2), with q1 taken nearest to `q1_near`.
pub fn inverse_kinematics(
    geometry: &Geometry,
    x: &Vector2<f64>,
    elbow: f64,
    q1_near: f64,
) -> Result<Vector2<f64>, String> {
    let (l1, l2) = (geometry.l1, geometry.l2);
    let r2 = x.norm_squared();
    let c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if c2.is_nan() || c2.abs() >= 1.0 {
        return Err(format!(
            "{:.4} m from the shoulder, outside the reach {:.4}–{:.4} m",
            r2.sqrt(),
            (l1 - l2).abs(),
            l1 + l2
        ));
    }
    let s2 = elbow.signum() * (1.0 - c2 * c2).sqrt();
    let q2 = s2.atan2(c2);
    let mut q1 = x[1].atan2(x[0]) - (l2 * s2).atan2(l1 + l2 * c2);
    let two_pi = 2.0 * std::f64::consts::PI;
    q1 += two_pi * ((q1_near - q1) / two_pi).round();
    Ok(Vector2::new(q1, q2))
}

/// The task point at path parameter `tau` = t/t_f ∈ [0, 1]: the quintic y_d from y(0) to
/// y_f, mapped to q (elbow branch of q(0), q1 nearest `q1_near`), q̇ and q̈.
pub fn task_point(d: &Design, tau: f64, q1_near: f64) -> Result<TaskPoint, Error> {
    let cam = &d.camera;
    let geo = &d.geometry;
    let dy = d.target - d.y0;
    // p(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its derivatives in t.
    let p = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
    let dp = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / d.t_f;
    let ddp = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (d.t_f * d.t_f);
    let y = d.y0 + dy * p;
    let unreachable = |reason: String| Error::Unreachable {
        y: [y[0], y[1]],
        reason,
    };
    let q = if tau == 0.0 {
        d.q0
    } else {
        inverse_kinematics(geo, &cam.unproject(&y), d.q0[1].sin(), q1_near).map_err(unreachable)?
    };
    let (qd, qdd) = joint_rates(cam, geo, &q, &(dy * dp), &(dy * ddp))
        .map_err(|e| unreachable(e.to_string()))?;
    Ok(TaskPoint { tau, y, q, qd, qdd })
}

/// q̇ and q̈ of the arm at `q` whose image feature moves with ẏ = `yd`, ÿ = `ydd` (px/s,
/// px/s²): ẏ = α R J q̇ (5) ⇒ q̇ = J⁻¹ R ẏ / α (R⁻¹ = R), and q̈ = J⁻¹ (R ÿ / α − J̇ q̇).
/// An error where J is singular.
pub fn joint_rates(
    cam: &Camera,
    geo: &Geometry,
    q: &Vector2<f64>,
    yd: &Vector2<f64>,
    ydd: &Vector2<f64>,
) -> Result<(Vector2<f64>, Vector2<f64>), robot_model::Error> {
    let alpha = cam.scaling.alpha_lambda;
    let r = cam.scaling.r_phi;
    let j_inv = geo.jacobian_inverse(q)?;
    let qd = j_inv * (r * yd) / alpha;
    let qdd = j_inv * (r * ydd / alpha - geo.jacobian_dot(q, &qd) * qd);
    Ok((qd, qdd))
}

/// Samples the task at [`TASK_SAMPLES`] evenly spaced path parameters.
pub fn task_points(d: &Design) -> Result<Vec<TaskPoint>, Error> {
    let mut out = Vec::with_capacity(TASK_SAMPLES);
    let mut q1 = d.q0[0];
    for i in 0..TASK_SAMPLES {
        let tau = i as f64 / (TASK_SAMPLES - 1) as f64;
        let p = task_point(d, tau, q1)?;
        q1 = p.q[0];
        out.push(p);
    }
    Ok(out)
}

/// The eigenvalues of a real 2×2 matrix, as (re, im) pairs.
pub fn eigenvalues_2x2(m: &Matrix2<f64>) -> [(f64, f64); 2] {
    let tr = m[(0, 0)] + m[(1, 1)];
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    let half = 0.5 * tr;
    let disc = half * half - det;
    if disc >= 0.0 {
        let r = disc.sqrt();
        [(half + r, 0.0), (half - r, 0.0)]
    } else {
        let r = (-disc).sqrt();
        [(half, r), (half, -r)]
    }
}

/// K_DP = D + α̂_λ B K_p JᵀJ at q (spec §6; B = K_a K̂_a⁻¹ or K_a).
pub fn k_dp(d: &Design, q: &Vector2<f64>) -> Matrix2<f64> {
    let j = d.geometry.jacobian(q);
    let b = d.output_gain();
    let gain = Matrix2::from_diagonal(&Vector2::new(b[0] * d.gains.k_p[0], b[1] * d.gains.k_p[1]));
    robot_model::friction_matrix(&d.theta) + gain * (j.transpose() * j) * d.alpha_lambda_hat
}

/// h · max over eig(H⁻¹ K_DP) of |μ|²/Re μ at q (= h λ_max for real eigenvalues; the
/// discrete mode 1 − h μ is stable iff this is < 2), and the slowest Re μ (ω_s, 1/s).
pub fn rho_h_at(d: &Design, q: &Vector2<f64>) -> (f64, f64) {
    let h_mat = robot_model::mass_matrix(&d.theta, q);
    let m = h_mat
        .try_inverse()
        .map_or(Matrix2::from_element(f64::NAN), |hi| hi * k_dp(d, q));
    let mut rho: f64 = 0.0;
    let mut slowest = f64::INFINITY;
    for (re, im) in eigenvalues_2x2(&m) {
        let v = if re > 0.0 {
            (re * re + im * im) / re
        } else {
            f64::INFINITY
        };
        rho = rho.max(d.period * v);
        slowest = slowest.min(re);
    }
    (rho, slowest)
}

/// The adaptation's quasi-static rate r_a = γ λ_max(K_DP⁻¹ B Y Yᵀ) at a task point, 1/s
/// (Y the mode's regressor at (q, q̇, q̇_r = q̇, q̈_r = q̈)).
pub fn adaptation_rate_at(d: &Design, p: &TaskPoint) -> f64 {
    let y = robot_model::regressor(&p.q, &p.qd, &p.qd, &p.qdd);
    let yyt = match d.output {
        Output::Torque { .. } => y * y.transpose(),
        Output::Voltage => {
            let yv = robot_model::voltage_regressor(&y);
            yv * yv.transpose()
        }
    };
    let b = Matrix2::from_diagonal(&d.output_gain());
    let Some(k_inv) = k_dp(d, &p.q).try_inverse() else {
        return f64::INFINITY;
    };
    let m = k_inv * b * yyt;
    let [(r0, i0), (r1, i1)] = eigenvalues_2x2(&m);
    d.gains.gamma * (r0 * r0 + i0 * i0).sqrt().max((r1 * r1 + i1 * i1).sqrt())
}

/// ‖Δy‖ at rest at q with θ̂ = 0 and σ = 0: the law's feedback alone holds gravity,
/// −B K_p Jᵀ R Λ_y Δy = g(q), so Δy = −Λ_y⁻¹ R J⁻ᵀ (B K_p)⁻¹ g(q), px.
pub fn gravity_sag(d: &Design, q: &Vector2<f64>) -> f64 {
    let b = d.output_gain();
    let g = robot_model::gravity_torque(&d.theta, q);
    let u = Vector2::new(
        g[0] / (b[0] * d.gains.k_p[0]),
        g[1] / (b[1] * d.gains.k_p[1]),
    );
    let Some(j_inv_t) = d.geometry.jacobian(q).transpose().try_inverse() else {
        return f64::INFINITY;
    };
    let v = d.camera.scaling.r_phi * (j_inv_t * u);
    Vector2::new(v[0] / d.gains.lambda_y[0], v[1] / d.gains.lambda_y[1]).norm()
}

/// The gravity sag left after the run's duration of adaptation at task point `p`: with
/// s_r fast, the torque error e = B Y θ̃ obeys ė = −γ B Y Yᵀ K_DP⁻¹ e from e(0) = −g (θ̂ = 0);
/// the residual is the sag map of [`gravity_sag`] applied to e(duration), px.
pub fn residual_sag(d: &Design, p: &TaskPoint) -> f64 {
    let y = robot_model::regressor(
        &p.q,
        &Vector2::zeros(),
        &Vector2::zeros(),
        &Vector2::zeros(),
    );
    let b = Matrix2::from_diagonal(&d.output_gain());
    let yyt = match d.output {
        Output::Torque { .. } => y * y.transpose(),
        Output::Voltage => {
            let yv = robot_model::voltage_regressor(&y);
            // In voltage mode the regressor acts in volts: e = K_a Y_v θ̃_v.
            yv * yv.transpose()
        }
    };
    let Some(k_inv) = k_dp(d, &p.q).try_inverse() else {
        return f64::INFINITY;
    };
    let m = b * yyt * k_inv * (d.gains.gamma * d.duration);
    let e = (-m).exp() * robot_model::gravity_torque(&d.theta, &p.q);
    let b_vec = d.output_gain();
    let u = Vector2::new(
        e[0] / (b_vec[0] * d.gains.k_p[0]),
        e[1] / (b_vec[1] * d.gains.k_p[1]),
    );
    let Some(j_inv_t) = d.geometry.jacobian(&p.q).transpose().try_inverse() else {
        return f64::INFINITY;
    };
    let v = d.camera.scaling.r_phi * (j_inv_t * u);
    Vector2::new(v[0] / d.gains.lambda_y[0], v[1] / d.gains.lambda_y[1]).norm()
}

/// The critical gain a(d) of x_{n+1} = x_n − a x_{n−d}: 2 sin(π / (2 (2d + 1))) (exact for
/// integer d ≥ 0; used with the fractional effective delay of the inner loop).
pub fn critical_gain(delay_frames: f64) -> f64 {
    2.0 * (std::f64::consts::PI / (2.0 * (2.0 * delay_frames.max(0.0) + 1.0))).sin()
}

/// One margin: its worst value over the task, where, and the values it is judged against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margin {
    /// The worst (largest) value over the task.
    pub value: f64,
    /// Its value at q(0).
    pub at_q0: f64,
    /// Path parameter t/t_f where the worst value occurs.
    pub at_tau: f64,
    /// Where the loop stops working (theory).
    pub limit: f64,
    /// The largest value considered safe (`amca check` warns above it).
    pub safe: f64,
}

impl Margin {
    fn new(limit: f64, safe: f64) -> Self {
        Self {
            value: f64::NEG_INFINITY,
            at_q0: f64::NAN,
            at_tau: 0.0,
            limit,
            safe,
        }
    }

    fn add(&mut self, tau: f64, v: f64) {
        if tau == 0.0 {
            self.at_q0 = v;
        }
        if v > self.value || v.is_nan() {
            self.value = v;
            self.at_tau = tau;
        }
    }

    /// Whether the worst value is within the safe bound.
    pub fn is_safe(&self) -> bool {
        self.value <= self.safe * (1.0 + 1e-9)
    }

    /// Whether the worst value is within the theoretical stability limit.
    pub fn is_stable(&self) -> bool {
        self.value < self.limit
    }
}

/// Whether the amplifiers can move the arm along the task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feasibility {
    /// max over the path of |τ_i| = |H q̈ + C q̇ + D q̇ + g|_i, N·m.
    pub required_torque: [f64; 2],
    /// k_a,i V_max, N·m.
    pub available_torque: [f64; 2],
    /// Path parameter where each joint's peak occurs.
    pub at_tau: [f64; 2],
}

impl Feasibility {
    /// Required over available, the worse joint.
    pub fn ratio(&self) -> f64 {
        (self.required_torque[0] / self.available_torque[0])
            .max(self.required_torque[1] / self.available_torque[1])
    }

    /// Whether both joints' peaks are within the amplifiers' reach.
    pub fn is_feasible(&self) -> bool {
        self.ratio() <= 1.0
    }
}

/// The margins of a design over its task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    /// ρ_h = h λ_max(H⁻¹ K_DP) (spec §6): the control period against the s_r loop.
    pub rho_h: Margin,
    /// ρ_y = Λ_y T / a(d): the camera hold against the position loop.
    pub rho_y: Margin,
    /// ρ_a = r_a T / a(d): the camera hold against the adaptation loop.
    pub rho_a: Margin,
    /// ρ_σ = K_γ K_β T / a(d): the camera hold against the sliding-term loop.
    pub rho_sigma: Margin,
    /// ρ_v = max_i (V_path,i + V_kick,i) / V_max: the voltage the path needs plus the kick
    /// of each frame update (Δs = Λ_y ẏ_d T) against the amplifier limit.
    pub rho_v: Margin,
    /// max over the path of the voltage the path's torque needs, per joint, V.
    pub path_volts: [f64; 2],
    /// max over the path of the frame-update kick K_p |Jᵀ R Λ_y ẏ_d T|, per joint, V.
    pub kick_volts: [f64; 2],
    /// ‖Δy‖ the arm sags at y_f with θ̂ = 0: Λ_y⁻¹ R J⁻ᵀ (B K_p)⁻¹ g(q_f), px.
    pub gravity_sag: f64,
    /// The adaptation's rate at y_f, r_a(q_f), 1/s.
    pub adaptation_rate_final: f64,
    /// The sag left at the end of the run by the quasi-static adaptation at y_f,
    /// ‖Λ_y⁻¹ R J⁻ᵀ (B K_p)⁻¹ exp(−γ B Y Yᵀ K_DP⁻¹ · duration) g(q_f)‖, px.
    pub residual: f64,
    /// The slowest s_r-loop rate ω_s = min Re eig(H⁻¹ K_DP) over the task, 1/s.
    pub omega_s: f64,
    /// The effective delay of the image loop d = L + 1/(ω_s T), frames.
    pub delay_frames: f64,
    /// The amplifiers against the path's torques.
    pub feasibility: Feasibility,
}

/// ρ_h warns above this (a gain margin of 2/1.5: a 33 % overestimate of α̂_λ K_p is still
/// stable).
pub const RHO_H_SAFE: f64 = 1.5;
/// ρ_y, ρ_a, ρ_σ warn above this (half the critical gain: 6 dB gain margin).
pub const RHO_CAMERA_SAFE: f64 = 0.5;
/// ρ_v warns above this (20 % of V_max kept for the adaptive transient and disturbances).
pub const RHO_V_SAFE: f64 = 0.8;
/// The predicted residual sag warns above this, px (the verdict's 1 px tolerance).
pub const RESIDUAL_SAFE: f64 = 1.0;

impl Margins {
    /// One line per margin outside its safe value, in plain words.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        let f = &self.feasibility;
        if !f.is_feasible() {
            w.push(format!(
                "infeasible: the task needs {:.2} and {:.2} N·m (gravity and the path's peak) but the amplifiers give at most {:.2} and {:.2} N·m (K_a V_max)",
                f.required_torque[0],
                f.required_torque[1],
                f.available_torque[0],
                f.available_torque[1]
            ));
        }
        for (name, m, what) in [
            (
                "ρ_h",
                &self.rho_h,
                "the control period is too long for K_p on this arm (lower gains.k_p)",
            ),
            (
                "ρ_y",
                &self.rho_y,
                "the camera is too slow for Λ_y (lower gains.lambda_y)",
            ),
            (
                "ρ_a",
                &self.rho_a,
                "the camera is too slow for the adaptation gain (lower gains.gamma)",
            ),
            (
                "ρ_σ",
                &self.rho_sigma,
                "the camera is too slow for K_γ K_β (lower gains.k_gamma)",
            ),
            (
                "ρ_v",
                &self.rho_v,
                "the frame updates kick the command into saturation (lower gains.lambda_y or gains.k_p)",
            ),
        ] {
            if !m.is_safe() {
                w.push(format!(
                    "{name} = {:.3} at t/t_f = {:.2} is above the safe {} (unstable at {}): {what}",
                    m.value, m.at_tau, m.safe, m.limit
                ));
            }
        }
        if self.residual > RESIDUAL_SAFE {
            w.push(format!(
                "the adaptation is too slow to remove the gravity sag ({:.2} px with θ̂ = 0) within the run: {:.2} px predicted at the end (raise gains.gamma)",
                self.gravity_sag, self.residual
            ));
        }
        w
    }

    /// A table of the margins, one per line (what `amca check` prints).
    pub fn table(&self) -> String {
        let mut t = String::new();
        t += "margin                         worst   at t/t_f     at q(0)    safe   limit\n";
        for (name, m) in [
            ("ρ_h  control period", &self.rho_h),
            ("ρ_y  camera hold / Λ_y", &self.rho_y),
            ("ρ_a  camera hold / Γ", &self.rho_a),
            ("ρ_σ  camera hold / K_γ K_β", &self.rho_sigma),
            ("ρ_v  voltage + frame kick", &self.rho_v),
        ] {
            t += &format!(
                "{name:<28} {:>8.4} {:>10.2} {:>11.4} {:>7} {:>7}{}\n",
                m.value,
                m.at_tau,
                m.at_q0,
                m.safe,
                m.limit,
                if m.is_safe() { "" } else { "  <- above safe" }
            );
        }
        let f = &self.feasibility;
        t += &format!(
            "torque needed (N·m)          {:>8.3} {:>8.3}   available {:.3} {:.3}{}\n",
            f.required_torque[0],
            f.required_torque[1],
            f.available_torque[0],
            f.available_torque[1],
            if f.is_feasible() {
                ""
            } else {
                "  <- infeasible"
            }
        );
        t += &format!(
            "voltage path / kick (V)      {:>8.3} {:>8.3} / {:.3} {:.3}\n",
            self.path_volts[0], self.path_volts[1], self.kick_volts[0], self.kick_volts[1]
        );
        t += &format!(
            "gravity sag, residual (px)   {:>8.3} {:>8.3}   (adaptation rate at y_f {:.4} 1/s)\n",
            self.gravity_sag, self.residual, self.adaptation_rate_final
        );
        t += &format!(
            "s_r-loop rate ω_s (1/s)      {:>8.2}   effective image-loop delay {:.3} frames",
            self.omega_s, self.delay_frames
        );
        t
    }
}

fn check_positive(name: &'static str, value: f64) -> Result<(), Error> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::Invalid { name, value })
    }
}

/// Evaluates every margin of `d` over its task.
pub fn margins(d: &Design) -> Result<Margins, Error> {
    check_positive("period", d.period)?;
    check_positive("frame_rate", d.frame_rate)?;
    check_positive("t_f", d.t_f)?;
    check_positive("v_max", d.v_max)?;
    check_positive("alpha_lambda_hat", d.alpha_lambda_hat)?;
    check_positive("duration", d.duration)?;
    let points = task_points(d)?;
    let t = d.frame_period();
    let g = &d.gains;
    let law_to_volts = match d.output {
        Output::Torque { k_a_hat } => Vector2::new(1.0 / k_a_hat[0], 1.0 / k_a_hat[1]),
        Output::Voltage => Vector2::new(1.0, 1.0),
    };
    let cam = &d.camera.scaling;
    let mut rho_v = Margin::new(1.0, RHO_V_SAFE);
    let mut path_volts = [0.0f64; 2];
    let mut kick_volts = [0.0f64; 2];
    let mut rho_h = Margin::new(2.0, RHO_H_SAFE);
    let mut omega_s = f64::INFINITY;
    let mut r_a = Vec::with_capacity(points.len());
    let mut feas = Feasibility {
        required_torque: [0.0; 2],
        available_torque: [d.k_a[0] * d.v_max, d.k_a[1] * d.v_max],
        at_tau: [0.0; 2],
    };
    for p in &points {
        let (rho, slowest) = rho_h_at(d, &p.q);
        rho_h.add(p.tau, rho);
        omega_s = omega_s.min(slowest);
        r_a.push((p.tau, adaptation_rate_at(d, p)));
        let tau = robot_model::inverse_dynamics(&d.theta, &p.q, &p.qd, &p.qd, &p.qdd);
        // The frame kick: s jumps by Λ_y ẏ_d T at each new frame, the law by
        // −K_p Jᵀ R Λ_y ẏ_d T (spec (22) with s_y = s − s_d + K_γ σ).
        let j = d.geometry.jacobian(&p.q);
        let y_dot = cam.image_velocity(&(j * p.qd));
        let ds = Vector2::new(g.lambda_y[0] * y_dot[0], g.lambda_y[1] * y_dot[1]) * t;
        let kick_law = j.transpose() * (cam.r_phi * ds);
        let mut worst: f64 = 0.0;
        for i in 0..2 {
            if tau[i].abs() > feas.required_torque[i] {
                feas.required_torque[i] = tau[i].abs();
                feas.at_tau[i] = p.tau;
            }
            let v_path = tau[i].abs() / d.k_a[i];
            let v_kick = (g.k_p[i] * kick_law[i] * law_to_volts[i]).abs();
            path_volts[i] = path_volts[i].max(v_path);
            kick_volts[i] = kick_volts[i].max(v_kick);
            worst = worst.max((v_path + v_kick) / d.v_max);
        }
        rho_v.add(p.tau, worst);
    }
    let delay = f64::from(d.latency_frames)
        + if omega_s > 0.0 {
            1.0 / (omega_s * t)
        } else {
            f64::INFINITY
        };
    let a = critical_gain(delay);
    let mut rho_y = Margin::new(1.0, RHO_CAMERA_SAFE);
    let mut rho_a = Margin::new(1.0, RHO_CAMERA_SAFE);
    let mut rho_sigma = Margin::new(1.0, RHO_CAMERA_SAFE);
    let lambda = g.lambda_y[0].max(g.lambda_y[1]);
    let sliding = (g.k_gamma[0] * g.k_beta[0]).max(g.k_gamma[1] * g.k_beta[1]);
    let adaptation_rate_final = r_a.last().map_or(0.0, |x| x.1);
    for (tau, r) in r_a {
        rho_y.add(tau, lambda * t / a);
        rho_a.add(tau, r * t / a);
        rho_sigma.add(tau, sliding * t / a);
    }
    let (gravity_sag, residual) = points
        .last()
        .map_or((0.0, 0.0), |p| (gravity_sag(d, &p.q), residual_sag(d, p)));
    Ok(Margins {
        rho_h,
        rho_y,
        rho_a,
        rho_sigma,
        rho_v,
        path_volts,
        kick_volts,
        gravity_sag,
        adaptation_rate_final,
        residual,
        omega_s,
        delay_frames: delay,
        feasibility: feas,
    })
}

/// Targets of the tuning rules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TuneTargets {
    /// ρ_h the tuned K_p aims at.
    pub rho_h: f64,
    /// ρ_y the tuned Λ_y may reach at most.
    pub rho_y: f64,
    /// ρ_a the tuned Γ may reach at most.
    pub rho_a: f64,
    /// The s_r loop must be this many times faster than Λ_y (ω_s ≥ ratio · Λ_y).
    pub separation: f64,
    /// ρ_v the tuned Λ_y may reach at most.
    pub rho_v: f64,
    /// The predicted residual sag the tuned Γ aims at, px.
    pub residual: f64,
    /// The frame-kick rule lowers Λ_y no further than this, 1/s (below it the position
    /// loop is too slow to settle within the run).
    pub lambda_min: f64,
}

impl Default for TuneTargets {
    fn default() -> Self {
        Self {
            rho_h: RHO_H_SAFE,
            rho_y: 0.25,
            rho_a: 0.25,
            separation: 5.0,
            rho_v: RHO_V_SAFE,
            residual: 0.7,
            lambda_min: 1.0,
        }
    }
}

/// Proposes gains for `d`'s arm, amplifier, period and camera rate with the default
/// targets (see [`tune_with`]).
pub fn tune(d: &Design) -> Result<Gains, Error> {
    tune_with(d, &TuneTargets::default())
}

/// Proposes gains by the rules of `docs/tuning.md`, starting from `d.gains` (normally the
/// paper's):
///
/// 1. K_p ← c K_p with c such that ρ_h = ρ_h* (bisection: ρ_h increases with c);
/// 2. Λ_y ← min(Λ_y, ρ_y* a(d) / T, ω_s / separation); then, if the frame kick does not
///    fit in ρ_v* V_max beside the path's voltage, Λ_y ← max(c Λ_y, min(Λ_y, λ_min)) with
///    the c (≥ 0.1) that makes it fit (a few brief kick saturations are better than a
///    position loop too slow to settle);
/// 3. Γ ← Γ · λ_H / λ_H,paper (the adaptation speed relative to the size of θ), raised
///    until the predicted residual gravity sag at the end of the run is ≤ the target,
///    then capped so ρ_a ≤ ρ_a*;
/// 4. K_γ scaled with Λ_y (the σ term keeps its weight against the position term); K_β
///    and k unchanged.
pub fn tune_with(d: &Design, targets: &TuneTargets) -> Result<Gains, Error> {
    let mut out = *d;
    let base = d.gains;
    // 1. K_p = c K_p,0 with ρ_h(c) = ρ_h*: ρ_h is increasing in c (D does not scale with
    //    it), so bisect on c.
    let rho_at = |c: f64| -> Result<f64, Error> {
        let mut x = *d;
        x.gains.k_p = [base.k_p[0] * c, base.k_p[1] * c];
        Ok(margins(&x)?.rho_h.value)
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    while rho_at(hi)? < targets.rho_h && hi < 1e6 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if rho_at(mid)? < targets.rho_h {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // lo: the largest c found with ρ_h below the target (0 only when friction alone
    // exceeds it; then a token K_p of 1e-6 of the original is kept).
    let c = lo.max(1e-6);
    out.gains.k_p = [base.k_p[0] * c, base.k_p[1] * c];
    // 2. Λ_y within the camera hold and below the inner loop; then the frame kick (∝ K_p Λ_y)
    //    inside the voltage the path leaves: Λ_y scaled by the c that makes it fit.
    let m = margins(&out)?;
    let t = out.frame_period();
    let a = critical_gain(m.delay_frames);
    let lambda_cap = (targets.rho_y * a / t).min(m.omega_s / targets.separation);
    let scale_y = |l: f64| l.min(lambda_cap).max(1e-3);
    out.gains.lambda_y = [scale_y(base.lambda_y[0]), scale_y(base.lambda_y[1])];
    let m = margins(&out)?;
    let mut c: f64 = 1.0;
    for i in 0..2 {
        if m.kick_volts[i] > 0.0 {
            let room = targets.rho_v * out.v_max - m.path_volts[i];
            c = c.min(room / m.kick_volts[i]);
        }
    }
    // Never below a tenth: past that the path's own voltage is the problem, not the kick.
    let c = c.clamp(0.1, 1.0);
    // Λ_y takes all of c: cutting K_p instead (kick and sag both ∝ K_p Λ_y) was measured
    // worse on the family of arms (docs/tuning.md): the softer s_r loop saturates during
    // the adaptive transient.
    let floor = |l: f64| (l * c).max(l.min(targets.lambda_min));
    out.gains.lambda_y = [floor(out.gains.lambda_y[0]), floor(out.gains.lambda_y[1])];
    let ly = out.gains.lambda_y[0] / base.lambda_y[0];
    // 4. K_γ with Λ_y.
    out.gains.k_gamma = [base.k_gamma[0] * ly, base.k_gamma[1] * ly];
    // 3. Γ with the inertia scale; raised until the gravity sag is adapted away within the
    //    run (residual ≤ target), then capped so ρ_a ≤ ρ_a*.
    let (_, big_h) = robot_model::inertia_bounds(&d.theta);
    let (_, big_h_paper) =
        robot_model::inertia_bounds(&robot_model::PhysicalParams::default().base_parameters());
    out.gains.gamma = base.gamma * (big_h / big_h_paper);
    // The residual decreases with γ: bisect on γ between the scaled value and the ρ_a cap.
    let m = margins(&out)?;
    let gamma0 = out.gains.gamma;
    let cap = if m.rho_a.value > 0.0 {
        gamma0 * targets.rho_a / m.rho_a.value
    } else {
        gamma0
    };
    if m.residual > targets.residual && cap > gamma0 {
        let residual_at = |gamma: f64| -> Result<f64, Error> {
            let mut x = out;
            x.gains.gamma = gamma;
            Ok(margins(&x)?.residual)
        };
        let (mut lo, mut hi) = (gamma0, cap);
        if residual_at(hi)? > targets.residual {
            lo = hi;
        } else {
            for _ in 0..50 {
                let mid = (lo * hi).sqrt();
                if residual_at(mid)? > targets.residual {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo = hi;
        }
        out.gains.gamma = lo;
    }
    let m = margins(&out)?;
    if m.rho_a.value > targets.rho_a {
        out.gains.gamma *= targets.rho_a / m.rho_a.value;
    }
    // Four significant digits, rounded towards zero (a lower gain only adds margin).
    let g = &mut out.gains;
    for v in g
        .k_p
        .iter_mut()
        .chain(g.lambda_y.iter_mut())
        .chain(g.k_gamma.iter_mut())
        .chain(std::iter::once(&mut g.gamma))
    {
        *v = round_down(*v, 4);
    }
    Ok(out.gains)
}

/// `x > 0` to `digits` significant digits, never above x by more than 1e-9 relative
/// (nearest, unless that rounds up: then towards zero).
pub fn round_down(x: f64, digits: i32) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.log10().floor() as i32);
    let nearest = (x * scale).round() / scale;
    let r = if nearest <= x * (1.0 + 1e-9) {
        nearest
    } else {
        (x * scale).floor() / scale
    };
    if r > 0.0 { r } else { x }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_rho_h_at_q0_is_the_spec_value() {
        let m = margins(&Design::paper()).unwrap();
        // Spec §6: 1.86 at q(0).
        assert!((m.rho_h.at_q0 - 1.86).abs() < 0.005, "{}", m.rho_h.at_q0);
        assert!(m.feasibility.is_feasible());
    }

    #[test]
    fn inverse_kinematics_inverts_forward_kinematics() {
        let g = Design::paper().geometry;
        for q in [
            Vector2::new(0.5, 1.3),
            Vector2::new(-0.4, -2.0),
            Vector2::new(2.5, 0.3),
        ] {
            let x = g.forward_kinematics(&q);
            let back = inverse_kinematics(&g, &x, q[1].sin(), q[0]).unwrap();
            assert!((back - q).norm() < 1e-9, "{q} -> {back}");
        }
        assert!(inverse_kinematics(&g, &Vector2::new(1.0, 0.0), 1.0, 0.0).is_err());
    }

    #[test]
    fn task_velocities_are_the_derivatives_of_the_task_positions() {
        let d = Design::paper();
        let dt = 1e-4; // s; central differences, error O(dt²) ≪ the tolerance
        for i in 1..20 {
            let tau = i as f64 / 20.0;
            let p = task_point(&d, tau, d.q0[0]).unwrap();
            let a = task_point(&d, tau - dt / d.t_f, d.q0[0]).unwrap();
            let b = task_point(&d, tau + dt / d.t_f, d.q0[0]).unwrap();
            let fd = (b.q - a.q) / (2.0 * dt);
            assert!((fd - p.qd).norm() < 1e-7, "{tau}: {fd} vs {}", p.qd);
            let fdd = (b.qd - a.qd) / (2.0 * dt);
            assert!((fdd - p.qdd).norm() < 1e-6, "{tau}: {fdd} vs {}", p.qdd);
        }
        let last = task_points(&d).unwrap()[TASK_SAMPLES - 1];
        let y_end = d.camera.project(&d.geometry.forward_kinematics(&last.q));
        assert!((y_end - d.target).norm() < 1e-9);
    }

    #[test]
    fn round_down_keeps_four_digits_and_never_rounds_up() {
        assert_eq!(round_down(5.644223, 4), 5.644);
        assert_eq!(round_down(0.000554284, 4), 0.0005542);
        assert_eq!(round_down(30.0, 4), 30.0);
        assert_eq!(round_down(29.999999999999996, 4), 30.0);
        assert_eq!(round_down(1.23456, 4), 1.234);
    }

    #[test]
    fn eigenvalues_match_trace_and_determinant() {
        let m = Matrix2::new(1.0, 2.0, -3.0, 0.5);
        let [(a, b), (c, e)] = eigenvalues_2x2(&m);
        assert!((a + c - 1.5).abs() < 1e-12 && (b + e).abs() < 1e-12);
        assert!(((a * c - b * e) - (0.5 + 6.0)).abs() < 1e-12);
    }

    #[test]
    fn critical_gain_is_exact_for_integer_delays() {
        // x⁺ = x − a x₋d: d = 0 → 2, d = 1 → 1 (z² − z + a: |z|² = a).
        assert!((critical_gain(0.0) - 2.0).abs() < 1e-12);
        assert!((critical_gain(1.0) - 1.0).abs() < 1e-12);
        // d = 2: spectral radius 1 exactly at a(2) for z³ − z² + a (companion matrix).
        let a = critical_gain(2.0);
        let spectral = |a: f64| {
            let m = nalgebra::Matrix3::new(1.0, 0.0, -a, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
            m.complex_eigenvalues()
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max)
        };
        assert!((spectral(a) - 1.0).abs() < 1e-9, "{}", spectral(a));
        assert!(spectral(0.95 * a) < 1.0 && spectral(1.05 * a) > 1.0);
    }

    #[test]
    fn paper_arm_keeps_about_the_paper_gains() {
        let d = Design::paper();
        let g = tune(&d).unwrap();
        let m0 = margins(&d).unwrap();
        let mut tuned = d;
        tuned.gains = g;
        let m1 = margins(&tuned).unwrap();
        assert!(
            m1.rho_h.value <= RHO_H_SAFE && m1.rho_h.value > RHO_H_SAFE - 0.01,
            "{}",
            m1.rho_h.value
        );
        assert!(m1.warnings().is_empty(), "{:?}", m1.warnings());
        assert!(
            m1.residual <= TuneTargets::default().residual + 1e-3,
            "{}",
            m1.residual
        );
        // K_p only as much lower as ρ_h's worst value asks.
        let ratio = g.k_p[0] / d.gains.k_p[0];
        assert!(
            (ratio - RHO_H_SAFE / m0.rho_h.value).abs() < 0.002,
            "{ratio}"
        );
        assert_eq!(g.k_p[0], 5.644);
        assert_eq!(g.lambda_y, d.gains.lambda_y);
        // Γ raised a little so the (lower-K_p) arm still adapts its sag away in 10 s.
        assert!(
            g.gamma >= d.gains.gamma && g.gamma < 1.5 * d.gains.gamma,
            "{}",
            g.gamma
        );
    }

    #[test]
    fn a_tenth_of_the_inertia_needs_a_tenth_of_k_p() {
        // Spec §6: with D scaled too, H⁻¹ K_DP scales by 10 when H and K_p/10 are scaled.
        let mut d = Design::paper();
        let mut light = d;
        light.theta *= 0.1;
        light.gains.k_p = [0.7, 0.7];
        let (a, _) = rho_h_at(&d, &d.q0);
        let (b, _) = rho_h_at(&light, &d.q0);
        assert!((a - b).abs() < 1e-9, "{a} {b}");
        d.gains.k_p = [14.0, 14.0];
        assert!(rho_h_at(&d, &d.q0).0 > 2.0);
    }
}
