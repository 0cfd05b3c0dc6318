//! The integration tests of magsonde-study in one binary (one link step), a module
//! per former test file.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test code: a panic is how it reports a failure"
)]

mod bad_lab_inputs;
mod default_path_coverage;
mod design_scenario;
mod hypothesis_ids;
mod lab_input;
mod options;
mod parser_props;
mod recorded;
mod simulated_coverage;
mod streaming;
mod timing_props;
