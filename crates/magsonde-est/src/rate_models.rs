//! Roll-off or mount error? Models of the scale-factor ratio (and the phase lag) against
//! spin rate, fitted to per-rate points of a recorded multi-rate experiment.
//!
//! ARL-MR-524 found `R = Sf_amp/|Sf_avg| ≈ 0.85` at one spin rate and guessed that the
//! sensor bandwidth is too low. At one rate a roll-off, a mount-angle error and Eq 5's two
//! scale factors all multiply the amplitude slope by one constant, so they cannot be told
//! apart. Across rates they can: a roll-off makes `R` fall with `f` and makes the output lag
//! the roll reference by the filter's phase; a mount error keeps `R` constant and adds no lag.
//!
//! # Data
//!
//! One [`RatePoint`] per spin rate `fᵢ`: the ratio `Rᵢ` with its standard error `σᵢ`, and
//! optionally the phase lag `φᵢ` of the output behind the roll reference with its standard
//! error `sᵢ` (radians, unwrapped: consecutive lags must not jump by 2π). The standard errors
//! are taken as known (weights `1/σᵢ²`, `1/sᵢ²`).
//!
//! # Models
//!
//! ```text
//! gain:   Rᵢ ≈ c · |H(fᵢ)|            phase:  φᵢ ≈ φ₀ + 2π fᵢ τ + φ_H(fᵢ)
//!
//! constant             |H| = 1                        φ_H = 0          (c = r free)
//! first_order          |H| = 1/√(1 + x²)              φ_H = atan x     (c = 1)
//! second_order         |H| = 1/√((1 − x²)² + (2ζx)²)  φ_H = atan2(2ζx, 1 − x²)  (c = 1;
//!                      ζ = 1/√2, Butterworth, unless the data allow a free ζ)
//! first_order_scaled   first order with c free (a roll-off and a mount error together)
//!
//! x = f·g,  g = 1/fc ≥ 0
//! ```
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | f, fᵢ | spin rate | Hz |
//! | R | ratio Sf_amp/\|Sf_avg\| | |
//! | r, c | constant ratio; scale of the scaled roll-off | |
//! | fc, g | cutoff (−3 dB, first order and Butterworth; natural frequency, second order) and its reciprocal | Hz, 1/Hz |
//! | ζ | damping of the second-order model | |
//! | φ₀ | encoder offset of the roll reference (free unless given) | rad (reported in degrees) |
//! | τ | latency of encoder or ADC (estimated by default when identifiable, else 0) | s |
//! | θ₂ | nominal mount angle | degrees |
//!
//! The constant model stands for a mount error (or Eq 5): it reports the implied mount angle
//! `θ₂′ = atan(r·tan θ₂)` (the amplitude slope is `Sf|M| sin θ₂′` while the nominal
//! `Sf_amp = s_amp/(|M| sin θ₂)` and `Sf_avg = s_avg/(|M| cos θ₂)` give
//! `R = tan θ₂′/tan θ₂`).
//!
//! # The latency
//!
//! A read-out delay τ (ADC group delay, a logger's buffering, a discretized filter's half
//! sample) adds `2πfτ` to every lag. [`Latency::Auto`], the default, fits τ as a free
//! parameter of every model with phases when there are phases at
//! [`MIN_PHASE_RATES_FOR_LATENCY`] = 3 or more distinct rates (2 with a known encoder
//! offset φ₀): the line `φ₀ + 2πfτ` takes two, the third shows the roll-off's curvature
//! `atan(f/fc)`, and with the ratios the fit keeps degrees of freedom for the lack-of-fit
//! test. With fewer phase rates τ is fixed at 0 and [`RateAnalysis::latency`] says it was
//! assumed (`assumed_zero`, with the reason), as it does without phases.
//! [`Latency::Fixed`] fixes τ at the given value, [`Latency::Free`] fits it whatever the
//! rates.
//!
//! # Fitting
//!
//! Each model minimises `χ² = Σ (Rᵢ − R̂ᵢ)²/σᵢ² + Σ (φᵢ − φ̂ᵢ)²/sᵢ²`. For fixed `g` (and `ζ`)
//! every other parameter (`c`, `φ₀`, `τ`) enters linearly, so the profile `χ²_p(g)` is an
//! exact weighted linear solve. `g` is found by a grid over `u = g·f_max ∈ {0} ∪
//! [10⁻³, 10³]` (log spaced), golden-section refinement of the best bracket and Gauss–Newton
//! polishing of all parameters; a free `ζ` is profiled the same way inside. This finds the
//! global minimum on the bounded domain `g ≥ 0` without a start value. It is hand-written
//! because the problem is a bounded one-dimensional profile over a few closed-form linear
//! solves: general Levenberg–Marquardt crates handle neither the bound `g ≥ 0` nor the
//! profile, and statrs has no optimizer.
//!
//! Standard errors are `√diag((JᵀJ)⁻¹)` of the whitened residuals (the standard errors are
//! known: scipy's `curve_fit(..., absolute_sigma=True)`), with normal 95 % intervals
//! `θ̂ ± z·se`. The cutoff gets a **profile-likelihood interval in g**:
//! `{g ≥ 0 : χ²_p(g) − χ²_min ≤ z²_{(1+level)/2}}`, mapped to `fc = 1/g`. When the
//! interval reaches `g = 0` (no roll-off resolved) the result is the one-sided bound
//! `fc > 1/g⁺` with `χ²_p(g⁺) − χ²_min = z²_{level}` (2.706 at 95 %), never an error.
//! `fc`'s standard error is `se(g)/g²` (delta method; `None` at `g = 0`).
//!
//! **Goodness of fit.** `N` observations (ratios plus phases), `k` free parameters,
//! `dof = N − k`, lack-of-fit `p = P(χ²_dof > χ²)`, `AIC = χ² + 2k`,
//! `AICc = AIC + 2k(k + 1)/(N − k − 1)` (Burnham & Anderson; `None` when `N − k − 1 ≤ 0`),
//! `BIC = χ² + k ln N`. These are the known-variance forms: not lmfit's `N ln(χ²/N)`.
//!
//! # The test and the verdict
//!
//! **Parameters at a bound.** A parameter whose estimate sits at an end of its searched
//! range is marked ([`Param::at_bound`], `lower` or `upper`): the cutoff at `g = 0`
//! (fc = ∞, `upper`) or at the grid's end `g = 10³/f_max` (`lower`), a free damping at
//! 0.05 or 5 ([`DAMPING_RANGE`]). Its standard error and Wald interval do not hold there,
//! so such a model is never the verdict's model (nor the "best model" below) and its
//! band is not drawn.
//!
//! `constant` is `first_order_scaled` with `g = 0` on the boundary of `g ≥ 0`. The
//! likelihood-ratio statistic `Λ = (χ²_constant − χ²_scaled)/s²` then follows the mixture
//! `½χ²₀ + ½χ²₁` (Self & Liang 1987, case 5), so `p = ½ P(χ²₁ > Λ)` for `Λ > 0` and 1 for
//! `Λ = 0`. The best model is the least AICc of the fitted models without a parameter at
//! a bound. `s² = 1` unless the best model fails its lack-of-fit test at level α, in which
//! case the standard errors are taken as too small and `s²` is its reduced χ² (every
//! statistic of the verdict is divided by it; the unscaled verdict is kept too).
//! The rule (`decide`, applied by [`analyze`]), at level α (default 0.05):
//!
//! 1. one spin rate → `undecided` (a roll-off and a mount error read the same);
//! 2. the best model's lack-of-fit `p < misfit_p` (default 1e-3) → `misfit`: no model
//!    describes the data, so no roll-off or constant is claimed. The [`Misfit`] names the
//!    model, which part fails (the ratios or the lags, each tested alone as
//!    `P(χ²_n > χ²_part) < misfit_p`), the three largest standardized residuals with their
//!    rates, and what to try (a delay, a second-order sensor, the roll reference, the time
//!    unit). The rule below applied with `s²` is kept as [`RateAnalysis::rescaled_verdict`],
//!    labelled rescaled, for reference;
//! 3. `p < α` → `rolloff`. The model: of the roll-off models without a parameter at a
//!    bound, those within ΔAICc ≤ 2 of the least AICc, and of these the one with the
//!    fewest parameters, then the least AICc (Burnham & Anderson §2.6). The least-AICc
//!    model is chosen when no other is within 2, whatever its number of parameters; the
//!    reason says which case applied and which models were left out at a bound (none
//!    eligible → `undecided`);
//! 4. `p ≥ α`, the constant fits (lack-of-fit `p ≥ α`) and either the pure roll-off
//!    `first_order` fits worse than `constant` by `Δχ²/s² > z²_{(1+level)/2}` (3.84), or
//!    `r` is consistent with 1 (`|r − 1| ≤ z·se(r)`) → `constant`;
//! 5. otherwise `undecided`, with the predicted [`NextRate`].
//!
//! Each [`Verdict`] carries the case that applied as a [`VerdictReason`] with the numbers
//! that case rests on (the test, the model choice, the cutoff, the [`Misfit`] with its
//! [`FailingParts`] and [`MisfitHint`]s); the latency's [`LatencyReason`] and a skipped
//! model's [`SkipReason`] likewise. This module writes no sentence:
//! `magsonde_report::verdict` words them.
//!
//! The evidence is `gain`, `phase` or `both`: for `rolloff`, which of the separate gain-only
//! and phase-only tests reject the constant at α (`both` also when only the joint test does);
//! for `constant`, which parts of `χ²_first_order − χ²_constant` exceed the threshold.
//!
//! **Which rate next.** For the best constant-type and the best roll-off model, the predicted
//! `Δχ²(f) = (R_A(f) − R_B(f))²/σ̃² + (φ_A(f) − φ_B(f))²/s̃²` of one new point at rate `f`
//! (σ̃, s̃ the medians of the given standard errors) on candidate rates; the rate with the
//! largest Δχ² is named. It is a screening value at the fitted curves, not a refit.
//!
//! # References
//!
//! - A. A. Thompson (2002), *A Procedure for Calibrating Magnetic Sensors*, ARL-MR-524, §5.
//! - T. E. Harkins, D. J. Hepner (2000), *MAGSONDE: A Device for Making Angular Measurements
//!   on Spinning Projectiles via Magnetic Sensors*, ARL-TR-2310.
//! - S. G. Self, K.-Y. Liang (1987), "Asymptotic properties of maximum likelihood estimators
//!   and likelihood ratio tests under nonstandard conditions", *J. Am. Stat. Assoc.* 82,
//!   605–610.
//! - K. P. Burnham, D. R. Anderson (2002), *Model Selection and Multimodel Inference* (2nd
//!   ed.), §2.4 (AICc).
//! - ISO 16063-11:1999, *Methods for the calibration of vibration and shock transducers —
//!   Part 11: Primary vibration calibration by laser interferometry* (magnitude and phase
//!   of the complex sensitivity per frequency).
//! - D. J. Venzon, S. H. Moolgavkar (1988), "A method for computing profile-likelihood-based
//!   confidence intervals", *Appl. Statist.* 37, 87–94.
//!
//! # Example
//!
//! ```
//! use magsonde_est::rate_models::{
//!     analyze, Explanation, ModelName, ParamName, RateModelConfig, RatePoint,
//! };
//! // A first-order roll-off at fc = 16 Hz, noise-free ratios with 0.5 % standard errors.
//! let pts: Vec<RatePoint> = [2.0, 5.0, 10.0, 20.0, 30.0]
//!     .iter()
//!     .map(|&f: &f64| RatePoint::gain(f, 1.0 / (1.0 + (f / 16.0).powi(2)).sqrt(), 0.005))
//!     .collect();
//! let a = analyze(&pts, &RateModelConfig::default())?;
//! assert_eq!(a.verdict.explanation, Explanation::Rolloff);
//! let fo = a.model(ModelName::FirstOrder).unwrap();
//! assert!((fo.params.get(ParamName::CutoffHz).unwrap().estimate.unwrap() - 16.0).abs() < 1e-6);
//! # Ok::<(), magsonde_est::rate_models::RateModelError>(())
//! ```

