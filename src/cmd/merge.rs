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

use std::collections::BTreeMap;
use std::fs;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};
use magsonde_mc::checkpoint::RunIdentity;
use magsonde_mc::engine::{self, EngineConfig, RunResult, ShardResult};
use magsonde_mc::scenario::Scenario;

use crate::cmd::run::{
    RunSettings, SHARD_FILE, SHARD_TRIALS_FILE, ShardIn, TRIAL_COLUMNS, TrialsSpan, VERSION,
    print_report, read_shard, write_outputs,
};
use crate::error::{CliError, CliResult};
use crate::io;
use crate::plots::FigureFormat;
use magsonde_mc::files::{HistogramCollector, MC_MAX_POINTS};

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

/// A shard's directory and its per-trial byte ranges.
type ShardMeta = (PathBuf, Option<Vec<TrialsSpan>>);

fn bad(path: &Path, what: impl std::fmt::Display) -> CliError {
    CliError::input(anyhow!("{}: {what}", path.display()))
}

/// Check that the shards form one complete run; returns them sorted by K.
fn check_shards(shards: Vec<(PathBuf, ShardIn)>) -> CliResult<Vec<(PathBuf, ShardIn)>> {
    let (first_dir, first) = &shards[0];
    let first_file = first_dir.join(SHARD_FILE);
    let n = first.result.shard.count();
    let mut by_k: BTreeMap<u64, &Path> = BTreeMap::new();
    for (dir, s) in &shards {
        let file = dir.join(SHARD_FILE);
        if let Some(m) = first.run.mismatch(&s.run) {
            return Err(bad(
                &file,
                format!("belongs to another run than {} ({m})", first_file.display()),
            ));
        }
        let k = s.result.shard;
        if k.count() != n {
            return Err(bad(
                &file,
                format!(
                    "shard {k}, but {} is one of {n} shards",
                    first_file.display()
                ),
            ));
        }
        if let Some(other) = by_k.insert(k.index(), dir) {
            return Err(bad(
                &file,
                format!(
                    "shard {k} again (also {}); expected each of 0/{n} … {}/{n} once",
                    other.join(SHARD_FILE).display(),
                    n - 1
                ),
            ));
        }
    }
    if by_k.len() as u64 != n {
        let missing: Vec<String> = (0..n)
            .filter(|k| !by_k.contains_key(k))
            .take(8)
            .map(|k| format!("{k}/{n}"))
            .collect();
        let given: Vec<String> = shards
            .iter()
            .map(|(d, s)| format!("{} = {}", d.display(), s.result.shard))
            .collect();
        return Err(CliError::input(anyhow!(
            "missing shard{} {}{} of {n} (given: {}); run `magsonde run --shard K/{n}` for each",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            if (n as usize).saturating_sub(by_k.len()) > missing.len() {
                ", …"
            } else {
                ""
            },
            given.join(", ")
        )));
    }
    let mut shards = shards;
    shards.sort_by_key(|(_, s)| s.result.shard.index());
    Ok(shards)
}

/// The histogram data of the single run, from the chunks' stored estimates
/// in chunk (= trial) order.
fn histograms(
    result: &RunResult,
    dirs: &[PathBuf],
    shards: &[ShardResult],
) -> CliResult<HistogramCollector> {
    let mut hist = HistogramCollector::new();
    let n = shards.len() as u64;
    for (i, p) in result.points.iter().enumerate().take(MC_MAX_POINTS) {
        let n_chunks = shards[0].points[i].chunks;
        for c in 0..n_chunks {
            let (dir, s) = (&dirs[(c % n) as usize], &shards[(c % n) as usize]);
            let st = usize::try_from(c / n)
                .ok()
                .and_then(|j| s.points[i].states.get(j))
                .ok_or_else(|| bad(&dir.join(SHARD_FILE), format!("chunk {c} missing")))?;
            for (row, acc) in p.rows.iter().zip(&st.accs) {
                if !HistogramCollector::wants(p.point.index, &row.quantity) {
                    continue;
                }
                let values = acc.quantiles().exact_values().ok_or_else(|| {
                    CliError::runtime(anyhow!(
                        "{}: chunk {c} of sweep point {} holds a compacted quantile sketch; cannot rebuild the histograms (use --no-plots)",
                        dir.join(SHARD_FILE).display(),
                        p.point.index
                    ))
                })?;
                for &v in values {
                    hist.push(p.point.index, &row.estimator, &row.quantity, Some(v));
                }
            }
        }
    }
    Ok(hist)
}

