//! `taxel inspect` and `taxel ingest`: recordings to topic tables.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use taxel_ingest::ingest::IngestOptions;

use crate::output::Printer;
use crate::progress;

fn time_s(ns: Option<i64>) -> String {
    ns.map_or_else(|| "-".to_owned(), |t| format!("{:.3}", t as f64 / 1e9))
}

#[derive(Args)]
pub struct InspectArgs {
    /// A recording: an MCAP file, a ROS1 bag, a rosbag2 directory (or its metadata.yaml or .db3).
    pub file: PathBuf,
}

pub fn inspect(args: InspectArgs, out: &Printer) -> Result<()> {
    let i = taxel_ingest::inspect::inspect(&args.file).with_context(|| format!("inspecting {}", args.file.display()))?;
    out.print(&i, |i| {
        let mut t = format!(
            "{}\n  format {} (profile {:?}, written by {:?}), {:.2} MB, read from the {}\n  {} chunks, compression {}\n  {} messages over {:.3} s, {} .. {} (UNIX s)\n  {} attachments, {} metadata records\ntopics:\n",
            i.path,
            serde_json::to_value(i.format).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default(),
            i.profile,
            i.library,
            i.size as f64 / 1e6,
            i.source,
            i.chunks,
            if i.compressions.is_empty() { "-".to_owned() } else { i.compressions.join(", ") },
            i.message_count,
            i.duration_s,
            time_s(i.start_time),
            time_s(i.end_time),
            i.attachments,
            i.metadata
        );
        for tp in &i.topics {
            t += &format!(
                "  {:<28} {:>7} msgs {:>9.2} Hz  {} ({} / {})\n",
                tp.topic, tp.count, tp.rate_hz, tp.type_name, tp.schema_encoding, tp.message_encoding
            );
        }
        t.trim_end().to_owned()
    })
}

#[derive(Args)]
pub struct IngestArgs {
    /// Recordings: MCAP files, ROS1 bags, rosbag2 directories (or their metadata.yaml, or a single
    /// .db3); several files of one recording are read in order.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Output directory: recording.json and topics/<name>.parquet.
    #[arg(long)]
    pub out: PathBuf,
    /// Only these topics (comma-separated, as the recording spells them).
    #[arg(long, value_delimiter = ',')]
    pub topics: Vec<String>,
    /// Salvage damaged recordings: skip what cannot be read, record it as warnings, exit 0.
    #[arg(long)]
    pub recover: bool,
    /// Worker threads for decompression and decoding (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// `.msg` files (DIR/pkg/msg/Name.msg) for rosbag2 bags that do not embed their definitions.
    #[arg(long, value_name = "DIR")]
    pub msg_path: Option<PathBuf>,
}

pub fn ingest(args: IngestArgs, out: &Printer) -> Result<()> {
    let options = IngestOptions {
        topics: (!args.topics.is_empty()).then(|| args.topics.clone()),
        recover: args.recover,
        jobs: args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        msg_path: args.msg_path.clone(),
    };
    let bar = progress::bar(0, "ingesting", true);
    let rec = taxel_ingest::ingest::ingest(&args.files, &args.out, &options, &mut |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })
    .with_context(|| format!("ingesting {}", args.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", ")))?;
    bar.finish_and_clear();
    for w in &rec.warnings {
        eprintln!("warning: {}: {}", w.place, w.what);
    }
    out.print(&rec, |r| {
        let mut t = format!(
            "wrote {}: {} messages in {} topic tables, {} .. {} (UNIX s)\n",
            args.out.display(),
            r.message_count,
            r.tables.len(),
            time_s(r.start_time),
            time_s(r.end_time)
        );
        for tb in &r.tables {
            let raw = tb.raw_reason.as_deref().map(|w| format!("  [raw bytes: {w}]")).unwrap_or_default();
            t += &format!("  {:<32} {:>7} rows  {} ({}){raw}\n", tb.file, tb.rows, tb.type_name, tb.message_encoding);
        }
        if !r.warnings.is_empty() {
            t += &format!("{} warnings (damage skipped with --recover), listed in recording.json\n", r.warnings.len());
        }
        t.trim_end().to_owned()
    })
}

#[derive(Args)]
pub struct IngestSimArgs {
    /// A simulator log: a NumPy .npz of ep{N}_{name} arrays (Minari and D4RL HDF5 are not read yet).
    pub source: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
    /// The task string of every episode.
    #[arg(long, default_value = "simulation")]
    pub task: String,
}

pub fn ingest_sim(args: IngestSimArgs, out: &Printer) -> Result<()> {
    let is_npz = args.source.extension().is_some_and(|e| e == "npz");
    if !is_npz {
        anyhow::bail!("{}: only NumPy .npz logs are read so far (Minari and D4RL HDF5 are not)", args.source.display());
    }
    let (written, inferred) = taxel_ingest::sim::import_npz(&args.source, &args.out, &args.task)
        .with_context(|| format!("importing {}", args.source.display()))?;
    out.print(&serde_json::json!({"written": written, "inferred": inferred}), |_| {
        let mut t = format!("wrote {}: {} episodes, {} frames at {} fps ({})\ninferred:\n", written.path.display(), written.episodes, written.frames, inferred.fps, inferred.fps_from);
        for (array, column) in &inferred.columns {
            t += &format!("  {array:<16} -> {column}\n");
        }
        t += &format!("  {}", inferred.termination);
        t
    })
}
