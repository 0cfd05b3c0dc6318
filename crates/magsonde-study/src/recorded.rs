//! Recorded experiments: calibrate a multi-rate recording rate by rate and say whether the
//! scale-factor disagreement of ARL-MR-524 is a roll-off or a mount error.
//!
//! [`analyze_recording`] takes time-series records (from [`crate::input::parse_with`] or
//! [`crate::input::parse_manifest`]) and a [`RecordedConfig`]:
//!
//! 1. **Rates.** Records are grouped by spin rate: sorted by rate, a record joins the
//!    current group while `|f − f_first| ≤ tol·f_first` (`rate_tolerance`, default 1 %). A
//!    group's rate is the mean of its records'. Nothing is pooled unless
//!    [`Pooling::AlsoPooled`] asks for it.
//! 2. **Per rate.** Each record is reduced (default `sine3` for both level and amplitude,
//!    unbiased) and the rate is calibrated with [`magsonde_est::calib::calibrate`]: both
//!    lines, scale factors, the ratio `R = Sf_amp/|Sf_avg|` and its test. Records at
//!    θm = 0° or 180° stay in the average line but are left out of the amplitude line,
//!    where a sine fit's amplitude is Rice-biased ([`ZeroAngleAmplitudes`]). With a roll
//!    reference, each record's lag behind it ([`magsonde_est::reduce::phase::phase_lag`],
//!    plus π when `sin θm < 0`, where the transverse term changes sign) is combined per rate
//!    as a weighted circular mean, its standard error inflated by the Birge ratio
//!    `√(χ²/(n − 1))` when that exceeds 1. Records whose amplitude is below 3 standard
//!    errors (θm near 0° or 180°) carry no phase and are left out of it.
//! 3. **Table.** Per rate: `spin_hz`, records, Sf_avg, Sf_amp, `R` with its expanded
//!    uncertainty `U = 2·se` (k = 2) and the lag with `U` ([`RateRow`]), the per-frequency
//!    magnitude-and-phase table of ISO 16063-11.
//! 4. **Frequency analysis** ([`magsonde_est::rate_models::analyze`]) on the per-rate
//!    `(f, R, se R, φ, se φ)`: the four models, the boundary likelihood-ratio test, the
//!    verdict and which rate to record next. The per-rate lags are unwrapped in rate order;
//!    each `se(R)` is scaled to its t interval first ([`RatioUncertainty`]).
//! 5. **Sanity checks** ([`Warning`]): angles that look like radians, a mount angle below
//!    2° (radians?), samples at the ADC rails with counts per record, an orthogonal sensor
//!    whose average line has a significant slope, and a note on the one-rate joint
//!    (b, Sf, θ₂) fit. A `spin_hz` given while the records carry their own is an error.
//!
//! The module reads no file and prints nothing; warnings are data. Its errors and warnings
//! name the options that fix them as [`Opt`]s in a [`Message`] ([`RecordedError::spelled`]),
//! spelled by the edge: `--spin-hz HZ` in the CLI, `spin_hz=HZ` in Python.
//!
//! # References
//! - A. A. Thompson (2002), ARL-MR-524 §3–5.
//! - ISO 16063-11:1999 (magnitude and phase of the sensitivity per frequency, expanded
//!   uncertainty with k = 2).
//! - JCGM 100:2008 (GUM) §6 (expanded uncertainty), R. T. Birge (1932), *Phys. Rev.* 40,
//!   207 (the ratio √(χ²/ν) for inconsistent data).

use std::f64::consts::{PI, TAU};

use magsonde_est::calib::{
    self, CalRecord, Calibration, CalibrationConfig, Estimate, SensorGeometry,
};
use magsonde_est::ols::{self, FitConfig};
use magsonde_est::outliers::{OutlierPolicy, RobustOptions};
use magsonde_est::rate_models::{self, RateAnalysis, RateModelConfig, RatePoint};
use magsonde_est::reduce::phase::PhaseLag;
use magsonde_est::reduce::{RecordReduction, ReduceError, Reduction};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};

use crate::input::{self, InputError, SeriesRecord};
use crate::options::{Flags, Message, Opt, Spell};
use crate::record::{self, ReadRecord, ReadSpec};

/// Whether a multi-rate recording is also calibrated as one pooled set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pooling {
    /// Each rate on its own (default).
    #[default]
    PerRate,
    /// Each rate, and also every record in one calibration (`--pool`).
    AlsoPooled,
}

/// What to do with the amplitudes of records at θm = 0° or 180°, whose true amplitude is 0.
///
/// A sine fit's amplitude `√(A₀² + B₀²)` is Rice-distributed: at a true amplitude of 0 its
/// mean is `σ_c√(π/2)` (σ_c the standard error of A₀ and B₀), not 0, while at the amplitudes
/// of the other records its bias `≈ σ_c²/(2A)` is negligible. Those records therefore pull
/// the amplitude line's intercept up and its slope down (by ~6e-4 relative on the
/// generator's 8-bit recordings, −0.02° in the mount angle, −0.03 Hz in fc: 1.5–2 standard
/// errors, and the 95 % intervals covered the truth 86 % and 56 % of the time over 50
/// seeds). They carry no information on the slope, so by default they are left out of the
/// amplitude line (they stay in the average line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ZeroAngleAmplitudes {
    /// Leave them out of the amplitude line, when no amplitude outlier policy is set
    /// (default).
    #[default]
    LeaveOut,
    /// Keep them, as ARL-MR-524 did.
    Keep,
}

/// How the per-rate ratio's standard error enters the frequency analysis.
///
/// Each rate's `se(R)` is estimated from the residuals of its two lines, with the
/// Welch–Satterthwaite degrees of freedom ν of the ratio test (about 10–20 for 12 records).
/// The frequency models treat standard errors as known, which understates the uncertainty
/// when ν is small: on the generator's mount-error recordings (12 records per rate) the
/// constant model's 95 % interval covered the true mount angle 41 times in 50 with the
/// standard errors as reported. [`RatioUncertainty::TEquivalent`] scales each `se(R)` by
/// `t_{(1+level)/2, ν}/z_{(1+level)/2}`, so that each rate's normal interval equals its t
/// interval (the GUM's coverage factor `k = t_ν` folded into the standard uncertainty).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RatioUncertainty {
    /// `se(R)·t_ν/z` (default).
    #[default]
    TEquivalent,
    /// `se(R)` as the ratio test reports it.
    AsReported,
}

/// What to do with the amplitudes of records with samples at the ADC rails, whose
/// `(max − min)/2` and sine-fit amplitude are cut short by the clipping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClippedAmplitudes {
    /// Leave them out of the amplitude line (and so of R and the verdict), when no amplitude
    /// outlier policy is set and at least 3 records remain (default); the per-rate table
    /// names them.
    #[default]
    LeaveOut,
    /// Keep them (`--keep-clipped`).
    Keep,
}

