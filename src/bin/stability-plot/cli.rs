//! The command-line interface (clap derive). Doc comments are the help text.

use clap::{Args, Parser, Subcommand};
use num_complex::Complex64;
use std::path::PathBuf;

/// Exact stability analysis, lecture figures and demos for Runge–Kutta time stepping.
///
/// With no subcommand, writes every lecture figure into `figures/`.
///
/// Examples:
///   stability-plot                                  # all figures into figures/
///   stability-plot info --scheme rk4 --scheme tvd-rk3
///   stability-plot info --scheme all --json
///   stability-plot info --scheme forward-euler --eigenvalue -10 --eigenvalue -1+2i
///   stability-plot blowup                           # Forward Euler, λ = −1, Δt = 11
///   stability-plot figures --out /tmp/figs          # the figure set elsewhere
///   stability-plot region --scheme rk4 --scheme rk3 -o rk.svg
///   stability-plot simulate --scheme backward-euler --problem stiff-decay --dt 0.1
///   stability-plot convergence --scheme rk4 --problem vortex   # observed order of accuracy
///   stability-plot cost --target-error 1e-6                   # cheapest scheme for an error
///   stability-plot explore -o explorer.html                   # the interactive explorer
///   stability-plot simulate --scheme verlet --problem spring:k=1 --dt 0.1
///   stability-plot energy --periods 100                       # symplectic vs RK4 energy
///   stability-plot adaptive                                   # is adaptivity worth it?
///
/// Limits (bad input exits 2 with one line naming the limit; a failed run exits 1):
///   tableau files: at most 4 MiB (regular files only: no FIFO or device) and 500 stages;
///   region: --resolution 1..=10000 (1..=1000 with --measured), --re/--im finite with a
///   finite width;
///   simulate: --frames 1..=1000000, at most 1e8 steps and 1e7 evaluations of v and the
///   Jacobian per run (projected before every step); blowup: --steps at most 1000000;
///   convergence/cost: --levels 6..=20, --repeats 1..=1000.
/// Every output (-o/--out) is written all-or-nothing: staged in a private folder and moved into
/// place only when the whole command succeeded; on failure nothing changes.
#[derive(Debug, Parser)]
#[command(
    name = "stability-plot",
    version,
    about,
    long_about,
    verbatim_doc_comment
)]
pub struct Cli {
    /// What to do (default: write every lecture figure into figures/ and refresh
    /// book/src/explorer when run in the repository).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Analyse schemes: R(z), order, stability and monotonicity limits, stable Δt.
    #[command(after_help = INFO_EXAMPLES)]
    Info(InfoArgs),
    /// The lecture's blow-up demo on dx/dt = λx, x(0) = 1, against the exact e^{λt}.
    #[command(after_help = BLOWUP_EXAMPLES)]
    Blowup(BlowupArgs),
    /// Write the whole lecture figure set (SVG) into a folder.
    #[command(after_help = FIGURES_EXAMPLES)]
    Figures(FiguresArgs),
    /// Draw (or print as JSON) the stability regions of any schemes, user tableaux included.
    #[command(after_help = REGION_EXAMPLES)]
    Region(RegionArgs),
    /// Run a built-in problem with a scheme: the state at each frame, the error, the counters.
    #[command(after_help = SIMULATE_EXAMPLES)]
    Simulate(SimulateArgs),
    /// Convergence study: errors over a Δt ladder (halving) and the observed order of accuracy.
    #[command(after_help = CONVERGENCE_EXAMPLES)]
    Convergence(ConvergenceArgs),
    /// Work-precision: error against v-evaluations and wall time; the cheapest scheme for a
    /// target error.
    #[command(after_help = COST_EXAMPLES)]
    Cost(CostArgs),
    /// The interactive stability explorer: a self-contained HTML page (or the book's files).
    #[command(after_help = EXPLORE_EXAMPLES)]
    Explore(ExploreArgs),
    /// The energy study: energy (and angular momentum) errors of a spring and a Kepler orbit
    /// over many periods, Forward Euler, RK4 and the symplectic methods at the same Δt.
    #[command(after_help = ENERGY_EXAMPLES)]
    Energy(EnergyArgs),
    /// Is adaptivity worth it? Cost in v-evaluations to reach a target error at every frame:
    /// best constant Δt, stability-based Δt with fudge, adaptive pair.
    #[command(after_help = ADAPTIVE_EXAMPLES)]
    Adaptive(AdaptiveArgs),
}

