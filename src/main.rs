//! `taxel`: the data commands, and the door to `taxel-lab` for the ones with networks or
//! simulators (see the library's doc). This binary links neither libtorch nor MuJoCo.

use std::process::ExitCode;

use clap::Parser;
use taxel::cli::Cli;
use taxel::output::{self, Printer};

fn main() -> ExitCode {
    taxel::keep_freed_memory();
    let cli = Cli::parse();
    if cli.command.needs_lab() {
        return taxel::exit_code(taxel::launch::run_lab(cli.command.threads()));
    }
    output::init_logging(cli.verbose, cli.quiet);
    let out = Printer::new(cli.json, cli.quiet);
    taxel::exit_code(taxel::run_data(cli.command, &out))
}
