//! `amca identify`'s cost on a 60 s log at 1 kHz (60 000 rows): reading the CSV, and the
//! estimate (filtering, the stacked regressor, two QR solves, the default IV refinement).
//! Target (issue #22): ≤ 1 s.

use criterion::{Criterion, criterion_group, criterion_main};
use identify::{Columns, Log, Options};

fn log_text(rows: usize) -> String {
    let mut s = String::from("t,q1,q2,u1,u2\n");
    let w = 2.0 * std::f64::consts::PI * 0.1;
    for k in 0..rows {
        let t = k as f64 * 1e-3;
        let (mut q1, mut q2, mut u1, mut u2) = (0.5, 1.3, 0.0, 0.0);
        for h in 1..=5 {
            let hf = h as f64;
            q1 += 0.5 / hf * (hf * w * t + 0.3 * hf).sin();
            q2 += 0.6 / hf * (hf * w * t + 1.1 * hf).cos();
            u1 += 2.0 / hf * (hf * w * t + 0.7 * hf).cos();
            u2 += 1.5 / hf * (hf * w * t + 0.2 * hf).sin();
        }
        s += &format!("{t},{q1},{q2},{u1},{u2}\n");
    }
    s
}

fn bench(c: &mut Criterion) {
    let text = log_text(60_000);
    let log = Log::from_csv("bench", text.as_bytes(), &Columns::default()).unwrap();
    let opts = Options::default();
    c.bench_function("identify/read 60000-row CSV", |b| {
        b.iter(|| {
            Log::from_csv(
                "bench",
                std::hint::black_box(text.as_bytes()),
                &Columns::default(),
            )
            .unwrap()
        })
    });
    c.bench_function("identify/estimate 60 s at 1 kHz", |b| {
        b.iter(|| {
            identify::identify(std::hint::black_box(std::slice::from_ref(&log)), &opts).unwrap()
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
