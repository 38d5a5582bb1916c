//! End-to-end on recordings from the wild: the test data other projects keep (rosbag.js, rosbag2,
//! webviz, the MCAP project, rosbag2parquet), read in place from `../shared/fixtures/real/`, and
//! files that real writers (the mcap library, SQLite itself) make in the test. Every message
//! taxel writes is compared, field by field, with readers independent of it
//! (`tests/python/compare_real.py`: rosbags, the MCAP project's reader with mcap-ros2-support,
//! Python's sqlite3 with rosbags' CDR deserializer).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;
use taxel_test_support::{python, root, shared};

fn taxel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_taxel")).args(args).output().expect("taxel runs")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn ok_json(out: Output) -> Value {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn ingest(recording: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["--json", "ingest", s(recording), "--out", s(out)];
    args.extend_from_slice(extra);
    ok_json(taxel(&args))
}

/// The independent readers' comparison of `recording` with taxel's output in `out`.
fn compare(recording: &Path, out: &Path, flags: &[&str]) -> Value {
    let o = Command::new(python())
        .arg(root().join("tests/python/compare_real.py"))
        .arg(recording)
        .arg(out)
        .args(flags)
        .output()
        .unwrap();
    assert!(o.status.success(), "compare_real.py: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn assert_same(recording: &Path, out: &Path, flags: &[&str]) -> Value {
    let report = compare(recording, out, flags);
    assert_eq!(report["mismatches"], 0, "{}: {report:#}", recording.display());
    report
}

fn table<'a>(rec: &'a Value, topic: &str) -> &'a Value {
    rec["tables"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["topic"] == topic)
        .unwrap_or_else(|| panic!("no table for {topic}"))
}

/// Every message of every recording in `real/` that taxel decodes equals the independent
/// readers' decoding, in the same (log-time) order.
#[test]
fn every_real_recording_matches_the_independent_readers() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let recordings = [
        "rosbag.js/fixtures/example-lz4.bag",
        "rosbag.js/fixtures/example-unsorted-chunks.bag",
        "rosbag.js/fixtures/no-messages.bag",
        "rosbag2/rosbag2_tests/resources/mcap/cdr_test",
        "rosbag2/rosbag2_py/test/resources/sqlite3/talker",
        "rosbag2/rosbag2_py/test/resources/mcap/wbag",
        "rosbag2/rosbag2_py/test/resources/mcap/reindex_test_bags/multiple_files",
        "rosbag2/rosbag2_cpp/test/rosbag2_cpp/bags/topics_and_services.db3",
        "mcap/testdata/db3/chatter.db3",
        "rosbag2parquet/testdata/array_msgs",
        "webviz/packages/webviz-core/public/fixtures/bag-with-empty-message-definition.bag",
    ];
    let mut total = 0;
    for (i, name) in recordings.iter().enumerate() {
        let out = dir.path().join(i.to_string());
        let rec = ingest(&real.join(name), &out, &[]);
        let report = assert_same(&real.join(name), &out, &[]);
        assert_eq!(rec["message_count"], report["messages"], "{name}");
        total += report["messages"].as_u64().unwrap();
    }
    assert!(total > 16_000, "{total} messages compared");
}

/// Chunks stored out of time order (2 s, 3 s, 1 s) give a table in log-time order (the order
/// rosbags reads them in).
#[test]
fn chunks_out_of_time_order_give_a_table_in_time_order() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let bag = real.join("rosbag.js/fixtures/example-unsorted-chunks.bag");
    let out = dir.path().join("t");
    let rec = ingest(&bag, &out, &[]);
    let foo = table(&rec, "foo");
    assert_eq!(
        (foo["rows"].as_u64(), foo["first_log_time"].as_i64(), foo["last_log_time"].as_i64()),
        (Some(3), Some(1_000_000_000), Some(3_000_000_000))
    );
    assert_same(&bag, &out, &[]);
}

/// A nested message without fields takes one byte in CDR: `test_msgs/msg/Arrays` with
/// `Constants[3]` decodes (MCAP storage) and matches mcap-ros2-support.
#[test]
fn empty_nested_messages_in_cdr() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let bag = real.join("rosbag2/rosbag2_tests/resources/mcap/cdr_test");
    let rec = ingest(&bag, &dir.path().join("t"), &[]);
    let arrays = table(&rec, "/array_topic");
    assert_eq!(
        (arrays["decoded"].as_bool(), arrays["rows"].as_u64()),
        (Some(true), Some(4)),
        "{arrays:#}"
    );
    assert!(
        arrays["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("constants_values")),
        "{arrays:#}"
    );
    assert_same(&bag, &dir.path().join("t"), &[]);
}

