//! `particles`: run a particle scene file and render its frames.
//!
//! Every failure prints one line to stderr and exits with status 2; a scene is fully parsed and
//! simulated before any file is written, so a bad scene leaves no partial output.

mod cli;
mod run;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    match run::run(cli::Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
