//! The figures of `magsonde calibrate --plots DIR` on a recorded multi-rate experiment
//! ([`magsonde_study::recorded::RecordedAnalysis`]), drawn with `magsonde-plot`'s
//! [`SweepPlot`]:
//!
//! - `{stem}-ratio-vs-f`: the per-rate ratio `R = Sf_amp/|Sf_avg|` with its expanded
//!   uncertainty U (k = 2) against the spin rate, with every fitted model's curve;
//! - `{stem}-ratio-vs-f-{model}`: the same for one model, with its band: the envelope of
//!   the curve over the corners of its parameters' intervals (`ratio` or `scale`,
//!   `cutoff_hz`, `damping`; a one-sided cutoff bound reaches fc = ∞, no roll-off). A
//!   model with a parameter at a bound is labelled "(at bound)" and drawn without a band;
//! - `{stem}-phase-vs-f`: the per-rate lag behind the roll reference with U, and every
//!   model's phase curve (when the recording has a roll reference);
//! - `{stem}-average-by-rate` and `{stem}-amplitude-by-rate`: the average line
//!   (against cos θm) and the amplitude line (against |sin θm|) with one colour per spin
//!   rate, so a slope that changes with the rate shows.
//!
//! The error bars of the sweep figures are ± U, which the series labels say
//! (magsonde-plot's own note names them after its Monte Carlo use).

use magsonde_est::calib::LineRole;
use magsonde_est::rate_models::{
    Curve as ModelCurve, ModelFit, ModelName, ParamName, RateAnalysis,
};
use magsonde_plot::{
    Curve, CurveStyle, FigureConfig, Format, Quantity, SweepPlot, SweepPoint, SweepSeries,
};
use magsonde_study::recorded::RecordedAnalysis;

use crate::figures::{Rendered, sanitize_name};
use crate::format::num;
use crate::{ReportError, Result};

/// Options of [`recorded_figures`].
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedFigureConfig {
    /// PNG or SVG.
    pub format: Format,
    /// Unit of the average and the amplitude, e.g. `"bits"`.
    pub unit: String,
    /// Points of each model curve (log-spaced over the rates, ≥ 2).
    pub grid: usize,
}

impl Default for RecordedFigureConfig {
    fn default() -> Self {
        Self {
            format: Format::Png,
            unit: "bits".into(),
            grid: 160,
        }
    }
}

fn render(stem: String, what: &str, plot: &SweepPlot, cfg: &FigureConfig) -> Result<Rendered> {
    let figure = plot.render(cfg).map_err(|source| ReportError::Figure {
        what: what.to_owned(),
        stem: stem.clone(),
        source,
    })?;
    Ok(Rendered { stem, figure })
}

/// Log-spaced frequencies from `lo/1.5` to `1.5·hi`.
fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let n = n.max(2);
    let (a, b) = ((lo / 1.5).ln(), (hi * 1.5).ln());
    (0..n)
        .map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// The model's curve with each parameter at an end of its interval: every corner of the
/// box of the `ratio`/`scale`, `cutoff_hz` and `damping` intervals (the estimate where a
/// parameter has no interval).
fn corner_curves(m: &ModelFit) -> Vec<ModelCurve> {
    let base = m.curve;
    let mut curves = vec![base];
    let ends = |name: ParamName| -> Vec<f64> {
        match m.params.get(name) {
            Some(p) if !p.fixed => p.ci.iter().flatten().copied().collect(),
            _ => Vec::new(),
        }
    };
    let scales: Vec<f64> = [ParamName::Ratio, ParamName::Scale]
        .into_iter()
        .flat_map(ends)
        .collect();
    if !scales.is_empty() {
        curves = curves
            .iter()
            .flat_map(|c| scales.iter().map(move |&s| ModelCurve { scale: s, ..*c }))
            .collect();
    }
    if let Some(p) = m.params.get(ParamName::CutoffHz).filter(|p| !p.fixed) {
        // A missing upper end (one-sided bound) is fc = ∞: g = 0.
        let gs: Vec<f64> = match p.ci {
            [Some(lo), Some(hi)] => vec![1.0 / lo, 1.0 / hi],
            [Some(lo), None] => vec![1.0 / lo, 0.0],
            _ => Vec::new(),
        };
        let gs: Vec<f64> = gs.into_iter().filter(|g| g.is_finite()).collect();
        if !gs.is_empty() {
            curves = curves
                .iter()
                .flat_map(|c| {
                    gs.iter().map(move |&g| ModelCurve {
                        inv_cutoff: g,
                        ..*c
                    })
                })
                .collect();
        }
    }
    let zetas = ends(ParamName::Damping);
    if !zetas.is_empty() {
        curves = curves
            .iter()
            .flat_map(|c| zetas.iter().map(move |&z| ModelCurve { damping: z, ..*c }))
            .collect();
    }
    curves
}

