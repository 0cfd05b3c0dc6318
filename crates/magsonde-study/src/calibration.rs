//! Calibration of one data set (`magsonde calibrate`): the `--reduce`
//! names, the reduction of a time series record by record, and the checks of
//! data no calibration can use. The calibration itself is
//! `magsonde_est::calib::calibrate`; `magsonde_report::calibration` renders
//! the readable report.

mod request;

pub use request::{CalibrateRequest, Failure, RequestError, Sensor, Workflow, parse_latency};

use std::path::Path;

use magsonde_est::calib::{
    CalRecord, CalibError, Calibration, CalibrationConfig, SensorGeometry, calibrate_with,
};
use magsonde_est::outliers::RobustOptions;
use magsonde_est::rate_models::{self, RateAnalysis, RateModelConfig, RatePoint};
use magsonde_est::reduce::{RecordReduction, Reduction};
use serde::Serialize;

use crate::input::InputError;
use crate::options::{Message, Opt};
use crate::record::{ReadData, ReadRecord, spin_checks};
use crate::recorded::{
    AdcRails, Warning, adc_rails_warning, clipped_records, input_warnings, orthogonal_slope_warning,
};

macro_rules! err {
    ($($t:tt)*) => { InputError { message: format!($($t)*).into() } };
}

macro_rules! bail {
    ($($t:tt)*) => { return Err(err!($($t)*)) };
}

/// The level and amplitude methods of a time series (`--reduce`): one name
/// (the amplitude method paired with its natural level: `mean`/`p2p` → mean + p2p,
/// `midrange` → midrange + p2p, `rms` → mean + rms, `mean_all` → mean_all + p2p,
/// `sine3`/`sine4` for both) or `LEVEL,AMPLITUDE`. The default is sine3 for both.
/// It is displayed and serialized in its canonical form: one name when both methods
/// are the same sine fit, else `LEVEL,AMPLITUDE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reductions {
    /// The level (average) method.
    pub level: Reduction,
    /// The amplitude method.
    pub amplitude: Reduction,
}

impl Default for Reductions {
    fn default() -> Self {
        Self {
            level: Reduction::Sine3,
            amplitude: Reduction::Sine3,
        }
    }
}

impl std::str::FromStr for Reductions {
    type Err = InputError;

    /// # Errors
    /// A name that is not a reduction, or a level where an amplitude belongs.
    fn from_str(s: &str) -> Result<Self, InputError> {
        let bad = |detail: String| {
            err!(
                "reduction `{s}`: {detail}; expected one of mean, midrange, p2p, rms, sine3, sine4, \
                 mean_all, or LEVEL,AMPLITUDE such as mean,p2p"
            )
        };
        let parse = |p: &str| {
            p.trim()
                .parse::<Reduction>()
                .map_err(|e| err!("reduction `{s}`: {e}, or LEVEL,AMPLITUDE such as mean,p2p"))
        };
        let (level, amplitude) = match s.split_once(',') {
            Some((l, a)) => (parse(l)?, parse(a)?),
            None => match parse(s)? {
                Reduction::Mean | Reduction::PeakToPeak => (Reduction::Mean, Reduction::PeakToPeak),
                Reduction::MeanAll => (Reduction::MeanAll, Reduction::PeakToPeak),
                Reduction::Midrange => (Reduction::Midrange, Reduction::PeakToPeak),
                Reduction::Rms => (Reduction::Mean, Reduction::Rms),
                r @ (Reduction::Sine3 | Reduction::Sine4) => (r, r),
            },
        };
        use magsonde_est::reduce::Quantity;
        if !level.produces(Quantity::Level) {
            return Err(bad(format!("`{level}` gives an amplitude, not a level")));
        }
        if !amplitude.produces(Quantity::Amplitude) {
            return Err(bad(format!(
                "`{amplitude}` gives a level, not an amplitude"
            )));
        }
        Ok(Self { level, amplitude })
    }
}

impl std::fmt::Display for Reductions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.level == self.amplitude {
            write!(f, "{}", self.level)
        } else {
            write!(f, "{},{}", self.level, self.amplitude)
        }
    }
}

