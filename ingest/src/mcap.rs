//! MCAP files: a streaming walk over the top-level records, framed here and parsed by the `mcap`
//! crate's record parser (chunks are handed out whole, to be decompressed in parallel), chunk
//! expansion with CRC checks, and the summary section for `inspect`.

use std::fs::File;
use std::io::{BufReader, Read};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{ChunkHeader, Record};

use crate::container::{
    ChannelDef, Event, Expanded, Item, Place, RawMessage, SchemaDef, UnitError,
};
use crate::error::{Damage, Error};
use crate::limits::{CHUNK_BYTES, RECORD_BYTES};
use crate::pipeline::SpareDefinitions;

/// A top-level record with its position in the file.
pub struct TopRecord {
    pub offset: u64,
    pub record: Record<'static>,
}

/// Walks the top-level records of an MCAP file, reading only as much as each record needs (memory
/// is bounded by the largest record, a chunk). Chunks are yielded whole, their compressed bytes
/// read from the file straight into the buffer they are handed out in: read through a reading
/// buffer and copied out of it, every chunk was copied once more, on the thread that every worker
/// waits for (measured: docs/benchmarks.md).
pub struct McapWalker {
    path: PathBuf,
    file: BufReader<File>,
    size: u64,
    /// Bytes read or passed over so far: a record just yielded ends here.
    fed: u64,
    /// Where the record being read starts (the end of the last one yielded).
    record_start: u64,
    /// What the walk reads next.
    next: Next,
    /// Opcodes of records the caller has no use for: skipped unparsed (see [`Self::skipping`]).
    skipped: &'static [u8],
}

#[derive(Clone, Copy, PartialEq)]
enum Next {
    Magic,
    Record,
    /// After the footer.
    EndMagic,
    /// After the end magic.
    Finished,
    /// After a fault: the rest of the file is unread, not known to follow an end magic.
    Failed,
}

/// Bytes of a chunk record before its compressed records: three times, the CRC, the compression
/// name's length (then the name and the records' length).
/// The bytes an MCAP file starts and ends with.
pub const MAGIC: &[u8] = b"\x89MCAP0\r\n";

const CHUNK_FIXED: usize = 8 + 8 + 8 + 4 + 4;

impl McapWalker {
    pub fn open(path: &Path) -> Result<Self, Error> {
        Self::open_at(path, 0)
    }

    /// Walks the MCAP recording that starts at byte `start` (one concatenated after another).
    pub fn open_at(path: &Path, start: u64) -> Result<Self, Error> {
        use std::io::Seek;
        let mut file = File::open(path).map_err(|e| Error::io(path, e))?;
        let size = file.metadata().map_err(|e| Error::io(path, e))?.len();
        if size == 0 {
            return Err(Error::EmptyFile { path: path.to_owned(), expected: "an MCAP file" });
        }
        file.seek(std::io::SeekFrom::Start(start)).map_err(|e| Error::io(path, e))?;
        Ok(Self {
            path: path.to_owned(),
            file: BufReader::with_capacity(1 << 16, file),
            size,
            fed: start,
            record_start: start,
            next: Next::Magic,
            skipped: &[],
        })
    }

    /// Records with these opcodes are passed over without being read. An ingest reads no index
    /// (the chunks come in file order): parsing the message indexes, an entry per message, is
    /// work for nothing (measured: docs/benchmarks.md), and a damaged index no longer stops a
    /// read of intact data.
    pub fn skipping(mut self, opcodes: &'static [u8]) -> Self {
        self.skipped = opcodes;
        self
    }

    /// Bytes after the end magic once the walk is over: (where they start, how many, whether
    /// they are another MCAP recording). The walk stops at the end magic and would say nothing.
    pub fn trailing(&self) -> Result<Option<Trailing>, Error> {
        if self.next != Next::Finished || self.fed >= self.size {
            return Ok(None);
        }
        let mut head = [0u8; 8];
        let mut f = File::open(&self.path).map_err(|e| Error::io(&self.path, e))?;
        use std::io::Seek;
        f.seek(std::io::SeekFrom::Start(self.fed)).map_err(|e| Error::io(&self.path, e))?;
        let n = f.read(&mut head).map_err(|e| Error::io(&self.path, e))?;
        Ok(Some(Trailing {
            offset: self.fed,
            bytes: self.size - self.fed,
            another_recording: head[..n] == *MAGIC,
        }))
    }

