//! Every inverse map of `magsonde_est::inverse` against an independent computation: the
//! forward map evaluated at the inverted value, a brute-force average, a Monte Carlo, or
//! reference values from SciPy (command quoted at each constant).

use magsonde_est::inverse::*;
use magsonde_est::ols::{FitConfig, fit_line};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

/// Named tolerances of these tests.
mod tol {
    /// Closed-form inverse followed by its forward map: rounding only.
    pub const ROUNDTRIP: f64 = 1e-12;
    /// Root-finding inverses (regula falsi to 1e-12 in the argument) followed by the forward map.
    pub const SOLVED: f64 = 1e-10;
    /// Brute-force midpoint average over 200 000 phases (error O(1/M²) at the kinks).
    pub const BRUTE: f64 = 1e-9;
    /// Simpson quadrature of E[max of N normals] (step σ/6) against scipy.integrate.quad.
    pub const QUAD: f64 = 1e-6;
    /// Noise-bias inverse: σ solved to 1e-9 in ln σ, forward map by the same quadrature.
    pub const NOISE: f64 = 1e-8;
    /// Monte Carlo comparisons: standard errors of the simulated mean.
    pub const MC_SIGMAS: f64 = 4.0;
}

const RATIOS: [f64; 7] = [0.05, 0.3, 0.64, 0.7711, 0.8474, 0.95, 0.999];

#[test]
fn first_order_roundtrip() {
    for r in RATIOS {
        let x = first_order_x(r).unwrap();
        assert!(
            (first_order_gain(x) - r).abs() <= tol::ROUNDTRIP * r,
            "R = {r}"
        );
    }
    assert_eq!(first_order_x(1.0), Some(0.0));
    assert_eq!(first_order_x(1.01), None);
}

#[test]
fn second_order_roundtrip_any_damping() {
    for zeta in [0.2, 0.5, std::f64::consts::FRAC_1_SQRT_2, 1.0, 2.5] {
        for r in RATIOS {
            let x = second_order_x(r, zeta).unwrap();
            let back = second_order_gain(x, zeta);
            assert!(
                (back - r).abs() <= tol::ROUNDTRIP * r,
                "ζ = {zeta}, R = {r}: {back}"
            );
        }
    }
    // Butterworth closed form x = (1/R² − 1)^{1/4}.
    let r: f64 = 0.8474;
    let x = second_order_x(r, std::f64::consts::FRAC_1_SQRT_2).unwrap();
    assert!((x - (1.0 / (r * r) - 1.0).powf(0.25)).abs() <= tol::ROUNDTRIP);
    // Under-damped: R above 1 below the resonance peak, on the low-frequency branch.
    let zeta = 0.3;
    let x = second_order_x(1.2, zeta).unwrap();
    assert!((second_order_gain(x, zeta) - 1.2).abs() <= tol::ROUNDTRIP);
    assert!(x < 1.0);
    let peak = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
    assert_eq!(second_order_x(peak * 1.01, zeta), None);
    assert_eq!(second_order_x(1.1, 1.0), None);
}

#[test]
fn mount_roundtrip() {
    for r in RATIOS {
        for nominal in [30.0, 60.0, 75.0, 85.0] {
            let t = mount_angle_for_ratio(r, nominal);
            assert!((mount_ratio(t, nominal) - r).abs() <= tol::ROUNDTRIP * r);
        }
    }
    // The brief's number for data set 2.
    assert!((mount_angle_for_ratio(0.8474, 75.0) - 72.45).abs() < 0.005);
}

#[test]
fn crest_factor_matches_brute_force_average_over_phase() {
    const M: usize = 200_000;
    for n in [2usize, 3, 4, 5, 6, 8, 13, 32] {
        let (mut smax, mut smin, mut smax2) = (0.0, 0.0, 0.0);
        for j in 0..M {
            let u = (j as f64 + 0.5) / M as f64;
            let s: Vec<f64> = (0..n)
                .map(|k| (2.0 * PI * (k as f64 + u) / n as f64).sin())
                .collect();
            let mx = s.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let mn = s.iter().cloned().fold(f64::INFINITY, f64::min);
            smax += mx;
            smin += mn;
            smax2 += mx * mx;
        }
        let (emax, emin) = (smax / M as f64, smin / M as f64);
        let c = crest_factor_mean(n as f64);
        assert!((emax - c).abs() <= tol::BRUTE, "n = {n}: max {emax} vs {c}");
        assert!(
            (-emin - c).abs() <= tol::BRUTE,
            "n = {n}: min {emin} vs {c}"
        );
        let var = smax2 / M as f64 - emax * emax;
        assert!(
            (var - crest_factor_var(n as f64)).abs() <= 10.0 * tol::BRUTE,
            "n = {n}"
        );
        // Worst phase: crest half-way between samples.
        let worst = (0..n)
            .map(|k| (2.0 * PI * k as f64 / n as f64 + PI / 2.0 + PI / n as f64).sin())
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((worst - crest_factor_worst(n as f64)).abs() <= tol::ROUNDTRIP);
    }
}

