//! magsonde-study: the workflows of magsonde, callable from Rust.
//!
//! - [`input`]: calibration data from CSV text: reduced tables, time series, lab files
//!   and run sheets.
//! - [`recorded`]: a recorded multi-rate experiment calibrated rate by rate, with the
//!   frequency analysis that says roll-off, constant (mount error) or undecided.
//!
//! The crate does no file I/O and prints nothing: callers hand it text and
//! typed configuration, and get results back as data.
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

pub mod input;
pub mod recorded;
