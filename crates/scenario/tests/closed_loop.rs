//! The closed loop driven on a virtual clock: convergence, determinism, recording,
//! gravity hold, divergence handling.

use scenario::*;
use sim::RunStatus;
use sim::*;

fn scenario(overrides: &[&str]) -> Scenario {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scenario::from_toml_with("", &o).unwrap()
}

#[test]
fn reference_task_meets_the_papers_claims() {
    let sc = scenario(&[]);
    let out = run(&sc, &mut ());
    assert!(out.is_ok(), "{:?}", out.error);
    let s = &out.summary;
    assert!(
        s.final_abs_error.iter().all(|e| *e < 1.0),
        "final error {:?}",
        s.final_abs_error
    );
    assert!(s.final_position_error.iter().all(|e| *e < 1.0));
    assert_eq!(s.saturated_fraction, 0.0);
    assert!(s.max_abs_volts.iter().all(|v| *v < 10.0));
    assert_eq!(s.steps, 10_000);
}

#[test]
fn runs_are_bit_identical_for_a_seed() {
    let sc = scenario(&["noise.pixel_sigma=0.5", "seed=42"]);
    let csv = |sc: &Scenario| {
        let mut rec = CsvRecorder::new(Vec::new(), 8, 1);
        assert!(run(sc, &mut rec).is_ok());
        rec.finish().unwrap()
    };
    let a = csv(&sc);
    assert_eq!(a, csv(&sc));
    // Another seed gives other noise.
    assert_ne!(a, csv(&scenario(&["noise.pixel_sigma=0.5", "seed=43"])));
}

#[test]
fn csv_columns_are_consistent() {
    let sc = scenario(&[]);
    let mut rec = CsvRecorder::new(Vec::new(), 8, 1);
    assert!(run(&sc, &mut rec).is_ok());
    let text = String::from_utf8(rec.finish().unwrap()).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    for name in [
        "t", "q1", "q2", "qd1", "qd2", "y1", "y2", "yd1", "yd2", "e1", "e2", "u1", "u2", "tau1",
        "tau2", "theta1", "theta8", "yt1", "yt2",
    ] {
        col(name);
    }
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 10_000);
    let (y1, yd1, e1, yt1, t) = (col("y1"), col("yd1"), col("e1"), col("yt1"), col("t"));
    let mut frames = 0;
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r[e1], r[y1] - r[yd1]);
        assert_eq!(r[t], k as f64 * 1e-3);
        // A new frame is the true projection at that instant; between frames y is held.
        if k == 0 || r[y1] != rows[k - 1][y1] {
            assert_eq!(r[y1], r[yt1], "at row {k}");
            frames += 1;
        }
        // u = K_a⁻¹ τ (no disturbance).
        assert!((r[col("tau1")] - 4.0 * r[col("u1")]).abs() < 1e-12);
    }
    // 33 Hz for 10 s: 330 frames (a few may repeat a pixel value exactly only at rest).
    assert!((300..=330).contains(&frames), "{frames} frames");
    // Decimation keeps every n-th row.
    let mut rec = CsvRecorder::new(Vec::new(), 8, 10);
    assert!(run(&sc, &mut rec).is_ok());
    assert_eq!(
        String::from_utf8(rec.finish().unwrap())
            .unwrap()
            .lines()
            .count(),
        1 + 1000
    );
}

#[test]
fn frames_arrive_on_their_own_clock() {
    let sc = scenario(&[]);
    let mut series = Series::new(1, 10_000);
    assert!(run(&sc, &mut series).is_ok());
    let frame_times: Vec<f64> = series
        .rows
        .iter()
        .filter(|r| r.new_frame)
        .map(|r| r.t)
        .collect();
    assert_eq!(frame_times.len(), 330);
    for (n, t) in frame_times.iter().enumerate() {
        // Frame n at the first control instant t_k ≥ n/33 − 1e-9.
        let due = n as f64 / 33.0;
        assert!(*t >= due - 1e-9 && *t < due + 1e-3, "frame {n} at {t}");
    }
    // The ideal camera has a frame at every instant.
    let ideal = scenario(&["camera.frame_rate=1000"]);
    let mut series = Series::new(1, 10_000);
    assert!(run(&ideal, &mut series).is_ok());
    assert!(series.rows.iter().all(|r| r.new_frame && r.y == r.y_true));
}

