//! End-to-end tests of `amca sweep --shard` and `amca merge` through the real binary:
//! sharded and merged output is byte for byte the unsharded output, bad shard sets exit 2.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn amca(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_amca"))
        .args(args)
        .output()
        .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-cli-sweep-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A sweep file of 10 runs: two variants, a grid axis and a random one.
fn sweep_file(dir: &Path) -> PathBuf {
    let f = dir.join("s.toml");
    std::fs::write(
        &f,
        r#"seed = 7
samples = 5
set = ["task.duration=0.2", "noise.pixel_sigma=0.2"]
[[variant]]
name = "amca"
[[variant]]
name = "fixed"
set = ["controller.kind=fixed"]
[[vary]]
path = "robot.payload"
uniform = [0.0, 1.0]
"#,
    )
    .unwrap();
    f
}

#[test]
fn shards_merged_are_the_unsharded_sweep_byte_for_byte() {
    let dir = tmp("merge");
    let f = sweep_file(&dir);
    let whole = dir.join("whole");
    let o = amca(&["sweep", s(&f), "--out", s(&whole), "--jobs", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let runs = std::fs::read(whole.join("runs.csv")).unwrap();
    let summary = std::fs::read(whole.join("summary.md")).unwrap();
    for n in [2usize, 3, 13] {
        let mut dirs = Vec::new();
        for k in 1..=n {
            let d = dir.join(format!("n{n}-shard-{k}"));
            let shard = format!("{k}/{n}");
            let jobs = if k % 2 == 0 { "1" } else { "2" };
            let o = amca(&[
                "sweep",
                s(&f),
                "--shard",
                &shard,
                "--out",
                s(&d),
                "--jobs",
                jobs,
            ]);
            assert!(o.status.success(), "{}", stderr(&o));
            dirs.push(d);
        }
        let out = dir.join(format!("merged-{n}"));
        let mut args = vec!["merge".to_string()];
        args.extend(dirs.iter().rev().map(|d| s(d).to_string()));
        args.extend(["--out".to_string(), s(&out).to_string()]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = amca(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            std::fs::read(out.join("runs.csv")).unwrap() == runs,
            "N = {n}"
        );
        assert!(
            std::fs::read(out.join("summary.md")).unwrap() == summary,
            "N = {n}"
        );
        // A shard missing, or given twice: exit 2, naming it.
        let o = amca(&[
            "merge",
            s(&dirs[0]),
            s(&dirs[0]),
            "--out",
            s(&dir.join("bad")),
        ]);
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains("given twice"), "{}", stderr(&o));
        let o = amca(&["merge", s(&dirs[0]), "--out", s(&dir.join("bad"))]);
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains("missing: 2/"), "{}", stderr(&o));
    }
}

#[test]
fn an_edited_shard_is_refused_with_exit_2_naming_the_file_line_and_column() {
    let dir = tmp("edited");
    let f = sweep_file(&dir);
    let dirs: Vec<PathBuf> = (1..=2).map(|k| dir.join(format!("shard-{k}"))).collect();
    for (k, d) in dirs.iter().enumerate() {
        let shard = format!("{}/2", k + 1);
        let o = amca(&["sweep", s(&f), "--shard", &shard, "--out", s(d)]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    // Run 1's drawn payload, one digit changed: the same size, so only the hash and the
    // check of the cells can see it.
    let runs = dirs[0].join("runs.csv");
    let text = std::fs::read_to_string(&runs).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let col = lines[0]
        .split(',')
        .position(|c| c == "robot.payload")
        .unwrap();
    let mut fields: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    assert_eq!(fields[0], "1");
    let last = fields[col].pop().unwrap();
    fields[col].push(if last == '1' { '2' } else { '1' });
    lines[2] = fields.join(",");
    std::fs::write(&runs, lines.join("\n") + "\n").unwrap();
    assert_eq!(std::fs::read(&runs).unwrap().len(), text.len());
    let out = dir.join("merged");
    let o = amca(&["merge", s(&dirs[0]), s(&dirs[1]), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("not the file the shard wrote"), "{e}");
    assert!(
        e.contains(&format!(
            "{}: line 3 (run 1), column `robot.payload`: `{}`, but the sweep's plan gives",
            runs.display(),
            fields[col]
        )),
        "{e}"
    );
    assert!(!out.join("runs.csv").exists());
}

#[test]
fn resume_keeps_the_rows_already_written() {
    let dir = tmp("resume");
    let f = sweep_file(&dir);
    let (a, b) = (dir.join("a"), dir.join("b"));
    let o = amca(&["sweep", s(&f), "--out", s(&a)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let runs = std::fs::read_to_string(a.join("runs.csv")).unwrap();
    // A killed run: its manifest (not complete), 4 complete rows and a torn one.
    let o = amca(&["sweep", s(&f), "--out", s(&b)]);
    assert!(o.status.success());
    let manifest = std::fs::read_to_string(b.join("manifest.json")).unwrap();
    std::fs::write(
        b.join("manifest.json"),
        manifest.replace("\"complete\": true", "\"complete\": false"),
    )
    .unwrap();
    std::fs::remove_file(b.join("runs.csv")).unwrap();
    let kept: Vec<&str> = runs.lines().take(5).collect();
    std::fs::write(b.join("runs.csv.partial"), kept.join("\n") + "\n5,fix").unwrap();
    let o = amca(&["sweep", s(&f), "--out", s(&b), "--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(4 kept from before)"));
    assert_eq!(std::fs::read_to_string(b.join("runs.csv")).unwrap(), runs);
}

#[test]
fn sweep_help_documents_the_file_format_and_set_overrides_the_base() {
    let o = amca(&["sweep", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "SWEEP FILE",
        "[[vary]]",
        "values = [3, 5] means",
        "--shard",
        "SHARDS",
    ] {
        assert!(help.contains(needle), "{needle} not in --help");
    }
    // runs.csv's columns, from its schema.
    for f in study::runs_csv::FIGURES {
        assert!(help.contains(f.name), "{} not in --help", f.name);
    }
    let dir = tmp("set");
    let f = dir.join("s.toml");
    std::fs::write(
        &f,
        "set = [\"task.duration=0.1\"]\n[[vary]]\npath = \"gains.k_p\"\nvalues = [3]\n",
    )
    .unwrap();
    let out = dir.join("o");
    let o = amca(&[
        "sweep",
        s(&f),
        "--out",
        s(&out),
        "--set",
        "task.duration=0.2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert!(
        runs.starts_with("run,gains.k_p[0],gains.k_p[1],status,"),
        "{runs}"
    );
    let o = amca(&["sweep", s(&f), "--out", s(&out), "--set", "seed=3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--set[0]"), "{}", stderr(&o));
    let o = amca(&["sweep", s(&f), "--shard", "4/3", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
}
