//! The element types a feature of `info.json` can have (LeRobot's `dtype`).

use serde::{Deserialize, Serialize};

/// A feature's element type, as `info.json` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dtype {
    Float32,
    Float64,
    Int64,
    Int32,
    Bool,
    String,
    /// A `{bytes, path}` struct holding PNG bytes.
    Image,
    /// Frames stored in MP4 files beside the data, not in the Parquet file.
    Video,
}

impl Dtype {
    pub fn is_numeric(self) -> bool {
        matches!(self, Self::Float32 | Self::Float64 | Self::Int64 | Self::Int32 | Self::Bool)
    }
}
