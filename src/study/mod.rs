//! Accuracy and cost as data (no drawing): the built-in [`problems`] shared by tests, studies,
//! the book and the CLI.

pub mod problems;
