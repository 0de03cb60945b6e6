//! The whole reference run (10 s simulated, 1 kHz control, RK4 × 4), with and without
//! recording (criterion; `cargo bench -p scenario`).
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use scenario::{Scenario, run};
use sim::Series;
use std::hint::black_box;

fn paper(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
    let sc = Scenario::load(&path, &[]).unwrap();
    let mut g = c.benchmark_group("sim");
    g.sample_size(30);
    g.bench_function("paper run, no recording", |b| {
        b.iter(|| run(black_box(&sc), &mut ()))
    });
    g.bench_function("paper run, recording every step", |b| {
        b.iter(|| {
            let mut s = Series::new(1, sc.steps() as usize);
            let out = run(black_box(&sc), &mut s);
            black_box(s.rows.len());
            out
        })
    });
    // The same task through the image pipeline (spec 5: a 2 cm disc, sensor noise, 5 ms
    // exposure): every frame rendered in the tracker's region of interest and tracked.
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-image.toml");
    let image = Scenario::load(&path, &[]).unwrap();
    g.bench_function("paper-image run (image pipeline), no recording", |b| {
        b.iter(|| run(black_box(&image), &mut ()))
    });
    g.finish();
}

criterion_group!(benches, paper);
criterion_main!(benches);
