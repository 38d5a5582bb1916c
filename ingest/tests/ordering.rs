//! Topic tables are in log-time order, stable for equal times, whatever order the recording
//! stores its messages in: a file written in the test by the mcap crate's writer with one chunk
//! per message, in reverse time order, so that rows arrive out of order across the pipeline's
//! batches and the table is merged from sorted runs (in two passes).

mod common;

use std::collections::BTreeMap;

use arrow::array::AsArray;
use arrow::datatypes::TimestampNanosecondType;
use common::*;
use taxel_ingest::ingest::{ingest, IngestOptions};

fn ingest_with(
    file: &std::path::Path,
    out: &std::path::Path,
    jobs: usize,
) -> taxel_topics::Recording {
    let options = IngestOptions { topics: None, recover: false, jobs, msg_path: None };
    ingest(&[file.to_owned()], out, &options, &mut |_, _| {}).unwrap()
}

#[test]
fn tables_are_in_log_time_order_whatever_the_chunk_order() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("reversed.mcap");
    // Enough chunks for more sorted runs than one merge pass takes (64).
    let n: u32 = 17_000;
    // Messages i and i+1 (i even) share a time; file order runs from the latest time to the first.
    let time = |i: u32| 1_000_000 + u64::from((n - 1 - i) / 2) * 1_000;
    {
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(1))
            .create(std::io::BufWriter::new(std::fs::File::create(&file).unwrap()))
            .unwrap();
        let schema = w.add_schema("pkg.Sample", "protobuf", b"").unwrap();
        let channel = w.add_channel(schema, "/samples", "protobuf", &BTreeMap::new()).unwrap();
        for i in 0..n {
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: i,
                log_time: time(i),
                publish_time: time(i),
            };
            w.write_to_known_channel(&header, &i.to_le_bytes()).unwrap();
        }
        w.finish().unwrap();
    }
    let out = dir.path().join("out");
    let rec = ingest_with(&file, &out, 2);
    let table = &rec.tables[0];
    assert!(
        table.merged_runs > 64,
        "rows arrived across batches out of order: {} runs",
        table.merged_runs
    );
    let batch = read_table(&out.join(&table.file));
    let times = batch.column_by_name("log_time").unwrap().as_primitive::<TimestampNanosecondType>();
    assert_eq!(times.len(), n as usize);
    let data = batch.column_by_name("data").unwrap().as_binary::<i32>();
    let got: Vec<(i64, u32)> = (0..batch.num_rows())
        .map(|r| (times.value(r), u32::from_le_bytes(data.value(r).try_into().unwrap())))
        .collect();
    let mut want: Vec<(i64, u32)> = (0..n).map(|i| (time(i) as i64, i)).collect();
    // By time; for equal times, the order of the file.
    want.sort_by_key(|&(t, i)| (t, i));
    assert_eq!(got, want);
    assert!(!out.join("topics/.partial").exists());
}

/// Tables are made in the order in which the file first defines their channels, whatever the
/// batches and the timing of the workers: channels defined in the first chunk as 3, 1, 2 (the
/// summary at the end lists them again, by id), then one chunk per message, for files smaller
/// than a batch, files whose chunks fill the pipeline's batches exactly and files whose chunks
/// do not.
#[test]
fn tables_are_made_in_the_order_the_file_defines_them() {
    for messages in [10u32, 255, 256, 257, 512] {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("defined.mcap");
        {
            let mut w = mcap::WriteOptions::new()
                .compression(None)
                .chunk_size(Some(1))
                .create(std::io::BufWriter::new(std::fs::File::create(&file).unwrap()))
                .unwrap();
            let schema = w.add_schema("pkg.Sample", "protobuf", b"").unwrap();
            for (id, topic) in [(3, "/c"), (1, "/a"), (2, "/b")] {
                w.add_channel_with_id(id, schema, topic, "protobuf", &BTreeMap::new()).unwrap();
            }
            for i in 0..messages {
                let header = mcap::records::MessageHeader {
                    channel_id: [3, 1, 2][i as usize % 3],
                    sequence: i,
                    log_time: u64::from(i),
                    publish_time: u64::from(i),
                };
                w.write_to_known_channel(&header, &i.to_le_bytes()).unwrap();
            }
            w.finish().unwrap();
        }
        for jobs in [1, 2] {
            let out = dir.path().join(format!("out{jobs}"));
            let rec = ingest_with(&file, &out, jobs);
            let topics: Vec<&str> = rec.tables.iter().map(|t| t.topic.as_str()).collect();
            assert_eq!(topics, ["/c", "/a", "/b"], "{messages} messages, {jobs} workers");
        }
    }
}

/// Equal times keep the order of the file across chunks, whichever topic a chunk starts with:
/// the second chunk's first message (on another topic) is earlier than anything in the first,
/// and each chunk holds a message of /a at the same time.
#[test]
fn equal_times_keep_file_order_across_chunks_of_several_topics() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("ties.mcap");
    {
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .create(std::io::BufWriter::new(std::fs::File::create(&file).unwrap()))
            .unwrap();
        let schema = w.add_schema("pkg.Sample", "protobuf", b"").unwrap();
        let a = w.add_channel(schema, "/a", "protobuf", &BTreeMap::new()).unwrap();
        let b = w.add_channel(schema, "/b", "protobuf", &BTreeMap::new()).unwrap();
        let chunks: [&[(u16, u64)]; 2] = [&[(a, 1_165), (b, 2_000)], &[(b, 1_000), (a, 1_165)]];
        let mut sequence = 0;
        for chunk in chunks {
            for &(channel_id, log_time) in chunk {
                sequence += 1;
                let header = mcap::records::MessageHeader {
                    channel_id,
                    sequence,
                    log_time,
                    publish_time: log_time,
                };
                w.write_to_known_channel(&header, &sequence.to_le_bytes()).unwrap();
            }
            w.flush().unwrap();
        }
        w.finish().unwrap();
    }
    let out = dir.path().join("out");
    let rec = ingest_with(&file, &out, 2);
    let a = rec.tables.iter().find(|t| t.topic == "/a").unwrap();
    let batch = read_table(&out.join(&a.file));
    let data = batch.column_by_name("data").unwrap().as_binary::<i32>();
    let order: Vec<u32> = (0..batch.num_rows())
        .map(|r| u32::from_le_bytes(data.value(r).try_into().unwrap()))
        .collect();
    assert_eq!(order, [1, 4], "the first chunk's /a message, then the second's");
}
