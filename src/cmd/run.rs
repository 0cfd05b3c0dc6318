//! `magsonde run <scenario.toml> [--out DIR] [--trials N] [--seed S] [--threads T] [--quiet]
//! [--format png|svg] [--no-plots] [--shard K/N]` and `magsonde run --resume DIR`: the Monte
//! Carlo study of a scenario.
//!
//! Outputs, in `DIR` (default `out/<scenario name>`), all written atomically:
//! - `summary.json`: program version, scenario, settings, per sweep point the
//!   trials run, the filter response and the adaptive outcome, and one row per
//!   (sweep point, estimator, quantity) (schema in docs/montecarlo.md);
//! - `summary.csv`: the same rows, columns from `magsonde_mc::summary::COLUMNS`;
//! - `trials.csv` (with `monte_carlo.per_trial_output = true`): one row per
//!   (sweep point, trial, estimator, quantity), written while the run goes
//!   (as `trials.csv.partial`, renamed at the end);
//! - `scenario.resolved.toml` (written first): the scenario with every
//!   default filled in and the seed and trials as run, to repeat the run
//!   exactly;
//! - `figures/` (unless `--no-plots`): the Monte Carlo distribution and sweep
//!   figures (see [`magsonde_report::figures::mc_figures`]) and `histograms.json`,
//!   their histogram data. The figures are drawn by the same code as
//!   `magsonde plot`, from the files just written, so `magsonde plot DIR`
//!   reproduces them exactly. The per-trial estimates for the histograms are
//!   collected whether or not trials.csv is written, bounded to the first
//!   [`magsonde_mc::files::MC_HIST_CAP`] finite estimates of each (point, estimator, quantity)
//!   of the first [`magsonde_mc::files::MC_MAX_POINTS`] sweep points.
//!
//! # Checkpoints and `--resume DIR`
//!
//! A fixed-count run keeps `DIR/checkpoint.json` (atomically replaced after a
//! wave of 16 chunks of 500 trials, at most as often as keeps its cost below
//! about 10 % of the run time) with the run's identity
//! ([`magsonde_mc::checkpoint::RunIdentity`]: version, resolved scenario and
//! its hash, seed, chunk size), the engine's
//! [`ResumeState`](magsonde_mc::engine::ResumeState), the histogram data
//! collected so far and the byte length of `trials.csv.partial` at that
//! moment. `magsonde run --resume DIR` checks the version and the hashes,
//! truncates `trials.csv.partial` to the recorded length, continues with the
//! next chunk and writes the same files, byte for byte, as an uninterrupted
//! run; `checkpoint.json` is removed on success. Adaptive runs write no
//! checkpoint and cannot be resumed.
//!
//! # Shards: `--shard K/N`
//!
//! Runs the chunks i with i mod N = K of every sweep point and writes
//! `DIR/shard.json` (the run's identity and every chunk's accumulators) and,
//! with `per_trial_output`, `DIR/shard-trials.csv` (its chunks' rows and their
//! byte ranges in shard.json); no summary and no figures. `magsonde merge`
//! ([`crate::cmd::merge`]) folds the shards into the single run's outputs.
//! Adaptive runs cannot be sharded.
//!
//! A short table goes to stdout; a progress bar with ETA to stderr when it is
//! a terminal (off with `--quiet`).

