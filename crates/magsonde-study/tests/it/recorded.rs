//! The recorded-experiment workflow on recordings written by the independent generator
//! `tests/reference/recording.py` (numpy only, not magsonde):
//!
//! - `data/rec_rolloff.csv`: `--model rolloff --fc 16 --seed 1` (first-order roll-off at
//!   16 Hz, 75° sensor, rates 2, 5, 10, 20 Hz, 12 angles, 8-bit, encoder offset 7°);
//! - `data/rec_mount.csv`: `--model mount --true-mount-deg 72 --seed 2` (mount error);
//! - `data/rec_rolloff_lab/`: the first recording as lab files (`#` lines, `;`, `t_ms`, `adc`)
//!   with the run sheet `runs.csv`.

use std::path::{Path, PathBuf};

use magsonde_est::calib::SensorGeometry;
use magsonde_est::rate_models::{Evidence, Explanation, ModelName, ParamName, VerdictReason};
use magsonde_study::input::{self, Data, ReadConfig, SeriesRecord};
use magsonde_study::options::Flags;
use magsonde_study::recorded::*;

const ROLLOFF: &str = include_str!("../data/rec_rolloff.csv");
const MOUNT: &str = include_str!("../data/rec_mount.csv");

fn series(name: &str, text: &str) -> Vec<SeriesRecord> {
    match input::parse(Path::new(name), text).unwrap() {
        Data::Series(s) => s,
        Data::Table(_) => panic!("a time series"),
    }
}

fn cfg() -> RecordedConfig {
    RecordedConfig::new(SensorGeometry::Inclined { mount_deg: 75.0 })
}

fn lab() -> Vec<SeriesRecord> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/rec_rolloff_lab");
    let manifest = dir.join("runs.csv");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let cfg = ReadConfig {
        columns: "output=adc".parse().unwrap(),
        ..ReadConfig::default()
    };
    input::parse_manifest(&manifest, &text, &cfg, &mut |p| {
        std::fs::read_to_string(p).map_err(|e| e.to_string())
    })
    .unwrap()
}

#[test]
fn rolloff_recording_gives_rolloff_with_the_true_cutoff_inside() {
    let a = analyze_recording(&series("rec_rolloff.csv", ROLLOFF), &cfg()).unwrap();
    assert_eq!(a.rates.len(), 4);
    assert!(a.rates.iter().all(|r| r.row.n == 12));
    let f = a.frequency.as_ref().unwrap();
    assert_eq!(
        f.verdict.explanation,
        Explanation::Rolloff,
        "{:?}",
        f.verdict.reason
    );
    assert_eq!(f.verdict.model, Some(ModelName::FirstOrder));
    assert_eq!(f.verdict.evidence, Some(Evidence::Both));
    let fc = f
        .model(ModelName::FirstOrder)
        .unwrap()
        .params
        .get(ParamName::CutoffHz)
        .unwrap();
    let [lo, hi] = fc.ci;
    assert!(lo.unwrap() < 16.0 && 16.0 < hi.unwrap(), "{fc:?}");
    // The encoder offset of the generator (7°) is recovered by the phase model.
    let off = f
        .model(ModelName::FirstOrder)
        .unwrap()
        .params
        .get(ParamName::PhaseOffsetDeg)
        .unwrap();
    assert!((off.estimate.unwrap() - 7.0).abs() < 3.0 * off.std_err.unwrap());
    // The ratio falls as 1/√(1 + (f/16)²) in the table.
    let r20 = a.rates[3].row.ratio.unwrap();
    assert!((r20.value - 1.0 / (1.0f64 + 1.5625).sqrt()).abs() < 3.0 * r20.u);
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
}

