use std::path::PathBuf;

use arrow::datatypes::DataType;
use taxel_datasets::columns::ColumnError;
use taxel_features::reward::RewardError;

use crate::path;

/// What went wrong building a dataset: names the input, topic, field, tick or episode.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Ingest(#[from] taxel_ingest::Error),
    /// The topic tables of an input, read.
    #[error(transparent)]
    Topics(#[from] taxel_topics::Error),
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    /// Staged outputs: the target exists, or the output cannot be written.
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
    #[error(transparent)]
    Reward(#[from] RewardError),
    #[error(transparent)]
    Features(#[from] taxel_features::Error),
    #[error("{path}: not a build spec")]
    Spec {
        path: PathBuf,
        #[source]
        source: toml::de::Error,
    },
    #[error("{path}: fps must be above 0")]
    ZeroFps { path: PathBuf },
    #[error("no inputs: name recordings or ingest outputs on the command line or in the spec's `inputs`")]
    NoInputs,
    #[error("feature {name:?}: observation names start with \"observation.\"")]
    ObservationName { name: String },
    #[error("the inputs hold no episode")]
    NoEpisodes,
    #[error("no episode holds a frame")]
    NoFrames,
    #[error("{input}: no topic {topic:?}; nearest: {}", .nearest.join(", "))]
    NoTopic { input: PathBuf, topic: String, nearest: Vec<String> },
    #[error("{input}: topic {topic}: no field {field:?}; nearest: {}", .nearest.join(", "))]
    NoField { input: PathBuf, topic: String, field: String, nearest: Vec<String> },
    #[error("{input}: {topic}: {problem}")]
    Markers { input: PathBuf, topic: String, problem: MarkerProblem },
    #[error("{input}: feature {feature} at tick {tick} ns: {why} (set stale = \"mask\" to keep such frames, flagged in {feature}.valid)")]
    Stale { input: PathBuf, feature: String, tick: i64, why: Staleness },
    #[error("{input}: topic {topic}: {field} is {dtype}, not text")]
    NotText { input: PathBuf, topic: String, field: String, dtype: DataType },
    #[error("{input}: topic {topic}: the clock {clock:?} is not a timestamp field")]
    Clock { input: PathBuf, topic: String, clock: String },
    #[error("{input}: topic {topic}: time goes backwards at row {row} ({time} ns after {last} ns on the {clock} clock)")]
    Backwards { input: PathBuf, topic: String, row: usize, time: i64, last: i64, clock: String },
    #[error("{input}: topic {topic}: {problem}")]
    PathSyntax { input: PathBuf, topic: String, problem: path::SyntaxError },
    #[error("{input}: topic {topic} field {field:?}: {problem}")]
    Path { input: PathBuf, topic: String, field: String, problem: Box<path::PathError> },
    #[error("{input}: topic {topic}: {samples} samples at distinct times are too few to measure its rate for the encoding")]
    NoRate { input: PathBuf, topic: String, samples: usize },
    #[error("{input}: topic {topic} runs at {measured:.2} Hz (median interval), not the encoding's rate_hz {stated} Hz")]
    EncodeRate { input: PathBuf, topic: String, measured: f64, stated: f64 },
    #[error("{input}: feature {feature}: {source}")]
    Encode {
        input: PathBuf,
        feature: String,
        #[source]
        source: taxel_features::slip::SlipError,
    },
    #[error("{input}: topic {topic} has no messages")]
    NoMessages { input: PathBuf, topic: String },
    #[error("{input}: topic {topic} field {field:?}: {width} values per row from row {row}, {before} before")]
    WidthChange {
        input: PathBuf,
        topic: String,
        field: String,
        width: usize,
        before: usize,
        row: usize,
    },
    #[error("episode {episode}: no column {column:?} for the done rules; the frames hold {}", .columns.join(", "))]
    DoneColumn { episode: usize, column: String, columns: Vec<String> },
    #[error("episode {episode}: column {column}: {problem}")]
    Column { episode: usize, column: String, problem: ColumnError },
    #[error("episode {episode}: column {column} is not in the first episode")]
    NewColumn { episode: usize, column: String },
    #[error("episode {episode}: the frames do not form a batch")]
    Frames {
        episode: usize,
        #[source]
        source: arrow::error::ArrowError,
    },
}

/// What is wrong with an input's episode markers.
#[derive(Debug, thiserror::Error)]
pub enum MarkerProblem {
    #[error("a start marker at {at} ns while the episode started at {open} ns has no end marker")]
    StartInside { at: i64, open: i64 },
    #[error("an end marker {text:?} at {at} ns without a start")]
    EndWithoutStart { at: i64, text: String },
    #[error("the episode started at {open} ns has no end marker (episodes.unterminated = \"drop\" or \"end\" handles it)")]
    Unterminated { open: i64 },
}

/// Why a feature has no fresh sample at a tick.
#[derive(Debug, thiserror::Error)]
pub enum Staleness {
    #[error("no sample at or before it")]
    NoSample,
    #[error("the sample is {age_s:.3} s old, past max_age")]
    Old { age_s: f64 },
}
