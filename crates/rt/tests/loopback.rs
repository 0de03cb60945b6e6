//! The runner against the virtual robot over loopback UDP: tracking versus the offline
//! simulation, and faults with their outcomes. Each test is bounded by its scenario
//! duration (robot time) plus the watchdogs; no assertion is on a wall-clock time.

use rt::protocol::{CommandMsg, HelloMsg, MAX_LEN, StateMsg, WelcomeMsg};
use rt::virtual_robot::{FaultInjection, RobotConfig, RobotEvent, RobotReport, serve};
use rt::{Key, Loaded, RunReport, Runner, StopCause, UdpRobot};
use std::net::UdpSocket;
use std::sync::{Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

const PAPER: &str = include_str!("../../../scenarios/paper.toml");

/// The tests share two cores with whatever else runs: one loopback test at a time.
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// The paper scenario with `runtime.…` overrides: real-time scheduling where the process may
/// have it (runner on the last CPU, robot on the first), lenient watchdogs on both sides (200
/// and 500 periods: the machine is shared and loaded) unless the test sets its own. The exact
/// behaviour of every watchdog is tested on a virtual clock (tests/limits.rs).
fn loaded(extra_runtime: &str) -> Loaded {
    let mut set = vec![
        "runtime.hardware_timeout_periods=200".to_string(),
        "runtime.robot_timeout_periods=500".to_string(),
    ];
    if !extra_runtime.is_empty() {
        set.push(format!("runtime.{}", extra_runtime.replace(' ', "")));
    }
    Loaded::from_toml_with(PAPER, &set).expect("the paper scenario loads")
}

fn robot(
    l: &Loaded,
    faults: FaultInjection,
    zero_latency: bool,
) -> (std::net::SocketAddr, JoinHandle<RobotReport>) {
    let socket = UdpSocket::bind("127.0.0.1:0").expect("bind");
    let addr = socket.local_addr().expect("addr");
    let sc = l.scenario.clone();
    let pipeline = l.pipeline().expect("the pipeline builds");
    let config = RobotConfig {
        faults,
        idle_timeout: Duration::from_secs(1),
        max_duration: 30.0,
        zero_latency,
        realtime: true,
        record: true,
        ..RobotConfig::default()
    };
    let handle =
        std::thread::spawn(move || serve(&sc, &socket, pipeline, &config).expect("robot serves"));
    (addr, handle)
}

fn drive(l: &Loaded, faults: FaultInjection, duration: f64) -> (RunReport, RobotReport) {
    let _one_at_a_time = serial();
    let (addr, handle) = robot(l, faults, false);
    let mut hw = UdpRobot::connect(addr, Key::LOOPBACK).expect("connect");
    let mut servo = l.scenario.servo().expect("servo");
    let report =
        Runner::new(l.runtime().clone(), &l.scenario, duration).run(&mut hw, servo.as_mut());
    let robot = handle.join().expect("robot thread");
    (report, robot)
}

/// The offline simulation's y at t (linear interpolation between control instants).
fn offline_y(rows: &[sim::StepRecord], h: f64, t: f64) -> [f64; 2] {
    let i = ((t / h).floor() as usize).min(rows.len() - 2);
    let a = (t - rows[i].t) / h;
    let r = |k: usize| (1.0 - a) * rows[i].y[k] + a * rows[i + 1].y[k];
    [r(0), r(1)]
}

/// max over the run of |y_udp(t) − y_offline(t)| per axis, px.
fn deviation(l: &Loaded, report: &RunReport) -> f64 {
    let sc = &l.scenario;
    let mut series = sim::Series::new(1, sc.steps() as usize);
    assert!(scenario::run(sc, &mut series).is_ok());
    let h = sc.period();
    let mut max_dev = 0.0f64;
    for r in &report.records {
        let y = offline_y(&series.rows, h, r.t);
        max_dev = max_dev
            .max((r.y[0] - y[0]).abs())
            .max((r.y[1] - y[1]).abs());
    }
    max_dev
}

/// The paper task for 10 s of real time, commands applied at their arrival (about a
/// quarter period after the state they answer): the target is reached and the image
/// trajectory stays near the offline simulation's (measured: ~2 px on a quiet machine,
/// asserted < 10 px; the discontinuous sign term of AMCA makes the loop sensitive to that
/// extra delay, and the machine's load adds to it).
#[test]
fn paper_task_over_udp_reaches_the_target_near_the_offline_trajectory() {
    let l = loaded("");
    let sc = &l.scenario;
    let (report, robot) = drive(&l, FaultInjection::default(), sc.duration());
    assert_eq!(report.stop, None, "{:?}", report.stop);
    let last = report.records.last().expect("records");
    assert!(last.t > sc.duration() - 0.01);
    let dev = deviation(&l, &report);
    println!(
        "max |y_udp - y_offline| = {dev:.4} px over {} steps; final e {:?}; robot final y {:?}, target {:?}\n{}\nrealtime: {:?}\nfaults: {:?}",
        report.records.len(),
        last.e,
        robot.y_true,
        sc.target(),
        report.timing.table(),
        report.realtime,
        report.faults
    );
    // How near the real-time loop ends and how far it strays from the offline run depend
    // on the machine's load: on a quiet machine it ends within 0.3 px of the target and
    // strays ~2 px; beside a CI build (443 deadline misses of 9559) it ended 2.06 px off
    // and strayed 5.3 px. The task starts 94 px away (target_offset [-50, 80]), so these
    // 10 px bounds only catch a broken loop. The exact equivalence of the runner and the
    // offline loop is tested on the virtual clock (tests/limits.rs, lockstep, ≤ 1e-9).
    let target = sc.target();
    for i in 0..2 {
        assert!(last.e[i].abs() < 10.0, "final |e| = {:?}", last.e);
        assert!(
            (robot.y_true[i] - target[i]).abs() < 10.0,
            "final y = {:?}",
            robot.y_true
        );
    }
    assert!(dev < 10.0, "deviation from the offline run {dev} px");
}

#[test]
fn robot_killed_mid_run_stops_within_two_periods_of_the_watchdog() {
    let l = loaded("hardware_timeout_periods = 5");
    let faults = FaultInjection {
        stop_at: Some(0.5),
        ..Default::default()
    };
    let (report, robot) = drive(&l, faults, 3.0);
    assert!(
        robot.ended.contains("stop_at"),
        "{robot:?} {:?}",
        report.stop
    );
    let stop = report.stop.expect("a safety stop");
    assert_eq!(stop.cause, StopCause::HardwareWatchdog);
    let since_last = stop.step - report.last_fresh_step;
    // Within 2 periods of the limit, plus any deadline the loaded machine made the
    // runner skip (counted in deadline_misses; 0 with real-time scheduling).
    let slack = report.timing.deadline_misses;
    assert!(
        since_last > 5 && since_last <= 5 + 2 + slack,
        "stopped {since_last} periods after the last reading ({slack} misses)"
    );
    assert_eq!(report.last_volts, [0.0, 0.0]);
    assert!(stop.t >= 0.5 - 1e-9 && stop.t < 0.6, "{stop:?}");
}

#[test]
fn frozen_camera_trips_the_camera_watchdog() {
    let l = loaded("camera_timeout_frames = 5");
    let faults = FaultInjection {
        freeze_camera_at: Some(0.5),
        ..Default::default()
    };
    let (report, _) = drive(&l, faults, 3.0);
    let stop = report.stop.expect("a safety stop");
    assert_eq!(stop.cause, StopCause::CameraWatchdog);
    // Robot time: the last frame before 0.5 s is at most one frame older; the stop comes
    // once it is 5 frame periods old.
    let f = 1.0 / 33.0;
    assert!(
        stop.t > 0.5 + 4.0 * f && stop.t <= 0.5 + 5.0 * f + 0.01,
        "{stop:?}"
    );
    assert_eq!(report.last_volts, [0.0, 0.0]);
}

#[test]
fn ten_percent_of_datagrams_dropped_the_run_goes_on_and_counts_them() {
    let l = loaded("");
    let faults = FaultInjection {
        drop: 0.1,
        seed: 3,
        ..Default::default()
    };
    let (report, robot) = drive(&l, faults, 2.0);
    assert_eq!(report.stop, None);
    assert!(report.records.last().expect("records").t > 1.99);
    let periods = robot.periods as f64;
    assert!(robot.dropped as f64 > 0.05 * periods && (robot.dropped as f64) < 0.15 * periods);
    // Every dropped datagram is a gap the controller counted (the last few may be past
    // the end of its run).
    assert!(report.faults.lost + 3 >= robot.dropped && report.faults.lost <= robot.dropped);
    assert_eq!(report.faults.malformed, 0);
}

#[test]
fn datagrams_delayed_beyond_a_period_are_dropped_as_stale() {
    let l = loaded("");
    let faults = FaultInjection {
        delay_fraction: 0.1,
        delay: Duration::from_millis(3),
        seed: 5,
        ..Default::default()
    };
    let (report, robot) = drive(&l, faults, 2.0);
    assert_eq!(report.stop, None);
    assert!(robot.delayed > 50);
    // A datagram 3 periods late arrives after newer ones: counted stale, never used.
    assert!(report.faults.stale + 5 >= robot.delayed && report.faults.stale <= robot.delayed);
}

#[test]
fn garbage_datagrams_are_counted_and_dropped() {
    let l = loaded("");
    let faults = FaultInjection {
        garbage_every: 20,
        seed: 9,
        ..Default::default()
    };
    let (report, robot) = drive(&l, faults, 1.0);
    assert_eq!(report.stop, None);
    let dropped = report.faults.malformed + report.faults.wrong_version;
    assert!(robot.garbage >= 40);
    assert!(
        dropped + 2 >= robot.garbage && dropped <= robot.garbage,
        "{:?}",
        report.faults
    );
    assert!(report.faults.wrong_version > 0);
}

#[test]
fn a_joint_limit_crossed_stops_the_run() {
    // The limit halfway along the offline motion of joint 1.
    let base = loaded("");
    let mut series = sim::Series::new(1, base.scenario.steps() as usize);
    assert!(scenario::run(&base.scenario, &mut series).is_ok());
    let q0 = base.scenario.q0()[0];
    let q_end = series.rows.last().expect("rows").q[0];
    let mid = 0.5 * (q0 + q_end);
    let (lo, hi) = if q_end > q0 { (-3.0, mid) } else { (mid, 3.0) };
    let l = loaded(&format!("q_min = [{lo}, -3.0]\nq_max = [{hi}, 3.0]"));
    let (report, _) = drive(&l, FaultInjection::default(), 5.0);
    let stop = report.stop.expect("a safety stop");
    assert_eq!(stop.cause, StopCause::JointPosition, "{stop:?}");
    assert!(stop.detail.starts_with("q1"));
    assert_eq!(report.last_volts, [0.0, 0.0]);
}

/// A controller of the test's own: the handshake by hand, then `n` commands of `volts`, one
/// per state received, then silence. Returns the robot's report.
fn quiet_controller(l: &Loaded, volts: [f64; 2], n: u64) -> RobotReport {
    let _one_at_a_time = serial();
    let (addr, handle) = robot(l, FaultInjection::default(), false);
    let s = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind");
    s.connect(addr).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(2)))
        .expect("timeout");
    let k = Key::LOOPBACK;
    let nonce = [3u8; 16];
    s.send(&HelloMsg { nonce }.encode(k.mac())).expect("hello");
    let mut buf = [0u8; MAX_LEN + 1];
    let n_recv = s.recv(&mut buf).expect("welcome");
    let w = WelcomeMsg::decode(&buf[..n_recv], k.mac()).expect("a welcome");
    let key = k.mac().session(w.session, &nonce, &w.robot);
    for seq in 1..=n {
        let c = CommandMsg {
            session: w.session,
            seq,
            t: 0.0,
            volts,
            flags: 0,
        };
        s.send(&c.encode(&key)).expect("command");
        let n_recv = s.recv(&mut buf).expect("a state");
        StateMsg::decode(&buf[..n_recv], &key, w.session).expect("an authentic state");
    }
    handle.join().expect("robot thread")
}

