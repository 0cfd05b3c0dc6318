//! Parameter sweeps: estimator means with Monte Carlo error bars and 2.5–97.5 %
//! bands, several estimators overlaid, optional analytic curves.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::axis::format_sig;
use crate::config::{Figure, FigureConfig, Quantity};
use crate::distribution::ReferenceLine;
use crate::error::{DrawResultExt, PlotError, Result};
use crate::frame::{
    Chart, Draw, Frame, Glyph, LegendEntry, Shape, Style, dashed, draw_frame, draw_marker,
    in_sentence, palette, render, rgba,
};

/// One sweep point of one estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPoint {
    /// Swept parameter value (e.g. spin frequency).
    pub x: f64,
    /// Monte Carlo mean of the estimator.
    pub mean: f64,
    /// Half-length of the error bar, drawn as mean ± `mean_error`: usually the Monte
    /// Carlo standard error of the mean s/√N, or a multiple of it (the caller decides
    /// and says so in the series label). Must be ≥ 0; 0 draws no bar.
    pub mean_error: f64,
    /// (2.5 %, 97.5 %) quantiles of the estimator's distribution, drawn as a shaded
    /// band; `None` for no band at this point.
    pub band: Option<(f64, f64)>,
}

/// The sweep of one estimator.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSeries {
    /// Legend label, e.g. `"Amplitude-based, (max − min)/2"`.
    pub label: String,
    /// Points, any order (sorted by x for drawing).
    pub points: Vec<SweepPoint>,
}

/// A curve given as points (e.g. an analytic prediction), drawn as a line.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend label, e.g. `"Analytic 1/√(1 + (f/fc)²)"`.
    pub label: String,
    /// (x, y) points in drawing order; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
}

/// Inputs of the sweep figure.
///
/// Each estimator is drawn as markers at its means joined by a line, with error bars
/// (mean ± `mean_error`) and a shaded 2.5–97.5 % band. To keep overlaid error bars
/// apart, series k of m is drawn shifted horizontally by (k − (m − 1)/2)·6 px (the
/// bands are not shifted). Analytic curves are drawn as dashed lines, reference
/// values as thin horizontal lines. Set [`FigureConfig::log_x`] / `log_y` for log
/// axes. Points with a non-finite x, mean or error are skipped (noted on the figure).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPlot {
    /// Scenario or data-set name (shown in the subtitle).
    pub dataset: String,
    /// The swept parameter (x axis).
    pub x: Quantity,
    /// The estimated quantity (y axis).
    pub y: Quantity,
    /// One series per estimator.
    pub series: Vec<SweepSeries>,
    /// Optional analytic curves.
    pub analytic: Vec<Curve>,
    /// Optional horizontal reference lines (e.g. the true value).
    pub references: Vec<ReferenceLine>,
    /// What the error bars show, for the note under the figure; `None`:
    /// "mean ± Monte Carlo error" (a Monte Carlo sweep).
    pub error_note: Option<String>,
    /// How the analytic curves are told apart.
    pub curve_style: CurveStyle,
}

/// How a [`SweepPlot`]'s analytic curves are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CurveStyle {
    /// Dashed, one colour each.
    #[default]
    Dashed,
    /// One colour, line style (dashed, solid in turn) and marker each, the markers at six
    /// points along the curve and staggered between curves, so that curves lying on top
    /// of each other stay visible.
    Distinct,
}

/// The markers of the analytic curves under [`CurveStyle::Distinct`], in order (the
/// measured series use [`Shape::SERIES`], starting with a filled circle).
const CURVE_SHAPES: [Shape; 4] = [Shape::Square, Shape::Triangle, Shape::Diamond, Shape::Cross];

/// Markers per curve under [`CurveStyle::Distinct`].
const CURVE_MARKS: usize = 6;

impl CurveStyle {
    /// Whether curve `i` is dashed.
    fn dashed(self, i: usize) -> bool {
        self == CurveStyle::Dashed || i.is_multiple_of(2)
    }

    /// Curve `i`'s marker, if it has any.
    fn shape(self, i: usize) -> Option<Shape> {
        (self == CurveStyle::Distinct).then(|| CURVE_SHAPES[i % CURVE_SHAPES.len()])
    }
}

