//! Residual plots (ARL-MR-524 Figures 1–3) and the normal Q–Q plot of studentized
//! residuals.

use plotters::coord::Shift;
use plotters::prelude::*;
use statrs::distribution::{ContinuousCDF, Normal};

use crate::axis::format_sig;
use crate::config::{Figure, FigureConfig, Quantity};
use crate::error::{DrawResultExt, PlotError, Result};
use crate::frame::{
    Chart, Draw, Frame, LegendEntry, PointLabel, Shape, Style, dashed, draw_frame, draw_marker,
    finite_only, in_sentence, palette, render,
};

/// One observation's residual diagnostics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualPoint {
    /// Observation number shown in labels (as in the data table).
    pub obs: usize,
    /// Regressor value.
    pub x: f64,
    /// Raw residual eᵢ = yᵢ − ŷᵢ (in the response unit).
    pub residual: f64,
    /// Studentized residual (used by the Q–Q plot only; NaN if undefined, e.g. hᵢᵢ = 1).
    pub studentized: f64,
    /// Flagged by the caller (e.g. an outlier test); flagged points are labelled.
    pub flagged: bool,
}

/// Inputs of the residual figures.
///
/// * [`render_vs_x`](Self::render_vs_x): residuals against the regressor;
/// * [`render_vs_observation`](Self::render_vs_observation): residuals against the
///   observation number (the report's Figures 1–3);
/// * [`render_qq`](Self::render_qq): normal Q–Q plot of the studentized residuals.
///
/// The residual plots draw a zero line and dashed lines at ±2σ and ±3σ, with σ =
/// `sigma` (normally the residual standard error s = √(SSE/(n − p))). Points that are
/// `flagged` or lie outside ±2σ are labelled with their observation numbers. Points
/// with a non-finite coordinate are skipped and counted in a note on the figure.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualPlot {
    /// Data-set name (shown in the subtitle).
    pub dataset: String,
    /// The regressor (x axis of [`render_vs_x`](Self::render_vs_x)).
    pub x: Quantity,
    /// The residual quantity, e.g. `Quantity::new("Residual", "bits")`.
    pub residual: Quantity,
    /// σ for the ±2σ, ±3σ lines; finite and positive.
    pub sigma: f64,
    /// One entry per observation.
    pub points: Vec<ResidualPoint>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Abscissa {
    X,
    Observation,
}

struct ResidualView<'a> {
    plot: &'a ResidualPlot,
    abscissa: Abscissa,
}

struct QqView<'a> {
    plot: &'a ResidualPlot,
}

impl ResidualPlot {
    /// Residuals against the regressor.
    ///
    /// # Errors
    /// [`PlotError::EmptySeries`], [`PlotError::NoFiniteData`],
    /// [`PlotError::InvalidParameter`] for σ not finite and positive,
    /// [`PlotError::NonPositiveOnLogAxis`] (a log y axis is always rejected, since
    /// −2σ < 0).
    pub fn render_vs_x(&self, cfg: &FigureConfig) -> Result<Figure> {
        render(
            &ResidualView {
                plot: self,
                abscissa: Abscissa::X,
            },
            cfg,
        )
    }

    /// Residuals against observation number (integer ticks).
    ///
    /// # Errors
    /// As [`render_vs_x`](Self::render_vs_x).
    pub fn render_vs_observation(&self, cfg: &FigureConfig) -> Result<Figure> {
        render(
            &ResidualView {
                plot: self,
                abscissa: Abscissa::Observation,
            },
            cfg,
        )
    }

    /// Normal Q–Q plot of the studentized residuals with the reference line y = x.
    ///
    /// The k-th smallest of the n finite studentized residuals r₍ₖ₎ is plotted against
    /// the standard normal quantile Φ⁻¹(pₖ) at Blom's plotting position
    ///
    /// pₖ = (k − 0.375) / (n + 0.25),  k = 1, …, n,
    ///
    /// (Φ⁻¹ from `statrs`). Points that are `flagged` or have |r| > 2 are labelled.
    ///
    /// # References
    /// G. Blom, *Statistical Estimates and Transformed Beta-Variables*, Wiley, 1958.
    ///
    /// # Errors
    /// [`PlotError::EmptySeries`], [`PlotError::NoFiniteData`] when no studentized
    /// residual is finite, [`PlotError::NonPositiveOnLogAxis`] for a log axis.
    pub fn render_qq(&self, cfg: &FigureConfig) -> Result<Figure> {
        render(&QqView { plot: self }, cfg)
    }
}

