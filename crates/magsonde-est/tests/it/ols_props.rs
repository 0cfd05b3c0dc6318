//! Property tests: mathematical invariants of least squares.

use crate::common::tol::PROP_RTOL;
use magsonde_est::ols::{FitConfig, LinearFit, fit_ols, fit_wls};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

/// A design with an intercept column and `p − 1` random regressors, and a response.
fn problem() -> impl Strategy<Value = (DMatrix<f64>, DVector<f64>, Vec<f64>)> {
    (1usize..4, 0usize..20).prop_flat_map(|(p, extra)| {
        let n = p + 3 + extra;
        (
            prop::collection::vec(-10.0f64..10.0, n * (p - 1)),
            prop::collection::vec(-50.0f64..50.0, n),
            prop::collection::vec(0.1f64..5.0, n),
        )
            .prop_map(move |(xs, ys, ws)| {
                let x = DMatrix::from_fn(
                    n,
                    p,
                    |i, j| if j == 0 { 1.0 } else { xs[i * (p - 1) + j - 1] },
                );
                (x, DVector::from_vec(ys), ws)
            })
    })
}

fn fit(x: &DMatrix<f64>, y: &DVector<f64>) -> Option<LinearFit> {
    fit_ols(x, y, &[], &FitConfig::default()).ok()
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= PROP_RTOL * (a.abs().max(b.abs()) + scale)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn residuals_are_orthogonal_to_columns((x, y, _) in problem()) {
        let Some(f) = fit(&x, &y) else { return Ok(()); };
        let e = DVector::from_vec(f.resid.clone());
        let g = x.transpose() * &e;
        let scale = x.norm() * y.norm();
        for v in g.iter() {
            prop_assert!(v.abs() <= 1e-12 * scale, "X'e = {v}, scale {scale}");
        }
        // fitted + resid = y
        for i in 0..y.len() {
            prop_assert!(close(f.fitted[i] + f.resid[i], y[i], y.amax()));
        }
    }

    #[test]
    fn leverage_sums_to_p_and_lies_in_unit_interval((x, y, _) in problem()) {
        let Some(f) = fit(&x, &y) else { return Ok(()); };
        let s: f64 = f.influence.leverage.iter().sum();
        prop_assert!((s - x.ncols() as f64).abs() <= 1e-10 * x.ncols() as f64);
        for &h in &f.influence.leverage {
            prop_assert!((-1e-12..=1.0 + 1e-12).contains(&h));
            // with an intercept, every leverage is at least 1/n
            prop_assert!(h >= 1.0 / x.nrows() as f64 - 1e-12);
        }
    }

    #[test]
    fn scaling_y_scales_params((x, y, _) in problem(), a in prop_oneof![-100.0f64..-0.01, 0.01f64..100.0]) {
        let Some(f) = fit(&x, &y) else { return Ok(()); };
        let Some(g) = fit(&x, &(&y * a)) else { return Ok(()); };
        let pscale = f.params.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for j in 0..x.ncols() {
            prop_assert!(close(g.params[j], a * f.params[j], a.abs() * pscale));
            prop_assert!(close(g.bse[j], a.abs() * f.bse[j], 0.0));
        }
        prop_assert!(close(g.r_squared, f.r_squared, 1.0));
        prop_assert!(close(g.scale, a * a * f.scale, 0.0));
    }

    #[test]
    fn equal_weights_equal_ols((x, y, _) in problem(), c in 0.01f64..100.0) {
        let Some(f) = fit(&x, &y) else { return Ok(()); };
        let w = DVector::from_element(y.len(), c);
        let g = fit_wls(&x, &y, &w, &[], &FitConfig::default()).unwrap();
        let pscale = f.params.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for j in 0..x.ncols() {
            prop_assert!(close(g.params[j], f.params[j], pscale));
            prop_assert!(close(g.bse[j], f.bse[j], 0.0));
            prop_assert!(close(g.pvalues[j], f.pvalues[j], 1e-12));
        }
        prop_assert!(close(g.r_squared, f.r_squared, 1.0));
        prop_assert!(close(g.llf, f.llf, 1.0));
        for i in 0..y.len() {
            prop_assert!(close(g.influence.leverage[i], f.influence.leverage[i], 1.0));
        }
    }

    #[test]
    fn wls_equals_ols_on_whitened_data((x, y, w) in problem()) {
        let wv = DVector::from_vec(w.clone());
        let Ok(g) = fit_wls(&x, &y, &wv, &[], &FitConfig::default()) else { return Ok(()); };
        let xs = DMatrix::from_fn(x.nrows(), x.ncols(), |i, j| w[i].sqrt() * x[(i, j)]);
        let ys = DVector::from_fn(y.len(), |i, _| w[i].sqrt() * y[i]);
        let Some(f) = fit(&xs, &ys) else { return Ok(()); };
        let pscale = f.params.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for j in 0..x.ncols() {
            prop_assert!(close(g.params[j], f.params[j], pscale));
            prop_assert!(close(g.bse[j], f.bse[j], 0.0));
        }
        for i in 0..y.len() {
            prop_assert!(close(g.wresid[i], f.resid[i], y.amax()));
            prop_assert!(close(g.influence.leverage[i], f.influence.leverage[i], 1.0));
        }
    }

    /// The closed-form externally studentized residual equals the one from an explicit
    /// leave-one-out refit: t_i = (y_i − x_iᵀβ̂₍ᵢ₎) / (s₍ᵢ₎ √(1 + x_iᵀ(X₍ᵢ₎ᵀX₍ᵢ₎)⁻¹x_i)).
    #[test]
    fn external_studentized_equals_leave_one_out((x, y, _) in problem(), pick in 0usize..1000) {
        let Some(f) = fit(&x, &y) else { return Ok(()); };
        let n = x.nrows();
        let p = x.ncols();
        if n < p + 3 { return Ok(()); }
        let i = pick % n;
        let keep: Vec<usize> = (0..n).filter(|&k| k != i).collect();
        let xl = DMatrix::from_fn(n - 1, p, |r, c| x[(keep[r], c)]);
        let yl = DVector::from_fn(n - 1, |r, _| y[keep[r]]);
        let Some(l) = fit(&xl, &yl) else { return Ok(()); };
        let xi: Vec<f64> = (0..p).map(|c| x[(i, c)]).collect();
        let pred = l.predict(&xi).unwrap();
        let se_obs = (pred.mean_se.powi(2) + l.scale).sqrt();
        let t = (y[i] - pred.mean) / se_obs;
        let got = f.influence.resid_studentized_external[i].unwrap();
        prop_assert!((got - t).abs() <= 1e-7 * (1.0 + t.abs()), "closed form {got} vs refit {t}");
        // DFFITS: scaled change of the fitted value when observation i is deleted (BKW 2.11)
        let dffits = f.influence.dffits[i].unwrap();
        let h = f.influence.leverage[i];
        let change = (f.fitted[i] - pred.mean) / (l.scale.sqrt() * h.sqrt());
        prop_assert!((dffits - change).abs() <= 1e-7 * (1.0 + change.abs()), "{dffits} vs {change}");
    }

    /// Adding Xδ to y shifts β̂ by δ and leaves the residuals unchanged.
    #[test]
    fn shifting_by_a_column_combination((x, y, _) in problem(), d in prop::collection::vec(-5.0f64..5.0, 4)) {
        let Some(f) = fit(&x, &y) else { return Ok(()); };
        let delta = DVector::from_fn(x.ncols(), |j, _| d[j]);
        let Some(g) = fit(&x, &(&y + &x * &delta)) else { return Ok(()); };
        let pscale = f.params.iter().fold(0.0f64, |m, v| m.max(v.abs())) + 5.0;
        for j in 0..x.ncols() {
            prop_assert!(close(g.params[j], f.params[j] + delta[j], pscale));
        }
        for i in 0..y.len() {
            prop_assert!(close(g.resid[i], f.resid[i], y.amax() + 100.0));
        }
    }

    #[test]
    fn outputs_are_finite_and_consistent((x, y, _) in problem()) {
        let Some(f) = fit(&x, &y) else { return Ok(()); };
        for j in 0..x.ncols() {
            prop_assert!(f.params[j].is_finite() && f.bse[j] > 0.0);
            prop_assert!((0.0..=1.0).contains(&f.pvalues[j]));
            let (lo, hi) = f.conf_int[j];
            prop_assert!(lo < f.params[j] && f.params[j] < hi);
            let (lo90, hi90) = f.conf_int_at(0.9).unwrap()[j];
            prop_assert!(lo < lo90 && hi90 < hi);
        }
        prop_assert!(f.r_squared <= 1.0 + 1e-12);
        if let Some(fp) = f.f_pvalue { prop_assert!((0.0..=1.0).contains(&fp)); }
        for v in f.influence.outlier_bonf_p.iter().flatten() { prop_assert!((0.0..=1.0).contains(v)); }
        prop_assert!(f.aic.is_finite() && f.bic.is_finite() && f.llf.is_finite());
    }
}

