//! Re-writing episodes of existing datasets into a new one: the shared step of merge and filter.

use std::path::Path;

use arrow::array::{AsArray, BooleanArray, RecordBatch};
use arrow::compute::filter_record_batch;
use arrow::datatypes::Int64Type;
use indexmap::IndexMap;

use crate::error::{arrow_err, Error};
use crate::meta::Feature;
use crate::reader::Dataset;
use crate::writer::{DatasetSpec, DatasetWriter, FrameTasks};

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
