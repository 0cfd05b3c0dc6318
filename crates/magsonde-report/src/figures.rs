//! Figure assembly: the calibration figures of a fitted line (line of best
//! fit, residuals, Q–Q, influence), the time-series figure of a simulated
//! record, and the Monte Carlo distribution and sweep figures of a run
//! ([`mc_figures`], from the run's results or from the files of
//! `magsonde_mc::files`).
//!
//! This module turns estimator and simulator results into the view models of
//! `magsonde-plot` and renders them in memory: each function returns
//! [`Rendered`] figures (a file stem and the PNG or SVG bytes), which the
//! caller writes to `{stem}.{ext}`. A figure that cannot be drawn (for example
//! no finite data) is a [`ReportError::Figure`] naming the figure.
//!
//! # Which fit each calibration figure shows
//!
//! A calibration engineer decides what to remove by looking at the residuals of
//! the fit of *all* observations (ARL-MR-524 Figures 1–3), and then reports the
//! final line with the outliers shown (Figures 4–9). So, per fitted line:
//!
//! | file | fit shown |
//! |---|---|
//! | `{dataset}-{role}-fit` | the **final** fit (after the outlier policy), with removed and flagged observations drawn distinctly and labelled; 95 % (the fit's `conf_level`) confidence band of the mean and prediction band |
//! | `-residuals-x`, `-residuals-obs`, `-qq` | the **initial** OLS fit of all observations (`PolicyOutcome::before`), the observations the policy acted on flagged |
//! | `-cooks`, `-leverage` | the same initial fit |
//!
//! With the policy `none` the initial and the final fit are the same.
//!
//! **Bands.** For a final least-squares fit (policies `none`, `manual`,
//! `bonferroni`) the bands come from `LinearFit::predict_mean_ci` and
//! `LinearFit::predict_obs_pi` on a grid of 101 x values spanning the data:
//! ŷ ± t₁₋α/₂,ₙ₋ₚ·√(x₀ᵀ Cov(β̂) x₀) and ŷ ± t₁₋α/₂,ₙ₋ₚ·√(x₀ᵀ Cov(β̂) x₀ + s²).
//! For a robust fit (Huber, Tukey) they are the normal-theory analogues, as
//! statsmodels RLM reports its intervals: ŷ ± z₁₋α/₂·√(x₀ᵀ Cov_H1 x₀) for the mean
//! and ŷ ± z₁₋α/₂·√(x₀ᵀ Cov_H1 x₀ + s²) for a new observation, with Cov_H1
//! Huber's H1 covariance and s the final MAD scale. The legend's R² of a
//! robust fit is the IRLS-weighted R² = 1 − Σwᵢeᵢ²/Σwᵢ(yᵢ − ȳ_w)² with the
//! final weights ([`RobustFit::weighted_r_squared`]; the bands are
//! [`RobustFit::predict_line`]); the subtitle says so.
//!
//! **Flagged points.** Observations removed by a removal policy are red
//! crosses. For a robust fit an observation with weight 0 (Tukey rejection) is
//! drawn as removed, and one with a scaled residual |eᵢ/s| > 2 as flagged (an
//! orange diamond; still in the fit with a reduced weight). In the residual and
//! influence figures of the initial fit, exactly these observations are flagged.
//!
//! # References
//! * A. A. Thompson, *A Procedure for Calibrating Magnetic Sensors*, ARL-MR-524,
//!   U.S. Army Research Laboratory, 2002 (Figures 1–9).
//! * D. A. Belsley, E. Kuh, R. E. Welsch, *Regression Diagnostics*, Wiley, 1980.

use magsonde_est::calib::{CalLine, Calibration, LineRole};
use magsonde_est::ols::LinearFit;
use magsonde_est::outliers::{AfterFit, OutlierPolicy, RobustFit};
use magsonde_est::reduce::{self, ReductionConfig, Series};
use magsonde_est::response::first_order_gain_at;
use magsonde_mc::analysis::Quantity as McQuantity;
use magsonde_mc::files::{
    HistogramFile, MC_MAX_POINTS, MC_QUANTITIES, RunEstimator, RunRow, RunSummary, StoredHistogram,
};
use magsonde_mc::scenario::Scenario;
use magsonde_mc::scenario::raw::RawFilterModel;
use magsonde_mc::stats::histogram_mean_sd;
use magsonde_mc::sweep::{PointParam, PointParams, RawSweepScale, SweepMode};
use magsonde_plot::{
    BandPoint, Curve, CurveStyle, DistributionPlot, Figure, FigureConfig, FitPlot, Format,
    HistogramData, HistogramScale, HistogramSeries, InfluencePlot, InfluencePoint, ObsPoint,
    PlotError, PointStatus, Quantity, RecordPlot, Reductions, ReferenceLine, ResidualPlot,
    ResidualPoint, SweepPlot, SweepPoint, SweepSeries,
};
use magsonde_sim::sim::Record;

use crate::error::{ReportError, Result};

/// Scaled residual |eᵢ/s| above which a robust fit's observation is flagged.
pub const ROBUST_FLAG_Z: f64 = 2.0;

/// Number of x values of the band grid of the line-of-best-fit figure.
const BAND_GRID: usize = 101;

/// How the calibration figures are drawn and labelled.
#[derive(Debug, Clone, PartialEq)]
pub struct CalFigureConfig {
    /// PNG or SVG.
    pub format: Format,
    /// Unit of the responses (average output and amplitude), e.g. `"bits"`.
    pub unit: String,
    /// Name of the average line's response (y axis).
    pub average_name: String,
    /// Name of the amplitude line's response (y axis); say which amplitude
    /// reduction was used, e.g. `"Amplitude (max − min)/2"`.
    pub amplitude_name: String,
}

impl Default for CalFigureConfig {
    fn default() -> Self {
        Self {
            format: Format::Png,
            unit: "bits".into(),
            average_name: "Average output over a spin cycle".into(),
            amplitude_name: "Amplitude (max \u{2212} min)/2".into(),
        }
    }
}

/// `dataset` reduced to `[a-z0-9-]` for file names: lower case, every run of
/// other characters replaced by one `-`, no leading or trailing `-`;
/// `"dataset"` if nothing is left.
pub fn sanitize_name(dataset: &str) -> String {
    let mut out = String::with_capacity(dataset.len());
    for c in dataset.chars().flat_map(char::to_lowercase) {
        if c.is_ascii_lowercase() || c.is_ascii_digit() {
            out.push(c);
        } else if !out.is_empty() && !out.ends_with('-') {
            out.push('-');
        }
    }
    while out.ends_with('-') {
        out.pop();
    }
    if out.is_empty() {
        "dataset".into()
    } else {
        out
    }
}

/// A figure rendered in memory, to be written to `{stem}.{ext}`.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// File name without extension, e.g. `arl-mr-524-table-2-average-fit`.
    pub stem: String,
    /// The PNG or SVG figure.
    pub figure: Figure,
}

impl Rendered {
    /// The file name, `{stem}.{ext}`.
    pub fn file_name(&self) -> String {
        format!("{}.{}", self.stem, self.figure.format().extension())
    }
}

