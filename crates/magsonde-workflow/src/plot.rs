//! `magsonde plot`: the Monte Carlo figures of a finished run redrawn from
//! its files, without rerunning it.
//!
//! Inputs, in the run directory:
//! - `summary.json` (required): estimators, sweep points with their filter
//!   gain, and the summary rows (means, Monte Carlo errors, quantiles, truths);
//! - `scenario.resolved.toml` (required): the order and scale of the swept
//!   parameters and the sensor's roll-off (for the analog curve);
//! - `figures/histograms.json` (written by the run with its figures): the
//!   binned estimates of the distribution figures. Without it the histograms
//!   are rebuilt from `trials.csv` (with the same cap and bins as the run);
//!   with neither, only the sweep figures are drawn and the monitor hears so.
//!
//! A missing or garbled input file is bad input; the message names the file
//! and what was expected.

use std::path::{Path, PathBuf};

use magsonde_mc::files::{
    FIGURES_DIR, HISTOGRAMS_FILE, HistogramFile, MC_HIST_CAP, MC_MAX_POINTS, RunSummary,
};
use magsonde_mc::scenario::Scenario;
use magsonde_mc::sweep::PointParams;
use magsonde_report::figures::{McFigureConfig, McInputs, SweepMeta, mc_figures};

use crate::error::{Error, Result};
use crate::figures::Album;
use crate::monitor::Monitor;
use crate::store::Store;

fn bad(path: &Path, expected: &str, e: impl std::fmt::Display) -> Error {
    Error::input(format!("{}: {expected}: {e}", path.display()))
}

fn read_required(store: &dyn Store, path: &Path, what: &str) -> Result<String> {
    if !store.is_file(path) {
        return Err(Error::input(format!(
            "{} is missing: expected {what}",
            path.display()
        )));
    }
    store.read_text(path)
}

/// Read everything the Monte Carlo figures of `run_dir` are drawn from.
///
/// # Errors
/// Bad input for a missing or garbled summary.json, scenario.resolved.toml,
/// figures/histograms.json or trials.csv.
pub fn load(store: &dyn Store, monitor: &dyn Monitor, run_dir: &Path) -> Result<McInputs> {
    let spath = run_dir.join("summary.json");
    let text = read_required(store, &spath, "the summary.json written by `magsonde run`")?;
    let summary: RunSummary = serde_json::from_str(&text).map_err(|e| {
        bad(
            &spath,
            "expected the summary.json written by `magsonde run`",
            e,
        )
    })?;
    let rpath = run_dir.join("scenario.resolved.toml");
    let rtext = read_required(
        store,
        &rpath,
        "the scenario.resolved.toml written by `magsonde run`",
    )?;
    let sc = Scenario::parse(&rpath.display().to_string(), &rtext).map_err(Error::input)?;
    let point_params = sc
        .points()
        .map_err(Error::input)?
        .iter()
        .map(|(_, p)| PointParams::of(p))
        .collect();
    Ok(McInputs {
        summary,
        sweep: SweepMeta::from_scenario(&sc, point_params),
        histograms: histograms(store, monitor, run_dir)?,
    })
}

/// The histogram data: histograms.json, else rebuilt from trials.csv, else
/// none.
fn histograms(
    store: &dyn Store,
    monitor: &dyn Monitor,
    run_dir: &Path,
) -> Result<Option<HistogramFile>> {
    let hpath = run_dir.join(FIGURES_DIR).join(HISTOGRAMS_FILE);
    let tpath = run_dir.join("trials.csv");
    if store.is_file(&hpath) {
        let expected = "expected the histograms.json written by `magsonde run`";
        let h = HistogramFile::parse(&store.read_text(&hpath)?)
            .map_err(|e| bad(&hpath, expected, e))?;
        return Ok(Some(h));
    }
    if !store.is_file(&tpath) {
        monitor.note(&format!(
            "note: neither {} nor {} exists: the distribution figures cannot be redrawn; drawing the sweep figures only",
            hpath.display(),
            tpath.display()
        ));
        return Ok(None);
    }
    monitor.note(&format!(
        "note: {} not found; rebuilding the histograms from {} (first {MC_HIST_CAP} trials of the first {MC_MAX_POINTS} sweep points)",
        hpath.display(),
        tpath.display()
    ));
    let expected = "expected trials.csv written by `magsonde run` \
                    (sweep_point,trial,estimator,quantity,estimate,ci_low,ci_high)";
    let f = store
        .open_read(&tpath)
        .map_err(|e| bad(&tpath, expected, e))?;
    Ok(Some(
        HistogramFile::from_trials_csv(f).map_err(|e| bad(&tpath, expected, e))?,
    ))
}

/// Draw the Monte Carlo figures of `run_dir` into `out`; returns the paths.
///
/// # Errors
/// Bad input for a path that is not a run directory, and as [`load`];
/// runtime errors for drawing and storage failures.
pub fn draw(
    store: &dyn Store,
    monitor: &dyn Monitor,
    run_dir: &Path,
    out: &Path,
    cfg: &McFigureConfig,
) -> Result<Vec<PathBuf>> {
    if !store.is_dir(run_dir) {
        return Err(Error::input(format!(
            "{} is not a directory: expected the output directory of `magsonde run`",
            run_dir.display()
        )));
    }
    let inputs = load(store, monitor, run_dir)?;
    Album::new().render_into(store, out, || mc_figures(&inputs, cfg))
}
