//! Scenario loading: defaults, the committed files, validation, overrides, robustness.

use proptest::prelude::*;
use scenario::*;
use std::path::PathBuf;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn empty_file_is_the_reference_experiment_and_paper_toml_writes_it_out() {
    let empty = Scenario::from_toml("").unwrap();
    let paper = Scenario::load(&repo().join("scenarios/paper.toml"), &[]).unwrap();
    assert_eq!(empty.physical_params(), paper.physical_params());
    assert_eq!(empty.controller_config(), paper.controller_config());
    assert_eq!(empty.target(), paper.target());
    assert_eq!(empty.camera(), paper.camera());
    assert_eq!(
        DEFAULT_SCENARIO_TOML,
        std::fs::read_to_string(repo().join("scenarios/paper.toml")).unwrap()
    );
    // The spec's reference task.
    assert_eq!(empty.q0(), nalgebra::Vector2::new(0.5, 1.3));
    assert_eq!(
        empty.target() - empty.y0(),
        nalgebra::Vector2::new(-50.0, 80.0)
    );
    assert_eq!(empty.steps(), 10_000);
    assert_eq!(empty.theta_hat0(), vec![0.0; 8]);
    let ideal = Scenario::load(&repo().join("scenarios/ideal-camera.toml"), &[]).unwrap();
    assert_eq!(ideal.frame_rate(), 1000.0);
    assert_eq!(ideal.physical_params(), paper.physical_params());
}

#[test]
fn every_problem_is_reported_with_its_path() {
    let text = r#"
        [gains]
        k_p = [-1.0, 7.0]
        k = 0.0
        [rates]
        control_period = 0.01
        [camera]
        frame_rate = 200.0
        [task]
        q0 = [0.5, 0.0]
        duration = -1.0
        target = [5000.0, 10.0]
        [robot]
        m2 = nan
    "#;
    let err = Scenario::from_toml(text).unwrap_err();
    let ScenarioError::Invalid(issues) = &err else {
        panic!("expected Invalid, got {err}")
    };
    let paths: Vec<&str> = issues.iter().map(|i| i.path.as_str()).collect();
    for expected in [
        "gains.k_p[0]",
        "gains.k",
        "camera.frame_rate",
        "task.q0[1]",
        "task.duration",
        "task.target",
        "robot.m2",
    ] {
        assert!(
            paths.contains(&expected),
            "{expected} missing from {paths:?}"
        );
    }
    let msg = err.to_string();
    assert!(
        msg.contains("invalid values in the scenario")
            && msg.contains("gains.k_p[0]: -1: must be positive"),
        "{msg}"
    );
}

#[test]
fn unknown_keys_are_rejected_with_the_valid_names() {
    let err = Scenario::from_toml("[gains]\nkp = 3.0\n").unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, ScenarioError::Parse { .. }));
    assert!(
        msg.contains("unknown field `kp`") && msg.contains("k_p"),
        "{msg}"
    );
    let err = Scenario::from_toml("[gainz]\nk = 1.0\n").unwrap_err();
    assert!(err.to_string().contains("gains"), "{err}");
    // [robot] is PhysicalParams plus payload: both halves are checked.
    let err = Scenario::from_toml("[robot]\nm3 = 1.0\n")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("unknown field `m3`") && err.contains("`m2`") && err.contains("robot"),
        "{err}"
    );
    let err = Scenario::from_toml("[robot]\npayload = \"x\"\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("payload"), "{err}");
    let text = "[robot]\npayload = 1\nm2 = 3.5\n";
    let file = ScenarioFile::from_toml_with(text, &[]).unwrap();
    assert_eq!((file.robot.payload, file.robot.params.m2), (1.0, 3.5));
    assert_eq!(Scenario::from_toml(text).unwrap().payload(), 1.0);
}

#[test]
fn target_outside_reach_or_sensor() {
    // Inside the sensor but far beyond the 0.635 m reach.
    let err = Scenario::from_toml("[task]\ntarget = [1000.0, 900.0]\n").unwrap_err();
    assert!(err.to_string().contains("outside the arm's reach"), "{err}");
    let err = Scenario::from_toml("[task]\ntarget_offset = [-600.0, 0.0]\n").unwrap_err();
    assert!(err.to_string().contains("outside the sensor"), "{err}");
    let err = Scenario::from_toml("[task]\ntarget = [500.0, 400.0]\ntarget_offset = [1.0, 1.0]\n")
        .unwrap_err();
    assert!(err.to_string().contains("not both"), "{err}");
    let ok = Scenario::from_toml("[task]\ntarget = [500.0, 400.0]\n").unwrap();
    assert_eq!(ok.target(), nalgebra::Vector2::new(500.0, 400.0));
}

