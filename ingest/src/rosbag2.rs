//! rosbag2 bags: `metadata.yaml` (versions up to 9), split files, sqlite3 storage (`.db3`, with the
//! `message_definitions` table or `.msg` files from `--msg-path`), per-file or per-message zstd
//! compression. MCAP storage files are read by the MCAP reader.

use std::path::{Path, PathBuf};

use rusqlite::{Connection, OpenFlags};

use crate::container::{
    ChannelDef, Event, Expanded, Item, Loss, Place, RawMessage, SchemaDef, UnitError,
};
use crate::error::Error;
use crate::msglib::{service_of_event, MsgLibrary};
use crate::sqlite_pages::{self, Leaves, MessageColumns, PageError, PageFile};

/// Bytes of a messages table's pages (and their overflow) per unit of work: small enough that the
/// pages a worker has taken apart are still in its core's cache when it decodes their messages
/// (larger units made taking rows apart markedly slower; measured: docs/benchmarks.md).
const UNIT_BYTES: u64 = 1 << 20;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Storage {
    Sqlite3,
    Mcap,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct BagInfo {
    pub version: Option<u64>,
    pub storage: Storage,
    pub files: Vec<PathBuf>,
    pub compression_format: String,
    pub compression_mode: String,
    /// QoS profiles and type hashes per topic, from metadata.yaml.
    #[serde(skip)]
    pub topic_metadata: Vec<(String, Vec<(String, String)>)>,
    /// The serialization format metadata.yaml declares per topic.
    #[serde(skip)]
    pub topic_formats: Vec<(String, String)>,
    /// Said of the bag as a whole: metadata.yaml was absent (the split files were taken from
    /// the folder).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

fn yaml_str(v: &serde_yaml::Value, k: &str) -> String {
    v.get(k).and_then(|x| x.as_str()).unwrap_or("").to_owned()
}

impl BagInfo {
    /// Adds what metadata.yaml knows of a channel's topic (QoS profiles, type hash) to its metadata.
    pub fn annotate(&self, channel: &mut ChannelDef) {
        if let Some((_, entries)) = self.topic_metadata.iter().find(|(t, _)| t == &channel.topic) {
            for (k, v) in entries {
                if !channel.metadata.iter().any(|(key, _)| key == k) {
                    channel.metadata.push((k.clone(), v.clone()));
                }
            }
        }
    }
}

/// The bag a path names: a bag directory, its `metadata.yaml`, or a single `.db3` / `.mcap` file.
pub fn open(path: &Path) -> Result<BagInfo, Error> {
    let (dir, meta_file) = if path.is_dir() && !path.join("metadata.yaml").exists() {
        return without_metadata(path);
    } else if path.is_dir() {
        (path.to_owned(), path.join("metadata.yaml"))
    } else if path.file_name().is_some_and(|n| n == "metadata.yaml") {
        (path.parent().unwrap_or(Path::new(".")).to_owned(), path.to_owned())
    } else {
        let storage = if path.extension().is_some_and(|e| e == "mcap") {
            Storage::Mcap
        } else {
            Storage::Sqlite3
        };
        return Ok(BagInfo { storage, files: vec![path.to_owned()], ..BagInfo::bare() });
    };
    let text = std::fs::read_to_string(&meta_file).map_err(|e| Error::io(&meta_file, e))?;
    let doc: serde_yaml::Value = serde_yaml::from_str(&text)
        .map_err(|e| Error::malformed(&meta_file, 0, "rosbag2 metadata YAML", e.to_string()))?;
    let info = doc.get("rosbag2_bagfile_information").ok_or_else(|| {
        Error::malformed(&meta_file, 0, "a rosbag2_bagfile_information mapping", "something else")
    })?;
    let version = info.get("version").and_then(|v| v.as_u64());
    if version.is_some_and(|v| v > 9) {
        return Err(Error::malformed(
            &meta_file,
            0,
            "metadata version 9 or older",
            format!("version {}", version.unwrap_or(0)),
        ));
    }
    let storage = match yaml_str(info, "storage_identifier").as_str() {
        "sqlite3" => Storage::Sqlite3,
        "mcap" => Storage::Mcap,
        other => {
            return Err(Error::malformed(
                &meta_file,
                0,
                "storage sqlite3 or mcap",
                format!("storage {other:?}"),
            ))
        }
    };
    let files: Vec<PathBuf> = info
        .get("relative_file_paths")
        .and_then(|v| v.as_sequence())
        .map(|s| s.iter().filter_map(|p| p.as_str()).map(|p| dir.join(p)).collect())
        .unwrap_or_default();
    if files.is_empty() {
        return Err(Error::malformed(&meta_file, 0, "relative_file_paths", "none"));
    }
    let mut topic_metadata = Vec::new();
    let mut topic_formats = Vec::new();
    for t in
        info.get("topics_with_message_count").and_then(|v| v.as_sequence()).into_iter().flatten()
    {
        let Some(m) = t.get("topic_metadata") else { continue };
        let format = yaml_str(m, "serialization_format");
        if !format.is_empty() {
            topic_formats.push((yaml_str(m, "name"), format));
        }
        let mut entries = Vec::new();
        for k in ["offered_qos_profiles", "type_description_hash"] {
            let v = yaml_str(m, k);
            if !v.is_empty() {
                entries.push((k.to_owned(), v));
            }
        }
        topic_metadata.push((yaml_str(m, "name"), entries));
    }
    Ok(BagInfo {
        version,
        storage,
        files,
        compression_format: yaml_str(info, "compression_format"),
        compression_mode: yaml_str(info, "compression_mode"),
        topic_metadata,
        topic_formats,
        note: None,
    })
}

impl BagInfo {
    fn bare() -> Self {
        Self {
            version: None,
            storage: Storage::Sqlite3,
            files: Vec::new(),
            compression_format: String::new(),
            compression_mode: String::new(),
            topic_metadata: Vec::new(),
            topic_formats: Vec::new(),
            note: None,
        }
    }
}

/// A bag folder without metadata.yaml (the input of `ros2 bag reindex`): its `.mcap` or `.db3`
/// files in the order of the split index rosbag2 appends to their names (`bag_2` before `bag_10`).
fn without_metadata(dir: &Path) -> Result<BagInfo, Error> {
    let listing = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut files: Vec<PathBuf> =
        listing.flatten().map(|e| e.path()).filter(|p| p.is_file()).collect();
    let count =
        |ext: &str| files.iter().filter(|p| p.extension().is_some_and(|e| e == ext)).count();
    let (storage, ext) = match (count("mcap"), count("db3")) {
        (0, 0) => {
            return Err(Error::malformed(
                dir,
                0,
                "a rosbag2 bag folder (metadata.yaml, or .mcap / .db3 files)",
                "neither",
            ))
        }
        (m, d) if m > 0 && d > 0 => {
            return Err(Error::malformed(
                dir,
                0,
                "the files of one bag (all .mcap or all .db3)",
                "both kinds",
            ))
        }
        (m, _) if m > 0 => (Storage::Mcap, "mcap"),
        _ => (Storage::Sqlite3, "db3"),
    };
    files.retain(|p| p.extension().is_some_and(|e| e == ext));
    let split_index = |p: &PathBuf| {
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let digits: String = stem
            .chars()
            .rev()
            .take_while(char::is_ascii_digit)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        (stem[..stem.len() - digits.len()].to_owned(), digits.parse::<u64>().unwrap_or(0))
    };
    files.sort_by_key(split_index);
    let note = format!("no metadata.yaml: the folder's {} .{ext} files were read in the order of their split index", files.len());
    Ok(BagInfo { storage, files, note: Some(note), ..BagInfo::bare() })
}

/// Events of one `.db3` file: its topics (with definitions), then messages in units of the
/// messages table's leaf pages, in rowid order (the order of rosbag2's `id INTEGER PRIMARY KEY`).
pub struct Db3Events {
    path: PathBuf,
    queued: std::collections::VecDeque<Event>,
    pages: std::sync::Arc<PageFile>,
    /// The reading thread's handle for the leaf pages it reads in runs.
    stream: std::fs::File,
    leaves: Leaves,
    columns: MessageColumns,
    per_message_zstd: bool,
    /// Damage met after the pages of the last unit: the next event.
    failed: Option<Error>,
    /// The payload bytes of the overflowing rows read so far.
    overflowing: u64,
    finished: bool,
}

/// (pages the header declares, whole pages present, page size) when a database file is shorter
/// than its header says: a truncated file, which SQLite refuses to read at all.
fn truncation(path: &Path) -> Result<Option<(u64, u64, u64)>, Error> {
    use std::io::Read;
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let mut bytes = [0u8; 100];
    let read = file.read_exact(&mut bytes);
    if read.is_err() || !bytes.starts_with(b"SQLite format 3\0") {
        return Err(Error::WrongMagic {
            path: path.to_owned(),
            format: "a rosbag2 .db3 file",
            magic: "an SQLite database",
            head: bytes[..8].to_vec(),
        });
    }
    let page = sqlite_pages::page_size(&bytes)
        .map_err(|found| Error::PageSize { path: path.to_owned(), found })? as u64;
    let declared = u32::from_be_bytes(bytes[28..32].try_into().expect("4 bytes")) as u64;
    let present = len / page;
    if present == 0 {
        return Err(Error::malformed(
            path,
            0,
            "an SQLite database of one page at least",
            format!("{len} bytes"),
        ));
    }
    Ok((declared > present).then_some((declared, present, page)))
}

impl Db3Events {
    /// Opens a `.db3`. A truncated file is an error; with `recover` a copy in `scratch` whose
    /// header declares only the pages present is read instead, up to the first missing page, and
    /// the second value says so.
    pub fn open(
        path: &Path,
        info: &BagInfo,
        library: &MsgLibrary,
        recover: bool,
        scratch: &Path,
    ) -> Result<(Self, Option<String>), Error> {
        let mut note = None;
        let mut readable = path.to_owned();
        if let Some((declared, present, page)) = truncation(path)? {
            let truncated = Error::DatabaseTruncated {
                path: path.to_owned(),
                declared,
                present,
                page_size: page,
            };
            if !recover {
                return Err(truncated);
            }
            let mut bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
            bytes.truncate((present * page) as usize);
            bytes[28..32].copy_from_slice(&(present as u32).to_be_bytes());
            std::fs::create_dir_all(scratch).map_err(|e| Error::io(scratch, e))?;
            readable = scratch.join(path.file_name().unwrap_or_default());
            std::fs::write(&readable, bytes).map_err(|e| Error::io(&readable, e))?;
            note =
                Some(format!("{}; rows are read up to the first missing page", truncated.detail()));
        }
        let mut wal = path.as_os_str().to_owned();
        wal.push("-wal");
        let wal = PathBuf::from(wal);
        let log_bytes = std::fs::metadata(&wal).map_or(0, |m| m.len());
        if log_bytes > 0 {
            // An unclean stop left committed pages in the log: SQLite would fold them into the
            // database on opening, so a copy of both is read and the originals stay as they are.
            std::fs::create_dir_all(scratch).map_err(|e| Error::io(scratch, e))?;
            if readable == path {
                let copy = scratch.join(path.file_name().unwrap_or_default());
                std::fs::copy(path, &copy).map_err(|e| Error::io(&copy, e))?;
                readable = copy;
            }
            let mut copy_wal = readable.as_os_str().to_owned();
            copy_wal.push("-wal");
            std::fs::copy(&wal, &copy_wal).map_err(|e| Error::io(Path::new(&copy_wal), e))?;
            let what = format!("{} holds {log_bytes} bytes of write-ahead log (the recorder did not stop cleanly): read from a copy with the log applied, the originals unchanged", wal.display());
            note = Some(note.map_or(what.clone(), |n| format!("{n}; {what}")));
        }
        let mut events = Self::open_readable(&readable, info, library, log_bytes > 0)?;
        events.path = path.to_owned();
        Ok((events, note))
    }

    fn open_readable(
        path: &Path,
        info: &BagInfo,
        library: &MsgLibrary,
        scratch_copy: bool,
    ) -> Result<Self, Error> {
        let sql = |e: rusqlite::Error| {
            Error::malformed(path, 0, "a rosbag2 sqlite3 database", e.to_string())
        };
        let conn = open_unchanged(path, scratch_copy).map_err(sql)?;
        let has_table = |name: &str| -> Result<bool, Error> {
            conn.query_row(
                "SELECT count(*) FROM sqlite_master WHERE type='table' AND name=?1",
                [name],
                |r| r.get::<_, i64>(0),
            )
            .map(|n| n > 0)
            .map_err(sql)
        };
        if !has_table("topics")? || !has_table("messages")? {
            return Err(Error::malformed(
                path,
                0,
                "the rosbag2 tables topics and messages",
                "a database without them",
            ));
        }
        let mut definitions: Vec<(String, String, String)> = Vec::new();
        if has_table("message_definitions")? {
            let mut st = conn.prepare("SELECT topic_type, encoding, encoded_message_definition FROM message_definitions").map_err(sql)?;
            let rows = st
                .query_map([], |r| {
                    Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?, r.get::<_, String>(2)?))
                })
                .map_err(sql)?;
            for r in rows {
                definitions.push(r.map_err(sql)?);
            }
        }
        // Newer schemas keep QoS profiles and type hashes in the topics table too.
        let columns = column_names(&conn, "topics").map_err(sql)?;
        let optional: Vec<&str> = ["offered_qos_profiles", "type_description_hash"]
            .into_iter()
            .filter(|c| columns.iter().any(|x| x == c))
            .collect();
        // id, name, type, serialization format, and the optional columns present (name, value)
        type TopicRow = (i64, String, String, String, Vec<(String, String)>);
        let mut topics: Vec<TopicRow> = Vec::new();
        {
            let extra: String = optional.iter().map(|c| format!(", {c}")).collect();
            let mut st = conn
                .prepare(&format!(
                    "SELECT id, name, type, serialization_format{extra} FROM topics ORDER BY id"
                ))
                .map_err(sql)?;
            let rows = st
                .query_map([], |r| {
                    let mut meta = Vec::new();
                    for (i, c) in optional.iter().enumerate() {
                        let v: Option<String> = r.get(4 + i)?;
                        if let Some(v) = v.filter(|v| !v.is_empty()) {
                            meta.push(((*c).to_owned(), v));
                        }
                    }
                    Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, meta))
                })
                .map_err(sql)?;
            for r in rows {
                topics.push(r.map_err(sql)?);
            }
        }
        let mut missing = Vec::new();
        let mut queued = std::collections::VecDeque::new();
        for (id, name, type_name, format, table_meta) in &topics {
            // A service event's definition is its service's `.srv` text (rosbag2 stores it so).
            let service = service_of_event(type_name);
            let found = definitions
                .iter()
                .find(|(t, _, d)| (t == type_name || Some(t) == service.as_ref()) && !d.is_empty())
                .map(|(_, enc, text)| (enc.clone(), text.clone()));
            // No definition in the file: the pipeline takes it from --msg-path or taxel's
            // standard set; a service event without one is kept as raw bytes.
            let known_elsewhere = |dialect| {
                service.is_some()
                    || library.shipped(type_name, dialect).is_some()
                    || library.from_msg_path(type_name, dialect).is_ok_and(|d| d.is_some())
            };
            if found.is_none()
                && format == "cdr"
                && !known_elsewhere(crate::msgdef::Dialect::Ros2)
                && !missing.contains(type_name)
            {
                missing.push(type_name.clone());
            }
            let (encoding, text) = found.unwrap_or_default();
            // The format metadata.yaml declares for the topic is the bag's word on it.
            let format =
                info.topic_formats.iter().find(|(t, _)| t == name).map_or(format, |(_, f)| f);
            // Schema id 0 means "no schema" to the pipeline; topic ids may start at 0.
            let Some((channel_id, schema_id)) =
                u32::try_from(*id).ok().and_then(|c| Some((c, c.checked_add(1)?)))
            else {
                return Err(Error::TopicId { path: path.to_owned(), id: *id });
            };
            let mut channel = ChannelDef {
                id: channel_id,
                schema_id: 0,
                topic: name.clone(),
                message_encoding: format.clone(),
                metadata: table_meta.clone(),
            };
            info.annotate(&mut channel);
            queued.push_back(Event::Schema {
                id: schema_id,
                schema: SchemaDef { name: type_name.clone(), encoding, data: text.into_bytes() },
            });
            channel.schema_id = schema_id;
            queued.push_back(Event::Channel(channel));
        }
        if !missing.is_empty() {
            return Err(Error::MissingDefinitions { path: path.to_owned(), types: missing });
        }
        let root: i64 = conn
            .query_row(
                "SELECT rootpage FROM sqlite_master WHERE type='table' AND name='messages'",
                [],
                |r| r.get(0),
            )
            .map_err(sql)?;
        let names = column_names(&conn, "messages").map_err(sql)?;
        let column = |name: &str| names.iter().position(|n| n == name);
        let Some(columns) = column("topic_id")
            .zip(column("timestamp"))
            .zip(column("data"))
            .map(|((topic, time), data)| MessageColumns { topic, time, data })
        else {
            return Err(Error::malformed(
                path,
                0,
                "a messages table with the columns topic_id, timestamp and data",
                format!("the columns {}", names.join(", ")),
            ));
        };
        if scratch_copy {
            // The rows are read from the database file's pages: the log's pages go there first.
            let busy: i64 =
                conn.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |r| r.get(0)).map_err(sql)?;
            if busy != 0 {
                return Err(Error::malformed(
                    path,
                    0,
                    "a write-ahead log that can be applied",
                    "a database busy in another process",
                ));
            }
        }
        drop(conn);
        let pages = std::sync::Arc::new(PageFile::open(path)?);
        let root = u32::try_from(root)
            .map_err(|_| Error::malformed(path, 0, "the messages table's root page", root))?;
        let leaves = Leaves::new(pages.clone(), root);
        let stream = pages.stream().map_err(|e| Error::io(path, e))?;
        let per_message_zstd = info.compression_mode.eq_ignore_ascii_case("message")
            && info.compression_format == "zstd";
        Ok(Self {
            path: path.to_owned(),
            queued,
            pages,
            stream,
            leaves,
            columns,
            per_message_zstd,
            failed: None,
            overflowing: 0,
            finished: false,
        })
    }

    /// The next unit: leaf pages read in runs until they and the data overflowing from them hold
    /// UNIT_BYTES. Their rows are taken apart on a worker. Damage met on this thread (an interior
    /// page, a page past the file's end) ends the file's rows after the pages read before it.
    fn next_unit(&mut self) -> Result<Option<Event>, Error> {
        let page_size = self.pages.page_size();
        let (mut unit, mut numbers, mut overflow) =
            (Vec::with_capacity(UNIT_BYTES as usize), Vec::new(), 0);
        while (unit.len() as u64 + overflow) < UNIT_BYTES {
            let room = (UNIT_BYTES - unit.len() as u64 - overflow) as usize / page_size;
            let at = unit.len();
            let read = self.leaves.next_run(room.max(1)).and_then(|run| match run {
                Some(run) => {
                    self.pages.append(&mut self.stream, run.clone(), &mut unit).map(|()| Some(run))
                }
                None => Ok(None),
            });
            let run = match read {
                Ok(Some(run)) => run,
                Ok(None) => break,
                Err(e) if numbers.is_empty() => return Err(self.page_error(e)),
                Err(e) => {
                    unit.truncate(at);
                    self.failed = Some(self.page_error(e));
                    break;
                }
            };
            // Counted page by page: a run of leaves whose rows overflow to megabytes each ends
            // where the unit is full, and the rest goes back for the next unit.
            let mut kept = 0;
            for (number, page) in run.clone().zip(unit[at..].chunks_exact(page_size)) {
                let page_overflow = sqlite_pages::overflowing_bytes(&self.pages, number, page);
                // Rows' payloads cannot hold more than the file unless their overflow chains are
                // shared or loop: each row would then be a copy of the file.
                self.overflowing += page_overflow;
                if self.overflowing > self.pages.capacity() {
                    let what = format!("{} bytes of overflowing rows by this page in a file of {} (overflow chains shared or looping)", self.overflowing, self.pages.capacity());
                    self.failed = Some(Error::malformed(
                        &self.path,
                        self.pages.offset(number),
                        format!("page {number}: rows that fit in the file"),
                        what,
                    ));
                    break;
                }
                overflow += page_overflow;
                kept += 1;
                if (at + kept * page_size) as u64 + overflow >= UNIT_BYTES {
                    break;
                }
            }
            unit.truncate(at + kept * page_size);
            self.leaves.put_back(run.start + kept as u32..run.end);
            numbers.extend(run.start..run.start + kept as u32);
            if self.failed.is_some() {
                break;
            }
        }
        let Some(&first) = numbers.first() else { return self.failed.take().map_or(Ok(None), Err) };
        let (pages, columns, per_message_zstd) =
            (self.pages.clone(), self.columns, self.per_message_zstd);
        Ok(Some(Event::Unit {
            place: Place {
                file: self.path.clone(),
                offset: self.pages.offset(first),
                what: "messages table leaf pages, the first",
            },
            bytes: unit.len() as u64 + overflow,
            expand: Box::new(move || {
                let (rows, damage) = sqlite_pages::rows(&pages, &numbers, &mut unit, columns);
                let lost = damage
                    .into_iter()
                    .map(|d| Loss { what: UnitError::Sqlite(d.error), messages: d.rows })
                    .collect();
                let items = rows
                    .into_iter()
                    .map(|r| {
                        Item::Message(RawMessage {
                            // No topic has this id (they are checked): a message naming a
                            // topic id past u32 is one of an unknown channel, not of another.
                            channel: u32::try_from(r.topic).unwrap_or(u32::MAX),
                            log_time: r.time,
                            publish_time: None,
                            sequence: None,
                            data: r.data,
                        })
                    })
                    .collect();
                let expanded = Expanded { buffer: unit, items, lost };
                Ok(if per_message_zstd { decompress_messages(expanded) } else { expanded })
            }),
        }))
    }

    fn page_error(&self, page: PageError) -> Error {
        Error::Page { path: self.path.clone(), page }
    }
}

