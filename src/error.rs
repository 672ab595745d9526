//! Errors, one enum per layer, wrapped by [`Error`].
//!
//! Every message reads as one line a user can act on: it names the problem and the value that
//! caused it. Panics are reserved for bugs in stepwise itself.

use thiserror::Error;

/// A Butcher tableau or Shu–Osher form that cannot describe a Runge–Kutta method.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TableauError {
    /// The tableau has no stages at all.
    #[error("tableau has no stages: `a` and `b` must be non-empty")]
    Empty,
    /// Row `row` of A does not have as many entries as A has rows.
    #[error("A is not square: row {row} has {len} entries but A has {stages} rows")]
    NotSquare {
        /// Zero-based row index.
        row: usize,
        /// Entries in that row.
        len: usize,
        /// Number of rows of A (the number of stages).
        stages: usize,
    },
    /// `b` (or `c`) does not have one entry per stage.
    #[error("`{name}` has {len} entries but A has {stages} stages")]
    WrongLength {
        /// Which vector: `b` or `c`.
        name: &'static str,
        /// Its length.
        len: usize,
        /// The number of stages.
        stages: usize,
    },
    /// A coefficient is NaN or infinite.
    #[error("coefficient {name} is not finite ({value})")]
    NonFinite {
        /// Where the coefficient sits, e.g. `a[2][1]`.
        name: String,
        /// Its value.
        value: f64,
    },
    /// A Shu–Osher form whose α and β arrays do not have the shape of an s-stage method.
    #[error("Shu–Osher form is malformed: {0}")]
    ShuOsherShape(String),
    /// More stages than the analysis accepts.
    #[error("tableau has {stages} stages; at most {max} are accepted")]
    TooManyStages {
        /// The number of stages given.
        stages: usize,
        /// The limit.
        max: usize,
    },
    /// Exact entries with square roots of different numbers (`sqrt(2)` and `sqrt(3)`).
    #[error(
        "entries {first} and {second} use different square roots; one root per tableau is supported (write the others as decimals)"
    )]
    MixedRoots {
        /// The first entry with a root.
        first: String,
        /// The entry with a different root.
        second: String,
    },
}

/// A scheme specification (`rk4`, `modified-euler:alpha=0.6`) or tableau file that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SchemeError {
    /// The id is not in the catalogue.
    #[error("unknown scheme `{id}`; known: {known}")]
    UnknownScheme {
        /// What the user wrote.
        id: String,
        /// The catalogue ids, comma separated.
        known: String,
    },
    /// A parameter the scheme does not take, or a malformed `key=value`.
    #[error("scheme `{id}`: {message}")]
    BadParameter {
        /// The scheme id.
        id: String,
        /// What is wrong.
        message: String,
    },
    /// A splitting (symplectic) method named where a Runge–Kutta tableau is needed.
    #[error(
        "`{id}` is a splitting (symplectic) method for second-order motion, not a Runge–Kutta tableau: it has no R(z); use it with `simulate`, `info` or a particle scene with forces"
    )]
    NotATableau {
        /// The splitting scheme's id.
        id: String,
    },
    /// Modified Euler's α outside (0, 1].
    #[error("modified-euler: alpha must lie in (0, 1], got {0}")]
    AlphaOutOfRange(f64),
    /// The tableau itself is invalid.
    #[error(transparent)]
    Tableau(#[from] TableauError),
    /// A tableau file could not be read or parsed.
    #[error("{path}: {message}")]
    File {
        /// The file's path as given.
        path: String,
        /// What is wrong, naming the line where known.
        message: String,
    },
}

