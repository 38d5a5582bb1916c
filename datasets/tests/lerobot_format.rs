//! Reading LeRobot's own dataset and writing ours: checked against the fixture's truth file
//! (decoded by LeRobot) and LeRobot's own stats.json, never against taxel's earlier output.

mod common;

use arrow::array::AsArray;
use common::*;
use taxel_datasets::stats::FeatureStats;
use taxel_datasets::Dataset;

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn reads_the_lerobot_fixture_as_lerobot_does() {
    let ds = Dataset::open(&fixture()).unwrap();
    let truth = truth();
    assert_eq!(ds.info.fps, truth["fps"].as_u64().unwrap() as u32);
    assert_eq!(ds.info.total_frames, truth["frames"].as_u64().unwrap());
    assert_eq!(ds.episodes.len() as u64, truth["episodes"].as_u64().unwrap());
    let tasks: Vec<String> = serde_json::from_value(truth["tasks"].clone()).unwrap();
    assert_eq!(ds.tasks, tasks);
    let lengths: Vec<u64> = ds.episodes.iter().map(|e| e.length).collect();
    assert_eq!(serde_json::json!(lengths), truth["episode_lengths"]);
    for (name, col) in truth["columns"].as_object().unwrap() {
        let m = ds.load_f32(&[name]).unwrap();
        let shape: Vec<usize> = serde_json::from_value(col["shape"].clone()).unwrap();
        assert_eq!(m.rows, shape[0], "{name}");
        assert_eq!(m.width, shape.get(1).copied().unwrap_or(1), "{name}");
        let sum: f64 = m.data.iter().map(|&v| v as f64).sum();
        assert!(
            close(sum, col["sum"].as_f64().unwrap(), 1e-6),
            "{name}: sum {sum} vs {}",
            col["sum"]
        );
        let as_f32 = |v: &serde_json::Value| -> Vec<f32> {
            match v {
                serde_json::Value::Array(a) => {
                    a.iter().map(|x| x.as_f64().unwrap() as f32).collect()
                }
                x => vec![x.as_f64().unwrap() as f32],
            }
        };
        assert_eq!(m.row(0), as_f32(&col["first"]).as_slice(), "{name} first row");
        assert_eq!(m.row(m.rows - 1), as_f32(&col["last"]).as_slice(), "{name} last row");
    }
}

#[test]
fn rewriting_the_fixture_keeps_every_value_and_lerobots_statistics() {
    let src = Dataset::open(&fixture()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("copy");
    let mut writer =
        taxel_datasets::copy::writer_like(&src, &out, src.info.user_features(), false).unwrap();
    for e in 0..src.episodes.len() as u64 {
        taxel_datasets::copy::copy_episode(&src, e, None, &mut writer, None).unwrap();
    }
    writer.finish().unwrap();
    let ds = Dataset::open(&out).unwrap();
    assert_eq!(ds.info.features, src.info.features);
    assert_eq!(ds.tasks, src.tasks);
    assert_eq!(
        ds.episodes.iter().map(|e| (e.from, e.to, e.tasks.clone())).collect::<Vec<_>>(),
        src.episodes.iter().map(|e| (e.from, e.to, e.tasks.clone())).collect::<Vec<_>>()
    );
    for (name, f) in src.info.data_columns() {
        if f.dtype.is_numeric() {
            assert_eq!(ds.load_f32(&[name]).unwrap(), src.load_f32(&[name]).unwrap(), "{name}");
        }
    }
    for e in 0..4 {
        let a = src.read_episode(e, Some(&["observation.images.wrist"])).unwrap();
        let b = ds.read_episode(e, Some(&["observation.images.wrist"])).unwrap();
        let bytes = |r: &arrow::array::RecordBatch| {
            r.column(0).as_struct().column_by_name("bytes").unwrap().as_binary::<i32>().clone()
        };
        assert_eq!(bytes(&a), bytes(&b), "episode {e} images");
    }
    // LeRobot computed these stats itself; moments over all frames must agree.
    let theirs: Vec<(String, FeatureStats)> = src.stats().unwrap();
    let ours = ds.stats().unwrap();
    for (name, t) in &theirs {
        let o = &ours
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no stats for {name}"))
            .1;
        assert_eq!(o.count, t.count, "{name} count");
        for d in 0..t.mean.len() {
            assert!(
                close(o.mean[d], t.mean[d], 1e-5),
                "{name}[{d}] mean {} vs {}",
                o.mean[d],
                t.mean[d]
            );
            assert!(
                close(o.std[d], t.std[d], 1e-4),
                "{name}[{d}] std {} vs {}",
                o.std[d],
                t.std[d]
            );
            assert!(
                close(o.min[d], t.min[d], 1e-6) && close(o.max[d], t.max[d], 1e-6),
                "{name}[{d}] range"
            );
        }
    }
}

#[test]
fn written_layout_matches_lerobot_v3() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("synth");
    write_synth(
        &out,
        &[
            SynthEpisode { length: 5, task: "a", terminated: true, label: 0 },
            SynthEpisode { length: 7, task: "b", terminated: false, label: 1 },
        ],
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("meta/info.json")).unwrap())
            .unwrap();
    assert_eq!(info["codebase_version"], "v3.0");
    assert_eq!(info["total_frames"], 12);
    assert_eq!(info["splits"]["train"], "0:2");
    assert_eq!(info["data_path"], "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet");
    let keys: Vec<&String> = info["features"].as_object().unwrap().keys().collect();
    assert_eq!(keys.last().unwrap().as_str(), "task_index");
    for f in [
        "meta/stats.json",
        "meta/tasks.parquet",
        "meta/taxel.json",
        "meta/episodes/chunk-000/file-000.parquet",
        "data/chunk-000/file-000.parquet",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // No temporary directory is left beside the dataset.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    let ds = Dataset::open(&out).unwrap();
    let ts = ds.load_f32(&["timestamp"]).unwrap().data;
    assert_eq!(&ts[5..8], &[0.0, 0.1, 0.2]);
}
