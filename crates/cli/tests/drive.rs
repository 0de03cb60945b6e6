//! End-to-end: `amca virtual-robot` and `amca drive` as two processes over loopback UDP.

mod common;

use std::path::PathBuf;
use std::process::Command;
use std::sync::{Mutex, MutexGuard};

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn paper() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/paper.toml")
        .display()
        .to_string()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-drive-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A free loopback port (bound and released; the robot binds it right after).
fn free_addr() -> String {
    let s = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    s.local_addr().unwrap().to_string()
}

/// The robot process (killed when dropped), with a lenient own watchdog (100 periods)
/// unless `extra` sets one; returned once it says it is listening.
fn robot(addr: &str, extra: &[&str]) -> common::Robot {
    let paper = paper();
    let mut args = vec![paper.as_str(), "--listen", addr, "--realtime"];
    args.extend(["--idle-timeout", "3"]);
    args.extend(["--set", "runtime.robot_timeout_periods=100"]);
    args.extend(extra);
    common::virtual_robot(&args)
}

/// `amca drive` of the paper scenario with a lenient hardware watchdog (50 periods: the
/// shared test machine can starve even a real-time process for a few ms).
fn drive(addr: &str, out: &std::path::Path, duration: &str) -> std::process::Output {
    drive_cmd(addr, out, duration, &[]).output().unwrap()
}

fn drive_cmd(addr: &str, out: &std::path::Path, duration: &str, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_amca"));
    c.args(["drive", &paper(), "--robot", addr, "--duration", duration])
        .args(["--set", "runtime.hardware_timeout_periods=50"])
        .args(["--out", out.to_str().unwrap()])
        .args(extra);
    c
}

fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn drive_writes_run_csv_and_a_summary_with_timing() {
    let _one = serial();
    let addr = free_addr();
    let _robot = robot(&addr, &[]);
    let out = tmp("ok");
    let o = drive(&addr, &out, "1.0");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out);
    assert_eq!(s["status"], "ok");
    // The robot's time reached the end; how many of the 1 000 deadlines were stepped rather
    // than skipped (deadline_misses) depends on the machine's load, not on the code.
    assert!(s["robot_time"].as_f64().unwrap() > 0.99, "{s}");
    let steps = s["steps"].as_u64().unwrap();
    assert!(steps > 0);
    for k in ["p50_us", "p99_us", "p999_us", "max_us"] {
        assert!(s["timing"]["jitter"][k].as_f64().is_some(), "{k}");
    }
    assert!(s["realtime"]["sched_fifo"].as_str().is_some());
    let csv = std::fs::read_to_string(out.join("run.csv")).unwrap();
    assert!(csv.starts_with("t,q1,q2,qd1,qd2,y1,y2,yd1,yd2,e1,e2,u1,u2"));
    assert_eq!(csv.lines().count() as u64, steps + 1);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("wake-up jitter"));
    // The resolved scenario beside the record, as `amca run` writes it.
    let resolved = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    assert!(resolved.contains("[runtime]"), "{resolved}");
}

#[test]
fn a_robot_process_that_dies_mid_session_is_a_safety_stop_with_exit_code_5() {
    let _one = serial();
    let addr = free_addr();
    // The robot exits at 0.5 s of its own time, as if killed: when it dies is set by the
    // robot's clock, not by how long the test waits on a loaded machine.
    let _robot = robot(&addr, &["--stop-at", "0.5"]);
    let out = tmp("killed");
    let driver = {
        let (addr, out) = (addr.clone(), out.clone());
        std::thread::spawn(move || drive(&addr, &out, "5.0"))
    };
    let o = driver.join().unwrap();
    assert_eq!(
        o.status.code(),
        Some(5),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let s = summary(&out);
    assert_eq!(s["status"], "safety-stop");
    assert_eq!(s["safety_stop"]["cause"], "hardware-watchdog");
    // It died at 0.5 s of robot time; the watchdog stops 50 periods (0.05 s) later.
    let t = s["safety_stop"]["t"].as_f64().unwrap();
    assert!((0.5..1.0).contains(&t), "{s}");
    assert!(
        s["safety_stop"]["detail"]
            .as_str()
            .unwrap()
            .contains("limit 50")
    );
    assert_eq!(s["last_volts"], serde_json::json!([0.0, 0.0]));
    assert!(String::from_utf8_lossy(&o.stderr).contains("safety stop"));
}

#[test]
fn a_bad_runtime_section_is_bad_input() {
    let dir = tmp("bad");
    let sc = dir.join("bad.toml");
    std::fs::write(&sc, "[runtime]\nstop_joint_speed = -1.0\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_amca"))
        .args(["drive", sc.to_str().unwrap(), "--robot", "127.0.0.1:9"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("runtime.stop_joint_speed"));
}
