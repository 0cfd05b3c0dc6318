//! A time-series record checked and reduced as it is read: [`ReadRecord`] keeps what the
//! calibrations need of a record (its id, angle, rate, sampling, the range of its output,
//! the outcome of each check and its reductions) and none of its samples, so that a
//! recording of any size is calibrated in the memory of the records being read.
//!
//! The one loop over a record's samples is [`ReadRecord::new`]: the sampling
//! ([`input::timing`]), the stated spin rate against the data ([`input::check_rate`]), the
//! record's length ([`input::check_length`]), the level and amplitude reductions
//! ([`magsonde_est::reduce::reduce_record`]), the lag behind a roll reference and the
//! output's range for the ADC-rails check. A check's failure is kept, not raised: the
//! calibrations raise the failures in the order they would meet them reading the whole
//! recording first ([`spin_checks`]), so that the message does not depend on how the
//! records were read.

use std::f64::consts::PI;
use std::path::PathBuf;

use magsonde_est::reduce::phase::{PhaseLag, phase_lag_of_fit};
use magsonde_est::reduce::{
    RecordReduction, ReduceError, Reduction, ReductionConfig, Series, SineFit, reduce_record,
};

use magsonde_est::calib::CalRecord;

use crate::input::{self, Data, InputError, RateSource, SeriesRecord, Timing};
use crate::recorded::{AdcRails, RecordedConfig};

/// What reading needs to check and reduce a record: the spin rate given for records
/// without one, the reductions and the ADC rails.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadSpec {
    /// The spin rate given (`--spin-hz`); `None`: each record's own.
    pub spin_hz: Option<f64>,
    /// Level reduction.
    pub level: Reduction,
    /// Amplitude reduction.
    pub amplitude: Reduction,
    /// The ADC rails of the clipping check.
    pub adc_rails: AdcRails,
}

impl ReadSpec {
    /// The spec of a recording calibrated with `cfg` (a one-rate calibration reads with
    /// the same).
    #[must_use]
    pub fn of(cfg: &RecordedConfig) -> Self {
        ReadSpec {
            spin_hz: cfg.spin_hz,
            level: cfg.level,
            amplitude: cfg.amplitude,
            adc_rails: cfg.adc_rails,
        }
    }

    /// Where the records' stated rates come from.
    #[must_use]
    pub fn rate_source(&self) -> RateSource {
        if self.spin_hz.is_some() {
            RateSource::Flag
        } else {
            RateSource::Column
        }
    }
}

/// The range of a record's output, for the ADC-rails check: its extremes with the samples
/// at each, whether every sample is a whole number, and the samples at or beyond known
/// rails.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputRange {
    /// The smallest sample.
    pub min: f64,
    /// The largest sample.
    pub max: f64,
    /// Samples equal to `min`.
    pub at_min: usize,
    /// Samples equal to `max`.
    pub at_max: usize,
    /// Every sample is a whole number.
    pub integer: bool,
    /// With [`AdcRails::Known`]: samples at or below the low rail and at or above the high.
    pub at_known: [usize; 2],
}

impl OutputRange {
    /// The range of `output` (not empty) under `rails`.
    fn of(output: &[f64], rails: AdcRails) -> Self {
        let mut r = OutputRange {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            at_min: 0,
            at_max: 0,
            integer: true,
            at_known: [0, 0],
        };
        for &v in output {
            if v < r.min {
                (r.min, r.at_min) = (v, 1);
            } else if v == r.min {
                r.at_min += 1;
            }
            if v > r.max {
                (r.max, r.at_max) = (v, 1);
            } else if v == r.max {
                r.at_max += 1;
            }
            r.integer &= is_integer(v);
        }
        if let AdcRails::Known { min, max } = rails {
            r.at_known = [
                output.iter().filter(|&&v| v <= min).count(),
                output.iter().filter(|&&v| v >= max).count(),
            ];
        }
        r
    }
}

