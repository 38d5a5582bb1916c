//! What every container reader hands the ingest pipeline: schema and channel definitions, and
//! units of messages that can be expanded (decompressed, split) in parallel.

use std::ops::Range;
use std::path::PathBuf;

pub use crate::error::{RecordError, UnitError};

/// A message type as the recording stores it.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct SchemaDef {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// A stream of messages of one topic (an MCAP channel, a ROS1 connection, a rosbag2 topic).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelDef {
    pub id: u32,
    pub schema_id: u32,
    pub topic: String,
    pub message_encoding: String,
    /// Container facts kept for recording.json (MCAP channel metadata, ROS1 callerid, md5sum...).
    pub metadata: Vec<(String, String)>,
}

/// One message, its bytes a range of the buffer of the unit it came from.
#[derive(Clone, Debug)]
pub struct RawMessage {
    pub channel: u32,
    pub log_time: i64,
    pub publish_time: Option<i64>,
    pub sequence: Option<u32>,
    pub data: Range<usize>,
}

/// Records found inside a unit, in file order. The rare definitions boxed, so that an item is
/// no larger than a message (thousands of them a unit, written and read back once each).
#[derive(Debug)]
pub enum Item {
    Schema { id: u32, schema: Box<SchemaDef> },
    Channel(Box<ChannelDef>),
    Message(RawMessage),
}

const _: () = assert!(
    std::mem::size_of::<Item>() <= std::mem::size_of::<RawMessage>() + 8,
    "an item is about a message's size"
);

/// A unit after expansion: its bytes and what they hold.
#[derive(Debug, Default)]
pub struct Expanded {
    pub buffer: Vec<u8>,
    pub items: Vec<Item>,
    /// Damage that cost some of the unit's messages, not all (a `.db3` leaf page or row, a
    /// message's own zstd frame): each is reported as a unit's error is, the other messages kept.
    pub lost: Vec<Loss>,
}

/// Damage inside a unit, and the messages it cost where that is known.
#[derive(Debug)]
pub struct Loss {
    pub what: UnitError,
    pub messages: Option<u64>,
}

/// Where a unit sits in its file, for error messages.
#[derive(Clone, Debug)]
pub struct Place {
    pub file: PathBuf,
    pub offset: u64,
    /// "chunk", "message", "row"...
    pub what: &'static str,
}

impl std::fmt::Display for Place {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {} at byte {}", self.file.display(), self.what, self.offset)
    }
}

/// Expands in a worker thread: decompression, CRC checks and record framing happen here.
pub type Expand = Box<dyn FnOnce() -> Result<Expanded, UnitError> + Send>;

/// What a container reader yields, in file order.
pub enum Event {
    Schema { id: u32, schema: SchemaDef },
    Channel(ChannelDef),
    Unit { place: Place, bytes: u64, expand: Expand },
    Attachment { name: String, media_type: String, log_time: i64, create_time: i64, data: Vec<u8> },
    Metadata { name: String, entries: Vec<(String, String)> },
}
