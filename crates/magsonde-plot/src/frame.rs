//! The shared figure frame: rendering to PNG/SVG, title, axes, legend placement,
//! point-label placement and notes.

use image::ImageEncoder;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::axis::{Axis, Extent};
use crate::config::{Figure, FigureConfig, Format};
use crate::error::{AxisName, DrawResultExt, PlotError, Result};
use crate::font::{FAMILY, register_embedded_font};
use crate::text::GlyphBackend;

/// The chart type every figure draws on.
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Axis, Axis>>;

/// Colour-blind-safe palette (Okabe & Ito, 2008).
pub(crate) mod palette {
    use plotters::style::RGBColor;
    /// Blue.
    pub const BLUE: RGBColor = RGBColor(0, 114, 178);
    /// Orange.
    pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
    /// Vermillion.
    pub const VERMILLION: RGBColor = RGBColor(213, 94, 0);
    /// Bluish green.
    pub const GREEN: RGBColor = RGBColor(0, 158, 115);
    /// Reddish purple.
    pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
    /// Sky blue.
    pub const SKY: RGBColor = RGBColor(86, 180, 233);
    /// Dark grey for reference lines.
    pub const GREY: RGBColor = RGBColor(90, 90, 90);
    /// Near-black for text.
    pub const INK: RGBColor = RGBColor(20, 20, 20);
    /// Series colours in order.
    pub const SERIES: [RGBColor; 6] = [BLUE, VERMILLION, GREEN, ORANGE, PURPLE, SKY];
}

/// Something that can draw itself onto any plotters backend.
pub(crate) trait Draw {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, st: &Style) -> Result<()>;
}

/// Validates the configuration, registers the font and renders `fig`.
pub(crate) fn render<D: Draw>(fig: &D, cfg: &FigureConfig) -> Result<Figure> {
    cfg.validate()?;
    register_embedded_font()?;
    let st = Style::new(cfg);
    let (w, h) = (cfg.width, cfg.height);
    match cfg.format {
        Format::Png => {
            let mut buf = vec![0u8; w as usize * h as usize * 3];
            {
                let backend = GlyphBackend::new(BitMapBackend::with_buffer(&mut buf, (w, h)))
                    .ok_or(PlotError::Font)?;
                let root = backend.into_drawing_area();
                fig.draw(&root, &st)?;
                root.present().draw_err()?;
            }
            let mut out = Vec::new();
            image::codecs::png::PngEncoder::new(&mut out)
                .write_image(&buf, w, h, image::ColorType::Rgb8)
                .map_err(|e| PlotError::Encode(e.to_string()))?;
            Ok(Figure::Png(out))
        }
        Format::Svg => {
            let mut s = String::new();
            {
                let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
                fig.draw(&root, &st)?;
                root.present().draw_err()?;
            }
            Ok(Figure::Svg(s))
        }
    }
}

/// Sizes derived from the configuration.
#[derive(Debug, Clone)]
pub(crate) struct Style {
    pub width: u32,
    pub height: u32,
    pub log_x: bool,
    pub log_y: bool,
    pub title: Option<String>,
    /// Overall scale of fonts, markers and line widths.
    pub s: f64,
}

impl Style {
    fn new(cfg: &FigureConfig) -> Self {
        let geo = (f64::from(cfg.width) / 1200.0)
            .min(f64::from(cfg.height) / 800.0)
            .clamp(0.25, 9.0)
            // Text shrinks more slowly than the canvas so small figures stay legible.
            .sqrt();
        Self {
            width: cfg.width,
            height: cfg.height,
            log_x: cfg.log_x,
            log_y: cfg.log_y,
            title: cfg.title.clone(),
            s: geo * cfg.font_scale,
        }
    }

    pub fn px(&self, v: f64) -> i32 {
        (v * self.s).round().max(1.0) as i32
    }

    pub fn upx(&self, v: f64) -> u32 {
        self.px(v) as u32
    }

