//! The ingest pipeline: container events in, topic tables out. Each unit (chunk) is expanded and
//! decoded on a worker as soon as it is read (a unit that defines or uses a schema or channel
//! not yet registered is decoded once its batch's are); batches of bounded size are given
//! to their tables in file order, and a batch's Parquet encoding runs in the background on the
//! same workers while the reading thread reads the next batch and the workers expand and decode
//! it, so that neither the reading nor the slowest task of one step leaves the workers waiting.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;
use rustc_hash::{FxHashMap, FxHashSet};

use crate::container::{ChannelDef, Event, Expanded, Item, Place, SchemaDef, UnitError};
use crate::decode::DecodeError;
use crate::error::{Damage, Error};
use crate::msglib::MsgLibrary;
use crate::tables::{EncodeJob, SortedRows, TableKey, TableRows, TableSet, TableShape};
use taxel_topics::recording::{AttachmentInfo, MetadataInfo, Phases, Warning};
use taxel_topics::{ChannelRef, WorkClock};

/// What to ingest and how.
pub struct IngestOptions {
    pub topics: Option<Vec<String>>,
    pub recover: bool,
    pub jobs: usize,
    /// Message definitions (`pkg/msg/Name.msg`, `pkg/srv/Name.srv` anywhere below it: a ROS
    /// install, a source tree) that take precedence over the recording's own.
    pub msg_path: Option<PathBuf>,
}

/// Bytes of compressed units decoded together: bounds memory, keeps every core busy.
const BATCH_BYTES: u64 = 8 << 20;
const BATCH_UNITS: usize = 256;

/// A unit read and already expanding (and decoding) on a worker, while the reading thread reads
/// the next.
struct PendingUnit {
    place: Place,
    ready: std::sync::mpsc::Receiver<ReadyUnit>,
    /// What the worker sent, once taken.
    got: Option<ReadyUnit>,
}

impl PendingUnit {
    /// Whether the worker is done with the unit, without waiting for it.
    fn is_ready(&mut self) -> bool {
        if self.got.is_none() {
            self.got = self.ready.try_recv().ok();
        }
        self.got.is_some()
    }

    /// The worker's result, waited for.
    fn take(self) -> (Place, ReadyUnit) {
        let got = self
            .got
            .unwrap_or_else(|| self.ready.recv().expect("an expanding unit sends its result"));
        (self.place, got)
    }
}

/// A unit expanded on a worker, and decoded there too when it defined and used no schema or
/// channel that was not yet registered.
struct ReadyUnit {
    expanded: Result<Expanded, UnitError>,
    decoded: Option<(DecodedUnit, Arc<DecodeContext>)>,
}

/// What messages decode against: the schemas, channels and tables' shapes as they stood when a
/// unit was read. A unit decoded against a context that is no longer current is decoded again.
struct DecodeContext {
    schemas: FxHashSet<u32>,
    channels: FxHashMap<u32, Option<usize>>,
    shapes: Vec<TableShape>,
}

impl DecodeContext {
    /// Whether a unit's messages decode against this context alone: it defines no schema or
    /// channel this context lacks (the first definition of an id is the one kept, so a repeated
    /// one changes nothing: a bag repeats its connections in every chunk that uses them, an MCAP
    /// chunk may too) and refers to none it lacks.
    fn covers(&self, x: &Expanded) -> bool {
        x.items.iter().all(|item| match item {
            Item::Message(m) => self.channels.contains_key(&m.channel),
            Item::Channel(c) => self.channels.contains_key(&c.id),
            Item::Schema { id, .. } => self.schemas.contains(id),
        })
    }
}

/// Per input file: its schemas and channels, by the ids the file uses.
#[derive(Default)]
struct FileRegistry {
    schemas: HashMap<u32, SchemaDef>,
    /// Channel id → table index, or None when the channel's topic is not wanted. Looked up once
    /// per message: hashed with Fx, not SipHash (ids come from the file, but a file that
    /// collides them only slows its own ingest).
    channels: FxHashMap<u32, Option<usize>>,
}

/// Definitions a file holds apart from where they first stand (an MCAP summary's copies of its
/// schemas and channels). Under `--recover` they define the ids whose first definition was in a
/// unit that is lost, so that the messages of the intact units still find their channel.
#[derive(Default)]
pub struct SpareDefinitions {
    pub schemas: HashMap<u32, SchemaDef>,
    pub channels: HashMap<u32, ChannelDef>,
    /// Where the units they speak for start in the file (a summary's chunk indexes).
    pub units: FxHashSet<u64>,
}