/// A record's reductions at its spin rate, and its lag behind the roll reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    /// The level and amplitude reductions.
    pub reduction: RecordReduction,
    /// The lag behind the roll reference (if it has one), unless its amplitude is below
    /// 3 standard errors; π added where sin θm < 0.
    pub phase: Option<PhaseLag>,
}

/// The checks of a record with a usable spin rate, in the order they run.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordChecks {
    /// The spin rate the record was checked and reduced at (Hz).
    pub spin_hz: f64,
    /// Its sampling, and the stated rate against the data.
    pub rate: Result<Timing, InputError>,
    /// At least one cycle, and enough samples per cycle (`Ok` when `rate` failed).
    pub length: Result<(), InputError>,
    /// The reductions (`None` when a check above failed).
    pub reduced: Option<Result<Reduced, ReduceError>>,
}

/// A time-series record as read: what it is, its output's range and its checks, without
/// its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadRecord {
    /// The file it came from.
    pub file: PathBuf,
    /// Record number.
    pub record: u64,
    /// Record id as written.
    pub id: String,
    /// θm (degrees).
    pub angle_deg: f64,
    /// The spin rate in the file (or run sheet), if any.
    pub spin_hz: Option<f64>,
    /// The line of its first sample.
    pub first_line: u64,
    /// Samples.
    pub samples: usize,
    /// Whether it has a roll reference.
    pub has_roll: bool,
    /// The range of its output.
    pub output: OutputRange,
    /// The checks and reductions; `None` without a usable spin rate (none, both given, or
    /// not a finite number > 0: the calibrations name it).
    pub checks: Option<RecordChecks>,
}

/// `v.fract() == 0.0`, without the call to the library `trunc` that `f64::fract` is on
/// x86-64 without SSE4.1 (once per sample): below 2⁵² the integer conversion truncates,
/// and from 2⁵² on every finite double is an integer.
#[inline]
fn is_integer(v: f64) -> bool {
    if v.abs() < 4_503_599_627_370_496.0 {
        #[allow(clippy::cast_possible_truncation, clippy::cast_precision_loss)]
        let t = v as i64 as f64;
        t == v
    } else {
        v.is_finite()
    }
}

impl ReadRecord {
    /// Check and reduce `r` under `spec`.
    #[must_use]
    pub fn new(r: &SeriesRecord, spec: &ReadSpec) -> Self {
        let spin = match (spec.spin_hz, r.spin_hz) {
            (Some(s), None) | (None, Some(s)) if s.is_finite() && s > 0.0 => Some(s),
            _ => None,
        };
        ReadRecord {
            file: r.file.clone(),
            record: r.record,
            id: r.id.clone(),
            angle_deg: r.angle_deg,
            spin_hz: r.spin_hz,
            first_line: r.first_line,
            samples: r.output.len(),
            has_roll: r.roll_rad.is_some(),
            output: OutputRange::of(&r.output, spec.adc_rails),
            checks: spin.map(|f| checks(r, f, spec)),
        }
    }

    /// How messages name the record ([`input::record_label`]).
    #[must_use]
    pub fn name(&self) -> String {
        input::record_label(&self.id, self.record)
    }
}

/// The checks of `r` at spin rate `f`, and its reductions if they pass.
fn checks(r: &SeriesRecord, f: f64, spec: &ReadSpec) -> RecordChecks {
    let mut series = None;
    let rate = input::timing(&r.file, r).and_then(|t| {
        let s = input::series_of(r, &t).map_err(|e| InputError {
            message: format!(
                "{}:{}: record {}: {e}",
                r.file.display(),
                r.first_line,
                input::record_name(r)
            )
            .into(),
        })?;
        input::check_rate(r, &s, f, spec.rate_source())?;
        series = Some(s);
        Ok(t)
    });
    let length = match &rate {
        Ok(t) => input::check_length(r, t.fs, f),
        Err(_) => Ok(()),
    };
    let reduced = match (series, &length) {
        (Some(s), Ok(())) => Some(reduce(r, &s, f, spec)),
        _ => None,
    };
    RecordChecks {
        spin_hz: f,
        rate,
        length,
        reduced,
    }
}

