//! The `--format` argument of the figure-drawing commands.

use magsonde_plot::Format;

/// Figure file format, as given on the command line (`--format png|svg`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum FigureFormat {
    /// PNG, 1200×800 pixels.
    #[default]
    Png,
    /// SVG, 1200×800 user units; text stays text.
    Svg,
}

impl From<FigureFormat> for Format {
    fn from(f: FigureFormat) -> Self {
        match f {
            FigureFormat::Png => Format::Png,
            FigureFormat::Svg => Format::Svg,
        }
    }
}
