//! `recording.json`: the index of an ingest's output that readers (and `taxel build`) use.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::tables::TableInfo;

#[derive(Debug, Serialize)]
pub struct SourceInfo {
    pub path: String,
    pub format: String,
    pub size: u64,
    /// Container facts: MCAP profile, library, chunk count and compressions, ...
    pub facts: serde_json::Value,
}

#[derive(Debug, Serialize)]
pub struct AttachmentInfo {
    pub input: usize,
    pub name: String,
    pub media_type: String,
    pub log_time: i64,
    pub create_time: i64,
    pub size: u64,
    pub file: String,
}

#[derive(Debug, Serialize)]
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

#[derive(Debug, Serialize)]
pub struct Recording {
    pub taxel_version: &'static str,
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
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).expect("recording serialises");
        std::fs::write(dir.join("recording.json"), text + "\n")
    }
}
