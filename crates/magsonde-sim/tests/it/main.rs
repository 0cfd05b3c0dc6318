//! The integration tests of magsonde-sim in one binary (one link step), a module
//! per former test file.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test code: a panic is how it reports a failure"
)]

mod adc;
mod analog_output;
mod block_kernel;
#[path = "../common/mod.rs"]
mod common;
mod determinism;
mod filter_response;
mod ideal_chain;
mod lockstep_kernel;
mod noise_stats;
mod proptests;
mod record_rng;
mod validation;
