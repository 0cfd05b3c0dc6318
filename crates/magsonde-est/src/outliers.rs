//! Auditable outlier policies for linear calibration fits.
//!
//! Every policy returns a [`PolicyOutcome`]: the OLS fit of all observations (`before`), the
//! fit after the policy (`after`), what was removed ([`Removal`]) or downweighted
//! ([`Downweight`]) and why (the typed [`RemovalReason`] and [`DownweightReason`] with the
//! rule's numbers; `magsonde_report::outliers` words them, est writes no prose), and one
//! weight per original observation.
//! Observations are numbered from 1 in input order, as ARL-MR-524 counts them; numbers always
//! refer to the original input, also after earlier removals.
//!
//! # Policies ([`OutlierPolicy`])
//!
//! - **None** (CLI `none`): `after` is the OLS fit of all data.
//! - **Manual** (CLI `manual:3,5`): remove the listed observations and refit. Numbers out of
//!   `1..=n`, duplicates, or leaving no residual degree of freedom are errors.
//! - **Iterative Bonferroni** (CLI `bonferroni`, `bonferroni:0.05`): compute the externally
//!   studentized residuals `tᵢ` of the current fit (see [`crate::ols`]), take the observation
//!   with the largest `|tᵢ|` (the first one on ties), and its Bonferroni-adjusted p-value
//!   `min(1, m · 2P(T_{m−p−1} > |tᵢ|))` on the `m` observations of the current fit
//!   (statsmodels `outlier_test(method='bonf')`). If that p-value is `< α` the observation is
//!   removed and the model refitted; repeat. The iteration **stops** (not an error) when no
//!   observation is significant, or when fewer than `p + 2` observations remain (the test
//!   needs `m − p − 1 ≥ 1` degrees of freedom); [`PolicyOutcome::stop`] says which. Each test
//!   is recorded in [`PolicyOutcome::steps`].
//! - **Huber** (CLI `huber`, `huber:1.345`) and **Tukey bisquare** (CLI `tukey`, `tukey:4.685`):
//!   M-estimation by iteratively reweighted least squares, see [`fit_robust`].
//!
//! # Robust regression (IRLS)
//!
//! ```text
//! minimise  Σ ρ(eᵢ/s),   eᵢ = yᵢ − xᵢᵀβ
//! Huber:   ρ(z) = z²/2 (|z| ≤ c),  c|z| − c²/2 otherwise;   w(z) = min(1, c/|z|)
//! Tukey:   ρ(z) = c²/6 (1 − (1 − (z/c)²)³) (|z| ≤ c), c²/6 otherwise;  w(z) = (1 − (z/c)²)² · [|z| ≤ c]
//! ψ = ρ′,  w(z) = ψ(z)/z
//! scale    s = median(|eᵢ|) / Φ⁻¹(3/4)    (normalized MAD about zero, statsmodels RLM 'mad')
//! ```
//!
//! The iteration reproduces statsmodels `RLM(y, X, M=HuberT()|TukeyBiweight()).fit()` with its
//! defaults (`scale_est='mad'`, `update_scale=True`, `conv='dev'`, `tol=1e-8`, `maxiter=50`,
//! `cov='H1'`): start from OLS; `s` from the OLS residuals; then repeatedly
//! `wᵢ = w(eᵢ/s)`, weighted least squares, new residuals, new `s`. The convergence criterion
//! is the change of statsmodels' "deviance" `Σ ρ(eᵢ/σ̂²_w)`, where `σ̂²_w = Σwᵢeᵢ²/(n − p)`
//! is the weighted residual variance of the current WLS step (statsmodels divides by this
//! variance, not by `s`; we follow it exactly so that iteration counts and results agree).
//! Iteration stops when the change is `≤ tol`; reaching `maxiter` first is an error
//! ([`OutlierError::NotConverged`]), or with [`OnMaxIter::ReturnUnconverged`]
//! ([`apply_policy_with`]) the last iterate with `converged = false`, as statsmodels returns
//! it. The reported `weights` are those of the last WLS step.
//! A MAD scale at rounding level (at least half of the residuals vanish) is an error
//! ([`OutlierError::ZeroScale`]); statsmodels stops with a warning there.
//!
//! Covariance (Huber 1981, §7.6, statsmodels 'H1'), with `zᵢ = eᵢ/s`, `m = mean ψ′(zᵢ)`:
//!
//! ```text
//! K   = 1 + (p/n) · var(ψ′(z)) / m²          (var with divisor n; statsmodels uses df_model + 1 = p)
//! Cov = K² · [Σψ(zᵢ)² s² / (n − p)] / [Σψ′(zᵢ)/n]² · (XᵀX)⁻¹
//! ```
//!
//! Standard errors are `√Cov_jj`; p-values and intervals use the normal distribution, as
//! statsmodels' RLM results do.
//!
//! # References
//!
//! - P. J. Huber (1981), *Robust Statistics*, Wiley (M-estimators, the H1 covariance, §7.6).
//! - P. W. Holland, R. E. Welsch (1977), "Robust regression using iteratively reweighted
//!   least-squares", *Communications in Statistics – Theory and Methods* 6(9), 813–827.
//! - D. A. Belsley, E. Kuh, R. E. Welsch (1980), *Regression Diagnostics*, Wiley
//!   (studentized residuals, the outlier test).
//! - statsmodels documentation: `statsmodels.robust.robust_linear_model.RLM`,
//!   `statsmodels.robust.norms.HuberT`, `TukeyBiweight`, `statsmodels.robust.scale.mad`,
//!   `statsmodels.stats.outliers_influence.outlier_test`.
//! - A. A. Thompson (2002), ARL-MR-524 (removes observations by inspecting residual plots;
//!   these policies make that choice reproducible).

use std::fmt;
use std::str::FromStr;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};
use thiserror::Error;

use crate::ols::{
    FitConfig, Influence, LinearFit, OlsError, PERFECT_FIT_RTOL, fit_ols, line_design,
};

/// Default significance level of the iterative Bonferroni test.
pub const DEFAULT_BONFERRONI_ALPHA: f64 = 0.05;
/// Default Huber tuning constant (95 % efficiency at the normal; statsmodels `HuberT`).
pub const DEFAULT_HUBER_C: f64 = 1.345;
/// Default Tukey bisquare tuning constant (95 % efficiency; statsmodels `TukeyBiweight`).
pub const DEFAULT_TUKEY_C: f64 = 4.685;
/// `Φ⁻¹(3/4)`, the normalizing constant of the MAD (scipy `norm.ppf(0.75)`).
pub const MAD_NORMALIZER: f64 = 0.674_489_750_196_081_7;

