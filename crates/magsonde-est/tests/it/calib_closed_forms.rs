//! The calibration's derived estimates against closed forms computed here,
//! independently of the library's QR/SVD least squares:
//!
//! - the scale factors' standard errors and intervals are the line slopes'
//!   (textbook simple-regression formulas, Student quantiles from
//!   `scipy.stats.t.ppf`) divided by `|M| cos θ₂` or `|M| sin θ₂`, and a
//!   negative divisor (θ₂ > 90°) mirrors the interval;
//! - under a robust policy the joint fits weight each line by the inverse of
//!   its squared robust scale (normal equations solved here);
//! - noise-free records under [`ExactFit::ZeroVariance`] give the exact
//!   parameters of Eq 5 with zero standard errors, and under
//!   [`ExactFit::Error`] a perfect-fit error.

use magsonde_est::calib::{
    CalRecord, CalibError, Calibration, CalibrationConfig, Estimate, SensorGeometry, calibrate,
};
use magsonde_est::ols::{ExactFit, FitConfig, OlsError};
use magsonde_est::outliers::{DEFAULT_HUBER_C, OutlierError, OutlierPolicy};

use crate::common::data::{TABLE1, TABLE2, records};
use crate::common::tol::{PROP_RTOL, REF_RTOL, assert_scalar};

/// `scipy.stats.t.ppf(0.975, ν)` for ν = 8, 9, 10 (scipy 1.17.1).
const T975_8: f64 = 2.306004135204166;
const T975_9: f64 = 2.262157162798205;
const T975_10: f64 = 2.228138851986274;

const M: f64 = 0.46;

fn table2() -> Vec<CalRecord> {
    records(&TABLE2)
}

fn config(mount_deg: f64, average_outliers: OutlierPolicy) -> CalibrationConfig {
    CalibrationConfig {
        field: M,
        geometry: SensorGeometry::Inclined { mount_deg },
        fit: FitConfig::default(),
        average_outliers,
        amplitude_outliers: OutlierPolicy::None,
    }
}

/// A simple linear regression: `(intercept, se(intercept), slope, se(slope), df)`.
type Line = (f64, f64, f64, f64, f64);

/// Simple linear regression by the textbook formulas.
fn line(x: &[f64], y: &[f64]) -> Line {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ssr: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (b - intercept - slope * a).powi(2))
        .sum();
    let s2 = ssr / (n - 2.0);
    let se_slope = (s2 / sxx).sqrt();
    let se_int = (s2 * (1.0 / n + mx * mx / sxx)).sqrt();
    (intercept, se_int, slope, se_slope, n - 2.0)
}

/// An estimate's value, standard error and interval against `value ± t·se`.
#[track_caller]
fn assert_estimate(what: &str, e: &Estimate, value: f64, se: f64, t: f64, df: f64) {
    assert_scalar(&format!("{what} value"), e.value, value, REF_RTOL);
    assert_scalar(&format!("{what} se"), e.std_error, se, REF_RTOL);
    assert_scalar(
        &format!("{what} ci low"),
        e.ci_low,
        value - t * se,
        REF_RTOL,
    );
    assert_scalar(
        &format!("{what} ci high"),
        e.ci_high,
        value + t * se,
        REF_RTOL,
    );
    assert_eq!(e.df, df, "{what} df");
}

/// The ARL-MR-524 data set 2 lines: average without observations 3 and 4
/// (x = cos θm), amplitude with all twelve (x = |sin θm|).
fn ds2_lines() -> (Line, Line) {
    let rad = |r: &[f64; 3]| r[0].to_radians();
    let (xa, ya): (Vec<f64>, Vec<f64>) = TABLE2
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != 2 && *i != 3)
        .map(|(_, r)| (rad(r).cos(), r[1]))
        .unzip();
    let (xm, ym): (Vec<f64>, Vec<f64>) = TABLE2.iter().map(|r| (rad(r).sin().abs(), r[2])).unzip();
    (line(&xa, &ya), line(&xm, &ym))
}