/// trials.csv of the single run: the header, then every chunk's rows from
/// its shard's shard-trials.csv, point by point in chunk order.
fn merge_trials(out: &Path, meta: &[ShardMeta], shards: &[ShardResult]) -> CliResult {
    let n = shards.len() as u64;
    let mut spans: Vec<BTreeMap<(usize, u64), TrialsSpan>> = Vec::new();
    let mut files = Vec::new();
    for (dir, trials_csv) in meta {
        let file = dir.join(SHARD_FILE);
        let list = trials_csv.as_ref().ok_or_else(|| {
            bad(
                &file,
                "no per-trial rows, but the scenario has per_trial_output = true",
            )
        })?;
        spans.push(list.iter().map(|t| ((t.point, t.chunk), *t)).collect());
        let tpath = dir.join(SHARD_TRIALS_FILE);
        let f = fs::File::open(&tpath)
            .with_context(|| format!("cannot open {}", tpath.display()))
            .map_err(CliError::input)?;
        files.push((tpath, f));
    }
    let points = &shards[0].points;
    io::write_atomic(&out.join("trials.csv"), |w| {
        writeln!(w, "{}", TRIAL_COLUMNS.join(","))?;
        for (i, p) in points.iter().enumerate() {
            for c in 0..p.chunks {
                let k = (c % n) as usize;
                let (tpath, f) = &mut files[k];
                let span = spans[k].get(&(p.index, c)).ok_or_else(|| {
                    anyhow!(
                        "{}: no rows of chunk {c} of sweep point {i}",
                        meta[k].0.join(SHARD_FILE).display()
                    )
                })?;
                f.seek(SeekFrom::Start(span.start))?;
                let len = span.end.saturating_sub(span.start);
                let copied = std::io::copy(&mut Read::by_ref(f).take(len), w)?;
                if copied != len {
                    anyhow::bail!(
                        "{}: ends inside the rows of chunk {c} of sweep point {i}",
                        tpath.display()
                    );
                }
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
    let shards = check_shards(shards)?;
    let dir0 = shards[0].0.clone();
    let run0 = shards[0].1.run.clone();
    let file0 = dir0.join(SHARD_FILE);
    let sc = Scenario::parse(
        &format!("{} (scenario)", file0.display()),
        &run0.scenario_toml,
    )
    .map_err(CliError::input)?;
    if sc.resolved_toml().map_err(CliError::runtime)? != run0.scenario_toml {
        return Err(bad(
            &file0,
            "its scenario does not resolve to itself; expected a shard written by `magsonde run --shard`",
        ));
    }
    let cfg = EngineConfig::default();
    let want = RunIdentity::new(
        VERSION,
        &run0.scenario_toml,
        sc.monte_carlo.seed,
        cfg.chunk_size,
    );
    if let Some(m) = want.mismatch(&run0) {
        return Err(bad(
            &file0,
            format!("does not match its own scenario ({m})"),
        ));
    }
    let points = sc.points().map_err(CliError::input)?;
    let (meta, results): (Vec<ShardMeta>, Vec<ShardResult>) = shards
        .into_iter()
        .map(|(d, s)| ((d, s.trials_csv), s.result))
        .unzip();
    let dirs: Vec<PathBuf> = meta.iter().map(|(d, _)| d.clone()).collect();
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
        merge_trials(&out, &meta, &results)?;
    }
    let settings = RunSettings {
        threads: None,
        progress_bar: false,
        figures: (!args.no_plots).then_some(args.format),
        distributions: true,
    };
    let hist = match settings.figures {
        Some(_) => Some(histograms(&result, &dirs, &results)?),
        None => None,
    };
    drop(results);
    write_outputs(&sc, &cfg, &result, hist, &out, &settings)?;
    print_report(&result, &out);
    Ok(())
}
