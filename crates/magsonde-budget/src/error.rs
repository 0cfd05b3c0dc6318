//! Errors of the budget engine.

use thiserror::Error;

/// Why a budget could not be evaluated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BudgetError {
    /// An input quantity is unusable.
    #[error("input `{name}`: {what}")]
    InvalidInput {
        /// The input's name.
        name: String,
        /// What is wrong and the expected form.
        what: String,
    },
    /// A configuration value is out of range.
    #[error("{0}")]
    InvalidConfig(String),
    /// The calibration is not of the inclined sensor (the one the model covers).
    #[error("an uncertainty budget needs the inclined sensor's calibration")]
    NotInclined,
    /// The model could not be evaluated at the estimates, or gave a
    /// non-finite value or sensitivity.
    #[error("the model cannot be evaluated: {0}")]
    Model(String),
    /// The declared correlations do not form a positive semi-definite matrix,
    /// or correlate an input that is not normal.
    #[error("correlations: {0}")]
    Correlation(String),
    /// Too many Monte Carlo draws failed to give a value.
    #[error(
        "{failed} of {trials} Monte Carlo draws gave no value (the model failed); the first: {first}"
    )]
    Draws {
        /// Draws that failed.
        failed: u64,
        /// Draws made.
        trials: u64,
        /// The first failure's message.
        first: String,
    },
}
