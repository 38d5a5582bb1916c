//! Re-writing episodes of existing datasets into a new one: the shared step of merge and filter.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, AsArray, BooleanArray, Float32Array, RecordBatch};
use arrow::compute::filter_record_batch;
use arrow::datatypes::{Field, Int64Type, Schema};
use indexmap::IndexMap;

use crate::columns::{append_f32, wrap_rows};
use crate::error::{arrow_err, EpisodeError, Error};
use crate::meta::{Dtype, Feature};
use crate::reader::Dataset;
use crate::writer::{DatasetSpec, DatasetWriter, FrameTasks, Written};

/// A writer with the rate and robot of `template` and `features` (its own, or ones derived from
/// them); `record_sources` keeps a `source` per episode.
pub fn writer_like(
    template: &Dataset,
    out: &Path,
    features: IndexMap<String, Feature>,
    record_sources: bool,
) -> Result<DatasetWriter, Error> {
    DatasetWriter::create(
        out,
        DatasetSpec {
            fps: template.info.fps,
            robot_type: template.info.robot_type.clone(),
            features,
            record_sources,
        },
    )
}

/// Copies episode `episode` of `ds` (only the rows where `keep` is true, when given), keeping
/// each frame's task string. Returns the frames written (0: nothing written).
pub fn copy_episode(
    ds: &Dataset,
    episode: u64,
    keep: Option<&[bool]>,
    writer: &mut DatasetWriter,
    source: Option<&str>,
) -> Result<u64, Error> {
    let user: IndexMap<String, Feature> = ds.info.user_features();
    let mut columns: Vec<&str> = user.keys().map(String::as_str).collect();
    columns.push("task_index");
    let mut batch: RecordBatch = ds.read_episode(episode, Some(&columns))?;
    if let Some(keep) = keep {
        batch = filter_record_batch(&batch, &BooleanArray::from(keep.to_vec()))
            .map_err(|e| arrow_err(&ds.root, e))?;
    }
    if batch.num_rows() == 0 {
        return Ok(0);
    }
    let task_index = batch.column(columns.len() - 1).as_primitive::<Int64Type>().clone();
    let tasks: Vec<&str> =
        task_index.values().iter().map(|&t| ds.tasks[t as usize].as_str()).collect();
    let frames = batch
        .project(&(0..columns.len() - 1).collect::<Vec<_>>())
        .map_err(|e| arrow_err(&ds.root, e))?;
    writer.write_episode(&frames, FrameTasks::PerFrame(tasks), source)?;
    Ok(frames.num_rows() as u64)
}

/// Writes `out` = `ds` plus new float32 columns (`name`, values per frame) or flags (`name`, 1,
/// true), computed per episode by `compute` from the episode's frames (every user column): the
/// shared step of the feature pipelines and the learned encoders. Provenance keys are added as
/// given.
pub fn write_with_columns<E: From<Error>>(
    ds: &Dataset,
    out: &Path,
    new: &[(String, usize, bool)],
    provenance: Vec<(&str, serde_json::Value)>,
    mut compute: impl FnMut(&RecordBatch) -> Result<HashMap<String, Vec<f32>>, E>,
) -> Result<Written, E> {
    let mut features = ds.info.user_features();
    for (name, w, flag) in new {
        if features.contains_key(name) {
            return Err(
                Error::ColumnExists { dataset: ds.root.clone(), column: name.clone() }.into()
            );
        }
        features.insert(
            name.clone(),
            if *flag {
                Feature::new(Dtype::Bool, vec![1])
            } else {
                Feature::new(Dtype::Float32, vec![*w])
            },
        );
    }
    let mut writer =
        writer_like(ds, out, features.clone(), ds.episodes.iter().any(|e| e.source.is_some()))?;
    let user: Vec<String> = ds.info.user_features().into_keys().collect();
    let mut names: Vec<&str> = user.iter().map(String::as_str).collect();
    names.push("task_index");
    for ep in &ds.episodes {
        let batch = ds.read_episode(ep.index, Some(&names))?;
        let values = compute(&batch)?;
        let mut fields: Vec<Field> = Vec::new();
        let mut arrays: Vec<ArrayRef> = Vec::new();
        for (i, f) in batch.schema().fields().iter().enumerate().take(user.len()) {
            fields.push(f.as_ref().clone());
            arrays.push(batch.column(i).clone());
        }
        for (name, _, flag) in new {
            let v = &values[name];
            let array: ArrayRef = if *flag {
                Arc::new(v.iter().map(|&x| Some(x > 0.5)).collect::<BooleanArray>())
            } else {
                wrap_rows(&features[name], Arc::new(Float32Array::from(v.clone())))
                    .map_err(|problem| Error::Feature { name: name.clone(), problem })?
            };
            fields.push(Field::new(name, array.data_type().clone(), true));
            arrays.push(array);
        }
        let frames =
            RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).map_err(Error::Frames)?;
        let task_index = batch.column(user.len()).as_primitive::<Int64Type>().clone();
        let tasks: Vec<&str> =
            task_index.values().iter().map(|&t| ds.tasks[t as usize].as_str()).collect();
        writer.write_episode(&frames, FrameTasks::PerFrame(tasks), ep.source.as_deref())?;
    }
    for (k, v) in provenance {
        writer.set_provenance(k, v);
    }
    writer.set_provenance(
        "features_of",
        serde_json::json!({"input": ds.root.display().to_string(), "input_provenance": ds.provenance()}),
    );
    Ok(writer.finish()?)
}

/// Reads a numeric column of an episode batch as row-major f32, `width` values per frame.
pub fn column_f32(batch: &RecordBatch, name: &str, width: usize) -> Result<Vec<f32>, EpisodeError> {
    let col = batch
        .column_by_name(name)
        .ok_or_else(|| EpisodeError::MissingColumn { column: name.to_owned() })?;
    let mut v = Vec::with_capacity(batch.num_rows() * width);
    append_f32(col.as_ref(), width, &mut v)
        .map_err(|problem| EpisodeError::Column { column: name.to_owned(), problem })?;
    Ok(v)
}
