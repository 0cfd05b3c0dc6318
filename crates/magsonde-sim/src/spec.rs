//! Configuration: the sensor ([`SensorModel`]), one record ([`RecordSpec`]) and a
//! sweep over angles ([`ExperimentSpec`]).
//!
//! # Timeline of a record
//!
//! ```text
//!   |<-- settling (s) -->|<-- warm-up (samples) -->|<-------- kept samples -------->|
//!   t < 0 (simulated, discarded)                    t = 0                     t = (n−1)/fs
//! ```
//!
//! Time `t` is measured from the first kept sample. Discarded samples are
//! simulated exactly like kept ones (filter, noise before the filter), so
//! transients decay before `t = 0`. Sample `n` is at `t_n = n/fs`; with
//! oversampling factor `k` the filter runs at `k·fs` on the internal steps
//! `t_n − (k−1−j)/(k fs)`, `j = 0..k−1`, and the output is the internal output
//! at `t_n`.
//!
//! Roll angle: `θs(t) = φ0 + 2π (f t + ½ ḟ t²)` (`f` spin rate in Hz at `t = 0`,
//! `ḟ` its rate of change in Hz/s, `φ0` the roll phase at `t = 0`).

use serde::Serialize;

use crate::adc::Adc;
use crate::error::{SimError, SimWarning, finite, non_negative, positive};
use crate::filter::{Bandwidth, Discretization, InitialState};
use crate::geometry::{Geometry, cos_sin_deg};
use crate::noise::Noise;
use crate::transfer::Transfer;

/// Everything about one sensor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorModel {
    /// Mounting (nominal and true angle, tilt, phase offset).
    pub geometry: Geometry,
    /// Bias, scale factors, drift.
    pub transfer: Transfer,
    /// Analog roll-off.
    pub bandwidth: Bandwidth,
    /// How the roll-off is discretized.
    pub discretization: Discretization,
    /// White noise and bias random walk.
    pub noise: Noise,
    /// Converter; `None` = no quantization.
    pub adc: Option<Adc>,
}

impl SensorModel {
    /// An ideal sensor: infinite bandwidth, no noise, no ADC.
    pub fn ideal(geometry: Geometry, transfer: Transfer) -> Self {
        Self {
            geometry,
            transfer,
            bandwidth: Bandwidth::None,
            discretization: Discretization::Exact,
            noise: Noise::none(),
            adc: None,
        }
    }

    /// Sets the bandwidth and its discretization.
    pub fn with_bandwidth(mut self, bandwidth: Bandwidth, discretization: Discretization) -> Self {
        self.bandwidth = bandwidth;
        self.discretization = discretization;
        self
    }

    /// Sets the noise.
    pub fn with_noise(mut self, noise: Noise) -> Self {
        self.noise = noise;
        self
    }

    /// Sets the ADC.
    pub fn with_adc(mut self, adc: Option<Adc>) -> Self {
        self.adc = adc;
        self
    }

    /// Noise-free DC level of the transfer output (no drift, no random walk):
    ///
    /// ```text
    /// b + Sf_axial · |M| · u_z · cos θm,   u_z = cos δ cos θ2  (= cos θ2 without tilt)
    /// ```
    pub fn ideal_dc_level(&self, field_magnitude: f64, angle_deg: f64) -> f64 {
        let u = self.geometry.sensor_unit_vector();
        let (cm, _) = cos_sin_deg(angle_deg);
        self.transfer.bias() + self.transfer.sf_axial() * field_magnitude * u[2] * cm
    }

    /// Noise-free amplitude of the spin sinusoid (non-negative; what
    /// peak-to-peak/2 estimates for an unfiltered record):
    ///
    /// ```text
    /// |Sf_trans| · |M| · ρ · |sin θm|,   ρ = sqrt(cos²δ sin²θ2 + sin²δ)  (= sin θ2 without tilt)
    /// ```
    pub fn ideal_amplitude(&self, field_magnitude: f64, angle_deg: f64) -> f64 {
        let (_, sm) = cos_sin_deg(angle_deg);
        (self.transfer.sf_transverse() * field_magnitude * self.geometry.transverse_gain() * sm)
            .abs()
    }
}

/// Record length after the warm-up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum RecordLength {
    /// Spin cycles at the initial spin rate (fractional allowed):
    /// `n = round(cycles · fs / f)`, at least 1.
    Cycles(f64),
    /// Number of samples (≥ 1).
    Samples(usize),
}

/// Roll phase `φ0` at the first kept sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum RollPhase {
    /// Fixed phase in radians.
    FixedRad(f64),
    /// Uniform on `[0, 2π)`, drawn per record from the record's RNG (the first
    /// draw of the record).
    Random,
}

