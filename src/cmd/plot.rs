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
use crate::io;
use crate::plots::{FigureFormat, render_into};
use magsonde_mc::files::{
    HISTOGRAMS_FORMAT, HISTOGRAMS_VERSION, HistogramCollector, HistogramFile, MC_HIST_CAP,
    MC_MAX_POINTS, RunSummary,
};
use magsonde_report::figures::{McFigureConfig, McInputs, SweepMeta, mc_figures};

/// Name of the histogram file inside the figure folder of a run.
pub const HISTOGRAMS_FILE: &str = "histograms.json";

/// Name of the figure folder inside a run directory.
pub const FIGURES_DIR: &str = "figures";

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
    io::read_text(path)
}

/// Rebuild the histograms from trials.csv (same cap, points and bins as `run`).
fn histograms_from_trials(path: &Path) -> CliResult<HistogramFile> {
    let expected = "expected trials.csv written by `magsonde run` \
                    (sweep_point,trial,estimator,quantity,estimate,ci_low,ci_high)";
    let mut rdr = csv::Reader::from_path(path).map_err(|e| bad(path, expected, e))?;
    let headers = rdr.headers().map_err(|e| bad(path, expected, e))?.clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| bad(path, expected, format!("no column `{name}`")))
    };
    let (ip, ie, iq, iv) = (
        col("sweep_point")?,
        col("estimator")?,
        col("quantity")?,
        col("estimate")?,
    );
    let mut coll = HistogramCollector::new();
    for (line, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| bad(path, expected, e))?;
        let at = |i: usize| rec.get(i).unwrap_or("");
        let point: usize = at(ip).parse().map_err(|e| {
            bad(
                path,
                expected,
                format!("line {}: sweep_point `{}`: {e}", line + 2, at(ip)),
            )
        })?;
        if !HistogramCollector::wants(point, at(iq)) {
            continue;
        }
        let v = at(iv);
        let value = if v.is_empty() {
            None
        } else {
            Some(v.parse::<f64>().map_err(|e| {
                bad(
                    path,
                    expected,
                    format!("line {}: estimate `{v}`: {e}", line + 2),
                )
            })?)
        };
        coll.push(point, at(ie), at(iq), value);
    }
    Ok(coll.finish())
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
        let h: HistogramFile =
            serde_json::from_str(&io::read_text(&hpath)?).map_err(|e| bad(&hpath, expected, e))?;
        if h.format != HISTOGRAMS_FORMAT || h.version != HISTOGRAMS_VERSION {
            return Err(bad(
                &hpath,
                expected,
                format!(
                    "format `{}` version {}, expected `{HISTOGRAMS_FORMAT}` version {HISTOGRAMS_VERSION}",
                    h.format, h.version
                ),
            ));
        }
        for s in &h.histograms {
            let ok = s.edges.len() == s.counts.len() + 1
                && s.edges.iter().all(|e| e.is_finite())
                && s.edges.windows(2).all(|w| w[1] > w[0]);
            if !ok {
                return Err(bad(
                    &hpath,
                    expected,
                    format!(
                        "histogram of point {} {} {}: edges must be finite, increasing and one more than counts",
                        s.sweep_point, s.estimator, s.quantity
                    ),
                ));
            }
        }
        Some(h)
    } else if tpath.is_file() {
        eprintln!(
            "note: {} not found; rebuilding the histograms from {} (first {MC_HIST_CAP} trials of the first {MC_MAX_POINTS} sweep points)",
            hpath.display(),
            tpath.display()
        );
        Some(histograms_from_trials(&tpath)?)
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
    render_into(out, || mc_figures(&inputs, cfg))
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