use nalgebra::DMatrix;
use serde::{Serialize, Serializer};
use statrs::distribution::{ChiSquared, ContinuousCDF, Normal};
use std::f64::consts::{FRAC_1_SQRT_2, TAU};
use thiserror::Error;

/// A phase observation: lag of the output behind the roll reference.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhaseObservation {
    /// Lag φ (radians, unwrapped across rates).
    pub lag_rad: f64,
    /// Its standard error (radians, > 0).
    pub se_rad: f64,
}

/// One spin rate of a multi-rate experiment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatePoint {
    /// Spin rate f (Hz, > 0).
    pub spin_hz: f64,
    /// Ratio R = Sf_amp/|Sf_avg|.
    pub ratio: f64,
    /// Standard error of R (> 0).
    pub ratio_se: f64,
    /// Phase lag behind the roll reference, if measured.
    pub phase: Option<PhaseObservation>,
}

impl RatePoint {
    /// A point with a ratio only.
    pub fn gain(spin_hz: f64, ratio: f64, ratio_se: f64) -> Self {
        Self {
            spin_hz,
            ratio,
            ratio_se,
            phase: None,
        }
    }

    /// A point with a ratio and a phase lag (radians).
    pub fn with_phase(spin_hz: f64, ratio: f64, ratio_se: f64, lag_rad: f64, se_rad: f64) -> Self {
        Self {
            spin_hz,
            ratio,
            ratio_se,
            phase: Some(PhaseObservation { lag_rad, se_rad }),
        }
    }
}

/// The latency τ of the phase model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Latency {
    /// The default: τ free when the phases can identify it (phases at
    /// [`MIN_PHASE_RATES_FOR_LATENCY`] or more rates, one fewer with a known encoder
    /// offset), else fixed at 0 and reported as assumed ([`LatencyUse`]).
    Auto,
    /// τ known (seconds; 0 = no latency).
    Fixed {
        /// τ in seconds.
        seconds: f64,
    },
    /// τ a free parameter whatever the number of rates.
    Free,
}

/// Phases at this many distinct rates let [`Latency::Auto`] estimate τ when the encoder
/// offset φ₀ is free: the phase line `φ₀ + 2πfτ` takes two of them and the third shows
/// the roll-off's curvature `atan(f/fc)`, so the lack-of-fit test keeps its degrees of
/// freedom (with a known φ₀ one rate fewer is enough).
pub const MIN_PHASE_RATES_FOR_LATENCY: usize = 3;

/// How the latency τ entered the analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LatencyMode {
    /// τ a free parameter of every model with phases (its estimate and interval are
    /// `latency_s` of each model).
    Estimated,
    /// τ fixed at the value the user gave.
    Fixed,
    /// τ fixed at 0 because the data cannot identify it (or there are no phases).
    AssumedZero,
}

impl LatencyMode {
    /// The JSON name: `estimated`, `fixed`, `assumed_zero`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            LatencyMode::Estimated => "estimated",
            LatencyMode::Fixed => "fixed",
            LatencyMode::AssumedZero => "assumed_zero",
        }
    }
}

/// What the analysis did with the latency, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LatencyUse {
    /// Estimated, fixed or assumed 0.
    pub mode: LatencyMode,
    /// The fixed value (seconds), `None` when estimated.
    pub seconds: Option<f64>,
    /// The case of the latency rule that applied, with its numbers
    /// (`magsonde_report::verdict` words it).
    pub reason: LatencyReason,
}

/// Which case of the latency rule (module docs) applied, with the numbers its sentence
/// quotes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "case", rename_all = "snake_case")]
pub enum LatencyReason {
    /// [`Latency::Fixed`]: τ as given.
    Given {
        /// τ in seconds.
        seconds: f64,
    },
    /// [`Latency::Free`]: τ a free parameter, as asked.
    AsAsked {
        /// Distinct rates with phases.
        phase_rates: usize,
    },
    /// [`Latency::Auto`] without phase lags: τ does not enter the ratios.
    NoPhases,
    /// [`Latency::Auto`] with phases at enough rates: τ fitted.
    Identifiable {
        /// Distinct rates with phases.
        phase_rates: usize,
        /// The rates needed ([`MIN_PHASE_RATES_FOR_LATENCY`], one fewer with a known
        /// encoder offset).
        need: usize,
        /// Whether the encoder offset was given.
        known_offset: bool,
    },
    /// [`Latency::Auto`] with phases at too few rates: τ assumed 0.
    TooFewPhaseRates {
        /// Distinct rates with phases.
        phase_rates: usize,
        /// The rates needed.
        need: usize,
    },
}

/// Options of [`analyze`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RateModelConfig {
    /// Nominal mount angle θ₂ (degrees) for the implied mount angle of `constant`.
    pub nominal_mount_deg: f64,
    /// Confidence level of every interval (default 0.95).
    pub conf_level: f64,
    /// Level α of the tests behind the verdict (default 0.05).
    pub alpha: f64,
    /// Known encoder offset φ₀ (radians); `None`: free.
    pub phase_offset_rad: Option<f64>,
    /// Latency τ (default [`Latency::Auto`]).
    pub latency: Latency,
    /// The verdict is [`Explanation::Misfit`] when the best model's lack-of-fit p is below
    /// this (default 1e-3).
    pub misfit_p: f64,
    /// Candidate rates for [`NextRate`] (Hz); `None`: 25 rates, geometric from
    /// `f_min/4` to `4·f_max`.
    pub candidate_rates_hz: Option<Vec<f64>>,
}

impl Default for RateModelConfig {
    fn default() -> Self {
        Self {
            nominal_mount_deg: 75.0,
            conf_level: 0.95,
            alpha: 0.05,
            phase_offset_rad: None,
            latency: Latency::Auto,
            misfit_p: 1e-3,
            candidate_rates_hz: None,
        }
    }
}

/// Why [`analyze`] refused its input.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RateModelError {
    /// No points.
    #[error("no spin rates given; expected at least one rate point")]
    NoPoints,
    /// A value is NaN or infinite.
    #[error("{what} of rate point {index} is {value}; expected a finite number")]
    NonFinite {
        /// Which value.
        what: &'static str,
        /// 1-based point.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A rate or standard error is not positive.
    #[error("{what} of rate point {index} is {value}; expected a value > 0")]
    NonPositive {
        /// Which value.
        what: &'static str,
        /// 1-based point.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A configuration value is out of range.
    #[error("invalid configuration: {field} = {value}: {reason}")]
    InvalidConfig {
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
}

/// The four models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelName {
    /// R = r.
    Constant,
    /// First-order roll-off.
    FirstOrder,
    /// Second-order roll-off (Butterworth or free damping).
    SecondOrder,
    /// c × first-order roll-off.
    FirstOrderScaled,
}

impl ModelName {
    /// The JSON name.
    pub fn as_str(self) -> &'static str {
        match self {
            ModelName::Constant => "constant",
            ModelName::FirstOrder => "first_order",
            ModelName::SecondOrder => "second_order",
            ModelName::FirstOrderScaled => "first_order_scaled",
        }
    }

    fn is_rolloff(self) -> bool {
        self != ModelName::Constant
    }
}

/// One parameter of a fitted model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Param {
    /// Estimate (`None` for a cutoff at infinity, i.e. no roll-off).
    pub estimate: Option<f64>,
    /// Standard error (`None` when fixed, at a bound, or not identifiable).
    pub std_err: Option<f64>,
    /// Confidence interval `[lo, hi]`; an end is `None` when unbounded (a one-sided bound).
    pub ci: [Option<f64>; 2],
    /// `true` when the interval is a one-sided bound (`fc > lo`).
    pub one_sided: bool,
    /// `true` when the parameter was held fixed (given, or Butterworth damping).
    pub fixed: bool,
    /// The end of the searched range the estimate sits at (`None`: inside it). The
    /// cutoff is searched over `g = 1/fc ∈ [0, 10³/f_max]` (`upper`: fc = ∞, no roll-off;
    /// `lower`: fc = f_max/10³), the damping over [`DAMPING_RANGE`].
    pub at_bound: Option<Bound>,
}

/// Which end of its searched range a parameter sits at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bound {
    /// The lowest value searched.
    Lower,
    /// The highest value searched.
    Upper,
}

impl Bound {
    /// The JSON name: `lower`, `upper`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Bound::Lower => "lower",
            Bound::Upper => "upper",
        }
    }
}

/// The range searched for the damping ζ of a free-damping second order.
pub const DAMPING_RANGE: [f64; 2] = [ZETA_MIN, ZETA_MAX];

impl Param {
    fn wald(est: f64, se: Option<f64>, z: f64) -> Self {
        Param {
            estimate: Some(est),
            std_err: se,
            ci: match se {
                Some(s) => [Some(est - z * s), Some(est + z * s)],
                None => [None, None],
            },
            one_sided: false,
            fixed: false,
            at_bound: None,
        }
    }

    fn fixed(v: f64) -> Self {
        Param {
            estimate: Some(v),
            std_err: None,
            ci: [None, None],
            one_sided: false,
            fixed: true,
            at_bound: None,
        }
    }
}

/// The name of a fitted model's parameter (see the module docs for the symbols).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamName {
    /// The constant ratio r of `constant`.
    Ratio,
    /// The scale c of `first_order_scaled`.
    Scale,
    /// The mount angle θ₂′ = atan(c tan θ₂) implied by r or c (degrees).
    MountDeg,
    /// The cutoff fc = 1/g (Hz).
    CutoffHz,
    /// The damping ζ of `second_order`.
    Damping,
    /// The phase offset φ₀ (degrees).
    PhaseOffsetDeg,
    /// The latency τ (seconds).
    LatencyS,
}

impl ParamName {
    /// The JSON key (and the name in the text report).
    pub fn as_str(self) -> &'static str {
        match self {
            ParamName::Ratio => "ratio",
            ParamName::Scale => "scale",
            ParamName::MountDeg => "mount_deg",
            ParamName::CutoffHz => "cutoff_hz",
            ParamName::Damping => "damping",
            ParamName::PhaseOffsetDeg => "phase_offset_deg",
            ParamName::LatencyS => "latency_s",
        }
    }
}

impl std::fmt::Display for ParamName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.as_str())
    }
}

