//! [`CalibrateRequest`]: the options of `magsonde calibrate` as typed values,
//! their validation, the configurations they make and the choice of
//! workflow. Errors name the options as [`Opt`]s ([`OptionError`]); the
//! caller spells them (the CLI as flags).

use magsonde_est::calib::{CalibError, CalibrationConfig, SensorGeometry};
use magsonde_est::ols::{FitConfig, OlsError};
use magsonde_est::outliers::{OnMaxIter, OutlierError, OutlierPolicy, RobustConfig, RobustOptions};
use magsonde_est::rate_models::Latency;

use super::Reductions;
use crate::input::{AngleUnit, ColumnMap, Delimiter, ReadConfig, TimeUnit};
use crate::options::{Instead, Opt, OptionError};
use crate::record::ReadData;
use crate::recorded::{
    ClippedAmplitudes, LevelChange, Pooling, RecordedConfig, RecordedError, group_by_rate,
};

/// Which of the report's sensors the data come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Sensor {
    /// Orthogonal to the spin axis (Eq 3).
    Orthogonal,
    /// At [`CalibrateRequest::mount_deg`] to the spin axis (Eq 4/5).
    Inclined,
}

/// The options of one calibration (`magsonde calibrate`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct CalibrateRequest {
    /// Sensor geometry.
    pub sensor: Sensor,
    /// Nominal mount angle θ2 of an inclined sensor (degrees).
    pub mount_deg: f64,
    /// Field magnitude |M|.
    pub field: f64,
    /// Outlier policy of both lines.
    pub outliers: OutlierPolicy,
    /// Outlier policy of the average line (overrides `outliers`).
    pub outliers_average: Option<OutlierPolicy>,
    /// Outlier policy of the amplitude line (overrides `outliers`).
    pub outliers_amplitude: Option<OutlierPolicy>,
    /// Reductions of a time series; `None`: sine3 for both.
    pub reduce: Option<Reductions>,
    /// Spin frequency (Hz) of a time series without a spin_hz column.
    pub spin_hz: Option<f64>,
    /// Confidence level of every interval.
    pub conf_level: f64,
    /// Records whose spin rates differ by at most this fraction are one rate.
    pub rate_tolerance: f64,
    /// Also calibrate a multi-rate recording as one pooled set.
    pub pooling: Pooling,
    /// Known encoder offset of the roll reference (degrees).
    pub roll_offset_deg: Option<f64>,
    /// Latency of the phase model ([`parse_latency`]).
    pub latency: Latency,
    /// Iteration limit of robust IRLS.
    pub max_iter: usize,
    /// Field delimiter of the data files; `None`: detected.
    pub delimiter: Option<Delimiter>,
    /// Column renames OURS=THEIRS.
    pub columns: Option<ColumnMap>,
    /// Unit of the time column.
    pub time_unit: Option<TimeUnit>,
    /// Unit of the angle column (`deg` or `rad`).
    pub angle_unit: Option<AngleUnit>,
    /// A level change between rates warns but does not withhold the verdict.
    pub level_change: LevelChange,
    /// Records with samples at the ADC rails stay in the amplitude line.
    pub clipped_amplitudes: ClippedAmplitudes,
}

/// What is wrong with a [`CalibrateRequest`] or its data: an option out of
/// range, or one that contradicts the data.
pub type RequestError = OptionError;

/// Which workflow a data set takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Workflow {
    /// One spin rate: the one-rate calibration.
    OneRate,
    /// Records at several spin rates: a recorded multi-rate experiment.
    Recorded,
}

/// The `--latency` option: `auto` (the default: fitted when the phases can identify it,
/// else 0, [`Latency::Auto`]), `free` (fitted) or a fixed latency in seconds.
///
/// # Errors
/// The message for anything else, whatever the data are.
pub fn parse_latency(text: &str) -> Result<Latency, String> {
    match text {
        "auto" => Ok(Latency::Auto),
        "free" => Ok(Latency::Free),
        t => match t.parse::<f64>() {
            Ok(seconds) if seconds.is_finite() => Ok(Latency::Fixed { seconds }),
            _ => Err(format!(
                "latency `{t}`: expected `free` or a latency in seconds such as 0.0005, \
                 or `auto` (the default)"
            )),
        },
    }
}

