//! The official MCAP conformance suite (foxglove/mcap tests/conformance/data): every input read by
//! taxel's streaming reader (the walker and chunk expansion that `ingest` uses) must yield the
//! records of its expected JSON, normalised as the suite does: file order, chunks replaced by
//! their records, no Chunk or MessageIndex records, fields sorted by name, integers as decimal
//! strings and bytes as arrays of decimal strings.
//!
//! The suite belongs to the MCAP project: its 416 real inputs (the `pad` variants, with unknown
//! bytes inside records, included) are read in place from `../shared/fixtures/mcap-conformance/`,
//! never copied into this repository.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mcap::records::Record;
use serde_json::{json, Value};
use taxel_ingest::mcap::{chunk_records, decompress_chunk, McapWalker};

fn bytes(b: &[u8]) -> Value {
    json!(b.iter().map(|x| x.to_string()).collect::<Vec<_>>())
}

fn int_map<K: ToString, V: ToString>(m: &BTreeMap<K, V>) -> Value {
    Value::Object(m.iter().map(|(k, v)| (k.to_string(), json!(v.to_string()))).collect())
}

/// (type, fields sorted by name) as the suite writes them; None for records it leaves out.
fn normalise(r: &Record) -> Option<Value> {
    let s = |v: &dyn ToString| json!(v.to_string());
    let (ty, mut fields): (&str, Vec<(&str, Value)>) = match r {
        Record::Header(h) => {
            ("Header", vec![("library", json!(h.library)), ("profile", json!(h.profile))])
        }
        Record::Footer(f) => (
            "Footer",
            vec![
                ("summary_crc", s(&f.summary_crc)),
                ("summary_offset_start", s(&f.summary_offset_start)),
                ("summary_start", s(&f.summary_start)),
            ],
        ),
        Record::Schema { header, data } => (
            "Schema",
            vec![
                ("data", bytes(data)),
                ("encoding", json!(header.encoding)),
                ("id", s(&header.id)),
                ("name", json!(header.name)),
            ],
        ),
        Record::Channel(c) => (
            "Channel",
            vec![
                ("id", s(&c.id)),
                ("message_encoding", json!(c.message_encoding)),
                ("metadata", json!(c.metadata)),
                ("schema_id", s(&c.schema_id)),
                ("topic", json!(c.topic)),
            ],
        ),
        Record::Message { header, data } => (
            "Message",
            vec![
                ("channel_id", s(&header.channel_id)),
                ("data", bytes(data)),
                ("log_time", s(&header.log_time)),
                ("publish_time", s(&header.publish_time)),
                ("sequence", s(&header.sequence)),
            ],
        ),
        Record::ChunkIndex(c) => (
            "ChunkIndex",
            vec![
                ("chunk_length", s(&c.chunk_length)),
                ("chunk_start_offset", s(&c.chunk_start_offset)),
                ("compressed_size", s(&c.compressed_size)),
                ("compression", json!(c.compression)),
                ("message_end_time", s(&c.message_end_time)),
                ("message_index_length", s(&c.message_index_length)),
                ("message_index_offsets", int_map(&c.message_index_offsets)),
                ("message_start_time", s(&c.message_start_time)),
                ("uncompressed_size", s(&c.uncompressed_size)),
            ],
        ),
        Record::Attachment { header, data, .. } => (
            "Attachment",
            vec![
                ("create_time", s(&header.create_time)),
                ("data", bytes(data)),
                ("log_time", s(&header.log_time)),
                ("media_type", json!(header.media_type)),
                ("name", json!(header.name)),
            ],
        ),
        Record::AttachmentIndex(a) => (
            "AttachmentIndex",
            vec![
                ("create_time", s(&a.create_time)),
                ("data_size", s(&a.data_size)),
                ("length", s(&a.length)),
                ("log_time", s(&a.log_time)),
                ("media_type", json!(a.media_type)),
                ("name", json!(a.name)),
                ("offset", s(&a.offset)),
            ],
        ),
        Record::Statistics(st) => (
            "Statistics",
            vec![
                ("attachment_count", s(&st.attachment_count)),
                ("channel_count", s(&st.channel_count)),
                ("channel_message_counts", int_map(&st.channel_message_counts)),
                ("chunk_count", s(&st.chunk_count)),
                ("message_count", s(&st.message_count)),
                ("message_end_time", s(&st.message_end_time)),
                ("message_start_time", s(&st.message_start_time)),
                ("metadata_count", s(&st.metadata_count)),
                ("schema_count", s(&st.schema_count)),
            ],
        ),
        Record::Metadata(m) => {
            ("Metadata", vec![("metadata", json!(m.metadata)), ("name", json!(m.name))])
        }
        Record::MetadataIndex(m) => (
            "MetadataIndex",
            vec![("length", s(&m.length)), ("name", json!(m.name)), ("offset", s(&m.offset))],
        ),
        Record::SummaryOffset(o) => (
            "SummaryOffset",
            vec![
                ("group_length", s(&o.group_length)),
                ("group_opcode", s(&o.group_opcode)),
                ("group_start", s(&o.group_start)),
            ],
        ),
        Record::DataEnd(d) => ("DataEnd", vec![("data_section_crc", s(&d.data_section_crc))]),
        Record::Chunk { .. } | Record::MessageIndex(_) | Record::Unknown { .. } => return None,
    };
    fields.sort_by(|a, b| a.0.cmp(b.0));
    Some(
        json!({"type": ty, "fields": fields.into_iter().map(|(k, v)| json!([k, v])).collect::<Vec<_>>()}),
    )
}

