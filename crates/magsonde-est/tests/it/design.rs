//! Experiment design: closed forms, reference values from numpy/scipy, exhaustive search.
//!
//! Reference values were computed with numpy 2 / scipy 1.17.1:
//!
//! ```python
//! from scipy import stats; import numpy as np
//! stats.ncf.sf(f, d1, d2, nc); stats.ncx2.sf(x, k, nc)
//! ang = np.array([180,0,180,0,343.7,17.4,238.8,256.6,190.1,196.8,214.1,14.6])
//! x = np.cos(np.radians(ang)); z = np.abs(np.sin(np.radians(ang)))
//! sig2 = 0.5**2 + 1/12                        # sigma 0.5, LSB 1 (Sheppard)
//! X = np.c_[np.ones(12), x]; Z = np.c_[np.ones(12), z]
//! C = sig2*np.linalg.inv(X.T@X); D = sig2*np.linalg.inv(Z.T@Z)
//! th = np.radians(75); M = 0.46
//! se_b = np.sqrt(C[0,0]); se_sfavg = np.sqrt(C[1,1])/(M*np.cos(th)); se_sfamp = np.sqrt(D[1,1])/(M*np.sin(th))
//! logdet = np.log(np.linalg.det(np.linalg.inv(C))) + np.log(np.linalg.det(np.linalg.inv(D)))
//! A = C[0,0] + C[1,1]/np.cos(th)**2 + D[1,1]/np.sin(th)**2
//! H = X@np.linalg.inv(X.T@X)@X.T; q = x**2
//! lam = 4.0*q@(np.eye(12)-H)@q/sig2           # delta = 2
//! power = stats.ncf.sf(stats.f.isf(0.05,1,9), 1, 9, lam)
//! ```

use magsonde_est::calib::SensorGeometry;
use magsonde_est::design::{
    Criterion, DesignConfig, DesignError, FrequencyConfig, Line, Truth, angle_grid,
    compromise_design, curvature_noncentrality, curvature_power, cutoff_matching_mount_error,
    frequency_plan, ncf_sf, ncx2_sf, optimal_design, plan_power, predict, ratio_power,
};