#[test]
fn scale_factor_intervals_are_the_slope_intervals_over_the_field_component() {
    let ((b, se_b, s_avg, se_avg, df_avg), (_, _, s_amp, se_amp, df_amp)) = ds2_lines();
    assert_eq!((df_avg, df_amp), (8.0, 10.0));
    let th2 = 75f64.to_radians();
    let cal = calibrate(&table2(), &config(75.0, OutlierPolicy::Manual(vec![3, 4]))).unwrap();
    // The bias is the average line's intercept with its own t interval.
    assert_estimate("bias", &cal.bias, b, se_b, T975_8, 8.0);
    let (ka, km) = (1.0 / (M * th2.cos()), 1.0 / (M * th2.sin()));
    assert_estimate(
        "Sf_avg",
        &cal.sf_average.unwrap(),
        s_avg * ka,
        se_avg * ka,
        T975_8,
        8.0,
    );
    assert_estimate(
        "Sf_amp",
        &cal.sf_amplitude,
        s_amp * km,
        se_amp * km,
        T975_10,
        10.0,
    );
    // The report's printed values (82.00 and 69.48, §4) for the record.
    assert_eq!(format!("{:.2}", s_avg * ka), "82.00");
    assert_eq!(format!("{:.2}", s_amp * km), "69.48");
}

#[test]
fn orthogonal_bias_is_the_mean_with_its_t_interval_and_sf_the_slope_over_the_field() {
    // Data set 1: the mean of the ten averages is 83.5, s/√n = 0.129099… (numpy,
    // ddof = 1), on n − 1 = 9 degrees of freedom; Sf = s_amp/|M| with the slope's interval.
    let recs = records(&TABLE1);
    let mut c = config(75.0, OutlierPolicy::None);
    c.geometry = SensorGeometry::Orthogonal;
    let cal = calibrate(&recs, &c).unwrap();
    let n = TABLE1.len() as f64;
    let mean = TABLE1.iter().map(|r| r[1]).sum::<f64>() / n;
    let s = (TABLE1.iter().map(|r| (r[1] - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert_estimate("bias", &cal.bias, 83.5, s / n.sqrt(), T975_9, 9.0);
    assert_scalar("se", cal.bias.std_error, 0.12909944487358055, REF_RTOL);
    let (xm, ym): (Vec<f64>, Vec<f64>) = TABLE1
        .iter()
        .map(|r| (r[0].to_radians().sin().abs(), r[2]))
        .unzip();
    let (_, _, slope, se, df) = line(&xm, &ym);
    assert_estimate("Sf", &cal.sf_amplitude, slope / M, se / M, T975_8, df);
    assert!(cal.sf_average.is_none() && cal.ratio.is_none() && cal.joint_mount.is_none());
}

#[test]
fn a_mount_angle_past_90_degrees_mirrors_the_axial_scale_factor_and_its_interval() {
    // cos 105° = −cos 75° and sin 105° = sin 75°: Sf_avg changes sign, its
    // interval is mirrored (the divisor is negative, so the slope's upper end
    // becomes the lower one), its standard error stays; Sf_amp is unchanged.
    let ((_, _, s_avg, se_avg, _), _) = ds2_lines();
    let th2 = 105f64.to_radians();
    let k = 1.0 / (M * th2.cos());
    assert!(k < 0.0);
    let policy = OutlierPolicy::Manual(vec![3, 4]);
    let c105 = calibrate(&table2(), &config(105.0, policy.clone())).unwrap();
    let c75 = calibrate(&table2(), &config(75.0, policy)).unwrap();
    let sf = c105.sf_average.unwrap();
    assert_scalar("Sf_avg", sf.value, s_avg * k, REF_RTOL);
    assert_scalar("Sf_avg se", sf.std_error, se_avg * -k, REF_RTOL);
    assert_scalar(
        "Sf_avg ci low",
        sf.ci_low,
        (s_avg + T975_8 * se_avg) * k,
        REF_RTOL,
    );
    assert_scalar(
        "Sf_avg ci high",
        sf.ci_high,
        (s_avg - T975_8 * se_avg) * k,
        REF_RTOL,
    );
    assert!(sf.ci_low < sf.value && sf.value < sf.ci_high, "{sf:?}");
    let sf75 = c75.sf_average.unwrap();
    assert_scalar("mirror low", sf.ci_low, -sf75.ci_high, REF_RTOL);
    assert_scalar("mirror high", sf.ci_high, -sf75.ci_low, REF_RTOL);
    assert_scalar(
        "Sf_amp",
        c105.sf_amplitude.value,
        c75.sf_amplitude.value,
        REF_RTOL,
    );
    // The ratio is Sf_amp/|Sf_avg| in every quadrant: the same at 105° as at
    // 75° (|Sf_avg| and Sf_amp are), and positive.
    let (r105, r75) = (c105.ratio.unwrap(), c75.ratio.unwrap());
    assert_scalar(
        "R = Sf_amp/|Sf_avg|",
        r105.ratio.value,
        c105.sf_amplitude.value / sf.value.abs(),
        REF_RTOL,
    );
    assert_scalar(
        "R at 105° vs 75°",
        r105.ratio.value,
        r75.ratio.value,
        REF_RTOL,
    );
    assert_scalar(
        "se(R) at 105° vs 75°",
        r105.ratio.std_error,
        r75.ratio.std_error,
        REF_RTOL,
    );
    assert!(r105.ratio.value > 0.0, "{:?}", r105.ratio);
}

/// Solves the weighted normal equations `(XᵀWX) β = XᵀWy` by Gaussian
/// elimination: `(β, diag((XᵀWX)⁻¹) · s²_w)` with `s²_w = Σ w r² / (n − p)`.
fn wls_normal_equations(rows: &[([f64; 3], f64, f64)]) -> ([f64; 3], [f64; 3]) {
    let mut a = [[0.0; 4]; 3];
    for (x, y, w) in rows {
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += w * x[i] * x[j];
            }
            a[i][3] += w * x[i] * y;
        }
    }
    // The inverse, column by column, from the same elimination.
    let solve = |rhs: [f64; 3]| -> [f64; 3] {
        let mut m = a;
        for (i, r) in rhs.iter().enumerate() {
            m[i][3] = *r;
        }
        for c in 0..3 {
            let p = (c..3)
                .max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))
                .unwrap();
            m.swap(c, p);
            for r in 0..3 {
                if r != c {
                    let f = m[r][c] / m[c][c];
                    let pivot = m[c];
                    for (v, p) in m[r].iter_mut().zip(pivot).skip(c) {
                        *v -= f * p;
                    }
                }
            }
        }
        [m[0][3] / m[0][0], m[1][3] / m[1][1], m[2][3] / m[2][2]]
    };
    let beta = solve([a[0][3], a[1][3], a[2][3]]);
    let n = rows.len() as f64;
    let s2: f64 = rows
        .iter()
        .map(|(x, y, w)| w * (y - x.iter().zip(&beta).map(|(a, b)| a * b).sum::<f64>()).powi(2))
        .sum::<f64>()
        / (n - 3.0);
    let var = [0, 1, 2].map(|j| {
        let mut e = [0.0; 3];
        e[j] = 1.0;
        solve(e)[j] * s2
    });
    (beta, var)
}

