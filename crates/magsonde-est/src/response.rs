//! Sensor response formulas, one home each: the low-pass gains and phase
//! lags, and the ratio R = Sf_amp/|Sf_avg| a mount-angle error produces.
//!
//! ```text
//! first order:   |H(f)| = 1/√(1 + x²),                   φ(f) = atan(x),          x = f/fc
//! second order:  |H(f)| = 1/√((1 − x²)² + (2ζx)²),       φ(f) = atan2(2ζx, 1 − x²)
//! mount error:   R = tan θ₂′ / tan θ₂
//! ```
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | f | spin frequency | Hz |
//! | fc | −3 dB cutoff (first order) or natural frequency (second order) | Hz |
//! | ζ | damping ratio (1/√2: Butterworth) | |
//! | φ | phase lag of the output sinusoid behind the input | rad |
//! | θ₂, θ₂′ | nominal and true mount angle of the sensor from the spin axis | deg |
//!
//! The mount-error ratio: a calibration that assumes θ₂ when the sensor is at
//! θ₂′ finds `Sf_avg = Sf cos θ₂′/cos θ₂` and `Sf_amp = Sf sin θ₂′/sin θ₂`.
//!
//! ```
//! use magsonde_est::response::{first_order_gain, first_order_gain_at, mount_ratio};
//! assert!((first_order_gain(1.0) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
//! assert_eq!(first_order_gain_at(16.0, 16.0), first_order_gain(1.0));
//! assert!((mount_ratio(45.0, 45.0) - 1.0).abs() < 1e-15);
//! ```
//!
//! # References
//! - A. V. Oppenheim, A. S. Willsky, *Signals and Systems* (2nd ed.), §6.5.
//! - A. A. Thompson (2002), ARL-MR-524, Eq 2–5.

/// First-order low-pass gain `|H| = 1/√(1 + x²)`, `x = f/fc`.
pub fn first_order_gain(x: f64) -> f64 {
    1.0 / (1.0 + x * x).sqrt()
}

/// First-order low-pass gain at `f_hz` for the cutoff `fc_hz`:
/// [`first_order_gain`] of `f/fc`.
pub fn first_order_gain_at(f_hz: f64, fc_hz: f64) -> f64 {
    first_order_gain(f_hz / fc_hz)
}

/// Second-order low-pass gain `1/√((1 − x²)² + (2ζx)²)`, `x = f/fc`.
pub fn second_order_gain(x: f64, damping: f64) -> f64 {
    let u = x * x;
    1.0 / ((1.0 - u) * (1.0 - u) + 4.0 * damping * damping * u).sqrt()
}

/// Phase lag of a first-order low-pass at `f`: `atan(f/fc)` (radians). A sine
/// fit of the sensor output lags the true field direction by this angle,
/// which a frequency experiment can measure independently of the amplitude.
pub fn first_order_phase_lag_rad(f_hz: f64, fc_hz: f64) -> f64 {
    (f_hz / fc_hz).atan()
}

/// Phase lag of the second-order low-pass: `atan2(2ζx, 1 − x²)`, `x = f/fc`
/// (radians).
pub fn second_order_phase_lag_rad(f_hz: f64, fc_hz: f64, damping: f64) -> f64 {
    let x = f_hz / fc_hz;
    (2.0 * damping * x).atan2(1.0 - x * x)
}

/// Ratio produced by a true mount angle θ₂′ when the calibration assumes θ₂:
/// `R = tan θ₂′/tan θ₂` (angles in degrees).
pub fn mount_ratio(true_deg: f64, nominal_deg: f64) -> f64 {
    true_deg.to_radians().tan() / nominal_deg.to_radians().tan()
}
