//! taxel-datasets: the dataset every learner reads and every ingestor writes, in the LeRobot v3.0
//! layout so that LeRobot, pyarrow, polars and DuckDB read it as it is.

pub mod columns;
pub mod copy;
pub mod error;
#[cfg(feature = "sql")]
pub mod filter;
pub mod merge;
pub mod meta;
pub mod output;
#[cfg(feature = "sql")]
pub mod query;
pub mod reader;
pub mod stats;
pub mod split;
pub mod summary;
pub mod transitions;
pub mod writer;

pub use error::{EpisodeError, Error, ImageError};
pub use meta::{Dtype, Feature, Info};
pub use reader::{Dataset, Episode, Matrix};
pub use writer::{DatasetSpec, DatasetWriter, FrameTasks, Written};
