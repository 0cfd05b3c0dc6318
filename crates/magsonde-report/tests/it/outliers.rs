//! The sentences of `report::outliers` and `report::warning`, one row per case of each
//! typed reason, against the sentences written out by hand (the wording `magsonde
//! calibrate` prints, byte for byte), and the `--json` view of a calibration against
//! est's typed serialization with each typed reason replaced by its sentence.

use magsonde_est::calib::{CalRecord, Calibration, CalibrationConfig, SensorGeometry, calibrate};
use magsonde_est::ols::FitConfig;
use magsonde_est::outliers::{
    Downweight, DownweightReason, OutlierPolicy, PolicyOutcome, RemovalReason, StopReason,
};
use magsonde_report::json::{CalibrationJson, WarningJson};
use magsonde_report::outliers::{downweight_reason, removal_reason, stop_reason};
use magsonde_report::warning::message;
use magsonde_study::recorded::{Warning, WarningCode, WarningText};

#[test]
fn each_removal_reason_reads_as_its_sentence() {
    let bonf = |abs_t: f64, p_adjusted: f64| RemovalReason::Bonferroni {
        step: 2,
        abs_t,
        nobs: 11,
        p_adjusted,
        alpha: 0.05,
    };
    let rows = [
        (
            RemovalReason::Manual { obs: 4, nobs: 12 },
            "removed manually (observation 4 of 12)",
        ),
        (
            bonf(5.123_456, 0.001_234),
            "Bonferroni outlier test, step 2: |t| = 5.1235 is the largest externally \
             studentized residual of 11 observations; adjusted p = 0.0012 < α = 0.05",
        ),
        (
            bonf(9.0, 1.234e-6),
            "Bonferroni outlier test, step 2: |t| = 9.0000 is the largest externally \
             studentized residual of 11 observations; adjusted p = 1.2e-6 < α = 0.05",
        ),
        (
            bonf(90.0, 0.0),
            "Bonferroni outlier test, step 2: |t| = 90.0000 is the largest externally \
             studentized residual of 11 observations; adjusted p < 1e-300 < α = 0.05",
        ),
    ];
    for (r, want) in rows {
        assert_eq!(removal_reason(&r), want, "{r:?}");
    }
}

#[test]
fn each_downweight_reason_reads_as_its_sentence() {
    let d = |weight: f64, scaled_resid: f64, reason: DownweightReason| Downweight {
        obs: 3,
        weight,
        scaled_resid,
        reason,
    };
    let rows = [
        (
            d(0.512_34, -2.625_1, DownweightReason::Huber { c: 1.345 }),
            "Huber weight c/|z| = 0.5123 (|z| = 2.6251 > c = 1.345, z = residual / MAD scale)",
        ),
        (
            d(0.25, 3.1, DownweightReason::Tukey { c: 4.685 }),
            "Tukey bisquare weight (1 - (z/c)^2)^2 = 0.2500 (|z| = 3.1000, c = 4.685)",
        ),
        (
            d(0.0, -7.0, DownweightReason::TukeyRejected { c: 4.685 }),
            "rejected by Tukey bisquare: |z| = 7.0000 > c = 4.685 (z = residual / MAD scale)",
        ),
    ];
    for (dw, want) in rows {
        assert_eq!(downweight_reason(&dw), want, "{dw:?}");
    }
    assert_eq!(
        stop_reason(StopReason::NoneSignificant),
        "the most extreme remaining observation is not significant"
    );
    assert_eq!(
        stop_reason(StopReason::TooFewObservations),
        "fewer than p + 2 observations remain"
    );
}

#[test]
fn a_typed_warning_reads_as_its_sentence_and_a_worded_one_as_written() {
    let typed = Warning {
        code: WarningCode::OrthogonalSlope,
        message: WarningText::OrthogonalSlope {
            subject: "lab.csv".into(),
            slope: -2.718_38,
            p_value: 0.0,
        },
    };
    assert_eq!(
        message(&typed),
        "lab.csv: the averages depend on cos θm (slope -2.7184, p < 1e-300), which an \
         orthogonal sensor's do not: is the sensor inclined (--sensor inclined --mount-deg …)?"
    );
    let worded = Warning {
        code: WarningCode::NoPhase,
        message: WarningText::Worded("as written".into()),
    };
    assert_eq!(message(&worded), "as written");
    let json = serde_json::to_string(&WarningJson::all(&[typed.clone(), worded])).unwrap();
    assert_eq!(
        json,
        format!(
            "[{{\"code\":\"orthogonal_slope\",\"message\":{}}},\
             {{\"code\":\"no_phase\",\"message\":\"as written\"}}]",
            serde_json::to_string(&message(&typed)).unwrap()
        )
    );
}

/// ARL-MR-524 Table 2 (angle, average, amplitude).
const TABLE2: [(f64, f64, f64); 12] = [
    (180.0, 79.0, 0.0),
    (0.0, 99.0, 0.0),
    (180.0, 82.0, 0.0),
    (0.0, 104.0, 0.0),
    (343.7, 98.0, 10.0),
    (17.4, 98.0, 9.0),
    (238.8, 84.5, 26.5),
    (256.6, 86.0, 30.0),
    (190.1, 79.0, 6.0),
    (196.8, 79.5, 9.5),
    (214.1, 80.5, 17.5),
    (14.6, 98.0, 7.0),
];

