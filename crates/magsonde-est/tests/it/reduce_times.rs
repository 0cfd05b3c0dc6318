//! Reductions at recorded (non-uniform) sample instants: the sine fits use the instants, so a
//! noise-free sinusoid sampled with jitter is recovered exactly; the whole-cycle mean refuses
//! instants far from a uniform grid and accepts small jitter.

use std::f64::consts::TAU;

use magsonde_est::reduce::{
    GRID_TOLERANCE, ReduceError, Reduction, ReductionConfig, Series, SineFit4Config, reduce_record,
    sine_fit_3, sine_fit_4,
};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// 1 kHz nominal instants with uniform jitter of ±`jitter` s, and the sinusoid
/// `84 + 11 cos(2π·12.5 t + 0.4)` at them.
fn jittered(jitter: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let t: Vec<f64> = (0..800)
        .map(|n| n as f64 * 1e-3 + rng.random_range(-jitter..jitter))
        .collect();
    let y = t
        .iter()
        .map(|&t| 84.0 + 11.0 * (TAU * 12.5 * t + 0.4).cos())
        .collect();
    (t, y)
}

#[test]
fn sine3_at_recorded_instants_is_exact_and_the_grid_is_not() {
    let (t, y) = jittered(60e-6, 1);
    let s = Series::with_times(&y, &t).unwrap();
    let fit = sine_fit_3(&s, 12.5).unwrap();
    assert!((fit.offset - 84.0).abs() < 1e-9, "{}", fit.offset);
    assert!((fit.amplitude - 11.0).abs() < 1e-9, "{}", fit.amplitude);
    assert!((fit.phase_rad - 0.4).abs() < 1e-9, "{}", fit.phase_rad);
    assert!(fit.resid_rms < 1e-9);
    // The same samples taken as uniform leave a residual of the order A·ω·jitter.
    let u = Series::with_t0(&y, s.fs(), t[0]).unwrap();
    let bad = sine_fit_3(&u, 12.5).unwrap();
    assert!(bad.resid_rms > 1e-3, "{}", bad.resid_rms);
}

#[test]
fn sine4_at_recorded_instants_finds_the_frequency() {
    let (t, y) = jittered(60e-6, 2);
    let s = Series::with_times(&y, &t).unwrap();
    let fit = sine_fit_4(&s, 12.4, &SineFit4Config::default()).unwrap();
    assert!(
        (fit.frequency_hz - 12.5).abs() < 1e-8,
        "{}",
        fit.frequency_hz
    );
    assert!((fit.amplitude - 11.0).abs() < 1e-7, "{}", fit.amplitude);
}

#[test]
fn mean_accepts_small_jitter_and_refuses_instants_off_the_grid() {
    let (t, y) = jittered(20e-6, 3);
    let s = Series::with_times(&y, &t).unwrap();
    let cfg = ReductionConfig::new(12.5);
    let r = reduce_record(&s, &cfg).unwrap();
    // 10 whole cycles: the mean is C to about A·ω·jitter/√N.
    assert!((r.average.value - 84.0).abs() < 0.01, "{}", r.average.value);
    // A sample moved by 0.4 of a step is off the grid.
    let mut far = t.clone();
    far[100] += 0.4e-3;
    let s = Series::with_times(&y, &far).unwrap();
    let e = reduce_record(&s, &cfg).unwrap_err();
    assert!(
        matches!(
            e,
            ReduceError::NotOnGrid {
                reduction: Reduction::Mean,
                index: 100,
                ..
            }
        ),
        "{e:?}"
    );
    const { assert!(GRID_TOLERANCE < 0.4) };
    assert!(e.to_string().contains("sine3"), "{e}");
}

#[test]
fn instants_that_do_not_increase_are_refused() {
    let y = [1.0, 2.0, 3.0];
    for t in [[0.0, 1.0, 1.0], [0.0, 1.0, 0.5]] {
        let e = Series::with_times(&y, &t).unwrap_err();
        assert!(
            matches!(e, ReduceError::InvalidTimes { index: 2, .. }),
            "{e:?}"
        );
    }
    assert!(Series::with_times(&y, &[0.0, 1.0]).is_err());
}
