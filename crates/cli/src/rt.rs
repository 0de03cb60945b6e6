//! `amca virtual-robot` and `amca drive`: the real-time runner against a robot over UDP
//! (crate `rt`; protocol and safety limits in docs/deploy.md).

use crate::Failure;
use ::rt::virtual_robot::{FaultInjection, RobotConfig};
use ::rt::{Key, Loaded, RunReport, Runner, UdpRobot};
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// `amca keygen`.
#[derive(clap::Args)]
pub struct KeygenArgs {
    /// The key file to create (refused if it exists).
    file: PathBuf,
}

/// Writes a new key file.
pub fn keygen(a: &KeygenArgs) -> Result<(), Failure> {
    Key::write_new(&a.file).map_err(|e| match e {
        ::rt::KeyError::Io { ref source, .. }
            if source.kind() == std::io::ErrorKind::AlreadyExists =>
        {
            Failure::input(format!(
                "{}: exists; a key is never replaced (remove it, or choose another name)",
                a.file.display()
            ))
        }
        e => Failure::output(e),
    })?;
    say!(
        "wrote {} (mode 0600): give it to both sides with --key {}",
        a.file.display(),
        a.file.display()
    );
    Ok(())
}

/// The link's key: `--key FILE`, or none (loopback only, with a warning). `addr` is the
/// address served or driven.
fn link_key(key: Option<&Path>, addr: &SocketAddr, flag: &str) -> Result<Key, Failure> {
    match key {
        Some(path) => Key::load(path).map_err(Failure::input),
        None if ::rt::allowed_without_key(addr) => {
            eprintln!(
                "warning: no --key: the link to {addr} is not authenticated (any local process may join it); loopback only. `amca keygen FILE`, then --key FILE on both sides."
            );
            Ok(Key::LOOPBACK)
        }
        None => Err(Failure::input(format!(
            "{flag} {addr}: not a loopback address, and no --key: a link off this machine needs a shared key (`amca keygen FILE`, then --key FILE on both sides)"
        ))),
    }
}

/// `amca virtual-robot`.
#[derive(clap::Args)]
pub struct VirtualRobotArgs {
    /// The scenario file (TOML; of its `[runtime]` section only `robot_timeout_periods`, the
    /// robot's own watchdog, is read here).
    scenario: PathBuf,
    /// UDP address to serve on, e.g. 127.0.0.1:49152.
    #[arg(long)]
    listen: String,
    /// The link's shared key (`amca keygen`); without it, loopback only.
    #[arg(long, value_name = "FILE")]
    key: Option<PathBuf>,
    /// Output folder for the robot's own record: robot.csv (one row per control period) and
    /// robot.json (what it saw), committed when the session ends.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the record in an --out folder that is not empty.
    #[arg(long)]
    force: bool,
    /// Override a scenario value by its TOML path.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Fault injection: fraction of state datagrams dropped (0–1).
    #[arg(long, default_value_t = 0.0)]
    drop: f64,
    /// Fault injection: fraction of state datagrams delayed by --delay-ms.
    #[arg(long, default_value_t = 0.0)]
    delay_fraction: f64,
    /// Fault injection: the delay, ms.
    #[arg(long, default_value_t = 0.0)]
    delay_ms: f64,
    /// Fault injection: no new camera frame from this robot time on, s.
    #[arg(long)]
    freeze_camera_at: Option<f64>,
    /// Fault injection: go silent and exit at this robot time, s (as if killed).
    #[arg(long)]
    stop_at: Option<f64>,
    /// Fault injection: a garbage datagram every N periods (0 = never).
    #[arg(long, default_value_t = 0)]
    garbage_every: u64,
    /// Seed of the fault draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Apply each command from the start of the period it arrives in (the offline
    /// simulation's timing; for verification).
    #[arg(long)]
    zero_latency: bool,
    /// Try SCHED_FIFO, mlockall and CPU pinning for the robot.
    #[arg(long)]
    realtime: bool,
    /// End the session after this long without a command (also the wait for the first), s.
    #[arg(long, default_value_t = 10.0)]
    idle_timeout: f64,
}

