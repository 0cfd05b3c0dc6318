//! `magsonde run`: the Monte Carlo run of a scenario into a directory, its
//! resumption from a checkpoint, and its shards; [`prepare`] makes a
//! scenario ready to run (overrides, sweep points and work checked).
//!
//! Outputs, in the run directory, all written atomically through the
//! [`Store`]:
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
//! - `figures/` (with figures): the Monte Carlo distribution and sweep
//!   figures ([`magsonde_report::figures::mc_figures`]) and `histograms.json`,
//!   their histogram data, so `magsonde plot DIR` reproduces them exactly;
//! - `report.html`: the run's Markdown report with its figures embedded.
//!
//! # Checkpoints and resume
//!
//! A fixed-count run keeps `checkpoint.json` (atomically replaced after a
//! wave of chunks, at most as often as keeps its cost below about 10 % of
//! the run time) with the run's identity
//! ([`magsonde_mc::checkpoint::RunIdentity`]), the engine's
//! [`ResumeState`], the histogram data collected so far and the byte length
//! of `trials.csv.partial` at that moment. [`resume`] checks the version and
//! the hashes, truncates `trials.csv.partial` to the recorded length,
//! continues with the next chunk and writes the same files, byte for byte,
//! as an uninterrupted run; `checkpoint.json` is removed on success.
//! Adaptive runs write no checkpoint and cannot be resumed.
//!
//! # Shards
//!
//! [`run_shard`] runs the chunks i with i mod N = K of every sweep point and
//! writes `shard.json` (the run's identity and every chunk's accumulators)
//! and, with `per_trial_output`, `shard-trials.csv`; [`crate::merge`] folds
//! the shards into the single run's outputs.

mod prepare;

use std::io::Write;
use std::path::{Path, PathBuf};

use magsonde_mc::checkpoint::{RunIdentity, scenario_hash};
use magsonde_mc::engine::{
    self, EngineConfig, Progress, ResumeState, RunOptions, RunResult, Shard,
};
use magsonde_mc::files::checkpoint::{
    CHECKPOINT_FILE, Checkpoint, FigureFormat, ResumeError, TRIALS_PARTIAL, no_checkpoint_reason,
};
use magsonde_mc::files::run::summary_json;
use magsonde_mc::files::session::{
    BackgroundWriter, Checkpointing, RecorderConfig, RunRecorder, RunSink, TrialsStart,
};
use magsonde_mc::files::shard::{SHARD_FILE, SHARD_TRIALS_FILE, ShardFile, shard_json};
use magsonde_mc::files::{FIGURES_DIR, HISTOGRAMS_FILE, HistogramCollector};
use magsonde_mc::scenario::Scenario;
use magsonde_mc::summary::to_csv;
use magsonde_plot::Format;
use magsonde_report::figures::{McFigureConfig, McInputs, mc_figures};
use magsonde_report::html::HtmlReport;

use crate::VERSION;
use crate::error::{Error, Result};
use crate::figures::{Album, link};
use crate::monitor::Monitor;
use crate::store::{Store, Stream, remove_if_present, write_text};

pub use prepare::{RunOverrides, budget_message, prepare, read_scenario};

/// How a run runs and which figures it draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunSettings {
    /// Where the engine runs. Results do not depend on it.
    pub workers: Workers,
    /// Report the progress to the [`Monitor`] after each wave.
    pub progress: bool,
    /// Draw the figures into `figures/` in this format (and write
    /// `figures/histograms.json`); `None` draws none.
    pub figures: Option<Format>,
    /// With figures: also the distribution figures (histograms per sweep
    /// point); `false` draws the sweep figures only (histograms.json is still
    /// written, so `magsonde plot DIR` can draw them later).
    pub distributions: bool,
}

/// Where a run's engine runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Workers {
    /// A pool of its own with this many threads (`None`: all cores).
    Threads(Option<usize>),
    /// The current rayon pool (the caller's `install`).
    CurrentPool,
}

/// How a resumed run runs; what it draws comes from its checkpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ResumeSettings {
    /// Where the engine runs. Results do not depend on it.
    pub workers: Workers,
    /// Report the progress to the [`Monitor`] after each wave.
    pub progress: bool,
}