pub struct Pipeline<'a> {
    pub tables: TableSet,
    options: &'a IngestOptions,
    out: PathBuf,
    /// The `--jobs` workers: expanding, decoding and Parquet encoding all run on them.
    pub pool: Arc<rayon::ThreadPool>,
    pub library: MsgLibrary,
    input: usize,
    has_publish_time: bool,
    registry: FileRegistry,
    spare: SpareDefinitions,
    /// Under `--recover`, messages of channels no definition names, per channel of the input:
    /// where the first stood and how many. One warning per channel, not one per message.
    unknown_channels: std::collections::BTreeMap<u32, (Place, u64)>,
    /// The encoding of the batch before, running in the background.
    encoding: Background,
    /// The batch being read: its units expanding on the workers.
    pending: Vec<PendingUnit>,
    pending_bytes: u64,
    /// The full batch before it, given to the tables once the workers are done with every unit
    /// of it and with the encoding before it, or, waiting for them, once the next batch is full
    /// too or a flush (a definition, the next input, the end) asks for it. Given sooner (once a
    /// few units of the next were expanding), the pipeline waited for the encoding while a worker
    /// had run out of units. Memory is up to three batches (encoding, sealed, being read): a little
    /// more peak RSS, for a faster ingest with two workers (measured: docs/benchmarks.md).
    sealed: Vec<PendingUnit>,
    /// Worker time spent expanding units, all of them so far, and decoding them.
    expand_clock: WorkClock,
    decode_clock: WorkClock,
    /// The current decode context; None once a schema, a channel or a table's shape changed.
    context: Option<Arc<DecodeContext>>,
    pub warnings: Vec<Warning>,
    pub attachments: Vec<AttachmentInfo>,
    pub metadata: Vec<MetadataInfo>,
    pub messages: u64,
    pub skipped: u64,
    pub start_time: Option<i64>,
    pub end_time: Option<i64>,
    pub topics_seen: Vec<String>,
    pub phases: Phases,
}

/// Messages of one unit, decoded per table.
struct DecodedUnit {
    rows: Vec<(usize, SortedRows)>,
    failures: Vec<(usize, DecodeError)>,
    /// A table whose decoded columns did not make a record batch of its schema.
    unbatched: Option<(usize, arrow::error::ArrowError)>,
    unknown_channels: Vec<u32>,
    skipped: u64,
}

impl<'a> Pipeline<'a> {
    pub fn new(out: &Path, options: &'a IngestOptions) -> Result<Self, Error> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(options.jobs.max(1))
            .build()
            .map_err(|source| Error::Threads { jobs: options.jobs, source })?
            .into();
        Ok(Self {
            tables: TableSet::new(out)?,
            options,
            out: out.to_owned(),
            pool,
            library: MsgLibrary::open(options.msg_path.as_deref())?,
            input: 0,
            has_publish_time: true,
            registry: FileRegistry::default(),
            spare: SpareDefinitions::default(),
            unknown_channels: Default::default(),
            encoding: Background(Encoding::Idle),
            pending: Vec::new(),
            pending_bytes: 0,
            sealed: Vec::new(),
            expand_clock: WorkClock::default(),
            decode_clock: WorkClock::default(),
            context: None,
            warnings: Vec::new(),
            attachments: Vec::new(),
            metadata: Vec::new(),
            messages: 0,
            skipped: 0,
            start_time: None,
            end_time: None,
            topics_seen: Vec::new(),
            phases: Phases::default(),
        })
    }

    /// Starts the next input file; its ids are its own.
    pub fn begin_input(&mut self, index: usize, has_publish_time: bool) -> Result<(), Error> {
        self.end_input()?;
        self.input = index;
        self.has_publish_time = has_publish_time;
        self.registry = FileRegistry::default();
        self.spare = SpareDefinitions::default();
        self.context = None;
        Ok(())
    }

    /// Gives the input's units to the tables and warns of the messages whose channel no
    /// definition named, one warning per channel.
    pub fn end_input(&mut self) -> Result<(), Error> {
        self.flush()?;
        for (channel, (place, messages)) in std::mem::take(&mut self.unknown_channels) {
            self.damage(&place, Damage::UnknownChannel { channel, messages }, Some(messages))?;
        }
        Ok(())
    }

