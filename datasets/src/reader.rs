//! Opening a dataset (taxel's or LeRobot's own), validating it against its `info.json`, and
//! reading episodes and columns.

use std::fs::File;
use std::ops::Range;
use std::path::{Path, PathBuf};

use arrow::array::{Array, AsArray, RecordBatch};
use arrow::compute::concat_batches;
use arrow::datatypes::{DataType, Int64Type};
use parquet::arrow::arrow_reader::{
    ArrowReaderMetadata, ParquetRecordBatchReaderBuilder, RowSelection, RowSelector,
};
use parquet::arrow::ProjectionMask;
use serde_json::Value;

use crate::columns::{append_f32, append_f64, type_matches, ColumnPart};
use crate::error::{arrow_err, io_err, parquet_err, Error};
use crate::meta::{self, Info, ACTION, REWARD};
use crate::stats::FeatureStats;

/// One row of the episodes metadata.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Episode {
    pub index: u64,
    pub tasks: Vec<String>,
    pub length: u64,
    pub chunk: u64,
    pub file: u64,
    /// Global frame index range `[from, to)`.
    pub from: u64,
    pub to: u64,
    pub source: Option<String>,
}

/// A data file and what its footer says.
#[derive(Debug)]
pub struct DataFile {
    pub path: PathBuf,
    pub chunk: u64,
    pub file: u64,
    /// Global index of its first frame.
    pub first_index: u64,
    pub rows: u64,
    metadata: ArrowReaderMetadata,
}

/// Row-major values of one or more columns, `width` per frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Matrix {
    pub data: Vec<f32>,
    pub rows: usize,
    pub width: usize,
}

impl Matrix {
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.width..(i + 1) * self.width]
    }
}

#[derive(Debug)]
pub struct Dataset {
    pub root: PathBuf,
    pub info: Info,
    pub tasks: Vec<String>,
    pub episodes: Vec<Episode>,
    pub files: Vec<DataFile>,
}

impl Dataset {
    /// Opens and validates a dataset: metadata against data files (schemas, row counts),
    /// contiguous indices, episode bounds, and finite actions and rewards.
    pub fn open(root: &Path) -> Result<Self, Error> {
        let info = Info::read(root)?;
        let tasks = read_tasks(&root.join("meta/tasks.parquet"))?;
        let episodes = read_episodes(root)?;
        let ds = Self {
            root: root.to_owned(),
            files: open_data_files(root, &episodes)?,
            info,
            tasks,
            episodes,
        };
        ds.validate()?;
        Ok(ds)
    }

    fn info_path(&self) -> PathBuf {
        self.root.join("meta/info.json")
    }

    fn validate(&self) -> Result<(), Error> {
        let info_path = self.info_path();
        let eps_path = self.root.join(meta::EPISODES_PATH);
        if self.info.total_episodes != self.episodes.len() as u64 {
            return Err(Error::invalid(
                &info_path,
                format!(
                    "total_episodes is {} but meta/episodes lists {} episodes",
                    self.info.total_episodes,
                    self.episodes.len()
                ),
            ));
        }
        if self.info.total_tasks != self.tasks.len() as u64 {
            return Err(Error::invalid(
                &info_path,
                format!(
                    "total_tasks is {} but meta/tasks.parquet has {} tasks",
                    self.info.total_tasks,
                    self.tasks.len()
                ),
            ));
        }
        let mut expected_from = 0;
        for (i, ep) in self.episodes.iter().enumerate() {
            if ep.index != i as u64
                || ep.from != expected_from
                || ep.to < ep.from
                || ep.to - ep.from != ep.length
            {
                return Err(Error::invalid(&eps_path, format!(
                    "episode row {i} (episode_index {}, frames {}..{}, length {}) does not follow the previous episode ending at frame {expected_from}",
                    ep.index, ep.from, ep.to, ep.length
                )));
            }
            expected_from = ep.to;
        }
        let frames: u64 = self.files.iter().map(|f| f.rows).sum();
        if frames != self.info.total_frames || expected_from != frames {
            return Err(Error::invalid(&info_path, format!(
                "total_frames is {} but the data files hold {frames} rows and the episodes {expected_from} frames",
                self.info.total_frames
            )));
        }
        for file in &self.files {
            self.validate_file(file)?;
        }
        Ok(())
    }

