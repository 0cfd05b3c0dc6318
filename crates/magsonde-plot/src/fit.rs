//! Line of best fit with confidence and prediction bands (ARL-MR-524 Figures 4–9).

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::axis::format_sig;
use crate::config::{Figure, FigureConfig, Quantity};
use crate::error::{DrawResultExt, PlotError, Result};
use crate::frame::{
    Chart, Draw, Frame, Glyph, LegendEntry, PointLabel, Shape, Style, dashed, draw_frame,
    draw_marker, finite_only, in_sentence, palette, render, require_finite, rgba,
};

/// The role of an observation in a fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PointStatus {
    /// Used in the fit, nothing special.
    #[default]
    Fitted,
    /// Used in the fit but flagged (e.g. large studentized residual); drawn as an
    /// orange diamond and labelled with its observation number.
    Flagged,
    /// Removed from the fit (an outlier); drawn as a red cross and labelled with its
    /// observation number.
    Removed,
}

/// One observation: its number (as in the data table, usually 1-based), x, y and role.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObsPoint {
    /// Observation number shown in labels.
    pub obs: usize,
    /// Regressor value.
    pub x: f64,
    /// Response value.
    pub y: f64,
    /// Role in the fit.
    pub status: PointStatus,
}

/// Band values at one grid point `x` (computed by the caller, e.g. from the fitted
/// model's covariance): the confidence band of the mean response and the prediction
/// band for a new observation.
///
/// For a straight line ŷ(x) = b₀ + b₁x fitted to n points with residual standard
/// error s, the usual bands at level 1 − α are
/// ŷ(x) ± t₁₋α/₂,ₙ₋₂ · s · √(1/n + (x − x̄)²/Sxx) (mean) and
/// ŷ(x) ± t₁₋α/₂,ₙ₋₂ · s · √(1 + 1/n + (x − x̄)²/Sxx) (prediction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandPoint {
    /// Grid position.
    pub x: f64,
    /// Lower edge of the confidence band of the mean.
    pub mean_lower: f64,
    /// Upper edge of the confidence band of the mean.
    pub mean_upper: f64,
    /// Lower edge of the prediction band.
    pub prediction_lower: f64,
    /// Upper edge of the prediction band.
    pub prediction_upper: f64,
}

/// Inputs of the line-of-best-fit figure.
///
/// Draws the observations (fitted, flagged and removed points distinctly, flagged and
/// removed ones labelled with their observation numbers), the fitted line
/// y = `slope`·x + `intercept` with its equation and R² in the legend, and the
/// confidence band of the mean and the prediction band at `level` when `bands` is not
/// empty. Points or band rows with a non-finite value are skipped (a note on the
/// figure says how many).
#[derive(Debug, Clone, PartialEq)]
pub struct FitPlot {
    /// Data-set name, shown in the title (e.g. `"Data Set 2"`).
    pub dataset: String,
    /// The regressor (x axis).
    pub x: Quantity,
    /// The response (y axis).
    pub y: Quantity,
    /// All observations, including removed ones.
    pub points: Vec<ObsPoint>,
    /// Fitted intercept b₀.
    pub intercept: f64,
    /// Fitted slope b₁.
    pub slope: f64,
    /// Coefficient of determination of the fit.
    pub r_squared: f64,
    /// Confidence level of the bands, in (0, 1), e.g. 0.95.
    pub level: f64,
    /// Band values on a grid of x (any order); empty for no bands.
    pub bands: Vec<BandPoint>,
}

impl FitPlot {
    /// Renders the figure.
    ///
    /// # Errors
    /// [`PlotError::EmptySeries`] without points, [`PlotError::NoFiniteData`] when no
    /// point is finite, [`PlotError::InvalidParameter`] for a non-finite slope,
    /// intercept or R² or a level outside (0, 1), [`PlotError::NonPositiveOnLogAxis`].
    pub fn render(&self, cfg: &FigureConfig) -> Result<Figure> {
        render(self, cfg)
    }
}

/// "y = 9.760 x + 88.77" with a typographic minus.
pub(crate) fn equation(slope: f64, intercept: f64) -> String {
    let sign = if intercept < 0.0 { '\u{2212}' } else { '+' };
    format!(
        "y = {} x {} {}",
        format_sig(slope, 4),
        sign,
        format_sig(intercept.abs(), 4)
    )
}

/// "95" or "99.9".
pub(crate) fn percent(level: f64) -> String {
    let p = level * 100.0;
    if (p - p.round()).abs() < 1e-9 {
        format!("{:.0}", p)
    } else {
        format!("{:.1}", p)
    }
}

/// The finite observations and band rows, and how many of each were skipped.
struct FiniteData {
    points: Vec<ObsPoint>,
    skipped: usize,
    /// Sorted by x.
    bands: Vec<BandPoint>,
    skipped_bands: usize,
}

