//! The safety limits of the runner against an in-process stand-in arm (no sockets): each
//! limit, when crossed, stops the run with its cause and leaves zero volts commanded.

use rt::{FaultCounters, Frame, Hardware, HardwareError, Joints, Runner, StopCause};
use scenario::RuntimeSection;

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
        self.written.push(volts);
        Ok(())
    }
    fn faults(&self) -> FaultCounters {
        FaultCounters::default()
    }
}

fn run(config: RuntimeSection, arm: &mut Held) -> rt::RunReport {
    let scenario = scenario::Scenario::from_toml("").expect("default scenario");
    let mut servo = scenario.servo().expect("servo");
    let config = RuntimeSection {
        realtime: false,
        ..config
    };
    Runner::new(config, &scenario, 0.5).run(arm, servo.as_mut())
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
        max_joint_speed: 1.0,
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
