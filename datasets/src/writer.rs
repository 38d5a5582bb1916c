//! Streaming dataset writer: one episode at a time, stats on the fly, everything written under a
//! temporary directory that is renamed into place only by [`DatasetWriter::finish`].

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{
    Array, ArrayRef, Float32Array, Float64Builder, Int64Array, Int64Builder, ListBuilder,
    RecordBatch, StringArray, StringBuilder,
};
use arrow::compute::cast;
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use indexmap::IndexMap;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use serde_json::{json, Value};

use crate::columns::{append_f64, arrow_type, type_matches, ColumnError};
use crate::error::{arrow_err, io_err, parquet_err, EpisodeError, Error};
use crate::meta::{self, default_features, Dtype, Feature, Info, ACTION, DEFAULT_COLUMNS, REWARD};
use crate::stats::{stats_width, DatasetStats, FeatureStats, QUANTILES};
use taxel_storage::{Existing, Staged};

/// What a new dataset holds: its rate and its features (LeRobot's bookkeeping columns are added).
#[derive(Clone, Debug)]
pub struct DatasetSpec {
    pub fps: u32,
    pub robot_type: Option<String>,
    pub features: IndexMap<String, Feature>,
    /// Adds a `source` column to the episodes metadata (which input each episode came from).
    pub record_sources: bool,
}

/// The tasks of an episode's frames: one for all of them, or one per frame.
pub enum FrameTasks<'a> {
    Same(&'a str),
    PerFrame(Vec<&'a str>),
}

/// What [`DatasetWriter::finish`] wrote.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Written {
    pub path: PathBuf,
    pub episodes: u64,
    pub frames: u64,
    pub tasks: u64,
}

impl std::fmt::Display for Written {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {} episodes, {} frames", self.path.display(), self.episodes, self.frames)
    }
}

struct OpenDataFile {
    writer: ArrowWriter<File>,
    chunk: u64,
    file: u64,
}

pub struct DatasetWriter {
    staged: Staged,
    /// The staged directory (`staged.path()`), where every file is written.
    tmp: PathBuf,
    info: Info,
    data_schema: SchemaRef,
    data: Option<OpenDataFile>,
    next_file: (u64, u64),
    file_size_limit: u64,
    tasks: IndexMap<String, i64>,
    stats: DatasetStats,
    episodes: EpisodeMetaWriter,
    provenance: serde_json::Map<String, Value>,
}

impl DatasetWriter {
    /// Starts a dataset that will appear at `out` when finished. `out` must not exist.
    pub fn create(out: &Path, spec: DatasetSpec) -> Result<Self, Error> {
        let mut features = IndexMap::new();
        for (name, f) in &spec.features {
            if DEFAULT_COLUMNS.contains(&name.as_str()) {
                continue;
            }
            arrow_type(f).map_err(|problem| Error::Feature { name: name.clone(), problem })?;
            features.insert(name.clone(), f.clone());
        }
        features.extend(default_features());
        let info = Info {
            codebase_version: meta::CODEBASE_VERSION.to_owned(),
            robot_type: spec.robot_type.clone(),
            total_episodes: 0,
            total_frames: 0,
            total_tasks: 0,
            chunks_size: meta::CHUNKS_SIZE,
            data_files_size_in_mb: meta::DATA_FILES_SIZE_IN_MB,
            video_files_size_in_mb: 200,
            fps: spec.fps,
            splits: IndexMap::new(),
            data_path: meta::DATA_PATH.to_owned(),
            video_path: None,
            features,
        };
        let staged = Staged::dir(out, Existing::Refuse)?;
        let tmp = staged.path().to_owned();
        for sub in ["meta/episodes/chunk-000", "data"] {
            let d = tmp.join(sub);
            std::fs::create_dir_all(&d).map_err(|e| io_err(&d, e))?;
        }
        let data_schema = data_schema(&info);
        let stats = DatasetStats::new(&info);
        let episodes =
            EpisodeMetaWriter::create(&tmp.join(meta::EPISODES_PATH), &info, spec.record_sources)?;
        Ok(Self {
            staged,
            tmp,
            info,
            data_schema,
            data: None,
            next_file: (0, 0),
            file_size_limit: meta::DATA_FILES_SIZE_IN_MB * 1024 * 1024,
            tasks: IndexMap::new(),
            stats,
            episodes,
            provenance: serde_json::Map::new(),
        })
    }

    pub fn info(&self) -> &Info {
        &self.info
    }

