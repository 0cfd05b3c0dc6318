//! Calibration models over a set of reduced records (ARL-MR-524 §2–4).
//!
//! Each record is one run at a fixed angle θm between the spin axis and the
//! field, reduced to an *average* output (the level over whole spin cycles) and
//! an *amplitude* (the report's (max − min)/2, or any other amplitude
//! reduction). The models relate them to the sensor's bias and scale factors.
//!
//! # Models
//!
//! With the sensor at angle θ₂ to the spin axis, Eq 5 of the report gives
//!
//! ```text
//! output(t) = b + Sf₁ |M| cos θ₂ cos θm + Sf₂ |M| sin θ₂ sin θm sin θs(t)
//! average   = b + Sf₁ |M| cos θ₂ · cos θm
//! amplitude =     Sf₂ |M| sin θ₂ · |sin θm|
//! ```
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | b | bias | output units (bits) |
//! | Sf, Sf₁, Sf₂ | scale factor (common, axial, transverse) | output units per field unit |
//! | \|M\| | field magnitude | field units |
//! | θm | angle between spin axis and field | degrees in the tables |
//! | θ₂ | mount angle of the sensor from the spin axis | degrees |
//! | s_avg, c_avg | slope and intercept of the average line vs cos θm | |
//! | s_amp, c_amp | slope and intercept of the amplitude line vs \|sin θm\| | |
//!
//! - **Orthogonal sensor** (Eq 3, θ₂ = 90°): the average carries no signal, so
//!   `b̂ = mean(average)` with standard error `s/√n`, and
//!   `Sf = s_amp / |M|` from the amplitude line.
//! - **Inclined sensor** (Eq 4/5): `b̂ = c_avg`,
//!   `Sf_avg = s_avg / (|M| cos θ₂)` (Eq 5's Sf₁) and
//!   `Sf_amp = s_amp / (|M| sin θ₂)` (Eq 5's Sf₂). Eq 4 says they are equal;
//!   [`RatioTest`] tests that.
//! - **Eq 4, common scale factor** ([`CommonScaleFit`]): one Sf for both lines,
//!   fitted jointly by weighted least squares on the stacked rows
//!   `average_i = b + Sf·(|M| cos θ₂ cos θm_i)` and
//!   `amplitude_j = c + Sf·(|M| sin θ₂ |sin θm_j|)`, each block weighted by the
//!   inverse of its own line's residual variance (two-step feasible GLS).
//! - **Joint fit of (b, Sf, θ₂)** ([`JointMountFit`]): the same stacked rows
//!   with θ₂ unknown and the amplitude line through the origin, as the physics
//!   says. The model is nonlinear in (Sf, θ₂) but linear in
//!   `p = Sf cos θ₂`, `q = Sf sin θ₂`:
//!   `average_i = b + p·|M| cos θm_i`, `amplitude_j = q·|M| |sin θm_j|`.
//!   The weighted least-squares solution in (b, p, q) is therefore the global
//!   minimum of the nonlinear problem, with `Sf = √(p² + q²)` and
//!   `θ₂ = atan2(q, p)`; their covariance follows by the delta method
//!   (exactly the Gauss–Newton covariance at the optimum).
//!
//! # Delta-method standard errors
//!
//! For `g(β)` with gradient `∇g`, `Var ĝ ≈ ∇gᵀ Cov(β̂) ∇g`. The scale factors
//! are linear in one slope, so `se(Sf_avg) = se(s_avg)/(|M| |cos θ₂|)` and
//! `se(Sf_amp) = se(s_amp)/(|M| sin θ₂)`; their intervals use Student's t with
//! the line's residual degrees of freedom.
//!
//! # The ratio
//!
//! `R = Sf_amp / |Sf_avg| = (s_amp / |s_avg|)·cot θ₂`. The amplitude carries no
//! sign, so the ratio compares magnitudes (data set 4 of the report has a
//! negative Sf_avg: its sensor's polarity is reversed). The two lines are fitted to
//! different responses and are treated as independent, so
//!
//! ```text
//! Var R ≈ R² ( Var s_amp / s_amp² + Var s_avg / s_avg² ) = u₁ + u₂
//! ν     = (u₁ + u₂)² / (u₁²/ν_amp + u₂²/ν_avg)          (Welch–Satterthwaite)
//! t     = (R − 1) / se(R),   p = 2 P(T_ν > |t|)
//! ```
//!
//! The delta-method interval is `R ± t_{1−α/2,ν} se(R)`. Because a ratio's
//! sampling distribution is skewed when the denominator is noisy, Fieller's
//! interval is also given: the set of ρ with
//! `(s_amp − ρ' s_avg)² ≤ t² (Var s_amp + ρ'² Var s_avg)`, ρ' = ρ·tan θ₂; it is
//! bounded only when `s_avg² > t² Var s_avg`, i.e. the average slope is
//! significantly non-zero.
//!
//! # References
//!
//! - A. A. Thompson (2002), *A Procedure for Calibrating Magnetic Sensors*,
//!   ARL-MR-524, U.S. Army Research Laboratory (Eq 3–5, §4).
//! - T. E. Harkins, D. J. Hepner (2000), *MAGSONDE: A Device for Making Angular
//!   Measurements on Spinning Projectiles via Magnetic Sensors*, ARL-TR-2310.
//! - E. C. Fieller (1954), "Some problems in interval estimation", *J. R. Stat.
//!   Soc. B* 16, 175–185.
//! - F. E. Satterthwaite (1946), "An approximate distribution of estimates of
//!   variance components", *Biometrics Bulletin* 2, 110–114.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use thiserror::Error;

