use std::path::PathBuf;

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
    #[error("{context}")]
    Torch {
        context: String,
        #[source]
        source: tch::TchError,
    },
    #[error("{path}: {what}")]
    Spec { path: PathBuf, what: String },
    #[error("feature pipeline: {0}")]
    Pipeline(String),
    #[error("--device cuda was asked for, but libtorch sees no CUDA device ({why})")]
    CudaUnavailable { why: String },
    #[error("unknown device '{0}': expected auto, cpu or cuda")]
    UnknownDevice(String),
}
