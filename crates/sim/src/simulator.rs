//! The closed loop of spec 2.2: camera frames on their own clock, the controller at h, the
//! plant integrated under a held command.

use crate::record::{MAX_THETA, Recorder, StepRecord, Summary, SummaryAccumulator};
use crate::scenario::{ControllerKind, Integrator, Mode, Scenario};
use crate::{MAX_LATENCY_FRAMES, SimError};
use amca::baselines::PdGravity;
use amca::{Controller, Measurement, Reference, TorqueController, VoltageController};
use nalgebra::{SVector, Vector2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use robot_model::{ArmModel, Trig, TwoLinkArm, TwoLinkVoltageArm, forward_dynamics_trig};
use std::time::Instant;
use trajectory::Quintic;

/// The controller a scenario selects.
#[derive(Debug, Clone)]
enum AnyController {
    Torque(Box<TorqueController>),
    Voltage(Box<VoltageController>),
    Pd(PdGravity<TwoLinkArm, 8>),
}

/// What every controller returns to the loop.
struct Command {
    volts: Vector2<f64>,
    saturated: [bool; 2],
    theta_hat: [f64; MAX_THETA],
    n_theta: usize,
}

impl<const P: usize> From<&amca::Output<P>> for Command {
    #[inline]
    fn from(o: &amca::Output<P>) -> Self {
        Command {
            volts: o.volts,
            saturated: o.saturated,
            theta_hat: pad(&o.signals.theta_hat),
            n_theta: P,
        }
    }
}

fn pad<const P: usize>(v: &SVector<f64, P>) -> [f64; MAX_THETA] {
    let mut out = [0.0; MAX_THETA];
    out[..P].copy_from_slice(v.as_slice());
    out
}

impl AnyController {
    fn new(sc: &Scenario) -> Result<Self, SimError> {
        let geo = sc.geometry();
        let cfg = sc.controller;
        let file = &sc.file;
        Ok(match (file.controller.kind, file.controller.mode) {
            (ControllerKind::PdGravity, _) => AnyController::Pd(PdGravity::new(
                TwoLinkArm::new(geo),
                cfg.camera,
                file.pd_gains.k_p,
                file.pd_gains.k_v,
                SVector::from_column_slice(&sc.theta_hat0),
                file.amplifier.k_a_hat,
                cfg.v_max,
            )?),
            (_, Mode::Torque) => AnyController::Torque(Box::new(Controller::new(
                TwoLinkArm::new(geo),
                cfg,
                SVector::from_column_slice(&sc.theta_hat0),
            )?)),
            (_, Mode::Voltage) => AnyController::Voltage(Box::new(Controller::new(
                TwoLinkVoltageArm::new(geo),
                cfg,
                SVector::from_column_slice(&sc.theta_hat0),
            )?)),
        })
    }

    /// The command at t_k without the Euler update (coupled integration), latching s(0).
    fn evaluate_latching(
        &mut self,
        m: &Measurement,
        r: &Reference,
    ) -> Result<Command, amca::Error> {
        fn latch<A: ArmModel<P>, const P: usize>(
            c: &mut Controller<A, P>,
            m: &Measurement,
            r: &Reference,
        ) -> Result<Command, amca::Error> {
            let o = c.evaluate(m, r)?;
            if c.state().s0.is_none() {
                c.state_mut().s0 = Some((m.t, o.signals.s));
            }
            Ok(Command::from(&o))
        }
        match self {
            AnyController::Torque(c) => latch(c, m, r),
            AnyController::Voltage(c) => latch(c, m, r),
            AnyController::Pd(c) => Self::pd_command(c, m, r),
        }
    }

    fn pd_command(
        c: &mut PdGravity<TwoLinkArm, 8>,
        m: &Measurement,
        r: &Reference,
    ) -> Result<Command, amca::Error> {
        let o = c.step(m, r)?;
        Ok(Command {
            volts: o.volts,
            saturated: o.saturated,
            theta_hat: pad(c.theta_hat()),
            n_theta: 8,
        })
    }

    #[inline]
    fn step(&mut self, m: &Measurement, r: &Reference) -> Result<Command, amca::Error> {
        Ok(match self {
            AnyController::Torque(c) => Command::from(&c.step(m, r)?),
            AnyController::Voltage(c) => Command::from(&c.step(m, r)?),
            AnyController::Pd(c) => Self::pd_command(c, m, r)?,
        })
    }
}

/// A closed-loop simulation in progress: step it, or run it to the end.
///
/// The order at each control instant t_k = k h is the spec's (section 2.2): read q, q̇; take
/// a frame if one is due (the camera sees the true plant, adds noise, and delivers it after
/// the configured latency); evaluate the reference; step the controller; integrate the plant
/// over [t_k, t_k + h] with the command held.
#[derive(Debug, Clone)]
pub struct Simulation<'a> {
    sc: &'a Scenario,
    k: u64,
    q: Vector2<f64>,
    qd: Vector2<f64>,
    controller: AnyController,
    path: Option<Quintic<2>>,
    /// Captured frames (capture time, y), a ring of MAX_LATENCY_FRAMES + 1.
    frames: [(f64, Vector2<f64>); MAX_LATENCY_FRAMES as usize + 1],
    frame_count: u64,
    rng: ChaCha8Rng,
    k_a: Vector2<f64>,
}