/// Shown after `energy --help`.
const ENERGY_EXAMPLES: &str = "Examples:\n  stability-plot energy --periods 1000   # (default 10⁴ periods: the data of figures/energy.svg)\n  stability-plot energy --periods 10 --json";

/// Arguments of `energy`.
#[derive(Debug, Args)]
pub struct EnergyArgs {
    /// Periods to run, 1..=100000 (whole frames of at least one period each).
    /// Example: --periods 1000
    #[arg(long, default_value_t = 10_000, value_name = "N", allow_hyphen_values = true, value_parser = parse_count, verbatim_doc_comment)]
    pub periods: usize,
    /// Print the runs as JSON (per-period errors included) instead of a table.
    #[arg(long)]
    pub json: bool,
}

const ADAPTIVE_EXAMPLES: &str = "\
Examples:
  stability-plot adaptive                              # the whole study (7 problems, 2 targets)
  stability-plot adaptive --problem vortex --target-error 1e-4
  stability-plot adaptive --problem campfire --json
  stability-plot adaptive -o adaptive.svg

Problems: decay, rotation, van-der-pol:mu=1, van-der-pol:mu=1000, robertson, vortex (each
over its study span) and campfire (scenes/campfire.toml, 48 frames); any other built-in
problem runs over its default end time. Output times are frames at 24 fps. The error is the
largest over the frames, relative to each component's range. A run may take at most 1e5
steps (campfire: 64 substeps per frame, explicit schemes only); bad arguments exit 2.";

/// Arguments of `adaptive` (examples in [`ADAPTIVE_EXAMPLES`]).
#[derive(Debug, Args)]
pub struct AdaptiveArgs {
    /// A problem; repeat for several (default: the study's seven).
    /// Example: --problem van-der-pol:mu=1000
    #[arg(long = "problem", value_name = "NAME", verbatim_doc_comment)]
    pub problems: Vec<String>,
    /// A target error (relative, max over the frames); repeat for several (default 1e-3 and
    /// 1e-6).
    /// Example: --target-error 1e-4
    #[arg(long = "target-error", value_name = "E", allow_hyphen_values = true, value_parser = parse_number, verbatim_doc_comment)]
    pub targets: Vec<f64>,
    /// Print the whole study as JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also draw the study's bars into this SVG file.
    /// Example: -o adaptive.svg
    #[arg(
        short = 'o',
        long = "out",
        visible_alias = "output",
        value_name = "FILE.svg",
        verbatim_doc_comment
    )]
    pub output: Option<PathBuf>,
}

/// Arguments of `figures`.
#[derive(Debug, Args)]
pub struct FiguresArgs {
    /// The folder to write into (created if missing); all figures are replaced together or,
    /// on failure, none.
    /// Example: --out /tmp/figs
    #[arg(
        short = 'o',
        long = "out",
        visible_alias = "output",
        default_value = "figures",
        value_name = "DIR",
        verbatim_doc_comment
    )]
    pub out: PathBuf,
}

/// Arguments of `explore`.
#[derive(Debug, Args)]
pub struct ExploreArgs {
    /// The HTML file to write (data, script and style inline; no network).
    /// Example: -o explorer.html
    #[arg(
        short = 'o',
        long = "out",
        visible_alias = "output",
        default_value = "explorer.html",
        value_name = "FILE.html",
        verbatim_doc_comment
    )]
    pub output: PathBuf,
    /// Write the book's explorer files (data.js, explorer.js, explorer.css, one snippet per
    /// chapter) into this folder instead of the page.
    /// Example: --book book/src/explorer
    #[arg(long, value_name = "DIR", verbatim_doc_comment)]
    pub book: Option<PathBuf>,
    /// Print the explorer's data as JSON instead of writing files.
    #[arg(long, conflicts_with = "book")]
    pub json: bool,
}

