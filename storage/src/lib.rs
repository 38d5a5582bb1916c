//! taxel-storage: where taxel's bytes live. Every output appears whole or not at all: a writer
//! fills a temporary name beside its target ([`Staged`]) and renames it into place once complete,
//! so a failed or interrupted command never leaves something that looks finished.
//!
//! ```
//! use taxel_storage::{Existing, Staged};
//!
//! let dir = tempfile::tempdir()?;
//! let target = dir.path().join("report.md");
//! let staged = Staged::file(&target, Existing::Refuse)?;
//! std::fs::write(staged.path(), "# done\n").unwrap();
//! assert!(!target.exists());
//! staged.commit()?;
//! assert!(target.exists());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod staged;

pub use error::Error;
pub use staged::{sweep_abandoned, write_file, Existing, Staged};
