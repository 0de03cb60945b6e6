//! Cross-checks of the two-link model against the theory and against independent
//! implementations written here (P13 of the style guide).
//!
//! Tolerances: central differences with step ε have truncation error O(ε² f''') and
//! round-off O(u |f| / ε) with u = 2.2e-16; with ε = 1e-5 and |f|, |f'''| = O(10) both are
//! ≈ 1e-9, so finite-difference comparisons use 1e-7 (relative to the quantity's scale).
//! Closed-form identities use 1e-12 × scale: they differ only by a few roundings.

use approx::assert_relative_eq;
use nalgebra::{Matrix2, Vector2};
use proptest::prelude::*;
use robot_model::*;

const EPS: f64 = 1e-5;

fn params_strategy() -> impl Strategy<Value = PhysicalParams> {
    (
        (0.1..1.0f64, 0.1..1.0f64, 0.0..1.0f64, 0.0..1.0f64),
        (0.1..10.0f64, 0.1..10.0f64, 0.001..0.5f64, 0.001..0.5f64),
        (0.0..0.5f64, 0.0..0.5f64, 0.0..5.0f64, 0.0..5.0f64),
    )
        .prop_map(
            |((l1, l2, f1, f2), (m1, m2, i1, i2), (jm1, jm2, d1, d2))| PhysicalParams {
                l1,
                l2,
                lc1: f1 * l1,
                lc2: f2 * l2,
                b1: 0.0,
                b2: 0.0,
                m1,
                m2,
                i1,
                i2,
                jm1,
                jm2,
                d1,
                d2,
                g0: 9.81,
            },
        )
}

fn vec2(range: f64) -> impl Strategy<Value = Vector2<f64>> {
    (-range..range, -range..range).prop_map(|(a, b)| Vector2::new(a, b))
}

/// Kinetic energy from first principles: COM velocities of each link, link rotation and
/// rotor armature. Independent of the θ parameterisation.
fn kinetic_energy_first_principles(p: &PhysicalParams, q: &Vector2<f64>, qd: &Vector2<f64>) -> f64 {
    let (q1, q12) = (q[0], q[0] + q[1]);
    let (w1, w12) = (qd[0], qd[0] + qd[1]);
    // COM of link 1 at lc1 (cos q1, sin q1); of link 2 at l1 (cos q1, sin q1) + lc2 (cos q12, sin q12).
    let vc1 = Vector2::new(-p.lc1 * q1.sin() * w1, p.lc1 * q1.cos() * w1);
    let vc2 = Vector2::new(
        -p.l1 * q1.sin() * w1 - p.lc2 * q12.sin() * w12,
        p.l1 * q1.cos() * w1 + p.lc2 * q12.cos() * w12,
    );
    0.5 * p.m1 * vc1.norm_squared()
        + 0.5 * p.i1 * w1 * w1
        + 0.5 * p.m2 * vc2.norm_squared()
        + 0.5 * p.i2 * w12 * w12
        + 0.5 * p.jm1 * qd[0] * qd[0]
        + 0.5 * p.jm2 * qd[1] * qd[1]
}

/// Potential energy from the COM heights (gravity along −y).
fn potential_first_principles(p: &PhysicalParams, q: &Vector2<f64>) -> f64 {
    p.g0 * (p.m1 * p.lc1 * q[0].sin() + p.m2 * (p.l1 * q[0].sin() + p.lc2 * (q[0] + q[1]).sin()))
}

/// ∂H/∂q_i by central differences.
fn dh_dq(theta: &Theta, q: &Vector2<f64>, i: usize) -> Matrix2<f64> {
    let mut e = Vector2::zeros();
    e[i] = EPS;
    (mass_matrix(theta, &(q + e)) - mass_matrix(theta, &(q - e))) / (2.0 * EPS)
}

