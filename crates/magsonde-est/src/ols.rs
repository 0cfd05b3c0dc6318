//! Ordinary and weighted linear least squares with the diagnostics of statsmodels'
//! `OLSResults` / `WLSResults` and `OLSInfluence`.
//!
//! # Model
//!
//! ```text
//! y = X β + ε,   Var(εᵢ) = σ² / wᵢ
//! ```
//!
//! | symbol | meaning |
//! |--------|---------|
//! | `n`    | number of observations (rows of `X`) |
//! | `p`    | number of columns of `X` (parameters); the design must have rank `p` |
//! | `X`    | design matrix, `n × p` (include a column of ones for an intercept) |
//! | `y`    | response, length `n` |
//! | `w`    | weights (`wᵢ > 0`; all 1 for OLS) |
//! | `W`    | `diag(w)`; the whitened model is `W^½ y = W^½ X β + W^½ ε` |
//! | `k_c`  | 1 if the model contains a constant (explicit column or implicit), else 0 |
//!
//! # Estimation
//!
//! The whitened design `X_w = W^½ X` is factored by Householder QR, `X_w = Q R`, and
//! `β̂ = R⁻¹ Qᵀ y_w`. The normal equations are never formed; `(X_wᵀ X_w)⁻¹ = R⁻¹ R⁻ᵀ` is
//! computed from the triangular factor. A thin SVD of `X_w` gives the numerical rank
//! (singular values above `s_max · max(n, p) · ε_mach`, the default of
//! `numpy.linalg.matrix_rank`) and the condition number.
//!
//! # Reported quantities (statsmodels names in brackets)
//!
//! ```text
//! residuals            eᵢ = yᵢ − xᵢᵀβ̂                     [resid]
//! whitened residuals   ẽᵢ = √wᵢ eᵢ                         [wresid]
//! SSR                  Σ ẽᵢ²                               [ssr]
//! df_resid             n − p ;   df_model = p − k_c
//! scale                s² = SSR / df_resid                  [scale, mse_resid]
//! residual std. error  s
//! Cov(β̂)               s² (X_wᵀ X_w)⁻¹                      [cov_params]
//! bse_j                √Cov_jj ;   t_j = β̂_j / bse_j
//! p_j                  2 · P(T_{df_resid} > |t_j|)
//! CI_j                 β̂_j ± t_{1−α/2, df_resid} · bse_j    (α = 1 − conf_level)
//! centered TSS         Σ wᵢ (yᵢ − ȳ_w)²,  ȳ_w = Σ wᵢyᵢ / Σ wᵢ
//! uncentered TSS       Σ wᵢ yᵢ²
//! R²                   1 − SSR/TSS_c  (k_c = 1)  or  1 − SSR/TSS_u  (k_c = 0, uncentered)
//! adjusted R²          1 − (n − k_c)/df_resid · (1 − R²)
//! ESS                  TSS − SSR  (the TSS used for R²)
//! F                    (ESS/df_model) / s²,  p = P(F_{df_model, df_resid} > F)  (absent if df_model = 0)
//! log-likelihood       −n/2 · (ln 2π + ln(SSR/n) + 1) + ½ Σ ln wᵢ
//! AIC, BIC             −2ℓ + 2p,   −2ℓ + p ln n
//! condition number     s_max / s_min of X_w  (= √(λ_max/λ_min) of X_wᵀX_w)  [condition_number]
//! ```
//!
//! # Per-observation diagnostics ([`Influence`], in the whitened model)
//!
//! ```text
//! leverage                 hᵢᵢ = ‖Qᵢ,·‖²   (diagonal of X_w (X_wᵀX_w)⁻¹ X_wᵀ; Σ hᵢᵢ = p)
//! internally studentized   rᵢ = ẽᵢ / (s √(1 − hᵢᵢ))
//! leave-one-out variance   s²₍ᵢ₎ = (SSR − ẽᵢ²/(1 − hᵢᵢ)) / (n − p − 1)
//! externally studentized   tᵢ = ẽᵢ / (s₍ᵢ₎ √(1 − hᵢᵢ))     (closed form, no refits)
//! Cook's distance          Dᵢ = rᵢ² hᵢᵢ / (p (1 − hᵢᵢ)),  p-value P(F_{p, n−p} > Dᵢ)
//! DFFITS                   tᵢ √(hᵢᵢ/(1 − hᵢᵢ)),  threshold 2√(p/n)
//! outlier test             pᵢ = 2 P(T_{n−p−1} > |tᵢ|),  Bonferroni p = min(1, n pᵢ)
//! ```
//!
//! A statistic that is undefined for an observation is `None`, never NaN: all of them except
//! the leverage when `1 − hᵢᵢ ≤` [`LEVERAGE_ONE_TOL`] (the observation alone determines a
//! direction of `β̂`), and the leave-one-out ones when `n − p − 1 = 0` or when the fit without
//! observation `i` is perfect (`tᵢ` infinite).
//!
//! The closed form of `s²₍ᵢ₎` subtracts `ẽᵢ²/(1 − hᵢᵢ)` from SSR; when one observation carries
//! almost all of SSR this cancels catastrophically, so when the difference is below
//! [`LOO_CANCELLATION`]` · SSR` it is recomputed by a QR fit without observation `i` (only for
//! such observations; all others use the closed form).
//!
//! For WLS these are the diagnostics of the whitened model (as R's `lm.influence` and
//! Belsley, Kuh & Welsch §2.1 for weighted data). Note that statsmodels' `OLSInfluence`
//! applied directly to a `WLS` result mixes the unweighted design and residuals with the
//! whitened pseudo-inverse; its values equal ours only for OLS. Our WLS diagnostics equal
//! statsmodels' `OLSInfluence(OLS(√w·y, √w·X).fit())`.
//!
//! # Constant detection
//!
//! As statsmodels: a column whose entries are all equal and non-zero is an explicit constant;
//! otherwise the model has an implicit constant if appending a column of ones does not raise
//! the rank (e.g. a full set of indicator columns). This decides centered vs uncentered R²
//! and the F-test degrees of freedom.
//!
//! # Errors and warnings
//!
//! Non-finite data, non-positive weights, `n ≤ p`, rank `< p`, and a perfect fit (residual
//! norm at rounding level, below [`PERFECT_FIT_RTOL`]` · ‖W^½y‖`; the standard errors would
//! be rounding noise) are errors ([`OlsError`]).
//! A condition number above [`FitConfig::cond_warn`] (default [`DEFAULT_COND_WARN`] = 1000,
//! the threshold at which statsmodels' summary warns of multicollinearity) and a smallest
//! eigenvalue of `X_wᵀX_w` below [`MIN_EIGENVALUE_WARN`] = 1e-10 (statsmodels' second
//! summary warning) add an [`OlsWarning`] to [`LinearFit::warnings`].
//!
//! # Agreement
//!
//! The test-suite (`tests/ols_*.rs`) compares every reported number with statsmodels 0.15 on
//! the data of ARL-MR-524 and synthetic designs at a relative tolerance of 1e-9.
//!
//! # References
//!
//! - D. A. Belsley, E. Kuh, R. E. Welsch (1980), *Regression Diagnostics: Identifying
//!   Influential Data and Sources of Collinearity*, Wiley (leverage, studentized residuals,
//!   DFFITS, condition number).
//! - R. D. Cook (1977), "Detection of influential observation in linear regression",
//!   *Technometrics* 19, 15–18.
//! - statsmodels documentation: `statsmodels.regression.linear_model.RegressionResults`,
//!   `statsmodels.stats.outliers_influence.OLSInfluence`, `outlier_test`.
//! - A. A. Thompson (2002), *A Procedure for Calibrating Magnetic Sensors*, ARL-MR-524
//!   (the straight-line calibrations these routines reproduce).

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use statrs::distribution::{Continuous, ContinuousCDF, StudentsT};
use statrs::function::beta::beta_reg;
use thiserror::Error;

