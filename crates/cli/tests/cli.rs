//! End-to-end tests of the real `amca` binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn amca(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_amca"))
        .args(args)
        .output()
        .unwrap()
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-cli-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn paper() -> String {
    repo().join("scenarios/paper.toml").display().to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn paper_scenario_meets_the_claims() {
    let dir = tmp("paper");
    let o = amca(&["run", &paper(), "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&dir);
    for i in 0..2 {
        assert!(s["final_abs_error"][i].as_f64().unwrap() < 1.0);
        assert!(s["max_abs_volts"][i].as_f64().unwrap() < 10.0);
    }
    assert_eq!(s["saturated_fraction"].as_f64(), Some(0.0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("final |e| (px)"));
}

#[test]
fn runs_are_byte_identical() {
    let (a, b) = (tmp("det-a"), tmp("det-b"));
    for d in [&a, &b] {
        let o = amca(&[
            "run",
            &paper(),
            "--out",
            d.to_str().unwrap(),
            "--set",
            "noise.pixel_sigma=0.3",
            "--set",
            "seed=7",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_eq!(
        std::fs::read(a.join("run.csv")).unwrap(),
        std::fs::read(b.join("run.csv")).unwrap()
    );
    let (mut sa, mut sb) = (summary(&a), summary(&b));
    // wall_time is the one field that measures the machine, not the run.
    sa["wall_time"] = 0.into();
    sb["wall_time"] = 0.into();
    assert_eq!(sa, sb);
}

#[test]
fn set_overrides_and_check_prints_the_resolved_scenario() {
    let o = amca(&[
        "check",
        &paper(),
        "--set",
        "gains.k_p[0]=8.5",
        "--set",
        "controller.mode=voltage",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("k_p = [8.5, 7.0]") && out.contains("mode = \"voltage\""),
        "{out}"
    );
    let dir = tmp("set");
    let o = amca(&[
        "run",
        &paper(),
        "--out",
        dir.to_str().unwrap(),
        "--set",
        "task.duration=1",
    ]);
    assert!(o.status.success());
    assert_eq!(summary(&dir)["steps"].as_u64(), Some(1000));
}

#[test]
fn check_rejects_several_errors_and_names_each() {
    let dir = tmp("bad");
    let f = dir.join("bad.toml");
    std::fs::write(
        &f,
        "[gains]\nk_p = [-1.0, 2.0]\nk = 0.0\n[task]\nduration = -1.0\nq0 = [0.5, 0.0]\n",
    )
    .unwrap();
    let o = amca(&["check", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    for path in ["gains.k_p[0]", "gains.k:", "task.duration", "task.q0[1]"] {
        assert!(e.contains(path), "{path} not in {e}");
    }
    std::fs::write(&f, "[gains]\nkp = 1.0\n").unwrap();
    let o = amca(&["check", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown field `kp`"));
    let o = amca(&["check", "/nonexistent/file.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cannot read"));
}

#[test]
fn blow_up_exits_1_and_keeps_the_partial_record() {
    let dir = tmp("blowup");
    let o = amca(&[
        "run",
        &paper(),
        "--out",
        dir.to_str().unwrap(),
        "--set",
        "gains.gamma=1e7",
        "--set",
        "gains.k_p=[1e-3, 1e-3]",
        "--set",
        "amplifier.v_max=1e9",
        "--set",
        "robot.d1=0",
        "--set",
        "robot.d2=0",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("at t = "));
    let s = summary(&dir);
    assert_eq!(s["status"], "failed");
    let rows = std::fs::read_to_string(dir.join("run.csv"))
        .unwrap()
        .lines()
        .count() as u64;
    assert_eq!(rows, 1 + s["steps"].as_u64().unwrap());
}

#[test]
fn scenario_prints_the_default_which_parses_back() {
    let o = amca(&["scenario"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("[paper]") && text.contains("[gains]"));
    assert_eq!(
        text,
        std::fs::read_to_string(repo().join("scenarios/paper.toml")).unwrap()
    );
}

#[test]
fn model_prints_json_and_rejects_bad_numbers() {
    let o = amca(&["model", "--q", "0.5,1.3", "--qd", "0.1,-0.2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in ["H", "C", "g", "D", "Hdot", "J", "theta", "Y"] {
        assert!(!v[key].is_null(), "{key}");
    }
    assert_eq!(v["Y"].as_array().unwrap().len(), 2);
    assert_eq!(v["Y"][0].as_array().unwrap().len(), 8);
    // Yθ = H a + C v + D v + g with v = q̇, a = 0.
    let g = v["g"][0].as_f64().unwrap();
    let yth = v["Y_theta"][0].as_f64().unwrap();
    let cv = v["C"][0][0].as_f64().unwrap() * 0.1 + v["C"][0][1].as_f64().unwrap() * -0.2;
    assert!((yth - (g + cv + 1.8 * 0.1)).abs() < 1e-12);
    for bad in [
        &["--q", "0.5", "--qd", "0,0"][..],
        &["--q", "a,b", "--qd", "0,0"],
        &["--q", "0.5,nan", "--qd", "0,0"],
        &["--q", "1,2,3", "--qd", "0,0"],
    ] {
        let mut args = vec!["model"];
        args.extend_from_slice(bad);
        let o = amca(&args);
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        // clap's whole message: the reason on the first line, then usage and a hint.
        let e = stderr(&o);
        assert!(e.lines().next().unwrap().contains("--q"), "{e}");
        assert!(e.contains("try '--help'"), "{e}");
    }
    let o = amca(&[
        "model",
        "--q",
        "0.5,1.3",
        "--qd",
        "0,0",
        "--scenario",
        &paper(),
        "--json",
    ]);
    assert!(o.status.success());
}

#[test]
fn sweep_writes_runs_and_summary_and_is_identical_across_jobs() {
    let dir = tmp("sweep");
    let f = dir.join("s.toml");
    std::fs::write(&f, format!("base = \"{}\"\nsamples = 5\nset = [\"task.duration=0.3\"]\n[[vary]]\npath = \"noise.pixel_sigma\"\nuniform = [0.0, 1.0]\n", paper())).unwrap();
    let (a, b) = (dir.join("a"), dir.join("b"));
    for (out, jobs) in [(&a, "1"), (&b, "2")] {
        let o = amca(&[
            "sweep",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            jobs,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let runs = std::fs::read_to_string(a.join("runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 6);
    assert_eq!(runs, std::fs::read_to_string(b.join("runs.csv")).unwrap());
    assert!(
        std::fs::read_to_string(a.join("summary.md"))
            .unwrap()
            .contains("| all | 5 |")
    );
    std::fs::write(&f, "[[vary]]\npath = \"gains.k\"\n").unwrap();
    let o = amca(&["sweep", f.to_str().unwrap(), "--out", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("vary[0]"));
}

fn amca_in(args: &[&str], stdin_closed_stdout: bool) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_amca"));
    c.args(args);
    if !stdin_closed_stdout {
        return c.output().unwrap();
    }
    // stdout is a pipe whose reader has gone (as `| head -0` leaves it).
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    c.stdout(writer);
    c.stderr(std::process::Stdio::piped());
    c.spawn().unwrap().wait_with_output().unwrap()
}

#[test]
fn a_closed_stdout_is_not_a_panic() {
    let dir = tmp("closed-stdout");
    let run = dir.join("run");
    let run = run.to_str().unwrap();
    let paper = paper();
    for args in [
        &["model", "--q", "0.5,1.3", "--qd", "0.1,0.2"][..],
        &["scenario"],
        &["--help"],
        // issue #24: `amca run … | head -1` panicked ("failed printing to stdout")
        &["run", &paper, "--set", "task.duration=0.05", "--out", run],
        &["check", &paper],
        &["tune", &paper],
        &["compare", run, run],
    ] {
        let o = amca_in(args, true);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
}

#[test]
fn usage_errors_print_clap_in_full_and_help_lists_the_exit_codes() {
    let o = amca(&["runn"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("similar subcommand exists: 'run'"),
        "{}",
        stderr(&o)
    );
    let o = amca(&["run"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("<SCENARIO>"), "{}", stderr(&o));
    let help = String::from_utf8(amca(&["--help"]).stdout).unwrap();
    for code in [
        "0  done",
        "1  the simulation diverged",
        "2  bad input",
        "3  the task verdict failed",
        "4  the output could not",
        "5  safety stop",
    ] {
        assert!(help.contains(code), "{code} not in {help}");
    }
    let help = String::from_utf8(amca(&["run", "--help"]).stdout).unwrap();
    for col in [
        "tau1 tau2",
        "sat1 sat2",
        "frame",
        "N·m",
        "rad/s",
        "px",
        "lyapunov",
    ] {
        assert!(help.contains(col), "{col} not in {help}");
    }
}

#[test]
fn model_overflow_is_an_error_not_inf() {
    let o = amca(&["model", "--q", "0.5,1.3", "--qd", "1e308,1e308"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not finite"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

#[test]
fn messages_name_one_path_a_line_and_print_once() {
    let dir = tmp("messages");
    let f = dir.join("r.toml");
    std::fs::write(&f, "[robot]\nl1 = \"x\"\n").unwrap();
    let e = stderr(&amca(&["check", f.to_str().unwrap()]));
    assert!(
        e.contains("robot.l1: invalid type") && !e.contains("in `"),
        "{e}"
    );
    std::fs::write(&f, "seed = 1\n[robot]\nl9 = 1.0\n").unwrap();
    let e = stderr(&amca(&["check", f.to_str().unwrap()]));
    assert!(
        e.contains("line 3") && e.contains("`payload`, `theta`)"),
        "{e}"
    );
    std::fs::write(&f, "[gains]\n\nkp = 1.0\n").unwrap();
    let e = stderr(&amca(&["check", f.to_str().unwrap()]));
    assert!(
        e.contains("line 3") && e.contains("unknown field `kp`"),
        "{e}"
    );
    let e = stderr(&amca(&["check", "/nonexistent/file.toml"]));
    assert_eq!(e.matches("No such file").count(), 1, "{e}");
    let e = stderr(&amca(&[
        "check",
        &repo().join("sweeps/baselines.toml").display().to_string(),
    ]));
    assert!(e.contains("looks like a sweep file"), "{e}");
    let o = amca(&[
        "sweep",
        &repo().join("scenarios/paper.toml").display().to_string(),
        "--out",
        dir.join("wrong-kind").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("looks like a scenario file"),
        "{}",
        stderr(&o)
    );
    let long = "a.".repeat(52_000) + "a=1";
    let o = amca(&["check", f.to_str().unwrap(), "--set", &long]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).len() < 2000, "{} bytes", stderr(&o).len());
}

#[test]
fn a_locked_output_folder_is_exit_4_and_a_huge_output_exit_2() {
    let dir = tmp("locked");
    let _held = records::OutputDir::lock(&dir).unwrap();
    let o = amca(&[
        "run",
        &paper(),
        "--out",
        dir.to_str().unwrap(),
        "--set",
        "task.duration=0.1",
    ]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another amca process"),
        "{}",
        stderr(&o)
    );
    let big = tmp("big");
    let o = amca(&[
        "run",
        &paper(),
        "--out",
        big.to_str().unwrap(),
        "--set",
        "task.duration=10000",
        "--set",
        "rates.control_period=1e-5",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--allow-large-output"),
        "{}",
        stderr(&o)
    );
}

/// Issue #24's messages: a run folder given as a scenario names its scenario.toml; a sweep
/// folder given to `plot` points to `view`; an unknown key under an index is named with the
/// nearest known one; a scalar for an array of numbers is set in every element.
#[test]
fn messages_point_to_what_was_meant() {
    let dir = tmp("pointing");
    let run = dir.join("run");
    let o = amca(&[
        "run",
        &paper(),
        "--set",
        "task.duration=0.05",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // summary.json says what each θ̂ entry is (issue #24: θ1…θ8 were named nowhere).
    let p = &summary(&run)["parameters"];
    assert_eq!(p[0]["column"], "theta1");
    assert_eq!(p[4]["name"], "θ5");
    assert_eq!(p[0]["unit"], "kg·m²");
    let o = amca(&["check", run.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("scenario.toml"), "{}", stderr(&o));
    let sweep = dir.join("sweep");
    std::fs::create_dir_all(&sweep).unwrap();
    std::fs::write(sweep.join("runs.csv"), "run\n").unwrap();
    let o = amca(&[
        "plot",
        sweep.to_str().unwrap(),
        "--out",
        dir.join("fig").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("amca view"), "{}", stderr(&o));
    let o = amca(&["check", &paper(), "--set", "gains.kp[0]=8"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("did you mean `k_p`"), "{}", stderr(&o));
    let o = amca(&["check", &paper(), "--set", "gains.k_p=7"]);
    // (and an --out folder that holds a run is replaced only with --force)
    let again = amca(&[
        "run",
        &paper(),
        "--set",
        "task.duration=0.05",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("--force"), "{}", stderr(&again));
    let forced = amca(&[
        "run",
        &paper(),
        "--set",
        "task.duration=0.05",
        "--out",
        run.to_str().unwrap(),
        "--force",
    ]);
    assert!(forced.status.success(), "{}", stderr(&forced));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("k_p = [7.0, 7.0]"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

/// Without --out every run gets its own folder runs/<scenario>-<n>; nothing is replaced.
#[test]
fn runs_without_out_go_to_a_new_folder_each_time() {
    let dir = tmp("no-out");
    for n in 1..=2 {
        let o = Command::new(env!("CARGO_BIN_EXE_amca"))
            .args(["run", &paper(), "--set", "task.duration=0.05"])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(dir.join(format!("runs/paper-{n}/run.csv")).is_file());
    }
}

/// A sweep file whose `base` is not found names the key and the folder it was read against;
/// a failed `run --strict` points to check and tune (issue #24).
#[test]
fn a_missing_base_names_the_key_and_strict_points_to_check_and_tune() {
    let dir = tmp("base");
    let sweep = dir.join("copied.toml");
    std::fs::write(
        &sweep,
        "base = \"../scenarios/paper.toml\"\n[[vary]]\npath = \"gains.k\"\nvalues = [1.0, 2.0]\n",
    )
    .unwrap();
    let o = amca(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("base = \"../scenarios/paper.toml\""),
        "{}",
        stderr(&o)
    );
    let o = amca(&[
        "run",
        &paper(),
        "--set",
        "task.duration=1",
        "--strict",
        "--out",
        dir.join("strict").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(3));
    assert!(stderr(&o).contains("amca tune"), "{}", stderr(&o));
}

/// `amca plot` for a paper (issue #24): --only, --label, --no-titles, --size, --format.
#[test]
fn plot_draws_the_chosen_figures_with_the_chosen_names_and_size() {
    let dir = tmp("plot-options");
    let run = dir.join("paper");
    let o = amca(&[
        "run",
        &paper(),
        "--set",
        "task.duration=0.5",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let figs = dir.join("figs");
    let label = format!("{}=AMCA, paper gains", run.display());
    let o = amca(&[
        "plot",
        run.to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
        "--only",
        "fig6,fig8",
        "--label",
        &label,
        "--no-titles",
        "--size",
        "800x450",
        "--format",
        "svg,pdf",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = std::fs::read_dir(&figs)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "fig6-voltage-v1.pdf",
            "fig6-voltage-v1.svg",
            "fig8-parameters.pdf",
            "fig8-parameters.svg"
        ]
    );
    assert!(
        std::fs::read(figs.join("fig8-parameters.pdf"))
            .unwrap()
            .starts_with(b"%PDF-")
    );
    let svg = std::fs::read_to_string(figs.join("fig6-voltage-v1.svg")).unwrap();
    assert!(
        svg.contains("AMCA, paper gains"),
        "the label is in the legend"
    );
    assert!(!svg.contains("Fig. 6"), "no title");
    assert!(svg.contains("width=\"800\"") && svg.contains("height=\"450\""));
    // --dpi: the same 800×450 layout at 192 dpi is a PNG of 1600×900 px.
    let hi = figs.join("dpi");
    let o = amca(&[
        "plot",
        run.to_str().unwrap(),
        "--out",
        hi.to_str().unwrap(),
        "--only",
        "fig6",
        "--size",
        "800x450",
        "--dpi",
        "192",
        "--format",
        "png",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let png = std::fs::read(hi.join("fig6-voltage-v1.png")).unwrap();
    let be = |i: usize| u32::from_be_bytes(png[i..i + 4].try_into().unwrap());
    assert_eq!((be(16), be(20)), (1600, 900), "IHDR width and height");
    let o = amca(&["plot", run.to_str().unwrap(), "--dpi", "5000"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("outside 24–1200"), "{}", stderr(&o));
    let o = amca(&[
        "plot",
        run.to_str().unwrap(),
        "--only",
        "fig42",
        "--out",
        figs.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("fig6-voltage-v1"), "{}", stderr(&o));
}