/// A generic Christoffel-symbol C for any n = 2 inertia matrix, from numerical ∂H/∂q:
/// C_kj = Σ_i ½ (∂H_kj/∂q_i + ∂H_ki/∂q_j − ∂H_ij/∂q_k) q̇_i.
fn christoffel_numeric(theta: &Theta, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
    let d = [dh_dq(theta, q, 0), dh_dq(theta, q, 1)];
    let mut c = Matrix2::zeros();
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                c[(k, j)] += 0.5 * (d[i][(k, j)] + d[j][(k, i)] - d[k][(i, j)]) * qd[i];
            }
        }
    }
    c
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Property 2: Ḣ − 2C is skew-symmetric, Ḣ = C + Cᵀ, and the closed-form Ḣ matches a
    /// central difference of H along q̇.
    #[test]
    fn skew_symmetry_of_hdot_minus_2c(p in params_strategy(), q in vec2(3.2), qd in vec2(5.0), x in vec2(10.0)) {
        let theta = p.base_parameters();
        let c = coriolis_matrix(&theta, &q, &qd);
        let hd = mass_matrix_dot(&theta, &q, &qd);
        let n = hd - 2.0 * c;
        let scale = 1.0 + hd.norm() + c.norm();
        prop_assert!((n + n.transpose()).norm() <= 1e-12 * scale);
        prop_assert!((x.transpose() * n * x)[0].abs() <= 1e-12 * scale * x.norm_squared());
        prop_assert!((hd - (c + c.transpose())).norm() <= 1e-12 * scale);
        let hd_fd = (mass_matrix(&theta, &(q + qd * EPS)) - mass_matrix(&theta, &(q - qd * EPS))) / (2.0 * EPS);
        prop_assert!((hd - hd_fd).norm() <= 1e-7 * scale, "Ḣ {hd} vs finite difference {hd_fd}");
    }

    /// C equals the Christoffel matrix computed generically from numerical ∂H/∂q.
    #[test]
    fn coriolis_matches_numeric_christoffel(p in params_strategy(), q in vec2(3.2), qd in vec2(5.0)) {
        let theta = p.base_parameters();
        let c = coriolis_matrix(&theta, &q, &qd);
        let c_num = christoffel_numeric(&theta, &q, &qd);
        prop_assert!((c - c_num).norm() <= 1e-7 * (1.0 + c.norm()), "C {c} vs {c_num}");
        // C(q, 0) = 0.
        prop_assert_eq!(coriolis_matrix(&theta, &q, &Vector2::zeros()), Matrix2::zeros());
    }

    /// H and g from θ agree with the first-principles Lagrangian of the physical arm:
    /// ½ q̇ᵀ H q̇ = T(q, q̇) and g = ∇P.
    #[test]
    fn dynamics_match_first_principles(p in params_strategy(), q in vec2(3.2), qd in vec2(5.0)) {
        let theta = p.base_parameters();
        let t_theta = kinetic_energy(&theta, &q, &qd);
        let t_ref = kinetic_energy_first_principles(&p, &q, &qd);
        prop_assert!((t_theta - t_ref).abs() <= 1e-12 * (1.0 + t_ref.abs()));
        let g = gravity_torque(&theta, &q);
        for i in 0..2 {
            let mut e = Vector2::zeros();
            e[i] = EPS;
            let dp = (potential_first_principles(&p, &(q + e)) - potential_first_principles(&p, &(q - e))) / (2.0 * EPS);
            prop_assert!((g[i] - dp).abs() <= 1e-7 * (1.0 + g.norm()));
        }
        prop_assert!((potential_energy(&theta, &q) - potential_first_principles(&p, &q)).abs() <= 1e-12 * (1.0 + g.norm()));
    }

    /// (19): Y(q, q̇, v, a) θ = H a + C v + D v + g, and the voltage form
    /// Y_v θ_v = K_a⁻¹ Y θ.
    #[test]
    fn regressor_reproduces_dynamics(p in params_strategy(), q in vec2(3.2), qd in vec2(5.0), v in vec2(5.0), a in vec2(50.0), ka in (0.5..10.0f64, 0.5..10.0f64)) {
        let theta = p.base_parameters();
        let y = regressor(&q, &qd, &v, &a);
        let lhs = y * theta;
        let rhs = mass_matrix(&theta, &q) * a + coriolis_matrix(&theta, &q, &qd) * v + friction_matrix(&theta) * v + gravity_torque(&theta, &q);
        let scale = 1.0 + rhs.norm();
        prop_assert!((lhs - rhs).norm() <= 1e-12 * scale);
        prop_assert!((inverse_dynamics(&theta, &q, &qd, &v, &a) - rhs).norm() <= 1e-12 * scale);
        let k_a = Vector2::new(ka.0, ka.1);
        let yv = voltage_regressor(&y) * voltage_parameters(&theta, &k_a);
        let expected = Vector2::new(lhs[0] / k_a[0], lhs[1] / k_a[1]);
        prop_assert!((yv - expected).norm() <= 1e-12 * scale);
    }

    /// Forward dynamics inverts the inverse dynamics.
    #[test]
    fn forward_dynamics_inverts_inverse_dynamics(p in params_strategy(), q in vec2(3.2), qd in vec2(5.0), a in vec2(50.0)) {
        let theta = p.base_parameters();
        let tau = inverse_dynamics(&theta, &q, &qd, &qd, &a);
        let qdd = forward_dynamics(&theta, &q, &qd, &tau).unwrap();
        // cond(H) ≤ λ_H/λ_h bounds the amplification of rounding in the solve.
        let (lo, hi) = inertia_bounds(&theta);
        prop_assert!((qdd - a).norm() <= 1e-12 * (hi / lo) * (1.0 + a.norm() + tau.norm() / lo));
    }

    /// Property 1: H symmetric positive definite with eigenvalues inside [λ_h, λ_H].
    #[test]
    fn inertia_is_spd_within_bounds(p in params_strategy(), q in vec2(3.2)) {
        let theta = p.base_parameters();
        let h = mass_matrix(&theta, &q);
        prop_assert_eq!(h, h.transpose());
        let eig = h.symmetric_eigenvalues();
        let (lo, hi) = inertia_bounds(&theta);
        prop_assert!(lo > 0.0);
        for e in eig.iter() {
            prop_assert!(*e >= lo * (1.0 - 1e-12) && *e <= hi * (1.0 + 1e-12), "eig {e} outside [{lo}, {hi}]");
        }
    }

    /// J and J̇ against central differences of f_R and J; J⁻¹ J = I away from singularities.
    #[test]
    fn jacobian_and_derivative(p in params_strategy(), q in vec2(3.2), qd in vec2(5.0)) {
        let g = p.geometry();
        let j = g.jacobian(&q);
        for i in 0..2 {
            let mut e = Vector2::zeros();
            e[i] = EPS;
            let col = (g.forward_kinematics(&(q + e)) - g.forward_kinematics(&(q - e))) / (2.0 * EPS);
            prop_assert!((j.column(i) - col).norm() <= 1e-7);
        }
        let jd = g.jacobian_dot(&q, &qd);
        let jd_fd = (g.jacobian(&(q + qd * EPS)) - g.jacobian(&(q - qd * EPS))) / (2.0 * EPS);
        prop_assert!((jd - jd_fd).norm() <= 1e-7 * (1.0 + qd.norm()));
        prop_assert!((g.jacobian_det(&q) - j.determinant()).abs() <= 1e-14);
        if g.jacobian_det(&q).abs() > 1e-3 {
            let inv = g.jacobian_inverse(&q).unwrap();
            let cond = j.norm() * inv.norm();
            prop_assert!((inv * j - Matrix2::identity()).norm() <= 1e-14 * cond);
        }
    }

    /// The arm trait's combined evaluation agrees with the individual functions.
    #[test]
    fn arm_model_agrees_with_free_functions(q in vec2(3.0), qd in vec2(5.0), v in vec2(5.0), a in vec2(5.0)) {
        prop_assume!(q[1].sin().abs() > 1e-3);
        let arm = TwoLinkArm::default();
        let (k, prep) = arm.kinematics(&q, &qd).unwrap();
        let g = arm.geometry;
        prop_assert_eq!(k.x, g.forward_kinematics(&q));
        prop_assert_eq!(k.j, g.jacobian(&q));
        prop_assert_eq!(k.j_dot, g.jacobian_dot(&q, &qd));
        prop_assert_eq!(k.j_inv, g.jacobian_inverse(&q).unwrap());
        prop_assert_eq!(ArmModel::<8>::regressor(&arm, &prep, &qd, &v, &a), regressor(&q, &qd, &v, &a));
        let varm = TwoLinkVoltageArm::default();
        let (_, prep) = varm.kinematics(&q, &qd).unwrap();
        prop_assert_eq!(varm.regressor(&prep, &qd, &v, &a), voltage_regressor(&regressor(&q, &qd, &v, &a)));
    }
}