/// Input to an analysis that has no meaningful answer.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// A number that must be finite is NaN or infinite.
    #[error("{what} must be finite, got {value}")]
    NonFinite {
        /// What the number is.
        what: &'static str,
        /// The value given.
        value: String,
    },
    /// The fudge factor must lie in (0, 1].
    #[error("fudge factor must lie in (0, 1], got {0}")]
    BadFudge(f64),
    /// A complex number could not be parsed.
    #[error("cannot read `{0}` as a complex number (examples: -3+4i, 2.5i, -1e6)")]
    BadComplex(String),
    /// A fraction or number could not be parsed.
    #[error("cannot read `{0}` as a number or fraction (examples: 0.5, \"1/6\", \"-2/3\")")]
    BadNumber(String),
    /// An exact expression (`1/4 - sqrt(3)/6`) that cannot be read or evaluated.
    #[error("cannot read `{text}` as an exact number: {reason}")]
    BadExpression {
        /// The text typed.
        text: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// A time step that could not be taken, or stepping parameters that make no sense.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum StepError {
    /// The state (or v at the state) became NaN or infinite; the last finite state is kept.
    #[error("state became non-finite at step {step} (t = {t}); last finite state kept")]
    NonFiniteState {
        /// Zero-based index of the step that failed (counted over the stepper's life).
        step: u64,
        /// The time at the start of that step (the time of the kept state).
        t: f64,
    },
    /// Newton's method did not converge, even after halving Δt `halvings` times.
    #[error(
        "Newton's method did not converge at t = {t} with Δt = {dt} after {halvings} halvings of the step; try a smaller Δt, the line search, or more Newton iterations"
    )]
    NewtonDiverged {
        /// The time at the start of the failed (sub)step.
        t: f64,
        /// The smallest Δt tried.
        dt: f64,
        /// How often Δt was halved before giving up.
        halvings: u32,
    },
    /// The scheme has no stable Δt for the bounded spectrum of the Jacobian.
    #[error(
        "at t = {t}: {scheme} has no stable Δt for eigenvalue {eigenvalue} of the Jacobian; use a scheme that has one, e.g. {suggestion}"
    )]
    NoStableDt {
        /// The time at which the spectrum was bounded.
        t: f64,
        /// The scheme's id.
        scheme: String,
        /// The (estimated) eigenvalue whose ray leaves the stability region at once.
        eigenvalue: num_complex::Complex64,
        /// Schemes that do have a stable Δt for the same spectrum, comma separated.
        suggestion: String,
    },
    /// The run would take more steps than `StepParams::max_steps` at the current Δt.
    #[error(
        "at t = {}: Δt = {dt:e} ({why}) to t = {} would take {} steps; at most {limit:e} are allowed (the step cap)",
        time(.t),
        time(.end),
        count(.steps)
    )]
    TooManySteps {
        /// The time at which the projection was made.
        t: f64,
        /// The Δt in force.
        dt: f64,
        /// Why that Δt (`fixed`, `stability-based`, …).
        why: &'static str,
        /// The run's end time.
        end: f64,
        /// The projected number of steps.
        steps: f64,
        /// The cap.
        limit: u64,
    },
    /// The run would do more work than `StepParams::max_work` at the current Δt: evaluations
    /// of v and of the Jacobian (each stability-based Δt costs one of each), projected from the
    /// work per step so far.
    #[error(
        "at t = {}: Δt = {dt:e} ({why}) to t = {} would take {} more steps and {} evaluations of v and the Jacobian in all; at most {limit:e} are allowed (the work budget){}",
        time(.t),
        time(.end),
        count(.steps),
        count(.work),
        work_hint(.why)
    )]
    TooMuchWork {
        /// The time at which the projection was made.
        t: f64,
        /// The Δt in force.
        dt: f64,
        /// Why that Δt (`fixed`, `stability-based`, …).
        why: &'static str,
        /// The run's end time.
        end: f64,
        /// The projected number of steps still to take.
        steps: f64,
        /// The projected work of the whole run.
        work: f64,
        /// The budget.
        limit: u64,
    },
    /// An error-based run used up its step cap (`StepParams::max_steps` accepted plus rejected
    /// attempts) before its end time.
    #[error(
        "at t = {t}: the error-based Δt ({dt:e} at rtol = {rtol:e}, atol = {atol:e}) used up the step cap of {limit:e} attempts ({attempts} accepted + rejected) before t = {end}; loosen the tolerances, use an implicit pair (tr-bdf2) if the problem is stiff, or raise the cap"
    )]
    StepCapReached {
        /// The time reached.
        t: f64,
        /// The controller's Δt there.
        dt: f64,
        /// The relative tolerance.
        rtol: f64,
        /// The absolute tolerance.
        atol: f64,
        /// The run's end time.
        end: f64,
        /// Attempts made (accepted + rejected).
        attempts: u64,
        /// The cap.
        limit: u64,
    },
    /// The error-based Δt fell below the resolution of t: the error estimate cannot be met.
    #[error(
        "at t = {t}: the error-based Δt fell to {dt:e}, below the resolution of t; the tolerances cannot be met here (a singularity, or tolerances below round-off?)"
    )]
    StepTooSmall {
        /// The time reached.
        t: f64,
        /// The Δt the controller asked for.
        dt: f64,
    },
    /// Δt must be positive and finite.
    #[error("time step Δt must be positive and finite, got {dt}")]
    BadDt {
        /// The Δt given.
        dt: f64,
    },
    /// A frame interval or frame count that cannot be stepped to.
    #[error("{what} must be positive and finite, got {value}")]
    BadFrames {
        /// What is wrong (`frame rate`, `frame count`, `frame time`).
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A stepping parameter is out of range.
    #[error("step parameter `{name}` = {value:?} is out of range: {expected}")]
    BadParameter {
        /// The parameter (`fudge`, `newton_tol`, …).
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// The state vector does not have the system's dimension.
    #[error("state has {got} entries but the system has dimension {expected}")]
    DimensionMismatch {
        /// `System::dim()`.
        expected: usize,
        /// The length of the state slice.
        got: usize,
    },
    /// The system's Jacobian came back with the wrong shape or block size.
    #[error("Jacobian has shape {got} but the system needs {expected}")]
    JacobianShape {
        /// The shape needed, e.g. `3×3` or `blocks of 3 dividing 10`.
        expected: String,
        /// The shape the system produced.
        got: String,
    },
    /// A dense Jacobian of this size would not fit: declare a block-diagonal Jacobian
    /// (`System::jacobian_block_size`) or step with an explicit scheme and a fixed Δt.
    #[error(
        "a dense {n}×{n} Jacobian would need {gib:.1} GiB (limit: n ≤ {limit}); declare a block-diagonal Jacobian (jacobian_block_size) or use an explicit scheme with a fixed Δt"
    )]
    DenseTooLarge {
        /// The system's dimension.
        n: usize,
        /// The largest dimension stepped with a dense Jacobian.
        limit: usize,
        /// Memory the n × n matrix would take, in GiB.
        gib: f64,
    },
    /// A tableau this stepper cannot execute.
    #[error("scheme {scheme} cannot be stepped: {reason}")]
    Unsupported {
        /// The scheme's id.
        scheme: String,
        /// The limitation, in words.
        reason: String,
    },
}

