//! taxel-fuzz: the bodies of the fuzz targets. Untrusted bytes go through each reader, which may
//! refuse them but must not panic, hang or allocate past its limits (`taxel_ingest::limits`);
//! the round trip must give back exactly what the mcap crate's writer wrote. `cargo fuzz run
//! TARGET --features libfuzzer` (`make fuzz`) runs them under libFuzzer from `fuzz_targets/`;
//! `tests/corpora.rs` replays every saved input, so that a crash once found stays fixed.
//!
//! ```
//! // Bytes that are no recording are refused, not a panic.
//! taxel_fuzz::mcap(b"\x89MCAP0\r\n\x01\xff\xff\xff\xff\xff\xff\xff\xff");
//! ```

use std::collections::BTreeMap;
use std::path::Path;

use arrow::array::{Array, AsArray};
use arrow::datatypes::TimestampNanosecondType;
use taxel_ingest::decode::Codec;
use taxel_ingest::ingest::{ingest, IngestOptions};

/// Ingests `data` as a file named `name`, strictly and with `--recover`, and inspects it.
fn ingest_bytes(name: &str, data: &[u8]) {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let file = dir.path().join(name);
    std::fs::write(&file, data).expect("the input written");
    for recover in [false, true] {
        let options = IngestOptions { topics: None, recover, jobs: 1, msg_path: None };
        let out = dir.path().join(if recover { "recovered" } else { "strict" });
        let _ = ingest(std::slice::from_ref(&file), &out, &options, &mut |_, _| {});
    }
    let _ = taxel_ingest::inspect::inspect(&file, None);
}

/// An MCAP file: the record walk, chunk decompression and CRCs, definitions, decoding.
pub fn mcap(data: &[u8]) {
    ingest_bytes("input.mcap", data);
}

/// A ROS1 bag: records, the index, bz2 and lz4 chunks, connection headers, decoding.
pub fn rosbag1(data: &[u8]) {
    ingest_bytes("input.bag", data);
}

/// A rosbag2 `.db3`: SQLite pages read directly, b-trees, overflow chains, CDR decoding.
pub fn db3(data: &[u8]) {
    ingest_bytes("input.db3", data);
}

/// The first byte picks ROS 1 or ROS 2; then the root type's name, a newline, its definition.
fn named_definition(data: &[u8]) -> Option<(&'static str, &'static str, String, &[u8])> {
    let (&dialect, rest) = data.split_first()?;
    let (schema, message) = if dialect % 2 == 0 { ("ros1msg", "ros1") } else { ("ros2msg", "cdr") };
    let newline = rest.iter().position(|&b| b == b'\n')?;
    Some((
        schema,
        message,
        String::from_utf8_lossy(&rest[..newline]).into_owned(),
        &rest[newline + 1..],
    ))
}

/// A message definition (`.msg` text with its dependencies, after the dialect byte and the root
/// type's name), parsed and laid out as columns.
pub fn msgdef(data: &[u8]) {
    let Some((schema, message, root, text)) = named_definition(data) else { return };
    let _ = Codec::compile(&root, schema, text, message);
}

/// A definition and messages both from the input: as [`msgdef`]'s to the first NUL byte, then
/// each message a length byte and its bytes. The columns of the messages that decode must make
/// an Arrow struct of the layout.
pub fn decode(data: &[u8]) {
    decoded(data);
}

/// [`decode`], saying how many messages decoded (the corpus test checks that the seeds reach the
/// decoder rather than stop at their definition).
pub fn decoded(data: &[u8]) -> usize {
    let Some((schema, message, root, rest)) = named_definition(data) else { return 0 };
    let (definition, mut messages) = match rest.iter().position(|&b| b == 0) {
        Some(at) => (&rest[..at], &rest[at + 1..]),
        None => (rest, &[][..]),
    };
    let codec = Codec::compile(&root, schema, definition, message).codec;
    if codec.raw_reason().is_some() {
        return 0;
    }
    let (mut rows, mut pending, mut decoded) = (codec.new_rows(), 0, 0);
    while let Some((&len, rest)) = messages.split_first() {
        let (one, rest) = rest.split_at((len as usize).min(rest.len()));
        messages = rest;
        match codec.decode(one, &mut rows) {
            Ok(()) => (decoded, pending) = (decoded + 1, pending + 1),
            // A failed message may leave the builders uneven: the pipeline starts its rows anew.
            Err(_) => (rows, pending) = (codec.new_rows(), 0),
        }
        if decoded % 8 == 0 {
            assemble(&codec, &mut rows, std::mem::take(&mut pending));
        }
    }
    assemble(&codec, &mut rows, pending);
    decoded
}

