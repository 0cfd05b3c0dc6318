//! Influence diagnostics: Cook's distance stem plot and studentized residuals
//! against leverage.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::axis::format_sig;
use crate::config::{Figure, FigureConfig};
use crate::error::{DrawResultExt, PlotError, Result};
use crate::frame::{
    Chart, Draw, Frame, LegendEntry, PointLabel, Shape, Style, dashed, draw_frame, draw_marker,
    finite_only, palette, render,
};

/// Influence measures of one observation of a least-squares fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InfluencePoint {
    /// Observation number shown in labels.
    pub obs: usize,
    /// Leverage hᵢᵢ (diagonal of the hat matrix), in [0, 1].
    pub leverage: f64,
    /// Studentized residual rᵢ.
    pub studentized: f64,
    /// Cook's distance Dᵢ = rᵢ² hᵢᵢ / (p (1 − hᵢᵢ)) (internally studentized rᵢ).
    pub cooks_distance: f64,
}

/// Inputs of the influence figures.
///
/// With n = `points.len()` observations in the fit and p = `n_params` fitted
/// parameters the figures draw the conventional screening thresholds:
///
/// * [`render_cooks`](Self::render_cooks): stems of Dᵢ against observation number
///   and the line D = 4/n; observations with Dᵢ > 4/n are labelled;
/// * [`render_leverage`](Self::render_leverage): rᵢ against hᵢᵢ, the lines r = ±2 and
///   h = 2p/n; observations beyond either are labelled.
///
/// Rows with a non-finite value needed by a figure are skipped (noted on the figure);
/// n still counts them, since they were observations of the fit.
///
/// # References
/// D. A. Belsley, E. Kuh, R. E. Welsch, *Regression Diagnostics*, Wiley, 1980
/// (2p/n leverage cut-off); K. A. Bollen, R. W. Jackman, "Regression diagnostics",
/// in *Modern Methods of Data Analysis*, Sage, 1990 (the 4/n Cook's distance cut-off).
#[derive(Debug, Clone, PartialEq)]
pub struct InfluencePlot {
    /// Data-set name (shown in the subtitle).
    pub dataset: String,
    /// Number of fitted parameters p (2 for a straight line); 1 ≤ p < n.
    pub n_params: usize,
    /// One entry per observation in the fit.
    pub points: Vec<InfluencePoint>,
}

struct CooksView<'a>(&'a InfluencePlot);
struct LeverageView<'a>(&'a InfluencePlot);

impl InfluencePlot {
    /// Cook's distance stem plot with the 4/n threshold.
    ///
    /// # Errors
    /// [`PlotError::EmptySeries`], [`PlotError::NoFiniteData`],
    /// [`PlotError::InvalidParameter`] unless 1 ≤ p < n,
    /// [`PlotError::NonPositiveOnLogAxis`] (on a log y axis the stems start at the
    /// bottom of the axis; a Dᵢ of 0 is an error).
    pub fn render_cooks(&self, cfg: &FigureConfig) -> Result<Figure> {
        render(&CooksView(self), cfg)
    }

    /// Studentized residuals against leverage with the 2p/n and ±2 lines.
    ///
    /// # Errors
    /// As [`render_cooks`](Self::render_cooks); a log y axis is always rejected.
    pub fn render_leverage(&self, cfg: &FigureConfig) -> Result<Figure> {
        render(&LeverageView(self), cfg)
    }

    fn check(&self) -> Result<(usize, usize)> {
        let n = self.points.len();
        if n == 0 {
            return Err(PlotError::EmptySeries {
                what: "influence points".into(),
            });
        }
        if self.n_params == 0 || self.n_params >= n {
            return Err(PlotError::InvalidParameter {
                name: "n_params".into(),
                value: self.n_params as f64,
                reason: "must satisfy 1 <= p < n (number of points)",
            });
        }
        Ok((n, self.n_params))
    }
}

