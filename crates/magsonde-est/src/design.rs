//! Experiment design for the calibration lines of ARL-MR-524 (pure math, no RNG).
//!
//! A *design* is the list of angles θm at which the N records of a
//! calibration are taken. Both lines of [`crate::calib`] use the same angles:
//!
//! ```text
//! average_i   = b + s_avg · xᵢ,   xᵢ = cos θmᵢ          (s_avg = Sf₁ |M| cos θ₂)
//! amplitude_i = c + s_amp · zᵢ,   zᵢ = |sin θmᵢ|        (s_amp = Sf₂ |M| sin θ₂)
//! ```
//!
//! # Information matrix and predicted standard errors
//!
//! With independent record errors of variance σ², the Fisher information of
//! a line with rows fᵢ = (1, xᵢ) is `M = Σ fᵢfᵢᵀ / σ²` and the least-squares
//! covariance is `M⁻¹`, so
//!
//! ```text
//! Var ŝ = σ² / Sxx,   Var ĉ = σ² Σxᵢ² / (n Sxx),   Sxx = Σ (xᵢ − x̄)²
//! ```
//!
//! Quantization of the recorded values with step Δ (the LSB) is treated by
//! Sheppard's correction, σ²_eff = σ² + Δ²/12; this is exact only when the
//! noise is large against Δ (Widrow's quantization theorem) — the Monte Carlo
//! check of `magsonde design` shows where it fails.
//!
//! The scale factors follow by the delta method (they are linear in one slope):
//! `se(Sf_avg) = se(ŝ_avg)/(|M| |cos θ₂|)`, `se(Sf_amp) = se(ŝ_amp)/(|M| sin θ₂)`.
//! For the orthogonal sensor (Eq 3) the bias is the mean of the averages,
//! `se(b̂) = σ/√n`.
//!
//! # Criteria for the joint problem
//!
//! The parameter vector is (b, s_avg, c, s_amp); the two lines are fitted to
//! different responses, so the joint information is block diagonal,
//! `M = diag(M_avg, M_amp)` (for the orthogonal sensor `M_avg = n/σ²`, the
//! intercept only).
//!
//! - **D-optimality** maximises `log det M = log det M_avg + log det M_amp`
//!   (the volume of the joint confidence ellipsoid; invariant to the units of
//!   the parameters).
//! - **A-optimality** minimises the sum of the variances of the quantities a
//!   user calibrates, all in output units (bits): `Var b̂ + Var(|M| Sf_avg) +
//!   Var(|M| Sf_amp)`, i.e. `Var b̂ + Var ŝ_avg / cos²θ₂ + Var ŝ_amp / sin²θ₂`
//!   (for the orthogonal sensor the middle term is absent).
//!
//! Exact N-record designs over a grid of candidate angles are found by
//! Fedorov's exchange algorithm (Atkinson, Donev & Tobias 2007, §12.4): from
//! each of [`EXCHANGE_STARTS`] deterministic starting designs (one spread
//! evenly over the grid, the others scattered), repeatedly make the single
//! swap (design point → candidate) that improves the criterion most, until no
//! swap improves it. It is hand-written because no Rust crate provides optimal
//! design; each swap is O(1) through the sufficient statistics
//! (n, Σx, Σx², Σz, Σz²). An exchange finds a local optimum, so the best over the
//! starts is kept; the tests check it against exhaustive enumeration and against the closed
//! forms: for one straight line on [−1, 1] the D- and A-optimal design puts
//! half the points at each end (Kiefer & Wolfowitz 1960); for the inclined
//! sensor's joint D-criterion the approximate optimum is one third each at
//! θm = 0°, 90°, 180° (maximise w(1 − w)² for the weight w at 90°).
//!
//! # Curvature power
//!
//! To test a quadratic term δ·x² in a line, the line is refitted with rows
//! (1, x, x²) and the t-test of the quadratic coefficient at level α is used;
//! t² follows a noncentral F(1, n − 3, λ) with
//!
//! ```text
//! λ = δ² · x_qᵀ (I − H) x_q / σ²,   x_q = (x₁², …, x_n²),   H = X (XᵀX)⁻¹ Xᵀ, X = [1, x]
//! power = P(F'(1, n − 3, λ) > F_{1−α}(1, n − 3))
//! ```
//!
//! The noncentral F distribution function is computed as its Poisson mixture
//! of regularized incomplete beta functions, and noncentral χ² as the
//! Poisson mixture of regularized gamma functions (Johnson, Kotz &
//! Balakrishnan 1995, ch. 29–30); statrs has neither.
//!
//! # Eq 4 against Eq 5
//!
//! If Eq 5 holds with R = Sf₂/Sf₁ ≠ 1, the ratio test of [`crate::calib`]
//! (t = (R̂ − 1)/se(R̂), delta-method se, Welch–Satterthwaite df ν) rejects
//! R = 1 with power `P(|T'_{ν,δ}| > t_{1−α/2,ν})`, T' noncentral t with
//! `δ = (R − 1)/se(R)` and
//! `se(R)² = R² (Var ŝ_amp/s_amp² + Var ŝ_avg/s_avg²)` at the truth
//! ([`ratio_test_power`], [`nct_cdf`]). The normal approximation
//! `Φ(δ − z) + Φ(−δ − z)` is kept as [`ratio_power_normal`]; it ignores that
//! se(R̂) is estimated and is a little optimistic for small N.
//!
//! # Records with their own errors
//!
//! When the record errors come from a time-series model (a scenario's
//! per-sample noise, ADC, filter and reductions) they differ between the two
//! lines and with the angle: (max − min)/2 has a noise bias that is largest
//! at θm = 0°/180° and a spread that depends on the amplitude.
//! [`record_sd_theory`] gives the record σ where a closed form exists (the
//! mean of N samples: (σ² + Δ²/12)/N); [`predict_records`] predicts the se
//! and the bias of every estimate from per-record sd and mean errors (the
//! sandwich covariance of least squares), with the uncertainty a pilot
//! simulation leaves in them.
//!
//! # Frequency plan
//!
//! At spin rates f₁ … f_K the ratio is estimated with se_k. A first-order
//! roll-off with cutoff f_c predicts R(f) = 1/√(1 + (f/f_c)²); a mount error
//! predicts a constant R. The test of constancy is
//! `Q = Σ (R̂_k − R̄_w)² / se_k²` (R̄_w the inverse-variance weighted mean),
//! χ²_{K−1} under a constant ratio; under the roll-off it is noncentral
//! χ²_{K−1}(λ) with `λ = Σ (R_k − R̄_w)²/se_k²` at the true R_k. `magsonde design`
//! plans at least [`MIN_PLAN_RATES`] = 3 rates, the fewest from which the default
//! frequency analysis ([`crate::rate_models`], latency auto) estimates the read-out delay
//! and still tests lack of fit ([`MIN_PLAN_RATES_REASON`]).
//!
//! # Example: the report's table-2 angles against the D-optimal design
//!
//! ```
//! use magsonde_est::calib::SensorGeometry;
//! use magsonde_est::design::{Criterion, DesignConfig, angle_grid, optimal_design, predict};
//!
//! let cfg = DesignConfig {
//!     geometry: SensorGeometry::Inclined { mount_deg: 75.0 },
//!     field: 0.46,
//!     sigma: 0.5,
//!     lsb: 1.0,
//!     amplitude_sigma: None,
//! };
//! let table2 = [180.0, 0.0, 180.0, 0.0, 343.7, 17.4, 238.8, 256.6, 190.1, 196.8, 214.1, 14.6];
//! let report = predict(&cfg, &table2)?;
//! let d = optimal_design(&cfg, 12, &angle_grid(1.0)?, Criterion::D)?;
//! assert!(d.prediction.log_det > report.log_det);
//! assert!(d.prediction.se_sf_amp < report.se_sf_amp);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # References
//!
//! - A. C. Atkinson, A. N. Donev, R. D. Tobias (2007), *Optimum Experimental
//!   Designs, with SAS*, Oxford University Press (ch. 9–12).
//! - J. Kiefer, J. Wolfowitz (1960), "The equivalence of two extremum
//!   problems", *Canadian J. Math.* 12, 363–366.
//! - F. Pukelsheim (1993), *Optimal Design of Experiments*, Wiley.
//! - A. A. Thompson (2002), *A Procedure for Calibrating Magnetic Sensors*,
//!   ARL-MR-524 (§5: equal groups at the extremes, interior points for curvature).
//! - N. L. Johnson, S. Kotz, N. Balakrishnan (1995), *Continuous Univariate
//!   Distributions*, vol. 2, Wiley.

use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF, FisherSnedecor, Normal, StudentsT};
use statrs::function::beta::beta_reg;
use statrs::function::gamma::{gamma_ur, ln_gamma};
use thiserror::Error;

use crate::calib::SensorGeometry;

