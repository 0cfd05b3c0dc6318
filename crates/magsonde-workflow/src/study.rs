//! `magsonde study`: the discrepancy study, end to end. It is also what
//! `magsonde` with no arguments runs.
//!
//! ARL-MR-524 found, for the same magnetometer, Sf ≈ 82.0 from the average line
//! and 69.5 from the peak-to-peak line (data set 2; −80.9 and 65.8 for data set
//! 4), guessed that the sensor's bandwidth is too low for the spin rate, and
//! asked for a frequency experiment. The study answers with quantified
//! hypotheses, their signatures, and what the report's own data can and cannot
//! tell apart. It writes, in its directory, all atomically:
//!
//! - `report.md`: every conclusion with its numbers and uncertainties, every
//!   figure linked by a relative path, and `report.html`, the same with the
//!   figures embedded;
//! - `report-figures/`: the calibration figures (line of best fit, residuals,
//!   Q–Q, influence) of the report's four data sets with the report's choices;
//! - `hypotheses/<scenario>/`: the Monte Carlo run of each embedded
//!   `scenarios/discrepancy/*.toml` ([`crate::run::run_scenario`]);
//! - `frequency/`: the phase-lag figure of the frequency experiment and its
//!   table (`phase-lag.csv`).
//!
//! The results are computed by `magsonde_study::discrepancy` and rendered by
//! `magsonde_report::study`. No value in any output is NaN: an undefined
//! number prints as "—".

use std::path::{Path, PathBuf};

use magsonde_plot::Format;
use magsonde_report::figures::{CalFigureConfig, calibration_figures};
use magsonde_report::html::HtmlReport;
use magsonde_report::study::{
    PhaseLagLinks, RunLinks, StudyDocument, lag_figure_cutoff, markdown, phase_lag_csv,
    phase_lag_figure, results_json,
};
use magsonde_study::discrepancy::{
    self, Hypothesis, HypothesisRun, LagPoint, Reproduction, TrialPolicy,
};
use magsonde_study::options::{Opt, OptionError};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::figures::{Album, link};
use crate::monitor::Monitor;
use crate::run::{RunOutcome, RunSettings, Workers, run_scenario, thread_pool};
use crate::store::{Store, write_text};

/// What the study runs and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StudyConfig {
    /// Trials per hypothesis scenario: the quick study, the scenarios' own,
    /// or a fixed number.
    pub trials: TrialPolicy,
    /// Output directory.
    pub out: PathBuf,
    /// Figure format.
    pub format: Format,
    /// Worker threads (`None`: all cores). Results do not depend on it.
    pub threads: Option<usize>,
}

/// A hypothesis run with its directory and figure links (relative to the
/// study's directory).
struct LinkedRun {
    run: HypothesisRun,
    dir: String,
    figures: Vec<String>,
}

/// What a study hands back besides the files it wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StudyOutcome {
    /// The path of report.md.
    pub report: PathBuf,
    /// The study's results as JSON, the document report.html embeds.
    pub results_json: String,
}

/// Run the discrepancy study into `cfg.out`.
///
/// # Errors
/// Runtime errors for a computation, drawing or storage failure; bad input
/// for a fixed count of 0 trials and for a hypothesis scenario its
/// validation rejects.
pub fn run(store: &dyn Store, monitor: &dyn Monitor, cfg: &StudyConfig) -> Result<StudyOutcome> {
    if cfg.trials == TrialPolicy::Fixed(0) {
        return Err(Error::input(OptionError::invalid(
            Opt::Trials,
            0,
            "at least 1 trial",
        )));
    }
    let out = &cfg.out;
    store.ensure_dir(out)?;
    let mut album = Album::new();

    monitor.step("reproducing the report's four calibrations");
    let rep = discrepancy::reproduce().map_err(Error::runtime)?;
    let case_figures = reproduction_figures(store, &mut album, &rep, cfg)?;

    monitor.step("inverse fits of data sets 2 and 4");
    let inverse = discrepancy::inverse_fits(&rep).map_err(Error::runtime)?;

    let runs = hypotheses(store, monitor, &mut album, cfg)?;
    monitor.step("hypotheses done");

    let lag = phase_lag(store, monitor, &mut album, &runs, cfg)?;

    let run_links: Vec<RunLinks<'_>> = runs
        .iter()
        .map(|r| RunLinks {
            run: &r.run,
            dir: &r.dir,
            figures: &r.figures,
        })
        .collect();
    let doc = StudyDocument {
        full: cfg.trials == TrialPolicy::Full,
        trials: cfg.trials,
        reproduction: &rep,
        case_figures: &case_figures,
        inverse: &inverse,
        runs: &run_links,
        phase_lag: lag.as_ref().map(|(lags, figure, table)| PhaseLagLinks {
            lags,
            figure,
            table,
        }),
    };
    let md = markdown(&doc);
    let path = out.join("report.md");
    write_text(store, &path, &md)?;
    let json = results_json(&doc).map_err(Error::runtime)?;
    album.write_html_report(
        store,
        out,
        &HtmlReport {
            title: "Why do the two scale factors of ARL-MR-524 disagree?",
            markdown: &md,
            results_json: &json,
            inputs_hash: &discrepancy::inputs_hash(),
        },
    )?;
    monitor.step("done");
    Ok(StudyOutcome {
        report: path,
        results_json: json,
    })
}

