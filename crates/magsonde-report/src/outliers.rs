//! The sentences of the outlier audit: the one place that words the typed reasons
//! `magsonde_est::outliers` returns (a removal's [`RemovalReason`], a robust weight's
//! [`DownweightReason`], the Bonferroni iteration's [`StopReason`]). The text report and
//! the `calibrate --json` document ([`crate::json`]) take their sentences from here.
//!
//! Numbers go through [`crate::format`]: [`num`] for `|t|`, a weight and `|z|` (4
//! decimals), [`p_relation`] for the adjusted p-value; α and a tuning constant `c` print
//! as given.

use magsonde_est::outliers::{Downweight, DownweightReason, RemovalReason, StopReason};

use crate::format::{num, p_relation};

/// Why an observation was removed, with the rule's numbers.
///
/// ```
/// use magsonde_est::outliers::RemovalReason;
/// use magsonde_report::outliers::removal_reason;
/// let r = RemovalReason::Manual { obs: 3, nobs: 12 };
/// assert_eq!(removal_reason(&r), "removed manually (observation 3 of 12)");
/// let r = RemovalReason::Bonferroni { step: 1, abs_t: 4.21, nobs: 12, p_adjusted: 0.0123, alpha: 0.05 };
/// assert_eq!(
///     removal_reason(&r),
///     "Bonferroni outlier test, step 1: |t| = 4.2100 is the largest externally studentized \
///      residual of 12 observations; adjusted p = 0.0123 < α = 0.05"
/// );
/// ```
#[must_use]
pub fn removal_reason(r: &RemovalReason) -> String {
    match *r {
        RemovalReason::Manual { obs, nobs } => {
            format!("removed manually (observation {obs} of {nobs})")
        }
        RemovalReason::Bonferroni {
            step,
            abs_t,
            nobs,
            p_adjusted,
            alpha,
        } => format!(
            "Bonferroni outlier test, step {step}: |t| = {} is the largest externally \
             studentized residual of {nobs} observations; adjusted p {} < α = {alpha}",
            num(abs_t, 4),
            p_relation(p_adjusted)
        ),
    }
}

/// Why an observation has a robust weight below 1: the rule, the weight and `|z|`.
///
/// ```
/// use magsonde_est::outliers::{Downweight, DownweightReason};
/// use magsonde_report::outliers::downweight_reason;
/// let d = Downweight { obs: 4, weight: 0.5, scaled_resid: -2.69, reason: DownweightReason::Huber { c: 1.345 } };
/// assert_eq!(
///     downweight_reason(&d),
///     "Huber weight c/|z| = 0.5000 (|z| = 2.6900 > c = 1.345, z = residual / MAD scale)"
/// );
/// ```
#[must_use]
pub fn downweight_reason(d: &Downweight) -> String {
    let (w, z) = (num(d.weight, 4), num(d.scaled_resid.abs(), 4));
    match d.reason {
        DownweightReason::Huber { c } => {
            format!("Huber weight c/|z| = {w} (|z| = {z} > c = {c}, z = residual / MAD scale)")
        }
        DownweightReason::TukeyRejected { c } => {
            format!("rejected by Tukey bisquare: |z| = {z} > c = {c} (z = residual / MAD scale)")
        }
        DownweightReason::Tukey { c } => {
            format!("Tukey bisquare weight (1 - (z/c)^2)^2 = {w} (|z| = {z}, c = {c})")
        }
    }
}

/// Why the iterative Bonferroni test stopped.
///
/// ```
/// use magsonde_est::outliers::StopReason;
/// use magsonde_report::outliers::stop_reason;
/// assert_eq!(stop_reason(StopReason::TooFewObservations), "fewer than p + 2 observations remain");
/// ```
#[must_use]
pub fn stop_reason(r: StopReason) -> &'static str {
    match r {
        StopReason::NoneSignificant => "the most extreme remaining observation is not significant",
        StopReason::TooFewObservations => "fewer than p + 2 observations remain",
    }
}