/// How to treat outlying observations in a calibration fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum OutlierPolicy {
    /// Keep every observation.
    None,
    /// Remove these observations (1-based numbers).
    Manual(Vec<usize>),
    /// Iterative Bonferroni outlier test at level `alpha`.
    Bonferroni {
        /// Family-wise significance level, in (0, 1).
        alpha: f64,
    },
    /// Huber M-estimation with tuning constant `c`.
    Huber {
        /// Tuning constant (> 0).
        c: f64,
    },
    /// Tukey bisquare M-estimation with tuning constant `c`.
    Tukey {
        /// Tuning constant (> 0).
        c: f64,
    },
}

/// A policy string that could not be parsed.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error(
    "invalid outlier policy `{input}`: {reason}; expected one of `none`, `manual:N[,N...]` \
     (1-based observation numbers), `bonferroni[:ALPHA]`, `huber[:C]`, `tukey[:C]`"
)]
pub struct ParsePolicyError {
    /// The text given.
    pub input: String,
    /// What is wrong with it.
    pub reason: String,
}

impl FromStr for OutlierPolicy {
    type Err = ParsePolicyError;

    /// Parses `none`, `manual:3,5`, `bonferroni`, `bonferroni:0.05`, `huber`, `huber:1.5`,
    /// `tukey`, `tukey:4.685` (case-insensitive, surrounding spaces ignored).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = |reason: String| ParsePolicyError {
            input: s.to_string(),
            reason,
        };
        let t = s.trim().to_ascii_lowercase();
        let (head, arg) = match t.split_once(':') {
            Some((h, a)) => (h.trim(), Some(a.trim())),
            None => (t.as_str(), None),
        };
        let number = |a: &str, what: &str| -> Result<f64, ParsePolicyError> {
            a.parse::<f64>()
                .map_err(|_| err(format!("`{a}` is not a number ({what})")))
        };
        let policy = match (head, arg) {
            ("none", None) => OutlierPolicy::None,
            ("none", Some(_)) => return Err(err("`none` takes no argument".into())),
            ("manual", None) | ("manual", Some("")) => {
                return Err(err(
                    "`manual` needs observation numbers, e.g. `manual:3,5`".into()
                ));
            }
            ("manual", Some(list)) => {
                let mut obs = Vec::new();
                for item in list.split(',') {
                    let item = item.trim();
                    let v: usize = item.parse().map_err(|_| {
                        err(format!(
                            "`{item}` is not an observation number (positive integer)"
                        ))
                    })?;
                    if v == 0 {
                        return Err(err("observation numbers start at 1".into()));
                    }
                    obs.push(v);
                }
                OutlierPolicy::Manual(obs)
            }
            ("bonferroni", None) => OutlierPolicy::Bonferroni {
                alpha: DEFAULT_BONFERRONI_ALPHA,
            },
            ("bonferroni", Some(a)) => OutlierPolicy::Bonferroni {
                alpha: number(a, "the significance level ALPHA")?,
            },
            ("huber", None) => OutlierPolicy::Huber { c: DEFAULT_HUBER_C },
            ("huber", Some(a)) => OutlierPolicy::Huber {
                c: number(a, "the tuning constant C")?,
            },
            ("tukey", None) => OutlierPolicy::Tukey { c: DEFAULT_TUKEY_C },
            ("tukey", Some(a)) => OutlierPolicy::Tukey {
                c: number(a, "the tuning constant C")?,
            },
            (h, _) => return Err(err(format!("unknown policy name `{h}`"))),
        };
        policy.validate().map_err(|e| err(e.to_string()))?;
        Ok(policy)
    }
}

impl fmt::Display for OutlierPolicy {
    /// The CLI form, which [`FromStr`] parses back.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::None => write!(f, "none"),
            Self::Manual(v) => {
                let list: Vec<String> = v.iter().map(ToString::to_string).collect();
                write!(f, "manual:{}", list.join(","))
            }
            Self::Bonferroni { alpha } => write!(f, "bonferroni:{alpha}"),
            Self::Huber { c } => write!(f, "huber:{c}"),
            Self::Tukey { c } => write!(f, "tukey:{c}"),
        }
    }
}

impl OutlierPolicy {
    /// Checks the policy's own parameters (not the observation numbers, which need `n`).
    ///
    /// # Errors
    /// `alpha` outside (0, 1); `c` not finite and positive.
    pub fn validate(&self) -> Result<(), OutlierError> {
        match *self {
            Self::Bonferroni { alpha } if !(alpha > 0.0 && alpha < 1.0) => {
                Err(OutlierError::InvalidAlpha(alpha))
            }
            Self::Huber { c } | Self::Tukey { c } if !(c.is_finite() && c > 0.0) => {
                Err(OutlierError::InvalidTuning { c })
            }
            _ => Ok(()),
        }
    }
}

/// Which least-squares fit of a policy failed ([`OutlierError::Fit`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FitStage {
    /// The fit of all observations.
    All,
    /// The refit without the observations a policy removed (1-based).
    RefitWithout(Vec<usize>),
    /// The iterative Bonferroni refit without the observations removed so far (1-based).
    BonferroniRefitWithout(Vec<usize>),
    /// The OLS fit that starts a robust fit.
    RobustStart,
}

impl fmt::Display for FitStage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::All => f.write_str("fit of all observations"),
            Self::RefitWithout(obs) => write!(f, "refit without observations {}", list(obs)),
            Self::BonferroniRefitWithout(obs) => {
                write!(f, "Bonferroni refit without observations {}", list(obs))
            }
            Self::RobustStart => f.write_str("OLS start of the robust fit"),
        }
    }
}

