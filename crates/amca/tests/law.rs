//! The control law against the theory of spec section 2.
//!
//! Tolerances: the Lyapunov identity is algebraic, so V̇ and −s_rᵀ K_DP s_r differ only
//! by rounding in a sum of terms of size M (the largest of |s_rᵀ H ṡ_r|, |½ s_rᵀ Ḣ s_r|,
//! |θ̃ᵀ Γ⁻¹ θ̂̇|); 1e-9 × M leaves a factor 10⁴–10⁵ over double-precision rounding for
//! the 2×2 solves with condition numbers up to ≈ 10². Central differences along the flow
//! use ε = 1e-6 s: truncation ε² q⃛_r ≈ 1e-9, round-off u |q̇_r| / ε ≈ 1e-9.

use amca::Error;
use amca::*;
use camera_model::{CameraParams, ImageScaling};
use nalgebra::{SVector, Vector2};
use proptest::prelude::*;
use robot_model::*;

fn v2() -> impl Strategy<Value = Vector2<f64>> {
    (-1.0..1.0f64, -1.0..1.0f64).prop_map(|(a, b)| Vector2::new(a, b))
}

fn params() -> impl Strategy<Value = PhysicalParams> {
    (0.5..2.0f64, 0.5..2.0f64, 0.5..2.0f64, 0.0..2.0f64).prop_map(|(m1, m2, i, d)| PhysicalParams {
        m1: 5.0 * m1,
        m2: 3.2 * m2,
        i1: 0.045 * i,
        i2: 0.035 * i,
        d1: 1.8 * d,
        d2: 1.2 * d,
        ..PhysicalParams::default()
    })
}

#[derive(Debug, Clone)]
struct Case {
    p: PhysicalParams,
    q: Vector2<f64>,
    qd: Vector2<f64>,
    theta_hat: SVector<f64, 8>,
    sigma: Vector2<f64>,
    s0: Vector2<f64>,
    t: f64,
    dy: Vector2<f64>,
    r: Reference,
    k_p: f64,
    phi: f64,
}

fn case() -> impl Strategy<Value = Case> {
    (
        params(),
        (-1.5..1.5f64, 0.2..2.9f64),
        v2(),
        proptest::array::uniform8(-20.0..20.0f64),
        (v2(), v2(), 0.0..5.0f64),
        (v2(), v2(), v2(), v2()),
        (1.0..20.0f64, -3.2..3.2f64),
    )
        .prop_map(
            |(p, q, qd, th, (sigma, s0, t), (dy, yd, ydd, yddd), (k_p, phi))| Case {
                p,
                q: Vector2::new(q.0, q.1),
                qd: qd * 2.0,
                theta_hat: SVector::from(th),
                sigma,
                s0: s0 * 50.0,
                t,
                dy: dy * 60.0,
                r: Reference {
                    y_d: Vector2::new(500.0, 400.0) + yd * 100.0,
                    y_dot_d: ydd * 80.0,
                    y_ddot_d: yddd * 100.0,
                },
                k_p,
                phi,
            },
        )
}

fn config(camera: ImageScaling, k_p: f64, k_a: [f64; 2]) -> Config {
    Config {
        gains: Gains {
            k_p: [k_p; 2],
            ..Gains::default()
        },
        camera,
        k_a_hat: k_a,
        v_max: f64::INFINITY,
        ..Config::default()
    }
}

fn camera_with_phi(phi: f64) -> camera_model::Camera {
    CameraParams {
        phi,
        ..CameraParams::default()
    }
    .validate()
    .unwrap()
}

/// The law's state of a case: σ, θ̂ and s(0) set, the rest initial.
fn case_state<const P: usize>(c: &Case, theta_hat: SVector<f64, P>) -> State<P> {
    let mut st = State::new(theta_hat);
    st.sigma = c.sigma;
    st.s0 = Some((0.0, c.s0));
    st
}

