use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not valid JSON")]
    Json {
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
    Arrow {
        path: PathBuf,
        #[source]
        source: arrow::error::ArrowError,
    },
    /// The dataset breaks its own contract: a missing file, a schema that disagrees with
    /// `info.json`, indices out of order, non-finite rewards...
    #[error("{path}: {what}")]
    Invalid { path: PathBuf, what: String },
    /// A request that cannot be carried out on these datasets (merge of incompatible inputs,
    /// a column that does not exist, a split that cannot be made).
    #[error("{0}")]
    Request(String),
    #[error("{path} exists already; remove it or choose another --out")]
    OutputExists { path: PathBuf },
    #[cfg(feature = "sql")]
    #[error("query failed: {0}")]
    Query(#[from] polars::error::PolarsError),
}

impl Error {
    pub fn invalid(path: &Path, what: impl Into<String>) -> Self {
        Self::Invalid { path: path.to_owned(), what: what.into() }
    }
}

pub(crate) fn io_err(path: &Path, source: std::io::Error) -> Error {
    Error::Io { path: path.to_owned(), source }
}

pub(crate) fn parquet_err(path: &Path, source: parquet::errors::ParquetError) -> Error {
    Error::Parquet { path: path.to_owned(), source }
}

pub(crate) fn arrow_err(path: &Path, source: arrow::error::ArrowError) -> Error {
    Error::Arrow { path: path.to_owned(), source }
}
