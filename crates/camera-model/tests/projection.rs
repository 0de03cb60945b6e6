//! Projection identities and finite-difference checks (spec 1.2).
//!
//! Tolerances: pixel values are O(10³) and α_λ ≈ 570 px/m, so one rounding is ≈ 1e-13 px;
//! round trips allow 1e-9. Central differences with ε = 1e-6 s (or rad) on a function of
//! size O(10³) px carry round-off ≈ 1e-16 · 10³ / 1e-6 ≈ 1e-7 px/s, hence 1e-5.

use camera_model::*;
use nalgebra::{Matrix2, Vector2};
use proptest::prelude::*;
use robot_model::Geometry;

fn camera_strategy() -> impl Strategy<Value = CameraParams> {
    (
        10_000.0..100_000.0f64,
        0.002..0.05f64,
        0.2..3.0f64,
        -3.2..3.2f64,
        (-1.0..1.0f64, -1.0..1.0f64),
    )
        .prop_map(|(alpha, lambda, z, phi, (ox, oy))| CameraParams {
            alpha,
            lambda,
            z,
            phi,
            optical_center: [ox, oy],
            ..CameraParams::default()
        })
}

proptest! {
    #[test]
    fn r_phi_is_symmetric_and_its_own_inverse(phi in -10.0..10.0f64) {
        let r = rotation(phi);
        prop_assert_eq!(r, r.transpose());
        prop_assert!((r * r - Matrix2::identity()).norm() < 1e-15);
        prop_assert!((r.determinant() + 1.0).abs() < 1e-15); // a reflection
    }

    #[test]
    fn unproject_inverts_project(p in camera_strategy(), x in (-1.0..1.0f64, -1.0..1.0f64)) {
        let cam = p.validate().unwrap();
        let x = Vector2::new(x.0, x.1);
        let y = cam.project(&x);
        prop_assert!((cam.unproject(&y) - x).norm() < 1e-12);
        prop_assert!((cam.project(&cam.unproject(&y)) - y).norm() < 1e-9);
    }

    /// ẏ of (5) equals the derivative of the projection along a moving arm, and the image
    /// Jacobian α_λ R_φ J equals ∂(project ∘ f_R)/∂q.
    #[test]
    fn image_velocity_and_jacobian_match_finite_differences(
        p in camera_strategy(),
        q in (-3.0..3.0f64, -3.0..3.0f64),
        qd in (-3.0..3.0f64, -3.0..3.0f64),
    ) {
        let cam = p.validate().unwrap();
        let arm = Geometry::default();
        let (q, qd) = (Vector2::new(q.0, q.1), Vector2::new(qd.0, qd.1));
        let y_of = |q: &Vector2<f64>| cam.project(&arm.forward_kinematics(q));
        let eps = 1e-6;
        let ydot = cam.scaling.image_velocity(&(arm.jacobian(&q) * qd));
        let ydot_fd = (y_of(&(q + qd * eps)) - y_of(&(q - qd * eps))) / (2.0 * eps);
        prop_assert!((ydot - ydot_fd).norm() < 1e-5, "{ydot} vs {ydot_fd}");
        let jy = cam.scaling.image_jacobian(&arm.jacobian(&q));
        for i in 0..2 {
            let mut e = Vector2::zeros();
            e[i] = eps;
            let col = (y_of(&(q + e)) - y_of(&(q - e))) / (2.0 * eps);
            prop_assert!((jy.column(i) - col).norm() < 1e-5);
        }
    }
}

#[test]
fn defaults_are_the_spec_values() {
    let p = CameraParams::default();
    assert_eq!(p.alpha, 67_567.0);
    assert_eq!(p.lambda, 0.0085);
    assert!((p.alpha_lambda() - 67_567.0 * 0.0085 / 1.0085).abs() < 1e-12);
    let cam = p.validate().unwrap();
    // φ = 0: image y2 grows downwards while the robot's y grows upwards.
    let up = cam.project(&Vector2::new(0.15, 0.30)) - cam.project(&Vector2::new(0.15, 0.20));
    assert!(up[0].abs() < 1e-12 && up[1] < 0.0);
    assert!(cam.contains(&Vector2::new(0.0, 1023.9)));
    assert!(!cam.contains(&Vector2::new(1024.0, 10.0)));
    assert!(!cam.contains(&Vector2::new(-0.1, 10.0)));
}

#[test]
fn calibration_error_perturbs_only_the_belief() {
    let p = CameraParams::default();
    let belief = p.believed(&Calibration {
        alpha_lambda_error: 0.1,
        phi_error: 0.2,
    });
    assert!((belief.alpha_lambda - 1.1 * p.alpha_lambda()).abs() < 1e-9);
    assert_eq!(belief.r_phi, rotation(0.2));
    assert_eq!(
        p.believed(&Calibration::default()),
        p.validate().unwrap().scaling
    );
}

#[test]
fn invalid_parameters_name_the_field() {
    let p = CameraParams {
        lambda: 0.0,
        z: f64::NAN,
        resolution: [0, 10],
        ..CameraParams::default()
    };
    let mut names = Vec::new();
    assert_eq!(p.check(|n, _, _| names.push(n)), 3);
    assert_eq!(names, ["lambda", "z", "resolution[0]"]);
    match p.validate() {
        Err(Error::InvalidParameter {
            name: "lambda",
            reason,
            ..
        }) => assert_eq!(reason, "must be positive"),
        other => panic!("unexpected {other:?}"),
    }
}
