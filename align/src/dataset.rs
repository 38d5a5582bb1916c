//! Building a dataset from a spec: every input opened and cut into episodes, the features and the
//! action resampled onto each episode's ticks, the done rules and rewards applied, and each
//! episode written as it is finished.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, RecordBatch};
use arrow::datatypes::{Field, Schema};
use indexmap::IndexMap;
use serde::Serialize;
use taxel_datasets::columns::numeric_column;
use taxel_datasets::{DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks, Written};
use taxel_features::reward::{Frames, Reward};
use taxel_ingest::ingest::IngestOptions;

use crate::input::Input;
use crate::series::Series;
use crate::spec::{self, Align, BuildSpec, FeatureSpec, FirstTick, Resample, Stale, Task};
use crate::{done, episodes, Error};

#[derive(Debug, Serialize)]
pub struct EpisodeReport {
    pub input: String,
    pub task: String,
    pub start_ns: i64,
    pub end_ns: i64,
    pub frames: usize,
    /// Frames where a feature was stale and masked.
    pub masked_frames: usize,
    pub terminated: bool,
    pub truncated: bool,
}

#[derive(Debug, Serialize)]
pub struct Built {
    pub written: Written,
    pub episodes: Vec<EpisodeReport>,
    pub notes: Vec<String>,
}

/// Builds the dataset `out` from `inputs` (and the spec's own inputs).
pub fn build(
    spec: &BuildSpec,
    inputs: &[PathBuf],
    out: &Path,
    ingest_options: &IngestOptions,
) -> Result<Built, Error> {
    let inputs: Vec<PathBuf> = spec.inputs.iter().chain(inputs).cloned().collect();
    if inputs.is_empty() {
        return Err(Error::NoInputs);
    }
    for f in &spec.observation {
        if !f.name.starts_with("observation.") {
            return Err(Error::ObservationName { name: f.name.clone() });
        }
    }
    let mut notes = Vec::new();
    let topics = spec.topics();
    // Every input's episodes first: curricula need their number and order.
    let mut opened = Vec::new();
    for (i, source) in inputs.iter().enumerate() {
        let input = Input::open(source, i, &topics, ingest_options)?;
        if input.ingested() {
            notes.push(format!(
                "{}: ingested only the {} topics the spec reads: {}",
                source.display(),
                topics.len(),
                topics.join(", ")
            ));
        }
        let windows = episodes::windows(spec, &input, &mut notes)?;
        opened.push((input, windows));
    }
    let n_episodes: usize = opened.iter().map(|(_, w)| w.len()).sum();
    if n_episodes == 0 {
        return Err(Error::NoEpisodes);
    }
    let step_ns = 1e9 / spec.fps as f64;
    let mut reward = spec.reward.as_ref().map(Reward::new).transpose()?;
    let mut writer: Option<(DatasetWriter, IndexMap<String, Feature>)> = None;
    let mut reports = Vec::new();
    let mut e = 0;
    for (input, windows) in &opened {
        let source = &input.source;
        let mut feats = Vec::new();
        for f in &spec.observation {
            feats.push(Series::open(input, spec, f)?);
        }
        let mut action = match &spec.action {
            Some(a) => {
                let f = FeatureSpec {
                    name: "action".into(),
                    topic: a.topic.clone(),
                    field: a.field.clone(),
                    dtype: spec::Dtype::Float32,
                    resample: Resample::Hold,
                    max_age: a.max_age,
                    stale: Stale::Error,
                    encode: None,
                };
                Some((Series::open(input, spec, &f)?, a.align))
            }
            None => None,
        };
        // `align = "each"`: the frames are the action messages' times, read once per input.
        let action_times = match &spec.action {
            Some(a) if a.align == Align::Each => Some(input.times(&a.topic, &spec.clock)?),
            _ => None,
        };
        let file_task =
            source.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        for window in windows {
            let (mut t0, t1) = (window.start, window.end);
            let index = e;
            e += 1;
            if spec.first_tick == FirstTick::AllPresent {
                let mut first = t0;
                let held = action.iter_mut().filter(|(_, al)| *al == Align::Hold).map(|(a, _)| a);
                for s in feats.iter_mut().chain(held) {
                    s.cursor.advance_before(t0)?;
                    if let Some(t) = s.cursor.peek()? {
                        first = first.max(t);
                    }
                }
                if first > t0 {
                    notes.push(format!("{}: episode at {t0} ns: the first tick waits {:.1} ms for every feature's first sample", source.display(), (first - t0) as f64 / 1e6));
                    t0 = first;
                }
            }
            let mut ticks: Vec<i64> = match &action_times {
                Some(times) => times.iter().copied().filter(|t| (t0..=t1).contains(t)).collect(),
                None => (0..)
                    .map(|k| t0 + (k as f64 * step_ns).round() as i64)
                    .take_while(|&t| t <= t1)
                    .collect(),
            };
            if let Some(limit) = spec.done.time_limit {
                ticks.retain(|&t| (t - t0) as f64 / 1e9 <= limit);
            }
            let mut action_values = None;
            if let Some((a, align)) = action.as_mut() {
                match align {
                    Align::Next => {
                        // The first action published at or after each tick, inside the episode;
                        // the tail without one is dropped.
                        let mut v = Vec::with_capacity(ticks.len() * a.width);
                        let mut keep = 0;
                        for &t in &ticks {
                            a.cursor.advance_before(t)?;
                            match a.cursor.peek()? {
                                Some(tn) if tn <= t1 => v.extend_from_slice(a.cursor.next_values()),
                                _ => break,
                            }
                            keep += 1;
                        }
                        if keep < ticks.len() {
                            notes.push(format!("{}: episode at {t0} ns: {} last frames have no later action and are dropped", source.display(), ticks.len() - keep));
                        }
                        ticks.truncate(keep);
                        action_values = Some((v, a.width));
                    }
                    // Each: the ticks are the actions' own times.
                    Align::Hold | Align::Each => {
                        action_values = Some((a.at(&ticks, source)?.0, a.width))
                    }
                }
            }
            if ticks.is_empty() {
                notes.push(format!(
                    "{}: the episode at {t0}..{t1} ns holds no tick: left out",
                    source.display()
                ));
                continue;
            }
            let mut frames: Frames = IndexMap::new();
            let mut masked = vec![false; ticks.len()];
            for s in feats.iter_mut() {
                let (v, valid) = s.at(&ticks, source)?;
                if s.stale == Stale::Mask && !s.encoded {
                    masked.iter_mut().zip(&valid).for_each(|(m, ok)| *m |= !ok);
                }
                if s.flagged() {
                    frames.insert(
                        format!("{}.valid", s.name),
                        (valid.iter().map(|&b| b as u8 as f64).collect(), 1),
                    );
                }
                frames.insert(s.name.clone(), (v, s.width));
            }
            if let Some(a) = action_values {
                frames.insert("action".into(), a);
            }
            let flags =
                done::episode_flags(spec, reward.as_mut(), &frames, index, n_episodes, &mut notes)?;
            let n = flags.done.len();
            if n == 0 {
                continue;
            }
            for (v, w) in frames.values_mut() {
                v.truncate(n * *w);
            }
            let task = match &spec.task {
                Task::FileName => file_task.clone(),
                Task::Text(t) => t.clone(),
                Task::Marker => window.task.clone(),
            };
            if writer.is_none() {
                writer = Some(create_writer(spec, &frames, flags.reward.is_some(), out)?);
            }
            let (w, features) = writer.as_mut().expect("created above");
            write_episode(
                w,
                features,
                &frames,
                &flags,
                &task,
                &source.display().to_string(),
                index,
            )?;
            reports.push(EpisodeReport {
                input: source.display().to_string(),
                task,
                start_ns: t0,
                end_ns: t1,
                frames: n,
                masked_frames: masked[..n].iter().filter(|&&m| m).count(),
                terminated: flags.done[n - 1],
                truncated: flags.truncated[n - 1],
            });
        }
    }
    for (input, _) in &opened {
        let fallback = input.on_log_time.borrow();
        if !fallback.is_empty() {
            notes.push(format!(
                "{}: {} lack the clock field {:?}: read on log_time",
                input.source.display(),
                fallback.iter().cloned().collect::<Vec<_>>().join(", "),
                spec.clock
            ));
        }
    }
    let (mut w, _) = writer.ok_or(Error::NoFrames)?;
    let non_causal: Vec<&str> = spec
        .observation
        .iter()
        .filter(|f| f.resample == Resample::Linear)
        .map(|f| f.name.as_str())
        .collect();
    w.set_provenance("build", serde_json::json!({"spec": spec, "inputs": inputs, "non_causal_features": non_causal, "notes": &notes}));
    Ok(Built { written: w.finish()?, episodes: reports, notes })
}