    /// Checks one data file: its columns against the features, then index, episode_index and
    /// frame_index row by row, task_index in range, and finite actions and rewards.
    fn validate_file(&self, file: &DataFile) -> Result<(), Error> {
        let schema = file.metadata.schema();
        for (name, feature) in self.info.data_columns() {
            match schema.field_with_name(name) {
                Err(_) => {
                    return Err(Error::invalid(
                        &file.path,
                        format!(
                            "missing column {name} (a {:?} feature of info.json)",
                            feature.dtype
                        ),
                    ))
                }
                Ok(field) if !type_matches(feature, field.data_type()) => {
                    return Err(Error::invalid(
                        &file.path,
                        format!(
                            "column {name} has type {}, but info.json declares {:?} {:?}",
                            field.data_type(),
                            feature.dtype,
                            feature.shape
                        ),
                    ));
                }
                Ok(_) => {}
            }
        }
        if let Some(extra) =
            schema.fields().iter().find(|f| !self.info.features.contains_key(f.name()))
        {
            return Err(Error::invalid(
                &file.path,
                format!("column {} is not a feature of info.json", extra.name()),
            ));
        }
        let episodes: Vec<&Episode> =
            self.episodes.iter().filter(|e| e.chunk == file.chunk && e.file == file.file).collect();
        let mut ep_iter = episodes.iter().peekable();
        let mut row = 0u64;
        for batch in
            self.read_file(file, &["index", "episode_index", "frame_index", "task_index"], None)?
        {
            let batch = batch?;
            let col = |i: usize| batch.column(i).as_primitive::<Int64Type>().clone();
            let (index, episode, frame, task) = (col(0), col(1), col(2), col(3));
            for r in 0..batch.num_rows() {
                let global = file.first_index + row;
                while ep_iter.peek().is_some_and(|e| global >= e.to) {
                    ep_iter.next();
                }
                let ep = ep_iter.peek().ok_or_else(|| {
                    Error::invalid(
                        &file.path,
                        format!("row {row}: beyond the last episode of this file"),
                    )
                })?;
                let at = |what: String| Error::invalid(&file.path, format!("row {row}: {what}"));
                if index.value(r) as u64 != global {
                    return Err(at(format!(
                        "index is {}, expected {global} (indices must be contiguous)",
                        index.value(r)
                    )));
                }
                if episode.value(r) as u64 != ep.index {
                    let how = if (episode.value(r) as u64) < ep.index {
                        " (episode_index goes backwards)"
                    } else {
                        ""
                    };
                    return Err(at(format!(
                        "episode_index is {}, expected {} from the episodes metadata{how}",
                        episode.value(r),
                        ep.index
                    )));
                }
                if frame.value(r) as u64 != global - ep.from {
                    return Err(at(format!(
                        "frame_index is {}, expected {}",
                        frame.value(r),
                        global - ep.from
                    )));
                }
                if task.value(r) < 0 || task.value(r) as usize >= self.tasks.len() {
                    return Err(at(format!(
                        "task_index {} is not in meta/tasks.parquet",
                        task.value(r)
                    )));
                }
                row += 1;
            }
        }
        for name in [ACTION, REWARD] {
            let Some(feature) = self.info.feature(name) else { continue };
            let mut row = 0u64;
            let mut values = Vec::new();
            for batch in self.read_file(file, &[name], None)? {
                let batch = batch?;
                values.clear();
                append_f64(batch.column(0).as_ref(), feature.width(), &mut values)
                    .map_err(|e| Error::invalid(&file.path, format!("column {name}: {e}")))?;
                if let Some(pos) = values.iter().position(|v| !v.is_finite()) {
                    return Err(Error::invalid(
                        &file.path,
                        format!(
                            "row {}: column {name} is {} (actions and rewards must be finite)",
                            row + (pos / feature.width()) as u64,
                            values[pos]
                        ),
                    ));
                }
                row += batch.num_rows() as u64;
            }
        }
        Ok(())
    }

