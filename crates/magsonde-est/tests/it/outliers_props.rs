//! Property tests of the outlier policies.

use magsonde_est::ols::{FitConfig, fit_ols};
use magsonde_est::outliers::{OutlierPolicy, StopReason, apply_policy};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

fn line_problem() -> impl Strategy<Value = (DMatrix<f64>, DVector<f64>)> {
    (6usize..25).prop_flat_map(|n| {
        (
            prop::collection::vec(-1.0f64..1.0, n),
            prop::collection::vec(-1.0f64..1.0, n),
            prop::collection::vec(0usize..40, 3),
        )
            .prop_map(move |(xs, noise, spikes)| {
                let x = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { xs[i] });
                let mut y = DVector::from_fn(n, |i, _| 80.0 + 10.0 * xs[i] + noise[i]);
                for s in spikes {
                    if s < n {
                        y[s] += 25.0;
                    }
                }
                (x, y)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Every Bonferroni step is consistent: removed ⇔ p_adj < α; the last step (if the loop
    /// stopped on significance) is not significant; kept ∪ removed = all observations.
    #[test]
    fn bonferroni_audit_is_consistent((x, y) in line_problem(), alpha in 0.01f64..0.3) {
        let out = apply_policy(&x, &y, &[], &OutlierPolicy::Bonferroni { alpha }, &FitConfig::default()).unwrap();
        let n = y.len();
        for s in &out.steps {
            prop_assert_eq!(s.removed, s.p_adjusted < alpha);
            prop_assert!((0.0..=1.0).contains(&s.p_adjusted));
        }
        let removed: Vec<usize> = out.removed.iter().map(|r| r.obs).collect();
        let mut all: Vec<usize> = out.kept.iter().chain(&removed).copied().collect();
        all.sort_unstable();
        prop_assert_eq!(all, (1..=n).collect::<Vec<_>>());
        match out.stop.unwrap() {
            StopReason::NoneSignificant => prop_assert!(!out.steps.last().unwrap().removed),
            StopReason::TooFewObservations => prop_assert!(out.kept.len() < 4),
        }
        // the final fit is the OLS fit of the kept observations
        let keep: Vec<usize> = out.kept.iter().map(|k| k - 1).collect();
        let xs = DMatrix::from_fn(keep.len(), 2, |i, j| x[(keep[i], j)]);
        let ys = DVector::from_fn(keep.len(), |i, _| y[keep[i]]);
        let direct = fit_ols(&xs, &ys, &[], &FitConfig::default()).unwrap();
        prop_assert_eq!(&out.after.linear().unwrap().params, &direct.params);
        for (i, w) in out.weights.iter().enumerate() {
            prop_assert_eq!(*w == 0.0, removed.contains(&(i + 1)));
        }
    }

    /// Robust weights lie in [0, 1], standard errors are finite and positive, and every
    /// weight below 1 is listed in the audit.
    #[test]
    fn robust_weights_are_in_unit_interval((x, y) in line_problem()) {
        for policy in [OutlierPolicy::Huber { c: 1.345 }, OutlierPolicy::Tukey { c: 4.685 }] {
            let Ok(out) = apply_policy(&x, &y, &[], &policy, &FitConfig::default()) else { continue };
            let rf = out.after.robust().unwrap();
            prop_assert!(rf.weights.iter().all(|w| (0.0..=1.0).contains(w)));
            prop_assert!(rf.bse.iter().all(|s| s.is_finite() && *s > 0.0));
            prop_assert!(rf.scale > 0.0);
            prop_assert_eq!(out.downweighted.len(), rf.weights.iter().filter(|&&w| w < 1.0).count());
        }
    }

    #[test]
    fn policy_display_round_trips(alpha in 0.001f64..0.999, c in 0.1f64..10.0, obs in prop::collection::vec(1usize..100, 1..5)) {
        for p in [OutlierPolicy::Bonferroni { alpha }, OutlierPolicy::Huber { c }, OutlierPolicy::Tukey { c }, OutlierPolicy::Manual(obs.clone()), OutlierPolicy::None] {
            prop_assert_eq!(p.to_string().parse::<OutlierPolicy>().unwrap(), p);
        }
    }
}