    /// Definitions to fall back on for the current input (see [`SpareDefinitions`]).
    pub fn spare_definitions(&mut self, spare: SpareDefinitions) {
        self.spare = spare;
    }

    pub fn push(&mut self, event: Event) -> Result<(), Error> {
        if matches!(event, Event::Schema { .. } | Event::Channel(_)) {
            // The units read before a definition (an MCAP summary's, a bag's index section's)
            // may define schemas and channels of their own, earlier in the file: they go to the
            // tables first, so that tables are made (and named, and first definitions win) in
            // file order, not in the order of the batches or of a race with the workers.
            self.flush()?;
        }
        match event {
            Event::Schema { id, schema } => self.add_schema(id, schema),
            Event::Channel(c) => self.add_channel(c)?,
            Event::Unit { place, bytes, expand } => {
                // Expanded and decoded as soon as read: the workers decompress and decode while
                // the reading thread reads the rest of the batch, instead of the whole batch after
                // it was read (faster with one worker and with two; measured: docs/benchmarks.md).
                let (sent, ready) = std::sync::mpsc::sync_channel(1);
                let (expand_clock, decode_clock, context) =
                    (self.expand_clock.clone(), self.decode_clock.clone(), self.context());
                self.pool.spawn(move || {
                    let expanded = expand_clock.time(expand);
                    let decoded = match &expanded {
                        Ok(x) if context.covers(x) => Some((
                            decode_clock
                                .time(|| decode_unit(x, &context.channels, &context.shapes)),
                            context,
                        )),
                        _ => None,
                    };
                    // The pipeline takes this unless an error ended the ingest.
                    let _ = sent.send(ReadyUnit { expanded, decoded });
                });
                self.pending.push(PendingUnit { place, ready, got: None });
                self.pending_bytes += bytes;
                // Given once it waits for nothing: until then the reading thread goes on reading the
                // next batch, and the workers expanding it, while the batch before encodes.
                if !self.sealed.is_empty() && self.sealed_is_ready() && self.encoding.is_done() {
                    self.give_sealed()?;
                }
                if self.pending_bytes >= BATCH_BYTES || self.pending.len() >= BATCH_UNITS {
                    self.seal()?;
                }
            }
            Event::Attachment { name, media_type, log_time, create_time, data } => {
                let dir = self.out.join("attachments");
                std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
                let safe: String = name
                    .chars()
                    .map(|c| {
                        if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                            c
                        } else {
                            '_'
                        }
                    })
                    .collect();
                let file = format!("attachments/{:03}-{safe}", self.attachments.len());
                std::fs::write(self.out.join(&file), &data)
                    .map_err(|e| Error::io(&self.out.join(&file), e))?;
                self.attachments.push(AttachmentInfo {
                    input: self.input,
                    name,
                    media_type,
                    log_time,
                    create_time,
                    size: data.len() as u64,
                    file,
                });
            }
            Event::Metadata { name, entries } => {
                self.metadata.push(MetadataInfo { input: self.input, name, entries })
            }
        }
        Ok(())
    }

    fn add_schema(&mut self, id: u32, schema: SchemaDef) {
        if let std::collections::hash_map::Entry::Vacant(e) = self.registry.schemas.entry(id) {
            e.insert(schema);
            self.context = None;
        }
    }

    fn add_channel(&mut self, c: ChannelDef) -> Result<(), Error> {
        if self.registry.channels.contains_key(&c.id) {
            return Ok(());
        }
        if !self.topics_seen.contains(&c.topic) {
            self.topics_seen.push(c.topic.clone());
        }
        let wanted = self.options.topics.as_ref().is_none_or(|t| t.iter().any(|w| w == &c.topic));
        let table = if wanted {
            let schema = match c.schema_id {
                0 => None,
                id => {
                    Some(self.registry.schemas.get(&id).cloned().ok_or_else(|| Error::Damaged {
                        place: format!("channel {} ({})", c.id, c.topic),
                        damage: Damage::UnknownSchema { schema: id },
                    })?)
                }
            };
            let (schema, provenance) = self.library.resolve(schema, &c.message_encoding)?;
            let key = TableKey {
                topic: c.topic.clone(),
                schema,
                message_encoding: c.message_encoding.clone(),
            };
            let channel = ChannelRef { input: self.input, id: c.id, metadata: c.metadata.clone() };
            Some(self.tables.table_for(key, channel, self.has_publish_time, provenance)?)
        } else {
            None
        };
        self.registry.channels.insert(c.id, table);
        self.context = None;
        Ok(())
    }

    /// Defines `channel` from the spare definitions when nothing defined it before and they speak
    /// for the unit at `unit`.
    fn add_spare_channel(&mut self, channel: u32, unit: u64) -> Result<(), Error> {
        if self.registry.channels.contains_key(&channel) || !self.spare.units.contains(&unit) {
            return Ok(());
        }
        let Some(c) = self.spare.channels.remove(&channel) else { return Ok(()) };
        if let Some(schema) = self.spare.schemas.get(&c.schema_id) {
            self.add_schema(c.schema_id, schema.clone());
        }
        self.add_channel(c)
    }

    /// Gives every unit read so far to the tables.
    pub fn flush(&mut self) -> Result<(), Error> {
        self.seal()?;
        self.give_sealed()
    }

    /// Ends the batch being read: the one sealed before it goes to the tables first.
    fn seal(&mut self) -> Result<(), Error> {
        self.give_sealed()?;
        self.sealed = std::mem::take(&mut self.pending);
        self.pending_bytes = 0;
        Ok(())
    }

    /// Whether the workers are done with every unit of the sealed batch (each unit asked until
    /// one is not; the answers are kept).
    fn sealed_is_ready(&mut self) -> bool {
        self.sealed.iter_mut().all(PendingUnit::is_ready)
    }

    /// Takes the sealed units (expanded and mostly decoded on the workers as they were read),
    /// decodes the rest in parallel, beside the encoding of the batch before if it still runs,
    /// gives their rows to the tables in order, and starts their encoding in the background.
    fn give_sealed(&mut self) -> Result<(), Error> {
        if self.sealed.is_empty() {
            return Ok(());
        }
        let units = std::mem::take(&mut self.sealed);
        let started = Instant::now();
        let pool = Arc::clone(&self.pool);
        // Waited for here, not on a worker: a worker waiting could hold up the very task it awaits.
        let (places, ready): (Vec<Place>, Vec<ReadyUnit>) =
            units.into_iter().map(PendingUnit::take).unzip();
        let decoded = self.register_and_decode(&places, ready);
        self.phases.expand = self.expand_clock.seconds();
        self.phases.decode = self.decode_clock.seconds();
        self.wait_for_encoding()?;
        self.phases.workers += started.elapsed().as_secs_f64();
        let mut decoded = decoded?;
        let started = Instant::now();
        // Units in file order: each table's rows of the batch are put in log-time order below,
        // equal times in file order (chunks need not be stored in time order).
        decoded.sort_by_key(|(i, _)| *i);
        let mut by_table: BTreeMap<usize, Vec<SortedRows>> = BTreeMap::new();
        for (i, unit) in decoded {
            let place = &places[i];
            for &channel in &unit.unknown_channels {
                if !self.options.recover {
                    let damage = Damage::UnknownChannel { channel, messages: 1 };
                    return Err(Error::Damaged { place: place.to_string(), damage });
                }
                self.unknown_channels.entry(channel).or_insert_with(|| (place.clone(), 0)).1 += 1;
            }
            for (table, what) in &unit.failures {
                // Table names are final only once every channel is known: the topic names it.
                let topic = self.tables.tables[*table].info.topic.clone();
                self.tables.tables[*table].info.undecodable_messages += 1;
                let problem = what.to_string();
                self.damage(place, Damage::Undecodable { topic, problem }, Some(1))?;
            }
            if let Some((table, source)) = unit.unbatched {
                return Err(Error::Columns {
                    topic: self.tables.tables[table].info.topic.clone(),
                    source,
                });
            }
            self.skipped += unit.skipped;
            for (table, rows) in unit.rows {
                self.messages += rows.batch.num_rows() as u64;
                self.start_time = Some(self.start_time.map_or(rows.first, |s| s.min(rows.first)));
                self.end_time = Some(self.end_time.map_or(rows.last, |e| e.max(rows.last)));
                by_table.entry(table).or_default().push(rows);
            }
        }
        for (table, parts) in by_table {
            let parts = SortedRows::in_order(parts).map_err(|source| Error::Columns {
                topic: self.tables.tables[table].info.topic.clone(),
                source,
            })?;
            for rows in parts {
                if self.tables.starts_run(table, &rows) {
                    // The run being closed encodes what it holds first, on the workers.
                    let tables = &mut self.tables;
                    pool.install(|| tables.append(table, rows))?;
                } else {
                    self.tables.append(table, rows)?;
                }
            }
        }
        self.phases.append += started.elapsed().as_secs_f64();
        // The batch encodes while the reading thread reads the next one and the workers expand it.
        let mut job = self.tables.take_pending()?;
        let (done, result) = std::sync::mpsc::channel();
        self.pool.spawn(move || {
            let outcome = job.run();
            // The pipeline waits for this unless it is gone (an error ended the ingest).
            let _ = done.send((job, outcome));
        });
        self.encoding = Background(Encoding::Running(result));
        Ok(())
    }

    /// Waits for the batch encoding in the background and gives the tables their files back.
    pub fn wait_for_encoding(&mut self) -> Result<(), Error> {
        let Some((job, outcome)) = self.encoding.wait() else { return Ok(()) };
        self.tables.restore(job);
        outcome
    }

    /// Registers the schemas and channels defined inside the expanded units, in file order, and
    /// decodes the units not decoded early against the current context; their decoded rows, by
    /// the units' index in the batch.
    fn register_and_decode(
        &mut self,
        places: &[Place],
        ready: Vec<ReadyUnit>,
    ) -> Result<Vec<(usize, DecodedUnit)>, Error> {
        // Channels defined inside units apply from there on: register them in file order first.
        let mut good: Vec<(usize, Expanded)> = Vec::with_capacity(ready.len());
        let mut early: Vec<Option<(DecodedUnit, Arc<DecodeContext>)>> =
            Vec::with_capacity(ready.len());
        for (i, unit) in ready.into_iter().enumerate() {
            match unit.expanded {
                Ok(mut x) => {
                    for loss in std::mem::take(&mut x.lost) {
                        self.damage(&places[i], Damage::Unit(loss.what), loss.messages)?;
                    }
                    // A unit decoded on its worker defines nothing new (`DecodeContext::covers`; the
                    // registry only gains ids, and keeps an id's first definition): its thousands
                    // of messages need no second look here, on the pipeline's thread.
                    if unit.decoded.is_none() {
                        for item in &x.items {
                            match item {
                                Item::Schema { id, schema } => {
                                    self.add_schema(*id, (**schema).clone())
                                }
                                Item::Channel(c) => self.add_channel((**c).clone())?,
                                Item::Message(m) => {
                                    self.add_spare_channel(m.channel, places[i].offset)?
                                }
                            }
                        }
                    }
                    good.push((i, x));
                    early.push(unit.decoded);
                }
                Err(what) => self.damage(&places[i], Damage::Unit(what), None)?,
            }
        }
        let mut decoded = self.decode(&good, early);
        if self.demote_misfits(&decoded) {
            decoded = self.decode(&good, Vec::new());
        }
        Ok(decoded)
    }

    /// The current decode context, made anew after a change.
    fn context(&mut self) -> Arc<DecodeContext> {
        if let Some(c) = &self.context {
            return c.clone();
        }
        let shapes = (0..self.tables.tables.len()).map(|t| self.tables.shape(t)).collect();
        let context = Arc::new(DecodeContext {
            schemas: self.registry.schemas.keys().copied().collect(),
            channels: self.registry.channels.clone(),
            shapes,
        });
        self.context = Some(context.clone());
        context
    }

    /// The units decoded against the current context: those decoded early against it as they
    /// are, the others (`early` may be shorter than `good`) decoded now, in parallel on the
    /// workers. The workers get a task from here only when a unit is left to decode: it queues
    /// behind every unit read since, and the reading thread, waiting for it, reads none.
    fn decode(
        &mut self,
        good: &[(usize, Expanded)],
        mut early: Vec<Option<(DecodedUnit, Arc<DecodeContext>)>>,
    ) -> Vec<(usize, DecodedUnit)> {
        let context = self.context();
        early.resize_with(good.len(), || None);
        let current: Vec<Option<DecodedUnit>> = early
            .into_iter()
            .map(|done| {
                done.filter(|(_, against)| Arc::ptr_eq(against, &context)).map(|(unit, _)| unit)
            })
            .collect();
        let clock = &self.decode_clock;
        let decoded = |((i, x), done): (&(usize, Expanded), Option<DecodedUnit>)| {
            (
                *i,
                done.unwrap_or_else(|| {
                    clock.time(|| decode_unit(x, &context.channels, &context.shapes))
                }),
            )
        };
        if current.iter().all(Option::is_some) {
            return good.iter().zip(current).map(decoded).collect();
        }
        self.pool.install(|| good.par_iter().zip(current).map(decoded).collect())
    }

    /// A table whose every message so far fails to decode has a definition that does not fit
    /// its data (a placeholder, another version of the type): it keeps the raw bytes and the
    /// reason instead. True when a table was demoted, so the batch is decoded again.
    fn demote_misfits(&mut self, decoded: &[(usize, DecodedUnit)]) -> bool {
        let mut first_failure: HashMap<usize, &DecodeError> = HashMap::new();
        let mut decoded_any: Vec<usize> = Vec::new();
        for (_, unit) in decoded {
            for (t, e) in &unit.failures {
                first_failure.entry(*t).or_insert(e);
            }
            decoded_any.extend(unit.rows.iter().map(|(t, _)| *t));
        }
        let mut misfits: Vec<(usize, String)> = Vec::new();
        for (&t, e) in &first_failure {
            let table = &self.tables.tables[t];
            if table.info.rows == 0
                && table.info.undecodable_messages == 0
                && table.codec.raw_reason().is_none()
                && !decoded_any.contains(&t)
            {
                let name = if table.info.type_name.is_empty() {
                    table.info.topic.clone()
                } else {
                    table.info.type_name.clone()
                };
                misfits.push((t, format!("the definition of {name} does not fit its messages (every one fails: {e}); pass --msg-path with the right .msg files to decode them")));
            }
        }
        for (t, reason) in &misfits {
            self.tables.demote_to_raw(*t, reason.clone());
            self.context = None;
        }
        !misfits.is_empty()
    }

    /// Damage stops the ingest, unless `--recover` asked to skip it with a warning.
    pub fn damage(
        &mut self,
        place: &Place,
        damage: Damage,
        messages_lost: Option<u64>,
    ) -> Result<(), Error> {
        if !self.options.recover {
            return Err(Error::Damaged { place: place.to_string(), damage });
        }
        let what = damage.to_string();
        self.warnings.push(Warning { place: place.to_string(), what, messages_lost });
        Ok(())
    }
}