/// Builds the law and the case's state and evaluates it.
fn evaluate(
    c: &Case,
) -> (
    TorqueAmca,
    State<8>,
    Output<Signals<8>>,
    camera_model::Camera,
    Measurement,
) {
    let cam = camera_with_phi(c.phi);
    let arm = TwoLinkArm::new(c.p.geometry());
    let law = Amca::new(arm, config(cam.scaling, c.k_p, [4.0, 2.5]), c.theta_hat).unwrap();
    let st = case_state(c, c.theta_hat);
    let y = c.r.y_d + c.dy;
    let m = Measurement {
        t: c.t,
        q: c.q,
        qd: c.qd,
        y,
        frame_time: c.t,
    };
    let out = law.evaluate(&st, &m, &c.r).unwrap();
    (law, st, out, cam, m)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// (28), (44), (48): with exact calibration and no saturation, V̇ along the plant's
    /// forward dynamics and the adaptive law equals −s_rᵀ K_DP s_r ≤ 0.
    #[test]
    fn lyapunov_derivative_is_minus_sr_kdp_sr(c in case()) {
        let (_, _, out, cam, _) = evaluate(&c);
        let sg = out.signals;
        let theta = c.p.base_parameters();
        let tau = sg.law; // torque mode, K̂_a = K_a, no saturation: applied torque = law
        let qdd = forward_dynamics(&theta, &c.q, &c.qd, &tau).unwrap();
        let h = mass_matrix(&theta, &c.q);
        let hd = mass_matrix_dot(&theta, &c.q, &c.qd);
        let sr = sg.s_r;
        let sr_dot = qdd - sg.q_ddot_r;
        let theta_tilde = sg.theta_hat - theta;
        let gamma = Gains::default().gamma;
        let terms = [
            sr.dot(&(h * sr_dot)),
            0.5 * sr.dot(&(hd * sr)),
            theta_tilde.dot(&sg.theta_hat_dot) / gamma,
        ];
        let v_dot: f64 = terms.iter().sum();
        let j = c.p.geometry().jacobian(&c.q);
        let k_dp = friction_matrix(&theta) + j.transpose() * j * (cam.scaling.alpha_lambda * c.k_p);
        let expected = -sr.dot(&(k_dp * sr));
        let scale = terms.iter().map(|x| x.abs()).fold(expected.abs(), f64::max);
        prop_assert!((v_dot - expected).abs() <= 1e-9 * scale, "V̇ = {v_dot}, −s_rᵀK_DP s_r = {expected}, scale {scale}");
        prop_assert!(expected <= 0.0);
    }

    /// (16), (17): s_r = (1/α_λ) J⁻¹ R_φ s_y = q̇ − q̇_r and s_y = α_λ R_φ J s_r.
    #[test]
    fn sliding_variable_identities(c in case()) {
        let (_, _, out, cam, _) = evaluate(&c);
        let sg = out.signals;
        let j = c.p.geometry().jacobian(&c.q);
        let a = cam.scaling.alpha_lambda;
        let r = cam.scaling.r_phi;
        prop_assert!((sg.s_r - (c.qd - sg.q_dot_r)).norm() <= 1e-9 * (1.0 + c.qd.norm() + sg.q_dot_r.norm()));
        prop_assert!((sg.s_y - r * j * sg.s_r * a).norm() <= 1e-9 * (1.0 + sg.s_y.norm()));
        // s_y = s1 + K_γ σ (37).
        prop_assert!((sg.s_y - (sg.s1 + sg.sigma * 0.09)).norm() <= 1e-9 * (1.0 + sg.s_y.norm()));
    }

    /// q̈_r is the time derivative of q̇_r along the closed loop: q̇_r evaluated at
    /// t ± ε on the flow (q ± ε q̇, q̇ ± ε q̈, σ ± ε σ̇, y consistent with q) differences
    /// to q̈_r.
    #[test]
    fn q_ddot_r_is_the_derivative_of_q_dot_r(c in case()) {
        let (law, st, out, cam, _) = evaluate(&c);
        let theta = c.p.base_parameters();
        let qdd = forward_dynamics(&theta, &c.q, &c.qd, &out.signals.law).unwrap();
        let path = trajectory::Quintic::new(c.r.y_d, c.r.y_d + Vector2::new(-50.0, 80.0), 3.0).unwrap();
        let geo = c.p.geometry();
        let eps = 1e-6;
        // q̇_r depends on (t, q, σ) only (y = y(q), ẏ_r has no ẏ), so any smooth q̈ works
        // for the flow; the plant's is used.
        let at = |dt: f64, sigma_dot: Vector2<f64>| {
            let mut st = st.clone();
            st.sigma = c.sigma + sigma_dot * dt;
            let q = c.q + c.qd * dt + qdd * (0.5 * dt * dt);
            let qd = c.qd + qdd * dt;
            let y = cam.project(&geo.forward_kinematics(&q));
            let t = 1.0 + dt;
            let m = Measurement { t, q, qd, y, frame_time: t };
            law.evaluate(&st, &m, &path.sample(t).into()).unwrap().signals
        };
        let s0 = at(0.0, Vector2::zeros());
        prop_assume!(s0.s1.iter().all(|x| x.abs() > 1e-3)); // sign(s1) constant over ±ε
        let plus = at(eps, s0.sigma_dot);
        let minus = at(-eps, s0.sigma_dot);
        let fd = (plus.q_dot_r - minus.q_dot_r) / (2.0 * eps);
        prop_assert!((fd - s0.q_ddot_r).norm() <= 1e-5 * (1.0 + s0.q_ddot_r.norm()), "fd {fd} vs q̈_r {}", s0.q_ddot_r);
    }

    /// Voltage mode: with θ̂_v equal to the true decoupled parameters and K_p in volts
    /// (K_a⁻¹ K_p), the voltage command equals K_a⁻¹ times the torque-mode command.
    #[test]
    fn voltage_mode_matches_scaled_torque_mode(c in case(), ka in (1.0..6.0f64, 1.0..6.0f64)) {
        let k_a = Vector2::new(ka.0, ka.1);
        let theta = c.p.base_parameters();
        let cam = camera_with_phi(c.phi);
        let m = Measurement { t: c.t, q: c.q, qd: c.qd, y: c.r.y_d + c.dy, frame_time: c.t };
        let tq = Amca::new(TwoLinkArm::new(c.p.geometry()), config(cam.scaling, c.k_p, [ka.0, ka.1]), theta).unwrap();
        let vcfg = Config {
            gains: Gains { k_p: [c.k_p / k_a[0], c.k_p / k_a[1]], ..Gains::default() },
            ..config(cam.scaling, c.k_p, [1.0, 1.0])
        };
        let theta_v = voltage_parameters(&theta, &k_a);
        let vq = Amca::new(TwoLinkVoltageArm::new(c.p.geometry()), vcfg, theta_v).unwrap();
        let t_out = tq.evaluate(&case_state(&c, theta), &m, &c.r).unwrap();
        let v_out = vq.evaluate(&case_state(&c, theta_v), &m, &c.r).unwrap();
        prop_assert!((v_out.volts - t_out.volts).norm() <= 1e-9 * (1.0 + t_out.volts.norm()));
        prop_assert!((t_out.volts - t_out.signals.law.component_div(&k_a)).norm() <= 1e-12 * (1.0 + t_out.volts.norm()));
    }
}