/// Default condition-number threshold for [`OlsWarning::IllConditioned`] (statsmodels' summary
/// warns above 1000).
pub const DEFAULT_COND_WARN: f64 = 1000.0;

/// Smallest eigenvalue of `X_wᵀX_w` below which [`OlsWarning::SmallEigenvalue`] is raised
/// (statsmodels' summary uses the same value).
pub const MIN_EIGENVALUE_WARN: f64 = 1e-10;

/// A fit whose whitened residual norm is at most `PERFECT_FIT_RTOL · ‖W^½ y‖` is a perfect
/// fit ([`OlsError::PerfectFit`]): residuals at that level are rounding noise (≈ 1e-16 per
/// element), and standard errors computed from them would be meaningless.
pub const PERFECT_FIT_RTOL: f64 = 1e-13;

/// When the closed-form leave-one-out sum of squares `SSR − ẽᵢ²/(1 − hᵢᵢ)` is below
/// `LOO_CANCELLATION · SSR`, more than three digits cancel; it is then recomputed by a QR
/// fit without observation `i` (only for that observation).
pub const LOO_CANCELLATION: f64 = 1e-3;

/// An observation with `1 − hᵢᵢ` at or below this value is treated as having leverage one:
/// its studentized residuals, Cook's distance, DFFITS and outlier-test p-values are `None`.
pub const LEVERAGE_ONE_TOL: f64 = 1e-10;

/// What a fit whose residuals are zero to rounding (see [`PERFECT_FIT_RTOL`]) returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ExactFit {
    /// [`OlsError::PerfectFit`], as statsmodels users expect: the standard errors would be
    /// computed from rounding noise.
    #[default]
    Error,
    /// The exact parameters with zero variance, for noise-free simulations: the fit is marked
    /// [`LinearFit::exact`], and
    ///
    /// ```text
    /// scale = ssr = 0,  Cov(β̂) = 0,  bse = 0,  conf_int = [β̂, β̂],  R² = R̄² = 1
    /// ```
    ///
    /// Statistics that diverge in the limit σ → 0 (t = β̂/0, the F statistic, the
    /// log-likelihood, AIC, BIC, studentized residuals, Cook's distance, DFFITS, outlier-test
    /// p-values) have no finite value. So that no NaN or infinity is ever produced or
    /// serialized, they are set to fixed placeholders: `tvalues = 0`, `pvalues = 1`,
    /// `llf = aic = bic = 0`, `f_value = f_pvalue = None`, and every per-observation
    /// diagnostic except the leverage `None`. Read them only when `exact` is false.
    ZeroVariance,
}

/// Options for [`fit_ols`], [`fit_wls`] and [`fit_line`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitConfig {
    /// Confidence level of the parameter intervals and of the prediction bands, in (0, 1).
    pub conf_level: f64,
    /// Condition number above which the fit carries [`OlsWarning::IllConditioned`]; must be
    /// ≥ 1 (use `f64::INFINITY` to disable).
    pub cond_warn: f64,
    /// What an exact fit returns; default [`ExactFit::Error`].
    pub exact_fit: ExactFit,
}

impl Default for FitConfig {
    fn default() -> Self {
        Self {
            conf_level: 0.95,
            cond_warn: DEFAULT_COND_WARN,
            exact_fit: ExactFit::Error,
        }
    }
}

impl FitConfig {
    /// Checks the ranges of the options.
    pub fn validate(&self) -> Result<(), OlsError> {
        check_level(self.conf_level)?;
        if self.cond_warn.is_nan() || self.cond_warn < 1.0 {
            return Err(OlsError::InvalidConfig(format!(
                "cond_warn must be >= 1 (or infinity), got {}",
                self.cond_warn
            )));
        }
        Ok(())
    }
}

fn check_level(level: f64) -> Result<(), OlsError> {
    if level.is_finite() && level > 0.0 && level < 1.0 {
        Ok(())
    } else {
        Err(OlsError::InvalidConfig(format!(
            "confidence level must be strictly between 0 and 1, got {level}"
        )))
    }
}

/// Why a least-squares fit could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OlsError {
    /// Input lengths disagree.
    #[error("{what}: expected length {expected}, got {found}")]
    DimensionMismatch {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
    /// The design has no columns.
    #[error("the design matrix has no columns")]
    NoRegressors,
    /// A value is NaN or infinite.
    #[error("non-finite value {value} in {what} at observation {obs}{}", column.map(|c| format!(", column {c}")).unwrap_or_default())]
    NonFinite {
        /// `"x"`, `"y"` or `"weights"` (or `"x0"` for predictions).
        what: &'static str,
        /// 1-based observation number.
        obs: usize,
        /// 1-based column of `x`, if the value is in `x`.
        column: Option<usize>,
        /// The offending value.
        value: f64,
    },
    /// A weight is zero or negative.
    #[error("weight {value} at observation {obs} is not positive")]
    NonPositiveWeight {
        /// 1-based observation number.
        obs: usize,
        /// The offending weight.
        value: f64,
    },
    /// No residual degrees of freedom.
    #[error("{nobs} observations are too few for {params} parameters (need at least {})", params + 1)]
    NoResidualDof {
        /// Number of observations.
        nobs: usize,
        /// Number of parameters.
        params: usize,
    },
    /// The design matrix does not have full column rank.
    #[error("rank-deficient design: rank {rank} < {cols} columns")]
    RankDeficient {
        /// Numerical rank.
        rank: usize,
        /// Number of columns.
        cols: usize,
    },
    /// The residuals are zero to rounding (see [`PERFECT_FIT_RTOL`]); standard errors are
    /// undefined.
    #[error("perfect fit: the residuals are zero to rounding, standard errors are undefined")]
    PerfectFit,
    /// A configuration value is out of range.
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// The data are finite but so large (or so small) that the fit's sums of
    /// squares, coefficients or standard errors overflow `f64`.
    #[error(
        "numerical overflow: the {what} of the fit is out of the range of f64; expected data of \
         ordinary magnitude (|value| between about 1e-150 and 1e150), rescale the data"
    )]
    Overflow {
        /// Which statistic overflowed.
        what: &'static str,
    },
    /// A Student's t quantile was asked for at degrees of freedom that are not
    /// a positive number (NaN, ≤ 0); see [`t_quantile_two_sided`].
    #[error("t quantile: the degrees of freedom must be a positive number, got {df}")]
    InvalidDf {
        /// The offending degrees of freedom.
        df: f64,
    },
}

