//! `magsonde merge`: the shards of a run folded into the outputs of the
//! single run.
//!
//! Checks that the shards belong to one run (same program version, scenario
//! hash, seed and chunk size, each error naming the directory), that they
//! are 0/N … (N−1)/N exactly once, folds every sweep point's chunk states in
//! chunk order exactly as the engine does
//! ([`magsonde_mc::engine::merge_shards`]), and writes the outputs through
//! [`crate::run::write_outputs`], so they are byte-identical to the single
//! run's. With `per_trial_output` it concatenates the shards' rows chunk by
//! chunk into trials.csv; with figures it rebuilds the histogram data from
//! the chunks' stored estimates (a chunk's quantile sketch holds its finite
//! estimates in trial order) and draws the same figures as the run.

use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use magsonde_mc::engine::{self, EngineConfig, RunResult, ShardResult};
use magsonde_mc::files::run::TRIAL_COLUMNS;
use magsonde_mc::files::shard::{
    MergeHistogramError, MergeTrialsError, SHARD_FILE, SHARD_TRIALS_FILE, ShardFile, TrialsSpan,
    check_trial_rows, merged_histograms, order_shards, trials_pieces,
};
use magsonde_plot::Format;

use crate::VERSION;
use crate::error::{Error, Result};
use crate::run::{RunSettings, Workers, read_shard, resume_error, write_outputs};
use crate::store::{ReadSeek, Store};

/// What to merge and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MergeConfig {
    /// The shard directories, all N of them, in any order.
    pub dirs: Vec<PathBuf>,
    /// Output directory; `None`: `out/<scenario name>`.
    pub out: Option<PathBuf>,
    /// Figure format; `None` draws no figures.
    pub figures: Option<Format>,
}

/// What a merge produced.
#[derive(Debug)]
pub struct MergeOutcome {
    /// The single run's results.
    pub result: RunResult,
    /// Where the outputs were written.
    pub out: PathBuf,
}

/// Merge the shards of `cfg.dirs` into the single run's outputs.
///
/// # Errors
/// Bad input (naming the directory or file) for shards that do not form one
/// run; runtime errors for storage and drawing failures.
pub fn merge(store: &dyn Store, cfg: &MergeConfig) -> Result<MergeOutcome> {
    let shards = ordered_shards(store, &cfg.dirs)?;
    let file0 = shards[0].0.join(SHARD_FILE);
    let engine_cfg = EngineConfig::default();
    let sc = shards[0]
        .1
        .scenario(
            &format!("{} (scenario)", file0.display()),
            VERSION,
            engine_cfg.chunk_size,
        )
        .map_err(|e| resume_error(e, &file0, &file0))?;
    let points = sc.points().map_err(Error::input)?;
    let (dirs, (spans, results)): (Vec<PathBuf>, (Vec<_>, Vec<ShardResult>)) = shards
        .into_iter()
        .map(|(d, s)| (d, (s.trials_csv, s.result)))
        .unzip();
    let result = engine::merge_shards(&points, &engine_cfg, &results).map_err(|e| {
        let names: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
        Error::input(format!("merging {}: {e}", names.join(", ")))
    })?;
    let out = cfg
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name));
    store.ensure_dir(&out)?;
    if sc.monte_carlo.per_trial_output {
        let spans: Vec<Option<&[TrialsSpan]>> = spans.iter().map(Option::as_deref).collect();
        merge_trials(store, &out, &dirs, &spans, &results)?;
    }
    let settings = RunSettings {
        workers: Workers::CurrentPool,
        progress: false,
        figures: cfg.figures,
        distributions: true,
    };
    let hist = match settings.figures {
        Some(_) => Some(merged_histograms(&result, &results).map_err(|e| match e {
            MergeHistogramError::MissingChunk { shard, .. } => {
                Error::bad_file(&dirs[shard].join(SHARD_FILE), e)
            }
            MergeHistogramError::Compacted { shard, .. } => {
                Error::runtime(format!("{}: {e}", dirs[shard].join(SHARD_FILE).display()))
            }
        })?),
        None => None,
    };
    drop(results);
    write_outputs(store, &sc, &result, hist, &out, &settings)?;
    Ok(MergeOutcome { result, out })
}

/// Read every shard and put them in shard order (0/N first).
fn ordered_shards(store: &dyn Store, dirs: &[PathBuf]) -> Result<Vec<(PathBuf, ShardFile)>> {
    let mut shards = Vec::with_capacity(dirs.len());
    for dir in dirs {
        shards.push((dir.clone(), read_shard(store, dir)?));
    }
    let labelled: Vec<(&Path, &ShardFile)> = shards.iter().map(|(d, s)| (d.as_path(), s)).collect();
    let order = order_shards(&labelled).map_err(Error::input)?;
    drop(labelled);
    let mut slots: Vec<Option<(PathBuf, ShardFile)>> = shards.into_iter().map(Some).collect();
    Ok(order.iter().filter_map(|&i| slots[i].take()).collect())
}

/// trials.csv of the single run: the header, then every chunk's rows from
/// its shard's shard-trials.csv, point by point in chunk order.
fn merge_trials(
    store: &dyn Store,
    out: &Path,
    dirs: &[PathBuf],
    spans: &[Option<&[TrialsSpan]>],
    shards: &[ShardResult],
) -> Result {
    if let Err(e @ MergeTrialsError::NoRows { shard }) = check_trial_rows(spans) {
        return Err(Error::bad_file(&dirs[shard].join(SHARD_FILE), e));
    }
    let mut files: Vec<(PathBuf, Box<dyn ReadSeek>)> = Vec::new();
    for dir in dirs {
        let tpath = dir.join(SHARD_TRIALS_FILE);
        let f = store
            .open_read(&tpath)
            .map_err(|e| Error::input_from(format!("cannot open {}", tpath.display()), e))?;
        files.push((tpath, f));
    }
    store.write_atomic(&out.join("trials.csv"), &mut |w| {
        let pieces = trials_pieces(spans, shards).map_err(|e| match e {
            MergeTrialsError::MissingChunk { shard, .. } | MergeTrialsError::NoRows { shard } => {
                std::io::Error::other(format!("{}: {e}", dirs[shard].join(SHARD_FILE).display()))
            }
        })?;
        writeln!(w, "{}", TRIAL_COLUMNS.join(","))?;
        for piece in pieces {
            let (tpath, f) = &mut files[piece.shard];
            f.seek(SeekFrom::Start(piece.start))?;
            let len = piece.end.saturating_sub(piece.start);
            let copied = std::io::copy(&mut Read::by_ref(f).take(len), w)?;
            if copied != len {
                return Err(std::io::Error::other(format!(
                    "{}: ends inside the rows of chunk {} of sweep point {}",
                    tpath.display(),
                    piece.chunk,
                    piece.point
                )));
            }
        }
        Ok(())
    })
}
