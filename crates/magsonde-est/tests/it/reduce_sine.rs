//! IEEE 1057 sine fits: exact recovery on noise-free data, reference values from numpy/scipy,
//! standard errors against the empirical spread, failure modes.

use crate::reduce_tol as tol;

use magsonde_est::reduce::{
    FrequencyStart, ReduceError, Reduction, ReductionConfig, Series, SineFit, SineFit4Config,
    dft_peak_frequency, reduce, reduce_record, sine_fit_3, sine_fit_4,
};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::{PI, TAU};

/// `C + A cos(2π f tₙ + φ)`, `tₙ = t0 + n/fs`.
fn sinusoid(n: usize, fs: f64, t0: f64, f: f64, c: f64, a: f64, phi: f64) -> Vec<f64> {
    (0..n)
        .map(|k| c + a * (TAU * f * (t0 + k as f64 / fs) + phi).cos())
        .collect()
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = a - b;
    (d - TAU * (d / TAU).round()).abs()
}

struct Truth {
    n: usize,
    fs: f64,
    t0: f64,
    f: f64,
    c: f64,
    a: f64,
    phi: f64,
    /// Nominal frequency handed to the four-parameter fit.
    nominal: f64,
}

/// Off-grid frequencies (not a whole number of cycles, non-integer samples per cycle), a
/// non-zero start time, a record shorter than two cycles, and a phase near ±π.
const TRUTHS: &[Truth] = &[
    Truth {
        n: 250,
        fs: 200.0,
        t0: 0.0,
        f: 7.3,
        c: 1.25,
        a: 0.8,
        phi: 0.4,
        nominal: 7.0,
    },
    Truth {
        n: 1000,
        fs: 1000.0,
        t0: 0.37,
        f: 12.345_678,
        c: 84.0,
        a: 11.0,
        phi: -2.9,
        nominal: 12.0,
    },
    Truth {
        n: 64,
        fs: 64.0,
        t0: -1.5,
        f: 3.0 + 1.0 / 7.0,
        c: -3.0,
        a: 0.05,
        phi: 3.1,
        nominal: 3.2,
    },
    Truth {
        n: 150,
        fs: 100.0,
        t0: 0.0,
        f: 1.1,
        c: 0.0,
        a: 2.0,
        phi: 1.0,
        nominal: 1.1,
    },
    Truth {
        n: 4096,
        fs: 5000.0,
        t0: 10.0,
        f: 123.4567,
        c: 124.67,
        a: 9.95,
        phi: -0.123,
        nominal: 125.0,
    },
];

fn check_recovery(fit: &SineFit, t: &Truth, what: &str) {
    let scale = t.c.abs() + t.a;
    assert!(
        (fit.offset - t.c).abs() <= tol::FIT_EXACT * scale,
        "{what}: offset {} vs {}",
        fit.offset,
        t.c
    );
    assert!(
        (fit.amplitude - t.a).abs() <= tol::FIT_EXACT * scale,
        "{what}: amplitude {} vs {}",
        fit.amplitude,
        t.a
    );
    assert!(
        angle_diff(fit.phase_rad, t.phi) <= tol::FIT_EXACT * scale / t.a,
        "{what}: phase {} vs {}",
        fit.phase_rad,
        t.phi
    );
    assert!(
        (fit.frequency_hz - t.f).abs() <= tol::FIT_EXACT * t.f,
        "{what}: f {} vs {}",
        fit.frequency_hz,
        t.f
    );
    assert!(
        (fit.cos_coef - t.a * t.phi.cos()).abs() <= tol::FIT_EXACT * scale,
        "{what}: A0"
    );
    assert!(
        (fit.sin_coef + t.a * t.phi.sin()).abs() <= tol::FIT_EXACT * scale,
        "{what}: B0"
    );
    assert!(
        fit.resid_rms <= tol::FIT_EXACT * scale,
        "{what}: resid_rms {}",
        fit.resid_rms
    );
    assert!(fit.converged);
    // Sine convention: C + A sin(ωt + ψ).
    let t1 = t.t0 + 0.123;
    let sin_form =
        fit.offset + fit.amplitude * (TAU * fit.frequency_hz * t1 + fit.phase_sin_rad()).sin();
    assert!(
        (sin_form - fit.eval(t1)).abs() <= tol::FIT_EXACT * scale,
        "{what}: sine convention"
    );
}

