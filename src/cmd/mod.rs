//! One module per subcommand.

pub mod bench;
pub mod bench_recorded;
pub mod calibrate;
pub mod design;
pub mod merge;
pub mod plot;
pub mod run;
pub mod simulate;
pub mod study;

use crate::error::CliResult;

/// The job that `magsonde` runs with no arguments (and so `cargo run --release`).
///
/// It runs the quick discrepancy study into `out/` (`magsonde study`), with
/// progress lines on stderr and the path of `out/report.md` on stdout.
pub fn default_job() -> CliResult {
    study::run(&study::StudyArgs::default_job())
}
