//! `taxel ingest`: recordings to topic tables under a temporary directory, renamed into place
//! only when everything was read (or, with `--recover`, salvaged).

use std::io::Read;
use std::path::{Path, PathBuf};

use serde_json::json;

use crate::container::Event;
use crate::error::{Damage, Error};
use crate::mcap::McapEvents;
pub use crate::pipeline::IngestOptions;
use crate::pipeline::Pipeline;
use crate::rosbag1::BagEvents;
use crate::rosbag2::{self, Db3Events, Storage};
use taxel_storage::{Existing, Staged};
use taxel_topics::recording::{Recording, SourceInfo, Warning};

/// Container formats, told apart by their first bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Mcap,
    Rosbag1,
    Rosbag2,
}

/// The format of a recording: by magic bytes, by its extension when the magic is wrong (so that
/// the error says what it failed to be), a directory with `metadata.yaml` is a rosbag2 bag.
pub fn detect(path: &Path) -> Result<Format, Error> {
    if path.is_dir() || path.file_name().is_some_and(|n| n == "metadata.yaml") {
        return Ok(Format::Rosbag2);
    }
    let mut head = [0u8; 16];
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let n = f.read(&mut head).map_err(|e| Error::io(path, e))?;
    let head = &head[..n];
    if head.starts_with(crate::mcap::MAGIC) {
        return Ok(Format::Mcap);
    }
    if head.starts_with(crate::rosbag1::MAGIC) {
        return Ok(Format::Rosbag1);
    }
    if head.starts_with(b"SQLite format 3\0") {
        return Ok(Format::Rosbag2);
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if n == 0 {
        return Err(Error::EmptyFile { path: path.to_owned(), expected: "a recording" });
    }
    let head = head[..n.min(8)].to_vec();
    let (format, magic) = match ext {
        "mcap" => ("an MCAP file", "the MCAP magic \\x89MCAP0\\r\\n"),
        "bag" => ("a ROS1 bag", "the ROS bag header #ROSBAG V2.0"),
        "db3" => ("a rosbag2 .db3 file", "an SQLite database"),
        _ => {
            let found = format!("the bytes {head:02x?}");
            let expected = "an MCAP file, a ROS1 bag or a rosbag2 bag";
            return Err(Error::malformed(path, 0, expected, found));
        }
    };
    Err(Error::WrongMagic { path: path.to_owned(), format, magic, head })
}

/// Events read ahead of the pipeline: a few units, so that reading the file overlaps decoding and
/// encoding what came before while memory stays bounded.
const READ_AHEAD: usize = 8;

/// Feeds one file's events to the pipeline, read on a thread of their own. An error that stops
/// the framing of the file is fatal, or with `--recover` a warning that keeps what came before it.
/// `position` says how far into the file the reader is, for `progress`.
fn drive<I: Iterator<Item = Result<Event, Error>> + Send>(
    pipeline: &mut Pipeline,
    path: &Path,
    events: &mut I,
    recover: bool,
    position: fn(&I) -> u64,
    progress: &mut dyn FnMut(u64),
) -> Result<(), Error> {
    std::thread::scope(|scope| {
        let (sender, received) = std::sync::mpsc::sync_channel(READ_AHEAD);
        scope.spawn(move || {
            while let Some(event) = events.next() {
                // A closed channel means the pipeline stopped: so does the reading.
                if sender.send((event, position(events))).is_err() {
                    break;
                }
            }
        });
        for (event, at) in received {
            match event {
                Ok(event) => pipeline.push(event)?,
                Err(e) if recover => {
                    pipeline.warnings.push(Warning {
                        place: path.display().to_string(),
                        what: e.detail(),
                        messages_lost: None,
                    });
                    break;
                }
                Err(e) => return Err(e),
            }
            progress(at);
        }
        pipeline.flush()
    })
}

/// Ingests `inputs` (one recording, possibly split over several files) into `out`.
pub fn ingest(
    inputs: &[PathBuf],
    out: &Path,
    options: &IngestOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Recording, Error> {
    let staged = Staged::dir(out, Existing::Refuse)?;
    std::fs::create_dir_all(staged.path().join("topics"))
        .map_err(|e| Error::io(staged.path(), e))?;
    let recording = ingest_into(inputs, staged.path(), options, progress)?;
    recording.write(staged.path())?;
    staged.commit()?;
    Ok(recording)
}

fn ingest_into(
    inputs: &[PathBuf],
    tmp: &Path,
    options: &IngestOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Recording, Error> {
    let mut pipeline = Pipeline::new(tmp, options)?;
    let mut sources = Vec::new();
    let total: u64 = inputs.iter().map(|p| std::fs::metadata(p).map_or(0, |m| m.len())).sum();
    let mut done_before = 0;
    for path in inputs {
        let format = match detect(path) {
            Ok(f) => f,
            Err(e) if options.recover => {
                pipeline.warnings.push(Warning {
                    place: path.display().to_string(),
                    what: e.detail(),
                    messages_lost: None,
                });
                sources.push(SourceInfo {
                    path: path.display().to_string(),
                    format: "unknown".into(),
                    size: 0,
                    facts: json!({}),
                });
                continue;
            }
            Err(e) => return Err(e),
        };
        match format {
            Format::Mcap => {
                drive_mcap(&mut pipeline, path, path, None, &mut sources, options, &mut |p| {
                    progress(done_before + p, total)
                })?
            }
            Format::Rosbag1 => {
                pipeline.begin_input(sources.len(), false)?;
                let mut events = BagEvents::open(path, options.recover)?;
                if let Some(e) = events.index_damage.take() {
                    pipeline.warnings.push(Warning {
                        place: path.display().to_string(),
                        what: format!("{}; read by a linear scan of the chunks", e.detail()),
                        messages_lost: None,
                    });
                }
                drive(
                    &mut pipeline,
                    path,
                    &mut events,
                    options.recover,
                    BagEvents::position,
                    &mut |p| progress(done_before + p, total),
                )?;
                sources.push(SourceInfo {
                    path: path.display().to_string(),
                    format: "rosbag1".into(),
                    size: events.size(),
                    facts: json!(events.facts),
                });
            }
            Format::Rosbag2 => {
                let bag = rosbag2::open(path)?;
                if let Some(note) = &bag.note {
                    pipeline.warnings.push(Warning {
                        place: path.display().to_string(),
                        what: note.clone(),
                        messages_lost: None,
                    });
                }
                for file in &bag.files {
                    if !file.exists() {
                        let damage = Damage::MissingFile { file: file.clone() };
                        let what = damage.to_string();
                        if !options.recover {
                            let place = path.display().to_string();
                            return Err(Error::Damaged { place, damage });
                        }
                        pipeline.warnings.push(Warning {
                            place: path.display().to_string(),
                            what: format!(
                                "{what}: its messages are lost, the other files were read"
                            ),
                            messages_lost: None,
                        });
                        continue;
                    }
                    let (readable, copy) = decompressed_copy(file, &bag, tmp)?;
                    match bag.storage {
                        Storage::Mcap => drive_mcap(
                            &mut pipeline,
                            file,
                            &readable,
                            Some(&bag),
                            &mut sources,
                            options,
                            &mut |_| {},
                        )?,
                        Storage::Sqlite3 => {
                            pipeline.begin_input(sources.len(), false)?;
                            let scratch = tmp.join(".salvage");
                            let (mut events, note) = Db3Events::open(
                                &readable,
                                &bag,
                                &pipeline.library,
                                options.recover,
                                &scratch,
                            )?;
                            if let Some(what) = note {
                                pipeline.warnings.push(Warning {
                                    place: file.display().to_string(),
                                    what,
                                    messages_lost: None,
                                });
                            }
                            drive(
                                &mut pipeline,
                                file,
                                &mut events,
                                options.recover,
                                |_| 0,
                                &mut |_| {},
                            )?;
                        }
                    }
                    if let Some(copy) = copy {
                        let _ = std::fs::remove_file(&copy);
                        let _ = std::fs::remove_dir(copy.parent().expect("has a parent"));
                    }
                    let _ = std::fs::remove_dir_all(tmp.join(".salvage"));
                    if bag.storage == Storage::Sqlite3 {
                        let size = std::fs::metadata(file).map_or(0, |m| m.len());
                        sources.push(SourceInfo {
                            path: file.display().to_string(),
                            format: "rosbag2".into(),
                            size,
                            facts: json!(bag),
                        });
                    }
                }
            }
        }
        done_before += std::fs::metadata(path).map_or(0, |m| m.len());
    }
    pipeline.end_input()?;
    if let Some(wanted) = &options.topics {
        let missing: Vec<&String> =
            wanted.iter().filter(|t| !pipeline.topics_seen.contains(t)).collect();
        if !missing.is_empty() {
            return Err(Error::NoTopic {
                missing: missing.into_iter().cloned().collect(),
                topics: pipeline.topics_seen.clone(),
            });
        }
    }
    pipeline.wait_for_encoding()?;
    let Pipeline {
        tables,
        warnings,
        attachments,
        metadata,
        messages,
        skipped,
        start_time,
        end_time,
        mut phases,
        pool,
        ..
    } = pipeline;
    let finishing = std::time::Instant::now();
    let clock = tables.encode_clock();
    let tables = pool.install(|| tables.finish())?;
    phases.finish = finishing.elapsed().as_secs_f64();
    phases.encode = clock.seconds();
    Ok(Recording {
        taxel_version: env!("CARGO_PKG_VERSION").to_owned(),
        sources,
        message_count: messages,
        start_time,
        end_time,
        tables,
        attachments,
        metadata,
        skipped_messages: skipped,
        recovered: options.recover,
        warnings,
        phases,
    })
}

/// Reads an MCAP file (`shown` names it, `readable` is where its bytes are) and, under
/// `--recover`, every MCAP recording concatenated after its end; without it, bytes after the end
/// magic are an error, since a second recording's messages would silently go missing.
fn drive_mcap(
    pipeline: &mut Pipeline,
    shown: &Path,
    readable: &Path,
    bag: Option<&rosbag2::BagInfo>,
    sources: &mut Vec<SourceInfo>,
    options: &IngestOptions,
    progress: &mut dyn FnMut(u64),
) -> Result<(), Error> {
    let mut start = 0;
    loop {
        pipeline.begin_input(sources.len(), true)?;
        if options.recover && start == 0 {
            pipeline.spare_definitions(crate::mcap::summary_definitions(readable, bag)?);
        }
        let mut events = McapEvents::open_at(readable, start, bag.cloned())?;
        drive(pipeline, shown, &mut events, options.recover, McapEvents::position, progress)?;
        let path = match start {
            0 => shown.display().to_string(),
            _ => format!("{} (the recording from byte {start})", shown.display()),
        };
        let facts = match bag {
            Some(bag) => json!({ "mcap": events.facts, "bag": bag }),
            None => json!(events.facts),
        };
        let format = if bag.is_some() { "rosbag2" } else { "mcap" };
        sources.push(SourceInfo { path, format: format.into(), size: events.size(), facts });
        let Some(trailing) = events.trailing()? else { return Ok(()) };
        let place = format!("{} at byte {}", shown.display(), trailing.offset);
        if !options.recover {
            return Err(Error::Damaged { place, damage: trailing.damage() });
        }
        if !trailing.another_recording {
            pipeline.warnings.push(Warning {
                place,
                what: format!("{}: ignored", trailing.damage()),
                messages_lost: None,
            });
            return Ok(());
        }
        pipeline.warnings.push(Warning {
            place,
            what: format!("{}: its messages were read too", trailing.damage()),
            messages_lost: None,
        });
        start = trailing.offset;
    }
}

/// A file of a bag compressed whole (`compression_mode: FILE`) is decompressed beside the output
/// first; the copy is removed with the temporary output directory.
fn decompressed_copy(
    file: &Path,
    bag: &rosbag2::BagInfo,
    tmp: &Path,
) -> Result<(PathBuf, Option<PathBuf>), Error> {
    // Files of a FILE-compressed bag are named `x.db3.zstd`; the copy is `x.db3`.
    if !(bag.compression_mode.eq_ignore_ascii_case("file") && bag.compression_format == "zstd") {
        return Ok((file.to_owned(), None));
    }
    let name = file.file_stem().map(|s| s.to_owned()).unwrap_or_default();
    let copy = tmp.join(".decompressed").join(name);
    std::fs::create_dir_all(copy.parent().expect("has a parent"))
        .map_err(|e| Error::io(&copy, e))?;
    let src = std::fs::File::open(file).map_err(|e| Error::io(file, e))?;
    let mut dst = std::fs::File::create(&copy).map_err(|e| Error::io(&copy, e))?;
    zstd::stream::copy_decode(src, &mut dst)
        .map_err(|e| Error::malformed(file, 0, "a zstd-compressed bag file", e.to_string()))?;
    Ok((copy.clone(), Some(copy)))
}