    pub fn font(&self, size: f64) -> FontDesc<'static> {
        FontDesc::new(FAMILY, size * self.s, FontStyle::Normal)
    }

    pub fn tick_font(&self) -> FontDesc<'static> {
        self.font(16.0)
    }
    pub fn desc_font(&self) -> FontDesc<'static> {
        self.font(19.0)
    }
    pub fn legend_font(&self) -> FontDesc<'static> {
        self.font(15.0)
    }
    pub fn label_font(&self) -> FontDesc<'static> {
        self.font(15.0)
    }
    pub fn note_font(&self) -> FontDesc<'static> {
        self.font(13.0)
    }

    /// Marker radius in pixels.
    pub fn marker(&self) -> i32 {
        self.px(5.5)
    }
    pub fn line(&self) -> u32 {
        self.upx(2.2)
    }
    pub fn thin(&self) -> u32 {
        self.upx(1.4)
    }
}

/// Measured text size in pixels (width, height).
pub(crate) fn text_size(font: &FontDesc<'_>, text: &str) -> Result<(i32, i32)> {
    let (w, h) = font
        .box_size(text)
        .map_err(|e| PlotError::Backend(format!("text layout: {e}")))?;
    Ok((w as i32, h as i32))
}

/// Marker shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Shape {
    Circle,
    OpenCircle,
    Square,
    Triangle,
    Diamond,
    Cross,
}

impl Shape {
    pub const SERIES: [Shape; 6] = [
        Shape::Circle,
        Shape::Square,
        Shape::Triangle,
        Shape::Diamond,
        Shape::OpenCircle,
        Shape::Cross,
    ];
}

/// Draws a marker centred on pixel `c` of `root`.
pub(crate) fn draw_marker<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: (i32, i32),
    shape: Shape,
    r: i32,
    color: RGBAColor,
) -> Result<()> {
    let (x, y) = c;
    let edge = ShapeStyle::from(color).stroke_width(2);
    match shape {
        Shape::Circle => {
            root.draw(&Circle::new(c, r, color.filled())).draw_err()?;
        }
        Shape::OpenCircle => {
            root.draw(&Circle::new(c, r + 1, edge)).draw_err()?;
        }
        Shape::Square => {
            let h = r - 1;
            root.draw(&Rectangle::new(
                [(x - h, y - h), (x + h, y + h)],
                color.filled(),
            ))
            .draw_err()?;
        }
        Shape::Triangle => {
            let pts = vec![(x, y - r - 1), (x - r, y + r - 1), (x + r, y + r - 1)];
            root.draw(&Polygon::new(pts, color.filled())).draw_err()?;
        }
        Shape::Diamond => {
            let q = r + 1;
            let pts = vec![(x, y - q), (x + q, y), (x, y + q), (x - q, y)];
            root.draw(&Polygon::new(pts, color.filled())).draw_err()?;
        }
        Shape::Cross => {
            let q = r;
            root.draw(&PathElement::new(
                vec![(x - q, y - q), (x + q, y + q)],
                edge,
            ))
            .draw_err()?;
            root.draw(&PathElement::new(
                vec![(x - q, y + q), (x + q, y - q)],
                edge,
            ))
            .draw_err()?;
        }
    }
    Ok(())
}

/// One glyph of a legend entry (several may be overlaid).
#[derive(Debug, Clone)]
pub(crate) enum Glyph {
    Line {
        color: RGBAColor,
        width: u32,
        dashed: bool,
    },
    Marker {
        shape: Shape,
        color: RGBAColor,
    },
    Band {
        color: RGBAColor,
    },
    ErrorBar {
        color: RGBAColor,
    },
}

/// A legend row: glyphs (possibly none, for a text-only row) and a label.
#[derive(Debug, Clone)]
pub(crate) struct LegendEntry {
    pub glyphs: Vec<Glyph>,
    pub label: String,
}

impl LegendEntry {
    pub fn new(label: impl Into<String>, glyphs: Vec<Glyph>) -> Self {
        Self {
            glyphs,
            label: label.into(),
        }
    }

    /// A row with one marker glyph.
    pub fn marker(label: impl Into<String>, shape: Shape, color: RGBAColor) -> Self {
        Self::new(label, vec![Glyph::Marker { shape, color }])
    }

