//! Reproduces every line of best fit and every scale factor printed in §4 of
//! ARL-MR-524, with the report's own choices of removed observations, at the
//! printed precision: one test per printed number.
//!
//! Where a printed number does not follow from the report's own data and
//! formula, the test asserts the correct value and says what the report
//! printed; docs/estimation.md ("Reproducing ARL-MR-524") explains each case:
//! - DS1 without obs 3: Sf printed 25.96 (from the rounded slope 11.94/0.46);
//!   the data give 11.9359/0.46 = 25.95.
//! - DS1 without obs 3 and 5: the line is printed "y = 11.33 + 0.08x", with the
//!   coefficients swapped; the fit is y = 11.33x + 0.08.
//! - DS2 average: Sf printed 81.98 (from the rounded slope 9.76); the data give
//!   9.7622/(0.46 cos 75°) = 82.00.
//! - DS3: Sf printed 22.39 = 9.9476/(0.46 sin 75°), dividing by the sine of the
//!   *other* sensor's mount angle; Eq 3 for this orthogonal sensor gives
//!   9.9476/0.46 = 21.63.
//! - DS4 average: Sf printed −80.89 (from the rounded slope −9.63); the data
//!   give −9.6282/(0.46 cos 75°) = −80.87.

use magsonde_est::calib::{CalRecord, Calibration, CalibrationConfig, SensorGeometry, calibrate};
use magsonde_est::ols::FitConfig;
use magsonde_est::outliers::OutlierPolicy;

fn table(n: u32) -> Vec<CalRecord> {
    let text = match n {
        1 => include_str!("../../../../scenarios/data/arl-mr-524-table-1.csv"),
        2 => include_str!("../../../../scenarios/data/arl-mr-524-table-2.csv"),
        3 => include_str!("../../../../scenarios/data/arl-mr-524-table-3.csv"),
        4 => include_str!("../../../../scenarios/data/arl-mr-524-table-4.csv"),
        _ => unreachable!(),
    };
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("angle_deg,average,amplitude"));
    lines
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

fn manual(obs: &[usize]) -> OutlierPolicy {
    if obs.is_empty() {
        OutlierPolicy::None
    } else {
        OutlierPolicy::Manual(obs.to_vec())
    }
}

fn run(n: u32, geometry: SensorGeometry, avg_out: &[usize], amp_out: &[usize]) -> Calibration {
    let cfg = CalibrationConfig {
        field: 0.46,
        geometry,
        fit: FitConfig::default(),
        average_outliers: manual(avg_out),
        amplitude_outliers: manual(amp_out),
    };
    calibrate(&table(n), &cfg).unwrap()
}

const ORTH: SensorGeometry = SensorGeometry::Orthogonal;
const INCL: SensorGeometry = SensorGeometry::Inclined { mount_deg: 75.0 };

/// The number as the report prints it: `decimals` digits after the point.
fn printed(x: f64, decimals: usize) -> String {
    format!("{x:.decimals$}")
}

// ---- Data set 1 (orthogonal sensor, Table 1) ----

#[test]
fn ds1_bias_is_83_5() {
    assert_eq!(printed(run(1, ORTH, &[], &[]).bias.value, 1), "83.5");
}

#[test]
fn ds1_line_slope_11_83() {
    assert_eq!(
        printed(run(1, ORTH, &[], &[]).amplitude_line.slope.value, 2),
        "11.83"
    );
}

#[test]
fn ds1_line_intercept_0_14() {
    let c = run(1, ORTH, &[], &[]);
    assert_eq!(printed(c.amplitude_line.intercept.value, 2), "0.14");
}

#[test]
fn ds1_scale_factor_25_72() {
    assert_eq!(
        printed(run(1, ORTH, &[], &[]).sf_amplitude.value, 2),
        "25.72"
    );
}

#[test]
fn ds1_without_3_slope_11_94() {
    let c = run(1, ORTH, &[], &[3]);
    assert_eq!(printed(c.amplitude_line.slope.value, 2), "11.94");
}

#[test]
fn ds1_without_3_intercept_minus_0_01() {
    let c = run(1, ORTH, &[], &[3]);
    assert_eq!(printed(c.amplitude_line.intercept.value, 2), "-0.01");
}

#[test]
fn ds1_without_3_scale_factor_25_95_printed_25_96() {
    // Printed 25.96 = 11.94/0.46 from the rounded slope; 11.9359/0.46 = 25.948.
    let c = run(1, ORTH, &[], &[3]);
    assert_eq!(printed(c.sf_amplitude.value, 2), "25.95");
}

#[test]
fn ds1_without_3_and_5_slope_11_33() {
    // Printed "y = 11.33 + 0.08x" with the coefficients swapped.
    let c = run(1, ORTH, &[], &[3, 5]);
    assert_eq!(printed(c.amplitude_line.slope.value, 2), "11.33");
}

#[test]
fn ds1_without_3_and_5_intercept_0_08() {
    let c = run(1, ORTH, &[], &[3, 5]);
    assert_eq!(printed(c.amplitude_line.intercept.value, 2), "0.08");
}

#[test]
fn ds1_without_3_and_5_scale_factor_24_63() {
    let c = run(1, ORTH, &[], &[3, 5]);
    assert_eq!(printed(c.sf_amplitude.value, 2), "24.63");
}

// ---- Data set 2 (inclined sensor at 75°, Table 2) ----

#[test]
fn ds2_average_slope_9_76() {
    let c = run(2, INCL, &[3, 4], &[]);
    assert_eq!(printed(c.average_line.unwrap().slope.value, 2), "9.76");
}

