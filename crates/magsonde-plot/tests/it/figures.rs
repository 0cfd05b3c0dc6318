//! Every figure, in both formats: produced, decodable PNG of the stated size with
//! drawn content inside the plot area, SVG text with the expected title.

use crate::common::*;
use magsonde_plot::{CurveStyle, Figure, FigureConfig, Format, PlotError};

/// Tolerances and thresholds of these tests.
mod tol {
    /// A pixel counts as "drawn in colour" when its channels differ by more than this
    /// (white background, grey grid, black text and axes all have spread ≈ 0).
    pub const COLOUR_SPREAD: u8 = 40;
    /// Minimum coloured pixels inside the central plot region of a non-blank figure.
    pub const MIN_DRAWN_PIXELS: usize = 400;
    /// Agreement with the report's printed coefficients (two decimals).
    pub const REPORT_COEF: f64 = 0.005;
    /// Normal quantiles vs Python's statistics.NormalDist.
    pub const QUANTILE: f64 = 1e-8;
}

type Render = fn(&FigureConfig) -> Result<Figure, PlotError>;

/// (name, renderer, text that must appear in the SVG title or subtitle)
fn cases() -> Vec<(&'static str, Render, &'static str)> {
    vec![
        ("fit", |c| report_fit_plot().0.render(c), "line of best fit"),
        (
            "residuals vs x",
            |c| report_residual_plot().render_vs_x(c),
            "Residuals vs |sin θm|",
        ),
        (
            "residuals vs observation",
            |c| report_residual_plot().render_vs_observation(c),
            "Residuals vs observation number",
        ),
        (
            "qq",
            |c| report_residual_plot().render_qq(c),
            "plot of studentized residuals",
        ),
        (
            "cooks",
            |c| report_influence_plot().render_cooks(c),
            "Cook's distance by observation",
        ),
        (
            "leverage",
            |c| report_influence_plot().render_leverage(c),
            "Studentized residuals vs leverage",
        ),
        (
            "mc histograms",
            |c| mc_distribution_plot().render(c),
            "Scale factor: Monte Carlo distribution",
        ),
        (
            "mc ratio (pre-binned)",
            |c| mc_ratio_plot().render(c),
            "Ratio amplitude-based / average-based: Monte Carlo distribution",
        ),
        (
            "sweep",
            |c| sweep_plot().render(c),
            "Estimated scale factor vs spin frequency",
        ),
        (
            "sweep log-log",
            |c| {
                sweep_plot().render(&FigureConfig {
                    log_x: true,
                    log_y: true,
                    ..c.clone()
                })
            },
            "Estimated scale factor vs spin frequency",
        ),
        (
            "sweep distinct curves",
            |c| {
                let mut p = sweep_plot();
                p.curve_style = CurveStyle::Distinct;
                p.render(c)
            },
            "Estimated scale factor vs spin frequency",
        ),
        (
            "record",
            |c| record_plot().render(c),
            "Sensor output over time",
        ),
        ("dot", |c| dot_plot().render(c), "Standard error by design"),
    ]
}

/// Coloured pixels in the central region (inside the plot area of every layout).
fn coloured_pixels_in_plot_area(img: &image::RgbImage) -> usize {
    let (w, h) = img.dimensions();
    let (x0, x1, y0, y1) = (w * 15 / 100, w * 85 / 100, h * 20 / 100, h * 85 / 100);
    let mut n = 0;
    for y in y0..y1 {
        for x in x0..x1 {
            let p = img.get_pixel(x, y).0;
            let spread = p.iter().max().unwrap() - p.iter().min().unwrap();
            if spread > tol::COLOUR_SPREAD {
                n += 1;
            }
        }
    }
    n
}

fn decode(fig: &Figure) -> image::RgbImage {
    let Figure::Png(bytes) = fig else {
        panic!("expected a PNG figure, got {:?}", fig.format());
    };
    image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .expect("PNG decodes")
        .to_rgb8()
}

fn svg_text(fig: &Figure) -> &str {
    let Figure::Svg(s) = fig else {
        panic!("expected an SVG figure, got {:?}", fig.format());
    };
    s
}

/// The trimmed contents of every `<text>` element.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let start = t.find('>')? + 1;
            let end = t.find("</text>")?;
            Some(t[start..end].trim().to_string())
        })
        .collect()
}

fn has_text(svg: &str, want: &str) -> bool {
    svg_texts(svg).iter().any(|t| t == want)
}

/// Minimal well-formedness: one root element, every tag closed, balanced brackets.
fn assert_xmlish(svg: &str, name: &str) {
    let body = svg.trim();
    assert!(body.starts_with("<svg"), "{name}: SVG must start with <svg");
    assert!(body.ends_with("</svg>"), "{name}: SVG must end with </svg>");
    assert_eq!(
        body.matches('<').count(),
        body.matches('>').count(),
        "{name}: unbalanced angle brackets"
    );
    let open = body.matches("<text").count();
    let close = body.matches("</text>").count();
    assert!(open > 5, "{name}: expected text elements");
    assert_eq!(open, close, "{name}: unclosed <text> elements");
    assert!(
        body.contains("<polyline") || body.contains("<path") || body.contains("<rect"),
        "{name}: expected drawn elements"
    );
}

