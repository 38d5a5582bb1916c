//! `taxel`: the data commands, and the door to `taxel-lab` for the ones with networks or
//! simulators (see the library's doc). This binary links neither libtorch nor MuJoCo.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use taxel::cli::Cli;
use taxel::output::{self, Printer};

fn main() -> ExitCode {
    taxel::keep_freed_memory();
    let cli = Cli::parse();
    if cli.command.needs_lab() {
        return taxel::exit_code(run_lab());
    }
    output::init_logging(cli.verbose, cli.quiet);
    let out = Printer::new(cli.json, cli.quiet);
    taxel::exit_code(taxel::run_data(cli.command, &out))
}

/// `taxel-lab` beside this executable, run with this process's arguments; its exit status is
/// this one's.
fn run_lab() -> Result<()> {
    let lab = lab_path()?;
    let mut command = std::process::Command::new(&lab);
    command.args(std::env::args_os().skip(1));
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        // Replaces this process: signals, the terminal and the exit status are taxel-lab's own.
        let err = command.exec();
        Err(err).with_context(|| format!("starting {}", lab.display()))
    }
    #[cfg(not(unix))]
    {
        let status = command.status().with_context(|| format!("starting {}", lab.display()))?;
        std::process::exit(status.code().unwrap_or(1))
    }
}

fn lab_path() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("finding the taxel executable")?;
    let lab = exe.with_file_name(format!("taxel-lab{}", std::env::consts::EXE_SUFFIX));
    anyhow::ensure!(
        lab.is_file(),
        "{} is missing: the learner and simulator commands run in taxel-lab, which is built and \
         installed with taxel (cargo build builds both)",
        lab.display()
    );
    Ok(lab)
}