/// What a bias or Sf_avg that changes between rates does to the verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LevelChange {
    /// Withhold the verdict (`undecided`, with the reason) and warn (default).
    #[default]
    Withhold,
    /// Warn only: the user confirms that the rates come from one sensor
    /// (`--accept-level-change`).
    Accept,
}

/// Two rates (or two files at one rate) whose bias or Sf_avg differ by more than this many combined standard errors
/// `√(se₁² + se₂²)` are a level change: two sensors in one call, or a sensor that drifted.
/// A roll-off or a mount error changes neither (both act on the spin-frequency term only).
pub const LEVEL_CHANGE_SE: f64 = 6.0;
/// The fewest records of one file at one rate for the level check between files.
pub const MIN_FILE_RECORDS: usize = 4;

/// ADC rails for the clipping check.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum AdcRails {
    /// Detect: integer-valued data whose minimum is 0 or whose maximum is 2ᵇ − 1
    /// (b = 8…16) are taken to touch those rails.
    #[default]
    Detect,
    /// Known rails (output units).
    Known {
        /// Lowest code.
        min: f64,
        /// Highest code.
        max: f64,
    },
    /// No check.
    Off,
}

/// Options of [`analyze_recording`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordedConfig {
    /// Calibration of each rate (field, geometry, fit options, outlier policies).
    pub calibration: CalibrationConfig,
    /// Level reduction (default `sine3`).
    pub level: Reduction,
    /// Amplitude reduction (default `sine3`).
    pub amplitude: Reduction,
    /// Relative tolerance of the grouping by rate (default 0.01).
    pub rate_tolerance: f64,
    /// Spin rate for records without one (Hz); an error when the records have their own.
    pub spin_hz: Option<f64>,
    /// Known encoder offset (degrees); `None`: a free parameter of the phase models.
    pub roll_offset_deg: Option<f64>,
    /// Pooling.
    pub pooling: Pooling,
    /// Frequency-analysis options (its `nominal_mount_deg` is taken from `calibration`).
    pub rate_models: RateModelConfig,
    /// ADC rails.
    pub adc_rails: AdcRails,
    /// Records at θm = 0° or 180° in the amplitude line.
    pub zero_angle_amplitudes: ZeroAngleAmplitudes,
    /// The per-rate ratio uncertainty handed to the frequency analysis.
    pub ratio_uncertainty: RatioUncertainty,
    /// Records with samples at the ADC rails in the amplitude line.
    pub clipped_amplitudes: ClippedAmplitudes,
    /// A level change between rates withholds the verdict, or is accepted.
    pub level_change: LevelChange,
    /// Robust-IRLS controls of the Huber and Tukey policies (iteration limit; whether
    /// reaching it is an error or returns the last iterate with `converged: false` and a
    /// [`WarningCode::RobustNotConverged`] warning).
    pub robust: RobustOptions,
}

impl RecordedConfig {
    /// Defaults for a sensor of this geometry: field 0.46, `sine3`, 1 % tolerance, no outlier
    /// policy.
    pub fn new(geometry: SensorGeometry) -> Self {
        Self {
            calibration: CalibrationConfig {
                field: 0.46,
                geometry,
                fit: FitConfig::default(),
                average_outliers: OutlierPolicy::None,
                amplitude_outliers: OutlierPolicy::None,
            },
            level: Reduction::Sine3,
            amplitude: Reduction::Sine3,
            rate_tolerance: 0.01,
            spin_hz: None,
            roll_offset_deg: None,
            pooling: Pooling::PerRate,
            rate_models: RateModelConfig::default(),
            adc_rails: AdcRails::Detect,
            zero_angle_amplitudes: ZeroAngleAmplitudes::LeaveOut,
            clipped_amplitudes: ClippedAmplitudes::LeaveOut,
            level_change: LevelChange::Withhold,
            ratio_uncertainty: RatioUncertainty::TEquivalent,
            robust: RobustOptions::default(),
        }
    }
}

/// Why a recording cannot be analysed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordedError {
    /// Bad input data (the message names the file and line).
    #[error(transparent)]
    Input(#[from] InputError),
    /// `spin_hz` given while the records carry their own.
    #[error(
        "{file}: the spin rate is given ({given} Hz) but the data have their own spin_hz \
         ({found} Hz at line {line}); drop the option, or the column, to say which is right"
    )]
    SpinHzConflict {
        /// File.
        file: String,
        /// The given rate.
        given: f64,
        /// The file's rate.
        found: f64,
        /// Its line.
        line: u64,
    },
    /// A record has no spin rate.
    #[error("{}", no_spin_rate(.file, .line, .record))]
    NoSpinRate {
        /// File.
        file: String,
        /// Line of its first sample.
        line: u64,
        /// Record.
        record: String,
    },
    /// No records.
    #[error("no records to calibrate")]
    NoRecords,
    /// A record cannot be reduced.
    #[error("{at}: {error}")]
    Reduce {
        /// `file:line: record R (N samples at FS Hz, spin F Hz): cannot reduce with L,A`.
        at: String,
        /// The reduction error, with the options to check ([`with_hint`]).
        error: Message,
    },
    /// A rate cannot be calibrated.
    #[error("rate {spin_hz} Hz ({n} records): cannot calibrate: {error}")]
    Calibrate {
        /// Rate.
        spin_hz: f64,
        /// Records.
        n: usize,
        /// The calibration error.
        error: Box<calib::CalibError>,
    },
    /// The pooled calibration failed.
    #[error("pooled calibration of all {n} records: {error}")]
    CalibratePooled {
        /// Records.
        n: usize,
        /// The calibration error.
        error: Box<calib::CalibError>,
    },
    /// An invalid option.
    #[error("invalid option: {0}")]
    Config(String),
}

impl RecordedError {
    /// The message, with its options spelled by `s`; `Display` spells by
    /// [`Names`](crate::options::Names).
    #[must_use]
    pub fn spelled(&self, s: &dyn Spell) -> String {
        match self {
            Self::Input(e) => e.spelled(s),
            Self::NoSpinRate { file, line, record } => no_spin_rate(file, line, record).spelled(s),
            Self::Reduce { at, error } => format!("{at}: {}", error.spelled(s)),
            e => e.to_string(),
        }
    }
}

/// The message of [`RecordedError::NoSpinRate`].
fn no_spin_rate(file: &str, line: &u64, record: &str) -> Message {
    Message::from(format!(
        "{file}:{line}: record {record} has no spin rate; give the spin frequency ("
    ))
    .setting(Opt::SpinHz, "HZ")
    .text(") or a spin_hz column")
}

/// The kind of a [`Warning`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WarningCode {
    /// Every angle lies within ±2π: probably radians.
    AnglesLookLikeRadians,
    /// Mount angle below 2°: probably radians.
    MountLooksLikeRadians,
    /// Samples at the ADC rails.
    AdcRails,
    /// Orthogonal sensor with a significant average slope.
    OrthogonalSlope,
    /// One rate: the joint (b, Sf, θ₂) fit cannot tell a mount error from a roll-off.
    OneRateJointFit,
    /// A rate could not be given a phase lag.
    NoPhase,
    /// A rate with too few records was left out of the frequency analysis.
    RateLeftOut,
    /// Robust IRLS stopped at its iteration limit: the estimates are the last iterate.
    RobustNotConverged,
    /// The bias or Sf_avg changes between rates (two sensors, or drift).
    LevelChange,
}

