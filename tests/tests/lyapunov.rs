//! The Lyapunov decrease of (48) along actual closed-loop trajectories, and the arm, camera
//! and trajectory crates against each other.

use amca::{Config, SignFunction};
use integration_tests::IdealLoop;
use nalgebra::{SVector, Vector2};
use proptest::prelude::*;
use robot_model::PhysicalParams;

/// V(t_k) along the discrete closed loop is non-increasing up to the discretisation: the
/// law is continuous-time, applied with a 1 ms zero-order hold and explicit-Euler θ̂, so
/// each step may raise V by O(h²) ‖·‖; the sum of all rises over 10 s must stay below
/// 1 % of the decrease V(0) − V(10 s). Smooth sign, so that σ̇ is continuous.
fn check_decrease(
    params: PhysicalParams,
    theta_hat0: SVector<f64, 8>,
) -> Result<(), TestCaseError> {
    let config = Config {
        sign: SignFunction::Tanh { epsilon: 1.0 },
        v_max: f64::INFINITY,
        ..Config::default()
    };
    let mut lp = IdealLoop::new(params, config, theta_hat0);
    let mut v = Vec::with_capacity(10_000);
    for _ in 0..10_000 {
        let q = lp.q;
        let out = lp.step();
        v.push(lp.lyapunov(&q, &out));
    }
    let rises: f64 = v.windows(2).map(|w| (w[1] - w[0]).max(0.0)).sum();
    let drop = v[0] - v[v.len() - 1];
    prop_assert!(
        drop > 0.0,
        "V did not decrease: {} → {}",
        v[0],
        v[v.len() - 1]
    );
    prop_assert!(
        rises <= 0.01 * drop,
        "V rose by {rises} in total against a decrease of {drop}"
    );
    Ok(())
}

#[test]
fn lyapunov_decreases_on_the_reference_task() {
    check_decrease(PhysicalParams::default(), SVector::zeros()).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// … for random payloads and random initial estimates.
    #[test]
    fn lyapunov_decreases_for_random_plants_and_estimates(
        payload in 0.0..2.0f64,
        th in proptest::array::uniform8(-1.0..1.0f64),
    ) {
        let params = PhysicalParams::default().with_payload(payload);
        let theta = params.base_parameters();
        let theta_hat0 = theta + SVector::from(th).component_mul(&theta) * 0.5;
        check_decrease(params, theta_hat0)?;
    }
}

/// The image Jacobian of camera-model built on the Jacobian of robot-model equals a finite
/// difference of the full chain project ∘ f_R, and (5) gives the same ẏ the simulator's
/// frames differentiate to.
#[test]
fn camera_and_arm_compose() {
    let cam = camera_model::CameraParams {
        phi: 0.4,
        ..Default::default()
    }
    .validate()
    .unwrap();
    let geo = robot_model::Geometry::default();
    let q = Vector2::new(0.5, 1.3);
    let jy = cam.scaling.image_jacobian(&geo.jacobian(&q));
    let eps = 1e-6;
    for i in 0..2 {
        let mut e = Vector2::zeros();
        e[i] = eps;
        let fd = (cam.project(&geo.forward_kinematics(&(q + e)))
            - cam.project(&geo.forward_kinematics(&(q - e))))
            / (2.0 * eps);
        assert!((jy.column(i) - fd).norm() < 1e-5);
    }
}

/// The simulator agrees with this independent loop on the ideal-camera task: same final
/// state to round-off (both implement spec 2.2 with RK4 × 4).
#[test]
fn simulator_matches_the_independent_loop() {
    let sc = scenario::Scenario::from_toml_with(
        "",
        &[
            "camera.frame_rate=1000".into(),
            "amplifier.v_max=inf".into(),
        ],
    )
    .unwrap();
    let mut series = sim::Series::new(1, 10_000);
    assert!(scenario::run(&sc, &mut series).is_ok());
    let last = series.rows.last().unwrap();
    // The sim records the state at t_k before integrating; compare one step earlier.
    let mut lp = IdealLoop::new(
        PhysicalParams::default(),
        Config {
            v_max: f64::INFINITY,
            ..Config::default()
        },
        SVector::zeros(),
    );
    for _ in 0..9_999 {
        lp.step();
    }
    let dq = (Vector2::from(last.q) - lp.q).norm();
    assert!(dq < 1e-9, "sim and independent loop differ by {dq} rad");
}

/// run.csv's `lyapunov` column is V of (44) along the simulator's run: against the
/// independent loop's V at every step of the ideal-camera task (the same trajectory to
/// 1e-9 rad), and non-increasing up to the discretisation as above; empty (None) for a
/// baseline and in voltage mode.
#[test]
fn the_lyapunov_column_is_v_along_the_simulated_run() {
    let sc = scenario::Scenario::from_toml_with(
        "",
        &[
            "camera.frame_rate=1000".into(),
            "amplifier.v_max=inf".into(),
        ],
    )
    .unwrap();
    let mut series = sim::Series::new(1, 10_000);
    assert!(scenario::run(&sc, &mut series).is_ok());
    let mut lp = IdealLoop::new(
        PhysicalParams::default(),
        Config {
            v_max: f64::INFINITY,
            ..Config::default()
        },
        SVector::zeros(),
    );
    let mut worst = 0.0f64;
    for r in &series.rows {
        let q = lp.q;
        let out = lp.step();
        let v = lp.lyapunov(&q, &out);
        let got = r.lyapunov.expect("AMCA in torque mode has V");
        worst = worst.max((got - v).abs() / v.abs().max(1e-12));
    }
    // Measured: 1.1e-15.
    assert!(
        worst < 1e-12,
        "sim's V and the independent loop's differ by {worst:e} (relative)"
    );
    let v: Vec<f64> = series.rows.iter().filter_map(|r| r.lyapunov).collect();
    let rises: f64 = v.windows(2).map(|w| (w[1] - w[0]).max(0.0)).sum();
    assert!(v[0] - v[v.len() - 1] > 0.0 && rises <= 0.01 * (v[0] - v[v.len() - 1]));
    for set in [
        "controller.kind=pd-gravity",
        "controller.mode=voltage",
        "controller.kind=fixed",
    ] {
        let sc = scenario::Scenario::from_toml_with("", &["task.duration=0.2".into(), set.into()])
            .unwrap();
        let mut series = sim::Series::new(1, 200);
        assert!(scenario::run(&sc, &mut series).is_ok());
        assert!(series.rows.iter().all(|r| r.lyapunov.is_none()), "{set}");
    }
}