/// Blom plotting positions (k − 0.375)/(n + 0.25), k = 1..=n, mapped through the
/// standard normal quantile function.
pub fn blom_normal_quantiles(n: usize) -> Vec<f64> {
    let Ok(normal) = Normal::new(0.0, 1.0) else {
        return Vec::new();
    };
    (1..=n)
        .map(|k| normal.inverse_cdf((k as f64 - 0.375) / (n as f64 + 0.25)))
        .collect()
}

fn check_common(p: &ResidualPlot) -> Result<()> {
    if p.points.is_empty() {
        return Err(PlotError::EmptySeries {
            what: "residual points".into(),
        });
    }
    Ok(())
}

impl ResidualView<'_> {
    /// The point's position on the x axis: its regressor value or its observation
    /// number.
    fn abscissa(&self, q: &ResidualPoint) -> f64 {
        match self.abscissa {
            Abscissa::X => q.x,
            Abscissa::Observation => q.obs as f64,
        }
    }

    /// Checks σ and returns the points with a finite abscissa and residual, and the
    /// number skipped.
    fn finite_points(&self) -> Result<(Vec<ResidualPoint>, usize)> {
        let p = self.plot;
        check_common(p)?;
        if !(p.sigma.is_finite() && p.sigma > 0.0) {
            return Err(PlotError::InvalidParameter {
                name: "sigma".into(),
                value: p.sigma,
                reason: "must be finite and positive",
            });
        }
        let (points, skipped) = finite_only(&p.points, |q| {
            self.abscissa(q).is_finite() && q.residual.is_finite()
        });
        if points.is_empty() {
            return Err(PlotError::NoFiniteData {
                what: "residual points".into(),
                skipped,
            });
        }
        Ok((points, skipped))
    }

    /// The frame with title and x axis for the abscissa (integer ticks and ±0.6 room
    /// around the observation numbers).
    fn frame(&self, st: &Style, points: &[ResidualPoint], skipped: usize) -> Frame {
        let p = self.plot;
        let (what, x_label) = match self.abscissa {
            Abscissa::X => (
                format!("Residuals vs {}", in_sentence(&p.x.name)),
                p.x.label(),
            ),
            Abscissa::Observation => (
                "Residuals vs observation number".to_string(),
                "Observation number".to_string(),
            ),
        };
        let mut fr = Frame::new(what, &p.dataset, x_label, p.residual.label(), st);
        fr.x_integer = self.abscissa == Abscissa::Observation;
        if fr.x_integer {
            fr.x_pad = 0.0;
            fr.add_observation_span(points.iter().map(|q| q.obs));
        }
        fr.note_skipped(skipped, "observations");
        fr
    }

    /// Adds the residuals (with their stems against observation number) and the
    /// lines at 0, ±2σ and ±3σ to the frame's extents.
    fn add_extents(&self, fr: &mut Frame, points: &[ResidualPoint]) {
        let s = self.plot.sigma;
        for q in points {
            fr.add_point("residuals", self.abscissa(q), q.residual);
            if self.abscissa == Abscissa::Observation {
                fr.add_line(
                    "residual stems",
                    &[(self.abscissa(q), 0.0), (self.abscissa(q), q.residual)],
                );
            }
        }
        let (xlo, xhi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                (a.min(self.abscissa(q)), b.max(self.abscissa(q)))
            });
        for k in [-3.0, -2.0, 0.0, 2.0, 3.0] {
            fr.add_line("±kσ lines", &[(xlo, k * s), (xhi, k * s)]);
        }
    }

    /// Adds the legend rows and labels the points that are flagged or outside ±2σ.
    fn push_legend_and_labels(&self, fr: &mut Frame, st: &Style, points: &[ResidualPoint]) {
        let p = self.plot;
        let s = p.sigma;
        let unit = p.residual.unit_suffix();
        fr.legend.push(LegendEntry::marker(
            "Residual",
            Shape::Circle,
            palette::BLUE.to_rgba(),
        ));
        fr.legend.push(LegendEntry::line(
            format!("±2σ  (σ = {}{unit})", format_sig(s, 3)),
            palette::ORANGE.to_rgba(),
            st.line(),
            true,
        ));
        fr.legend.push(LegendEntry::line(
            "±3σ",
            palette::PURPLE.to_rgba(),
            st.line(),
            true,
        ));
        let flagged_any = points.iter().any(|q| q.flagged);
        if flagged_any {
            fr.legend.push(LegendEntry::marker(
                "Flagged (obs. no.)",
                Shape::Diamond,
                palette::VERMILLION.to_rgba(),
            ));
        }
        for q in points {
            if q.flagged || q.residual.abs() > 2.0 * s {
                fr.labels.push(PointLabel {
                    x: self.abscissa(q),
                    y: q.residual,
                    text: q.obs.to_string(),
                    color: palette::VERMILLION,
                });
            }
        }
    }

    /// Draws each residual's stem (against observation number) and marker.
    fn draw_points<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        root: &DrawingArea<DB, Shift>,
        st: &Style,
        points: &[ResidualPoint],
    ) -> Result<()> {
        let by_obs = self.abscissa == Abscissa::Observation;
        for q in points {
            let x = self.abscissa(q);
            if by_obs {
                chart
                    .draw_series(LineSeries::new(
                        vec![(x, 0.0), (x, q.residual)],
                        ShapeStyle::from(palette::BLUE).stroke_width(st.thin()),
                    ))
                    .draw_err()?;
            }
            let c = chart.backend_coord(&(x, q.residual));
            let (shape, color) = if q.flagged {
                (Shape::Diamond, palette::VERMILLION)
            } else {
                (Shape::Circle, palette::BLUE)
            };
            draw_marker(root, c, shape, st.marker(), color.to_rgba())?;
        }
        Ok(())
    }
}

