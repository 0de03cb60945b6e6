//! The quintic's boundary conditions, derivatives and peaks (spec 1.3).
//!
//! Tolerances: positions are O(10³) px, so rounding is ≈ 1e-13; central differences with
//! ε = 1e-6 s on such values carry ≈ 1e-7 px/s round-off, hence 1e-5 for ẏ_d and 1e-3
//! for ÿ_d (a second layer of differencing divides by ε once more, with ε = 1e-4 there).

use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;
use trajectory::*;

fn path_strategy() -> impl Strategy<Value = Quintic<2>> {
    (
        (0.0..1000.0f64, 0.0..1000.0f64),
        (-300.0..300.0f64, -300.0..300.0f64),
        0.1..10.0f64,
    )
        .prop_map(|(a, d, t_f)| {
            let a = Vector2::new(a.0, a.1);
            Quintic::new(a, a + Vector2::new(d.0, d.1), t_f).unwrap()
        })
}

proptest! {
    #[test]
    fn boundary_values(path in path_strategy()) {
        let s0 = path.sample(0.0);
        prop_assert_eq!(s0.position, path.start());
        prop_assert_eq!(s0.velocity, Vector2::zeros());
        prop_assert_eq!(s0.acceleration, Vector2::zeros());
        // Approaching t_f from below the polynomial meets the held end point continuously.
        let near = path.sample(path.duration() * (1.0 - 1e-9));
        prop_assert!((near.position - path.end()).norm() < 1e-6);
        // ẏ_d ∝ (1 − τ)² and ÿ_d ∝ (1 − τ) near the end: scale by the path's own peaks.
        prop_assert!(near.velocity.norm() <= 1e-12 * (1.0 + path.peak_velocity()));
        prop_assert!(near.acceleration.norm() <= 1e-7 * (1.0 + path.peak_acceleration()));
        let s_f = path.sample(path.duration());
        prop_assert_eq!(s_f.position, path.end());
        prop_assert_eq!(s_f.velocity, Vector2::zeros());
    }

    #[test]
    fn derivatives_match_finite_differences(path in path_strategy(), frac in 0.01..0.99f64) {
        let t = frac * path.duration();
        let eps = 1e-6;
        let s = path.sample(t);
        let vel_fd = (path.sample(t + eps).position - path.sample(t - eps).position) / (2.0 * eps);
        prop_assert!((s.velocity - vel_fd).norm() < 1e-5 * (1.0 + s.velocity.norm()));
        let eps = 1e-4;
        let acc_fd = (path.sample(t + eps).velocity - path.sample(t - eps).velocity) / (2.0 * eps);
        prop_assert!((s.acceleration - acc_fd).norm() < 1e-3 * (1.0 + s.acceleration.norm()));
    }

    /// The motion is monotone along the segment and never leaves it.
    #[test]
    fn monotone_along_the_segment(path in path_strategy()) {
        let d = path.end() - path.start();
        prop_assume!(d.norm() > 1e-6);
        let mut last = -1e-12;
        for i in 0..=200 {
            let t = path.duration() * f64::from(i) / 200.0;
            let p = path.sample(t).position - path.start();
            let along = p.dot(&d) / d.norm_squared();
            prop_assert!(along >= last - 1e-12 && along <= 1.0 + 1e-12);
            prop_assert!((p - d * along).norm() < 1e-9 * (1.0 + d.norm()));
            last = along;
        }
    }

    #[test]
    fn peaks_are_the_closed_forms(path in path_strategy()) {
        let t_f = path.duration();
        let vmid = path.sample(t_f / 2.0).velocity.norm();
        prop_assert!((vmid - path.peak_velocity()).abs() < 1e-9 * (1.0 + vmid));
        let t_acc = t_f * (0.5 - 3f64.sqrt() / 6.0);
        let amax = path.sample(t_acc).acceleration.norm();
        prop_assert!((amax - path.peak_acceleration()).abs() < 1e-9 * (1.0 + amax));
        // And nothing on a fine grid exceeds them.
        for i in 0..=1000 {
            let s = path.sample(t_f * f64::from(i) / 1000.0);
            prop_assert!(s.velocity.norm() <= path.peak_velocity() * (1.0 + 1e-12));
            prop_assert!(s.acceleration.norm() <= path.peak_acceleration() * (1.0 + 1e-12));
        }
    }
}

#[test]
fn outside_the_interval() {
    let path = Quintic::new(
        Vector3::new(1.0, 2.0, 3.0),
        Vector3::new(4.0, 5.0, 6.0),
        2.0,
    )
    .unwrap();
    for t in [-5.0, -1e-12, f64::NAN] {
        let s = path.sample(t);
        assert_eq!(s.position, path.start());
        assert_eq!(s.velocity, Vector3::zeros());
    }
    for t in [2.0, 3.0, f64::INFINITY] {
        assert_eq!(path.sample(t).position, path.end());
        assert_eq!(path.sample(t).acceleration, Vector3::zeros());
    }
}

#[test]
fn invalid_paths_are_errors() {
    let a = Vector2::new(0.0, 0.0);
    for t_f in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(Quintic::new(a, a, t_f), Err(Error::InvalidDuration { .. })),
            "t_f = {t_f}"
        );
    }
    assert_eq!(
        Quintic::new(a, Vector2::new(f64::NAN, 0.0), 1.0),
        Err(Error::NonFiniteEndpoint)
    );
}
