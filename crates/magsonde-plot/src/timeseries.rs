//! A record's time series: ideal, filtered, noisy and quantized output with the
//! reductions (max, min, mean) and a fitted sine.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::axis::minus;
use crate::config::{Figure, FigureConfig, Quantity};
use crate::error::{DrawResultExt, PlotError, Result};
use crate::frame::{
    Chart, Draw, Frame, Glyph, LegendEntry, Shape, Style, dashed, draw_frame, draw_marker, palette,
    render, rgba,
};

/// The reductions of a record, drawn as horizontal lines.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reductions {
    /// Largest output over the record.
    pub max: Option<f64>,
    /// Smallest output over the record.
    pub min: Option<f64>,
    /// Mean output over the record (the report's "average output").
    pub mean: Option<f64>,
}

/// Inputs of the time-series figure for one record (a few spin cycles).
///
/// All stage vectors that are present must have the length of `t`. The ideal output
/// is a thin dashed grey line, the filtered output solid blue, the noisy output thin
/// sky-blue, the quantized output an orange sample-and-hold step line (with markers
/// when there are at most 400 samples), the sine fit solid green. The reductions are
/// horizontal lines; with both max and min the legend also gives (max − min)/2, the
/// report's "peak-to-peak" amplitude. Samples with a non-finite time or value are
/// skipped (noted on the figure).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordPlot {
    /// Data-set / record name (shown in the subtitle).
    pub dataset: String,
    /// Time axis quantity, e.g. `Quantity::new("Time", "s")`.
    pub time: Quantity,
    /// Output quantity, e.g. `Quantity::new("Sensor output", "bits")`.
    pub output: Quantity,
    /// Sample times.
    pub t: Vec<f64>,
    /// Ideal (noise-free, unfiltered) output.
    pub ideal: Option<Vec<f64>>,
    /// Output after the bandwidth filter.
    pub filtered: Option<Vec<f64>>,
    /// Output after noise.
    pub noisy: Option<Vec<f64>>,
    /// Quantized (ADC) output.
    pub quantized: Option<Vec<f64>>,
    /// Fitted sine evaluated by the caller, as (t, y) points.
    pub sine_fit: Option<Vec<(f64, f64)>>,
    /// Max, min and mean lines.
    pub reductions: Reductions,
}

impl RecordPlot {
    /// Renders the figure.
    ///
    /// # Errors
    /// [`PlotError::EmptySeries`] when `t` is empty or no stage is given,
    /// [`PlotError::LengthMismatch`], [`PlotError::NoFiniteData`],
    /// [`PlotError::InvalidParameter`] for a non-finite reduction,
    /// [`PlotError::NonPositiveOnLogAxis`].
    pub fn render(&self, cfg: &FigureConfig) -> Result<Figure> {
        render(self, cfg)
    }
}

/// A stage, its legend label and its finite samples.
type Trace<'a> = (Stage, &'a str, Vec<(f64, f64)>);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    Ideal,
    Filtered,
    Noisy,
    Quantized,
}

/// The stages' and the sine fit's finite samples, and how many stage samples were
/// skipped.
struct FiniteTraces<'a> {
    traces: Vec<Trace<'a>>,
    sine: Vec<(f64, f64)>,
    skipped: usize,
}

