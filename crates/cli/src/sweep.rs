//! `amca sweep` and `amca merge`: sweeps on one machine, or split into shards run anywhere
//! (a Slurm job array, GNU parallel, Dask, Ray) and merged back.

use crate::Failure;
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use study::sweep::{self, RunOptions, Shard, Sweep, SweepError, SweepOptions};

/// The sweep file format, for `amca sweep --help` (`{FIGURES}`: runs.csv's columns).
const SWEEP_FORMAT: &str = r#"SWEEP FILE (TOML):
  base = "../scenarios/paper.toml"   # base scenario, relative to the sweep file (default: the defaults)
  seed = 1                           # random axes of run j draw from stream j of this seed
  samples = 1                        # random draws per grid point
  set = ["task.duration=2"]          # overrides applied to every run (not `seed`)
  max_runs = 1000000000              # refuse larger sweeps (default 10^9; or --max-runs)

  [[variant]]                        # optional: named override sets, one axis
  name = "amca"
  set = []
  [[variant]]
  name = "pd"
  set = ["controller.kind=pd-gravity"]

  [[vary]]                           # one axis per entry, by the value's TOML path
  path = "calibration.phi_error"
  values = [-0.1, 0.0, 0.1]          # a list, or
  # range = [start, stop, count]     # count evenly spaced values, both ends included
  # uniform = [low, high]            # a fresh draw per run, or
  # normal = [mean, std]

RUNS: the Cartesian product of variants × grid axes (values, range) × samples; the last
axis varies fastest, variants slowest. Run j of each variant draws the random axes from
stream j of `seed` and gets scenario seed `seed + j` (unless `seed` is varied): variants
see common random numbers, and run i is the same whichever process or machine runs it.

ARRAY PATHS: a path naming an array (gains.k_p) takes whole arrays,
values = [[3, 3], [5, 8]], or scalars applied to every element: values = [3, 5] means
[3, 3] and [5, 5] (likewise range, uniform, normal). Its runs.csv columns are
gains.k_p[0], gains.k_p[1]. An indexed path (gains.k_p[0]) varies one element.

OUTPUT (--out DIR): runs.csv (one row per run: run, variant, the varied values, then
{FIGURES}),
summary.md (counts, quantiles, a table per varied value) and manifest.json (the sweep's
content hash, shard K/N, the runs covered, the count done, the software version, the
SHA-256 of runs.csv).

SHARDS: --shard K/N runs the K-th of N contiguous blocks of run indices
(runs floor((K-1)n/N) .. floor(Kn/N)); `amca merge DIR... --out DIR` checks the manifests,
each runs.csv against its SHA-256 and every cell of every row against the sweep's plan and
runs.csv's schema (exit 2 naming file, line, run and column), and writes what the
unsharded sweep writes. --resume keeps the complete rows an
interrupted run left in DIR/runs.csv.partial. DIR is locked while a process writes it.

EXIT CODES: those of every command (amca --help); failed runs are rows, not errors."#;

/// [`SWEEP_FORMAT`] with runs.csv's columns ([`study::runs_csv::FIGURES`]).
fn sweep_format() -> String {
    SWEEP_FORMAT.replace("{FIGURES}", &study::runs_csv::names_wrapped(88))
}

/// Arguments of `amca sweep`.
#[derive(Args)]
#[command(after_long_help = sweep_format())]
pub struct SweepArgs {
    /// The sweep file (TOML; format in --help).
    sweep: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "sweep-out")]
    out: PathBuf,
    /// Worker threads (0 = every core this process may use; more are clamped to that).
    /// Results do not depend on it.
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Override a base scenario value by its TOML path, after the sweep's `set`
    /// (as `amca run --set`), e.g. --set task.duration=2.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Run only shard K of N (contiguous blocks of run indices), e.g. --shard 3/8.
    #[arg(long, value_name = "K/N", value_parser = Shard::parse)]
    shard: Option<Shard>,
    /// Keep the runs an interrupted sweep of the same shard already wrote to --out.
    #[arg(long)]
    resume: bool,
    /// Refuse sweeps of more runs than this (default: the file's max_runs, else 10⁹).
    #[arg(long, value_name = "N")]
    max_runs: Option<u64>,
}

/// Arguments of `amca merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// The shard folders (`amca sweep --shard K/N --out DIR`), in any order.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder: runs.csv, summary.md and manifest.json as the unsharded sweep's.
    #[arg(long)]
    out: PathBuf,
}

fn failure(e: SweepError) -> Failure {
    match e {
        SweepError::Input(_) => Failure::input(e),
        _ => Failure::output(e),
    }
}

