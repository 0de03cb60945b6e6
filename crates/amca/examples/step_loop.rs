//! Runs N controller steps (default 10 000) on a moving reference, for instruction
//! counting: `valgrind --tool=callgrind target/release/examples/step_loop N`; the
//! difference between two N divided by their difference is the cost of one step,
//! independent of the machine's clock.

use amca::{Amca, Config, Controller, Measurement};
use camera_model::CameraParams;
use nalgebra::{SVector, Vector2};
use robot_model::TwoLinkArm;
use std::hint::black_box;
use trajectory::Quintic;

fn main() {
    let n: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    let cam = CameraParams::default().validate().expect("default camera");
    let arm = TwoLinkArm::default();
    let q = Vector2::new(0.5, 1.3);
    let y = cam.project(&arm.geometry.forward_kinematics(&q));
    let path = Quintic::new(y, y + Vector2::new(-50.0, 80.0), 3.0).expect("path");
    let mut ctl = Controller::new(
        Amca::new(arm, Config::default(), SVector::<f64, 8>::zeros()).expect("config"),
    );
    let mut acc = 0.0;
    for k in 0..n {
        let t = f64::from(k) * 1e-3;
        let m = Measurement {
            t,
            q: q + Vector2::new(1e-5, -1e-5) * f64::from(k % 97),
            qd: Vector2::new(0.01, -0.02),
            y,
            frame_time: t,
        };
        let out = ctl
            .step(black_box(&m), &path.sample(t).into())
            .expect("step");
        acc += out.volts[0];
    }
    println!("{n} steps, checksum {acc:.6}");
}
