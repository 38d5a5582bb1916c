use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{context}")]
    Torch {
        context: String,
        #[source]
        source: tch::TchError,
    },
    /// Files of the run that could not be read or written (paths named).
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    /// Staged outputs: the target exists, or the output cannot be written.
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
    #[error("--device cuda was asked for, but libtorch sees no CUDA device ({why})")]
    CudaUnavailable { why: &'static str },
    #[error("--threads 0: a run needs at least one thread (leave it out for every usable core)")]
    ZeroThreads,
    #[error("unknown device '{0}': expected auto, cpu or cuda")]
    UnknownDevice(String),
    #[error("{path}: not a valid run config")]
    Config {
        path: PathBuf,
        #[source]
        source: toml::de::Error,
    },
    #[error("{path} line {line}: {text:?} is not step,values...")]
    Metrics { path: PathBuf, line: usize, text: String },
    #[error("{path}: no {key} in the saved state")]
    MissingState { path: PathBuf, key: String },
    /// A curve picture that could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] taxel_plot::Error),
}

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Dataset(taxel_datasets::Error::io(&path.into(), source))
    }

    pub fn torch(context: impl Into<String>, source: tch::TchError) -> Self {
        Self::Torch { context: context.into(), source }
    }
}