/// Placeholder definitions that do not consume the messages (rosbag2's talker.db3: `uint8 level`
/// for rcl_interfaces/msg/Log) keep the raw bytes with the reason; the right definitions on
/// --msg-path take precedence and decode them as rosbags does.
#[test]
fn definitions_that_do_not_fit_keep_raw_bytes_and_msg_path_wins() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let bag = real.join("rosbag2/rosbag2_py/test/resources/sqlite3/talker");
    let before = listing(&bag);
    let rec = ingest(&bag, &dir.path().join("raw"), &[]);
    let rosout = table(&rec, "/rosout");
    assert_eq!(rosout["decoded"], false);
    assert!(rosout["raw_reason"].as_str().unwrap().contains("does not fit"), "{rosout:#}");
    assert_same(&bag, &dir.path().join("raw"), &[]);
    // rcl_interfaces/msg/Log as rosbags' Humble type store defines it, written as a .msg file.
    let msgs = dir.path().join("msgs");
    let written = Command::new(python())
        .arg("-c")
        .arg(
            "import sys, pathlib\nfrom rosbags.typesys import Stores, get_typestore\n\
             ts = get_typestore(Stores.ROS2_HUMBLE)\n\
             p = pathlib.Path(sys.argv[1]) / 'rcl_interfaces' / 'msg'\np.mkdir(parents=True)\n\
             (p / 'Log.msg').write_text(ts.gendefhash('rcl_interfaces/msg/Log', {}, 2)[0])\n",
        )
        .arg(&msgs)
        .output()
        .unwrap();
    assert!(written.status.success(), "{}", String::from_utf8_lossy(&written.stderr));
    let rec = ingest(&bag, &dir.path().join("decoded"), &["--msg-path", s(&msgs)]);
    let rosout = table(&rec, "/rosout");
    assert_eq!(rosout["decoded"], true, "{rosout:#}");
    assert!(rosout["definition_source"].as_str().unwrap().contains("Log.msg"), "{rosout:#}");
    let report = assert_same(&bag, &dir.path().join("decoded"), &["--store-types"]);
    assert_eq!(report["topics"]["/rosout"]["reference"], 10);
    // Reading the WAL-mode bag leaves its folder as it was (no -wal or -shm beside it), here in
    // a writable copy so that SQLite could have written there.
    let copy = dir.path().join("talker");
    std::fs::create_dir(&copy).unwrap();
    for name in &before {
        writable_copy(&bag.join(name), &copy);
    }
    ok_json(taxel(&["--json", "inspect", s(&copy)]));
    ingest(&copy, &dir.path().join("again"), &[]);
    assert_eq!(listing(&copy), before);
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `inspect` on rosbag2 MCAP bags: per-topic counts of a 5-file bag whose channel ids differ
/// from file to file (against metadata.yaml's counts), the zstd chunks, no rate for one message.
#[test]
fn inspect_split_and_chunked_rosbag2_mcap_bags() {
    let Some(real) = shared("real") else { return };
    let wbag = real.join("rosbag2/rosbag2_py/test/resources/mcap/wbag");
    let i = ok_json(taxel(&["--json", "inspect", s(&wbag)]));
    let meta: serde_yaml::Value =
        serde_yaml::from_str(&std::fs::read_to_string(wbag.join("metadata.yaml")).unwrap())
            .unwrap();
    let info = &meta["rosbag2_bagfile_information"];
    for t in info["topics_with_message_count"].as_sequence().unwrap() {
        let name = t["topic_metadata"]["name"].as_str().unwrap();
        let row = i["topics"].as_array().unwrap().iter().find(|r| r["topic"] == name).unwrap();
        assert_eq!(row["count"].as_u64(), t["message_count"].as_u64(), "{name}");
    }
    assert_eq!(i["message_count"].as_u64(), info["message_count"].as_u64());
    assert_eq!(i["chunks"], 5);
    assert_eq!(i["compressions"], serde_json::json!(["zstd"]));
    let one =
        ok_json(taxel(&["--json", "inspect", s(&real.join("rosbag2parquet/testdata/array_msgs"))]));
    for t in one["topics"].as_array().unwrap() {
        assert_eq!((t["count"].as_u64(), &t["rate_hz"]), (Some(1), &Value::Null), "{t:#}");
    }
}

