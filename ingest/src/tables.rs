//! Topic tables: one Parquet file per (topic, schema, encoding), written as units are decoded,
//! the index of them that `recording.json` holds, and ([`reader`]) their typed reader.
//!
//! Rows are in log-time order (stable for equal times) whatever order the container stores them
//! in: rows that arrive in order are written straight to the table; rows earlier than what the
//! table already holds start a new sorted run, and the runs are merged when the table is closed,
//! so memory stays bounded by a row group per run.

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use arrow::array::{ArrayRef, AsArray, RecordBatch, TimestampNanosecondArray, UInt32Array};
use arrow::datatypes::TimestampNanosecondType;
use arrow::datatypes::{DataType, Field, Schema, SchemaRef, TimeUnit};
use arrow::error::ArrowError;
use parquet::arrow::ArrowWriter;

use crate::container::SchemaDef;
use crate::decode::column::StructColumn;
use crate::decode::Codec;
use crate::error::Error;
use crate::msglib::Provenance;
use taxel_topics::writer::{close_row_groups, write_all, writer_properties, TableFile};
use taxel_topics::{ChannelRef, TableInfo, WorkClock};

/// Rows buffered per table before a row group is flushed: bounds memory per table.
const ROW_GROUP_BYTES: usize = 16 << 20;
/// Runs merged at once when a table's rows arrived out of time order, and rows read per run.
const MERGE_FAN_IN: usize = 64;
const MERGE_BATCH_ROWS: usize = 1024;

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct TableKey {
    pub topic: String,
    pub schema: Option<SchemaDef>,
    pub message_encoding: String,
}

pub struct Table {
    pub info: TableInfo,
    pub codec: Arc<Codec>,
    schema: SchemaRef,
    has_publish_time: bool,
    writer: Option<TableFile>,
    /// Batches appended since the last encoding, in order.
    pending: Vec<RecordBatch>,
    path: PathBuf,
    /// Files of earlier sorted runs (rows arrived earlier than the run being written held).
    runs: Vec<PathBuf>,
    /// The latest log time of the run being written.
    run_end: Option<i64>,
    /// The table set's encoding time, which its files add to.
    clock: WorkClock,
    /// Rows of this table in the unit decoded last (see [`TableShape::rows_per_unit`]).
    rows_per_unit: Arc<AtomicUsize>,
}

fn arrow_schema(codec: &Codec, publish_time: bool) -> SchemaRef {
    let mut fields = vec![Field::new(
        "log_time",
        DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into())),
        false,
    )];
    if publish_time {
        fields.push(Field::new(
            "publish_time",
            DataType::Timestamp(TimeUnit::Nanosecond, Some("UTC".into())),
            false,
        ));
    }
    if let crate::decode::layout::FieldLayout::Struct(body) = codec.layout() {
        fields
            .extend(crate::decode::layout::struct_fields(&body).iter().map(|f| f.as_ref().clone()));
    }
    Arc::new(Schema::new(fields))
}

fn log_times(batch: &RecordBatch) -> &[i64] {
    batch.column(0).as_primitive::<TimestampNanosecondType>().values()
}

/// The batch's rows in log-time order, equal times in their order (a stable sort).
fn sort_by_log_time(batch: &RecordBatch) -> Result<RecordBatch, arrow::error::ArrowError> {
    let times = log_times(batch);
    let mut order: Vec<u32> = (0..batch.num_rows() as u32).collect();
    order.sort_by_key(|&i| times[i as usize]);
    arrow::compute::take_record_batch(batch, &UInt32Array::from(order))
}

