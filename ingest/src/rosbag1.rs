//! ROS1 bags (format 2.0): the record layer (header fields, chunks compressed with none, bz2 or
//! lz4 frames, connections, message data, index data, chunk info). Read through the index at the
//! end when it is intact; a linear scan of the chunks otherwise (a truncated bag loses its index).

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::container::{
    ChannelDef, Event, Expanded, Item, Place, RawMessage, RecordError, SchemaDef, UnitError,
};
use crate::error::Error;
use crate::limits::{CHUNK_BYTES, RECORD_BYTES};

pub const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

const OP_MESSAGE: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// The `name=value` fields of a record header, kept as places in its bytes, whether the bytes are
/// owned (a top-level record) or borrowed (a chunk's connection record, or a connection record's
/// data).
#[derive(Debug, Default)]
pub struct Fields<B = Vec<u8>> {
    bytes: B,
    /// (name, value) ranges of the fields, in header order.
    spans: Vec<(Range<usize>, Range<usize>)>,
}

/// Calls `each` with the (name, value) ranges of every `name=value` field of a record header, in
/// header order.
fn each_field(
    b: &[u8],
    mut each: impl FnMut(Range<usize>, Range<usize>),
) -> Result<(), RecordError> {
    let mut pos = 0;
    while pos < b.len() {
        if b.len() - pos < 4 {
            return Err(RecordError::FieldLength);
        }
        let n = u32::from_le_bytes(b[pos..pos + 4].try_into().expect("4 bytes")) as usize;
        let start = pos + 4;
        let field = b.get(start..start + n).ok_or(RecordError::FieldPastHeader)?;
        let eq = field.iter().position(|&c| c == b'=').ok_or(RecordError::FieldWithoutEquals)?;
        each(start..start + eq, start + eq + 1..start + n);
        pos = start + n;
    }
    Ok(())
}

fn present<'a>(k: &str, value: Option<&'a [u8]>) -> Result<&'a [u8], RecordError> {
    value.ok_or_else(|| RecordError::MissingField { field: k.to_owned() })
}

fn op_value(value: Option<&[u8]>) -> Result<u8, RecordError> {
    present("op", value)?.first().copied().ok_or(RecordError::EmptyOp)
}

fn u32_value(k: &str, value: Option<&[u8]>) -> Result<u32, RecordError> {
    Ok(u32::from_le_bytes(
        present(k, value)?
            .try_into()
            .map_err(|_| RecordError::FieldSize { field: k.to_owned(), expected: 4 })?,
    ))
}

/// ROS time: u32 seconds then u32 nanoseconds, as ns.
fn time_value(k: &str, value: Option<&[u8]>) -> Result<i64, RecordError> {
    let b = present(k, value)?;
    if b.len() != 8 {
        return Err(RecordError::FieldSize { field: k.to_owned(), expected: 8 });
    }
    let s = u32::from_le_bytes(b[..4].try_into().expect("4")) as i64;
    let n = u32::from_le_bytes(b[4..].try_into().expect("4")) as i64;
    Ok(s * 1_000_000_000 + n)
}

impl<B: AsRef<[u8]>> Fields<B> {
    pub fn parse(bytes: B) -> Result<Self, RecordError> {
        let mut spans = Vec::new();
        each_field(bytes.as_ref(), |name, value| spans.push((name, value)))?;
        Ok(Self { bytes, spans })
    }

    /// A field's value; the last one when a name repeats.
    fn get(&self, k: &str) -> Option<&[u8]> {
        let b = self.bytes.as_ref();
        self.spans
            .iter()
            .rev()
            .find(|(name, _)| &b[name.clone()] == k.as_bytes())
            .map(|(_, value)| &b[value.clone()])
    }

    fn bytes(&self, k: &str) -> Result<&[u8], RecordError> {
        present(k, self.get(k))
    }

    pub fn op(&self) -> Result<u8, RecordError> {
        op_value(self.get("op"))
    }

    pub fn u32(&self, k: &str) -> Result<u32, RecordError> {
        u32_value(k, self.get(k))
    }

    pub fn u64(&self, k: &str) -> Result<u64, RecordError> {
        Ok(u64::from_le_bytes(
            self.bytes(k)?
                .try_into()
                .map_err(|_| RecordError::FieldSize { field: k.to_owned(), expected: 8 })?,
        ))
    }

    pub fn time(&self, k: &str) -> Result<i64, RecordError> {
        time_value(k, self.get(k))
    }

