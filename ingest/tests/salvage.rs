//! A salvage whose damaged chunk held the definitions: files written in the test by the mcap
//! crate's writer (lz4, zstd, uncompressed), their schemas and channels all in the first chunk,
//! and a bit of that chunk flipped. With `--recover` every message of the other chunks is kept,
//! with the values the truth of the original recording gives them, through the summary's copies of
//! the definitions; without a summary they are lost, with one warning per channel. The same for
//! the ROS1 bag fixtures, whose index section repeats the connections.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use common::*;
use taxel_ingest::ingest::{ingest, IngestOptions};

/// The messages of the ros1_zstd fixture (written by mcap-ros1-support) rewritten into small
/// chunks, every schema and channel defined before the first message, so inside the first chunk.
fn rewrite(to: &Path, compression: Option<mcap::Compression>, summary: bool) {
    let fixture = std::fs::read(fixtures().join("mcap/ros1_zstd.mcap")).unwrap();
    let messages: Vec<mcap::Message> =
        mcap::MessageStream::new(&fixture).unwrap().map(Result::unwrap).collect();
    let mut w = mcap::WriteOptions::new()
        .profile("ros1")
        .compression(compression)
        .chunk_size(Some(16 << 10))
        .emit_summary_records(summary)
        .create(std::io::BufWriter::new(std::fs::File::create(to).unwrap()))
        .unwrap();
    let mut channels = BTreeMap::new();
    for m in &messages {
        let c = &m.channel;
        channels.entry(c.id).or_insert_with(|| {
            let s = c.schema.as_ref().unwrap();
            let schema = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
            w.add_channel(schema, &c.topic, &c.message_encoding, &c.metadata).unwrap()
        });
    }
    for m in &messages {
        let header = mcap::records::MessageHeader {
            channel_id: channels[&m.channel.id],
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        w.write_to_known_channel(&header, &m.data).unwrap();
    }
    w.finish().unwrap();
}

/// Flips a bit in the middle of the first chunk's records; the log times of its messages by
/// topic, as the mcap crate reads them from the undamaged file. `indexed` is the same recording
/// with a summary (the writer lays out the data section the same either way).
fn damage_first_chunk(file: &Path, indexed: &Path) -> BTreeMap<String, Vec<i64>> {
    let mut bytes = std::fs::read(file).unwrap();
    let summary = mcap::Summary::read(&std::fs::read(indexed).unwrap()).unwrap().unwrap();
    let first = &summary.chunk_indexes[0];
    let mut lost: BTreeMap<String, Vec<i64>> = BTreeMap::new();
    for m in summary.stream_chunk(&bytes, first).unwrap() {
        let m = m.unwrap();
        lost.entry(m.channel.topic.clone()).or_default().push(m.log_time as i64);
    }
    assert!(summary.chunk_indexes.len() > 3, "the test needs chunks after the damaged one");
    let at = (first.chunk_start_offset + first.chunk_length / 2) as usize;
    bytes[at] ^= 0x10;
    std::fs::write(file, bytes).unwrap();
    lost
}

fn salvage(file: &Path, out: &Path) -> taxel_topics::Recording {
    let options = IngestOptions { topics: None, recover: true, jobs: 2, msg_path: None };
    ingest(&[file.to_owned()], out, &options, &mut |_, _| {}).unwrap()
}

/// Salvages `file`, losing only its damaged chunk: every message of `truth` but the `lost` ones is
/// in its topic's table with its values, and no other warning is given.
fn salvaged_all_but(
    file: &Path,
    truth: &serde_json::Value,
    lost: &BTreeMap<String, Vec<i64>>,
    name: &str,
) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let rec = salvage(file, &out);
    assert_eq!(rec.warnings.len(), 1, "{name}: only the chunk is lost: {:?}", rec.warnings);
    let mut kept = 0;
    for t in truth["topics"].as_array().unwrap() {
        let topic = t["topic"].as_str().unwrap();
        let gone = lost.get(topic).cloned().unwrap_or_default();
        let times: Vec<i64> = t["messages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["log_time"].as_i64().unwrap())
            .filter(|t| !gone.contains(t))
            .collect();
        kept += times.len() as u64;
        compare_topic(&table_of(&out, topic), t, Some(&times))
            .unwrap_or_else(|e| panic!("{name} {topic}: {e}"));
    }
    assert_eq!(rec.message_count, kept, "{name}");
    assert!(!lost.is_empty() && kept > 0, "{name}: messages on both sides of the damage");
}

#[test]
fn the_summary_defines_what_a_damaged_chunk_defined() {
    let truth = load_json(&fixtures().join("mcap/ros1_zstd.mcap.truth.json"));
    for (name, compression) in [
        ("lz4", Some(mcap::Compression::Lz4)),
        ("zstd", Some(mcap::Compression::Zstd)),
        ("none", None),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(format!("{name}.mcap"));
        rewrite(&file, compression, true);
        let lost = damage_first_chunk(&file, &file);
        salvaged_all_but(&file, &truth, &lost, name);
    }
}

#[test]
fn without_a_summary_the_lost_channels_are_counted_once_each() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("lz4.mcap");
    let indexed = dir.path().join("indexed.mcap");
    rewrite(&file, Some(mcap::Compression::Lz4), false);
    rewrite(&indexed, Some(mcap::Compression::Lz4), true);
    let lost: usize = damage_first_chunk(&file, &indexed).values().map(Vec::len).sum();
    let rec = salvage(&file, &dir.path().join("out"));
    let fixture = std::fs::read(fixtures().join("mcap/ros1_zstd.mcap")).unwrap();
    let channels = mcap::Summary::read(&fixture).unwrap().unwrap().channels.len();
    let per_channel: Vec<_> = rec.warnings.iter().filter(|w| w.what.contains("channel")).collect();
    assert_eq!(per_channel.len(), channels, "{:?}", rec.warnings);
    assert_eq!(rec.message_count, 0, "no definition survives");
    let counted: u64 = per_channel.iter().map(|w| w.messages_lost.unwrap()).sum();
    let all = load_json(&fixtures().join("mcap/ros1_zstd.mcap.truth.json"))["message_count"]
        .as_u64()
        .unwrap();
    assert_eq!(counted, all - lost as u64, "every message after the damaged chunk is counted");
}