/// The gain band of a model on `fs`: (f, lower, upper) over [`corner_curves`].
fn gain_band(m: &ModelFit, fs: &[f64]) -> Vec<(f64, f64, f64)> {
    let curves = corner_curves(m);
    fs.iter()
        .map(|&f| {
            let (lo, hi) = curves
                .iter()
                .map(|c| c.gain(f))
                .filter(|g| g.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), g| {
                    (a.min(g), b.max(g))
                });
            (f, lo, hi)
        })
        .filter(|(_, lo, hi)| lo.is_finite() && hi.is_finite())
        .collect()
}

/// A model's legend label: its name and cutoff (or ratio), and "(at bound)" when a
/// parameter sits at the end of its searched range.
fn model_label(m: &ModelFit) -> String {
    let label = model_name_value(m);
    if m.at_bound() {
        format!("{label} (at bound)")
    } else {
        label
    }
}

fn model_name_value(m: &ModelFit) -> String {
    let p = |n: ParamName| m.params.get(n).and_then(|p| p.estimate);
    match (p(ParamName::CutoffHz), p(ParamName::Ratio)) {
        (Some(fc), _) => format!("{}, fc = {} Hz", m.name.as_str(), num(fc, 3)),
        (None, Some(r)) => format!("{}, R = {}", m.name.as_str(), num(r, 4)),
        (None, None) if m.params.get(ParamName::CutoffHz).is_some() => {
            format!("{}, no roll-off (fc = ∞)", m.name.as_str())
        }
        _ => m.name.as_str().to_owned(),
    }
}

/// A model's phase-figure label: its phase law, with its cutoff.
fn phase_label(m: &ModelFit) -> String {
    let delay = if m
        .params
        .get(ParamName::LatencyS)
        .is_some_and(|p| !p.fixed || p.estimate.is_some_and(|t| t != 0.0))
    {
        " + 2πfτ"
    } else {
        ""
    };
    let law = match m.name {
        ModelName::Constant => format!("φ₀{delay} (no filter lag)"),
        ModelName::SecondOrder => format!("φ₀{delay} + second-order lag"),
        ModelName::FirstOrder | ModelName::FirstOrderScaled => {
            format!("φ₀{delay} + atan(f/fc)")
        }
    };
    match m.params.get(ParamName::CutoffHz).and_then(|p| p.estimate) {
        Some(fc) => format!("{}: {law}, fc = {} Hz", m.name.as_str(), num(fc, 3)),
        None => format!("{}: {law}", m.name.as_str()),
    }
}

/// `note` followed by the pairs of models whose curves (`value`) agree within 0.1 % of
/// the curves' range at every drawn rate, drawn on top of each other.
fn with_coincidences(
    note: Option<String>,
    models: &[ModelFit],
    fs: &[f64],
    value: impl Fn(&ModelFit, f64) -> f64,
) -> Option<String> {
    let curves: Vec<Vec<f64>> = models
        .iter()
        .map(|m| fs.iter().map(|&f| value(m, f)).collect())
        .collect();
    let all = curves.iter().flatten().copied().filter(|v| v.is_finite());
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    let tol = 1e-3 * (hi - lo).max(f64::MIN_POSITIVE);
    let mut pairs = Vec::new();
    for (i, a) in curves.iter().enumerate() {
        for (j, b) in curves.iter().enumerate().skip(i + 1) {
            if a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol) {
                pairs.push(format!(
                    "{} and {}",
                    models[i].name.as_str(),
                    models[j].name.as_str()
                ));
            }
        }
    }
    if pairs.is_empty() {
        return note;
    }
    let joined = format!("curves that coincide (within 0.1 %): {}", pairs.join("; "));
    Some(match note {
        Some(n) => format!("{n}; {joined}"),
        None => joined,
    })
}

fn ratio_series(a: &RecordedAnalysis) -> Option<SweepSeries> {
    let points: Vec<SweepPoint> = a
        .rates
        .iter()
        .filter_map(|r| {
            r.row.ratio.map(|x| SweepPoint {
                x: r.spin_hz,
                mean: x.value,
                mean_error: x.u,
                band: None,
            })
        })
        .collect();
    (!points.is_empty()).then(|| SweepSeries {
        label: "measured R = Sf_amp/|Sf_avg| per rate, bars ± U (k = 2)".into(),
        points,
    })
}

