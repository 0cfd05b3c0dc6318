//! Coverage counting on hand-made intervals, and the per-quantity
//! accumulator's summary.

use crate::stats_common::{close, normals, tol};
use magsonde_mc::stats::{
    Coverage, Interval, QuantileConfig, QuantityAccumulator, StatsError, quantile_type7,
};

#[test]
fn coverage_counts_hand_made_intervals() {
    let truth = 1.0;
    // (interval, valid, contains truth)
    let cases = [
        (Interval::new(0.0, 2.0), true, true),
        (Interval::new(1.0, 2.0), true, true), // truth on the lower end
        (Interval::new(0.0, 1.0), true, true), // truth on the upper end
        (Interval::new(1.0, 1.0), true, true), // degenerate, equal to truth
        (Interval::new(1.5, 2.0), true, false), // above
        (Interval::new(-3.0, 0.999), true, false), // below
        (Interval::new(2.0, 0.0), false, false), // reversed
        (Interval::new(f64::NAN, 2.0), false, false),
        (Interval::new(0.0, f64::INFINITY), false, false),
    ];
    let mut c = Coverage::new();
    for (iv, valid, contains) in cases {
        assert_eq!(iv.is_valid(), valid, "{iv:?}");
        if valid {
            assert_eq!(iv.contains(truth), contains, "{iv:?}");
        }
        c.push(iv, truth);
    }
    assert_eq!((c.trials(), c.hits(), c.invalid()), (6, 4, 3));
    let p = 4.0 / 6.0;
    assert_eq!(c.fraction(), Some(p));
    assert!(close(
        c.standard_error().unwrap(),
        (p * (1.0 - p) / 6.0).sqrt(),
        tol::EXACT_REL
    ));
    // Merging is plain integer addition.
    let mut twice = c;
    twice.merge(&c);
    assert_eq!((twice.trials(), twice.hits(), twice.invalid()), (12, 8, 6));
    assert_eq!(Coverage::new().fraction(), None);
    assert_eq!(Coverage::new().standard_error(), None);
}

#[test]
fn accumulator_summary_matches_direct_formulas() {
    let truth = 2.0;
    let xs = normals(99, 2001, 2.1, 0.3);
    let mut acc = QuantityAccumulator::new(Some(truth), QuantileConfig::default()).unwrap();
    let half = 0.3 * 1.96;
    for &x in &xs {
        acc.push(x, Some(Interval::new(x - half, x + half)));
    }
    let s = acc.summary();
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let rmse = (xs.iter().map(|x| (x - truth).powi(2)).sum::<f64>() / n).sqrt();
    let hits = xs.iter().filter(|x| (*x - truth).abs() <= half).count() as f64;
    let mut sorted = xs.clone();
    sorted.sort_by(f64::total_cmp);
    assert_eq!((s.n, s.n_failed, s.coverage_n), (2001, 0, 2001));
    assert!(close(s.mean.unwrap(), mean, tol::EXACT_REL));
    assert!(close(s.sd.unwrap(), var.sqrt(), tol::EXACT_REL));
    assert!(close(s.bias.unwrap(), mean - truth, 1e-12));
    assert!(close(s.rmse.unwrap(), rmse, tol::EXACT_REL));
    assert!(close(
        s.mc_se_mean.unwrap(),
        var.sqrt() / n.sqrt(),
        tol::EXACT_REL
    ));
    assert_eq!(s.q025, quantile_type7(&sorted, 0.025).unwrap());
    assert_eq!(s.q50, quantile_type7(&sorted, 0.5).unwrap());
    assert_eq!(s.q975, quantile_type7(&sorted, 0.975).unwrap());
    assert_eq!(s.quantile_rank_error, Some(0.0));
    assert_eq!(s.coverage, Some(hits / n));
}

#[test]
fn failed_trials_are_counted_and_never_nan() {
    let mut acc = QuantityAccumulator::new(Some(0.0), QuantileConfig::default()).unwrap();
    acc.push(f64::NAN, Some(Interval::new(-1.0, 1.0)));
    acc.push(f64::INFINITY, None);
    acc.push_failed();
    let s = acc.summary();
    assert_eq!((s.n, s.n_failed, acc.trials()), (0, 3, 3));
    assert_eq!(
        (s.mean, s.sd, s.bias, s.rmse, s.mc_se_mean),
        (None, None, None, None, None)
    );
    assert_eq!(
        (s.q025, s.q50, s.q975, s.coverage, s.coverage_se),
        (None, None, None, None, None)
    );
    acc.push(0.5, Some(Interval::new(0.0, 1.0)));
    let s = acc.summary();
    assert_eq!((s.n, s.n_failed), (1, 3));
    assert_eq!(
        (s.mean, s.bias, s.rmse, s.sd),
        (Some(0.5), Some(0.5), Some(0.5), None)
    );
    assert_eq!((s.coverage, s.coverage_n), (Some(1.0), 1));
}

#[test]
fn unknown_truth_leaves_truth_dependent_fields_undefined() {
    let mut acc = QuantityAccumulator::new(None, QuantileConfig::default()).unwrap();
    for x in [1.0, 2.0, 3.0] {
        acc.push(x, Some(Interval::new(0.0, 4.0)));
    }
    let s = acc.summary();
    assert_eq!((s.mean, s.sd), (Some(2.0), Some(1.0)));
    assert_eq!(
        (s.bias, s.rmse, s.coverage, s.coverage_n),
        (None, None, None, 0)
    );
}

#[test]
fn constructor_and_merge_errors() {
    assert_eq!(
        QuantityAccumulator::new(Some(f64::NAN), QuantileConfig::default())
            .unwrap_err()
            .to_string(),
        StatsError::NonFiniteTruth(f64::NAN).to_string()
    );
    assert!(QuantityAccumulator::new(None, QuantileConfig { capacity: 3 }).is_err());
    let mut a = QuantityAccumulator::new(Some(1.0), QuantileConfig::default()).unwrap();
    let b = QuantityAccumulator::new(Some(2.0), QuantileConfig::default()).unwrap();
    assert!(matches!(a.merge(&b), Err(StatsError::TruthMismatch { .. })));
}

#[test]
fn chunked_accumulation_is_deterministic_and_matches_single_pass() {
    let xs = normals(4, 10_000, 82.0, 0.5);
    let run = |chunk: usize| {
        let mut total = QuantityAccumulator::new(Some(82.0), QuantileConfig::default()).unwrap();
        for c in xs.chunks(chunk) {
            let mut acc = QuantityAccumulator::new(Some(82.0), QuantileConfig::default()).unwrap();
            for (i, &x) in c.iter().enumerate() {
                if i % 97 == 0 {
                    acc.push_failed();
                }
                acc.push(x, Some(Interval::new(x - 1.0, x + 1.0)));
            }
            total.merge(&acc).unwrap();
        }
        total.summary()
    };
    let (a, b) = (run(256), run(256));
    assert_eq!(
        format!("{a:?}"),
        format!("{b:?}"),
        "same chunking must give identical bits"
    );
    let single = run(10_000);
    assert_eq!(a.q50, single.q50);
    assert!(close(a.mean.unwrap(), single.mean.unwrap(), tol::MERGE_REL));
    assert!(close(a.sd.unwrap(), single.sd.unwrap(), tol::MERGE_REL));
    assert_eq!(a.coverage, single.coverage);
}