/// A bag recorded before Iron has no message_definitions: inspect and ingest take the standard
/// types from taxel's set without --msg-path, and --msg-path (a ROS install's layout) wins.
#[test]
fn bags_without_definitions() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let chatter = real.join("mcap/testdata/db3/chatter.db3");
    let i = ok_json(taxel(&["--json", "inspect", s(&chatter)]));
    assert!(i["topics"][0]["definition"].as_str().unwrap().contains("standard"), "{i:#}");
    let rec = ingest(&chatter, &dir.path().join("t"), &[]);
    assert!(table(&rec, "/chatter")["definition_source"].as_str().unwrap().contains("Humble"));
    assert_same(&chatter, &dir.path().join("t"), &[]);
    let share = dir.path().join("opt/ros/galactic/share/std_msgs/msg");
    std::fs::create_dir_all(&share).unwrap();
    std::fs::write(share.join("String.msg"), "# the data\nstring data\n").unwrap();
    let i = ok_json(taxel(&[
        "--json",
        "inspect",
        s(&chatter),
        "--msg-path",
        s(&dir.path().join("opt/ros/galactic")),
    ]));
    assert!(i["topics"][0]["definition"].as_str().unwrap().contains("String.msg"), "{i:#}");
}

/// An empty bag (no connections, no chunks, the index at the end) is a recording of nothing.
#[test]
fn an_empty_bag_is_a_recording_with_no_messages() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let bag = real.join("rosbag.js/fixtures/no-messages.bag");
    assert_eq!(ok_json(taxel(&["--json", "inspect", s(&bag)]))["message_count"], 0);
    let rec = ingest(&bag, &dir.path().join("t"), &[]);
    assert_eq!(
        (rec["message_count"].as_u64(), rec["tables"].as_array().map(Vec::len)),
        (Some(0), Some(0))
    );
}

/// Service-event topics in sqlite3: decoded from the `.srv` text the bag stores (request and
/// response as rosbag2 records them); without it they are kept raw and the other topics decode.
#[test]
fn service_events_in_sqlite3() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let db = real.join("rosbag2/rosbag2_cpp/test/rosbag2_cpp/bags/topics_and_services.db3");
    let rec = ingest(&db, &dir.path().join("t"), &[]);
    let events = table(&rec, "/add_two_ints/_service_event");
    assert_eq!(
        (events["decoded"].as_bool(), events["rows"].as_u64()),
        (Some(true), Some(6)),
        "{events:#}"
    );
    assert_same(&db, &dir.path().join("t"), &[]);
    let copy = writable_copy(&db, dir.path());
    sqlite(&copy, "DELETE FROM message_definitions WHERE topic_type LIKE '%/srv/%'");
    let rec = ingest(&copy, &dir.path().join("u"), &[]);
    let events = table(&rec, "/add_two_ints/_service_event");
    assert_eq!(events["decoded"], false);
    assert!(
        events["raw_reason"]
            .as_str()
            .unwrap()
            .contains("no definition of the service example_interfaces/srv/AddTwoInts"),
        "{events:#}"
    );
    assert_eq!(table(&rec, "/parameter_events")["decoded"], true);
    assert_same(&copy, &dir.path().join("u"), &[]);
}

fn writable_copy(file: &Path, dir: &Path) -> PathBuf {
    let copy = dir.join(file.file_name().unwrap());
    std::fs::write(&copy, std::fs::read(file).unwrap()).unwrap();
    copy
}

fn sqlite(db: &Path, sql: &str) {
    let o = Command::new(python()).arg("-c").arg("import sqlite3, sys\nc = sqlite3.connect(sys.argv[1])\nc.executescript(sys.argv[2])\nc.commit()\n").arg(db).arg(sql).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The serialization format a sqlite3 bag declares is honoured: `wrong_format` is not decoded
/// as CDR.
#[test]
fn the_declared_serialization_format_is_honoured() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let copy = writable_copy(&real.join("mcap/testdata/db3/chatter.db3"), dir.path());
    sqlite(&copy, "UPDATE topics SET serialization_format = 'wrong_format'");
    let rec = ingest(&copy, &dir.path().join("t"), &[]);
    let chatter = table(&rec, "/chatter");
    assert_eq!(chatter["decoded"], false);
    assert!(chatter["raw_reason"].as_str().unwrap().contains("\"wrong_format\""), "{chatter:#}");
}

