//! Identification against logs with a known arm: the reference arm under a joint-space PD
//! law on a multisine (RK4, the command held over each 1 ms step, encoders of 2¹⁸ counts
//! per turn), written as run.csv's columns and read back; θ must come back.

use identify::{Error, Form, Options, identify};
use nalgebra::Vector2;
use robot_model::{forward_dynamics, voltage_parameters};

mod common;
use common::{read, rk4, theta};

const H: f64 = 1e-3;
const K_A: [f64; 2] = [1.3, 0.9];

/// The log's CSV: t, q1, q2, u1, u2 (plus a column that is not used).
fn log_csv(seconds: f64, reference: impl Fn(f64) -> [f64; 2]) -> String {
    let th = theta();
    let counts = (1u64 << 18) as f64 / (2.0 * std::f64::consts::PI);
    let (mut q, mut qd) = (Vector2::from(reference(0.0)), Vector2::zeros());
    let mut s = String::from("t,q1,q2,qd1,u1,u2\n");
    let steps = (seconds / H).round() as usize;
    for k in 0..steps {
        let t = k as f64 * H;
        let enc = q.map(|v| (v * counts).round() / counts);
        let r = Vector2::from(reference(t));
        let u = (Vector2::new(40.0, 25.0).component_mul(&(r - enc))
            - Vector2::new(4.0, 2.0).component_mul(&qd))
        .map(|v| v.clamp(-20.0, 20.0));
        s += &format!("{t},{},{},{},{},{}\n", enc[0], enc[1], qd[0], u[0], u[1]);
        let tau = Vector2::new(K_A[0] * u[0], K_A[1] * u[1]);
        let f = |q: &Vector2<f64>, qd: &Vector2<f64>| forward_dynamics(&th, q, qd, &tau).unwrap();
        // RK4 under the held command, 4 substeps.
        rk4(&mut q, &mut qd, H / 4.0, 4, f);
    }
    s
}

/// Five harmonics of 0.1 Hz on each joint around q = (0.5, 1.3).
fn multisine(t: f64) -> [f64; 2] {
    let w = 2.0 * std::f64::consts::PI * 0.1;
    let mut r = [0.5, 1.3];
    for k in 1..=5 {
        let kf = k as f64;
        r[0] += 0.5 / kf * (kf * w * t + 0.3 * kf).sin();
        r[1] += 0.6 / kf * (kf * w * t + 1.1 * kf).cos();
    }
    r
}

#[test]
fn a_minute_of_multisine_gives_theta_within_a_percent_in_both_forms() {
    let log = read(&log_csv(60.0, multisine));
    let truth = theta();
    let got = identify(
        std::slice::from_ref(&log),
        &Options {
            k_a: K_A,
            ..Options::default()
        },
    )
    .unwrap();
    println!(
        "θ {:?}\nstd {:?}\ncond {}",
        got.theta, got.theta_std, got.condition_number
    );
    for j in 0..8 {
        let rel = (got.theta[j] - truth[j]).abs() / truth[j].abs();
        assert!(
            rel < 0.01,
            "θ{} = {} against {}: {:.3} %",
            j + 1,
            got.theta[j],
            truth[j],
            100.0 * rel
        );
        assert!(got.theta_std[j] > 0.0 && got.theta_std[j] < 0.05 * truth[j].abs());
    }
    assert!(got.inconsistencies.is_empty(), "{:?}", got.inconsistencies);
    assert!(got.condition_number > 1.0 && got.condition_number < 1e4);
    assert_eq!(
        got.samples,
        60_000 - 2 * identify::filter::edge(20.0, 1000.0, 60_000)
    );
    // On a held-out log of other harmonics, the model explains the torque.
    let other = read(&log_csv(20.0, |t| {
        let m = multisine(1.7 * t + 3.0);
        [m[1] - 0.8, m[0] + 0.8]
    }));
    let opts = Options {
        k_a: K_A,
        ..Options::default()
    };
    let val = identify::validate(&other, &opts, &got.theta, got.rate_hz).unwrap();
    assert!(val.r2.iter().all(|r| *r > 0.99), "{val:?}");
    // The voltage form: θ/k_ai per row, and k_a2/k_a1 from the shared parameters.
    let v = identify(
        std::slice::from_ref(&log),
        &Options {
            form: Form::Voltage,
            ..Options::default()
        },
    )
    .unwrap();
    let tv = voltage_parameters(&truth, &Vector2::from(K_A));
    for j in 0..11 {
        let rel = (v.theta[j] - tv[j]).abs() / tv[j].abs();
        assert!(rel < 0.01, "θv{} = {} against {}", j + 1, v.theta[j], tv[j]);
    }
    for r in v.gain_ratio.unwrap() {
        assert!((r - K_A[1] / K_A[0]).abs() < 0.01 * K_A[1] / K_A[0], "{r}");
    }
}

#[test]
fn a_joint_that_never_moves_names_what_it_hides() {
    let still = |t: f64| [multisine(t)[0], 1.3];
    // q2 held by the PD law: its encoder barely moves, so Jm2 (θ4) and d2 (θ8) act on
    // nothing the log sees.
    let text = log_csv(20.0, still);
    // Freeze the encoder entirely: a robot whose joint 2 is locked.
    let frozen: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return format!("{l}\n");
            }
            let mut f: Vec<&str> = l.split(',').collect();
            f[2] = "1.3";
            format!("{}\n", f.join(","))
        })
        .collect();
    let e = identify(&[read(&frozen)], &Options::default()).unwrap_err();
    match &e {
        Error::NotIdentifiable { parameters, .. } => {
            assert!(parameters.iter().any(|p| p.starts_with("θ4")), "{e}");
            assert!(parameters.iter().any(|p| p.starts_with("θ8")), "{e}");
        }
        other => panic!("{other}"),
    }
    assert!(
        e.to_string().contains("the logs do not determine θ4"),
        "{e}"
    );
}

/// A held-out log gets identify's checks: too short once the edges go, another rate.
#[test]
fn validation_refuses_what_identification_would() {
    let log = read(&log_csv(20.0, multisine));
    let got = identify(std::slice::from_ref(&log), &Options::default()).unwrap();
    let short = read(&log_csv(0.25, multisine));
    let e = identify::validate(&short, &Options::default(), &got.theta, got.rate_hz).unwrap_err();
    assert!(matches!(e, Error::TooShort { .. }), "{e}");
    let e = identify::validate(&log, &Options::default(), &got.theta, 500.0).unwrap_err();
    assert!(e.to_string().contains("give logs of one rate"), "{e}");
}

#[test]
fn options_and_short_logs_are_refused_with_the_reason() {
    let log = read(&log_csv(0.3, multisine));
    let e = identify(std::slice::from_ref(&log), &Options::default()).unwrap_err();
    assert!(matches!(e, Error::TooShort { .. }), "{e}");
    let e = identify(
        std::slice::from_ref(&log),
        &Options {
            cutoff_hz: 600.0,
            ..Options::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("0.45 × the sample rate"), "{e}");
}