/// Where curve `i` of `n` puts its markers among `len` points: [`CURVE_MARKS`] evenly
/// spaced indices, shifted by `(i + 1)/(n + 1)` of a spacing so that curves that coincide
/// show each of their markers.
fn mark_indices(i: usize, n: usize, len: usize) -> Vec<usize> {
    if len == 0 {
        return Vec::new();
    }
    let step = len as f64 / CURVE_MARKS as f64;
    let shift = (i + 1) as f64 / (n + 1) as f64;
    (0..CURVE_MARKS)
        .map(|k| (((k as f64 + shift) * step) as usize).min(len - 1))
        .collect()
}

impl SweepPlot {
    /// Renders the figure.
    ///
    /// # Errors
    /// [`PlotError::EmptySeries`] without series or for a series without points,
    /// [`PlotError::NoFiniteData`] when no point is finite,
    /// [`PlotError::InvalidParameter`] for a negative `mean_error`, a band with
    /// lower > upper, or a non-finite reference value,
    /// [`PlotError::NonPositiveOnLogAxis`].
    pub fn render(&self, cfg: &FigureConfig) -> Result<Figure> {
        render(self, cfg)
    }
}

type Prepared = (
    Vec<(String, Vec<SweepPoint>)>,
    Vec<(String, Vec<(f64, f64)>)>,
    usize,
);

impl SweepPlot {
    fn prepare(&self) -> Result<Prepared> {
        if self.series.is_empty() {
            return Err(PlotError::EmptySeries {
                what: "sweep series".into(),
            });
        }
        let mut skipped = 0;
        let mut series = Vec::new();
        let mut any = false;
        for s in &self.series {
            if s.points.is_empty() {
                return Err(PlotError::EmptySeries {
                    what: format!("sweep series `{}`", s.label),
                });
            }
            let mut pts = Vec::new();
            for p in &s.points {
                if !(p.x.is_finite() && p.mean.is_finite() && p.mean_error.is_finite()) {
                    skipped += 1;
                    continue;
                }
                if p.mean_error < 0.0 {
                    return Err(PlotError::InvalidParameter {
                        name: format!("mean_error of `{}`", s.label),
                        value: p.mean_error,
                        reason: "must be >= 0",
                    });
                }
                let mut p = *p;
                if let Some((lo, hi)) = p.band {
                    if !(lo.is_finite() && hi.is_finite()) {
                        p.band = None;
                    } else if lo > hi {
                        return Err(PlotError::InvalidParameter {
                            name: format!("band of `{}` (lower bound)", s.label),
                            value: lo,
                            reason: "the lower band edge must not exceed the upper one",
                        });
                    }
                }
                pts.push(p);
            }
            pts.sort_by(|a, b| a.x.total_cmp(&b.x));
            any |= !pts.is_empty();
            series.push((s.label.clone(), pts));
        }
        if !any {
            return Err(PlotError::NoFiniteData {
                what: "sweep points".into(),
                skipped,
            });
        }
        for r in &self.references {
            crate::frame::require_finite(&format!("reference `{}`", r.label), r.value)?;
        }
        let curves = self
            .analytic
            .iter()
            .map(|c| {
                let pts: Vec<(f64, f64)> = c
                    .points
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .collect();
                skipped += c.points.len() - pts.len();
                (c.label.clone(), pts)
            })
            .collect();
        Ok((series, curves, skipped))
    }
}

/// The colours of the analytic curves, in order.
const CURVE_COLORS: [RGBColor; 4] = [palette::INK, palette::PURPLE, palette::SKY, palette::GREY];

/// Which decorations any point of any series has.
#[derive(Debug, Clone, Copy, Default)]
struct Decorations {
    /// Some point has a 2.5–97.5 % band.
    band: bool,
    /// Some point has an error bar (`mean_error` > 0).
    error: bool,
}

/// Adds every series (points, error bars, bands, joining line) and curve to the
/// frame's extents and occupancy; returns which decorations occur.
fn add_series_extents(
    fr: &mut Frame,
    series: &[(String, Vec<SweepPoint>)],
    curves: &[(String, Vec<(f64, f64)>)],
) -> Decorations {
    let mut deco = Decorations::default();
    for (label, pts) in series {
        for p in pts {
            let what = format!("series `{label}`");
            fr.add_point(&what, p.x, p.mean);
            if p.mean_error > 0.0 {
                deco.error = true;
                fr.add_line(
                    &what,
                    &[(p.x, p.mean - p.mean_error), (p.x, p.mean + p.mean_error)],
                );
            }
            if let Some((lo, hi)) = p.band {
                deco.band = true;
                fr.add_line(&format!("band of `{label}`"), &[(p.x, lo), (p.x, hi)]);
            }
        }
        let line: Vec<(f64, f64)> = pts.iter().map(|p| (p.x, p.mean)).collect();
        fr.add_line(&format!("series `{label}`"), &line);
    }
    for (label, pts) in curves {
        fr.add_line(&format!("curve `{label}`"), pts);
    }
    deco
}