#[test]
fn mount_error_recording_gives_constant_with_the_true_mount_inside() {
    let a = analyze_recording(&series("rec_mount.csv", MOUNT), &cfg()).unwrap();
    let f = a.frequency.as_ref().unwrap();
    assert_eq!(
        f.verdict.explanation,
        Explanation::Constant,
        "{:?}",
        f.verdict.reason
    );
    let m = f
        .model(ModelName::Constant)
        .unwrap()
        .params
        .get(ParamName::MountDeg)
        .unwrap();
    let [lo, hi] = m.ci;
    assert!(lo.unwrap() < 72.0 && 72.0 < hi.unwrap(), "{m:?}");
    let fc = f
        .model(ModelName::FirstOrderScaled)
        .unwrap()
        .params
        .get(ParamName::CutoffHz)
        .unwrap();
    assert!(fc.one_sided && fc.ci[0].unwrap() > 100.0, "{fc:?}");
}

#[test]
fn zero_angle_records_are_left_out_of_the_amplitude_line_unless_kept() {
    let recs = series("rec_mount.csv", MOUNT);
    let a = analyze_recording(&recs, &cfg()).unwrap();
    // θm = 0° and 180° are records 1 and 7 of each rate (1-based within the rate).
    let amp = &a.rates[0].calibration.amplitude_line;
    assert_eq!(amp.kept.len(), 10);
    assert!(!amp.kept.contains(&0) && !amp.kept.contains(&6));
    assert_eq!(
        a.rates[0]
            .calibration
            .average_line
            .as_ref()
            .unwrap()
            .kept
            .len(),
        12
    );
    let keep = RecordedConfig {
        zero_angle_amplitudes: ZeroAngleAmplitudes::Keep,
        ..cfg()
    };
    let b = analyze_recording(&recs, &keep).unwrap();
    assert_eq!(b.rates[0].calibration.amplitude_line.kept.len(), 12);
    // Kept, the Rice-biased zero-angle amplitudes pull the mount angle down (71.98° here).
    let m = |x: &RecordedAnalysis| {
        x.frequency
            .as_ref()
            .unwrap()
            .model(ModelName::Constant)
            .unwrap()
            .params
            .get(ParamName::MountDeg)
            .unwrap()
            .estimate
            .unwrap()
    };
    assert!(m(&b) < m(&a));
}

#[test]
fn one_rate_is_undecided_with_a_note_and_a_next_rate() {
    let recs: Vec<SeriesRecord> = series("rec_rolloff.csv", ROLLOFF)
        .into_iter()
        .filter(|r| (r.spin_hz.unwrap() - 10.0).abs() < 0.1)
        .collect();
    let a = analyze_recording(&recs, &cfg()).unwrap();
    assert_eq!(a.rates.len(), 1);
    let f = a.frequency.as_ref().unwrap();
    assert_eq!(f.verdict.explanation, Explanation::Undecided);
    assert_eq!(f.verdict.reason, VerdictReason::OneRate);
    assert!(f.next_rate.is_some());
    let joint = a.rates[0]
        .calibration
        .joint_mount
        .as_ref()
        .unwrap()
        .mount_deg;
    assert!(
        a.warnings
            .iter()
            .any(|w| w.code == WarningCode::OneRateJointFit
                && w.message
                    == WarningText::OneRateJointFit {
                        mount_deg: joint.value,
                        std_error: joint.std_error,
                    })
    );
}

#[test]
fn manifest_lab_files_give_the_same_numbers_as_the_single_csv() {
    let one = analyze_recording(&series("rec_rolloff.csv", ROLLOFF), &cfg()).unwrap();
    let labs = lab();
    assert_eq!(labs.len(), 48);
    assert_eq!(labs[0].id, "r000.csv");
    assert!(labs[0].roll_rad.is_some());
    let two = analyze_recording(&labs, &cfg()).unwrap();
    for (a, b) in one.rates.iter().zip(&two.rates) {
        let (ra, rb) = (a.row.ratio.unwrap(), b.row.ratio.unwrap());
        assert!(
            (ra.value - rb.value).abs() < 1e-9 * ra.value,
            "{ra:?} {rb:?}"
        );
        assert!((ra.std_error - rb.std_error).abs() < 1e-6 * ra.std_error);
        let (pa, pb) = (a.row.phase_lag_deg.unwrap(), b.row.phase_lag_deg.unwrap());
        assert!((pa.value - pb.value).abs() < 1e-6, "{pa:?} {pb:?}");
    }
    let (fa, fb) = (one.frequency.unwrap(), two.frequency.unwrap());
    assert_eq!(fa.verdict.explanation, fb.verdict.explanation);
    let c = |f: &magsonde_est::rate_models::RateAnalysis| {
        f.model(ModelName::FirstOrder)
            .unwrap()
            .params
            .get(ParamName::CutoffHz)
            .unwrap()
            .estimate
            .unwrap()
    };
    assert!((c(&fa) - c(&fb)).abs() < 1e-6 * c(&fa));
}