/// Why a policy could not be applied.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OutlierError {
    /// A least-squares fit failed.
    #[error("{stage}: {source}")]
    Fit {
        /// Which fit.
        stage: FitStage,
        /// The underlying error.
        #[source]
        source: OlsError,
    },
    /// A manual observation number is not in `1..=nobs`.
    #[error("observation {obs} does not exist: observations are numbered 1 to {nobs}")]
    ObservationOutOfRange {
        /// The number given.
        obs: usize,
        /// Number of observations.
        nobs: usize,
    },
    /// A manual observation number is listed twice.
    #[error("observation {obs} is listed more than once")]
    DuplicateObservation {
        /// The repeated number.
        obs: usize,
    },
    /// Removing the listed observations leaves too few for the model.
    #[error("removing {removed} of {nobs} observations leaves {} for {params} parameters (need at least {})", nobs - removed, params + 1)]
    TooFewRemaining {
        /// Number removed.
        removed: usize,
        /// Number of observations.
        nobs: usize,
        /// Number of parameters.
        params: usize,
    },
    /// Bonferroni level outside (0, 1).
    #[error("the Bonferroni significance level must be strictly between 0 and 1, got {0}")]
    InvalidAlpha(f64),
    /// Robust tuning constant not finite and positive.
    #[error("the robust tuning constant must be finite and positive, got {c}")]
    InvalidTuning {
        /// The value given.
        c: f64,
    },
    /// Invalid [`RobustConfig`].
    #[error("invalid robust configuration: {0}")]
    InvalidRobustConfig(String),
    /// The MAD scale (or the weighted residual variance) became zero (below
    /// [`PERFECT_FIT_RTOL`]` · max|y|`): at least half of the residuals vanish, so the robust
    /// weights are undefined.
    #[error(
        "robust scale estimate is zero at IRLS iteration {iteration} (at least half of the residuals are zero)"
    )]
    ZeroScale {
        /// IRLS iteration (1 = the OLS start).
        iteration: usize,
    },
    /// IRLS did not converge within `maxiter` iterations.
    #[error(
        "IRLS did not converge in {iterations} iterations: last deviance change {last_change:e} > tol {tol:e}"
    )]
    NotConverged {
        /// Iterations performed.
        iterations: usize,
        /// Last change of the criterion.
        last_change: f64,
        /// Tolerance.
        tol: f64,
    },
    /// The robust fit is numerically degenerate (rank loss under the weights, zero ψ′ sum).
    #[error("degenerate robust fit: {0}")]
    Degenerate(String),
}

/// The ρ function of an M-estimator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "norm")]
pub enum RobustNorm {
    /// Huber's ρ with tuning constant `c` (statsmodels `HuberT(t=c)`).
    Huber {
        /// Tuning constant.
        c: f64,
    },
    /// Tukey's bisquare with tuning constant `c` (statsmodels `TukeyBiweight(c=c)`).
    Tukey {
        /// Tuning constant.
        c: f64,
    },
}

impl RobustNorm {
    /// The tuning constant.
    pub fn c(&self) -> f64 {
        match *self {
            Self::Huber { c } | Self::Tukey { c } => c,
        }
    }

    /// ρ(z).
    pub fn rho(&self, z: f64) -> f64 {
        match *self {
            Self::Huber { c } => {
                if z.abs() <= c {
                    0.5 * z * z
                } else {
                    z.abs() * c - 0.5 * c * c
                }
            }
            Self::Tukey { c } => {
                let f = c * c / 6.0;
                if z.abs() <= c {
                    f - (1.0 - (z / c).powi(2)).powi(3) * f
                } else {
                    f
                }
            }
        }
    }

    /// ψ(z) = ρ′(z).
    pub fn psi(&self, z: f64) -> f64 {
        match *self {
            Self::Huber { c } => {
                if z.abs() <= c {
                    z
                } else {
                    c * z.signum()
                }
            }
            Self::Tukey { c } => {
                if z.abs() <= c {
                    z * (1.0 - (z / c).powi(2)).powi(2)
                } else {
                    0.0
                }
            }
        }
    }

    /// ψ′(z).
    pub fn psi_deriv(&self, z: f64) -> f64 {
        match *self {
            Self::Huber { c } => {
                if z.abs() <= c {
                    1.0
                } else {
                    0.0
                }
            }
            Self::Tukey { c } => {
                if z.abs() <= c {
                    let u = 1.0 - (z / c).powi(2);
                    u * u - 4.0 * z * z / (c * c) * u
                } else {
                    0.0
                }
            }
        }
    }

    /// IRLS weight w(z) = ψ(z)/z (1 at z = 0).
    pub fn weight(&self, z: f64) -> f64 {
        match *self {
            Self::Huber { c } => {
                if z.abs() <= c {
                    1.0
                } else {
                    c / z.abs()
                }
            }
            Self::Tukey { c } => {
                if z.abs() <= c {
                    (1.0 - (z / c).powi(2)).powi(2)
                } else {
                    0.0
                }
            }
        }
    }

    fn label(&self) -> &'static str {
        match self {
            Self::Huber { .. } => "Huber",
            Self::Tukey { .. } => "Tukey bisquare",
        }
    }
}

/// Iteration controls of [`fit_robust`] (statsmodels `RLM.fit` defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RobustConfig {
    /// Maximum number of iterations, counting the OLS start as the first (statsmodels
    /// `maxiter`, default 50).
    pub maxiter: usize,
    /// Convergence tolerance on the absolute change of the deviance (default 1e-8).
    pub tol: f64,
}

impl Default for RobustConfig {
    fn default() -> Self {
        Self {
            maxiter: 50,
            tol: 1e-8,
        }
    }
}

/// What [`apply_policy_with`] does when robust IRLS reaches its iteration limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OnMaxIter {
    /// [`OutlierError::NotConverged`] (the default, as [`apply_policy`]).
    #[default]
    Error,
    /// Return the last iterate with [`RobustFit::converged`] = `false`, as statsmodels
    /// does (with a warning the caller shows).
    ReturnUnconverged,
}

/// The robust-IRLS controls of [`apply_policy_with`]: the iteration controls and what to
/// do at the iteration limit.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RobustOptions {
    /// Iteration limit and tolerance.
    pub config: RobustConfig,
    /// At the iteration limit.
    pub on_max_iter: OnMaxIter,
}