/// What a run produced.
#[derive(Debug)]
pub struct RunOutcome {
    /// The engine's results.
    pub result: RunResult,
    /// The figure files written, in drawing order.
    pub figures: Vec<PathBuf>,
    /// The figures' bytes, for a report that embeds them.
    pub album: Album,
}

/// A rayon pool of `threads` workers (`None`: all cores).
///
/// # Errors
/// A runtime error when the threads cannot be started.
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::runtime_from("cannot start the worker threads", e))
}

/// The run's side of the recorder: the trials file and the progress.
struct Sink<'a> {
    monitor: &'a dyn Monitor,
    progress: bool,
    trials: Option<Box<dyn Stream>>,
}

impl RunSink for Sink<'_> {
    fn progress(&mut self, p: &Progress) {
        if self.progress {
            self.monitor.progress(p);
        }
    }

    fn cancelled(&self) -> bool {
        self.monitor.cancelled()
    }

    fn append_trials(&mut self, bytes: &[u8]) -> std::result::Result<(), String> {
        match self.trials.as_mut() {
            Some(w) => w.write_all(bytes).map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }

    fn sync_trials(&mut self) -> std::result::Result<(), String> {
        match self.trials.as_mut() {
            Some(w) => w.sync().map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }
}

/// Finish the sink: end the progress, sync the trials file and rename
/// `from` to `to`.
fn close_sink(store: &dyn Store, sink: Sink<'_>, from: &Path, to: &Path) -> Result {
    if sink.progress {
        sink.monitor.progress_done();
    }
    if let Some(mut w) = sink.trials {
        w.sync()
            .map_err(|e| Error::runtime_from(format!("cannot write {}", from.display()), e))?;
        drop(w);
        store.rename(from, to).map_err(|e| {
            Error::runtime_from(
                format!("cannot rename {} to {}", from.display(), to.display()),
                e,
            )
        })?;
    }
    Ok(())
}

/// Write the outputs every finished run has — summary.json, summary.csv,
/// scenario.resolved.toml, (with `settings.figures`) figures/histograms.json
/// and the figures, and report.html — from the engine's (or the merge's)
/// result. [`run_scenario`], [`resume`] and [`crate::merge`] share it, so
/// their files are byte-identical.
///
/// # Errors
/// Runtime errors for storage and drawing failures.
pub fn write_outputs(
    store: &dyn Store,
    sc: &Scenario,
    result: &RunResult,
    hist: Option<HistogramCollector>,
    out: &Path,
    settings: &RunSettings,
) -> Result<(Vec<PathBuf>, Album)> {
    let chunk_size = EngineConfig::default().chunk_size;
    let json = summary_json(sc, VERSION, chunk_size, result).map_err(Error::runtime)?;
    write_text(store, &out.join("summary.json"), &json)?;
    let csv = to_csv(&result.rows()).map_err(Error::runtime)?;
    write_text(store, &out.join("summary.csv"), &csv)?;
    let resolved = sc.resolved_toml().map_err(Error::runtime)?;
    write_text(store, &out.join("scenario.resolved.toml"), &resolved)?;
    let mut album = Album::new();
    let mut figures = Vec::new();
    if let (Some(h), Some(format)) = (hist, settings.figures) {
        let fig_dir = out.join(FIGURES_DIR);
        store.ensure_dir(&fig_dir)?;
        let histograms = h.finish();
        let mut text = serde_json::to_string(&histograms)
            .map_err(|e| Error::runtime_from("cannot serialize the histograms", e))?;
        text.push('\n');
        write_text(store, &fig_dir.join(HISTOGRAMS_FILE), &text)?;
        let cfg = McFigureConfig {
            format,
            ..McFigureConfig::default()
        };
        let inputs = McInputs::from_run(sc, result, settings.distributions.then_some(histograms));
        figures = album.render_into(store, &fig_dir, || mc_figures(&inputs, &cfg))?;
    }
    let links: Vec<String> = figures.iter().map(|p| link(out, p)).collect();
    album.write_html_report(
        store,
        out,
        &HtmlReport {
            title: &format!("Monte Carlo run: {}", sc.name),
            markdown: &magsonde_report::run::markdown(sc, result, &links),
            results_json: &json,
            inputs_hash: &scenario_hash(&resolved),
        },
    )?;
    Ok((figures, album))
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
/// `out/checkpoint.json` (fixed-count runs; removed at the end).
///
/// # Errors
/// Bad input for a sweep point the scenario's validation rejects; runtime
/// errors for engine and storage failures.
pub fn run_scenario(
    store: &dyn Store,
    monitor: &dyn Monitor,
    sc: &Scenario,
    out: &Path,
    settings: &RunSettings,
) -> Result<RunOutcome> {
    store.ensure_dir(out)?;
    let resolved = sc.resolved_toml().map_err(Error::runtime)?;
    write_text(store, &out.join("scenario.resolved.toml"), &resolved)?;
    let stale = out.join(CHECKPOINT_FILE);
    if store.is_file(&stale) {
        monitor.warning(&format!(
            "{}: the checkpoint of an interrupted run is discarded, this run starts from scratch (`magsonde run --resume {}` would have continued it)",
            stale.display(),
            out.display()
        )
        .into());
    }
    remove_if_present(store, &stale)?;
    remove_if_present(store, &out.join(TRIALS_PARTIAL))?;
    let start = Start {
        state: None,
        hist: settings.figures.is_some().then(HistogramCollector::new),
        trials_bytes: None,
    };
    execute(store, monitor, sc, &resolved, out, settings, start)
}

fn execute(
    store: &dyn Store,
    monitor: &dyn Monitor,
    sc: &Scenario,
    resolved: &str,
    out: &Path,
    settings: &RunSettings,
    start: Start,
) -> Result<RunOutcome> {
    let points = sc.points().map_err(Error::input)?;
    let pool = match settings.workers {
        Workers::Threads(n) => Some(thread_pool(n)?),
        Workers::CurrentPool => None,
    };
    let cfg = EngineConfig::default();
    let identity = RunIdentity::new(VERSION, resolved, sc.monte_carlo.seed, cfg.chunk_size);
    let partial = out.join(TRIALS_PARTIAL);
    let per_trial = sc.monte_carlo.per_trial_output;
    let sink = Sink {
        monitor,
        progress: settings.progress,
        trials: per_trial
            .then(|| open_trials(store, &partial, start.trials_bytes))
            .transpose()?,
    };
    let cpath = out.join(CHECKPOINT_FILE);
    let checkpoint = sc.monte_carlo.adaptive.is_none().then(|| Checkpointing {
        run: &identity,
        figures: settings.figures.map(|f| match f {
            Format::Svg => FigureFormat::Svg,
            Format::Png => FigureFormat::Png,
        }),
        writer: checkpoint_writer(store, &cpath),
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
        .map_err(|e| Error::runtime(format!("cannot write {}: {e}", partial.display())))?;
    let opts = RunOptions {
        pool: pool.as_ref(),
        resume: start.state.as_ref(),
    };
    let result = engine::run_with(&points, &cfg, &opts, &mut rec).map_err(|e| match e {
        // A state that does not fit the scenario: a bad checkpoint.
        engine::EngineError::Resume(_) => Error::bad_file(&cpath, e),
        e => Error::runtime(e),
    })?;
    // The last checkpoint write ends before the outputs replace it.
    let recorded = rec
        .finish()
        .map_err(|e| Error::runtime(format!("writing the checkpoint failed: {e}")))?;
    close_sink(store, recorded.sink, &partial, &out.join("trials.csv"))?;
    let (figures, album) = write_outputs(store, sc, &result, recorded.histograms, out, settings)?;
    remove_if_present(store, &cpath)?;
    store.remove_temporaries(out, CHECKPOINT_FILE);
    Ok(RunOutcome {
        result,
        figures,
        album,
    })
}

/// The checkpoint's background writer: atomic writes of `path` from a
/// thread of its own.
fn checkpoint_writer(store: &dyn Store, path: &Path) -> BackgroundWriter {
    BackgroundWriter::new(store.writer(path))
}

/// Open trials.csv.partial: a new file (the recorder writes the header), or
/// (resuming) the existing one truncated to `resume_len` bytes.
fn open_trials(store: &dyn Store, path: &Path, resume_len: Option<u64>) -> Result<Box<dyn Stream>> {
    let Some(len) = resume_len else {
        return store
            .create_stream(path)
            .map_err(|e| Error::runtime_from(format!("cannot create {}", path.display()), e));
    };
    let have = store
        .file_len(path)
        .map_err(|e| Error::runtime_from(format!("cannot open {}", path.display()), e))?;
    if have < len {
        return Err(Error::input(format!(
            "{}: {have} bytes, but the checkpoint recorded {len}; the file was truncated or replaced, rerun from the start",
            path.display()
        )));
    }
    store
        .resume_stream(path, len)
        .map_err(|e| Error::runtime_from(format!("cannot truncate {}", path.display()), e))
}

/// Continue the interrupted run in `dir` from `dir/checkpoint.json` (same
/// scenario, seed and figure settings; any number of threads). Ends with the
/// same files, byte for byte, as an uninterrupted run.
///
/// # Errors
/// Bad input for a missing or unusable checkpoint (the message says why:
/// an adaptive run, a finished run, another run's checkpoint) or trials
/// file; runtime errors as [`run_scenario`].
pub fn resume(
    store: &dyn Store,
    monitor: &dyn Monitor,
    dir: &Path,
    how: &ResumeSettings,
) -> Result<RunOutcome> {
    let cpath = dir.join(CHECKPOINT_FILE);
    let rpath = dir.join("scenario.resolved.toml");
    if !store.is_file(&cpath) {
        let adaptive = store
            .read_text(&rpath)
            .ok()
            .and_then(|t| Scenario::parse(&rpath.display().to_string(), &t).ok())
            .is_some_and(|sc| sc.monte_carlo.adaptive.is_some());
        let complete = store.is_file(&dir.join("summary.json"));
        return Err(Error::bad_file(
            &cpath,
            no_checkpoint_reason(adaptive, complete),
        ));
    }
    let text = store.read_text(&cpath)?;
    let cp = Checkpoint::parse(&text, VERSION).map_err(|e| Error::bad_file(&cpath, e))?;
    drop(text);
    let on_disk = store
        .is_file(&rpath)
        .then(|| store.read_text(&rpath))
        .transpose()?;
    let chunk_size = EngineConfig::default().chunk_size;
    let (resolved, sc) = cp
        .resume_scenario(&rpath.display().to_string(), on_disk, VERSION, chunk_size)
        .map_err(|e| resume_error(e, &rpath, &cpath))?;
    let figures = cp.figures.map(|f| match f {
        FigureFormat::Svg => Format::Svg,
        FigureFormat::Png => Format::Png,
    });
    restore_trials(store, dir, cp.trials_csv_bytes.is_some())?;
    monitor.note(&format!(
        "resuming {}: {} of {} trials done",
        dir.display(),
        cp.trials_done,
        cp.trials_total
    ));
    let settings = RunSettings {
        workers: how.workers,
        progress: how.progress,
        figures,
        distributions: true,
    };
    let start = Start {
        state: Some(cp.state),
        hist: cp.histograms,
        trials_bytes: cp.trials_csv_bytes,
    };
    execute(store, monitor, &sc, &resolved, dir, &settings, start)
}

/// A checkpoint's or shard's scenario that cannot be used, as an error
/// naming the file at fault.
pub(crate) fn resume_error(e: ResumeError, resolved: &Path, file: &Path) -> Error {
    match e {
        ResumeError::Resolved(m) => Error::bad_file(resolved, m),
        ResumeError::Scenario(e) => Error::input(e),
        ResumeError::Checkpoint(e) => Error::bad_file(file, e),
        ResumeError::Serialize(e) => Error::runtime(e),
    }
}

/// Make sure `dir/trials.csv.partial` is there when the checkpoint expects
/// it: a run killed after trials.csv was complete and renamed continues from
/// trials.csv.
fn restore_trials(store: &dyn Store, dir: &Path, expected: bool) -> Result {
    let partial = dir.join(TRIALS_PARTIAL);
    let done = dir.join("trials.csv");
    if expected && !store.is_file(&partial) && store.is_file(&done) {
        store.rename(&done, &partial).map_err(|e| {
            Error::runtime_from(format!("cannot rename {} back", done.display()), e)
        })?;
    }
    if expected && !store.is_file(&partial) {
        return Err(Error::bad_file(
            &partial,
            "missing; the checkpoint expects the trials written so far",
        ));
    }
    Ok(())
}

/// Read and check `dir/shard.json` (format and version; the scenario hash).
///
/// # Errors
/// Bad input naming the file.
pub fn read_shard(store: &dyn Store, dir: &Path) -> Result<ShardFile> {
    let path = dir.join(SHARD_FILE);
    if !store.is_file(&path) {
        return Err(Error::bad_file(
            &path,
            "missing; expected the output directory of `magsonde run --shard K/N`",
        ));
    }
    let text = store.read_text(&path)?;
    ShardFile::parse(&text, VERSION).map_err(|e| Error::bad_file(&path, e))
}

/// What a shard run produced.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShardOutcome {
    /// Chunks run.
    pub chunks: usize,
    /// Trials run.
    pub trials: u64,
    /// Sweep points.
    pub points: usize,
    /// The shard file written (`out/shard.json`).
    pub file: PathBuf,
}

/// Run shard `shard` of a validated scenario into `out`: shard.json and,
/// with `per_trial_output`, shard-trials.csv.
///
/// # Errors
/// Bad input for a sweep point the scenario's validation rejects; runtime
/// errors for engine and storage failures.
pub fn run_shard(
    store: &dyn Store,
    monitor: &dyn Monitor,
    sc: &Scenario,
    shard: Shard,
    out: &Path,
    settings: &RunSettings,
) -> Result<ShardOutcome> {
    store.ensure_dir(out)?;
    let resolved = sc.resolved_toml().map_err(Error::runtime)?;
    write_text(store, &out.join("scenario.resolved.toml"), &resolved)?;
    let points = sc.points().map_err(Error::input)?;
    let pool = match settings.workers {
        Workers::Threads(n) => Some(thread_pool(n)?),
        Workers::CurrentPool => None,
    };
    let cfg = EngineConfig::default();
    let identity = RunIdentity::new(VERSION, &resolved, sc.monte_carlo.seed, cfg.chunk_size);
    let tpath = out.join(SHARD_TRIALS_FILE);
    let tmp = out.join(format!(".{SHARD_TRIALS_FILE}.partial"));
    let per_trial = sc.monte_carlo.per_trial_output;
    if !per_trial {
        remove_if_present(store, &tpath)?;
    }
    let sink = Sink {
        monitor,
        progress: settings.progress,
        trials: per_trial
            .then(|| {
                store
                    .create_stream(&tmp)
                    .map_err(|e| Error::runtime_from(format!("cannot create {}", tmp.display()), e))
            })
            .transpose()?,
    };
    let rec_cfg = RecorderConfig {
        trials: per_trial.then_some(TrialsStart::Bare),
        spans: per_trial.then_some(cfg.chunk_size),
        ..RecorderConfig::default()
    };
    let mut rec = RunRecorder::new(sink, rec_cfg).map_err(Error::runtime)?;
    let result =
        engine::run_shard(&points, &cfg, shard, pool.as_ref(), &mut rec).map_err(Error::runtime)?;
    let recorded = rec.finish().map_err(Error::runtime)?;
    close_sink(store, recorded.sink, &tmp, &tpath)?;
    let spans = recorded.spans;
    let doc = shard_json(&identity, per_trial.then_some(spans.as_slice()), &result)
        .map_err(Error::runtime)?;
    write_text(store, &out.join(SHARD_FILE), &doc)?;
    let (chunks, trials) = result.totals();
    Ok(ShardOutcome {
        chunks,
        trials,
        points: result.points.len(),
        file: out.join(SHARD_FILE),
    })
}
