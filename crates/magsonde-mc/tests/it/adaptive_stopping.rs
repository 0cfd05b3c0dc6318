//! JCGM 101:2008 §7.9 adaptive stopping on seeded normal draws.

use crate::stats_common::{close, normals, tol};
use magsonde_mc::adaptive::{
    AdaptiveConfig, AdaptiveError, AdaptiveStopper, Decision, StopReason, Tolerance,
    gum_block_size, numerical_tolerance,
};
use magsonde_mc::stats::{QuantileConfig, QuantityAccumulator, quantile_type7};

#[test]
fn numerical_tolerance_follows_jcgm_101_7_9_2() {
    // (z, n_dig, δ): z = c × 10^ℓ with c an n_dig-digit integer, δ = ½ 10^ℓ.
    let cases = [
        (0.0123, 2, 0.0005), // JCGM 101 §7.9.2: 12 × 10⁻³
        (0.0123, 1, 0.005),  // 1 × 10⁻²
        (0.0123, 3, 0.00005),
        (0.0996, 2, 0.005), // rounds to 10 × 10⁻², not 99.6 × 10⁻³
        (1.02e2, 3, 0.5),   // 102 × 10⁰
        (1000.0, 2, 50.0),  // 10 × 10²
        (1.0, 1, 0.5),
        (0.001, 1, 0.0005),
        (-0.0123, 2, 0.0005),
        (0.0, 2, 0.0),
    ];
    for (z, n, want) in cases {
        let got = numerical_tolerance(z, n).unwrap();
        assert!(
            close(got, want, tol::ARITH_REL),
            "z = {z}, n_dig = {n}: {got} vs {want}"
        );
    }
    assert_eq!(numerical_tolerance(0.0123, 2).unwrap(), 0.0005);
    assert_eq!(
        numerical_tolerance(1.0, 0),
        Err(AdaptiveError::InvalidDigits(0))
    );
    assert!(numerical_tolerance(f64::NAN, 2).is_err());
}

#[test]
fn block_size_follows_jcgm_101() {
    // M = max(J, 10⁴), J = ⌈100/(1 − p)⌉.
    for (p, m) in [
        (0.95, 10_000),
        (0.99, 10_000),
        (0.995, 20_000),
        (0.999, 100_000),
        (0.5, 10_000),
    ] {
        assert_eq!(gum_block_size(p).unwrap(), m, "p = {p}");
    }
    for p in [0.0, 1.0, -0.5, f64::NAN] {
        assert!(gum_block_size(p).is_err());
    }
}

/// Block statistics as JCGM 101 §7.9.4 e: mean, sd, 2.5 % and 97.5 %
/// quantiles, computed here by two-pass formulas on the stored values.
fn block_stats(xs: &[f64]) -> [f64; 4] {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let mut s = xs.to_vec();
    s.sort_by(f64::total_cmp);
    let lo = quantile_type7(&s, 0.025).unwrap().unwrap();
    let hi = quantile_type7(&s, 0.975).unwrap().unwrap();
    [mean, sd, lo, hi]
}

/// 2 s/√h of h values (two-pass).
fn two_s(values: &[f64]) -> f64 {
    let h = values.len() as f64;
    let m = values.iter().sum::<f64>() / h;
    let s = (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (h - 1.0)).sqrt();
    2.0 * s / h.sqrt()
}

struct Run {
    blocks: usize,
    reason: StopReason,
    totals_n: u64,
}

