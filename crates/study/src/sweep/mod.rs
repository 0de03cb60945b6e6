//! Sweeps: many runs of one base scenario with values varied by TOML path, in parallel,
//! deterministic for a seed whatever the number of threads, processes or machines,
//! streaming one row per run.
//!
//! A sweep file:
//!
//! ```toml
//! base = "../scenarios/paper.toml"   # relative to this file; omit for the defaults
//! seed = 1                           # draws of run i come from stream i of this seed
//! samples = 1                        # random draws per grid point
//! set = ["record.decimation=10"]     # overrides applied to every run
//! max_runs = 1000000000              # refuse sweeps larger than this (the default)
//!
//! [[variant]]                        # a named axis of override sets (optional)
//! name = "amca"
//! set = []
//!
//! [[vary]]
//! path = "calibration.phi_error"
//! values = [-0.1, 0.0, 0.1]          # or range = [start, stop, count]
//!                                    # or uniform = [low, high], normal = [mean, std]
//! ```
//!
//! The runs are the Cartesian product of the variants and the grid axes (`values`,
//! `range`), each repeated `samples` times with fresh draws of the random axes (`uniform`,
//! `normal`); the last axis varies fastest, variants slowest. Variants see common random
//! numbers: the draws and the scenario seed depend on the run's position j within its
//! variant, not on the variant — random axes come from stream j of `seed`, and unless the
//! sweep varies `seed` the scenario seed is `seed + j`. So two controllers in one sweep face
//! the same noise and the same draws, and run i is the same whichever process runs it.
//!
//! A path that names an array (`gains.k_p`) takes either whole arrays
//! (`values = [[3, 3], [5, 8]]`) or scalars, which apply to every element
//! (`values = [3, 5]` means `[3, 3]` and `[5, 5]`; a `range` or a draw likewise); its
//! values get one `runs.csv` column per element, `gains.k_p[0]`, `gains.k_p[1]`.
//!
//! A sweep is split into shards ([`Shard`]: K of N, contiguous blocks of run indices) run
//! by [`run_to_dir`] anywhere, each writing `runs.csv`, `summary.md` and a
//! `manifest.json` ([`Manifest`], with the SHA-256 of its `runs.csv`); [`merge_dirs`]
//! checks the manifests, each `runs.csv` against its hash and every cell of every row
//! against the plan and the schema, and writes exactly what the unsharded sweep writes.
//!
//! ```
//! use study::sweep::{Sweep, run_sweep, SweepOptions};
//! let text = "set = [\"task.duration=0.1\"]\n[[vary]]\npath = \"gains.k_p\"\nvalues = [3, 5]\n";
//! let sweep = Sweep::from_texts(text, "", &SweepOptions::default()).unwrap();
//! assert_eq!(sweep.len(), 2);
//! assert_eq!(sweep.columns()[1], "gains.k_p[0]");
//! let mut n = 0;
//! run_sweep(&sweep, 1, |_| { n += 1; Ok(()) }).unwrap();
//! assert_eq!(n, 2);
//! ```

mod check;
mod execute;
mod plan;
mod shard;
mod stats;

pub use crate::engine::threads;
pub use check::MAX_LISTED_PROBLEMS;
pub use execute::{csv_header, csv_row, run_range, run_sweep};
pub use plan::{
    Axis, DEFAULT_MAX_RUNS, EXACT_QUANTILES_UP_TO, MAX_LISTED_VALUES, RunRow, Sweep, SweepFile,
    SweepOptions, VariantFile, VariedAxis, VaryFile,
};
pub use shard::{
    LOCK, MANIFEST, MANIFEST_FORMAT, MANIFEST_FORMAT_V1, Manifest, MergeOutcome, PARTIAL, RUNS,
    RunOptions, SUMMARY, Shard, ShardOutcome, SweepError, file_sha256, merge_dirs, run_to_dir,
    software,
};
pub use stats::SweepStats;
