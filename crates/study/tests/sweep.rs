//! Sweeps: determinism across thread counts and shards, failures recorded, invalid files
//! rejected, shards merged into exactly the unsharded output, resumed after a kill.

use std::path::{Path, PathBuf};
use study::sweep::*;

fn sweep(text: &str) -> Sweep {
    Sweep::from_toml(text, Path::new(".")).unwrap()
}

fn rows(s: &Sweep, jobs: usize) -> Vec<String> {
    let mut out = Vec::new();
    run_sweep(s, jobs, |r| {
        out.push(csv_row(s, r));
        Ok(())
    })
    .unwrap();
    out
}

const NOISY: &str = r#"
seed = 9
samples = 70
set = ["task.duration=0.5", "noise.pixel_sigma=0.3"]
[[vary]]
path = "calibration.phi_error"
values = [0.0, 0.1]
[[vary]]
path = "robot.payload"
uniform = [0.0, 1.0]
"#;

#[test]
fn sweeps_are_deterministic_whatever_the_number_of_jobs() {
    let s = sweep(NOISY);
    assert_eq!(s.len(), 140);
    let one = rows(&s, 1);
    assert_eq!(one, rows(&s, 2));
    assert_eq!(one.len(), 140);
    // Rows come in index order, and the draws differ between runs.
    assert!(one[0].starts_with("0,0.0,"));
    assert_ne!(one[0].split(',').nth(2), one[1].split(',').nth(2));
    // Run i's scenario is reproducible on its own.
    assert_eq!(s.scenario(77).unwrap(), s.scenario(77).unwrap());
}

#[test]
fn a_blow_up_is_recorded_and_the_sweep_goes_on() {
    let s = sweep(
        r#"
        set = ["task.duration=1", "gains.k_p=[1e-3, 1e-3]", "amplifier.v_max=1e9", "robot.d1=0", "robot.d2=0"]
        [[vary]]
        path = "gains.gamma"
        values = [30.0, 1e7, 30.0]
        "#,
    );
    let mut results = Vec::new();
    run_sweep(&s, 2, |r| {
        results.push(r.clone());
        Ok(())
    })
    .unwrap();
    assert_eq!(results.len(), 3);
    let status: Vec<&str> = results
        .iter()
        .map(|r| r.result.as_ref().unwrap().status.as_str())
        .collect();
    assert_eq!(status, ["ok", "failed", "ok"]);
    let failed = results[1].result.as_ref().unwrap();
    assert_eq!(failed.failure_cause, Some(sim::FailureCause::JointSpeed));
    assert!(csv_row(&s, &results[1]).contains(",failed,joint-speed,"));
    let mut stats = SweepStats::new(&s);
    for r in &results {
        stats.add(&s, r);
    }
    assert_eq!((stats.runs, stats.ok), (3, 2));
    assert!(stats.markdown("t").contains("failed: joint-speed | 1"));
}

#[test]
fn invalid_sweep_files_name_the_offending_path() {
    let cases = [
        (
            "[[vary]]\npath = \"gains.k\"\nvalues = [1.0]\nrange = [0, 1, 3]\n",
            "vary[0]",
        ),
        ("samples = 0\n", "samples"),
        (
            "[[vary]]\npath = \"gains.k\"\nrange = [0, 1, 0]\n",
            "vary[0].range",
        ),
        (
            "[[vary]]\npath = \"gains.k\"\nuniform = [2.0, 1.0]\n",
            "vary[0].uniform",
        ),
        (
            "[[vary]]\npath = \"gains.k\"\nnormal = [1.0, -1.0]\n",
            "vary[0].normal",
        ),
        (
            "[[vary]]\npath = \"gains.nonsense\"\nvalues = [1.0]\n",
            "nonsense",
        ),
        ("[[vary]]\npath = \"gains.k\"\nvalues = [-1.0]\n", "gains.k"),
        ("bogus = 1\n", "bogus"),
        ("base = \"does-not-exist.toml\"\n", "does-not-exist.toml"),
    ];
    for (text, needle) in cases {
        let err = Sweep::from_toml(text, Path::new("."))
            .expect_err(text)
            .to_string();
        assert!(err.contains(needle), "{needle} not in: {err}");
    }
}

#[test]
fn ranges_keep_integer_fields_integer_and_variants_multiply() {
    let s = sweep(
        r#"
        set = ["task.duration=0.1"]
        [[variant]]
        name = "amca"
        [[variant]]
        name = "pd"
        set = ["controller.kind=pd-gravity"]
        [[vary]]
        path = "rates.latency_frames"
        range = [0, 3, 4]
        "#,
    );
    assert_eq!(s.len(), 8);
    assert_eq!(s.varied_columns(), ["variant", "rates.latency_frames"]);
    assert_eq!(s.scenario(7).unwrap().latency_frames(), 3);
    assert_eq!(
        s.scenario(7).unwrap().controller_kind(),
        scenario::ControllerKind::PdGravity
    );
    let r = rows(&s, 2);
    assert!(r[5].starts_with("5,pd,1,ok,"), "{}", r[5]);
}

#[test]
fn the_committed_sweeps_are_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sweeps");
    let mut big = false;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        let s = Sweep::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        big |= s.len() >= 200;
    }
    assert!(big, "at least one example sweep has 200 runs or more");
}

#[test]
fn variants_see_common_random_numbers() {
    let s = sweep(
        r#"
        seed = 3
        samples = 4
        set = ["task.duration=0.2", "noise.pixel_sigma=0.5"]
        [[variant]]
        name = "a"
        [[variant]]
        name = "b"
        set = ["controller.kind=fixed"]
        [[vary]]
        path = "robot.payload"
        uniform = [0.0, 1.0]
        "#,
    );
    for j in 0..4 {
        let (va, a) = s.point(j);
        let (vb, b) = s.point(4 + j);
        assert_eq!((va, vb), (0, 1));
        assert_eq!(a, b, "variants must draw the same values at the same point");
        assert_eq!(
            s.scenario(j).unwrap().seed(),
            s.scenario(4 + j).unwrap().seed()
        );
    }
    assert_ne!(s.point(0).1, s.point(1).1);
}

