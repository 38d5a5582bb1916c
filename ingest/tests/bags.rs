//! ROS1 bags and rosbag2 bags: every fixture gives exactly its truth, the same recording in
//! different containers gives the same tables, and damaged bags fail or are salvaged.

mod common;

use std::path::{Path, PathBuf};

use arrow::array::RecordBatch;
use common::*;
use taxel_ingest::ingest::{ingest, IngestOptions};
use taxel_test_support::{python, root};
use taxel_topics::Recording;

fn run(
    inputs: &[PathBuf],
    out: &Path,
    recover: bool,
    msg_path: Option<PathBuf>,
) -> Result<Recording, taxel_ingest::Error> {
    ingest(inputs, out, &IngestOptions { topics: None, recover, jobs: 2, msg_path }, &mut |_, _| {})
}

fn check_truth(input: &Path, truth: &Path) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let rec = run(&[input.to_owned()], &out, false, None)
        .unwrap_or_else(|e| panic!("{}: {e}", input.display()));
    let truth = load_json(truth);
    assert_eq!(rec.message_count, truth["message_count"].as_u64().unwrap());
    for t in truth["topics"].as_array().unwrap() {
        let topic = t["topic"].as_str().unwrap();
        let info = rec.tables.iter().find(|x| x.topic == topic).unwrap();
        assert_eq!(info.type_name, t["message_type"].as_str().unwrap());
        if let Some(md5) = t.get("md5sum") {
            assert!(
                info.channels[0]
                    .metadata
                    .contains(&("md5sum".to_owned(), md5.as_str().unwrap().to_owned())),
                "{topic} md5sum"
            );
        }
        if let Some(hash) = t.get("type_description_hash") {
            assert!(
                info.channels[0]
                    .metadata
                    .iter()
                    .any(|(k, v)| k == "type_description_hash" && v == hash.as_str().unwrap()),
                "{topic} hash"
            );
        }
        compare_topic(&table_of(&out, topic), t, None)
            .unwrap_or_else(|e| panic!("{}: {e}", input.display()));
    }
    (dir, out)
}

#[test]
fn ros1_bags_match_their_truth() {
    for name in ["push_uncompressed", "push_bz2", "push_lz4"] {
        let f = fixtures().join(format!("ros1/{name}.bag"));
        let (_dir, out) = check_truth(&f, &f.with_extension("bag.truth.json"));
        let rec = load_json(&out.join("recording.json"));
        assert_eq!(
            rec["sources"][0]["facts"]["read"], "index",
            "an intact bag is read through its index"
        );
    }
}

#[test]
fn rosbag2_bags_match_their_truth() {
    let sqlite = fixtures().join("ros2/push_sqlite");
    check_truth(&sqlite, &fixtures().join("ros2/push_sqlite.truth.json"));
    // The same bag named by its metadata.yaml or by its .db3 alone.
    check_truth(&sqlite.join("metadata.yaml"), &fixtures().join("ros2/push_sqlite.truth.json"));
    check_truth(&sqlite.join("push_sqlite.db3"), &fixtures().join("ros2/push_sqlite.truth.json"));
    check_truth(&fixtures().join("ros2/push_mcap"), &fixtures().join("ros2/push_mcap.truth.json"));
}

