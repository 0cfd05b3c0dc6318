//! Bad input gives a clear error (data-driven), names parse and print.

use magsonde_est::reduce::{
    CycleWindow, FrequencyStart, ParseReductionError, ReduceError, Reduction, ReductionConfig,
    Series, SineFit4Config, reduce, reduce_record, sine_fit_3, sine_fit_4,
};
use std::mem::discriminant;

#[test]
fn series_validation() {
    let good = [1.0, 2.0, 3.0];
    let nan = [1.0, f64::NAN, 3.0];
    let inf = [1.0, 2.0, f64::NEG_INFINITY];
    let cases: &[(&[f64], f64, f64, ReduceError)] = &[
        (&[], 10.0, 0.0, ReduceError::Empty),
        (
            &nan,
            10.0,
            0.0,
            ReduceError::NonFinite {
                index: 1,
                value: f64::NAN,
            },
        ),
        (
            &inf,
            10.0,
            0.0,
            ReduceError::NonFinite {
                index: 2,
                value: f64::NEG_INFINITY,
            },
        ),
        (&good, 0.0, 0.0, ReduceError::InvalidSampleRate { fs: 0.0 }),
        (
            &good,
            -5.0,
            0.0,
            ReduceError::InvalidSampleRate { fs: -5.0 },
        ),
        (
            &good,
            f64::NAN,
            0.0,
            ReduceError::InvalidSampleRate { fs: f64::NAN },
        ),
        (
            &good,
            f64::INFINITY,
            0.0,
            ReduceError::InvalidSampleRate { fs: f64::INFINITY },
        ),
        (
            &good,
            10.0,
            f64::NAN,
            ReduceError::InvalidStartTime { t0: f64::NAN },
        ),
    ];
    for (samples, fs, t0, want) in cases {
        let got = Series::with_t0(samples, *fs, *t0).unwrap_err();
        assert_eq!(
            discriminant(&got),
            discriminant(want),
            "{samples:?} fs={fs}: {got}"
        );
        if let (ReduceError::NonFinite { index: a, .. }, ReduceError::NonFinite { index: b, .. }) =
            (&got, want)
        {
            assert_eq!(a, b);
        }
        assert!(!got.to_string().is_empty());
    }
    assert!(Series::new(&good, 10.0).is_ok());
}

/// `(samples, fs, reduction, spin_hz, expected error)`.
#[test]
fn reduction_input_errors() {
    let y100: Vec<f64> = (0..100).map(|n| (n as f64 * 0.3).sin()).collect();
    let y3 = [1.0, 2.0, 1.0];
    let y4 = [1.0, 2.0, 1.0, 0.0];
    let nyq = 50.0; // fs = 100
    let bad_freq = |f: f64| ReduceError::InvalidFrequency {
        freq_hz: f,
        nyquist: nyq,
    };
    let too_few = |r, needed, got| ReduceError::TooFewSamples {
        reduction: r,
        needed,
        got,
    };
    let cases: Vec<(&[f64], Reduction, f64, ReduceError)> = vec![
        // Frequency ≤ 0, ≥ fs/2, non-finite, for every reduction that uses it.
        (&y100, Reduction::Mean, 0.0, bad_freq(0.0)),
        (&y100, Reduction::Mean, -1.0, bad_freq(-1.0)),
        (&y100, Reduction::Rms, 50.0, bad_freq(50.0)),
        (&y100, Reduction::Sine3, 50.0, bad_freq(50.0)),
        (&y100, Reduction::Sine3, 75.0, bad_freq(75.0)),
        (&y100, Reduction::Sine4, 0.0, bad_freq(0.0)),
        (
            &y100,
            Reduction::Sine4,
            f64::INFINITY,
            bad_freq(f64::INFINITY),
        ),
        // Less than one cycle: spin 0.5 Hz at 100 Hz needs 200 samples.
        (
            &y100,
            Reduction::Mean,
            0.5,
            too_few(Reduction::Mean, 200, 100),
        ),
        (
            &y100,
            Reduction::Rms,
            0.5,
            too_few(Reduction::Rms, 200, 100),
        ),
        // P = 100/0.7 = 142.86 → needs 143.
        (
            &y100,
            Reduction::Mean,
            0.7,
            too_few(Reduction::Mean, 143, 100),
        ),
        // Sine fits: < 4 and < 5 samples.
        (&y3, Reduction::Sine3, 10.0, too_few(Reduction::Sine3, 4, 3)),
        (&y4, Reduction::Sine4, 10.0, too_few(Reduction::Sine4, 5, 4)),
    ];
    for (samples, red, spin, want) in cases {
        let s = Series::new(samples, 100.0).unwrap();
        let got = reduce(&s, red, &ReductionConfig::new(spin)).unwrap_err();
        match (&got, &want) {
            (
                ReduceError::InvalidFrequency {
                    freq_hz: a,
                    nyquist: na,
                },
                ReduceError::InvalidFrequency {
                    freq_hz: b,
                    nyquist: nb,
                },
            ) => {
                assert!(a == b || (a.is_nan() && b.is_nan()), "{red} {spin}");
                assert_eq!(na, nb);
            }
            _ => assert_eq!(got, want, "{red} spin={spin}"),
        }
        let msg = got.to_string();
        assert!(
            msg.contains(&format!("{}", spin)) || msg.contains(red.name()),
            "message: {msg}"
        );
    }
    // Midrange and p2p never need the spin frequency.
    let s = Series::new(&y3, 100.0).unwrap();
    for red in [Reduction::Midrange, Reduction::PeakToPeak] {
        assert!(reduce(&s, red, &ReductionConfig::new(f64::NAN)).is_ok());
    }
}