#[test]
fn json_follows_the_contract() {
    let a = analyze_recording(&series("rec_rolloff.csv", ROLLOFF), &cfg()).unwrap();
    let v = serde_json::to_value(&a).unwrap();
    assert!(v["rates"][0]["spin_hz"].is_f64());
    assert!(v["rates"][0]["calibration"]["ratio"].is_object());
    let models = v["frequency"]["models"].as_array().unwrap();
    let names: Vec<&str> = models.iter().map(|m| m["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "constant",
            "first_order",
            "second_order",
            "first_order_scaled"
        ]
    );
    for m in models {
        for k in ["chi2", "dof", "p_lack_of_fit", "aicc", "bic"] {
            assert!(m.get(k).is_some(), "{k}");
        }
        for (_, p) in m["params"].as_object().unwrap() {
            assert!(p.get("estimate").is_some() && p.get("std_err").is_some());
            assert_eq!(p["ci"].as_array().unwrap().len(), 2);
        }
    }
    assert!(models[0]["params"]["ratio"].is_object());
    assert!(models[0]["params"]["mount_deg"].is_object());
    assert!(models[1]["params"]["cutoff_hz"].is_object());
    assert!(models[2]["params"]["damping"].is_object());
    assert!(models[3]["params"]["scale"].is_object());
    assert!(models[1]["params"]["phase_offset_deg"].is_object());
    assert_eq!(v["frequency"]["verdict"]["explanation"], "rolloff");
    assert_eq!(v["frequency"]["verdict"]["model"], "first_order");
    // The typed reason (the contract's sentence is magsonde_report::json's).
    assert_eq!(v["frequency"]["verdict"]["reason"]["case"], "rolloff");
    let text = serde_json::to_string(&a).unwrap();
    assert!(!text.contains("NaN"));
}

#[test]
fn spin_hz_given_while_the_file_has_one_is_an_error() {
    let c = RecordedConfig {
        spin_hz: Some(12.0),
        ..cfg()
    };
    let e = analyze_recording(&series("rec_rolloff.csv", ROLLOFF), &c).unwrap_err();
    assert!(matches!(e, RecordedError::SpinHzConflict { .. }));
    let msg = e.to_string();
    assert!(
        msg.contains("rec_rolloff.csv") && msg.contains("12 Hz") && msg.contains("spin_hz"),
        "{msg}"
    );
    let mut recs = series("rec_rolloff.csv", ROLLOFF);
    recs[5].spin_hz = None;
    let e = analyze_recording(&recs, &cfg()).unwrap_err();
    assert!(e.spelled(&Flags).contains("(--spin-hz HZ)"), "{e}");
    assert!(e.to_string().contains("(spin_hz=HZ)"), "{e}");
}

#[test]
fn angles_in_radians_and_a_mount_in_radians_are_warned_about() {
    let mut recs = series("rec_mount.csv", MOUNT);
    for r in &mut recs {
        r.angle_deg = r.angle_deg.to_radians();
    }
    let c = RecordedConfig::new(SensorGeometry::Inclined { mount_deg: 1.309 });
    let a = analyze_recording(&recs, &c).unwrap();
    let codes: Vec<WarningCode> = a.warnings.iter().map(|w| w.code).collect();
    assert!(
        codes.contains(&WarningCode::AnglesLookLikeRadians),
        "{codes:?}"
    );
    assert!(
        codes.contains(&WarningCode::MountLooksLikeRadians),
        "{codes:?}"
    );
    let w = a
        .warnings
        .iter()
        .find(|w| w.code == WarningCode::MountLooksLikeRadians)
        .unwrap();
    // the mount as given; report words it with its value in degrees (75.00°)
    assert_eq!(
        w.message,
        WarningText::MountLooksLikeRadians { mount_deg: 1.309 }
    );
}