/// A non-fatal numerical concern about a fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum OlsWarning {
    /// The condition number of the (whitened) design exceeds the configured threshold.
    IllConditioned {
        /// `s_max / s_min` of the whitened design.
        condition_number: f64,
        /// The threshold ([`FitConfig::cond_warn`]).
        threshold: f64,
    },
    /// The smallest eigenvalue of `X_wᵀX_w` is below [`MIN_EIGENVALUE_WARN`].
    SmallEigenvalue {
        /// Smallest eigenvalue.
        min_eigenvalue: f64,
        /// The threshold.
        threshold: f64,
    },
}

impl std::fmt::Display for OlsWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::IllConditioned {
                condition_number,
                threshold,
            } => write!(
                f,
                "the condition number is large ({condition_number:.4e} > {threshold}): \
                 strong multicollinearity or poor scaling of the regressors"
            ),
            Self::SmallEigenvalue {
                min_eigenvalue,
                threshold,
            } => write!(
                f,
                "the smallest eigenvalue of X'X is {min_eigenvalue:.4e} (< {threshold}): \
                 the design may be nearly singular"
            ),
        }
    }
}

/// Per-observation regression diagnostics (see the module documentation for formulas).
///
/// All vectors have one entry per observation, in input order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Influence {
    /// Leverage `hᵢᵢ` (hat-matrix diagonal) (statsmodels `hat_matrix_diag`).
    pub leverage: Vec<f64>,
    /// Internally studentized residuals (statsmodels `resid_studentized_internal`).
    pub resid_studentized_internal: Vec<Option<f64>>,
    /// Externally studentized residuals (statsmodels `resid_studentized_external`).
    pub resid_studentized_external: Vec<Option<f64>>,
    /// Cook's distance (statsmodels `cooks_distance[0]`).
    pub cooks_distance: Vec<Option<f64>>,
    /// p-value of Cook's distance from `F(p, n − p)` (statsmodels `cooks_distance[1]`).
    pub cooks_pvalue: Vec<Option<f64>>,
    /// DFFITS from the externally studentized residuals (statsmodels `dffits[0]`).
    pub dffits: Vec<Option<f64>>,
    /// DFFITS threshold `2√(p/n)` (statsmodels `dffits[1]`).
    pub dffits_threshold: f64,
    /// Unadjusted two-sided outlier-test p-value, `t` with `n − p − 1` df
    /// (statsmodels `outlier_test(...)[:, 1]`).
    pub outlier_unadj_p: Vec<Option<f64>>,
    /// Bonferroni-adjusted outlier-test p-value `min(1, n·p)` (statsmodels `outlier_test(method='bonf')[:, 2]`).
    pub outlier_bonf_p: Vec<Option<f64>>,
}

/// Mean and observation predictions at one design row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prediction {
    /// Predicted mean `x₀ᵀβ̂`.
    pub mean: f64,
    /// Standard error of the mean, `√(x₀ᵀ Cov(β̂) x₀)`.
    pub mean_se: f64,
    /// Lower confidence limit of the mean.
    pub mean_lo: f64,
    /// Upper confidence limit of the mean.
    pub mean_hi: f64,
    /// Standard error of a new observation, `√(mean_se² + s²/w₀)`.
    pub obs_se: f64,
    /// Lower prediction limit for a new observation.
    pub obs_lo: f64,
    /// Upper prediction limit for a new observation.
    pub obs_hi: f64,
    /// Confidence level of the intervals.
    pub level: f64,
}

/// The result of a linear least-squares fit (statsmodels names in brackets).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinearFit {
    /// Parameter names, one per column of `X`.
    pub names: Vec<String>,
    /// Number of observations `n` (statsmodels `nobs`).
    pub nobs: usize,
    /// Number of parameters `p` (columns of `X`).
    pub k_params: usize,
    /// Numerical rank of the design (equal to `p` for every successful fit) (statsmodels `rank`).
    pub rank: usize,
    /// 1 if the model has a constant (explicit or implicit), else 0 (statsmodels `k_constant`).
    pub k_constant: usize,
    /// Index of the explicit constant column, if any.
    pub const_idx: Option<usize>,
    /// Model degrees of freedom `p − k_c` (statsmodels `df_model`).
    pub df_model: usize,
    /// Residual degrees of freedom `n − p` (statsmodels `df_resid`).
    pub df_resid: usize,
    /// Whether the fit is weighted (WLS).
    pub weighted: bool,
    /// The weights used (all 1 for OLS).
    pub weights: Vec<f64>,
    /// Estimated parameters β̂ (statsmodels `params`).
    pub params: Vec<f64>,
    /// Standard errors (statsmodels `bse`).
    pub bse: Vec<f64>,
    /// t statistics (statsmodels `tvalues`).
    pub tvalues: Vec<f64>,
    /// Two-sided p-values from Student's t with `df_resid` df (statsmodels `pvalues`).
    pub pvalues: Vec<f64>,
    /// Confidence level of [`LinearFit::conf_int`].
    pub conf_level: f64,
    /// Confidence intervals `(lo, hi)` at `conf_level` (statsmodels `conf_int(alpha)`).
    pub conf_int: Vec<(f64, f64)>,
    /// Parameter covariance `s²(X_wᵀX_w)⁻¹`, row-major rows (statsmodels `cov_params()`).
    pub cov_params: Vec<Vec<f64>>,
    /// Unscaled covariance `(X_wᵀX_w)⁻¹`, row-major rows (statsmodels `normalized_cov_params`).
    pub normalized_cov_params: Vec<Vec<f64>>,
    /// Fitted values `Xβ̂` (statsmodels `fittedvalues`).
    pub fitted: Vec<f64>,
    /// Residuals `y − Xβ̂` (unweighted) (statsmodels `resid`).
    pub resid: Vec<f64>,
    /// Whitened residuals `√w (y − Xβ̂)` (statsmodels `wresid`).
    pub wresid: Vec<f64>,
    /// Residual sum of squares (whitened) (statsmodels `ssr`).
    pub ssr: f64,
    /// Explained sum of squares (statsmodels `ess`).
    pub ess: f64,
    /// Centered total sum of squares (statsmodels `centered_tss`).
    pub centered_tss: f64,
    /// Uncentered total sum of squares (statsmodels `uncentered_tss`).
    pub uncentered_tss: f64,
    /// Residual variance `s² = SSR/df_resid` (statsmodels `scale`, `mse_resid`).
    pub scale: f64,
    /// Residual standard error `s`.
    pub resid_std_err: f64,
    /// R² (centered with a constant, uncentered without) (statsmodels `rsquared`).
    pub r_squared: f64,
    /// Adjusted R² (statsmodels `rsquared_adj`).
    pub r_squared_adj: f64,
    /// F statistic of all non-constant parameters; `None` when `df_model = 0` (statsmodels `fvalue`).
    pub f_value: Option<f64>,
    /// p-value of the F statistic (statsmodels `f_pvalue`).
    pub f_pvalue: Option<f64>,
    /// Gaussian log-likelihood (statsmodels `llf`).
    pub llf: f64,
    /// Akaike information criterion (statsmodels `aic`).
    pub aic: f64,
    /// Bayesian information criterion (statsmodels `bic`).
    pub bic: f64,
    /// Condition number `s_max/s_min` of the whitened design (statsmodels `condition_number`).
    pub condition_number: f64,
    /// Eigenvalues of `X_wᵀX_w`, decreasing (statsmodels `eigenvals`).
    pub eigenvals: Vec<f64>,
    /// Per-observation diagnostics.
    pub influence: Influence,
    /// Numerical warnings.
    pub warnings: Vec<OlsWarning>,
    /// The residuals are zero to rounding and the fit was computed under
    /// [`ExactFit::ZeroVariance`]: the variances are zero and the divergent statistics hold
    /// placeholders (see [`ExactFit::ZeroVariance`]). Always false under [`ExactFit::Error`].
    pub exact: bool,
}

