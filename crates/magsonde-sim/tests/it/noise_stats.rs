//! Stage 4 (and jitter): noise statistics against their closed forms.
//!
//! Tolerances: for n i.i.d. normal deviates the sample variance s² has
//! Var(s²) = 2σ⁴/(n − 1); the tests accept |s² − σ²| ≤ Z_SE·σ²·sqrt(2/(n − 1))
//! (`tol::Z_SE` = 5 standard errors). Where the samples are correlated or the
//! mean is known, the standard error used is derived next to the test.

use std::f64::consts::TAU;

use crate::common::{mean_var, tol};
use magsonde_sim::{
    Bandwidth, Discretization, Noise, NoisePlacement, RecordKey, RecordLength, RecordSpec,
    Simulator, density_to_sigma,
};

fn check_var(name: &str, s2: f64, sigma2: f64, se: f64) {
    assert!(
        (s2 - sigma2).abs() <= tol::Z_SE * se,
        "{name}: sample variance {s2}, expected {sigma2} ± {}·{se}",
        tol::Z_SE
    );
}

fn noise_of(rec: &magsonde_sim::Record) -> Vec<f64> {
    rec.noisy
        .iter()
        .zip(&rec.filtered)
        .map(|(a, b)| a - b)
        .collect()
}

#[test]
fn white_sigma_after_filter_has_variance_sigma2() {
    let n = 200_000;
    let sensor = crate::common::sensor75()
        .with_bandwidth(Bandwidth::first_order(16.0).unwrap(), Discretization::Exact)
        .with_noise(Noise::white_sigma(0.5).unwrap());
    let sim = Simulator::new(sensor, crate::common::spec(n)).unwrap();
    let rec = sim
        .simulate_record(40.0, &mut RecordKey::new(3, 0, 0, 0).rng())
        .unwrap();
    let e = noise_of(&rec);
    let (m, v) = mean_var(&e);
    assert!(m.abs() <= tol::Z_SE * 0.5 / (n as f64).sqrt(), "mean {m}");
    check_var("sigma 0.5", v, 0.25, 0.25 * (2.0 / (n as f64 - 1.0)).sqrt());
}

/// MATLAB imuSensor convention: σ = N·sqrt(fs/2) for a one-sided density N.
#[test]
fn density_convention_sigma_is_n_sqrt_fs_over_2() {
    assert_eq!(density_to_sigma(0.02, 1000.0), 0.02 * 500f64.sqrt());
    let n = 100_000;
    for fs in [250.0, 1000.0, 4000.0] {
        let sensor = crate::common::sensor75().with_noise(Noise::white_density(0.02).unwrap());
        let spec = RecordSpec::new(0.46, 10.0, fs, RecordLength::Samples(n)).unwrap();
        let sim = Simulator::new(sensor, spec).unwrap();
        let rec = sim
            .simulate_record(40.0, &mut RecordKey::new(4, 0, 0, 0).rng())
            .unwrap();
        let s2 = 0.02f64.powi(2) * fs / 2.0;
        let (_, v) = mean_var(&noise_of(&rec));
        check_var(
            &format!("density at fs = {fs}"),
            v,
            s2,
            s2 * (2.0 / (n as f64 - 1.0)).sqrt(),
        );
    }
}

/// Before the filter the noise is injected at k·fs (σ = N·sqrt(k fs/2)) and is
/// low-passed. For the ZOH first-order filter h[0] = 0, h[m] = (1 − a)a^{m−1},
/// so the output noise variance is σ²(1 − a)/(1 + a) and its lag-j correlation
/// a^j; the sample variance of such an AR(1) sequence has
/// Var(s²) ≈ (2σ_y⁴/n)(1 + a²)/(1 − a²).
#[test]
fn noise_before_filter_is_shaped_by_the_filter() {
    let n = 200_000;
    // No filter, k = 4: every output sample carries one internal deviate, σ² = N² k fs / 2.
    let sensor = crate::common::sensor75().with_noise(
        Noise::white_density(0.02)
            .unwrap()
            .with_placement(NoisePlacement::BeforeFilter),
    );
    let sim = Simulator::new(sensor, crate::common::spec(n).with_oversampling(4).unwrap()).unwrap();
    let rec = sim
        .simulate_record(40.0, &mut RecordKey::new(5, 0, 0, 0).rng())
        .unwrap();
    let e: Vec<f64> = rec
        .output
        .iter()
        .zip(&rec.ideal)
        .map(|(a, b)| a - b)
        .collect();
    let s2 = 0.0004 * 4.0 * 1000.0 / 2.0;
    check_var(
        "before, no filter, k = 4",
        mean_var(&e).1,
        s2,
        s2 * (2.0 / (n as f64 - 1.0)).sqrt(),
    );

    let fc = 16.0;
    let sensor = crate::common::sensor75()
        .with_bandwidth(Bandwidth::first_order(fc).unwrap(), Discretization::Exact)
        .with_noise(
            Noise::white_sigma(0.5)
                .unwrap()
                .with_placement(NoisePlacement::BeforeFilter),
        );
    let sim = Simulator::new(sensor, crate::common::spec(n).with_settling_s(1.0).unwrap()).unwrap();
    let clean = Simulator::new(
        crate::common::sensor75()
            .with_bandwidth(Bandwidth::first_order(fc).unwrap(), Discretization::Exact),
        crate::common::spec(n).with_settling_s(1.0).unwrap(),
    )
    .unwrap();
    let rec = sim
        .simulate_record(40.0, &mut RecordKey::new(6, 0, 0, 0).rng())
        .unwrap();
    let rc = clean
        .simulate_record(40.0, &mut RecordKey::new(6, 0, 0, 0).rng())
        .unwrap();
    assert_eq!(
        rec.noisy, rec.filtered,
        "before-filter noise must not add after the filter"
    );
    let e: Vec<f64> = rec
        .filtered
        .iter()
        .zip(&rc.filtered)
        .map(|(a, b)| a - b)
        .collect();
    let a = (-TAU * fc / 1000.0).exp();
    let sy2 = 0.25 * (1.0 - a) / (1.0 + a);
    let se = sy2 * (2.0 / n as f64 * (1.0 + a * a) / (1.0 - a * a)).sqrt();
    check_var("before, first order", mean_var(&e).1, sy2, se);
}

