//! `Friction::Coulomb` against logs of an arm that has Coulomb friction: the reference arm
//! plus F_c tanh(q̇/ε) at each joint (ε = robot_model::COULOMB_SIGN_WIDTH, the
//! two-link-coulomb model's own term), under a joint PD law on a multisine (RK4 with 4
//! substeps, the command held over each 1 ms step, encoders of 2¹⁶ counts per turn read
//! by the feedback), written as run.csv's columns and read back.

use identify::{Columns, Error, Form, Friction, Log, Options, Refinement, identify};
use nalgebra::Vector2;
use robot_model::{
    COULOMB_SIGN_WIDTH, PhysicalParams, Theta, forward_dynamics, regressor, smooth_sign,
};

const H: f64 = 1e-3;
const K_A: [f64; 2] = [1.3, 0.9];
/// The plant's Coulomb levels, N·m.
const F_C: [f64; 2] = [0.6, 0.3];

fn theta() -> Theta {
    PhysicalParams::default().base_parameters()
}

/// Five harmonics of `base` Hz on each joint around q = (0.5, 1.3), amplitude `amp` rad.
fn multisine(t: f64, base: f64, amp: f64) -> [f64; 2] {
    let w = 2.0 * std::f64::consts::PI * base;
    let mut r = [0.5, 1.3];
    for k in 1..=5 {
        let kf = k as f64;
        r[0] += amp / kf * (kf * w * t + 0.3 * kf).sin();
        r[1] += 1.2 * amp / kf * (kf * w * t + 1.1 * kf).cos();
    }
    r
}

/// The log's CSV (t, q1, q2, u1, u2) of the arm with Coulomb levels `f_c`; `counts`
/// encoder counts per turn (0: exact angles).
fn log_csv(
    seconds: f64,
    counts: u64,
    f_c: [f64; 2],
    reference: impl Fn(f64) -> [f64; 2],
) -> String {
    log_csv_with(seconds, counts, f_c, false, reference)
}

