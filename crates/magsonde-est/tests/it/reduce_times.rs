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

/// The rate a roll reference shows is the slope of its unwrapped angle: a reference at
/// 7.3 Hz, wrapped to [0, 2π) and read at jittered instants, gives 7.3 Hz (to rounding);
/// fewer than 2 samples give none.
#[test]
fn the_roll_reference_rate_is_its_unwrapped_slope() {
    use magsonde_est::reduce::rate::rate_from_roll;
    let (t, _) = jittered(60e-6, 3);
    let roll: Vec<f64> = t
        .iter()
        .map(|&t| (TAU * 7.3 * t + 2.0).rem_euclid(TAU))
        .collect();
    let f = rate_from_roll(&t, &roll).unwrap();
    assert!((f - 7.3).abs() < 1e-9, "{f}");
    // Turning the other way gives the same rate.
    let back: Vec<f64> = roll.iter().map(|r| (TAU - r).rem_euclid(TAU)).collect();
    assert!((rate_from_roll(&t, &back).unwrap() - 7.3).abs() < 1e-9);
    assert_eq!(rate_from_roll(&t[..1], &roll[..1]), None);
}

/// The rate the samples show: the jittered 12.5 Hz sinusoid of [`jittered`] gives 12.5 Hz
/// (noise-free, to 1e-6); a constant record, with no spin signal, gives none.
#[test]
fn the_samples_show_their_spin_rate() {
    use magsonde_est::reduce::rate::rate_from_samples;
    let (t, y) = jittered(60e-6, 4);
    let s = Series::with_times(&y, &t).unwrap();
    let m = rate_from_samples(&s).unwrap();
    assert!((m.spin_hz - 12.5).abs() < 1e-6, "{m:?}");
    assert!((m.amplitude - 11.0).abs() < 1e-6, "{m:?}");
    let flat = vec![84.0; t.len()];
    let s = Series::with_times(&flat, &t).unwrap();
    assert_eq!(rate_from_samples(&s), None);
}
