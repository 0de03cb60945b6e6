//! The UDP protocol between a controller and a robot (version 2): an authenticated
//! session. A handshake binds one controller to one robot with fresh nonces; then one state
//! datagram robot → controller and one command datagram controller → robot per control
//! period. Fixed layout, little-endian; every datagram is checked (size, magic, version,
//! kind, its MAC, its session, a sequence number inside the session's window, finite
//! values) before any field is used. docs/deploy.md shows the byte layout with the
//! handshake.
//!
//! **Keys.** Both sides hold a 32-byte shared key K ([`crate::Key`], `amca keygen`). The
//! handshake datagrams carry HMAC-SHA-256(K, bytes)[..16]. From the two nonces the session
//! key is K_s = HMAC-SHA-256(K, "amca/2 session" ‖ session ‖ n_c ‖ n_r), and every state
//! and command carries HMAC-SHA-256(K_s, bytes)[..16]. Without a key file both sides use
//! the all-zero key ([`crate::Key::LOOPBACK`]): the same datagrams, integrity against
//! accidents only, allowed on loopback only.
//!
//! | datagram | kind | size | body (after the 24-byte header) |
//! |---|---|---|---|
//! | hello, controller → robot | 3 | 56 B | n_c (16 B) |
//! | welcome, robot → controller | 4 | 80 B | n_c (16 B), n_r (16 B), robot's period h `f64` |
//! | state, robot → controller | 1 | 128 B | t, q, q̇, y, frame time, frame, ack, flags |
//! | command, controller → robot | 2 | 72 B | t, V, flags |
//!
//! Header, every datagram: magic `u32` = 0x41434D41 ("AMCA") at 0, version `u16` = 2 at 4,
//! kind `u16` at 6, session `u64` at 8 (0 in a hello), seq `u64` at 16 (0 in the
//! handshake; from 1, +1 per datagram of a sender in a session); the last 16 bytes are the
//! MAC of all bytes before them.

use hmac::{Hmac, Mac};
use sha2::Sha256;

/// "AMCA" little-endian.
pub const MAGIC: u32 = 0x4143_4D41;
/// The protocol version.
pub const VERSION: u16 = 2;
/// Size of a state datagram, bytes.
pub const STATE_LEN: usize = 128;
/// Size of a command datagram, bytes.
pub const COMMAND_LEN: usize = 72;
/// Size of a hello datagram, bytes.
pub const HELLO_LEN: usize = 56;
/// Size of a welcome datagram, bytes.
pub const WELCOME_LEN: usize = 80;
/// The longest datagram (receive buffers are one byte longer: a longer one is seen as
/// too long, not truncated).
pub const MAX_LEN: usize = STATE_LEN;
/// Bytes of a MAC (HMAC-SHA-256 truncated).
pub const MAC_LEN: usize = 16;
/// Bytes of a nonce.
pub const NONCE_LEN: usize = 16;
const HEADER_LEN: usize = 24;
const KIND_STATE: u16 = 1;
const KIND_COMMAND: u16 = 2;
const KIND_HELLO: u16 = 3;
const KIND_WELCOME: u16 = 4;
/// Command flag: end the session (the robot commands zero and ends it).
pub const FLAG_STOP: u32 = 1;
/// State flag: the robot has stopped on its own (no valid command for
/// `runtime.robot_timeout_periods` periods) and holds zero volts until a new session.
pub const FLAG_LATCHED: u32 = 1;
/// How far ahead of the last accepted sequence number a datagram may be: a real peer sends
/// one per period, so a larger jump is not one (about a minute at 1 kHz).
pub const SEQ_WINDOW: u64 = 65_536;

type HmacSha256 = Hmac<Sha256>;

/// A MAC key: the shared key (handshake) or a session key.
#[derive(Clone, PartialEq, Eq)]
pub struct MacKey([u8; 32]);

impl std::fmt::Debug for MacKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("MacKey(…)")
    }
}

impl MacKey {
    /// From its bytes.
    pub const fn new(bytes: [u8; 32]) -> Self {
        Self(bytes)
    }

    pub(crate) fn bytes(&self) -> &[u8; 32] {
        &self.0
    }