use std::fs;
use std::io::{IsTerminal, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use magsonde_mc::checkpoint::RunIdentity;
use magsonde_mc::engine::{
    self, EngineConfig, Observer, Progress, ResumeState, RunOptions, RunResult, Shard, ShardResult,
    TrialRow,
};
use magsonde_mc::scenario::Scenario;
use magsonde_mc::summary::{SummaryRow, format_table, to_csv};
use serde::{Deserialize, Serialize};

use crate::cmd::plot::{FIGURES_DIR, HISTOGRAMS_FILE};
use crate::error::{CliError, CliResult};
use crate::io;
use crate::plots::{FigureFormat, link, render_into, write_html_report};
use magsonde_mc::files::HistogramCollector;
use magsonde_report::figures::{McFigureConfig, McInputs, mc_figures};
use magsonde_report::html::HtmlReport;

/// Columns of `trials.csv`, in order.
pub const TRIAL_COLUMNS: &[&str] = &[
    "sweep_point",
    "trial",
    "estimator",
    "quantity",
    "estimate",
    "ci_low",
    "ci_high",
];

/// Name of the checkpoint file in the output directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.json";
/// `format` field of checkpoint.json.
pub const CHECKPOINT_FORMAT: &str = "magsonde-checkpoint";
/// Name of the shard file in a shard's output directory.
pub const SHARD_FILE: &str = "shard.json";
/// `format` field of shard.json.
pub const SHARD_FORMAT: &str = "magsonde-shard";
/// A shard's per-trial rows (no header), with `per_trial_output`.
pub const SHARD_TRIALS_FILE: &str = "shard-trials.csv";
/// trials.csv while the run goes.
const TRIALS_PARTIAL: &str = "trials.csv.partial";
/// The version written into every output and checked on resume and merge.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Arguments of `magsonde run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The scenario file (TOML); see docs/scenarios.md. Not with --resume.
    #[arg(required_unless_present = "resume")]
    pub scenario: Option<PathBuf>,
    /// Output directory [default: out/<scenario name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the number of trials (fixed-count runs).
    #[arg(long)]
    pub trials: Option<u64>,
    /// Override the master seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads [default: all cores]. Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Format of the figures in DIR/figures/: histograms of Sf_avg, Sf_amp and
    /// the ratio for each of the first 8 sweep points and each estimator
    /// (first 100000 trials each), and the sweep figures (docs/plots.md).
    #[arg(long, value_enum, default_value_t = FigureFormat::Png)]
    pub format: FigureFormat,
    /// Write no figures (and no figures/histograms.json).
    #[arg(long)]
    pub no_plots: bool,
    /// Run even when the estimated work exceeds the limit of
    /// `crate::budget::MAX_SIMULATED_SAMPLES` (10^12 simulated samples).
    #[arg(long)]
    pub force: bool,
    /// Continue the interrupted run in DIR from DIR/checkpoint.json (same
    /// scenario, seed, figure settings; any --threads). Ends with the same
    /// files, byte for byte, as an uninterrupted run. Fixed-count runs only.
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with_all = ["scenario", "out", "trials", "seed", "format", "no_plots", "force", "shard"]
    )]
    pub resume: Option<PathBuf>,
    /// Run only shard K of N (0 <= K < N): the chunks of 500 trials whose index
    /// is K mod N at every sweep point. Writes DIR/shard.json and no summary;
    /// combine the N shards with `magsonde merge`. Fixed-count runs only.
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    pub shard: Option<Shard>,
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    s.parse::<Shard>().map_err(|e| match e {
        engine::EngineError::Config(m) => m,
        other => other.to_string(),
    })
}

/// `trials.csv.partial` (or a shard's rows) with a byte count.
struct TrialsFile {
    w: std::io::BufWriter<fs::File>,
    bytes: u64,
}

impl TrialsFile {
    /// Flush and sync; the byte length on disk is then `self.bytes`.
    fn sync(&mut self) -> anyhow::Result<()> {
        self.w.flush()?;
        self.w.get_ref().sync_data()?;
        Ok(())
    }
}

impl Write for TrialsFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.w.write(buf)?;
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// Byte range of one chunk's rows in a shard's `shard-trials.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrialsSpan {
    /// 0-based sweep point.
    pub point: usize,
    /// 0-based chunk of the point.
    pub chunk: u64,
    /// First byte.
    pub start: u64,
    /// One past the last byte.
    pub end: u64,
}

/// Writes checkpoint.json after waves.
///
/// The calling thread only serializes the document into memory (the long
/// runs of stored values in the compact base64 form of
/// `magsonde_mc::stats::bits::packed`); the file is written, synced and
/// renamed into place by a writer thread while the next wave runs, so the
/// workers never wait on the disk. At most one write is in flight: a wave
/// that ends while the previous checkpoint is still being written is not
/// checkpointed (the next one is). The serialization is throttled so that
/// it costs at most about a tenth of the calling thread's time (at least
/// 9 × its last cost between two). [`Checkpointer::finish`] waits for the
/// last write and reports its error.
struct Checkpointer<'a> {
    path: PathBuf,
    run: &'a RunIdentity,
    figures: Option<FigureFormat>,
    last_end: Option<Instant>,
    last_cost: Duration,
    /// Length of the last document (bytes).
    last_len: usize,
    writing: Option<std::thread::JoinHandle<Result<(), String>>>,
}

impl Checkpointer<'_> {
    /// Whether a write is still in flight; a finished one is joined and its
    /// error returned.
    fn busy(&mut self) -> Result<bool, String> {
        if let Some(h) = self.writing.take_if(|h| h.is_finished()) {
            h.join()
                .map_err(|_| "the checkpoint writer panicked".to_owned())??;
        }
        Ok(self.writing.is_some())
    }

    /// Waits for the write in flight, if any.
    fn finish(&mut self) -> Result<(), String> {
        match self.writing.take() {
            Some(h) => h
                .join()
                .map_err(|_| "the checkpoint writer panicked".to_owned())?,
            None => Ok(()),
        }
    }
}

impl Drop for Checkpointer<'_> {
    fn drop(&mut self) {
        // A run that fails still leaves its last checkpoint complete on
        // disk (its error, if any, is moot next to the run's own).
        let _ = self.finish();
    }
}

/// checkpoint.json as written (borrowed parts).
#[derive(Serialize)]
struct CheckpointOut<'a> {
    format: &'static str,
    run: &'a RunIdentity,
    figures: Option<&'static str>,
    trials_csv_bytes: Option<u64>,
    trials_done: u64,
    trials_total: u64,
    state: &'a ResumeState,
    histograms: Option<&'a HistogramCollector>,
}

