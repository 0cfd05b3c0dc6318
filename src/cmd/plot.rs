//! `magsonde plot <run-dir> [--format png|svg] [--out DIR] [--log-x] [--log-y]`:
//! redraw the Monte Carlo figures of a finished run without rerunning it
//! ([`magsonde_workflow::plot`] lists the files it reads).

use std::path::PathBuf;

use magsonde_mc::files::FIGURES_DIR;
use magsonde_report::figures::McFigureConfig;
use magsonde_workflow::plot::draw;

use crate::console::{self, Console, ConsoleConfig};
use crate::error::CliResult;
use crate::io::Disk;
use crate::plots::FigureFormat;

/// Arguments of `magsonde plot`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Figures (docs/plots.md): for each of the first 8 sweep points and each estimator \
dist-sf-{estimator}-p{point:03} and dist-ratio-{estimator}-p{point:03} (histograms of \
the first 100000 trials); with a sweep, sweep-ratio, sweep-sf-average and \
sweep-sf-amplitude against the first swept parameter (error bars ±2·mc_se_mean, \
2.5–97.5 % bands). A log-scale sweep gets a log x axis automatically.")]
pub struct PlotArgs {
    /// Directory written by `magsonde run` (with summary.json).
    pub run_dir: PathBuf,
    /// Figure format.
    #[arg(long, value_enum, default_value_t = FigureFormat::Png)]
    pub format: FigureFormat,
    /// Output directory [default: <run-dir>/figures].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Logarithmic x axis on the sweep figures (automatic for scale = "log").
    #[arg(long)]
    pub log_x: bool,
    /// Logarithmic y axis on the sweep figures.
    #[arg(long)]
    pub log_y: bool,
}

/// Run `magsonde plot`.
pub fn run(args: &PlotArgs) -> CliResult {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run_dir.join(FIGURES_DIR));
    let cfg = McFigureConfig {
        format: args.format.into(),
        log_x: args.log_x,
        log_y: args.log_y,
    };
    let console = Console::new(ConsoleConfig { chatty: true });
    let paths = draw(&Disk, &console, &args.run_dir, &out, &cfg)?;
    console::out(format_args!(
        "wrote {} figures to {}\n",
        paths.len(),
        out.display()
    ))
}