#[test]
fn samples_per_cycle_roundtrip() {
    for r in [0.64, 0.7, 0.8474, 0.9, 0.99, 0.99999] {
        let n = samples_per_cycle_mean(r).unwrap();
        assert!((crest_factor_mean(n) - r).abs() <= tol::SOLVED, "R = {r}");
        let n2 = samples_per_cycle_worst(r).unwrap();
        assert!((crest_factor_worst(n2) - r).abs() <= tol::ROUNDTRIP);
        assert!(n2 > n, "the worst phase needs more samples than the mean");
    }
    assert_eq!(samples_per_cycle_mean(0.6), None);
    assert_eq!(samples_per_cycle_mean(1.0), None);
}

/// `E[max of N iid N(0,1)]` from SciPy 1.x (Python 3):
/// `from scipy import integrate, stats; import numpy as np;`
/// `integrate.quad(lambda x: x*n*stats.norm.pdf(x)*stats.norm.cdf(x)**(n-1), -np.inf, np.inf,`
/// `epsabs=1e-14, epsrel=1e-13)[0]`. N = 2 and 3 are also the closed forms 1/√π and 3/(2√π).
const E_MAX_NORMAL: [(usize, f64); 4] = [
    (2, 0.5641895835477563),
    (3, 0.8462843753216345),
    (8, 1.423600306045278),
    (32, 2.069668827928908),
];

#[test]
fn expected_max_of_normals_matches_scipy_and_closed_forms() {
    for (n, e) in E_MAX_NORMAL {
        let got = expected_max_normal(n);
        assert!((got - e).abs() <= tol::QUAD * e, "N = {n}: {got} vs {e}");
    }
    assert!((E_MAX_NORMAL[0].1 - 1.0 / PI.sqrt()).abs() < 1e-15);
    assert!((E_MAX_NORMAL[1].1 - 1.5 / PI.sqrt()).abs() < 1e-15);
}

#[test]
fn expected_half_range_matches_monte_carlo() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(524);
    for (a, sigma, n) in [
        (10.0, 2.0, 32usize),
        (3.0, 1.0, 16),
        (0.0, 1.5, 8),
        (25.0, 0.5, 12),
    ] {
        let reps = 40_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..reps {
            let u: f64 = rand::Rng::random(&mut rng);
            let (mut mx, mut mn) = (f64::NEG_INFINITY, f64::INFINITY);
            for k in 0..n {
                let z: f64 = StandardNormal.sample(&mut rng);
                let y = a * (2.0 * PI * (k as f64 + u) / n as f64).sin() + sigma * z;
                mx = mx.max(y);
                mn = mn.min(y);
            }
            let h = 0.5 * (mx - mn);
            s += h;
            s2 += h * h;
        }
        let m = s / reps as f64;
        let se = ((s2 / reps as f64 - m * m) / reps as f64).sqrt();
        let e = expected_half_range(a, sigma, n);
        assert!(
            (m - e).abs() <= tol::MC_SIGMAS * se,
            "A = {a}, σ = {sigma}, N = {n}: MC {m} ± {se}, quadrature {e}"
        );
    }
}

#[test]
fn noise_sigma_roundtrip_and_monotone() {
    let ctx = InverseContext::arl_mr_524_data_set_2();
    let s = ctx.amplitude_slope / 0.8474;
    let mut prev = 1.0;
    for sigma in [0.1, 0.5, 1.0, 2.0, 4.0, 8.0] {
        let r = noise_slope_ratio(&ctx, s, sigma);
        assert!(r < prev, "ρ(σ) must fall with σ: {r} at σ = {sigma}");
        prev = r;
    }
    for r in [0.8089, 0.8474, 0.95] {
        let sigma = noise_sigma_for_ratio(&ctx, r).unwrap();
        let back = noise_slope_ratio(&ctx, ctx.amplitude_slope / r, sigma);
        assert!(
            (back - r).abs() <= tol::NOISE,
            "R = {r}: σ = {sigma}, back {back}"
        );
    }
    assert_eq!(noise_sigma_for_ratio(&ctx, 1.0), None);
}