#[test]
fn every_figure_renders_to_png_of_the_stated_size_with_content() {
    for (width, height) in [(1200, 800), (800, 600)] {
        let cfg = FigureConfig {
            width,
            height,
            ..FigureConfig::default()
        };
        for (name, render, _) in cases() {
            let fig = render(&cfg).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(fig.format(), Format::Png, "{name}");
            let img = decode(&fig);
            assert_eq!(img.dimensions(), (width, height), "{name}");
            let drawn = coloured_pixels_in_plot_area(&img);
            assert!(
                drawn >= tol::MIN_DRAWN_PIXELS,
                "{name} at {width}x{height}: only {drawn} coloured pixels in the plot area"
            );
            // Title text is drawn (dark pixels in the top band).
            let dark = (0..width)
                .flat_map(|x| (0..40).map(move |y| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c < 120))
                .count();
            assert!(dark > 100, "{name}: title not drawn ({dark} dark pixels)");
        }
    }
}

#[test]
fn every_figure_renders_to_svg_with_its_title() {
    let cfg = FigureConfig::with_format(Format::Svg);
    for (name, render, title) in cases() {
        let fig = render(&cfg).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(fig.format(), Format::Svg, "{name}");
        let svg = svg_text(&fig);
        assert_xmlish(svg, name);
        let escaped = title.replace('&', "&amp;").replace('\'', "&apos;");
        assert!(
            svg.contains(title) || svg.contains(&escaped),
            "{name}: SVG lacks the title text {title:?}"
        );
        assert!(
            svg.contains(r#"width="1200""#) && svg.contains(r#"height="800""#),
            "{name}"
        );
    }
}

#[test]
fn the_blank_check_detects_a_blank_image() {
    // Guards against a vacuous "not blank" test: white and grey-only images fail it.
    let white = image::RgbImage::from_pixel(1200, 800, image::Rgb([255, 255, 255]));
    assert_eq!(coloured_pixels_in_plot_area(&white), 0);
    let grey = image::RgbImage::from_pixel(1200, 800, image::Rgb([200, 200, 200]));
    assert_eq!(coloured_pixels_in_plot_area(&grey), 0);
}

#[test]
fn rendering_is_deterministic() {
    for (name, render, _) in cases() {
        for format in [Format::Png, Format::Svg] {
            let cfg = FigureConfig::with_format(format);
            assert_eq!(
                render(&cfg).unwrap(),
                render(&cfg).unwrap(),
                "{name} {format:?}"
            );
        }
    }
}

#[test]
fn report_fit_figure_shows_the_report_line_and_outlier_labels() {
    // ARL-MR-524, Data Set 2 without observations 3 and 4: y = 9.76x + 88.77.
    let (plot, fit) = report_fit_plot();
    assert_eq!(fit.n, 10);
    assert!((fit.b1 - 9.76).abs() < tol::REPORT_COEF, "slope {}", fit.b1);
    assert!(
        (fit.b0 - 88.77).abs() < tol::REPORT_COEF,
        "intercept {}",
        fit.b0
    );
    let fig = plot
        .render(&FigureConfig::with_format(Format::Svg))
        .unwrap();
    let svg = svg_text(&fig);
    assert!(
        svg.contains("y = 9.762 x + 88.77"),
        "equation in the legend"
    );
    assert!(svg.contains("R² = 0.998"), "R² in the legend");
    assert!(svg.contains("Observations in the fit (n = 10)"));
    assert!(svg.contains("Removed from the fit"));
    assert!(svg.contains("95% confidence band of the mean"));
    assert!(svg.contains("95% prediction band"));
    assert!(
        svg.contains("Average output over a spin cycle (bits)"),
        "y axis label"
    );
    assert!(has_text(svg, "cos θm"), "x axis label");
    for obs in ["3", "4"] {
        assert!(has_text(svg, obs), "label {obs}");
    }
    // Only the removed points are labelled: no other observation number appears.
    for obs in ["1", "2", "5", "6", "7", "8", "9", "10", "11", "12"] {
        assert!(!has_text(svg, obs), "unexpected label {obs}");
    }
}

#[test]
fn residual_figures_label_the_report_outlier() {
    // The report identifies observation 3 of Data Set 1 as the outlier (Figure 1).
    let plot = report_residual_plot();
    let flagged: Vec<usize> = plot
        .points
        .iter()
        .filter(|p| p.flagged)
        .map(|p| p.obs)
        .collect();
    assert_eq!(flagged, [3]);
    let cfg = FigureConfig::with_format(Format::Svg);
    for fig in [
        plot.render_vs_observation(&cfg).unwrap(),
        plot.render_qq(&cfg).unwrap(),
    ] {
        let svg = svg_text(&fig);
        assert!(has_text(svg, "3"), "obs 3 labelled");
    }
    let svg = plot.render_vs_x(&cfg).unwrap();
    assert!(svg_text(&svg).contains("±2σ  (σ = 0.531 bits)"));
}

#[test]
fn influence_thresholds_are_4_over_n_and_2p_over_n() {
    let plot = report_influence_plot();
    let cfg = FigureConfig::with_format(Format::Svg);
    let cooks = plot.render_cooks(&cfg).unwrap();
    assert!(svg_text(&cooks).contains("4/n = 0.400  (n = 10)"));
    let lev = plot.render_leverage(&cfg).unwrap();
    assert!(svg_text(&lev).contains("2p/n = 0.400  (p = 2, n = 10)"));
}

#[test]
fn blom_quantiles_match_an_independent_reference() {
    // Python 3: [NormalDist().inv_cdf((k - 0.375) / (10 + 0.25)) for k in range(1, 11)]
    let want = [
        -1.5466352714,
        -1.0004905456,
        -0.6554235052,
        -0.3754617702,
        -0.1225808439,
        0.1225808439,
        0.3754617702,
        0.6554235052,
        1.0004905456,
        1.5466352714,
    ];
    let got = magsonde_plot::blom_normal_quantiles(10);
    assert_eq!(got.len(), 10);
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < tol::QUANTILE, "{g} vs {w}");
    }
    assert_eq!(magsonde_plot::blom_normal_quantiles(1), [0.0]);
    assert!(magsonde_plot::blom_normal_quantiles(0).is_empty());
}

