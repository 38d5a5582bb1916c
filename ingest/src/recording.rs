//! `recording.json`: the index of an ingest's output that readers (and `taxel build`) use.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::tables::TableInfo;

pub const RECORDING_JSON: &str = "recording.json";

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SourceInfo {
    pub path: String,
    pub format: String,
    pub size: u64,
    /// Container facts: MCAP profile, library, chunk count and compressions, ...
    pub facts: serde_json::Value,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AttachmentInfo {
    pub input: usize,
    pub name: String,
    pub media_type: String,
    pub log_time: i64,
    pub create_time: i64,
    pub size: u64,
    pub file: String,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MetadataInfo {
    pub input: usize,
    pub name: String,
    pub entries: Vec<(String, String)>,
}

/// Damage found and skipped under `--recover`, and other things a user must know.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Warning {
    pub place: String,
    pub what: String,
    pub messages_lost: Option<u64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Recording {
    pub taxel_version: String,
    pub sources: Vec<SourceInfo>,
    pub message_count: u64,
    pub start_time: Option<i64>,
    pub end_time: Option<i64>,
    pub tables: Vec<TableInfo>,
    pub attachments: Vec<AttachmentInfo>,
    pub metadata: Vec<MetadataInfo>,
    /// Messages of topics left out by `--topics`.
    pub skipped_messages: u64,
    pub recovered: bool,
    pub warnings: Vec<Warning>,
}

impl Recording {
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        let text = serde_json::to_string_pretty(self).expect("recording serialises");
        let path = dir.join(RECORDING_JSON);
        std::fs::write(&path, text + "\n").map_err(|e| Error::io(&path, e))
    }

    /// The `recording.json` of an ingest output directory.
    pub fn read(dir: &Path) -> Result<Self, Error> {
        let path = dir.join(RECORDING_JSON);
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        serde_json::from_str(&text).map_err(|source| Error::RecordingJson { path, source })
    }
}
