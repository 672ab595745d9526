//! Command-line interface of `particles` (clap derive).

use clap::{Parser, ValueEnum};
use std::path::PathBuf;

/// Run a particle scene and render it: `particles scenes/campfire.toml --out frames/`.
#[derive(Debug, Parser)]
#[command(name = "particles", version, about)]
pub struct Cli {
    /// The scene file (TOML), e.g. `scenes/campfire.toml`.
    #[arg(required_unless_present = "list_effects")]
    pub scene: Option<PathBuf>,

    /// Print every effect and its parameters, then exit.
    #[arg(long)]
    pub list_effects: bool,

    /// Write frames into this directory (created if missing), e.g. `--out frames/`.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Number of frames (overrides the scene's), e.g. `--frames 96`.
    #[arg(long, value_name = "N")]
    pub frames: Option<u32>,

    /// Random seed (overrides the scene's), e.g. `--seed 7`.
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,

    /// Scheme (overrides the scene's), any catalogue spec, e.g. `--scheme backward-euler`.
    #[arg(long, value_name = "SPEC", value_parser = parse_scheme)]
    pub scheme: Option<stepwise::scheme::Scheme>,

    /// Frame format: one SVG or PNG per frame, or one animated GIF.
    #[arg(long, value_enum, default_value_t = Format::Svg)]
    pub format: Format,

    /// Write every live particle of every frame as CSV, e.g. `--dump sparks.csv`.
    #[arg(long, value_name = "FILE.csv")]
    pub dump: Option<PathBuf>,
}

fn parse_scheme(s: &str) -> Result<stepwise::scheme::Scheme, String> {
    stepwise::scheme::by_spec(s).map_err(|e| e.to_string())
}

/// Output format of frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// `NAME_0001.svg`, … (deterministic text).
    Svg,
    /// `NAME_0001.png`, …
    Png,
    /// `NAME.gif`, all frames.
    Gif,
}