    pub fn string(&self, k: &str) -> Result<String, RecordError> {
        Ok(String::from_utf8_lossy(self.bytes(k)?).into_owned())
    }

    pub fn opt_string(&self, k: &str) -> Option<String> {
        self.get(k).map(|v| String::from_utf8_lossy(v).into_owned())
    }
}

/// A connection record: its header names the id and topic, its data is the connection header.
fn connection<B: AsRef<[u8]>>(
    header: &Fields<B>,
    data: &[u8],
) -> Result<(SchemaDef, ChannelDef), RecordError> {
    let id = header.u32("conn")?;
    let topic = header.string("topic")?;
    let c = Fields::parse(data).map_err(|e| RecordError::Connection { id, inner: Box::new(e) })?;
    let type_name = c.string("type")?;
    let mut metadata = vec![("md5sum".to_owned(), c.string("md5sum")?)];
    for k in ["callerid", "latching"] {
        if let Some(v) = c.opt_string(k) {
            metadata.push((k.to_owned(), v));
        }
    }
    let schema = SchemaDef {
        name: type_name,
        encoding: "ros1msg".into(),
        data: c.bytes("message_definition")?.to_vec(),
    };
    // Schema id 0 means "no schema" to the pipeline (as in MCAP); connection ids start at 0, so
    // the largest one leaves no schema id.
    let schema_id = id.checked_add(1).ok_or(RecordError::ConnectionId { id })?;
    Ok((schema, ChannelDef { id, schema_id, topic, message_encoding: "ros1".into(), metadata }))
}

