//! IEEE Std 1057 sine-wave fits: three-parameter (known frequency) and four-parameter
//! (frequency estimated).

use super::qr::{Grid, StreamQr, for_each_phase};
use super::{ReduceError, Reduction, Series, validate_frequency};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Smallest accepted reciprocal condition estimate `min|Rᵢᵢ| / max|Rᵢᵢ|` of the (column-scaled)
/// design; below it the fit is reported as rank-deficient.
const RCOND_MIN: f64 = 1e-12;

/// Initial Levenberg–Marquardt damping `μ` (relative to each squared column norm `Dⱼ²`).
const MU_INIT: f64 = 1e-3;
/// Smallest damping kept after successful steps.
const MU_MIN: f64 = 1e-15;
/// Damping at which a four-parameter fit gives up (every step rejected).
const MU_MAX: f64 = 1e20;

/// Result of a sine-wave fit.
///
/// Model (IEEE Std 1057-2017 §4.1.4, cosine convention), with `tₙ = t₀ + n / fs` the sample
/// times of the [`Series`]:
///
/// ```text
/// yₙ ≈ C + A₀ cos(2πf tₙ) + B₀ sin(2πf tₙ) = C + A cos(2πf tₙ + φ),
/// A = √(A₀² + B₀²) ≥ 0,   φ = atan2(−B₀, A₀) ∈ [−π, π],
/// ```
///
/// - `C` [`SineFit::offset`], `A` [`SineFit::amplitude`], `φ` [`SineFit::phase_rad`] (radians,
///   referenced to `t = 0` of the series' time axis, i.e. `t₀` is the time of sample 0);
/// - `A₀` [`SineFit::cos_coef`], `B₀` [`SineFit::sin_coef`], `f` [`SineFit::frequency_hz`].
///
/// The MAGSONDE physics writes the transverse signal as `∝ sin θs`; the same fit in the sine
/// convention is `C + A sin(2πf t + ψ)` with `ψ = φ + π/2` ([`SineFit::phase_sin_rad`]).
///
/// Uncertainties (white-noise least-squares theory, as statsmodels' `cov_params`):
///
/// ```text
/// σ̂² = SSR / (N − p),   Cov(θ̂) = σ̂² (JᵀJ)⁻¹,   θ = (A₀, B₀, C, f),
/// ```
///
/// `J` the Jacobian of the model (the design matrix for the three-parameter fit, `p = 3`; the
/// linearised model at the solution for the four-parameter fit, `p = 4`). `(JᵀJ)⁻¹` is computed
/// as `R⁻¹R⁻ᵀ` from the QR factor, never from the normal equations. For the three-parameter fit
/// the frequency row and column of [`SineFit::cov`] are zero. Standard errors of `A` and `φ`
/// follow by the delta method with `∇A = (A₀, B₀)/A` and `∇φ = (B₀, −A₀)/A²`:
/// `se(A)² = ∇Aᵀ Σ_AB ∇A`, `se(φ)² = ∇φᵀ Σ_AB ∇φ` (`Σ_AB` the (A₀, B₀) block). Both are `None`
/// when `A = 0`, where the polar map is not differentiable.
///
/// # References
/// - IEEE Std 1057-2017, *Digitizing Waveform Recorders*, §4.1.4.1 (three-parameter fit),
///   §4.1.4.2 (four-parameter fit).
/// - IEEE Std 1241-2010, *Terminology and Test Methods for ADCs*, §4.1.4.
/// - P. Händel, "Properties of the IEEE-STD-1057 four-parameter sine wave fit algorithm",
///   *IEEE Trans. Instrum. Meas.* 49(6) (2000) 1189–1193.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SineFit {
    /// Offset `C`.
    pub offset: f64,
    /// Amplitude `A = √(A₀² + B₀²) ≥ 0`.
    pub amplitude: f64,
    /// Phase `φ` of `A cos(2πf t + φ)`, radians in `[−π, π]`.
    pub phase_rad: f64,
    /// Frequency `f` in Hz (the given one for the three-parameter fit).
    pub frequency_hz: f64,
    /// `A₀`, coefficient of `cos(2πf t)`.
    pub cos_coef: f64,
    /// `B₀`, coefficient of `sin(2πf t)`.
    pub sin_coef: f64,
    /// Residual RMS `√(SSR / N)` (IEEE Std 1057's "rms error of the fit").
    pub resid_rms: f64,
    /// `σ̂ = √(SSR / (N − p))`, the noise standard deviation estimate used in `cov`.
    pub sigma_hat: f64,
    /// Residual sum of squares `SSR = Σ (yₙ − ŷₙ)²`.
    pub ssr: f64,
    /// Number of samples `N`.
    pub n_samples: usize,
    /// Number of fitted parameters `p` (3 or 4).
    pub n_params: usize,
    /// Parameter covariance `σ̂²(JᵀJ)⁻¹`, order `(A₀, B₀, C, f [Hz])`.
    pub cov: [[f64; 4]; 4],
    /// Standard error of `C`.
    pub se_offset: f64,
    /// Standard error of `A` (delta method); `None` when `A = 0`.
    pub se_amplitude: Option<f64>,
    /// Standard error of `φ` in radians (delta method); `None` when `A = 0`.
    pub se_phase: Option<f64>,
    /// Standard error of `f` in Hz; `None` for the three-parameter fit.
    pub se_frequency: Option<f64>,
    /// Gauss–Newton/Levenberg–Marquardt iterations (0 for the direct three-parameter solve).
    pub iterations: usize,
    /// Convergence flag. Always `true` in a returned fit: non-convergence is
    /// [`ReduceError::NotConverged`]. Kept so serialised results record it.
    pub converged: bool,
}