/// `amca sweep`.
pub fn sweep(args: &SweepArgs) -> Result<(), Failure> {
    let options = SweepOptions {
        set: args.set.clone(),
        max_runs: args.max_runs,
    };
    let sweep = Sweep::load_with(&args.sweep, &options).map_err(|e| {
        if matches!(e, scenario::ScenarioError::Parse { .. }) && looks_like_a_scenario(&args.sweep) {
            Failure::input(format!(
                "{} looks like a scenario file (it has scenario sections such as [controller], [gains] or [task]): run it with `amca run {}`, or name it as `base` in a sweep file\n{e}",
                args.sweep.display(),
                args.sweep.display()
            ))
        } else {
            Failure::input(e)
        }
    })?;
    let threads = sweep::threads(args.jobs);
    if args.jobs > threads {
        eprintln!(
            "note: --jobs {} is more than the {threads} cores this process may use; using {threads}",
            args.jobs
        );
    }
    let shard = args.shard.unwrap_or(Shard::ALL);
    let range = shard.range(sweep.len());
    let bar =
        ProgressBar::with_draw_target(Some(range.end - range.start), ProgressDrawTarget::hidden());
    if std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::stderr());
    }
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let start = Instant::now();
    let title = args.sweep.display().to_string();
    let options = RunOptions {
        jobs: args.jobs,
        shard,
        resume: args.resume,
        title: title.clone(),
    };
    // Off a terminal (a Slurm job's log, a pipe): a plain line every 5 %.
    let on_terminal = std::io::stderr().is_terminal();
    let total = range.end - range.start;
    let mut shown = 0u64;
    let mut outcome = sweep::run_to_dir(&sweep, &args.out, &options, |done, _| {
        bar.set_position(done);
        if !on_terminal && let Some(p) = plain_progress(done, total, shown) {
            shown = p;
            eprintln!("sweep {title}: {done}/{total} runs ({p} %)");
        }
    })
    .map_err(failure)?;
    bar.finish_and_clear();
    if shard == Shard::ALL {
        crate::out(&outcome.stats.markdown(&title))?;
    }
    let resumed = if outcome.resumed > 0 {
        format!(" ({} kept from before)", outcome.resumed)
    } else {
        String::new()
    };
    say!(
        "\nshard {shard}: runs {}..{} of {}{resumed}, {} run in {:.2} s on {threads} threads; wrote {}",
        range.start,
        range.end,
        sweep.len(),
        outcome.ran,
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

/// The percentage to print after `done` of `total` runs, when it reaches the next multiple
/// of 5 above `shown` (the last one printed; 0 before).
fn plain_progress(done: u64, total: u64, shown: u64) -> Option<u64> {
    if total == 0 {
        return None;
    }
    let p = (u128::from(done) * 100 / u128::from(total)) as u64 / 5 * 5;
    (p > shown).then_some(p)
}

/// `amca merge`.
pub fn merge(args: &MergeArgs) -> Result<(), Failure> {
    let start = Instant::now();
    let outcome = sweep::merge_dirs(&args.dirs, &args.out).map_err(failure)?;
    for dir in &outcome.unhashed {
        eprintln!(
            "note: {}: its manifest ({}) records no hash of runs.csv; its rows were checked \
             cell by cell only",
            dir.display(),
            sweep::MANIFEST_FORMAT_V1
        );
    }
    let mut stats = outcome.stats;
    crate::out(&stats.markdown(&outcome.manifest.title))?;
    say!(
        "\nmerged {} shards, {} runs, in {:.2} s; wrote {}",
        args.dirs.len(),
        stats.runs,
        start.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

/// Whether `path` is TOML whose top level has sections only a scenario file has.
fn looks_like_a_scenario(path: &Path) -> bool {
    scenario::input::read_file(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| {
            [
                "controller",
                "gains",
                "robot",
                "camera",
                "task",
                "rates",
                "amplifier",
            ]
            .iter()
            .any(|k| t.contains_key(*k))
        })
}

#[cfg(test)]
mod tests {
    #[test]
    fn plain_progress_prints_every_5_percent_once() {
        let mut shown = 0;
        let mut printed = Vec::new();
        for done in 1..=1000 {
            if let Some(p) = super::plain_progress(done, 1000, shown) {
                shown = p;
                printed.push(p);
            }
        }
        assert_eq!(printed, (1..=20).map(|k| 5 * k).collect::<Vec<u64>>());
        assert_eq!(super::plain_progress(3, 7, 0), Some(40));
        assert_eq!(super::plain_progress(0, 0, 0), None);
    }
}