/// The result of a robust M-estimation (statsmodels `RLMResults` names in brackets).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustFit {
    /// The norm and its tuning constant.
    pub norm: RobustNorm,
    /// Parameter names.
    pub names: Vec<String>,
    /// Number of observations.
    pub nobs: usize,
    /// Model degrees of freedom, `p − 1` as statsmodels RLM counts it (`df_model`).
    pub df_model: usize,
    /// Residual degrees of freedom `n − p` (`df_resid`).
    pub df_resid: usize,
    /// Estimated parameters (`params`).
    pub params: Vec<f64>,
    /// Standard errors from the H1 covariance (`bse`).
    pub bse: Vec<f64>,
    /// `params / bse` (`tvalues`).
    pub tvalues: Vec<f64>,
    /// Two-sided normal p-values (`pvalues`).
    pub pvalues: Vec<f64>,
    /// Confidence level of `conf_int`.
    pub conf_level: f64,
    /// Normal confidence intervals (`conf_int(alpha)`).
    pub conf_int: Vec<(f64, f64)>,
    /// H1 covariance, row-major rows (`bcov_scaled`).
    pub cov_params: Vec<Vec<f64>>,
    /// Final MAD scale `s` (`scale`).
    pub scale: f64,
    /// Weights of the last WLS step (`weights`).
    pub weights: Vec<f64>,
    /// Fitted values (`fittedvalues`).
    pub fitted: Vec<f64>,
    /// Residuals `y − Xβ̂` (`resid`).
    pub resid: Vec<f64>,
    /// Scaled residuals `eᵢ/s` (`sresid`).
    pub sresid: Vec<f64>,
    /// Iterations, counting the OLS start (`fit_history['iteration']`).
    pub iterations: usize,
    /// Whether the deviance change fell below `tol` (false only under
    /// [`OnMaxIter::ReturnUnconverged`]).
    pub converged: bool,
    /// Deviance after each iteration (`fit_history['deviance'][1:]`).
    pub deviance_history: Vec<f64>,
}

/// The normal-theory intervals of a robust straight line at one x
/// ([`RobustFit::predict_line`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustPrediction {
    /// ŷ = β̂₀ + β̂₁x.
    pub mean: f64,
    /// The confidence interval of the mean, ŷ ± z·√(x₀ᵀ Cov_H1 x₀).
    pub mean_ci: (f64, f64),
    /// The prediction interval of a new observation, ŷ ± z·√(x₀ᵀ Cov_H1 x₀ + s²).
    pub obs_pi: (f64, f64),
}

impl RobustFit {
    /// The normal-theory intervals of a straight-line fit (parameters intercept,
    /// slope) at `x`, as statsmodels RLM states its intervals: with x₀ = (1, x),
    /// Cov_H1 the H1 covariance, s the final MAD scale and z the normal quantile of
    /// [`conf_level`](Self::conf_level), recovered from the fit's own interval of the
    /// slope, `z = (hi − lo) / (2·se)` (so it is exactly the one the fit used).
    /// `None` for a fit that is not a straight line or has no finite z.
    #[must_use]
    pub fn predict_line(&self, x: f64) -> Option<RobustPrediction> {
        let (Some(&(lo, hi)), Some(&se)) = (self.conf_int.get(1), self.bse.get(1)) else {
            return None;
        };
        let z = (hi - lo) / (2.0 * se);
        let cov = &self.cov_params;
        if !(z.is_finite() && z > 0.0)
            || self.params.len() != 2
            || cov.len() < 2
            || cov.iter().any(|r| r.len() < 2)
        {
            return None;
        }
        let (b0, b1) = (self.params[0], self.params[1]);
        let var = (cov[0][0] + 2.0 * x * cov[0][1] + x * x * cov[1][1]).max(0.0);
        let yhat = b0 + b1 * x;
        let m = z * var.sqrt();
        let p = z * (var + self.scale * self.scale).sqrt();
        Some(RobustPrediction {
            mean: yhat,
            mean_ci: (yhat - m, yhat + m),
            obs_pi: (yhat - p, yhat + p),
        })
    }

    /// The IRLS-weighted R² of the fit to `y` with the final weights wᵢ and
    /// residuals eᵢ: `1 − Σwᵢeᵢ²/Σwᵢ(yᵢ − ȳ_w)²`, ȳ_w = Σwᵢyᵢ/Σwᵢ. With unit weights
    /// it is the ordinary R². `None` when it is undefined (no weight, every weighted
    /// y equal, or `y` not as long as the residuals).
    #[must_use]
    pub fn weighted_r_squared(&self, y: &[f64]) -> Option<f64> {
        let (resid, w) = (&self.resid, &self.weights);
        if y.len() != resid.len() || w.len() != resid.len() {
            return None;
        }
        let sw: f64 = w.iter().sum();
        if sw.is_nan() || sw <= 0.0 {
            return None;
        }
        let ybar = y.iter().zip(w).map(|(y, w)| w * y).sum::<f64>() / sw;
        let sse: f64 = resid.iter().zip(w).map(|(e, w)| w * e * e).sum();
        let sst: f64 = y.iter().zip(w).map(|(y, w)| w * (y - ybar).powi(2)).sum();
        let r2 = 1.0 - sse / sst;
        (sst > 0.0 && r2.is_finite()).then_some(r2)
    }
}

/// The fit after a policy.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", content = "fit", rename_all = "snake_case")]
#[allow(clippy::large_enum_variant)] // one per policy outcome, never stored in bulk
pub enum AfterFit {
    /// OLS refit of the kept observations (none, manual, Bonferroni).
    Linear(LinearFit),
    /// Robust M-estimate of all observations (Huber, Tukey).
    Robust(RobustFit),
}

impl AfterFit {
    /// The OLS refit, for removal policies.
    pub fn linear(&self) -> Option<&LinearFit> {
        match self {
            Self::Linear(f) => Some(f),
            Self::Robust(_) => None,
        }
    }

    /// The robust fit, for Huber/Tukey.
    pub fn robust(&self) -> Option<&RobustFit> {
        match self {
            Self::Robust(f) => Some(f),
            Self::Linear(_) => None,
        }
    }

    /// Estimated parameters.
    pub fn params(&self) -> &[f64] {
        match self {
            Self::Linear(f) => &f.params,
            Self::Robust(f) => &f.params,
        }
    }

    /// Standard errors.
    pub fn bse(&self) -> &[f64] {
        match self {
            Self::Linear(f) => &f.bse,
            Self::Robust(f) => &f.bse,
        }
    }

    /// Parameter names.
    pub fn names(&self) -> &[String] {
        match self {
            Self::Linear(f) => &f.names,
            Self::Robust(f) => &f.names,
        }
    }
}

/// One removed observation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Removal {
    /// 1-based number in the original input.
    pub obs: usize,
    /// Why, with the numbers of the rule (`magsonde_report::outliers` words it).
    pub reason: RemovalReason,
    /// Externally studentized residual of the observation in the fit it was removed from
    /// (`None` if undefined there).
    pub statistic: Option<f64>,
    /// Bonferroni-adjusted outlier-test p-value in that fit (`None` if undefined).
    pub p_adjusted: Option<f64>,
}

/// One observation given a robust weight below 1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Downweight {
    /// 1-based number in the original input.
    pub obs: usize,
    /// Final IRLS weight.
    pub weight: f64,
    /// Final scaled residual `eᵢ/s`.
    pub scaled_resid: f64,
    /// Which rule gave the weight, with its tuning constant (`magsonde_report::outliers`
    /// words it with [`Downweight::weight`] and [`Downweight::scaled_resid`]).
    pub reason: DownweightReason,
}

