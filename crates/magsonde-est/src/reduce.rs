//! Record reductions: one number (and its standard error) per recorded spin record.
//!
//! A calibration record is a time series `yₙ`, `n = 0..N`, sampled uniformly at `fs` Hz while
//! the body spins at a (nominal) frequency `f_spin`. ARL-MR-524 §3 reduces each record to a
//! *level* ("average output over a spin cycle", regressed on `cos θm`) and an *amplitude*
//! ("peak-to-peak variation", `(max − min)/2`, regressed on `|sin θm|`). This module provides
//! those two reductions and the alternatives a calibration engineer would compare them with:
//!
//! | [`Reduction`] | CLI name | produces | formula |
//! |---|---|---|---|
//! | [`Reduction::Mean`] | `mean` | level | `Σ wₙ yₙ / Σ wₙ` over whole cycles ([`CycleWindow`]) |
//! | [`Reduction::MeanAll`] | `mean_all` | level | `Σ yₙ / N` over every sample (no whole-cycle window) |
//! | [`Reduction::Midrange`] | `midrange` | level | `(max yₙ + min yₙ)/2` |
//! | [`Reduction::PeakToPeak`] | `p2p` | amplitude | `(max yₙ − min yₙ)/2` (ARL-MR-524 §3) |
//! | [`Reduction::Rms`] | `rms` | amplitude | `√2 · √(Σ wₙ (yₙ − ȳ)² / Σ wₙ)` over whole cycles |
//! | [`Reduction::Sine3`] | `sine3` | both | IEEE 1057 three-parameter fit at `f_spin` ([`sine_fit_3`]) |
//! | [`Reduction::Sine4`] | `sine4` | both | IEEE 1057 four-parameter fit near `f_spin` ([`sine_fit_4`]) |
//!
//! [`StreamingReducer`] computes `mean` (whole-cycle windows without a fractional end), `mean_all`,
//! `midrange` and `p2p` from a record pushed in pieces, bit for bit as [`reduce_record`] does, without
//! storing it (the Monte Carlo engine feeds it the simulator's blocks).
//!
//! Midrange, peak-to-peak and `mean_all` use all samples of the record and do not need `f_spin`;
//! mean and RMS use the whole-cycle window; the sine fits use all samples.
//!
//! `mean_all` is the plain average a user gets from a record that is *not* a whole number of
//! spin cycles long. For `C + A sin(ωt + φ)` over a continuous window of `κ` cycles
//! (`T = 2πκ/ω`) its expectation is the partial-cycle integral mean
//!
//! ```text
//! ȳ = C + A · (cos φ − cos(2πκ + φ)) / (2πκ)
//! ```
//!
//! so the level is off by up to `A/(πκ)` unless `κ` is an integer; the error depends on the roll
//! phase `φ` at the first sample. This is the candidate explanation (f) of the ARL-MR-524
//! discrepancy study ("average output … over a spin cycle" with a window that is not one cycle).
//!
//! Standard errors (`ReducedValue::std_error`), all under a white-noise model:
//! - `mean_all`: `σ̂/√N`, `σ̂` from the same three-parameter fit at `f_spin` as for `mean`;
//!   `None` when that fit is unavailable (`N < 4`, or `f_spin ∉ (0, fs/2)`). It is the spread
//!   of the mean under white noise only: the partial-cycle leakage above is a bias, not in it;
//! - mean: `σ̂ √(Σ wₙ²) / Σ wₙ`, with `σ̂² = SSR/(N − 3)` from the residuals of the
//!   three-parameter sine fit at `f_spin` over the whole record (the sample variance would
//!   count the sinusoid itself as noise). Harmonics, spin-rate error and coloured noise inflate
//!   `σ̂`, so the error is conservative for them. `None` when that fit is unavailable (`N < 4`);
//! - RMS amplitude `â`: delta method on `â² = 2 s²`, `Var(s²) ≈ (2â²σ̂² + 2σ̂⁴)·Σw²/(Σw)²`,
//!   so `se(â) = σ̂ √(2 Σw²) / Σw · √(1 + σ̂²/â²)`; `None` when `â = 0` or `N < 4`. It describes
//!   the spread, not the noise bias `E[â²] ≈ A² + 2σ²`;
//! - sine fits: from the parameter covariance, see [`SineFit`];
//! - midrange and peak-to-peak: `None`. Their sampling distributions depend on the noise
//!   distribution and on where the samples fall on the crest; there is no least-squares
//!   standard error. Note that `(max − min)/2` is biased *upwards* by noise (the extremes pick
//!   up the largest noise excursions).
//!
//! # Example
//! ```
//! use magsonde_est::reduce::{reduce_record, Reduction, ReductionConfig, Series};
//!
//! let fs = 1000.0;
//! let spin = 12.5;
//! let y: Vec<f64> = (0..400)
//!     .map(|n| 84.0 + 11.0 * (std::f64::consts::TAU * spin * n as f64 / fs + 0.3).sin())
//!     .collect();
//! let series = Series::new(&y, fs)?;
//! let mut cfg = ReductionConfig::new(spin);
//! cfg.amplitude = Reduction::Sine3;
//! let rec = reduce_record(&series, &cfg)?;
//! assert!((rec.average.value - 84.0).abs() < 1e-9);
//! assert!((rec.amplitude.value - 11.0).abs() < 1e-9);
//! # Ok::<(), magsonde_est::reduce::ReduceError>(())
//! ```
//!
//! # References
//! - A. A. Thompson, *A Procedure for Calibrating Magnetic Sensors*, ARL-MR-524, U.S. Army
//!   Research Laboratory, 2002, §3 (average over a spin cycle; peak-to-peak/2).
//! - IEEE Std 1057-2017, *Standard for Digitizing Waveform Recorders*, §4.1.4.1 (three-parameter
//!   sine fit), §4.1.4.2 (four-parameter sine fit).
//! - IEEE Std 1241-2010, *Standard for Terminology and Test Methods for Analog-to-Digital
//!   Converters*, §4.1.4 (sine-wave fitting).

