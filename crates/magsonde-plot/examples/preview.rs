//! Renders every figure with sample data (report tables and synthetic Monte Carlo
//! data) into a directory, as PNG and SVG, for visual inspection.
//!
//! ```text
//! cargo run -p magsonde-plot --example preview -- /tmp/plot-preview
//! ```

#[path = "../tests/common/mod.rs"]
#[allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "the integration tests' sample data, shared with them"
)]
mod common;

use magsonde_plot::{Figure, FigureConfig, Format};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "/tmp/plot-preview".to_string());
    std::fs::create_dir_all(&dir)?;
    for (name, fig) in common::all_figures(&FigureConfig::default())? {
        write(&dir, &name, &fig)?;
    }
    for (name, fig) in common::all_figures(&FigureConfig::with_format(Format::Svg))? {
        write(&dir, &name, &fig)?;
    }
    let small = FigureConfig {
        width: 800,
        height: 600,
        ..FigureConfig::default()
    };
    for (name, fig) in common::all_figures(&small)? {
        write(&dir, &format!("{name}_800x600"), &fig)?;
    }
    println!("wrote figures to {dir}");
    Ok(())
}

fn write(dir: &str, name: &str, fig: &Figure) -> std::io::Result<()> {
    let path = format!("{dir}/{name}.{}", fig.format().extension());
    std::fs::write(path, fig.as_bytes())
}