/// A rendered figure, or an error naming it.
fn render(stem: &str, what: &str, fig: std::result::Result<Figure, PlotError>) -> Result<Rendered> {
    let figure = fig.map_err(|source| ReportError::Figure {
        what: what.to_owned(),
        stem: stem.to_owned(),
        source,
    })?;
    Ok(Rendered {
        stem: stem.to_owned(),
        figure,
    })
}

/// `"3"`, `"3 and 4"`, `"3, 4 and 7"`.
fn obs_list(obs: &[usize]) -> String {
    let s: Vec<String> = obs.iter().map(ToString::to_string).collect();
    match s.len() {
        0 => String::new(),
        1 => s[0].clone(),
        n => format!("{} and {}", s[..n - 1].join(", "), s[n - 1]),
    }
}

/// What the figures call a line's regressor and response.
struct LineLabels {
    x: Quantity,
    y: Quantity,
    /// Short name of the line for subtitles, e.g. "average line".
    line: String,
}

fn labels(line: &CalLine, cfg: &CalFigureConfig) -> LineLabels {
    if line.role == LineRole::Average {
        LineLabels {
            x: Quantity::dimensionless("cos θm"),
            y: Quantity::new(cfg.average_name.clone(), cfg.unit.clone()),
            line: "average vs cos θm".into(),
        }
    } else {
        LineLabels {
            x: Quantity::dimensionless("|sin θm|"),
            y: Quantity::new(cfg.amplitude_name.clone(), cfg.unit.clone()),
            line: "amplitude vs |sin θm|".into(),
        }
    }
}

/// Per original observation (0-based index): how the policy treated it.
fn statuses(line: &CalLine) -> Vec<PointStatus> {
    let n = line.x.len();
    let mut st = vec![PointStatus::Fitted; n];
    match &line.outcome.after {
        AfterFit::Linear(_) => {
            for r in &line.outcome.removed {
                if let Some(s) = r.obs.checked_sub(1).and_then(|i| st.get_mut(i)) {
                    *s = PointStatus::Removed;
                }
            }
        }
        AfterFit::Robust(rf) => {
            for (i, s) in st.iter_mut().enumerate() {
                let w = rf.weights.get(i).copied().unwrap_or(1.0);
                let z = rf.sresid.get(i).copied().unwrap_or(0.0);
                if w == 0.0 {
                    *s = PointStatus::Removed;
                } else if z.abs() > ROBUST_FLAG_Z {
                    *s = PointStatus::Flagged;
                }
            }
        }
    }
    st
}

/// The grid of x values for the bands: 101 points over the range of all x.
fn band_grid(x: &[f64]) -> Vec<f64> {
    let (lo, hi) = x
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return Vec::new();
    }
    (0..BAND_GRID)
        .map(|i| lo + (hi - lo) * i as f64 / (BAND_GRID - 1) as f64)
        .collect()
}

fn linear_bands(fit: &LinearFit, grid: &[f64]) -> Result<Vec<BandPoint>> {
    grid.iter()
        .map(|&x| {
            let x0 = [1.0, x];
            let (_, mean_lower, mean_upper) = fit.predict_mean_ci(&x0)?;
            let (_, prediction_lower, prediction_upper) = fit.predict_obs_pi(&x0)?;
            Ok(BandPoint {
                x,
                mean_lower,
                mean_upper,
                prediction_lower,
                prediction_upper,
            })
        })
        .collect::<std::result::Result<_, magsonde_est::ols::OlsError>>()
        .map_err(|e| ReportError::Invalid(format!("cannot compute the fit's bands: {e}")))
}

/// The normal-theory bands of a robust line ([`RobustFit::predict_line`]) on `grid`.
fn robust_bands(fit: &RobustFit, grid: &[f64]) -> Vec<BandPoint> {
    grid.iter()
        .map_while(|&x| fit.predict_line(x).map(|p| (x, p)))
        .map(|(x, p)| BandPoint {
            x,
            mean_lower: p.mean_ci.0,
            mean_upper: p.mean_ci.1,
            prediction_lower: p.obs_pi.0,
            prediction_upper: p.obs_pi.1,
        })
        .collect()
}

fn fit_plot(line: &CalLine, dataset: &str, lab: &LineLabels) -> Result<FitPlot> {
    let status = statuses(line);
    let points = line
        .x
        .iter()
        .zip(&line.y)
        .zip(&status)
        .enumerate()
        .map(|(i, ((&x, &y), &status))| ObsPoint {
            obs: i + 1,
            x,
            y,
            status,
        })
        .collect();
    let grid = band_grid(&line.x);
    let o = &line.outcome;
    // In input order (the policy lists them in order of removal).
    let mut removed: Vec<usize> = o.removed.iter().map(|r| r.obs).collect();
    removed.sort_unstable();
    let (bands, r_squared, level, how) = match &o.after {
        AfterFit::Linear(f) => {
            let how = if removed.is_empty() {
                format!("OLS fit of all {} observations", f.nobs)
            } else {
                format!(
                    "OLS fit of {} observations, {} removed (outlier policy {})",
                    f.nobs,
                    obs_list(&removed),
                    o.policy_label
                )
            };
            (linear_bands(f, &grid)?, f.r_squared, f.conf_level, how)
        }
        AfterFit::Robust(rf) => {
            let how = format!(
                "{} M-estimate (weight 0 drawn as removed, |e/s| > {ROBUST_FLAG_Z} flagged); \
                 normal-theory bands, IRLS-weighted R\u{b2}",
                rf.norm
            );
            (
                robust_bands(rf, &grid),
                rf.weighted_r_squared(&line.y).ok_or_else(|| {
                    ReportError::Invalid("the robust fit's weighted R² is undefined".into())
                })?,
                rf.conf_level,
                how,
            )
        }
    };
    Ok(FitPlot {
        // The title already names the line ("… vs cos θm: line of best fit").
        dataset: format!("{dataset}: {how}"),
        x: lab.x.clone(),
        y: lab.y.clone(),
        points,
        intercept: line.intercept.value,
        slope: line.slope.value,
        r_squared,
        level,
        bands,
    })
}

/// Subtitle of the residual and influence figures (initial fit).
fn initial_subtitle(line: &CalLine, dataset: &str, lab: &LineLabels) -> String {
    let n = line.outcome.before.nobs;
    let label = &line.outcome.policy_label;
    if line.outcome.policy == OutlierPolicy::None {
        format!("{dataset}: {}, OLS fit of all {n} observations", lab.line)
    } else {
        format!(
            "{dataset}: {}, OLS fit of all {n} observations (before policy {label})",
            lab.line
        )
    }
}

fn residual_plot(line: &CalLine, subtitle: &str, lab: &LineLabels) -> ResidualPlot {
    let f = &line.outcome.before;
    let status = statuses(line);
    let points = (0..f.nobs)
        .map(|i| ResidualPoint {
            obs: i + 1,
            x: line.x.get(i).copied().unwrap_or(f64::NAN),
            residual: f.resid[i],
            studentized: f.influence.resid_studentized_internal[i].unwrap_or(f64::NAN),
            flagged: status.get(i).is_some_and(|s| *s != PointStatus::Fitted),
        })
        .collect();
    ResidualPlot {
        dataset: subtitle.to_string(),
        x: lab.x.clone(),
        residual: Quantity::new("Residual", lab.y.unit.clone().unwrap_or_default()),
        sigma: f.resid_std_err,
        points,
    }
}

