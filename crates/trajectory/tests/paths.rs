//! The path interface: the quintic through it is bit for bit the quintic; every path's ẏ_d
//! and ÿ_d are the derivatives of its y_d (central differences); waypoints stop at each
//! point and hold the ends.

use nalgebra::Vector2;
use proptest::prelude::*;
use trajectory::{Fourier, Path, PathSpec, Quintic, Spline, Waypoints};

fn check_derivatives(p: &impl Path<2>, t: f64, scale: f64) {
    let h = 1e-5;
    let (a, b, c) = (p.sample(t - h), p.sample(t), p.sample(t + h));
    let v = (c.position - a.position) / (2.0 * h);
    let acc = (c.velocity - a.velocity) / (2.0 * h);
    assert!(
        (v - b.velocity).norm() <= 1e-5 * scale,
        "ẏ at {t}: {v:?} {:?}",
        b.velocity
    );
    assert!(
        (acc - b.acceleration).norm() <= 1e-4 * scale,
        "ÿ at {t}: {acc:?} {:?}",
        b.acceleration
    );
}

#[test]
fn the_quintic_through_the_interface_is_the_quintic() {
    let q = Quintic::new(Vector2::new(536.0, 360.0), Vector2::new(486.0, 440.0), 3.0).unwrap();
    for k in 0..=400 {
        let t = -0.5 + k as f64 * 0.01;
        assert_eq!(Path::sample(&q, t), q.sample(t));
    }
    assert_eq!(Path::duration(&q), 3.0);
}

proptest! {
    #[test]
    fn fourier_derivatives_are_analytic(
        t in -20.0f64..20.0,
        omega in 0.1f64..3.0,
        a in prop::array::uniform4(-50.0f64..50.0),
    ) {
        let p = Fourier::new(
            Vector2::new(500.0, 400.0),
            omega,
            &[
                (Vector2::new(a[0], a[1]), Vector2::new(a[2], a[3])),
                (Vector2::new(a[3], -a[2]), Vector2::new(0.5 * a[1], a[0])),
            ],
        )
        .unwrap();
        check_derivatives(&p, t, 1.0 + 200.0 * (omega * omega * 4.0));
        // Periodic.
        let (s0, s1) = (p.sample(t), p.sample(t + p.duration()));
        prop_assert!((s0.position - s1.position).norm() < 1e-9 * 1e3);
    }

    #[test]
    fn waypoints_are_c2_and_stop_at_each_point(t in -1.0f64..8.0) {
        let pts = [
            (0.0, Vector2::new(500.0, 400.0)),
            (2.0, Vector2::new(450.0, 420.0)),
            (3.5, Vector2::new(470.0, 380.0)),
            (6.0, Vector2::new(520.0, 390.0)),
        ];
        let p = Waypoints::new(&pts).unwrap();
        if pts.iter().all(|(ti, _)| (t - ti).abs() > 1e-3) {
            check_derivatives(&p, t, 1e3);
        }
        for (ti, yi) in pts {
            let s = p.sample(ti);
            prop_assert!((s.position - yi).norm() < 1e-9);
            prop_assert!(s.velocity.norm() < 1e-9 && s.acceleration.norm() < 1e-9);
        }
        prop_assert_eq!(p.sample(-5.0).position, pts[0].1);
        prop_assert_eq!(p.sample(50.0).position, pts[3].1);
        prop_assert_eq!(p.duration(), 6.0);
    }
}

#[test]
fn bad_paths_are_refused() {
    let y = Vector2::new(1.0, 2.0);
    let e = Waypoints::new(&[(0.0, y)]).unwrap_err().to_string();
    assert_eq!(e, "a waypoint path needs 2 to 64 points, not 1");
    let e = Waypoints::new(&[(0.0, y), (0.0, y)])
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("waypoint 1:"), "{e}");
    assert!(Waypoints::new(&[(0.0, y), (1.0, Vector2::new(f64::NAN, 0.0))]).is_err());
    assert!(Fourier::new(y, 0.0, &[]).is_err());
    assert!(Fourier::new(y, 1.0, &[(y, Vector2::new(f64::INFINITY, 0.0))]).is_err());
}

