//! Simulator logs straight into datasets (no topic tables): NumPy `.npz` archives of per-episode
//! arrays (`ep{N}_{name}`, as `numpy.savez` writes them from MuJoCo rollouts). Rows are kept as
//! logged: frame t holds row t of every array of its episode (for the MuJoCo hand logs, the state
//! after step t and the control applied during it). Minari and D4RL HDF5 files are not read yet.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float64Array, RecordBatch};
use arrow::datatypes::{Field, Schema};
use indexmap::IndexMap;
use ndarray::ArrayD;
use ndarray_npy::NpzReader;
use serde::Serialize;
use taxel_datasets::columns::wrap_rows;
use taxel_datasets::{DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks, Written};

use crate::error::Error;

/// What was inferred from the array names, for the user and for meta/taxel.json.
#[derive(Debug, Serialize)]
pub struct Inferred {
    pub episodes: usize,
    pub lengths: Vec<usize>,
    /// Array name → dataset column.
    pub columns: Vec<(String, String)>,
    pub fps: u32,
    pub fps_from: String,
    pub termination: String,
}

fn column_for(name: &str) -> String {
    match name {
        "ctrl" | "action" | "actions" => "action".into(),
        "reward" | "rewards" => "next.reward".into(),
        other => format!("observation.{other}"),
    }
}

/// Reads `ep{N}_{name}` arrays of an `.npz` file and writes them as a dataset.
pub fn import_npz(path: &Path, out: &Path, task: &str) -> Result<(Written, Inferred), Error> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let bad = |what: String| Error::malformed(path, 0, "a NumPy .npz archive of ep{N}_{name} arrays", what);
    let mut npz = NpzReader::new(file).map_err(|e| bad(e.to_string()))?;
    let names = npz.names().map_err(|e| bad(e.to_string()))?;
    let mut episodes: BTreeMap<usize, IndexMap<String, ArrayD<f64>>> = BTreeMap::new();
    for full in &names {
        let key = full.trim_end_matches(".npy");
        let (ep, name) = key
            .strip_prefix("ep")
            .and_then(|r| r.split_once('_'))
            .and_then(|(n, name)| Some((n.parse::<usize>().ok()?, name)))
            .ok_or_else(|| bad(format!("array {key} is not named ep{{N}}_{{name}}")))?;
        let a: ArrayD<f64> = npz.by_name(full).map_err(|e| bad(format!("array {key}: {e} (float64 arrays are read)")))?;
        episodes.entry(ep).or_default().insert(name.to_owned(), a);
    }
    let first = episodes.values().next().ok_or_else(|| bad("no arrays".into()))?;
    let layout: Vec<(String, Vec<usize>)> = first.iter().map(|(n, a)| (n.clone(), a.shape()[1..].to_vec())).collect();
    let mut lengths = Vec::new();
    for (ep, arrays) in &episodes {
        let names: Vec<&String> = arrays.keys().collect();
        if names != layout.iter().map(|(n, _)| n).collect::<Vec<_>>() {
            return Err(bad(format!("episode {ep} has arrays {names:?}, episode 0 has {:?}", layout.iter().map(|l| &l.0).collect::<Vec<_>>())));
        }
        let len = arrays[0].shape()[0];
        for (n, a) in arrays {
            if a.shape()[0] != len {
                return Err(bad(format!("episode {ep}: {n} has {} rows, {} has {len}", a.shape()[0], arrays.keys().next().expect("one"))));
            }
            if a.shape()[1..] != layout.iter().find(|l| &l.0 == n).expect("same names").1[..] {
                return Err(bad(format!("episode {ep}: {n} has shape {:?}", a.shape())));
            }
        }
        lengths.push(len);
    }
    // The rate from a `time` array (its median step), else 100 Hz.
    let (fps, fps_from) = match first.get("time") {
        Some(t) if t.len() > 1 => {
            let v: Vec<f64> = t.iter().copied().collect();
            let mut d: Vec<f64> = v.windows(2).map(|w| w[1] - w[0]).collect();
            d.sort_by(f64::total_cmp);
            let dt = d[d.len() / 2];
            ((1.0 / dt).round() as u32, format!("the median step of `time` ({dt} s)"))
        }
        _ => (100, "no `time` array: the default 100 fps".to_owned()),
    };
    let mut features = IndexMap::new();
    let mut columns = Vec::new();
    for (name, shape) in &layout {
        let col = column_for(name);
        let width: usize = shape.iter().product();
        features.insert(col.clone(), Feature::new(Dtype::Float64, vec![width.max(1)]));
        columns.push((name.clone(), col));
    }
    features.insert("next.done".into(), Feature::new(Dtype::Bool, vec![1]));
    features.insert("next.truncated".into(), Feature::new(Dtype::Bool, vec![1]));
    let mut writer = DatasetWriter::create(out, DatasetSpec { fps, robot_type: None, features: features.clone(), record_sources: false })?;
    for arrays in episodes.values() {
        let n = arrays[0].shape()[0];
        let mut fields = Vec::new();
        let mut cols: Vec<ArrayRef> = Vec::new();
        for (name, col) in &columns {
            let a = &arrays[name];
            let flat = Float64Array::from_iter_values(a.iter().copied());
            let array = wrap_rows(&features[col], Arc::new(flat)).map_err(|e| Error::Request(format!("{name}: {e}")))?;
            fields.push(Field::new(col, array.data_type().clone(), true));
            cols.push(array);
        }
        // No termination arrays: each episode ended by its time limit (truncated, not terminated).
        fields.push(Field::new("next.done", arrow::datatypes::DataType::Boolean, true));
        cols.push(Arc::new(BooleanArray::from(vec![false; n])));
        fields.push(Field::new("next.truncated", arrow::datatypes::DataType::Boolean, true));
        cols.push(Arc::new((0..n).map(|t| Some(t + 1 == n)).collect::<BooleanArray>()));
        let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), cols).map_err(|e| Error::Request(e.to_string()))?;
        writer.write_episode(&batch, FrameTasks::Same(task), None)?;
    }
    let inferred = Inferred {
        episodes: episodes.len(),
        lengths,
        columns,
        fps,
        fps_from,
        termination: "no termination arrays: every episode is truncated at its last frame (a time limit)".into(),
    };
    writer.set_provenance("source", serde_json::json!({"path": path.display().to_string(), "format": "npz", "inferred": &inferred}));
    Ok((writer.finish()?, inferred))
}
