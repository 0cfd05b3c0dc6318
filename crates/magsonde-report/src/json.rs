//! The `magsonde calibrate --json` documents (the contract of docs/estimation.md): the
//! typed results of `magsonde_study` and `magsonde_est`, serialized with every reason as
//! the sentence [`crate::verdict`], [`crate::outliers`] or [`crate::warning`] writes for
//! it. The frequency analysis ([`Frequency`]), its verdicts ([`VerdictJson`]), a
//! calibration ([`CalibrationJson`], its outlier audits [`PolicyOutcomeJson`]), a warning
//! ([`WarningJson`]) and a recorded analysis ([`RecordedAnalysisJson`]) are views of the
//! typed values: the same keys in the same order as their types, a reason's sentence in
//! place of the typed reason.

use magsonde_est::calib::{
    CalLine, CalRecord, Calibration, CalibrationConfig, CommonScaleFit, Estimate, JointMountFit,
    RatioTest,
};
use magsonde_est::ols::LinearFit;
use magsonde_est::outliers::{
    AfterFit, BonferroniStep, Downweight, OutlierPolicy, PolicyOutcome, Removal, StopReason,
};
use magsonde_est::rate_models::{
    BoundaryLrt, Evidence, Explanation, LatencyMode, LatencyUse, Misfit, ModelFit, ModelName,
    NextRate, RateAnalysis, Residual, Verdict,
};
use magsonde_est::reduce::Reduction;
use magsonde_study::calibration::{OneRateCalibration, PreparedData, ReducedRecord};
use magsonde_study::recorded::{
    ClippedRecords, RateCalibration, RateRow, RecordedAnalysis, Warning, WarningCode,
};
use serde::Serialize;

use crate::{outliers, verdict, warning};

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
    pub hints: Vec<String>,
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
    pub rates: Vec<RateCalibrationJson<'a>>,
    /// The frequency analysis.
    pub frequency: Option<Frequency<'a>>,
    /// The pooled calibration.
    pub pooled: Option<CalibrationJson<'a>>,
    /// Warnings and notes.
    pub warnings: Vec<WarningJson>,
    /// The verdict the frequency analysis gave, when it was withheld.
    pub withheld_verdict: Option<VerdictJson<'a>>,
}

