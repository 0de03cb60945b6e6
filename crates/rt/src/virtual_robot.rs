//! The virtual robot: a scenario's true plant and camera integrated in real time behind
//! the UDP protocol, with optional fault injection. The robot side of
//! [`crate::protocol`]: it answers authenticated hellos, takes commands of its one session
//! only, and stops on its own — zero volts, latched until a new session — when no valid
//! command came for `runtime.robot_timeout_periods` control periods. Its own record
//! ([`ROBOT_COLUMNS`], robot.csv) shows what the arm did, whatever happened to the
//! controller.

use crate::hardware::FaultCounters;
use crate::key::Key;
use crate::protocol::{
    CommandMsg, DecodeError, FLAG_LATCHED, FLAG_STOP, HelloMsg, MAX_LEN, MacKey, NONCE_LEN, Seq,
    SeqWindow, StateMsg, WELCOME_LEN, WelcomeMsg, kind_of,
};
use crate::runner::sleep_until;
use nalgebra::Vector2;
use scenario::Scenario;
use serde::{Deserialize, Serialize};
use sim::{FramePipeline, JointState, Scheme, TrueImage};
use std::net::{SocketAddr, UdpSocket};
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
    /// The link's shared key ([`Key::LOOPBACK`]: none, loopback only).
    pub key: Key,
    /// Ends the session when no valid command came for this long (also the wait for the
    /// first).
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
    /// Keep a row per control period ([`RobotReport::rows`], robot.csv).
    pub record: bool,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            faults: FaultInjection::default(),
            key: Key::LOOPBACK,
            idle_timeout: Duration::from_secs(2),
            max_duration: 3600.0,
            zero_latency: false,
            realtime: false,
            cpu: None,
            record: false,
        }
    }
}

/// What happened at a row of the robot's record (robot.csv `event`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RobotEvent {
    /// A session began in the period starting at this row (its first command).
    Session,
    /// No valid command for `robot_timeout_periods` periods: zero volts from this row on,
    /// latched until a new session.
    Latched,
    /// The controller ended the session (stop flag) during this period.
    Stop,
    /// The target left the image: no new frame from this row on while it is outside.
    TargetOutside,
}

impl RobotEvent {
    /// Its robot.csv spelling.
    pub fn name(self) -> &'static str {
        match self {
            RobotEvent::Session => "session",
            RobotEvent::Latched => "latched",
            RobotEvent::Stop => "stop",
            RobotEvent::TargetOutside => "target-outside",
        }
    }
}

/// One control period of the robot's record: the state at its start and the volts applied
/// from there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotRow {
    /// Robot time t_j, s.
    pub t: f64,
    /// q(t_j), rad.
    pub q: [f64; 2],
    /// q̇(t_j), rad/s.
    pub qd: [f64; 2],
    /// The volts applied at t_j (after the amplifier's saturation; zero when latched).
    pub u: [f64; 2],
    /// The session in force (0: none).
    pub session: u64,
    /// Sequence number of the last command applied.
    pub ack: u64,
    /// What happened.
    pub event: Option<RobotEvent>,
}

/// A column of robot.csv: name, unit, meaning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RobotColumn {
    /// Header name.
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Meaning.
    pub what: &'static str,
}

/// The schema of robot.csv (`amca virtual-robot --out DIR`), defined once: the header, the
/// writer ([`robot_csv`]) and docs/deploy.md's table come from it (checked by tests).
pub const ROBOT_COLUMNS: &[RobotColumn] = &[
    RobotColumn {
        name: "t",
        unit: "s",
        what: "robot time t_j at the start of the control period",
    },
    RobotColumn {
        name: "q1",
        unit: "rad",
        what: "joint 1 position at t_j",
    },
    RobotColumn {
        name: "q2",
        unit: "rad",
        what: "joint 2 position at t_j",
    },
    RobotColumn {
        name: "qd1",
        unit: "rad/s",
        what: "joint 1 velocity at t_j",
    },
    RobotColumn {
        name: "qd2",
        unit: "rad/s",
        what: "joint 2 velocity at t_j",
    },
    RobotColumn {
        name: "u1",
        unit: "V",
        what: "volts applied to amplifier 1 at t_j (after saturation; 0 when latched)",
    },
    RobotColumn {
        name: "u2",
        unit: "V",
        what: "volts applied to amplifier 2 at t_j",
    },
    RobotColumn {
        name: "session",
        unit: "-",
        what: "the session in force (0: none)",
    },
    RobotColumn {
        name: "ack",
        unit: "-",
        what: "sequence number of the last command applied",
    },
    RobotColumn {
        name: "event",
        unit: "-",
        what: "`session`, `latched`, `stop`, `target-outside` or empty",
    },
];