    pub fn size(&self) -> u64 {
        self.size
    }

    fn truncated(&self) -> Error {
        Error::Truncated {
            path: self.path.clone(),
            offset: self.record_start,
            expected: "a complete record",
            size: self.size,
        }
    }

    fn bad_record(&self, opcode: u8, what: impl std::fmt::Display) -> Error {
        Error::malformed(
            &self.path,
            self.record_start,
            format!("a valid record with opcode 0x{opcode:02x}"),
            what,
        )
    }

    /// Exactly `n` bytes appended to `out`, read straight into its spare room (a read that would
    /// fill a vector of zeros first paid for the zeros); the file ending first is truncation.
    fn read_into(&mut self, n: u64, out: &mut Vec<u8>) -> Result<(), Error> {
        out.reserve(usize::try_from(n).map_err(|_| self.truncated())?);
        let before = out.len();
        (&mut self.file).take(n).read_to_end(out).map_err(|e| Error::io(&self.path, e))?;
        self.fed += (out.len() - before) as u64;
        if ((out.len() - before) as u64) < n {
            return Err(self.truncated());
        }
        Ok(())
    }

    fn read_array<const N: usize>(&mut self) -> Result<[u8; N], Error> {
        let mut bytes = [0; N];
        match self.file.read_exact(&mut bytes) {
            Ok(()) => {
                self.fed += N as u64;
                Ok(bytes)
            }
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => Err(self.truncated()),
            Err(e) => Err(Error::io(&self.path, e)),
        }
    }

    fn skip(&mut self, n: u64) -> Result<(), Error> {
        let n_signed = i64::try_from(n).map_err(|_| self.truncated())?;
        self.file.seek_relative(n_signed).map_err(|e| Error::io(&self.path, e))?;
        self.fed += n;
        Ok(())
    }

    /// The magic at the start (or, after the footer, the end) of the recording.
    fn magic(&mut self, expected: &str, found: &str) -> Result<(), Error> {
        let at = self.fed;
        let mut head = Vec::with_capacity(8);
        (&mut self.file).take(8).read_to_end(&mut head).map_err(|e| Error::io(&self.path, e))?;
        self.fed += head.len() as u64;
        if head != MAGIC {
            return Err(Error::malformed(&self.path, at, expected, found));
        }
        Ok(())
    }

