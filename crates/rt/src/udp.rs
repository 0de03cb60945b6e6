//! [`Hardware`] over the UDP protocol of [`crate::protocol`]: the controller side.

use crate::hardware::{FaultCounters, Frame, Hardware, HardwareError, Joints};
use crate::key::Key;
use crate::protocol::{
    CommandMsg, DecodeError, FLAG_LATCHED, FLAG_STOP, HelloMsg, MAX_LEN, MacKey, NONCE_LEN, Seq,
    SeqWindow, StateMsg, WelcomeMsg, is_welcome,
};
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// How often a hello (before the welcome) or the session's first command (before the first
/// state) is repeated.
const RETRY: Duration = Duration::from_millis(20);

/// Why a link may not be opened.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// Without a key file only a loopback address is allowed.
    #[error(
        "{0} is not a loopback address: a link off this machine needs a shared key (`amca keygen FILE`, then `--key FILE` on both sides)"
    )]
    NeedsKey(SocketAddr),
    /// Socket trouble.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// Whether an address may be used without a key: loopback only.
pub fn allowed_without_key(addr: &SocketAddr) -> bool {
    addr.ip().is_loopback()
}

#[derive(Debug)]
struct Session {
    id: u64,
    key: MacKey,
    window: SeqWindow,
}

/// A robot behind a UDP socket, in an authenticated session. Only datagrams from the robot's
/// address are read (the socket is connected); the handshake (hello with a fresh nonce, the
/// robot's welcome with its own) gives the session key; every state must carry its MAC, the
/// session number and a sequence number inside the window.
#[derive(Debug)]
pub struct UdpRobot {
    socket: UdpSocket,
    key: Key,
    nonce: [u8; NONCE_LEN],
    session: Option<Session>,
    seq: u64,
    latest: Option<StateMsg>,
    faults: FaultCounters,
    t0: Instant,
    last_retry: Option<Instant>,
    latched: bool,
    /// The control period this controller runs at, s, when known ([`UdpRobot::expecting_period`]).
    period: Option<f64>,
    /// A welcome whose period was not ours: the robot's period, s.
    period_mismatch: Option<f64>,
}

impl UdpRobot {
    /// Binds an ephemeral port (same address family as `robot`) and connects to `robot`,
    /// authenticating with `key` ([`Key::LOOPBACK`] only for a loopback `robot`).
    pub fn connect(robot: SocketAddr, key: Key) -> Result<Self, LinkError> {
        if key.is_loopback_only() && !allowed_without_key(&robot) {
            return Err(LinkError::NeedsKey(robot));
        }
        let local: SocketAddr = match (robot.is_ipv4(), robot.ip().is_loopback()) {
            (true, true) => "127.0.0.1:0",
            (true, false) => "0.0.0.0:0",
            (false, true) => "[::1]:0",
            (false, false) => "[::]:0",
        }
        .parse()
        .map_err(std::io::Error::other)?;
        let socket = UdpSocket::bind(local)?;
        socket.connect(robot)?;
        socket.set_nonblocking(true)?;
        let mut nonce = [0u8; NONCE_LEN];
        getrandom::fill(&mut nonce).map_err(std::io::Error::other)?;
        Ok(Self {
            socket,
            key,
            nonce,
            session: None,
            seq: 0,
            latest: None,
            faults: FaultCounters::default(),
            t0: Instant::now(),
            period: None,
            period_mismatch: None,
            last_retry: None,
            latched: false,
        })
    }