use crate::ols::{self, ExactFit, FitConfig, LinearFit, OlsError};
use crate::outliers::{self, AfterFit, OutlierError, OutlierPolicy, PolicyOutcome, RobustOptions};

/// One reduced record: the angle, the average output and the amplitude.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CalRecord {
    /// Angle θm between the spin axis and the field (degrees, any real value).
    pub angle_deg: f64,
    /// Average output over whole spin cycles (output units).
    pub average: f64,
    /// Amplitude of the spin-synchronous component (output units, ≥ 0).
    pub amplitude: f64,
}

impl CalRecord {
    /// The record at θm = `angle_deg` from its reduction: the reduced level
    /// as the average, the reduced amplitude as the amplitude.
    pub fn from_reduction(angle_deg: f64, r: &crate::reduce::RecordReduction) -> Self {
        CalRecord {
            angle_deg,
            average: r.average.value,
            amplitude: r.amplitude.value,
        }
    }
}

/// Which of the report's sensors is being calibrated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SensorGeometry {
    /// Sensor orthogonal to the spin axis (θ₂ = 90°, Eq 3).
    Orthogonal,
    /// Sensor at `mount_deg` from the spin axis (Eq 4/5), 0 < θ₂ < 90° or
    /// 90° < θ₂ < 180°.
    Inclined {
        /// Nominal mount angle θ₂ (degrees).
        mount_deg: f64,
    },
}

/// Options of [`calibrate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationConfig {
    /// Field magnitude |M| (field units, > 0).
    pub field: f64,
    /// The sensor geometry.
    pub geometry: SensorGeometry,
    /// Least-squares options (confidence level, conditioning threshold).
    pub fit: FitConfig,
    /// Outlier policy for the average line (inclined sensor) or for the
    /// intercept-only fit of the averages that gives the bias (orthogonal
    /// sensor).
    pub average_outliers: OutlierPolicy,
    /// Outlier policy for the amplitude line.
    pub amplitude_outliers: OutlierPolicy,
}

/// Why a calibration could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CalibError {
    /// An input value is invalid.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// Too few records for the model.
    #[error("{found} records are too few for this model (need at least {needed})")]
    TooFewRecords {
        /// Records given (after removals).
        found: usize,
        /// Records needed.
        needed: usize,
    },
    /// A line fit failed. (The inner error is part of the message, not a
    /// `source()`, so that an error chain prints it once.)
    #[error("{line} fit: {error}")]
    Fit {
        /// Which fit.
        line: &'static str,
        /// The least-squares error.
        error: OlsError,
    },
    /// An outlier policy failed.
    #[error("{line} fit: {error}")]
    Outliers {
        /// Which fit.
        line: &'static str,
        /// The outlier-policy error.
        error: OutlierError,
    },
    /// A quantity is undefined for these data (e.g. a zero slope in a ratio).
    #[error("{0}")]
    Undefined(String),
}

/// A derived estimate with its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Point estimate.
    pub value: f64,
    /// Standard error (delta method where derived).
    pub std_error: f64,
    /// Lower end of the confidence interval.
    pub ci_low: f64,
    /// Upper end of the confidence interval.
    pub ci_high: f64,
    /// Degrees of freedom of the t reference distribution.
    pub df: f64,
}

impl Estimate {
    /// `value ± t_{1−α/2, df}·std_error`.
    ///
    /// # Errors
    /// [`CalibError::Undefined`] if `df` is not a positive number.
    fn from_t(value: f64, std_error: f64, df: f64, level: f64) -> Result<Self, CalibError> {
        // A zero standard error (an exact fit) gives the degenerate interval
        // [value, value] whatever the quantile.
        let q = if std_error == 0.0 {
            0.0
        } else {
            t_quantile(level, df)?
        };
        Ok(Estimate {
            value,
            std_error,
            ci_low: value - q * std_error,
            ci_high: value + q * std_error,
            df,
        })
    }
}

/// [`ols::t_quantile_two_sided`], its error as [`CalibError::Undefined`].
fn t_quantile(level: f64, df: f64) -> Result<f64, CalibError> {
    ols::t_quantile_two_sided(level, df).map_err(|e| CalibError::Undefined(e.to_string()))
}

/// Which line of a calibration: the average output against cos θm (Eq 6), or the
/// peak-to-peak/2 amplitude against |sin θm| (Eq 7). Serialized as `average` and
/// `amplitude`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LineRole {
    /// Average output against cos θm.
    Average,
    /// Amplitude against |sin θm|.
    Amplitude,
}

impl LineRole {
    /// The role's name: `average` or `amplitude`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            LineRole::Average => "average",
            LineRole::Amplitude => "amplitude",
        }
    }
}