#[test]
fn latency_delays_frames() {
    let sc = scenario(&["rates.latency_frames=2"]);
    let mut series = Series::new(1, 10_000);
    assert!(run(&sc, &mut series).is_ok());
    let frames: Vec<&StepRecord> = series.rows.iter().filter(|r| r.new_frame).collect();
    // At frame n ≥ 2 the controller receives the projection captured at frame n − 2.
    for n in 2..frames.len() {
        assert_eq!(frames[n].y, frames[n - 2].y_true);
    }
}

#[test]
fn gravity_hold_with_true_parameters() {
    let theta = robot_model::PhysicalParams::default().base_parameters();
    let list = theta
        .iter()
        .map(|v| format!("{v:?}"))
        .collect::<Vec<_>>()
        .join(", ");
    let sc = scenario(&[
        &format!("task.theta_hat0=[{list}]"),
        "task.target_offset=[0, 0]",
    ]);
    let mut series = Series::new(1, 10_000);
    let out = run(&sc, &mut series);
    assert!(out.is_ok());
    let y0 = series.rows[0].y_true;
    let drift = series
        .rows
        .iter()
        .map(|r| (r.y_true[0] - y0[0]).abs().max((r.y_true[1] - y0[1]).abs()))
        .fold(0.0, f64::max);
    assert!(drift < 0.01, "the arm drifted {drift} px");
}

#[test]
fn virtual_clock_step_and_run_until() {
    let sc = scenario(&[]);
    let mut sim = sc.simulation().unwrap();
    assert_eq!(sim.time(), 0.0);
    let first = sim.step().unwrap();
    assert_eq!(first.t, 0.0);
    assert_eq!(sim.time(), 1e-3);
    let mut series = Series::new(1, 0);
    sim.run_until(1.0, &mut series).unwrap();
    assert_eq!(sim.steps_taken(), 1000);
    assert_eq!(series.rows.len(), 999);
    sim.run_until(100.0, &mut series).unwrap();
    assert!(sim.is_done());
    assert_eq!(sim.steps_taken(), 10_000);
    let e = sim.path().unwrap().as_quintic().unwrap().end() - sc.target();
    assert_eq!(e.norm(), 0.0);
}

#[test]
fn blow_up_stops_with_time_and_cause_and_keeps_the_record() {
    // A huge adaptation gain with no damping drives the arm to diverge.
    let sc = scenario(&[
        "gains.gamma=1e7",
        "gains.k_p=[1e-3, 1e-3]",
        "amplifier.v_max=1e9",
        "robot.d1=0",
        "robot.d2=0",
    ]);
    let mut series = Series::new(1, 10_000);
    let out = run(&sc, &mut series);
    let err = out.error.expect("expected a blow-up");
    let msg = err.to_string();
    assert!(msg.contains("at t = "), "{msg}");
    let RunError::Sim(e) = err else {
        panic!("{msg}")
    };
    assert!(e.time() > 0.0 && e.time() < 10.0);
    assert_eq!(out.summary.status, RunStatus::Failed);
    assert_eq!(out.summary.failure_time, Some(e.time()));
    assert_eq!(series.rows.len() as u64, out.summary.steps);
    assert!(out.summary.steps < 10_000);
}

#[test]
fn voltage_mode_and_baselines_run() {
    for kind in [
        &["controller.mode=voltage"][..],
        &["controller.kind=slotine-li"],
        &["controller.kind=fixed"],
        &["controller.kind=pd-gravity"],
    ] {
        let sc = scenario(kind);
        let out = run(&sc, &mut ());
        assert!(out.is_ok(), "{kind:?}: {:?}", out.error);
    }
}

