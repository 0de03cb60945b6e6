//! The safety limits and watchdogs of the runner against an in-process stand-in arm (no
//! sockets), on a virtual clock: each limit, when crossed, stops the run with its cause at
//! the step the limit says, exactly, and leaves zero volts commanded. Nothing here depends
//! on the machine's load.

use rt::{
    Clock, FaultCounters, Frame, Hardware, HardwareError, Joints, Runner, StopCause, VirtualClock,
};
use scenario::RuntimeSection;
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::Duration;

/// An arm held at `q`, its camera showing `y`; one new reading per poll, on a logical
/// clock advancing by h per poll.
struct Held {
    h: f64,
    polls: u64,
    q: [f64; 2],
    qd: [f64; 2],
    y: [f64; 2],
    frames_stop_at: Option<u64>,
    fail_at: Option<u64>,
    /// No new reading from this poll on (the link went quiet).
    quiet_from: Option<u64>,
    /// At this poll, the signal flag is set.
    signal_at: Option<(u64, &'static AtomicI32)>,
    /// Writes that take this long on the clock (a slow amplifier), by write index.
    slow_write: Option<(usize, Duration)>,
    clock: Option<&'static VirtualClock>,
    written: Vec<[f64; 2]>,
}

impl Held {
    fn new(q: [f64; 2]) -> Self {
        Self {
            h: 0.001,
            polls: 0,
            q,
            qd: [0.0; 2],
            y: [600.0, 500.0],
            frames_stop_at: None,
            fail_at: None,
            quiet_from: None,
            signal_at: None,
            slow_write: None,
            clock: None,
            written: Vec::new(),
        }
    }
    fn t(&self) -> f64 {
        self.polls.saturating_sub(1) as f64 * self.h
    }
}

impl Hardware for Held {
    fn poll(&mut self) -> Result<bool, HardwareError> {
        if self.fail_at == Some(self.polls) {
            return Err(HardwareError("amplifier 2 tripped".into()));
        }
        if let Some((at, flag)) = self.signal_at
            && at == self.polls
        {
            flag.store(libc_sigterm(), Ordering::Relaxed);
        }
        if self.quiet_from.is_some_and(|q| self.polls >= q) {
            return Ok(false);
        }
        self.polls += 1;
        Ok(true)
    }
    fn joints(&self) -> Option<Joints> {
        (self.polls > 0).then(|| Joints {
            t: self.t(),
            q: self.q,
            qd: self.qd,
        })
    }
    fn camera(&self) -> Option<Frame> {
        let mut n = (self.t() * 33.0 + 1e-9).floor() as u64;
        if let Some(s) = self.frames_stop_at {
            n = n.min(s);
        }
        (self.polls > 0).then(|| Frame {
            y: self.y,
            capture_time: n as f64 / 33.0,
            number: n,
        })
    }
    fn write_volts(&mut self, volts: [f64; 2]) -> Result<(), HardwareError> {
        if let (Some((i, d)), Some(c)) = (self.slow_write, self.clock)
            && i == self.written.len()
        {
            c.advance(d);
        }
        self.written.push(volts);
        Ok(())
    }
    fn faults(&self) -> FaultCounters {
        FaultCounters::default()
    }
}

/// SIGTERM's number on Linux.
fn libc_sigterm() -> i32 {
    15
}

/// A virtual clock for one test (leaked: the stand-in arm holds it too).
fn clock() -> &'static VirtualClock {
    Box::leak(Box::new(VirtualClock::new()))
}

fn run(config: RuntimeSection, arm: &mut Held) -> rt::RunReport {
    run_with(Runner::new(no_rt(config), &scenario(), 0.5), arm)
}

fn no_rt(config: RuntimeSection) -> RuntimeSection {
    RuntimeSection {
        realtime: false,
        ..config
    }
}

fn scenario() -> scenario::Scenario {
    scenario::Scenario::from_toml("").expect("default scenario")
}

fn run_with(runner: Runner, arm: &mut Held) -> rt::RunReport {
    let mut servo = scenario().servo().expect("servo");
    let c = arm.clock.unwrap_or_else(clock);
    runner.run_on(c, arm, servo.as_mut())
}

