//! The integration tests of magsonde-mc in one binary (one link step), a module
//! per former test file.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test code: a panic is how it reports a failure"
)]

mod adaptive_stopping;
mod bench_reference;
mod bench_scenario;
mod bits_packed;
mod checkpoint_roundtrip;
mod discrepancy_scenarios;
mod engine_adaptive;
mod engine_batched_points;
mod engine_coverage;
mod engine_lean_calibration;
mod engine_noise_free;
mod engine_scenario_errors;
mod engine_truth;
mod fuzz_props;
mod scenario_docs;
mod scenario_parse;
#[path = "../stats_common/mod.rs"]
mod stats_common;
mod stats_coverage;
mod stats_moments;
mod stats_quantiles;
mod summary_export;
mod sweep_apply;
mod sweep_expand;
