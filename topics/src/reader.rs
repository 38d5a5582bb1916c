//! Reading topic tables back: an ingest output's `recording.json`, typed, and each topic's
//! Parquet file a projection of top-level columns and a batch of rows at a time, so that readers
//! (`taxel build`) hold one batch per topic, whatever the recording's length.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow::array::RecordBatch;
use arrow::datatypes::SchemaRef;
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use parquet::arrow::ProjectionMask;

use crate::error::Error;
use crate::recording::{Recording, RECORDING_JSON};

/// The topic tables of one ingest output directory.
pub struct TopicTables {
    dir: PathBuf,
    recording: Recording,
    /// Topic → its table file (the first table when a topic has several schemas).
    files: BTreeMap<String, PathBuf>,
}

impl TopicTables {
    /// Whether `dir` is an ingest output (it holds a `recording.json`).
    pub fn is_ingest_output(dir: &Path) -> bool {
        dir.join(RECORDING_JSON).is_file()
    }

    pub fn open(dir: &Path) -> Result<Self, Error> {
        let recording = Recording::read(dir)?;
        let mut files = BTreeMap::new();
        for t in &recording.tables {
            files.entry(t.topic.clone()).or_insert_with(|| dir.join(&t.file));
        }
        Ok(Self { dir: dir.to_owned(), recording, files })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn recording(&self) -> &Recording {
        &self.recording
    }

    pub fn topics(&self) -> impl Iterator<Item = &str> {
        self.files.keys().map(String::as_str)
    }

    /// The table of `topic`; an unknown topic is an error naming the nearest ones.
    pub fn table(&self, topic: &str) -> Result<TopicTable, Error> {
        let path = self.files.get(topic).ok_or_else(|| Error::NoTable {
            dir: self.dir.clone(),
            topic: topic.to_owned(),
            nearest: nearest(topic, self.topics()),
        })?;
        let f = File::open(path).map_err(|e| Error::io(path, e))?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(f)
            .map_err(|source| Error::Parquet { path: path.clone(), source })?;
        Ok(TopicTable { path: path.clone(), builder })
    }
}

/// One topic's table, before choosing what to read.
pub struct TopicTable {
    path: PathBuf,
    builder: ParquetRecordBatchReaderBuilder<File>,
}

impl TopicTable {
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn schema(&self) -> &SchemaRef {
        self.builder.schema()
    }

    /// Batches of `batch_rows` rows of the top-level `columns` (in file order); an unknown
    /// column is an error naming the nearest ones.
    pub fn read(self, columns: &[&str], batch_rows: usize) -> Result<TableBatches, Error> {
        let schema = self.builder.schema().clone();
        let mut indices = Vec::with_capacity(columns.len());
        for c in columns {
            let i = schema.index_of(c).map_err(|_| Error::NoTableColumn {
                path: self.path.clone(),
                column: (*c).to_owned(),
                nearest: nearest(c, schema.fields().iter().map(|f| f.name().as_str())),
            })?;
            if !indices.contains(&i) {
                indices.push(i);
            }
        }
        let mask = ProjectionMask::roots(self.builder.parquet_schema(), indices);
        let path = self.path;
        let reader = self
            .builder
            .with_projection(mask)
            .with_batch_size(batch_rows)
            .build()
            .map_err(|source| Error::Parquet { path: path.clone(), source })?;
        Ok(TableBatches { reader, path })
    }
}

pub struct TableBatches {
    reader: ParquetRecordBatchReader,
    path: PathBuf,
}

impl Iterator for TableBatches {
    type Item = Result<RecordBatch, Error>;

    fn next(&mut self) -> Option<Self::Item> {
        Some(
            self.reader
                .next()?
                .map_err(|source| Error::ReadTable { path: self.path.clone(), source }),
        )
    }
}

/// The names among `candidates` closest to `name` (edit distance), for errors.
pub fn nearest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut scored: Vec<(usize, &str)> =
        candidates.into_iter().map(|c| (edit_distance(name, c), c)).collect();
    scored.sort();
    scored.into_iter().take(3).map(|(_, c)| c.to_owned()).collect()
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            cur.push((prev[j] + (ca != *cb) as usize).min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_names_come_first() {
        assert_eq!(
            nearest("wrench", ["pose", "wrenhc", "header", "wrench_stamped"]),
            vec!["wrenhc", "header", "pose"]
        );
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
