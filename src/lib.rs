//! The `taxel` command line, in two binaries. `taxel` parses every command ([`cli::Cli`]) and runs
//! the data commands (inspect, ingest, build, info, query, merge, features apply, relabel ...)
//! without loading libtorch or MuJoCo; for the commands with networks or simulators
//! ([`cli::Command::needs_lab`]) it runs `taxel-lab`, installed beside it, with the same
//! arguments, as git runs its subcommands. Every command is one call into a library crate.

pub mod cli;
pub mod datasets_cmd;
pub mod features_cmd;
pub mod ingest_cmd;
pub mod lab_args;
pub mod launch;
pub mod output;
pub mod progress;

use anyhow::Result;

use cli::Command;
use features_cmd::FeaturesCommand;

/// Allocator settings both binaries start with: training (tensors) and ingesting (batch buffers)
/// free and allocate megabytes at a time, which glibc would otherwise hand back to the system
/// and map again each time.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator tunables; any value is valid.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
    }
}

/// Runs a data command; the others are taxel-lab's ([`Command::needs_lab`]).
pub fn run_data(command: Command, out: &output::Printer) -> Result<()> {
    match command {
        Command::Inspect(a) => ingest_cmd::inspect(a, out),
        Command::Ingest(a) => ingest_cmd::ingest(a, out),
        Command::Build(a) => ingest_cmd::build(a, out),
        Command::Info(a) => datasets_cmd::info(a, out),
        Command::Stats(a) => datasets_cmd::stats(a, out),
        Command::Query(a) => datasets_cmd::query(a, out),
        Command::Merge(a) => datasets_cmd::merge(a, out),
        Command::Filter(a) => datasets_cmd::filter(a, out),
        Command::Split(a) => datasets_cmd::split(a, out),
        Command::Features(FeaturesCommand::Apply(a)) => features_cmd::apply_cmd(a, out),
        Command::Relabel(a) => features_cmd::relabel_cmd(a, out),
        _ => anyhow::bail!("this command runs in taxel-lab, which `taxel` starts for it"),
    }
}

/// Prints a command's error the way both binaries do: the chain of contexts on one line.
pub fn exit_code(result: Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
