//! The UDP protocol between a controller and a robot (version 1): one state datagram
//! robot → controller per control period, one command datagram controller → robot per
//! control period. Fixed layout, little-endian, every datagram checked (size, magic,
//! version, kind, checksum, finite values) before any field is used.
//!
//! | offset | size | field | state (kind 1, 100 B) | command (kind 2, 52 B) |
//! |---|---|---|---|---|
//! | 0 | 4 | magic `u32` = 0x41434D41 ("AMCA") | ✓ | ✓ |
//! | 4 | 2 | version `u16` = 1 | ✓ | ✓ |
//! | 6 | 2 | kind `u16` | 1 | 2 |
//! | 8 | 8 | seq `u64`, +1 per datagram of a sender | ✓ | ✓ |
//! | 16 | 8 | timestamp `f64`, s of the sender's session clock | robot time t_j | controller time |
//! | 24 | 16 | `f64 × 2` | q, rad | V, volts |
//! | 40 | 16 / 4 | | q̇, rad/s (`f64 × 2`) | flags `u32` (bit 0: stop the session) |
//! | 44 | 4 | | | reserved `u32` = 0 |
//! | 48 | 4 | | | FNV-1a 32 of bytes 0..48 |
//! | 56 | 16 | y `f64 × 2`, px, latest delivered frame | ✓ | |
//! | 72 | 8 | capture time of y `f64`, s (robot clock) | ✓ | |
//! | 80 | 8 | frame number `u64` (+1 per new frame) | ✓ | |
//! | 88 | 8 | seq of the last command applied `u64` | ✓ | |
//! | 96 | 4 | FNV-1a 32 of bytes 0..96 | ✓ | |

/// "AMCA" little-endian.
pub const MAGIC: u32 = 0x4143_4D41;
/// The protocol version.
pub const VERSION: u16 = 1;
/// Size of a state datagram, bytes.
pub const STATE_LEN: usize = 100;
/// Size of a command datagram, bytes.
pub const COMMAND_LEN: usize = 52;
const KIND_STATE: u16 = 1;
const KIND_COMMAND: u16 = 2;
/// Command flag: end the session (the robot stops integrating and exits).
pub const FLAG_STOP: u32 = 1;

/// A state datagram (robot → controller).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateMsg {
    /// Sequence number.
    pub seq: u64,
    /// Robot time of the sample t_j, s.
    pub t: f64,
    /// q, rad.
    pub q: [f64; 2],
    /// q̇, rad/s.
    pub qd: [f64; 2],
    /// Latest delivered image feature, px.
    pub y: [f64; 2],
    /// Its capture time (robot clock), s.
    pub frame_time: f64,
    /// Its frame number.
    pub frame: u64,
    /// Sequence number of the last command the robot applied.
    pub ack: u64,
}

/// A command datagram (controller → robot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandMsg {
    /// Sequence number.
    pub seq: u64,
    /// Controller time, s.
    pub t: f64,
    /// Amplifier command, V.
    pub volts: [f64; 2],
    /// Flags ([`FLAG_STOP`]).
    pub flags: u32,
}

/// Why a datagram was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Wrong length for its kind (or too short for a header).
    #[error("wrong size")]
    Size,
    /// Not this protocol.
    #[error("bad magic")]
    Magic,
    /// Another protocol version.
    #[error("wrong version")]
    Version,
    /// Not the expected kind.
    #[error("wrong kind")]
    Kind,
    /// Checksum mismatch.
    #[error("bad checksum")]
    Checksum,
    /// A NaN or infinite value.
    #[error("non-finite value")]
    NonFinite,
}

/// FNV-1a, 32 bits.
pub fn fnv1a(bytes: &[u8]) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    for b in bytes {
        h ^= u32::from(*b);
        h = h.wrapping_mul(0x0100_0193);
    }
    h
}

fn put_f64(b: &mut [u8], at: usize, v: f64) {
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
}
fn put_u64(b: &mut [u8], at: usize, v: u64) {
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
}
fn get_u64(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}
fn get_f64(b: &[u8], at: usize) -> f64 {
    f64::from_bits(get_u64(b, at))
}
fn get_u32(b: &[u8], at: usize) -> u32 {
    let mut a = [0u8; 4];
    a.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(a)
}

fn header(b: &mut [u8], kind: u16, seq: u64, t: f64) {
    b[0..4].copy_from_slice(&MAGIC.to_le_bytes());
    b[4..6].copy_from_slice(&VERSION.to_le_bytes());
    b[6..8].copy_from_slice(&kind.to_le_bytes());
    put_u64(b, 8, seq);
    put_f64(b, 16, t);
}

fn check(b: &[u8], kind: u16, len: usize) -> Result<(), DecodeError> {
    if b.len() < 8 {
        return Err(DecodeError::Size);
    }
    if get_u32(b, 0) != MAGIC {
        return Err(DecodeError::Magic);
    }
    if u16::from_le_bytes([b[4], b[5]]) != VERSION {
        return Err(DecodeError::Version);
    }
    if u16::from_le_bytes([b[6], b[7]]) != kind {
        return Err(DecodeError::Kind);
    }
    if b.len() != len {
        return Err(DecodeError::Size);
    }
    if get_u32(b, len - 4) != fnv1a(&b[..len - 4]) {
        return Err(DecodeError::Checksum);
    }
    Ok(())
}

