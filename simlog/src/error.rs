use std::fmt::Display;
use std::path::{Path, PathBuf};

/// What went wrong importing a simulator log: always names the file, and the array or byte offset.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file that is not what its kind says (an HDF5 file, Minari's metadata.json, a NumPy
    /// archive, an array map).
    #[error("{path} at byte {offset}: expected {expected}, found {found}")]
    Malformed { path: PathBuf, offset: u64, expected: String, found: String },
    /// An array (HDF5 dataset, .npy member, Arrow column) that is missing, has the wrong shape or
    /// type, or disagrees with the others.
    #[error("{path}: {array}: {problem}")]
    Array { path: PathBuf, array: String, problem: String },
    #[error("{path}: not a simulator log taxel knows (a Minari dataset directory, a D4RL .hdf5 file, a NumPy .npz/.npy file or a directory of .npy files)")]
    NotSimLog { path: PathBuf },
    #[error("{path}: key pattern {pattern:?} needs both {{k}} and {{name}}")]
    KeyPattern { path: PathBuf, pattern: String },
    #[error("{path}: the keys layout needs `key`, e.g. \"ep{{k}}_{{name}}\"")]
    KeysWithoutPattern { path: PathBuf },
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    /// Staged outputs: the target exists, or the output cannot be written.
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
    /// The rewards' pass of `ingest-sim --reward`.
    #[error(transparent)]
    Relabel(#[from] taxel_features::Error),
}

impl Error {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Dataset(taxel_datasets::Error::io(path, source))
    }

    pub fn array(path: &Path, array: impl Into<String>, problem: impl Display) -> Self {
        Self::Array { path: path.to_owned(), array: array.into(), problem: problem.to_string() }
    }

    pub fn malformed(
        path: &Path,
        offset: u64,
        expected: impl Into<String>,
        found: impl Display,
    ) -> Self {
        Self::Malformed {
            path: path.to_owned(),
            offset,
            expected: expected.into(),
            found: found.to_string(),
        }
    }
}