/// Run the stopper on N(μ, σ²) quantities (one seed stream per quantity),
/// checking after every block that the decision equals the test's own
/// evaluation of 2 s/√h ≤ δ for every monitored statistic.
fn run(specs: &[(f64, f64)], tolerances: Vec<Tolerance>, block: usize, max_blocks: usize) -> Run {
    let config = AdaptiveConfig {
        block_size: block,
        max_blocks,
        ..AdaptiveConfig::uniform(specs.len(), Tolerance::Absolute(1.0))
    };
    let config = AdaptiveConfig {
        tolerances: tolerances.clone(),
        ..config
    };
    let mut stopper = AdaptiveStopper::new(config).unwrap();
    let mut history: Vec<Vec<[f64; 4]>> = vec![Vec::new(); specs.len()];
    let mut all: Vec<Vec<f64>> = vec![Vec::new(); specs.len()];
    for h in 1..=max_blocks {
        let mut accs = Vec::new();
        for (q, &(mu, sigma)) in specs.iter().enumerate() {
            let xs = normals(1000 * q as u64 + h as u64, block, mu, sigma);
            let mut acc = QuantityAccumulator::new(Some(mu), QuantileConfig::default()).unwrap();
            for &x in &xs {
                acc.push(x, None);
            }
            history[q].push(block_stats(&xs));
            all[q].extend_from_slice(&xs);
            accs.push(acc);
        }
        let decision = stopper.push_block(&accs).unwrap();
        let stability = stopper.stability();
        let mut all_stable = h >= 2;
        for (q, t) in tolerances.iter().enumerate() {
            let delta = match *t {
                Tolerance::Absolute(d) => d,
                Tolerance::SignificantDigits(n) => {
                    numerical_tolerance(block_stats(&all[q])[1], n).unwrap()
                }
            };
            if h < 2 {
                assert!(!stability[q].stabilized);
                continue;
            }
            let got = [
                stability[q].two_s_mean.unwrap(),
                stability[q].two_s_sd.unwrap(),
                stability[q].two_s_low.unwrap(),
                stability[q].two_s_high.unwrap(),
            ];
            for (k, g) in got.iter().enumerate() {
                let column: Vec<f64> = history[q].iter().map(|b| b[k]).collect();
                let scale = column.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let want = two_s(&column);
                assert!(
                    (g - want).abs() <= tol::MERGE_REL * want + tol::SCALE_REL * scale,
                    "h = {h}, q = {q}, stat {k}: {g} vs {want}"
                );
            }
            assert!(close(stability[q].delta.unwrap(), delta, tol::ARITH_REL));
            let stable = got.iter().all(|g| *g <= delta);
            assert_eq!(stability[q].stabilized, stable, "h = {h}, q = {q}");
            all_stable &= stable;
        }
        match decision {
            Decision::Continue => assert!(!all_stable && h < max_blocks),
            Decision::Stop(reason) => {
                assert_eq!(reason == StopReason::Stabilized, all_stable);
                assert_eq!(stopper.trials(), (h * block) as u64);
                return Run {
                    blocks: h,
                    reason,
                    totals_n: stopper
                        .totals()
                        .iter()
                        .map(QuantityAccumulator::count)
                        .sum(),
                };
            }
        }
    }
    unreachable!("the stopper must stop by max_blocks");
}

#[test]
fn stops_when_stable_and_tighter_delta_needs_more_blocks() {
    let loose = run(&[(0.0, 1.0)], vec![Tolerance::Absolute(0.08)], 1000, 500);
    let tight = run(&[(0.0, 1.0)], vec![Tolerance::Absolute(0.03)], 1000, 500);
    assert_eq!(loose.reason, StopReason::Stabilized);
    assert_eq!(tight.reason, StopReason::Stabilized);
    assert!(
        tight.blocks > loose.blocks,
        "{} vs {}",
        tight.blocks,
        loose.blocks
    );
    // Expected h ≈ (2 σ_z/δ)², with σ_z of the 2.5 % quantile of a block of
    // 1000 ≈ √(0.025·0.975/1000)/φ(1.96) = 0.0845: h ≈ 4.5 (δ = 0.08) and
    // ≈ 32 (δ = 0.03); allow a wide band around the latter.
    assert!((10..=100).contains(&tight.blocks), "{}", tight.blocks);
    assert_eq!(tight.totals_n, (tight.blocks * 1000) as u64);
}

#[test]
fn significant_digits_tolerance_and_several_quantities() {
    // σ = 1 with n_dig = 2: u ≈ 1.0 = 10 × 10⁻¹, δ = 0.05. The second
    // quantity (σ = 0.01, δ from its own u ≈ 0.010) scales the same way.
    let r = run(
        &[(5.0, 1.0), (82.0, 0.01)],
        vec![
            Tolerance::SignificantDigits(2),
            Tolerance::SignificantDigits(2),
        ],
        1000,
        500,
    );
    assert_eq!(r.reason, StopReason::Stabilized);
    assert!(r.blocks >= 2);
    // Mixed: a tight absolute δ on a wide quantity dominates.
    let mixed = run(
        &[(0.0, 0.01), (0.0, 1.0)],
        vec![Tolerance::Absolute(0.01), Tolerance::Absolute(0.04)],
        1000,
        500,
    );
    let alone = run(&[(0.0, 0.01)], vec![Tolerance::Absolute(0.01)], 1000, 500);
    assert!(mixed.blocks > alone.blocks);
}