/// checkpoint.json as read.
#[derive(Deserialize)]
struct CheckpointIn {
    run: RunIdentity,
    figures: Option<String>,
    trials_csv_bytes: Option<u64>,
    trials_done: u64,
    trials_total: u64,
    state: ResumeState,
    histograms: Option<HistogramCollector>,
}

/// The first fields of checkpoint.json or shard.json, read before the rest
/// so that a file of another version is named as such.
#[derive(Deserialize)]
struct Header {
    format: String,
    run: HeaderRun,
}

#[derive(Deserialize)]
struct HeaderRun {
    version: String,
}

fn figure_name(f: FigureFormat) -> &'static str {
    match f {
        FigureFormat::Png => "png",
        FigureFormat::Svg => "svg",
    }
}

struct CliObserver<'a, 'b> {
    bar: Option<ProgressBar>,
    trials: Option<&'a mut TrialsFile>,
    hist: Option<&'b mut HistogramCollector>,
    checkpoint: Option<Checkpointer<'a>>,
    /// For a shard: the byte range of every chunk's rows.
    spans: Option<(&'a mut Vec<TrialsSpan>, usize)>,
    /// The progress of the last wave.
    last_progress: Option<Progress>,
}

fn cell(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite())
        .map_or_else(String::new, |v| format!("{v:?}"))
}

impl Observer for CliObserver<'_, '_> {
    fn progress(&mut self, p: &Progress) {
        self.last_progress = Some(*p);
        if let Some(bar) = &self.bar {
            bar.set_length(p.trials_total);
            bar.set_position(p.trials_done);
            bar.set_message(format!("point {}/{}", p.point + 1, p.points));
        }
    }

    fn wants_trial_rows(&self) -> bool {
        self.trials.is_some() || self.hist.is_some()
    }

    fn trial_rows(&mut self, rows: &[TrialRow]) -> Result<(), String> {
        if let Some(h) = self.hist.as_mut() {
            for r in rows {
                h.push(
                    r.sweep_point,
                    &r.estimator,
                    r.quantity.name(),
                    r.estimate.map(|e| e.value),
                );
            }
        }
        let Some(w) = self.trials.as_mut() else {
            return Ok(());
        };
        let start = w.bytes;
        for r in rows {
            let (v, lo, hi) = match r.estimate {
                Some(e) => (Some(e.value), Some(e.interval.low), Some(e.interval.high)),
                None => (None, None, None),
            };
            writeln!(
                w,
                "{},{},{},{},{},{},{}",
                r.sweep_point,
                r.trial,
                r.estimator,
                r.quantity.name(),
                cell(v),
                cell(lo),
                cell(hi)
            )
            .map_err(|e| e.to_string())?;
        }
        if let (Some((spans, chunk_size)), Some(first)) = (self.spans.as_mut(), rows.first()) {
            spans.push(TrialsSpan {
                point: first.sweep_point,
                chunk: first.trial / *chunk_size as u64,
                start,
                end: w.bytes,
            });
        }
        Ok(())
    }

    fn checkpoint(&mut self, state: &ResumeState) -> Result<(), String> {
        let Some(cp) = self.checkpoint.as_mut() else {
            return Ok(());
        };
        if cp.busy()? {
            return Ok(());
        }
        // Serialize when the time since the last serialization is at least
        // 9 times what it took: at most ~10 % of the calling thread.
        if let Some(end) = cp.last_end
            && end.elapsed() < cp.last_cost * 9
        {
            return Ok(());
        }
        let t0 = Instant::now();
        let trials_csv_bytes = match self.trials.as_mut() {
            Some(t) => {
                t.sync()
                    .map_err(|e| format!("cannot flush {TRIALS_PARTIAL}: {e}"))?;
                Some(t.bytes)
            }
            None => None,
        };
        let (done, total) = self
            .last_progress
            .map_or((0, 0), |p| (p.trials_done, p.trials_total));
        let doc = CheckpointOut {
            format: CHECKPOINT_FORMAT,
            run: cp.run,
            figures: cp.figures.map(figure_name),
            trials_csv_bytes,
            trials_done: done,
            trials_total: total,
            state,
            histograms: self.hist.as_deref(),
        };
        // Sized from the last document (they grow slowly), so the buffer
        // is not doubled past twice the document.
        let mut bytes = Vec::with_capacity((cp.last_len + cp.last_len / 8).max(1 << 16));
        serde_json::to_writer(&mut bytes, &doc).map_err(|e| e.to_string())?;
        bytes.push(b'\n');
        cp.last_len = bytes.len();
        let path = cp.path.clone();
        cp.writing = Some(
            std::thread::Builder::new()
                .name("checkpoint".into())
                .spawn(move || {
                    io::write_atomic(&path, |w| Ok(w.write_all(&bytes)?)).map_err(|e| e.to_string())
                })
                .map_err(|e| format!("cannot start the checkpoint writer: {e}"))?,
        );
        cp.last_cost = t0.elapsed();
        cp.last_end = Some(Instant::now());
        Ok(())
    }
}