fn influence_plot(line: &CalLine, subtitle: &str) -> InfluencePlot {
    let f = &line.outcome.before;
    let inf = &f.influence;
    let points = (0..f.nobs)
        .map(|i| InfluencePoint {
            obs: i + 1,
            leverage: inf.leverage[i],
            studentized: inf.resid_studentized_internal[i].unwrap_or(f64::NAN),
            cooks_distance: inf.cooks_distance[i].unwrap_or(f64::NAN),
        })
        .collect();
    InfluencePlot {
        dataset: subtitle.to_string(),
        n_params: f.k_params,
        points,
    }
}

/// The six figures of one fitted line.
fn line_figures(line: &CalLine, dataset: &str, cfg: &CalFigureConfig) -> Result<Vec<Rendered>> {
    let fc = FigureConfig::with_format(cfg.format);
    let lab = labels(line, cfg);
    let stem = format!(
        "{}-{}",
        sanitize_name(dataset),
        sanitize_name(line.role.name())
    );
    let fit = fit_plot(line, dataset, &lab)?;
    let sub = initial_subtitle(line, dataset, &lab);
    let res = residual_plot(line, &sub, &lab);
    let inf = influence_plot(line, &sub);
    let role = line.role;
    Ok(vec![
        render(
            &format!("{stem}-fit"),
            &format!("{role} line of best fit"),
            fit.render(&fc),
        )?,
        render(
            &format!("{stem}-residuals-x"),
            &format!("{role} residuals vs x"),
            res.render_vs_x(&fc),
        )?,
        render(
            &format!("{stem}-residuals-obs"),
            &format!("{role} residuals vs observation number"),
            res.render_vs_observation(&fc),
        )?,
        render(
            &format!("{stem}-qq"),
            &format!("{role} normal Q–Q plot"),
            res.render_qq(&fc),
        )?,
        render(
            &format!("{stem}-cooks"),
            &format!("{role} Cook's distance"),
            inf.render_cooks(&fc),
        )?,
        render(
            &format!("{stem}-leverage"),
            &format!("{role} studentized residuals vs leverage"),
            inf.render_leverage(&fc),
        )?,
    ])
}

/// The calibration figures of every fitted line of `cal`: for the average line (inclined sensor) and the
/// amplitude line, in this order,
/// `{d}-{role}-fit`, `-residuals-x`, `-residuals-obs`, `-qq`, `-cooks` and
/// `-leverage` with the extension of `cfg.format`, where `d` is `dataset`
/// reduced by [`sanitize_name`] and `role` is `average` or `amplitude`.
/// `dataset` itself is shown in every subtitle.
///
/// See the module documentation for which fit each figure shows.
///
/// # Errors
/// A figure that cannot be drawn (named in the message), band computation
/// failures.
pub fn calibration_figures(
    cal: &Calibration,
    dataset: &str,
    cfg: &CalFigureConfig,
) -> Result<Vec<Rendered>> {
    let mut out = Vec::with_capacity(12);
    if let Some(avg) = &cal.average_line {
        out.extend(line_figures(avg, dataset, cfg)?);
    }
    out.extend(line_figures(&cal.amplitude_line, dataset, cfg)?);
    Ok(out)
}

/// How the record figure is drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordFigureConfig {
    /// PNG or SVG.
    pub format: Format,
    /// Unit of the sensor output, e.g. `"bits"`.
    pub unit: String,
    /// Spin cycles shown from the start of the record (at the record's initial
    /// spin rate); the whole record if it is shorter.
    pub cycles: f64,
    /// Whether the sensor has an ADC: then the record's output is drawn as the
    /// quantized output; otherwise the output equals the noisy stage and is
    /// drawn as that.
    pub quantized: bool,
}

impl Default for RecordFigureConfig {
    fn default() -> Self {
        Self {
            format: Format::Png,
            unit: "bits".into(),
            cycles: 3.0,
            quantized: true,
        }
    }
}

/// The time-series figure of one record, to be written to `{stem}.{ext}`: the ideal,
/// filtered, noisy and (with an ADC) quantized output over the first
/// `cfg.cycles` spin cycles, with the reductions of the **whole** record's
/// output as the calibration computes them (`magsonde_est::reduce`): max and
/// min (their half difference is the report's amplitude), the mean over whole
/// spin cycles, and the IEEE 1057 three-parameter sine fit at the record's spin
/// frequency evaluated on the sample times. `dataset` names the record in the
/// subtitle. A mean or sine fit that cannot be computed (a record shorter than
/// one cycle) is left out and the subtitle says so.
///
/// # Errors
/// An invalid `cfg.cycles`, a figure that cannot be drawn.
pub fn record_figure(
    record: &Record,
    dataset: &str,
    stem: &str,
    cfg: &RecordFigureConfig,
) -> Result<Rendered> {
    if !(cfg.cycles.is_finite() && cfg.cycles > 0.0) {
        return Err(ReportError::Invalid(format!(
            "record figure {stem}: cycles = {} must be a finite number > 0",
            cfg.cycles
        )));
    }
    let n = record.output.len();
    let t0 = record.t_s.first().copied().unwrap_or(0.0);
    let mut notes = Vec::new();
    let mut reductions = Reductions::default();
    let mut sine = None;
    let mut total_cycles = None;
    if let Ok(series) = Series::with_t0(&record.output, record.fs_hz, t0) {
        let (lo, hi) = reduce::extremes(&series);
        reductions.max = Some(hi).filter(|v| v.is_finite());
        reductions.min = Some(lo).filter(|v| v.is_finite());
        total_cycles = Some(n as f64 * record.spin_hz / record.fs_hz);
        match reduce::reduce_record(&series, &ReductionConfig::new(record.spin_hz)) {
            Ok(r) => reductions.mean = Some(r.average.value),
            Err(e) => notes.push(format!("no mean: {e}")),
        }
        match reduce::sine_fit_3(&series, record.spin_hz) {
            Ok(f) => sine = Some(f),
            Err(e) => notes.push(format!("no sine fit: {e}")),
        }
    }
    let shown = ((cfg.cycles * record.fs_hz / record.spin_hz).ceil() as usize)
        .saturating_add(1)
        .min(n);
    let cut = |v: &[f64]| v[..shown.min(v.len())].to_vec();
    let t = cut(&record.t_s);
    let sine_fit = sine.map(|f| t.iter().map(|&ti| (ti, f.eval(ti))).collect());
    let mut subtitle = format!("{dataset}, θm = {}°", record.angle_deg);
    if let Some(c) = total_cycles {
        if shown < n {
            subtitle.push_str(&format!(
                "; first {} of {} spin cycles shown, reductions over the whole record",
                format_cycles(cfg.cycles),
                format_cycles(c)
            ));
        } else {
            subtitle.push_str(&format!(
                "; whole record ({} spin cycles)",
                format_cycles(c)
            ));
        }
    }
    for note in &notes {
        subtitle.push_str("; ");
        subtitle.push_str(note);
    }
    let (noisy, quantized) = if cfg.quantized {
        (Some(cut(&record.noisy)), Some(cut(&record.output)))
    } else {
        (Some(cut(&record.output)), None)
    };
    let plot = RecordPlot {
        dataset: subtitle,
        time: Quantity::new("Time", "s"),
        output: Quantity::new("Sensor output", cfg.unit.clone()),
        t,
        ideal: Some(cut(&record.ideal)),
        filtered: Some(cut(&record.filtered)),
        noisy,
        quantized,
        sine_fit,
        reductions,
    };
    render(
        stem,
        "record time-series figure",
        plot.render(&FigureConfig::with_format(cfg.format)),
    )
}

