use std::path::{Path, PathBuf};

/// What went wrong writing or reading topic tables: always names the file or folder.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not an ingest output's recording.json")]
    RecordingJson {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}")]
    Parquet {
        path: PathBuf,
        #[source]
        source: parquet::errors::ParquetError,
    },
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
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io { path: path.to_owned(), source }
    }
}
