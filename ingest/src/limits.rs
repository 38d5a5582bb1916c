//! The largest things a reader takes into memory. Lengths come from the file, and a damaged or
//! hostile one may claim gigabytes: past these it is an error naming the limit and the place,
//! never an allocation. Arrays and strings inside a message are bounded by the message's bytes
//! (each length is checked against what is left before anything is reserved), messages by their
//! chunk, SQLite payloads by the pages of the file.

/// A record read whole: an MCAP record (a chunk, an attachment), a ROS1 bag record's header and
/// data.
pub const RECORD_BYTES: u64 = 1 << 30;

/// A chunk once decompressed (MCAP, ROS1 bag).
pub const CHUNK_BYTES: u64 = 1 << 30;

/// Message definitions nested in one another (a field of a message type holding a field of
/// another, and so on).
pub const DEFINITION_DEPTH: usize = 64;
