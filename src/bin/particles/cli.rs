//! Command-line interface of `particles` (clap derive).

use clap::{Parser, ValueEnum};
use std::path::PathBuf;

/// Run a particle scene file (emitters, velocity fields, forces, cooling, deaths, colliders)
/// with any time-stepping scheme and render its frames as SVG, PNG or an animated GIF.
///
/// Examples:
///   particles scenes/campfire.toml --out frames/                 # SVG frames into frames/
///   particles scenes/fountain.toml --out frames/ --format png --frames 96
///   particles scenes/stiff-drag.toml --scheme backward-euler --dt 1/240
///   particles scenes/rain.toml --fps 30 --dump rain.csv        # every particle as CSV
///   particles --list-effects
///
/// Without --out nothing is written (the run is checked and summarised on stdout).
/// Limits (exit 2 with one line naming the limit, checked before the run from the emitters):
///   scene and tableau files: at most 4 MiB, regular files only (no FIFO or device);
///   tableaux: at most 500 stages; frames: 1..=100000; substeps: 1..=100000 per frame and
///   1e7 per run; emission periods: at most 1e7 per run; particles alive at once: 1000000;
///   kept frames: 512 MiB; particles drawn over all frames: 500000; dump rows: 1000000;
///   images: 1..=8192 pixels a side; scene `name`: a plain file stem, at most 64 characters.
/// Output is all-or-nothing: frames and the dump are staged in a private folder and moved into
/// place only when the whole run succeeded. A run that fails (a non-finite state, Newton giving
/// up) exits 1.
#[derive(Debug, Parser)]
#[command(name = "particles", version, about, long_about, verbatim_doc_comment)]
pub struct Cli {
    /// The scene file (TOML), e.g. `scenes/campfire.toml`.
    #[arg(required_unless_present = "list_effects")]
    pub scene: Option<PathBuf>,

    /// Print every effect and its parameters, then exit.
    #[arg(long)]
    pub list_effects: bool,

    /// Write frames into this directory (created if missing), e.g. `--out frames/`.
    #[arg(
        short = 'o',
        long = "out",
        visible_alias = "output",
        value_name = "DIR"
    )]
    pub out: Option<PathBuf>,

    /// Number of frames, 1..=100000 (overrides the scene's), e.g. `--frames 96`.
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = parse_frames)]
    pub frames: Option<u32>,

    /// Frames per second, a positive number or fraction (overrides the scene's), e.g. `--fps 30`.
    #[arg(long, value_name = "FPS", allow_hyphen_values = true, value_parser = parse_positive)]
    pub fps: Option<f64>,

    /// Δt policy (overrides the scene's): `frame`, `stable`, `auto`, `adaptive` (the scene's
    /// `rtol`/`atol`, an embedded pair such as `--scheme dormand-prince`), or a constant Δt in
    /// seconds, a number or fraction, e.g. `--dt 1/240`.
    #[arg(long, value_name = "DT", allow_hyphen_values = true, value_parser = parse_dt)]
    pub dt: Option<stepwise::particles::scene::DtSpec>,

    /// Random seed (overrides the scene's), e.g. `--seed 7`.
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,

    /// Scheme (overrides the scene's), any catalogue spec, e.g. `--scheme backward-euler`, or a
    /// splitting method for scenes with forces, e.g. `--scheme verlet`.
    #[arg(long, value_name = "SPEC", value_parser = parse_scheme)]
    pub scheme: Option<stepwise::particles::WorldScheme>,

    /// A Butcher tableau file (TOML) to step with, instead of the scene's scheme
    /// (at most 4 MiB and 500 stages).
    #[arg(long, value_name = "FILE", conflicts_with = "scheme")]
    pub tableau: Option<PathBuf>,

    /// Frame format: one SVG or PNG per frame, or one animated GIF.
    #[arg(long, value_enum, default_value_t = Format::Svg)]
    pub format: Format,

    /// Write every live particle of every frame as CSV, e.g. `--dump sparks.csv`.
    #[arg(long, value_name = "FILE.csv")]
    pub dump: Option<PathBuf>,
}

fn parse_scheme(s: &str) -> Result<stepwise::particles::WorldScheme, String> {
    s.parse()
        .map_err(|e: stepwise::error::SchemeError| e.to_string())
}

fn parse_frames(s: &str) -> Result<u32, String> {
    let max = stepwise::particles::scene::MAX_FRAMES;
    match s.trim().parse::<i128>() {
        Ok(v) if (1..=i128::from(max)).contains(&v) => Ok(v as u32),
        Ok(v) => Err(format!("must lie in 1..={max}, got {v}")),
        Err(_) => Err(format!("must be a whole number in 1..={max}")),
    }
}

fn parse_positive(s: &str) -> Result<f64, String> {
    match stepwise::numbers::parse_fraction(s) {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a positive finite number, got {v}")),
        Err(e) => Err(e.to_string()),
    }
}

fn parse_dt(s: &str) -> Result<stepwise::particles::scene::DtSpec, String> {
    use stepwise::particles::scene::DtSpec;
    match s.trim() {
        "frame" => Ok(DtSpec::Frame),
        "stable" => Ok(DtSpec::Stable),
        "auto" => Ok(DtSpec::Auto),
        "adaptive" => Ok(DtSpec::Adaptive),
        t => parse_positive(t)
            .map(DtSpec::Max)
            .map_err(|e| format!("expected frame, stable, auto, adaptive or a Δt in seconds: {e}")),
    }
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