impl std::fmt::Display for LineRole {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One fitted calibration line and its audit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalLine {
    /// Which line.
    pub role: LineRole,
    /// Name of the regressor, e.g. `cos(theta_m)`.
    pub x_name: &'static str,
    /// Regressor values for every record (in input order).
    pub x: Vec<f64>,
    /// Response values for every record (in input order).
    pub y: Vec<f64>,
    /// The outlier policy's audit: what was removed or downweighted, and the
    /// fits before and after.
    pub outcome: PolicyOutcome,
    /// Final intercept.
    pub intercept: Estimate,
    /// Final slope.
    pub slope: Estimate,
    /// Final residual variance (scale) of the line, for weighting joint fits.
    pub scale: f64,
    /// 0-based indices of the records the final line uses with non-zero weight.
    pub kept: Vec<usize>,
}

/// Fieller's confidence set for a ratio ρ = μ_a/μ_v of two estimates.
///
/// The set is `{ρ : (s_a − ρ s_v)² ≤ q² (v_a + ρ² v_v)}`, the values of ρ not
/// rejected by the t test of `s_a − ρ s_v = 0`, i.e. the solutions of
///
/// ```text
/// A ρ² + B ρ + C ≤ 0,   A = s_v² − q² v_v,   B = −2 s_a s_v,   C = s_a² − q² v_a,
/// D = B² − 4AC = 4 q² (s_v² v_a + s_a² v_v − q² v_a v_v)
/// ```
///
/// | symbol | meaning |
/// |---|---|
/// | s_a, v_a | amplitude slope and its variance |
/// | s_v, v_v | \|average slope\| and its variance |
/// | q | t quantile `t_{1−α/2, ν}` |
///
/// Three forms follow from the signs of A and D (A > 0 implies D > 0):
/// - A > 0 (the denominator is significantly non-zero): a bounded interval;
/// - A < 0, D > 0: the whole line except an open interval, two rays;
/// - A ≤ 0, D ≤ 0: the whole real line (the data say nothing about ρ).
///
/// A bounded interval whose ends overflow `f64` is reported as the whole
/// line, a superset, so that no form ever holds a non-finite number.
///
/// # References
/// - E. C. Fieller (1954), "Some problems in interval estimation", *J. R.
///   Stat. Soc. B* 16(2), 175–185.
/// - J. Franz (2007), "Ratios: A short guide to confidence limits and proper
///   use", arXiv:0710.2024.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FiellerSet {
    /// `[low, high]`.
    Bounded {
        /// Lower limit.
        low: f64,
        /// Upper limit.
        high: f64,
    },
    /// `(−∞, low] ∪ [high, ∞)`: every value except the open interval (low, high).
    Complement {
        /// Upper limit of the lower ray.
        low: f64,
        /// Lower limit of the upper ray.
        high: f64,
    },
    /// Every real value.
    WholeLine,
}

impl FiellerSet {
    /// The limits of a bounded interval, `None` for the unbounded forms.
    pub fn bounded(&self) -> Option<(f64, f64)> {
        match *self {
            FiellerSet::Bounded { low, high } => Some((low, high)),
            _ => None,
        }
    }

    /// Fieller's set for the ratio `k·s_a/s_v` (see the type's documentation),
    /// `k` a known non-zero constant.
    pub fn for_ratio(s_a: f64, v_a: f64, s_v: f64, v_v: f64, q: f64, k: f64) -> FiellerSet {
        let a = s_v * s_v - q * q * v_v;
        let b = -2.0 * s_a * s_v;
        let c = s_a * s_a - q * q * v_a;
        let disc = b * b - 4.0 * a * c;
        if a == 0.0 || disc.is_nan() || disc <= 0.0 {
            return FiellerSet::WholeLine;
        }
        let root = disc.sqrt();
        let (r1, r2) = ((-b - root) / (2.0 * a) * k, (-b + root) / (2.0 * a) * k);
        let (low, high) = (r1.min(r2), r1.max(r2));
        if !(low.is_finite() && high.is_finite()) {
            return FiellerSet::WholeLine;
        }
        if a > 0.0 {
            FiellerSet::Bounded { low, high }
        } else {
            FiellerSet::Complement { low, high }
        }
    }
}

/// The Eq 4 vs Eq 5 comparison: amplitude-based over average-based Sf.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatioTest {
    /// `R = Sf_amp / |Sf_avg|` with its delta-method standard error and t interval
    /// (Welch–Satterthwaite degrees of freedom).
    pub ratio: Estimate,
    /// Fieller's confidence set of R (see [`FiellerSet`]): a bounded interval
    /// when the average slope is significantly non-zero, else unbounded.
    pub fieller: FiellerSet,
    /// t statistic of H₀: R = 1. When se(R) = 0 (both lines exact, under
    /// [`ExactFit::ZeroVariance`]) the statistic is undefined and set to 0.
    pub t_stat: f64,
    /// Two-sided p-value of H₀: R = 1 (1 when se(R) = 0, see `t_stat`).
    pub p_value: f64,
}

