//! The one command: parse, then [`SceneRun`] checks the budget, simulates and renders into a
//! staging folder; the frames and the dump move into place together.

use crate::cli::{Cli, Format};
use std::io::IsTerminal;
use stepwise::particles::run::{FrameFormat, SceneRequest, SceneRun, SceneRunError};

pub use crate::failure::Failure;

pub fn run(cli: Cli) -> Result<(), Failure> {
    if cli.list_effects {
        print!("{}", stepwise::particles::run::effects_listing());
        return Ok(());
    }
    let path = cli
        .scene
        .ok_or_else(|| Failure::Usage("no scene file given".into()))?;
    let request = SceneRequest {
        frames: cli.frames,
        fps: cli.fps,
        dt: cli.dt,
        seed: cli.seed,
        scheme: cli.scheme,
        tableau: cli.tableau,
        out: cli.out,
        format: match cli.format {
            Format::Svg => FrameFormat::Svg,
            Format::Png => FrameFormat::Png,
            Format::Gif => FrameFormat::Gif,
        },
        dump: cli.dump,
        ..SceneRequest::new(path)
    };
    let prepared = SceneRun::prepare(&request).map_err(failure)?;
    for n in &prepared.notes {
        eprintln!("note: {n}");
    }
    // A progress bar on stderr, only when a person watches a terminal (never in pipes or tests).
    let bar = (std::io::stdout().is_terminal()
        && std::io::stderr().is_terminal()
        && prepared.frames >= 24)
        .then(|| indicatif::ProgressBar::new(u64::from(prepared.frames)));
    let done = prepared.run(|k| {
        if let Some(b) = &bar {
            b.set_position(u64::from(k));
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let done = done.map_err(failure)?;
    for w in &done.warnings {
        eprintln!("warning: {w}");
    }
    // Everything rendered: move it into place together (or, on failure, nothing).
    done.output.commit()?;
    println!("{}", done.summary);
    Ok(())
}

/// Bad input exits 2, a failed run 1.
fn failure(e: SceneRunError) -> Failure {
    if e.is_bad_input() {
        Failure::Usage(e.to_string())
    } else {
        Failure::Run(e.to_string())
    }
}