/// "3", "10", "2.5" (at most 2 decimals).
fn format_cycles(c: f64) -> String {
    let r = (c * 100.0).round() / 100.0;
    if r.fract() == 0.0 {
        format!("{r:.0}")
    } else {
        format!("{r}")
    }
}

// ---------------------------------------------------------------------------
// Monte Carlo figures: distributions per sweep point and sweeps.
// ---------------------------------------------------------------------------

/// Groups of the other parameters of a product sweep drawn as sweep figures.
pub const MC_MAX_GROUPS: usize = 8;

/// Points of the analog curve of a sweep figure.
const CURVE_POINTS: usize = 201;

/// One swept parameter, in scenario order.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepAxis {
    /// Dotted path, e.g. `experiment.spin_hz`.
    pub path: String,
    /// `scale = "log"` in the scenario.
    pub log: bool,
    /// The typed parameter the path sets, if it is one.
    pub param: Option<PointParam>,
}

/// The sweep and filter of the resolved scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepMeta {
    /// Swept parameters, in scenario order (the first is the x axis).
    pub axes: Vec<SweepAxis>,
    /// `mode = "zip"`.
    pub zip: bool,
    /// Per sweep point (by index), the value of every axis in axis order.
    pub values: Vec<Vec<f64>>,
    /// Cutoff of a first-order roll-off (`first_order`, or `butterworth` of
    /// order 1) of the unswept scenario; `None` for any other filter.
    pub first_order_cutoff_hz: Option<f64>,
    /// Whether the sensor has any roll-off at all.
    pub has_filter: bool,
    /// Per sweep point (by index), its typed parameters.
    pub params: Vec<PointParams>,
}

impl SweepMeta {
    /// The sweep of the resolved scenario `sc` with the typed parameters of
    /// its points (from the run's results, or from `Scenario::points`),
    /// `None` without a sweep.
    pub fn from_scenario(sc: &Scenario, params: Vec<PointParams>) -> Option<SweepMeta> {
        let sweep = sc.sweep.as_ref()?;
        let raw = sc.resolved();
        let scales: Vec<bool> = raw
            .sweep
            .as_ref()
            .map(|s| {
                s.param
                    .iter()
                    .map(|p| p.scale == Some(RawSweepScale::Log))
                    .collect()
            })
            .unwrap_or_default();
        let axes = sweep
            .params()
            .iter()
            .enumerate()
            .map(|(i, p)| SweepAxis {
                path: p.path.clone(),
                log: scales.get(i).copied().unwrap_or(false),
                param: PointParam::from_path(&p.path),
            })
            .collect();
        let values = sweep
            .points()
            .into_iter()
            .map(|p| p.assignments.into_iter().map(|(_, v)| v).collect())
            .collect();
        let bw = raw.sensor.bandwidth.as_ref();
        let model = bw.map_or(RawFilterModel::None, |b| b.model);
        let first_order = match model {
            RawFilterModel::FirstOrder => true,
            RawFilterModel::Butterworth => bw.and_then(|b| b.order) == Some(1),
            _ => false,
        };
        Some(SweepMeta {
            axes,
            zip: sweep.mode() == SweepMode::Zip,
            values,
            first_order_cutoff_hz: bw.and_then(|b| b.cutoff_hz).filter(|_| first_order),
            has_filter: model != RawFilterModel::None,
            params,
        })
    }
}

/// Everything the Monte Carlo figures are drawn from.
#[derive(Debug, Clone)]
pub struct McInputs {
    /// summary.json.
    pub summary: RunSummary,
    /// The sweep; `None` for a run without one.
    pub sweep: Option<SweepMeta>,
    /// The histograms; `None` draws no distribution figures.
    pub histograms: Option<HistogramFile>,
}

/// How the Monte Carlo figures are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct McFigureConfig {
    /// PNG or SVG.
    pub format: Format,
    /// Log x axis of the sweep figures (also automatic for a log-scale sweep).
    pub log_x: bool,
    /// Log y axis of the sweep figures.
    pub log_y: bool,
}

/// The x axis of a sweep figure: a name for the well-known parameters.
fn axis_quantity(axis: &SweepAxis) -> Quantity {
    match axis.param {
        Some(PointParam::SpinHz) => Quantity::new("Spin frequency f_spin", "Hz"),
        Some(PointParam::CutoffHz) => Quantity::new("Filter cutoff fc", "Hz"),
        _ => Quantity::dimensionless(&axis.path),
    }
}

fn quantity_label(q: McQuantity) -> &'static str {
    match q {
        McQuantity::Ratio => "Scale-factor ratio Sf_amp/|Sf_avg|",
        McQuantity::SfAverage => "Average-based scale factor Sf_avg",
        McQuantity::SfAmplitude => "Amplitude-based scale factor Sf_amp",
        _ => "Estimate",
    }
}

fn estimator_label(e: &RunEstimator) -> String {
    let s = |v: &Option<serde_json::Value>| v.as_ref().and_then(|v| v.as_str()).map(str::to_owned);
    match (s(&e.level), s(&e.amplitude)) {
        (Some(l), Some(a)) if l == a => format!("{} ({l})", e.name),
        (Some(l), Some(a)) => format!("{} ({l} + {a})", e.name),
        _ => e.name.clone(),
    }
}

impl McInputs {
    /// The inputs of a finished run of `sc`, from memory: the same values
    /// `magsonde plot` reads back from the run's files.
    pub fn from_run(
        sc: &Scenario,
        result: &magsonde_mc::engine::RunResult,
        histograms: Option<HistogramFile>,
    ) -> Self {
        McInputs {
            summary: RunSummary::from_run(sc, result),
            sweep: SweepMeta::from_scenario(sc, result.points.iter().map(|p| p.params).collect()),
            histograms,
        }
    }

    fn row(&self, point: usize, est: &str, q: McQuantity) -> Option<&RunRow> {
        self.summary
            .rows
            .iter()
            .find(|r| r.sweep_point == point && r.estimator == est && r.quantity == q)
    }

    /// The truth of `q` at `point`, from any estimator's row.
    fn truth(&self, point: usize, q: McQuantity) -> Option<f64> {
        self.summary
            .rows
            .iter()
            .filter(|r| r.sweep_point == point && r.quantity == q)
            .find_map(|r| r.truth.filter(|t| t.is_finite()))
    }

    fn gain(&self, point: usize) -> Option<f64> {
        self.summary
            .points
            .iter()
            .find(|p| p.index == point)
            .and_then(|p| p.filter)
            .and_then(|f| f.spin_gain)
            .filter(|g| g.is_finite())
    }