/// Fits `y = Xβ + ε` by ordinary least squares.
///
/// `names` gives one name per column of `x`; an empty slice selects default names
/// (`"const"` for a constant column, otherwise `"x1"`, `"x2"`, … by column number).
///
/// # Errors
/// See [`OlsError`].
pub fn fit_ols(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    names: &[&str],
    cfg: &FitConfig,
) -> Result<LinearFit, OlsError> {
    fit_impl(x, y, None, names, cfg)
}

/// Fits `y = Xβ + ε` with `Var(εᵢ) = σ²/wᵢ` by weighted least squares (statsmodels `WLS`
/// convention: `w` are inverse-variance weights, up to a common factor).
///
/// # Errors
/// See [`OlsError`]; every weight must be finite and positive.
pub fn fit_wls(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    w: &DVector<f64>,
    names: &[&str],
    cfg: &FitConfig,
) -> Result<LinearFit, OlsError> {
    fit_impl(x, y, Some(w), names, cfg)
}

/// Fits the straight line `y = b + m·x` by OLS; the parameters are named `"const"` (`b`) and
/// `"x"` (`m`), in that order.
///
/// # Example
/// ```
/// use magsonde_est::ols::{fit_line, FitConfig};
/// let fit = fit_line(&[0.0, 1.0, 2.0, 3.0], &[1.0, 3.1, 4.9, 7.0], &FitConfig::default()).unwrap();
/// assert!((fit.params[1] - 1.98).abs() < 1e-12);
/// ```
///
/// # Errors
/// See [`OlsError`].
pub fn fit_line(x: &[f64], y: &[f64], cfg: &FitConfig) -> Result<LinearFit, OlsError> {
    if x.len() != y.len() {
        return Err(OlsError::DimensionMismatch {
            what: "y",
            expected: x.len(),
            found: y.len(),
        });
    }
    let design = line_design(x);
    fit_ols(
        &design,
        &DVector::from_column_slice(y),
        &["const", "x"],
        cfg,
    )
}

/// The `n × 2` design `[1, x]` of a straight line.
pub fn line_design(x: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(x.len(), 2, |i, j| if j == 0 { 1.0 } else { x[i] })
}

fn validate_inputs(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    w: Option<&DVector<f64>>,
    names: &[&str],
) -> Result<(), OlsError> {
    let (n, p) = x.shape();
    if p == 0 {
        return Err(OlsError::NoRegressors);
    }
    if y.len() != n {
        return Err(OlsError::DimensionMismatch {
            what: "y",
            expected: n,
            found: y.len(),
        });
    }
    if let Some(w) = w
        && w.len() != n
    {
        return Err(OlsError::DimensionMismatch {
            what: "weights",
            expected: n,
            found: w.len(),
        });
    }
    if !names.is_empty() && names.len() != p {
        return Err(OlsError::DimensionMismatch {
            what: "names",
            expected: p,
            found: names.len(),
        });
    }
    for i in 0..n {
        for j in 0..p {
            let v = x[(i, j)];
            if !v.is_finite() {
                return Err(OlsError::NonFinite {
                    what: "x",
                    obs: i + 1,
                    column: Some(j + 1),
                    value: v,
                });
            }
        }
        if !y[i].is_finite() {
            return Err(OlsError::NonFinite {
                what: "y",
                obs: i + 1,
                column: None,
                value: y[i],
            });
        }
        if let Some(w) = w {
            if !w[i].is_finite() {
                return Err(OlsError::NonFinite {
                    what: "weights",
                    obs: i + 1,
                    column: None,
                    value: w[i],
                });
            }
            if w[i] <= 0.0 {
                return Err(OlsError::NonPositiveWeight {
                    obs: i + 1,
                    value: w[i],
                });
            }
        }
    }
    if n <= p {
        return Err(OlsError::NoResidualDof { nobs: n, params: p });
    }
    Ok(())
}

/// Numerical rank with numpy's default tolerance `s_max · max(n, p) · ε`.
fn numerical_rank(singular_values: &DVector<f64>, n: usize, p: usize) -> usize {
    let smax = singular_values.max();
    if smax <= 0.0 {
        return 0;
    }
    let tol = smax * n.max(p) as f64 * f64::EPSILON;
    singular_values.iter().filter(|&&s| s > tol).count()
}

/// statsmodels' constant detection (`statsmodels.base.data.ModelData._handle_constant`).
/// Called only for full-rank designs, so at most one constant column exists.
fn detect_constant(x: &DMatrix<f64>) -> (usize, Option<usize>) {
    let (n, p) = x.shape();
    for j in 0..p {
        let col = x.column(j);
        if col.max() == col.min() && col[0] != 0.0 {
            return (1, Some(j));
        }
    }
    let aug = DMatrix::from_fn(n, p + 1, |i, j| if j == 0 { 1.0 } else { x[(i, j - 1)] });
    let s_aug = aug.singular_values();
    let s_orig = x.clone().singular_values();
    let implicit = numerical_rank(&s_aug, n, p + 1) == numerical_rank(&s_orig, n, p);
    (usize::from(implicit), None)
}

/// The whitened problem: `X_w = √w·X`, `y_w = √w·y`, with the weights `w`
/// (all 1 for an unweighted fit) and their square roots.
struct Whitened {
    weights: Vec<f64>,
    sw: Vec<f64>,
    xw: DMatrix<f64>,
    yw: DVector<f64>,
}

impl Whitened {
    /// `X_w = diag(√w)·X`, `y_w = diag(√w)·y`.
    ///
    /// # Errors
    /// [`OlsError::Overflow`] when a whitened value is not finite.
    fn new(x: &DMatrix<f64>, y: &DVector<f64>, w: Option<&DVector<f64>>) -> Result<Self, OlsError> {
        let (n, p) = x.shape();
        let weights: Vec<f64> = match w {
            Some(w) => w.iter().copied().collect(),
            None => vec![1.0; n],
        };
        let sw: Vec<f64> = weights.iter().map(|v| v.sqrt()).collect();
        let xw = DMatrix::from_fn(n, p, |i, j| sw[i] * x[(i, j)]);
        let yw = DVector::from_fn(n, |i, _| sw[i] * y[i]);
        // Finite data times a huge finite weight can overflow; the SVD panics on
        // a non-finite matrix.
        if xw.iter().chain(yw.iter()).any(|v| !v.is_finite()) {
            return Err(OlsError::Overflow {
                what: "weighted design or response",
            });
        }
        Ok(Whitened {
            weights,
            sw,
            xw,
            yw,
        })
    }
}

/// Rank and conditioning from the singular values `s` of the whitened design.
struct Spectrum {
    rank: usize,
    /// `s_max / s_min`.
    condition_number: f64,
    /// The eigenvalues `s²` of `X_wᵀX_w`, largest first.
    eigenvals: Vec<f64>,
}

