//! The shape every simulator log is brought into before it is written: per episode, named arrays
//! (rows × a fixed per-row shape, in their own dtype) bound for dataset columns. One writer then
//! turns them into frames, whatever the source format was.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float32Array, Float64Array, Int64Array, RecordBatch};
use arrow::datatypes::{Field, Schema};
use indexmap::IndexMap;
use serde::Serialize;
use taxel_datasets::columns::wrap_rows;
use taxel_datasets::meta::{ACTION, DONE, FINAL_OBSERVATION, REWARD, TRUNCATED};
use taxel_datasets::{DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks, Written};

use crate::Error;

/// Values of one array, row-major, in the dtype they were logged in (narrow integer types widen
/// to i64, the dataset's integer type).
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    F32(Vec<f32>),
    F64(Vec<f64>),
    I64(Vec<i64>),
    Bool(Vec<bool>),
}

impl Values {
    pub fn len(&self) -> usize {
        match self {
            Self::F32(v) => v.len(),
            Self::F64(v) => v.len(),
            Self::I64(v) => v.len(),
            Self::Bool(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn dtype(&self) -> Dtype {
        match self {
            Self::F32(_) => Dtype::Float32,
            Self::F64(_) => Dtype::Float64,
            Self::I64(_) => Dtype::Int64,
            Self::Bool(_) => Dtype::Bool,
        }
    }

    /// Elements `from..to`.
    fn range(&self, from: usize, to: usize) -> Self {
        match self {
            Self::F32(v) => Self::F32(v[from..to].to_vec()),
            Self::F64(v) => Self::F64(v[from..to].to_vec()),
            Self::I64(v) => Self::I64(v[from..to].to_vec()),
            Self::Bool(v) => Self::Bool(v[from..to].to_vec()),
        }
    }

    fn extend_from(&mut self, other: &Values) -> bool {
        match (self, other) {
            (Self::F32(a), Self::F32(b)) => a.extend_from_slice(b),
            (Self::F64(a), Self::F64(b)) => a.extend_from_slice(b),
            (Self::I64(a), Self::I64(b)) => a.extend_from_slice(b),
            (Self::Bool(a), Self::Bool(b)) => a.extend_from_slice(b),
            _ => return false,
        }
        true
    }

    /// Nonzero as true: termination flags are logged as bool, int or float.
    pub fn truthy(&self) -> Vec<bool> {
        match self {
            Self::F32(v) => v.iter().map(|&x| x != 0.0).collect(),
            Self::F64(v) => v.iter().map(|&x| x != 0.0).collect(),
            Self::I64(v) => v.iter().map(|&x| x != 0).collect(),
            Self::Bool(v) => v.clone(),
        }
    }

    pub fn as_f64(&self) -> Vec<f64> {
        match self {
            Self::F32(v) => v.iter().map(|&x| x as f64).collect(),
            Self::F64(v) => v.clone(),
            Self::I64(v) => v.iter().map(|&x| x as f64).collect(),
            Self::Bool(v) => v.iter().map(|&x| x as u8 as f64).collect(),
        }
    }

    /// An Arrow array of these values followed by `pad` zeros.
    fn to_arrow(&self, pad: usize) -> ArrayRef {
        match self {
            Self::F32(v) => Arc::new(Float32Array::from_iter_values(
                v.iter().copied().chain(std::iter::repeat_n(0.0, pad)),
            )),
            Self::F64(v) => Arc::new(Float64Array::from_iter_values(
                v.iter().copied().chain(std::iter::repeat_n(0.0, pad)),
            )),
            Self::I64(v) => Arc::new(Int64Array::from_iter_values(
                v.iter().copied().chain(std::iter::repeat_n(0, pad)),
            )),
            Self::Bool(v) => Arc::new(
                v.iter()
                    .copied()
                    .chain(std::iter::repeat_n(false, pad))
                    .map(Some)
                    .collect::<BooleanArray>(),
            ),
        }
    }
}

/// One logged array: `rows` rows of `shape` each.
#[derive(Clone, Debug, PartialEq)]
pub struct LogArray {
    pub values: Values,
    pub rows: usize,
    pub shape: Vec<usize>,
}

/// Rows of one shape or type that cannot follow rows of another.
#[derive(Debug, thiserror::Error)]
#[error("{dtype:?} rows of {shape:?} cannot follow {after_dtype:?} rows of {after_shape:?}")]
pub struct RowMismatch {
    dtype: Dtype,
    shape: Vec<usize>,
    after_dtype: Dtype,
    after_shape: Vec<usize>,
}

impl LogArray {
    /// An array whose first axis is the row axis (a 1-D array has one value per row).
    pub fn new(values: Values, dims: &[usize]) -> Self {
        let rows = dims.first().copied().unwrap_or(1);
        Self { values, rows, shape: dims.get(1..).unwrap_or(&[]).to_vec() }
    }

    pub fn width(&self) -> usize {
        self.shape.iter().product()
    }

    /// Rows `from..to`.
    pub fn rows(&self, from: usize, to: usize) -> Self {
        let w = self.width();
        Self {
            values: self.values.range(from * w, to * w),
            rows: to - from,
            shape: self.shape.clone(),
        }
    }

    /// These rows followed by those of `other`, which must have the same per-row shape and dtype.
    pub fn append(&mut self, other: &LogArray) -> Result<(), RowMismatch> {
        if other.shape != self.shape || !self.values.extend_from(&other.values) {
            return Err(RowMismatch {
                dtype: other.values.dtype(),
                shape: other.shape.clone(),
                after_dtype: self.values.dtype(),
                after_shape: self.shape.clone(),
            });
        }
        self.rows += other.rows;
        Ok(())
    }
}

/// One episode: dataset column → (where it came from, its values). Columns `observation.*` and
/// `info.*` may hold one row more than the steps (the final observation); `action*`,
/// `next.reward`, `next.done` and `next.truncated` hold one row per step.
#[derive(Debug, Default)]
pub struct EpisodeLog {
    pub columns: IndexMap<String, (String, LogArray)>,
}

impl EpisodeLog {
    pub fn insert(
        &mut self,
        column: impl Into<String>,
        source: impl Into<String>,
        array: LogArray,
    ) {
        self.columns.insert(column.into(), (source.into(), array));
    }
}

fn is_per_step(column: &str) -> bool {
    column == ACTION || column.starts_with("action.") || [REWARD, DONE, TRUNCATED].contains(&column)
}

/// Where a dataset column came from, for the user and for meta/taxel.json.
#[derive(Clone, Debug, Serialize)]
pub struct ColumnOrigin {
    pub source: String,
    pub column: String,
    pub dtype: Dtype,
    /// The per-frame shape as logged (the column stores it flattened).
    pub shape: Vec<usize>,
}

/// What an import wrote and everything it had to decide on its own.
#[derive(Debug, Serialize)]
pub struct Imported {
    pub written: Written,
    pub format: String,
    /// Steps (transitions) per episode.
    pub steps: Vec<usize>,
    pub terminated: usize,
    pub truncated: usize,
    pub columns: Vec<ColumnOrigin>,
    pub fps: u32,
    pub fps_from: String,
    /// Whether each episode ends with an extra `final_observation` frame.
    pub final_observation: bool,
    pub notes: Vec<String>,
}

/// How the frame rate is chosen: given, or the median step of a time array, or a default.
pub fn frame_rate(given: Option<u32>, first: &EpisodeLog) -> (u32, String) {
    if let Some(fps) = given {
        return (fps, "given".into());
    }
    for (column, (source, a)) in &first.columns {
        let leaf = column.rsplit('.').next().unwrap_or(column);
        if !["time", "sim_time", "timestamp", "t"].contains(&leaf) || a.width() != 1 || a.rows < 2 {
            continue;
        }
        let v = a.values.as_f64();
        let mut d: Vec<f64> = v.windows(2).map(|w| w[1] - w[0]).collect();
        d.sort_by(f64::total_cmp);
        let dt = d[d.len() / 2];
        if dt > 0.0 && dt.is_finite() {
            return (
                (1.0 / dt).round().max(1.0) as u32,
                format!("the median step of `{source}` ({dt} s)"),
            );
        }
    }
    (100, "no time array and no --fps: the default 100 fps".into())
}

/// Everything about a log besides its episodes, for [`write`].
pub struct LogSource<'a> {
    pub path: &'a Path,
    pub format: &'a str,
    pub task: &'a str,
    pub fps: Option<u32>,
    /// Recorded in meta/taxel.json under `source` beside the column origins.
    pub provenance: serde_json::Value,
    pub notes: Vec<String>,
}

/// Writes episodes as a dataset. Frames are the observation rows: with one row more than the
/// steps, the last frame is the final observation (`final_observation` true, action and reward
/// zero). An episode whose last step is neither terminal nor truncated (no termination arrays, or
/// a log that just stops) is truncated there.
pub fn write(
    out: &Path,
    src: LogSource<'_>,
    episodes: impl IntoIterator<Item = Result<EpisodeLog, Error>>,
) -> Result<Imported, Error> {
    let mut episodes = episodes.into_iter();
    let first = episodes
        .next()
        .ok_or_else(|| Error::array(src.path, "episodes", "the log holds no episode"))??;
    let layout: Vec<(String, String, Dtype, Vec<usize>)> = first
        .columns
        .iter()
        .map(|(c, (s, a))| (c.clone(), s.clone(), a.values.dtype(), a.shape.clone()))
        .collect();
    let observation = layout.iter().find(|l| l.0.starts_with("observation")).map(|l| l.0.clone());
    let observation = observation
        .ok_or_else(|| Error::array(src.path, "observations", "no observation array in the log"))?;
    let steps_of =
        |ep: &EpisodeLog| ep.columns.iter().find(|(c, _)| is_per_step(c)).map(|(_, (_, a))| a.rows);
    let first_steps = steps_of(&first).unwrap_or(first.columns[&observation].1.rows);
    let final_observation = first.columns[&observation].1.rows == first_steps + 1;
    let (fps, fps_from) = frame_rate(src.fps, &first);
    let mut notes = src.notes;
    let has = |c: &str| layout.iter().any(|l| l.0 == c);
    if !has(DONE) && !has(TRUNCATED) {
        notes.push(
            "no termination arrays: every episode is truncated at its last step (a time limit)"
                .into(),
        );
    }

    let mut features = IndexMap::new();
    for (column, _, dtype, shape) in &layout {
        if column != DONE && column != TRUNCATED {
            features.insert(
                column.clone(),
                Feature::new(*dtype, vec![shape.iter().product::<usize>().max(1)]),
            );
        }
    }
    for flag in [DONE, TRUNCATED].into_iter().chain(final_observation.then_some(FINAL_OBSERVATION))
    {
        features.insert(flag.to_owned(), Feature::new(Dtype::Bool, vec![1]));
    }
    let columns: Vec<ColumnOrigin> = layout
        .iter()
        .map(|(c, s, d, shape)| ColumnOrigin {
            source: s.clone(),
            column: c.clone(),
            dtype: *d,
            shape: shape.clone(),
        })
        .collect();
    let spec =
        DatasetSpec { fps, robot_type: None, features: features.clone(), record_sources: false };
    let mut writer = DatasetWriter::create(out, spec)?;
    let (mut steps, mut terminated, mut truncated, mut unflagged) = (Vec::new(), 0, 0, 0);
    for (index, episode) in std::iter::once(Ok(first)).chain(episodes).enumerate() {
        let episode = episode?;
        let bad = |array: &str, problem: String| {
            Error::array(src.path, format!("episode {index}: {array}"), problem)
        };
        let names: Vec<&String> = episode.columns.keys().collect();
        if names != layout.iter().map(|l| &l.0).collect::<Vec<_>>() {
            return Err(bad(
                "columns",
                format!(
                    "holds {names:?}, the first episode {:?}",
                    layout.iter().map(|l| &l.0).collect::<Vec<_>>()
                ),
            ));
        }
        let n_steps = steps_of(&episode).unwrap_or(episode.columns[&observation].1.rows);
        let frames = n_steps + final_observation as usize;
        if n_steps == 0 {
            return Err(bad("steps", "the episode has no step".into()));
        }
        let mut fields = Vec::new();
        let mut arrays: Vec<ArrayRef> = Vec::new();
        let (mut done, mut trunc) = (vec![false; frames], vec![false; frames]);
        for ((column, (source, a)), (_, _, dtype, shape)) in episode.columns.iter().zip(&layout) {
            if a.values.dtype() != *dtype || &a.shape != shape {
                return Err(bad(
                    source,
                    format!(
                        "{:?} of shape {:?}, the first episode has {dtype:?} of {shape:?}",
                        a.values.dtype(),
                        a.shape
                    ),
                ));
            }
            // Infos may be logged per step or per observation; observations are one per frame.
            let rows_ok = if is_per_step(column) {
                a.rows == n_steps
            } else {
                a.rows == frames || (column.starts_with("info.") && a.rows == n_steps)
            };
            if !rows_ok {
                let want = if is_per_step(column) {
                    format!("{n_steps} (one per step)")
                } else {
                    format!("{frames} (one per frame)")
                };
                return Err(bad(
                    source,
                    format!(
                        "{} rows where {want} were expected, as the actions give {n_steps} steps",
                        a.rows
                    ),
                ));
            }
            if column == DONE || column == TRUNCATED {
                if a.width() != 1 {
                    return Err(bad(
                        source,
                        format!("shape {:?}: one flag per step was expected", a.shape),
                    ));
                }
                let flags = a.values.truthy();
                let target = if column == DONE { &mut done } else { &mut trunc };
                target[..n_steps].copy_from_slice(&flags);
                continue;
            }
            let flat = a.values.to_arrow((frames - a.rows) * a.width());
            let array =
                wrap_rows(&features[column], flat).map_err(|e| bad(source, e.to_string()))?;
            fields.push(Field::new(column, array.data_type().clone(), false));
            arrays.push(array);
        }
        // An episode always ends in one of the two ways: a log that stops without either flag
        // was cut (a time limit, the end of the run).
        if !done[n_steps - 1] && !trunc[n_steps - 1] {
            trunc[n_steps - 1] = true;
            unflagged += 1;
        }
        // A step that is both terminal and truncated ended by termination (no bootstrap).
        for t in 0..n_steps {
            trunc[t] &= !done[t];
        }
        terminated += done[..n_steps].iter().any(|&d| d) as usize;
        truncated += trunc[..n_steps].iter().any(|&d| d) as usize;
        let mut flags = vec![(DONE, done), (TRUNCATED, trunc)];
        if final_observation {
            flags.push((FINAL_OBSERVATION, (0..frames).map(|t| t == n_steps).collect()));
        }
        for (name, v) in flags {
            fields.push(Field::new(name, arrow::datatypes::DataType::Boolean, false));
            arrays.push(Arc::new(v.into_iter().map(Some).collect::<BooleanArray>()));
        }
        let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
            .map_err(|e| Error::array(src.path, format!("episode {index}"), e))?;
        writer.write_episode(&batch, FrameTasks::Same(src.task), None)?;
        steps.push(n_steps);
    }
    if unflagged > 0 && (has(DONE) || has(TRUNCATED)) {
        notes.push(format!(
            "{unflagged} episodes end with neither flag set: their last step is marked truncated"
        ));
    }
    let mut provenance = serde_json::json!({
        "path": src.path.display().to_string(),
        "format": src.format,
        "columns": &columns,
        "fps_from": &fps_from,
        "final_observation": final_observation,
        "notes": &notes,
    });
    if let (Some(p), serde_json::Value::Object(extra)) =
        (provenance.as_object_mut(), src.provenance)
    {
        p.extend(extra);
    }
    writer.set_provenance("source", provenance);
    let written = writer.finish()?;
    Ok(Imported {
        written,
        format: src.format.to_owned(),
        steps,
        terminated,
        truncated,
        columns,
        fps,
        fps_from,
        final_observation,
        notes,
    })
}
