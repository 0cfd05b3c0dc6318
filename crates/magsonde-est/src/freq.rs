//! The cutoff frequency of a sensor from its amplitude against spin frequency.
//!
//! ARL-MR-524 §5 proposes measuring the peak-to-peak output at several spin rates to see
//! whether frequency is a factor. If the sensor is a low-pass of cutoff `fc`, the amplitude
//! at spin frequency `f` is
//!
//! ```text
//! A(f) = a₀ · |H(f; fc)|
//! first order:   |H| = 1/√(1 + x²),                  x = f/fc
//! second order:  |H| = 1/√((1 − x²)² + (2ζx)²)       (ζ = 1/√2: Butterworth, 1/√(1 + x⁴))
//! ```
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | f | spin frequency | Hz |
//! | A | measured amplitude | output units |
//! | a₀ | amplitude at f → 0 | output units |
//! | fc | −3 dB cutoff (first order, Butterworth) or natural frequency (second order) | Hz |
//! | ζ | damping ratio (second order) | |
//! | wᵢ | weight of point i (1/Var Aᵢ up to a constant) | |
//!
//! [`fit_cutoff`] minimises `Σ wᵢ (Aᵢ − a₀|H(fᵢ; fc)|)²` over `(a₀, fc)` by
//! Levenberg–Marquardt (Marquardt's `diag(JᵀWJ)` damping). Two parameters make a 2×2
//! normal-equation solve exact and cheap, the problem is well scaled after the column
//! scaling, and a general crate (argmin, levenberg-marquardt) would add a dependency and
//! nalgebra plumbing for no gain in accuracy, so the iteration is hand-written.
//!
//! **Start.** The first-order model linearizes exactly: `1/A² = 1/a₀² + f²/(a₀² fc²)` is a
//! straight line `α + β f²` in `f²`, so a weighted straight-line fit (weights `wᵢ Aᵢ⁶/4`, the
//! delta-method variance of `1/A²`) gives `a₀ = 1/√α`, `fc = √(α/β)`. For the second order,
//! `1/A² = α(1 + (4ζ² − 2)u + u²)`, `u = f²/fc²`; the start fits `α + γ f⁴` (exact for
//! Butterworth) and takes `fc = (α/γ)^{1/4}`. If the linearization gives `α ≤ 0` or `β ≤ 0`
//! (no visible roll-off), the start is `a₀ = max A`, `fc = max f`.
//!
//! **Uncertainty.** As `scipy.optimize.curve_fit(..., sigma=1/√w, absolute_sigma=False)`:
//! `Cov = s²(JᵀWJ)⁻¹`, `s² = Σwᵢrᵢ²/(n − 2)`, and the interval of fc is
//! `fc ± t_{1−α/2, n−2}·se(fc)`.
//!
//! **Convergence.** Stop when the relative step of both parameters is below 1e-12, or the
//! relative decrease of the weighted SSR is below 1e-15 with a relative step below 1e-8,
//! or the gradient `JᵀWr` vanishes; failing after [`MAX_ITER`] iterations is an error.
//!
//! # Example
//!
//! ```
//! use magsonde_est::freq::{fit_cutoff, RollOffModel};
//! let f = [2.0, 5.0, 10.0, 20.0, 40.0];
//! let a: Vec<f64> = f.iter().map(|f: &f64| 30.0 / (1.0 + (f / 15.0).powi(2)).sqrt()).collect();
//! let fit = fit_cutoff(&f, &a, None, RollOffModel::FirstOrder, 0.95)?;
//! assert!((fit.fc_hz - 15.0).abs() < 1e-9 && (fit.a0 - 30.0).abs() < 1e-9);
//! # Ok::<(), magsonde_est::freq::FreqError>(())
//! ```
//!
//! # References
//!
//! - A. A. Thompson (2002), ARL-MR-524 §5 (the proposed frequency experiment).
//! - D. W. Marquardt (1963), "An algorithm for least-squares estimation of nonlinear
//!   parameters", *J. SIAM* 11(2), 431–441.
//! - J. J. Moré (1978), "The Levenberg–Marquardt algorithm: implementation and theory".
//! - A. V. Oppenheim, A. S. Willsky, *Signals and Systems* (2nd ed.), §6.5.
//! - SciPy documentation of `scipy.optimize.curve_fit`.

