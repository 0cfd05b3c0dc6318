//! Stage one of scenario parsing: serde structs that mirror the file.
//!
//! Every table denies unknown keys, so a misspelt key is an error that names
//! the key and lists the expected ones. Optional keys are `Option`s here; the
//! validated [`Scenario`](super::Scenario) fills in the defaults, and
//! [`Scenario::resolved`](super::Scenario::resolved) writes them back out so
//! that a run can be repeated exactly.

use serde::{Deserialize, Serialize};

/// The whole scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// Short name of the scenario, used in titles and output folders.
    pub name: Option<String>,
    /// Free text.
    pub description: Option<String>,
    /// The sensor table.
    pub sensor: RawSensor,
    /// The experiment table.
    pub experiment: RawExperiment,
    /// The Monte Carlo table.
    pub monte_carlo: Option<RawMonteCarlo>,
    /// The analysis table: the estimators run on every simulated experiment.
    pub analysis: Option<RawAnalysis>,
    /// The sweep table (see [`crate::sweep`]).
    pub sweep: Option<crate::sweep::RawSweep>,
}

/// `[sensor]`: everything the simulator takes about the magnetometer.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawSensor {
    /// Bias b (output units, e.g. bits).
    pub bias: f64,
    /// Common scale factor Sf (output units per field unit); Eq 3/4.
    pub scale_factor: Option<f64>,
    /// Axial scale factor Sf₁ of Eq 5 (defaults to `scale_factor`).
    pub scale_factor_axial: Option<f64>,
    /// Transverse scale factor Sf₂ of Eq 5 (defaults to `scale_factor`).
    pub scale_factor_transverse: Option<f64>,
    /// Nominal mount angle θ₂ from the spin axis (degrees).
    pub mount_deg: f64,
    /// True mount angle (degrees); defaults to `mount_deg`.
    pub true_mount_deg: Option<f64>,
    /// Out-of-plane tilt of the sensor axis (degrees); default 0.
    pub tilt_deg: Option<f64>,
    /// Phase offset of the sensor in the roll plane (degrees); default 0.
    pub roll_offset_deg: Option<f64>,
    /// Linear bias drift (output units per second); default 0.
    pub bias_drift_per_s: Option<f64>,
    /// `[sensor.bandwidth]`; default: no roll-off.
    pub bandwidth: Option<RawBandwidth>,
    /// `[sensor.noise]`; default: no noise.
    pub noise: Option<RawNoise>,
    /// `[sensor.adc]`; default: no quantization.
    pub adc: Option<RawAdc>,
}

/// Filter model names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RawFilterModel {
    /// No roll-off.
    #[default]
    None,
    /// First-order low-pass at `cutoff_hz`.
    FirstOrder,
    /// Second-order low-pass at `cutoff_hz` with `damping`.
    SecondOrder,
    /// Butterworth low-pass of `order` 1–8 at `cutoff_hz`.
    Butterworth,
}

/// Filter discretization names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RawDiscretization {
    /// Zero-order-hold (step-invariant) state-space discretization.
    #[default]
    Exact,
    /// Bilinear transform prewarped at the cutoff.
    Bilinear,
    /// First order only: `y[n] = a·y[n−1] + (1−a)·x[n]`, `a = exp(−2π fc/fs)`.
    Matched,
    /// The analog filter's exact output at the sampling instants (constant spin rate,
    /// no random walk, no noise before the filter).
    Analog,
}

/// Filter initial state names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RawInitial {
    /// The state a constant input at the record's DC level gives.
    #[default]
    SteadyState,
    /// All states zero.
    Rest,
}

/// `[sensor.bandwidth]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawBandwidth {
    /// Filter model.
    pub model: RawFilterModel,
    /// Cutoff frequency fc (Hz).
    pub cutoff_hz: Option<f64>,
    /// Damping ratio ζ (second order only).
    pub damping: Option<f64>,
    /// Butterworth order 1–8.
    pub order: Option<u32>,
    /// Discretization; default `exact`.
    pub discretization: Option<RawDiscretization>,
    /// Internal oversampling factor k ≥ 1; default 1.
    pub oversample: Option<u32>,
    /// Initial state; default `steady_state`.
    pub initial: Option<RawInitial>,
    /// Settling time simulated and discarded before the warm-up (s); default 0.
    pub settle_s: Option<f64>,
}

/// Where the white noise is added.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RawNoisePlacement {
    /// Added to the filter input (filtered with the signal).
    BeforeFilter,
    /// Added to the filter output.
    #[default]
    AfterFilter,
}

/// `[sensor.noise]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawNoise {
    /// White noise standard deviation per sample (output units).
    pub sigma: Option<f64>,
    /// White noise density N (output units/√Hz, one-sided: σ = N·√(fs/2)).
    pub density: Option<f64>,
    /// Where the noise is added; default `after_filter`.
    pub placement: Option<RawNoisePlacement>,
    /// Bias random walk coefficient q (output units/√s); default 0.
    pub bias_random_walk: Option<f64>,
}

/// ADC rounding names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RawRounding {
    /// Round to the nearest level, ties away from zero.
    #[default]
    Nearest,
    /// Round to the nearest level, ties to even.
    NearestEven,
    /// Round down.
    Floor,
    /// Truncate toward zero.
    TowardZero,
}

