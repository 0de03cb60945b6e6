//! A run's output folder: written through the one writer of the workspace, the
//! [`records`] crate (locked folder, exclusive temporaries, `complete.json` last — see its
//! docs), plus run.csv's size limit ([`MAX_OUTPUT_BYTES`], [`OutputError::TooLarge`]).

use std::io;
use std::path::PathBuf;

/// The largest estimated `run.csv` written without `--allow-large-output`, bytes (2 GB).
pub const MAX_OUTPUT_BYTES: u64 = 2_000_000_000;

/// Why an output folder could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// Another process holds the folder's lock (the message is records').
    #[error("{}", records::OutputError::Locked { dir: dir.clone() })]
    Locked {
        /// The folder.
        dir: PathBuf,
    },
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
    /// A file could not be created, written or renamed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: io::Error,
    },
}

fn human_bytes(b: u64) -> String {
    match b {
        0..1_000_000 => format!("{b} bytes"),
        1_000_000..1_000_000_000 => format!("{:.0} MB", b as f64 / 1e6),
        _ => format!("{:.1} GB", b as f64 / 1e9),
    }
}

impl From<records::OutputError> for OutputError {
    fn from(e: records::OutputError) -> Self {
        match e {
            records::OutputError::Locked { dir } => OutputError::Locked { dir },
            records::OutputError::Io { path, source } => OutputError::Io { path, source },
            other => OutputError::Io {
                path: PathBuf::new(),
                source: io::Error::other(other.to_string()),
            },
        }
    }
}