/// `amca drive`.
#[derive(clap::Args)]
pub struct DriveArgs {
    /// The scenario file (TOML, with an optional `[runtime]` section).
    scenario: PathBuf,
    /// The robot's UDP address.
    #[arg(long)]
    robot: String,
    /// The link's shared key (`amca keygen`); without it, loopback only.
    #[arg(long, value_name = "FILE")]
    key: Option<PathBuf>,
    /// Robot time to run, s (default: the scenario's duration).
    #[arg(long)]
    duration: Option<f64>,
    /// Output folder. Default: a new folder runs/<scenario>-<n> for every run.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the run in an --out folder that is not empty.
    #[arg(long)]
    force: bool,
    /// Override a scenario value by its TOML path.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Also write the record as one MCAP log (for Foxglove; topics in docs/mcap.md; no
    /// truth and no frames: the controller sees neither). Written atomically.
    #[arg(long, value_name = "FILE")]
    mcap: Option<PathBuf>,
}

/// Output could not be written (exit code 4).
fn output(e: impl Into<Box<dyn std::error::Error>>) -> Failure {
    Failure::output(e)
}

fn load(path: &Path, set: &[String]) -> Result<Loaded, Failure> {
    // Bounded like every scenario read (scenario::input), `[runtime]` validated with the rest.
    let (file, scenario) = scenario::Scenario::load_file(path, set)
        .map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
    Ok(Loaded { file, scenario })
}

fn address(s: &str, what: &str) -> Result<SocketAddr, Failure> {
    s.to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .ok_or_else(|| Failure::input(format!("{what}: not a UDP address: {s:?}")))
}

fn fraction(v: f64, what: &str) -> Result<f64, Failure> {
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(Failure::input(format!("{what} must be in [0, 1], got {v}")))
    }
}

fn seconds(v: f64, what: &str) -> Result<f64, Failure> {
    if v.is_finite() && (0.0..=86_400.0).contains(&v) {
        Ok(v)
    } else {
        Err(Failure::input(format!(
            "{what} must be in [0, 86400] s, got {v}"
        )))
    }
}

/// Serves one session of the scenario's true plant and camera; prints what it saw.
pub fn virtual_robot(a: &VirtualRobotArgs) -> Result<(), Failure> {
    let l = load(&a.scenario, &a.set)?;
    let faults = FaultInjection {
        drop: fraction(a.drop, "--drop")?,
        delay_fraction: fraction(a.delay_fraction, "--delay-fraction")?,
        delay: Duration::from_secs_f64(seconds(a.delay_ms, "--delay-ms")? / 1e3),
        freeze_camera_at: a
            .freeze_camera_at
            .map(|t| seconds(t, "--freeze-camera-at"))
            .transpose()?,
        stop_at: a.stop_at.map(|t| seconds(t, "--stop-at")).transpose()?,
        garbage_every: a.garbage_every,
        seed: a.seed,
    };
    let idle = seconds(a.idle_timeout, "--idle-timeout")?;
    if idle <= 0.0 {
        return Err(Failure::input("--idle-timeout must be > 0"));
    }
    let addr = address(&a.listen, "--listen")?;
    let key = link_key(a.key.as_deref(), &addr, "--listen")?;
    // the robot's own record, as `amca run` writes a folder: locked while written
    if let Some(out) = a.out.as_deref() {
        crate::rundir::output_folder(Some(out), a.force, &a.scenario)?;
    }
    let folder = a
        .out
        .as_deref()
        .map(records::OutputDir::lock)
        .transpose()
        .map_err(Failure::output)?;
    let config = RobotConfig {
        faults,
        key,
        idle_timeout: Duration::from_secs_f64(idle),
        max_duration: 86_400.0,
        zero_latency: a.zero_latency,
        realtime: a.realtime,
        cpu: None,
        record: folder.is_some(),
    };
    let socket = UdpSocket::bind(addr)
        .map_err(|e| Failure::input(format!("cannot listen on {addr}: {e}")))?;
    if addr.ip().is_unspecified() {
        eprintln!(
            "note: listening on every interface ({addr}); only holders of the key can open a session"
        );
    }
    eprintln!(
        "virtual robot on {addr}: h = {} ms, {} Hz camera; waiting for a controller",
        l.scenario.period() * 1e3,
        l.scenario.frame_rate()
    );
    let pipeline = l.pipeline().map_err(Failure::simulation)?;
    let report = ::rt::virtual_robot::serve(&l.scenario, &socket, pipeline, &config)
        .map_err(Failure::simulation)?;
    let json = serde_json::to_string_pretty(&report).map_err(Failure::simulation)?;
    if let (Some(folder), Some(out)) = (folder, a.out.as_deref()) {
        let staged = vec![
            folder
                .create_with(
                    "robot.csv",
                    ::rt::virtual_robot::robot_csv(&report.rows).as_bytes(),
                )
                .map_err(Failure::output)?,
            folder
                .create_with("robot.json", format!("{json}\n").as_bytes())
                .map_err(Failure::output)?,
        ];
        folder.commit(staged).map_err(Failure::output)?;
        eprintln!(
            "wrote {} and {}",
            out.join("robot.csv").display(),
            out.join("robot.json").display()
        );
    }
    say!("{json}");
    Ok(())
}

