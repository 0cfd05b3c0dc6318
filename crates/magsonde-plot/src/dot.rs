//! Dot plots: values of named, unordered categories (designs, data sets) on a
//! categorical axis, with error bars, several series side by side.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::config::{Figure, FigureConfig, Quantity};
use crate::error::{DrawResultExt, PlotError, Result};
use crate::frame::{
    Draw, Frame, Glyph, LegendEntry, Shape, Style, draw_frame, draw_marker, in_sentence, palette,
    render,
};

/// One value of one series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DotPoint {
    /// Index into [`DotPlot::categories`].
    pub category: usize,
    /// The value (x axis).
    pub value: f64,
    /// Half-length of the error bar, drawn as value ± `error`; must be ≥ 0, and 0
    /// draws no bar. The caller says what it is in the series label.
    pub error: f64,
}

/// One series of a dot plot (e.g. the predicted values, or the Monte Carlo ones).
#[derive(Debug, Clone, PartialEq)]
pub struct DotSeries {
    /// Legend label.
    pub label: String,
    /// Values; a category may have none.
    pub points: Vec<DotPoint>,
}

/// Inputs of the dot plot (Cleveland): one row per category, named on the
/// vertical axis, the first at the top; the values on the horizontal axis.
///
/// For categories without an order (a set of candidate designs, say) a dot
/// plot is the honest form: a line across them would suggest a trend that the
/// order of the rows does not have. Series k of m is drawn shifted vertically
/// by (k − (m − 1)/2)·8 px, so that overlapping values stay apart. Points with
/// a non-finite value or error are skipped (noted on the figure).
#[derive(Debug, Clone, PartialEq)]
pub struct DotPlot {
    /// Data-set or scenario name (shown in the subtitle).
    pub dataset: String,
    /// The quantity on the horizontal axis.
    pub quantity: Quantity,
    /// What the rows are, e.g. `"Design"` (the vertical axis title).
    pub category_name: String,
    /// The row names, top to bottom.
    pub categories: Vec<String>,
    /// The series, drawn in order.
    pub series: Vec<DotSeries>,
}

impl DotPlot {
    /// Renders the figure.
    ///
    /// # Errors
    /// [`PlotError::EmptySeries`] without categories, without series or for a
    /// series without points, [`PlotError::NoFiniteData`] when no point is finite,
    /// [`PlotError::InvalidParameter`] for a category index out of range or a
    /// negative error, [`PlotError::NonPositiveOnLogAxis`].
    pub fn render(&self, cfg: &FigureConfig) -> Result<Figure> {
        render(self, cfg)
    }

    /// The finite points of each series, and how many were skipped.
    fn prepare(&self) -> Result<(Vec<Vec<DotPoint>>, usize)> {
        if self.categories.is_empty() {
            return Err(PlotError::EmptySeries {
                what: "dot-plot categories".into(),
            });
        }
        if self.series.is_empty() {
            return Err(PlotError::EmptySeries {
                what: "dot-plot series".into(),
            });
        }
        let mut skipped = 0;
        let mut out = Vec::new();
        for s in &self.series {
            if s.points.is_empty() {
                return Err(PlotError::EmptySeries {
                    what: format!("series `{}`", s.label),
                });
            }
            let mut pts = Vec::new();
            for p in &s.points {
                if p.category >= self.categories.len() {
                    return Err(PlotError::InvalidParameter {
                        name: format!("category of a point of `{}`", s.label),
                        value: p.category as f64,
                        reason: "must index the categories",
                    });
                }
                if !(p.value.is_finite() && p.error.is_finite()) {
                    skipped += 1;
                    continue;
                }
                if p.error < 0.0 {
                    return Err(PlotError::InvalidParameter {
                        name: format!("error of `{}`", s.label),
                        value: p.error,
                        reason: "must be >= 0",
                    });
                }
                pts.push(*p);
            }
            out.push(pts);
        }
        if out.iter().all(Vec::is_empty) {
            return Err(PlotError::NoFiniteData {
                what: "dot-plot points".into(),
                skipped,
            });
        }
        Ok((out, skipped))
    }

    /// The y position of a category: the first at the top.
    fn row(&self, category: usize) -> f64 {
        (self.categories.len() - 1 - category) as f64
    }
}

impl Draw for DotPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, st: &Style) -> Result<()> {
        let (series, skipped) = self.prepare()?;
        let mut fr = Frame::new(
            format!(
                "{} by {}",
                self.quantity.name,
                in_sentence(&self.category_name)
            ),
            &self.dataset,
            self.quantity.label(),
            self.category_name.clone(),
            st,
        );
        fr.y_categories = Some(self.categories.iter().rev().cloned().collect());
        fr.note_skipped(skipped, "values");
        let mut any_err = false;
        for (s, pts) in self.series.iter().zip(&series) {
            let what = format!("series `{}`", s.label);
            for p in pts {
                let y = self.row(p.category);
                fr.add_point(&what, p.value, y);
                if p.error > 0.0 {
                    any_err = true;
                    fr.add_line(&what, &[(p.value - p.error, y), (p.value + p.error, y)]);
                }
            }
        }
        for (i, s) in self.series.iter().enumerate() {
            let color = palette::SERIES[i % palette::SERIES.len()].to_rgba();
            let mut glyphs = vec![Glyph::Marker {
                shape: Shape::SERIES[i % Shape::SERIES.len()],
                color,
            }];
            if any_err {
                glyphs.insert(0, Glyph::ErrorBar { color });
            }
            fr.legend.push(LegendEntry::new(s.label.clone(), glyphs));
        }
        let m = series.len();
        draw_frame(root, st, fr, |chart, root| {
            for (i, pts) in series.iter().enumerate() {
                let color = palette::SERIES[i % palette::SERIES.len()];
                let shape = Shape::SERIES[i % Shape::SERIES.len()];
                let dy = ((i as f64 - (m as f64 - 1.0) / 2.0) * 8.0 * st.s).round() as i32;
                let bar = ShapeStyle::from(color).stroke_width(st.thin());
                let cap = st.px(5.0);
                for p in pts {
                    let y = self.row(p.category);
                    let c = chart.backend_coord(&(p.value, y));
                    let c = (c.0, c.1 + dy);
                    if p.error > 0.0 {
                        let left = chart.backend_coord(&(p.value - p.error, y)).0;
                        let right = chart.backend_coord(&(p.value + p.error, y)).0;
                        root.draw(&PathElement::new(vec![(left, c.1), (right, c.1)], bar))
                            .draw_err()?;
                        for x in [left, right] {
                            root.draw(&PathElement::new(vec![(x, c.1 - cap), (x, c.1 + cap)], bar))
                                .draw_err()?;
                        }
                    }
                    draw_marker(root, c, shape, st.marker(), color.to_rgba())?;
                }
            }
            Ok(())
        })
    }
}
