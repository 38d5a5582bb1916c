//! Length fields past what a reader takes into memory (`taxel_ingest::limits`): an error that
//! names the limit and the place, never the allocation the field asks for.

use std::path::Path;

use taxel_ingest::container::UnitError;
use taxel_ingest::ingest::{ingest, IngestOptions};
use taxel_ingest::limits::{CHUNK_BYTES, RECORD_BYTES};
use taxel_ingest::{Damage, Error};
use taxel_test_support::fixtures;

fn run(file: &Path) -> Result<taxel_topics::Recording, Error> {
    let dir = tempfile::tempdir().unwrap();
    let options = IngestOptions { topics: None, recover: false, jobs: 1, msg_path: None };
    ingest(&[file.to_owned()], &dir.path().join("out"), &options, &mut |_, _| {})
}

fn chunk_too_large(err: &Error, claimed: u64) -> bool {
    matches!(err, Error::Damaged { damage: Damage::Unit(UnitError::TooLarge { size, limit }), .. }
        if *size == claimed && *limit == CHUNK_BYTES)
}

#[test]
fn an_mcap_chunk_claiming_a_terabyte() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("big.mcap");
    let mut bytes = std::fs::read(fixtures().join("mcap/ros2_lz4.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    // Opcode, length, start and end times: the uncompressed size follows.
    let at = summary.chunk_indexes[0].chunk_start_offset as usize + 1 + 8 + 8 + 8;
    bytes[at..at + 8].copy_from_slice(&(1u64 << 40).to_le_bytes());
    std::fs::write(&file, bytes).unwrap();
    let err = run(&file).unwrap_err();
    assert!(chunk_too_large(&err, 1 << 40), "{err:?}");
}

#[test]
fn a_bag_chunk_claiming_four_gigabytes() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("big.bag");
    let mut bytes = std::fs::read(fixtures().join("ros1/push_lz4.bag")).unwrap();
    // The first chunk's header field `size=` (its uncompressed size, a u32).
    let field = b"\x09\x00\x00\x00size=";
    let chunk_op = bytes.windows(4).position(|w| w == b"op=\x05").unwrap();
    let at = chunk_op.saturating_sub(64)
        + bytes[chunk_op.saturating_sub(64)..]
            .windows(field.len())
            .position(|w| w == field)
            .unwrap()
        + field.len();
    bytes[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    std::fs::write(&file, bytes).unwrap();
    let err = run(&file).unwrap_err();
    assert!(chunk_too_large(&err, u32::MAX as u64), "{err:?}");
}

/// A record whose length fits in the (sparse) file but not under the limit.
#[test]
fn an_mcap_record_over_a_gigabyte() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sparse.mcap");
    let mut bytes = b"\x89MCAP0\r\n".to_vec();
    // A header record: profile and library, both empty.
    bytes.push(0x01);
    bytes.extend_from_slice(&8u64.to_le_bytes());
    bytes.extend_from_slice(&[0; 8]);
    let record_at = bytes.len() as u64;
    let claimed = RECORD_BYTES + 1;
    bytes.push(0x09);
    bytes.extend_from_slice(&claimed.to_le_bytes());
    std::fs::write(&file, &bytes).unwrap();
    let f = std::fs::OpenOptions::new().write(true).open(&file).unwrap();
    f.set_len(bytes.len() as u64 + claimed + 64).unwrap();
    drop(f);
    let err = run(&file).unwrap_err();
    assert!(
        matches!(&err, Error::OverLimit { path, offset, claimed: c, limit, .. }
            if *path == file && *offset == record_at && *c == claimed && *limit == RECORD_BYTES),
        "{err:?}"
    );
}

/// A rosbag2 topic id past what a channel id holds (2³² here) is refused with the id and the
/// file; it once wrapped to topic 0's channel.
#[test]
fn a_db3_topic_id_past_u32() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("push_sqlite");
    std::fs::create_dir(&bag).unwrap();
    let fixture = fixtures().join("ros2/push_sqlite");
    for name in ["metadata.yaml", "push_sqlite.db3"] {
        std::fs::copy(fixture.join(name), bag.join(name)).unwrap();
    }
    let db = rusqlite::Connection::open(bag.join("push_sqlite.db3")).unwrap();
    let past = 1i64 << 32;
    db.execute("UPDATE topics SET id = id + ?1", [past]).unwrap();
    db.execute("UPDATE messages SET topic_id = topic_id + ?1", [past]).unwrap();
    drop(db);
    let err = run(&bag).unwrap_err();
    assert!(matches!(err, Error::TopicId { id, .. } if id >= past), "{err:?}");
}
