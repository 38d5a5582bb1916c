//! `taxel build`: topic tables (or recordings, ingested on the fly) into a dataset with one row
//! per control step, from a declarative spec: features resampled onto the output clock without
//! look-ahead unless asked, the action aligned, episodes cut at markers, gaps or files, rewards
//! from the seeds' presets, and terminal/truncation rules. Topics are read a batch at a time
//! through cursors that only move forward, so memory is bounded by the batch, not the recording.

pub mod expr;
pub mod path;
mod reward;
pub mod spec;
mod tables;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, RecordBatch};
use arrow::datatypes::{Field, Schema};
use indexmap::IndexMap;
use serde::Serialize;
use taxel_datasets::columns::numeric_column;
use taxel_datasets::{DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks, Written};

use crate::error::Error;
use crate::ingest::IngestOptions;
use reward::Curriculum;
use spec::{Align, BuildSpec, Episodes, FeatureSpec, FirstTick, Resample, Stale, Task, Unterminated};
use tables::{Cursor, Input};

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

/// One feature (or the action) being resampled onto the ticks.
struct Series {
    name: String,
    cursor: Cursor,
    width: usize,
    resample: Resample,
    max_age_ns: Option<i64>,
    stale: Stale,
    /// The last value given, held through masked frames.
    last: Option<Vec<f64>>,
}

impl Series {
    /// The value at `tick` and the age of the sample(s) it came from; none when no sample
    /// qualifies (nothing at or before the tick for hold, nothing on one side for linear).
    fn sample(&mut self, tick: i64) -> Result<Option<(Vec<f64>, i64)>, Error> {
        self.cursor.advance_to(tick)?;
        let prev = self.cursor.prev().cloned();
        Ok(match self.resample {
            Resample::Hold => prev.map(|(t, v)| (v, tick - t)),
            Resample::Nearest => match (prev, self.cursor.peek()?) {
                (Some((tb, _)), Some(tn)) if tn - tick < tick - tb => Some((self.cursor.next_values().to_vec(), tn - tick)),
                (Some((tb, v)), _) => Some((v, tick - tb)),
                (None, Some(tn)) => Some((self.cursor.next_values().to_vec(), tn - tick)),
                (None, None) => None,
            },
            Resample::Linear => match prev {
                Some((tb, v)) if tb == tick => Some((v, 0)),
                Some((tb, vb)) => match self.cursor.peek()? {
                    Some(tn) => {
                        let w = (tick - tb) as f64 / (tn - tb) as f64;
                        let vn = self.cursor.next_values();
                        Some((vb.iter().zip(vn).map(|(a, b)| a + (b - a) * w).collect(), (tick - tb).max(tn - tick)))
                    }
                    None => None,
                },
                None => None,
            },
        })
    }

    /// Values at `ticks`, row-major, and per tick whether they were fresh.
    fn at(&mut self, ticks: &[i64], input: &Path) -> Result<(Vec<f64>, Vec<bool>), Error> {
        let w = self.width;
        let mut out = vec![0.0; ticks.len() * w];
        let mut valid = vec![true; ticks.len()];
        for (k, &tick) in ticks.iter().enumerate() {
            let picked = self.sample(tick)?;
            let age = picked.as_ref().map(|p| p.1);
            match picked.filter(|p| self.max_age_ns.is_none_or(|m| p.1 <= m)) {
                Some((v, _)) => {
                    out[k * w..(k + 1) * w].copy_from_slice(&v);
                    self.last = Some(v);
                }
                None => {
                    if self.stale == Stale::Error {
                        let why = match age {
                            None => "no sample at or before it".to_owned(),
                            Some(a) => format!("the sample is {:.3} s old, past max_age", a as f64 / 1e9),
                        };
                        return Err(Error::Request(format!(
                            "{}: feature {} at tick {tick} ns: {why} (set stale = \"mask\" to keep such frames, flagged in {}.valid)",
                            input.display(),
                            self.name,
                            self.name
                        )));
                    }
                    valid[k] = false;
                    if let Some(v) = &self.last {
                        out[k * w..(k + 1) * w].copy_from_slice(v);
                    }
                }
            }
        }
        Ok((out, valid))
    }
}