fn err(text: &str) -> String {
    Sweep::from_toml(text, Path::new("."))
        .expect_err(text)
        .to_string()
}

#[test]
fn run_counts_are_checked_and_bounded_before_anything_is_built() {
    // Axes multiplying past 2⁶⁴: refused, naming the factors, no panic, no wrap.
    let mut text = String::new();
    for k in 0..5 {
        text += &format!(
            "[[vary]]\npath = \"gains.k_gamma[{}]\"\nrange = [1, 2, 100000]\n",
            k % 2
        );
    }
    let e = err(&text);
    assert!(e.contains("more than 2⁶⁴"), "{e}");
    // A range of 4 294 967 295 values: over the default limit of 10⁹ …
    let big = "set = [\"task.duration=0.05\"]\n[[vary]]\npath = \"gains.k\"\nrange = [1, 2, 4294967295]\n";
    let e = err(big);
    assert!(
        e.contains("4294967295 runs") && e.contains("max_runs"),
        "{e}"
    );
    // … and accepted with a higher one, generated by index, never stored.
    let s = sweep(&format!("max_runs = 5000000000\n{big}"));
    assert_eq!(s.len(), 4_294_967_295);
    let (_, last) = s.point(4_294_967_294);
    assert_eq!(last[0].as_float(), Some(2.0));
    let (_, mid) = s.point(2_147_483_647);
    assert!((mid[0].as_float().unwrap() - 1.5).abs() < 1e-9);
    // The command line's limit wins over the file's.
    let opts = SweepOptions {
        max_runs: Some(10),
        ..Default::default()
    };
    let e = Sweep::from_toml_with("samples = 11\n", Path::new("."), &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("limit of 10"), "{e}");
    // Samples, variants and grid axes all count.
    let e = err(
        "samples = 18446744073709551615\n[[variant]]\nname = \"a\"\n[[variant]]\nname = \"b\"\n",
    );
    assert!(e.contains("more than 2⁶⁴"), "{e}");
}

#[test]
fn set_entries_that_cannot_apply_are_errors() {
    for (text, needle) in [
        ("set = [\"seed=5\"]\n", "set[0]"),
        ("set = [\"seed=not-a-number\"]\n", "seed"),
        (
            "[[variant]]\nname = \"a\"\nset = [\"seed = 3\"]\n",
            "variant[0].set[0]",
        ),
        (
            "set = [\"gains.k=2\"]\n[[vary]]\npath = \"gains.k\"\nvalues = [1.0]\n",
            "vary[0] sets `gains.k`",
        ),
        (
            "set = [\"gains.k_p[0]=2\"]\n[[vary]]\npath = \"gains.k_p\"\nvalues = [1.0]\n",
            "cannot apply",
        ),
        (
            "[[vary]]\npath = \"gains.k\"\nvalues = [1.0]\n[[vary]]\npath = \"gains.k\"\nvalues = [2.0]\n",
            "vary[1].path",
        ),
        (
            "[[variant]]\nname = \"a\"\n[[variant]]\nname = \"a\"\n",
            "variant[1].name",
        ),
    ] {
        let e = err(text);
        assert!(e.contains(needle), "{needle} not in: {e}");
    }
    // The command line's --set is checked too, and applied after the file's `set`.
    let opts = |set: &[&str]| SweepOptions {
        set: set.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    };
    let text = "set = [\"task.duration=0.1\", \"gains.k=2\"]\n";
    let e = Sweep::from_toml_with(text, Path::new("."), &opts(&["seed=1"])).unwrap_err();
    assert!(e.to_string().contains("--set[0]"), "{e}");
    let s = Sweep::from_toml_with(text, Path::new("."), &opts(&["gains.k=3"])).unwrap();
    assert_eq!(s.scenario_file(0).unwrap().gains.k, 3.0);
    assert_ne!(
        s.hash(),
        sweep(text).hash(),
        "--set is part of the content hash"
    );
    // A bad value of a later list entry is named, not only the first run's.
    let e = err("[[vary]]\npath = \"gains.k\"\nvalues = [1.0, 2.0, -1.0]\n");
    assert!(e.contains("vary[0].values[2]"), "{e}");
}

#[test]
fn degenerate_distributions_are_refused() {
    for (text, needle) in [
        ("uniform = [-1e308, 1e308]", "overflows"),
        ("uniform = [1.0, 1.0000000000000002]", "fewer than 64"),
        ("normal = [0.0, 0.0]", "std > 0"),
        ("normal = [1.0, 1e-300]", "resolution"),
        ("normal = [0.0, 1e307]", "overflows"),
        ("range = [-1e308, 1e308, 3]", "overflows"),
    ] {
        let e = err(&format!("[[vary]]\npath = \"gains.k\"\n{text}\n"));
        assert!(e.contains(needle), "{needle} not in: {e}");
    }
}

#[test]
fn a_scalar_for_an_array_path_applies_to_every_element() {
    let s = sweep(
        r#"
        set = ["task.duration=0.05"]
        [[vary]]
        path = "gains.k_p"
        values = [3, 5]
        [[vary]]
        path = "gains.lambda_y"
        values = [[4.0, 6.0]]
        [[vary]]
        path = "gains.k_gamma"
        uniform = [1.0, 2.0]
        "#,
    );
    assert_eq!(s.scenario_file(0).unwrap().gains.k_p, [3.0, 3.0]);
    assert_eq!(s.scenario_file(1).unwrap().gains.k_p, [5.0, 5.0]);
    assert_eq!(s.scenario_file(1).unwrap().gains.lambda_y, [4.0, 6.0]);
    let kg = s.scenario_file(1).unwrap().gains.k_gamma;
    assert_eq!(kg[0], kg[1]);
    assert_eq!(
        s.varied_columns(),
        [
            "gains.k_p[0]",
            "gains.k_p[1]",
            "gains.lambda_y[0]",
            "gains.lambda_y[1]",
            "gains.k_gamma[0]",
            "gains.k_gamma[1]"
        ]
    );
    let r = rows(&s, 1);
    assert!(r[1].starts_with("1,5,5,4.0,6.0,"), "{}", r[1]);
    // Every field reads as a number (what pandas needs).
    let mut fields = r[1].split(',');
    for _ in 0..7 {
        fields.next().unwrap().parse::<f64>().unwrap();
    }
    let e = err("[[vary]]\npath = \"gains.k_p\"\nvalues = [[1.0, 2.0], [1.0]]\n");
    assert!(e.contains("different lengths"), "{e}");
}