    /// Batches of `columns` of one file, optionally limited to a row range within the file.
    pub fn read_file(
        &self,
        file: &DataFile,
        columns: &[&str],
        rows: Option<(usize, usize)>,
    ) -> Result<impl Iterator<Item = Result<RecordBatch, Error>> + '_, Error> {
        let schema = file.metadata.schema();
        let mut indices = Vec::with_capacity(columns.len());
        for c in columns {
            indices.push(schema.index_of(c).map_err(|_| Error::NoSuchColumn {
                dataset: file.path.clone(),
                column: (*c).to_owned(),
                columns: schema.fields().iter().map(|f| f.name().clone()).collect(),
            })?);
        }
        let f = File::open(&file.path).map_err(|e| io_err(&file.path, e))?;
        let builder = ParquetRecordBatchReaderBuilder::new_with_metadata(f, file.metadata.clone());
        let mask = ProjectionMask::roots(builder.parquet_schema(), indices.iter().copied());
        let mut builder = builder.with_projection(mask).with_batch_size(8192);
        if let Some((start, end)) = rows {
            builder = builder.with_row_selection(RowSelection::from(vec![
                RowSelector::skip(start),
                RowSelector::select(end - start),
            ]));
        }
        let reader = builder.build().map_err(|e| parquet_err(&file.path, e))?;
        // The projection keeps file order; put columns back in the order asked for.
        let mut order: Vec<usize> = (0..indices.len()).collect();
        order.sort_by_key(|&i| indices[i]);
        let mut position = vec![0; indices.len()];
        for (p, &i) in order.iter().enumerate() {
            position[i] = p;
        }
        let path = file.path.clone();
        Ok(reader.map(move |b| {
            let b = b.map_err(|e| arrow_err(&path, e))?;
            b.project(&position).map_err(|e| arrow_err(&path, e))
        }))
    }

    /// All frames of one episode (all columns, or the ones named).
    pub fn read_episode(
        &self,
        episode: u64,
        columns: Option<&[&str]>,
    ) -> Result<RecordBatch, Error> {
        let ep = self.episodes.get(episode as usize).ok_or_else(|| Error::NoEpisode {
            dataset: self.root.clone(),
            episode,
            episodes: self.episodes.len(),
        })?;
        let file = self
            .files
            .iter()
            .find(|f| f.chunk == ep.chunk && f.file == ep.file)
            .expect("validated at open");
        let all: Vec<&str>;
        let columns = match columns {
            Some(c) => c,
            None => {
                all = self.info.data_columns().map(|(n, _)| n.as_str()).collect();
                &all
            }
        };
        let start = (ep.from - file.first_index) as usize;
        let batches = self
            .read_file(file, columns, Some((start, start + ep.length as usize)))?
            .collect::<Result<Vec<_>, _>>()?;
        let schema = match batches.first() {
            Some(b) => b.schema(),
            None => {
                return Err(Error::invalid(&file.path, format!("episode {episode} has no rows")))
            }
        };
        concat_batches(&schema, &batches).map_err(|e| arrow_err(&file.path, e))
    }

    /// Loads numeric columns side by side into one contiguous f32 matrix (in frame order).
    /// Columns or parts of them (`observation.state[0:14]`, see [`Dataset::column_part`]) side
    /// by side, as f32 rows.
    pub fn load_f32(&self, columns: &[&str]) -> Result<Matrix, Error> {
        let parts: Vec<(&str, Range<usize>)> =
            columns.iter().map(|c| self.column_part(c)).collect::<Result<_, _>>()?;
        let mut bases: Vec<&str> = Vec::new();
        for (base, _) in &parts {
            if !bases.contains(base) {
                bases.push(base);
            }
        }
        let widths: Vec<usize> = bases
            .iter()
            .map(|c| match self.info.feature(c) {
                Some(f) if f.dtype.is_numeric() => Ok(f.width()),
                Some(f) => Err(Error::NotNumeric {
                    dataset: self.root.clone(),
                    column: (*c).to_owned(),
                    dtype: f.dtype,
                }),
                None => Err(self.no_such_column(c)),
            })
            .collect::<Result<_, _>>()?;
        let picks: Vec<(usize, Range<usize>)> = parts
            .iter()
            .map(|(base, range)| {
                (bases.iter().position(|b| b == base).expect("listed above"), range.clone())
            })
            .collect();
        let width: usize = picks.iter().map(|(_, r)| r.len()).sum();
        let rows = self.info.total_frames as usize;
        let mut data = Vec::with_capacity(rows * width);
        let mut values: Vec<Vec<f32>> = vec![Vec::new(); bases.len()];
        for file in &self.files {
            for batch in self.read_file(file, &bases, None)? {
                let batch = batch?;
                for (i, w) in widths.iter().enumerate() {
                    values[i].clear();
                    append_f32(batch.column(i).as_ref(), *w, &mut values[i]).map_err(|e| {
                        Error::invalid(&file.path, format!("column {}: {e}", bases[i]))
                    })?;
                }
                for r in 0..batch.num_rows() {
                    for (i, range) in &picks {
                        let w = widths[*i];
                        data.extend_from_slice(&values[*i][r * w..(r + 1) * w][range.clone()]);
                    }
                }
            }
        }
        Ok(Matrix { data, rows, width })
    }

    /// A column, or a part of one ([`ColumnPart`]: `name[i]`, `name[start:end]`) — for a learner
    /// whose state is some of a column's values (seed 004's policy sees the hand, not the ball).
    /// Returns the column and the value range; a name that is a column is the whole of it.
    pub fn column_part<'a>(&self, name: &'a str) -> Result<(&'a str, Range<usize>), Error> {
        if let Some(f) = self.info.feature(name) {
            return Ok((name, 0..f.width()));
        }
        let part = ColumnPart::parse(name).ok_or_else(|| self.no_such_column(name))?;
        let width =
            self.info.feature(part.column).ok_or_else(|| self.no_such_column(part.column))?.width();
        let range = part.values(width).ok_or_else(|| Error::ColumnPart {
            dataset: self.root.clone(),
            part: name.to_owned(),
            column: part.column.to_owned(),
            width,
        })?;
        Ok((part.column, range))
    }

    pub fn no_such_column(&self, name: &str) -> Error {
        Error::NoSuchColumn {
            dataset: self.root.clone(),
            column: name.to_owned(),
            columns: self.info.features.keys().cloned().collect(),
        }
    }

    /// `meta/stats.json`, per feature.
    pub fn stats(&self) -> Result<Vec<(String, FeatureStats)>, Error> {
        let path = self.root.join("meta/stats.json");
        let text = std::fs::read_to_string(&path).map_err(|e| io_err(&path, e))?;
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| Error::Json { path: path.clone(), source: e })?;
        let map =
            v.as_object().ok_or_else(|| Error::invalid(&path, "expected an object of features"))?;
        // In info.json's feature order, which is the order a user expects to read them in.
        Ok(self
            .info
            .features
            .keys()
            .filter_map(|name| Some((name.clone(), FeatureStats::from_json(map.get(name)?)?)))
            .collect())
    }

    /// Statistics computed again from the data (what the writer computed while writing).
    pub fn recompute_stats(&self) -> Result<crate::stats::DatasetStats, Error> {
        let mut stats = crate::stats::DatasetStats::new(&self.info);
        for ep in &self.episodes {
            stats.push_episode(&self.read_episode(ep.index, None)?, &self.root)?;
        }
        Ok(stats)
    }

    /// Replaces `meta/stats.json` with `stats` (staged, then renamed into place).
    pub fn save_stats(&self, stats: &crate::stats::DatasetStats) -> Result<(), Error> {
        let text = serde_json::to_string_pretty(&stats.to_json()).expect("JSON serialises") + "\n";
        Ok(taxel_storage::write_file(&self.root.join("meta/stats.json"), text.as_bytes())?)
    }

    /// `meta/taxel.json`, when the dataset was written by taxel.
    pub fn provenance(&self) -> Option<Value> {
        let text = std::fs::read_to_string(self.root.join("meta/taxel.json")).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Bytes on disk under the dataset root.
    pub fn size_bytes(&self) -> u64 {
        fn walk(p: &Path) -> u64 {
            std::fs::read_dir(p).map_or(0, |rd| {
                rd.flatten()
                    .map(|e| match e.file_type() {
                        Ok(t) if t.is_dir() => walk(&e.path()),
                        _ => e.metadata().map_or(0, |m| m.len()),
                    })
                    .sum()
            })
        }
        walk(&self.root)
    }
}

