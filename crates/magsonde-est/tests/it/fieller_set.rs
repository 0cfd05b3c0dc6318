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