#[derive(Serialize)]
struct PointJson<'a> {
    index: usize,
    sweep: serde_json::Map<String, serde_json::Value>,
    trials: u64,
    filter: &'a engine::FilterTruth,
    adaptive: &'a Option<engine::AdaptiveOutcome>,
}

#[derive(Serialize)]
struct SummaryJson<'a> {
    program: &'static str,
    version: &'static str,
    scenario: &'a str,
    description: &'a str,
    seed: u64,
    trials: Option<u64>,
    adaptive: Option<&'a magsonde_mc::scenario::AdaptiveSettings>,
    chunk_size: usize,
    estimators: &'a [magsonde_mc::analysis::Estimator],
    points: Vec<PointJson<'a>>,
    rows: &'a [SummaryRow],
}

/// summary.json of a run (or of merged shards) of `sc` with engine settings
/// `cfg`.
pub fn summary_json(
    sc: &Scenario,
    cfg: &EngineConfig,
    result: &RunResult,
) -> anyhow::Result<String> {
    let rows = result.rows();
    let points = result
        .points
        .iter()
        .map(|p| PointJson {
            index: p.point.index,
            sweep: p
                .point
                .assignments
                .iter()
                .map(|(k, v)| (k.clone(), serde_json::json!(v)))
                .collect(),
            trials: p.trials,
            filter: &p.filter,
            adaptive: &p.adaptive,
        })
        .collect();
    let doc = SummaryJson {
        program: "magsonde",
        version: VERSION,
        scenario: &sc.name,
        description: &sc.description,
        seed: sc.monte_carlo.seed,
        trials: sc
            .monte_carlo
            .adaptive
            .is_none()
            .then_some(sc.monte_carlo.trials),
        adaptive: sc.monte_carlo.adaptive.as_ref(),
        chunk_size: cfg.chunk_size,
        estimators: &sc.analysis.estimators,
        points,
        rows: &rows,
    };
    let mut text = serde_json::to_string_pretty(&doc)?;
    text.push('\n');
    Ok(text)
}

/// How [`run_scenario`] runs a scenario and which figures it draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunSettings {
    /// Worker threads; `None` = all cores. Results do not depend on it.
    pub threads: Option<usize>,
    /// Show the progress bar (only when stderr is a terminal).
    pub progress_bar: bool,
    /// Draw the figures into `DIR/figures/` in this format (and write
    /// `figures/histograms.json`); `None` draws none.
    pub figures: Option<FigureFormat>,
    /// With figures: also the distribution figures (histograms per sweep
    /// point); `false` draws the sweep figures only (histograms.json is still
    /// written, so `magsonde plot DIR` can draw them later).
    pub distributions: bool,
}

/// What [`run_scenario`] produced.
#[derive(Debug)]
pub struct RunOutcome {
    /// The engine's results.
    pub result: RunResult,
    /// The figure files written, in drawing order.
    pub figures: Vec<PathBuf>,
}

fn thread_pool(threads: Option<usize>) -> CliResult<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")
        .map_err(CliError::runtime)
}

fn progress_bar(enabled: bool) -> Option<ProgressBar> {
    (enabled && std::io::stderr().is_terminal()).then(|| {
        let bar = ProgressBar::new(0);
        if let Ok(style) = ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} trials, {elapsed_precise} elapsed, ETA {eta_precise}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar
    })
}

fn write_text(path: &Path, text: &str) -> CliResult {
    io::write_atomic(path, |w| Ok(w.write_all(text.as_bytes())?))
}

fn remove_if_present(path: &Path) -> CliResult {
    match fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(CliError::runtime(
            anyhow!(e).context(format!("cannot remove {}", path.display())),
        )),
    }
}

/// Write the outputs every finished run has — summary.json, summary.csv,
/// scenario.resolved.toml and (with `settings.figures`) figures/histograms.json
/// and the figures — from the engine's (or the merge's) result. `magsonde run`
/// and `magsonde merge` share it, so their files are byte-identical.
///
/// # Errors
/// Runtime errors for file-system and drawing failures.
pub fn write_outputs(
    sc: &Scenario,
    cfg: &EngineConfig,
    result: &RunResult,
    hist: Option<HistogramCollector>,
    out: &Path,
    settings: &RunSettings,
) -> CliResult<Vec<PathBuf>> {
    let json = summary_json(sc, cfg, result).map_err(CliError::runtime)?;
    write_text(&out.join("summary.json"), &json)?;
    let csv = to_csv(&result.rows()).map_err(CliError::runtime)?;
    write_text(&out.join("summary.csv"), &csv)?;
    let resolved = sc.resolved_toml().map_err(CliError::runtime)?;
    write_text(&out.join("scenario.resolved.toml"), &resolved)?;
    let mut figures = Vec::new();
    if let (Some(h), Some(format)) = (hist, settings.figures) {
        let fig_dir = out.join(FIGURES_DIR);
        io::ensure_dir(&fig_dir)?;
        let histograms = h.finish();
        let mut text = serde_json::to_string(&histograms)
            .context("cannot serialize the histograms")
            .map_err(CliError::runtime)?;
        text.push('\n');
        write_text(&fig_dir.join(HISTOGRAMS_FILE), &text)?;
        let cfg = McFigureConfig {
            format: format.into(),
            ..McFigureConfig::default()
        };
        let inputs = McInputs::from_run(sc, result, settings.distributions.then_some(histograms));
        figures = render_into(&fig_dir, || mc_figures(&inputs, &cfg))?;
    }
    let links: Vec<String> = figures.iter().map(|p| link(out, p)).collect();
    write_html_report(
        out,
        &HtmlReport {
            title: &format!("Monte Carlo run: {}", sc.name),
            markdown: &magsonde_report::run::markdown(sc, result, &links),
            results_json: &json,
            inputs_hash: &magsonde_mc::checkpoint::scenario_hash(&resolved),
        },
    )?;
    Ok(figures)
}