impl SineFit {
    /// Model value `C + A₀ cos(2πf t) + B₀ sin(2πf t)` at time `t` (seconds).
    pub fn eval(&self, t: f64) -> f64 {
        let (s, c) = (TAU * self.frequency_hz * t).sin_cos();
        self.offset + self.cos_coef * c + self.sin_coef * s
    }

    /// Phase `ψ` of the sine convention `C + A sin(2πf t + ψ)`: `ψ = φ + π/2`, wrapped to
    /// `(−π, π]`. Same standard error as `φ`.
    pub fn phase_sin_rad(&self) -> f64 {
        wrap_pi(self.phase_rad + std::f64::consts::FRAC_PI_2)
    }

    /// Residuals `yₙ − ŷₙ` of the fit on `series` (allocates; for diagnostics and plots).
    pub fn residuals(&self, series: &Series<'_>) -> Vec<f64> {
        series
            .samples()
            .iter()
            .enumerate()
            .map(|(n, y)| y - self.eval(series.time(n)))
            .collect()
    }
}

fn wrap_pi(x: f64) -> f64 {
    let w = x - TAU * (x / TAU).round();
    if w <= -std::f64::consts::PI {
        w + TAU
    } else {
        w
    }
}

/// How the four-parameter fit chooses its starting frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrequencyStart {
    /// Start at the nominal frequency passed to [`sine_fit_4`].
    Nominal,
    /// Start at the periodogram peak found by [`dft_peak_frequency`] within
    /// `nominal·(1 ± rel_band)` on a grid `fs / (N·oversample)`.
    DftPeak {
        /// Half-width of the search band relative to the nominal frequency, in `(0, 1)`.
        rel_band: f64,
        /// Grid oversampling relative to the DFT bin spacing `fs / N`, `≥ 1`.
        oversample: u32,
    },
}

/// Configuration of the four-parameter sine fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SineFit4Config {
    /// Maximum number of Levenberg–Marquardt iterations (Jacobian evaluations), `≥ 1`.
    pub max_iter: usize,
    /// Relative step tolerance: converged when `‖D δ‖ ≤ xtol · ‖D θ‖` (`D` = Jacobian column
    /// norms, MINPACK's scaling). In `(0, 1)`.
    pub xtol: f64,
    /// Starting frequency.
    pub start: FrequencyStart,
}

impl Default for SineFit4Config {
    /// `max_iter = 100`, `xtol = 1e-12`, start at the DFT peak within ±20 % of nominal on a
    /// half-bin grid (`oversample = 2`; the parabolic refinement then lands well within the
    /// half-bin basin of the least-squares minimum).
    fn default() -> Self {
        Self {
            max_iter: 100,
            xtol: 1e-12,
            start: FrequencyStart::DftPeak {
                rel_band: 0.2,
                oversample: 8,
            },
        }
    }
}