    /// Starts a new data file once the current one holds `bytes` (LeRobot's `data_files_size_in_mb`,
    /// 100 MB by default; `info.json` keeps the default value).
    pub fn set_file_size_limit(&mut self, bytes: u64) {
        self.file_size_limit = bytes;
    }

    /// Records `value` under `key` in `meta/taxel.json`.
    pub fn set_provenance(&mut self, key: &str, value: Value) {
        self.provenance.insert(key.to_owned(), value);
    }

    /// Appends one episode. `frames` holds the features (any order; LeRobot's bookkeeping columns,
    /// if present, are recomputed). Actions and rewards must be finite.
    pub fn write_episode(
        &mut self,
        frames: &RecordBatch,
        tasks: FrameTasks<'_>,
        source: Option<&str>,
    ) -> Result<(), Error> {
        let n = frames.num_rows();
        let episode_index = self.info.total_episodes;
        let first_index = self.info.total_frames;
        let dataset = self.staged.target().to_owned();
        let refuse =
            |problem| Error::Episode { dataset: dataset.clone(), episode: episode_index, problem };
        if n == 0 {
            return Err(refuse(EpisodeError::Empty));
        }
        let mut columns: Vec<ArrayRef> = Vec::with_capacity(self.data_schema.fields().len());
        for (name, feature) in self.info.user_features() {
            let Some(col) = frames.column_by_name(&name) else {
                return Err(refuse(EpisodeError::MissingColumn { column: name }));
            };
            let column_problem =
                |problem| refuse(EpisodeError::Column { column: name.clone(), problem });
            if !type_matches(&feature, col.data_type()) {
                return Err(column_problem(ColumnError::Type {
                    found: col.data_type().clone(),
                    dtype: feature.dtype,
                    shape: feature.shape.clone(),
                }));
            }
            let target = self
                .data_schema
                .field_with_name(&name)
                .expect("schema has every feature")
                .data_type();
            let col = if col.data_type() == target {
                col.clone()
            } else {
                cast(col, target).map_err(|e| column_problem(e.into()))?
            };
            if name == ACTION || name == REWARD {
                check_finite(&feature, col.as_ref(), first_index).map_err(column_problem)?;
            }
            columns.push(col);
        }
        for field in frames.schema().fields() {
            let known = self.info.features.contains_key(field.name());
            if !known {
                return Err(refuse(EpisodeError::UnknownColumn { column: field.name().clone() }));
            }
        }
        let task_per_frame: Vec<&str> = match &tasks {
            FrameTasks::Same(t) => vec![t; n],
            FrameTasks::PerFrame(v) if v.len() == n => v.clone(),
            FrameTasks::PerFrame(v) => {
                return Err(refuse(EpisodeError::TaskCount { tasks: v.len(), frames: n }))
            }
        };
        let mut episode_tasks: Vec<String> = Vec::new();
        let task_index: Vec<i64> = task_per_frame
            .iter()
            .map(|t| {
                let next = self.tasks.len() as i64;
                if !episode_tasks.iter().any(|e| e == t) {
                    episode_tasks.push((*t).to_owned());
                }
                *self.tasks.entry((*t).to_owned()).or_insert(next)
            })
            .collect();
        let fps = self.info.fps as f32;
        columns.push(Arc::new(Float32Array::from_iter_values((0..n).map(|i| i as f32 / fps))));
        columns.push(Arc::new(Int64Array::from_iter_values(0..n as i64)));
        columns.push(Arc::new(Int64Array::from_iter_values(std::iter::repeat_n(
            episode_index as i64,
            n,
        ))));
        columns.push(Arc::new(Int64Array::from_iter_values(
            first_index as i64..(first_index as i64 + n as i64),
        )));
        columns.push(Arc::new(Int64Array::from(task_index)));
        let batch = RecordBatch::try_new(self.data_schema.clone(), columns)
            .map_err(|e| arrow_err(&self.tmp, e))?;

        let episode_stats = self.stats.push_episode(&batch, self.staged.target())?;
        let (chunk, file) = self.write_frames(&batch)?;
        self.episodes.push(EpisodeRow {
            episode_index,
            tasks: episode_tasks,
            length: n as u64,
            chunk,
            file,
            from: first_index,
            to: first_index + n as u64,
            stats: episode_stats,
            source: source.map(str::to_owned),
        })?;
        self.info.total_episodes += 1;
        self.info.total_frames += n as u64;
        Ok(())
    }

