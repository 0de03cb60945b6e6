//! Output folders: one writer at a time, no symlink followed, files committed together
//! with a marker written last, no temporary left behind.

use records::OutputDir;
use scenario::{Scenario, ScenarioFile};
use std::path::{Path, PathBuf};
use study::output::OutputError;
use study::{RunOptions, run_to_dir_with};

fn tmpdir(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-out-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn short() -> Scenario {
    Scenario::from_toml_with("", &["task.duration=0.5".into()]).unwrap()
}

/// `amca run`'s way: run.csv, summary.json and the resolved scenario.toml.
fn run_to_dir(sc: &Scenario, dir: &Path) -> Result<sim::RunOutcome, OutputError> {
    let file =
        ScenarioFile::from_toml_with("", &[format!("task.duration={}", sc.duration())]).unwrap();
    let opts = RunOptions {
        file: Some(&file),
        ..RunOptions::default()
    };
    run_to_dir_with(sc, dir, &opts, |_, _| {})
}

fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

fn assert_consistent(dir: &Path) {
    let files = records::read_complete(dir).unwrap();
    let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["run.csv", "summary.json", "scenario.toml"]);
    let csv = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    let fields = csv.lines().next().unwrap().split(',').count();
    assert!(csv.lines().all(|l| l.split(',').count() == fields));
    let summary: sim::Summary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(csv.lines().count() as u64, summary.steps + 1);
    // scenario.toml is the resolved scenario: it loads back to the same experiment.
    let again = Scenario::load(&dir.join("scenario.toml"), &[]).unwrap();
    assert_eq!(again.steps(), summary.steps);
}