fn read_csv(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes());
    r.records()
        .map(|rec| rec.unwrap().iter().map(str::to_string).collect())
        .collect()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-sweep-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// 13 runs, named variants (one with a comma), a grid axis, a random axis, an array path
/// and a failing value.
const SMALL: &str = r#"
seed = 4
samples = 2
set = ["task.duration=0.3", "noise.pixel_sigma=0.2"]
[[variant]]
name = "a,b"
[[variant]]
name = "pd \"quoted\""
set = ["controller.kind=pd-gravity"]
[[vary]]
path = "calibration.phi_error"
values = [0.0, 0.2, 0.4]
[[vary]]
path = "robot.payload"
uniform = [0.0, 1.0]
[[vary]]
path = "gains.k_p"
values = [5]
"#;

fn opts(shard: Shard, jobs: usize) -> RunOptions {
    RunOptions {
        jobs,
        shard,
        resume: false,
        title: "small.toml".into(),
    }
}

#[test]
fn runs_csv_is_real_csv() {
    let s = sweep(SMALL);
    let dir = tmp("csv");
    run_to_dir(&s, &dir, &opts(Shard::ALL, 2), |_, _| {}).unwrap();
    let rows = read_csv(&dir.join(RUNS));
    assert_eq!(rows.len(), 13);
    assert_eq!(rows[0], s.columns());
    assert!(rows.iter().all(|r| r.len() == rows[0].len()));
    assert_eq!(rows[1][1], "a,b");
    assert_eq!(rows[12][1], "pd \"quoted\"");
    let md = std::fs::read_to_string(dir.join(SUMMARY)).unwrap();
    for t in [
        "## By variant",
        "## By calibration.phi_error",
        "## By robot.payload",
        "## By gains.k_p",
        "(px, exact)",
    ] {
        assert!(md.contains(t), "{t} not in:\n{md}");
    }
}

#[test]
fn summary_quantiles_are_exact() {
    let s = sweep(NOISY);
    let mut stats = SweepStats::new(&s);
    let mut finals = Vec::new();
    run_sweep(&s, 2, |r| {
        stats.add(&s, r);
        let f = r.result.as_ref().unwrap();
        finals.push(f.final_abs_error[0].max(f.final_abs_error[1]));
        Ok(())
    })
    .unwrap();
    finals.sort_by(f64::total_cmp);
    // Before `finish` (on a sorted copy) and after, the same numbers.
    let early = stats.percentile(0.5);
    assert_eq!(stats.finished_below(finals[10]), 10);
    stats.finish();
    assert_eq!(stats.percentile(0.5), early);
    assert_eq!(stats.finished_below(finals[10]), 10);
    assert_eq!(stats.finished_below(f64::INFINITY), 140);
    // 140 values: the median is the mean of the 70th and 71st, the 90 % quantile
    // interpolates between order statistics 125 and 126 (0-based, h = 139·0.9 = 125.1).
    let median = 0.5 * (finals[69] + finals[70]);
    assert_eq!(stats.percentile(0.5), median);
    let q90 = finals[125] + 0.1 * (finals[126] - finals[125]);
    assert!((stats.percentile(0.9) - q90).abs() <= 1e-15 * q90);
    assert_eq!(stats.percentile(1.0), finals[139]);
}

#[test]
fn sharded_and_merged_is_the_unsharded_sweep() {
    let s = sweep(SMALL);
    let whole = tmp("whole");
    run_to_dir(&s, &whole, &opts(Shard::ALL, 1), |_, _| {}).unwrap();
    let runs = std::fs::read(whole.join(RUNS)).unwrap();
    let summary = std::fs::read_to_string(whole.join(SUMMARY)).unwrap();
    for n in [1u64, 2, 3, 5, 12, 40] {
        let dirs: Vec<PathBuf> = (1..=n).map(|k| tmp(&format!("shard-{n}-{k}"))).collect();
        // Shards in reverse order, with different thread counts.
        for (k, d) in dirs.iter().enumerate().rev() {
            let shard = Shard { k: k as u64 + 1, n };
            run_to_dir(&s, d, &opts(shard, 1 + k % 2), |_, _| {}).unwrap();
            let m = Manifest::read(d).unwrap();
            assert_eq!(m.done, m.end_run - m.first_run);
            assert!(m.complete && m.sweep_hash == s.hash());
        }
        let out = tmp(&format!("merged-{n}"));
        let mut shuffled = dirs.clone();
        shuffled.rotate_left(1);
        merge_dirs(&shuffled, &out).unwrap();
        assert!(
            std::fs::read(out.join(RUNS)).unwrap() == runs,
            "runs.csv differs for N = {n}"
        );
        assert_eq!(std::fs::read_to_string(out.join(SUMMARY)).unwrap(), summary);
        // The merged folder is itself a complete 1/1 output, and can be merged again.
        let again = tmp(&format!("again-{n}"));
        merge_dirs(&[out], &again).unwrap();
        assert!(std::fs::read(again.join(RUNS)).unwrap() == runs);
    }
}