#[test]
fn overrides_set_any_value_by_path() {
    let sc = Scenario::from_toml_with(
        "",
        &[
            "gains.k_p[1]=9".into(),
            "controller.mode=voltage".into(),
            "camera.frame_rate=100".into(),
            "task.target_offset=[10, -10]".into(),
        ],
    )
    .unwrap();
    assert_eq!(sc.controller_config().gains.k_p, [7.0, 9.0]);
    assert_eq!(sc.n_theta(), robot_model::N_THETA_VOLTAGE);
    assert_eq!(sc.theta_hat0().len(), 11);
    assert_eq!(sc.frame_rate(), 100.0);
    assert_eq!(sc.target() - sc.y0(), nalgebra::Vector2::new(10.0, -10.0));
    for bad in ["gains.k_p[5]=1", "gains.k_p", "gains.k_p[0].x=1", "=3"] {
        assert!(
            Scenario::from_toml_with("", &[bad.to_string()]).is_err(),
            "{bad}"
        );
    }
    // An override is validated like the file.
    let err = Scenario::from_toml_with("", &["gains.gamma=-3".into()]).unwrap_err();
    assert!(err.to_string().contains("gains.gamma"), "{err}");
    let err = Scenario::from_toml_with("", &["gains.nonsense=1".into()]).unwrap_err();
    assert!(err.to_string().contains("nonsense"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Arbitrary text never panics the loader.
    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
        let _ = Scenario::from_toml(&text);
    }

    /// TOML-shaped text with arbitrary keys and numbers never panics the loader.
    #[test]
    fn arbitrary_values_in_valid_keys_never_panic(
        section in prop::sample::select(vec!["gains", "robot", "camera", "task", "rates", "noise", "amplifier", "disturbance", "calibration", "limits", "record", "controller", "pd_gains"]),
        key in prop::sample::select(vec!["k", "k_p", "gamma", "l1", "m2", "alpha", "z", "frame_rate", "q0", "t_f", "duration", "control_period", "plant_substeps", "latency_frames", "pixel_sigma", "v_max", "k_a", "coulomb", "phi_error", "max_joint_speed", "decimation", "mode", "target", "theta_hat0"]),
        value in prop_oneof![
            any::<f64>().prop_map(|v| format!("{v:?}")),
            any::<i64>().prop_map(|v| v.to_string()),
            (any::<f64>(), any::<f64>()).prop_map(|(a, b)| format!("[{a:?}, {b:?}]")),
            Just("nan".to_string()), Just("inf".to_string()), Just("-inf".to_string()),
            Just("\"voltage\"".to_string()), Just("[]".to_string()), Just("true".to_string()),
        ],
    ) {
        let text = format!("[{section}]\n{key} = {value}\n");
        if let Ok(sc) = Scenario::from_toml(&text) {
            // A scenario that validates must also simulate without panicking (briefly).
            let mut sim = sc.simulation().unwrap();
            let _ = sim.run_until(0.01, &mut ());
        }
    }
}

#[test]
fn bad_runtime_values_name_their_field_all_at_once() {
    for (text, field) in [
        ("[runtime]\nmax_slew = 0.0", "runtime.max_slew"),
        (
            "[runtime]\nq_min = [1.0, 0.0]\nq_max = [0.0, 1.0]",
            "runtime.q_min[0]",
        ),
        ("[runtime]\npriority = 0", "runtime.priority"),
        (
            "[runtime]\nhardware_timeout_periods = 0",
            "runtime.hardware_timeout_periods",
        ),
    ] {
        let e = Scenario::from_toml(text).expect_err(text).to_string();
        assert!(e.contains(field), "{e}");
    }
    let e = Scenario::from_toml("[runtime]\nbogus = 1")
        .expect_err("unknown key")
        .to_string();
    assert!(e.contains("bogus"), "{e}");
    // Every problem at once, with the rest of the scenario's.
    let err = Scenario::from_toml(
        "[runtime]\npriority = 0\nspin_us = 20000\n[gains]\nk_p = [-1.0, 1.0]\n",
    )
    .unwrap_err();
    let ScenarioError::Invalid(issues) = &err else {
        panic!("{err}")
    };
    let paths: Vec<&str> = issues.iter().map(|i| i.path.as_str()).collect();
    for p in ["runtime.priority", "runtime.spin_us", "gains.k_p[0]"] {
        assert!(paths.contains(&p), "{p} missing from {paths:?}");
    }
}

#[test]
fn runtime_is_a_section_like_the_others() {
    // Settable by --set, and written back into the resolved file.
    let (file, sc) = (
        ScenarioFile::from_toml_with("", &["runtime.max_slew=500".into()]).unwrap(),
        Scenario::from_toml_with("", &["runtime.max_slew=500".into()]).unwrap(),
    );
    assert_eq!(sc.runtime().max_slew, 500.0);
    assert_eq!(sc.runtime().hardware_timeout_periods, 5);
    let text = scenario::resolved::to_commented_toml(&file);
    assert!(text.contains("max_slew = 500.0"), "{text}");
    assert_eq!(ScenarioFile::from_toml_with(&text, &[]).unwrap(), file);
    // A simulation ignores it: the run is the same.
    let a = run(
        &Scenario::from_toml("task.duration = 0.2").unwrap(),
        &mut (),
    )
    .summary;
    let b = run(
        &Scenario::from_toml("task.duration = 0.2\n[runtime]\nstop_joint_speed = 1e-3").unwrap(),
        &mut (),
    )
    .summary;
    assert_eq!(a.final_abs_error, b.final_abs_error);
}
