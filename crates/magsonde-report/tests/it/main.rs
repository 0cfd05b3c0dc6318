//! The integration tests of magsonde-report in one binary, a module per
//! concern.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test code: a panic is how it reports a failure"
)]

mod certificate;
mod html_safety;
mod outliers;
mod summary_table;
mod verdict;