    fn mac(&self, parts: &[&[u8]]) -> HmacSha256 {
        // HMAC takes a key of any length: this cannot fail.
        let mut m = HmacSha256::new_from_slice(&self.0).expect("HMAC takes any key length");
        for p in parts {
            m.update(p);
        }
        m
    }

    /// The session key of a handshake: HMAC-SHA-256(K, "amca/2 session" ‖ session ‖ n_c ‖ n_r).
    pub fn session(
        &self,
        session: u64,
        client: &[u8; NONCE_LEN],
        robot: &[u8; NONCE_LEN],
    ) -> MacKey {
        let out = self
            .mac(&[b"amca/2 session", &session.to_le_bytes(), client, robot])
            .finalize()
            .into_bytes();
        let mut k = [0u8; 32];
        k.copy_from_slice(&out);
        MacKey(k)
    }

    fn sign(&self, b: &mut [u8]) {
        let n = b.len() - MAC_LEN;
        let tag = self.mac(&[&b[..n]]).finalize().into_bytes();
        b[n..].copy_from_slice(&tag[..MAC_LEN]);
    }

    /// Whether the last 16 bytes of `b` are the MAC of the rest (in constant time).
    fn verify(&self, b: &[u8]) -> bool {
        let n = b.len() - MAC_LEN;
        self.mac(&[&b[..n]]).verify_truncated_left(&b[n..]).is_ok()
    }
}

/// A state datagram (robot → controller).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateMsg {
    /// Session.
    pub session: u64,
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
    /// Flags ([`FLAG_LATCHED`]).
    pub flags: u32,
}

/// A command datagram (controller → robot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandMsg {
    /// Session.
    pub session: u64,
    /// Sequence number.
    pub seq: u64,
    /// Controller time, s.
    pub t: f64,
    /// Amplifier command, V.
    pub volts: [f64; 2],
    /// Flags ([`FLAG_STOP`]).
    pub flags: u32,
}

/// A hello (controller → robot): asks for a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HelloMsg {
    /// The controller's fresh nonce n_c.
    pub nonce: [u8; NONCE_LEN],
}

/// A welcome (robot → controller): grants a session.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WelcomeMsg {
    /// The session number (the robot's choice, never 0).
    pub session: u64,
    /// The controller's nonce, echoed.
    pub client: [u8; NONCE_LEN],
    /// The robot's fresh nonce n_r.
    pub robot: [u8; NONCE_LEN],
    /// The robot's control period, s.
    pub period: f64,
}

/// Why a datagram was dropped (each counted apart, [`crate::FaultCounters`]).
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
    /// The MAC is not the sender's key's: forged, corrupted or of another session.
    #[error("not authenticated")]
    Unauthenticated,
    /// Authenticated but for another session number.
    #[error("another session")]
    Session,
    /// A NaN or infinite value.
    #[error("non-finite value")]
    NonFinite,
}

fn put_f64(b: &mut [u8], at: usize, v: f64) {
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
}
fn put_u64(b: &mut [u8], at: usize, v: u64) {
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
}
fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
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
fn get_nonce(b: &[u8], at: usize) -> [u8; NONCE_LEN] {
    let mut a = [0u8; NONCE_LEN];
    a.copy_from_slice(&b[at..at + NONCE_LEN]);
    a
}

fn header(b: &mut [u8], kind: u16, session: u64, seq: u64) {
    b[0..4].copy_from_slice(&MAGIC.to_le_bytes());
    b[4..6].copy_from_slice(&VERSION.to_le_bytes());
    b[6..8].copy_from_slice(&kind.to_le_bytes());
    put_u64(b, 8, session);
    put_u64(b, 16, seq);
}

/// The kind of a datagram whose header is this protocol's (any version-2 kind), without
/// checking its MAC.
pub fn kind_of(b: &[u8]) -> Result<u16, DecodeError> {
    if b.len() < HEADER_LEN + MAC_LEN {
        return Err(DecodeError::Size);
    }
    if get_u32(b, 0) != MAGIC {
        return Err(DecodeError::Magic);
    }
    if u16::from_le_bytes([b[4], b[5]]) != VERSION {
        return Err(DecodeError::Version);
    }
    Ok(u16::from_le_bytes([b[6], b[7]]))
}