    /// Writes the episode as its own row group, starting a new file past the size limit.
    fn write_frames(&mut self, batch: &RecordBatch) -> Result<(u64, u64), Error> {
        let full = self
            .data
            .as_ref()
            .is_some_and(|d| d.writer.bytes_written() as u64 >= self.file_size_limit);
        if full {
            self.close_data_file()?;
        }
        if self.data.is_none() {
            let (chunk, file) = self.next_file;
            let rel = meta::data_file_path(chunk, file);
            let path = self.tmp.join(&rel);
            std::fs::create_dir_all(path.parent().expect("data file has a folder"))
                .map_err(|e| io_err(&path, e))?;
            let f = File::create(&path).map_err(|e| io_err(&path, e))?;
            let writer =
                ArrowWriter::try_new(f, self.data_schema.clone(), Some(writer_properties()))
                    .map_err(|e| parquet_err(&path, e))?;
            self.data = Some(OpenDataFile { writer, chunk, file });
            self.next_file =
                if file + 1 >= meta::CHUNKS_SIZE { (chunk + 1, 0) } else { (chunk, file + 1) };
        }
        let data = self.data.as_mut().expect("data file is open");
        let err = |e| parquet_err(&self.tmp, e);
        data.writer.write(batch).map_err(err)?;
        data.writer.flush().map_err(err)?;
        Ok((data.chunk, data.file))
    }

    fn close_data_file(&mut self) -> Result<(), Error> {
        if let Some(d) = self.data.take() {
            d.writer.close().map_err(|e| parquet_err(&self.tmp, e))?;
        }
        Ok(())
    }

    /// Closes every file, writes the metadata and renames the dataset into place.
    pub fn finish(mut self) -> Result<Written, Error> {
        self.close_data_file()?;
        self.episodes.close()?;
        self.info.total_tasks = self.tasks.len() as u64;
        self.info.splits.insert("train".into(), format!("0:{}", self.info.total_episodes));
        write_tasks(&self.tmp.join("meta/tasks.parquet"), &self.tasks)?;
        write_json(&self.tmp.join("meta/stats.json"), &self.stats.to_json())?;
        write_json(
            &self.tmp.join("meta/info.json"),
            &serde_json::to_value(&self.info).expect("info serialises"),
        )?;
        let mut taxel = serde_json::Map::new();
        taxel.insert("taxel_version".into(), json!(env!("CARGO_PKG_VERSION")));
        taxel.extend(std::mem::take(&mut self.provenance));
        write_json(&self.tmp.join("meta/taxel.json"), &Value::Object(taxel))?;
        let Self { staged, info, .. } = self;
        let path = staged.commit()?;
        Ok(Written {
            path,
            episodes: info.total_episodes,
            frames: info.total_frames,
            tasks: info.total_tasks,
        })
    }
}

fn writer_properties() -> WriterProperties {
    WriterProperties::builder().set_compression(Compression::SNAPPY).build()
}

/// The data file schema, with the `huggingface` metadata LeRobot's loader reads.
fn data_schema(info: &Info) -> SchemaRef {
    let fields: Vec<Field> = info
        .data_columns()
        .map(|(n, f)| Field::new(n, arrow_type(f).expect("checked at create"), true))
        .collect();
    let hf: serde_json::Map<String, Value> =
        info.data_columns().map(|(n, f)| (n.clone(), hf_feature(f))).collect();
    let metadata =
        HashMap::from([("huggingface".to_owned(), json!({"info": {"features": hf}}).to_string())]);
    Arc::new(Schema::new_with_metadata(fields, metadata))
}

/// The Hugging Face `datasets` feature description of a column.
fn hf_feature(f: &Feature) -> Value {
    let dtype = match f.dtype {
        Dtype::Float32 => "float32",
        Dtype::Float64 => "float64",
        Dtype::Int64 => "int64",
        Dtype::Int32 => "int32",
        Dtype::Bool => "bool",
        Dtype::String => "string",
        Dtype::Image | Dtype::Video => return json!({"_type": "Image"}),
    };
    let value = json!({"dtype": dtype, "_type": "Value"});
    if f.shape == [1] {
        value
    } else {
        json!({"feature": value, "length": f.width(), "_type": "List"})
    }
}

fn check_finite(feature: &Feature, col: &dyn Array, first_index: u64) -> Result<(), ColumnError> {
    let mut values = Vec::new();
    append_f64(col, feature.width(), &mut values)?;
    if let Some(pos) = values.iter().position(|v| !v.is_finite()) {
        let frame = pos / feature.width();
        return Err(ColumnError::NonFinite {
            value: values[pos],
            frame,
            index: first_index + frame as u64,
        });
    }
    Ok(())
}