/// Named tolerances of these tests.
mod tol {
    /// Linear algebra against numpy (closed-form sums vs matrix inverses).
    pub const LINALG_RTOL: f64 = 1e-10;
    /// Poisson-mixture distribution functions against scipy (both converge to ~1e-14;
    /// scipy's ncf uses a different series, so allow more).
    pub const DIST_ATOL: f64 = 1e-9;
    /// Two criterion values that should be equal up to rounding.
    pub const CRIT_RTOL: f64 = 1e-12;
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

fn rel(a: f64, e: f64) -> f64 {
    ((a - e) / e).abs()
}

#[test]
fn noncentral_distributions_match_scipy() {
    let ncf = [
        ((4.0, 1.0, 9.0, 5.0), 0.6051815844784021),
        ((2.5, 2.0, 20.0, 12.0), 0.9119035070579383),
        ((5.117, 1.0, 9.0, 1e-9), 0.05000641355846954),
        ((10.0, 1.0, 30.0, 25.0), 0.9576841040124164),
        ((1.0, 3.0, 7.0, 0.5), 0.5079924378818509),
    ];
    for ((f, d1, d2, nc), e) in ncf {
        let a = ncf_sf(f, d1, d2, nc).unwrap();
        assert!(
            (a - e).abs() < tol::DIST_ATOL,
            "ncf({f},{d1},{d2},{nc}) = {a}, scipy {e}"
        );
    }
    let ncx2 = [
        ((7.8, 3.0, 10.0), 0.7619312163385227),
        ((3.84, 1.0, 5.0), 0.6089224289189846),
        ((11.07, 5.0, 0.5), 0.07291067269454402),
        ((100.0, 2.0, 80.0), 0.15798126589828898),
        ((5.99, 2.0, 1e-9), 0.05003662716151613),
    ];
    for ((x, k, nc), e) in ncx2 {
        let a = ncx2_sf(x, k, nc).unwrap();
        assert!(
            (a - e).abs() < tol::DIST_ATOL,
            "ncx2({x},{k},{nc}) = {a}, scipy {e}"
        );
    }
}

#[test]
fn table2_prediction_matches_numpy() {
    let p = predict(&inclined(), &TABLE2).unwrap();
    let cases = [
        ("se(b)", p.se_bias, 0.1669599166053484),
        ("se(Sf_avg)", p.se_sf_avg.unwrap(), 1.5628659769605011),
        ("se(Sf_amp)", p.se_sf_amp, 1.1828661600489996),
        ("log det", p.log_det, 11.816818271149353),
        ("A", p.a_value, 0.8407840766673637),
    ];
    for (what, a, e) in cases {
        assert!(rel(a, e) < tol::LINALG_RTOL, "{what}: {a} vs numpy {e}");
    }
    // se of the slope is the OLS formula sigma/sqrt(Sxx).
    let x: Vec<f64> = TABLE2.iter().map(|a| a.to_radians().cos()).collect();
    let m = x.iter().sum::<f64>() / 12.0;
    let sxx: f64 = x.iter().map(|v| (v - m).powi(2)).sum();
    let se_slope = (inclined().variance() / sxx).sqrt();
    assert!(rel(p.se_slope_avg.unwrap(), se_slope) < tol::LINALG_RTOL);
}

#[test]
fn curvature_power_matches_scipy() {
    let (lam, df) = curvature_noncentrality(&inclined(), &TABLE2, Line::Average, 2.0)
        .unwrap()
        .unwrap();
    assert!(
        rel(lam, 12.718882297191252) < tol::LINALG_RTOL,
        "lambda {lam}"
    );
    assert_eq!(df, 9.0);
    let pw = curvature_power(&inclined(), &TABLE2, Line::Average, 2.0, 0.05)
        .unwrap()
        .unwrap();
    assert!(
        (pw - 0.8863512398699526).abs() < tol::DIST_ATOL,
        "power {pw}"
    );
    // Zero curvature: power is the level.
    let p0 = curvature_power(&inclined(), &TABLE2, Line::Average, 0.0, 0.05)
        .unwrap()
        .unwrap();
    assert!((p0 - 0.05).abs() < tol::DIST_ATOL, "size {p0}");
}

#[test]
fn two_point_design_cannot_test_curvature() {
    // Only the extremes: x = ±1, the quadratic is aliased with the intercept.
    let ang = [0.0, 0.0, 180.0, 180.0, 90.0, 90.0];
    // cos: 1,1,-1,-1,0,0 -> 3 distinct values: testable.
    assert!(
        curvature_noncentrality(&inclined(), &ang, Line::Average, 1.0)
            .unwrap()
            .is_some()
    );
    // |sin|: 0,0,0,0,1,1 -> 2 distinct values: not testable.
    assert_eq!(
        curvature_noncentrality(&inclined(), &ang, Line::Amplitude, 1.0).unwrap(),
        None
    );
}

#[test]
fn orthogonal_optimum_is_two_equal_groups_at_the_extremes() {
    // ARL-MR-524 §5 / Kiefer–Wolfowitz: one straight line (amplitude vs |sin|
    // on [0, 1]) -> half the points at each end, for both criteria.
    let cfg = DesignConfig {
        geometry: SensorGeometry::Orthogonal,
        ..inclined()
    };
    let grid = angle_grid(1.0).unwrap();
    for n in [4usize, 10, 12, 20] {
        for crit in [Criterion::D, Criterion::A] {
            let d = optimal_design(&cfg, n, &grid, crit).unwrap();
            let ends = d
                .angles_deg
                .iter()
                .filter(|a| a.to_radians().sin().abs() < 1e-12)
                .count();
            let tops = d
                .angles_deg
                .iter()
                .filter(|a| (a.to_radians().sin().abs() - 1.0).abs() < 1e-12)
                .count();
            assert_eq!(
                (ends, tops),
                (n / 2, n / 2),
                "{crit:?} n={n}: {:?}",
                d.angles_deg
            );
        }
    }
}

#[test]
fn inclined_d_optimum_is_thirds_at_0_90_180() {
    // Approximate D-optimum: w(1 − w)² at weight w on 90°, maximal at w = 1/3,
    // the rest split equally between 0° and 180° (module docs).
    let grid = angle_grid(1.0).unwrap();
    let d = optimal_design(&inclined(), 12, &grid, Criterion::D).unwrap();
    let count = |f: &dyn Fn(f64) -> bool| d.angles_deg.iter().filter(|a| f(**a)).count();
    let c0 = count(&|a| (a.to_radians().cos() - 1.0).abs() < 1e-12);
    let c180 = count(&|a| (a.to_radians().cos() + 1.0).abs() < 1e-12);
    let c90 = count(&|a| a.to_radians().cos().abs() < 1e-12);
    assert_eq!((c0, c180, c90), (4, 4, 4), "{:?}", d.angles_deg);
}

/// All multisets of size n from m candidates, as index vectors.
fn multisets(m: usize, n: usize) -> Vec<Vec<usize>> {
    if n == 0 {
        return vec![vec![]];
    }
    let mut out = Vec::new();
    for rest in multisets(m, n - 1) {
        let start = rest.last().copied().unwrap_or(0);
        for i in start..m {
            let mut v = rest.clone();
            v.push(i);
            out.push(v);
        }
    }
    out
}

#[test]
fn exchange_reaches_the_exhaustive_optimum() {
    let grid = angle_grid(30.0).unwrap();
    for geometry in [
        SensorGeometry::Orthogonal,
        SensorGeometry::Inclined { mount_deg: 75.0 },
        SensorGeometry::Inclined { mount_deg: 40.0 },
    ] {
        let cfg = DesignConfig {
            geometry,
            ..inclined()
        };
        for n in [4usize, 5, 6] {
            for crit in [Criterion::D, Criterion::A] {
                let mut best = f64::INFINITY;
                for set in multisets(grid.len(), n) {
                    let ang: Vec<f64> = set.iter().map(|&i| grid[i]).collect();
                    if let Ok(p) = predict(&cfg, &ang) {
                        let l = match crit {
                            Criterion::D => -p.log_det,
                            Criterion::A => p.a_value,
                        };
                        best = best.min(l);
                    }
                }
                let d = optimal_design(&cfg, n, &grid, crit).unwrap();
                let got = match crit {
                    Criterion::D => -d.prediction.log_det,
                    Criterion::A => d.prediction.a_value,
                };
                assert!(
                    (got - best).abs() <= tol::CRIT_RTOL * best.abs().max(1.0),
                    "{geometry:?} {crit:?} n={n}: exchange {got}, exhaustive {best}"
                );
            }
        }
    }
}

#[test]
fn optimal_designs_beat_the_report() {
    let grid = angle_grid(1.0).unwrap();
    let p = predict(&inclined(), &TABLE2).unwrap();
    let d = optimal_design(&inclined(), 12, &grid, Criterion::D).unwrap();
    let a = optimal_design(&inclined(), 12, &grid, Criterion::A).unwrap();
    assert!(d.prediction.log_det > p.log_det);
    assert!(a.prediction.a_value < p.a_value);
    assert!(a.prediction.a_value <= d.prediction.a_value);
    assert!(d.prediction.log_det >= a.prediction.log_det);
    // The compromise keeps N records and can test curvature in both lines.
    let c = compromise_design(&inclined(), 12, 3, &grid).unwrap();
    assert_eq!(c.angles_deg.len(), 12);
    for line in [Line::Average, Line::Amplitude] {
        assert!(
            curvature_noncentrality(&inclined(), &c.angles_deg, line, 1.0)
                .unwrap()
                .is_some()
        );
    }
}

#[test]
fn ratio_power_is_level_at_the_null_and_grows_with_records() {
    let t1 = Truth {
        sf_axial: 82.0,
        ratio: 1.0,
    };
    let p0 = ratio_power(&inclined(), &TABLE2, &t1, 0.05).unwrap();
    assert!((p0 - 0.05).abs() < tol::DIST_ATOL);
    let t = Truth {
        sf_axial: 82.0,
        ratio: 0.97,
    };
    let p12 = ratio_power(&inclined(), &TABLE2, &t, 0.05).unwrap();
    let twice: Vec<f64> = TABLE2.iter().chain(TABLE2.iter()).copied().collect();
    let p24 = ratio_power(&inclined(), &twice, &t, 0.05).unwrap();
    assert!(p24 > p12 && p12 > 0.05);
}

#[test]
fn frequency_plan_meets_its_power_and_is_minimal() {
    let fcfg = FrequencyConfig {
        cutoff_hz: 16.0,
        angles_deg: TABLE2.to_vec(),
        sf_axial: 82.0,
        alpha: 0.05,
        power: 0.95,
        rate_counts: vec![2, 3, 4, 5],
        range: (0.3, 2.0),
        max_repeats: 20,
    };
    let plan = frequency_plan(&inclined(), &fcfg).unwrap().unwrap();
    assert!(plan.power >= 0.95);
    // One repeat fewer at the same rates falls short (when there is one fewer).
    if plan.repeats > 1 {
        let less = plan_power(&inclined(), &fcfg, &plan.rates_hz, plan.repeats - 1).unwrap();
        assert!(less.power < 0.95);
    }
    // The constancy test has its level when the ratio does not change:
    // an enormous cutoff makes R ≈ 1 at every rate.
    let flat = FrequencyConfig {
        cutoff_hz: 1e9,
        ..fcfg.clone()
    };
    let rates = [1.0, 2.0, 3.0];
    let p = plan_power(&inclined(), &flat, &rates, 1).unwrap();
    assert!((p.power - 0.05).abs() < 1e-6, "{}", p.power);
}

#[test]
fn mount_error_matching_cutoff_reproduces_the_ratio() {
    let fc = cutoff_matching_mount_error(75.0, -2.5, 10.0).unwrap();
    let r = (72.5f64).to_radians().tan() / (75.0f64).to_radians().tan();
    let g = 1.0 / (1.0 + (10.0 / fc).powi(2)).sqrt();
    assert!(rel(g, r) < tol::LINALG_RTOL);
    // A positive error at 75° raises the ratio: no roll-off matches it.
    assert_eq!(cutoff_matching_mount_error(75.0, 2.5, 10.0), None);
}

#[test]
fn bad_inputs_are_errors() {
    let mut cfg = inclined();
    cfg.field = f64::NAN;
    assert!(matches!(
        predict(&cfg, &TABLE2),
        Err(DesignError::InvalidInput(_))
    ));
    let same = [0.0, 0.0, 0.0, 0.0];
    assert!(matches!(
        predict(&inclined(), &same),
        Err(DesignError::Singular(_))
    ));
    assert!(predict(&inclined(), &[0.0, f64::INFINITY, 180.0]).is_err());
    let grid = angle_grid(1.0).unwrap();
    assert!(optimal_design(&inclined(), 2, &grid, Criterion::D).is_err());
    assert!(compromise_design(&inclined(), 5, 3, &grid).is_err());
    assert!(angle_grid(0.0).is_err());
    assert!(ncf_sf(1.0, 0.0, 3.0, 1.0).is_err());
    assert!(ncx2_sf(1.0, 2.0, -1.0).is_err());
}