#[test]
fn samples_at_the_adc_rails_are_counted_per_record() {
    let mut recs = series("rec_rolloff.csv", ROLLOFF);
    // Shift record 3 up so that its crests clip at 255.
    for v in &mut recs[3].output {
        *v = (*v + 60.0).min(255.0);
    }
    let n_clip = recs[3].output.iter().filter(|&&v| v == 255.0).count();
    assert!(n_clip > 0);
    let a = analyze_recording(&recs, &cfg()).unwrap();
    let w = a
        .warnings
        .iter()
        .find(|w| w.code == WarningCode::AdcRails)
        .unwrap();
    assert!(
        w.message
            .worded()
            .unwrap()
            .spelled(&Flags)
            .contains(&format!(
                "rec_rolloff.csv record(s) 3 (0 low, {n_clip} high)"
            )),
        "{}",
        w.message.worded().unwrap().spelled(&Flags)
    );
    // Record 3 leaves its rate's amplitude line (the table names it); kept, it moves R.
    let rate = a
        .rates
        .iter()
        .find(|r| r.reductions.iter().any(|x| x.record == 3))
        .unwrap();
    assert_eq!(
        rate.clipped_left_out,
        vec![("rec_rolloff.csv".to_owned(), "3".to_owned())]
    );
    let keep = RecordedConfig {
        clipped_amplitudes: ClippedAmplitudes::Keep,
        ..cfg()
    };
    let k = analyze_recording(&recs, &keep).unwrap();
    let kr = k.rates.iter().find(|r| r.spin_hz == rate.spin_hz).unwrap();
    assert!(kr.clipped_left_out.is_empty());
    assert_eq!(kr.clipped_kept.len(), 1);
    let (r_out, r_keep) = (rate.row.ratio.unwrap().value, kr.row.ratio.unwrap().value);
    assert!((r_out - r_keep).abs() > 1e-4, "{r_out} {r_keep}");
    let off = RecordedConfig {
        adc_rails: AdcRails::Off,
        ..cfg()
    };
    assert!(analyze_recording(&recs, &off).unwrap().warnings.is_empty());
}

#[test]
fn orthogonal_sensor_with_an_average_slope_is_warned_about() {
    let c = RecordedConfig::new(SensorGeometry::Orthogonal);
    let a = analyze_recording(&series("rec_rolloff.csv", ROLLOFF), &c).unwrap();
    assert!(a.frequency.is_none());
    assert!(
        a.warnings
            .iter()
            .any(|w| w.code == WarningCode::OrthogonalSlope)
    );
}

#[test]
fn grouping_by_rate_uses_the_relative_tolerance() {
    let g = group_by_rate(&[10.0, 2.0, 10.05, 2.01, 10.2, 20.0], 0.01);
    assert_eq!(g, vec![vec![1, 3], vec![0, 2], vec![4], vec![5]]);
    let g = group_by_rate(&[10.0, 10.05, 10.2], 0.05);
    assert_eq!(g, vec![vec![0, 1, 2]]);
    let bad = RecordedConfig {
        rate_tolerance: -0.1,
        ..cfg()
    };
    assert!(matches!(
        analyze_recording(&series("rec_rolloff.csv", ROLLOFF), &bad),
        Err(RecordedError::Config(_))
    ));
}

#[test]
fn pooling_only_when_asked() {
    let recs = series("rec_rolloff.csv", ROLLOFF);
    assert!(analyze_recording(&recs, &cfg()).unwrap().pooled.is_none());
    let c = RecordedConfig {
        pooling: Pooling::AlsoPooled,
        ..cfg()
    };
    let p = analyze_recording(&recs, &c).unwrap().pooled.unwrap();
    // Pooled over all rates, the roll-off reads as a mount error (the wrong answer the
    // per-rate analysis exists to avoid).
    assert!(p.joint_mount.unwrap().mount_deg.value < 74.0);
}

