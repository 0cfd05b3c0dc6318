//! The integration tests of magsonde-workflow in one binary (one link step),
//! a module per workflow. They run the workflows on a [`MemoryStore`], so
//! they check every byte a workflow writes without touching the disk.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "test code: a panic is how it reports a failure"
)]

mod bench_recorded;
mod calibrate;
mod common;
mod memory;
mod run;
mod study;