/// The records of a byte buffer (a decompressed chunk), in order: (their chunk byte, header bytes,
/// data range). The first error ends them.
fn records(buf: &[u8]) -> impl Iterator<Item = Result<(usize, &[u8], Range<usize>), RecordError>> {
    let u32_at = |p: usize| -> Result<usize, RecordError> {
        buf.get(p..p + 4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4")) as usize)
            .ok_or(RecordError::CutShort { at: p })
    };
    let mut pos = 0;
    std::iter::from_fn(move || {
        if pos >= buf.len() {
            return None;
        }
        let at = pos;
        let record = (|| {
            let hlen = u32_at(at)?;
            let header =
                buf.get(at + 4..at + 4 + hlen).ok_or(RecordError::HeaderPastChunk { at })?;
            let dpos = at + 4 + hlen;
            let end = dpos + 4 + u32_at(dpos)?;
            if end > buf.len() {
                return Err(RecordError::RecordPastChunk { at });
            }
            Ok((header, dpos + 4..end, end))
        })();
        // After an error nothing more is read.
        pos = record.as_ref().map_or(buf.len(), |(_, _, end)| *end);
        Some(record.map(|(header, data, _)| (at, header, data)))
    })
}

fn decompress(compression: &str, data: &[u8], size: usize) -> Result<Vec<u8>, UnitError> {
    if size as u64 > CHUNK_BYTES {
        return Err(UnitError::TooLarge { size: size as u64, limit: CHUNK_BYTES });
    }
    let out = match compression {
        "none" => data.to_vec(),
        "bz2" => {
            let mut out = Vec::with_capacity(size);
            bzip2::read::BzDecoder::new(data)
                .read_to_end(&mut out)
                .map_err(|source| UnitError::Decompress { compression: "bz2", source })?;
            out
        }
        "lz4" => crate::decompress::lz4_frame(data, size)
            .map_err(|source| UnitError::Decompress { compression: "lz4", source })?,
        other => return Err(UnitError::Compression { compression: other.to_owned() }),
    };
    if out.len() != size {
        return Err(UnitError::Size { expected: size as u64, found: out.len() as u64 });
    }
    Ok(out)
}

/// Expands a chunk: connections and messages, in order.
fn expand_chunk(compression: &str, size: usize, data: &[u8]) -> Result<Expanded, UnitError> {
    let buffer = decompress(compression, data, size)?;
    let mut items = Vec::new();
    for record in records(&buffer) {
        let (at, header, range) = record?;
        let in_chunk = |e| RecordError::InChunk { at, inner: Box::new(e) };
        // A message's three fields found in one pass (the last of a name that repeats), without
        // making its `Fields`: moving those through the records' iterator was a measurable part
        // of a bag's ingest (measured: docs/benchmarks.md).
        let (mut op, mut conn, mut time) = (None, None, None);
        each_field(header, |name, value| match &header[name] {
            b"op" => op = Some(&header[value]),
            b"conn" => conn = Some(&header[value]),
            b"time" => time = Some(&header[value]),
            _ => {}
        })
        .map_err(in_chunk)?;
        match op_value(op)? {
            OP_CONNECTION => {
                let h = Fields::parse(header).map_err(in_chunk)?;
                let (schema, channel) = connection(&h, &buffer[range])?;
                items.push(Item::Schema { id: channel.schema_id, schema: Box::new(schema) });
                items.push(Item::Channel(Box::new(channel)));
            }
            OP_MESSAGE => items.push(Item::Message(RawMessage {
                channel: u32_value("conn", conn)?,
                log_time: time_value("time", time)?,
                publish_time: None,
                sequence: None,
                data: range,
            })),
            _ => {}
        }
    }
    Ok(Expanded { buffer, items, lost: Vec::new() })
}

#[derive(Debug, Default, Clone, serde::Serialize)]
pub struct BagFacts {
    pub version: String,
    pub connections: u32,
    pub chunks: u32,
    pub compressions: Vec<String>,
    /// "index" when read through the index, "scan" after a fall back to a linear scan.
    pub read: String,
}

/// A top-level record read from the file.
struct TopRecord {
    offset: u64,
    header: Fields,
    data: Vec<u8>,
}

pub struct BagEvents {
    path: PathBuf,
    file: BufReader<File>,
    size: u64,
    pos: u64,
    /// Chunk positions to visit (index mode) or None (scan until the index or the end).
    chunk_positions: Option<std::vec::IntoIter<u64>>,
    queued: std::collections::VecDeque<Event>,
    scan_end: u64,
    pub facts: BagFacts,
    pub index_damage: Option<Error>,
}

impl BagEvents {
    /// Opens a bag. `recover` allows a missing or damaged index (a linear scan instead); without
    /// it a bag whose index is gone is an error.
    pub fn open(path: &Path, recover: bool) -> Result<Self, Error> {
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let size = file.metadata().map_err(|e| Error::io(path, e))?.len();
        let mut ev = Self {
            path: path.to_owned(),
            file: BufReader::with_capacity(1 << 16, file),
            size,
            pos: 0,
            chunk_positions: None,
            queued: Default::default(),
            scan_end: size,
            facts: BagFacts { version: "2.0".into(), ..Default::default() },
            index_damage: None,
        };
        let mut magic = [0u8; 13];
        const BAG_MAGIC: &str = "the ROS bag header #ROSBAG V2.0";
        ev.file.read_exact(&mut magic).map_err(|_| Error::Truncated {
            path: path.to_owned(),
            offset: 0,
            expected: BAG_MAGIC,
            size,
        })?;
        if magic != MAGIC {
            return Err(Error::WrongMagic {
                path: path.to_owned(),
                format: "a ROS1 bag",
                magic: BAG_MAGIC,
                head: magic[..8].to_vec(),
            });
        }
        ev.pos = 13;
        let header = ev.read_record()?.ok_or_else(|| Error::Truncated {
            path: path.to_owned(),
            offset: 13,
            expected: "the bag header record",
            size,
        })?;
        const BAG_HEADER: &str = "the bag header record (op 0x03)";
        match header.header.op() {
            Ok(OP_BAG_HEADER) => {}
            Ok(op) => return Err(ev.unexpected(13, BAG_HEADER, op)),
            Err(problem) => return Err(ev.bad_record(13, BAG_HEADER, problem)),
        }
        let after_header = ev.pos;
        let index_pos = header
            .header
            .u64("index_pos")
            .map_err(|e| ev.bad_record(13, "a bag header with index_pos", e))?;
        ev.facts.connections = header.header.u32("conn_count").unwrap_or(0);
        ev.facts.chunks = header.header.u32("chunk_count").unwrap_or(0);
        match ev.read_index(index_pos) {
            Ok(()) => ev.facts.read = "index".into(),
            Err(e) if recover => {
                ev.index_damage = Some(e);
                ev.facts.read = "scan".into();
                ev.queued.clear();
                ev.chunk_positions = None;
                ev.scan_end = if index_pos > 0 && index_pos <= size { index_pos } else { size };
                ev.seek(after_header)?;
            }
            Err(e) => return Err(e),
        }
        Ok(ev)
    }

    pub fn size(&self) -> u64 {
        self.size
    }

    pub fn position(&self) -> u64 {
        self.pos
    }

    fn bad_record(&self, offset: u64, expected: &'static str, problem: RecordError) -> Error {
        Error::BagRecord { path: self.path.clone(), offset, expected, problem }
    }

    fn unexpected(&self, offset: u64, expected: &'static str, op: u8) -> Error {
        Error::UnexpectedRecord { path: self.path.clone(), offset, expected, op }
    }

    fn seek(&mut self, pos: u64) -> Result<(), Error> {
        self.file.seek(SeekFrom::Start(pos)).map_err(|e| Error::io(&self.path, e))?;
        self.pos = pos;
        Ok(())
    }

    /// Reads the record at the current position; None at the end of the file.
    fn read_record(&mut self) -> Result<Option<TopRecord>, Error> {
        let offset = self.pos;
        if offset >= self.size {
            return Ok(None);
        }
        let truncated = |expected: &'static str| Error::Truncated {
            path: self.path.clone(),
            offset,
            expected,
            size: self.size,
        };
        let mut len = [0u8; 4];
        let mut read_len = |f: &mut BufReader<File>| -> Option<u64> {
            f.read_exact(&mut len).ok().map(|_| u32::from_le_bytes(len) as u64)
        };
        let hlen = read_len(&mut self.file)
            .ok_or_else(|| truncated("a complete record (its header length)"))?;
        if offset + 8 + hlen > self.size {
            return Err(truncated("a complete record (its header)"));
        }
        let over_limit = |claimed| Error::OverLimit {
            path: self.path.clone(),
            offset,
            what: "a bag record",
            claimed,
            limit: RECORD_BYTES,
        };
        if hlen > RECORD_BYTES {
            return Err(over_limit(hlen));
        }
        let mut header = vec![0u8; hlen as usize];
        self.file
            .read_exact(&mut header)
            .map_err(|_| truncated("a complete record (its header)"))?;
        let dlen = read_len(&mut self.file)
            .ok_or_else(|| truncated("a complete record (its data length)"))?;
        if offset + 8 + hlen + dlen > self.size {
            return Err(truncated("a complete record (its data)"));
        }
        if hlen + dlen > RECORD_BYTES {
            return Err(over_limit(hlen + dlen));
        }
        // Read into the vector's spare room: zeroing a chunk's megabyte first was a third of the
        // reading thread's time.
        let mut data = Vec::with_capacity(dlen as usize);
        (&mut self.file)
            .take(dlen)
            .read_to_end(&mut data)
            .map_err(|_| truncated("a complete record (its data)"))?;
        if (data.len() as u64) < dlen {
            return Err(truncated("a complete record (its data)"));
        }
        self.pos = offset + 8 + hlen + dlen;
        let header = Fields::parse(header)
            .map_err(|e| self.bad_record(offset, "a valid record header", e))?;
        Ok(Some(TopRecord { offset, header, data }))
    }

    /// Reads connections and chunk infos from the index section; an error if it is not all there.
    fn read_index(&mut self, index_pos: u64) -> Result<(), Error> {
        // A bag with nothing recorded ends with an empty index: a valid recording of no messages.
        if index_pos == self.size && self.facts.chunks == 0 && self.facts.connections == 0 {
            self.chunk_positions = Some(Vec::new().into_iter());
            return Ok(());
        }
        if index_pos == 0 || index_pos >= self.size {
            return Err(Error::IndexMissing {
                path: self.path.clone(),
                index_pos,
                size: self.size,
            });
        }
        self.seek(index_pos)?;
        let mut chunks = Vec::new();
        while let Some(r) = self.read_record()? {
            let op = r.header.op().map_err(|e| self.bad_record(r.offset, "an index record", e))?;
            match op {
                OP_CONNECTION => {
                    let (schema, channel) = connection(&r.header, &r.data)
                        .map_err(|e| self.bad_record(r.offset, "a connection record", e))?;
                    self.queued.push_back(Event::Schema { id: channel.schema_id, schema });
                    self.queued.push_back(Event::Channel(channel));
                }
                OP_CHUNK_INFO => chunks.push(
                    r.header
                        .u64("chunk_pos")
                        .map_err(|e| self.bad_record(r.offset, "a chunk info record", e))?,
                ),
                other => {
                    return Err(self.unexpected(
                        r.offset,
                        "a connection or chunk info record in the index",
                        other,
                    ))
                }
            }
        }
        if chunks.len() as u32 != self.facts.chunks {
            return Err(Error::malformed(
                &self.path,
                index_pos,
                format!("{} chunk infos", self.facts.chunks),
                format!("{} in the index", chunks.len()),
            ));
        }
        chunks.sort_unstable();
        self.chunk_positions = Some(chunks.into_iter());
        Ok(())
    }

    fn chunk_event(&mut self, r: TopRecord) -> Result<Event, Error> {
        let field = |e| self.bad_record(r.offset, "a chunk record", e);
        let compression = r.header.string("compression").map_err(field)?;
        let size = r.header.u32("size").map_err(field)? as usize;
        if !self.facts.compressions.contains(&compression) {
            self.facts.compressions.push(compression.clone());
        }
        let bytes = r.data.len() as u64;
        let data = r.data;
        Ok(Event::Unit {
            place: Place { file: self.path.clone(), offset: r.offset, what: "chunk" },
            bytes,
            expand: Box::new(move || expand_chunk(&compression, size, &data)),
        })
    }
}