pub mod phase;
mod qr;
pub mod rate;
mod sine;
mod stream;
mod window;

pub use sine::{
    FrequencyStart, SineFit, SineFit4Config, dft_peak_frequency, sine_fit_3, sine_fit_4,
};
pub use stream::StreamingReducer;
pub use window::CycleWindow;

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Errors of the record reductions.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReduceError {
    /// The record has no samples.
    #[error("empty record: no samples")]
    Empty,
    /// The samples are finite but so large that the reduction (or its
    /// standard error) overflows `f64`.
    #[error(
        "numerical overflow: the {reduction} reduction is not finite; expected samples of \
         ordinary magnitude (|value| well below 1e150)"
    )]
    Overflow {
        /// The reduction that overflowed.
        reduction: Reduction,
    },
    /// A sample is NaN or infinite.
    #[error("sample {index} is not finite ({value})")]
    NonFinite {
        /// Index of the first non-finite sample.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The sample rate is not finite and positive.
    #[error("sample rate must be finite and > 0 Hz, got {fs}")]
    InvalidSampleRate {
        /// The rejected sample rate.
        fs: f64,
    },
    /// The start time is not finite.
    #[error("start time t0 must be finite, got {t0}")]
    InvalidStartTime {
        /// The rejected start time.
        t0: f64,
    },
    /// A spin / fit frequency outside `(0, fs/2)`.
    #[error("frequency must be finite and in (0, fs/2) = (0, {nyquist}) Hz, got {freq_hz}")]
    InvalidFrequency {
        /// The rejected frequency in Hz.
        freq_hz: f64,
        /// The Nyquist frequency `fs/2` in Hz.
        nyquist: f64,
    },
    /// Too few samples for the reduction.
    #[error("{reduction} needs at least {needed} samples, got {got}")]
    TooFewSamples {
        /// The reduction that was asked for.
        reduction: Reduction,
        /// Minimum number of samples (one spin cycle for `mean` and `rms`).
        needed: usize,
        /// Number of samples in the record.
        got: usize,
    },
    /// The least-squares design is numerically rank-deficient.
    #[error("{reduction}: design is rank-deficient (reciprocal condition {rcond:e})")]
    RankDeficient {
        /// The fit that failed.
        reduction: Reduction,
        /// Reciprocal condition estimate `min|Rᵢᵢ|/max|Rᵢᵢ|`.
        rcond: f64,
    },
    /// The four-parameter fit did not converge.
    #[error(
        "four-parameter sine fit did not converge after {iterations} iterations \
         (last frequency {frequency_hz} Hz, relative step {rel_step:e})"
    )]
    NotConverged {
        /// Iterations performed.
        iterations: usize,
        /// Frequency of the last iterate in Hz.
        frequency_hz: f64,
        /// Last relative scaled step `‖Dδ‖/‖Dθ‖`.
        rel_step: f64,
    },
    /// A configuration value is out of range.
    #[error("invalid configuration: {field} = {value}: {reason}")]
    InvalidConfig {
        /// Field name.
        field: &'static str,
        /// Offending value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// The chosen level method does not produce a level.
    #[error(
        "{reduction} does not produce a level; use one of mean, midrange, sine3, sine4, mean_all"
    )]
    NotALevel {
        /// The rejected reduction.
        reduction: Reduction,
    },
    /// The chosen amplitude method does not produce an amplitude.
    #[error("{reduction} does not produce an amplitude; use one of p2p, rms, sine3, sine4")]
    NotAnAmplitude {
        /// The rejected reduction.
        reduction: Reduction,
    },
    /// The instants given to [`Series::with_times`] are not usable.
    #[error("sample time {index}: {reason}")]
    InvalidTimes {
        /// Index of the first offending instant.
        index: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// `mean` or `rms` on recorded instants too far from a uniform grid.
    #[error(
        "{reduction} needs samples on a uniform grid, but sample {index} lies {} s from it \
         (more than {GRID_TOLERANCE} of the step {} s); use a sine fit (sine3), which uses \
         the recorded times",
        rounded(*.deviation_s),
        rounded(*.step_s)
    )]
    NotOnGrid {
        /// The reduction.
        reduction: Reduction,
        /// The sample farthest from the grid.
        index: usize,
        /// Its distance from the grid (s).
        deviation_s: f64,
        /// The mean step (s).
        step_s: f64,
    },
    /// A [`CycleWindow`] was applied to a record of another length.
    #[error("cycle window was built for {expected} samples, record has {got}")]
    LengthMismatch {
        /// Length the window was built for.
        expected: usize,
        /// Length of the record.
        got: usize,
    },
}

