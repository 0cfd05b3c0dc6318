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
use std::sync::Arc;

use anyhow::{Context, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use magsonde_mc::budget::check_run;
use magsonde_mc::checkpoint::RunIdentity;
use magsonde_mc::engine::{
    self, EngineConfig, Progress, ResumeState, RunOptions, RunResult, Shard,
};
use magsonde_mc::files::checkpoint::{
    CHECKPOINT_FILE, Checkpoint, ResumeError, TRIALS_PARTIAL, no_checkpoint_reason,
};
use magsonde_mc::files::run::summary_json;
use magsonde_mc::files::session::{
    BackgroundWriter, Checkpointing, RecorderConfig, RunRecorder, RunSink, TrialsStart,
};
use magsonde_mc::files::shard::{SHARD_FILE, SHARD_TRIALS_FILE, ShardFile, shard_json};
use magsonde_mc::scenario::Scenario;
use magsonde_mc::summary::to_csv;

use crate::cmd::plot::{FIGURES_DIR, HISTOGRAMS_FILE};
use crate::error::{CliError, CliResult};
use crate::io;
use crate::plots::{FigureFormat, link, render_into, write_html_report};
use magsonde_mc::files::HistogramCollector;
use magsonde_report::figures::{McFigureConfig, McInputs, mc_figures};
use magsonde_report::html::HtmlReport;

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
    /// `magsonde_mc::budget::MAX_SIMULATED_SAMPLES` (10^12 simulated samples).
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

/// The binary's side of a run: the trials file and the progress bar.
struct CliSink {
    bar: Option<ProgressBar>,
    trials: Option<std::io::BufWriter<fs::File>>,
}

impl RunSink for CliSink {
    fn progress(&mut self, p: &Progress) {
        if let Some(bar) = &self.bar {
            bar.set_length(p.trials_total);
            bar.set_position(p.trials_done);
            bar.set_message(format!("point {}/{}", p.point + 1, p.points));
        }
    }

    fn append_trials(&mut self, bytes: &[u8]) -> Result<(), String> {
        match self.trials.as_mut() {
            Some(w) => w.write_all(bytes).map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }

    fn sync_trials(&mut self) -> Result<(), String> {
        match self.trials.as_mut() {
            Some(w) => sync(w).map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }
}

/// Flush and sync a trials file.
fn sync(w: &mut std::io::BufWriter<fs::File>) -> std::io::Result<()> {
    w.flush()?;
    w.get_ref().sync_data()
}

/// Finish the sink: clear the bar, sync the trials file and rename `from` to `to`.
fn close_sink(sink: CliSink, from: &Path, to: &Path) -> CliResult {
    if let Some(bar) = &sink.bar {
        bar.finish_and_clear();
    }
    if let Some(mut w) = sink.trials {
        sync(&mut w)
            .with_context(|| format!("cannot write {}", from.display()))
            .map_err(CliError::runtime)?;
        drop(w);
        fs::rename(from, to)
            .with_context(|| format!("cannot rename {} to {}", from.display(), to.display()))
            .map_err(CliError::runtime)?;
    }
    Ok(())
}

fn figure_name(f: FigureFormat) -> &'static str {
    match f {
        FigureFormat::Png => "png",
        FigureFormat::Svg => "svg",
    }
}

/// How [`run_scenario`] runs a scenario and which figures it draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunSettings {
    /// Where the engine runs. Results do not depend on it.
    pub workers: Workers,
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

/// Where [`run_scenario`] runs the engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Workers {
    /// A pool of its own with this many threads (`None`: all cores).
    Threads(Option<usize>),
    /// The current rayon pool (the caller's `install`).
    CurrentPool,
}

/// What [`run_scenario`] produced.
#[derive(Debug)]
pub struct RunOutcome {
    /// The engine's results.
    pub result: RunResult,
    /// The figure files written, in drawing order.
    pub figures: Vec<PathBuf>,
}

/// A rayon pool of `threads` workers (`None`: all cores).
pub fn thread_pool(threads: Option<usize>) -> CliResult<rayon::ThreadPool> {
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
    let json = summary_json(sc, VERSION, cfg.chunk_size, result).map_err(CliError::runtime)?;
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
    let pool = match settings.workers {
        Workers::Threads(n) => Some(thread_pool(n)?),
        Workers::CurrentPool => None,
    };
    let cfg = EngineConfig::default();
    let identity = RunIdentity::new(VERSION, resolved, sc.monte_carlo.seed, cfg.chunk_size);
    let partial = out.join(TRIALS_PARTIAL);
    let per_trial = sc.monte_carlo.per_trial_output;
    let sink = CliSink {
        bar: progress_bar(settings.progress_bar),
        trials: per_trial
            .then(|| open_trials(&partial, start.trials_bytes))
            .transpose()?,
    };
    let cpath = out.join(CHECKPOINT_FILE);
    let write_path = cpath.clone();
    let checkpoint = sc.monte_carlo.adaptive.is_none().then(|| Checkpointing {
        run: &identity,
        figures: settings.figures.map(figure_name),
        writer: BackgroundWriter::new(Arc::new(move |bytes: &[u8]| {
            io::write_atomic(&write_path, |w| Ok(w.write_all(bytes)?)).map_err(|e| e.to_string())
        })),
    });
    let rec_cfg = RecorderConfig {
        trials: per_trial.then_some(
            start
                .trials_bytes
                .map_or(TrialsStart::Header, TrialsStart::Resume),
        ),
        histograms: start.hist,
        checkpoint,
        spans: None,
    };
    let mut rec = RunRecorder::new(sink, rec_cfg)
        .map_err(|e| CliError::runtime(anyhow!("cannot write {}: {e}", partial.display())))?;
    let opts = RunOptions {
        pool: pool.as_ref(),
        resume: start.state.as_ref(),
    };
    let result = engine::run_with(&points, &cfg, &opts, &mut rec).map_err(|e| match e {
        // A state that does not fit the scenario: a bad checkpoint.
        engine::EngineError::Resume(_) => bad_file(&cpath, e),
        e => CliError::runtime(anyhow!(e)),
    })?;
    // The last checkpoint write ends before the outputs replace it.
    let recorded = rec
        .finish()
        .map_err(|e| CliError::runtime(anyhow!("writing the checkpoint failed: {e}")))?;
    close_sink(recorded.sink, &partial, &out.join("trials.csv"))?;
    let figures = write_outputs(sc, &cfg, &result, recorded.histograms, out, settings)?;
    remove_if_present(&cpath)?;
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

/// Open trials.csv.partial: a new file (the recorder writes the header), or
/// (resuming) the existing one truncated to `resume_len` bytes.
fn open_trials(path: &Path, resume_len: Option<u64>) -> CliResult<std::io::BufWriter<fs::File>> {
    let runtime = |e: anyhow::Error| CliError::runtime(e);
    let Some(len) = resume_len else {
        let f = fs::File::create(path)
            .with_context(|| format!("cannot create {}", path.display()))
            .map_err(runtime)?;
        return Ok(std::io::BufWriter::new(f));
    };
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
    Ok(std::io::BufWriter::new(f))
}

/// The stdout report of a finished run (or merge).
pub fn print_report(result: &RunResult, out: &Path) {
    print!("{}", magsonde_report::run::terminal_report(result));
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
    if !args.force {
        check_run(&file, &points).map_err(CliError::input)?;
    }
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
        workers: Workers::Threads(args.threads),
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
    let rpath = dir.join("scenario.resolved.toml");
    if !cpath.is_file() {
        let adaptive = io::read_text(&rpath)
            .ok()
            .and_then(|t| Scenario::parse(&rpath.display().to_string(), &t).ok())
            .is_some_and(|sc| sc.monte_carlo.adaptive.is_some());
        let complete = dir.join("summary.json").is_file();
        return Err(bad_file(&cpath, no_checkpoint_reason(adaptive, complete)));
    }
    let text = io::read_text(&cpath)?;
    let cp = Checkpoint::parse(&text, VERSION).map_err(|e| bad_file(&cpath, e))?;
    drop(text);
    let on_disk = rpath.is_file().then(|| io::read_text(&rpath)).transpose()?;
    let chunk_size = EngineConfig::default().chunk_size;
    let (resolved, sc) = cp
        .resume_scenario(&rpath.display().to_string(), on_disk, VERSION, chunk_size)
        .map_err(|e| match e {
            ResumeError::Resolved(m) => bad_file(&rpath, m),
            ResumeError::Scenario(e) => CliError::input(e),
            ResumeError::Checkpoint(e) => bad_file(&cpath, e),
            ResumeError::Serialize(e) => CliError::runtime(e),
        })?;
    let figures = match cp.figures.as_deref() {
        None => None,
        Some("svg") => Some(FigureFormat::Svg),
        Some(_) => Some(FigureFormat::Png),
    };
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
        workers: Workers::Threads(args.threads),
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

/// Read and check `dir/shard.json` (format and version; the scenario hash).
///
/// # Errors
/// Bad input naming the file.
pub fn read_shard(dir: &Path) -> CliResult<ShardFile> {
    let path = dir.join(SHARD_FILE);
    if !path.is_file() {
        return Err(bad_file(
            &path,
            "missing; expected the output directory of `magsonde run --shard K/N`",
        ));
    }
    let text = io::read_text(&path)?;
    ShardFile::parse(&text, VERSION).map_err(|e| bad_file(&path, e))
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
    let tpath = out.join(SHARD_TRIALS_FILE);
    let tmp = out.join(format!(".{SHARD_TRIALS_FILE}.partial"));
    let per_trial = sc.monte_carlo.per_trial_output;
    if !per_trial {
        remove_if_present(&tpath)?;
    }
    let sink = CliSink {
        bar: progress_bar(!args.quiet),
        trials: per_trial
            .then(|| {
                fs::File::create(&tmp)
                    .map(std::io::BufWriter::new)
                    .with_context(|| format!("cannot create {}", tmp.display()))
                    .map_err(CliError::runtime)
            })
            .transpose()?,
    };
    let rec_cfg = RecorderConfig {
        trials: per_trial.then_some(TrialsStart::Bare),
        spans: per_trial.then_some(cfg.chunk_size),
        ..RecorderConfig::default()
    };
    let mut rec = RunRecorder::new(sink, rec_cfg).map_err(|e| CliError::runtime(anyhow!(e)))?;
    let result = engine::run_shard(&points, &cfg, shard, Some(&pool), &mut rec)
        .map_err(|e| CliError::runtime(anyhow!(e)))?;
    let recorded = rec.finish().map_err(|e| CliError::runtime(anyhow!(e)))?;
    close_sink(recorded.sink, &tmp, &tpath)?;
    let spans = recorded.spans;
    let doc = shard_json(
        &identity,
        sc.monte_carlo.per_trial_output.then_some(spans.as_slice()),
        &result,
    )
    .map_err(CliError::runtime)?;
    write_text(&out.join(SHARD_FILE), &doc)?;
    let (chunks, trials) = result.totals();
    println!(
        "shard {shard}: {chunks} chunks, {trials} trials over {} sweep points",
        result.points.len()
    );
    println!("wrote {}", out.join(SHARD_FILE).display());
    Ok(())
}
