//! Benchmarks of one controller step and of the camera and path kernels it uses
//! (criterion; `cargo bench -p amca`).
#![allow(missing_docs)]

use amca::*;
use camera_model::CameraParams;
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{SVector, Vector2};
use robot_model::{PhysicalParams, TwoLinkArm, TwoLinkVoltageArm, voltage_parameters};
use std::hint::black_box;
use trajectory::Quintic;

fn step(c: &mut Criterion) {
    let cam = CameraParams::default().validate().unwrap();
    let params = PhysicalParams::default();
    let q = Vector2::new(0.5, 1.3);
    let y = cam.project(&params.geometry().forward_kinematics(&q)) + Vector2::new(0.7, -0.4);
    let path = Quintic::new(y, y + Vector2::new(-50.0, 80.0), 3.0).unwrap();
    let r: Reference = path.sample(1.2).into();
    let m = Measurement {
        t: 1.2,
        q,
        qd: Vector2::new(0.2, -0.1),
        y,
        frame_time: 1.19,
    };

    let mut torque = Controller::new(
        Amca::new(
            TwoLinkArm::new(params.geometry()),
            Config::default(),
            SVector::zeros(),
        )
        .unwrap(),
    );
    torque.step(&m, &r).unwrap();
    c.bench_function("amca/step torque mode (P = 8)", |b| {
        b.iter(|| torque.step(black_box(&m), black_box(&r)))
    });

    let vcfg = Config::default();
    let theta_v = voltage_parameters(&params.base_parameters(), &Vector2::new(4.0, 2.5));
    let mut voltage = Controller::new(
        Amca::new(TwoLinkVoltageArm::new(params.geometry()), vcfg, theta_v).unwrap(),
    );
    voltage.step(&m, &r).unwrap();
    c.bench_function("amca/step voltage mode (P = 11)", |b| {
        b.iter(|| voltage.step(black_box(&m), black_box(&r)))
    });

    c.bench_function("camera-model/project", |b| {
        b.iter(|| cam.project(black_box(&Vector2::new(0.2, 0.45))))
    });
    c.bench_function("trajectory/quintic sample", |b| {
        b.iter(|| path.sample(black_box(1.234)))
    });
}

criterion_group!(benches, step);
criterion_main!(benches);
