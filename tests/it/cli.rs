//! Drives the binary: outputs of `info` and `blowup`, and every bad input → one line, exit 2.
