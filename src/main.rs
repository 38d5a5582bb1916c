//! The `taxel` command line: argument parsing, progress and printing. Every subcommand is one call
//! into a library crate.

mod affordance_cmd;
mod demo_cmd;
mod datasets_cmd;
mod features_cmd;
mod ingest_cmd;
mod output;
mod progress;
mod rl_cmd;
mod sim_cmd;

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "taxel",
    version,
    about = "Tactile robot recordings to replay buffers and offline learners"
)]
struct Cli {
    /// More log output (-v info, -vv debug, -vvv trace).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// Only errors.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Print results as JSON, for scripts.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The main job: seed 000's retrieval in MuJoCo recorded, ingested, built, merged, trained
    /// offline and evaluated against the heuristic, and seed 003's affordances; writes REPORT.md.
    Demo(demo_cmd::DemoArgs),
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
    Features(features_cmd::FeaturesCommand),
    /// Compute a dataset's rewards anew from a reward preset or expression, writing a new dataset.
    Relabel(features_cmd::RelabelArgs),
    /// Train an offline learner (dqn, sac, cql, iql, td3bc, rbfq, bc) from a dataset into a run directory.
    Train(rl_cmd::TrainArgs),
    /// How good a trained policy is: returns in a built-in environment, or the offline metrics.
    Eval(rl_cmd::EvalArgs),
    /// Run a behaviour policy in an environment (cartpole, pendulum, ...) and write a dataset.
    Collect(rl_cmd::CollectArgs),
    /// Seed 003's visuo-tactile affordances: exploration datasets, tAGN / AGN / DAP, cross-validation, search.
    #[command(subcommand)]
    Affordance(affordance_cmd::AffordanceCommand),
    /// AUROC (Mann–Whitney, exact) and ROC curve of a score column against a label column (CSV or Parquet).
    Auroc(affordance_cmd::AurocArgs),
    /// The MuJoCo simulator (seed 000's tactile retrieval): its objects, episodes recorded as MCAP.
    #[command(subcommand)]
    Sim(sim_cmd::SimCommand),
    /// Report the linked libtorch, its threads and the CUDA devices it can use.
    Doctor,
}

fn main() -> std::process::ExitCode {
    // Training (tensors) and ingesting (batch buffers) free and allocate megabytes at a time.
    taxel_torch::keep_freed_memory();
    let cli = Cli::parse();
    output::init_logging(cli.verbose, cli.quiet);
    let out = output::Printer::new(cli.json, cli.quiet);
    match run(cli.command, &out) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(command: Command, out: &output::Printer) -> Result<()> {
    match command {
        Command::Demo(a) => demo_cmd::demo(a, out),
        Command::Inspect(a) => ingest_cmd::inspect(a, out),
        Command::Ingest(a) => ingest_cmd::ingest(a, out),
        Command::IngestSim(a) => ingest_cmd::ingest_sim(a, out),
        Command::Info(a) => datasets_cmd::info(a, out),
        Command::Stats(a) => datasets_cmd::stats(a, out),
        Command::Query(a) => datasets_cmd::query(a, out),
        Command::Merge(a) => datasets_cmd::merge(a, out),
        Command::Filter(a) => datasets_cmd::filter(a, out),
        Command::Split(a) => datasets_cmd::split(a, out),
        Command::Features(c) => features_cmd::run(c, out),
        Command::Relabel(a) => features_cmd::relabel_cmd(a, out),
        Command::Build(a) => ingest_cmd::build(a, out),
        Command::Train(a) => rl_cmd::train_cmd(a, out),
        Command::Eval(a) => rl_cmd::eval_cmd(a, out),
        Command::Collect(a) => rl_cmd::collect_cmd(a, out),
        Command::Affordance(c) => affordance_cmd::run(c, out),
        Command::Auroc(a) => affordance_cmd::auroc(a, out),
        Command::Sim(c) => sim_cmd::run(c, out),
        Command::Doctor => out.print(&taxel_torch::device::report(), |r| r.to_string()),
    }
}

/// Every environment `collect`, `eval --env` and training accept: the built-in ones, and those
/// other crates register.
fn environments() -> taxel_env::Registry {
    let mut registry = taxel_env::Registry::builtin();
    taxel_sim::register(&mut registry).expect("the simulator's names are its own");
    registry
}