fn table2(geometry: SensorGeometry, average: &str, amplitude: &str) -> Calibration {
    let records: Vec<CalRecord> = TABLE2
        .iter()
        .map(|&(angle_deg, average, amplitude)| CalRecord {
            angle_deg,
            average,
            amplitude,
        })
        .collect();
    let cfg = CalibrationConfig {
        field: 0.46,
        geometry,
        fit: FitConfig::default(),
        average_outliers: average.parse().unwrap(),
        amplitude_outliers: amplitude.parse().unwrap(),
    };
    calibrate(&records, &cfg).unwrap()
}

/// est's typed serialization of `cal` with the JSON text of each typed reason replaced by
/// the JSON string of its sentence: the bytes the view must write.
fn with_sentences(cal: &Calibration) -> String {
    let mut text = serde_json::to_string(cal).unwrap();
    let mut outcomes: Vec<&PolicyOutcome> = vec![&cal.amplitude_line.outcome];
    outcomes.extend(cal.average_line.as_ref().map(|l| &l.outcome));
    outcomes.extend(cal.bias_fit.as_ref());
    let mut replaced = 0;
    for o in outcomes {
        let typed = o
            .removed
            .iter()
            .map(|r| (serde_json::to_string(&r.reason), removal_reason(&r.reason)));
        let robust = o
            .downweighted
            .iter()
            .map(|d| (serde_json::to_string(&d.reason), downweight_reason(d)));
        for (t, sentence) in typed.chain(robust) {
            let from = format!("\"reason\":{}", t.unwrap());
            let to = format!("\"reason\":{}", serde_json::to_string(&sentence).unwrap());
            assert!(text.contains(&from), "{from}");
            text = text.replacen(&from, &to, 1);
            replaced += 1;
        }
    }
    assert!(replaced > 0, "the case must have reasons to word");
    text
}

/// The `--json` view of a calibration is byte for byte est's typed serialization (same
/// keys, same order, same numbers) with each removal's and downweight's reason its
/// sentence; this holds for removal, robust and orthogonal (bias fit) audits.
#[test]
fn the_json_view_of_a_calibration_is_the_typed_result_with_sentences() {
    let inclined = SensorGeometry::Inclined { mount_deg: 75.0 };
    let cases = [
        table2(inclined, "bonferroni", "manual:1,2"),
        table2(inclined, "huber", "tukey"),
        table2(SensorGeometry::Orthogonal, "tukey:1.5", "bonferroni:0.5"),
    ];
    for cal in &cases {
        let got = serde_json::to_string(&CalibrationJson::new(cal)).unwrap();
        assert_eq!(got, with_sentences(cal));
        assert!(!got.contains("\"rule\""), "{got}");
    }
    let bonf = &cases[0].average_line.as_ref().unwrap().outcome;
    assert_eq!(
        bonf.removed.iter().map(|r| r.obs).collect::<Vec<_>>(),
        [4, 3]
    );
    assert!(matches!(
        cases[1].amplitude_line.outcome.policy,
        OutlierPolicy::Tukey { .. }
    ));
}

/// The warnings study keeps typed, each as the sentence `magsonde calibrate` prints.
#[test]
fn each_typed_warning_reads_as_its_sentence() {
    let rows = [
        (
            WarningText::AnglesLookLikeRadians { largest: 3.1 },
            "every angle_deg lies within ±2π (largest |angle| 3.1): are the angles in \
             radians? magsonde reads degrees",
        ),
        (
            WarningText::MountLooksLikeRadians { mount_deg: 1.309 },
            "the mount angle is 1.309°, below 2°: is it in radians (1.309 rad = 75.00°)? \
             magsonde reads degrees",
        ),
        (
            WarningText::OneRateJointFit {
                mount_deg: 72.123_45,
                std_error: 0.5,
            },
            "the joint (b, Sf, θ2) fit gives θ2 = 72.123° ± 0.500°, but at one spin rate a \
             roll-off (or Eq 5) reads the same as a mount error: record other spin rates to \
             tell them apart",
        ),
        (
            WarningText::RobustNotConverged {
                spin_hz: 5.0,
                lines: vec!["average", "amplitude"],
                max_iter: 3,
            },
            "rate 5.0000 Hz: robust IRLS of the average, amplitude line(s) did not converge \
             in 3 iterations; the estimates are its last iterate (converged: false): raise \
             the iteration limit (--max-iter) or use another outlier policy",
        ),
        (
            WarningText::NoPhase { spin_hz: 12.5 },
            "rate 12.5000 Hz: no record has a significant amplitude and a roll reference, so \
             this rate has no phase lag",
        ),
        (
            WarningText::RateLeftOut { spin_hz: 2.0, n: 2 },
            "rate 2.0000 Hz: the ratio has no standard error (2 records); left out of the \
             frequency analysis",
        ),
    ];
    for (text, want) in rows {
        let w = Warning {
            code: WarningCode::NoPhase,
            message: text,
        };
        assert_eq!(message(&w), want, "{w:?}");
    }
}
