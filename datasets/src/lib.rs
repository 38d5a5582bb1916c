//! taxel-datasets: the dataset every learner reads and every ingestor writes, in the LeRobot v3.0
//! layout so that LeRobot, pyarrow, polars and DuckDB read it as it is.

pub mod error;

pub use error::Error;
