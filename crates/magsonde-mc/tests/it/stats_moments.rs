//! Moments (Welford / Chan et al.) against two-pass and exact references.

use crate::stats_common::{close, normals, tol};
use magsonde_mc::stats::Moments;

const DATA: [f64; 11] = [3.2, -1.5, 7.0, 0.25, 2.5, 9.75, -4.0, 1.0, 5.5, 2.5, 8.125];

fn from_slice(xs: &[f64]) -> Moments {
    let mut m = Moments::new();
    for &x in xs {
        m.push(x);
    }
    m
}

fn two_pass(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var)
}

#[test]
fn fixed_data_matches_numpy_and_two_pass() {
    // numpy 2.4: np.mean(DATA) = 3.1204545454545456,
    // np.var(DATA, ddof=1) = 17.52710227272727; the exact rational variance
    // of these doubles (Python fractions) is 17.527102272727273.
    let m = from_slice(&DATA);
    assert_eq!(m.count(), 11);
    assert!(close(m.mean().unwrap(), 3.1204545454545456, tol::EXACT_REL));
    assert!(close(
        m.variance().unwrap(),
        17.527102272727273,
        tol::EXACT_REL
    ));
    assert!(close(m.sd().unwrap(), 4.186538220621815, tol::EXACT_REL));
    let (mean, var) = two_pass(&DATA);
    assert!(close(m.mean().unwrap(), mean, tol::EXACT_REL));
    assert!(close(m.variance().unwrap(), var, tol::EXACT_REL));
    assert!(close(
        m.population_variance().unwrap(),
        var * 10.0 / 11.0,
        tol::EXACT_REL
    ));
    assert!(close(
        m.sem().unwrap(),
        var.sqrt() / 11f64.sqrt(),
        tol::EXACT_REL
    ));
}

#[test]
fn large_offset_is_stable() {
    // x_i = 1e9 + ((7919 i) mod 1000)/1000, i < 10⁴. Exact mean and variance
    // of these doubles computed with Python's fractions.Fraction:
    // mean 1000000000.4995, variance 0.08334158416032457.
    let xs: Vec<f64> = (0..10_000u64)
        .map(|i| 1e9 + ((i * 7919) % 1000) as f64 / 1000.0)
        .collect();
    let m = from_slice(&xs);
    assert!(close(m.mean().unwrap(), 1000000000.4995, tol::EXACT_REL));
    assert!(close(
        m.variance().unwrap(),
        0.08334158416032457,
        tol::OFFSET_REL
    ));
    // The textbook one-pass formula fails here; this shows the test can fail.
    let n = xs.len() as f64;
    let naive = (xs.iter().map(|x| x * x).sum::<f64>() - n * m.mean().unwrap().powi(2)) / (n - 1.0);
    assert!(!close(naive, 0.08334158416032457, tol::OFFSET_REL));
}

#[test]
fn merge_in_any_split_equals_single_pass() {
    let xs = normals(7, 1000, 5.0, 2.0);
    let single = from_slice(&xs);
    for split in [0usize, 1, 2, 17, 333, 500, 999, 1000] {
        let mut a = from_slice(&xs[..split]);
        let b = from_slice(&xs[split..]);
        a.merge(&b);
        assert_eq!(a.count(), 1000);
        assert!(
            close(a.mean().unwrap(), single.mean().unwrap(), tol::MERGE_REL),
            "split {split}"
        );
        assert!(close(
            a.variance().unwrap(),
            single.variance().unwrap(),
            tol::MERGE_REL
        ));
    }
    // Many chunks of different sizes, merged in order.
    for chunk in [1usize, 3, 64, 250] {
        let mut total = Moments::new();
        for c in xs.chunks(chunk) {
            total.merge(&from_slice(c));
        }
        assert!(close(
            total.mean().unwrap(),
            single.mean().unwrap(),
            tol::MERGE_REL
        ));
        assert!(close(
            total.variance().unwrap(),
            single.variance().unwrap(),
            tol::MERGE_REL
        ));
    }
}

#[test]
fn same_order_gives_identical_bits() {
    let xs = normals(11, 5000, -3.0, 0.5);
    let run = || {
        let mut total = Moments::new();
        for c in xs.chunks(128) {
            total.merge(&from_slice(c));
        }
        total
    };
    let (a, b) = (run(), run());
    assert_eq!(a.mean().unwrap().to_bits(), b.mean().unwrap().to_bits());
    assert_eq!(
        a.variance().unwrap().to_bits(),
        b.variance().unwrap().to_bits()
    );
}

#[test]
fn undefined_statistics_are_none() {
    let empty = Moments::new();
    assert_eq!(
        (empty.mean(), empty.variance(), empty.sd(), empty.sem()),
        (None, None, None, None)
    );
    assert_eq!(empty.population_variance(), None);
    let one = from_slice(&[4.0]);
    assert_eq!(one.mean(), Some(4.0));
    assert_eq!(one.population_variance(), Some(0.0));
    assert_eq!((one.variance(), one.sd(), one.sem()), (None, None, None));
}

#[test]
fn non_finite_values_are_rejected_and_counted() {
    let m = from_slice(&[1.0, f64::NAN, 2.0, f64::INFINITY, 3.0, f64::NEG_INFINITY]);
    assert_eq!(m.count(), 3);
    assert_eq!(m.rejected(), 3);
    assert_eq!(m.mean(), Some(2.0));
    assert_eq!(m.variance(), Some(1.0));
}

#[test]
fn overflow_gives_none_not_infinity() {
    let m = from_slice(&[1e300, -1e300, 1e300]);
    assert!(m.mean().is_some_and(f64::is_finite));
    assert_eq!(m.variance(), None);
}
