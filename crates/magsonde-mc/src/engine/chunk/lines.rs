//! The engine's lean form of [`magsonde_est::calib::calibrate`] for the
//! common estimator: no outlier removal, no joint fits.
//!
//! A Monte Carlo trial needs only the estimates and confidence intervals of
//! the quantities it accumulates (b, Sf_avg, Sf_amp, R), not the
//! statsmodels-style diagnostics (influence measures, p-values, F test) nor
//! the common-Sf and joint fits that [`calibrate`](magsonde_est::calib::calibrate)
//! also computes; those cost about three times the simulation of a
//! report-like trial. The two lines are straight-line least squares, so here
//! they are the closed forms
//!
//! ```text
//! x̄ = Σx/n,  Sxx = Σ(x − x̄)²,  slope b₁ = Σ(x − x̄)(y − ȳ)/Sxx,  b₀ = ȳ − b₁x̄
//! s² = Σ(y − b₀ − b₁x)²/(n − 2),  se(b₁) = s/√Sxx,  se(b₀) = s·√(1/n + x̄²/Sxx)
//! CI = b ± t_{n−2, (1+level)/2} · se
//! ```
//!
//! (the orthogonal model's bias is the mean of the levels with a t interval on
//! n − 1 df), then exactly the scaling and the delta-method ratio with its
//! Welch–Satterthwaite df of `calibrate`. They agree with `calibrate` to
//! rounding (QR vs closed form, ≈ 1e-13 relative); the test
//! `crates/magsonde-mc/tests/it/engine_lean_calibration.rs` checks every trial of a report-like run
//! against `calibrate` on the same reduced records.
//!
//! Whenever `calibrate` might do anything else, the lean form declines
//! (`None`) and the engine calls `calibrate`: an exact or nearly exact fit
//! (`ExactFit::ZeroVariance` semantics), a degenerate design, fewer than
//! three records, non-finite or negative input, a zero average slope, any
//! non-finite result. A lean calibration therefore never fails a trial that
//! `calibrate` would not.

use magsonde_est::calib::{self, CalRecord, CalibrationConfig, SensorGeometry};
use magsonde_est::ols::{self, PERFECT_FIT_RTOL};
use magsonde_est::outliers::OutlierPolicy;

use crate::analysis::{Estimator, Quantity, QuantityEstimate};
use crate::stats::Interval;

/// Smallest `Sxx/n` of a design the lean form accepts (the x values are
/// cos θm or |sin θm|, so a usable design has `Sxx/n` of order 0.1).
const MIN_SPREAD: f64 = 1e-6;

/// Everything fixed for one estimator at one sweep point.
#[derive(Debug, Clone)]
pub(super) struct LeanCalibration {
    n: usize,
    level: f64,
    inclined: Option<f64>,
    field: f64,
    /// x of the average line (cos θm) and of the amplitude line (|sin θm|).
    avg: Design,
    amp: Design,
    /// t quantile on n − 2 df (lines) and n − 1 df (orthogonal bias).
    q_line: f64,
    q_mean: f64,
}

#[derive(Debug, Clone)]
struct Design {
    x: Vec<f64>,
    xbar: f64,
    sxx: f64,
}

impl Design {
    fn new(x: Vec<f64>) -> Option<Self> {
        let n = x.len() as f64;
        let xbar = x.iter().sum::<f64>() / n;
        let sxx: f64 = x.iter().map(|v| (v - xbar).powi(2)).sum();
        (sxx / n > MIN_SPREAD && sxx.is_finite()).then_some(Design { x, xbar, sxx })
    }
}

/// One fitted line.
#[derive(Debug, Clone, Copy)]
struct Line {
    intercept: f64,
    slope: f64,
    se_intercept: f64,
    se_slope: f64,
}

/// An estimate with its interval (the fields `calibrate`'s `Estimate` has).
#[derive(Debug, Clone, Copy)]
struct Est {
    value: f64,
    std_error: f64,
    ci_low: f64,
    ci_high: f64,
}