/// robot.csv's header line.
pub fn robot_csv_header() -> String {
    ROBOT_COLUMNS
        .iter()
        .map(|c| c.name)
        .collect::<Vec<_>>()
        .join(",")
}

/// docs/deploy.md's table of robot.csv's columns.
pub fn robot_columns_markdown() -> String {
    let mut t = String::from("| column | unit | what |\n|---|---|---|\n");
    for c in ROBOT_COLUMNS {
        t += &format!("| `{}` | {} | {} |\n", c.name, c.unit, c.what);
    }
    t
}

/// robot.csv's text for `rows`.
pub fn robot_csv(rows: &[RobotRow]) -> String {
    let mut out = robot_csv_header();
    out.push('\n');
    for r in rows {
        out += &format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            r.t,
            r.q[0],
            r.q[1],
            r.qd[0],
            r.qd[1],
            r.u[0],
            r.u[1],
            r.session,
            r.ack,
            r.event.map_or("", RobotEvent::name)
        );
    }
    out
}

/// What the robot saw and did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotReport {
    /// Why it ended.
    pub ended: String,
    /// Control periods integrated.
    pub periods: u64,
    /// Robot time at the end, s.
    pub t: f64,
    /// q at the end, rad.
    pub q: [f64; 2],
    /// The true projection at the end, px.
    pub y_true: [f64; 2],
    /// Command datagrams: received, accepted and dropped by cause (`accepted`: commands
    /// applied; `lost`: sequence gaps).
    pub link: FaultCounters,
    /// Datagrams from an address that is neither the session's controller nor in a
    /// handshake with it.
    pub foreign: u64,
    /// Authenticated hellos answered.
    pub handshakes: u64,
    /// Sessions opened.
    pub sessions: u64,
    /// Hellos (and first commands of other handshakes) refused because a session was in
    /// force and not latched.
    pub refused_sessions: u64,
    /// Commands of a latched session, ignored.
    pub ignored_after_latch: u64,
    /// Robot time at which the robot stopped on its own, s (none: it did not).
    pub latched_at: Option<f64>,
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
    /// One row per control period when [`RobotConfig::record`] (robot.csv), at most
    /// [`crate::MAX_RECORDED_STEPS`].
    #[serde(skip)]
    pub rows: Vec<RobotRow>,
}

/// Why the robot could not serve.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// Socket trouble.
    #[error("socket: {0}")]
    Io(#[from] std::io::Error),
    /// The all-zero loopback key on a socket others can reach.
    #[error(
        "listening on {0} with no key: a robot reachable from off this machine needs a shared key (`amca keygen FILE`, then `--key FILE` on both sides)"
    )]
    NeedsKey(std::net::SocketAddr),
    /// No controller came.
    #[error("no session opened within {0:?}")]
    NoController(Duration),
    /// The plant or the camera pipeline could not be set up.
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
/// Handshakes kept open at once (a hello replayed by a third party cannot push the real
/// controller's out: the same hello from the same address gets the same welcome).
const HANDSHAKES: usize = 8;

#[derive(Debug, Clone)]
struct Handshake {
    addr: SocketAddr,
    client: [u8; NONCE_LEN],
    session: u64,
    key: MacKey,
    welcome: [u8; WELCOME_LEN],
}

#[derive(Debug, Clone)]
struct Active {
    addr: SocketAddr,
    session: u64,
    key: MacKey,
    window: SeqWindow,
    latched: bool,
}

/// What a datagram meant.
enum Heard {
    /// Nothing to act on (counted).
    Nothing,
    /// A fresh command of the session in force.
    Command(CommandMsg),
    /// The first command of a new session.
    Open(Active, CommandMsg),
}

/// The robot's side of the link: handshakes, the session, every datagram counted.
struct Link {
    key: Key,
    period: f64,
    handshakes: Vec<Handshake>,
    next: usize,
}

