//! Benchmarks of the arm model's kernels (criterion; `cargo bench -p robot-model`).
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector2;
use robot_model::*;
use std::hint::black_box;

fn kernels(c: &mut Criterion) {
    let theta = PhysicalParams::default().base_parameters();
    let geo = Geometry::default();
    let q = Vector2::new(0.5, 1.3);
    let qd = Vector2::new(0.3, -0.2);
    let v = Vector2::new(0.1, 0.4);
    let a = Vector2::new(2.0, -1.0);
    let tau = Vector2::new(13.0, -1.0);
    c.bench_function("robot-model/mass_matrix H", |b| {
        b.iter(|| mass_matrix(black_box(&theta), black_box(&q)))
    });
    c.bench_function("robot-model/coriolis_matrix C", |b| {
        b.iter(|| coriolis_matrix(black_box(&theta), black_box(&q), black_box(&qd)))
    });
    c.bench_function("robot-model/gravity_torque g", |b| {
        b.iter(|| gravity_torque(black_box(&theta), black_box(&q)))
    });
    c.bench_function("robot-model/regressor Y", |b| {
        b.iter(|| regressor(black_box(&q), black_box(&qd), black_box(&v), black_box(&a)))
    });
    c.bench_function("robot-model/forward_dynamics", |b| {
        b.iter(|| {
            forward_dynamics(
                black_box(&theta),
                black_box(&q),
                black_box(&qd),
                black_box(&tau),
            )
        })
    });
    c.bench_function("robot-model/jacobian J", |b| {
        b.iter(|| geo.jacobian(black_box(&q)))
    });
}

criterion_group!(benches, kernels);
criterion_main!(benches);
