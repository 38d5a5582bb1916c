use std::path::PathBuf;

/// What went wrong reading a recording: always names the file, and the byte offset or record.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path} at byte {offset}: expected {expected}, found {found}")]
    Malformed {
        path: PathBuf,
        offset: u64,
        expected: String,
        found: String,
    },
}