/// `amca drive`'s summary.json: the summary of `amca run` ([`sim::Summary`], the same
/// accumulator and verdict, judged on the measured feature since the truth is not seen),
/// and what only a robot run has.
#[derive(serde::Serialize)]
struct DriveSummary<'a> {
    #[serde(flatten)]
    summary: sim::Summary,
    safety_stop: Option<&'a ::rt::SafetyStop>,
    robot_time: f64,
    last_volts: [f64; 2],
    timing: &'a ::rt::Timing,
    realtime: &'a ::rt::RealtimeSetup,
    hardware: &'a ::rt::FaultCounters,
    runtime: &'a ::scenario::RuntimeSection,
    /// What each θ̂ entry is (`Scenario::parameters_json`, as in `amca run`'s summary).
    parameters: serde_json::Value,
}

fn drive_summary<'a>(
    l: &'a Loaded,
    r: &'a RunReport,
    duration: f64,
    wall: f64,
) -> DriveSummary<'a> {
    let sc = &l.scenario;
    let target = sc.target();
    let context = sim::VerdictContext {
        duration,
        measured_position: true,
        ..sc.verdict_context()
    };
    let mut acc = sim::SummaryAccumulator::new(sc.t_f(), [target[0], target[1]])
        .tracking(sc.tracking())
        .with_verdict(*sc.verdict_criteria(), context);
    for s in &r.records {
        acc.add(s);
    }
    let failure = r.stop.as_ref().map(|s| {
        (
            format!("safety stop: {}", s.detail),
            sim::FailureCause::SafetyStop,
            s.t,
        )
    });
    let mut summary = acc.finish(sc.period(), sc.true_parameters(), failure, wall);
    if r.stop.is_some() {
        summary.status = sim::RunStatus::SafetyStop;
    }
    DriveSummary {
        summary,
        safety_stop: r.stop.as_ref(),
        robot_time: r.records.last().map_or(0.0, |s| s.t),
        last_volts: r.last_volts,
        timing: &r.timing,
        realtime: &r.realtime,
        hardware: &r.faults,
        runtime: l.runtime(),
        parameters: sc.parameters_json(),
    }
}