pub(crate) fn validate_frequency(freq_hz: f64, fs: f64) -> Result<(), ReduceError> {
    let nyquist = fs / 2.0;
    if freq_hz.is_finite() && freq_hz > 0.0 && freq_hz < nyquist {
        Ok(())
    } else {
        Err(ReduceError::InvalidFrequency { freq_hz, nyquist })
    }
}

/// A number for messages, rounded to 3 significant digits: `0.00102`, `2.00`, `1000`,
/// `3.55e-7` (never `0.0010199999999999999`).
pub fn rounded(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mut e = x.abs().log10().floor() as i32;
    // 0.009999 rounds to 0.0100, not 0.01000.
    if (x.abs() / 10f64.powi(e - 2)).round() >= 1000.0 {
        e += 1;
    }
    if !(-4..6).contains(&e) {
        return format!("{x:.2e}");
    }
    let decimals = (2 - e).max(0) as usize;
    format!("{x:.decimals$}")
}

/// The largest distance of a recorded instant from the uniform grid `t₀ + n/fs` at which the
/// whole-cycle reductions (`mean`, `rms`) still take the samples as uniform, as a fraction of
/// the mean step `1/fs` (see [`Series::grid_deviation`]).
pub const GRID_TOLERANCE: f64 = 0.25;

/// A validated record: samples `yₙ` at times `tₙ = t₀ + n / fs` (uniform, [`Series::new`],
/// [`Series::with_t0`]) or at recorded instants `tₙ` ([`Series::with_times`], `fs` then the
/// mean rate `(N − 1)/(t_{N−1} − t₀)`).
///
/// The sine fits ([`sine_fit_3`], [`sine_fit_4`], [`dft_peak_frequency`]) use the instants
/// themselves: IEEE 1057's least squares needs no uniform grid. `mean_all`, `midrange` and
/// `p2p` do not use time. `mean` and `rms` weight samples on the grid `t₀ + n/fs`
/// ([`CycleWindow`]); at recorded instants they are computed only when every instant lies
/// within [`GRID_TOLERANCE`] of a step from that grid, else they fail with
/// [`ReduceError::NotOnGrid`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Series<'a> {
    samples: &'a [f64],
    fs: f64,
    t0: f64,
    times: Option<&'a [f64]>,
}

impl<'a> Series<'a> {
    /// A record starting at `t₀ = 0`.
    ///
    /// # Errors
    /// [`ReduceError::Empty`], [`ReduceError::NonFinite`] (first offending sample),
    /// [`ReduceError::InvalidSampleRate`] (`fs` not finite and positive).
    pub fn new(samples: &'a [f64], fs: f64) -> Result<Self, ReduceError> {
        Self::with_t0(samples, fs, 0.0)
    }