/// Eq 4: one scale factor for both lines (joint weighted fit).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CommonScaleFit {
    /// Bias b (intercept of the average rows).
    pub bias: Estimate,
    /// Intercept c of the amplitude rows.
    pub amplitude_intercept: Estimate,
    /// Common scale factor Sf.
    pub scale_factor: Estimate,
    /// The stacked weighted least-squares fit.
    pub fit: LinearFit,
}

/// Joint fit of (b, Sf, θ₂) to both lines.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointMountFit {
    /// Bias b.
    pub bias: Estimate,
    /// Scale factor Sf = √(p² + q²).
    pub scale_factor: Estimate,
    /// Mount angle θ₂ = atan2(q, p), in degrees.
    pub mount_deg: Estimate,
    /// Covariance of (b, Sf, θ₂ in radians).
    pub cov: [[f64; 3]; 3],
    /// The stacked weighted least-squares fit in (b, p, q).
    pub fit: LinearFit,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// The configuration used.
    pub config: CalibrationConfig,
    /// Bias b.
    pub bias: Estimate,
    /// The average line vs cos θm (inclined sensor only).
    pub average_line: Option<CalLine>,
    /// The amplitude line vs |sin θm|.
    pub amplitude_line: CalLine,
    /// The intercept-only fit of the averages that gives the bias of an
    /// orthogonal sensor, with its outlier audit (orthogonal sensor only).
    pub bias_fit: Option<PolicyOutcome>,
    /// Average-based scale factor Sf_avg = s_avg/(|M| cos θ₂) (inclined only).
    pub sf_average: Option<Estimate>,
    /// Amplitude-based scale factor Sf_amp = s_amp/(|M| sin θ₂).
    pub sf_amplitude: Estimate,
    /// Ratio test of Sf_amp / Sf_avg (inclined only).
    pub ratio: Option<RatioTest>,
    /// Eq 4 joint fit with one common Sf (inclined only; also `None` under
    /// [`ExactFit::ZeroVariance`] when its weights are undefined).
    pub common_scale: Option<CommonScaleFit>,
    /// Joint fit of (b, Sf, θ₂) (inclined only; `None` as `common_scale`).
    pub joint_mount: Option<JointMountFit>,
}

impl Calibration {
    /// The lines (`"average"`, `"amplitude"`, `"bias"`) whose robust IRLS stopped at its
    /// iteration limit without converging ([`calibrate_with`] with
    /// [`outliers::OnMaxIter::ReturnUnconverged`]); empty otherwise.
    pub fn robust_unconverged(&self) -> Vec<&'static str> {
        let unconverged =
            |o: &PolicyOutcome| matches!(&o.after, AfterFit::Robust(f) if !f.converged);
        let mut out = Vec::new();
        if let Some(l) = &self.average_line
            && unconverged(&l.outcome)
        {
            out.push(l.role.name());
        }
        if unconverged(&self.amplitude_line.outcome) {
            out.push(self.amplitude_line.role.name());
        }
        if let Some(b) = &self.bias_fit
            && unconverged(b)
        {
            out.push("bias");
        }
        out
    }
}

fn check_records(records: &[CalRecord]) -> Result<(), CalibError> {
    for (i, r) in records.iter().enumerate() {
        for (what, v) in [
            ("angle_deg", r.angle_deg),
            ("average", r.average),
            ("amplitude", r.amplitude),
        ] {
            if !v.is_finite() {
                return Err(CalibError::InvalidInput(format!(
                    "{what} of observation {} is {v}; expected a finite number",
                    i + 1
                )));
            }
        }
        if r.amplitude < 0.0 {
            return Err(CalibError::InvalidInput(format!(
                "amplitude of observation {} is {}; an amplitude is never negative",
                i + 1,
                r.amplitude
            )));
        }
    }
    Ok(())
}

fn check_config(cfg: &CalibrationConfig) -> Result<(), CalibError> {
    if !(cfg.field.is_finite() && cfg.field > 0.0) {
        return Err(CalibError::InvalidInput(format!(
            "field magnitude is {}; expected a finite number > 0",
            cfg.field
        )));
    }
    if let SensorGeometry::Inclined { mount_deg } = cfg.geometry {
        let c = mount_deg.to_radians().cos();
        let s = mount_deg.to_radians().sin();
        if !mount_deg.is_finite() || c.abs() < 1e-6 || s.abs() < 1e-6 {
            return Err(CalibError::InvalidInput(format!(
                "mount angle is {mount_deg}°; an inclined sensor needs a finite angle \
                 with non-zero sine and cosine (use the orthogonal model for 90°)"
            )));
        }
    }
    cfg.fit.validate().map_err(|error| CalibError::Fit {
        line: "config",
        error,
    })
}

