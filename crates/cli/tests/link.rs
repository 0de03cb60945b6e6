//! The robot link under attack and when its controller dies, with the real binaries over
//! loopback: `amca keygen`, `amca virtual-robot --key … --out …`, `amca drive --key …`, a
//! third party's socket, a man in the middle that replays what it saw, SIGKILL and SIGTERM.
//! Counts and records are checked, never a wall-clock time.

use rt::protocol::{COMMAND_LEN, CommandMsg, HELLO_LEN, HelloMsg, MacKey};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn amca() -> Command {
    Command::new(env!("CARGO_BIN_EXE_amca"))
}

fn paper() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/paper.toml")
        .display()
        .to_string()
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("amca-link-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn free_addr() -> SocketAddr {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.local_addr().unwrap()
}

fn keygen(dir: &Path) -> PathBuf {
    let key = dir.join("link.key");
    let o = amca()
        .args(["keygen", key.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    key
}

/// The robot process, killed when dropped.
struct Robot(Child);
impl Drop for Robot {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Robot {
    /// Waits for it to end its session and write its record.
    fn finish(mut self) -> std::process::ExitStatus {
        self.0.wait().unwrap()
    }
}

/// `amca virtual-robot` on `addr`, keeping its record in `out`.
fn robot(addr: SocketAddr, key: Option<&Path>, out: &Path, extra: &[&str]) -> Robot {
    let mut c = amca();
    c.args(["virtual-robot", &paper(), "--listen", &addr.to_string()])
        .args(["--idle-timeout", "3", "--out", out.to_str().unwrap()])
        .args(["--set", "runtime.robot_timeout_periods=500"])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    if let Some(k) = key {
        c.args(["--key", k.to_str().unwrap()]);
    }
    let child = c.spawn().unwrap();
    // Until it has bound its port (the controller retries its hello meanwhile anyway).
    std::thread::sleep(Duration::from_millis(200));
    Robot(child)
}

fn drive(addr: SocketAddr, key: Option<&Path>, out: &Path, duration: &str) -> Command {
    let mut c = amca();
    c.args([
        "drive",
        &paper(),
        "--robot",
        &addr.to_string(),
        "--duration",
        duration,
    ])
    .args(["--set", "runtime.hardware_timeout_periods=200"])
    .args(["--set", "runtime.connect_timeout=3"])
    .args(["--out", out.to_str().unwrap()]);
    if let Some(k) = key {
        c.args(["--key", k.to_str().unwrap()]);
    }
    c
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// robot.csv as (u1, u2, ack, event) per row.
fn robot_rows(dir: &Path) -> Vec<(f64, f64, u64, String)> {
    let text = std::fs::read_to_string(dir.join("robot.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,q1,q2,qd1,qd2,u1,u2,session,ack,event"
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[5].parse().unwrap(),
                f[6].parse().unwrap(),
                f[8].parse().unwrap(),
                f[9].to_string(),
            )
        })
        .collect()
}

/// Sends, from a socket of its own, what the version-1 protocol accepted as "the
/// controller": a 52-byte command of +10 V.
fn v1_command() -> Vec<u8> {
    let mut b = vec![0u8; 52];
    b[0..4].copy_from_slice(&0x4143_4D41u32.to_le_bytes());
    b[4..6].copy_from_slice(&1u16.to_le_bytes());
    b[6..8].copy_from_slice(&2u16.to_le_bytes());
    b[8..16].copy_from_slice(&1u64.to_le_bytes());
    b[24..32].copy_from_slice(&10.0f64.to_le_bytes());
    b[32..40].copy_from_slice(&10.0f64.to_le_bytes());
    b
}

#[test]
fn keys_are_0600_never_replaced_and_refused_when_others_may_read_them() {
    let d = tmp("keygen");
    let key = keygen(&d);
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(&key).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600);
    let again = amca()
        .args(["keygen", key.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("never replaced"));
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o640)).unwrap();
    let o = amca()
        .args(["virtual-robot", &paper(), "--listen", "127.0.0.1:0"])
        .args(["--key", key.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("chmod 600"));
}

#[test]
fn a_link_off_loopback_without_a_key_is_refused_and_loopback_warns() {
    let d = tmp("nokey");
    let o = amca()
        .args(["virtual-robot", &paper(), "--listen", "0.0.0.0:0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs a shared key"));
    let o = amca()
        .args(["drive", &paper(), "--robot", "192.0.2.1:9"])
        .args(["--out", d.join("out").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs a shared key"));
}

#[test]
fn a_controller_without_the_key_opens_no_session() {
    let _one = serial();
    let d = tmp("wrong-key");
    let key = keygen(&d);
    let addr = free_addr();
    let robot = robot(addr, Some(&key), &d.join("robot"), &[]);
    let out = d.join("drive");
    let o = drive(addr, None, &out, "1.0")
        .args(["--set", "runtime.connect_timeout=0.5"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(5),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        json(&out.join("summary.json"))["safety_stop"]["cause"],
        "no-connection"
    );
    // Nothing ran: no timing table of zeros, no final error of NaN; a hint instead.
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        !stdout.contains("wake-up jitter") && !stdout.contains("NaN"),
        "{stdout}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("same --key"));
    drop(robot); // it never had a session: nothing to record
}

/// A man in the middle on loopback between `drive` and the robot: forwards both ways,
/// keeps what the controller sent, and after `replay_after` datagrams replays them — from
/// its own socket (the session's address, as seen by the robot) and from a third socket.
struct Proxy {
    addr: SocketAddr,
    done: Arc<AtomicBool>,
    handle: std::thread::JoinHandle<(u64, u64)>,
}

fn proxy(robot: SocketAddr, replay_after: usize) -> Proxy {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(5))).unwrap();
    let addr = s.local_addr().unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let stop = done.clone();
    let handle = std::thread::spawn(move || {
        let third = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut controller: Option<SocketAddr> = None;
        let mut seen: Vec<Vec<u8>> = Vec::new();
        let (mut replayed, mut from_third) = (0u64, 0u64);
        let mut buf = [0u8; 2048];
        while !stop.load(Ordering::Relaxed) {
            let Ok((n, from)) = s.recv_from(&mut buf) else {
                continue;
            };
            if from == robot {
                if let Some(c) = controller {
                    let _ = s.send_to(&buf[..n], c);
                }
                continue;
            }
            controller = Some(from);
            let _ = s.send_to(&buf[..n], robot);
            seen.push(buf[..n].to_vec());
            if seen.len() == replay_after {
                // Replay everything seen so far: the hello, the session's commands.
                for d in &seen {
                    let _ = s.send_to(d, robot);
                    replayed += 1;
                    let _ = third.send_to(d, robot);
                    from_third += 1;
                }
            }
        }
        (replayed, from_third)
    });
    Proxy { addr, done, handle }
}

#[test]
fn hijack_forgery_and_replay_fail_against_the_keyed_link() {
    let _one = serial();
    let d = tmp("attacks");
    let key = keygen(&d);
    let addr = free_addr();
    let robot_out = d.join("robot");
    let robot = robot(addr, Some(&key), &robot_out, &[]);
    // Before the controller: the old first-sender hijack, a hello and a command under a key
    // the attacker made up, with a sequence number of 10⁹.
    let attacker = UdpSocket::bind("127.0.0.1:0").unwrap();
    let made_up = MacKey::new([0x42; 32]);
    attacker.send_to(&v1_command(), addr).unwrap();
    let hello = HelloMsg { nonce: [1; 16] }.encode(&made_up);
    assert_eq!(hello.len(), HELLO_LEN);
    attacker.send_to(&hello, addr).unwrap();
    let forged = CommandMsg {
        session: 1,
        seq: 1_000_000_000,
        t: 0.0,
        volts: [10.0, 10.0],
        flags: 0,
    }
    .encode(&made_up);
    assert_eq!(forged.len(), COMMAND_LEN);
    attacker.send_to(&forged, addr).unwrap();
    // The controller, through a man in the middle that replays what it saw.
    let p = proxy(addr, 300);
    let out = d.join("drive");
    let o = drive(p.addr, Some(&key), &out, "1.5").output().unwrap();
    // During the session, the forgery again, now aimed at it.
    p.done.store(true, Ordering::Relaxed);
    let (replayed, from_third) = p.handle.join().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = json(&out.join("summary.json"));
    assert_eq!(s["status"], "ok", "{s}");
    assert!(robot.finish().success());
    let r = json(&robot_out.join("robot.json"));
    assert_eq!(r["sessions"], 1, "{r}");
    let link = &r["link"];
    // The v1 command (another version), the made-up hello (its MAC is not the key's) and
    // the made-up command from an address with no handshake (foreign): refused.
    assert!(link["wrong_version"].as_u64().unwrap() >= 1, "{r}");
    assert!(link["unauthenticated"].as_u64().unwrap() >= 1, "{r}");
    assert!(r["foreign"].as_u64().unwrap() >= 1, "{r}");
    // During the session no hello is answered: the replayed ones are refused.
    assert!(r["refused_sessions"].as_u64().unwrap() >= 1, "{r}");
    // Replayed from the session's own address and from a third socket (in a burst: the
    // kernel may drop part of it, so counts are bounds): nothing replayed is applied.
    assert!(replayed >= 300 && from_third >= 300);
    assert!(link["stale"].as_u64().unwrap() >= 1, "{r}");
    assert!(
        link["unauthenticated"].as_u64().unwrap() + r["foreign"].as_u64().unwrap() >= 2,
        "{r}"
    );
    let steps = s["steps"].as_u64().unwrap();
    // Applied: the controller's commands only (one per step, the session's first, the hold
    // and the three STOPs, a few confirmations repeated while waiting for the first state).
    assert!(link["accepted"].as_u64().unwrap() <= steps + 16, "{r}");
    // Every datagram is accounted for, by cause.
    let counted: u64 = [
        "accepted",
        "stale",
        "unauthenticated",
        "wrong_version",
        "malformed",
        "out_of_window",
        "wrong_session",
    ]
    .iter()
    .map(|k| link[*k].as_u64().unwrap())
    .sum::<u64>()
        + r["foreign"].as_u64().unwrap()
        + r["handshakes"].as_u64().unwrap()
        + r["refused_sessions"].as_u64().unwrap();
    assert_eq!(counted, link["received"].as_u64().unwrap(), "{r}");
    // The robot followed the controller only: it reached the target as the run says.
    let rows = robot_rows(&robot_out);
    assert!(
        rows.windows(2).all(|w| w[1].2 >= w[0].2),
        "acks never go back"
    );
    // … and applied only volts the controller commanded (run.csv's u1, u2), or zero.
    let run = std::fs::read_to_string(out.join("run.csv")).unwrap();
    let commanded: std::collections::HashSet<(u64, u64)> = run
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let v = |i: usize| f[i].parse::<f64>().unwrap().to_bits();
            (v(11), v(12))
        })
        .collect();
    for (u1, u2, _, _) in &rows {
        let applied = (u1.to_bits(), u2.to_bits());
        assert!(
            (*u1 == 0.0 && *u2 == 0.0) || commanded.contains(&applied),
            "applied ({u1}, {u2}) V, which the controller never commanded"
        );
    }
}

/// Spawns `drive` with its stderr read by a thread; returns when it says it is driving (its
/// signal handlers are installed then), plus `ms` for the run to take some steps — what is
/// checked after does not depend on how long that was.
fn spawn_driving(mut c: Command, ms: u64) -> (Child, std::sync::mpsc::Receiver<String>) {
    let mut child = c
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    loop {
        let line = rx
            .recv_timeout(Duration::from_secs(120))
            .expect("drive says it is driving");
        if line.starts_with("driving ") {
            break;
        }
    }
    wait(ms);
    (child, rx)
}

fn wait(ms: u64) {
    std::thread::sleep(Duration::from_millis(ms));
}

#[test]
fn drive_killed_the_robot_zeroes_its_command_within_its_watchdog_periods() {
    let _one = serial();
    let d = tmp("sigkill");
    let key = keygen(&d);
    let addr = free_addr();
    let robot_out = d.join("robot");
    let robot = robot(
        addr,
        Some(&key),
        &robot_out,
        &["--set", "runtime.robot_timeout_periods=50"],
    );
    let (mut driver, _stderr) =
        spawn_driving(drive(addr, Some(&key), &d.join("drive"), "8.0"), 1000);
    driver.kill().unwrap(); // SIGKILL: no handler runs, no STOP is sent
    let _ = driver.wait();
    assert!(robot.finish().success());
    let r = json(&robot_out.join("robot.json"));
    assert!(r["latched_at"].as_f64().is_some(), "{r}");
    let rows = robot_rows(&robot_out);
    let last_ack = rows.iter().map(|r| r.2).max().unwrap();
    let first_with_last = rows.iter().position(|r| r.2 == last_ack).unwrap();
    let latched = rows.iter().position(|r| r.3 == "latched").unwrap();
    // The last command came in the period before `first_with_last`: zero volts at most 50
    // periods after it, and from then on.
    assert!(
        latched >= first_with_last && latched - (first_with_last - 1) <= 51,
        "{latched} {first_with_last}"
    );
    assert!(rows[latched..].iter().all(|r| r.0 == 0.0 && r.1 == 0.0));
    assert!(rows[..first_with_last].iter().any(|r| r.0 != 0.0));
}

#[test]
fn sigterm_to_drive_stops_the_session_commits_the_record_and_exits_5() {
    let _one = serial();
    let d = tmp("sigterm");
    let key = keygen(&d);
    let addr = free_addr();
    let robot_out = d.join("robot");
    let robot = robot(addr, Some(&key), &robot_out, &[]);
    let out = d.join("drive");
    let (mut driver, stderr) = spawn_driving(drive(addr, Some(&key), &out, "8.0"), 1000);
    let rc = Command::new("kill")
        .args(["-TERM", &driver.id().to_string()])
        .status()
        .unwrap();
    assert!(rc.success());
    let status = driver.wait().unwrap();
    let said: Vec<String> = stderr.try_iter().collect();
    assert_eq!(status.code(), Some(5), "{said:?}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["status"], "safety-stop", "{s}");
    assert_eq!(s["safety_stop"]["cause"], "signal", "{s}");
    assert!(
        s["safety_stop"]["detail"]
            .as_str()
            .unwrap()
            .starts_with("SIGTERM")
    );
    assert_eq!(s["last_volts"], serde_json::json!([0.0, 0.0]));
    assert!(
        std::fs::read_to_string(out.join("run.csv"))
            .unwrap()
            .lines()
            .count()
            > 10
    );
    assert!(robot.finish().success());
    let r = json(&robot_out.join("robot.json"));
    assert_eq!(r["ended"], "the controller ended the session", "{r}");
    assert!(r["latched_at"].is_null(), "the robot had its STOP: {r}");
    let rows = robot_rows(&robot_out);
    assert_eq!(rows.last().unwrap().3, "stop");
}
