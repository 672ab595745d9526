//! `stability-plot`: the lecture's figures and analyses from the command line.
//!
//! With no arguments it writes every lecture figure into `figures/` and, inside the repository
//! (where `book/src` exists), refreshes the book's explorer files in `book/src/explorer`. A
//! command's stdout is held back until it succeeds; any failure prints one line on stderr
//! (nothing on stdout) and exits with status 2 for bad input (clap's usage errors included) or 1
//! for a run that failed.

#[path = "../shared/failure.rs"]
mod failure;
#[path = "../shared/plumbing.rs"]
mod plumbing;

/// Commands print through these: into the held-back stdout and stderr notes of [`plumbing`],
/// written only when the command succeeded (so a failing command prints nothing on stdout and
/// only its error line on stderr).
macro_rules! println {
    () => { $crate::plumbing::push("\n") };
    ($($arg:tt)*) => { $crate::plumbing::push(&format!("{}\n", format_args!($($arg)*))) };
}
/// See [`println`].
#[allow(unused_macros)]
macro_rules! print {
    ($($arg:tt)*) => { $crate::plumbing::push(&format!($($arg)*)) };
}
/// See [`println`].
#[allow(unused_macros)]
macro_rules! eprintln {
    ($($arg:tt)*) => { $crate::plumbing::note(&format!("{}\n", format_args!($($arg)*))) };
}

mod cli;
mod commands;

use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match plumbing::parse::<cli::Cli>() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    plumbing::finish(commands::run(cli).map_err(|e| (e.to_string(), e.exit_code())))
}
