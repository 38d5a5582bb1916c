//! A file written in the test by the mcap crate's writer: one topic on channels with different
//! schemas and encodings (one table each, named by what they hold), two channels that share
//! topic, schema and encoding (one table), an encoding taxel does not decode (raw bytes, with the
//! reason), an attachment and a metadata record (listed in recording.json). The ROS1 message
//! bytes are copied from a fixture written by mcap-ros1-support.

mod common;

use std::collections::BTreeMap;

use arrow::array::AsArray;
use common::*;
use taxel_ingest::ingest::{ingest, IngestOptions};

#[test]
fn channels_schemas_attachments_and_metadata() {
    let fixture = std::fs::read(fixtures().join("mcap/ros1_zstd.mcap")).unwrap();
    let episode: Vec<mcap::Message> = mcap::MessageStream::new(&fixture)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/episode")
        .collect();
    let string_schema = episode[0].channel.schema.clone().unwrap();

    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("mixed.mcap");
    let mut w = mcap::WriteOptions::new()
        .profile("ros1")
        .create(std::io::BufWriter::new(std::fs::File::create(&file).unwrap()))
        .unwrap();
    let meta = BTreeMap::new();
    let ros1 =
        w.add_schema(&string_schema.name, &string_schema.encoding, &string_schema.data).unwrap();
    let proto = w.add_schema("pkg.Proto", "protobuf", &[10, 3, 1, 2, 3]).unwrap();
    let mixed_ros1 = w.add_channel(ros1, "/mixed", "ros1", &meta).unwrap();
    let mixed_proto = w.add_channel(proto, "/mixed", "protobuf", &meta).unwrap();
    let same_a = w.add_channel(ros1, "/same", "ros1", &meta).unwrap();
    let same_b = w
        .add_channel(
            ros1,
            "/same",
            "ros1",
            &BTreeMap::from([("callerid".to_owned(), "/b".to_owned())]),
        )
        .unwrap();
    let mut t = 1_000u64;
    for m in &episode {
        for ch in [mixed_ros1, same_a, same_b] {
            t += 1;
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: 0,
                    log_time: t,
                    publish_time: t,
                },
                &m.data,
            )
            .unwrap();
        }
        t += 1;
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: mixed_proto,
                sequence: 0,
                log_time: t,
                publish_time: t,
            },
            &[8, t as u8],
        )
        .unwrap();
    }
    w.attach(&mcap::Attachment {
        log_time: 5,
        create_time: 4,
        name: "calib/hand.yaml".into(),
        media_type: "application/yaml".into(),
        data: b"fx: 1.0\n".as_slice().into(),
    })
    .unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "robot".into(),
        metadata: BTreeMap::from([("arm".to_owned(), "kuka iiwa".to_owned())]),
    })
    .unwrap();
    w.finish().unwrap();
    drop(w);

    let out = dir.path().join("out");
    let rec = ingest(
        &[file],
        &out,
        &IngestOptions { topics: None, recover: false, jobs: 2, msg_path: None },
        &mut |_, _| {},
    )
    .unwrap();
    let names: Vec<&str> = rec.tables.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["mixed.std_msgs.String.ros1", "mixed.pkg.Proto.protobuf", "same"]);
    let same = &rec.tables[2];
    assert_eq!(
        same.channels.iter().map(|c| c.id).collect::<Vec<_>>(),
        vec![same_a as u32, same_b as u32]
    );
    assert_eq!(same.rows, 2 * episode.len() as u64);
    let raw = &rec.tables[1];
    assert!(!raw.decoded);
    assert!(raw.raw_reason.as_deref().unwrap().contains("protobuf"), "{:?}", raw.raw_reason);
    let raw_table = read_table(&out.join(&raw.file));
    let data = raw_table.column_by_name("data").unwrap().as_binary::<i32>();
    assert_eq!(data.value(0), &[8u8, (1000 + 4) as u8]);
    let text = read_table(&out.join(&rec.tables[0].file));
    let strings = text.column_by_name("data").unwrap().as_string::<i32>();
    assert_eq!(strings.value(0), "episode_start 0");

    assert_eq!(rec.attachments.len(), 1);
    let a = &rec.attachments[0];
    assert_eq!(
        (a.name.as_str(), a.media_type.as_str(), a.log_time, a.create_time, a.size),
        ("calib/hand.yaml", "application/yaml", 5, 4, 8)
    );
    assert_eq!(std::fs::read(out.join(&a.file)).unwrap(), b"fx: 1.0\n");
    assert_eq!(rec.metadata[0].entries, vec![("arm".to_owned(), "kuka iiwa".to_owned())]);
    assert!(!out.join("topics/.partial").exists());
}
