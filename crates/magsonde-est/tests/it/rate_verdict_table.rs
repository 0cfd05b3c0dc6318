//! The decision table of `rate_models::analyze`'s verdict rule: each row builds rate
//! points from a closed form (first- or second-order response, a read-out delay, an
//! encoder offset) with noise from a seeded generator, and names the explanation, the
//! model, the evidence and the latency mode the rule must give.
//!
//! Closed forms: first order `R = 1/√(1 + (f/fc)²)`, `φ = φ₀ + 2πfτ + atan(f/fc)`;
//! second order `R = 1/√((1 − x²)² + (2ζx)²)`, `φ = φ₀ + atan2(2ζx, 1 − x²)`, x = f/fc.

use std::f64::consts::TAU;

use magsonde_est::rate_models::{
    Bound, Evidence, Explanation, Latency, LatencyMode, LatencyReason, MisfitHint, ModelName,
    ParamName, RateAnalysis, RateModelConfig, RatePoint, VerdictReason, analyze,
};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Standard errors of the rows: 0.3 % in R, 0.1° in the lag.
const SE_R: f64 = 0.003;
const SE_PHI: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// A sensor's response at f Hz: (gain, phase in radians, without φ₀ and τ).
type Response = fn(f64) -> (f64, f64);

fn first_order_15(f: f64) -> (f64, f64) {
    let x = f / 15.0;
    (1.0 / (1.0 + x * x).sqrt(), x.atan())
}

fn first_order_16(f: f64) -> (f64, f64) {
    let x = f / 16.0;
    (1.0 / (1.0 + x * x).sqrt(), x.atan())
}

/// R = tan 72°/tan 75° at every rate, no lag: a mount error.
fn mount_error(_f: f64) -> (f64, f64) {
    (72f64.to_radians().tan() / 75f64.to_radians().tan(), 0.0)
}

fn unity(_f: f64) -> (f64, f64) {
    (1.0, 0.0)
}

/// A second order with damping 0.03 at 12 Hz: a resonance sharper than the damping range.
fn resonance(f: f64) -> (f64, f64) {
    let (x, z) = (f / 12.0, 0.03);
    let u = x * x;
    (
        1.0 / ((1.0 - u).powi(2) + 4.0 * z * z * u).sqrt(),
        (2.0 * z * x).atan2(1.0 - u),
    )
}

/// How a row's points are made.
struct Setup {
    response: Response,
    rates: &'static [f64],
    /// Rates that have a phase lag (all of `rates` when `None`).
    phase_rates: Option<&'static [f64]>,
    /// Encoder offset φ₀ (rad) and delay τ (s) of the truth.
    phi0: f64,
    tau: f64,
    /// Standard error of R (the rows use SE_R unless a weak test is wanted).
    se_r: f64,
    seed: u64,
}

impl Setup {
    fn points(&self) -> Vec<RatePoint> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(self.seed);
        let mut noise = || -> f64 { StandardNormal.sample(&mut rng) };
        self.rates
            .iter()
            .map(|&f| {
                let (g, p) = (self.response)(f);
                let r = g + self.se_r * noise();
                let lag = self.phi0 + TAU * f * self.tau + p + SE_PHI * noise();
                let with_phase = self.phase_rates.is_none_or(|ps| ps.contains(&f));
                if with_phase {
                    RatePoint::with_phase(f, r, self.se_r, lag, SE_PHI)
                } else {
                    RatePoint::gain(f, r, self.se_r)
                }
            })
            .collect()
    }
}

/// One row: the data, the configuration and what the rule must say.
struct Row {
    name: &'static str,
    setup: Setup,
    latency: Latency,
    explanation: Explanation,
    model: Option<ModelName>,
    evidence: Option<Evidence>,
    latency_mode: LatencyMode,
}

const FOUR: &[f64] = &[2.0, 5.0, 10.0, 20.0];
const EIGHT: &[f64] = &[2.0, 3.0, 5.0, 7.0, 10.0, 14.0, 20.0, 28.0];

fn setup(response: Response, rates: &'static [f64], seed: u64) -> Setup {
    Setup {
        response,
        rates,
        phase_rates: None,
        phi0: 0.3,
        tau: 0.0,
        se_r: SE_R,
        seed,
    }
}

