//! The calibration models against independent references.
//!
//! Reference values were computed once with Python 3.11, numpy 2.4, scipy 1.17.1
//! and statsmodels 0.15.0 on ARL-MR-524 Table 2 (average line without
//! observations 3 and 4, amplitude line with all twelve), |M| = 0.46, θ₂ = 75°:
//!
//! ```python
//! fa = sm.OLS(ya, sm.add_constant(np.cos(th[keep]))).fit()      # average line
//! fm = sm.OLS(ym, sm.add_constant(np.abs(np.sin(th)))).fit()    # amplitude line
//! # Eq 4 common Sf: stacked WLS, blocks weighted by 1/scale of their line
//! X = [[1, 0, M cos θ2 cos θm_i] ..., [0, 1, M sin θ2 |sin θm_j|] ...]
//! fc = sm.WLS(y, X, weights=w).fit();  fc.params, fc.bse, fc.conf_int(0.05)
//! # joint (b, Sf, θ2), amplitude through the origin: direct nonlinear least squares
//! res = lambda p: np.r_[(ya - (p[0] + p[1]*M*np.cos(p[2])*xa))/np.sqrt(fa.scale),
//!                       (ym - p[1]*M*np.sin(p[2])*xm)/np.sqrt(fm.scale)]
//! r = least_squares(res, [88, 75, np.radians(75)], xtol=1e-15, ftol=1e-15, gtol=1e-15)
//! cov = sum(r.fun**2)/(n-3) * inv(r.jac.T @ r.jac)
//! # ratio: delta method + Welch–Satterthwaite df, scipy.stats.t; Fieller: np.roots
//! ```
//!
//! The joint fit is computed in magsonde by an exact linear reparametrization
//! (p = Sf cos θ₂, q = Sf sin θ₂); scipy fits the nonlinear model directly, so
//! agreement checks both the claim that the two are the same minimum and the
//! delta-method covariance.

use magsonde_est::calib::{CalRecord, CalibrationConfig, SensorGeometry, calibrate};
use magsonde_est::ols::FitConfig;
use magsonde_est::outliers::OutlierPolicy;

/// Relative tolerance for values that both tools compute in closed form.
const REL_CLOSED: f64 = 1e-10;
/// Relative tolerance against scipy's iterative nonlinear least squares.
const REL_ITERATIVE: f64 = 1e-7;

fn close(got: f64, want: f64, rel: f64, what: &str) {
    let err = (got - want).abs() / want.abs().max(1e-300);
    assert!(
        err <= rel,
        "{what}: got {got}, want {want} (rel err {err:e} > {rel:e})"
    );
}

fn table2() -> Vec<CalRecord> {
    include_str!("../../../../scenarios/data/arl-mr-524-table-2.csv")
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            CalRecord {
                angle_deg: v[0],
                average: v[1],
                amplitude: v[2],
            }
        })
        .collect()
}

fn cfg() -> CalibrationConfig {
    CalibrationConfig {
        field: 0.46,
        geometry: SensorGeometry::Inclined { mount_deg: 75.0 },
        fit: FitConfig::default(),
        average_outliers: OutlierPolicy::Manual(vec![3, 4]),
        amplitude_outliers: OutlierPolicy::None,
    }
}

#[test]
fn common_scale_factor_matches_statsmodels_wls() {
    let c = calibrate(&table2(), &cfg()).unwrap().common_scale.unwrap();
    let cases = [
        (
            "bias",
            c.bias,
            88.7215540625225,
            0.250469900754265,
            (88.19731453533856, 89.24579358970644),
        ),
        (
            "amplitude intercept",
            c.amplitude_intercept,
            -0.6433582731205827,
            0.3851474640161421,
            (-1.4494811798007265, 0.16276463355956117),
        ),
        (
            "Sf",
            c.scale_factor,
            75.25728003483648,
            1.6350996992995315,
            (71.83497703284677, 78.6795830368262),
        ),
    ];
    for (what, e, value, se, (lo, hi)) in cases {
        close(e.value, value, REL_CLOSED, what);
        close(e.std_error, se, REL_CLOSED, what);
        close(e.ci_low, lo, REL_CLOSED, what);
        close(e.ci_high, hi, REL_CLOSED, what);
    }
}

