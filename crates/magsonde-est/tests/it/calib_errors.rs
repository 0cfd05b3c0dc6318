//! `calibrate` refuses invalid records and configurations as
//! [`CalibError::InvalidInput`] naming the value, before any fit runs (a NaN
//! that reached a fit would surface as a least-squares error of some line,
//! and a negative amplitude would not be noticed at all).

use magsonde_est::calib::{CalRecord, CalibError, CalibrationConfig, SensorGeometry, calibrate};
use magsonde_est::ols::{FitConfig, OlsError};
use magsonde_est::outliers::OutlierPolicy;

use crate::common::data::{TABLE2, records};

fn table2() -> Vec<CalRecord> {
    records(&TABLE2)
}

fn cfg(geometry: SensorGeometry) -> CalibrationConfig {
    CalibrationConfig {
        field: 0.46,
        geometry,
        fit: FitConfig::default(),
        average_outliers: OutlierPolicy::None,
        amplitude_outliers: OutlierPolicy::None,
    }
}

const INCL: SensorGeometry = SensorGeometry::Inclined { mount_deg: 75.0 };

#[track_caller]
fn invalid_input(r: Result<impl std::fmt::Debug, CalibError>) -> String {
    match r {
        Err(CalibError::InvalidInput(msg)) => msg,
        other => panic!("expected CalibError::InvalidInput, got {other:?}"),
    }
}

#[test]
fn a_non_finite_record_value_is_invalid_input_naming_field_and_observation() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for field in ["angle_deg", "average", "amplitude"] {
            for geometry in [INCL, SensorGeometry::Orthogonal] {
                let mut recs = table2();
                let r = &mut recs[4];
                match field {
                    "angle_deg" => r.angle_deg = bad,
                    "average" => r.average = bad,
                    _ => r.amplitude = bad,
                }
                let msg = invalid_input(calibrate(&recs, &cfg(geometry)));
                let want = format!("{field} of observation 5 is {bad}");
                assert!(msg.contains(&want), "{msg:?} lacks {want:?}");
            }
        }
    }
}

#[test]
fn a_negative_amplitude_is_invalid_input_and_zero_is_accepted() {
    let mut recs = table2();
    recs[6].amplitude = -0.5;
    let msg = invalid_input(calibrate(&recs, &cfg(INCL)));
    assert!(
        msg.contains("amplitude of observation 7 is -0.5") && msg.contains("never negative"),
        "{msg:?}"
    );
    // Table 2 itself has amplitudes of exactly 0 (θm = 0° and 180°), and −0.0 is zero.
    let mut recs = table2();
    recs[0].amplitude = -0.0;
    let cal = calibrate(&recs, &cfg(INCL)).unwrap();
    assert_eq!(cal.amplitude_line.y[0], 0.0);
}

#[test]
fn a_field_magnitude_that_is_not_finite_and_positive_is_invalid_input() {
    for field in [0.0, -0.0, -0.46, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for geometry in [INCL, SensorGeometry::Orthogonal] {
            let mut c = cfg(geometry);
            c.field = field;
            let msg = invalid_input(calibrate(&table2(), &c));
            assert!(
                msg.contains(&format!("field magnitude is {field}")),
                "{field}: {msg:?}"
            );
        }
    }
}

#[test]
fn an_inclined_mount_angle_without_sine_or_cosine_is_invalid_input() {
    // Multiples of 90° (sin or cos zero to rounding), an angle whose sine is below
    // 1e-6, and non-finite angles.
    for mount_deg in [
        0.0,
        90.0,
        180.0,
        -90.0,
        270.0,
        360.0,
        1e-5,
        f64::NAN,
        f64::INFINITY,
    ] {
        let msg = invalid_input(calibrate(
            &table2(),
            &cfg(SensorGeometry::Inclined { mount_deg }),
        ));
        assert!(
            msg.contains(&format!("mount angle is {mount_deg}°")),
            "{mount_deg}: {msg:?}"
        );
    }
    // Angles off the axes are accepted, on either side of 90°.
    for mount_deg in [75.0, 105.0, -75.0, 1.0, 89.0] {
        let cal = calibrate(&table2(), &cfg(SensorGeometry::Inclined { mount_deg }));
        assert!(cal.is_ok(), "{mount_deg}: {cal:?}");
    }
}

#[test]
fn an_invalid_fit_configuration_is_a_config_error() {
    for (level, cond_warn) in [(1.5, 1e12), (0.0, 1e12), (f64::NAN, 1e12), (0.95, 0.5)] {
        let mut c = cfg(INCL);
        c.fit.conf_level = level;
        c.fit.cond_warn = cond_warn;
        match calibrate(&table2(), &c) {
            Err(CalibError::Fit {
                line: "config",
                error: OlsError::InvalidConfig(_),
            }) => {}
            other => panic!("level {level}, cond_warn {cond_warn}: {other:?}"),
        }
    }
}

#[test]
fn a_ratio_whose_welch_satterthwaite_df_overflows_is_undefined_not_a_panic() {
    // Amplitudes of 1e150 (finite, and each line fits): se(s_amp)² ≈ 1e302, so
    // u₁ = cot²θ₂ se(s_amp)²/s_avg² ≈ 1e298 and u₁² overflows; the df
    // (u₁ + u₂)²/(u₁²/ν_amp + u₂²/ν_avg) is ∞/∞. R and se(R) are still finite, so
    // only the check of the df stands between these data and a t quantile of NaN
    // degrees of freedom (fuzzer finding 6 of docs/reliability.md).
    let mut recs = table2();
    for r in &mut recs {
        r.amplitude *= 1e150;
    }
    let mut c = cfg(INCL);
    c.average_outliers = OutlierPolicy::Manual(vec![3, 4]);
    match calibrate(&recs, &c) {
        Err(CalibError::Undefined(msg)) => {
            assert!(msg.contains("scale-factor ratio overflows"), "{msg:?}");
            assert!(msg.contains("df NaN"), "{msg:?}");
        }
        other => panic!("{other:?}"),
    }
}