    /// A row with one line glyph.
    pub fn line(label: impl Into<String>, color: RGBAColor, width: u32, dashed: bool) -> Self {
        Self::new(
            label,
            vec![Glyph::Line {
                color,
                width,
                dashed,
            }],
        )
    }
}

/// A text label attached to a data point (observation numbers).
#[derive(Debug, Clone)]
pub(crate) struct PointLabel {
    pub x: f64,
    pub y: f64,
    pub text: String,
    pub color: RGBColor,
}

/// Everything the frame needs besides the data drawing itself.
#[derive(Debug, Clone)]
pub(crate) struct Frame {
    pub title: String,
    pub subtitle: Option<String>,
    pub x_label: String,
    pub y_label: String,
    pub x: Extent,
    pub y: Extent,
    pub x_integer: bool,
    /// A categorical y axis (category k at y = k) instead of `y`'s extent.
    pub y_categories: Option<Vec<String>>,
    pub x_pad: f64,
    pub y_pad: f64,
    pub legend: Vec<LegendEntry>,
    /// Data-space samples of everything drawn; the legend and point labels avoid them.
    pub occupancy: Vec<(f64, f64)>,
    pub labels: Vec<PointLabel>,
    pub notes: Vec<String>,
}

impl Frame {
    /// `what` is shown in the title, `dataset` (if not blank) in the subtitle.
    pub fn new(what: String, dataset: &str, x_label: String, y_label: String, st: &Style) -> Self {
        Self {
            title: what,
            subtitle: (!dataset.trim().is_empty()).then(|| dataset.trim().to_string()),
            x_label,
            y_label,
            x: Extent::new(AxisName::X, st.log_x),
            y: Extent::new(AxisName::Y, st.log_y),
            x_integer: false,
            y_categories: None,
            x_pad: 0.04,
            y_pad: 0.06,
            legend: Vec::new(),
            occupancy: Vec::new(),
            labels: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Adds a point to both extents and to the occupancy samples.
    pub fn add_point(&mut self, what: &str, x: f64, y: f64) {
        self.x.add(what, x);
        self.y.add(what, y);
        self.occupancy.push((x, y));
    }

    /// Adds a polyline: extents, plus occupancy samples along each segment.
    pub fn add_line(&mut self, what: &str, pts: &[(f64, f64)]) {
        for &(x, y) in pts {
            self.x.add(what, x);
            self.y.add(what, y);
        }
        self.occupancy.extend(densify(pts, 24));
    }

    /// Adds the span of the observation numbers `obs` to the x extents, with
    /// ±0.6 room so the first and last stems or points clear the axes;
    /// returns the lowest and highest number.
    pub fn add_observation_span(&mut self, obs: impl Iterator<Item = usize>) -> (f64, f64) {
        let (lo, hi) = obs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), o| {
            (a.min(o as f64), b.max(o as f64))
        });
        self.x.add("observation numbers", lo - 0.6);
        self.x.add("observation numbers", hi + 0.6);
        (lo, hi)
    }

    /// Adds a note "k non-finite … skipped" when k > 0.
    pub fn note_skipped(&mut self, skipped: usize, what: &str) {
        if skipped > 0 {
            self.notes
                .push(format!("{skipped} {what} with non-finite values omitted"));
        }
    }
}

/// Inserts `k` intermediate samples on every segment (for occupancy tests).
pub(crate) fn densify(pts: &[(f64, f64)], k: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(pts.len() * (k + 1));
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        for i in 0..k {
            let t = i as f64 / k as f64;
            out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
        }
    }
    if let Some(&p) = pts.last() {
        out.push(p);
    }
    out
}

#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: i32,
    y0: i32,
    x1: i32,
    y1: i32,
}

impl Rect {
    fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    fn contains(&self, p: (i32, i32)) -> bool {
        p.0 >= self.x0 && p.0 <= self.x1 && p.1 >= self.y0 && p.1 <= self.y1
    }
    fn inside(&self, o: &Rect) -> bool {
        self.x0 >= o.x0 && self.x1 <= o.x1 && self.y0 >= o.y0 && self.y1 <= o.y1
    }
}

struct LegendLayout {
    w: i32,
    h: i32,
    row_h: i32,
    glyph_w: i32,
    pad: i32,
}