impl<'a> Simulation<'a> {
    /// A simulation at t = 0 with the scenario's initial state.
    pub fn new(sc: &'a Scenario) -> Result<Self, SimError> {
        Ok(Self {
            sc,
            k: 0,
            q: sc.q0,
            qd: sc.qd0,
            controller: AnyController::new(sc)?,
            path: None,
            frames: [(0.0, Vector2::zeros()); MAX_LATENCY_FRAMES as usize + 1],
            frame_count: 0,
            rng: ChaCha8Rng::seed_from_u64(sc.file.seed),
            k_a: sc.k_a,
        })
    }

    /// The time of the next control instant, t_k = k h (from the integer k, never
    /// accumulated).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.sc.period()
    }

    /// Control steps taken.
    pub fn steps_taken(&self) -> u64 {
        self.k
    }

    /// Whether the scenario's duration is reached.
    pub fn is_done(&self) -> bool {
        self.k >= self.sc.steps
    }

    /// The true joint state (q, q̇).
    pub fn state(&self) -> (Vector2<f64>, Vector2<f64>) {
        (self.q, self.qd)
    }

    /// The desired path (known after the first step).
    pub fn path(&self) -> Option<&Quintic<2>> {
        self.path.as_ref()
    }

    /// Takes a frame of the true projection `y_true` at t (noise, quantisation, latency ring).
    fn capture(&mut self, t: f64, y_true: Vector2<f64>) -> Result<(), SimError> {
        let sc = self.sc;
        if !sc.camera.contains(&y_true) {
            return Err(SimError::LeftFieldOfView {
                t,
                y: [y_true[0], y_true[1]],
            });
        }
        let noise = &sc.file.noise;
        let mut y = y_true;
        if noise.pixel_sigma > 0.0 {
            for v in y.iter_mut() {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                *v += noise.pixel_sigma * n;
            }
        }
        if noise.pixel_quantization {
            y = y.map(f64::round);
        }
        let slot = (self.frame_count % (MAX_LATENCY_FRAMES as u64 + 1)) as usize;
        self.frames[slot] = (t, y);
        self.frame_count += 1;
        Ok(())
    }

    /// The frame delivered now: captured `latency_frames` frames ago (the first frame until
    /// that many exist).
    fn delivered(&self) -> (f64, Vector2<f64>) {
        let lat = u64::from(self.sc.file.rates.latency_frames);
        let newest = self.frame_count - 1;
        let idx = newest.saturating_sub(lat);
        self.frames[(idx % (MAX_LATENCY_FRAMES as u64 + 1)) as usize]
    }

    #[inline]
    fn applied_torque(&self, volts: &Vector2<f64>, t: f64, qd: &Vector2<f64>) -> Vector2<f64> {
        applied_torque(self.sc, &self.k_a, volts, t, qd)
    }

    /// One control step at t_k; returns what happened at t_k. After an error the
    /// simulation must not be stepped again.
    pub fn step(&mut self) -> Result<StepRecord, SimError> {
        let sc = self.sc;
        let h = sc.period();
        let t = self.time();
        // 1. Read q, q̇; take a frame if due (frame n at the first t_k ≥ n/f − 1e-9).
        let frame_rate = sc.file.camera.frame_rate;
        let new_frame = t >= self.frame_count as f64 / frame_rate - 1e-9;
        // The true projection at t_k: the camera's frame (when due) and the record.
        let y_true = sc
            .camera
            .project(&sc.geometry().forward_kinematics(&self.q));
        if new_frame {
            self.capture(t, y_true)?;
        }
        let (frame_time, y) = self.delivered();
        let res = sc.file.noise.encoder_resolution;
        let q_meas = if res > 0.0 {
            self.q.map(|v| (v / res).round() * res)
        } else {
            self.q
        };
        // 2. The reference; the path starts at the first frame the controller receives.
        let path = match self.path {
            Some(p) => p,
            None => {
                let p = Quintic::new(y, sc.target, sc.file.task.t_f).map_err(|_| {
                    SimError::NonFiniteState {
                        t,
                        q: [self.q[0], self.q[1]],
                        qd: [self.qd[0], self.qd[1]],
                    }
                })?;
                self.path = Some(p);
                p
            }
        };
        let sample = path.sample(t);
        let reference = Reference::from(sample);
        // 3.–4. The controller.
        let m = Measurement {
            t,
            q: q_meas,
            qd: self.qd,
            y,
            frame_time,
        };
        let coupled = sc.file.rates.integrator == Integrator::CoupledRk4;
        let cmd = if coupled {
            self.controller.evaluate_latching(&m, &reference)?
        } else {
            self.controller.step(&m, &reference)?
        };
        let tau_now = self.applied_torque(&cmd.volts, t, &self.qd);
        let record = StepRecord {
            t,
            q: [self.q[0], self.q[1]],
            qd: [self.qd[0], self.qd[1]],
            y: [y[0], y[1]],
            y_true: [y_true[0], y_true[1]],
            y_d: [sample.position[0], sample.position[1]],
            e: [y[0] - sample.position[0], y[1] - sample.position[1]],
            u: [cmd.volts[0], cmd.volts[1]],
            saturated: cmd.saturated,
            tau: [tau_now[0], tau_now[1]],
            theta_hat: cmd.theta_hat,
            n_theta: cmd.n_theta,
            new_frame,
        };
        // 5. The plant over [t_k, t_k + h] with V held.
        if coupled {
            self.integrate_coupled(&m, &path, t, h)?;
        } else {
            self.integrate(&cmd.volts, t, h)?;
        }
        self.k += 1;
        let t_next = self.time();
        if !(self.q.iter().chain(self.qd.iter()).all(|v| v.is_finite())) {
            return Err(SimError::NonFiniteState {
                t: t_next,
                q: [self.q[0], self.q[1]],
                qd: [self.qd[0], self.qd[1]],
            });
        }
        let limit = sc.file.limits.max_joint_speed;
        for i in 0..2 {
            if self.qd[i].abs() > limit {
                return Err(SimError::JointSpeed {
                    t: t_next,
                    joint: i + 1,
                    speed: self.qd[i].abs(),
                    limit,
                });
            }
        }
        Ok(record)
    }

    /// [q, q̇, σ, θ̂] by RK4 over [t0, t0 + h], the law re-evaluated at each stage with the
    /// frame of `m` held (Integrator::CoupledRk4).
    fn integrate_coupled(
        &mut self,
        m: &Measurement,
        path: &Quintic<2>,
        t0: f64,
        h: f64,
    ) -> Result<(), SimError> {
        let sc = self.sc;
        let n = sc.file.rates.plant_substeps.max(1);
        let k_a = self.k_a;
        match &mut self.controller {
            AnyController::Torque(c) => {
                coupled_rk4(sc, &k_a, c, m, path, &mut self.q, &mut self.qd, t0, h, n)
            }
            AnyController::Voltage(c) => {
                coupled_rk4(sc, &k_a, c, m, path, &mut self.q, &mut self.qd, t0, h, n)
            }
            // Rejected at validation; under the held command if reached anyway.
            AnyController::Pd(_) => {
                let cmd = self.controller.step(m, &path.sample(t0).into())?;
                self.integrate(&cmd.volts, t0, h)
            }
        }
    }

    fn integrate(&mut self, volts: &Vector2<f64>, t0: f64, h: f64) -> Result<(), SimError> {
        let sc = self.sc;
        let n = sc.file.rates.plant_substeps.max(1);
        let dt = h / f64::from(n);
        let theta = &sc.theta;
        // Forward dynamics at a stage, from the substep's trig shifted by the stage's
        // joint increment (Trig::shifted: a few ulp from direct evaluation, far cheaper).
        let k_a = self.k_a;
        let (mut q, mut qd) = (self.q, self.qd);
        for i in 0..n {
            let t = t0 + f64::from(i) * dt;
            let trig = Trig::new(&q);
            match sc.file.rates.integrator {
                Integrator::Rk4 | Integrator::CoupledRk4 => {
                    let k1v = stage_acceleration(sc, theta, &k_a, volts, t, &trig, &qd)?;
                    let k1q = qd;
                    let (dq2, qd2) = (k1q * (0.5 * dt), qd + k1v * (0.5 * dt));
                    let k2v = stage_acceleration(
                        sc,
                        theta,
                        &k_a,
                        volts,
                        t + 0.5 * dt,
                        &trig.shifted(&q, &dq2),
                        &qd2,
                    )?;
                    let (dq3, qd3) = (qd2 * (0.5 * dt), qd + k2v * (0.5 * dt));
                    let k3v = stage_acceleration(
                        sc,
                        theta,
                        &k_a,
                        volts,
                        t + 0.5 * dt,
                        &trig.shifted(&q, &dq3),
                        &qd3,
                    )?;
                    let (dq4, qd4) = (qd3 * dt, qd + k3v * dt);
                    let k4v = stage_acceleration(
                        sc,
                        theta,
                        &k_a,
                        volts,
                        t + dt,
                        &trig.shifted(&q, &dq4),
                        &qd4,
                    )?;
                    q += (k1q + qd2 * 2.0 + qd3 * 2.0 + qd4) * (dt / 6.0);
                    qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
                }
                Integrator::Euler => {
                    let a = stage_acceleration(sc, theta, &k_a, volts, t, &trig, &qd)?;
                    q += qd * dt;
                    qd += a * dt;
                }
            }
        }
        self.q = q;
        self.qd = qd;
        Ok(())
    }

    /// Steps until t ≥ `t_end` or the scenario's end, passing each record to `rec`.
    pub fn run_until(&mut self, t_end: f64, rec: &mut impl Recorder) -> Result<(), RunError> {
        while !self.is_done() && self.time() < t_end - 1e-12 {
            let r = self.step()?;
            rec.record(&r)?;
        }
        Ok(())
    }
}

