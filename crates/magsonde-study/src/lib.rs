//! magsonde-study: the workflows of magsonde, callable from Rust.
//!
//! - [`input`]: calibration data from CSV, read as a stream: reduced tables, time
//!   series, lab files and run sheets.
//! - [`columns`]: the same data from named columns in memory (the Python package's
//!   arrays and data frames).
//! - [`calibration`]: one data set's calibration: `--reduce` names, the
//!   reduction of a time series, and the checks of unusable data.
//! - [`design`]: experiment design (`magsonde design`): optimal angle sets,
//!   predicted standard errors and powers, the frequency plan, each checked
//!   by a seeded Monte Carlo (record level or through the engine).
//! - [`discrepancy`]: the ARL-MR-524 discrepancy study (`magsonde study`):
//!   the report reproduced, inverse fits, the hypothesis scenarios and the
//!   frequency experiment, as data.
//! - [`options`]: the options as typed names ([`options::Opt`]) and the errors that
//!   name them, spelled by the caller: the CLI as flags, the Python package as keywords.
//! - [`record`]: a time-series record checked and reduced as it is read, without its
//!   samples.
//! - [`recorded`]: a recorded multi-rate experiment calibrated rate by rate, with the
//!   frequency analysis that says roll-off, constant (mount error) or undecided.
//!
//! The crate does no file I/O and prints nothing: callers hand it text or a reader
//! and typed configuration, and get results back as data.
//!
//! # Example: read a reduced table
//!
//! ```
//! use std::path::Path;
//! use magsonde_study::input::{self, Data};
//!
//! let text = "angle_deg,average,amplitude\n0,99,0\n90,89,31\n180,79,0\n";
//! let Data::Table(rows) = input::parse(Path::new("t.csv"), text)? else {
//!     panic!("a reduced table");
//! };
//! assert_eq!(rows.len(), 3);
//! assert_eq!(rows[1].amplitude, 31.0);
//! # Ok::<(), magsonde_study::input::InputError>(())
//! ```
#![deny(missing_docs)]

pub mod calibration;
pub mod columns;
pub mod design;
pub mod discrepancy;
pub mod input;
pub mod options;
pub mod record;
pub mod recorded;
