//! `shard.json` and `shard-trials.csv`: what `magsonde run --shard K/N`
//! writes, and the computation of `magsonde merge` on them (which shards
//! form a run, the histogram data and the order of the per-trial rows of
//! the single run). The binary reads and copies the bytes.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::checkpoint::ResumeError;
use super::{FileError, HistogramCollector, MC_MAX_POINTS, check_header};
use crate::checkpoint::RunIdentity;
use crate::engine::{RunResult, ShardResult};
use crate::scenario::Scenario;

/// Name of the shard file in a shard's output directory.
pub const SHARD_FILE: &str = "shard.json";
/// `format` field of shard.json.
pub const SHARD_FORMAT: &str = "magsonde-shard";
/// `format_version` field of shard.json (2: the accumulators hold the
/// noise-free value; version 1 files have no such field and are refused).
pub const SHARD_VERSION: u32 = 2;
/// A shard's per-trial rows (no header), with `per_trial_output`.
pub const SHARD_TRIALS_FILE: &str = "shard-trials.csv";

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

/// shard.json as written (borrowed parts).
#[derive(Debug, Serialize)]
struct ShardOut<'a> {
    format: &'static str,
    format_version: u32,
    run: &'a RunIdentity,
    trials_csv: Option<&'a [TrialsSpan]>,
    result: &'a ShardResult,
}

/// The text of shard.json (compact, with a final newline): the run, with
/// per-trial output the byte ranges of the chunks' rows, and the chunk
/// states.
///
/// # Errors
/// A serialization failure.
pub fn shard_json(
    run: &RunIdentity,
    trials_csv: Option<&[TrialsSpan]>,
    result: &ShardResult,
) -> serde_json::Result<String> {
    let mut text = serde_json::to_string(&ShardOut {
        format: SHARD_FORMAT,
        format_version: SHARD_VERSION,
        run,
        trials_csv,
        result,
    })?;
    text.push('\n');
    Ok(text)
}

/// shard.json as read.
#[derive(Debug, Deserialize)]
pub struct ShardFile {
    /// The run the shard belongs to.
    pub run: RunIdentity,
    /// With per-trial output: the byte range of every chunk's rows in
    /// shard-trials.csv.
    pub trials_csv: Option<Vec<TrialsSpan>>,
    /// The chunk states.
    pub result: ShardResult,
}

impl ShardFile {
    /// The scenario of the run, from the shard's copy (named `file`):
    /// parsed, checked to resolve to itself and to match the shard's run
    /// identity for program `version` and chunk size `chunk_size`.
    ///
    /// # Errors
    /// [`ResumeError::Resolved`] for a shard whose scenario does not fit it
    /// (the caller names shard.json).
    pub fn scenario(
        &self,
        file: &str,
        version: &str,
        chunk_size: usize,
    ) -> Result<Scenario, ResumeError> {
        let toml = &self.run.scenario_toml;
        let sc = Scenario::parse(file, toml)?;
        if sc.resolved_toml()? != *toml {
            return Err(ResumeError::Resolved(
                "its scenario does not resolve to itself; expected a shard written by `magsonde run --shard`".into(),
            ));
        }
        let want = RunIdentity::new(version, toml, sc.monte_carlo.seed, chunk_size);
        if let Some(m) = want.mismatch(&self.run) {
            return Err(ResumeError::Resolved(format!(
                "does not match its own scenario ({m})"
            )));
        }
        Ok(sc)
    }
}

impl ShardFile {
    /// Parse the text of shard.json for program `version`: the format, the
    /// version, the document and the scenario hash.
    ///
    /// # Errors
    /// What is wrong (the caller names the file).
    pub fn parse(text: &str, version: &str) -> Result<Self, FileError> {
        check_header(
            text,
            (SHARD_FORMAT, SHARD_VERSION),
            version,
            "not a shard written by `magsonde run --shard`",
            &|v| format!("merge with magsonde {v}"),
        )?;
        let shard: ShardFile = serde_json::from_str(text)
            .map_err(|e| FileError(format!("garbled shard file: {e}")))?;
        shard.run.verify_hash().map_err(FileError)?;
        Ok(shard)
    }
}

