//! The refinements against least squares on logs of a known arm in closed loop: a joint
//! PD law on a multisine whose feedback reads the encoders (position *and* velocity, the
//! latter by differences of the encoder counts, so the encoders' noise is fed back into the
//! command), RK4 with the command held over each 1 ms step.

use identify::{Form, Options, Refinement, identify};
use nalgebra::Vector2;
use robot_model::voltage_parameters;

mod common;
use common::{closed_loop_log, errors, multisine, read, rms, theta};

const K_A: [f64; 2] = [1.3, 0.9];

/// The log's CSV. `counts`: encoder counts per turn (0: exact angles, and the PD law's
/// velocity is then the true one).
fn log_csv(seconds: f64, counts: u64, reference: impl Fn(f64) -> [f64; 2]) -> String {
    closed_loop_log(seconds, counts, K_A, None, false, reference)
}

fn opts(refine: Refinement) -> Options {
    Options {
        k_a: K_A,
        refine,
        ..Options::default()
    }
}

/// Coarse encoders (2¹⁴ counts per turn) read by the feedback: least squares underestimates
/// the inertias; both refinements come closer to θ, each parameter within a few of its
/// standard deviations, and report the LS estimate they started from.
#[test]
fn on_a_noisy_closed_loop_log_both_refinements_beat_least_squares() {
    let log = read(&log_csv(20.0, 1 << 14, |t| multisine(t, 0.15, 0.3)));
    let truth = theta();
    let ls = identify(std::slice::from_ref(&log), &opts(Refinement::None)).unwrap();
    assert!(ls.refinement.is_none());
    let e_ls = errors(&ls.theta, truth.as_slice());
    println!("LS  {:?}", e_ls);
    for method in [Refinement::InstrumentalVariables, Refinement::OutputError] {
        let got = identify(std::slice::from_ref(&log), &opts(method)).unwrap();
        let r = got.refinement.as_ref().unwrap();
        let e = errors(&got.theta, truth.as_slice());
        println!("{} {:?} {r:?}", method.as_str(), e);
        assert_eq!(r.method, method);
        assert_eq!(r.theta_ls, ls.theta, "the LS estimate it started from");
        assert!(r.converged && r.iterations >= 1, "{r:?}");
        assert!(r.horizons >= 90, "{r:?}");
        assert!(
            rms(&e) < 0.5 * rms(&e_ls),
            "{}: {:?} against LS {:?}",
            method.as_str(),
            e,
            e_ls
        );
        // The simulated angles fit the measured ones better with the refined θ.
        assert!(
            r.fit_rms_rad[1].iter().sum::<f64>() <= r.fit_rms_rad[0].iter().sum::<f64>() * 1.05
        );
        for j in 0..8 {
            let s = got.theta_std[j];
            assert!(s.is_finite() && s > 0.0, "θ{} std {s}", j + 1);
            assert!(
                (got.theta[j] - truth[j]).abs() < 6.0 * s + 1e-3 * truth[j].abs(),
                "{}: θ{} = {} ± {s} against {}",
                method.as_str(),
                j + 1,
                got.theta[j],
                truth[j]
            );
        }
    }
}

/// Exact angles (no encoder): least squares is already close, and the refinements give θ
/// back to 10⁻⁴ (what is left is the filter's and the differences' own error).
#[test]
fn on_noise_free_data_the_refinements_return_theta() {
    let log = read(&log_csv(20.0, 0, |t| multisine(t, 0.15, 0.3)));
    let truth = theta();
    for method in [Refinement::InstrumentalVariables, Refinement::OutputError] {
        let got = identify(std::slice::from_ref(&log), &opts(method)).unwrap();
        let e = errors(&got.theta, truth.as_slice());
        println!("{} {:?}", method.as_str(), e);
        assert!(e.iter().all(|v| *v < 1e-4), "{}: {e:?}", method.as_str());
        let r = got.refinement.unwrap();
        assert!(r.converged, "{r:?}");
        assert!(r.fit_rms_rad[1].iter().all(|v| *v < 1e-5), "{r:?}");
    }
}

