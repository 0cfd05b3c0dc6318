//! `magsonde calibrate <data.csv>`: calibrate a sensor from a reduced table or
//! a recorded (or simulated) time series.
//!
//! The input is either a reduced table with the report's columns
//! (`angle_deg, average, amplitude`) or a time series as `magsonde simulate`
//! writes it (`record, angle_deg, t_s, output`, optionally `spin_hz`). A time
//! series is reduced record by record with `--reduce`.
//!
//! Several files, a run sheet (`--manifest`), or a time series with records at several
//! spin rates are a recorded multi-rate experiment: each rate is calibrated on its own and
//! the frequency analysis says roll-off, constant (mount error) or undecided
//! (`magsonde_study::recorded`); records are pooled only with `--pool`.
//!
//! The default output is a readable report: a statsmodels-like table per
//! fitted line, the flagged observations, the outlier audit, the scale factors
//! with their uncertainty and the ratio test. `--json` prints one JSON object
//! with all of it instead (schema in docs/estimation.md).

use std::path::{Path, PathBuf};

use magsonde_est::outliers::OutlierPolicy;

use crate::error::{CliError, CliResult};
use crate::io::{self, Disk};
use crate::plots::FigureFormat;
use magsonde_mc::checkpoint::scenario_hash;
use magsonde_report::calibration::{
    amplitude_axis_name, one_rate_mount_warning, one_rate_report, robust_unconverged_warning,
};
use magsonde_report::figures::{CalFigureConfig, calibration_figures};
use magsonde_report::html::HtmlReport;
use magsonde_report::recorded_figures::{RecordedFigureConfig, recorded_figures};
use magsonde_report::run::text_document;
use magsonde_study::calibration::{
    CalibrateJson, CalibrateRequest, Failure, RecordedInputJson, RecordedJson, Sensor, Workflow,
    calibrate_one_rate, prepare_one_rate,
};
use magsonde_study::input::{self as table, Data};
use magsonde_study::recorded::{Pooling, analyze_recording};
use magsonde_workflow::figures::{Album, link};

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
    /// (record,angle_deg,t_s,output[,spin_hz][,roll_deg]) CSV file(s). Several files, or
    /// records at several spin rates, are calibrated rate by rate.
    #[arg(required_unless_present = "manifest")]
    pub data: Vec<PathBuf>,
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
    /// Default: sine3 (unbiased; the report's reduction is mean,p2p).
    #[arg(long)]
    pub reduce: Option<String>,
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
    /// leverage) into DIR; for several spin rates: R and the phase lag against
    /// the spin rate with every model's curve and band, and both lines coloured
    /// by rate.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Figure format for --plots.
    #[arg(long, value_enum, default_value_t = FigureFormat::Png, requires = "plots")]
    pub format: FigureFormat,
    /// Records whose spin rates differ by at most this fraction are one rate.
    #[arg(long, default_value_t = 0.01)]
    pub rate_tolerance: f64,
    /// Also calibrate every record of a multi-rate recording as one pooled set.
    #[arg(long)]
    pub pool: bool,
    /// Known encoder offset of the roll reference (degrees); default: fitted.
    #[arg(long)]
    pub roll_offset_deg: Option<f64>,
    /// Latency τ of the phase model: a fixed value in seconds (default 0), or `free`
    /// (fitted; a discretized filter or an ADC adds a delay of about half a sample).
    #[arg(long, default_value = "0")]
    pub latency: String,
    /// Field delimiter of the data files: `,`, `;` or `tab` (default: detected).
    #[arg(long)]
    pub delimiter: Option<String>,
    /// Column renames OURS=THEIRS, such as output=adc,t_s=t_ms.
    #[arg(long)]
    pub columns: Option<String>,
    /// Unit of the time column: s, ms or us.
    #[arg(long)]
    pub time_unit: Option<String>,
    /// Iteration limit of robust IRLS (--outliers huber or tukey), counting the OLS start.
    /// At the limit the last iterate is reported with a warning and `converged: false`.
    #[arg(long, default_value_t = 50)]
    pub max_iter: usize,
    /// Run sheet with columns file,angle_deg,spin_hz: one data file per record, paths
    /// relative to the run sheet's folder.
    #[arg(long, value_name = "RUNS.csv")]
    pub manifest: Option<PathBuf>,
}

