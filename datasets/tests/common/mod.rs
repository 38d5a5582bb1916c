//! Helpers shared by the dataset tests: the LeRobot-written fixture and synthetic datasets made
//! with taxel's writer.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float32Array, Int64Array, RecordBatch};
use arrow::datatypes::{Field, Schema};
use indexmap::IndexMap;
use taxel_datasets::columns::numeric_column;
use taxel_datasets::{DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks};
use taxel_test_support::fixtures;

pub fn fixture() -> PathBuf {
    fixtures().join("lerobot/tactile_push")
}

pub fn truth() -> serde_json::Value {
    let p = fixtures().join("lerobot/tactile_push.truth.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Copies a dataset directory (fixtures are read-only).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).unwrap();
            let mut perm = std::fs::metadata(&target).unwrap().permissions();
            #[allow(clippy::permissions_set_readonly_false)]
            perm.set_readonly(false);
            std::fs::set_permissions(&target, perm).unwrap();
        }
    }
}

#[derive(Clone)]
pub struct SynthEpisode {
    pub length: usize,
    pub task: &'static str,
    /// Terminated (`next.done` on the last frame) or truncated.
    pub terminated: bool,
    pub label: i64,
}

pub fn synth_spec() -> DatasetSpec {
    let mut features = IndexMap::new();
    features.insert("observation.state".to_owned(), Feature::new(Dtype::Float32, vec![4]));
    features.insert(
        "action".to_owned(),
        Feature::new(Dtype::Float32, vec![2]).with_names(&["a_x", "a_y"]),
    );
    features.insert("next.reward".to_owned(), Feature::new(Dtype::Float32, vec![1]));
    features.insert("next.done".to_owned(), Feature::new(Dtype::Bool, vec![1]));
    features.insert("next.truncated".to_owned(), Feature::new(Dtype::Bool, vec![1]));
    features.insert("label".to_owned(), Feature::new(Dtype::Int64, vec![1]));
    DatasetSpec { fps: 10, robot_type: Some("synthetic".into()), features, record_sources: false }
}

/// The frames of a synthetic episode: observation = (episode, t, t², 1), action = (t, -t),
/// reward = t / 10 (values a test can recompute from indices alone).
pub fn synth_batch(ep: usize, e: &SynthEpisode) -> RecordBatch {
    let spec = synth_spec();
    let f = |n: &str| spec.features[n].clone();
    let n = e.length;
    let obs: Vec<f64> = (0..n).flat_map(|t| [ep as f64, t as f64, (t * t) as f64, 1.0]).collect();
    let act: Vec<f64> = (0..n).flat_map(|t| [t as f64, -(t as f64)]).collect();
    let columns: Vec<(&str, ArrayRef)> = vec![
        ("observation.state", numeric_column(&f("observation.state"), &obs).unwrap()),
        ("action", numeric_column(&f("action"), &act).unwrap()),
        ("next.reward", Arc::new(Float32Array::from_iter_values((0..n).map(|t| t as f32 / 10.0)))),
        (
            "next.done",
            Arc::new(BooleanArray::from_iter((0..n).map(|t| Some(e.terminated && t + 1 == n)))),
        ),
        (
            "next.truncated",
            Arc::new(BooleanArray::from_iter((0..n).map(|t| Some(!e.terminated && t + 1 == n)))),
        ),
        ("label", Arc::new(Int64Array::from_iter_values(std::iter::repeat_n(e.label, n)))),
    ];
    batch(columns)
}

pub fn batch(columns: Vec<(&str, ArrayRef)>) -> RecordBatch {
    let fields: Vec<Field> =
        columns.iter().map(|(n, a)| Field::new(*n, a.data_type().clone(), true)).collect();
    RecordBatch::try_new(
        Arc::new(Schema::new(fields)),
        columns.into_iter().map(|(_, a)| a).collect(),
    )
    .unwrap()
}

pub fn write_synth(out: &Path, episodes: &[SynthEpisode]) {
    let mut w = DatasetWriter::create(out, synth_spec()).unwrap();
    for (i, e) in episodes.iter().enumerate() {
        w.write_episode(&synth_batch(i, e), FrameTasks::Same(e.task), None).unwrap();
    }
    w.finish().unwrap();
}