/// Relative size under which a variance or determinant counts as zero
/// (a singular design).
pub const SINGULAR_RTOL: f64 = 1e-12;

/// Why a design quantity could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// An input value is invalid.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The design does not identify the model (e.g. all angles give the same regressor).
    #[error("singular design: {0}")]
    Singular(String),
}

/// Model and noise of a calibration design problem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DesignConfig {
    /// Sensor geometry (orthogonal: Eq 3; inclined: Eq 4/5).
    pub geometry: SensorGeometry,
    /// Field magnitude |M| (field units, > 0).
    pub field: f64,
    /// Record-level noise standard deviation σ of the average, and of the
    /// amplitude unless `amplitude_sigma` is given (output units, ≥ 0).
    pub sigma: f64,
    /// Quantization step Δ of the recorded values (output units, ≥ 0; 0 when
    /// the quantization is already in `sigma`, as for a per-sample ADC mapped
    /// by [`record_sd_theory`]).
    pub lsb: f64,
    /// Record-level σ of the amplitude when it differs from the average's
    /// (e.g. (max − min)/2 of a time series, see [`record_sd_theory`]);
    /// `None`: the same as `sigma`.
    pub amplitude_sigma: Option<f64>,
}

impl DesignConfig {
    /// Validate the configuration.
    ///
    /// # Errors
    /// [`DesignError::InvalidInput`] for a non-finite or out-of-range value or
    /// a zero effective variance.
    pub fn validate(&self) -> Result<(), DesignError> {
        if !(self.field.is_finite() && self.field > 0.0) {
            return Err(DesignError::InvalidInput(format!(
                "field is {}; expected a finite number > 0",
                self.field
            )));
        }
        for (what, v) in [
            ("sigma", self.sigma),
            ("lsb", self.lsb),
            ("amplitude sigma", self.amplitude_sigma.unwrap_or(0.0)),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DesignError::InvalidInput(format!(
                    "{what} is {v}; expected a finite number >= 0"
                )));
            }
        }
        if self.variance() <= 0.0 || self.variance_amplitude() <= 0.0 {
            return Err(DesignError::InvalidInput(
                "sigma and lsb are both 0: the predicted errors are all zero".into(),
            ));
        }
        if let SensorGeometry::Inclined { mount_deg } = self.geometry {
            let (s, c) = mount_deg.to_radians().sin_cos();
            if !mount_deg.is_finite() || s.abs() < 1e-6 || c.abs() < 1e-6 {
                return Err(DesignError::InvalidInput(format!(
                    "mount angle is {mount_deg}°; an inclined sensor needs non-zero sine and cosine"
                )));
            }
        }
        Ok(())
    }

    /// Effective record variance of the average, σ² + Δ²/12 (Sheppard's correction).
    pub fn variance(&self) -> f64 {
        self.sigma * self.sigma + self.lsb * self.lsb / 12.0
    }

    /// Effective record variance of the amplitude, σ_amp² + Δ²/12.
    pub fn variance_amplitude(&self) -> f64 {
        let s = self.amplitude_sigma.unwrap_or(self.sigma);
        s * s + self.lsb * self.lsb / 12.0
    }

    /// Record variance of `line`.
    pub fn variance_of(&self, line: Line) -> f64 {
        match line {
            Line::Average => self.variance(),
            Line::Amplitude => self.variance_amplitude(),
        }
    }

    fn mount_sin_cos(&self) -> (f64, f64) {
        match self.geometry {
            SensorGeometry::Orthogonal => (1.0, 0.0),
            SensorGeometry::Inclined { mount_deg } => {
                let (s, c) = mount_deg.to_radians().sin_cos();
                (s.abs(), c)
            }
        }
    }
}

/// The two design criteria.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// Maximise log det of the joint information matrix.
    D,
    /// Minimise Var b̂ + Var(|M| Sf_avg) + Var(|M| Sf_amp) (bits²).
    A,
}

/// Sufficient statistics of a design (updated in O(1) per exchange).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Sums {
    n: f64,
    sx: f64,
    sxx: f64,
    sz: f64,
    szz: f64,
}

impl Sums {
    fn add(&mut self, angle_deg: f64, sign: f64) {
        let (s, c) = angle_deg.to_radians().sin_cos();
        let z = s.abs();
        self.n += sign;
        self.sx += sign * c;
        self.sxx += sign * c * c;
        self.sz += sign * z;
        self.szz += sign * z * z;
    }

    fn of(angles: &[f64]) -> Self {
        let mut s = Sums::default();
        for &a in angles {
            s.add(a, 1.0);
        }
        s
    }

    /// Centred sums of squares (Sxx, Szz).
    fn centred(&self) -> (f64, f64) {
        (
            (self.sxx - self.sx * self.sx / self.n).max(0.0),
            (self.szz - self.sz * self.sz / self.n).max(0.0),
        )
    }
}

/// Predicted standard errors and criteria of one design.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prediction {
    /// Number of records.
    pub n: usize,
    /// se of the bias b̂ (output units).
    pub se_bias: f64,
    /// se of the average-line slope ŝ_avg (inclined only).
    pub se_slope_avg: Option<f64>,
    /// se of the amplitude-line slope ŝ_amp.
    pub se_slope_amp: f64,
    /// se of Sf_avg (inclined only).
    pub se_sf_avg: Option<f64>,
    /// se of Sf_amp.
    pub se_sf_amp: f64,
    /// log det of the joint information matrix (D-criterion; larger is better).
    pub log_det: f64,
    /// A-criterion Var b̂ + Var(|M| Sf_avg) + Var(|M| Sf_amp) (bits²; smaller is better).
    pub a_value: f64,
}

fn predict_sums(cfg: &DesignConfig, s: &Sums) -> Result<Prediction, DesignError> {
    let var = cfg.variance();
    let var_amp = cfg.variance_amplitude();
    let n = s.n;
    if n < 3.0 {
        return Err(DesignError::Singular(format!(
            "{n} records; a line with its residual variance needs at least 3"
        )));
    }
    let (sxx, szz) = s.centred();
    let tiny = SINGULAR_RTOL * n;
    if szz <= tiny {
        return Err(DesignError::Singular(
            "all angles have the same |sin θm|: the amplitude slope is not identified".into(),
        ));
    }
    let (sin2, cos2) = cfg.mount_sin_cos();
    let var_s_amp = var_amp / szz;
    let se_sf_amp = var_s_amp.sqrt() / (cfg.field * sin2);
    match cfg.geometry {
        SensorGeometry::Orthogonal => {
            let var_b = var / n;
            Ok(Prediction {
                n: n.round() as usize,
                se_bias: var_b.sqrt(),
                se_slope_avg: None,
                se_slope_amp: var_s_amp.sqrt(),
                se_sf_avg: None,
                se_sf_amp,
                // det of M_avg = n/σ² and of M_amp = n Szz/σ⁴.
                log_det: (n / var).ln() + (n * szz / (var_amp * var_amp)).ln(),
                a_value: var_b + var_s_amp / (sin2 * sin2),
            })
        }
        SensorGeometry::Inclined { .. } => {
            if sxx <= tiny {
                return Err(DesignError::Singular(
                    "all angles have the same cos θm: the average slope is not identified".into(),
                ));
            }
            let var_s_avg = var / sxx;
            let var_b = var * s.sxx / (n * sxx);
            Ok(Prediction {
                n: n.round() as usize,
                se_bias: var_b.sqrt(),
                se_slope_avg: Some(var_s_avg.sqrt()),
                se_slope_amp: var_s_amp.sqrt(),
                se_sf_avg: Some(var_s_avg.sqrt() / (cfg.field * cos2.abs())),
                se_sf_amp,
                log_det: (n * sxx / (var * var)).ln() + (n * szz / (var_amp * var_amp)).ln(),
                a_value: var_b + var_s_avg / (cos2 * cos2) + var_s_amp / (sin2 * sin2),
            })
        }
    }
}

fn check_angles(angles: &[f64]) -> Result<(), DesignError> {
    if let Some(a) = angles.iter().find(|a| !a.is_finite()) {
        return Err(DesignError::InvalidInput(format!(
            "angle {a} is not a finite number"
        )));
    }
    Ok(())
}

/// Predicted standard errors and criteria of the design `angles_deg`.
///
/// # Errors
/// [`DesignError`] for invalid input or a design that does not identify the model.
pub fn predict(cfg: &DesignConfig, angles_deg: &[f64]) -> Result<Prediction, DesignError> {
    cfg.validate()?;
    check_angles(angles_deg)?;
    predict_sums(cfg, &Sums::of(angles_deg))
}

/// Criterion value to *minimise* (−log det for D; +∞ for a singular design).
fn loss(cfg: &DesignConfig, s: &Sums, crit: Criterion) -> f64 {
    match predict_sums(cfg, s) {
        Ok(p) => match crit {
            Criterion::D => -p.log_det,
            Criterion::A => p.a_value,
        },
        Err(_) => f64::INFINITY,
    }
}