#[test]
fn a_known_roll_offset_fixes_the_phase_offset() {
    let c = RecordedConfig {
        roll_offset_deg: Some(7.0),
        ..cfg()
    };
    let a = analyze_recording(&series("rec_rolloff.csv", ROLLOFF), &c).unwrap();
    let f = a.frequency.unwrap();
    let p = f
        .model(ModelName::FirstOrder)
        .unwrap()
        .params
        .get(ParamName::PhaseOffsetDeg)
        .unwrap();
    assert!(p.fixed);
    assert!((p.estimate.unwrap() - 7.0).abs() < 1e-9);
}

/// Two files at the same rates: the same sensor gives no warning; a second sensor (its
/// records shifted by 5 counts) withholds the verdict, naming both files at one rate.
#[test]
fn two_sensors_at_the_same_rate_withhold_the_verdict() {
    let recs = series("rec_rolloff.csv", ROLLOFF);
    // The records split into two files by their angle: each file has every rate.
    let split = |shift: f64| {
        let mut r = recs.clone();
        for x in r
            .iter_mut()
            .filter(|x| (x.angle_deg / 30.0).round() as i64 % 2 == 1)
        {
            x.file = "second.csv".into();
            x.output.iter_mut().for_each(|v| *v += shift);
        }
        r
    };
    let same = analyze_recording(&split(0.0), &cfg()).unwrap();
    assert!(
        same.warnings
            .iter()
            .all(|w| w.code != WarningCode::LevelChange),
        "{:?}",
        same.warnings
    );
    assert_eq!(
        same.frequency.unwrap().verdict.explanation,
        Explanation::Rolloff
    );
    let two = analyze_recording(&split(5.0), &cfg()).unwrap();
    let w = two
        .warnings
        .iter()
        .find(|w| w.code == WarningCode::LevelChange)
        .expect("a level-change warning");
    let text = w.message.worded().unwrap().spelled(&Flags);
    assert!(
        text.starts_with("bias changes between files at one rate"),
        "{text}"
    );
    assert!(
        text.contains("rec_rolloff.csv at") && text.contains("second.csv at"),
        "{text}"
    );
    assert_eq!(
        two.frequency.unwrap().verdict.explanation,
        Explanation::Undecided
    );
    assert_eq!(
        two.withheld_verdict.unwrap().explanation,
        Explanation::Rolloff
    );
}

#[test]
fn a_level_change_between_rates_withholds_the_verdict_unless_accepted() {
    // The same recording with the records of the fastest rate shifted by 5 counts: the
    // bias changes between rates (a second sensor), which no roll-off does.
    let mut recs = series("rec_rolloff.csv", ROLLOFF);
    let top = recs
        .iter()
        .map(|r| r.spin_hz.unwrap())
        .fold(0.0f64, f64::max);
    for r in recs.iter_mut().filter(|r| r.spin_hz.unwrap() > 0.9 * top) {
        r.output.iter_mut().for_each(|v| *v += 5.0);
    }
    let a = analyze_recording(&recs, &cfg()).unwrap();
    let w = a
        .warnings
        .iter()
        .find(|w| w.code == WarningCode::LevelChange)
        .expect("a level-change warning");
    let text = w.message.worded().unwrap().spelled(&Flags);
    assert!(text.starts_with("bias changes between rates"), "{text}");
    assert!(text.contains("rec_rolloff.csv"), "{text}");
    assert!(text.contains("--accept-level-change"), "{text}");
    let f = a.frequency.as_ref().unwrap();
    assert_eq!(f.verdict.explanation, Explanation::Undecided);
    assert!(
        matches!(&f.verdict.reason, VerdictReason::Withheld { because } if *because == text),
        "{:?}",
        f.verdict.reason
    );
    let withheld = a.withheld_verdict.as_ref().unwrap();
    assert_eq!(withheld.explanation, Explanation::Rolloff);
    // Accepted: the warning stays, the verdict is given.
    let accept = RecordedConfig {
        level_change: LevelChange::Accept,
        ..cfg()
    };
    let b = analyze_recording(&recs, &accept).unwrap();
    assert!(
        b.warnings
            .iter()
            .any(|w| w.code == WarningCode::LevelChange)
    );
    assert!(b.withheld_verdict.is_none());
    assert_eq!(
        b.frequency.unwrap().verdict.explanation,
        Explanation::Rolloff
    );
    // The recording as written has no level change.
    let clean = analyze_recording(&series("rec_rolloff.csv", ROLLOFF), &cfg()).unwrap();
    assert!(
        !clean
            .warnings
            .iter()
            .any(|w| w.code == WarningCode::LevelChange)
    );
    assert!(clean.withheld_verdict.is_none());
}