use serde::Serialize;
use thiserror::Error;

use crate::ols::t_quantile_two_sided;
use crate::response;

/// Iteration limit of [`fit_cutoff`].
pub const MAX_ITER: usize = 500;

/// The low-pass model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RollOffModel {
    /// `|H| = 1/√(1 + (f/fc)²)`.
    FirstOrder,
    /// `|H| = 1/√((1 − x²)² + (2ζx)²)`, `x = f/fc`.
    SecondOrder {
        /// Damping ratio ζ (> 0; 1/√2 is Butterworth).
        damping: f64,
    },
}

impl RollOffModel {
    /// `|H(f; fc)|`.
    pub fn gain(&self, f_hz: f64, fc_hz: f64) -> f64 {
        let x = f_hz / fc_hz;
        match *self {
            RollOffModel::FirstOrder => response::first_order_gain(x),
            RollOffModel::SecondOrder { damping } => response::second_order_gain(x, damping),
        }
    }

    /// `∂|H|/∂fc`.
    fn dgain_dfc(&self, f_hz: f64, fc_hz: f64) -> f64 {
        let x = f_hz / fc_hz;
        // dx/dfc = −x/fc
        let dxdfc = -x / fc_hz;
        match *self {
            RollOffModel::FirstOrder => {
                // d/dx (1 + x²)^{-1/2} = −x (1 + x²)^{-3/2}
                -x * (1.0 + x * x).powf(-1.5) * dxdfc
            }
            RollOffModel::SecondOrder { damping } => {
                let u = x * x;
                let d = (1.0 - u) * (1.0 - u) + 4.0 * damping * damping * u;
                // dD/dx = 2x(−2(1 − u) + 4ζ²)
                let ddx = 2.0 * x * (-2.0 * (1.0 - u) + 4.0 * damping * damping);
                -0.5 * d.powf(-1.5) * ddx * dxdfc
            }
        }
    }
}

/// Result of [`fit_cutoff`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CutoffFit {
    /// The model fitted.
    pub model: RollOffModel,
    /// Low-frequency amplitude a₀.
    pub a0: f64,
    /// Cutoff fc (Hz).
    pub fc_hz: f64,
    /// Standard error of a₀.
    pub se_a0: f64,
    /// Standard error of fc (Hz).
    pub se_fc_hz: f64,
    /// t interval of fc with n − 2 degrees of freedom.
    pub ci_fc_hz: (f64, f64),
    /// Residual degrees of freedom n − 2.
    pub df: usize,
    /// `s = √(Σwᵢrᵢ²/(n − 2))`.
    pub resid_std_err: f64,
    /// Levenberg–Marquardt iterations taken.
    pub iterations: usize,
    /// Always `true` for a returned fit (non-convergence is an error); kept for reports.
    pub converged: bool,
    /// Covariance of (a₀, fc), `s²(JᵀWJ)⁻¹`.
    pub cov: [[f64; 2]; 2],
}

