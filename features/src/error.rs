use std::path::PathBuf;

use taxel_datasets::EpisodeError;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    #[error("{path}: not a feature pipeline")]
    Spec {
        path: PathBuf,
        #[source]
        source: toml::de::Error,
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
    /// An episode's frames that lack a column a step reads, or hold other values.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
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
}
