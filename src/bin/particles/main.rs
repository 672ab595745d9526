//! `particles`: run a particle scene file and render its frames.
//!
//! A scene is fully parsed, checked against the work and memory limits, simulated and rendered
//! into a private staging folder before anything appears in `--out`; stdout is held back until
//! the run succeeded. Every failure prints one line on stderr and exits with status 2 (bad
//! input, clap's errors included) or 1 (a run that failed).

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
mod run;

use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match plumbing::parse::<cli::Cli>() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    plumbing::finish(run::run(cli).map_err(|e| (e.to_string(), e.exit_code())))
}