/// Why an observation was removed: the rule and the numbers it was applied to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum RemovalReason {
    /// Listed by the user ([`OutlierPolicy::Manual`]).
    Manual {
        /// The observation (1-based).
        obs: usize,
        /// Number of observations.
        nobs: usize,
    },
    /// The iterative Bonferroni outlier test ([`OutlierPolicy::Bonferroni`]) removed it.
    Bonferroni {
        /// The test's step (from 1, [`BonferroniStep::step`]).
        step: usize,
        /// `|t|`, the largest externally studentized residual of the fit tested.
        abs_t: f64,
        /// Observations in the fit tested.
        nobs: usize,
        /// Its Bonferroni-adjusted p-value (below `alpha`).
        p_adjusted: f64,
        /// The level α.
        alpha: f64,
    },
}

/// Why a robust policy gave an observation a weight below 1: the norm and its tuning
/// constant `c`, the weight and `|z|` being [`Downweight`]'s own.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum DownweightReason {
    /// Huber's weight `c/|z|` (`|z| > c`).
    Huber {
        /// Tuning constant.
        c: f64,
    },
    /// Tukey's bisquare weight `(1 − (z/c)²)²` (`0 < |z| ≤ c`).
    Tukey {
        /// Tuning constant.
        c: f64,
    },
    /// Rejected by Tukey's bisquare: weight 0 (`|z| > c`).
    TukeyRejected {
        /// Tuning constant.
        c: f64,
    },
}

/// One test of the iterative Bonferroni policy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BonferroniStep {
    /// Step number, from 1.
    pub step: usize,
    /// Observations in the fit tested.
    pub nobs: usize,
    /// Most extreme observation (1-based original number).
    pub obs: usize,
    /// Its externally studentized residual.
    pub student_resid: f64,
    /// Unadjusted two-sided p-value (`n − p − 1` df).
    pub unadj_p: f64,
    /// Bonferroni-adjusted p-value `min(1, nobs · unadj_p)`.
    pub p_adjusted: f64,
    /// The level α.
    pub alpha: f64,
    /// Whether the observation was removed (`p_adjusted < alpha`).
    pub removed: bool,
}

/// Why the iterative Bonferroni policy stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The most extreme remaining observation was not significant.
    NoneSignificant,
    /// Fewer than `p + 2` observations remain (the test needs `n − p − 1 ≥ 1`).
    TooFewObservations,
}

/// What a policy did (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolicyOutcome {
    /// The policy applied.
    pub policy: OutlierPolicy,
    /// Its CLI form.
    pub policy_label: String,
    /// OLS fit of all observations.
    pub before: LinearFit,
    /// Fit after the policy.
    pub after: AfterFit,
    /// 1-based numbers of the observations in `after` (all of them for robust policies).
    pub kept: Vec<usize>,
    /// Removed observations, in order of removal.
    pub removed: Vec<Removal>,
    /// Robustly downweighted observations (weight < 1), in input order.
    pub downweighted: Vec<Downweight>,
    /// One weight per original observation: 1 or 0 for removal policies, the final IRLS
    /// weight for robust policies.
    pub weights: Vec<f64>,
    /// The tests of the iterative Bonferroni policy (empty otherwise).
    pub steps: Vec<BonferroniStep>,
    /// Why the iterative Bonferroni policy stopped (`None` for other policies).
    pub stop: Option<StopReason>,
}

fn fit_stage(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    names: &[&str],
    cfg: &FitConfig,
    stage: impl FnOnce() -> FitStage,
) -> Result<LinearFit, OutlierError> {
    fit_ols(x, y, names, cfg).map_err(|source| OutlierError::Fit {
        stage: stage(),
        source,
    })
}

fn subset(x: &DMatrix<f64>, y: &DVector<f64>, keep: &[usize]) -> (DMatrix<f64>, DVector<f64>) {
    let xs = DMatrix::from_fn(keep.len(), x.ncols(), |i, j| x[(keep[i], j)]);
    let ys = DVector::from_fn(keep.len(), |i, _| y[keep[i]]);
    (xs, ys)
}

fn list(obs: &[usize]) -> String {
    obs.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Applies `policy` to the model `y = Xβ + ε` (see the module documentation).
///
/// # Errors
/// Invalid policy parameters or observation numbers, and any failure of the fits involved
/// (reported with the stage at which it happened).
pub fn apply_policy(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    names: &[&str],
    policy: &OutlierPolicy,
    cfg: &FitConfig,
) -> Result<PolicyOutcome, OutlierError> {
    apply_policy_with(x, y, names, policy, cfg, &RobustOptions::default())
}

/// [`apply_policy`] with the robust-IRLS controls `robust` (iteration limit, tolerance, and
/// whether reaching the limit is an error or returns the last iterate unconverged).
///
/// # Errors
/// As [`apply_policy`]; [`OutlierError::NotConverged`] only under [`OnMaxIter::Error`].
pub fn apply_policy_with(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    names: &[&str],
    policy: &OutlierPolicy,
    cfg: &FitConfig,
    robust: &RobustOptions,
) -> Result<PolicyOutcome, OutlierError> {
    policy.validate()?;
    let before = fit_stage(x, y, names, cfg, || FitStage::All)?;
    let n = before.nobs;
    let mut out = PolicyOutcome {
        policy: policy.clone(),
        policy_label: policy.to_string(),
        after: AfterFit::Linear(before.clone()),
        before,
        kept: (1..=n).collect(),
        removed: Vec::new(),
        downweighted: Vec::new(),
        weights: vec![1.0; n],
        steps: Vec::new(),
        stop: None,
    };
    let model = Model { x, y, names, cfg };
    match policy {
        OutlierPolicy::None => {}
        OutlierPolicy::Manual(obs) => apply_manual(&model, obs, &mut out)?,
        OutlierPolicy::Bonferroni { alpha } => apply_bonferroni(&model, *alpha, &mut out)?,
        OutlierPolicy::Huber { c } | OutlierPolicy::Tukey { c } => {
            let norm = match policy {
                OutlierPolicy::Huber { .. } => RobustNorm::Huber { c: *c },
                _ => RobustNorm::Tukey { c: *c },
            };
            apply_robust(&model, norm, robust, &mut out)?;
        }
    }
    Ok(out)
}

/// The model a policy is applied to: `y = Xβ + ε` with its parameter names and
/// fit configuration.
#[derive(Clone, Copy)]
struct Model<'a> {
    x: &'a DMatrix<f64>,
    y: &'a DVector<f64>,
    names: &'a [&'a str],
    cfg: &'a FitConfig,
}