/// The controller goes quiet after 200 commands: the robot's own watchdog zeroes its command
/// within `robot_timeout_periods` periods of the last one (measured by its own record) and
/// holds it, latched.
#[test]
fn the_robot_stops_on_its_own_when_its_controller_goes_quiet() {
    let l = loaded("robot_timeout_periods = 20");
    let robot = quiet_controller(&l, [1.5, -1.0], 200);
    assert!(robot.latched_at.is_some(), "{robot:?}");
    let rows = &robot.rows;
    let last_ack = rows.iter().map(|r| r.ack).max().expect("rows");
    let first_with_last = rows.iter().position(|r| r.ack == last_ack).expect("row");
    let latched = rows
        .iter()
        .position(|r| r.event == Some(RobotEvent::Latched))
        .expect("a latched row");
    // The last command came during the period before `first_with_last`; zero from the
    // latched row on, at most 20 periods after that period.
    assert!(
        latched >= first_with_last && latched - (first_with_last - 1) <= 21,
        "{latched} {first_with_last}"
    );
    assert!(rows[latched..].iter().all(|r| r.u == [0.0, 0.0]));
    assert!(rows[..latched].iter().any(|r| r.u == [1.5, -1.0]));
    assert!(robot.ended.contains("no valid command"), "{}", robot.ended);
}