/// A time for a message: as written (`0.5`, `1000`) up to 10¹⁶, in exponent form beyond
/// (`1e308`, not 309 digits).
fn time(v: &f64) -> String {
    if v.abs() < 1e16 {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A count for a message: `4.000e8`, or `more than 1e308` when it overflowed.
fn count(v: &f64) -> String {
    if v.is_finite() {
        format!("{v:.3e}")
    } else {
        "more than 1e308".to_string()
    }
}

/// What to do about a run over the work budget, by why its Δt is what it is.
fn work_hint(why: &str) -> &'static str {
    if why.starts_with("stability") {
        ": the stability limit forces this Δt, so the problem is stiff for this scheme; an implicit scheme (backward-euler, sdirk2) with a fixed Δt takes far fewer steps"
    } else {
        ": give a larger Δt, or an implicit scheme (backward-euler, sdirk2) if the problem is stiff"
    }
}

/// A built-in problem that does not exist or has a bad parameter.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ProblemError {
    /// The name is not among the built-in problems.
    #[error("unknown problem `{name}`; known: {known}")]
    UnknownProblem {
        /// What the user wrote.
        name: String,
        /// The known names, comma separated.
        known: String,
    },
    /// A parameter the problem does not take, or a bad value.
    #[error("problem `{name}`: {message}")]
    BadParameter {
        /// The problem.
        name: String,
        /// What is wrong.
        message: String,
    },
}

