//! `amca tune`, the margins `amca check` prints, and the task verdict of `amca run`.

use crate::Failure;
use scenario::Scenario;
use sim::Verdict;
use std::path::{Path, PathBuf};

/// Arguments of `amca tune`.
#[derive(clap::Args)]
pub struct TuneArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Write the tuned scenario here (default: print it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override a scenario value by its TOML path before tuning.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
}

/// Refuses a run without control steps (exit 2); warns when the run ends before the path.
pub fn check_timing(sc: &Scenario) -> Result<(), Failure> {
    if sc.steps() == 0 {
        return Err(Failure::input(format!(
            "task.duration: {} s is shorter than half the control period ({} s): the run would take no control step",
            sc.duration(),
            sc.period()
        )));
    }
    if sc.duration() < sc.t_f() {
        eprintln!(
            "warning: task.duration = {} s is shorter than task.t_f = {} s: the run ends before the path does, so the target cannot be judged",
            sc.duration(),
            sc.t_f()
        );
    }
    Ok(())
}

/// Prints the verdict line (stdout) and one warning per failed criterion (stderr).
pub fn print_verdict(v: &Verdict) {
    if v.pass {
        say!(
            "verdict                     pass (reached {:.3} px from y_f)",
            v.measured(sim::Criterion::Reached),
        );
    } else {
        say!(
            "verdict                     FAILED: {}",
            v.failed_names(", ")
        );
    }
    for w in &v.warnings {
        eprintln!("warning: {w}");
    }
}

/// Exit code 3 under `--strict` when the verdict failed.
pub fn strict_verdict(v: &Verdict, strict: bool) -> Result<(), Failure> {
    if strict && !v.pass {
        return Err(Failure::new(
            crate::exit::Exit::VerdictFailed,
            format!(
                "the task verdict failed ({}); `amca check SCENARIO` shows the discrete-time margins, `amca tune SCENARIO` proposes gains that meet them",
                v.failed_names(", ")
            ),
        ));
    }
    Ok(())
}

/// Prints the margins as TOML comments after `amca check`'s resolved scenario, and one
/// warning line (stderr) for each margin below its safe value.
pub fn print_margins(sc: &Scenario) {
    match sc.margins() {
        Ok(m) => {
            say!("\n# discrete-time margins over the task (docs/tuning.md):");
            for line in m.table().lines() {
                say!("#   {line}");
            }
            for w in m.warnings() {
                eprintln!("warning: {w}");
            }
        }
        Err(e) => eprintln!("warning: no margins: {e}"),
    }
}

/// `amca tune`: proposes gains and writes the scenario with them.
pub fn tune(args: &TuneArgs) -> Result<(), Failure> {
    let (original, _) = Scenario::load_file(&args.scenario, &args.set).map_err(Failure::input)?;
    // Tune meets every safe margin it reports, or says the task is infeasible: no file
    // of gains its own `check` would warn about (issue #24; the rule is scenario::tune's).
    let scenario::Tuned {
        file,
        before,
        after,
    } = scenario::tune(&original)
        .map_err(|e| Failure::input(format!("{}: {e}", args.scenario.display())))?;
    let text = tuned_text(&args.scenario, &file, &original.gains, &before, &after)?;
    match &args.out {
        None => crate::out(&text)?,
        Some(path) => {
            records::write_atomic(path, text.as_bytes())
                .map_err(|e| Failure::output(format!("cannot write {}: {e}", path.display())))?;
            say!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn tuned_text(
    source: &Path,
    file: &scenario::ScenarioFile,
    old: &tuning::Gains,
    before: &tuning::Margins,
    after: &tuning::Margins,
) -> Result<String, Failure> {
    let body = toml::to_string(file).map_err(Failure::input)?;
    let g = &file.gains;
    let mut t = format!(
        "# Tuned by `amca tune` from {} (rules in docs/tuning.md).\n#\n",
        source.display()
    );
    t += &format!(
        "# gains      k_p {:?} -> {:?}\n#            lambda_y {:?} -> {:?}\n#            gamma {} -> {}\n#            k_gamma {:?} -> {:?}\n#            k_beta {:?}, k {} (unchanged)\n#\n",
        old.k_p,
        g.k_p,
        old.lambda_y,
        g.lambda_y,
        old.gamma,
        g.gamma,
        old.k_gamma,
        g.k_gamma,
        g.k_beta,
        g.k
    );
    for (title, m) in [("before", before), ("after", after)] {
        t += &format!("# margins {title}:\n");
        for line in m.table().lines() {
            t += &format!("#   {line}\n");
        }
        for w in m.warnings() {
            t += &format!("#   warning: {w}\n");
        }
        t += "#\n";
    }
    t += "\n";
    t += &body;
    Ok(t)
}