/// Merges sorted Parquet runs into one sorted file, stable: for equal times, the earlier run first.
fn merge_files(inputs: &[PathBuf], out: &Path, schema: &SchemaRef) -> Result<(), Error> {
    use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let parquet_error = |path: &Path| {
        let path = path.to_owned();
        move |source| Error::Parquet { path: path.clone(), source }
    };
    let mut readers: Vec<ParquetRecordBatchReader> = Vec::with_capacity(inputs.len());
    for p in inputs {
        let f = File::open(p).map_err(|e| Error::io(p, e))?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(f).map_err(parquet_error(p))?;
        readers.push(builder.with_batch_size(MERGE_BATCH_ROWS).build().map_err(parquet_error(p))?);
    }
    let next_batch =
        |r: &mut ParquetRecordBatchReader, p: &Path| -> Result<Option<RecordBatch>, Error> {
            r.next().transpose().map_err(|source| {
                taxel_topics::Error::ReadTable { path: p.to_owned(), source }.into()
            })
        };
    // Each run's current batch and the next row in it.
    let mut current: Vec<Option<(RecordBatch, usize)>> = Vec::with_capacity(inputs.len());
    let mut heap = BinaryHeap::new();
    for (i, r) in readers.iter_mut().enumerate() {
        let b = next_batch(r, &inputs[i])?.filter(|b| b.num_rows() > 0);
        if let Some(b) = &b {
            heap.push(Reverse((log_times(b)[0], i)));
        }
        current.push(b.map(|b| (b, 0)));
    }
    let f = File::create(out).map_err(|e| Error::io(out, e))?;
    let mut w = ArrowWriter::try_new(f, schema.clone(), Some(writer_properties(schema)))
        .map_err(parquet_error(out))?;
    // Rows to emit as (batch in `pieces`, row); a piece per run batch taken from.
    let mut pieces: Vec<RecordBatch> = Vec::new();
    let mut piece_of: Vec<Option<usize>> = vec![None; inputs.len()];
    let mut picks: Vec<(usize, usize)> = Vec::with_capacity(MERGE_BATCH_ROWS);
    let emit = |w: &mut ArrowWriter<File>,
                pieces: &mut Vec<RecordBatch>,
                picks: &mut Vec<(usize, usize)>,
                piece_of: &mut Vec<Option<usize>>|
     -> Result<(), Error> {
        if !picks.is_empty() {
            let refs: Vec<&RecordBatch> = pieces.iter().collect();
            let batch =
                arrow::compute::interleave_record_batch(&refs, picks).map_err(|source| {
                    taxel_topics::Error::ReadTable { path: out.to_owned(), source }
                })?;
            w.write(&batch).map_err(parquet_error(out))?;
            if w.in_progress_size() >= ROW_GROUP_BYTES {
                w.flush().map_err(parquet_error(out))?;
            }
        }
        picks.clear();
        pieces.clear();
        piece_of.iter_mut().for_each(|p| *p = None);
        Ok(())
    };
    while let Some(Reverse((_, run))) = heap.pop() {
        let (batch, row) = current[run].as_mut().expect("a run in the heap has a batch");
        let piece = *piece_of[run].get_or_insert_with(|| {
            pieces.push(batch.clone());
            pieces.len() - 1
        });
        picks.push((piece, *row));
        *row += 1;
        if *row == batch.num_rows() {
            // The piece keeps its batch alive until the picks are written.
            piece_of[run] = None;
            current[run] = next_batch(&mut readers[run], &inputs[run])?
                .filter(|b| b.num_rows() > 0)
                .map(|b| (b, 0));
        }
        if let Some((b, r)) = &current[run] {
            heap.push(Reverse((log_times(b)[*r], run)));
        }
        if picks.len() >= MERGE_BATCH_ROWS {
            emit(&mut w, &mut pieces, &mut picks, &mut piece_of)?;
        }
    }
    emit(&mut w, &mut pieces, &mut picks, &mut piece_of)?;
    w.close().map_err(parquet_error(out))?;
    Ok(())
}

