//! Fits of ARL-MR-524 reproduced from the printed tables, and the NIST StRD Longley problem.

use crate::common::data::{TABLE1, TABLE2, TABLE3, TABLE4, columns};
use crate::common::tol::{REPORT_HALF_ULP, assert_scalar};
use magsonde_est::ols::{DEFAULT_COND_WARN, FitConfig, OlsWarning, fit_line, fit_ols};
use nalgebra::{DMatrix, DVector};

/// (table, removed observations, regressor, response, printed slope, printed intercept)
/// Data Set 4: observations 1 and 3 are removed for the average only; the printed
/// peak-to-peak line 29.25x + 0.06 is the fit of all nine observations.
/// The report prints "y = 11.33 + 0.08x" for Table 1 without observations 3 and 5; the
/// coefficients are swapped in print: the fit is slope 11.33, intercept 0.08.
#[test]
fn report_fits_follow_from_the_printed_tables() {
    #[allow(clippy::type_complexity)]
    let cases: [(&[[f64; 3]], &[usize], &str, &str, f64, f64); 8] = [
        (&TABLE2, &[3, 4], "cos", "average", 9.76, 88.77),
        (&TABLE2, &[], "abssin", "amplitude", 30.87, 0.14),
        (&TABLE1, &[], "abssin", "amplitude", 11.83, 0.14),
        (&TABLE1, &[3], "abssin", "amplitude", 11.94, -0.01),
        (&TABLE1, &[3, 5], "abssin", "amplitude", 11.33, 0.08),
        (&TABLE3, &[], "abssin", "amplitude", 9.95, 0.19),
        (&TABLE4, &[1, 3], "cos", "average", -9.63, 74.22),
        (&TABLE4, &[], "abssin", "amplitude", 29.25, 0.06),
    ];
    for (table, drop, xname, yname, slope, intercept) in cases {
        let (cos, asin, avg, amp) = columns(table, drop);
        let x = if xname == "cos" { cos } else { asin };
        let y = if yname == "average" { avg } else { amp };
        let f = fit_line(&x, &y, &FitConfig::default()).unwrap();
        assert_eq!(f.names, ["const", "x"]);
        assert!(
            (f.params[1] - slope).abs() <= REPORT_HALF_ULP,
            "drop {drop:?}: slope {} vs printed {slope}",
            f.params[1]
        );
        assert!(
            (f.params[0] - intercept).abs() <= REPORT_HALF_ULP,
            "drop {drop:?}: intercept {} vs printed {intercept}",
            f.params[0]
        );
        assert_eq!(f.param("x"), Some(f.params[1]));
    }
}

/// The report's scale factors: slope / (|M| cos 75°) = 81.98 for the average output and
/// slope / (|M| sin 75°) = 69.48 for the peak-to-peak, with |M| = 0.46 (Data Set 2).
/// The printed 81.98 follows from the *rounded* slope 9.76; the unrounded slope 9.7622 gives
/// 82.00. The peak-to-peak value is 69.48 either way.
#[test]
fn report_scale_factors_of_data_set_2() {
    let k_avg = 0.46 * 75f64.to_radians().cos();
    let k_amp = 0.46 * 75f64.to_radians().sin();
    let (cos, _, avg, _) = columns(&TABLE2, &[3, 4]);
    let avg_fit = fit_line(&cos, &avg, &FitConfig::default()).unwrap();
    let rounded = (avg_fit.params[1] * 100.0).round() / 100.0;
    assert!((rounded / k_avg - 81.98).abs() < 0.005);
    assert!(
        (avg_fit.params[1] / k_avg - 82.00).abs() < 0.005,
        "{}",
        avg_fit.params[1] / k_avg
    );
    let (_, asin, _, amp) = columns(&TABLE2, &[]);
    let amp_fit = fit_line(&asin, &amp, &FitConfig::default()).unwrap();
    assert!((amp_fit.params[1] / k_amp - 69.48).abs() < 0.005);
    // the disagreement the report notes lies far outside the 95 % intervals of both slopes
    let (lo_avg, _) = avg_fit.conf_int[1];
    let (_, hi_amp) = amp_fit.conf_int[1];
    assert!(
        lo_avg / k_avg > hi_amp / k_amp,
        "{} vs {}",
        lo_avg / k_avg,
        hi_amp / k_amp
    );
}

