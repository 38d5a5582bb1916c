//! `meta/info.json` and the fixed parts of the LeRobot v3.0 layout.

use std::path::{Path, PathBuf};

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

pub use crate::dtype::Dtype;
use crate::error::{io_err, Error};

pub const CODEBASE_VERSION: &str = "v3.0";
pub const CHUNKS_SIZE: u64 = 1000;
pub const DATA_FILES_SIZE_IN_MB: u64 = 100;
pub const DATA_PATH: &str = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
pub const EPISODES_PATH: &str = "meta/episodes/chunk-000/file-000.parquet";

/// The columns every frame has besides its features, in LeRobot's order.
pub const DEFAULT_COLUMNS: [&str; 5] =
    ["timestamp", "frame_index", "episode_index", "index", "task_index"];

/// Column names taxel gives the learner-facing features.
pub const ACTION: &str = "action";
pub const REWARD: &str = "next.reward";
pub const DONE: &str = "next.done";
pub const TRUNCATED: &str = "next.truncated";
/// Marks the extra frame that holds an episode's final observation (Minari's N+1-th; the state
/// after the last step). Its action and reward are zero padding, and no transition starts there.
pub const FINAL_OBSERVATION: &str = "final_observation";

/// One entry of `info.json`'s `features`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Feature {
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    /// LeRobot allows a list of names, a map of axis to names, or null.
    #[serde(default)]
    pub names: serde_json::Value,
    /// Video features carry codec facts here; kept as they are.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub info: Option<serde_json::Value>,
}

impl Feature {
    pub fn new(dtype: Dtype, shape: Vec<usize>) -> Self {
        Self { dtype, shape, names: serde_json::Value::Null, info: None }
    }

    pub fn with_names(mut self, names: &[&str]) -> Self {
        self.names = serde_json::json!(names);
        self
    }

    /// Values per frame of a numeric feature (1 for a scalar column).
    pub fn width(&self) -> usize {
        self.shape.iter().product()
    }

    /// Whether the feature is a column of the data files (videos live beside them).
    pub fn in_data_file(&self) -> bool {
        self.dtype != Dtype::Video
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Info {
    pub codebase_version: String,
    #[serde(default)]
    pub robot_type: Option<String>,
    pub total_episodes: u64,
    pub total_frames: u64,
    pub total_tasks: u64,
    pub chunks_size: u64,
    pub data_files_size_in_mb: u64,
    #[serde(default = "default_video_size")]
    pub video_files_size_in_mb: u64,
    pub fps: u32,
    pub splits: IndexMap<String, String>,
    pub data_path: String,
    #[serde(default)]
    pub video_path: Option<String>,
    pub features: IndexMap<String, Feature>,
}

fn default_video_size() -> u64 {
    200
}

impl Info {
    pub fn read(root: &Path) -> Result<Self, Error> {
        let path = root.join("meta/info.json");
        let text = std::fs::read_to_string(&path).map_err(|e| io_err(&path, e))?;
        let info: Info = serde_json::from_str(&text)
            .map_err(|e| Error::Json { path: path.clone(), source: e })?;
        if !info.codebase_version.starts_with("v3") {
            return Err(Error::invalid(
                &path,
                format!(
                    "codebase_version {} is not supported: taxel reads the LeRobot v3.0 layout",
                    info.codebase_version
                ),
            ));
        }
        Ok(info)
    }

    /// Features stored as columns of the data files, in column order.
    pub fn data_columns(&self) -> impl Iterator<Item = (&String, &Feature)> {
        self.features.iter().filter(|(_, f)| f.in_data_file())
    }

    /// Features that are neither LeRobot's bookkeeping columns nor videos.
    pub fn user_features(&self) -> IndexMap<String, Feature> {
        self.data_columns()
            .filter(|(n, _)| !DEFAULT_COLUMNS.contains(&n.as_str()))
            .map(|(n, f)| (n.clone(), f.clone()))
            .collect()
    }

    pub fn feature(&self, name: &str) -> Option<&Feature> {
        self.features.get(name)
    }
}

/// The data file of `(chunk, file)`: LeRobot's `data_path` template, formatted.
pub fn data_file_path(chunk: u64, file: u64) -> PathBuf {
    PathBuf::from(format!("data/chunk-{chunk:03}/file-{file:03}.parquet"))
}

/// The features LeRobot adds to every dataset.
pub fn default_features() -> IndexMap<String, Feature> {
    let mut f = IndexMap::new();
    f.insert("timestamp".to_owned(), Feature::new(Dtype::Float32, vec![1]));
    for name in &DEFAULT_COLUMNS[1..] {
        f.insert((*name).to_owned(), Feature::new(Dtype::Int64, vec![1]));
    }
    f
}
