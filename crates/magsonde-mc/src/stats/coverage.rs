//! Coverage of confidence intervals.

use serde::{Deserialize, Serialize};

/// A confidence interval `[low, high]` reported by an estimator for one trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
}

impl Interval {
    /// The interval `[low, high]`.
    pub const fn new(low: f64, high: f64) -> Self {
        Interval { low, high }
    }

    /// Both ends finite and `low ≤ high`.
    pub fn is_valid(&self) -> bool {
        self.low.is_finite() && self.high.is_finite() && self.low <= self.high
    }

    /// `low ≤ value ≤ high` (closed interval).
    pub fn contains(&self, value: f64) -> bool {
        self.low <= value && value <= self.high
    }
}

/// Counts how often an estimator's interval contains the truth.
///
/// ```text
/// ĉ = k / m,      se(ĉ) = √( ĉ (1 − ĉ) / m )
/// ```
///
/// Legend: `m` number of trials with a valid interval
/// ([`Interval::is_valid`]), `k` number of those whose closed interval
/// contains the truth, `ĉ` the estimated coverage probability, `se(ĉ)` its
/// binomial (Wald) standard error. A nominal 95 % interval is well calibrated
/// when ĉ is within about 2 se of 0.95.
///
/// Integer counts only, so merging is exactly order-independent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Coverage {
    trials: u64,
    hits: u64,
    invalid: u64,
}

impl Coverage {
    /// An empty counter.
    pub const fn new() -> Self {
        Coverage {
            trials: 0,
            hits: 0,
            invalid: 0,
        }
    }

    /// Count one interval against `truth`. An invalid interval (non-finite
    /// end, or low > high) or a non-finite truth is counted in
    /// [`invalid`](Self::invalid) and not in the coverage.
    pub fn push(&mut self, interval: Interval, truth: f64) {
        if !interval.is_valid() || !truth.is_finite() {
            self.invalid += 1;
            return;
        }
        self.trials += 1;
        if interval.contains(truth) {
            self.hits += 1;
        }
    }

    /// Fold another counter into this one.
    pub fn merge(&mut self, other: &Coverage) {
        self.trials += other.trials;
        self.hits += other.hits;
        self.invalid += other.invalid;
    }

    /// m: trials with a valid interval.
    pub fn trials(&self) -> u64 {
        self.trials
    }

    /// k: valid intervals that contain the truth.
    pub fn hits(&self) -> u64 {
        self.hits
    }

    /// Intervals that were not valid.
    pub fn invalid(&self) -> u64 {
        self.invalid
    }

    /// ĉ = k / m; `None` if m = 0.
    pub fn fraction(&self) -> Option<f64> {
        (self.trials > 0).then(|| self.hits as f64 / self.trials as f64)
    }

    /// se(ĉ) = √(ĉ (1 − ĉ) / m); `None` if m = 0.
    pub fn standard_error(&self) -> Option<f64> {
        self.fraction()
            .map(|c| (c * (1.0 - c) / self.trials as f64).max(0.0).sqrt())
    }
}