/// Forward model of the alignment error with the crate's own OLS (independent of the
/// module's slope helper): exact data at θm + δ, regressors at θm.
fn forward_alignment(ctx: &InverseContext, delta_deg: f64) -> f64 {
    let cfg = FitConfig::default();
    let d = delta_deg.to_radians();
    let (sf1, sf2, b) = (9.76, 30.87, 88.77);
    let c: Vec<f64> = ctx
        .average_angles_deg
        .iter()
        .map(|a| a.to_radians().cos())
        .collect();
    let yc: Vec<f64> = ctx
        .average_angles_deg
        .iter()
        .map(|a| b + sf1 * (a.to_radians() + d).cos())
        .collect();
    let x: Vec<f64> = ctx
        .amplitude_angles_deg
        .iter()
        .map(|a| a.to_radians().sin().abs())
        .collect();
    let ys: Vec<f64> = ctx
        .amplitude_angles_deg
        .iter()
        .map(|a| sf2 * (a.to_radians() + d).sin().abs())
        .collect();
    let avg = fit_line(&c, &yc, &cfg).unwrap();
    let amp = fit_line(&x, &ys, &cfg).unwrap();
    (amp.params[1] / sf2) / (avg.params[1] / sf1)
}

#[test]
fn alignment_matches_forward_ols_and_recovers_ratio() {
    for ctx in [
        InverseContext::arl_mr_524_data_set_2(),
        InverseContext::arl_mr_524_data_set_4(),
    ] {
        for d in [-12.0, -5.0, -0.7, 0.3, 4.0, 15.0] {
            let a = alignment_ratio(&ctx, d);
            let f = forward_alignment(&ctx, d);
            assert!(
                (a - f).abs() <= tol::ROUNDTRIP * f.abs().max(1.0),
                "δ = {d}: {a} vs {f}"
            );
        }
        assert!((alignment_ratio(&ctx, 0.0) - 1.0).abs() <= tol::ROUNDTRIP);
        for r in [0.8474, 0.8140] {
            let d = alignment_for_ratio(&ctx, r).expect("a root exists within ±20°");
            assert!(
                (forward_alignment(&ctx, d) - r).abs() <= tol::SOLVED,
                "R = {r}"
            );
        }
    }
}

#[test]
fn fractional_cycle_error_is_zero_mean_over_phase() {
    const M: usize = 10_000;
    for cycles in [1.3, 4.75, 10.1] {
        let mean: f64 = (0..M)
            .map(|j| fractional_cycle_error(20.0, cycles, 2.0 * PI * (j as f64 + 0.5) / M as f64))
            .sum::<f64>()
            / M as f64;
        assert!(mean.abs() <= tol::BRUTE, "cycles = {cycles}: mean {mean}");
        // Against a direct average of the sinusoid over the window (fine trapezoid).
        let phase: f64 = 0.9;
        let k = 200_000;
        let t_end = cycles;
        let h = t_end / k as f64;
        let mut s = 0.0;
        for i in 0..=k {
            let w = if i == 0 || i == k { 0.5 } else { 1.0 };
            s += w * (2.0 * PI * i as f64 * h + phase).sin();
        }
        let direct = 20.0 * s * h / t_end;
        let got = fractional_cycle_error(20.0, cycles, phase);
        assert!(
            (direct - got).abs() <= 1e-8,
            "cycles = {cycles}: {direct} vs {got}"
        );
        assert!(got.abs() <= 20.0 / (PI * cycles) + 1e-12);
    }
}

#[test]
fn quantization_bound_is_attained_by_a_worst_case_rounding() {
    // Adversarial ±LSB/2 errors with the sign of (xᵢ − x̄) move the amplitude slope by exactly
    // (LSB/2)·Σ|xᵢ − x̄|/Sxx: check the amplitude term against that forward computation.
    let ctx = InverseContext::arl_mr_524_data_set_2();
    let x: Vec<f64> = ctx
        .amplitude_angles_deg
        .iter()
        .map(|a| a.to_radians().sin().abs())
        .collect();
    let m = x.iter().sum::<f64>() / x.len() as f64;
    let s = 30.0;
    let y: Vec<f64> = x.iter().map(|v| s * v + 0.5 * (v - m).signum()).collect();
    let cfg = FitConfig::default();
    let fit = fit_line(&x, &y, &cfg).unwrap();
    let ds = fit.params[1] - s;
    let (_, k) = quantization_ratio_bound(&ctx);
    let x_max = x.iter().cloned().fold(0.0, f64::max);
    let predicted = ctx.lsb / 2.0 * k / x_max;
    assert!(
        (ds - predicted).abs() <= tol::ROUNDTRIP * predicted,
        "{ds} vs {predicted}"
    );
}
