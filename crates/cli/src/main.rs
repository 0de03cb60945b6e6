//! `amca`: run, check and inspect AMCA visual-servoing scenarios.
//!
//! This binary is the one error sink of the workspace: every command returns a
//! `Result`, and `main` prints the error with its chain of causes on stderr and maps it
//! to an [`exit::Exit`] code, the same table for every verb (`amca --help` prints it). Standard output is
//! written through [`out`]: a closed pipe (`amca model … | head -3`) ends the command
//! quietly with success.

/// `println!` through [`out`]: a closed pipe (`amca … | head -1`) is not a panic. Used
/// for every line a verb prints on stdout (a write error other than a closed pipe is
/// dropped here; `out` itself reports it where a verb's result depends on it).
macro_rules! say {
    ($($arg:tt)*) => {{
        let _ = $crate::out(&format!("{}\n", format_args!($($arg)*)));
    }};
}

mod compare;
mod excite;
mod exit;
mod frame_tables;
mod identify;
mod mcap;
mod model;
mod plot;
mod render;
mod rt;
mod rundir;
mod shell;
mod sweep;
mod track;
mod tune;
mod urdf;
mod view;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    name = "amca",
    version = env!("AMCA_VERSION"),
    about = "AMCA adaptive 2D visual servoing: simulate, check and inspect scenarios",
    after_help = exit::table()
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario; write run.csv, summary.json and scenario.toml (resolved) to --out
    /// and print the summary.
    #[command(after_help = sim::run_columns_help())]
    Run {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Output folder (locked while written; one writer at a time). Default: a new
        /// folder runs/<scenario>-<n> for every run.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace the run in an --out folder that is not empty.
        #[arg(long)]
        force: bool,
        /// Override a scenario value by its TOML path, e.g. --set gains.k_p[0]=8.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Write run.csv even if it is estimated above 2 GB (else: raise record.decimation).
        #[arg(long)]
        allow_large_output: bool,
        /// Exit with code 3 when the task verdict fails (target missed, saturation,
        /// chatter, θ̂ drift, inconsistent timing).
        #[arg(long)]
        strict: bool,
        #[command(flatten)]
        mcap: mcap::RunMcap,
    },
    /// Propose gains for the scenario's arm, amplifier, control period and camera rate
    /// from the discrete-time margins; write the tuned scenario.
    Tune(tune::TuneArgs),
    /// Validate a scenario and print it resolved (every default filled in).
    Check {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Override a scenario value by its TOML path.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Print the default scenario (the spec's reference task) as commented TOML, or, with
    /// --from-urdf, write a scenario for two joints of a URDF arm (docs/urdf.md).
    Scenario(urdf::ScenarioArgs),
    /// Identify the arm's base parameters θ from logs (run.csv or any CSV of t, q, u):
    /// zero-phase filtered least squares with standard deviations, the condition number,
    /// residuals and a physical-consistency check (spec 8).
    Identify(identify::IdentifyArgs),
    /// Design a Fourier path that excites the arm for identification (the condition
    /// number of the stacked regressor minimised within the sensor, speed and voltage
    /// limits) and write the scenario that follows it.
    Excite(excite::ExciteArgs),
    /// Calibrate the camera (α_λ, φ, optical centre) from (q, y) at the frames of logs,
    /// with the scenario's link lengths and principal point (spec 8).
    Calibrate(identify::CalibrateArgs),
    /// Print H, C, g, D, Ḣ, J, θ and Y(q, q̇, v, a) of the arm at one state (θ ∈ R¹¹ of
    /// spec 7 for an arm whose centres of mass lie off the link axes).
    Model(model::ModelArgs),
    /// Run a sweep (many runs of one scenario, values varied by TOML path) in parallel, or
    /// one shard of it; write runs.csv (one row per run), summary.md and manifest.json.
    Sweep(sweep::SweepArgs),
    /// Merge the shard folders of one sweep into what the unsharded sweep writes.
    Merge(sweep::MergeArgs),
    /// Write a new shared key for the robot link (mode 0600) to FILE, for `--key FILE` on
    /// both sides of `amca drive` and `amca virtual-robot`.
    Keygen(rt::KeygenArgs),
    /// Serve a scenario's true plant and camera in real time over UDP (the robot side of
    /// `amca drive`; protocol in docs/deploy.md), with optional fault injection; with
    /// --out, its own record robot.csv.
    VirtualRobot(rt::VirtualRobotArgs),
    /// Drive a robot over UDP with the scenario's controller in real time; write run.csv and
    /// summary.json (with timing) to --out. Exit code 5 on a safety stop or a signal
    /// (SIGINT, SIGTERM, SIGHUP: zero volts, the session stopped, the record committed).
    Drive(rt::DriveArgs),
    /// Track the target's centroid (spec 5.2) through image files; write CSV
    /// index,file,u,v,area,status.
    #[command(after_help = frame_tables::help("the output", frame_tables::TRACK_CSV))]
    Track(track::TrackArgs),
    /// Run a scenario and write the frames its camera saw as PNG (with frames.csv: the
    /// true and the measured centroid of each), and the run.
    #[command(after_help = frame_tables::help("frames.csv", frame_tables::FRAMES_CSV))]
    Render(render::RenderArgs),
    /// Draw the paper's figure set (SVG and PNG) for run folders, overlaid.
    Plot(plot::PlotArgs),
    /// Compare the figures of merit of run folders side by side, with differences.
    Compare(compare::CompareArgs),
    /// Write one self-contained HTML page to watch runs (or a sweep) in a browser.
    View(view::ViewArgs),
    /// Print the shell completion script for bash, zsh, fish, elvish or powershell.
    Completions(shell::CompletionsArgs),
    /// Write the man pages (amca.1 and one amca-<command>.1 per command) into a folder.
    Man(shell::ManArgs),
}

/// A failure and its exit code.
pub struct Failure {
    code: exit::Exit,
    error: Box<dyn std::error::Error>,
}

impl Failure {
    /// A failure with exit code `code`.
    pub fn new(code: exit::Exit, e: impl Into<Box<dyn std::error::Error>>) -> Self {
        Self {
            code,
            error: e.into(),
        }
    }
    /// Bad input.
    pub fn input(e: impl Into<Box<dyn std::error::Error>>) -> Self {
        Self::new(exit::Exit::BadInput, e)
    }
    /// The output could not be written.
    pub fn output(e: impl Into<Box<dyn std::error::Error>>) -> Self {
        Self::new(exit::Exit::Output, e)
    }
    /// The simulation failed.
    fn simulation(e: impl Into<Box<dyn std::error::Error>>) -> Self {
        Self::new(exit::Exit::Diverged, e)
    }
}

/// Writes `text` to standard output. A closed pipe (the reader, e.g. `head`, is done) is
/// success; any other write error is exit code 4.
pub fn out(text: &str) -> Result<(), Failure> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Failure::output(format!(
            "cannot write to standard output: {e}"
        ))),
        _ => Ok(()),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version on stdout (a closed pipe is fine), usage errors on
            // stderr in full: the error, "did you mean", the usage line, the hint.
            let _ = e.print();
            return if e.use_stderr() {
                exit::Exit::BadInput
            } else {
                exit::Exit::Done
            }
            .into();
        }
    };
    let result = match cli.command {
        Command::Run {
            scenario,
            out,
            force,
            set,
            allow_large_output,
            strict,
            mcap,
        } => rundir::output_folder(out.as_deref(), force, &scenario)
            .and_then(|out| run(&scenario, &out, &set, allow_large_output, strict, &mcap)),
        Command::Tune(args) => tune::tune(&args),
        Command::Check { scenario, set } => check(&scenario, &set),
        Command::Scenario(args) => urdf::scenario(&args),
        Command::Identify(args) => identify::identify(&args),
        Command::Calibrate(args) => identify::calibrate(&args),
        Command::Excite(args) => excite::excite(&args),
        Command::Model(args) => model::model(&args),
        Command::Sweep(args) => sweep::sweep(&args),
        Command::Merge(args) => sweep::merge(&args),
        Command::Keygen(args) => rt::keygen(&args),
        Command::VirtualRobot(args) => rt::virtual_robot(&args),
        Command::Drive(args) => rt::drive(&args),
        Command::Track(args) => track::track(&args),
        Command::Render(args) => render::render(&args),
        Command::Plot(args) => plot::plot(&args),
        Command::Compare(args) => compare::compare(&args),
        Command::View(args) => view::view(&args),
        Command::Completions(args) => shell::completions(&args),
        Command::Man(args) => shell::man(&args),
    };
    match result {
        Ok(()) => exit::Exit::Done.into(),
        Err(f) => {
            let mut shown = scenario::input::clip_lines(&f.error.to_string(), 1024);
            eprintln!("error: {shown}");
            let mut source = f.error.source();
            while let Some(cause) = source {
                let text = scenario::input::clip_lines(&cause.to_string(), 1024);
                // A cause already quoted by the message above it is not repeated.
                if !shown.contains(&text) {
                    eprintln!("  caused by: {text}");
                }
                shown = text;
                source = cause.source();
            }
            f.code.into()
        }
    }
}