/// Adds one legend row per series: band, error bar (when any point has them), line
/// and marker glyphs.
fn push_series_legend(
    fr: &mut Frame,
    st: &Style,
    series: &[(String, Vec<SweepPoint>)],
    deco: Decorations,
) {
    for (i, (label, _)) in series.iter().enumerate() {
        let color = palette::SERIES[i % palette::SERIES.len()];
        let mut glyphs = vec![
            Glyph::Line {
                color: color.to_rgba(),
                width: st.thin(),
                dashed: false,
            },
            Glyph::Marker {
                shape: Shape::SERIES[i % Shape::SERIES.len()],
                color: color.to_rgba(),
            },
        ];
        if deco.error {
            glyphs.insert(
                0,
                Glyph::ErrorBar {
                    color: color.to_rgba(),
                },
            );
        }
        if deco.band {
            glyphs.insert(
                0,
                Glyph::Band {
                    color: rgba(color, 0.15),
                },
            );
        }
        fr.legend.push(LegendEntry::new(label.clone(), glyphs));
    }
}

impl SweepPlot {
    /// Adds the reference lines across the series' x range to the frame's extents.
    fn add_reference_extents(&self, fr: &mut Frame, series: &[(String, Vec<SweepPoint>)]) {
        let (xlo, xhi) = series
            .iter()
            .flat_map(|s| s.1.iter().map(|p| p.x))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            });
        for r in &self.references {
            fr.add_line(
                &format!("reference `{}`", r.label),
                &[(xlo, r.value), (xhi, r.value)],
            );
        }
    }

    /// Draws analytic curve `i` of `n` in its colour and line style, with its markers.
    fn draw_curve<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        root: &DrawingArea<DB, Shift>,
        st: &Style,
        (i, n): (usize, usize),
        pts: &[(f64, f64)],
    ) -> Result<()> {
        let color = CURVE_COLORS[i % CURVE_COLORS.len()];
        let style = ShapeStyle::from(color).stroke_width(st.line());
        if self.curve_style.dashed(i) {
            dashed(chart, pts.to_vec(), style, st)?;
        } else {
            chart
                .draw_series(LineSeries::new(pts.to_vec(), style))
                .draw_err()?;
        }
        if let Some(shape) = self.curve_style.shape(i) {
            for k in mark_indices(i, n, pts.len()) {
                let c = chart.backend_coord(&pts[k]);
                draw_marker(root, c, shape, st.marker(), color.to_rgba())?;
            }
        }
        Ok(())
    }

    /// Adds the legend rows of the curves and the reference values, and the note on
    /// what the error bars and the shading show.
    fn push_curve_legend_and_note(
        &self,
        fr: &mut Frame,
        st: &Style,
        curves: &[(String, Vec<(f64, f64)>)],
        deco: Decorations,
    ) {
        for (i, (label, _)) in curves.iter().enumerate() {
            let color = CURVE_COLORS[i % CURVE_COLORS.len()].to_rgba();
            let mut glyphs = vec![Glyph::Line {
                color,
                width: st.line(),
                dashed: self.curve_style.dashed(i),
            }];
            glyphs.extend(
                self.curve_style
                    .shape(i)
                    .map(|shape| Glyph::Marker { shape, color }),
            );
            fr.legend.push(LegendEntry::new(label.clone(), glyphs));
        }
        for r in &self.references {
            fr.legend.push(LegendEntry::line(
                format!(
                    "{} = {}{}",
                    r.label,
                    format_sig(r.value, 4),
                    self.y.unit_suffix()
                ),
                palette::GREY.to_rgba(),
                st.thin(),
                false,
            ));
        }
        if deco.band || deco.error {
            let mut parts = Vec::new();
            if deco.error {
                parts.push(
                    self.error_note
                        .as_deref()
                        .unwrap_or("error bars: mean \u{b1} Monte Carlo error"),
                );
            }
            if deco.band {
                parts.push("shaded: 2.5\u{2013}97.5 % of the estimates");
            }
            fr.notes.push(parts.join("; "));
        }
    }
}

