//! The fixed-period loop: a thin real-time loop (sleep to the deadline, poll, the law,
//! write) around the runner's core ([`crate::core`]), on a [`Clock`]: the monotonic clock
//! for a robot, a [`VirtualClock`] for tests.

use crate::core::{Connect, Core, Observed, SafetyStop};
use crate::hardware::{FaultCounters, Hardware};
use crate::os::{RealtimeSetup, make_normal, make_realtime};
use crate::timing::{Histogram, Timing};
use scenario::DynServo;
use scenario::RuntimeSection;
use sim::{StepRecord, ThetaHat};
use std::cell::Cell;
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::{Duration, Instant};

/// Everything a run produced.
#[derive(Debug)]
pub struct RunReport {
    /// One record per control step (as `amca run` writes them; the truth columns y_true
    /// and τ are NaN: the controller does not see them).
    pub records: Vec<StepRecord>,
    /// Why it stopped early, if it did.
    pub stop: Option<SafetyStop>,
    /// Timing statistics.
    pub timing: Timing,
    /// What the OS granted.
    pub realtime: RealtimeSetup,
    /// The transport's counters at the end.
    pub faults: FaultCounters,
    /// Control step of the last new joint reading.
    pub last_fresh_step: u64,
    /// The last command written, V (zero after a stop: the safe hold).
    pub last_volts: [f64; 2],
    /// θ̂ at the end.
    pub final_theta_hat: Vec<f64>,
}

/// The time base of the loop: now, and sleeping until a deadline.
pub trait Clock {
    /// Time since the clock's origin.
    fn now(&self) -> Duration;
    /// Returns at `deadline` (or at once when it has passed); the last `spin` may be spent
    /// busy-waiting.
    fn sleep_until(&self, deadline: Duration, spin: Duration);
}

/// The monotonic clock ([`Instant`]), from its creation.
#[derive(Debug, Clone, Copy)]
pub struct MonotonicClock {
    origin: Instant,
}

impl MonotonicClock {
    /// A clock whose origin is now.
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for MonotonicClock {
    #[inline]
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }
    #[inline]
    fn sleep_until(&self, deadline: Duration, spin: Duration) {
        sleep_until(self.origin + deadline, spin);
    }
}

/// A clock that moves only when told: `sleep_until` jumps to the deadline, and a stand-in
/// arm may [`advance`](VirtualClock::advance) it (a slow poll, a slow law). Tests of the
/// runner on it are exact and do not depend on the machine's load.
#[derive(Debug, Default)]
pub struct VirtualClock {
    now: Cell<Duration>,
}

impl VirtualClock {
    /// At zero.
    pub fn new() -> Self {
        Self::default()
    }
    /// Moves the clock forward by `d`.
    pub fn advance(&self, d: Duration) {
        self.now.set(self.now.get() + d);
    }
}

impl Clock for VirtualClock {
    fn now(&self) -> Duration {
        self.now.get()
    }
    fn sleep_until(&self, deadline: Duration, _spin: Duration) {
        if deadline > self.now.get() {
            self.now.set(deadline);
        }
    }
}

/// The runner: a law called at a fixed period on absolute deadlines, with the limits of
/// [`RuntimeSection`].
#[derive(Debug, Clone)]
pub struct Runner {
    config: RuntimeSection,
    period: f64,
    duration: f64,
    frame_period: f64,
    latency_frames: u32,
    v_max: f64,
    interrupt: Option<&'static AtomicI32>,
}