/// q̈ at one integrator stage under the held command. A plain function forced inline: as a
/// closure it was left out of line once `step` grew, costing 16 % more instructions per
/// run (callgrind: 63.0 M against 54.4 M for the paper run).
#[inline(always)]
fn stage_acceleration(
    sc: &Scenario,
    theta: &robot_model::Theta,
    k_a: &Vector2<f64>,
    volts: &Vector2<f64>,
    t: f64,
    trig: &Trig,
    qd: &Vector2<f64>,
) -> Result<Vector2<f64>, SimError> {
    let tau = applied_torque(sc, k_a, volts, t, qd);
    forward_dynamics_trig(theta, trig, qd, &tau).map_err(|source| SimError::Plant { t, source })
}

/// The torque reaching the joints: K_a sat(V) (V already saturated) plus the scenario's
/// disturbances at time t and velocity q̇ (constant, sinusoidal, Coulomb).
#[inline]
fn applied_torque(
    sc: &Scenario,
    k_a: &Vector2<f64>,
    volts: &Vector2<f64>,
    t: f64,
    qd: &Vector2<f64>,
) -> Vector2<f64> {
    let d = &sc.file.disturbance;
    let mut tau = k_a.component_mul(volts) + Vector2::from(d.constant);
    if d.sine_frequency > 0.0 || d.sine_amplitude != [0.0; 2] {
        let s = (2.0 * std::f64::consts::PI * d.sine_frequency * t).sin();
        tau += Vector2::from(d.sine_amplitude) * s;
    }
    for i in 0..2 {
        if d.coulomb[i] != 0.0 && qd[i] != 0.0 {
            tau[i] -= d.coulomb[i] * qd[i].signum();
        }
    }
    tau
}