/// The four band edges as polylines sorted by x.
struct BandEdges {
    mean_lo: Vec<(f64, f64)>,
    mean_hi: Vec<(f64, f64)>,
    pred_lo: Vec<(f64, f64)>,
    pred_hi: Vec<(f64, f64)>,
}

impl BandEdges {
    /// Splits the band rows into the four edges.
    fn new(bands: &[BandPoint]) -> Self {
        Self {
            mean_lo: bands.iter().map(|b| (b.x, b.mean_lower)).collect(),
            mean_hi: bands.iter().map(|b| (b.x, b.mean_upper)).collect(),
            pred_lo: bands.iter().map(|b| (b.x, b.prediction_lower)).collect(),
            pred_hi: bands.iter().map(|b| (b.x, b.prediction_upper)).collect(),
        }
    }

    /// Adds the edges to the frame's extents and occupancy.
    fn add_to(&self, fr: &mut Frame) {
        fr.add_line("confidence band", &self.mean_lo);
        fr.add_line("confidence band", &self.mean_hi);
        fr.add_line("prediction band", &self.pred_lo);
        fr.add_line("prediction band", &self.pred_hi);
    }

    /// Draws the prediction band, the confidence band over it and the prediction
    /// band's dashed edges.
    fn draw<DB: DrawingBackend>(&self, chart: &mut Chart<'_, DB>, st: &Style) -> Result<()> {
        let poly = |lo: &[(f64, f64)], hi: &[(f64, f64)]| -> Vec<(f64, f64)> {
            lo.iter().copied().chain(hi.iter().rev().copied()).collect()
        };
        chart
            .draw_series(std::iter::once(Polygon::new(
                poly(&self.pred_lo, &self.pred_hi),
                rgba(palette::BLUE, 0.10).filled(),
            )))
            .draw_err()?;
        chart
            .draw_series(std::iter::once(Polygon::new(
                poly(&self.mean_lo, &self.mean_hi),
                rgba(palette::BLUE, 0.22).filled(),
            )))
            .draw_err()?;
        let edge = ShapeStyle::from(rgba(palette::BLUE, 0.8)).stroke_width(st.thin());
        dashed(chart, self.pred_lo.clone(), edge, st)?;
        dashed(chart, self.pred_hi.clone(), edge, st)?;
        Ok(())
    }
}

/// The smallest and largest of `xs` (∞, −∞ when empty).
fn x_range(xs: impl Iterator<Item = f64>) -> (f64, f64) {
    xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    })
}

impl FitPlot {
    /// Checks that there are points, that slope, intercept and R² are finite and that
    /// the level is in (0, 1).
    fn validate(&self) -> Result<()> {
        if self.points.is_empty() {
            return Err(PlotError::EmptySeries {
                what: "fit points".into(),
            });
        }
        require_finite("slope", self.slope)?;
        require_finite("intercept", self.intercept)?;
        require_finite("r_squared", self.r_squared)?;
        if !(self.level > 0.0 && self.level < 1.0) {
            return Err(PlotError::InvalidParameter {
                name: "level".into(),
                value: self.level,
                reason: "must be in (0, 1)",
            });
        }
        Ok(())
    }

    /// The finite points and the finite band rows sorted by x, each with the number
    /// skipped.
    fn finite_data(&self) -> Result<FiniteData> {
        let (points, skipped) = finite_only(&self.points, |p| p.x.is_finite() && p.y.is_finite());
        if points.is_empty() {
            return Err(PlotError::NoFiniteData {
                what: "fit points".into(),
                skipped,
            });
        }
        let (mut bands, skipped_bands) = finite_only(&self.bands, |b| {
            [
                b.x,
                b.mean_lower,
                b.mean_upper,
                b.prediction_lower,
                b.prediction_upper,
            ]
            .iter()
            .all(|v| v.is_finite())
        });
        bands.sort_by(|a, b| a.x.total_cmp(&b.x));
        Ok(FiniteData {
            points,
            skipped,
            bands,
            skipped_bands,
        })
    }

    /// The fitted line sampled at 101 points (log-spaced on a log x axis) across the
    /// fitted points and the band grid (all points when none is fitted):
    /// y = b₀ + b₁x.
    fn fit_line(&self, st: &Style, points: &[ObsPoint], bands: &[BandPoint]) -> Vec<(f64, f64)> {
        let xs = points
            .iter()
            .filter(|p| p.status != PointStatus::Removed)
            .map(|p| p.x)
            .chain(bands.iter().map(|b| b.x));
        let (xmin, xmax) = x_range(xs);
        let (xmin, xmax) = if xmin <= xmax {
            (xmin, xmax)
        } else {
            x_range(points.iter().map(|p| p.x))
        };
        (0..=100)
            .map(|i| {
                let t = f64::from(i) / 100.0;
                let x = if st.log_x && xmin > 0.0 {
                    (xmin.ln() + t * (xmax.ln() - xmin.ln())).exp()
                } else {
                    xmin + t * (xmax - xmin)
                };
                (x, self.intercept + self.slope * x)
            })
            .collect()
    }

