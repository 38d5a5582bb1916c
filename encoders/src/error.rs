use std::path::PathBuf;

use taxel_datasets::EpisodeError;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    /// Staged outputs: the target exists, or the output cannot be written.
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
    /// An episode's frames that lack the column the autoencoder reads, or hold other values.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// libtorch and run-file failures, and (through it) file I/O.
    #[error(transparent)]
    Network(#[from] taxel_torch::Error),
    /// A picture that could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] taxel_plot::Error),
    #[error("{path}: not an autoencoder description")]
    AeMeta {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{samples} samples of {width} values are too few to train an autoencoder")]
    TooFewSamples { samples: usize, width: usize },
    #[error("the test loss became {loss} at epoch {epoch}")]
    Diverged { epoch: usize, loss: f64 },
}

impl Error {
    pub fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Self::Dataset(taxel_datasets::Error::io(path, source))
    }

    pub fn torch(context: impl Into<String>, source: tch::TchError) -> Self {
        Self::Network(taxel_torch::Error::torch(context, source))
    }
}