    /// A chunk record of `len` bytes, its header parsed here and its compressed records read
    /// into a buffer of their own.
    fn chunk(&mut self, len: u64) -> Result<Record<'static>, Error> {
        let op = mcap::records::op::CHUNK;
        let cut = |what: &str| format!("a chunk record of {len} bytes ends inside its {what}");
        if len < CHUNK_FIXED as u64 {
            return Err(self.bad_record(op, cut("header")));
        }
        let fixed: [u8; CHUNK_FIXED] = self.read_array()?;
        let u64_at = |at: usize| u64::from_le_bytes(fixed[at..at + 8].try_into().expect("8 bytes"));
        let name_len = u32::from_le_bytes(fixed[28..32].try_into().expect("4 bytes")) as u64;
        let mut rest = len - CHUNK_FIXED as u64;
        if name_len.saturating_add(8) > rest {
            return Err(self.bad_record(op, cut("compression name")));
        }
        let mut name = Vec::new();
        self.read_into(name_len, &mut name)?;
        let compression = String::from_utf8(name).map_err(|e| {
            self.bad_record(op, format!("a compression name that is not UTF-8: {e}"))
        })?;
        let compressed_size = u64::from_le_bytes(self.read_array()?);
        rest -= name_len + 8;
        if compressed_size > rest {
            return Err(self.bad_record(op, format!("a chunk whose records claim {compressed_size} bytes, {rest} are left in the record")));
        }
        let mut data = Vec::new();
        self.read_into(compressed_size, &mut data)?;
        // Bytes after the records (a later version's fields) are passed over.
        self.skip(rest - compressed_size)?;
        let header = ChunkHeader {
            message_start_time: u64_at(0),
            message_end_time: u64_at(8),
            uncompressed_size: u64_at(16),
            uncompressed_crc: u32::from_le_bytes(fixed[24..28].try_into().expect("4 bytes")),
            compression,
            compressed_size,
        };
        Ok(Record::Chunk { header, data: std::borrow::Cow::Owned(data) })
    }

    /// The next record: None after the end magic.
    fn record(&mut self) -> Result<Option<TopRecord>, Error> {
        loop {
            match self.next {
                Next::Finished | Next::Failed => return Ok(None),
                Next::Magic => {
                    self.magic("the MCAP magic \\x89MCAP0\\r\\n", "other bytes: not an MCAP file")?;
                    self.next = Next::Record;
                }
                Next::EndMagic => {
                    self.magic("the MCAP end magic", "other bytes")?;
                    self.next = Next::Finished;
                    return Ok(None);
                }
                Next::Record => {
                    self.record_start = self.fed;
                    let head: [u8; 9] = self.read_array()?;
                    let opcode = head[0];
                    let len = u64::from_le_bytes(head[1..].try_into().expect("8 bytes"));
                    if len > self.size {
                        return Err(Error::malformed(
                            &self.path,
                            self.record_start,
                            "a record that fits in the file",
                            format!("a record (opcode 0x{opcode:02x}) claiming {len} bytes, more than the file holds: truncated or damaged"),
                        ));
                    }
                    if self.fed + len > self.size {
                        return Err(self.truncated());
                    }
                    if self.skipped.contains(&opcode) {
                        self.skip(len)?;
                        continue;
                    }
                    if len > RECORD_BYTES {
                        return Err(Error::OverLimit {
                            path: self.path.clone(),
                            offset: self.record_start,
                            what: "an MCAP record",
                            claimed: len,
                            limit: RECORD_BYTES,
                        });
                    }
                    let offset = self.record_start;
                    let record = if opcode == mcap::records::op::CHUNK {
                        self.chunk(len)?
                    } else {
                        let mut body = Vec::new();
                        self.read_into(len, &mut body)?;
                        match parse_record(opcode, &body) {
                            Some(Ok(record)) => record.into_owned(),
                            Some(Err(e)) => return Err(self.bad_record(opcode, e)),
                            None => {
                                return Err(self.bad_record(
                                    opcode,
                                    "a length inside it that runs past the record",
                                ))
                            }
                        }
                    };
                    if matches!(record, Record::Footer(_)) {
                        self.next = Next::EndMagic;
                    }
                    self.record_start = self.fed;
                    return Ok(Some(TopRecord { offset, record }));
                }
            }
        }
    }
}

impl Iterator for McapWalker {
    type Item = Result<TopRecord, Error>;

    fn next(&mut self) -> Option<Self::Item> {
        match self.record() {
            Ok(record) => record.map(Ok),
            Err(e) => {
                // A walk ends at its first fault; what follows it is not read.
                self.next = Next::Failed;
                Some(Err(e))
            }
        }
    }
}

/// Bytes after an MCAP file's end magic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Trailing {
    pub offset: u64,
    pub bytes: u64,
    /// They start with the MCAP magic: a second recording concatenated to the first.
    pub another_recording: bool,
}

impl Trailing {
    pub fn damage(&self) -> Damage {
        if self.another_recording {
            Damage::SecondRecording { bytes: self.bytes }
        } else {
            Damage::TrailingBytes { bytes: self.bytes }
        }
    }
}

/// Parses a record body with the mcap crate once its strings and byte arrays are known to fit in
/// it: the crate's parser reserves what a length prefix claims before reading (a 28-byte header
/// record claiming a 1.7 GB library name made it ask for 1.7 GB; found by the `mcap` fuzz
/// target). None when a length runs past the body.
pub fn parse_record(op: u8, body: &[u8]) -> Option<Result<Record<'_>, mcap::McapError>> {
    lengths_fit(op, body).then(|| mcap::parse_record(op, body))
}