/// A warning, as data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Warning {
    /// What kind.
    pub code: WarningCode,
    /// The message: worded here, or typed with its numbers for `magsonde_report::warning`
    /// to word.
    pub message: WarningText,
}

/// A [`Warning`]'s message. A warning built from numbers is typed with them and worded
/// by `magsonde_report::warning` (with report's number formats and its one p-value rule);
/// the warnings that list records and files (ADC rails, a level change, clipped records
/// kept) are still worded here, as a [`Message`] whose options (`--keep-clipped`,
/// `--accept-level-change`) are typed and spelled by the edge that shows them.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WarningText {
    /// A sentence worded by study, with the options it names.
    Worded(Message),
    /// An orthogonal sensor's averages depend on cos θm ([`orthogonal_slope_warning`]).
    OrthogonalSlope {
        /// What the warning is about (a rate or a file); the sentence starts with it.
        subject: String,
        /// The slope of the averages against cos θm.
        slope: f64,
        /// Its two-sided p-value (below the level the check used).
        p_value: f64,
    },
    /// Every angle lies within ±2π ([`input_warnings`]).
    AnglesLookLikeRadians {
        /// The largest |angle| (degrees as read).
        largest: f64,
    },
    /// The mount angle is below 2° ([`input_warnings`]).
    MountLooksLikeRadians {
        /// The mount angle given (degrees as read).
        mount_deg: f64,
    },
    /// At one spin rate, the joint (b, Sf, θ₂) fit cannot tell a mount error from a
    /// roll-off.
    OneRateJointFit {
        /// θ₂ (degrees) of the joint fit.
        mount_deg: f64,
        /// Its standard error (degrees).
        std_error: f64,
    },
    /// A rate's robust IRLS stopped at its iteration limit.
    RobustNotConverged {
        /// The rate (Hz).
        spin_hz: f64,
        /// The lines that did not converge (`average`, `amplitude`, `bias`).
        lines: Vec<&'static str>,
        /// The iteration limit.
        max_iter: usize,
    },
    /// A rate with a roll reference but no phase lag.
    NoPhase {
        /// The rate (Hz).
        spin_hz: f64,
    },
    /// A rate left out of the frequency analysis: its ratio has no standard error.
    RateLeftOut {
        /// The rate (Hz).
        spin_hz: f64,
        /// Its number of records.
        n: usize,
    },
}

impl WarningText {
    /// The sentence of a [`WarningText::Worded`] message, `None` for a typed one.
    #[must_use]
    pub fn worded(&self) -> Option<&Message> {
        match self {
            Self::Worded(s) => Some(s),
            _ => None,
        }
    }
}

/// A value with its standard error and expanded uncertainty U = 2·se (k = 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Expanded {
    /// Value.
    pub value: f64,
    /// Standard error.
    pub std_error: f64,
    /// Expanded uncertainty, k = 2.
    pub u: f64,
}

impl Expanded {
    fn new(value: f64, std_error: f64) -> Self {
        Self {
            value,
            std_error,
            u: 2.0 * std_error,
        }
    }
}

/// One record of a rate. A record is identified by its file and its record id: records of
/// two files with the same ids are different records.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReducedRecord {
    /// The file it came from.
    pub file: String,
    /// Record number.
    pub record: u64,
    /// Record id as written.
    pub id: String,
    /// θm (degrees).
    pub angle_deg: f64,
    /// Spin rate (Hz).
    pub spin_hz: f64,
    /// Sample rate (Hz).
    pub fs_hz: f64,
    /// Samples.
    pub samples: usize,
    /// The reductions.
    pub reduction: RecordReduction,
    /// Lag behind the roll reference (sign of sin θm corrected), if measured.
    pub phase: Option<PhaseLag>,
    /// Samples at the low and high ADC rails.
    pub at_rails: [usize; 2],
}

/// The per-rate table row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RateRow {
    /// Rate (Hz).
    pub spin_hz: f64,
    /// Records.
    pub n: usize,
    /// Sf_avg (inclined sensor).
    pub sf_avg: Option<Estimate>,
    /// Sf_amp.
    pub sf_amp: Estimate,
    /// R with U (inclined sensor).
    pub ratio: Option<Expanded>,
    /// Lag behind the roll reference (degrees) with U, if measured.
    pub phase_lag_deg: Option<Expanded>,
}

/// Records of a rate with samples at the ADC rails, as `(file, record id)`.
pub type ClippedRecords = Vec<(String, String)>;

/// One rate's calibration (the single-rate object of the JSON contract).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RateCalibration {
    /// Rate (Hz).
    pub spin_hz: f64,
    /// The table row.
    pub row: RateRow,
    /// Records left out of the amplitude line for samples at the ADC rails.
    pub clipped_left_out: ClippedRecords,
    /// Records with samples at the ADC rails that stayed in the amplitude line (kept with
    /// [`ClippedAmplitudes::Keep`], or because too few records would remain).
    pub clipped_kept: ClippedRecords,
    /// Per-record reductions.
    pub reductions: Vec<ReducedRecord>,
    /// The records calibrated.
    pub records: Vec<CalRecord>,
    /// The calibration.
    pub calibration: Calibration,
}

/// Everything [`analyze_recording`] returns.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordedAnalysis {
    /// Per rate, ascending.
    pub rates: Vec<RateCalibration>,
    /// The frequency analysis (inclined sensor; `None` for an orthogonal one).
    pub frequency: Option<RateAnalysis>,
    /// The pooled calibration (with [`Pooling::AlsoPooled`]).
    pub pooled: Option<Calibration>,
    /// Warnings and notes.
    pub warnings: Vec<Warning>,
    /// The verdict the frequency analysis gave, when it was withheld for a level change
    /// ([`LevelChange::Withhold`]); the analysis' own verdict is then `undecided`.
    pub withheld_verdict: Option<rate_models::Verdict>,
}

/// A quantity of a rate's calibration.
type Getter = fn(&Calibration) -> Option<Estimate>;

/// One calibrated set of records that the level check compares with the others: what it
/// is (a rate, or a file at a rate, with its records) and its calibration.
struct LevelSet {
    label: String,
    cal: Calibration,
}