/// Runs the scenario's law against the robot at `--robot`; writes run.csv and
/// summary.json; exit code 5 on a safety stop.
pub fn drive(a: &DriveArgs) -> Result<(), Failure> {
    let l = load(&a.scenario, &a.set)?;
    let duration = match a.duration {
        None => l.scenario.duration(),
        Some(d) if d.is_finite() && d > 0.0 && d <= 3600.0 => d,
        Some(d) => {
            return Err(Failure::input(format!(
                "--duration must be in (0, 3600] s, got {d}"
            )));
        }
    };
    let steps = duration / l.scenario.period();
    if steps > ::rt::MAX_RECORDED_STEPS as f64 {
        return Err(Failure::input(format!(
            "--duration {duration} s is {steps:.0} control periods; the runner records at most {}",
            ::rt::MAX_RECORDED_STEPS
        )));
    }
    let addr = address(&a.robot, "--robot")?;
    let key = link_key(a.key.as_deref(), &addr, "--robot")?;
    // the output folder as `amca run` writes one: locked while written, committed together
    let out = crate::rundir::output_folder(a.out.as_deref(), a.force, &a.scenario)?;
    let folder = records::OutputDir::lock(&out).map_err(Failure::output)?;
    let mut log = match &a.mcap {
        Some(p) => Some(crate::mcap::create(
            p,
            &out,
            &l.file,
            &l.scenario,
            "amca drive",
            false,
            false,
        )?),
        None => None,
    };
    // SIGINT, SIGTERM, SIGHUP: the runner stops at its next step (zero volts, STOP), and the
    // record below is committed.
    let interrupt = ::rt::signals::install()
        .map_err(|e| Failure::input(format!("cannot install the signal handlers: {e}")))?;
    let mut hw = UdpRobot::connect(addr, key)
        .map_err(|e| Failure::input(format!("cannot open a UDP socket to {addr}: {e}")))?
        .expecting_period(l.scenario.period());
    let mut servo = l
        .scenario
        .servo()
        .map_err(|e| Failure::input(format!("cannot build the controller: {e}")))?;
    eprintln!(
        "driving {addr} for {duration} s of robot time (SIGINT, SIGTERM or SIGHUP: zero volts, the session stopped, the record committed)"
    );
    let start = Instant::now();
    let report = Runner::new(l.runtime().clone(), &l.scenario, duration)
        .interrupted_by(interrupt)
        .run(&mut hw, servo.as_mut());
    let wall = start.elapsed().as_secs_f64();
    // run.csv, the columns of `amca run` (yt and tau are NaN: the controller does not see them).
    let mut rec = sim::CsvRecorder::new(Vec::new(), l.scenario.n_theta(), l.scenario.decimation());
    for s in &report.records {
        sim::Recorder::record(&mut rec, s).map_err(output)?;
    }
    let csv = rec.finish().map_err(output)?;
    let summary = drive_summary(&l, &report, duration, wall);
    let json = serde_json::to_string_pretty(&summary).map_err(output)?;
    // The resolved scenario beside them, as `amca run` writes it: plot, view and compare
    // then draw this arm, camera and V_max, not the defaults.
    let resolved = scenario::resolved::to_commented_toml(&l.file);
    let staged = vec![
        folder
            .create_with("run.csv", &csv)
            .map_err(Failure::output)?,
        folder
            .create_with("summary.json", format!("{json}\n").as_bytes())
            .map_err(Failure::output)?,
        folder
            .create_with("scenario.toml", resolved.as_bytes())
            .map_err(Failure::output)?,
    ];
    folder.commit(staged).map_err(Failure::output)?;
    if let (Some(mut log), Some(p)) = (log.take(), &a.mcap) {
        // the rows of run.csv: every record.decimation-th step
        let mut rec = log.recorder(l.scenario.decimation());
        for s in &report.records {
            sim::Recorder::record(&mut rec, s).map_err(output)?;
        }
        let error = rec.take_error();
        let json = serde_json::to_value(&summary).map_err(output)?;
        crate::mcap::commit(log, p, &json, error)?;
    }
    if let Some(s) = report.stop.as_ref()
        && s.cause == ::rt::StopCause::NoConnection
    {
        // Nothing ran: no table of zeros, no final error of NaN.
        say!(
            "wrote {}, {} and {} (no step was taken)",
            out.join("run.csv").display(),
            out.join("summary.json").display(),
            out.join("scenario.toml").display()
        );
        return Err(Failure::new(
            crate::exit::Exit::SafetyStop,
            format!(
                "safety stop before the first step: {:?}: {}; is `amca virtual-robot` (or the robot) listening on {addr}, with the same --key?",
                s.cause, s.detail
            ),
        ));
    }
    say!(
        "{} steps, robot time {:.3} s, final |e| = ({:.3}, {:.3}) px",
        report.records.len(),
        report.records.last().map_or(0.0, |s| s.t),
        summary.summary.final_abs_error[0],
        summary.summary.final_abs_error[1],
    );
    crate::tune::print_verdict(&summary.summary.verdict);
    say!("{}", report.timing.table());
    say!(
        "real-time: SCHED_FIFO {}; mlockall {}; pinning {}; timer slack {}",
        report.realtime.sched_fifo,
        report.realtime.mlockall,
        report.realtime.cpu_pinning,
        report.realtime.timer_slack
    );
    let f = report.faults;
    say!(
        "datagrams: {} received, {} accepted, {} lost, {} stale, {} out of window, {} unauthenticated, {} of another session, {} malformed, {} wrong version",
        f.received,
        f.accepted,
        f.lost,
        f.stale,
        f.out_of_window,
        f.unauthenticated,
        f.wrong_session,
        f.malformed,
        f.wrong_version
    );
    say!(
        "wrote {}, {} and {}",
        out.join("run.csv").display(),
        out.join("summary.json").display(),
        out.join("scenario.toml").display()
    );
    match report.stop {
        None => Ok(()),
        Some(s) => Err(Failure::new(
            crate::exit::Exit::SafetyStop,
            format!(
                "safety stop at t = {:.4} s (step {}): {:?}: {}; zero volts commanded",
                s.t, s.step, s.cause, s.detail
            ),
        )),
    }
}