/// Episode windows [start, end] in ns, with the marker's task text.
fn episode_windows(spec: &BuildSpec, input: &Input, notes: &mut Vec<String>) -> Result<Vec<(i64, i64, String)>, Error> {
    let src = input.source.display();
    match &spec.episodes {
        Episodes::Markers { topic, field, start, end, unterminated } => {
            let mut out = Vec::new();
            let mut open: Option<(i64, String)> = None;
            for (time, text) in input.strings(topic, field, &spec.clock)? {
                if let Some(rest) = text.strip_prefix(start.as_str()) {
                    if let Some((t0, _)) = &open {
                        return Err(Error::Request(format!("{src}: {topic}: a start marker at {time} ns while the episode started at {t0} ns has no end marker")));
                    }
                    open = Some((time, rest.trim().to_owned()));
                } else if text.starts_with(end.as_str()) {
                    let (t0, task) = open.take().ok_or_else(|| Error::Request(format!("{src}: {topic}: an end marker {text:?} at {time} ns without a start")))?;
                    out.push((t0, time, task));
                }
            }
            if let Some((t0, task)) = open {
                match unterminated {
                    Unterminated::Error => return Err(Error::Request(format!("{src}: {topic}: the episode started at {t0} ns has no end marker (episodes.unterminated = \"drop\" or \"end\" handles it)"))),
                    Unterminated::Drop => notes.push(format!("{src}: the episode started at {t0} ns has no end marker: dropped")),
                    Unterminated::End => {
                        let mut last = t0;
                        for f in &spec.observation {
                            last = last.max(input.times(&f.topic, &spec.clock)?.last().copied().unwrap_or(t0));
                        }
                        notes.push(format!("{src}: the episode started at {t0} ns has no end marker: ended at the last sample ({last} ns)"));
                        out.push((t0, last, task));
                    }
                }
            }
            Ok(out)
        }
        Episodes::Gap { topic, gap } => {
            let times = input.times(topic, &spec.clock)?;
            let gap_ns = (gap * 1e9) as i64;
            let mut out = Vec::new();
            let mut s = 0;
            for i in 1..=times.len() {
                if i == times.len() || times[i] - times[i - 1] > gap_ns {
                    out.push((times[s], times[i - 1], String::new()));
                    s = i;
                }
            }
            Ok(out)
        }
        Episodes::File { topic } => {
            let times = input.times(topic, &spec.clock)?;
            Ok(times.first().zip(times.last()).map(|(a, b)| vec![(*a, *b, String::new())]).unwrap_or_default())
        }
    }
}

fn open_series(input: &Input, spec: &BuildSpec, f: &FeatureSpec) -> Result<Series, Error> {
    let mut cursor = input.cursor(&f.topic, &f.field, &spec.clock)?;
    let width = cursor.width()?;
    Ok(Series { name: f.name.clone(), cursor, width, resample: f.resample, max_age_ns: f.max_age.map(|a| (a * 1e9) as i64), stale: f.stale, last: None })
}

type Frames = IndexMap<String, (Vec<f64>, usize)>;

