//! Quantiles: exact type 7 against numpy, and the sketch's guaranteed
//! accuracy against exact sorted quantiles and statrs normal quantiles.

use crate::stats_common::{normals, tol};
use magsonde_mc::stats::{QuantileConfig, QuantileSketch, StatsError, quantile_type7};
use statrs::distribution::{ContinuousCDF, Normal};

const DATA: [f64; 11] = [3.2, -1.5, 7.0, 0.25, 2.5, 9.75, -4.0, 1.0, 5.5, 2.5, 8.125];
const PS: [f64; 10] = [0.0, 0.025, 0.1, 0.25, 1.0 / 3.0, 0.5, 0.75, 0.9, 0.975, 1.0];
// numpy 2.4.6: [np.quantile(DATA, p, method="linear") for p in PS]
const NUMPY_11: [f64; 10] = [
    -4.0,
    -3.375,
    -1.5,
    0.625,
    1.4999999999999996,
    2.5,
    6.25,
    8.125,
    9.34375,
    9.75,
];
// numpy 2.4.6: [np.quantile([1.0, 2.0], p) for p in PS]
const NUMPY_2: [f64; 10] = [
    1.0,
    1.025,
    1.1,
    1.25,
    1.3333333333333333,
    1.5,
    1.75,
    1.9,
    1.975,
    2.0,
];

fn sorted(xs: &[f64]) -> Vec<f64> {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    v
}

fn sketch(xs: &[f64], capacity: usize) -> QuantileSketch {
    let mut s = QuantileSketch::new(QuantileConfig { capacity }).unwrap();
    for &x in xs {
        s.push(x);
    }
    s
}

#[test]
fn type7_matches_numpy_bit_for_bit() {
    let s = sorted(&DATA);
    for (p, want) in PS.iter().zip(NUMPY_11) {
        assert_eq!(quantile_type7(&s, *p).unwrap(), Some(want), "p = {p}");
    }
    for (p, want) in PS.iter().zip(NUMPY_2) {
        assert_eq!(
            quantile_type7(&[1.0, 2.0], *p).unwrap(),
            Some(want),
            "p = {p}"
        );
    }
    assert_eq!(quantile_type7(&[42.0], 0.3).unwrap(), Some(42.0));
    assert_eq!(quantile_type7(&[], 0.3).unwrap(), None);
}

#[test]
fn invalid_probability_is_an_error() {
    for p in [-0.1, 1.5, f64::NAN] {
        assert!(matches!(
            quantile_type7(&[1.0], p),
            Err(StatsError::InvalidProbability(_))
        ));
        assert!(sketch(&DATA, 16).quantile(p).is_err());
    }
}

#[test]
fn invalid_capacity_is_an_error() {
    for capacity in [0usize, 1, 3, 101] {
        assert_eq!(
            QuantileSketch::new(QuantileConfig { capacity }).unwrap_err(),
            StatsError::InvalidCapacity(capacity)
        );
    }
}

#[test]
fn exact_path_matches_numpy_and_sorted_type7() {
    let s = sketch(&DATA, 16);
    assert!(s.is_exact());
    assert_eq!(s.rank_error_fraction(), 0.0);
    let got = s.quantiles(&PS).unwrap();
    for (g, want) in got.iter().zip(NUMPY_11) {
        assert_eq!(*g, Some(want));
    }
    // Larger data, still exact (n = capacity − 1, no compaction).
    let xs = normals(3, 4095, 0.0, 1.0);
    let s = sketch(&xs, 4096);
    assert!(s.is_exact());
    let ref_sorted = sorted(&xs);
    for p in PS {
        assert_eq!(
            s.quantile(p).unwrap(),
            quantile_type7(&ref_sorted, p).unwrap()
        );
    }
}

/// The documented guarantee: the estimate lies between the exact order
/// statistics x₍ⱼ₋E₎ and x₍ⱼ₊₁₊E₎, j = ⌊(n − 1)p⌋.
fn assert_within_rank_bound(s: &QuantileSketch, exact_sorted: &[f64], p: f64) {
    let n = exact_sorted.len() as u64;
    let e = s.rank_error();
    let j = ((n - 1) as f64 * p).floor() as u64;
    let lo = exact_sorted[j.saturating_sub(e) as usize];
    let hi = exact_sorted[(j + 1 + e).min(n - 1) as usize];
    let q = s.quantile(p).unwrap().unwrap();
    assert!(
        lo <= q && q <= hi,
        "p = {p}: {q} not in [{lo}, {hi}] (E = {e})"
    );
}

