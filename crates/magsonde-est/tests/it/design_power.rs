//! The noncentral-t power of the ratio test, the heteroscedastic (record
//! error) prediction and the per-sample → record noise theory of
//! `magsonde_est::design`.
//!
//! Reference values: `tests/reference/nct_reference.py` (scipy 1.17.1
//! `stats.nct`, `stats.t`), printed with 17 significant digits.

use magsonde_est::calib::SensorGeometry;
use magsonde_est::design::{
    DesignConfig, DesignError, RecordError, SampleNoise, Truth, nct_cdf, predict, predict_records,
    ratio_power, ratio_power_normal, ratio_test_power, ratio_test_power_inflated, record_sd_theory,
};
use magsonde_est::reduce::Reduction;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Named tolerances of these tests.
mod tol {
    /// nct_cdf against scipy (both series converge to ~1e-15).
    pub const NCT_ATOL: f64 = 1e-10;
    /// Power and Welch df against the scipy script.
    pub const POWER_ATOL: f64 = 1e-9;
    /// Closed-form identities (sums in a different order).
    pub const IDENT_RTOL: f64 = 1e-12;
}

const TABLE2: [f64; 12] = [
    180.0, 0.0, 180.0, 0.0, 343.7, 17.4, 238.8, 256.6, 190.1, 196.8, 214.1, 14.6,
];

fn inclined() -> DesignConfig {
    DesignConfig {
        geometry: SensorGeometry::Inclined { mount_deg: 75.0 },
        field: 0.46,
        sigma: 0.5,
        lsb: 1.0,
        amplitude_sigma: None,
    }
}

#[test]
fn nct_cdf_matches_scipy() {
    let cases = [
        ((2.0, 10.0, 1.5), 0.6591540724421909),
        ((-1.0, 5.0, 0.5), 0.08244409105672337),
        ((0.0, 7.0, 2.0), 0.02275013194817922),
        ((3.5, 20.0, -1.0), 0.9999608994346619),
        ((1.2, 3.0, 4.0), 0.004830222979712103),
        ((2.2281, 10.0, 0.0), 0.9749983532067628),
        ((10.0, 30.0, 8.0), 0.8812134923778832),
        ((-2.0, 15.0, -3.0), 0.8343296537488167),
        ((2.0, 100.0, 25.0), 5.425477453900605e-115),
        ((1.8, 8.5, -0.3), 0.970516726500581),
    ];
    for ((t, df, nc), e) in cases {
        let a = nct_cdf(t, df, nc).unwrap();
        assert!(
            (a - e).abs() < tol::NCT_ATOL,
            "nct({t},{df},{nc}) = {a}, scipy {e}"
        );
    }
}

#[test]
fn nct_with_zero_noncentrality_is_student_t() {
    for df in [1.0, 2.5, 9.0, 40.0] {
        let t = StudentsT::new(0.0, 1.0, df).unwrap();
        for x in [-3.0, -0.7, 0.0, 0.4, 2.0, 6.0] {
            let a = nct_cdf(x, df, 0.0).unwrap();
            assert!((a - t.cdf(x)).abs() < tol::NCT_ATOL, "df {df} x {x}: {a}");
        }
    }
}

#[test]
fn ratio_test_power_matches_scipy() {
    // (ratio, sf1, se_avg, se_amp, df_avg, df_amp, alpha) -> (power, nu)
    let cases = [
        (
            (0.9, 82.0, 0.0, 2.0, 10.0, 10.0, 0.05),
            0.9575011357023806,
            10.0,
        ),
        (
            (0.97, 82.0, 1.5, 1.2, 10.0, 10.0, 0.05),
            0.23645230114213833,
            19.300785290482846,
        ),
        (
            (1.05, -60.0, 0.8, 2.5, 7.0, 12.0, 0.01),
            0.05934131302851646,
            14.544657457627581,
        ),
        (
            (0.99, 82.0, 0.05, 0.5, 10.0, 10.0, 0.05),
            0.31584768202579055,
            10.196001172205605,
        ),
    ];
    for ((r, sf1, sea, sep, dfa, dfp, a), power, nu) in cases {
        let t = Truth {
            sf_axial: sf1,
            ratio: r,
        };
        let p = ratio_test_power(&t, sea, sep, (dfa, dfp), a).unwrap();
        assert!(
            (p.power - power).abs() < tol::POWER_ATOL,
            "{r}: {} vs {power}",
            p.power
        );
        assert!(
            (p.df - nu).abs() < tol::POWER_ATOL * nu,
            "{r}: df {} vs {nu}",
            p.df
        );
        // No inflation is the same calculation.
        let q = ratio_test_power_inflated(&t, sea, sep, (dfa, dfp), a, (1.0, 1.0)).unwrap();
        assert_eq!(p, q);
    }
}