/// One record's experiment conditions (everything except the angle θm).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordSpec {
    field_magnitude: f64,
    spin_hz: f64,
    spin_rate_change_hz_per_s: f64,
    roll_phase: RollPhase,
    fs_hz: f64,
    oversampling: u32,
    length: RecordLength,
    warmup_samples: usize,
    settling_s: f64,
    initial_state: InitialState,
    jitter_s: f64,
}

/// Largest oversampling factor accepted.
pub const MAX_OVERSAMPLING: u32 = 4096;
/// Largest total number of internal steps per record (pre-roll + kept) × k.
pub const MAX_INTERNAL_STEPS: u64 = 1 << 36;

impl RecordSpec {
    /// `field_magnitude ≥ 0` (field units), `spin_hz > 0`, `fs_hz > 0`, and the
    /// kept length. Defaults: roll phase 0, no spin-rate change, `k = 1`, no
    /// warm-up, no settling, steady-state start, no jitter.
    pub fn new(
        field_magnitude: f64,
        spin_hz: f64,
        fs_hz: f64,
        length: RecordLength,
    ) -> Result<Self, SimError> {
        let s = Self {
            field_magnitude: non_negative("field_magnitude", field_magnitude)?,
            spin_hz: positive("spin_hz", spin_hz)?,
            spin_rate_change_hz_per_s: 0.0,
            roll_phase: RollPhase::FixedRad(0.0),
            fs_hz: positive("fs_hz", fs_hz)?,
            oversampling: 1,
            length,
            warmup_samples: 0,
            settling_s: 0.0,
            initial_state: InitialState::SteadyState,
            jitter_s: 0.0,
        };
        s.check_length()?;
        Ok(s)
    }

    fn check_length(&self) -> Result<(), SimError> {
        match self.length {
            RecordLength::Cycles(c) => {
                positive("record_cycles", c)?;
                let n = (c * self.fs_hz / self.spin_hz).round();
                if n < 1.0 {
                    return Err(SimError::OutOfRange {
                        param: "record_cycles",
                        value: c,
                        expected: "at least one sample: cycles·fs/f ≥ 0.5",
                    });
                }
            }
            RecordLength::Samples(n) => {
                if n == 0 {
                    return Err(SimError::IntegerOutOfRange {
                        param: "record_samples",
                        value: 0,
                        expected: ">= 1",
                    });
                }
            }
        }
        let total = (self.kept_samples() as u64)
            .saturating_add(self.discarded_samples() as u64)
            .saturating_mul(u64::from(self.oversampling));
        if total > MAX_INTERNAL_STEPS {
            return Err(SimError::IntegerOutOfRange {
                param: "record_length",
                value: total,
                expected: "(warm-up + settling + kept samples) × oversampling ≤ 2^36",
            });
        }
        Ok(())
    }

    /// Sets the spin rate f at t = 0 (Hz, > 0); a length given in cycles
    /// follows (`n = round(cycles · fs / f)`).
    pub fn with_spin_hz(mut self, spin_hz: f64) -> Result<Self, SimError> {
        self.spin_hz = positive("spin_hz", spin_hz)?;
        self.check_length()?;
        Ok(self)
    }

    /// Sets the spin-rate change ḟ (Hz/s, any finite value).
    pub fn with_spin_rate_change(mut self, hz_per_s: f64) -> Result<Self, SimError> {
        self.spin_rate_change_hz_per_s = finite("spin_rate_change_hz_per_s", hz_per_s)?;
        Ok(self)
    }

    /// Sets the roll phase (fixed value must be finite).
    pub fn with_roll_phase(mut self, phase: RollPhase) -> Result<Self, SimError> {
        if let RollPhase::FixedRad(p) = phase {
            finite("roll_phase_rad", p)?;
        }
        self.roll_phase = phase;
        Ok(self)
    }

    /// Sets the oversampling factor `k` (`1..=4096`).
    pub fn with_oversampling(mut self, k: u32) -> Result<Self, SimError> {
        if !(1..=MAX_OVERSAMPLING).contains(&k) {
            return Err(SimError::IntegerOutOfRange {
                param: "oversampling",
                value: u64::from(k),
                expected: "1..=4096",
            });
        }
        self.oversampling = k;
        self.check_length()?;
        Ok(self)
    }

    /// Sets the number of discarded warm-up samples.
    pub fn with_warmup_samples(mut self, n: usize) -> Result<Self, SimError> {
        self.warmup_samples = n;
        self.check_length()?;
        Ok(self)
    }

    /// Sets a discarded settling time (s, ≥ 0), simulated before the warm-up;
    /// rounded up to whole samples.
    pub fn with_settling_s(mut self, s: f64) -> Result<Self, SimError> {
        self.settling_s = non_negative("settling_s", s)?;
        self.check_length()?;
        Ok(self)
    }