/// Arguments of `region`.
#[derive(Debug, Args)]
pub struct RegionArgs {
    /// Schemes to overlay (at least one --scheme or --tableau).
    #[command(flatten)]
    pub schemes: SchemeArgs,
    /// Real range of the box, MIN,MAX: finite, MIN < MAX, MAX − MIN finite (default: automatic,
    /// the whole bounded region in view).
    /// Example: --re -3,1
    #[arg(
        long,
        value_name = "MIN,MAX",
        allow_hyphen_values = true,
        verbatim_doc_comment
    )]
    pub re: Option<String>,
    /// Imaginary range of the box, MIN,MAX: finite, MIN < MAX, MAX − MIN finite (default:
    /// automatic).
    /// Example: --im -3,3
    #[arg(
        long,
        value_name = "MIN,MAX",
        allow_hyphen_values = true,
        verbatim_doc_comment
    )]
    pub im: Option<String>,
    /// Grid cells along the longer side of the box, 1..=10000 (1..=1000 with --measured).
    /// Example: --resolution 400
    #[arg(long, default_value_t = stepwise::analysis::region::DEFAULT_RESOLUTION, value_name = "N", allow_hyphen_values = true, value_parser = parse_count, verbatim_doc_comment)]
    pub resolution: usize,
    /// Scale each region by 1/(v-evaluations per step): stability per evaluation.
    #[arg(long)]
    pub per_evaluation: bool,
    /// Draw the region *measured from the implementation*: each grid point is one real step
    /// (Newton and all) of dx/dt = λx in its 2×2 real form, read as x₁ + i·y₁, instead of the
    /// formula R(z). For a correct stepper the two pictures agree.
    /// Example: --scheme sdirk2 --measured
    #[arg(long, verbatim_doc_comment)]
    pub measured: bool,
    /// Draw the monotonicity figure instead: R(x) on the negative real axis with the monotone
    /// limit (and, for one scheme, the complex plane with the contractivity disk).
    #[arg(long, verbatim_doc_comment)]
    pub monotonicity: bool,
    /// The SVG file to write (all-or-nothing).
    /// Example: -o rk4.svg
    #[arg(
        short = 'o',
        long = "out",
        visible_alias = "output",
        default_value = "region.svg",
        value_name = "FILE.svg",
        verbatim_doc_comment
    )]
    pub output: PathBuf,
    /// Print each scheme's polished boundary as JSON polylines instead of drawing:
    /// [{"id": ..., "boundary": [[[re, im], ...], ...]}].
    #[arg(long, verbatim_doc_comment)]
    pub json: bool,
}

/// Which schemes to use: catalogue specs and tableau files.
#[derive(Debug, Args, Clone)]
pub struct SchemeArgs {
    /// A catalogue scheme; repeat for several; `all` for the whole catalogue.
    /// Ids: forward-euler, midpoint, heun, modified-euler[:alpha=A], rk3, tvd-rk3, rk4,
    /// backward-euler, trapezoid, implicit-midpoint, sdirk2; embedded pairs: heun-euler,
    /// bogacki-shampine, dormand-prince, tsitouras5, tr-bdf2.
    /// Splitting methods (info and simulate only; `splitting` for all): symplectic-euler,
    /// symplectic-euler-x, verlet (= leapfrog), forest-ruth, yoshida4.
    /// Example: --scheme rk4 --scheme modified-euler:alpha=0.6
    #[arg(long = "scheme", value_name = "ID", verbatim_doc_comment)]
    pub schemes: Vec<String>,
    /// A Butcher tableau in a TOML file (keys a, b, optional c, name, order; entries may be
    /// fractions written as strings, "1/6"); repeat for several. At most 4 MiB and 500 stages.
    /// Example: --tableau examples/tableaux/ralston2.toml
    #[arg(long = "tableau", value_name = "FILE", verbatim_doc_comment)]
    pub tableaux: Vec<PathBuf>,
}

/// Arguments of `info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Schemes to analyse (default: the whole catalogue).
    #[command(flatten)]
    pub schemes: SchemeArgs,
    /// An eigenvalue λ of the Jacobian, complex, for the stable Δt; repeat for several.
    /// Written like -3+4i, 2.5i, -1e6.
    /// Example: --eigenvalue -10 --eigenvalue 0+3i
    #[arg(long = "eigenvalue", value_name = "Z", allow_hyphen_values = true, value_parser = parse_complex, verbatim_doc_comment)]
    pub eigenvalues: Vec<Complex64>,
    /// Fudge factor in (0, 1] that scales back the largest stable Δt (the lecture's 0.9, 0.5).
    /// Example: --fudge 0.5
    #[arg(long, default_value_t = stepwise::analysis::DEFAULT_FUDGE, value_name = "F", allow_hyphen_values = true, value_parser = parse_number, verbatim_doc_comment)]
    pub fudge: f64,
    /// For embedded pairs, also analyse the embedded method (A, b̂, c): its stability function
    /// and limits, as extra rows `<id>/embedded` (in JSON: `embedded.analysis`).
    #[arg(long)]
    pub embedded: bool,
    /// Print a JSON array (one object per scheme) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `blowup`.