impl<'a> RecordedAnalysisJson<'a> {
    /// The view of `a`.
    #[must_use]
    pub fn new(a: &'a RecordedAnalysis) -> Self {
        RecordedAnalysisJson {
            rates: a.rates.iter().map(RateCalibrationJson::new).collect(),
            frequency: a.frequency.as_ref().map(Frequency::new),
            pooled: a.pooled.as_ref().map(CalibrationJson::new),
            warnings: WarningJson::all(&a.warnings),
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
    pub calibration: CalibrationJson<'a>,
    /// Time series at one spin rate: the frequency analysis (verdict `undecided`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency: Option<Frequency<'a>>,
    /// Figure files written with --plots.
    pub figures: Vec<String>,
    /// The sanity checks' warnings.
    pub warnings: Vec<WarningJson>,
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
            calibration: CalibrationJson::new(&result.calibration),
            frequency: result.frequency.as_ref().map(Frequency::new),
            figures,
            warnings: WarningJson::all(&data.warnings),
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

/// A warning as the JSON contract has it: `{code, message}`, the message the sentence of
/// [`warning::message`].
#[derive(Debug, Serialize)]
pub struct WarningJson {
    /// What kind.
    pub code: WarningCode,
    /// The sentence.
    pub message: String,
}

impl WarningJson {
    /// The views of `ws`, in order.
    #[must_use]
    pub fn all(ws: &[Warning]) -> Vec<Self> {
        ws.iter()
            .map(|w| WarningJson {
                code: w.code,
                message: warning::message(w),
            })
            .collect()
    }
}

/// A removed observation as the JSON contract has it, the reason the sentence of
/// [`outliers::removal_reason`].
#[derive(Debug, Serialize)]
pub struct RemovalJson {
    /// 1-based number in the original input.
    pub obs: usize,
    /// Why, in words.
    pub reason: String,
    /// Its externally studentized residual in the fit it was removed from.
    pub statistic: Option<f64>,
    /// Its Bonferroni-adjusted p-value there.
    pub p_adjusted: Option<f64>,
}

/// A downweighted observation as the JSON contract has it, the reason the sentence of
/// [`outliers::downweight_reason`].
#[derive(Debug, Serialize)]
pub struct DownweightJson {
    /// 1-based number in the original input.
    pub obs: usize,
    /// Final IRLS weight.
    pub weight: f64,
    /// Final scaled residual.
    pub scaled_resid: f64,
    /// Why, in words.
    pub reason: String,
}

/// An outlier policy's audit as the JSON contract has it (the keys of [`PolicyOutcome`]),
/// every reason a sentence.
#[derive(Debug, Serialize)]
pub struct PolicyOutcomeJson<'a> {
    /// The policy applied.
    pub policy: &'a OutlierPolicy,
    /// Its CLI form.
    pub policy_label: &'a str,
    /// OLS fit of all observations.
    pub before: &'a LinearFit,
    /// Fit after the policy.
    pub after: &'a AfterFit,
    /// Observations in `after`.
    pub kept: &'a [usize],
    /// Removed observations.
    pub removed: Vec<RemovalJson>,
    /// Downweighted observations.
    pub downweighted: Vec<DownweightJson>,
    /// One weight per observation.
    pub weights: &'a [f64],
    /// The Bonferroni tests.
    pub steps: &'a [BonferroniStep],
    /// Why the Bonferroni iteration stopped.
    pub stop: Option<StopReason>,
}

impl<'a> PolicyOutcomeJson<'a> {
    /// The view of `o`.
    #[must_use]
    pub fn new(o: &'a PolicyOutcome) -> Self {
        let removal = |r: &Removal| RemovalJson {
            obs: r.obs,
            reason: outliers::removal_reason(&r.reason),
            statistic: r.statistic,
            p_adjusted: r.p_adjusted,
        };
        let downweight = |d: &Downweight| DownweightJson {
            obs: d.obs,
            weight: d.weight,
            scaled_resid: d.scaled_resid,
            reason: outliers::downweight_reason(d),
        };
        PolicyOutcomeJson {
            policy: &o.policy,
            policy_label: &o.policy_label,
            before: &o.before,
            after: &o.after,
            kept: &o.kept,
            removed: o.removed.iter().map(removal).collect(),
            downweighted: o.downweighted.iter().map(downweight).collect(),
            weights: &o.weights,
            steps: &o.steps,
            stop: o.stop,
        }
    }
}

/// A calibration line as the JSON contract has it (the keys of [`CalLine`]).
#[derive(Debug, Serialize)]
pub struct CalLineJson<'a> {
    /// `average` or `amplitude`.
    pub role: &'static str,
    /// Name of the regressor.
    pub x_name: &'static str,
    /// Regressor values.
    pub x: &'a [f64],
    /// Response values.
    pub y: &'a [f64],
    /// The outlier audit.
    pub outcome: PolicyOutcomeJson<'a>,
    /// Final intercept.
    pub intercept: &'a Estimate,
    /// Final slope.
    pub slope: &'a Estimate,
    /// Final residual variance.
    pub scale: f64,
    /// 0-based indices of the records used.
    pub kept: &'a [usize],
}

impl<'a> CalLineJson<'a> {
    /// The view of `l`.
    #[must_use]
    pub fn new(l: &'a CalLine) -> Self {
        CalLineJson {
            role: l.role.name(),
            x_name: l.x_name,
            x: &l.x,
            y: &l.y,
            outcome: PolicyOutcomeJson::new(&l.outcome),
            intercept: &l.intercept,
            slope: &l.slope,
            scale: l.scale,
            kept: &l.kept,
        }
    }
}

/// A calibration as the JSON contract has it (the keys of [`Calibration`]), its outlier
/// audits with their reasons as sentences.
#[derive(Debug, Serialize)]
pub struct CalibrationJson<'a> {
    /// The configuration used.
    pub config: &'a CalibrationConfig,
    /// Bias b.
    pub bias: &'a Estimate,
    /// The average line.
    pub average_line: Option<CalLineJson<'a>>,
    /// The amplitude line.
    pub amplitude_line: CalLineJson<'a>,
    /// The intercept-only fit of the averages.
    pub bias_fit: Option<PolicyOutcomeJson<'a>>,
    /// Sf_avg.
    pub sf_average: Option<&'a Estimate>,
    /// Sf_amp.
    pub sf_amplitude: &'a Estimate,
    /// The ratio test.
    pub ratio: Option<&'a RatioTest>,
    /// The Eq 4 joint fit.
    pub common_scale: Option<&'a CommonScaleFit>,
    /// The joint (b, Sf, θ₂) fit.
    pub joint_mount: Option<&'a JointMountFit>,
}

impl<'a> CalibrationJson<'a> {
    /// The view of `c`.
    #[must_use]
    pub fn new(c: &'a Calibration) -> Self {
        CalibrationJson {
            config: &c.config,
            bias: &c.bias,
            average_line: c.average_line.as_ref().map(CalLineJson::new),
            amplitude_line: CalLineJson::new(&c.amplitude_line),
            bias_fit: c.bias_fit.as_ref().map(PolicyOutcomeJson::new),
            sf_average: c.sf_average.as_ref(),
            sf_amplitude: &c.sf_amplitude,
            ratio: c.ratio.as_ref(),
            common_scale: c.common_scale.as_ref(),
            joint_mount: c.joint_mount.as_ref(),
        }
    }
}

/// One rate of a recorded analysis as the JSON contract has it (the keys of
/// [`RateCalibration`]).
#[derive(Debug, Serialize)]
pub struct RateCalibrationJson<'a> {
    /// Rate (Hz).
    pub spin_hz: f64,
    /// The table row.
    pub row: &'a RateRow,
    /// Records left out of the amplitude line for samples at the ADC rails.
    pub clipped_left_out: &'a ClippedRecords,
    /// Records with samples at the rails kept in the amplitude line.
    pub clipped_kept: &'a ClippedRecords,
    /// Per-record reductions.
    pub reductions: &'a [magsonde_study::recorded::ReducedRecord],
    /// The records calibrated.
    pub records: &'a [CalRecord],
    /// The calibration.
    pub calibration: CalibrationJson<'a>,
}

impl<'a> RateCalibrationJson<'a> {
    /// The view of `r`.
    #[must_use]
    pub fn new(r: &'a RateCalibration) -> Self {
        RateCalibrationJson {
            spin_hz: r.spin_hz,
            row: &r.row,
            clipped_left_out: &r.clipped_left_out,
            clipped_kept: &r.clipped_kept,
            reductions: &r.reductions,
            records: &r.records,
            calibration: CalibrationJson::new(&r.calibration),
        }
    }
}