/// An exact design found by [`optimal_design`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimalDesign {
    /// The criterion optimised.
    pub criterion: Criterion,
    /// The N angles (degrees, sorted).
    pub angles_deg: Vec<f64>,
    /// Its prediction.
    pub prediction: Prediction,
    /// Exchange passes (swaps) made from the best start.
    pub passes: usize,
}

/// Most exchange passes of [`optimal_design`] per start (each pass makes one swap).
pub const MAX_EXCHANGES: usize = 100_000;

/// The exact N-record design over `candidates_deg` that optimises `crit`, by
/// Fedorov exchange (module docs).
///
/// # Errors
/// [`DesignError::InvalidInput`] for N < 3, an empty or non-finite grid;
/// [`DesignError::Singular`] when no non-singular start exists on the grid.
pub fn optimal_design(
    cfg: &DesignConfig,
    n: usize,
    candidates_deg: &[f64],
    crit: Criterion,
) -> Result<OptimalDesign, DesignError> {
    cfg.validate()?;
    check_angles(candidates_deg)?;
    if n < 3 {
        return Err(DesignError::InvalidInput(format!(
            "{n} records; a design needs at least 3"
        )));
    }
    if candidates_deg.is_empty() {
        return Err(DesignError::InvalidInput(
            "the candidate grid is empty".into(),
        ));
    }
    let m = candidates_deg.len();
    let mut best: Option<(f64, Vec<usize>, usize)> = None;
    for start in 0..EXCHANGE_STARTS {
        // Start 0 is spread evenly over the grid; the others scatter the same
        // points by a fixed multiplicative step (deterministic, no RNG).
        let idx0: Vec<usize> = (0..n)
            .map(|i| ((i * m) / n + start * 7919 * (i + 1)) % m)
            .collect();
        if let Some((l, idx, p)) = exchange(cfg, candidates_deg, idx0, crit)
            && best.as_ref().is_none_or(|b| l < b.0)
        {
            best = Some((l, idx, p));
        }
    }
    let Some((_, idx, passes)) = best else {
        return Err(DesignError::Singular(
            "every starting design is singular; use a richer candidate grid".into(),
        ));
    };
    let mut angles: Vec<f64> = idx.iter().map(|&i| candidates_deg[i]).collect();
    angles.sort_by(f64::total_cmp);
    let prediction = predict_sums(cfg, &Sums::of(&angles))?;
    Ok(OptimalDesign {
        criterion: crit,
        angles_deg: angles,
        prediction,
        passes,
    })
}

/// Fedorov exchange from the design `idx` (indices into `cand`): the loss
/// reached, the design and the number of swaps; `None` for a singular start.
fn exchange(
    cfg: &DesignConfig,
    cand: &[f64],
    mut idx: Vec<usize>,
    crit: Criterion,
) -> Option<(f64, Vec<usize>, usize)> {
    let mut sums = Sums::of(&idx.iter().map(|&i| cand[i]).collect::<Vec<_>>());
    let mut cur = loss(cfg, &sums, crit);
    if !cur.is_finite() {
        return None;
    }
    let mut passes = 0;
    while passes < MAX_EXCHANGES {
        let mut best = (cur, usize::MAX, usize::MAX);
        for (pos, &i) in idx.iter().enumerate() {
            let mut t = sums;
            t.add(cand[i], -1.0);
            for (j, &c) in cand.iter().enumerate() {
                if j == i {
                    continue;
                }
                let mut u = t;
                u.add(c, 1.0);
                let l = loss(cfg, &u, crit);
                if l < best.0 - 1e-12 * best.0.abs().max(1.0) {
                    best = (l, pos, j);
                }
            }
        }
        if best.1 == usize::MAX {
            break;
        }
        sums.add(cand[idx[best.1]], -1.0);
        sums.add(cand[best.2], 1.0);
        idx[best.1] = best.2;
        cur = best.0;
        passes += 1;
    }
    Some((cur, idx, passes))
}

/// Starting designs of [`optimal_design`] (the best local optimum is kept).
pub const EXCHANGE_STARTS: usize = 8;

/// The angle grid 0°, step, 2·step, … < 360°.
///
/// # Errors
/// [`DesignError::InvalidInput`] unless 0 < step ≤ 180.
pub fn angle_grid(step_deg: f64) -> Result<Vec<f64>, DesignError> {
    if !(step_deg.is_finite() && step_deg > 0.0 && step_deg <= 180.0) {
        return Err(DesignError::InvalidInput(format!(
            "grid step is {step_deg}°; expected 0 < step <= 180"
        )));
    }
    let k = (360.0 / step_deg).round() as usize;
    Ok((0..k)
        .map(|i| i as f64 * step_deg)
        .filter(|a| *a < 360.0 - 1e-9)
        .collect())
}

/// The compromise design: the D-optimal design of N − k records plus k
/// interior points equally spaced in cos θm, `cos θ_j = −1 + 2j/(k + 1)`,
/// j = 1 … k (θ_j in [0°, 180°]).
///
/// # Errors
/// [`DesignError::InvalidInput`] when N − k < 3.
pub fn compromise_design(
    cfg: &DesignConfig,
    n: usize,
    interior: usize,
    candidates_deg: &[f64],
) -> Result<OptimalDesign, DesignError> {
    if interior > n || n - interior < 3 {
        return Err(DesignError::InvalidInput(format!(
            "{interior} interior points leave {} of {n} records for the extremes; need at least 3",
            n.saturating_sub(interior)
        )));
    }
    let base = optimal_design(cfg, n - interior, candidates_deg, Criterion::D)?;
    let mut angles = base.angles_deg;
    for j in 1..=interior {
        let c = -1.0 + 2.0 * j as f64 / (interior as f64 + 1.0);
        // Rounded to 1e-9° so that 60° prints as 60.
        angles.push((c.acos().to_degrees() * 1e9).round() / 1e9);
    }
    angles.sort_by(f64::total_cmp);
    let prediction = predict(cfg, &angles)?;
    Ok(OptimalDesign {
        criterion: Criterion::D,
        angles_deg: angles,
        prediction,
        passes: base.passes,
    })
}

/// Which line a curvature test is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Line {
    /// Average vs cos θm.
    Average,
    /// Amplitude vs |sin θm|.
    Amplitude,
}

/// Noncentrality `λ = δ² x_qᵀ(I − H)x_q / σ²` of the quadratic-term test and its
/// residual degrees of freedom n − 3; `None` when the design has fewer than
/// 3 distinct regressor values or n < 4 (the quadratic is not testable).
///
/// # Errors
/// [`DesignError::InvalidInput`] for invalid input.
pub fn curvature_noncentrality(
    cfg: &DesignConfig,
    angles_deg: &[f64],
    line: Line,
    delta: f64,
) -> Result<Option<(f64, f64)>, DesignError> {
    cfg.validate()?;
    check_angles(angles_deg)?;
    if !delta.is_finite() {
        return Err(DesignError::InvalidInput(format!(
            "curvature is {delta}; expected a finite number"
        )));
    }
    let x: Vec<f64> = angles_deg
        .iter()
        .map(|a| {
            let (s, c) = a.to_radians().sin_cos();
            match line {
                Line::Average => c,
                Line::Amplitude => s.abs(),
            }
        })
        .collect();
    let n = x.len() as f64;
    if x.len() < 4 {
        return Ok(None);
    }
    let mean = x.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
    if sxx <= SINGULAR_RTOL * n {
        return Ok(None);
    }
    // Residual of x² after projection on (1, x).
    let q: Vec<f64> = x.iter().map(|v| v * v).collect();
    let qm = q.iter().sum::<f64>() / n;
    let sxq: f64 = x.iter().zip(&q).map(|(v, w)| (v - mean) * (w - qm)).sum();
    let beta = sxq / sxx;
    let rss: f64 = x
        .iter()
        .zip(&q)
        .map(|(v, w)| (w - qm - beta * (v - mean)).powi(2))
        .sum();
    let qq: f64 = q.iter().map(|w| (w - qm).powi(2)).sum();
    if rss <= SINGULAR_RTOL * qq.max(1.0) {
        return Ok(None);
    }
    Ok(Some((delta * delta * rss / cfg.variance_of(line), n - 3.0)))
}

/// Power of the level-α t-test of a quadratic term δ·x² in `line`; `None`
/// when the quadratic is not testable with this design.
///
/// # Errors
/// [`DesignError::InvalidInput`] for invalid input or α outside (0, 1).
pub fn curvature_power(
    cfg: &DesignConfig,
    angles_deg: &[f64],
    line: Line,
    delta: f64,
    alpha: f64,
) -> Result<Option<f64>, DesignError> {
    check_alpha(alpha)?;
    match curvature_noncentrality(cfg, angles_deg, line, delta)? {
        None => Ok(None),
        Some((lambda, df)) => {
            let crit = FisherSnedecor::new(1.0, df)
                .map_err(|e| DesignError::InvalidInput(e.to_string()))?
                .inverse_cdf(1.0 - alpha);
            Ok(Some(ncf_sf(crit, 1.0, df, lambda)?))
        }
    }
}

