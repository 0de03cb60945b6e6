//! A run's output folder: written through the one writer of the workspace, the
//! [`records`] crate (locked folder, exclusive temporaries, `complete.json` last — see its
//! docs), plus run.csv's size limit ([`MAX_OUTPUT_BYTES`], [`OutputError::TooLarge`]).

/// The largest estimated `run.csv` written without `--allow-large-output`, bytes (2 GB).
pub const MAX_OUTPUT_BYTES: u64 = 2_000_000_000;

/// Why a run's output folder could not be written: the size limit, or the writer's own
/// error ([`records::OutputError`]: the folder is locked, or a file could not be written).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// The folder is locked by another writer, or a file could not be written (records').
    #[error(transparent)]
    Records(#[from] records::OutputError),
    /// The estimated output is larger than the limit.
    #[error(
        "run.csv would be about {} ({rows} rows); the limit is {}: record fewer rows with --set record.decimation={suggested_decimation} or pass --allow-large-output",
        human_bytes(*estimate), human_bytes(*limit)
    )]
    TooLarge {
        /// Estimated bytes.
        estimate: u64,
        /// Rows it would have.
        rows: u64,
        /// The limit, bytes.
        limit: u64,
        /// A decimation that brings it under the limit.
        suggested_decimation: u64,
    },
}

impl OutputError {
    /// Whether another writer holds the folder.
    pub fn is_locked(&self) -> bool {
        matches!(self, Self::Records(records::OutputError::Locked { .. }))
    }
}

fn human_bytes(b: u64) -> String {
    match b {
        0..1_000_000 => format!("{b} bytes"),
        1_000_000..1_000_000_000 => format!("{:.0} MB", b as f64 / 1e6),
        _ => format!("{:.1} GB", b as f64 / 1e9),
    }
}