/// Draws the dashed lines at ±2σ and ±3σ and the zero line across the x range.
fn draw_sigma_lines<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    st: &Style,
    s: f64,
) -> Result<()> {
    let (x0, x1) = chart.plotting_area().as_coord_spec().x_spec().bounds();
    for (k, color) in [(2.0, palette::ORANGE), (3.0, palette::PURPLE)] {
        for sign in [-1.0, 1.0] {
            let y = sign * k * s;
            dashed(
                chart,
                vec![(x0, y), (x1, y)],
                ShapeStyle::from(color).stroke_width(st.line()),
                st,
            )?;
        }
    }
    chart
        .draw_series(LineSeries::new(
            vec![(x0, 0.0), (x1, 0.0)],
            ShapeStyle::from(palette::GREY).stroke_width(st.thin()),
        ))
        .draw_err()?;
    Ok(())
}

impl Draw for ResidualView<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, st: &Style) -> Result<()> {
        let (points, skipped) = self.finite_points()?;
        let mut fr = self.frame(st, &points, skipped);
        self.add_extents(&mut fr, &points);
        self.push_legend_and_labels(&mut fr, st, &points);
        draw_frame(root, st, fr, |chart, root| {
            draw_sigma_lines(chart, st, self.plot.sigma)?;
            self.draw_points(chart, root, st, &points)
        })
    }
}

impl Draw for QqView<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, st: &Style) -> Result<()> {
        let p = self.plot;
        check_common(p)?;
        let (mut points, skipped) = finite_only(&p.points, |q| q.studentized.is_finite());
        if points.is_empty() {
            return Err(PlotError::NoFiniteData {
                what: "studentized residuals".into(),
                skipped,
            });
        }
        points.sort_by(|a, b| a.studentized.total_cmp(&b.studentized));
        let q = blom_normal_quantiles(points.len());
        let mut fr = Frame::new(
            "Normal Q\u{2013}Q plot of studentized residuals".to_string(),
            &p.dataset,
            "Standard normal quantile (Blom positions)".to_string(),
            "Studentized residual".to_string(),
            st,
        );
        fr.note_skipped(skipped, "studentized residuals");
        let lim = q
            .iter()
            .chain(points.iter().map(|r| &r.studentized))
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(2.5);
        for (qi, r) in q.iter().zip(&points) {
            fr.add_point("Q–Q points", *qi, r.studentized);
        }
        let line = vec![(-lim, -lim), (lim, lim)];
        fr.add_line("reference line", &line);
        fr.legend.push(LegendEntry::marker(
            format!("Studentized residuals (n = {})", points.len()),
            Shape::Circle,
            palette::BLUE.to_rgba(),
        ));
        fr.legend.push(LegendEntry::line(
            "Reference line y = x (standard normal)",
            palette::VERMILLION.to_rgba(),
            st.line(),
            false,
        ));
        for (qi, r) in q.iter().zip(&points) {
            if r.flagged || r.studentized.abs() > 2.0 {
                fr.labels.push(PointLabel {
                    x: *qi,
                    y: r.studentized,
                    text: r.obs.to_string(),
                    color: palette::VERMILLION,
                });
            }
        }
        draw_frame(root, st, fr, |chart, root| {
            chart
                .draw_series(LineSeries::new(
                    line.clone(),
                    ShapeStyle::from(palette::VERMILLION).stroke_width(st.line()),
                ))
                .draw_err()?;
            for (qi, r) in q.iter().zip(&points) {
                let c = chart.backend_coord(&(*qi, r.studentized));
                let (shape, color) = if r.flagged {
                    (Shape::Diamond, palette::VERMILLION)
                } else {
                    (Shape::Circle, palette::BLUE)
                };
                draw_marker(root, c, shape, st.marker(), color.to_rgba())?;
            }
            Ok(())
        })
    }
}
