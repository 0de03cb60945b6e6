//! The virtual robot: a scenario's true plant and camera integrated in real time behind
//! the UDP protocol, with optional fault injection. The robot side of
//! [`crate::protocol`].

use crate::protocol::{CommandMsg, FLAG_STOP, STATE_LEN, StateMsg};
use crate::runner::sleep_until;
use nalgebra::Vector2;
use scenario::Scenario;
use serde::{Deserialize, Serialize};
use sim::{FramePipeline, JointState, Scheme, TrueImage};
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// Faults the virtual robot injects (all off by default).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaultInjection {
    /// Fraction of state datagrams not sent (lost), 0–1.
    pub drop: f64,
    /// Fraction of state datagrams sent late, by `delay`.
    pub delay_fraction: f64,
    /// How late the delayed ones are.
    pub delay: Duration,
    /// Robot time after which the camera delivers no new frame, s.
    pub freeze_camera_at: Option<f64>,
    /// Robot time at which the robot goes silent and ends its session (as if killed), s.
    pub stop_at: Option<f64>,
    /// Every n-th period, also send a garbage datagram (0 = never): in turn random bytes,
    /// a state of protocol version 2, and a truncated state.
    pub garbage_every: u64,
    /// Seed of the drop/delay/garbage draws.
    pub seed: u64,
}

/// How the virtual robot runs.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotConfig {
    /// Faults to inject.
    pub faults: FaultInjection,
    /// Ends the session when no command came for this long (also the wait for the first).
    pub idle_timeout: Duration,
    /// Ends the session at this robot time, s.
    pub max_duration: f64,
    /// Apply a command over the whole period in which it arrives, from the period's start
    /// (as if the controller took no time: the offline simulation's timing, for
    /// verification), instead of from its arrival on.
    pub zero_latency: bool,
    /// Try SCHED_FIFO (priority 70), mlockall and pinning for the robot's thread.
    pub realtime: bool,
    /// CPU to pin to when `realtime` (none: the first allowed CPU, away from the runner's
    /// default, the last).
    pub cpu: Option<usize>,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            faults: FaultInjection::default(),
            idle_timeout: Duration::from_secs(2),
            max_duration: 3600.0,
            zero_latency: false,
            realtime: false,
            cpu: None,
        }
    }
}

/// What the robot saw and did in a session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotReport {
    /// Why the session ended.
    pub ended: String,
    /// Control periods integrated.
    pub periods: u64,
    /// Robot time at the end, s.
    pub t: f64,
    /// q at the end, rad.
    pub q: [f64; 2],
    /// The true projection at the end, px.
    pub y_true: [f64; 2],
    /// Commands accepted.
    pub commands: u64,
    /// Command datagrams dropped as malformed or of another version.
    pub malformed: u64,
    /// Command datagrams dropped as stale (sequence not newer).
    pub stale: u64,
    /// State datagrams sent.
    pub sent: u64,
    /// State datagrams dropped by fault injection.
    pub dropped: u64,
    /// State datagrams delayed by fault injection.
    pub delayed: u64,
    /// Garbage datagrams sent.
    pub garbage: u64,
    /// The last command applied, V (after the amplifier's saturation).
    pub last_volts: [f64; 2],
    /// What the OS granted the robot's thread.
    pub realtime: crate::RealtimeSetup,
}

/// Why the robot could not serve.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// Socket trouble.
    #[error("socket: {0}")]
    Io(#[from] std::io::Error),
    /// No controller came.
    #[error("no command within {0:?}")]
    NoController(Duration),
    /// The plant diverged or the target left the image.
    #[error("plant: {0}")]
    Plant(String),
}