/// RK4 on x = [q, q̇, σ, θ̂] with the law's continuous-time rates: one control period in
/// `n` substeps, the camera frame of `m` held, the command recomputed at every stage.
#[allow(clippy::too_many_arguments)]
fn coupled_rk4<A: ArmModel<P>, const P: usize>(
    sc: &Scenario,
    k_a: &Vector2<f64>,
    ctl: &mut Controller<A, P>,
    m: &Measurement,
    path: &Quintic<2>,
    q: &mut Vector2<f64>,
    qd: &mut Vector2<f64>,
    t0: f64,
    h: f64,
    n: u32,
) -> Result<(), SimError> {
    type X<const P: usize> = (Vector2<f64>, Vector2<f64>, Vector2<f64>, SVector<f64, P>);
    let theta = &sc.theta;
    let mut x: X<P> = (*q, *qd, ctl.state().sigma, ctl.state().theta_hat);
    let mut f = |t: f64, x: &X<P>| -> Result<X<P>, SimError> {
        ctl.state_mut().sigma = x.2;
        ctl.state_mut().theta_hat = x.3;
        let meas = Measurement {
            t,
            q: x.0,
            qd: x.1,
            ..*m
        };
        let out = ctl.evaluate(&meas, &path.sample(t).into())?;
        let tau = applied_torque(sc, k_a, &out.volts, t, &x.1);
        let qdd = robot_model::forward_dynamics(theta, &x.0, &x.1, &tau)
            .map_err(|source| SimError::Plant { t, source })?;
        Ok((x.1, qdd, out.signals.sigma_dot, out.signals.theta_hat_dot))
    };
    let add = |x: &X<P>, k: &X<P>, s: f64| -> X<P> {
        (x.0 + k.0 * s, x.1 + k.1 * s, x.2 + k.2 * s, x.3 + k.3 * s)
    };
    let dt = h / f64::from(n);
    for i in 0..n {
        let t = t0 + f64::from(i) * dt;
        let k1 = f(t, &x)?;
        let k2 = f(t + 0.5 * dt, &add(&x, &k1, 0.5 * dt))?;
        let k3 = f(t + 0.5 * dt, &add(&x, &k2, 0.5 * dt))?;
        let k4 = f(t + dt, &add(&x, &k3, dt))?;
        x = (
            x.0 + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (dt / 6.0),
            x.1 + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (dt / 6.0),
            x.2 + (k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2) * (dt / 6.0),
            x.3 + (k1.3 + k2.3 * 2.0 + k3.3 * 2.0 + k4.3) * (dt / 6.0),
        );
    }
    *q = x.0;
    *qd = x.1;
    let st = ctl.state_mut();
    st.sigma = x.2;
    st.theta_hat = x.3;
    st.steps += 1;
    Ok(())
}