/// Draws every series' bands: one polygon per run of points with a band, a thick
/// vertical bar for a run of one point.
fn draw_bands<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    st: &Style,
    series: &[(String, Vec<SweepPoint>)],
) -> Result<()> {
    for (i, (_, pts)) in series.iter().enumerate() {
        let color = palette::SERIES[i % palette::SERIES.len()];
        for run in pts.split(|p| p.band.is_none()) {
            if run.is_empty() {
                continue;
            }
            let lo = run.iter().filter_map(|p| p.band.map(|b| (p.x, b.0)));
            let hi: Vec<(f64, f64)> = run
                .iter()
                .filter_map(|p| p.band.map(|b| (p.x, b.1)))
                .collect();
            let poly: Vec<(f64, f64)> = lo.chain(hi.iter().rev().copied()).collect();
            if run.len() == 1 {
                // A single point: a vertical bar instead of an area.
                chart
                    .draw_series(LineSeries::new(
                        poly,
                        ShapeStyle::from(rgba(color, 0.35)).stroke_width(st.upx(8.0)),
                    ))
                    .draw_err()?;
            } else {
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        poly,
                        rgba(color, 0.15).filled(),
                    )))
                    .draw_err()?;
            }
        }
    }
    Ok(())
}

/// Draws series `i` of `n_series`, shifted by (i − (n − 1)/2)·6 px: the joining
/// line, then per point its error bar with caps and its marker.
fn draw_series_points<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    root: &DrawingArea<DB, Shift>,
    st: &Style,
    (i, n_series): (usize, usize),
    pts: &[SweepPoint],
) -> Result<()> {
    let color = palette::SERIES[i % palette::SERIES.len()];
    let shape = Shape::SERIES[i % Shape::SERIES.len()];
    let dx = ((i as f64 - (n_series as f64 - 1.0) / 2.0) * 6.0 * st.s).round() as i32;
    let px: Vec<(i32, i32)> = pts
        .iter()
        .map(|p| {
            let c = chart.backend_coord(&(p.x, p.mean));
            (c.0 + dx, c.1)
        })
        .collect();
    let line_style = ShapeStyle::from(color).stroke_width(st.thin());
    root.draw(&PathElement::new(px.clone(), line_style))
        .draw_err()?;
    let bar = ShapeStyle::from(color).stroke_width(st.thin());
    let cap = st.px(5.0);
    for (p, c) in pts.iter().zip(&px) {
        if p.mean_error > 0.0 {
            let top = chart.backend_coord(&(p.x, p.mean + p.mean_error)).1;
            let bot = chart.backend_coord(&(p.x, p.mean - p.mean_error)).1;
            root.draw(&PathElement::new(vec![(c.0, top), (c.0, bot)], bar))
                .draw_err()?;
            for y in [top, bot] {
                root.draw(&PathElement::new(vec![(c.0 - cap, y), (c.0 + cap, y)], bar))
                    .draw_err()?;
            }
        }
        draw_marker(root, *c, shape, st.marker(), color.to_rgba())?;
    }
    Ok(())
}

impl Draw for SweepPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, st: &Style) -> Result<()> {
        let (series, curves, skipped) = self.prepare()?;
        let mut fr = Frame::new(
            format!("{} vs {}", self.y.name, in_sentence(&self.x.name)),
            &self.dataset,
            self.x.label(),
            self.y.label(),
            st,
        );
        fr.note_skipped(skipped, "sweep points");
        let deco = add_series_extents(&mut fr, &series, &curves);
        self.add_reference_extents(&mut fr, &series);
        push_series_legend(&mut fr, st, &series, deco);
        let n_series = series.len();
        self.push_curve_legend_and_note(&mut fr, st, &curves, deco);
        draw_frame(root, st, fr, |chart, root| {
            let (x0, x1) = chart.plotting_area().as_coord_spec().x_spec().bounds();
            for r in &self.references {
                chart
                    .draw_series(LineSeries::new(
                        vec![(x0, r.value), (x1, r.value)],
                        ShapeStyle::from(palette::GREY).stroke_width(st.thin()),
                    ))
                    .draw_err()?;
            }
            // Bands first (all series), so markers and bars stay on top.
            draw_bands(chart, st, &series)?;
            for (i, (_, pts)) in curves.iter().enumerate() {
                self.draw_curve(chart, root, st, (i, curves.len()), pts)?;
            }
            for (i, (_, pts)) in series.iter().enumerate() {
                draw_series_points(chart, root, st, (i, n_series), pts)?;
            }
            Ok(())
        })
    }
}
