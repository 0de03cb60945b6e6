//! Shot and read noise (spec 5.1): their variance, their seeding by (seed, frame, pixel),
//! and the quantile table they are drawn through.

mod common;
use common::*;
use vision::{Roi, inverse_normal_cdf, normal_quantiles};

#[test]
fn the_quantile_function_inverts_the_normal_cdf() {
    for k in 1..400 {
        let p = f64::from(k) / 400.0;
        let x = inverse_normal_cdf(p);
        let back = 0.5 * erfc_by_quadrature(-x / std::f64::consts::SQRT_2);
        assert!((back - p).abs() < 1e-13, "p {p}: Φ(Φ⁻¹(p)) = {back}");
    }
    let t = normal_quantiles();
    assert_eq!(t.len(), 65_536);
    let mean = t.iter().map(|&v| f64::from(v)).sum::<f64>() / 65_536.0;
    let var = t.iter().map(|&v| f64::from(v).powi(2)).sum::<f64>() / 65_536.0;
    assert!(
        mean.abs() < 1e-7 && (var - 1.0).abs() < 1e-6,
        "mean {mean}, var {var}"
    );
    assert!(t.windows(2).all(|w| w[0] < w[1]), "quantiles increase");
    // 4.3 σ tails
    assert!((f64::from(t[0]) + 4.3).abs() < 0.1);
}

fn erfc_by_quadrature(x: f64) -> f64 {
    // erfc(x) = 1 − (2/√π) ∫₀ˣ e^{−t²} dt, composite Simpson (an independent computation)
    let n = 20_000;
    let (a, b) = (0.0, x);
    let h = (b - a) / n as f64;
    let f = |t: f64| (-t * t).exp();
    let mut s = f(a) + f(b);
    for k in 1..n {
        s += f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    1.0 - 2.0 / std::f64::consts::PI.sqrt() * s * h / 3.0
}

#[test]
fn background_noise_has_the_spec_variance() {
    // no target in view: I = I_b everywhere; variance I_b/g_e + σ_r²
    let (i_b, g_e, s_r) = (100.0, 5.0, 3.0);
    let mut r = renderer(512, 512, 4.0, |c| {
        c.background_level = i_b;
        c.gain = g_e;
        c.read_noise = s_r;
        c.seed = 1;
    });
    let img = frame(&mut r, 0, [-100.0, -100.0]);
    let n = img.data().len() as f64;
    let mean = img.data().iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = img
        .data()
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n;
    // rounding adds 1/12 of a level²
    let expected = i_b / g_e + s_r * s_r + 1.0 / 12.0;
    // 262 144 samples: the variance estimate's relative SD is √(2/n) ≈ 0.3 %
    assert!((mean - i_b).abs() < 0.05, "mean {mean}");
    assert!(
        (var / expected - 1.0).abs() < 0.02,
        "var {var}, expected {expected}"
    );
}

#[test]
fn noise_is_fixed_by_seed_frame_and_pixel() {
    let mut r = renderer(200, 150, 8.0, |c| {
        c.read_noise = 3.0;
        c.gain = 2.0;
        c.seed = 42;
    });
    let y = [101.3, 70.2];
    let full = frame(&mut r, 7, y);
    assert_eq!(full, frame(&mut r, 7, y), "same frame, same bits");
    assert_ne!(full, frame(&mut r, 8, y), "another frame, other noise");
    // a region rendered alone has the full frame's bits
    let mut part = r.new_image();
    for roi in [
        Roi::new(83, 51, 37, 41),
        Roi::new(1, 2, 3, 4),
        Roi::new(0, 0, 200, 1),
    ] {
        r.render(7, y, [0.0, 0.0], roi, &mut part).unwrap();
        for j in roi.v0..roi.v1() {
            for i in roi.u0..roi.u1() {
                assert_eq!(
                    part.get(i, j),
                    full.get(i, j),
                    "pixel ({i}, {j}) of {roi:?}"
                );
            }
        }
    }
    let mut other = renderer(200, 150, 8.0, |c| {
        c.read_noise = 3.0;
        c.gain = 2.0;
        c.seed = 43;
    });
    assert_ne!(full, frame(&mut other, 7, y), "another seed, other noise");
}
