//! `taxel inspect`: what `mcap info` / `rosbag info` show, from the summary section when the file
//! has one, else from a scan of every chunk.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::Record;
use serde::Serialize;

use crate::container::{Event, Item};
use crate::error::Error;
use crate::ingest::{detect, Format};
use crate::mcap::{chunk_records, McapEvents};
use crate::rosbag1::BagEvents;
use crate::rosbag2;

#[derive(Debug, Serialize)]
pub struct TopicSummary {
    pub topic: String,
    pub channel_ids: Vec<u32>,
    #[serde(rename = "type")]
    pub type_name: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub count: u64,
    pub rate_hz: f64,
}

#[derive(Debug, Serialize)]
pub struct Inspection {
    pub path: String,
    pub format: Format,
    pub version: String,
    pub profile: String,
    pub library: String,
    pub size: u64,
    pub compressions: Vec<String>,
    pub chunks: u64,
    pub message_count: u64,
    pub start_time: Option<i64>,
    pub end_time: Option<i64>,
    pub duration_s: f64,
    pub topics: Vec<TopicSummary>,
    pub attachments: u64,
    pub metadata: u64,
    /// "summary" when read from the summary section, "scan" when every chunk was read.
    pub source: &'static str,
}

pub fn inspect(path: &Path) -> Result<Inspection, Error> {
    match detect(path)? {
        Format::Mcap => match inspect_mcap_summary(path)? {
            Some(i) => Ok(i),
            None => inspect_mcap_scan(path),
        },
        Format::Rosbag1 => {
            let mut events = BagEvents::open(path, false)?;
            let size = events.size();
            let (tally, mut facts) = scan(&mut events)?;
            facts.chunks = events.facts.chunks as u64;
            events.facts.compressions.iter().for_each(|c| add_compression(&mut facts, c));
            let mut i = finish(path, size, Default::default(), tally, facts, "scan");
            i.format = Format::Rosbag1;
            i.version = events.facts.version.clone();
            Ok(i)
        }
        Format::Rosbag2 => {
            let bag = rosbag2::open(path)?;
            let mut all = (Tally::default(), Facts::default());
            let mut size = 0;
            for file in &bag.files {
                size += std::fs::metadata(file).map_or(0, |m| m.len());
                let (tally, facts) = match bag.storage {
                    rosbag2::Storage::Mcap => scan(&mut McapEvents::open(file)?)?,
                    rosbag2::Storage::Sqlite3 => {
                        let scratch = std::env::temp_dir();
                        scan(&mut rosbag2::Db3Events::open(file, &bag, None, false, &scratch)?.0)?
                    }
                };
                all.0.schemas.extend(tally.schemas);
                all.0.channels.extend(tally.channels);
                for (k, v) in tally.counts {
                    *all.0.counts.entry(k).or_default() += v;
                }
                all.1.messages += facts.messages;
                all.1.start = all.1.start.min(facts.start).or(facts.start);
                all.1.end = all.1.end.max(facts.end);
            }
            add_compression(&mut all.1, &bag.compression_format);
            let mut i = finish(path, size, ("ros2".into(), String::new()), all.0, all.1, "scan");
            i.format = Format::Rosbag2;
            i.version = bag.version.map(|v| v.to_string()).unwrap_or_default();
            Ok(i)
        }
    }
}

#[derive(Default)]
struct Tally {
    schemas: BTreeMap<u32, (String, String)>,
    channels: BTreeMap<u32, (String, u32, String)>,
    counts: BTreeMap<u32, u64>,
}

fn finish(path: &Path, size: u64, header: (String, String), tally: Tally, facts: Facts, source: &'static str) -> Inspection {
    let duration_s = match (facts.start, facts.end) {
        (Some(s), Some(e)) if e > s => (e - s) as f64 / 1e9,
        _ => 0.0,
    };
    let mut topics: Vec<TopicSummary> = Vec::new();
    for (id, (topic, schema_id, encoding)) in &tally.channels {
        let (type_name, schema_encoding) = tally.schemas.get(schema_id).cloned().unwrap_or_default();
        let count = tally.counts.get(id).copied().unwrap_or(0);
        match topics.iter_mut().find(|t| &t.topic == topic && t.type_name == type_name && &t.message_encoding == encoding) {
            Some(t) => {
                t.channel_ids.push(*id);
                t.count += count;
            }
            None => topics.push(TopicSummary {
                topic: topic.clone(),
                channel_ids: vec![*id],
                type_name,
                schema_encoding,
                message_encoding: encoding.clone(),
                count,
                rate_hz: 0.0,
            }),
        }
    }
    for t in &mut topics {
        t.rate_hz = if duration_s > 0.0 { t.count as f64 / duration_s } else { 0.0 };
    }
    Inspection {
        path: path.display().to_string(),
        format: Format::Mcap,
        version: "0".into(),
        profile: header.0,
        library: header.1,
        size,
        compressions: facts.compressions,
        chunks: facts.chunks,
        message_count: facts.messages,
        start_time: facts.start,
        end_time: facts.end,
        duration_s,
        topics,
        attachments: facts.attachments,
        metadata: facts.metadata,
        source,
    }
}

#[derive(Default)]
struct Facts {
    compressions: Vec<String>,
    chunks: u64,
    messages: u64,
    start: Option<i64>,
    end: Option<i64>,
    attachments: u64,
    metadata: u64,
}