/// Fit one line under an outlier policy and extract its final estimates.
fn fit_cal_line(
    role: LineRole,
    x_name: &'static str,
    x: Vec<f64>,
    y: Vec<f64>,
    policy: &OutlierPolicy,
    cfg: &FitConfig,
    robust: &RobustOptions,
) -> Result<CalLine, CalibError> {
    let outcome =
        outliers::apply_policy_line_with(&x, &y, policy, cfg, robust).map_err(|error| {
            CalibError::Outliers {
                line: role.name(),
                error,
            }
        })?;
    let level = cfg.conf_level;
    // Linear fits (none, manual, Bonferroni) carry t intervals with the
    // residual degrees of freedom; robust fits carry statsmodels RLM's
    // normal-theory intervals, and their residual variance is the squared
    // robust scale.
    let (params, bse, conf_int, df, scale) = match &outcome.after {
        AfterFit::Linear(f) => (&f.params, &f.bse, &f.conf_int, f.df_resid, f.scale),
        AfterFit::Robust(f) => (
            &f.params,
            &f.bse,
            &f.conf_int,
            f.df_resid,
            f.scale * f.scale,
        ),
    };
    let est = |j: usize| Estimate {
        value: params[j],
        std_error: bse[j],
        ci_low: conf_int[j].0,
        ci_high: conf_int[j].1,
        df: df as f64,
    };
    let (intercept, slope) = (est(0), est(1));
    debug_assert!((outcome.before.conf_level - level).abs() < 1e-15);
    let kept = outcome
        .weights
        .iter()
        .enumerate()
        .filter(|(_, w)| **w > 0.0)
        .map(|(i, _)| i)
        .collect();
    Ok(CalLine {
        role,
        x_name,
        intercept,
        slope,
        scale,
        kept,
        x,
        y,
        outcome,
    })
}

/// Calibrate a sensor from reduced records.
///
/// # Errors
/// [`CalibError`] for invalid input, too few records, and any failed fit.
pub fn calibrate(
    records: &[CalRecord],
    cfg: &CalibrationConfig,
) -> Result<Calibration, CalibError> {
    calibrate_with(records, cfg, &RobustOptions::default())
}

/// [`calibrate`] with the robust-IRLS controls of the Huber and Tukey policies (iteration
/// limit, tolerance, and whether reaching the limit is an error or returns the last iterate
/// with `converged = false`; [`Calibration::robust_unconverged`] lists the lines).
///
/// # Errors
/// As [`calibrate`].
pub fn calibrate_with(
    records: &[CalRecord],
    cfg: &CalibrationConfig,
    robust: &RobustOptions,
) -> Result<Calibration, CalibError> {
    let cal = calibrate_unchecked(records, cfg, robust)?;
    // Finite data can still overflow a derived estimate (a huge slope over a
    // tiny field): an error, never an infinity in a result.
    let mut estimates = vec![("bias", &cal.bias), ("sf_amplitude", &cal.sf_amplitude)];
    if let Some(e) = &cal.sf_average {
        estimates.push(("sf_average", e));
    }
    if let Some(r) = &cal.ratio {
        estimates.push(("ratio", &r.ratio));
    }
    if let Some(c) = &cal.common_scale {
        estimates.extend([("common Sf", &c.scale_factor), ("common-Sf bias", &c.bias)]);
    }
    if let Some(j) = &cal.joint_mount {
        estimates.extend([
            ("joint Sf", &j.scale_factor),
            ("joint mount angle", &j.mount_deg),
        ]);
    }
    for (name, e) in estimates {
        let values = [e.value, e.std_error, e.ci_low, e.ci_high];
        if values.iter().any(|v| !v.is_finite()) {
            return Err(CalibError::Undefined(format!(
                "the {name} estimate overflows (value {}, std error {}); expected data and a field \
                 magnitude of ordinary size",
                e.value, e.std_error
            )));
        }
    }
    Ok(cal)
}

fn calibrate_unchecked(
    records: &[CalRecord],
    cfg: &CalibrationConfig,
    robust: &RobustOptions,
) -> Result<Calibration, CalibError> {
    check_records(records)?;
    check_config(cfg)?;
    let abs_sin: Vec<f64> = records
        .iter()
        .map(|r| r.angle_deg.to_radians().sin().abs())
        .collect();
    let cos: Vec<f64> = records
        .iter()
        .map(|r| r.angle_deg.to_radians().cos())
        .collect();
    let average: Vec<f64> = records.iter().map(|r| r.average).collect();
    let amplitude: Vec<f64> = records.iter().map(|r| r.amplitude).collect();

    let amplitude_line = fit_cal_line(
        LineRole::Amplitude,
        "|sin(theta_m)|",
        abs_sin,
        amplitude,
        &cfg.amplitude_outliers,
        &cfg.fit,
        robust,
    )?;

    match cfg.geometry {
        SensorGeometry::Orthogonal => {
            let (bias, bias_fit) = bias_mean(&average, &cfg.average_outliers, &cfg.fit, robust)?;
            let sl = amplitude_line.slope;
            let sf_amplitude = scaled(sl, 1.0 / cfg.field);
            Ok(Calibration {
                config: cfg.clone(),
                bias,
                average_line: None,
                amplitude_line,
                bias_fit: Some(bias_fit),
                sf_average: None,
                sf_amplitude,
                ratio: None,
                common_scale: None,
                joint_mount: None,
            })
        }
        SensorGeometry::Inclined { mount_deg } => {
            let average_line = fit_cal_line(
                LineRole::Average,
                "cos(theta_m)",
                cos,
                average,
                &cfg.average_outliers,
                &cfg.fit,
                robust,
            )?;
            calibrate_inclined(cfg, mount_deg.to_radians(), average_line, amplitude_line)
        }
    }
}

