use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The drawing library refused the figure (a font it could not lay out, a size of zero).
    #[error("drawing {what}: {message}")]
    Draw { what: String, message: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: writing the PNG")]
    Png {
        path: PathBuf,
        #[source]
        source: png::EncodingError,
    },
    /// The staged write of the picture (its folder not writable, a name already taken).
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
}
