//! The error type of the report crate.

use magsonde_plot::PlotError;

/// A document or figure that cannot be produced from the results handed in.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A figure could not be drawn (no finite data, a non-positive value on
    /// a log axis, …).
    #[error("cannot draw the {what} ({stem}): {source}")]
    Figure {
        /// What the figure shows, e.g. `average line of best fit`.
        what: String,
        /// The figure's file stem.
        stem: String,
        /// Why it could not be drawn.
        source: PlotError,
    },
    /// A value handed to the renderer is out of its range, or a derived
    /// quantity (a band, an interval) cannot be computed.
    #[error("{0}")]
    Invalid(String),
}

/// Result alias of the report crate.
pub type Result<T> = std::result::Result<T, ReportError>;
