//! The per-chunk hot path: simulate, reduce and calibrate the trials of one
//! chunk into fresh accumulators.
//!
//! [`PointPlan`] holds everything fixed for one sweep point;
//! [`PointPlan::run_chunk`] runs a range of trials into fresh accumulators.

use std::ops::Range;

use magsonde_est::calib::{CalRecord, CalibrationConfig};
use magsonde_est::reduce::{ReductionConfig, Series, reduce_record};
use magsonde_sim::rng::RecordKey;
use magsonde_sim::sim::Simulator;

use super::{EngineError, FilterTruth, TrialRow};
use crate::analysis::{self, Quantity};
use crate::scenario::Scenario;
use crate::stats::{QuantileConfig, QuantityAccumulator};

/// Everything fixed for one sweep point.
pub(super) struct PointPlan<'a> {
    index: usize,
    seed: u64,
    sim: Simulator,
    /// Nominal angle of every record (what the calibration uses).
    angles: Vec<f64>,
    /// Spin-axis alignment error δ: records are simulated at angle + δ.
    angle_offset_deg: f64,
    fs: f64,
    scenario: &'a Scenario,
    reductions: Vec<ReductionConfig>,
    calibrations: Vec<CalibrationConfig>,
    /// (estimator index, quantity) of every accumulator, in output order.
    pub(super) slots: Vec<(usize, Quantity)>,
    truths: Vec<Option<f64>>,
    quantiles: QuantileConfig,
}

pub(super) struct ChunkOut {
    pub(super) accs: Vec<QuantityAccumulator>,
    pub(super) rows: Vec<TrialRow>,
}

impl<'a> PointPlan<'a> {
    pub(super) fn new(
        index: usize,
        sc: &'a Scenario,
        quantiles: QuantileConfig,
    ) -> Result<Self, EngineError> {
        let sim =
            Simulator::new(sc.sensor.clone(), sc.experiment.record.clone()).map_err(|error| {
                EngineError::Simulator {
                    point: index,
                    error,
                }
            })?;
        let spin = sc.experiment.record.spin_hz();
        let field = sc.experiment.record.field_magnitude();
        let ests = &sc.analysis.estimators;
        let mut slots = Vec::new();
        for (e, est) in ests.iter().enumerate() {
            slots.extend(est.quantities().into_iter().map(|q| (e, q)));
        }
        let truths = slots.iter().map(|(_, q)| q.truth(&sc.sensor)).collect();
        Ok(PointPlan {
            index,
            seed: sc.monte_carlo.seed,
            fs: sc.experiment.record.fs_hz(),
            angles: sc.experiment.record_angles(),
            angle_offset_deg: sc.experiment.angle_offset_deg,
            sim,
            scenario: sc,
            reductions: ests.iter().map(|e| e.reduction_config(spin)).collect(),
            calibrations: ests.iter().map(|e| e.calibration_config(field)).collect(),
            slots,
            truths,
            quantiles,
        })
    }

    pub(super) fn empty_accs(&self) -> Result<Vec<QuantityAccumulator>, EngineError> {
        self.truths
            .iter()
            .map(|&t| QuantityAccumulator::new(t, self.quantiles).map_err(EngineError::from))
            .collect()
    }

    pub(super) fn filter_truth(&self) -> FilterTruth {
        let r = self.sim.spin_response();
        FilterTruth {
            spin_gain: r.gain,
            spin_phase_deg: r.phase_rad.to_degrees(),
            dc_gain: self.sim.filter().dc_gain(),
        }
    }

    /// Run trials `range` into fresh accumulators.
    pub(super) fn run_chunk(
        &self,
        range: Range<u64>,
        want_rows: bool,
    ) -> Result<ChunkOut, EngineError> {
        let ests = &self.scenario.analysis.estimators;
        let mut accs = self.empty_accs()?;
        let mut rows = Vec::new();
        let mut buf: Vec<f64> = Vec::with_capacity(self.sim.kept_samples());
        let mut records: Vec<Vec<CalRecord>> =
            vec![Vec::with_capacity(self.angles.len()); ests.len()];
        let mut ok = vec![true; ests.len()];
        let mut results: Vec<Option<magsonde_est::calib::Calibration>> = vec![None; ests.len()];
        for trial in range {
            records.iter_mut().for_each(Vec::clear);
            ok.iter_mut().for_each(|o| *o = true);
            for (r, &angle) in self.angles.iter().enumerate() {
                let mut rng = RecordKey::new(self.seed, self.index as u64, trial, r as u64).rng();
                buf.clear();
                self.sim
                    .stream(angle + self.angle_offset_deg, &mut rng, |s| {
                        buf.push(s.output);
                    })
                    .map_err(|error| EngineError::Simulator {
                        point: self.index,
                        error,
                    })?;
                let series = Series::new(&buf, self.fs);
                for (e, red) in self.reductions.iter().enumerate() {
                    if !ok[e] {
                        continue;
                    }
                    match series.as_ref().ok().map(|s| reduce_record(s, red)) {
                        Some(Ok(rr)) => records[e].push(CalRecord {
                            angle_deg: angle,
                            average: rr.average.value,
                            amplitude: rr.amplitude.value,
                        }),
                        _ => ok[e] = false,
                    }
                }
            }
            for (e, est) in ests.iter().enumerate() {
                results[e] = if ok[e] {
                    est.calibrate(&records[e], &self.calibrations[e]).ok()
                } else {
                    None
                };
            }
            for (slot, &(e, q)) in self.slots.iter().enumerate() {
                let estimate = results[e].as_ref().and_then(|c| analysis::extract(c, q));
                match estimate {
                    Some(x) => accs[slot].push(x.value, Some(x.interval)),
                    None => accs[slot].push_failed(),
                }
                if want_rows {
                    rows.push(TrialRow {
                        sweep_point: self.index,
                        trial,
                        estimator: ests[e].name.clone(),
                        quantity: q,
                        estimate: estimate.filter(|x| x.value.is_finite()),
                    });
                }
            }
        }
        Ok(ChunkOut { accs, rows })
    }
}