/// Adds the Cook's distances, their stems and the 4/n line (across the observation
/// numbers, with ±0.6 room) to the frame's extents.
fn add_cooks_extents(fr: &mut Frame, st: &Style, points: &[InfluencePoint], thr: f64) {
    let (lo, hi) = fr.add_observation_span(points.iter().map(|q| q.obs));
    if !st.log_y {
        fr.y.add("stem base", 0.0);
    }
    for q in points {
        fr.add_point("Cook's distances", q.obs as f64, q.cooks_distance);
        fr.add_line(
            "stems",
            &[
                (q.obs as f64, q.cooks_distance * 0.02),
                (q.obs as f64, q.cooks_distance),
            ],
        );
    }
    fr.add_line("threshold", &[(lo, thr), (hi, thr)]);
}

/// Draws each Cook's distance as a stem from the axis base with a marker, red above
/// the threshold `thr`.
fn draw_cooks_stems<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    root: &DrawingArea<DB, Shift>,
    st: &Style,
    points: &[InfluencePoint],
    thr: f64,
) -> Result<()> {
    let base = chart.plotting_area().as_coord_spec().y_spec().baseline();
    for q in points {
        let x = q.obs as f64;
        let color = if q.cooks_distance > thr {
            palette::VERMILLION
        } else {
            palette::BLUE
        };
        chart
            .draw_series(LineSeries::new(
                vec![(x, base), (x, q.cooks_distance)],
                ShapeStyle::from(color).stroke_width(st.line()),
            ))
            .draw_err()?;
        let c = chart.backend_coord(&(x, q.cooks_distance));
        draw_marker(root, c, Shape::Circle, st.marker(), color.to_rgba())?;
    }
    Ok(())
}

impl Draw for CooksView<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, st: &Style) -> Result<()> {
        let (n, _) = self.0.check()?;
        let (points, skipped) = finite_only(&self.0.points, |q| q.cooks_distance.is_finite());
        if points.is_empty() {
            return Err(PlotError::NoFiniteData {
                what: "Cook's distances".into(),
                skipped,
            });
        }
        let thr = 4.0 / n as f64;
        let mut fr = Frame::new(
            "Cook's distance by observation".to_string(),
            &self.0.dataset,
            "Observation number".to_string(),
            "Cook's distance D".to_string(),
            st,
        );
        fr.x_integer = true;
        fr.x_pad = 0.0;
        fr.note_skipped(skipped, "observations");
        add_cooks_extents(&mut fr, st, &points, thr);
        fr.legend.push(LegendEntry::marker(
            "Cook's distance",
            Shape::Circle,
            palette::BLUE.to_rgba(),
        ));
        fr.legend.push(LegendEntry::line(
            format!("4/n = {}  (n = {n})", format_sig(thr, 3)),
            palette::VERMILLION.to_rgba(),
            st.line(),
            true,
        ));
        for q in &points {
            if q.cooks_distance > thr {
                fr.labels.push(PointLabel {
                    x: q.obs as f64,
                    y: q.cooks_distance,
                    text: q.obs.to_string(),
                    color: palette::VERMILLION,
                });
            }
        }
        draw_frame(root, st, fr, |chart, root| {
            let (x0, x1) = chart.plotting_area().as_coord_spec().x_spec().bounds();
            draw_cooks_stems(chart, root, st, &points, thr)?;
            dashed(
                chart,
                vec![(x0, thr), (x1, thr)],
                ShapeStyle::from(palette::VERMILLION).stroke_width(st.line()),
                st,
            )
        })
    }
}

