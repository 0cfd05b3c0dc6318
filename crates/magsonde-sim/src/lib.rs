//! # magsonde-sim — MAGSONDE magnetometer signal simulator
//!
//! Generates the sampled output of one single-axis magnetometer fixed on a body
//! spinning about an axis at angle `θm` to a uniform magnetic field, as in the
//! MAGSONDE calibration of ARL-MR-524. One *record* is one run at a fixed `θm`.
//!
//! ## The chain
//!
//! | stage | module | model |
//! |---|---|---|
//! | 1 geometry | [`geometry`] | `axial = |M| u_z cos θm`, `transverse = |M| sin θm (u_x sin θs + u_y cos θs)`, `θs = φ0 + 2π(f t + ½ḟ t²)` |
//! | 2 transfer | [`transfer`] | `x = b + β t + Sf_axial·axial + Sf_trans·transverse` (Eq. 5) |
//! | 3 bandwidth | [`filter`] | none / 1st / 2nd order / Butterworth 1–8 at `k·fs`, ZOH-exact, bilinear (prewarped) or matched first order |
//! | 4 noise | [`noise`] | white Gaussian (σ or one-sided density, `σ = N sqrt(r/2)`), before or after the filter; bias random walk |
//! | 5 sampling | [`sim`], [`spec`] | `t_n = n/fs`, warm-up and settling discarded, optional clock jitter |
//! | 6 ADC | [`adc`] | LSB or bits + range, offset, 4 rounding modes, saturation with clip count |
//!
//! For the default geometry (no tilt, no phase offset) the ideal output is the
//! report's Eq. 5,
//!
//! ```text
//! x(t) = b + Sf_axial |M| cos θ2 cos θm + Sf_trans |M| sin θ2 sin θm sin θs(t)
//! ```
//!
//! with `b` the bias, `Sf` the scale factors (output units per field unit),
//! `|M|` the field magnitude, `θ2` the sensor's mount angle from the spin axis,
//! `θm` the spin-axis-to-field angle and `θs` the roll angle. Every stage output
//! is visible per sample ([`Sample`]); truth helpers give the exact noise-free DC
//! level and amplitude, and the filter's discrete and analog responses.
//!
//! The lock-step kernel that simulates several records together runs in a
//! copy compiled for AVX2 where the processor has it, chosen at run time
//! ([`cpu`], [`CpuPath`]); every path gives the same bits.
//!
//! Randomness comes only from the RNG passed in; [`RecordKey`] derives a
//! reproducible xoshiro256++ [`RecordRng`] per (seed, sweep point, trial, record).
//! See `docs/model.md` in the repository for the complete model.
//!
//! ## Example
//!
//! ```
//! use magsonde_sim::{
//!     Adc, Bandwidth, Discretization, Geometry, Noise, RecordKey, RecordLength, RecordSpec,
//!     Rounding, SensorModel, Simulator, Transfer,
//! };
//!
//! # fn main() -> Result<(), magsonde_sim::SimError> {
//! // Sensor 2 of the report: 75° from the spin axis, bias 88.77 counts, Sf 82 counts/G.
//! let sensor = SensorModel::ideal(Geometry::new(75.0)?, Transfer::new(88.77, 82.0)?)
//!     .with_bandwidth(Bandwidth::first_order(16.0)?, Discretization::Exact)
//!     .with_noise(Noise::white_sigma(0.5)?)
//!     .with_adc(Some(Adc::from_bits(8, 0.0, 256.0, Rounding::Nearest)?));
//! // |M| = 0.46 G, 10 Hz spin, 1 kHz sampling, 10 kept cycles after 500 warm-up samples.
//! let spec = RecordSpec::new(0.46, 10.0, 1000.0, RecordLength::Cycles(10.0))?
//!     .with_warmup_samples(500)?;
//! let sim = Simulator::new(sensor, spec)?;
//! assert!(sim.warnings().is_empty());
//!
//! let mut rng = RecordKey::new(42, 0, 0, 0).rng();
//! let rec = sim.simulate_record(238.8, &mut rng)?;
//! assert_eq!(rec.output.len(), 1000);
//! // Every output is an integer count inside the 8-bit range.
//! assert!(rec.output.iter().all(|&y| y.fract() == 0.0 && (0.0..256.0).contains(&y)));
//! // The record mean is close to the true DC level b + Sf|M| cos θ2 cos θm.
//! let mean = rec.output.iter().sum::<f64>() / rec.output.len() as f64;
//! assert!((mean - rec.true_dc).abs() < 0.2);
//! // The filter attenuates the 10 Hz spin sinusoid: |H| ≈ 0.848 for fc = 16 Hz.
//! assert!((rec.filtered_amplitude / rec.true_amplitude - 0.848).abs() < 1e-3);
//! # Ok(())
//! # }
//! ```
//!
//! ## References
//! - A. A. Thompson, *A Procedure for Calibrating Magnetic Sensors*, ARL-MR-524,
//!   U.S. Army Research Laboratory, January 2002 (Eqs. 1–5).
//! - T. E. Harkins, D. J. Hepner, *MAGSONDE: A Device for Making Angular
//!   Measurements on Spinning Projectiles via Magnetic Sensors*, ARL-TR-2310,
//!   U.S. Army Research Laboratory, December 2000.
//! - MathWorks, *magparams* / *imuSensor* (Navigation/Sensor Fusion Toolbox):
//!   noise-density, resolution and range conventions followed here.
//! - IEEE Std 1057 (sine fitting) concerns the estimator crate, not this one.
#![deny(missing_docs)]

pub mod adc;
pub mod cpu;
pub mod error;
pub mod filter;
pub mod geometry;
mod linalg;
pub mod noise;
mod normal_lanes;
pub mod rng;
pub mod sim;
pub mod spec;
pub mod transfer;

#[cfg(test)]
#[allow(dead_code)]
#[path = "../tests/common/tol.rs"]
mod tol;

pub use adc::{Adc, Quantized, Rounding};
pub use cpu::CpuPath;
pub use error::{SimError, SimWarning};
pub use filter::{
    Bandwidth, DiscreteFilter, Discretization, FilterRunner, FrequencyResponse, InitialState,
};
pub use geometry::{Components, Geometry};
pub use noise::{Noise, NoisePlacement, WhiteNoise, density_to_sigma};
pub use rng::{RecordKey, RecordRng, record_rng};
pub use sim::{Record, RecordSummary, Sample, SampleBlock, Simulator};
pub use spec::{ExperimentSpec, RecordLength, RecordSpec, RollPhase, SensorModel};
pub use transfer::Transfer;