#[test]
fn non_finite_points_are_skipped_and_noted() {
    let (mut plot, _) = report_fit_plot();
    plot.points[0].y = f64::NAN;
    plot.points[1].x = f64::INFINITY;
    let fig = plot
        .render(&FigureConfig::with_format(Format::Svg))
        .unwrap();
    assert!(svg_text(&fig).contains("2 observations with non-finite values omitted"));
    let png = plot.render(&FigureConfig::default()).unwrap();
    assert!(coloured_pixels_in_plot_area(&decode(&png)) >= tol::MIN_DRAWN_PIXELS);
}

/// The dot plot names its rows on the vertical axis (first at the top) and
/// draws no numeric tick there; the value axis has numeric ticks.
#[test]
fn dot_plot_names_the_categories_on_the_axis() {
    let fig = dot_plot()
        .render(&FigureConfig::with_format(Format::Svg))
        .unwrap();
    let svg = svg_text(&fig);
    let texts = svg_texts(svg);
    let pos = |name: &str| {
        texts
            .iter()
            .position(|t| t == name)
            .unwrap_or_else(|| panic!("`{name}` is not a text of the figure"))
    };
    let names = ["report table 2", "D-optimal N=12", "A-optimal N=12"];
    for n in names {
        pos(n);
    }
    // The y attribute of each name's <text>: the first category is highest.
    let y_of = |name: &str| -> f64 {
        svg.split("<text")
            .skip(1)
            .find_map(|t| {
                let (attrs, rest) = t.split_once('>')?;
                let content = rest.split("</text>").next()?.trim();
                (content == name).then(|| {
                    let y = attrs.split(" y=\"").nth(1)?;
                    y[..y.find('"')?].parse::<f64>().ok()
                })?
            })
            .unwrap_or_else(|| panic!("no y for `{name}`"))
    };
    let ys: Vec<f64> = names.iter().map(|n| y_of(n)).collect();
    assert!(ys[0] < ys[1] && ys[1] < ys[2], "rows top to bottom: {ys:?}");
    assert!(has_text(svg, "Design"));
    assert!(
        texts.iter().filter(|t| t.parse::<f64>().is_ok()).count() >= 3,
        "numeric ticks on the value axis: {texts:?}"
    );
}

/// `CurveStyle::Distinct` draws every analytic curve with markers along it (one marker
/// shape each) and alternating line styles: its SVG has more drawn elements than the
/// dashed default's, and one more legend glyph per curve.
#[test]
fn distinct_curves_add_markers_to_every_curve() {
    let svg = |style: CurveStyle| {
        let mut p = sweep_plot();
        p.curve_style = style;
        let cfg = FigureConfig {
            format: Format::Svg,
            ..FigureConfig::default()
        };
        match p.render(&cfg).unwrap() {
            Figure::Svg(text) => text,
            other => panic!("expected SVG, got {:?}", other.format()),
        }
    };
    let count = |s: &str| {
        s.matches("<polygon").count()
            + s.matches("<rect").count()
            + s.matches("<line").count()
            + s.matches("<circle").count()
    };
    let (dashed, distinct) = (svg(CurveStyle::Dashed), svg(CurveStyle::Distinct));
    let curves = sweep_plot().analytic.len();
    assert!(curves >= 1);
    // Six markers per curve on the plot, one in the legend.
    assert!(
        count(&distinct) >= count(&dashed) + 7 * curves,
        "{} elements with distinct curves, {} dashed, {curves} curves",
        count(&distinct),
        count(&dashed)
    );
}