impl Serialize for ParamName {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

/// Named parameters in a fixed order; serialises as a JSON object keyed by
/// [`ParamName::as_str`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Params(pub Vec<(ParamName, Param)>);

impl Params {
    /// The parameter called `name`.
    pub fn get(&self, name: ParamName) -> Option<&Param> {
        self.0.iter().find(|(n, _)| *n == name).map(|(_, p)| p)
    }
}

impl Serialize for Params {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(self.0.iter().map(|(k, v)| (k.as_str(), v)))
    }
}

/// A fitted curve: gain `c|H(f)|` and phase `φ₀ + 2πfτ + φ_H(f)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Curve {
    /// Model.
    pub model: ModelName,
    /// Scale c (1 for the unscaled roll-offs, r for constant).
    pub scale: f64,
    /// g = 1/fc (1/Hz; 0 = no roll-off).
    pub inv_cutoff: f64,
    /// Damping ζ (second order; 1/√2 otherwise unused).
    pub damping: f64,
    /// φ₀ (radians; 0 without phase data).
    pub phase_offset_rad: f64,
    /// τ (seconds).
    pub latency_s: f64,
}

impl Curve {
    fn shape(&self) -> Shape {
        match self.model {
            ModelName::Constant => Shape::Flat,
            ModelName::FirstOrder | ModelName::FirstOrderScaled => Shape::First,
            ModelName::SecondOrder => Shape::Second,
        }
    }

    /// Predicted ratio at `f` Hz.
    pub fn gain(&self, f: f64) -> f64 {
        self.scale * shape_gain(self.shape(), f * self.inv_cutoff, self.damping)
    }

    /// Predicted phase lag at `f` Hz (radians).
    pub fn phase(&self, f: f64) -> f64 {
        self.phase_offset_rad
            + TAU * f * self.latency_s
            + shape_phase(self.shape(), f * self.inv_cutoff, self.damping)
    }
}

/// One fitted model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelFit {
    /// Model name.
    pub name: ModelName,
    /// Parameters (see the module docs for names).
    pub params: Params,
    /// χ² at the optimum.
    pub chi2: f64,
    /// Its ratio part.
    pub chi2_gain: f64,
    /// Its phase part.
    pub chi2_phase: f64,
    /// Observations N (ratios plus phases).
    pub n_obs: usize,
    /// Free parameters k.
    pub k: usize,
    /// N − k.
    pub dof: usize,
    /// `P(χ²_dof > χ²)`; `None` when dof = 0.
    pub p_lack_of_fit: Option<f64>,
    /// χ²/dof; `None` when dof = 0.
    pub reduced_chi2: Option<f64>,
    /// χ² + 2k.
    pub aic: f64,
    /// AIC + 2k(k+1)/(N−k−1); `None` when N − k − 1 ≤ 0.
    pub aicc: Option<f64>,
    /// χ² + k ln N.
    pub bic: f64,
    /// The fitted curve.
    pub curve: Curve,
}

impl ModelFit {
    fn criterion(&self) -> f64 {
        self.aicc.unwrap_or(self.aic)
    }

    /// Whether a parameter sits at an end of its searched range ([`Param::at_bound`]):
    /// such a model is not the verdict's model and its band is not drawn.
    #[must_use]
    pub fn at_bound(&self) -> bool {
        self.params.0.iter().any(|(_, p)| p.at_bound.is_some())
    }
}

/// The likelihood-ratio test of `constant` against `first_order_scaled`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoundaryLrt {
    /// Λ = (χ²_constant − χ²_scaled)/s² (≥ 0).
    pub statistic: f64,
    /// `½ P(χ²₁ > Λ)` (1 at Λ = 0).
    pub p_value: f64,
    /// The scale s² the statistic was divided by.
    pub scale: f64,
}

/// The answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Explanation {
    /// R (and the phase) change with spin rate as a low-pass does.
    Rolloff,
    /// R is constant in spin rate: a mount error or Eq 5 (or nothing).
    Constant,
    /// The data cannot tell.
    Undecided,
    /// The best model does not fit (lack-of-fit p below [`RateModelConfig::misfit_p`]):
    /// no verdict is built on it.
    Misfit,
}

/// What the verdict rests on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Evidence {
    /// The ratios.
    Gain,
    /// The phase lags.
    Phase,
    /// Both.
    Both,
}

impl Explanation {
    /// The name used in the JSON contract: `rolloff`, `constant`, `undecided`, `misfit`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Explanation::Rolloff => "rolloff",
            Explanation::Constant => "constant",
            Explanation::Undecided => "undecided",
            Explanation::Misfit => "misfit",
        }
    }
}

impl std::fmt::Display for Explanation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Evidence {
    /// The name used in the JSON contract: `gain`, `phase`, `both`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Evidence::Gain => "gain",
            Evidence::Phase => "phase",
            Evidence::Both => "both",
        }
    }
}

impl std::fmt::Display for Evidence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The verdict with its reason.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// rolloff, constant, undecided or misfit.
    pub explanation: Explanation,
    /// The model it rests on (`None` when undecided; for misfit the best model, which
    /// does not fit).
    pub model: Option<ModelName>,
    /// The case of the verdict rule that applied, with the numbers its sentence quotes
    /// (`magsonde_report::verdict` words it).
    pub reason: VerdictReason,
    /// Which data decided (`None` when undecided; for misfit the part that fails).
    pub evidence: Option<Evidence>,
    /// Whether the statistics were divided by a reduced χ².
    pub rescaled: bool,
    /// The test behind it.
    pub lrt: Option<BoundaryLrt>,
}

impl Verdict {
    /// What does not fit (misfit only).
    #[must_use]
    pub fn misfit(&self) -> Option<&Misfit> {
        match &self.reason {
            VerdictReason::Misfit(m) => Some(m),
            _ => None,
        }
    }
}

/// Which case of the verdict rule (module docs) applied, with the numbers its sentence
/// quotes.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "case", rename_all = "snake_case")]
pub enum VerdictReason {
    /// Data at one spin rate: a roll-off and a mount error read the same there.
    OneRate,
    /// `constant` or `first_order_scaled` could not be fitted.
    TooFewObservations,
    /// The best model does not fit.
    Misfit(Box<Misfit>),
    /// The constant is rejected against `first_order_scaled`.
    Rolloff {
        /// The boundary test.
        lrt: BoundaryLrt,
        /// The roll-off model reported and how the rule chose it.
        choice: RolloffChoice,
        /// The chosen model's cutoff.
        cutoff: Option<Param>,
        /// Whether phases were fitted.
        has_phase: bool,
    },
    /// The constant is rejected, but every roll-off model has a parameter at a bound.
    NoEligibleRolloff {
        /// The boundary test.
        lrt: BoundaryLrt,
    },
    /// The constant fits, and a first-order roll-off alone fits worse by
    /// `Δχ² = delta_chi2 > q2`.
    ConstantBeatsRolloff {
        /// The boundary test.
        lrt: BoundaryLrt,
        /// `(χ²_first_order − χ²_constant)/s²`.
        delta_chi2: f64,
        /// The χ²₁ quantile `z²` at the confidence level.
        q2: f64,
        /// The constant's R.
        ratio: Option<f64>,
        /// The constant's implied mount angle (degrees).
        mount_deg: Option<f64>,
        /// `first_order_scaled`'s cutoff.
        cutoff: Option<Param>,
    },
    /// The constant fits and its R is consistent with 1.
    RatioIsOne {
        /// The boundary test.
        lrt: BoundaryLrt,
        /// The constant's R.
        ratio: f64,
        /// `first_order_scaled`'s cutoff.
        cutoff: Option<Param>,
    },
    /// No roll-off is detected, but none is excluded.
    NotResolved {
        /// The boundary test.
        lrt: BoundaryLrt,
        /// Whether the constant fits (no significant lack of fit).
        constant_fits: bool,
        /// `first_order_scaled`'s cutoff.
        cutoff: Option<Param>,
    },
    /// A caller withheld the verdict (the recorded-data workflow, for a level change or
    /// clipped records): `because` is its warning's message.
    Withheld {
        /// Why, as the caller's warning says it.
        because: String,
    },
}

/// The roll-off model a `rolloff` verdict reports, and how the rule chose it
/// (Burnham & Anderson §2.6).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RolloffChoice {
    /// The chosen model.
    pub model: ModelName,
    /// Its number of free parameters.
    pub k: usize,
    /// The least-AICc eligible roll-off model.
    pub least: ModelName,
    /// Eligible roll-off models within ΔAICc ≤ 2 of the least.
    pub within: usize,
    /// Roll-off models left out because a parameter is at a bound.
    pub excluded: Vec<ModelName>,
}

/// Which parts of the data fail alone the misfit test (`P(χ²_n > χ²_part) < misfit_p`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FailingParts {
    /// The ratios alone.
    Gain,
    /// The phase lags alone.
    Phase,
    /// Each of the two.
    Each,
    /// Neither alone; together they do.
    Together,
}

impl FailingParts {
    /// The evidence of a misfit verdict: the part that fails, else `both`.
    #[must_use]
    pub fn evidence(self) -> Evidence {
        match self {
            FailingParts::Gain => Evidence::Gain,
            FailingParts::Phase => Evidence::Phase,
            FailingParts::Each | FailingParts::Together => Evidence::Both,
        }
    }
}

/// What to try when no model fits, one item each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MisfitHint {
    /// A read-out delay (ADC group delay, buffering): fit τ (when it was not fitted).
    ReadoutDelay,
    /// A second-order sensor (when the best model is not `second_order`).
    SecondOrder,
    /// The roll reference: its sign and its encoder offset (when the lags fail).
    RollReference,
    /// The time unit, which scales every spin rate.
    TimeUnit,
}

/// Why a model was not fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "case", rename_all = "snake_case")]
pub enum SkipReason {
    /// More free parameters than observations.
    TooFewObservations {
        /// Free parameters.
        k: usize,
        /// Observations.
        n: usize,
    },
}

/// A standardized residual of the best model: `(observed − fitted)/se`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Residual {
    /// Spin rate (Hz).
    pub spin_hz: f64,
    /// `gain` (the ratio) or `phase` (the lag).
    pub part: Evidence,
    /// The standardized residual.
    pub z: f64,
}

/// Why the best model does not fit, and what to try.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Misfit {
    /// The best model (least AICc of those without a parameter at a bound).
    pub model: ModelName,
    /// Its lack-of-fit p.
    pub p_lack_of_fit: f64,
    /// The threshold ([`RateModelConfig::misfit_p`]).
    pub threshold: f64,
    /// χ² of the ratios and their number.
    pub chi2_gain: f64,
    /// Ratios.
    pub n_gain: usize,
    /// χ² of the phase lags and their number.
    pub chi2_phase: f64,
    /// Phase lags.
    pub n_phase: usize,
    /// The largest standardized residuals (at most three, largest first).
    pub worst: Vec<Residual>,
    /// Which parts fail alone.
    pub failing: FailingParts,
    /// What to try, one item each.
    pub hints: Vec<MisfitHint>,
}

/// One candidate next rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Candidate {
    /// Rate (Hz).
    pub spin_hz: f64,
    /// Predicted Δχ² between the two leading models from one new point there.
    pub delta_chi2: f64,
}