/// The largest change of the bias or of Sf_avg between two of `sets`, as a warning if it
/// exceeds [`LEVEL_CHANGE_SE`] combined standard errors, naming both (`between`: "rates",
/// "files at one rate").
fn level_change_between(sets: &[LevelSet], between: &str) -> Option<Warning> {
    let quantities: [(&str, Getter); 2] =
        [("bias", |c| Some(c.bias)), ("Sf_avg", |c| c.sf_average)];
    let mut worst: Option<(f64, &str, usize, usize, Estimate, Estimate)> = None;
    for (name, get) in quantities {
        for i in 0..sets.len() {
            for j in i + 1..sets.len() {
                let (Some(a), Some(b)) = (get(&sets[i].cal), get(&sets[j].cal)) else {
                    continue;
                };
                let se = a.std_error.hypot(b.std_error);
                let z = (a.value - b.value).abs() / se;
                if se > 0.0 && z.is_finite() && worst.as_ref().is_none_or(|w| z > w.0) {
                    worst = Some((z, name, i, j, a, b));
                }
            }
        }
    }
    let (z, name, i, j, a, b) = worst.filter(|w| w.0 > LEVEL_CHANGE_SE)?;
    let text = format!(
        "{name} changes between {between}: {} ± {} for {} but {} ± {} for {}, {} standard \
         errors apart (more than {LEVEL_CHANGE_SE}); a roll-off or a mount error changes \
         neither: are these two sensors, or did the sensor drift? The verdict is \
         withheld; if the files come from one sensor in one state, confirm with ",
        input::rounded(a.value),
        input::rounded(a.std_error),
        sets[i].label,
        input::rounded(b.value),
        input::rounded(b.std_error),
        sets[j].label,
        input::rounded(z)
    );
    Some(Warning {
        code: WarningCode::LevelChange,
        message: WarningText::Worded(Message::from(text).switch(Opt::AcceptLevelChange)),
    })
}

/// The level check between rates: each rate's bias and Sf_avg.
fn level_change_warning(rates: &[RateCalibration]) -> Option<Warning> {
    let files = |rc: &RateCalibration| {
        let mut f: Vec<&str> = rc.reductions.iter().map(|r| r.file.as_str()).collect();
        f.dedup();
        f.join(", ")
    };
    let sets: Vec<LevelSet> = rates
        .iter()
        .map(|rc| LevelSet {
            label: format!(
                "the rate {} Hz ({}, records {})",
                input::rounded(rc.spin_hz),
                files(rc),
                record_list(&rc.reductions)
            ),
            cal: rc.calibration.clone(),
        })
        .collect();
    level_change_between(&sets, "rates")
}

/// The level check between the files of one rate: at each rate whose records come from
/// several files, each file with at least [`MIN_FILE_RECORDS`] records is calibrated on
/// its own, and their bias and Sf_avg are compared (two sensors recorded at the same rate
/// are otherwise one rate's records).
fn file_level_warning(rates: &[RateCalibration], cfg: &RecordedConfig) -> Option<Warning> {
    rates.iter().find_map(|rc| {
        let mut files: Vec<&str> = rc.reductions.iter().map(|r| r.file.as_str()).collect();
        files.sort_unstable();
        files.dedup();
        let sets: Vec<LevelSet> = files
            .iter()
            .filter_map(|&file| {
                let idx: Vec<usize> = (0..rc.reductions.len())
                    .filter(|&i| rc.reductions[i].file == file)
                    .collect();
                if idx.len() < MIN_FILE_RECORDS {
                    return None;
                }
                let records: Vec<CalRecord> = idx.iter().map(|&i| rc.records[i]).collect();
                let reductions: Vec<ReducedRecord> =
                    idx.iter().map(|&i| rc.reductions[i].clone()).collect();
                let (ccfg, _) = records_config(&records, &[], cfg);
                let cal = calib::calibrate_with(&records, &ccfg, &cfg.robust).ok()?;
                Some(LevelSet {
                    label: format!(
                        "{file} at {} Hz (records {})",
                        input::rounded(rc.spin_hz),
                        record_list(&reductions)
                    ),
                    cal,
                })
            })
            .collect();
        (sets.len() >= 2)
            .then(|| level_change_between(&sets, "files at one rate"))
            .flatten()
    })
}

/// The warning for clipped records that could not be left out of their rate's amplitude
/// line (under [`ClippedAmplitudes::LeaveOut`]): the verdict would rest on them.
fn clipped_kept_warning(rates: &[RateCalibration], mode: ClippedAmplitudes) -> Option<Warning> {
    if mode == ClippedAmplitudes::Keep {
        return None;
    }
    let kept: Vec<String> = rates
        .iter()
        .filter(|r| !r.clipped_kept.is_empty())
        .map(|r| {
            format!(
                "{} Hz: {}",
                input::rounded(r.spin_hz),
                by_file(&r.clipped_kept)
            )
        })
        .collect();
    (!kept.is_empty()).then(|| Warning {
        code: WarningCode::AdcRails,
        message: WarningText::Worded(
            Message::from(format!(
                "records with samples at the ADC rails could not be left out of the amplitude \
                 line, too few records would remain ({}); the verdict is withheld: record them \
                 with more headroom, or give ",
                kept.join("; ")
            ))
            .switch(Opt::KeepClipped)
            .text(" to use them as they are"),
        ),
    })
}

/// The record ids of a rate, as `0–11` when they run consecutively, else listed.
fn record_list(reductions: &[ReducedRecord]) -> String {
    let ids: Vec<&str> = reductions.iter().map(|r| r.id.as_str()).collect();
    let nums: Vec<u64> = reductions.iter().map(|r| r.record).collect();
    let consecutive = nums.windows(2).all(|w| w[1] == w[0] + 1)
        && reductions.iter().all(|r| r.id == r.record.to_string());
    match (ids.first(), ids.last()) {
        (Some(a), Some(b)) if ids.len() > 2 && consecutive => format!("{a}–{b}"),
        _ => ids.join(", "),
    }
}

/// What becomes of the records at the ADC rails, after the rails warning.
fn clipped_fate(mode: ClippedAmplitudes) -> Message {
    match mode {
        ClippedAmplitudes::LeaveOut => Message::from(
            "; they are left out of the amplitude line (and so of R and the verdict) where 3 \
             records remain, as the per-rate table says: ",
        )
        .switch(Opt::KeepClipped)
        .text(" keeps them"),
        ClippedAmplitudes::Keep => Message::from("; they are kept (")
            .switch(Opt::KeepClipped)
            .text(")"),
    }
}

/// Replaces the analysis' verdict by `undecided` with the reason `why` (a warning's
/// sentence, spelled as the documents spell options: [`Flags`]) and returns the verdict
/// it had.
fn withhold(f: &mut RateAnalysis, why: Option<&Message>) -> rate_models::Verdict {
    // Built from the verdict it replaces (its fields are public), so that a field the
    // frequency analysis adds keeps a value.
    let mut undecided = f.verdict.clone();
    undecided.explanation = rate_models::Explanation::Undecided;
    undecided.model = None;
    undecided.reason = rate_models::VerdictReason::Withheld {
        because: why.map(|m| m.spelled(&Flags)).unwrap_or_default(),
    };
    undecided.evidence = None;
    undecided.rescaled = false;
    undecided.lrt = None;
    f.verdict_without_rescaling = None;
    f.rescaled_verdict = None;
    std::mem::replace(&mut f.verdict, undecided)
}