/// Why [`fit_cutoff`] failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FreqError {
    /// Fewer than 3 points.
    #[error("{0} points are too few for a cutoff fit (need at least 3)")]
    TooFewPoints(usize),
    /// Slices of different lengths.
    #[error("length mismatch: {freq} frequencies, {amplitude} amplitudes, {weights} weights")]
    LengthMismatch {
        /// Frequencies.
        freq: usize,
        /// Amplitudes.
        amplitude: usize,
        /// Weights (0 if none).
        weights: usize,
    },
    /// A value is NaN or infinite.
    #[error("{what} of point {index} is {value}; expected a finite number")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// 1-based index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A frequency, amplitude or weight is not positive.
    #[error("{what} of point {index} is {value}; expected a value > 0")]
    NonPositive {
        /// Which input.
        what: &'static str,
        /// 1-based index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Confidence level outside (0, 1).
    #[error("confidence level must lie in (0, 1), got {0}")]
    InvalidConfLevel(f64),
    /// Damping ratio not positive and finite.
    #[error("damping ratio must be finite and > 0, got {0}")]
    InvalidDamping(f64),
    /// Fewer than two distinct frequencies: fc is not identifiable.
    #[error("the frequencies must take at least two distinct values")]
    Unidentifiable,
    /// The Jacobian is singular at the solution.
    #[error("the Jacobian is singular at the solution: fc is not identifiable from these data")]
    Singular,
    /// No convergence within the iteration limit.
    #[error("Levenberg–Marquardt did not converge in {0} iterations")]
    NotConverged(usize),
}

pub use crate::response::{first_order_phase_lag_rad, second_order_phase_lag_rad};

fn validate(
    f: &[f64],
    a: &[f64],
    w: Option<&[f64]>,
    model: RollOffModel,
    level: f64,
) -> Result<(), FreqError> {
    let wl = w.map_or(0, |w| w.len());
    if f.len() != a.len() || w.is_some_and(|w| w.len() != f.len()) {
        return Err(FreqError::LengthMismatch {
            freq: f.len(),
            amplitude: a.len(),
            weights: wl,
        });
    }
    if f.len() < 3 {
        return Err(FreqError::TooFewPoints(f.len()));
    }
    let mut cols: Vec<(&'static str, &[f64])> = vec![("frequency", f), ("amplitude", a)];
    if let Some(w) = w {
        cols.push(("weight", w));
    }
    for (what, v) in cols {
        for (i, &x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(FreqError::NonFinite {
                    what,
                    index: i + 1,
                    value: x,
                });
            }
            if x <= 0.0 {
                return Err(FreqError::NonPositive {
                    what,
                    index: i + 1,
                    value: x,
                });
            }
        }
    }
    if !(level > 0.0 && level < 1.0) {
        return Err(FreqError::InvalidConfLevel(level));
    }
    if let RollOffModel::SecondOrder { damping } = model
        && !(damping.is_finite() && damping > 0.0)
    {
        return Err(FreqError::InvalidDamping(damping));
    }
    let f0 = f[0];
    if f.iter().all(|&x| (x - f0).abs() <= 1e-12 * f0) {
        return Err(FreqError::Unidentifiable);
    }
    Ok(())
}

/// Weighted straight-line fit `y = α + β t`; `None` if degenerate.
fn line(t: &[f64], y: &[f64], w: &[f64]) -> Option<(f64, f64)> {
    let sw: f64 = w.iter().sum();
    let mt = t.iter().zip(w).map(|(t, w)| t * w).sum::<f64>() / sw;
    let my = y.iter().zip(w).map(|(y, w)| y * w).sum::<f64>() / sw;
    let mut stt = 0.0;
    let mut sty = 0.0;
    for ((t, y), w) in t.iter().zip(y).zip(w) {
        stt += w * (t - mt) * (t - mt);
        sty += w * (t - mt) * (y - my);
    }
    (stt > 0.0).then(|| {
        let b = sty / stt;
        (my - b * mt, b)
    })
}