#[test]
fn records_of_two_files_with_the_same_ids_stay_distinct() {
    let a = series("a.csv", ROLLOFF);
    let mut b = series("b.csv", ROLLOFF);
    // The second file: the same sensor, other noise (one count off in every 7th sample).
    for r in &mut b {
        for (k, v) in r.output.iter_mut().enumerate() {
            if k % 7 == 0 {
                *v += 1.0;
            }
        }
    }
    let n = a.len();
    let both: Vec<_> = a.into_iter().chain(b).collect();
    let x = analyze_recording(&both, &cfg()).unwrap();
    let total: usize = x.rates.iter().map(|r| r.row.n).sum();
    assert_eq!(total, 2 * n);
    for r in &x.rates {
        let files: std::collections::BTreeSet<&str> =
            r.reductions.iter().map(|x| x.file.as_str()).collect();
        assert_eq!(files.len(), 2, "{files:?}");
    }
}

/// The orthogonal-sensor check keeps its numbers typed: the slope is the closed-form
/// least-squares slope Sxy/Sxx of the averages against cos θm, its p is below the level,
/// and the subject is the one given; averages that do not depend on cos θm give none.
#[test]
fn the_orthogonal_slope_warning_carries_the_least_squares_slope() {
    use magsonde_est::calib::CalRecord;
    use magsonde_est::ols::FitConfig;
    let angles = [
        0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0, 210.0, 240.0, 300.0,
    ];
    let wiggle = [0.3, -0.2, 0.1, -0.4, 0.2, 0.0, -0.1, 0.3, -0.3, 0.1];
    let records = |slope: f64| -> Vec<CalRecord> {
        angles
            .iter()
            .zip(wiggle)
            .map(|(&a, w): (&f64, f64)| CalRecord {
                angle_deg: a,
                average: 100.0 + slope * a.to_radians().cos() + w,
                amplitude: 1.0,
            })
            .collect()
    };
    let recs = records(5.0);
    let x: Vec<f64> = recs
        .iter()
        .map(|r| r.angle_deg.to_radians().cos())
        .collect();
    let n = x.len() as f64;
    let (mx, my) = (
        x.iter().sum::<f64>() / n,
        recs.iter().map(|r| r.average).sum::<f64>() / n,
    );
    let sxy: f64 = x
        .iter()
        .zip(&recs)
        .map(|(x, r)| (x - mx) * (r.average - my))
        .sum();
    let sxx: f64 = x.iter().map(|x| (x - mx).powi(2)).sum();
    let w = orthogonal_slope_warning(&recs, &FitConfig::default(), 0.05, "lab.csv").unwrap();
    assert_eq!(w.code, WarningCode::OrthogonalSlope);
    let WarningText::OrthogonalSlope {
        subject,
        slope,
        p_value,
    } = &w.message
    else {
        panic!("{w:?}")
    };
    assert_eq!(subject, "lab.csv");
    assert!(
        (slope - sxy / sxx).abs() < 1e-9 * (sxy / sxx).abs(),
        "{slope}"
    );
    assert!(*p_value < 0.05 && *p_value >= 0.0, "{p_value}");
    assert!(w.message.worded().is_none());
    assert!(orthogonal_slope_warning(&records(0.0), &FitConfig::default(), 0.05, "x").is_none());
}