/// Group indices of `rates` by rate (see the module docs); groups by ascending rate, each
/// in input order.
pub fn group_by_rate(rates: &[f64], tolerance: f64) -> Vec<Vec<usize>> {
    let mut idx: Vec<usize> = (0..rates.len()).collect();
    idx.sort_by(|&a, &b| rates[a].total_cmp(&rates[b]));
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut first = f64::NAN;
    for i in idx {
        let f = rates[i];
        match groups.last_mut() {
            Some(g) if (f - first).abs() <= tolerance * first => g.push(i),
            _ => {
                first = f;
                groups.push(vec![i]);
            }
        }
    }
    // Within a rate, records keep their order in the input.
    for g in &mut groups {
        g.sort_unstable();
    }
    groups
}

pub(crate) fn wrap(x: f64) -> f64 {
    let w = x - TAU * (x / TAU).round();
    if w <= -PI { w + TAU } else { w }
}

/// Weighted circular mean of lags with the Birge-inflated standard error.
fn combine_phase(lags: &[(f64, f64)]) -> Option<(f64, f64)> {
    if lags.is_empty() {
        return None;
    }
    let (mut c, mut s, mut sw) = (0.0, 0.0, 0.0);
    for &(l, se) in lags {
        let w = 1.0 / (se * se);
        c += w * l.cos();
        s += w * l.sin();
        sw += w;
    }
    let mean = s.atan2(c);
    let mut se = 1.0 / sw.sqrt();
    if lags.len() > 1 {
        let chi2: f64 = lags
            .iter()
            .map(|&(l, e)| (wrap(l - mean) / e).powi(2))
            .sum();
        se *= (chi2 / (lags.len() - 1) as f64).sqrt().max(1.0);
    }
    Some((mean, se))
}

/// Rails of the data under `cfg`: `(low, high)`, each if the data touch it.
type Rails = Option<(Option<f64>, Option<f64>)>;

/// Rails of the data under `cfg`.
fn rails(records: &[ReadRecord], cfg: AdcRails) -> Rails {
    match cfg {
        AdcRails::Off => None,
        AdcRails::Known { min, max } => Some((Some(min), Some(max))),
        AdcRails::Detect => {
            let (mut lo, mut hi, mut integer) = (f64::INFINITY, f64::NEG_INFINITY, true);
            for r in records.iter().filter(|r| r.samples > 0) {
                lo = lo.min(r.output.min);
                hi = hi.max(r.output.max);
                integer &= r.output.integer;
            }
            if !integer {
                return None;
            }
            let top = (8..=16)
                .map(|b| f64::from((1u32 << b) - 1))
                .find(|&t| t == hi);
            let bottom = (lo == 0.0).then_some(0.0);
            (top.is_some() || bottom.is_some()).then_some((bottom, top))
        }
    }
}

/// Samples of `r` at the low and high rails: at or beyond known rails; at detected rails
/// (the extremes of all records), the samples at the record's own extreme where it is the
/// rail.
fn rail_counts(r: &ReadRecord, rail: Rails, cfg: AdcRails) -> [usize; 2] {
    let o = &r.output;
    match (rail, cfg) {
        (None, _) | (_, AdcRails::Off) => [0, 0],
        (Some(_), AdcRails::Known { .. }) => o.at_known,
        (Some((lo, hi)), AdcRails::Detect) => [
            lo.map_or(0, |lo| if o.min <= lo { o.at_min } else { 0 }),
            hi.map_or(0, |hi| if o.max >= hi { o.at_max } else { 0 }),
        ],
    }
}

fn rails_warning(records: &[ReadRecord], counts: &[[usize; 2]], rail: Rails) -> Option<Warning> {
    let clipped: Vec<(String, String)> = counts
        .iter()
        .zip(records)
        .filter(|(c, _)| **c != [0, 0])
        .map(|(c, r)| {
            (
                r.file.display().to_string(),
                format!("{} ({} low, {} high)", r.name(), c[0], c[1]),
            )
        })
        .collect();
    if clipped.is_empty() {
        return None;
    }
    let (lo, hi) = rail.unwrap_or((None, None));
    let show = |v: Option<f64>| v.map_or("-".to_owned(), |v| v.to_string());
    Some(Warning {
        code: WarningCode::AdcRails,
        message: WarningText::Worded(
            format!(
                "samples at the ADC rails ({} / {}) in {} record(s): {}; clipped records bias \
                 both the average and the amplitude",
                show(lo),
                show(hi),
                clipped.len(),
                by_file(&clipped)
            )
            .into(),
        ),
    })
}