fn check_alpha(alpha: f64) -> Result<(), DesignError> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(DesignError::InvalidInput(format!(
            "significance level is {alpha}; expected 0 < alpha < 1"
        )));
    }
    Ok(())
}

/// Poisson(μ) weights covering all but a negligible tail: (j, weight) pairs.
fn poisson_terms(mu: f64) -> Vec<(f64, f64)> {
    if mu <= 0.0 {
        return vec![(0.0, 1.0)];
    }
    let sd = mu.sqrt();
    let lo = (mu - 12.0 * sd - 10.0).floor().max(0.0);
    let hi = (mu + 12.0 * sd + 30.0).ceil();
    let mut out = Vec::new();
    let mut j = lo;
    while j <= hi {
        let lw = -mu + j * mu.ln() - ln_gamma(j + 1.0);
        out.push((j, lw.exp()));
        j += 1.0;
    }
    out
}

/// Survival function P(F' > f) of the noncentral F(d1, d2, λ) distribution
/// (Poisson mixture of regularized incomplete beta functions).
///
/// # Errors
/// [`DesignError::InvalidInput`] for non-positive degrees of freedom, λ < 0 or a non-finite f.
pub fn ncf_sf(f: f64, d1: f64, d2: f64, lambda: f64) -> Result<f64, DesignError> {
    if !(d1 > 0.0 && d2 > 0.0 && lambda >= 0.0 && f.is_finite() && lambda.is_finite()) {
        return Err(DesignError::InvalidInput(format!(
            "noncentral F needs d1, d2 > 0, lambda >= 0, finite f (got {f}, {d1}, {d2}, {lambda})"
        )));
    }
    if f <= 0.0 {
        return Ok(1.0);
    }
    let x = d1 * f / (d1 * f + d2);
    let cdf: f64 = poisson_terms(lambda / 2.0)
        .iter()
        .map(|&(j, w)| w * beta_reg(d1 / 2.0 + j, d2 / 2.0, x))
        .sum();
    Ok((1.0 - cdf).clamp(0.0, 1.0))
}

/// Survival function P(χ'² > x) of the noncentral χ²(k, λ) distribution
/// (Poisson mixture of regularized upper gamma functions).
///
/// # Errors
/// [`DesignError::InvalidInput`] for k ≤ 0, λ < 0 or a non-finite x.
pub fn ncx2_sf(x: f64, k: f64, lambda: f64) -> Result<f64, DesignError> {
    if !(k > 0.0 && lambda >= 0.0 && x.is_finite() && lambda.is_finite()) {
        return Err(DesignError::InvalidInput(format!(
            "noncentral chi-square needs k > 0, lambda >= 0, finite x (got {x}, {k}, {lambda})"
        )));
    }
    if x <= 0.0 {
        return Ok(1.0);
    }
    let sf: f64 = poisson_terms(lambda / 2.0)
        .iter()
        .map(|&(j, w)| w * gamma_ur(k / 2.0 + j, x / 2.0))
        .sum();
    Ok(sf.clamp(0.0, 1.0))
}

/// True values of the sensor, for the power of the ratio test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Truth {
    /// Axial scale factor Sf₁ (output units per field unit, ≠ 0).
    pub sf_axial: f64,
    /// Ratio R = Sf₂/Sf₁ of the transverse to the axial scale factor (> 0).
    pub ratio: f64,
}

/// se of R̂ = Sf_amp/|Sf_avg| of an inclined-sensor design at the truth (delta method).
///
/// # Errors
/// [`DesignError`] for an orthogonal sensor, invalid input or a singular design.
pub fn ratio_se(cfg: &DesignConfig, angles_deg: &[f64], truth: &Truth) -> Result<f64, DesignError> {
    let p = predict(cfg, angles_deg)?;
    let Some(se_sf_avg) = p.se_sf_avg else {
        return Err(DesignError::InvalidInput(
            "the ratio Sf_amp/Sf_avg needs an inclined sensor".into(),
        ));
    };
    let valid = truth.sf_axial.is_finite()
        && truth.sf_axial != 0.0
        && truth.ratio.is_finite()
        && truth.ratio > 0.0;
    if !valid {
        return Err(DesignError::InvalidInput(format!(
            "true Sf1 = {} and ratio = {}; expected Sf1 != 0 and ratio > 0",
            truth.sf_axial, truth.ratio
        )));
    }
    let sf1 = truth.sf_axial.abs();
    let sf2 = truth.ratio * sf1;
    let r = truth.ratio;
    Ok(r * ((p.se_sf_amp / sf2).powi(2) + (se_sf_avg / sf1).powi(2)).sqrt())
}

/// Power of the two-sided level-α ratio test of R = 1 (Eq 4) when Eq 5 holds
/// with ratio `truth.ratio`: the noncentral-t calculation of
/// [`ratio_test_power`] with the design's predicted standard errors and
/// n − 2 residual degrees of freedom in each line.
///
/// # Errors
/// As [`ratio_se`], and α outside (0, 1).
pub fn ratio_power(
    cfg: &DesignConfig,
    angles_deg: &[f64],
    truth: &Truth,
    alpha: f64,
) -> Result<f64, DesignError> {
    check_alpha(alpha)?;
    ratio_se(cfg, angles_deg, truth)?;
    let p = predict(cfg, angles_deg)?;
    let df = p.n as f64 - 2.0;
    let se_avg = p.se_sf_avg.unwrap_or(0.0);
    Ok(ratio_test_power(truth, se_avg, p.se_sf_amp, (df, df), alpha)?.power)
}

/// The normal approximation `Φ(d − z) + Φ(−d − z)`, `d = (R − 1)/se(R)`, of
/// the ratio-test power (kept for comparison with [`ratio_power`]; it ignores
/// that se(R) is estimated, and is optimistic for small N).
///
/// # Errors
/// As [`ratio_se`], and α outside (0, 1).
pub fn ratio_power_normal(
    cfg: &DesignConfig,
    angles_deg: &[f64],
    truth: &Truth,
    alpha: f64,
) -> Result<f64, DesignError> {
    check_alpha(alpha)?;
    let se = ratio_se(cfg, angles_deg, truth)?;
    Ok(normal_two_sided_power((truth.ratio - 1.0) / se, alpha))
}

/// The power of the ratio test and the quantities it is computed from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatioPower {
    /// Power P(|T| > t_{1−α/2, ν}).
    pub power: f64,
    /// se(R̂) at the truth (delta method).
    pub se: f64,
    /// Welch–Satterthwaite degrees of freedom ν at the truth.
    pub df: f64,
    /// Noncentrality δ = (R − 1)/se(R̂).
    pub noncentrality: f64,
}

/// Power of the ratio test that [`crate::calib`] performs (t = (R̂ − 1)/se(R̂),
/// Welch–Satterthwaite df, two-sided level α), when the true ratio is
/// `truth.ratio` and the scale factors have standard errors `se_sf_avg`,
/// `se_sf_amp` with residual degrees of freedom `df = (ν_avg, ν_amp)`:
///
/// ```text
/// u₁ = R² (se(Sf_amp)/Sf₂)²,  u₂ = R² (se(Sf_avg)/Sf₁)²,   se(R̂) = √(u₁ + u₂)
/// ν  = (u₁ + u₂)² / (u₁²/ν_amp + u₂²/ν_avg),               δ = (R − 1)/se(R̂)
/// power = P(|T'_{ν,δ}| > t_{1−α/2,ν}) = 1 − F(t; ν, δ) + F(−t; ν, δ)
/// ```
///
/// with F the noncentral t distribution function ([`nct_cdf`]). The
/// statistic is (Z + δ)/√(χ²_ν/ν) when R̂ is normal (delta method) and the
/// variance estimate is a scaled χ²_ν (the Welch–Satterthwaite
/// approximation), i.e. noncentral t. It is exact when only the amplitude
/// line is noisy (u₂ = 0: the t-test of one slope), and, unlike the normal
/// approximation, it has the right critical value and the extra spread from
/// the estimated se for small N. It still linearizes R̂ (no skew of the
/// ratio); the Monte Carlo of `magsonde design` checks it.
///
/// # Errors
/// [`DesignError::InvalidInput`] for α outside (0, 1), non-positive df,
/// negative or non-finite standard errors, or an invalid truth.
pub fn ratio_test_power(
    truth: &Truth,
    se_sf_avg: f64,
    se_sf_amp: f64,
    df: (f64, f64),
    alpha: f64,
) -> Result<RatioPower, DesignError> {
    ratio_test_power_inflated(truth, se_sf_avg, se_sf_amp, df, alpha, (1.0, 1.0))
}