/// Each baseline on the nominal task: where it reaches the target, and its documented
/// failure modes.
#[test]
fn baselines_reach_the_target_or_fail_as_documented() {
    let final_err = |o: &[&str]| {
        let out = run(&scenario(o), &mut ());
        assert!(out.is_ok(), "{o:?}: {:?}", out.error);
        let s = out.summary;
        (
            s.final_abs_error[0].max(s.final_abs_error[1]),
            s.max_abs_error[0].max(s.max_abs_error[1]),
            s.saturated_fraction,
        )
    };
    for kind in [
        &["controller.kind=slotine-li"][..],
        &["controller.kind=fixed"],
        &["controller.kind=fixed", "controller.theta_error=0.3"],
        &["controller.kind=fixed", "controller.theta_error=-0.3"],
        &["controller.kind=pd-gravity"],
    ] {
        let (fin, _, sat) = final_err(kind);
        assert!(
            fin < 1.0 && sat == 0.0,
            "{kind:?}: final {fin} px, saturated {sat}"
        );
    }
    // PD regulates toward a moving y_d without feedforward: it lags by many pixels …
    let (_, peak, _) = final_err(&["controller.kind=pd-gravity"]);
    assert!(peak > 10.0, "the PD lag should be large, was {peak} px");
    // … and, with no integral action, keeps a steady error under an unknown payload.
    let (fin, _, _) = final_err(&["controller.kind=pd-gravity", "robot.payload=1.0"]);
    assert!(
        fin > 1.0,
        "PD with an unknown 1 kg payload should keep an offset, got {fin} px"
    );
    // AMCA learns the payload.
    let (fin, _, sat) = final_err(&["robot.payload=1.0"]);
    assert!(fin < 1.0 && sat == 0.0);
    // Voltage mode: with K_p in volts equal to the torque-mode K_p/K_a it works; with the
    // paper's 7 V·… taken literally it is 4× stiffer and chatters into saturation.
    let (fin, _, sat) = final_err(&["controller.mode=voltage", "gains.k_p=[1.75, 2.8]"]);
    assert!(fin < 1.0 && sat == 0.0);
    let (_, _, sat) = final_err(&["controller.mode=voltage"]);
    assert!(sat > 0.5, "saturated {sat}");
    // ẏ from frame differences: fine at 1 kHz, unstable at 33 Hz.
    let (fin, _, _) = final_err(&[
        "controller.velocity=frame-difference",
        "camera.frame_rate=1000",
    ]);
    assert!(fin < 1.0);
    let (fin, _, _) = final_err(&["controller.velocity=frame-difference"]);
    assert!(fin > 10.0);
}

/// Feature prediction removes the voltage ripple of the 33 Hz camera.
#[test]
fn feature_prediction_removes_the_ripple() {
    let ripple = |o: &[&str]| {
        let mut s = Series::new(1, 10_000);
        assert!(run(&scenario(o), &mut s).is_ok());
        s.rows
            .windows(2)
            .map(|w| (w[1].u[0] - w[0].u[0]).abs())
            .sum::<f64>()
    };
    let plain = ripple(&[]);
    let predicted = ripple(&["controller.feature_prediction=true"]);
    assert!(predicted < 0.2 * plain, "ripple {predicted} vs {plain}");
    let out = run(
        &scenario(&[
            "controller.feature_prediction=true",
            "rates.latency_frames=2",
        ]),
        &mut (),
    );
    assert!(out.is_ok() && out.summary.final_abs_error.iter().all(|e| *e < 1.0));
}

