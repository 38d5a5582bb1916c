//! `taxel inspect`, `taxel ingest`, `taxel ingest-sim` and `taxel build`: recordings to topic
//! tables, simulator logs and topic tables to datasets.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use taxel_ingest::ingest::IngestOptions;
use taxel_simlog::SimOptions;

use crate::output::Printer;
use crate::progress;

fn time_s(ns: Option<i64>) -> String {
    ns.map_or_else(|| "-".to_owned(), |t| format!("{:.3}", t as f64 / 1e9))
}

#[derive(Args)]
pub struct InspectArgs {
    /// A recording: an MCAP file, a ROS1 bag, a rosbag2 directory (or its metadata.yaml or .db3).
    pub file: PathBuf,
    /// Message definitions for bags that carry none: a folder with pkg/msg/Name.msg files
    /// anywhere below it (a ROS install such as /opt/ros/humble, a source tree).
    #[arg(long, value_name = "DIR")]
    pub msg_path: Option<PathBuf>,
}

pub fn inspect(args: InspectArgs, out: &Printer) -> Result<()> {
    let i = taxel_ingest::inspect::inspect(&args.file, args.msg_path.as_deref())
        .with_context(|| format!("inspecting {}", args.file.display()))?;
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
                "  {:<28} {:>7} msgs {:>9} Hz  {} ({} / {})\n",
                tp.topic,
                tp.count,
                tp.rate_hz.map_or_else(|| "-".to_owned(), |r| format!("{r:.2}")),
                tp.type_name,
                tp.schema_encoding,
                tp.message_encoding
            );
            if let Some(d) = &tp.definition {
                t += &format!("    definition: {d}\n");
            }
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
    /// Message definitions that take precedence over the recording's (and serve bags that carry
    /// none): pkg/msg/Name.msg and pkg/srv/Name.srv files anywhere below DIR (a ROS install such
    /// as /opt/ros/humble, a source tree).
    #[arg(long, value_name = "DIR")]
    pub msg_path: Option<PathBuf>,
}

pub fn ingest(args: IngestArgs, out: &Printer) -> Result<()> {
    let options = IngestOptions {
        topics: (!args.topics.is_empty()).then(|| args.topics.clone()),
        recover: args.recover,
        jobs: args
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        msg_path: args.msg_path.clone(),
    };
    let bar = progress::bar(0, "ingesting", true);
    let rec = taxel_ingest::ingest::ingest(&args.files, &args.out, &options, &mut |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })
    .with_context(|| {
        format!(
            "ingesting {}",
            args.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", ")
        )
    })?;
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
            let raw =
                tb.raw_reason.as_deref().map(|w| format!("  [raw bytes: {w}]")).unwrap_or_default();
            t += &format!(
                "  {:<32} {:>7} rows  {} ({}){raw}\n",
                tb.file, tb.rows, tb.type_name, tb.message_encoding
            );
        }
        if !r.warnings.is_empty() {
            t += &format!(
                "{} warnings (damage skipped with --recover), listed in recording.json\n",
                r.warnings.len()
            );
        }
        t.trim_end().to_owned()
    })
}

#[derive(Args)]
pub struct IngestSimArgs {
    /// A simulator log: a Minari dataset directory (HDF5 or Arrow/Parquet backend), a D4RL-style
    /// .hdf5 file, a NumPy .npz/.npy file or a directory of .npy files.
    pub source: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
    /// A TOML map for NumPy logs: episode layout (keys, episode-axis, flat) and array → column.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// The task string of every episode (default: Minari's dataset id, the D4RL file's name, or "simulation").
    #[arg(long)]
    pub task: Option<String>,
    /// Frames per second (default: the median step of a time array, else 100).
    #[arg(long)]
    pub fps: Option<u32>,
    /// Rewards from a TOML file's `[reward]` table (a preset such as seed 004's, or an expression)
    /// instead of the log's own.
    #[arg(long)]
    pub reward: Option<PathBuf>,
}

pub fn ingest_sim(args: IngestSimArgs, out: &Printer) -> Result<()> {
    let opts = SimOptions { map: args.map, task: args.task, fps: args.fps };
    let reward = args.reward.as_deref().map(taxel_features::reward::read_spec).transpose()?;
    let result = taxel_simlog::import_rewarded(&args.source, &args.out, &opts, reward.as_ref())
        .with_context(|| format!("importing {}", args.source.display()))?;
    out.print(&result, |r| {
        let i = &r.imported;
        let mut t = format!(
            "wrote {} ({}): {} episodes ({} terminated, {} truncated), {} frames at {} fps ({})\n",
            args.out.display(),
            i.format,
            i.written.episodes,
            i.terminated,
            i.truncated,
            i.written.frames,
            i.fps,
            i.fps_from
        );
        for c in &i.columns {
            t += &format!("  {:<28} -> {:<24} {:?} {:?}\n", c.source, c.column, c.dtype, c.shape);
        }
        for n in &i.notes {
            t += &format!("  note: {n}\n");
        }
        if let (Some(rl), Some(path)) = (&r.relabelled, &args.reward) {
            t += &format!(
                "  rewards from {}: {} episodes reached the goal ({} frames after it dropped)\n",
                path.display(),
                rl.goals,
                rl.frames_dropped
            );
        }
        t.trim_end().to_owned()
    })
}

#[derive(Args)]
pub struct BuildArgs {
    /// The build spec (TOML): fps, clock, episodes, observation features, action, reward, done.
    #[arg(long)]
    pub spec: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
    /// Recordings (ingested on the fly) or directories written by `taxel ingest`, beside the spec's `inputs`.
    pub inputs: Vec<PathBuf>,
    /// `.msg` files for rosbag2 bags that do not embed their definitions.
    #[arg(long)]
    pub msg_path: Option<PathBuf>,
}

pub fn build(args: BuildArgs, out: &Printer) -> Result<()> {
    let spec = taxel_align::spec::BuildSpec::read(&args.spec)?;
    let options = IngestOptions { topics: None, recover: false, jobs: 1, msg_path: args.msg_path };
    let built = taxel_align::build(&spec, &args.inputs, &args.out, &options)
        .with_context(|| format!("building {}", args.out.display()))?;
    out.print(&built, |b| {
        let mut t = format!(
            "wrote {}: {} episodes, {} frames at {} fps\n",
            b.written.path.display(),
            b.written.episodes,
            b.written.frames,
            spec.fps
        );
        for e in &b.episodes {
            let end = if e.terminated { "terminated" } else { "truncated" };
            t += &format!(
                "  {:<40} {:<24} {:>5} frames, {end}{}\n",
                e.input,
                e.task,
                e.frames,
                if e.masked_frames > 0 {
                    format!(", {} masked", e.masked_frames)
                } else {
                    String::new()
                }
            );
        }
        for n in &b.notes {
            t += &format!("  note: {n}\n");
        }
        t.trim_end().to_owned()
    })
}
