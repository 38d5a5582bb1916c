use std::path::{Path, PathBuf};

/// What went wrong reading a recording: always names the file, and the byte offset or record.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path} at byte {offset}: expected {expected}, found {found}")]
    Malformed { path: PathBuf, offset: u64, expected: String, found: String },
    /// A part of the recording that could not be read (a chunk that fails its CRC, a message
    /// that does not match its definition); `--recover` skips it and records a warning instead.
    #[error("{place}: {what} (use --recover to salvage the rest)")]
    Damaged { place: String, what: String },
    #[error("{path}")]
    Parquet {
        path: PathBuf,
        #[source]
        source: parquet::errors::ParquetError,
    },
    /// An array of a simulator log (HDF5 dataset, .npy member, Arrow column) that is missing,
    /// has the wrong shape or type, or disagrees with the others.
    #[error("{path}: {array}: {problem}")]
    Array { path: PathBuf, array: String, problem: String },
    #[error("{0}")]
    Request(String),
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    #[error("{path} exists already; remove it or choose another --out")]
    OutputExists { path: PathBuf },
}

impl Error {
    /// The message without the file name, for warnings that name the file already.
    pub fn detail(&self) -> String {
        match self {
            Self::Malformed { offset, expected, found, .. } => format!("at byte {offset}: expected {expected}, found {found}"),
            other => other.to_string(),
        }
    }

    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io { path: path.to_owned(), source }
    }

    pub fn array(path: &Path, array: impl Into<String>, problem: impl Into<String>) -> Self {
        Self::Array { path: path.to_owned(), array: array.into(), problem: problem.into() }
    }

    pub fn malformed(path: &Path, offset: u64, expected: impl Into<String>, found: impl Into<String>) -> Self {
        Self::Malformed { path: path.to_owned(), offset, expected: expected.into(), found: found.into() }
    }
}
