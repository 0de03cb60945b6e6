//! The one engine of every study: independent jobs by index, on a bounded pool, their
//! results handed back in index order a batch at a time (memory bounded by the batch,
//! results independent of the thread count). Sweeps ([`crate::sweep::run_range`]) and the
//! xtask studies (the tuning family, the vision loop) run through it.
//!
//! ```
//! let mut seen = Vec::new();
//! study::engine::run_indexed(0..300, 2, |i| i * i, |i, sq| {
//!     seen.push((i, sq));
//!     Ok::<_, std::io::Error>(())
//! })
//! .unwrap();
//! assert_eq!(seen.len(), 300);
//! assert!(seen.iter().enumerate().all(|(k, &(i, sq))| i == k as u64 && sq == i * i));
//! assert_eq!(study::engine::run_all(4, 0, |i| i + 1).unwrap(), vec![1, 2, 3, 4]);
//! ```

use rayon::prelude::*;
use std::io;
use std::ops::Range;

/// Jobs per thread in one batch.
pub const BATCH_PER_THREAD: usize = 64;

/// The number of worker threads `jobs` asks for on this machine: 0 means every core the
/// process may use, and more than that is clamped to it.
pub fn threads(jobs: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if jobs == 0 { cores } else { jobs.min(cores) }
}

/// Runs `job(i)` for every i in `range` on [`threads`]`(jobs)` threads, in batches of
/// [`BATCH_PER_THREAD`] per thread, and calls `sink(i, result)` in index order.
pub fn run_indexed<T: Send, E: From<io::Error>>(
    range: Range<u64>,
    jobs: usize,
    job: impl Fn(u64) -> T + Sync,
    mut sink: impl FnMut(u64, T) -> Result<(), E>,
) -> Result<(), E> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads(jobs))
        .build()
        .map_err(io::Error::other)?;
    let batch = (BATCH_PER_THREAD * pool.current_num_threads()) as u64;
    let mut start = range.start;
    while start < range.end {
        let stop = start.saturating_add(batch).min(range.end);
        let results: Vec<T> = pool.install(|| (start..stop).into_par_iter().map(&job).collect());
        for (i, r) in (start..stop).zip(results) {
            sink(i, r)?;
        }
        start = stop;
    }
    Ok(())
}

/// [`run_indexed`] over 0..n, collected in index order.
pub fn run_all<T: Send>(n: u64, jobs: usize, job: impl Fn(u64) -> T + Sync) -> io::Result<Vec<T>> {
    let mut out = Vec::with_capacity(usize::try_from(n).unwrap_or(0).min(1 << 20));
    run_indexed(0..n, jobs, job, |_, r| {
        out.push(r);
        Ok::<_, io::Error>(())
    })?;
    Ok(out)
}
