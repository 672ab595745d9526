//! One integration-test binary. Each module says what belongs in it.

mod common;

mod analysis;
mod book;
mod catalogue;
mod cli;
mod examples;
mod figures;
mod health;
mod integrate;
mod particles;
mod render;
mod study;
