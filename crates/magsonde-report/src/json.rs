//! The `magsonde calibrate --json` documents (the contract of docs/estimation.md): the
//! typed results of `magsonde_study` and `magsonde_est`, serialized with every reason as
//! the sentence [`crate::verdict`] writes for it. The frequency analysis
//! ([`Frequency`]), its verdicts ([`VerdictJson`]) and a recorded analysis
//! ([`RecordedAnalysisJson`]) are views of the typed values: the same keys in the same
//! order as their types, a reason's sentence in place of the typed reason.

use magsonde_est::calib::{CalRecord, Calibration};
use magsonde_est::rate_models::{
    BoundaryLrt, Evidence, Explanation, LatencyMode, LatencyUse, Misfit, ModelFit, ModelName,
    NextRate, RateAnalysis, Residual, Verdict,
};
use magsonde_est::reduce::Reduction;
use magsonde_study::calibration::{OneRateCalibration, PreparedData, ReducedRecord};
use magsonde_study::recorded::{RateCalibration, RecordedAnalysis, Warning};
use serde::Serialize;

use crate::verdict;

/// A verdict as the JSON contract has it: `{explanation, model, reason, evidence,
/// rescaled, lrt, misfit}`, the reason a sentence.
#[derive(Debug, Serialize)]
pub struct VerdictJson<'a> {
    /// rolloff, constant, undecided or misfit.
    pub explanation: Explanation,
    /// The model it rests on.
    pub model: Option<ModelName>,
    /// The sentence of [`verdict::reason`].
    pub reason: String,
    /// Which data decided.
    pub evidence: Option<Evidence>,
    /// Whether the statistics were divided by a reduced χ².
    pub rescaled: bool,
    /// The test behind it.
    pub lrt: Option<BoundaryLrt>,
    /// What does not fit (misfit only).
    pub misfit: Option<MisfitJson<'a>>,
}

impl<'a> VerdictJson<'a> {
    /// The view of `v`.
    #[must_use]
    pub fn new(v: &'a Verdict) -> Self {
        VerdictJson {
            explanation: v.explanation,
            model: v.model,
            reason: verdict::reason(&v.reason),
            evidence: v.evidence,
            rescaled: v.rescaled,
            lrt: v.lrt,
            misfit: v.misfit().map(MisfitJson::new),
        }
    }
}

/// A misfit as the JSON contract has it, the hints as sentences ([`verdict::hint`]).
#[derive(Debug, Serialize)]
pub struct MisfitJson<'a> {
    /// The best model.
    pub model: ModelName,
    /// Its lack-of-fit p.
    pub p_lack_of_fit: f64,
    /// The threshold.
    pub threshold: f64,
    /// χ² of the ratios.
    pub chi2_gain: f64,
    /// Ratios.
    pub n_gain: usize,
    /// χ² of the phase lags.
    pub chi2_phase: f64,
    /// Phase lags.
    pub n_phase: usize,
    /// The largest standardized residuals.
    pub worst: &'a [Residual],
    /// What to try, one sentence each.
    pub hints: Vec<&'static str>,
}

impl<'a> MisfitJson<'a> {
    /// The view of `m`.
    #[must_use]
    pub fn new(m: &'a Misfit) -> Self {
        MisfitJson {
            model: m.model,
            p_lack_of_fit: m.p_lack_of_fit,
            threshold: m.threshold,
            chi2_gain: m.chi2_gain,
            n_gain: m.n_gain,
            chi2_phase: m.chi2_phase,
            n_phase: m.n_phase,
            worst: &m.worst,
            hints: m.hints.iter().map(|h| verdict::hint(*h)).collect(),
        }
    }
}

/// The latency's use as the JSON contract has it: `{mode, seconds, reason}`.
#[derive(Debug, Serialize)]
pub struct LatencyJson {
    /// Estimated, fixed or assumed 0.
    pub mode: LatencyMode,
    /// The fixed value (seconds), `None` when estimated.
    pub seconds: Option<f64>,
    /// The sentence of [`verdict::latency_reason`].
    pub reason: String,
}

impl LatencyJson {
    /// The view of `l`.
    #[must_use]
    pub fn new(l: &LatencyUse) -> Self {
        LatencyJson {
            mode: l.mode,
            seconds: l.seconds,
            reason: verdict::latency_reason(&l.reason),
        }
    }
}

/// The frequency analysis as the JSON contract has it (`frequency`).
#[derive(Debug, Serialize)]
pub struct Frequency<'a> {
    /// Number of distinct rates.
    pub n_rates: usize,
    /// Whether phases were given.
    pub has_phase: bool,
    /// The fitted models.
    pub models: &'a [ModelFit],
    /// Models not fitted, each with the sentence of [`verdict::skip_reason`].
    pub skipped: Vec<(ModelName, String)>,
    /// The verdict.
    pub verdict: VerdictJson<'a>,
    /// The verdict without rescaling.
    pub verdict_without_rescaling: Option<VerdictJson<'a>>,
    /// The rescaled verdict beside a misfit.
    pub rescaled_verdict: Option<VerdictJson<'a>>,
    /// What the analysis did with the latency τ.
    pub latency: LatencyJson,
    /// Which rate next.
    pub next_rate: Option<&'a NextRate>,
}