fn create_writer(
    spec: &BuildSpec,
    frames: &Frames,
    reward: bool,
    out: &Path,
) -> Result<(DatasetWriter, IndexMap<String, Feature>), Error> {
    let mut features = IndexMap::new();
    for (name, (_, w)) in frames {
        let dtype = if name.ends_with(".valid") {
            Dtype::Bool
        } else {
            match spec.observation.iter().find(|f| &f.name == name).map(|f| f.dtype) {
                Some(spec::Dtype::Float64) => Dtype::Float64,
                _ => Dtype::Float32,
            }
        };
        features.insert(name.clone(), Feature::new(dtype, vec![*w]));
    }
    if reward {
        features.insert("next.reward".into(), Feature::new(Dtype::Float32, vec![1]));
    }
    features.insert("next.done".into(), Feature::new(Dtype::Bool, vec![1]));
    features.insert("next.truncated".into(), Feature::new(Dtype::Bool, vec![1]));
    let w = DatasetWriter::create(
        out,
        DatasetSpec {
            fps: spec.fps,
            robot_type: None,
            features: features.clone(),
            record_sources: true,
        },
    )?;
    Ok((w, features))
}

fn write_episode(
    w: &mut DatasetWriter,
    features: &IndexMap<String, Feature>,
    frames: &Frames,
    flags: &done::Flags,
    task: &str,
    source: &str,
    index: usize,
) -> Result<(), Error> {
    let mut fields = Vec::new();
    let mut arrays: Vec<ArrayRef> = Vec::new();
    let mut push = |name: &str, values: &[f64]| -> Result<(), Error> {
        let f = features
            .get(name)
            .ok_or_else(|| Error::NewColumn { episode: index, column: name.to_owned() })?;
        let a = numeric_column(f, values).map_err(|problem| Error::Column {
            episode: index,
            column: name.to_owned(),
            problem,
        })?;
        fields.push(Field::new(name, a.data_type().clone(), false));
        arrays.push(a);
        Ok(())
    };
    for (name, (v, _)) in frames {
        push(name, v)?;
    }
    if let Some(r) = &flags.reward {
        push("next.reward", r)?;
    }
    let ones = |b: &[bool]| b.iter().map(|&x| if x { 1.0 } else { 0.0 }).collect::<Vec<f64>>();
    push("next.done", &ones(&flags.done))?;
    push("next.truncated", &ones(&flags.truncated))?;
    let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
        .map_err(|source| Error::Frames { episode: index, source })?;
    w.write_episode(&batch, FrameTasks::Same(task), Some(source))?;
    Ok(())
}
