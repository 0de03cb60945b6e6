//! `amca`: run, check and inspect AMCA visual-servoing scenarios.
//!
//! This binary is the one error sink of the workspace: every command returns a
//! `Result`, and `main` prints the error with its chain of causes on stderr and maps it
//! to an exit code (0 success, 1 the simulation failed, 2 bad input).

mod model;
mod rt;
mod track;
mod sweep;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    name = "amca",
    version,
    about = "AMCA adaptive 2D visual servoing: simulate, check and inspect scenarios"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario; write run.csv and summary.json to --out and print the summary.
    Run {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Override a scenario value by its TOML path, e.g. --set gains.k_p[0]=8.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Validate a scenario and print it resolved (every default filled in).
    Check {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Override a scenario value by its TOML path.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Print the default scenario (the spec's reference task) as commented TOML.
    Scenario,
    /// Print H, C, g, D, Ḣ, J, θ and Y(q, q̇, v, a) of the arm at one state.
    Model(model::ModelArgs),
    /// Run a sweep (many runs of one scenario, values varied by TOML path) in parallel, or
    /// one shard of it; write runs.csv (one row per run), summary.md and manifest.json.
    Sweep(sweep::SweepArgs),
    /// Merge the shard folders of one sweep into what the unsharded sweep writes.
    Merge(sweep::MergeArgs),
    /// Serve a scenario's true plant and camera in real time over UDP (the robot side of
    /// `amca drive`; protocol in docs/deploy.md), with optional fault injection.
    VirtualRobot(rt::VirtualRobotArgs),
    /// Drive a robot over UDP with the scenario's controller in real time; write run.csv and
    /// summary.json (with timing) to --out. Exit code 5 on a safety stop.
    Drive(rt::DriveArgs),
    /// Track the target's centroid (spec 5.2) through image files; write CSV
    /// frame,file,u,v,area,status.
    Track(track::TrackArgs),
}

/// A failure and its exit code.
pub struct Failure {
    code: u8,
    error: Box<dyn std::error::Error>,
}

impl Failure {
    /// Bad input (exit code 2).
    pub fn input(e: impl Into<Box<dyn std::error::Error>>) -> Self {
        Self {
            code: 2,
            error: e.into(),
        }
    }
    /// The simulation failed (exit code 1).
    fn simulation(e: impl Into<Box<dyn std::error::Error>>) -> Self {
        Self {
            code: 1,
            error: e.into(),
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(), // --help, --version
        Err(e) => {
            // One line: clap's first line, without the usage and help hints.
            let text = e.to_string();
            eprintln!("{}", text.lines().next().unwrap_or("error: bad arguments"));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Run { scenario, out, set } => run(&scenario, &out, &set),
        Command::Check { scenario, set } => check(&scenario, &set),
        Command::Scenario => {
            print!("{}", sim::DEFAULT_SCENARIO_TOML);
            Ok(())
        }
        Command::Model(args) => model::model(&args),
        Command::Sweep(args) => sweep::sweep(&args),
        Command::Merge(args) => sweep::merge(&args),
        Command::VirtualRobot(args) => rt::virtual_robot(&args),
        Command::Drive(args) => rt::drive(&args),
        Command::Track(args) => track::track(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.error);
            let mut source = f.error.source();
            while let Some(cause) = source {
                eprintln!("  caused by: {cause}");
                source = cause.source();
            }
            ExitCode::from(f.code)
        }
    }
}

fn load(path: &Path, set: &[String]) -> Result<sim::Scenario, Failure> {
    sim::Scenario::load(path, set).map_err(Failure::input)
}

fn run(path: &Path, out: &Path, set: &[String]) -> Result<(), Failure> {
    let scenario = load(path, set)?;
    let start = Instant::now();
    // A bar only on a terminal, and only once a run has taken more than a second.
    let bar = ProgressBar::with_draw_target(Some(scenario.steps()), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {percent}% simulated, {elapsed} elapsed, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let on_terminal = std::io::stderr().is_terminal();
    let outcome = sim::run_to_dir_with_progress(&scenario, out, |done, _| {
        if on_terminal && bar.is_hidden() && start.elapsed() > Duration::from_secs(1) {
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_position(done);
    })
    .map_err(|e| Failure::input(format!("cannot write to {}: {e}", out.display())))?;
    bar.finish_and_clear();
    let s = &outcome.summary;
    println!("{}", summary_table(s));
    println!(
        "wrote {} and {}",
        out.join("run.csv").display(),
        out.join("summary.json").display()
    );
    match outcome.error {
        None => Ok(()),
        Some(e) => Err(Failure::simulation(format!(
            "the simulation failed ({} of {} steps kept in run.csv): {e}",
            s.steps,
            scenario.steps()
        ))),
    }
}

fn summary_table(s: &sim::Summary) -> String {
    let pair = |v: [f64; 2]| format!("{:>10.4} {:>10.4}", v[0], v[1]);
    let mut t = String::new();
    t += &format!("status                      {}\n", s.status);
    t += &format!(
        "simulated                   {:.3} s in {:.1} ms\n",
        s.simulated_time,
        s.wall_time * 1e3
    );
    t += &format!(
        "                            {:>10} {:>10}\n",
        "axis 1", "axis 2"
    );
    t += &format!("max |e| (px)                {}\n", pair(s.max_abs_error));
    t += &format!(
        "max |e| after t_f (px)      {}\n",
        pair(s.max_abs_error_after_tf)
    );
    t += &format!("final |e| (px)              {}\n", pair(s.final_abs_error));
    t += &format!(
        "final |y - y_f| (px)        {}\n",
        pair(s.final_position_error)
    );
    t += &format!("max |u| (V)                 {}\n", pair(s.max_abs_volts));
    t += &format!("RMS |e| (px)                {:>10.4}\n", s.rms_error);
    t += &format!(
        "settling to 1 px            {}\n",
        s.settling_time_1px
            .map_or("never".to_string(), |t| format!("{t:.3} s"))
    );
    t += &format!(
        "time saturated              {:.2} %",
        100.0 * s.saturated_fraction
    );
    if let Some(f) = &s.failure {
        t += &format!("\nfailure                     {f}");
    }
    t
}

fn check(path: &Path, set: &[String]) -> Result<(), Failure> {
    let (file, scenario) = sim::Scenario::load_file(path, set).map_err(Failure::input)?;
    // Whatever would fail at t = 0 fails here.
    scenario.dry_run().map_err(|e| {
        Failure::input(format!(
            "the scenario is valid but its first control step fails: {e}"
        ))
    })?;
    let text = toml::to_string(&file).map_err(Failure::input)?;
    println!(
        "# {} is valid; resolved with every default:",
        path.display()
    );
    print!("{text}");
    println!(
        "\n# derived: y(0) = ({:.3}, {:.3}) px, target y_f = ({:.3}, {:.3}) px, {} control steps, θ = {:?}",
        scenario.y0()[0],
        scenario.y0()[1],
        scenario.target()[0],
        scenario.target()[1],
        scenario.steps(),
        scenario.theta().as_slice()
    );
    Ok(())
}
