//! The Parquet encoding runs on every worker (each leaf column of each table on its own; the
//! truth-file tests run with one worker and with several): the files carry the Arrow schema in
//! their footer as a plain `ArrowWriter` writes it, so that readers restore timestamps and types,
//! and a table larger than a row group is split into several.

mod common;

use common::*;
use parquet::file::reader::{FileReader, SerializedFileReader};
use taxel_ingest::ingest::{ingest, IngestOptions};

#[test]
fn tables_carry_the_arrow_schema_in_their_footer() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let rec = ingest(
        &[fixtures().join("mcap/ros1_zstd.mcap")],
        &out,
        &IngestOptions { topics: None, recover: false, jobs: 3, msg_path: None },
        &mut |_, _| {},
    )
    .unwrap();
    assert!(rec.tables.iter().any(|t| t.schema.contains("[]")), "the recording has list columns");
    for t in &rec.tables {
        let footer =
            SerializedFileReader::new(std::fs::File::open(out.join(&t.file)).unwrap()).unwrap();
        let keys =
            footer.metadata().file_metadata().key_value_metadata().cloned().unwrap_or_default();
        assert!(
            keys.iter().any(|kv| kv.key == "ARROW:schema"),
            "{}: no Arrow schema in the footer",
            t.file
        );
    }
}

/// A table larger than a row group is written as several, each closed on the workers, and reads
/// back byte for byte: 400 raw messages of 64 KiB from the mcap crate's writer.
#[test]
fn a_table_larger_than_a_row_group_reads_back_whole() {
    use arrow::array::{Array, AsArray};
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("large.mcap");
    // Noise (xorshift), so that compression leaves the row groups their size.
    let message = |i: u32| -> Vec<u8> {
        let mut x = 0x9e37_79b9_7f4a_7c15u64 ^ u64::from(i);
        (0..65_536)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 32) as u8
            })
            .collect()
    };
    {
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .create(std::io::BufWriter::new(std::fs::File::create(&file).unwrap()))
            .unwrap();
        let schema = w.add_schema("pkg.Blob", "protobuf", b"").unwrap();
        let channel = w.add_channel(schema, "/blobs", "protobuf", &Default::default()).unwrap();
        for i in 0..400u32 {
            let t = 1_000_000 + u64::from(i) * 1_000;
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: i,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, &message(i)).unwrap();
        }
        w.finish().unwrap();
    }
    let out = dir.path().join("out");
    let rec = ingest(
        &[file],
        &out,
        &IngestOptions { topics: None, recover: false, jobs: 2, msg_path: None },
        &mut |_, _| {},
    )
    .unwrap();
    let path = out.join(&rec.tables[0].file);
    let footer = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
    assert!(
        footer.metadata().num_row_groups() >= 2,
        "{} row groups",
        footer.metadata().num_row_groups()
    );
    let table = read_table(&path);
    let data = table.column_by_name("data").unwrap().as_binary::<i32>();
    assert_eq!(data.len(), 400);
    for i in 0..400u32 {
        assert!(data.value(i as usize) == message(i).as_slice(), "message {i} differs");
    }
}