/// `(file, item)` pairs as `file: records a, b; file2: records c`.
fn by_file(items: &[(String, String)]) -> String {
    let mut out: Vec<(String, Vec<&str>)> = Vec::new();
    for (f, item) in items {
        match out.iter_mut().find(|(g, _)| g == f) {
            Some((_, v)) => v.push(item),
            None => out.push((f.clone(), vec![item])),
        }
    }
    out.iter()
        .map(|(f, v)| format!("{f} record(s) {}", v.join(", ")))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Whether each record has samples at the rails of `adc_rails`.
pub fn clipped_records(records: &[ReadRecord], adc_rails: AdcRails) -> Vec<bool> {
    let rail = rails(records, adc_rails);
    records
        .iter()
        .map(|r| rail_counts(r, rail, adc_rails) != [0, 0])
        .collect()
}

/// The amplitude-line policy of a one-rate calibration under `mode`: with no amplitude
/// outlier policy, the clipped records are left out (`Manual`, 1-based) when 3 records at 2
/// distinct |sin θm| remain. Returns the configuration and the 0-based indices left out.
pub fn leave_out_clipped(
    records: &[CalRecord],
    clipped: &[bool],
    calibration: &CalibrationConfig,
    mode: ClippedAmplitudes,
) -> (CalibrationConfig, Vec<usize>) {
    let cfg = RecordedConfig {
        calibration: calibration.clone(),
        zero_angle_amplitudes: ZeroAngleAmplitudes::Keep,
        clipped_amplitudes: mode,
        ..RecordedConfig::new(calibration.geometry)
    };
    records_config(records, clipped, &cfg)
}

/// The ADC-rails check of [`analyze_recording`] on any time series (a single-rate one
/// too): samples at the rails of `adc_rails`, with the counts per record.
pub fn adc_rails_warning(records: &[ReadRecord], adc_rails: AdcRails) -> Option<Warning> {
    let rail = rails(records, adc_rails);
    let counts: Vec<[usize; 2]> = records
        .iter()
        .map(|r| rail_counts(r, rail, adc_rails))
        .collect();
    rails_warning(records, &counts, rail)
}

/// The angle and mount checks of [`analyze_recording`] on any data (a reduced table or a
/// single-rate time series too): every angle within ±2π (radians?), and an inclined
/// sensor's mount angle below 2° (radians?).
pub fn input_warnings(angles_deg: &[f64], geometry: SensorGeometry) -> Vec<Warning> {
    let mut warnings = Vec::new();
    let angles = angles_deg;
    if let Some(amax) = input::radians_suspected(angles) {
        warnings.push(Warning {
            code: WarningCode::AnglesLookLikeRadians,
            message: WarningText::AnglesLookLikeRadians { largest: amax },
        });
    }
    if let SensorGeometry::Inclined { mount_deg } = geometry
        && mount_deg.abs() < 2.0
    {
        warnings.push(Warning {
            code: WarningCode::MountLooksLikeRadians,
            message: WarningText::MountLooksLikeRadians { mount_deg },
        });
    }
    warnings
}

/// The orthogonal-sensor check of [`analyze_recording`]: an orthogonal sensor's averages do
/// not depend on cos θm, so a slope with `p < alpha` suggests an inclined sensor. The
/// message starts with `prefix` (a rate or a file).
pub fn orthogonal_slope_warning(
    records: &[CalRecord],
    fit: &FitConfig,
    alpha: f64,
    prefix: &str,
) -> Option<Warning> {
    let x: Vec<f64> = records
        .iter()
        .map(|r| r.angle_deg.to_radians().cos())
        .collect();
    let y: Vec<f64> = records.iter().map(|r| r.average).collect();
    let fit = ols::fit_line(&x, &y, fit).ok()?;
    let p = fit.pvalues[1];
    (p.is_finite() && p < alpha).then(|| Warning {
        code: WarningCode::OrthogonalSlope,
        message: WarningText::OrthogonalSlope {
            subject: prefix.to_owned(),
            slope: fit.params[1],
            p_value: p,
        },
    })
}

fn check_config(cfg: &RecordedConfig) -> Result<(), RecordedError> {
    if !(cfg.rate_tolerance.is_finite() && cfg.rate_tolerance >= 0.0 && cfg.rate_tolerance < 0.5) {
        return Err(RecordedError::Config(format!(
            "rate tolerance {}: expected a relative tolerance in [0, 0.5), such as 0.01",
            cfg.rate_tolerance
        )));
    }
    if let Some(f) = cfg.spin_hz
        && !(f.is_finite() && f > 0.0)
    {
        return Err(RecordedError::Config(format!(
            "spin rate {f}: expected a finite number > 0 (Hz)"
        )));
    }
    if let Some(o) = cfg.roll_offset_deg
        && !o.is_finite()
    {
        return Err(RecordedError::Config(format!(
            "roll offset {o}: expected a finite angle in degrees"
        )));
    }
    Ok(())
}

/// The calibration options of one set of records (`clipped`: whether each has samples at
/// the ADC rails), and the indices of the clipped records left out. With no amplitude
/// outlier policy, the amplitude line leaves out the records at θm = 0° or 180° under
/// [`ZeroAngleAmplitudes::LeaveOut`] and the clipped ones under
/// [`ClippedAmplitudes::LeaveOut`], as long as 3 records remain.
fn records_config(
    records: &[CalRecord],
    clipped: &[bool],
    cfg: &RecordedConfig,
) -> (CalibrationConfig, Vec<usize>) {
    let mut c = cfg.calibration.clone();
    if c.amplitude_outliers != OutlierPolicy::None {
        return (c, Vec::new());
    }
    let zero = |r: &CalRecord| {
        cfg.zero_angle_amplitudes == ZeroAngleAmplitudes::LeaveOut
            && r.angle_deg.to_radians().sin().abs() < 1e-9
    };
    let clip = |i: usize| {
        cfg.clipped_amplitudes == ClippedAmplitudes::LeaveOut && clipped.get(i) == Some(&true)
    };
    let mut out: Vec<usize> = (0..records.len())
        .filter(|&i| zero(&records[i]) || clip(i))
        .collect();
    // The amplitude line needs 3 records at 2 distinct |sin θm| at least.
    let fits = |out: &[usize]| {
        let mut s: Vec<i64> = (0..records.len())
            .filter(|i| !out.contains(i))
            .map(|i| (records[i].angle_deg.to_radians().sin().abs() * 1e9).round() as i64)
            .collect();
        s.sort_unstable();
        let n = s.len();
        s.dedup();
        n >= 3 && s.len() >= 2
    };
    if !fits(&out) {
        out.retain(|&i| !clip(i));
    }
    if out.is_empty() || !fits(&out) {
        return (c, Vec::new());
    }
    let left_clipped = out.iter().copied().filter(|&i| clip(i)).collect();
    c.amplitude_outliers = OutlierPolicy::Manual(out.iter().map(|i| i + 1).collect());
    (c, left_clipped)
}

/// Calibrate a recording rate by rate and run the frequency analysis (module docs): each
/// record checked and reduced ([`ReadRecord::new`]), then [`analyze_read`].
///
/// # Errors
/// As [`analyze_read`].
pub fn analyze_recording(
    records: &[SeriesRecord],
    cfg: &RecordedConfig,
) -> Result<RecordedAnalysis, RecordedError> {
    let spec = ReadSpec::of(cfg);
    let read: Vec<ReadRecord> = records.iter().map(|r| ReadRecord::new(r, &spec)).collect();
    analyze_read(&read, cfg)
}

/// Calibrate a recording read and reduced record by record under [`ReadSpec::of`] `cfg`
/// (module docs).
///
/// # Errors
/// [`RecordedError`]: a spin rate given while the records have their own, a record without
/// a rate, non-uniform times (naming the line), a record that cannot be reduced, a rate
/// that cannot be calibrated, an invalid option.
pub fn analyze_read(
    records: &[ReadRecord],
    cfg: &RecordedConfig,
) -> Result<RecordedAnalysis, RecordedError> {
    check_config(cfg)?;
    if records.is_empty() {
        return Err(RecordedError::NoRecords);
    }
    let mut warnings = Vec::new();
    let spins = spin_rates(records, cfg)?;
    record::spin_checks(records)?;
    // Sanity checks on the input.
    let angles: Vec<f64> = records.iter().map(|r| r.angle_deg).collect();
    warnings.extend(input_warnings(&angles, cfg.calibration.geometry));
    let rail = rails(records, cfg.adc_rails);
    // Every record's reductions.
    let mut reduced = Vec::with_capacity(records.len());
    for (r, &spin_hz) in records.iter().zip(&spins) {
        reduced.push(reduced_record(r, spin_hz, rail, cfg)?);
    }
    let counts: Vec<[usize; 2]> = reduced.iter().map(|x| x.at_rails).collect();
    warnings.extend(rails_warning(records, &counts, rail).map(|mut w| {
        if let WarningText::Worded(m) = &mut w.message {
            *m = std::mem::take(m).then(clipped_fate(cfg.clipped_amplitudes));
        }
        w
    }));
    // Per rate.
    let groups = group_by_rate(&spins, cfg.rate_tolerance);
    let rate_cx = RateContext {
        spins: &spins,
        reduced: &reduced,
        has_roll: records.iter().any(|r| r.has_roll),
        n_rates: groups.len(),
        cfg,
    };
    let mut rates = Vec::with_capacity(groups.len());
    for g in &groups {
        rates.push(calibrate_rate(g, &rate_cx, &mut warnings)?);
    }
    warnings.extend(one_rate_warning(&rates));
    let level = level_change_warning(&rates).or_else(|| file_level_warning(&rates, cfg));
    let mut frequency = frequency_analysis(&rates, cfg, &mut warnings)?;
    let pooled = pooled_calibration(&rates, cfg)?;
    let mut withheld_verdict = None;
    if let Some(w) = level {
        if cfg.level_change == LevelChange::Withhold
            && let Some(f) = frequency.as_mut()
        {
            withheld_verdict = Some(withhold(f, w.message.worded()));
        }
        warnings.push(w);
    }
    if let Some(w) = clipped_kept_warning(&rates, cfg.clipped_amplitudes) {
        if let Some(f) = frequency.as_mut()
            && withheld_verdict.is_none()
        {
            withheld_verdict = Some(withhold(f, w.message.worded()));
        }
        warnings.push(w);
    }
    Ok(RecordedAnalysis {
        rates,
        frequency,
        pooled,
        warnings,
        withheld_verdict,
    })
}

/// The spin rate of every record: the one given (`cfg.spin_hz`) or the record's own, never
/// both; each finite and > 0.
fn spin_rates(records: &[ReadRecord], cfg: &RecordedConfig) -> Result<Vec<f64>, RecordedError> {
    let mut spins = Vec::with_capacity(records.len());
    for r in records {
        let file = r.file.display().to_string();
        match (cfg.spin_hz, r.spin_hz) {
            (Some(given), Some(found)) => {
                return Err(RecordedError::SpinHzConflict {
                    file,
                    given,
                    found,
                    line: r.first_line,
                });
            }
            (Some(s), None) | (None, Some(s)) => {
                if !(s.is_finite() && s > 0.0) {
                    return Err(RecordedError::Config(format!(
                        "{file}:{}: spin frequency {s} Hz: expected a finite number > 0",
                        r.first_line
                    )));
                }
                spins.push(s);
            }
            (None, None) => {
                return Err(RecordedError::NoSpinRate {
                    file,
                    line: r.first_line,
                    record: r.name(),
                });
            }
        }
    }
    Ok(spins)
}

/// A record's reductions at its spin rate (level and amplitude of `cfg`), its lag behind
/// the roll reference, and its samples at the ADC rails.
fn reduced_record(
    r: &ReadRecord,
    spin_hz: f64,
    rail: Rails,
    cfg: &RecordedConfig,
) -> Result<ReducedRecord, RecordedError> {
    let file = r.file.display().to_string();
    let checks = r.checks.as_ref();
    let (Some(fs), Some(reduced)) = (
        checks.and_then(|c| c.rate.as_ref().ok()).map(|t| t.fs),
        checks.and_then(|c| c.reduced.as_ref()),
    ) else {
        return Err(RecordedError::Reduce {
            at: format!("{file}:{}: record {}", r.first_line, r.name()),
            error: "the record was not checked at a spin rate".into(),
        });
    };
    let fail = |error: Message| RecordedError::Reduce {
        at: format!(
            "{file}:{}: record {} ({} samples at {} Hz, spin {} Hz): cannot reduce with {},{}",
            r.first_line,
            r.name(),
            r.samples,
            input::rounded(fs),
            input::rounded(spin_hz),
            cfg.level,
            cfg.amplitude
        ),
        error,
    };
    let reduced = reduced.as_ref().map_err(|e| fail(with_hint(e)))?;
    Ok(ReducedRecord {
        file,
        record: r.record,
        id: r.id.clone(),
        angle_deg: r.angle_deg,
        spin_hz,
        fs_hz: fs,
        samples: r.samples,
        reduction: reduced.reduction.clone(),
        phase: reduced.phase.clone(),
        at_rails: rail_counts(r, rail, cfg.adc_rails),
    })
}

/// A reduction error's message, with the options to check when it is about the spin or
/// sample rate.
pub fn with_hint(e: &ReduceError) -> Message {
    match e {
        ReduceError::InvalidFrequency { .. } | ReduceError::TooFewSamples { .. } => {
            Message::from(format!("{e}; check "))
                .option(Opt::SpinHz)
                .text(" (or the spin_hz column) and ")
                .option(Opt::TimeUnit)
        }
        _ => Message::from(e.to_string()),
    }
}

/// What every rate's calibration shares: the records' spin rates and reductions, whether
/// any record has a roll reference, the number of rates and the options.
struct RateContext<'a> {
    spins: &'a [f64],
    reduced: &'a [ReducedRecord],
    has_roll: bool,
    n_rates: usize,
    cfg: &'a RecordedConfig,
}