impl Spectrum {
    /// The spectrum of `xw` (`n × p`).
    ///
    /// # Errors
    /// [`OlsError::RankDeficient`] when the numerical rank is below `p`.
    fn of(xw: &DMatrix<f64>) -> Result<Self, OlsError> {
        let (n, p) = xw.shape();
        let sv = xw.clone().singular_values();
        let rank = numerical_rank(&sv, n, p);
        if rank < p {
            return Err(OlsError::RankDeficient { rank, cols: p });
        }
        let smax = sv.max();
        let smin = sv.min();
        let condition_number = smax / smin;
        let mut eigenvals: Vec<f64> = sv.iter().map(|s| s * s).collect();
        eigenvals.sort_by(|a, b| b.total_cmp(a));
        Ok(Spectrum {
            rank,
            condition_number,
            eigenvals,
        })
    }
}

/// The least-squares solution by Householder QR of the whitened design.
struct QrSolution {
    /// `Q` of `X_w = QR` (its rows give the leverages).
    q: DMatrix<f64>,
    /// `β̂ = R⁻¹Qᵀy_w`.
    beta: DVector<f64>,
    /// `(X_wᵀX_w)⁻¹ = R⁻¹R⁻ᵀ`.
    cov_unscaled: DMatrix<f64>,
}

impl QrSolution {
    /// Solve `X_w β = y_w` in the least-squares sense (`rank` only for the error).
    ///
    /// # Errors
    /// [`OlsError::RankDeficient`] when `R` is singular.
    fn solve(xw: &DMatrix<f64>, yw: &DVector<f64>, rank: usize) -> Result<Self, OlsError> {
        let p = xw.ncols();
        let qr = xw.clone().qr();
        let q = qr.q();
        let r = qr.r();
        let qty = q.transpose() * yw;
        let beta = r
            .solve_upper_triangular(&qty)
            .ok_or(OlsError::RankDeficient { rank, cols: p })?;
        let rinv = r
            .solve_upper_triangular(&DMatrix::identity(p, p))
            .ok_or(OlsError::RankDeficient { rank, cols: p })?;
        let cov_unscaled = &rinv * rinv.transpose();
        Ok(QrSolution {
            q,
            beta,
            cov_unscaled,
        })
    }
}

/// Fitted values and residuals of a solution.
struct Residuals {
    /// `Xβ̂`.
    fitted: DVector<f64>,
    /// `y − Xβ̂`.
    resid: DVector<f64>,
    /// `√w·(y − Xβ̂)`.
    wresid: Vec<f64>,
    /// `Σ (√w·e)²`, or 0 for an exact fit.
    ssr: f64,
    /// The residuals are zero to rounding ([`PERFECT_FIT_RTOL`]).
    exact: bool,
}

impl Residuals {
    /// The residuals of `beta`, with the exact-fit rule `√SSR ≤ rtol·‖y_w‖`.
    ///
    /// # Errors
    /// [`OlsError::Overflow`] for a non-finite SSR or coefficient;
    /// [`OlsError::PerfectFit`] for an exact fit under [`ExactFit::Error`].
    fn new(
        x: &DMatrix<f64>,
        y: &DVector<f64>,
        wh: &Whitened,
        beta: &DVector<f64>,
        cfg: &FitConfig,
    ) -> Result<Self, OlsError> {
        let n = x.nrows();
        let sw = &wh.sw;
        let fitted = x * beta;
        let resid = y - &fitted;
        let wresid: Vec<f64> = (0..n).map(|i| sw[i] * resid[i]).collect();
        let ssr: f64 = wresid.iter().map(|e| e * e).sum();
        if !ssr.is_finite() || !wh.yw.norm().is_finite() {
            return Err(OlsError::Overflow {
                what: "residual sum of squares",
            });
        }
        if beta.iter().any(|b| !b.is_finite()) {
            return Err(OlsError::Overflow {
                what: "coefficient vector",
            });
        }
        let exact = ssr.sqrt() <= PERFECT_FIT_RTOL * wh.yw.norm();
        if exact && cfg.exact_fit == ExactFit::Error {
            return Err(OlsError::PerfectFit);
        }
        // An exact fit (ExactFit::ZeroVariance) has zero variance by definition.
        let ssr = if exact { 0.0 } else { ssr };
        Ok(Residuals {
            fitted,
            resid,
            wresid,
            ssr,
            exact,
        })
    }
}

/// The coefficient table: scale, covariance, standard errors, t, p and intervals.
struct Coefficients {
    /// `s² = SSR/df_resid`.
    scale: f64,
    /// `s²(X_wᵀX_w)⁻¹`.
    cov: DMatrix<f64>,
    params: Vec<f64>,
    bse: Vec<f64>,
    tvalues: Vec<f64>,
    pvalues: Vec<f64>,
    conf_int: Vec<(f64, f64)>,
}

impl Coefficients {
    /// `Cov(β̂) = s²(X_wᵀX_w)⁻¹`, `se_j = √Cov_jj`, `t_j = β̂_j/se_j` with two-sided
    /// p-values on `dfr` df, and `β̂_j ± t_{1−α/2, dfr}·se_j` (`(β̂_j, β̂_j)`, t = 0,
    /// p = 1 for an exact fit).
    ///
    /// # Errors
    /// [`OlsError::Overflow`] for a non-finite or underflowed standard error; an invalid
    /// confidence level.
    fn new(sol: &QrSolution, res: &Residuals, dfr: f64, cfg: &FitConfig) -> Result<Self, OlsError> {
        let p = sol.beta.len();
        let exact = res.exact;
        let scale = res.ssr / dfr;
        let cov = &sol.cov_unscaled * scale;
        let bse: Vec<f64> = (0..p).map(|j| cov[(j, j)].sqrt()).collect();
        let params: Vec<f64> = sol.beta.iter().copied().collect();
        if bse.iter().any(|b| !b.is_finite()) {
            return Err(OlsError::Overflow {
                what: "standard error",
            });
        }
        if !exact && (!scale.is_normal() || bse.contains(&0.0)) {
            // Residuals so small that the variance underflows to zero.
            return Err(OlsError::Overflow {
                what: "standard error (underflowed to zero)",
            });
        }
        let (tvalues, pvalues): (Vec<f64>, Vec<f64>) = if exact {
            (vec![0.0; p], vec![1.0; p])
        } else {
            let t: Vec<f64> = params.iter().zip(&bse).map(|(b, s)| b / s).collect();
            let pv = t.iter().map(|&t| t_two_sided_p(t, dfr)).collect();
            (t, pv)
        };
        let conf_int = if exact {
            check_level(cfg.conf_level)?;
            params.iter().map(|&b| (b, b)).collect()
        } else {
            intervals(&params, &bse, dfr, cfg.conf_level)?
        };
        Ok(Coefficients {
            scale,
            cov,
            params,
            bse,
            tvalues,
            pvalues,
            conf_int,
        })
    }
}

/// Goodness of fit: sums of squares, R², the overall F test and the likelihood.
struct Goodness {
    ess: f64,
    centered_tss: f64,
    uncentered_tss: f64,
    r_squared: f64,
    r_squared_adj: f64,
    f_value: Option<f64>,
    f_pvalue: Option<f64>,
    llf: f64,
    aic: f64,
    bic: f64,
}

/// The degrees of freedom of a fit.
#[derive(Clone, Copy)]
struct Dof {
    /// 1 when the model has a constant (explicit or implicit), else 0.
    k_constant: usize,
    /// `p − k_constant`.
    df_model: usize,
    /// `n − p`.
    df_resid: usize,
}

