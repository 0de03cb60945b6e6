//! What the end-to-end tests of the `amca` binary share: running it, the repository's
//! scenarios, a fresh scratch folder.
#![allow(dead_code)] // each test file uses its own part

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `amca ARGS`.
pub fn amca(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_amca"))
        .args(args)
        .output()
        .unwrap()
}

/// The path of `scenarios/NAME`.
pub fn scenario(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
        .display()
        .to_string()
}

/// An empty folder `amca-NAME` in the target's scratch space.
pub fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A run's standard error, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