/// The coupled integrator (plant and controller state by one RK4, the law re-evaluated at
/// every stage) is an option: it reaches the target, differs from the canonical loop, and
/// refuses the stateless PD.
#[test]
fn coupled_rk4_is_an_option_not_the_default() {
    let canonical = run(&scenario(&[]), &mut ());
    let coupled = run(&scenario(&["rates.integrator=coupled-rk4"]), &mut ());
    assert!(coupled.is_ok(), "{:?}", coupled.error);
    let (c, d) = (&coupled.summary, &canonical.summary);
    assert!(c.final_abs_error.iter().all(|e| *e < 1.0) && c.saturated_fraction == 0.0);
    assert_ne!(c.max_abs_volts, d.max_abs_volts);
    assert_ne!(c.final_theta_hat, d.final_theta_hat);
    assert!(
        Scenario::from_toml_with(
            "",
            &[
                "rates.integrator=coupled-rk4".into(),
                "controller.kind=pd-gravity".into()
            ]
        )
        .is_err()
    );
    // Through the law interface the coupled integrator advances the law's discrete state
    // (frame memory, the f_R history of feature prediction) once per control period, so
    // the options it once refused now run.
    for option in [
        "controller.feature_prediction=true",
        "controller.velocity=frame-difference",
    ] {
        let sc = scenario(&["rates.integrator=coupled-rk4", option]);
        assert!(run(&sc, &mut ()).is_ok(), "{option}");
    }
}

/// The two-link-coulomb arm model learns the plant's Coulomb friction: with F_c = 1 N·m
/// at both joints (unmodelled for the two-link model), the model that can represent it
/// ends closer to the target on axis 2 (measured: 0.09 against 0.49 px), without
/// saturating, and its F_c estimates are positive.
#[test]
fn coulomb_model_learns_the_plants_coulomb_friction() {
    let run_with = |model: &str| {
        let sc = scenario(&[
            "disturbance.coulomb=[1.0, 1.0]",
            &format!("controller.model={model}"),
        ]);
        run(&sc, &mut ()).summary
    };
    let (plain, coulomb) = (run_with("two-link"), run_with("two-link-coulomb"));
    assert!(plain.is_ok() && coulomb.is_ok());
    assert_eq!(coulomb.final_theta_hat.len(), 10);
    assert_eq!(coulomb.true_theta[8..], [1.0, 1.0]);
    assert!(coulomb.final_theta_hat[8] > 0.0 && coulomb.final_theta_hat[9] > 0.0);
    assert!(coulomb.saturated_fraction == 0.0);
    assert!(
        coulomb.final_abs_error[1] < 0.5 * plain.final_abs_error[1],
        "coulomb {:?} vs two-link {:?}",
        coulomb.final_abs_error,
        plain.final_abs_error
    );
    // No voltage form: refused with its path.
    let err = Scenario::from_toml_with(
        "",
        &[
            "controller.model=two-link-coulomb".into(),
            "controller.mode=voltage".into(),
        ],
    )
    .unwrap_err();
    assert!(err.to_string().contains("controller.model"), "{err}");
}

/// The kinematic IBVS baseline: with the nominal gravity model it reaches the target
/// (the velocity loop settles where q̇_d = 0, i.e. Δy = 0), an unmodelled payload leaves an
/// offset (ĝ is wrong and nothing adapts), and having no continuous state it cannot be
/// integrated with the plant.
#[test]
fn ibvs_baseline_reaches_the_target_and_lacks_adaptation() {
    let nominal = run(&scenario(&["controller.kind=ibvs"]), &mut ()).summary;
    assert!(nominal.claims_hold(), "{nominal:?}");
    let payload = run(
        &scenario(&["controller.kind=ibvs", "robot.payload=1.0"]),
        &mut (),
    )
    .summary;
    let amca = run(&scenario(&["robot.payload=1.0"]), &mut ()).summary;
    assert!(payload.is_ok());
    assert!(
        payload.final_abs_error[1] > 2.0 * amca.final_abs_error[1],
        "ibvs {:?} vs amca {:?}",
        payload.final_abs_error,
        amca.final_abs_error
    );
    let coupled = Scenario::from_toml_with(
        "",
        &[
            "controller.kind=ibvs".into(),
            "rates.integrator=coupled-rk4".into(),
        ],
    );
    assert!(
        coupled
            .unwrap_err()
            .to_string()
            .contains("rates.integrator")
    );
    let bad = Scenario::from_toml_with(
        "",
        &["controller.kind=ibvs".into(), "ibvs_gains.k_v[1]=-1".into()],
    );
    assert!(bad.unwrap_err().to_string().contains("ibvs_gains.k_v[1]"));
}