/// The `len` rows decoded since the last call as one Arrow struct array, which they must make
/// (with a length of its own, as a message without fields, such as `std_msgs/Empty`, has no
/// column to give one).
fn assemble(codec: &Codec, rows: &mut taxel_ingest::decode::column::StructColumn, len: usize) {
    let taxel_ingest::decode::layout::FieldLayout::Struct(fields) = codec.layout() else {
        unreachable!("message layouts are structs")
    };
    let columns = rows.finish_columns();
    let fields = taxel_ingest::decode::layout::struct_fields(&fields);
    if let Err(e) = arrow::array::StructArray::try_new_with_length(fields, columns, None, len) {
        panic!("decoded columns that make no struct array: {e}");
    }
    *rows = codec.new_rows();
}

/// A NumPy `.npz` simulator log: the zip archive, `.npy` headers, the layout inference.
pub fn npz(data: &[u8]) {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let file = dir.path().join("input.npz");
    std::fs::write(&file, data).expect("the input written");
    let options = taxel_simlog::SimOptions { map: None, task: None, fps: None };
    let _ = taxel_simlog::import(&file, &dir.path().join("out"), &options);
}

/// The differential target: the input is a recipe (the writer's options, then messages on three
/// channels with their times and bytes) for the mcap crate's writer; the file it writes must
/// ingest to exactly those messages, each topic in log-time order, equal times in writing order.
pub fn mcap_roundtrip(data: &[u8]) {
    let Some((&options, mut rest)) = data.split_first() else { return };
    let Some((&chunk, r)) = rest.split_first() else { return };
    rest = r;
    let compression = match options % 4 {
        1 => Some(mcap::Compression::Lz4),
        2 => Some(mcap::Compression::Zstd),
        _ => None,
    };
    let indexed = options & 8 == 0;
    let dir = tempfile::tempdir().expect("a temporary directory");
    let file = dir.path().join("written.mcap");
    let mut w = mcap::WriteOptions::new()
        .compression(compression)
        .use_chunks(options & 4 == 0)
        .chunk_size(Some((chunk as u64 + 1) * 64))
        .emit_summary_records(indexed)
        .emit_chunk_indexes(indexed)
        .emit_message_indexes(indexed)
        .create(std::io::BufWriter::new(std::fs::File::create(&file).expect("a file")))
        .expect("a writer");
    let channels: Vec<u16> = (0..3)
        .map(|c| {
            w.add_channel(0, &format!("/c{c}"), "application/octet-stream", &BTreeMap::new())
                .expect("a channel")
        })
        .collect();
    let mut written: BTreeMap<String, Vec<(i64, i64, Vec<u8>)>> = BTreeMap::new();
    let mut publish = 0;
    while let Some((&head, r)) = rest.split_first() {
        let Some((&len, r)) = r.split_first() else { break };
        let (payload, r) = r.split_at((len as usize).min(r.len()));
        rest = r;
        let channel = head as usize % 3;
        let log_time = 1_000 + (head as u64 >> 2) * 7_919 % 1_000;
        publish += 1;
        let header = mcap::records::MessageHeader {
            channel_id: channels[channel],
            sequence: publish as u32,
            log_time,
            publish_time: publish,
        };
        w.write_to_known_channel(&header, payload).expect("a message written");
        let topic = format!("/c{channel}");
        written.entry(topic).or_default().push((log_time as i64, publish as i64, payload.to_vec()));
    }
    w.finish().expect("the file finished");
    drop(w);

    let out = dir.path().join("out");
    let options = IngestOptions { topics: None, recover: false, jobs: 1, msg_path: None };
    let recording = ingest(std::slice::from_ref(&file), &out, &options, &mut |_, _| {})
        .unwrap_or_else(|e| panic!("the mcap crate's file does not ingest: {e}"));
    let total: usize = written.values().map(Vec::len).sum();
    assert_eq!(recording.message_count, total as u64, "messages ingested");
    for (topic, mut messages) in written {
        messages.sort_by_key(|m| m.0);
        assert_eq!(read_raw(&out, &topic), messages, "{topic}");
    }
}

/// A raw table's rows: log time, publish time, bytes.
fn read_raw(out: &Path, topic: &str) -> Vec<(i64, i64, Vec<u8>)> {
    let tables = taxel_topics::reader::TopicTables::open(out).expect("topic tables");
    let batches = tables.table(topic).expect("the topic's table");
    let mut rows = Vec::new();
    for batch in batches.read(&["log_time", "publish_time", "data"], 4096).expect("readable") {
        let batch = batch.expect("a batch");
        let times = |i: usize| batch.column(i).as_primitive::<TimestampNanosecondType>().clone();
        let (log, publish) = (times(0), times(1));
        let data = batch.column(2).as_binary::<i32>();
        for row in 0..batch.num_rows() {
            rows.push((log.value(row), publish.value(row), data.value(row).to_vec()));
        }
        assert_eq!(data.null_count(), 0);
    }
    rows
}
