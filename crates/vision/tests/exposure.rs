//! Spec 5.3: with T_e > 0 and a constant image velocity, the blurred centroid equals the
//! projection at t_n − T_e/2 (the exposure acts as a latency of T_e/2); defocus keeps it.

mod common;
use common::*;
use proptest::prelude::*;
use vision::{Tracker, TrackerConfig, Weights};

const W: u32 = 128;

fn blurred_tracker(weights: Weights, halo: u32) -> Tracker {
    let config = TrackerConfig {
        weights,
        halo,
        ..TrackerConfig::default()
    };
    Tracker::new(config, W, W).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn exposure_is_a_latency_of_half_the_exposure(
        u in 56.0f64..72.0, v in 56.0f64..72.0, rho in 5.0f64..12.0,
        speed in 100.0f64..600.0, angle in 0.0f64..std::f64::consts::TAU,
        exposure in 0.002f64..0.01,
    ) {
        let y_dot = [speed * angle.cos(), speed * angle.sin()];
        let mut r = renderer(W, W, rho, |c| c.exposure = exposure);
        let mut img = r.new_image();
        r.render(0, [u, v], y_dot, img.full(), &mut img).unwrap();
        let mid = [u - y_dot[0] * exposure / 2.0, v - y_dot[1] * exposure / 2.0];
        let travel = speed * exposure;
        // the streak's soft ends reach travel/2 beyond the thresholded component
        let mut t = blurred_tracker(Weights::Intensity, 2 + (travel / 2.0).ceil() as u32);
        let b = t.start(&img, [u, v]).unwrap();
        prop_assert!(error(&b, mid) <= 0.01, "error to y(t_n − T_e/2): {}", error(&b, mid));
        // and it is not the end-of-exposure position
        prop_assert!((error(&b, [u, v]) - travel / 2.0).abs() <= 0.01);
        let mut t = blurred_tracker(Weights::Binary, 1);
        let b = t.start(&img, [u, v]).unwrap();
        prop_assert!(error(&b, mid) <= 0.25, "binary error to y(t_n − T_e/2): {}", error(&b, mid));
    }

    #[test]
    fn defocus_keeps_the_intensity_centroid(
        u in 56.0f64..72.0, v in 56.0f64..72.0, rho in 5.0f64..12.0, sigma in 0.3f64..2.0,
    ) {
        let mut r = renderer(W, W, rho, |c| c.defocus = sigma);
        let img = frame(&mut r, 0, [u, v]);
        let mut t = blurred_tracker(Weights::Intensity, 2 + (3.0 * sigma).ceil() as u32);
        let b = t.start(&img, [u, v]).unwrap();
        prop_assert!(error(&b, [u, v]) <= 0.01, "error {}", error(&b, [u, v]));
    }
}

#[test]
fn exposure_sample_count_follows_the_travel() {
    let r = renderer(W, W, 5.0, |c| c.exposure = 0.01);
    assert_eq!(r.config().exposure_samples([0.0, 0.0]), 1);
    // 100 px/s × 10 ms = 1 px of travel at ≤ 1/8 px per sample (the default step)
    assert_eq!(r.config().exposure_samples([100.0, 0.0]), 8);
    assert_eq!(r.config().exposure_samples([100.0, 1.0]), 9);
    assert_eq!(
        r.config().exposure_samples([1e12, 0.0]),
        vision::MAX_EXPOSURE_SAMPLES
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The midpoint rule over the exposure at the default step (a sample per
    /// `exposure_step` px of travel) against a 64× finer one: every pixel's blurred
    /// coverage Ā within 1/256 of a pixel (spec 5.1's accuracy for A), read from 16-bit
    /// frames with the full range between background and target (one level = 1/65 535).
    #[test]
    fn the_default_exposure_step_keeps_the_blurred_coverage_within_1_256(
        u in 56.0f64..72.0, v in 56.0f64..72.0, rho in 1.0f64..12.0,
        travel in 0.05f64..6.0, angle in 0.0f64..std::f64::consts::TAU,
    ) {
        let exposure = 0.005;
        let speed = travel / exposure;
        let y_dot = [speed * angle.cos(), speed * angle.sin()];
        let frame = |step_scale: f64| {
            let mut r = renderer(W, W, rho, |c| {
                c.bits = 16;
                c.background_level = 0.0;
                c.target_level = 65_535.0;
                c.exposure = exposure;
                c.exposure_step *= step_scale;
            });
            let mut img = r.new_image();
            r.render(0, [u, v], y_dot, img.full(), &mut img).unwrap();
            img
        };
        let (coarse, fine) = (frame(1.0), frame(1.0 / 64.0));
        let worst = coarse
            .data()
            .iter()
            .zip(fine.data())
            .map(|(&a, &b)| (f64::from(a) - f64::from(b)).abs() / 65_535.0)
            .fold(0.0, f64::max);
        prop_assert!(worst <= 1.0 / 256.0, "max |ΔĀ| = {worst} (1/{:.0})", 1.0 / worst);
    }
}