/// Which rate to record next.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NextRate {
    /// The two models compared (best constant-type, best roll-off).
    pub models: [ModelName; 2],
    /// The rate with the largest predicted Δχ².
    pub best_hz: f64,
    /// Its Δχ².
    pub best_delta_chi2: f64,
    /// Every candidate.
    pub candidates: Vec<Candidate>,
}

/// Everything [`analyze`] finds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RateAnalysis {
    /// Number of distinct rates.
    pub n_rates: usize,
    /// Whether phases were given.
    pub has_phase: bool,
    /// The fitted models (those with at least as many observations as parameters).
    pub models: Vec<ModelFit>,
    /// Models not fitted and why.
    pub skipped: Vec<(ModelName, SkipReason)>,
    /// The verdict (rescaled by the reduced χ² when the lack of fit is significant).
    pub verdict: Verdict,
    /// The verdict without rescaling, when `verdict` is rescaled.
    pub verdict_without_rescaling: Option<Verdict>,
    /// When the verdict is misfit: the rule applied with every statistic divided by the
    /// best model's reduced χ² (labelled `rescaled`; for reference, not a verdict).
    pub rescaled_verdict: Option<Verdict>,
    /// What the analysis did with the latency τ.
    pub latency: LatencyUse,
    /// Which rate next (when undecided).
    pub next_rate: Option<NextRate>,
}

impl RateAnalysis {
    /// The fitted model called `name`.
    pub fn model(&self, name: ModelName) -> Option<&ModelFit> {
        self.models.iter().find(|m| m.name == name)
    }
}

// ---------------------------------------------------------------------------------------
// Model shapes

#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    Flat,
    First,
    Second,
}

fn shape_gain(shape: Shape, x: f64, zeta: f64) -> f64 {
    match shape {
        Shape::Flat => 1.0,
        Shape::First => 1.0 / (1.0 + x * x).sqrt(),
        Shape::Second => {
            let u = x * x;
            1.0 / ((1.0 - u) * (1.0 - u) + 4.0 * zeta * zeta * u).sqrt()
        }
    }
}

fn shape_phase(shape: Shape, x: f64, zeta: f64) -> f64 {
    match shape {
        Shape::Flat => 0.0,
        Shape::First => x.atan(),
        Shape::Second => (2.0 * zeta * x).atan2(1.0 - x * x),
    }
}

#[derive(Debug, Clone, Copy)]
struct Spec {
    name: ModelName,
    shape: Shape,
    scaled: bool,
    free_zeta: bool,
    use_gain: bool,
    use_phase: bool,
}

/// Validated data in the form the fits use.
#[derive(Debug, Clone)]
struct Obs {
    f: Vec<f64>,
    r: Vec<f64>,
    wr: Vec<f64>,
    pf: Vec<f64>,
    pv: Vec<f64>,
    wp: Vec<f64>,
    f_ref: f64,
    phase0: Option<f64>,
    latency: Latency,
}

impl Obs {
    fn n_obs(&self, spec: &Spec) -> usize {
        (if spec.use_gain { self.f.len() } else { 0 })
            + (if spec.use_phase { self.pf.len() } else { 0 })
    }

    fn phase_used(&self, spec: &Spec) -> bool {
        spec.use_phase && !self.pf.is_empty()
    }

    fn free_phase0(&self, spec: &Spec) -> bool {
        self.phase_used(spec) && self.phase0.is_none()
    }

    fn free_tau(&self, spec: &Spec) -> bool {
        self.phase_used(spec) && self.latency == Latency::Free
    }

    /// Free parameters: (scale, g, ζ, φ₀, τ).
    fn k(&self, spec: &Spec) -> usize {
        usize::from(spec.scaled && spec.use_gain)
            + usize::from(spec.shape != Shape::Flat)
            + usize::from(spec.free_zeta)
            + usize::from(self.free_phase0(spec))
            + usize::from(self.free_tau(spec))
    }
}

/// The linear sub-solution at fixed (g, ζ).
#[derive(Debug, Clone, Copy)]
struct Inner {
    chi2: f64,
    c: f64,
    phi0: f64,
    tau: f64,
}

fn inner(obs: &Obs, spec: &Spec, g: f64, zeta: f64) -> Inner {
    let (chi2_gain, c) = if spec.use_gain {
        gain_fit(obs, spec, g, zeta)
    } else {
        (0.0, 1.0)
    };
    let (mut phi0, mut tau, mut chi2_phase) = (obs.phase0.unwrap_or(0.0), 0.0, 0.0);
    if let Latency::Fixed { seconds } = obs.latency {
        tau = seconds;
    }
    if obs.phase_used(spec) {
        (phi0, tau, chi2_phase) = phase_fit(obs, spec, (g, zeta), (phi0, tau));
    }
    Inner {
        chi2: chi2_gain + chi2_phase,
        c,
        phi0,
        tau,
    }
}

/// The gain part at fixed (g, ζ): the scale `c = Σ w h r / Σ w h²` (scaled
/// models; else 1) and `χ²_gain = Σ w (r − c h)²`; returns `(χ²_gain, c)`.
fn gain_fit(obs: &Obs, spec: &Spec, g: f64, zeta: f64) -> (f64, f64) {
    let mut chi2_gain = 0.0;
    let mut c = 1.0;
    let h: Vec<f64> = obs
        .f
        .iter()
        .map(|f| shape_gain(spec.shape, f * g, zeta))
        .collect();
    if spec.scaled {
        let (mut num, mut den) = (0.0, 0.0);
        for ((h, w), r) in h.iter().zip(&obs.wr).zip(&obs.r) {
            num += w * h * r;
            den += w * h * h;
        }
        c = if den > 0.0 { num / den } else { 0.0 };
    }
    for ((h, w), r) in h.iter().zip(&obs.wr).zip(&obs.r) {
        let e = r - c * h;
        chi2_gain += w * e * e;
    }
    (chi2_gain, c)
}

/// The phase part at fixed (g, ζ): the free ones of φ₀ and τ by weighted
/// least squares (the fixed ones stay at `(phi0, tau)`), and
/// `χ²_phase = Σ w (φ − φ₀ − 2πfτ − φ_H)²`; returns `(φ₀, τ, χ²_phase)`.
fn phase_fit(
    obs: &Obs,
    spec: &Spec,
    (g, zeta): (f64, f64),
    (phi0, tau): (f64, f64),
) -> (f64, f64, f64) {
    let (fp0, ft) = (obs.free_phase0(spec), obs.free_tau(spec));
    // y = φ − φ_H − fixed parts, regressed on [1]·φ₀ and [2πf/f_ref]·(τ f_ref).
    let y: Vec<f64> = obs
        .pf
        .iter()
        .zip(&obs.pv)
        .map(|(f, v)| {
            let mut y = v - shape_phase(spec.shape, f * g, zeta);
            if !fp0 {
                y -= phi0;
            }
            if !ft {
                y -= TAU * f * tau;
            }
            y
        })
        .collect();
    let t: Vec<f64> = obs.pf.iter().map(|f| TAU * f / obs.f_ref).collect();
    let (phi0, tau) = phase_regression(obs, spec, (&t, &y), (phi0, tau));
    let mut chi2_phase = 0.0;
    for (i, f) in obs.pf.iter().enumerate() {
        let pred = phi0 + TAU * f * tau + shape_phase(spec.shape, f * g, zeta);
        let e = obs.pv[i] - pred;
        chi2_phase += obs.wp[i] * e * e;
    }
    (phi0, tau, chi2_phase)
}

/// Weighted least squares of `y` on `[1]·φ₀` and `t·(τ f_ref)` (the phase
/// weights) for the ones of φ₀ and τ that `spec` leaves free; a fixed one
/// keeps its value in `(phi0, tau)`.
fn phase_regression(
    obs: &Obs,
    spec: &Spec,
    (t, y): (&[f64], &[f64]),
    (mut phi0, mut tau): (f64, f64),
) -> (f64, f64) {
    let (w, f_ref) = (&obs.wp, obs.f_ref);
    let sw: f64 = w.iter().sum();
    match (obs.free_phase0(spec), obs.free_tau(spec)) {
        (true, true) => {
            let mt = t.iter().zip(w).map(|(t, w)| t * w).sum::<f64>() / sw;
            let my = y.iter().zip(w).map(|(y, w)| y * w).sum::<f64>() / sw;
            let (mut stt, mut sty) = (0.0, 0.0);
            for i in 0..t.len() {
                stt += w[i] * (t[i] - mt) * (t[i] - mt);
                sty += w[i] * (t[i] - mt) * (y[i] - my);
            }
            let b = if stt > 0.0 { sty / stt } else { 0.0 };
            phi0 = my - b * mt;
            tau = b / f_ref;
        }
        (true, false) => {
            phi0 = y.iter().zip(w).map(|(y, w)| y * w).sum::<f64>() / sw;
        }
        (false, true) => {
            let stt: f64 = t.iter().zip(w).map(|(t, w)| w * t * t).sum();
            let sty: f64 = (0..t.len()).map(|i| w[i] * t[i] * y[i]).sum();
            tau = if stt > 0.0 { sty / stt / f_ref } else { 0.0 };
        }
        (false, false) => {}
    }
    (phi0, tau)
}

/// Golden-section minimisation of `f` on `[a, b]`.
fn golden(mut a: f64, mut b: f64, f: &dyn Fn(f64) -> f64) -> (f64, f64) {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = b - r * (b - a);
    let mut x2 = a + r * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..200 {
        if (b - a).abs() <= 1e-13 * (a.abs() + b.abs()).max(1e-300) {
            break;
        }
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - r * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + r * (b - a);
            f2 = f(x2);
        }
    }
    if f1 <= f2 { (x1, f1) } else { (x2, f2) }
}

/// Minimise over a log grid plus golden refinement; returns (x, f(x)). `xs` ascending.
fn grid_min(xs: &[f64], f: &dyn Fn(f64) -> f64) -> (f64, f64) {
    let vals: Vec<f64> = xs.iter().map(|&x| f(x)).collect();
    let mut i = 0;
    for j in 1..vals.len() {
        if vals[j] < vals[i] {
            i = j;
        }
    }
    let a = xs[i.saturating_sub(1)];
    let b = xs[(i + 1).min(xs.len() - 1)];
    let (x, fx) = golden(a, b, f);
    if fx < vals[i] {
        (x, fx)
    } else {
        (xs[i], vals[i])
    }
}

const ZETA_MIN: f64 = 0.05;
const ZETA_MAX: f64 = 5.0;
const U_MAX: f64 = 1e3;

fn u_grid() -> Vec<f64> {
    let mut v = vec![0.0];
    v.extend((0..=96).map(|i| U_MAX.powf(-1.0 + 2.0 * i as f64 / 96.0)));
    v
}

/// Profile over ζ at fixed g; returns (ζ, inner).
fn profile_zeta(obs: &Obs, spec: &Spec, g: f64) -> (f64, Inner) {
    if !spec.free_zeta {
        return (FRAC_1_SQRT_2, inner(obs, spec, g, FRAC_1_SQRT_2));
    }
    let grid: Vec<f64> = (0..=30)
        .map(|i| (ZETA_MIN.ln() + (ZETA_MAX / ZETA_MIN).ln() * i as f64 / 30.0).exp())
        .collect();
    let lg: Vec<f64> = grid.iter().map(|z| z.ln()).collect();
    let (lz, _) = grid_min(&lg, &|lz| inner(obs, spec, g, lz.exp()).chi2);
    let z = lz.exp();
    (z, inner(obs, spec, g, z))
}

