//! The MuJoCo hand log written by `numpy.savez` becomes a dataset whose arrays match the truth
//! decoded by numpy: shapes, dtypes, sums, first and last rows, episode lengths, termination.

mod common;

use common::*;
use taxel_datasets::columns::append_f64;
use taxel_datasets::Dataset;

fn flatten(v: &serde_json::Value, out: &mut Vec<f64>) {
    match v {
        serde_json::Value::Array(a) => a.iter().for_each(|x| flatten(x, out)),
        x => out.push(x.as_f64().unwrap()),
    }
}

#[test]
fn npz_episodes_match_numpy() {
    let src = fixtures().join("sim/hand_episodes.npz");
    let truth = load_json(&fixtures().join("sim/hand_episodes.npz.truth.json"));
    let dir = tempfile::tempdir().unwrap();
    let (written, inferred) = taxel_ingest::sim::import_npz(&src, &dir.path().join("ds"), "push ball").unwrap();
    assert_eq!(inferred.fps, 100, "MuJoCo env dt 0.01 s");
    let ds = Dataset::open(&dir.path().join("ds")).unwrap();
    let episodes = truth["episodes"].as_array().unwrap();
    assert_eq!(written.episodes as usize, episodes.len());
    for (e, ep) in episodes.iter().enumerate() {
        assert_eq!(ds.episodes[e].length, ep["steps"].as_u64().unwrap());
        let flags = ds.read_episode(e as u64, Some(&["next.done", "next.truncated"])).unwrap();
        let (mut done, mut trunc) = (Vec::new(), Vec::new());
        append_f64(flags.column(0).as_ref(), 1, &mut done).unwrap();
        append_f64(flags.column(1).as_ref(), 1, &mut trunc).unwrap();
        assert_eq!(*done.last().unwrap() == 1.0, ep["terminated"].as_bool().unwrap());
        assert_eq!(*trunc.last().unwrap() == 1.0, ep["truncated"].as_bool().unwrap());
        assert_eq!(trunc.iter().sum::<f64>(), 1.0, "only the last frame is truncated");
    }
    for (key, want) in truth["arrays"].as_object().unwrap() {
        let (ep, name) = key.strip_prefix("ep").unwrap().split_once('_').unwrap();
        let ep: u64 = ep.parse().unwrap();
        let (array, column) = inferred.columns.iter().find(|(a, _)| a == name).unwrap();
        assert_eq!(array, name);
        let shape: Vec<usize> = serde_json::from_value(want["shape"].clone()).unwrap();
        let width: usize = shape[1..].iter().product();
        assert_eq!(ds.info.feature(column).unwrap().shape, vec![width.max(1)], "{key}");
        assert_eq!(want["dtype"], "float64");
        let batch = ds.read_episode(ep, Some(&[column.as_str()])).unwrap();
        let mut values = Vec::new();
        append_f64(batch.column(0).as_ref(), width.max(1), &mut values).unwrap();
        assert_eq!(values.len(), shape.iter().product::<usize>(), "{key}");
        let sum: f64 = values.iter().sum();
        let want_sum = want["sum"].as_f64().unwrap();
        assert!((sum - want_sum).abs() <= 1e-9 * want_sum.abs().max(1.0), "{key}: sum {sum} vs {want_sum}");
        let (mut first, mut last) = (Vec::new(), Vec::new());
        flatten(&want["first"], &mut first);
        flatten(&want["last"], &mut last);
        let w = width.max(1);
        assert_eq!(&values[..w], first.as_slice(), "{key} first row");
        assert_eq!(&values[values.len() - w..], last.as_slice(), "{key} last row");
        assert_eq!(values.iter().copied().fold(f64::INFINITY, f64::min), want["min"].as_f64().unwrap(), "{key} min");
        assert_eq!(values.iter().copied().fold(f64::NEG_INFINITY, f64::max), want["max"].as_f64().unwrap(), "{key} max");
    }
}

#[test]
fn npz_with_mismatched_lengths_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let python = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python");
    assert!(python.exists(), "{} is missing: run `make setup`", python.display());
    let bad = dir.path().join("bad.npz");
    let status = std::process::Command::new(python)
        .args(["-c", &format!("import numpy as np; np.savez({:?}, ep0_qpos=np.zeros((5, 2)), ep0_ctrl=np.zeros((4, 1)))", bad.display().to_string())])
        .status()
        .unwrap();
    assert!(status.success());
    let err = taxel_ingest::sim::import_npz(&bad, &dir.path().join("out"), "t").unwrap_err().to_string();
    assert!(err.contains("bad.npz") && err.contains("rows"), "{err}");
    assert!(!dir.path().join("out").exists());
}
