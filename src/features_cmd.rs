//! `taxel features ...`: tactile encodings applied to datasets.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use taxel_datasets::Dataset;
use taxel_features::pipeline::{apply, PipelineSpec};
use taxel_features::reward::relabel::relabel;

use crate::lab_args::ThreadArgs;
use crate::output::Printer;

#[derive(Subcommand)]
pub enum FeaturesCommand {
    /// Add the columns of a feature pipeline (TOML) to a dataset, writing a new one.
    Apply(ApplyArgs),
    /// The MLP autoencoder of seed 001 (k → l → p → l → k, logistic).
    #[command(subcommand)]
    Ae(AeCommand),
}

#[derive(Subcommand)]
pub enum AeCommand {
    /// Train on a dataset column; writes AE/ae.safetensors and AE/ae.json.
    Train(AeTrainArgs),
    /// Add observation.latent (the codes) to a dataset, writing a new one.
    Encode(AeEncodeArgs),
    /// Goodness of fit (seed 001 eq. 14) on a dataset, per sample and per channel.
    Report(AeReportArgs),
}

#[derive(Args)]
pub struct AeTrainArgs {
    #[arg(long)]
    pub dataset: PathBuf,
    /// The column to compress (e.g. the 19 BioTac electrodes).
    #[arg(long)]
    pub input: String,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 10)]
    pub hidden: i64,
    #[arg(long, default_value_t = 5)]
    pub latent: i64,
    #[arg(long, default_value_t = 500)]
    pub epochs: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: i64,
    /// auto (a GPU when one works), cpu or cuda.
    #[arg(long, default_value = "auto")]
    pub device: String,
    #[command(flatten)]
    pub threads: ThreadArgs,
}

#[derive(Args)]
pub struct AeEncodeArgs {
    pub ae: PathBuf,
    pub dataset: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub threads: ThreadArgs,
}

#[derive(Args)]
pub struct AeReportArgs {
    pub ae: PathBuf,
    pub dataset: PathBuf,
    /// Draw the latent space (first two principal components) as a PNG...
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// ...coloured by this per-frame label (a scalar column, or `task`).
    #[arg(long, default_value = "task")]
    pub label: String,
    #[command(flatten)]
    pub threads: ThreadArgs,
}

#[derive(Args)]
pub struct ApplyArgs {
    /// The pipeline: [[steps]] with encoding, input, output (see the README).
    #[arg(long)]
    pub pipeline: PathBuf,
    pub dataset: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
}

fn open(path: &std::path::Path) -> Result<Dataset> {
    Dataset::open(path).with_context(|| format!("opening dataset {}", path.display()))
}

/// `taxel features apply`; `features ae` is taxel-lab's.
pub fn apply_cmd(args: ApplyArgs, out: &Printer) -> Result<()> {
    let text = std::fs::read_to_string(&args.pipeline)
        .with_context(|| format!("reading {}", args.pipeline.display()))?;
    let spec = PipelineSpec::from_toml(&text, &args.pipeline)?;
    let ds = open(&args.dataset)?;
    let (written, fitted) = apply(spec, &ds, &args.out)?;
    let report = serde_json::json!({"written": written, "pipeline": fitted});
    out.print(&report, |_| {
        let steps: Vec<String> = fitted
            .steps
            .iter()
            .map(|s| {
                serde_json::to_value(s)
                    .ok()
                    .and_then(|v| v["output"].as_str().map(str::to_owned))
                    .unwrap_or_default()
            })
            .collect();
        format!(
            "wrote {}: {} episodes, {} frames, new columns {}",
            written.path.display(),
            written.episodes,
            written.frames,
            steps.join(", ")
        )
    })
}

#[derive(Args)]
pub struct RelabelArgs {
    /// A TOML file with a `[reward]` table (a reward file, or a build spec whose reward to reuse).
    #[arg(long)]
    pub reward: PathBuf,
    pub dataset: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
}

/// `taxel relabel`: the dataset's rewards computed anew from a preset or an expression.
pub fn relabel_cmd(a: RelabelArgs, out: &Printer) -> Result<()> {
    let spec = taxel_features::reward::read_spec(&a.reward)?;
    let ds = open(&a.dataset)?;
    let r = relabel(&ds, &spec, &a.out)
        .with_context(|| format!("relabelling {}", a.dataset.display()))?;
    out.print(&r, |r| {
        format!("wrote {} with rewards from {}; {} episodes reached the goal ({} frames after it dropped)", r.written, a.reward.display(), r.goals, r.frames_dropped)
    })
}
