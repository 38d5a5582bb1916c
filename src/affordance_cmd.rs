//! `taxel affordance ...` (seed 003's visuo-tactile affordances) and `taxel auroc`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use taxel_affordance::cv::{cross_validate, CvOptions, Protocol};
use taxel_affordance::exploration::ActionType;
use taxel_affordance::import::import;
use taxel_affordance::nets::Model;
use taxel_affordance::search::{search, SearchOptions};
use taxel_affordance::synth::{synth, SynthOptions};
use taxel_affordance::table::auroc_of_table;
use taxel_affordance::train::TrainOptions;
use taxel_datasets::Dataset;
use taxel_torch::DeviceChoice;

use crate::output::Printer;
use crate::progress::bar;

#[derive(Subcommand)]
pub enum AffordanceCommand {
    /// Generate the test bed of seed 003's setting: building-block objects with hidden masses.
    Synth(SynthArgs),
    /// A lab's explorations (one folder per trial) into an exploration dataset.
    Import(ImportArgs),
    /// Five-fold cross-validation of tAGN, AGN and DAP: AUROC mean ± SD, ROC curves, maps.
    Cv(CvArgs),
    /// The DQN-guided search for a manipulation point against map-only planners (Table IV).
    Search(SearchArgs),
}

#[derive(Args)]
pub struct SynthArgs {
    #[arg(long)]
    pub out: PathBuf,
    /// Object instances (shapes in turn); each is explored in its three mass configurations.
    #[arg(long, default_value_t = SynthOptions::default().objects)]
    pub objects: usize,
    /// Explorations per object and configuration.
    #[arg(long, default_value_t = SynthOptions::default().explorations)]
    pub explorations: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Args)]
pub struct ImportArgs {
    /// A folder of trial folders (image.png and record.json or record.csv each).
    pub dir: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
}

/// The affordance network's training settings (defaults sized for a CPU).
#[derive(Args)]
pub struct NetworkArgs {
    #[arg(long, default_value_t = TrainOptions::default().epochs)]
    pub epochs: usize,
    /// Channels of the tiled vectors (the paper's 64).
    #[arg(long, default_value_t = TrainOptions::default().width)]
    pub width: i64,
    /// λ of eq. 1: the attention loss's weight.
    #[arg(long, default_value_t = TrainOptions::default().attention_weight)]
    pub attention_weight: f64,
    /// Adam's learning rate (the paper's 5e-4).
    #[arg(long, default_value_t = TrainOptions::default().lr)]
    pub lr: f64,
    /// Random horizontal and vertical flips of the visual inputs.
    #[arg(long)]
    pub flips: bool,
    /// auto (a GPU when one works), cpu or cuda.
    #[arg(long, default_value = "auto")]
    pub device: String,
}

impl NetworkArgs {
    fn options(&self, seed: u64) -> TrainOptions {
        TrainOptions {
            epochs: self.epochs,
            width: self.width,
            lr: self.lr,
            attention_weight: self.attention_weight,
            flips: self.flips,
            seed,
            ..Default::default()
        }
    }
}

#[derive(Args)]
pub struct CvArgs {
    #[arg(long)]
    pub dataset: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, value_delimiter = ',', default_value = "tagn,agn,dap")]
    pub models: Vec<String>,
    /// Numbers of previous explorations to evaluate with.
    #[arg(long, value_delimiter = ',', default_value = "1,2,5")]
    pub explorations: Vec<usize>,
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// seen (mass configurations held out) or unseen (whole shapes held out).
    #[arg(long, default_value = "seen")]
    pub protocol: String,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub network: NetworkArgs,
}

#[derive(Args)]
pub struct SearchArgs {
    /// A dataset from `taxel affordance synth` (the search explores its objects).
    #[arg(long)]
    pub dataset: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
    /// The network whose maps the search starts from.
    #[arg(long, default_value = "tagn")]
    pub model: String,
    /// grasp or push_translate (or push_cw, push_ccw).
    #[arg(long, default_value = "grasp")]
    pub affordance: String,
    /// Previous explorations behind each map.
    #[arg(long, default_value_t = SearchOptions::default().explorations)]
    pub explorations: usize,
    /// Explorations a search may make.
    #[arg(long, default_value_t = SearchOptions::default().budget)]
    pub budget: usize,
    /// Transitions of logged random searches the DQN learns from.
    #[arg(long, default_value_t = SearchOptions::default().logged_steps)]
    pub logged_steps: usize,
    /// The DQN's gradient steps.
    #[arg(long, default_value_t = SearchOptions::default().train_steps)]
    pub steps: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub network: NetworkArgs,
}

