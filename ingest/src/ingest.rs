//! `taxel ingest`: recordings to topic tables under a temporary directory, renamed into place
//! only when everything was read (or, with `--recover`, salvaged).

use std::io::Read;
use std::path::{Path, PathBuf};

use serde_json::json;

use crate::error::Error;
use crate::mcap::McapEvents;
use crate::pipeline::{Options, Pipeline};
use crate::recording::{Recording, SourceInfo, Warning};

/// Container formats, told apart by their first bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Mcap,
    Rosbag1,
    Rosbag2,
}

pub const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";
pub const ROSBAG_MAGIC: &[u8] = b"#ROSBAG V2.0\n";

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
    if head.starts_with(MCAP_MAGIC) {
        return Ok(Format::Mcap);
    }
    if head.starts_with(ROSBAG_MAGIC) {
        return Ok(Format::Rosbag1);
    }
    if head.starts_with(b"SQLite format 3\0") {
        return Ok(Format::Rosbag2);
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if n == 0 {
        return Err(Error::malformed(path, 0, "a recording", "an empty file (0 bytes)"));
    }
    let what = format!("the bytes {:02x?}", &head[..n.min(8)]);
    match ext {
        "mcap" => Err(Error::malformed(path, 0, "the MCAP magic \\x89MCAP0\\r\\n", format!("{what}: not an MCAP file"))),
        "bag" => Err(Error::malformed(path, 0, "the ROS bag header #ROSBAG V2.0", format!("{what}: not a ROS1 bag"))),
        "db3" => Err(Error::malformed(path, 0, "an SQLite database", format!("{what}: not a rosbag2 .db3 file"))),
        _ => Err(Error::malformed(path, 0, "an MCAP file, a ROS1 bag or a rosbag2 bag", what)),
    }
}

pub struct IngestOptions {
    pub topics: Option<Vec<String>>,
    pub recover: bool,
    pub jobs: usize,
}

/// Ingests `inputs` (one recording, possibly split over several files) into `out`.
pub fn ingest(inputs: &[PathBuf], out: &Path, options: &IngestOptions, progress: &mut dyn FnMut(u64, u64)) -> Result<Recording, Error> {
    if out.exists() {
        return Err(Error::OutputExists { path: out.to_owned() });
    }
    let name = out.file_name().ok_or_else(|| Error::Request(format!("{} is not a directory name", out.display())))?;
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    let tmp = parent.join(format!(".{}.taxel-partial-{}", name.to_string_lossy(), std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(tmp.join("topics")).map_err(|e| Error::io(&tmp, e))?;
    let result = ingest_into(inputs, &tmp, options, progress);
    match result {
        Ok(recording) => {
            recording.write(&tmp).map_err(|e| Error::io(&tmp.join("recording.json"), e))?;
            std::fs::rename(&tmp, out).map_err(|e| Error::io(out, e))?;
            Ok(recording)
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            Err(e)
        }
    }
}

fn ingest_into(inputs: &[PathBuf], tmp: &Path, options: &IngestOptions, progress: &mut dyn FnMut(u64, u64)) -> Result<Recording, Error> {
    let pipeline_options = Options { topics: options.topics.clone(), recover: options.recover };
    let mut pipeline = Pipeline::new(tmp, &pipeline_options, options.jobs)?;
    let mut sources = Vec::new();
    let total: u64 = inputs.iter().map(|p| std::fs::metadata(p).map_or(0, |m| m.len())).sum();
    let mut done_before = 0;
    for (index, path) in inputs.iter().enumerate() {
        let format = match detect(path) {
            Ok(f) => f,
            Err(e) if options.recover => {
                pipeline.warnings.push(Warning { place: path.display().to_string(), what: e.detail(), messages_lost: None });
                sources.push(SourceInfo { path: path.display().to_string(), format: "unknown".into(), size: 0, facts: json!({}) });
                continue;
            }
            Err(e) => return Err(e),
        };
        match format {
            Format::Mcap => {
                pipeline.begin_input(index, true)?;
                let mut events = McapEvents::open(path)?;
                let size = events.size();
                loop {
                    match events.next() {
                        None => break,
                        Some(Ok(event)) => pipeline.push(event)?,
                        Some(Err(e)) => {
                            // The rest of the file cannot be framed: keep what came before it.
                            if !options.recover {
                                return Err(e);
                            }
                            pipeline.warnings.push(Warning { place: path.display().to_string(), what: e.detail(), messages_lost: None });
                            break;
                        }
                    }
                    progress(done_before + events.position(), total);
                }
                pipeline.flush()?;
                sources.push(SourceInfo { path: path.display().to_string(), format: "mcap".into(), size, facts: serde_json::to_value(&events.facts).expect("facts serialise") });
            }
            other => {
                return Err(Error::Request(format!("{}: {other:?} recordings are not read yet", path.display())));
            }
        }
        done_before += std::fs::metadata(path).map_or(0, |m| m.len());
    }
    if let Some(wanted) = &options.topics {
        let missing: Vec<&String> = wanted.iter().filter(|t| !pipeline.topics_seen.contains(t)).collect();
        if !missing.is_empty() {
            return Err(Error::Request(format!(
                "no topic {} in the recording; its topics are: {}",
                missing.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", "),
                pipeline.topics_seen.join(", ")
            )));
        }
    }
    let Pipeline { tables, warnings, attachments, metadata, messages, skipped, start_time, end_time, .. } = pipeline;
    Ok(Recording {
        taxel_version: env!("CARGO_PKG_VERSION"),
        sources,
        message_count: messages,
        start_time,
        end_time,
        tables: tables.finish()?,
        attachments,
        metadata,
        skipped_messages: skipped,
        recovered: options.recover,
        warnings,
    })
}
