//! Bad input gives a clear error, never a panic or NaN.

use magsonde_est::ols::{FitConfig, OlsError, fit_line, fit_ols, fit_wls, line_design};
use nalgebra::{DMatrix, DVector};

fn x4() -> DMatrix<f64> {
    line_design(&[0.0, 1.0, 2.0, 3.0])
}

#[test]
fn error_cases() {
    let y = DVector::from_vec(vec![1.0, 2.1, 2.9, 4.2]);
    let cfg = FitConfig::default();
    let cases: Vec<(&str, Result<_, OlsError>, OlsError, &str)> = vec![
        (
            "nan in x",
            fit_line(&[0.0, f64::NAN, 2.0], &[1.0, 2.0, 3.5], &cfg),
            OlsError::NonFinite {
                what: "x",
                obs: 2,
                column: Some(2),
                value: f64::NAN,
            },
            "observation 2",
        ),
        (
            "inf in y",
            fit_line(&[0.0, 1.0, 2.0], &[1.0, 2.0, f64::INFINITY], &cfg),
            OlsError::NonFinite {
                what: "y",
                obs: 3,
                column: None,
                value: f64::INFINITY,
            },
            "in y at observation 3",
        ),
        (
            "nan weight",
            fit_wls(
                &x4(),
                &y,
                &DVector::from_vec(vec![1.0, 1.0, f64::NAN, 1.0]),
                &[],
                &cfg,
            ),
            OlsError::NonFinite {
                what: "weights",
                obs: 3,
                column: None,
                value: f64::NAN,
            },
            "weights at observation 3",
        ),
        (
            "zero weight",
            fit_wls(
                &x4(),
                &y,
                &DVector::from_vec(vec![1.0, 0.0, 1.0, 1.0]),
                &[],
                &cfg,
            ),
            OlsError::NonPositiveWeight { obs: 2, value: 0.0 },
            "not positive",
        ),
        (
            "negative weight",
            fit_wls(
                &x4(),
                &y,
                &DVector::from_vec(vec![1.0, 1.0, 1.0, -2.0]),
                &[],
                &cfg,
            ),
            OlsError::NonPositiveWeight {
                obs: 4,
                value: -2.0,
            },
            "observation 4",
        ),
        (
            "n == p",
            fit_line(&[0.0, 1.0], &[1.0, 2.0], &cfg),
            OlsError::NoResidualDof { nobs: 2, params: 2 },
            "need at least 3",
        ),
        (
            "empty",
            fit_line(&[], &[], &cfg),
            OlsError::NoResidualDof { nobs: 0, params: 2 },
            "0 observations",
        ),
        (
            "rank deficient",
            fit_ols(
                &DMatrix::from_row_slice(
                    4,
                    3,
                    &[1.0, 0.0, 0.0, 1.0, 1.0, 2.0, 1.0, 2.0, 4.0, 1.0, 3.0, 6.0],
                ),
                &y,
                &[],
                &cfg,
            ),
            OlsError::RankDeficient { rank: 2, cols: 3 },
            "rank 2 < 3 columns",
        ),
        (
            "constant regressor duplicating the intercept",
            fit_line(&[5.0, 5.0, 5.0, 5.0], &[1.0, 2.0, 3.0, 4.0], &cfg),
            OlsError::RankDeficient { rank: 1, cols: 2 },
            "rank-deficient",
        ),
        (
            "perfect fit",
            fit_line(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0], &cfg),
            OlsError::PerfectFit,
            "perfect fit",
        ),
        (
            "length mismatch",
            fit_line(&[0.0, 1.0, 2.0], &[1.0, 3.0], &cfg),
            OlsError::DimensionMismatch {
                what: "y",
                expected: 3,
                found: 2,
            },
            "expected length 3",
        ),
        (
            "names",
            fit_ols(&x4(), &y, &["a"], &cfg),
            OlsError::DimensionMismatch {
                what: "names",
                expected: 2,
                found: 1,
            },
            "names",
        ),
        (
            "no columns",
            fit_ols(&DMatrix::zeros(4, 0), &y, &[], &cfg),
            OlsError::NoRegressors,
            "no columns",
        ),
        (
            "bad level",
            fit_ols(
                &x4(),
                &y,
                &[],
                &FitConfig {
                    conf_level: 1.0,
                    ..cfg
                },
            ),
            OlsError::InvalidConfig(
                "confidence level must be strictly between 0 and 1, got 1".into(),
            ),
            "between 0 and 1",
        ),
        (
            "bad cond_warn",
            fit_ols(
                &x4(),
                &y,
                &[],
                &FitConfig {
                    cond_warn: f64::NAN,
                    ..cfg
                },
            ),
            OlsError::InvalidConfig("cond_warn must be >= 1 (or infinity), got NaN".into()),
            "cond_warn",
        ),
    ];
    for (what, got, expected, message) in cases {
        let err = got.expect_err(what);
        // NaN != NaN: compare the Debug text
        assert_eq!(format!("{err:?}"), format!("{expected:?}"), "{what}");
        assert!(
            err.to_string().contains(message),
            "{what}: `{err}` lacks `{message}`"
        );
    }
}