fn stream(path: &Path) -> Result<Vec<Value>, String> {
    let mut out = Vec::new();
    for top in McapWalker::open(path).map_err(|e| e.to_string())? {
        let top = top.map_err(|e| e.to_string())?;
        if let Record::Chunk { header, data } = &top.record {
            let buf = decompress_chunk(header, data).map_err(|e| e.to_string())?;
            for (op, range) in chunk_records(&buf).map_err(|e| e.to_string())? {
                let r = mcap::parse_record(op, &buf[range]).map_err(|e| e.to_string())?;
                out.extend(normalise(&r));
            }
        } else {
            out.extend(normalise(&top.record));
        }
    }
    Ok(out)
}

fn inputs(root: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for dir in std::fs::read_dir(root).unwrap().flatten().filter(|e| e.path().is_dir()) {
        for f in std::fs::read_dir(dir.path()).unwrap().flatten() {
            if f.path().extension().is_some_and(|e| e == "mcap") {
                v.push(f.path());
            }
        }
    }
    v.sort();
    v
}

#[test]
fn streamed_reader_passes_the_conformance_suite() {
    let Some(root) = common::shared("mcap-conformance") else { return };
    let inputs = inputs(&root);
    let mut failures = Vec::new();
    for input in &inputs {
        let expected = common::load_json(&input.with_extension("json"));
        match stream(input) {
            Ok(records) if Value::Array(records.clone()) == expected["records"] => {}
            Ok(records) => {
                let want = expected["records"].as_array().unwrap();
                let first = records
                    .iter()
                    .zip(want)
                    .position(|(a, b)| a != b)
                    .unwrap_or(records.len().min(want.len()));
                failures.push(format!(
                    "{}: record {first} differs: got {} want {}",
                    input.display(),
                    records.get(first).map_or("nothing".into(), |r| r.to_string()),
                    want.get(first).map_or("nothing".into(), |r| r.to_string())
                ));
            }
            Err(e) => failures.push(format!("{}: {e}", input.display())),
        }
    }
    let passed = inputs.len() - failures.len();
    println!("MCAP conformance: {passed} of {} inputs pass ({})", inputs.len(), root.display());
    assert_eq!(inputs.len(), 416, "the suite has 416 inputs");
    assert!(
        failures.is_empty(),
        "{passed}/{} pass; failures:\n{}",
        inputs.len(),
        failures.join("\n")
    );
}
