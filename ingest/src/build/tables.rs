//! Topic tables of one input, read for a build: from a `taxel ingest` output directory, or
//! ingested on the fly from a recording into a temporary one.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{Array, ArrayRef, AsArray, RecordBatch, StructArray};
use arrow::datatypes::{DataType, TimeUnit};
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use parquet::arrow::ProjectionMask;

use super::path::{self, nearest};
use crate::error::Error;
use crate::ingest::{ingest, IngestOptions};

/// The tables of one input: topic → Parquet file.
pub struct Input {
    pub source: PathBuf,
    pub dir: PathBuf,
    pub topics: BTreeMap<String, PathBuf>,
    /// A directory made by ingesting `source`, removed when the input is dropped.
    temporary: bool,
    /// Topics read on log_time because they lack the spec's clock field.
    pub on_log_time: std::cell::RefCell<std::collections::BTreeSet<String>>,
}

impl Drop for Input {
    fn drop(&mut self) {
        if self.temporary {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

impl Input {
    pub fn open(source: &Path, index: usize, options: &IngestOptions) -> Result<Self, Error> {
        let (dir, temporary) = if source.join("recording.json").is_file() {
            (source.to_owned(), false)
        } else {
            static BUILDS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
            let unique = BUILDS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let dir = std::env::temp_dir().join(format!("taxel-build-{}-{unique}-{index}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            ingest(&[source.to_owned()], &dir, options, &mut |_, _| {})?;
            (dir, true)
        };
        let rec_path = dir.join("recording.json");
        let text = std::fs::read_to_string(&rec_path).map_err(|e| Error::io(&rec_path, e))?;
        let rec: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::malformed(&rec_path, 0, "recording.json", e.to_string()))?;
        let mut topics = BTreeMap::new();
        for t in rec["tables"].as_array().into_iter().flatten() {
            if let (Some(topic), Some(file)) = (t["topic"].as_str(), t["file"].as_str()) {
                topics.entry(topic.to_owned()).or_insert_with(|| dir.join(file));
            }
        }
        Ok(Self { source: source.to_owned(), dir, topics, temporary, on_log_time: Default::default() })
    }

    fn file(&self, topic: &str) -> Result<&PathBuf, Error> {
        self.topics.get(topic).ok_or_else(|| {
            Error::Request(format!("{}: no topic {topic:?}; nearest: {}", self.source.display(), nearest(topic, self.topics.keys().map(String::as_str)).join(", ")))
        })
    }

    /// Batches of a topic's rows, reading only the top-level columns `roots` (and the clock's).
    fn batches(&self, topic: &str, roots: &[&str], clock: &str) -> Result<Batches, Error> {
        let file = self.file(topic)?;
        let f = File::open(file).map_err(|e| Error::io(file, e))?;
        let pq = |e| Error::Parquet { path: file.clone(), source: e };
        let builder = ParquetRecordBatchReaderBuilder::try_new(f).map_err(pq)?;
        let schema = builder.schema().clone();
        // A topic without the clock's field (an event topic without a header) is read on log_time.
        let clock_root = clock.split(['.', '[']).next().unwrap_or(clock);
        let clock = if clock != "log_time" && schema.index_of(clock_root).is_err() {
            self.on_log_time.borrow_mut().insert(topic.to_owned());
            "log_time"
        } else {
            clock
        };
        let clock_root = if clock == "log_time" { "log_time" } else { clock_root };
        let mut indices = Vec::new();
        for r in roots.iter().copied().chain([clock_root]) {
            let i = schema.index_of(r).map_err(|_| {
                Error::Request(format!(
                    "{}: topic {topic}: no field {r:?}; nearest: {}",
                    self.source.display(),
                    nearest(r, schema.fields().iter().map(|f| f.name().as_str())).join(", ")
                ))
            })?;
            if !indices.contains(&i) {
                indices.push(i);
            }
        }
        let mask = ProjectionMask::roots(builder.parquet_schema(), indices);
        let reader = builder.with_projection(mask).with_batch_size(BATCH_ROWS).build().map_err(pq)?;
        Ok(Batches { reader, file: file.clone(), topic: topic.to_owned(), clock: clock.to_owned(), source: self.source.clone(), last: i64::MIN, row: 0 })
    }

    /// Every time of a topic (the clock column alone).
    pub fn times(&self, topic: &str, clock: &str) -> Result<Vec<i64>, Error> {
        let mut b = self.batches(topic, &[], clock)?;
        let mut out = Vec::new();
        while let Some((times, _)) = b.next_batch()? {
            out.extend(times);
        }
        Ok(out)
    }

    /// A text field of every row, with its time.
    pub fn strings(&self, topic: &str, field: &str, clock: &str) -> Result<Vec<(i64, String)>, Error> {
        let mut b = self.batches(topic, &[field], clock)?;
        let mut out = Vec::new();
        while let Some((times, batch)) = b.next_batch()? {
            let col = batch.column_by_name(field).expect("projected");
            let s = col.as_string_opt::<i32>().ok_or_else(|| Error::Request(format!("topic {topic}: {field} is {}, not text", col.data_type())))?;
            out.extend(times.into_iter().zip((0..s.len()).map(|i| s.value(i).to_owned())));
        }
        Ok(out)
    }

    /// A cursor over the values `field` gives on `topic`, in time order.
    pub fn cursor(&self, topic: &str, field: &str, clock: &str) -> Result<Cursor, Error> {
        let segs = path::parse(field).map_err(|e| Error::Request(format!("{}: topic {topic}: {e}", self.source.display())))?;
        let root = match &segs[0] {
            path::Seg::Field(f) => f.clone(),
            _ => return Err(Error::Request(format!("{}: topic {topic}: field {field:?} must start with a field name", self.source.display()))),
        };
        let batches = self.batches(topic, &[&root], clock)?;
        Ok(Cursor { batches, segs, field: field.to_owned(), times: Vec::new(), values: Vec::new(), width: None, pos: 0, prev: None })
    }
}

/// Rows read per batch: memory per feature is one batch, whatever the recording's length.
const BATCH_ROWS: usize = 4096;

struct Batches {
    reader: ParquetRecordBatchReader,
    file: PathBuf,
    topic: String,
    clock: String,
    source: PathBuf,
    last: i64,
    row: usize,
}

impl Batches {
    /// The next batch and its times, checked to never go backwards.
    fn next_batch(&mut self) -> Result<Option<(Vec<i64>, RecordBatch)>, Error> {
        let Some(b) = self.reader.next() else { return Ok(None) };
        let b = b.map_err(|e| Error::Request(format!("{}: {e}", self.file.display())))?;
        let times = if self.clock == "log_time" {
            b.column_by_name("log_time").and_then(timestamps)
        } else {
            let mut a: Option<ArrayRef> = Some(Arc::new(StructArray::from(b.clone())));
            for seg in self.clock.split('.') {
                a = a.and_then(|x| x.as_struct_opt().and_then(|s| s.column_by_name(seg).cloned()));
            }
            a.as_ref().and_then(timestamps)
        }
        .ok_or_else(|| Error::Request(format!("{}: topic {}: the clock {:?} is not a timestamp field", self.source.display(), self.topic, self.clock)))?;
        for (i, &t) in times.iter().enumerate() {
            if t < self.last {
                return Err(Error::Request(format!(
                    "{}: topic {}: time goes backwards at row {} ({t} ns after {} ns on the {} clock)",
                    self.source.display(),
                    self.topic,
                    self.row + i,
                    self.last,
                    self.clock
                )));
            }
            self.last = t;
        }
        self.row += times.len();
        Ok(Some((times, b)))
    }
}

/// Samples of one field path in time order, read a batch at a time.
pub struct Cursor {
    batches: Batches,
    segs: Vec<path::Seg>,
    field: String,
    times: Vec<i64>,
    values: Vec<f64>,
    width: Option<usize>,
    /// The next unread sample of the current batch.
    pos: usize,
    /// The last sample read: (time, values).
    prev: Option<(i64, Vec<f64>)>,
}

impl Cursor {
    pub fn width(&mut self) -> Result<usize, Error> {
        if self.width.is_none() {
            self.peek()?;
        }
        self.width.ok_or_else(|| Error::Request(format!("{}: topic {} has no messages", self.batches.source.display(), self.batches.topic)))
    }

    /// The next sample's time, loading batches as needed.
    pub fn peek(&mut self) -> Result<Option<i64>, Error> {
        while self.pos >= self.times.len() {
            let Some((times, batch)) = self.batches.next_batch()? else { return Ok(None) };
            let rows: ArrayRef = Arc::new(StructArray::from(batch));
            let block = path::extract(&rows, &self.segs).map_err(|e| {
                let hint = if e.nearest.is_empty() { String::new() } else { format!("; nearest: {}", e.nearest.join(", ")) };
                Error::Request(format!("{}: topic {} field {:?}: at `{}`: {}{hint}", self.batches.source.display(), self.batches.topic, self.field, if e.at.is_empty() { "." } else { &e.at }, e.problem))
            })?;
            match self.width {
                Some(w) if w != block.width && !times.is_empty() => {
                    return Err(Error::Request(format!("{}: topic {} field {:?}: {} values per row from row {}, {w} before", self.batches.source.display(), self.batches.topic, self.field, block.width, self.batches.row - times.len())))
                }
                _ => self.width = Some(block.width),
            }
            self.times = times;
            self.values = block.values;
            self.pos = 0;
        }
        Ok(Some(self.times[self.pos]))
    }

    /// The values of the next sample (after a `peek` that returned a time).
    pub fn next_values(&self) -> &[f64] {
        let w = self.width.expect("peeked");
        &self.values[self.pos * w..(self.pos + 1) * w]
    }

    /// Consumes the next sample into `prev`.
    pub fn advance(&mut self) {
        let t = self.times[self.pos];
        self.prev = Some((t, self.next_values().to_vec()));
        self.pos += 1;
    }

    /// Reads every sample at or before `t` (the last one becomes `prev`).
    pub fn advance_to(&mut self, t: i64) -> Result<(), Error> {
        while self.peek()?.is_some_and(|s| s <= t) {
            self.advance();
        }
        Ok(())
    }

    /// Reads every sample before `t`.
    pub fn advance_before(&mut self, t: i64) -> Result<(), Error> {
        while self.peek()?.is_some_and(|s| s < t) {
            self.advance();
        }
        Ok(())
    }

    pub fn prev(&self) -> Option<&(i64, Vec<f64>)> {
        self.prev.as_ref()
    }
}

fn timestamps(a: &ArrayRef) -> Option<Vec<i64>> {
    match a.data_type() {
        DataType::Timestamp(TimeUnit::Nanosecond, _) => Some(a.as_primitive::<arrow::datatypes::TimestampNanosecondType>().values().to_vec()),
        DataType::Int64 => Some(a.as_primitive::<arrow::datatypes::Int64Type>().values().to_vec()),
        DataType::Timestamp(..) => {
            let c = arrow::compute::cast(a, &DataType::Timestamp(TimeUnit::Nanosecond, None)).ok()?;
            timestamps(&c)
        }
        _ => None,
    }
}