impl Est {
    fn from_q(value: f64, std_error: f64, q: f64) -> Self {
        Est {
            value,
            std_error,
            ci_low: value - q * std_error,
            ci_high: value + q * std_error,
        }
    }

    /// `calib`'s `scaled`.
    fn scaled(self, k: f64) -> Self {
        let (lo, hi) = (self.ci_low * k, self.ci_high * k);
        Est {
            value: self.value * k,
            std_error: self.std_error * k.abs(),
            ci_low: lo.min(hi),
            ci_high: lo.max(hi),
        }
    }

    fn finite(&self) -> bool {
        [self.value, self.std_error, self.ci_low, self.ci_high]
            .iter()
            .all(|v| v.is_finite())
    }
}

/// The estimates of one lean calibration.
#[derive(Debug, Clone, Copy)]
pub(super) struct LeanResult {
    bias: Est,
    sf_average: Option<Est>,
    sf_amplitude: Est,
    ratio: Option<Est>,
}

impl LeanResult {
    /// The estimate of `q`, as [`crate::analysis::extract`] gives it.
    pub(super) fn extract(&self, q: Quantity) -> Option<QuantityEstimate> {
        let e = match q {
            Quantity::Bias => Some(self.bias),
            Quantity::SfAverage => self.sf_average,
            Quantity::SfAmplitude => Some(self.sf_amplitude),
            Quantity::Ratio => self.ratio,
            Quantity::CommonSf | Quantity::JointSf | Quantity::JointMountDeg => None,
        }?;
        Some(QuantityEstimate {
            value: e.value,
            interval: Interval::new(e.ci_low, e.ci_high),
        })
    }
}

impl LeanCalibration {
    /// The lean form of `est` for records at the nominal `angles_deg`, or
    /// `None` when the estimator needs the full calibration (an outlier
    /// policy, joint fits) or the configuration is one `calibrate` rejects.
    pub(super) fn new(
        est: &Estimator,
        cfg: &CalibrationConfig,
        angles_deg: &[f64],
    ) -> Option<Self> {
        if est.joint || cfg.average_outliers != OutlierPolicy::None {
            return None;
        }
        if cfg.amplitude_outliers != OutlierPolicy::None || angles_deg.len() < 3 {
            return None;
        }
        let level = cfg.fit.conf_level;
        if !(cfg.field.is_finite() && cfg.field > 0.0 && level > 0.0 && level < 1.0) {
            return None;
        }
        let inclined = match cfg.geometry {
            SensorGeometry::Orthogonal => None,
            SensorGeometry::Inclined { mount_deg } => {
                let (s, c) = mount_deg.to_radians().sin_cos();
                if !mount_deg.is_finite() || c.abs() < 1e-6 || s.abs() < 1e-6 {
                    return None;
                }
                Some(mount_deg.to_radians())
            }
        };
        if angles_deg.iter().any(|a| !a.is_finite()) {
            return None;
        }
        // The same expressions as calibrate's designs.
        let cos = angles_deg.iter().map(|a| a.to_radians().cos()).collect();
        let abs_sin = angles_deg
            .iter()
            .map(|a| a.to_radians().sin().abs())
            .collect();
        let n = angles_deg.len();
        Some(LeanCalibration {
            n,
            level,
            inclined,
            field: cfg.field,
            avg: Design::new(cos)?,
            amp: Design::new(abs_sin)?,
            q_line: ols::t_quantile_two_sided(level, (n - 2) as f64).ok()?,
            q_mean: ols::t_quantile_two_sided(level, (n - 1) as f64).ok()?,
        })
    }

