//! `taxel relabel`: a dataset on disk with its rewards computed anew from a reward spec. Every
//! other column is copied as it is. A goal reached (seed 000) makes that step terminal and drops
//! the frames after it; a dataset that keeps each episode's final observation (simulator logs,
//! `taxel collect`) keeps the frame after the goal as that episode's final observation.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{Array, ArrayRef, AsArray, BooleanArray, Float32Array, RecordBatch};
use arrow::datatypes::{Field, Int64Type, Schema};
use serde::Serialize;
use taxel_datasets::columns::{append_f64, wrap_rows};
use taxel_datasets::copy::writer_like;
use taxel_datasets::meta::{DONE, FINAL_OBSERVATION, REWARD, TRUNCATED};
use taxel_datasets::{Dataset, Dtype, EpisodeError, Feature, FrameTasks, Written};

use super::{Frames, Reward, RewardSpec};
use crate::Error;

#[derive(Debug, Serialize)]
pub struct Relabelled {
    pub written: Written,
    /// Episodes that reached seed 000's goal (terminal there).
    pub goals: usize,
    /// Frames after a goal, dropped.
    pub frames_dropped: u64,
    pub reward: RewardSpec,
}

/// A flag column from the batch, or all false when the dataset has none.
fn flags(batch: &RecordBatch, name: &str) -> Vec<bool> {
    match batch.column_by_name(name).and_then(|c| c.as_boolean_opt().cloned()) {
        Some(b) => (0..b.len()).map(|i| b.is_valid(i) && b.value(i)).collect(),
        None => vec![false; batch.num_rows()],
    }
}

/// Writes `out` = `ds` with rewards from `spec`.
pub fn relabel(ds: &Dataset, spec: &RewardSpec, out: &Path) -> Result<Relabelled, Error> {
    let mut reward = Reward::new(spec)?;
    let mut features = ds.info.user_features();
    features.insert(REWARD.into(), Feature::new(Dtype::Float32, vec![1]));
    for flag in [DONE, TRUNCATED] {
        features.entry(flag.into()).or_insert_with(|| Feature::new(Dtype::Bool, vec![1]));
    }
    let keeps_final = features.contains_key(FINAL_OBSERVATION);
    let mut writer =
        writer_like(ds, out, features.clone(), ds.episodes.iter().any(|e| e.source.is_some()))?;
    let user: Vec<String> = ds.info.user_features().into_keys().collect();
    let mut names: Vec<&str> = user.iter().map(String::as_str).collect();
    names.push("task_index");
    let numeric: Vec<(String, usize)> = ds
        .info
        .user_features()
        .into_iter()
        .filter(|(_, f)| f.dtype.is_numeric())
        .map(|(n, f)| (n, f.width()))
        .collect();
    let (mut goals, mut dropped) = (0, 0);
    for ep in &ds.episodes {
        let batch = ds.read_episode(ep.index, Some(&names))?;
        let n = batch.num_rows();
        let mut frames = Frames::new();
        for (name, width) in &numeric {
            let mut values = Vec::with_capacity(n * width);
            let col = batch
                .column_by_name(name)
                .ok_or_else(|| EpisodeError::MissingColumn { column: name.clone() })?;
            append_f64(col.as_ref(), *width, &mut values)
                .map_err(|problem| EpisodeError::Column { column: name.clone(), problem })?;
            frames.insert(name.clone(), (values, *width));
        }
        let mut final_obs = flags(&batch, FINAL_OBSERVATION);
        let steps = if final_obs.last() == Some(&true) { n - 1 } else { n };
        let r = reward.episode(&frames, steps, ep.index as usize, ds.episodes.len())?;
        let (mut done, mut truncated) = (flags(&batch, DONE), flags(&batch, TRUNCATED));
        if batch.column_by_name(DONE).is_none()
            && batch.column_by_name(TRUNCATED).is_none()
            && steps > 0
        {
            // A dataset without flags: its episodes end by truncation.
            truncated[steps - 1] = true;
        }
        let mut keep = n;
        if let Some(t) = r.goal_at {
            goals += 1;
            done.iter_mut().for_each(|d| *d = false);
            truncated.iter_mut().for_each(|d| *d = false);
            done[t] = true;
            keep = t + 1;
            if keeps_final && t + 1 < n {
                final_obs.iter_mut().for_each(|f| *f = false);
                final_obs[t + 1] = true;
                keep = t + 2;
            }
        }
        dropped += (n - keep) as u64;
        let mut rewards: Vec<f32> = r.rewards.iter().map(|&v| v as f32).collect();
        rewards.resize(keep, 0.0);
        let replaced: Vec<(&str, ArrayRef)> = vec![
            (REWARD, Arc::new(Float32Array::from(rewards))),
            (DONE, Arc::new(BooleanArray::from(done[..keep].to_vec()))),
            (TRUNCATED, Arc::new(BooleanArray::from(truncated[..keep].to_vec()))),
            (FINAL_OBSERVATION, Arc::new(BooleanArray::from(final_obs[..keep].to_vec()))),
        ];
        let mut fields = Vec::new();
        let mut arrays: Vec<ArrayRef> = Vec::new();
        for name in features.keys() {
            let array = match replaced.iter().find(|(r, _)| r == name) {
                Some((_, a)) => wrap_rows(&features[name], a.clone())
                    .map_err(|problem| EpisodeError::Column { column: name.clone(), problem })?,
                None => batch
                    .column_by_name(name)
                    .ok_or_else(|| EpisodeError::MissingColumn { column: name.clone() })?
                    .slice(0, keep),
            };
            fields.push(Field::new(name, array.data_type().clone(), true));
            arrays.push(array);
        }
        let frames_out = RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
            .map_err(taxel_datasets::Error::Frames)?;
        let task_index = batch.column(user.len()).as_primitive::<Int64Type>();
        let tasks: Vec<&str> =
            task_index.values().iter().take(keep).map(|&t| ds.tasks[t as usize].as_str()).collect();
        writer.write_episode(&frames_out, FrameTasks::PerFrame(tasks), ep.source.as_deref())?;
    }
    writer.set_provenance(
        "reward",
        serde_json::json!({"spec": spec, "input": ds.root.display().to_string(), "goals": goals, "frames_dropped": dropped, "input_provenance": ds.provenance()}),
    );
    Ok(Relabelled {
        written: writer.finish()?,
        goals,
        frames_dropped: dropped,
        reward: spec.clone(),
    })
}
