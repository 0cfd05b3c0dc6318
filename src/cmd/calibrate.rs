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

use std::path::PathBuf;

use magsonde_est::outliers::OutlierPolicy;
use magsonde_est::rate_models::Latency;
use magsonde_study::calibration::{CalibrateRequest, Reductions, Sensor, parse_latency};
use magsonde_study::input::{AngleUnit, ColumnMap, Delimiter, TimeUnit};
use magsonde_study::recorded::{ClippedAmplitudes, LevelChange, Pooling};
use magsonde_workflow::calibrate::{CalibrateJob, PlotsConfig, calibrate};
use magsonde_workflow::certificate::BudgetJob;

use crate::console::{self, Console, ConsoleConfig};
use crate::error::CliResult;
use crate::io::Disk;
use crate::plots::FigureFormat;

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
#[command(after_help = "\
Examples (from the repository's folder; a test runs each of them):
  magsonde calibrate scenarios/data/arl-mr-524-table-2.csv --sensor inclined --outliers-average manual:3,4
  magsonde calibrate scenarios/recorded/rolloff-10hz.csv --sensor inclined --json
  magsonde calibrate scenarios/recorded/rolloff-2hz.csv scenarios/recorded/rolloff-5hz.csv scenarios/recorded/rolloff-10hz.csv scenarios/recorded/rolloff-20hz.csv --sensor inclined
  magsonde calibrate --manifest crates/magsonde-study/tests/data/rec_rolloff_lab/runs.csv --columns output=adc,t_s=t_ms --sensor inclined")]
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
    pub reduce: Option<Reductions>,
    /// Spin frequency (Hz) of a time series without a spin_hz column. Each record's rate is
    /// checked against its roll reference or samples (within 5 %).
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
    /// Threads reading a run sheet's files, several files, or a large file in parts
    /// [default: all cores]. Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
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
    /// Uncertainty budget (TOML, docs/uncertainty.md) of a one-rate inclined-sensor
    /// calibration: the GUM budget of b, Sf_avg, Sf_amp, θ2 and R, validated by the
    /// Monte Carlo method (JCGM 101).
    #[arg(long, value_name = "FILE")]
    pub budget: Option<PathBuf>,
    /// Write the calibration certificate (certificate.html with the figures embedded,
    /// certificate.md, certificate.json) into DIR; needs --budget.
    #[arg(long, value_name = "DIR", requires = "budget")]
    pub certificate: Option<PathBuf>,
    /// Records whose spin rates differ by at most this fraction are one rate.
    #[arg(long, default_value_t = 0.01)]
    pub rate_tolerance: f64,
    /// Also calibrate every record of a multi-rate recording as one pooled set.
    #[arg(long)]
    pub pool: bool,
    /// Known encoder offset of the roll reference (degrees); default: fitted.
    #[arg(long)]
    pub roll_offset_deg: Option<f64>,
    /// Latency τ of the phase model: `auto` (fitted when phases at ≥ 3 rates can identify
    /// it, else 0; the analysis says which), `free` (always fitted) or a fixed value in
    /// seconds such as 0 (a discretized filter or an ADC adds a delay of about half a sample).
    #[arg(long, default_value = "auto", value_parser = parse_latency)]
    pub latency: Latency,
    /// Field delimiter of the data files: `,`, `;` or `tab` (default: detected).
    #[arg(long)]
    pub delimiter: Option<Delimiter>,
    /// Column renames OURS=THEIRS, such as output=adc,t_s=t_ms (a t_ms or t_us column
    /// renamed to t_s keeps its unit unless --time-unit says otherwise).
    #[arg(long)]
    pub columns: Option<ColumnMap>,
    /// Unit of the time column: s, ms or us.
    #[arg(long)]
    pub time_unit: Option<TimeUnit>,
    /// Iteration limit of robust IRLS (--outliers huber or tukey), counting the OLS start.
    /// At the limit the last iterate is reported with a warning and `converged: false`.
    #[arg(long, default_value_t = 50)]
    pub max_iter: usize,
    /// Unit of the angle column: deg or rad (converted). Without it, angles that all lie
    /// within ±2π are refused as probably radians.
    #[arg(long, value_name = "deg|rad")]
    pub angle_unit: Option<AngleUnit>,
    /// A bias or Sf_avg that changes between rates (two sensors, or drift) is warned about
    /// but does not withhold the verdict: the rates come from one sensor in one state.
    #[arg(long)]
    pub accept_level_change: bool,
    /// Keep records with samples at the ADC rails in the amplitude line (by default they
    /// are left out, and the per-rate table names them).
    #[arg(long)]
    pub keep_clipped: bool,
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
            reduce: self.reduce,
            spin_hz: self.spin_hz,
            conf_level: self.conf_level,
            rate_tolerance: self.rate_tolerance,
            pooling: if self.pool {
                Pooling::AlsoPooled
            } else {
                Pooling::PerRate
            },
            roll_offset_deg: self.roll_offset_deg,
            latency: self.latency,
            max_iter: self.max_iter,
            delimiter: self.delimiter,
            columns: self.columns.clone(),
            time_unit: self.time_unit,
            angle_unit: self.angle_unit,
            level_change: if self.accept_level_change {
                LevelChange::Accept
            } else {
                LevelChange::Withhold
            },
            clipped_amplitudes: if self.keep_clipped {
                ClippedAmplitudes::Keep
            } else {
                ClippedAmplitudes::LeaveOut
            },
        }
    }
}

/// Run `magsonde calibrate`.
pub fn run(args: &CalibrateArgs) -> CliResult {
    let job = CalibrateJob {
        request: args.request(),
        data: args.data.clone(),
        manifest: args.manifest.clone(),
        name: args.name.clone(),
        plots: args.plots.clone().map(|dir| PlotsConfig {
            dir,
            format: args.format.into(),
        }),
        budget: args.budget.clone().map(|file| BudgetJob {
            file,
            certificate: args.certificate.clone(),
        }),
        threads: args.threads,
        min_split_bytes: magsonde_workflow::read::MIN_SPLIT_BYTES,
    };
    let console = Console::new(ConsoleConfig { chatty: true });
    let outcome = calibrate(&Disk, &console, &job)?;
    if args.json {
        return console::out(format_args!("{}\n", outcome.json));
    }
    console::out(format_args!("{}", outcome.text))?;
    if let Some(dir) = &args.plots {
        let n = outcome.figures.len();
        console::out(format_args!("\n{n} figures written to {}\n", dir.display()))?;
    }
    if let Some(dir) = &args.certificate {
        let file = dir.join("certificate.html");
        console::out(format_args!(
            "\ncertificate written to {}\n",
            file.display()
        ))?;
    }
    Ok(())
}
