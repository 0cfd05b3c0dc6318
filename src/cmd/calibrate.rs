//! `magsonde calibrate <data.csv>`: calibrate a sensor from a reduced table or
//! a recorded (or simulated) time series.
//!
//! The input is either a reduced table with the report's columns
//! (`angle_deg, average, amplitude`) or a time series as `magsonde simulate`
//! writes it (`record, angle_deg, t_s, output`, optionally `spin_hz`). A time
//! series is reduced record by record with `--reduce`.
//!
//! The default output is a readable report: a statsmodels-like table per
//! fitted line, the flagged observations, the outlier audit, the scale factors
//! with their uncertainty and the ratio test. `--json` prints one JSON object
//! with all of it instead (schema in docs/estimation.md).

use std::path::PathBuf;

use anyhow::bail;
use magsonde_est::calib::{
    CalRecord, CalibError, Calibration, CalibrationConfig, SensorGeometry, calibrate,
};
use magsonde_est::ols::{FitConfig, OlsError};
use magsonde_est::outliers::{OutlierError, OutlierPolicy};
use magsonde_est::reduce::Reduction;
use serde::Serialize;

use crate::error::{CliError, CliResult};
use crate::io;
use crate::plots::{FigureFormat, render_into};
use magsonde_report::calibration::text_report;
use magsonde_report::figures::{CalFigureConfig, calibration_figures};
use magsonde_study::calibration::{ReducedRecord, check_records, parse_reduce, reduce_series};
use magsonde_study::input::{self as table, Data};

/// Which of the report's sensors the data come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SensorArg {
    /// Orthogonal to the spin axis (Eq 3): bias = mean of the averages,
    /// Sf = amplitude slope / |M|.
    Orthogonal,
    /// At `--mount-deg` to the spin axis (Eq 4/5): both lines.
    Inclined,
}

/// Arguments of `magsonde calibrate`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// Reduced table (angle_deg,average,amplitude) or time series
    /// (record,angle_deg,t_s,output[,spin_hz]) CSV file.
    pub data: PathBuf,
    /// Sensor geometry.
    #[arg(long, value_enum)]
    pub sensor: SensorArg,
    /// Nominal mount angle θ2 of an inclined sensor from the spin axis (degrees).
    #[arg(long, default_value_t = 75.0)]
    pub mount_deg: f64,
    /// Field magnitude |M| (field units).
    #[arg(long, default_value_t = 0.46)]
    pub field: f64,
    /// Outlier policy for both lines: none, bonferroni[:ALPHA], manual:3,5
    /// (1-based observation numbers), huber[:C], tukey[:C].
    #[arg(long, default_value = "none")]
    pub outliers: OutlierPolicy,
    /// Outlier policy for the average line only (overrides --outliers).
    #[arg(long)]
    pub outliers_average: Option<OutlierPolicy>,
    /// Outlier policy for the amplitude line only (overrides --outliers).
    #[arg(long)]
    pub outliers_amplitude: Option<OutlierPolicy>,
    /// Reduction of a time series: one of mean, midrange, p2p, rms, sine3,
    /// sine4, mean_all (the amplitude method, paired with its natural level: mean+p2p,
    /// midrange+p2p, mean+rms, sine fits for both), or LEVEL,AMPLITUDE.
    #[arg(long, default_value = "mean,p2p")]
    pub reduce: String,
    /// Spin frequency (Hz) of a time series without a spin_hz column.
    #[arg(long)]
    pub spin_hz: Option<f64>,
    /// Confidence level of every interval.
    #[arg(long, default_value_t = 0.95)]
    pub conf_level: f64,
    /// Data-set name used in titles (default: the file stem).
    #[arg(long)]
    pub name: Option<String>,
    /// Print one JSON object instead of the readable report.
    #[arg(long)]
    pub json: bool,
    /// Write the figures of each fitted line (line of best fit with bands,
    /// residuals vs x and vs observation, normal Q–Q, Cook's distance,
    /// leverage) into DIR.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Figure format for --plots.
    #[arg(long, value_enum, default_value_t = FigureFormat::Png, requires = "plots")]
    pub format: FigureFormat,
}

/// The whole `--json` output.
#[derive(Debug, Serialize)]
struct CalibrateJson<'a> {
    program: &'static str,
    version: &'static str,
    input: InputJson<'a>,
    /// Per-record reductions (time-series input only).
    reductions: Option<&'a [ReducedRecord]>,
    records: &'a [CalRecord],
    calibration: &'a Calibration,
    /// Figure files written with --plots.
    figures: Vec<String>,
}

#[derive(Debug, Serialize)]
struct InputJson<'a> {
    file: String,
    name: &'a str,
    kind: &'static str,
    level_reduction: Option<Reduction>,
    amplitude_reduction: Option<Reduction>,
}

