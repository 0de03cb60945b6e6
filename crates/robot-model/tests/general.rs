//! The arm with general centres of mass (spec 7, `two-link-general`) against an
//! independent Lagrangian written here from the physical parameters: two rigid bodies
//! whose centres of mass sit at (lc_i, b_i) in their link frames, plus the rotors.
//!
//! Reference: T(q, q̇) from the centres' velocities (ω × r, vector mechanics, no θ);
//! H_ref(q) its Hessian in q̇ (T is a quadratic form, so polarisation gives the Hessian
//! exactly); C_ref from the Christoffel symbols of central differences of H_ref; g_ref the
//! central-difference gradient of the potential P(q) = g0 Σ m_i y_i.
//!
//! Tolerances as in `identities.rs`: 1e-7 × scale against central differences (ε = 1e-5),
//! 1e-12 × scale for closed-form identities.

use nalgebra::{Matrix2, Vector2};
use proptest::prelude::*;
use robot_model::*;

const EPS: f64 = 1e-5;

fn params_strategy() -> impl Strategy<Value = PhysicalParams> {
    (
        (0.1..1.0f64, 0.1..1.0f64, 0.0..1.0f64, 0.0..1.0f64),
        (-0.5..0.5f64, -0.5..0.5f64),
        (0.1..10.0f64, 0.1..10.0f64, 0.001..0.5f64, 0.001..0.5f64),
        (0.0..0.5f64, 0.0..0.5f64, 0.0..5.0f64, 0.0..5.0f64),
    )
        .prop_map(
            |((l1, l2, f1, f2), (c1, c2), (m1, m2, i1, i2), (jm1, jm2, d1, d2))| PhysicalParams {
                l1,
                l2,
                lc1: f1 * l1,
                lc2: f2 * l2,
                b1: c1 * l1,
                b2: c2 * l2,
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

/// The point (x, y) of a link frame rotated by `angle` into the base frame.
fn rotate(angle: f64, x: f64, y: f64) -> Vector2<f64> {
    let (s, c) = angle.sin_cos();
    Vector2::new(c * x - s * y, s * x + c * y)
}

/// ω × r in the plane: the velocity of a point at r from a pivot turning at ω.
fn cross(omega: f64, r: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-omega * r[1], omega * r[0])
}

/// Centres of mass in the base frame: link 1's at (lc1, b1) in frame 1, link 2's at
/// (lc2, b2) in frame 2 (whose origin is the elbow, l1 along link 1).
fn centres(p: &PhysicalParams, q: &Vector2<f64>) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
    let elbow = rotate(q[0], p.l1, 0.0);
    let r1 = rotate(q[0], p.lc1, p.b1);
    let r2 = rotate(q[0] + q[1], p.lc2, p.b2);
    (r1, elbow, r2)
}

/// T(q, q̇) of the two bodies and the rotors, from the centres' velocities.
fn kinetic(p: &PhysicalParams, q: &Vector2<f64>, qd: &Vector2<f64>) -> f64 {
    let (r1, elbow, r2) = centres(p, q);
    let (w1, w12) = (qd[0], qd[0] + qd[1]);
    let v1 = cross(w1, &r1);
    let v2 = cross(w1, &elbow) + cross(w12, &r2);
    0.5 * p.m1 * v1.norm_squared()
        + 0.5 * p.i1 * w1 * w1
        + 0.5 * p.m2 * v2.norm_squared()
        + 0.5 * p.i2 * w12 * w12
        + 0.5 * p.jm1 * qd[0] * qd[0]
        + 0.5 * p.jm2 * qd[1] * qd[1]
}

/// P(q) = g0 (m1 y1 + m2 y2), gravity along −y.
fn potential(p: &PhysicalParams, q: &Vector2<f64>) -> f64 {
    let (r1, elbow, r2) = centres(p, q);
    p.g0 * (p.m1 * r1[1] + p.m2 * (elbow[1] + r2[1]))
}

/// H_ref(q) = ∂²T/∂q̇² by polarisation of the quadratic form T(q, ·).
fn h_ref(p: &PhysicalParams, q: &Vector2<f64>) -> Matrix2<f64> {
    let e = [Vector2::new(1.0, 0.0), Vector2::new(0.0, 1.0)];
    let t = |v: &Vector2<f64>| kinetic(p, q, v);
    let h11 = 2.0 * t(&e[0]);
    let h22 = 2.0 * t(&e[1]);
    let h12 = t(&(e[0] + e[1])) - t(&e[0]) - t(&e[1]);
    Matrix2::new(h11, h12, h12, h22)
}

/// ∂H_ref/∂q_i by central differences.
fn dh_ref(p: &PhysicalParams, q: &Vector2<f64>, i: usize) -> Matrix2<f64> {
    let mut e = Vector2::zeros();
    e[i] = EPS;
    (h_ref(p, &(q + e)) - h_ref(p, &(q - e))) / (2.0 * EPS)
}

/// C_ref(q, q̇)_kj = Σ_i ½ (∂H_kj/∂q_i + ∂H_ki/∂q_j − ∂H_ij/∂q_k) q̇_i.
fn c_ref(p: &PhysicalParams, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
    let d = [dh_ref(p, q, 0), dh_ref(p, q, 1)];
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

/// g_ref(q) = ∇P by central differences.
fn g_ref(p: &PhysicalParams, q: &Vector2<f64>) -> Vector2<f64> {
    let mut g = Vector2::zeros();
    for i in 0..2 {
        let mut e = Vector2::zeros();
        e[i] = EPS;
        g[i] = (potential(p, &(q + e)) - potential(p, &(q - e))) / (2.0 * EPS);
    }
    g
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Spec 7 against the independent Lagrangian: H = H_ref, C = C_ref, g = ∇P, and
    /// Y θ = H_ref a + C_ref v + D v + g_ref.
    #[test]
    fn regressor_is_the_lagrangian_dynamics(
        p in params_strategy(), q in vec2(3.2), qd in vec2(5.0), v in vec2(5.0), a in vec2(50.0),
    ) {
        let theta = p.general_parameters();
        let h = general_mass_matrix(&theta, &q);
        let h_r = h_ref(&p, &q);
        prop_assert!((h - h_r).norm() <= 1e-12 * (1.0 + h_r.norm()), "H {h} vs {h_r}");
        let c = general_coriolis_matrix(&theta, &q, &qd);
        let c_r = c_ref(&p, &q, &qd);
        prop_assert!((c - c_r).norm() <= 1e-7 * (1.0 + c_r.norm()), "C {c} vs {c_r}");
        let g = general_gravity_torque(&theta, &q);
        let g_r = g_ref(&p, &q);
        prop_assert!((g - g_r).norm() <= 1e-7 * (1.0 + g_r.norm()), "g {g} vs {g_r}");
        prop_assert!((general_kinetic_energy(&theta, &q, &qd) - kinetic(&p, &q, &qd)).abs() <= 1e-12 * (1.0 + h_r.norm() * qd.norm_squared()));
        // The potential up to a constant: it is exactly P here (both vanish with g0 = 0).
        prop_assert!((general_potential_energy(&theta, &q) - potential(&p, &q)).abs() <= 1e-12 * (1.0 + g_r.norm()));

        let y = general_regressor(&q, &qd, &v, &a);
        let lhs = y * theta;
        let d = Matrix2::new(p.d1, 0.0, 0.0, p.d2);
        let rhs = h_r * a + c_r * v + d * v + g_r;
        let scale = 1.0 + (h_r * a).norm() + c_r.norm() * v.norm() + (d * v).norm() + g_r.norm();
        prop_assert!((lhs - rhs).norm() <= 1e-7 * scale, "Yθ {lhs} vs Lagrangian {rhs}");
        // And the closed forms agree with each other to rounding.
        let inv = general_inverse_dynamics(&theta, &q, &qd, &v, &a);
        prop_assert!((lhs - inv).norm() <= 1e-12 * scale);
    }

    /// Property 2: Ḣ − 2C skew-symmetric, Ḣ = C + Cᵀ, the closed-form Ḣ equal to a central
    /// difference of H along q̇.
    #[test]
    fn hdot_minus_2c_is_skew(p in params_strategy(), q in vec2(3.2), qd in vec2(5.0), x in vec2(10.0)) {
        let theta = p.general_parameters();
        let c = general_coriolis_matrix(&theta, &q, &qd);
        let hd = general_mass_matrix_dot(&theta, &q, &qd);
        let hd_fd = (general_mass_matrix(&theta, &(q + qd * EPS)) - general_mass_matrix(&theta, &(q - qd * EPS))) / (2.0 * EPS);
        let scale = 1.0 + hd.norm() + c.norm();
        prop_assert!((hd - hd_fd).norm() <= 1e-7 * scale, "Ḣ {hd} vs finite difference {hd_fd}");
        // Skew with the finite-difference Ḣ too, so that the closed form is not assumed.
        let n = hd_fd - 2.0 * c;
        prop_assert!((n + n.transpose()).norm() <= 1e-7 * scale);
        prop_assert!((x.transpose() * n * x)[0].abs() <= 1e-7 * scale * x.norm_squared());
        prop_assert!((hd - (c + c.transpose())).norm() <= 1e-12 * scale);
    }

    /// Forward dynamics inverts the regressor: τ = Y(q, q̇, q̇, a) θ gives q̈ = a; the plant
    /// computes the same.
    #[test]
    fn forward_dynamics_inverts_the_regressor(p in params_strategy(), q in vec2(3.2), qd in vec2(5.0), a in vec2(50.0)) {
        let theta = p.general_parameters();
        let tau = general_regressor(&q, &qd, &qd, &a) * theta;
        let qdd = general_forward_dynamics(&theta, &q, &qd, &tau).unwrap();
        let (lo, hi) = general_inertia_bounds(&theta);
        prop_assert!(lo > 0.0);
        prop_assert!((qdd - a).norm() <= 1e-12 * (hi / lo) * (1.0 + a.norm() + tau.norm() / lo), "{qdd} vs {a}");
        let plant = TwoLinkGeneralPlant { theta };
        let via_plant = plant.acceleration(&plant.configure(&q), &qd, &tau).unwrap();
        prop_assert_eq!(via_plant, qdd);
    }

    /// Property 1 for spec 7's H: symmetric positive definite, eigenvalues inside the exact
    /// bounds, which are reached where ρ = θ2 c2 − θ9 s2 = ±√(θ2² + θ9²).
    #[test]
    fn inertia_bounds_are_exact(p in params_strategy(), q in vec2(3.2)) {
        let theta = p.general_parameters();
        let (lo, hi) = general_inertia_bounds(&theta);
        prop_assert!(lo > 0.0 && lo <= hi);
        let h = general_mass_matrix(&theta, &q);
        prop_assert_eq!(h, h.transpose());
        for e in h.symmetric_eigenvalues().iter() {
            prop_assert!(*e >= lo * (1.0 - 1e-12) && *e <= hi * (1.0 + 1e-12), "eig {e} outside [{lo}, {hi}]");
        }
        // ρ = R cos(q2 + φ) with φ = atan2(θ9, θ2): ±R at q2 = −φ and π − φ.
        let phi = theta[8].atan2(theta[1]);
        let mut seen_lo = f64::INFINITY;
        let mut seen_hi = 0.0f64;
        for q2 in [-phi, core::f64::consts::PI - phi] {
            let e = general_mass_matrix(&theta, &Vector2::new(q[0], q2)).symmetric_eigenvalues();
            seen_lo = seen_lo.min(e.min());
            seen_hi = seen_hi.max(e.max());
        }
        prop_assert!((seen_lo - lo).abs() <= 1e-9 * hi, "λ_h {lo} vs reached {seen_lo}");
        prop_assert!((seen_hi - hi).abs() <= 1e-9 * hi, "λ_H {hi} vs reached {seen_hi}");
    }

    /// With b1 = b2 = 0 the model is `two-link`'s to the last bit: θ1 … θ8, Y's first eight
    /// columns, H, C, g, the forward dynamics; θ9 … θ11 and Y's last three columns'
    /// contributions vanish.
    #[test]
    fn equals_two_link_on_the_link_axes(
        p in params_strategy(), q in vec2(3.2), qd in vec2(5.0), v in vec2(5.0), a in vec2(50.0),
    ) {
        let p = PhysicalParams { b1: 0.0, b2: 0.0, ..p };
        let theta = p.base_parameters();
        let tg = p.general_parameters();
        prop_assert_eq!(tg.fixed_rows::<8>(0).into_owned(), theta);
        prop_assert_eq!([tg[8], tg[9], tg[10]], [0.0; 3]);
        let y = regressor(&q, &qd, &v, &a);
        let yg = general_regressor(&q, &qd, &v, &a);
        prop_assert_eq!(yg.fixed_columns::<8>(0).into_owned(), y);
        prop_assert_eq!(general_mass_matrix(&tg, &q), mass_matrix(&theta, &q));
        prop_assert_eq!(general_coriolis_matrix(&tg, &q, &qd), coriolis_matrix(&theta, &q, &qd));
        prop_assert_eq!(general_gravity_torque(&tg, &q), gravity_torque(&theta, &q));
        prop_assert_eq!(general_mass_matrix_dot(&tg, &q, &qd), mass_matrix_dot(&theta, &q, &qd));
        prop_assert_eq!(
            general_forward_dynamics(&tg, &q, &qd, &a).unwrap(),
            forward_dynamics(&theta, &q, &qd, &a).unwrap()
        );
        prop_assert_eq!(general_inertia_bounds(&tg), inertia_bounds(&theta));
    }

    /// The arm model's trait evaluation is the free functions'.
    #[test]
    fn arm_model_agrees_with_free_functions(q in vec2(3.0), qd in vec2(5.0), v in vec2(5.0), a in vec2(5.0)) {
        prop_assume!(q[1].sin().abs() > 1e-3);
        let arm = TwoLinkGeneralArm::default();
        let (k, prep) = arm.kinematics(&q, &qd).unwrap();
        let (k2, _) = TwoLinkArm::default().kinematics(&q, &qd).unwrap();
        prop_assert_eq!(k, k2);
        prop_assert_eq!(arm.regressor(&prep, &qd, &v, &a), general_regressor(&q, &qd, &v, &a));
        prop_assert_eq!(arm.forward_kinematics(&q), arm.geometry.forward_kinematics(&q));
    }
}

/// The sign convention by hand: b1 > 0 puts link 1's centre of mass at +90° from its axis.
/// With link 1 vertical (q1 = π/2) that is towards −x, where gravity turns the link
/// towards +q1, so holding it takes −m1 b1 g0 (with lc1 = 0, link 2 massless); with link 1
/// horizontal it is above the axis and gravity exerts no torque from b1.
#[test]
fn across_offset_sign_by_hand() {
    let p = PhysicalParams {
        lc1: 0.0,
        b1: 0.02,
        m2: 0.0,
        i2: 0.01,
        lc2: 0.0,
        ..PhysicalParams::default()
    };
    let theta = p.general_parameters();
    let g = general_gravity_torque(&theta, &Vector2::new(core::f64::consts::FRAC_PI_2, 0.3));
    assert!((g[0] + 5.0 * 0.02 * 9.81).abs() < 1e-12, "{g}");
    assert_eq!(g[1], 0.0);
    let g = general_gravity_torque(&theta, &Vector2::new(0.0, 0.3));
    assert!(g[0].abs() < 1e-15, "{g}");
    // b2 > 0 with the elbow at q2 = π/2 and link 1 horizontal: link 2 points up, its centre
    // of mass lies towards −x of it, i.e. behind the elbow (holding it takes −m2 b2 g0);
    // and H12 = θ3 + θ2 c2 − θ9 s2 has −m2 l1 b2 from it (the centre of mass is nearer
    // the shoulder than on the axis), besides the m2 b2² of θ3.
    let p = PhysicalParams {
        b2: 0.05,
        ..PhysicalParams::default()
    };
    let theta = p.general_parameters();
    let q = Vector2::new(0.0, core::f64::consts::FRAC_PI_2);
    let g = general_gravity_torque(&theta, &q);
    let want2 = -p.m2 * p.b2 * p.g0;
    assert!((g[1] - want2).abs() < 1e-12, "{g}");
    let h = general_mass_matrix(&theta, &q);
    let on_axis = mass_matrix(&PhysicalParams { b2: 0.0, ..p }.base_parameters(), &q);
    let want12 = on_axis[(0, 1)] + p.m2 * p.b2 * p.b2 - p.m2 * p.l1 * p.b2;
    assert!((h[(0, 1)] - want12).abs() < 1e-12, "{h}");
}

#[test]
fn across_offsets_are_validated_by_name() {
    for (b1, b2, name) in [(f64::NAN, 0.0, "b1"), (0.0, f64::INFINITY, "b2")] {
        let p = PhysicalParams {
            b1,
            b2,
            ..PhysicalParams::default()
        };
        match p.validate() {
            Err(Error::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: expected an error, got {other:?}"),
        }
    }
    // Either sign is an arm.
    for b in [-0.1, 0.1] {
        let p = PhysicalParams {
            b1: b,
            b2: -b,
            ..PhysicalParams::default()
        };
        assert!(p.validate().is_ok());
        assert!(p.has_across_offsets());
    }
    assert!(!PhysicalParams::default().has_across_offsets());
}

/// A payload at the tip (on link 2's axis) pulls link 2's centre of mass towards the axis;
/// the combined body has the kinetic and potential energy of the two.
#[test]
fn payload_with_an_across_offset() {
    let p = PhysicalParams {
        b2: 0.04,
        ..PhysicalParams::default()
    };
    let mass = 1.5;
    let w = p.with_payload(mass);
    assert!((w.b2 - p.m2 * p.b2 / (p.m2 + mass)).abs() < 1e-15);
    let q = Vector2::new(0.4, 1.1);
    let qd = Vector2::new(0.7, -1.3);
    let tip_v = p.geometry().jacobian(&q) * qd;
    let dt = kinetic(&w, &q, &qd) - kinetic(&p, &q, &qd);
    assert!(
        (dt - 0.5 * mass * tip_v.norm_squared()).abs() < 1e-12,
        "{dt}"
    );
    let tip_y = p.geometry().forward_kinematics(&q)[1];
    let dp = potential(&w, &q) - potential(&p, &q);
    assert!((dp - mass * p.g0 * tip_y).abs() < 1e-12, "{dp}");
    // And the model agrees with the reference on the combined arm.
    let theta = w.general_parameters();
    assert!((general_kinetic_energy(&theta, &q, &qd) - kinetic(&w, &q, &qd)).abs() < 1e-12);
}

/// The table of θ's meaning has an entry per regressor column.
#[test]
fn parameters_table() {
    assert_eq!(
        <TwoLinkGeneralArm as ArmModel<11>>::PARAMETERS.len(),
        N_THETA_GENERAL
    );
    assert_eq!(GENERAL_PARAMETERS[8].what, "m2 l1 b2");
}