#[test]
fn robust_lines_weight_the_joint_fits_by_their_squared_robust_scale() {
    // Huber on both lines of data set 2: every observation keeps a positive
    // weight, and each line's residual variance is the square of its robust
    // scale σ̂ (a standard deviation, as statsmodels RLM's `scale`).
    let huber = OutlierPolicy::Huber { c: DEFAULT_HUBER_C };
    let mut c = config(75.0, huber.clone());
    c.amplitude_outliers = huber;
    let cal = calibrate(&table2(), &c).unwrap();
    let avg = cal.average_line.as_ref().unwrap();
    let amp = &cal.amplitude_line;
    let sigma = |l: &magsonde_est::calib::CalLine| l.outcome.after.robust().unwrap().scale;
    let (sa, sm) = (sigma(avg), sigma(amp));
    assert_scalar("avg variance", avg.scale, sa * sa, REF_RTOL);
    assert_scalar("amp variance", amp.scale, sm * sm, REF_RTOL);
    assert_eq!((avg.kept.len(), amp.kept.len()), (12, 12));
    // The two scales differ by a factor of about 2, so equal or σ̂-proportional
    // weights would give a visibly different joint fit.
    assert!(sa / sm > 1.5 || sm / sa > 1.5, "σ̂ {sa} and {sm}");

    let th2 = 75f64.to_radians();
    let rows = |avg_row: &dyn Fn(f64) -> [f64; 3], amp_row: &dyn Fn(f64) -> [f64; 3]| {
        let mut rows = Vec::new();
        for r in TABLE2 {
            rows.push((avg_row(r[0].to_radians().cos()), r[1], 1.0 / (sa * sa)));
        }
        for r in TABLE2 {
            rows.push((
                amp_row(r[0].to_radians().sin().abs()),
                r[2],
                1.0 / (sm * sm),
            ));
        }
        rows
    };
    // Eq 4, one common Sf: (b, c, Sf).
    let (ca, cm) = (M * th2.cos(), M * th2.sin());
    let (beta, var) = wls_normal_equations(&rows(&|x| [1.0, 0.0, ca * x], &|x| [0.0, 1.0, cm * x]));
    let cs = cal.common_scale.as_ref().unwrap();
    for (what, e, j) in [
        ("common bias", &cs.bias, 0),
        ("amplitude intercept", &cs.amplitude_intercept, 1),
        ("common Sf", &cs.scale_factor, 2),
    ] {
        assert_scalar(what, e.value, beta[j], PROP_RTOL);
        assert_scalar(what, e.std_error, var[j].sqrt(), PROP_RTOL);
    }
    // The joint (b, p, q) fit: Sf = √(p² + q²), θ₂ = atan2(q, p).
    let (beta, _) = wls_normal_equations(&rows(&|x| [1.0, M * x, 0.0], &|x| [0.0, 0.0, M * x]));
    let j = cal.joint_mount.as_ref().unwrap();
    assert_scalar("joint bias", j.bias.value, beta[0], PROP_RTOL);
    assert_scalar(
        "joint Sf",
        j.scale_factor.value,
        beta[1].hypot(beta[2]),
        PROP_RTOL,
    );
    assert_scalar(
        "joint θ2",
        j.mount_deg.value,
        beta[2].atan2(beta[1]).to_degrees(),
        PROP_RTOL,
    );
}

