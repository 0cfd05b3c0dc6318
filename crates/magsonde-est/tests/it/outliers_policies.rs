//! Policy parsing, validation, and the report's outlier choices.

use crate::common::data::{TABLE1, TABLE2, columns};
use crate::common::tol::{REF_RTOL, REPORT_HALF_ULP, assert_vec};
use magsonde_est::ols::{FitConfig, OlsError, fit_line, fit_ols, line_design};
use magsonde_est::outliers::{
    FitStage, MAD_NORMALIZER, OutlierError, OutlierPolicy, RemovalReason, RobustConfig, RobustNorm,
    StopReason, apply_policy_line, fit_robust, mad_about_zero,
};
use nalgebra::{DMatrix, DVector};
use statrs::distribution::{ContinuousCDF, Normal};

#[test]
fn parses_cli_forms() {
    let ok: [(&str, OutlierPolicy); 10] = [
        ("none", OutlierPolicy::None),
        ("manual:3,5", OutlierPolicy::Manual(vec![3, 5])),
        (" Manual: 4 ", OutlierPolicy::Manual(vec![4])),
        ("bonferroni", OutlierPolicy::Bonferroni { alpha: 0.05 }),
        ("bonferroni:0.01", OutlierPolicy::Bonferroni { alpha: 0.01 }),
        ("huber", OutlierPolicy::Huber { c: 1.345 }),
        ("huber:2", OutlierPolicy::Huber { c: 2.0 }),
        ("tukey", OutlierPolicy::Tukey { c: 4.685 }),
        ("TUKEY:4", OutlierPolicy::Tukey { c: 4.0 }),
        ("manual:1,2,10", OutlierPolicy::Manual(vec![1, 2, 10])),
    ];
    for (s, expected) in ok {
        let p: OutlierPolicy = s.parse().unwrap_or_else(|e| panic!("{s}: {e}"));
        assert_eq!(p, expected, "{s}");
        // Display gives the CLI form back
        assert_eq!(p.to_string().parse::<OutlierPolicy>().unwrap(), p);
    }
    let bad = [
        ("", "unknown policy name ``"),
        ("ransac", "unknown policy name `ransac`"),
        ("manual", "needs observation numbers"),
        ("manual:", "needs observation numbers"),
        ("manual:3,x", "`x` is not an observation number"),
        ("manual:0", "start at 1"),
        ("manual:-1", "`-1` is not an observation number"),
        ("bonferroni:abc", "not a number"),
        ("bonferroni:1.5", "strictly between 0 and 1"),
        ("bonferroni:0", "strictly between 0 and 1"),
        ("huber:-1", "finite and positive"),
        ("tukey:inf", "finite and positive"),
        ("none:3", "takes no argument"),
    ];
    for (s, msg) in bad {
        let e = s.parse::<OutlierPolicy>().expect_err(s);
        let text = e.to_string();
        assert!(text.contains(msg), "{s}: `{text}` lacks `{msg}`");
        assert!(
            text.contains("expected one of `none`, `manual:N[,N...]`"),
            "{text}"
        );
    }
}

