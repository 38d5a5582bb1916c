//! `taxel inspect`: what `mcap info` / `rosbag info` show, from the summary section when the file
//! has one, else from a scan of every chunk.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::Record;
use serde::Serialize;

use crate::container::{Event, Item, SchemaDef};
use crate::error::{Damage, Error};
use crate::ingest::{detect, Format};
use crate::mcap::{chunk_records, McapEvents};
use crate::msglib::MsgLibrary;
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
    /// Messages per second between the topic's first and last message; None below two messages.
    pub rate_hz: Option<f64>,
    pub first_time: Option<i64>,
    pub last_time: Option<i64>,
    /// Where the definition comes from when not from the recording (`--msg-path`, taxel's
    /// standard set), or why there is none that decodes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub definition: Option<String>,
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

/// What a recording holds. `msg_path` supplies definitions a rosbag2 sqlite3 bag lacks.
pub fn inspect(path: &Path, msg_path: Option<&Path>) -> Result<Inspection, Error> {
    let library = MsgLibrary::open(msg_path)?;
    let topics_of = |tally: &Tally| topics_of(tally, &library);
    match detect(path)? {
        Format::Mcap => match inspect_mcap_summary(path, &library)? {
            Some(i) => Ok(i),
            None => inspect_mcap_scan(path, &library),
        },
        Format::Rosbag1 => {
            let mut events = BagEvents::open(path, false)?;
            let size = events.size();
            let (tally, mut facts) = scan(&mut events)?;
            facts.chunks = events.facts.chunks as u64;
            events.facts.compressions.iter().for_each(|c| add_compression(&mut facts, c));
            let mut i = finish(path, size, Default::default(), topics_of(&tally), facts, "scan");
            i.format = Format::Rosbag1;
            i.version = events.facts.version.clone();
            Ok(i)
        }
        Format::Rosbag2 => {
            let bag = rosbag2::open(path)?;
            let scratch = tempfile::tempdir().map_err(|e| Error::io(&std::env::temp_dir(), e))?;
            let mut topics: Vec<TopicSummary> = Vec::new();
            let mut all = Facts::default();
            let mut size = 0;
            for file in &bag.files {
                size += std::fs::metadata(file).map_or(0, |m| m.len());
                let (tally, facts) = match bag.storage {
                    rosbag2::Storage::Mcap => {
                        let mut events = McapEvents::open(file)?;
                        let (tally, mut facts) = scan(&mut events)?;
                        facts.chunks = events.facts.chunks;
                        facts.compressions = events.facts.compressions.clone();
                        (tally, facts)
                    }
                    rosbag2::Storage::Sqlite3 => scan(
                        &mut rosbag2::Db3Events::open(file, &bag, &library, false, scratch.path())?
                            .0,
                    )?,
                };
                // Channel ids are each file's own: files meet by topic, type and encoding.
                merge_topics(&mut topics, topics_of(&tally));
                all.messages += facts.messages;
                all.chunks += facts.chunks;
                facts.compressions.iter().for_each(|c| add_compression(&mut all, c));
                all.start = all.start.min(facts.start).or(facts.start);
                all.end = all.end.max(facts.end);
            }
            if !bag.compression_format.is_empty() {
                add_compression(
                    &mut all,
                    &format!(
                        "{} ({} mode)",
                        bag.compression_format,
                        bag.compression_mode.to_lowercase()
                    ),
                );
            }
            let mut i = finish(path, size, ("ros2".into(), String::new()), topics, all, "scan");
            i.format = Format::Rosbag2;
            i.version = bag.version.map(|v| v.to_string()).unwrap_or_default();
            Ok(i)
        }
    }
}

#[derive(Default)]
struct Tally {
    schemas: BTreeMap<u32, SchemaDef>,
    channels: BTreeMap<u32, (String, u32, String)>,
    counts: BTreeMap<u32, u64>,
    /// First and last log time per channel, where every message was seen.
    times: BTreeMap<u32, (i64, i64)>,
}

/// A file's topics: its channels by topic, type and encoding.
fn topics_of(tally: &Tally, library: &MsgLibrary) -> Vec<TopicSummary> {
    let mut topics: Vec<TopicSummary> = Vec::new();
    for (id, (topic, schema_id, encoding)) in &tally.channels {
        let schema = tally.schemas.get(schema_id).cloned();
        let type_name = schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
        let missing = schema.as_ref().is_some_and(|s| s.encoding.is_empty() && s.data.is_empty());
        let (resolved, provenance) = match library.resolve(schema, encoding) {
            Ok(r) => r,
            Err(e) => {
                (None, crate::msglib::Provenance { source: None, raw_reason: Some(e.to_string()) })
            }
        };
        let schema_encoding = resolved.map(|s| s.encoding).unwrap_or_default();
        let definition = match (provenance.source, provenance.raw_reason) {
            (Some(source), _) => Some(source),
            (None, Some(reason)) => Some(format!("none that decodes: {reason}")),
            (None, None) if missing => Some("none in the recording (pass --msg-path)".to_owned()),
            (None, None) => None,
        };
        let times = tally.times.get(id).copied();
        let summary = TopicSummary {
            topic: topic.clone(),
            channel_ids: vec![*id],
            type_name,
            schema_encoding,
            message_encoding: encoding.clone(),
            count: tally.counts.get(id).copied().unwrap_or(0),
            rate_hz: None,
            first_time: times.map(|t| t.0),
            last_time: times.map(|t| t.1),
            definition,
        };
        merge_topics(&mut topics, vec![summary]);
    }
    topics
}