/// A reduction line: its name, value and colour.
type ReductionLine = (&'static str, f64, RGBColor);

/// The colour, width and dashing of a stage's line.
fn stage_style(st: &Style, s: Stage) -> (RGBAColor, u32, bool) {
    match s {
        Stage::Ideal => (palette::GREY.to_rgba(), st.thin(), true),
        Stage::Filtered => (palette::BLUE.to_rgba(), st.line(), false),
        Stage::Noisy => (rgba(palette::SKY, 0.9), st.thin(), false),
        Stage::Quantized => (palette::ORANGE.to_rgba(), st.thin(), false),
    }
}

impl RecordPlot {
    /// The stages present with their labels, after checking that there is something
    /// to draw, that every stage has the length of `t` and that the reductions are
    /// finite.
    fn stages(&self) -> Result<Vec<(Stage, &'static str, &Vec<f64>)>> {
        if self.t.is_empty() {
            return Err(PlotError::EmptySeries {
                what: "time vector t".into(),
            });
        }
        let stages: Vec<(Stage, &str, &Vec<f64>)> = [
            (Stage::Ideal, "Ideal output", &self.ideal),
            (Stage::Filtered, "Filtered output", &self.filtered),
            (Stage::Noisy, "Noisy output", &self.noisy),
            (Stage::Quantized, "Quantized output", &self.quantized),
        ]
        .into_iter()
        .filter_map(|(s, l, v)| v.as_ref().map(|v| (s, l, v)))
        .collect();
        if stages.is_empty() && self.sine_fit.is_none() {
            return Err(PlotError::EmptySeries {
                what: "record stages (ideal, filtered, noisy, quantized)".into(),
            });
        }
        for (_, label, v) in &stages {
            if v.len() != self.t.len() {
                return Err(PlotError::LengthMismatch {
                    what: (*label).to_string(),
                    got: v.len(),
                    expected: self.t.len(),
                });
            }
        }
        let r = self.reductions;
        for (name, v) in [("max", r.max), ("min", r.min), ("mean", r.mean)] {
            if let Some(v) = v {
                crate::frame::require_finite(name, v)?;
            }
        }
        Ok(stages)
    }

    /// Each stage's finite (t, y) samples, the finite sine-fit points and the number
    /// of stage samples skipped.
    fn finite_traces<'a>(
        &self,
        stages: &[(Stage, &'a str, &Vec<f64>)],
    ) -> Result<FiniteTraces<'a>> {
        let mut skipped = 0;
        let traces: Vec<Trace<'_>> = stages
            .iter()
            .map(|(s, l, v)| {
                let pts: Vec<(f64, f64)> = self
                    .t
                    .iter()
                    .zip(v.iter())
                    .map(|(&t, &y)| (t, y))
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .collect();
                skipped += self.t.len() - pts.len();
                (*s, *l, pts)
            })
            .collect();
        let sine: Vec<(f64, f64)> = self
            .sine_fit
            .iter()
            .flatten()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        if traces.iter().all(|t| t.2.is_empty()) && sine.is_empty() {
            return Err(PlotError::NoFiniteData {
                what: "record samples".into(),
                skipped,
            });
        }
        Ok(FiniteTraces {
            traces,
            sine,
            skipped,
        })
    }

    /// Adds the reduction lines across the finite time range to the frame, with their
    /// values (5 significant digits of the largest, one format for all) and
    /// (max − min)/2 in the legend; returns the lines in drawing order.
    fn push_reductions(&self, fr: &mut Frame, st: &Style) -> Vec<ReductionLine> {
        let r = self.reductions;
        let unit = self.output.unit_suffix();
        let (t0, t1) = self
            .t
            .iter()
            .filter(|t| t.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
                (a.min(t), b.max(t))
            });
        let lines: Vec<ReductionLine> = [
            ("max", r.max, palette::VERMILLION),
            ("mean", r.mean, palette::INK),
            ("min", r.min, palette::PURPLE),
        ]
        .into_iter()
        .filter_map(|(n, v, c)| v.map(|v| (n, v, c)))
        .collect();
        // One number format for all reductions: 5 significant digits of the largest.
        let big = lines.iter().fold(0.0f64, |m, l| m.max(l.1.abs()));
        let decimals = if big > 0.0 {
            (4 - big.log10().floor() as i32).clamp(0, 8) as usize
        } else {
            2
        };
        let fmt = |v: f64| minus(format!("{v:.decimals$}"));
        for (name, v, color) in &lines {
            fr.add_line(name, &[(t0, *v), (t1, *v)]);
            fr.legend.push(LegendEntry::line(
                format!("{name} = {}{unit}", fmt(*v)),
                color.to_rgba(),
                st.line(),
                *name != "mean",
            ));
        }
        if let (Some(max), Some(min)) = (r.max, r.min) {
            fr.legend.push(LegendEntry::new(
                format!("(max \u{2212} min)/2 = {}{unit}", fmt((max - min) / 2.0)),
                vec![],
            ));
        }
        lines
    }
}