impl Table {
    fn parquet_error(&self) -> impl Fn(parquet::errors::ParquetError) -> Error + '_ {
        |source| Error::Parquet { path: self.path.clone(), source }
    }

    fn writer(&mut self) -> Result<&mut TableFile, Error> {
        if self.writer.is_none() {
            let f = File::create(&self.path).map_err(|e| Error::io(&self.path, e))?;
            self.writer = Some(
                TableFile::create(
                    f,
                    self.schema.clone(),
                    writer_properties(&self.schema),
                    self.clock.clone(),
                )
                .map_err(self.parquet_error())?,
            );
        }
        Ok(self.writer.as_mut().expect("opened above"))
    }

    /// Closes the run being written and starts the next one in a file of its own.
    fn start_run(&mut self) -> Result<(), Error> {
        encode_tables(std::slice::from_mut(self))?;
        if let Some(w) = self.writer.take() {
            w.close().map_err(self.parquet_error())?;
        }
        let run = self.path.with_extension(format!("run{}", self.runs.len()));
        std::fs::rename(&self.path, &run).map_err(|e| Error::io(&run, e))?;
        self.runs.push(run);
        self.run_end = None;
        Ok(())
    }

    /// Merges every run (the last one is the table's own file) into the table's file, at most
    /// MERGE_FAN_IN at a time.
    fn merge_runs(&mut self) -> Result<(), Error> {
        let mut runs = std::mem::take(&mut self.runs);
        let last = self.path.with_extension(format!("run{}", runs.len()));
        std::fs::rename(&self.path, &last).map_err(|e| Error::io(&last, e))?;
        runs.push(last);
        self.info.merged_runs = runs.len() as u64;
        let mut pass = 0;
        while runs.len() > MERGE_FAN_IN {
            let mut next = Vec::new();
            for (i, group) in runs.chunks(MERGE_FAN_IN).enumerate() {
                let merged = self.path.with_extension(format!("pass{pass}.{i}"));
                merge_files(group, &merged, &self.schema)?;
                group.iter().for_each(|p| drop(std::fs::remove_file(p)));
                next.push(merged);
            }
            runs = next;
            pass += 1;
        }
        merge_files(&runs, &self.path, &self.schema)?;
        runs.iter().for_each(|p| drop(std::fs::remove_file(p)));
        Ok(())
    }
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
        Self {
            body: codec.new_rows(),
            log_time: Vec::new(),
            publish_time: Vec::new(),
            kept: Vec::new(),
        }
    }

    /// Makes room for `more` rows like those held now.
    pub fn reserve(&mut self, more: usize) {
        self.body.reserve(self.log_time.len(), more);
        self.log_time.reserve(more);
        self.publish_time.reserve(more);
        self.kept.reserve(more);
    }

    pub fn is_empty(&self) -> bool {
        self.log_time.is_empty()
    }
}

/// What a worker needs to turn a table's messages into its record batches.
#[derive(Clone)]
pub struct TableShape {
    pub codec: Arc<Codec>,
    schema: SchemaRef,
    has_publish_time: bool,
    /// How many rows the unit decoded last held, shared by every worker: units of one recording
    /// hold about as many of a table's messages each, so a unit's rows are sized for that many
    /// once its first message is decoded.
    rows_per_unit: Arc<AtomicUsize>,
}

impl TableShape {
    pub fn new_rows(&self) -> TableRows {
        TableRows::new(&self.codec)
    }

    pub fn rows_per_unit(&self) -> usize {
        self.rows_per_unit.load(Ordering::Relaxed)
    }

    pub fn set_rows_per_unit(&self, rows: usize) {
        self.rows_per_unit.store(rows, Ordering::Relaxed);
    }

    /// The rows as one record batch in log-time order (stable for equal times); None when empty.
    pub fn sorted(&self, mut rows: TableRows) -> Result<Option<SortedRows>, ArrowError> {
        if rows.is_empty() {
            return Ok(None);
        }
        let times = std::mem::take(&mut rows.log_time);
        let (first, last) =
            (*times.iter().min().expect("rows"), *times.iter().max().expect("rows"));
        let sorted = times.windows(2).all(|w| w[0] <= w[1]);
        let mut columns: Vec<ArrayRef> =
            vec![Arc::new(TimestampNanosecondArray::from(times).with_timezone("UTC"))];
        if self.has_publish_time {
            columns.push(Arc::new(
                TimestampNanosecondArray::from(std::mem::take(&mut rows.publish_time))
                    .with_timezone("UTC"),
            ));
        }
        columns.extend(rows.body.finish_columns());
        let mut batch = RecordBatch::try_new(self.schema.clone(), columns)?;
        if !sorted {
            batch = sort_by_log_time(&batch)?;
        }
        Ok(Some(SortedRows { batch, first, last }))
    }
}

/// A table's rows of one unit, in log-time order, and their time range.
pub struct SortedRows {
    pub batch: RecordBatch,
    pub first: i64,
    pub last: i64,
}

impl SortedRows {
    /// One table's rows of several units, given in file order, in log-time order with equal
    /// times in file order: kept apart when each starts at or after the ones before end, else
    /// joined and sorted stably into one.
    pub fn in_order(parts: Vec<SortedRows>) -> Result<Vec<SortedRows>, ArrowError> {
        let mut end = i64::MIN;
        let in_order = parts.iter().all(|p| {
            let ok = p.first >= end;
            end = end.max(p.last);
            ok
        });
        if in_order || parts.len() < 2 {
            return Ok(parts);
        }
        let first = parts.iter().map(|p| p.first).min().expect("parts");
        let last = parts.iter().map(|p| p.last).max().expect("parts");
        let batches: Vec<&RecordBatch> = parts.iter().map(|p| &p.batch).collect();
        let joined = arrow::compute::concat_batches(&batches[0].schema(), batches)?;
        Ok(vec![SortedRows { batch: sort_by_log_time(&joined)?, first, last }])
    }
}