#[test]
fn ds2_average_intercept_and_bias_88_77() {
    let c = run(2, INCL, &[3, 4], &[]);
    assert_eq!(printed(c.average_line.unwrap().intercept.value, 2), "88.77");
    assert_eq!(printed(c.bias.value, 2), "88.77");
}

#[test]
fn ds2_average_scale_factor_82_00_printed_81_98() {
    // Printed 81.98 = 9.76/(0.46 cos 75°) from the rounded slope.
    let c = run(2, INCL, &[3, 4], &[]);
    assert_eq!(printed(c.sf_average.unwrap().value, 2), "82.00");
}

#[test]
fn ds2_amplitude_slope_30_87() {
    let c = run(2, INCL, &[3, 4], &[]);
    assert_eq!(printed(c.amplitude_line.slope.value, 2), "30.87");
}

#[test]
fn ds2_amplitude_intercept_0_14() {
    let c = run(2, INCL, &[3, 4], &[]);
    assert_eq!(printed(c.amplitude_line.intercept.value, 2), "0.14");
}

#[test]
fn ds2_amplitude_scale_factor_69_48() {
    let c = run(2, INCL, &[3, 4], &[]);
    assert_eq!(printed(c.sf_amplitude.value, 2), "69.48");
}

// ---- Data set 3 (orthogonal sensor, Table 3) ----

#[test]
fn ds3_bias_124_67() {
    assert_eq!(printed(run(3, ORTH, &[], &[]).bias.value, 2), "124.67");
}

#[test]
fn ds3_slope_9_95() {
    assert_eq!(
        printed(run(3, ORTH, &[], &[]).amplitude_line.slope.value, 2),
        "9.95"
    );
}

#[test]
fn ds3_intercept_0_19() {
    let c = run(3, ORTH, &[], &[]);
    assert_eq!(printed(c.amplitude_line.intercept.value, 2), "0.19");
}

#[test]
fn ds3_scale_factor_21_63_printed_22_39() {
    // Printed 22.39 = 9.9476/(0.46 sin 75°); Eq 3 (orthogonal sensor) divides by |M| only.
    let c = run(3, ORTH, &[], &[]);
    assert_eq!(printed(c.sf_amplitude.value, 2), "21.63");
    let as_printed = c.amplitude_line.slope.value / (0.46 * 75f64.to_radians().sin());
    assert_eq!(printed(as_printed, 2), "22.39");
}

// ---- Data set 4 (inclined sensor at 75°, Table 4) ----

#[test]
fn ds4_average_slope_minus_9_63() {
    let c = run(4, INCL, &[1, 3], &[]);
    assert_eq!(printed(c.average_line.unwrap().slope.value, 2), "-9.63");
}

#[test]
fn ds4_average_intercept_and_bias_74_22() {
    let c = run(4, INCL, &[1, 3], &[]);
    assert_eq!(printed(c.average_line.unwrap().intercept.value, 2), "74.22");
    assert_eq!(printed(c.bias.value, 2), "74.22");
}

#[test]
fn ds4_average_scale_factor_minus_80_87_printed_minus_80_89() {
    // Printed −80.89 = −9.63/(0.46 cos 75°) from the rounded slope.
    let c = run(4, INCL, &[1, 3], &[]);
    assert_eq!(printed(c.sf_average.unwrap().value, 2), "-80.87");
}

#[test]
fn ds4_amplitude_slope_29_25() {
    let c = run(4, INCL, &[1, 3], &[]);
    assert_eq!(printed(c.amplitude_line.slope.value, 2), "29.25");
}

#[test]
fn ds4_amplitude_intercept_0_06() {
    let c = run(4, INCL, &[1, 3], &[]);
    assert_eq!(printed(c.amplitude_line.intercept.value, 2), "0.06");
}

#[test]
fn ds4_amplitude_scale_factor_65_83() {
    let c = run(4, INCL, &[1, 3], &[]);
    assert_eq!(printed(c.sf_amplitude.value, 2), "65.83");
}

// ---- What the principled procedures conclude on the same tables ----

#[test]
fn bonferroni_on_ds2_average_removes_the_reports_observations_3_and_4() {
    let cfg = CalibrationConfig {
        field: 0.46,
        geometry: INCL,
        fit: FitConfig::default(),
        average_outliers: OutlierPolicy::Bonferroni { alpha: 0.05 },
        amplitude_outliers: OutlierPolicy::Bonferroni { alpha: 0.05 },
    };
    let c = calibrate(&table(2), &cfg).unwrap();
    let avg = c.average_line.unwrap();
    let mut removed: Vec<usize> = avg.outcome.removed.iter().map(|r| r.obs).collect();
    removed.sort_unstable();
    assert_eq!(removed, vec![3, 4]);
    assert!(c.amplitude_line.outcome.removed.is_empty());
}

#[test]
fn ds2_and_ds4_ratio_differs_from_one_significantly() {
    for (n, avg_out) in [(2, vec![3, 4]), (4, vec![1, 3])] {
        let c = run(n, INCL, &avg_out, &[]);
        let r = c.ratio.unwrap();
        // DS2: 69.48/82.00 = 0.847; DS4: 65.83/|−80.87| = 0.814 (the amplitude has no
        // sign; DS4's sensor has reversed polarity).
        let want = if n == 2 { "0.847" } else { "0.814" };
        assert_eq!(printed(r.ratio.value, 3), want, "data set {n}");
        assert!(r.p_value < 1e-3, "data set {n}: p = {}", r.p_value);
        assert!(r.ratio.ci_high < 1.0, "data set {n}: {:?}", r.ratio);
    }
}