/// A record's header fields, by name.
type Fields = BTreeMap<String, Vec<u8>>;

/// The records of a ROS1 bag after its magic: (header fields, data range).
fn bag_records(bytes: &[u8]) -> Vec<(Fields, std::ops::Range<usize>)> {
    let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    let mut records = Vec::new();
    let mut at = 13;
    while at < bytes.len() {
        let hlen = u32_at(at);
        let mut fields = BTreeMap::new();
        let mut f = at + 4;
        while f < at + 4 + hlen {
            let len = u32_at(f);
            let field = &bytes[f + 4..f + 4 + len];
            let eq = field.iter().position(|&b| b == b'=').unwrap();
            fields
                .insert(String::from_utf8(field[..eq].to_vec()).unwrap(), field[eq + 1..].to_vec());
            f += 4 + len;
        }
        let data = at + 8 + hlen..at + 8 + hlen + u32_at(at + 4 + hlen);
        at = data.end;
        records.push((fields, data));
    }
    records
}

/// The bag fixtures (written by rosbag) with the first chunk's compressed stream broken: the connections the
/// chunk defined come from the index section, and every message of the other chunks is kept.
#[test]
fn the_index_defines_what_a_damaged_bag_chunk_defined() {
    for name in ["push_lz4", "push_bz2"] {
        let original = fixtures().join(format!("ros1/{name}.bag"));
        let truth = load_json(&original.with_extension("bag.truth.json"));
        let mut bytes = std::fs::read(&original).unwrap();
        let records = bag_records(&bytes);
        let op = |fields: &Fields| fields["op"][0];
        let topics: BTreeMap<Vec<u8>, String> = records
            .iter()
            .filter(|(f, _)| op(f) == 0x07)
            .map(|(f, _)| (f["conn"].clone(), String::from_utf8(f["topic"].clone()).unwrap()))
            .collect();
        let first = records.iter().position(|(f, _)| op(f) == 0x05).unwrap();
        let chunk = records[first].1.clone();
        // The index data records after the chunk list its messages: (secs, nsecs, offset) each.
        let mut lost: BTreeMap<String, Vec<i64>> = BTreeMap::new();
        for (f, data) in records[first + 1..].iter().take_while(|(f, _)| op(f) == 0x04) {
            for entry in bytes[data.clone()].chunks(12) {
                let word =
                    |i: usize| u32::from_le_bytes(entry[i..i + 4].try_into().unwrap()) as i64;
                lost.entry(topics[&f["conn"]].clone())
                    .or_default()
                    .push(word(0) * 1_000_000_000 + word(4));
            }
        }
        assert!(records.iter().filter(|(f, _)| op(f) == 0x05).count() > 3);
        // In the compression's magic: a bag's chunks carry no CRC, and a bit flipped inside lz4's
        // literals would decompress to wrong values rather than lose the chunk.
        bytes[chunk.start + 1] ^= 0x10;
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(format!("{name}.bag"));
        std::fs::write(&file, bytes).unwrap();
        salvaged_all_but(&file, &truth, &lost, name);
    }
}