/// [`log_csv`], the law compensating gravity (g(q) = Y(q, 0, 0, 0) θ) if `gravity`: the
/// arm then starts at rest on the reference instead of sagging.
fn log_csv_with(
    seconds: f64,
    counts: u64,
    f_c: [f64; 2],
    gravity: bool,
    reference: impl Fn(f64) -> [f64; 2],
) -> String {
    let th = theta();
    let f_c = Vector2::from(f_c);
    let per_rad = counts as f64 / (2.0 * std::f64::consts::PI);
    let enc = |q: Vector2<f64>| {
        if counts == 0 {
            q
        } else {
            q.map(|v| (v * per_rad).round() / per_rad)
        }
    };
    let (mut q, mut qd) = (Vector2::from(reference(0.0)), Vector2::zeros());
    let mut prev = enc(q);
    let mut s = String::from("t,q1,q2,u1,u2\n");
    let steps = (seconds / H).round() as usize;
    for k in 0..steps {
        let t = k as f64 * H;
        let e = enc(q);
        let v = if counts == 0 { qd } else { (e - prev) / H };
        prev = e;
        let r = Vector2::from(reference(t));
        let z = Vector2::zeros();
        let g = if gravity {
            regressor(&e, &z, &z, &z) * th
        } else {
            z
        };
        let u = (Vector2::new(40.0, 25.0).component_mul(&(r - e))
            - Vector2::new(4.0, 2.0).component_mul(&v)
            + Vector2::new(g[0] / K_A[0], g[1] / K_A[1]))
        .map(|v| v.clamp(-20.0, 20.0));
        s += &format!("{t},{},{},{},{}\n", e[0], e[1], u[0], u[1]);
        let tau = Vector2::new(K_A[0] * u[0], K_A[1] * u[1]);
        // The plant: H q̈ + C q̇ + D q̇ + g + F_c tanh(q̇/ε) = τ.
        let f = |q: &Vector2<f64>, qd: &Vector2<f64>| {
            let friction = f_c.component_mul(&qd.map(|v| smooth_sign(v, COULOMB_SIGN_WIDTH)));
            forward_dynamics(&th, q, qd, &(tau - friction)).unwrap()
        };
        let dt = H / 4.0;
        for _ in 0..4 {
            let k1 = (qd, f(&q, &qd));
            let k2 = (
                qd + 0.5 * dt * k1.1,
                f(&(q + 0.5 * dt * k1.0), &(qd + 0.5 * dt * k1.1)),
            );
            let k3 = (
                qd + 0.5 * dt * k2.1,
                f(&(q + 0.5 * dt * k2.0), &(qd + 0.5 * dt * k2.1)),
            );
            let k4 = (qd + dt * k3.1, f(&(q + dt * k3.0), &(qd + dt * k3.1)));
            q += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            qd += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
    }
    s
}

fn read(text: &str) -> Log {
    Log::from_csv("sim.csv", text.as_bytes(), &Columns::default()).unwrap()
}

fn opts(friction: Friction, refine: Refinement) -> Options {
    Options {
        k_a: K_A,
        friction,
        refine,
        ..Options::default()
    }
}

/// Relative errors against the truth.
fn errors(got: &[f64], truth: &[f64]) -> Vec<f64> {
    got.iter()
        .zip(truth)
        .map(|(g, t)| (g - t).abs() / t.abs())
        .collect()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// The Coulomb levels come back within a few %, and θ1…θ8 closer than a viscous-only fit
/// of the same log gets them (which must explain F_c by d and the rest).
#[test]
fn coulomb_friction_is_recovered_and_theta_beats_the_viscous_fit() {
    let log = read(&log_csv(20.0, 1 << 16, F_C, |t| multisine(t, 0.15, 0.3)));
    let truth = theta();
    let viscous = identify(
        std::slice::from_ref(&log),
        &opts(Friction::Viscous, Refinement::InstrumentalVariables),
    )
    .unwrap();
    assert_eq!(viscous.theta.len(), 8);
    let e_visc = errors(&viscous.theta, truth.as_slice());
    println!("viscous θ1…θ8 errors {e_visc:?}");
    for method in [
        Refinement::None,
        Refinement::InstrumentalVariables,
        Refinement::OutputError,
    ] {
        let got = identify(std::slice::from_ref(&log), &opts(Friction::Coulomb, method)).unwrap();
        assert_eq!(got.friction, Friction::Coulomb);
        assert_eq!(got.theta.len(), 10);
        let e = errors(&got.theta[..8], truth.as_slice());
        let e_fc = errors(&got.theta[8..], &F_C);
        println!(
            "{}: F_c = {:?} ± {:?} (errors {e_fc:?}); θ1…θ8 errors {e:?}; {:?}",
            method.as_str(),
            &got.theta[8..],
            &got.theta_std[8..],
            got.refinement
        );
        assert!(
            e_fc.iter().all(|v| *v < 0.03),
            "{}: {e_fc:?}",
            method.as_str()
        );
        assert!(
            rms(&e) < 0.5 * rms(&e_visc),
            "{}: {e:?} against viscous {e_visc:?}",
            method.as_str()
        );
        assert!(got.inconsistencies.is_empty(), "{:?}", got.inconsistencies);
        assert!(got.theta_std.iter().all(|s| s.is_finite() && *s > 0.0));
        if let Some(r) = &got.refinement {
            assert!(r.converged, "{r:?}");
            // The refinement simulates the Coulomb term: its angles fit the log.
            assert!(
                r.fit_rms_rad[1].iter().sum::<f64>() <= r.fit_rms_rad[0].iter().sum::<f64>() * 1.05,
                "{r:?}"
            );
        }
        let j = identify::to_json(&got, &opts(Friction::Coulomb, method), &[], None);
        assert_eq!(j["friction"], "coulomb");
        assert_eq!(j["parameters"][8]["name"], "Fc1");
        assert_eq!(j["parameters"][9]["name"], "Fc2");
    }
    let j = identify::to_json(
        &viscous,
        &opts(Friction::Viscous, Refinement::InstrumentalVariables),
        &[],
        None,
    );
    assert_eq!(j["friction"], "viscous");
    assert_eq!(j["parameters"].as_array().unwrap().len(), 8);
}

/// On an arm without Coulomb friction the Coulomb fit finds levels near zero and the
/// same θ1…θ8 as the viscous one.
#[test]
fn without_coulomb_friction_the_levels_come_back_near_zero() {
    let log = read(&log_csv(20.0, 0, [0.0, 0.0], |t| multisine(t, 0.15, 0.3)));
    let got = identify(
        std::slice::from_ref(&log),
        &opts(Friction::Coulomb, Refinement::InstrumentalVariables),
    )
    .unwrap();
    println!("F_c {:?} ± {:?}", &got.theta[8..], &got.theta_std[8..]);
    assert!(
        got.theta[8..].iter().all(|f| f.abs() < 1e-3),
        "{:?}",
        got.theta
    );
    let e = errors(&got.theta[..8], theta().as_slice());
    assert!(e.iter().all(|v| *v < 1e-3), "{e:?}");
}

/// A log whose joints never leave |q̇| < ε: F_c tanh(q̇/ε) is then (F_c/ε) q̇, viscous
/// friction; the error names F_c and d.
#[test]
fn a_log_slower_than_the_sign_width_does_not_determine_coulomb_friction() {
    // Peak speed about 5 × 1.2 × 0.0008 × 2π · 0.15 ≈ 0.0045 rad/s < ε = 0.01 rad/s.
    let log = read(&log_csv_with(20.0, 0, F_C, true, |t| {
        multisine(t, 0.15, 0.0008)
    }));
    let e = identify(
        std::slice::from_ref(&log),
        &opts(Friction::Coulomb, Refinement::None),
    )
    .unwrap_err();
    match &e {
        Error::NotIdentifiable { parameters, .. } => {
            assert!(parameters.iter().any(|p| p.starts_with("Fc1")), "{e}");
            assert!(parameters.iter().any(|p| p.starts_with("Fc2")), "{e}");
            assert!(parameters.iter().any(|p| p.starts_with("θ7")), "{e}");
        }
        other => panic!("{other}"),
    }
    assert!(
        e.to_string().contains("the logs do not determine Fc1"),
        "{e}"
    );
    assert!(e.to_string().contains("|q̇| < ε"), "{e}");
}

#[test]
fn the_voltage_form_refuses_coulomb_friction() {
    let log = read(&log_csv(2.0, 0, F_C, |t| multisine(t, 0.15, 0.3)));
    let o = Options {
        form: Form::Voltage,
        ..opts(Friction::Coulomb, Refinement::None)
    };
    let e = identify(std::slice::from_ref(&log), &o).unwrap_err();
    assert!(matches!(e, Error::Options(_)), "{e}");
    assert!(e.to_string().contains("--form torque"), "{e}");
    assert_eq!(Friction::parse("coulomb"), Ok(Friction::Coulomb));
    assert_eq!(
        Friction::parse(Friction::Viscous.as_str()),
        Ok(Friction::Viscous)
    );
    assert!(
        Friction::parse("dry")
            .unwrap_err()
            .contains("viscous, coulomb")
    );
}