    /// A record whose first sample is at time `t0` seconds (sets the sine-fit phase origin).
    ///
    /// # Errors
    /// As [`Series::new`], plus [`ReduceError::InvalidStartTime`].
    pub fn with_t0(samples: &'a [f64], fs: f64, t0: f64) -> Result<Self, ReduceError> {
        if !(fs.is_finite() && fs > 0.0) {
            return Err(ReduceError::InvalidSampleRate { fs });
        }
        if !t0.is_finite() {
            return Err(ReduceError::InvalidStartTime { t0 });
        }
        if samples.is_empty() {
            return Err(ReduceError::Empty);
        }
        if let Some((index, &value)) = samples.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ReduceError::NonFinite { index, value });
        }
        Ok(Self {
            samples,
            fs,
            t0,
            times: None,
        })
    }

    /// A record sampled at the instants `times` (seconds, strictly increasing, one per
    /// sample, at least 2); `fs` is the mean rate `(N − 1)/(t_{N−1} − t₀)`.
    ///
    /// # Errors
    /// As [`Series::new`], plus [`ReduceError::InvalidTimes`] for a length mismatch, fewer
    /// than 2 instants, a non-finite instant or one that does not increase.
    pub fn with_times(samples: &'a [f64], times: &'a [f64]) -> Result<Self, ReduceError> {
        let bad = |index: usize, reason: &'static str| ReduceError::InvalidTimes { index, reason };
        if times.len() != samples.len() {
            return Err(bad(
                times.len().min(samples.len()),
                "one instant per sample expected",
            ));
        }
        if times.len() < 2 {
            return Err(bad(0, "at least 2 instants expected"));
        }
        if let Some(i) = times.iter().position(|t| !t.is_finite()) {
            return Err(bad(i, "not finite"));
        }
        if let Some(i) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(bad(i + 1, "not later than the instant before it"));
        }
        let n = times.len();
        let fs = (n - 1) as f64 / (times[n - 1] - times[0]);
        let mut s = Self::with_t0(samples, fs, times[0])?;
        s.times = Some(times);
        Ok(s)
    }

    /// The recorded instants, if the series has them ([`Series::with_times`]).
    pub fn times(&self) -> Option<&'a [f64]> {
        self.times
    }

    /// Where the samples sit, in sample periods from the first.
    pub(crate) fn grid(&self) -> qr::Grid<'a> {
        match self.times {
            Some(times) => qr::Grid::At { times, fs: self.fs },
            None => qr::Grid::Uniform,
        }
    }

    /// The sample farthest from the uniform grid `t₀ + n/fs` and its distance in seconds
    /// (`(0, 0.0)` for a uniform series).
    pub fn grid_deviation(&self) -> (usize, f64) {
        let Some(times) = self.times else {
            return (0, 0.0);
        };
        times
            .iter()
            .enumerate()
            .map(|(n, t)| (n, (t - (self.t0 + n as f64 / self.fs)).abs()))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a })
    }

    /// The samples.
    pub fn samples(&self) -> &'a [f64] {
        self.samples
    }

    /// Sample rate in Hz.
    pub fn fs(&self) -> f64 {
        self.fs
    }

    /// Time of sample 0 in seconds.
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// Number of samples (≥ 1).
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Always `false` (a `Series` is never empty); provided for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Time of sample `n`: `t₀ + n / fs`, or the recorded instant.
    pub fn time(&self, n: usize) -> f64 {
        match self.times {
            Some(t) => t[n],
            None => self.t0 + n as f64 / self.fs,
        }
    }
}

/// What a reduction estimates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// The DC level of the record (ARL-MR-524's "average output").
    Level,
    /// The amplitude of the spin-frequency sinusoid.
    Amplitude,
}

/// A record reduction method (see the [module docs](self) for formulas).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Reduction {
    /// Weighted mean over the largest whole number of spin cycles (level).
    #[serde(rename = "mean")]
    Mean,
    /// Plain mean of every sample of the record, no whole-cycle window (level).
    #[serde(rename = "mean_all")]
    MeanAll,
    /// `(max + min)/2` over the record (level).
    #[serde(rename = "midrange")]
    Midrange,
    /// `(max − min)/2` over the record, ARL-MR-524 §3 (amplitude).
    #[serde(rename = "p2p")]
    PeakToPeak,
    /// `√2 ·` RMS of the AC part over whole cycles (amplitude).
    #[serde(rename = "rms")]
    Rms,
    /// IEEE 1057 three-parameter sine fit at the spin frequency (level and amplitude).
    #[serde(rename = "sine3")]
    Sine3,
    /// IEEE 1057 four-parameter sine fit near the spin frequency (level and amplitude).
    #[serde(rename = "sine4")]
    Sine4,
}

impl Reduction {
    /// All reductions, in CLI order.
    pub const ALL: [Reduction; 7] = [
        Reduction::Mean,
        Reduction::Midrange,
        Reduction::PeakToPeak,
        Reduction::Rms,
        Reduction::Sine3,
        Reduction::Sine4,
        Reduction::MeanAll,
    ];

    /// The CLI name (`mean`, `midrange`, `p2p`, `rms`, `sine3`, `sine4`, `mean_all`).
    pub fn name(self) -> &'static str {
        match self {
            Reduction::Mean => "mean",
            Reduction::MeanAll => "mean_all",
            Reduction::Midrange => "midrange",
            Reduction::PeakToPeak => "p2p",
            Reduction::Rms => "rms",
            Reduction::Sine3 => "sine3",
            Reduction::Sine4 => "sine4",
        }
    }

    /// Whether the reduction produces `quantity`.
    pub fn produces(self, quantity: Quantity) -> bool {
        match self {
            Reduction::Mean | Reduction::MeanAll | Reduction::Midrange => {
                quantity == Quantity::Level
            }
            Reduction::PeakToPeak | Reduction::Rms => quantity == Quantity::Amplitude,
            Reduction::Sine3 | Reduction::Sine4 => true,
        }
    }

    /// Whether the reduction needs the spin frequency (`mean`, `rms`, sine fits; `mean_all`
    /// uses it only for its standard error).
    pub fn needs_spin(self) -> bool {
        !matches!(
            self,
            Reduction::MeanAll | Reduction::Midrange | Reduction::PeakToPeak
        )
    }
}