/// A convergence or work-precision study that cannot give a trustworthy answer.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum StudyError {
    /// Too few levels of the Δt ladder lie in the asymptotic regime for the order fit: the rest
    /// are pre-asymptotic (too coarse, unstable or failed) or limited by round-off (too fine).
    #[error(
        "observed order not trustworthy: only {asymptotic} of {levels} Δt levels are asymptotic \
         ({pre_asymptotic} pre-asymptotic or unstable, {round_off} at round-off or reference \
         accuracy); at least {needed} are needed: change the ladder (--levels) or the problem"
    )]
    TooFewAsymptoticLevels {
        /// Levels in the asymptotic regime (the longest run of agreeing local orders).
        asymptotic: usize,
        /// Levels required.
        needed: usize,
        /// Levels in the ladder.
        levels: usize,
        /// Coarse levels outside the asymptotic regime (including unstable or failed runs).
        pre_asymptotic: usize,
        /// Fine levels whose error is at round-off (or the reference's accuracy).
        round_off: usize,
    },
    /// The problem has neither an exact solution nor a reference at the frame times.
    #[error(
        "problem `{problem}` has no exact or reference solution to measure errors against; use one of: {known}"
    )]
    NoSolution {
        /// The problem's name.
        problem: String,
        /// Problems that have one, comma separated.
        known: String,
    },
    /// A study parameter is out of range.
    /// (The value prints in Rust's shortest round-trip form: `1e308`, not 309 digits.)
    #[error("{name} = {value:?} is out of range: {expected}")]
    BadParameter {
        /// The parameter (`levels`, `frames`, `target error`, …).
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// No scheme reaches the target error on the ladder.
    #[error(
        "no scheme reaches the target error {target:e} on this Δt ladder (smallest error {best:e}); \
         raise --target-error or add levels"
    )]
    TargetNotReached {
        /// The target error.
        target: f64,
        /// The smallest error any row reached.
        best: f64,
    },
    /// A step of the study failed in a way that is not a property of the Δt (a malformed system).
    #[error(transparent)]
    Step(#[from] StepError),
    /// A particle scene of a study could not be loaded or run.
    #[error("scene `{scene}`: {message}")]
    Scene {
        /// The scene's name.
        scene: String,
        /// What went wrong.
        message: String,
    },
}

