//! `[task] path`: every kind runs from a scenario and tracks its path; bad paths are
//! refused before the run with every problem named at its key (and a file's at its row).

use scenario::{Scenario, ScenarioError};

fn run(sc: &Scenario) -> sim::Summary {
    let outcome = scenario::run(sc, &mut ());
    assert!(outcome.is_ok(), "{:?}", outcome.summary.failure);
    outcome.summary
}

fn problems(text: &str) -> Vec<String> {
    match Scenario::from_toml(text) {
        Err(ScenarioError::Invalid(issues)) => issues.iter().map(|i| i.to_string()).collect(),
        Err(e) => vec![e.to_string()],
        Ok(_) => Vec::new(),
    }
}

#[test]
fn the_default_path_is_the_quintic() {
    let sc = Scenario::from_toml("").unwrap();
    assert_eq!(sc.path_kind(), scenario::task_path::PathKind::Quintic);
    assert!(!sc.tracking());
    assert_eq!(sc.t_f(), 3.0);
    assert!(sc.path_warnings().is_empty(), "{:?}", sc.path_warnings());
}

#[test]
fn waypoints_are_followed_and_end_at_the_last_point() {
    let y0 = Scenario::from_toml("").unwrap().y0();
    let text = format!(
        "[task]\npath = \"waypoints\"\nduration = 8.0\nwaypoints = [[2.0, {}, {}], [4.0, {}, {}]]\n",
        y0[0] - 40.0,
        y0[1] + 30.0,
        y0[0] - 10.0,
        y0[1] + 70.0
    );
    let sc = Scenario::from_toml(&text).unwrap();
    assert!(sc.tracking());
    assert_eq!(sc.t_f(), 4.0);
    assert_eq!(
        sc.target(),
        nalgebra::Vector2::new(y0[0] - 10.0, y0[1] + 70.0)
    );
    let s = run(&sc);
    assert!(
        s.final_position_error.iter().all(|e| *e < 1.0),
        "{:?}",
        s.final_position_error
    );
    assert!(s.verdict.check(sim::Criterion::Overshoot).is_none());
    assert!(s.verdict.pass, "{:?}", s.verdict.warnings);
}

#[test]
fn an_anchored_fourier_path_starts_at_y0_and_is_tracked() {
    let text = "[task]\npath = \"fourier\"\nduration = 10.0\n[task.fourier]\nomega = 1.2566\nsin = [[20.0, 0.0], [0.0, 8.0]]\ncos = [[0.0, 15.0], [5.0, 0.0]]\n";
    let sc = Scenario::from_toml(text).unwrap();
    assert!((sc.t_f() - 2.0 * std::f64::consts::PI / 1.2566).abs() < 1e-12);
    let s = run(&sc);
    // Adaptive tracking of a moving reference: a few px at most after the transient.
    assert!(
        s.max_abs_error_after_tf.iter().all(|e| *e < 3.0),
        "{:?}",
        s.max_abs_error_after_tf
    );
    assert!(
        s.final_position_error.iter().all(|e| *e < 3.0),
        "{:?}",
        s.final_position_error
    );
}