impl fmt::Display for Reduction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error of [`Reduction::from_str`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown reduction `{name}`; expected one of: mean, midrange, p2p, rms, sine3, sine4, mean_all"
)]
pub struct ParseReductionError {
    /// The unrecognised name.
    pub name: String,
}

impl FromStr for Reduction {
    type Err = ParseReductionError;

    /// Parses a CLI name (exact, lower case).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Reduction::ALL
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or_else(|| ParseReductionError { name: s.to_owned() })
    }
}

/// One reduced number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReducedValue {
    /// The estimate (bits, or whatever unit the samples are in).
    pub value: f64,
    /// Standard error under white noise, where one exists (see the module docs).
    pub std_error: Option<f64>,
    /// The method that produced it.
    pub reduction: Reduction,
    /// Level or amplitude.
    pub quantity: Quantity,
}

/// Everything one reduction produces.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reduced {
    /// The level, for `mean`, `mean_all`, `midrange`, `sine3`, `sine4`.
    pub level: Option<ReducedValue>,
    /// The amplitude, for `p2p`, `rms`, `sine3`, `sine4`.
    pub amplitude: Option<ReducedValue>,
    /// The full fit, for `sine3` and `sine4`.
    pub sine: Option<SineFit>,
}

impl Reduced {
    /// The value of `quantity`, if this reduction produced it.
    pub fn get(&self, quantity: Quantity) -> Option<&ReducedValue> {
        match quantity {
            Quantity::Level => self.level.as_ref(),
            Quantity::Amplitude => self.amplitude.as_ref(),
        }
    }
}

/// Configuration of [`reduce`] and [`reduce_record`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReductionConfig {
    /// Nominal spin frequency in Hz; must be in `(0, fs/2)` for the reductions that use it
    /// ([`Reduction::needs_spin`]).
    pub spin_hz: f64,
    /// Level method of [`reduce_record`] (default `mean`, as ARL-MR-524).
    #[serde(default = "default_level")]
    pub level: Reduction,
    /// Amplitude method of [`reduce_record`] (default `p2p`, as ARL-MR-524).
    #[serde(default = "default_amplitude")]
    pub amplitude: Reduction,
    /// Compute standard errors (default `true`). For `mean` and `rms` this costs one extra
    /// pass (a three-parameter sine fit); `false` leaves `std_error` as `None` for them.
    #[serde(default = "default_true")]
    pub std_errors: bool,
    /// Four-parameter fit settings.
    #[serde(default)]
    pub sine4: SineFit4Config,
}

fn default_level() -> Reduction {
    Reduction::Mean
}
fn default_amplitude() -> Reduction {
    Reduction::PeakToPeak
}
fn default_true() -> bool {
    true
}

impl ReductionConfig {
    /// The report's choices (`mean` and `p2p`) at `spin_hz`, with standard errors and the
    /// default four-parameter settings.
    pub fn new(spin_hz: f64) -> Self {
        Self {
            spin_hz,
            level: default_level(),
            amplitude: default_amplitude(),
            std_errors: true,
            sine4: SineFit4Config::default(),
        }
    }
}

/// The level and amplitude of one record, as a calibration needs them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordReduction {
    /// Level (from [`ReductionConfig::level`]).
    pub average: ReducedValue,
    /// Amplitude (from [`ReductionConfig::amplitude`]).
    pub amplitude: ReducedValue,
    /// The sine fit, when either method is one (the amplitude's when both are, and they differ).
    pub sine: Option<SineFit>,
}

/// `(min, max)` of the record in one pass (eight lanes, so the compiler can vectorise; the
/// samples are finite, validated by [`Series`]).
pub fn extremes(series: &Series<'_>) -> (f64, f64) {
    let y = series.samples();
    let mut lo = [y[0]; 8];
    let mut hi = [y[0]; 8];
    let chunks = y.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..8 {
            lo[k] = if c[k] < lo[k] { c[k] } else { lo[k] };
            hi[k] = if c[k] > hi[k] { c[k] } else { hi[k] };
        }
    }
    let fold = |a: [f64; 8], pick: fn(f64, f64) -> f64| a.into_iter().fold(a[0], pick);
    let (mut l, mut h) = (fold(lo, f64::min), fold(hi, f64::max));
    for &v in rest {
        l = l.min(v);
        h = h.max(v);
    }
    (l, h)
}