/// Where a run starts: from scratch or from a checkpoint.
struct Start {
    state: Option<ResumeState>,
    hist: Option<HistogramCollector>,
    trials_bytes: Option<u64>,
}

/// Run a validated scenario (trials and seed already overridden) into `out`:
/// summary.json, summary.csv, scenario.resolved.toml, trials.csv (with
/// `per_trial_output`) and the figures of `settings`, checkpointing into
/// `out/checkpoint.json` (fixed-count runs; removed at the end). Prints
/// nothing to stdout; the caller reports.
///
/// # Errors
/// Bad input for a sweep point the scenario's validation rejects; runtime
/// errors for engine and file-system failures.
pub fn run_scenario(sc: &Scenario, out: &Path, settings: &RunSettings) -> CliResult<RunOutcome> {
    io::ensure_dir(out)?;
    let resolved = sc.resolved_toml().map_err(CliError::runtime)?;
    write_text(&out.join("scenario.resolved.toml"), &resolved)?;
    let stale = out.join(CHECKPOINT_FILE);
    if stale.is_file() {
        eprintln!(
            "warning: {}: the checkpoint of an interrupted run is discarded, this run starts from scratch (`magsonde run --resume {}` would have continued it)",
            stale.display(),
            out.display()
        );
    }
    remove_if_present(&stale)?;
    remove_if_present(&out.join(TRIALS_PARTIAL))?;
    let start = Start {
        state: None,
        hist: settings.figures.is_some().then(HistogramCollector::new),
        trials_bytes: None,
    };
    execute(sc, &resolved, out, settings, start)
}

fn execute(
    sc: &Scenario,
    resolved: &str,
    out: &Path,
    settings: &RunSettings,
    start: Start,
) -> CliResult<RunOutcome> {
    let points = sc.points().map_err(CliError::input)?;
    let pool = thread_pool(settings.threads)?;
    let cfg = EngineConfig::default();
    let identity = RunIdentity::new(VERSION, resolved, sc.monte_carlo.seed, cfg.chunk_size);
    let bar = progress_bar(settings.progress_bar);
    let mut hist = start.hist;
    let partial = out.join(TRIALS_PARTIAL);
    let mut trials = if sc.monte_carlo.per_trial_output {
        Some(open_trials(&partial, start.trials_bytes)?)
    } else {
        None
    };
    let checkpoint = sc.monte_carlo.adaptive.is_none().then(|| Checkpointer {
        path: out.join(CHECKPOINT_FILE),
        run: &identity,
        figures: settings.figures,
        last_end: None,
        last_cost: Duration::ZERO,
        last_len: 0,
        writing: None,
    });
    let result = {
        let mut obs = CliObserver {
            bar: bar.clone(),
            trials: trials.as_mut(),
            hist: hist.as_mut(),
            checkpoint,
            spans: None,
            last_progress: None,
        };
        let opts = RunOptions {
            pool: Some(&pool),
            resume: start.state.as_ref(),
        };
        let result = engine::run_with(&points, &cfg, &opts, &mut obs).map_err(|e| match e {
            // A state that does not fit the scenario: a bad checkpoint.
            engine::EngineError::Resume(_) => bad_file(&out.join(CHECKPOINT_FILE), e),
            e => CliError::runtime(anyhow!(e)),
        })?;
        // The last checkpoint write ends before the outputs replace it.
        if let Some(cp) = obs.checkpoint.as_mut() {
            cp.finish()
                .map_err(|e| CliError::runtime(anyhow!("writing the checkpoint failed: {e}")))?;
        }
        result
    };
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    if let Some(mut t) = trials {
        t.sync()
            .with_context(|| format!("cannot write {}", partial.display()))
            .map_err(CliError::runtime)?;
        drop(t);
        fs::rename(&partial, out.join("trials.csv"))
            .with_context(|| format!("cannot rename {} to trials.csv", partial.display()))
            .map_err(CliError::runtime)?;
    }
    let figures = write_outputs(sc, &cfg, &result, hist, out, settings)?;
    remove_if_present(&out.join(CHECKPOINT_FILE))?;
    remove_stale_temporaries(out);
    Ok(RunOutcome { result, figures })
}