/// With θ̂ = θ, zero tracking error and s(0) = 0 the command is the inverse-dynamics torque
/// of the desired motion.
#[test]
fn feedforward_is_exact_inverse_dynamics() {
    let p = PhysicalParams::default();
    let theta = p.base_parameters();
    let cam = CameraParams::default().validate().unwrap();
    let geo = p.geometry();
    let q = Vector2::new(0.5, 1.3);
    let qd = Vector2::new(0.2, -0.3);
    let y = cam.project(&geo.forward_kinematics(&q));
    let y_dot = cam.scaling.image_velocity(&(geo.jacobian(&q) * qd));
    let y_ddot_d = Vector2::new(30.0, -20.0);
    let r = Reference {
        y_d: y,
        y_dot_d: y_dot,
        y_ddot_d,
    };
    let mut ctl = Controller::new(
        Amca::new(
            TwoLinkArm::new(geo),
            config(cam.scaling, 7.0, [4.0, 2.5]),
            theta,
        )
        .unwrap(),
    );
    let out = ctl
        .step(
            &Measurement {
                t: 0.0,
                q,
                qd,
                y,
                frame_time: 0.0,
            },
            &r,
        )
        .unwrap();
    // Desired joint acceleration: ÿ = α R (J q̈ + J̇ q̇)  ⇒  q̈_d = J⁻¹ (R ÿ/α − J̇ q̇).
    let a = cam.scaling.alpha_lambda;
    let jinv = geo.jacobian_inverse(&q).unwrap();
    let qdd_d = jinv * (cam.scaling.r_phi * y_ddot_d / a - geo.jacobian_dot(&q, &qd) * qd);
    let tau_id = inverse_dynamics(&theta, &q, &qd, &qd, &qdd_d);
    assert!(
        (out.signals.law - tau_id).norm() < 1e-9 * tau_id.norm(),
        "{} vs {}",
        out.signals.law,
        tau_id
    );
    assert!(out.signals.s_y.norm() < 1e-9 && out.signals.theta_hat_dot.norm() < 1e-9);
}

