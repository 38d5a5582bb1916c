//! What `taxel info` shows: the facts of LeRobot's dataset card.

use serde::Serialize;

use crate::meta::Dtype;
use crate::reader::Dataset;

#[derive(Debug, Serialize)]
pub struct FeatureSummary {
    pub name: String,
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    pub names: serde_json::Value,
}

#[derive(Debug, Serialize)]
pub struct Summary {
    pub path: String,
    pub codebase_version: String,
    pub robot_type: Option<String>,
    pub fps: u32,
    pub episodes: u64,
    pub frames: u64,
    pub duration_s: f64,
    pub tasks: Vec<String>,
    pub features: Vec<FeatureSummary>,
    pub data_files: usize,
    pub size_bytes: u64,
    pub episode_length: LengthSummary,
    pub sources: Vec<String>,
}

#[derive(Debug, Serialize)]
pub struct LengthSummary {
    pub min: u64,
    pub max: u64,
    pub mean: f64,
}

impl Dataset {
    pub fn summary(&self) -> Summary {
        let lengths: Vec<u64> = self.episodes.iter().map(|e| e.length).collect();
        let mut sources: Vec<String> = Vec::new();
        for s in self.episodes.iter().filter_map(|e| e.source.as_ref()) {
            if !sources.contains(s) {
                sources.push(s.clone());
            }
        }
        Summary {
            path: self.root.display().to_string(),
            codebase_version: self.info.codebase_version.clone(),
            robot_type: self.info.robot_type.clone(),
            fps: self.info.fps,
            episodes: self.info.total_episodes,
            frames: self.info.total_frames,
            duration_s: self.info.total_frames as f64 / self.info.fps.max(1) as f64,
            tasks: self.tasks.clone(),
            features: self
                .info
                .features
                .iter()
                .map(|(n, f)| FeatureSummary {
                    name: n.clone(),
                    dtype: f.dtype,
                    shape: f.shape.clone(),
                    names: f.names.clone(),
                })
                .collect(),
            data_files: self.files.len(),
            size_bytes: self.size_bytes(),
            episode_length: LengthSummary {
                min: lengths.iter().copied().min().unwrap_or(0),
                max: lengths.iter().copied().max().unwrap_or(0),
                mean: if lengths.is_empty() {
                    0.0
                } else {
                    lengths.iter().sum::<u64>() as f64 / lengths.len() as f64
                },
            },
            sources,
        }
    }
}
