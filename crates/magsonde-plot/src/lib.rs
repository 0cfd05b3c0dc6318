//! Figures for MAGSONDE calibration results.
//!
//! magsonde-plot turns plain result structs ("view models", filled by the caller from
//! estimator or Monte Carlo results) into figures, rendered **in memory** to PNG
//! bytes or SVG text. It does no file I/O; the caller writes [`Figure::as_bytes`].
//!
//! | Figure | Input | Method |
//! |---|---|---|
//! | Line of best fit with confidence and prediction bands (ARL-MR-524 Figs. 4–9) | [`FitPlot`] | [`FitPlot::render`] |
//! | Residuals vs x / vs observation number, ±2σ and ±3σ (Figs. 1–3) | [`ResidualPlot`] | [`ResidualPlot::render_vs_x`], [`ResidualPlot::render_vs_observation`] |
//! | Normal Q–Q plot of studentized residuals (Blom positions) | [`ResidualPlot`] | [`ResidualPlot::render_qq`] |
//! | Cook's distance stems with 4/n; studentized residual vs leverage with 2p/n | [`InfluencePlot`] | [`InfluencePlot::render_cooks`], [`InfluencePlot::render_leverage`] |
//! | Monte Carlo histograms (counts binned by the caller) with the truth marked; ratio | [`DistributionPlot`] | [`DistributionPlot::render`] |
//! | Sweeps: means, error bars, 2.5–97.5 % bands, analytic curves, log axes | [`SweepPlot`] | [`SweepPlot::render`] |
//! | Dot plot: values of named categories (e.g. designs) with error bars | [`DotPlot`] | [`DotPlot::render`] |
//! | A record's ideal / filtered / noisy / quantized output with max, min, mean and sine fit | [`RecordPlot`] | [`RecordPlot::render`] |
//!
//! Every figure takes a [`FigureConfig`]: size (default 1200×800), [`Format`], an
//! optional title override, logarithmic axes and a font scale. The automatic title
//! says what is shown; the subtitle is the caller's data-set name.
//!
//! # Text and fonts
//! All text uses DejaVu Sans 2.37, embedded in the library with `include_bytes!`
//! (see [`font`]; license in `assets/LICENSE-DejaVu.txt`) and registered with
//! plotters' pure-Rust `ab_glyph` path. No system font is ever looked up. In PNG
//! output glyphs are rasterized by this crate (plotters 0.3.7 drops the side
//! bearings); in SVG output text stays text and the viewer's sans-serif font draws it.
//!
//! # Bad input
//! Rendering never panics. Points with a NaN or infinite coordinate are skipped and
//! a note on the figure says how many; a [`PlotError`] is returned when nothing
//! drawable remains, a scalar parameter is invalid, inputs are inconsistent, or a
//! value to be drawn on a logarithmic axis is not positive.
//!
//! # Example
//! ```
//! use magsonde_plot::{FigureConfig, FitPlot, Format, ObsPoint, PointStatus, Quantity};
//!
//! // Three observations on the line y = 10 x + 90 and one removed outlier.
//! let points = [(-1.0, 80.0), (0.0, 90.0), (1.0, 100.0), (1.0, 104.0)]
//!     .iter()
//!     .enumerate()
//!     .map(|(i, &(x, y))| ObsPoint {
//!         obs: i + 1,
//!         x,
//!         y,
//!         status: if i == 3 { PointStatus::Removed } else { PointStatus::Fitted },
//!     })
//!     .collect();
//! let plot = FitPlot {
//!     dataset: "Example".into(),
//!     x: Quantity::dimensionless("cos θm"),
//!     y: Quantity::new("Average output", "bits"),
//!     points,
//!     intercept: 90.0,
//!     slope: 10.0,
//!     r_squared: 1.0,
//!     level: 0.95,
//!     bands: Vec::new(),
//! };
//! let cfg = FigureConfig { width: 600, height: 400, ..FigureConfig::default() };
//! let png = plot.render(&cfg)?;
//! assert_eq!(png.format(), Format::Png);
//! assert!(png.as_bytes().starts_with(b"\x89PNG"));
//!
//! let svg = plot.render(&FigureConfig::with_format(Format::Svg))?;
//! assert!(String::from_utf8_lossy(svg.as_bytes()).contains("line of best fit"));
//! # Ok::<(), magsonde_plot::PlotError>(())
//! ```
//!
//! # References
//! * A. A. Thompson, *A Procedure for Calibrating Magnetic Sensors*, ARL-MR-524,
//!   U.S. Army Research Laboratory, 2002 (Figures 1–9).
//! * D. A. Belsley, E. Kuh, R. E. Welsch, *Regression Diagnostics*, Wiley, 1980.
//! * G. Blom, *Statistical Estimates and Transformed Beta-Variables*, Wiley, 1958.
//! * M. Okabe, K. Ito, *Color Universal Design*, 2008 (the colour palette).
#![deny(missing_docs)]

mod axis;
mod config;
mod distribution;
mod dot;
mod error;
mod fit;
pub mod font;
mod frame;
mod influence;
mod residuals;
mod sweep;
mod text;
mod timeseries;

pub use axis::format_sig;
pub use config::{Figure, FigureConfig, Format, Quantity};
pub use distribution::{
    DistributionPlot, HistogramData, HistogramScale, HistogramSeries, ReferenceLine,
};
pub use dot::{DotPlot, DotPoint, DotSeries};
pub use error::{AxisName, PlotError, Result};
pub use fit::{BandPoint, FitPlot, ObsPoint, PointStatus};
pub use influence::{InfluencePlot, InfluencePoint};
pub use residuals::{ResidualPlot, ResidualPoint, blom_normal_quantiles};
pub use sweep::{Curve, CurveStyle, SweepPlot, SweepPoint, SweepSeries};
pub use timeseries::{RecordPlot, Reductions};