impl Goodness {
    /// TSS (centered with a constant, `Σ w(y − ȳ_w)²`, else `Σ y_w²`), ESS = TSS − SSR,
    /// R² = 1 − SSR/TSS, adjusted R² = 1 − (n − k_c)/df_resid·(1 − R²),
    /// F = (ESS/df_model)/s² on (df_model, df_resid), and the Gaussian log-likelihood
    /// `−n/2·(ln 2π + ln(SSR/n) + 1) + ½Σ ln w` with AIC and BIC on `df_model + k_c`
    /// parameters (exact fit: R² = 1, no F, llf = AIC = BIC = 0).
    fn new(y: &DVector<f64>, wh: &Whitened, res: &Residuals, scale: f64, dof: Dof) -> Self {
        let Dof {
            k_constant,
            df_model,
            df_resid,
        } = dof;
        let (exact, ssr, weights) = (res.exact, res.ssr, &wh.weights);
        let n = y.len();
        let nf = n as f64;
        let dfr = df_resid as f64;
        let sum_w: f64 = weights.iter().sum();
        let ybar_w = (0..n).map(|i| weights[i] * y[i]).sum::<f64>() / sum_w;
        let centered_tss: f64 = (0..n).map(|i| weights[i] * (y[i] - ybar_w).powi(2)).sum();
        let uncentered_tss: f64 = wh.yw.iter().map(|v| v * v).sum();
        let tss = if k_constant == 1 {
            centered_tss
        } else {
            uncentered_tss
        };
        let ess = tss - ssr;
        let (r_squared, r_squared_adj) = if exact {
            (1.0, 1.0)
        } else {
            let r2 = 1.0 - ssr / tss;
            (r2, 1.0 - (nf - k_constant as f64) / dfr * (1.0 - r2))
        };
        let (f_value, f_pvalue) = if exact {
            (None, None)
        } else if df_model > 0 {
            let f = (ess / df_model as f64) / scale;
            (Some(f), Some(f_sf(f, df_model as f64, dfr)))
        } else {
            (None, None)
        };
        let sum_log_w: f64 = weights.iter().map(|v| v.ln()).sum();
        let kp = (df_model + k_constant) as f64;
        let (llf, aic, bic) = if exact {
            (0.0, 0.0, 0.0)
        } else {
            let llf = -nf / 2.0 * ((2.0 * std::f64::consts::PI).ln() + (ssr / nf).ln() + 1.0)
                + 0.5 * sum_log_w;
            (llf, -2.0 * llf + 2.0 * kp, -2.0 * llf + nf.ln() * kp)
        };
        Goodness {
            ess,
            centered_tss,
            uncentered_tss,
            r_squared,
            r_squared_adj,
            f_value,
            f_pvalue,
            llf,
            aic,
            bic,
        }
    }
}

/// The influence diagnostics: leverage `hᵢᵢ = ‖Qᵢ‖²` always; the residual-based
/// measures (all `None` for an exact fit) from [`influence_measures`].
fn fit_influence(wh: &Whitened, sol: &QrSolution, res: &Residuals) -> Influence {
    let (n, p) = wh.xw.shape();
    let nf = n as f64;
    let q = &sol.q;
    let leverage: Vec<f64> = (0..n).map(|i| q.row(i).norm_squared()).collect();
    if res.exact {
        Influence {
            leverage: leverage.clone(),
            resid_studentized_internal: vec![None; n],
            resid_studentized_external: vec![None; n],
            cooks_distance: vec![None; n],
            cooks_pvalue: vec![None; n],
            dffits: vec![None; n],
            dffits_threshold: 2.0 * (p as f64 / nf).sqrt(),
            outlier_unadj_p: vec![None; n],
            outlier_bonf_p: vec![None; n],
        }
    } else {
        influence_measures(&leverage, &res.wresid, res.ssr, &wh.xw, &wh.yw)
    }
}

/// The conditioning warnings: condition number above `cfg.cond_warn`, smallest
/// eigenvalue of `X_wᵀX_w` below [`MIN_EIGENVALUE_WARN`].
fn conditioning_warnings(spec: &Spectrum, cfg: &FitConfig) -> Vec<OlsWarning> {
    let condition_number = spec.condition_number;
    let mut warnings = Vec::new();
    if condition_number > cfg.cond_warn {
        warnings.push(OlsWarning::IllConditioned {
            condition_number,
            threshold: cfg.cond_warn,
        });
    }
    let min_eig = spec.eigenvals[spec.eigenvals.len() - 1];
    if min_eig < MIN_EIGENVALUE_WARN {
        warnings.push(OlsWarning::SmallEigenvalue {
            min_eigenvalue: min_eig,
            threshold: MIN_EIGENVALUE_WARN,
        });
    }
    warnings
}

/// The given parameter names, or statsmodels' defaults: `const` for the constant
/// column, `x1`, `x2`, … for the others.
fn param_names(names: &[&str], p: usize, const_idx: Option<usize>) -> Vec<String> {
    if names.is_empty() {
        (0..p)
            .map(|j| {
                if const_idx == Some(j) {
                    "const".to_string()
                } else {
                    format!("x{}", j + 1)
                }
            })
            .collect()
    } else {
        names.iter().map(|s| (*s).to_string()).collect()
    }
}