/// Sleeps until `deadline`, the last `spin` busy-waiting.
#[inline]
pub fn sleep_until(deadline: Instant, spin: Duration) {
    let now = Instant::now();
    if deadline > now + spin {
        std::thread::sleep(deadline - now - spin);
    }
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

impl Runner {
    /// A runner for `scenario` (period, camera rate and latency, v_max) over `duration` s.
    pub fn new(config: RuntimeSection, scenario: &scenario::Scenario, duration: f64) -> Self {
        Self {
            v_max: config.max_volts.unwrap_or(scenario.v_max()),
            config,
            period: scenario.period(),
            duration,
            frame_period: 1.0 / scenario.frame_rate(),
            latency_frames: scenario.latency_frames(),
            interrupt: None,
        }
    }

    /// Stops the run (cause [`StopCause::Signal`](crate::StopCause::Signal)) at the first step after `flag` holds a
    /// non-zero signal number ([`crate::signals`] sets one from SIGINT, SIGTERM, SIGHUP).
    pub fn interrupted_by(mut self, flag: &'static AtomicI32) -> Self {
        self.interrupt = Some(flag);
        self
    }

    /// The configuration.
    pub fn config(&self) -> &RuntimeSection {
        &self.config
    }

    fn signal(&self) -> Option<i32> {
        self.interrupt
            .map(|f| f.load(Ordering::Relaxed))
            .filter(|&s| s != 0)
    }

    /// Runs the loop on the monotonic clock until the duration (robot time) is reached or
    /// a safety stop. Makes the calling thread real-time for the run (when allowed) and
    /// normal again after.
    pub fn run<H: Hardware>(&self, hw: &mut H, servo: &mut dyn DynServo) -> RunReport {
        self.run_on(&MonotonicClock::new(), hw, servo)
    }

    /// [`Runner::run`] on any clock (a [`VirtualClock`] in tests).
    pub fn run_on<C: Clock, H: Hardware>(
        &self,
        clock: &C,
        hw: &mut H,
        servo: &mut dyn DynServo,
    ) -> RunReport {
        let c = &self.config;
        let spin = Duration::from_micros(c.spin_us);
        let mut core = Core::new(
            c.clone(),
            self.period,
            self.duration,
            self.frame_period,
            self.latency_frames,
            self.v_max,
            clock.now(),
        );
        let mut records = Vec::with_capacity(usize::try_from(core.max_steps()).unwrap_or(0) + 2);
        let (mut jitter, mut period_jitter, mut law_time, mut io_time) = (
            Histogram::new(),
            Histogram::new(),
            Histogram::new(),
            Histogram::new(),
        );
        let period = Duration::from_secs_f64(self.period);
        let mut last_wake: Option<(u64, Duration)> = None;
        let realtime = make_realtime(c.realtime, c.priority, c.cpu);
        // Connect: poll until the first reading.
        let mut stop = loop {
            let polled = hw.poll();
            let ready = hw.joints().is_some() && hw.camera().is_some();
            match core.connecting(clock.now(), polled, ready, self.signal()) {
                Connect::Started => break None,
                Connect::Stop(s) => break Some(s),
                Connect::PollAt(t) => clock.sleep_until(t, Duration::ZERO),
            }
        };
        while stop.is_none() {
            let deadline = core.deadline();
            clock.sleep_until(deadline, spin);
            let woke = clock.now();
            let k = core.k();
            jitter.add(woke.saturating_sub(deadline));
            if let Some((k_prev, w)) = last_wake
                && k_prev + 1 == k
            {
                period_jitter.add((woke - w).abs_diff(period));
            }
            last_wake = Some((k, woke));
            let polled = hw.poll();
            let after_poll = clock.now();
            let mut io = after_poll - woke;
            let step =
                match core.observe(after_poll, polled, hw.joints(), hw.camera(), self.signal()) {
                    Observed::Law(step) => step,
                    Observed::Done => break,
                    Observed::Stop(s) => {
                        stop = Some(s);
                        break;
                    }
                };
            let theta_hat = ThetaHat::from_slice(servo.parameters());
            let law_start = clock.now();
            let out = servo.step(&step.measurement, &mut |_, _| {});
            law_time.add(clock.now() - law_start);
            let (v, cmd) = match core.command(&step, out) {
                Ok(vc) => vc,
                Err(s) => {
                    stop = Some(s);
                    break;
                }
            };
            let write_start = clock.now();
            let written = hw.write_volts(v);
            let done = clock.now();
            io += done - write_start;
            io_time.add(io);
            match core.written(done, &step, &cmd, theta_hat, v, written) {
                Ok(r) => records.push(r),
                Err(s) => stop = Some(s),
            }
        }
        // The safe hold: zero volts, then close the session.
        if hw.write_volts([0.0; 2]).is_ok() {
            core.held();
        }
        hw.close();
        if c.realtime {
            make_normal();
        }
        RunReport {
            records,
            stop,
            timing: Timing {
                period_us: self.period * 1e6,
                jitter: jitter.stats(),
                period_jitter: period_jitter.stats(),
                deadline_misses: core.misses(),
                law: law_time.stats(),
                io: io_time.stats(),
            },
            realtime,
            faults: hw.faults(),
            last_fresh_step: core.last_fresh_step(),
            last_volts: core.last_volts(),
            final_theta_hat: servo.parameters().to_vec(),
        }
    }
}
