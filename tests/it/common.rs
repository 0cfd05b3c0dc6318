//! Helpers shared by the CLI test modules.

use std::process::Command;

/// The `magsonde` binary under test.
pub fn magsonde() -> Command {
    Command::new(env!("CARGO_BIN_EXE_magsonde"))
}

/// 2 sweep points × 1700 trials = 4 chunks of 500 (the last partial) each;
/// two estimators (one with the joint fit); per-trial output.
pub const TWO_POINT_SCENARIO: &str = include_str!("two_point.toml");