/// The inclined sensor's calibration from its two fitted lines at mount angle
/// `th2` (radians): bias = the average line's intercept, `Sf_avg = s_avg/(|M| cos θ₂)`,
/// `Sf_amp = s_amp/(|M| sin θ₂)`, the ratio test, and the common-Sf and joint fits.
///
/// # Errors
/// The ratio test, or a joint fit (one whose weights are undefined under
/// [`ExactFit::ZeroVariance`] is left out instead).
fn calibrate_inclined(
    cfg: &CalibrationConfig,
    th2: f64,
    average_line: CalLine,
    amplitude_line: CalLine,
) -> Result<Calibration, CalibError> {
    let level = cfg.fit.conf_level;
    let m = cfg.field;
    let bias = average_line.intercept;
    let sf_average = scaled(average_line.slope, 1.0 / (m * th2.cos()));
    let sf_amplitude = scaled(amplitude_line.slope, 1.0 / (m * th2.sin()));
    let ratio = ratio_test(&average_line, &amplitude_line, th2, level)?;
    let ex = cfg.fit.exact_fit;
    let common_scale = optional(
        common_scale_fit(&average_line, &amplitude_line, m, th2, &cfg.fit),
        ex,
    )?;
    let joint_mount = optional(
        joint_mount_fit(&average_line, &amplitude_line, m, &cfg.fit),
        ex,
    )?;
    Ok(Calibration {
        config: cfg.clone(),
        bias,
        average_line: Some(average_line),
        amplitude_line,
        bias_fit: None,
        sf_average: Some(sf_average),
        sf_amplitude,
        ratio: Some(ratio),
        common_scale,
        joint_mount,
    })
}

/// Under ExactFit::ZeroVariance a joint fit whose weights are
/// undefined (an exact line next to a noisy one, or two exact lines
/// the joint model does not fit exactly) is left out rather than
/// failing the whole calibration.
fn optional<T>(r: Result<T, CalibError>, ex: ExactFit) -> Result<Option<T>, CalibError> {
    match r {
        Err(CalibError::Undefined(_)) if ex == ExactFit::ZeroVariance => Ok(None),
        r => r.map(Some),
    }
}

/// Multiply an estimate (and its interval) by a constant.
fn scaled(e: Estimate, k: f64) -> Estimate {
    let (lo, hi) = (e.ci_low * k, e.ci_high * k);
    Estimate {
        value: e.value * k,
        std_error: e.std_error * k.abs(),
        ci_low: lo.min(hi),
        ci_high: lo.max(hi),
        df: e.df,
    }
}

/// The bias of an orthogonal sensor: the mean of the averages, fitted as the
/// intercept-only model `average_i = b + ε_i` so that every outlier policy
/// applies to it. With no outliers removed this is the sample mean, with
/// standard error `s/√n` and a t interval on n − 1 degrees of freedom.
fn bias_mean(
    average: &[f64],
    policy: &OutlierPolicy,
    cfg: &FitConfig,
    robust: &RobustOptions,
) -> Result<(Estimate, PolicyOutcome), CalibError> {
    let n = average.len();
    let x = DMatrix::from_element(n, 1, 1.0);
    let y = DVector::from_column_slice(average);
    let outcome =
        outliers::apply_policy_with(&x, &y, &["bias"], policy, cfg, robust).map_err(|error| {
            CalibError::Outliers {
                line: "bias",
                error,
            }
        })?;
    let (params, bse, conf_int, df) = match &outcome.after {
        AfterFit::Linear(f) => (&f.params, &f.bse, &f.conf_int, f.df_resid),
        AfterFit::Robust(f) => (&f.params, &f.bse, &f.conf_int, f.df_resid),
    };
    let est = Estimate {
        value: params[0],
        std_error: bse[0],
        ci_low: conf_int[0].0,
        ci_high: conf_int[0].1,
        df: df as f64,
    };
    Ok((est, outcome))
}