#[test]
fn sine3_recovers_noise_free_parameters() {
    for (i, t) in TRUTHS.iter().enumerate() {
        let y = sinusoid(t.n, t.fs, t.t0, t.f, t.c, t.a, t.phi);
        let s = Series::with_t0(&y, t.fs, t.t0).unwrap();
        let fit = sine_fit_3(&s, t.f).unwrap();
        check_recovery(&fit, t, &format!("sine3 case {i}"));
        assert_eq!(fit.n_params, 3);
        assert_eq!(fit.iterations, 0);
        assert_eq!(fit.se_frequency, None);
        assert!(fit.cov[3].iter().all(|&v| v == 0.0));
    }
}

#[test]
fn sine4_recovers_noise_free_parameters_from_a_detuned_start() {
    for (i, t) in TRUTHS.iter().enumerate() {
        let y = sinusoid(t.n, t.fs, t.t0, t.f, t.c, t.a, t.phi);
        let s = Series::with_t0(&y, t.fs, t.t0).unwrap();
        let fit = sine_fit_4(&s, t.nominal, &SineFit4Config::default()).unwrap();
        check_recovery(&fit, t, &format!("sine4 case {i}"));
        assert_eq!(fit.n_params, 4);
        assert!(
            fit.iterations >= 1 && fit.iterations < 30,
            "case {i}: {} iterations",
            fit.iterations
        );
        assert!(fit.se_frequency.is_some());
    }
}

/// A start within a fraction of a DFT bin converges without the DFT search too.
#[test]
fn sine4_from_nominal_start() {
    let t = &TRUTHS[1];
    let y = sinusoid(t.n, t.fs, t.t0, t.f, t.c, t.a, t.phi);
    let s = Series::with_t0(&y, t.fs, t.t0).unwrap();
    let cfg = SineFit4Config {
        start: FrequencyStart::Nominal,
        ..SineFit4Config::default()
    };
    let fit = sine_fit_4(&s, 12.3, &cfg).unwrap();
    check_recovery(&fit, t, "nominal start");
}

#[test]
fn dft_peak_is_within_a_fraction_of_a_bin() {
    for (i, t) in TRUTHS.iter().enumerate() {
        let y = sinusoid(t.n, t.fs, t.t0, t.f, t.c, t.a, t.phi);
        let s = Series::new(&y, t.fs).unwrap();
        let f = dft_peak_frequency(&s, t.nominal, 0.2, 8).unwrap();
        let bin = t.fs / t.n as f64;
        assert!(
            (f - t.f).abs() < 0.5 * bin,
            "case {i}: peak {f} vs {} (bin {bin})",
            t.f
        );
    }
}

/// The deterministic noisy record used for the reference values.
///
/// Noise: Park–Miller "minimal standard" LCG `x ← 48271·x mod (2³¹ − 1)`, `x₀ = 12345`; each
/// sample adds `0.1·(u₁ + u₂ + u₃ + u₄ − 2)` with `uᵢ = x/(2³¹ − 1)` from four successive draws.
fn reference_record(t0: f64) -> Vec<f64> {
    let mut x: u64 = 12345;
    (0..250)
        .map(|n| {
            let mut u = 0.0;
            for _ in 0..4 {
                x = (48271 * x) % 2_147_483_647;
                u += x as f64 / 2_147_483_647.0;
            }
            let t = t0 + n as f64 / 200.0;
            1.25 + 0.8 * (2.0 * PI * 7.3 * t + 0.4).cos() + 0.1 * (u - 2.0)
        })
        .collect()
}