/// `[sensor.adc]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawAdc {
    /// LSB size (output units). Give either `lsb` or `bits` (with the range).
    pub lsb: Option<f64>,
    /// Number of bits, 1–32.
    pub bits: Option<u32>,
    /// Lower end of the range (output units). With `bits`: default 0.
    pub min: Option<f64>,
    /// Upper end of the range (output units). With `bits`, required:
    /// LSB = (max − min)/2^bits. With `lsb`, optional: saturation at [min, max].
    pub max: Option<f64>,
    /// Offset added before quantization (output units); default 0.
    pub offset: Option<f64>,
    /// Rounding mode; default `nearest`.
    pub rounding: Option<RawRounding>,
}

/// The angles of an experiment: a list or a generator.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum RawAngles {
    /// An explicit list of angles θm (degrees).
    List(Vec<f64>),
    /// A generator table.
    Generator(RawAngleGenerator),
}

/// An angle generator: `{ evenly = N, from = A, to = B }` or `{ set = "NAME" }`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawAngleGenerator {
    /// Number of evenly spaced angles.
    pub evenly: Option<u32>,
    /// First angle (degrees); default 0.
    pub from: Option<f64>,
    /// Last angle (degrees, inclusive); default 180.
    pub to: Option<f64>,
    /// A named angle set, e.g. `arl-mr-524-table-2`.
    pub set: Option<String>,
}

/// Roll phase at t = 0: a number of degrees or `"random"`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum RawRollPhase {
    /// A fixed phase φ₀ (degrees).
    Fixed(f64),
    /// `"random"`: uniform in [0, 360) per record.
    Named(String),
}

/// `[experiment]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawExperiment {
    /// Field magnitude |M| (field units).
    pub field: f64,
    /// Angles θm: a list of degrees or a generator table.
    pub angles_deg: Option<RawAngles>,
    /// Spin frequency f_spin (Hz).
    pub spin_hz: f64,
    /// Linear change of spin rate (Hz/s); default 0.
    pub spin_rate_change_hz_per_s: Option<f64>,
    /// Sample rate fs (Hz).
    pub sample_rate_hz: f64,
    /// Record length in spin cycles (fractional allowed).
    pub cycles: Option<f64>,
    /// Record length in samples.
    pub samples: Option<u64>,
    /// Warm-up samples simulated and discarded before the record; default 0.
    pub warmup_samples: Option<u64>,
    /// Records per angle; default 1.
    pub records_per_angle: Option<u32>,
    /// Roll phase at the start of each record; default 0.
    pub roll_phase_deg: Option<RawRollPhase>,
    /// Sample clock jitter, standard deviation (s); default 0.
    pub jitter_s: Option<f64>,
    /// Spin-axis alignment error (degrees) left by the transit procedure:
    /// records are simulated at θm + offset, calibrated at θm; default 0.
    pub angle_offset_deg: Option<f64>,
}

/// `[monte_carlo]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawMonteCarlo {
    /// Number of trials (with `adaptive`: ignored, the stopping rule decides).
    pub trials: Option<u64>,
    /// Master seed.
    pub seed: Option<u64>,
    /// Write one row per trial, estimator and quantity (`trials.csv`); default false.
    pub per_trial_output: Option<bool>,
    /// `[monte_carlo.adaptive]`: JCGM 101 §7.9 adaptive stopping instead of a
    /// fixed number of trials.
    pub adaptive: Option<RawAdaptive>,
}

/// `[monte_carlo.adaptive]`: give `significant_digits` or `tolerance`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawAdaptive {
    /// Number of significant digits n_dig of the standard uncertainty (1–15).
    pub significant_digits: Option<u32>,
    /// Absolute numerical tolerance δ (units of each quantity), > 0.
    pub tolerance: Option<f64>,
    /// Trials per block M (≥ 2); default 10 000.
    pub block_size: Option<u64>,
    /// Upper limit on the trials per sweep point; default 10⁷.
    pub max_trials: Option<u64>,
    /// Quantities to monitor, as `estimator.quantity`; default every quantity.
    pub quantities: Option<Vec<String>>,
}

/// `[analysis]`: a list of estimators.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawAnalysis {
    /// `[[analysis.estimator]]` entries; default one estimator, the report's.
    pub estimator: Option<Vec<RawEstimator>>,
}

/// Which calibration model an estimator uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RawSensorKind {
    /// Eq 3: sensor orthogonal to the spin axis.
    Orthogonal,
    /// Eq 4/5: sensor inclined at `mount_deg`.
    Inclined,
}

/// One `[[analysis.estimator]]`: a reduction pair, a calibration model and an
/// outlier policy.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawEstimator {
    /// Unique name; default `report` for the first estimator, `estimator<i>` otherwise.
    pub name: Option<String>,
    /// Calibration model; default from `sensor.mount_deg` (90° → orthogonal).
    pub sensor: Option<RawSensorKind>,
    /// Mount angle θ₂ the calibration assumes (degrees); default `sensor.mount_deg`.
    pub mount_deg: Option<f64>,
    /// Level reduction: `mean`, `midrange`, `sine3`, `sine4`; default `mean`.
    pub level: Option<String>,
    /// Amplitude reduction: `p2p`, `rms`, `sine3`, `sine4`; default `p2p`.
    pub amplitude: Option<String>,
    /// Outlier policy of both lines (`none`, `manual:3,5`, `bonferroni[:a]`,
    /// `huber[:c]`, `tukey[:c]`); default `none`.
    pub outliers: Option<String>,
    /// Confidence level of the intervals, in (0, 1); default 0.95.
    pub conf_level: Option<f64>,
    /// Also report the Eq 4 common-Sf fit and the joint (b, Sf, θ₂) fit; default false.
    pub joint: Option<bool>,
}