/// The note under the sweep figures: what their error bars show.
fn u_note() -> Option<String> {
    Some("error bars: \u{b1} U (k = 2), the expanded uncertainty of each rate".into())
}

/// What the frequency figures share: names, the spin-rate axis on its log-spaced grid,
/// the ratio axis, the measured ratio series and the verdict subtitle.
struct RateFigures<'a> {
    name: &'a str,
    stem: &'a str,
    f: Quantity,
    fs: Vec<f64>,
    r: Quantity,
    measured: SweepSeries,
    verdict: String,
    log: FigureConfig,
}

impl RateFigures<'_> {
    /// The measured ratio with every model's curve.
    fn ratio_all_models(&self, freq: &RateAnalysis) -> Result<Rendered> {
        let curves: Vec<Curve> = freq
            .models
            .iter()
            .map(|m| Curve {
                label: model_label(m),
                points: self.fs.iter().map(|&x| (x, m.curve.gain(x))).collect(),
            })
            .collect();
        let plot = SweepPlot {
            dataset: self.verdict.clone(),
            x: self.f.clone(),
            y: self.r.clone(),
            series: vec![self.measured.clone()],
            analytic: curves,
            references: Vec::new(),
            error_note: with_coincidences(u_note(), &freq.models, &self.fs, |m, f| m.curve.gain(f)),
            curve_style: CurveStyle::Distinct,
        };
        render(
            format!("{}-ratio-vs-f", self.stem),
            "ratio against spin rate",
            &plot,
            &self.log,
        )
    }

    /// The measured ratio with one model's curve and its band (no band for a model with
    /// a parameter at a bound: its intervals do not describe it).
    fn ratio_one_model(&self, m: &ModelFit) -> Result<Rendered> {
        let band = if m.at_bound() {
            Vec::new()
        } else {
            gain_band(m, &self.fs)
        };
        // The band as one closed outline: the lower edge up in f, the upper edge back.
        let mut outline: Vec<(f64, f64)> = band.iter().map(|&(x, l, _)| (x, l)).collect();
        outline.extend(band.iter().rev().map(|&(x, _, h)| (x, h)));
        if let Some(&first) = outline.first() {
            outline.push(first);
        }
        let mut analytic = vec![Curve {
            label: model_label(m),
            points: self.fs.iter().map(|&x| (x, m.curve.gain(x))).collect(),
        }];
        if !outline.is_empty() {
            analytic.push(Curve {
                label: "band: the curve over its parameters' 95 % intervals".into(),
                points: outline,
            });
        }
        let plot = SweepPlot {
            dataset: format!("{}: {}", self.name, m.name.as_str()),
            x: self.f.clone(),
            y: self.r.clone(),
            series: vec![self.measured.clone()],
            analytic,
            references: Vec::new(),
            error_note: u_note(),
            curve_style: CurveStyle::Dashed,
        };
        render(
            format!(
                "{}-ratio-vs-f-{}",
                self.stem,
                m.name.as_str().replace('_', "-")
            ),
            &format!("ratio against spin rate, {}", m.name.as_str()),
            &plot,
            &self.log,
        )
    }

    /// The measured phase lag per rate with every model's phase curve, when the
    /// recording has a roll reference.
    fn phase(&self, a: &RecordedAnalysis, freq: &RateAnalysis) -> Result<Option<Rendered>> {
        let lags: Vec<SweepPoint> = a
            .rates
            .iter()
            .filter_map(|r| {
                r.row.phase_lag_deg.map(|p| SweepPoint {
                    x: r.spin_hz,
                    mean: p.value,
                    mean_error: p.u,
                    band: None,
                })
            })
            .collect();
        if !freq.has_phase || lags.is_empty() {
            return Ok(None);
        }
        let plot = SweepPlot {
            dataset: self.verdict.clone(),
            x: self.f.clone(),
            y: Quantity::new("Phase lag behind the roll reference", "degrees"),
            series: vec![SweepSeries {
                label: "measured lag per rate, bars ± U (k = 2)".into(),
                points: lags,
            }],
            analytic: freq
                .models
                .iter()
                .map(|m| Curve {
                    label: phase_label(m),
                    points: self
                        .fs
                        .iter()
                        .map(|&x| (x, m.curve.phase(x).to_degrees()))
                        .collect(),
                })
                .collect(),
            references: Vec::new(),
            error_note: with_coincidences(u_note(), &freq.models, &self.fs, |m, f| {
                m.curve.phase(f).to_degrees()
            }),
            curve_style: CurveStyle::Distinct,
        };
        render(
            format!("{}-phase-vs-f", self.stem),
            "phase lag against spin rate",
            &plot,
            &self.log,
        )
        .map(Some)
    }
}