fn random_u64() -> std::io::Result<u64> {
    let mut b = [0u8; 8];
    getrandom::fill(&mut b).map_err(std::io::Error::other)?;
    Ok(u64::from_le_bytes(b))
}

impl Link {
    fn hear(
        &mut self,
        b: &[u8],
        from: SocketAddr,
        active: Option<&mut Active>,
        socket: &UdpSocket,
        report: &mut RobotReport,
    ) -> std::io::Result<Heard> {
        let c = &mut report.link;
        c.received += 1;
        let kind = match kind_of(b) {
            Ok(k) => k,
            Err(e) => {
                c.dropped(e);
                return Ok(Heard::Nothing);
            }
        };
        let in_force = active.as_ref().is_some_and(|a| !a.latched);
        let from_session = active.as_ref().is_some_and(|a| a.addr == from);
        if crate::protocol::is_hello(b) {
            if in_force {
                // One session at a time: no handshake is answered (nor kept) while one is in
                // force and not latched.
                report.refused_sessions += 1;
                return Ok(Heard::Nothing);
            }
            match HelloMsg::decode(b, self.key.mac()) {
                Err(e) => c.dropped(e),
                Ok(h) => {
                    if let Some(p) = self
                        .handshakes
                        .iter()
                        .find(|p| p.addr == from && p.client == h.nonce)
                    {
                        // A send error (the sender forged an address the robot cannot reach)
                        // is counted, never the end of the robot's serve.
                        if socket.send_to(&p.welcome, from).is_err() {
                            c.send_errors += 1;
                        }
                    } else {
                        let mut robot = [0u8; NONCE_LEN];
                        getrandom::fill(&mut robot).map_err(std::io::Error::other)?;
                        let session = random_u64()?.max(1);
                        let welcome = WelcomeMsg {
                            session,
                            client: h.nonce,
                            robot,
                            period: self.period,
                        }
                        .encode(self.key.mac());
                        let p = Handshake {
                            addr: from,
                            client: h.nonce,
                            session,
                            key: self.key.mac().session(session, &h.nonce, &robot),
                            welcome,
                        };
                        if self.handshakes.len() < HANDSHAKES {
                            self.handshakes.push(p);
                        } else {
                            self.handshakes[self.next % HANDSHAKES] = p;
                            self.next += 1;
                        }
                        if socket.send_to(&welcome, from).is_err() {
                            c.send_errors += 1;
                        }
                    }
                    report.handshakes += 1;
                }
            }
            return Ok(Heard::Nothing);
        }
        let _ = kind;
        // A command: of the session in force, from its controller …
        if let Some(a) = active
            && a.addr == from
        {
            match CommandMsg::decode(b, &a.key, a.session) {
                Ok(m) => {
                    return Ok(match a.window.accept(m.seq) {
                        Seq::Stale => {
                            c.stale += 1;
                            Heard::Nothing
                        }
                        Seq::OutOfWindow => {
                            c.out_of_window += 1;
                            Heard::Nothing
                        }
                        Seq::Fresh { lost } => {
                            c.lost += lost;
                            Heard::Command(m)
                        }
                    });
                }
                Err(DecodeError::Unauthenticated | DecodeError::Session) => {} // a new session?
                Err(e) => {
                    c.dropped(e);
                    return Ok(Heard::Nothing);
                }
            }
        }
        // … or the first command of a handshake from the same address.
        let mut from_handshake = false;
        for (i, p) in self.handshakes.iter().enumerate() {
            if p.addr != from {
                continue;
            }
            from_handshake = true;
            if let Ok(m) = CommandMsg::decode(b, &p.key, p.session) {
                let mut window = SeqWindow::default();
                if !matches!(window.accept(m.seq), Seq::Fresh { .. }) {
                    c.out_of_window += 1;
                    return Ok(Heard::Nothing);
                }
                let p = self.handshakes.swap_remove(i);
                return Ok(Heard::Open(
                    Active {
                        addr: p.addr,
                        session: p.session,
                        key: p.key,
                        window,
                        latched: false,
                    },
                    m,
                ));
            }
        }
        if from_handshake || from_session {
            c.unauthenticated += 1;
        } else {
            match CommandMsg::decode(b, &MacKey::new([0; 32]), 0) {
                // A garbled datagram from anywhere is malformed; a well-formed one from an
                // address the robot does not know is foreign.
                Err(DecodeError::Size | DecodeError::Kind) => c.malformed += 1,
                _ => report.foreign += 1,
            }
        }
        Ok(Heard::Nothing)
    }
}