#[test]
fn sketch_path_within_its_rank_bound_on_many_shapes() {
    let ps = [0.0, 0.001, 0.025, 0.1, 0.5, 0.9, 0.975, 0.999, 1.0];
    let normal = normals(21, 50_000, 10.0, 3.0);
    let ascending: Vec<f64> = (0..50_000).map(f64::from).collect();
    let descending: Vec<f64> = ascending.iter().rev().copied().collect();
    let ties: Vec<f64> = (0..50_000).map(|i| f64::from(i % 7)).collect();
    let heavy: Vec<f64> = normal.iter().map(|x| (x - 10.0).powi(3)).collect();
    for data in [&normal, &ascending, &descending, &ties, &heavy] {
        for capacity in [64usize, 1024] {
            let s = sketch(data, capacity);
            assert!(!s.is_exact());
            assert_eq!(s.count(), 50_000);
            let exact = sorted(data);
            for p in ps {
                assert_within_rank_bound(&s, &exact, p);
            }
        }
    }
}

#[test]
fn million_normal_draws_default_capacity() {
    // 10⁶ seeded N(5, 2²) draws with the default capacity 2¹⁵.
    let (mu, sigma) = (5.0, 2.0);
    let xs = normals(2024, 1_000_000, mu, sigma);
    let s = sketch(&xs, QuantileConfig::default().capacity);
    // Documented accuracy and memory at 10⁶ values: E = 98, 5 levels,
    // ≤ 1.25 MiB (so a dozen quantities use < 16 MiB of the 64 MiB budget).
    assert_eq!(s.rank_error(), 98);
    assert_eq!(s.levels(), 5);
    assert!(
        s.memory_bytes() <= 5 * 32_768 * 8,
        "{} bytes",
        s.memory_bytes()
    );
    let exact = sorted(&xs);
    let normal = Normal::new(mu, sigma).unwrap();
    let n = xs.len() as f64;
    for p in [0.025, 0.5, 0.975] {
        assert_within_rank_bound(&s, &exact, p);
        // Against the population quantile (statrs): sampling error of the
        // sample quantile is √(p(1−p)/n)/f(q); the rank error adds E/n/f(q).
        let q = normal.inverse_cdf(p);
        let f = (-0.5 * ((q - mu) / sigma).powi(2)).exp() / (sigma * std::f64::consts::TAU.sqrt());
        let se = (p * (1.0 - p) / n).sqrt() / f;
        let allowed = tol::MC_SIGMAS * se + s.rank_error_fraction() / f;
        let got = s.quantile(p).unwrap().unwrap();
        assert!(
            (got - q).abs() <= allowed,
            "p = {p}: {got} vs {q} ± {allowed}"
        );
    }
}

#[test]
fn merging_exact_chunks_equals_sequential_pushes() {
    let xs = normals(5, 20_000, 0.0, 1.0);
    let single = sketch(&xs, 1024);
    for chunk in [1usize, 100, 1000, 1024] {
        let mut total = QuantileSketch::new(QuantileConfig { capacity: 1024 }).unwrap();
        for c in xs.chunks(chunk) {
            total.merge(&sketch(c, 1024));
        }
        assert_eq!(total, single, "chunk {chunk}");
    }
}

#[test]
fn merging_compacted_chunks_is_deterministic_and_bounded() {
    let xs = normals(6, 30_000, 1.0, 1.0);
    let run = || {
        let mut total = QuantileSketch::new(QuantileConfig { capacity: 256 }).unwrap();
        for c in xs.chunks(5000) {
            total.merge(&sketch(c, 256));
        }
        total
    };
    let (a, b) = (run(), run());
    assert_eq!(a, b);
    assert_eq!(a.count(), 30_000);
    let exact = sorted(&xs);
    for p in [0.0, 0.025, 0.5, 0.975, 1.0] {
        assert_eq!(
            a.quantile(p).unwrap().unwrap().to_bits(),
            b.quantile(p).unwrap().unwrap().to_bits()
        );
        assert_within_rank_bound(&a, &exact, p);
    }
}

#[test]
fn non_finite_values_are_not_stored() {
    let s = sketch(&[2.0, f64::NAN, 1.0, f64::INFINITY, 3.0], 16);
    assert_eq!((s.count(), s.rejected()), (3, 2));
    assert_eq!(s.quantile(0.5).unwrap(), Some(2.0));
    assert_eq!(s.quantile(1.0).unwrap(), Some(3.0));
    let empty = sketch(&[f64::NAN], 16);
    assert_eq!(empty.quantile(0.5).unwrap(), None);
}