#[test]
fn a_second_writer_fails_at_once_while_the_first_holds_the_folder() {
    let dir = tmpdir("locked");
    let held = OutputDir::lock(&dir).unwrap();
    let err = run_to_dir(&short(), &dir).unwrap_err();
    assert!(err.is_locked(), "{err}");
    assert!(err.to_string().contains("another amca process"), "{err}");
    drop(held);
    run_to_dir(&short(), &dir).unwrap();
    assert_consistent(&dir);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn concurrent_writers_never_mix_their_files() {
    let dir = tmpdir("concurrent");
    let a = Scenario::from_toml_with("", &["task.duration=2".into()]).unwrap();
    let b = Scenario::from_toml_with("", &["task.duration=1".into()]).unwrap();
    let (ra, rb) = std::thread::scope(|s| {
        let ha = s.spawn(|| run_to_dir(&a, &dir));
        let hb = s.spawn(|| run_to_dir(&b, &dir));
        (ha.join().unwrap(), hb.join().unwrap())
    });
    // Either one was refused with Locked, or they ran one after the other.
    for r in [&ra, &rb] {
        if let Err(e) = r {
            assert!(e.is_locked(), "{e}");
        }
    }
    assert!(ra.is_ok() || rb.is_ok());
    assert_consistent(&dir);
    assert!(temporaries(&dir).is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(unix)]
#[test]
fn symlinks_at_the_old_temporary_name_and_the_target_are_not_followed() {
    let dir = tmpdir("symlink");
    let victim = dir.join("victim");
    std::fs::write(&victim, "precious").unwrap();
    let out = dir.join("o");
    std::fs::create_dir_all(&out).unwrap();
    std::os::unix::fs::symlink(&victim, out.join("run.csv.tmp")).unwrap();
    std::os::unix::fs::symlink(&victim, out.join("summary.json")).unwrap();
    run_to_dir(&short(), &out).unwrap();
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    let meta = std::fs::symlink_metadata(out.join("summary.json")).unwrap();
    assert!(
        meta.file_type().is_file(),
        "summary.json is still a symlink"
    );
    assert_consistent(&out);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failure_between_the_files_leaves_no_marker_and_no_temporary() {
    let dir = tmpdir("between");
    run_to_dir(&short(), &dir).unwrap();
    assert_consistent(&dir);
    // summary.json replaced by a non-empty folder: renaming the new summary over it fails
    // after run.csv has been renamed.
    std::fs::remove_file(dir.join("summary.json")).unwrap();
    std::fs::create_dir_all(dir.join("summary.json").join("x")).unwrap();
    let long = Scenario::from_toml_with("", &["task.duration=1".into()]).unwrap();
    let err = run_to_dir(&long, &dir).unwrap_err();
    assert!(err.to_string().contains("summary.json"), "{err}");
    assert!(
        records::read_complete(&dir).is_err(),
        "a marker after a failed commit"
    );
    assert!(!dir.join(records::MARKER_FILE).exists());
    assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_write_leaves_no_temporary_and_a_killed_one_is_cleaned_up() {
    let dir = tmpdir("failed");
    {
        let out = OutputDir::lock(&dir).unwrap();
        let mut f = out.create("run.csv").unwrap();
        std::io::Write::write_all(&mut f, b"t,q1\n0,").unwrap();
        assert_eq!(temporaries(&dir).len(), 1);
        // The recorder fails here: the staged file is dropped, never committed.
    }
    assert!(temporaries(&dir).is_empty());
    assert!(!dir.join("run.csv").exists());
    // A killed writer's temporary (left by SIGKILL) is removed by the next writer.
    std::fs::write(dir.join(".amca-run.csv.AbCdEf.tmp"), vec![b'x'; 1000]).unwrap();
    run_to_dir(&short(), &dir).unwrap();
    assert!(temporaries(&dir).is_empty());
    assert_consistent(&dir);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_output_above_the_limit_is_refused_before_anything_is_written() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("amca-out-large");
    let _ = std::fs::remove_dir_all(&dir);
    let sc = Scenario::from_toml_with(
        "",
        &[
            "task.duration=10000".into(),
            "rates.control_period=1e-5".into(),
        ],
    )
    .unwrap();
    let (rows, bytes) = study::estimate_csv(&sc);
    let run_to_dir = |sc: &Scenario, dir: &Path| study::run_to_dir(sc, dir);
    assert_eq!(rows, 1_000_000_000);
    assert!(bytes > 400_000_000_000, "{bytes}");
    let err = run_to_dir(&sc, &dir).unwrap_err();
    let OutputError::TooLarge {
        suggested_decimation,
        ..
    } = err
    else {
        panic!("{err}")
    };
    assert!(err.to_string().contains("--allow-large-output"));
    assert!(!dir.exists());
    // The suggested decimation fits under the limit.
    let sc = Scenario::from_toml_with(
        "",
        &[
            "task.duration=10000".into(),
            "rates.control_period=1e-5".into(),
            format!("record.decimation={suggested_decimation}"),
        ],
    )
    .unwrap();
    assert!(study::estimate_csv(&sc).1 <= study::output::MAX_OUTPUT_BYTES);
    // A small limit refuses the short run too; allowing it writes it.
    let opts = RunOptions {
        max_output_bytes: 1000,
        ..RunOptions::default()
    };
    assert!(run_to_dir_with(&short(), &dir, &opts, |_, _| {}).is_err());
    let opts = RunOptions {
        allow_large_output: true,
        ..opts
    };
    run_to_dir_with(&short(), &dir, &opts, |_, _| {}).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The `write!("{}")` rows of before the lean path, for comparison.
struct DisplayRows(Vec<String>);

impl sim::Recorder for DisplayRows {
    /// Every column of the schema with Rust's `{}` (flags as 0/1, an empty cell empty).
    fn record(&mut self, s: &sim::StepRecord) -> std::io::Result<()> {
        let cells: Vec<String> = sim::run_columns(s.theta().len())
            .into_iter()
            .map(|(_, c, i)| match (c.value)(s, i) {
                Some(x) if c.flag => u8::from(x != 0.0).to_string(),
                Some(x) => format!("{x}"),
                None => String::new(),
            })
            .collect();
        self.0.push(cells.join(","));
        Ok(())
    }
}

#[test]
fn csv_rows_are_byte_identical_to_display_formatting() {
    for set in [
        vec![],
        vec![
            "noise.pixel_sigma=0.5".to_string(),
            "controller.mode=voltage".into(),
        ],
        vec!["amplifier.v_max=0.5".to_string(), "task.duration=2".into()],
    ] {
        let sc = Scenario::from_toml_with("", &set).unwrap();
        let mut rec = (
            sim::CsvRecorder::new(Vec::new(), sc.n_theta(), 1),
            DisplayRows(Vec::new()),
        );
        let out = scenario::run(&sc, &mut rec);
        assert!(out.is_ok());
        let csv = String::from_utf8(rec.0.finish().unwrap()).unwrap();
        let mut lines = csv.lines();
        assert_eq!(lines.next().unwrap(), sim::csv_header(sc.n_theta()));
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), rec.1.0.len());
        for (a, b) in rows.iter().zip(&rec.1.0) {
            assert_eq!(a, b);
        }
        // The fast writer is the schema (RUN_COLUMNS), row for row.
        let mut series = sim::Series::new(1, 0);
        assert!(scenario::run(&sc, &mut series).is_ok());
        assert_eq!(series.rows.len(), rows.len());
        for (a, r) in rows.iter().zip(&series.rows) {
            assert_eq!(*a, sim::csv_row_from_schema(r));
        }
        // Saturated and frame flags are really written (the v_max case saturates).
        let header = sim::csv_header(sc.n_theta());
        let at = |name: &str| header.split(',').position(|c| c == name).unwrap();
        let flag_set = |k: usize| rows.iter().any(|r| r.split(',').nth(k) == Some("1"));
        assert!(flag_set(at("frame")));
        if set.iter().any(|s| s.starts_with("amplifier.v_max")) {
            assert!(flag_set(at("sat1")) || flag_set(at("sat2")));
        }
    }
}

#[test]
fn run_to_dir_writes_csv_and_summary_atomically() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("amca-study-run-to-dir-test");
    let sc = scenario::Scenario::from_toml_with("", &["record.decimation=100".into()]).unwrap();
    let out = study::run_to_dir(&sc, &dir).unwrap();
    assert!(out.is_ok());
    let csv = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    assert_eq!(csv.lines().count(), 101);
    let summary: sim::Summary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary.steps, 10_000);
    assert!(!dir.join("run.csv.tmp").exists() && !dir.join("summary.json.tmp").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