/// Adds the stages and the sine fit to the frame's extents and legend (the quantized
/// stage with a marker glyph when it has at most 400 samples).
fn push_traces(fr: &mut Frame, st: &Style, traces: &[Trace<'_>], sine: &[(f64, f64)]) {
    for (s, label, pts) in traces {
        fr.add_line(label, pts);
        let (color, width, dash) = stage_style(st, *s);
        let mut glyphs = vec![Glyph::Line {
            color,
            width,
            dashed: dash,
        }];
        if *s == Stage::Quantized && pts.len() <= 400 {
            glyphs.push(Glyph::Marker {
                shape: Shape::Circle,
                color,
            });
        }
        fr.legend.push(LegendEntry::new(*label, glyphs));
    }
    if !sine.is_empty() {
        fr.add_line("sine fit", sine);
        fr.legend.push(LegendEntry::line(
            "Sine fit",
            palette::GREEN.to_rgba(),
            st.line(),
            false,
        ));
    }
}

/// Draws the stages: the quantized one as a sample-and-hold step line (with markers
/// for at most 400 samples), the others as plain or dashed lines.
fn draw_traces<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    root: &DrawingArea<DB, Shift>,
    st: &Style,
    traces: &[Trace<'_>],
) -> Result<()> {
    for (s, _, pts) in traces {
        let (color, width, dash) = stage_style(st, *s);
        let style = ShapeStyle::from(color).stroke_width(width);
        match s {
            Stage::Quantized => {
                let mut step = Vec::with_capacity(pts.len() * 2);
                for w in pts.windows(2) {
                    step.push(w[0]);
                    step.push((w[1].0, w[0].1));
                }
                if let Some(&last) = pts.last() {
                    step.push(last);
                }
                chart.draw_series(LineSeries::new(step, style)).draw_err()?;
                if pts.len() <= 400 {
                    for p in pts {
                        let c = chart.backend_coord(p);
                        draw_marker(root, c, Shape::Circle, st.px(2.5), color)?;
                    }
                }
            }
            _ if dash => dashed(chart, pts.clone(), style, st)?,
            _ => {
                chart
                    .draw_series(LineSeries::new(pts.clone(), style))
                    .draw_err()?;
            }
        }
    }
    Ok(())
}

/// Draws the reduction lines across the whole x range (the mean solid, the others
/// dashed).
fn draw_reductions<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    st: &Style,
    lines: &[ReductionLine],
    (x0, x1): (f64, f64),
) -> Result<()> {
    for (name, v, color) in lines {
        let style = ShapeStyle::from(*color).stroke_width(st.line());
        let pts = vec![(x0, *v), (x1, *v)];
        if *name == "mean" {
            chart.draw_series(LineSeries::new(pts, style)).draw_err()?;
        } else {
            dashed(chart, pts, style, st)?;
        }
    }
    Ok(())
}

impl Draw for RecordPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, st: &Style) -> Result<()> {
        let stages = self.stages()?;
        let FiniteTraces {
            traces,
            sine,
            skipped,
        } = self.finite_traces(&stages)?;
        let mut fr = Frame::new(
            format!("{} over time", self.output.name),
            &self.dataset,
            self.time.label(),
            self.output.label(),
            st,
        );
        fr.note_skipped(skipped, "samples");
        fr.x_pad = 0.0;
        fr.y_pad = 0.08;
        push_traces(&mut fr, st, &traces, &sine);
        let lines = self.push_reductions(&mut fr, st);
        draw_frame(root, st, fr, |chart, root| {
            let x_range = chart.plotting_area().as_coord_spec().x_spec().bounds();
            draw_traces(chart, root, st, &traces)?;
            if !sine.is_empty() {
                chart
                    .draw_series(LineSeries::new(
                        sine.clone(),
                        ShapeStyle::from(palette::GREEN).stroke_width(st.line()),
                    ))
                    .draw_err()?;
            }
            draw_reductions(chart, st, &lines, x_range)
        })
    }
}
