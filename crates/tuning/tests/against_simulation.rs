//! ρ_h against the simulator: the discrete closed loop linearised numerically by finite
//! differences of one simulated control period, and the stability boundary.
//!
//! The set-up isolates the s_r loop of spec §6: the Slotine–Li configuration (no s_d, no σ),
//! θ̂ = θ (gravity and the feedforward compensated exactly), Γ ≈ 0, a frame at every control
//! instant, the arm at rest at q(0) with the target at y(q(0)). A velocity perturbation δq̇
//! then gives s = α R J δq̇, q̇_r = 0, q̈_r = −Λ_y δq̇, and one control period maps
//!
//!     δq̇(h) ≈ (I − h H⁻¹ K_DP − h Λ_y) δq̇(0)
//!
//! up to O(h²) terms (D acts continuously in the plant while the K_p term is held).

use nalgebra::{Matrix2, Vector2};
use tuning::{Design, Output, eigenvalues_2x2, rho_h_at};

/// The scenario text of the isolated s_r loop for `d` (paper camera, task at rest).
fn scenario_text(
    d: &Design,
    mode: &str,
    theta_hat0: &[f64],
    k_p: [f64; 2],
    duration: f64,
) -> String {
    let y = d.y0;
    format!(
        r#"
[controller]
kind = "slotine-li"
mode = "{mode}"
[gains]
gamma = 1e-12
k_p = [{}, {}]
[camera]
frame_rate = 1000.0
[task]
theta_hat0 = {theta_hat0:?}
target = [{}, {}]
duration = {duration}
"#,
        k_p[0], k_p[1], y[0], y[1]
    )
}

fn qd_after_one_period(text: &str, qd0: Vector2<f64>) -> Vector2<f64> {
    let sc =
        scenario::Scenario::from_toml_with(text, &[format!("task.qd0=[{}, {}]", qd0[0], qd0[1])])
            .unwrap();
    let mut series = sim::Series::new(1, 4);
    let outcome = scenario::run(&sc, &mut series);
    assert!(outcome.is_ok(), "{:?}", outcome.error);
    let r = &series.rows[1];
    Vector2::new(r.qd[0], r.qd[1])
}

/// ∂q̇(h)/∂q̇(0) by central differences (the map is affine in δq̇ up to O(δ²)).
fn one_period_jacobian(text: &str) -> Matrix2<f64> {
    let delta = 1e-4;
    let mut j = Matrix2::zeros();
    for c in 0..2 {
        let mut e = Vector2::zeros();
        e[c] = delta;
        let col = (qd_after_one_period(text, e) - qd_after_one_period(text, -e)) / (2.0 * delta);
        j.set_column(c, &col);
    }
    j
}

/// ρ_h read off the simulated map: 1 − (most negative eigenvalue) − h Λ_y.
fn simulated_rho(text: &str, h: f64, lambda: f64) -> f64 {
    let [(a, _), (b, _)] = eigenvalues_2x2(&one_period_jacobian(text));
    1.0 - a.min(b) - h * lambda
}

#[test]
fn rho_h_matches_the_simulated_control_period_torque_mode() {
    for (scale, k_p) in [(1.0, 7.0), (0.5, 3.0), (1.0, 4.0)] {
        let mut d = Design::paper();
        d.theta *= scale;
        d.gains.k_p = [k_p; 2];
        let theta = d.theta.as_slice().to_vec();
        let text = scenario_text(&d, "torque", &theta, d.gains.k_p, 0.002);
        let text = if scale == 1.0 {
            text
        } else {
            text + &format!(
                "[robot]\nm1 = {}\nm2 = {}\ni1 = {}\ni2 = {}\njm1 = {}\njm2 = {}\nd1 = {}\nd2 = {}\n",
                5.0 * scale,
                3.2 * scale,
                0.045 * scale,
                0.035 * scale,
                0.3 * scale,
                0.15 * scale,
                1.8 * scale,
                1.2 * scale
            )
        };
        let (predicted, _) = rho_h_at(&d, &d.q0);
        let simulated = simulated_rho(&text, d.period, 5.0);
        eprintln!(
            "torque, θ × {scale}, K_p = {k_p}: ρ_h predicted {predicted:.4}, simulated {simulated:.4}"
        );
        // O(h²) terms (D acts continuously, the K_p term is held): measured ≤ 0.003.
        assert!(
            (predicted - simulated).abs() < 0.006,
            "scale {scale}, K_p {k_p}: predicted {predicted}, simulated {simulated}"
        );
    }
}