fn profile_chi2(obs: &Obs, spec: &Spec, g: f64) -> f64 {
    profile_zeta(obs, spec, g).1.chi2
}

/// Full parameter vector θ = (c, g, ζ, φ₀, τ).
#[derive(Debug, Clone, Copy)]
struct Theta {
    c: f64,
    g: f64,
    zeta: f64,
    phi0: f64,
    tau: f64,
}

fn theta_from(g: f64, zeta: f64, i: &Inner) -> Theta {
    Theta {
        c: i.c,
        g,
        zeta,
        phi0: i.phi0,
        tau: i.tau,
    }
}

/// Whitened residuals at θ.
fn residuals(obs: &Obs, spec: &Spec, th: &Theta) -> Vec<f64> {
    let mut out = Vec::new();
    if spec.use_gain {
        for i in 0..obs.f.len() {
            let pred = th.c * shape_gain(spec.shape, obs.f[i] * th.g, th.zeta);
            out.push((obs.r[i] - pred) * obs.wr[i].sqrt());
        }
    }
    if obs.phase_used(spec) {
        for i in 0..obs.pf.len() {
            let f = obs.pf[i];
            let pred = th.phi0 + TAU * f * th.tau + shape_phase(spec.shape, f * th.g, th.zeta);
            out.push((obs.pv[i] - pred) * obs.wp[i].sqrt());
        }
    }
    out
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum P {
    C,
    G,
    Zeta,
    Phi0,
    Tau,
}

fn free_params(obs: &Obs, spec: &Spec, g_at_bound: bool) -> Vec<P> {
    let mut v = Vec::new();
    if spec.scaled && spec.use_gain {
        v.push(P::C);
    }
    if spec.shape != Shape::Flat && !g_at_bound {
        v.push(P::G);
    }
    if spec.free_zeta && !g_at_bound {
        v.push(P::Zeta);
    }
    if obs.free_phase0(spec) {
        v.push(P::Phi0);
    }
    if obs.free_tau(spec) {
        v.push(P::Tau);
    }
    v
}

fn get(th: &Theta, p: P) -> f64 {
    match p {
        P::C => th.c,
        P::G => th.g,
        P::Zeta => th.zeta,
        P::Phi0 => th.phi0,
        P::Tau => th.tau,
    }
}

fn set(th: &mut Theta, p: P, v: f64) {
    match p {
        P::C => th.c = v,
        P::G => th.g = v,
        P::Zeta => th.zeta = v,
        P::Phi0 => th.phi0 = v,
        P::Tau => th.tau = v,
    }
}

fn step_size(th: &Theta, p: P, f_ref: f64) -> f64 {
    let v = get(th, p).abs();
    let scale = match p {
        P::C | P::Zeta | P::Phi0 => 1.0,
        P::G | P::Tau => 1.0 / f_ref,
    };
    1e-6 * v.max(scale * 1e-3)
}

/// Central-difference Jacobian of the whitened residuals.
fn jacobian(obs: &Obs, spec: &Spec, th: &Theta, ps: &[P]) -> DMatrix<f64> {
    let n = residuals(obs, spec, th).len();
    let mut j = DMatrix::zeros(n, ps.len());
    for (k, &p) in ps.iter().enumerate() {
        let h = step_size(th, p, obs.f_ref);
        let (mut a, mut b) = (*th, *th);
        set(&mut a, p, get(th, p) + h);
        set(&mut b, p, get(th, p) - h);
        let (ra, rb) = (residuals(obs, spec, &a), residuals(obs, spec, &b));
        for i in 0..n {
            // J of the model = −∂r/∂θ
            j[(i, k)] = -(ra[i] - rb[i]) / (2.0 * h);
        }
    }
    j
}

fn chi2_of(obs: &Obs, spec: &Spec, th: &Theta) -> f64 {
    residuals(obs, spec, th).iter().map(|r| r * r).sum()
}

/// Gauss–Newton polish of all free parameters (steps accepted only if χ² decreases and
/// g, ζ stay in range).
fn polish(obs: &Obs, spec: &Spec, th: &mut Theta, ps: &[P]) {
    let mut cur = chi2_of(obs, spec, th);
    for _ in 0..20 {
        let j = jacobian(obs, spec, th, ps);
        let r = nalgebra::DVector::from_vec(residuals(obs, spec, th));
        let jtj = j.transpose() * &j;
        let jtr = j.transpose() * r;
        let Some(step) = jtj.clone().cholesky().map(|c| c.solve(&jtr)) else {
            return;
        };
        let mut next = *th;
        for (k, &p) in ps.iter().enumerate() {
            set(&mut next, p, get(th, p) + step[k]);
        }
        if next.g < 0.0 || !(ZETA_MIN..=ZETA_MAX).contains(&next.zeta) {
            return;
        }
        let c2 = chi2_of(obs, spec, &next);
        // A step at rounding level may not lower χ² measurably; accept it when tiny.
        let rel_step = ps
            .iter()
            .enumerate()
            .map(|(k, &p)| step[k].abs() / get(th, p).abs().max(step_size(th, p, obs.f_ref) * 1e6))
            .fold(0.0, f64::max);
        if !(c2.is_finite() && (c2 <= cur || (rel_step < 1e-9 && c2 <= cur * (1.0 + 1e-14)))) {
            return;
        }
        let done = cur - c2 <= 1e-15 * cur.max(1e-300) && rel_step < 1e-12;
        *th = next;
        cur = c2;
        if done {
            return;
        }
    }
}

/// Result of one fit before it is turned into a [`ModelFit`].
#[derive(Debug, Clone)]
struct RawFit {
    th: Theta,
    chi2: f64,
    chi2_gain: f64,
    chi2_phase: f64,
    at_bound: bool,
    cov: Option<DMatrix<f64>>,
    ps: Vec<P>,
}

fn fit_raw(obs: &Obs, spec: &Spec) -> RawFit {
    let (g, zeta, inn) = if spec.shape == Shape::Flat {
        (0.0, FRAC_1_SQRT_2, inner(obs, spec, 0.0, FRAC_1_SQRT_2))
    } else {
        let grid = u_grid();
        let (u, _) = grid_min(&grid, &|u| profile_chi2(obs, spec, u / obs.f_ref));
        let g = u / obs.f_ref;
        let (z, i) = profile_zeta(obs, spec, g);
        (g, z, i)
    };
    let mut th = theta_from(g, zeta, &inn);
    let mut at_bound = spec.shape != Shape::Flat && g == 0.0;
    if spec.shape != Shape::Flat && !at_bound {
        // Snap to the bound when the boundary is as good (χ² flat to rounding at g → 0).
        let c0 = profile_chi2(obs, spec, 0.0);
        if g * obs.f_ref < 1e-6 && c0 <= inn.chi2 + 1e-12 * (1.0 + inn.chi2) {
            let (z, i) = profile_zeta(obs, spec, 0.0);
            th = theta_from(0.0, z, &i);
            at_bound = true;
        }
    }
    let ps = free_params(obs, spec, at_bound);
    polish(obs, spec, &mut th, &ps);
    let chi2 = chi2_of(obs, spec, &th);
    // Parts of χ².
    let res = residuals(obs, spec, &th);
    let ng = if spec.use_gain { obs.f.len() } else { 0 };
    let chi2_gain: f64 = res[..ng].iter().map(|r| r * r).sum();
    let chi2_phase: f64 = res[ng..].iter().map(|r| r * r).sum();
    let j = jacobian(obs, spec, &th, &ps);
    let cov = if ps.is_empty() {
        None
    } else {
        let jtj = j.transpose() * &j;
        let svd = jtj.clone().svd(false, false);
        let smax = svd.singular_values.max();
        let smin = svd.singular_values.min();
        if smax > 0.0 && smin > 1e-12 * smax {
            jtj.try_inverse()
        } else {
            None
        }
    };
    RawFit {
        th,
        chi2,
        chi2_gain,
        chi2_phase,
        at_bound,
        cov,
        ps,
    }
}

fn se_of(raw: &RawFit, p: P) -> Option<f64> {
    let k = raw.ps.iter().position(|&q| q == p)?;
    let v = raw.cov.as_ref()?[(k, k)];
    (v.is_finite() && v >= 0.0).then(|| v.sqrt())
}

/// The profile interval of g: `(g_lo, g_hi, one_sided)`; `g_hi = ∞` when unbounded.
fn g_interval(obs: &Obs, spec: &Spec, raw: &RawFit, level: f64, scale: f64) -> (f64, f64, bool) {
    let z2 = |p: f64| {
        let z = std_normal().inverse_cdf(p);
        z * z
    };
    let q2 = z2(0.5 + level / 2.0) * scale;
    let q1 = z2(level) * scale;
    let gh = raw.th.g;
    let d = |g: f64| profile_chi2(obs, spec, g) - raw.chi2;
    let grid: Vec<f64> = u_grid().iter().map(|u| u / obs.f_ref).collect();
    let upper = |q: f64| -> f64 {
        let mut prev = gh;
        for &g in grid.iter().filter(|&&g| g > gh) {
            if d(g) > q {
                return bisect(prev, g, &|x| d(x) - q);
            }
            prev = g;
        }
        f64::INFINITY
    };
    if d(0.0) <= q2 {
        return (0.0, upper(q1), true);
    }
    let mut prev = gh;
    let mut lo = 0.0;
    for &g in grid.iter().rev().filter(|&&g| g < gh) {
        if d(g) > q2 {
            lo = bisect(g, prev, &|x| -(d(x) - q2));
            break;
        }
        prev = g;
    }
    (lo, upper(q2), false)
}

/// Root of an increasing `f` on `[a, b]` with `f(a) ≤ 0 < f(b)`.
fn bisect(mut a: f64, mut b: f64, f: &dyn Fn(f64) -> f64) -> f64 {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if f(m) > 0.0 {
            b = m;
        } else {
            a = m;
        }
        if (b - a) <= 1e-14 * b.abs() {
            break;
        }
    }
    0.5 * (a + b)
}

fn std_normal() -> Normal {
    Normal::standard()
}

fn chi2_sf(x: f64, dof: usize) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    ChiSquared::new(dof as f64)
        .map(|d| d.sf(x))
        .unwrap_or(f64::NAN)
}

fn wrap_deg(x: f64) -> f64 {
    let w = x - 360.0 * (x / 360.0).round();
    if w <= -180.0 { w + 360.0 } else { w }
}

/// One fitted model's named parameters, in report order.
type ParamList = Vec<(ParamName, Param)>;

