//! The sentences of `report::verdict`, one row per case of each typed reason, against the
//! sentences written out by hand (the wording `magsonde calibrate` prints, byte for
//! byte), and the `--json` view against the typed serialization with each reason replaced
//! by its sentence.

use magsonde_est::rate_models::{
    BoundaryLrt, Evidence, FailingParts, Latency, LatencyReason, Misfit, MisfitHint, ModelName,
    Param, RateModelConfig, RatePoint, Residual, RolloffChoice, SkipReason, VerdictReason, analyze,
};
use magsonde_report::json::Frequency;
use magsonde_report::verdict::{hint, latency_reason, reason, skip_reason};
use serde_json::{Value, json};

fn lrt(statistic: f64, p_value: f64) -> BoundaryLrt {
    BoundaryLrt {
        statistic,
        p_value,
        scale: 1.0,
    }
}

fn cutoff(estimate: Option<f64>, ci: [Option<f64>; 2]) -> Option<Param> {
    Some(Param {
        estimate,
        std_err: None,
        ci,
        one_sided: ci[1].is_none(),
        fixed: false,
        at_bound: None,
    })
}

fn choice(model: ModelName, k: usize, least: ModelName, within: usize) -> RolloffChoice {
    RolloffChoice {
        model,
        k,
        least,
        within,
        excluded: Vec::new(),
    }
}

fn misfit(failing: FailingParts, n_phase: usize, hints: Vec<MisfitHint>) -> Misfit {
    Misfit {
        model: ModelName::FirstOrder,
        p_lack_of_fit: 2.5e-9,
        threshold: 1e-3,
        chi2_gain: 40.04,
        n_gain: 8,
        chi2_phase: if n_phase > 0 { 77.77 } else { -0.0 },
        n_phase,
        worst: vec![
            Residual {
                spin_hz: 20.0,
                part: Evidence::Phase,
                z: 5.56,
            },
            Residual {
                spin_hz: 2.5,
                part: Evidence::Gain,
                z: -3.21,
            },
        ],
        failing,
        hints,
    }
}

const ONE_RATE: &str = "data at one spin rate: a roll-off and a mount error (or Eq 5) multiply \
                        the amplitude slope by one constant and read the same there; record at \
                        least two more spin rates";

const ALL_HINTS: &str = "try a read-out delay (ADC group delay, buffering): --latency free; a \
                         second-order sensor (see the second_order fit); the roll reference: \
                         its sign and its encoder offset (--roll-offset-deg); the time unit, \
                         which scales every spin rate (--time-unit)";