impl SineFit4Config {
    /// Checks the ranges documented on the fields.
    ///
    /// # Errors
    /// [`ReduceError::InvalidConfig`] naming the offending field.
    pub fn validate(&self) -> Result<(), ReduceError> {
        if self.max_iter == 0 {
            return Err(ReduceError::InvalidConfig {
                field: "max_iter",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        if !(self.xtol.is_finite() && self.xtol > 0.0 && self.xtol < 1.0) {
            return Err(ReduceError::InvalidConfig {
                field: "xtol",
                value: self.xtol,
                reason: "must be in (0, 1)",
            });
        }
        if let FrequencyStart::DftPeak {
            rel_band,
            oversample,
        } = self.start
        {
            validate_band(rel_band, oversample)?;
        }
        Ok(())
    }
}

fn validate_band(rel_band: f64, oversample: u32) -> Result<(), ReduceError> {
    if !(rel_band.is_finite() && rel_band > 0.0 && rel_band < 1.0) {
        return Err(ReduceError::InvalidConfig {
            field: "rel_band",
            value: rel_band,
            reason: "must be in (0, 1)",
        });
    }
    if oversample == 0 {
        return Err(ReduceError::InvalidConfig {
            field: "oversample",
            value: 0.0,
            reason: "must be at least 1",
        });
    }
    Ok(())
}

fn check_rank(rcond: f64, reduction: Reduction) -> Result<(), ReduceError> {
    if rcond.is_nan() || rcond <= RCOND_MIN {
        Err(ReduceError::RankDeficient { reduction, rcond })
    } else {
        Ok(())
    }
}

/// Centered coefficients `(a, b, c)` of `c + a cos θₙ + b sin θₙ`, `θₙ = ω(n − n_c)`, plus the
/// QR state (for the covariance).
fn fit3_centered(
    y: &[f64],
    omega: f64,
    grid: Grid<'_>,
    reduction: Reduction,
) -> Result<([f64; 3], StreamQr<3>), ReduceError> {
    let center = (y.len() as f64 - 1.0) / 2.0;
    let mut qr = StreamQr::<3>::new();
    for_each_phase(y.len(), omega, center, grid, |n, c, s| {
        qr.push([c, s, 1.0], y[n]);
    });
    qr.flush();
    check_rank(qr.rcond(), reduction)?;
    Ok((qr.solve(&qr.qty()), qr))
}

/// IEEE Std 1057 three-parameter sine fit at a known frequency (§4.1.4.1).
///
/// Linear least squares of `yₙ` on `[cos ωtₙ, sin ωtₙ, 1]`, `ω = 2π·freq_hz`, solved by a
/// streaming Householder QR (no `N × 3` allocation, no normal equations). Internally the time
/// axis is centred on the middle of the record (better conditioning); the reported `A₀, B₀, φ`
/// and covariance are rotated back exactly to the series' time origin. See [`SineFit`] for the
/// model, phase convention and uncertainties (`p = 3`).
///
/// # Errors
/// - [`ReduceError::InvalidFrequency`] unless `0 < freq_hz < fs/2` (at or above Nyquist the
///   cosine and sine regressors alias or vanish);
/// - [`ReduceError::TooFewSamples`] for `N < 4` (at least one residual degree of freedom);
/// - [`ReduceError::RankDeficient`] when the regressors are numerically dependent.
pub fn sine_fit_3(series: &Series<'_>, freq_hz: f64) -> Result<SineFit, ReduceError> {
    validate_frequency(freq_hz, series.fs())?;
    let n = series.len();
    if n < 4 {
        return Err(ReduceError::TooFewSamples {
            reduction: Reduction::Sine3,
            needed: 4,
            got: n,
        });
    }
    let omega = TAU * freq_hz / series.fs();
    let ([a, b, c], qr) = fit3_centered(series.samples(), omega, series.grid(), Reduction::Sine3)?;
    let u3 = qr.unscaled_covariance();
    let mut ucov = [[0.0; 4]; 4];
    for i in 0..3 {
        ucov[i][..3].copy_from_slice(&u3[i]);
    }
    Ok(finish(
        series,
        [a, b, c],
        omega,
        freq_hz,
        &ucov,
        qr.ssr(),
        3,
        0,
    ))
}

/// IEEE Std 1057 four-parameter sine fit, frequency estimated (§4.1.4.2).
///
/// Minimises `Σₙ (yₙ − C − A₀ cos ωtₙ − B₀ sin ωtₙ)²` over `(A₀, B₀, C, ω)`:
///
/// 1. starting frequency from [`SineFit4Config::start`] (the nominal `freq_hz`, or the
///    periodogram peak near it, [`dft_peak_frequency`]);
/// 2. the three-parameter fit at that frequency gives `(A₀, B₀, C)`;
/// 3. Levenberg–Marquardt iterations on the linearised model (the IEEE 1057 iteration with the
///    frequency-derivative column `∂ŷ/∂ω = t(−A₀ sin ωt + B₀ cos ωt)`), each step
///    `δ = argmin ‖J δ − r‖² + μ‖D δ‖²` solved by QR of `[R; √μ D]` (Marquardt's damping
///    `μ·diag(JᵀJ)` with MINPACK's scaling `D` = running maximum of the Jacobian column norms;
///    `μ₀ = 10⁻³`, `μ` ÷10 after an accepted step, ×10 after a rejected one). Damping makes the iteration robust where plain
///    Gauss–Newton (the standard's pseudo-code) can diverge from a poor start.
/// 4. Converged when `‖D δ‖ ≤ xtol·‖D θ‖`; the covariance is `σ̂²(JᵀJ)⁻¹` at the solution with
///    `σ̂² = SSR/(N − 4)`.
///
/// The least-squares cost has local minima about one DFT bin (`fs/N`) apart, so the start must
/// be within roughly half a bin of the true frequency; the DFT-peak start provides that when the
/// sinusoid dominates the record.
///
/// # Errors
/// - [`ReduceError::InvalidFrequency`] unless `0 < freq_hz < fs/2`;
/// - [`ReduceError::InvalidConfig`] for an invalid `cfg`;
/// - [`ReduceError::TooFewSamples`] for `N < 5`;
/// - [`ReduceError::RankDeficient`] when the Jacobian is numerically rank-deficient (e.g. no
///   sinusoid in the record, so the frequency is not identifiable);
/// - [`ReduceError::NotConverged`] after `max_iter` iterations or when no step reduces the
///   residual — never a NaN result.
pub fn sine_fit_4(
    series: &Series<'_>,
    freq_hz: f64,
    cfg: &SineFit4Config,
) -> Result<SineFit, ReduceError> {
    let fs = series.fs();
    validate_frequency(freq_hz, fs)?;
    cfg.validate()?;
    let n = series.len();
    if n < 5 {
        return Err(ReduceError::TooFewSamples {
            reduction: Reduction::Sine4,
            needed: 5,
            got: n,
        });
    }
    let y = series.samples();
    let f_start = match cfg.start {
        FrequencyStart::Nominal => freq_hz,
        FrequencyStart::DftPeak {
            rel_band,
            oversample,
        } => dft_peak_frequency(series, freq_hz, rel_band, oversample)?,
    };
    let center = (n as f64 - 1.0) / 2.0;
    let h = center; // half-length: κₙ = (n − n_c)/h ∈ [−1, 1]
    let omega0 = TAU * f_start / fs;
    let grid = series.grid();
    let ([a0, b0, c0], _) = fit3_centered(y, omega0, grid, Reduction::Sine4)?;
    // θ = (a, b, c, u), u = ω·h (radians per half record) keeps the columns comparably scaled.
    let mut lm = Lm4 {
        y,
        grid,
        center,
        h,
        p: [a0, b0, c0, omega0 * h],
        u_max: std::f64::consts::PI * h,
        diag: [0.0_f64; 4],
        mu: MU_INIT,
        rel_step: f64::INFINITY,
    };
    let mut converged = false;
    let mut iterations = 0;
    while iterations < cfg.max_iter {
        iterations += 1;
        match lm.iterate(cfg.xtol)? {
            LmOutcome::Accepted => {}
            LmOutcome::Converged => {
                converged = true;
                break;
            }
            LmOutcome::Stopped => break,
        }
    }
    let p = lm.p;
    let omega = p[3] / h;
    let frequency_hz = omega * fs / TAU;
    if !converged {
        return Err(ReduceError::NotConverged {
            iterations,
            frequency_hz,
            rel_step: lm.rel_step,
        });
    }
    let acc = jacobian_qr(y, grid, &p, center, h);
    check_rank(acc.rcond(), Reduction::Sine4)?;
    let ucov = omega_covariance(&acc, h);
    let ssr = acc.sum_y2();
    Ok(finish(
        series,
        [p[0], p[1], p[2]],
        omega,
        frequency_hz,
        &ucov,
        ssr,
        4,
        iterations,
    ))
}

/// How one Levenberg–Marquardt iteration of [`sine_fit_4`] ended.
enum LmOutcome {
    /// A step reduced the residual; iterate again.
    Accepted,
    /// The step is below tolerance: at the minimum.
    Converged,
    /// A non-finite step, or the damping exceeded [`MU_MAX`]: give up.
    Stopped,
}

/// The Levenberg–Marquardt state of [`sine_fit_4`] on the samples `y`, with the
/// time origin `center` and half-length `h` of the record.
struct Lm4<'a> {
    y: &'a [f64],
    /// Where the samples sit.
    grid: Grid<'a>,
    center: f64,
    h: f64,
    /// θ = (a, b, c, u), u = ω·h.
    p: [f64; 4],
    /// Upper limit of u (the Nyquist frequency).
    u_max: f64,
    /// MINPACK's scaling `D`: running maximum of the Jacobian column norms.
    diag: [f64; 4],
    /// Marquardt's damping μ.
    mu: f64,
    /// `‖D δ‖/‖D θ‖` of the last step tried.
    rel_step: f64,
}

impl Lm4<'_> {
    /// One iteration: the Jacobian's QR at θ, then steps
    /// `δ = argmin ‖J δ − r‖² + μ‖D δ‖²` with μ ×10 after each rejected one,
    /// until a step reduces the residual (μ ÷10) or the iteration ends.
    ///
    /// # Errors
    /// [`ReduceError::RankDeficient`] for a rank-deficient Jacobian.
    fn iterate(&mut self, xtol: f64) -> Result<LmOutcome, ReduceError> {
        let (y, grid, center, h) = (self.y, self.grid, self.center, self.h);
        let acc = jacobian_qr(y, grid, &self.p, center, h);
        check_rank(acc.rcond(), Reduction::Sine4)?;
        let ssr = acc.sum_y2();
        for (j, d) in self.diag.iter_mut().enumerate() {
            *d = d.max(acc.column_norm(j));
        }
        loop {
            let (diag, p) = (&self.diag, &self.p);
            let mut damped = acc;
            for (j, d) in diag.iter().enumerate() {
                let mut row = [0.0; 4];
                row[j] = self.mu.sqrt() * d;
                damped.push(row, 0.0);
            }
            damped.flush();
            let delta = damped.solve(&damped.qty());
            let step = scaled_norm(diag, &delta);
            let trial = [
                p[0] + delta[0],
                p[1] + delta[1],
                p[2] + delta[2],
                p[3] + delta[3],
            ];
            self.rel_step = step / scaled_norm(diag, p);
            if !self.rel_step.is_finite() {
                return Ok(LmOutcome::Stopped);
            }
            let ok = trial[3] > 0.0 && trial[3] < self.u_max;
            let ssr_trial = if ok {
                ssr_at(y, grid, &trial, center, h)
            } else {
                f64::INFINITY
            };
            let tiny = self.rel_step <= xtol;
            if ssr_trial < ssr || (tiny && ssr_trial <= ssr) {
                self.p = trial;
                self.mu = (self.mu * 0.1).max(MU_MIN);
                if tiny || step <= xtol * scaled_norm(&self.diag, &self.p) {
                    return Ok(LmOutcome::Converged);
                }
                return Ok(LmOutcome::Accepted);
            }
            if tiny {
                // The step is below tolerance and does not reduce the residual: at the minimum
                // to rounding.
                return Ok(LmOutcome::Converged);
            }
            self.mu *= 10.0;
            if self.mu > MU_MAX {
                return Ok(LmOutcome::Stopped);
            }
        }
    }
}

/// The unscaled covariance `(JᵀJ)⁻¹` of `(a, b, c, ω)`: the u = ω·h row and
/// column of the Jacobian's `acc` divided by `h`.
fn omega_covariance(acc: &StreamQr<4>, h: f64) -> [[f64; 4]; 4] {
    let mut ucov = acc.unscaled_covariance();
    // Convert the u = ω·h row/column to ω (rad/sample).
    for (i, row) in ucov.iter_mut().enumerate() {
        row[3] /= h;
        if i == 3 {
            for v in row.iter_mut() {
                *v /= h;
            }
        }
    }
    ucov
}

fn scaled_norm(d: &[f64; 4], v: &[f64; 4]) -> f64 {
    d.iter()
        .zip(v)
        .map(|(a, b)| (a * b) * (a * b))
        .sum::<f64>()
        .sqrt()
}

/// QR of the Jacobian at `p` with the residual as right-hand side.
fn jacobian_qr(y: &[f64], grid: Grid<'_>, p: &[f64; 4], center: f64, h: f64) -> StreamQr<4> {
    let [a, b, c, u] = *p;
    let mut acc = StreamQr::<4>::new();
    for_each_phase(y.len(), u / h, center, grid, |n, cs, sn| {
        let kappa = (grid.position(n) - center) / h;
        let r = y[n] - (c + a * cs + b * sn);
        acc.push([cs, sn, 1.0, kappa * (b * cs - a * sn)], r);
    });
    acc.flush();
    acc
}

/// Residual sum of squares at `p`.
fn ssr_at(y: &[f64], grid: Grid<'_>, p: &[f64; 4], center: f64, h: f64) -> f64 {
    let [a, b, c, u] = *p;
    let mut ssr = 0.0;
    for_each_phase(y.len(), u / h, center, grid, |n, cs, sn| {
        let r = y[n] - (c + a * cs + b * sn);
        ssr += r * r;
    });
    ssr
}

/// Builds the [`SineFit`] from centred coefficients `(a, b, c)` at `omega` (rad/sample) and the
/// unscaled covariance `(JᵀJ)⁻¹` in the centred parameters `(a, b, c, ω)`.
#[allow(clippy::too_many_arguments)]
fn finish(
    series: &Series<'_>,
    [a, b, c]: [f64; 3],
    omega: f64,
    frequency_hz: f64,
    ucov: &[[f64; 4]; 4],
    ssr: f64,
    n_params: usize,
    iterations: usize,
) -> SineFit {
    let n = series.len();
    let fs = series.fs();
    let center = (n as f64 - 1.0) / 2.0;
    // θₙ = ω(n − n_c) = 2πf tₙ − ψ with ψ = ω (n_c + t₀ fs).
    let psi_w = center + series.t0() * fs;
    let (sp, cp) = (omega * psi_w).sin_cos();
    let a0 = a * cp - b * sp;
    let b0 = a * sp + b * cp;
    // Jacobian G of (A₀, B₀, C, f) w.r.t. (a, b, c, ω).
    let g = [
        [cp, -sp, 0.0, -b0 * psi_w],
        [sp, cp, 0.0, a0 * psi_w],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, fs / TAU],
    ];
    let dof = (n - n_params) as f64;
    let sigma2 = ssr / dof;
    let mut gc = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            gc[i][j] = (0..4).map(|k| g[i][k] * ucov[k][j]).sum();
        }
    }
    let mut cov = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            cov[i][j] = sigma2 * (0..4).map(|k| gc[i][k] * g[j][k]).sum::<f64>();
        }
    }
    let amplitude = a0.hypot(b0);
    let phase_rad = (-b0).atan2(a0);
    let quad = |u: [f64; 2]| {
        let v = u[0] * u[0] * cov[0][0] + 2.0 * u[0] * u[1] * cov[0][1] + u[1] * u[1] * cov[1][1];
        v.max(0.0).sqrt()
    };
    let (se_amplitude, se_phase) = if amplitude > 0.0 {
        let a2 = amplitude * amplitude;
        (
            Some(quad([a0 / amplitude, b0 / amplitude])),
            Some(quad([b0 / a2, -a0 / a2])),
        )
    } else {
        (None, None)
    };
    SineFit {
        offset: c,
        amplitude,
        phase_rad,
        frequency_hz,
        cos_coef: a0,
        sin_coef: b0,
        resid_rms: (ssr / n as f64).sqrt(),
        sigma_hat: sigma2.sqrt(),
        ssr,
        n_samples: n,
        n_params,
        cov,
        se_offset: cov[2][2].max(0.0).sqrt(),
        se_amplitude,
        se_phase,
        se_frequency: (n_params == 4).then(|| cov[3][3].max(0.0).sqrt()),
        iterations,
        converged: true,
    }
}

