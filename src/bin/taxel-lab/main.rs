//! `taxel-lab`: the commands with networks (libtorch), simulators (MuJoCo) or simulator logs
//! (HDF5), which `taxel` runs with its own arguments; run directly it takes the same command line and runs every command.

mod ae;
mod affordance;
mod demo;
mod rl;
mod sim;

use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use taxel::cli::{Cli, Command};
use taxel::features_cmd::FeaturesCommand;
use taxel::output::{self, Printer};

fn main() -> ExitCode {
    let cli = Cli::parse();
    taxel::launch::ensure_wait_policy(cli.command.threads());
    taxel::keep_freed_memory();
    output::init_logging(cli.verbose, cli.quiet);
    let out = Printer::new(cli.json, cli.quiet);
    taxel::exit_code(run(cli.command, &out))
}

fn run(command: Command, out: &Printer) -> Result<()> {
    // `train` chooses once it has read its config, whose `threads` key the flag overrides.
    if !matches!(command, Command::Train(_)) {
        threads(command.threads())?;
    }
    match command {
        Command::Demo(a) => demo::demo(a, out),
        Command::IngestSim(a) => taxel::ingest_cmd::ingest_sim(a, out),
        Command::Features(FeaturesCommand::Ae(c)) => ae::run(c, out),
        Command::Train(a) => rl::train_cmd(a, out),
        Command::Eval(a) => rl::eval_cmd(a, out),
        Command::Collect(a) => rl::collect_cmd(a, out),
        Command::Affordance(c) => affordance::run(c, out),
        Command::Auroc(a) => affordance::auroc(a, out),
        Command::Sim(c) => sim::run(c, out),
        Command::Doctor(_) => out.print(&taxel_torch::device::report(), |r| r.to_string()),
        data => taxel::run_data(data, out),
    }
}

/// Every environment `collect`, `eval --env` and training accept: the built-in ones, and those
/// other crates register.
fn environments() -> taxel_env::Registry {
    let mut registry = taxel_env::Registry::builtin();
    taxel_sim::register(&mut registry).expect("the simulator's names are its own");
    registry
}

/// libtorch's threads for this run: `requested`, else OMP_NUM_THREADS, else the usable cores
/// (more than those is lowered to them, with a warning).
fn threads(requested: Option<usize>) -> Result<taxel_torch::Threads> {
    let chosen = taxel_torch::Threads::choose(requested)?.apply();
    if let Some(asked) = chosen.clamped_from {
        tracing::warn!(
            "{asked} threads asked for, but this process may use {} cores (its CPU affinity and \
             cgroup quota): using {}",
            chosen.usable,
            chosen.threads
        );
    }
    Ok(chosen)
}
