//! `Calibration::robust_unconverged` names exactly the lines whose robust
//! IRLS stopped at its iteration limit under `OnMaxIter::ReturnUnconverged`.

use magsonde_est::calib::{CalibrationConfig, SensorGeometry, calibrate_with};
use magsonde_est::ols::FitConfig;
use magsonde_est::outliers::{
    DEFAULT_HUBER_C, OnMaxIter, OutlierPolicy, RobustConfig, RobustOptions,
};

use crate::common::data::{TABLE1, TABLE2, records};

const HUBER: OutlierPolicy = OutlierPolicy::Huber { c: DEFAULT_HUBER_C };

fn lines(
    table: &[[f64; 3]],
    geometry: SensorGeometry,
    average: OutlierPolicy,
    amplitude: OutlierPolicy,
    maxiter: usize,
) -> Vec<&'static str> {
    let cfg = CalibrationConfig {
        field: 0.46,
        geometry,
        fit: FitConfig::default(),
        average_outliers: average,
        amplitude_outliers: amplitude,
    };
    let robust = RobustOptions {
        config: RobustConfig {
            maxiter,
            ..RobustConfig::default()
        },
        on_max_iter: OnMaxIter::ReturnUnconverged,
    };
    calibrate_with(&records(table), &cfg, &robust)
        .unwrap()
        .robust_unconverged()
}

#[test]
fn the_unconverged_lines_are_named_and_only_those() {
    use OutlierPolicy::None as Keep;
    let incl = SensorGeometry::Inclined { mount_deg: 75.0 };
    let orth = SensorGeometry::Orthogonal;
    // Two iterations (the OLS start and one reweighting) do not reach the
    // deviance tolerance 1e-8 on the report's data; fifty do.
    assert_eq!(lines(&TABLE2, incl, HUBER, Keep, 2), ["average"]);
    assert_eq!(lines(&TABLE2, incl, Keep, HUBER, 2), ["amplitude"]);
    assert_eq!(
        lines(&TABLE2, incl, HUBER, HUBER, 2),
        ["average", "amplitude"]
    );
    // Data set 1 with the first average raised from 83 to 90, an outlier that the
    // Huber location estimate of the bias downweights over several iterations.
    let mut ds1 = TABLE1;
    ds1[0][1] = 90.0;
    assert_eq!(lines(&ds1, orth, HUBER, Keep, 2), ["bias"]);
    assert_eq!(lines(&ds1, orth, HUBER, HUBER, 2), ["amplitude", "bias"]);
    assert!(lines(&ds1, orth, HUBER, HUBER, 50).is_empty());
    assert!(lines(&TABLE2, incl, HUBER, HUBER, 50).is_empty());
    assert!(lines(&TABLE1, orth, HUBER, HUBER, 50).is_empty());
    assert!(lines(&TABLE2, incl, Keep, Keep, 2).is_empty());
}