#[derive(Debug, Args)]
pub struct BlowupArgs {
    /// The scheme (a catalogue spec).
    /// Example: --scheme trapezoid
    #[arg(
        long,
        default_value = "forward-euler",
        value_name = "ID",
        verbatim_doc_comment
    )]
    pub scheme: String,
    /// A tableau file to use instead of --scheme.
    /// Example: --tableau examples/tableaux/ralston2.toml
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with = "scheme",
        verbatim_doc_comment
    )]
    pub tableau: Option<PathBuf>,
    /// The eigenvalue λ in dx/dt = λx (complex allowed).
    /// Example: --lambda -1 or --lambda 0+1i
    #[arg(long, default_value = "-1", value_name = "Z", allow_hyphen_values = true, value_parser = parse_complex, verbatim_doc_comment)]
    pub lambda: Complex64,
    /// The time step Δt > 0 (a number or a fraction, "1/2").
    /// Example: --dt 11
    #[arg(
        long,
        default_value_t = 11.0,
        value_name = "DT",
        allow_hyphen_values = true,
        value_parser = parse_number,
        verbatim_doc_comment
    )]
    pub dt: f64,
    /// Number of steps, 0..=1000000.
    /// Example: --steps 5
    #[arg(long, default_value_t = 5, value_name = "N", allow_hyphen_values = true, value_parser = parse_count, verbatim_doc_comment)]
    pub steps: usize,
    /// Print a JSON array of rows {n, t, x, exact, error} instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Shown after `simulate --help`.
const SIMULATE_EXAMPLES: &str = "\
Examples:
  stability-plot simulate --scheme rk4 --problem rotation --dt 0.1 --frames 4
  stability-plot simulate --scheme backward-euler --problem stiff-decay --dt 1
  stability-plot simulate --scheme rk4 --problem spring --dt stable --fudge 0.5 --json
  stability-plot simulate --scheme backward-euler --problem van-der-pol:mu=1000 --dt 0.01
  stability-plot simulate --tableau examples/tableaux/ralston2.toml --problem decay --dt 0.01
  stability-plot simulate --scheme dormand-prince --problem van-der-pol:mu=1 --t-end 20 --dt adaptive --rtol 1e-6 --atol 1e-9

Problems: decay[:lambda=L], stiff-decay, rotation[:omega=W], cubic-decay, spring[:k=K],
van-der-pol[:mu=M], robertson, time-dependent, logistic, vortex.
A run that fails (NaN, Newton giving up after the allowed halvings, no stable Δt) exits 1 and
says at which time and why; bad arguments exit 2.";