/// The reported [`ModelFit`] of a raw fit: χ², information criteria (AIC, AICc,
/// BIC), the named parameters with their intervals at `cfg.conf_level`, and the curve.
fn build_fit(obs: &Obs, spec: &Spec, raw: &RawFit, cfg: &RateModelConfig) -> ModelFit {
    let z = std_normal().inverse_cdf(0.5 + cfg.conf_level / 2.0);
    let n_obs = obs.n_obs(spec);
    let k = obs.k(spec);
    let dof = n_obs.saturating_sub(k);
    let chi2 = raw.chi2;
    let aic = chi2 + 2.0 * k as f64;
    let aicc = (n_obs > k + 1).then(|| aic + 2.0 * (k * (k + 1)) as f64 / (n_obs - k - 1) as f64);
    let bic = chi2 + k as f64 * (n_obs as f64).ln();
    let mut params = Vec::new();
    let th = &raw.th;
    if spec.scaled && spec.use_gain {
        push_scale_params(&mut params, spec, raw, cfg.nominal_mount_deg, z);
    }
    if spec.shape != Shape::Flat {
        push_rolloff_params(&mut params, obs, spec, raw, cfg.conf_level, z);
    }
    if obs.phase_used(spec) {
        push_phase_params(&mut params, obs, spec, raw, z);
    }
    ModelFit {
        name: spec.name,
        params: Params(params),
        chi2,
        chi2_gain: raw.chi2_gain,
        chi2_phase: raw.chi2_phase,
        n_obs,
        k,
        dof,
        p_lack_of_fit: (dof > 0).then(|| chi2_sf(chi2, dof)),
        reduced_chi2: (dof > 0).then(|| chi2 / dof as f64),
        aic,
        aicc,
        bic,
        curve: Curve {
            model: spec.name,
            scale: if spec.use_gain { th.c } else { 1.0 },
            inv_cutoff: th.g,
            damping: th.zeta,
            phase_offset_rad: th.phi0,
            latency_s: th.tau,
        },
    }
}

/// The scale `c` (`ratio` for the constant, else `scale`) with its Wald interval
/// at quantile `z`, and the implied mount angle θ₂′ = atan(c tan θ₂) for the
/// nominal θ₂ (`mount_deg`), its interval mapped (monotone) and its se by the
/// delta method.
fn push_scale_params(
    params: &mut ParamList,
    spec: &Spec,
    raw: &RawFit,
    nominal_mount_deg: f64,
    z: f64,
) {
    let th = &raw.th;
    let t2 = nominal_mount_deg.to_radians().tan();
    let mount = |r: f64| (r * t2).atan().to_degrees();
    let se = se_of(raw, P::C);
    let name = if spec.shape == Shape::Flat {
        ParamName::Ratio
    } else {
        ParamName::Scale
    };
    let p = Param::wald(th.c, se, z);
    params.push((name, p));
    // Implied mount angle θ₂′ = atan(c tan θ₂), interval mapped (monotone).
    let dm = t2 / (1.0 + th.c * th.c * t2 * t2);
    let m = Param {
        estimate: Some(mount(th.c)),
        std_err: se.map(|s| (s * dm).abs().to_degrees()),
        ci: match p.ci {
            [Some(a), Some(b)] => {
                let (ma, mb) = (mount(a), mount(b));
                [Some(ma.min(mb)), Some(ma.max(mb))]
            }
            _ => [None, None],
        },
        one_sided: false,
        fixed: false,
        at_bound: None,
    };
    params.push((ParamName::MountDeg, m));
}

/// The cutoff `fc = 1/g` (se `se_g/g²`, the profile interval in g mapped to fc)
/// and, for the second order, the damping (free with a Wald interval, at a
/// limit of the searched range without se, or fixed).
fn push_rolloff_params(
    params: &mut ParamList,
    obs: &Obs,
    spec: &Spec,
    raw: &RawFit,
    conf_level: f64,
    z: f64,
) {
    let th = &raw.th;
    let (glo, ghi, one_sided) = g_interval(obs, spec, raw, conf_level, 1.0);
    let se_g = se_of(raw, P::G);
    let p = Param {
        estimate: (!raw.at_bound && th.g > 0.0).then(|| 1.0 / th.g),
        std_err: if raw.at_bound {
            None
        } else {
            se_g.map(|s| s / (th.g * th.g))
        },
        ci: [
            Some(if ghi.is_finite() { 1.0 / ghi } else { 0.0 }),
            (glo > 0.0).then(|| 1.0 / glo),
        ],
        one_sided,
        fixed: false,
        // g = 0 is fc = ∞ (the top of fc's range), g at the grid's end the lowest fc.
        at_bound: if raw.at_bound {
            Some(Bound::Upper)
        } else if th.g * obs.f_ref >= U_MAX * (1.0 - 1e-9) {
            Some(Bound::Lower)
        } else {
            None
        },
    };
    params.push((ParamName::CutoffHz, p));
    if spec.shape == Shape::Second {
        let zeta_bound = if th.zeta <= ZETA_MIN * (1.0 + 1e-9) {
            Some(Bound::Lower)
        } else if th.zeta >= ZETA_MAX * (1.0 - 1e-9) {
            Some(Bound::Upper)
        } else {
            None
        };
        if spec.free_zeta && !raw.at_bound && zeta_bound.is_none() {
            params.push((
                ParamName::Damping,
                Param::wald(th.zeta, se_of(raw, P::Zeta), z),
            ));
        } else if spec.free_zeta && zeta_bound.is_some() {
            // At the edge of the searched range [0.05, 5]: no standard error.
            let mut p = Param::wald(th.zeta, None, z);
            p.at_bound = zeta_bound;
            params.push((ParamName::Damping, p));
        } else {
            params.push((ParamName::Damping, Param::fixed(th.zeta)));
        }
    }
}

/// The phase offset (degrees, wrapped) and the latency, each free with a Wald
/// interval at quantile `z` or fixed.
fn push_phase_params(params: &mut ParamList, obs: &Obs, spec: &Spec, raw: &RawFit, z: f64) {
    let th = &raw.th;
    if obs.free_phase0(spec) {
        let se = se_of(raw, P::Phi0).map(f64::to_degrees);
        params.push((
            ParamName::PhaseOffsetDeg,
            Param::wald(wrap_deg(th.phi0.to_degrees()), se, z),
        ));
    } else {
        params.push((
            ParamName::PhaseOffsetDeg,
            Param::fixed(th.phi0.to_degrees()),
        ));
    }
    if obs.free_tau(spec) {
        params.push((
            ParamName::LatencyS,
            Param::wald(th.tau, se_of(raw, P::Tau), z),
        ));
    } else {
        params.push((ParamName::LatencyS, Param::fixed(th.tau)));
    }
}

fn validate(points: &[RatePoint], cfg: &RateModelConfig) -> Result<(), RateModelError> {
    if points.is_empty() {
        return Err(RateModelError::NoPoints);
    }
    for (i, p) in points.iter().enumerate() {
        let index = i + 1;
        let mut vals = vec![
            ("spin_hz", p.spin_hz, true),
            ("ratio", p.ratio, false),
            ("ratio_se", p.ratio_se, true),
        ];
        if let Some(ph) = p.phase {
            vals.push(("lag_rad", ph.lag_rad, false));
            vals.push(("se_rad", ph.se_rad, true));
        }
        for (what, value, positive) in vals {
            if !value.is_finite() {
                return Err(RateModelError::NonFinite { what, index, value });
            }
            if positive && value <= 0.0 {
                return Err(RateModelError::NonPositive { what, index, value });
            }
        }
    }
    let bad = |field, value, reason| {
        Err(RateModelError::InvalidConfig {
            field,
            value,
            reason,
        })
    };
    if !(cfg.conf_level > 0.0 && cfg.conf_level < 1.0) {
        return bad("conf_level", cfg.conf_level, "must be in (0, 1)");
    }
    if !(cfg.alpha > 0.0 && cfg.alpha < 1.0) {
        return bad("alpha", cfg.alpha, "must be in (0, 1)");
    }
    if !(cfg.misfit_p > 0.0 && cfg.misfit_p < 1.0) {
        return bad("misfit_p", cfg.misfit_p, "must be in (0, 1)");
    }
    let t = cfg.nominal_mount_deg.to_radians();
    if !(cfg.nominal_mount_deg.is_finite() && t.sin().abs() > 1e-9 && t.cos().abs() > 1e-9) {
        return bad(
            "nominal_mount_deg",
            cfg.nominal_mount_deg,
            "must be finite with non-zero sine and cosine",
        );
    }
    if let Some(p) = cfg.phase_offset_rad
        && !p.is_finite()
    {
        return bad("phase_offset_rad", p, "must be finite");
    }
    if let Latency::Fixed { seconds } = cfg.latency
        && !seconds.is_finite()
    {
        return bad("latency", seconds, "must be finite");
    }
    if let Some(c) = &cfg.candidate_rates_hz
        && let Some(&v) = c.iter().find(|v| !(v.is_finite() && **v > 0.0))
    {
        return bad(
            "candidate_rates_hz",
            v,
            "every candidate must be finite and > 0",
        );
    }
    Ok(())
}

/// The latency rule (module docs): the latency the fits use (fixed or free, never
/// [`Latency::Auto`]) on phases at `phase_rates` distinct rates, and what it did.
fn resolve_latency(cfg: &RateModelConfig, phase_rates: usize) -> (Latency, LatencyUse) {
    let known_offset = cfg.phase_offset_rad.is_some();
    let need = MIN_PHASE_RATES_FOR_LATENCY - usize::from(known_offset);
    let zero = Latency::Fixed { seconds: 0.0 };
    let used = |mode, seconds, reason| LatencyUse {
        mode,
        seconds,
        reason,
    };
    match cfg.latency {
        Latency::Fixed { seconds } => (
            cfg.latency,
            used(
                LatencyMode::Fixed,
                Some(seconds),
                LatencyReason::Given { seconds },
            ),
        ),
        Latency::Free => (
            Latency::Free,
            used(
                LatencyMode::Estimated,
                None,
                LatencyReason::AsAsked { phase_rates },
            ),
        ),
        Latency::Auto if phase_rates == 0 => (
            zero,
            used(LatencyMode::AssumedZero, Some(0.0), LatencyReason::NoPhases),
        ),
        Latency::Auto if phase_rates >= need => (
            Latency::Free,
            used(
                LatencyMode::Estimated,
                None,
                LatencyReason::Identifiable {
                    phase_rates,
                    need,
                    known_offset,
                },
            ),
        ),
        Latency::Auto => (
            zero,
            used(
                LatencyMode::AssumedZero,
                Some(0.0),
                LatencyReason::TooFewPhaseRates { phase_rates, need },
            ),
        ),
    }
}

fn make_obs(points: &[RatePoint], cfg: &RateModelConfig) -> Obs {
    let mut o = Obs {
        f: Vec::new(),
        r: Vec::new(),
        wr: Vec::new(),
        pf: Vec::new(),
        pv: Vec::new(),
        wp: Vec::new(),
        f_ref: points.iter().map(|p| p.spin_hz).fold(0.0, f64::max),
        phase0: cfg.phase_offset_rad,
        latency: cfg.latency,
    };
    for p in points {
        o.f.push(p.spin_hz);
        o.r.push(p.ratio);
        o.wr.push(1.0 / (p.ratio_se * p.ratio_se));
        if let Some(ph) = p.phase {
            o.pf.push(p.spin_hz);
            o.pv.push(ph.lag_rad);
            o.wp.push(1.0 / (ph.se_rad * ph.se_rad));
        }
    }
    o.latency = resolve_latency(cfg, distinct(&o.pf)).0;
    o
}

