//! The topic tables of one input of a build, read through ingest's typed reader: an ingest output
//! directory as it is, or a recording ingested on the fly (only the topics the spec reads) into a
//! scratch directory that is removed with the input. Topics are read on one clock, a batch at a
//! time, through cursors that only move forward.

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{Array, ArrayRef, AsArray, RecordBatch, StructArray};
use arrow::datatypes::{DataType, TimeUnit};
use taxel_ingest::ingest::{ingest, IngestOptions};
use taxel_storage::{Existing, Staged};
use taxel_topics::reader::{nearest, TableBatches, TopicTables};

use crate::path::{self, Seg};
use crate::source_encoder::SourceEncoder;
use crate::Error;

/// Rows read per batch: memory per feature is one batch, whatever the recording's length.
const BATCH_ROWS: usize = 4096;

pub struct Input {
    pub source: PathBuf,
    tables: TopicTables,
    /// Where `source` was ingested for the build: a staged folder in the temporary directory,
    /// never committed, so it is removed with the input, and by a later run if this one is killed.
    scratch: Option<Staged>,
    /// Topics read on log_time because they lack the spec's clock field.
    pub on_log_time: RefCell<BTreeSet<String>>,
}

impl Input {
    /// `source` as topic tables; a recording is ingested first, only its `topics`.
    pub fn open(
        source: &Path,
        index: usize,
        topics: &[String],
        options: &IngestOptions,
    ) -> Result<Self, Error> {
        if TopicTables::is_ingest_output(source) {
            return Ok(Self {
                source: source.to_owned(),
                tables: TopicTables::open(source)?,
                scratch: None,
                on_log_time: Default::default(),
            });
        }
        let scratch = Staged::dir(
            &std::env::temp_dir().join(format!("taxel-build-{index}")),
            Existing::Replace,
        )?;
        let dir = scratch.path().join("tables");
        let options = IngestOptions {
            topics: Some(topics.to_vec()),
            recover: options.recover,
            jobs: options.jobs,
            msg_path: options.msg_path.clone(),
        };
        ingest(&[source.to_owned()], &dir, &options, &mut |_, _| {}).map_err(|e| match e {
            taxel_ingest::Error::NoTopic { missing, topics } => Error::NoTopic {
                input: source.to_owned(),
                nearest: nearest(&missing[0], topics.iter().map(String::as_str)),
                topic: missing[0].clone(),
            },
            other => other.into(),
        })?;
        let tables = TopicTables::open(&dir);
        let input = Self {
            source: source.to_owned(),
            tables: tables?,
            scratch: Some(scratch),
            on_log_time: Default::default(),
        };
        Ok(input)
    }

    /// An error of the topic tables, said of this input.
    fn named(&self, e: taxel_topics::Error, topic: &str) -> Error {
        match e {
            taxel_topics::Error::NoTable { nearest, .. } => {
                Error::NoTopic { input: self.source.clone(), topic: topic.to_owned(), nearest }
            }
            taxel_topics::Error::NoTableColumn { column, nearest, .. } => Error::NoField {
                input: self.source.clone(),
                topic: topic.to_owned(),
                field: column,
                nearest,
            },
            other => other.into(),
        }
    }

    /// Whether the input was a recording ingested for the build.
    pub fn ingested(&self) -> bool {
        self.scratch.is_some()
    }

