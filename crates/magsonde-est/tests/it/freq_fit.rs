//! `magsonde_est::freq::fit_cutoff` against noise-free synthetic data, SciPy's `curve_fit`
//! and the linearized start.

use magsonde_est::freq::*;

mod tol {
    /// Noise-free data: the fit recovers the truth to rounding.
    pub const EXACT: f64 = 1e-10;
    /// Agreement with scipy.optimize.curve_fit (both converge to ~1e-12; the brief asks 1e-7).
    pub const SCIPY: f64 = 1e-7;
}

const BUTTERWORTH: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The fixed noisy data set of the SciPy comparison. Script (Python 3, numpy, scipy):
///
/// ```text
/// import numpy as np; from scipy.optimize import curve_fit
/// f = np.array([1.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0])
/// noise = np.array([0.21, -0.34, 0.12, 0.40, -0.18, -0.27, 0.33, -0.09, 0.15, -0.22])
/// a = 30.0/np.sqrt(1+(f/9.0)**2) + noise
/// w = np.array([1.0, 1.0, 2.0, 2.0, 1.0, 0.5, 1.0, 2.0, 1.0, 1.0])
/// def m1(f, a0, fc): return a0/np.sqrt(1+(f/fc)**2)
/// def m2(f, a0, fc, z):  x = f/fc; return a0/np.sqrt((1-x*x)**2+(2*z*x)**2)   # z fixed
/// p, c = curve_fit(m, f, a, p0=[30, 9], sigma=None or 1/np.sqrt(w), absolute_sigma=False,
///                  xtol=1e-15, ftol=1e-15, gtol=1e-15, maxfev=100000)
/// print(p[0], p[1], c[0,0], c[0,1], c[1,1])
/// ```
const F: [f64; 10] = [1.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0];
const NOISE: [f64; 10] = [
    0.21, -0.34, 0.12, 0.40, -0.18, -0.27, 0.33, -0.09, 0.15, -0.22,
];
const W: [f64; 10] = [1.0, 1.0, 2.0, 2.0, 1.0, 0.5, 1.0, 2.0, 1.0, 1.0];

/// (model, weighted, a0, fc, cov00, cov01, cov11) from the script above.
const SCIPY: [(RollOffModel, bool, [f64; 5]); 4] = [
    (
        RollOffModel::FirstOrder,
        false,
        [
            30.038490593488255,
            8.987727562465421,
            0.032074798328782954,
            -0.018059767461786756,
            0.018534798755602194,
        ],
    ),
    (
        RollOffModel::FirstOrder,
        true,
        [
            30.102312763030277,
            8.987727654156624,
            0.03010961120483047,
            -0.017953853762237907,
            0.01870909086042255,
        ],
    ),
    (
        RollOffModel::SecondOrder {
            damping: BUTTERWORTH,
        },
        false,
        [
            27.125667754432413,
            12.3921239725298,
            1.4562079023766648,
            -0.6886518021911859,
            0.9992397195712063,
        ],
    ),
    (
        RollOffModel::SecondOrder { damping: 0.4 },
        false,
        [
            22.129001321277382,
            9.462665147557253,
            5.065535282881421,
            -0.9275349896538473,
            1.0837825787769773,
        ],
    ),
];

fn rel(a: f64, e: f64) -> f64 {
    (a - e).abs() / e.abs()
}

#[test]
fn matches_scipy_curve_fit() {
    let a: Vec<f64> = F
        .iter()
        .zip(NOISE)
        .map(|(f, n)| 30.0 / (1.0 + (f / 9.0) * (f / 9.0)).sqrt() + n)
        .collect();
    for (model, weighted, e) in SCIPY {
        let w = weighted.then_some(&W[..]);
        let fit = fit_cutoff(&F, &a, w, model, 0.95).unwrap();
        let got = [
            fit.a0,
            fit.fc_hz,
            fit.cov[0][0],
            fit.cov[0][1],
            fit.cov[1][1],
        ];
        for (i, (g, x)) in got.iter().zip(e).enumerate() {
            assert!(
                rel(*g, x) <= tol::SCIPY,
                "{model:?} w={weighted} [{i}]: {g} vs {x} ({:e})",
                rel(*g, x)
            );
        }
        assert!(fit.converged && fit.df == 8);
        assert!((fit.cov[0][1] - fit.cov[1][0]).abs() <= 1e-15 * fit.cov[0][1].abs());
        let q = magsonde_est::ols::t_quantile_two_sided(0.95, 8.0).unwrap();
        assert!(rel(fit.ci_fc_hz.1 - fit.fc_hz, q * fit.se_fc_hz) < 1e-12);
        assert!(rel(fit.se_fc_hz, e[4].sqrt()) <= tol::SCIPY);
    }
}

