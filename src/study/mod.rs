//! Accuracy and cost as data (no drawing): the built-in [`problems`] shared by tests, studies,
//! the book and the CLI; [`convergence`] studies (Δt ladder, errors, observed order) and
//! work-precision [`cost`] (error against v-evaluations and wall time); the [`adaptive`] study
//! (constant, stability-based and error-based Δt at the frame times: is adaptivity worth it?);
//! a [`simulation`] of a built-in problem frame by frame (what `stability-plot simulate` prints).

pub mod adaptive;
pub mod convergence;
pub mod cost;
pub mod energy;
pub mod precise;
pub mod problems;
pub mod simulation;
pub mod tvd;