/// Remove the temporary files of checkpoint writes that a kill interrupted
/// (`.checkpoint.json.tmp-<pid>`, see [`io::write_atomic`]); best effort.
fn remove_stale_temporaries(out: &Path) {
    let prefix = format!(".{CHECKPOINT_FILE}.tmp-");
    if let Ok(entries) = fs::read_dir(out) {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = fs::remove_file(e.path());
            }
        }
    }
}

/// Open trials.csv.partial: a new file with the header, or (resuming) the
/// existing one truncated to `resume_len` bytes.
fn open_trials(path: &Path, resume_len: Option<u64>) -> CliResult<TrialsFile> {
    let runtime = |e: anyhow::Error| CliError::runtime(e);
    match resume_len {
        None => {
            let f = fs::File::create(path)
                .with_context(|| format!("cannot create {}", path.display()))
                .map_err(runtime)?;
            let mut t = TrialsFile {
                w: std::io::BufWriter::new(f),
                bytes: 0,
            };
            writeln!(t, "{}", TRIAL_COLUMNS.join(","))
                .with_context(|| format!("cannot write {}", path.display()))
                .map_err(runtime)?;
            Ok(t)
        }
        Some(len) => {
            let mut f = fs::OpenOptions::new()
                .write(true)
                .open(path)
                .with_context(|| format!("cannot open {}", path.display()))
                .map_err(runtime)?;
            let have = f
                .metadata()
                .with_context(|| format!("cannot read {}", path.display()))
                .map_err(runtime)?
                .len();
            if have < len {
                return Err(CliError::input(anyhow!(
                    "{}: {have} bytes, but the checkpoint recorded {len}; the file was truncated or replaced, rerun from the start",
                    path.display()
                )));
            }
            f.set_len(len)
                .and_then(|()| f.seek(std::io::SeekFrom::Start(len)).map(|_| ()))
                .with_context(|| format!("cannot truncate {}", path.display()))
                .map_err(runtime)?;
            Ok(TrialsFile {
                w: std::io::BufWriter::new(f),
                bytes: len,
            })
        }
    }
}

/// The stdout report of a finished run (or merge).
pub fn print_report(result: &RunResult, out: &Path) {
    print!("{}", format_table(&result.rows()));
    for p in &result.points {
        let sweep: Vec<String> = p
            .point
            .assignments
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        println!(
            "point {}{}: {} trials, |H(f_spin)| = {:.6}{}",
            p.point.index,
            if sweep.is_empty() {
                String::new()
            } else {
                format!(" ({})", sweep.join(", "))
            },
            p.trials,
            p.filter.spin_gain,
            match p.adaptive {
                Some(a) if a.stabilized =>
                    format!(", adaptive: stabilized after {} blocks", a.blocks),
                Some(a) => format!(
                    ", adaptive: NOT stabilized ({} blocks, max_trials)",
                    a.blocks
                ),
                None => String::new(),
            }
        );
    }
    println!("wrote {}", out.display());
}

/// Run `magsonde run`.
pub fn run(args: &RunArgs) -> CliResult {
    if let Some(dir) = &args.resume {
        return resume(dir, args);
    }
    let Some(scenario) = &args.scenario else {
        return Err(CliError::input(anyhow!(
            "expected a scenario file or --resume DIR"
        )));
    };
    let file = scenario.display().to_string();
    let text = io::read_text(scenario)?;
    if args.trials == Some(0) {
        return Err(CliError::input(anyhow!(
            "--trials 0: expected a number of trials >= 1"
        )));
    }
    let mut sc = Scenario::parse(&file, &text).map_err(CliError::input)?;
    sc.override_monte_carlo(args.trials, args.seed)
        .map_err(CliError::input)?;
    if args.shard.is_some() && sc.monte_carlo.adaptive.is_some() {
        return Err(CliError::input(anyhow!(
            "{file}: --shard: an adaptive run (`[monte_carlo.adaptive]`) cannot be sharded, its blocks must run in order to decide when to stop; expected a fixed `monte_carlo.trials`"
        )));
    }
    // Validate the sweep points and the size of the work before anything is
    // written.
    let points = sc.points().map_err(CliError::input)?;
    crate::budget::check_run(&file, &points, args.force).map_err(CliError::input)?;
    drop(points);
    for w in &sc.warnings {
        eprintln!("warning: {file}: {w}");
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name));
    if let Some(shard) = args.shard {
        return run_shard(&sc, shard, &out, args);
    }
    let settings = RunSettings {
        threads: args.threads,
        progress_bar: !args.quiet,
        figures: (!args.no_plots).then_some(args.format),
        distributions: true,
    };
    let RunOutcome { result, .. } = run_scenario(&sc, &out, &settings)?;
    print_report(&result, &out);
    Ok(())
}

fn bad_file(path: &Path, what: impl std::fmt::Display) -> CliError {
    CliError::input(anyhow!("{}: {what}", path.display()))
}