#[test]
fn recovers_noise_free_data() {
    let cases = [
        (
            RollOffModel::FirstOrder,
            30.0,
            15.0,
            vec![1.0, 3.0, 7.0, 12.0, 20.0, 35.0],
        ),
        (RollOffModel::FirstOrder, 0.8, 2.5, vec![0.5, 1.0, 2.0, 4.0]),
        (
            RollOffModel::SecondOrder {
                damping: BUTTERWORTH,
            },
            12.0,
            40.0,
            vec![5.0, 15.0, 30.0, 45.0, 60.0],
        ),
        (
            RollOffModel::SecondOrder { damping: 0.3 },
            5.0,
            10.0,
            vec![2.0, 5.0, 8.0, 10.0, 12.0, 20.0],
        ),
        (
            RollOffModel::SecondOrder { damping: 2.0 },
            100.0,
            3.0,
            vec![0.3, 1.0, 2.0, 3.0, 6.0],
        ),
    ];
    for (model, a0, fc, f) in cases {
        let a: Vec<f64> = f.iter().map(|&f| a0 * model.gain(f, fc)).collect();
        let fit = fit_cutoff(&f, &a, None, model, 0.9).unwrap();
        assert!(rel(fit.a0, a0) <= tol::EXACT, "{model:?}: a0 {}", fit.a0);
        assert!(
            rel(fit.fc_hz, fc) <= tol::EXACT,
            "{model:?}: fc {}",
            fit.fc_hz
        );
        assert!(fit.resid_std_err <= 1e-9 * a0, "{model:?}");
        assert!(
            fit.se_fc_hz.is_finite() && fit.ci_fc_hz.0 <= fit.fc_hz && fit.fc_hz <= fit.ci_fc_hz.1
        );
    }
}

#[test]
fn linearized_start_is_exact_for_first_order_and_butterworth() {
    for (model, a0, fc) in [
        (RollOffModel::FirstOrder, 30.0, 9.0),
        (
            RollOffModel::SecondOrder {
                damping: BUTTERWORTH,
            },
            7.0,
            4.0,
        ),
    ] {
        let a: Vec<f64> = F.iter().map(|&f| a0 * model.gain(f, fc)).collect();
        let (s0, sfc) = linearized_start(&F, &a, None, model);
        assert!(
            rel(s0, a0) <= tol::EXACT && rel(sfc, fc) <= tol::EXACT,
            "{model:?}: {s0} {sfc}"
        );
    }
    // Flat data: no roll-off visible, the fallback start is used and the fit still works.
    let a = [10.0, 10.2, 9.9, 10.1];
    let f = [1.0, 2.0, 3.0, 4.0];
    let (s0, sfc) = linearized_start(&f, &a, None, RollOffModel::FirstOrder);
    assert!(s0 > 0.0 && sfc > 0.0);
}

#[test]
fn phase_lag() {
    assert!((first_order_phase_lag_rad(1.0, 1.0) - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    assert!((first_order_phase_lag_rad(0.62, 1.0) - 0.62f64.atan()).abs() < 1e-15);
    assert!(
        (second_order_phase_lag_rad(1.0, 1.0, 0.3) - std::f64::consts::FRAC_PI_2).abs() < 1e-15
    );
}

#[test]
fn invalid_input_is_an_error() {
    let f = [1.0, 2.0, 3.0];
    let a = [3.0, 2.0, 1.0];
    let fo = RollOffModel::FirstOrder;
    type Case = (Result<CutoffFit, FreqError>, fn(&FreqError) -> bool);
    let cases: Vec<Case> = vec![
        (fit_cutoff(&f[..2], &a[..2], None, fo, 0.95), |e| {
            matches!(e, FreqError::TooFewPoints(2))
        }),
        (fit_cutoff(&f, &a[..2], None, fo, 0.95), |e| {
            matches!(e, FreqError::LengthMismatch { .. })
        }),
        (fit_cutoff(&f, &a, Some(&[1.0, 1.0]), fo, 0.95), |e| {
            matches!(e, FreqError::LengthMismatch { .. })
        }),
        (fit_cutoff(&[1.0, f64::NAN, 3.0], &a, None, fo, 0.95), |e| {
            matches!(e, FreqError::NonFinite { index: 2, .. })
        }),
        (fit_cutoff(&f, &[3.0, 0.0, 1.0], None, fo, 0.95), |e| {
            matches!(
                e,
                FreqError::NonPositive {
                    what: "amplitude",
                    ..
                }
            )
        }),
        (fit_cutoff(&[-1.0, 2.0, 3.0], &a, None, fo, 0.95), |e| {
            matches!(
                e,
                FreqError::NonPositive {
                    what: "frequency",
                    ..
                }
            )
        }),
        (fit_cutoff(&f, &a, Some(&[1.0, -1.0, 1.0]), fo, 0.95), |e| {
            matches!(e, FreqError::NonPositive { what: "weight", .. })
        }),
        (fit_cutoff(&f, &a, None, fo, 1.0), |e| {
            matches!(e, FreqError::InvalidConfLevel(_))
        }),
        (
            fit_cutoff(
                &f,
                &a,
                None,
                RollOffModel::SecondOrder { damping: 0.0 },
                0.95,
            ),
            |e| matches!(e, FreqError::InvalidDamping(_)),
        ),
        (fit_cutoff(&[2.0, 2.0, 2.0], &a, None, fo, 0.95), |e| {
            matches!(e, FreqError::Unidentifiable)
        }),
    ];
    for (i, (r, check)) in cases.into_iter().enumerate() {
        let e = r.unwrap_err();
        assert!(check(&e), "case {i}: {e}");
    }
}

#[test]
fn flat_response_is_an_error_or_a_finite_fit() {
    // A response without roll-off pushes fc to infinity: the fit must fail cleanly
    // (singular or not converged), never return NaN.
    let f = [1.0, 2.0, 3.0, 4.0, 5.0];
    let a = [10.0; 5];
    match fit_cutoff(&f, &a, None, RollOffModel::FirstOrder, 0.95) {
        Ok(fit) => assert!(fit.fc_hz.is_finite() && fit.se_fc_hz.is_finite() && fit.a0.is_finite()),
        Err(e) => assert!(
            matches!(e, FreqError::Singular | FreqError::NotConverged(_)),
            "{e}"
        ),
    }
}