    /// Adds the legend rows: observations (and flagged or removed ones when there
    /// are any), the fit with its equation and R², and the bands when drawn.
    fn push_legend(&self, fr: &mut Frame, st: &Style, points: &[ObsPoint], bands: &[BandPoint]) {
        let n_fit = points
            .iter()
            .filter(|p| p.status != PointStatus::Removed)
            .count();
        let n_flag = points
            .iter()
            .filter(|p| p.status == PointStatus::Flagged)
            .count();
        let n_removed = points.len() - n_fit;
        let lvl = percent(self.level);
        fr.legend.push(LegendEntry::marker(
            format!("Observations in the fit (n = {n_fit})"),
            Shape::Circle,
            palette::INK.to_rgba(),
        ));
        if n_flag > 0 {
            fr.legend.push(LegendEntry::marker(
                "Flagged, kept in the fit (obs. no.)",
                Shape::Diamond,
                palette::ORANGE.to_rgba(),
            ));
        }
        if n_removed > 0 {
            fr.legend.push(LegendEntry::marker(
                "Removed from the fit (obs. no.)",
                Shape::Cross,
                palette::VERMILLION.to_rgba(),
            ));
        }
        fr.legend.push(LegendEntry::line(
            format!(
                "Fit: {},  R\u{b2} = {}",
                equation(self.slope, self.intercept),
                format_sig(self.r_squared, 4)
            ),
            palette::BLUE.to_rgba(),
            st.line(),
            false,
        ));
        if !bands.is_empty() {
            fr.legend.push(LegendEntry::new(
                format!("{lvl}% confidence band of the mean"),
                vec![Glyph::Band {
                    color: rgba(palette::BLUE, 0.30),
                }],
            ));
            fr.legend.push(LegendEntry::new(
                format!("{lvl}% prediction band"),
                vec![
                    Glyph::Band {
                        color: rgba(palette::BLUE, 0.10),
                    },
                    Glyph::Line {
                        color: rgba(palette::BLUE, 0.8),
                        width: st.thin(),
                        dashed: true,
                    },
                ],
            ));
        }
    }
}

/// Labels flagged and removed points with their observation numbers.
fn push_labels(fr: &mut Frame, points: &[ObsPoint]) {
    for p in points {
        let color = match p.status {
            PointStatus::Fitted => continue,
            PointStatus::Flagged => RGBColor(170, 110, 0),
            PointStatus::Removed => palette::VERMILLION,
        };
        fr.labels.push(PointLabel {
            x: p.x,
            y: p.y,
            text: p.obs.to_string(),
            color,
        });
    }
}

/// Draws each observation's marker by its role.
fn draw_points<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    root: &DrawingArea<DB, Shift>,
    st: &Style,
    points: &[ObsPoint],
) -> Result<()> {
    for p in points {
        let c = chart.backend_coord(&(p.x, p.y));
        let (shape, color) = match p.status {
            PointStatus::Fitted => (Shape::Circle, palette::INK),
            PointStatus::Flagged => (Shape::Diamond, palette::ORANGE),
            PointStatus::Removed => (Shape::Cross, palette::VERMILLION),
        };
        draw_marker(root, c, shape, st.marker(), color.to_rgba())?;
    }
    Ok(())
}

impl Draw for FitPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, st: &Style) -> Result<()> {
        self.validate()?;
        let FiniteData {
            points,
            skipped,
            bands,
            skipped_bands,
        } = self.finite_data()?;

        let what = format!(
            "{} vs {}: line of best fit",
            self.y.name,
            in_sentence(&self.x.name)
        );
        let mut fr = Frame::new(what, &self.dataset, self.x.label(), self.y.label(), st);
        fr.note_skipped(skipped, "observations");
        fr.note_skipped(skipped_bands, "band rows");

        for p in &points {
            fr.add_point("observations", p.x, p.y);
        }
        // The line spans the fitted points and the band grid.
        let line = self.fit_line(st, &points, &bands);
        fr.add_line("fitted line", &line);
        let edges = BandEdges::new(&bands);
        edges.add_to(&mut fr);
        self.push_legend(&mut fr, st, &points, &bands);
        push_labels(&mut fr, &points);

        draw_frame(root, st, fr, |chart, root| {
            if !bands.is_empty() {
                edges.draw(chart, st)?;
            }
            chart
                .draw_series(LineSeries::new(
                    line.clone(),
                    ShapeStyle::from(palette::BLUE).stroke_width(st.line()),
                ))
                .draw_err()?;
            draw_points(chart, root, st, &points)
        })
    }
}