/// NIST StRD Longley: certified values (NIST, as transcribed in statsmodels'
/// `regression/tests/results/results_regression.py`). The design is ill-conditioned
/// (condition number 4.86e9, statsmodels 0.15.0 `condition_number` = 4859257015.4550705),
/// so agreement is limited by conditioning: we require 1e-8 relative for params and bse.
#[test]
fn longley_matches_nist_certified_values_and_warns() {
    #[rustfmt::skip]
    let data: [[f64; 7]; 16] = [
        [83.0, 234289.0, 2356.0, 1590.0, 107608.0, 1947.0, 60323.0],
        [88.5, 259426.0, 2325.0, 1456.0, 108632.0, 1948.0, 61122.0],
        [88.2, 258054.0, 3682.0, 1616.0, 109773.0, 1949.0, 60171.0],
        [89.5, 284599.0, 3351.0, 1650.0, 110929.0, 1950.0, 61187.0],
        [96.2, 328975.0, 2099.0, 3099.0, 112075.0, 1951.0, 63221.0],
        [98.1, 346999.0, 1932.0, 3594.0, 113270.0, 1952.0, 63639.0],
        [99.0, 365385.0, 1870.0, 3547.0, 115094.0, 1953.0, 64989.0],
        [100.0, 363112.0, 3578.0, 3350.0, 116219.0, 1954.0, 63761.0],
        [101.2, 397469.0, 2904.0, 3048.0, 117388.0, 1955.0, 66019.0],
        [104.6, 419180.0, 2822.0, 2857.0, 118734.0, 1956.0, 67857.0],
        [108.4, 442769.0, 2936.0, 2798.0, 120445.0, 1957.0, 68169.0],
        [110.8, 444546.0, 4681.0, 2637.0, 121950.0, 1958.0, 66513.0],
        [112.6, 482704.0, 3813.0, 2552.0, 123366.0, 1959.0, 68655.0],
        [114.2, 502601.0, 3931.0, 2514.0, 125368.0, 1960.0, 69564.0],
        [115.7, 518173.0, 4806.0, 2572.0, 127852.0, 1961.0, 69331.0],
        [116.9, 554894.0, 4007.0, 2827.0, 130081.0, 1962.0, 70551.0],
    ];
    let x = DMatrix::from_fn(16, 7, |i, j| if j < 6 { data[i][j] } else { 1.0 });
    let y = DVector::from_fn(16, |i, _| data[i][6]);
    let f = fit_ols(
        &x,
        &y,
        &["GNPDEFL", "GNP", "UNEMP", "ARMED", "POP", "YEAR", "const"],
        &FitConfig::default(),
    )
    .unwrap();
    let params = [
        15.0618722713733,
        -0.358191792925910E-01,
        -2.02022980381683,
        -1.03322686717359,
        -0.511041056535807E-01,
        1829.15146461355,
        -3482258.63459582,
    ];
    let bse = [
        84.9149257747669,
        0.334910077722432E-01,
        0.488399681651699,
        0.214274163161675,
        0.226073200069370,
        455.478499142212,
        890420.383607373,
    ];
    for j in 0..7 {
        assert_scalar(&format!("longley param {j}"), f.params[j], params[j], 1e-8);
        assert_scalar(&format!("longley bse {j}"), f.bse[j], bse[j], 1e-8);
    }
    assert_scalar("scale", f.scale, 92936.0061673238, 1e-9);
    assert_scalar("rsquared", f.r_squared, 0.995479004577296, 1e-12);
    assert_scalar("ssr", f.ssr, 836424.055505915, 1e-9);
    assert_scalar("ess", f.ess, 184172401.944494, 1e-9);
    assert_scalar("fvalue", f.f_value.unwrap(), 330.285339234588, 1e-9);
    assert_eq!(
        (f.df_model, f.df_resid, f.k_constant, f.const_idx),
        (6, 9, 1, Some(6))
    );
    assert_scalar(
        "condition number",
        f.condition_number,
        4859257015.4550705,
        1e-6,
    );
    assert_eq!(f.warnings.len(), 1, "{:?}", f.warnings);
    match &f.warnings[0] {
        OlsWarning::IllConditioned {
            condition_number,
            threshold,
        } => {
            assert_eq!(*threshold, DEFAULT_COND_WARN);
            assert_eq!(*condition_number, f.condition_number);
            assert!(
                f.warnings[0]
                    .to_string()
                    .contains("condition number is large")
            );
        }
        w => panic!("unexpected warning {w:?}"),
    }
    // the threshold is configurable
    let quiet = FitConfig {
        cond_warn: 1e10,
        ..FitConfig::default()
    };
    assert!(fit_ols(&x, &y, &[], &quiet).unwrap().warnings.is_empty());
    assert_eq!(fit_ols(&x, &y, &[], &quiet).unwrap().names[6], "const");
}

/// The smallest-eigenvalue warning (statsmodels' second summary note) on a tiny-scaled design.
#[test]
fn small_eigenvalue_warning() {
    let x: Vec<f64> = (0..8).map(|i| 1e-6 * f64::from(i)).collect();
    let y: Vec<f64> = (0..8)
        .map(|i| f64::from(i) + 0.1 * f64::from(i % 3))
        .collect();
    let f = fit_line(&x, &y, &FitConfig::default()).unwrap();
    assert!(
        f.warnings
            .iter()
            .any(|w| matches!(w, OlsWarning::SmallEigenvalue { .. })),
        "{:?}",
        f.warnings
    );
    assert!(
        f.warnings
            .iter()
            .any(|w| matches!(w, OlsWarning::IllConditioned { .. }))
    );
    assert!(f.eigenvals[1] < 1e-10);
}