    fn hist(&self, point: usize, est: &str, q: McQuantity) -> Option<&StoredHistogram> {
        self.histograms.as_ref()?.histograms.iter().find(|h| {
            h.sweep_point == point && h.estimator == est && h.quantity == q && !h.counts.is_empty()
        })
    }

    /// "name" or "name, point 2: experiment.spin_hz = 10".
    fn point_label(&self, point: usize) -> String {
        let name = &self.summary.scenario;
        match &self.sweep {
            Some(s) => {
                let vals = s.values.get(point).cloned().unwrap_or_default();
                let a: Vec<String> = s
                    .axes
                    .iter()
                    .zip(&vals)
                    .map(|(ax, v)| format!("{} = {}", ax.path, crate::format::param_value(*v)))
                    .collect();
                format!("{name}, sweep point {point}: {}", a.join(", "))
            }
            None => name.clone(),
        }
    }
}

fn run_figure(
    stem: &str,
    what: &str,
    fig: std::result::Result<Figure, PlotError>,
    out: &mut Vec<Rendered>,
) -> Result<()> {
    out.push(render(stem, what, fig)?);
    Ok(())
}

/// The counts and edges of a stored histogram.
/// The histogram series of `h`, with the mean and sd of its bins
/// ([`histogram_mean_sd`]) for the legend. A histogram without counts has none; the
/// figure refuses it (no finite data) before it reads them.
fn histogram_series(label: &str, h: &StoredHistogram) -> HistogramSeries {
    let (mean, sd) = histogram_mean_sd(&h.edges, &h.counts).unwrap_or((f64::NAN, f64::NAN));
    HistogramSeries {
        label: label.into(),
        data: HistogramData {
            edges: h.edges.clone(),
            counts: h.counts.clone(),
        },
        mean,
        sd,
    }
}

/// One sweep point and estimator of a run, for its distribution figures.
struct PointEstimator<'a> {
    inp: &'a McInputs,
    point: usize,
    est: &'a RunEstimator,
    /// The filter gain |H(f_spin)| at the point.
    gain: Option<f64>,
}

impl PointEstimator<'_> {
    /// The subtitle: point, estimator, trials, how many trials the histograms
    /// `hists` hold and how many failed.
    fn subtitle(&self, hists: &[&StoredHistogram]) -> String {
        let (inp, point, e) = (self.inp, self.point, self.est.name.as_str());
        let mut s = format!(
            "{}; estimator {}",
            inp.point_label(point),
            estimator_label(self.est)
        );
        if let Some(p) = inp.summary.points.iter().find(|p| p.index == point) {
            s.push_str(&format!(", {} trials", p.trials));
        }
        if let Some(h) = hists.iter().find(|h| h.kept < h.n) {
            s.push_str(&format!(
                "; histograms of the first {} of {} trials",
                h.kept, h.n
            ));
        }
        let failed: u64 = hists
            .iter()
            .filter_map(|h| inp.row(point, e, h.quantity))
            .map(|r| r.n_failed)
            .max()
            .unwrap_or(0);
        if failed > 0 {
            s.push_str(&format!("; {failed} failed trials left out"));
        }
        s
    }

    /// The reference lines of the scale-factor figure: the true Sf₁ and Sf₂ (one
    /// line when equal) and, with a filter gain ≠ 1, |H(f_spin)|·Sf₂.
    fn sf_markers(&self) -> Vec<ReferenceLine> {
        let (sf1, sf2) = (
            self.inp.truth(self.point, McQuantity::SfAverage),
            self.inp.truth(self.point, McQuantity::SfAmplitude),
        );
        let mut markers = Vec::new();
        match (sf1, sf2) {
            (Some(a), Some(t)) if a == t => markers.push(ReferenceLine {
                label: "True Sf_axial = Sf_transverse".into(),
                value: a,
            }),
            _ => {
                if let Some(a) = sf1 {
                    markers.push(ReferenceLine {
                        label: "True Sf_axial (Sf₁)".into(),
                        value: a,
                    });
                }
                if let Some(t) = sf2 {
                    markers.push(ReferenceLine {
                        label: "True Sf_transverse (Sf₂)".into(),
                        value: t,
                    });
                }
            }
        }
        if let (Some(g), Some(t)) = (self.gain.filter(|&g| g != 1.0), sf2) {
            markers.push(ReferenceLine {
                label: "Filter-scaled |H(f_spin)|·Sf₂".into(),
                value: g * t,
            });
        }
        markers
    }

    /// The Sf_avg and Sf_amp distributions overlaid, when either has a histogram.
    fn sf_figure(&self, fc: &FigureConfig, out: &mut Vec<Rendered>) -> Result<()> {
        let (point, e) = (self.point, self.est.name.as_str());
        let avg = self.inp.hist(point, e, McQuantity::SfAverage);
        let amp = self.inp.hist(point, e, McQuantity::SfAmplitude);
        let hs: Vec<&StoredHistogram> = [avg, amp].into_iter().flatten().collect();
        if hs.is_empty() {
            return Ok(());
        }
        let mut series = Vec::new();
        if let Some(h) = avg {
            series.push(histogram_series("Average-based Sf_avg", h));
        }
        if let Some(h) = amp {
            series.push(histogram_series("Amplitude-based Sf_amp", h));
        }
        let plot = DistributionPlot {
            dataset: self.subtitle(&hs),
            quantity: Quantity::dimensionless("Scale-factor estimate"),
            series,
            markers: self.sf_markers(),
            scale: HistogramScale::Density,
        };
        run_figure(
            &format!("dist-sf-{}-p{point:03}", sanitize_name(e)),
            "scale-factor distribution",
            plot.render(fc),
            out,
        )
    }

    /// The reference lines of the ratio figure: the true ratio and, with a filter
    /// gain ≠ 1, the gain scaled by the true ratio (the gain alone for a ratio of 1).
    fn ratio_markers(&self) -> Vec<ReferenceLine> {
        let mut markers = Vec::new();
        let truth = self.inp.truth(self.point, McQuantity::Ratio);
        if let Some(t) = truth {
            markers.push(ReferenceLine {
                label: "True ratio Sf₂/|Sf₁|".into(),
                value: t,
            });
        }
        if let Some(g) = self.gain.filter(|&g| g != 1.0) {
            match truth {
                Some(t) if t != 1.0 => markers.push(ReferenceLine {
                    label: "Filter-scaled |H(f_spin)|·Sf₂/|Sf₁|".into(),
                    value: g * t,
                }),
                _ => markers.push(ReferenceLine {
                    label: "Filter gain |H(f_spin)|".into(),
                    value: g,
                }),
            }
        }
        markers
    }

    /// The ratio distribution, when it has a histogram.
    fn ratio_figure(&self, fc: &FigureConfig, out: &mut Vec<Rendered>) -> Result<()> {
        let (point, e) = (self.point, self.est.name.as_str());
        let Some(h) = self.inp.hist(point, e, McQuantity::Ratio) else {
            return Ok(());
        };
        let markers = self.ratio_markers();
        let plot = DistributionPlot {
            dataset: self.subtitle(&[h]),
            quantity: Quantity::dimensionless("Ratio Sf_amp/|Sf_avg|"),
            series: vec![histogram_series("Sf_amp/|Sf_avg|", h)],
            markers,
            scale: HistogramScale::Density,
        };
        run_figure(
            &format!("dist-ratio-{}-p{point:03}", sanitize_name(e)),
            "ratio distribution",
            plot.render(fc),
            out,
        )
    }
}