/// Why a [`Simulation`](crate::study::simulation::Simulation) (what `stability-plot simulate`
/// runs) could not be set up or did not finish. Everything but [`Failed`](Self::Failed) and a
/// [`Setup`](Self::Setup) error that is not bad input is the caller's input
/// ([`is_bad_input`](Self::is_bad_input)).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SimulationError {
    /// Neither a scheme nor a tableau file was named.
    #[error("give --scheme ID or --tableau FILE")]
    NoMethod,
    /// The scheme spec or the tableau file is unusable.
    #[error(transparent)]
    Scheme(#[from] SchemeError),
    /// The problem spec is unusable.
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// The Δt is neither a number nor `stable` nor `adaptive`.
    #[error("--dt must be a positive number or `stable`, got `{0}`")]
    BadDt(String),
    /// A splitting method asked to step a first-order problem.
    #[error(
        "{id} is a splitting method for second-order motion (x' = v, v' = a): problem `{problem}` \
         is first order; use it on spring or van-der-pol, or pick a Runge–Kutta scheme"
    )]
    SplittingOnFirstOrder {
        /// The splitting method's id.
        id: String,
        /// The problem's name.
        problem: String,
    },
    /// A splitting method asked for the stability-based Δt, which needs R(z).
    #[error(
        "{id} has no R(z), so no stability-based Δt: on an oscillator of frequency ω it is \
         stable for ωΔt < {bound} (info --scheme {id}); give --dt"
    )]
    SplittingHasNoStableDt {
        /// The splitting method's id.
        id: String,
        /// Its stability bound on ωΔt for an oscillator.
        bound: crate::analysis::Limit,
    },
    /// Tolerances given without the error-based Δt they belong to.
    #[error("--rtol and --atol are the tolerances of --dt adaptive; give --dt adaptive")]
    TolerancesWithoutAdaptive,
    /// The error-based Δt asked of a method without embedded weights.
    #[error(
        "--dt adaptive needs an error estimate, and {id} has no embedded weights b_hat; use a \
         pair (dormand-prince, bogacki-shampine, tsitouras5, heun-euler, tr-bdf2) or a \
         tableau with b_hat"
    )]
    NoErrorEstimate {
        /// The method's id.
        id: String,
    },
    /// The end time is not positive and finite.
    #[error("--t-end must be positive and finite, got {0}")]
    BadEndTime(f64),
    /// No frames asked for.
    #[error("--frames must be at least 1, got 0")]
    NoFrames,
    /// More frames than [`MAX_FRAMES`](crate::study::simulation::MAX_FRAMES).
    #[error("--frames must be at most {max}, got {frames}")]
    TooManyFrames {
        /// The frames asked for.
        frames: usize,
        /// The most allowed.
        max: usize,
    },
    /// The stepper or the Δt policy refused its parameters (bad input when
    /// [`StepError::BadDt`], [`StepError::BadFrames`] or [`StepError::BadParameter`]).
    #[error(transparent)]
    Setup(StepError),
    /// A fixed Δt over the run would exceed the step cap or the work budget, known before the
    /// run.
    #[error(transparent)]
    OverBudget(StepError),
    /// The run started and failed (a non-finite state, Newton giving up, no stable Δt, the
    /// budget reached).
    #[error("{id} on {problem}: {source}")]
    Failed {
        /// The method's id.
        id: String,
        /// The problem's name.
        problem: String,
        /// What failed.
        source: StepError,
    },
}

impl SimulationError {
    /// Whether the input is at fault (the CLI's exit 2) rather than the run (exit 1).
    ///
    /// ```
    /// # use stepwise::error::{SimulationError, StepError};
    /// assert!(SimulationError::NoFrames.is_bad_input());
    /// assert!(SimulationError::Setup(StepError::BadDt { dt: -1.0 }).is_bad_input());
    /// let nan = StepError::NonFiniteState { step: 7, t: 3.5 };
    /// assert!(!SimulationError::Setup(nan.clone()).is_bad_input());
    /// let failed = SimulationError::Failed { id: "rk4".into(), problem: "decay".into(), source: nan };
    /// assert!(!failed.is_bad_input());
    /// ```
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Setup(e) => e.is_bad_input(),
            Self::Failed { .. } => false,
            _ => true,
        }
    }
}

impl StepError {
    /// Whether the caller's input is at fault: a bad Δt, frame interval or count, or step
    /// parameter (rather than a run that failed, or a system the stepper cannot handle).
    ///
    /// ```
    /// # use stepwise::error::StepError;
    /// assert!(StepError::BadDt { dt: 0.0 }.is_bad_input());
    /// assert!(!StepError::NonFiniteState { step: 0, t: 0.0 }.is_bad_input());
    /// ```
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            Self::BadDt { .. } | Self::BadFrames { .. } | Self::BadParameter { .. }
        )
    }
}

/// Any error stepwise reports.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// From the scheme layer.
    #[error(transparent)]
    Scheme(#[from] SchemeError),
    /// From the tableau layer.
    #[error(transparent)]
    Tableau(#[from] TableauError),
    /// From the analysis layer.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// From the stepping layer.
    #[error(transparent)]
    Step(#[from] StepError),
    /// From the built-in problems.
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// From the accuracy and cost studies.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// From a simulation of a built-in problem.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// Any other invalid input, with its message.
    #[error("{0}")]
    Input(String),
    /// File-system trouble, naming the path.
    #[error("{path}: {source}")]
    Io {
        /// The path involved.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}