/// The report's manual removals reproduce its printed lines.
#[test]
fn manual_removals_reproduce_the_report() {
    let cfg = FitConfig::default();
    let (cos, _, avg, _) = columns(&TABLE2, &[]);
    let out = apply_policy_line(&cos, &avg, &"manual:3,4".parse().unwrap(), &cfg).unwrap();
    let after = out.after.linear().unwrap();
    assert!(
        (after.params[1] - 9.76).abs() <= REPORT_HALF_ULP
            && (after.params[0] - 88.77).abs() <= REPORT_HALF_ULP
    );
    assert_eq!(out.kept, [1, 2, 5, 6, 7, 8, 9, 10, 11, 12]);
    assert_eq!(
        out.weights,
        [1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    );
    assert_eq!(out.removed.len(), 2);
    assert_eq!(out.removed[0].obs, 3);
    assert_eq!(
        out.removed[0].reason,
        RemovalReason::Manual { obs: 3, nobs: 12 }
    );
    // the audit carries the statistic of the removed point in the fit before removal
    assert_eq!(
        out.removed[1].statistic,
        out.before.influence.resid_studentized_external[3]
    );
    assert_eq!(
        out.removed[1].p_adjusted,
        out.before.influence.outlier_bonf_p[3]
    );
    assert_eq!(out.before.nobs, 12);
    // identical to fitting the subset directly
    let (c2, _, a2, _) = columns(&TABLE2, &[3, 4]);
    let direct = fit_line(&c2, &a2, &cfg).unwrap();
    assert_eq!(after.params, direct.params);

    let (_, asin, _, amp) = columns(&TABLE1, &[]);
    let out = apply_policy_line(&asin, &amp, &OutlierPolicy::Manual(vec![3, 5]), &cfg).unwrap();
    let a = out.after.linear().unwrap();
    assert!(
        (a.params[1] - 11.33).abs() <= REPORT_HALF_ULP
            && (a.params[0] - 0.08).abs() <= REPORT_HALF_ULP
    );
}

/// The iterative Bonferroni test picks exactly the report's outliers 4 and 3 of Data Set 2
/// (average vs cos θm) and then stops; on Data Set 1 it keeps observation 3, which the report
/// removed by eye (adjusted p = 0.25).
#[test]
fn bonferroni_on_report_data() {
    let cfg = FitConfig::default();
    let (cos, _, avg, _) = columns(&TABLE2, &[]);
    let out =
        apply_policy_line(&cos, &avg, &OutlierPolicy::Bonferroni { alpha: 0.05 }, &cfg).unwrap();
    let removed: Vec<usize> = out.removed.iter().map(|r| r.obs).collect();
    assert_eq!(removed, [4, 3]);
    assert_eq!(out.stop, Some(StopReason::NoneSignificant));
    // the reason carries the numbers of the test that removed the observation
    let first = &out.steps[0];
    assert_eq!(
        out.removed[0].reason,
        RemovalReason::Bonferroni {
            step: 1,
            abs_t: first.student_resid.abs(),
            nobs: 12,
            p_adjusted: first.p_adjusted,
            alpha: 0.05,
        }
    );
    assert!(first.p_adjusted < 0.05 && first.obs == 4);
    let a = out.after.linear().unwrap();
    assert!((a.params[1] - 9.76).abs() <= REPORT_HALF_ULP);
    assert_eq!(out.steps.len(), 3);
    assert!(!out.steps[2].removed && out.steps[2].p_adjusted >= 0.05);

    let (_, asin, _, amp) = columns(&TABLE1, &[]);
    let out = apply_policy_line(
        &asin,
        &amp,
        &OutlierPolicy::Bonferroni { alpha: 0.05 },
        &cfg,
    )
    .unwrap();
    assert!(out.removed.is_empty());
    assert_eq!(out.steps.len(), 1);
    assert_eq!(out.steps[0].obs, 3);
    assert_eq!(out.after.linear().unwrap().params, out.before.params);
}

/// Bonferroni stops (no error) when fewer than p + 2 observations remain.
#[test]
fn bonferroni_stops_when_too_few_remain() {
    let x = [0.0, 1.0, 2.0, 3.0];
    let y = [0.0, 1.0, 2.0001, 30.0];
    let out = apply_policy_line(
        &x,
        &y,
        &OutlierPolicy::Bonferroni { alpha: 0.999_999 },
        &FitConfig::default(),
    )
    .unwrap();
    assert_eq!(out.stop, Some(StopReason::TooFewObservations));
    assert_eq!(out.removed.len(), 1);
    assert_eq!(out.after.linear().unwrap().nobs, 3);
    let three = apply_policy_line(
        &x[..3],
        &y[..3],
        &OutlierPolicy::Bonferroni { alpha: 0.5 },
        &FitConfig::default(),
    )
    .unwrap();
    assert_eq!(three.stop, Some(StopReason::TooFewObservations));
    assert!(three.steps.is_empty());
}

#[test]
fn policy_errors() {
    let cfg = FitConfig::default();
    let (cos, _, avg, _) = columns(&TABLE2, &[]);
    let run = |p: OutlierPolicy| apply_policy_line(&cos, &avg, &p, &cfg).expect_err("must fail");
    let cases: [(OutlierError, &str); 7] = [
        (
            run(OutlierPolicy::Manual(vec![13])),
            "observation 13 does not exist: observations are numbered 1 to 12",
        ),
        (
            run(OutlierPolicy::Manual(vec![0])),
            "observation 0 does not exist",
        ),
        (
            run(OutlierPolicy::Manual(vec![3, 5, 3])),
            "observation 3 is listed more than once",
        ),
        (
            run(OutlierPolicy::Manual((1..=10).collect())),
            "leaves 2 for 2 parameters (need at least 3)",
        ),
        (
            run(OutlierPolicy::Bonferroni { alpha: 0.0 }),
            "strictly between 0 and 1",
        ),
        (
            run(OutlierPolicy::Huber { c: f64::NAN }),
            "finite and positive",
        ),
        (run(OutlierPolicy::Tukey { c: 0.0 }), "finite and positive"),
    ];
    for (e, msg) in cases {
        assert!(e.to_string().contains(msg), "`{e}` lacks `{msg}`");
    }
    // errors of the underlying fit name the stage
    let e = apply_policy_line(
        &[0.0, f64::NAN, 2.0],
        &[1.0, 2.0, 3.0],
        &OutlierPolicy::None,
        &cfg,
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "fit of all observations: non-finite value NaN in x at observation 2, column 2"
    );
    assert!(matches!(
        e,
        OutlierError::Fit {
            source: OlsError::NonFinite { obs: 2, .. },
            ..
        }
    ));
    // a refit that becomes a perfect fit
    let e = apply_policy_line(
        &[0.0, 1.0, 2.0, 3.0],
        &[0.0, 1.0, 2.0, 7.0],
        &OutlierPolicy::Manual(vec![4]),
        &cfg,
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("refit without observations 4: {}", OlsError::PerfectFit)
    );
    assert!(matches!(
        e,
        OutlierError::Fit {
            stage: FitStage::RefitWithout(ref obs),
            source: OlsError::PerfectFit,
        } if obs == &[4]
    ));
}

#[test]
fn robust_errors() {
    let cfg = FitConfig::default();
    let (cos, _, avg, _) = columns(&TABLE2, &[]);
    let x = line_design(&cos);
    let y = DVector::from_vec(avg);
    let huber = RobustNorm::Huber { c: 1.345 };
    // statsmodels needs 23 iterations here; a budget of 5 is not enough
    let e = fit_robust(
        &x,
        &y,
        &[],
        huber,
        &RobustConfig {
            maxiter: 5,
            tol: 1e-8,
        },
        &cfg,
    )
    .unwrap_err();
    assert!(
        matches!(e, OutlierError::NotConverged { iterations: 5, .. }),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .starts_with("IRLS did not converge in 5 iterations")
    );
    let e = fit_robust(
        &x,
        &y,
        &[],
        huber,
        &RobustConfig {
            maxiter: 1,
            tol: 1e-8,
        },
        &cfg,
    )
    .unwrap_err();
    assert!(matches!(e, OutlierError::InvalidRobustConfig(_)));
    let e = fit_robust(
        &x,
        &y,
        &[],
        huber,
        &RobustConfig {
            maxiter: 50,
            tol: 0.0,
        },
        &cfg,
    )
    .unwrap_err();
    assert!(matches!(e, OutlierError::InvalidRobustConfig(_)));
    // more than half of the OLS residuals exactly zero: MAD scale 0
    let xz = line_design(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let yz = DVector::from_vec(vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 60.0]);
    let ols = fit_ols(&xz, &yz, &[], &cfg).unwrap();
    assert!(
        ols.resid.iter().all(|r| r.abs() > 1e-9),
        "OLS spreads the outlier"
    );
    let dup = DVector::from_vec(vec![1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 9.0]);
    let xd = DMatrix::from_element(9, 1, 1.0);
    let r = fit_robust(
        &xd,
        &dup,
        &[],
        RobustNorm::Tukey { c: 4.685 },
        &RobustConfig::default(),
        &cfg,
    );
    assert!(matches!(r, Err(OutlierError::ZeroScale { .. })), "{r:?}");
}

#[test]
fn mad_matches_statsmodels_definition() {
    let n = Normal::standard();
    assert!((n.inverse_cdf(0.75) - MAD_NORMALIZER).abs() <= 1e-15);
    // statsmodels: sm.robust.scale.mad([1, -2, 3, -4], center=0) = 2.5 / 0.6744897501960817
    assert_eq!(
        mad_about_zero(&[1.0, -2.0, 3.0, -4.0]),
        2.5 / MAD_NORMALIZER
    );
    assert_eq!(mad_about_zero(&[1.0, -2.0, 3.0]), 2.0 / MAD_NORMALIZER);
}

/// A very large Huber constant gives every point weight 1: the OLS fit.
#[test]
fn huber_with_huge_c_is_ols() {
    let cfg = FitConfig::default();
    let (cos, _, avg, _) = columns(&TABLE2, &[]);
    let out = apply_policy_line(&cos, &avg, &OutlierPolicy::Huber { c: 1e9 }, &cfg).unwrap();
    let rf = out.after.robust().unwrap();
    assert!(rf.weights.iter().all(|&w| w == 1.0));
    assert!(out.downweighted.is_empty());
    assert_vec("params", &rf.params, &out.before.params, REF_RTOL);
    assert_eq!(rf.iterations, 2);
}
