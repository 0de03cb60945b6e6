//! `cargo xtask <task>`: project automation. Run with no task for the list.

use std::path::PathBuf;
use std::process::ExitCode;
use xtask::reproduce::{self, Options};

const TASKS: &str = "\
usage: cargo xtask <task> [options]

tasks:
  reproduce [--out DIR] [--check] [--docs]
      Rerun scenarios/paper.toml (33 Hz camera) and scenarios/ideal-camera.toml, redraw the
      paper's figures 2-9 (SVG + PNG), write a report with the claims table.
      --out DIR   output folder (default target/reproduce)
      --check     exit with status 1 if any claim fails
      --docs      write docs/reproduction.md and docs/figures/ (the committed report)
  studies [--out DIR] [--jobs N]
      Baselines against AMCA, robustness sweeps and a 2 x 1000-run Monte Carlo; writes
      baselines.md, robustness.md and figures into DIR (default docs).
  tuning [--out DIR] [--jobs N]
      Validate the discrete-time margins against simulation (a sweep per margin) and run
      the paper's and the tuned gains on a seeded family of 600 arms and camera rates;
      writes tuning.md and figures into DIR (default docs).
  vision [--out DIR]
      Centroid error of the vision crate's tracker against radius, read noise, bit depth and
      exposure (binary and intensity weights); writes vision.md and figures into DIR (default docs).
  identification [--out DIR] [--seeds N]
      The way from a log of your arm to a tuned scenario, and a study: the paper task's arm
      identified (amca identify) and its camera calibrated (amca calibrate) from N seeded
      noisy runs (default 200); writes identification.md and a figure into DIR (default docs).
  test [--install] [SUITE...]
      Every test suite: the Rust tests (cargo test --workspace), then tests/python,
      tests/slurm, tests/browser and tests/fuzz (their run.sh; fuzz: the cargo-fuzz
      targets, 60 s of fuzzing in all). A suite whose components are missing is skipped
      and named; --install installs them (Debian packages need root; npm, pip and
      cargo-fuzz go into project-local folders). SUITE: rust, python, slurm, browser,
      fuzz. Under CI=true a skipped suite fails the run.
  man [--out DIR]
      Build amca and write its man pages (amca.1, amca-<command>.1) into DIR (default
      target/man): `amca man DIR`. Read one with man -l DIR/amca.1.
  wheel [--python PATH]
      Build the Python package (crates/python) as a manylinux abi3 wheel into dist/ with
      maturin: `PY -m maturin build --release --out dist -m crates/python/Cargo.toml`,
      PY = PATH or the venv of tests/python/run.sh (target/python-venv/bin/python). With
      the ziglang package importable by PY, zig links it for manylinux2014 (glibc 2.17);
      without, the tag is the one this machine's glibc gives. Older dist/amca-*.whl are
      removed; prints the tag, size, build time and, last, the wheel's path.
  bench
      Run the criterion benches briefly (robot-model, amca, sim) and callgrind on one
      controller step (if valgrind is installed); print the table of docs/performance.md.
";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("reproduce") => reproduce_task(&args[1..]),
        Some("studies") => studies_task(&args[1..], false),
        Some("tuning") => studies_task(&args[1..], true),
        Some("vision") => vision_task(&args[1..]),
        Some("identification") => identification_task(&args[1..]),
        Some("test") => test_task(&args[1..]),
        Some("man") => man_task(&args[1..]),
        Some("wheel") => wheel_task(&args[1..]),
        Some("bench") => match xtask::bench::run(&reproduce::workspace_root()) {
            Ok(table) => {
                println!("\n{table}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(1)
            }
        },
        Some("help" | "--help" | "-h") | None => {
            print!("{TASKS}");
            ExitCode::SUCCESS
        }
        Some(other) => {
            eprintln!("error: unknown task `{other}`\n\n{TASKS}");
            ExitCode::from(2)
        }
    }
}

