//! The per-period cost of the authenticated link: a state and a command encoded (HMAC-SHA-256
//! under the session key) and decoded (MAC checked), as each side does once per period.

use criterion::{Criterion, criterion_group, criterion_main};
use rt::protocol::{CommandMsg, MacKey, StateMsg};
use std::hint::black_box;

fn link(c: &mut Criterion) {
    let key = MacKey::new([7; 32]).session(42, &[1; 16], &[2; 16]);
    let state = StateMsg {
        session: 42,
        seq: 7,
        t: 0.25,
        q: [0.5, 1.3],
        qd: [-0.1, 0.2],
        y: [500.5, 600.25],
        frame_time: 0.2121,
        frame: 8,
        ack: 6,
        flags: 0,
    };
    let cmd = CommandMsg {
        session: 42,
        seq: 3,
        t: 1.0,
        volts: [1.5, -2.0],
        flags: 0,
    };
    let s = state.encode(&key);
    let k = cmd.encode(&key);
    c.bench_function("link/state encode", |b| {
        b.iter(|| black_box(&state).encode(&key))
    });
    c.bench_function("link/state decode", |b| {
        b.iter(|| StateMsg::decode(black_box(&s), &key, 42))
    });
    c.bench_function("link/command encode", |b| {
        b.iter(|| black_box(&cmd).encode(&key))
    });
    c.bench_function("link/command decode", |b| {
        b.iter(|| CommandMsg::decode(black_box(&k), &key, 42))
    });
}

criterion_group!(benches, link);
criterion_main!(benches);
