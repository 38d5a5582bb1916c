use std::path::PathBuf;

use taxel_datasets::columns::ColumnError;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    /// libtorch and run-file failures, and (through it) file I/O.
    #[error(transparent)]
    Network(#[from] taxel_torch::Error),
    #[error("{path}: not a feature pipeline")]
    Spec {
        path: PathBuf,
        #[source]
        source: toml::de::Error,
    },
    #[error("{path}: not an autoencoder description")]
    AeMeta {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("step input {input} is not a column; numeric columns are: {}", .columns.join(", "))]
    NoInput { input: String, columns: Vec<String> },
    #[error("{input} has {width} values per frame, a {rows}×{cols} patch has {}", .rows * .cols * 3)]
    PatchWidth { input: String, width: usize, rows: usize, cols: usize },
    #[error("{input} has {width} values per frame, not (x, y, z) per taxel")]
    NotXyz { input: String, width: usize },
    #[error("normalisation of {input} has {params} values, the column {width}")]
    NormWidth { input: String, params: usize, width: usize },
    #[error("step output {output} exists already")]
    OutputTaken { output: String },
    #[error("the dataset has a column {column} already")]
    ColumnExists { column: String },
    #[error("no column {column} in the episode")]
    MissingColumn { column: String },
    #[error("column {column}: {problem}")]
    Column { column: String, problem: ColumnError },
    #[error("{samples} samples of {width} values are too few to train an autoencoder")]
    TooFewSamples { samples: usize, width: usize },
    #[error("the test loss became {loss} at epoch {epoch}")]
    Diverged { epoch: usize, loss: f64 },
    #[error(transparent)]
    Reward(#[from] crate::reward::RewardError),
    #[error("step {output}: {source}")]
    Slip {
        output: String,
        #[source]
        source: crate::slip::SlipError,
    },
    #[error("step {output}: slip.rate_hz is {stated} but the dataset's frames are at {fps} Hz: μ_FFT's bins follow the frames' rate (leave rate_hz out)")]
    SlipRate { output: String, stated: f64, fps: f64 },
}

impl Error {
    pub fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Self::Dataset(taxel_datasets::Error::io(path, source))
    }

    pub fn torch(context: impl Into<String>, source: tch::TchError) -> Self {
        Self::Network(taxel_torch::Error::torch(context, source))
    }
}