#[test]
fn max_blocks_ends_an_unstable_run() {
    let r = run(&[(0.0, 1.0)], vec![Tolerance::Absolute(1e-6)], 500, 5);
    assert_eq!(r.reason, StopReason::MaxBlocks);
    assert_eq!(r.blocks, 5);
}

#[test]
fn constant_quantity_stabilizes_at_two_blocks_with_zero_delta() {
    let mut stopper = AdaptiveStopper::new(AdaptiveConfig {
        block_size: 10,
        ..AdaptiveConfig::uniform(1, Tolerance::SignificantDigits(2))
    })
    .unwrap();
    let block = || {
        let mut acc = QuantityAccumulator::new(Some(3.0), QuantileConfig::default()).unwrap();
        for _ in 0..10 {
            acc.push(3.0, None);
        }
        vec![acc]
    };
    assert_eq!(stopper.push_block(&block()).unwrap(), Decision::Continue);
    assert_eq!(
        stopper.push_block(&block()).unwrap(),
        Decision::Stop(StopReason::Stabilized)
    );
    assert_eq!(stopper.stability()[0].delta, Some(0.0));
    assert_eq!(
        stopper.push_block(&block()),
        Err(AdaptiveError::AlreadyStopped)
    );
}

#[test]
fn failed_block_keeps_quantity_unstable() {
    let mut stopper = AdaptiveStopper::new(AdaptiveConfig {
        block_size: 10,
        max_blocks: 3,
        ..AdaptiveConfig::uniform(1, Tolerance::Absolute(1.0))
    })
    .unwrap();
    let mut bad = QuantityAccumulator::new(None, QuantileConfig::default()).unwrap();
    for _ in 0..10 {
        bad.push(f64::NAN, None);
    }
    let mut good = QuantityAccumulator::new(None, QuantileConfig::default()).unwrap();
    for i in 0..10 {
        good.push(f64::from(i), None);
    }
    assert_eq!(
        stopper.push_block(std::slice::from_ref(&bad)).unwrap(),
        Decision::Continue
    );
    assert_eq!(
        stopper.push_block(std::slice::from_ref(&good)).unwrap(),
        Decision::Continue
    );
    assert_eq!(
        stopper.push_block(std::slice::from_ref(&good)).unwrap(),
        Decision::Stop(StopReason::MaxBlocks)
    );
    assert_eq!(stopper.totals()[0].failed(), 10);
    assert_eq!(stopper.totals()[0].count(), 20);
}

#[test]
fn configuration_and_block_errors() {
    let base = AdaptiveConfig::uniform(1, Tolerance::Absolute(0.1));
    let bad = [
        (
            AdaptiveConfig {
                block_size: 1,
                ..base.clone()
            },
            AdaptiveError::InvalidBlockSize(1),
        ),
        (
            AdaptiveConfig {
                max_blocks: 1,
                ..base.clone()
            },
            AdaptiveError::InvalidMaxBlocks(1),
        ),
        (
            AdaptiveConfig {
                coverage_probability: 1.0,
                ..base.clone()
            },
            AdaptiveError::InvalidProbability(1.0),
        ),
        (
            AdaptiveConfig {
                tolerances: vec![],
                ..base.clone()
            },
            AdaptiveError::NoQuantities,
        ),
        (
            AdaptiveConfig {
                tolerances: vec![Tolerance::Absolute(-1.0)],
                ..base.clone()
            },
            AdaptiveError::InvalidTolerance(-1.0),
        ),
        (
            AdaptiveConfig {
                tolerances: vec![Tolerance::SignificantDigits(0)],
                ..base.clone()
            },
            AdaptiveError::InvalidDigits(0),
        ),
    ];
    for (config, err) in bad {
        assert_eq!(AdaptiveStopper::new(config).unwrap_err(), err);
    }
    let mut stopper = AdaptiveStopper::new(AdaptiveConfig {
        block_size: 4,
        ..base
    })
    .unwrap();
    let mut acc = QuantityAccumulator::new(None, QuantileConfig::default()).unwrap();
    for x in [1.0, 2.0, 3.0] {
        acc.push(x, None);
    }
    assert_eq!(
        stopper.push_block(std::slice::from_ref(&acc)),
        Err(AdaptiveError::BlockSize {
            quantity: 0,
            expected: 4,
            found: 3
        })
    );
    assert_eq!(
        stopper.push_block(&[]),
        Err(AdaptiveError::QuantityCount {
            expected: 1,
            found: 0
        })
    );
}