/// Distribution figures of one sweep point and estimator.
fn distribution_figures(
    inp: &McInputs,
    point: usize,
    est: &RunEstimator,
    fc: &FigureConfig,
    out: &mut Vec<Rendered>,
) -> Result<()> {
    let pe = PointEstimator {
        inp,
        point,
        est,
        gain: inp.gain(point),
    };
    // Scale factors.
    pe.sf_figure(fc, out)?;
    // Ratio.
    pe.ratio_figure(fc, out)
}

/// Groups of sweep points sharing the values of all but the first parameter
/// (product sweeps); a zip sweep or a single parameter is one group.
fn sweep_groups(s: &SweepMeta) -> Vec<Vec<usize>> {
    if s.zip || s.axes.len() < 2 {
        return vec![(0..s.values.len()).collect()];
    }
    let mut groups: Vec<(Vec<f64>, Vec<usize>)> = Vec::new();
    for (i, v) in s.values.iter().enumerate() {
        let rest = v.get(1..).unwrap_or_default().to_vec();
        match groups.iter_mut().find(|(r, _)| *r == rest) {
            Some((_, g)) => g.push(i),
            None => groups.push((rest, vec![i])),
        }
    }
    groups.into_iter().map(|(_, g)| g).collect()
}

/// The subtitle part naming the other parameters of a group.
fn others_label(s: &SweepMeta, group: &[usize]) -> String {
    let mut parts = Vec::new();
    for (k, ax) in s.axes.iter().enumerate().skip(1) {
        let vals: Vec<f64> = group
            .iter()
            .filter_map(|&i| s.values.get(i).and_then(|v| v.get(k)).copied())
            .collect();
        let (Some(first), Some(last)) = (vals.first(), vals.last()) else {
            continue;
        };
        if vals.iter().all(|v| v == first) {
            parts.push(format!(
                "{} = {}",
                ax.path,
                crate::format::param_value(*first)
            ));
        } else {
            parts.push(format!(
                "{} = {} … {} along the sweep (zip)",
                ax.path,
                crate::format::param_value(*first),
                crate::format::param_value(*last)
            ));
        }
    }
    parts.join(", ")
}

/// The analog first-order curve 1/√(1 + (f/fc)²) over the group's x range,
/// scaled by `scale`, when the x parameter is the spin frequency or the cutoff.
fn analog_curve(
    s: &SweepMeta,
    group: &[usize],
    log_x: bool,
    scale: f64,
    prefix: &str,
) -> Option<Curve> {
    s.first_order_cutoff_hz?;
    let x_param = s.axes.first()?.param?;
    // The other parameter's value at this group: `None` if it varies with x
    // (a zip sweep), so that there is no single analog curve.
    let other = |param: PointParam| -> Option<f64> {
        let vals: Vec<f64> = group
            .iter()
            .filter_map(|&i| s.params.get(i).and_then(|p| p.get(param)))
            .collect();
        vals.first()
            .copied()
            .filter(|f| vals.iter().all(|v| v == f))
    };
    let xs: Vec<f64> = group.iter().filter_map(|&i| x_value(s, i)).collect();
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return None;
    }
    let (gain, label): (Box<dyn Fn(f64) -> f64>, String) = match x_param {
        PointParam::SpinHz => {
            let fc = other(PointParam::CutoffHz)?;
            (
                Box::new(move |f: f64| first_order_gain_at(f, fc)),
                format!(
                    "analog |H| = 1/√(1 + (f/fc)²), fc = {} Hz",
                    crate::format::param_value(fc)
                ),
            )
        }
        PointParam::CutoffHz => {
            let f = other(PointParam::SpinHz)?;
            (
                Box::new(move |fc: f64| first_order_gain_at(f, fc)),
                format!(
                    "analog |H| = 1/√(1 + (f/fc)²), f_spin = {} Hz",
                    crate::format::param_value(f)
                ),
            )
        }
        PointParam::SampleRateHz => return None,
    };
    let log = log_x && lo > 0.0;
    let points = (0..CURVE_POINTS)
        .map(|i| {
            let t = i as f64 / (CURVE_POINTS - 1) as f64;
            let x = if log {
                (lo.ln() + t * (hi.ln() - lo.ln())).exp()
            } else {
                lo + t * (hi - lo)
            };
            (x, scale * gain(x))
        })
        .collect();
    Some(Curve {
        label: format!("{}{label}", prefix),
        points,
    })
}

/// What multiplies the filter gain in the expected value of `q`.
fn gain_prefix(q: McQuantity, truth: Option<f64>) -> &'static str {
    match (q, truth) {
        (McQuantity::Ratio, Some(1.0)) => "",
        (McQuantity::Ratio, _) => "Sf₂/|Sf₁| × ",
        _ => "Sf₂ × ",
    }
}

/// The first (x) parameter's value at sweep point `i`.
fn x_value(s: &SweepMeta, i: usize) -> Option<f64> {
    s.values.get(i).and_then(|v| v.first()).copied()
}

/// One series of quantity `q` per estimator over the group's points (mean ±
/// 2·MC s.e., 2.5–97.5 % band), leaving out estimators without any finite mean.
fn quantity_series(
    inp: &McInputs,
    s: &SweepMeta,
    group: &[usize],
    q: McQuantity,
) -> Vec<SweepSeries> {
    let mut series = Vec::new();
    for est in &inp.summary.estimators {
        let points: Vec<SweepPoint> = group
            .iter()
            .filter_map(|&i| {
                let r = inp.row(i, &est.name, q)?;
                // A point without any estimate is passed as NaN: the
                // figure leaves it out and notes it.
                Some(SweepPoint {
                    x: x_value(s, i)?,
                    mean: r.mean.unwrap_or(f64::NAN),
                    mean_error: 2.0 * r.mc_se_mean.unwrap_or(0.0),
                    band: r.q025.zip(r.q975),
                })
            })
            .collect();
        if points.iter().any(|p| p.mean.is_finite()) {
            series.push(SweepSeries {
                label: format!("{}, mean ± 2·MC s.e.", estimator_label(est)),
                points,
            });
        }
    }
    series
}