/// [`ratio_test_power`] when the least-squares variance estimates are biased:
/// E[estimated Var Sf_avg] = k_avg·se(Sf_avg)², E[estimated Var Sf_amp] =
/// k_amp·se(Sf_amp)² with `inflation = (k_avg, k_amp)` (see
/// [`RecordPrediction::se_inflation_amplitude`]). With û₁ = k_amp u₁,
/// û₂ = k_avg u₂ and ν from the û's, t = (R̂ − 1)/√(û₁ + û₂) is
/// √((u₁ + u₂)/(û₁ + û₂)) times a noncentral t, so
/// `power = P(|T'_{ν,δ}| > t_{1−α/2,ν} √((û₁ + û₂)/(u₁ + u₂)))`.
///
/// # Errors
/// As [`ratio_test_power`], and non-positive or non-finite inflation factors.
pub fn ratio_test_power_inflated(
    truth: &Truth,
    se_sf_avg: f64,
    se_sf_amp: f64,
    df: (f64, f64),
    alpha: f64,
    inflation: (f64, f64),
) -> Result<RatioPower, DesignError> {
    check_alpha(alpha)?;
    let (k_avg, k_amp) = inflation;
    if !(k_avg.is_finite() && k_avg > 0.0 && k_amp.is_finite() && k_amp > 0.0) {
        return Err(DesignError::InvalidInput(format!(
            "variance inflation factors must be finite and > 0 (got {inflation:?})"
        )));
    }
    let valid = truth.sf_axial.is_finite()
        && truth.sf_axial != 0.0
        && truth.ratio.is_finite()
        && truth.ratio > 0.0;
    if !valid {
        return Err(DesignError::InvalidInput(format!(
            "true Sf1 = {} and ratio = {}; expected Sf1 != 0 and ratio > 0",
            truth.sf_axial, truth.ratio
        )));
    }
    let ok = |v: f64| v.is_finite() && v >= 0.0;
    if !(ok(se_sf_avg) && ok(se_sf_amp) && df.0 > 0.0 && df.1 > 0.0) {
        return Err(DesignError::InvalidInput(format!(
            "ratio power needs standard errors >= 0 and df > 0 (got {se_sf_avg}, {se_sf_amp}, \
             {df:?})"
        )));
    }
    let r = truth.ratio;
    let sf1 = truth.sf_axial.abs();
    let sf2 = r * sf1;
    let u1 = (r * se_sf_amp / sf2).powi(2);
    let u2 = (r * se_sf_avg / sf1).powi(2);
    let se = (u1 + u2).sqrt();
    if se == 0.0 {
        return Err(DesignError::InvalidInput(
            "both standard errors are 0: the ratio test has no power calculation".into(),
        ));
    }
    let (h1, h2) = (k_amp * u1, k_avg * u2);
    let nu = (h1 + h2).powi(2) / (h1 * h1 / df.1 + h2 * h2 / df.0);
    let delta = (r - 1.0) / se;
    let t = StudentsT::new(0.0, 1.0, nu)
        .map_err(|e| DesignError::InvalidInput(e.to_string()))?
        .inverse_cdf(1.0 - alpha / 2.0)
        * ((h1 + h2) / (u1 + u2)).sqrt();
    let power = (1.0 - nct_cdf(t, nu, delta)? + nct_cdf(-t, nu, delta)?).clamp(0.0, 1.0);
    Ok(RatioPower {
        power,
        se,
        df: nu,
        noncentrality: delta,
    })
}

/// Distribution function F(t; ν, δ) = P(T' ≤ t) of the noncentral t
/// distribution, T' = (Z + δ)/√(χ²_ν/ν).
///
/// Computed by the series of Lenth (1989, algorithm AS 243) in regularized
/// incomplete beta functions, for t ≥ 0:
///
/// ```text
/// F(t; ν, δ) = Φ(−δ) + ½ Σⱼ [ pⱼ I_x(j + ½, ν/2) + qⱼ I_x(j + 1, ν/2) ],   x = t²/(t² + ν)
/// pⱼ = e^{−δ²/2} (δ²/2)ʲ / j!,   qⱼ = δ e^{−δ²/2} (δ²/2)ʲ / (√2 Γ(j + 3/2))
/// ```
///
/// and F(t; ν, δ) = 1 − F(−t; ν, −δ) for t < 0. The sum runs over every j
/// from 0 to δ²/2 + 12·√(δ²/2) + 40 (the Poisson tail beyond is below 1e-16).
/// It is hand-written because statrs has no noncentral t; it agrees with
/// `scipy.stats.nct.cdf` to 1e-10 (`crates/magsonde-est/tests/reference/nct_reference.py`,
/// values in `crates/magsonde-est/tests/it/design_power.rs`).
///
/// # References
/// - R. V. Lenth (1989), "Algorithm AS 243: Cumulative distribution function
///   of the non-central t distribution", *Applied Statistics* 38, 185–189.
/// - N. L. Johnson, S. Kotz, N. Balakrishnan (1995), *Continuous Univariate
///   Distributions*, vol. 2, ch. 31.
///
/// # Errors
/// [`DesignError::InvalidInput`] for ν ≤ 0 or a non-finite t or δ.
pub fn nct_cdf(t: f64, df: f64, delta: f64) -> Result<f64, DesignError> {
    if !(df > 0.0 && df.is_finite() && t.is_finite() && delta.is_finite()) {
        return Err(DesignError::InvalidInput(format!(
            "noncentral t needs df > 0 and finite t, delta (got {t}, {df}, {delta})"
        )));
    }
    if t < 0.0 {
        return Ok((1.0 - nct_cdf_nonneg(-t, df, -delta)).clamp(0.0, 1.0));
    }
    Ok(nct_cdf_nonneg(t, df, delta).clamp(0.0, 1.0))
}

fn nct_cdf_nonneg(t: f64, df: f64, delta: f64) -> f64 {
    let phi = std_normal().cdf(-delta);
    if t == 0.0 {
        return phi;
    }
    let x = t * t / (t * t + df);
    let lam = delta * delta / 2.0;
    let hi = (lam + 12.0 * lam.sqrt() + 40.0).ceil() as usize;
    let mut sum = 0.0;
    for j in 0..=hi {
        let jf = j as f64;
        let lpow = if lam > 0.0 {
            jf * lam.ln()
        } else if j == 0 {
            0.0
        } else {
            f64::NEG_INFINITY
        };
        let p = (-lam + lpow - ln_gamma(jf + 1.0)).exp();
        let q = if delta == 0.0 {
            0.0
        } else {
            delta.signum()
                * (-lam + lpow + delta.abs().ln()
                    - 0.5 * std::f64::consts::LN_2
                    - ln_gamma(jf + 1.5))
                .exp()
        };
        if p == 0.0 && q == 0.0 && jf > lam {
            break;
        }
        sum += p * beta_reg(jf + 0.5, df / 2.0, x) + q * beta_reg(jf + 1.0, df / 2.0, x);
    }
    phi + 0.5 * sum
}

fn std_normal() -> Normal {
    Normal::standard()
}

/// `Φ(d − z) + Φ(−d − z)` with z = z_{1−α/2}.
pub fn normal_two_sided_power(d: f64, alpha: f64) -> f64 {
    let n = std_normal();
    let z = n.inverse_cdf(1.0 - alpha / 2.0);
    n.cdf(d - z) + n.cdf(-d - z)
}

pub use crate::response::first_order_gain_at as first_order_gain;

/// The fewest spin rates of a frequency plan ([`MIN_PLAN_RATES_REASON`]).
pub const MIN_PLAN_RATES: usize = crate::rate_models::MIN_PHASE_RATES_FOR_LATENCY;

/// Why a frequency plan has at least [`MIN_PLAN_RATES`] rates: what the default frequency
/// analysis ([`Latency::Auto`](crate::rate_models::Latency::Auto)) does, the sentence's
/// predicate (the caller names the analysis, as its users set it).
pub const MIN_PLAN_RATES_REASON: &str = "fits the read-out delay only from phases at >= 3 \
    rates (the encoder offset and the delay take two, the third shows the roll-off's \
    curvature), and leaves degrees of freedom for the lack-of-fit test behind the misfit \
    verdict; with 2 rates the delay is assumed 0";

/// A frequency plan: spin rates and the repeats of the angle set at each.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrequencyPlan {
    /// Spin rates (Hz).
    pub rates_hz: Vec<f64>,
    /// Repeats of the angle set at each rate (the same at every rate).
    pub repeats: usize,
    /// Records in total (rates × repeats × angles per set).
    pub total_records: usize,
    /// True ratio R_k under the roll-off at each rate.
    pub ratio: Vec<f64>,
    /// Predicted se of R̂_k at each rate.
    pub ratio_se: Vec<f64>,
    /// Noncentrality λ of the constancy test.
    pub noncentrality: f64,
    /// Predicted power of the constancy test.
    pub power: f64,
}

