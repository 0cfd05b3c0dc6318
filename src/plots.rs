//! Figure files: the `--format` argument and writing the figures that
//! `magsonde_report::figures` renders in memory.

use std::path::{Path, PathBuf};

use magsonde_plot::Format;
use magsonde_report::figures::Rendered;

use crate::error::{CliError, CliResult};
use crate::io;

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

/// Write rendered figures into `dir` (created if needed), each atomically to
/// `{stem}.{ext}`; returns the paths in order.
pub fn write_figures(dir: &Path, figures: &[Rendered]) -> CliResult<Vec<PathBuf>> {
    io::ensure_dir(dir)?;
    figures
        .iter()
        .map(|f| {
            let path = dir.join(f.file_name());
            io::write_atomic(&path, |w| {
                w.write_all(f.figure.as_bytes())?;
                Ok(())
            })?;
            Ok(path)
        })
        .collect()
}

/// Render with `render`, a drawing failure being a runtime error (exit 1),
/// then write the figures into `dir`.
pub fn render_into<F>(dir: &Path, render: F) -> CliResult<Vec<PathBuf>>
where
    F: FnOnce() -> magsonde_report::Result<Vec<Rendered>>,
{
    let figures = render().map_err(CliError::runtime)?;
    write_figures(dir, &figures)
}