#[test]
fn ratio_power_is_alpha_at_the_null_and_inflation_costs_power() {
    let t1 = Truth {
        sf_axial: 82.0,
        ratio: 1.0,
    };
    for alpha in [0.01, 0.05, 0.2] {
        let p = ratio_power(&inclined(), &TABLE2, &t1, alpha).unwrap();
        assert!((p - alpha).abs() < 1e-12, "size {p} at alpha {alpha}");
    }
    let t = Truth {
        sf_axial: 82.0,
        ratio: 0.97,
    };
    // The t-based power is below the normal approximation for N = 12 (wider
    // critical value, estimated se): the previous closing note measured the
    // normal approximation ~0.02 high against the Monte Carlo.
    let exact = ratio_power(&inclined(), &TABLE2, &t, 0.05).unwrap();
    let normal = ratio_power_normal(&inclined(), &TABLE2, &t, 0.05).unwrap();
    assert!(
        exact < normal && normal - exact < 0.05,
        "{exact} vs {normal}"
    );
    // An inflated variance estimate (lack of fit) lowers the power; a deflated one raises it.
    let p = |k: f64| {
        ratio_test_power_inflated(&t, 1.5, 1.2, (10.0, 10.0), 0.05, (k, k))
            .unwrap()
            .power
    };
    assert!(
        p(2.0) < p(1.0) && p(1.0) < p(0.5),
        "{} {} {}",
        p(2.0),
        p(1.0),
        p(0.5)
    );
    // Under the null, inflation k makes the test conservative: size < alpha.
    let s = ratio_test_power_inflated(&t1, 1.5, 1.2, (10.0, 10.0), 0.05, (2.0, 2.0)).unwrap();
    assert!(s.power < 0.05, "{}", s.power);
}

fn errs(sd: f64, m: f64) -> RecordError {
    RecordError {
        sd_average: sd,
        sd_amplitude: sd,
        mean_error_average: m,
        mean_error_amplitude: m,
        pilot_n: 0,
    }
}

#[test]
fn record_prediction_reduces_to_the_homoscedastic_theory() {
    let cfg = inclined();
    let recs: Vec<(f64, usize)> = TABLE2.iter().map(|&a| (a, 0)).collect();
    let rp = predict_records(&cfg, &recs, &[errs(0.5, 0.0)]).unwrap();
    let p = predict(&cfg, &TABLE2).unwrap();
    let rel = |a: f64, e: f64| ((a - e) / e).abs();
    assert!(rel(rp.se_bias.value, p.se_bias) < tol::IDENT_RTOL);
    assert!(rel(rp.se_sf_avg.unwrap().value, p.se_sf_avg.unwrap()) < tol::IDENT_RTOL);
    assert!(rel(rp.se_sf_amp.value, p.se_sf_amp) < tol::IDENT_RTOL);
    assert_eq!(rp.se_bias.error, 0.0);
    assert!((rp.se_inflation_amplitude - 1.0).abs() < tol::IDENT_RTOL);
    assert!((rp.se_inflation_average.unwrap() - 1.0).abs() < tol::IDENT_RTOL);
    assert_eq!(rp.bias_sf_amp.value, 0.0);
}

