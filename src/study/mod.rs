//! Accuracy and cost as data (no drawing): the built-in [`problems`] shared by tests, studies,
//! the book and the CLI; [`convergence`] studies (Δt ladder, errors, observed order) and
//! work-precision [`cost`] (error against v-evaluations and wall time); a problem stepped frame
//! by frame and summarised ([`simulate`]).

pub mod convergence;
pub mod cost;
pub mod problems;
pub mod simulate;
pub mod tvd;
