//! What both binaries share around their commands: stdout held back until a command succeeds,
//! one-line error messages (clap's included) and the exit codes (2 bad input, 1 failed run).
//!
//! Included by `#[path]` from each binary's `main.rs`, which also shadows `println!`/`print!`
//! with [`push`] and `eprintln!` with [`note`], so that a command's output reaches stdout (and
//! its notes stderr) only when the whole command succeeded: a command that fails prints nothing
//! on stdout and only its one error line on stderr.

use std::process::ExitCode;
use std::sync::Mutex;

static STDOUT: Mutex<String> = Mutex::new(String::new());
static NOTES: Mutex<String> = Mutex::new(String::new());

/// Append `text` to the held-back stderr notes (warnings of a run that succeeds; a failing run
/// shows only its one error line).
#[allow(dead_code)] // not every binary prints notes
pub fn note(text: &str) {
    NOTES
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .push_str(text);
}

/// Append `text` to the held-back stdout.
pub fn push(text: &str) {
    STDOUT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .push_str(text);
}

/// Write the held-back stdout. A closed pipe (`| head -3`) ends the output quietly.
fn flush() -> Result<(), String> {
    use std::io::Write;
    let text = std::mem::take(
        &mut *STDOUT
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner),
    );
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(format!("writing to stdout: {e}"))
        }
        _ => Ok(()),
    }
}

/// `message` as one line: control characters (newlines in echoed values) escaped as `\n`, `\t`…
pub fn one_line(message: &str) -> String {
    let mut s = String::with_capacity(message.len());
    for c in message.trim_end().chars() {
        if c.is_control() {
            s.extend(c.escape_default());
        } else {
            s.push(c);
        }
    }
    s
}

/// clap's error as one line: what is wrong and which argument, without the usage block and tips
/// (`error: the following required arguments were not provided: --problem <NAME>`). Values the
/// user typed are echoed with their control characters escaped.
pub fn clap_message(e: &clap::Error) -> String {
    use clap::error::{ContextKind, ContextValue};
    let mut text = e.render().to_string();
    // Escape control characters inside the values clap echoes, before splitting into lines.
    for kind in [ContextKind::InvalidValue, ContextKind::InvalidArg] {
        let values: Vec<String> = match e.get(kind) {
            Some(ContextValue::String(s)) => vec![s.clone()],
            Some(ContextValue::Strings(v)) => v.clone(),
            _ => Vec::new(),
        };
        for v in values {
            if v.chars().any(char::is_control) {
                text = text.replace(&v, &one_line(&v));
            }
        }
    }
    let parts: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty()
                && !l.starts_with("Usage:")
                && !l.starts_with("tip:")
                && !l.starts_with("For more information")
        })
        .collect();
    let line = parts.join(" ");
    let line = line.trim_end_matches(':');
    if line.is_empty() {
        "error: invalid arguments".to_string()
    } else {
        one_line(line)
    }
}

/// End the process: stdout flushed on success; on failure the error on one line of stderr and
/// nothing on stdout. `Err((message, code))`.
pub fn finish(result: Result<(), (String, u8)>) -> ExitCode {
    let notes = std::mem::take(
        &mut *NOTES
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner),
    );
    if result.is_ok() {
        std::eprint!("{notes}");
    }
    match result.and_then(|()| flush().map_err(|m| (m, 1))) {
        Ok(()) => ExitCode::SUCCESS,
        Err((message, code)) => {
            STDOUT
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .clear();
            std::eprintln!("error: {}", one_line(&message));
            ExitCode::from(code)
        }
    }
}

/// Parse the command line; `--help`/`--version` print and exit 0, any other clap error is one
/// line on stderr with exit 2.
pub fn parse<P: clap::Parser>() -> Result<P, ExitCode> {
    match P::try_parse() {
        Ok(p) => Ok(p),
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                // Help goes to stdout; a closed pipe is not an error.
                let _ = e.print();
                return Err(ExitCode::from(if e.exit_code() == 0 { 0 } else { 2 }));
            }
            std::eprintln!("{}", clap_message(&e));
            Err(ExitCode::from(2))
        }
    }
}