/// Reference values computed once with Python 3.11, numpy and scipy:
///
/// ```python
/// # data: reference_record(t0) above (same LCG, fs = 200, N = 250), t = t0 + n/fs
/// X = np.column_stack([np.cos(2*np.pi*7.3*t), np.sin(2*np.pi*7.3*t), np.ones(N)])
/// beta = np.linalg.lstsq(X, y, rcond=None)[0]                  # sine3 at 7.3 Hz
/// cov = ssr/(N-3) * Ri @ Ri.T   with  Q, R = np.linalg.qr(X); Ri = inv(R)
/// sol = scipy.optimize.least_squares(res, [A0, B0, C, 7.3], jac=jac, method='lm',
///                                    xtol=1e-15, ftol=1e-15, gtol=1e-15)   # sine4
/// #   res = a cos(2πft) + b sin(2πft) + c − y, analytic jac
/// # scipy stops on ftol with ‖Jᵀr‖ ≈ 4e-8 (t0 = 0) / 1e-6 (t0 = 0.37) in the flat
/// # phase–frequency valley, so its x is polished by 6 Gauss–Newton steps
/// #   x += np.linalg.lstsq(jac(x), -res(x), rcond=None)[0]      → ‖Jᵀr‖ ≈ 2e-13 / 7e-13
/// # (unpolished scipy differs from the optimum by ~1e-9 relative in B0).
/// # cov = ssr/(N-4) (JᵀJ)⁻¹ computed as Ri @ Ri.T from np.linalg.qr(jac(x))
/// # A = hypot(A0, B0), phi = atan2(-B0, A0), se(A), se(phi) by the delta method
/// ```
struct Reference {
    t0: f64,
    sine3: [f64; 8], // A0, B0, C, A, phi, ssr, se_C, se_A
    sine3_se_phi: f64,
    sine4: [f64; 9],    // A0, B0, C, f, A, phi, ssr, se_C, se_A
    sine4_se: [f64; 2], // se_phi, se_f
}

const REFERENCES: &[Reference] = &[
    Reference {
        t0: 0.0,
        sine3: [
            0.7323923138636911,
            -0.3145413567218234,
            1.2518996966139604,
            0.7970788960291301,
            0.4056516336042644,
            0.7924130698632891,
            0.0035828953622006974,
            0.005060636311002653,
        ],
        sine3_se_phi: 0.006364729762377774,
        sine4: [
            0.7351450877634538,
            -0.30804646939841207,
            1.2517242041248515,
            7.302284858979068,
            0.7970764877799137,
            0.39680156356909746,
            0.7903104087161937,
            0.003591931602120685,
            0.005064133721533574,
        ],
        sine4_se: [0.012635582161203973, 0.002822195292978322],
    },
    Reference {
        t0: 0.37,
        sine3: [
            0.7353339595600924,
            -0.30637660823966484,
            1.2518996966139615,
            0.7966069659240776,
            0.3947765870119487,
            0.792413069863286,
            0.003582895362200691,
            0.005090022966817503,
        ],
        sine3_se_phi: 0.006331487506556705,
        sine4: [
            0.7363743124630563,
            -0.3039103011791823,
            1.251880628696235,
            7.300537283573529,
            0.7966232479775243,
            0.39141648957906505,
            0.792293426539073,
            0.0035912419811343797,
            0.005100717138002407,
        ],
        sine4_se: [0.018495789195603428, 0.002772354242598768],
    },
];

fn close(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= tol::REFERENCE_REL * want.abs().max(1e-3),
        "{what}: {got} vs reference {want} (rel {:e})",
        (got - want).abs() / want.abs()
    );
}

#[test]
fn sine3_matches_numpy_lstsq() {
    for r in REFERENCES {
        let y = reference_record(r.t0);
        let s = Series::with_t0(&y, 200.0, r.t0).unwrap();
        let fit = sine_fit_3(&s, 7.3).unwrap();
        let got = [
            fit.cos_coef,
            fit.sin_coef,
            fit.offset,
            fit.amplitude,
            fit.phase_rad,
            fit.ssr,
            fit.se_offset,
            fit.se_amplitude.unwrap(),
        ];
        let names = ["A0", "B0", "C", "A", "phi", "ssr", "se_C", "se_A"];
        for ((g, w), name) in got.iter().zip(r.sine3.iter()).zip(names) {
            close(*g, *w, &format!("sine3 t0={} {name}", r.t0));
        }
        close(fit.se_phase.unwrap(), r.sine3_se_phi, "sine3 se_phi");
        close(
            fit.sigma_hat,
            (r.sine3[5] / 247.0).sqrt(),
            "sine3 sigma_hat",
        );
        close(
            fit.resid_rms,
            (r.sine3[5] / 250.0).sqrt(),
            "sine3 resid_rms",
        );
    }
}