/// Row groups being encoded while the pipeline decodes the next batch: the writers and pending
/// batches of the tables that have some, taken out of them until [`EncodeJob::restore`].
pub struct EncodeJob {
    /// (table, its file, the batches to encode, the file's path for errors).
    work: Vec<(usize, TableFile, Vec<RecordBatch>, PathBuf)>,
}

impl EncodeJob {
    fn take(tables: &mut [Table]) -> Result<Self, Error> {
        let mut work = Vec::new();
        for (i, t) in tables.iter_mut().enumerate().filter(|(_, t)| !t.pending.is_empty()) {
            t.writer()?;
            work.push((
                i,
                t.writer.take().expect("opened above"),
                std::mem::take(&mut t.pending),
                t.path.clone(),
            ));
        }
        Ok(Self { work })
    }

    /// Encodes every table's leaf columns in parallel on the current thread pool and closes the
    /// row groups that reached their size.
    pub fn run(&mut self) -> Result<(), Error> {
        let (mut files, paths): (Vec<(&mut TableFile, Vec<RecordBatch>)>, Vec<&Path>) =
            self.work.iter_mut().map(|(_, f, b, p)| ((f, std::mem::take(b)), p.as_path())).unzip();
        write_all(&mut files).map_err(failed_in(&paths))?;
        let (mut full, full_paths): (Vec<&mut TableFile>, Vec<&Path>) = files
            .into_iter()
            .map(|(f, _)| f)
            .zip(paths)
            .filter(|(f, _)| f.in_progress_size() >= ROW_GROUP_BYTES)
            .unzip();
        close_row_groups(&mut full).map_err(failed_in(&full_paths))
    }

    /// Gives the files back to their tables.
    fn restore(self, tables: &mut [Table]) {
        for (i, file, _, _) in self.work {
            tables[i].writer = Some(file);
        }
    }
}

/// The error of a set of files' encoding, which names the file (by its index in `paths`) that
/// failed.
fn failed_in<'a>(
    paths: &'a [&Path],
) -> impl Fn((usize, parquet::errors::ParquetError)) -> Error + 'a {
    |(i, source)| Error::Parquet { path: paths[i].to_owned(), source }
}

/// Encodes the tables' pending batches.
fn encode_tables(tables: &mut [Table]) -> Result<(), Error> {
    let mut encoding = EncodeJob::take(tables)?;
    let result = encoding.run();
    encoding.restore(tables);
    result
}

pub struct TableSet {
    root: PathBuf,
    pub tables: Vec<Table>,
    by_key: HashMap<TableKey, usize>,
    /// Worker time of every encoding of the set's files, wherever it ran.
    encode_clock: WorkClock,
}

fn sanitise(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') { c } else { '.' })
        .collect()
}

impl TableSet {
    pub fn new(root: &Path) -> Result<Self, Error> {
        let partial = root.join("topics/.partial");
        std::fs::create_dir_all(&partial).map_err(|e| Error::io(&partial, e))?;
        Ok(Self {
            root: root.to_owned(),
            tables: Vec::new(),
            by_key: HashMap::new(),
            encode_clock: WorkClock::default(),
        })
    }

    /// The table for a channel, created on first use. `publish_time` says whether the container
    /// stores a publish time.
    pub fn table_for(
        &mut self,
        key: TableKey,
        channel: ChannelRef,
        publish_time: bool,
        provenance: Provenance,
    ) -> Result<usize, Error> {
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
        let compiled = match provenance.raw_reason {
            Some(reason) => {
                crate::decode::Compiled { codec: Codec::Raw { reason }, warnings: Vec::new() }
            }
            None => {
                Codec::compile(&schema_name, &schema_encoding, &schema_data, &key.message_encoding)
            }
        };
        let codec = Arc::new(compiled.codec);
        let file = format!("topics/.partial/{}.parquet", self.tables.len());
        let info = TableInfo {
            // Provisional; `finish` gives the final names once every channel is known.
            name: String::new(),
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
            definition_source: provenance.source,
            merged_runs: 0,
        };
        self.tables.push(Table {
            info,
            schema: arrow_schema(&codec, publish_time),
            codec,
            has_publish_time: publish_time,
            writer: None,
            pending: Vec::new(),
            path: self.root.join(file),
            runs: Vec::new(),
            run_end: None,
            clock: self.encode_clock.clone(),
            rows_per_unit: Arc::default(),
        });
        self.by_key.insert(key, self.tables.len() - 1);
        Ok(self.tables.len() - 1)
    }