/// Adds `more` to `topics`: the same topic, type and encoding add up.
fn merge_topics(topics: &mut Vec<TopicSummary>, more: Vec<TopicSummary>) {
    for m in more {
        match topics.iter_mut().find(|t| {
            t.topic == m.topic
                && t.type_name == m.type_name
                && t.message_encoding == m.message_encoding
        }) {
            Some(t) => {
                for id in m.channel_ids {
                    if !t.channel_ids.contains(&id) {
                        t.channel_ids.push(id);
                    }
                }
                t.count += m.count;
                t.first_time = t.first_time.min(m.first_time).or(t.first_time).or(m.first_time);
                t.last_time = t.last_time.max(m.last_time);
            }
            None => topics.push(m),
        }
    }
}

fn finish(
    path: &Path,
    size: u64,
    header: (String, String),
    mut topics: Vec<TopicSummary>,
    facts: Facts,
    source: &'static str,
) -> Inspection {
    let duration_s = match (facts.start, facts.end) {
        (Some(s), Some(e)) if e > s => (e - s) as f64 / 1e9,
        _ => 0.0,
    };
    for t in &mut topics {
        // A topic's own span where it is known (a scan); the recording's from a summary.
        let span_s = match (t.first_time, t.last_time) {
            (Some(a), Some(b)) => (b - a) as f64 / 1e9,
            _ => duration_s,
        };
        t.rate_hz = (t.count >= 2 && span_s > 0.0).then(|| (t.count - 1) as f64 / span_s);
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
fn inspect_mcap_summary(path: &Path, library: &MsgLibrary) -> Result<Option<Inspection>, Error> {
    let Some(summary) = crate::mcap::summary_section(path)? else { return Ok(None) };
    let size = std::fs::metadata(path).map_err(|e| Error::io(path, e))?.len();
    let Ok(records) = chunk_records(&summary) else { return Ok(None) };
    let mut tally = Tally::default();
    let mut facts = Facts::default();
    let mut have_stats = false;
    for (op, range) in records {
        let Some(Ok(r)) = crate::mcap::parse_record(op, &summary[range]) else { return Ok(None) };
        match r {
            Record::Schema { header, data } => {
                tally.schemas.insert(
                    header.id as u32,
                    SchemaDef {
                        name: header.name,
                        encoding: header.encoding,
                        data: data.into_owned(),
                    },
                );
            }
            Record::Channel(c) => {
                tally
                    .channels
                    .insert(c.id as u32, (c.topic, c.schema_id as u32, c.message_encoding));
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
                tally.counts =
                    s.channel_message_counts.iter().map(|(k, v)| (*k as u32, *v)).collect();
            }
            Record::ChunkIndex(c) => add_compression(&mut facts, &c.compression),
            _ => {}
        }
    }
    if !have_stats {
        return Ok(None);
    }
    Ok(Some(finish(path, size, read_header(path)?, topics_of(&tally, library), facts, "summary")))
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
fn inspect_mcap_scan(path: &Path, library: &MsgLibrary) -> Result<Inspection, Error> {
    let mut events = McapEvents::open(path)?;
    let size = events.size();
    let (tally, mut facts) = scan(&mut events)?;
    facts.chunks = events.facts.chunks;
    for c in &events.facts.compressions {
        add_compression(&mut facts, c);
    }
    let header = (events.facts.profile.clone(), events.facts.library.clone());
    Ok(finish(path, size, header, topics_of(&tally, library), facts, "scan"))
}

/// Schemas, channels and per-channel counts of every message of a container's events.
fn scan(events: &mut dyn Iterator<Item = Result<Event, Error>>) -> Result<(Tally, Facts), Error> {
    let mut tally = Tally::default();
    let mut facts = Facts::default();
    let count = |facts: &mut Facts, tally: &mut Tally, channel: u32, t: i64| {
        *tally.counts.entry(channel).or_default() += 1;
        let span = tally.times.entry(channel).or_insert((t, t));
        *span = (span.0.min(t), span.1.max(t));
        facts.messages += 1;
        facts.start = Some(facts.start.map_or(t, |s| s.min(t)));
        facts.end = Some(facts.end.map_or(t, |e| e.max(t)));
    };
    for event in events {
        match event? {
            Event::Schema { id, schema } => {
                tally.schemas.insert(id, schema);
            }
            Event::Channel(c) => {
                tally.channels.insert(c.id, (c.topic, c.schema_id, c.message_encoding));
            }
            Event::Unit { place, expand, .. } => {
                let mut x = expand().map_err(|what| Error::Damaged {
                    place: place.to_string(),
                    damage: Damage::Unit(what),
                })?;
                if let Some(loss) = x.lost.drain(..).next() {
                    return Err(Error::Damaged {
                        place: place.to_string(),
                        damage: Damage::Unit(loss.what),
                    });
                }
                for item in x.items {
                    match item {
                        Item::Schema { id, schema } => {
                            tally.schemas.insert(id, *schema);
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