/// `magsonde run --resume DIR`.
fn resume(dir: &Path, args: &RunArgs) -> CliResult {
    let cpath = dir.join(CHECKPOINT_FILE);
    if !cpath.is_file() {
        let resolved = dir.join("scenario.resolved.toml");
        let adaptive = io::read_text(&resolved)
            .ok()
            .and_then(|t| Scenario::parse(&resolved.display().to_string(), &t).ok())
            .is_some_and(|sc| sc.monte_carlo.adaptive.is_some());
        if adaptive && !dir.join("summary.json").is_file() {
            return Err(bad_file(
                &cpath,
                "no checkpoint: an adaptive run (`[monte_carlo.adaptive]`) writes none and cannot be resumed; rerun it",
            ));
        }
        if dir.join("summary.json").is_file() {
            return Err(bad_file(
                &cpath,
                "no checkpoint, and summary.json exists: the run in this directory is complete, nothing to resume",
            ));
        }
        return Err(bad_file(
            &cpath,
            "no checkpoint; expected the output directory of an interrupted `magsonde run`",
        ));
    }
    let text = io::read_text(&cpath)?;
    let header: Header = serde_json::from_str(&text).map_err(|e| {
        bad_file(
            &cpath,
            format!("not a checkpoint written by `magsonde run` ({e})"),
        )
    })?;
    if header.format != CHECKPOINT_FORMAT {
        return Err(bad_file(
            &cpath,
            format!("format `{}`, expected `{CHECKPOINT_FORMAT}`", header.format),
        ));
    }
    if header.run.version != VERSION {
        return Err(bad_file(
            &cpath,
            format!(
                "written by magsonde {}, this is magsonde {VERSION}; resume with magsonde {} or rerun",
                header.run.version, header.run.version
            ),
        ));
    }
    let cp: CheckpointIn = serde_json::from_str(&text)
        .map_err(|e| bad_file(&cpath, format!("garbled checkpoint: {e}")))?;
    drop(text);
    cp.run.verify_hash().map_err(|e| bad_file(&cpath, e))?;
    let rpath = dir.join("scenario.resolved.toml");
    let resolved = if rpath.is_file() {
        let t = io::read_text(&rpath)?;
        let h = magsonde_mc::checkpoint::scenario_hash(&t);
        if h != cp.run.scenario_hash {
            return Err(bad_file(
                &rpath,
                format!(
                    "hash {h} differs from the checkpoint's {}: the scenario was edited after the run started; rerun instead",
                    cp.run.scenario_hash
                ),
            ));
        }
        t
    } else {
        cp.run.scenario_toml.clone()
    };
    let sc = Scenario::parse(&rpath.display().to_string(), &resolved).map_err(CliError::input)?;
    if sc.resolved_toml().map_err(CliError::runtime)? != resolved {
        return Err(bad_file(
            &rpath,
            "does not resolve to itself; expected the scenario.resolved.toml written by `magsonde run`",
        ));
    }
    let cfg = EngineConfig::default();
    let want = RunIdentity::new(VERSION, &resolved, sc.monte_carlo.seed, cfg.chunk_size);
    if let Some(m) = want.mismatch(&cp.run) {
        return Err(bad_file(&cpath, format!("belongs to another run ({m})")));
    }
    if sc.monte_carlo.adaptive.is_some() {
        return Err(bad_file(
            &cpath,
            "an adaptive run cannot be resumed; rerun it",
        ));
    }
    let figures = match cp.figures.as_deref() {
        None => None,
        Some("png") => Some(FigureFormat::Png),
        Some("svg") => Some(FigureFormat::Svg),
        Some(other) => {
            return Err(bad_file(
                &cpath,
                format!("figure format `{other}`, expected png or svg"),
            ));
        }
    };
    if figures.is_some() != cp.histograms.is_some() {
        return Err(bad_file(
            &cpath,
            "figures without histogram data (or the reverse); rerun from the start",
        ));
    }
    if sc.monte_carlo.per_trial_output != cp.trials_csv_bytes.is_some() {
        return Err(bad_file(
            &cpath,
            "per-trial output and the recorded trials.csv length disagree; rerun from the start",
        ));
    }
    let partial = dir.join(TRIALS_PARTIAL);
    let done = dir.join("trials.csv");
    if cp.trials_csv_bytes.is_some() && !partial.is_file() && done.is_file() {
        // Killed after trials.csv was complete and renamed: continue from it.
        fs::rename(&done, &partial)
            .with_context(|| format!("cannot rename {} back", done.display()))
            .map_err(CliError::runtime)?;
    }
    if cp.trials_csv_bytes.is_some() && !partial.is_file() {
        return Err(bad_file(
            &partial,
            "missing; the checkpoint expects the trials written so far",
        ));
    }
    eprintln!(
        "resuming {}: {} of {} trials done",
        dir.display(),
        cp.trials_done,
        cp.trials_total
    );
    let settings = RunSettings {
        threads: args.threads,
        progress_bar: !args.quiet,
        figures,
        distributions: true,
    };
    let start = Start {
        state: Some(cp.state),
        hist: cp.histograms,
        trials_bytes: cp.trials_csv_bytes,
    };
    let outcome = execute(&sc, &resolved, dir, &settings, start)?;
    print_report(&outcome.result, dir);
    Ok(())
}