/// Frequency of the periodogram peak near a nominal frequency.
///
/// Evaluates `P(f) = |Σₙ (yₙ − ȳ) e^{−i2πf n/fs}|²` on a uniform grid of step at most
/// `fs / (N·oversample)` over `nominal·(1 ± rel_band)` (clipped to `(0, fs/2)`), takes the
/// largest value and refines it by a parabola through it and its two neighbours. Cost
/// `O(N · G)` for `G ≈ 2·rel_band·nominal·N·oversample/fs + 1` grid points.
///
/// Used as the starting value of [`sine_fit_4`] (IEEE Std 1057 §4.1.4.2 recommends starting the
/// four-parameter fit from a DFT-based frequency estimate).
///
/// # Errors
/// [`ReduceError::InvalidFrequency`] for `nominal_hz` outside `(0, fs/2)`,
/// [`ReduceError::InvalidConfig`] for `rel_band ∉ (0, 1)` or `oversample = 0`,
/// [`ReduceError::TooFewSamples`] for `N < 2`.
pub fn dft_peak_frequency(
    series: &Series<'_>,
    nominal_hz: f64,
    rel_band: f64,
    oversample: u32,
) -> Result<f64, ReduceError> {
    let fs = series.fs();
    validate_frequency(nominal_hz, fs)?;
    validate_band(rel_band, oversample)?;
    let n = series.len();
    if n < 2 {
        return Err(ReduceError::TooFewSamples {
            reduction: Reduction::Sine4,
            needed: 2,
            got: n,
        });
    }
    let y = series.samples();
    let ybar = y.iter().sum::<f64>() / n as f64;
    let df = fs / (n as f64 * f64::from(oversample));
    let nyq = fs / 2.0;
    let lo = (nominal_hz * (1.0 - rel_band)).max(nominal_hz.min(df));
    let hi = (nominal_hz * (1.0 + rel_band)).min((nyq - df).max(nominal_hz));
    let g = (((hi - lo) / df).ceil() as usize).max(2) + 1;
    let step = (hi - lo) / (g - 1) as f64;
    let freq = |k: usize| lo + step * k as f64;
    let omegas = |ks: [usize; 4]| ks.map(|k| TAU * freq(k.min(g - 1)) / fs);
    let mut best = (0usize, f64::NEG_INFINITY);
    for k0 in (0..g).step_by(4) {
        let p = periodogram4(y, series.grid(), ybar, omegas([k0, k0 + 1, k0 + 2, k0 + 3]));
        for (j, &pj) in p.iter().enumerate() {
            if k0 + j < g && pj > best.1 {
                best = (k0 + j, pj);
            }
        }
    }
    let (k, p0) = best;
    let mut f = freq(k);
    if k > 0 && k + 1 < g {
        let [pm, pp, _, _] = periodogram4(y, series.grid(), ybar, omegas([k - 1, k + 1, k, k]));
        let den = pm - 2.0 * p0 + pp;
        if den < 0.0 {
            f += (0.5 * (pm - pp) / den).clamp(-0.5, 0.5) * step;
        }
    }
    Ok(f)
}