/// Whether `b` is a hello (by its header only).
pub fn is_hello(b: &[u8]) -> bool {
    kind_of(b) == Ok(KIND_HELLO)
}

/// Whether `b` is a welcome (by its header only).
pub fn is_welcome(b: &[u8]) -> bool {
    kind_of(b) == Ok(KIND_WELCOME)
}

fn check(
    b: &[u8],
    kind: u16,
    len: usize,
    key: &MacKey,
    session: Option<u64>,
) -> Result<(), DecodeError> {
    if kind_of(b)? != kind {
        return Err(DecodeError::Kind);
    }
    if b.len() != len {
        return Err(DecodeError::Size);
    }
    if !key.verify(b) {
        return Err(DecodeError::Unauthenticated);
    }
    if session.is_some_and(|s| get_u64(b, 8) != s) {
        return Err(DecodeError::Session);
    }
    Ok(())
}

impl HelloMsg {
    /// The datagram's bytes, signed with the shared key.
    pub fn encode(&self, key: &MacKey) -> [u8; HELLO_LEN] {
        let mut b = [0u8; HELLO_LEN];
        header(&mut b, KIND_HELLO, 0, 0);
        b[24..40].copy_from_slice(&self.nonce);
        key.sign(&mut b);
        b
    }

    /// Parses and authenticates a hello.
    pub fn decode(b: &[u8], key: &MacKey) -> Result<Self, DecodeError> {
        check(b, KIND_HELLO, HELLO_LEN, key, Some(0))?;
        Ok(Self {
            nonce: get_nonce(b, 24),
        })
    }
}

impl WelcomeMsg {
    /// The datagram's bytes, signed with the shared key.
    pub fn encode(&self, key: &MacKey) -> [u8; WELCOME_LEN] {
        let mut b = [0u8; WELCOME_LEN];
        header(&mut b, KIND_WELCOME, self.session, 0);
        b[24..40].copy_from_slice(&self.client);
        b[40..56].copy_from_slice(&self.robot);
        put_f64(&mut b, 56, self.period);
        key.sign(&mut b);
        b
    }

    /// Parses and authenticates a welcome.
    pub fn decode(b: &[u8], key: &MacKey) -> Result<Self, DecodeError> {
        check(b, KIND_WELCOME, WELCOME_LEN, key, None)?;
        let m = Self {
            session: get_u64(b, 8),
            client: get_nonce(b, 24),
            robot: get_nonce(b, 40),
            period: get_f64(b, 56),
        };
        if !m.period.is_finite() {
            return Err(DecodeError::NonFinite);
        }
        Ok(m)
    }
}

impl StateMsg {
    /// The datagram's bytes, signed with the session key.
    pub fn encode(&self, key: &MacKey) -> [u8; STATE_LEN] {
        let mut b = [0u8; STATE_LEN];
        header(&mut b, KIND_STATE, self.session, self.seq);
        put_f64(&mut b, 24, self.t);
        for i in 0..2 {
            put_f64(&mut b, 32 + 8 * i, self.q[i]);
            put_f64(&mut b, 48 + 8 * i, self.qd[i]);
            put_f64(&mut b, 64 + 8 * i, self.y[i]);
        }
        put_f64(&mut b, 80, self.frame_time);
        put_u64(&mut b, 88, self.frame);
        put_u64(&mut b, 96, self.ack);
        put_u32(&mut b, 104, self.flags);
        key.sign(&mut b);
        b
    }

