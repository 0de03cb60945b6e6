//! Tracking one frame in its region of interest (goal ≤ 20 µs) and rendering plus
//! tracking a full 1024 × 1024 frame (goal ≤ 5 ms).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vision::{Pipeline, RenderConfig, Renderer, Tracker, TrackerConfig, Weights};

fn setup(radius: f64, read_noise: f64) -> (Renderer, vision::Image) {
    let config = RenderConfig {
        radius,
        read_noise,
        seed: 7,
        ..RenderConfig::default()
    };
    let r = Renderer::new(config).unwrap();
    let img = r.new_image();
    (r, img)
}

fn bench(c: &mut Criterion) {
    let y = [512.3, 498.6];
    for (radius, noise) in [(5.695, 0.0), (5.695, 3.0), (20.0, 3.0)] {
        for weights in [Weights::Binary, Weights::Intensity] {
            let (mut r, mut img) = setup(radius, noise);
            r.render(0, y, [0.0; 2], img.full(), &mut img).unwrap();
            let config = TrackerConfig {
                weights,
                ..TrackerConfig::default()
            };
            let mut t = Tracker::new(config, 1024, 1024).unwrap();
            t.start(&img, y).unwrap();
            c.bench_function(
                &format!("vision/track ROI rho={radius} sigma_r={noise} {weights:?}"),
                |b| b.iter(|| black_box(t.track(black_box(&img)).unwrap())),
            );
        }
    }
    for noise in [0.0, 3.0] {
        let (mut r, mut img) = setup(5.695, noise);
        let mut t = Tracker::new(TrackerConfig::default(), 1024, 1024).unwrap();
        r.render(0, y, [0.0; 2], img.full(), &mut img).unwrap();
        t.start(&img, y).unwrap();
        let mut n = 0u64;
        c.bench_function(
            &format!("vision/render full 1024x1024 + track, sigma_r={noise}"),
            |b| {
                b.iter(|| {
                    n += 1;
                    r.render(n, y, [30.0, -20.0], img.full(), &mut img).unwrap();
                    black_box(t.track(&img).unwrap())
                })
            },
        );
    }
    let (mut r, mut img) = setup(5.695, 3.0);
    let mut t = Tracker::new(TrackerConfig::default(), 1024, 1024).unwrap();
    r.render(0, y, [0.0; 2], img.full(), &mut img).unwrap();
    t.start(&img, y).unwrap();
    let mut n = 0u64;
    c.bench_function("vision/render search region + track, sigma_r=3", |b| {
        b.iter(|| {
            n += 1;
            let region = t.next_search_region();
            r.render(n, y, [30.0, -20.0], region, &mut img).unwrap();
            black_box(t.track(&img).unwrap())
        })
    });
}

/// What the simulator's image pipeline does per frame: render the region of interest of a
/// moving disc and track it (`vision::Pipeline::measure`).
fn pipeline(c: &mut Criterion) {
    for (radius, noise) in [(5.695, 3.0), (11.39, 3.0), (20.0, 3.0)] {
        let config = RenderConfig {
            radius,
            read_noise: noise,
            gain: 20.0,
            seed: 7,
            ..RenderConfig::default()
        };
        let mut p = Pipeline::new(config, TrackerConfig::default()).unwrap();
        p.measure(0, [512.3, 498.6], [0.0; 2]).unwrap();
        let mut n = 0u64;
        c.bench_function(
            &format!("vision/pipeline measure rho={radius} sigma_r={noise} g_e=20"),
            |b| {
                b.iter(|| {
                    n += 1;
                    // a slow circle: the disc stays in its region of interest
                    let a = n as f64 * 1e-3;
                    let y = [512.3 + 3.0 * a.cos(), 498.6 + 3.0 * a.sin()];
                    black_box(p.measure(n, y, [0.0; 2]).unwrap())
                })
            },
        );
    }
}

criterion_group!(benches, bench, pipeline);
criterion_main!(benches);
