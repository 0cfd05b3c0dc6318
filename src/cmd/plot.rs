//! `magsonde plot <run-dir> [--format png|svg] [--out DIR] [--log-x] [--log-y]`:
//! redraw the Monte Carlo figures of a finished run without rerunning it.
//!
//! Inputs, in the run directory written by `magsonde run`:
//! - `summary.json` (required): estimators, sweep points with their filter
//!   gain, and the summary rows (means, Monte Carlo errors, quantiles, truths);
//! - `scenario.resolved.toml` (required): the order and scale of the swept
//!   parameters and the sensor's roll-off (for the analog curve);
//! - `figures/histograms.json` (written by `run` with its figures): the binned
//!   estimates of the distribution figures. Without it the histograms are
//!   rebuilt from `trials.csv` (with the same cap and bins as `run`); with
//!   neither, only the sweep figures are drawn and stderr says so.
//!
//! A missing or garbled input file is bad input (exit 2); the message names
//! the file and what was expected.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use magsonde_mc::scenario::Scenario;
use magsonde_mc::sweep::PointParams;

use crate::error::{CliError, CliResult};
use crate::io::{self, Disk};
use crate::plots::FigureFormat;
use magsonde_mc::files::{HistogramFile, MC_HIST_CAP, MC_MAX_POINTS, RunSummary};
use magsonde_report::figures::{McFigureConfig, McInputs, SweepMeta, mc_figures};
use magsonde_workflow::figures::Album;

pub use magsonde_mc::files::{FIGURES_DIR, HISTOGRAMS_FILE};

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

fn bad(path: &Path, expected: &str, e: impl std::fmt::Display) -> CliError {
    CliError::input(anyhow!("{}: {expected}: {e}", path.display()))
}

fn read_required(path: &Path, what: &str) -> CliResult<String> {
    if !path.is_file() {
        return Err(CliError::input(anyhow!(
            "{} is missing: expected {what}",
            path.display()
        )));
    }
    Ok(io::read_text(path)?)
}

/// Read everything the Monte Carlo figures of `run_dir` are drawn from.
///
/// # Errors
/// Bad input (exit 2) for a missing or garbled summary.json,
/// scenario.resolved.toml, figures/histograms.json or trials.csv.
pub fn load(run_dir: &Path) -> CliResult<McInputs> {
    let spath = run_dir.join("summary.json");
    let text = read_required(&spath, "the summary.json written by `magsonde run`")?;
    let summary: RunSummary = serde_json::from_str(&text).map_err(|e| {
        bad(
            &spath,
            "expected the summary.json written by `magsonde run`",
            e,
        )
    })?;
    let rpath = run_dir.join("scenario.resolved.toml");
    let rtext = read_required(
        &rpath,
        "the scenario.resolved.toml written by `magsonde run`",
    )?;
    let sc = Scenario::parse(&rpath.display().to_string(), &rtext).map_err(CliError::input)?;
    let point_params = sc
        .points()
        .map_err(CliError::input)?
        .iter()
        .map(|(_, p)| PointParams::of(p))
        .collect();
    let hpath = run_dir.join(FIGURES_DIR).join(HISTOGRAMS_FILE);
    let tpath = run_dir.join("trials.csv");
    let histograms = if hpath.is_file() {
        let expected = "expected the histograms.json written by `magsonde run`";
        let h =
            HistogramFile::parse(&io::read_text(&hpath)?).map_err(|e| bad(&hpath, expected, e))?;
        Some(h)
    } else if tpath.is_file() {
        eprintln!(
            "note: {} not found; rebuilding the histograms from {} (first {MC_HIST_CAP} trials of the first {MC_MAX_POINTS} sweep points)",
            hpath.display(),
            tpath.display()
        );
        let expected = "expected trials.csv written by `magsonde run` \
                        (sweep_point,trial,estimator,quantity,estimate,ci_low,ci_high)";
        let f = std::fs::File::open(&tpath).map_err(|e| bad(&tpath, expected, e))?;
        Some(HistogramFile::from_trials_csv(f).map_err(|e| bad(&tpath, expected, e))?)
    } else {
        eprintln!(
            "note: neither {} nor {} exists: the distribution figures cannot be redrawn; drawing the sweep figures only",
            hpath.display(),
            tpath.display()
        );
        None
    };
    Ok(McInputs {
        summary,
        sweep: SweepMeta::from_scenario(&sc, point_params),
        histograms,
    })
}

/// Draw the Monte Carlo figures of `run_dir` into `out`; returns the paths.
///
/// # Errors
/// As [`load`] and [`mc_figures`].
pub fn draw(run_dir: &Path, out: &Path, cfg: &McFigureConfig) -> CliResult<Vec<PathBuf>> {
    let inputs = load(run_dir)?;
    Ok(Album::new().render_into(&Disk, out, || mc_figures(&inputs, cfg))?)
}

/// Run `magsonde plot`.
pub fn run(args: &PlotArgs) -> CliResult {
    if !args.run_dir.is_dir() {
        return Err(CliError::input(anyhow!(
            "{} is not a directory: expected the output directory of `magsonde run`",
            args.run_dir.display()
        )));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run_dir.join(FIGURES_DIR));
    let cfg = McFigureConfig {
        format: args.format.into(),
        log_x: args.log_x,
        log_y: args.log_y,
    };
    let paths = draw(&args.run_dir, &out, &cfg)?;
    println!("wrote {} figures to {}", paths.len(), out.display());
    Ok(())
}
