//! `StreamingReducer` against its definition: for every streamable
//! configuration, record length and way of cutting the record into pieces,
//! `finish()` equals `reduce_record(&Series::new(samples, fs)?, cfg)` bit for
//! bit, errors included; the configurations that need the whole record are
//! refused (`None`).

use magsonde_est::reduce::{Reduction, ReductionConfig, Series, StreamingReducer, reduce_record};

fn record(n: usize, fs: f64, spin: f64, seed: u64, quantized: bool) -> Vec<f64> {
    // A sinusoid plus a deterministic pseudo-random perturbation.
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|k| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let e = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let y = 88.77 + 30.5 * (std::f64::consts::TAU * spin * k as f64 / fs + 0.3).sin() + e;
            if quantized { y.round() } else { y }
        })
        .collect()
}

fn cfg(level: Reduction, amplitude: Reduction, spin: f64, std_errors: bool) -> ReductionConfig {
    let mut c = ReductionConfig::new(spin);
    c.level = level;
    c.amplitude = amplitude;
    c.std_errors = std_errors;
    c
}

fn streamed(samples: &[f64], piece: usize, r: &mut StreamingReducer) {
    r.reset();
    for p in samples.chunks(piece) {
        r.push(p);
    }
}

#[test]
fn streaming_equals_reduce_record_bit_for_bit() {
    let fs = 1000.0;
    let spin = 10.0;
    let configs = [
        cfg(Reduction::Mean, Reduction::PeakToPeak, spin, false),
        cfg(Reduction::MeanAll, Reduction::PeakToPeak, spin, false),
        cfg(Reduction::Midrange, Reduction::PeakToPeak, spin, false),
        cfg(Reduction::Midrange, Reduction::PeakToPeak, spin, true),
        // Errors reduce_record reports: not a level / not an amplitude.
        cfg(Reduction::PeakToPeak, Reduction::PeakToPeak, spin, false),
        cfg(Reduction::Mean, Reduction::Midrange, spin, false),
    ];
    // 1000 and 200: whole cycles; 1003: whole cycles and 3 samples more (the
    // window ends before the record); 57: shorter than a cycle (mean fails);
    // 7, 1: shorter than a lane group.
    for n in [1000usize, 200, 1003, 57, 7, 1] {
        for (i, c) in configs.iter().enumerate() {
            let mut r = StreamingReducer::new(n, fs, c).expect("streamable");
            for quantized in [false, true] {
                let y = record(n, fs, spin, (n + 31 * i) as u64, quantized);
                let expected = reduce_record(&Series::new(&y, fs).unwrap(), c);
                for piece in [1usize, 3, 8, 12, 128, 1000] {
                    streamed(&y, piece, &mut r);
                    assert_eq!(r.len(), n);
                    assert_eq!(r.finish(), expected, "config {i}, n = {n}, piece {piece}");
                }
            }
        }
    }
}

#[test]
fn streaming_reports_the_first_non_finite_sample_and_length_errors() {
    let fs = 1000.0;
    let c = cfg(Reduction::Mean, Reduction::PeakToPeak, 10.0, false);
    let mut y = record(1000, fs, 10.0, 5, false);
    y[613] = f64::INFINITY;
    y[700] = f64::NAN;
    let mut r = StreamingReducer::new(1000, fs, &c).unwrap();
    streamed(&y, 100, &mut r);
    assert_eq!(r.finish().unwrap_err(), Series::new(&y, fs).unwrap_err());
    // Wherever the bad samples fall (peel, lane groups, tail of a piece),
    // with the window covering the record (mean over 1000 samples) or not
    // (1003 samples), and for the levels without a window.
    for (n, level) in [
        (1000, Reduction::Mean),
        (1003, Reduction::Mean),
        (1000, Reduction::MeanAll),
        (1000, Reduction::Midrange),
    ] {
        let c = cfg(level, Reduction::PeakToPeak, 10.0, false);
        let mut r = StreamingReducer::new(n, fs, &c).unwrap();
        let clean = record(n, fs, 10.0, 7, false);
        for (first, second) in [
            (3usize, 9usize),
            (16, 5),
            (21, 20),
            (30, 2),
            (999, 998),
            (1001, 1002),
        ] {
            if first >= n || second >= n {
                continue;
            }
            for piece in [1usize, 10, 13, 100] {
                let mut y = clean.clone();
                y[first] = f64::NAN;
                y[second] = f64::NEG_INFINITY;
                streamed(&y, piece, &mut r);
                let got = r.finish().unwrap_err();
                let want = Series::new(&y, fs).unwrap_err();
                // (NaN ≠ NaN: compare the Debug forms.)
                assert_eq!(
                    format!("{got:?}"),
                    format!("{want:?}"),
                    "{level:?} n = {n}: bad at {first} and {second}, pieces of {piece}"
                );
            }
        }
    }
    // Too few pushed samples, none, and a bad sample rate.
    let c = cfg(Reduction::Mean, Reduction::PeakToPeak, 10.0, false);
    let mut r = StreamingReducer::new(1000, fs, &c).unwrap();
    let y = record(1000, fs, 10.0, 6, false);
    streamed(&y[..999], 100, &mut r);
    assert!(matches!(
        r.finish(),
        Err(magsonde_est::reduce::ReduceError::LengthMismatch {
            expected: 1000,
            got: 999
        })
    ));
    r.reset();
    assert!(r.is_empty());
    assert_eq!(
        r.finish().unwrap_err(),
        magsonde_est::reduce::ReduceError::Empty
    );
    let mut bad = StreamingReducer::new(
        10,
        -5.0,
        &cfg(Reduction::MeanAll, Reduction::PeakToPeak, 10.0, false),
    )
    .unwrap();
    bad.push(&y[..10]);
    assert_eq!(
        bad.finish().unwrap_err(),
        Series::new(&y[..10], -5.0).unwrap_err()
    );
}

#[test]
fn reductions_that_need_the_whole_record_are_refused() {
    let fs = 1000.0;
    for c in [
        cfg(Reduction::Mean, Reduction::PeakToPeak, 10.0, true),
        cfg(Reduction::MeanAll, Reduction::PeakToPeak, 10.0, true),
        cfg(Reduction::Mean, Reduction::Rms, 10.0, false),
        cfg(Reduction::Sine3, Reduction::PeakToPeak, 10.0, false),
        cfg(Reduction::Mean, Reduction::Sine4, 10.0, false),
        // 1000 samples of a 7.3 Hz spin: the whole-cycle window (958.9
        // samples) has a fractional end weight.
        cfg(Reduction::Mean, Reduction::PeakToPeak, 7.3, false),
    ] {
        assert!(StreamingReducer::new(1000, fs, &c).is_none(), "{c:?}");
    }
}