/// Check the numeric arguments before any file is read: each error names the
/// argument and the expected form.
fn check_args(args: &CalibrateArgs) -> anyhow::Result<()> {
    if !(args.field.is_finite() && args.field > 0.0) {
        bail!(
            "--field {}: expected the field magnitude |M| as a finite number > 0",
            args.field
        );
    }
    if !(args.conf_level > 0.0 && args.conf_level < 1.0) {
        bail!(
            "--conf-level {}: expected a confidence level strictly between 0 and 1, such as 0.95",
            args.conf_level
        );
    }
    if args.sensor == SensorArg::Inclined {
        let m = args.mount_deg;
        let r = m.to_radians();
        if !m.is_finite() || r.sin().abs() < 1e-9 || r.cos().abs() < 1e-9 {
            bail!(
                "--mount-deg {m}: expected a finite mount angle θ2 with non-zero sine and cosine \
                 (not 0°, 90° or 180°); use --sensor orthogonal for θ2 = 90°"
            );
        }
    }
    if let Some(f) = args.spin_hz {
        if !(f.is_finite() && f > 0.0) {
            bail!("--spin-hz {f}: expected the spin frequency as a finite number > 0 (Hz)");
        }
    }
    parse_reduce(&args.reduce)?;
    Ok(())
}

/// Run `magsonde calibrate`.
pub fn run(args: &CalibrateArgs) -> CliResult {
    check_args(args).map_err(CliError::input)?;
    let text = io::read_text(&args.data)?;
    let data = table::parse(&args.data, &text).map_err(CliError::input)?;
    let name = args.name.clone().unwrap_or_else(|| {
        args.data
            .file_stem()
            .map_or_else(|| "data".to_owned(), |s| s.to_string_lossy().into_owned())
    });
    let (records, reductions, methods) = match &data {
        Data::Table(rows) => (rows.clone(), None, None),
        Data::Series(series) => {
            let (level, amplitude) = parse_reduce(&args.reduce).map_err(CliError::input)?;
            let reduced = reduce_series(&args.data, series, args.spin_hz, level, amplitude)
                .map_err(CliError::input)?;
            let rows = reduced
                .iter()
                .map(|r| CalRecord {
                    angle_deg: r.angle_deg,
                    average: r.reduction.average.value,
                    amplitude: r.reduction.amplitude.value,
                })
                .collect();
            (rows, Some(reduced), Some((level, amplitude)))
        }
    };
    let geometry = match args.sensor {
        SensorArg::Orthogonal => SensorGeometry::Orthogonal,
        SensorArg::Inclined => SensorGeometry::Inclined {
            mount_deg: args.mount_deg,
        },
    };
    let cfg = CalibrationConfig {
        field: args.field,
        geometry,
        fit: FitConfig {
            conf_level: args.conf_level,
            ..FitConfig::default()
        },
        average_outliers: args
            .outliers_average
            .clone()
            .unwrap_or_else(|| args.outliers.clone()),
        amplitude_outliers: args
            .outliers_amplitude
            .clone()
            .unwrap_or_else(|| args.outliers.clone()),
    };
    let file = args.data.display().to_string();
    check_records(&file, &records).map_err(CliError::input)?;
    let cal = calibrate(&records, &cfg).map_err(|e| {
        // A fit that did not converge on valid data is a runtime failure
        // (exit 1); everything else (too few records, a rank-deficient design,
        // an observation number that does not exist) is bad input (exit 2).
        let runtime = matches!(
            &e,
            CalibError::Outliers {
                error: OutlierError::NotConverged { .. },
                ..
            }
        );
        let perfect = matches!(
            &e,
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
        let hint = if perfect {
            " (the data lie exactly on a line, so no uncertainty can be estimated; \
             expected measured, noisy data, not exact values)"
        } else {
            ""
        };
        let e = anyhow::Error::new(e).context(format!("{file}: cannot calibrate{hint}"));
        if runtime {
            CliError::runtime(e)
        } else {
            CliError::input(e)
        }
    })?;
    let figures = match &args.plots {
        Some(dir) => {
            let amplitude_name = match methods.map(|m| m.1) {
                None | Some(Reduction::PeakToPeak) => "Amplitude (max \u{2212} min)/2".to_owned(),
                Some(Reduction::Rms) => "Amplitude \u{221a}2\u{b7}RMS".to_owned(),
                Some(r) => format!("Amplitude ({r} fit)"),
            };
            let fig_cfg = CalFigureConfig {
                format: args.format.into(),
                amplitude_name,
                ..CalFigureConfig::default()
            };
            render_into(dir, || calibration_figures(&cal, &name, &fig_cfg))?
        }
        None => Vec::new(),
    };
    if args.json {
        let out = CalibrateJson {
            program: "magsonde",
            version: env!("CARGO_PKG_VERSION"),
            input: InputJson {
                file,
                name: &name,
                kind: if reductions.is_some() {
                    "time_series"
                } else {
                    "reduced_table"
                },
                level_reduction: methods.map(|m| m.0),
                amplitude_reduction: methods.map(|m| m.1),
            },
            reductions: reductions.as_deref(),
            records: &records,
            calibration: &cal,
            figures: figures.iter().map(|p| p.display().to_string()).collect(),
        };
        let text = serde_json::to_string_pretty(&out).map_err(CliError::runtime)?;
        println!("{text}");
    } else {
        print!(
            "{}",
            text_report(&name, &file, &records, reductions.as_deref(), &cal)
        );
        if let Some(dir) = &args.plots {
            println!("\n{} figures written to {}", figures.len(), dir.display());
        }
    }
    Ok(())
}
