//! One module per subcommand: arguments → library call → print.

mod adaptive;
mod blowup;
mod convergence;
mod cost;
mod energy;
pub mod explore;
mod figures;
mod info;
mod region;
mod simulate;

use crate::cli::{Cli, Command, FiguresArgs};
use stepwise::scheme::{Scheme, catalogue};

pub use crate::failure::Failure;

/// Files a command writes, moved into place only when the whole command succeeded (see
/// [`write_on_success`]).
static PENDING: std::sync::Mutex<Option<stepwise::io::Output>> = std::sync::Mutex::new(None);

/// Stage `contents` for `path`: it is written (all-or-nothing, with every other staged file) only
/// when the command returns `Ok`, so a study that fails after drawing its figure leaves no file.
pub fn write_on_success(path: &std::path::Path, contents: &str) -> Result<(), Failure> {
    let mut pending = PENDING
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let out = pending.get_or_insert_with(stepwise::io::Output::new);
    out.add(path, contents.as_bytes())?;
    Ok(())
}

/// Run the command; its staged files are committed only on success, dropped otherwise.
pub fn run(cli: Cli) -> Result<(), Failure> {
    let result = dispatch(cli);
    let pending = PENDING
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .take();
    match (result, pending) {
        (Ok(()), Some(out)) => out.commit().map(|_| ()).map_err(Failure::from),
        (result, _) => result,
    }
}

fn dispatch(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Some(Command::Info(args)) => info::run(args),
        Some(Command::Blowup(args)) => blowup::run(args),
        Some(Command::Figures(args)) => figures::run(args),
        Some(Command::Region(args)) => region::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
        Some(Command::Convergence(args)) => convergence::run(args),
        Some(Command::Cost(args)) => cost::run(args),
        Some(Command::Explore(args)) => explore::run(args),
        Some(Command::Energy(args)) => energy::run(args),
        Some(Command::Adaptive(args)) => adaptive::run(args),
        None => {
            // The default figure command: the lecture figures, and (in the repository, where
            // book/src exists) the book's explorer files, so both stay fresh together.
            figures::run(FiguresArgs {
                out: "figures".into(),
            })?;
            if std::path::Path::new("book/src").is_dir() {
                explore::write_book_files(std::path::Path::new("book/src/explorer"))?;
            }
            Ok(())
        }
    }
}

/// The schemes named by `--scheme` and `--tableau`, in order; `default_all` when none is given.
pub fn resolve_schemes(
    args: &crate::cli::SchemeArgs,
    default_all: bool,
) -> Result<Vec<Scheme>, Failure> {
    let mut out = Vec::new();
    for spec in &args.schemes {
        if spec == "all" {
            out.extend(catalogue());
        } else {
            out.push(stepwise::scheme::by_spec(spec)?);
        }
    }
    for path in &args.tableaux {
        out.push(stepwise::scheme::from_toml_file(path)?);
    }
    if out.is_empty() && default_all {
        out = catalogue();
    }
    Ok(out)
}

/// The splitting schemes named in `args` (`--scheme verlet`; `--scheme splitting` for all of
/// them), and the arguments left for the Runge–Kutta schemes.
pub fn split_off_splitting(
    args: &crate::cli::SchemeArgs,
) -> (
    Vec<stepwise::scheme::SplittingScheme>,
    crate::cli::SchemeArgs,
) {
    let mut rest = args.clone();
    let mut out = Vec::new();
    rest.schemes.retain(|spec| {
        if spec == "splitting" {
            out.extend(stepwise::scheme::splitting_catalogue());
            false
        } else if let Some(s) = stepwise::scheme::splitting_by_id(spec) {
            out.push(s);
            false
        } else {
            true
        }
    });
    (out, rest)
}

/// Rows of cells as a table: the first column left-aligned, the rest right-aligned, a rule
/// under the header.
pub fn align(rows: &[Vec<String>]) -> String {
    let cols = rows.first().map_or(0, Vec::len);
    let widths: Vec<usize> = (0..cols)
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
        .collect();
    let mut out = String::new();
    for (i, r) in rows.iter().enumerate() {
        let line: Vec<String> = r
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(c, (cell, w))| {
                let pad = " ".repeat(w - cell.chars().count());
                if c == 0 {
                    format!("{cell}{pad}")
                } else {
                    format!("{pad}{cell}")
                }
            })
            .collect();
        out.push_str(line.join("  ").trim_end());
        out.push('\n');
        if i == 0 {
            out.push_str(&"-".repeat(widths.iter().sum::<usize>() + 2 * (cols - 1)));
            out.push('\n');
        }
    }
    out
}

/// A number for a table: 10 significant digits, `∞` when unbounded.
pub fn fmt_limit(l: stepwise::analysis::Limit) -> String {
    match l {
        stepwise::analysis::Limit::Finite(v) => fmt_num(v),
        stepwise::analysis::Limit::Unbounded => "∞".to_string(),
    }
}

/// A number for a table with 10 significant digits, trailing zeros trimmed.
pub fn fmt_num(v: f64) -> String {
    stepwise::numbers::format_number(v)
}

/// Print `value` as pretty JSON on stdout. A closed pipe (`| head`) ends the output quietly.
pub fn print_json<T: serde::Serialize>(value: &T) -> Result<(), Failure> {
    let s = serde_json::to_string_pretty(value).map_err(|e| Failure::Run(e.to_string()))?;
    print_text(&format!("{s}\n"))
}

/// Text for stdout, held back until the command succeeded (see `plumbing`); a closed pipe is
/// not an error.
pub fn print_text(text: &str) -> Result<(), Failure> {
    crate::plumbing::push(text);
    Ok(())
}

/// A study error: bad input exits 2, a study without a trustworthy answer exits 1.
pub fn study_failure(e: stepwise::error::StudyError) -> Failure {
    use stepwise::error::StudyError;
    match e {
        StudyError::BadParameter { .. } | StudyError::NoSolution { .. } => {
            Failure::Usage(e.to_string())
        }
        StudyError::Step(stepwise::error::StepError::BadParameter { .. }) => {
            Failure::Usage(e.to_string())
        }
        _ => Failure::Run(e.to_string()),
    }
}

/// A progress bar (indicatif) that appears only once a run has lasted more than a second, only
/// when stdout is a terminal and the output is not JSON, and is drawn on stderr.
pub struct Progress {
    bar: indicatif::ProgressBar,
    enabled: bool,
    shown: bool,
    start: std::time::Instant,
}

impl Progress {
    /// `len` units of work; `json` suppresses it.
    pub fn new(len: u64, json: bool) -> Self {
        use std::io::IsTerminal;
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(len),
            indicatif::ProgressDrawTarget::hidden(),
        );
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        Self {
            bar,
            enabled: !json && std::io::stdout().is_terminal(),
            shown: false,
            start: std::time::Instant::now(),
        }
    }

    /// A unit of work named `msg` starts.
    pub fn begin(&mut self, msg: &str) {
        self.show_if_slow();
        self.bar.set_message(msg.to_string());
    }

    /// The unit of work is done.
    pub fn inc(&mut self) {
        self.show_if_slow();
        self.bar.inc(1);
    }

    fn show_if_slow(&mut self) {
        if self.enabled && !self.shown && self.start.elapsed().as_secs_f64() > 1.0 {
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
            self.shown = true;
        }
    }

    /// Remove the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
