//! A command's failure, shared by both binaries: bad input exits 2, a run that failed exits 1.

/// Why a command stopped: bad input (exit 2) or a run that failed (exit 1).
#[derive(Debug)]
pub enum Failure {
    /// The user's input (an argument, a scene or tableau file, an output path) is unusable.
    Usage(String),
    /// The computation itself failed.
    Run(String),
}

impl Failure {
    /// The process exit status: 2 for bad input, 1 for a failed run.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Usage(_) => 2,
            Failure::Run(_) => 1,
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Usage(m) | Failure::Run(m) => f.write_str(m),
        }
    }
}

/// A typed library error is bad input unless the caller maps it to [`Failure::Run`].
impl<E: std::error::Error> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Usage(e.to_string())
    }
}
