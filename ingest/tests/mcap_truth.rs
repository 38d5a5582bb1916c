//! Every topic of every MCAP fixture, ingested, gives exactly the values of its truth file, with
//! one worker and with several (Parquet columns are encoded on every worker).

mod common;

use std::path::Path;

use common::*;
use taxel_ingest::ingest::{ingest, IngestOptions};

fn options(jobs: usize) -> IngestOptions {
    IngestOptions { topics: None, recover: false, jobs, msg_path: None }
}

fn check(file: &Path, truth: &Path) {
    for jobs in [1, 3] {
        check_with(file, truth, jobs);
    }
}

fn check_with(file: &Path, truth: &Path, jobs: usize) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let rec = ingest(&[file.to_owned()], &out, &options(jobs), &mut |_, _| {})
        .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let truth = load_json(truth);
    assert_eq!(rec.message_count, truth["message_count"].as_u64().unwrap(), "{}", file.display());
    assert_eq!(rec.start_time, truth["start_time"].as_i64());
    assert_eq!(rec.end_time, truth["end_time"].as_i64());
    let topics = truth["topics"].as_array().unwrap();
    assert_eq!(rec.tables.len(), topics.len());
    for t in topics {
        let topic = t["topic"].as_str().unwrap();
        let info = rec.tables.iter().find(|x| x.topic == topic).unwrap();
        assert_eq!(info.type_name, t["message_type"].as_str().unwrap());
        assert_eq!(info.message_encoding, t["message_encoding"].as_str().unwrap());
        if let Some(id) = t.get("channel_id") {
            assert_eq!(
                info.channels.iter().map(|c| c.id as u64).collect::<Vec<_>>(),
                vec![id.as_u64().unwrap()]
            );
        }
        let n = compare_topic(&table_of(&out, topic), t, None)
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert_eq!(n as u64, t["message_count"].as_u64().unwrap());
    }
}

#[test]
fn ros1_zstd() {
    let f = fixtures().join("mcap/ros1_zstd.mcap");
    check(&f, &f.with_extension("mcap.truth.json"));
}

#[test]
fn ros2_lz4() {
    let f = fixtures().join("mcap/ros2_lz4.mcap");
    check(&f, &f.with_extension("mcap.truth.json"));
}

#[test]
fn json_uncompressed() {
    let f = fixtures().join("mcap/json_uncompressed.mcap");
    check(&f, &f.with_extension("mcap.truth.json"));
}

#[test]
fn ros2_unindexed() {
    let f = fixtures().join("mcap/ros2_unindexed.mcap");
    check(&f, &f.with_extension("mcap.truth.json"));
}

#[test]
fn rosbag2_mcap_storage() {
    check(
        &fixtures().join("ros2/push_mcap/push_mcap.mcap"),
        &fixtures().join("ros2/push_mcap.truth.json"),
    );
}

#[test]
fn one_job_and_many_give_the_same_tables() {
    let f = fixtures().join("mcap/ros2_lz4.mcap");
    let dir = tempfile::tempdir().unwrap();
    ingest(std::slice::from_ref(&f), &dir.path().join("one"), &options(1), &mut |_, _| {}).unwrap();
    ingest(&[f], &dir.path().join("four"), &options(4), &mut |_, _| {}).unwrap();
    for topic in ["/xServTopic", "/camera/color/image_raw", "/episode"] {
        assert_eq!(
            table_of(&dir.path().join("one"), topic),
            table_of(&dir.path().join("four"), topic),
            "{topic}"
        );
    }
}