/// `|Σₙ (yₙ − ȳ) e^{−iωₖ n}|²` for four frequencies in one pass (four independent phasor
/// recurrences, resynchronised every 32 samples, so the latency chains overlap); at recorded
/// instants `n` is the sample's position `uₙ` and every phasor is an exact `sin_cos`.
fn periodogram4(y: &[f64], grid: Grid<'_>, ybar: f64, omega: [f64; 4]) -> [f64; 4] {
    const RESYNC: usize = 32;
    if let Grid::At { .. } = grid {
        let (mut sc, mut ss) = ([0.0; 4], [0.0; 4]);
        for (n, &v) in y.iter().enumerate() {
            let u = grid.position(n);
            for k in 0..4 {
                let (s, c) = (omega[k] * u).sin_cos();
                sc[k] += (v - ybar) * c;
                ss[k] += (v - ybar) * s;
            }
        }
        return [0, 1, 2, 3].map(|k| sc[k] * sc[k] + ss[k] * ss[k]);
    }
    let step = omega.map(f64::sin_cos);
    let mut sc = [0.0; 4];
    let mut ss = [0.0; 4];
    let mut start = 0;
    while start < y.len() {
        let mut ph = omega.map(|w| (w * start as f64).sin_cos());
        let end = (start + RESYNC).min(y.len());
        for &v in &y[start..end] {
            let d = v - ybar;
            for k in 0..4 {
                let (s, c) = ph[k];
                sc[k] += d * c;
                ss[k] += d * s;
                let (sd, cd) = step[k];
                ph[k] = (s * cd + c * sd, c * cd - s * sd);
            }
        }
        start = end;
    }
    [0, 1, 2, 3].map(|k| sc[k] * sc[k] + ss[k] * ss[k])
}