impl CalibrateArgs {
    /// The library's request: the options as typed values.
    fn request(&self) -> CalibrateRequest {
        CalibrateRequest {
            sensor: match self.sensor {
                SensorArg::Orthogonal => Sensor::Orthogonal,
                SensorArg::Inclined => Sensor::Inclined,
            },
            mount_deg: self.mount_deg,
            field: self.field,
            outliers: self.outliers.clone(),
            outliers_average: self.outliers_average.clone(),
            outliers_amplitude: self.outliers_amplitude.clone(),
            reduce: self.reduce.clone(),
            spin_hz: self.spin_hz,
            conf_level: self.conf_level,
            rate_tolerance: self.rate_tolerance,
            pooling: if self.pool {
                Pooling::AlsoPooled
            } else {
                Pooling::PerRate
            },
            roll_offset_deg: self.roll_offset_deg,
            latency: self.latency.clone(),
            max_iter: self.max_iter,
            delimiter: self.delimiter.clone(),
            columns: self.columns.clone(),
            time_unit: self.time_unit.clone(),
        }
    }
}

/// A failed calibration as a bad-input or runtime error.
fn failed(f: Failure, label: &str, e: impl std::error::Error + Send + Sync + 'static) -> CliError {
    let e = anyhow::Error::new(e).context(format!("{label}: cannot calibrate{}", f.hint));
    if f.runtime {
        CliError::runtime(e)
    } else {
        CliError::input(e)
    }
}

/// Run `magsonde calibrate`.
pub fn run(args: &CalibrateArgs) -> CliResult {
    let req = args.request();
    req.validate().map_err(CliError::input)?;
    let read_cfg = req.read_config().map_err(CliError::input)?;
    if let Some(m) = &args.manifest {
        if !args.data.is_empty() {
            return Err(CliError::input(anyhow::anyhow!(
                "--manifest {}: give either a run sheet or data files, not both",
                m.display()
            )));
        }
        let text = io::read_text(m)?;
        let records = table::parse_manifest(m, &text, &read_cfg, &mut |p: &Path| {
            io::read_text(p).map_err(|e| CliError::from(e).to_string())
        })
        .map_err(CliError::input)?;
        return run_recorded(args, &req, records, &m.display().to_string());
    }
    if args.data.len() > 1 {
        let mut records = Vec::new();
        for p in &args.data {
            let text = io::read_text(p)?;
            match table::parse_with(p, &text, &read_cfg).map_err(CliError::input)? {
                Data::Series(s) => records.extend(s),
                Data::Table(_) => {
                    return Err(CliError::input(anyhow::anyhow!(
                        "{}: a reduced table; several files must all be time series",
                        p.display()
                    )));
                }
            }
        }
        let label = args
            .data
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" ");
        return run_recorded(args, &req, records, &label);
    }
    let path = &args.data[0];
    let file = path.display().to_string();
    let text = io::read_text(path)?;
    let data = table::parse_with(path, &text, &read_cfg).map_err(CliError::input)?;
    if req.workflow(&file, &data).map_err(CliError::input)? == Workflow::Recorded
        && let Data::Series(series) = data
    {
        return run_recorded(args, &req, series, &file);
    }
    let name = args.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map_or_else(|| "data".to_owned(), |s| s.to_string_lossy().into_owned())
    });
    let cfg = req.calibration_config();
    let prepared = prepare_one_rate(path, &data, args.reduce.as_deref(), args.spin_hz, &cfg)
        .map_err(CliError::input)?;
    for w in &prepared.warnings {
        if w.message.starts_with(&file) {
            eprintln!("warning: {}", w.message);
        } else {
            eprintln!("warning: {file}: {}", w.message);
        }
    }
    let result = calibrate_one_rate(&prepared, &cfg, &req.robust_options())
        .map_err(|e| failed(Failure::of(&e), &file, e))?;
    let cal = &result.calibration;
    if let Some(w) = robust_unconverged_warning(&file, &cal.robust_unconverged(), args.max_iter) {
        eprintln!("{w}");
    }
    if let (Some(_), Some(j)) = (&result.frequency, &cal.joint_mount) {
        eprintln!("warning: {}", one_rate_mount_warning(j));
    }
    let mut album = Album::new();
    let figures = match &args.plots {
        Some(dir) => {
            let amplitude_name = amplitude_axis_name(prepared.methods.map(|m| m.1));
            let fig_cfg = CalFigureConfig {
                format: args.format.into(),
                amplitude_name,
                ..CalFigureConfig::default()
            };
            album.render_into(&Disk, dir, || calibration_figures(cal, &name, &fig_cfg))?
        }
        None => Vec::new(),
    };
    let out = CalibrateJson::new(
        env!("CARGO_PKG_VERSION"),
        file,
        &name,
        &prepared,
        &result,
        figures.iter().map(|p| p.display().to_string()).collect(),
    );
    let records = &prepared.records;
    let text = one_rate_report(&name, &out.input.file, &prepared, &result);
    let inputs = args.plots.as_ref().map(|_| format!("{args:?}{records:?}"));
    finish(
        args,
        &name,
        &text,
        (&figures, &album),
        &out,
        inputs.as_deref(),
    )
}