/// Starting values `(a₀, fc)` from the linearization (see the module docs).
pub fn linearized_start(
    freq_hz: &[f64],
    amplitude: &[f64],
    weights: Option<&[f64]>,
    model: RollOffModel,
) -> (f64, f64) {
    let n = freq_hz.len();
    let w: Vec<f64> = (0..n)
        .map(|i| weights.map_or(1.0, |w| w[i]) * amplitude[i].powi(6) / 4.0)
        .collect();
    let y: Vec<f64> = amplitude.iter().map(|a| 1.0 / (a * a)).collect();
    let (t, root): (Vec<f64>, f64) = match model {
        RollOffModel::FirstOrder => (freq_hz.iter().map(|f| f * f).collect(), 0.5),
        RollOffModel::SecondOrder { .. } => (freq_hz.iter().map(|f| f.powi(4)).collect(), 0.25),
    };
    let fallback = (
        amplitude.iter().cloned().fold(0.0, f64::max),
        freq_hz.iter().cloned().fold(0.0, f64::max),
    );
    match line(&t, &y, &w) {
        Some((al, be)) if al > 0.0 && be > 0.0 && (al / be).is_finite() => {
            (1.0 / al.sqrt(), (al / be).powf(root))
        }
        _ => fallback,
    }
}

struct Eval {
    ssr: f64,
    jtj: [[f64; 2]; 2],
    jtr: [f64; 2],
}

fn evaluate(f: &[f64], a: &[f64], w: &[f64], model: RollOffModel, a0: f64, fc: f64) -> Eval {
    let mut e = Eval {
        ssr: 0.0,
        jtj: [[0.0; 2]; 2],
        jtr: [0.0; 2],
    };
    for i in 0..f.len() {
        let h = model.gain(f[i], fc);
        let r = a[i] - a0 * h;
        let j = [h, a0 * model.dgain_dfc(f[i], fc)];
        e.ssr += w[i] * r * r;
        for p in 0..2 {
            e.jtr[p] += w[i] * j[p] * r;
            for q in 0..2 {
                e.jtj[p][q] += w[i] * j[p] * j[q];
            }
        }
    }
    e
}

