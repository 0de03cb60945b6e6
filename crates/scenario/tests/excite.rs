//! `excite`: the designed Fourier path starts at rest at y(0), passes the scenario's own
//! checks, conditions the regressor far better than the paper's single move, is the same
//! for the same seed, and is followed by the closed loop.

use scenario::excite::{ExciteOptions, excite, path_condition};
use scenario::{Scenario, ScenarioFile};
use trajectory::Path;

#[test]
fn the_excitation_beats_the_paper_path_and_is_followed() {
    let file = ScenarioFile::from_toml_with("", &[]).unwrap();
    let opts = ExciteOptions {
        duration: 20.0,
        candidates: 16,
        ..ExciteOptions::default()
    };
    let e = excite(&file, &opts).unwrap();
    eprintln!(
        "condition {:.1} (paper path {:.1}), peak V {:?}, peak q̇ {:?}",
        e.condition, e.paper_condition, e.peak_volts, e.peak_speed
    );
    assert!(e.condition.is_finite() && e.condition * 5.0 < e.paper_condition);
    assert!(e.peak_volts.iter().all(|v| *v <= 0.7 * 10.0 + 1e-6));
    let sc = Scenario::build(&e.file).unwrap();
    assert!(sc.tracking());
    assert!(sc.path_warnings().is_empty(), "{:?}", sc.path_warnings());
    let path = sc.path_spec().start(&sc.y0()).unwrap();
    let s0 = path.sample(0.0);
    assert!((s0.position - sc.y0()).norm() < 1e-9);
    assert!(
        s0.velocity.norm() < 1e-9 && s0.acceleration.norm() < 1e-9,
        "{s0:?}"
    );
    assert!((path_condition(&sc, &path, 20.0) - e.condition).abs() < 1e-9 * e.condition);
    // Deterministic.
    assert_eq!(excite(&file, &opts).unwrap().file, e.file);
    // Followed by the loop.
    let out = scenario::run(&sc, &mut ());
    assert!(out.is_ok(), "{:?}", out.summary.failure);
    assert!(
        out.summary.final_position_error.iter().all(|v| *v < 2.0),
        "{:?}",
        out.summary.final_position_error
    );
}

#[test]
fn bad_options_are_named() {
    let file = ScenarioFile::from_toml_with("", &[]).unwrap();
    for (opts, what) in [
        (
            ExciteOptions {
                duration: -1.0,
                ..Default::default()
            },
            "--duration",
        ),
        (
            ExciteOptions {
                harmonics: 1,
                ..Default::default()
            },
            "--harmonics",
        ),
        (
            ExciteOptions {
                period: Some(100.0),
                ..Default::default()
            },
            "--period",
        ),
    ] {
        let e = excite(&file, &opts).unwrap_err().to_string();
        assert!(e.contains(what), "{e}");
    }
}

#[test]
fn an_arm_that_cannot_hold_itself_at_y0_is_told_why() {
    let file = ScenarioFile::from_toml_with("[robot]\nm1 = 60.0\nm2 = 30.0\n", &[]).unwrap();
    let e = excite(&file, &ExciteOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("holding the arm against gravity at q(0) takes") && e.contains("70 % of V_max"),
        "{e}"
    );
}
