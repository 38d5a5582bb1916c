//! `recording.json`: the index of an ingest's output that readers (and `taxel build`) use.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::Error;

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
    /// Where the ingest spent its time; not part of `recording.json`.
    #[serde(skip)]
    pub phases: Phases,
}

/// Where an ingest spent its time. A batch of units expands and decodes on the workers while the
/// batch before it is Parquet-encoded, so the workers' steps are worker seconds summed over their
/// tasks; the rest are wall seconds of the reading thread.
#[derive(Clone, Debug, Default)]
pub struct Phases {
    /// Wall: waiting for the workers' steps of each batch.
    pub workers: f64,
    /// Wall: a batch's record batches given to their tables in file order, between batches.
    pub append: f64,
    /// Wall: closing the tables (the last rows' encoding, merging sorted runs).
    pub finish: f64,
    /// Worker seconds: decompressing units and splitting them into records.
    pub expand: f64,
    /// Worker seconds: messages to Arrow record batches, sorted by log time where they were not.
    pub decode: f64,
    /// Worker seconds: Parquet levels, pages, compression, row groups.
    pub encode: f64,
}

/// One topic table of `recording.json`: what it holds and how it was decoded.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TableInfo {
    pub name: String,
    pub file: String,
    pub topic: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub schema: String,
    /// (input file index, channel id) of every channel in the table.
    pub channels: Vec<ChannelRef>,
    pub rows: u64,
    pub first_log_time: Option<i64>,
    pub last_log_time: Option<i64>,
    pub decoded: bool,
    pub raw_reason: Option<String>,
    pub undecodable_messages: u64,
    pub warnings: Vec<String>,
    /// Where the definition came from when not from the recording: `--msg-path FILE`, taxel's
    /// standard set, a service's `.srv` text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub definition_source: Option<String>,
    /// Sorted runs merged because the container stored rows out of log-time order (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub merged_runs: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// A channel of an input file whose messages a table holds: (input file index, channel id).
#[derive(Debug, Serialize, Deserialize, Clone, PartialEq)]
pub struct ChannelRef {
    pub input: usize,
    pub id: u32,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub metadata: Vec<(String, String)>,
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