/// The voltage form refines too (θ_v = θ/k_ai per row, the same simulation).
#[test]
fn the_voltage_form_refines() {
    let log = read(&log_csv(20.0, 1 << 14, |t| multisine(t, 0.15, 0.3)));
    let tv = voltage_parameters(&theta(), &Vector2::from(K_A));
    let o = Options {
        form: Form::Voltage,
        ..opts(Refinement::InstrumentalVariables)
    };
    let ls = identify(
        std::slice::from_ref(&log),
        &Options {
            refine: Refinement::None,
            ..o
        },
    )
    .unwrap();
    let got = identify(std::slice::from_ref(&log), &o).unwrap();
    let (e, e_ls) = (
        errors(&got.theta, tv.as_slice()),
        errors(&ls.theta, tv.as_slice()),
    );
    println!("IV {e:?}\nLS {e_ls:?}");
    assert_eq!(got.theta.len(), 11);
    assert!(rms(&e) < rms(&e_ls), "{e:?} against {e_ls:?}");
}

#[test]
fn bad_refinement_options_are_refused_naming_the_option() {
    let log = read(&log_csv(2.0, 0, |t| multisine(t, 0.15, 0.3)));
    for (o, what) in [
        (
            Options {
                horizon_s: 0.0,
                ..opts(Refinement::OutputError)
            },
            "--horizon 0",
        ),
        (
            Options {
                horizon_s: f64::INFINITY,
                ..opts(Refinement::InstrumentalVariables)
            },
            "--horizon inf",
        ),
        (
            Options {
                horizon_s: 0.003,
                ..opts(Refinement::InstrumentalVariables)
            },
            "at least 5",
        ),
        (
            Options {
                max_iterations: 0,
                ..opts(Refinement::InstrumentalVariables)
            },
            "--max-iterations 0",
        ),
    ] {
        let e = identify(std::slice::from_ref(&log), &o)
            .unwrap_err()
            .to_string();
        assert!(e.contains(what), "{e}");
    }
    // Without a refinement its options are not looked at.
    let o = Options {
        horizon_s: 0.0,
        max_iterations: 0,
        ..opts(Refinement::None)
    };
    assert!(identify(std::slice::from_ref(&log), &o).is_ok());
}

/// A cap of one iteration is kept to, and said (not converged, with a note).
#[test]
fn the_iteration_cap_is_kept_and_reported() {
    let log = read(&log_csv(10.0, 1 << 14, |t| multisine(t, 0.15, 0.3)));
    for method in [Refinement::InstrumentalVariables, Refinement::OutputError] {
        let got = identify(
            std::slice::from_ref(&log),
            &Options {
                max_iterations: 1,
                ..opts(method)
            },
        )
        .unwrap();
        let r = got.refinement.unwrap();
        assert_eq!(r.iterations, 1, "{r:?}");
        assert!(
            !r.converged
                && r.note
                    .as_deref()
                    .unwrap_or("")
                    .contains("after 1 iterations"),
            "{r:?}"
        );
    }
}

/// Commands that have nothing to do with the motion (another log's volts): least squares
/// gives some θ, perhaps no physical arm; the refinements never panic, and when they cannot
/// simulate it they say so and keep the LS estimate.
#[test]
fn commands_unrelated_to_the_motion_give_a_note_or_an_error_never_a_panic() {
    let text = log_csv(5.0, 1 << 14, |t| multisine(t, 0.15, 0.3));
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let garbled: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return format!("{l}\n");
            }
            let f: Vec<&str> = l.split(',').collect();
            let mut noise = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64 * 40.0 - 20.0
            };
            format!("{},{},{},{},{}\n", f[0], f[1], f[2], noise(), noise())
        })
        .collect();
    let log = read(&garbled);
    for method in [Refinement::InstrumentalVariables, Refinement::OutputError] {
        match identify(std::slice::from_ref(&log), &opts(method)) {
            Ok(got) => {
                let r = got.refinement.clone().unwrap();
                assert!(got.theta.iter().all(|v| v.is_finite()), "{got:?}");
                if r.iterations == 0 {
                    assert_eq!(got.theta, r.theta_ls);
                    assert!(
                        r.note
                            .as_deref()
                            .unwrap_or("")
                            .contains("cannot be simulated"),
                        "{r:?}"
                    );
                }
            }
            Err(e) => assert!(e.to_string().contains("do not determine"), "{e}"),
        }
    }
}