fn solve2(m: [[f64; 2]; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let scale = m[0][0].abs() * m[1][1].abs();
    if !(det.is_finite() && det > 1e-14 * scale && scale > 0.0) {
        return None;
    }
    Some([
        (b[0] * m[1][1] - b[1] * m[0][1]) / det,
        (m[0][0] * b[1] - m[1][0] * b[0]) / det,
    ])
}

/// Fit `A(f) = a₀|H(f; fc)|` by weighted nonlinear least squares (see the module docs).
///
/// # Errors
/// [`FreqError`] for fewer than 3 points, mismatched lengths, non-finite or non-positive
/// frequencies, amplitudes or weights, a confidence level outside (0, 1), an invalid
/// damping, a single distinct frequency, a singular Jacobian, or non-convergence.
pub fn fit_cutoff(
    freq_hz: &[f64],
    amplitude: &[f64],
    weights: Option<&[f64]>,
    model: RollOffModel,
    conf_level: f64,
) -> Result<CutoffFit, FreqError> {
    validate(freq_hz, amplitude, weights, model, conf_level)?;
    let n = freq_hz.len();
    let w: Vec<f64> = weights.map_or_else(|| vec![1.0; n], |w| w.to_vec());
    let (a0, fc) = linearized_start(freq_hz, amplitude, weights, model);
    let mut lm = CutoffLm {
        f: freq_hz,
        a: amplitude,
        w: &w,
        model,
        a0,
        fc,
        cur: evaluate(freq_hz, amplitude, &w, model, a0, fc),
        lambda: 1e-3,
    };
    let mut converged = false;
    let mut iterations = 0;
    while iterations < MAX_ITER {
        iterations += 1;
        if lm.iterate() {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(FreqError::NotConverged(iterations));
    }
    let (a0, fc, cur) = (lm.a0, lm.fc, lm.cur);
    let df = n - 2;
    let s2 = cur.ssr / df as f64;
    let cov = covariance(&cur, s2)?;
    let (se_a0, se_fc) = (cov[0][0].max(0.0).sqrt(), cov[1][1].max(0.0).sqrt());
    let q = if se_fc == 0.0 {
        0.0
    } else {
        // df = n − 2 is 0 only for two points.
        t_quantile_two_sided(conf_level, df as f64).map_err(|_| FreqError::TooFewPoints(df + 2))?
    };
    Ok(CutoffFit {
        model,
        a0,
        fc_hz: fc,
        se_a0,
        se_fc_hz: se_fc,
        ci_fc_hz: (fc - q * se_fc, fc + q * se_fc),
        df,
        resid_std_err: s2.sqrt(),
        iterations,
        converged,
        cov,
    })
}

/// The Levenberg–Marquardt state of [`fit_cutoff`] on the points `(f, a)` with
/// weights `w`.
struct CutoffLm<'a> {
    f: &'a [f64],
    a: &'a [f64],
    w: &'a [f64],
    model: RollOffModel,
    a0: f64,
    fc: f64,
    /// SSR, JᵀJ and Jᵀr at `(a0, fc)`.
    cur: Eval,
    /// Marquardt's damping λ.
    lambda: f64,
}

impl CutoffLm<'_> {
    /// One iteration: stop at a zero SSR or a vanishing scaled gradient; else
    /// try steps `(JᵀJ + λ·diag JᵀJ) δ = Jᵀr` with λ ×10 after each rejected one
    /// (at most 60) until the SSR does not increase (λ ÷10, at least 1e-12).
    /// Returns whether the fit has converged (including when no damping
    /// decreases the SSR: at the minimum to rounding).
    fn iterate(&mut self) -> bool {
        let cur = &self.cur;
        let g = cur.jtr;
        let gscale = (cur.jtj[0][0] * cur.ssr).sqrt().max(f64::MIN_POSITIVE);
        let gscale2 = (cur.jtj[1][1] * cur.ssr).sqrt().max(f64::MIN_POSITIVE);
        if cur.ssr == 0.0 || (g[0].abs() / gscale <= 1e-15 && g[1].abs() / gscale2 <= 1e-15) {
            return true;
        }
        // Try steps with increasing damping until the SSR decreases.
        for _ in 0..60 {
            let mut m = self.cur.jtj;
            m[0][0] *= 1.0 + self.lambda;
            m[1][1] *= 1.0 + self.lambda;
            let Some(step) = solve2(m, g) else {
                self.lambda *= 10.0;
                continue;
            };
            let (a0, fc) = (self.a0, self.fc);
            let (na0, nfc) = (a0 + step[0], fc + step[1]);
            if !(nfc > 0.0 && na0.is_finite() && nfc.is_finite()) {
                self.lambda *= 10.0;
                continue;
            }
            let next = evaluate(self.f, self.a, self.w, self.model, na0, nfc);
            let ssr = self.cur.ssr;
            if next.ssr.is_finite() && next.ssr <= ssr {
                let rel = (step[0].abs() / a0.abs().max(f64::MIN_POSITIVE)).max(step[1].abs() / fc);
                let dec = (ssr - next.ssr) / ssr.max(f64::MIN_POSITIVE);
                self.a0 = na0;
                self.fc = nfc;
                self.cur = next;
                self.lambda = (self.lambda / 10.0).max(1e-12);
                return rel <= 1e-12 || (dec <= 1e-15 && rel <= 1e-8);
            }
            self.lambda *= 10.0;
        }
        // No decrease at any damping: we are at the minimum to rounding.
        true
    }
}

/// The parameter covariance `s²(JᵀJ)⁻¹` of `(a0, fc)` at the solution.
///
/// # Errors
/// [`FreqError::Singular`] when JᵀJ is singular to rounding.
fn covariance(cur: &Eval, s2: f64) -> Result<[[f64; 2]; 2], FreqError> {
    let m = cur.jtj;
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if !(det.is_finite() && det > 1e-14 * m[0][0].abs() * m[1][1].abs() && det > 0.0) {
        return Err(FreqError::Singular);
    }
    let inv = [
        [m[1][1] / det, -m[0][1] / det],
        [-m[1][0] / det, m[0][0] / det],
    ];
    Ok([
        [s2 * inv[0][0], s2 * inv[0][1]],
        [s2 * inv[1][0], s2 * inv[1][1]],
    ])
}
