//! `magsonde merge DIR... [--out OUT] [--format png|svg] [--no-plots]`: combine the shards of
//! a run (`magsonde run --shard K/N`) into the outputs of the single run.
//!
//! Checks that the shards belong to one run (same program version, scenario
//! hash, seed and chunk size, each error naming the directory), that they
//! are 0/N … (N−1)/N exactly once, folds every sweep point's chunk states in
//! chunk order exactly as the engine does
//! ([`magsonde_mc::engine::merge_shards`]), and writes summary.json,
//! summary.csv and scenario.resolved.toml through the same exporters as
//! `magsonde run` ([`crate::cmd::run::write_outputs`]), so they are
//! byte-identical to the single run's. With `per_trial_output` it
//! concatenates the shards' rows chunk by chunk into trials.csv; unless
//! `--no-plots` it rebuilds the histogram data from the chunks' stored
//! estimates (a chunk's quantile sketch holds its finite estimates in trial
//! order) and draws the same figures as `magsonde run`.

use std::fs;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};
use magsonde_mc::engine::{self, EngineConfig, ShardResult};
use magsonde_mc::files::checkpoint::ResumeError;

use magsonde_mc::files::run::TRIAL_COLUMNS;
use magsonde_mc::files::shard::{
    MergeHistogramError, MergeTrialsError, SHARD_FILE, SHARD_TRIALS_FILE, ShardFile, TrialsSpan,
    check_trial_rows, merged_histograms, order_shards, trials_pieces,
};

use crate::cmd::run::{RunSettings, VERSION, Workers, print_report, read_shard, write_outputs};
use crate::error::{CliError, CliResult};
use crate::io;
use crate::plots::FigureFormat;

/// Arguments of `magsonde merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The shard directories written by `magsonde run --shard K/N`, all N of
    /// them, in any order.
    #[arg(required = true, num_args = 1..)]
    pub dirs: Vec<PathBuf>,
    /// Output directory [default: out/<scenario name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Format of the figures in OUT/figures/ (as `magsonde run`).
    #[arg(long, value_enum, default_value_t = FigureFormat::Png)]
    pub format: FigureFormat,
    /// Write no figures (and no figures/histograms.json).
    #[arg(long)]
    pub no_plots: bool,
}

fn bad(path: &Path, what: impl std::fmt::Display) -> CliError {
    CliError::input(anyhow!("{}: {what}", path.display()))
}

/// trials.csv of the single run: the header, then every chunk's rows from
/// its shard's shard-trials.csv, point by point in chunk order.
fn merge_trials(
    out: &Path,
    dirs: &[PathBuf],
    spans: &[Option<&[TrialsSpan]>],
    shards: &[ShardResult],
) -> CliResult {
    if let Err(e @ MergeTrialsError::NoRows { shard }) = check_trial_rows(spans) {
        return Err(bad(&dirs[shard].join(SHARD_FILE), e));
    }
    let mut files = Vec::new();
    for dir in dirs {
        let tpath = dir.join(SHARD_TRIALS_FILE);
        let f = fs::File::open(&tpath)
            .with_context(|| format!("cannot open {}", tpath.display()))
            .map_err(CliError::input)?;
        files.push((tpath, f));
    }
    io::write_atomic(&out.join("trials.csv"), |w| {
        let pieces = trials_pieces(spans, shards).map_err(|e| match e {
            MergeTrialsError::MissingChunk { shard, .. } | MergeTrialsError::NoRows { shard } => {
                anyhow!("{}: {e}", dirs[shard].join(SHARD_FILE).display())
            }
        })?;
        writeln!(w, "{}", TRIAL_COLUMNS.join(","))?;
        for piece in pieces {
            let (tpath, f) = &mut files[piece.shard];
            f.seek(SeekFrom::Start(piece.start))?;
            let len = piece.end.saturating_sub(piece.start);
            let copied = std::io::copy(&mut Read::by_ref(f).take(len), w)?;
            if copied != len {
                anyhow::bail!(
                    "{}: ends inside the rows of chunk {} of sweep point {}",
                    tpath.display(),
                    piece.chunk,
                    piece.point
                );
            }
        }
        Ok(())
    })
}

/// Run `magsonde merge`.
pub fn run(args: &MergeArgs) -> CliResult {
    let mut shards = Vec::with_capacity(args.dirs.len());
    for dir in &args.dirs {
        shards.push((dir.clone(), read_shard(dir)?));
    }
    let labelled: Vec<(&Path, &ShardFile)> = shards.iter().map(|(d, s)| (d.as_path(), s)).collect();
    let order = order_shards(&labelled).map_err(CliError::input)?;
    drop(labelled);
    let mut slots: Vec<Option<(PathBuf, ShardFile)>> = shards.into_iter().map(Some).collect();
    let shards: Vec<(PathBuf, ShardFile)> = order.iter().filter_map(|&i| slots[i].take()).collect();
    let dir0 = shards[0].0.clone();
    let file0 = dir0.join(SHARD_FILE);
    let cfg = EngineConfig::default();
    let sc = shards[0]
        .1
        .scenario(
            &format!("{} (scenario)", file0.display()),
            VERSION,
            cfg.chunk_size,
        )
        .map_err(|e| match e {
            ResumeError::Resolved(m) => bad(&file0, m),
            ResumeError::Scenario(e) => CliError::input(e),
            ResumeError::Checkpoint(e) => bad(&file0, e),
            ResumeError::Serialize(e) => CliError::runtime(e),
        })?;
    let points = sc.points().map_err(CliError::input)?;
    let (dirs, (spans, results)): (Vec<PathBuf>, (Vec<_>, Vec<ShardResult>)) = shards
        .into_iter()
        .map(|(d, s)| (d, (s.trials_csv, s.result)))
        .unzip();
    let result = engine::merge_shards(&points, &cfg, &results).map_err(|e| {
        let names: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
        CliError::input(anyhow!("merging {}: {e}", names.join(", ")))
    })?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name));
    io::ensure_dir(&out)?;
    if sc.monte_carlo.per_trial_output {
        let spans: Vec<Option<&[TrialsSpan]>> = spans.iter().map(Option::as_deref).collect();
        merge_trials(&out, &dirs, &spans, &results)?;
    }
    let settings = RunSettings {
        workers: Workers::CurrentPool,
        progress_bar: false,
        figures: (!args.no_plots).then_some(args.format),
        distributions: true,
    };
    let hist = match settings.figures {
        Some(_) => Some(merged_histograms(&result, &results).map_err(|e| match e {
            MergeHistogramError::MissingChunk { shard, .. } => {
                bad(&dirs[shard].join(SHARD_FILE), e)
            }
            MergeHistogramError::Compacted { shard, .. } => {
                CliError::runtime(anyhow!("{}: {e}", dirs[shard].join(SHARD_FILE).display()))
            }
        })?),
        None => None,
    };
    drop(results);
    write_outputs(&sc, &cfg, &result, hist, &out, &settings)?;
    print_report(&result, &out);
    Ok(())
}