impl<'a> Frequency<'a> {
    /// The view of `a`.
    #[must_use]
    pub fn new(a: &'a RateAnalysis) -> Self {
        Frequency {
            n_rates: a.n_rates,
            has_phase: a.has_phase,
            models: &a.models,
            skipped: a
                .skipped
                .iter()
                .map(|(m, r)| (*m, verdict::skip_reason(r)))
                .collect(),
            verdict: VerdictJson::new(&a.verdict),
            verdict_without_rescaling: a.verdict_without_rescaling.as_ref().map(VerdictJson::new),
            rescaled_verdict: a.rescaled_verdict.as_ref().map(VerdictJson::new),
            latency: LatencyJson::new(&a.latency),
            next_rate: a.next_rate.as_ref(),
        }
    }
}

/// A recorded multi-rate analysis as the JSON contract has it.
#[derive(Debug, Serialize)]
pub struct RecordedAnalysisJson<'a> {
    /// Per rate, ascending.
    pub rates: &'a [RateCalibration],
    /// The frequency analysis.
    pub frequency: Option<Frequency<'a>>,
    /// The pooled calibration.
    pub pooled: Option<&'a Calibration>,
    /// Warnings and notes.
    pub warnings: &'a [Warning],
    /// The verdict the frequency analysis gave, when it was withheld.
    pub withheld_verdict: Option<VerdictJson<'a>>,
}

impl<'a> RecordedAnalysisJson<'a> {
    /// The view of `a`.
    #[must_use]
    pub fn new(a: &'a RecordedAnalysis) -> Self {
        RecordedAnalysisJson {
            rates: &a.rates,
            frequency: a.frequency.as_ref().map(Frequency::new),
            pooled: a.pooled.as_ref(),
            warnings: &a.warnings,
            withheld_verdict: a.withheld_verdict.as_ref().map(VerdictJson::new),
        }
    }
}

/// The input part of `magsonde calibrate --json` for one data set.
#[derive(Debug, Serialize)]
pub struct InputJson<'a> {
    /// The file.
    pub file: String,
    /// The data set's name.
    pub name: &'a str,
    /// `time_series` or `reduced_table`.
    pub kind: &'static str,
    /// Time series: the level reduction.
    pub level_reduction: Option<Reduction>,
    /// Time series: the amplitude reduction.
    pub amplitude_reduction: Option<Reduction>,
}

/// The whole `magsonde calibrate --json` output of one data set (schema in
/// docs/estimation.md).
#[derive(Debug, Serialize)]
pub struct CalibrateJson<'a> {
    /// Always `magsonde`.
    pub program: &'static str,
    /// Program version.
    pub version: &'a str,
    /// The input.
    pub input: InputJson<'a>,
    /// Per-record reductions (time-series input only).
    pub reductions: Option<&'a [ReducedRecord]>,
    /// The calibration records.
    pub records: &'a [CalRecord],
    /// The calibration.
    pub calibration: &'a Calibration,
    /// Time series at one spin rate: the frequency analysis (verdict `undecided`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency: Option<Frequency<'a>>,
    /// Figure files written with --plots.
    pub figures: Vec<String>,
    /// The sanity checks' warnings.
    pub warnings: &'a [Warning],
}

impl<'a> CalibrateJson<'a> {
    /// The document of `data` calibrated as `result`, read from `file`.
    #[must_use]
    pub fn new(
        version: &'a str,
        file: String,
        name: &'a str,
        data: &'a PreparedData,
        result: &'a OneRateCalibration,
        figures: Vec<String>,
    ) -> Self {
        CalibrateJson {
            program: "magsonde",
            version,
            input: InputJson {
                file,
                name,
                kind: if data.reductions.is_some() {
                    "time_series"
                } else {
                    "reduced_table"
                },
                level_reduction: data.methods.map(|m| m.0),
                amplitude_reduction: data.methods.map(|m| m.1),
            },
            reductions: data.reductions.as_deref(),
            records: &data.records,
            calibration: &result.calibration,
            frequency: result.frequency.as_ref().map(Frequency::new),
            figures,
            warnings: &data.warnings,
        }
    }
}

/// The input part of the `--json` output of a multi-rate recording.
#[derive(Debug, Serialize)]
pub struct RecordedInputJson<'a> {
    /// The file(s) or run sheet.
    pub file: &'a str,
    /// Always `time_series`.
    pub kind: &'static str,
    /// The level reduction.
    pub level_reduction: Reduction,
    /// The amplitude reduction.
    pub amplitude_reduction: Reduction,
    /// Relative tolerance of one rate.
    pub rate_tolerance: f64,
}

/// The `--json` output of a multi-rate recording (docs/estimation.md,
/// "Recorded multi-rate experiments").
#[derive(Debug, Serialize)]
pub struct RecordedJson<'a> {
    /// Always `magsonde`.
    pub program: &'static str,
    /// Program version.
    pub version: &'a str,
    /// The input.
    pub input: RecordedInputJson<'a>,
    /// The analysis.
    #[serde(flatten)]
    pub analysis: RecordedAnalysisJson<'a>,
    /// Figure files written with --plots.
    pub figures: Vec<String>,
}