/// Bytes after an MCAP file's end (files the mcap library wrote, concatenated or followed by
/// junk) are an error; with --recover a warning, and a second recording's messages are read too.
#[test]
fn bytes_after_the_end_of_an_mcap_file() {
    let dir = tempfile::tempdir().unwrap();
    let first = root().join("tests/fixtures/mcap/json_uncompressed.mcap");
    let second = root().join("tests/fixtures/mcap/ros2_lz4.mcap");
    let both = dir.path().join("both.mcap");
    std::fs::write(
        &both,
        [std::fs::read(&first).unwrap(), std::fs::read(&second).unwrap()].concat(),
    )
    .unwrap();
    let plain = taxel(&["ingest", s(&both), "--out", s(&dir.path().join("a"))]);
    assert!(!plain.status.success());
    assert!(
        String::from_utf8_lossy(&plain.stderr).contains("a second MCAP recording"),
        "{}",
        String::from_utf8_lossy(&plain.stderr)
    );
    assert!(!dir.path().join("a").exists());
    let rec = ingest(&both, &dir.path().join("b"), &["--recover"]);
    let count =
        |f: &Path| ok_json(taxel(&["--json", "inspect", s(f)]))["message_count"].as_u64().unwrap();
    assert_eq!(rec["message_count"].as_u64().unwrap(), count(&first) + count(&second));
    assert_eq!(rec["sources"].as_array().unwrap().len(), 2);
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, [std::fs::read(&first).unwrap(), b"not mcap".to_vec()].concat()).unwrap();
    assert!(!taxel(&["ingest", s(&junk), "--out", s(&dir.path().join("c"))]).status.success());
    let rec = ingest(&junk, &dir.path().join("d"), &["--recover"]);
    assert!(
        rec["warnings"][0]["what"].as_str().unwrap().contains("8 bytes that are not MCAP"),
        "{rec:#}"
    );
}

/// A split bag with a file missing: the plain ingest names it; --recover reads the others (every
/// message of those, as the MCAP project's reader sees them) and says what was lost.
#[test]
fn recover_a_split_bag_with_a_missing_file() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("wbag");
    std::fs::create_dir(&bag).unwrap();
    for e in std::fs::read_dir(real.join("rosbag2/rosbag2_py/test/resources/mcap/wbag")).unwrap() {
        let e = e.unwrap();
        if e.file_name() != "wbag_2.mcap" {
            std::fs::write(bag.join(e.file_name()), std::fs::read(e.path()).unwrap()).unwrap();
        }
    }
    let plain = taxel(&["ingest", s(&bag), "--out", s(&dir.path().join("a"))]);
    let err = String::from_utf8_lossy(&plain.stderr);
    assert!(
        !plain.status.success()
            && err.contains("wbag_2.mcap is listed in metadata.yaml but missing"),
        "{err}"
    );
    let rec = ingest(&bag, &dir.path().join("b"), &["--recover"]);
    assert!(
        rec["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w["what"].as_str().unwrap().contains("wbag_2.mcap")),
        "{rec:#}"
    );
    let report = assert_same(&bag, &dir.path().join("b"), &[]);
    assert!(report["messages"].as_u64().unwrap() > 4000);
}

/// Split files without metadata.yaml (the input of `ros2 bag reindex`) passed as their folder.
#[test]
fn split_files_without_metadata_yaml() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let bag = real.join("rosbag2/rosbag2_py/test/resources/mcap/reindex_test_bags/multiple_files");
    let rec = ingest(&bag, &dir.path().join("t"), &[]);
    assert!(rec["warnings"][0]["what"].as_str().unwrap().contains("no metadata.yaml"), "{rec:#}");
    assert_eq!(rec["sources"].as_array().unwrap().len(), 3);
    assert_same(&bag, &dir.path().join("t"), &[]);
}

/// A WAL-mode bag whose recorder stopped uncleanly: the rows in its write-ahead log are read,
/// and neither the database nor the log is changed (SQLite wrote both, in a process that exits
/// without closing).
#[test]
fn a_write_ahead_log_is_read_without_touching_the_bag() {
    let Some(real) = shared("real") else { return };
    let dir = tempfile::tempdir().unwrap();
    let db = writable_copy(&real.join("mcap/testdata/db3/chatter.db3"), dir.path());
    let o = Command::new(python())
        .arg("-c")
        .arg(
            "import os, sqlite3, sys\nc = sqlite3.connect(sys.argv[1])\nc.execute('PRAGMA journal_mode=WAL')\n\
             c.execute('PRAGMA wal_autocheckpoint=0')\n\
             c.execute(\"INSERT INTO messages (topic_id, timestamp, data) SELECT topic_id, timestamp + 1000000000, data FROM messages ORDER BY id DESC LIMIT 1\")\n\
             c.commit()\nos._exit(0)\n",
        )
        .arg(&db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let wal = dir.path().join("chatter.db3-wal");
    assert!(std::fs::metadata(&wal).unwrap().len() > 0, "the log holds the new row");
    let files = |names: &[&str]| {
        names.iter().map(|n| std::fs::read(dir.path().join(n)).ok()).collect::<Vec<_>>()
    };
    let before = files(&["chatter.db3", "chatter.db3-wal", "chatter.db3-shm"]);
    let rec = ingest(&db, &dir.path().join("t"), &[]);
    assert_eq!(rec["message_count"], 8, "7 rows in the database and 1 in the log");
    assert!(rec["warnings"][0]["what"].as_str().unwrap().contains("write-ahead log"), "{rec:#}");
    assert_eq!(files(&["chatter.db3", "chatter.db3-wal", "chatter.db3-shm"]), before);
}