/// The delta-method scale-factor ratio of [`RatioTest::ratio`], from the two
/// slopes alone:
///
/// ```text
/// R  = s_amp / |s_avg| · k,          k = |cos θ₂| / sin θ₂
/// u₁ = k² · se(s_amp)² / s_avg²,      u₂ = k² · s_amp² · se(s_avg)² / s_avg⁴
/// se(R) = √(u₁ + u₂),   ν = (u₁ + u₂)² / (u₁²/ν_amp + u₂²/ν_avg)   (Welch–Satterthwaite)
/// ```
///
/// Legend: `s_avg`, `s_amp` the slopes of the average and amplitude lines,
/// `se(·)` their standard errors, `ν_avg`, `ν_amp` their residual degrees of
/// freedom, θ₂ the mount angle. k is cot θ₂ for 0° < θ₂ < 90° and keeps
/// R = Sf_amp/|Sf_avg| (with Sf_avg = s_avg/(|M| cos θ₂) and Sf_amp =
/// s_amp/(|M| sin θ₂)) for a mount angle in any quadrant. When u₁ = u₂ = 0 (both lines exact) ν is
/// min(ν_amp, ν_avg). Each slope is `(value, std_error, df)`.
///
/// Returns `(R, se(R), ν)` without checking them for finiteness (the caller
/// decides what an overflow means), or `None` when `s_avg = 0`, where R is
/// undefined.
///
/// # Example
/// Hand-computed: s_avg = −2 ± 0.1 (ν 10), s_amp = 1 ± 0.2 (ν 8), θ₂ = 45°,
/// so R = 0.5, u₁ = 0.01, u₂ = 0.000625.
/// ```
/// use magsonde_est::calib::ratio_delta;
/// let (r, se, nu) = ratio_delta((-2.0, 0.1, 10.0), (1.0, 0.2, 8.0), 45f64.to_radians()).unwrap();
/// let (u1, u2): (f64, f64) = (0.01, 0.000625);
/// assert!((r - 0.5).abs() < 1e-15);
/// assert!((se - (u1 + u2).sqrt()).abs() < 1e-15);
/// let nu_expected = (u1 + u2) * (u1 + u2) / (u1 * u1 / 8.0 + u2 * u2 / 10.0);
/// assert!((nu / nu_expected - 1.0).abs() < 1e-13);
/// assert_eq!(ratio_delta((0.0, 0.1, 10.0), (1.0, 0.2, 8.0), 1.0), None);
/// ```
///
/// # References
/// - A. A. Thompson, *A Procedure for Calibrating Magnetic Sensors*,
///   ARL-MR-524, 2002 (Eq 4 vs Eq 5).
/// - F. E. Satterthwaite, "An approximate distribution of estimates of
///   variance components", *Biometrics Bulletin* 2, 110–114, 1946.
pub fn ratio_delta(
    avg: (f64, f64, f64),
    amp: (f64, f64, f64),
    th2: f64,
) -> Option<(f64, f64, f64)> {
    // The amplitude carries no sign, so the ratio compares magnitudes: a
    // sensor of reversed polarity has Sf_avg < 0 and Sf_amp > 0.
    let (sv, va, nu_v) = (avg.0.abs(), avg.1.powi(2), avg.2);
    let (sa, vaa, nu_a) = (amp.0, amp.1.powi(2), amp.2);
    if sv == 0.0 {
        return None;
    }
    // R = Sf_amp/|Sf_avg| = (s_amp/|s_avg|)·|cos θ₂|/sin θ₂ (Sf_avg = s_avg/(|M| cos θ₂),
    // Sf_amp = s_amp/(|M| sin θ₂)); cot θ₂ only where cos θ₂ > 0.
    let k = th2.cos().abs() / th2.sin();
    let r = sa / sv * k;
    // ∂R/∂s_amp = k/s_avg, ∂R/∂s_avg = −k s_amp/s_avg²
    let u1 = k * k * vaa / (sv * sv);
    let u2 = k * k * sa * sa * va / sv.powi(4);
    let se = (u1 + u2).sqrt();
    let denom = u1 * u1 / nu_a + u2 * u2 / nu_v;
    let nu = if denom > 0.0 {
        (u1 + u2).powi(2) / denom
    } else {
        nu_a.min(nu_v)
    };
    Some((r, se, nu))
}

fn ratio_test(avg: &CalLine, amp: &CalLine, th2: f64, level: f64) -> Result<RatioTest, CalibError> {
    let slope = |l: &CalLine| (l.slope.value, l.slope.std_error, l.slope.df);
    let (r, se, nu) = ratio_delta(slope(avg), slope(amp), th2).ok_or_else(|| {
        CalibError::Undefined(
            "the average slope is exactly zero: the scale-factor ratio is undefined".into(),
        )
    })?;
    let (sv, va) = (avg.slope.value.abs(), avg.slope.std_error.powi(2));
    let (sa, vaa) = (amp.slope.value, amp.slope.std_error.powi(2));
    // R = Sf_amp/|Sf_avg| = (s_amp/|s_avg|)·|cos θ₂|/sin θ₂ (Sf_avg = s_avg/(|M| cos θ₂),
    // Sf_amp = s_amp/(|M| sin θ₂)); cot θ₂ only where cos θ₂ > 0.
    let k = th2.cos().abs() / th2.sin();
    if !(r.is_finite() && se.is_finite() && nu.is_finite() && nu > 0.0) {
        return Err(CalibError::Undefined(format!(
            "the scale-factor ratio overflows (R = {r}, std error {se}, df {nu}); expected slopes \
             of ordinary magnitude"
        )));
    }
    let ratio = Estimate::from_t(r, se, nu, level)?;
    let (t_stat, p_value) = if se > 0.0 {
        let t = (r - 1.0) / se;
        (t, ols::t_two_sided_p(t, nu))
    } else {
        (0.0, 1.0)
    };
    // Fieller on ρ' = s_amp/s_avg, then scale by cot θ₂.
    let q = t_quantile(level, nu)?;
    let fieller = FiellerSet::for_ratio(sa, vaa, sv, va, q, k);
    Ok(RatioTest {
        ratio,
        fieller,
        t_stat,
        p_value,
    })
}