#[test]
fn singular_configuration_is_an_error_not_a_nan() {
    let g = Geometry::default();
    for q2 in [0.0, core::f64::consts::PI, 1e-7] {
        let q = Vector2::new(0.3, q2);
        match g.jacobian_inverse(&q) {
            Err(Error::Singular { det, threshold }) => {
                assert!(det.abs() < threshold);
                assert_eq!(threshold, SINGULARITY_THRESHOLD);
            }
            other => panic!("expected Singular at q2 = {q2}, got {other:?}"),
        }
        assert!(
            TwoLinkArm::default()
                .kinematics(&q, &Vector2::zeros())
                .is_err()
        );
    }
    // Just outside the threshold it inverts.
    assert!(g.jacobian_inverse(&Vector2::new(0.3, 1e-4)).is_ok());
}

#[test]
fn default_parameters_values_and_bounds() {
    let p = PhysicalParams::default();
    let theta = p.base_parameters();
    // Hand-evaluated from spec 3.2.
    let expected = [
        5.0 * 0.152f64.powi(2) + 3.2 * (0.305f64.powi(2) + 0.165f64.powi(2)) + 0.045 + 0.035 + 0.30,
        3.2 * 0.305 * 0.165,
        3.2 * 0.165f64.powi(2) + 0.035,
        0.15,
        (5.0 * 0.152 + 3.2 * 0.305) * 9.81,
        3.2 * 0.165 * 9.81,
        1.8,
        1.2,
    ];
    for (a, b) in theta.iter().zip(expected) {
        assert_relative_eq!(*a, b, max_relative = 1e-15);
    }
    let (lo, hi) = inertia_bounds(&theta);
    assert_relative_eq!(lo, 0.1927, epsilon = 5e-4);
    assert_relative_eq!(hi, 1.2818, epsilon = 5e-4);
    assert!(p.validate().is_ok());
}