fn reproduce_task(args: &[String]) -> ExitCode {
    let root = reproduce::workspace_root();
    let mut opts = Options::new(root.join("target/reproduce"));
    opts.verbose = true;
    let mut check = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--help" | "-h" => {
                print!("{TASKS}");
                return ExitCode::SUCCESS;
            }
            "--check" => check = true,
            "--docs" => {
                opts.out = root.join("docs");
                opts.report_name = "reproduction.md".into();
                opts.write_runs = false;
            }
            "--out" => match it.next() {
                Some(dir) => opts.out = PathBuf::from(dir),
                None => {
                    eprintln!("error: --out needs a folder");
                    return ExitCode::from(2);
                }
            },
            other => {
                eprintln!("error: unknown option `{other}`\n\n{TASKS}");
                return ExitCode::from(2);
            }
        }
    }
    let start = std::time::Instant::now();
    match reproduce::reproduce(&opts) {
        Ok(rep) => {
            println!("\n{}", reproduce::claims_table(&rep.claims));
            let failed = rep.claims.iter().filter(|c| !c.pass).count();
            println!(
                "{} of {} claims pass; report: {} ({:.2} s)",
                rep.claims.len() - failed,
                rep.claims.len(),
                opts.out.join(&opts.report_name).display(),
                start.elapsed().as_secs_f64()
            );
            if check && failed > 0 {
                eprintln!("error: {failed} claim(s) failed");
                return ExitCode::from(1);
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// `cargo xtask man`: the man pages of the `amca` built from this tree (`amca man DIR`:
/// clap_mangen, from the one clap definition).
fn man_task(args: &[String]) -> ExitCode {
    let root = reproduce::workspace_root();
    let mut out = root.join("target/man");
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match (a.as_str(), it.next()) {
            ("--out", Some(dir)) => out = PathBuf::from(dir),
            ("--help" | "-h", _) => {
                print!("{TASKS}");
                return ExitCode::SUCCESS;
            }
            _ => {
                eprintln!("error: unknown option `{a}` (man takes --out DIR)\n\n{TASKS}");
                return ExitCode::from(2);
            }
        }
    }
    let status = std::process::Command::new(env!("CARGO"))
        .args([
            "run",
            "--release",
            "--quiet",
            "--package",
            "amca-cli",
            "--",
            "man",
        ])
        .arg(&out)
        .current_dir(&root)
        .status();
    match status {
        Ok(s) if s.success() => ExitCode::SUCCESS,
        Ok(s) => {
            eprintln!("error: amca man failed ({s})");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("error: cannot run cargo: {e}");
            ExitCode::from(1)
        }
    }
}

/// `cargo xtask wheel`: xtask::wheel::build, then the tag, size and path (last).
fn wheel_task(args: &[String]) -> ExitCode {
    let root = reproduce::workspace_root();
    let mut python = xtask::wheel::default_python(&root);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match (a.as_str(), it.next()) {
            ("--python", Some(py)) => python = PathBuf::from(py),
            ("--help" | "-h", _) => {
                print!("{TASKS}");
                return ExitCode::SUCCESS;
            }
            _ => {
                eprintln!("error: unknown option `{a}` (wheel takes --python PATH)\n\n{TASKS}");
                return ExitCode::from(2);
            }
        }
    }
    // Relative to where cargo xtask was started (maturin runs in the workspace root).
    let python = std::path::absolute(&python).unwrap_or(python);
    match xtask::wheel::build(&root, &python) {
        Ok(w) => {
            println!(
                "built a {} wheel ({}): {:.1} MB in {:.0} s",
                w.tags,
                if w.zig {
                    "linked by zig"
                } else {
                    "tag from this machine's glibc"
                },
                w.bytes as f64 / 1e6,
                w.seconds
            );
            println!("{}", w.path.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

fn test_task(args: &[String]) -> ExitCode {
    use xtask::suites::{self, Outcome};
    let mut install = false;
    let mut only = Vec::new();
    for a in args {
        match a.as_str() {
            "--install" => install = true,
            "--help" | "-h" => {
                print!("{TASKS}");
                return ExitCode::SUCCESS;
            }
            s if s == "rust" || suites::SUITES.contains(&s) => only.push(s.to_string()),
            other => {
                eprintln!("error: unknown option or suite `{other}`\n\n{TASKS}");
                return ExitCode::from(2);
            }
        }
    }
    let results = suites::run(&reproduce::workspace_root(), install, &only);
    print!("{}", suites::summary(&results));
    let ci = std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "false");
    let bad = results
        .iter()
        .any(|(_, o, _)| *o == Outcome::Failed || (ci && *o == Outcome::Skipped));
    if bad {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

fn studies_task(args: &[String], tuning: bool) -> ExitCode {
    let mut out = reproduce::workspace_root().join("docs");
    let mut jobs = 0;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if matches!(a.as_str(), "--help" | "-h") {
            print!("{TASKS}");
            return ExitCode::SUCCESS;
        }
        match (a.as_str(), it.next()) {
            ("--out", Some(d)) => out = PathBuf::from(d),
            ("--jobs", Some(n)) => match n.parse() {
                Ok(n) => jobs = n,
                Err(_) => {
                    eprintln!("error: --jobs takes a number");
                    return ExitCode::from(2);
                }
            },
            _ => {
                eprintln!("error: unknown option `{a}`\n\n{TASKS}");
                return ExitCode::from(2);
            }
        }
    }
    let start = std::time::Instant::now();
    let result = if tuning {
        xtask::tuning::run(&out, jobs)
    } else {
        xtask::studies::run(&out, jobs)
    };
    match result {
        Ok(files) => {
            for f in files {
                println!("wrote {}", f.display());
            }
            println!("({:.1} s)", start.elapsed().as_secs_f64());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

fn identification_task(args: &[String]) -> ExitCode {
    let mut out = reproduce::workspace_root().join("docs");
    let mut seeds = 200usize;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let value = it.next();
        match (a.as_str(), value) {
            ("--out", Some(dir)) => out = PathBuf::from(dir),
            ("--seeds", Some(n)) if n.parse::<usize>().is_ok_and(|n| n >= 2) => {
                seeds = n.parse().unwrap_or(200);
            }
            _ => {
                eprintln!(
                    "error: usage: cargo xtask identification [--out DIR] [--seeds N (at least 2)]\n\n{TASKS}"
                );
                return ExitCode::from(2);
            }
        }
    }
    wrote(xtask::identification::run(&out, seeds))
}

fn vision_task(args: &[String]) -> ExitCode {
    let out = match args {
        [] => reproduce::workspace_root().join("docs"),
        [flag, dir] if flag == "--out" => PathBuf::from(dir),
        _ => {
            eprintln!("error: usage: cargo xtask vision [--out DIR]\n\n{TASKS}");
            return ExitCode::from(2);
        }
    };
    wrote(xtask::vision::run(&out))
}

/// A task's files, one "wrote" line each, or its error (exit 1).
fn wrote(result: Result<Vec<PathBuf>, String>) -> ExitCode {
    match result {
        Ok(files) => {
            for f in files {
                println!("wrote {}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