fn read_parquet(path: &Path) -> Result<Vec<RecordBatch>, Error> {
    let f = File::open(path).map_err(|e| io_err(path, e))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(f)
        .map_err(|e| parquet_err(path, e))?
        .build()
        .map_err(|e| parquet_err(path, e))?;
    reader.map(|b| b.map_err(|e| arrow_err(path, e))).collect()
}

fn read_tasks(path: &Path) -> Result<Vec<String>, Error> {
    let mut tasks: Vec<(i64, String)> = Vec::new();
    for batch in read_parquet(path)? {
        let col = |name: &str| {
            batch
                .column_by_name(name)
                .ok_or_else(|| Error::invalid(path, format!("missing column {name}")))
        };
        let index = col("task_index")?;
        let task = col("task").or_else(|_| col("__index_level_0__"))?;
        let index = index
            .as_primitive_opt::<Int64Type>()
            .ok_or_else(|| Error::invalid(path, "task_index is not int64"))?;
        let task = arrow::compute::cast(task, &DataType::Utf8).map_err(|e| arrow_err(path, e))?;
        for (i, t) in index.iter().zip(task.as_string::<i32>().iter()) {
            let (Some(i), Some(t)) = (i, t) else { return Err(Error::invalid(path, "null task")) };
            tasks.push((i, t.to_owned()));
        }
    }
    tasks.sort_by_key(|(i, _)| *i);
    for (pos, (i, _)) in tasks.iter().enumerate() {
        if *i != pos as i64 {
            return Err(Error::invalid(
                path,
                format!(
                    "task_index values are not 0..{}: found {i} at position {pos}",
                    tasks.len()
                ),
            ));
        }
    }
    Ok(tasks.into_iter().map(|(_, t)| t).collect())
}

