//! Shared fixtures: tolerances with their reasons, and a helper that drives the binary.

use std::process::{Command, Output};

/// The catalogue issue: every limit exact to 1e-10 relative.
pub const LIMIT_RTOL: f64 = 1e-10;

/// Run `stability-plot` with `args`; returns the whole output.
pub fn run_cli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stability-plot"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Assert `a` and `b` agree to `rtol` relative.
#[track_caller]
pub fn assert_rel(a: f64, b: f64, rtol: f64) {
    assert!(
        (a - b).abs() <= rtol * b.abs().max(1e-300),
        "{a} vs {b} (rtol {rtol})"
    );
}