fn verdict_rows() -> Vec<(VerdictReason, String)> {
    let mut excluded = choice(ModelName::FirstOrder, 2, ModelName::FirstOrder, 3);
    excluded.excluded = vec![ModelName::SecondOrder];
    vec![
        (VerdictReason::OneRate, ONE_RATE.to_owned()),
        (
            VerdictReason::TooFewObservations,
            "too few observations to fit both constant and first_order_scaled".to_owned(),
        ),
        (
            VerdictReason::NoEligibleRolloff {
                lrt: lrt(12.3456, 3.1e-7),
            },
            "the constant is rejected against first_order_scaled (Λ = 12.346, p = 3.1e-7), \
             but every roll-off model has a parameter at the bound of its range, so none is \
             reported"
                .to_owned(),
        ),
        (
            VerdictReason::Rolloff {
                lrt: lrt(45.678, 0.0),
                choice: choice(ModelName::FirstOrder, 1, ModelName::FirstOrder, 1),
                cutoff: cutoff(Some(15.98712), [Some(15.8), Some(16.2)]),
                has_phase: true,
            },
            "the ratio or the phase changes with spin rate: the constant is rejected against \
             first_order_scaled (Λ = 45.678, p < 1e-300, ½χ²₀ + ½χ²₁); roll-off model \
             first_order, the least AICc and the only roll-off model within ΔAICc ≤ 2; \
             fc = 15.9871 Hz [15.8000, 16.2000]"
                .to_owned(),
        ),
        (
            VerdictReason::Rolloff {
                lrt: lrt(9.0, 0.00134),
                choice: excluded,
                cutoff: cutoff(None, [Some(220.0789115), None]),
                has_phase: false,
            },
            "the ratio changes with spin rate: the constant is rejected against \
             first_order_scaled (Λ = 9.000, p = 0.0013, ½χ²₀ + ½χ²₁); roll-off model \
             first_order, the least AICc and the fewest parameters (k = 2) of the 3 roll-off \
             models within ΔAICc ≤ 2 (second_order left out: a parameter at its bound); \
             fc > 220.0789 Hz"
                .to_owned(),
        ),
        (
            VerdictReason::Rolloff {
                lrt: lrt(9.0, 0.00134),
                choice: choice(ModelName::FirstOrder, 2, ModelName::FirstOrderScaled, 2),
                cutoff: None,
                has_phase: false,
            },
            "the ratio changes with spin rate: the constant is rejected against \
             first_order_scaled (Λ = 9.000, p = 0.0013, ½χ²₀ + ½χ²₁); roll-off model \
             first_order, the fewest parameters (k = 2) of the 2 roll-off models within \
             ΔAICc ≤ 2 of the least (first_order_scaled); fc unresolved"
                .to_owned(),
        ),
        (
            VerdictReason::ConstantBeatsRolloff {
                lrt: lrt(0.0, 1.0),
                delta_chi2: 12.3456,
                q2: 3.841459,
                ratio: Some(0.85006),
                mount_deg: Some(72.0031),
                cutoff: cutoff(None, [Some(220.0789115), None]),
            },
            "the ratio does not change with spin rate (constant vs first_order_scaled: \
             Λ = 0.000, p = 1.0000) and a roll-off alone fits worse than a constant \
             (Δχ² = 12.35 > 3.84); R = 0.8501, implied mount angle 72.003°; fc > 220.0789 Hz"
                .to_owned(),
        ),
        (
            VerdictReason::ConstantBeatsRolloff {
                lrt: lrt(0.0, 1.0),
                delta_chi2: 12.3456,
                q2: 3.841459,
                ratio: None,
                mount_deg: None,
                cutoff: None,
            },
            "the ratio does not change with spin rate (constant vs first_order_scaled: \
             Λ = 0.000, p = 1.0000) and a roll-off alone fits worse than a constant \
             (Δχ² = 12.35 > 3.84); R = n/a, implied mount angle n/a°; fc unresolved"
                .to_owned(),
        ),
        (
            VerdictReason::RatioIsOne {
                lrt: lrt(0.0, 1.0),
                ratio: 1.00021,
                cutoff: cutoff(None, [Some(180.5), None]),
            },
            "R = 1.0002 is consistent with 1 at every rate: neither a roll-off nor a mount \
             error is resolved; fc > 180.5000 Hz (95 %)"
                .to_owned(),
        ),
        (
            VerdictReason::NotResolved {
                lrt: lrt(1.234, 0.1333),
                constant_fits: false,
                cutoff: cutoff(Some(30.0), [Some(12.0), Some(95.25)]),
            },
            "no roll-off is detected (Λ = 1.234, p = 0.1333), but a roll-off alone cannot be \
             excluded either, and the constant does not fit; fc = 30.0000 Hz [12.0000, \
             95.2500]"
                .to_owned(),
        ),
        (
            VerdictReason::NotResolved {
                lrt: lrt(1.234, 0.1333),
                constant_fits: true,
                cutoff: None,
            },
            "no roll-off is detected (Λ = 1.234, p = 0.1333), but a roll-off alone cannot be \
             excluded either; fc unresolved"
                .to_owned(),
        ),
        (
            VerdictReason::Withheld {
                because: "bias changes between rates: see the warning".to_owned(),
            },
            "verdict withheld: bias changes between rates: see the warning".to_owned(),
        ),
        (
            VerdictReason::Misfit(Box::new(misfit(
                FailingParts::Phase,
                8,
                vec![
                    MisfitHint::ReadoutDelay,
                    MisfitHint::SecondOrder,
                    MisfitHint::RollReference,
                    MisfitHint::TimeUnit,
                ],
            ))),
            format!(
                "no model fits: the best, first_order (least AICc), has lack-of-fit \
                 p = 2.5e-9 < 0.001; the phase lags fail (χ²_gain = 40.0 over 8 ratios, \
                 χ²_phase = 77.8 over 8 lags); largest standardized residuals: phase at \
                 20.0000 Hz: +5.6, gain at 2.5000 Hz: -3.2; {ALL_HINTS}"
            ),
        ),
    ]
}

