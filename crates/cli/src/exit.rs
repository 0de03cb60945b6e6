//! The exit codes of every verb, defined once: `amca --help` prints [`table`], the README's
//! table is checked against it (`crates/cli/tests/cli.rs`), and every failure carries one.

/// What an `amca` command's exit status means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// The command did what it was asked.
    Done,
    /// The simulation diverged (the record up to the failure is kept).
    Diverged,
    /// Bad input: arguments, a scenario or sweep file, an override, an output too large, a
    /// frame `amca track` could not read (its CSV is still written).
    BadInput,
    /// The task verdict failed under `--strict`.
    VerdictFailed,
    /// The output could not be written.
    Output,
    /// A safety stop of the real-time runner.
    SafetyStop,
}

impl Exit {
    /// Every code, in order.
    pub const ALL: [Exit; 6] = [
        Exit::Done,
        Exit::Diverged,
        Exit::BadInput,
        Exit::VerdictFailed,
        Exit::Output,
        Exit::SafetyStop,
    ];

    /// The process exit status.
    pub const fn code(self) -> u8 {
        match self {
            Exit::Done => 0,
            Exit::Diverged => 1,
            Exit::BadInput => 2,
            Exit::VerdictFailed => 3,
            Exit::Output => 4,
            Exit::SafetyStop => 5,
        }
    }

    /// What it means, for `--help` and the README (Markdown allowed: backticks only).
    pub const fn meaning(self) -> &'static str {
        match self {
            Exit::Done => "done",
            Exit::Diverged => {
                "the simulation diverged (run.csv and summary.json keep the record up to the failure)"
            }
            Exit::BadInput => {
                "bad input: arguments, a scenario or sweep file, a `--set` override, an output too large, a frame `amca track` could not read (the CSV is still written; that row's `status` says why)"
            }
            Exit::VerdictFailed => {
                "the task verdict failed under `run --strict` (its failed criteria: summary.json `verdict.failed`)"
            }
            Exit::Output => {
                "the output could not be written (folder locked by another `amca`, disk full, permission)"
            }
            Exit::SafetyStop => {
                "safety stop of the real-time runner, or SIGINT/SIGTERM/SIGHUP during `amca drive` (zero volts, the record committed; see [docs/deploy.md](docs/deploy.md))"
            }
        }
    }
}

impl From<Exit> for std::process::ExitCode {
    fn from(e: Exit) -> Self {
        std::process::ExitCode::from(e.code())
    }
}

/// The plain-text table of `amca --help`.
pub fn table() -> String {
    let mut t = String::from("Exit codes (every command):");
    for e in Exit::ALL {
        let meaning = e
            .meaning()
            .replace('`', "")
            .replace("[docs/deploy.md](docs/deploy.md)", "docs/deploy.md");
        t += &format!("\n  {}  {meaning}", e.code());
    }
    t
}

/// The README's Markdown table (checked by a test).
#[cfg_attr(not(test), allow(dead_code))]
pub fn markdown() -> String {
    let mut t = String::from("| code | meaning |\n|---|---|\n");
    for e in Exit::ALL {
        t += &format!("| {} | {} |\n", e.code(), e.meaning());
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readme_table_is_this_one() {
        let readme =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md"))
                .expect("README.md");
        assert!(
            readme.contains(&markdown()),
            "README.md's exit-code table differs from crates/cli/src/exit.rs; it should read:\n{}",
            markdown()
        );
    }

    #[test]
    fn codes_are_distinct_and_in_order() {
        for (i, e) in Exit::ALL.iter().enumerate() {
            assert_eq!(usize::from(e.code()), i);
        }
    }
}
