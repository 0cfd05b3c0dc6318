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

use anyhow::bail;
use magsonde_est::calib::{CalibError, CalibrationConfig, SensorGeometry};
use magsonde_est::ols::{FitConfig, OlsError};
use magsonde_est::outliers::{OnMaxIter, OutlierError, OutlierPolicy, RobustConfig, RobustOptions};
use magsonde_est::rate_models::Latency;
use magsonde_est::reduce::Reduction;

use crate::error::{CliError, CliResult};
use crate::io;
use crate::plots::{FigureFormat, link, render_into, write_html_report};
use magsonde_mc::checkpoint::scenario_hash;
use magsonde_report::calibration::{amplitude_axis_name, one_rate_mount_warning, text_report};
use magsonde_report::figures::{CalFigureConfig, calibration_figures};
use magsonde_report::html::HtmlReport;
use magsonde_report::recorded_figures::{RecordedFigureConfig, recorded_figures};
use magsonde_report::run::text_document;
use magsonde_study::calibration::{
    CalibrateJson, RecordedInputJson, RecordedJson, calibrate_one_rate, parse_reduce,
    prepare_one_rate,
};
use magsonde_study::input::{self as table, ColumnMap, Data, ReadConfig};
use magsonde_study::recorded::{
    Pooling, RecordedConfig, RecordedError, analyze_recording, group_by_rate,
};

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
    if let Some(f) = args.spin_hz
        && !(f.is_finite() && f > 0.0)
    {
        bail!("--spin-hz {f}: expected the spin frequency as a finite number > 0 (Hz)");
    }
    if let Some(r) = &args.reduce {
        parse_reduce(r)?;
    }
    if !(args.rate_tolerance.is_finite() && (0.0..0.5).contains(&args.rate_tolerance)) {
        bail!(
            "--rate-tolerance {}: expected a relative tolerance in [0, 0.5), such as 0.01",
            args.rate_tolerance
        );
    }
    if args.max_iter < 2 {
        bail!(
            "--max-iter {}: expected an iteration limit of at least 2 (the OLS start counts as one)",
            args.max_iter
        );
    }
    if let Some(o) = args.roll_offset_deg
        && !o.is_finite()
    {
        bail!("--roll-offset-deg {o}: expected a finite angle in degrees");
    }
    Ok(())
}

/// The sensor geometry of `--sensor` and `--mount-deg`.
fn geometry(args: &CalibrateArgs) -> SensorGeometry {
    match args.sensor {
        SensorArg::Orthogonal => SensorGeometry::Orthogonal,
        SensorArg::Inclined => SensorGeometry::Inclined {
            mount_deg: args.mount_deg,
        },
    }
}

/// The robust-IRLS controls: `--max-iter`, and at the limit the last iterate, unconverged.
fn robust_options(args: &CalibrateArgs) -> RobustOptions {
    RobustOptions {
        config: RobustConfig {
            maxiter: args.max_iter,
            ..RobustConfig::default()
        },
        on_max_iter: OnMaxIter::ReturnUnconverged,
    }
}

/// The lab-file options.
fn read_config(args: &CalibrateArgs) -> anyhow::Result<ReadConfig> {
    let delimiter = match args.delimiter.as_deref() {
        None => None,
        Some(",") => Some(b','),
        Some(";") => Some(b';'),
        Some("tab") | Some("\t") => Some(b'\t'),
        Some(d) => bail!("--delimiter {d}: expected one of `,` `;` `tab`"),
    };
    let columns = match &args.columns {
        Some(c) => c
            .parse()
            .map_err(|e: table::InputError| anyhow::anyhow!("--columns {c}: {e}"))?,
        None => ColumnMap::default(),
    };
    let time_unit = match &args.time_unit {
        Some(u) => Some(
            u.parse()
                .map_err(|e: table::InputError| anyhow::anyhow!("--time-unit {u}: {e}"))?,
        ),
        None => None,
    };
    Ok(ReadConfig {
        delimiter,
        columns,
        time_unit,
    })
}