#[test]
fn a_path_file_is_read_relative_to_its_scenario_and_followed() {
    let dir = std::env::temp_dir().join(format!("amca-scenario-paths-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let y0 = Scenario::from_toml("").unwrap().y0();
    let mut csv = String::from("t,y1,y2\n");
    for k in 0..=300 {
        let t = k as f64 * 0.02;
        let a = (t / 6.0 * std::f64::consts::PI).sin().powi(2);
        csv += &format!("{t},{},{}\n", y0[0] - 30.0 * a, y0[1] + 40.0 * a);
    }
    std::fs::write(dir.join("path.csv"), csv).unwrap();
    std::fs::write(
        dir.join("s.toml"),
        "[task]\npath = \"file\"\nfile = \"path.csv\"\nduration = 7.0\n",
    )
    .unwrap();
    let (file, sc) = Scenario::load_file(&dir.join("s.toml"), &[]).unwrap();
    // The resolved file names the path file absolutely.
    assert!(std::path::Path::new(file.task.file.as_deref().unwrap()).is_absolute());
    assert_eq!(sc.t_f(), 6.0);
    let s = run(&sc);
    assert!(
        s.final_position_error.iter().all(|e| *e < 1.0),
        "{:?}",
        s.final_position_error
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_problem_of_a_path_file_is_named_with_its_row() {
    let inside =
        |y: &nalgebra::Vector2<f64>| y[0] >= 0.0 && y[0] <= 1024.0 && y[1] >= 0.0 && y[1] <= 768.0;
    let text = "t,y1,y2\n0,500,400\n0.1,501,400\n0.05,502,400\n0.2,501,nan\n0.3,,400\n0.4,2000,400\n9.0,500,400\n9.1,500,400\n";
    let p = scenario::task_path::parse_path_csv(text, &inside).unwrap_err();
    let all = p.join("\n");
    assert!(
        all.contains("row 3 (line 4): t = 0.05 s is not after"),
        "{all}"
    );
    assert!(
        all.contains("row 4 (line 5): y2 = `nan` is not a finite number"),
        "{all}"
    );
    assert!(all.contains("row 5 (line 6): y1 is missing"), "{all}");
    assert!(
        all.contains("row 6 (line 7): (2000, 400) px is outside the sensor"),
        "{all}"
    );
    assert!(all.contains("row 7 (line 8): a gap of"), "{all}");
    assert!(
        scenario::task_path::parse_path_csv("a,b,c\n1,2,3\n", &inside).unwrap_err()[0]
            .contains("header")
    );
    assert!(scenario::task_path::parse_path_csv("", &inside).is_err());
    // A missing file is an error with its name, not a panic.
    let e = problems("[task]\npath = \"file\"\nfile = \"/nonexistent/amca-path.csv\"\n").join("\n");
    assert!(
        e.contains("task.file") && e.contains("amca-path.csv"),
        "{e}"
    );
}

#[test]
fn path_fields_are_checked_where_they_are_written() {
    let e = problems("[task]\nwaypoints = [[1.0, 500.0, 400.0]]\n").join("\n");
    assert!(
        e.contains("task.waypoints") && e.contains("path = \"waypoints\""),
        "{e}"
    );
    let e = problems(
        "[task]\npath = \"waypoints\"\nwaypoints = [[0.0, 500.0, 400.0], [1.0, 5000.0, 400.0]]\n",
    )
    .join("\n");
    assert!(
        e.contains("task.waypoints[0]") && e.contains("after 0 s"),
        "{e}"
    );
    assert!(
        e.contains("task.waypoints[1]") && e.contains("outside the sensor"),
        "{e}"
    );
    let e = problems("[task]\npath = \"fourier\"\n").join("\n");
    assert!(e.contains("task.fourier") && e.contains("required"), "{e}");
    let e = problems(
        "[task]\npath = \"fourier\"\n[task.fourier]\nomega = -1.0\nsin = [[1.0, 0.0]]\ncos = []\n",
    )
    .join("\n");
    assert!(
        e.contains("task.fourier.omega") && e.contains("task.fourier.cos"),
        "{e}"
    );
}

#[test]
fn a_path_the_arm_cannot_follow_is_refused_before_the_run() {
    // Off the sensor.
    let e = problems("[task]\npath = \"fourier\"\n[task.fourier]\nomega = 1.0\nsin = [[900.0, 0.0]]\ncos = [[0.0, 0.0]]\n").join("\n");
    assert!(
        e.contains("task.path") && e.contains("outside the sensor"),
        "{e}"
    );
    // Too fast for limits.max_joint_speed.
    let e = problems("[limits]\nmax_joint_speed = 0.3\n[task]\npath = \"fourier\"\n[task.fourier]\nomega = 6.0\nsin = [[30.0, 0.0]]\ncos = [[0.0, 0.0]]\n").join("\n");
    assert!(
        e.contains("task.path") && e.contains("max_joint_speed"),
        "{e}"
    );
    // Faster than the amplifier allows: a warning, the run still allowed.
    let sc = Scenario::from_toml("[amplifier]\nv_max = 0.5\n[task]\npath = \"fourier\"\n[task.fourier]\nomega = 1.0\nsin = [[30.0, 0.0]]\ncos = [[0.0, 0.0]]\n").unwrap();
    let w = sc.path_warnings().join("\n");
    assert!(w.contains("v_max"), "{w}");
}