/// Arguments of `simulate` (examples in [`SIMULATE_EXAMPLES`]).
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The scheme (a catalogue spec, or a splitting method for the second-order problems
    /// spring and van-der-pol: symplectic-euler, symplectic-euler-x, verlet, forest-ruth,
    /// yoshida4).
    /// Example: --scheme sdirk2
    #[arg(
        long,
        value_name = "ID",
        required_unless_present = "tableau",
        verbatim_doc_comment
    )]
    pub scheme: Option<String>,
    /// A tableau file to use instead of --scheme.
    /// Example: --tableau examples/tableaux/ralston2.toml
    #[arg(
        long,
        value_name = "FILE",
        conflicts_with = "scheme",
        verbatim_doc_comment
    )]
    pub tableau: Option<PathBuf>,
    /// The built-in problem, optionally with parameters.
    /// Example: --problem van-der-pol:mu=100
    #[arg(long, value_name = "NAME", verbatim_doc_comment)]
    pub problem: String,
    /// The time step: a positive number or fraction ("1/100"), `stable` for the
    /// stability-based Δt (Gershgorin bound on the Jacobian's spectrum, the scheme's stable Δt
    /// along it, times the fudge), or `adaptive` for the error-based Δt of an embedded pair
    /// (dormand-prince, bogacki-shampine, tsitouras5, heun-euler, tr-bdf2) at --rtol/--atol.
    /// Example: --dt 0.01 or --dt stable or --dt adaptive
    #[arg(
        long,
        default_value = "stable",
        value_name = "DT|stable|adaptive",
        allow_hyphen_values = true,
        value_parser = parse_dt,
        verbatim_doc_comment
    )]
    pub dt: String,
    /// Fudge factor in (0, 1] for --dt stable.
    /// Example: --fudge 0.5
    #[arg(long, default_value_t = stepwise::analysis::DEFAULT_FUDGE, value_name = "F", allow_hyphen_values = true, value_parser = parse_number, verbatim_doc_comment)]
    pub fudge: f64,
    /// Relative tolerance in [0, 1) for --dt adaptive (default 1e-3).
    /// Example: --rtol 1e-6
    #[arg(long, value_name = "R", allow_hyphen_values = true, value_parser = parse_number, verbatim_doc_comment)]
    pub rtol: Option<f64>,
    /// Absolute tolerance > 0 for --dt adaptive, in the state's units (default 1e-6).
    /// Example: --atol 1e-9
    #[arg(long, value_name = "A", allow_hyphen_values = true, value_parser = parse_number, verbatim_doc_comment)]
    pub atol: Option<f64>,
    /// The end time, a number or a fraction (default: the problem's own, a few time constants
    /// or periods).
    /// Example: --t-end 10
    #[arg(
        long,
        value_name = "T",
        allow_hyphen_values = true,
        value_parser = parse_number,
        verbatim_doc_comment
    )]
    pub t_end: Option<f64>,
    /// Number of frames between 0 and the end time, 1..=1000000; the state is printed at each.
    /// A run may take at most 1e8 steps and 1e7 evaluations of v and the Jacobian (the work
    /// budget): a fixed --dt over it exits 2 before the run; a Δt chosen during the run is
    /// projected before every step and stops it with exit 1, naming the time and the Δt.
    /// Example: --frames 24
    #[arg(long, default_value_t = 10, value_name = "N", allow_hyphen_values = true, value_parser = parse_count, verbatim_doc_comment)]
    pub frames: usize,
    /// Solve implicit stages by plain Newton (no line search).
    #[arg(long)]
    pub no_line_search: bool,
    /// The semi-implicit variant: one linearised solve per implicit stage instead of Newton.
    #[arg(long)]
    pub semi_implicit: bool,
    /// Print one JSON object {"frames": [{"t", "x", "error"}], "stats": {...}} instead of a table.
    #[arg(long)]
    pub json: bool,
}

const CONVERGENCE_EXAMPLES: &str = "\
Examples:
  stability-plot convergence                          # every scheme on every smooth problem
  stability-plot convergence --scheme rk4 --problem van-der-pol:mu=1 --levels 10
  stability-plot convergence --tableau examples/tableaux/three-eighths.toml --problem logistic --json
  stability-plot convergence --problem vortex -o vortex-convergence.svg

