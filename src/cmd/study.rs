//! `magsonde study [--full] [--out DIR] [--format png|svg] [--quiet] [--threads T]`:
//! the discrepancy study. It is also what `magsonde` with no arguments runs.
//!
//! ARL-MR-524 found, for the same magnetometer, Sf ≈ 82.0 from the average line
//! and 69.5 from the peak-to-peak line (data set 2; −80.9 and 65.8 for data set
//! 4), guessed that the sensor's bandwidth is too low for the spin rate, and
//! asked for a frequency experiment. The study answers with quantified
//! hypotheses, their signatures, and what the report's own data can and cannot
//! tell apart. It writes, in `DIR` (default `out/`), all atomically:
//!
//! - `report.md`: every conclusion with its numbers and uncertainties, every
//!   figure linked by a relative path;
//! - `report-figures/`: the calibration figures (line of best fit, residuals,
//!   Q–Q, influence) of the report's four data sets with the report's choices;
//! - `hypotheses/<scenario>/`: the Monte Carlo run of each embedded
//!   `scenarios/discrepancy/*.toml` (summary.json, summary.csv,
//!   scenario.resolved.toml, `figures/` with the sweep figures);
//! - `frequency/`: the phase-lag figure of the frequency experiment and its
//!   table (`phase-lag.csv`).
//!
//! Sections of report.md:
//! 1. **Reproducing the report**: the four tables calibrated with the
//!    report's outlier choices and with the iterative Bonferroni policy, and the
//!    printed-vs-computed differences.
//! 2. **Inverse fits**: for data sets 2 and 4, what each candidate explanation
//!    would need (its parameter, with a 95 % interval) to produce the observed
//!    ratio, and which explanations one spin rate cannot tell apart.
//! 3. **Hypothesis Monte Carlo**: per scenario, the ratio over its sweep with
//!    Monte Carlo standard errors.
//! 4. **The frequency experiment**: the fitted cut-off from the simulated
//!    roll-off sweep, the signatures of roll-off, mount error and sampling, and
//!    the phase lag of a first-order sensor against atan(f/fc).
//!
//! The quick study (the default) runs every scenario with
//! `min(own trials, magsonde_study::discrepancy::QUICK_TRIALS)` trials; `--full` with the scenarios' own.
//! No value in any output is NaN: an undefined number prints as "—".
//!
//! The results are computed by `magsonde_study::discrepancy` and rendered by
//! `magsonde_report::study`; this module runs the scenarios through
//! [`run_scenario`] and writes the files.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::anyhow;
use magsonde_report::figures::{CalFigureConfig, calibration_figures};
use magsonde_report::study::{
    PhaseLagLinks, RunLinks, StudyDocument, lag_figure_cutoff, markdown, phase_lag_csv,
    phase_lag_figure, results_json,
};
use magsonde_study::discrepancy::{self, Hypothesis, HypothesisRun, TrialPolicy};

use rayon::prelude::*;

use crate::cmd::run::{RunOutcome, RunSettings, Workers, run_scenario, thread_pool};
use crate::error::{CliError, CliResult};
use crate::io;
use crate::plots::{FigureFormat, link, render_into, write_html_report};
use magsonde_report::html::HtmlReport;

/// Arguments of `magsonde study`.
#[derive(Debug, Clone, clap::Args)]
pub struct StudyArgs {
    /// Run every scenario with its own trial count (default: the quick study,
    /// at most 200 trials per scenario).
    #[arg(long)]
    pub full: bool,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Figure format.
    #[arg(long, value_enum, default_value_t = FigureFormat::Png)]
    pub format: FigureFormat,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Worker threads [default: all cores]. Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Override every scenario's trial count (for tests).
    #[arg(long, hide = true)]
    pub trials: Option<u64>,
}

impl StudyArgs {
    /// The quick study into `out/` with PNG figures, as `magsonde` with no
    /// arguments runs it.
    pub fn default_job() -> Self {
        Self {
            full: false,
            out: PathBuf::from("out"),
            format: FigureFormat::Png,
            quiet: false,
            threads: None,
            trials: None,
        }
    }
}

struct Progress {
    quiet: bool,
    start: Instant,
}

impl Progress {
    fn say(&self, msg: &str) {
        if !self.quiet {
            eprintln!("[{:6.1} s] {msg}", self.start.elapsed().as_secs_f64());
        }
    }
}