/// Calibrate the records of one rate (indices `g`): the rate is the mean of their spin
/// rates, Σ fᵢ / n; the phase lag is the combination of their significant lags. Pushes the
/// rate's warnings (robust IRLS not converged, no phase lag, orthogonal slope).
fn calibrate_rate(
    g: &[usize],
    cx: &RateContext<'_>,
    warnings: &mut Vec<Warning>,
) -> Result<RateCalibration, RecordedError> {
    let cfg = cx.cfg;
    let spin_hz = g.iter().map(|&i| cx.spins[i]).sum::<f64>() / g.len() as f64;
    let recs: Vec<ReducedRecord> = g.iter().map(|&i| cx.reduced[i].clone()).collect();
    let cal_records: Vec<CalRecord> = recs
        .iter()
        .map(|r| CalRecord::from_reduction(r.angle_deg, &r.reduction))
        .collect();
    let clipped: Vec<bool> = recs.iter().map(|r| r.at_rails != [0, 0]).collect();
    let (ccfg, left) = records_config(&cal_records, &clipped, cfg);
    let name = |i: usize| (recs[i].file.clone(), recs[i].id.clone());
    let clipped_left_out = left.iter().map(|&i| name(i)).collect();
    let clipped_kept = (0..recs.len())
        .filter(|&i| clipped[i] && !left.contains(&i))
        .map(name)
        .collect();
    let cal = calib::calibrate_with(&cal_records, &ccfg, &cfg.robust).map_err(|error| {
        RecordedError::Calibrate {
            spin_hz,
            n: g.len(),
            error: Box::new(error),
        }
    })?;
    let unconverged = cal.robust_unconverged();
    if !unconverged.is_empty() {
        warnings.push(robust_warning(
            spin_hz,
            unconverged,
            cfg.robust.config.maxiter,
        ));
    }
    let lags: Vec<(f64, f64)> = recs
        .iter()
        .filter_map(|r| r.phase.as_ref().map(|p| (p.lag_rad, p.se_rad)))
        .collect();
    let phase = combine_phase(&lags);
    if cx.has_roll && phase.is_none() {
        warnings.push(no_phase_warning(spin_hz));
    }
    let row = rate_row(spin_hz, g.len(), &cal, phase);
    if cfg.calibration.geometry == SensorGeometry::Orthogonal {
        warnings.extend(orthogonal_slope_warning(
            &cal_records,
            &cfg.calibration.fit,
            0.05 / cx.n_rates as f64,
            &format!("rate {spin_hz:.4} Hz"),
        ));
    }
    Ok(RateCalibration {
        spin_hz,
        row,
        clipped_left_out,
        clipped_kept,
        reductions: recs,
        records: cal_records,
        calibration: cal,
    })
}

