//! Fieller's confidence set in its three forms, checked against its
//! definition: ρ is in the set iff (s_a − ρ s_v)² ≤ q² (v_a + ρ² v_v).

use magsonde_est::calib::FiellerSet;

/// Membership by the definition, for the ratio k·s_a/s_v.
fn in_set_by_definition(rho: f64, s_a: f64, v_a: f64, s_v: f64, v_v: f64, q: f64, k: f64) -> bool {
    let r = rho / k;
    (s_a - r * s_v).powi(2) <= q * q * (v_a + r * r * v_v)
}

fn in_set(set: &FiellerSet, rho: f64) -> bool {
    match *set {
        FiellerSet::Bounded { low, high } => low <= rho && rho <= high,
        FiellerSet::Complement { low, high } => rho <= low || rho >= high,
        FiellerSet::WholeLine => true,
    }
}

#[test]
fn each_form_agrees_with_the_definition_on_a_grid() {
    // (s_a, v_a, s_v, v_v, q, k, expected form)
    let cases = [
        (1.0, 0.01, 2.0, 0.01, 2.0, 1.0, "bounded"),
        (30.87, 0.5, 9.76, 0.06, 2.1, 0.268, "bounded"),
        (1.0, 0.01, 0.1, 0.01, 2.0, 1.0, "complement"),
        (1.0, 0.01, -0.1, 0.01, 2.0, 0.5, "complement"),
        (0.01, 1.0, 0.01, 1.0, 2.0, 1.0, "whole"),
    ];
    for (s_a, v_a, s_v, v_v, q, k, form) in cases {
        let set = FiellerSet::for_ratio(s_a, v_a, s_v, v_v, q, k);
        let got = match set {
            FiellerSet::Bounded { .. } => "bounded",
            FiellerSet::Complement { .. } => "complement",
            FiellerSet::WholeLine => "whole",
        };
        assert_eq!(got, form, "{set:?}");
        // The point estimate is always in its own confidence set.
        assert!(in_set(&set, k * s_a / s_v), "{set:?}");
        for i in -400..=400 {
            let rho = f64::from(i) * 0.125;
            let near_edge = match set {
                FiellerSet::Bounded { low, high } | FiellerSet::Complement { low, high } => {
                    (rho - low).abs() < 1e-9 || (rho - high).abs() < 1e-9
                }
                FiellerSet::WholeLine => false,
            };
            if !near_edge {
                assert_eq!(
                    in_set(&set, rho),
                    in_set_by_definition(rho, s_a, v_a, s_v, v_v, q, k),
                    "{set:?} at ρ = {rho}"
                );
            }
        }
        // The limits solve the defining equation with equality.
        if let FiellerSet::Bounded { low, high } | FiellerSet::Complement { low, high } = set {
            for rho in [low, high] {
                let r = rho / k;
                let lhs = (s_a - r * s_v).powi(2);
                let rhs = q * q * (v_a + r * r * v_v);
                assert!((lhs - rhs).abs() <= 1e-9 * rhs.max(1.0), "{lhs} vs {rhs}");
            }
        }
    }
}

#[test]
fn no_form_holds_a_non_finite_number() {
    // A denominator barely significant: the limits overflow f64.
    let set = FiellerSet::for_ratio(1e300, 1.0, 1e-160, 1e-321, 1.0, 1e10);
    let finite = match set {
        FiellerSet::Bounded { low, high } | FiellerSet::Complement { low, high } => {
            low.is_finite() && high.is_finite()
        }
        FiellerSet::WholeLine => true,
    };
    assert!(finite, "{set:?}");
    assert_eq!(
        FiellerSet::for_ratio(f64::NAN, 1.0, 1.0, 1.0, 2.0, 1.0),
        FiellerSet::WholeLine
    );
}

#[test]
fn a_zero_discriminant_with_an_insignificant_denominator_is_the_whole_line() {
    // s_a = v_a = 0 and A = s_v² − q² v_v = 0.01 − 4 < 0: B = C = 0, so D = 0 exactly,
    // the third form (A ≤ 0, D ≤ 0). By the definition every ρ satisfies
    // (0 − ρ s_v)² ≤ q² ρ² v_v, i.e. ρ² A ≤ 0: the whole line, not a complement of an
    // empty interval.
    let (s_a, v_a, s_v, v_v, q, k) = (0.0, 0.0, 0.1, 1.0, 2.0, 1.0);
    assert_eq!(
        FiellerSet::for_ratio(s_a, v_a, s_v, v_v, q, k),
        FiellerSet::WholeLine
    );
    for rho in [-1e6, -1.0, 0.0, 0.5, 1e6] {
        assert!(in_set_by_definition(rho, s_a, v_a, s_v, v_v, q, k));
    }
}

#[test]
fn a_bounded_interval_with_one_overflowing_end_is_the_whole_line() {
    // C = s_a² − q² v_a = 1 − 4·0.25 = 0, so one root is 0 and the other is
    // −B/A = 2 s_a s_v / (s_v² − q² v_v) ≈ 2e100; times k = 1e300 it overflows.
    // The bounded interval [0, ≈2e400] is reported as the whole line, its superset.
    let (s_a, v_a, s_v, v_v, q, k): (f64, f64, f64, f64, f64, f64) =
        (1.0, 0.25, 1e-100, 1e-210, 2.0, 1e300);
    let a = s_v * s_v - q * q * v_v;
    assert!(a > 0.0 && (2.0 * s_a * s_v / a * k).is_infinite());
    assert_eq!(
        FiellerSet::for_ratio(s_a, v_a, s_v, v_v, q, k),
        FiellerSet::WholeLine
    );
    // The same ratio with k = 1e-300: both ends finite, a bounded interval from 0.
    let set = FiellerSet::for_ratio(s_a, v_a, s_v, v_v, q, 1e-300);
    let (low, high) = set.bounded().unwrap();
    assert_eq!(low, 0.0);
    let want = 2.0 * s_a * s_v / a * 1e-300;
    assert!((high - want).abs() <= 1e-12 * want, "{set:?} vs {want}");
}
