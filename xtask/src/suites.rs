//! `cargo xtask test`: every test suite of the project — the Rust tests
//! (`cargo test --workspace`), then each further suite `tests/<suite>/run.sh` (Python,
//! Slurm, browser, and the cargo-fuzz targets for a bounded time) — with one summary at
//! the end.
//!
//! A suite script follows one contract: it builds what it needs; when a system component
//! is missing and `--install` was not given it prints `SKIP <suite>: …` and exits 77; with
//! `--install` it installs what is missing (Debian packages; npm, pip and
//! `cargo install` into project-local folders) and runs; 0 means its tests passed. Under `CI` a skipped suite
//! counts as a failure: CI runs them all.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// The suites beyond `cargo test`, in the order they run (`tests/<name>/run.sh`).
pub const SUITES: [&str; 4] = ["python", "slurm", "browser", "fuzz"];

/// Exit status of a suite script that skipped for a missing component.
pub const SKIPPED: i32 = 77;

/// How one suite ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Its tests passed.
    Passed,
    /// Some failed (or the script failed to run).
    Failed,
    /// A component was missing and nothing was installed.
    Skipped,
}

/// Runs the Rust tests and then every suite in `only` (all of [`SUITES`] when empty);
/// returns (name, outcome, seconds) per suite.
pub fn run(root: &Path, install: bool, only: &[String]) -> Vec<(String, Outcome, f64)> {
    let mut results = Vec::new();
    let wanted = |name: &str| only.is_empty() || only.iter().any(|o| o == name);
    if wanted("rust") {
        let start = Instant::now();
        println!("==> rust: cargo test --workspace");
        let ok = Command::new(env!("CARGO"))
            .args(["test", "--workspace"])
            .current_dir(root)
            .status()
            .is_ok_and(|s| s.success());
        results.push((
            "rust".to_string(),
            if ok { Outcome::Passed } else { Outcome::Failed },
            start.elapsed().as_secs_f64(),
        ));
    }
    for suite in SUITES.iter().filter(|s| wanted(s)) {
        let script = root.join("tests").join(suite).join("run.sh");
        let start = Instant::now();
        let outcome = if !script.is_file() {
            println!("==> {suite}: no {} (skipped)", script.display());
            Outcome::Skipped
        } else {
            println!(
                "==> {suite}: bash {}{}",
                script.display(),
                if install { " --install" } else { "" }
            );
            let mut cmd = Command::new("bash");
            cmd.arg(&script).current_dir(root);
            if install {
                cmd.arg("--install");
            }
            match cmd.status() {
                Ok(s) if s.success() => Outcome::Passed,
                Ok(s) if s.code() == Some(SKIPPED) => Outcome::Skipped,
                _ => Outcome::Failed,
            }
        };
        results.push((suite.to_string(), outcome, start.elapsed().as_secs_f64()));
    }
    results
}

/// The summary table, and the closing line `N passed, M failed, K skipped`.
pub fn summary(results: &[(String, Outcome, f64)]) -> String {
    let mut t = String::from("\nsuite     result    time\n");
    for (name, o, secs) in results {
        t += &format!(
            "{name:<9} {:<9} {secs:.0} s\n",
            match o {
                Outcome::Passed => "passed",
                Outcome::Failed => "FAILED",
                Outcome::Skipped => "skipped",
            }
        );
    }
    let count = |want: Outcome| results.iter().filter(|(_, o, _)| *o == want).count();
    let skipped = count(Outcome::Skipped);
    if skipped > 0 {
        t += "\nskipped suites need components this machine lacks; `cargo xtask test --install` installs them (Debian packages need root).\n";
    }
    t += &format!(
        "\nsuites: {} passed, {} failed, {skipped} skipped\n",
        count(Outcome::Passed),
        count(Outcome::Failed)
    );
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_suite_has_a_script_that_can_skip() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        for suite in SUITES {
            let script = root.join("tests").join(suite).join("run.sh");
            let text = std::fs::read_to_string(&script)
                .unwrap_or_else(|e| panic!("{}: {e}", script.display()));
            assert!(
                text.contains("--install") && text.contains("SKIP") && text.contains("77"),
                "{} does not follow the contract (--install, SKIP <suite>: …, exit 77)",
                script.display()
            );
        }
    }
}