/// The reductions of `s` (the samples of `r`) at `spin_hz`, and the lag behind the roll
/// reference.
fn reduce(
    r: &SeriesRecord,
    s: &Series<'_>,
    spin_hz: f64,
    spec: &ReadSpec,
) -> Result<Reduced, ReduceError> {
    let cfg = ReductionConfig {
        level: spec.level,
        amplitude: spec.amplitude,
        ..ReductionConfig::new(spin_hz)
    };
    let reduction = reduce_record(s, &cfg)?;
    // A `sine3` reduction's fit is the one the lag needs: `sine_fit_3` of `s` at `spin_hz`.
    let fit = reduction.sine.as_ref().filter(|f| {
        [spec.level, spec.amplitude].contains(&Reduction::Sine3)
            && f.n_params == 3
            && f.frequency_hz == spin_hz
    });
    let phase = r
        .roll_rad
        .as_ref()
        .and_then(|roll| significant_phase(s, roll, (spin_hz, fit), r.angle_deg));
    Ok(Reduced { reduction, phase })
}

/// The lag of a series behind its roll reference (`fit`: its `sine3` fit at `spin_hz`, if
/// made), if its fitted amplitude is significant
/// (A > 3·se(A)); π is added (wrapped) where sin θm < 0, which flips the output's sign.
fn significant_phase(
    s: &Series,
    roll: &[f64],
    (spin_hz, fit): (f64, Option<&SineFit>),
    angle_deg: f64,
) -> Option<PhaseLag> {
    phase_lag_of_fit(s, roll, spin_hz, fit)
        .ok()
        .and_then(|mut p| {
            let significant = p
                .fit
                .se_amplitude
                .is_some_and(|se| p.fit.amplitude > 3.0 * se);
            if angle_deg.to_radians().sin() < 0.0 {
                p.lag_rad = crate::recorded::wrap(p.lag_rad + PI);
            }
            significant.then_some(p)
        })
}

/// The failures of the spin-rate checks, in the order reading the whole recording first
/// meets them: every record's sampling and stated rate, then every record's length.
///
/// # Errors
/// The first record that fails.
pub fn spin_checks(records: &[ReadRecord]) -> Result<(), InputError> {
    let checks = || records.iter().filter_map(|r| r.checks.as_ref());
    if let Some(Err(e)) = checks().map(|c| &c.rate).find(|r| r.is_err()) {
        return Err(e.clone());
    }
    if let Some(Err(e)) = checks().map(|c| &c.length).find(|r| r.is_err()) {
        return Err(e.clone());
    }
    Ok(())
}

/// What a data file holds, as read: a reduced table, or a time series' records checked and
/// reduced.
#[derive(Debug, Clone, PartialEq)]
pub enum ReadData {
    /// A reduced table, one row per record.
    Table(Vec<CalRecord>),
    /// A time series' records, in file order.
    Series(Vec<ReadRecord>),
}

impl ReadData {
    /// Data in memory, its records checked and reduced under `spec`.
    #[must_use]
    pub fn of(data: &Data, spec: &ReadSpec) -> Self {
        match data {
            Data::Table(t) => ReadData::Table(t.clone()),
            Data::Series(s) => {
                ReadData::Series(s.iter().map(|r| ReadRecord::new(r, spec)).collect())
            }
        }
    }

    /// The angle of every record (degrees).
    #[must_use]
    pub fn angles(&self) -> Vec<f64> {
        match self {
            ReadData::Table(t) => t.iter().map(|r| r.angle_deg).collect(),
            ReadData::Series(s) => s.iter().map(|r| r.angle_deg).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn is_integer_is_fract_equal_to_zero(v in prop_oneof![
            any::<f64>(),
            (-1e6f64..1e6).prop_map(f64::round),
            Just(-0.0),
            Just(4_503_599_627_370_495.5),
            Just(9.3e18),
            Just(f64::NEG_INFINITY),
            Just(f64::NAN),
        ]) {
            prop_assert_eq!(super::is_integer(v), v.fract() == 0.0, "{}", v);
        }
    }
}