fn rows() -> Vec<Row> {
    vec![
        Row {
            name: "one rate",
            setup: Setup {
                phase_rates: Some(&[]),
                ..setup(first_order_15, &[10.0], 1)
            },
            latency: Latency::Auto,
            explanation: Explanation::Undecided,
            model: None,
            evidence: None,
            latency_mode: LatencyMode::AssumedZero,
        },
        Row {
            name: "mount error, ratios and lags",
            setup: setup(mount_error, FOUR, 2),
            latency: Latency::Auto,
            explanation: Explanation::Constant,
            model: Some(ModelName::Constant),
            evidence: Some(Evidence::Both),
            latency_mode: LatencyMode::Estimated,
        },
        Row {
            name: "mount error, ratios only",
            setup: Setup {
                phase_rates: Some(&[]),
                ..setup(mount_error, FOUR, 3)
            },
            latency: Latency::Auto,
            explanation: Explanation::Constant,
            model: Some(ModelName::Constant),
            evidence: Some(Evidence::Gain),
            latency_mode: LatencyMode::AssumedZero,
        },
        Row {
            name: "ratio ≈ 1 (nothing to resolve)",
            setup: Setup {
                phase_rates: Some(&[]),
                ..setup(unity, FOUR, 4)
            },
            latency: Latency::Auto,
            explanation: Explanation::Constant,
            model: Some(ModelName::Constant),
            evidence: Some(Evidence::Gain),
            latency_mode: LatencyMode::AssumedZero,
        },
        Row {
            name: "first order 15 Hz + 2 ms, default latency",
            setup: Setup {
                tau: 0.002,
                ..setup(first_order_15, FOUR, 5)
            },
            latency: Latency::Auto,
            explanation: Explanation::Rolloff,
            model: Some(ModelName::FirstOrder),
            evidence: Some(Evidence::Both),
            latency_mode: LatencyMode::Estimated,
        },
        // At these four rates a second order with free damping absorbs the delay within
        // the noise: with τ fixed at 0 the answer is wrong and fits (why τ is fitted by
        // default).
        Row {
            name: "first order 15 Hz + 2 ms, latency fixed at 0, 4 rates",
            setup: Setup {
                tau: 0.002,
                ..setup(first_order_15, FOUR, 5)
            },
            latency: Latency::Fixed { seconds: 0.0 },
            explanation: Explanation::Rolloff,
            model: Some(ModelName::SecondOrder),
            evidence: Some(Evidence::Both),
            latency_mode: LatencyMode::Fixed,
        },
        Row {
            name: "first order 15 Hz + 2 ms, latency fixed at 0, 8 rates: misfit",
            setup: Setup {
                tau: 0.002,
                ..setup(first_order_15, EIGHT, 5)
            },
            latency: Latency::Fixed { seconds: 0.0 },
            explanation: Explanation::Misfit,
            model: Some(ModelName::SecondOrder),
            evidence: Some(Evidence::Both),
            latency_mode: LatencyMode::Fixed,
        },
        Row {
            name: "first order 15 Hz + 2 ms, default latency, 8 rates",
            setup: Setup {
                tau: 0.002,
                ..setup(first_order_15, EIGHT, 5)
            },
            latency: Latency::Auto,
            explanation: Explanation::Rolloff,
            model: Some(ModelName::FirstOrder),
            evidence: Some(Evidence::Both),
            latency_mode: LatencyMode::Estimated,
        },
        Row {
            name: "phases at 2 rates: latency assumed 0",
            setup: Setup {
                phase_rates: Some(&[10.0, 20.0]),
                ..setup(first_order_16, FOUR, 6)
            },
            latency: Latency::Auto,
            explanation: Explanation::Rolloff,
            model: Some(ModelName::FirstOrder),
            evidence: Some(Evidence::Gain),
            latency_mode: LatencyMode::AssumedZero,
        },
        Row {
            name: "resonance sharper than the damping range: at bound, misfit",
            setup: Setup {
                phase_rates: Some(&[]),
                ..setup(resonance, &[2.0, 5.0, 8.0, 10.0, 11.0, 14.0, 20.0], 7)
            },
            latency: Latency::Auto,
            explanation: Explanation::Misfit,
            model: Some(ModelName::FirstOrderScaled),
            evidence: Some(Evidence::Gain),
            latency_mode: LatencyMode::AssumedZero,
        },
        Row {
            name: "two close rates, large errors: undecided",
            setup: Setup {
                phase_rates: Some(&[]),
                se_r: 0.03,
                ..setup(first_order_15, &[4.0, 6.0], 8)
            },
            latency: Latency::Auto,
            explanation: Explanation::Undecided,
            model: None,
            evidence: None,
            latency_mode: LatencyMode::AssumedZero,
        },
    ]
}

fn run(row: &Row) -> RateAnalysis {
    let cfg = RateModelConfig {
        latency: row.latency,
        ..RateModelConfig::default()
    };
    analyze(&row.setup.points(), &cfg).unwrap()
}