#[test]
fn sine4_matches_scipy_least_squares() {
    for r in REFERENCES {
        let y = reference_record(r.t0);
        let s = Series::with_t0(&y, 200.0, r.t0).unwrap();
        let fit = sine_fit_4(&s, 7.0, &SineFit4Config::default()).unwrap();
        let got = [
            fit.cos_coef,
            fit.sin_coef,
            fit.offset,
            fit.frequency_hz,
            fit.amplitude,
            fit.phase_rad,
            fit.ssr,
            fit.se_offset,
            fit.se_amplitude.unwrap(),
        ];
        let names = ["A0", "B0", "C", "f", "A", "phi", "ssr", "se_C", "se_A"];
        for ((g, w), name) in got.iter().zip(r.sine4.iter()).zip(names) {
            close(*g, *w, &format!("sine4 t0={} {name}", r.t0));
        }
        close(fit.se_phase.unwrap(), r.sine4_se[0], "sine4 se_phi");
        close(fit.se_frequency.unwrap(), r.sine4_se[1], "sine4 se_f");
        close(
            fit.sigma_hat,
            (r.sine4[6] / 246.0).sqrt(),
            "sine4 sigma_hat",
        );
    }
}

/// Empirical spread over seeded draws agrees with the reported standard errors.
#[test]
fn standard_errors_match_the_empirical_spread() {
    let (n, fs, f, c, a, phi, sigma) = (200usize, 500.0, 13.7, 2.0, 1.5, 0.7, 0.2);
    let clean = sinusoid(n, fs, 0.0, f, c, a, phi);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(20_240_611);
    let noise = Normal::new(0.0, sigma).unwrap();
    // Per fit kind: [offset, amplitude, phase, frequency] samples and reported SEs.
    let mut est = [
        [Vec::new(), Vec::new(), Vec::new(), Vec::new()],
        [Vec::new(), Vec::new(), Vec::new(), Vec::new()],
    ];
    let mut se = [[0.0; 4]; 2];
    let cfg4 = SineFit4Config::default();
    for _ in 0..tol::SE_DRAWS {
        let y: Vec<f64> = clean.iter().map(|v| v + noise.sample(&mut rng)).collect();
        let s = Series::new(&y, fs).unwrap();
        let fits = [
            sine_fit_3(&s, f).unwrap(),
            sine_fit_4(&s, f, &cfg4).unwrap(),
        ];
        for (k, fit) in fits.iter().enumerate() {
            est[k][0].push(fit.offset);
            est[k][1].push(fit.amplitude);
            est[k][2].push(fit.phase_rad);
            est[k][3].push(fit.frequency_hz);
            se[k][0] += fit.se_offset;
            se[k][1] += fit.se_amplitude.unwrap();
            se[k][2] += fit.se_phase.unwrap();
            se[k][3] += fit.se_frequency.unwrap_or(0.0);
        }
    }
    let sd = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    let names = ["offset", "amplitude", "phase", "frequency"];
    for k in 0..2 {
        for j in 0..(3 + k) {
            let mean_se = se[k][j] / tol::SE_DRAWS as f64;
            let spread = sd(&est[k][j]);
            let rel = (mean_se / spread - 1.0).abs();
            assert!(
                rel <= tol::SE_SPREAD_REL,
                "sine{} {}: mean SE {mean_se:.5e} vs SD {spread:.5e}",
                3 + k,
                names[j]
            );
        }
    }
    // Sanity: white-noise theory for N ≫ 1, whole-ish cycles: se(C) ≈ σ/√N, se(A) ≈ σ√(2/N).
    let se_c = se[0][0] / tol::SE_DRAWS as f64;
    assert!((se_c / (sigma / (n as f64).sqrt()) - 1.0).abs() < 0.05);
    let se_a = se[0][1] / tol::SE_DRAWS as f64;
    assert!((se_a / (sigma * (2.0 / n as f64).sqrt()) - 1.0).abs() < 0.05);
}