/// [`OutlierPolicy::Manual`]: check the observation numbers, remove them and refit.
///
/// # Errors
/// An observation out of range or given twice, too few remaining, or the refit.
fn apply_manual(m: &Model, obs: &[usize], out: &mut PolicyOutcome) -> Result<(), OutlierError> {
    let n = out.before.nobs;
    let p = out.before.k_params;
    let mut seen = vec![false; n];
    for &o in obs {
        if o == 0 || o > n {
            return Err(OutlierError::ObservationOutOfRange { obs: o, nobs: n });
        }
        if seen[o - 1] {
            return Err(OutlierError::DuplicateObservation { obs: o });
        }
        seen[o - 1] = true;
    }
    if n - obs.len() <= p {
        return Err(OutlierError::TooFewRemaining {
            removed: obs.len(),
            nobs: n,
            params: p,
        });
    }
    let inf = &out.before.influence;
    for &o in obs {
        out.removed.push(Removal {
            obs: o,
            reason: RemovalReason::Manual { obs: o, nobs: n },
            statistic: inf.resid_studentized_external[o - 1],
            p_adjusted: inf.outlier_bonf_p[o - 1],
        });
        out.weights[o - 1] = 0.0;
    }
    let keep: Vec<usize> = (0..n).filter(|&i| !seen[i]).collect();
    let (xs, ys) = subset(m.x, m.y, &keep);
    let after = fit_stage(&xs, &ys, m.names, m.cfg, || {
        FitStage::RefitWithout(obs.to_vec())
    })?;
    out.kept = keep.iter().map(|i| i + 1).collect();
    out.after = AfterFit::Linear(after);
    Ok(())
}

/// The index and value of the most extreme defined externally studentized
/// residual (first on ties).
fn most_extreme(inf: &Influence) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for (k, t) in inf.resid_studentized_external.iter().enumerate() {
        if let Some(t) = *t
            && best.is_none_or(|(_, b)| t.abs() > b.abs())
        {
            best = Some((k, t));
        }
    }
    best
}

/// [`OutlierPolicy::Bonferroni`]: remove the most extreme observation while its
/// Bonferroni-adjusted p-value is below `alpha`, refitting after each removal.
///
/// # Errors
/// A refit.
fn apply_bonferroni(m: &Model, alpha: f64, out: &mut PolicyOutcome) -> Result<(), OutlierError> {
    let n = out.before.nobs;
    let mut keep: Vec<usize> = (0..n).collect();
    let mut current = out.before.clone();
    loop {
        let inf = &current.influence;
        let (k, t) = match most_extreme(inf) {
            Some(b) if inf.outlier_bonf_p[b.0].is_some() => b,
            _ => {
                out.stop = Some(StopReason::TooFewObservations);
                break;
            }
        };
        let p_adj = inf.outlier_bonf_p[k].unwrap_or(1.0);
        let unadj = inf.outlier_unadj_p[k].unwrap_or(1.0);
        let obs = keep[k] + 1;
        let nobs = keep.len();
        let removed = p_adj < alpha;
        out.steps.push(BonferroniStep {
            step: out.steps.len() + 1,
            nobs,
            obs,
            student_resid: t,
            unadj_p: unadj,
            p_adjusted: p_adj,
            alpha,
            removed,
        });
        if !removed {
            out.stop = Some(StopReason::NoneSignificant);
            break;
        }
        out.removed.push(Removal {
            obs,
            reason: RemovalReason::Bonferroni {
                step: out.steps.len(),
                abs_t: t.abs(),
                nobs,
                p_adjusted: p_adj,
                alpha,
            },
            statistic: Some(t),
            p_adjusted: Some(p_adj),
        });
        out.weights[obs - 1] = 0.0;
        keep.remove(k);
        let (xs, ys) = subset(m.x, m.y, &keep);
        let removed_so_far: Vec<usize> = out.removed.iter().map(|r| r.obs).collect();
        current = fit_stage(&xs, &ys, m.names, m.cfg, || {
            FitStage::BonferroniRefitWithout(removed_so_far)
        })?;
    }
    out.kept = keep.iter().map(|i| i + 1).collect();
    out.after = AfterFit::Linear(current);
    Ok(())
}

/// [`OutlierPolicy::Huber`] or [`OutlierPolicy::Tukey`]: the robust IRLS fit
/// from the OLS start, recording every observation with weight below 1.
///
/// # Errors
/// The robust fit.
fn apply_robust(
    m: &Model,
    norm: RobustNorm,
    robust: &RobustOptions,
    out: &mut PolicyOutcome,
) -> Result<(), OutlierError> {
    let rf = robust_from_ols(
        m.x,
        m.y,
        &out.before,
        norm,
        &robust.config,
        robust.on_max_iter,
        m.cfg,
    )?;
    for (i, (&w, &z)) in rf.weights.iter().zip(&rf.sresid).enumerate() {
        if w < 1.0 {
            out.downweighted.push(Downweight {
                obs: i + 1,
                weight: w,
                scaled_resid: z,
                reason: downweight_reason(norm, w),
            });
        }
    }
    out.weights.clone_from(&rf.weights);
    out.after = AfterFit::Robust(rf);
    Ok(())
}

/// Which rule gave an observation robust weight `w` < 1.
fn downweight_reason(norm: RobustNorm, w: f64) -> DownweightReason {
    match norm {
        RobustNorm::Huber { c } => DownweightReason::Huber { c },
        RobustNorm::Tukey { c } if w == 0.0 => DownweightReason::TukeyRejected { c },
        RobustNorm::Tukey { c } => DownweightReason::Tukey { c },
    }
}

/// [`apply_policy`] for the straight line `y = b + m·x` (names `"const"`, `"x"`).
///
/// # Errors
/// As [`apply_policy`]; `x` and `y` of different lengths.
pub fn apply_policy_line(
    x: &[f64],
    y: &[f64],
    policy: &OutlierPolicy,
    cfg: &FitConfig,
) -> Result<PolicyOutcome, OutlierError> {
    apply_policy_line_with(x, y, policy, cfg, &RobustOptions::default())
}

