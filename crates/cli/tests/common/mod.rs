//! What the end-to-end tests of the `amca` binary share: running it, the repository's
//! scenarios, a fresh scratch folder.
#![allow(dead_code)] // each test file uses its own part

use std::io::BufRead as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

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

/// An `amca virtual-robot` process, killed when dropped.
pub struct Robot(pub Child);

impl Drop for Robot {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `amca virtual-robot ARGS` and returns once it says it is listening (its
/// "waiting for a controller" line on stderr): readiness by what the robot says, not by a
/// sleep. The rest of its stderr is drained in the background.
pub fn virtual_robot(args: &[&str]) -> Robot {
    let mut child = Command::new(env!("CARGO_BIN_EXE_amca"))
        .arg("virtual-robot")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let mut said = Vec::new();
    loop {
        match lines.next() {
            Some(Ok(l)) if l.contains("waiting for a controller") => break,
            Some(Ok(l)) => said.push(l),
            _ => panic!("the virtual robot stopped before listening: {said:?}"),
        }
    }
    std::thread::spawn(move || lines.for_each(drop));
    Robot(child)
}