/// Plain mean `Σ yₙ / N` of every sample, with no whole-cycle window (`mean_all`).
///
/// Over a record of `κ` spin cycles that is not an integer, the spin sinusoid leaks into it:
/// see the [module docs](self) for the partial-cycle integral mean.
pub fn mean_all(series: &Series<'_>) -> f64 {
    let y = series.samples();
    y.iter().sum::<f64>() / y.len() as f64
}

/// Midrange `(max yₙ + min yₙ) / 2` over all samples (one pass).
pub fn midrange(series: &Series<'_>) -> f64 {
    let (lo, hi) = extremes(series);
    0.5 * lo + 0.5 * hi
}

/// ARL-MR-524 §3 amplitude `(max yₙ − min yₙ) / 2` over all samples (one pass).
///
/// For `C + A cos(ωt + φ)` sampled at its crest and trough this is `A`; noise biases it upwards.
pub fn half_peak_to_peak(series: &Series<'_>) -> f64 {
    let (lo, hi) = extremes(series);
    0.5 * (hi - lo)
}

/// Mean over the largest whole number of spin cycles (see [`CycleWindow`]).
///
/// # Errors
/// As [`CycleWindow::new`].
pub fn cycle_mean(series: &Series<'_>, spin_hz: f64) -> Result<f64, ReduceError> {
    window_for(series, spin_hz, Reduction::Mean)?.mean(series.samples())
}

/// `√2 ·` RMS of the AC part over whole cycles, `â = √(2 Σ wₙ (yₙ − ȳ)² / Σ wₙ)` with `ȳ` the
/// whole-cycle mean (see [`CycleWindow`]). Equals `A` for `C + A cos(ωt + φ)` exactly (to
/// rounding) when `ω` is the spin frequency.
///
/// # Errors
/// As [`CycleWindow::new`].
pub fn ac_rms_amplitude(series: &Series<'_>, spin_hz: f64) -> Result<f64, ReduceError> {
    let (_, p) =
        window_for(series, spin_hz, Reduction::Rms)?.mean_and_ac_power(series.samples())?;
    Ok((2.0 * p).sqrt())
}

/// Noise σ̂ for the mean/RMS standard errors: three-parameter fit residuals at `spin_hz`.
fn noise_sigma(series: &Series<'_>, spin_hz: f64) -> Option<f64> {
    sine_fit_3(series, spin_hz).ok().map(|f| f.sigma_hat)
}

/// Applies one reduction to a record.
///
/// `cfg.spin_hz` is used (and validated) by the reductions that need it; `cfg.level` and
/// `cfg.amplitude` are ignored here (they are for [`reduce_record`]).
///
/// # Errors
/// - [`ReduceError::InvalidFrequency`] for `spin_hz ∉ (0, fs/2)` (mean, rms, sine fits;
///   `mean_all` then just has no standard error);
/// - [`ReduceError::TooFewSamples`]: fewer samples than one spin cycle (mean, rms), `< 4`
///   (sine3), `< 5` (sine4);
/// - the sine-fit errors of [`sine_fit_3`] / [`sine_fit_4`];
/// - [`ReduceError::InvalidConfig`] for an invalid `cfg.sine4` (sine4 only).
pub fn reduce(
    series: &Series<'_>,
    reduction: Reduction,
    cfg: &ReductionConfig,
) -> Result<Reduced, ReduceError> {
    let level = |value, std_error| ReducedValue {
        value,
        std_error,
        reduction,
        quantity: Quantity::Level,
    };
    let amp = |value, std_error| ReducedValue {
        value,
        std_error,
        reduction,
        quantity: Quantity::Amplitude,
    };
    let out = match reduction {
        Reduction::Mean => {
            let w = window_for(series, cfg.spin_hz, reduction)?;
            let m = w.mean(series.samples())?;
            let se = if cfg.std_errors {
                noise_sigma(series, cfg.spin_hz)
                    .map(|s| s * w.sum_sq_weights().sqrt() / w.sum_weights())
            } else {
                None
            };
            Reduced {
                level: Some(level(m, se)),
                amplitude: None,
                sine: None,
            }
        }
        Reduction::MeanAll => {
            let se = if cfg.std_errors {
                noise_sigma(series, cfg.spin_hz).map(|s| s / (series.len() as f64).sqrt())
            } else {
                None
            };
            Reduced {
                level: Some(level(mean_all(series), se)),
                amplitude: None,
                sine: None,
            }
        }
        Reduction::Midrange => Reduced {
            level: Some(level(midrange(series), None)),
            amplitude: None,
            sine: None,
        },
        Reduction::PeakToPeak => Reduced {
            level: None,
            amplitude: Some(amp(half_peak_to_peak(series), None)),
            sine: None,
        },
        Reduction::Rms => {
            let w = window_for(series, cfg.spin_hz, reduction)?;
            let (_, p) = w.mean_and_ac_power(series.samples())?;
            let a = (2.0 * p).sqrt();
            let se = if cfg.std_errors && a > 0.0 {
                noise_sigma(series, cfg.spin_hz).map(|s| {
                    s * (2.0 * w.sum_sq_weights()).sqrt() / w.sum_weights()
                        * (1.0 + (s / a).powi(2)).sqrt()
                })
            } else {
                None
            };
            Reduced {
                level: None,
                amplitude: Some(amp(a, se)),
                sine: None,
            }
        }
        Reduction::Sine3 | Reduction::Sine4 => {
            let fit = if reduction == Reduction::Sine3 {
                sine_fit_3(series, cfg.spin_hz)?
            } else {
                sine_fit_4(series, cfg.spin_hz, &cfg.sine4)?
            };
            Reduced {
                level: Some(level(fit.offset, Some(fit.se_offset))),
                amplitude: Some(amp(fit.amplitude, fit.se_amplitude)),
                sine: Some(fit),
            }
        }
    };
    Ok(out)
}

