//! `Friction::Coulomb` against logs of an arm that has Coulomb friction: the reference arm
//! plus F_c tanh(q̇/ε) at each joint (ε = robot_model::COULOMB_SIGN_WIDTH, the
//! two-link-coulomb model's own term), under a joint PD law on a multisine (RK4 with 4
//! substeps, the command held over each 1 ms step, encoders of 2¹⁶ counts per turn read
//! by the feedback), written as run.csv's columns and read back.

use identify::{Error, Form, Friction, Options, Refinement, identify};

mod common;
use common::{closed_loop_log, errors, multisine, read, rms, theta};

const K_A: [f64; 2] = [1.3, 0.9];
/// The plant's Coulomb levels, N·m.
const F_C: [f64; 2] = [0.6, 0.3];

/// The log's CSV (t, q1, q2, u1, u2) of the arm with Coulomb levels `f_c`; `counts`
/// encoder counts per turn (0: exact angles).
fn log_csv(
    seconds: f64,
    counts: u64,
    f_c: [f64; 2],
    reference: impl Fn(f64) -> [f64; 2],
) -> String {
    closed_loop_log(seconds, counts, K_A, Some(f_c), false, reference)
}

fn opts(friction: Friction, refine: Refinement) -> Options {
    Options {
        k_a: K_A,
        friction,
        refine,
        ..Options::default()
    }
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
    let log = read(&closed_loop_log(20.0, 0, K_A, Some(F_C), true, |t| {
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
