//! The integration tests of the magsonde binary (each test runs the CLI as a user would) in one binary (one link step), a module
//! per former test file.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "example code: a panic with a message is its error report"
)]

mod bad_inputs;
mod bench_cli;
mod calibrate_cli;
mod common;
mod design_cli;
#[path = "../html_check/mod.rs"]
mod html_check;
mod no_nonfinite_output;
mod plots_cli;
mod resume_cli;
mod run_cli;
mod run_plots_cli;
mod shard_cli;
mod simulate_cli;
mod study_cli;