/// [`apply_policy_line`] with the robust-IRLS controls of [`apply_policy_with`].
///
/// # Errors
/// As [`apply_policy_with`]; `x` and `y` of different lengths.
pub fn apply_policy_line_with(
    x: &[f64],
    y: &[f64],
    policy: &OutlierPolicy,
    cfg: &FitConfig,
    robust: &RobustOptions,
) -> Result<PolicyOutcome, OutlierError> {
    if x.len() != y.len() {
        return Err(OutlierError::Fit {
            stage: FitStage::All,
            source: OlsError::DimensionMismatch {
                what: "y",
                expected: x.len(),
                found: y.len(),
            },
        });
    }
    apply_policy_with(
        &line_design(x),
        &DVector::from_column_slice(y),
        &["const", "x"],
        policy,
        cfg,
        robust,
    )
}

/// Robust M-estimation of `y = Xβ + ε` by IRLS (see the module documentation).
///
/// # Errors
/// Invalid tuning or configuration, any failure of the OLS start, a zero scale, rank loss
/// under the weights, non-convergence within `rcfg.maxiter` iterations.
pub fn fit_robust(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    names: &[&str],
    norm: RobustNorm,
    rcfg: &RobustConfig,
    cfg: &FitConfig,
) -> Result<RobustFit, OutlierError> {
    let ols = fit_stage(x, y, names, cfg, || FitStage::RobustStart)?;
    robust_from_ols(x, y, &ols, norm, rcfg, OnMaxIter::Error, cfg)
}

/// Median as numpy computes it (mean of the two middle values for even length).
pub(crate) fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Normalized MAD about zero, `median(|e|)/Φ⁻¹(3/4)` (statsmodels `mad(e, center=0)`).
pub fn mad_about_zero(resid: &[f64]) -> f64 {
    let mut a: Vec<f64> = resid.iter().map(|e| e.abs()).collect();
    median(&mut a) / MAD_NORMALIZER
}

/// One weighted least-squares step (statsmodels `_MinimalWLS`): returns `β`, residuals and
/// the weighted residual variance `Σwe²/(n − p)`.
fn wls_step(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    w: &[f64],
    iteration: usize,
) -> Result<(DVector<f64>, Vec<f64>, f64), OutlierError> {
    let (n, p) = x.shape();
    let sw: Vec<f64> = w.iter().map(|v| v.sqrt()).collect();
    let xw = DMatrix::from_fn(n, p, |i, j| sw[i] * x[(i, j)]);
    let yw = DVector::from_fn(n, |i, _| sw[i] * y[i]);
    let sv = xw.clone().singular_values();
    let smax = sv.max();
    let tol = smax * n.max(p) as f64 * f64::EPSILON;
    let rank = sv.iter().filter(|&&s| s > tol).count();
    let degenerate = || {
        OutlierError::Degenerate(format!(
            "weighted design has rank {rank} < {p} at IRLS iteration {iteration} \
             (too many observations with zero weight)"
        ))
    };
    if rank < p {
        return Err(degenerate());
    }
    let qr = xw.qr();
    let beta = qr
        .r()
        .solve_upper_triangular(&(qr.q().transpose() * yw))
        .ok_or_else(degenerate)?;
    let fitted = x * &beta;
    let resid: Vec<f64> = (0..n).map(|i| y[i] - fitted[i]).collect();
    let wvar = (0..n).map(|i| w[i] * resid[i] * resid[i]).sum::<f64>() / (n - p) as f64;
    Ok((beta, resid, wvar))
}

/// The tuning constant and the IRLS controls are usable.
///
/// # Errors
/// [`OutlierError::InvalidTuning`], [`OutlierError::InvalidRobustConfig`].
fn check_robust_config(norm: RobustNorm, rcfg: &RobustConfig) -> Result<(), OutlierError> {
    let c = norm.c();
    if !(c.is_finite() && c > 0.0) {
        return Err(OutlierError::InvalidTuning { c });
    }
    if rcfg.maxiter < 2 {
        return Err(OutlierError::InvalidRobustConfig(format!(
            "maxiter must be at least 2 (the OLS start counts as one), got {}",
            rcfg.maxiter
        )));
    }
    if !(rcfg.tol.is_finite() && rcfg.tol > 0.0) {
        return Err(OutlierError::InvalidRobustConfig(format!(
            "tol must be finite and positive, got {}",
            rcfg.tol
        )));
    }
    Ok(())
}

/// Where the IRLS iteration stopped.
struct Irls {
    beta: DVector<f64>,
    resid: Vec<f64>,
    /// MAD scale of the last residuals.
    scale: f64,
    /// The weights of the last step.
    weights: Vec<f64>,
    /// Deviance `Σ ρ(e/σ_w)` per iteration, the OLS start first.
    history: Vec<f64>,
    iteration: usize,
    converged: bool,
}

/// Iteratively reweighted least squares from the OLS fit `ols`: weights
/// `w(e/s)` with the MAD scale `s`, until the deviance changes by at most
/// `rcfg.tol` (or `rcfg.maxiter` iterations, an error unless `on_max_iter` says
/// otherwise).
///
/// # Errors
/// A zero scale, rank loss under the weights, a non-finite deviance, non-convergence.
fn irls(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    ols: &LinearFit,
    norm: RobustNorm,
    rcfg: &RobustConfig,
    on_max_iter: OnMaxIter,
) -> Result<Irls, OutlierError> {
    let deviance =
        |resid: &[f64], wvar: f64| -> f64 { resid.iter().map(|e| norm.rho(e / wvar)).sum() };
    // a scale at rounding level relative to the data counts as zero
    let zero_scale = PERFECT_FIT_RTOL * y.amax();
    let mut resid = ols.resid.clone();
    let mut scale = mad_about_zero(&resid);
    let mut history = vec![deviance(&resid, ols.scale)];
    let mut iteration = 1;
    let mut weights: Vec<f64>;
    let mut beta: DVector<f64>;
    let mut converged = true;
    loop {
        if scale.is_nan() || scale <= zero_scale {
            return Err(OutlierError::ZeroScale { iteration });
        }
        weights = resid.iter().map(|e| norm.weight(e / scale)).collect();
        let (b, r, wvar) = wls_step(x, y, &weights, iteration + 1)?;
        if wvar.is_nan() || wvar.sqrt() <= zero_scale {
            return Err(OutlierError::ZeroScale {
                iteration: iteration + 1,
            });
        }
        beta = b;
        resid = r;
        scale = mad_about_zero(&resid);
        let dev = deviance(&resid, wvar);
        let change = (dev - history[history.len() - 1]).abs();
        history.push(dev);
        iteration += 1;
        if !change.is_finite() {
            return Err(OutlierError::Degenerate(format!(
                "non-finite deviance at IRLS iteration {iteration}"
            )));
        }
        if change <= rcfg.tol {
            break;
        }
        if iteration >= rcfg.maxiter {
            if on_max_iter == OnMaxIter::ReturnUnconverged {
                converged = false;
                break;
            }
            return Err(OutlierError::NotConverged {
                iterations: iteration,
                last_change: change,
                tol: rcfg.tol,
            });
        }
    }
    if scale.is_nan() || scale <= zero_scale {
        return Err(OutlierError::ZeroScale { iteration });
    }
    Ok(Irls {
        beta,
        resid,
        scale,
        weights,
        history,
        iteration,
        converged,
    })
}

