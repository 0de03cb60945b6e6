//! `amca plot`, `amca compare` and `amca view` end to end on real runs: files written,
//! the figures' series, the table's differences, the page's data against run.csv, and
//! clear errors (exit 2) for folders that are not runs.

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
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-see-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn out(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr)
}

/// Two short runs: the reference task (2 s) and the same with k_p = 5.
fn two_runs(dir: &Path) -> (PathBuf, PathBuf) {
    let paper = repo().join("scenarios/paper.toml");
    let (a, b) = (dir.join("nominal"), dir.join("soft"));
    let o = amca(&["run", s(&paper), "--out", s(&a), "--set", "task.duration=2"]);
    assert!(o.status.success(), "{}", out(&o));
    let o = amca(&[
        "run",
        s(&paper),
        "--out",
        s(&b),
        "--set",
        "task.duration=2",
        "--set",
        "gains.k_p=[5.0, 5.0]",
    ]);
    assert!(o.status.success(), "{}", out(&o));
    (a, b)
}

#[test]
fn plot_draws_the_figure_set_with_a_legend_entry_per_run() {
    let dir = tmp("plot");
    let (a, b) = two_runs(&dir);
    let figs = dir.join("figs");
    let o = amca(&["plot", s(&a), s(&b), "--out", s(&figs)]);
    assert!(o.status.success(), "{}", out(&o));
    for name in [
        "fig2-y1",
        "fig3-y2",
        "fig4-error-y1",
        "fig5-error-y2",
        "fig6-voltage-v1",
        "fig7-voltage-v2",
        "fig8-parameters",
        "fig9-image-path",
    ] {
        let svg = std::fs::read_to_string(figs.join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("nominal") && svg.contains("soft"), "{name}");
        let png = std::fs::read(figs.join(format!("{name}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
    let v = plain(&std::fs::read_to_string(figs.join("fig6-voltage-v1.svg")).unwrap());
    assert!(v.contains("±V_max = 10 V"));
    // A run whose lyapunov column is empty (voltage mode) is read and drawn too.
    let volt = dir.join("voltage");
    let paper = repo().join("scenarios/paper.toml");
    let o = amca(&[
        "run",
        s(&paper),
        "--out",
        s(&volt),
        "--set",
        "task.duration=2",
        "--set",
        "controller.mode=voltage",
    ]);
    assert!(o.status.success(), "{}", out(&o));
    let csv = std::fs::read_to_string(volt.join("run.csv")).unwrap();
    assert!(
        csv.lines().nth(1).unwrap().ends_with(','),
        "empty lyapunov cell"
    );
    // The figures go through records: a symlink planted at a figure's name is replaced,
    // never written through.
    let figs_v = dir.join("figs-v");
    std::fs::create_dir_all(&figs_v).unwrap();
    let victim = dir.join("victim");
    std::fs::write(&victim, b"keep").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(&victim, figs_v.join("fig2-y1.svg")).unwrap();
    let o = amca(&["plot", s(&a), s(&volt), "--out", s(&figs_v)]);
    assert!(o.status.success(), "{}", out(&o));
    assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
    let link = std::fs::symlink_metadata(figs_v.join("fig2-y1.svg")).unwrap();
    assert!(link.is_file());
    // A folder that is not a run: exit 2, naming the file.
    let o = amca(&["plot", s(&dir), "--out", s(&figs)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(out(&o).contains("run.csv"), "{}", out(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn compare_puts_the_figures_of_merit_side_by_side_with_differences() {
    let dir = tmp("compare");
    let (a, b) = two_runs(&dir);
    let o = amca(&["compare", s(&a), s(&b), "--markdown"]);
    assert!(o.status.success(), "{}", out(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(text.starts_with("| figure of merit | nominal | soft | soft − nominal |"));
    let sa: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    let sb: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("summary.json")).unwrap()).unwrap();
    let (ra, rb) = (
        sa["rms_error"].as_f64().unwrap(),
        sb["rms_error"].as_f64().unwrap(),
    );
    let row = text
        .lines()
        .find(|l| l.starts_with("| RMS"))
        .unwrap()
        .to_string();
    assert!(row.contains(&format!("{ra:.4}")) && row.contains(&format!("{rb:.4}")));
    assert!(row.contains(&format!("{:+.4}", rb - ra)), "{row}");
    // Text mode aligns columns; one run is not a comparison.
    let o = amca(&["compare", s(&a), s(&b)]);
    assert!(o.status.success());
    assert_eq!(amca(&["compare", s(&a)]).status.code(), Some(2));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The JSON inside the page.
fn page_data(html: &str) -> serde_json::Value {
    let start = html.find("id=\"amca-data\">").unwrap() + "id=\"amca-data\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end].replace("<\\/", "</")).unwrap()
}

#[test]
fn view_writes_one_offline_page_whose_data_matches_run_csv() {
    let dir = tmp("view");
    let (a, b) = two_runs(&dir);
    let page = dir.join("page.html");
    let o = amca(&["view", s(&a), s(&b), "--out", s(&page)]);
    assert!(o.status.success(), "{}", out(&o));
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(!html.contains("src=\"http") && !html.contains("href=\"http"));
    let data = page_data(&html);
    let runs = data["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[0]["label"], "nominal");
    // What each θ̂ column is and the verdict, as the run's summary.json has them.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(runs[0]["parameters"], summary["parameters"]);
    assert_eq!(runs[0]["parameters"][0]["name"], "θ1");
    let (shown, written) = (&runs[0]["verdict"], &summary["verdict"]);
    assert_eq!(shown["pass"], written["pass"]);
    assert_eq!(shown["warnings"], written["warnings"]);
    let checks = written["checks"].as_array().unwrap();
    assert_eq!(shown["checks"].as_array().unwrap().len(), checks.len());
    for (c, w) in shown["checks"].as_array().unwrap().iter().zip(checks) {
        assert_eq!(c["criterion"], w["criterion"]);
        assert_eq!(c["holds"], w["holds"]);
    }
    // Every kept sample is a row of run.csv, to 7 significant digits.
    let csv = std::fs::read_to_string(a.join("run.csv")).unwrap();
    let mut lines = csv.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    let col = |n: &str| names.iter().position(|c| *c == n).unwrap();
    let t = runs[0]["s"]["t"].as_array().unwrap();
    assert!(t.len() <= 2501 && t.len() > 100);
    for n in ["q1", "q2", "y1", "y2", "yt1", "yt2", "u1"] {
        let shown = runs[0]["s"][n].as_array().unwrap();
        for (k, tv) in t.iter().enumerate().step_by(37) {
            let tv = tv.as_f64().unwrap();
            let row = rows
                .iter()
                .find(|r| (r[col("t")] - tv).abs() < 1e-9)
                .unwrap();
            let (want, got) = (row[col(n)], shown[k].as_f64().unwrap());
            assert!(
                (want - got).abs() <= 1e-6 * want.abs().max(1.0),
                "{n} at {tv}: {got} vs {want}"
            );
        }
    }
    // Decimation: --max-points bounds the samples.
    let small = dir.join("small.html");
    assert!(
        amca(&["view", s(&a), "--out", s(&small), "--max-points", "100"])
            .status
            .success()
    );
    let d = page_data(&std::fs::read_to_string(&small).unwrap());
    assert!(d["runs"][0]["s"]["t"].as_array().unwrap().len() <= 101);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn view_of_a_sweep_folder_carries_every_run() {
    let dir = tmp("view-sweep");
    let sweep = dir.join("sweep.toml");
    let base = repo().join("scenarios/paper.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = {:?}\nset = [\"task.duration=1\"]\n[[vary]]\npath = \"gains.k_p[0]\"\nvalues = [5.0, 6.0, 7.0]\n",
            s(&base)
        ),
    )
    .unwrap();
    let sd = dir.join("out");
    let o = amca(&["sweep", s(&sweep), "--out", s(&sd)]);
    assert!(o.status.success(), "{}", out(&o));
    let page = dir.join("sweep.html");
    let o = amca(&["view", s(&sd), "--out", s(&page)]);
    assert!(o.status.success(), "{}", out(&o));
    let d = page_data(&std::fs::read_to_string(&page).unwrap());
    assert_eq!(d["kind"], "sweep");
    assert_eq!(d["n"], 3);
    assert_eq!(d["varied"], serde_json::json!(["gains.k_p[0]"]));
    assert_eq!(d["cols"]["gains.k_p[0]"], serde_json::json!([5, 6, 7]));
    // A sweep is viewed alone.
    assert_eq!(
        amca(&["view", s(&sd), s(&sd), "--out", s(&page)])
            .status
            .code(),
        Some(2)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_runs_scenario_toml_gives_v_max_and_the_arm() {
    let dir = tmp("scenario");
    let (a, _) = two_runs(&dir);
    // The resolved scenario as `amca check` prints it (comments included), with V_max = 12.
    let paper = repo().join("scenarios/paper.toml");
    let o = amca(&[
        "check",
        s(&paper),
        "--set",
        "amplifier.v_max=12",
        "--set",
        "robot.l1=0.4",
    ]);
    assert!(o.status.success(), "{}", out(&o));
    std::fs::write(a.join("scenario.toml"), &o.stdout).unwrap();
    let figs = dir.join("figs");
    let o = amca(&["plot", s(&a), "--out", s(&figs)]);
    assert!(o.status.success(), "{}", out(&o));
    let v = plain(&std::fs::read_to_string(figs.join("fig6-voltage-v1.svg")).unwrap());
    assert!(
        v.contains("±V_max = 12 V"),
        "V_max not read from scenario.toml"
    );
    let page = dir.join("p.html");
    assert!(amca(&["view", s(&a), "--out", s(&page)]).status.success());
    let d = page_data(&std::fs::read_to_string(&page).unwrap());
    assert_eq!(d["runs"][0]["meta"]["l"][0], 0.4);
    assert_eq!(d["runs"][0]["meta"]["from_file"], true);
    // A broken scenario.toml is bad input, named.
    std::fs::write(a.join("scenario.toml"), "gains = 3\n").unwrap();
    let o = amca(&["plot", s(&a), "--out", s(&figs)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(out(&o).contains("scenario.toml"), "{}", out(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An SVG's text with its subscripts written back as `_` (V<tspan …>max</tspan> → V_max).
fn plain(svg: &str) -> String {
    svg.replace(r#"<tspan baseline-shift="sub" font-size="70%">"#, "_")
        .replace("</tspan>", "")
}
