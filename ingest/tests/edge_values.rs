//! Edge values through the decoders, on MCAP files written in the test by the reference
//! serialisers (rosbags for ROS1 and CDR in both byte orders, the mcap Python writer): integer
//! limits, float32 denormals, -0.0, NaN and infinities, unicode, empty arrays, byte blobs, fixed
//! arrays (one of no values) and arrays of messages, constants that are not fields; the topic tables compared with
//! the truth as taxel's reader and as pyarrow read them.

mod common;

use std::process::Command;

use common::*;
use taxel_ingest::ingest::{ingest, IngestOptions};
use taxel_test_support::{python, root};

#[test]
fn edge_values_decode_bit_exactly() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let status = Command::new(&python)
        .arg(root().join("tests/python/write_edge_recordings.py"))
        .arg(dir.path())
        .status()
        .unwrap();
    assert!(status.success());
    for name in ["edge_ros1.mcap", "edge_ros2.mcap"] {
        let file = dir.path().join(name);
        let out = dir.path().join(format!("{name}.out"));
        ingest(
            std::slice::from_ref(&file),
            &out,
            &IngestOptions { topics: None, recover: false, jobs: 2, msg_path: None },
            &mut |_, _| {},
        )
        .unwrap();
        let truth = load_json(&dir.path().join(format!("{name}.truth.json")));
        for t in truth["topics"].as_array().unwrap() {
            let n = compare_topic(&table_of(&out, t["topic"].as_str().unwrap()), t, None)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(n, 12);
        }
        // The same tables as pyarrow reads them: the list leaves' levels (empty lists, fixed
        // lists of structs) as taxel writes them, decoded by Parquet's C++ reader.
        let rec = load_json(&out.join("recording.json"));
        let files: Vec<std::path::PathBuf> = rec["tables"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| out.join(t["file"].as_str().unwrap()))
            .collect();
        let status = Command::new(&python)
            .arg(root().join("tests/python/parquet_to_ipc.py"))
            .args(&files)
            .status()
            .unwrap();
        assert!(status.success());
        for t in truth["topics"].as_array().unwrap() {
            let table = rec["tables"]
                .as_array()
                .unwrap()
                .iter()
                .find(|x| x["topic"] == t["topic"])
                .unwrap();
            let ipc = out.join(format!("{}.arrow", table["file"].as_str().unwrap()));
            let reader =
                arrow::ipc::reader::FileReader::try_new(std::fs::File::open(&ipc).unwrap(), None)
                    .unwrap();
            let schema = reader.schema();
            let batches: Vec<_> = reader.map(Result::unwrap).collect();
            let read = arrow::compute::concat_batches(&schema, &batches).unwrap();
            let n = compare_topic(&read, t, None)
                .unwrap_or_else(|e| panic!("{name}, as pyarrow reads it: {e}"));
            assert_eq!(n, 12);
        }
    }
}
