//! Calibration of one data set (`magsonde calibrate`): the `--reduce`
//! names, the reduction of a time series record by record, and the checks of
//! data no calibration can use. The calibration itself is
//! `magsonde_est::calib::calibrate`; `magsonde_report::calibration` renders
//! the readable report.

use std::path::Path;

use magsonde_est::calib::CalRecord;
use magsonde_est::reduce::{RecordReduction, Reduction, ReductionConfig, Series, reduce_record};
use serde::Serialize;

use crate::input::{InputError, SeriesRecord, sample_rate};

macro_rules! err {
    ($($t:tt)*) => { InputError { message: format!($($t)*) } };
}

macro_rules! bail {
    ($($t:tt)*) => { return Err(err!($($t)*)) };
}

/// The level and amplitude methods named by `--reduce`.
///
/// # Errors
/// A name that is not a reduction, or a level where an amplitude belongs.
pub fn parse_reduce(s: &str) -> Result<(Reduction, Reduction), InputError> {
    let bad = |detail: String| {
        err!(
            "--reduce {s}: {detail}; expected one of mean, midrange, p2p, rms, sine3, sine4, mean_all, \
             or LEVEL,AMPLITUDE such as mean,p2p"
        )
    };
    let parse = |p: &str| {
        p.trim()
            .parse::<Reduction>()
            .map_err(|e| bad(e.to_string()))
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
    Ok((level, amplitude))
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

/// Reduce every record of a time series read from `path` with `level` and
/// `amplitude`, at the file's `spin_hz` or, where the file has none, at
/// `spin_hz`.
///
/// # Errors
/// No spin frequency, a non-uniform time column, or a record the reduction
/// rejects; each message names the file and the record's line.
pub fn reduce_series(
    path: &Path,
    series: &[SeriesRecord],
    spin_hz: Option<f64>,
    level: Reduction,
    amplitude: Reduction,
) -> Result<Vec<ReducedRecord>, InputError> {
    let file = path.display();
    let mut out = Vec::with_capacity(series.len());
    for r in series {
        let spin_hz = match (spin_hz, r.spin_hz) {
            (Some(s), _) => s,
            (None, Some(s)) => s,
            (None, None) => {
                bail!(
                    "{file}: the time series has no spin_hz column; give the spin frequency with --spin-hz HZ"
                );
            }
        };
        if !(spin_hz.is_finite() && spin_hz > 0.0) {
            bail!("spin frequency {spin_hz} Hz: expected a finite number > 0");
        }
        let fs = sample_rate(path, r)?;
        let s = Series::with_t0(&r.output, fs, r.t_s[0])
            .map_err(|e| err!("{file}:{}: record {}: {e}", r.first_line, r.record))?;
        let cfg = ReductionConfig {
            level,
            amplitude,
            ..ReductionConfig::new(spin_hz)
        };
        let reduction = reduce_record(&s, &cfg).map_err(|e| {
            err!(
                "{file}:{}: record {} ({} samples at {fs} Hz, spin {spin_hz} Hz): cannot reduce with {level},{amplitude}: {e}",
                r.first_line,
                r.record,
                r.output.len()
            )
        })?;
        out.push(ReducedRecord {
            record: r.record,
            angle_deg: r.angle_deg,
            spin_hz,
            fs_hz: fs,
            samples: r.output.len(),
            reduction,
        });
    }
    Ok(out)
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
            assert_eq!(parse_reduce(s).unwrap(), want, "{s}");
        }
        for bad in ["", "max", "p2p,mean", "mean,mean", "mean,p2p,rms"] {
            assert!(parse_reduce(bad).is_err(), "{bad}");
        }
    }
}