Smooth problems (the default set): decay, rotation, time-dependent (x' = cos(t) x),
logistic, van-der-pol:mu=1 (against a computed reference), vortex.
The error of a level is the max norm over 10 frame times, the final time included. The
order is fitted on the asymptotic levels only; when fewer than 4 levels are asymptotic the
command says so and exits 1 instead of printing an order. Bad arguments exit 2.";

/// Arguments of `convergence` (examples in [`CONVERGENCE_EXAMPLES`]).
#[derive(Debug, Args)]
pub struct ConvergenceArgs {
    /// Schemes to study (default: the catalogue but its fifth-order pairs, dormand-prince and
    /// tsitouras5, for their cost: about 4 s). Named with --scheme, explicit schemes of order 5
    /// and above run in double-double arithmetic (about 32 digits: in doubles their local
    /// orders are still moving when the error reaches round-off) on their own ladder (20 levels
    /// from Δt = 5/16 of a frame, √2 per level, measured every 5 frames), where both pairs fit
    /// within 0.1 of 5 on every smooth problem. A refused fit says why and exits 1.
    #[command(flatten)]
    pub schemes: SchemeArgs,
    /// A problem with an exact solution or reference; repeat for several (default: all smooth
    /// problems).
    /// Example: --problem logistic --problem van-der-pol:mu=1
    #[arg(long = "problem", value_name = "NAME", verbatim_doc_comment)]
    pub problems: Vec<String>,
    /// Levels of the Δt ladder, 6..=20 (each halves Δt; the coarsest is one step per frame;
    /// not for schemes of order 5 and above, which have their own ladder).
    /// Example: --levels 10
    #[arg(long, default_value_t = stepwise::study::convergence::DEFAULT_LEVELS, value_name = "N", allow_hyphen_values = true, value_parser = parse_count, verbatim_doc_comment)]
    pub levels: usize,
    /// Print a JSON array [{"id", "problem", "nominal_order", "observed_order",
    /// "levels": [{"dt", "error"}, ...]}, ...] instead of tables ("arithmetic":
    /// "double-double" added for the runs in that arithmetic).
    #[arg(long, verbatim_doc_comment)]
    pub json: bool,
    /// Also draw the log-log error against Δt into this SVG file (one panel per problem).
    /// Example: -o convergence.svg
    #[arg(
        short = 'o',
        long = "out",
        visible_alias = "output",
        value_name = "FILE.svg",
        verbatim_doc_comment
    )]
    pub output: Option<PathBuf>,
}

/// How `cost` ranks the schemes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CostBy {
    /// Median wall time.
    Seconds,
    /// v-evaluations (deterministic).
    Evaluations,
}

const COST_EXAMPLES: &str = "\
Examples:
  stability-plot cost                                 # every scheme on vortex, target 1e-6
  stability-plot cost --scheme rk4 --scheme tvd-rk3 --scheme sdirk2 --target-error 1e-8
  stability-plot cost --problem logistic --json
  stability-plot cost --by seconds --repeats 9        # wall time, with the spread
  stability-plot cost --by seconds -o work-precision-timed.svg  # error vs v-evaluations and seconds

By default the ranking counts v-evaluations: the same command prints the same table. With
--by seconds each level of the Δt ladder is timed --repeats times (each sample at least 2 ms,
repeating short runs); the median is reported with the spread (max − min)/median, and a
ranking whose samples overlap is said to be within the noise. Implicit schemes' costs include
their Newton iterations, Jacobians and linear solves. A target no scheme
reaches exits 1; bad arguments exit 2.";

/// Arguments of `cost` (examples in [`COST_EXAMPLES`]).
#[derive(Debug, Args)]
pub struct CostArgs {
    /// Schemes to compare (default: the whole catalogue).
    #[command(flatten)]
    pub schemes: SchemeArgs,
    /// The problem (one with an exact solution or reference).
    /// Example: --problem van-der-pol:mu=1
    #[arg(
        long,
        default_value = "vortex",
        value_name = "NAME",
        verbatim_doc_comment
    )]
    pub problem: String,
    /// The error to reach (max norm over the frame times).
    /// Example: --target-error 1e-8
    #[arg(
        long,
        default_value_t = 1e-6,
        value_name = "E",
        allow_hyphen_values = true,
        value_parser = parse_number,
        verbatim_doc_comment
    )]
    pub target_error: f64,
    /// Rank by v-evaluations (deterministic, the default) or by median wall time (each level
    /// timed --repeats times; the spread is reported and a ranking within the noise is said so).
    #[arg(long, value_enum, default_value_t = CostBy::Evaluations)]
    pub by: CostBy,
    /// Levels of the Δt ladder, 6..=20.
    /// Example: --levels 10
    #[arg(long, default_value_t = stepwise::study::convergence::DEFAULT_LEVELS, value_name = "N", allow_hyphen_values = true, value_parser = parse_count, verbatim_doc_comment)]
    pub levels: usize,
    /// Timed samples per level with --by seconds (the median is reported), 1..=1000.
    /// Example: --repeats 9
    #[arg(long, default_value_t = 5, value_name = "N", allow_hyphen_values = true, value_parser = parse_count, verbatim_doc_comment)]
    pub repeats: usize,
    /// Print {"by", "rows": [{"id", "dt", "error", "v_evaluations"[, "seconds", "spread"]}, ...],
    /// "cheapest": {...}[, "within_noise"]} instead of tables (seconds only with --by seconds).
    #[arg(long, verbatim_doc_comment)]
    pub json: bool,
    /// Also draw error against v-evaluations (and, with --by seconds, against wall time) into
    /// this SVG file.
    /// Example: -o cost.svg
    #[arg(
        short = 'o',
        long = "out",
        visible_alias = "output",
        value_name = "FILE.svg",
        verbatim_doc_comment
    )]
    pub output: Option<PathBuf>,
}