/// Stack the kept rows of the two lines into one weighted design.
///
/// `avg_row(x)` and `amp_row(x)` give the design row for a regressor value;
/// each block is weighted by the inverse of its own line's residual variance.
fn stacked_fit(
    avg: &CalLine,
    amp: &CalLine,
    avg_row: impl Fn(f64) -> Vec<f64>,
    amp_row: impl Fn(f64) -> Vec<f64>,
    names: &[&str],
    cfg: &FitConfig,
) -> Result<LinearFit, CalibError> {
    let p = names.len();
    let mut rows: Vec<f64> = Vec::new();
    let mut y = Vec::new();
    let mut w = Vec::new();
    // Under ExactFit::ZeroVariance two exact lines are stacked with equal
    // weights: if the stacked model is exact too, its solution is the same for
    // every positive weighting, so the weights do not matter.
    let both_exact =
        cfg.exact_fit == ExactFit::ZeroVariance && avg.scale == 0.0 && amp.scale == 0.0;
    for (line, row) in [(avg, &avg_row as &dyn Fn(f64) -> Vec<f64>), (amp, &amp_row)] {
        if (line.scale.is_nan() || line.scale <= 0.0) && !both_exact {
            return Err(CalibError::Undefined(format!(
                "the {} line has zero residual variance; the joint fit cannot weight it",
                line.role
            )));
        }
        for &i in &line.kept {
            rows.extend(row(line.x[i]));
            y.push(line.y[i]);
            w.push(if both_exact { 1.0 } else { 1.0 / line.scale });
        }
    }
    let n = y.len();
    let x = DMatrix::from_row_slice(n, p, &rows);
    let fit = ols::fit_wls(&x, &DVector::from_vec(y), &DVector::from_vec(w), names, cfg).map_err(
        |error| CalibError::Fit {
            line: "joint",
            error,
        },
    )?;
    if both_exact && !fit.exact {
        return Err(CalibError::Undefined(
            "both lines are exact but the joint model does not fit them exactly; \
             the weights of the joint fit are undefined"
                .into(),
        ));
    }
    Ok(fit)
}

fn common_scale_fit(
    avg: &CalLine,
    amp: &CalLine,
    m: f64,
    th2: f64,
    cfg: &FitConfig,
) -> Result<CommonScaleFit, CalibError> {
    let (ca, sa) = (m * th2.cos(), m * th2.sin());
    let fit = stacked_fit(
        avg,
        amp,
        |x| vec![1.0, 0.0, ca * x],
        |x| vec![0.0, 1.0, sa * x],
        &["bias", "amplitude_intercept", "scale_factor"],
        cfg,
    )?;
    let df = fit.df_resid as f64;
    let est = |j: usize| Estimate {
        value: fit.params[j],
        std_error: fit.bse[j],
        ci_low: fit.conf_int[j].0,
        ci_high: fit.conf_int[j].1,
        df,
    };
    Ok(CommonScaleFit {
        bias: est(0),
        amplitude_intercept: est(1),
        scale_factor: est(2),
        fit,
    })
}

fn joint_mount_fit(
    avg: &CalLine,
    amp: &CalLine,
    m: f64,
    cfg: &FitConfig,
) -> Result<JointMountFit, CalibError> {
    let fit = stacked_fit(
        avg,
        amp,
        |x| vec![1.0, m * x, 0.0],
        |x| vec![0.0, 0.0, m * x],
        &["bias", "p", "q"],
        cfg,
    )?;
    let (b, p, q) = (fit.params[0], fit.params[1], fit.params[2]);
    let sf = p.hypot(q);
    if sf.is_nan() || sf <= 0.0 {
        return Err(CalibError::Undefined(
            "the joint fit's scale factor is zero: the mount angle is undefined".into(),
        ));
    }
    let th = q.atan2(p);
    // Jacobian of (b, Sf, θ₂) with respect to (b, p, q).
    let j = [
        [1.0, 0.0, 0.0],
        [0.0, p / sf, q / sf],
        [0.0, -q / (sf * sf), p / (sf * sf)],
    ];
    let c = &fit.cov_params;
    let mut cov = [[0.0; 3]; 3];
    for (r, cov_r) in cov.iter_mut().enumerate() {
        for (s, cov_rs) in cov_r.iter_mut().enumerate() {
            let mut acc = 0.0;
            for a in 0..3 {
                for bb in 0..3 {
                    acc += j[r][a] * c[a][bb] * j[s][bb];
                }
            }
            *cov_rs = acc;
        }
    }
    let df = fit.df_resid as f64;
    let level = cfg.conf_level;
    let deg = 180.0 / std::f64::consts::PI;
    Ok(JointMountFit {
        bias: Estimate::from_t(b, cov[0][0].sqrt(), df, level)?,
        scale_factor: Estimate::from_t(sf, cov[1][1].sqrt(), df, level)?,
        mount_deg: Estimate::from_t(th * deg, cov[2][2].sqrt() * deg, df, level)?,
        cov,
        fit,
    })
}