    /// Parses and authenticates a state of `session`.
    pub fn decode(b: &[u8], key: &MacKey, session: u64) -> Result<Self, DecodeError> {
        check(b, KIND_STATE, STATE_LEN, key, Some(session))?;
        let m = Self {
            session,
            seq: get_u64(b, 16),
            t: get_f64(b, 24),
            q: [get_f64(b, 32), get_f64(b, 40)],
            qd: [get_f64(b, 48), get_f64(b, 56)],
            y: [get_f64(b, 64), get_f64(b, 72)],
            frame_time: get_f64(b, 80),
            frame: get_u64(b, 88),
            ack: get_u64(b, 96),
            flags: get_u32(b, 104),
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
    /// The datagram's bytes, signed with the session key.
    pub fn encode(&self, key: &MacKey) -> [u8; COMMAND_LEN] {
        let mut b = [0u8; COMMAND_LEN];
        header(&mut b, KIND_COMMAND, self.session, self.seq);
        put_f64(&mut b, 24, self.t);
        put_f64(&mut b, 32, self.volts[0]);
        put_f64(&mut b, 40, self.volts[1]);
        put_u32(&mut b, 48, self.flags);
        key.sign(&mut b);
        b
    }

    /// Parses and authenticates a command of `session`.
    pub fn decode(b: &[u8], key: &MacKey, session: u64) -> Result<Self, DecodeError> {
        check(b, KIND_COMMAND, COMMAND_LEN, key, Some(session))?;
        let m = Self {
            session,
            seq: get_u64(b, 16),
            t: get_f64(b, 24),
            volts: [get_f64(b, 32), get_f64(b, 40)],
            flags: get_u32(b, 48),
        };
        if !(m.t.is_finite() && m.volts[0].is_finite() && m.volts[1].is_finite()) {
            return Err(DecodeError::NonFinite);
        }
        Ok(m)
    }
}

/// Where a sequence number falls against the last accepted one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seq {
    /// Newer and inside the window: take it; `lost` numbers were skipped.
    Fresh {
        /// Sequence numbers skipped (lost on the way).
        lost: u64,
    },
    /// Not newer than the last accepted: late, duplicated or replayed.
    Stale,
    /// More than [`SEQ_WINDOW`] ahead: no real peer jumps so far.
    OutOfWindow,
}

/// The receiving side's sequence window: strictly increasing, at most [`SEQ_WINDOW`]
/// ahead (the first accepted number of a session is at most [`SEQ_WINDOW`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SeqWindow {
    last: u64,
}

impl SeqWindow {
    /// Classifies `seq`; moves the window when it is fresh.
    pub fn accept(&mut self, seq: u64) -> Seq {
        if seq <= self.last {
            Seq::Stale
        } else if seq - self.last > SEQ_WINDOW {
            Seq::OutOfWindow
        } else {
            let lost = seq - self.last - 1;
            self.last = seq;
            Seq::Fresh { lost }
        }
    }

