//! Damaged datasets: each fault gives an error that names the file and the row or column.

mod common;

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, Float32Array, Int64Array, RecordBatch};
use arrow::datatypes::{Field, Schema};
use common::*;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use taxel_datasets::Dataset;

const DATA: &str = "data/chunk-000/file-000.parquet";

/// A writable copy of the LeRobot fixture.
fn fixture_copy() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    copy_dir(&fixture(), &root);
    (dir, root)
}

fn read_data(root: &Path) -> RecordBatch {
    let f = File::open(root.join(DATA)).unwrap();
    let batches: Vec<RecordBatch> = ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap()
        .map(Result::unwrap)
        .collect();
    arrow::compute::concat_batches(&batches[0].schema(), &batches).unwrap()
}

/// Rewrites the data file with the parquet crate's writer after `edit` changed its columns.
fn rewrite_data(root: &Path, edit: impl FnOnce(&mut Vec<(String, ArrayRef)>)) {
    let batch = read_data(root);
    let mut cols: Vec<(String, ArrayRef)> = batch
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .zip(batch.columns().iter().cloned())
        .collect();
    edit(&mut cols);
    let fields: Vec<Field> =
        cols.iter().map(|(n, a)| Field::new(n, a.data_type().clone(), true)).collect();
    let batch = RecordBatch::try_new(
        Arc::new(Schema::new(fields)),
        cols.into_iter().map(|(_, a)| a).collect(),
    )
    .unwrap();
    let mut w =
        ArrowWriter::try_new(File::create(root.join(DATA)).unwrap(), batch.schema(), None).unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
}

fn open_err(root: &Path) -> String {
    Dataset::open(root).expect_err("a damaged dataset must not open").to_string()
}

#[test]
fn missing_column() {
    let (_d, root) = fixture_copy();
    rewrite_data(&root, |cols| cols.retain(|(n, _)| n != "observation.ft"));
    let e = open_err(&root);
    assert!(e.contains(DATA) && e.contains("missing column observation.ft"), "{e}");
}

#[test]
fn extra_column() {
    let (_d, root) = fixture_copy();
    rewrite_data(&root, |cols| {
        let n = cols[0].1.len();
        cols.push(("observation.extra".into(), Arc::new(Float32Array::from(vec![0.0; n]))));
    });
    let e = open_err(&root);
    assert!(
        e.contains(DATA) && e.contains("column observation.extra is not a feature of info.json"),
        "{e}"
    );
}

#[test]
fn episode_index_going_backwards() {
    let (_d, root) = fixture_copy();
    rewrite_data(&root, |cols| {
        let i = cols.iter().position(|(n, _)| n == "episode_index").unwrap();
        // Row 70 (episode 1) claims episode 0 again.
        let mut v: Vec<i64> =
            cols[i].1.as_any().downcast_ref::<Int64Array>().unwrap().values().to_vec();
        v[70] = 0;
        cols[i].1 = Arc::new(Int64Array::from(v));
    });
    let e = open_err(&root);
    assert!(
        e.contains("row 70")
            && e.contains("episode_index is 0, expected 1")
            && e.contains("goes backwards"),
        "{e}"
    );
}

#[test]
fn non_finite_reward_in_the_file() {
    let (_d, root) = fixture_copy();
    rewrite_data(&root, |cols| {
        let i = cols.iter().position(|(n, _)| n == "next.reward").unwrap();
        let mut v: Vec<f32> =
            cols[i].1.as_any().downcast_ref::<Float32Array>().unwrap().values().to_vec();
        v[12] = f32::INFINITY;
        cols[i].1 = Arc::new(Float32Array::from(v));
    });
    let e = open_err(&root);
    assert!(e.contains("row 12: column next.reward is inf"), "{e}");
}

#[test]
fn truncated_parquet_file() {
    let (_d, root) = fixture_copy();
    let bytes = std::fs::read(root.join(DATA)).unwrap();
    std::fs::write(root.join(DATA), &bytes[..bytes.len() / 2]).unwrap();
    let e = open_err(&root);
    assert!(e.contains(DATA), "{e}");
}

#[test]
fn info_json_that_disagrees_with_the_data() {
    let (_d, root) = fixture_copy();
    let path = root.join("meta/info.json");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("\"total_frames\": 225", "\"total_frames\": 230");
    std::fs::write(&path, text).unwrap();
    let e = open_err(&root);
    assert!(e.contains("info.json") && e.contains("total_frames is 230"), "{e}");
}

#[test]
fn info_json_declaring_another_shape() {
    let (_d, root) = fixture_copy();
    let path = root.join("meta/info.json");
    let mut info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    info["features"]["observation.ft"]["shape"] = serde_json::json!([7]);
    std::fs::write(&path, info.to_string()).unwrap();
    let e = open_err(&root);
    assert!(e.contains("column observation.ft has type") && e.contains("[7]"), "{e}");
}

#[test]
fn missing_data_file() {
    let (_d, root) = fixture_copy();
    std::fs::remove_file(root.join(DATA)).unwrap();
    let e = open_err(&root);
    assert!(e.contains(DATA), "{e}");
}