#[test]
fn sine_reductions_through_reduce_and_reduce_record() {
    let t = &TRUTHS[0];
    let y = sinusoid(t.n, t.fs, t.t0, t.f, t.c, t.a, t.phi);
    let s = Series::new(&y, t.fs).unwrap();
    let cfg = ReductionConfig::new(t.f);
    for red in [Reduction::Sine3, Reduction::Sine4] {
        let r = reduce(&s, red, &cfg).unwrap();
        let lev = r.level.unwrap();
        let amp = r.amplitude.unwrap();
        assert!((lev.value - t.c).abs() < tol::FIT_EXACT);
        assert!((amp.value - t.a).abs() < tol::FIT_EXACT);
        let fit = r.sine.unwrap();
        assert_eq!(lev.std_error, Some(fit.se_offset));
        assert_eq!(amp.std_error, fit.se_amplitude);
        assert_eq!((lev.reduction, amp.reduction), (red, red));
    }
    let mut cfg = ReductionConfig::new(t.f);
    cfg.level = Reduction::Sine4;
    cfg.amplitude = Reduction::Sine4;
    let rec = reduce_record(&s, &cfg).unwrap();
    let fit = rec.sine.unwrap();
    assert_eq!(rec.average.value, fit.offset);
    assert_eq!(rec.amplitude.value, fit.amplitude);
    assert!(fit.iterations >= 1);
}