/// The weighted least-squares fit behind [`fit_ols`] and [`fit_wls`] (`w = None`: unit
/// weights): whiten, check the rank, solve by QR, then the residuals, the coefficient
/// table, the goodness of fit, the influence diagnostics and the warnings.
fn fit_impl(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    w: Option<&DVector<f64>>,
    names: &[&str],
    cfg: &FitConfig,
) -> Result<LinearFit, OlsError> {
    cfg.validate()?;
    validate_inputs(x, y, w, names)?;
    let (n, p) = x.shape();
    let wh = Whitened::new(x, y, w)?;
    let spec = Spectrum::of(&wh.xw)?;
    let sol = QrSolution::solve(&wh.xw, &wh.yw, spec.rank)?;
    let res = Residuals::new(x, y, &wh, &sol.beta, cfg)?;

    let (k_constant, const_idx) = detect_constant(x);
    let dof = Dof {
        k_constant,
        df_model: p - k_constant,
        df_resid: n - p,
    };
    let coef = Coefficients::new(&sol, &res, dof.df_resid as f64, cfg)?;
    let gof = Goodness::new(y, &wh, &res, coef.scale, dof);
    let influence = fit_influence(&wh, &sol, &res);
    let warnings = conditioning_warnings(&spec, cfg);

    Ok(LinearFit {
        names: param_names(names, p, const_idx),
        nobs: n,
        k_params: p,
        rank: spec.rank,
        k_constant,
        const_idx,
        df_model: dof.df_model,
        df_resid: dof.df_resid,
        weighted: w.is_some(),
        weights: wh.weights,
        params: coef.params,
        bse: coef.bse,
        tvalues: coef.tvalues,
        pvalues: coef.pvalues,
        conf_level: cfg.conf_level,
        conf_int: coef.conf_int,
        cov_params: rows(&coef.cov),
        normalized_cov_params: rows(&sol.cov_unscaled),
        fitted: res.fitted.iter().copied().collect(),
        resid: res.resid.iter().copied().collect(),
        wresid: res.wresid,
        ssr: res.ssr,
        ess: gof.ess,
        centered_tss: gof.centered_tss,
        uncentered_tss: gof.uncentered_tss,
        scale: coef.scale,
        resid_std_err: coef.scale.sqrt(),
        r_squared: gof.r_squared,
        r_squared_adj: gof.r_squared_adj,
        f_value: gof.f_value,
        f_pvalue: gof.f_pvalue,
        llf: gof.llf,
        aic: gof.aic,
        bic: gof.bic,
        condition_number: spec.condition_number,
        eigenvals: spec.eigenvals,
        influence,
        warnings,
        exact: res.exact,
    })
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// Residual sum of squares of the whitened fit without observation `i`, by QR; `None` if
/// that fit is rank-deficient.
fn loo_ssr(xw: &DMatrix<f64>, yw: &DVector<f64>, i: usize) -> Option<f64> {
    let x = xw.clone().remove_row(i);
    let y = yw.clone().remove_row(i);
    let qr = x.clone().qr();
    let beta = qr.r().solve_upper_triangular(&(qr.q().transpose() * &y))?;
    let e = y - x * beta;
    Some(e.norm_squared())
}

fn influence_measures(
    leverage: &[f64],
    wresid: &[f64],
    ssr: f64,
    xw: &DMatrix<f64>,
    yw: &DVector<f64>,
) -> Influence {
    let n = leverage.len();
    let p = xw.ncols();
    let df_resid = (n - p) as f64;
    let s2 = ssr / df_resid;
    let df_ext = df_resid - 1.0;
    let mut inf = Influence {
        leverage: leverage.to_vec(),
        resid_studentized_internal: Vec::with_capacity(n),
        resid_studentized_external: Vec::with_capacity(n),
        cooks_distance: Vec::with_capacity(n),
        cooks_pvalue: Vec::with_capacity(n),
        dffits: Vec::with_capacity(n),
        dffits_threshold: 2.0 * (p as f64 / n as f64).sqrt(),
        outlier_unadj_p: Vec::with_capacity(n),
        outlier_bonf_p: Vec::with_capacity(n),
    };
    for i in 0..n {
        let h = leverage[i];
        let omh = 1.0 - h;
        let e = wresid[i];
        if omh <= LEVERAGE_ONE_TOL {
            inf.resid_studentized_internal.push(None);
            inf.resid_studentized_external.push(None);
            inf.cooks_distance.push(None);
            inf.cooks_pvalue.push(None);
            inf.dffits.push(None);
            inf.outlier_unadj_p.push(None);
            inf.outlier_bonf_p.push(None);
            continue;
        }
        let r = e / (s2 * omh).sqrt();
        let cook = r * r * h / (p as f64 * omh);
        inf.resid_studentized_internal.push(Some(r));
        inf.cooks_distance.push(Some(cook));
        inf.cooks_pvalue.push(Some(f_sf(cook, p as f64, df_resid)));
        if let Some(t) = external_t((xw, yw), i, (e, omh), ssr, df_ext) {
            let unadj = t_two_sided_p(t, df_ext);
            inf.resid_studentized_external.push(Some(t));
            inf.dffits.push(Some(t * (h / omh).sqrt()));
            inf.outlier_unadj_p.push(Some(unadj));
            inf.outlier_bonf_p.push(Some((n as f64 * unadj).min(1.0)));
        } else {
            inf.resid_studentized_external.push(None);
            inf.dffits.push(None);
            inf.outlier_unadj_p.push(None);
            inf.outlier_bonf_p.push(None);
        }
    }
    inf.drop_non_finite();
    inf
}

/// The externally studentized residual `tᵢ = eᵢ/√(s²₍ᵢ₎(1 − hᵢ))` of
/// observation `i` (whitened residual `e`, `omh = 1 − hᵢ`), with
/// `s²₍ᵢ₎ = SSR₍ᵢ₎/df_ext` from the leave-one-out SSR `SSR − eᵢ²/(1 − hᵢ)`
/// (refitted by QR where that cancels); `None` without residual df or when
/// the leave-one-out fit is perfect.
fn external_t(
    (xw, yw): (&DMatrix<f64>, &DVector<f64>),
    i: usize,
    (e, omh): (f64, f64),
    ssr: f64,
    df_ext: f64,
) -> Option<f64> {
    let mut ssr_i = if df_ext >= 1.0 {
        ssr - e * e / omh
    } else {
        0.0
    };
    if df_ext >= 1.0 && ssr_i < LOO_CANCELLATION * ssr {
        ssr_i = loo_ssr(xw, yw, i).unwrap_or(0.0);
    }
    // leave-one-out fit perfect (to rounding): tᵢ would be infinite
    let y_norm_i = (yw.norm_squared() - yw[i] * yw[i]).max(0.0).sqrt();
    let s2_i = ssr_i / df_ext;
    (df_ext >= 1.0 && ssr_i.sqrt() > PERFECT_FIT_RTOL * y_norm_i).then(|| e / (s2_i * omh).sqrt())
}

impl Influence {
    /// Data near the limits of f64 can overflow a diagnostic (a studentized
    /// residual of 1e300/1e-160): undefined, so `None`, never an infinity.
    fn drop_non_finite(&mut self) {
        for v in [
            &mut self.resid_studentized_internal,
            &mut self.resid_studentized_external,
            &mut self.cooks_distance,
            &mut self.cooks_pvalue,
            &mut self.dffits,
            &mut self.outlier_unadj_p,
            &mut self.outlier_bonf_p,
        ] {
            for x in v.iter_mut() {
                if x.is_some_and(|x| !x.is_finite()) {
                    *x = None;
                }
            }
        }
    }
}

/// Two-sided tail probability `2·P(T_ν > |t|)` of Student's t.
///
/// Evaluated as `I_{ν/(ν+t²)}(ν/2, ½)` with statrs' regularized incomplete beta, which keeps
/// full relative accuracy for tiny p-values (no `1 − cdf` cancellation).
pub fn t_two_sided_p(t: f64, df: f64) -> f64 {
    // NaN in, NaN out (statrs' incomplete beta panics on a NaN argument);
    // callers turn a NaN statistic into an error or `None`.
    if t.is_nan() || df.is_nan() || df <= 0.0 {
        return f64::NAN;
    }
    if t.is_infinite() {
        return 0.0;
    }
    let x = df / (df + t * t);
    beta_reg(df / 2.0, 0.5, x.clamp(0.0, 1.0))
}

/// Upper tail `P(F_{d1,d2} > f)` of the F distribution.
///
/// Evaluated as `I_{d2/(d2 + d1 f)}(d2/2, d1/2)`; statrs' `FisherSnedecor::sf` forms the
/// argument as `1 − d1 f/(d1 f + d2)`, which loses relative accuracy for large `f`.
pub fn f_sf(f: f64, d1: f64, d2: f64) -> f64 {
    if f.is_nan() || d1.is_nan() || d2.is_nan() || d1 <= 0.0 || d2 <= 0.0 {
        return f64::NAN;
    }
    if f <= 0.0 {
        return 1.0;
    }
    if f.is_infinite() {
        return 0.0;
    }
    beta_reg(d2 / 2.0, d1 / 2.0, (d2 / (d2 + d1 * f)).clamp(0.0, 1.0))
}

/// Upper quantile `t_{1−α/2, ν}` of Student's t for a two-sided interval of level `level`.
///
/// statrs' `inverse_cdf` (AS 64 inverse incomplete beta) is polished by Newton steps on
/// [`t_two_sided_p`] so that the quantile is accurate to a few ulps, as scipy's `t.ppf`.
///
/// # Errors
/// [`OlsError::InvalidDf`] if `df` is not a positive number (NaN, ≤ 0).
/// `level` is the caller's to check (`0 < level < 1`);
/// [`checked_t_quantile_two_sided`] checks both.
///
/// ```
/// use magsonde_est::ols::{OlsError, t_quantile_two_sided};
/// // scipy.stats.t.ppf(0.975, 10) = 2.228138851986274 (scipy 1.x)
/// let t = t_quantile_two_sided(0.95, 10.0)?;
/// assert!((t - 2.228138851986274).abs() < 1e-12);
/// assert_eq!(t_quantile_two_sided(0.95, 0.0), Err(OlsError::InvalidDf { df: 0.0 }));
/// # Ok::<(), OlsError>(())
/// ```
pub fn t_quantile_two_sided(level: f64, df: f64) -> Result<f64, OlsError> {
    t_quantile_any_level(level, df).ok_or(OlsError::InvalidDf { df })
}

/// [`t_quantile_two_sided`], or `None` when `df` is not a positive number or
/// `level` is not strictly between 0 and 1.
///
/// ```
/// use magsonde_est::ols::checked_t_quantile_two_sided;
/// // scipy.stats.t.ppf(0.975, 10) = 2.228138851986274 (scipy 1.x)
/// let t = checked_t_quantile_two_sided(0.95, 10.0).unwrap();
/// assert!((t - 2.228138851986274).abs() < 1e-12);
/// assert_eq!(checked_t_quantile_two_sided(0.95, 0.0), None);
/// assert_eq!(checked_t_quantile_two_sided(1.0, 10.0), None);
/// ```
pub fn checked_t_quantile_two_sided(level: f64, df: f64) -> Option<f64> {
    if !(level > 0.0 && level < 1.0) {
        return None;
    }
    t_quantile_any_level(level, df)
}

/// The quantile for any `level` (±∞ at the ends), `None` only for a bad `df`.
fn t_quantile_any_level(level: f64, df: f64) -> Option<f64> {
    let alpha = 1.0 - level;
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    let mut t = dist.inverse_cdf(1.0 - alpha / 2.0);
    for _ in 0..3 {
        // f(t) = 2·sf(t) − α, f'(t) = −2·pdf(t)
        let g = t_two_sided_p(t, df) - alpha;
        let d = 2.0 * dist.pdf(t);
        if d.is_nan() || d <= 0.0 {
            break;
        }
        let step = g / d;
        t += step;
        if step.abs() <= 4.0 * f64::EPSILON * t.abs() {
            break;
        }
    }
    Some(t)
}

fn intervals(
    params: &[f64],
    bse: &[f64],
    df: f64,
    level: f64,
) -> Result<Vec<(f64, f64)>, OlsError> {
    check_level(level)?;
    let q = t_quantile_two_sided(level, df)?;
    Ok(params
        .iter()
        .zip(bse)
        .map(|(b, s)| (b - q * s, b + q * s))
        .collect())
}

impl LinearFit {
    /// The parameter called `name`, if any.
    pub fn param(&self, name: &str) -> Option<f64> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|j| self.params[j])
    }

    /// β̂ as a vector.
    pub fn params_vector(&self) -> DVector<f64> {
        DVector::from_column_slice(&self.params)
    }

    /// The parameter covariance `s²(X_wᵀX_w)⁻¹` as a matrix.
    pub fn cov_matrix(&self) -> DMatrix<f64> {
        let p = self.k_params;
        DMatrix::from_fn(p, p, |i, j| self.cov_params[i][j])
    }

    /// Parameter confidence intervals at another level (Student's t, `df_resid`).
    ///
    /// # Errors
    /// [`OlsError::InvalidConfig`] unless `0 < level < 1`.
    pub fn conf_int_at(&self, level: f64) -> Result<Vec<(f64, f64)>, OlsError> {
        intervals(&self.params, &self.bse, self.df_resid as f64, level)
    }

    /// Mean and new-observation predictions at design row `x0` (length `p`), at the fit's
    /// confidence level, for a new observation of unit weight.
    ///
    /// ```text
    /// ŷ₀ = x₀ᵀβ̂,  se_mean = √(x₀ᵀ Cov(β̂) x₀),  se_obs = √(se_mean² + s²/w₀)
    /// interval = ŷ₀ ± t_{1−α/2, df_resid} · se
    /// ```
    ///
    /// # Errors
    /// Wrong length or non-finite `x0`.
    pub fn predict(&self, x0: &[f64]) -> Result<Prediction, OlsError> {
        self.predict_with(x0, self.conf_level, 1.0)
    }

    /// As [`LinearFit::predict`] with an explicit level and weight `w0` of the new observation
    /// (its variance is `s²/w0`, statsmodels `get_prediction(weights=w0)`).
    ///
    /// # Errors
    /// Wrong length or non-finite `x0`, level outside (0, 1), non-positive `w0`.
    pub fn predict_with(&self, x0: &[f64], level: f64, w0: f64) -> Result<Prediction, OlsError> {
        check_level(level)?;
        if x0.len() != self.k_params {
            return Err(OlsError::DimensionMismatch {
                what: "x0",
                expected: self.k_params,
                found: x0.len(),
            });
        }
        if let Some((j, &v)) = x0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(OlsError::NonFinite {
                what: "x0",
                obs: 1,
                column: Some(j + 1),
                value: v,
            });
        }
        if !(w0.is_finite() && w0 > 0.0) {
            return Err(OlsError::NonPositiveWeight { obs: 1, value: w0 });
        }
        let p = self.k_params;
        let mean: f64 = (0..p).map(|j| x0[j] * self.params[j]).sum();
        let mut var = 0.0;
        for i in 0..p {
            for j in 0..p {
                var += x0[i] * self.cov_params[i][j] * x0[j];
            }
        }
        let mean_se = var.max(0.0).sqrt();
        let obs_se = (var.max(0.0) + self.scale / w0).sqrt();
        let q = t_quantile_two_sided(level, self.df_resid as f64)?;
        Ok(Prediction {
            mean,
            mean_se,
            mean_lo: mean - q * mean_se,
            mean_hi: mean + q * mean_se,
            obs_se,
            obs_lo: mean - q * obs_se,
            obs_hi: mean + q * obs_se,
            level,
        })
    }

    /// Confidence interval of the mean response at `x0`: `(fit, lo, hi)`.
    ///
    /// # Errors
    /// As [`LinearFit::predict`].
    pub fn predict_mean_ci(&self, x0: &[f64]) -> Result<(f64, f64, f64), OlsError> {
        let p = self.predict(x0)?;
        Ok((p.mean, p.mean_lo, p.mean_hi))
    }

    /// Prediction interval of a new (unit-weight) observation at `x0`: `(fit, lo, hi)`.
    ///
    /// # Errors
    /// As [`LinearFit::predict`].
    pub fn predict_obs_pi(&self, x0: &[f64]) -> Result<(f64, f64, f64), OlsError> {
        let p = self.predict(x0)?;
        Ok((p.mean, p.obs_lo, p.obs_hi))
    }
}
