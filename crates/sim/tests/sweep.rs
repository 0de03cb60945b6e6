//! Sweeps: determinism across thread counts, failures recorded, invalid files rejected.

use sim::sweep::*;
use std::path::Path;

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
    let mut stats = SweepStats::default();
    for r in &results {
        stats.add(r);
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
        sim::ControllerKind::PdGravity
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