/// A batch's encoding on the workers; dropping it waits for a running job, so that an ingest
/// ended by an error leaves no worker writing into its output.
struct Background(Encoding);

enum Encoding {
    Idle,
    Running(std::sync::mpsc::Receiver<(EncodeJob, Result<(), Error>)>),
    /// What the job sent, taken without waiting and not yet waited for.
    Done(EncodeJob, Result<(), Error>),
}

impl Background {
    /// Whether no encoding is left to wait for, without waiting.
    fn is_done(&mut self) -> bool {
        if let Encoding::Running(running) = &self.0 {
            match running.try_recv() {
                Ok((job, outcome)) => self.0 = Encoding::Done(job, outcome),
                Err(_) => return false,
            }
        }
        true
    }

    /// The job and its outcome, waited for, if one was started.
    fn wait(&mut self) -> Option<(EncodeJob, Result<(), Error>)> {
        match std::mem::replace(&mut self.0, Encoding::Idle) {
            Encoding::Idle => None,
            Encoding::Running(running) => {
                Some(running.recv().expect("the encoding job sends its outcome before it ends"))
            }
            Encoding::Done(job, outcome) => Some((job, outcome)),
        }
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        // Not `wait`: a job gone without a word must not panic here, during another's unwinding.
        if let Encoding::Running(running) = &self.0 {
            let _ = running.recv();
        }
    }
}

