//! taxel-topics: the topic-table contract between `taxel ingest` and whatever reads its output.
//! An ingest writes `DIR/recording.json` ([`recording::Recording`]: the sources, and per topic its
//! type, schema text, counts and warnings) and one Parquet file per topic under `DIR/topics/`;
//! this crate owns that index, the Parquet writer of decoded columns (taxel's own encoder of
//! numeric leaves: levels, byte-stream split pages, statistics, page headers; arrow-rs's for the
//! rest) and the typed reader that `taxel build` uses.
//!
//! ```no_run
//! use std::path::Path;
//! use taxel_topics::reader::TopicTables;
//!
//! let tables = TopicTables::open(Path::new("out/topics/run"))?;
//! for topic in tables.topics() {
//!     println!("{topic}");
//! }
//! # Ok::<(), taxel_topics::Error>(())
//! ```

mod error;
mod clock;
// The index: recording.json.
pub mod recording;
// Writing: the settings, the numeric leaves' pages, the files.
mod properties;
mod leaf;
mod file;
// Reading, for `taxel build`.
pub mod reader;

pub use clock::WorkClock;
pub use error::Error;
pub use recording::{ChannelRef, Recording, TableInfo, RECORDING_JSON};

/// The Parquet writer of decoded columns that taxel-ingest's table set drives.
pub mod writer {
    pub use crate::file::{close_row_groups, write_all, TableFile};
    pub use crate::properties::writer_properties;
}