/// splitmix64: the fault draws (deterministic for a seed).
#[derive(Debug, Clone)]
struct Draw(u64);
impl Draw {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

const RING: usize = sim::MAX_LATENCY_FRAMES as usize + 1;
const PENDING: usize = 64;

/// Serves one session of `scenario` on `socket`: waits for the first command, then every
/// control period h of its own clock (absolute deadlines) sends the state (q, q̇ at t_j,
/// the latest delivered frame), takes the commands that arrive during the period and
/// integrates the true plant piecewise, each command applied from its arrival on. The
/// camera takes frame n at the first t_j ≥ n/f (as the simulator does) through `pipeline`,
/// delivered `latency_frames` frames late. Ends on a stop flag, at `max_duration`, after
/// `idle_timeout` without commands, or by fault injection.
pub fn serve(
    scenario: &Scenario,
    socket: &UdpSocket,
    mut pipeline: Box<dyn FramePipeline>,
    config: &RobotConfig,
) -> Result<RobotReport, RobotError> {
    let f = &config.faults;
    let h = scenario.period();
    let period = Duration::from_secs_f64(h);
    let plant = scenario.plant();
    let camera = scenario.camera();
    let geometry = scenario.geometry();
    let v_max = scenario.v_max();
    let latency = u64::from(scenario.latency_frames());
    let substeps = scenario.substeps();
    let mut draw = Draw(f.seed);
    let realtime = crate::os::make_realtime(
        config.realtime,
        70,
        config.cpu.or_else(crate::os::first_allowed_cpu),
    );
    let mut report = RobotReport {
        ended: String::new(),
        periods: 0,
        t: 0.0,
        q: [0.0; 2],
        y_true: [0.0; 2],
        commands: 0,
        malformed: 0,
        stale: 0,
        sent: 0,
        dropped: 0,
        delayed: 0,
        garbage: 0,
        last_volts: [0.0; 2],
        realtime,
    };
    // 1. The first valid command names the controller.
    socket.set_nonblocking(false)?;
    socket.set_read_timeout(Some(config.idle_timeout))?;
    let mut buf = [0u8; STATE_LEN + 1];
    let (peer, first) = loop {
        match socket.recv_from(&mut buf) {
            Ok((n, from)) => match CommandMsg::decode(&buf[..n]) {
                Ok(c) => break (from, c),
                Err(_) => report.malformed += 1,
            },
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return Err(RobotError::NoController(config.idle_timeout));
            }
            Err(e) => return Err(e.into()),
        }
    };
    socket.connect(peer)?;
    let mut last_cmd_seq = first.seq;
    let mut volts = Vector2::zeros();
    let mut last_cmd_at = Instant::now();
    let mut x = JointState {
        q: scenario.q0(),
        qd: scenario.qd0(),
    };
    let mut frames = [(0.0f64, [0.0f64; 2]); RING];
    let mut count = 0u64;
    let mut pending: [(Instant, [u8; STATE_LEN]); PENDING] =
        [(Instant::now(), [0; STATE_LEN]); PENDING];
    let mut n_pending = 0usize;
    let t0 = Instant::now();
    let mut j = 0u64;
    let integrate = |x: &mut JointState, v: &Vector2<f64>, ta: f64, tb: f64| {
        let dt = tb - ta;
        if dt <= 0.0 {
            return Ok(());
        }
        let n = ((f64::from(substeps) * dt / h).ceil() as u32).max(1);
        plant
            .integrate(x, v, ta, dt, n, Scheme::Rk4)
            .map_err(|e| RobotError::Plant(e.to_string()))
    };
    let ended = loop {
        let t = j as f64 * h;
        if t > config.max_duration + 1e-9 {
            break "max duration reached".to_string();
        }
        if f.stop_at.is_some_and(|s| t >= s) {
            break "stopped by fault injection (stop_at)".to_string();
        }
        // The camera.
        let frozen = f.freeze_camera_at.is_some_and(|s| t >= s);
        if !frozen && t >= count as f64 / scenario.frame_rate() - 1e-9 {
            let y_true = camera.project(&geometry.forward_kinematics(&x.q));
            if !camera.contains(&y_true) {
                return Err(RobotError::Plant(format!(
                    "the target left the image at t = {t} s: y = {y_true:?}"
                )));
            }
            let truth = TrueImage {
                y: y_true,
                y_dot: camera
                    .scaling
                    .image_velocity(&(geometry.jacobian(&x.q) * x.qd)),
            };
            let y = pipeline
                .measure(count, t, &truth)
                .map_err(|e| RobotError::Plant(e.to_string()))?;
            frames[(count % RING as u64) as usize] = (t, [y[0], y[1]]);
            count += 1;
        }
        let delivered_no = (count - 1).saturating_sub(latency);
        let (frame_time, y) = frames[(delivered_no % RING as u64) as usize];
        let msg = StateMsg {
            seq: j + 1,
            t,
            q: [x.q[0], x.q[1]],
            qd: [x.qd[0], x.qd[1]],
            y,
            frame_time,
            frame: delivered_no,
            ack: last_cmd_seq,
        };
        let bytes = msg.encode();
        let now = Instant::now();
        if f.drop > 0.0 && draw.uniform() < f.drop {
            report.dropped += 1;
        } else if f.delay_fraction > 0.0 && draw.uniform() < f.delay_fraction && n_pending < PENDING
        {
            pending[n_pending] = (now + f.delay, bytes);
            n_pending += 1;
            report.delayed += 1;
        } else if socket.send(&bytes).is_ok() {
            report.sent += 1;
        }
        // Delayed datagrams that are due.
        let mut i = 0;
        while i < n_pending {
            if pending[i].0 <= now {
                if socket.send(&pending[i].1).is_ok() {
                    report.sent += 1;
                }
                pending[i] = pending[n_pending - 1];
                n_pending -= 1;
            } else {
                i += 1;
            }
        }
        if f.garbage_every > 0 && j % f.garbage_every == f.garbage_every / 2 {
            let g: Vec<u8> = match report.garbage % 3 {
                0 => (0..40).map(|_| draw.next() as u8).collect(),
                1 => {
                    let mut b = bytes;
                    b[4] = 2;
                    b.to_vec()
                }
                _ => bytes[..STATE_LEN / 2].to_vec(),
            };
            let _ = socket.send(&g);
            report.garbage += 1;
        }
        // Through the period: commands applied from their arrival on.
        let t_next = (j + 1) as f64 * h;
        let deadline = t0 + period.mul_f64((j + 1) as f64);
        let mut t_cur = t;
        let mut stop = false;
        loop {
            let now = Instant::now();
            if now + Duration::from_micros(100) >= deadline {
                break;
            }
            socket.set_read_timeout(Some(deadline - now - Duration::from_micros(50)))?;
            if let Ok(n) = socket.recv(&mut buf) {
                match CommandMsg::decode(&buf[..n]) {
                    Ok(c) if c.seq > last_cmd_seq => {
                        let t_arr = if config.zero_latency {
                            t_cur
                        } else {
                            (t0.elapsed().as_secs_f64()).clamp(t_cur, t_next)
                        };
                        integrate(&mut x, &volts, t_cur, t_arr)?;
                        t_cur = t_arr;
                        volts = Vector2::from(c.volts).map(|v| v.clamp(-v_max, v_max));
                        last_cmd_seq = c.seq;
                        last_cmd_at = Instant::now();
                        report.commands += 1;
                        if c.flags & FLAG_STOP != 0 {
                            stop = true;
                            break;
                        }
                    }
                    Ok(_) => report.stale += 1,
                    Err(_) => report.malformed += 1,
                }
            }
        }
        integrate(&mut x, &volts, t_cur, t_next)?;
        report.last_volts = [volts[0], volts[1]];
        j += 1;
        if stop {
            break "the controller ended the session".to_string();
        }
        if last_cmd_at.elapsed() > config.idle_timeout {
            break format!("no command for {:?}", config.idle_timeout);
        }
        sleep_until(deadline, Duration::from_micros(50));
    };
    let y_true = camera.project(&geometry.forward_kinematics(&x.q));
    report.ended = ended;
    report.periods = j;
    report.t = j as f64 * h;
    report.q = [x.q[0], x.q[1]];
    report.y_true = [y_true[0], y_true[1]];
    if config.realtime {
        crate::os::make_normal();
    }
    Ok(report)
}
