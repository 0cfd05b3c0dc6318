//! Regression: WLS with finite but huge weights returns `OlsError::Overflow`,
//! never a panic (nalgebra's SVD panics on a non-finite matrix, the
//! fuzzer's finding 8 in docs/reliability.md) and never a NaN.
//!
//! The independent truth is the range of f64 (largest finite value
//! f64::MAX ≈ 1.798·10³⁰⁸): each case is built so that one stage of the fit
//! must leave it. The whitened design is √wᵢ·xᵢ and the whitened response
//! √wᵢ·yᵢ; the residual sum of squares is Σ wᵢ eᵢ².
//!
//! | case | what overflows | arithmetic |
//! |---|---|---|
//! | w = 10³⁰⁰, x up to 10¹⁶⁰ | whitened design | 10¹⁵⁰ · 10¹⁶⁰ = 10³¹⁰ |
//! | w = 10³⁰⁰, ordinary x, residuals ≈ 10¹⁰ | residual sum of squares | 10³⁰⁰ · (10¹⁰)² = 10³²⁰ |
//! | w = f64::MAX, ordinary data | ‖√w·y‖ (checked with the residual sum of squares) | (1.34·10¹⁵⁴ · 4.2)² ≈ 3.2·10³⁰⁹ |
//!
//! Each control fits the same data with unit weights, which must not
//! overflow: the overflow is caused by the weights.

use magsonde_est::ols::{FitConfig, OlsError, fit_ols, fit_wls, line_design};
use nalgebra::DVector;

use crate::common::tol;

struct Case {
    name: &'static str,
    /// The stage `OlsError::Overflow` must name.
    what: &'static str,
    x: Vec<f64>,
    y: Vec<f64>,
    w: f64,
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "huge weight times huge x",
            what: "weighted design or response",
            x: vec![0.0, 1e159, 2e159, 1e160],
            y: vec![1.0, 2.1, 2.9, 4.2],
            w: 1e300,
        },
        Case {
            name: "huge weight times large residuals",
            what: "residual sum of squares",
            x: vec![0.0, 1.0, 2.0, 3.0],
            y: vec![1e10, -1e10, 1e10, -1e10],
            w: 1e300,
        },
        Case {
            name: "largest finite weight",
            what: "residual sum of squares",
            x: vec![0.0, 1.0, 2.0, 3.0],
            y: vec![1.0, 2.1, 2.9, 4.2],
            w: f64::MAX,
        },
    ]
}

#[test]
fn huge_weights_overflow_as_an_error() {
    let cfg = FitConfig::default();
    for c in cases() {
        let x = line_design(&c.x);
        let y = DVector::from_vec(c.y.clone());
        let w = DVector::from_element(c.x.len(), c.w);
        // Control: unit weights do not overflow.
        let plain = fit_ols(&x, &y, &[], &cfg);
        assert!(
            !matches!(plain, Err(OlsError::Overflow { .. })),
            "{}: the unweighted fit overflowed",
            c.name
        );
        let r = fit_wls(&x, &y, &w, &[], &cfg);
        match r {
            Err(OlsError::Overflow { what }) => {
                assert_eq!(what, c.what, "{}", c.name);
                let msg = OlsError::Overflow { what }.to_string();
                assert!(msg.contains("out of the range of f64"), "{}: {msg}", c.name);
                assert!(msg.contains("rescale"), "{}: {msg}", c.name);
            }
            other => panic!("{}: expected OlsError::Overflow, got {other:?}", c.name),
        }
    }
}

#[test]
fn large_but_representable_weights_fit() {
    // Weights of 10¹⁰⁰ on ordinary data stay far inside the range
    // (Σ w e² ≈ 10¹⁰⁰): WLS with equal weights equals OLS exactly in the
    // coefficients (a common factor of the weights cancels).
    let cfg = FitConfig::default();
    let x = line_design(&[0.0, 1.0, 2.0, 3.0]);
    let y = DVector::from_vec(vec![1.0, 2.1, 2.9, 4.2]);
    let w = DVector::from_element(4, 1e100);
    let wls = fit_wls(&x, &y, &w, &[], &cfg).unwrap();
    let ols = fit_ols(&x, &y, &[], &cfg).unwrap();
    for (a, b) in wls.params.iter().zip(&ols.params) {
        assert!(
            (a - b).abs() <= tol::PROP_RTOL * b.abs().max(1.0),
            "{a} vs {b}"
        );
    }
    for (a, b) in wls.bse.iter().zip(&ols.bse) {
        assert!(
            (a - b).abs() <= tol::PROP_RTOL * b.abs().max(1.0),
            "{a} vs {b}"
        );
    }
}
