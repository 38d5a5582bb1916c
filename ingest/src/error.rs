use std::fmt::Display;
use std::path::{Path, PathBuf};

/// What went wrong reading a recording: always names the file, and the byte offset or record.
#[derive(Debug, thiserror::Error)]
pub enum Error {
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
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    #[error("{path}: not an ingest output's recording.json")]
    RecordingJson {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("cannot start {jobs} worker threads")]
    Threads {
        jobs: usize,
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
    #[error("topic table {topic}: the decoded columns do not fit its schema")]
    Columns {
        topic: String,
        #[source]
        source: arrow::error::ArrowError,
    },
    #[error("no topic {} in the recording; its topics are: {}", .missing.join(", "), .topics.join(", "))]
    NoTopic { missing: Vec<String>, topics: Vec<String> },
    #[error("{path}: no message definition for {} (the bag has no message_definitions table for them, and they are not among taxel's standard types); pass --msg-path DIR, a folder holding their .msg files (pkg/msg/Name.msg, a ROS install such as /opt/ros/DISTRO, or a source tree)", .types.join(", "))]
    MissingDefinitions { path: PathBuf, types: Vec<String> },
    #[error("--msg-path {}: {type_name}: {problem}", .dir.display())]
    MsgPath { dir: PathBuf, type_name: String, problem: Box<crate::msgdef::DefinitionError> },
    #[error("{path}: not a simulator log taxel knows (a Minari dataset directory, a D4RL .hdf5 file, a NumPy .npz/.npy file or a directory of .npy files)")]
    NotSimLog { path: PathBuf },
    #[error("{path}: key pattern {pattern:?} needs both {{k}} and {{name}}")]
    KeyPattern { path: PathBuf, pattern: String },
    #[error("{path}: the keys layout needs `key`, e.g. \"ep{{k}}_{{name}}\"")]
    KeysWithoutPattern { path: PathBuf },
    #[error("{path}")]
    ReadTable {
        path: PathBuf,
        #[source]
        source: arrow::error::ArrowError,
    },
    #[error("{dir}: no topic table {topic:?}; nearest: {}", .nearest.join(", "))]
    NoTable { dir: PathBuf, topic: String, nearest: Vec<String> },
    #[error("{path}: no column {column:?}; nearest: {}", .nearest.join(", "))]
    NoTableColumn { path: PathBuf, column: String, nearest: Vec<String> },
}

impl Error {
    /// The message without the file name, for warnings that name the file already.
    pub fn detail(&self) -> String {
        match self {
            Self::Malformed { offset, expected, found, .. } => {
                format!("at byte {offset}: expected {expected}, found {found}")
            }
            other => other.to_string(),
        }
    }

    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Dataset(taxel_datasets::Error::io(path, source))
    }

    pub fn array(path: &Path, array: impl Into<String>, problem: impl Display) -> Self {
        Self::Array { path: path.to_owned(), array: array.into(), problem: problem.to_string() }
    }

    pub fn malformed(
        path: &Path,
        offset: u64,
        expected: impl Into<String>,
        found: impl Display,
    ) -> Self {
        Self::Malformed {
            path: path.to_owned(),
            offset,
            expected: expected.into(),
            found: found.to_string(),
        }
    }
}
