//! A skeleton of a [`rt::Hardware`] implementation for a real arm. Replace the bodies
//! marked `REAL ARM:` with the calls of your drive's SDK, encoder card and camera
//! grabber; everything else (the period, the law, the limits, the statistics) is the
//! runner's.
//!
//! The arm's side must also stop on its own: zero the command after
//! `runtime.robot_timeout_periods` periods without one, latched (docs/deploy.md).
//!
//! Runs as is against a stand-in that holds the arm still: `cargo run -p rt --example
//! skeleton`.

use rt::{FaultCounters, Frame, Hardware, HardwareError, Joints, Runner};
use scenario::RuntimeSection;
use std::time::Instant;

/// Your arm: the handles to its encoders, amplifiers and camera.
struct MyArm {
    start: Instant,
    joints: Option<Joints>,
    frame: Option<Frame>,
    faults: FaultCounters,
}

impl MyArm {
    fn open() -> Self {
        // REAL ARM: open the encoder card, enable the amplifiers (zero command first),
        // start the camera's feature tracker (a thread that publishes the newest
        // centroid and its capture time, e.g. through a triple buffer).
        Self {
            start: Instant::now(),
            joints: None,
            frame: None,
            faults: FaultCounters::default(),
        }
    }
}

impl Hardware for MyArm {
    fn poll(&mut self) -> Result<bool, HardwareError> {
        let t = self.start.elapsed().as_secs_f64();
        // REAL ARM: read q from the encoders (rad, in the model's convention: q2 relative
        // to link 1), q̇ from the drive or a filtered difference; check the drive's fault
        // word and return Err(HardwareError(..)) on an amplifier trip or e-stop.
        self.joints = Some(Joints {
            t,
            q: [0.5, 1.3],
            qd: [0.0, 0.0],
        });
        // REAL ARM: take the newest tracked feature (px) with its capture time on the
        // same clock as `t` (the camera's timestamp, not the time you read it).
        let n = (t * 33.0).floor();
        self.frame = Some(Frame {
            y: [600.0, 500.0],
            capture_time: n / 33.0,
            number: n as u64,
        });
        self.faults.received += 1;
        self.faults.accepted += 1;
        Ok(true)
    }

    fn joints(&self) -> Option<Joints> {
        self.joints
    }

    fn camera(&self) -> Option<Frame> {
        self.frame
    }

    fn write_volts(&mut self, volts: [f64; 2]) -> Result<(), HardwareError> {
        // REAL ARM: write the two amplifier set-points (V); the runner has already
        // checked them against max_volts and max_slew.
        let _ = volts;
        Ok(())
    }

    fn faults(&self) -> FaultCounters {
        self.faults
    }

    fn close(&mut self) {
        // REAL ARM: zero command (already written by the runner), then engage the brakes
        // and disable the amplifiers.
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scenario = scenario::Scenario::from_toml("")?;
    let mut servo = scenario.servo()?;
    let config = RuntimeSection {
        realtime: false,
        ..RuntimeSection::default()
    };
    let mut arm = MyArm::open();
    let report = Runner::new(config, &scenario, 0.2).run(&mut arm, servo.as_mut());
    println!("{} steps, stop: {:?}", report.records.len(), report.stop);
    println!("{}", report.timing.table());
    Ok(())
}