/// Inputs of [`frequency_plan`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrequencyConfig {
    /// First-order cutoff f_c of the roll-off hypothesis (Hz, > 0).
    pub cutoff_hz: f64,
    /// The angle set used at every rate (one repeat).
    pub angles_deg: Vec<f64>,
    /// True axial scale factor Sf₁.
    pub sf_axial: f64,
    /// Significance level α.
    pub alpha: f64,
    /// Power wanted.
    pub power: f64,
    /// Numbers of rates tried (each ≥ 2).
    pub rate_counts: Vec<usize>,
    /// Rate range as multiples of f_c: rates are geometric in [lo·f_c, hi·f_c].
    pub range: (f64, f64),
    /// Most repeats of the angle set per rate.
    pub max_repeats: usize,
}

/// Predicted power of the χ² constancy test for a plan (module docs).
///
/// # Errors
/// [`DesignError`] for invalid input or a singular angle set.
pub fn plan_power(
    cfg: &DesignConfig,
    fcfg: &FrequencyConfig,
    rates_hz: &[f64],
    repeats: usize,
) -> Result<FrequencyPlan, DesignError> {
    plan_power_at(&mut |_| Ok(*cfg), fcfg, rates_hz, repeats)
}

/// The record noise model at a spin rate: `cfg_at(f)` gives the
/// [`DesignConfig`] of one record spinning at f Hz (with a fixed number of
/// cycles and a fixed sample rate, a record at a higher rate has fewer
/// samples and so a larger record-level σ).
pub type ConfigAtRate<'a> = dyn FnMut(f64) -> Result<DesignConfig, DesignError> + 'a;

/// [`plan_power`] with a record noise model that depends on the spin rate.
///
/// # Errors
/// As [`plan_power`], and any error of `cfg_at`.
pub fn plan_power_at(
    cfg_at: &mut ConfigAtRate<'_>,
    fcfg: &FrequencyConfig,
    rates_hz: &[f64],
    repeats: usize,
) -> Result<FrequencyPlan, DesignError> {
    check_alpha(fcfg.alpha)?;
    if rates_hz.len() < 2 || repeats == 0 {
        return Err(DesignError::InvalidInput(
            "a frequency plan needs at least 2 rates and 1 repeat".into(),
        ));
    }
    if !(fcfg.cutoff_hz.is_finite() && fcfg.cutoff_hz > 0.0) {
        return Err(DesignError::InvalidInput(format!(
            "cutoff is {} Hz; expected > 0",
            fcfg.cutoff_hz
        )));
    }
    let angles: Vec<f64> = (0..repeats)
        .flat_map(|_| fcfg.angles_deg.iter().copied())
        .collect();
    let mut ratio = Vec::new();
    let mut se = Vec::new();
    for &f in rates_hz {
        if !(f.is_finite() && f > 0.0) {
            return Err(DesignError::InvalidInput(format!(
                "spin rate {f} Hz; expected > 0"
            )));
        }
        let r = first_order_gain(f, fcfg.cutoff_hz);
        let truth = Truth {
            sf_axial: fcfg.sf_axial,
            ratio: r,
        };
        ratio.push(r);
        se.push(ratio_se(&cfg_at(f)?, &angles, &truth)?);
    }
    let w: Vec<f64> = se.iter().map(|s| 1.0 / (s * s)).collect();
    let sw: f64 = w.iter().sum();
    let rbar = w.iter().zip(&ratio).map(|(w, r)| w * r).sum::<f64>() / sw;
    let lambda: f64 = w
        .iter()
        .zip(&ratio)
        .map(|(w, r)| w * (r - rbar).powi(2))
        .sum();
    let k = (rates_hz.len() - 1) as f64;
    let crit = ChiSquared::new(k)
        .map_err(|e| DesignError::InvalidInput(e.to_string()))?
        .inverse_cdf(1.0 - fcfg.alpha);
    let power = ncx2_sf(crit, k, lambda)?;
    Ok(FrequencyPlan {
        rates_hz: rates_hz.to_vec(),
        repeats,
        total_records: rates_hz.len() * repeats * fcfg.angles_deg.len(),
        ratio,
        ratio_se: se,
        noncentrality: lambda,
        power,
    })
}

/// Geometric rates: K values from lo·f_c to hi·f_c.
pub fn geometric_rates(cutoff_hz: f64, k: usize, range: (f64, f64)) -> Vec<f64> {
    let (lo, hi) = (range.0 * cutoff_hz, range.1 * cutoff_hz);
    if k < 2 {
        return vec![lo];
    }
    (0..k)
        .map(|i| lo * (hi / lo).powf(i as f64 / (k - 1) as f64))
        .collect()
}

/// The cheapest plan (fewest records, then fewest rates) over the family
/// (K rates geometric in the range, 1 … `max_repeats` repeats) whose
/// predicted power reaches `fcfg.power`; `Ok(None)` when none does.
///
/// # Errors
/// [`DesignError`] for invalid input.
pub fn frequency_plan(
    cfg: &DesignConfig,
    fcfg: &FrequencyConfig,
) -> Result<Option<FrequencyPlan>, DesignError> {
    frequency_plan_at(&mut |_| Ok(*cfg), fcfg)
}

/// [`frequency_plan`] with a record noise model that depends on the spin
/// rate ([`plan_power_at`]).
///
/// # Errors
/// As [`frequency_plan`], and any error of `cfg_at`.
pub fn frequency_plan_at(
    cfg_at: &mut ConfigAtRate<'_>,
    fcfg: &FrequencyConfig,
) -> Result<Option<FrequencyPlan>, DesignError> {
    let (lo, hi) = fcfg.range;
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Err(DesignError::InvalidInput(format!(
            "rate range ({lo}, {hi}) x fc; expected 0 < lo < hi"
        )));
    }
    if !(fcfg.power > 0.0 && fcfg.power < 1.0) {
        return Err(DesignError::InvalidInput(format!(
            "power is {}; expected 0 < power < 1",
            fcfg.power
        )));
    }
    let mut best: Option<FrequencyPlan> = None;
    for &k in &fcfg.rate_counts {
        if k < 2 {
            return Err(DesignError::InvalidInput(format!(
                "{k} rates; a frequency plan needs at least 2"
            )));
        }
        let rates = geometric_rates(fcfg.cutoff_hz, k, fcfg.range);
        for rep in 1..=fcfg.max_repeats {
            let p = plan_power_at(cfg_at, fcfg, &rates, rep)?;
            if p.power >= fcfg.power {
                let better = best.as_ref().is_none_or(|b| {
                    (p.total_records, p.rates_hz.len()) < (b.total_records, b.rates_hz.len())
                });
                if better {
                    best = Some(p);
                }
                break;
            }
        }
    }
    Ok(best)
}

/// The cutoff f_c of a first-order roll-off that gives the same ratio at
/// `spin_hz` as a mount error of `error_deg` on a sensor at `mount_deg`:
/// R_m = tan(θ₂ + ε)/tan θ₂ = 1/√(1 + (f/f_c)²). `None` when R_m ≥ 1 (a
/// roll-off only lowers the ratio).
pub fn cutoff_matching_mount_error(mount_deg: f64, error_deg: f64, spin_hz: f64) -> Option<f64> {
    let r = crate::response::mount_ratio(mount_deg + error_deg, mount_deg);
    if !(r.is_finite() && r > 0.0 && r < 1.0 && spin_hz > 0.0) {
        return None;
    }
    Some(spin_hz / (1.0 / (r * r) - 1.0).sqrt())
}

/// The t-test of a quadratic term: fit `y = β₀ + β₁x + β₂x²` by least squares
/// and return (t, two-sided p) of β₂ — what [`curvature_power`] predicts the
/// power of. An exact fit (possible with quantized records) returns t = 0,
/// p = 1 ([`crate::ols::ExactFit::ZeroVariance`]).
///
/// # Errors
/// The [`crate::ols::OlsError`] of the fit (e.g. fewer than 3 distinct x).
pub fn quadratic_term_test(x: &[f64], y: &[f64]) -> Result<(f64, f64), crate::ols::OlsError> {
    let xm = nalgebra::DMatrix::from_fn(x.len(), 3, |i, j| x[i].powi(j as i32));
    let f = crate::ols::fit_ols(
        &xm,
        &nalgebra::DVector::from_column_slice(y),
        &[],
        &crate::ols::FitConfig {
            exact_fit: crate::ols::ExactFit::ZeroVariance,
            ..crate::ols::FitConfig::default()
        },
    )?;
    Ok((f.tvalues[2], f.pvalues[2]))
}

