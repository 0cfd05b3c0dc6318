//! The phase lag of a record's output behind a roll reference.
//!
//! A roll reference (a spin-table encoder) gives the body roll angle `θs(tₙ)` at each sample.
//! The sensor output is `yₙ = C + A sin(θs(tₙ) − δ) + noise`, where `δ` is the lag of the
//! sensor (a low-pass of cutoff fc lags by `atan(f/fc)`), plus any constant encoder offset.
//! The lag is measured as the difference of two phases at the spin rate `f`:
//!
//! ```text
//! output:     yₙ ≈ C + A sin(2πf tₙ + ψ_out)          (IEEE 1057 three-parameter fit at f)
//! reference:  ψ_ref = arg Σₙ exp(i(θs(tₙ) − 2πf tₙ))  (circular mean of θs − 2πf t)
//! lag:        δ = wrap(ψ_ref − ψ_out) ∈ (−π, π]
//! se(δ)² = se(ψ_out)² + se(ψ_ref)²,   se(ψ_ref) = √(−2 ln ρ̄) / √N,   ρ̄ = |mean exp(i(θs − 2πf t))|
//! ```
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | tₙ | sample times `t₀ + n/fs` of the [`Series`] | s |
//! | θs | roll angle of the reference at each sample | rad |
//! | f | spin rate | Hz |
//! | ψ_out, ψ_ref | phases of output and reference (sine convention) | rad |
//! | δ | lag of the output behind the reference | rad |
//!
//! `se(ψ_out)` is the sine fit's delta-method phase error ([`SineFit::se_phase`]); the
//! reference term is the circular standard deviation of the reference's departure from a
//! constant spin rate (0 for an ideal encoder), divided by √N. A negative `sin θm` or a
//! reversed sensor polarity adds π to δ: callers correct for the first, a free encoder
//! offset absorbs the second.
//!
//! # References
//! - IEEE Std 1057-2017 §4.1.4.1 (three-parameter sine fit).
//! - ISO 16063-11:1999 (phase shift of a transducer against a reference, per frequency).
//! - K. V. Mardia, P. E. Jupp, *Directional Statistics* (2000), §2.3 (circular mean and
//!   standard deviation).

use super::{ReduceError, Series, SineFit, sine_fit_3};
use serde::Serialize;
use std::f64::consts::{PI, TAU};

/// Why [`phase_lag`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhaseError {
    /// The sine fit of the output failed.
    #[error("sine fit of the output: {0}")]
    Fit(#[from] ReduceError),
    /// The reference has another length than the output.
    #[error(
        "roll reference has {got} samples, the output {expected}; expected one roll angle per sample"
    )]
    LengthMismatch {
        /// Output samples.
        expected: usize,
        /// Reference samples.
        got: usize,
    },
    /// A roll angle is NaN or infinite.
    #[error("roll angle {index} is not finite ({value})")]
    NonFinite {
        /// 0-based sample.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The output has no sinusoid at the spin rate: its phase is undefined.
    #[error("the output has no spin-frequency component (amplitude 0): the phase lag is undefined")]
    NoAmplitude,
}

/// The lag of one record's output behind its roll reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseLag {
    /// δ = ψ_ref − ψ_out, wrapped to (−π, π] (radians).
    pub lag_rad: f64,
    /// Standard error of δ (radians).
    pub se_rad: f64,
    /// ψ_out, the output's phase (sine convention, radians).
    pub output_phase_rad: f64,
    /// ψ_ref, the reference's phase (radians).
    pub reference_phase_rad: f64,
    /// se(ψ_ref) (radians; 0 for an ideal constant-rate reference).
    pub reference_se_rad: f64,
    /// The output's three-parameter sine fit.
    pub fit: SineFit,
}

fn wrap(x: f64) -> f64 {
    let w = x - TAU * (x / TAU).round();
    if w <= -PI { w + TAU } else { w }
}

/// The lag of the output sinusoid behind the roll reference (module docs).
///
/// # Errors
/// [`PhaseError`] for a reference of the wrong length or with non-finite angles, a failed
/// sine fit (frequency outside `(0, fs/2)`, fewer than 4 samples, rank deficiency) and an
/// output without a spin-frequency component.
pub fn phase_lag(
    output: &Series<'_>,
    roll_rad: &[f64],
    spin_hz: f64,
) -> Result<PhaseLag, PhaseError> {
    phase_lag_of_fit(output, roll_rad, spin_hz, None)
}

/// [`phase_lag`] with the output's three-parameter fit at `spin_hz` already made
/// (`fit`: [`sine_fit_3`] of `output` at `spin_hz`, as a `sine3` reduction makes it; `None`:
/// fitted here). The same fit gives the same lag, bit for bit.
///
/// # Errors
/// As [`phase_lag`].
pub fn phase_lag_of_fit(
    output: &Series<'_>,
    roll_rad: &[f64],
    spin_hz: f64,
    fit: Option<&SineFit>,
) -> Result<PhaseLag, PhaseError> {
    if roll_rad.len() != output.len() {
        return Err(PhaseError::LengthMismatch {
            expected: output.len(),
            got: roll_rad.len(),
        });
    }
    if let Some((index, &value)) = roll_rad.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(PhaseError::NonFinite { index, value });
    }
    let fit = match fit {
        Some(f) => f.clone(),
        None => sine_fit_3(output, spin_hz)?,
    };
    // An amplitude at rounding level (relative to the offset and the noise) has no phase.
    let floor = 1e-10 * fit.offset.abs().max(fit.sigma_hat);
    let se_out = match fit.se_phase {
        Some(s) if fit.amplitude > floor && s.is_finite() => s,
        _ => return Err(PhaseError::NoAmplitude),
    };
    let n = roll_rad.len();
    let (mut sc, mut ss) = (0.0, 0.0);
    for (k, th) in roll_rad.iter().enumerate() {
        let d = th - TAU * spin_hz * output.time(k);
        let (s, c) = d.sin_cos();
        sc += c;
        ss += s;
    }
    let psi_ref = ss.atan2(sc);
    let rho = (sc.hypot(ss) / n as f64).min(1.0);
    // `f64::max` may return either zero for (-0.0, 0.0), and a debug and a
    // release build chose differently (-0.0 vs 0.0 in the JSON): test the sign.
    let se_ref = if rho > 0.0 {
        let v = -2.0 * rho.ln();
        if v > 0.0 {
            v.sqrt() / (n as f64).sqrt()
        } else {
            0.0
        }
    } else {
        PI
    };
    let psi_out = fit.phase_sin_rad();
    Ok(PhaseLag {
        lag_rad: wrap(psi_ref - psi_out),
        se_rad: se_out.hypot(se_ref),
        output_phase_rad: psi_out,
        reference_phase_rad: psi_ref,
        reference_se_rad: se_ref,
        fit,
    })
}