    /// Keeps a table that has no rows yet as raw bytes, with the reason: its definition turned out
    /// not to fit its messages.
    pub fn demote_to_raw(&mut self, table: usize, reason: String) {
        let t = &mut self.tables[table];
        debug_assert!(t.info.rows == 0 && t.writer.is_none());
        t.codec = Arc::new(Codec::Raw { reason: reason.clone() });
        t.schema = arrow_schema(&t.codec, t.has_publish_time);
        t.info.decoded = false;
        t.info.raw_reason = Some(reason);
        t.info.warnings.clear();
    }

    /// What a worker needs to make a table's record batches.
    pub fn shape(&self, table: usize) -> TableShape {
        let t = &self.tables[table];
        TableShape {
            codec: t.codec.clone(),
            schema: t.schema.clone(),
            has_publish_time: t.has_publish_time,
            rows_per_unit: t.rows_per_unit.clone(),
        }
    }

    /// Whether these rows start before the rows the table holds end, so that [`TableSet::append`]
    /// closes the run being written and starts another.
    pub fn starts_run(&self, table: usize, rows: &SortedRows) -> bool {
        self.tables[table].run_end.is_some_and(|end| rows.first < end)
    }

    /// Appends a unit's sorted rows to a table, in a new run if they start before the rows the
    /// table holds end.
    pub fn append(&mut self, table: usize, rows: SortedRows) -> Result<(), Error> {
        let t = &mut self.tables[table];
        let SortedRows { batch, first, last } = rows;
        let n = batch.num_rows();
        if t.run_end.is_some_and(|end| first < end) {
            t.start_run()?;
        }
        t.pending.push(batch);
        t.run_end = Some(t.run_end.map_or(last, |e| e.max(last)));
        t.info.rows += n as u64;
        t.info.first_log_time = Some(t.info.first_log_time.map_or(first, |f| f.min(first)));
        t.info.last_log_time = Some(t.info.last_log_time.map_or(last, |l| l.max(last)));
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
                name = format!(
                    "{name}.{}.{}",
                    sanitise(&t.info.type_name),
                    sanitise(&t.info.message_encoding)
                );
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

    /// Takes the batches appended since the last encoding out of the tables, with their files,
    /// to encode beside other work; [`TableSet::restore`] gives the files back.
    pub fn take_pending(&mut self) -> Result<EncodeJob, Error> {
        EncodeJob::take(&mut self.tables)
    }

    pub fn restore(&mut self, encoding: EncodeJob) {
        encoding.restore(&mut self.tables);
    }

    /// Encodes the batches appended since the last encoding.
    pub fn write_pending(&mut self) -> Result<(), Error> {
        encode_tables(&mut self.tables)
    }

    /// The clock of the set's Parquet encoding: it goes on counting through `finish`.
    pub(crate) fn encode_clock(&self) -> WorkClock {
        self.encode_clock.clone()
    }

    /// Closes every file (a table that received no rows still gets one, with its schema) and gives
    /// the tables their final names.
    pub fn finish(mut self) -> Result<Vec<TableInfo>, Error> {
        self.write_pending()?;
        // Every table's last row group at once: the leaves' last pages compressed and the files
        // written in parallel, not one table after another while the other workers wait (the
        // ingest's tail is shorter; measured: docs/benchmarks.md).
        for t in &mut self.tables {
            t.writer()?;
        }
        let (mut files, paths): (Vec<&mut TableFile>, Vec<&Path>) = self
            .tables
            .iter_mut()
            .map(|t| (t.writer.as_mut().expect("opened above"), t.path.as_path()))
            .unzip();
        close_row_groups(&mut files).map_err(failed_in(&paths))?;
        let names = self.final_names();
        for (t, name) in self.tables.iter_mut().zip(names) {
            let writer = t.writer.take().expect("opened above");
            writer.close().map_err(t.parquet_error())?;
            if !t.runs.is_empty() {
                t.merge_runs()?;
            }
            t.info.file = format!("topics/{name}.parquet");
            let target = self.root.join(&t.info.file);
            std::fs::rename(&t.path, &target).map_err(|e| Error::io(&target, e))?;
            t.info.name = name;
        }
        let _ = std::fs::remove_dir(self.root.join("topics/.partial"));
        Ok(self.tables.into_iter().map(|t| t.info).collect())
    }
}