pub(crate) fn write_json(path: &Path, value: &Value) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(value).expect("JSON serialises");
    std::fs::write(path, text + "\n").map_err(|e| io_err(path, e))
}

/// `meta/tasks.parquet` as pandas writes it: the task string is the frame's index.
fn write_tasks(path: &Path, tasks: &IndexMap<String, i64>) -> Result<(), Error> {
    let pandas = json!({
        "index_columns": ["task"],
        "column_indexes": [{"name": null, "field_name": null, "pandas_type": "unicode", "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64", "metadata": null},
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": null}
        ],
        "attributes": {},
        "creator": {"library": "taxel", "version": env!("CARGO_PKG_VERSION")},
        "pandas_version": "2.3.3"
    });
    let schema = Arc::new(Schema::new_with_metadata(
        vec![
            Field::new("task_index", DataType::Int64, true),
            Field::new("task", DataType::Utf8, true),
        ],
        HashMap::from([("pandas".to_owned(), pandas.to_string())]),
    ));
    let batch = RecordBatch::try_new(
        schema.clone(),
        vec![
            Arc::new(Int64Array::from_iter_values(tasks.values().copied())),
            Arc::new(StringArray::from_iter_values(tasks.keys())),
        ],
    )
    .map_err(|e| arrow_err(path, e))?;
    write_parquet(path, &batch)
}

pub(crate) fn write_parquet(path: &Path, batch: &RecordBatch) -> Result<(), Error> {
    let f = File::create(path).map_err(|e| io_err(path, e))?;
    let mut w = ArrowWriter::try_new(f, batch.schema(), Some(writer_properties()))
        .map_err(|e| parquet_err(path, e))?;
    w.write(batch).map_err(|e| parquet_err(path, e))?;
    w.close().map_err(|e| parquet_err(path, e))?;
    Ok(())
}

struct EpisodeRow {
    episode_index: u64,
    tasks: Vec<String>,
    length: u64,
    chunk: u64,
    file: u64,
    from: u64,
    to: u64,
    stats: Vec<(String, FeatureStats)>,
    source: Option<String>,
}

/// `meta/episodes/chunk-000/file-000.parquet`, written in batches of rows as episodes finish.
struct EpisodeMetaWriter {
    path: PathBuf,
    schema: SchemaRef,
    image_features: Vec<bool>,
    with_source: bool,
    pending: Vec<EpisodeRow>,
    writer: Option<ArrowWriter<File>>,
}

const EPISODE_ROWS_PER_BATCH: usize = 1024;

impl EpisodeMetaWriter {
    fn create(path: &Path, info: &Info, with_source: bool) -> Result<Self, Error> {
        let f64_list = || DataType::List(Arc::new(Field::new("element", DataType::Float64, true)));
        let image_list = || {
            let inner = Arc::new(Field::new("element", f64_list(), true));
            DataType::List(Arc::new(Field::new("element", DataType::List(inner), true)))
        };
        let i64_list = DataType::List(Arc::new(Field::new("element", DataType::Int64, true)));
        let mut fields = vec![
            Field::new("episode_index", DataType::Int64, true),
            Field::new(
                "tasks",
                DataType::List(Arc::new(Field::new("element", DataType::Utf8, true))),
                true,
            ),
            Field::new("length", DataType::Int64, true),
            Field::new("data/chunk_index", DataType::Int64, true),
            Field::new("data/file_index", DataType::Int64, true),
            Field::new("dataset_from_index", DataType::Int64, true),
            Field::new("dataset_to_index", DataType::Int64, true),
        ];
        let mut image_features = Vec::new();
        for (name, f) in info.data_columns().filter(|(_, f)| stats_width(f).is_some()) {
            let image = f.dtype == Dtype::Image;
            image_features.push(image);
            let values = if image { image_list() } else { f64_list() };
            for stat in ["min", "max", "mean", "std"] {
                fields.push(Field::new(format!("stats/{name}/{stat}"), values.clone(), true));
            }
            fields.push(Field::new(format!("stats/{name}/count"), i64_list.clone(), true));
            for (q, _) in QUANTILES {
                fields.push(Field::new(format!("stats/{name}/{q}"), values.clone(), true));
            }
        }
        fields.push(Field::new("meta/episodes/chunk_index", DataType::Int64, true));
        fields.push(Field::new("meta/episodes/file_index", DataType::Int64, true));
        if with_source {
            fields.push(Field::new("source", DataType::Utf8, true));
        }
        Ok(Self {
            path: path.to_owned(),
            schema: Arc::new(Schema::new(fields)),
            image_features,
            with_source,
            pending: Vec::new(),
            writer: None,
        })
    }

