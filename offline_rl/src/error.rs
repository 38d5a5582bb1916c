use std::path::PathBuf;

/// What went wrong training, evaluating or exporting: names the file, step or setting.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    #[error("{path}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {problem}")]
    File { path: PathBuf, problem: String },
    #[error("{context}")]
    Torch {
        context: String,
        #[source]
        source: tch::TchError,
    },
    /// A loss or parameter became NaN or infinite; the last good checkpoint is kept.
    #[error("training diverged at step {step}: {what} is {value}; the last good checkpoint ({checkpoint}) is kept")]
    Diverged { step: u64, what: String, value: f64, checkpoint: String },
    #[error("{0}")]
    Request(String),
}

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }

    pub fn file(path: impl Into<PathBuf>, problem: impl Into<String>) -> Self {
        Self::File { path: path.into(), problem: problem.into() }
    }

    pub fn torch(context: impl Into<String>, source: tch::TchError) -> Self {
        Self::Torch { context: context.into(), source }
    }
}