    /// The local address (for tests).
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Refuse a robot whose welcome announces another control period than `h` s (relative
    /// difference above 10⁻⁹): its states would come at the wrong rate for this law. The
    /// next poll then fails with both periods named.
    pub fn expecting_period(mut self, h: f64) -> Self {
        self.period = Some(h);
        self
    }

    /// The session number, once the robot welcomed us.
    pub fn session(&self) -> Option<u64> {
        self.session.as_ref().map(|s| s.id)
    }

    fn send(&mut self, volts: [f64; 2], flags: u32) {
        let Some(s) = &self.session else { return };
        self.seq += 1;
        let msg = CommandMsg {
            session: s.id,
            seq: self.seq,
            t: self.t0.elapsed().as_secs_f64(),
            volts,
            flags,
        };
        if self.socket.send(&msg.encode(&s.key)).is_err() {
            self.faults.send_errors += 1;
        }
    }

    /// Counts a datagram: accepted or why dropped; returns whether a new state came.
    fn take(&mut self, bytes: &[u8]) -> bool {
        self.faults.received += 1;
        let Some(s) = &mut self.session else {
            // Handshake: only a welcome to our own nonce.
            match WelcomeMsg::decode(bytes, self.key.mac()) {
                Ok(w)
                    if w.client == self.nonce
                        && w.session != 0
                        && self
                            .period
                            .is_some_and(|h| (w.period - h).abs() > 1e-9 * h.abs()) =>
                {
                    self.faults.wrong_session += 1;
                    self.period_mismatch = Some(w.period);
                }
                Ok(w) if w.client == self.nonce && w.session != 0 => {
                    self.session = Some(Session {
                        id: w.session,
                        key: self.key.mac().session(w.session, &self.nonce, &w.robot),
                        window: SeqWindow::default(),
                    });
                    self.faults.accepted += 1;
                    // The session's first command (zero volts) confirms it to the robot.
                    self.send([0.0; 2], 0);
                    self.last_retry = Some(Instant::now());
                }
                Ok(_) => self.faults.wrong_session += 1,
                Err(e) => self.faults.dropped(e),
            }
            return false;
        };
        if is_welcome(bytes) {
            // A repeated welcome (ours, resent) or somebody else's: not a state.
            self.faults.dropped(DecodeError::Kind);
            return false;
        }
        match StateMsg::decode(bytes, &s.key, s.id) {
            Err(e) => self.faults.dropped(e),
            Ok(m) => match s.window.accept(m.seq) {
                Seq::Stale => self.faults.stale += 1,
                Seq::OutOfWindow => self.faults.out_of_window += 1,
                Seq::Fresh { lost } => {
                    self.faults.lost += lost;
                    self.latched |= m.flags & FLAG_LATCHED != 0;
                    self.latest = Some(m);
                    self.faults.accepted += 1;
                    return true;
                }
            },
        }
        false
    }
}

impl Hardware for UdpRobot {
    fn poll(&mut self) -> Result<bool, HardwareError> {
        if let (Some(theirs), Some(ours)) = (self.period_mismatch, self.period) {
            return Err(HardwareError(format!(
                "the robot runs at a control period of {theirs} s, this controller at {ours} s: no session opened (set rates.control_period alike on both sides)"
            )));
        }
        // Before the welcome: a hello every 20 ms; before the first state: the session's
        // first command again.
        if self.latest.is_none() && self.last_retry.is_none_or(|t| t.elapsed() > RETRY) {
            self.last_retry = Some(Instant::now());
            if self.session.is_none() {
                let hello = HelloMsg { nonce: self.nonce }.encode(self.key.mac());
                if self.socket.send(&hello).is_err() {
                    self.faults.send_errors += 1;
                }
            } else {
                self.send([0.0; 2], 0);
            }
        }
        let mut fresh = false;
        // One byte more than the longest datagram: a longer one is seen as too long.
        let mut buf = [0u8; MAX_LEN + 1];
        // Bounded: at most 64 datagrams per period are read, the rest wait.
        for _ in 0..64 {
            match self.socket.recv(&mut buf) {
                Ok(n) => fresh |= self.take(&buf[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => {
                    // ECONNREFUSED (the robot's port is closed) and the like: the watchdog
                    // decides when the link is dead.
                    self.faults.recv_errors += 1;
                    break;
                }
            }
        }
        if self.latched {
            return Err(HardwareError(
                "the robot stopped on its own (no valid command within runtime.robot_timeout_periods) and holds zero volts until a new session".into(),
            ));
        }
        Ok(fresh)
    }

    fn joints(&self) -> Option<Joints> {
        self.latest.map(|m| Joints {
            t: m.t,
            q: m.q,
            qd: m.qd,
        })
    }

    fn camera(&self) -> Option<Frame> {
        self.latest.map(|m| Frame {
            y: m.y,
            capture_time: m.frame_time,
            number: m.frame,
        })
    }

    fn write_volts(&mut self, volts: [f64; 2]) -> Result<(), HardwareError> {
        self.send(volts, 0);
        Ok(())
    }

    fn faults(&self) -> FaultCounters {
        self.faults
    }

    fn close(&mut self) {
        // Zero volts with the stop flag, three times (datagrams may be lost).
        for _ in 0..3 {
            self.send([0.0; 2], FLAG_STOP);
        }
    }
}