impl Iterator for BagEvents {
    type Item = Result<Event, Error>;

    fn next(&mut self) -> Option<Self::Item> {
        if let Some(e) = self.queued.pop_front() {
            return Some(Ok(e));
        }
        if let Some(positions) = &mut self.chunk_positions {
            let pos = positions.next()?;
            let r = self.seek(pos).and_then(|_| self.read_record());
            const INDEXED_CHUNK: &str = "a chunk record where the index places one";
            return Some(match r {
                Ok(Some(r)) => match r.header.op() {
                    Ok(OP_CHUNK) => self.chunk_event(r),
                    Ok(op) => Err(self.unexpected(pos, INDEXED_CHUNK, op)),
                    Err(e) => Err(self.bad_record(pos, INDEXED_CHUNK, e)),
                },
                Ok(None) => Err(Error::Truncated {
                    path: self.path.clone(),
                    offset: pos,
                    expected: INDEXED_CHUNK,
                    size: self.size,
                }),
                Err(e) => Err(e),
            });
        }
        loop {
            if self.pos >= self.scan_end {
                return None;
            }
            let r = match self.read_record() {
                Ok(Some(r)) => r,
                Ok(None) => return None,
                Err(e) => {
                    self.scan_end = 0;
                    return Some(Err(e));
                }
            };
            let op = match r.header.op() {
                Ok(op) => op,
                Err(e) => {
                    return Some(Err(self.bad_record(r.offset, "a record with an op field", e)))
                }
            };
            match op {
                OP_CHUNK => return Some(self.chunk_event(r)),
                OP_CONNECTION => match connection(&r.header, &r.data) {
                    Ok((schema, channel)) => {
                        self.queued.push_back(Event::Channel(channel.clone()));
                        return Some(Ok(Event::Schema { id: channel.schema_id, schema }));
                    }
                    Err(e) => {
                        return Some(Err(self.bad_record(r.offset, "a connection record", e)))
                    }
                },
                OP_INDEX | OP_CHUNK_INFO | OP_BAG_HEADER => continue,
                OP_MESSAGE => {
                    let (conn, time) = match (r.header.u32("conn"), r.header.time("time")) {
                        (Ok(c), Ok(t)) => (c, t),
                        (Err(e), _) | (_, Err(e)) => {
                            return Some(Err(self.bad_record(r.offset, "a message data record", e)))
                        }
                    };
                    let n = r.data.len();
                    let data = r.data;
                    return Some(Ok(Event::Unit {
                        place: Place { file: self.path.clone(), offset: r.offset, what: "message" },
                        bytes: n as u64,
                        expand: Box::new(move || {
                            Ok(Expanded {
                                buffer: data,
                                items: vec![Item::Message(RawMessage {
                                    channel: conn,
                                    log_time: time,
                                    publish_time: None,
                                    sequence: None,
                                    data: 0..n,
                                })],
                                lost: Vec::new(),
                            })
                        }),
                    }));
                }
                other => return Some(Err(self.unexpected(r.offset, "a ROS bag record", other))),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(fields: &[(&str, &[u8])]) -> Vec<u8> {
        let mut out = Vec::new();
        for (name, value) in fields {
            out.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
            out.extend_from_slice(name.as_bytes());
            out.push(b'=');
            out.extend_from_slice(value);
        }
        out
    }

    /// A repeated name reads as its last value, as rosbag's reader takes it.
    #[test]
    fn a_repeated_header_field_reads_as_its_last_and_a_missing_or_cut_one_is_an_error() {
        let bytes = header(&[
            ("op", &[2]),
            ("conn", &7u32.to_le_bytes()),
            ("a", b"1"),
            ("b", b"2"),
            ("c", b"3"),
            ("conn", &9u32.to_le_bytes()),
            ("d", b""),
        ]);
        let f = Fields::parse(bytes.as_slice()).unwrap();
        assert_eq!(f.op().unwrap(), 2);
        assert_eq!(f.u32("conn").unwrap(), 9);
        assert_eq!(
            (f.string("c").unwrap(), f.string("d").unwrap()),
            ("3".to_owned(), String::new())
        );
        assert!(matches!(f.bytes("e"), Err(RecordError::MissingField { .. })));
        let cut = &bytes[..bytes.len() - 1];
        assert!(matches!(Fields::parse(cut), Err(RecordError::FieldPastHeader)));
    }

    fn record(out: &mut Vec<u8>, header: &[u8], data: &[u8]) {
        out.extend_from_slice(&(header.len() as u32).to_le_bytes());
        out.extend_from_slice(header);
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(data);
    }

    fn time(s: u32, ns: u32) -> Vec<u8> {
        [s.to_le_bytes(), ns.to_le_bytes()].concat()
    }

    /// A chunk's messages read by the one-pass reading of their headers as `Fields` reads them:
    /// in any field order, with fields of other names, the last of a repeated name; a damaged
    /// header names its chunk byte.
    #[test]
    fn a_chunks_message_headers_read_as_fields_reads_them() {
        let mut chunk = Vec::new();
        record(
            &mut chunk,
            &header(&[("op", &[OP_MESSAGE]), ("conn", &3u32.to_le_bytes()), ("time", &time(1, 5))]),
            b"first",
        );
        let second = header(&[
            ("time", &time(2, 0)),
            ("extra", b"x"),
            ("conn", &4u32.to_le_bytes()),
            ("op", &[OP_MESSAGE]),
            ("conn", &6u32.to_le_bytes()),
        ]);
        record(&mut chunk, &second, b"second");
        let expanded = expand_chunk("none", chunk.len(), &chunk).unwrap();
        let messages: Vec<(u32, i64, &[u8])> = expanded
            .items
            .iter()
            .map(|item| match item {
                Item::Message(m) => (m.channel, m.log_time, &expanded.buffer[m.data.clone()]),
                _ => panic!("only messages"),
            })
            .collect();
        assert_eq!(
            messages,
            [(3, 1_000_000_005, &b"first"[..]), (6, 2_000_000_000, &b"second"[..])]
        );
        let f = Fields::parse(second.as_slice()).unwrap();
        assert_eq!((f.u32("conn").unwrap(), f.time("time").unwrap()), (6, 2_000_000_000));

        let at = chunk.len();
        let mut damaged = chunk.clone();
        record(&mut damaged, &second[..second.len() - 1], b"third");
        match expand_chunk("none", damaged.len(), &damaged) {
            Err(UnitError::Bag(RecordError::InChunk { at: found, inner })) => {
                assert_eq!(found, at);
                assert!(matches!(*inner, RecordError::FieldPastHeader), "{inner}");
            }
            other => panic!("expected a damaged header at chunk byte {at}: {other:?}"),
        }
        let mut untimed = chunk.clone();
        record(&mut untimed, &header(&[("op", &[OP_MESSAGE]), ("conn", &3u32.to_le_bytes())]), b"");
        assert!(matches!(
            expand_chunk("none", untimed.len(), &untimed),
            Err(UnitError::Bag(RecordError::MissingField { .. }))
        ));
    }

    /// A connection id of 2³² − 1 (the largest) is refused: its schema id would wrap to 0, "no
    /// schema" (found by fuzzing, where overflow checks are on; a release build wrapped).
    #[test]
    fn the_largest_connection_id_is_refused() {
        let connection_header = header(&[
            ("type", b"std_msgs/Empty"),
            ("md5sum", b"d41d8cd98f00b204e9800998ecf8427e"),
            ("message_definition", b""),
        ]);
        for (id, ok) in [(u32::MAX - 1, true), (u32::MAX, false)] {
            let h = header(&[("op", &[7]), ("conn", &id.to_le_bytes()), ("topic", b"/t")]);
            let fields = Fields::parse(h.as_slice()).unwrap();
            let read = connection(&fields, &connection_header);
            match read {
                Ok((_, channel)) => assert!(ok && channel.schema_id == id + 1),
                Err(e) => {
                    assert!(!ok && matches!(e, RecordError::ConnectionId { id: i } if i == id))
                }
            }
        }
    }
}
