//! `stability-plot`: the lecture's figures and analyses from the command line.
//!
//! With no arguments it writes every lecture figure into `figures/`. Errors print one line and
//! exit with status 2 (clap's usage errors do the same).

mod cli;
mod commands;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
