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

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, anyhow, bail};
use magsonde_est::calib::{
    CalLine, CalRecord, CalibError, Calibration, CalibrationConfig, Estimate, SensorGeometry,
    calibrate,
};
use magsonde_est::ols::{FitConfig, LinearFit, OlsError};
use magsonde_est::outliers::{AfterFit, OutlierError, OutlierPolicy, PolicyOutcome};
use magsonde_est::reduce::{RecordReduction, Reduction, ReductionConfig, Series, reduce_record};
use serde::Serialize;

use crate::error::{CliError, CliResult};
use crate::io;
use crate::plots::{FigureFormat, render_into};
use magsonde_report::figures::{CalFigureConfig, calibration_figures};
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

/// The level and amplitude methods named by `--reduce`.
fn parse_reduce(s: &str) -> anyhow::Result<(Reduction, Reduction)> {
    let bad = |detail: String| {
        anyhow!(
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
#[derive(Debug, Serialize)]
struct ReducedRecord {
    record: u64,
    angle_deg: f64,
    spin_hz: f64,
    fs_hz: f64,
    samples: usize,
    reduction: RecordReduction,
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

/// Data a calibration cannot use however it is fitted: every amplitude zero
/// (no spin signal), or a single angle (a rank-deficient design). Named here
/// so that the message says what is wrong with the file, not with a matrix.
fn check_records(file: &str, records: &[CalRecord]) -> anyhow::Result<()> {
    if records.iter().all(|r| r.amplitude == 0.0) {
        bail!(
            "{file}: every amplitude is 0 ({} records); expected the amplitudes (max−min)/2 of a \
             spinning sensor, > 0 at angles with sin θm ≠ 0",
            records.len()
        );
    }
    if let Some(first) = records.first() {
        if records.len() > 1 && records.iter().all(|r| r.angle_deg == first.angle_deg) {
            bail!(
                "{file}: every record has angle_deg = {}; expected at least two different angles \
                 (one angle makes the design matrix rank-deficient)",
                first.angle_deg
            );
        }
    }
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
            let reduced = reduce_series(args, series, level, amplitude)?;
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
            render_report(&name, &file, &records, reductions.as_deref(), &cal)
        );
        if let Some(dir) = &args.plots {
            println!("\n{} figures written to {}", figures.len(), dir.display());
        }
    }
    Ok(())
}

fn reduce_series(
    args: &CalibrateArgs,
    series: &[table::SeriesRecord],
    level: Reduction,
    amplitude: Reduction,
) -> CliResult<Vec<ReducedRecord>> {
    let file = args.data.display();
    let mut out = Vec::with_capacity(series.len());
    for r in series {
        let spin_hz = match (args.spin_hz, r.spin_hz) {
            (Some(s), _) => s,
            (None, Some(s)) => s,
            (None, None) => {
                return Err(CliError::input(anyhow!(
                    "{file}: the time series has no spin_hz column; give the spin frequency with --spin-hz HZ"
                )));
            }
        };
        if !(spin_hz.is_finite() && spin_hz > 0.0) {
            return Err(CliError::input(anyhow!(
                "spin frequency {spin_hz} Hz: expected a finite number > 0"
            )));
        }
        let fs = table::sample_rate(&args.data, r).map_err(CliError::input)?;
        let s = Series::with_t0(&r.output, fs, r.t_s[0])
            .with_context(|| format!("{file}:{}: record {}", r.first_line, r.record))
            .map_err(CliError::input)?;
        let cfg = ReductionConfig {
            level,
            amplitude,
            ..ReductionConfig::new(spin_hz)
        };
        let reduction = reduce_record(&s, &cfg)
            .with_context(|| {
                format!(
                    "{file}:{}: record {} ({} samples at {fs} Hz, spin {spin_hz} Hz): cannot reduce with {level},{amplitude}",
                    r.first_line,
                    r.record,
                    r.output.len()
                )
            })
            .map_err(CliError::input)?;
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

// ---------------------------------------------------------------------------
// The readable report.

const RULE: &str = "==============================================================================";
const THIN: &str = "------------------------------------------------------------------------------";

/// A number in a fixed-width cell: fixed-point when readable, else scientific.
fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || (1e-3..1e6).contains(&a) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or_else(|| "—".to_owned(), num)
}

fn pval(p: f64) -> String {
    if p > 0.0 && p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

fn render_report(
    name: &str,
    file: &str,
    records: &[CalRecord],
    reductions: Option<&[ReducedRecord]>,
    cal: &Calibration,
) -> String {
    let mut s = String::new();
    let geometry = match cal.config.geometry {
        SensorGeometry::Orthogonal => "orthogonal sensor (Eq 3)".to_owned(),
        SensorGeometry::Inclined { mount_deg } => {
            format!("inclined sensor at θ2 = {mount_deg}° (Eq 4/5)")
        }
    };
    let _ = writeln!(s, "magsonde calibrate — {name}");
    let _ = writeln!(
        s,
        "input: {file} ({} records); {geometry}; |M| = {}; confidence level {}",
        records.len(),
        cal.config.field,
        cal.config.fit.conf_level
    );
    if let Some(red) = reductions {
        let _ = writeln!(s, "\nReductions of the time series");
        let _ = writeln!(
            s,
            "{:>6} {:>9} {:>8} {:>7} {:>12} {:>10} {:>12} {:>10}",
            "record", "angle", "spin_hz", "n", "average", "se", "amplitude", "se"
        );
        for r in red {
            let _ = writeln!(
                s,
                "{:>6} {:>9.3} {:>8} {:>7} {:>12} {:>10} {:>12} {:>10}",
                r.record,
                r.angle_deg,
                r.spin_hz,
                r.samples,
                num(r.reduction.average.value),
                opt(r.reduction.average.std_error),
                num(r.reduction.amplitude.value),
                opt(r.reduction.amplitude.std_error)
            );
        }
    }
    if let Some(line) = &cal.average_line {
        render_line(&mut s, "average", line);
    } else {
        let _ = writeln!(s, "\n{RULE}\nBias (Eq 3): mean of the averages\n{RULE}");
        if let Some(b) = &cal.bias_fit {
            let _ = writeln!(s, "outlier policy: {}", b.policy_label);
            for r in &b.removed {
                let _ = writeln!(s, "removed observation {}: {}", r.obs, r.reason);
            }
            render_downweighted(&mut s, b);
        }
        render_estimate(&mut s, "bias b", &cal.bias, "");
    }
    render_line(&mut s, "amplitude", &cal.amplitude_line);

    let _ = writeln!(s, "\n{RULE}\nScale factors\n{RULE}");
    let level = cal.config.fit.conf_level;
    let _ = writeln!(
        s,
        "{:<34} {:>11} {:>10}   {:>23}",
        "",
        "estimate",
        "std err",
        format!("{:.0}% interval", level * 100.0)
    );
    render_estimate(&mut s, "bias b", &cal.bias, "");
    if let Some(e) = &cal.sf_average {
        render_estimate(&mut s, "Sf_avg = s_avg/(|M| cos θ2)", e, "");
    }
    let label = match cal.config.geometry {
        SensorGeometry::Orthogonal => "Sf = s_amp/|M|",
        SensorGeometry::Inclined { .. } => "Sf_amp = s_amp/(|M| sin θ2)",
    };
    render_estimate(&mut s, label, &cal.sf_amplitude, "");
    if let Some(r) = &cal.ratio {
        let _ = writeln!(s, "\nRatio test (Eq 4 says Sf_amp = |Sf_avg|)");
        render_estimate(&mut s, "R = Sf_amp/|Sf_avg|", &r.ratio, "delta method");
        match r.fieller {
            Some((lo, hi)) => {
                let _ = writeln!(
                    s,
                    "{:<34} {:>11} {:>10}   [{:>10}, {:>10}]  Fieller",
                    "",
                    "",
                    "",
                    num(lo),
                    num(hi)
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "  Fieller interval unbounded: the average slope is not significantly non-zero"
                );
            }
        }
        let _ = writeln!(
            s,
            "  H0: R = 1   t = {:.3} on {:.1} df (Welch–Satterthwaite), p = {}{}",
            r.t_stat,
            r.ratio.df,
            pval(r.p_value),
            if r.p_value < 1.0 - level {
                "   → the two scale factors differ"
            } else {
                "   → no significant difference"
            }
        );
    }
    if let Some(c) = &cal.common_scale {
        let _ = writeln!(
            s,
            "\nEq 4 joint fit, one Sf for both lines (blocks weighted by 1/s²)"
        );
        render_estimate(&mut s, "bias b", &c.bias, "");
        render_estimate(&mut s, "amplitude intercept c", &c.amplitude_intercept, "");
        render_estimate(&mut s, "Sf", &c.scale_factor, "");
    }
    if let Some(j) = &cal.joint_mount {
        let _ = writeln!(
            s,
            "\nJoint fit of (b, Sf, θ2): amplitude line through the origin"
        );
        render_estimate(&mut s, "bias b", &j.bias, "");
        render_estimate(&mut s, "Sf", &j.scale_factor, "");
        render_estimate(&mut s, "θ2 (degrees)", &j.mount_deg, "");
    }
    s
}

fn render_estimate(s: &mut String, label: &str, e: &Estimate, note: &str) {
    let _ = writeln!(
        s,
        "{:<34} {:>11} {:>10}   [{:>10}, {:>10}]  {note}",
        label,
        num(e.value),
        num(e.std_error),
        num(e.ci_low),
        num(e.ci_high)
    );
}

fn render_line(s: &mut String, role: &str, line: &CalLine) {
    let out = &line.outcome;
    let _ = writeln!(
        s,
        "\n{RULE}\n{} line: {role} ~ const + {}    outlier policy: {}\n{RULE}",
        capitalize(role),
        line.x_name,
        out.policy_label
    );
    if !out.removed.is_empty() || !out.steps.is_empty() {
        let _ = writeln!(s, "Fit with all observations:");
        render_linear_table(s, &out.before, line.x_name);
        for r in &out.removed {
            let _ = writeln!(s, "removed observation {}: {}", r.obs, r.reason);
        }
        if let Some(stop) = &out.stop {
            let _ = writeln!(s, "stopped: {stop:?}");
        }
        let _ = writeln!(s, "{THIN}\nFinal fit:");
    }
    match &out.after {
        AfterFit::Linear(f) => {
            render_linear_table(s, f, line.x_name);
            render_observations(s, line, f);
        }
        AfterFit::Robust(f) => {
            let _ = writeln!(
                s,
                "Robust fit ({:?}), scale {} (MAD), {} iterations, converged: {}",
                f.norm,
                num(f.scale),
                f.iterations,
                f.converged
            );
            let labels = ["const", line.x_name];
            coef_table(
                s,
                &labels,
                &f.params,
                &f.bse,
                &f.tvalues,
                &f.pvalues,
                &f.conf_int,
                f.conf_level,
                "z",
            );
            render_downweighted(s, out);
        }
    }
}

fn render_downweighted(s: &mut String, out: &PolicyOutcome) {
    for d in &out.downweighted {
        let _ = writeln!(
            s,
            "downweighted observation {}: weight {:.3} ({})",
            d.obs, d.weight, d.reason
        );
    }
}

/// The coefficient table: coef, std err, t (or z), two-sided p and the
/// interval at `level`.
#[allow(clippy::too_many_arguments)]
fn coef_table(
    s: &mut String,
    labels: &[&str],
    params: &[f64],
    bse: &[f64],
    stat: &[f64],
    pvalues: &[f64],
    ci: &[(f64, f64)],
    level: f64,
    stat_name: &str,
) {
    let _ = writeln!(
        s,
        "{:<16} {:>11} {:>10} {:>9} {:>9} {:>10} {:>10}",
        "",
        "coef",
        "std err",
        stat_name,
        format!("P>|{stat_name}|"),
        format!("[{:.3}", (1.0 - level) / 2.0),
        format!("{:.3}]", 1.0 - (1.0 - level) / 2.0)
    );
    for (j, label) in labels.iter().enumerate() {
        let _ = writeln!(
            s,
            "{:<16} {:>11} {:>10} {:>9.3} {:>9} {:>10} {:>10}",
            label,
            num(params[j]),
            num(bse[j]),
            stat[j],
            pval(pvalues[j]),
            num(ci[j].0),
            num(ci[j].1)
        );
    }
}

fn capitalize(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().collect::<String>() + c.as_str())
        .unwrap_or_default()
}

fn render_linear_table(s: &mut String, f: &LinearFit, x_name: &str) {
    let _ = writeln!(
        s,
        "No. Observations: {:>8}     R-squared:          {:>10.4}",
        f.nobs, f.r_squared
    );
    let _ = writeln!(
        s,
        "Df Residuals:     {:>8}     Adj. R-squared:     {:>10.4}",
        f.df_resid, f.r_squared_adj
    );
    let _ = writeln!(
        s,
        "Df Model:         {:>8}     F-statistic:        {:>10}",
        f.df_model,
        opt(f.f_value)
    );
    let _ = writeln!(
        s,
        "Resid. std err:   {:>8}     Prob (F-statistic): {:>10}",
        num(f.resid_std_err),
        f.f_pvalue.map_or_else(|| "—".to_owned(), pval)
    );
    let _ = writeln!(
        s,
        "Log-Likelihood:   {:>8.3}     AIC: {:>9.3}   BIC: {:>9.3}",
        f.llf, f.aic, f.bic
    );
    let _ = writeln!(
        s,
        "Cond. No.:        {:>8}     Rank: {}",
        num(f.condition_number),
        f.rank
    );
    let _ = writeln!(s, "{THIN}");
    let labels: Vec<&str> = f
        .names
        .iter()
        .map(|n| if n == "const" { "const" } else { x_name })
        .collect();
    coef_table(
        s,
        &labels,
        &f.params,
        &f.bse,
        &f.tvalues,
        &f.pvalues,
        &f.conf_int,
        f.conf_level,
        "t",
    );
    for w in &f.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    let _ = writeln!(s, "{THIN}");
}

fn render_observations(s: &mut String, line: &CalLine, f: &LinearFit) {
    let n = f.nobs as f64;
    let p = f.k_params as f64;
    let _ = writeln!(
        s,
        "Observations (*: |ext. studentized| > 2, leverage > 2p/n = {:.3}, Cook's D > 4/n = {:.3}, or Bonferroni p < 0.05)",
        2.0 * p / n,
        4.0 / n
    );
    let _ = writeln!(
        s,
        "{:>4} {:>9} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9}",
        "obs", "x", "y", "fitted", "resid", "student", "leverage", "cooks_d", "bonf_p"
    );
    let infl = &f.influence;
    for (k, &i) in line.kept.iter().enumerate() {
        let t = infl.resid_studentized_external[k];
        let h = infl.leverage[k];
        let d = infl.cooks_distance[k];
        let b = infl.outlier_bonf_p[k];
        let flag = t.is_some_and(|t| t.abs() > 2.0)
            || h > 2.0 * p / n
            || d.is_some_and(|d| d > 4.0 / n)
            || b.is_some_and(|b| b < 0.05);
        let _ = writeln!(
            s,
            "{:>4} {:>9.4} {:>10} {:>10} {:>10} {:>9} {:>9.4} {:>9} {:>9}{}",
            i + 1,
            line.x[i],
            num(line.y[i]),
            num(f.fitted[k]),
            num(f.resid[k]),
            t.map_or_else(|| "—".to_owned(), |t| format!("{t:.3}")),
            h,
            d.map_or_else(|| "—".to_owned(), |d| format!("{d:.4}")),
            b.map_or_else(|| "—".to_owned(), pval),
            if flag { " *" } else { "" }
        );
    }
    let removed: Vec<usize> = line.outcome.removed.iter().map(|r| r.obs).collect();
    for &o in &removed {
        let i = o - 1;
        let _ = writeln!(
            s,
            "{:>4} {:>9.4} {:>10}   (removed)",
            o,
            line.x[i],
            num(line.y[i])
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