fn distinct(xs: &[f64]) -> usize {
    let mut v: Vec<f64> = xs.to_vec();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs());
    v.len()
}

fn spec(name: ModelName, free_zeta: bool) -> Spec {
    let (shape, scaled) = match name {
        ModelName::Constant => (Shape::Flat, true),
        ModelName::FirstOrder => (Shape::First, false),
        ModelName::SecondOrder => (Shape::Second, false),
        ModelName::FirstOrderScaled => (Shape::First, true),
    };
    Spec {
        name,
        shape,
        scaled,
        free_zeta,
        use_gain: true,
        use_phase: true,
    }
}

/// Fit one model to the points (no verdict). `None` when the model has more free
/// parameters than observations.
///
/// # Errors
/// [`RateModelError`] for invalid points or configuration.
pub fn fit_model(
    points: &[RatePoint],
    name: ModelName,
    free_damping: bool,
    cfg: &RateModelConfig,
) -> Result<Option<ModelFit>, RateModelError> {
    validate(points, cfg)?;
    let obs = make_obs(points, cfg);
    let sp = spec(name, free_damping && name == ModelName::SecondOrder);
    if obs.k(&sp) > obs.n_obs(&sp) {
        return Ok(None);
    }
    let raw = fit_raw(&obs, &sp);
    Ok(Some(build_fit(&obs, &sp, &raw, cfg)))
}

/// The boundary likelihood-ratio test: `Λ = max(0, χ²₀ − χ²₁)/s²`,
/// `p = ½ P(χ²₁ > Λ)` (`Λ > 0`), 1 at `Λ = 0` (Self & Liang 1987).
pub fn boundary_lrt(chi2_null: f64, chi2_alt: f64, scale: f64) -> BoundaryLrt {
    let lam = ((chi2_null - chi2_alt).max(0.0) / scale).max(0.0);
    // Rounding can leave a tiny positive Λ at the boundary; treat it as 0.
    let lam = if lam <= 1e-10 * (1.0 + chi2_null / scale) {
        0.0
    } else {
        lam
    };
    let p_value = if lam == 0.0 {
        1.0
    } else {
        0.5 * chi2_sf(lam, 1)
    };
    BoundaryLrt {
        statistic: lam,
        p_value,
        scale,
    }
}

fn label(gain: bool, phase: bool) -> Evidence {
    match (gain, phase) {
        (true, false) => Evidence::Gain,
        (false, true) => Evidence::Phase,
        _ => Evidence::Both,
    }
}

/// The roll-off model the verdict reports, and how the rule chose it.
#[derive(Debug, Clone)]
struct RolloffPick<'a> {
    /// The chosen model.
    best: &'a ModelFit,
    /// The least-AICc eligible roll-off model.
    least: ModelName,
    /// Eligible roll-off models within ΔAICc ≤ 2 of the least.
    within: usize,
    /// Roll-off models left out because a parameter is at a bound.
    excluded: Vec<ModelName>,
}

/// The roll-off model to report: of the roll-off models without a parameter at a bound,
/// those within ΔAICc ≤ 2 of the least AICc, and of these the one with the fewest
/// parameters (then the least AICc); Burnham & Anderson §2.6.
fn best_rolloff(a: &RateAnalysis) -> Option<RolloffPick<'_>> {
    let roll = || {
        a.models
            .iter()
            .filter(|m| m.name.is_rolloff() && !m.at_bound())
    };
    let least = roll().min_by(|x, y| x.criterion().total_cmp(&y.criterion()))?;
    let min = least.criterion();
    let near = || roll().filter(|m| m.criterion() <= min + 2.0);
    let best = near().min_by(|x, y| x.k.cmp(&y.k).then(x.criterion().total_cmp(&y.criterion())))?;
    Some(RolloffPick {
        best,
        least: least.name,
        within: near().count(),
        excluded: a
            .models
            .iter()
            .filter(|m| m.name.is_rolloff() && m.at_bound())
            .map(|m| m.name)
            .collect(),
    })
}

impl RolloffPick<'_> {
    /// The choice as a typed value.
    fn choice(&self) -> RolloffChoice {
        RolloffChoice {
            model: self.best.name,
            k: self.best.k,
            least: self.least,
            within: self.within,
            excluded: self.excluded.clone(),
        }
    }
}

/// The best model of the misfit check and of the χ² rescaling: the least AICc of the
/// fitted models without a parameter at a bound.
fn best_model(a: &RateAnalysis) -> Option<&ModelFit> {
    a.models
        .iter()
        .filter(|m| !m.at_bound())
        .min_by(|x, y| x.criterion().total_cmp(&y.criterion()))
}

/// What the verdict rule of the module docs found, with the numbers its
/// reason quotes ([`decision`] computes it, [`verdict`] types it).
enum Decision<'a> {
    /// Data at one spin rate.
    OneRate,
    /// `constant` or `first_order_scaled` could not be fitted.
    TooFewObservations,
    /// The best model does not fit ([`misfit`]).
    Misfit(Box<Misfit>),
    /// The constant is rejected against `first_order_scaled`.
    Rolloff {
        lrt: BoundaryLrt,
        /// The roll-off model to report ([`best_rolloff`]).
        choice: RolloffPick<'a>,
        evidence: Evidence,
        /// Whether phases were fitted.
        has_phase: bool,
    },
    /// The constant is rejected, but every roll-off model has a parameter at a bound.
    NoEligibleRolloff { lrt: BoundaryLrt },
    /// The constant fits, and a first-order roll-off alone fits worse by
    /// `Δχ² = delta_chi2 > q2`.
    ConstantBeatsRolloff {
        lrt: BoundaryLrt,
        delta_chi2: f64,
        /// The χ²₁ quantile `z²` at the confidence level.
        q2: f64,
        /// The constant's R.
        ratio: Option<f64>,
        /// The constant's implied mount angle (degrees).
        mount_deg: Option<f64>,
        evidence: Evidence,
        /// `first_order_scaled`'s cutoff.
        cutoff: Option<&'a Param>,
    },
    /// The constant fits and its R is consistent with 1.
    RatioIsOne {
        lrt: BoundaryLrt,
        ratio: f64,
        evidence: Evidence,
        /// `first_order_scaled`'s cutoff.
        cutoff: Option<&'a Param>,
    },
    /// No roll-off is detected, but none is excluded.
    NotResolved {
        lrt: BoundaryLrt,
        /// Whether the constant fits (no significant lack of fit).
        constant_fits: bool,
        /// `first_order_scaled`'s cutoff.
        cutoff: Option<&'a Param>,
    },
}

/// The data channel of a separate evidence test.
#[derive(Clone, Copy, PartialEq)]
enum Channel {
    /// The ratios only.
    Gain,
    /// The phase lags only.
    Phase,
}

/// The boundary test of the constant against a roll-off on one channel alone
/// (gain: `first_order_scaled`; phase: `first_order`): significant at `alpha`?
fn channel_rejects_constant(obs: &Obs, channel: Channel, s2: f64, alpha: f64) -> bool {
    let (use_gain, use_phase) = (channel == Channel::Gain, channel == Channel::Phase);
    let mut c = spec(ModelName::Constant, false);
    let mut r = spec(
        if use_gain {
            ModelName::FirstOrderScaled
        } else {
            ModelName::FirstOrder
        },
        false,
    );
    c.use_gain = use_gain;
    c.use_phase = use_phase;
    r.use_gain = use_gain;
    r.use_phase = use_phase;
    if obs.n_obs(&r) < obs.k(&r) + 1 || obs.n_obs(&r) == 0 {
        return false;
    }
    let (rc, rr) = (fit_raw(obs, &c), fit_raw(obs, &r));
    boundary_lrt(rc.chi2, rr.chi2, s2).p_value < alpha
}

/// [`Evidence::Gain`] when no phases were fitted, else `with_phase()`.
fn gain_or(obs: &Obs, with_phase: impl FnOnce() -> Evidence) -> Evidence {
    if obs.pf.is_empty() {
        Evidence::Gain
    } else {
        with_phase()
    }
}

/// The verdict rule of the module docs at scale `s2`, as typed values.
fn decision<'a>(a: &'a RateAnalysis, obs: &Obs, cfg: &RateModelConfig, s2: f64) -> Decision<'a> {
    if a.n_rates < 2 {
        return Decision::OneRate;
    }
    let (Some(cst), Some(sc)) = (
        a.model(ModelName::Constant),
        a.model(ModelName::FirstOrderScaled),
    ) else {
        return Decision::TooFewObservations;
    };
    let lrt = boundary_lrt(cst.chi2, sc.chi2, s2);
    let q2 = {
        let z = std_normal().inverse_cdf(0.5 + cfg.conf_level / 2.0);
        z * z
    };
    let has_phase = !obs.pf.is_empty();
    if lrt.p_value < cfg.alpha {
        // A roll-off model at a bound is not the verdict's model.
        let Some(choice) = best_rolloff(a) else {
            return Decision::NoEligibleRolloff { lrt };
        };
        // Evidence: separate gain-only and phase-only tests.
        let evidence = gain_or(obs, || {
            label(
                channel_rejects_constant(obs, Channel::Gain, s2, cfg.alpha),
                channel_rejects_constant(obs, Channel::Phase, s2, cfg.alpha),
            )
        });
        return Decision::Rolloff {
            lrt,
            choice,
            evidence,
            has_phase,
        };
    }
    let cutoff = sc.params.get(ParamName::CutoffHz);
    let constant_fits = cst
        .p_lack_of_fit
        .is_none_or(|_| chi2_sf(cst.chi2 / s2, cst.dof) >= cfg.alpha);
    let r = cst
        .params
        .get(ParamName::Ratio)
        .and_then(|p| p.estimate.zip(p.std_err));
    let z = std_normal().inverse_cdf(0.5 + cfg.conf_level / 2.0);
    if constant_fits {
        if let Some(fo) = a.model(ModelName::FirstOrder) {
            let d = (fo.chi2 - cst.chi2) / s2;
            if d > q2 {
                let dg = (fo.chi2_gain - cst.chi2_gain) / s2;
                let dp = (fo.chi2_phase - cst.chi2_phase) / s2;
                return Decision::ConstantBeatsRolloff {
                    lrt,
                    delta_chi2: d,
                    q2,
                    ratio: r.map(|r| r.0),
                    mount_deg: cst.params.get(ParamName::MountDeg).and_then(|p| p.estimate),
                    evidence: gain_or(obs, || label(dg > q2, dp > q2)),
                    cutoff,
                };
            }
        }
        if let Some((rv, rse)) = r
            && (rv - 1.0).abs() <= z * rse * s2.sqrt()
        {
            return Decision::RatioIsOne {
                lrt,
                ratio: rv,
                evidence: gain_or(obs, || Evidence::Both),
                cutoff,
            };
        }
    }
    Decision::NotResolved {
        lrt,
        constant_fits,
        cutoff,
    }
}

/// The verdict rule of the module docs at scale `s2`.
fn decide(a: &RateAnalysis, obs: &Obs, cfg: &RateModelConfig, s2: f64) -> Verdict {
    verdict(decision(a, obs, cfg, s2), s2 != 1.0)
}