/// The factor of Huber's H1 covariance `K²·(Σψ(z)²·s²/df_resid)/m²·(XᵀX)⁻¹`,
/// `m = mean ψ'(z)`, `K = 1 + (df_model + 1)/n·Var ψ'(z)/m²`, for the scaled
/// residuals `sresid` and the scale `s`.
///
/// # Errors
/// [`OutlierError::Degenerate`] when `m ≤ 0`.
fn h1_factor(
    norm: RobustNorm,
    sresid: &[f64],
    scale: f64,
    (df_model, df_resid): (usize, usize),
) -> Result<f64, OutlierError> {
    let nf = sresid.len() as f64;
    let dpsi: Vec<f64> = sresid.iter().map(|&z| norm.psi_deriv(z)).collect();
    let m = dpsi.iter().sum::<f64>() / nf;
    if m.is_nan() || m <= 0.0 {
        return Err(OutlierError::Degenerate(format!(
            "mean of psi'(z) is {m} <= 0; the H1 covariance is undefined"
        )));
    }
    let var_dpsi = dpsi.iter().map(|d| (d - m).powi(2)).sum::<f64>() / nf;
    let k = 1.0 + (df_model as f64 + 1.0) / nf * var_dpsi / (m * m);
    let ss_psi: f64 = sresid.iter().map(|&z| norm.psi(z).powi(2)).sum();
    Ok(k * k * (ss_psi * scale * scale / df_resid as f64) / (m * m))
}

/// The robust M-estimate from the OLS fit `ols`: IRLS under `norm`, then Huber's H1
/// covariance and normal-theory intervals at `cfg.conf_level`.
fn robust_from_ols(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    ols: &LinearFit,
    norm: RobustNorm,
    rcfg: &RobustConfig,
    on_max_iter: OnMaxIter,
    cfg: &FitConfig,
) -> Result<RobustFit, OutlierError> {
    check_robust_config(norm, rcfg)?;
    let (n, p) = x.shape();
    let it = irls(x, y, ols, norm, rcfg, on_max_iter)?;
    let scale = it.scale;
    let df_resid = n - p;
    let df_model = p - 1;
    let sresid: Vec<f64> = it.resid.iter().map(|e| e / scale).collect();
    let factor = h1_factor(norm, &sresid, scale, (df_model, df_resid))?;
    let cov: Vec<Vec<f64>> = ols
        .normalized_cov_params
        .iter()
        .map(|row| row.iter().map(|v| v * factor).collect())
        .collect();
    let params: Vec<f64> = it.beta.iter().copied().collect();
    let bse: Vec<f64> = (0..p).map(|j| cov[j][j].sqrt()).collect();
    let tvalues: Vec<f64> = params.iter().zip(&bse).map(|(b, s)| b / s).collect();
    let std_normal = Normal::standard();
    let pvalues: Vec<f64> = tvalues
        .iter()
        .map(|t| 2.0 * std_normal.sf(t.abs()))
        .collect();
    let zq = std_normal.inverse_cdf(1.0 - (1.0 - cfg.conf_level) / 2.0);
    let conf_int = params
        .iter()
        .zip(&bse)
        .map(|(b, s)| (b - zq * s, b + zq * s))
        .collect();
    let fitted: Vec<f64> = (x * &it.beta).iter().copied().collect();
    Ok(RobustFit {
        norm,
        names: ols.names.clone(),
        nobs: n,
        df_model,
        df_resid,
        params,
        bse,
        tvalues,
        pvalues,
        conf_level: cfg.conf_level,
        conf_int,
        cov_params: cov,
        scale,
        weights: it.weights,
        fitted,
        resid: it.resid,
        sresid,
        iterations: it.iteration,
        converged: it.converged,
        deviance_history: it.history,
    })
}

impl fmt::Display for RobustNorm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (c = {})", self.label(), self.c())
    }
}

#[cfg(test)]
mod unconverged_tests {
    use super::*;

    fn data() -> (Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..12).map(|i| f64::from(i) / 11.0).collect();
        let noise = [
            0.3, -0.2, 0.1, 0.4, -0.5, 0.2, -0.1, 3.0, 0.05, -0.3, 0.25, -0.15,
        ];
        let y = x
            .iter()
            .zip(noise)
            .map(|(x, e)| 2.0 + 5.0 * x + e)
            .collect();
        (x, y)
    }

    #[test]
    fn the_iteration_limit_is_an_error_or_an_unconverged_estimate() {
        let (x, y) = data();
        let policy = OutlierPolicy::Tukey { c: 4.685 };
        let cfg = FitConfig::default();
        let limit = RobustOptions {
            config: RobustConfig {
                maxiter: 2,
                ..RobustConfig::default()
            },
            on_max_iter: OnMaxIter::Error,
        };
        let e = apply_policy_line_with(&x, &y, &policy, &cfg, &limit).unwrap_err();
        assert!(
            matches!(e, OutlierError::NotConverged { iterations: 2, .. }),
            "{e}"
        );
        let ret = RobustOptions {
            on_max_iter: OnMaxIter::ReturnUnconverged,
            ..limit
        };
        let out = apply_policy_line_with(&x, &y, &policy, &cfg, &ret).unwrap();
        let AfterFit::Robust(f) = &out.after else {
            panic!("a robust fit")
        };
        assert!(!f.converged);
        assert_eq!(f.iterations, 2);
        assert!(f.params.iter().chain(&f.bse).all(|v| v.is_finite()));
        // The default options are those of apply_policy, which converges here.
        let a = apply_policy_line(&x, &y, &policy, &cfg).unwrap();
        let b = apply_policy_line_with(&x, &y, &policy, &cfg, &RobustOptions::default()).unwrap();
        assert_eq!(a, b);
        assert!(matches!(&a.after, AfterFit::Robust(f) if f.converged));
    }
}
