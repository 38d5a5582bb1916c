//! `recording.json`: the index of an ingest's output that readers (and `taxel build`) use.

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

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

/// Worker time of one step, summed over its tasks on every worker; clones count into the same
/// total (the files of a table set, an encoding running in the background).
#[derive(Clone, Default)]
pub(crate) struct WorkClock(Arc<AtomicU64>);

impl WorkClock {
    /// Runs a task, adding the time it took.
    pub fn time<T>(&self, task: impl FnOnce() -> T) -> T {
        let started = Instant::now();
        let out = task();
        self.0.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
        out
    }

    pub fn seconds(&self) -> f64 {
        self.0.load(Ordering::Relaxed) as f64 * 1e-9
    }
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