/// Random walk: increments over a fixed lag τ have variance q²τ whatever fs (and
/// k) is, and per-sample increments have variance q²/fs. Increments over
/// disjoint windows are independent with known mean 0, so the mean of squares has
/// standard error q²τ·sqrt(2/n).
#[test]
fn random_walk_statistics_do_not_depend_on_sample_rate() {
    let q = 0.3;
    let tau = 0.1;
    let windows = 4000;
    for (fs, k) in [(100.0, 1u32), (1000.0, 1), (250.0, 4)] {
        let per = (tau * fs) as usize;
        let n = per * windows + 1;
        let sensor =
            crate::common::sensor75().with_noise(Noise::none().with_bias_random_walk(q).unwrap());
        let spec = RecordSpec::new(0.46, 10.0, fs, RecordLength::Samples(n))
            .and_then(|s| s.with_oversampling(k))
            .unwrap();
        let sim = Simulator::new(sensor, spec).unwrap();
        let rec = sim
            .simulate_record(40.0, &mut RecordKey::new(7, 0, 0, 0).rng())
            .unwrap();
        let walk: Vec<f64> = rec
            .output
            .iter()
            .zip(&rec.ideal)
            .map(|(a, b)| a - b)
            .collect();
        assert_eq!(walk[0], 0.0, "the walk starts at 0 at t = 0");
        let ms = (0..windows)
            .map(|w| (walk[(w + 1) * per] - walk[w * per]).powi(2))
            .sum::<f64>()
            / windows as f64;
        let v = q * q * tau;
        check_var(
            &format!("walk over τ at fs = {fs}, k = {k}"),
            ms,
            v,
            v * (2.0 / windows as f64).sqrt(),
        );
        let m1 = walk.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>() / (n - 1) as f64;
        let v1 = q * q / fs;
        check_var(
            &format!("per-sample walk at fs = {fs}"),
            m1,
            v1,
            v1 * (2.0 / (n - 1) as f64).sqrt(),
        );
    }
}

/// Jitter without a filter, k = 1: output − ideal ≈ e = ε·A·ω·cos θs, with
/// mean-square v = σ_t²(2πf·A)²/2 over whole cycles (A the spin amplitude; the
/// neglected second-order term is (2πf σ_t)² ≈ 4e-6 relative). The e are
/// independent with E[e⁴] = 3σ_t⁴(Aω)⁴·mean(cos⁴) = 4.5v², so the mean of
/// squares has standard error v·sqrt(3.5/n).
#[test]
fn jitter_variance_matches_first_order_formula() {
    let n = 100_000;
    let sigma_t = 3e-5;
    let sim = Simulator::new(
        crate::common::sensor75(),
        crate::common::spec(n).with_jitter_s(sigma_t).unwrap(),
    )
    .unwrap();
    let rec = sim
        .simulate_record(238.8, &mut RecordKey::new(8, 0, 0, 0).rng())
        .unwrap();
    let e: Vec<f64> = rec
        .output
        .iter()
        .zip(&rec.ideal)
        .map(|(a, b)| a - b)
        .collect();
    let amp = rec.true_amplitude;
    let v = (sigma_t * TAU * 10.0 * amp).powi(2) / 2.0;
    let ms = e.iter().map(|x| x * x).sum::<f64>() / n as f64;
    check_var("jitter", ms, v, v * (3.5 / n as f64).sqrt());
}