#[test]
fn invalid_parameters_are_reported_all_at_once() {
    let p = PhysicalParams {
        l1: -1.0,
        m2: f64::NAN,
        d1: -0.5,
        ..PhysicalParams::default()
    };
    let mut seen = Vec::new();
    let n = p.check(|name, _, _| seen.push(name));
    assert_eq!(n, 3);
    assert_eq!(seen, ["l1", "m2", "d1"]);
    assert!(matches!(
        p.validate(),
        Err(Error::InvalidParameter { name: "l1", .. })
    ));
    // Zero inertia everywhere: H singular at the stretched elbow, rejected.
    let degenerate = PhysicalParams {
        m1: 0.0,
        i1: 0.0,
        i2: 0.0,
        jm1: 0.0,
        jm2: 0.0,
        lc2: 0.0,
        ..PhysicalParams::default()
    };
    assert!(degenerate.validate().is_err());
}

#[test]
fn payload_adds_mass_at_the_tip() {
    let p = PhysicalParams::default();
    let q = Vector2::new(0.5, 1.3);
    let with = p.with_payload(1.0);
    assert_relative_eq!(with.m2, p.m2 + 1.0);
    // Gravity torque on joint 2 grows by exactly m_p g0 l2 cos(q1+q2).
    let dg = gravity_torque(&with.base_parameters(), &q) - gravity_torque(&p.base_parameters(), &q);
    assert_relative_eq!(dg[1], 1.0 * 9.81 * 0.330 * (1.8f64).cos(), epsilon = 1e-12);
    // Kinetic energy grows by that of a point mass at the tip.
    let qd = Vector2::new(0.7, -1.1);
    let tip_v = p.geometry().jacobian(&q) * qd;
    let dt = kinetic_energy(&with.base_parameters(), &q, &qd)
        - kinetic_energy(&p.base_parameters(), &q, &qd);
    assert_relative_eq!(dt, 0.5 * tip_v.norm_squared(), epsilon = 1e-12);
    assert_eq!(p.with_payload(0.0), p);
}

/// Energy: with D = 0 and τ = 0 the forward dynamics conserves T + P; RK4's drift shrinks
/// like h⁴ (a step-size sweep: halving h divides the drift by ≈ 16).
#[test]
fn energy_is_conserved_to_integrator_order() {
    let p = PhysicalParams {
        d1: 0.0,
        d2: 0.0,
        ..PhysicalParams::default()
    };
    let theta = p.base_parameters();
    let energy = |x: &[f64; 4]| {
        let (q, qd) = (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]));
        kinetic_energy(&theta, &q, &qd) + potential_energy(&theta, &q)
    };
    let f = |x: &[f64; 4]| {
        let (q, qd) = (Vector2::new(x[0], x[1]), Vector2::new(x[2], x[3]));
        let qdd = forward_dynamics(&theta, &q, &qd, &Vector2::zeros()).unwrap();
        [x[2], x[3], qdd[0], qdd[1]]
    };
    let drift = |h: f64| {
        let mut x = [0.5, 1.3, 0.0, 0.0];
        let e0 = energy(&x);
        let steps = (2.0 / h).round() as usize;
        for _ in 0..steps {
            let add = |a: &[f64; 4], b: &[f64; 4], s: f64| {
                core::array::from_fn::<f64, 4, _>(|i| a[i] + s * b[i])
            };
            let k1 = f(&x);
            let k2 = f(&add(&x, &k1, h / 2.0));
            let k3 = f(&add(&x, &k2, h / 2.0));
            let k4 = f(&add(&x, &k3, h));
            x = core::array::from_fn(|i| {
                x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
        (energy(&x) - e0).abs()
    };
    let d = [drift(4e-3), drift(2e-3), drift(1e-3)];
    assert!(d[2] < 1e-6, "drift {d:?}");
    for w in d.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (10.0..24.0).contains(&ratio),
            "RK4 should be 4th order: drifts {d:?}, ratio {ratio}"
        );
    }
}