impl StateMsg {
    /// The datagram's bytes.
    pub fn encode(&self) -> [u8; STATE_LEN] {
        let mut b = [0u8; STATE_LEN];
        header(&mut b, KIND_STATE, self.seq, self.t);
        for i in 0..2 {
            put_f64(&mut b, 24 + 8 * i, self.q[i]);
            put_f64(&mut b, 40 + 8 * i, self.qd[i]);
            put_f64(&mut b, 56 + 8 * i, self.y[i]);
        }
        put_f64(&mut b, 72, self.frame_time);
        put_u64(&mut b, 80, self.frame);
        put_u64(&mut b, 88, self.ack);
        let c = fnv1a(&b[..96]);
        b[96..100].copy_from_slice(&c.to_le_bytes());
        b
    }

    /// Parses and checks a datagram.
    pub fn decode(b: &[u8]) -> Result<Self, DecodeError> {
        check(b, KIND_STATE, STATE_LEN)?;
        let m = Self {
            seq: get_u64(b, 8),
            t: get_f64(b, 16),
            q: [get_f64(b, 24), get_f64(b, 32)],
            qd: [get_f64(b, 40), get_f64(b, 48)],
            y: [get_f64(b, 56), get_f64(b, 64)],
            frame_time: get_f64(b, 72),
            frame: get_u64(b, 80),
            ack: get_u64(b, 88),
        };
        let finite = [
            m.t,
            m.q[0],
            m.q[1],
            m.qd[0],
            m.qd[1],
            m.y[0],
            m.y[1],
            m.frame_time,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !finite {
            return Err(DecodeError::NonFinite);
        }
        Ok(m)
    }
}

impl CommandMsg {
    /// The datagram's bytes.
    pub fn encode(&self) -> [u8; COMMAND_LEN] {
        let mut b = [0u8; COMMAND_LEN];
        header(&mut b, KIND_COMMAND, self.seq, self.t);
        put_f64(&mut b, 24, self.volts[0]);
        put_f64(&mut b, 32, self.volts[1]);
        b[40..44].copy_from_slice(&self.flags.to_le_bytes());
        let c = fnv1a(&b[..48]);
        b[48..52].copy_from_slice(&c.to_le_bytes());
        b
    }

    /// Parses and checks a datagram.
    pub fn decode(b: &[u8]) -> Result<Self, DecodeError> {
        check(b, KIND_COMMAND, COMMAND_LEN)?;
        let m = Self {
            seq: get_u64(b, 8),
            t: get_f64(b, 16),
            volts: [get_f64(b, 24), get_f64(b, 32)],
            flags: get_u32(b, 40),
        };
        if !(m.t.is_finite() && m.volts[0].is_finite() && m.volts[1].is_finite()) {
            return Err(DecodeError::NonFinite);
        }
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> StateMsg {
        StateMsg {
            seq: 7,
            t: 0.25,
            q: [0.5, 1.3],
            qd: [-0.1, 0.2],
            y: [500.5, 600.25],
            frame_time: 0.2121,
            frame: 8,
            ack: 6,
        }
    }

    #[test]
    fn round_trips() {
        let s = state();
        assert_eq!(StateMsg::decode(&s.encode()), Ok(s));
        let c = CommandMsg {
            seq: 3,
            t: 1.0,
            volts: [1.5, -2.0],
            flags: FLAG_STOP,
        };
        assert_eq!(CommandMsg::decode(&c.encode()), Ok(c));
    }

    #[test]
    fn rejects_every_single_byte_flip_and_truncation() {
        let b = state().encode();
        for i in 0..STATE_LEN {
            let mut x = b;
            x[i] ^= 0x5a;
            assert!(StateMsg::decode(&x).is_err(), "flip at {i} accepted");
        }
        for n in 0..STATE_LEN {
            assert!(StateMsg::decode(&b[..n]).is_err());
        }
        assert_eq!(CommandMsg::decode(&b), Err(DecodeError::Kind));
    }

    #[test]
    fn rejects_other_versions_and_non_finite_values() {
        let mut b = state().encode();
        b[4] = 2;
        assert_eq!(StateMsg::decode(&b), Err(DecodeError::Version));
        let mut s = state();
        s.q[1] = f64::NAN;
        assert_eq!(StateMsg::decode(&s.encode()), Err(DecodeError::NonFinite));
    }

    #[test]
    fn layout_is_the_documented_one() {
        let b = state().encode();
        assert_eq!(&b[0..4], b"AMCA");
        assert_eq!(u16::from_le_bytes([b[4], b[5]]), 1);
        assert_eq!(f64::from_le_bytes(b[24..32].try_into().unwrap()), 0.5);
        assert_eq!(u64::from_le_bytes(b[80..88].try_into().unwrap()), 8);
    }
}
