use std::path::{Path, PathBuf};

use arrow::datatypes::DataType;

use crate::dtype::Dtype;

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
    /// Staged outputs: the target exists, or the output cannot be written.
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
    #[error("no column {column} in {}; columns are: {}", .dataset.display(), .columns.join(", "))]
    NoSuchColumn { dataset: PathBuf, column: String, columns: Vec<String> },
    #[error("{}: {part}: column {column} holds {width} values; a part is [i] or [start:end] (end exclusive) within them", .dataset.display())]
    ColumnPart { dataset: PathBuf, part: String, column: String, width: usize },
    #[error("{}: column {column} is {dtype:?}, not numeric", .dataset.display())]
    NotNumeric { dataset: PathBuf, column: String, dtype: Dtype },
    /// A column whose values are not what its feature says.
    #[error("{}: column {column}: {problem}", .path.display())]
    Column { path: PathBuf, column: String, problem: ColumnError },
    #[error("{}: has a column {column} already", .dataset.display())]
    ColumnExists { dataset: PathBuf, column: String },
    #[error("feature {name}: {problem}")]
    Feature { name: String, problem: ColumnError },
    #[error("column {name} is not a feature of the dataset")]
    NotAFeature { name: String },
    #[error("the columns of an episode do not form one batch")]
    Frames(#[source] arrow::error::ArrowError),
    /// An episode handed to a writer that does not fit the dataset.
    #[error("{} episode {episode}: {problem}", .dataset.display())]
    Episode { dataset: PathBuf, episode: u64, problem: EpisodeError },
    #[error("{}: no episode {episode} (it holds {episodes})", .dataset.display())]
    NoEpisode { dataset: PathBuf, episode: u64, episodes: usize },
    #[error("{}: {frames} frames are more than a transition index holds", .dataset.display())]
    TooManyFrames { dataset: PathBuf, frames: u64 },
    #[error("no transitions to sample from: every episode is one frame (or a final observation)")]
    NoTransitions,
    #[error("{}: {column} row {row}: {problem}", .dataset.display())]
    Image { dataset: PathBuf, column: String, row: usize, problem: ImageError },
    #[error("cannot merge {first} and {second}: {difference}")]
    Incompatible { first: String, second: String, difference: String },
    #[error("merge needs at least two datasets")]
    MergeInputs,
    #[error("two sources are named {tag}; name them apart with --tag NAME=PATH")]
    DuplicateTag { tag: String },
    #[error("expected NAME=VALUE, got {text:?}")]
    Pair { text: String },
    #[error("--mix share {text:?} of {tag} is not a number")]
    MixNumber { tag: String, text: String },
    #[error("--mix shares must be non-negative and sum to 1, they sum to {sum}")]
    MixShares { sum: f64 },
    #[error("--mix names {tag}, which is not a source; sources are {}", .sources.join(", "))]
    MixSource { tag: String, sources: Vec<String> },
    #[error("{tag} holds {available} frames, but its share of {frames} frames is {wanted}")]
    MixShare { tag: String, available: u64, frames: u64, wanted: u64 },
    #[error("--frames needs --mix")]
    FramesWithoutMix,
    #[error("--folds must be at least 2, not {folds}")]
    Folds { folds: usize },
    #[error("{folds} folds need at least {folds} groups, there are {groups}")]
    Groups { folds: usize, groups: usize },
    #[error("{column} has shape {shape:?}; a label needs a scalar column")]
    NotScalar { column: String, shape: Vec<usize> },
    #[error("{column} changes within episode {episode} ({first} at frame 0, {other} at frame {frame}): it cannot label the episode")]
    LabelChanges { column: String, episode: u64, first: String, other: String, frame: usize },
    #[error("{path}: --out must end in .parquet or .csv")]
    QueryOutput { path: PathBuf },
    #[error("{path}: column {column} is a list; CSV holds scalars only: select its elements or write .parquet")]
    CsvList { path: PathBuf, column: String },
    #[cfg(feature = "sql")]
    #[error("query failed: {0}")]
    Query(#[from] polars_core::error::PolarsError),
}

/// Why an episode does not fit the dataset it is written to.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    #[error("an episode needs at least one frame")]
    Empty,
    #[error("missing column {column}")]
    MissingColumn { column: String },
    #[error("column {column} is not a feature of the dataset")]
    UnknownColumn { column: String },
    #[error("column {column}: {problem}")]
    Column { column: String, problem: ColumnError },
    #[error("{tasks} task strings for {frames} frames")]
    TaskCount { tasks: usize, frames: usize },
}

/// Why an image cell does not hold the feature's picture.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("not a PNG image")]
    NotPng(#[source] png::DecodingError),
    #[error("the PNG is too large to decode")]
    TooLarge,
    #[error("PNG has {found} channels of {depth:?}, the feature has {expected} of 8 bits")]
    Channels { found: usize, depth: png::BitDepth, expected: usize },
    #[error("PNG is {width} × {height} pixels, expected {expected} × {expected}")]
    Size { width: usize, height: usize, expected: usize },
}

impl Error {
    pub fn invalid(path: &Path, what: impl Into<String>) -> Self {
        Self::Invalid { path: path.to_owned(), what: what.into() }
    }

    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io { path: path.to_owned(), source }
    }
}

pub(crate) fn io_err(path: &Path, source: std::io::Error) -> Error {
    Error::io(path, source)
}

pub(crate) fn parquet_err(path: &Path, source: parquet::errors::ParquetError) -> Error {
    Error::Parquet { path: path.to_owned(), source }
}

pub(crate) fn arrow_err(path: &Path, source: arrow::error::ArrowError) -> Error {
    Error::Arrow { path: path.to_owned(), source }
}

/// Why a column's values are not what its feature says.
#[derive(Debug, thiserror::Error)]
pub enum ColumnError {
    #[error("{count} null values")]
    Nulls { count: usize },
    #[error("{found} values per row, expected {expected}")]
    Width { found: usize, expected: usize },
    #[error("row {row} has {found} values, expected {expected}")]
    RowWidth { row: usize, found: usize, expected: usize },
    #[error("a scalar column of type {dtype}, expected {expected} values per row")]
    Scalar { dtype: DataType, expected: usize },
    #[error("values of type {dtype} are not numeric")]
    NotNumeric { dtype: DataType },
    #[error("dtype {dtype:?} is not numeric")]
    NotNumericFeature { dtype: Dtype },
    #[error("shape {shape:?} of dtype {dtype:?} is not supported (only (1,) and (N,))")]
    Shape { dtype: Dtype, shape: Vec<usize> },
    #[error("video features are not stored in data files")]
    Video,
    #[error("type {found}, the feature is {dtype:?} {shape:?}")]
    Type { found: DataType, dtype: Dtype, shape: Vec<usize> },
    #[error("{value} at frame {frame} of the episode (index {index}): actions and rewards must be finite")]
    NonFinite { value: f64, frame: usize, index: u64 },
    #[error(transparent)]
    Arrow(#[from] arrow::error::ArrowError),
}