fn load(
    path: &Path,
    set: &[String],
) -> Result<(scenario::ScenarioFile, scenario::Scenario), Failure> {
    scenario::Scenario::load_file(path, set).map_err(|e| {
        if matches!(e, scenario::ScenarioError::Parse { .. }) && looks_like_a_sweep(path) {
            Failure::input(format!(
                "{} looks like a sweep file (it has `base`, `vary`, `samples` or `variants`): run it with `amca sweep {}`\n{e}",
                path.display(),
                path.display()
            ))
        } else {
            Failure::input(e)
        }
    })
}

/// Whether `path` is TOML whose top level has keys only a sweep file has.
fn looks_like_a_sweep(path: &Path) -> bool {
    scenario::input::read_file(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| {
            ["base", "vary", "samples", "variants"]
                .iter()
                .any(|k| t.contains_key(*k))
        })
}

fn run(
    path: &Path,
    out_dir: &Path,
    set: &[String],
    allow_large: bool,
    strict: bool,
    mcap_args: &mcap::RunMcap,
) -> Result<(), Failure> {
    let (file, scenario) = load(path, set)?;
    tune::check_timing(&scenario)?;
    let frames = match mcap_args.mcap {
        Some(_) => mcap::frame_log(&scenario, mcap_args.mcap_every)?,
        None => None,
    };
    let mut log = match &mcap_args.mcap {
        Some(p) => Some(mcap::create(
            p,
            out_dir,
            &file,
            &scenario,
            "amca run",
            true,
            frames.is_some(),
        )?),
        None => None,
    };
    let options = study::RunOptions {
        allow_large_output: allow_large,
        file: Some(&file),
        frame_log: frames.as_ref(),
        ..study::RunOptions::default()
    };
    let mut recorder = log.as_mut().map(|l| l.recorder(scenario.decimation()));
    let also: &mut dyn sim::Recorder = match &mut recorder {
        Some(r) => r,
        None => &mut (),
    };
    let start = Instant::now();
    // A bar only on a terminal, and only once a run has taken more than a second.
    let bar = ProgressBar::with_draw_target(Some(scenario.steps()), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {percent}% simulated, {elapsed} elapsed, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let on_terminal = std::io::stderr().is_terminal();
    let outcome = study::run_to_dir_recording(&scenario, out_dir, &options, also, |done, _| {
        if on_terminal && bar.is_hidden() && start.elapsed() > Duration::from_secs(1) {
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_position(done);
    })
    .map_err(|e| match e {
        study::OutputError::TooLarge { .. } => Failure::input(e),
        e => Failure::output(e),
    })?;
    bar.finish_and_clear();
    let log_error = recorder.as_mut().and_then(|r| r.take_error());
    drop(recorder);
    let s = &outcome.summary;
    out(&format!(
        "{}\nwrote {}, {} and {}\n",
        summary_table(s),
        out_dir.join("run.csv").display(),
        out_dir.join("summary.json").display(),
        out_dir.join("scenario.toml").display()
    ))?;
    if let (Some(mut log), Some(p)) = (log, &mcap_args.mcap) {
        if let (None, Some(frames)) = (&log_error, &options.frame_log) {
            mcap::add_frames(&mut log, p, &scenario, &frames.frames())?;
        }
        mcap::commit(log, p, &scenario.summary_json(s), log_error)?;
    }
    tune::print_verdict(&s.verdict);
    match outcome.error {
        None => tune::strict_verdict(&s.verdict, strict),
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
    if s.verdict.fails(sim::Criterion::Timing) {
        t += "max |e| after t_f (px)      n/a: the run ends before t_f\n";
    } else {
        t += &format!(
            "max |e| after t_f (px)      {}\n",
            pair(s.max_abs_error_after_tf)
        );
    }
    t += &format!("final |e| (px)              {}\n", pair(s.final_abs_error));
    t += &format!(
        "final |y - y_f| (px)        {}\n",
        pair(s.final_position_error)
    );
    t += &format!("max |u| (V)                 {}\n", pair(s.max_abs_volts));
    t += &format!("RMS |e| (px)                {:>10.4}\n", s.rms_error);
    t += &format!(
        "{:<28}{}\n",
        format!("settling to {} px of y_f", s.verdict.criteria.tolerance),
        s.verdict
            .settling_time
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
    let (file, scenario) = load(path, set)?;
    // Whatever would fail at t = 0 fails here.
    scenario.dry_run().map_err(|e| {
        Failure::input(format!(
            "the scenario is valid but its first control step fails: {e}"
        ))
    })?;
    tune::check_timing(&scenario)?;
    let text = scenario::resolved::to_commented_toml(&file);
    let theta: Vec<String> = scenario.theta().iter().map(|v| significant(*v)).collect();
    // The parameters θ̂ estimates, named by the arm model, with their run.csv columns and
    // their true values (θ in the law's parameterisation).
    let truth = scenario.true_parameters();
    let columns = sim::run_columns(scenario.n_theta());
    let theta_columns = columns
        .iter()
        .filter(|(_, c, _)| c.span == sim::Span::Theta);
    let mut named =
        String::from("# θ̂'s parameters (run.csv column, name, true value, unit, what):\n");
    for ((column, _, _), (p, v)) in theta_columns.zip(scenario.parameters().iter().zip(&truth)) {
        named += &format!(
            "#   {column:<8} {:<5} = {:<20} {:<10} {}\n",
            p.name,
            significant(*v),
            p.unit,
            p.what
        );
    }
    out(&format!(
        "# {} is valid; resolved with every default:\n{text}\n# derived: y(0) = ({:.3}, {:.3}) px, target y_f = ({:.3}, {:.3}) px, {} control steps, θ = [{}]\n{named}",
        path.display(),
        scenario.y0()[0],
        scenario.y0()[1],
        scenario.target()[0],
        scenario.target()[1],
        scenario.steps(),
        theta.join(", ")
    ))?;
    tune::print_margins(&scenario);
    for w in scenario.path_warnings() {
        eprintln!("warning: task.path: {w}");
    }
    Ok(())
}

/// `x` to 12 significant digits, shortest form: 0.16104000000000002 prints 0.16104.
fn significant(x: f64) -> String {
    format!("{x:.11e}")
        .parse::<f64>()
        .map_or_else(|_| x.to_string(), |v| v.to_string())
}