/// Failure modes are errors, never NaN.
#[test]
fn sine_fit_failures_are_errors() {
    // A constant record: the frequency is not identifiable (zero derivative column).
    let y = vec![3.0; 100];
    let s = Series::new(&y, 100.0).unwrap();
    assert!(matches!(
        sine_fit_4(
            &s,
            5.0,
            &SineFit4Config {
                start: FrequencyStart::Nominal,
                ..Default::default()
            }
        ),
        Err(ReduceError::RankDeficient {
            reduction: Reduction::Sine4,
            ..
        })
    ));
    // sine3 of a constant record is fine: zero amplitude, no polar standard errors.
    let fit = sine_fit_3(&s, 5.0).unwrap();
    assert!((fit.offset - 3.0).abs() < 1e-14 && fit.amplitude < 1e-14);
    // One iteration is not enough from a detuned start: NotConverged with the count.
    let t = &TRUTHS[1];
    let y = sinusoid(t.n, t.fs, t.t0, t.f, t.c, t.a, t.phi);
    let s = Series::with_t0(&y, t.fs, t.t0).unwrap();
    let cfg = SineFit4Config {
        max_iter: 1,
        start: FrequencyStart::Nominal,
        ..Default::default()
    };
    match sine_fit_4(&s, 12.3, &cfg) {
        Err(ReduceError::NotConverged {
            iterations,
            frequency_hz,
            rel_step,
        }) => {
            assert_eq!(iterations, 1);
            assert!(frequency_hz.is_finite() && rel_step.is_finite());
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
    // sine3 at a frequency with far less than a cycle in the record is ill-conditioned but
    // still a least-squares answer; at 1e-9 cycles the design is rank-deficient.
    let y: Vec<f64> = (0..50).map(|n| n as f64 * 0.01).collect();
    let s = Series::new(&y, 1.0).unwrap();
    assert!(matches!(
        sine_fit_3(&s, 1e-11),
        Err(ReduceError::RankDeficient {
            reduction: Reduction::Sine3,
            ..
        })
    ));
}

// Exact script that produced `REFERENCES` (Python 3.11, numpy, scipy), run once:
//
// import math, numpy as np
// from scipy.optimize import least_squares
// np.set_printoptions(precision=17)
// def data(t0):
//     fs, N = 200.0, 250
//     x = 12345
//     y = []
//     for n in range(N):
//         u = 0.0
//         for _ in range(4):
//             x = (48271 * x) % 2147483647
//             u += x / 2147483647
//         e = 0.1 * (u - 2.0)
//         t = t0 + n / fs
//         y.append(1.25 + 0.8 * math.cos(2 * math.pi * 7.3 * t + 0.4) + e)
//     return fs, N, np.array(y)
// for t0 in (0.0, 0.37):
//     fs, N, y = data(t0)
//     t = t0 + np.arange(N) / fs
//     # sine3 at 7.3 Hz: numpy lstsq
//     X = np.column_stack([np.cos(2*np.pi*7.3*t), np.sin(2*np.pi*7.3*t), np.ones(N)])
//     beta, ssr, rank, sv = np.linalg.lstsq(X, y, rcond=None)
//     r = y - X @ beta; ssr = r @ r
//     s2 = ssr / (N - 3)
//     Q, R = np.linalg.qr(X); Ri = np.linalg.inv(R); cov = s2 * Ri @ Ri.T
//     A0, B0, C = beta; A = math.hypot(A0, B0); ph = math.atan2(-B0, A0)
//     gA = np.array([A0/A, B0/A]); gP = np.array([B0/A**2, -A0/A**2])
//     print(f"t0={t0} sine3: A0={A0!r} B0={B0!r} C={C!r} A={A!r} phi={ph!r} ssr={ssr!r}")
//     print(f"   se_C={math.sqrt(cov[2,2])!r} se_A={math.sqrt(gA@cov[:2,:2]@gA)!r} se_phi={math.sqrt(gP@cov[:2,:2]@gP)!r}")
//     # sine4: scipy least_squares (LM, analytic Jacobian), params (A0, B0, C, f)
//     def res(p):
//         a, b, c, f = p
//         w = 2*np.pi*f
//         return a*np.cos(w*t) + b*np.sin(w*t) + c - y
//     def jac(p):
//         a, b, c, f = p
//         w = 2*np.pi*f
//         return np.column_stack([np.cos(w*t), np.sin(w*t), np.ones(N), 2*np.pi*t*(-a*np.sin(w*t) + b*np.cos(w*t))])
//     p0 = np.array([A0, B0, C, 7.3])
//     sol = least_squares(res, p0, jac=jac, method='lm', xtol=1e-15, ftol=1e-15, gtol=1e-15)
//     x = sol.x.copy()
//     # scipy stops on ftol with |J^T r| ~ 4e-8 (flat phase/frequency valley): polish with
//     # Gauss-Newton steps solved by numpy lstsq until |J^T r| is at rounding level.
//     for _ in range(6):
//         x = x + np.linalg.lstsq(jac(x), -res(x), rcond=None)[0]
//     print("   |J^T r| scipy", np.linalg.norm(jac(sol.x).T @ res(sol.x)), "polished", np.linalg.norm(jac(x).T @ res(x)))
//     sol.fun = res(x); sol.x = x
//     a, b, c, f = sol.x
//     r = sol.fun; ssr = r @ r; s2 = ssr / (N - 4)
//     J = jac(sol.x); Q, R = np.linalg.qr(J); Ri = np.linalg.inv(R); cov = s2 * Ri @ Ri.T
//     A = math.hypot(a, b); ph = math.atan2(-b, a)
//     gA = np.array([a/A, b/A]); gP = np.array([b/A**2, -a/A**2])
//     print(f"   sine4 status={sol.status} nfev={sol.nfev}: A0={a!r} B0={b!r} C={c!r} f={f!r} A={A!r} phi={ph!r} ssr={ssr!r}")
//     print(f"   se_C={math.sqrt(cov[2,2])!r} se_A={math.sqrt(gA@cov[:2,:2]@gA)!r} se_phi={math.sqrt(gP@cov[:2,:2]@gP)!r} se_f={math.sqrt(cov[3,3])!r}")
//     print("   y[0..3]", y[:3].tolist(), "y[249]", y[-1])