/// Why [`Simulation::run_until`] stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The simulation diverged or the controller refused.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The recorder could not write.
    #[error("recording failed: {0}")]
    Io(#[from] std::io::Error),
}

/// The outcome of a whole run: the summary always, the error if it stopped early (the
/// recorder has everything up to it).
#[derive(Debug)]
pub struct RunOutcome {
    /// Figures of merit of what was simulated.
    pub summary: Summary,
    /// Why the run stopped early, if it did.
    pub error: Option<RunError>,
}

impl RunOutcome {
    /// Whether the run reached its end.
    pub fn is_ok(&self) -> bool {
        self.error.is_none()
    }
}

/// Runs a scenario from t = 0 to its duration, feeding every step to `rec` and to the
/// summary; a divergence stops the run with an error naming the time and cause, keeping
/// everything recorded so far.
pub fn run(sc: &Scenario, rec: &mut impl Recorder) -> RunOutcome {
    run_with_progress(sc, rec, |_, _| {})
}

/// [`run`], calling `progress(steps_done, steps_total)` every 1000 steps (for a progress
/// bar).
pub fn run_with_progress(
    sc: &Scenario,
    rec: &mut impl Recorder,
    mut progress: impl FnMut(u64, u64),
) -> RunOutcome {
    let start = Instant::now();
    let mut acc = SummaryAccumulator::new(sc.file.task.t_f, [sc.target[0], sc.target[1]])
        .with_verdict(crate::verdict::VerdictContext::of(sc));
    let mut error = None;
    match Simulation::new(sc) {
        Ok(mut sim) => {
            while !sim.is_done() {
                match sim.step() {
                    Ok(r) => {
                        acc.add(&r);
                        if sim.steps_taken() % 1000 == 0 {
                            progress(sim.steps_taken(), sc.steps);
                        }
                        if let Err(e) = rec.record(&r) {
                            error = Some(RunError::Io(e));
                            break;
                        }
                    }
                    Err(e) => {
                        error = Some(RunError::Sim(e));
                        break;
                    }
                }
            }
        }
        Err(e) => error = Some(RunError::Sim(e)),
    }
    let sim_err = match &error {
        Some(RunError::Sim(e)) => Some(e),
        _ => None,
    };
    let summary = acc.finish(
        sc.period(),
        true_parameters(sc),
        sim_err,
        start.elapsed().as_secs_f64(),
    );
    RunOutcome { summary, error }
}

/// The true parameters in the controller's parameterisation: θ, or θ_v with the true K_a.
pub fn true_parameters(sc: &Scenario) -> Vec<f64> {
    match sc.file.controller.mode {
        Mode::Torque => sc.theta.as_slice().to_vec(),
        Mode::Voltage => robot_model::voltage_parameters(&sc.theta, &sc.k_a)
            .as_slice()
            .to_vec(),
    }
}