#[test]
fn each_verdict_reason_reads_as_its_sentence() {
    let mut failures = Vec::new();
    for (r, want) in verdict_rows() {
        let got = reason(&r);
        if got != want {
            failures.push(format!("{r:?}\n  got  {got}\n  want {want}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The failing part's words, each case; a zero χ² without phases prints as 0.0, never
/// -0.0, and without lags the phase part is left out.
#[test]
fn a_misfit_names_the_failing_part() {
    let cases = [
        (FailingParts::Gain, "the ratios fail"),
        (FailingParts::Phase, "the phase lags fail"),
        (
            FailingParts::Each,
            "the ratios and the phase lags each fail",
        ),
        (
            FailingParts::Together,
            "neither part fails alone, together they do",
        ),
    ];
    for (failing, words) in cases {
        let mut m = misfit(failing, 0, vec![MisfitHint::TimeUnit]);
        m.chi2_gain = -0.0;
        let s = reason(&VerdictReason::Misfit(Box::new(m)));
        let want = format!(
            "no model fits: the best, first_order (least AICc), has lack-of-fit p = 2.5e-9 \
             < 0.001; {words} (χ²_gain = 0.0 over 8 ratios); largest standardized \
             residuals: phase at 20.0000 Hz: +5.6, gain at 2.5000 Hz: -3.2; try the time \
             unit, which scales every spin rate (--time-unit)"
        );
        assert_eq!(s, want);
    }
}

#[test]
fn each_latency_reason_reads_as_its_sentence() {
    let rows = [
        (
            LatencyReason::Given { seconds: 0.002 },
            "the given τ = 0.002 s",
        ),
        (
            LatencyReason::AsAsked { phase_rates: 5 },
            "a free parameter, as asked (phases at 5 rates)",
        ),
        (
            LatencyReason::NoPhases,
            "no phase lags (no roll reference): τ does not enter the ratios",
        ),
        (
            LatencyReason::Identifiable {
                phase_rates: 4,
                need: 3,
                known_offset: false,
            },
            "phases at 4 rates (τ is fitted by default from phases at ≥ 3 rates)",
        ),
        (
            LatencyReason::Identifiable {
                phase_rates: 2,
                need: 2,
                known_offset: true,
            },
            "phases at 2 rates (τ is fitted by default from phases at ≥ 2 rates with a known \
             encoder offset)",
        ),
        (
            LatencyReason::TooFewPhaseRates {
                phase_rates: 2,
                need: 3,
            },
            "phases at 2 rate(s), fewer than the 3 needed to fit τ beside the encoder offset \
             and the cutoff; a read-out delay would read as roll-off phase",
        ),
    ];
    for (r, want) in rows {
        assert_eq!(latency_reason(&r), want, "{r:?}");
    }
}

#[test]
fn each_hint_and_skip_reason_reads_as_its_sentence() {
    let hints = [
        (
            MisfitHint::ReadoutDelay,
            "a read-out delay (ADC group delay, buffering): --latency free",
        ),
        (
            MisfitHint::SecondOrder,
            "a second-order sensor (see the second_order fit)",
        ),
        (
            MisfitHint::RollReference,
            "the roll reference: its sign and its encoder offset (--roll-offset-deg)",
        ),
        (
            MisfitHint::TimeUnit,
            "the time unit, which scales every spin rate (--time-unit)",
        ),
    ];
    for (h, want) in hints {
        assert_eq!(hint(h), want);
    }
    assert_eq!(
        skip_reason(&SkipReason::TooFewObservations { k: 3, n: 2 }),
        "3 free parameters but only 2 observations"
    );
}

/// A first-order sensor with a 2 ms delay, analysed with τ fixed at 0: the best model does
/// not fit (a misfit verdict with hints and a rescaled verdict beside it).
fn delayed_misfit() -> magsonde_est::rate_models::RateAnalysis {
    let points: Vec<RatePoint> = [2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0]
        .iter()
        .map(|&f: &f64| {
            let x = f / 15.0;
            let lag = x.atan() + std::f64::consts::TAU * f * 0.002 + 0.1;
            RatePoint::with_phase(f, 1.0 / (1.0 + x * x).sqrt(), 0.001, lag, 0.0005)
        })
        .collect();
    let cfg = RateModelConfig {
        latency: Latency::Fixed { seconds: 0.0 },
        ..RateModelConfig::default()
    };
    analyze(&points, &cfg).unwrap()
}

/// The `--json` view is the typed serialization with each typed reason replaced by its
/// sentence (and the misfit's internal `failing` left out): the same keys, the same
/// values everywhere else.
#[test]
fn the_json_view_is_the_typed_result_with_sentences() {
    let a = delayed_misfit();
    assert!(a.verdict.misfit().is_some() && a.rescaled_verdict.is_some());
    let mut want = serde_json::to_value(&a).unwrap();
    let sentence = |v: &magsonde_est::rate_models::Verdict| -> Value {
        let mut j = serde_json::to_value(v).unwrap();
        j["reason"] = json!(reason(&v.reason));
        j["misfit"] = match v.misfit() {
            Some(m) => {
                let mut mj = serde_json::to_value(m).unwrap();
                mj.as_object_mut().unwrap().remove("failing");
                let hints: Vec<String> = m.hints.iter().map(|h| hint(*h)).collect();
                mj["hints"] = json!(hints);
                mj
            }
            None => Value::Null,
        };
        j
    };
    want["verdict"] = sentence(&a.verdict);
    want["rescaled_verdict"] = sentence(a.rescaled_verdict.as_ref().unwrap());
    want["latency"]["reason"] = json!(latency_reason(&a.latency.reason));
    let skipped: Vec<Value> = a
        .skipped
        .iter()
        .map(|(m, r)| json!([m.as_str(), skip_reason(r)]))
        .collect();
    want["skipped"] = json!(skipped);
    let got = serde_json::to_value(Frequency::new(&a)).unwrap();
    assert_eq!(got, want);
    let text = serde_json::to_string(&Frequency::new(&a)).unwrap();
    assert!(text.contains("--latency free"), "{text}");
    assert!(!text.contains("NaN"));
}
