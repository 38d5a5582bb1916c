use std::fmt::Display;
use std::path::{Path, PathBuf};

/// What went wrong reading a recording: always names the file, and the byte offset or record.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path} at byte {offset}: expected {expected}, found {found}")]
    Malformed { path: PathBuf, offset: u64, expected: String, found: String },
    /// A file with no bytes where a recording (of the kind named) was expected.
    #[error("{path} at byte 0: expected {expected}, found an empty file (0 bytes)")]
    EmptyFile { path: PathBuf, expected: &'static str },
    /// A file whose first bytes are not the magic of the format its name gives.
    #[error("{path} at byte 0: expected {magic}, found the bytes {head:02x?}: not {format}")]
    WrongMagic { path: PathBuf, format: &'static str, magic: &'static str, head: Vec<u8> },
    /// A part of the recording that could not be read (a chunk that fails its CRC, a message
    /// that does not match its definition); `--recover` skips it and records a warning instead.
    #[error("{place}: {damage} (use --recover to salvage the rest)")]
    Damaged { place: String, damage: Damage },
    /// The file ends before the part of it named: a truncated recording.
    #[error("{path} at byte {offset}: expected {expected}, found the end of the file at byte {size}: the file is truncated inside it")]
    Truncated { path: PathBuf, offset: u64, expected: &'static str, size: u64 },
    /// A length field claiming more than a reader takes into memory ([`crate::limits`]).
    #[error("{path} at byte {offset}: {what} of {claimed} bytes, over the limit of {limit} bytes a reader takes into memory (damaged, or not a recording this tool can hold)")]
    OverLimit { path: PathBuf, offset: u64, what: &'static str, claimed: u64, limit: u64 },
    /// A ROS1 bag whose header places the index past the file's end (a recording cut short).
    #[error("{path} at byte 13: expected the index the bag header places at byte {index_pos}, found a file of {size} bytes: the index is missing (a truncated bag)")]
    IndexMissing { path: PathBuf, index_pos: u64, size: u64 },
    /// A ROS1 bag record whose header lacks what its kind needs.
    #[error("{path} at byte {offset}: expected {expected}, found {problem}")]
    BagRecord { path: PathBuf, offset: u64, expected: &'static str, problem: RecordError },
    /// A record of another kind where the format places one of the kind named.
    #[error("{path} at byte {offset}: expected {expected}, found op 0x{op:02x}")]
    UnexpectedRecord { path: PathBuf, offset: u64, expected: &'static str, op: u8 },
    /// A page of a `.db3`'s SQLite file that is not what the B-tree walk needs.
    #[error("{path} at byte {}: expected page {}: {}, found {}", .page.offset, .page.page, .page.expected, .page.found)]
    Page { path: PathBuf, page: PageError },
    /// An SQLite header's page size that SQLite would not write.
    #[error("{path} at byte 16: expected a page size that is a power of two from 512 to 65536, found {found}")]
    PageSize { path: PathBuf, found: u16 },
    /// An SQLite file shorter than the page count its header declares.
    #[error("{path} at byte 28: expected a complete SQLite database, found the database header declares {declared} pages of {page_size} bytes, the file holds {present}: the file is truncated")]
    DatabaseTruncated { path: PathBuf, declared: u64, present: u64, page_size: u64 },
    #[error("{path}")]
    Parquet {
        path: PathBuf,
        #[source]
        source: parquet::errors::ParquetError,
    },
    #[error(transparent)]
    Dataset(#[from] taxel_datasets::Error),
    /// Staged outputs: the target exists, or the output cannot be written.
    #[error(transparent)]
    Storage(#[from] taxel_storage::Error),
    /// The topic tables and their index, written or read.
    #[error(transparent)]
    Topics(#[from] taxel_topics::Error),
    #[error("cannot start {jobs} worker threads")]
    Threads {
        jobs: usize,
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
    #[error("topic table {topic}: the decoded columns do not fit its schema")]
    Columns {
        topic: String,
        #[source]
        source: arrow::error::ArrowError,
    },
    #[error("no topic {} in the recording; its topics are: {}", .missing.join(", "), .topics.join(", "))]
    NoTopic { missing: Vec<String>, topics: Vec<String> },
    #[error("{path}: no message definition for {} (the bag has no message_definitions table for them, and they are not among taxel's standard types); pass --msg-path DIR, a folder holding their .msg files (pkg/msg/Name.msg, a ROS install such as /opt/ros/DISTRO, or a source tree)", .types.join(", "))]
    MissingDefinitions { path: PathBuf, types: Vec<String> },
    #[error("{}: topic id {id} in the topics table is outside 0 to 4294967294, the ids taxel can hold", .path.display())]
    TopicId { path: PathBuf, id: i64 },
    #[error("--msg-path {}: {type_name}: {problem}", .dir.display())]
    MsgPath { dir: PathBuf, type_name: String, problem: Box<crate::msgdef::DefinitionError> },
}

/// What is damaged in a recording: the cause [`Error::Damaged`] names, and under `--recover` the
/// text of the warning that replaces it.
#[derive(Debug, thiserror::Error)]
pub enum Damage {
    /// A unit (a chunk, a run of pages, a message) that does not expand.
    #[error(transparent)]
    Unit(#[from] UnitError),
    #[error("{messages} message(s) refer to channel {channel}, which no readable Channel record defines")]
    UnknownChannel { channel: u32, messages: u64 },
    #[error("a message on {topic} does not decode: {problem}")]
    Undecodable { topic: String, problem: String },
    #[error("refers to schema {schema}, which no Schema record defined before it")]
    UnknownSchema { schema: u32 },
    #[error("{} is listed in metadata.yaml but missing", .file.display())]
    MissingFile { file: PathBuf },
    #[error("a second MCAP recording ({bytes} bytes) is concatenated after the end magic")]
    SecondRecording { bytes: u64 },
    #[error("{bytes} bytes that are not MCAP follow the end magic")]
    TrailingBytes { bytes: u64 },
}

/// Why a unit, or part of one, could not be expanded: it is damaged, and `--recover` skips what
/// is damaged.
#[derive(Debug, thiserror::Error)]
pub enum UnitError {
    #[error("{compression} decompression failed: {source}")]
    Decompress { compression: &'static str, source: std::io::Error },
    #[error("chunk compression {compression:?} is not supported")]
    Compression { compression: String },
    #[error("the chunk's header says it decompresses to {size} bytes, over the limit of {limit}")]
    TooLarge { size: u64, limit: u64 },
    #[error("chunk decompressed to {found} bytes, its header says {expected}")]
    Size { expected: u64, found: u64 },
    #[error(
        "CRC mismatch: the chunk's data hashes to {found:08x}, its header says {expected:08x}"
    )]
    Crc { expected: u32, found: u32 },
    #[error("a record header at chunk byte {at} is cut short")]
    HeaderCut { at: usize },
    #[error("the record at chunk byte {at} claims {len} bytes, more than the chunk holds")]
    RecordLength { at: usize, len: u64 },
    #[error("the record at chunk byte {at} holds a string or array longer than the record")]
    FieldLength { at: usize },
    #[error("record at chunk byte {at}: {source}")]
    Mcap { at: usize, source: mcap::McapError },
    #[error(transparent)]
    Bag(#[from] RecordError),
    #[error(transparent)]
    Sqlite(PageError),
    #[error("a zstd-compressed message does not decompress: {0}")]
    Message(#[source] std::io::Error),
}

/// What is wrong with a record of a ROS1 bag.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("a header field length is cut short")]
    FieldLength,
    #[error("a header field runs past its header")]
    FieldPastHeader,
    #[error("a header field has no '='")]
    FieldWithoutEquals,
    #[error("the record header has no {field} field")]
    MissingField { field: String },
    #[error("empty op field")]
    EmptyOp,
    #[error("field {field} is not {expected} bytes")]
    FieldSize { field: String, expected: usize },
    #[error("connection {id}: {inner}")]
    Connection { id: u32, inner: Box<RecordError> },
    #[error("connection id {id} is the largest a bag can hold, and taxel needs one above it")]
    ConnectionId { id: u32 },
    #[error("a record at chunk byte {at} is cut short")]
    CutShort { at: usize },
    #[error("the record header at chunk byte {at} runs past the chunk")]
    HeaderPastChunk { at: usize },
    #[error("the record at chunk byte {at} runs past the chunk")]
    RecordPastChunk { at: usize },
    #[error("chunk byte {at}: {inner}")]
    InChunk { at: usize, inner: Box<RecordError> },
}

/// Why a page or a row on it cannot be read: the page, its byte in the file, and what was expected
/// there.
#[derive(Debug, thiserror::Error)]
#[error("page {page} (file byte {offset}): expected {expected}, found {found}")]
pub struct PageError {
    pub page: u32,
    pub offset: u64,
    pub expected: &'static str,
    pub found: String,
}

impl Error {
    /// The message without the file name, for warnings that name the file already.
    pub fn detail(&self) -> String {
        let text = self.to_string();
        match self.file() {
            Some(path) => text
                .strip_prefix(&format!("{} ", path.display()))
                .map_or_else(|| text.clone(), str::to_owned),
            None => text,
        }
    }

    /// The recording file a malformed-input error names at the start of its message.
    fn file(&self) -> Option<&Path> {
        match self {
            Self::Malformed { path, .. }
            | Self::EmptyFile { path, .. }
            | Self::WrongMagic { path, .. }
            | Self::Truncated { path, .. }
            | Self::IndexMissing { path, .. }
            | Self::BagRecord { path, .. }
            | Self::UnexpectedRecord { path, .. }
            | Self::Page { path, .. }
            | Self::PageSize { path, .. }
            | Self::DatabaseTruncated { path, .. }
            | Self::OverLimit { path, .. }
            | Self::TopicId { path, .. } => Some(path),
            _ => None,
        }
    }

    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Dataset(taxel_datasets::Error::io(path, source))
    }

    pub fn malformed(
        path: &Path,
        offset: u64,
        expected: impl Into<String>,
        found: impl Display,
    ) -> Self {
        Self::Malformed {
            path: path.to_owned(),
            offset,
            expected: expected.into(),
            found: found.to_string(),
        }
    }
}