/// The controller's side against forged and replayed states: the test plays the robot (it
/// holds the key), and sends, in the session, a state under a made-up key with sequence
/// number 10¹², then an authentic one 10¹² ahead, then an authentic one, then that one again.
#[test]
fn forged_far_ahead_and_replayed_states_do_not_stall_the_controller() {
    use rt::Hardware;
    let robot = UdpSocket::bind("127.0.0.1:0").expect("bind");
    robot
        .set_read_timeout(Some(Duration::from_secs(2)))
        .expect("timeout");
    let k = Key::LOOPBACK;
    let mut hw = UdpRobot::connect(robot.local_addr().unwrap(), k.clone()).expect("connect");
    let mut buf = [0u8; MAX_LEN + 1];
    hw.poll().expect("poll"); // sends the hello
    let (n, controller) = robot.recv_from(&mut buf).expect("a hello");
    let hello = HelloMsg::decode(&buf[..n], k.mac()).expect("an authentic hello");
    let w = WelcomeMsg {
        session: 77,
        client: hello.nonce,
        robot: [5; 16],
        period: 0.001,
    };
    robot.send_to(&w.encode(k.mac()), controller).unwrap();
    let key = k.mac().session(77, &hello.nonce, &[5; 16]);
    // The controller confirms the session with its first command.
    let first = loop {
        hw.poll().expect("poll");
        let (n, _) = robot.recv_from(&mut buf).expect("a command");
        if let Ok(c) = CommandMsg::decode(&buf[..n], &key, 77) {
            break c;
        }
    };
    assert_eq!((first.seq, first.volts), (1, [0.0, 0.0]));
    let state = |seq: u64| StateMsg {
        session: 77,
        seq,
        t: 0.0,
        q: [0.5, 1.3],
        qd: [0.0; 2],
        y: [600.0, 500.0],
        frame_time: 0.0,
        frame: 0,
        ack: 1,
        flags: 0,
    };
    let made_up = rt::protocol::MacKey::new([9; 32]);
    let sends = [
        state(1_000_000_000_000).encode(&made_up).to_vec(),
        state(1_000_000_000_000).encode(&key).to_vec(),
        state(1).encode(&key).to_vec(),
        state(1).encode(&key).to_vec(),
    ];
    let mut fresh = Vec::new();
    for b in &sends {
        let before = hw.faults().received;
        robot.send_to(b, controller).unwrap();
        let mut got = false;
        for _ in 0..10_000_000 {
            if hw.faults().received > before {
                break;
            }
            got |= hw.poll().expect("poll");
            std::thread::yield_now();
        }
        fresh.push(got);
    }
    let f = hw.faults();
    assert_eq!(fresh, [false, false, true, false]);
    assert_eq!(f.unauthenticated, 1, "{f:?}");
    assert_eq!(f.out_of_window, 1, "{f:?}");
    assert_eq!(f.stale, 1, "{f:?}");
    assert_eq!(f.lost, 0, "the forged numbers left no gap: {f:?}");
    assert_eq!(hw.joints().map(|j| j.q), Some([0.5, 1.3]));
}

