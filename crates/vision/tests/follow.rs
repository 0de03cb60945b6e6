//! A moving disc followed for 1 000 frames, through the render-then-track pipeline that
//! renders only the region the tracker reads.

mod common;
use common::*;
use vision::{Pipeline, RenderConfig, TrackerConfig};

#[test]
fn a_moving_disc_is_followed_for_1000_frames() {
    let render = RenderConfig {
        width: 640,
        height: 480,
        radius: 6.0,
        read_noise: 3.0,
        gain: 4.0,
        seed: 3,
        ..RenderConfig::default()
    };
    let mut p = Pipeline::new(render, TrackerConfig::default()).unwrap();
    let (mut sq, mut max) = (0.0, 0.0f64);
    let f_cam = 33.0;
    for n in 0..1000u64 {
        let t = n as f64 / f_cam;
        // a Lissajous path over most of the sensor, up to ≈ 7 px per frame
        let w = 2.0 * std::f64::consts::PI / 20.0;
        let y = [
            320.0 + 250.0 * (w * t).sin(),
            240.0 + 180.0 * (1.3 * w * t).cos(),
        ];
        let y_dot = [
            250.0 * w * (w * t).cos(),
            -180.0 * 1.3 * w * (1.3 * w * t).sin(),
        ];
        let b = p
            .measure(n, y, y_dot)
            .unwrap_or_else(|e| panic!("frame {n}: {e}"));
        assert!(!b.recovered, "frame {n} needed the wider search");
        let e = error(&b, y);
        sq += e * e;
        max = max.max(e);
    }
    let rms = (sq / 1000.0).sqrt();
    println!("1000 frames, σ_r = 3, g_e = 4: RMS {rms:.4} px, max {max:.4} px");
    // shot noise at g_e = 4 e⁻/level adds σ ≈ 7.4 levels on the target (220/4) to σ_r = 3
    assert!(rms <= 0.03, "RMS error {rms}");
    assert!(max <= 0.1, "max error {max}");
}