/// s1(0) = 0 by construction (s_d absorbs s(0)), σ(0) = 0, and s(0) is latched once.
#[test]
fn first_step_latches_s0() {
    let cam = CameraParams::default().validate().unwrap();
    let geo = Geometry::default();
    let q = Vector2::new(0.5, 1.3);
    let mut ctl = Controller::new(
        Amca::new(TwoLinkArm::new(geo), Config::default(), SVector::zeros()).unwrap(),
    );
    assert_eq!(ctl.state().sigma, Vector2::zeros());
    let y = cam.project(&geo.forward_kinematics(&q)) + Vector2::new(3.0, -4.0);
    let m = Measurement {
        t: 0.0,
        q,
        qd: Vector2::new(0.1, 0.2),
        y,
        frame_time: 0.0,
    };
    let r = Reference {
        y_d: y - Vector2::new(3.0, -4.0),
        y_dot_d: Vector2::zeros(),
        y_ddot_d: Vector2::zeros(),
    };
    let out = ctl.step(&m, &r).unwrap();
    assert_eq!(out.signals.s1, Vector2::zeros());
    assert_eq!(out.signals.s_d, out.signals.s);
    assert_eq!(out.signals.sigma, Vector2::zeros());
    assert_eq!(ctl.state().s0, Some((0.0, out.signals.s)));
    // The canonical order: the first command used σ = 0 and θ̂(0); both advanced by h after.
    assert_eq!(ctl.state().theta_hat, out.signals.theta_hat_dot * 1e-3);
    let m2 = Measurement { t: 1e-3, ..m };
    let out2 = ctl.step(&m2, &r).unwrap();
    assert_eq!(ctl.state().s0, Some((0.0, out.signals.s)));
    assert!((out2.signals.s_d - out.signals.s * (-1e-3f64).exp()).norm() < 1e-12);
}

#[test]
fn singular_jacobian_is_an_error_and_leaves_state_unchanged() {
    let mut ctl = Controller::new(
        Amca::new(TwoLinkArm::default(), Config::default(), SVector::zeros()).unwrap(),
    );
    let m = Measurement {
        t: 0.5,
        q: Vector2::new(0.3, 0.0),
        qd: Vector2::zeros(),
        y: Vector2::new(500.0, 500.0),
        frame_time: 0.5,
    };
    let r = Reference {
        y_d: m.y,
        y_dot_d: Vector2::zeros(),
        y_ddot_d: Vector2::zeros(),
    };
    let before = ctl.state().clone();
    match ctl.step(&m, &r) {
        Err(Error::Arm {
            t,
            source: robot_model::Error::Singular { .. },
        }) => assert_eq!(t, 0.5),
        other => panic!("expected a singularity error, got {other:?}"),
    }
    assert_eq!(ctl.state(), &before);
    let nan = Measurement {
        y: Vector2::new(f64::NAN, 0.0),
        q: Vector2::new(0.5, 1.3),
        ..m
    };
    assert!(matches!(
        ctl.step(&nan, &r),
        Err(Error::NonFiniteInput {
            what: "image feature y",
            ..
        })
    ));
}

#[test]
fn invalid_configuration_is_rejected() {
    let bad = Config {
        gains: Gains {
            k_p: [-1.0, 7.0],
            ..Gains::default()
        },
        period: 0.0,
        ..Config::default()
    };
    let mut names = Vec::new();
    assert_eq!(bad.check(|s, n, _, _| names.push((s, n))), 2);
    assert_eq!(names, [("gains", "k_p[0]"), ("", "period")]);
    assert!(matches!(
        Amca::new(TwoLinkArm::default(), bad, SVector::<f64, 8>::zeros()),
        Err(Error::InvalidConfig {
            section: "gains",
            name: "k_p[0]",
            ..
        })
    ));
    // The baselines may zero the sliding gains and Γ, AMCA may not.
    let no_sliding = Config {
        gains: Gains {
            k_gamma: [0.0; 2],
            k_beta: [0.0; 2],
            ..Gains::default()
        },
        ..Config::default()
    };
    assert_eq!(no_sliding.check(|_, _, _, _| {}), 4);
    assert_eq!(
        Config {
            sliding_terms: false,
            ..no_sliding
        }
        .check(|_, _, _, _| {}),
        0
    );
}

#[test]
fn smooth_sign() {
    let s = SignFunction::Tanh { epsilon: 2.0 };
    let v = s.apply(&Vector2::new(2.0, -1e9));
    assert!((v[0] - 1f64.tanh()).abs() < 1e-15 && v[1] == -1.0);
    assert_eq!(
        SignFunction::Discontinuous.apply(&Vector2::new(0.0, -3.0)),
        Vector2::new(0.0, -1.0)
    );
}