/// Whether every length-prefixed field of a record whose layout holds some (the MCAP spec's
/// records) ends inside `body`.
fn lengths_fit(op: u8, body: &[u8]) -> bool {
    use mcap::records::op;
    let mut f = LengthCheck { body };
    match op {
        op::HEADER => f.string() && f.string(),
        op::SCHEMA => f.skip(2) && f.string() && f.string() && f.prefixed(4),
        op::CHANNEL => f.skip(4) && f.string() && f.string() && f.string_map(),
        op::ATTACHMENT => f.skip(16) && f.string() && f.string() && f.prefixed(8),
        op::METADATA => f.string() && f.string_map(),
        op::CHUNK_INDEX => f.skip(32) && f.prefixed(4) && f.skip(8) && f.string(),
        op::ATTACHMENT_INDEX => f.skip(40) && f.string() && f.string(),
        op::METADATA_INDEX => f.skip(16) && f.string(),
        _ => true,
    }
}

/// A cursor over a record body that only checks that each field fits.
struct LengthCheck<'a> {
    body: &'a [u8],
}

impl LengthCheck<'_> {
    fn skip(&mut self, n: usize) -> bool {
        match self.body.get(n..) {
            Some(rest) => {
                self.body = rest;
                true
            }
            None => false,
        }
    }

    /// A length of `width` bytes (4 or 8), then that many bytes.
    fn prefixed(&mut self, width: usize) -> bool {
        let Some(len) = self.body.get(..width) else { return false };
        let mut bytes = [0u8; 8];
        bytes[..width].copy_from_slice(len);
        let len = u64::from_le_bytes(bytes);
        self.skip(width) && usize::try_from(len).is_ok_and(|n| self.skip(n))
    }

    fn string(&mut self) -> bool {
        self.prefixed(4)
    }

    /// A map of strings to strings: its byte length, then key and value pairs inside it.
    fn string_map(&mut self) -> bool {
        let Some(len) = self.body.get(..4) else { return false };
        let len = u32::from_le_bytes(len.try_into().expect("4 bytes")) as usize;
        let Some(entries) = self.body.get(4..4 + len) else { return false };
        let mut inner = LengthCheck { body: entries };
        while !inner.body.is_empty() {
            if !(inner.string() && inner.string()) {
                return false;
            }
        }
        self.skip(4 + len)
    }
}

/// Decompresses a chunk and checks its CRC.
pub fn decompress_chunk(header: &ChunkHeader, data: &[u8]) -> Result<Vec<u8>, UnitError> {
    let too_large = || UnitError::TooLarge { size: header.uncompressed_size, limit: CHUNK_BYTES };
    if header.uncompressed_size > CHUNK_BYTES {
        return Err(too_large());
    }
    let size = usize::try_from(header.uncompressed_size).map_err(|_| too_large())?;
    let out = match header.compression.as_str() {
        "" => data.to_vec(),
        "zstd" => crate::decompress::zstd(data, size)
            .map_err(|source| UnitError::Decompress { compression: "zstd", source })?,
        "lz4" => crate::decompress::lz4_frame(data, size)
            .map_err(|source| UnitError::Decompress { compression: "lz4", source })?,
        other => return Err(UnitError::Compression { compression: other.to_owned() }),
    };
    if out.len() != size {
        return Err(UnitError::Size { expected: size as u64, found: out.len() as u64 });
    }
    if header.uncompressed_crc != 0 {
        let crc = crc32fast::hash(&out);
        if crc != header.uncompressed_crc {
            return Err(UnitError::Crc { expected: header.uncompressed_crc, found: crc });
        }
    }
    Ok(out)
}

/// The records of a decompressed chunk as (opcode, body range): MCAP's framing of an opcode byte
/// and a little-endian u64 length; each body is parsed with `mcap::parse_record`.
pub fn chunk_records(buf: &[u8]) -> Result<Vec<(u8, Range<usize>)>, UnitError> {
    let mut out = Vec::new();
    let mut pos = 0;
    while pos < buf.len() {
        if buf.len() - pos < 9 {
            return Err(UnitError::HeaderCut { at: pos });
        }
        let op = buf[pos];
        let len = u64::from_le_bytes(buf[pos + 1..pos + 9].try_into().expect("8 bytes"));
        let start = pos + 9;
        let end = usize::try_from(len)
            .ok()
            .and_then(|l| start.checked_add(l))
            .filter(|&e| e <= buf.len());
        let Some(end) = end else {
            return Err(UnitError::RecordLength { at: pos, len });
        };
        out.push((op, start..end));
        pos = end;
    }
    Ok(out)
}