fn stopped(arm: &Held, report: &rt::RunReport, cause: StopCause) {
    let stop = report.stop.as_ref().expect("a safety stop");
    assert_eq!(stop.cause, cause, "{stop:?}");
    assert_eq!(
        arm.written.last(),
        Some(&[0.0, 0.0]),
        "the safe hold is zero volts"
    );
    assert_eq!(report.last_volts, [0.0, 0.0]);
}

#[test]
fn a_held_arm_within_its_limits_runs_to_the_end() {
    let mut arm = Held::new([0.5, 1.3]);
    let report = run(RuntimeSection::default(), &mut arm);
    assert_eq!(report.stop, None);
    assert!(report.records.len() > 100);
}

#[test]
fn near_the_singularity_q2_0_the_guard_stops() {
    let mut arm = Held::new([0.5, 0.01]);
    let report = run(RuntimeSection::default(), &mut arm);
    stopped(&arm, &report, StopCause::Singularity);
    assert!(report.records.is_empty(), "no command before the guard");
}

#[test]
fn a_voltage_limit_below_the_command_stops() {
    let mut arm = Held::new([0.5, 1.3]);
    let config = RuntimeSection {
        max_volts: Some(1e-6),
        ..RuntimeSection::default()
    };
    let report = run(config, &mut arm);
    stopped(&arm, &report, StopCause::VoltageLimit);
}

#[test]
fn a_slew_limit_below_the_command_change_stops() {
    let mut arm = Held::new([0.5, 1.3]);
    let config = RuntimeSection {
        max_slew: 1e-6,
        ..RuntimeSection::default()
    };
    let report = run(config, &mut arm);
    stopped(&arm, &report, StopCause::SlewLimit);
}

#[test]
fn a_hardware_fault_stops() {
    let mut arm = Held::new([0.5, 1.3]);
    arm.fail_at = Some(50);
    let report = run(RuntimeSection::default(), &mut arm);
    stopped(&arm, &report, StopCause::HardwareFault);
    assert!(report.stop.expect("stop").detail.contains("tripped"));
}

#[test]
fn a_speed_limit_stops() {
    let mut arm = Held::new([0.5, 1.3]);
    arm.qd = [0.0, -2.0];
    let config = RuntimeSection {
        stop_joint_speed: 1.0,
        ..RuntimeSection::default()
    };
    let report = run(config, &mut arm);
    stopped(&arm, &report, StopCause::JointSpeed);
    assert!(report.stop.expect("stop").detail.starts_with("|qd2|"));
}

#[test]
fn frames_that_stop_coming_trip_the_camera_watchdog_at_its_limit() {
    let mut arm = Held::new([0.5, 1.3]);
    arm.frames_stop_at = Some(3);
    let config = RuntimeSection {
        camera_timeout_frames: 4.0,
        ..RuntimeSection::default()
    };
    let report = run(config, &mut arm);
    stopped(&arm, &report, StopCause::CameraWatchdog);
    let stop = report.stop.expect("stop");
    // The last frame is captured at 3/33 s; the stop comes once it is more than 4 frame
    // periods old (robot clock of the stand-in: exact).
    let limit = 3.0 / 33.0 + 4.0 / 33.0;
    assert!(stop.t > limit && stop.t <= limit + 0.001 + 1e-9, "{stop:?}");
}

#[test]
fn a_link_gone_quiet_trips_the_hardware_watchdog_at_exactly_its_limit() {
    let mut arm = Held::new([0.5, 1.3]);
    arm.quiet_from = Some(100);
    let config = RuntimeSection {
        hardware_timeout_periods: 7,
        ..RuntimeSection::default()
    };
    let report = run(config, &mut arm);
    stopped(&arm, &report, StopCause::HardwareWatchdog);
    let stop = report.stop.expect("stop");
    // Poll 1 connects; steps 0..=98 get readings 2..=100; the last fresh step is 98, and
    // the watchdog trips when more than 7 periods have passed since: step 98 + 8.
    assert_eq!(report.last_fresh_step, 98);
    assert_eq!(stop.step, 98 + 8, "{stop:?}");
    assert!(
        stop.detail.contains("for 8 control periods (limit 7)"),
        "{stop:?}"
    );
    assert_eq!(
        report.records.len(),
        98 + 8,
        "a command every step until the stop"
    );
}

