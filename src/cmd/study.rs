//! `magsonde study [--full] [--out DIR] [--format png|svg] [--quiet] [--threads T]`:
//! the discrepancy study. It is also what `magsonde` with no arguments runs.
//!
//! ARL-MR-524 found, for the same magnetometer, Sf ≈ 82.0 from the average line
//! and 69.5 from the peak-to-peak line (data set 2; −80.9 and 65.8 for data set
//! 4), guessed that the sensor's bandwidth is too low for the spin rate, and
//! asked for a frequency experiment. The study answers with quantified
//! hypotheses, their signatures, and what the report's own data can and cannot
//! tell apart. It writes, in `DIR` (default `out/`), all atomically:
//!
//! - `report.md`: every conclusion with its numbers and uncertainties, every
//!   figure linked by a relative path;
//! - `report-figures/`: the calibration figures (line of best fit, residuals,
//!   Q–Q, influence) of the report's four data sets with the report's choices;
//! - `hypotheses/<scenario>/`: the Monte Carlo run of each embedded
//!   `scenarios/discrepancy/*.toml` (summary.json, summary.csv,
//!   scenario.resolved.toml, `figures/` with the sweep figures);
//! - `frequency/`: the phase-lag figure of the frequency experiment and its
//!   table (`phase-lag.csv`).
//!
//! Sections of report.md:
//! 1. **Reproducing the report**: the four tables calibrated with the
//!    report's outlier choices and with the iterative Bonferroni policy, and the
//!    printed-vs-computed differences.
//! 2. **Inverse fits**: for data sets 2 and 4, what each candidate explanation
//!    would need (its parameter, with a 95 % interval) to produce the observed
//!    ratio, and which explanations one spin rate cannot tell apart.
//! 3. **Hypothesis Monte Carlo**: per scenario, the ratio over its sweep with
//!    Monte Carlo standard errors.
//! 4. **The frequency experiment**: the fitted cut-off from the simulated
//!    roll-off sweep, the signatures of roll-off, mount error and sampling, and
//!    the phase lag of a first-order sensor against atan(f/fc).
//!
//! The quick study (the default) runs every scenario with
//! `min(own trials, QUICK_TRIALS)` trials; `--full` with the scenarios' own.
//! No value in any output is NaN: an undefined number prints as "—".

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, anyhow};
use magsonde_est::calib::{Calibration, CalibrationConfig, Estimate, SensorGeometry, calibrate};
use magsonde_est::ols::FitConfig;
use magsonde_est::outliers::OutlierPolicy;
use magsonde_est::reduce::{Series, sine_fit_3};
use magsonde_est::{freq, inverse};
use magsonde_mc::engine::RunResult;
use magsonde_mc::scenario::Scenario;
use magsonde_mc::summary::SummaryRow;
use magsonde_plot::{Curve, FigureConfig, Quantity, SweepPlot, SweepPoint, SweepSeries};
use magsonde_sim::{Bandwidth, Discretization, Noise, RecordKey, Simulator};

use crate::cmd::run::{RunSettings, run_scenario};
use crate::error::{CliError, CliResult};
use crate::io;
use crate::plots::{FigureFormat, render_into};
use magsonde_report::figures::{CalFigureConfig, calibration_figures, sanitize_name};
use magsonde_study::input::{self as table, Data};

/// Trials per scenario of the quick study (capped at the scenario's own count).
pub const QUICK_TRIALS: u64 = 200;

/// Largest accepted |measured − discrete-filter| phase lag (radians) of the
/// noise-free phase-lag experiment: the steady-state response of the
/// discretized filter is exact, so only round-off and the start-up transient
/// left after the warm-up remain.
pub const PHASE_LAG_TOL_RAD: f64 = 1e-6;

/// Field magnitude |M| of the report (gauss).
const FIELD: f64 = 0.46;
/// Nominal mount angle θ2 of the report's inclined sensors (degrees).
const MOUNT_DEG: f64 = 75.0;

/// The report's four tables, embedded.
const TABLES: [(&str, &str); 4] = [
    (
        "arl-mr-524-table-1",
        include_str!("../../scenarios/data/arl-mr-524-table-1.csv"),
    ),
    (
        "arl-mr-524-table-2",
        include_str!("../../scenarios/data/arl-mr-524-table-2.csv"),
    ),
    (
        "arl-mr-524-table-3",
        include_str!("../../scenarios/data/arl-mr-524-table-3.csv"),
    ),
    (
        "arl-mr-524-table-4",
        include_str!("../../scenarios/data/arl-mr-524-table-4.csv"),
    ),
];

/// Every scenario of `scenarios/discrepancy/`, embedded as (file name, text),
/// in file-name order. A test checks that this list equals the directory.
pub const DISCREPANCY_SCENARIOS: &[(&str, &str)] = &[
    (
        "a-rolloff-first-order.toml",
        include_str!("../../scenarios/discrepancy/a-rolloff-first-order.toml"),
    ),
    (
        "a-rolloff-second-order.toml",
        include_str!("../../scenarios/discrepancy/a-rolloff-second-order.toml"),
    ),
    (
        "b-mount-error.toml",
        include_str!("../../scenarios/discrepancy/b-mount-error.toml"),
    ),
    (
        "c-sampling.toml",
        include_str!("../../scenarios/discrepancy/c-sampling.toml"),
    ),
    (
        "d-quantization.toml",
        include_str!("../../scenarios/discrepancy/d-quantization.toml"),
    ),
    (
        "e-noise-bias.toml",
        include_str!("../../scenarios/discrepancy/e-noise-bias.toml"),
    ),
    (
        "f-noninteger-cycles.toml",
        include_str!("../../scenarios/discrepancy/f-noninteger-cycles.toml"),
    ),
    (
        "frequency-mount.toml",
        include_str!("../../scenarios/discrepancy/frequency-mount.toml"),
    ),
    (
        "frequency-rolloff.toml",
        include_str!("../../scenarios/discrepancy/frequency-rolloff.toml"),
    ),
    (
        "frequency-sampling.toml",
        include_str!("../../scenarios/discrepancy/frequency-sampling.toml"),
    ),
    (
        "g-spin-axis-alignment.toml",
        include_str!("../../scenarios/discrepancy/g-spin-axis-alignment.toml"),
    ),
    (
        "h-eq5-scale-factors.toml",
        include_str!("../../scenarios/discrepancy/h-eq5-scale-factors.toml"),
    ),
];

/// Arguments of `magsonde study`.
#[derive(Debug, Clone, clap::Args)]
pub struct StudyArgs {
    /// Run every scenario with its own trial count (default: the quick study,
    /// at most 200 trials per scenario).
    #[arg(long)]
    pub full: bool,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Figure format.
    #[arg(long, value_enum, default_value_t = FigureFormat::Png)]
    pub format: FigureFormat,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Worker threads [default: all cores]. Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Override every scenario's trial count (for tests).
    #[arg(long, hide = true)]
    pub trials: Option<u64>,
}

impl StudyArgs {
    /// The quick study into `out/` with PNG figures, as `magsonde` with no
    /// arguments runs it.
    pub fn default_job() -> Self {
        Self {
            full: false,
            out: PathBuf::from("out"),
            format: FigureFormat::Png,
            quiet: false,
            threads: None,
            trials: None,
        }
    }
}

// ---------------------------------------------------------------------------
// Formatting.