fn legend_layout(st: &Style, entries: &[LegendEntry]) -> Result<LegendLayout> {
    let font = st.legend_font();
    let pad = st.px(10.0);
    let glyph_w = st.px(38.0);
    let row_h = st.px(24.0);
    let mut text_w = 0;
    for e in entries {
        text_w = text_w.max(text_size(&font, &e.label)?.0);
    }
    Ok(LegendLayout {
        w: pad * 3 + glyph_w + text_w,
        h: pad * 2 + row_h * entries.len() as i32,
        row_h,
        glyph_w,
        pad,
    })
}

/// Corner candidates for the legend, in order of preference.
fn legend_candidates(plot: &Rect, lay: &LegendLayout, m: i32) -> [Rect; 4] {
    let (w, h) = (lay.w, lay.h);
    let left = plot.x0 + m;
    let right = plot.x1 - m - w;
    let top = plot.y0 + m;
    let bottom = plot.y1 - m - h;
    [
        Rect {
            x0: left,
            y0: top,
            x1: left + w,
            y1: top + h,
        },
        Rect {
            x0: right,
            y0: top,
            x1: right + w,
            y1: top + h,
        },
        Rect {
            x0: right,
            y0: bottom,
            x1: right + w,
            y1: bottom + h,
        },
        Rect {
            x0: left,
            y0: bottom,
            x1: left + w,
            y1: bottom + h,
        },
    ]
}

fn plot_rect<DB: DrawingBackend>(chart: &Chart<'_, DB>) -> Rect {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    Rect {
        x0: xr.start,
        y0: yr.start,
        x1: xr.end,
        y1: yr.end,
    }
}

fn occupied_pixels<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    occ: &[(f64, f64)],
) -> Vec<(i32, i32)> {
    occ.iter().map(|p| chart.backend_coord(p)).collect()
}

/// How many of `pixels` fall inside `r` grown by `grow` pixels on every side.
fn covered(r: &Rect, grow: i32, pixels: &[(i32, i32)]) -> usize {
    let g = Rect {
        x0: r.x0 - grow,
        y0: r.y0 - grow,
        x1: r.x1 + grow,
        y1: r.y1 + grow,
    };
    pixels.iter().filter(|&&p| g.contains(p)).count()
}

/// The inside corner for the legend that covers the fewest data pixels, and that count.
fn best_legend_rect(
    plot: &Rect,
    lay: &LegendLayout,
    m: i32,
    pixels: &[(i32, i32)],
) -> (Rect, usize) {
    let grow = m / 2;
    legend_candidates(plot, lay, m)
        .into_iter()
        .map(|r| (r, covered(&r, grow, pixels)))
        .min_by_key(|&(_, n)| n)
        .unwrap_or((*plot, 0))
}

