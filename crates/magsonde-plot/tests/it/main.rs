//! The integration tests of magsonde-plot in one binary (one link step), a module
//! per former test file.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test code: a panic is how it reports a failure"
)]

#[path = "../common/mod.rs"]
mod common;
mod errors;
mod figures;
mod font;
