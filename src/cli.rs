//! The command line both binaries parse: `taxel` runs the data commands itself and hands the
//! others to `taxel-lab` unchanged, so every command is `taxel COMMAND` and `taxel --help` lists
//! them all.

use clap::{Parser, Subcommand};

use crate::features_cmd::FeaturesCommand;
use crate::{datasets_cmd, features_cmd, ingest_cmd, lab_args};

#[derive(Parser)]
#[command(
    name = "taxel",
    bin_name = "taxel",
    version,
    about = "Tactile robot recordings to replay buffers and offline learners"
)]
pub struct Cli {
    /// More log output (-v info, -vv debug, -vvv trace).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Only errors.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Print results as JSON, for scripts.
    #[arg(long, global = true)]
    pub json: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// The main job: seed 000's retrieval in MuJoCo recorded, ingested, built, merged, trained
    /// offline and evaluated against the heuristic, and seed 003's affordances; writes REPORT.md.
    Demo(lab_args::DemoArgs),
    /// What a recording holds: format, chunks, compression, duration, topics with rates.
    Inspect(ingest_cmd::InspectArgs),
    /// Decode every message of recordings into Parquet topic tables.
    Ingest(ingest_cmd::IngestArgs),
    /// Simulator logs (Minari, D4RL HDF5, NumPy .npz/.npy) straight into a dataset.
    IngestSim(ingest_cmd::IngestSimArgs),
    /// Topic tables (or recordings) into an aligned dataset, from a spec: resampling, episodes, rewards.
    Build(ingest_cmd::BuildArgs),
    /// What a dataset holds: fps, episodes, frames, features, tasks, size.
    Info(datasets_cmd::InfoArgs),
    /// Per-feature statistics of a dataset (meta/stats.json).
    Stats(datasets_cmd::StatsArgs),
    /// SQL over a dataset's frames, episodes and tasks (polars).
    Query(datasets_cmd::QueryArgs),
    /// Concatenate datasets (seed 000's focused training), optionally sampled to a mix.
    Merge(datasets_cmd::MergeArgs),
    /// Keep the episodes (or frames) where a SQL predicate holds.
    Filter(datasets_cmd::FilterArgs),
    /// Assign episodes to k folds (stratified, grouped) and save it in the dataset.
    Split(datasets_cmd::SplitArgs),
    /// Tactile encodings: apply a feature pipeline to a dataset.
    #[command(subcommand)]
    Features(FeaturesCommand),
    /// Compute a dataset's rewards anew from a reward preset or expression, writing a new dataset.
    Relabel(features_cmd::RelabelArgs),
    /// Train an offline learner (dqn, sac, cql, iql, td3bc, rbfq, bc) from a dataset into a run directory.
    Train(lab_args::TrainArgs),
    /// How good a trained policy is: returns in a built-in environment, or the offline metrics.
    Eval(lab_args::EvalArgs),
    /// Run a behaviour policy in an environment (cartpole, pendulum, ...) and write a dataset.
    Collect(lab_args::CollectArgs),
    /// Seed 003's visuo-tactile affordances: exploration datasets, tAGN / AGN / DAP, cross-validation, search.
    #[command(subcommand)]
    Affordance(lab_args::AffordanceCommand),
    /// AUROC (Mann–Whitney, exact) and ROC curve of a score column against a label column (CSV or Parquet).
    Auroc(lab_args::AurocArgs),
    /// The MuJoCo simulator (seed 000's tactile retrieval): its objects, episodes recorded as MCAP.
    #[command(subcommand)]
    Sim(lab_args::SimCommand),
    /// Report the linked libtorch, its threads and the CUDA devices it can use.
    Doctor(lab_args::DoctorArgs),
}

impl Command {
    /// Whether the command needs libtorch, MuJoCo or HDF5 (simulator logs), and so runs in
    /// `taxel-lab`.
    pub fn needs_lab(&self) -> bool {
        matches!(
            self,
            Command::Demo(_)
                | Command::IngestSim(_)
                | Command::Features(FeaturesCommand::Ae(_))
                | Command::Train(_)
                | Command::Eval(_)
                | Command::Collect(_)
                | Command::Affordance(_)
                | Command::Auroc(_)
                | Command::Sim(_)
                | Command::Doctor(_)
        )
    }

    /// `--threads` of a command that runs networks (None: not given, or no such command).
    pub fn threads(&self) -> Option<usize> {
        use features_cmd::AeCommand;
        use lab_args::{AffordanceCommand, SimCommand};
        let args = match self {
            Command::Demo(a) => a.threads,
            Command::Train(a) => a.threads,
            Command::Eval(a) => a.threads,
            Command::Collect(a) => a.behaviour.threads,
            Command::Features(FeaturesCommand::Ae(AeCommand::Train(a))) => a.threads,
            Command::Features(FeaturesCommand::Ae(AeCommand::Encode(a))) => a.threads,
            Command::Features(FeaturesCommand::Ae(AeCommand::Report(a))) => a.threads,
            Command::Affordance(AffordanceCommand::Cv(a)) => a.network.threads,
            Command::Affordance(AffordanceCommand::Search(a)) => a.network.threads,
            Command::Sim(SimCommand::Record(a)) => a.behaviour.threads,
            Command::Doctor(a) => a.threads,
            _ => return None,
        };
        args.threads
    }
}
