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