fn add_compression(facts: &mut Facts, c: &str) {
    let c = if c.is_empty() { "none" } else { c };
    if !facts.compressions.iter().any(|x| x == c) {
        facts.compressions.push(c.to_owned());
    }
}

/// Reads the header record, the footer and the summary section; None when there is no usable
/// summary with statistics (an unindexed or truncated file).
fn inspect_mcap_summary(path: &Path) -> Result<Option<Inspection>, Error> {
    let mut f = File::open(path).map_err(|e| Error::io(path, e))?;
    let size = f.metadata().map_err(|e| Error::io(path, e))?.len();
    // Footer record (opcode, u64 length, 20-byte body) then the end magic: 37 bytes.
    if size < 8 + 37 {
        return Ok(None);
    }
    let mut tail = [0u8; 37];
    f.seek(SeekFrom::Start(size - 37)).and_then(|_| f.read_exact(&mut tail)).map_err(|e| Error::io(path, e))?;
    if &tail[29..] != crate::ingest::MCAP_MAGIC || tail[0] != 0x02 {
        return Ok(None);
    }
    let Ok(Record::Footer(footer)) = mcap::parse_record(0x02, &tail[9..29]) else { return Ok(None) };
    if footer.summary_start == 0 || footer.summary_start >= size - 37 {
        return Ok(None);
    }
    let mut summary = vec![0u8; (size - 37 - footer.summary_start) as usize];
    f.seek(SeekFrom::Start(footer.summary_start)).and_then(|_| f.read_exact(&mut summary)).map_err(|e| Error::io(path, e))?;
    let Ok(records) = chunk_records(&summary) else { return Ok(None) };
    let mut tally = Tally::default();
    let mut facts = Facts::default();
    let mut have_stats = false;
    for (op, range) in records {
        let Ok(r) = mcap::parse_record(op, &summary[range]) else { return Ok(None) };
        match r {
            Record::Schema { header, .. } => {
                tally.schemas.insert(header.id as u32, (header.name, header.encoding));
            }
            Record::Channel(c) => {
                tally.channels.insert(c.id as u32, (c.topic, c.schema_id as u32, c.message_encoding));
            }
            Record::Statistics(s) => {
                have_stats = true;
                facts.messages = s.message_count;
                facts.chunks = s.chunk_count as u64;
                facts.attachments = s.attachment_count as u64;
                facts.metadata = s.metadata_count as u64;
                if s.message_count > 0 {
                    facts.start = Some(s.message_start_time as i64);
                    facts.end = Some(s.message_end_time as i64);
                }
                tally.counts = s.channel_message_counts.iter().map(|(k, v)| (*k as u32, *v)).collect();
            }
            Record::ChunkIndex(c) => add_compression(&mut facts, &c.compression),
            _ => {}
        }
    }
    if !have_stats {
        return Ok(None);
    }
    Ok(Some(finish(path, size, read_header(path)?, tally, facts, "summary")))
}

fn read_header(path: &Path) -> Result<(String, String), Error> {
    let mut walker = crate::mcap::McapWalker::open(path)?;
    match walker.next() {
        Some(Ok(t)) => match t.record {
            Record::Header(h) => Ok((h.profile, h.library)),
            _ => Ok(Default::default()),
        },
        Some(Err(e)) => Err(e),
        None => Ok(Default::default()),
    }
}

/// Counts every message by expanding each chunk (files without a summary).
fn inspect_mcap_scan(path: &Path) -> Result<Inspection, Error> {
    let mut events = McapEvents::open(path)?;
    let size = events.size();
    let (tally, mut facts) = scan(&mut events)?;
    facts.chunks = events.facts.chunks;
    for c in &events.facts.compressions {
        add_compression(&mut facts, c);
    }
    let header = (events.facts.profile.clone(), events.facts.library.clone());
    Ok(finish(path, size, header, tally, facts, "scan"))
}

/// Schemas, channels and per-channel counts of every message of a container's events.
fn scan(events: &mut dyn Iterator<Item = Result<Event, Error>>) -> Result<(Tally, Facts), Error> {
    let mut tally = Tally::default();
    let mut facts = Facts::default();
    let count = |facts: &mut Facts, tally: &mut Tally, channel: u32, t: i64| {
        *tally.counts.entry(channel).or_default() += 1;
        facts.messages += 1;
        facts.start = Some(facts.start.map_or(t, |s| s.min(t)));
        facts.end = Some(facts.end.map_or(t, |e| e.max(t)));
    };
    for event in events {
        match event? {
            Event::Schema { id, schema } => {
                tally.schemas.insert(id, (schema.name, schema.encoding));
            }
            Event::Channel(c) => {
                tally.channels.insert(c.id, (c.topic, c.schema_id, c.message_encoding));
            }
            Event::Unit { place, expand, .. } => {
                let x = expand().map_err(|what| Error::Damaged { place: place.to_string(), what: what.to_string() })?;
                for item in x.items {
                    match item {
                        Item::Schema { id, schema } => {
                            tally.schemas.insert(id, (schema.name, schema.encoding));
                        }
                        Item::Channel(c) => {
                            tally.channels.insert(c.id, (c.topic, c.schema_id, c.message_encoding));
                        }
                        Item::Message(m) => count(&mut facts, &mut tally, m.channel, m.log_time),
                    }
                }
            }
            Event::Attachment { .. } => facts.attachments += 1,
            Event::Metadata { .. } => facts.metadata += 1,
        }
    }
    Ok((tally, facts))
}
