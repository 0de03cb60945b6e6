//! `[robot] theta`: the arm by its base parameters. The same θ as the masses give runs the
//! same loop bit for bit; a payload applies as it does to the masses; θ beside masses, of
//! the wrong length or of no physical arm is refused with the reason.

use scenario::{Scenario, ScenarioError};

fn theta_text(theta: &[f64]) -> String {
    let vals: Vec<String> = theta.iter().map(|v| format!("{v:?}")).collect();
    format!(
        "[robot]\nl1 = 0.305\nl2 = 0.33\ntheta = [{}]\n",
        vals.join(", ")
    )
}

fn problems(text: &str) -> String {
    match Scenario::from_toml(text) {
        Err(ScenarioError::Invalid(issues)) => issues
            .iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join("\n"),
        Err(e) => e.to_string(),
        Ok(_) => String::new(),
    }
}

#[test]
fn the_arm_by_theta_runs_the_loop_of_the_arm_by_masses_bit_for_bit() {
    let paper = Scenario::from_toml("").unwrap();
    let geometry = paper.geometry();
    assert_eq!(
        (geometry.l1, geometry.l2),
        (0.305, 0.33),
        "the reference arm's lengths"
    );
    let by_theta = Scenario::from_toml(&theta_text(paper.theta().as_slice())).unwrap();
    assert_eq!(by_theta.theta(), paper.theta());
    assert!(by_theta.physical_params().is_none());
    let mut a = sim::CsvRecorder::new(Vec::new(), 8, 1);
    let mut b = sim::CsvRecorder::new(Vec::new(), 8, 1);
    let ra = scenario::run(&paper, &mut a);
    let rb = scenario::run(&by_theta, &mut b);
    assert!(ra.is_ok() && rb.is_ok());
    assert!(
        a.finish().unwrap() == b.finish().unwrap(),
        "every step record"
    );
    assert_eq!(ra.summary.final_abs_error, rb.summary.final_abs_error);
}

#[test]
fn a_payload_on_theta_is_the_payload_on_the_masses() {
    let masses = Scenario::from_toml("[robot]\npayload = 0.7\n").unwrap();
    let theta0 = Scenario::from_toml("").unwrap();
    let text = theta_text(theta0.theta().as_slice()) + "payload = 0.7\n";
    let by_theta = Scenario::from_toml(&text).unwrap();
    for (x, y) in by_theta.theta().iter().zip(masses.theta().iter()) {
        assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0), "{x} vs {y}");
    }
}

#[test]
fn theta_beside_masses_is_refused_naming_both() {
    let e = problems(
        "[robot]\ntheta = [1.0, 0.1, 0.2, 0.01, 5.0, 1.0, 0.1, 0.1]\nm1 = 2.0\ni2 = 0.1\n",
    );
    assert!(
        e.contains("robot.theta") && e.contains("robot.m1") && e.contains("robot.i2"),
        "{e}"
    );
}

#[test]
fn theta_of_the_wrong_length_or_of_no_arm_is_refused_with_the_reason() {
    let e = problems("[robot]\ntheta = [1.0, 0.1, 0.2]\n");
    assert!(
        e.contains("robot.theta") && e.contains("has 3 values") && e.contains("8"),
        "{e}"
    );
    // θ2 too large for θ1, θ3: H not positive definite; negative friction.
    let e = problems("[robot]\ntheta = [1.0, 2.0, 0.2, 0.01, 5.0, 1.0, -0.1, 0.1]\n");
    assert!(e.contains("not positive definite"), "{e}");
    assert!(e.contains("negative friction d1"), "{e}");
    let e = problems("[robot]\ntheta = [1.0, \"a\"]\n");
    assert!(e.contains("robot.theta[1]"), "{e}");
    // Only the two-link model reads θ so far.
    let e = problems(
        "[controller]\nmodel = \"two-link-coulomb\"\n[robot]\ntheta = [1.0, 0.1, 0.2, 0.01, 5.0, 1.0, 0.1, 0.1]\n",
    );
    assert!(
        e.contains("robot.theta") && e.contains("two-link-coulomb"),
        "{e}"
    );
}

#[test]
fn the_resolved_file_of_an_arm_by_theta_reads_back_the_same() {
    let theta0 = Scenario::from_toml("").unwrap();
    let file = scenario::ScenarioFile::from_toml_with(&theta_text(theta0.theta().as_slice()), &[])
        .unwrap();
    let text = toml::to_string(&file).unwrap();
    assert!(text.contains("theta = ["), "{text}");
    assert!(!text.contains("m1 ="), "{text}");
    let again = Scenario::from_toml(&text).unwrap();
    assert_eq!(again.theta(), theta0.theta());
}

#[test]
fn a_general_arm_by_its_eleven_parameters_runs_as_by_its_masses() {
    let masses = "[robot]\nb1 = 0.15\nb2 = -0.15\n[controller]\nmodel = \"two-link-general\"\n";
    let by_masses = Scenario::from_toml(masses).unwrap();
    let theta = by_masses.plant().general_theta();
    assert!(
        theta[8] != 0.0 && theta[10] != 0.0,
        "the offsets reach θ9, θ11"
    );
    let text = theta_text(theta.as_slice()) + "[controller]\nmodel = \"two-link-general\"\n";
    let by_theta = Scenario::from_toml(&text).unwrap();
    assert_eq!(by_theta.plant().general_theta(), theta);
    assert_eq!(by_theta.theta_hat0(), by_masses.theta_hat0());
    let mut a = sim::CsvRecorder::new(Vec::new(), 11, 1);
    let mut b = sim::CsvRecorder::new(Vec::new(), 11, 1);
    assert!(scenario::run(&by_masses, &mut a).is_ok());
    assert!(scenario::run(&by_theta, &mut b).is_ok());
    assert!(
        a.finish().unwrap() == b.finish().unwrap(),
        "every step record"
    );
    // Eight values for the general model, and a coupling √(θ2² + θ9²) no arm has.
    let e = problems(
        &(theta_text(&theta.as_slice()[..8]) + "[controller]\nmodel = \"two-link-general\"\n"),
    );
    assert!(e.contains("has 8 values") && e.contains("11"), "{e}");
    let mut bad = theta;
    bad[8] = 10.0 * theta[0];
    let e =
        problems(&(theta_text(bad.as_slice()) + "[controller]\nmodel = \"two-link-general\"\n"));
    assert!(e.contains("no physical arm") && e.contains("θ9"), "{e}");
    let e = problems(
        &(theta_text(&theta.as_slice()[..8]) + "[controller]\nmodel = \"two-link-coulomb\"\n"),
    );
    assert!(e.contains("two-link-coulomb"), "{e}");
}