    fn line(d: &Design, y: impl Iterator<Item = f64> + Clone, n: usize) -> Option<Line> {
        let nf = n as f64;
        let ybar = y.clone().sum::<f64>() / nf;
        let sxy: f64 =
            d.x.iter()
                .zip(y.clone())
                .map(|(x, y)| (x - d.xbar) * (y - ybar))
                .sum();
        let slope = sxy / d.sxx;
        let intercept = ybar - slope * d.xbar;
        let (mut ssr, mut yy) = (0.0, 0.0);
        for (x, y) in d.x.iter().zip(y) {
            let e = y - intercept - slope * x;
            ssr += e * e;
            yy += y * y;
        }
        // calibrate's fit: an exact fit is not an error but has zero
        // variance; leave that (and near-underflow) to it.
        if !(ssr.is_finite() && yy.is_finite())
            || ssr.sqrt() <= 100.0 * PERFECT_FIT_RTOL * yy.sqrt()
        {
            return None;
        }
        let scale = ssr / (nf - 2.0);
        if !scale.is_normal() {
            return None;
        }
        Some(Line {
            intercept,
            slope,
            se_intercept: (scale * (1.0 / nf + d.xbar * d.xbar / d.sxx)).sqrt(),
            se_slope: (scale / d.sxx).sqrt(),
        })
    }

    /// The estimates from the reduced `records` (in the order of the
    /// `angles_deg` given to [`LeanCalibration::new`]), or `None`: call
    /// `calibrate` (see the module docs).
    pub(super) fn calibrate(&self, records: &[CalRecord]) -> Option<LeanResult> {
        if records.len() != self.n
            || records
                .iter()
                .any(|r| !(r.average.is_finite() && r.amplitude.is_finite() && r.amplitude >= 0.0))
        {
            return None;
        }
        let n = self.n;
        let amp_line = Self::line(&self.amp, records.iter().map(|r| r.amplitude), n)?;
        let m = self.field;
        let out = match self.inclined {
            None => {
                let nf = n as f64;
                let mean = records.iter().map(|r| r.average).sum::<f64>() / nf;
                let (mut ssr, mut yy) = (0.0, 0.0);
                for r in records {
                    ssr += (r.average - mean).powi(2);
                    yy += r.average * r.average;
                }
                if ssr.sqrt() <= 100.0 * PERFECT_FIT_RTOL * yy.sqrt() {
                    return None;
                }
                let se = (ssr / (nf - 1.0) / nf).sqrt();
                if !se.is_normal() {
                    return None;
                }
                let slope = Est::from_q(amp_line.slope, amp_line.se_slope, self.q_line);
                LeanResult {
                    bias: Est::from_q(mean, se, self.q_mean),
                    sf_average: None,
                    sf_amplitude: slope.scaled(1.0 / m),
                    ratio: None,
                }
            }
            Some(th2) => {
                let avg_line = Self::line(&self.avg, records.iter().map(|r| r.average), n)?;
                let q = self.q_line;
                let avg_slope = Est::from_q(avg_line.slope, avg_line.se_slope, q);
                let amp_slope = Est::from_q(amp_line.slope, amp_line.se_slope, q);
                let ratio = self.ratio(&avg_line, &amp_line, th2)?;
                LeanResult {
                    bias: Est::from_q(avg_line.intercept, avg_line.se_intercept, q),
                    sf_average: Some(avg_slope.scaled(1.0 / (m * th2.cos()))),
                    sf_amplitude: amp_slope.scaled(1.0 / (m * th2.sin())),
                    ratio: Some(ratio),
                }
            }
        };
        let all = [
            Some(out.bias),
            out.sf_average,
            Some(out.sf_amplitude),
            out.ratio,
        ];
        all.iter().flatten().all(Est::finite).then_some(out)
    }

    /// `calib`'s ratio test estimate: R = s_amp/|s_avg|·cot θ₂, delta-method
    /// standard error, Welch–Satterthwaite df, t interval.
    fn ratio(&self, avg: &Line, amp: &Line, th2: f64) -> Option<Est> {
        let df = (self.n - 2) as f64;
        let (r, se, nu) = calib::ratio_delta(
            (avg.slope, avg.se_slope, df),
            (amp.slope, amp.se_slope, df),
            th2,
        )?;
        if !(r.is_finite() && se.is_finite() && se > 0.0 && nu.is_finite() && nu > 0.0) {
            return None;
        }
        Some(Est::from_q(
            r,
            se,
            ols::t_quantile_two_sided(self.level, nu).ok()?,
        ))
    }
}