/// An independent check of the spline: it passes its points, is at rest at its ends, and
/// its value, slope and curvature are continuous at every interior knot (one-sided limits).
#[test]
fn the_spline_passes_its_points_and_is_c2_at_every_knot() {
    let pts: Vec<(f64, Vector2<f64>)> = (0..40)
        .map(|i| {
            let t = i as f64 * 0.25 + 0.01 * (i as f64).sin();
            (
                t,
                Vector2::new(
                    500.0 + 40.0 * (0.7 * t).sin(),
                    400.0 + 30.0 * (1.3 * t).cos(),
                ),
            )
        })
        .collect();
    let s = Spline::new(&pts).unwrap();
    for &(t, y) in &pts {
        assert!((s.sample(t).position - y).norm() < 1e-9, "y({t})");
    }
    assert!(s.sample(pts[0].0).velocity.norm() < 1e-9);
    let end = pts[pts.len() - 1];
    assert!(s.sample(end.0 - 1e-12).velocity.norm() < 1e-6);
    assert_eq!(s.sample(end.0 + 1.0).position, end.1);
    assert_eq!(s.sample(-1.0).position, pts[0].1);
    let e = 1e-9;
    for &(t, _) in &pts[1..pts.len() - 1] {
        let (a, b) = (s.sample(t - e), s.sample(t + e));
        assert!((a.position - b.position).norm() < 1e-6);
        assert!((a.velocity - b.velocity).norm() < 1e-5, "ẏ jumps at {t}");
        assert!(
            (a.acceleration - b.acceleration).norm() < 1e-4,
            "ÿ jumps at {t}"
        );
    }
    for k in 1..390 {
        check_derivatives(&s, 0.025 * k as f64 + 0.003, 100.0);
    }
}

#[test]
fn the_spline_refuses_bad_points() {
    let p = |t: f64, u: f64| (t, Vector2::new(u, 0.0));
    assert!(Spline::new(&[p(0.0, 1.0)]).is_err());
    assert!(Spline::new(&[p(0.0, 1.0), p(0.0, 2.0)]).is_err());
    assert!(Spline::new(&[p(0.0, 1.0), p(1.0, f64::NAN)]).is_err());
    assert!(Spline::new(&[p(f64::NAN, 1.0), p(1.0, 2.0)]).is_err());
    // Two points: a cubic at rest at both ends.
    let s = Spline::new(&[p(0.0, 1.0), p(2.0, 3.0)]).unwrap();
    assert!((s.sample(1.0).position[0] - 2.0).abs() < 1e-12);
    assert!(s.sample(2.0 - 1e-12).velocity.norm() < 1e-9);
}

#[test]
fn a_task_path_starts_at_the_first_feature() {
    let y0 = Vector2::new(530.0, 350.0);
    // The quintic from y0, bit for bit the quintic.
    let spec = PathSpec::Quintic {
        target: Vector2::new(480.0, 430.0),
        t_f: 3.0,
    };
    let q = Quintic::new(y0, Vector2::new(480.0, 430.0), 3.0).unwrap();
    let started = spec.start(&y0).unwrap();
    for k in 0..50 {
        let t = 0.07 * k as f64;
        assert_eq!(started.sample(t), q.sample(t));
    }
    // Waypoints: the placeholder first point becomes y0.
    let w = Waypoints::new(&[(0.0, Vector2::zeros()), (1.0, Vector2::new(500.0, 400.0))]).unwrap();
    let started = PathSpec::Waypoints(w).start(&y0).unwrap();
    assert_eq!(started.sample(0.0).position, y0);
    assert_eq!(started.sample(1.0).position, Vector2::new(500.0, 400.0));
    // An anchored Fourier path passes y0 at t = 0; an unanchored one keeps its centre.
    let f = Fourier::new(
        Vector2::new(1.0, 2.0),
        1.0,
        &[(Vector2::new(5.0, 0.0), Vector2::new(3.0, -4.0))],
    )
    .unwrap();
    let anchored = PathSpec::Fourier {
        path: f,
        anchored: true,
    }
    .start(&y0)
    .unwrap();
    assert!((anchored.sample(0.0).position - y0).norm() < 1e-12);
    let given = PathSpec::Fourier {
        path: f,
        anchored: false,
    }
    .start(&y0)
    .unwrap();
    assert_eq!(given.sample(0.0).position, Vector2::new(4.0, -2.0));
}