/// Run `magsonde study`.
pub fn run(args: &StudyArgs) -> CliResult {
    let progress = Progress {
        quiet: args.quiet,
        start: Instant::now(),
    };
    if args.trials == Some(0) {
        return Err(CliError::input(anyhow!(
            "--trials 0: expected at least 1 trial"
        )));
    }
    let out = args.out.clone();
    io::ensure_dir(&out)?;
    let trials = match (args.trials, args.full) {
        (Some(t), _) => TrialPolicy::Fixed(t),
        (None, true) => TrialPolicy::Full,
        (None, false) => TrialPolicy::Quick,
    };

    // 1. Reproduction.
    progress.say("reproducing the report's four calibrations");
    let rep = discrepancy::reproduce().map_err(CliError::runtime)?;
    let fig_dir = out.join("report-figures");
    let cal_cfg = CalFigureConfig {
        format: args.format.into(),
        ..CalFigureConfig::default()
    };
    let mut case_figures = Vec::with_capacity(rep.report.len());
    for case in &rep.report {
        let name = format!("{} {}", case.label, case.choice);
        let figs = render_into(&fig_dir, || calibration_figures(&case.cal, &name, &cal_cfg))?;
        case_figures.push(figs.iter().map(|p| link(&out, p)).collect::<Vec<_>>());
    }

    // 2. Inverse fits.
    progress.say("inverse fits of data sets 2 and 4");
    let inverse = discrepancy::inverse_fits(&rep).map_err(CliError::runtime)?;

    // 3. Hypotheses: every scenario at once on one pool; the results (and
    // so every file) do not depend on the thread count or the order.
    let scenarios = discrepancy::hypothesis_scenarios(trials).map_err(CliError::runtime)?;
    for (hypothesis, scenario) in &scenarios {
        progress.say(&format!(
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
        progress_bar: false,
        figures: Some(args.format),
        distributions: false,
    };
    let dir_of = |h: Hypothesis| out.join("hypotheses").join(h.stem());
    let outcomes: Vec<CliResult<RunOutcome>> = thread_pool(args.threads)?.install(|| {
        scenarios
            .par_iter()
            .map(|(h, sc)| run_scenario(sc, &dir_of(*h), &settings))
            .collect()
    });
    let mut runs = Vec::with_capacity(scenarios.len());
    for ((hypothesis, scenario), outcome) in scenarios.into_iter().zip(outcomes) {
        let outcome = outcome?;
        let figures: Vec<String> = outcome.figures.iter().map(|p| link(&out, p)).collect();
        let dir = link(&out, &dir_of(hypothesis));
        let run = HypothesisRun {
            hypothesis,
            scenario,
            result: outcome.result,
        };
        runs.push((run, dir, figures));
    }
    progress.say("hypotheses done");

    // 4. Frequency experiment: the phase lag.
    let mut lag = None;
    if let Some((run, _, _)) = runs
        .iter()
        .find(|(r, _, _)| r.hypothesis == Hypothesis::FrequencyRolloff)
    {
        progress.say("phase-lag experiment");
        let lags = discrepancy::phase_lag(&run.scenario).map_err(CliError::runtime)?;
        let dir = out.join("frequency");
        let fig = render_into(&dir, || {
            Ok(vec![phase_lag_figure(
                &lags,
                lag_figure_cutoff(run),
                args.format.into(),
            )?])
        })?;
        let csv_path = dir.join("phase-lag.csv");
        let csv = phase_lag_csv(&lags);
        io::write_atomic(&csv_path, |w| Ok(w.write_all(csv.as_bytes())?))?;
        lag = Some((lags, link(&out, &fig[0]), link(&out, &csv_path)));
    }

    let run_links: Vec<RunLinks<'_>> = runs
        .iter()
        .map(|(run, dir, figures)| RunLinks { run, dir, figures })
        .collect();
    let doc = StudyDocument {
        full: args.full,
        trials,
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
    io::write_atomic(&path, |w| Ok(w.write_all(md.as_bytes())?))?;
    let json = results_json(&doc).map_err(CliError::runtime)?;
    write_html_report(
        &out,
        &HtmlReport {
            title: "Why do the two scale factors of ARL-MR-524 disagree?",
            markdown: &md,
            results_json: &json,
            inputs_hash: &discrepancy::inputs_hash(),
        },
    )?;
    progress.say("done");
    println!("{}", path.display());
    Ok(())
}
