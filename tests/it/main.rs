//! One integration-test binary. Each module says what belongs in it.

mod common;

mod adaptive;
mod adaptive_study;
mod analysis;
mod block;
mod book;
mod book_exercises;
mod book_experiments;
mod book_generated;
mod catalogue;
mod cli;
mod examples;
mod explorer;
mod figures;
mod fuzz;
mod health;
mod hostile;
mod integrate;
mod particle_steppers;
mod particles;
mod polar;
mod render;
mod study;
mod symplectic;