/// Check that `shards` (each with its directory, for the messages) form
/// one complete run: the same run, the same N, each of 0/N … (N−1)/N once.
/// Returns the indices into `shards` sorted by K. Only names paths, opens
/// nothing.
///
/// # Errors
/// The whole message, naming the files.
pub fn order_shards(shards: &[(&Path, &ShardFile)]) -> Result<Vec<usize>, FileError> {
    let Some((first_dir, first)) = shards.first() else {
        return Err(FileError("no shards given".into()));
    };
    let first_file = first_dir.join(SHARD_FILE);
    let first_file = first_file.display();
    let n = first.result.shard.count();
    let mut by_k: BTreeMap<u64, &Path> = BTreeMap::new();
    for (dir, s) in shards {
        let file = dir.join(SHARD_FILE);
        let file = file.display();
        if let Some(m) = first.run.mismatch(&s.run) {
            return Err(FileError(format!(
                "{file}: belongs to another run than {first_file} ({m})"
            )));
        }
        let k = s.result.shard;
        if k.count() != n {
            return Err(FileError(format!(
                "{file}: shard {k}, but {first_file} is one of {n} shards"
            )));
        }
        if let Some(other) = by_k.insert(k.index(), dir) {
            return Err(FileError(format!(
                "{file}: shard {k} again (also {}); expected each of 0/{n} … {}/{n} once",
                other.join(SHARD_FILE).display(),
                n - 1
            )));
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
        return Err(FileError(format!(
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
    let mut order: Vec<usize> = (0..shards.len()).collect();
    order.sort_by_key(|&i| shards[i].1.result.shard.index());
    Ok(order)
}

/// Why the histogram data of merged shards cannot be rebuilt.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MergeHistogramError {
    /// A shard lacks a chunk (bad input).
    #[error("chunk {chunk} missing")]
    MissingChunk {
        /// The shard (index into the shards given).
        shard: usize,
        /// The chunk.
        chunk: u64,
    },
    /// A chunk's quantile sketch was compacted, so its estimates are gone.
    #[error(
        "chunk {chunk} of sweep point {point} holds a compacted quantile sketch; cannot rebuild the histograms (use --no-plots)"
    )]
    Compacted {
        /// The shard (index into the shards given).
        shard: usize,
        /// The chunk.
        chunk: u64,
        /// The sweep point.
        point: usize,
    },
}

/// The histogram data of the single run merged from `shards` (sorted by K),
/// from the chunks' stored estimates in chunk (= trial) order: a chunk's
/// quantile sketch holds its finite estimates in trial order.
///
/// # Errors
/// A missing chunk, or a compacted sketch.
pub fn merged_histograms(
    result: &RunResult,
    shards: &[ShardResult],
) -> Result<HistogramCollector, MergeHistogramError> {
    let mut hist = HistogramCollector::new();
    let n = shards.len() as u64;
    for (i, p) in result.points.iter().enumerate().take(MC_MAX_POINTS) {
        let n_chunks = shards[0].points[i].chunks;
        for c in 0..n_chunks {
            let k = (c % n) as usize;
            let st = usize::try_from(c / n)
                .ok()
                .and_then(|j| shards[k].points[i].states.get(j))
                .ok_or(MergeHistogramError::MissingChunk { shard: k, chunk: c })?;
            for (row, acc) in p.rows.iter().zip(&st.accs) {
                if !HistogramCollector::wants(p.point.index, row.quantity) {
                    continue;
                }
                let values =
                    acc.quantiles()
                        .exact_values()
                        .ok_or(MergeHistogramError::Compacted {
                            shard: k,
                            chunk: c,
                            point: p.point.index,
                        })?;
                for &v in values {
                    hist.push(p.point.index, &row.estimator, row.quantity, Some(v));
                }
            }
        }
    }
    Ok(hist)
}

/// One piece of the single run's trials.csv: the bytes `start..end` of
/// shard `shard`'s shard-trials.csv, the rows of `chunk` of sweep point
/// `point`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrialsPiece {
    /// The shard (index into the shards given).
    pub shard: usize,
    /// 0-based sweep point (position in the run).
    pub point: usize,
    /// The chunk.
    pub chunk: u64,
    /// First byte.
    pub start: u64,
    /// One past the last byte.
    pub end: u64,
}

/// Why the per-trial rows of merged shards cannot be put in order.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MergeTrialsError {
    /// A shard has no per-trial rows (bad input).
    #[error("no per-trial rows, but the scenario has per_trial_output = true")]
    NoRows {
        /// The shard.
        shard: usize,
    },
    /// A shard lacks the rows of a chunk.
    #[error("no rows of chunk {chunk} of sweep point {point}")]
    MissingChunk {
        /// The shard.
        shard: usize,
        /// The chunk.
        chunk: u64,
        /// The sweep point.
        point: usize,
    },
}

/// Whether every shard (sorted by K) has per-trial rows.
///
/// # Errors
/// The first shard without.
pub fn check_trial_rows(spans: &[Option<&[TrialsSpan]>]) -> Result<(), MergeTrialsError> {
    match spans.iter().position(Option::is_none) {
        Some(shard) => Err(MergeTrialsError::NoRows { shard }),
        None => Ok(()),
    }
}

/// The pieces of the single run's trials.csv after its header, in order:
/// point by point, chunk by chunk, each from its shard (`spans` sorted by
/// K, each shard's byte ranges).
///
/// # Errors
/// A shard without rows, or without the rows of one of its chunks.
pub fn trials_pieces(
    spans: &[Option<&[TrialsSpan]>],
    shards: &[ShardResult],
) -> Result<Vec<TrialsPiece>, MergeTrialsError> {
    check_trial_rows(spans)?;
    let n = shards.len() as u64;
    let by_chunk: Vec<BTreeMap<(usize, u64), TrialsSpan>> = spans
        .iter()
        .map(|l| {
            l.unwrap_or_default()
                .iter()
                .map(|t| ((t.point, t.chunk), *t))
                .collect()
        })
        .collect();
    let mut pieces = Vec::new();
    for (i, p) in shards[0].points.iter().enumerate() {
        for c in 0..p.chunks {
            let k = (c % n) as usize;
            let span = by_chunk[k]
                .get(&(p.index, c))
                .ok_or(MergeTrialsError::MissingChunk {
                    shard: k,
                    chunk: c,
                    point: i,
                })?;
            pieces.push(TrialsPiece {
                shard: k,
                point: i,
                chunk: c,
                start: span.start,
                end: span.end,
            });
        }
    }
    Ok(pieces)
}