#[test]
fn the_verdict_rule_gives_each_rows_answer() {
    let mut failures = Vec::new();
    for row in rows() {
        let a = run(&row);
        let v = &a.verdict;
        let got = (v.explanation, v.model, v.evidence, a.latency.mode);
        let want = (row.explanation, row.model, row.evidence, row.latency_mode);
        if got != want {
            failures.push(format!(
                "{}: got {got:?}, want {want:?}\n  {:?}",
                row.name, v.reason
            ));
        }
        // Never a verdict's model with a parameter at a bound.
        if let Some(m) = v.model.and_then(|m| a.model(m)) {
            assert!(!m.at_bound(), "{}: {:?} at a bound", row.name, m.name);
        }
        // A misfit says what fails and what to try, and keeps the rescaled verdict.
        if v.explanation == Explanation::Misfit {
            let m = v.misfit().unwrap();
            assert!(m.p_lack_of_fit < 1e-3 && !m.worst.is_empty(), "{m:?}");
            assert!(m.hints.contains(&MisfitHint::TimeUnit), "{m:?}");
            assert_eq!(v.evidence, Some(m.failing.evidence()), "{m:?}");
            let r = a.rescaled_verdict.as_ref().unwrap();
            assert!(r.rescaled, "{}", row.name);
        } else {
            assert!(v.misfit().is_none() && a.rescaled_verdict.is_none());
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_first_order_sensor_with_a_delay_reads_first_order_by_default() {
    let rows = rows();
    let row = &rows[4];
    let a = run(row);
    let fo = a.model(ModelName::FirstOrder).unwrap();
    let fc = fo.params.get(ParamName::CutoffHz).unwrap();
    let (lo, hi) = (fc.ci[0].unwrap(), fc.ci[1].unwrap());
    assert!(lo < 15.0 && 15.0 < hi, "fc {fc:?}");
    assert!((fc.estimate.unwrap() - 15.0).abs() < 0.3, "fc {fc:?}");
    let tau = fo.params.get(ParamName::LatencyS).unwrap();
    assert!(!tau.fixed);
    let [tlo, thi] = tau.ci;
    assert!(tlo.unwrap() < 0.002 && 0.002 < thi.unwrap(), "τ {tau:?}");
    assert!(
        matches!(
            a.latency.reason,
            LatencyReason::Identifiable {
                phase_rates: 4,
                need: 3,
                known_offset: false
            }
        ),
        "{:?}",
        a.latency
    );
    // Fixed at 0, at eight rates, the data do not fit and the reason points at the delay.
    let fixed = run(&rows[6]);
    let m = fixed.verdict.misfit().unwrap();
    assert!(m.hints.contains(&MisfitHint::ReadoutDelay), "{m:?}");
    assert_eq!(m.worst.len(), 3, "{m:?}");
    assert!(
        m.worst.windows(2).all(|w| w[0].z.abs() >= w[1].z.abs()),
        "{m:?}"
    );
}

#[test]
fn a_parameter_at_its_bound_is_marked_and_left_out() {
    let rows = rows();
    let a = run(&rows[9]);
    let so = a.model(ModelName::SecondOrder).unwrap();
    let z = so.params.get(ParamName::Damping).unwrap();
    assert_eq!(z.at_bound, Some(Bound::Lower), "{z:?}");
    assert!(so.at_bound());
    let json = serde_json::to_value(&a).unwrap();
    let models = json["models"].as_array().unwrap();
    let so_json = models.iter().find(|m| m["name"] == "second_order").unwrap();
    assert_eq!(so_json["params"]["damping"]["at_bound"], "lower");
    assert_eq!(json["verdict"]["explanation"], "misfit");
    assert!(
        models
            .iter()
            .all(|m| m["params"]["cutoff_hz"]["at_bound"].is_null()
                || m["params"]["cutoff_hz"]["at_bound"].is_string())
    );
    // Flat ratios: first_order_scaled's cutoff is at g = 0, fc = ∞ (upper).
    let flat = run(&rows[3]);
    let sc = flat.model(ModelName::FirstOrderScaled).unwrap();
    assert_eq!(
        sc.params.get(ParamName::CutoffHz).unwrap().at_bound,
        Some(Bound::Upper)
    );
}

#[test]
fn the_reason_states_the_model_choice_rule_it_applied() {
    let rows = rows();
    let a = run(&rows[4]);
    let VerdictReason::Rolloff { choice, .. } = &a.verdict.reason else {
        panic!("{:?}", a.verdict.reason);
    };
    assert_eq!(choice.model, ModelName::FirstOrder, "{choice:?}");
    assert_eq!(choice.least, ModelName::FirstOrder, "{choice:?}");
}