/// The frequency figures (ratio with all models, with each model, phase), when the
/// analysis has a frequency section and a measured ratio.
fn frequency_figures(
    a: &RecordedAnalysis,
    name: &str,
    stem: &str,
    cfg: &RecordedFigureConfig,
    log: FigureConfig,
) -> Result<Vec<Rendered>> {
    let mut out = Vec::new();
    let f = Quantity::new("Spin frequency f_spin", "Hz");
    let (lo, hi) = a
        .rates
        .iter()
        .map(|r| r.spin_hz)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
            (l.min(x), h.max(x))
        });
    let (Some(freq), Some(measured)) = (&a.frequency, ratio_series(a)) else {
        return Ok(out);
    };
    let fs = grid(lo, hi, cfg.grid);
    let verdict = format!(
        "{name}: verdict {}{}",
        freq.verdict.explanation,
        freq.verdict
            .model
            .map_or(String::new(), |m| format!(" ({})", m.as_str()))
    )
    .to_lowercase();
    let figs = RateFigures {
        name,
        stem,
        f,
        fs,
        r: Quantity::dimensionless("Ratio R = Sf_amp/|Sf_avg|"),
        measured,
        verdict,
        log,
    };
    out.push(figs.ratio_all_models(freq)?);
    for m in &freq.models {
        out.push(figs.ratio_one_model(m)?);
    }
    out.extend(figs.phase(a, freq)?);
    Ok(out)
}

/// Picks a line's (x, y) from a record.
type Pick = fn(&magsonde_est::calib::CalRecord) -> (f64, f64);

/// One series per spin rate of the `key` line, labelled
/// with the rate, its record count and its scale factor; rates without records are
/// left out.
fn line_series(a: &RecordedAnalysis, key: LineRole, pick: Pick) -> Vec<SweepSeries> {
    a.rates
        .iter()
        .map(|rc| {
            let sf = if key == LineRole::Average {
                rc.row.sf_avg.map(|e| e.value)
            } else {
                Some(rc.row.sf_amp.value)
            };
            SweepSeries {
                label: format!(
                    "{} Hz ({} records){}",
                    num(rc.spin_hz, 4),
                    rc.records.len(),
                    sf.map_or(String::new(), |s| format!(", Sf = {}", num(s, 3)))
                ),
                points: rc
                    .records
                    .iter()
                    .map(|r| {
                        let (x, y) = pick(r);
                        SweepPoint {
                            x,
                            mean: y,
                            mean_error: 0.0,
                            band: None,
                        }
                    })
                    .collect(),
            }
        })
        .filter(|s| !s.points.is_empty())
        .collect()
}

/// The average line (against cos θm) and the amplitude line (against |sin θm|), one
/// colour per rate.
fn line_figures(
    a: &RecordedAnalysis,
    name: &str,
    stem: &str,
    cfg: &RecordedFigureConfig,
    fig: &FigureConfig,
) -> Result<Vec<Rendered>> {
    let mut out = Vec::new();
    let lines: [(LineRole, &str, Quantity, Pick); 2] = [
        (
            LineRole::Average,
            "Average output",
            Quantity::dimensionless("cos θm"),
            |r| (r.angle_deg.to_radians().cos(), r.average),
        ),
        (
            LineRole::Amplitude,
            "Amplitude",
            Quantity::dimensionless("|sin θm|"),
            |r| (r.angle_deg.to_radians().sin().abs(), r.amplitude),
        ),
    ];
    for (key, yname, x, pick) in lines {
        let series = line_series(a, key, pick);
        if series.is_empty() {
            continue;
        }
        let plot = SweepPlot {
            dataset: format!("{name}: the {key} line, one colour per spin rate"),
            x,
            y: Quantity::new(yname, cfg.unit.clone()),
            series,
            analytic: Vec::new(),
            references: Vec::new(),
            error_note: u_note(),
            curve_style: CurveStyle::Dashed,
        };
        out.push(render(
            format!("{stem}-{key}-by-rate"),
            &format!("{key} line by spin rate"),
            &plot,
            fig,
        )?);
    }
    Ok(out)
}