/// Every `meta/episodes/chunk-*/file-*.parquet`, in order.
fn read_episodes(root: &Path) -> Result<Vec<Episode>, Error> {
    let dir = root.join("meta/episodes");
    let mut files = Vec::new();
    for chunk in sorted_entries(&dir)? {
        for file in sorted_entries(&chunk)? {
            if file.extension().is_some_and(|e| e == "parquet") {
                files.push(file);
            }
        }
    }
    let mut out = Vec::new();
    for path in files {
        for batch in read_parquet(&path)? {
            let int = |name: &str| -> Result<Vec<u64>, Error> {
                let c = batch
                    .column_by_name(name)
                    .ok_or_else(|| Error::invalid(&path, format!("missing column {name}")))?;
                let c = c
                    .as_primitive_opt::<Int64Type>()
                    .ok_or_else(|| Error::invalid(&path, format!("column {name} is not int64")))?;
                Ok(c.iter().map(|v| v.unwrap_or(-1) as u64).collect())
            };
            let (index, length, chunk, file, from, to) = (
                int("episode_index")?,
                int("length")?,
                int("data/chunk_index")?,
                int("data/file_index")?,
                int("dataset_from_index")?,
                int("dataset_to_index")?,
            );
            let tasks = batch
                .column_by_name("tasks")
                .ok_or_else(|| Error::invalid(&path, "missing column tasks"))?;
            let tasks = tasks
                .as_list_opt::<i32>()
                .ok_or_else(|| Error::invalid(&path, "column tasks is not a list of strings"))?;
            let source =
                batch.column_by_name("source").and_then(|c| c.as_string_opt::<i32>().cloned());
            for r in 0..batch.num_rows() {
                let t = tasks.value(r);
                let t = t.as_string_opt::<i32>().ok_or_else(|| {
                    Error::invalid(&path, "column tasks is not a list of strings")
                })?;
                out.push(Episode {
                    index: index[r],
                    tasks: t.iter().flatten().map(str::to_owned).collect(),
                    length: length[r],
                    chunk: chunk[r],
                    file: file[r],
                    from: from[r],
                    to: to[r],
                    source: source
                        .as_ref()
                        .and_then(|s| s.is_valid(r).then(|| s.value(r).to_owned())),
                });
            }
        }
    }
    Ok(out)
}

fn sorted_entries(dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let mut v: Vec<PathBuf> =
        std::fs::read_dir(dir).map_err(|e| io_err(dir, e))?.flatten().map(|e| e.path()).collect();
    v.sort();
    Ok(v)
}

/// Opens the footer of every data file the episodes refer to, in (chunk, file) order.
fn open_data_files(root: &Path, episodes: &[Episode]) -> Result<Vec<DataFile>, Error> {
    let mut keys: Vec<(u64, u64)> = episodes.iter().map(|e| (e.chunk, e.file)).collect();
    keys.dedup();
    let mut files = Vec::new();
    let mut first_index = 0;
    for (chunk, file) in keys {
        let rel = meta::data_file_path(chunk, file);
        let path = root.join(&rel);
        if files.iter().any(|f: &DataFile| f.chunk == chunk && f.file == file) {
            return Err(Error::invalid(
                &root.join(meta::EPISODES_PATH),
                format!("episodes of {} are not contiguous", rel.display()),
            ));
        }
        let f = File::open(&path).map_err(|e| io_err(&path, e))?;
        let metadata =
            ArrowReaderMetadata::load(&f, Default::default()).map_err(|e| parquet_err(&path, e))?;
        let rows = metadata.metadata().file_metadata().num_rows() as u64;
        files.push(DataFile { path, chunk, file, first_index, rows, metadata });
        first_index += rows;
    }
    Ok(files)
}
