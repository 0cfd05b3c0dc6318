//! The per-chunk hot path: simulate, reduce and calibrate the trials of one
//! chunk into fresh accumulators.
//!
//! [`PointPlan`] holds everything fixed for one sweep point;
//! [`PointPlan::run_chunk`] runs a range of trials into fresh accumulators.
//!
//! # Speed
//!
//! Per record, the simulator streams blocks of kept samples
//! ([`Simulator::stream_outputs`]) straight into a
//! [`StreamingReducer`] for every estimator whose reductions allow it (mean
//! over whole cycles, `mean_all` or midrange, with p2p); the record is
//! buffered only for an estimator that needs the whole record (RMS, sine
//! fits, a fractional-cycle window). Per trial, an estimator without outlier
//! removal or joint fits is calibrated by the closed forms of
//! [`lines`] (estimates and intervals only), falling back to
//! [`calibrate`](magsonde_est::calib::calibrate) for anything unusual; every
//! other estimator calls `calibrate`. Both paths give the same results as
//! buffering every record and calling `reduce_record` and `calibrate` (the
//! reductions bit for bit, the lean calibration to rounding), see
//! `crates/magsonde-mc/tests/it/engine_lean_calibration.rs`. The buffers, reducers and record
//! lists are allocated once per chunk.

mod lines;

use std::ops::Range;