proptest! {
    /// `Trig` computes sin, cos of q1 + q2 by angle addition: within a few ulp of libm.
    /// The direct reference rounds q1 + q2 first, an argument error of up to
    /// |q1 + q2| ε / 2, so the tolerance is 4 ε plus that.
    #[test]
    fn trig_angle_addition_is_accurate(q in vec2(10.0)) {
        let t = Trig::new(&q);
        let tol = 4.0 * f64::EPSILON + (q[0] + q[1]).abs() * f64::EPSILON;
        prop_assert!((t.s12 - (q[0] + q[1]).sin()).abs() <= tol);
        prop_assert!((t.c12 - (q[0] + q[1]).cos()).abs() <= tol);
    }
}

proptest! {
    /// `Trig::shifted` agrees with a direct evaluation at q + dq to a few ulp, inside and
    /// beyond its series range (where it falls back).
    #[test]
    fn trig_shift_matches_direct_evaluation(q in vec2(10.0), dq in vec2(0.02)) {
        let shifted = Trig::new(&q).shifted(&q, &dq);
        let direct = Trig::new(&(q + dq));
        for (a, b) in [(shifted.s1, direct.s1), (shifted.c1, direct.c1), (shifted.s2, direct.s2), (shifted.c2, direct.c2), (shifted.s12, direct.s12), (shifted.c12, direct.c12)] {
            // The direct reference rounds q + dq (argument error |q| ε / 2).
            prop_assert!((a - b).abs() <= 8.0 * f64::EPSILON + (q.amax() + 0.02) * f64::EPSILON, "{a} vs {b}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The Coulomb model: Y_c(q, q̇, q̇, q̈) θ_c with the exact sign (ε = 0) is the inverse
    /// dynamics of an arm with friction F_c sign(q̇) — against the independent H, C, D, g —
    /// and the smooth sign tends to it away from v = 0.
    #[test]
    fn coulomb_regressor_is_the_dynamics_with_coulomb_friction(
        p in params_strategy(), q in vec2(3.0), qd in vec2(2.0), qdd in vec2(5.0),
        fc in (0.0..3.0f64, 0.0..3.0f64),
    ) {
        prop_assume!(qd.iter().all(|v| v.abs() > 0.05));
        let theta = p.base_parameters();
        let f_c = Vector2::new(fc.0, fc.1);
        let th_c = coulomb_parameters(&theta, &f_c);
        let tau = mass_matrix(&theta, &q) * qdd
            + coriolis_matrix(&theta, &q, &qd) * qd
            + friction_matrix(&theta) * qd
            + gravity_torque(&theta, &q)
            + Vector2::new(f_c[0] * qd[0].signum(), f_c[1] * qd[1].signum());
        let exact = coulomb_regressor_trig(&Trig::new(&q), &qd, &qd, &qdd, 0.0) * th_c;
        prop_assert!((exact - tau).norm() <= 1e-9 * (1.0 + tau.norm()), "{exact} vs {tau}");
        // tanh(v/ε) is within 2 e^{−2|v|/ε} of sign(v): at |v| ≥ 0.05 and ε = 0.01, 1e-4.
        let smooth = TwoLinkCoulombArm::new(p.geometry());
        let y = smooth.regressor(&Trig::new(&q), &qd, &qd, &qdd) * th_c;
        prop_assert!((y - tau).norm() <= 1e-4 * (1.0 + f_c.norm()), "{y} vs {tau}");
        // Its first eight columns are (19)'s.
        let y8 = regressor(&q, &qd, &qd, &qdd);
        prop_assert_eq!(smooth.regressor(&Trig::new(&q), &qd, &qd, &qdd).fixed_columns::<8>(0).into_owned(), y8);
    }
}