    /// Batches of a topic's rows, reading only the top-level columns `roots` (and the clock's).
    fn batches(&self, topic: &str, roots: &[&str], clock: &str) -> Result<Batches, Error> {
        let table = self.tables.table(topic).map_err(|e| self.named(e, topic))?;
        // A topic without the clock's field (an event topic without a header) is read on log_time.
        let clock_root = clock.split(['.', '[']).next().unwrap_or(clock);
        let clock = if clock != "log_time" && table.schema().index_of(clock_root).is_err() {
            self.on_log_time.borrow_mut().insert(topic.to_owned());
            "log_time"
        } else {
            clock
        };
        let clock_root = if clock == "log_time" { "log_time" } else { clock_root };
        let columns: Vec<&str> = roots.iter().copied().chain([clock_root]).collect();
        let reader = table.read(&columns, BATCH_ROWS).map_err(|e| self.named(e, topic))?;
        Ok(Batches {
            reader,
            topic: topic.to_owned(),
            clock: clock.to_owned(),
            source: self.source.clone(),
            last: i64::MIN,
            row: 0,
        })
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

    /// The times of a topic's first batch of rows: enough to measure its rate.
    pub fn first_times(&self, topic: &str, clock: &str) -> Result<Vec<i64>, Error> {
        Ok(self
            .batches(topic, &[], clock)?
            .next_batch()?
            .map(|(times, _)| times)
            .unwrap_or_default())
    }

    /// A text field of every row, with its time.
    pub fn strings(
        &self,
        topic: &str,
        field: &str,
        clock: &str,
    ) -> Result<Vec<(i64, String)>, Error> {
        let mut b = self.batches(topic, &[field], clock)?;
        let mut out = Vec::new();
        while let Some((times, batch)) = b.next_batch()? {
            let col = batch.column_by_name(field).expect("projected");
            let s = col.as_string_opt::<i32>().ok_or_else(|| Error::NotText {
                input: self.source.clone(),
                topic: topic.to_owned(),
                field: field.to_owned(),
                dtype: col.data_type().clone(),
            })?;
            out.extend(times.into_iter().zip((0..s.len()).map(|i| s.value(i).to_owned())));
        }
        Ok(out)
    }

    /// A cursor over the values `field` gives on `topic`, in time order.
    pub fn cursor(&self, topic: &str, field: &str, clock: &str) -> Result<Cursor, Error> {
        let segs = path::parse(field).map_err(|problem| Error::PathSyntax {
            input: self.source.clone(),
            topic: topic.to_owned(),
            problem,
        })?;
        let Seg::Field(root) = &segs[0] else {
            unreachable!("parse starts every path with a field")
        };
        let batches = self.batches(topic, &[root.as_str()], clock)?;
        Ok(Cursor {
            batches,
            segs,
            field: field.to_owned(),
            times: Vec::new(),
            values: Vec::new(),
            width: None,
            encoder: None,
            pos: 0,
            prev: None,
        })
    }
}

struct Batches {
    reader: TableBatches,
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
        let b = b?;
        let times = if self.clock == "log_time" {
            b.column_by_name("log_time").and_then(timestamps)
        } else {
            let mut a: Option<ArrayRef> = Some(Arc::new(StructArray::from(b.clone())));
            for seg in self.clock.split('.') {
                a = a.and_then(|x| x.as_struct_opt().and_then(|s| s.column_by_name(seg).cloned()));
            }
            a.as_ref().and_then(timestamps)
        }
        .ok_or_else(|| Error::Clock {
            input: self.source.clone(),
            topic: self.topic.clone(),
            clock: self.clock.clone(),
        })?;
        for (i, &t) in times.iter().enumerate() {
            if t < self.last {
                return Err(Error::Backwards {
                    input: self.source.clone(),
                    topic: self.topic.clone(),
                    row: self.row + i,
                    time: t,
                    last: self.last,
                    clock: self.clock.clone(),
                });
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
    segs: Vec<Seg>,
    field: String,
    times: Vec<i64>,
    values: Vec<f64>,
    /// Values per sample in the topic.
    width: Option<usize>,
    /// Applied to every sample, in time order, as its batch is read: `values` then hold its output.
    encoder: Option<SourceEncoder>,
    /// The next unread sample of the current batch.
    pos: usize,
    /// The last sample read: (time, values).
    prev: Option<(i64, Vec<f64>)>,
}

impl Cursor {
    /// Values per sample as the cursor gives them (the encoder's output where there is one).
    pub fn width(&mut self) -> Result<usize, Error> {
        if self.width.is_none() {
            self.peek()?;
        }
        self.given_width().ok_or_else(|| Error::NoMessages {
            input: self.batches.source.clone(),
            topic: self.batches.topic.clone(),
        })
    }

    /// Values per sample given out, once a sample has been seen.
    fn given_width(&self) -> Option<usize> {
        self.width.map(|w| if self.encoder.is_some() { SourceEncoder::WIDTH } else { w })
    }

    /// Encodes every sample from here on; set before the first read.
    pub fn encode_with(&mut self, encoder: SourceEncoder) {
        debug_assert!(self.width.is_none(), "an encoder sees every sample");
        self.encoder = Some(encoder);
    }

    /// The next sample's time, loading batches as needed.
    pub fn peek(&mut self) -> Result<Option<i64>, Error> {
        while self.pos >= self.times.len() {
            let Some((times, batch)) = self.batches.next_batch()? else { return Ok(None) };
            let rows: ArrayRef = Arc::new(StructArray::from(batch));
            let block = path::extract(&rows, &self.segs).map_err(|problem| Error::Path {
                input: self.batches.source.clone(),
                topic: self.batches.topic.clone(),
                field: self.field.clone(),
                problem: Box::new(problem),
            })?;
            match self.width {
                Some(w) if w != block.width && !times.is_empty() => {
                    return Err(Error::WidthChange {
                        input: self.batches.source.clone(),
                        topic: self.batches.topic.clone(),
                        field: self.field.clone(),
                        width: block.width,
                        before: w,
                        row: self.batches.row - times.len(),
                    })
                }
                _ => self.width = Some(block.width),
            }
            self.values = match &mut self.encoder {
                Some(e) => e.encode(&times, &block.values, block.width),
                None => block.values,
            };
            self.times = times;
            self.pos = 0;
        }
        Ok(Some(self.times[self.pos]))
    }

    /// The values of the next sample (after a `peek` that returned a time).
    pub fn next_values(&self) -> &[f64] {
        let w = self.given_width().expect("peeked");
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
        DataType::Timestamp(TimeUnit::Nanosecond, _) => {
            Some(a.as_primitive::<arrow::datatypes::TimestampNanosecondType>().values().to_vec())
        }
        DataType::Int64 => Some(a.as_primitive::<arrow::datatypes::Int64Type>().values().to_vec()),
        DataType::Timestamp(..) => {
            let c =
                arrow::compute::cast(a, &DataType::Timestamp(TimeUnit::Nanosecond, None)).ok()?;
            timestamps(&c)
        }
        _ => None,
    }
}
