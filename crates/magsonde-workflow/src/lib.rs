//! magsonde-workflow: magsonde's long workflows end to end, callable from
//! Rust: a Monte Carlo run with its checkpoints, its resumption and its
//! shards, the merge of shards, and the discrepancy study.
//!
//! - [`run`]: a scenario run into a directory ([`run::run_scenario`]),
//!   continued from its checkpoint ([`run::resume`]), or one shard of it
//!   ([`run::run_shard`]);
//! - [`merge`]: shards folded into the single run's outputs;
//! - [`study`]: the discrepancy study's report, figures and runs;
//! - [`calibrate`]: data files to a calibration, its report, JSON and figures, the files
//!   read as streams on several threads by [`read`];
//! - [`bench`](mod@bench): the reference workload report-mc timed in this process, and the
//!   [`bench::Probe`] through which the benchmarks read the operating system's
//!   figures of a process (CPU time, peak memory, load);
//! - [`bench_recorded`]: the recorded-data benchmark's recording and the
//!   timing of `magsonde calibrate` on it, run as a child process
//!   ([`bench_recorded::child`]);
//! - [`store`]: the [`Store`] the workflows read and write through (the
//!   binary's is the file system; [`MemoryStore`] keeps files in memory);
//! - [`monitor`]: the [`Monitor`] that hears progress and warnings;
//! - [`figures`]: figures written through the store and embedded in
//!   report.html from memory.
//!
//! The crate opens no file and prints nothing: every byte goes through the
//! caller's [`Store`] and every message through its [`Monitor`]. The one
//! process it starts is the benchmark's child ([`bench_recorded::child`]),
//! whose memory the caller's [`bench::Probe`] reads.
//!
//! # Example: a small run, in memory
//!
//! ```
//! use std::path::Path;
//! use magsonde_mc::scenario::Scenario;
//! use magsonde_workflow::run::{run_scenario, RunSettings, Workers};
//! use magsonde_workflow::{MemoryStore, Silent};
//!
//! let toml = r#"
//! name = "tiny"
//! [sensor]
//! bias = 88.77
//! scale_factor = 82.0
//! mount_deg = 75.0
//! [experiment]
//! field = 0.46
//! angles_deg = [180.0, 0.0, 343.7, 17.4, 238.8, 256.6]
//! spin_hz = 10.0
//! sample_rate_hz = 1000.0
//! cycles = 2
//! [monte_carlo]
//! trials = 20
//! seed = 1
//! [[analysis.estimator]]
//! name = "report"
//! sensor = "inclined"
//! mount_deg = 75.0
//! level = "mean"
//! amplitude = "p2p"
//! outliers = "none"
//! "#;
//! let sc = Scenario::parse("tiny.toml", toml).unwrap();
//! let store = MemoryStore::new();
//! let settings = RunSettings {
//!     workers: Workers::Threads(Some(1)),
//!     progress: false,
//!     figures: None,
//!     distributions: false,
//! };
//! let outcome = run_scenario(&store, &Silent, &sc, Path::new("out"), &settings).unwrap();
//! assert_eq!(outcome.result.points.len(), 1);
//! assert!(store.get(Path::new("out/summary.json")).is_some());
//! ```
#![deny(missing_docs)]

pub mod bench;
pub mod bench_recorded;
pub mod calibrate;
pub mod certificate;
pub mod design;
pub mod error;
pub mod figures;
pub mod merge;
pub mod monitor;
pub mod plot;
pub mod read;
pub mod run;
pub mod simulate;
pub mod store;
pub mod study;

pub use error::{Error, ErrorKind, Result};
pub use monitor::{Monitor, Silent};
pub use store::{MemoryStore, Store};

/// The program version written into every output and checked on resume and
/// merge.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