/// The figures of a recorded multi-rate experiment (module docs), with file stems
/// starting with `sanitize_name(name)`.
///
/// # Errors
/// A figure that cannot be drawn (no finite data).
pub fn recorded_figures(
    a: &RecordedAnalysis,
    name: &str,
    cfg: &RecordedFigureConfig,
) -> Result<Vec<Rendered>> {
    let stem = sanitize_name(name);
    let fig = FigureConfig::with_format(cfg.format);
    let log = FigureConfig {
        log_x: true,
        ..fig.clone()
    };
    let mut out = frequency_figures(a, name, &stem, cfg, log)?;
    // The two lines, one colour per rate.
    out.extend(line_figures(a, name, &stem, cfg, &fig)?);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use magsonde_est::calib::SensorGeometry;
    use magsonde_study::input::{self, Data};
    use magsonde_study::recorded::{RecordedConfig, analyze_recording};
    use std::path::Path;

    fn analysis() -> RecordedAnalysis {
        // Written by tests/reference/recording.py --model mount --true-mount-deg 72 --seed 2.
        let text = include_str!("../../magsonde-study/tests/data/rec_mount.csv");
        let Data::Series(recs) = input::parse(Path::new("rec_mount.csv"), text).unwrap() else {
            panic!("a time series");
        };
        let cfg = RecordedConfig::new(SensorGeometry::Inclined { mount_deg: 75.0 });
        analyze_recording(&recs, &cfg).unwrap()
    }

    #[test]
    fn every_figure_is_drawn_and_not_blank() {
        let a = analysis();
        let figs = recorded_figures(&a, "rec mount", &RecordedFigureConfig::default()).unwrap();
        let stems: Vec<&str> = figs.iter().map(|f| f.stem.as_str()).collect();
        let models = a.frequency.as_ref().unwrap().models.len();
        assert_eq!(figs.len(), 1 + models + 1 + 2, "{stems:?}");
        for want in [
            "rec-mount-ratio-vs-f",
            "rec-mount-ratio-vs-f-first-order-scaled",
            "rec-mount-phase-vs-f",
            "rec-mount-average-by-rate",
            "rec-mount-amplitude-by-rate",
        ] {
            assert!(stems.contains(&want), "{want} in {stems:?}");
        }
        for f in &figs {
            let img = image::load_from_memory(f.figure.as_bytes())
                .unwrap()
                .to_rgb8();
            let first = img.get_pixel(0, 0);
            let differ = img.pixels().filter(|p| *p != first).count();
            assert!(
                differ > img.len() / 3 / 100,
                "{}: only {differ} pixels differ from the background",
                f.stem
            );
        }
    }

    #[test]
    fn bands_hold_the_curve() {
        let a = analysis();
        let fs = grid(2.0, 20.0, 50);
        for m in &a.frequency.as_ref().unwrap().models {
            for (f, lo, hi) in gain_band(m, &fs) {
                let g = m.curve.gain(f);
                assert!(lo <= g + 1e-12 && g <= hi + 1e-12, "{:?} at {f}", m.name);
            }
        }
    }

    #[test]
    fn svg_figures_are_text() {
        let a = analysis();
        let cfg = RecordedFigureConfig {
            format: Format::Svg,
            ..RecordedFigureConfig::default()
        };
        let figs = recorded_figures(&a, "r", &cfg).unwrap();
        assert!(figs.iter().all(|f| f.file_name().ends_with(".svg")));
        let svg = std::str::from_utf8(figs[0].figure.as_bytes()).unwrap();
        assert!(svg.contains("<svg") && !svg.contains("NaN"));
    }

    #[test]
    fn coinciding_curves_are_named_in_the_note() {
        let a = analysis();
        let freq = a.frequency.unwrap();
        let fs = grid(2.0, 20.0, 50);
        let gain = |m: &ModelFit, f: f64| m.curve.gain(f);
        // A model and its exact copy under another name coincide.
        let mut models = freq.models.clone();
        let mut twin = models[0].clone();
        twin.name = ModelName::SecondOrder;
        models = vec![models[0].clone(), twin];
        let note = with_coincidences(None, &models, &fs, gain).unwrap();
        assert!(note.contains("constant and second_order"), "{note}");
        // A curve 1 % away is not said to coincide.
        let mut apart = models[0].clone();
        apart.curve.scale *= 1.01;
        let note = with_coincidences(Some("bars".into()), &[models[0].clone(), apart], &fs, gain);
        assert_eq!(note.as_deref(), Some("bars"));
    }
}