impl Serialize for Reductions {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// One reduced record of a time series.
#[derive(Debug, Clone, Serialize)]
pub struct ReducedRecord {
    /// The record number in the file.
    pub record: u64,
    /// Angle θm (degrees).
    pub angle_deg: f64,
    /// Spin frequency the record was reduced at (Hz).
    pub spin_hz: f64,
    /// Sample rate from the time column (Hz).
    pub fs_hz: f64,
    /// Samples in the record.
    pub samples: usize,
    /// The level and amplitude with their standard errors.
    pub reduction: RecordReduction,
}

/// Data a calibration cannot use however it is fitted: every amplitude zero
/// (no spin signal), or a single angle (a rank-deficient design). Named here
/// so that the message says what is wrong with the file, not with a matrix.
///
/// # Errors
/// Either case, naming `file`.
pub fn check_records(file: &str, records: &[CalRecord]) -> Result<(), InputError> {
    if records.iter().all(|r| r.amplitude == 0.0) {
        bail!(
            "{file}: every amplitude is 0 ({} records); expected the amplitudes (max−min)/2 of a \
             spinning sensor, > 0 at angles with sin θm ≠ 0",
            records.len()
        );
    }
    if let Some(first) = records.first()
        && records.len() > 1
        && records.iter().all(|r| r.angle_deg == first.angle_deg)
    {
        bail!(
            "{file}: every record has angle_deg = {}; expected at least two different angles \
                 (one angle makes the design matrix rank-deficient)",
            first.angle_deg
        );
    }
    Ok(())
}

/// The reductions of every record of a time series read from `path` (checked and reduced
/// at the file's `spin_hz` or, where the file has none, at `spin_hz`, with `level` and
/// `amplitude`: [`ReadRecord::new`]).
///
/// # Errors
/// No spin frequency, a non-uniform time column, or a record the reduction
/// rejects; each message names the file and the record's line.
pub fn reduce_series(
    path: &Path,
    series: &[ReadRecord],
    spin_hz: Option<f64>,
    (level, amplitude): (Reduction, Reduction),
) -> Result<Vec<ReducedRecord>, InputError> {
    let file = path.display();
    for r in series {
        let spin_hz = match (spin_hz, r.spin_hz) {
            (Some(s), _) | (None, Some(s)) => s,
            (None, None) => {
                return Err(Message::from(format!(
                    "{file}: the time series has no spin_hz column; give the spin frequency with "
                ))
                .setting(Opt::SpinHz, "HZ")
                .into());
            }
        };
        if !(spin_hz.is_finite() && spin_hz > 0.0) {
            bail!("spin frequency {spin_hz} Hz: expected a finite number > 0");
        }
    }
    spin_checks(series)?;
    let mut out = Vec::with_capacity(series.len());
    for r in series {
        let at = |fs: f64, f: f64| {
            format!(
                "{file}:{}: record {} ({} samples at {} Hz, spin {} Hz): cannot reduce with {level},{amplitude}",
                r.first_line,
                r.name(),
                r.samples,
                crate::input::rounded(fs),
                crate::input::rounded(f)
            )
        };
        let (Some(c), Some(fs)) = (
            r.checks.as_ref(),
            r.checks
                .as_ref()
                .and_then(|c| c.rate.as_ref().ok())
                .map(|t| t.fs),
        ) else {
            bail!(
                "{file}:{}: record {}: not checked at a spin rate",
                r.first_line,
                r.name()
            );
        };
        let reduction = match &c.reduced {
            Some(Ok(x)) => x.reduction.clone(),
            Some(Err(e)) => {
                let at = format!("{}: ", at(fs, c.spin_hz));
                return Err(crate::recorded::with_hint(e).after(at).into());
            }
            None => bail!("{}: not reduced", at(fs, c.spin_hz)),
        };
        out.push(ReducedRecord {
            record: r.record,
            angle_deg: r.angle_deg,
            spin_hz: c.spin_hz,
            fs_hz: fs,
            samples: r.samples,
            reduction,
        });
    }
    Ok(out)
}

/// A data set ready to calibrate at one spin rate (`magsonde calibrate`
/// on one file): the records (reduced from a time series, or the table's
/// rows), the reductions and their methods for a time series, and the
/// sanity checks' warnings.
#[derive(Debug, Clone)]
pub struct PreparedData {
    /// One calibration record per angle.
    pub records: Vec<CalRecord>,
    /// Time series only: the per-record reductions.
    pub reductions: Option<Vec<ReducedRecord>>,
    /// Time series only: the (level, amplitude) methods.
    pub methods: Option<(Reduction, Reduction)>,
    /// The sanity checks of a recorded experiment, at one rate.
    pub warnings: Vec<Warning>,
    /// Time series only: whether each record has samples at the ADC rails.
    pub clipped: Vec<bool>,
}

/// Prepare the data read from `path` for calibration with `cfg`: reduce a
/// time series record by record with `reduce` at the file's or the given `spin_hz`, check the records, and
/// collect the warnings (angle coverage, ADC rails of a time series, the
/// orthogonal sensor's amplitude slope).
///
/// # Errors
/// A record the reduction rejects, or records no
/// calibration can use; each message names the file.
pub fn prepare_one_rate(
    path: &Path,
    data: &ReadData,
    reduce: Reductions,
    spin_hz: Option<f64>,
    cfg: &CalibrationConfig,
) -> Result<PreparedData, InputError> {
    let (records, reductions, methods) = match data {
        ReadData::Table(rows) => (rows.clone(), None, None),
        ReadData::Series(series) => {
            let Reductions { level, amplitude } = reduce;
            let reduced = reduce_series(path, series, spin_hz, (level, amplitude))?;
            let rows = reduced
                .iter()
                .map(|r| CalRecord::from_reduction(r.angle_deg, &r.reduction))
                .collect();
            (rows, Some(reduced), Some((level, amplitude)))
        }
    };
    let file = path.display().to_string();
    check_records(&file, &records)?;
    let angles: Vec<f64> = records.iter().map(|r| r.angle_deg).collect();
    let mut warnings = input_warnings(&angles, cfg.geometry);
    let mut clipped = Vec::new();
    if let ReadData::Series(series) = data {
        warnings.extend(adc_rails_warning(series, AdcRails::Detect));
        clipped = clipped_records(series, AdcRails::Detect);
    }
    if cfg.geometry == SensorGeometry::Orthogonal {
        warnings.extend(orthogonal_slope_warning(&records, &cfg.fit, 0.05, &file));
    }
    Ok(PreparedData {
        records,
        reductions,
        methods,
        warnings,
        clipped,
    })
}

/// A calibration at one spin rate.
#[derive(Debug, Clone)]
pub struct OneRateCalibration {
    /// The calibration.
    pub calibration: Calibration,
    /// An inclined sensor's time series: the frequency analysis of the one
    /// rate (verdict `undecided`, and the rate to record next).
    pub frequency: Option<RateAnalysis>,
}

/// Calibrate prepared data with `cfg` and `robust`; for an inclined
/// sensor's time series with a ratio of non-zero standard error, also the
/// frequency analysis of the one rate (`est::rate_models`), which says that
/// one rate cannot tell a roll-off from a mount error.
///
/// # Errors
/// The calibration's error.
pub fn calibrate_one_rate(
    data: &PreparedData,
    cfg: &CalibrationConfig,
    robust: &RobustOptions,
) -> Result<OneRateCalibration, CalibError> {
    let cal = calibrate_with(&data.records, cfg, robust)?;
    let frequency = match (&data.reductions, &cal.ratio, cfg.geometry) {
        (Some(red), Some(ratio), SensorGeometry::Inclined { mount_deg })
            if ratio.ratio.std_error > 0.0 && !red.is_empty() =>
        {
            let point = RatePoint::gain(red[0].spin_hz, ratio.ratio.value, ratio.ratio.std_error);
            let rm = RateModelConfig {
                nominal_mount_deg: mount_deg,
                conf_level: cfg.fit.conf_level,
                ..RateModelConfig::default()
            };
            rate_models::analyze(&[point], &rm).ok()
        }
        _ => None,
    };
    Ok(OneRateCalibration {
        calibration: cal,
        frequency,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use magsonde_est::reduce::Reduction;

    #[test]
    fn reduce_names_map_to_level_and_amplitude() {
        let cases = [
            ("mean", (Reduction::Mean, Reduction::PeakToPeak)),
            ("p2p", (Reduction::Mean, Reduction::PeakToPeak)),
            ("midrange", (Reduction::Midrange, Reduction::PeakToPeak)),
            ("rms", (Reduction::Mean, Reduction::Rms)),
            ("sine3", (Reduction::Sine3, Reduction::Sine3)),
            ("sine4", (Reduction::Sine4, Reduction::Sine4)),
            ("midrange,rms", (Reduction::Midrange, Reduction::Rms)),
            ("sine3, p2p", (Reduction::Sine3, Reduction::PeakToPeak)),
        ];
        for (s, want) in cases {
            let (level, amplitude) = want;
            let r: Reductions = s.parse().unwrap();
            assert_eq!(r, Reductions { level, amplitude }, "{s}");
            assert_eq!(
                r.to_string().parse::<Reductions>().unwrap(),
                r,
                "{s}: canonical form"
            );
        }
        for bad in ["", "max", "p2p,mean", "mean,mean", "mean,p2p,rms"] {
            assert!(bad.parse::<Reductions>().is_err(), "{bad}");
        }
    }
}