/// `x` with `prec` decimals, "—" if undefined. A negative zero prints as 0.
fn f(x: f64, prec: usize) -> String {
    if x.is_finite() {
        let s = format!("{x:.prec$}");
        if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
            s[1..].to_owned()
        } else {
            s
        }
    } else {
        "—".to_owned()
    }
}

/// A standard error: `prec` decimals, or two significant digits in scientific
/// form when that would print as zero; "—" if undefined.
fn se(x: f64, prec: usize) -> String {
    if x.is_finite() && x != 0.0 && x.abs() < 0.5 * 10f64.powi(-(prec as i32)) {
        format!("{x:.1e}")
    } else {
        f(x, prec)
    }
}

fn fo(x: Option<f64>, prec: usize) -> String {
    x.map_or_else(|| "—".to_owned(), |v| f(v, prec))
}

/// A p-value: fixed point, or scientific below 10⁻⁴.
fn pv(p: f64) -> String {
    if !p.is_finite() {
        "—".to_owned()
    } else if p > 0.0 && p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

/// `value ± se [lo, hi]`.
fn est(e: &Estimate, prec: usize) -> String {
    format!(
        "{} ± {} [{}, {}]",
        f(e.value, prec),
        f(e.std_error, prec),
        f(e.ci_low, prec),
        f(e.ci_high, prec)
    )
}

/// `y = s x + c` with the coefficients rounded to `prec` decimals.
fn line_eq(slope: f64, intercept: f64, prec: usize) -> String {
    let c = f(intercept.abs(), prec);
    let sign = if intercept < 0.0 && c.chars().any(|ch| ch.is_ascii_digit() && ch != '0') {
        "-"
    } else {
        "+"
    };
    format!("y = {}x {sign} {c}", f(slope, prec))
}

/// Path of `p` relative to `base` with `/` separators (for report links).
fn rel(base: &Path, p: &Path) -> String {
    let r = p.strip_prefix(base).unwrap_or(p);
    r.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

struct Progress {
    quiet: bool,
    start: Instant,
}

impl Progress {
    fn say(&self, msg: &str) {
        if !self.quiet {
            eprintln!("[{:6.1} s] {msg}", self.start.elapsed().as_secs_f64());
        }
    }
}

// ---------------------------------------------------------------------------
// 1. Reproducing the report.

/// One calibration of the study: a data set with one set of outlier choices.
struct CalCase {
    /// Data-set label (figure names, headings).
    label: String,
    /// What was removed, in words.
    choice: String,
    cal: Calibration,
}

fn policy(s: &str) -> CliResult<OutlierPolicy> {
    s.parse::<OutlierPolicy>()
        .map_err(|e| CliError::runtime(anyhow!("outlier policy `{s}`: {e}")))
}

fn load_table(i: usize) -> CliResult<Vec<magsonde_est::calib::CalRecord>> {
    let (name, text) = TABLES[i];
    let path = PathBuf::from(format!("scenarios/data/{name}.csv (embedded)"));
    match table::parse(&path, text).map_err(CliError::runtime)? {
        Data::Table(rows) => Ok(rows),
        Data::Series(_) => Err(CliError::runtime(anyhow!(
            "{}: expected a reduced table",
            path.display()
        ))),
    }
}

fn run_cal(ds: usize, inclined: bool, average: &str, amplitude: &str) -> CliResult<Calibration> {
    let records = load_table(ds)?;
    let cfg = CalibrationConfig {
        field: FIELD,
        geometry: if inclined {
            SensorGeometry::Inclined {
                mount_deg: MOUNT_DEG,
            }
        } else {
            SensorGeometry::Orthogonal
        },
        fit: FitConfig::default(),
        average_outliers: policy(average)?,
        amplitude_outliers: policy(amplitude)?,
    };
    calibrate(&records, &cfg)
        .with_context(|| format!("cannot calibrate data set {}", ds + 1))
        .map_err(CliError::runtime)
}

/// The report's calibrations (with the data-set 1 step without observation 3),
/// and the iterative Bonferroni ones.
struct Reproduction {
    report: Vec<CalCase>,
    bonferroni: Vec<CalCase>,
}

fn reproduce() -> CliResult<Reproduction> {
    let specs: [(usize, bool, &str, &str, &str, &str); 5] = [
        (
            0,
            false,
            "none",
            "manual:3",
            "data set 1, step",
            "amplitude line without obs 3",
        ),
        (
            0,
            false,
            "none",
            "manual:3,5",
            "data set 1",
            "amplitude line without obs 3 and 5",
        ),
        (
            1,
            true,
            "manual:3,4",
            "none",
            "data set 2",
            "average line without obs 3 and 4",
        ),
        (2, false, "none", "none", "data set 3", "all observations"),
        (
            3,
            true,
            "manual:1,3",
            "none",
            "data set 4",
            "average line without obs 1 and 3",
        ),
    ];
    let mut report = Vec::new();
    for (ds, inclined, avg, amp, label, choice) in specs {
        report.push(CalCase {
            label: label.to_owned(),
            choice: choice.to_owned(),
            cal: run_cal(ds, inclined, avg, amp)?,
        });
    }
    let mut bonferroni = Vec::new();
    for ds in 0..4 {
        let inclined = ds == 1 || ds == 3;
        let cal = run_cal(ds, inclined, "bonferroni", "bonferroni")?;
        bonferroni.push(CalCase {
            label: format!("data set {}", ds + 1),
            choice: "iterative Bonferroni (α = 0.05) on both lines".to_owned(),
            cal,
        });
    }
    Ok(Reproduction { report, bonferroni })
}

fn removed_list(cal: &Calibration) -> (String, String) {
    let list = |mut v: Vec<usize>| {
        v.sort_unstable();
        if v.is_empty() {
            "none".to_owned()
        } else {
            v.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let avg = match (&cal.average_line, &cal.bias_fit) {
        (Some(l), _) => l.outcome.removed.iter().map(|r| r.obs).collect(),
        (None, Some(b)) => b.removed.iter().map(|r| r.obs).collect(),
        (None, None) => Vec::new(),
    };
    let amp = cal
        .amplitude_line
        .outcome
        .removed
        .iter()
        .map(|r| r.obs)
        .collect();
    (list(avg), list(amp))
}

fn write_cal_table(s: &mut String, case: &CalCase) {
    let cal = &case.cal;
    let _ = writeln!(s, "\n#### {} — {}\n", capitalize(&case.label), case.choice);
    let _ = writeln!(s, "| quantity | estimate ± std err [95 % CI] |");
    let _ = writeln!(s, "|---|---|");
    if let Some(l) = &cal.average_line {
        let _ = writeln!(
            s,
            "| average line (n = {}) | {} ; slope {} , intercept {} |",
            l.kept.len(),
            line_eq(l.slope.value, l.intercept.value, 2),
            est(&l.slope, 4),
            est(&l.intercept, 4)
        );
    }
    let l = &cal.amplitude_line;
    let _ = writeln!(
        s,
        "| amplitude line (n = {}) | {} ; slope {} , intercept {} |",
        l.kept.len(),
        line_eq(l.slope.value, l.intercept.value, 2),
        est(&l.slope, 4),
        est(&l.intercept, 4)
    );
    let _ = writeln!(s, "| bias b (bits) | {} |", est(&cal.bias, 2));
    if let Some(e) = &cal.sf_average {
        let _ = writeln!(s, "| Sf_avg = s_avg/(\\|M\\| cos θ2) | {} |", est(e, 2));
    }
    let amp_label = match cal.config.geometry {
        SensorGeometry::Orthogonal => "Sf = s_amp/\\|M\\|",
        SensorGeometry::Inclined { .. } => "Sf_amp = s_amp/(\\|M\\| sin θ2)",
    };
    let _ = writeln!(s, "| {amp_label} | {} |", est(&cal.sf_amplitude, 2));
    if let Some(r) = &cal.ratio {
        let _ = writeln!(
            s,
            "| R = Sf_amp/\\|Sf_avg\\| (delta method) | {} |",
            est(&r.ratio, 4)
        );
        let _ = writeln!(
            s,
            "| R, Fieller 95 % interval | {} |",
            r.fieller.map_or_else(
                || "unbounded (average slope not significant)".to_owned(),
                |(lo, hi)| format!("[{}, {}]", f(lo, 4), f(hi, 4))
            )
        );
        let _ = writeln!(
            s,
            "| H0: R = 1 | t = {} on {} df, p = {} |",
            f(r.t_stat, 3),
            f(r.ratio.df, 1),
            pv(r.p_value)
        );
    }
    if let Some(j) = &cal.joint_mount {
        let _ = writeln!(
            s,
            "| joint fit (b, Sf, θ2) | b = {}, Sf = {}, θ2 = {}° |",
            est(&j.bias, 2),
            est(&j.scale_factor, 2),
            est(&j.mount_deg, 2)
        );
        if j.mount_deg.value > 90.0 {
            let _ = writeln!(
                s,
                "| θ2 > 90°: reversed polarity | the same sensor read as Sf < 0 at θ2 = 180° − {} = {}° |",
                f(j.mount_deg.value, 2),
                f(180.0 - j.mount_deg.value, 2)
            );
        }
    }
}

fn capitalize(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().collect::<String>() + c.as_str())
        .unwrap_or_default()
}

/// The printed-vs-computed table: the report's printed numbers (constants
/// quoted from ARL-MR-524 §4) against the values computed here.
fn write_printed_vs_computed(s: &mut String, rep: &Reproduction) {
    let [step1, ds1, ds2, ds3, ds4] = [0, 1, 2, 3, 4].map(|i| &rep.report[i].cal);
    let sin2 = MOUNT_DEG.to_radians().sin();
    let cos2 = MOUNT_DEG.to_radians().cos();
    let r2 = |x: f64| (x * 100.0).round() / 100.0;
    let avg = |c: &Calibration| {
        c.average_line
            .as_ref()
            .map(|l| (l.slope.value, l.intercept.value))
    };
    let amp = |c: &Calibration| {
        (
            c.amplitude_line.slope.value,
            c.amplitude_line.intercept.value,
        )
    };
    let sfa = |c: &Calibration| c.sf_average.as_ref().map_or(f64::NAN, |e| e.value);
    let _ = writeln!(
        s,
        "\n### Printed against computed\n\n| data set | quantity | printed in ARL-MR-524 | computed | why they differ |\n|---|---|---|---|---|"
    );
    let (s1, _) = amp(step1);
    let _ = writeln!(
        s,
        "| 1 | Sf without obs 3 | 25.96 | {} | the report divided the rounded slope: {}/0.46 = {} (unrounded slope {}) |",
        f(step1.sf_amplitude.value, 2),
        f(r2(s1), 2),
        f(r2(s1) / FIELD, 3),
        f(s1, 4)
    );
    let (s1b, c1b) = amp(ds1);
    let _ = writeln!(
        s,
        "| 1 | line without obs 3 and 5 | y = 11.33 + 0.08x | {} | coefficients swapped in print; Sf {} uses the slope |",
        line_eq(s1b, c1b, 2),
        f(ds1.sf_amplitude.value, 2)
    );
    if let Some((sa, ca)) = avg(ds2) {
        let _ = writeln!(
            s,
            "| 2 | average line, Sf_avg | y = 9.76x + 88.77, Sf 81.98 | {}, Sf_avg {} | rounded slope: {}/(0.46 cos 75°) = {} |",
            line_eq(sa, ca, 2),
            f(sfa(ds2), 2),
            f(r2(sa), 2),
            f(r2(sa) / (FIELD * cos2), 3)
        );
    }
    let (sp, cp) = amp(ds2);
    let _ = writeln!(
        s,
        "| 2 | peak-to-peak line, Sf_amp | y = 30.87x + 0.14, Sf 69.48 | {}, Sf_amp {} | same |",
        line_eq(sp, cp, 2),
        f(ds2.sf_amplitude.value, 2)
    );
    let (s3, c3) = amp(ds3);
    let _ = writeln!(
        s,
        "| 3 | bias; line; Sf | 124.67; y = 9.95x + 0.19; Sf 22.39 | {}; {}; Sf {} | 22.39 = {}/(0.46 sin 75°) = {}: the inclined sensor's sin θ2 applied to an orthogonal sensor (Eq 3 gives slope/0.46) |",
        f(ds3.bias.value, 2),
        line_eq(s3, c3, 2),
        f(ds3.sf_amplitude.value, 2),
        f(s3, 4),
        f(s3 / (FIELD * sin2), 2)
    );
    if let Some((sa, ca)) = avg(ds4) {
        let _ = writeln!(
            s,
            "| 4 | average line, Sf_avg | y = -9.63x + 74.22, Sf -80.89 | {}, Sf_avg {} | rounded slope: {}/(0.46 cos 75°) = {} |",
            line_eq(sa, ca, 2),
            f(sfa(ds4), 2),
            f(r2(sa), 2),
            f(r2(sa) / (FIELD * cos2), 3)
        );
    }
    let (sp4, cp4) = amp(ds4);
    let _ = writeln!(
        s,
        "| 4 | peak-to-peak line, Sf_amp | y = 29.25x + 0.06, Sf 65.83 | {}, Sf_amp {} | same (all nine records) |",
        line_eq(sp4, cp4, 2),
        f(ds4.sf_amplitude.value, 2)
    );
}

fn write_bonferroni_table(s: &mut String, rep: &Reproduction) {
    let _ = writeln!(
        s,
        "\n### The same tables under the iterative Bonferroni outlier test (α = 0.05)\n\n| data set | removed (average/bias) | removed (amplitude) | Sf_avg [95 % CI] | Sf_amp [95 % CI] | R [Fieller 95 % CI] | p (R = 1) |\n|---|---|---|---|---|---|---|"
    );
    for c in &rep.bonferroni {
        let (a, b) = removed_list(&c.cal);
        let ci = |e: &Estimate| {
            format!(
                "{} [{}, {}]",
                f(e.value, 2),
                f(e.ci_low, 2),
                f(e.ci_high, 2)
            )
        };
        let (r, p) = match &c.cal.ratio {
            Some(r) => (
                format!(
                    "{} {}",
                    f(r.ratio.value, 4),
                    r.fieller.map_or_else(
                        || "[unbounded]".to_owned(),
                        |(lo, hi)| format!("[{}, {}]", f(lo, 4), f(hi, 4))
                    )
                ),
                pv(r.p_value),
            ),
            None => ("—".to_owned(), "—".to_owned()),
        };
        let _ = writeln!(
            s,
            "| {} | {a} | {b} | {} | {} | {r} | {p} |",
            c.label.trim_start_matches("data set "),
            c.cal.sf_average.as_ref().map_or_else(|| "—".to_owned(), ci),
            ci(&c.cal.sf_amplitude)
        );
    }
}

// ---------------------------------------------------------------------------
// 2. Inverse fits.

/// Samples per record assumed by the noise-bias inversion (the report gives no
/// sample rate); quoted in the report.
const ASSUMED_SAMPLES_PER_RECORD: usize = 32;

fn write_inverse(s: &mut String, rep: &Reproduction) -> CliResult {
    let _ = writeln!(
        s,
        "\n## 2. What each explanation would need: inverse fits on the report's own data\n\nFor the inclined sensors (data sets 2 and 4, calibrated as the report did) `magsonde_est::inverse::invert_all` solves, for each candidate explanation, the value of its parameter that turns a sensor with Sf_amp = |Sf_avg| into the observed ratio R, and maps the ratio's 95 % Fieller interval through the same inverse. Context: LSB = 1 bit, one record per table row, the regressor angles of the records each line used, and an assumed {ASSUMED_SAMPLES_PER_RECORD} samples per record for the noise-bias map (the report gives no sample rate)."
    );
    for (idx, ds) in [(2usize, 1usize), (4, 3)] {
        let case = &rep.report[idx];
        let cal = &case.cal;
        let Some(r) = &cal.ratio else { continue };
        let (lo, hi) = r.fieller.unwrap_or((r.ratio.ci_low, r.ratio.ci_high));
        let obs = inverse::RatioObservation {
            ratio: r.ratio.value,
            ci_low: lo,
            ci_high: hi,
            mount_deg: MOUNT_DEG,
        };
        let records = load_table(ds)?;
        let ctx = inverse::InverseContext::from_calibration(
            &records,
            cal,
            1.0,
            ASSUMED_SAMPLES_PER_RECORD,
        )
        .map_err(CliError::runtime)?;
        let fits = inverse::invert_all(&obs, &ctx)
            .with_context(|| format!("cannot invert the ratio of data set {}", ds + 1))
            .map_err(CliError::runtime)?;
        let _ = writeln!(
            s,
            "\n### Data set {} — R = {} (Fieller 95 % CI [{}, {}])\n\n| explanation | parameter | value | 95 % CI | plausible? | why |\n|---|---|---|---|---|---|",
            ds + 1,
            f(obs.ratio, 4),
            f(lo, 4),
            f(hi, 4)
        );
        for fit in &fits {
            let unit = if fit.unit.is_empty() {
                String::new()
            } else {
                format!(" ({})", fit.unit)
            };
            let _ = writeln!(
                s,
                "| {} (`{}`) | {}{unit} | {} | {} | {} | {} |",
                fit.title,
                fit.hypothesis,
                fit.parameter.replace('|', "\\|"),
                fo(fit.value, 4),
                fit.ci.map_or_else(
                    || "—".to_owned(),
                    |(a, b)| format!("[{}, {}]", f(a, 4), f(b, 4))
                ),
                fit.plausibility,
                fit.explanation.replace('|', "\\|").replace('\n', " ")
            );
        }
        let same = inverse::indistinguishable(&fits);
        let _ = writeln!(
            s,
            "\nPlausible explanations that this single-frequency data set cannot tell apart: {}.",
            if same.is_empty() {
                "none".to_owned()
            } else {
                same.iter()
                    .map(|h| format!("`{h}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
    }
    let _ = writeln!(
        s,
        "\n**What one spin rate cannot tell apart, and why.** A first- or second-order roll-off (|H(f_spin)| < 1), a mount angle different from the nominal 75° (the amplitude line scales with sin θ2,true/sin 75° and the average line with cos θ2,true/cos 75°), and Eq 5's two scale factors (Sf₂ ≠ Sf₁) each multiply the amplitude slope by one constant at one spin rate and leave both lines straight, with the same intercepts and the same scatter: the report's data, all taken at one spin rate, are fitted equally well by each of them, and their inverse values above are all physically reasonable. (The joint fit of (b, Sf, θ2) in section 1 is the mount-error reading of the same two slopes.) The same holds for too few samples per cycle if the sample clock were locked to the spin with the crest between samples (`c2-crest-locked-phase`: a constant factor cos(π·f_spin/fs) without extra scatter). Only the frequency experiment separates them — a roll-off makes R fall with the spin rate and delays the sinusoid by atan(f/fc), crest sampling makes it depend on fs/f_spin, a mount error or Eq 5 keeps R constant in f (section 4) — and only a measurement of the mount angle separates a mount error from Eq 5. Explanations graded implausible or impossible above contradict something else in the tables (the amplitude scatter, the zero amplitudes at θm = 0° and 180°, or the size of the effect a bounded error can make)."
    );
    Ok(())
}

// ---------------------------------------------------------------------------
// 3. Hypothesis Monte Carlo.

/// One hypothesis run.
struct HypothesisRun {
    /// File stem of the scenario (the output folder name).
    stem: String,
    scenario: Scenario,
    result: RunResult,
    dir: PathBuf,
    figures: Vec<PathBuf>,
}

fn run_hypotheses(
    args: &StudyArgs,
    out: &Path,
    progress: &Progress,
) -> CliResult<Vec<HypothesisRun>> {
    let mut runs = Vec::new();
    for (file, text) in DISCREPANCY_SCENARIOS {
        let stem = file.trim_end_matches(".toml").to_owned();
        let label = format!("scenarios/discrepancy/{file} (embedded)");
        let mut sc = Scenario::parse(&label, text).map_err(CliError::runtime)?;
        let trials = match (args.trials, args.full) {
            (Some(t), _) => Some(t),
            (None, true) => None,
            (None, false) => Some(sc.monte_carlo.trials.min(QUICK_TRIALS)),
        };
        sc.override_monte_carlo(trials, None)
            .map_err(CliError::runtime)?;
        let dir = out.join("hypotheses").join(&stem);
        progress.say(&format!(
            "hypothesis {stem}: {} sweep point(s), {} trials each",
            sc.sweep.as_ref().map_or(1, magsonde_mc::sweep::Sweep::len),
            sc.monte_carlo.trials
        ));
        let settings = RunSettings {
            threads: args.threads,
            progress_bar: false,
            figures: Some(args.format),
            distributions: false,
        };
        let outcome = run_scenario(&sc, &dir, &settings)?;
        runs.push(HypothesisRun {
            stem,
            scenario: sc,
            result: outcome.result,
            dir,
            figures: outcome.figures,
        });
    }
    Ok(runs)
}

fn row<'a>(r: &'a RunResult, point: usize, est: &str, q: &str) -> Option<&'a SummaryRow> {
    r.points
        .get(point)?
        .rows
        .iter()
        .find(|x| x.estimator == est && x.quantity == q)
}

fn sweep_label(p: &magsonde_mc::sweep::SweepPoint) -> String {
    if p.assignments.is_empty() {
        "(no sweep)".to_owned()
    } else {
        p.assignments
            .iter()
            .map(|(k, v)| format!("{} = {}", k.rsplit('.').next().unwrap_or(k), fmt_num(*v)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Shortest readable form of a swept value.
fn fmt_num(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_owned()
}

/// Mean ± Monte Carlo standard error of a summary row.
fn mean_se(r: Option<&SummaryRow>, prec: usize) -> String {
    match r {
        Some(r) => match r.mean {
            Some(m) => format!(
                "{} ± {}",
                f(m, prec),
                r.mc_se_mean.map_or_else(|| "—".to_owned(), |e| se(e, prec))
            ),
            None => "—".to_owned(),
        },
        None => "—".to_owned(),
    }
}

/// The headline of a hypothesis: per estimator, the ratio's range over the sweep.
fn headline(run: &HypothesisRun) -> Vec<String> {
    let mut out = Vec::new();
    for e in &run.scenario.analysis.estimators {
        let vals: Vec<(usize, f64, f64)> = run
            .result
            .points
            .iter()
            .filter_map(|p| {
                let r = row(&run.result, p.point.index, &e.name, "ratio")?;
                Some((p.point.index, r.mean?, r.mc_se_mean.unwrap_or(f64::NAN)))
            })
            .collect();
        let Some(lo) = vals.iter().min_by(|a, b| a.1.total_cmp(&b.1)) else {
            continue;
        };
        let hi = vals.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or(lo);
        let at = |i: usize| sweep_label(&run.result.points[i].point);
        out.push(format!(
            "`{}` ({} + {}): ratio Sf_amp/|Sf_avg| from {} ± {} ({}) to {} ± {} ({})",
            e.name,
            e.level,
            e.amplitude,
            f(lo.1, 4),
            se(lo.2, 4),
            at(lo.0),
            f(hi.1, 4),
            se(hi.2, 4),
            at(hi.0)
        ));
    }
    out
}

fn write_hypothesis(s: &mut String, base: &Path, run: &HypothesisRun) {
    let _ = writeln!(s, "\n### `{}` — {}\n", run.stem, run.scenario.description);
    let _ = writeln!(
        s,
        "Outputs: [summary.json]({0}/summary.json), [summary.csv]({0}/summary.csv), [scenario.resolved.toml]({0}/scenario.resolved.toml); {1} trials per sweep point.\n",
        rel(base, &run.dir),
        run.scenario.monte_carlo.trials
    );
    for h in headline(run) {
        let _ = writeln!(s, "- {h}");
    }
    let ests = &run.scenario.analysis.estimators;
    let _ = write!(s, "\n| point | sweep | \\|H(f_spin)\\| |");
    for e in ests {
        let _ = write!(s, " `{}` ratio ± MC s.e. |", e.name);
    }
    let _ = write!(s, "\n|---|---|---|");
    for _ in ests {
        let _ = write!(s, "---|");
    }
    let _ = writeln!(s);
    for p in &run.result.points {
        let _ = write!(
            s,
            "| {} | {} | {} |",
            p.point.index,
            sweep_label(&p.point),
            f(p.filter.spin_gain, 4)
        );
        for e in ests {
            let _ = write!(
                s,
                " {} |",
                mean_se(row(&run.result, p.point.index, &e.name, "ratio"), 4)
            );
        }
        let _ = writeln!(s);
    }
    let sweeps: Vec<&PathBuf> = run
        .figures
        .iter()
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("sweep-"))
        })
        .collect();
    if !sweeps.is_empty() {
        let _ = writeln!(s);
        for p in sweeps {
            let name = p
                .file_stem()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            let _ = writeln!(s, "![{name}]({})", rel(base, p));
        }
    }
}

// ---------------------------------------------------------------------------
// 4. Phase lag.

/// One frequency of the phase-lag experiment.
struct LagPoint {
    spin_hz: f64,
    /// Measured lag (rad): ideal phase − fitted phase, wrapped to (−π, π].
    measured: f64,
    /// −arg H_analog(f).
    analog: f64,
    /// −arg H_discrete(f) (`Simulator::spin_response`).
    discrete: f64,
    /// |analytic ideal phase − sine fit of the ideal stage| (rad).
    ideal_check: f64,
}

fn wrap(x: f64) -> f64 {
    let y = x.rem_euclid(TAU);
    if y > PI { y - TAU } else { y }
}

/// Simulate one noise-free record per sweep point of `sc` (the sensor's
/// roll-off kept, noise and ADC removed), fit sine3 and compare the fitted
/// phase with the ideal signal's.
///
/// The ideal transverse term is `K sin(θs(t) + χ)`, `θs = φ0 + 2πft`,
/// `K = Sf₂ |M| ρ sin θm` (signed), `χ = atan2(u_y, u_x)` the phase offset of
/// the sensor axis in the roll plane; in the sine-fit convention
/// `y = C + A cos(2πft + φ)` its phase is `φ_ideal = φ0 + χ − π/2 (+ π if K < 0)`.
/// A filter H multiplies it by |H| and adds arg H, so the lag is
/// `φ_ideal − φ_fit = −arg H(f)`.
fn phase_lag(sc: &Scenario) -> CliResult<Vec<LagPoint>> {
    let points = sc.points().map_err(CliError::runtime)?;
    let mut out = Vec::new();
    for (p, psc) in points {
        let sensor = psc.sensor.clone().with_noise(Noise::none()).with_adc(None);
        let spec = psc.experiment.record.clone();
        let sim = Simulator::new(sensor.clone(), spec).map_err(CliError::runtime)?;
        let angle = psc
            .experiment
            .angles_deg
            .iter()
            .copied()
            .max_by(|a, b| {
                a.to_radians()
                    .sin()
                    .abs()
                    .total_cmp(&b.to_radians().sin().abs())
            })
            .unwrap_or(90.0);
        let mut rng = RecordKey::new(psc.monte_carlo.seed, p.index as u64, 0, 0).rng();
        let rec = sim
            .simulate_record(angle, &mut rng)
            .map_err(CliError::runtime)?;
        let t0 = rec.t_s.first().copied().unwrap_or(0.0);
        let fit = |y: &[f64]| -> CliResult<f64> {
            let series = Series::with_t0(y, rec.fs_hz, t0).map_err(CliError::runtime)?;
            Ok(sine_fit_3(&series, rec.spin_hz)
                .map_err(CliError::runtime)?
                .phase_rad)
        };
        let u = sensor.geometry.sensor_unit_vector();
        let chi = u[1].atan2(u[0]);
        let k = sensor.transfer.sf_transverse() * angle.to_radians().sin();
        let ideal = rec.roll_phase_rad + chi - FRAC_PI_2 + if k < 0.0 { PI } else { 0.0 };
        let ideal_fit = fit(&rec.ideal)?;
        let measured = wrap(ideal - fit(&rec.filtered)?);
        let analog = -sim
            .analog_filter_response(rec.spin_hz)
            .map_err(CliError::runtime)?
            .phase_rad;
        out.push(LagPoint {
            spin_hz: rec.spin_hz,
            measured,
            analog,
            discrete: -sim.spin_response().phase_rad,
            ideal_check: wrap(ideal - ideal_fit).abs(),
        });
    }
    Ok(out)
}

fn first_order_cutoff(b: &Bandwidth) -> Option<f64> {
    match b {
        Bandwidth::FirstOrder { fc_hz } => Some(*fc_hz),
        Bandwidth::Butterworth { order: 1, fc_hz } => Some(*fc_hz),
        _ => None,
    }
}

fn write_lag_figure(
    dir: &Path,
    lags: &[LagPoint],
    fc: Option<f64>,
    format: FigureFormat,
) -> CliResult<PathBuf> {
    io::ensure_dir(dir)?;
    let series = vec![SweepSeries {
        label: "measured lag (sine3 fit, noise-free record)".into(),
        points: lags
            .iter()
            .map(|l| SweepPoint {
                x: l.spin_hz,
                mean: l.measured.to_degrees(),
                mean_error: 0.0,
                band: None,
            })
            .collect(),
    }];
    let mut analytic = vec![Curve {
        label: "discrete filter −arg H_d(f) (Simulator::spin_response)".into(),
        points: lags
            .iter()
            .map(|l| (l.spin_hz, l.discrete.to_degrees()))
            .collect(),
    }];
    if let (Some(fc), Some(lo), Some(hi)) = (
        fc,
        lags.first().map(|l| l.spin_hz),
        lags.last().map(|l| l.spin_hz),
    ) {
        let n = 200;
        let (a, b) = (lo.ln(), hi.ln());
        analytic.insert(
            0,
            Curve {
                label: format!("analog atan(f/fc), fc = {} Hz", fmt_num(fc)),
                points: (0..=n)
                    .map(|i| {
                        let x = (a + (b - a) * i as f64 / n as f64).exp();
                        (x, (x / fc).atan().to_degrees())
                    })
                    .collect(),
            },
        );
    }
    let plot = SweepPlot {
        dataset: "frequency experiment: phase lag of the spin sinusoid".into(),
        x: Quantity::new("Spin frequency f_spin", "Hz"),
        y: Quantity::new("Phase lag", "degrees"),
        series,
        analytic,
        references: Vec::new(),
    };
    let fmt: magsonde_plot::Format = format.into();
    let cfg = FigureConfig {
        log_x: true,
        ..FigureConfig::with_format(fmt)
    };
    let fig = plot
        .render(&cfg)
        .map_err(|e| CliError::runtime(anyhow!("cannot draw the phase-lag figure: {e}")))?;
    let path = dir.join(format!("phase-lag.{}", fig.format().extension()));
    io::write_atomic(&path, |w| Ok(w.write_all(fig.as_bytes())?))?;
    Ok(path)
}

// ---------------------------------------------------------------------------
// The command.

/// Run `magsonde study`.
pub fn run(args: &StudyArgs) -> CliResult {
    let progress = Progress {
        quiet: args.quiet,
        start: Instant::now(),
    };
    if args.trials == Some(0) {
        return Err(CliError::input(anyhow!(
            "--trials 0: expected at least 1 trial"
        )));
    }
    let out = args.out.clone();
    io::ensure_dir(&out)?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Why do the two scale factors of ARL-MR-524 disagree?\n\nWritten by `magsonde study{}` (magsonde {}). ARL-MR-524 calibrated each MAGSONDE magnetometer twice — from the average output over a spin cycle against cos θm and from the peak-to-peak/2 amplitude against |sin θm| — and for the same sensor found Sf ≈ 82.0 against 69.5 (data set 2) and −80.9 against 65.8 (data set 4). It guessed that the sensor's bandwidth is too low for the spin rate and asked for a frequency experiment. This report reproduces the report's numbers, asks what each candidate explanation would need to produce the observed ratio, simulates each one, and simulates the frequency experiment.",
        if args.full { " --full" } else { "" },
        env!("CARGO_PKG_VERSION")
    );

    // 1. Reproduction.
    progress.say("reproducing the report's four calibrations");
    let rep = reproduce()?;
    let fig_dir = out.join("report-figures");
    let cal_cfg = CalFigureConfig {
        format: args.format.into(),
        ..CalFigureConfig::default()
    };
    let _ = writeln!(
        md,
        "\n## 1. Reproducing the report\n\nThe four tables (`scenarios/data/arl-mr-524-table-{{1..4}}.csv`), |M| = 0.46, θ2 = 75° for the inclined sensors, calibrated by `magsonde_est::calib::calibrate` with the report's outlier choices. Intervals are 95 % t intervals; the ratio test treats the two lines as independent (Welch–Satterthwaite degrees of freedom; docs/estimation.md)."
    );
    for case in &rep.report {
        write_cal_table(&mut md, case);
        let name = format!("{} {}", case.label, case.choice);
        let figs = render_into(&fig_dir, || calibration_figures(&case.cal, &name, &cal_cfg))?;
        let prefix = format!("{}-", sanitize_name(&name));
        let _ = write!(md, "\nFigures:");
        for (k, p) in figs.iter().enumerate() {
            let stem = p
                .file_stem()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            let short = stem.strip_prefix(&prefix).unwrap_or(&stem);
            let _ = write!(
                md,
                "{} [{short}]({})",
                if k == 0 { "" } else { " ·" },
                rel(&out, p)
            );
        }
        let fit_links: Vec<&PathBuf> = figs
            .iter()
            .filter(|p| {
                p.file_stem()
                    .is_some_and(|n| n.to_string_lossy().ends_with("-fit"))
            })
            .collect();
        let _ = writeln!(md);
        for p in fit_links {
            let _ = writeln!(md, "\n![line of best fit]({})", rel(&out, p));
        }
    }
    write_printed_vs_computed(&mut md, &rep);
    write_bonferroni_table(&mut md, &rep);
    let _ = writeln!(
        md,
        "\nUnder either outlier policy the amplitude-based scale factor is well below the average-based one and the ratio test rejects R = 1: the disagreement is not an artefact of which observations were removed."
    );

    // 2. Inverse fits.
    progress.say("inverse fits of data sets 2 and 4");
    write_inverse(&mut md, &rep)?;

    // 3. Hypotheses.
    let runs = run_hypotheses(args, &out, &progress)?;

    // 4. Frequency experiment.
    let mut freq_md = String::new();
    write_frequency(&mut freq_md, &out, &runs, args.format, &progress)?;

    let _ = writeln!(
        md,
        "\n## 3. Hypothesis Monte Carlo\n\nEach scenario of `scenarios/discrepancy/` run through the Monte Carlo engine ({}), its sweep as the file says. The ratio is Sf_amp/|Sf_avg| per estimator; ± is the Monte Carlo standard error of the mean (sd/√n).",
        match (args.trials, args.full) {
            (Some(t), _) => format!("{t} trials per sweep point (`--trials`)"),
            (None, true) => "the scenarios' own trial counts (`--full`)".to_owned(),
            (None, false) => format!(
                "quick study: at most {QUICK_TRIALS} trials per sweep point; `--full` runs the scenarios' own counts"
            ),
        }
    );
    if runs.is_empty() {
        let _ = writeln!(md, "\nNo discrepancy scenario is embedded in this build.");
    }
    for r in &runs {
        write_hypothesis(&mut md, &out, r);
    }
    md.push_str(&freq_md);

    let path = out.join("report.md");
    io::write_atomic(&path, |w| Ok(w.write_all(md.as_bytes())?))?;
    progress.say("done");
    println!("{}", path.display());
    Ok(())
}

/// Section 4: the cutoff fit, the signatures and the phase lag.
fn write_frequency(
    s: &mut String,
    out: &Path,
    runs: &[HypothesisRun],
    format: FigureFormat,
    progress: &Progress,
) -> CliResult {
    let _ = writeln!(
        s,
        "\n## 4. The frequency experiment\n\nThe experiment the report asks for, simulated: the same calibration repeated at several spin rates, for a sensor with a 16 Hz first-order roll-off (`frequency-rolloff`), for one with a 2.5° mount error and infinite bandwidth (`frequency-mount`), and for one sampled at a fixed rate (`frequency-sampling`)."
    );
    let find = |stem: &str| runs.iter().find(|r| r.stem == stem);
    if let Some(run) = find("frequency-rolloff") {
        write_cutoff_fit(s, run)?;
    }
    let _ = writeln!(s, "\n### Signatures: how R depends on the spin rate");
    for (stem, what) in [
        (
            "frequency-rolloff",
            "roll-off (expected: R falls with f as |H(f)|)",
        ),
        ("frequency-mount", "mount error (expected: R constant in f)"),
        (
            "frequency-sampling",
            "sampling (expected: R depends on fs/f_spin)",
        ),
    ] {
        if let Some(run) = find(stem) {
            write_signature(s, out, run, what);
        }
    }
    if let Some(run) = find("frequency-rolloff") {
        progress.say("phase-lag experiment");
        let lags = phase_lag(&run.scenario)?;
        let fc = first_order_cutoff(&run.scenario.sensor.bandwidth);
        let dir = out.join("frequency");
        let fig = write_lag_figure(&dir, &lags, fc, format)?;
        let mut csv = String::from("spin_hz,measured_lag_deg,analog_lag_deg,discrete_lag_deg\n");
        for l in &lags {
            let _ = writeln!(
                csv,
                "{:?},{:?},{:?},{:?}",
                l.spin_hz,
                l.measured.to_degrees(),
                l.analog.to_degrees(),
                l.discrete.to_degrees()
            );
        }
        let csv_path = dir.join("phase-lag.csv");
        io::write_atomic(&csv_path, |w| Ok(w.write_all(csv.as_bytes())?))?;
        let max_disc = lags
            .iter()
            .map(|l| (l.measured - l.discrete).abs())
            .fold(0.0, f64::max);
        let max_analog = lags
            .iter()
            .map(|l| (l.measured - l.analog).abs())
            .fold(0.0, f64::max);
        let max_check = lags.iter().map(|l| l.ideal_check).fold(0.0, f64::max);
        let fs = run.scenario.experiment.record.fs_internal_hz();
        let _ = writeln!(
            s,
            "\n### Phase lag of a first-order sensor\n\nOne noise-free record per spin frequency of `frequency-rolloff` (its sensor without noise and ADC), fitted with the IEEE 1057 three-parameter sine fit; the lag is the ideal signal's phase minus the fitted phase. The analytic ideal phase agrees with a sine fit of the simulator's ideal stage to {max_check:.1e} rad.\n\n| f_spin (Hz) | measured lag (°) | analog atan(f/fc) (°) | discrete filter (°) |\n|---|---|---|---|"
        );
        for l in &lags {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} |",
                fmt_num(l.spin_hz),
                f(l.measured.to_degrees(), 3),
                f(l.analog.to_degrees(), 3),
                f(l.discrete.to_degrees(), 3)
            );
        }
        let verdict = if max_disc <= PHASE_LAG_TOL_RAD {
            "within"
        } else {
            "**exceeds**"
        };
        let why = match run.scenario.sensor.discretization {
            Discretization::Exact => format!(
                "the zero-order-hold discretization's own phase: the hold adds the half-step delay π·f/fs_internal, {}° at the highest frequency with fs_internal = {} Hz",
                f(
                    lags.last()
                        .map_or(f64::NAN, |l| (PI * l.spin_hz / fs).to_degrees()),
                    3
                ),
                fmt_num(fs)
            ),
            _ => "the discretization's own phase".to_owned(),
        };
        let _ = writeln!(
            s,
            "\nMax |measured − discrete filter phase| = {max_disc:.2e} rad, {verdict} the tolerance {PHASE_LAG_TOL_RAD:.0e} rad: **phase-lag max deviation {max_disc:.2e} rad**. Max |measured − analog atan(f/fc)| = {}°: {why}, not a measurement error. A measured phase lag that follows atan(f/fc) is a roll-off's second, independent signature; a mount error or Eq 5 adds no lag.\n\n![phase lag]({})\n\nTable: [phase-lag.csv]({})",
            f(max_analog.to_degrees(), 3),
            rel(out, &fig),
            rel(out, &csv_path)
        );
    } else {
        let _ = writeln!(
            s,
            "\nThe scenario `frequency-rolloff` is not embedded in this build: no frequency experiment."
        );
    }
    Ok(())
}

/// The spin frequency of a sweep point (the point's value, else the scenario's).
fn point_spin_hz(run: &HypothesisRun, p: &magsonde_mc::sweep::SweepPoint) -> f64 {
    p.assignments
        .iter()
        .find(|(k, _)| k == "experiment.spin_hz")
        .map_or(run.scenario.experiment.record.spin_hz(), |(_, v)| *v)
}

/// The sample rate of a sweep point.
fn point_fs_hz(run: &HypothesisRun, p: &magsonde_mc::sweep::SweepPoint) -> f64 {
    p.assignments
        .iter()
        .find(|(k, _)| k == "experiment.sample_rate_hz")
        .map_or(run.scenario.experiment.record.fs_hz(), |(_, v)| *v)
}

/// The estimator whose level and amplitude are both the three-parameter sine fit.
fn sine3_estimator(run: &HypothesisRun) -> Option<&str> {
    use magsonde_est::reduce::Reduction;
    run.scenario
        .analysis
        .estimators
        .iter()
        .find(|e| e.level == Reduction::Sine3 && e.amplitude == Reduction::Sine3)
        .map(|e| e.name.as_str())
}

/// The sweep's spin frequencies, and the mean Sf_amp with its Monte Carlo
/// standard error, of one estimator.
fn amplitude_sweep(run: &HypothesisRun, est: &str) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut fx = Vec::new();
    let mut amp = Vec::new();
    let mut se = Vec::new();
    for p in &run.result.points {
        if let Some(r) = row(&run.result, p.point.index, est, "sf_amplitude")
            && let Some(m) = r.mean
        {
            fx.push(point_spin_hz(run, &p.point));
            amp.push(m);
            se.push(r.mc_se_mean.unwrap_or(0.0));
        }
    }
    (fx, amp, se)
}

/// Fit fc to each estimator's Sf_amp means of the roll-off sweep (the sine3
/// estimator first: it is the headline).
fn write_cutoff_fit(s: &mut String, run: &HypothesisRun) -> CliResult {
    let truth = first_order_cutoff(&run.scenario.sensor.bandwidth);
    let mut names: Vec<&str> = run
        .scenario
        .analysis
        .estimators
        .iter()
        .map(|e| e.name.as_str())
        .collect();
    if let Some(s3) = sine3_estimator(run) {
        names.retain(|n| *n != s3);
        names.insert(0, s3);
    }
    let _ = writeln!(
        s,
        "\n### Fitting the cutoff\n\nFrom `frequency-rolloff`: each estimator's mean Sf_amp at each spin rate, fitted with `magsonde_est::freq::fit_cutoff` to A(f) = a₀/√(1 + (f/fc)²) by weighted least squares (weights 1/MC s.e.²; unweighted where a standard error is zero). The interval is the fit's 95 % t interval (n − 2 df), which reflects the Monte Carlo error only.\n\n| estimator | points | fc ± s.e. (Hz) | 95 % CI (Hz) | a₀ ± s.e. | true fc (Hz) | covered? | fc − true |\n|---|---|---|---|---|---|---|---|"
    );
    let mut headline = None;
    for name in names {
        let (fx, amp, errs) = amplitude_sweep(run, name);
        let weights: Option<Vec<f64>> = errs
            .iter()
            .all(|&e| e.is_finite() && e > 0.0)
            .then(|| errs.iter().map(|e| 1.0 / (e * e)).collect());
        match freq::fit_cutoff(
            &fx,
            &amp,
            weights.as_deref(),
            freq::RollOffModel::FirstOrder,
            0.95,
        ) {
            Ok(fit) => {
                let covers = truth.map(|t| fit.ci_fc_hz.0 <= t && t <= fit.ci_fc_hz.1);
                let _ = writeln!(
                    s,
                    "| `{name}` | {} | {} ± {} | [{}, {}] | {} ± {} | {} | {} | {} |",
                    fx.len(),
                    f(fit.fc_hz, 3),
                    se(fit.se_fc_hz, 3),
                    f(fit.ci_fc_hz.0, 3),
                    f(fit.ci_fc_hz.1, 3),
                    f(fit.a0, 3),
                    se(fit.se_a0, 3),
                    truth.map_or_else(|| "—".to_owned(), fmt_num),
                    match covers {
                        Some(true) => "yes",
                        Some(false) => "no",
                        None => "—",
                    },
                    truth.map_or_else(
                        || "—".to_owned(),
                        |t| format!(
                            "{} ({} %)",
                            f(fit.fc_hz - t, 3),
                            f(100.0 * (fit.fc_hz - t) / t, 2)
                        )
                    )
                );
                if headline.is_none() {
                    headline = Some((name, fit, covers));
                }
            }
            Err(e) => {
                let _ = writeln!(
                    s,
                    "| `{name}` | {} | fit failed: {e} | — | — | — | — | — |",
                    fx.len()
                );
            }
        }
    }
    if let Some((name, fit, covers)) = headline {
        let _ = writeln!(
            s,
            "\n**Fitted cutoff ({name}): fc = {} ± {} Hz, 95 % CI [{}, {}] Hz, against the scenario's true cutoff {} Hz.** {}",
            f(fit.fc_hz, 3),
            se(fit.se_fc_hz, 3),
            f(fit.ci_fc_hz.0, 3),
            f(fit.ci_fc_hz.1, 3),
            truth.map_or_else(|| "—".to_owned(), fmt_num),
            match covers {
                Some(true) => "The interval covers it.",
                Some(false) =>
                    "The interval misses it: besides the Monte Carlo error, the estimator's amplitude carries small systematic errors that change with the spin rate (ADC quantization, fewer samples per cycle at high f — compare the Monte Carlo ratio of `frequency-mount` below, which has no roll-off), and the simulated filter is the discretized one. The frequency experiment recovers the cutoff to the relative error in the last column.",
                None => "",
            }
        );
    }
    Ok(())
}

/// One signature table: R per spin rate for each estimator, and how it changes.
fn write_signature(s: &mut String, base: &Path, run: &HypothesisRun, what: &str) {
    let ests = &run.scenario.analysis.estimators;
    let _ = writeln!(
        s,
        "\n#### `{}` — {what}\n\n{}\n",
        run.stem, run.scenario.description
    );
    let _ = write!(s, "| f_spin (Hz) | fs/f_spin | \\|H(f_spin)\\| |");
    for e in ests {
        let _ = write!(s, " `{}` R ± MC s.e. |", e.name);
    }
    let _ = write!(s, "\n|---|---|---|");
    for _ in ests {
        let _ = write!(s, "---|");
    }
    let _ = writeln!(s);
    for p in &run.result.points {
        let fsp = point_spin_hz(run, &p.point);
        let _ = write!(
            s,
            "| {} | {} | {} |",
            fmt_num(fsp),
            f(point_fs_hz(run, &p.point) / fsp, 2),
            f(p.filter.spin_gain, 4)
        );
        for e in ests {
            let _ = write!(
                s,
                " {} |",
                mean_se(row(&run.result, p.point.index, &e.name, "ratio"), 4)
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s);
    for e in ests {
        let vals: Vec<(f64, f64, f64)> = run
            .result
            .points
            .iter()
            .filter_map(|p| {
                let r = row(&run.result, p.point.index, &e.name, "ratio")?;
                Some((
                    point_spin_hz(run, &p.point),
                    r.mean?,
                    r.mc_se_mean.unwrap_or(0.0),
                ))
            })
            .collect();
        let (Some(first), Some(last)) = (vals.first(), vals.last()) else {
            continue;
        };
        let lo = vals.iter().map(|v| v.1).fold(f64::INFINITY, f64::min);
        let hi = vals.iter().map(|v| v.1).fold(f64::NEG_INFINITY, f64::max);
        let max_se = vals.iter().map(|v| v.2).fold(0.0, f64::max);
        let d = last.1 - first.1;
        let z = d / first.2.hypot(last.2);
        let relative = d / first.1;
        let verdict = if z.is_finite() && z.abs() < 3.0 {
            "is constant within the Monte Carlo error"
        } else if relative.abs() < 0.02 {
            "is constant to within 2 %"
        } else if d < 0.0 {
            "falls"
        } else {
            "rises"
        };
        let _ = writeln!(
            s,
            "- `{}`: R {verdict}: {} ± {} at {} Hz, {} ± {} at {} Hz (change {}, {} %, {} combined s.e.); range over the sweep [{}, {}], largest MC s.e. {}.",
            e.name,
            f(first.1, 4),
            se(first.2, 4),
            fmt_num(first.0),
            f(last.1, 4),
            se(last.2, 4),
            fmt_num(last.0),
            f(d, 4),
            f(100.0 * relative, 2),
            if z.is_finite() {
                format!("{:.1}", z.abs())
            } else {
                "—".to_owned()
            },
            f(lo, 4),
            f(hi, 4),
            se(max_se, 4)
        );
    }
    if let Some(p) = run.figures.iter().find(|p| {
        p.file_stem()
            .is_some_and(|n| n.to_string_lossy().starts_with("sweep-ratio"))
    }) {
        let _ = writeln!(s, "\n![R against f_spin, {}]({})", run.stem, rel(base, p));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_scenarios_equal_the_directory() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/discrepancy");
        let mut on_disk: Vec<String> = match std::fs::read_dir(&dir) {
            Ok(rd) => rd
                .filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".toml"))
                .collect(),
            Err(_) => Vec::new(),
        };
        on_disk.sort();
        let embedded: Vec<String> = DISCREPANCY_SCENARIOS
            .iter()
            .map(|(n, _)| (*n).to_owned())
            .collect();
        assert_eq!(embedded, on_disk);
        for (name, text) in DISCREPANCY_SCENARIOS {
            let disk = std::fs::read_to_string(dir.join(name)).unwrap();
            assert_eq!(*text, disk, "{name}");
            Scenario::parse(name, text).unwrap();
        }
    }

    #[test]
    fn numbers_never_print_nan() {
        assert_eq!(f(f64::NAN, 2), "—");
        assert_eq!(f(f64::INFINITY, 2), "—");
        assert_eq!(f(-0.001, 2), "0.00");
        assert_eq!(f(-80.874, 2), "-80.87");
        assert_eq!(pv(f64::NAN), "—");
        assert_eq!(line_eq(11.3317, 0.0772, 2), "y = 11.33x + 0.08");
        assert_eq!(line_eq(11.9359, -0.0137, 2), "y = 11.94x - 0.01");
        assert_eq!(line_eq(1.0, -0.001, 2), "y = 1.00x + 0.00");
    }

    #[test]
    fn wrap_maps_into_minus_pi_pi() {
        for (x, want) in [(0.0, 0.0), (TAU + 0.1, 0.1), (-0.1, -0.1), (3.0 * PI, PI)] {
            assert!((wrap(x) - want).abs() < 1e-12, "{x}");
        }
    }
}