impl CalibrateRequest {
    /// Check the numeric options before any file is read.
    ///
    /// # Errors
    /// The first option out of range, named with its expected form.
    pub fn validate(&self) -> Result<(), RequestError> {
        let bad = |option, value: f64, expected| Err(OptionError::invalid(option, value, expected));
        if !(self.field.is_finite() && self.field > 0.0) {
            return bad(
                Opt::Field,
                self.field,
                "the field magnitude |M| as a finite number > 0",
            );
        }
        if !(self.conf_level > 0.0 && self.conf_level < 1.0) {
            return bad(
                Opt::ConfLevel,
                self.conf_level,
                "a confidence level strictly between 0 and 1, such as 0.95",
            );
        }
        if self.sensor == Sensor::Inclined {
            let m = self.mount_deg;
            let r = m.to_radians();
            if !m.is_finite() || r.sin().abs() < 1e-9 || r.cos().abs() < 1e-9 {
                return Err(OptionError::Invalid {
                    option: Opt::MountDeg,
                    value: m.to_string(),
                    expected: "a finite mount angle θ2 with non-zero sine and cosine \
                               (not 0°, 90° or 180°)",
                    instead: Some(Instead {
                        option: Opt::Sensor,
                        value: "orthogonal",
                        when: "θ2 = 90°",
                    }),
                });
            }
        }
        if let Some(f) = self.spin_hz
            && !(f.is_finite() && f > 0.0)
        {
            return bad(
                Opt::SpinHz,
                f,
                "the spin frequency as a finite number > 0 (Hz)",
            );
        }
        if !(self.rate_tolerance.is_finite() && (0.0..0.5).contains(&self.rate_tolerance)) {
            return bad(
                Opt::RateTolerance,
                self.rate_tolerance,
                "a relative tolerance in [0, 0.5), such as 0.01",
            );
        }
        if self.max_iter < 2 {
            return Err(OptionError::invalid(
                Opt::MaxIter,
                self.max_iter,
                "an iteration limit of at least 2 (the OLS start counts as one)",
            ));
        }
        if let Some(o) = self.roll_offset_deg
            && !o.is_finite()
        {
            return bad(Opt::RollOffsetDeg, o, "a finite angle in degrees");
        }
        Ok(())
    }

    /// The lab-file options.
    #[must_use]
    pub fn read_config(&self) -> ReadConfig {
        ReadConfig {
            delimiter: self.delimiter.map(Delimiter::byte),
            columns: self.columns.clone().unwrap_or_default(),
            time_unit: self.time_unit,
            angle_unit: self.angle_unit,
        }
    }

    /// The sensor geometry.
    #[must_use]
    pub fn geometry(&self) -> SensorGeometry {
        match self.sensor {
            Sensor::Orthogonal => SensorGeometry::Orthogonal,
            Sensor::Inclined => SensorGeometry::Inclined {
                mount_deg: self.mount_deg,
            },
        }
    }

    /// The robust-IRLS controls: the iteration limit, and at the limit the
    /// last iterate, unconverged.
    #[must_use]
    pub fn robust_options(&self) -> RobustOptions {
        RobustOptions {
            config: RobustConfig {
                maxiter: self.max_iter,
                ..RobustConfig::default()
            },
            on_max_iter: OnMaxIter::ReturnUnconverged,
        }
    }

    /// The calibration of one data set.
    #[must_use]
    pub fn calibration_config(&self) -> CalibrationConfig {
        CalibrationConfig {
            field: self.field,
            geometry: self.geometry(),
            fit: FitConfig {
                conf_level: self.conf_level,
                ..FitConfig::default()
            },
            average_outliers: self
                .outliers_average
                .clone()
                .unwrap_or_else(|| self.outliers.clone()),
            amplitude_outliers: self
                .outliers_amplitude
                .clone()
                .unwrap_or_else(|| self.outliers.clone()),
        }
    }