/// Draws the complete frame and calls `body` to draw the data.
///
/// `body` gets the chart (data coordinates) and the root area (absolute pixels, for
/// pixel-space elements such as markers, error-bar caps and dodged series).
pub(crate) fn draw_frame<DB, F>(
    root: &DrawingArea<DB, Shift>,
    st: &Style,
    frame: Frame,
    body: F,
) -> Result<()>
where
    DB: DrawingBackend,
    F: FnOnce(&mut Chart<'_, DB>, &DrawingArea<DB, Shift>) -> Result<()>,
{
    root.fill(&WHITE).draw_err()?;
    let title_h = draw_titles(root, st, &frame)?;
    let notes = NotesStrip::measure(st, &frame.notes)?;
    let area = root.margin(title_h, notes.h, 0, 0);
    let (x_axis, y_axis) = frame_axes(st, &frame)?;
    let spec = ChartSpec::new(area, st, x_axis)?;
    let lay = legend_layout(st, &frame.legend)?;
    let (mut chart, y_axis, legend_rect) = place_legend(&spec, y_axis, &frame, &lay)?;
    draw_mesh(&mut chart, st, &frame, &spec.x_axis, &y_axis)?;

    body(&mut chart, root)?;

    // Frame line around the plot area (top and right as well).
    let plot = plot_rect(&chart);
    root.draw(&Rectangle::new(
        [(plot.x0, plot.y0), (plot.x1, plot.y1)],
        ShapeStyle::from(RGBAColor(0, 0, 0, 0.6)).stroke_width(1),
    ))
    .draw_err()?;

    if let Some(r) = legend_rect {
        draw_legend(root, st, &frame.legend, &lay, r)?;
    }
    draw_point_labels(root, st, &chart, &frame, legend_rect, &plot)?;
    notes.draw(root, st, &frame.notes)
}

/// Draws the title (what is shown) and the subtitle (data set), each shrunk until it
/// fits, and returns the height of the title strip.
fn draw_titles<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    st: &Style,
    frame: &Frame,
) -> Result<i32> {
    let w = st.width as i32;
    let (title, subtitle) = match &st.title {
        Some(t) => (t.clone(), None),
        None => (frame.title.clone(), frame.subtitle.clone()),
    };
    let mut y_text = st.px(12.0);
    let fit_font = |text: &str, size0: f64| -> Result<FontDesc<'static>> {
        let mut size = size0;
        let mut f = st.font(size);
        while size > 10.0 && text_size(&f, text)?.0 > w - st.px(40.0) {
            size -= 1.0;
            f = st.font(size);
        }
        Ok(f)
    };
    for (text, size, color) in [
        (Some(title), 26.0, palette::INK),
        (subtitle, 18.0, palette::GREY),
    ] {
        let Some(text) = text else { continue };
        let f = fit_font(&text, size)?;
        let style = TextStyle::from(f.clone())
            .color(&color)
            .pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(text.clone(), (w / 2, y_text), style))
            .draw_err()?;
        y_text += text_size(&f, &text)?.1 + st.px(8.0);
    }
    Ok(y_text + st.px(12.0))
}

/// The notes strip at the bottom: its font, line height and total height.
struct NotesStrip {
    font: FontDesc<'static>,
    line: i32,
    h: i32,
}

impl NotesStrip {
    /// Measures the strip for `notes` (a small gap when there are none).
    fn measure(st: &Style, notes: &[String]) -> Result<Self> {
        let font = st.note_font();
        let line = text_size(&font, "Hg")?.1 + st.px(4.0);
        let h = if notes.is_empty() {
            st.px(8.0)
        } else {
            line * notes.len() as i32 + st.px(12.0)
        };
        Ok(Self { font, line, h })
    }

    /// Draws the notes, one per line, left-aligned in the strip.
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        st: &Style,
        notes: &[String],
    ) -> Result<()> {
        let mut y = st.height as i32 - self.h + st.px(4.0);
        for n in notes {
            let style = TextStyle::from(self.font.clone())
                .color(&palette::GREY)
                .pos(Pos::new(HPos::Left, VPos::Top));
            root.draw(&Text::new(n.clone(), (st.px(12.0), y), style))
                .draw_err()?;
            y += self.line;
        }
        Ok(())
    }
}

/// Builds the x and y axes from the frame's extents (or its y categories), with about
/// one x tick per 125 px and one y tick per 80 px.
fn frame_axes(st: &Style, frame: &Frame) -> Result<(Axis, Axis)> {
    let x_axis = frame.x.build(
        frame.x_pad,
        ((f64::from(st.width) - 200.0) / (125.0 * st.s))
            .round()
            .max(2.0) as usize,
        frame.x_integer,
    )?;
    let y_axis = match &frame.y_categories {
        Some(names) => Axis::categorical(names.clone()),
        None => frame.y.build(
            frame.y_pad,
            ((f64::from(st.height) - 200.0) / (80.0 * st.s))
                .round()
                .max(2.0) as usize,
            false,
        )?,
    };
    Ok((x_axis, y_axis))
}

/// What building the chart needs: the area between title and notes, the x axis and
/// the tick and axis-description text sizes.
struct ChartSpec<'s, DB: DrawingBackend> {
    area: DrawingArea<DB, Shift>,
    st: &'s Style,
    x_axis: Axis,
    tick_font: FontDesc<'static>,
    tick_h: i32,
    desc_h: i32,
}