/// The table row of one rate: its Sf's, R with U = 2·se and the phase lag (radians in,
/// degrees out) with U.
fn rate_row(spin_hz: f64, n: usize, cal: &Calibration, phase: Option<(f64, f64)>) -> RateRow {
    RateRow {
        spin_hz,
        n,
        sf_avg: cal.sf_average,
        sf_amp: cal.sf_amplitude,
        ratio: cal
            .ratio
            .map(|r| Expanded::new(r.ratio.value, r.ratio.std_error)),
        phase_lag_deg: phase.map(|(m, s)| Expanded::new(m.to_degrees(), s.to_degrees())),
    }
}

/// The warning for a rate whose robust IRLS fit of the `lines` did not converge.
fn robust_warning(spin_hz: f64, lines: Vec<&'static str>, max_iter: usize) -> Warning {
    Warning {
        code: WarningCode::RobustNotConverged,
        message: WarningText::RobustNotConverged {
            spin_hz,
            lines,
            max_iter,
        },
    }
}

/// The warning for a rate without a phase lag although the recording has a roll reference.
fn no_phase_warning(spin_hz: f64) -> Warning {
    Warning {
        code: WarningCode::NoPhase,
        message: WarningText::NoPhase { spin_hz },
    }
}

/// The warning that a joint (b, Sf, θ2) fit at one spin rate cannot tell a roll-off from
/// a mount error.
fn one_rate_warning(rates: &[RateCalibration]) -> Option<Warning> {
    let [only] = rates else { return None };
    let j = only.calibration.joint_mount.as_ref()?;
    Some(Warning {
        code: WarningCode::OneRateJointFit,
        message: WarningText::OneRateJointFit {
            mount_deg: j.mount_deg.value,
            std_error: j.mount_deg.std_error,
        },
    })
}

/// The frequency analysis of an inclined sensor's rates (`None` for an orthogonal sensor,
/// or when no rate has a ratio with a standard error). Pushes a warning for each rate
/// left out.
fn frequency_analysis(
    rates: &[RateCalibration],
    cfg: &RecordedConfig,
    warnings: &mut Vec<Warning>,
) -> Result<Option<RateAnalysis>, RecordedError> {
    let SensorGeometry::Inclined { mount_deg } = cfg.calibration.geometry else {
        return Ok(None);
    };
    let points = rate_points(rates, cfg, warnings)?;
    let rm = RateModelConfig {
        nominal_mount_deg: mount_deg,
        phase_offset_rad: cfg
            .roll_offset_deg
            .map(f64::to_radians)
            .or(cfg.rate_models.phase_offset_rad),
        ..cfg.rate_models.clone()
    };
    if points.is_empty() {
        Ok(None)
    } else {
        Ok(Some(
            rate_models::analyze(&points, &rm).map_err(|e| RecordedError::Config(e.to_string()))?,
        ))
    }
}

/// The frequency analysis' points, one per rate whose ratio has a standard error: the
/// phase lags unwrapped in ascending rate order (lᵢ = lᵢ₋₁ + wrap(lᵢ − lᵢ₋₁)); under
/// [`RatioUncertainty::TEquivalent`] se · t(level, df) / z(level).
fn rate_points(
    rates: &[RateCalibration],
    cfg: &RecordedConfig,
    warnings: &mut Vec<Warning>,
) -> Result<Vec<RatePoint>, RecordedError> {
    let level = cfg.calibration.fit.conf_level;
    let z = Normal::standard().inverse_cdf(0.5 + level / 2.0);
    let mut points = Vec::new();
    let mut prev: Option<f64> = None;
    // `rates` is in ascending rate order, as the phase unwrapping needs.
    for rc in rates {
        let row = &rc.row;
        let df = rc.calibration.ratio.map_or(f64::INFINITY, |r| r.ratio.df);
        let Some(r) = row
            .ratio
            .filter(|r| r.std_error > 0.0 && r.std_error.is_finite())
        else {
            warnings.push(rate_left_out_warning(row));
            continue;
        };
        let phase = row.phase_lag_deg.filter(|p| p.std_error > 0.0).map(|p| {
            let mut l = p.value.to_radians();
            if let Some(q) = prev {
                l = q + wrap(l - q);
            }
            prev = Some(l);
            (l, p.std_error.to_radians())
        });
        let se = match cfg.ratio_uncertainty {
            RatioUncertainty::TEquivalent if df.is_finite() && df > 0.0 => {
                let q =
                    ols::t_quantile_two_sided(level, df).map_err(|e| RecordedError::Calibrate {
                        spin_hz: row.spin_hz,
                        n: row.n,
                        error: Box::new(calib::CalibError::Undefined(e.to_string())),
                    })?;
                r.std_error * q / z
            }
            _ => r.std_error,
        };
        points.push(match phase {
            Some((l, s)) => RatePoint::with_phase(row.spin_hz, r.value, se, l, s),
            None => RatePoint::gain(row.spin_hz, r.value, se),
        });
    }
    Ok(points)
}

/// The warning for a rate left out of the frequency analysis (its ratio has no standard
/// error).
fn rate_left_out_warning(row: &RateRow) -> Warning {
    Warning {
        code: WarningCode::RateLeftOut,
        message: WarningText::RateLeftOut {
            spin_hz: row.spin_hz,
            n: row.n,
        },
    }
}

/// The calibration of all rates' records together (with [`Pooling::AlsoPooled`]).
fn pooled_calibration(
    rates: &[RateCalibration],
    cfg: &RecordedConfig,
) -> Result<Option<Calibration>, RecordedError> {
    match cfg.pooling {
        Pooling::PerRate => Ok(None),
        Pooling::AlsoPooled => {
            let all: Vec<CalRecord> = rates.iter().flat_map(|r| r.records.clone()).collect();
            let clipped: Vec<bool> = rates
                .iter()
                .flat_map(|r| r.reductions.iter().map(|x| x.at_rails != [0, 0]))
                .collect();
            let (ccfg, _) = records_config(&all, &clipped, cfg);
            Ok(Some(
                calib::calibrate_with(&all, &ccfg, &cfg.robust).map_err(|error| {
                    RecordedError::CalibratePooled {
                        n: all.len(),
                        error: Box::new(error),
                    }
                })?,
            ))
        }
    }
}