/// The controller refuses a robot whose welcome announces another control period (the
/// #23 review's L4): no session, and the poll says both periods.
#[test]
fn a_robot_at_another_control_period_opens_no_session() {
    use rt::Hardware;
    let robot = UdpSocket::bind("127.0.0.1:0").expect("bind");
    robot
        .set_read_timeout(Some(Duration::from_secs(2)))
        .expect("timeout");
    let k = Key::LOOPBACK;
    let mut hw = UdpRobot::connect(robot.local_addr().unwrap(), k.clone())
        .expect("connect")
        .expecting_period(0.001);
    let mut buf = [0u8; MAX_LEN + 1];
    hw.poll().expect("poll"); // sends the hello
    let (n, controller) = robot.recv_from(&mut buf).expect("a hello");
    let hello = HelloMsg::decode(&buf[..n], k.mac()).expect("an authentic hello");
    let w = WelcomeMsg {
        session: 9,
        client: hello.nonce,
        robot: [1; 16],
        period: 0.002,
    };
    robot.send_to(&w.encode(k.mac()), controller).unwrap();
    let mut refused = None;
    for _ in 0..10_000_000 {
        match hw.poll() {
            Err(e) => {
                refused = Some(e.0);
                break;
            }
            Ok(_) => std::thread::yield_now(),
        }
    }
    let e = refused.expect("the poll fails");
    assert!(e.contains("0.002 s") && e.contains("0.001 s"), "{e}");
    assert_eq!(hw.session(), None);
}

/// The library's `serve` refuses the all-zero key off loopback, as the CLI does (L1).
#[test]
fn serving_without_a_key_is_for_loopback_only() {
    use rt::virtual_robot::check_listen;
    let open: std::net::SocketAddr = "0.0.0.0:7000".parse().unwrap();
    let lo: std::net::SocketAddr = "127.0.0.1:7000".parse().unwrap();
    let e = check_listen(&Key::LOOPBACK, &open).unwrap_err().to_string();
    assert!(e.contains("needs a shared key"), "{e}");
    assert!(check_listen(&Key::LOOPBACK, &lo).is_ok());
    let key = Key::generate().expect("a key");
    assert!(check_listen(&key, &open).is_ok());
}