/// Upper-α critical value of χ²_k.
///
/// # Errors
/// [`DesignError::InvalidInput`] for k ≤ 0 or α outside (0, 1).
pub fn chi2_critical(k: f64, alpha: f64) -> Result<f64, DesignError> {
    check_alpha(alpha)?;
    Ok(ChiSquared::new(k)
        .map_err(|e| DesignError::InvalidInput(e.to_string()))?
        .inverse_cdf(1.0 - alpha))
}

/// A prediction with the uncertainty it inherits from estimated inputs (a
/// pilot simulation); `error` is 0 for a closed form.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Predicted {
    /// The predicted value.
    pub value: f64,
    /// Its standard error from the estimated inputs.
    pub error: f64,
}

/// The error of one record's reduced values: standard deviations and mean
/// errors (against the noise-free, unfiltered values of the linear model) of
/// the average and the amplitude, e.g. from a pilot simulation of `pilot_n`
/// records.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RecordError {
    /// sd of the average (output units).
    pub sd_average: f64,
    /// sd of the amplitude (output units).
    pub sd_amplitude: f64,
    /// Mean error of the average (output units).
    pub mean_error_average: f64,
    /// Mean error of the amplitude (output units; e.g. the filter's
    /// (|H| − 1)·A plus the noise bias of (max − min)/2).
    pub mean_error_amplitude: f64,
    /// Records the values were estimated from (0: exact values).
    pub pilot_n: usize,
}

/// Predicted standard errors and biases of a design whose records have their
/// own error model ([`predict_records`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RecordPrediction {
    /// se of b̂.
    pub se_bias: Predicted,
    /// se of Sf_avg (inclined only).
    pub se_sf_avg: Option<Predicted>,
    /// se of Sf_amp.
    pub se_sf_amp: Predicted,
    /// Expected b̂ − b.
    pub bias_bias: Predicted,
    /// Expected Sf_avg − Sf₁ (inclined only).
    pub bias_sf_avg: Option<Predicted>,
    /// Expected Sf_amp − Sf₂.
    pub bias_sf_amp: Predicted,
    /// E[estimated Var ŝ_avg]/Var ŝ_avg: how much the least-squares se of the
    /// average slope (from the residual scatter, s²/Sxx) over- or understates
    /// its true sd, from heteroscedasticity and a mean error that is not linear
    /// in cos θm (inclined only).
    pub se_inflation_average: Option<f64>,
    /// The same for the amplitude slope (e.g. the noise bias of (max − min)/2,
    /// which is largest at θm = 0°/180°, is lack of fit and inflates s²).
    pub se_inflation_amplitude: f64,
    /// Satterthwaite degrees of freedom of the average line's residual
    /// variance, 2 (E RSS)²/Var RSS (n − 2 for equal σ and no lack of fit;
    /// inclined only).
    pub df_average: Option<f64>,
    /// The same for the amplitude line.
    pub df_amplitude: f64,
}

/// Predicted standard errors and biases of the ordinary least-squares
/// estimates when record i has its own error sd σᵢ and mean error mᵢ
/// (heteroscedastic records, e.g. (max − min)/2 whose noise depends on the
/// amplitude). Each estimate is linear in the records, θ̂ = Σ wᵢ yᵢ, so
///
/// ```text
/// Var θ̂ = Σ wᵢ² (σᵢ² + Δ²/12),   E θ̂ − θ = Σ wᵢ mᵢ
/// slope:     wᵢ = (xᵢ − x̄)/Sxx          intercept: wᵢ = 1/n − x̄ (xᵢ − x̄)/Sxx
/// ```
///
/// (the sandwich covariance (XᵀX)⁻¹ XᵀΣX (XᵀX)⁻¹ of a line; White 1980),
/// scaled to Sf_avg and Sf_amp as in [`predict`]. `records` gives, for each
/// record, its angle and the index of its error model in `errors`. When the
/// error models come from a pilot of P records, the uncertainty of the
/// prediction is propagated with Var σ̂² = 2σ⁴/(P − 1) and Var m̂ = σ²/P per
/// error model (records that share a model share its estimation error).
///
/// # Errors
/// [`DesignError`] for invalid input or a singular design.
pub fn predict_records(
    cfg: &DesignConfig,
    records: &[(f64, usize)],
    errors: &[RecordError],
) -> Result<RecordPrediction, DesignError> {
    cfg.validate()?;
    let angles: Vec<f64> = records.iter().map(|r| r.0).collect();
    check_angles(&angles)?;
    let _ = predict(cfg, &angles)?; // identifiability
    check_record_errors(records, errors)?;
    let n = records.len() as f64;
    let x: Vec<f64> = angles.iter().map(|a| a.to_radians().cos()).collect();
    let z: Vec<f64> = angles.iter().map(|a| a.to_radians().sin().abs()).collect();
    let re = RecordErrors {
        records,
        errors,
        n,
        q: cfg.lsb * cfg.lsb / 12.0,
    };
    let (sin2, cos2) = cfg.mount_sin_cos();
    let wz = slope_weights(&z, n);
    let (se_sf_amp, bias_sf_amp) = re.combine(&wz, Line::Amplitude, cfg.field * sin2);
    let (se_inflation_amplitude, df_amplitude) = re.inflation(&z, Line::Amplitude);
    match cfg.geometry {
        SensorGeometry::Orthogonal => {
            let w = vec![1.0 / n; records.len()];
            let (se_bias, bias_bias) = re.combine(&w, Line::Average, 1.0);
            Ok(RecordPrediction {
                se_bias,
                se_sf_avg: None,
                se_sf_amp,
                bias_bias,
                bias_sf_avg: None,
                bias_sf_amp,
                se_inflation_average: None,
                se_inflation_amplitude,
                df_average: None,
                df_amplitude,
            })
        }
        SensorGeometry::Inclined { .. } => {
            let infl_avg = re.inflation(&x, Line::Average);
            let wx = slope_weights(&x, n);
            let (se_b, bias_b) = re.combine(&intercept_weights(&x, &wx, n), Line::Average, 1.0);
            let (se_a, bias_a) = re.combine(&wx, Line::Average, cfg.field * cos2);
            Ok(RecordPrediction {
                se_bias: se_b,
                se_sf_avg: Some(Predicted {
                    value: se_a.value.abs(),
                    error: se_a.error.abs(),
                }),
                se_sf_amp,
                bias_bias: bias_b,
                bias_sf_avg: Some(bias_a),
                bias_sf_amp,
                se_inflation_average: Some(infl_avg.0),
                se_inflation_amplitude,
                df_average: Some(infl_avg.1),
                df_amplitude,
            })
        }
    }
}

/// Every record names an error model that exists, and every model has finite
/// sds ≥ 0 and finite mean errors.
///
/// # Errors
/// [`DesignError::InvalidInput`] otherwise.
fn check_record_errors(
    records: &[(f64, usize)],
    errors: &[RecordError],
) -> Result<(), DesignError> {
    if let Some(&(_, k)) = records.iter().find(|r| r.1 >= errors.len()) {
        return Err(DesignError::InvalidInput(format!(
            "record error model {k} does not exist ({} models)",
            errors.len()
        )));
    }
    let bad = |v: f64| !v.is_finite();
    if errors.iter().any(|e| {
        bad(e.sd_average)
            || bad(e.sd_amplitude)
            || e.sd_average < 0.0
            || e.sd_amplitude < 0.0
            || bad(e.mean_error_average)
            || bad(e.mean_error_amplitude)
    }) {
        return Err(DesignError::InvalidInput(
            "record error models need finite sd >= 0 and finite mean errors".into(),
        ));
    }
    Ok(())
}

/// The slope's weights `wᵢ = (vᵢ − v̄)/Svv` of a line on regressor `v` (`n` records).
fn slope_weights(v: &[f64], n: f64) -> Vec<f64> {
    let m = v.iter().sum::<f64>() / n;
    let sxx: f64 = v.iter().map(|a| (a - m).powi(2)).sum();
    v.iter().map(|a| (a - m) / sxx).collect()
}

/// The intercept's weights `1/n − v̄·wᵢ` from the slope's weights `w`.
fn intercept_weights(v: &[f64], w: &[f64], n: f64) -> Vec<f64> {
    let m = v.iter().sum::<f64>() / n;
    w.iter().map(|c| 1.0 / n - m * c).collect()
}

impl RecordError {
    /// `(sd, mean error)` of one line's values.
    fn of_line(&self, line: Line) -> (f64, f64) {
        match line {
            Line::Average => (self.sd_average, self.mean_error_average),
            Line::Amplitude => (self.sd_amplitude, self.mean_error_amplitude),
        }
    }
}

/// The records of a design with their error models, for [`predict_records`].
struct RecordErrors<'a> {
    /// `(angle, error model)` per record.
    records: &'a [(f64, usize)],
    /// The error models.
    errors: &'a [RecordError],
    /// Number of records.
    n: f64,
    /// The quantization variance Δ²/12.
    q: f64,
}