impl<'s, DB: DrawingBackend> ChartSpec<'s, DB> {
    /// Measures the tick and description fonts.
    fn new(area: DrawingArea<DB, Shift>, st: &'s Style, x_axis: Axis) -> Result<Self> {
        let tick_font = st.tick_font();
        let desc_font = st.desc_font();
        let tick_h = text_size(&tick_font, "0123456789")?.1;
        let desc_h = text_size(&desc_font, "Hg")?.1;
        Ok(Self {
            area,
            st,
            x_axis,
            tick_font,
            tick_h,
            desc_h,
        })
    }

    /// The widest tick label of `ax`, in pixels.
    fn y_tick_w(&self, ax: &Axis) -> Result<i32> {
        let mut m = 0;
        for &t in ax.ticks() {
            m = m.max(text_size(&self.tick_font, &ax.format(t))?.0);
        }
        Ok(m)
    }

    /// Builds the chart with y axis `y_axis` and a right margin of `right` pixels.
    fn build(&self, y_axis: &Axis, right: i32) -> Result<Chart<'_, DB>> {
        let st = self.st;
        let y_area = self.y_tick_w(y_axis)? + self.desc_h + st.px(30.0);
        let x_area = self.tick_h + self.desc_h + st.px(26.0);
        ChartBuilder::on(&self.area)
            .margin_left(st.px(12.0))
            .margin_right(right)
            .margin_top(st.px(4.0))
            .x_label_area_size(x_area)
            .y_label_area_size(y_area)
            .build_cartesian_2d(self.x_axis.clone(), y_axis.clone())
            .draw_err()
    }
}

/// Builds the chart and places the legend: the emptiest inside corner; if every corner
/// covers data, make head room above the data, or, for a tall legend, put it outside
/// on the right. Returns the chart, its (possibly heightened) y axis and the legend's
/// rectangle (none without legend entries).
fn place_legend<'a, DB: DrawingBackend>(
    spec: &'a ChartSpec<'_, DB>,
    y_axis: Axis,
    frame: &Frame,
    lay: &LegendLayout,
) -> Result<(Chart<'a, DB>, Axis, Option<Rect>)> {
    let st = spec.st;
    let right0 = st.px(32.0);
    let chart = spec.build(&y_axis, right0)?;
    let m = st.px(12.0);
    if frame.legend.is_empty() {
        return Ok((chart, y_axis, None));
    }
    let plot = plot_rect(&chart);
    let px = occupied_pixels(&chart, &frame.occupancy);
    let (r, n) = best_legend_rect(&plot, lay, m, &px);
    let frac = f64::from(lay.h + 2 * m) / f64::from((plot.y1 - plot.y0).max(1));
    let outside_ok = lay.w + 2 * m < st.width as i32 * 2 / 5;
    if n > 0 && frac > 0.28 && outside_ok {
        let chart = spec.build(&y_axis, lay.w + 2 * m + st.px(8.0))?;
        let plot = plot_rect(&chart);
        let r = Rect {
            x0: plot.x1 + m,
            y0: plot.y0,
            x1: plot.x1 + m + lay.w,
            y1: plot.y0 + lay.h,
        };
        Ok((chart, y_axis, Some(r)))
    } else if n > 0 {
        let y_axis = y_axis.with_headroom(frac);
        let chart = spec.build(&y_axis, right0)?;
        let plot = plot_rect(&chart);
        let px = occupied_pixels(&chart, &frame.occupancy);
        let cands = legend_candidates(&plot, lay, m);
        let grow = m / 2;
        let r = if covered(&cands[0], grow, &px) <= covered(&cands[1], grow, &px) {
            cands[0]
        } else {
            cands[1]
        };
        Ok((chart, y_axis, Some(r)))
    } else {
        Ok((chart, y_axis, Some(r)))
    }
}

