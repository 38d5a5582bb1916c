//! `taxel features ...`: tactile encodings applied to datasets.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use taxel_datasets::Dataset;
use taxel_features::autoencoder::{
    encode_dataset, report, train_on_dataset, AeConfig, Autoencoder,
};
use taxel_features::pipeline::{apply, PipelineSpec};
use taxel_features::reward::relabel::relabel;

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
}

#[derive(Args)]
pub struct AeEncodeArgs {
    pub ae: PathBuf,
    pub dataset: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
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

pub fn run(command: FeaturesCommand, out: &Printer) -> Result<()> {
    match command {
        FeaturesCommand::Ae(AeCommand::Train(a)) => {
            let ds = open(&a.dataset)?;
            let config = AeConfig {
                hidden: a.hidden,
                latent: a.latent,
                max_epochs: a.epochs,
                seed: a.seed,
                ..Default::default()
            };
            let device: taxel_torch::DeviceChoice = a.device.parse()?;
            let ae = train_on_dataset(&ds, &a.input, config, device.resolve()?, &a.out)?;
            out.print(&ae.meta, |m| {
                let r = m.record.as_ref().expect("trained");
                format!(
                    "trained {} → {} → {} on {} ({} train / {} test samples), best epoch {} of {}\n  R² (eq. 14, mean over samples): train {:.4}, test {:.4}; test MSE {:.6}\n  saved {}/ae.safetensors and ae.json",
                    m.inputs, m.config.hidden, m.config.latent, m.input, r.train_samples, r.test_samples, r.best_epoch, r.epochs, r.r2_train, r.r2_test, r.test_loss, a.out.display()
                )
            })
        }
        FeaturesCommand::Ae(AeCommand::Encode(a)) => {
            let ae = Autoencoder::load(&a.ae, tch::Device::Cpu)?;
            let ds = open(&a.dataset)?;
            let written = encode_dataset(&ae, &ds, &a.out)?;
            out.print(&written, |w| {
                format!(
                    "wrote {}: {} frames with observation.latent ({} values)",
                    w.path.display(),
                    w.frames,
                    ae.meta.config.latent
                )
            })
        }
        FeaturesCommand::Ae(AeCommand::Report(a)) => {
            let ae = Autoencoder::load(&a.ae, tch::Device::Cpu)?;
            let ds = open(&a.dataset)?;
            let r = report(&ae, &ds, a.png.as_deref(), &a.label)?;
            out.print(&r, |r| {
                let mut t = format!(
                    "{} frames of {}: R² (eq. 14, mean over samples) {:.4}\nper channel:\n",
                    r.frames, r.input, r.r2
                );
                for (i, c) in r.r2_per_channel.iter().enumerate() {
                    t += &format!("  [{i:>2}] {c:.4}\n");
                }
                if let Some(png) = &r.png {
                    t += &format!(
                        "latent space (PCA) in {}, coloured by {}:\n",
                        png.display(),
                        a.label
                    );
                    for (l, c) in &r.legend {
                        t += &format!("  #{:02x}{:02x}{:02x} {l}\n", c[0], c[1], c[2]);
                    }
                }
                t.trim_end().to_owned()
            })
        }
        FeaturesCommand::Apply(args) => {
            let text = std::fs::read_to_string(&args.pipeline)
                .with_context(|| format!("reading {}", args.pipeline.display()))?;
            let spec = PipelineSpec::from_toml(&text, &args.pipeline)?;
            let ds = Dataset::open(&args.dataset)
                .with_context(|| format!("opening dataset {}", args.dataset.display()))?;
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
    }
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
