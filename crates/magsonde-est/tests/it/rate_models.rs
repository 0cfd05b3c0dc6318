//! Tests of `magsonde_est::rate_models` and `magsonde_est::reduce::phase`.
//!
//! Reference values: `tests/reference/rate_models_reference.py` (scipy 1.17.1, numpy 2.4.6:
//! `least_squares(method='lm')`, `curve_fit(absolute_sigma=True)`, `brentq`, `chi2.sf`).

use magsonde_est::rate_models::*;
use magsonde_est::reduce::Series;
use magsonde_est::reduce::phase::{PhaseError, phase_lag, phase_lag_of_fit};
use magsonde_est::reduce::sine_fit_3;
use proptest::prelude::*;

const F: [f64; 7] = [2.0, 4.0, 7.0, 10.0, 14.0, 20.0, 28.0];
const R: [f64; 7] = [0.9285, 0.9225, 0.9115, 0.8617, 0.7921, 0.6812, 0.5353];
const PH: [f64; 7] = [0.3092, 0.4233, 0.5706, 0.7052, 0.8893, 1.0452, 1.2009];

fn fo(f: f64, fc: f64) -> f64 {
    1.0 / (1.0 + (f / fc).powi(2)).sqrt()
}

fn reference_points() -> Vec<RatePoint> {
    (0..7)
        .map(|i| RatePoint::with_phase(F[i], R[i], 0.004, PH[i], 0.01))
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn est(m: &ModelFit, name: ParamName) -> f64 {
    m.params.get(name).unwrap().estimate.unwrap()
}

fn se(m: &ModelFit, name: ParamName) -> f64 {
    m.params.get(name).unwrap().std_err.unwrap()
}

/// The reference fits (scipy) fix τ = 0.
fn cfg() -> RateModelConfig {
    RateModelConfig {
        latency: Latency::Fixed { seconds: 0.0 },
        ..RateModelConfig::default()
    }
}

#[test]
fn constant_is_the_weighted_mean_in_closed_form() {
    let pts: Vec<RatePoint> = [(2.0, 0.84, 0.01), (5.0, 0.86, 0.02), (9.0, 0.85, 0.005)]
        .iter()
        .map(|&(f, r, s)| RatePoint::gain(f, r, s))
        .collect();
    let m = fit_model(&pts, ModelName::Constant, false, &cfg())
        .unwrap()
        .unwrap();
    let w: Vec<f64> = pts
        .iter()
        .map(|p| 1.0 / (p.ratio_se * p.ratio_se))
        .collect();
    let sw: f64 = w.iter().sum();
    let mean = pts.iter().zip(&w).map(|(p, w)| p.ratio * w).sum::<f64>() / sw;
    let chi2: f64 = pts
        .iter()
        .zip(&w)
        .map(|(p, w)| w * (p.ratio - mean).powi(2))
        .sum();
    assert!(rel(est(&m, ParamName::Ratio), mean) < 1e-12);
    assert!(rel(se(&m, ParamName::Ratio), 1.0 / sw.sqrt()) < 1e-6);
    assert!(rel(m.chi2, chi2) < 1e-10);
    assert_eq!((m.k, m.dof, m.n_obs), (1, 2, 3));
    assert!((m.aic - (chi2 + 2.0)).abs() < 1e-10);
    assert!((m.bic - (chi2 + 3f64.ln())).abs() < 1e-10);
    assert!((m.aicc.unwrap() - (chi2 + 2.0 + 4.0)).abs() < 1e-10);
    let mount = (mean * 75f64.to_radians().tan()).atan().to_degrees();
    assert!(rel(est(&m, ParamName::MountDeg), mount) < 1e-12);
}

#[test]
fn boundary_lrt_closed_forms() {
    // ½ P(χ²₁ > 2.705543454095404) = 0.05; Λ = 0 gives p = 1.
    let t = boundary_lrt(12.705543454095404, 10.0, 1.0);
    assert!((t.p_value - 0.05).abs() < 1e-12, "{}", t.p_value);
    assert_eq!(boundary_lrt(3.0, 3.0, 1.0).p_value, 1.0);
    // A fit "worse" than the null by rounding is Λ = 0.
    assert_eq!(boundary_lrt(3.0, 3.0 + 1e-14, 1.0).statistic, 0.0);
    // Rescaling divides Λ.
    assert!((boundary_lrt(20.0, 10.0, 4.0).statistic - 2.5).abs() < 1e-15);
}

#[test]
fn noise_free_first_order_and_scaled_are_recovered_exactly() {
    let pts: Vec<RatePoint> = F
        .iter()
        .map(|&f| RatePoint::with_phase(f, 0.9 * fo(f, 16.0), 0.005, 0.3 + (f / 16.0).atan(), 0.01))
        .collect();
    let m = fit_model(&pts, ModelName::FirstOrderScaled, false, &cfg())
        .unwrap()
        .unwrap();
    assert!(rel(est(&m, ParamName::CutoffHz), 16.0) < 1e-9);
    assert!(rel(est(&m, ParamName::Scale), 0.9) < 1e-10);
    assert!((est(&m, ParamName::PhaseOffsetDeg) - 0.3f64.to_degrees()).abs() < 1e-8);
    assert!(m.chi2 < 1e-16);
    let pts1: Vec<RatePoint> = F
        .iter()
        .map(|&f| RatePoint::gain(f, fo(f, 23.0), 0.005))
        .collect();
    let m1 = fit_model(&pts1, ModelName::FirstOrder, false, &cfg())
        .unwrap()
        .unwrap();
    assert!(rel(est(&m1, ParamName::CutoffHz), 23.0) < 1e-9);
}

#[test]
fn noise_free_second_order_with_free_damping_is_recovered() {
    let (fc, z) = (18.0, 0.4);
    let h = |f: f64| {
        let u = (f / fc).powi(2);
        1.0 / ((1.0 - u).powi(2) + 4.0 * z * z * u).sqrt()
    };
    let p = |f: f64| (2.0 * z * f / fc).atan2(1.0 - (f / fc).powi(2));
    let pts: Vec<RatePoint> = F
        .iter()
        .map(|&f| RatePoint::with_phase(f, h(f), 0.005, p(f) - 0.1, 0.01))
        .collect();
    let m = fit_model(&pts, ModelName::SecondOrder, true, &cfg())
        .unwrap()
        .unwrap();
    assert!(
        rel(est(&m, ParamName::CutoffHz), fc) < 1e-7,
        "{:?}",
        m.params
    );
    assert!(rel(est(&m, ParamName::Damping), z) < 1e-7);
    let a = analyze(&pts, &cfg()).unwrap();
    assert_eq!(a.verdict.explanation, Explanation::Rolloff);
    assert_eq!(a.verdict.model, Some(ModelName::SecondOrder));
}

#[test]
fn fits_match_scipy() {
    let pts = reference_points();
    let c = cfg();
    let k = fit_model(&pts, ModelName::Constant, false, &c)
        .unwrap()
        .unwrap();
    assert!(rel(est(&k, ParamName::Ratio), 0.8046857142857143) < 1e-12);
    assert!(rel(se(&k, ParamName::Ratio), 0.0015118578920369089) < 1e-6);
    assert!(
        rel(
            est(&k, ParamName::PhaseOffsetDeg),
            0.7348142857142856f64.to_degrees()
        ) < 1e-12
    );
    assert!(rel(k.chi2, 14675.098321428572) < 1e-12);
    assert!(rel(k.aicc.unwrap(), 14680.189230519481) < 1e-12);
    assert!(rel(k.bic, 14680.376436087801) < 1e-12);
    assert!(rel(est(&k, ParamName::MountDeg), 71.58295632149176) < 1e-12);

    let f1 = fit_model(&pts, ModelName::FirstOrder, false, &c)
        .unwrap()
        .unwrap();
    assert!(rel(est(&f1, ParamName::CutoffHz), 17.76851145679105) < 1e-8);
    assert!(rel(se(&f1, ParamName::CutoffHz), 0.1051216610903503) < 1e-5);
    assert!(
        rel(
            est(&f1, ParamName::PhaseOffsetDeg),
            0.20074580714583296f64.to_degrees()
        ) < 1e-8
    );
    assert!(rel(f1.chi2, 497.07565851812774) < 1e-10);
    assert!(rel(f1.p_lack_of_fit.unwrap(), 9.288877376083902e-99) < 1e-6);
    assert!(rel(f1.aicc.unwrap(), 502.1665676090368) < 1e-10);

    let s = fit_model(&pts, ModelName::FirstOrderScaled, false, &c)
        .unwrap()
        .unwrap();
    assert!(rel(est(&s, ParamName::Scale), 0.9521675117111285) < 1e-8);
    assert!(rel(est(&s, ParamName::CutoffHz), 19.91982808237297) < 1e-8);
    assert!(rel(se(&s, ParamName::CutoffHz), 0.17748888698077392) < 1e-5);
    assert!(rel(se(&s, ParamName::Scale), 0.002415042291878221) < 1e-5);
    assert!(rel(s.chi2, 110.92477492247762) < 1e-10);
    assert!(rel(s.p_lack_of_fit.unwrap(), 1.1971676915634236e-18) < 1e-6);
    assert!(rel(s.aicc.unwrap(), 119.32477492247763) < 1e-10);
    assert!(rel(s.bic, 118.8419469113234) < 1e-10);
    // Profile-likelihood interval of fc (χ²₁ 95 % = 3.841).
    let ci = s.params.get(ParamName::CutoffHz).unwrap().ci;
    assert!(rel(ci[0].unwrap(), 19.584807449763808) < 1e-7, "{ci:?}");
    assert!(rel(ci[1].unwrap(), 20.263512626298425) < 1e-7, "{ci:?}");

    let b = fit_model(&pts, ModelName::SecondOrder, false, &c)
        .unwrap()
        .unwrap();
    // scipy's LM stops 7e-8 short in g in this flat valley; our χ² is lower (10020.46820980026).
    assert!(rel(1.0 / est(&b, ParamName::CutoffHz), 0.0432255521714389) < 1e-6);
    assert!(rel(b.chi2, 10020.468209800547) < 1e-10 && b.chi2 <= 10020.468209800547);
    assert!(b.params.get(ParamName::Damping).unwrap().fixed);
}

#[test]
fn gain_only_cutoff_matches_curve_fit() {
    let pts: Vec<RatePoint> = (0..7)
        .map(|i| RatePoint::gain(F[i], R[i] / 0.93, 0.004 / 0.93))
        .collect();
    let m = fit_model(&pts, ModelName::FirstOrder, false, &cfg())
        .unwrap()
        .unwrap();
    assert!(
        rel(est(&m, ParamName::CutoffHz), 21.322239037221667) < 1e-7,
        "{}",
        est(&m, ParamName::CutoffHz)
    );
    assert!(rel(se(&m, ParamName::CutoffHz), 0.15213626335070282) < 1e-5);
}

#[test]
fn flat_ratios_give_a_one_sided_bound_not_an_error() {
    let rf = [0.8512, 0.8478, 0.8531, 0.8490, 0.8503, 0.8469, 0.8521];
    let pts: Vec<RatePoint> = (0..7)
        .map(|i| RatePoint::gain(F[i], rf[i], 0.004))
        .collect();
    let s = fit_model(&pts, ModelName::FirstOrderScaled, false, &cfg())
        .unwrap()
        .unwrap();
    let p = s.params.get(ParamName::CutoffHz).unwrap();
    assert!(p.one_sided);
    assert_eq!(p.estimate, None);
    assert_eq!(p.ci[1], None);
    assert!(rel(p.ci[0].unwrap(), 220.0789115263318) < 1e-7, "{p:?}");
    assert!(rel(s.chi2, 1.9360714285714105) < 1e-10);
    let a = analyze(&pts, &cfg()).unwrap();
    assert_eq!(
        a.verdict.explanation,
        Explanation::Constant,
        "{:?}",
        a.verdict.reason
    );
    let cutoff = match &a.verdict.reason {
        VerdictReason::ConstantBeatsRolloff { cutoff, .. }
        | VerdictReason::RatioIsOne { cutoff, .. } => *cutoff,
        other => panic!("{other:?}"),
    };
    let bound = cutoff.unwrap();
    assert!(bound.ci[1].is_none() && rel(bound.ci[0].unwrap(), 220.0789115263318) < 1e-7);
    // The mount angle implied by R = 0.850 at θ₂ = 75°.
    let k = a.model(ModelName::Constant).unwrap();
    let r = est(k, ParamName::Ratio);
    assert!(
        rel(
            est(k, ParamName::MountDeg),
            (r * 75f64.to_radians().tan()).atan().to_degrees()
        ) < 1e-12
    );
    assert!((r - 0.85006).abs() < 1e-4);
}

#[test]
fn weak_trend_lrt_matches_scipy() {
    let rw = [0.8510, 0.8532, 0.8481, 0.8475, 0.8492, 0.8431, 0.8420];
    let pts: Vec<RatePoint> = (0..7)
        .map(|i| RatePoint::gain(F[i], rw[i], 0.004))
        .collect();
    let a = analyze(&pts, &cfg()).unwrap();
    let lrt = a.verdict.lrt.unwrap();
    assert!(rel(lrt.statistic, 4.606871669007985) < 1e-6, "{lrt:?}");
    assert!(rel(lrt.p_value, 0.015922037268780137) < 1e-5);
    assert!(
        rel(
            est(
                a.model(ModelName::FirstOrderScaled).unwrap(),
                ParamName::CutoffHz
            ),
            183.84216298714458
        ) < 1e-5
    );
    assert_eq!(a.verdict.explanation, Explanation::Rolloff);
    assert_eq!(a.verdict.evidence, Some(Evidence::Gain));
}

#[test]
fn one_rate_is_undecided_and_names_a_next_rate() {
    let pts = [RatePoint::gain(10.0, 0.85, 0.01)];
    let a = analyze(&pts, &cfg()).unwrap();
    assert_eq!(a.verdict.explanation, Explanation::Undecided);
    assert_eq!(a.verdict.reason, VerdictReason::OneRate);
    let n = a.next_rate.unwrap();
    assert_eq!(n.models, [ModelName::Constant, ModelName::FirstOrder]);
    // A roll-off that explains 0.85 at 10 Hz differs most from the constant far above.
    assert!(n.best_hz > 30.0, "{n:?}");
}

#[test]
fn mount_error_is_constant_with_the_mount_inside_its_interval() {
    // R = tan 72°/tan 75° at every rate, noise from a fixed table.
    let r0 = 72f64.to_radians().tan() / 75f64.to_radians().tan();
    let noise = [0.6, -1.1, 0.3, 1.4, -0.4, -0.9, 0.2];
    let pts: Vec<RatePoint> = (0..7)
        .map(|i| {
            RatePoint::with_phase(
                F[i],
                r0 + 0.004 * noise[i],
                0.004,
                0.2 + 0.01 * noise[6 - i],
                0.01,
            )
        })
        .collect();
    let a = analyze(&pts, &cfg()).unwrap();
    assert_eq!(
        a.verdict.explanation,
        Explanation::Constant,
        "{:?}",
        a.verdict.reason
    );
    assert_eq!(a.verdict.evidence, Some(Evidence::Both));
    let m = a
        .model(ModelName::Constant)
        .unwrap()
        .params
        .get(ParamName::MountDeg)
        .unwrap();
    assert!(m.ci[0].unwrap() < 72.0 && 72.0 < m.ci[1].unwrap(), "{m:?}");
}

#[test]
fn overdispersed_data_get_a_rescaled_verdict_too() {
    // A weak trend with standard errors 3× too small.
    let rw = [0.8510, 0.8532, 0.8481, 0.8475, 0.8492, 0.8431, 0.8420];
    let pts: Vec<RatePoint> = (0..7)
        .map(|i| RatePoint::gain(F[i], rw[i], 0.0013))
        .collect();
    let a = analyze(&pts, &cfg()).unwrap();
    assert!(a.verdict.rescaled);
    let plain = a.verdict_without_rescaling.as_ref().unwrap();
    assert!(!plain.rescaled);
    assert!(a.verdict.lrt.unwrap().statistic < plain.lrt.unwrap().statistic);
}

#[test]
fn invalid_input_is_an_error() {
    assert_eq!(analyze(&[], &cfg()).unwrap_err(), RateModelError::NoPoints);
    let bad = [RatePoint::gain(10.0, f64::NAN, 0.01)];
    assert!(matches!(
        analyze(&bad, &cfg()),
        Err(RateModelError::NonFinite {
            what: "ratio",
            index: 1,
            ..
        })
    ));
    let bad = [RatePoint::gain(10.0, 0.9, 0.0)];
    assert!(matches!(
        analyze(&bad, &cfg()),
        Err(RateModelError::NonPositive {
            what: "ratio_se",
            ..
        })
    ));
    let bad = [RatePoint::gain(-1.0, 0.9, 0.1)];
    assert!(matches!(
        analyze(&bad, &cfg()),
        Err(RateModelError::NonPositive {
            what: "spin_hz",
            ..
        })
    ));
    let c = RateModelConfig {
        conf_level: 1.0,
        ..cfg()
    };
    assert!(matches!(
        analyze(&[RatePoint::gain(1.0, 1.0, 0.1)], &c),
        Err(RateModelError::InvalidConfig {
            field: "conf_level",
            ..
        })
    ));
}

fn all_finite(a: &RateAnalysis) -> bool {
    let v = serde_json::to_value(a).unwrap();
    fn walk(v: &serde_json::Value) -> bool {
        match v {
            serde_json::Value::Number(n) => n.as_f64().is_some_and(f64::is_finite),
            serde_json::Value::Array(a) => a.iter().all(walk),
            serde_json::Value::Object(o) => o.values().all(walk),
            _ => true,
        }
    }
    // serde_json writes NaN/inf as null, so also scan the text.
    let s = serde_json::to_string(a).unwrap();
    walk(&v) && !s.contains("NaN") && !s.contains("inf")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn noise_free_scaled_rolloff_is_recovered(fc in 4.0f64..80.0, c in 0.7f64..1.0, phi0 in -1.0f64..1.0) {
        let pts: Vec<RatePoint> = F.iter()
            .map(|&f| RatePoint::with_phase(f, c * fo(f, fc), 0.005, phi0 + (f / fc).atan(), 0.01))
            .collect();
        let m = fit_model(&pts, ModelName::FirstOrderScaled, false, &cfg()).unwrap().unwrap();
        prop_assert!(rel(est(&m, ParamName::CutoffHz), fc) < 1e-7);
        prop_assert!(rel(est(&m, ParamName::Scale), c) < 1e-8);
    }

    #[test]
    fn results_are_finite_and_intervals_contain_estimates(
        noise in proptest::collection::vec(-3.0f64..3.0, 14),
        fc in 3.0f64..500.0,
        n in 1usize..7,
    ) {
        let pts: Vec<RatePoint> = (0..n)
            .map(|i| RatePoint::with_phase(F[i], 0.9 * fo(F[i], fc) + 0.004 * noise[i], 0.004,
                (F[i] / fc).atan() + 0.01 * noise[7 + i], 0.01))
            .collect();
        let a = analyze(&pts, &cfg()).unwrap();
        prop_assert!(all_finite(&a));
        for m in &a.models {
            for (_, p) in &m.params.0 {
                if let (Some(e), [Some(lo), Some(hi)]) = (p.estimate, p.ci) {
                    prop_assert!(lo <= e * (1.0 + 1e-9) + 1e-12 && e <= hi * (1.0 + 1e-9) + 1e-12, "{:?}", p);
                }
            }
        }
        if n == 1 {
            prop_assert_eq!(a.verdict.explanation, Explanation::Undecided);
        }
    }
}

#[test]
fn phase_lag_closed_form_and_errors() {
    let (fs, f, lag, psi0) = (1000.0, 12.5, 0.4, 1.1);
    let n = 800;
    let t0 = 0.37;
    let roll: Vec<f64> = (0..n)
        .map(|k| std::f64::consts::TAU * f * (t0 + k as f64 / fs) + psi0)
        .collect();
    let y: Vec<f64> = roll
        .iter()
        .map(|th| 100.0 + 20.0 * (th - lag).sin())
        .collect();
    // A tiny deterministic perturbation so that the fit has a residual.
    let y: Vec<f64> = y
        .iter()
        .enumerate()
        .map(|(k, v)| v + 1e-3 * ((k * 7919 % 13) as f64 - 6.0))
        .collect();
    let s = Series::with_t0(&y, fs, t0).unwrap();
    let p = phase_lag(&s, &roll, f).unwrap();
    // Handing over the fit a sine3 reduction made gives the same lag, bit for bit.
    let fit = sine_fit_3(&s, f).unwrap();
    assert_eq!(phase_lag_of_fit(&s, &roll, f, Some(&fit)).unwrap(), p);
    assert!((p.lag_rad - lag).abs() < 1e-4, "{p:?}");
    assert!(p.se_rad > 0.0 && p.se_rad < 1e-3);
    assert!(p.reference_se_rad < 1e-12);
    assert!(matches!(
        phase_lag(&s, &roll[1..], f),
        Err(PhaseError::LengthMismatch { .. })
    ));
    let mut bad = roll.clone();
    bad[3] = f64::NAN;
    assert!(matches!(
        phase_lag(&s, &bad, f),
        Err(PhaseError::NonFinite { index: 3, .. })
    ));
    let flat = vec![5.0; n];
    let s0 = Series::with_t0(&flat, fs, t0).unwrap();
    assert_eq!(
        phase_lag(&s0, &roll, f).unwrap_err(),
        PhaseError::NoAmplitude
    );
}

#[test]
fn phase_lag_standard_error_matches_its_scatter() {
    // 400 records with LCG noise: the mean reported se is within 15 % of the SD of the lags.
    let (fs, f, lag) = (500.0, 7.0, 0.25);
    let mut state: u64 = 12345;
    let mut uni = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut lags = Vec::new();
    let mut ses = Vec::new();
    for _ in 0..400 {
        let roll: Vec<f64> = (0..300)
            .map(|k| std::f64::consts::TAU * f * k as f64 / fs + 0.3)
            .collect();
        let y: Vec<f64> = roll
            .iter()
            .map(|th| {
                // Box–Muller
                let (u1, u2) = (uni().max(1e-300), uni());
                let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                10.0 + 2.0 * (th - lag).sin() + 0.5 * z
            })
            .collect();
        let s = Series::new(&y, fs).unwrap();
        let p = phase_lag(&s, &roll, f).unwrap();
        lags.push(p.lag_rad);
        ses.push(p.se_rad);
    }
    let m = lags.iter().sum::<f64>() / 400.0;
    let sd = (lags.iter().map(|l| (l - m).powi(2)).sum::<f64>() / 399.0).sqrt();
    let mse = ses.iter().sum::<f64>() / 400.0;
    assert!((m - lag).abs() < 4.0 * sd / 20.0);
    assert!((mse / sd - 1.0).abs() < 0.15, "se {mse} sd {sd}");
}

#[test]
fn free_latency_and_a_known_offset_are_recovered() {
    // Phase = φ₀ + 2πfτ + atan(f/fc): the curvature of atan separates fc from τ.
    let (fc, tau, phi0) = (12.0, 0.002, 0.15);
    let pts: Vec<RatePoint> = F
        .iter()
        .map(|&f| {
            let lag = phi0 + std::f64::consts::TAU * f * tau + (f / fc).atan();
            RatePoint::with_phase(f, fo(f, fc), 0.005, lag, 0.01)
        })
        .collect();
    let free = RateModelConfig {
        latency: Latency::Free,
        ..cfg()
    };
    let m = fit_model(&pts, ModelName::FirstOrder, false, &free)
        .unwrap()
        .unwrap();
    assert!(
        rel(est(&m, ParamName::CutoffHz), fc) < 1e-7,
        "{:?}",
        m.params
    );
    assert!(rel(est(&m, ParamName::LatencyS), tau) < 1e-6);
    assert!((est(&m, ParamName::PhaseOffsetDeg) - phi0.to_degrees()).abs() < 1e-6);
    assert_eq!(m.k, 3);
    let known = RateModelConfig {
        latency: Latency::Fixed { seconds: tau },
        phase_offset_rad: Some(phi0),
        ..cfg()
    };
    let m = fit_model(&pts, ModelName::FirstOrder, false, &known)
        .unwrap()
        .unwrap();
    assert_eq!(m.k, 1);
    assert!(m.params.get(ParamName::PhaseOffsetDeg).unwrap().fixed);
    assert!(rel(est(&m, ParamName::CutoffHz), fc) < 1e-8);
}