#[test]
fn prediction_errors_and_levels() {
    let f = fit_line(
        &[0.0, 1.0, 2.0, 3.0],
        &[1.0, 2.1, 2.9, 4.2],
        &FitConfig::default(),
    )
    .unwrap();
    assert!(matches!(
        f.predict(&[1.0]),
        Err(OlsError::DimensionMismatch { what: "x0", .. })
    ));
    assert!(matches!(
        f.predict(&[1.0, f64::NAN]),
        Err(OlsError::NonFinite {
            what: "x0",
            column: Some(2),
            ..
        })
    ));
    assert!(matches!(
        f.predict_with(&[1.0, 1.0], 0.0, 1.0),
        Err(OlsError::InvalidConfig(_))
    ));
    assert!(matches!(
        f.predict_with(&[1.0, 1.0], 0.9, 0.0),
        Err(OlsError::NonPositiveWeight { .. })
    ));
    assert!(f.conf_int_at(1.5).is_err());
    // wider level, wider interval; prediction band contains the confidence band
    let p90 = f.predict_with(&[1.0, 1.5], 0.90, 1.0).unwrap();
    let p99 = f.predict_with(&[1.0, 1.5], 0.99, 1.0).unwrap();
    assert!(p99.mean_lo < p90.mean_lo && p90.mean_hi < p99.mean_hi);
    assert!(p90.obs_lo < p90.mean_lo && p90.mean_hi < p90.obs_hi);
    // a heavier weight for the new observation narrows the prediction band
    let heavy = f.predict_with(&[1.0, 1.5], 0.90, 4.0).unwrap();
    assert!(heavy.obs_se < p90.obs_se && heavy.obs_se > p90.mean_se);
}

/// A leverage-one observation (its own indicator column) gets `None`, not NaN, and
/// n = p + 1 leaves the leave-one-out statistics undefined.
#[test]
fn undefined_diagnostics_are_none() {
    let x = DMatrix::from_row_slice(
        5,
        3,
        &[
            1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 2.0, 0.0, 1.0, 3.1, 0.0, 1.0, 1.5, 1.0,
        ],
    );
    let y = DVector::from_vec(vec![0.1, 1.2, 1.9, 3.2, 7.0]);
    let f = fit_ols(&x, &y, &[], &FitConfig::default()).unwrap();
    let inf = &f.influence;
    assert!((inf.leverage[4] - 1.0).abs() < 1e-12);
    assert_eq!(inf.resid_studentized_internal[4], None);
    assert_eq!(inf.cooks_distance[4], None);
    assert_eq!(inf.outlier_bonf_p[4], None);
    assert!(
        inf.resid_studentized_external[..4]
            .iter()
            .all(Option::is_some)
    );
    let f3 = fit_line(&[0.0, 1.0, 2.0], &[0.0, 1.1, 1.9], &FitConfig::default()).unwrap();
    assert!(
        f3.influence
            .resid_studentized_external
            .iter()
            .all(Option::is_none)
    );
    assert!(
        f3.influence
            .resid_studentized_internal
            .iter()
            .all(Option::is_some)
    );
    // JSON output has no NaN (serde_json would write null for NaN silently; check values)
    let json = serde_json::to_value(&f3).unwrap();
    assert!(json["influence"]["dffits"][0].is_null());
    assert!(json["params"][1].as_f64().unwrap().is_finite());
}

/// Intercept-only model: df_model = 0, so there is no F test (statsmodels gives NaN).
#[test]
fn intercept_only_has_no_f_test() {
    let x = DMatrix::from_element(5, 1, 1.0);
    let y = DVector::from_vec(vec![1.0, 2.0, 4.0, 3.0, 5.0]);
    let f = fit_ols(&x, &y, &[], &FitConfig::default()).unwrap();
    assert_eq!(
        (f.k_constant, f.df_model, f.f_value, f.f_pvalue),
        (1, 0, None, None)
    );
    assert_eq!(f.names, ["const"]);
    assert!((f.params[0] - 3.0).abs() < 1e-14);
    assert!(f.r_squared.abs() < 1e-14);
}

/// A t quantile at degrees of freedom that are not a positive number is an
/// error, not a panic.
#[test]
fn t_quantile_rejects_a_bad_df() {
    use magsonde_est::ols::t_quantile_two_sided;
    for df in [0.0, -0.0, -1.0, -3.5, f64::NEG_INFINITY] {
        assert_eq!(
            t_quantile_two_sided(0.95, df),
            Err(OlsError::InvalidDf { df }),
            "df = {df}"
        );
    }
    let nan = t_quantile_two_sided(0.95, f64::NAN);
    assert!(
        matches!(nan, Err(OlsError::InvalidDf { df }) if df.is_nan()),
        "{nan:?}"
    );
    assert_eq!(
        t_quantile_two_sided(0.95, 0.0).unwrap_err().to_string(),
        "t quantile: the degrees of freedom must be a positive number, got 0"
    );
    assert!((t_quantile_two_sided(0.95, 10.0).unwrap() - 2.228138851986274).abs() < 1e-12);
}