    /// The last accepted sequence number (0: none yet).
    pub fn last(&self) -> u64 {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: MacKey = MacKey::new([7u8; 32]);

    fn state() -> StateMsg {
        StateMsg {
            session: 42,
            seq: 7,
            t: 0.25,
            q: [0.5, 1.3],
            qd: [-0.1, 0.2],
            y: [500.5, 600.25],
            frame_time: 0.2121,
            frame: 8,
            ack: 6,
            flags: FLAG_LATCHED,
        }
    }

    #[test]
    fn round_trips() {
        let s = state();
        assert_eq!(StateMsg::decode(&s.encode(&K), &K, 42), Ok(s));
        let c = CommandMsg {
            session: 42,
            seq: 3,
            t: 1.0,
            volts: [1.5, -2.0],
            flags: FLAG_STOP,
        };
        assert_eq!(CommandMsg::decode(&c.encode(&K), &K, 42), Ok(c));
        let h = HelloMsg { nonce: [9; 16] };
        assert_eq!(HelloMsg::decode(&h.encode(&K), &K), Ok(h));
        let w = WelcomeMsg {
            session: 5,
            client: [1; 16],
            robot: [2; 16],
            period: 0.001,
        };
        assert_eq!(WelcomeMsg::decode(&w.encode(&K), &K), Ok(w));
    }

    #[test]
    fn rejects_every_single_byte_flip_and_truncation() {
        let b = state().encode(&K);
        for i in 0..STATE_LEN {
            let mut x = b;
            x[i] ^= 0x5a;
            assert!(
                StateMsg::decode(&x, &K, 42).is_err(),
                "flip at {i} accepted"
            );
        }
        for n in 0..STATE_LEN {
            assert!(StateMsg::decode(&b[..n], &K, 42).is_err());
        }
        assert_eq!(CommandMsg::decode(&b, &K, 42), Err(DecodeError::Kind));
    }

    #[test]
    fn another_key_another_session_or_a_reflected_kind_is_refused() {
        let b = state().encode(&K);
        let other = MacKey::new([8u8; 32]);
        assert_eq!(
            StateMsg::decode(&b, &other, 42),
            Err(DecodeError::Unauthenticated)
        );
        assert_eq!(StateMsg::decode(&b, &K, 43), Err(DecodeError::Session));
        // A command's bytes relabelled as a state (kind and length changed) fail the MAC.
        let c = CommandMsg {
            session: 42,
            seq: 1,
            t: 0.0,
            volts: [0.0; 2],
            flags: 0,
        }
        .encode(&K);
        let mut s = [0u8; STATE_LEN];
        s[..COMMAND_LEN].copy_from_slice(&c);
        s[6] = 1;
        assert!(StateMsg::decode(&s, &K, 42).is_err());
        // Session keys differ with either nonce.
        let a = K.session(1, &[1; 16], &[2; 16]);
        assert_ne!(a, K.session(1, &[1; 16], &[3; 16]));
        assert_ne!(a, K.session(1, &[4; 16], &[2; 16]));
        assert_ne!(a, K.session(2, &[1; 16], &[2; 16]));
    }

    #[test]
    fn rejects_other_versions_and_non_finite_values() {
        let mut b = state().encode(&K);
        b[4] = 1;
        assert_eq!(StateMsg::decode(&b, &K, 42), Err(DecodeError::Version));
        let mut s = state();
        s.q[1] = f64::NAN;
        assert_eq!(
            StateMsg::decode(&s.encode(&K), &K, 42),
            Err(DecodeError::NonFinite)
        );
    }

    #[test]
    fn the_sequence_window_takes_newer_numbers_within_its_width() {
        let mut w = SeqWindow::default();
        assert_eq!(w.accept(1), Seq::Fresh { lost: 0 });
        assert_eq!(w.accept(1), Seq::Stale);
        assert_eq!(w.accept(4), Seq::Fresh { lost: 2 });
        assert_eq!(w.accept(3), Seq::Stale);
        assert_eq!(w.accept(1_000_000_000), Seq::OutOfWindow);
        assert_eq!(
            w.accept(4 + SEQ_WINDOW),
            Seq::Fresh {
                lost: SEQ_WINDOW - 1
            }
        );
        assert_eq!(w.last(), 4 + SEQ_WINDOW);
        let mut fresh = SeqWindow::default();
        assert_eq!(fresh.accept(SEQ_WINDOW + 1), Seq::OutOfWindow);
    }

    #[test]
    fn layout_is_the_documented_one() {
        let b = state().encode(&K);
        assert_eq!(&b[0..4], b"AMCA");
        assert_eq!(u16::from_le_bytes([b[4], b[5]]), 2);
        assert_eq!(u16::from_le_bytes([b[6], b[7]]), 1);
        assert_eq!(u64::from_le_bytes(b[8..16].try_into().unwrap()), 42);
        assert_eq!(u64::from_le_bytes(b[16..24].try_into().unwrap()), 7);
        assert_eq!(f64::from_le_bytes(b[32..40].try_into().unwrap()), 0.5);
        assert_eq!(u64::from_le_bytes(b[88..96].try_into().unwrap()), 8);
        assert_eq!(u32::from_le_bytes(b[104..108].try_into().unwrap()), 1);
        // The MAC: HMAC-SHA-256 of bytes 0..112 under the key, first 16 bytes.
        let full = K.mac(&[&b[..112]]).finalize().into_bytes();
        assert_eq!(&b[112..], &full[..16]);
    }

    /// HMAC-SHA-256 of RFC 4231, test case 2 (key "Jefe"): the crate is the standard one.
    #[test]
    fn hmac_matches_rfc_4231() {
        let mut m = HmacSha256::new_from_slice(b"Jefe").unwrap();
        m.update(b"what do ya want for nothing?");
        let out = m.finalize().into_bytes();
        let hex: String = out.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(
            hex,
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
        );
    }
}