    /// Sets the filter's initial state at the start of the simulation.
    pub fn with_initial_state(mut self, init: InitialState) -> Self {
        self.initial_state = init;
        self
    }

    /// Sets the clock jitter σ_t (s, ≥ 0) — see [`crate::sim`] for the model.
    pub fn with_jitter_s(mut self, sigma_t: f64) -> Result<Self, SimError> {
        self.jitter_s = non_negative("jitter_s", sigma_t)?;
        Ok(self)
    }

    /// Field magnitude |M|.
    pub fn field_magnitude(&self) -> f64 {
        self.field_magnitude
    }
    /// Spin rate f at t = 0 (Hz).
    pub fn spin_hz(&self) -> f64 {
        self.spin_hz
    }
    /// Spin-rate change ḟ (Hz/s).
    pub fn spin_rate_change_hz_per_s(&self) -> f64 {
        self.spin_rate_change_hz_per_s
    }
    /// Roll phase.
    pub fn roll_phase(&self) -> RollPhase {
        self.roll_phase
    }
    /// Sample rate fs (Hz).
    pub fn fs_hz(&self) -> f64 {
        self.fs_hz
    }
    /// Oversampling factor k.
    pub fn oversampling(&self) -> u32 {
        self.oversampling
    }
    /// Internal rate k·fs (Hz).
    pub fn fs_internal_hz(&self) -> f64 {
        self.fs_hz * f64::from(self.oversampling)
    }
    /// Kept length as configured.
    pub fn length(&self) -> RecordLength {
        self.length
    }
    /// Warm-up samples.
    pub fn warmup_samples(&self) -> usize {
        self.warmup_samples
    }
    /// Settling time (s).
    pub fn settling_s(&self) -> f64 {
        self.settling_s
    }
    /// Initial filter state.
    pub fn initial_state(&self) -> InitialState {
        self.initial_state
    }
    /// Jitter σ_t (s).
    pub fn jitter_s(&self) -> f64 {
        self.jitter_s
    }

    /// Number of kept samples.
    pub fn kept_samples(&self) -> usize {
        match self.length {
            RecordLength::Samples(n) => n,
            RecordLength::Cycles(c) => ((c * self.fs_hz / self.spin_hz).round().max(1.0)) as usize,
        }
    }

    /// Number of discarded samples: `ceil(settling·fs) + warm-up`.
    pub fn discarded_samples(&self) -> usize {
        let settle = (self.settling_s * self.fs_hz).ceil();
        let settle = if settle.is_finite() {
            settle as usize
        } else {
            usize::MAX / 4
        };
        settle.saturating_add(self.warmup_samples)
    }

    /// Warnings: `fs < 2·f_max` (f_max = largest spin rate over the simulated
    /// span) and a spin rate that crosses zero.
    pub fn warnings(&self) -> Vec<SimWarning> {
        let mut w = Vec::new();
        let t0 = -(self.discarded_samples() as f64) / self.fs_hz;
        let t1 = (self.kept_samples().saturating_sub(1)) as f64 / self.fs_hz;
        let fd = self.spin_rate_change_hz_per_s;
        let f0 = self.spin_hz + fd * t0;
        let f1 = self.spin_hz + fd * t1;
        let fmax = f0.abs().max(f1.abs());
        if self.fs_hz < 2.0 * fmax {
            w.push(SimWarning::BelowNyquist {
                fs_hz: self.fs_hz,
                spin_hz: fmax,
            });
        }
        if fd != 0.0 {
            let tz = -self.spin_hz / fd;
            if tz > t0 && tz < t1 {
                w.push(SimWarning::SpinReverses { time_s: tz });
            }
        }
        w
    }
}

/// A record spec plus the list of angles θm (degrees) of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExperimentSpec {
    record: RecordSpec,
    angles_deg: Vec<f64>,
}

impl ExperimentSpec {
    /// Requires a non-empty list of finite angles (degrees, any real value).
    pub fn new(record: RecordSpec, angles_deg: Vec<f64>) -> Result<Self, SimError> {
        if angles_deg.is_empty() {
            return Err(SimError::Empty {
                param: "angles_deg",
            });
        }
        for &a in &angles_deg {
            finite("angles_deg", a)?;
        }
        Ok(Self { record, angles_deg })
    }

    /// The record spec.
    pub fn record(&self) -> &RecordSpec {
        &self.record
    }

    /// The angles θm (degrees).
    pub fn angles_deg(&self) -> &[f64] {
        &self.angles_deg
    }

    /// Warnings of the record spec.
    pub fn warnings(&self) -> Vec<SimWarning> {
        self.record.warnings()
    }
}
