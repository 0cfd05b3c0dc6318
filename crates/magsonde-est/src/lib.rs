//! magsonde-est: calibration estimators for single-axis magnetometers.
//!
//! - [`ols`]: ordinary and weighted linear least squares (QR/SVD, never the normal equations)
//!   with everything statsmodels' `OLSResults` and `OLSInfluence` report: standard errors,
//!   t and p-values, confidence intervals, R², F, information criteria, condition number,
//!   leverage, studentized residuals, Cook's distance, DFFITS, the Bonferroni outlier test,
//!   and confidence/prediction bands.
//! - [`outliers`]: auditable outlier policies (none, manual removal, iterative Bonferroni
//!   removal, Huber and Tukey-bisquare robust regression by IRLS), each recording what was
//!   removed or downweighted, why (typed reasons with their numbers), and the fit before and
//!   after.
//!
//! est writes no prose: verdicts, outlier reasons and the other results carry typed reasons
//! with their numbers, and `magsonde-report` words them (with the one p-value rule,
//! `magsonde_report::format::p_value`).
//! - [`reduce`]: record reductions.
//! - [`inverse`]: which parameter value of each candidate explanation reproduces an observed
//!   scale-factor ratio, and how plausible it is.
//! - [`freq`]: the cutoff frequency from amplitude against spin frequency.
//! - [`response`]: the low-pass gains and phase lags and the mount-error ratio, one home
//!   each.
//! - [`rate_models`]: roll-off or mount error? Constant, first-order, second-order and
//!   scaled roll-off models of the ratio (and phase lag) against spin rate, the boundary
//!   likelihood-ratio test, the verdict and the rate to record next.
//! - [`design`]: experiment design: information matrices, D- and A-optimal angle sets,
//!   curvature and Eq 4/5 power, and the frequency plan.
//!
//! # Example: the average-output calibration of ARL-MR-524, Data Set 2
//!
//! ```
//! use magsonde_est::ols::{fit_line, FitConfig};
//! use magsonde_est::outliers::{apply_policy_line, OutlierPolicy};
//!
//! // Table 2: angle of the spin axis to the field (deg) and average output (bits).
//! let angle = [180.0, 0.0, 180.0, 0.0, 343.7, 17.4, 238.8, 256.6, 190.1, 196.8, 214.1, 14.6];
//! let avg = [79.0, 99.0, 82.0, 104.0, 98.0, 98.0, 84.5, 86.0, 79.0, 79.5, 80.5, 98.0];
//! let cos: Vec<f64> = angle.iter().map(|a: &f64| a.to_radians().cos()).collect();
//!
//! let cfg = FitConfig::default();
//! let all = fit_line(&cos, &avg, &cfg)?;
//! assert!(all.warnings.is_empty());
//!
//! // The report removes observations 3 and 4 and prints y = 9.76x + 88.77.
//! let policy: OutlierPolicy = "manual:3,4".parse()?;
//! let out = apply_policy_line(&cos, &avg, &policy, &cfg)?;
//! let after = out.after.linear().expect("a removal policy refits by OLS");
//! assert_eq!(format!("{:.2} {:.2}", after.params[1], after.params[0]), "9.76 88.77");
//! let (fit, lo, hi) = after.predict_mean_ci(&[1.0, 0.5])?;
//! assert!(lo < fit && fit < hi);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod calib;
pub mod design;
pub mod freq;
pub mod inverse;
pub mod ols;
pub mod outliers;
pub mod rate_models;
pub mod reduce;
pub mod response;
pub mod sample;
