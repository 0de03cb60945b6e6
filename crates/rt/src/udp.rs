//! [`Hardware`] over the UDP protocol of [`crate::protocol`]: the controller side.

use crate::hardware::{FaultCounters, Frame, Hardware, HardwareError, Joints};
use crate::protocol::{CommandMsg, DecodeError, FLAG_STOP, STATE_LEN, StateMsg};
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// A robot behind a UDP socket. Only datagrams from the robot's address are read (the
/// socket is connected); each is checked before use, and only a sequence number newer
/// than the last accepted one is taken.
#[derive(Debug)]
pub struct UdpRobot {
    socket: UdpSocket,
    seq: u64,
    last_seq: Option<u64>,
    latest: Option<StateMsg>,
    faults: FaultCounters,
    t0: Instant,
    last_hello: Option<Instant>,
}

impl UdpRobot {
    /// Binds an ephemeral port (same address family as `robot`) and connects to `robot`.
    pub fn connect(robot: SocketAddr) -> std::io::Result<Self> {
        let local: SocketAddr = if robot.is_ipv4() {
            "0.0.0.0:0".parse().map_err(std::io::Error::other)?
        } else {
            "[::]:0".parse().map_err(std::io::Error::other)?
        };
        let socket = UdpSocket::bind(local)?;
        socket.connect(robot)?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            seq: 0,
            last_seq: None,
            latest: None,
            faults: FaultCounters::default(),
            t0: Instant::now(),
            last_hello: None,
        })
    }

    /// The local address (for tests).
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    fn send(&mut self, volts: [f64; 2], flags: u32) -> std::io::Result<()> {
        self.seq += 1;
        let msg = CommandMsg {
            seq: self.seq,
            t: self.t0.elapsed().as_secs_f64(),
            volts,
            flags,
        };
        self.socket.send(&msg.encode()).map(|_| ())
    }

    /// Counts a datagram: accepted or why dropped; returns whether it was accepted.
    fn take(&mut self, bytes: &[u8]) -> bool {
        self.faults.received += 1;
        match StateMsg::decode(bytes) {
            Err(DecodeError::Version) => self.faults.wrong_version += 1,
            Err(_) => self.faults.malformed += 1,
            Ok(m) => match self.last_seq {
                Some(last) if m.seq <= last => self.faults.stale += 1,
                last => {
                    if let Some(last) = last {
                        self.faults.lost += m.seq - last - 1;
                    }
                    self.last_seq = Some(m.seq);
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
        // Before the first state: say hello (a zero command) every 20 ms.
        if self.latest.is_none()
            && self
                .last_hello
                .is_none_or(|t| t.elapsed() > Duration::from_millis(20))
        {
            self.last_hello = Some(Instant::now());
            if self.send([0.0; 2], 0).is_err() {
                self.faults.send_errors += 1;
            }
        }
        let mut fresh = false;
        // One byte more than a state: a longer datagram is seen as too long, not truncated.
        let mut buf = [0u8; STATE_LEN + 1];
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
        if self.send(volts, 0).is_err() {
            self.faults.send_errors += 1;
        }
        Ok(())
    }

    fn faults(&self) -> FaultCounters {
        self.faults
    }

    fn close(&mut self) {
        // Zero volts with the stop flag, three times (datagrams may be lost).
        for _ in 0..3 {
            if self.send([0.0; 2], FLAG_STOP).is_err() {
                self.faults.send_errors += 1;
            }
        }
    }
}