fn window_for(
    series: &Series<'_>,
    spin_hz: f64,
    reduction: Reduction,
) -> Result<CycleWindow, ReduceError> {
    let (index, deviation_s) = series.grid_deviation();
    let step_s = 1.0 / series.fs();
    if deviation_s > GRID_TOLERANCE * step_s {
        return Err(ReduceError::NotOnGrid {
            reduction,
            index,
            deviation_s,
            step_s,
        });
    }
    CycleWindow::new(series.len(), series.fs(), spin_hz).map_err(|e| match e {
        ReduceError::TooFewSamples { needed, got, .. } => ReduceError::TooFewSamples {
            reduction,
            needed,
            got,
        },
        other => other,
    })
}

/// Reduces one record to the level (`cfg.level`) and amplitude (`cfg.amplitude`) a calibration
/// regresses on `cos θm` and `|sin θm|` (ARL-MR-524 §3–4). When both methods are the same sine
/// fit it is computed once.
///
/// # Errors
/// [`ReduceError::NotALevel`] / [`ReduceError::NotAnAmplitude`] when a method does not produce
/// its quantity (e.g. `level = p2p`), otherwise as [`reduce`].
pub fn reduce_record(
    series: &Series<'_>,
    cfg: &ReductionConfig,
) -> Result<RecordReduction, ReduceError> {
    if !cfg.level.produces(Quantity::Level) {
        return Err(ReduceError::NotALevel {
            reduction: cfg.level,
        });
    }
    if !cfg.amplitude.produces(Quantity::Amplitude) {
        return Err(ReduceError::NotAnAmplitude {
            reduction: cfg.amplitude,
        });
    }
    let lev = reduce(series, cfg.level, cfg)?;
    let amp = if cfg.amplitude == cfg.level {
        lev.clone()
    } else {
        reduce(series, cfg.amplitude, cfg)?
    };
    let (Some(average), Some(amplitude)) = (lev.level, amp.amplitude) else {
        unreachable!("checked by Reduction::produces")
    };
    for v in [&average, &amplitude] {
        if !v.value.is_finite() || v.std_error.is_some_and(|s| !s.is_finite()) {
            return Err(ReduceError::Overflow {
                reduction: v.reduction,
            });
        }
    }
    let amp_is_sine = amp.sine.is_some();
    let sine = amp.sine.or(lev.sine);
    if let Some(f) = &sine {
        let scalars = [
            f.offset,
            f.amplitude,
            f.phase_rad,
            f.frequency_hz,
            f.cos_coef,
            f.sin_coef,
            f.resid_rms,
            f.sigma_hat,
            f.ssr,
            f.se_offset,
        ];
        let optional = [f.se_amplitude, f.se_phase, f.se_frequency];
        if scalars.iter().any(|v| !v.is_finite())
            || optional.iter().flatten().any(|v| !v.is_finite())
            || f.cov.iter().flatten().any(|v| !v.is_finite())
        {
            let reduction = if amp_is_sine {
                amplitude.reduction
            } else {
                average.reduction
            };
            return Err(ReduceError::Overflow { reduction });
        }
    }
    Ok(RecordReduction {
        average,
        amplitude,
        sine,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    /// Named tolerances of these tests.
    mod tol {
        /// Sums of a few thousand terms against their closed form, relative to `|C| + A`.
        pub const CLOSED_FORM: f64 = 1e-12;
    }

    /// `C + A sin(ω tₙ + φ)` at `tₙ = (n + ½)/fs` (midpoints), `n = 0..N`.
    fn midpoint_sinusoid(n: usize, fs: f64, f: f64, c: f64, a: f64, phi: f64) -> Vec<f64> {
        (0..n)
            .map(|k| c + a * (TAU * f * (k as f64 + 0.5) / fs + phi).sin())
            .collect()
    }

    /// `mean_all` over κ = 10.3 (and other non-integer) cycles against the closed form of the
    /// partial-cycle integral mean `C + A (cos φ − cos(2πκ + φ))/(2πκ)`. The samples are at the
    /// midpoints of N equal cells of the window, so the plain mean is the midpoint rule, whose
    /// error is bounded by `A ω² h²/24` (h = 1/fs) — the tolerance used — and, exactly, by the
    /// discrete (Dirichlet) sum `Σ sin(x(n + ½) + φ) = sin(Nx/2) sin(φ + Nx/2)/sin(x/2)`.
    #[test]
    fn mean_all_is_the_partial_cycle_integral_mean() {
        let (fs, f, c, a): (f64, f64, f64, f64) = (20_000.0, 10.0, 88.77, 36.4);
        for (kappa, phi) in [
            (10.3, 0.0),
            (10.3, 1.1),
            (1.5, 0.0),
            (2.25, -0.7),
            (1.0, 0.4),
        ] {
            // N samples cover exactly κ cycles: N = κ fs/f is an integer for these κ.
            let n_f = kappa * fs / f;
            let n = n_f.round() as usize;
            assert!((n_f - n as f64).abs() < 1e-9);
            let y = midpoint_sinusoid(n, fs, f, c, a, phi);
            let s = Series::new(&y, fs).unwrap();
            let got = mean_all(&s);
            let integral = c + a * (phi.cos() - (TAU * kappa + phi).cos()) / (TAU * kappa);
            let omega = TAU * f;
            let midpoint_bound = a * omega * omega / (fs * fs) / 24.0;
            assert!(
                (got - integral).abs() <= midpoint_bound + tol::CLOSED_FORM * (c + a),
                "κ = {kappa}, φ = {phi}: {got} vs {integral}"
            );
            let x = omega / fs;
            let nx = n as f64 * x;
            let dirichlet =
                c + a * (nx / 2.0).sin() * (phi + nx / 2.0).sin() / (x / 2.0).sin() / n as f64;
            assert!(
                (got - dirichlet).abs() <= tol::CLOSED_FORM * (c + a),
                "κ = {kappa}: {got} vs {dirichlet}"
            );
            // Through `reduce`: same value, a level, σ̂/√N as its standard error.
            let r = reduce(&s, Reduction::MeanAll, &ReductionConfig::new(f)).unwrap();
            let lv = r.level.unwrap();
            assert_eq!(lv.value, got);
            assert!(r.amplitude.is_none());
            let want_se = sine_fit_3(&s, f).unwrap().sigma_hat / (n as f64).sqrt();
            assert_eq!(lv.std_error, Some(want_se));
        }
        // A non-integer window really leaks: at κ = 1.5, φ = 0 the error is A/(1.5π).
        let y = midpoint_sinusoid(3000, fs, f, c, a, 0.0);
        let s = Series::new(&y, fs).unwrap();
        let midpoint_bound = a * (TAU * f / fs).powi(2) / 24.0;
        assert!((mean_all(&s) - c - a / (1.5 * PI)).abs() <= midpoint_bound);
        // The whole-cycle mean of the same record is C.
        assert!((cycle_mean(&s, f).unwrap() - c).abs() < tol::CLOSED_FORM * (c + a));
    }

    #[test]
    fn mean_all_needs_no_spin_frequency() {
        let y = [1.0, 2.0, 4.0];
        let s = Series::new(&y, 10.0).unwrap();
        // An invalid spin frequency: still a level, just no standard error.
        let r = reduce(&s, Reduction::MeanAll, &ReductionConfig::new(50.0)).unwrap();
        let lv = r.level.unwrap();
        assert!((lv.value - 7.0 / 3.0).abs() < tol::CLOSED_FORM);
        assert_eq!(lv.std_error, None);
        assert!(!Reduction::MeanAll.needs_spin());
        assert!(Reduction::MeanAll.produces(Quantity::Level));
        assert!(!Reduction::MeanAll.produces(Quantity::Amplitude));
        assert_eq!("mean_all".parse::<Reduction>().unwrap(), Reduction::MeanAll);
        assert_eq!(Reduction::MeanAll.to_string(), "mean_all");
        let cfg = ReductionConfig {
            level: Reduction::MeanAll,
            amplitude: Reduction::MeanAll,
            ..ReductionConfig::new(1.0)
        };
        assert!(matches!(
            reduce_record(&s, &cfg),
            Err(ReduceError::NotAnAmplitude { .. })
        ));
    }
}
