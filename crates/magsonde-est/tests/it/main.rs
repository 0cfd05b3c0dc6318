//! The integration tests of magsonde-est in one binary (one link step), a module
//! per former test file.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test code: a panic is how it reports a failure"
)]

mod calib_closed_forms;
mod calib_errors;
mod calib_reference;
mod calib_robust;
#[path = "../common/mod.rs"]
mod common;
mod design;
mod design_power;
mod fieller_set;
mod freq_fit;
mod inverse_closed_forms;
mod inverse_errors;
mod inverse_report;
mod ols_errors;
mod ols_overflow;
mod ols_props;
mod ols_reference;
mod ols_report;
mod outliers_policies;
mod outliers_props;
mod outliers_reference;
mod rate_models;
mod rate_verdict_table;
mod reduce_closed_forms;
mod reduce_errors;
mod reduce_noise;
mod reduce_props;
mod reduce_sine;
mod reduce_streaming;
mod reduce_times;
#[path = "../common/reduce_tol.rs"]
mod reduce_tol;
mod report_arl_mr_524;
