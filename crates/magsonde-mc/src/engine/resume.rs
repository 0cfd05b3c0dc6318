//! Resuming a fixed-count run: the state a checkpoint holds
//! ([`ResumeState`]) and its check against the scenario before any work.

use serde::{Deserialize, Serialize};

use super::chunk::PointPlan;
use super::{EngineConfig, EngineError, chunk_count, chunk_range};
use crate::scenario::Scenario;
use crate::stats::{QuantityAccumulator, QuantitySummary};
use crate::sweep::SweepPoint;

/// A sweep point that a checkpointed run has finished.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinishedPoint {
    /// 0-based sweep point.
    pub index: usize,
    /// Trials run.
    pub trials: u64,
    /// The final summary of every (estimator, quantity), in output order
    /// (floats as exact bit patterns).
    pub summaries: Vec<QuantitySummary>,
}

/// The sweep point a checkpointed run was working on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointProgress {
    /// 0-based sweep point.
    pub index: usize,
    /// Chunks 0 … `chunks_done` − 1 are merged into `totals`.
    pub chunks_done: u64,
    /// The prefix-merged accumulators ((c₀ ⊕ c₁) ⊕ …), one per (estimator,
    /// quantity) in output order.
    pub totals: Vec<QuantityAccumulator>,
}

/// Everything a fixed-count run needs to continue where it stopped: the
/// summaries of the finished sweep points and the prefix-merged accumulators
/// of the point in progress. Given to [`Observer::checkpoint`](super::Observer::checkpoint) after every
/// wave; passed back through [`RunOptions::resume`](super::RunOptions::resume), the run skips the
/// finished points and chunks and ends with results bit-identical to an
/// uninterrupted run (the merge order is the same).
///
/// Serializable losslessly (serde; floats as bit patterns).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ResumeState {
    /// Finished sweep points, in order from point 0.
    pub finished: Vec<FinishedPoint>,
    /// The next point, if it has started.
    pub current: Option<PointProgress>,
}

impl ResumeState {
    /// Trials already run, given the chunk size of the run.
    pub fn trials_done(&self, points: &[(SweepPoint, Scenario)], chunk_size: usize) -> u64 {
        let finished: u64 = self.finished.iter().map(|f| f.trials).sum();
        let current = self.current.as_ref().map_or(0, |c| {
            points.get(c.index).map_or(0, |(_, sc)| {
                let r = chunk_range(c.chunks_done, chunk_size, sc.monte_carlo.trials);
                r.start
            })
        });
        finished + current
    }

    /// Whether every sweep point of `points` is finished.
    pub fn is_complete(&self, points: &[(SweepPoint, Scenario)]) -> bool {
        self.finished.len() == points.len()
    }
}

/// Check a resume state against the points before any work.
pub(super) fn check_resume(
    points: &[(SweepPoint, Scenario)],
    cfg: &EngineConfig,
    state: &ResumeState,
) -> Result<(), EngineError> {
    let bad = |m: String| Err(EngineError::Resume(m));
    let started = state.finished.len() + usize::from(state.current.is_some());
    if started > points.len() {
        return bad(format!(
            "the state covers {started} sweep points, the scenario has {}",
            points.len()
        ));
    }
    for (i, f) in state.finished.iter().enumerate() {
        let (point, sc) = &points[i];
        if f.index != point.index || f.trials != sc.monte_carlo.trials {
            return bad(format!(
                "finished entry {i} is sweep point {} with {} trials, expected point {} with {} trials",
                f.index, f.trials, point.index, sc.monte_carlo.trials
            ));
        }
        let plan = PointPlan::new(point.index, sc, cfg.quantiles, cfg.cpu)?;
        if f.summaries.len() != plan.slots.len() {
            return bad(format!(
                "sweep point {} holds {} summaries, the scenario has {} (estimator, quantity) pairs",
                f.index,
                f.summaries.len(),
                plan.slots.len()
            ));
        }
    }
    if let Some(c) = &state.current {
        let i = state.finished.len();
        let (point, sc) = &points[i];
        let n_chunks = chunk_count(sc.monte_carlo.trials, cfg.chunk_size);
        if c.index != point.index || c.chunks_done > n_chunks {
            return bad(format!(
                "the point in progress is sweep point {} with {} chunks done, expected point {} with at most {n_chunks} chunks",
                c.index, c.chunks_done, point.index
            ));
        }
        let plan = PointPlan::new(point.index, sc, cfg.quantiles, cfg.cpu)?;
        plan.check_accs(point.index, &c.totals, "the state")?;
        let done = chunk_range(c.chunks_done, cfg.chunk_size, sc.monte_carlo.trials).start;
        if let Some(t) = c.totals.iter().find(|t| t.trials() != done) {
            return bad(format!(
                "sweep point {}: an accumulator holds {} trials, but {} chunks are {done} trials",
                c.index,
                t.trials(),
                c.chunks_done
            ));
        }
    }
    Ok(())
}