#[test]
fn joint_mount_fit_matches_scipy_nonlinear_least_squares() {
    let j = calibrate(&table2(), &cfg()).unwrap().joint_mount.unwrap();
    close(j.bias.value, 88.77273463355766, REL_ITERATIVE, "b");
    close(j.scale_factor.value, 70.86247645711062, REL_ITERATIVE, "Sf");
    close(j.mount_deg.value, 72.57336561960136, REL_ITERATIVE, "θ2");
    close(j.bias.std_error, 0.12277529251384772, REL_ITERATIVE, "se b");
    close(
        j.scale_factor.std_error,
        0.7278136439923226,
        REL_ITERATIVE,
        "se Sf",
    );
    close(
        j.mount_deg.std_error,
        0.29818755382991674,
        REL_ITERATIVE,
        "se θ2",
    );
    // The whole covariance of (b, Sf, θ₂ in radians) from the same scipy fit, rerun
    // with the analytic Jacobian of the residuals (`jac=`; the default finite
    // differences are good to only ~1e-6 in the small correlation b–Sf). The
    // off-diagonal entries carry the signs of the delta method's Jacobian.
    let cov = [
        [
            0.015073772442441622,
            0.0008170848618676326,
            -3.673424858741129e-05,
        ],
        [
            0.0008170848618676306,
            0.5297126807335121,
            0.0019345545260952596,
        ],
        [
            -3.6734248587410894e-05,
            0.0019345545260952596,
            2.7085307449289134e-05,
        ],
    ];
    for (r, (got, want)) in j.cov.iter().zip(cov).enumerate() {
        for (c, (&g, w)) in got.iter().zip(want).enumerate() {
            close(g, w, REL_ITERATIVE, &format!("cov[{r}][{c}]"));
        }
    }
}

#[test]
fn ratio_test_matches_independent_computation() {
    let r = calibrate(&table2(), &cfg()).unwrap().ratio.unwrap();
    close(r.ratio.value, 0.847379540864333, REL_CLOSED, "R");
    close(r.ratio.std_error, 0.018301971536350575, REL_CLOSED, "se R");
    close(r.ratio.df, 17.990450836637617, REL_CLOSED, "df");
    close(r.ratio.ci_low, 0.8089270624931906, REL_CLOSED, "ci lo");
    close(r.ratio.ci_high, 0.8858320192354754, REL_CLOSED, "ci hi");
    close(r.t_stat, -8.339017402171068, REL_CLOSED, "t");
    close(r.p_value, 1.3556427617227271e-07, 1e-8, "p");
    let (lo, hi) = r.fieller.bounded().unwrap();
    close(lo, 0.8096969965629753, REL_CLOSED, "Fieller lo");
    close(hi, 0.8866545545540956, REL_CLOSED, "Fieller hi");
}

/// Records from Eq 5 in closed form, plus a small deterministic perturbation
/// so that the fits are not exact.
fn eq5_records(b: f64, sf1: f64, sf2: f64, th2_deg: f64, m: f64) -> Vec<CalRecord> {
    let t2 = th2_deg.to_radians();
    (0..16)
        .map(|i| {
            let a = -170.0 + 22.5 * f64::from(i);
            let e = 1e-9 * (f64::from(i) * 12.9898).sin();
            CalRecord {
                angle_deg: a,
                average: b + sf1 * m * t2.cos() * a.to_radians().cos() + e,
                amplitude: sf2 * m * t2.sin() * a.to_radians().sin().abs() - e,
            }
        })
        .collect()
}

#[test]
fn recovers_eq5_truth_and_the_ratio() {
    // (b, Sf1, Sf2, true θ2): the nominal θ2 is 75° in every case.
    let cases = [
        (88.77, 82.0, 82.0, 75.0),
        (88.77, 82.0, 69.5, 75.0),
        (74.22, -80.9, 65.8, 75.0),
        (10.0, 50.0, 50.0, 72.0),
    ];
    for (b, sf1, sf2, th2) in cases {
        let recs = eq5_records(b, sf1, sf2, th2, 0.46);
        let mut c = cfg();
        c.average_outliers = OutlierPolicy::None;
        let cal = calibrate(&recs, &c).unwrap();
        let t2 = th2.to_radians();
        let n2 = 75f64.to_radians();
        // What a calibration that assumes 75° sees.
        let sf_avg = sf1 * t2.cos() / n2.cos();
        let sf_amp = sf2 * t2.sin() / n2.sin();
        let tol = 1e-6;
        close(cal.bias.value, b, tol, "bias");
        close(cal.sf_average.unwrap().value, sf_avg, tol, "Sf_avg");
        close(cal.sf_amplitude.value, sf_amp, tol, "Sf_amp");
        close(
            cal.ratio.unwrap().ratio.value,
            sf_amp / sf_avg.abs(),
            tol,
            "ratio",
        );
        if sf1 == sf2 {
            // One scale factor: the joint fit finds it and the true mount angle.
            let j = cal.joint_mount.unwrap();
            close(j.scale_factor.value, sf1.abs(), tol, "joint Sf");
            let want = if sf1 > 0.0 { th2 } else { 180.0 - th2 };
            close(j.mount_deg.value, want, tol, "joint θ2");
        }
    }
}