/// Adds the points and the lines r = ±2, h = 2p/n (`h_thr`) and r = 0 to the frame's
/// extents.
fn add_leverage_extents(fr: &mut Frame, points: &[InfluencePoint], h_thr: f64) {
    for q in points {
        fr.add_point("leverage points", q.leverage, q.studentized);
    }
    let (xlo, xhi) = points.iter().fold((h_thr, h_thr), |(a, b), q| {
        (a.min(q.leverage), b.max(q.leverage))
    });
    let (ylo, yhi) = points.iter().fold((-2.0f64, 2.0f64), |(a, b), q| {
        (a.min(q.studentized), b.max(q.studentized))
    });
    fr.add_line("±2 lines", &[(xlo, 2.0), (xhi, 2.0)]);
    fr.add_line("±2 lines", &[(xlo, -2.0), (xhi, -2.0)]);
    fr.add_line("2p/n line", &[(h_thr, ylo), (h_thr, yhi)]);
    fr.add_line("zero line", &[(xlo, 0.0), (xhi, 0.0)]);
}

/// Draws the zero line, the dashed lines r = ±2 and the dashed line h = 2p/n
/// (`h_thr`) across the plot.
fn draw_leverage_lines<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    st: &Style,
    h_thr: f64,
) -> Result<()> {
    let (x0, x1) = chart.plotting_area().as_coord_spec().x_spec().bounds();
    let (y0, y1) = chart.plotting_area().as_coord_spec().y_spec().bounds();
    chart
        .draw_series(LineSeries::new(
            vec![(x0, 0.0), (x1, 0.0)],
            ShapeStyle::from(palette::GREY).stroke_width(st.thin()),
        ))
        .draw_err()?;
    for y in [-2.0, 2.0] {
        dashed(
            chart,
            vec![(x0, y), (x1, y)],
            ShapeStyle::from(palette::ORANGE).stroke_width(st.line()),
            st,
        )?;
    }
    dashed(
        chart,
        vec![(h_thr, y0), (h_thr, y1)],
        ShapeStyle::from(palette::VERMILLION).stroke_width(st.line()),
        st,
    )
}

impl Draw for LeverageView<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, st: &Style) -> Result<()> {
        let (n, p) = self.0.check()?;
        let (points, skipped) = finite_only(&self.0.points, |q| {
            q.leverage.is_finite() && q.studentized.is_finite()
        });
        if points.is_empty() {
            return Err(PlotError::NoFiniteData {
                what: "leverage / studentized residual pairs".into(),
                skipped,
            });
        }
        let h_thr = 2.0 * p as f64 / n as f64;
        let mut fr = Frame::new(
            "Studentized residuals vs leverage".to_string(),
            &self.0.dataset,
            "Leverage h".to_string(),
            "Studentized residual".to_string(),
            st,
        );
        fr.note_skipped(skipped, "observations");
        add_leverage_extents(&mut fr, &points, h_thr);
        fr.legend.push(LegendEntry::marker(
            "Observation",
            Shape::Circle,
            palette::BLUE.to_rgba(),
        ));
        fr.legend.push(LegendEntry::line(
            "Studentized residual = ±2",
            palette::ORANGE.to_rgba(),
            st.line(),
            true,
        ));
        fr.legend.push(LegendEntry::line(
            format!("2p/n = {}  (p = {p}, n = {n})", format_sig(h_thr, 3)),
            palette::VERMILLION.to_rgba(),
            st.line(),
            true,
        ));
        let flagged = |q: &InfluencePoint| q.leverage > h_thr || q.studentized.abs() > 2.0;
        for q in &points {
            if flagged(q) {
                fr.labels.push(PointLabel {
                    x: q.leverage,
                    y: q.studentized,
                    text: q.obs.to_string(),
                    color: palette::VERMILLION,
                });
            }
        }
        draw_frame(root, st, fr, |chart, root| {
            draw_leverage_lines(chart, st, h_thr)?;
            for q in &points {
                let c = chart.backend_coord(&(q.leverage, q.studentized));
                let color = if flagged(q) {
                    palette::VERMILLION
                } else {
                    palette::BLUE
                };
                draw_marker(root, c, Shape::Circle, st.marker(), color.to_rgba())?;
            }
            Ok(())
        })
    }
}