/// The robot's physics: the true plant and the camera of a scenario, advanced by the
/// robot's own clock (the socket loop of [`serve`], or [`Lockstep`] in tests).
pub struct Physics<'a> {
    scenario: &'a Scenario,
    pipeline: Box<dyn FramePipeline>,
    x: JointState,
    frames: [(f64, [f64; 2]); RING],
    count: u64,
    outside: bool,
    geometry: robot_model::Geometry,
}

impl<'a> Physics<'a> {
    /// At the scenario's initial state, no frame taken yet.
    pub fn new(scenario: &'a Scenario, pipeline: Box<dyn FramePipeline>) -> Self {
        Self {
            scenario,
            pipeline,
            x: JointState {
                q: scenario.q0(),
                qd: scenario.qd0(),
            },
            frames: [(0.0, [0.0; 2]); RING],
            count: 0,
            outside: false,
            geometry: scenario.geometry(),
        }
    }

    /// The joint state.
    pub fn state(&self) -> &JointState {
        &self.x
    }

    /// The camera at robot time `t`: frame n is taken at the first t ≥ n/f (none while the
    /// target is outside the image, or when `frozen`). Returns whether the target has just
    /// left the image.
    pub fn camera(&mut self, t: f64, frozen: bool) -> Result<bool, String> {
        if frozen || t < self.count as f64 / self.scenario.frame_rate() - 1e-9 {
            return Ok(false);
        }
        let camera = self.scenario.camera();
        let y_true = camera.project(&self.geometry.forward_kinematics(&self.x.q));
        if !camera.contains(&y_true) {
            let left = !self.outside;
            self.outside = true;
            return Ok(left);
        }
        self.outside = false;
        let truth = TrueImage {
            y: y_true,
            y_dot: camera
                .scaling
                .image_velocity(&(self.geometry.jacobian(&self.x.q) * self.x.qd)),
        };
        let y = self
            .pipeline
            .measure(self.count, t, &truth)
            .map_err(|e| format!("the camera pipeline failed at t = {t} s: {e}"))?;
        self.frames[(self.count % RING as u64) as usize] = (t, [y[0], y[1]]);
        self.count += 1;
        Ok(false)
    }

    /// The delivered frame (`latency_frames` late): capture time, y, number; none before
    /// the first frame.
    pub fn delivered(&self) -> Option<(f64, [f64; 2], u64)> {
        let n = self
            .count
            .checked_sub(1)?
            .saturating_sub(u64::from(self.scenario.latency_frames()));
        let (t, y) = self.frames[(n % RING as u64) as usize];
        Some((t, y, n))
    }

    /// Integrates the plant over [ta, tb] with `volts` held (substeps as the simulation
    /// takes them per control period, in proportion).
    pub fn integrate(&mut self, volts: &Vector2<f64>, ta: f64, tb: f64) -> Result<(), String> {
        let dt = tb - ta;
        if dt <= 0.0 {
            return Ok(());
        }
        let h = self.scenario.period();
        let n = ((f64::from(self.scenario.substeps()) * dt / h).ceil() as u32).max(1);
        self.scenario
            .plant()
            .integrate(&mut self.x, volts, ta, dt, n, Scheme::Rk4)
            .map_err(|e| format!("the plant failed at t = {ta} s: {e}"))
    }

    /// The true projection now, px.
    pub fn y_true(&self) -> [f64; 2] {
        let y = self
            .scenario
            .camera()
            .project(&self.geometry.forward_kinematics(&self.x.q));
        [y[0], y[1]]
    }
}

/// The virtual robot's physics as [`crate::Hardware`] in lockstep with its controller, with
/// no socket and no clock: each poll reads the state at t_j (one new reading), each command
/// is applied over [t_j, t_j + h] and advances j — the offline simulation's timing. For
/// tests of the runner on a [`crate::VirtualClock`].
pub struct Lockstep<'a> {
    physics: Physics<'a>,
    j: u64,
    volts: Vector2<f64>,
    reading: Option<(crate::Joints, crate::Frame)>,
    fault: Option<String>,
}