/// Expands a chunk into schema, channel and message items (its channels annotated from `bag`).
pub fn expand_chunk(
    header: &ChunkHeader,
    data: &[u8],
    bag: Option<&crate::rosbag2::BagInfo>,
) -> Result<Expanded, UnitError> {
    let buffer = decompress_chunk(header, data)?;
    let records = chunk_records(&buffer)?;
    let mut items = Vec::with_capacity(records.len());
    for (op, range) in records {
        let body = &buffer[range.clone()];
        if let Some(message) = message_record(op, body, range.start) {
            items.push(Item::Message(message));
            continue;
        }
        let at = range.start - 9;
        let record = parse_record(op, body)
            .ok_or(UnitError::FieldLength { at })?
            .map_err(|source| UnitError::Mcap { at, source })?;
        match record {
            Record::Schema { header, data } => items.push(Item::Schema {
                id: header.id as u32,
                schema: Box::new(SchemaDef {
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                }),
            }),
            Record::Channel(c) => items.push(Item::Channel(Box::new(channel_def(c, bag)))),
            // Messages were read in place above; the parser is left only the ones it rejects.
            _ => {}
        }
    }
    Ok(Expanded { buffer, items, lost: Vec::new() })
}

/// A Message record read in place (most of a chunk's records; the general parser costs more than
/// the message's decoding). None for other records, and for a body too short, which the general
/// parser then reports.
fn message_record(op: u8, body: &[u8], start: usize) -> Option<RawMessage> {
    const HEADER: usize = 2 + 4 + 8 + 8;
    if op != mcap::records::op::MESSAGE || body.len() < HEADER {
        return None;
    }
    let u64_at = |at: usize| u64::from_le_bytes(body[at..at + 8].try_into().expect("8 bytes"));
    Some(RawMessage {
        channel: u16::from_le_bytes([body[0], body[1]]) as u32,
        sequence: Some(u32::from_le_bytes(body[2..6].try_into().expect("4 bytes"))),
        log_time: u64_at(6) as i64,
        publish_time: Some(u64_at(14) as i64),
        data: start + HEADER..start + body.len(),
    })
}

/// A channel record as the pipeline takes it; a rosbag2 bag's `metadata.yaml` adds what it knows
/// of the topic, wherever the record stands (inside a chunk or not).
fn channel_def(c: mcap::records::Channel, bag: Option<&crate::rosbag2::BagInfo>) -> ChannelDef {
    let mut channel = ChannelDef {
        id: c.id as u32,
        schema_id: c.schema_id as u32,
        topic: c.topic,
        message_encoding: c.message_encoding,
        metadata: c.metadata.into_iter().collect(),
    };
    if let Some(bag) = bag {
        bag.annotate(&mut channel);
    }
    channel
}

/// The summary section's bytes, found through the footer at the end of the file; None when the
/// file ends in no footer that points to one (an unindexed or truncated file) or the section is
/// implausibly large (a damaged footer: it is a fallback, never worth reading the file twice).
pub fn summary_section(path: &Path) -> Result<Option<Vec<u8>>, Error> {
    use std::io::{Seek, SeekFrom};
    const FOOTER_AND_MAGIC: u64 = 1 + 8 + 20 + 8;
    const LARGEST: u64 = 256 << 20;
    let mut f = File::open(path).map_err(|e| Error::io(path, e))?;
    let size = f.metadata().map_err(|e| Error::io(path, e))?.len();
    if size < MAGIC.len() as u64 + FOOTER_AND_MAGIC {
        return Ok(None);
    }
    let mut tail = [0u8; FOOTER_AND_MAGIC as usize];
    f.seek(SeekFrom::Start(size - FOOTER_AND_MAGIC))
        .and_then(|_| f.read_exact(&mut tail))
        .map_err(|e| Error::io(path, e))?;
    if &tail[29..] != MAGIC || tail[0] != mcap::records::op::FOOTER {
        return Ok(None);
    }
    let Ok(Record::Footer(footer)) = mcap::parse_record(mcap::records::op::FOOTER, &tail[9..29])
    else {
        return Ok(None);
    };
    let end = size - FOOTER_AND_MAGIC;
    if footer.summary_start == 0
        || footer.summary_start >= end
        || end - footer.summary_start > LARGEST
    {
        return Ok(None);
    }
    let mut summary = vec![0u8; (end - footer.summary_start) as usize];
    f.seek(SeekFrom::Start(footer.summary_start))
        .and_then(|_| f.read_exact(&mut summary))
        .map_err(|e| Error::io(path, e))?;
    Ok(Some(summary))
}