use magsonde_est::calib::{CalRecord, CalibrationConfig};
use magsonde_est::reduce::{
    RecordReduction, ReduceError, ReductionConfig, Series, StreamingReducer, reduce_record,
};
use magsonde_sim::CpuPath;
use magsonde_sim::error::SimError;
use magsonde_sim::noise::Noise;
use magsonde_sim::rng::{RecordKey, RecordRng};
use magsonde_sim::sim::Simulator;
use magsonde_sim::spec::RollPhase;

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
    /// Per slot: the estimate on the noise-free records ([`noise_free_values`]).
    noise_free: Vec<Option<f64>>,
    quantiles: QuantileConfig,
    /// Per estimator: a streaming reducer template, or `None` (buffered).
    streaming: Vec<Option<StreamingReducer>>,
    /// Per estimator: the lean calibration, or `None` (`calibrate`).
    lean: Vec<Option<lines::LeanCalibration>>,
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
        cpu: CpuPath,
    ) -> Result<Self, EngineError> {
        let sim = Simulator::new(sc.sensor.clone(), sc.experiment.record.clone())
            .map_err(|error| EngineError::Simulator {
                point: index,
                error,
            })?
            .with_cpu_path(cpu);
        let spin = sc.experiment.record.spin_hz();
        let field = sc.experiment.record.field_magnitude();
        let ests = &sc.analysis.estimators;
        let mut slots = Vec::new();
        for (e, est) in ests.iter().enumerate() {
            slots.extend(est.quantities().into_iter().map(|q| (e, q)));
        }
        let truths = slots.iter().map(|(_, q)| q.truth(&sc.sensor)).collect();
        let reductions: Vec<ReductionConfig> =
            ests.iter().map(|e| e.reduction_config(spin)).collect();
        let calibrations: Vec<CalibrationConfig> =
            ests.iter().map(|e| e.calibration_config(field)).collect();
        let fs = sc.experiment.record.fs_hz();
        let streaming = reductions
            .iter()
            .map(|r| StreamingReducer::new(sim.kept_samples(), fs, r))
            .collect();
        let angles = sc.experiment.record_angles();
        let lean = ests
            .iter()
            .zip(&calibrations)
            .map(|(e, c)| lines::LeanCalibration::new(e, c, &angles))
            .collect();
        let noise_free = noise_free_values(index, sc, &slots, &reductions, &calibrations)?;
        Ok(PointPlan {
            index,
            seed: sc.monte_carlo.seed,
            fs,
            angles,
            angle_offset_deg: sc.experiment.angle_offset_deg,
            sim,
            scenario: sc,
            reductions,
            calibrations,
            slots,
            truths,
            noise_free,
            quantiles,
            streaming,
            lean,
        })
    }

    pub(super) fn empty_accs(&self) -> Result<Vec<QuantityAccumulator>, EngineError> {
        self.truths
            .iter()
            .zip(&self.noise_free)
            .map(|(&t, &nf)| {
                QuantityAccumulator::new(t, self.quantiles)
                    .and_then(|a| a.with_noise_free(nf))
                    .map_err(EngineError::from)
            })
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
        let mut accs = self.empty_accs()?;
        let mut rows = Vec::new();
        let mut t = TrialScratch::new(self);
        for trial in range {
            self.simulate_trial(trial, &mut t)?;
            self.reduce_trial(&mut t);
            self.calibrate_trial(&mut t);
            self.push_trial(trial, &t, &mut accs, want_rows.then_some(&mut rows));
        }
        Ok(ChunkOut { accs, rows })
    }

    /// Simulates every record of `trial` in one pass (lock-step where the
    /// block kernel applies; bit for bit the records one at a time), each
    /// block folded into its record's reducers (and buffer) as it comes.
    fn simulate_trial(&self, trial: u64, t: &mut TrialScratch) -> Result<(), EngineError> {
        let n_rec = self.angles.len();
        let buffered = t.buffered;
        t.records.iter_mut().for_each(Vec::clear);
        t.ok.iter_mut().for_each(|o| *o = true);
        t.rngs.clear();
        t.rngs.extend(
            (0..n_rec).map(|r| RecordKey::new(self.seed, self.index as u64, trial, r as u64).rng()),
        );
        for (buf, reds) in t.bufs.iter_mut().zip(t.reducers.iter_mut()) {
            buf.clear();
            reds.iter_mut().flatten().for_each(StreamingReducer::reset);
        }
        let (reducers, bufs) = (&mut t.reducers, &mut t.bufs);
        self.sim
            .stream_outputs_group(
                &t.sim_angles,
                &mut t.rngs,
                #[inline(always)]
                |r, out| {
                    for red in reducers[r].iter_mut().flatten() {
                        red.push(out);
                    }
                    if buffered {
                        bufs[r].extend_from_slice(out);
                    }
                },
            )
            .map_err(|error| EngineError::Simulator {
                point: self.index,
                error,
            })
    }

    /// Reduces every record of the trial for every estimator still ok (from
    /// its streaming reducer, or from the buffered record); an estimator whose
    /// reduction of a record fails is not ok for the rest of the trial.
    fn reduce_trial(&self, t: &mut TrialScratch) {
        for (r, &angle) in self.angles.iter().enumerate() {
            let series = if t.buffered {
                Some(Series::new(&t.bufs[r], self.fs))
            } else {
                None
            };
            for (e, red) in self.reductions.iter().enumerate() {
                if !t.ok[e] {
                    continue;
                }
                let reduced: Result<RecordReduction, ReduceError> =
                    match (&t.reducers[r][e], &series) {
                        (Some(s), _) => s.finish(),
                        (None, Some(Ok(series))) => reduce_record(series, red),
                        (None, Some(Err(err))) => Err(err.clone()),
                        (None, None) => unreachable!("buffered when any reducer is missing"),
                    };
                match reduced {
                    Ok(rr) => t.records[e].push(CalRecord::from_reduction(angle, &rr)),
                    Err(_) => t.ok[e] = false,
                }
            }
        }
    }

    /// Calibrates the trial's records for every ok estimator: the lean
    /// calibration where it applies, else the full one (`None` on failure).
    fn calibrate_trial(&self, t: &mut TrialScratch) {
        let ests = &self.scenario.analysis.estimators;
        for (e, est) in ests.iter().enumerate() {
            t.results[e] = if t.ok[e] {
                match self.lean[e]
                    .as_ref()
                    .and_then(|l| l.calibrate(&t.records[e]))
                {
                    Some(lean) => Some(Estimates::Lean(lean)),
                    None => est
                        .calibrate(&t.records[e], &self.calibrations[e])
                        .ok()
                        .map(|c| Estimates::Full(Box::new(c))),
                }
            } else {
                None
            };
        }
    }

    /// Pushes the trial's estimate of every slot (or a failure) into `accs`,
    /// and its trial rows into `rows` when given.
    fn push_trial(
        &self,
        trial: u64,
        t: &TrialScratch,
        accs: &mut [QuantityAccumulator],
        mut rows: Option<&mut Vec<TrialRow>>,
    ) {
        let ests = &self.scenario.analysis.estimators;
        for (slot, &(e, q)) in self.slots.iter().enumerate() {
            let estimate = t.results[e].as_ref().and_then(|c| match c {
                Estimates::Lean(l) => l.extract(q),
                Estimates::Full(c) => analysis::extract(c, q),
            });
            match estimate {
                Some(x) => accs[slot].push(x.value, Some(x.interval)),
                None => accs[slot].push_failed(),
            }
            if let Some(rows) = rows.as_deref_mut() {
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
}

/// The per-trial working storage of [`PointPlan::run_chunk`], reused from
/// trial to trial.
struct TrialScratch {
    /// Whether an estimator needs the whole record (no streaming reducer).
    buffered: bool,
    /// Per record: its samples (only when `buffered`); the records of a trial
    /// are simulated together, so each keeps its own.
    bufs: Vec<Vec<f64>>,
    /// Per record: one streaming reducer per estimator.
    reducers: Vec<Vec<Option<StreamingReducer>>>,
    /// The simulated angles (nominal plus the angle offset).
    sim_angles: Vec<f64>,
    /// Per record: its random stream.
    rngs: Vec<RecordRng>,
    /// Per estimator: the trial's reduced records.
    records: Vec<Vec<CalRecord>>,
    /// Per estimator: every record reduced.
    ok: Vec<bool>,
    /// Per estimator: the trial's calibration.
    results: Vec<Option<Estimates>>,
}

impl TrialScratch {
    /// Empty storage for the records and estimators of `plan`.
    fn new(plan: &PointPlan<'_>) -> Self {
        let n_est = plan.scenario.analysis.estimators.len();
        let buffered = plan.streaming.iter().any(Option::is_none);
        let n_rec = plan.angles.len();
        TrialScratch {
            buffered,
            bufs: (0..n_rec)
                .map(|_| Vec::with_capacity(if buffered { plan.sim.kept_samples() } else { 0 }))
                .collect(),
            reducers: vec![plan.streaming.clone(); n_rec],
            sim_angles: plan
                .angles
                .iter()
                .map(|&a| a + plan.angle_offset_deg)
                .collect(),
            rngs: Vec::with_capacity(n_rec),
            records: vec![Vec::with_capacity(n_rec); n_est],
            ok: vec![true; n_est],
            results: vec![None; n_est],
        }
    }
}

/// Roll phases at which a random-phase point's noise-free records are
/// simulated: K = [`NOISE_FREE_PHASES`] equally spaced phases 2π(k + ½)/K.
pub const NOISE_FREE_PHASES: usize = 64;

/// The sensor and record of `sc` with every random draw off: no white
/// noise and no bias random walk, no clock jitter, and a random roll phase
/// replaced by `phase` (rad). Everything deterministic stays as configured
/// (transfer, roll-off and its discretization, warm-up, oversampling, the
/// ADC's quantization and saturation).
pub(crate) fn noise_free_simulator(sc: &Scenario, phase: f64) -> Result<Simulator, SimError> {
    let sensor = sc.sensor.clone().with_noise(Noise::none());
    let mut record = sc.experiment.record.clone().with_jitter_s(0.0)?;
    if record.roll_phase() == RollPhase::Random {
        record = record.with_roll_phase(RollPhase::FixedRad(phase))?;
    }
    Simulator::new(sensor, record)
}

/// Per slot, the estimate on the noise-free records of point `index`: each
/// record simulated by [`noise_free_simulator`] at the angles of a trial,
/// reduced by the estimator exactly as a trial is (`reduce_record`, which
/// agrees with the streaming path), and the reduced records calibrated
/// (`calibrate`, which agrees with the lean path). `None` where a reduction
/// or the calibration fails, or the value is not finite.
///
/// With a random roll phase the reduced values (average and amplitude) of
/// each record are the mean over the K = [`NOISE_FREE_PHASES`] phases
/// φₖ = 2π(k + ½)/K (the midpoint rule):
///
/// ```text
/// ȳᵢ = (1/K) Σₖ yᵢ(φₖ)          (record i, reduced value y, noise off)
/// ```
///
/// since each trial draws an independent phase per record, this is the
/// expectation the trials' reduced values converge to as the noise vanishes
/// (to the accuracy of the K-point rule: for a (max − min)/2 amplitude with
/// n samples per cycle, whose exact mean is A·(n/π)·sin(π/n), 4·10⁻⁴
/// relative at n = 16; smooth reductions converge much faster), and the calibration's lines are
/// linear in the y's, so the noise-free slopes, biases and scale factors
/// are the trials' limits too; the ratio is the ratio of those limits. A
/// (max − min)/2 amplitude of a record whose samples lock to the spin cycle
/// depends on the phase (the samples hit the crests or not), which a single
/// phase would not show. With a fixed phase that phase is used. The chain
/// makes no random draw, so the values depend neither on the seed nor on
/// the trial (a test checks it).
fn noise_free_values(
    index: usize,
    sc: &Scenario,
    slots: &[(usize, Quantity)],
    reductions: &[ReductionConfig],
    calibrations: &[CalibrationConfig],
) -> Result<Vec<Option<f64>>, EngineError> {
    let sim_err = |error| EngineError::Simulator {
        point: index,
        error,
    };
    let sims = noise_free_phases(sc)
        .iter()
        .map(|&p| noise_free_simulator(sc, p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(sim_err)?;
    let fs = sc.experiment.record.fs_hz();
    let ests = &sc.analysis.estimators;
    let mut records: Vec<Option<Vec<CalRecord>>> = vec![Some(Vec::new()); ests.len()];
    let mut buf = Vec::new();
    // A fixed stream, which the chain does not consume.
    let mut rng = RecordKey::new(0, 0, 0, 0).rng();
    for &angle in &sc.experiment.record_angles() {
        let sim_angle = angle + sc.experiment.angle_offset_deg;
        let sums = reduced_sums(&sims, (sim_angle, fs), reductions, (&mut buf, &mut rng))
            .map_err(sim_err)?;
        let k = sims.len() as f64;
        for (list, sum) in records.iter_mut().zip(&sums) {
            *list = match (list.take(), sum) {
                (Some(mut list), Some((a, m))) => {
                    list.push(CalRecord {
                        angle_deg: angle,
                        average: a / k,
                        amplitude: m / k,
                    });
                    Some(list)
                }
                _ => None,
            };
        }
    }
    let cals: Vec<Option<magsonde_est::calib::Calibration>> = ests
        .iter()
        .zip(&records)
        .zip(calibrations)
        .map(|((est, r), cfg)| r.as_ref().and_then(|r| est.calibrate(r, cfg).ok()))
        .collect();
    Ok(slots
        .iter()
        .map(|&(e, q)| {
            cals[e]
                .as_ref()
                .and_then(|c| analysis::extract(c, q))
                .map(|x| x.value)
                .filter(|v| v.is_finite())
        })
        .collect())
}

/// The roll phases of the noise-free records: the K = [`NOISE_FREE_PHASES`]
/// midpoints 2π(k + ½)/K for a random roll phase, else one (unused) phase.
fn noise_free_phases(sc: &Scenario) -> Vec<f64> {
    if sc.experiment.record.roll_phase() == RollPhase::Random {
        (0..NOISE_FREE_PHASES)
            .map(|k| std::f64::consts::TAU * (k as f64 + 0.5) / NOISE_FREE_PHASES as f64)
            .collect()
    } else {
        vec![0.0]
    }
}

/// Per reduction: the sums over the noise-free simulators `sims` of one
/// record's reduced (average, amplitude) at the simulated angle, sampled at
/// `fs`; `None` where a reduction fails. `buf` holds the samples, `rng` is
/// the fixed stream the chain does not consume.
fn reduced_sums(
    sims: &[Simulator],
    (sim_angle, fs): (f64, f64),
    reductions: &[ReductionConfig],
    (buf, rng): (&mut Vec<f64>, &mut RecordRng),
) -> Result<Vec<Option<(f64, f64)>>, SimError> {
    let mut sums: Vec<Option<(f64, f64)>> = vec![Some((0.0, 0.0)); reductions.len()];
    for sim in sims {
        buf.clear();
        sim.stream_outputs(sim_angle, rng, |out| buf.extend_from_slice(out))?;
        let series = Series::new(buf, fs);
        for (e, red) in reductions.iter().enumerate() {
            let reduced = match &series {
                Ok(series) => reduce_record(series, red).ok(),
                Err(_) => None,
            };
            sums[e] = match (sums[e], reduced) {
                (Some((a, m)), Some(rr)) => Some((a + rr.average.value, m + rr.amplitude.value)),
                _ => None,
            };
        }
    }
    Ok(sums)
}

/// One estimator's calibration of one trial.
#[derive(Debug, Clone)]
enum Estimates {
    Lean(lines::LeanResult),
    Full(Box<magsonde_est::calib::Calibration>),
}