impl<'a> Lockstep<'a> {
    /// At the scenario's initial state.
    pub fn new(scenario: &'a Scenario, pipeline: Box<dyn FramePipeline>) -> Self {
        Self {
            physics: Physics::new(scenario, pipeline),
            j: 0,
            volts: Vector2::zeros(),
            reading: None,
            fault: None,
        }
    }

    /// The physics (state, true projection).
    pub fn physics(&self) -> &Physics<'a> {
        &self.physics
    }
}

impl crate::Hardware for Lockstep<'_> {
    fn poll(&mut self) -> Result<bool, crate::HardwareError> {
        if let Some(e) = self.fault.take() {
            return Err(crate::HardwareError(e));
        }
        let t = self.j as f64 * self.physics.scenario.period();
        self.physics
            .camera(t, false)
            .map_err(crate::HardwareError)?;
        let Some((capture_time, y, number)) = self.physics.delivered() else {
            return Ok(false);
        };
        let x = self.physics.state();
        self.reading = Some((
            crate::Joints {
                t,
                q: [x.q[0], x.q[1]],
                qd: [x.qd[0], x.qd[1]],
            },
            crate::Frame {
                y,
                capture_time,
                number,
            },
        ));
        Ok(true)
    }
    fn joints(&self) -> Option<crate::Joints> {
        self.reading.map(|r| r.0)
    }
    fn camera(&self) -> Option<crate::Frame> {
        self.reading.map(|r| r.1)
    }
    fn write_volts(&mut self, volts: [f64; 2]) -> Result<(), crate::HardwareError> {
        let v_max = self.physics.scenario.v_max();
        self.volts = Vector2::from(volts).map(|v| v.clamp(-v_max, v_max));
        let h = self.physics.scenario.period();
        let t = self.j as f64 * h;
        if let Err(e) = self.physics.integrate(&self.volts, t, t + h) {
            self.fault = Some(e);
        }
        self.j += 1;
        Ok(())
    }
    fn faults(&self) -> FaultCounters {
        FaultCounters::default()
    }
}

/// A robot may serve without a key ([`Key::LOOPBACK`]) on a loopback address only: the
/// library refuses it as the CLI does.
pub fn check_listen(key: &Key, local: &std::net::SocketAddr) -> Result<(), RobotError> {
    if key.is_loopback_only() && !crate::udp::allowed_without_key(local) {
        return Err(RobotError::NeedsKey(*local));
    }
    Ok(())
}