/// The calibration figures of the report's four data sets, written into
/// `report-figures/`; their links per case.
fn reproduction_figures(
    store: &dyn Store,
    album: &mut Album,
    rep: &Reproduction,
    cfg: &StudyConfig,
) -> Result<Vec<Vec<String>>> {
    let fig_dir = cfg.out.join("report-figures");
    let cal_cfg = CalFigureConfig {
        format: cfg.format,
        ..CalFigureConfig::default()
    };
    let mut case_figures = Vec::with_capacity(rep.report.len());
    for case in &rep.report {
        let name = format!("{} {}", case.label, case.choice);
        let figs = album.render_into(store, &fig_dir, || {
            calibration_figures(&case.cal, &name, &cal_cfg)
        })?;
        case_figures.push(figs.iter().map(|p| link(&cfg.out, p)).collect());
    }
    Ok(case_figures)
}

/// Every hypothesis scenario at once on one pool; the results (and so every
/// file) do not depend on the thread count or the order.
fn hypotheses(
    store: &dyn Store,
    monitor: &dyn Monitor,
    album: &mut Album,
    cfg: &StudyConfig,
) -> Result<Vec<LinkedRun>> {
    let out = &cfg.out;
    let scenarios = discrepancy::hypothesis_scenarios(cfg.trials).map_err(Error::runtime)?;
    for (hypothesis, scenario) in &scenarios {
        monitor.step(&format!(
            "hypothesis {}: {} sweep point(s), {} trials each",
            hypothesis.stem(),
            scenario
                .sweep
                .as_ref()
                .map_or(1, magsonde_mc::sweep::Sweep::len),
            scenario.monte_carlo.trials
        ));
    }
    let settings = RunSettings {
        workers: Workers::CurrentPool,
        progress: false,
        figures: Some(cfg.format),
        distributions: false,
    };
    let dir_of = |h: Hypothesis| out.join("hypotheses").join(h.stem());
    let outcomes: Vec<Result<RunOutcome>> = thread_pool(cfg.threads)?.install(|| {
        scenarios
            .par_iter()
            .map(|(h, sc)| run_scenario(store, monitor, sc, &dir_of(*h), &settings))
            .collect()
    });
    let mut runs = Vec::with_capacity(scenarios.len());
    for ((hypothesis, scenario), outcome) in scenarios.into_iter().zip(outcomes) {
        let outcome = outcome?;
        let figures = outcome.figures.iter().map(|p| link(out, p)).collect();
        album.extend(outcome.album);
        runs.push(LinkedRun {
            dir: link(out, &dir_of(hypothesis)),
            figures,
            run: HypothesisRun {
                hypothesis,
                scenario,
                result: outcome.result,
            },
        });
    }
    Ok(runs)
}

/// The frequency experiment's phase lag, when the roll-off sweep ran: the
/// points, the figure's link and the table's link.
fn phase_lag(
    store: &dyn Store,
    monitor: &dyn Monitor,
    album: &mut Album,
    runs: &[LinkedRun],
    cfg: &StudyConfig,
) -> Result<Option<(Vec<LagPoint>, String, String)>> {
    let Some(linked) = runs
        .iter()
        .find(|r| r.run.hypothesis == Hypothesis::FrequencyRolloff)
    else {
        return Ok(None);
    };
    monitor.step("phase-lag experiment");
    let run = &linked.run;
    let lags = discrepancy::phase_lag(&run.scenario).map_err(Error::runtime)?;
    let dir = cfg.out.join("frequency");
    let fig = album.render_into(store, &dir, || {
        Ok(vec![phase_lag_figure(
            &lags,
            lag_figure_cutoff(run),
            cfg.format,
        )?])
    })?;
    let csv_path = dir.join("phase-lag.csv");
    write_text(store, &csv_path, &phase_lag_csv(&lags))?;
    let figure = link(&cfg.out, first(&fig)?);
    Ok(Some((lags, figure, link(&cfg.out, &csv_path))))
}

/// The first of the figures just written.
fn first(paths: &[PathBuf]) -> Result<&Path> {
    paths
        .first()
        .map(PathBuf::as_path)
        .ok_or_else(|| Error::runtime("the phase-lag figure was not drawn"))
}