/// shard.json as written (borrowed parts).
#[derive(Serialize)]
struct ShardOut<'a> {
    format: &'static str,
    run: &'a RunIdentity,
    trials_csv: Option<&'a [TrialsSpan]>,
    result: &'a ShardResult,
}

/// shard.json as read (its `format` checked by [`read_shard`]).
#[derive(Debug, Deserialize)]
pub struct ShardIn {
    /// The run the shard belongs to.
    pub run: RunIdentity,
    /// With per-trial output: the byte range of every chunk's rows in
    /// shard-trials.csv.
    pub trials_csv: Option<Vec<TrialsSpan>>,
    /// The chunk states.
    pub result: ShardResult,
}

/// Read and check `dir/shard.json` (format and version; the scenario hash).
///
/// # Errors
/// Bad input naming the file.
pub fn read_shard(dir: &Path) -> CliResult<ShardIn> {
    let path = dir.join(SHARD_FILE);
    if !path.is_file() {
        return Err(bad_file(
            &path,
            "missing; expected the output directory of `magsonde run --shard K/N`",
        ));
    }
    let text = io::read_text(&path)?;
    let header: Header = serde_json::from_str(&text).map_err(|e| {
        bad_file(
            &path,
            format!("not a shard written by `magsonde run --shard` ({e})"),
        )
    })?;
    if header.format != SHARD_FORMAT {
        return Err(bad_file(
            &path,
            format!("format `{}`, expected `{SHARD_FORMAT}`", header.format),
        ));
    }
    if header.run.version != VERSION {
        return Err(bad_file(
            &path,
            format!(
                "written by magsonde {}, this is magsonde {VERSION}; merge with magsonde {}",
                header.run.version, header.run.version
            ),
        ));
    }
    let shard: ShardIn = serde_json::from_str(&text)
        .map_err(|e| bad_file(&path, format!("garbled shard file: {e}")))?;
    shard.run.verify_hash().map_err(|e| bad_file(&path, e))?;
    Ok(shard)
}

/// `magsonde run --shard K/N`.
fn run_shard(sc: &Scenario, shard: Shard, out: &Path, args: &RunArgs) -> CliResult {
    io::ensure_dir(out)?;
    let resolved = sc.resolved_toml().map_err(CliError::runtime)?;
    write_text(&out.join("scenario.resolved.toml"), &resolved)?;
    let points = sc.points().map_err(CliError::input)?;
    let pool = thread_pool(args.threads)?;
    let cfg = EngineConfig::default();
    let identity = RunIdentity::new(VERSION, &resolved, sc.monte_carlo.seed, cfg.chunk_size);
    let bar = progress_bar(!args.quiet);
    let tpath = out.join(SHARD_TRIALS_FILE);
    let tmp = out.join(format!(".{SHARD_TRIALS_FILE}.partial"));
    let mut trials = if sc.monte_carlo.per_trial_output {
        let f = fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", tmp.display()))
            .map_err(CliError::runtime)?;
        Some(TrialsFile {
            w: std::io::BufWriter::new(f),
            bytes: 0,
        })
    } else {
        remove_if_present(&tpath)?;
        None
    };
    let mut spans = Vec::new();
    let result = {
        let want_spans = trials.is_some();
        let mut obs = CliObserver {
            bar: bar.clone(),
            trials: trials.as_mut(),
            hist: None,
            checkpoint: None,
            spans: want_spans.then_some((&mut spans, cfg.chunk_size)),
            last_progress: None,
        };
        engine::run_shard(&points, &cfg, shard, Some(&pool), &mut obs)
            .map_err(|e| CliError::runtime(anyhow!(e)))?
    };
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    if let Some(mut t) = trials {
        t.sync()
            .with_context(|| format!("cannot write {}", tmp.display()))
            .map_err(CliError::runtime)?;
        drop(t);
        fs::rename(&tmp, &tpath)
            .with_context(|| format!("cannot rename {}", tmp.display()))
            .map_err(CliError::runtime)?;
    }
    let doc = ShardOut {
        format: SHARD_FORMAT,
        run: &identity,
        trials_csv: sc.monte_carlo.per_trial_output.then_some(spans.as_slice()),
        result: &result,
    };
    io::write_atomic(&out.join(SHARD_FILE), |w| {
        serde_json::to_writer(&mut *w, &doc)?;
        w.write_all(b"\n")?;
        Ok(())
    })?;
    let (chunks, trials): (usize, u64) = result.points.iter().fold((0, 0), |(c, t), p| {
        (
            c + p.states.len(),
            t + p
                .states
                .iter()
                .map(|s| s.accs.first().map_or(0, |a| a.trials()))
                .sum::<u64>(),
        )
    });
    println!(
        "shard {shard}: {chunks} chunks, {trials} trials over {} sweep points",
        result.points.len()
    );
    println!("wrote {}", out.join(SHARD_FILE).display());
    Ok(())
}