#[test]
fn no_reading_ends_the_connect_phase_at_its_timeout() {
    let mut arm = Held::new([0.5, 1.3]);
    arm.quiet_from = Some(0);
    let c = clock();
    arm.clock = Some(c);
    let config = RuntimeSection {
        connect_timeout: 0.01,
        ..RuntimeSection::default()
    };
    let report = run(config, &mut arm);
    assert_eq!(
        report.stop.as_ref().map(|s| s.cause),
        Some(StopCause::NoConnection)
    );
    // Polled every 50 µs until the clock passed 10 ms: 201 polls, the last at 10.05 ms.
    assert_eq!(c.now(), Duration::from_micros(10_050));
    assert!(report.records.is_empty());
    assert_eq!(arm.written, vec![[0.0, 0.0]], "only the safe hold");
}

#[test]
fn a_step_that_overruns_skips_and_counts_the_deadlines_it_missed() {
    let mut arm = Held::new([0.5, 1.3]);
    let c = clock();
    arm.clock = Some(c);
    // The 11th write takes 2.5 periods: the deadlines of steps 11 and 12 have passed.
    arm.slow_write = Some((10, Duration::from_micros(2_500)));
    let report = run(RuntimeSection::default(), &mut arm);
    assert_eq!(report.stop, None, "a late step is not the robot's fault");
    assert_eq!(report.timing.deadline_misses, 2);
    assert_eq!(
        report.timing.jitter.max_us, 0.0,
        "the virtual clock wakes on time"
    );
    // Robot time is the stand-in's (one reading per poll, the first at connect): a record
    // per step taken until it reaches 0.5 s, skipped deadlines or not.
    assert_eq!(report.records.len(), 499);
}

#[test]
fn a_signal_stops_the_run_at_the_next_step_with_zero_volts() {
    let flag: &'static AtomicI32 = Box::leak(Box::new(AtomicI32::new(0)));
    let mut arm = Held::new([0.5, 1.3]);
    arm.signal_at = Some((60, flag));
    let report = run_with(
        Runner::new(no_rt(RuntimeSection::default()), &scenario(), 0.5).interrupted_by(flag),
        &mut arm,
    );
    stopped(&arm, &report, StopCause::Signal);
    let stop = report.stop.expect("stop");
    assert_eq!(stop.step, 59, "{stop:?}");
    assert!(stop.detail.starts_with("SIGTERM (15)"), "{stop:?}");
    assert_eq!(report.records.len(), 59);
}

/// The runner on the virtual clock against the virtual robot's physics in lockstep (each
/// command held over its period, as the offline simulation holds it) reproduces the
/// offline simulation: the runner's time base, checks and records add nothing.
#[test]
fn the_runner_in_lockstep_with_the_robot_physics_reproduces_the_offline_run() {
    let sc = scenario::Scenario::from_toml("task.duration = 4.0\n[runtime]\nrealtime = false\n")
        .expect("scenario");
    let mut series = sim::Series::new(1, sc.steps() as usize);
    assert!(scenario::run(&sc, &mut series).is_ok());
    let mut arm = rt::virtual_robot::Lockstep::new(&sc, sc.frame_pipeline().expect("pipeline"));
    let mut servo = sc.servo().expect("servo");
    let report = Runner::new(sc.runtime().clone(), &sc, sc.duration()).run_on(
        &VirtualClock::new(),
        &mut arm,
        servo.as_mut(),
    );
    assert_eq!(report.stop, None, "{:?}", report.stop);
    assert_eq!(report.records.len(), series.rows.len());
    let mut dev = 0.0f64;
    for (a, b) in report.records.iter().zip(&series.rows) {
        assert_eq!(a.t, b.t);
        for i in 0..2 {
            dev = dev
                .max((a.y[i] - b.y[i]).abs())
                .max((a.u[i] - b.u[i]).abs());
        }
    }
    assert!(dev <= 1e-9, "max deviation from the offline run {dev}");
}

/// docs/deploy.md's table of robot.csv is the schema's ([`rt::virtual_robot::ROBOT_COLUMNS`]).
#[test]
fn the_deploy_guide_lists_robot_csv_columns_from_the_schema() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/deploy.md"))
        .expect("docs/deploy.md");
    let table = rt::virtual_robot::robot_columns_markdown();
    if !doc.contains(&table) {
        std::fs::write(
            concat!(env!("CARGO_TARGET_TMPDIR"), "/robot_columns.md"),
            &table,
        )
        .ok();
        panic!("docs/deploy.md must contain robot.csv's table:\n{table}");
    }
}