/// A table's column names, in their order in its records.
fn column_names(conn: &Connection, table: &str) -> rusqlite::Result<Vec<String>> {
    let mut st = conn.prepare("SELECT name FROM pragma_table_info(?1) ORDER BY cid")?;
    let names = st.query_map([table], |r| r.get(0))?.collect();
    names
}

/// Opens a database for reading without changing anything beside it: `immutable` keeps SQLite
/// from creating `-wal` and `-shm` files next to a WAL-mode bag. A scratch copy (made when a
/// write-ahead log had to be applied) is opened normally, so that SQLite can apply it.
fn open_unchanged(path: &Path, scratch_copy: bool) -> rusqlite::Result<Connection> {
    if scratch_copy {
        return Connection::open_with_flags(
            path,
            OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        );
    }
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_owned());
    let encoded: String = absolute
        .to_string_lossy()
        .bytes()
        .map(|b| {
            if b.is_ascii_alphanumeric() || b"/-_.~".contains(&b) {
                (b as char).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect();
    let flags = OpenFlags::SQLITE_OPEN_READ_ONLY
        | OpenFlags::SQLITE_OPEN_NO_MUTEX
        | OpenFlags::SQLITE_OPEN_URI;
    Connection::open_with_flags(format!("file:{encoded}?immutable=1"), flags)
}

/// The most bytes one message may decompress to: a frame that gives more is damage (or a
/// decompression bomb), not a message.
const MESSAGE_LIMIT: u64 = 1 << 30;

/// Appends the message a zstd frame holds to `out`; on an error `out` is as it was.
fn decompress_message(frame: &[u8], out: &mut Vec<u8>) -> std::io::Result<()> {
    use std::io::Read;
    let start = out.len();
    let read = zstd::stream::read::Decoder::with_buffer(frame)
        .and_then(|d| d.take(MESSAGE_LIMIT + 1).read_to_end(out));
    let result = match read {
        Ok(n) if n as u64 > MESSAGE_LIMIT => Err(std::io::Error::other(format!(
            "it decompresses to more than {MESSAGE_LIMIT} bytes"
        ))),
        Ok(_) => Ok(()),
        Err(e) => Err(e),
    };
    if result.is_err() {
        out.truncate(start);
    }
    result
}

/// Per-message compression: every message is its own zstd frame; one that does not decompress
/// is lost alone.
fn decompress_messages(unit: Expanded) -> Expanded {
    let mut out = Vec::with_capacity(unit.buffer.len() * 2);
    let (mut items, mut lost) = (Vec::with_capacity(unit.items.len()), unit.lost);
    for item in unit.items {
        if let Item::Message(mut m) = item {
            let start = out.len();
            match decompress_message(&unit.buffer[m.data.clone()], &mut out) {
                Ok(()) => {
                    m.data = start..out.len();
                    items.push(Item::Message(m));
                }
                Err(e) => {
                    let e = std::io::Error::new(
                        e.kind(),
                        format!(
                            "{e} (the message of topic id {} logged at {} ns)",
                            m.channel, m.log_time
                        ),
                    );
                    lost.push(Loss { what: UnitError::Message(e), messages: Some(1) });
                }
            }
        }
    }
    Expanded { buffer: out, items, lost }
}

impl Iterator for Db3Events {
    type Item = Result<Event, Error>;

    fn next(&mut self) -> Option<Self::Item> {
        if let Some(e) = self.queued.pop_front() {
            return Some(Ok(e));
        }
        if self.finished {
            return None;
        }
        if let Some(e) = self.failed.take() {
            self.finished = true;
            return Some(Err(e));
        }
        match self.next_unit() {
            Ok(Some(e)) => Some(Ok(e)),
            Ok(None) => {
                self.finished = true;
                None
            }
            Err(e) => {
                self.finished = true;
                Some(Err(e))
            }
        }
    }
}