/// Serves `scenario` on `socket`: waits for a session (an authenticated hello answered by a
/// welcome, then the session's first command), then every control period h of its own clock
/// (absolute deadlines) sends the state (q, q̇ at t_j, the latest delivered frame), takes the
/// session's commands that arrive during the period and integrates the true plant
/// piecewise, each command applied from its arrival on. The camera takes frame n at the
/// first t_j ≥ n/f (as the simulator does) through `pipeline`, delivered `latency_frames`
/// frames late; no frame is taken while the target is outside the image. After
/// `runtime.robot_timeout_periods` periods without a valid command it commands zero and
/// latches (until a new session). Ends on a stop flag, at `max_duration`, after
/// `idle_timeout` without a valid command, when the plant fails, or by fault injection.
pub fn serve(
    scenario: &Scenario,
    socket: &UdpSocket,
    pipeline: Box<dyn FramePipeline>,
    config: &RobotConfig,
) -> Result<RobotReport, RobotError> {
    check_listen(&config.key, &socket.local_addr()?)?;
    let f = &config.faults;
    let h = scenario.period();
    let period = Duration::from_secs_f64(h);
    let v_max = scenario.v_max();
    let timeout_periods = scenario.runtime().robot_timeout_periods;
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
        link: FaultCounters::default(),
        foreign: 0,
        handshakes: 0,
        sessions: 0,
        refused_sessions: 0,
        ignored_after_latch: 0,
        latched_at: None,
        sent: 0,
        dropped: 0,
        delayed: 0,
        garbage: 0,
        last_volts: [0.0; 2],
        realtime,
        rows: Vec::new(),
    };
    let mut link = Link {
        key: config.key.clone(),
        period: h,
        handshakes: Vec::new(),
        next: 0,
    };
    let mut buf = [0u8; MAX_LEN + 1];
    // 1. A session: a hello answered, then its first command.
    let give_up = Instant::now() + config.idle_timeout;
    let (mut active, first) = loop {
        let now = Instant::now();
        if now >= give_up {
            return Err(RobotError::NoController(config.idle_timeout));
        }
        socket.set_read_timeout(Some(give_up - now))?;
        match socket.recv_from(&mut buf) {
            Ok((n, from)) => {
                if let Heard::Open(a, c) = link.hear(&buf[..n], from, None, socket, &mut report)? {
                    break (a, c);
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) => {}
            Err(e) => return Err(e.into()),
        }
    };
    report.sessions += 1;
    report.link.accepted += 1;
    let mut ack = first.seq;
    if first.flags & FLAG_STOP != 0 {
        // A session opened and ended by the same command: nothing was integrated.
        report.ended = "the controller ended the session".to_string();
        if config.realtime {
            crate::os::make_normal();
        }
        return Ok(report);
    }
    let mut volts = Vector2::from(first.volts).map(|v| v.clamp(-v_max, v_max));
    let mut last_valid_at = Instant::now();
    let mut last_cmd_period = 0u64;
    let mut event = Some(RobotEvent::Session);
    let mut physics = Physics::new(scenario, pipeline);
    let mut pending: [(Instant, [u8; crate::protocol::STATE_LEN]); PENDING] =
        [(Instant::now(), [0; crate::protocol::STATE_LEN]); PENDING];
    let mut n_pending = 0usize;
    let max_rows = if config.record {
        crate::MAX_RECORDED_STEPS as usize
    } else {
        0
    };
    report
        .rows
        .reserve(max_rows.min((config.max_duration / h).ceil().max(0.0) as usize + 1));
    let mut state_seq = 0u64;
    let t0 = Instant::now();
    let mut j = 0u64;
    let ended = 'periods: loop {
        let t = j as f64 * h;
        if t > config.max_duration + 1e-9 {
            break "max duration reached".to_string();
        }
        if f.stop_at.is_some_and(|s| t >= s) {
            break "stopped by fault injection (stop_at)".to_string();
        }
        // The camera: no frame while the target is outside the image.
        let frozen = f.freeze_camera_at.is_some_and(|s| t >= s);
        match physics.camera(t, frozen) {
            Ok(true) => {
                event.get_or_insert(RobotEvent::TargetOutside);
            }
            Ok(false) => {}
            Err(e) => break e,
        }
        let x = *physics.state();
        if report.rows.len() < max_rows {
            report.rows.push(RobotRow {
                t,
                q: [x.q[0], x.q[1]],
                qd: [x.qd[0], x.qd[1]],
                u: [volts[0], volts[1]],
                session: active.session,
                ack,
                event: event.take(),
            });
        }
        event = None;
        if let Some((frame_time, y, delivered_no)) = physics.delivered() {
            state_seq += 1;
            let msg = StateMsg {
                session: active.session,
                seq: state_seq,
                t,
                q: [x.q[0], x.q[1]],
                qd: [x.qd[0], x.qd[1]],
                y,
                frame_time,
                frame: delivered_no,
                ack,
                flags: if active.latched { FLAG_LATCHED } else { 0 },
            };
            let bytes = msg.encode(&active.key);
            let now = Instant::now();
            if f.drop > 0.0 && draw.uniform() < f.drop {
                report.dropped += 1;
            } else if f.delay_fraction > 0.0
                && draw.uniform() < f.delay_fraction
                && n_pending < PENDING
            {
                pending[n_pending] = (now + f.delay, bytes);
                n_pending += 1;
                report.delayed += 1;
            } else if socket.send_to(&bytes, active.addr).is_ok() {
                report.sent += 1;
            }
            // Delayed datagrams that are due.
            let mut i = 0;
            while i < n_pending {
                if pending[i].0 <= now {
                    if socket.send_to(&pending[i].1, active.addr).is_ok() {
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
                        b[4] = 1;
                        b.to_vec()
                    }
                    _ => bytes[..bytes.len() / 2].to_vec(),
                };
                let _ = socket.send_to(&g, active.addr);
                report.garbage += 1;
            }
        }
        // Through the period: the session's commands applied from their arrival on.
        let t_next = (j + 1) as f64 * h;
        let deadline = t0 + period.mul_f64((j + 1) as f64);
        let mut t_cur = t;
        let mut stop = false;
        // A period that starts late (the robot was stalled) still reads what is queued —
        // without waiting (a receive timeout is rounded up to the kernel's tick), at most 64
        // datagrams — so that its watchdog never latches with valid commands waiting.
        let mut drained = 0u32;
        let mut nonblocking = false;
        loop {
            let now = Instant::now();
            let late = now + Duration::from_micros(100) >= deadline;
            if late {
                if !nonblocking {
                    socket.set_nonblocking(true)?;
                    nonblocking = true;
                }
                drained += 1;
                if drained > 64 {
                    break;
                }
            } else {
                socket.set_read_timeout(Some(deadline - now - Duration::from_micros(50)))?;
            }
            let Ok((n, from)) = socket.recv_from(&mut buf) else {
                if late {
                    break;
                }
                continue;
            };
            let c = match link.hear(&buf[..n], from, Some(&mut active), socket, &mut report)? {
                Heard::Nothing => continue,
                Heard::Command(c) if active.latched => {
                    if c.flags & FLAG_STOP != 0 {
                        // The controller ends its latched session.
                        stop = true;
                        break;
                    }
                    report.ignored_after_latch += 1;
                    continue;
                }
                Heard::Command(c) => c,
                Heard::Open(a, c) => {
                    if !active.latched {
                        report.refused_sessions += 1;
                        continue;
                    }
                    active = a;
                    // A new session numbers its states from 1 again.
                    state_seq = 0;
                    report.sessions += 1;
                    event = Some(RobotEvent::Session);
                    c
                }
            };
            report.link.accepted += 1;
            let t_arr = if config.zero_latency {
                t_cur
            } else {
                (t0.elapsed().as_secs_f64()).clamp(t_cur, t_next)
            };
            if let Err(e) = physics.integrate(&volts, t_cur, t_arr) {
                break 'periods e;
            }
            t_cur = t_arr;
            volts = if c.flags & FLAG_STOP != 0 {
                // A stop commands zero, whatever volts it carries.
                Vector2::zeros()
            } else {
                Vector2::from(c.volts).map(|v| v.clamp(-v_max, v_max))
            };
            ack = c.seq;
            last_valid_at = Instant::now();
            last_cmd_period = j;
            if c.flags & FLAG_STOP != 0 {
                stop = true;
                break;
            }
        }
        if nonblocking {
            socket.set_nonblocking(false)?;
        }
        if let Err(e) = physics.integrate(&volts, t_cur, t_next) {
            break e;
        }
        report.last_volts = [volts[0], volts[1]];
        j += 1;
        if stop {
            if let Some(r) = report.rows.last_mut() {
                r.event.get_or_insert(RobotEvent::Stop);
            }
            break "the controller ended the session".to_string();
        }
        // The robot's own watchdog: N periods after the period of the last valid command,
        // zero volts, latched until a new session.
        if !active.latched && j - 1 - last_cmd_period >= timeout_periods {
            active.latched = true;
            volts = Vector2::zeros();
            report.latched_at = Some(t_next);
            event = Some(RobotEvent::Latched);
        }
        if last_valid_at.elapsed() > config.idle_timeout {
            break format!("no valid command for {:?}", config.idle_timeout);
        }
        sleep_until(deadline, Duration::from_micros(50));
    };
    report.ended = ended;
    report.periods = j;
    report.t = j as f64 * h;
    report.q = [physics.state().q[0], physics.state().q[1]];
    report.y_true = physics.y_true();
    if config.realtime {
        crate::os::make_normal();
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_csv_has_one_field_per_column_in_every_row() {
        let row = RobotRow {
            t: 0.001,
            q: [0.1, 1.2],
            qd: [0.0, -0.5],
            u: [1.5, -2.0],
            session: 7,
            ack: 3,
            event: Some(RobotEvent::Latched),
        };
        let csv = robot_csv(&[row, RobotRow { event: None, ..row }]);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], robot_csv_header());
        for l in &lines[1..] {
            assert_eq!(l.split(',').count(), ROBOT_COLUMNS.len(), "{l}");
        }
        assert_eq!(lines[1], "0.001,0.1,1.2,0,-0.5,1.5,-2,7,3,latched");
        assert!(lines[2].ends_with(",7,3,"));
    }
}
