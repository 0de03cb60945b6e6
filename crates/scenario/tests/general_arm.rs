//! The arm model `two-link-general` (spec 7) in the closed loop: an arm whose centres of
//! mass lie off the link axes (b1, b2 ≠ 0), driven through the paper's task by AMCA with
//! the model that can represent it and with `two-link`, which cannot (its θ1 … θ8 are
//! spec 7's; θ9 … θ11 are missing).
//!
//! Measured (b1 = 0.15 m, b2 = −0.15 m, the default arm otherwise; e = y_true − y_d):
//!
//! | law, θ̂(0) | model | final |e| (px) | RMS e, t ≥ 8 s | mean e1, t ≥ 8 s |
//! |---|---|---|---|---|
//! | AMCA, 0 | two-link | 0.091, 0.230 | 0.349 | 0.158 |
//! | AMCA, 0 | two-link-general | 0.011, 0.255 | 0.335 | 0.041 |
//! | AMCA, θ | two-link | 0.0088, 0.0000 | 0.037 | 0.034 |
//! | AMCA, θ | two-link-general | 0.0000, 0.0000 | 0.0000 | 0.0000 |
//! | fixed θ̂ = θ | two-link | 0.059, 0.0001 | 0.080 | 0.078 |
//! | fixed θ̂ = θ | two-link-general | 0.0000, 0.0000 | 0.0000 | 0.0000 |
//!
//! From θ̂(0) = 0 one 10 s quintic move leaves the adaptation far from converged with
//! either model, so most of the error is the transient both share; the structure shows in
//! the regulation bias, and plainly once θ̂ starts at the truth: with the general model the
//! loop is exact, with `two-link` the unmodelled across-link terms bias it.

use scenario::*;
use sim::{CsvRecorder, Series, TrueArm};

const ARM: [&str; 2] = ["robot.b1=0.15", "robot.b2=-0.15"];

fn scenario(extra: &[String]) -> Scenario {
    let mut o: Vec<String> = ARM.iter().map(|s| s.to_string()).collect();
    o.extend_from_slice(extra);
    Scenario::from_toml_with("", &o).unwrap()
}

struct Measured {
    summary: sim::Summary,
    /// RMS of ‖y_true − y_d‖ over t ≥ 8 s, px.
    rms_late: f64,
    /// Mean of y_true − y_d over t ≥ 8 s, px.
    mean_late: [f64; 2],
}

fn measure(model: &str, kind: &str, from_truth: bool) -> Measured {
    let mut o = vec![
        format!("controller.model={model}"),
        format!("controller.kind={kind}"),
    ];
    if from_truth {
        let truth = scenario(&o).true_parameters();
        o.push(format!("task.theta_hat0={truth:?}"));
    }
    let sc = scenario(&o);
    let mut series = Series::new(1, 10_000);
    let out = run(&sc, &mut series);
    assert!(out.is_ok(), "{model} {kind}: {:?}", out.error);
    let late: Vec<_> = series.rows.iter().filter(|r| r.t >= 8.0).collect();
    let n = late.len() as f64;
    let (mut mean, mut ms) = ([0.0; 2], 0.0);
    for r in &late {
        for (i, m) in mean.iter_mut().enumerate() {
            let e = r.y_true[i] - r.y_d[i];
            *m += e / n;
            ms += e * e / n;
        }
    }
    Measured {
        summary: out.summary,
        rms_late: ms.sqrt(),
        mean_late: mean,
    }
}

#[test]
fn the_plant_is_the_general_arm_only_off_the_axes() {
    let on_axes = Scenario::from_toml_with("", &[]).unwrap();
    assert!(matches!(on_axes.plant().arm(), TrueArm::TwoLink(_)));
    let off = scenario(&[]);
    let TrueArm::General(p) = off.plant().arm() else {
        panic!("expected the general arm");
    };
    assert_eq!(p.theta, off.physical_params().unwrap().general_parameters());
    assert!(p.theta[8] < 0.0 && p.theta[9] > 0.0 && p.theta[10] < 0.0);
    // θ1 … θ8 are the general arm's: what the two-link model is compared with.
    assert_eq!(off.theta().as_slice(), &p.theta.as_slice()[..8]);
    assert_eq!(off.true_parameters(), p.theta.as_slice()[..8].to_vec());
}

