//! `amca identify` end to end: θ from the run.csv `amca run` writes, against the scenario's
//! true θ; the voltage form; other column names; a held-out log; bad logs (exit 2).

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

mod common;
use common::{amca, scenario, stderr};

fn tmp(name: &str) -> PathBuf {
    common::tmp(&format!("identify-{name}"))
}

/// A scenario's run.csv, run once for every test here.
fn run_log(name: &str, cell: &'static OnceLock<PathBuf>) -> &'static Path {
    cell.get_or_init(|| {
        let d = tmp(name);
        let out = d.join("run");
        let o = amca(&["run", &scenario(name), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        out.join("run.csv")
    })
}

fn paper_log() -> &'static Path {
    static LOG: OnceLock<PathBuf> = OnceLock::new();
    run_log("paper.toml", &LOG)
}

fn ideal_log() -> &'static Path {
    static LOG: OnceLock<PathBuf> = OnceLock::new();
    run_log("ideal-camera.toml", &LOG)
}

/// `src` with only t, q, u, renamed as another tool would write them.
fn renamed(src: &Path, dst: &Path) {
    let text = std::fs::read_to_string(src).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let keep = [at("t"), at("q1"), at("q2"), at("u1"), at("u2")];
    let mut out = String::from("time,a1,a2,volts1,volts2\n");
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        out += &keep.map(|i| f[i]).join(",");
        out.push('\n');
    }
    std::fs::write(dst, out).unwrap();
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn the_paper_run_gives_its_arm_back_in_both_forms() {
    let truth = scenario::Scenario::load(Path::new(&scenario("paper.toml")), &[]).unwrap();
    let theta = truth.theta();
    let log = paper_log().to_str().unwrap();
    let j = json(&amca(&["identify", log, "--json"]));
    assert_eq!(j["form"], "torque");
    assert_eq!(j["parameters"][4]["name"], "θ5");
    for k in 0..8 {
        let got = j["theta"][k].as_f64().unwrap();
        let rel = (got - theta[k]).abs() / theta[k].abs();
        assert!(rel < 0.01, "θ{} = {got} against {}", k + 1, theta[k]);
    }
    assert!(j["condition_number"].as_f64().unwrap() < 1e3);
    assert!(j["inconsistencies"].as_array().unwrap().is_empty());
    // The adaptive estimate at the end of the run is reported beside it.
    assert_eq!(j["theta_hat_end"].as_array().unwrap().len(), 8);
    // Voltage form: θ/k_ai, and k_a2/k_a1 from the shared parameters. One quintic move
    // separates row 2's θ3 and θ4 (columns a1 + a2 and a2) less well: 2.4 % on θ3/k_a2
    // here (a minute of multisine: within 1 %, crates/identify/tests/recovers.rs).
    let v = json(&amca(&["identify", log, "--form", "voltage", "--json"]));
    let k_a = truth.k_a();
    for r in v["gain_ratio_k_a2_over_k_a1"].as_array().unwrap() {
        let r = r.as_f64().unwrap();
        assert!((r - k_a[1] / k_a[0]).abs() < 0.05 * k_a[1] / k_a[0], "{r}");
    }
    assert!((v["theta"][0].as_f64().unwrap() - theta[0] / k_a[0]).abs() < 0.01 * theta[0] / k_a[0]);
    // The text table names each parameter with its standard deviation.
    let o = amca(&["identify", log]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(t.contains("θ8") && t.contains("condition number"), "{t}");
    assert!(t.contains("refinement       instrumental variables"), "{t}");
    assert!(t.contains("least squares"), "{t}");
}

/// `--refine`: iv by default, with the LS estimate beside it; none is that LS estimate; oe
/// runs; bad refinement options exit 2 naming the option.
#[test]
fn the_refinement_is_chosen_reported_and_checked() {
    let truth = scenario::Scenario::load(Path::new(&scenario("paper.toml")), &[]).unwrap();
    let theta = truth.theta();
    let log = paper_log().to_str().unwrap();
    let iv = json(&amca(&["identify", log, "--json"]));
    assert_eq!(iv["refine"], "iv");
    let r = &iv["refinement"];
    assert_eq!(r["method"], "iv");
    assert!(r["iterations"].as_u64().unwrap() >= 1, "{r}");
    assert_eq!(r["converged"], true, "{r}");
    assert!((r["horizon_s"].as_f64().unwrap() - 0.2).abs() < 1e-9, "{r}");
    let ls = json(&amca(&["identify", log, "--refine", "none", "--json"]));
    assert_eq!(ls["refine"], "none");
    assert!(ls["refinement"].is_null());
    assert_eq!(
        r["theta_ls"], ls["theta"],
        "the LS estimate beside the refined one"
    );
    assert_eq!(r["theta_ls_std"], ls["theta_std"]);
    // On the paper's run (quantised encoders: none here, so LS is close already) the
    // refined θ stays within 1 % too, and so does output error.
    let oe = json(&amca(&[
        "identify",
        log,
        "--refine",
        "oe",
        "--horizon",
        "0.25",
        "--json",
    ]));
    assert_eq!(oe["refinement"]["method"], "oe");
    for got in [&iv, &oe] {
        for k in 0..8 {
            let v = got["theta"][k].as_f64().unwrap();
            assert!(
                (v - theta[k]).abs() < 0.01 * theta[k].abs(),
                "θ{}: {v}",
                k + 1
            );
        }
    }
    for (args, what) in [
        (vec!["--horizon", "0"], "--horizon 0"),
        (vec!["--horizon", "0.002"], "at least 5"),
        (vec!["--max-iterations", "0"], "--max-iterations 0"),
        (vec!["--refine", "ls"], "invalid value 'ls'"),
    ] {
        let mut a = vec!["identify", log];
        a.extend(args);
        let o = amca(&a);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(what), "{}", stderr(&o));
    }
}

#[test]
fn other_column_names_and_a_held_out_log() {
    let d = tmp("columns");
    let other = d.join("other.csv");
    let held_out = d.join("held-out.csv");
    renamed(paper_log(), &other);
    renamed(ideal_log(), &held_out);
    let o = amca(&["identify", other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no column `t`, `q1`, `q2`, `u1`, `u2`"),
        "{}",
        stderr(&o)
    );
    let j = json(&amca(&[
        "identify",
        other.to_str().unwrap(),
        "--columns",
        "t=time,q1=a1,q2=a2,u1=volts1,u2=volts2",
        "--validate",
        held_out.to_str().unwrap(),
        "--json",
    ]));
    assert!(j["theta_hat_end"].is_null());
    let r2 = &j["validation"][0]["r2"];
    assert!(
        r2[0].as_f64().unwrap() > 0.99 && r2[1].as_f64().unwrap() > 0.99,
        "{j}"
    );
}

#[test]
fn bad_logs_exit_2_naming_the_row_or_column() {
    let d = tmp("bad");
    let f = d.join("log.csv");
    let mut text = String::from("t,q1,q2,u1,u2\n");
    for k in 0..300 {
        let t = if k == 100 { 0.05 } else { k as f64 * 1e-3 };
        text += &format!("{t},0.1,0.2,0,0\n");
    }
    std::fs::write(&f, &text).unwrap();
    let o = amca(&["identify", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("row 102, column `t`: t = 0.05 goes back"),
        "{}",
        stderr(&o)
    );
    // A log where nothing moves determines nothing, and says which parameters.
    let still: String = std::iter::once("t,q1,q2,u1,u2\n".to_string())
        .chain((0..3000).map(|k| format!("{},0.5,1.3,1,1\n", k as f64 * 1e-3)))
        .collect();
    std::fs::write(&f, still).unwrap();
    let o = amca(&["identify", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("the logs do not determine θ1"),
        "{}",
        stderr(&o)
    );
    let o = amca(&["identify", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is a directory"), "{}", stderr(&o));
}

/// `amca calibrate`: the camera of a run with 0.1 px pixel noise, encoders of 2¹⁸ counts
/// per turn and a 2-frame latency, against the scenario's true camera (issue #22's
/// targets: α_λ within 0.05 %, φ within 0.02°, O_C within 0.5 mm); --out writes a
/// scenario whose camera is the calibrated one.
#[test]
fn calibrate_finds_the_camera_of_a_noisy_late_run() {
    let d = tmp("calibrate");
    let out = d.join("run");
    let set = [
        "noise.pixel_sigma=0.1",
        "noise.encoder_resolution=2.396844e-5",
        "rates.latency_frames=2",
        "task.duration=20",
    ];
    let mut args = vec!["run", &*Box::leak(scenario("paper.toml").into_boxed_str())];
    for s in &set {
        args.extend(["--set", s]);
    }
    args.extend(["--out", out.to_str().unwrap()]);
    let o = amca(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let scen = out.join("scenario.toml");
    let log = out.join("run.csv");
    let j = json(&amca(&[
        "calibrate",
        log.to_str().unwrap(),
        "--scenario",
        scen.to_str().unwrap(),
        "--json",
    ]));
    let truth = scenario::Scenario::load(&scen, &[]).unwrap();
    let cam = truth.camera();
    let al = cam.scaling.alpha_lambda;
    let got = j["alpha_lambda"].as_f64().unwrap();
    assert!((got - al).abs() < 0.0005 * al, "α_λ {got} against {al}");
    assert!(
        j["phi"].as_f64().unwrap().abs() < 0.02f64.to_radians(),
        "{j}"
    );
    for i in 0..2 {
        let o = j["optical_center"][i].as_f64().unwrap();
        assert!((o - cam.optical_center[i]).abs() < 5e-4, "{j}");
    }
    assert!(j["residual_rms_px"][0].as_f64().unwrap() < 0.2, "{j}");
    assert!(j["k1"].is_null(), "{j}");
    // --distortion on a camera without any: k1 within a few standard deviations of 0 and the
    // camera as without it.
    let dist = json(&amca(&[
        "calibrate",
        log.to_str().unwrap(),
        "--scenario",
        scen.to_str().unwrap(),
        "--distortion",
        "--json",
    ]));
    let (k1, k1_std) = (
        dist["k1"].as_f64().unwrap(),
        dist["std"]["k1"].as_f64().unwrap(),
    );
    assert!(k1.abs() < 5.0 * k1_std && k1_std > 0.0, "{dist}");
    let got_d = dist["alpha_lambda"].as_f64().unwrap();
    assert!((got_d - got).abs() < 2e-4 * got, "{got_d} against {got}");
    // Without the latency the pairs are wrong and the residual says so.
    let calibrated = d.join("calibrated.toml");
    let o = amca(&[
        "calibrate",
        log.to_str().unwrap(),
        "--scenario",
        scen.to_str().unwrap(),
        "--out",
        calibrated.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let again = scenario::Scenario::load(&calibrated, &[]).unwrap();
    let al2 = again.camera().scaling.alpha_lambda;
    assert!((al2 - got).abs() < 1e-9 * got, "{al2} {got}");
    // A log without the frame column is named.
    let bare = d.join("bare.csv");
    std::fs::write(&bare, "t,q1,q2,y1,y2\n0,0,0,0,0\n").unwrap();
    let o = amca(&[
        "calibrate",
        bare.to_str().unwrap(),
        "--scenario",
        scen.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no column `frame`"), "{}", stderr(&o));
}

/// `--out`: a scenario whose `[robot]` is the identified θ, that `check` and `tune`'s
/// margins accept and that runs; the voltage form and another arm model are refused.
#[test]
fn out_writes_the_identified_arm_as_a_scenario() {
    let d = tmp("out");
    let log = paper_log().to_str().unwrap();
    let out = d.join("identified.toml");
    let o = amca(&[
        "identify",
        log,
        "--scenario",
        &scenario("paper.toml"),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let j = json(&o);
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.starts_with("# [robot] identified by `amca identify` from "),
        "{text}"
    );
    let sc = scenario::Scenario::load(&out, &[]).unwrap();
    assert!(sc.physical_params().is_none(), "the arm is given by θ");
    for k in 0..8 {
        assert_eq!(sc.theta()[k], j["theta"][k].as_f64().unwrap(), "θ{}", k + 1);
    }
    let o = amca(&["check", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = amca(&[
        "run",
        out.to_str().unwrap(),
        "--out",
        d.join("run").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = amca(&[
        "identify",
        log,
        "--form",
        "voltage",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--out needs --form torque"),
        "{}",
        stderr(&o)
    );
    let general = d.join("general.toml");
    std::fs::write(&general, "[controller]\nmodel = \"two-link-general\"\n").unwrap();
    let o = amca(&[
        "identify",
        log,
        "--scenario",
        general.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("two-link-general"), "{}", stderr(&o));
}

/// `--friction`: viscous by default (the JSON says so, θ of 8); coulomb identifies θ1…θ8
/// with Fc1, Fc2 (the paper's simulated arm has none: they come back small), names them in
/// the table, and is refused by --out and by the voltage form (exit 2).
#[test]
fn the_friction_model_is_chosen_named_and_kept_out_of_scenarios() {
    let d = tmp("friction");
    let log = paper_log().to_str().unwrap();
    let v = json(&amca(&["identify", log, "--refine", "none", "--json"]));
    assert_eq!(v["friction"], "viscous");
    assert_eq!(v["theta"].as_array().unwrap().len(), 8);
    let c = json(&amca(&[
        "identify",
        log,
        "--refine",
        "none",
        "--friction",
        "coulomb",
        "--json",
    ]));
    assert_eq!(c["friction"], "coulomb");
    assert_eq!(c["theta"].as_array().unwrap().len(), 10);
    assert_eq!(c["parameters"][8]["name"], "Fc1");
    assert_eq!(c["parameters"][9]["name"], "Fc2");
    let truth = scenario::Scenario::load(Path::new(&scenario("paper.toml")), &[]).unwrap();
    let theta = truth.theta();
    for k in 0..8 {
        let got = c["theta"][k].as_f64().unwrap();
        assert!(
            (got - theta[k]).abs() < 0.02 * theta[k].abs(),
            "θ{} = {got} against {}",
            k + 1,
            theta[k]
        );
    }
    for k in 8..10 {
        let f = c["theta"][k].as_f64().unwrap();
        assert!(f.abs() < 0.05 * theta[k - 2], "Fc{} = {f}", k - 7);
    }
    let o = amca(&["identify", log, "--friction", "coulomb"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(t.contains("Fc1") && t.contains("Fc2"), "{t}");
    assert!(t.contains("with Coulomb friction"), "{t}");
    let out = d.join("identified.toml");
    let o = amca(&[
        "identify",
        log,
        "--friction",
        "coulomb",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--out needs --friction viscous")
            && stderr(&o).contains("no Coulomb friction"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "nothing is written");
    let o = amca(&[
        "identify",
        log,
        "--friction",
        "coulomb",
        "--form",
        "voltage",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--friction coulomb needs --form torque"),
        "{}",
        stderr(&o)
    );
    let o = amca(&["identify", log, "--friction", "dry"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("viscous"), "{}", stderr(&o));
}