/// A short closed loop on the spec's reference task (RK4 plant, 1 kHz law, 33 Hz camera
/// with zero-order hold, 10 s) reaches the target to within 1 px.
#[test]
fn closed_loop_reaches_the_target() {
    let p = PhysicalParams::default();
    let theta = p.base_parameters();
    let cam = CameraParams::default().validate().unwrap();
    let geo = p.geometry();
    let k_a = Vector2::new(4.0, 2.5);
    let h = 1e-3;
    let mut ctl = Controller::new(
        Amca::new(TwoLinkArm::new(geo), Config::default(), SVector::zeros()).unwrap(),
    );
    let (mut q, mut qd) = (Vector2::new(0.5, 1.3), Vector2::<f64>::zeros());
    let y0 = cam.project(&geo.forward_kinematics(&q));
    let path = trajectory::Quintic::new(y0, y0 + Vector2::new(-50.0, 80.0), 3.0).unwrap();
    let (mut y, mut frame_t, mut frame_n) = (y0, 0.0, 0u32);
    let mut max_v: f64 = 0.0;
    for k in 0..10_000u32 {
        let t = f64::from(k) * h;
        if t >= f64::from(frame_n) / 33.0 - 1e-9 {
            y = cam.project(&geo.forward_kinematics(&q));
            frame_t = t;
            frame_n += 1;
        }
        let out = ctl
            .step(
                &Measurement {
                    t,
                    q,
                    qd,
                    y,
                    frame_time: frame_t,
                },
                &path.sample(t).into(),
            )
            .unwrap();
        max_v = max_v.max(out.volts.amax());
        let tau = out.volts.component_mul(&k_a);
        let f = |q: &Vector2<f64>, qd: &Vector2<f64>| {
            (*qd, forward_dynamics(&theta, q, qd, &tau).unwrap())
        };
        let dt = h / 4.0;
        for _ in 0..4 {
            let (k1q, k1v) = f(&q, &qd);
            let (k2q, k2v) = f(&(q + k1q * (dt / 2.0)), &(qd + k1v * (dt / 2.0)));
            let (k3q, k3v) = f(&(q + k2q * (dt / 2.0)), &(qd + k2v * (dt / 2.0)));
            let (k4q, k4v) = f(&(q + k3q * dt), &(qd + k3v * dt));
            q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0);
            qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
        }
    }
    let e = cam.project(&geo.forward_kinematics(&q)) - path.end();
    assert!(e.amax() < 1.0, "final error {e} px");
    assert!(max_v < 10.0, "saturated: max |V| = {max_v}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// IBVS: the commanded joint velocity produces exactly the commanded image velocity,
    /// α̂_λ R_φ̂ J q̇_d = ẏ_d − λ Δy (the kinematic law), and at q̇ = q̇_d the torque is ĝ.
    #[test]
    fn ibvs_joint_velocity_realises_the_image_velocity(c in case(), lam in 0.5..10.0f64) {
        let cam = camera_with_phi(c.phi);
        let geo = c.p.geometry();
        let law = amca::ibvs::Ibvs::new(
            TwoLinkArm::new(geo), cam.scaling, [lam, 2.0 * lam], [20.0, 10.0],
            c.p.base_parameters(), [4.0, 2.5], f64::INFINITY,
        ).unwrap();
        let m = Measurement { t: c.t, q: c.q, qd: c.qd, y: c.r.y_d + c.dy, frame_time: c.t };
        let out = law.evaluate(&(), &m, &c.r).unwrap();
        let s = out.signals;
        let realised = cam.scaling.image_velocity(&(geo.jacobian(&c.q) * s.q_dot_d));
        let wanted = c.r.y_dot_d - Vector2::new(lam, 2.0 * lam).component_mul(&s.delta_y);
        prop_assert!((realised - wanted).norm() <= 1e-9 * (1.0 + wanted.norm()), "{realised} vs {wanted}");
        let at_rest = Measurement { qd: s.q_dot_d, ..m };
        let g = robot_model::gravity_torque(&c.p.base_parameters(), &c.q);
        let tau = law.evaluate(&(), &at_rest, &c.r).unwrap().signals.tau;
        prop_assert!((tau - g).norm() <= 1e-9 * (1.0 + g.norm()));
    }
}
