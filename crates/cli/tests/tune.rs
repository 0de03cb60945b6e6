//! End-to-end tests of the verdict (`run --strict`), the margins (`check`) and `tune`.

use std::path::PathBuf;
use std::process::{Command, Output};

/// `amca ARGS`; a `run` here reruns into the same folder on purpose (the verdict, not the
/// folder, is under test), so it passes `--force`.
fn amca(args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_amca"));
    c.args(args);
    if args.first() == Some(&"run") {
        c.arg("--force");
    }
    c.output().unwrap()
}

fn paper() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/paper.toml")
        .display()
        .to_string()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-tune-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The README's example of issue 18: a 100 Hz camera with K_p = 9 (ρ_h = 2.39).
const BROKEN: [&str; 4] = ["--set", "camera.frame_rate=100", "--set", "gains.k_p=[9,9]"];

#[test]
fn a_broken_run_warns_and_strict_exits_3() {
    let dir = tmp("broken");
    let out = dir.to_str().unwrap();
    let mut args = vec!["run", paper().leak() as &str, "--out", out];
    args.extend(BROKEN);
    let o = amca(&args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(err.contains("warning: the command chatters"), "{err}");
    assert!(err.contains("warning: the command saturated"), "{err}");
    assert!(text(&o.stdout).contains("verdict                     FAILED: saturation, chatter"));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["verdict"]["pass"], false);
    assert!(
        s["verdict"]["failed"]
            .as_array()
            .unwrap()
            .contains(&serde_json::json!("chatter")),
        "{s}"
    );
    args.push("--strict");
    let o = amca(&args);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    // The paper run passes, also under --strict.
    let o = amca(&["run", &paper(), "--out", out, "--strict"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("verdict                     pass"));
}

#[test]
fn inconsistent_timing_is_refused_or_warned() {
    let dir = tmp("timing");
    let out = dir.to_str().unwrap();
    let o = amca(&[
        "run",
        &paper(),
        "--out",
        out,
        "--set",
        "task.duration=0.0004",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("task.duration"),
        "{}",
        text(&o.stderr)
    );
    let o = amca(&[
        "run",
        &paper(),
        "--out",
        out,
        "--set",
        "task.duration=1",
        "--strict",
    ]);
    assert_eq!(o.status.code(), Some(3));
    let err = text(&o.stderr);
    assert!(err.contains("shorter than task.t_f"), "{err}");
    assert!(text(&o.stdout).contains("max |e| after t_f (px)      n/a"));
}

#[test]
fn check_prints_the_margins_and_warns() {
    let o = amca(&["check", &paper()]);
    assert_eq!(o.status.code(), Some(0));
    let out = text(&o.stdout);
    assert!(
        out.contains("#   ρ_h  control period            1.8596"),
        "{out}"
    );
    assert!(text(&o.stderr).contains("warning: ρ_h = 1.860"));
    // An arm the amplifiers cannot hold up: reported as infeasible, with the torque.
    let o = amca(&[
        "check",
        &paper(),
        "--set",
        "robot.m1=60",
        "--set",
        "robot.m2=40",
    ]);
    assert_eq!(o.status.code(), Some(0));
    assert!(
        text(&o.stderr).contains("warning: infeasible: the task needs"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn tune_keeps_the_paper_gains_close_and_fixes_a_light_arm() {
    let dir = tmp("tune");
    let f = dir.join("paper-tuned.toml");
    let o = amca(&["tune", &paper(), "--out", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let t = std::fs::read_to_string(&f).unwrap();
    assert!(t.contains("# margins before:") && t.contains("# margins after:"));
    assert!(t.contains("k_p = [5.644, 5.644]"), "{t}");
    assert!(
        t.contains("gamma = 31.1") && t.contains("lambda_y = [5.0, 5.0]"),
        "{t}"
    );
    // A tenth of the paper's masses and inertias: the paper's gains chatter, tuned pass.
    let light = [
        "--set",
        "robot.m1=0.5",
        "--set",
        "robot.m2=0.32",
        "--set",
        "robot.i1=0.0045",
        "--set",
        "robot.i2=0.0035",
        "--set",
        "robot.jm1=0.03",
        "--set",
        "robot.jm2=0.015",
    ];
    let out = dir.join("run");
    let mut args = vec![
        "run",
        paper().leak() as &str,
        "--out",
        out.to_str().unwrap(),
        "--strict",
    ];
    args.extend(light);
    assert_eq!(amca(&args).status.code(), Some(3));
    let g = dir.join("light-tuned.toml");
    let mut args = vec!["tune", paper().leak() as &str, "--out", g.to_str().unwrap()];
    args.extend(light);
    assert_eq!(amca(&args).status.code(), Some(0));
    let o = amca(&[
        "run",
        g.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--strict",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

#[test]
fn the_overshoot_criterion_is_settable_and_reaches_every_reader() {
    // The paper run goes 0.77 px past y_f along the move: a 0.5 px bound fails it.
    let dir = tmp("overshoot");
    let out = dir.join("tight");
    let tight = [
        "run",
        paper().leak() as &str,
        "--out",
        out.to_str().unwrap(),
        "--set",
        "verdict.max_overshoot=0.5",
    ];
    let o = amca(&tight);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("warning: the target overshoots"),
        "{}",
        text(&o.stderr)
    );
    let mut strict = tight.to_vec();
    strict.push("--strict");
    assert_eq!(amca(&strict).status.code(), Some(3));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["verdict"]["failed"], serde_json::json!(["overshoot"]));
    // The default bound passes; compare shows both, with the measured overshoot.
    let base = dir.join("paper");
    let o = amca(&["run", &paper(), "--out", base.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let o = amca(&["compare", base.to_str().unwrap(), out.to_str().unwrap()]);
    let table = text(&o.stdout);
    assert!(table.contains("fail (overshoot)"), "{table}");
    assert!(table.contains("verdict overshoot"), "{table}");
    // A negative bound is bad input, named by its path.
    let o = amca(&["check", &paper(), "--set", "verdict.max_overshoot=-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("verdict.max_overshoot"),
        "{}",
        text(&o.stderr)
    );
}

/// Tune meets every safe margin it reports or says the task is infeasible, exit 2, and
/// writes nothing (issue #24: it exited 0 and wrote gains its own `check` warned about).
#[test]
fn tune_refuses_a_task_no_gains_can_meet() {
    let dir = tmp("infeasible");
    let out = dir.join("tuned.toml");
    let o = amca(&[
        "tune",
        &paper(),
        "--set",
        "amplifier.v_max=0.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("infeasible"),
        "{}",
        text(&o.stderr)
    );
    assert!(text(&o.stderr).contains("nothing written"));
    assert!(!out.exists());
    // The researcher's arm at 50 Hz: whatever tune says, it never writes unsafe gains.
    let arm = [
        "robot.l1=0.4223",
        "robot.l2=0.2602",
        "robot.lc1=0.2436",
        "robot.lc2=0.0690",
        "robot.m1=1.687",
        "robot.m2=4.500",
        "robot.i1=0.01891",
        "robot.i2=0.03101",
        "robot.jm1=0.3092",
        "robot.jm2=0.03497",
        "robot.d1=0.4227",
        "robot.d2=1.562",
        "amplifier.k_a=[1.985, 1.865]",
        "amplifier.k_a_hat=[1.985, 1.865]",
        "camera.frame_rate=50",
    ];
    let mut args = vec![
        "tune",
        paper().leak() as &str,
        "--out",
        out.to_str().unwrap(),
    ];
    for a in &arm {
        args.push("--set");
        args.push(a);
    }
    let o = amca(&args);
    if o.status.success() {
        let c = amca(&["check", out.to_str().unwrap()]);
        assert!(c.status.success());
        assert!(!text(&c.stderr).contains("warning"), "{}", text(&c.stderr));
    } else {
        assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
        assert!(!out.exists());
    }
}

/// `amca excite`: the scenario it writes follows the designed path and passes `check`;
/// `--json` prints both condition numbers; a bad option exits 2 naming it.
#[test]
fn excite_writes_a_scenario_that_check_accepts() {
    let dir = tmp("excite");
    let out = dir.join("excited.toml");
    let o = amca(&[
        "excite",
        &paper(),
        "--duration",
        "20",
        "--candidates",
        "8",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (c, paper_c) = (
        j["condition_number"].as_f64().unwrap(),
        j["scenario_condition_number"].as_f64().unwrap(),
    );
    assert!(c < paper_c, "{c} against {paper_c}");
    let written = std::fs::read_to_string(&out).unwrap();
    assert!(
        written.starts_with("# Excitation designed by `amca excite`"),
        "{written}"
    );
    assert!(written.contains("path = \"fourier\""), "{written}");
    let o = amca(&["check", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = amca(&["excite", &paper(), "--duration=-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("duration"), "{}", text(&o.stderr));
}
