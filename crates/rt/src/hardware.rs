//! The hardware interface the runner drives: encoders, the camera, the amplifiers.

use serde::{Deserialize, Serialize};

/// A joint reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joints {
    /// The robot's time of the sample, s since the session started (the clock the camera's
    /// capture times are on).
    pub t: f64,
    /// q, rad.
    pub q: [f64; 2],
    /// q̇, rad/s.
    pub qd: [f64; 2],
}

/// The latest camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// The image feature, px.
    pub y: [f64; 2],
    /// When it was captured, s (the clock of [`Joints::t`]).
    pub capture_time: f64,
    /// Its number (increases by one per new frame).
    pub number: u64,
}

/// What the transport counted (summary.json `hardware`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FaultCounters {
    /// Datagrams (or readings) received.
    pub received: u64,
    /// Accepted (authenticated, of the session and newer than the last accepted).
    pub accepted: u64,
    /// Dropped: wrong size, magic or kind, or a non-finite value.
    pub malformed: u64,
    /// Dropped: another protocol version.
    pub wrong_version: u64,
    /// Dropped: a MAC that is not the key's (forged, corrupted, or of an old session).
    pub unauthenticated: u64,
    /// Dropped: authenticated, but of another session number.
    pub wrong_session: u64,
    /// Dropped: a sequence number not newer than the last accepted (late, duplicated or
    /// replayed).
    pub stale: u64,
    /// Dropped: a sequence number more than `protocol::SEQ_WINDOW` ahead.
    pub out_of_window: u64,
    /// Sequence numbers never seen (gaps): lost on the way.
    pub lost: u64,
    /// Receive errors (e.g. ICMP port unreachable when the robot is gone).
    pub recv_errors: u64,
    /// Send errors.
    pub send_errors: u64,
}

impl FaultCounters {
    /// Counts a dropped datagram by its cause.
    pub fn dropped(&mut self, e: crate::protocol::DecodeError) {
        use crate::protocol::DecodeError as D;
        match e {
            D::Version => self.wrong_version += 1,
            D::Unauthenticated => self.unauthenticated += 1,
            D::Session => self.wrong_session += 1,
            D::Size | D::Magic | D::Kind | D::NonFinite => self.malformed += 1,
        }
    }
}

/// A fault the hardware reports (an amplifier trip, a dead link): the runner stops.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct HardwareError(pub String);

/// A robot as the runner sees it. Implement it for a real arm (see docs/deploy.md and
/// `examples/skeleton.rs`): every method is called from the control thread, once per
/// period, and must not block for long (`poll` takes what has arrived, it does not wait).
pub trait Hardware {
    /// Takes whatever arrived since the last call, without waiting; `Ok(true)` if a new
    /// joint reading came. An `Err` is a fault: the runner commands zero and stops.
    fn poll(&mut self) -> Result<bool, HardwareError>;
    /// The latest joint reading (None before the first).
    fn joints(&self) -> Option<Joints>;
    /// The latest camera frame (None before the first).
    fn camera(&self) -> Option<Frame>;
    /// Sends the amplifier command, V.
    fn write_volts(&mut self, volts: [f64; 2]) -> Result<(), HardwareError>;
    /// What went wrong so far (counters).
    fn faults(&self) -> FaultCounters;
    /// Ends the session after the last command (default: nothing).
    fn close(&mut self) {}
}