#[test]
fn rho_h_matches_the_simulated_control_period_voltage_mode() {
    let mut d = Design::paper();
    d.output = Output::Voltage;
    d.gains.k_p = [1.5, 2.0];
    let theta_v = robot_model::voltage_parameters(&d.theta, &Vector2::from(d.k_a));
    let text = scenario_text(&d, "voltage", theta_v.as_slice(), d.gains.k_p, 0.002);
    let (predicted, _) = rho_h_at(&d, &d.q0);
    let simulated = simulated_rho(&text, d.period, 5.0);
    eprintln!("voltage: ρ_h predicted {predicted:.4}, simulated {simulated:.4}");
    assert!(
        (predicted - simulated).abs() < 0.006,
        "predicted {predicted}, simulated {simulated}"
    );
}

/// Runs the isolated loop for 0.3 s from a small velocity error; whether it diverged.
fn diverges(k_p: f64) -> bool {
    let d = Design::paper();
    let theta = d.theta.as_slice().to_vec();
    let text = scenario_text(&d, "torque", &theta, [k_p; 2], 0.3);
    let sc = scenario::Scenario::from_toml_with(&text, &["task.qd0=[0.01, -0.01]".into()]).unwrap();
    let mut series = sim::Series::new(1, 400);
    let outcome = scenario::run(&sc, &mut series);
    if !outcome.is_ok() {
        return true;
    }
    let last = series.rows.last().unwrap();
    Vector2::new(last.qd[0], last.qd[1]).norm() > 0.01
}

#[test]
fn the_stability_boundary_is_where_rho_h_says() {
    // K_p putting the worst mode at ρ_h − hΛ_y = 1.9 and 2.1 (ρ_h is affine in K_p).
    let d = Design::paper();
    let rho = |k: f64| {
        let mut x = d;
        x.gains.k_p = [k; 2];
        rho_h_at(&x, &d.q0).0
    };
    let (r0, r7) = (rho(0.0), rho(7.0));
    let k_at = |target: f64| 7.0 * (target + 0.005 - r0) / (r7 - r0);
    assert!(!diverges(k_at(1.9)), "ρ_h = 1.9 must decay");
    assert!(diverges(k_at(2.1)), "ρ_h = 2.1 must grow");
}

#[test]
fn rho_v_predicts_the_paper_runs_peak_voltage_and_the_residual_bounds_its_final_error() {
    let d = Design::paper();
    let m = tuning::margins(&d).unwrap();
    let outcome = scenario::run(&scenario::Scenario::from_toml("").unwrap(), &mut ());
    let s = &outcome.summary;
    // Joint 2 (the worst joint of ρ_v): the frame kick plus the path's voltage, 7.71 V
    // predicted, 7.70 V simulated.
    let predicted_2 = m.rho_v.value * d.v_max;
    assert!(
        (predicted_2 - s.max_abs_volts[1]).abs() < 0.1,
        "{predicted_2} vs {:?}",
        s.max_abs_volts
    );
    // Joint 1 is underestimated (4.8 V predicted, 8.0 V simulated): the kick's response
    // through the coupled, ringing s_r loop is not in the first-step model (docs/tuning.md).
    assert!(m.path_volts[0] + m.kick_volts[0] < s.max_abs_volts[0]);
    // With an ideal camera (a frame every step) the kick vanishes: the peak is the path's.
    let ideal = scenario::run(
        &scenario::Scenario::from_toml_with("", &["camera.frame_rate=1000".into()]).unwrap(),
        &mut (),
    );
    let v = ideal.summary.max_abs_volts;
    for (i, (v, p)) in v.iter().zip(m.path_volts).enumerate() {
        assert!(*v < p + 0.5, "{i}: {v} vs {p}");
    }
    // The quasi-static residual sag is an upper bound (the σ term also integrates it away).
    let final_distance = s.verdict.measured(sim::Criterion::Reached);
    assert!(
        final_distance <= m.residual,
        "{final_distance} vs {}",
        m.residual
    );
    assert!(
        final_distance > 0.25 * m.residual,
        "{final_distance} vs {}",
        m.residual
    );
}