/// The schemas and channels the summary section repeats, for a salvage whose chunk that first
/// defined them is lost. Empty when there is no readable summary; a damaged record ends the list.
/// The chunk indexes say which chunks the summary speaks for: a file of several concatenated
/// recordings ends in the last one's summary, whose offsets are its own, so the definitions serve
/// only the chunks found where the summary says they are.
pub fn summary_definitions(
    path: &Path,
    bag: Option<&crate::rosbag2::BagInfo>,
) -> Result<SpareDefinitions, Error> {
    let mut spare = SpareDefinitions::default();
    let Some(summary) = summary_section(path)? else { return Ok(spare) };
    let Ok(records) = chunk_records(&summary) else { return Ok(spare) };
    for (op, range) in records {
        match parse_record(op, &summary[range]).and_then(Result::ok) {
            Some(Record::Schema { header, data }) => {
                let schema = SchemaDef {
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                };
                spare.schemas.insert(header.id as u32, schema);
            }
            Some(Record::Channel(c)) => {
                spare.channels.insert(c.id as u32, channel_def(c, bag));
            }
            Some(Record::ChunkIndex(c)) => {
                spare.units.insert(c.chunk_start_offset);
            }
            Some(_) => {}
            None => break,
        }
    }
    Ok(spare)
}

/// Facts of the file besides its messages, gathered while walking it.
#[derive(Debug, Default, Clone, serde::Serialize)]
pub struct McapFacts {
    pub profile: String,
    pub library: String,
    pub chunks: u64,
    pub compressions: Vec<String>,
    pub has_summary: bool,
}

/// The records of the file's indexes and summary that an ingest does not read (the summary's
/// copies of schemas and channels it does; the footer says whether there is a summary).
const INDEXES: [u8; 7] = {
    use mcap::records::op;
    [
        op::MESSAGE_INDEX,
        op::CHUNK_INDEX,
        op::ATTACHMENT_INDEX,
        op::STATISTICS,
        op::METADATA_INDEX,
        op::SUMMARY_OFFSET,
        op::DATA_END,
    ]
};

/// Turns the walk of an MCAP file into ingest events. Top-level messages become units of one.
pub struct McapEvents {
    walker: McapWalker,
    pub facts: McapFacts,
    /// A rosbag2 bag's metadata.yaml, whose QoS profiles and type hashes join each channel's.
    /// Shared with the chunks' expansions, which annotate the channels defined inside them.
    bag: Option<Arc<crate::rosbag2::BagInfo>>,
}

impl McapEvents {
    pub fn open(path: &Path) -> Result<Self, Error> {
        Self::open_at(path, 0, None)
    }

    /// The recording starting at byte `start`, its channels annotated from `bag`.
    pub fn open_at(
        path: &Path,
        start: u64,
        bag: Option<crate::rosbag2::BagInfo>,
    ) -> Result<Self, Error> {
        Ok(Self {
            walker: McapWalker::open_at(path, start)?.skipping(&INDEXES),
            facts: McapFacts::default(),
            bag: bag.map(Arc::new),
        })
    }

    pub fn trailing(&self) -> Result<Option<Trailing>, Error> {
        self.walker.trailing()
    }

    pub fn size(&self) -> u64 {
        self.walker.size()
    }