    fn push(&mut self, row: EpisodeRow) -> Result<(), Error> {
        self.pending.push(row);
        if self.pending.len() >= EPISODE_ROWS_PER_BATCH {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), Error> {
        let rows = std::mem::take(&mut self.pending);
        let batch = self.batch(&rows)?;
        if self.writer.is_none() {
            let f = File::create(&self.path).map_err(|e| io_err(&self.path, e))?;
            let w = ArrowWriter::try_new(f, self.schema.clone(), Some(writer_properties()))
                .map_err(|e| parquet_err(&self.path, e))?;
            self.writer = Some(w);
        }
        self.writer
            .as_mut()
            .expect("opened above")
            .write(&batch)
            .map_err(|e| parquet_err(&self.path, e))
    }

    fn close(&mut self) -> Result<(), Error> {
        if !self.pending.is_empty() || self.writer.is_none() {
            self.flush()?;
        }
        if let Some(w) = self.writer.take() {
            w.close().map_err(|e| parquet_err(&self.path, e))?;
        }
        Ok(())
    }

    fn batch(&self, rows: &[EpisodeRow]) -> Result<RecordBatch, Error> {
        let int = |f: &dyn Fn(&EpisodeRow) -> u64| -> ArrayRef {
            Arc::new(Int64Array::from_iter_values(rows.iter().map(|r| f(r) as i64)))
        };
        let mut tasks = ListBuilder::new(StringBuilder::new()).with_field(Arc::new(Field::new(
            "element",
            DataType::Utf8,
            true,
        )));
        for r in rows {
            for t in &r.tasks {
                tasks.values().append_value(t);
            }
            tasks.append(true);
        }
        let mut columns: Vec<ArrayRef> = vec![
            int(&|r| r.episode_index),
            Arc::new(tasks.finish()),
            int(&|r| r.length),
            int(&|r| r.chunk),
            int(&|r| r.file),
            int(&|r| r.from),
            int(&|r| r.to),
        ];
        for (fi, &image) in self.image_features.iter().enumerate() {
            let stat = |get: &dyn Fn(&FeatureStats) -> &Vec<f64>| {
                stats_list(rows.iter().map(|r| get(&r.stats[fi].1)), image)
            };
            columns.push(stat(&|s| &s.min));
            columns.push(stat(&|s| &s.max));
            columns.push(stat(&|s| &s.mean));
            columns.push(stat(&|s| &s.std));
            let mut count = ListBuilder::new(Int64Builder::new()).with_field(Arc::new(Field::new(
                "element",
                DataType::Int64,
                true,
            )));
            for r in rows {
                count.values().append_value(r.stats[fi].1.count as i64);
                count.append(true);
            }
            columns.push(Arc::new(count.finish()));
            for qi in 0..QUANTILES.len() {
                columns.push(stat(&|s| &s.quantiles[qi]));
            }
        }
        columns.push(int(&|_| 0));
        columns.push(int(&|_| 0));
        if self.with_source {
            columns
                .push(Arc::new(rows.iter().map(|r| r.source.as_deref()).collect::<StringArray>()));
        }
        RecordBatch::try_new(self.schema.clone(), columns).map_err(|e| arrow_err(&self.path, e))
    }
}

/// A `list<double>` column (or `list<list<list<double>>>` of shape (C, 1, 1) for images).
fn stats_list<'a>(rows: impl Iterator<Item = &'a Vec<f64>>, image: bool) -> ArrayRef {
    let field = |dt| Arc::new(Field::new("element", dt, true));
    if image {
        let l1 = DataType::List(field(DataType::Float64));
        let mut b = ListBuilder::new(
            ListBuilder::new(
                ListBuilder::new(Float64Builder::new()).with_field(field(DataType::Float64)),
            )
            .with_field(field(l1.clone())),
        )
        .with_field(field(DataType::List(field(l1))));
        for values in rows {
            for &v in values {
                b.values().values().values().append_value(v);
                b.values().values().append(true);
                b.values().append(true);
            }
            b.append(true);
        }
        Arc::new(b.finish())
    } else {
        let mut b = ListBuilder::new(Float64Builder::new()).with_field(field(DataType::Float64));
        for values in rows {
            b.values().append_slice(values);
            b.append(true);
        }
        Arc::new(b.finish())
    }
}