/// Draws the grid, the axes, their tick labels and descriptions.
fn draw_mesh<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    st: &Style,
    frame: &Frame,
    x_axis: &Axis,
    y_axis: &Axis,
) -> Result<()> {
    chart
        .configure_mesh()
        .x_desc(frame.x_label.clone())
        .y_desc(frame.y_label.clone())
        .label_style(TextStyle::from(st.tick_font()).color(&palette::INK))
        .axis_desc_style(TextStyle::from(st.desc_font()).color(&palette::INK))
        .x_labels(x_axis.ticks().len() + 1)
        .y_labels(y_axis.ticks().len() + 1)
        .bold_line_style(RGBAColor(0, 0, 0, 0.13).stroke_width(1))
        .light_line_style(RGBAColor(0, 0, 0, 0.03).stroke_width(1))
        .axis_style(ShapeStyle::from(palette::INK).stroke_width(1))
        .set_all_tick_mark_size(st.px(5.0))
        .draw()
        .draw_err()?;
    Ok(())
}

/// What a point label should stay clear of: the plot area's edge, rectangles already
/// taken (legend, earlier labels), the labelled markers and the data samples.
struct LabelObstacles<'a> {
    plot: &'a Rect,
    taken: &'a [Rect],
    markers: &'a [(i32, i32)],
    occupied: &'a [(i32, i32)],
}

impl LabelObstacles<'_> {
    /// The best of eight positions around marker `p` for a `tw` × `th` label at
    /// distance `d`: the lowest score, where leaving the plot costs 10⁶, each overlap
    /// with a taken rectangle 10⁴, each covered marker 100, each covered data sample 1
    /// and each step down the preference order 0.5.
    fn best_rect(&self, p: (i32, i32), tw: i32, th: i32, d: i32) -> Option<(f64, Rect)> {
        let offsets = [
            (d, -d - th),
            (d, d),
            (-d - tw, -d - th),
            (-d - tw, d),
            (d + 2, -th / 2),
            (-d - tw - 2, -th / 2),
            (-tw / 2, -d - th - 2),
            (-tw / 2, d + 2),
        ];
        let mut best: Option<(f64, Rect)> = None;
        for (k, (dx, dy)) in offsets.into_iter().enumerate() {
            let r = Rect {
                x0: p.0 + dx,
                y0: p.1 + dy,
                x1: p.0 + dx + tw,
                y1: p.1 + dy + th,
            };
            let mut score = k as f64 * 0.5;
            if !r.inside(self.plot) {
                score += 1e6;
            }
            score += 1e4 * self.taken.iter().filter(|t| t.overlaps(&r)).count() as f64;
            score += 100.0 * self.markers.iter().filter(|&&q| r.contains(q)).count() as f64;
            score += self.occupied.iter().filter(|&&q| r.contains(q)).count() as f64;
            if best.is_none_or(|(s, _)| score < s) {
                best = Some((score, r));
            }
        }
        best
    }
}

/// Draws the point labels, each at its best free position next to its marker.
fn draw_point_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    st: &Style,
    chart: &Chart<'_, DB>,
    frame: &Frame,
    legend_rect: Option<Rect>,
    plot: &Rect,
) -> Result<()> {
    let mut taken: Vec<Rect> = Vec::new();
    if let Some(r) = legend_rect {
        taken.push(r);
    }
    let marker_px: Vec<(i32, i32)> = frame
        .labels
        .iter()
        .map(|l| chart.backend_coord(&(l.x, l.y)))
        .collect();
    let occ_px = occupied_pixels(chart, &frame.occupancy);
    let lfont = st.label_font();
    for (l, &p) in frame.labels.iter().zip(&marker_px) {
        let (tw, th) = text_size(&lfont, &l.text)?;
        let d = st.marker() + st.px(3.0);
        let obstacles = LabelObstacles {
            plot,
            taken: &taken,
            markers: &marker_px,
            occupied: &occ_px,
        };
        if let Some((_, r)) = obstacles.best_rect(p, tw, th, d) {
            let style = TextStyle::from(lfont.clone())
                .color(&l.color)
                .pos(Pos::new(HPos::Left, VPos::Top));
            root.draw(&Text::new(l.text.clone(), (r.x0, r.y0), style))
                .draw_err()?;
            taken.push(r);
        }
    }
    Ok(())
}

fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    st: &Style,
    entries: &[LegendEntry],
    lay: &LegendLayout,
    r: Rect,
) -> Result<()> {
    root.draw(&Rectangle::new(
        [(r.x0, r.y0), (r.x1, r.y1)],
        RGBAColor(255, 255, 255, 0.9).filled(),
    ))
    .draw_err()?;
    root.draw(&Rectangle::new(
        [(r.x0, r.y0), (r.x1, r.y1)],
        ShapeStyle::from(RGBAColor(0, 0, 0, 0.35)).stroke_width(1),
    ))
    .draw_err()?;
    let font = st.legend_font();
    for (i, e) in entries.iter().enumerate() {
        let cy = r.y0 + lay.pad + lay.row_h * i as i32 + lay.row_h / 2;
        let gx0 = r.x0 + lay.pad;
        let gx1 = gx0 + lay.glyph_w;
        let gc = (gx0 + gx1) / 2;
        for g in &e.glyphs {
            match *g {
                Glyph::Line {
                    color,
                    width,
                    dashed,
                } => {
                    let style = ShapeStyle::from(color).stroke_width(width);
                    if dashed {
                        let seg = (lay.glyph_w - 4) / 5;
                        for k in 0..3 {
                            let a = gx0 + k * 2 * seg;
                            root.draw(&PathElement::new(vec![(a, cy), (a + seg, cy)], style))
                                .draw_err()?;
                        }
                    } else {
                        root.draw(&PathElement::new(vec![(gx0, cy), (gx1, cy)], style))
                            .draw_err()?;
                    }
                }
                Glyph::Marker { shape, color } => {
                    draw_marker(root, (gc, cy), shape, st.marker(), color)?;
                }
                Glyph::Band { color } => {
                    let hh = lay.row_h / 2 - st.px(4.0);
                    root.draw(&Rectangle::new(
                        [(gx0, cy - hh), (gx1, cy + hh)],
                        color.filled(),
                    ))
                    .draw_err()?;
                }
                Glyph::ErrorBar { color } => {
                    let hh = lay.row_h / 2 - st.px(3.0);
                    let style = ShapeStyle::from(color).stroke_width(st.thin());
                    let c = st.px(4.0);
                    root.draw(&PathElement::new(vec![(gc, cy - hh), (gc, cy + hh)], style))
                        .draw_err()?;
                    for yy in [cy - hh, cy + hh] {
                        root.draw(&PathElement::new(vec![(gc - c, yy), (gc + c, yy)], style))
                            .draw_err()?;
                    }
                }
            }
        }
        let style = TextStyle::from(font.clone())
            .color(&palette::INK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(e.label.clone(), (gx1 + lay.pad, cy), style))
            .draw_err()?;
    }
    Ok(())
}

/// Draws a dashed polyline in data coordinates.
pub(crate) fn dashed<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    pts: Vec<(f64, f64)>,
    style: ShapeStyle,
    st: &Style,
) -> Result<()> {
    chart
        .draw_series(DashedLineSeries::new(pts, st.px(9.0), st.px(6.0), style))
        .draw_err()?;
    Ok(())
}

/// RGBA from an RGB palette colour and an opacity.
pub(crate) fn rgba(c: RGBColor, a: f64) -> RGBAColor {
    RGBAColor(c.0, c.1, c.2, a)
}

/// Counts and removes non-finite entries.
pub(crate) fn finite_only<T: Clone>(items: &[T], ok: impl Fn(&T) -> bool) -> (Vec<T>, usize) {
    let kept: Vec<T> = items.iter().filter(|t| ok(t)).cloned().collect();
    let skipped = items.len() - kept.len();
    (kept, skipped)
}

/// Checks that a scalar parameter is finite.
pub(crate) fn require_finite(name: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(PlotError::InvalidParameter {
            name: name.into(),
            value: v,
            reason: "must be finite",
        })
    }
}

/// Lower-cases the first letter of a quantity name for use inside a sentence, unless
/// it looks like an acronym or symbol ("Spin frequency" → "spin frequency", but
/// "RMS noise", "Q factor" and "cos θm" stay as they are).
pub(crate) fn in_sentence(name: &str) -> String {
    let mut chars = name.chars();
    match (chars.next(), chars.next()) {
        (Some(a), Some(b)) if a.is_uppercase() && b.is_lowercase() => {
            a.to_lowercase().chain(name.chars().skip(1)).collect()
        }
        _ => name.to_string(),
    }
}