/// The tables of an ingest without the container's own columns (publish_time).
fn tables(input: &Path) -> Vec<(String, RecordBatch)> {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let rec = run(&[input.to_owned()], &out, false, None).unwrap();
    let mut v: Vec<(String, RecordBatch)> = rec
        .tables
        .iter()
        .map(|t| {
            let b = read_table(&out.join(&t.file));
            let keep: Vec<usize> = (0..b.num_columns())
                .filter(|&i| b.schema().field(i).name() != "publish_time")
                .collect();
            (t.topic.clone(), b.project(&keep).unwrap())
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

fn same_tables(files: &[PathBuf]) {
    let reference = tables(&files[0]);
    for f in &files[1..] {
        let other = tables(f);
        assert_eq!(reference.len(), other.len());
        for ((ta, a), (tb, b)) in reference.iter().zip(&other) {
            assert_eq!(ta, tb);
            assert_eq!(
                a.schema().fields(),
                b.schema().fields(),
                "{ta}: {} vs {}",
                files[0].display(),
                f.display()
            );
            assert_eq!(a, b, "{ta}: {} vs {}", files[0].display(), f.display());
        }
    }
}

#[test]
fn ros1_containers_give_identical_tables() {
    let fx = fixtures();
    same_tables(&[
        fx.join("ros1/push_uncompressed.bag"),
        fx.join("ros1/push_bz2.bag"),
        fx.join("ros1/push_lz4.bag"),
        fx.join("mcap/ros1_zstd.mcap"),
    ]);
}

#[test]
fn ros2_containers_give_identical_tables() {
    let fx = fixtures();
    same_tables(&[
        fx.join("ros2/push_sqlite"),
        fx.join("ros2/push_mcap"),
        fx.join("mcap/ros2_lz4.mcap"),
        fx.join("mcap/ros2_unindexed.mcap"),
    ]);
}

#[test]
fn truncated_bag_fails_without_recover_and_is_salvaged_with_it() {
    let f = fixtures().join("corrupt/push_lz4_truncated.bag");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let err = run(std::slice::from_ref(&f), &out, false, None).unwrap_err();
    let size = std::fs::metadata(&f).unwrap().len();
    assert!(
        matches!(&err, taxel_ingest::Error::IndexMissing { path, index_pos, size: s }
            if *path == f && *s == size && *index_pos > size),
        "{err:?}"
    );
    let err = err.to_string();
    assert!(err.contains("push_lz4_truncated.bag") && err.contains("index is missing"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);

    let rec = run(std::slice::from_ref(&f), &out, true, None).unwrap();
    let truth = load_json(&f.with_extension("bag.truth.json"));
    let intact = &truth["intact"];
    assert_eq!(rec.message_count, intact["message_count"].as_u64().unwrap());
    assert_eq!(rec.warnings.len(), 2, "{:?}", rec.warnings);
    let original = load_json(&fixtures().join("ros1/push_lz4.bag.truth.json"));
    for t in original["topics"].as_array().unwrap() {
        let topic = t["topic"].as_str().unwrap();
        let times: Vec<i64> = intact["messages"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|m| m[0] == topic)
            .map(|m| m[1].as_i64().unwrap())
            .collect();
        compare_topic(&table_of(&out, topic), t, Some(&times)).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn random_bytes_are_not_a_bag() {
    let f = fixtures().join("corrupt/not_a_bag.bag");
    let dir = tempfile::tempdir().unwrap();
    let err = run(std::slice::from_ref(&f), &dir.path().join("out"), false, None).unwrap_err();
    assert!(
        matches!(&err, taxel_ingest::Error::WrongMagic { format: "a ROS1 bag", head, .. } if head.len() == 8),
        "{err:?}"
    );
    let err = err.to_string();
    assert!(err.contains("not_a_bag.bag at byte 0") && err.contains("not a ROS1 bag"), "{err}");
    let rec = run(&[f], &dir.path().join("out"), true, None).unwrap();
    assert_eq!((rec.message_count, rec.warnings.len()), (0, 1));
}

#[test]
fn truncated_db3() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("bag");
    std::fs::create_dir(&bag).unwrap();
    let src = fixtures().join("ros2/push_sqlite");
    std::fs::copy(src.join("metadata.yaml"), bag.join("metadata.yaml")).unwrap();
    let db = std::fs::read(src.join("push_sqlite.db3")).unwrap();
    std::fs::write(bag.join("push_sqlite.db3"), &db[..db.len() * 6 / 10]).unwrap();
    let out = dir.path().join("out");
    let err = run(std::slice::from_ref(&bag), &out, false, None).unwrap_err();
    let page_size = 4096;
    assert!(
        matches!(&err, taxel_ingest::Error::DatabaseTruncated { path, declared, present, page_size: p }
            if path.ends_with("push_sqlite.db3") && *p == page_size
                && *declared == db.len() as u64 / page_size
                && *present == (db.len() * 6 / 10) as u64 / page_size),
        "{err:?}"
    );
    assert!(!out.exists());
    let rec = run(&[bag], &out, true, None).unwrap();
    assert!(!rec.warnings.is_empty());
    assert!(rec.message_count < 2958);
}

/// A writable copy of the rosbag2 fixture's `.db3` at `db`, opened.
fn writable_fixture_db3(db: &Path) -> rusqlite::Connection {
    std::fs::copy(fixtures().join("ros2/push_sqlite/push_sqlite.db3"), db).unwrap();
    let mut perm = std::fs::metadata(db).unwrap().permissions();
    #[allow(clippy::permissions_set_readonly_false)]
    perm.set_readonly(false);
    std::fs::set_permissions(db, perm).unwrap();
    rusqlite::Connection::open(db).unwrap()
}

/// A damaged leaf page in the middle of a `.db3`'s messages table, and a damaged row on another:
/// the plain ingest names the page; --recover loses the rows of that page and that row alone and
/// reads the rest, after them too.
#[test]
fn a_damaged_db3_page_loses_only_its_rows() {
    use taxel_ingest::sqlite_pages::{Leaves, PageFile};
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("big.db3");
    let conn = writable_fixture_db3(&db);
    for _ in 0..3 {
        conn.execute("INSERT INTO messages (topic_id, timestamp, data) SELECT topic_id, timestamp + 100000000000, data FROM messages", []).unwrap();
    }
    let total =
        conn.query_row("SELECT count(*) FROM messages", [], |r| r.get::<_, i64>(0)).unwrap() as u64;
    let root: u32 = conn
        .query_row("SELECT rootpage FROM sqlite_master WHERE name = 'messages'", [], |r| r.get(0))
        .unwrap();
    drop(conn);
    let pages = std::sync::Arc::new(PageFile::open(&db).unwrap());
    let mut walk = Leaves::new(pages.clone(), root);
    let leaves: Vec<u32> =
        std::iter::from_fn(|| walk.next_run(1).unwrap()).map(|r| r.start).collect();
    let damaged = leaves[leaves.len() * 2 / 5];
    let mut bytes = std::fs::read(&db).unwrap();
    let at = pages.offset(damaged) as usize;
    let rows_on_page = u16::from_be_bytes([bytes[at + 3], bytes[at + 4]]) as u64;
    bytes[at] = 0x42;
    // On a later leaf, the first row's first serial type (its id, NULL: 0) made the reserved 10.
    let other = pages.offset(leaves[leaves.len() * 3 / 5]) as usize;
    let cell = other + u16::from_be_bytes([bytes[other + 8], bytes[other + 9]]) as usize;
    let varint_len = |at: usize| bytes[at..].iter().position(|b| b & 0x80 == 0).unwrap() + 1;
    let first_serial = cell + varint_len(cell) + varint_len(cell + varint_len(cell)) + 1;
    assert_eq!(bytes[first_serial], 0);
    bytes[first_serial] = 10;
    std::fs::write(&db, &bytes).unwrap();

    let out = dir.path().join("out");
    let err = run(std::slice::from_ref(&db), &out, false, None).unwrap_err();
    assert!(
        matches!(&err, taxel_ingest::Error::Damaged {
                place,
                damage: taxel_ingest::Damage::Unit(taxel_ingest::container::UnitError::Sqlite(page)),
            } if place.starts_with(&db.display().to_string())
            && page.page == damaged && page.offset == at as u64 && page.found == "page type 66"),
        "{err:?}"
    );
    let rec = run(&[db], &out, true, None).unwrap();
    assert!(rows_on_page > 3);
    assert_eq!(rec.message_count, total - rows_on_page - 1);
    assert_eq!(
        rec.warnings.iter().map(|w| w.messages_lost).collect::<Vec<_>>(),
        [None, Some(1)],
        "{:?}",
        rec.warnings
    );
    assert!(
        rec.warnings[0].what.contains(&format!("page {damaged} (file byte {at})")),
        "{:?}",
        rec.warnings
    );
    assert!(rec.warnings[1].what.contains("reserved type 10"), "{:?}", rec.warnings);
}

/// Headers that give no page to read are errors, with --recover too.
#[test]
fn db3_headers_without_pages_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read(fixtures().join("ros2/push_sqlite/push_sqlite.db3")).unwrap();
    let mut no_size = good.clone();
    no_size[16..18].fill(0);
    for (name, bytes, expected) in [
        ("no_size.db3", &no_size[..], "a page size that is a power of two"),
        ("short.db3", &good[..1000], "one page at least"),
    ] {
        let db = dir.path().join(name);
        std::fs::write(&db, bytes).unwrap();
        for recover in [false, true] {
            let err = run(std::slice::from_ref(&db), &dir.path().join("out"), recover, None)
                .unwrap_err()
                .to_string();
            assert!(err.contains(name) && err.contains(expected), "{err}");
        }
    }
}

/// Rows of 600 kB (overflowing to chains of pages, a camera's images) in leaf pages that follow
/// each other in the file: a unit ends at the leaf whose rows' data reach 1 MB, not after the run
/// of leaves.
#[test]
fn a_db3_of_large_rows_is_read_in_bounded_units() {
    use taxel_ingest::container::{Event, Item};
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("images.db3");
    let conn = writable_fixture_db3(&db);
    conn.execute("DELETE FROM messages", []).unwrap();
    conn.execute("VACUUM", []).unwrap();
    // Rows of 490 bytes fill eight consecutive leaf pages; grown to payloads whose part kept on
    // the leaf is the smallest the format allows (601,921 bytes with their 9 of header, topic and
    // time), they stay on those leaves, eight a page, their overflow chains after them.
    for i in 0..64i64 {
        conn.execute(
            "INSERT INTO messages (topic_id, timestamp, data) VALUES (1, ?1, zeroblob(490))",
            [100 + i],
        )
        .unwrap();
    }
    conn.execute("UPDATE messages SET data = zeroblob(601912)", []).unwrap();
    drop(conn);
    let bag = taxel_ingest::rosbag2::open(&db).unwrap();
    let library = taxel_ingest::msglib::MsgLibrary::open(None).unwrap();
    let (events, _) =
        taxel_ingest::rosbag2::Db3Events::open(&db, &bag, &library, false, dir.path()).unwrap();
    let (mut units, mut rows) = (0, 0);
    for event in events {
        if let Event::Unit { expand, .. } = event.unwrap() {
            let unit = expand().unwrap();
            assert!(unit.lost.is_empty(), "{:?}", unit.lost);
            assert!(unit.buffer.len() < 6_000_000, "a unit of {} bytes", unit.buffer.len());
            rows += unit
                .items
                .iter()
                .filter(|i| matches!(i, Item::Message(m) if m.data.len() == 601_912))
                .count();
            units += 1;
        }
    }
    assert_eq!(rows, 64);
    assert!(units >= 8, "{units} units");
}

/// A bag without the message_definitions table needs --msg-path; .msg files are cut from the
/// definitions the fixture does carry.
#[test]
fn msg_path_supplies_missing_definitions() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("old.db3");
    let msgs = dir.path().join("msgs");
    {
        let conn = writable_fixture_db3(&db);
        let mut st = conn
            .prepare("SELECT topic_type, encoded_message_definition FROM message_definitions")
            .unwrap();
        let defs: Vec<(String, String)> =
            st.query_map([], |r| Ok((r.get(0)?, r.get(1)?))).unwrap().map(Result::unwrap).collect();
        for (ty, text) in defs {
            let mut name = taxel_ingest::msgdef::normalise(&ty);
            for (i, section) in text.split(&format!("{}\n", "=".repeat(80))).enumerate() {
                let body = if i == 0 {
                    section.to_owned()
                } else {
                    let (header, rest) = section.split_once('\n').unwrap();
                    name = header.trim_start_matches("MSG: ").trim().to_owned();
                    rest.to_owned()
                };
                let (pkg, n) = name.split_once('/').unwrap();
                let p = msgs.join(pkg).join("msg");
                std::fs::create_dir_all(&p).unwrap();
                std::fs::write(p.join(format!("{}.msg", n.trim_start_matches("msg/"))), body)
                    .unwrap();
            }
        }
        drop(st);
        conn.execute("DROP TABLE message_definitions", []).unwrap();
    }
    let err =
        run(std::slice::from_ref(&db), &dir.path().join("a"), false, None).unwrap_err().to_string();
    assert!(
        err.contains("no message definition for")
            && err.contains("xela_server_ros/msg/SensStream")
            && err.contains("--msg-path"),
        "{err}"
    );
    let out = dir.path().join("b");
    run(&[db], &out, false, Some(msgs)).unwrap();
    let truth = load_json(&fixtures().join("ros2/push_sqlite.truth.json"));
    for t in truth["topics"].as_array().unwrap() {
        compare_topic(&table_of(&out, t["topic"].as_str().unwrap()), t, None)
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

/// zstd per message and per file, sqlite3 and MCAP storage: bags written by rosbags' own writer.
#[test]
fn compressed_rosbag2_variants() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let status = std::process::Command::new(&python)
        .arg(root().join("tests/python/write_rosbag2_variants.py"))
        .arg(dir.path())
        .status()
        .unwrap();
    assert!(status.success());
    for name in ["sqlite_message_zstd", "sqlite_file_zstd", "mcap_file_zstd"] {
        let out = dir.path().join(format!("{name}.out"));
        let rec = run(&[dir.path().join(name)], &out, false, None)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let truth = load_json(&dir.path().join(format!("{name}.truth.json")));
        assert_eq!(rec.message_count, truth["message_count"].as_u64().unwrap(), "{name}");
        for t in truth["topics"].as_array().unwrap() {
            compare_topic(&table_of(&out, t["topic"].as_str().unwrap()), t, None)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let left: Vec<_> =
            std::fs::read_dir(&out).unwrap().flatten().map(|e| e.file_name()).collect();
        assert!(
            left.iter().all(|n| n == "topics" || n == "recording.json"),
            "{name}: no decompressed copies are left: {left:?}"
        );
    }
    // A message whose own zstd frame is cut: an error, and with --recover that message alone lost.
    let bag = dir.path().join("sqlite_message_zstd");
    let db = std::fs::read_dir(&bag)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "db3"))
        .unwrap();
    let conn = rusqlite::Connection::open(&db).unwrap();
    conn.execute("UPDATE messages SET data = substr(data, 1, 6) WHERE id = (SELECT min(id) + 5 FROM messages)", []).unwrap();
    drop(conn);
    let err = run(std::slice::from_ref(&bag), &dir.path().join("cut"), false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("a zstd-compressed message does not decompress"), "{err}");
    let rec = run(&[bag], &dir.path().join("cut"), true, None).unwrap();
    let truth = load_json(&dir.path().join("sqlite_message_zstd.truth.json"));
    assert_eq!(rec.message_count, truth["message_count"].as_u64().unwrap() - 1);
    assert_eq!(
        rec.warnings.iter().map(|w| w.messages_lost).collect::<Vec<_>>(),
        [Some(1)],
        "{:?}",
        rec.warnings
    );
    assert!(rec.warnings[0].what.contains("logged at"), "{:?}", rec.warnings);
}