    /// Bytes of the file read so far.
    pub fn position(&self) -> u64 {
        self.walker.fed
    }
}

impl Iterator for McapEvents {
    type Item = Result<Event, Error>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let top = match self.walker.next()? {
                Ok(t) => t,
                Err(e) => return Some(Err(e)),
            };
            let place = |what| Place { file: self.walker.path.clone(), offset: top.offset, what };
            let event = match top.record {
                Record::Header(h) => {
                    self.facts.profile = h.profile;
                    self.facts.library = h.library;
                    continue;
                }
                Record::Schema { header, data } => Event::Schema {
                    id: header.id as u32,
                    schema: SchemaDef {
                        name: header.name,
                        encoding: header.encoding,
                        data: data.into_owned(),
                    },
                },
                Record::Channel(c) => Event::Channel(channel_def(c, self.bag.as_deref())),
                Record::Chunk { header, data } => {
                    self.facts.chunks += 1;
                    let label = if header.compression.is_empty() {
                        "none".to_owned()
                    } else {
                        header.compression.clone()
                    };
                    if !self.facts.compressions.contains(&label) {
                        self.facts.compressions.push(label);
                    }
                    let bytes = data.len() as u64;
                    let bag = self.bag.clone();
                    Event::Unit {
                        place: place("chunk"),
                        bytes,
                        expand: Box::new(move || expand_chunk(&header, &data, bag.as_deref())),
                    }
                }
                Record::Message { header, data } => {
                    let data = data.into_owned();
                    let bytes = data.len() as u64;
                    Event::Unit {
                        place: place("message"),
                        bytes,
                        expand: Box::new(move || {
                            let n = data.len();
                            Ok(Expanded {
                                buffer: data,
                                items: vec![Item::Message(RawMessage {
                                    channel: header.channel_id as u32,
                                    log_time: header.log_time as i64,
                                    publish_time: Some(header.publish_time as i64),
                                    sequence: Some(header.sequence),
                                    data: 0..n,
                                })],
                                lost: Vec::new(),
                            })
                        }),
                    }
                }
                Record::Attachment { header, data, .. } => Event::Attachment {
                    name: header.name,
                    media_type: header.media_type,
                    log_time: header.log_time as i64,
                    create_time: header.create_time as i64,
                    data: data.into_owned(),
                },
                Record::Metadata(m) => {
                    Event::Metadata { name: m.name, entries: m.metadata.into_iter().collect() }
                }
                Record::Footer(f) => {
                    self.facts.has_summary = f.summary_start != 0;
                    continue;
                }
                _ => continue,
            };
            return Some(Ok(event));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A header record (profile, library) whose library claims 1.7 GB in a 28-byte body: refused
    /// before the mcap crate's parser reserves it (the `mcap` fuzz target's first finding).
    #[test]
    fn lengths_past_the_record_are_refused_before_parsing() {
        let mut header = Vec::new();
        header.extend_from_slice(&4u32.to_le_bytes());
        header.extend_from_slice(b"ros1");
        header.extend_from_slice(&4u32.to_le_bytes());
        header.extend_from_slice(b"test");
        assert!(matches!(parse_record(0x01, &header), Some(Ok(Record::Header(_)))));
        header[8..12].copy_from_slice(&1_715_596_984u32.to_le_bytes());
        assert!(parse_record(0x01, &header).is_none());

        let mut channel = vec![1, 0, 0, 0];
        for s in ["/t", "cdr"] {
            channel.extend_from_slice(&(s.len() as u32).to_le_bytes());
            channel.extend_from_slice(s.as_bytes());
        }
        let mut map = Vec::new();
        for s in ["k", "v"] {
            map.extend_from_slice(&(s.len() as u32).to_le_bytes());
            map.extend_from_slice(s.as_bytes());
        }
        channel.extend_from_slice(&(map.len() as u32).to_le_bytes());
        channel.extend_from_slice(&map);
        assert!(matches!(parse_record(0x04, &channel), Some(Ok(Record::Channel(_)))));
        // The value's length inside the map claims more than the map holds.
        let value_len = channel.len() - 5;
        channel[value_len..value_len + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(parse_record(0x04, &channel).is_none());
    }
}