/// Run `magsonde calibrate`.
pub fn run(args: &CalibrateArgs) -> CliResult {
    check_args(args).map_err(CliError::input)?;
    let read_cfg = read_config(args).map_err(CliError::input)?;
    if let Some(m) = &args.manifest {
        if !args.data.is_empty() {
            return Err(CliError::input(anyhow::anyhow!(
                "--manifest {}: give either a run sheet or data files, not both",
                m.display()
            )));
        }
        let text = io::read_text(m)?;
        let records = table::parse_manifest(m, &text, &read_cfg, &mut |p: &Path| {
            io::read_text(p).map_err(|e| e.to_string())
        })
        .map_err(CliError::input)?;
        return run_recorded(args, records, &m.display().to_string());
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
        return run_recorded(args, records, &label);
    }
    let path = &args.data[0];
    let text = io::read_text(path)?;
    let data = table::parse_with(path, &text, &read_cfg).map_err(CliError::input)?;
    if let Data::Series(series) = &data {
        if let (Some(given), Some(r)) = (args.spin_hz, series.iter().find(|r| r.spin_hz.is_some()))
        {
            return Err(CliError::input(anyhow::anyhow!(
                "{}:{}: --spin-hz {given} is given but the file has a spin_hz column ({} Hz); \
                 drop --spin-hz, or the column, to say which is right",
                path.display(),
                r.first_line,
                r.spin_hz.unwrap_or(given)
            )));
        }
        let spins: Vec<f64> = series.iter().filter_map(|r| r.spin_hz).collect();
        if spins.len() == series.len() && group_by_rate(&spins, args.rate_tolerance).len() > 1 {
            return run_recorded(args, series.clone(), &path.display().to_string());
        }
    }
    let name = args.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map_or_else(|| "data".to_owned(), |s| s.to_string_lossy().into_owned())
    });
    let geometry = geometry(args);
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
    let file = path.display().to_string();
    let prepared = prepare_one_rate(path, &data, args.reduce.as_deref(), args.spin_hz, &cfg)
        .map_err(CliError::input)?;
    for w in &prepared.warnings {
        if w.message.starts_with(&file) {
            eprintln!("warning: {}", w.message);
        } else {
            eprintln!("warning: {file}: {}", w.message);
        }
    }
    let result = calibrate_one_rate(&prepared, &cfg, &robust_options(args)).map_err(|e| {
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
    let cal = &result.calibration;
    let unconverged = cal.robust_unconverged();
    if !unconverged.is_empty() {
        eprintln!(
            "warning: {file}: robust IRLS of the {} line(s) did not converge in {} iterations; \
             the estimates are its last iterate (converged: false): raise --max-iter or use \
             another outlier policy",
            unconverged.join(", "),
            args.max_iter
        );
    }
    if let (Some(_), Some(j)) = (&result.frequency, &cal.joint_mount) {
        eprintln!("warning: {}", one_rate_mount_warning(j));
    }
    let figures = match &args.plots {
        Some(dir) => {
            let amplitude_name = amplitude_axis_name(prepared.methods.map(|m| m.1));
            let fig_cfg = CalFigureConfig {
                format: args.format.into(),
                amplitude_name,
                ..CalFigureConfig::default()
            };
            render_into(dir, || calibration_figures(cal, &name, &fig_cfg))?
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
    let mut text = text_report(
        &name,
        &out.input.file,
        records,
        prepared.reductions.as_deref(),
        cal,
    );
    if let Some(f) = &result.frequency {
        text.push_str(&magsonde_report::recorded::one_rate_section(f));
    }
    if let Some(dir) = &args.plots {
        let json = serde_json::to_string(&out).map_err(CliError::runtime)?;
        let inputs = format!("{args:?}{records:?}");
        html_report(
            dir,
            &format!("magsonde calibrate — {name}"),
            &text,
            &figures,
            &json,
            &inputs,
        )?;
    }
    if args.json {
        let text = serde_json::to_string_pretty(&out).map_err(CliError::runtime)?;
        println!("{text}");
    } else {
        print!("{text}");
        if let Some(dir) = &args.plots {
            println!("\n{} figures written to {}", figures.len(), dir.display());
        }
    }
    Ok(())
}

/// Write `dir/report.html` around a text report and its figures.
fn html_report(
    dir: &Path,
    title: &str,
    text: &str,
    figures: &[PathBuf],
    json: &str,
    inputs: &str,
) -> CliResult {
    let links: Vec<String> = figures.iter().map(|p| link(dir, p)).collect();
    write_html_report(
        dir,
        &HtmlReport {
            title,
            markdown: &text_document(title, text, &links),
            results_json: json,
            inputs_hash: &scenario_hash(inputs),
        },
    )?;
    Ok(())
}

/// A recorded multi-rate experiment: calibrate each rate, fit the frequency models, print
/// the per-rate table and the verdict (warnings on stderr).
fn run_recorded(args: &CalibrateArgs, records: Vec<table::SeriesRecord>, label: &str) -> CliResult {
    // The hash of report.html's inputs: the options and every sample read.
    let inputs_text = args
        .plots
        .as_ref()
        .map(|_| format!("{args:?}{records:?}"))
        .unwrap_or_default();
    let geometry = geometry(args);
    let (level, amplitude) = match &args.reduce {
        Some(r) => parse_reduce(r).map_err(CliError::input)?,
        None => (Reduction::Sine3, Reduction::Sine3),
    };
    let mut cfg = RecordedConfig::new(geometry);
    cfg.calibration.field = args.field;
    cfg.calibration.fit.conf_level = args.conf_level;
    cfg.calibration.average_outliers = args
        .outliers_average
        .clone()
        .unwrap_or_else(|| args.outliers.clone());
    cfg.calibration.amplitude_outliers = args
        .outliers_amplitude
        .clone()
        .unwrap_or_else(|| args.outliers.clone());
    cfg.level = level;
    cfg.amplitude = amplitude;
    cfg.rate_tolerance = args.rate_tolerance;
    cfg.spin_hz = args.spin_hz;
    cfg.roll_offset_deg = args.roll_offset_deg;
    cfg.rate_models.conf_level = args.conf_level;
    cfg.rate_models.latency = match args.latency.as_str() {
        "free" => Latency::Free,
        t => match t.parse::<f64>() {
            Ok(seconds) if seconds.is_finite() => Latency::Fixed { seconds },
            _ => {
                return Err(CliError::input(anyhow::anyhow!(
                    "--latency {t}: expected `free` or a latency in seconds such as 0.0005"
                )));
            }
        },
    };
    cfg.robust = robust_options(args);
    cfg.pooling = if args.pool {
        Pooling::AlsoPooled
    } else {
        Pooling::PerRate
    };
    let analysis = analyze_recording(&records, &cfg).map_err(|e| {
        let runtime = matches!(
            &e,
            RecordedError::Calibrate { error, .. } | RecordedError::CalibratePooled { error, .. }
                if matches!(**error, CalibError::Outliers { error: OutlierError::NotConverged { .. }, .. })
        );
        let e = anyhow::Error::new(e).context(format!("{label}: cannot calibrate"));
        if runtime {
            CliError::runtime(e)
        } else {
            CliError::input(e)
        }
    })?;
    for w in &analysis.warnings {
        eprintln!("warning: {}", w.message);
    }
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
            render_into(dir, || recorded_figures(&analysis, &stem, &fig_cfg))?
        }
        None => Vec::new(),
    };
    let out = RecordedJson {
        program: "magsonde",
        version: env!("CARGO_PKG_VERSION"),
        input: RecordedInputJson {
            file: label,
            kind: "time_series",
            level_reduction: level,
            amplitude_reduction: amplitude,
            rate_tolerance: args.rate_tolerance,
        },
        analysis: &analysis,
        figures: figures.iter().map(|p| p.display().to_string()).collect(),
    };
    let name = args.name.clone().unwrap_or_else(|| label.to_owned());
    let text = magsonde_report::recorded::text_section(&name, &analysis);
    if let Some(dir) = &args.plots {
        let json = serde_json::to_string(&out).map_err(CliError::runtime)?;
        html_report(
            dir,
            &format!("magsonde calibrate — {name}"),
            &text,
            &figures,
            &json,
            &inputs_text,
        )?;
    }
    if args.json {
        let text = serde_json::to_string_pretty(&out).map_err(CliError::runtime)?;
        println!("{text}");
    } else {
        print!("{text}");
        if let Some(dir) = &args.plots {
            println!("\n{} figures written to {}", figures.len(), dir.display());
        }
    }
    Ok(())
}
