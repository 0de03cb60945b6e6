//! A scenario run from t = 0 to its duration: the loop of [`sim`] built from the scenario's
//! parts, fed to a recorder and to the scenario's summary and verdict.
//!
//! ```
//! let scenario = scenario::Scenario::from_toml("").unwrap(); // the paper run
//! let outcome = scenario::run(&scenario, &mut ());
//! let v = &outcome.summary.verdict;
//! assert!(v.pass, "{:?}", v.failed);
//! assert!(v.measured(sim::verdict::Criterion::Reached) < 1.0);
//! assert!(v.settling_time.unwrap() < 10.0);
//! ```

use crate::scenario::Scenario;
use sim::{FrameLog, Recorder, RunOutcome};

/// Runs a scenario from t = 0 to its duration, feeding every step to `rec` and to the
/// summary; a divergence stops the run with an error naming the time and cause, keeping
/// everything recorded so far.
pub fn run(sc: &Scenario, rec: &mut impl Recorder) -> RunOutcome {
    run_with_progress(sc, rec, |_, _| {})
}

/// [`run`], calling `progress(steps_done, steps_total)` every 1000 steps (for a progress
/// bar).
pub fn run_with_progress(
    sc: &Scenario,
    rec: &mut impl Recorder,
    progress: impl FnMut(u64, u64),
) -> RunOutcome {
    run_logged(sc, rec, progress, None)
}

/// [`run_with_progress`], logging the camera's frames into `log` when given.
pub fn run_logged(
    sc: &Scenario,
    rec: &mut impl Recorder,
    progress: impl FnMut(u64, u64),
    log: Option<&FrameLog>,
) -> RunOutcome {
    let acc = sc.summary_accumulator();
    let start = sc.frame_pipeline().and_then(|p| {
        let p = match log {
            Some(log) => log.wrap(p),
            None => p,
        };
        sc.simulation_with(p)
    });
    sim::run_loop(start, sc.loop_setup(), acc, rec, progress)
}