impl RecordErrors<'_> {
    /// The predicted se and bias of the linear combination `θ̂ = Σ wᵢ yᵢ` of
    /// one line's values, divided by `scale`:
    /// `Var θ̂ = Σ wᵢ²(σᵢ² + Δ²/12)`, `E θ̂ − θ = Σ wᵢ mᵢ`, each with the error
    /// propagated from its pilot (`Var σ̂² = 2σ⁴/(P − 1)`, `Var m̂ = σ²/P`).
    fn combine(&self, w: &[f64], line: Line, scale: f64) -> (Predicted, Predicted) {
        let (errors, q) = (self.errors, self.q);
        let k = errors.len();
        let (mut var, mut mean) = (0.0, 0.0);
        let (mut w2g, mut wg) = (vec![0.0; k], vec![0.0; k]);
        for (wi, &(_, g)) in w.iter().zip(self.records) {
            let (sd, m) = errors[g].of_line(line);
            var += wi * wi * (sd * sd + q);
            mean += wi * m;
            w2g[g] += wi * wi;
            wg[g] += wi;
        }
        let (mut var_var, mut var_mean) = (0.0, 0.0);
        for (g, e) in errors.iter().enumerate() {
            if e.pilot_n < 2 {
                continue;
            }
            let sd = e.of_line(line).0;
            let p = e.pilot_n as f64;
            var_var += w2g[g].powi(2) * 2.0 * sd.powi(4) / (p - 1.0);
            var_mean += wg[g].powi(2) * sd * sd / p;
        }
        let se = var.sqrt();
        let se_err = if se > 0.0 {
            var_var.sqrt() / (2.0 * se)
        } else {
            0.0
        };
        (
            Predicted {
                value: se / scale,
                error: se_err / scale,
            },
            Predicted {
                value: mean / scale,
                error: var_mean.sqrt() / scale,
            },
        )
    }

    /// The se inflation and Satterthwaite df of a line on regressor `v`.
    ///
    /// The residual sum of squares of a line on regressor v is the quadratic
    /// form RSS = yᵀPy, P = I − H, y ~ N(m, diag σ²):
    ///   E RSS = Σ Pᵢᵢσᵢ² + mᵀPm,  Var RSS = 2 Σᵢⱼ Pᵢⱼ²σᵢ²σⱼ² + 4 Σᵢ (Pm)ᵢ² σᵢ².
    /// Returns (E[s²]/Sxx over the true Var of the slope Σ wᵢ²σᵢ², and the
    /// Satterthwaite df 2 (E RSS)²/Var RSS of s²).
    fn inflation(&self, v: &[f64], line: Line) -> (f64, f64) {
        let n = self.n;
        let m = v.iter().sum::<f64>() / n;
        let sxx: f64 = v.iter().map(|a| (a - m).powi(2)).sum();
        let (sd, me): (Vec<f64>, Vec<f64>) = self
            .records
            .iter()
            .map(|&(_, g)| {
                let (sd, me) = self.errors[g].of_line(line);
                ((sd.powi(2) + self.q).sqrt(), me)
            })
            .unzip();
        let mm = me.iter().sum::<f64>() / n;
        let beta: f64 = v
            .iter()
            .zip(&me)
            .map(|(a, b)| (a - m) * (b - mm))
            .sum::<f64>()
            / sxx;
        let lof: f64 = v
            .iter()
            .zip(&me)
            .map(|(a, b)| (b - mm - beta * (a - m)).powi(2))
            .sum();
        let noise: f64 = v
            .iter()
            .zip(&sd)
            .map(|(a, s)| s * s * (1.0 - 1.0 / n - (a - m).powi(2) / sxx))
            .sum();
        let e_rss = noise + lof;
        let s2 = e_rss / (n - 2.0);
        let true_var: f64 = v
            .iter()
            .zip(&sd)
            .map(|(a, s)| ((a - m) / sxx).powi(2) * s * s)
            .sum();
        let k = if true_var > 0.0 {
            s2 / sxx / true_var
        } else {
            1.0
        };
        // (Pm)ᵢ is the lack-of-fit residual of the mean errors.
        let pm: Vec<f64> = v
            .iter()
            .zip(&me)
            .map(|(a, b)| b - mm - beta * (a - m))
            .collect();
        let var_rss = rss_variance(v, (m, sxx), &sd, &pm, n);
        let df = if var_rss > 0.0 {
            2.0 * e_rss * e_rss / var_rss
        } else {
            n - 2.0
        };
        (k, df)
    }
}

/// `Var RSS = 2 Σᵢⱼ Pᵢⱼ²σᵢ²σⱼ² + 4 Σᵢ (Pm)ᵢ² σᵢ²` of a line on regressor `v`
/// (mean `m`, `Svv = sxx`), with `Pᵢⱼ = δᵢⱼ − 1/n − (vᵢ − v̄)(vⱼ − v̄)/Svv`, the
/// record sds `sd` and the lack-of-fit residuals `pm` of the mean errors.
fn rss_variance(v: &[f64], (m, sxx): (f64, f64), sd: &[f64], pm: &[f64], n: f64) -> f64 {
    let mut var_rss = 0.0;
    for i in 0..v.len() {
        let (ci, si2) = (v[i] - m, sd[i] * sd[i]);
        for j in 0..v.len() {
            let pij = f64::from(u8::from(i == j)) - 1.0 / n - ci * (v[j] - m) / sxx;
            var_rss += 2.0 * pij * pij * si2 * sd[j] * sd[j];
        }
        var_rss += 4.0 * pm[i] * pm[i] * si2;
    }
    var_rss
}

/// Per-sample noise of a time-series record, for [`record_sd_theory`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampleNoise {
    /// White-noise standard deviation per sample σ (output units).
    pub sigma: f64,
    /// ADC step Δ (output units, 0 = none).
    pub lsb: f64,
    /// |H(0)| applied to the noise (1 for noise added after the filter, the
    /// filter's DC gain for noise before it).
    pub noise_gain_dc: f64,
    /// |H(f_spin)| applied to the noise (1 after the filter).
    pub noise_gain_spin: f64,
}

/// Record-level standard deviations that follow from a per-sample noise
/// model, where a closed form exists (`None` otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RecordTheory {
    /// sd of the level reduction.
    pub average: Option<f64>,
    /// sd of the amplitude reduction.
    pub amplitude: Option<f64>,
}

/// The record-level sd of a reduced record from the per-sample noise: white
/// noise σ per sample and quantization Δ treated as independent uniform
/// errors (Widrow's model: valid when noise or signal dithers the quantizer,
/// σ ≳ Δ/2), over `n_samples` samples of which a whole-cycle window uses
/// `window_samples` effective samples ((Σw)²/Σw², see
/// [`crate::reduce::CycleWindow`]):
///
/// ```text
/// mean, rms window:  σ_avg² = (σ² g₀² + Δ²/12) / N_w
/// mean_all:          σ_avg² = (σ² g₀² + Δ²/12) / N
/// sine3/4 level:     σ_avg² = (σ² g₀² + Δ²/12) / N            (IEEE 1057, large N)
/// sine3/4 amplitude: σ_amp² = 2 (σ² g_f² + Δ²/12) / N         (A ≫ σ)
/// rms amplitude:     σ_amp² = 2 (σ² g_f² + Δ²/12) / N_w       (A ≫ σ)
/// midrange, p2p:     no closed form (extreme values of the record)
/// ```
///
/// g₀ = |H(0)| and g_f = |H(f_spin)| are the noise gains (1 for noise after
/// the filter). Filtered (before-filter) noise is correlated from sample to
/// sample; its mean over a record much longer than the filter time constant
/// has the variance of its spectral density at 0, σ²g₀²/N, and the sine fit
/// sees the density at f_spin. A bias random walk is not included.
pub fn record_sd_theory(
    level: crate::reduce::Reduction,
    amplitude: crate::reduce::Reduction,
    noise: &SampleNoise,
    n_samples: usize,
    window_samples: f64,
) -> RecordTheory {
    use crate::reduce::Reduction as R;
    let q = noise.lsb * noise.lsb / 12.0;
    let v0 = noise.sigma.powi(2) * noise.noise_gain_dc.powi(2) + q;
    let vf = noise.sigma.powi(2) * noise.noise_gain_spin.powi(2) + q;
    let n = n_samples as f64;
    let average = match level {
        R::Mean => Some((v0 / window_samples).sqrt()),
        R::MeanAll | R::Sine3 | R::Sine4 => Some((v0 / n).sqrt()),
        _ => None,
    };
    let amplitude = match amplitude {
        R::Sine3 | R::Sine4 => Some((2.0 * vf / n).sqrt()),
        R::Rms => Some((2.0 * vf / window_samples).sqrt()),
        _ => None,
    };
    let fin = |v: Option<f64>| v.filter(|x| x.is_finite());
    RecordTheory {
        average: fin(average),
        amplitude: fin(amplitude),
    }
}