/// Write report.html (with `--plots`) and print the JSON or the text report.
fn finish(
    args: &CalibrateArgs,
    name: &str,
    text: &str,
    (figures, album): (&[PathBuf], &Album),
    out: &impl serde::Serialize,
    inputs: Option<&str>,
) -> CliResult {
    if let Some(dir) = &args.plots {
        let json = serde_json::to_string(out).map_err(CliError::runtime)?;
        let title = format!("magsonde calibrate — {name}");
        let links: Vec<String> = figures.iter().map(|p| link(dir, p)).collect();
        album.write_html_report(
            &Disk,
            dir,
            &HtmlReport {
                title: &title,
                markdown: &text_document(&title, text, &links),
                results_json: &json,
                inputs_hash: &scenario_hash(inputs.unwrap_or_default()),
            },
        )?;
    }
    if args.json {
        let text = serde_json::to_string_pretty(out).map_err(CliError::runtime)?;
        println!("{text}");
    } else {
        print!("{text}");
        if let Some(dir) = &args.plots {
            println!("\n{} figures written to {}", figures.len(), dir.display());
        }
    }
    Ok(())
}

/// A recorded multi-rate experiment: calibrate each rate, fit the frequency models, print
/// the per-rate table and the verdict (warnings on stderr).
fn run_recorded(
    args: &CalibrateArgs,
    req: &CalibrateRequest,
    records: Vec<table::SeriesRecord>,
    label: &str,
) -> CliResult {
    // The hash of report.html's inputs: the options and every sample read.
    let inputs = args.plots.as_ref().map(|_| format!("{args:?}{records:?}"));
    let cfg = req.recorded_config().map_err(CliError::input)?;
    let analysis = analyze_recording(&records, &cfg)
        .map_err(|e| failed(Failure::of_recorded(&e), label, e))?;
    for w in &analysis.warnings {
        eprintln!("warning: {}", w.message);
    }
    let mut album = Album::new();
    let figures = match &args.plots {
        Some(dir) => {
            // File stems: --name, else the one data file's or the run sheet's stem.
            let stem_of = |p: &Path| {
                p.file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "recording".to_owned())
            };
            let stem = match (&args.name, &args.manifest, args.data.as_slice()) {
                (Some(n), _, _) => n.clone(),
                (None, Some(m), _) => stem_of(m),
                (None, None, [one]) => stem_of(one),
                _ => "recording".to_owned(),
            };
            let fig_cfg = RecordedFigureConfig {
                format: args.format.into(),
                ..RecordedFigureConfig::default()
            };
            album.render_into(&Disk, dir, || recorded_figures(&analysis, &stem, &fig_cfg))?
        }
        None => Vec::new(),
    };
    let out = RecordedJson {
        program: "magsonde",
        version: env!("CARGO_PKG_VERSION"),
        input: RecordedInputJson {
            file: label,
            kind: "time_series",
            level_reduction: cfg.level,
            amplitude_reduction: cfg.amplitude,
            rate_tolerance: args.rate_tolerance,
        },
        analysis: &analysis,
        figures: figures.iter().map(|p| p.display().to_string()).collect(),
    };
    let name = args.name.clone().unwrap_or_else(|| label.to_owned());
    let text = magsonde_report::recorded::text_section(&name, &analysis);
    finish(
        args,
        &name,
        &text,
        (&figures, &album),
        &out,
        inputs.as_deref(),
    )
}