#[test]
fn merge_names_missing_duplicate_foreign_and_incomplete_shards() {
    let s = sweep(SMALL);
    let d: Vec<PathBuf> = (1..=3).map(|k| tmp(&format!("bad-{k}"))).collect();
    for (k, dir) in d.iter().enumerate() {
        run_to_dir(
            &s,
            dir,
            &opts(
                Shard {
                    k: k as u64 + 1,
                    n: 3,
                },
                1,
            ),
            |_, _| {},
        )
        .unwrap();
    }
    let out = tmp("bad-out");
    let e = |dirs: &[PathBuf]| match merge_dirs(dirs, &out) {
        Err(e @ SweepError::Input(_)) => e.to_string(),
        other => panic!("expected an input error, got {other:?}"),
    };
    let msg = e(&[d[0].clone(), d[2].clone()]);
    assert!(msg.contains("missing: 2/3 (runs 4..8)"), "{msg}");
    let msg = e(&[d[0].clone(), d[1].clone(), d[1].clone(), d[2].clone()]);
    assert!(msg.contains("shard 2/3 is given twice"), "{msg}");
    // A shard of another sweep (another seed).
    let other = sweep(&SMALL.replace("seed = 4", "seed = 5"));
    let foreign = tmp("bad-foreign");
    run_to_dir(&other, &foreign, &opts(Shard { k: 2, n: 3 }, 1), |_, _| {}).unwrap();
    let msg = e(&[d[0].clone(), foreign.clone(), d[2].clone()]);
    assert!(msg.contains("another sweep"), "{msg}");
    // A shard of another split.
    let split = tmp("bad-split");
    run_to_dir(&s, &split, &opts(Shard { k: 2, n: 4 }, 1), |_, _| {}).unwrap();
    let msg = e(&[d[0].clone(), split, d[2].clone()]);
    assert!(msg.contains("one split"), "{msg}");
    // Not a shard folder at all.
    let msg = e(&[d[0].clone(), tmp("bad-empty"), d[2].clone()]);
    assert!(msg.contains("manifest.json"), "{msg}");
    // An incomplete shard (killed: manifest says not complete).
    let mut m = Manifest::read(&d[1]).unwrap();
    m.complete = false;
    std::fs::write(d[1].join(MANIFEST), serde_json::to_string(&m).unwrap()).unwrap();
    let msg = e(&d);
    assert!(
        msg.contains("incomplete") && msg.contains("--resume"),
        "{msg}"
    );
    // Rows edited away after the shard finished.
    run_to_dir(&s, &d[1], &opts(Shard { k: 2, n: 3 }, 1), |_, _| {}).unwrap();
    let text = std::fs::read_to_string(d[1].join(RUNS)).unwrap();
    let cut: Vec<&str> = text.lines().filter(|l| !l.starts_with("5,")).collect();
    std::fs::write(d[1].join(RUNS), cut.join("\n") + "\n").unwrap();
    let msg = e(&d);
    assert!(
        msg.contains("not as committed") && msg.contains("runs.csv"),
        "{msg}"
    );
    // … and when the marker is forged to match, the rows themselves are checked.
    let marker = std::fs::read_to_string(d[1].join("complete.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&marker).unwrap();
    let bytes = std::fs::metadata(d[1].join(RUNS)).unwrap().len();
    for f in v["files"].as_array_mut().unwrap() {
        if f["name"] == RUNS {
            f["bytes"] = bytes.into();
        }
    }
    std::fs::write(d[1].join("complete.json"), v.to_string()).unwrap();
    let msg = e(&d);
    assert!(msg.contains("run 6 where run 5 was expected"), "{msg}");
}

/// Three complete shards of [`SMALL`], in folders `name-1` … `name-3`.
fn three_shards(s: &Sweep, name: &str) -> Vec<PathBuf> {
    let dirs: Vec<PathBuf> = (1..=3).map(|k| tmp(&format!("{name}-{k}"))).collect();
    for (k, dir) in dirs.iter().enumerate() {
        let shard = Shard {
            k: k as u64 + 1,
            n: 3,
        };
        run_to_dir(s, dir, &opts(shard, 1), |_, _| {}).unwrap();
    }
    dirs
}

/// Sets the cells `(run, column, value)` of `dir/runs.csv`, written back as the writer
/// quotes them; returns the 1-based line of each edited row.
fn edit_cells(dir: &Path, edits: &[(u64, &str, &str)]) -> Vec<usize> {
    let path = dir.join(RUNS);
    let mut rows = read_csv(&path);
    let mut lines = Vec::new();
    for (run, column, value) in edits {
        let c = rows[0].iter().position(|h| h == column).unwrap();
        let r = rows
            .iter()
            .position(|row| row[0] == run.to_string())
            .unwrap();
        rows[r][c] = value.to_string();
        lines.push(r + 1);
    }
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    for row in &rows {
        w.write_record(row).unwrap();
    }
    std::fs::write(&path, w.into_inner().unwrap()).unwrap();
    lines
}

/// The cell `column` of run `run` in `dir/runs.csv`.
fn cell(dir: &Path, run: u64, column: &str) -> String {
    let rows = read_csv(&dir.join(RUNS));
    let c = rows[0].iter().position(|h| h == column).unwrap();
    rows.iter().find(|row| row[0] == run.to_string()).unwrap()[c].clone()
}

/// Makes the shard's manifest hash and its complete.json agree with its files as they
/// are now, as a careful hand editor would: only the check of the cells can tell.
fn reseal(dir: &Path) {
    let mut m = Manifest::read(dir).unwrap();
    m.runs_sha256 = Some(file_sha256(&dir.join(RUNS)).unwrap());
    std::fs::write(
        dir.join(MANIFEST),
        serde_json::to_string_pretty(&m).unwrap(),
    )
    .unwrap();
    let marker = dir.join("complete.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&marker).unwrap()).unwrap();
    for f in v["files"].as_array_mut().unwrap() {
        let len = std::fs::metadata(dir.join(f["name"].as_str().unwrap()))
            .unwrap()
            .len();
        f["bytes"] = len.into();
    }
    std::fs::write(&marker, v.to_string()).unwrap();
}

/// The input error of merging `dirs`, and that nothing was committed to `out`.
fn refused(dirs: &[PathBuf], out: &Path) -> String {
    match merge_dirs(dirs, out) {
        Err(e @ SweepError::Input(_)) => {
            assert!(!out.join(RUNS).exists() && !out.join(MANIFEST).exists());
            e.to_string()
        }
        other => panic!("expected an input error, got {other:?}"),
    }
}

#[test]
fn merge_refuses_any_edit_of_a_hashed_shard() {
    // A same-size edit to another plausible number (the marker's sizes still match, the
    // cell is one the writer could write): the hash sees it, and names it first.
    let s = sweep(SMALL);
    let d = three_shards(&s, "hash");
    let old = cell(&d[1], 5, "rms_e");
    let digit = if old.ends_with('1') { "2" } else { "1" };
    let new = format!("{}{digit}", &old[..old.len() - 1]);
    edit_cells(&d[1], &[(5, "rms_e", &new)]);
    records::read_complete(&d[1]).unwrap();
    let msg = refused(&d, &tmp("hash-out"));
    let first = msg.lines().nth(1).unwrap_or_default();
    assert!(
        first.starts_with(&format!(
            "  {}: not the file the shard wrote: its SHA-256 is sha256:",
            d[1].join(RUNS).display()
        )),
        "{msg}"
    );
}

#[test]
fn merge_names_text_in_numeric_columns_by_file_line_run_and_column() {
    // The reproducer of issue 23: `xyz` in nine columns of one row.
    let s = sweep(SMALL);
    let d = three_shards(&s, "xyz");
    let columns = [
        "failure_time",
        "max_e1",
        "max_e2",
        "final_e1",
        "final_e2",
        "rms_e",
        "max_u1",
        "saturated_fraction",
        "final_position_e1",
    ];
    let edits: Vec<(u64, &str, &str)> = columns.iter().map(|c| (9, *c, "xyz")).collect();
    let line = edit_cells(&d[2], &edits)[0];
    reseal(&d[2]);
    let msg = refused(&d, &tmp("xyz-out"));
    let runs = d[2].join(RUNS).display().to_string();
    assert!(msg.contains("9 problems"), "{msg}");
    for c in columns {
        assert!(
            msg.contains(&format!(
                "{runs}: line {line} (run 9), column `{c}`: `xyz` is not"
            )),
            "{c}: {msg}"
        );
    }
    // A number the writer cannot write: negative, NaN where it writes finite numbers, a
    // fraction above 1.
    let d = three_shards(&s, "range");
    edit_cells(
        &d[0],
        &[
            (1, "max_e1", "-1"),
            (1, "max_u2", "NaN"),
            (1, "saturated_fraction", "1.5"),
        ],
    );
    reseal(&d[0]);
    let msg = refused(&d, &tmp("range-out"));
    for (c, what) in [
        ("max_e1", "`-1` is not a finite number ≥ 0"),
        ("max_u2", "`NaN` is not a finite number ≥ 0"),
        ("saturated_fraction", "`1.5` is not a fraction in [0, 1]"),
    ] {
        assert!(msg.contains(&format!("column `{c}`: {what}")), "{msg}");
    }
    // The right number, not written as the writer writes it.
    let d = three_shards(&s, "range");
    let rms = cell(&d[0], 1, "rms_e");
    edit_cells(&d[0], &[(1, "rms_e", &format!("+{rms}"))]);
    reseal(&d[0]);
    let msg = refused(&d, &tmp("range-out"));
    assert!(
        msg.contains(&format!(
            "column `rms_e`: `+{rms}` is not as the writer writes it (`{rms}`)"
        )),
        "{msg}"
    );
}

#[test]
fn merge_names_a_varied_value_that_is_not_the_plans() {
    let s = sweep(SMALL);
    let d = three_shards(&s, "varied");
    // Variants slowest, then φ error, samples fastest: run 5 is variant `a,b`, φ error
    // 0.4 (its second sample), run 6 the first of variant `pd "quoted"`.
    assert_eq!(cell(&d[1], 5, "calibration.phi_error"), "0.4");
    let lines = edit_cells(
        &d[1],
        &[
            (5, "calibration.phi_error", "999"),
            (6, "variant", "a,b"),
            (7, "robot.payload", "0.5"),
        ],
    );
    reseal(&d[1]);
    let msg = refused(&d, &tmp("varied-out"));
    let runs = d[1].join(RUNS).display().to_string();
    assert!(
        msg.contains(&format!(
            "{runs}: line {} (run 5), column `calibration.phi_error`: `999`, but the sweep's plan gives `0.4` for run 5",
            lines[0]
        )),
        "{msg}"
    );
    assert!(
        msg.contains(&format!(
            "line {} (run 6), column `variant`: `a,b`, but the sweep's plan gives `pd \"quoted\"`",
            lines[1]
        )),
        "{msg}"
    );
    assert!(
        msg.contains(&format!(
            "line {} (run 7), column `robot.payload`: `0.5`, but the sweep's plan gives",
            lines[2]
        )),
        "{msg}"
    );
}

#[test]
fn merge_names_a_flipped_claims_hold() {
    let s = sweep(SMALL);
    let d = three_shards(&s, "claims");
    let was = cell(&d[0], 2, "claims_hold");
    let flipped = if was == "true" { "false" } else { "true" };
    let line = edit_cells(&d[0], &[(2, "claims_hold", flipped)])[0];
    reseal(&d[0]);
    let msg = refused(&d, &tmp("claims-out"));
    let runs = d[0].join(RUNS).display().to_string();
    assert!(
        msg.contains(&format!(
            "{runs}: line {line} (run 2), column `claims_hold`: `{flipped}`, but the run's other cells give `{was}`"
        )),
        "{msg}"
    );
    // Not a flag at all.
    edit_cells(&d[0], &[(2, "claims_hold", "yes")]);
    reseal(&d[0]);
    let msg = refused(&d, &tmp("claims-out"));
    assert!(
        msg.contains("column `claims_hold`: `yes` is not a flag (true or false)"),
        "{msg}"
    );
}

#[test]
fn merge_names_a_status_not_in_the_enum_and_cells_that_contradict_the_status() {
    let s = sweep(SMALL);
    let d = three_shards(&s, "status");
    let line = edit_cells(&d[0], &[(0, "status", "exploded")])[0];
    reseal(&d[0]);
    let msg = refused(&d, &tmp("status-out"));
    assert!(
        msg.contains(&format!(
            "line {line} (run 0), column `status`: `exploded` is not a status (one of ok, failed, safety-stop, invalid)"
        )),
        "{msg}"
    );
    // A finished run relabelled `failed`: its cause, time and verdict say otherwise.
    let d = three_shards(&s, "status");
    assert_eq!(cell(&d[0], 0, "status"), "ok");
    edit_cells(&d[0], &[(0, "status", "failed")]);
    reseal(&d[0]);
    let msg = refused(&d, &tmp("status-out"));
    for what in [
        "column `failure_cause`: empty, but the run's status is `failed`",
        "column `failure_time`: empty, but the run's status is `failed`",
        "the `finished` criterion fails exactly when the run stopped early",
    ] {
        assert!(msg.contains(what), "{what}: {msg}");
    }
    // An unknown failure cause and verdict criterion; a verdict that contradicts its list.
    let d = three_shards(&s, "status");
    edit_cells(
        &d[0],
        &[
            (0, "failure_cause", "gremlins"),
            (1, "verdict_failed", "finished;reached"),
            (2, "verdict", "pass"),
        ],
    );
    reseal(&d[0]);
    let msg = refused(&d, &tmp("status-out"));
    assert!(
        msg.contains("column `failure_cause`: `gremlins` is not a failure cause"),
        "{msg}"
    );
    assert!(
        msg.contains("column `verdict_failed`: `finished;reached`: the criteria are listed once each, in the order reached, settled,"),
        "{msg}"
    );
    assert!(
        msg.contains("(run 2), column `verdict`: `pass`, but the failed criteria"),
        "{msg}"
    );
}

#[test]
fn merge_lists_a_bounded_number_of_problems() {
    let s = sweep(SMALL);
    let d = three_shards(&s, "many");
    let edits: Vec<(u64, &str, &str)> = (0..4)
        .flat_map(|run| {
            [
                "max_e1", "max_e2", "final_e1", "final_e2", "rms_e", "max_u1", "max_u2",
            ]
            .into_iter()
            .map(move |c| (run, c, "x"))
        })
        .collect();
    edit_cells(&d[0], &edits);
    reseal(&d[0]);
    let msg = refused(&d, &tmp("many-out"));
    assert!(
        msg.contains(&format!("28 problems, the first {MAX_LISTED_PROBLEMS}")),
        "{msg}"
    );
    assert!(msg.contains("… and 8 more"), "{msg}");
    assert_eq!(msg.lines().count(), 1 + MAX_LISTED_PROBLEMS + 1, "{msg}");
}

#[test]
fn a_clean_merge_of_ok_failed_and_invalid_runs_passes_and_is_the_unsharded_sweep() {
    // Every kind of row the writer writes passes the check: runs that finish, runs that
    // blow up (γ = 1e7) and runs whose scenario is invalid (a negative gain drawn).
    let s = sweep(
        r#"
        seed = 3
        samples = 6
        set = ["task.duration=1", "gains.k_p=[1e-3, 1e-3]", "amplifier.v_max=1e9", "robot.d1=0", "robot.d2=0"]
        [[vary]]
        path = "gains.gamma"
        values = [30.0, 1e7]
        [[vary]]
        path = "gains.k"
        uniform = [-0.5, 1.5]
        "#,
    );
    let whole = tmp("kinds-whole");
    run_to_dir(&s, &whole, &opts(Shard::ALL, 1), |_, _| {}).unwrap();
    let rows = read_csv(&whole.join(RUNS));
    let status = rows[0].iter().position(|c| c == "status").unwrap();
    let kinds: std::collections::BTreeSet<&str> =
        rows[1..].iter().map(|r| r[status].as_str()).collect();
    assert_eq!(
        kinds,
        ["failed", "invalid", "ok"].into_iter().collect(),
        "{rows:?}"
    );
    let d: Vec<PathBuf> = (1..=2).map(|k| tmp(&format!("kinds-{k}"))).collect();
    for (k, dir) in d.iter().enumerate() {
        let shard = Shard {
            k: k as u64 + 1,
            n: 2,
        };
        run_to_dir(&s, dir, &opts(shard, 2), |_, _| {}).unwrap();
    }
    let out = tmp("kinds-merged");
    let outcome = merge_dirs(&d, &out).unwrap();
    assert!(outcome.unhashed.is_empty());
    for f in [RUNS, SUMMARY, MANIFEST] {
        assert!(
            std::fs::read(out.join(f)).unwrap() == std::fs::read(whole.join(f)).unwrap(),
            "{f} differs"
        );
    }
    let m = Manifest::read(&out).unwrap();
    assert_eq!(m.format, MANIFEST_FORMAT);
    assert_eq!(m.runs_sha256, Some(file_sha256(&out.join(RUNS)).unwrap()));
    // An invalid run's cells are exactly those of an invalid run.
    let invalid = rows.iter().position(|r| r[status] == "invalid").unwrap() as u64 - 1;
    let k = if invalid < s.len() / 2 { 0 } else { 1 };
    edit_cells(&d[k], &[(invalid, "max_e1", "0")]);
    reseal(&d[k]);
    let msg = refused(&d, &tmp("kinds-refused"));
    assert!(
        msg.contains(&format!(
            "(run {invalid}), column `max_e1`: `0`: an invalid run has empty"
        )),
        "{msg}"
    );
}

#[test]
fn shards_of_the_first_manifest_format_merge_on_their_cells_alone() {
    // A shard written before manifests recorded runs_sha256 (format /1) still merges; it
    // is reported as unhashed, and an edited cell is still found.
    let s = sweep(SMALL);
    let d = three_shards(&s, "v1");
    let whole = tmp("v1-whole");
    run_to_dir(&s, &whole, &opts(Shard::ALL, 1), |_, _| {}).unwrap();
    let to_v1 = |dir: &Path| {
        let mut m = Manifest::read(dir).unwrap();
        m.format = MANIFEST_FORMAT_V1.into();
        m.runs_sha256 = None;
        std::fs::write(
            dir.join(MANIFEST),
            serde_json::to_string_pretty(&m).unwrap(),
        )
        .unwrap();
        reseal_marker_only(dir);
    };
    to_v1(&d[1]);
    let out = tmp("v1-out");
    let outcome = merge_dirs(&d, &out).unwrap();
    assert_eq!(outcome.unhashed, vec![d[1].clone()]);
    assert!(std::fs::read(out.join(RUNS)).unwrap() == std::fs::read(whole.join(RUNS)).unwrap());
    // A /2 manifest that lost its hash is refused.
    let mut m = Manifest::read(&d[2]).unwrap();
    m.runs_sha256 = None;
    std::fs::write(
        d[2].join(MANIFEST),
        serde_json::to_string_pretty(&m).unwrap(),
    )
    .unwrap();
    reseal_marker_only(&d[2]);
    let msg = refused(&d, &tmp("v1-refused"));
    assert!(
        msg.contains("records runs_sha256, this one does not"),
        "{msg}"
    );
    // An edited cell of the /1 shard.
    let d = three_shards(&s, "v1");
    to_v1(&d[1]);
    edit_cells(&d[1], &[(4, "calibration.phi_error", "0.0")]);
    reseal_marker_only(&d[1]);
    let msg = refused(&d, &tmp("v1-refused"));
    assert!(
        msg.contains(
            "(run 4), column `calibration.phi_error`: `0.0`, but the sweep's plan gives `0.4`"
        ),
        "{msg}"
    );
}

#[test]
fn resume_checks_the_rows_it_keeps_as_merge_does() {
    let s = sweep(SMALL);
    let shard = Shard::ALL;
    let mut resume = opts(shard, 1);
    resume.resume = true;
    // An interrupted shard whose kept rows were edited: refused, naming the cell.
    let dir = tmp("resume-edited");
    run_to_dir(&s, &dir, &opts(shard, 1), |_, _| {}).unwrap();
    let line = edit_cells(&dir, &[(3, "claims_hold", "maybe")])[0];
    let mut m = Manifest::read(&dir).unwrap();
    m.complete = false;
    m.runs_sha256 = None;
    std::fs::write(dir.join(MANIFEST), serde_json::to_string(&m).unwrap()).unwrap();
    std::fs::rename(dir.join(RUNS), dir.join(PARTIAL)).unwrap();
    let e = run_to_dir(&s, &dir, &resume, |_, _| {}).unwrap_err();
    assert!(matches!(e, SweepError::Input(_)), "{e}");
    assert!(
        e.to_string().contains(&format!(
            "line {line} (run 3), column `claims_hold`: `maybe` is not a flag"
        )),
        "{e}"
    );
    // A finished but uncommitted shard whose runs.csv changed after it was written:
    // refused by the cell check when the new number is not in the writer's form, else by
    // the hash.
    let dir = tmp("resume-changed");
    run_to_dir(&s, &dir, &opts(shard, 1), |_, _| {}).unwrap();
    std::fs::remove_file(dir.join("complete.json")).unwrap();
    let old = cell(&dir, 2, "rms_e");
    let digit = if old.ends_with('1') { "2" } else { "1" };
    edit_cells(
        &dir,
        &[(2, "rms_e", &format!("{}{digit}", &old[..old.len() - 1]))],
    );
    let e = run_to_dir(&s, &dir, &resume, |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("not the one the shard wrote") || e.contains("rms_e"),
        "{e}"
    );
}

/// [`reseal`] without touching the manifest: complete.json's sizes only.
fn reseal_marker_only(dir: &Path) {
    let marker = dir.join("complete.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&marker).unwrap()).unwrap();
    for f in v["files"].as_array_mut().unwrap() {
        let len = std::fs::metadata(dir.join(f["name"].as_str().unwrap()))
            .unwrap()
            .len();
        f["bytes"] = len.into();
    }
    std::fs::write(&marker, v.to_string()).unwrap();
}

#[test]
fn a_killed_shard_resumes_to_the_same_output() {
    let s = sweep(SMALL);
    let shard = Shard { k: 1, n: 1 };
    let reference = tmp("resume-ref");
    run_to_dir(&s, &reference, &opts(shard, 2), |_, _| {}).unwrap();
    let runs = std::fs::read_to_string(reference.join(RUNS)).unwrap();
    let lines: Vec<&str> = runs.lines().collect();
    for (kept, torn) in [(0usize, ""), (5, "5,a,b,0.2,0.7"), (7, ""), (12, "12,\"pd")] {
        let dir = tmp(&format!("resume-{kept}"));
        // What a kill leaves: the manifest of the running shard, a header, `kept`
        // complete rows and a torn line.
        run_to_dir(&s, &dir, &opts(shard, 1), |_, _| {}).unwrap();
        let mut m = Manifest::read(&dir).unwrap();
        m.complete = false;
        m.done = 0;
        std::fs::write(dir.join(MANIFEST), serde_json::to_string(&m).unwrap()).unwrap();
        std::fs::remove_file(dir.join(RUNS)).unwrap();
        let partial = lines[..=kept].join("\n") + "\n" + torn;
        std::fs::write(dir.join(PARTIAL), partial).unwrap();
        let mut o = opts(shard, 2);
        o.resume = true;
        let outcome = run_to_dir(&s, &dir, &o, |_, _| {}).unwrap();
        assert_eq!(
            (outcome.resumed, outcome.ran),
            (kept as u64, 12 - kept as u64)
        );
        assert_eq!(std::fs::read_to_string(dir.join(RUNS)).unwrap(), runs);
        // The hash covers the rows kept and the rows written after them.
        assert_eq!(
            Manifest::read(&dir).unwrap().runs_sha256,
            Some(file_sha256(&dir.join(RUNS)).unwrap())
        );
        assert_eq!(
            std::fs::read_to_string(dir.join(SUMMARY)).unwrap(),
            std::fs::read_to_string(reference.join(SUMMARY)).unwrap()
        );
        assert!(!dir.join(PARTIAL).exists());
        // Resuming a finished shard does nothing.
        let again = run_to_dir(&s, &dir, &o, |_, _| {}).unwrap();
        assert_eq!(again.ran, 0);
    }
    // A symlink planted at the partial file: --resume refuses it and the target is intact.
    #[cfg(unix)]
    {
        let dir = tmp("resume-symlink");
        run_to_dir(&s, &dir, &opts(shard, 1), |_, _| {}).unwrap();
        let mut m = Manifest::read(&dir).unwrap();
        m.complete = false;
        std::fs::write(dir.join(MANIFEST), serde_json::to_string(&m).unwrap()).unwrap();
        std::fs::remove_file(dir.join(RUNS)).unwrap();
        let victim = dir.join("victim");
        std::fs::write(&victim, "no newline at all").unwrap();
        std::os::unix::fs::symlink(&victim, dir.join(PARTIAL)).unwrap();
        let mut o = opts(shard, 1);
        o.resume = true;
        let e = run_to_dir(&s, &dir, &o, |_, _| {}).unwrap_err();
        assert!(e.to_string().contains("symbolic link"), "{e}");
        assert_eq!(
            std::fs::read_to_string(&victim).unwrap(),
            "no newline at all"
        );
    }
    // Killed before the header was complete: starts afresh.
    let dir = tmp("resume-header");
    run_to_dir(&s, &dir, &opts(shard, 1), |_, _| {}).unwrap();
    std::fs::remove_file(dir.join(RUNS)).unwrap();
    std::fs::write(dir.join(PARTIAL), "run,vari").unwrap();
    let mut o = opts(shard, 1);
    o.resume = true;
    let outcome = run_to_dir(&s, &dir, &o, |_, _| {}).unwrap();
    assert_eq!((outcome.resumed, outcome.ran), (0, 12));
    assert_eq!(std::fs::read_to_string(dir.join(RUNS)).unwrap(), runs);
    // A partial output of another sweep is not resumed.
    let dir = tmp("resume-foreign");
    run_to_dir(&s, &dir, &opts(shard, 1), |_, _| {}).unwrap();
    let other = sweep(&SMALL.replace("seed = 4", "seed = 6"));
    let mut o = opts(shard, 1);
    o.resume = true;
    let e = run_to_dir(&other, &dir, &o, |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("another sweep"), "{e}");
}

#[test]
fn outputs_do_not_depend_on_jobs_and_a_second_writer_fails_at_once() {
    let s = sweep(SMALL);
    let (a, b) = (tmp("jobs-1"), tmp("jobs-2"));
    run_to_dir(&s, &a, &opts(Shard::ALL, 1), |_, _| {}).unwrap();
    run_to_dir(&s, &b, &opts(Shard::ALL, 2), |_, _| {}).unwrap();
    for f in [RUNS, SUMMARY, MANIFEST] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    let lock = records::OutputDir::lock(&a).unwrap();
    let e = run_to_dir(&s, &a, &opts(Shard::ALL, 1), |_, _| {}).unwrap_err();
    assert!(matches!(e, SweepError::Locked { .. }), "{e}");
    assert!(e.to_string().contains("another amca process"));
    drop(lock);
    run_to_dir(&s, &a, &opts(Shard::ALL, 1), |_, _| {}).unwrap();
    assert_eq!(threads(100_000), threads(0));
}

#[test]
fn shards_cover_every_run_exactly_once() {
    for total in [0u64, 1, 7, 100, u64::MAX] {
        for n in [1u64, 2, 3, 7, 1000] {
            let mut next = 0;
            for k in 1..=n {
                let r = Shard { k, n }.range(total);
                assert_eq!(r.start, next);
                next = r.end;
            }
            assert_eq!(next, total);
        }
    }
    assert_eq!(Shard::parse("3/8"), Ok(Shard { k: 3, n: 8 }));
    for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
}

#[test]
fn a_finished_but_uncommitted_shard_is_committed_by_resume() {
    // A shard killed between its last rename and complete.json (or written before shards
    // committed one) is refused by merge, and `--resume` commits it without rerunning.
    let s = sweep(SMALL);
    let dirs: Vec<PathBuf> = (1..=2).map(|k| tmp(&format!("uncommitted-{k}"))).collect();
    for (k, d) in dirs.iter().enumerate() {
        run_to_dir(
            &s,
            d,
            &opts(
                Shard {
                    k: k as u64 + 1,
                    n: 2,
                },
                1,
            ),
            |_, _| {},
        )
        .unwrap();
    }
    let runs = std::fs::read(dirs[0].join(RUNS)).unwrap();
    std::fs::remove_file(dirs[0].join("complete.json")).unwrap();
    let out = tmp("uncommitted-merged");
    let msg = merge_dirs(&dirs, &out).unwrap_err().to_string();
    assert!(msg.contains("--resume"), "{msg}");
    let resumed = RunOptions {
        resume: true,
        ..opts(Shard { k: 1, n: 2 }, 1)
    };
    let o = run_to_dir(&s, &dirs[0], &resumed, |_, _| {}).unwrap();
    assert_eq!(o.ran, 0);
    assert_eq!(std::fs::read(dirs[0].join(RUNS)).unwrap(), runs);
    assert!(records::read_complete(&dirs[0]).is_ok());
    merge_dirs(&dirs, &out).unwrap();
}