pub fn build(spec: &BuildSpec, inputs: &[PathBuf], out: &Path, ingest_options: &IngestOptions) -> Result<Built, Error> {
    let inputs: Vec<PathBuf> = spec.inputs.iter().chain(inputs).cloned().collect();
    if inputs.is_empty() {
        return Err(Error::Request("no inputs: name recordings or ingest outputs on the command line or in the spec's `inputs`".into()));
    }
    for f in &spec.observation {
        if !f.name.starts_with("observation.") {
            return Err(Error::Request(format!("feature {:?}: observation names start with \"observation.\"", f.name)));
        }
    }
    let mut notes = Vec::new();
    // Every input's episodes first: curricula need their number and order.
    let mut opened = Vec::new();
    for (i, source) in inputs.iter().enumerate() {
        let input = Input::open(source, i, ingest_options)?;
        let windows = episode_windows(spec, &input, &mut notes)?;
        opened.push((input, windows));
    }
    let n_episodes: usize = opened.iter().map(|(_, w)| w.len()).sum();
    if n_episodes == 0 {
        return Err(Error::Request("the inputs hold no episode".into()));
    }
    let step_ns = 1e9 / spec.fps as f64;
    let mut curriculum = Curriculum::new(spec);
    let mut writer: Option<(DatasetWriter, IndexMap<String, Feature>)> = None;
    let mut reports = Vec::new();
    let mut e = 0;
    for (input, windows) in &opened {
        let source = &input.source;
        let mut feats = Vec::new();
        for f in &spec.observation {
            feats.push(open_series(input, spec, f)?);
        }
        let mut action = match &spec.action {
            Some(a) => {
                let f = FeatureSpec { name: "action".into(), topic: a.topic.clone(), field: a.field.clone(), dtype: spec::Dtype::Float32, resample: Resample::Hold, max_age: a.max_age, stale: Stale::Error };
                Some((open_series(input, spec, &f)?, a.align))
            }
            None => None,
        };
        let file_task = source.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        for (t0, t1, marker_task) in windows.iter().cloned() {
            let index = e;
            e += 1;
            let mut t0 = t0;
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
            let mut ticks: Vec<i64> = (0..).map(|k| t0 + (k as f64 * step_ns).round() as i64).take_while(|&t| t <= t1).collect();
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
                    Align::Hold => action_values = Some((a.at(&ticks, source)?.0, a.width)),
                }
            }
            if ticks.is_empty() {
                notes.push(format!("{}: the episode at {t0}..{t1} ns holds no tick: left out", source.display()));
                continue;
            }
            let mut frames: Frames = IndexMap::new();
            let mut masked = vec![false; ticks.len()];
            for s in feats.iter_mut() {
                let (v, valid) = s.at(&ticks, source)?;
                if s.stale == Stale::Mask {
                    masked.iter_mut().zip(&valid).for_each(|(m, ok)| *m |= !ok);
                    frames.insert(format!("{}.valid", s.name), (valid.iter().map(|&b| b as u8 as f64).collect(), 1));
                }
                frames.insert(s.name.clone(), (v, s.width));
            }
            if let Some(a) = action_values {
                frames.insert("action".into(), a);
            }
            let (reward, done, trunc) = reward::episode_flags(spec, &frames, index, n_episodes, &mut curriculum, &mut notes)?;
            let n = done.len();
            if n == 0 {
                continue;
            }
            for (v, w) in frames.values_mut() {
                v.truncate(n * *w);
            }
            let task = match &spec.task {
                Task::FileName => file_task.clone(),
                Task::Text(t) => t.clone(),
                Task::Marker => marker_task.clone(),
            };
            if writer.is_none() {
                writer = Some(create_writer(spec, &frames, reward.is_some(), out)?);
            }
            let (w, features) = writer.as_mut().expect("created above");
            write_episode(w, features, &frames, reward.as_deref(), &done, &trunc, &task, &source.display().to_string(), index)?;
            reports.push(EpisodeReport {
                input: source.display().to_string(),
                task,
                start_ns: t0,
                end_ns: t1,
                frames: n,
                masked_frames: masked[..n].iter().filter(|&&m| m).count(),
                terminated: done[n - 1],
                truncated: trunc[n - 1],
            });
        }
    }
    for (input, _) in &opened {
        let fallback = input.on_log_time.borrow();
        if !fallback.is_empty() {
            notes.push(format!("{}: {} lack the clock field {:?}: read on log_time", input.source.display(), fallback.iter().cloned().collect::<Vec<_>>().join(", "), spec.clock));
        }
    }
    let (mut w, _) = writer.ok_or_else(|| Error::Request("no episode holds a frame".into()))?;
    let non_causal: Vec<&str> = spec.observation.iter().filter(|f| f.resample == Resample::Linear).map(|f| f.name.as_str()).collect();
    w.set_provenance("build", serde_json::json!({"spec": spec, "inputs": inputs, "non_causal_features": non_causal, "notes": &notes}));
    Ok(Built { written: w.finish()?, episodes: reports, notes })
}

fn create_writer(spec: &BuildSpec, frames: &Frames, reward: bool, out: &Path) -> Result<(DatasetWriter, IndexMap<String, Feature>), Error> {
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
    let w = DatasetWriter::create(out, DatasetSpec { fps: spec.fps, robot_type: None, features: features.clone(), record_sources: true })?;
    Ok((w, features))
}

#[allow(clippy::too_many_arguments)]
fn write_episode(w: &mut DatasetWriter, features: &IndexMap<String, Feature>, frames: &Frames, reward: Option<&[f64]>, done: &[bool], trunc: &[bool], task: &str, source: &str, index: usize) -> Result<(), Error> {
    let mut fields = Vec::new();
    let mut arrays: Vec<ArrayRef> = Vec::new();
    let mut push = |name: &str, values: &[f64]| -> Result<(), Error> {
        let f = features.get(name).ok_or_else(|| Error::Request(format!("episode {index}: column {name} is not in the first episode")))?;
        let a = numeric_column(f, values).map_err(|e| Error::Request(format!("episode {index}: {name}: {e}")))?;
        fields.push(Field::new(name, a.data_type().clone(), false));
        arrays.push(a);
        Ok(())
    };
    for (name, (v, _)) in frames {
        push(name, v)?;
    }
    if let Some(r) = reward {
        push("next.reward", r)?;
    }
    let flags = |b: &[bool]| b.iter().map(|&x| if x { 1.0 } else { 0.0 }).collect::<Vec<f64>>();
    push("next.done", &flags(done))?;
    push("next.truncated", &flags(trunc))?;
    let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).map_err(|e| Error::Request(e.to_string()))?;
    w.write_episode(&batch, FrameTasks::Same(task), Some(source))?;
    Ok(())
}
