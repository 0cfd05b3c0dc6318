//! magsonde-report: results of magsonde's workflows rendered as documents.
//!
//! - [`figures`]: figure assembly. Estimator, simulator and Monte Carlo
//!   results become the view models of `magsonde-plot`, rendered in memory as
//!   [`figures::Rendered`] figures (a file stem and PNG or SVG bytes).
//! - [`format`](mod@format): number formatting, one home for every renderer.
//! - [`doc`]: a report document (headings, tables with units, a boxed verdict),
//!   rendered to text and to Markdown from one source.
//! - [`calibration`]: the readable report of `magsonde calibrate`.
//! - [`design`]: the experiment design's text table and figures.
//! - [`html`]: the self-contained `report.html` exporter (figures embedded,
//!   results as JSON, no script, nothing fetched).
//! - [`run`]: the Markdown document of a Monte Carlo run, and of a text
//!   report with figures (calibrate, design), for report.html.
//! - [`recorded`] and [`recorded_figures`]: the per-rate and frequency section, and the
//!   figures, of a recorded multi-rate experiment.
//! - [`study`]: the discrepancy study's `report.md` and phase-lag figure.
//! - [`verdict`]: the sentences of the frequency analysis (the verdict's reason, the
//!   latency's, a misfit's hints), the one place that words est's typed reasons.
//! - [`outliers`]: the sentences of the outlier audit (why an observation was removed or
//!   downweighted, why the Bonferroni test stopped), the one place that words those reasons.
//! - [`warning`]: the sentences of the calibration's warnings whose numbers study keeps
//!   typed.
//! - [`json`]: the `magsonde calibrate --json` documents, the typed results with every
//!   reason as its sentence.
//!
//! The crate does no file I/O and prints nothing: the caller writes what it
//! returns.
//!
//! # Example: the twelve calibration figures of ARL-MR-524 Data Set 2
//!
//! ```
//! use magsonde_est::calib::{calibrate, CalRecord, CalibrationConfig, SensorGeometry};
//! use magsonde_est::ols::FitConfig;
//! use magsonde_est::outliers::OutlierPolicy;
//! use magsonde_report::figures::{calibration_figures, CalFigureConfig};
//!
//! let table = [
//!     (180.0, 79.0, 0.0), (0.0, 99.0, 0.0), (180.0, 82.0, 0.0), (0.0, 104.0, 0.0),
//!     (343.7, 98.0, 10.0), (17.4, 98.0, 9.0), (238.8, 84.5, 26.5), (256.6, 86.0, 30.0),
//!     (190.1, 79.0, 6.0), (196.8, 79.5, 9.5), (214.1, 80.5, 17.5), (14.6, 98.0, 7.0),
//! ];
//! let records: Vec<CalRecord> = table
//!     .iter()
//!     .map(|&(angle_deg, average, amplitude)| CalRecord { angle_deg, average, amplitude })
//!     .collect();
//! let cfg = CalibrationConfig {
//!     field: 0.46,
//!     geometry: SensorGeometry::Inclined { mount_deg: 75.0 },
//!     fit: FitConfig::default(),
//!     average_outliers: OutlierPolicy::Manual(vec![3, 4]),
//!     amplitude_outliers: OutlierPolicy::None,
//! };
//! let cal = calibrate(&records, &cfg)?;
//! let figs = calibration_figures(&cal, "Data Set 2", &CalFigureConfig::default())?;
//! assert_eq!(figs.len(), 12);
//! assert_eq!(figs[0].file_name(), "data-set-2-average-fit.png");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod bench;
pub mod calibration;
pub mod certificate;
pub mod design;
pub mod doc;
mod error;
pub mod figures;
pub mod format;
pub mod html;
pub mod json;
pub mod outliers;
pub mod recorded;
pub mod recorded_figures;
pub mod run;
pub mod study;
pub mod summary;
pub mod verdict;
pub mod warning;

pub use error::{ReportError, Result};
