//! `taxel features ...`: tactile encodings applied to datasets.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use taxel_datasets::Dataset;
use taxel_features::pipeline::{apply, PipelineSpec};

use crate::output::Printer;

#[derive(Subcommand)]
pub enum FeaturesCommand {
    /// Add the columns of a feature pipeline (TOML) to a dataset, writing a new one.
    Apply(ApplyArgs),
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

pub fn run(command: FeaturesCommand, out: &Printer) -> Result<()> {
    match command {
        FeaturesCommand::Apply(args) => {
            let text = std::fs::read_to_string(&args.pipeline).with_context(|| format!("reading {}", args.pipeline.display()))?;
            let spec = PipelineSpec::from_toml(&text, &args.pipeline)?;
            let ds = Dataset::open(&args.dataset).with_context(|| format!("opening dataset {}", args.dataset.display()))?;
            let (written, fitted) = apply(spec, &ds, &args.out)?;
            let report = serde_json::json!({"written": written, "pipeline": fitted});
            out.print(&report, |_| {
                let steps: Vec<String> = fitted.steps.iter().map(|s| serde_json::to_value(s).ok().and_then(|v| v["output"].as_str().map(str::to_owned)).unwrap_or_default()).collect();
                format!("wrote {}: {} episodes, {} frames, new columns {}", written.path.display(), written.episodes, written.frames, steps.join(", "))
            })
        }
    }
}
