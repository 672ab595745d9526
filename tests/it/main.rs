//! One integration-test binary. Each module says what belongs in it.

mod common;

mod analysis;
mod catalogue;
mod cli;
mod integrate;
mod particles;