#[test]
fn record_prediction_of_biases_and_heteroscedastic_errors() {
    let cfg = DesignConfig {
        lsb: 0.0,
        ..inclined()
    };
    // Mean amplitude error linear in z = |sin θm|: 0.2 + 1.5 z shifts the
    // slope by exactly 1.5, i.e. Sf_amp by 1.5/(|M| sin θ₂), without lack of fit.
    let angles = [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0];
    let models: Vec<RecordError> = angles
        .iter()
        .map(|a: &f64| {
            let z = a.to_radians().sin().abs();
            RecordError {
                mean_error_amplitude: 0.2 + 1.5 * z,
                ..errs(0.3, 0.0)
            }
        })
        .collect();
    let recs: Vec<(f64, usize)> = angles.iter().enumerate().map(|(i, &a)| (a, i)).collect();
    let rp = predict_records(&cfg, &recs, &models).unwrap();
    let expect = 1.5 / (0.46 * 75f64.to_radians().sin());
    assert!(((rp.bias_sf_amp.value - expect) / expect).abs() < tol::IDENT_RTOL);
    assert!((rp.se_inflation_amplitude - 1.0).abs() < tol::IDENT_RTOL);
    // A bias that is largest at the ends (not linear in z) is lack of fit: s² is inflated.
    let curved: Vec<RecordError> = angles
        .iter()
        .map(|a: &f64| RecordError {
            mean_error_amplitude: if a.to_radians().sin().abs() < 1e-9 {
                1.5
            } else {
                1.0
            },
            ..errs(0.3, 0.0)
        })
        .collect();
    let rc = predict_records(&cfg, &recs, &curved).unwrap();
    assert!(
        rc.se_inflation_amplitude > 1.0,
        "{}",
        rc.se_inflation_amplitude
    );
    // Heteroscedastic errors: one noisy record at 90° (z = 1, the lever arm).
    let mut het = vec![errs(0.3, 0.0); angles.len()];
    het[3].sd_amplitude = 1.2;
    let rh = predict_records(&cfg, &recs, &het).unwrap();
    // Sandwich by hand: Var ŝ = Σ wᵢ² σᵢ², wᵢ = (zᵢ − z̄)/Szz.
    let z: Vec<f64> = angles.iter().map(|a| a.to_radians().sin().abs()).collect();
    let zm = z.iter().sum::<f64>() / 7.0;
    let szz: f64 = z.iter().map(|v| (v - zm).powi(2)).sum();
    let var: f64 = z
        .iter()
        .zip(&het)
        .map(|(v, e)| ((v - zm) / szz).powi(2) * e.sd_amplitude.powi(2))
        .sum();
    let se = var.sqrt() / (0.46 * 75f64.to_radians().sin());
    assert!(((rh.se_sf_amp.value - se) / se).abs() < tol::IDENT_RTOL);
    // A pilot of P records gives the prediction an error ~ se/√(2(P − 1)) for one shared model.
    let shared: Vec<(f64, usize)> = angles.iter().map(|&a| (a, 0)).collect();
    let mut m = errs(0.3, 0.0);
    m.pilot_n = 201;
    let rs = predict_records(&cfg, &shared, &[m]).unwrap();
    let rel_err = rs.se_sf_amp.error / rs.se_sf_amp.value;
    assert!(
        (rel_err - (1.0 / (2.0 * 200.0f64)).sqrt()).abs() < 1e-12,
        "{rel_err}"
    );
}

#[test]
fn record_theory_formulas() {
    let noise = SampleNoise {
        sigma: 0.5,
        lsb: 1.0,
        noise_gain_dc: 1.0,
        noise_gain_spin: 1.0,
    };
    let v = 0.25 + 1.0 / 12.0;
    let th = record_sd_theory(Reduction::Mean, Reduction::PeakToPeak, &noise, 1000, 1000.0);
    assert!((th.average.unwrap() - (v / 1000.0f64).sqrt()).abs() < 1e-15);
    assert_eq!(th.amplitude, None); // (max − min)/2 has no closed form
    let th = record_sd_theory(Reduction::Sine3, Reduction::Sine3, &noise, 800, 790.0);
    assert!((th.average.unwrap() - (v / 800.0f64).sqrt()).abs() < 1e-15);
    assert!((th.amplitude.unwrap() - (2.0 * v / 800.0f64).sqrt()).abs() < 1e-15);
    // Noise before a filter: the sine fit sees the density at f_spin.
    let f = SampleNoise {
        noise_gain_spin: 0.5,
        ..noise
    };
    let th = record_sd_theory(Reduction::Midrange, Reduction::Sine3, &f, 800, 800.0);
    assert_eq!(th.average, None);
    let vf = 0.25 * 0.25 + 1.0 / 12.0;
    assert!((th.amplitude.unwrap() - (2.0 * vf / 800.0f64).sqrt()).abs() < 1e-15);
}

#[test]
fn bad_inputs_are_errors() {
    assert!(matches!(
        nct_cdf(1.0, 0.0, 1.0),
        Err(DesignError::InvalidInput(_))
    ));
    assert!(matches!(
        nct_cdf(f64::NAN, 3.0, 1.0),
        Err(DesignError::InvalidInput(_))
    ));
    let t = Truth {
        sf_axial: 82.0,
        ratio: 0.97,
    };
    assert!(ratio_test_power(&t, 0.0, 0.0, (10.0, 10.0), 0.05).is_err());
    assert!(ratio_test_power(&t, 1.0, 1.0, (0.0, 10.0), 0.05).is_err());
    assert!(ratio_test_power_inflated(&t, 1.0, 1.0, (9.0, 9.0), 0.05, (0.0, 1.0)).is_err());
    let recs = [(0.0, 0), (90.0, 1), (180.0, 0)];
    assert!(predict_records(&inclined(), &recs, &[errs(0.3, 0.0)]).is_err());
    let nan = RecordError {
        sd_amplitude: f64::NAN,
        ..errs(0.3, 0.0)
    };
    assert!(predict_records(&inclined(), &[(0.0, 0), (90.0, 0), (180.0, 0)], &[nan]).is_err());
}