#[test]
fn config_errors() {
    let y: Vec<f64> = (0..100).map(|n| (n as f64 * 0.3).sin()).collect();
    let s = Series::new(&y, 100.0).unwrap();
    let bad: &[(SineFit4Config, &str)] = &[
        (
            SineFit4Config {
                max_iter: 0,
                ..Default::default()
            },
            "max_iter",
        ),
        (
            SineFit4Config {
                xtol: 0.0,
                ..Default::default()
            },
            "xtol",
        ),
        (
            SineFit4Config {
                xtol: f64::NAN,
                ..Default::default()
            },
            "xtol",
        ),
        (
            SineFit4Config {
                start: FrequencyStart::DftPeak {
                    rel_band: 0.0,
                    oversample: 4,
                },
                ..Default::default()
            },
            "rel_band",
        ),
        (
            SineFit4Config {
                start: FrequencyStart::DftPeak {
                    rel_band: 1.0,
                    oversample: 4,
                },
                ..Default::default()
            },
            "rel_band",
        ),
        (
            SineFit4Config {
                start: FrequencyStart::DftPeak {
                    rel_band: 0.1,
                    oversample: 0,
                },
                ..Default::default()
            },
            "oversample",
        ),
    ];
    for (cfg, field) in bad {
        match sine_fit_4(&s, 4.8, cfg) {
            Err(ReduceError::InvalidConfig { field: f, .. }) => assert_eq!(f, *field),
            other => panic!("{field}: expected InvalidConfig, got {other:?}"),
        }
    }
    // Level/amplitude methods of the wrong kind.
    let mut cfg = ReductionConfig::new(4.8);
    cfg.level = Reduction::PeakToPeak;
    assert_eq!(
        reduce_record(&s, &cfg).unwrap_err(),
        ReduceError::NotALevel {
            reduction: Reduction::PeakToPeak
        }
    );
    let mut cfg = ReductionConfig::new(4.8);
    cfg.amplitude = Reduction::Midrange;
    assert_eq!(
        reduce_record(&s, &cfg).unwrap_err(),
        ReduceError::NotAnAmplitude {
            reduction: Reduction::Midrange
        }
    );
    // A window used on a record of another length.
    let w = CycleWindow::new(100, 100.0, 4.8).unwrap();
    assert_eq!(
        w.mean(&y[..50]).unwrap_err(),
        ReduceError::LengthMismatch {
            expected: 100,
            got: 50
        }
    );
    // Sine3 directly.
    assert!(matches!(
        sine_fit_3(&s, 50.0),
        Err(ReduceError::InvalidFrequency { .. })
    ));
}

#[test]
fn names_round_trip() {
    let names = ["mean", "midrange", "p2p", "rms", "sine3", "sine4"];
    for (name, red) in names.iter().zip(Reduction::ALL) {
        assert_eq!(name.parse::<Reduction>().unwrap(), red);
        assert_eq!(red.to_string(), *name);
    }
    for bad in ["", "Mean", "peak", "sine", "p2p "] {
        let err: ParseReductionError = bad.parse::<Reduction>().unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("mean, midrange, p2p, rms, sine3, sine4"),
            "{msg}"
        );
        assert!(msg.contains(&format!("`{bad}`")), "{msg}");
    }
}