/// A whole number ≥ 0 as typed (`--frames -1` says what is wrong instead of "unexpected
/// argument"); ranges are checked by each command, naming the limit.
fn parse_count(s: &str) -> Result<usize, String> {
    let t = s.trim();
    if let Ok(v) = t.parse::<usize>() {
        return Ok(v);
    }
    match t.parse::<f64>() {
        Ok(v) if v < 0.0 => Err(format!("must be a whole number ≥ 0, got {v}")),
        Ok(v) if v.fract() != 0.0 => Err(format!("must be a whole number, got {v}")),
        Ok(v) => Err(format!("{v} is too large")),
        Err(_) => Err("must be a whole number".to_string()),
    }
}

/// A number or a fraction such as `1/24`.
fn parse_number(s: &str) -> Result<f64, String> {
    // Plain floats first (NaN and inf included: each command says why they are refused).
    s.trim()
        .parse::<f64>()
        .or_else(|_| stepwise::numbers::parse_fraction(s))
        .map_err(|e| e.to_string())
}

/// `stable`, `adaptive`, a number as typed, or a fraction turned into its decimal form (read
/// back exactly).
fn parse_dt(s: &str) -> Result<String, String> {
    let t = s.trim();
    if t == "stable" || t == "adaptive" || t.parse::<f64>().is_ok() {
        return Ok(t.to_string());
    }
    parse_number(t).map(|v| format!("{v:?}"))
}

fn parse_complex(s: &str) -> Result<Complex64, String> {
    stepwise::numbers::parse_complex(s).map_err(|e| e.to_string())
}

/// The examples printed after `figures --help` (each is run by tests/it/examples.rs).
const FIGURES_EXAMPLES: &str = "Examples:\n  stability-plot figures                  # into figures/\n  stability-plot figures --out /tmp/figs";

/// The examples printed after `explore --help` (each is run by tests/it/examples.rs).
const EXPLORE_EXAMPLES: &str = "Examples:\n  stability-plot explore -o explorer.html        # open it in a browser, offline\n  stability-plot explore --book book/src/explorer # the book's data, script and snippets\n  stability-plot explore --json                  # the data: R = P/Q, boundaries, limits";

/// The examples printed after `region --help` (each is run by tests/it/examples.rs).
const REGION_EXAMPLES: &str = "Examples:\n  stability-plot region --scheme rk4 -o rk4.svg\n  stability-plot region --scheme forward-euler --scheme rk4 --re -3,1 --im -3,3\n  stability-plot region --scheme all --per-evaluation -o per-eval.svg\n  stability-plot region --scheme tvd-rk3 --monotonicity -o tvd.svg\n  stability-plot region --tableau examples/tableaux/gauss-legendre2.toml --json\n  stability-plot region --scheme trapezoid --measured -o measured.svg";

/// The examples printed after `info --help` (each is run by tests/it/examples.rs).
const INFO_EXAMPLES: &str = "Examples:\n  stability-plot info --scheme rk4\n  stability-plot info --scheme dormand-prince --embedded\n  stability-plot info --scheme all --json\n  stability-plot info --tableau examples/tableaux/radau-iia2.toml --eigenvalue -3+4i --fudge 0.5";

/// The examples printed after `blowup --help` (each is run by tests/it/examples.rs).
const BLOWUP_EXAMPLES: &str = "Examples:\n  stability-plot blowup                                # 1, -10, 100, -1000, ...\n  stability-plot blowup --scheme backward-euler        # stays bounded\n  stability-plot blowup --scheme trapezoid --dt 11 --steps 8\n  stability-plot blowup --scheme rk4 --lambda 0+1i --dt 0.5 --steps 20 --json";

#[cfg(test)]
mod tests {
    #[test]
    fn clap_definition_is_consistent() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