#[test]
fn amca_with_the_general_model_learns_the_arm_and_two_link_is_biased() {
    // From θ̂(0) = 0: the general model converges (the paper's claims hold) and ends with
    // less regulation error and bias than two-link.
    let gen0 = measure("two-link-general", "amca", false);
    let two0 = measure("two-link", "amca", false);
    let g = &gen0.summary;
    assert!(g.claims_hold(), "{g:?}");
    assert!(g.final_abs_error.iter().all(|e| *e < 1.0));
    assert_eq!(g.saturated_fraction, 0.0);
    assert_eq!(g.final_theta_hat.len(), 11);
    assert_eq!(g.true_theta.len(), 11);
    assert_eq!(two0.summary.final_theta_hat.len(), 8);
    assert!(
        gen0.rms_late < two0.rms_late,
        "{} vs {}",
        gen0.rms_late,
        two0.rms_late
    );
    assert!(
        gen0.mean_late[0].abs() < 0.5 * two0.mean_late[0].abs(),
        "{:?} vs {:?}",
        gen0.mean_late,
        two0.mean_late
    );
    // From θ̂(0) = θ: with the general model the loop is exact, with two-link biased.
    let general = measure("two-link-general", "amca", true);
    let two = measure("two-link", "amca", true);
    assert!(general.rms_late < 1e-3, "{}", general.rms_late);
    assert!(two.rms_late > 0.01, "{}", two.rms_late);
    assert!(two.mean_late[0].abs() > 0.01, "{:?}", two.mean_late);
    // And with θ̂ held at θ (no adaptation): the same.
    let general = measure("two-link-general", "fixed", false);
    let two = measure("two-link", "fixed", false);
    assert!(general.rms_late < 1e-3 && general.summary.final_abs_error.iter().all(|e| *e < 1e-3));
    assert!(two.mean_late[0].abs() > 0.05, "{:?}", two.mean_late);
}

#[test]
fn run_csv_has_eleven_theta_columns() {
    let sc = scenario(&["controller.model=two-link-general".into()]);
    assert_eq!(sc.n_theta(), 11);
    assert_eq!(sc.parameters().len(), 11);
    assert_eq!(sc.parameters()[10].name, "θ11");
    let mut rec = CsvRecorder::new(Vec::new(), sc.n_theta(), 1000);
    let out = run(&sc, &mut rec);
    assert!(out.is_ok());
    let text = String::from_utf8(rec.finish().unwrap()).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert!(header.contains(&"theta11") && !header.contains(&"theta12"));
    let last: Vec<&str> = lines.last().unwrap().split(',').collect();
    assert_eq!(last.len(), header.len());
    let at = header.iter().position(|h| *h == "theta11").unwrap();
    assert!(last[at].parse::<f64>().unwrap().is_finite());
}

#[test]
fn bad_input_names_its_field() {
    let err = |o: &[&str]| {
        let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
        Scenario::from_toml_with("", &o).unwrap_err().to_string()
    };
    let e = err(&[
        "controller.model=two-link-general",
        "controller.mode=voltage",
    ]);
    assert!(
        e.contains("controller.model") && e.contains("voltage"),
        "{e}"
    );
    let e = err(&["robot.b2=nan"]);
    assert!(e.contains("robot.b2"), "{e}");
    let e = err(&["robot.b1=0.1", "robot.m1=-1.0"]);
    assert!(e.contains("robot.m1"), "{e}");
    // Either sign is an arm; the fixed law on the general model holds the nominal θ ∈ R¹¹.
    let sc = scenario(&[
        "controller.model=two-link-general".into(),
        "controller.kind=fixed".into(),
    ]);
    assert_eq!(sc.theta_hat0(), sc.true_parameters());
}