#[derive(Args)]
pub struct AurocArgs {
    /// A CSV (with a header) or Parquet file.
    #[arg(long)]
    pub input: PathBuf,
    /// The column of scores (higher: more likely positive).
    #[arg(long)]
    pub score: String,
    /// The column of labels (true/false or 1/0).
    #[arg(long)]
    pub label: String,
}

fn model(name: &str) -> Result<Model> {
    Model::parse(name)
        .ok_or_else(|| taxel_affordance::Error::UnknownModel { name: name.to_owned() }.into())
}

fn open(path: &std::path::Path) -> Result<Dataset> {
    Dataset::open(path).with_context(|| format!("opening dataset {}", path.display()))
}

pub fn run(command: AffordanceCommand, out: &Printer) -> Result<()> {
    match command {
        AffordanceCommand::Synth(a) => {
            let opts =
                SynthOptions { objects: a.objects, explorations: a.explorations, seed: a.seed };
            let s =
                synth(&a.out, &opts).with_context(|| format!("generating {}", a.out.display()))?;
            out.print(&s, |s| {
                let mut t = format!(
                    "wrote {}: {} episodes (objects × 3 mass configurations), {} explorations\n",
                    s.written.path.display(),
                    s.written.episodes,
                    s.written.frames
                );
                for (action, tried, succeeded) in &s.base_rates {
                    t += &format!(
                        "  {action:<15} {succeeded:>5} of {tried:>5} succeeded ({:.1} %)\n",
                        100.0 * *succeeded as f64 / (*tried).max(1) as f64
                    );
                }
                t.trim_end().to_owned()
            })
        }
        AffordanceCommand::Import(a) => {
            let i =
                import(&a.dir, &a.out).with_context(|| format!("importing {}", a.dir.display()))?;
            out.print(&i, |i| {
                format!(
                    "wrote {}: {} trials as {} episodes, {} frames; ground-truth regions: {}",
                    i.written.path.display(),
                    i.trials,
                    i.episodes,
                    i.written.frames,
                    if i.with_regions { "yes" } else { "no (AUROC at the executed points only)" }
                )
            })
        }
        AffordanceCommand::Cv(a) => {
            let ds = open(&a.dataset)?;
            let opts = CvOptions {
                models: a.models.iter().map(|m| model(m)).collect::<Result<_>>()?,
                explorations: a.explorations.clone(),
                folds: a.folds,
                protocol: a.protocol.parse::<Protocol>()?,
                seed: a.seed,
                train: a.network.options(a.seed),
            };
            let device = a.network.device.parse::<DeviceChoice>()?.resolve()?;
            let pb = bar((opts.folds * opts.models.len()) as u64, "cross-validating", false);
            let report = cross_validate(&ds, &opts, &a.out, device, &mut |done, _, what| {
                pb.set_position(done as u64);
                pb.set_message(what.to_owned());
            })
            .with_context(|| format!("cross-validating on {}", a.dataset.display()))?;
            pb.finish_and_clear();
            out.print(&report, |r| {
                format!(
                    "{}\nfolds, models, ROC curves and maps in {}",
                    r.markdown.trim_end(),
                    r.run.display()
                )
            })
        }
        AffordanceCommand::Search(a) => {
            let ds = open(&a.dataset)?;
            let affordance = ActionType::parse(&a.affordance).ok_or_else(|| {
                anyhow::anyhow!(
                    "no affordance {:?} (grasp, push_translate, push_cw, push_ccw)",
                    a.affordance
                )
            })?;
            let opts = SearchOptions {
                model: model(&a.model)?,
                affordance,
                explorations: a.explorations,
                budget: a.budget,
                logged_steps: a.logged_steps,
                train_steps: a.steps,
                seed: a.seed,
                network: a.network.options(a.seed),
            };
            let device = a.network.device.parse::<DeviceChoice>()?.resolve()?;
            let pb = bar(4, "searching", false);
            let report = search(&ds, &opts, &a.out, device, &mut |what| {
                pb.inc(1);
                pb.set_message(what.to_owned());
            })
            .with_context(|| format!("the search on {}", a.dataset.display()))?;
            pb.finish_and_clear();
            out.print(&report, |r| {
                format!(
                    "{}\nthe affordance network, logged searches, DQN run and report in {}",
                    r.markdown.trim_end(),
                    r.run.display()
                )
            })
        }
    }
}

pub fn auroc(a: AurocArgs, out: &Printer) -> Result<()> {
    let r = auroc_of_table(&a.input, &a.score, &a.label)?;
    out.print(&r, |r| {
        format!(
            "AUROC {:.6} ({} positives, {} negatives; {} ROC points)",
            r.auroc,
            r.positives,
            r.negatives,
            r.roc.fpr.len()
        )
    })
}
