//! Topic tables: one Parquet file per (topic, schema, encoding), written as units are decoded,
//! the index of them that `recording.json` holds, and ([`reader`]) their typed reader.

pub mod reader;

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, RecordBatch, TimestampNanosecondArray};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef, TimeUnit};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;
use serde::{Deserialize, Serialize};

use crate::container::SchemaDef;
use crate::decode::column::StructColumn;
use crate::decode::Codec;
use crate::error::Error;

/// Rows buffered per table before a row group is flushed: bounds memory per table.
const ROW_GROUP_BYTES: usize = 16 << 20;

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct TableKey {
    pub topic: String,
    pub schema: Option<SchemaDef>,
    pub message_encoding: String,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TableInfo {
    pub name: String,
    pub file: String,
    pub topic: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub schema: String,
    /// (input file index, channel id) of every channel in the table.
    pub channels: Vec<ChannelRef>,
    pub rows: u64,
    pub first_log_time: Option<i64>,
    pub last_log_time: Option<i64>,
    pub decoded: bool,
    pub raw_reason: Option<String>,
    pub undecodable_messages: u64,
    pub warnings: Vec<String>,
}

#[derive(Debug, Serialize, Deserialize, Clone, PartialEq)]
pub struct ChannelRef {
    pub input: usize,
    pub id: u32,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub metadata: Vec<(String, String)>,
}

pub struct Table {
    pub info: TableInfo,
    pub codec: Arc<Codec>,
    schema: SchemaRef,
    has_publish_time: bool,
    writer: Option<ArrowWriter<File>>,
    path: PathBuf,
}

/// Decoded rows of one table, before they become a record batch.
pub struct TableRows {
    pub body: StructColumn,
    pub log_time: Vec<i64>,
    pub publish_time: Vec<i64>,
    /// Indices (in the unit) of the messages in `body`, to rebuild it after a failed message.
    pub kept: Vec<usize>,
}

impl TableRows {
    /// An empty row set for a table's messages.
    pub fn new(codec: &Codec) -> Self {
        Self { body: codec.new_rows(), log_time: Vec::new(), publish_time: Vec::new(), kept: Vec::new() }
    }

    pub fn len(&self) -> usize {
        self.log_time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.log_time.is_empty()
    }
}

pub struct TableSet {
    root: PathBuf,
    pub tables: Vec<Table>,
    by_key: HashMap<TableKey, usize>,
}

fn sanitise(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') { c } else { '.' }).collect()
}

impl TableSet {
    pub fn new(root: &Path) -> Result<Self, Error> {
        let partial = root.join("topics/.partial");
        std::fs::create_dir_all(&partial).map_err(|e| Error::io(&partial, e))?;
        Ok(Self { root: root.to_owned(), tables: Vec::new(), by_key: HashMap::new() })
    }

    /// The table for a channel, created on first use. `publish_time` says whether the container
    /// stores a publish time.
    pub fn table_for(&mut self, key: TableKey, channel: ChannelRef, publish_time: bool) -> Result<usize, Error> {
        if let Some(&i) = self.by_key.get(&key) {
            let t = &mut self.tables[i];
            if !t.info.channels.contains(&channel) {
                t.info.channels.push(channel);
            }
            return Ok(i);
        }
        let (schema_name, schema_encoding, schema_data) = match &key.schema {
            Some(s) => (s.name.clone(), s.encoding.clone(), s.data.clone()),
            None => (String::new(), String::new(), Vec::new()),
        };
        let compiled = Codec::compile(&schema_name, &schema_encoding, &schema_data, &key.message_encoding);
        // Provisional and unique; `finish` gives the final names once every channel is known.
        let name = String::new();
        let codec = Arc::new(compiled.codec);
        let mut fields = vec![Field::new("log_time", DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into())), false)];
        if publish_time {
            fields.push(Field::new("publish_time", DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into())), false));
        }
        if let crate::decode::layout::Layout::Struct(body) = codec.layout() {
            for (n, l) in body {
                fields.push(Field::new(n, l.data_type(), false));
            }
        }
        let file = format!("topics/.partial/{}.parquet", self.tables.len());
        let info = TableInfo {
            name,
            file: file.clone(),
            topic: key.topic.clone(),
            type_name: schema_name,
            schema_encoding,
            message_encoding: key.message_encoding.clone(),
            schema: String::from_utf8_lossy(&schema_data).into_owned(),
            channels: vec![channel],
            rows: 0,
            first_log_time: None,
            last_log_time: None,
            decoded: codec.raw_reason().is_none(),
            raw_reason: codec.raw_reason().map(str::to_owned),
            undecodable_messages: 0,
            warnings: compiled.warnings,
        };
        self.tables.push(Table {
            info,
            codec,
            schema: Arc::new(Schema::new(fields)),
            has_publish_time: publish_time,
            writer: None,
            path: self.root.join(file),
        });
        self.by_key.insert(key, self.tables.len() - 1);
        Ok(self.tables.len() - 1)
    }

    /// Appends decoded rows to a table's Parquet file.
    pub fn append(&mut self, table: usize, mut rows: TableRows) -> Result<(), Error> {
        if rows.is_empty() {
            return Ok(());
        }
        let t = &mut self.tables[table];
        let n = rows.len();
        let mut columns: Vec<ArrayRef> = vec![Arc::new(TimestampNanosecondArray::from(std::mem::take(&mut rows.log_time)).with_timezone("UTC"))];
        if t.has_publish_time {
            columns.push(Arc::new(TimestampNanosecondArray::from(std::mem::take(&mut rows.publish_time)).with_timezone("UTC")));
        }
        let first = match &columns[0].as_any().downcast_ref::<TimestampNanosecondArray>() {
            Some(a) => (a.value(0), a.value(n - 1)),
            None => unreachable!("log_time is a timestamp array"),
        };
        columns.extend(rows.body.finish_columns());
        let batch = RecordBatch::try_new(t.schema.clone(), columns).map_err(|source| Error::Columns { topic: t.info.topic.clone(), source })?;
        if t.writer.is_none() {
            let f = File::create(&t.path).map_err(|e| Error::io(&t.path, e))?;
            // Sensor values rarely repeat: dictionary pages cost time and then fall back anyway.
            let props = WriterProperties::builder()
                .set_compression(Compression::ZSTD(ZstdLevel::try_new(1).expect("level 1")))
                .set_dictionary_enabled(false)
                .build();
            t.writer = Some(ArrowWriter::try_new(f, t.schema.clone(), Some(props)).map_err(|e| Error::Parquet { path: t.path.clone(), source: e })?);
        }
        let w = t.writer.as_mut().expect("opened above");
        let err = |e| Error::Parquet { path: t.path.clone(), source: e };
        w.write(&batch).map_err(err)?;
        if w.in_progress_size() >= ROW_GROUP_BYTES {
            w.flush().map_err(|e| Error::Parquet { path: t.path.clone(), source: e })?;
        }
        t.info.rows += n as u64;
        t.info.first_log_time = Some(t.info.first_log_time.map_or(first.0, |f| f.min(first.0)));
        t.info.last_log_time = Some(t.info.last_log_time.map_or(first.1, |l| l.max(first.1)));
        Ok(())
    }

    /// The final table names: the topic without its leading `/` and with `/` → `.`; when a topic
    /// has several tables (schemas or encodings), each also says what it holds: `.type.encoding`.
    fn final_names(&self) -> Vec<String> {
        let base = |topic: &str| match sanitise(topic.trim_start_matches('/')) {
            s if s.is_empty() => "_".to_owned(),
            s => s,
        };
        let mut names: Vec<String> = Vec::new();
        for t in &self.tables {
            let shared = self.tables.iter().filter(|o| o.info.topic == t.info.topic).count() > 1;
            let mut name = base(&t.info.topic);
            if shared {
                name = format!("{name}.{}.{}", sanitise(&t.info.type_name), sanitise(&t.info.message_encoding));
            }
            let stem = name.clone();
            let mut n = 2;
            while names.contains(&name) {
                name = format!("{stem}.{n}");
                n += 1;
            }
            names.push(name);
        }
        names
    }

    /// Closes every file (a table that received no rows still gets one, with its schema) and gives
    /// the tables their final names.
    pub fn finish(mut self) -> Result<Vec<TableInfo>, Error> {
        let names = self.final_names();
        for (t, name) in self.tables.iter_mut().zip(names) {
            let writer = match t.writer.take() {
                Some(w) => w,
                None => {
                    let f = File::create(&t.path).map_err(|e| Error::io(&t.path, e))?;
                    ArrowWriter::try_new(f, t.schema.clone(), None).map_err(|e| Error::Parquet { path: t.path.clone(), source: e })?
                }
            };
            writer.close().map_err(|e| Error::Parquet { path: t.path.clone(), source: e })?;
            t.info.file = format!("topics/{name}.parquet");
            let target = self.root.join(&t.info.file);
            std::fs::rename(&t.path, &target).map_err(|e| Error::io(&target, e))?;
            t.info.name = name;
        }
        let _ = std::fs::remove_dir(self.root.join("topics/.partial"));
        Ok(self.tables.into_iter().map(|t| t.info).collect())
    }
}