/// The [`Verdict`] of a decision: its explanation, model, evidence, test and reason.
fn verdict(d: Decision, rescaled: bool) -> Verdict {
    let (explanation, model, evidence, lrt) = match &d {
        Decision::OneRate | Decision::TooFewObservations => {
            (Explanation::Undecided, None, None, None)
        }
        Decision::Misfit(m) => (
            Explanation::Misfit,
            Some(m.model),
            Some(m.failing.evidence()),
            None,
        ),
        Decision::Rolloff {
            lrt,
            choice,
            evidence,
            ..
        } => (
            Explanation::Rolloff,
            Some(choice.best.name),
            Some(*evidence),
            Some(*lrt),
        ),
        Decision::ConstantBeatsRolloff { lrt, evidence, .. }
        | Decision::RatioIsOne { lrt, evidence, .. } => (
            Explanation::Constant,
            Some(ModelName::Constant),
            Some(*evidence),
            Some(*lrt),
        ),
        Decision::NotResolved { lrt, .. } | Decision::NoEligibleRolloff { lrt } => {
            (Explanation::Undecided, None, None, Some(*lrt))
        }
    };
    Verdict {
        explanation,
        model,
        reason: verdict_reason(d),
        evidence,
        rescaled,
        lrt,
    }
}

/// The reason of a decision, with the numbers its sentence quotes.
fn verdict_reason(d: Decision) -> VerdictReason {
    match d {
        Decision::Misfit(m) => VerdictReason::Misfit(m),
        Decision::NoEligibleRolloff { lrt } => VerdictReason::NoEligibleRolloff { lrt },
        Decision::OneRate => VerdictReason::OneRate,
        Decision::TooFewObservations => VerdictReason::TooFewObservations,
        Decision::Rolloff {
            lrt,
            choice,
            has_phase,
            ..
        } => VerdictReason::Rolloff {
            lrt,
            cutoff: choice.best.params.get(ParamName::CutoffHz).copied(),
            choice: choice.choice(),
            has_phase,
        },
        Decision::ConstantBeatsRolloff {
            lrt,
            delta_chi2,
            q2,
            ratio,
            mount_deg,
            cutoff,
            ..
        } => VerdictReason::ConstantBeatsRolloff {
            lrt,
            delta_chi2,
            q2,
            ratio,
            mount_deg,
            cutoff: cutoff.copied(),
        },
        Decision::RatioIsOne {
            lrt, ratio, cutoff, ..
        } => VerdictReason::RatioIsOne {
            lrt,
            ratio,
            cutoff: cutoff.copied(),
        },
        Decision::NotResolved {
            lrt,
            constant_fits,
            cutoff,
        } => VerdictReason::NotResolved {
            lrt,
            constant_fits,
            cutoff: cutoff.copied(),
        },
    }
}

/// The misfit check of the verdict rule: with data at two or more rates, the best model
/// ([`best_model`]) whose lack-of-fit p is below `cfg.misfit_p`, with its standardized
/// residuals and what to try.
fn misfit(a: &RateAnalysis, obs: &Obs, cfg: &RateModelConfig) -> Option<Misfit> {
    if a.n_rates < 2 {
        return None;
    }
    let best = best_model(a)?;
    let p = best.p_lack_of_fit.filter(|p| *p < cfg.misfit_p)?;
    let c = &best.curve;
    let mut worst: Vec<Residual> = obs
        .f
        .iter()
        .zip(&obs.r)
        .zip(&obs.wr)
        .map(|((&f, r), w)| Residual {
            spin_hz: f,
            part: Evidence::Gain,
            z: (r - c.gain(f)) * w.sqrt(),
        })
        .chain(
            obs.pf
                .iter()
                .zip(&obs.pv)
                .zip(&obs.wp)
                .map(|((&f, v), w)| Residual {
                    spin_hz: f,
                    part: Evidence::Phase,
                    z: (v - c.phase(f)) * w.sqrt(),
                }),
        )
        .filter(|r| r.z.is_finite())
        .collect();
    worst.sort_by(|x, y| y.z.abs().total_cmp(&x.z.abs()));
    worst.truncate(3);
    let mut m = Misfit {
        model: best.name,
        p_lack_of_fit: p,
        threshold: cfg.misfit_p,
        chi2_gain: best.chi2_gain,
        n_gain: obs.f.len(),
        chi2_phase: best.chi2_phase,
        n_phase: obs.pf.len(),
        worst,
        failing: FailingParts::Together,
        hints: Vec::new(),
    };
    m.failing = failing_parts(&m);
    m.hints = misfit_hints(&m, obs);
    Some(m)
}

/// Which parts fail alone: a part fails when `P(χ²_n > χ²_part) < misfit_p` for its
/// number of observations.
fn failing_parts(m: &Misfit) -> FailingParts {
    let fails = |chi2: f64, n: usize| n > 0 && chi2_sf(chi2, n) < m.threshold;
    match (fails(m.chi2_gain, m.n_gain), fails(m.chi2_phase, m.n_phase)) {
        (true, false) => FailingParts::Gain,
        (false, true) => FailingParts::Phase,
        (true, true) => FailingParts::Each,
        (false, false) => FailingParts::Together,
    }
}

/// What to try when the best model does not fit.
fn misfit_hints(m: &Misfit, obs: &Obs) -> Vec<MisfitHint> {
    let mut h = Vec::new();
    if !obs.pf.is_empty() && obs.latency != Latency::Free {
        h.push(MisfitHint::ReadoutDelay);
    }
    if m.model != ModelName::SecondOrder {
        h.push(MisfitHint::SecondOrder);
    }
    if m.failing.evidence() != Evidence::Gain && !obs.pf.is_empty() {
        h.push(MisfitHint::RollReference);
    }
    h.push(MisfitHint::TimeUnit);
    h
}

fn next_rate(a: &RateAnalysis, obs: &Obs, cfg: &RateModelConfig) -> Option<NextRate> {
    let cst = a.model(ModelName::Constant)?;
    let roll = best_rolloff(a).map_or_else(
        || {
            a.models
                .iter()
                .filter(|m| m.name.is_rolloff())
                .min_by(|x, y| x.criterion().total_cmp(&y.criterion()))
        },
        |c| Some(c.best),
    )?;
    let sg =
        crate::outliers::median(&mut obs.wr.iter().map(|w| 1.0 / w.sqrt()).collect::<Vec<_>>());
    let sp = (!obs.wp.is_empty()).then(|| {
        crate::outliers::median(&mut obs.wp.iter().map(|w| 1.0 / w.sqrt()).collect::<Vec<_>>())
    });
    let rates = cfg.candidate_rates_hz.clone().unwrap_or_else(|| {
        let fmin = obs.f.iter().cloned().fold(f64::INFINITY, f64::min) / 4.0;
        let fmax = obs.f_ref * 4.0;
        (0..25)
            .map(|i| fmin * (fmax / fmin).powf(i as f64 / 24.0))
            .collect()
    });
    let candidates: Vec<Candidate> = rates
        .iter()
        .map(|&f| {
            let dg = (cst.curve.gain(f) - roll.curve.gain(f)) / sg;
            let mut d = dg * dg;
            if let Some(sp) = sp {
                let dp = (cst.curve.phase(f) - roll.curve.phase(f)) / sp;
                d += dp * dp;
            }
            Candidate {
                spin_hz: f,
                delta_chi2: d,
            }
        })
        .filter(|c| c.delta_chi2.is_finite())
        .collect();
    let best = candidates
        .iter()
        .max_by(|x, y| x.delta_chi2.total_cmp(&y.delta_chi2))?;
    Some(NextRate {
        models: [cst.name, roll.name],
        best_hz: best.spin_hz,
        best_delta_chi2: best.delta_chi2,
        candidates: candidates.clone(),
    })
}

/// Fit every model, test constant against roll-off and give the verdict (module docs).
///
/// # Errors
/// [`RateModelError`] for no points, non-finite values, non-positive rates or standard
/// errors, or an invalid configuration. Never a NaN in a result.
pub fn analyze(
    points: &[RatePoint],
    cfg: &RateModelConfig,
) -> Result<RateAnalysis, RateModelError> {
    validate(points, cfg)?;
    let obs = make_obs(points, cfg);
    let n_rates = distinct(&obs.f);
    let mut models = Vec::new();
    let mut skipped = Vec::new();
    // Butterworth first; free damping only with ≥ 4 rates and ≥ 2 residual dof left.
    let bw = spec(ModelName::SecondOrder, false);
    let fz = spec(ModelName::SecondOrder, true);
    let free_z = n_rates >= 4 && obs.n_obs(&fz) >= obs.k(&fz) + 2;
    for sp in [
        spec(ModelName::Constant, false),
        spec(ModelName::FirstOrder, false),
        if free_z { fz } else { bw },
        spec(ModelName::FirstOrderScaled, false),
    ] {
        let (n, k) = (obs.n_obs(&sp), obs.k(&sp));
        if k > n || (sp.shape != Shape::Flat && n_rates < 1) {
            skipped.push((sp.name, SkipReason::TooFewObservations { k, n }));
            continue;
        }
        let raw = fit_raw(&obs, &sp);
        models.push(build_fit(&obs, &sp, &raw, cfg));
    }
    let mut a = RateAnalysis {
        n_rates,
        has_phase: !obs.pf.is_empty(),
        models,
        skipped,
        verdict: Verdict {
            explanation: Explanation::Undecided,
            model: None,
            reason: VerdictReason::OneRate,
            evidence: None,
            rescaled: false,
            lrt: None,
        },
        verdict_without_rescaling: None,
        rescaled_verdict: None,
        latency: resolve_latency(cfg, distinct(&obs.pf)).1,
        next_rate: None,
    };
    let plain = decide(&a, &obs, cfg, 1.0);
    // Rescale when the best model's lack of fit is significant.
    let s2 = match best_model(&a) {
        Some(b) if b.p_lack_of_fit.is_some_and(|p| p < cfg.alpha) => {
            b.reduced_chi2.unwrap_or(1.0).max(1.0)
        }
        _ => 1.0,
    };
    let rescaled = (s2 > 1.0).then(|| decide(&a, &obs, cfg, s2));
    if let Some(m) = misfit(&a, &obs, cfg) {
        a.verdict = verdict(Decision::Misfit(Box::new(m)), false);
        a.rescaled_verdict = rescaled;
    } else if let Some(r) = rescaled {
        a.verdict = r;
        a.verdict_without_rescaling = Some(plain);
    } else {
        a.verdict = plain;
    }
    if a.verdict.explanation == Explanation::Undecided {
        a.next_rate = next_rate(&a, &obs, cfg);
    }
    Ok(a)
}

/// Profile χ² of `name` at fixed cutoff `fc_hz` (∞ allowed: no roll-off), minimised over
/// the other parameters (for plots and checks of the profile interval).
///
/// # Errors
/// As [`analyze`].
pub fn profile_chi2_at(
    points: &[RatePoint],
    name: ModelName,
    fc_hz: f64,
    cfg: &RateModelConfig,
) -> Result<f64, RateModelError> {
    validate(points, cfg)?;
    let obs = make_obs(points, cfg);
    let sp = spec(name, false);
    let g = if fc_hz.is_infinite() {
        0.0
    } else {
        1.0 / fc_hz
    };
    Ok(profile_chi2(&obs, &sp, g))
}
