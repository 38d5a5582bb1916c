//! The `taxel` command line: argument parsing, progress and printing. Every subcommand is one call
//! into a library crate.

mod output;
mod progress;

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "taxel", version, about = "Tactile robot recordings to replay buffers and offline learners")]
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
    /// Report the linked libtorch, its threads and the CUDA devices it can use.
    Doctor,
}

fn main() -> std::process::ExitCode {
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
        Command::Doctor => {
            let report = taxel_features::torch::report();
            out.print(&report, |r| {
                format!(
                    "libtorch {} ({}) at {}\nthreads: {}\nCUDA: {} ({} devices, cuDNN {})",
                    r.libtorch_version.as_deref().unwrap_or("of unknown version"),
                    r.variant.as_deref().unwrap_or("unknown build"),
                    r.libtorch_dir,
                    r.threads,
                    if r.cuda_available { "available" } else { "not available" },
                    r.cuda_devices,
                    if r.cudnn_available { "available" } else { "not available" },
                )
            })
        }
    }
}