/// Decodes a unit's messages into per-table rows, then makes each table's record batch (sorted
/// by log time), all on the worker.
fn decode_unit(
    x: &Expanded,
    channels: &FxHashMap<u32, Option<usize>>,
    shapes: &[TableShape],
) -> DecodedUnit {
    let mut rows: Vec<(usize, TableRows)> = Vec::new();
    // Table → its place in `rows`.
    let mut slot: Vec<Option<usize>> = vec![None; shapes.len()];
    let mut out = DecodedUnit {
        rows: Vec::new(),
        failures: Vec::new(),
        unbatched: None,
        unknown_channels: Vec::new(),
        skipped: 0,
    };
    let messages: Vec<&crate::container::RawMessage> = x
        .items
        .iter()
        .filter_map(|i| if let Item::Message(m) = i { Some(m) } else { None })
        .collect();
    for (mi, m) in messages.iter().enumerate() {
        let table = match channels.get(&m.channel) {
            None => {
                out.unknown_channels.push(m.channel);
                continue;
            }
            Some(None) => {
                out.skipped += 1;
                continue;
            }
            Some(Some(t)) => *t,
        };
        let s = *slot[table].get_or_insert_with(|| {
            rows.push((table, shapes[table].new_rows()));
            rows.len() - 1
        });
        let codec = &shapes[table].codec;
        let r = &mut rows[s].1;
        match codec.decode(&x.buffer[m.data.clone()], &mut r.body) {
            Ok(()) => {
                r.log_time.push(m.log_time);
                r.publish_time.push(m.publish_time.unwrap_or(m.log_time));
                r.kept.push(mi);
                if r.kept.len() == 1 {
                    // As many rows as the last unit held, but no more than messages of this one's
                    // size fit in the unit: a large message after many small ones reserves no
                    // more than the unit's bytes.
                    let fit = x.buffer.len() / m.data.len().max(1);
                    r.reserve(shapes[table].rows_per_unit().min(fit).saturating_sub(1));
                }
            }
            Err(what) => {
                out.failures.push((table, what));
                // Rebuild this table's rows without the failed message: builders cannot shrink.
                let kept = std::mem::take(&mut r.kept);
                let mut fresh = TableRows::new(codec);
                for &k in &kept {
                    let km = messages[k];
                    codec
                        .decode(&x.buffer[km.data.clone()], &mut fresh.body)
                        .expect("decoded before");
                    fresh.log_time.push(km.log_time);
                    fresh.publish_time.push(km.publish_time.unwrap_or(km.log_time));
                }
                fresh.kept = kept;
                *r = fresh;
            }
        }
    }
    for (table, r) in rows {
        shapes[table].set_rows_per_unit(r.log_time.len());
        match shapes[table].sorted(r) {
            Ok(Some(sorted)) => out.rows.push((table, sorted)),
            Ok(None) => {}
            Err(e) => out.unbatched = Some((table, e)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::container::RawMessage;

    fn unit(items: Vec<Item>) -> Expanded {
        Expanded { buffer: Vec::new(), items, lost: Vec::new() }
    }

    fn schema(id: u32) -> Item {
        Item::Schema {
            id,
            schema: Box::new(SchemaDef {
                name: "std_msgs/String".into(),
                encoding: "ros1msg".into(),
                data: b"string data".to_vec(),
            }),
        }
    }

    fn channel(id: u32) -> Item {
        Item::Channel(Box::new(ChannelDef {
            id,
            schema_id: id,
            topic: format!("/topic{id}"),
            message_encoding: "ros1".into(),
            metadata: Vec::new(),
        }))
    }

    fn message(channel: u32) -> Item {
        Item::Message(RawMessage {
            channel,
            log_time: 0,
            publish_time: None,
            sequence: None,
            data: 0..0,
        })
    }

    #[test]
    fn a_unit_that_repeats_known_definitions_decodes_against_the_context_alone() {
        // Channel 1 is known and wanted, channel 2 known and not wanted: a bag chunk repeats the
        // connections it uses before their messages.
        let context = DecodeContext {
            schemas: [1, 2].into_iter().collect(),
            channels: [(1, Some(0)), (2, None)].into_iter().collect(),
            shapes: Vec::new(),
        };
        assert!(context.covers(&unit(vec![
            schema(1),
            channel(1),
            message(1),
            schema(2),
            channel(2),
            message(2),
            message(1)
        ])));
        assert!(context.covers(&unit(vec![message(2)])));
    }

    #[test]
    fn a_unit_that_defines_or_uses_anything_new_waits_for_the_registry() {
        let context = DecodeContext {
            schemas: [1].into_iter().collect(),
            channels: [(1, Some(0))].into_iter().collect(),
            shapes: Vec::new(),
        };
        assert!(!context.covers(&unit(vec![schema(3), message(1)])), "a new schema");
        assert!(!context.covers(&unit(vec![channel(3), message(1)])), "a new channel");
        assert!(
            !context.covers(&unit(vec![message(1), message(3)])),
            "a message on a channel not yet defined"
        );
    }
}
