//! taxel-datasets: the dataset every learner reads and every ingestor writes, in the LeRobot v3.0
//! layout so that LeRobot, pyarrow, polars and DuckDB read it as it is: its schema and
//! `info.json`, Parquet read/write, merge, split (k-fold, grouped), stats, SQL query (polars) and
//! loading columns for training.
//!
//! ```no_run
//! use std::path::Path;
//! use taxel_datasets::Dataset;
//!
//! let ds = Dataset::open(Path::new("out/datasets/focused"))?;
//! let states = ds.load_f32(&["observation.state"])?;
//! assert_eq!(states.rows as u64, ds.info.total_frames);
//! println!("{} episodes, {} values per frame", ds.episodes.len(), states.width);
//! # Ok::<(), taxel_datasets::Error>(())
//! ```

mod dtype;
mod error;
// The layout: info.json, features, column types, statistics.
pub mod meta;
pub mod columns;
pub mod stats;
// Writing and reading a dataset.
mod writer;
mod reader;
mod summary;
// Operations on whole datasets.
pub mod copy;
pub mod merge;
pub mod split;
pub mod transitions;
#[cfg(feature = "sql")]
pub mod query;
#[cfg(feature = "sql")]
pub mod filter;

pub use error::{EpisodeError, Error, ImageError};
pub use meta::{Dtype, Feature, Info};
pub use reader::{DataFile, Dataset, Episode, Matrix};
pub use summary::{FeatureSummary, LengthSummary, Summary};
pub use writer::{DatasetSpec, DatasetWriter, FrameTasks, Written};