#[test]
fn zero_variance_changes_nothing_for_noisy_data() {
    // ExactFit::ZeroVariance only decides what an exact fit returns: on data set 2
    // every estimate, the joint fits included, is bit for bit the default's.
    let policy = OutlierPolicy::Manual(vec![3, 4]);
    let default = calibrate(&table2(), &config(75.0, policy.clone())).unwrap();
    let mut c = config(75.0, policy);
    c.fit.exact_fit = ExactFit::ZeroVariance;
    let zv = calibrate(&table2(), &c).unwrap();
    assert!(zv.common_scale.is_some() && zv.joint_mount.is_some());
    assert_eq!(zv.common_scale, default.common_scale);
    assert_eq!(zv.joint_mount, default.joint_mount);
    assert_eq!(zv.ratio, default.ratio);
    assert_eq!(
        (zv.bias, zv.sf_average, zv.sf_amplitude),
        (default.bias, default.sf_average, default.sf_amplitude)
    );
}

/// Noise-free Eq 5 records: `average = b + Sf₁|M| cos θ₂ cos θm`,
/// `amplitude = Sf₂|M| sin θ₂ |sin θm|`, at twelve angles.
fn exact_eq5(b: f64, sf1: f64, sf2: f64, th2_deg: f64) -> Vec<CalRecord> {
    let t2 = th2_deg.to_radians();
    (0..12)
        .map(|i| {
            let a = -165.0 + 30.0 * f64::from(i) + 3.0 * f64::from(i % 3);
            let t = f64::to_radians(a);
            CalRecord {
                angle_deg: a,
                average: b + sf1 * M * t2.cos() * t.cos(),
                amplitude: sf2 * M * t2.sin() * t.sin().abs(),
            }
        })
        .collect()
}

fn zero_variance(mount_deg: f64) -> CalibrationConfig {
    let mut c = config(mount_deg, OutlierPolicy::None);
    c.fit.exact_fit = ExactFit::ZeroVariance;
    c
}

