//! Damaged MCAP files: without --recover a clear error and no output; with it, exactly the
//! messages the truth lists as intact, with the original's values, and the damage as warnings.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use serde_json::Value;
use taxel_ingest::container::UnitError;
use taxel_ingest::ingest::{ingest, IngestOptions};
use taxel_ingest::{Damage, Error};

fn run(
    file: &Path,
    out: &Path,
    recover: bool,
) -> Result<taxel_topics::Recording, taxel_ingest::Error> {
    ingest(
        &[file.to_owned()],
        out,
        &IngestOptions { topics: None, recover, jobs: 2, msg_path: None },
        &mut |_, _| {},
    )
}

fn corrupt(name: &str) -> PathBuf {
    fixtures().join("corrupt").join(name)
}

/// Refused without --recover: the message names the file, the offset and the fault, and the
/// output directory does not appear (nor any partial one beside it).
fn refused(file: &Path, must_contain: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let err = run(file, &out, false).expect_err("damaged input must fail").to_string();
    assert!(err.contains(&file.display().to_string()), "{err}");
    for m in must_contain {
        assert!(err.contains(m), "{err:?} should say {m:?}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing may be left behind");
}

/// Salvaged with --recover: the intact messages of the truth, each with the original's values.
fn salvaged(file: &Path) -> taxel_topics::Recording {
    let truth = load_json(
        &file.with_extension(format!("{}.truth.json", file.extension().unwrap().to_str().unwrap())),
    );
    let original = load_json(
        &file
            .parent()
            .unwrap()
            .join(truth["derived_from"].as_str().unwrap())
            .with_extension("mcap.truth.json"),
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let rec = run(file, &out, true).unwrap();
    let intact = &truth["intact"];
    assert_eq!(rec.message_count, intact["message_count"].as_u64().unwrap());
    assert!(!rec.warnings.is_empty(), "damage is recorded");
    let on_disk = load_json(&out.join("recording.json"));
    assert_eq!(on_disk["warnings"].as_array().unwrap().len(), rec.warnings.len());
    for t in original["topics"].as_array().unwrap() {
        let topic = t["topic"].as_str().unwrap();
        let times: Vec<i64> = intact["messages"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|m| m[0] == topic)
            .map(|m| m[1].as_i64().unwrap())
            .collect();
        assert_eq!(times.len() as u64, intact["per_topic"][topic]["count"].as_u64().unwrap());
        compare_topic(&table_of(&out, topic), t, Some(&times)).unwrap_or_else(|e| panic!("{e}"));
    }
    rec
}

#[test]
fn truncated_inside_a_chunk() {
    let f = corrupt("ros2_lz4_truncated.mcap");
    // Chunk 28 starts at byte 393359 (the truth's damaged chunk) and is cut at 410401.
    refused(&f, &["at byte 393359", "truncated", "410401"]);
    let dir = tempfile::tempdir().unwrap();
    let err = run(&f, &dir.path().join("out"), false).unwrap_err();
    assert!(
        matches!(err, Error::Truncated { offset: 393359, size: 410401, .. }),
        "the cut chunk's start and the file's end: {err:?}"
    );
    salvaged(&f);
}

#[test]
fn bit_flip_fails_the_chunk_crc() {
    let f = corrupt("ros1_zstd_bitflip.mcap");
    let truth = load_json(&corrupt("ros1_zstd_bitflip.mcap.truth.json"));
    assert_eq!(truth["damage"]["chunk_index"], 22);
    refused(&f, &["CRC mismatch", "chunk at byte"]);
    let dir = tempfile::tempdir().unwrap();
    let err = run(&f, &dir.path().join("out"), false).unwrap_err();
    assert!(
        matches!(err, Error::Damaged { damage: Damage::Unit(UnitError::Crc { .. }), .. }),
        "{err:?}"
    );
    let rec = salvaged(&f);
    assert_eq!(rec.warnings.len(), 1);
    assert!(rec.warnings[0].what.contains("CRC mismatch"));
}

#[test]
fn empty_file() {
    let f = corrupt("empty.mcap");
    refused(&f, &["empty file"]);
    let dir = tempfile::tempdir().unwrap();
    let err = run(&f, &dir.path().join("out"), false).unwrap_err();
    assert!(matches!(err, Error::EmptyFile { .. }), "{err:?}");
    let dir = tempfile::tempdir().unwrap();
    let rec = run(&f, &dir.path().join("out"), true).unwrap();
    assert_eq!(rec.message_count, 0);
    assert!(rec.warnings[0].what.contains("empty file"));
}

#[test]
fn random_bytes_named_mcap() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("random.mcap");
    std::fs::copy(corrupt("not_a_bag.bag"), &f).unwrap();
    let out = dir.path().join("out");
    let err = run(&f, &out, false).unwrap_err();
    assert!(matches!(err, Error::WrongMagic { format: "an MCAP file", .. }), "{err:?}");
    let err = err.to_string();
    assert!(err.contains("at byte 0") && err.contains("not an MCAP file"), "{err}");
    assert!(!out.exists());
    let rec = run(&f, &out, true).unwrap();
    assert_eq!((rec.message_count, rec.warnings.len()), (0, 1));
    let v: Value = load_json(&out.join("recording.json"));
    assert!(v["warnings"][0]["what"].as_str().unwrap().contains("not an MCAP file"));
}

/// A damaged message index costs no message: an ingest reads no index (the chunks come in file
/// order), so every message of the truth is there, without --recover and without a warning.
#[test]
fn damaged_message_index_is_not_read() {
    use mcap::records::Record;
    use taxel_ingest::mcap::McapWalker;
    let original = fixtures().join("mcap/ros1_zstd.mcap");
    let index = McapWalker::open(&original)
        .unwrap()
        .map(Result::unwrap)
        .find(|r| matches!(r.record, Record::MessageIndex(_)));
    let at = index.expect("the writer indexes its chunks").offset as usize;
    // After the opcode, the record's length and the channel id: the entries' byte length, set
    // beyond the record's end.
    let mut bytes = std::fs::read(&original).unwrap();
    bytes[at + 11..at + 15].copy_from_slice(&u32::MAX.to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("damaged_index.mcap");
    std::fs::write(&f, &bytes).unwrap();
    assert!(McapWalker::open(&f).unwrap().any(|r| r.is_err()), "the index no longer parses");
    let out = dir.path().join("out");
    let rec = run(&f, &out, false).unwrap();
    let truth = load_json(&fixtures().join("mcap/ros1_zstd.mcap.truth.json"));
    assert_eq!(rec.message_count, truth["message_count"].as_u64().unwrap());
    assert!(rec.warnings.is_empty(), "{:?}", rec.warnings);
    for t in truth["topics"].as_array().unwrap() {
        compare_topic(&table_of(&out, t["topic"].as_str().unwrap()), t, None)
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

/// A chunk whose records claim more bytes than its record holds is refused at the chunk, by
/// opcode, without reading past the record.
#[test]
fn chunk_claiming_more_than_its_record() {
    use mcap::records::Record;
    use taxel_ingest::mcap::McapWalker;
    let original = fixtures().join("mcap/ros1_zstd.mcap");
    let chunk = McapWalker::open(&original)
        .unwrap()
        .map(Result::unwrap)
        .find(|r| matches!(r.record, Record::Chunk { .. }))
        .expect("a chunked file");
    let Record::Chunk { header, .. } = &chunk.record else { unreachable!() };
    // After the opcode and length: three times, the CRC, the compression name, then the
    // records' length.
    let at = chunk.offset as usize + 9 + 8 * 3 + 4 + 4 + header.compression.len();
    let mut bytes = std::fs::read(&original).unwrap();
    assert_eq!(
        bytes[at..at + 8],
        header.compressed_size.to_le_bytes(),
        "the records' length where the format puts it"
    );
    bytes[at..at + 8].copy_from_slice(&(header.compressed_size + 1000).to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("long_chunk.mcap");
    std::fs::write(&f, &bytes).unwrap();
    refused(
        &f,
        &[
            &format!("at byte {}", chunk.offset),
            "opcode 0x06",
            &format!("claim {} bytes", header.compressed_size + 1000),
        ],
    );
    // Salvaged, the walk stops at the damage: one warning, and the bytes it did not read are not
    // taken for something after the end magic.
    let rec = run(&f, &dir.path().join("out"), true).unwrap();
    assert_eq!(rec.warnings.len(), 1, "{:?}", rec.warnings);
    assert!(rec.warnings[0].what.contains("opcode 0x06"), "{:?}", rec.warnings);
}