/// One gross outlier carrying essentially all of SSR: the closed form
/// `SSR − ẽᵢ²/(1 − hᵢᵢ)` would cancel to rounding noise; the fallback refit must give the
/// leave-one-out value.
#[test]
fn dominant_outlier_external_studentized_is_accurate() {
    let n = 11;
    let x: Vec<f64> = (0..n).map(f64::from).collect();
    let mut y: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(i, v)| 1.0 + 0.1 * v + 1e-8 * ((i * 7 % 5) as f64 - 2.0))
        .collect();
    y[5] += 100.0;
    let f = magsonde_est::ols::fit_line(&x, &y, &FitConfig::default()).unwrap();
    let keep: Vec<usize> = (0..n as usize).filter(|&k| k != 5).collect();
    let xl: Vec<f64> = keep.iter().map(|&k| x[k]).collect();
    let yl: Vec<f64> = keep.iter().map(|&k| y[k]).collect();
    let l = magsonde_est::ols::fit_line(&xl, &yl, &FitConfig::default()).unwrap();
    let pred = l.predict(&[1.0, x[5]]).unwrap();
    let t = (y[5] - pred.mean) / (pred.mean_se.powi(2) + l.scale).sqrt();
    let got = f.influence.resid_studentized_external[5].unwrap();
    assert!(
        ((got - t) / t).abs() < 1e-6,
        "closed form {got:e} vs refit {t:e}"
    );
    assert!(t > 1e8);
    assert_eq!(f.influence.outlier_bonf_p[5].map(|p| p < 1e-12), Some(true));
}