/// An exact estimate: the value, zero standard error, the interval [v, v].
#[track_caller]
fn assert_exact(what: &str, e: &Estimate, value: f64) {
    assert_scalar(what, e.value, value, PROP_RTOL);
    assert_eq!(
        (e.std_error, e.ci_low, e.ci_high),
        (0.0, e.value, e.value),
        "{what}: {e:?}"
    );
}

fn exact_cal(sf1: f64, sf2: f64) -> Calibration {
    calibrate(&exact_eq5(88.77, sf1, sf2, 75.0), &zero_variance(75.0)).unwrap()
}

#[test]
fn exact_records_with_one_scale_factor_give_exact_eq4_and_joint_fits() {
    let cal = exact_cal(82.0, 82.0);
    assert_exact("bias", &cal.bias, 88.77);
    assert_exact("Sf_avg", cal.sf_average.as_ref().unwrap(), 82.0);
    assert_exact("Sf_amp", &cal.sf_amplitude, 82.0);
    let r = cal.ratio.unwrap();
    assert_exact("R", &r.ratio, 1.0);
    // se(R) = 0: the statistic is set to 0 and the p-value to 1, and with no
    // variance to weight the Welch–Satterthwaite df is min(ν_amp, ν_avg) = 10.
    assert_eq!((r.t_stat, r.p_value), (0.0, 1.0));
    assert_eq!(r.ratio.df, 10.0);
    // Two exact lines that the common model also fits exactly: equal weights.
    let cs = cal.common_scale.as_ref().unwrap();
    assert!(cs.fit.exact);
    assert_scalar("common Sf", cs.scale_factor.value, 82.0, PROP_RTOL);
    assert_scalar("common bias", cs.bias.value, 88.77, PROP_RTOL);
    assert!(cs.amplitude_intercept.value.abs() < 1e-9, "{cs:?}");
    let j = cal.joint_mount.as_ref().unwrap();
    assert_exact("joint Sf", &j.scale_factor, 82.0);
    assert_exact("joint θ2", &j.mount_deg, 75.0);
}

#[test]
fn exact_records_with_two_scale_factors_leave_out_only_the_common_fit() {
    // Sf₁ ≠ Sf₂: each line is exact, the common-Sf model is not, so its weights are
    // undefined and it is left out; the joint (b, p, q) model is exact, with
    // p = Sf₁ cos θ₂, q = Sf₂ sin θ₂.
    let (sf1, sf2) = (82.0, 69.5);
    let cal = exact_cal(sf1, sf2);
    assert!(cal.common_scale.is_none(), "{:?}", cal.common_scale);
    assert_exact("R", &cal.ratio.unwrap().ratio, sf2 / sf1);
    let t2 = 75f64.to_radians();
    let (p, q) = (sf1 * t2.cos(), sf2 * t2.sin());
    let j = cal.joint_mount.as_ref().unwrap();
    assert_exact("joint Sf", &j.scale_factor, p.hypot(q));
    assert_exact("joint θ2", &j.mount_deg, q.atan2(p).to_degrees());
}

#[test]
fn one_exact_line_next_to_a_noisy_one_leaves_out_both_joint_fits() {
    // Under ZeroVariance an exact amplitude line has no residual variance to
    // weight it by: both joint fits are left out, the per-line results stay.
    let mut recs = exact_eq5(88.77, 82.0, 82.0, 75.0);
    for (i, r) in recs.iter_mut().enumerate() {
        r.average += if i % 2 == 0 { 0.25 } else { -0.25 };
    }
    let cal = calibrate(&recs, &zero_variance(75.0)).unwrap();
    assert!(cal.common_scale.is_none() && cal.joint_mount.is_none());
    assert_exact("Sf_amp", &cal.sf_amplitude, 82.0);
    assert!(cal.sf_average.unwrap().std_error > 0.0);
    assert!(cal.ratio.unwrap().ratio.std_error > 0.0);
    // Under the default ExactFit::Error the exact line is an error.
    let mut c = zero_variance(75.0);
    c.fit.exact_fit = ExactFit::Error;
    match calibrate(&recs, &c) {
        Err(CalibError::Outliers {
            line: "amplitude",
            error:
                OutlierError::Fit {
                    source: OlsError::PerfectFit,
                    ..
                },
        }) => {}
        other => panic!("{other:?}"),
    }
}