/// The expected values of quantity `q` over a group: the truth as a reference line
/// when it is the same at every point, and with a filter (not for Sf_avg) the analog
/// first-order curve and the discrete filter gain, both scaled by the truth.
fn expected_lines(
    inp: &McInputs,
    s: &SweepMeta,
    group: &[usize],
    q: McQuantity,
    log_x: bool,
) -> (Vec<Curve>, Vec<ReferenceLine>) {
    let first = group.first().copied().unwrap_or(0);
    let truth = inp.truth(first, q);
    let truth_const = truth.filter(|t| group.iter().all(|&i| inp.truth(i, q) == Some(*t)));
    let mut analytic = Vec::new();
    let mut references = Vec::new();
    if let Some(t) = truth_const {
        references.push(ReferenceLine {
            label: match q {
                McQuantity::Ratio => "True ratio Sf₂/|Sf₁|",
                McQuantity::SfAverage => "True Sf_axial (Sf₁)",
                _ => "True Sf_transverse (Sf₂)",
            }
            .into(),
            value: t,
        });
    }
    if q != McQuantity::SfAverage && s.has_filter {
        if let Some(t) = truth_const
            && let Some(c) = analog_curve(s, group, log_x, t, gain_prefix(q, Some(t)))
        {
            analytic.push(c);
        }
        let mut pts: Vec<(f64, f64)> = group
            .iter()
            .filter_map(|&i| Some((x_value(s, i)?, inp.truth(i, q)? * inp.gain(i)?)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !pts.is_empty() {
            analytic.push(Curve {
                label: format!(
                    "{}discrete |H| (simulated filter)",
                    gain_prefix(q, truth_const)
                ),
                points: pts,
            });
        }
    }
    (analytic, references)
}

/// Sweep figures of one group of sweep points.
fn sweep_group_figures(
    inp: &McInputs,
    s: &SweepMeta,
    group: &[usize],
    suffix: &str,
    cfg: &McFigureConfig,
    out: &mut Vec<Rendered>,
) -> Result<()> {
    let Some(x_axis) = s.axes.first() else {
        return Ok(());
    };
    let log_x = cfg.log_x || x_axis.log;
    let fc = FigureConfig {
        log_x,
        log_y: cfg.log_y,
        ..FigureConfig::with_format(cfg.format)
    };
    for q in MC_QUANTITIES {
        let series = quantity_series(inp, s, group, q);
        if series.is_empty() {
            continue;
        }
        let (analytic, references) = expected_lines(inp, s, group, q, log_x);
        let others = others_label(s, group);
        let dataset = format!(
            "{}, swept {}{}{others}: error bars ±2·Monte Carlo s.e. of the mean, bands 2.5–97.5 %",
            inp.summary.scenario,
            x_axis.path,
            if others.is_empty() { "" } else { "; " },
        );
        let plot = SweepPlot {
            dataset,
            x: axis_quantity(x_axis),
            y: Quantity::dimensionless(quantity_label(q)),
            series,
            analytic,
            references,
            error_note: None,
            curve_style: CurveStyle::Dashed,
        };
        run_figure(
            &format!("sweep-{}{suffix}", q.name().replace('_', "-")),
            &format!("{} sweep", q.name()),
            plot.render(&fc),
            out,
        )?;
    }
    Ok(())
}

/// The Monte Carlo figures:
///
/// * with histograms, for each of the first [`MC_MAX_POINTS`] sweep points
///   and each estimator, `dist-sf-{estimator}-p{point:03}` (Sf_avg and Sf_amp
///   overlaid, the true Sf₁ and Sf₂ and |H(f_spin)|·Sf₂ marked) and
///   `dist-ratio-{estimator}-p{point:03}` (the ratio, its truth and the
///   filter gain marked);
/// * with a sweep, `sweep-ratio`, `sweep-sf-average` and `sweep-sf-amplitude`
///   against the first swept parameter, every estimator overlaid (mean ±
///   2·mc_se_mean, 2.5–97.5 % band), the truth, and for the ratio and Sf_amp
///   the analog first-order curve and the discrete filter gain. A product
///   sweep over several parameters gives one set per combination of the
///   others (`-g00`, `-g01`, …; at most [`MC_MAX_GROUPS`]).
///
/// `{estimator}` is reduced by [`sanitize_name`].
///
/// # Errors
/// A figure that cannot be drawn (named in the message, e.g. a non-positive
/// value on a log axis).
pub fn mc_figures(inp: &McInputs, cfg: &McFigureConfig) -> Result<Vec<Rendered>> {
    let mut out = Vec::new();
    if inp.histograms.is_some() {
        let fc = FigureConfig::with_format(cfg.format);
        for p in inp.summary.points.iter().take(MC_MAX_POINTS) {
            for est in &inp.summary.estimators {
                distribution_figures(inp, p.index, est, &fc, &mut out)?;
            }
        }
    }
    if let Some(s) = &inp.sweep {
        let groups = sweep_groups(s);
        let several = groups.len() > 1;
        for (g, group) in groups.iter().take(MC_MAX_GROUPS).enumerate() {
            let suffix = if several {
                format!("-g{g:02}")
            } else {
                String::new()
            };
            sweep_group_figures(inp, s, group, &suffix, cfg, &mut out)?;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use magsonde_est::calib::{CalRecord, CalibrationConfig, SensorGeometry, calibrate};
    use magsonde_est::ols::FitConfig;
    use magsonde_est::outliers::OutlierPolicy;

    /// ARL-MR-524 Table 2 (Data Set 2), from the repository's CSV.
    fn table_2() -> Vec<CalRecord> {
        include_str!("../../../scenarios/data/arl-mr-524-table-2.csv")
            .lines()
            .skip(1)
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|c| c.trim().parse().unwrap()).collect();
                CalRecord {
                    angle_deg: v[0],
                    average: v[1],
                    amplitude: v[2],
                }
            })
            .collect()
    }

    fn table_2_calibration(average_outliers: OutlierPolicy) -> Calibration {
        let cfg = CalibrationConfig {
            field: 0.46,
            geometry: SensorGeometry::Inclined { mount_deg: 75.0 },
            fit: FitConfig::default(),
            average_outliers,
            amplitude_outliers: OutlierPolicy::None,
        };
        calibrate(&table_2(), &cfg).unwrap()
    }

    const SUFFIXES: [&str; 6] = [
        "fit",
        "residuals-x",
        "residuals-obs",
        "qq",
        "cooks",
        "leverage",
    ];

    fn expected(stem: &str, ext: &str) -> Vec<String> {
        ["average", "amplitude"]
            .iter()
            .flat_map(|role| {
                SUFFIXES
                    .iter()
                    .map(move |s| format!("{stem}-{role}-{s}.{ext}"))
            })
            .collect()
    }

    /// Non-background pixels in the central half of the image (the plot area).
    fn central_ink(img: &image::RgbImage) -> usize {
        let (w, h) = img.dimensions();
        let mut ink = 0;
        for y in h / 4..3 * h / 4 {
            for x in w / 4..3 * w / 4 {
                let p = img.get_pixel(x, y).0;
                if p.iter().any(|&c| c < 200) {
                    ink += 1;
                }
            }
        }
        ink
    }

    /// The contents of the `<text>` elements of an SVG document, trimmed.
    fn svg_texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|chunk| {
                let body = &chunk[chunk.find('>')? + 1..];
                Some(body[..body.find("</text>")?].trim().to_string())
            })
            .collect()
    }

    #[test]
    fn sanitizes_names() {
        for (input, want) in [
            ("Data Set 2", "data-set-2"),
            ("  ARL-MR-524 Table 2 (θm)!", "arl-mr-524-table-2-m"),
            ("a__b--c", "a-b-c"),
            ("ÄÖ", "dataset"),
            ("", "dataset"),
            ("x/../y", "x-y"),
        ] {
            assert_eq!(sanitize_name(input), want, "{input:?}");
        }
    }

    #[test]
    fn table_2_figures_decode_and_are_drawn() {
        let cal = table_2_calibration(OutlierPolicy::Manual(vec![3, 4]));
        // The report's line: 9.76 x + 88.77 without observations 3 and 4.
        let avg = cal.average_line.as_ref().unwrap();
        assert!((avg.slope.value - 9.7622).abs() < 1e-3);
        let figs = calibration_figures(&cal, "Data Set 2", &CalFigureConfig::default()).unwrap();
        let names: Vec<String> = figs.iter().map(Rendered::file_name).collect();
        assert_eq!(names, expected("data-set-2", "png"));
        for f in &figs {
            let img = image::load_from_memory(f.figure.as_bytes())
                .unwrap()
                .to_rgb8();
            assert_eq!(img.dimensions(), (1200, 800), "{}", f.stem);
            let ink = central_ink(&img);
            assert!(ink > 1000, "{} looks blank ({ink} ink pixels)", f.stem);
        }
    }

    #[test]
    fn svg_and_robust_figures() {
        for policy in [
            OutlierPolicy::Huber { c: 1.345 },
            OutlierPolicy::Tukey { c: 4.685 },
            OutlierPolicy::Bonferroni { alpha: 0.05 },
        ] {
            let cal = table_2_calibration(policy.clone());
            let cfg = CalFigureConfig {
                format: Format::Svg,
                ..CalFigureConfig::default()
            };
            let figs = calibration_figures(&cal, "DS2 robust", &cfg).unwrap();
            let names: Vec<String> = figs.iter().map(Rendered::file_name).collect();
            assert_eq!(names, expected("ds2-robust", "svg"), "{policy:?}");
            let text = |f: &Rendered| String::from_utf8(f.figure.as_bytes().to_vec()).unwrap();
            for f in &figs {
                let s = text(f);
                assert!(s.contains("<svg"), "{}", f.stem);
                assert!(s.contains("DS2 robust"), "{} lacks the data set", f.stem);
            }
            let fit = svg_texts(&text(&figs[0]));
            // Every policy here sets observations 3 and 4 apart; both are labelled.
            for obs in ["3", "4"] {
                assert!(fit.iter().any(|t| t == obs), "{policy:?}: {fit:?}");
            }
        }
    }

    #[test]
    fn robust_bands_bracket_the_line_and_widen_for_prediction() {
        let cal = table_2_calibration(OutlierPolicy::Huber { c: 1.345 });
        let line = cal.average_line.unwrap();
        let AfterFit::Robust(rf) = &line.outcome.after else {
            panic!("Huber gives a robust fit")
        };
        let bands = robust_bands(rf, &band_grid(&line.x));
        assert_eq!(bands.len(), BAND_GRID);
        for b in &bands {
            let yhat = rf.params[0] + rf.params[1] * b.x;
            assert!(b.prediction_lower < b.mean_lower && b.mean_lower < yhat);
            assert!(yhat < b.mean_upper && b.mean_upper < b.prediction_upper);
            // Symmetric about the line.
            assert!(((b.mean_upper - yhat) - (yhat - b.mean_lower)).abs() < 1e-9);
        }
        // At the slope's own x = 0 the mean band half-width is z·se(intercept),
        // which is the fit's interval of the intercept.
        let at0 = robust_bands(rf, &[0.0])[0];
        assert!((at0.mean_lower - rf.conf_int[0].0).abs() < 1e-9);
        assert!((at0.mean_upper - rf.conf_int[0].1).abs() < 1e-9);
    }

    #[test]
    fn linear_bands_match_the_closed_form() {
        // Closed form for a straight line: ŷ ± t·s·√(1/n + (x − x̄)²/Sxx).
        let cal = table_2_calibration(OutlierPolicy::Manual(vec![3, 4]));
        let line = cal.average_line.unwrap();
        let f = line.outcome.after.linear().unwrap();
        let xs: Vec<f64> = line.kept.iter().map(|&i| line.x[i]).collect();
        let n = xs.len() as f64;
        let xbar = xs.iter().sum::<f64>() / n;
        let sxx: f64 = xs.iter().map(|x| (x - xbar).powi(2)).sum();
        let t = magsonde_est::ols::t_quantile_two_sided(0.95, n - 2.0).unwrap();
        let s = f.resid_std_err;
        for b in linear_bands(f, &[-1.0, 0.3, 1.0]).unwrap() {
            let yhat = f.params[0] + f.params[1] * b.x;
            let hm = t * s * (1.0 / n + (b.x - xbar).powi(2) / sxx).sqrt();
            let hp = t * s * (1.0 + 1.0 / n + (b.x - xbar).powi(2) / sxx).sqrt();
            assert!((b.mean_upper - (yhat + hm)).abs() < 1e-9);
            assert!((b.prediction_lower - (yhat - hp)).abs() < 1e-9);
        }
    }

    fn huber_fit_of_table_2() -> RobustFit {
        let cal = table_2_calibration(OutlierPolicy::Huber { c: 1.345 });
        let line = cal.average_line.unwrap();
        match line.outcome.after {
            AfterFit::Robust(rf) => rf,
            _ => panic!("Huber gives a robust fit"),
        }
    }

    #[test]
    fn weighted_r_squared_is_ordinary_r_squared_for_unit_weights() {
        let y = [1.0, 2.0, 4.0, 4.5];
        let fit =
            magsonde_est::ols::fit_line(&[0.0, 1.0, 2.0, 3.0], &y, &FitConfig::default()).unwrap();
        let rf = RobustFit {
            resid: fit.resid.clone(),
            weights: vec![1.0; 4],
            ..huber_fit_of_table_2()
        };
        let r2 = rf.weighted_r_squared(&y).unwrap();
        assert!((r2 - fit.r_squared).abs() < 1e-12);
        // Every y equal: undefined, not NaN.
        assert_eq!(rf.weighted_r_squared(&[2.0; 4]), None);
    }

    #[test]
    fn bad_cycles_is_an_error() {
        let rec = Record {
            angle_deg: 0.0,
            roll_phase_rad: 0.0,
            fs_hz: 100.0,
            spin_hz: 10.0,
            true_dc: 0.0,
            true_amplitude: 0.0,
            filtered_dc: 0.0,
            filtered_amplitude: 0.0,
            filter_phase_rad: 0.0,
            t_s: vec![0.0, 0.01],
            roll_rad: vec![0.0, 0.0],
            ideal: vec![0.0, 0.0],
            filtered: vec![0.0, 0.0],
            noisy: vec![0.0, 0.0],
            output: vec![0.0, 0.0],
            clipped: vec![false, false],
            clipped_count: 0,
        };
        for cycles in [0.0, -1.0, f64::NAN] {
            let cfg = RecordFigureConfig {
                cycles,
                ..RecordFigureConfig::default()
            };
            let err = record_figure(&rec, "r", "r", &cfg).unwrap_err();
            assert!(matches!(err, ReportError::Invalid(_)), "{err}");
        }
        // A record shorter than a cycle still draws, without mean and sine fit.
        let fig = record_figure(&rec, "short", "short", &RecordFigureConfig::default()).unwrap();
        assert_eq!(fig.file_name(), "short.png");
    }
}