    /// The reductions of a time series (default sine3).
    #[must_use]
    pub fn reductions(&self) -> Reductions {
        self.reduce.unwrap_or_default()
    }

    /// The configuration of a recorded multi-rate experiment.
    ///
    #[must_use]
    pub fn recorded_config(&self) -> RecordedConfig {
        let Reductions { level, amplitude } = self.reductions();
        let mut cfg = RecordedConfig::new(self.geometry());
        cfg.calibration = self.calibration_config();
        cfg.level = level;
        cfg.amplitude = amplitude;
        cfg.rate_tolerance = self.rate_tolerance;
        cfg.spin_hz = self.spin_hz;
        cfg.roll_offset_deg = self.roll_offset_deg;
        cfg.rate_models.conf_level = self.conf_level;
        cfg.rate_models.latency = self.latency;
        cfg.robust = self.robust_options();
        cfg.pooling = self.pooling;
        cfg.level_change = self.level_change;
        cfg.clipped_amplitudes = self.clipped_amplitudes;
        cfg
    }

    /// The workflow of one data file `file`: a time series whose records
    /// all carry spin rates that fall into several groups is a recorded
    /// experiment, anything else one rate.
    ///
    /// # Errors
    /// [`spin_hz`](Self::spin_hz) given for a file with a spin_hz column.
    pub fn workflow(&self, file: &str, data: &ReadData) -> Result<Workflow, RequestError> {
        let ReadData::Series(series) = data else {
            return Ok(Workflow::OneRate);
        };
        if let (Some(given), Some(r)) = (self.spin_hz, series.iter().find(|r| r.spin_hz.is_some()))
        {
            return Err(OptionError::GivenTwice {
                file: file.to_owned(),
                line: r.first_line,
                option: Opt::SpinHz,
                given: given.to_string(),
                column: "spin_hz",
                column_value: format!("{} Hz", r.spin_hz.unwrap_or(given)),
            });
        }
        let spins: Vec<f64> = series.iter().filter_map(|r| r.spin_hz).collect();
        Ok(
            if spins.len() == series.len() && group_by_rate(&spins, self.rate_tolerance).len() > 1 {
                Workflow::Recorded
            } else {
                Workflow::OneRate
            },
        )
    }
}

/// How a calibration failed: `runtime` for a fit that did not converge on
/// valid data (everything else is bad input), and a hint for the message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Failure {
    /// A runtime failure, not bad input.
    pub runtime: bool,
    /// Appended to "cannot calibrate" (empty or starting with a space).
    pub hint: &'static str,
}

impl Failure {
    /// The failure of a one-rate calibration.
    #[must_use]
    pub fn of(e: &CalibError) -> Self {
        let perfect = matches!(
            e,
            CalibError::Fit {
                error: OlsError::PerfectFit,
                ..
            } | CalibError::Outliers {
                error: OutlierError::Fit {
                    source: OlsError::PerfectFit,
                    ..
                },
                ..
            }
        );
        Self {
            runtime: not_converged(e),
            hint: if perfect {
                " (the data lie exactly on a line, so no uncertainty can be estimated; \
                 expected measured, noisy data, not exact values)"
            } else {
                ""
            },
        }
    }

    /// The failure of a recorded multi-rate experiment.
    #[must_use]
    pub fn of_recorded(e: &RecordedError) -> Self {
        let runtime = matches!(
            e,
            RecordedError::Calibrate { error, .. } | RecordedError::CalibratePooled { error, .. }
                if not_converged(error)
        );
        Self { runtime, hint: "" }
    }
}

fn not_converged(e: &CalibError) -> bool {
    matches!(
        e,
        CalibError::Outliers {
            error: OutlierError::NotConverged { .. },
            ..
        }
    )
}
